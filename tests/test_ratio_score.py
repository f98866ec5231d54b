"""The uncapped headline score (issue 28): the ratio of the primary metric to the baseline's on
the same split and seeds, IQM over runs × seeds, lower is better; beside it the capped 0-1
normalised score, which only says whether a policy does the task."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from heave_gym.benchmark.summary import (
    METRICS,
    NORMALISED_SCORE,
    RATIO,
    aggregate_rows,
    normalised_scores,
    paired_ratios,
    ratio_aggregate,
    summary_rows,
)

METRIC = "residual_pendulum_angle_deg"
SEEDS = range(1000, 1010)


def _records() -> list[dict[str, Any]]:
    """The zero action far off (30°), the baseline near zero (0.5° ± noise), a policy five times
    better on every seed, and three runs of an agent twice as bad as the baseline."""
    rng = np.random.default_rng(0)
    base = 0.5 + 0.05 * rng.standard_normal(len(SEEDS))
    rows = []
    for k, seed in enumerate(SEEDS):
        values = {"none": 30.0, "analytic": base[k], "better": base[k] / 5.0}
        values.update({f"agent_A_s{run}": 2.0 * base[k] * (1 + 0.01 * run) for run in range(3)})
        for policy, value in values.items():
            others = {info.name: 1.0 for info in METRICS}  # the table's other columns
            rows.append({"policy": policy, "scenario": "A", "seed": seed, "model": "hydraulic",
                         "split": "nominal", **others, METRIC: float(value)})  # fmt: skip
    return rows


def test_five_times_better_reads_one_fifth_not_one() -> None:
    records = _records()
    seeds, ratios = paired_ratios(records, "A", "better", METRIC)  # type: ignore[misc]
    assert seeds == list(SEEDS) and np.allclose(ratios, 0.2)
    centre, low, high, chance = ratio_aggregate(ratios)
    assert centre == pytest.approx(0.2) and low == pytest.approx(0.2) and high == pytest.approx(0.2)
    assert chance == 1.0
    # the capped score barely moves: about 1.02 for a five times better policy
    scores, _ = normalised_scores(records, "A", METRIC, ["better"])
    assert 1.0 < scores["better"].mean < 1.03


def test_aggregates_carry_the_ratio_over_runs_and_seeds() -> None:
    records = _records()
    policies = ["none", "analytic", "better", *(f"agent_A_s{r}" for r in range(3))]
    rows = {r["policy"]: r for r in aggregate_rows(records, ["A"], {"A": policies}, {"A": METRIC})}
    assert rows["analytic"]["ratio"] == pytest.approx(1.0)
    assert rows["better"]["ratio"] == pytest.approx(0.2)
    agent = rows["agent_A"]
    assert (agent["runs"], agent["episodes"]) == (3, len(SEEDS))
    assert agent["ratio_low"] <= agent["ratio"] <= agent["ratio_high"]
    assert 1.99 < agent["ratio"] < 2.03  # IQM of 2.00, 2.02, 2.04 per seed
    assert rows["none"]["ratio"] > 40  # 30° over ≈ 0.5°
    # the summary rows hold both, one metric each
    csv_rows = summary_rows(records, ["A"], {"A": policies}, {"A": METRIC})
    names = {r["metric"] for r in csv_rows if r["policy"] == "better"}
    assert {f"{RATIO}:{METRIC}", f"{NORMALISED_SCORE}:{METRIC}"} <= names


def test_ratio_is_undefined_where_it_must_be() -> None:
    records = _records()
    assert isinstance(paired_ratios(records, "A", "better", "settling_time"), str)  # can be ∞
    without_baseline = [r for r in records if r["policy"] != "analytic"]
    reason = paired_ratios(without_baseline, "A", "better", METRIC)
    assert isinstance(reason, str) and "baseline" in reason


def test_the_headroom_table_has_a_row_per_scenario_and_split() -> None:
    from heave_gym.benchmark.report import headroom_table

    records = _records()
    records += [{**r, "split": "ood"} for r in records]
    lines = headroom_table(records, ["A"], ["nominal", "ood"])
    assert lines[0].startswith("| scenario | split | primary metric | `none` | `analytic` |")
    rows = [line for line in lines[2:] if line.startswith("| A |")]
    assert [row.split(" | ")[1] for row in rows] == ["nominal", "ood"]
    assert all("; 1 (exact)×" in row for row in rows)  # the baseline against itself
    assert headroom_table([r for r in records if r["policy"] == "better"], ["A"], ["nominal"]) == []
