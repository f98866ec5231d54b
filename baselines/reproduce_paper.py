"""Reproduce the source paper's results with the analytic controller (Figs. 8–11 analogues).

Runs the analytic controller with and without the LQR compensation on scenarios A, B and C
(full hydraulic model, default sensor noise, ``toolpoint_velocity`` mode) for a few seeds,
writes the figures as PNG files and a Markdown report (the metrics table, and each of the
paper's claims with the figure that tests it, with and without compensation), and prints both.

    python baselines/reproduce_paper.py                 # into reports/paper/
    python baselines/reproduce_paper.py --out DIR --seeds 0 1 2

Figures: ``fig08_A.png`` (payload angle with and without compensation, and the LQR's
horizontal velocity command), ``fig09_B_nocomp.png`` and ``fig10_B_comp.png`` (tool point
against reference, payload angle), ``fig11_C.png`` (global tool point against reference under
heave, payload angle with and without compensation, valve commands). Scenarios A and B also
run for :data:`LONG_DURATION` s to measure the settling time without compensation, which
their episodes are too short to show.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.controllers import AnalyticController
from heave_gym.envs import ENV_IDS
from heave_gym.evaluation import write_atomic
from heave_gym.evaluation.progress import Progress
from heave_gym.metrics import Episode, EpisodeMetrics, episode_metrics, record_episode
from heave_gym.params import load_analytic

SCENARIOS = ("A", "B", "C")
LONG_DURATION = {"A": 150.0, "B": 60.0}
"""s: runs long enough for the uncompensated swing to decay into ±2° (the hinge's light
friction alone damps it, time constant ≈ 24 s)."""

Runs = Mapping[tuple[str, bool], Sequence[EpisodeMetrics]]
"""Per (scenario, compensation) the metrics of one episode per seed."""

Measure = Callable[[Runs, int], tuple[float, float, float]]
"""Seed i's figure from the runs: (with compensation, without, the criterion compared)."""


@dataclass(frozen=True)
class Results:
    """The metrics of every run: the scenario's own episodes and the long runs."""

    episodes: Runs
    long: Runs


@dataclass(frozen=True)
class Target:
    """One of the paper's claims as a measured figure against a bound.

    ``measure(runs, seed_index)`` gives the figure of one seed with and without compensation
    and the criterion the bound is on (one side, the larger, or their ratio), from the
    scenario's episodes or, with ``long``, the :data:`LONG_DURATION` runs;
    ``holds(criterion)`` says whether that seed meets the bound. ``met`` is False for a target
    the current baseline does not reach (tests/test_paper_targets.py marks it); ``digits``
    are the printed decimals, ``ratio`` says the bound is on with / without.
    """

    scenario: str
    claim: str
    figure: str
    unit: str
    measure: Measure
    bound: str
    holds: Callable[[float], bool]
    met: bool = True
    digits: int = 2
    ratio: bool = False
    long: bool = False

    def figures(self, results: Results) -> list[tuple[float, float, float]]:
        """Every seed's (with, without, criterion)."""
        runs = results.long if self.long else results.episodes
        return [self.measure(runs, i) for i in range(len(next(iter(runs.values()))))]


def _sides(runs: Runs, scenario: str, metric: str, i: int, scale: float) -> tuple[float, float]:
    """Seed i's ``metric`` (times ``scale``) with and without compensation."""
    return tuple(  # type: ignore[return-value]
        float(getattr(runs[(scenario, comp)][i], metric)) * scale for comp in (True, False)
    )


def _on(scenario: str, metric: str, compensation: bool, scale: float = 1.0) -> Measure:
    """Both sides of ``metric``; the criterion is the side with or without compensation."""

    def measure(runs: Runs, i: int) -> tuple[float, float, float]:
        with_comp, without = _sides(runs, scenario, metric, i, scale)
        return with_comp, without, with_comp if compensation else without

    return measure


def _both(scenario: str, metric: str, scale: float = 1.0) -> Measure:
    """Both sides of ``metric``; the criterion is the larger (a bound for both)."""

    def measure(runs: Runs, i: int) -> tuple[float, float, float]:
        with_comp, without = _sides(runs, scenario, metric, i, scale)
        return with_comp, without, max(with_comp, without)

    return measure


def _ratio(scenario: str, metric: str) -> Measure:
    """Both sides of ``metric``; the criterion is their ratio, with / without."""

    def measure(runs: Runs, i: int) -> tuple[float, float, float]:
        with_comp, without = _sides(runs, scenario, metric, i, 1.0)
        return with_comp, without, with_comp / without

    return measure


def _worst(metric: str, scale: float = 1.0) -> Measure:
    """Both sides, each the worst over scenarios A–C; the criterion the worse of the two."""

    def measure(runs: Runs, i: int) -> tuple[float, float, float]:
        on = max(float(getattr(runs[(s, True)][i], metric)) for s in SCENARIOS) * scale
        off = max(float(getattr(runs[(s, False)][i], metric)) for s in SCENARIOS) * scale
        return on, off, max(on, off)

    return measure


TARGETS = (
    Target("A", "with compensation the payload settles within ±2° in ≤ 4 s",
           "settling time (20 s episode)", "s", _on("A", "settling_time", True), "≤ 4",
           lambda v: v <= 4.0),
    Target("A", "without compensation it swings for > 30 s",
           f"settling time ({LONG_DURATION['A']:.0f} s run)", "s",
           _on("A", "settling_time", False), "> 30 and finite",
           lambda v: 30.0 < v < math.inf, long=True),
    Target("A", "after 5 s the compensated swing is within ±2°",
           "residual q4 after 5 s", "°", _on("A", "residual_pendulum_angle_deg", True), "< 2",
           lambda v: v < 2.0),
    Target("B", "the line leaves the uncompensated payload swinging (the scenario's premise)",
           "residual q4 after the move, without", "°",
           _on("B", "residual_pendulum_angle_deg", False), "≥ 3", lambda v: v >= 3.0),
    Target("B", "compensation reduces the peak payload angle", "peak q4, with / without",
           "°", _ratio("B", "peak_pendulum_angle_deg"), "≤ 0.6 ×", lambda v: v <= 0.6,
           ratio=True),
    Target("B", "compensation reduces the settling time into ±2°",
           f"settling time, with / without ({LONG_DURATION['B']:.0f} s runs)", "s",
           _ratio("B", "settling_time"), "≤ 0.5 ×", lambda v: v <= 0.5,
           ratio=True, long=True),
    Target("B", "the line is tracked within 5 mm RMS, with and without compensation",
           "RMS error", "mm", _both("B", "rms_tool_point_error", 1e3), "≤ 5",
           lambda v: v <= 5.0),
    Target("C", "with compensation the swing settles into ±2° within 5 s", "settling time",
           "s", _on("C", "settling_time", True), "≤ 5", lambda v: v <= 5.0),
    Target("C", "with compensation the swing is removed under the heave",
           "residual RMS q4 (last 20 s)", "°",
           _on("C", "rms_residual_pendulum_angle_deg", True), "≤ 0.5", lambda v: v <= 0.5),
    Target("C", "without compensation the payload keeps swinging",
           "residual RMS q4 (last 20 s)", "°",
           _on("C", "rms_residual_pendulum_angle_deg", False), "> 2", lambda v: v > 2.0),
    Target("C", "the global tool point is held within 5 mm RMS after the first 2 s",
           "RMS error after 2 s", "mm",
           _on("C", "rms_tool_point_error_after_transient", True, 1e3), "≤ 5",
           lambda v: v <= 5.0),
    Target("A, B, C", "no joint-stop contact", "steps at an end stop (worst scenario)", "-",
           _worst("joint_stop_steps"), "0", lambda v: v == 0, digits=0),
    Target("A, B, C", "valve saturation ≤ 5 % of the time", "valve saturation (worst)", "%",
           _worst("valve_saturation_fraction", 100.0), "≤ 5", lambda v: v <= 5.0),
)  # fmt: skip
"""The paper's claims for A–C, each with the figure that tests it (issue 12)."""


def rollout(name: str, compensation: bool, seed: int, **env_kwargs: Any) -> Episode:
    """One episode of the analytic controller on scenario ``name`` through ``gym.make``
    (``env_kwargs`` as ``gym.make`` takes them, e.g. a modified ``scenario``)."""
    env = gym.make(ENV_IDS[name], **env_kwargs)
    try:
        return record_episode(env, AnalyticController(env, compensation=compensation), seed)
    finally:
        env.close()


def long_run(scenario: str, compensation: bool, seed: int) -> EpisodeMetrics:
    """``scenario`` held for :data:`LONG_DURATION` s (the uncompensated settling time)."""
    from heave_gym.envs.scenarios import load_scenario

    duration = LONG_DURATION[scenario]
    definition = load_scenario(scenario, overrides={"duration": duration})
    return episode_metrics(
        rollout(scenario, compensation, seed, scenario=definition,
                max_episode_steps=round(duration * 50))
    )  # fmt: skip


def measure(
    seeds: Sequence[int], progress: Progress | None = None, long: bool = True
) -> tuple[Results, dict[tuple[str, bool], Episode]]:
    """Every run of the report over ``seeds`` (the :data:`LONG_DURATION` runs only with
    ``long``); also the first seed's episodes (for the figures)."""
    episodes: dict[tuple[str, bool], list[EpisodeMetrics]] = {}
    long_runs: dict[tuple[str, bool], list[EpisodeMetrics]] = {}
    first: dict[tuple[str, bool], Episode] = {}
    for scenario in SCENARIOS:
        for comp in (False, True):
            for seed in seeds:
                episode = rollout(scenario, comp, seed)
                first.setdefault((scenario, comp), episode)
                episodes.setdefault((scenario, comp), []).append(episode_metrics(episode))
                if progress is not None:
                    progress.update(progress.n + 1)
            if long and scenario in LONG_DURATION:
                for seed in seeds:
                    run = long_run(scenario, comp, seed)
                    long_runs.setdefault((scenario, comp), []).append(run)
                    if progress is not None:
                        progress.update(progress.n + 1)
    return Results(episodes, long_runs), first


def _mean(values: Sequence[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if len(finite) == len(values) else math.inf


def _number(value: float, digits: int) -> str:
    return "∞" if math.isinf(value) else f"{value:.{digits}f}"


COLUMNS = (
    ("rms_tool_point_error", "RMS error (mm)", 1e3, 2),
    ("rms_tool_point_error_after_transient", "RMS error after transient (mm)", 1e3, 2),
    ("peak_pendulum_angle_deg", "peak q4 (°)", 1.0, 2),
    ("residual_pendulum_angle_deg", "residual q4 (°)", 1.0, 2),
    ("rms_residual_pendulum_angle_deg", "residual RMS q4 (°)", 1.0, 3),
    ("settling_time", "settling (s)", 1.0, 2),
    ("rms_payload_error", "RMS payload error (mm)", 1e3, 2),
    ("valve_saturation_fraction", "valve sat. (%)", 100.0, 2),
)
"""(metric, column label, scale from SI, decimals) of the metrics table."""


def table(results: Results) -> str:
    """The metrics table (means over seeds; a mean with an infinite seed is ∞) as Markdown,
    with the long runs' settling time next to the episode's."""
    lines = [
        "| scenario | compensation | " + " | ".join(label for _, label, _, _ in COLUMNS)
        + " | stop steps |",
        "|---|---|" + "---|" * (len(COLUMNS) + 1),
    ]  # fmt: skip
    for (scenario, comp), runs in results.episodes.items():
        cells = []
        for metric, _, scale, digits in COLUMNS:
            text = _number(_mean([getattr(m, metric) * scale for m in runs]), digits)
            if metric == "settling_time" and scenario in LONG_DURATION:
                long = _mean([m.settling_time for m in results.long[(scenario, comp)]])
                text += f"; {_number(long, 1)} in {LONG_DURATION[scenario]:.0f} s"
            cells.append(text)
        stops = max(m.joint_stop_steps for m in runs)
        lines.append(
            f"| {scenario} | {'on' if comp else 'off'} | " + " | ".join(cells) + f" | {stops} |"
        )
    return "\n".join(lines)


def _mean_text(values: Sequence[float], digits: int) -> str:
    """The mean over seeds of one side's figure."""
    return _number(_mean(values), digits)


def target_table(results: Results) -> str:
    """Each claim with its figure with and without compensation (means over seeds; for a
    ratio, the two figures and their ratio) and whether every seed meets the bound."""
    n = len(next(iter(results.episodes.values())))
    lines = [
        "| scenario | the paper's claim | figure | with | without | bound | met (seeds) |",
        "|---|---|---|---|---|---|---|",
    ]
    for target in TARGETS:
        figures = target.figures(results)
        met = sum(target.holds(criterion) for _, _, criterion in figures)
        unit = "" if target.unit == "-" else f" {target.unit}"
        sides = [_mean_text([f[k] for f in figures], target.digits) + unit for k in (0, 1)]
        if target.ratio:
            sides[0] += f" (ratio {_mean_text([f[2] for f in figures], 2)})"
        bound = f"{target.bound} without" if target.ratio else f"{target.bound}{unit}"
        lines.append(
            f"| {target.scenario} | {target.claim} | {target.figure} | {sides[0]} | {sides[1]} "
            f"| {bound} | {'yes' if met == n else '**no**'} ({met} of {n}) |"
        )
    return "\n".join(lines)


def figures(episodes: dict[tuple[str, bool], Episode], out: Path) -> list[str]:
    """The Figs. 8–11 analogues (first seed) as PNG files; returns their names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def save(fig: Any, name: str) -> str:
        import io

        buffer = io.BytesIO()
        fig.tight_layout()
        fig.savefig(buffer, format="png", dpi=110)
        plt.close(fig)
        write_atomic(out / name, buffer.getvalue())
        return name

    names = []
    # Fig. 8: free oscillation with and without compensation, and the control signal
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for comp, colour in ((False, "tab:red"), (True, "tab:blue")):
        ep = episodes[("A", comp)]
        label = "with compensation" if comp else "without compensation"
        ax1.plot(ep.time, np.degrees(ep.pendulum_angle), color=colour, label=label)
    ep = episodes[("A", True)]
    speed = load_analytic().toolpoint_speed_limit  # m/s per unit action
    ax2.plot(ep.time, ep.action[:, 0] * speed, color="tab:green", label="horizontal velocity cmd")
    ax1.set_ylabel("payload angle q4 (°)")
    ax2.set_ylabel("tool-point velocity\ncommand x (m/s)")
    ax2.set_xlabel("time (s)")
    ax1.legend()
    ax2.legend()
    for axis in (ax1, ax2):
        axis.grid(alpha=0.3)
    fig.suptitle("Scenario A (cf. paper Fig. 8): payload released from 45°")
    names.append(save(fig, "fig08_A.png"))
    # Figs. 9 and 10: straight line without and with compensation
    for comp, name, number in ((False, "fig09_B_nocomp.png", 9), (True, "fig10_B_comp.png", 10)):
        ep = episodes[("B", comp)]
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for k, axis_name in enumerate("xy"):
            ax1.plot(ep.time, ep.tool_point_ref[:, k], "r-", label=f"reference {axis_name}")
            ax1.plot(ep.time, ep.tool_point[:, k], "b--", label=f"measured {axis_name}")
        ax2.plot(ep.time, np.degrees(ep.pendulum_angle), "k-")
        ax1.set_ylabel("tool point (m)")
        ax2.set_ylabel("payload angle q4 (°)")
        ax2.set_xlabel("time (s)")
        ax1.legend(fontsize=8)
        for axis in (ax1, ax2):
            axis.grid(alpha=0.3)
        state = "with" if comp else "without"
        fig.suptitle(f"Scenario B (cf. paper Fig. {number}): straight line, {state} compensation")
        names.append(save(fig, name))
    # Fig. 11: heave compensation
    ep = episodes[("C", True)]
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    axes[0].plot(ep.time, ep.tool_point_ref[:, 1], "r-", label="reference y (global)")
    axes[0].plot(ep.time, ep.tool_point[:, 1], "b--", label="tool point y (global)")
    if ep.platform_heave is not None:
        axes[0].plot(ep.time, 1.0 + ep.platform_heave, "g:", label="1 m + platform heave")
    for comp, colour in ((False, "tab:red"), (True, "tab:blue")):
        run = episodes[("C", comp)]
        label = "with compensation" if comp else "without compensation"
        axes[1].plot(run.time, np.degrees(run.pendulum_angle), color=colour, label=label)
    axes[1].legend(fontsize=8)
    for k, joint in enumerate(("boom", "knuckle", "telescope")):
        axes[2].plot(ep.time, ep.valve[:, k], label=joint)
    axes[0].set_ylabel("height (m)")
    axes[1].set_ylabel("payload angle q4 (°)")
    axes[2].set_ylabel("spool position (-)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    axes[2].legend(fontsize=8)
    for axis in axes:
        axis.grid(alpha=0.3)
    fig.suptitle(
        "Scenario C (cf. paper Fig. 11): heave 0.15 m at 0.2 Hz, payload from 15°\n"
        "(tool point and valves: with compensation)"
    )
    names.append(save(fig, "fig11_C.png"))
    return names


REFERENCE_SCENARIOS = ("A", "B", "C")
"""Where the model-based reference (``lqr-kf``) is compared with the paper's controller."""


def reference_table(seeds: Sequence[int]) -> str:
    """The paper's controller beside the model-based reference ``lqr-kf``
    (:class:`heave_gym.controllers.LQRKFController`) on :data:`REFERENCE_SCENARIOS`: the metrics
    table's columns, means over ``seeds``."""
    from heave_gym.controllers import LQRKFController

    lines = [
        "| scenario | controller | " + " | ".join(label for _, label, _, _ in COLUMNS) + " |",
        "|---|---|" + "---|" * len(COLUMNS),
    ]
    for scenario in REFERENCE_SCENARIOS:
        for label, build in (("analytic", AnalyticController), ("lqr-kf", LQRKFController)):
            runs = []
            for seed in seeds:
                env = gym.make(ENV_IDS[scenario])
                try:
                    runs.append(episode_metrics(record_episode(env, build(env), seed)))
                finally:
                    env.close()
            cells = [
                _number(_mean([getattr(m, metric) * scale for m in runs]), digits)
                for metric, _, scale, digits in COLUMNS
            ]
            lines.append(f"| {scenario} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("reports") / "paper")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    args = parser.parse_args(argv)
    # 3 scenarios × 2 settings, and the long runs of A and B, over the seeds
    runs = (2 * len(SCENARIOS) + 2 * len(LONG_DURATION)) * len(args.seeds)
    progress = Progress(runs, "reproduce_paper", "episodes")
    results, first = measure(args.seeds, progress)
    progress.close()
    metrics, targets = table(results), target_table(results)
    reference = reference_table(args.seeds)
    names = figures(first, args.out)
    command = f"python baselines/reproduce_paper.py {' '.join(argv or sys.argv[1:])}".strip()
    document = "\n".join(
        [
            "# The paper's scenarios with the analytic controller",
            "",
            f"Full hydraulic model, default sensor noise, seeds {args.seeds} (means over "
            "seeds; a mean with a seed that never settled is ∞). With and without "
            "compensation: the analytic controller with and without its LQR pendulum damping. "
            f"Command: `{command}`.",
            "",
            metrics,
            "",
            "The paper's claims, each with the figure that tests it:",
            "",
            targets,
            "",
            "The paper's controller beside the model-based reference `lqr-kf` (full-state LQR "
            "with a Kalman filter, docs/model.md §11.3):",
            "",
            reference,
            "",
            *[f"![{name}]({name})" for name in names],
            "",
        ]
    )
    write_atomic(args.out / "paper_results.md", document.encode())
    print(metrics)
    print()
    print(targets)
    print()
    print(reference)
    print(f"wrote {args.out / 'paper_results.md'} and {len(names)} figures")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
