"""``report.md`` and ``summary.csv``: a benchmark report a reader understands without the code.

Sections, in order: the answer (per scenario the best policy on its primary metric, its ratio
to the baseline and whether it is separated, one small table and ``summary.png``), what was
run (scenarios with their primary metric, one line per policy, seeds, model tier, command,
versions, commit), the metrics' glossary, how to read the numbers, the summary (per policy its
primary metric, ratio to the baseline, P(improvement) and normalised score), the headroom
table (per split × scenario the built-in controllers' primary metric and ratio to the
baseline), the robustness splits, then per scenario the detail table of every metric per
training run and its figures. A policy's training runs (``sac_A_s0..s2``,
:func:`heave_gym.benchmark.summary.run_groups`) are one policy (``sac_A``, IQM and interval over
runs × seeds) everywhere but in the per-scenario detail tables. The statistics' rules are those of
:mod:`heave_gym.benchmark.summary`. A stale agent (trained on another plant or scenario than
today's, :func:`heave_gym.benchmark.policies.agent_staleness`) says so in its policy line,
carries :data:`STALE_MARK` with a footnote in every table and is never marked best.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from heave_gym.benchmark.cells import env_id_of
from heave_gym.benchmark.policies import agent_staleness
from heave_gym.benchmark.summary import (
    INTERVAL_MEANING,
    METRICS,
    NORMALISED_SCORE,
    ORACLE,
    RATIO,
    RATIO_MEANING,
    SCORE_MEANING,
    ZERO_ACTION,
    GroupStatistic,
    aggregate_rows,
    answer_rows,
    best_policy,
    format_statistic,
    group_metric,
    metric_info,
    primary_metrics,
    ratio_aggregate,
    ratio_scores,
    run_groups,
    scenario_metrics,
    scenario_statistics,
    separated_best,
    split_records,
    summary_csv,
    summary_rows,
)
from heave_gym.evaluation import (
    BASELINE,
    NOT_A_GIT_CHECKOUT,
    UNPICKLED_NOTE,
    agent_metadata,
    needs_unpickling,
    write_atomic,
)
from heave_gym.evaluation.splits import DEFAULT_SPLITS, load_splits
from heave_gym.evaluation.statistics import format_interval, significant

__all__ = [
    "ANSWER_HEADER",
    "HEADROOM_POLICIES",
    "STALE_MARK",
    "answer_table",
    "group_description",
    "headroom_table",
    "policy_description",
    "render_report",
    "write_report",
]

STALE_MARK = "†"
"""Beside a stale agent's name in the tables (footnoted under each table)."""
STALE_FOOTNOTE = (
    f"{STALE_MARK} stale: trained on a different plant/scenario than today's (see its line "
    "under What was run); its numbers are not results on today's plant, and it is never "
    "marked best."
)

BUILTIN_DESCRIPTIONS = {
    ZERO_ACTION: "the zero action at every step: the crane holds still through its inner servo "
    "loops. It does not attempt the task; it is the normalised score's 0 and never marked best.",
    "analytic-nocomp": "the paper's controller without pendulum damping: tool-point tracking, "
    "redundancy resolution and valve feed-forward + PID, with the payload-angle LQR switched "
    "off.",
    BASELINE: "the full paper controller (the baseline): the same with the LQR that damps the "
    "payload swing. It is the normalised score's 1.",
    "lqr-kf": "the model-based reference: in x one full-state LQR on the tool-point error, its "
    "rate and the payload angle and rate, integrated into the velocity command, with a Kalman "
    "filter on the measured payload angle and rate; in y the paper's tracking; designed on the "
    "nominal rig (configs/controllers/lqr_kf.yaml, docs/model.md §11.3).",
    "analytic-oracle": "an oracle, not a baseline: the paper's controller redesigned at each "
    "episode start for the row's true plant (a split's or a randomised draw's rig, "
    "docs/protocol.md §5), which no agent can read; it shows what knowing the plant is worth.",
}
"""One line per built-in policy."""

FIGURE_CAPTIONS = {
    "summary": "Per scenario, left: the ratio of its primary metric to the analytic "
    "baseline's on the same seeds per policy (log axis, line at 1 = analytic, lower is "
    "better); right: the primary metric itself (dashed line: analytic); a scenario without "
    "the baseline shows the metric alone. Points: IQM over training runs × seeds; bars: 95 % "
    "stratified-bootstrap percentile interval. One colour per policy; the references keep "
    "theirs in every figure.",
    "series": "Time series of the first seed, one colour per policy and one line style and "
    "marker per training run (agents thin, the references over them, the analytic baseline "
    "on top): the tool point's global x and y against the reference (grey dotted), the "
    "payload angle q4 with the ±2° settling band (grey), the three spool positions (±1 = "
    "fully open) and, when the platform moves, its heave, surge and pitch.",
    "metrics": "Every metric per policy (points: IQM over training runs × seeds, bars: 95 % "
    "stratified-bootstrap percentile interval, which stays within the values' range; "
    "settling time: median with the range, k/n = values that settled, ∞ at the right edge "
    "= did not settle); an axis spanning decades is logarithmic.",
    "video": "the analytic baseline (left) beside the best agent by normalised score that is "
    "not stale, or without such agents the controller without pendulum damping (right), on "
    "the first seed, drawn by the env's renderer.",
    "learning": "Learning curves: per policy the deterministic evaluation return of its "
    "training runs, the mean over training seeds (line) and their range (band), against "
    "environment steps (left) and wall time of one core (right), with the analytic "
    "baseline's return on the same evaluation seeds (dashed).",
}


def policy_description(policy: str) -> str:
    """One line saying what ``policy`` is: a built-in, a shipped agent (from its
    metadata.json) or a saved model, and for a stale agent that it is stale and how to
    retrain it."""
    if policy in BUILTIN_DESCRIPTIONS:
        return BUILTIN_DESCRIPTIONS[policy]
    stale = agent_staleness(policy)
    warning = f" {STALE_MARK} {stale.note}." if stale is not None else ""
    if needs_unpickling(policy):  # the run passed --trust-pickled-agents, or it was refused
        warning += f" {UNPICKLED_NOTE[0].upper()}{UNPICKLED_NOTE[1:]}."
    metadata = agent_metadata(policy)
    if not metadata:
        return f"a saved Stable-Baselines3 model ({policy}) without metadata.json.{warning}"
    algo = str(metadata.get("algo", "?")).upper()
    env_id = metadata.get("env_id", "?")
    mode = (metadata.get("env_kwargs") or {}).get("action_mode", "toolpoint_velocity")
    steps = metadata.get("timesteps_done")
    wall = metadata.get("wall_time")
    budget = []
    if isinstance(steps, (int, float)):
        budget.append(f"{int(steps):,} steps".replace(",", " "))
    if isinstance(wall, (int, float)):
        budget.append(f"{wall / 60:.0f} min of wall time")
    trained = f", trained for {' in '.join(budget)}" if budget else ""
    return (
        f"a {_kind(algo)} trained on `{env_id}` in action mode `{mode}`"
        f"{trained} (its metadata.json); it runs only on its own scenario.{warning}"
    )


def _kind(algo: str) -> str:
    """What a trained policy of ``algo`` (upper case) is: heave_gym.rl.evolution's runs record
    algo ``cma-es``, a structured policy, not an SB3 agent."""
    if algo == "CMA-ES":
        return "CMA-ES structured (linear, filtered) policy"
    return f"Stable-Baselines3 {algo} agent"


def _stale_policies(policies: Sequence[str]) -> set[str]:
    return {policy for policy in policies if agent_staleness(policy) is not None}


def _shown(policy: str, stale: set[str]) -> str:
    """A policy's name in a table, with :data:`STALE_MARK` if it is stale."""
    return f"{policy} {STALE_MARK}" if policy in stale else policy


_SEED_FLAG = re.compile(r"--seed \d+")


def group_description(group: str, runs: Sequence[str]) -> str:
    """One line for a policy: a built-in's, or for the training runs of one agent
    (``sac_A_s0..s2``) what they are (algorithm, env, action mode, steps per run) and, if
    any is stale, :data:`STALE_MARK`, why and the command that retrains run k."""
    if len(runs) == 1:
        own = "" if runs[0] == group else f"run `{runs[0]}`: "
        return own + policy_description(runs[0])
    metadata = [agent_metadata(run) for run in runs]
    if not all(metadata):
        return f"{len(runs)} training runs of saved models without metadata.json"
    first = metadata[0]
    algo = str(first.get("algo", "?")).upper()
    mode = (first.get("env_kwargs") or {}).get("action_mode", "toolpoint_velocity")
    steps = [m.get("timesteps_done") for m in metadata]
    budget = ""
    if all(isinstance(v, (int, float)) for v in steps):
        low, high = (f"{int(v):,}".replace(",", " ") for v in (min(steps), max(steps)))
        budget = f", {low}–{high} steps per run" if low != high else f", {low} steps per run"
    names = ", ".join(f"`{run}`" for run in runs)
    line = (f"{len(runs)} training runs ({names}) of a {_kind(algo)} on "
            f"`{first.get('env_id', '?')}` in action mode `{mode}`{budget}; runs only on its "
            "own scenario.")  # fmt: skip
    notes = [agent_staleness(run) for run in runs]
    stale = [note for note in notes if note is not None]
    if stale:
        commits = ", ".join(dict.fromkeys(note.trained_commit for note in stale))
        command = _SEED_FLAG.sub("--seed <k>", stale[0].command)
        line += (f" {STALE_MARK} {len(stale)} of {len(runs)} runs stale: trained on a "
                 f"different plant/scenario ({stale[0].reason}; trained at {commits}); retrain "
                 f"run k with `{command}`.")  # fmt: skip
    return line


def _group_shown(group: str, runs: Sequence[str], stale: set[str]) -> str:
    """A policy's name in a grouped table, with :data:`STALE_MARK` if any of its runs is
    stale."""
    return f"{group} {STALE_MARK}" if any(run in stale for run in runs) else group


ANSWER_HEADER = "## The answer"
"""The report's first section: per scenario the best policy and by how much."""


def answer_table(records: Sequence[Mapping[str, Any]], config: Any, stale: set[str]) -> list[str]:
    """The answer as Markdown lines: per scenario the best policy on its primary metric
    (:func:`heave_gym.benchmark.summary.answer_rows`; stale agents, the zero action and the
    oracle do not compete), its IQM [95 % interval], its ratio to the baseline and whether it
    is separated from every other competitor."""
    primary = primary_metrics(config.scenarios)
    policies_on = {scenario: config.policies_on(scenario) for scenario in config.scenarios}
    rows = answer_rows(records, config.scenarios, policies_on, primary, stale)
    lines = [
        "| scenario | primary metric | best policy | its value [95 % CI] | ratio to analytic "
        "[95 % CI] | separated from the others? |",
        "|---|---|---|---|---|---|",
    ]
    answered = {row["scenario"]: row for row in rows}
    for scenario in config.scenarios:
        if scenario not in answered:
            label = metric_info(primary[scenario]).label
            lines.append(f"| {scenario} | {label} | – (no policy that competes ran: only the "
                         f"zero action, the oracle or stale agents) | – | – | – |")  # fmt: skip
            continue
        row = answered[scenario]
        info, stat, ratio = row["metric"], row["statistic"], row["ratio"]
        value = _group_value(stat, info)
        times = "– (no `analytic` run)"
        if ratio is not None:
            times = format_interval(ratio.centre, ratio.low, ratio.high, SCORE_RESOLUTION) + "×"
        if row["runner_up"] is None:
            separated = "– (no other competitor)"
        elif row["separated"]:
            separated = f"yes: its interval clears every other's (next: `{row['runner_up']}`)"
        elif stat.n < 2:
            separated = "no: one value, no interval"
        else:
            separated = f"no: its interval overlaps `{row['runner_up']}`'s"
        lines.append(f"| {row['scenario']} | {info.label} | `{row['best']}` | {value} | "
                     f"{times} | {separated} |")  # fmt: skip
    return lines


def _group_value(stat: GroupStatistic, info: Any) -> str:
    """A grouped statistic as a table cell: IQM [interval], or for a metric that can be
    infinite the median and "settled in k of n"."""
    if info.can_be_infinite:
        return f"{significant(stat.centre)} (settled in {stat.finite} of {stat.n})"
    return format_interval(stat.centre, stat.low, stat.high)


def _answer_section(records: Sequence[Mapping[str, Any]], config: Any, stale: set[str],
                    plots: Sequence[str]) -> list[str]:  # fmt: skip
    lines = [
        ANSWER_HEADER,
        "",
        "Per scenario, the best policy on its primary metric (IQM over training runs × seeds; "
        f"the zero action `{ZERO_ACTION}`, the oracle `{ORACLE}` and stale agents "
        f"({STALE_MARK}) do not compete), by how much against the paper's controller "
        f"`{BASELINE}` (the ratio m / m_analytic, lower is better) and whether its 95 % "
        "interval is clear of every other competitor's.",
        "",
        *answer_table(records, config, stale),
        "",
    ]
    if "summary.png" in plots:
        lines += ["![summary.png](summary.png)", "", f"*{FIGURE_CAPTIONS['summary']}*", ""]
    return lines


def _scenario_line(scenario: str, primary: str) -> str:
    from heave_gym.envs import load_scenario

    definition = load_scenario(scenario)
    return (
        f"- **{scenario}** (`{env_id_of(scenario)}`, {definition.duration:g} s): "
        f"{definition.description} Primary metric: {metric_info(primary).label}."
    )


def _provenance(config: Any, results: Mapping[str, Any]) -> list[str]:
    commit = results.get("git_commit") or NOT_A_GIT_CHECKOUT
    versions = ", ".join(f"{k} {v}" for k, v in (results.get("versions") or {}).items())
    command = " ".join(results.get("command") or []) or "(not recorded: called from Python)"
    tier = {
        "hydraulic": "the full hydraulic model (valves, chambers, oil stiffness) with the env's "
        "default sensor noise",
        "kinematic": "the kinematic model (steady-state actuators) with the env's default "
        "sensor noise",
    }.get(config.model, config.model)
    seeds = list(config.seeds)
    lines = [
        f"- **Seeds**: {seeds} (n = {len(seeds)} episodes per policy and scenario; the "
        "statistics are over these seeds).",
        f"- **Model tier**: `{config.model}`, {tier}.",
        f"- **Command**: `{command}`",
        f"- **Versions**: {versions}.",
        f"- **Git commit**: {commit if commit == NOT_A_GIT_CHECKOUT else f'`{commit}`'}.",
    ]
    if results.get("reused") is not None:
        lines.append(
            f"- Cells reused from an earlier run: {results['reused']} of {len(results['cells'])}."
        )
    return lines


def _glossary() -> list[str]:
    lines = [
        "## Metrics",
        "",
        "Per episode, from the env's true (noise-free) state; q4 is the payload angle from the "
        "downward vertical. ∞ (settling time only) means the payload was still outside ±2° "
        "when the episode ended.",
        "",
        "| metric | unit | better | definition |",
        "|---|---|---|---|",
    ]
    for info in METRICS:
        better = "lower" if info.better == "min" else "higher"
        unit = info.unit if info.unit != "-" else "dimensionless"
        definition = info.definition.replace("|", "\\|")  # a bare | splits a table cell
        lines.append(f"| {info.label} (`{info.name}`) | {unit} | {better} | {definition} |")
    lines.append(
        f"| normalised score (`{NORMALISED_SCORE}`) | dimensionless | higher | a scenario's "
        f"primary metric m mapped per seed to (m₀ − m) / (m₀ − m₁), m₀ and m₁ the means over "
        f"seeds of `{ZERO_ACTION}` and `{BASELINE}`: 0 = no better than doing nothing, 1 = as "
        f"good as the paper's controller, above 1 better than it, below 0 worse than doing "
        f"nothing |"
    )
    lines.append(
        f"| ratio to analytic (`{RATIO}`) | dimensionless | lower | a scenario's primary "
        f"metric m over `{BASELINE}`'s on the same split and seed, m / m_analytic (inverted for "
        f"a metric where more is better), IQM over runs × seeds: 0.2× = five times better than "
        f"the paper's controller, 1× = as good, 2× = twice as bad |"
    )
    return [*lines, ""]


def _reading(n_seeds: int) -> list[str]:
    return [
        "## How to read the numbers",
        "",
        f"- `mean ± h`: the mean over the {n_seeds} seed(s) and the half-width h of its 95 % "
        "Student-t confidence interval, printed to the digit the interval supports (h to two "
        "significant digits). `(exact)`: every seed gave the same value (a zero-width "
        "interval). With one seed there is no interval and values have three significant "
        "digits.",
        "- A policy's training runs (`sac_A_s0`, `sac_A_s1`, … of `sac_A`) are one policy in "
        "the answer, the summary, the headroom and robustness tables and the figures: IQM "
        "over runs × seeds with its 95 % stratified-bootstrap interval (seeds resampled, "
        "then runs within each seed), printed `IQM [low, high]`; only the per-scenario "
        "detail tables give each run's `mean ± h` over the seeds.",
        f"- The answer, the summary and every figure: {INTERVAL_MEANING}. A percentile "
        "interval lies within the range of the values resampled, so a quantity that cannot "
        "be negative (an error, a swing, a saturation share, a cost) never has one below 0. "
        "The Student-t `mean ± h` of the detail and headroom tables is symmetric and can "
        "reach below 0 for a skewed non-negative metric: it bounds the mean, not the values.",
        '- Settling time can be ∞, so it is given as the median over all seeds and "settled '
        'in k of n"; no mean is taken over the seeds that happened to settle.',
        f"- **Bold** marks the best policy of a column among those that attempt the task (all "
        f"but the zero action `{ZERO_ACTION}`), and only where its 95 % interval (for settling: "
        f"the seeds' range) does not overlap that of any other such policy; ties and "
        f"single-seed runs mark nothing. A stale agent ({STALE_MARK}: trained on another "
        f"plant or scenario than today's) is never marked and does not compete.",
        "- `results.csv`: every metric per policy × scenario × seed in SI units (m, rad and "
        "degrees as named, s, J); `summary.csv`: these tables' statistics per policy × "
        "scenario × metric in the report's units (column `unit`), with n, the seeds with a "
        "finite value, mean, interval, median and range, the ratio to the baseline as metric "
        f"`{RATIO}:<primary metric>` and the normalised score as metric "
        f"`{NORMALISED_SCORE}:<primary metric>`.",
        f"- The headline comparison is the {RATIO_MEANING}.",
        f"- The {SCORE_MEANING}.",
        "",
    ]


def _summary_table(
    records: Sequence[Mapping[str, Any]],
    results: Mapping[str, Any],
    config: Any,
    primary: Mapping[str, str],
    stale: set[str],
) -> list[str]:
    split = next(iter(getattr(config, "splits", DEFAULT_SPLITS)))
    aggregates = {
        (row["scenario"], row["policy"]): row
        for row in results.get("splits", {}).get(split, {}).get("aggregates", [])
    }
    if not aggregates:  # results without the aggregates (rendered from bare cells)
        policies_on = {scenario: config.policies_on(scenario) for scenario in config.scenarios}
        aggregates = {(row["scenario"], row["policy"]): row for row in
                      aggregate_rows(records, config.scenarios, policies_on, primary)}  # fmt: skip
    lines = [
        "## Summary",
        "",
        "Per scenario and policy (its training runs together): the primary metric, the "
        "ratio to the baseline and the normalised score, each as IQM [95 % stratified-"
        "bootstrap interval] over runs × seeds, and P(improvement over analytic).",
        "",
        f"- {RATIO_MEANING[0].upper()}{RATIO_MEANING[1:]}.",
        f"- {SCORE_MEANING[0].upper()}{SCORE_MEANING[1:]}.",
        "",
        "| scenario | policy | runs × seeds | primary metric | ratio to analytic [95 % CI] "
        "| P(improvement) | normalised score [95 % CI] |",
        "|---|---|---|---|---|---|---|",
    ]
    notes = []
    for scenario in config.scenarios:
        info = metric_info(primary[scenario])
        groups = run_groups(config.policies_on(scenario))
        stats = {g: group_metric(records, scenario, runs, info.name) for g, runs in groups.items()}
        stats = {g: stat for g, stat in stats.items() if stat is not None}
        if not any((scenario, g) in aggregates for g in stats):
            notes.append(f"No ratio or normalised score on {scenario}: the references "
                         f"`{ZERO_ACTION}` and `{BASELINE}` did not both run.")  # fmt: skip
        competing = {
            g: s
            for g, s in stats.items()
            if g not in (ZERO_ACTION, ORACLE) and not set(groups[g]) & stale
        }
        best = separated_best(competing, info.better)
        for group, stat in stats.items():
            value = _group_value(stat, info)
            if group == best:
                value = f"**{value}**"
            row = aggregates.get((scenario, group))
            ratio = better = score = "–"
            if row is not None:
                score = format_interval(row["iqm"], row["iqm_low"], row["iqm_high"],
                                        SCORE_RESOLUTION)  # fmt: skip
                better = f"{row['improvement']:.2f}"
                if row.get("ratio") is not None:
                    ratio = format_interval(row["ratio"], row["ratio_low"], row["ratio_high"],
                                            SCORE_RESOLUTION) + "×"  # fmt: skip
            lines.append(f"| {scenario} | {_group_shown(group, groups[group], stale)} | "
                         f"{stat.runs} × {stat.seeds} | {info.label}: {value} | {ratio} | "
                         f"{better} | {score} |")  # fmt: skip
    lines.append("")
    if stale & {p for s in config.scenarios for p in config.policies_on(s)}:
        lines += [STALE_FOOTNOTE, ""]
    lines += [*notes, ""] if notes else []
    return lines


def _scenario_section(
    records: Sequence[Mapping[str, Any]],
    config: Any,
    scenario: str,
    primary: str,
    plots: Sequence[str],
    stale: set[str],
) -> list[str]:
    from heave_gym.envs import load_scenario

    definition = load_scenario(scenario)
    policies = config.policies_on(scenario)
    table = scenario_statistics(records, scenario, policies)
    shown = scenario_metrics(scenario)
    dropped = [info.label for info in METRICS if info not in shown]
    note = (
        f" Not shown: {', '.join(dropped)} (the payload starts at an angle, so it is that "
        "angle for every policy; `results.csv` keeps it)."
        if dropped
        else ""
    )
    lines = [
        f"## Scenario {scenario}",
        "",
        f"{definition.description} Primary metric: {metric_info(primary).label}. Episode: "
        f"{definition.duration:g} s.{note}",
        "",
        "Detail per training run (each run of an agent its own row): mean ± 95 % Student-t "
        "interval over the seeds.",
        "",
        "| policy | " + " | ".join(info.label for info in shown) + " |",
        "|" + "---|" * (len(shown) + 1),
    ]
    fresh = [p for p in table if p not in stale]
    best = {info.name: best_policy({p: table[p][info.name] for p in fresh}, info) for info in shown}
    for policy in table:
        cells = []
        for info in shown:
            text = format_statistic(table[policy][info.name], info)
            cells.append(f"**{text}**" if best[info.name] == policy else text)
        lines.append(f"| {_shown(policy, stale)} | " + " | ".join(cells) + " |")
    lines.append("")
    if stale & set(table):
        lines += [STALE_FOOTNOTE, ""]
    video = f"video_{scenario}.gif"
    if video in plots:
        lines += [f"Video: [{video}]({video}), {FIGURE_CAPTIONS['video']}", ""]
    for kind in ("series", "metrics"):
        name = f"{kind}_{scenario}.png"
        if name in plots:
            lines += [f"![{name}]({name})", "", f"*{FIGURE_CAPTIONS[kind]}*", ""]
    return lines


SCORE_RESOLUTION = 1e-6
"""A normalised score's interval narrower than this (a millionth of the baseline's gain over
the zero action) is seed-to-seed float noise of a policy that ignores the noisy observation:
printed as exact."""


def _splits_section(
    results: Mapping[str, Any], splits: Sequence[str], stale: set[str]
) -> list[str]:
    """Per robustness split the RL-benchmark statistics of the normalised score of each
    scenario's primary metric (docs/protocol.md §4-5); a group of runs is marked stale when
    any of its runs is."""
    defined = load_splits()
    lines = [
        "## Robustness splits",
        "",
        "Every policy, the baseline included, ran on each split. Per split × scenario × "
        "policy: the IQM of the ratio of the scenario's primary metric to the baseline's on "
        "the same seeds (lower is better, 0.2× = five times better) with its 95 % stratified "
        "bootstrap interval; the interquartile mean (IQM) of the normalised score of the "
        "scenario's primary metric over training runs × evaluation seeds, with its 95 % stratified "
        "bootstrap interval (seeds resampled, then runs within each seed), and the "
        "probability of improvement P(policy > analytic): the chance that a run of the "
        "policy scores more than the baseline on the same seed (0.5 = no difference), with "
        "its 95 % interval. The score is normalised with the split's own zero-action and "
        "baseline means; a policy named `<algo>_<scenario>_s<k>` is run k of `<algo>_<scenario>`."
        " The per-scenario tables after the summary are the "
        f"`{splits[0]}` split.",
        "",
    ]
    for split in splits:
        rows = results.get("splits", {}).get(split, {}).get("aggregates", [])
        description = defined[split].description if split in defined else ""
        lines += [f"### Split `{split}`", "", f"{description}.", ""]
        if not rows:
            lines += ["No score: a reference policy (`none`, `analytic`) did not run.", ""]
            continue
        lines += [
            "| scenario | policy | runs × seeds | IQM ratio to analytic [95 % CI] | "
            "IQM normalised score [95 % CI] | P(improvement over analytic) [95 % CI] |",
            "|---|---|---|---|---|---|",
        ]
        for row in rows:
            score = format_interval(row["iqm"], row["iqm_low"], row["iqm_high"], SCORE_RESOLUTION)
            ratio = "–"
            if row.get("ratio") is not None:
                ratio = format_interval(
                    row["ratio"], row["ratio_low"], row["ratio_high"], SCORE_RESOLUTION
                )
                ratio += "×"
            better = format_interval(
                row["improvement"], row["improvement_low"], row["improvement_high"]
            )
            group = row["policy"]
            runs_stale = any(p == group or p.startswith(f"{group}_s") for p in stale)
            shown = f"`{group}` {STALE_MARK}" if runs_stale else f"`{group}`"
            lines.append(f"| {row['scenario']} | {shown} | {row['runs']} × "
                         f"{row['episodes']} | {ratio} | {score} | {better} |")  # fmt: skip
        lines.append("")
    return lines


HEADROOM_POLICIES = ("none", "analytic-nocomp", "analytic", "lqr-kf", "analytic-oracle")
"""The built-in controllers of the headroom table, from doing nothing to the oracle."""


def headroom_table(
    records: Sequence[Mapping[str, Any]], scenarios: Sequence[str], splits: Sequence[str]
) -> list[str]:
    """The headroom table (issue 28) as Markdown lines: per scenario × split, for each of
    :data:`HEADROOM_POLICIES` that ran, the primary metric (mean ± 95 % interval over seeds)
    and its ratio to the baseline's on the same seeds (IQM [95 % bootstrap interval]); empty
    when none of them ran."""
    primary = primary_metrics(scenarios)
    present = [p for p in HEADROOM_POLICIES if any(r["policy"] == p for r in records)]
    if not present:
        return []
    lines = [
        "| scenario | split | primary metric | " + " | ".join(f"`{p}`" for p in present) + " |",
        "|---|---|---|" + "---|" * len(present),
    ]
    for scenario in scenarios:
        info = metric_info(primary[scenario])
        for split in splits:
            subset = split_records(records, split)
            table = scenario_statistics(subset, scenario, present)
            if not table:
                continue
            ratios, _ = ratio_scores(subset, scenario, info.name, list(table))
            cells = []
            for policy in present:
                if policy not in table:
                    cells.append("–")
                    continue
                text = format_statistic(table[policy][info.name], info)
                if policy in ratios:
                    centre, low, high, _ = ratio_aggregate(ratios[policy])
                    text += f"; {format_interval(centre, low, high, SCORE_RESOLUTION)}×"
                cells.append(text)
            lines.append(f"| {scenario} | {split} | {info.label} | " + " | ".join(cells) + " |")
    return lines


def _headroom_section(results: Mapping[str, Any], config: Any, splits: Sequence[str]) -> list[str]:
    lines = headroom_table(results["cells"], config.scenarios, splits)
    if not lines:
        return []
    return [
        "## Headroom",
        "",
        "How far the built-in controllers are from each other and from the model-based "
        "reference, per scenario and split: the primary metric (mean ± 95 % interval over "
        "seeds; `none` does nothing, `analytic-nocomp` tracks without damping, `analytic` is "
        "the paper's controller, `lqr-kf` the model-based reference, `analytic-oracle` the "
        "paper's controller redesigned for each episode's true plant) and, after the "
        f"semicolon, its {RATIO_MEANING} (IQM [95 % bootstrap interval]).",
        "",
        *lines,
        "",
    ]


def render_report(config: Any, results: Mapping[str, Any], plots: Sequence[str]) -> str:
    """The Markdown report of a benchmark run (``results`` as
    :func:`heave_gym.benchmark.statistics.results_document` writes it); ``plots`` are the PNG
    names written."""
    splits = tuple(getattr(config, "splits", DEFAULT_SPLITS))
    records = split_records(results["cells"], splits[0])  # the first split's tables
    primary = primary_metrics(config.scenarios)
    stale = _stale_policies(config.policies)
    headroom = _headroom_section(results, config, splits)
    sections = ["The answer", "What was run", "Metrics", "How to read the numbers", "Summary",
                *(["Headroom"] if headroom else []), "Robustness splits"]  # fmt: skip
    sections += [f"Scenario {s}" for s in config.scenarios]
    sections += ["Learning curves"] if "learning_curves.png" in plots else []
    anchors = [f"[{s}](#{s.lower().replace(' ', '-')})" for s in sections]
    groups = run_groups(config.policies)
    lines = [
        "# heave_gym benchmark report",
        "",
        "Contents: " + " · ".join(anchors),
        "",
        *_answer_section(records, config, stale, plots),
        "## What was run",
        "",
        f"Scenarios ({len(config.scenarios)}):",
        "",
        *(_scenario_line(s, primary[s]) for s in config.scenarios),
        "",
        f"Policies ({len(groups)}; a policy's training runs `<name>_s<k>` are one policy):",
        "",
        *(f"- `{g}`: {group_description(g, runs)}" for g, runs in groups.items()),
        "",
        *_provenance(config, results),
        "",
        *_glossary(),
        *_reading(len(config.seeds)),
        *_summary_table(records, results, config, primary, stale),
        *headroom,
        *_splits_section(results, splits, stale),
    ]
    for scenario in config.scenarios:
        lines += _scenario_section(records, config, scenario, primary[scenario], plots, stale)
    if "learning_curves.png" in plots:
        lines += [
            "## Learning curves",
            "",
            "![learning_curves.png](learning_curves.png)",
            "",
            f"*{FIGURE_CAPTIONS['learning']}*",
            "",
        ]
    return "\n".join(lines)


def write_report(config: Any, results: Mapping[str, Any], plots: Sequence[str], out: Path) -> None:
    """Write ``report.md`` and ``summary.csv`` (its column ``stale`` True for a stale agent's
    rows) into ``out`` (atomically)."""
    primary = primary_metrics(config.scenarios)
    policies_on = {scenario: config.policies_on(scenario) for scenario in config.scenarios}
    rows = summary_rows(results["cells"], config.scenarios, policies_on, primary)
    stale = _stale_policies(config.policies)
    for row in rows:
        row["stale"] = row["policy"] in stale
    write_atomic(Path(out) / "summary.csv", summary_csv(rows).encode())
    write_atomic(Path(out) / "report.md", render_report(config, results, plots).encode())
