"""The rig's fastest modes against the RK4 step, to choose the physics rate.

An explicit RK4 step of h seconds is stable for real eigenvalues with h|λ| < 2.785 and for
imaginary ones with h|λ| < 2.83 (:mod:`heave_gym.sim.stiffness`). For each model tier, the
LuGre friction at several bristle stiffnesses and the tanh law at several Coulomb smoothing
velocities (docs/model.md §3.5), this script linearises the rig by central differences at
the states :class:`~heave_gym.sim.simulator.CraneBatch` screens on construction (at rest
mid-range and with the telescope retracted, pressed into the lower and the upper end stops)
and at a few more poses, and prints
the fastest mode, h|λ| at the tier's physics rate (:data:`heave_gym.sim.simulator.PHYSICS_RATE`)
against the limit on its ray, what the mode is, and whether the construction screen accepts the
rig (modes only on the end stops warn, see :func:`heave_gym.sim.simulator.screen_rig`).

Then the randomisation ranges (:data:`heave_gym.envs.randomization.DEFAULT_RANDOMIZATION`):
for seeded draws of the rig, the largest h|λ| / limit at rest and on the end stops, and the
lowest physics rate that would still be stable for every draw.

    python benchmarks/stiffness.py                # both parts
    python benchmarks/stiffness.py --draws 400    # more randomised rigs
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from heave_gym.envs.randomization import (
    DEFAULT_RANDOMIZATION,
    Randomization,
    RandomizationRanges,
)
from heave_gym.model.layout import pack_params
from heave_gym.params import load_rig
from heave_gym.sim.simulator import (
    PHYSICS_RATE,
    STOP_STATES,
    TIERS,
    StiffnessError,
    equilibrium_state,
    screen_rig,
    screen_states,
)
from heave_gym.sim.stiffness import diagnose, fastest_modes

POSES = {  # (q1, q2, q3, q4) in rad, rad, m, rad
    "scenario A hold pose": (1.1, 1.0, 0.15, 0.0),
    "folded, payload swung": (0.3, 0.3, 0.45, 0.5),
    "raised, telescope in": (1.4, 1.8, 0.05, -0.5),
    "mid boom": (0.785, 1.0, 0.25, 0.0),
}


CYLINDERS = ("boom", "knuckle", "telescope")
VARIANTS = {  # label: rig overrides
    **{
        f"lugre bristle_stiffness {sigma0:.2g} N/m": {
            "cylinders": {name: {"bristle_stiffness": sigma0} for name in CYLINDERS}
        }
        for sigma0 in (7.5e5, 1.5e6, 3.0e6, 6.0e6)
    },
    **{
        f"tanh coulomb_velocity {v_c:.2f} m/s": {
            "friction": {"model": "tanh", "coulomb_velocity": v_c}
        }
        for v_c in (0.01, 0.02, 0.05)
    },
}


def variants() -> None:
    """The fastest mode of the nominal rig and of each friction variant, per tier."""
    for tier_name, tier in TIERS.items():
        rate = PHYSICS_RATE[tier_name]
        for label, overrides in VARIANTS.items():
            p = pack_params(load_rig(overrides))
            states = screen_states(p, tier)
            states.update({name: equilibrium_state(p, q) for name, q in POSES.items()})
            modes = [
                (fastest_modes(p, x, tier, 1.0 / rate, state=name)[0], x)
                for name, x in states.items()
            ]
            worst, x = max(modes, key=lambda item: item[0].h_lambda / item[0].limit)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    screen_rig(p, tier, rate)
                    verdict = "accepted" + (", with a warning for the end stops" if caught else "")
                except StiffnessError:
                    verdict = "REJECTED"
            print(
                f"{tier_name:9s} {label}: max |λ| = "
                f"{abs(worst.eigenvalue):6.0f} 1/s, h|λ| at {rate:g} Hz = {worst.h_lambda:.2f} "
                f"(limit {worst.limit:.3f}); screen: {verdict}\n    fastest: "
                + diagnose(p, x, tier, worst, rate)
            )


def randomised(draws: int, seed: int) -> None:
    """The worst stability margin over ``draws`` rigs drawn from the default ranges."""
    rig = load_rig()
    ranges = Randomization(RandomizationRanges(DEFAULT_RANDOMIZATION), rig)
    rng = np.random.default_rng(seed)
    rigs = [rig] + [ranges.draw(rng)[0] for _ in range(draws)]
    print(f"\nrandomisation ranges: the nominal rig and {draws} draws (seed {seed})")
    for tier_name, tier in TIERS.items():
        rate = PHYSICS_RATE[tier_name]
        worst = {"at rest": 0.0, "on the end stops": 0.0}
        for drawn in rigs:
            p = pack_params(drawn)
            for state, x in screen_states(p, tier).items():
                mode = fastest_modes(p, x, tier, 1.0 / rate, state=state)[0]
                where = "on the end stops" if state in STOP_STATES else "at rest"
                worst[where] = max(worst[where], mode.h_lambda / mode.limit)
        for where, ratio in worst.items():
            if ratio == 0.0:
                continue  # the kinematic tier has no end stops to press into
            print(
                f"{tier_name:9s} {where:17s}: largest h|λ| / limit at {rate:g} Hz = {ratio:.3f} "
                f"(margin {1.0 / ratio:.2f}x; stable for every draw above {ratio * rate:.0f} Hz)"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--draws", type=int, default=200, help="randomised rigs (default 200)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    variants()
    randomised(args.draws, args.seed)


if __name__ == "__main__":
    main()
