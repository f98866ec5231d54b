"""How large are the corrections a residual on the paper's law would have to make to become the
model-based reference? The reason for ``analytic.yaml``'s ``residual_speed_limit``.

For each scenario and split, ``lqr-kf`` drives the rig (toolpoint_velocity mode, seeds
1000-1004) while the paper's law (:class:`heave_gym.control.control_laws.ToolPointLaw`) is fed
the same observations; the difference of their tool-point velocity commands (m/s, frame L) is
the correction a residual on ``analytic`` needs to act as ``lqr-kf``. Prints its RMS and
percentiles of |x| over the whole episode and from 2 s on, and the analytic command's own RMS.

    python benchmarks/residual_scale.py [--scenarios A SeaState] [--seeds 1000 ...]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.controllers import AnalyticController, LQRKFController
from heave_gym.envs import ENV_IDS


def corrections(scenario: str, randomize: bool, seeds: list[int]) -> tuple[np.ndarray, ...]:
    """(time (s), correction x (m/s), analytic's command x (m/s)) over all steps of ``seeds``."""
    times, delta, base = [], [], []
    for seed in seeds:
        env = gym.make(ENV_IDS[scenario], randomize=randomize)
        task = env.unwrapped.task
        reference, analytic = LQRKFController(env), AnalyticController(env)
        obs, info = env.reset(seed=seed)
        start, done = np.array([True]), False
        while not done:
            values = task.layout.decode(obs[None])
            if start[0]:
                analytic.reset()
            ours = analytic.law.command(values, analytic._columns)[0, 0]
            action, _ = reference.predict(obs, episode_start=start)
            theirs = (
                reference.reference_law.velocity[0]
                + values[0, task.layout.index("reference_rate_x")]
            )  # lqr-kf's x command, before the action's clip
            times.append(info["time"])
            delta.append(theirs - ours)
            base.append(ours)
            start = np.array([False])
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
    return np.array(times), np.array(delta), np.array(base)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["A", "SeaState"])
    parser.add_argument("--seeds", nargs="+", type=int, default=list(range(1000, 1005)))
    args = parser.parse_args()
    print("scenario split window | correction x (mm/s): RMS p50 p95 p99 max | analytic x RMS")
    for scenario in args.scenarios:
        for randomize in (False, True):
            t, d, b = corrections(scenario, randomize, args.seeds)
            for name, keep in (("all", t >= 0.0), (">=2s", t >= 2.0)):
                a = np.abs(d[keep]) * 1e3
                p50, p95, p99 = np.percentile(a, [50, 95, 99])
                rms = np.sqrt(np.mean(a**2))
                print(
                    f"{scenario} {'randomized' if randomize else 'nominal'} {name} | "
                    f"{rms:.1f} {p50:.1f} {p95:.1f} {p99:.1f} {a.max():.1f} | "
                    f"{np.sqrt(np.mean(b[keep] ** 2)) * 1e3:.1f}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
