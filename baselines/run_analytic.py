"""Run the analytic controller on one scenario, print its metrics and save a plot.

    python baselines/run_analytic.py --scenario C
    python baselines/run_analytic.py --scenario A --no-compensation --seed 3 --model kinematic

The plot (tool point against reference, payload angle, heave, valve positions) goes to
``reports/analytic/<scenario>.png`` unless ``--out`` says otherwise.
"""

from __future__ import annotations

import argparse
import io
import math
from pathlib import Path

import gymnasium as gym
import numpy as np

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.benchmark import write_atomic
from heave_gym.controllers import AnalyticController
from heave_gym.envs import ACTION_MODES, ENV_IDS
from heave_gym.metrics import episode_metrics, record_episode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=list(ENV_IDS), required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--model", choices=("hydraulic", "kinematic"), default="hydraulic")
    parser.add_argument("--action-mode", choices=ACTION_MODES, default="toolpoint_velocity")
    parser.add_argument("--no-compensation", action="store_true", help="switch the LQR off")
    parser.add_argument("--out", type=Path, default=Path("reports") / "analytic")
    args = parser.parse_args(argv)

    env = gym.make(ENV_IDS[args.scenario], model=args.model, action_mode=args.action_mode)
    controller = AnalyticController(env, compensation=not args.no_compensation)
    episode = record_episode(env, controller, seed=args.seed)
    env.close()
    metrics = episode_metrics(episode).as_dict()
    width = max(len(name) for name in metrics)
    for name, value in metrics.items():
        text = f"{value:.6g}" if isinstance(value, float) and math.isfinite(value) else value
        print(f"{name:<{width}}  {text}")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    for k, name in enumerate("xy"):
        axes[0].plot(episode.time, episode.tool_point_ref[:, k], "r-", lw=1, label=f"ref {name}")
        axes[0].plot(episode.time, episode.tool_point[:, k], "b--", lw=1, label=f"tool {name}")
    axes[1].plot(episode.time, np.degrees(episode.pendulum_angle), "k-")
    if episode.platform_heave is not None:
        axes[2].plot(episode.time, episode.platform_heave, "g-")
    for k, joint in enumerate(("boom", "knuckle", "telescope")):
        axes[3].plot(episode.time, episode.valve[:, k], label=joint)
    for axis, label in zip(
        axes, ("tool point, global (m)", "payload q4 (°)", "heave (m)", "spool (-)"), strict=True
    ):
        axis.set_ylabel(label)
        axis.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=2)
    axes[3].legend(fontsize=7)
    axes[3].set_xlabel("time (s)")
    state = "without" if args.no_compensation else "with"
    fig.suptitle(f"Scenario {args.scenario}, analytic controller {state} compensation")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    path = args.out / f"{args.scenario}.png"
    write_atomic(path, buffer.getvalue())
    print(f"plot: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
