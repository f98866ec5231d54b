"""The reward ranks what each scenario asks for, and ending an episode early never pays
(issue 15; the reward terms are heave_gym.envs.layouts.REWARD_TERMS)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from heave_gym.benchmark.policies import SCENARIO_OF_ID
from heave_gym.envs import HeaveCraneEnv, load_scenario
from heave_gym.evaluation import builtin_factory
from heave_gym.metrics import episode_metrics, record_episode

PUSH = np.array([1.0, 1.0])  # full tool-point speed up and out: the error grows until it ends


def _returns(env: gym.Env, steps: int) -> tuple[list[float], bool]:
    env.reset(seed=0)
    rewards, terminated = [], False
    for _ in range(steps):
        _, reward, terminated, truncated, _ = env.step(PUSH)
        rewards.append(reward)
        if terminated or truncated:
            break
    return rewards, terminated


def test_no_step_reward_is_negative_with_the_floor_and_some_are_without() -> None:
    env = HeaveCraneEnv("A", model="kinematic")
    rewards, _ = _returns(env, 300)
    assert min(rewards) >= 0.0
    off = HeaveCraneEnv("A", model="kinematic", reward_weights={"floor": 0.0})
    raw, _ = _returns(off, 300)
    assert min(raw) < 0.0  # the 45° release alone is worth less than nothing without it


@pytest.mark.parametrize("floor", [1.0, 0.0])
def test_driving_into_termination_never_beats_surviving_with_the_same_errors(floor: float) -> None:
    """The same actions on two envs that differ only in the error that ends the episode: the
    one that survives sees the same states up to the other's end, then keeps going."""
    weights = {"floor": floor}
    ending = HeaveCraneEnv("A", model="kinematic", reward_weights=weights,
                           max_tool_point_error=0.2)  # fmt: skip
    ended, terminated = _returns(ending, 1000)
    assert terminated, "the push should drive the tool point past max_tool_point_error"
    surviving = HeaveCraneEnv("A", model="kinematic", reward_weights=weights,
                              max_tool_point_error=5.0)  # fmt: skip
    survived, still_terminated = _returns(surviving, len(ended) + 100)
    assert not still_terminated
    np.testing.assert_allclose(survived[: len(ended)], ended)  # the same errors until the end
    if floor:
        assert sum(survived) >= sum(ended)
    else:  # without the floor, ending early paid: this is what the floor removes
        assert sum(survived) < sum(ended)


SEPARATION = 0.10
"""Pairs whose primary metric differs by less than this (relative) are not ranked: within it,
the measured differences (SeaState: zero action vs analytic-nocomp RMS q4, 5 %; before issue
12, C's RMS error, analytic-nocomp 1.63 mm vs analytic 1.75 mm) cannot be ranked by any
weighting of the quadratic terms together with SeaState's angle (docs/protocol.md §3). Since
issue 12 the zero action and analytic-nocomp leave A's and C's payload swinging alike (residual
35.6° vs 35.7°, 4.81° vs 4.74° RMS, seed 1000): not ranked either."""


@pytest.mark.parametrize("env_id", list(SCENARIO_OF_ID))
def test_return_ranks_the_builtins_like_the_primary_metric(env_id: str) -> None:
    primary = load_scenario(SCENARIO_OF_ID[env_id]).primary_metric
    results = {}
    for name in ("none", "analytic-nocomp", "analytic"):
        env = gym.make(env_id)
        try:
            metrics = episode_metrics(record_episode(env, builtin_factory(name)(env), seed=1000))
        finally:
            env.close()
        results[name] = (metrics.episode_return, getattr(metrics, primary))
    names = list(results)
    ranked = 0
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (return_a, metric_a), (return_b, metric_b) = results[a], results[b]
            if abs(metric_a - metric_b) < SEPARATION * max(abs(metric_a), abs(metric_b)):
                continue
            ranked += 1
            # every primary metric is "less is better"
            assert (return_a > return_b) == (metric_a < metric_b), (a, b, results)
    assert ranked >= 2, results  # the zero action is always separated from the baseline


# --- issue 28: the return over a family of controllers, against the primary metric ---------------
FAMILY: dict[str, dict | None] = {
    "none": None,
    "analytic-nocomp": None,
    "analytic": None,
    "lqr-kf": None,
    "tracking.kp x0.5": {"tracking": {"kp": 1.0}},
    "tracking.kp x2": {"tracking": {"kp": 4.0}},
    "lqr.accel_max 0.3": {"lqr": {"accel_max": 0.3}},
    "lqr.filter_hz 0.5": {"lqr": {"filter_hz": 0.5}},
}
"""Eight controllers per scenario: the built-ins, the reference and weakened variants of the
paper's controller (``AnalyticController(env, analytic={...})``)."""
FAMILY_SEEDS = [1000, 1001, 1002, 1003, 1004]
KNOWN_MISRANKED: dict[str, set[tuple[str, str]]] = {}
"""The pairs the return still orders against the primary metric: none since the ``payload``
term and the wider ``stillness`` bonus (docs/protocol.md §3; on the round-3 plant, before them,
A and B each misranked ``tracking.kp`` x2 against the 0.5 Hz payload filter). Kept so that a
known exception is stated, not skipped, if a change of the plant brings one back."""


def _family(
    scenario: str, names: tuple[str, ...] = tuple(FAMILY)
) -> dict[str, tuple[float, float]]:
    """Per controller ``names`` of :data:`FAMILY` (mean return, mean primary metric) over the
    seeds."""
    from heave_gym.controllers import AnalyticController
    from heave_gym.envs import ENV_IDS
    from heave_gym.evaluation.rollout import evaluate

    primary = load_scenario(scenario).primary_metric
    out = {}
    for name in names:
        overrides = FAMILY[name]
        if overrides is None:
            policy = builtin_factory(name)
        else:
            policy = lambda env, o=overrides: AnalyticController(env, analytic=o)  # noqa: E731
        runs = evaluate(policy, ENV_IDS[scenario], {}, FAMILY_SEEDS)
        out[name] = (
            float(np.mean([m.episode_return for m in runs])),
            float(np.mean([getattr(m, primary) for m in runs])),
        )
    return out


def _misranked(results: dict[str, tuple[float, float]]) -> set[tuple[str, str]]:
    """Pairs whose primary metric differs by ≥ SEPARATION and whose return orders them the
    other way (every primary metric is "less is better")."""
    names = list(results)
    bad = set()
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (return_a, metric_a), (return_b, metric_b) = results[a], results[b]
            if abs(metric_a - metric_b) < SEPARATION * max(abs(metric_a), abs(metric_b)):
                continue
            if (return_a > return_b) != (metric_a < metric_b):
                bad.add((a, b))
    return bad


@pytest.mark.parametrize("scenario", ["A", "B", "C", "SeaState", "Vessel"])
def test_return_ranks_a_family_of_controllers_like_the_primary_metric(scenario: str) -> None:
    """Every pair of the eight controllers whose primary metric differs by ≥ 10 % is ordered by
    the return as by the metric, but for the pairs of :data:`KNOWN_MISRANKED`, which are
    asserted to still be misranked (so the set shrinks when the reward is fixed)."""
    results = _family(scenario)
    assert _misranked(results) == KNOWN_MISRANKED.get(scenario, set()), results


def test_the_stillness_bonus_ranks_the_issue_counterexample_on_a() -> None:
    """Issue 28's A counterexample: tracking.kp = 1.0 earned more than analytic (913.7 vs
    897.6) while leaving more residual swing (0.256° vs 0.140°); the stillness bonus, paid from
    A's residual_from on, ranks it below, and without the bonus it is above again."""
    results = _family("A", ("analytic", "tracking.kp x0.5"))
    (r_weak, m_weak), (r_base, m_base) = results["tracking.kp x0.5"], results["analytic"]
    assert m_weak > 1.1 * m_base and r_weak < r_base, results
    from heave_gym.controllers import AnalyticController
    from heave_gym.envs import ENV_IDS
    from heave_gym.evaluation.rollout import evaluate

    off = {"reward_weights": {"stillness": 0.0}}
    weak = evaluate(lambda env: AnalyticController(env, analytic={"tracking": {"kp": 1.0}}),
                    ENV_IDS["A"], off, FAMILY_SEEDS)  # fmt: skip
    base = evaluate(builtin_factory("analytic"), ENV_IDS["A"], off, FAMILY_SEEDS)
    assert np.mean([m.episode_return for m in weak]) > np.mean([m.episode_return for m in base])


def test_the_stillness_bonus_is_paid_only_in_the_residual_window_of_a_residual_swing() -> None:
    """Zero before A's residual_from and on a scenario ranked by the payload error; at most its
    weight per step."""
    for scenario, paid in (("A", True), ("C", False)):
        env = HeaveCraneEnv(scenario, model="kinematic")
        env.reset(seed=0)
        start = load_scenario(scenario).metrics.residual_from
        bonus, times = [], []
        for _ in range(round((start + 1.0) * 50)):
            _, _, _, _, info = env.step(np.zeros(2))
            bonus.append(info["reward_terms"]["stillness"])
            times.append(info["time"])
        bonus, times = np.array(bonus), np.array(times)
        assert np.all(bonus[times < start] == 0.0) and np.all(bonus <= 20.0)
        assert (bonus[times >= start] > 0.0).any() == paid, scenario


def test_the_issue_counterexamples_on_c_and_seastate_now_agree() -> None:
    """Issue 28's C and SeaState counterexamples (lqr.accel_max = 0.3 above analytic in return
    while leaving more swing): with the payload error as primary metric (docs/model.md §12) the
    weaker LQR holds the payload closer (it moves the tool point less), so the metric and the
    return agree. A's (tracking.kp = 1.0 above analytic) is ranked by the stillness bonus
    (test_return_ranks_a_family_of_controllers_like_the_primary_metric)."""
    for scenario in ("C", "SeaState"):
        results = _family(scenario, ("analytic", "lqr.accel_max 0.3"))
        (r_weak, m_weak), (r_base, m_base) = results["lqr.accel_max 0.3"], results["analytic"]
        assert (r_weak > r_base) == (m_weak < m_base), (scenario, results)
