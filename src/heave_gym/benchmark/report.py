"""``report.md`` and ``summary.csv``: a benchmark report a reader understands without the code.

Sections, in order: what was run (scenarios with their primary metric, policies, seeds, model
tier, command, versions, commit), the metrics' glossary, how to read the numbers, the summary
(ratio to the baseline and normalised score of each scenario's primary metric, one table and
``summary.png``), the headroom table (per split × scenario the built-in controllers' primary
metric and ratio to the baseline), then per
scenario the table of every metric and its figures. The statistics' rules are those of
:mod:`heave_gym.benchmark.summary`. A stale agent (trained on another plant or scenario than
today's, :func:`heave_gym.benchmark.policies.agent_staleness`) says so in its policy line,
carries :data:`STALE_MARK` with a footnote in every table and is never marked best.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from heave_gym.benchmark.policies import agent_staleness
from heave_gym.benchmark.summary import (
    METRICS,
    NORMALISED_SCORE,
    RATIO,
    RATIO_MEANING,
    SCORE,
    SCORE_MEANING,
    ZERO_ACTION,
    best_policy,
    format_estimate,
    format_statistic,
    metric_info,
    normalised_scores,
    primary_metrics,
    ratio_aggregate,
    ratio_scores,
    scenario_metrics,
    scenario_statistics,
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
from heave_gym.evaluation.statistics import format_interval

__all__ = [
    "HEADROOM_POLICIES",
    "STALE_MARK",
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
    "summary": "Left: ratio of each scenario's primary metric to the analytic baseline's on the "
    "same seeds per policy (log axis; points: IQM over seeds, bars: 95 % bootstrap interval; "
    "line at 1 = analytic, lower is better). Right: normalised score (points: mean over seeds, "
    "bars: 95 % Student-t interval; dashed line at 0 = zero action, solid line at 1 = "
    "analytic).",
    "series": "Time series of the first seed, one line style and colour per policy: the tool "
    "point's global x and y against the reference (black dotted), the payload angle q4 with "
    "the ±2° settling band (grey), the three spool positions (±1 = fully open) and, when the "
    "platform moves, its heave once.",
    "metrics": "Every metric per policy (points: mean, bars: 95 % Student-t interval; settling "
    "time: median with the seeds' range, k/n = seeds that settled, ∞ at the right edge = "
    "did not settle); an axis spanning decades is logarithmic.",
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
        f"a Stable-Baselines3 {algo} agent trained on `{env_id}` in action mode `{mode}`"
        f"{trained} (its metadata.json); it runs only on its own scenario.{warning}"
    )


def _stale_policies(policies: Sequence[str]) -> set[str]:
    return {policy for policy in policies if agent_staleness(policy) is not None}


def _shown(policy: str, stale: set[str]) -> str:
    """A policy's name in a table, with :data:`STALE_MARK` if it is stale."""
    return f"{policy} {STALE_MARK}" if policy in stale else policy


def _scenario_line(scenario: str, primary: str) -> str:
    from heave_gym.benchmark.run import env_id_of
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
    config: Any,
    primary: Mapping[str, str],
    stale: set[str],
) -> list[str]:
    lines = [
        "## Summary",
        "",
        "Per scenario, its primary metric (mean ± 95 % interval over seeds), the ratio to "
        "the baseline (IQM [95 % bootstrap interval], P(improvement over analytic)) and the "
        "normalised score (mean ± 95 % interval) per policy.",
        "",
        f"- {RATIO_MEANING[0].upper()}{RATIO_MEANING[1:]}.",
        f"- {SCORE_MEANING[0].upper()}{SCORE_MEANING[1:]}.",
        "",
        "| scenario | policy | primary metric | ratio to analytic [95 % CI] | P(improvement) "
        "| normalised score |",
        "|---|---|---|---|---|---|",
    ]
    notes = []
    for scenario in config.scenarios:
        info = metric_info(primary[scenario])
        policies = config.policies_on(scenario)
        table = scenario_statistics(records, scenario, policies)
        scores, reason = normalised_scores(records, scenario, info.name, policies)
        if reason:
            notes.append(f"No normalised score on {scenario}: {reason}.")
        ratios, ratio_reason = ratio_scores(records, scenario, info.name, policies)
        if ratio_reason and not ratios:
            notes.append(f"No ratio to the baseline on {scenario}: {ratio_reason}.")
        fresh = [p for p in table if p not in stale]
        metric_best = best_policy({p: table[p][info.name] for p in fresh}, info)
        fresh_scores = {p: score for p, score in scores.items() if p not in stale}
        score_best = best_policy(fresh_scores, SCORE) if fresh_scores else None
        for policy in table:
            value = format_statistic(table[policy][info.name], info)
            if policy == metric_best:
                value = f"**{value}**"
            score = "–"
            if policy in scores:
                score = format_estimate(scores[policy].mean, scores[policy].half_width)
            if policy == score_best:
                score = f"**{score}**"
            ratio, better = "–", "–"
            if policy in ratios:
                centre, low, high, chance = ratio_aggregate(ratios[policy])
                ratio = format_interval(centre, low, high, SCORE_RESOLUTION) + "×"
                better = f"{chance:.2f}"
            lines.append(
                f"| {scenario} | {_shown(policy, stale)} | {info.label}: {value} | {ratio} "
                f"| {better} | {score} |"
            )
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
            lines += [f"![{FIGURE_CAPTIONS[kind]}]({name})", "", f"*{FIGURE_CAPTIONS[kind]}*", ""]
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
    records = split_records(results["cells"], splits[0])  # the tables below the summary
    primary = primary_metrics(config.scenarios)
    stale = _stale_policies(config.policies)
    headroom = _headroom_section(results, config, splits)
    sections = ["What was run", "Metrics", "How to read the numbers", "Robustness splits",
                *(["Headroom"] if headroom else []), "Summary"]  # fmt: skip
    sections += [f"Scenario {s}" for s in config.scenarios]
    sections += ["Learning curves"] if "learning_curves.png" in plots else []
    anchors = [f"[{s}](#{s.lower().replace(' ', '-')})" for s in sections]
    lines = [
        "# heave_gym benchmark report",
        "",
        "Contents: " + " · ".join(anchors),
        "",
        "## What was run",
        "",
        f"Scenarios ({len(config.scenarios)}):",
        "",
        *(_scenario_line(s, primary[s]) for s in config.scenarios),
        "",
        "Policies:",
        "",
        *(f"- `{p}`: {policy_description(p)}" for p in config.policies),
        "",
        *_provenance(config, results),
        "",
        *_glossary(),
        *_reading(len(config.seeds)),
        *_splits_section(results, splits, stale),
        *headroom,
        *_summary_table(records, config, primary, stale),
    ]
    if "summary.png" in plots:
        lines += [
            f"![{FIGURE_CAPTIONS['summary']}](summary.png)",
            "",
            f"*{FIGURE_CAPTIONS['summary']}*",
            "",
        ]
    for scenario in config.scenarios:
        lines += _scenario_section(records, config, scenario, primary[scenario], plots, stale)
    if "learning_curves.png" in plots:
        lines += [
            "## Learning curves",
            "",
            f"![{FIGURE_CAPTIONS['learning']}](learning_curves.png)",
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
