"""The report's statistics: per scenario × policy × metric, over the evaluation seeds.

Rules (stated in the report, docs/architecture.md §8.1): the statistic of a metric over seeds
and its printing are :mod:`heave_gym.evaluation.statistics` (no mean over a subset of seeds,
precision from the interval). Here:

* The normalised score of a policy on a scenario maps the scenario's primary metric so that
  the zero action scores 0 and the analytic baseline 1 (the reference-policy normalisation of
  RL benchmarks): ``(m_none − m) / (m_none − m_analytic)`` per seed, for a metric where less is
  better, with the two references' means over the seeds.
* The ratio to the baseline is the headline comparison (issue 28): per seed the primary
  metric over the analytic baseline's on the same split and seed, m / m_analytic (inverted for
  a metric where more is better), so lower is better and a policy five times better than the
  baseline reads 0.2×; aggregated by IQM over runs × seeds with the stratified-bootstrap
  interval and P(improvement) beside it. The normalised score saturates near 1 (the baseline
  is already close to a perfect score on every primary metric), so it only says whether a
  policy does the task at all.
* "Best" is marked only among the policies that attempt the task (all but the zero action)
  and only where the best policy's interval does not overlap any other such policy's.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from heave_gym.evaluation import BASELINE
from heave_gym.evaluation.aggregates import (
    bootstrap_interval,
    iqm,
    normalise,
    probability_of_improvement,
    probability_of_improvement_interval,
)
from heave_gym.evaluation.splits import DEFAULT_SPLITS
from heave_gym.evaluation.statistics import (
    EXACT_TOLERANCE,
    METRICS,
    MetricInfo,
    Statistic,
    format_estimate,
    format_statistic,
    metric_info,
    statistic,
)

__all__ = [
    "INTERVAL_MEANING",
    "METRICS",
    "NORMALISED_SCORE",
    "ORACLE",
    "RATIO",
    "RATIO_INFO",
    "SCORE",
    "ZERO_ACTION",
    "GroupStatistic",
    "MetricInfo",
    "RunAggregate",
    "Statistic",
    "aggregate_rows",
    "answer_rows",
    "best_policy",
    "format_estimate",
    "format_statistic",
    "group_metric",
    "group_ratio",
    "metric_info",
    "normalised_scores",
    "paired_ratios",
    "primary_metrics",
    "ratio_aggregate",
    "ratio_scores",
    "run_groups",
    "scenario_metrics",
    "scenario_statistics",
    "separated_best",
    "split_records",
    "statistic",
    "summary_csv",
    "summary_rows",
]

ZERO_ACTION = "none"
"""The policy that does not attempt the task: it is the normalised score's 0 and never "best"."""

ORACLE = "analytic-oracle"
"""The oracle (the paper's controller redesigned for each episode's true plant): it shows what
knowing the plant is worth and is never "best" (no policy can read the true plant)."""

NORMALISED_SCORE = "normalised_score"
"""The name of the normalised score in ``summary.csv``."""

SCORE = MetricInfo(
    NORMALISED_SCORE,
    "normalised score (-)",
    "-",
    1.0,
    "max",
    "a scenario's primary metric mapped per seed to 0 = the zero action, 1 = the analytic "
    "baseline (see normalised_scores)",
)
"""The normalised score as a metric (for marking the best)."""

RATIO = "ratio_to_analytic"
"""The name of the ratio to the baseline in ``summary.csv``."""

RATIO_INFO = MetricInfo(
    RATIO,
    "ratio to analytic (-)",
    "-",
    1.0,
    "min",
    "a scenario's primary metric over the analytic baseline's on the same seed, m / m_analytic "
    "(lower is better; 0.2 = five times better, 1 = as good)",
)
"""The ratio to the baseline as a metric (for marking the best)."""

RATIO_MEANING = (
    "ratio to analytic: the primary metric over the paper controller's on the same split and "
    "seeds, m / m_analytic, IQM over runs × seeds; lower is better, 1× = as good as the "
    "paper's controller, 0.2× = five times better"
)
"""The one line that says what the ratio means (report, figure)."""

SCORE_MEANING = (
    "normalised score: does the policy do the task at all; 0 = the zero action, 1 = the "
    "paper's controller (near a perfect score already, so it cannot show a better controller)"
)
"""The one line that says what the normalised score means (report, figure)."""


INTERVAL_MEANING = (
    "points: IQM over training runs × seeds, bars: 95 % stratified-bootstrap percentile "
    "interval (within the values' range, so never below 0 for a non-negative quantity)"
)
"""What a group's centre and interval are (the figures' point charts, the report's tables)."""


def primary_metrics(scenarios: Sequence[str]) -> dict[str, str]:
    """Each scenario's ``primary_metric`` (its YAML file), checked to be a report metric.

    Raises
    ------
    ValueError
        For a primary metric that is not one of :data:`heave_gym.benchmark.summary.METRICS`.
    """
    from heave_gym.envs import load_scenario

    primary = {}
    for scenario in scenarios:
        name = load_scenario(scenario).primary_metric
        try:
            metric_info(name)
        except ValueError as error:
            raise ValueError(f"scenario {scenario!r}: primary_metric: {error}") from None
        primary[scenario] = name
    return primary


RELEASE_ANGLE_METRIC = "peak_pendulum_angle_deg"
"""The metric that, for a payload released at an angle, measures only that angle."""


def scenario_metrics(scenario: str) -> tuple[MetricInfo, ...]:
    """The metrics that tell policies apart on ``scenario``: :data:`METRICS` without the peak
    payload angle where the payload starts at an angle (a start angle or spread other than
    0), since the largest |q4| is then the release angle whatever the policy does (A: 44.8°,
    SeaState: the drawn start angle, for every policy); the residual swing measures the
    decay instead."""
    from heave_gym.envs import load_scenario

    initial = load_scenario(scenario).initial
    released = initial.pendulum_angle != 0.0 or initial.pendulum_angle_spread > 0.0
    return tuple(info for info in METRICS if not (released and info.name == RELEASE_ANGLE_METRIC))


def _interval(stat: Statistic, info: MetricInfo) -> tuple[float, float] | None:
    """What "outside the intervals" compares: the 95 % interval, or for a metric that can be
    infinite the seeds' range [smallest, largest]; None without one (one seed)."""
    if info.can_be_infinite:
        return (stat.low, stat.high) if stat.n >= 2 else None
    if not (stat.all_finite and math.isfinite(stat.half_width)):
        return None
    return (stat.mean - stat.half_width, stat.mean + stat.half_width)


def best_policy(stats: Mapping[str, Statistic], info: MetricInfo) -> str | None:
    """The policy marked best for one metric on one scenario, or None.

    Only policies that attempt the task compete (all but :data:`ZERO_ACTION`); the winner
    (lowest or highest mean, or median for a metric that can be infinite) is marked only if
    its interval lies entirely on the better side of every other competitor's interval.
    """
    competitors = {p: s for p, s in stats.items() if p != ZERO_ACTION}
    if len(competitors) < 2:
        return None
    intervals = {p: _interval(s, info) for p, s in competitors.items()}
    if any(interval is None for interval in intervals.values()):
        return None
    sign = 1.0 if info.better == "min" else -1.0

    def centre(policy: str) -> float:
        stat = competitors[policy]
        return sign * (stat.median if info.can_be_infinite else stat.mean)

    winner = min(competitors, key=centre)
    low, high = intervals[winner]  # type: ignore[misc]
    for policy, interval in intervals.items():
        if policy == winner:
            continue
        other_low, other_high = interval  # type: ignore[misc]
        separated = high < other_low if info.better == "min" else low > other_high
        if not separated:
            return None
    return winner


def _values(
    records: Iterable[Mapping[str, Any]], scenario: str, policy: str, name: str
) -> tuple[list[int], list[float]]:
    """Seeds and values of metric ``name`` of ``policy`` on ``scenario``, in seed order."""
    rows = [r for r in records if r["scenario"] == scenario and r["policy"] == policy]
    rows.sort(key=lambda r: int(r["seed"]))
    return [int(r["seed"]) for r in rows], [float(r[name]) for r in rows]


def scenario_statistics(
    records: Sequence[Mapping[str, Any]], scenario: str, policies: Sequence[str]
) -> dict[str, dict[str, Statistic]]:
    """Per policy that ran on ``scenario``, per metric of :data:`METRICS`, its
    :class:`Statistic` in the report's unit."""
    table: dict[str, dict[str, Statistic]] = {}
    for policy in policies:
        row = {}
        for info in METRICS:
            _, values = _values(records, scenario, policy, info.name)
            if values:
                row[info.name] = statistic(values, info.scale)
        if row:
            table[policy] = row
    return table


def normalised_scores(
    records: Sequence[Mapping[str, Any]], scenario: str, metric: str, policies: Sequence[str]
) -> tuple[dict[str, Statistic], str | None]:
    """Per policy the :class:`Statistic` of its per-seed normalised score on ``scenario``.

    The score of a seed's value m is ``(r0 − m) / (r0 − r1)`` with r0 and r1 the means over
    seeds of the zero action and of the analytic baseline (sign flipped for a metric where
    more is better, so higher scores are better either way). Returns ``({}, reason)`` when
    the score is undefined (a reference policy did not run, or the references coincide).
    """
    info = metric_info(metric)
    if info.can_be_infinite:
        return {}, f"{info.label} can be infinite; a score needs finite references"
    references = {}
    for reference in (ZERO_ACTION, BASELINE):
        _, values = _values(records, scenario, reference, metric)
        if not values:
            return {}, f"the reference policy `{reference}` did not run on {scenario}"
        references[reference] = float(np.mean(values))
    zero, baseline = references[ZERO_ACTION], references[BASELINE]
    if not abs(zero - baseline) > EXACT_TOLERANCE * max(1.0, abs(zero)):
        return {}, f"`{ZERO_ACTION}` and `{BASELINE}` give the same {info.label}"
    scores = {}
    for policy in policies:
        _, values = _values(records, scenario, policy, metric)
        if values:
            scores[policy] = statistic(list(normalise(values, zero, baseline)))
    return scores, None


def paired_ratios(
    records: Sequence[Mapping[str, Any]], scenario: str, policy: str, metric: str
) -> tuple[list[int], np.ndarray] | str:
    """Seeds and per-seed ratios of ``policy``'s ``metric`` to the baseline's on the same seed,
    m / m_analytic (m_analytic / m for a metric where more is better, so lower is better
    either way); a reason (str) where the ratio is undefined."""
    info = metric_info(metric)
    if info.can_be_infinite:
        return f"{info.label} can be infinite; a ratio needs finite values"
    base_seeds, base = _values(records, scenario, BASELINE, metric)
    if not base:
        return f"the baseline `{BASELINE}` did not run on {scenario}"
    seeds, values = _values(records, scenario, policy, metric)
    if not values:
        return f"`{policy}` did not run on {scenario}"
    lookup = dict(zip(base_seeds, base, strict=True))
    if not set(seeds) <= set(lookup):
        return f"`{policy}` ran on seeds the baseline did not"
    m = np.asarray(values, dtype=np.float64)
    b = np.array([lookup[seed] for seed in seeds])
    numerator, denominator = (m, b) if info.better == "min" else (b, m)
    if not (np.all(np.isfinite(m)) and np.all(np.isfinite(b)) and np.all(denominator > 0)):
        return f"{info.label} is zero or not finite on a seed; no ratio"
    return seeds, numerator / denominator


def ratio_scores(
    records: Sequence[Mapping[str, Any]], scenario: str, metric: str, policies: Sequence[str]
) -> tuple[dict[str, np.ndarray], str | None]:
    """Per policy its per-seed ratios to the baseline (:func:`paired_ratios`), and the reason
    of the first policy without one (None if all have one)."""
    out, reason = {}, None
    for policy in policies:
        result = paired_ratios(records, scenario, policy, metric)
        if isinstance(result, str):
            reason = reason or result
            continue
        out[policy] = result[1]
    return out, reason


def ratio_aggregate(ratios: np.ndarray) -> tuple[float, float, float, float]:
    """IQM of a (runs, seeds) matrix (or a seeds vector) of ratios to the baseline, its 95 %
    stratified-bootstrap interval and P(improvement): the chance that a run's ratio on a seed
    is below 1 (the baseline's, ties half)."""
    matrix = np.atleast_2d(np.asarray(ratios, dtype=np.float64))
    low, high = bootstrap_interval(matrix)
    better = probability_of_improvement(-matrix, -np.ones((1, matrix.shape[1])))
    return iqm(matrix), low, high, better


def summary_rows(
    records: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    policies_on: Mapping[str, Sequence[str]],
    primary: Mapping[str, str],
) -> list[dict[str, Any]]:
    """The rows of ``summary.csv``: per scenario × policy × metric (and the normalised score
    of the scenario's primary metric) the :class:`Statistic` in the report's unit."""
    rows = []
    for split, scenario in _split_scenarios(records, scenarios):
        subset = split_records(records, split)
        scores, _ = normalised_scores(subset, scenario, primary[scenario], policies_on[scenario])
        ratios, _ = ratio_scores(subset, scenario, primary[scenario], policies_on[scenario])
        table = scenario_statistics(subset, scenario, policies_on[scenario])
        for policy, row in table.items():
            entries = [(name, metric_info(name).unit, stat) for name, stat in row.items()]
            if policy in ratios:
                entries.append(
                    (f"{RATIO}:{primary[scenario]}", "-", statistic(list(ratios[policy])))
                )
            if policy in scores:
                entries.append((f"{NORMALISED_SCORE}:{primary[scenario]}", "-", scores[policy]))
            for name, unit, stat in entries:
                interval = stat.n > 1 and stat.all_finite  # blank cells otherwise
                rows.append(
                    {
                        "split": split,
                        "scenario": scenario,
                        "policy": policy,
                        "metric": name,
                        "unit": unit,
                        "n": stat.n,
                        "finite": stat.finite,
                        "mean": stat.mean if stat.all_finite else "",
                        "ci95_half_width": stat.half_width if interval else "",
                        "ci95_low": stat.mean - stat.half_width if interval else "",
                        "ci95_high": stat.mean + stat.half_width if interval else "",
                        "median": stat.median,
                        "min": stat.low,
                        "max": stat.high,
                    }
                )
    return rows


def summary_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """``summary.csv`` of :func:`summary_rows`: one row per scenario × policy × metric in the
    report's units (column ``unit``); ``mean`` and the interval are empty when some seed's
    value is infinite (``finite`` < ``n``) and the interval when n = 1."""
    buffer = io.StringIO()
    fields = [
        "split",
        "scenario",
        "policy",
        "metric",
        "unit",
        "n",
        "finite",
        "mean",
        "ci95_half_width",
        "ci95_low",
        "ci95_high",
        "median",
        "min",
        "max",
        "stale",  # True for a stale agent's rows (benchmark.report)
    ]
    writer = csv.DictWriter(buffer, fieldnames=fields, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def split_records(records: Iterable[Mapping[str, Any]], split: str) -> list[Mapping[str, Any]]:
    """The cell records of one robustness split (a record without ``split`` is nominal)."""
    return [r for r in records if r.get("split", DEFAULT_SPLITS[0]) == split]


def _split_scenarios(
    records: Sequence[Mapping[str, Any]], scenarios: Sequence[str]
) -> list[tuple[str, str]]:
    splits = list(dict.fromkeys(r.get("split", DEFAULT_SPLITS[0]) for r in records))
    return [(split, scenario) for split in splits for scenario in scenarios]


_RUN_SUFFIX = "_s"


def run_groups(policies: Sequence[str]) -> dict[str, list[str]]:
    """Policies grouped into the training runs of one agent: ``sac_A_s0``, ``sac_A_s1``,
    ``sac_A_s2`` (``<algo>_<scenario>_s<seed>``, docs/protocol.md §2) are the runs of
    ``sac_A``; any other policy is a group of one run."""
    groups: dict[str, list[str]] = {}
    for policy in policies:
        stem, _, seed = policy.rpartition(_RUN_SUFFIX)
        name = stem if stem and seed.isdigit() else policy
        groups.setdefault(name, []).append(policy)
    return groups


@dataclass(frozen=True)
class RunAggregate:
    """The RL-benchmark statistics of one policy (its training runs) on one scenario and
    split, over runs × episodes of the normalised score of the scenario's primary metric.

    Attributes
    ----------
    runs, episodes : int
        Training runs and evaluation seeds.
    iqm, iqm_low, iqm_high : float
        Interquartile mean and its 95 % stratified-bootstrap interval.
    improvement, improvement_low, improvement_high : float
        Probability of improvement over the analytic baseline and its 95 % interval.
    ratio, ratio_low, ratio_high : float or None
        IQM of the per-seed ratio of the primary metric to the baseline's (m / m_analytic,
        lower is better) and its 95 % stratified-bootstrap interval; None where undefined.
    """

    runs: int
    episodes: int
    iqm: float
    iqm_low: float
    iqm_high: float
    improvement: float
    improvement_low: float
    improvement_high: float
    ratio: float | None = None
    ratio_low: float | None = None
    ratio_high: float | None = None


def _score_matrix(
    records: Sequence[Mapping[str, Any]], scenario: str, runs: Sequence[str], metric: str,
    zero: float, baseline: float,
) -> np.ndarray | None:  # fmt: skip
    """(runs, episodes) normalised scores; None when the runs do not share their seeds."""
    matrix = _group_matrix(records, scenario, runs, metric)
    return None if matrix is None else normalise(matrix, zero, baseline)


def _ratio_matrix(
    records: Sequence[Mapping[str, Any]], scenario: str, runs: Sequence[str], metric: str
) -> np.ndarray | None:
    """(runs, episodes) ratios to the baseline; None where undefined or seeds differ."""
    rows, seeds = [], None
    for policy in runs:
        result = paired_ratios(records, scenario, policy, metric)
        if isinstance(result, str):
            if result.endswith("did not run on " + scenario) and policy != BASELINE:
                continue
            return None
        if seeds is not None and result[0] != seeds:
            return None
        seeds = result[0]
        rows.append(result[1])
    return np.array(rows) if rows else None


def aggregate_rows(
    records: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    policies_on: Mapping[str, Sequence[str]],
    primary: Mapping[str, str],
) -> list[dict[str, Any]]:
    """Per split × scenario × policy group (:func:`run_groups`) its :class:`RunAggregate`
    as a row (``split``, ``scenario``, ``policy``, ``metric`` and the fields), the score
    normalised with that split's own zero-action and baseline means."""
    out = []
    for split, scenario in _split_scenarios(records, scenarios):
        subset = split_records(records, split)
        metric = primary[scenario]
        references = [_values(subset, scenario, p, metric)[1] for p in (ZERO_ACTION, BASELINE)]
        if not all(references):
            continue  # a reference did not run: no score (the report says why)
        zero, baseline = (float(np.mean(v)) for v in references)
        if not abs(zero - baseline) > EXACT_TOLERANCE * max(1.0, abs(zero)):
            continue
        reference = _score_matrix(subset, scenario, [BASELINE], metric, zero, baseline)
        for group, runs in run_groups(policies_on[scenario]).items():
            matrix = _score_matrix(subset, scenario, runs, metric, zero, baseline)
            if matrix is None or reference is None or matrix.shape[1] != reference.shape[1]:
                continue
            low, high = bootstrap_interval(matrix)
            p_low, p_high = probability_of_improvement_interval(matrix, reference)
            ratio = _ratio_matrix(subset, scenario, runs, metric)
            ratio_stats = (None, None, None)
            if ratio is not None and ratio.shape[1] == matrix.shape[1]:
                ratio_stats = (iqm(ratio), *bootstrap_interval(ratio))
            aggregate = RunAggregate(
                matrix.shape[0], matrix.shape[1], iqm(matrix), low, high,
                probability_of_improvement(matrix, reference), p_low, p_high, *ratio_stats,
            )  # fmt: skip
            out.append({"split": split, "scenario": scenario, "policy": group,
                        "metric": f"{NORMALISED_SCORE}:{metric}",
                        **dataclasses.asdict(aggregate)})  # fmt: skip
    return out


@dataclass(frozen=True)
class GroupStatistic:
    """One metric of one policy (its training runs grouped, :func:`run_groups`) on one
    scenario, over runs × seeds, in the report's unit.

    Attributes
    ----------
    runs, seeds : int
        Training runs and evaluation seeds.
    finite : int
        Values (runs × seeds) that are finite (for the settling time: that settled).
    centre, low, high : float
        IQM and its 95 % stratified-bootstrap percentile interval
        (:func:`heave_gym.evaluation.aggregates.bootstrap_interval`); for a metric that can
        be infinite the median and the range of the values. A percentile interval lies
        within the values' range, so it never leaves a quantity's support (a non-negative
        metric's interval stays ≥ 0).
    """

    runs: int
    seeds: int
    finite: int
    centre: float
    low: float
    high: float

    @property
    def n(self) -> int:
        return self.runs * self.seeds


def _group_matrix(
    records: Sequence[Mapping[str, Any]], scenario: str, runs: Sequence[str], metric: str
) -> np.ndarray | None:
    """(runs, seeds) values of ``metric`` (SI) of the runs that ran on ``scenario``; None
    when none ran or the runs do not share their seeds."""
    rows, seeds = [], None
    for policy in runs:
        run_seeds, values = _values(records, scenario, policy, metric)
        if not values:
            continue
        if seeds is not None and run_seeds != seeds:
            return None
        seeds = run_seeds
        rows.append(values)
    return np.array(rows, dtype=np.float64) if rows else None


def _group_statistic(matrix: np.ndarray, can_be_infinite: bool) -> GroupStatistic:
    finite = int(np.isfinite(matrix).sum())
    runs, seeds = matrix.shape
    if can_be_infinite or finite < matrix.size:
        values = matrix.ravel()
        return GroupStatistic(runs, seeds, finite, float(np.median(values)),
                              float(values.min()), float(values.max()))  # fmt: skip
    low, high = bootstrap_interval(matrix)
    return GroupStatistic(runs, seeds, finite, iqm(matrix), low, high)


def group_metric(
    records: Sequence[Mapping[str, Any]], scenario: str, runs: Sequence[str], metric: str
) -> GroupStatistic | None:
    """The :class:`GroupStatistic` of ``metric`` of one policy's ``runs`` on ``scenario`` in
    the report's unit; None when none of them ran (or their seeds differ)."""
    info = metric_info(metric)
    matrix = _group_matrix(records, scenario, runs, metric)
    if matrix is None:
        return None
    return _group_statistic(matrix * info.scale, info.can_be_infinite)


def group_ratio(
    records: Sequence[Mapping[str, Any]], scenario: str, runs: Sequence[str], metric: str
) -> GroupStatistic | None:
    """The IQM of one policy's per-seed ratios to the baseline (:func:`paired_ratios`) over
    runs × seeds with its 95 % stratified-bootstrap interval; None where undefined."""
    matrix = _ratio_matrix(records, scenario, runs, metric)
    return None if matrix is None else _group_statistic(matrix, False)


def separated_best(stats: Mapping[str, GroupStatistic], better: str) -> str | None:
    """The policy whose 95 % interval lies entirely on the better side (``better``: "min" or
    "max") of every other policy's, if any; None with fewer than two policies or a policy of
    one value (no interval)."""
    if len(stats) < 2 or any(stat.n < 2 for stat in stats.values()):
        return None
    sign = 1.0 if better == "min" else -1.0
    winner = min(stats, key=lambda g: sign * stats[g].centre)
    top = stats[winner]
    for group, stat in stats.items():
        clear = top.high < stat.low if better == "min" else top.low > stat.high
        if group != winner and not clear:
            return None
    return winner


def answer_rows(
    records: Sequence[Mapping[str, Any]],
    scenarios: Sequence[str],
    policies_on: Mapping[str, Sequence[str]],
    primary: Mapping[str, str],
    excluded: Iterable[str] = (),
) -> list[dict[str, Any]]:
    """The report's answer: per scenario the best policy (group of runs) on the primary
    metric by its IQM over runs × seeds, among those that compete (all but
    :data:`ZERO_ACTION`, :data:`ORACLE` and the ``excluded`` runs, e.g. stale agents), its
    :class:`GroupStatistic` of the metric and of the ratio to the baseline, the runner-up and
    whether the best's interval is separated from every other competitor's (False with
    fewer than two seeds × runs or two competitors)."""
    excluded = set(excluded)
    out = []
    for scenario in scenarios:
        info = metric_info(primary[scenario])
        sign = 1.0 if info.better == "min" else -1.0
        stats = {}
        for group, runs in run_groups(policies_on[scenario]).items():
            if group in (ZERO_ACTION, ORACLE) or any(r in excluded for r in runs):
                continue
            stat = group_metric(records, scenario, runs, info.name)
            if stat is not None:
                stats[group] = (runs, stat)
        if not stats:
            continue
        ranked = sorted(stats, key=lambda g: sign * stats[g][1].centre)
        best, (runs, stat) = ranked[0], stats[ranked[0]]
        separated = separated_best({g: v for g, (_, v) in stats.items()}, info.better) == best
        out.append({
            "scenario": scenario,
            "metric": info,
            "best": best,
            "statistic": stat,
            "ratio": group_ratio(records, scenario, runs, info.name),
            "runner_up": ranked[1] if len(ranked) > 1 else None,
            "separated": separated,
        })  # fmt: skip
    return out
