"""The SB3 adapter: :func:`heave_gym.sb3.make_vec_env` (N rows of one batched task) gives the
transitions of SB3's ``DummyVecEnv`` over N single ``gym.make`` envs seeded alike, through
terminations, truncations and same-step autoresets, and passes SB3's vector-env checks."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.utils import check_for_correct_spaces
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    VecCheckNan,
    VecEnv,
    VecMonitor,
    VecNormalize,
)
from stable_baselines3.common.vec_env.util import dict_to_obs, obs_space_info

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.controllers import AnalyticController
from heave_gym.envs import load_scenario
from heave_gym.metrics import record_episode
from heave_gym.sb3 import HeaveCraneSB3VecEnv, env_spec, make_vec_env

ENV_ID = "HeaveCrane-ScenarioA-v0"
SHORT = load_scenario("A", overrides={"duration": 1.0})  # 50 steps at 50 Hz
# info keys compared row by row, besides the SB3 ones
KEYS = (
    "time",
    "tool_point",
    "tool_point_ref",
    "tool_point_error",
    "pendulum_angle",
    "q",
    "qd",
    "pressures",
    "valve",
    "cost",
    "action_clipped",
    "n_actions_clipped",
    "supply_energy",
)


def _dummy(n: int, seed: int, **kwargs: Any) -> DummyVecEnv:
    venv = DummyVecEnv([lambda: gym.make(ENV_ID, **kwargs) for _ in range(n)])
    venv.seed(seed)
    return venv


def _check_info(ours: dict[str, Any], theirs: dict[str, Any], where: str) -> None:
    assert set(ours) == set(theirs), f"{where}: keys differ by {set(ours) ^ set(theirs)}"
    for key in KEYS:
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=f"{where}: {key}")
    assert ours["reward_terms"] == theirs["reward_terms"], where
    assert ours["cost_terms"] == theirs["cost_terms"], where
    for key in ("TimeLimit.truncated",):
        if key in theirs:
            assert ours[key] == theirs[key], f"{where}: {key}"
    if "terminal_observation" in theirs:
        np.testing.assert_array_equal(
            ours["terminal_observation"], theirs["terminal_observation"], err_msg=where
        )


def _compare(n: int, n_steps: int, seed: int, scale: float, **kwargs: Any) -> tuple[int, int]:
    """Step both vector envs with the same random actions; every transition must be equal.
    Returns (terminations, truncations) seen."""
    ours = make_vec_env(ENV_ID, n, seed=seed, monitor=False, **kwargs)
    theirs = _dummy(n, seed, **kwargs)
    assert isinstance(ours, VecEnv) and ours.num_envs == n
    obs = ours.reset()
    np.testing.assert_array_equal(obs, theirs.reset())
    for i in range(n):
        _check_info(ours.reset_infos[i], theirs.reset_infos[i], f"reset row {i}")
    rng = np.random.default_rng(seed)
    counts = [0, 0]
    shape = (n, *ours.action_space.shape)
    for t in range(n_steps):
        if t % 10 == 0:  # held for 10 steps, so that the tool point wanders off
            actions = rng.uniform(-scale, scale, shape).astype(np.float32)
        o1, r1, d1, i1 = ours.step(actions)
        o2, r2, d2, i2 = theirs.step(actions)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {t}: obs")
        assert o1.dtype == o2.dtype == np.float32
        np.testing.assert_array_equal(r1, r2, err_msg=f"step {t}: rewards")
        assert r1.dtype == r2.dtype == np.float32
        np.testing.assert_array_equal(d1, d2, err_msg=f"step {t}: dones")
        assert d1.dtype == np.bool_
        for i in range(n):
            _check_info(i1[i], i2[i], f"step {t} row {i}")
            if d1[i]:
                counts[int(i1[i]["TimeLimit.truncated"])] += 1
                _check_info(ours.reset_infos[i], theirs.reset_infos[i], f"step {t} reset {i}")
    return counts[0], counts[1]


def test_matches_dummy_vec_env_through_episode_ends() -> None:
    """Kinematic tier, 300 steps of 3 rows with large random actions: episodes end by
    termination (tool-point error > 0.1 m) and by the 1 s time limit, and autoreset."""
    terminations, truncations = _compare(
        3, 300, 7, 1.2, scenario=SHORT, model="kinematic", max_tool_point_error=0.1
    )
    assert terminations >= 3 and truncations >= 3, (terminations, truncations)


def test_matches_dummy_vec_env_hydraulic_residual() -> None:
    """Full hydraulic model, residual action mode (the analytic law inside the env)."""
    terminations, truncations = _compare(
        2, 240, 3, 1.0, scenario=SHORT, action_mode="residual", sensor_noise=True
    )
    assert truncations >= 4, (terminations, truncations)


def test_lean_infos_carry_only_what_sb3_reads_and_change_nothing_else() -> None:
    """``infos="lean"`` (what training uses): the same observations, rewards, dones and reset
    infos as the full adapter, each step's info only ``cost``, ``TimeLimit.truncated`` and, at
    an episode's end, ``terminal_observation``."""
    settings = {"scenario": SHORT, "model": "kinematic", "max_tool_point_error": 0.1}
    full = make_vec_env(ENV_ID, 3, seed=5, monitor=False, **settings)
    lean = make_vec_env(ENV_ID, 3, seed=5, monitor=False, infos="lean", **settings)
    np.testing.assert_array_equal(full.reset(), lean.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(120):
        actions = rng.uniform(-1.2, 1.2, (3, 2)).astype(np.float32)
        o1, r1, d1, i1 = full.step(actions)
        o2, r2, d2, i2 = lean.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for row in range(3):
            expected = {"cost", "TimeLimit.truncated"} | (
                {"terminal_observation"} if d2[row] else set()
            )
            assert set(i2[row]) == expected
            assert i2[row]["cost"] == i1[row]["cost"]
            assert i2[row]["TimeLimit.truncated"] == i1[row]["TimeLimit.truncated"]
            if d2[row]:
                ends += 1
                np.testing.assert_array_equal(
                    i2[row]["terminal_observation"], i1[row]["terminal_observation"]
                )
                assert lean.reset_infos[row].keys() == full.reset_infos[row].keys()
    assert ends >= 3
    with pytest.raises(ValueError, match=r"infos = 'some': expected one of \['full', 'lean'\]"):
        make_vec_env(ENV_ID, 1, infos="some")


def test_registered_and_given_step_limits_apply() -> None:
    """The time limit follows the rate (a 100 Hz episode of scenario A's 20 s is 2000 steps);
    max_episode_steps ends it earlier, as gym.make's TimeLimit does."""
    venv = make_vec_env(ENV_ID, 1, seed=0, monitor=False, model="kinematic", control_hz=100)
    assert venv.unwrapped.task.max_steps == 2000
    limited = make_vec_env(
        ENV_ID, 2, seed=0, monitor=False, model="kinematic", max_episode_steps=30
    )
    reference = DummyVecEnv(
        [lambda: gym.make(ENV_ID, model="kinematic", max_episode_steps=30) for _ in range(2)]
    )
    reference.seed(0)
    np.testing.assert_array_equal(limited.reset(), reference.reset())
    zero = np.zeros((2, 2), dtype=np.float32)
    for t in range(31):
        _, _, d1, i1 = limited.step(zero)
        _, _, d2, i2 = reference.step(zero)
        np.testing.assert_array_equal(d1, d2)
        assert d1.all() == (t == 29), t
        if d1.all():
            assert all(info["TimeLimit.truncated"] for info in i1 + i2)


def test_passes_sb3_checks() -> None:
    venv = make_vec_env(ENV_ID, 4, seed=1, monitor=False, model="kinematic", scenario=SHORT)
    single = gym.make(ENV_ID, model="kinematic")
    check_env(single.unwrapped)  # the single env itself passes SB3's checker
    assert venv.observation_space == single.observation_space
    assert venv.action_space == single.action_space
    check_for_correct_spaces(venv, single.observation_space, single.action_space)
    keys, shapes, dtypes = obs_space_info(venv.observation_space)
    assert keys == [None] and shapes[None] == single.observation_space.shape
    obs = venv.reset()
    assert obs.shape == (4, *shapes[None]) and obs.dtype == dtypes[None]
    np.testing.assert_array_equal(dict_to_obs(venv.observation_space, {None: obs}), obs)
    assert all(row in venv.observation_space for row in obs)
    checked = VecCheckNan(venv, raise_exception=True, check_inf=True)
    normalized = VecNormalize(VecMonitor(checked), norm_obs=True, norm_reward=True)
    normalized.reset()
    for _ in range(120):
        actions = np.stack([venv.action_space.sample() for _ in range(4)])
        obs, rewards, dones, infos = normalized.step(actions)
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(rewards))
        for info, done in zip(infos, dones, strict=True):
            assert ("episode" in info) == done
            assert ("terminal_observation" in info) == done


def test_monitor_reports_returns_and_lengths() -> None:
    venv = make_vec_env(ENV_ID, 2, seed=0, model="kinematic", scenario=SHORT)
    assert isinstance(venv, VecMonitor) and isinstance(venv.unwrapped, HeaveCraneSB3VecEnv)
    venv.reset()
    totals = np.zeros(2)
    for _ in range(50):
        _, _, dones, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
        totals += venv.unwrapped.last_rewards
    assert dones.all()
    for i, info in enumerate(infos):
        assert info["episode"]["l"] == 50
        assert info["episode"]["r"] == pytest.approx(totals[i], rel=1e-5)


def test_seed_applies_at_the_next_reset_only() -> None:
    venv = make_vec_env(ENV_ID, 3, monitor=False, model="kinematic", scenario=SHORT)
    assert venv.seed(10) == [10, 11, 12]
    first = venv.reset()
    venv.seed(10)
    np.testing.assert_array_equal(venv.reset(), first)
    venv.set_seeds([12, None, 10])
    again = venv.reset()
    np.testing.assert_array_equal(again[0], first[2])
    np.testing.assert_array_equal(again[2], first[0])
    single = gym.make(ENV_ID, model="kinematic", scenario=SHORT)
    obs, _ = single.reset(seed=11)
    np.testing.assert_array_equal(first[1], obs)
    with pytest.raises(ValueError, match="one per sub-environment"):
        venv.set_seeds([1, 2])


def test_attributes_and_methods_of_the_rows() -> None:
    venv = make_vec_env(ENV_ID, 3, seed=0, monitor=False, model="kinematic", scenario=SHORT)
    venv.reset()
    assert venv.get_attr("render_mode") == [None, None, None]
    assert venv.get_attr("action_mode", indices=[0, 2]) == ["toolpoint_velocity"] * 2
    assert venv.get_attr("np_random", 1)[0] is venv.unwrapped.task.rngs[1]
    assert venv.get_attr("spec")[0].id == ENV_ID
    assert venv.has_attr("control_hz") and not venv.has_attr("no_such_thing")
    with pytest.raises(AttributeError, match="no_such_thing"):
        venv.get_attr("no_such_thing")
    venv.set_attr("curriculum_level", 3, indices=[1])
    assert venv.get_attr("curriculum_level", indices=[1]) == [3]
    with pytest.raises(AttributeError, match="shared by all rows"):
        venv.set_attr("control_hz", 25.0)
    rng = np.random.default_rng(5)
    venv.set_attr("np_random", rng, indices=0)
    assert venv.unwrapped.task.rngs[0] is rng
    obs, info = venv.env_method("reset", seed=5, indices=[2])[0]
    single = gym.make(ENV_ID, model="kinematic", scenario=SHORT)
    single_obs, single_info = single.reset(seed=5)
    np.testing.assert_array_equal(obs, single_obs)
    assert info["tool_point_error"] == single_info["tool_point_error"]
    assert "| Num |" in venv.env_method("observation_table", indices=0)[0]
    assert venv.env_method("get_wrapper_attr", "model") == ["kinematic"] * 3
    with pytest.raises(AttributeError, match="not supported"):
        venv.env_method("step", np.zeros(2))
    assert venv.env_is_wrapped(gym.Wrapper) == [False, False, False]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert venv.render() is None
        assert venv.get_images() == [None, None, None]
    assert caught and "does not render" in str(caught[0].message)
    venv.close()
    assert venv.closed


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="'CartPole-v1': not a heave_gym environment"):
        make_vec_env("CartPole-v1", 2)
    with pytest.raises(
        TypeError,
        match=r"HeaveCraneSB3VecEnv\.__init__\(\) got an unexpected keyword argument 'colour'",
    ):
        make_vec_env(ENV_ID, 2, colour="red")
    with pytest.raises(ValueError, match="does not render"):
        make_vec_env(ENV_ID, 2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="n_envs = 0"):
        make_vec_env(ENV_ID, 0)
    with pytest.raises(ValueError, match="action_mode = 'bogus'"):
        make_vec_env(ENV_ID, 1, action_mode="bogus")
    assert env_spec("heave_gym:" + ENV_ID).id == ENV_ID
    venv = make_vec_env(ENV_ID, 2, monitor=False, model="kinematic")
    venv.reset()
    with pytest.raises(ValueError, match="action of shape"):
        venv.step(np.zeros((3, 2), dtype=np.float32))


def test_sb3_evaluate_policy_runs_the_analytic_controller() -> None:
    """SB3's evaluator takes the batched env and any predict() object (docs/architecture.md §9)."""
    venv = make_vec_env(ENV_ID, 2, seed=500, scenario=SHORT)
    controller = AnalyticController(venv.unwrapped.task)
    rewards, lengths = evaluate_policy(
        controller, venv, n_eval_episodes=4, return_episode_rewards=True
    )
    assert lengths == [50, 50, 50, 50]
    for row, seed in enumerate((500, 501)):  # each row's first episode
        env = gym.make(ENV_ID, scenario=SHORT)
        episode = record_episode(env, AnalyticController(env), seed=seed)
        assert rewards[row] == pytest.approx(episode.reward.sum(), rel=1e-5), seed


def test_row_infos_are_each_rows_arrays_as_python_values() -> None:
    """The adapter's infos hold each row's own truth, terms and counters: floats and bools
    for scalars, an array for a multi-column field that no later step changes."""
    from heave_gym.envs.layouts import TRUTH, T
    from heave_gym.envs.task import COST_NAMES, REWARD_NAMES

    venv = make_vec_env(ENV_ID, 3, seed=4, monitor=False, scenario=SHORT)
    venv.reset()
    task = venv.unwrapped.task
    actions = np.array([[0.5, -0.5], [1.7, 0.0], [0.0, 0.2]], dtype=np.float32)
    _, _, _, infos = venv.step(actions)
    for row, info in enumerate(infos):
        for field in TRUTH:
            start = getattr(T, field.name)
            expected = task.truth[row, start : start + field.width]
            if field.width == 1:
                assert type(info[field.name]) is float and info[field.name] == expected[0]
            else:
                np.testing.assert_array_equal(info[field.name], expected)
                assert not np.shares_memory(info[field.name], task.truth)
        assert info["reward_terms"] == dict(zip(REWARD_NAMES, task.terms[row], strict=True))
        assert info["cost_terms"] == dict(zip(COST_NAMES, task.costs[row], strict=True))
        assert info["cost"] == pytest.approx(float(task.costs[row].sum()), rel=1e-15)
        assert info["action_clipped"] is (row == 1)  # only row 1's action left the box
        assert info["n_actions_clipped"] == (1 if row == 1 else 0)
        assert info["TimeLimit.truncated"] is False
    kept = [info["q"].copy() for info in infos]
    venv.step(actions)
    for info, q in zip(infos, kept, strict=True):
        np.testing.assert_array_equal(info["q"], q)  # not a view of the task's arrays
