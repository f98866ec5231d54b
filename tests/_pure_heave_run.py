"""A pure-heave run through the public batch API, the same on every version of the kernel.

``tests/test_base_motion.py`` compares it with ``tests/data/pure_heave_main.npz``, the same run
recorded by the kernel before the moving, rotating base (docs/model.md §4.4): pure heave, the
paper's g + z̈, must reproduce it. Regenerate the file only from a kernel known to be right:
``python tests/_pure_heave_run.py tests/data/pure_heave_main.npz``.

Regenerated once since, when the spools' RK4 step gave way to their exact transition
(docs/model.md §6), a change of the integration scheme and not of the base motion: against the
former recording the joints moved by ≤ 8·10⁻⁹ and the spools by ≤ 4·10⁻⁷ of their largest
magnitude, their rates by ≤ 2.4·10⁻⁴ (RK4's own error on the 40 Hz spool at this 1 kHz rate).

Regenerated again for issue 27, a change of the plant and the drive, not of the base motion:
the hinge damps the payload's rate relative to the telescope with its reaction on the links
(docs/model.md §4.2), and the drive reads p_B and feeds back its load pressure (§9.4).
"""

from __future__ import annotations

import sys

import numpy as np

from heave_gym.model.platform import sine
from heave_gym.params import load_rig
from heave_gym.sim.simulator import CraneBatch

START = (0.785, 1.0, 0.25, 0.26)  # q1, q2 (rad), q3 (m), q4 (rad): a 15° swing
STEPS = 100  # 2 s at 50 Hz


def pure_heave_run(tier: str) -> np.ndarray:
    """States (STEPS + 1, N_STATE) of a 2 s run in scenario C's heave (0.15 m at 0.2 Hz), with
    a deterministic joint-velocity command that moves every joint, sensor noise on."""
    # the rate the stored trajectory was recorded at (before the tiers had their own rates)
    batch = CraneBatch(load_rig(), tier=tier, control_period=0.02, physics_rate=1000.0)
    batch.set_heave(0, sine(0.15, 0.2))
    batch.reset_row(0, q=START)
    batch.sensor_noise = True
    batch.noise_keys[0] = np.uint64(12345)
    out = [batch.state[0].copy()]
    for k in range(STEPS):
        t = 0.02 * k
        command = np.array([[0.05 * np.sin(2.0 * t), -0.04 * np.cos(1.5 * t), 0.02 * np.sin(t)]])
        batch.step(command, "joint_velocity")
        out.append(batch.state[0].copy())
    return np.array(out)


if __name__ == "__main__":
    np.savez(
        sys.argv[1], hydraulic=pure_heave_run("hydraulic"), kinematic=pure_heave_run("kinematic")
    )
