"""The layout tables (:mod:`heave_gym.envs.layouts`) are the one definition of the observation,
reward terms, cost terms and truth fields: the compiled task writes every column they name, the
``info`` keys and the reward weights follow them in order, and the env docstring shows them."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from heave_gym.control.control_laws import ToolPointLaw
from heave_gym.controllers import AnalyticController
from heave_gym.envs import (
    ACTION_MODES,
    EnvConfig,
    HeaveCraneEnv,
    HeaveCraneVectorEnv,
    RewardWeights,
    layouts,
)
from heave_gym.envs.layouts import COST_TERMS, OBS, OBSERVATION, REWARD_TERMS, TRUTH, K, R, T


def test_index_constants_agree_with_the_tables() -> None:
    assert OBS._fields == tuple(entry.name for entry in OBSERVATION)
    assert R._fields == tuple(term.name for term in REWARD_TERMS)
    assert K._fields == tuple(term.name for term in COST_TERMS)
    assert T._fields == tuple(field.name for field in TRUTH)
    assert list(R) == list(range(len(REWARD_TERMS))) and list(K) == list(range(len(COST_TERMS)))
    # truth fields and observation entries follow each other without gaps or overlaps
    ends = [getattr(T, f.name) + f.width for f in TRUTH]
    assert [getattr(T, f.name) for f in TRUTH] == [0, *ends[:-1]]
    assert ends[-1] == layouts.N_TRUTH
    starts = [getattr(OBS, e.name) for e in OBSERVATION]
    assert starts == sorted(starts) and OBSERVATION[-1].width == 0  # previous action last
    assert starts[-1] == layouts.N_FIXED_OBSERVATION


@pytest.mark.parametrize("mode", ACTION_MODES)
def test_observation_layout_is_the_table(mode: str) -> None:
    env = HeaveCraneEnv("A", action_mode=mode, model="kinematic")
    layout = env.task.layout
    assert len(layout.names) == env.observation_space.shape[0]
    # the residual mode appends its base controller's entries (the default base's here)
    base = layouts.RESIDUAL_OBSERVATION["analytic"] if mode == "residual" else ()
    assert len(layout.names) == layouts.N_FIXED_OBSERVATION + env.task.action_dim + len(base)
    assert layout.names[len(layout.names) - len(base) :] == tuple(e.name for e in base)
    for entry in OBSERVATION:
        name = entry.name if entry.width == 1 else f"{entry.name}_0"
        assert layout.index(name) == getattr(OBS, entry.name), entry.name


@pytest.mark.parametrize("mode", ["toolpoint_velocity", "valve"])
def test_the_compiled_task_writes_every_column(mode: str) -> None:
    venv = HeaveCraneVectorEnv(num_envs=3, action_mode=mode, model="kinematic")
    venv.reset(seed=0)
    task = venv.task
    for array in (task.observation, task.truth, task.terms, task.costs):
        array[:] = np.nan
    action = np.full((3, task.action_dim), 0.3)
    task._post_step(task._all_rows, action, task._zero_diag)
    for name, array in (
        ("observation", task.observation),
        ("truth", task.truth),
        ("reward terms", task.terms),
        ("cost terms", task.costs),
    ):
        unwritten = np.flatnonzero(np.isnan(array).any(axis=0)).tolist()
        assert not unwritten, f"{name}: columns {unwritten} are never written"


def test_post_step_refuses_scratch_of_another_layout() -> None:
    venv = HeaveCraneVectorEnv(num_envs=2, model="kinematic")
    venv.reset(seed=0)
    task = venv.task
    task._post_work = np.empty((task._post_work.shape[0], task._post_work.shape[1] - 1))
    with pytest.raises(ValueError, match="post_step_work"):
        task._post_step(task._all_rows, task.previous_action, task._zero_diag)


def test_info_keys_and_reward_weights_follow_the_tables() -> None:
    env = HeaveCraneEnv("C", model="kinematic")
    env.reset(seed=0)
    *_, info = env.step(np.zeros(2))
    assert list(info)[: len(TRUTH)] == [f.name for f in TRUTH]
    for field in TRUTH:
        assert np.size(info[field.name]) == field.width, field.name
    assert list(info["reward_terms"]) == [t.name for t in REWARD_TERMS]
    assert list(info["cost_terms"]) == [t.name for t in COST_TERMS]
    expected_fields = []
    for term in REWARD_TERMS:
        expected_fields.append(term.name)
        if term.scale is not None:
            expected_fields.append(f"{term.name}_scale")
    assert list(RewardWeights.model_fields) == expected_fields
    defaults = RewardWeights()
    np.testing.assert_array_equal(defaults.weight_vector(), [t.weight for t in REWARD_TERMS])


def test_a_reward_weight_acts_on_its_own_term_only() -> None:
    def terms(**weights: float) -> dict[str, float]:
        # the floor term reads the others by design (tests/test_reward.py): off here
        env = HeaveCraneEnv("A", model="kinematic", reward_weights={"floor": 0.0, **weights})
        env.reset(seed=0)
        return env.step(np.array([0.5, -0.5]))[4]["reward_terms"]

    base, doubled = terms(), terms(pendulum_rate=0.2)
    for term in REWARD_TERMS:
        factor = 2.0 if term.name == "pendulum_rate" else 1.0
        if term.name == "floor":
            continue
        assert doubled[term.name] == pytest.approx(factor * base[term.name], rel=1e-12)
    assert base["pendulum_rate"] != 0.0


def test_env_docstring_holds_the_generated_tables() -> None:
    doc = HeaveCraneEnv.__doc__ or ""
    for table in ("observation", "reward", "cost", "truth"):
        assert layouts.markdown(table) in doc, table
    for term in REWARD_TERMS:
        assert f"| {term.name} | {term.formula} |" in doc


def test_residual_mode_and_analytic_controller_share_one_tool_point_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    calls: list[str] = []
    original = ToolPointLaw.command

    def counting(
        self: ToolPointLaw, values: np.ndarray, columns: Any, rows: Any = None
    ) -> np.ndarray:
        calls.append("called")
        return original(self, values, columns, rows)

    monkeypatch.setattr(ToolPointLaw, "command", counting)
    env = HeaveCraneEnv("A", action_mode="residual", model="kinematic")
    env.reset(seed=0)
    assert len(calls) == 1  # the env's residual base, for the reset's observation
    env.step(np.zeros(2))
    assert len(calls) == 2  # ... and for the step's
    controller = AnalyticController(HeaveCraneEnv(EnvConfig(model="kinematic")))
    obs, _ = env.reset(seed=0)
    controller.predict(obs[:-5][None], episode_start=np.array([True]))
    assert len(calls) == 4  # the reset's, then the controller's layers 1-2
