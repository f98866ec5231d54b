"""Each scenario's primary metric orders the zero action, the paper's controller without and
with compensation and the model-based reference as their physics differ (issue 28): wherever
two differ by ≥ 10 %, their ratios to the baseline on the same seeds (IQM with the 95 %
stratified-bootstrap interval, the benchmark's headline statistic) do not overlap. The ratio is
paired by seed, so the sea state drawn per seed (SeaState, Vessel), which moves every policy's
metric alike, does not widen it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.benchmark.summary import ratio_aggregate
from heave_gym.envs import ENV_IDS, load_scenario
from heave_gym.evaluation import builtin_factory
from heave_gym.evaluation.rollout import evaluate

POLICIES = ("none", "analytic-nocomp", "analytic", "lqr-kf")
SEEDS = list(range(1000, 1010))
SEPARATION = 0.10


@pytest.mark.parametrize("scenario", ["A", "B", "C", "SeaState", "Vessel"])
def test_primary_metric_separates_the_builtins_and_the_reference(scenario: str) -> None:
    primary = load_scenario(scenario).primary_metric
    values = {
        name: np.array(
            [
                getattr(m, primary)
                for m in evaluate(builtin_factory(name), ENV_IDS[scenario], {}, SEEDS)
            ]
        )
        for name in POLICIES
    }
    intervals = {}
    for name, v in values.items():
        _, low, high, _ = ratio_aggregate(v / values["analytic"])
        intervals[name] = (low, high)
    compared = 0
    for a, b in itertools.combinations(POLICIES, 2):
        ma, mb = values[a].mean(), values[b].mean()
        if abs(ma - mb) < SEPARATION * max(ma, mb):
            continue
        compared += 1
        (la, ha), (lb, hb) = intervals[a], intervals[b]
        assert ha < lb or hb < la, (scenario, a, b, intervals)
    assert compared >= 3, (scenario, {k: v.mean() for k, v in values.items()})
    # the baseline damps: it beats doing nothing by far on every scenario
    assert values["analytic"].mean() * 3.0 < values["none"].mean()
