"""Compare the compiled kernel of two or more source trees: trajectories and µs per step.

Each tree (a checkout's root, holding ``src/heave_gym``) runs in its own single-threaded
Python process with that tree first on the path, so an optimisation of the kernel can be
checked against the code it replaces:

    python benchmarks/kernel_ab.py same OLD_TREE NEW_TREE     # trajectories agree?
    python benchmarks/kernel_ab.py speed OLD_TREE NEW_TREE    # µs per 20 ms control step
    python benchmarks/kernel_ab.py envs OLD_TREE NEW_TREE     # µs per env step (gym.make)

``same`` runs every tier × command mode × (drive sensing on/off) × (LuGre/tanh friction) for
2 s (100 control steps at 1 kHz) from a fixed seed, with the drive's pressure noise on, and
prints the largest relative difference of the states (``|a − b| / max(|a|, |b|, 1e-300)``
over every column and step) between the first tree and each other one.

``speed`` times one rig through ``CraneBatch.step`` (Python call included) for the four
tier × mode cases of ``benchmarks/throughput.py``, alternating the trees' processes round by
round so that the machine's load affects them alike; minima and medians over the rounds.
Each sample is the fastest of 5 repeats of ``--steps`` steps in one process, with the rig's
defaults (sensing on, LuGre friction, no pressure noise).

``envs`` times whole env steps through ``gym.make`` (scenario C on both tiers, SeaState's 64
wave components, CartPole-v1 as the pure-Python floor), zero actions, one process per tree and
round, the trees' order alternated round by round; each sample is the fastest of 5 repeats of
``--steps`` steps (the timing loop of ``benchmarks/throughput.py``), so a process slowed by
the shared machine's other jobs shows as an outlier, not as a shift of the median.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

CONTROL_PERIOD = 0.02  # s
POSE = (1.1, 1.0, 0.15, 0.2)  # rad, rad, m, rad: as benchmarks/throughput.py
SPEED_CASES = (
    ("hydraulic", "valve"),
    ("hydraulic", "toolpoint_velocity"),
    ("kinematic", "valve"),
    ("kinematic", "toolpoint_velocity"),
)
MODES = ("valve", "joint_velocity", "toolpoint_velocity")


def _commands(mode: str, steps: int, seed: int):
    """Command sequence (steps, 1, 3) for ``mode``: small random valve openings or rates."""
    import numpy as np

    rng = np.random.default_rng(seed)
    if mode == "valve":
        return 0.05 * rng.standard_normal((steps, 1, 3))
    commands = np.zeros((steps, 1, 3))
    if mode == "joint_velocity":
        commands[:, 0, :] = 0.02 * rng.standard_normal((steps, 3))
    else:
        commands[:, 0, :2] = 0.02 * rng.standard_normal((steps, 2))
    return commands


def _batch(tier: str, sensing: bool, lugre: bool, noise: bool):
    """One rig at POSE on scenario C's heave, with the drive's sensing, friction law and
    pressure noise set."""
    from types import SimpleNamespace

    import numpy as np

    from heave_gym.model import layout
    from heave_gym.params import load_rig
    from heave_gym.sim.simulator import CraneBatch

    batch = CraneBatch(load_rig(), n=1, tier=tier, control_period=CONTROL_PERIOD)
    if hasattr(layout, "P_SW_SENSING"):  # trees before issue 11 have neither switch
        batch.plant[0, layout.P_SW_SENSING] = 1.0 if sensing else 0.0
        batch.plant[0, layout.P_FRIC_MODEL] = (
            layout.FRICTION_LUGRE if lugre else layout.FRICTION_TANH
        )
    heave = SimpleNamespace(
        amplitude=np.array([0.15]), omega=np.array([2 * np.pi * 0.2]), phase=np.array([0.0])
    )
    batch.set_heave(0, heave)
    batch.reset_row(0, POSE)
    if noise:  # the drive's pressure noise (issue 11)
        batch.noise_keys[0] = np.uint64(12345)
        batch.sensor_noise = True
    return batch


def _child_same(out: str) -> None:
    """Write every case's state trajectory (100, N_STATE) to the npz file ``out``."""
    import numpy as np

    results = {}
    for tier in ("hydraulic", "kinematic"):
        for mode in MODES:
            for sensing in (True, False):
                for lugre in (True, False):
                    batch = _batch(tier, sensing, lugre, noise=True)
                    commands = _commands(mode, 100, seed=7)
                    states = []
                    for k in range(100):
                        batch.step(commands[k], mode)
                        states.append(batch.state[0].copy())
                    results[f"{tier}-{mode}-sensing{int(sensing)}-lugre{int(lugre)}"] = np.array(
                        states
                    )
    np.savez(out, **results)


def _child_speed(tier: str, mode: str, steps: int) -> None:
    """Print the fastest of 5 repeats of ``steps`` control steps of one rig (µs per step)."""
    import time

    # the rig's defaults, as benchmarks/throughput.py: sensing on, LuGre, no pressure noise
    batch = _batch(tier, sensing=True, lugre=True, noise=False)
    commands = _commands(mode, steps, seed=0)
    batch.step(commands[0], mode)  # compile / warm caches
    best = float("inf")
    for _ in range(5):
        batch.reset_row(0, POSE)
        start = time.perf_counter()
        for k in range(steps):
            batch.step(commands[k], mode)
        best = min(best, (time.perf_counter() - start) / steps)
    print(json.dumps(best * 1e6))


ENV_CASES = (
    ("HeaveCrane-ScenarioC-v0", {"model": "hydraulic"}, "C, hydraulic"),
    ("HeaveCrane-ScenarioC-v0", {"model": "kinematic"}, "C, kinematic"),
    ("HeaveCrane-SeaState-v0", {"model": "hydraulic"}, "SeaState, hydraulic"),
    ("CartPole-v1", {}, "CartPole-v1"),
)


def _child_envs(steps: int) -> None:
    """Print the fastest of 5 repeats of ``steps`` zero-action steps of each of
    :data:`ENV_CASES` through ``gym.make`` (µs per step), timed as benchmarks/throughput.py
    times its single envs."""
    import gymnasium as gym

    import heave_gym  # noqa: F401  (registers the environments)
    from throughput import _timer  # benchmarks/throughput.py, beside this script

    out = {}
    for env_id, kwargs, label in ENV_CASES:
        run = _timer(gym.make(env_id, **kwargs), steps)
        out[label] = min(run() for _ in range(5)) * 1e6
    print(json.dumps(out))


def _run(tree: str, *args: str) -> str:
    env = dict(os.environ)
    root = Path(tree).resolve()
    env["PYTHONPATH"] = f"{root / 'src'}{os.pathsep}{root}"
    for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"
    cmd = [sys.executable, str(Path(__file__).resolve()), "_child", *args]
    return subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout


def compare(trees: list[str]) -> None:
    import numpy as np

    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for i, tree in enumerate(trees):
            out = str(Path(tmp) / f"run{i}.npz")
            _run(tree, "same", out)
            runs.append(dict(np.load(out)))
    ref = runs[0]
    for tree, run in zip(trees[1:], runs[1:], strict=True):
        print(f"{trees[0]} vs {tree}")
        worst = 0.0
        for name, a in ref.items():
            b = run[name]
            scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
            rel = float(np.max(np.abs(a - b) / scale))
            identical = bool(np.array_equal(a, b))
            worst = max(worst, rel)
            print(f"  {name:<42} max rel diff {rel:.3g}{'  (bit-identical)' if identical else ''}")
        print(f"  worst {worst:.3g}")


def speed(trees: list[str], rounds: int, steps: int) -> None:
    samples = {(t, case): [] for t in trees for case in SPEED_CASES}
    for _ in range(rounds):
        for case in SPEED_CASES:
            for tree in trees:
                samples[(tree, case)].append(float(_run(tree, "speed", *case, str(steps))))
    header = f"{'tier':<10} {'mode':<19}" + "".join(f" {Path(t).name:>18}" for t in trees)
    print(f"µs per 20 ms control step, one rig; min / median over {rounds} rounds")
    print(header)
    for case in SPEED_CASES:
        row = f"{case[0]:<10} {case[1]:<19}"
        for tree in trees:
            s = samples[(tree, case)]
            row += f" {min(s):>8.1f} / {statistics.median(s):>6.1f}"
        print(row)


def envs(trees: list[str], rounds: int, steps: int) -> None:
    samples: dict[tuple[str, str], list[float]] = {}
    for k in range(rounds):
        for tree in trees if k % 2 == 0 else trees[::-1]:
            for label, value in json.loads(_run(tree, "envs", str(steps))).items():
                samples.setdefault((tree, label), []).append(value)
    print(f"µs per step through gym.make, zero actions; each round's value the fastest of 5 "
          f"repeats of {steps} steps; trees alternated over {rounds} rounds")  # fmt: skip
    for _, _, label in ENV_CASES:
        print(f"{label}:")
        for tree in trees:
            s = samples[(tree, label)]
            values = ", ".join(f"{v:.2f}" for v in s)
            print(f"  {Path(tree).name:<12} median {statistics.median(s):6.2f}  ({values})")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "_child":
        if sys.argv[2] == "same":
            _child_same(sys.argv[3])
        elif sys.argv[2] == "envs":
            _child_envs(int(sys.argv[3]))
        else:
            _child_speed(sys.argv[3], sys.argv[4], int(sys.argv[5]))
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("same", "speed", "envs"))
    parser.add_argument("trees", nargs="+", help="checkout roots; the first is the reference")
    parser.add_argument("--rounds", type=int, default=10, help="speed: rounds (default 10)")
    parser.add_argument("--steps", type=int, default=2000, help="speed: steps per repeat")
    args = parser.parse_args()
    if args.what == "same":
        compare(args.trees)
    elif args.what == "envs":
        envs(args.trees, args.rounds, args.steps)
    else:
        speed(args.trees, args.rounds, args.steps)


if __name__ == "__main__":
    main()
