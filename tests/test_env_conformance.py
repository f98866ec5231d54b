"""Conformance of :class:`heave_gym.envs.HeaveCraneEnv` with Gymnasium and Stable-Baselines3.

Every registered id × action mode × model tier passes both env checkers without a warning;
the env is deterministic under a seed, pickles and deep-copies, validates its arguments and
actions, reports its reward terms and ends its episodes as documented.
"""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # gymnasium's checker renders every mode
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import copy
import itertools
import math
import pickle
import subprocess
import sys
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import heave_gym
from _compare import assert_identical
from heave_gym.envs import ACTION_MODES, HeaveCraneEnv, load_scenario
from heave_gym.model.layout import P_BETA
from heave_gym.sim.simulator import NonFiniteStateError

MODELS = ("hydraulic", "kinematic")
COMBINATIONS = list(itertools.product(heave_gym.ENV_IDS, ACTION_MODES, MODELS))
INFO_KEYS = {
    "time",
    "tool_point",
    "tool_point_ref",
    "tool_point_error",
    "pendulum_angle",
    "platform_heave",
    "q",
    "qd",
    "pressures",
    "valve",
    "reward_terms",
    "cost",
}


def _ids(combo: tuple[str, str, str]) -> str:
    env_id, mode, model = combo
    return f"{env_id.split('-')[1]}-{mode}-{model}"


def _rollout(env: gym.Env, seed: int, n_steps: int) -> list[tuple[Any, ...]]:
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    obs, info = env.reset(seed=seed)
    out: list[tuple[Any, ...]] = [(obs, info)]
    for _ in range(n_steps):
        step = env.step(rng.uniform(low, high).astype(np.float32))
        out.append(step)
        if step[2] or step[3]:
            out.append(env.reset())
    return out


# --- the checkers -------------------------------------------------------------------------------
@pytest.mark.parametrize("combo", COMBINATIONS, ids=_ids)
def test_gymnasium_and_sb3_checkers_pass_without_warnings(combo: tuple[str, str, str]) -> None:
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env_id, mode, model = combo
    env = gym.make(env_id, action_mode=mode, model=model)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test, naming it
        gym_check_env(env.unwrapped)  # also renders a fresh env in human and rgb_array mode
        sb3_checker.check_env(env, warn=True)
    env.close()


# --- determinism, copies ------------------------------------------------------------------------
@pytest.mark.parametrize("combo", COMBINATIONS, ids=_ids)
def test_same_seed_same_trajectory(combo: tuple[str, str, str]) -> None:
    env_id, mode, model = combo
    env = gym.make(env_id, action_mode=mode, model=model)
    first = _rollout(env, 7, 50)
    second = _rollout(gym.make(env_id, action_mode=mode, model=model), 7, 50)
    again = _rollout(env, 7, 50)  # re-seeding mid-episode leaves nothing of the old episode
    for other in (second, again):
        assert len(first) == len(other)
        for k, (a, b) in enumerate(zip(first, other, strict=True)):
            assert_identical(list(a), list(b), f"step {k}")


def test_different_seeds_differ() -> None:
    # sensor noise is seeded: two seeds give two observation streams
    a = _rollout(gym.make("HeaveCrane-ScenarioA-v0", model="kinematic"), 1, 3)
    b = _rollout(gym.make("HeaveCrane-ScenarioA-v0", model="kinematic"), 2, 3)
    assert not np.array_equal(a[0][0], b[0][0])


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_env_copies_continue_identically(model: str, how: str) -> None:
    env = gym.make("HeaveCrane-SeaState-v0", model=model, action_mode="residual")
    env.reset(seed=5)
    rng = np.random.default_rng(0)
    for _ in range(10):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    for k in range(20):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        assert_identical(list(env.step(action)), list(twin.step(action)), f"step {k}")
    # and the copies are independent
    env.step(np.ones(2, dtype=np.float32))
    assert env.unwrapped.task.steps[0] == twin.unwrapped.task.steps[0] + 1
    twin.close()
    env.close()


def test_close_is_idempotent() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0")
    env.reset(seed=0)
    env.close()
    env.close()
    raw = HeaveCraneEnv()
    raw.close()
    raw.close()


# --- arguments and actions ----------------------------------------------------------------------
def test_unknown_argument_lists_the_valid_ones() -> None:
    # Python's own wording, which frameworks probe for (TorchRL's GymEnv and frameskip)
    standard = r"HeaveCraneEnv\.__init__\(\) got an unexpected keyword argument 'colour'; valid"
    with pytest.raises(TypeError, match=standard) as info:
        HeaveCraneEnv(colour="red")
    for name in ("scenario", "model", "action_mode", "control_hz", "render_mode"):
        assert name in str(info.value)
    with pytest.raises(TypeError, match="valid arguments"):
        gym.make("HeaveCrane-ScenarioA-v0", colour="red")
    # several unknown keys: each named in the standard wording, in the order given
    with pytest.raises(TypeError) as info:
        HeaveCraneEnv(frameskip=1, colour="red")
    message = str(info.value)
    for key in ("frameskip", "colour"):
        assert f"unexpected keyword argument '{key}'" in message
    assert message.index("'frameskip'") < message.index("'colour'")


@pytest.mark.parametrize(
    "action", [[math.nan, 0.0], [0.0, math.inf], [-math.inf, math.nan]], ids=["nan", "inf", "both"]
)
def test_non_finite_action_is_rejected(action: list[float]) -> None:
    env = HeaveCraneEnv("A", model="kinematic")
    env.reset(seed=0)
    before = env.task.batch.state.copy()
    with pytest.raises(ValueError, match=r"action = .*expected finite"):
        env.step(np.array(action))
    np.testing.assert_array_equal(env.task.batch.state, before)  # nothing was advanced


@pytest.mark.parametrize("shape", [(3,), (1,), (2, 2), ()])
def test_wrong_action_shape_is_rejected(shape: tuple[int, ...]) -> None:
    env = HeaveCraneEnv("A", model="kinematic")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action of shape .*expected \(2,\)"):
        env.step(np.zeros(shape))


def test_out_of_box_action_is_clipped_and_counted() -> None:
    wild = gym.make("HeaveCrane-ScenarioB-v0", action_mode="joint_velocity")
    tame = gym.make("HeaveCrane-ScenarioB-v0", action_mode="joint_velocity")
    wild.reset(seed=3)
    tame.reset(seed=3)
    counts = []
    for action, clipped in (
        ([3.0, -2.0, 0.5], True),
        ([0.2, 0.1, -0.3], False),
        ([0.0, 0.0, -1.5], True),
    ):
        obs_w, rew_w, *_, info_w = wild.step(np.array(action, dtype=np.float32))
        obs_t, rew_t, *_, info_t = tame.step(np.clip(action, -1.0, 1.0).astype(np.float32))
        assert info_w["action_clipped"] is clipped
        assert info_t["action_clipped"] is False
        np.testing.assert_array_equal(obs_w, obs_t)  # the clipped action is what acts
        assert rew_w == rew_t
        counts.append(info_w["n_actions_clipped"])
    assert counts == [1, 1, 2]
    assert wild.reset(seed=0)[1]["action_clipped"] is False  # counter restarts per episode
    assert wild.step(np.zeros(3, dtype=np.float32))[4]["n_actions_clipped"] == 0


# --- registration -------------------------------------------------------------------------------
def test_make_in_fresh_interpreter_without_importing_heave_gym() -> None:
    code = (
        "import sys, gymnasium as gym\n"
        "assert 'heave_gym' not in sys.modules\n"
        "env = gym.make('heave_gym:HeaveCrane-ScenarioC-v0')\n"
        "obs, _ = env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
        "assert env.unwrapped.task.max_steps == 1500, env.unwrapped.task.max_steps\n"
        "print(obs.shape)\n"
    )
    env = {**os.environ, "PYTHONWARNINGS": "error::DeprecationWarning:heave_gym"}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "(26,)"


def test_registered_ids() -> None:
    durations = {"A": 20.0, "B": 20.0, "C": 30.0, "SeaState": 60.0, "Vessel": 60.0}
    for env_id in heave_gym.ENV_IDS:
        spec = gym.spec(env_id)
        # the env keeps its own time limit, which follows control_hz (a registered step
        # count would hold at one rate only)
        assert spec.max_episode_steps is None
        assert spec.vector_entry_point is not None
        scenario = spec.kwargs["scenario"]
        assert gym.make(env_id).unwrapped.task.max_steps == round(durations[scenario] * 50)


# --- reward, info -------------------------------------------------------------------------------
@pytest.mark.parametrize("mode", ACTION_MODES)
def test_reward_is_sum_of_terms_and_info_keys(mode: str) -> None:
    env = gym.make("HeaveCrane-SeaState-v0", action_mode=mode)
    rng = np.random.default_rng(1)
    _, info = env.reset(seed=1)
    assert info.keys() >= INFO_KEYS, INFO_KEYS - info.keys()
    assert sum(info["reward_terms"].values()) == 0.0
    for _ in range(100):
        action = rng.uniform(-1.2, 1.2, env.action_space.shape).astype(np.float32)
        _, reward, terminated, truncated, info = env.step(action)
        assert info.keys() >= INFO_KEYS, INFO_KEYS - info.keys()
        assert isinstance(reward, float)
        assert reward == pytest.approx(sum(info["reward_terms"].values()), abs=1e-9)
        assert np.all(np.isfinite(info["tool_point"]))
        if terminated or truncated:
            _, info = env.reset()
            assert info.keys() >= INFO_KEYS


def test_info_is_consistent() -> None:
    env = gym.make("HeaveCrane-ScenarioC-v0", model="kinematic")
    env.reset(seed=0)
    for _ in range(30):
        *_, info = env.step(env.action_space.sample())
    error = np.linalg.norm(info["tool_point"] - info["tool_point_ref"])
    assert info["tool_point_error"] == pytest.approx(error, abs=1e-12)
    assert info["pendulum_angle"] == info["q"][3]
    assert info["time"] == pytest.approx(30 * 0.02)
    assert info["platform_heave"] == pytest.approx(0.15 * math.sin(2 * math.pi * 0.2 * 0.6))
    assert info["pressures"].shape == (6,)
    assert info["valve"].shape == (3,)


# --- episode end --------------------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_terminates_when_the_pendulum_passes_90_degrees(model: str) -> None:
    # payload released near the horizontal and swinging upwards
    scenario = load_scenario(
        "A", overrides={"initial": {"tool_point": [1.0, 1.0], "pendulum_angle": 1.4,
                                    "pendulum_rate": 3.0}}
    )  # fmt: skip
    env = gym.make("HeaveCrane-ScenarioA-v0", scenario=scenario, model=model)
    env.reset(seed=0)
    for _ in range(50):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        if terminated:
            break
    assert terminated and not truncated
    assert abs(info["pendulum_angle"]) > math.pi / 2
    assert info["tool_point_error"] < 0.5


@pytest.mark.parametrize("model", MODELS)
def test_terminates_when_the_tool_point_error_is_too_large(model: str) -> None:
    # zero action on scenario C: the local tool point stays put, so the global error follows
    # the 0.15 m heave and passes 0.05 m after asin(1/3) / (0.4 π) ≈ 0.27 s
    env = gym.make("HeaveCrane-ScenarioC-v0", model=model, max_tool_point_error=0.05)
    env.reset(seed=0)
    errors = []
    for _ in range(100):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        errors.append(info["tool_point_error"])
        if terminated:
            break
    assert terminated and not truncated
    assert errors[-1] > 0.05 >= max(errors[:-1])
    assert 0.2 < info["time"] < 0.4
    assert abs(info["pendulum_angle"]) < math.pi / 2


def _run_to_truncation(env: gym.Env, max_steps: int) -> tuple[int, dict[str, Any]]:
    """Zero actions until truncation; (steps taken, last info). No step may terminate."""
    env.reset(seed=0)
    for step in range(1, max_steps + 1):
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        assert not terminated, f"terminated at step {step}: {info['tool_point_error']}"
        if truncated:
            return step, info
    raise AssertionError(f"not truncated within {max_steps} steps")


def test_truncates_at_the_scenario_duration() -> None:
    # 20 s of scenario A at 10 Hz: 200 steps
    env = gym.make("HeaveCrane-ScenarioA-v0", control_hz=10, model="kinematic")
    steps, info = _run_to_truncation(env, 300)
    assert steps == 200
    assert info["time"] == pytest.approx(20.0)


def test_truncates_at_the_scenario_duration_at_50_hz() -> None:
    # the analytic baseline (residual 0) tracks scenario B's line to the end
    env = gym.make("HeaveCrane-ScenarioB-v0", model="kinematic", action_mode="residual")
    steps, info = _run_to_truncation(env, 1500)
    assert steps == env.unwrapped.task.max_steps == 1000  # B.yaml: 20 s
    assert info["time"] == pytest.approx(20.0)


# --- a physics blow-up --------------------------------------------------------------------------
def test_non_finite_physics_raises_with_state_and_action() -> None:
    # a bulk modulus 10⁴ × nominal makes the oil springs far too stiff for 1 kHz RK4; the
    # construction screen refuses it up front, so it is written into the plant after reset
    env = gym.make("HeaveCrane-ScenarioA-v0", action_mode="valve")
    env.reset(seed=0)
    env.unwrapped.task.batch.plant[0, P_BETA] = 1e13
    action = np.array([0.5, -0.25, 0.125], dtype=np.float32)
    with pytest.raises(NonFiniteStateError) as info:
        for _ in range(10):
            env.step(action)
    assert isinstance(info.value, FloatingPointError)
    message = str(info.value)
    assert "state" in message
    assert "[0.5, -0.25, 0.125]" in message  # in valve mode the command is the action
    assert "likely cause: the integration is unstable, oil spring of the" in message
