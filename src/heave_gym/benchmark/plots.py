"""The benchmark's figures (PNG files written atomically), each titled, with labelled axes and
units, and its intervals named. A policy's training runs (``sac_A_s0..s2``,
:func:`heave_gym.benchmark.summary.run_groups`) are one policy: one row of a point chart
(IQM over runs × seeds with its stratified-bootstrap percentile interval, which never leaves
the support of a non-negative quantity) and one colour, each run its own line style and
marker in the time series. The references keep their colours in every figure
(:data:`REFERENCE_COLOURS`).

* ``summary.png``: per scenario the ratio of its primary metric to the analytic baseline's
  per policy (log axis, lower is better) beside the primary metric itself; without the
  baseline (a ``--quick`` run of agents only) the primary metric alone;
* ``series_<scenario>.png``: the first seed's time series, x and y of the tool point in
  separate panels against the reference, the payload angle q4 with the ±2° settling band, the
  three valve spools, and the platform's heave, surge and pitch where they move; the legend
  outside the panels, the agents drawn thin under the references;
* ``metrics_<scenario>.png``: every metric of that scenario's policies as point charts with
  95 % intervals (settling: median and the range), on a log axis where a metric spans
  decades; one panel per metric, so returns of different episode lengths never share an axis;
* ``learning_curves.png``: per policy the evaluation return over its training seeds (mean
  and range) against env steps and against wall time, with the analytic baseline's line.
"""

from __future__ import annotations

import io
import math
import sys
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.benchmark.cells import BenchmarkConfig, Cell
from heave_gym.benchmark.logs import read_progress
from heave_gym.benchmark.summary import (
    INTERVAL_MEANING,
    ORACLE,
    RATIO_MEANING,
    ZERO_ACTION,
    GroupStatistic,
    group_metric,
    group_ratio,
    metric_info,
    primary_metrics,
    run_groups,
    scenario_metrics,
)
from heave_gym.evaluation import BASELINE, write_atomic
from heave_gym.metrics import SETTLING_BAND

__all__ = [
    "LEARNING_CURVES",
    "REFERENCE_COLOURS",
    "PolicyStyles",
    "learning_curves",
    "make_plots",
    "save_figure",
]

SPOOLS = ("boom", "knuckle", "telescope")
"""The three valves, in the order of the series' ``valve`` columns."""
REFERENCE_COLOURS = {
    ZERO_ACTION: "#8c8c8c",
    "analytic-nocomp": "#e6a000",
    BASELINE: "#000000",
    "lqr-kf": "#7b3fa0",
    ORACLE: "#009e73",
}
"""The built-in references' colours, the same in every figure (grey: does nothing; black:
the paper's controller, the baseline)."""
FAMILY_COLOURS = ("#1f77b4", "#d62728", "#17becf", "#e377c2", "#8c564b", "#bcbd22",
                  "#aec7e8", "#ff9896", "#393b79", "#843c39", "#637939", "#c49c94")  # fmt: skip
"""The colours of the other policies (agent families), in order of appearance; none is close
to a reference's. Beyond these, hues spread by the golden ratio."""
RUN_LINE_STYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
"""Line styles of a policy's training runs (run k: the k-th), in the time series."""
RUN_MARKERS = ("o", "s", "^", "D", "v", "P")
"""Markers of a policy's training runs, on the time series' lines."""
REFERENCE_TRACE = {"color": "#555555", "lw": 1.2, "ls": (0, (1, 1.5))}
"""The tool point's reference trajectory in the time series (dotted)."""
LABEL_CHARACTERS = 24
"""Longest policy label in a figure."""
NEAR_ZERO = 0.25
"""A linear axis of non-negative values whose smallest is below this share of the largest
starts at 0 (no negative ticks for a quantity that cannot be negative)."""
DECADES_FOR_LOG = 30.0
"""A metric whose values span at least this ratio is drawn on a log axis."""
TITLE_CHARACTERS = 120
"""A figure title is wrapped to lines of at most this many characters."""


def cell_key(policy: str, scenario: str, seed: int, model: str = "hydraulic") -> str:
    """The file stem of a cell's series (as :attr:`heave_gym.benchmark.cells.Cell.series_key`)."""
    return Cell(policy, scenario, seed, model=model).series_key


def short_name(policy: str) -> str:
    """A policy's label in a figure: a model path cut to its last :data:`LABEL_CHARACTERS`
    characters (the report's tables give it whole), so labels leave room for the data."""
    if len(policy) <= LABEL_CHARACTERS:
        return policy
    return "…" + policy[-(LABEL_CHARACTERS - 1) :]


class PolicyStyles:
    """One colour per policy (family of training runs) and one line style and marker per run,
    the same in every figure of a report; the references in :data:`REFERENCE_COLOURS`."""

    def __init__(self, policies: Sequence[str]) -> None:
        self._groups = run_groups(policies)
        self._colour: dict[str, str] = {}
        others = iter(FAMILY_COLOURS)
        for group in self._groups:
            if group in REFERENCE_COLOURS:
                self._colour[group] = REFERENCE_COLOURS[group]
            else:
                self._colour[group] = next(others, None) or _spread_hue(len(self._colour))
        self._run = {run: (group, k) for group, runs in self._groups.items()
                     for k, run in enumerate(runs)}  # fmt: skip

    @property
    def groups(self) -> dict[str, list[str]]:
        """The policies grouped into the runs of one policy (:func:`run_groups`)."""
        return {group: list(runs) for group, runs in self._groups.items()}

    def colour(self, name: str) -> str:
        """The colour of a policy (a group) or of one of its runs."""
        return self._colour[self._run[name][0] if name in self._run else name]

    def __call__(self, name: str) -> dict[str, Any]:
        """Colour, line style and marker of a run (or of a group: its first run's)."""
        group, k = self._run.get(name, (name, 0))
        return {"color": self._colour[group],
                "linestyle": RUN_LINE_STYLES[k % len(RUN_LINE_STYLES)],
                "marker": RUN_MARKERS[k % len(RUN_MARKERS)]}  # fmt: skip


def _spread_hue(k: int) -> str:
    """The k-th colour beyond :data:`FAMILY_COLOURS`: hues a golden ratio apart."""
    import colorsys

    red, green, blue = colorsys.hsv_to_rgb((0.13 + 0.618034 * k) % 1.0, 0.75, 0.8)
    return f"#{round(red * 255):02x}{round(green * 255):02x}{round(blue * 255):02x}"


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    return plt


def _title(fig: Any, text: str, size: float = 10) -> None:
    """The figure's title, wrapped so it is never clipped (constrained layout keeps it clear of
    the panels)."""
    fig.suptitle(textwrap.fill(text, TITLE_CHARACTERS), fontsize=size)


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
    names: Sequence[str],
    stats: Sequence[GroupStatistic],
    styles: PolicyStyles,
) -> None:
    """Horizontal point chart: one row per policy (top to bottom), the point at the centre and
    the bar from ``low`` to ``high`` (none without an interval); an infinite centre is drawn
    as "∞" at the axis' right end."""
    rows = np.arange(len(names))[::-1]
    for row, name, stat in zip(rows, names, stats, strict=True):
        colour = styles.colour(name)
        if not math.isfinite(stat.centre):
            axis.annotate("∞", (1.0, row), xycoords=("axes fraction", "data"), ha="right",
                          va="center", color=colour, fontsize=12, fontweight="bold")  # fmt: skip
            continue
        xerr = None
        if math.isfinite(stat.high) and stat.high > stat.low:
            xerr = np.array([[stat.centre - stat.low], [stat.high - stat.centre]])
        axis.errorbar([stat.centre], [row], xerr=xerr, fmt="o", color=colour, capsize=4, ms=6)
    axis.set_yticks(rows, [short_name(n) for n in names])
    axis.set_ylim(-0.6, len(names) - 0.4)
    axis.grid(axis="x", alpha=0.3)


def _scale_axis(axis: Any, stats: Sequence[GroupStatistic]) -> str:
    """Log x axis when the finite values span decades (symmetric log from 0 if some are 0,
    its linear part one decade wide; linear if some are negative), with limits from the
    centres and the interval ends; returns the scale chosen."""
    values = np.array([v for s in stats for v in (s.centre, s.low, s.high) if math.isfinite(v)])
    if values.size == 0 or (values < 0).any():
        return "linear"
    nonzero = values[values > 0]
    if nonzero.size < 2 or nonzero.max() / nonzero.min() < DECADES_FOR_LOG:
        top = float(values.max())
        if top == 0.0:  # all zero: an axis of non-negative values from 0
            axis.set_xlim(-0.02, 1.0)
        elif values.min() < NEAR_ZERO * top:  # from 0, no negative ticks
            axis.set_xlim(-0.02 * top, 1.05 * top)
        return "linear"
    high = float(nonzero.max()) * 2
    if (values > 0).all():
        axis.set_xscale("log")
        axis.set_xlim(float(nonzero.min()) / 2, high)
        return "log"
    threshold = 10.0 ** math.floor(math.log10(float(nonzero.min())))
    axis.set_xscale("symlog", linthresh=threshold, linscale=1.0)
    axis.set_xlim(0.0, high)
    return "symlog"


RATIO_TICKS = ((2.0, (1.0, 2.0, 5.0)), (3.5, (1.0, 3.0)), (math.inf, (1.0,)))
"""The ratio axis' ticks in each decade by the decades it spans: up to 2 decades 0.5×, 1×,
2×, 5×; up to 3.5 decades 1×, 3×, 10×; beyond, the powers of ten (labels never crowd)."""


def _ratio_axis(axis: Any, low: float, high: float) -> None:
    """A log axis of ratios from ``low`` to ``high``, ticks from :data:`RATIO_TICKS` labelled
    "0.5×", no minor labels (they crowd an axis spanning less than a decade)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    decades = math.log10(high / low)
    subs = next(subs for most, subs in RATIO_TICKS if decades <= most)
    axis.set_xscale("log")
    axis.set_xlim(low, high)
    axis.xaxis.set_major_locator(LogLocator(base=10.0, subs=subs))
    axis.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}×"))
    axis.xaxis.set_minor_formatter(NullFormatter())


def _group_rows(
    records: Sequence[Mapping[str, Any]], scenario: str, policies: Sequence[str], metric: str
) -> tuple[list[str], list[GroupStatistic]]:
    """The policies (runs grouped) that ran on ``scenario`` and their statistic of ``metric``."""
    names, stats = [], []
    for group, runs in run_groups(policies).items():
        stat = group_metric(records, scenario, runs, metric)
        if stat is not None:
            names.append(group)
            stats.append(stat)
    return names, stats


def summary_figure(
    records: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    policies_on: Mapping[str, Sequence[str]],
    primary: Mapping[str, str],
    styles: PolicyStyles,
    out: Path,
) -> str:
    """``summary.png``: one row per scenario, the ratio of the primary metric to the
    baseline's per policy (log axis, a line at 1 = analytic) beside the primary metric itself
    (a dashed line at analytic's); a scenario without the baseline gets the metric alone."""
    plt = _pyplot()
    rows = len(scenarios)
    height = max(len(run_groups(policies_on[s])) for s in scenarios) * 0.4 + 1.3
    fig = plt.figure(figsize=(12.0, height * rows + 0.8), layout="constrained")
    grid = fig.add_gridspec(rows, 2)
    any_ratio = False
    for row, scenario in enumerate(scenarios):
        info = metric_info(primary[scenario])
        names, stats = _group_rows(records, scenario, policies_on[scenario], info.name)
        ratios = {}
        for group, runs in run_groups(policies_on[scenario]).items():
            ratio = group_ratio(records, scenario, runs, info.name)
            if ratio is not None:
                ratios[group] = ratio
        any_ratio |= bool(ratios)
        metric_axis = fig.add_subplot(grid[row, 1] if ratios else grid[row, :])
        if ratios:
            ratio_axis = fig.add_subplot(grid[row, 0])
            ratio_axis.set_title(f"Scenario {scenario}: {info.label} / analytic's", fontsize=10)
            ratio_axis.set_xlabel("ratio to analytic (-), log axis; lower is better, 1 = analytic")
            ratio_axis.axvline(1.0, color=REFERENCE_COLOURS[BASELINE], lw=1, ls="-")
            _point_chart(ratio_axis, list(ratios), list(ratios.values()), styles)
            ends = [v for s in ratios.values() for v in (s.low, s.centre, s.high) if v > 0]
            if ends:
                _ratio_axis(ratio_axis, min(min(ends), 1.0) / 1.5, max(max(ends), 1.0) * 1.5)
        better = "lower" if info.better == "min" else "higher"
        alone = "" if ratios else " (no analytic run: no ratio)"
        metric_axis.set_title(f"Scenario {scenario}: {info.label}{alone}", fontsize=10)
        _point_chart(metric_axis, names, stats, styles)
        scale = _scale_axis(metric_axis, stats)
        metric_axis.set_xlabel(f"{info.label}, {better} is better"
                               + (f", {scale} axis" if scale != "linear" else ""))  # fmt: skip
        if BASELINE in names:
            reference = stats[names.index(BASELINE)].centre
            metric_axis.axvline(reference, color=REFERENCE_COLOURS[BASELINE], lw=1, ls="--")
    interval = f"{INTERVAL_MEANING[0].upper()}{INTERVAL_MEANING[1:]}."
    if any_ratio:
        text = (f"Summary per scenario. Left: {RATIO_MEANING}. Right: the primary metric itself "
                f"(dashed line: {BASELINE}). {interval}")  # fmt: skip
    else:
        text = (f"Summary per scenario: the primary metric per policy ({BASELINE} did not run, "
                f"so no ratio to it). {interval}")  # fmt: skip
    _title(fig, text, size=9)
    name = "summary.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return name


PLATFORM_PANELS = (
    ("platform_heave", "platform\nheave z (m)", 1.0),
    ("platform_surge", "platform\nsurge x (m)", 1.0),
    ("platform_pitch", "platform\npitch θ (°)", 180.0 / math.pi),
)
"""The platform's motions a series keeps (key, axis label, factor from SI); each that moves
gets a panel."""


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
    motions = [(key, label, factor) for key, label, factor in PLATFORM_PANELS
               if key in first and np.any(first[key] != 0.0)]  # fmt: skip
    panels = 6 + len(motions)
    fig, axes = plt.subplots(panels, 1, figsize=(13, 1.6 * panels + 1.0), sharex=True,
                             layout="constrained")  # fmt: skip
    # the agents first and thin, the references over them, the baseline last, on top
    agents = [p for p in series if p not in REFERENCE_COLOURS]
    references = [p for p in series if p in REFERENCE_COLOURS and p != BASELINE]
    order = agents + references + [BASELINE] * (BASELINE in series)
    for layer, policy in enumerate(order):
        data = series[policy]
        style = styles(policy)
        reference = policy in REFERENCE_COLOURS
        line = {"color": style["color"], "linestyle": style["linestyle"],
                "lw": (2.0 if policy == BASELINE else 1.4) if reference else 0.7,
                "alpha": 1.0 if reference else 0.75, "zorder": 2 + layer,
                "label": short_name(policy)}  # fmt: skip
        if not reference:  # the run's marker, a few along the trace
            line |= {"marker": style["marker"], "markevery": 0.1, "ms": 4}
        t = data["time"]
        axes[0].plot(t, data["tool_point"][:, 0], **line)
        axes[1].plot(t, data["tool_point"][:, 1], **line)
        axes[2].plot(t, np.degrees(data["pendulum_angle"]), **line)
        for k in range(3):
            axes[3 + k].plot(t, data["valve"][:, k], **line)
    t = first["time"]
    target = {**REFERENCE_TRACE, "label": "reference", "zorder": 3 + len(order)}
    axes[0].plot(t, first["tool_point_ref"][:, 0], **target)
    axes[1].plot(t, first["tool_point_ref"][:, 1], **target)
    band = math.degrees(SETTLING_BAND)
    axes[2].axhspan(-band, band, color="0.88", zorder=0, label=f"±{band:.0f}° settling band")
    axes[0].set_ylabel("tool point x,\nglobal (m)")
    axes[1].set_ylabel("tool point y,\nglobal (m)")
    axes[2].set_ylabel("payload angle\nq4 (°)")
    for k, spool in enumerate(SPOOLS):
        axes[3 + k].set_ylabel(f"{spool} spool\nposition (-)")
        axes[3 + k].set_ylim(-1.08, 1.08)
    for axis, (key, label, factor) in zip(axes[6:], motions, strict=True):
        axis.plot(t, first[key] * factor, color="k", lw=1.2)
        axis.set_ylabel(label)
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
    order_k = sorted(
        range(len(labels)),
        key=lambda k: shown.index(labels[k]) if labels[k] in shown else len(shown) + k,
    )
    fig.legend(
        [handles[k] for k in order_k],
        [labels[k] for k in order_k],
        loc="outside right upper",
        fontsize=8,
        frameon=False,
        handlelength=3.5,
    )
    still = "platform still (no platform panel)" if not motions else "platform motion below"
    _title(fig, f"Scenario {scenario}, seed {seed}: time series per policy (one colour per "
           f"policy, one line style and marker per training run; agents thin, the references "
           f"over them); spool position ±1 = fully open; {still}")  # fmt: skip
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
    """``metrics_<scenario>.png``: one point chart per metric, every policy of the scenario
    (its runs grouped)."""
    plt = _pyplot()
    shown = scenario_metrics(scenario)
    groups = len(run_groups(policies))
    columns = 3
    rows = math.ceil(len(shown) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(14, rows * (0.38 * groups + 1.5) + 0.9),
                             squeeze=False, layout="constrained")  # fmt: skip
    n = 0
    for axis, info in zip(axes.flat, shown, strict=False):
        names, stats = _group_rows(records, scenario, policies, info.name)
        n = max([n, *(s.n for s in stats)])
        if info.can_be_infinite:
            axis.set_title(f"{info.label}: median, bar = range; settled k/n", fontsize=9)
            for row, s in zip(np.arange(len(names))[::-1], stats, strict=True):
                axis.annotate(f"{s.finite}/{s.n}", (0.0, row), xycoords=("axes fraction", "data"),
                              xytext=(3, 6), textcoords="offset points", fontsize=7)  # fmt: skip
        else:
            axis.set_title(info.label, fontsize=9)
        _point_chart(axis, names, stats, styles)
        scale = _scale_axis(axis, stats)
        unit = {"-": "dimensionless", "°": "degrees (°)"}.get(info.unit, info.unit)
        axis.set_xlabel(f"{unit}" + (f", {scale} scale" if scale != "linear" else ""), fontsize=8)
        axis.tick_params(labelsize=8)
    for axis in list(axes.flat)[len(shown) :]:
        axis.set_visible(False)
    _title(fig, f"Scenario {scenario}: every metric per policy ({n} value(s) per policy at "
           f"most); {INTERVAL_MEANING}; settling time: median and range")  # fmt: skip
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
                             squeeze=False, layout="constrained")  # fmt: skip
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
    _title(fig, "Learning curves: deterministic evaluation return, mean and range over "
           "training seeds")  # fmt: skip
    name = "learning_curves.png"
    save_figure(fig, out / name)
    plt.close(fig)
    return [name]


def save_figure(fig: Any, path: Path) -> None:
    """Write a matplotlib figure as a PNG, atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    write_atomic(path, buffer.getvalue())
