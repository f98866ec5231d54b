"""The benchmark's figures (PNG files written atomically), each titled, with labelled axes and
units, and its intervals named:

* ``summary.png``: per scenario the ratio of its primary metric to the analytic baseline's per
  policy (log axis, IQM with its bootstrap interval, lower is better) beside the normalised
  score (0 = zero action, 1 = analytic baseline) with 95 % intervals;
* ``series_<scenario>.png``: the first seed's time series, x and y of the tool point in
  separate panels against the reference, the payload angle q4 with the ±2° settling band, the
  three valve spools, and the platform heave once (when the platform moves);
* ``metrics_<scenario>.png``: every metric of that scenario's policies as point charts with
  95 % intervals (settling: median and the seeds' range), on a log axis where a metric spans
  decades; one panel per metric, so returns of different episode lengths never share an axis;
* ``learning_curves.png``: per policy the evaluation return over its training seeds (mean
  and range) against env steps and against wall time, with the analytic baseline's line.
"""

from __future__ import annotations

import io
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heave_gym.benchmark.logs import read_progress
from heave_gym.benchmark.summary import (
    RATIO_MEANING,
    SCORE_MEANING,
    ZERO_ACTION,
    Statistic,
    metric_info,
    normalised_scores,
    primary_metrics,
    ratio_aggregate,
    ratio_scores,
    run_groups,
    scenario_metrics,
    scenario_statistics,
)
from heave_gym.evaluation import BASELINE, write_atomic
from heave_gym.metrics import SETTLING_BAND

if TYPE_CHECKING:
    from heave_gym.benchmark.run import BenchmarkConfig

__all__ = [
    "LEARNING_CURVES",
    "PolicyStyles",
    "learning_curves",
    "make_plots",
    "save_figure",
]

SPOOLS = ("boom", "knuckle", "telescope")
"""The three valves, in the order of the series' ``valve`` columns."""
LINE_STYLES = ("-", "--", "-.", (0, (3, 1, 1, 1)), (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
"""Dash patterns cycled with the colours, so overlapping curves stay distinguishable (the
reference is dotted black)."""
LABEL_CHARACTERS = 24
"""Longest policy label in a figure."""
DECADES_FOR_LOG = 30.0
"""A metric whose values span at least this ratio is drawn on a log axis."""


def cell_key(policy: str, scenario: str, seed: int, model: str = "hydraulic") -> str:
    """The file stem of a cell's series (as :attr:`heave_gym.benchmark.run.Cell.series_key`)."""
    from heave_gym.benchmark.run import Cell

    return Cell(policy, scenario, seed, model=model).series_key


def short_name(policy: str) -> str:
    """A policy's label in a figure: a model path cut to its last :data:`LABEL_CHARACTERS`
    characters (the report's tables give it whole), so labels leave room for the data."""
    if len(policy) <= LABEL_CHARACTERS:
        return policy
    return "…" + policy[-(LABEL_CHARACTERS - 1) :]


class PolicyStyles:
    """One colour and dash pattern per policy, the same in every figure of a report."""

    def __init__(self, policies: Sequence[str]) -> None:
        import matplotlib

        colours = matplotlib.colormaps["tab10"].colors
        self._style = {
            policy: {
                "color": colours[k % len(colours)],
                "linestyle": LINE_STYLES[k % len(LINE_STYLES)],
            }
            for k, policy in enumerate(policies)
        }

    def __call__(self, policy: str) -> dict[str, Any]:
        return dict(self._style[policy])


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def make_plots(config: BenchmarkConfig, records: list[dict[str, Any]], out: Path) -> list[str]:
    """Every figure of the report (see the module docstring); returns the PNG names written,
    none without matplotlib (said on stderr)."""
    plt = _pyplot()
    if plt is None:
        print(
            'heave-gym benchmark: matplotlib missing, no plots (pip install "heave_gym[plot]")',
            file=sys.stderr,
        )
        return []
    styles = PolicyStyles(config.policies)
    primary = primary_metrics(config.scenarios)
    policies_on = {scenario: config.policies_on(scenario) for scenario in config.scenarios}
    names = [summary_figure(records, config.scenarios, policies_on, primary, styles, out)]
    for scenario in config.scenarios:
        name = series_figure(scenario, policies_on[scenario], config.seeds[0], styles, out,
                             config.model)  # fmt: skip
        if name is not None:
            names.append(name)
        names.append(metrics_figure(records, scenario, policies_on[scenario], styles, out))
    return names


def _point_chart(
    axis: Any,
    policies: Sequence[str],
    centres: Sequence[float],
    errors: Sequence[tuple[float, float] | None],
    styles: PolicyStyles,
) -> None:
    """Horizontal point chart: one row per policy (top to bottom), error bars from
    ``errors`` (lower, upper offsets) where given; an infinite centre is drawn as "∞" at the
    axis' right end."""
    rows = np.arange(len(policies))[::-1]
    for row, policy, centre, error in zip(rows, policies, centres, errors, strict=True):
        colour = styles(policy)["color"]
        if not math.isfinite(centre):
            axis.annotate(
                "∞",
                (1.0, row),
                xycoords=("axes fraction", "data"),
                ha="right",
                va="center",
                color=colour,
                fontsize=12,
                fontweight="bold",
            )
            continue
        xerr = None if error is None else np.array([[error[0]], [error[1]]])
        axis.errorbar([centre], [row], xerr=xerr, fmt="o", color=colour, capsize=4, ms=6)
    axis.set_yticks(rows, [short_name(p) for p in policies])
    axis.set_ylim(-0.6, len(policies) - 0.4)
    axis.grid(axis="x", alpha=0.3)


def _scale_axis(
    axis: Any, centres: Sequence[float], errors: Sequence[tuple[float, float] | None]
) -> str:
    """Log x axis when the finite centres span decades (symmetric log if some are ≤ 0), with
    limits from the centres and the interval ends (an interval reaching below zero is cut at
    the left edge of a log axis); returns the scale chosen."""
    finite = np.array([c for c in centres if math.isfinite(c)])
    nonzero = np.abs(finite[finite != 0])
    if nonzero.size < 2 or nonzero.max() / nonzero.min() < DECADES_FOR_LOG:
        return "linear"
    ends = [
        c + s * e
        for c, error in zip(centres, errors, strict=True)
        if error is not None and math.isfinite(c)
        for s, e in ((-1, error[0]), (1, error[1]))
    ]
    high = max([*finite, *ends])
    if (finite > 0).all():
        axis.set_xscale("log")
        low = min([*finite, *(e for e in ends if e > 0)])
        axis.set_xlim(low / 2, high * 2)
        return "log"
    threshold = float(nonzero.min())
    axis.set_xscale("symlog", linthresh=threshold)
    low = min(finite.min(), 0.0)
    axis.set_xlim(low * 2 - threshold / 2, high * 2 + threshold / 2)
    return "symlog"


def summary_figure(
    records: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    policies_on: Mapping[str, Sequence[str]],
    primary: Mapping[str, str],
    styles: PolicyStyles,
    out: Path,
) -> str:
    """``summary.png``: one row per scenario, the ratio to the baseline per policy (log axis,
    IQM with its 95 % bootstrap interval, a line at 1 = analytic) and the normalised score per
    policy with its 95 % interval, reference lines at 0 (zero action) and 1 (analytic)."""
    plt = _pyplot()
    rows = len(scenarios)
    height = max(len(policies_on[s]) for s in scenarios) * 0.45 + 1.4
    fig, axes = plt.subplots(rows, 2, figsize=(12.0, height * rows), squeeze=False)
    for ratio_axis, scenario in zip(axes[:, 0], scenarios, strict=True):
        info = metric_info(primary[scenario])
        ratios, reason = ratio_scores(records, scenario, info.name, policies_on[scenario])
        ratio_axis.set_title(f"Scenario {scenario}: {info.label} / analytic's", fontsize=10)
        ratio_axis.set_xlabel("ratio to analytic (-), log axis: lower is better, 1 = analytic")
        if not ratios:
            ratio_axis.text(0.5, 0.5, f"no ratio: {reason}", ha="center", va="center",
                            transform=ratio_axis.transAxes, fontsize=9, wrap=True)  # fmt: skip
            ratio_axis.set_yticks([])
            continue
        policies = list(ratios)
        stats = [ratio_aggregate(ratios[p]) for p in policies]
        centres = [centre for centre, *_ in stats]
        errors = [(max(c - low, 0.0), max(high - c, 0.0)) for c, low, high, _ in stats]
        ratio_axis.axvline(1.0, color="0.2", lw=1, ls="-")
        _point_chart(ratio_axis, policies, centres, errors, styles)
        positive = [c for c in centres if c > 0] + [
            c - e[0] for c, e in zip(centres, errors, strict=True) if c - e[0] > 0
        ]
        if positive:
            ratio_axis.set_xscale("log")
            high = max(c + e[1] for c, e in zip(centres, errors, strict=True))
            ratio_axis.set_xlim(min(min(positive), 1.0) / 1.5, max(high, 1.0) * 1.5)
    for axis, scenario in zip(axes[:, 1], scenarios, strict=True):
        info = metric_info(primary[scenario])
        scores, reason = normalised_scores(records, scenario, info.name, policies_on[scenario])
        axis.set_title(f"Scenario {scenario}: score of {info.label}", fontsize=10)
        axis.set_xlabel("normalised score (-): 0 = zero action, 1 = analytic")
        if not scores:
            axis.text(
                0.5,
                0.5,
                f"no score: {reason}",
                ha="center",
                va="center",
                transform=axis.transAxes,
                fontsize=9,
                wrap=True,
            )
            axis.set_yticks([])
            continue
        policies = list(scores)
        centres = [scores[p].mean for p in policies]
        errors = [_error(scores[p]) for p in policies]
        axis.axvline(0.0, color="0.5", lw=1, ls="--")
        axis.axvline(1.0, color="0.2", lw=1, ls="-")
        _point_chart(axis, policies, centres, errors, styles)
    n = max(len({r["seed"] for r in records}), 1)
    fig.suptitle(
        f"Left: {RATIO_MEANING} ({n} seed(s), bars: 95 % bootstrap interval).\n"
        f"Right: {SCORE_MEANING} (mean, bars: 95 % Student-t interval; dashed line: "
        f"`{ZERO_ACTION}`, solid line: `{BASELINE}`).",
        fontsize=9,
        wrap=True,
    )
    fig.tight_layout()
    name = "summary.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return name


def _error(stat: Statistic) -> tuple[float, float] | None:
    if not (stat.all_finite and math.isfinite(stat.half_width)):
        return None
    return (stat.half_width, stat.half_width)


def series_figure(
    scenario: str,
    policies: Sequence[str],
    seed: int,
    styles: PolicyStyles,
    out: Path,
    model: str = "hydraulic",
) -> str | None:
    """``series_<scenario>.png`` from the kept series of ``seed`` at tier ``model``; None if
    none was kept."""
    plt = _pyplot()
    series = {}
    for policy in policies:
        path = out / "series" / f"{cell_key(policy, scenario, seed, model)}.npz"
        if path.is_file():
            with np.load(path) as data:
                series[policy] = {key: data[key] for key in data.files}
    if not series:
        return None
    first = next(iter(series.values()))
    heave = first["platform_heave"]
    moving = bool(np.any(heave != 0.0))
    panels = 6 + moving
    fig, axes = plt.subplots(panels, 1, figsize=(10, 1.75 * panels + 1.2), sharex=True)
    # agents' busier traces first, the baseline last, on top
    order = [p for p in reversed(list(series)) if p != BASELINE] + [BASELINE] * (BASELINE in series)
    for policy in order:
        data = series[policy]
        style = {**styles(policy), "lw": 1.3, "alpha": 0.9, "label": short_name(policy)}
        t = data["time"]
        axes[0].plot(t, data["tool_point"][:, 0], **style)
        axes[1].plot(t, data["tool_point"][:, 1], **style)
        axes[2].plot(t, np.degrees(data["pendulum_angle"]), **style)
        for k in range(3):
            axes[3 + k].plot(t, data["valve"][:, k], **style)
    t = first["time"]
    reference = {"color": "k", "lw": 1.0, "ls": (0, (1, 2)), "label": "reference"}
    axes[0].plot(t, first["tool_point_ref"][:, 0], **reference)
    axes[1].plot(t, first["tool_point_ref"][:, 1], **reference)
    band = math.degrees(SETTLING_BAND)
    axes[2].axhspan(-band, band, color="0.85", zorder=0, label=f"±{band:.0f}° settling band")
    axes[0].set_ylabel("tool point x,\nglobal (m)")
    axes[1].set_ylabel("tool point y,\nglobal (m)")
    axes[2].set_ylabel("payload angle\nq4 (°)")
    for k, spool in enumerate(SPOOLS):
        axes[3 + k].set_ylabel(f"{spool} spool\nposition (-)")
        axes[3 + k].set_ylim(-1.08, 1.08)
    if moving:
        axes[6].plot(t, heave, color="k", lw=1.2)
        axes[6].set_ylabel("platform\nheave z (m)")
    axes[-1].set_xlabel("time (s)")
    for axis in axes:
        axis.grid(alpha=0.3)
    handles, labels = [], []
    for axis in axes[:3]:
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            if label not in labels:
                handles.append(handle)
                labels.append(label)
    shown = [short_name(p) for p in series]  # the policies' order in the legend
    order = sorted(
        range(len(labels)),
        key=lambda k: shown.index(labels[k]) if labels[k] in shown else len(shown) + k,
    )
    # above the first panel, so it covers no data
    axes[0].legend(
        [handles[k] for k in order],
        [labels[k] for k in order],
        loc="lower left",
        bbox_to_anchor=(0.0, 1.02),
        ncol=min(len(labels), 6),
        fontsize=8,
        frameon=False,
        handlelength=3,
    )
    still = "" if moving else "; platform still (no heave panel)"
    fig.suptitle(
        f"Scenario {scenario}, seed {seed}: time series per policy{still}; "
        "spool position ±1 = fully open",
        fontsize=10,
    )
    fig.tight_layout()
    name = f"series_{scenario}.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return name


def metrics_figure(
    records: Sequence[Mapping[str, Any]],
    scenario: str,
    policies: Sequence[str],
    styles: PolicyStyles,
    out: Path,
) -> str:
    """``metrics_<scenario>.png``: one point chart per metric, every policy of the scenario."""
    plt = _pyplot()
    table = scenario_statistics(records, scenario, policies)
    names = list(table)
    shown = scenario_metrics(scenario)
    columns = 3
    rows = math.ceil(len(shown) / columns)
    fig, axes = plt.subplots(
        rows, columns, figsize=(13, rows * (0.4 * len(names) + 1.6) + 1.0), squeeze=False
    )
    n = max((s.n for row in table.values() for s in row.values()), default=0)
    for axis, info in zip(axes.flat, shown, strict=False):
        stats = [table[p][info.name] for p in names]
        if info.can_be_infinite:
            centres = [s.median for s in stats]
            errors = [
                (s.median - s.low, s.high - s.median) if math.isfinite(s.high) else None
                for s in stats
            ]
            axis.set_title(f"{info.label}: median, bar = range;\nsettled in k of n", fontsize=9)
            for row, s in zip(np.arange(len(names))[::-1], stats, strict=True):
                axis.annotate(
                    f"{s.finite}/{s.n}",
                    (0.0, row),
                    xycoords=("axes fraction", "data"),
                    xytext=(3, 7),
                    textcoords="offset points",
                    fontsize=7,
                )
        else:
            centres = [s.mean for s in stats]
            errors = [_error(s) for s in stats]
            axis.set_title(info.label, fontsize=9)
        _point_chart(axis, names, centres, errors, styles)
        scale = _scale_axis(axis, centres, errors)
        unit = info.unit if info.unit != "-" else "dimensionless"
        axis.set_xlabel(f"{unit}" + (f", {scale} scale" if scale != "linear" else ""), fontsize=8)
        axis.tick_params(labelsize=8)
    for axis in list(axes.flat)[len(shown) :]:
        axis.set_visible(False)
    fig.suptitle(
        f"Scenario {scenario}: every metric per policy\npoints: mean over {n} seed(s), bars: 95 %"
        " Student-t interval (none with one seed); settling time: median and the seeds' range",
        fontsize=10,
    )
    fig.tight_layout()
    name = f"metrics_{scenario}.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return name


LEARNING_CURVES = (
    ("eval/mean_reward", "evaluation return (agent)"),
    ("rollout/ep_rew_mean", "training episode return"),
)
"""The agent's learning-curve columns, the first present in a run's log being drawn."""
BASELINE_CURVE = "eval/analytic_mean_reward"
"""The analytic baseline's return on the same evaluation seeds (``heave-gym train``'s log)."""
CURVE_AXES = (
    ("time/total_timesteps", "environment steps"),
    ("time/wall_time", "wall time (s, one core)"),
    ("time/learning_cpu_time", "CPU time of learning (s, one core)"),
)
"""The x axes of the learning curves; the CPU time is the protocol's budget clock, which a
busy machine does not stretch as it stretches the wall time (docs/protocol.md §2)."""
CURVE_POINTS = 60
"""Points of the common grid the seeds' curves are interpolated onto for the band."""


def _curve_group(run: Path) -> str:
    """The policy a training run belongs to: ``sac_A`` for ``…/sac_A_s1`` and for
    ``…/sac_A/seed_1`` (``heave-gym train --seeds``), else the run folder's name."""
    name = run.name
    if name.startswith("seed_") and name[5:].isdigit():
        return run.parent.name
    return next(group for group, members in run_groups([name]).items() if name in members)


def _seed_band(
    curves: Sequence[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Mean, lowest and highest of the seeds' curves on a common grid over the x range they
    all cover (linear interpolation); None without such a range."""
    low_end = max(float(x.min()) for x, _ in curves)
    high_end = min(float(x.max()) for x, _ in curves)
    if not high_end >= low_end:
        return None
    grid = np.linspace(low_end, high_end, CURVE_POINTS if high_end > low_end else 1)
    stacked = np.array([np.interp(grid, x, y) for x, y in curves])
    return grid, stacked.mean(axis=0), stacked.min(axis=0), stacked.max(axis=0)


def _run_curves(runs: Sequence[Path]) -> dict[str, list[dict[str, np.ndarray]]]:
    """Per policy group, per run: x columns, the agent's curve and the baseline's."""
    groups: dict[str, list[dict[str, np.ndarray]]] = {}
    for run in runs:
        columns = read_progress(Path(run))
        key = next((k for k, _ in LEARNING_CURVES if k in columns
                    and np.isfinite(columns[k]).any()), None)  # fmt: skip
        if key is None:
            continue
        entry = {"agent": columns[key]}
        for axis_key, _ in CURVE_AXES:
            if axis_key in columns:
                entry[axis_key] = columns[axis_key]
        if BASELINE_CURVE in columns:
            entry["baseline"] = columns[BASELINE_CURVE]
        groups.setdefault(_curve_group(Path(run)), []).append(entry)
    return groups


def _draw_curves(axis: Any, entries: Sequence[Mapping[str, np.ndarray]], x_key: str) -> bool:
    """One panel: the seeds' mean with their range as a band, and the baseline's line."""
    curves = []
    for entry in entries:
        if x_key not in entry:
            continue
        keep = np.isfinite(entry[x_key]) & np.isfinite(entry["agent"])
        if keep.any():
            order = np.argsort(entry[x_key][keep])
            curves.append((entry[x_key][keep][order], entry["agent"][keep][order]))
    band = _seed_band(curves) if curves else None
    if band is None:
        return False
    grid, mean, low, high = band
    n = len(curves)
    axis.plot(grid, mean, "-", color="C0", label=f"agent, mean of {n} seed{'s' * (n > 1)}")
    if n > 1:
        axis.fill_between(grid, low, high, color="C0", alpha=0.25, label="agent, seeds' range")
    baselines = [e["baseline"][np.isfinite(e["baseline"])] for e in entries if "baseline" in e]
    values = np.concatenate(baselines) if baselines else np.array([])
    if values.size:
        axis.axhline(float(values.mean()), color="k", linestyle="--",
                     label="analytic baseline (same seeds)")  # fmt: skip
    return True


def learning_curves(runs: Sequence[Path], out: Path) -> list[str]:
    """``learning_curves.png``: one row per policy (its training runs grouped across seeds by
    :func:`_curve_group`), the evaluation return against environment steps, wall time and
    the CPU time of learning (:data:`CURVE_AXES`): the seeds' mean, their range as a band,
    and the analytic baseline's return on the same seeds as a dashed line. Episode returns
    of different scenarios differ in length, so every policy has its own axes."""
    plt = _pyplot()
    if plt is None:
        return []
    groups = _run_curves(runs)
    if not groups:
        return []
    fig, axes = plt.subplots(len(groups), len(CURVE_AXES),
                             figsize=(5.5 * len(CURVE_AXES), 3.2 * len(groups) + 0.6),
                             squeeze=False)  # fmt: skip
    for row, (group, entries) in zip(axes, groups.items(), strict=True):
        for axis, (x_key, x_label) in zip(row, CURVE_AXES, strict=True):
            if _draw_curves(axis, entries, x_key):
                axis.legend(fontsize=7, loc="best")
            else:
                axis.text(0.5, 0.5, "not in the log", ha="center", va="center",
                          transform=axis.transAxes)  # fmt: skip
            axis.set_title(f"{group}: against {x_label.split(' (')[0]}", fontsize=9)
            axis.set_xlabel(x_label)
            axis.set_ylabel("episode return (-)")
            axis.grid(alpha=0.3)
    fig.suptitle("Learning curves: deterministic evaluation return, mean and range over "
                 "training seeds", fontsize=10)  # fmt: skip
    fig.tight_layout()
    name = "learning_curves.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return [name]


def save_figure(fig: Any, path: Path) -> None:
    """Write a matplotlib figure as a PNG, atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    write_atomic(path, buffer.getvalue())
