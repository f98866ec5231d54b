"""The vector env's autoreset modes besides the default next-step one (as Gymnasium's
``SyncVectorEnv`` has them): ``SAME_STEP`` rows are single envs reset in the step that ends
them, ``DISABLED`` rows wait for ``reset(options={"reset_mask": ...})``."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.envs import HeaveCraneEnv, HeaveCraneVectorEnv

ENV_ID = "HeaveCrane-ScenarioC-v0"
# a tight error limit on scenario C ends episodes every few dozen steps; a short limit
# truncates the others
SETTINGS: dict[str, Any] = {"model": "kinematic", "max_tool_point_error": 0.08}


def _make_vec(n: int, mode: Any, **kwargs: Any) -> HeaveCraneVectorEnv:
    venv = gym.make_vec(
        ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", autoreset_mode=mode, **kwargs
    )
    assert isinstance(venv, HeaveCraneVectorEnv)
    return venv


@pytest.mark.parametrize(
    ("given", "mode"),
    [
        (AutoresetMode.SAME_STEP, AutoresetMode.SAME_STEP),
        ("SameStep", AutoresetMode.SAME_STEP),
        ("disabled", AutoresetMode.DISABLED),
        ("NEXT_STEP", AutoresetMode.NEXT_STEP),
    ],
)
def test_the_mode_is_an_attribute_and_in_the_metadata(given: Any, mode: AutoresetMode) -> None:
    venv = _make_vec(2, given, model="kinematic")
    assert venv.autoreset_mode is mode and venv.metadata["autoreset_mode"] is mode
    assert HeaveCraneVectorEnv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    venv.close()


def test_a_bad_mode_is_named() -> None:
    with pytest.raises(ValueError, match=r"autoreset_mode = 'sometimes': expected an Autoreset"):
        HeaveCraneVectorEnv(num_envs=2, autoreset_mode="sometimes")


def test_same_step_rows_are_single_envs_reset_when_they_end() -> None:
    n, seed = 3, 10
    venv = _make_vec(n, AutoresetMode.SAME_STEP, max_episode_steps=22, **SETTINGS)
    # the env's own limit, not gym.make's TimeLimit (which also flags a terminating step
    # truncated)
    spec_kwargs = gym.spec(ENV_ID).kwargs
    envs = [HeaveCraneEnv(**spec_kwargs, max_episode_steps=22, **SETTINGS) for _ in range(n)]
    vobs, _ = venv.reset(seed=seed)
    for i, env in enumerate(envs):
        np.testing.assert_array_equal(vobs[i], env.reset(seed=seed + i)[0])
    rng = np.random.default_rng(seed)
    ends = np.zeros(2, dtype=int)  # terminations, truncations
    for t in range(120):
        actions = rng.uniform(-0.4, 0.4, venv.action_space.shape).astype(np.float32)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i, env in enumerate(envs):
            where = f"step {t} row {i}"
            obs, reward, terminated, truncated, info = env.step(actions[i])
            # the step's own reward and flags, not the next-step mode's zeros
            assert vrew[i] == reward and vterm[i] == terminated and vtrunc[i] == truncated, where
            if terminated or truncated:
                ends += (terminated, truncated)
                assert vinfo["_final_obs"][i] and vinfo["_final_info"][i], where
                np.testing.assert_array_equal(vinfo["final_obs"][i], obs, err_msg=where)
                assert vinfo["final_info"]["_time"][i], where
                assert vinfo["final_info"]["time"][i] == info["time"] > 0.0, where
                # the row restarted in this step, as the single env continuing its generator
                obs, info = env.reset()
                assert vinfo["time"][i] == 0.0, where
            elif "_final_obs" in vinfo:
                assert not vinfo["_final_obs"][i] and vinfo["final_obs"][i] is None, where
                assert not vinfo["final_info"]["_time"][i], where
            np.testing.assert_array_equal(vobs[i], obs, err_msg=where)
            assert vinfo["time"][i] == info["time"], where
    assert (ends >= 2).all(), ends  # terminations and truncations both happened
    venv.close()
    for env in envs:
        env.close()


def test_disabled_rows_wait_for_a_masked_reset() -> None:
    venv = _make_vec(3, "disabled", model="kinematic", max_episode_steps=2)
    single = gym.make(ENV_ID, model="kinematic", max_episode_steps=2)
    venv.reset(seed=0)
    action = np.zeros(venv.action_space.shape, np.float32)
    venv.step(action)
    _, rewards, _, truncated, _ = venv.step(action)
    assert truncated.all() and (rewards != 0.0).all()  # no next-step zero reward either
    with pytest.raises(ResetNeeded, match=r"rows \[0, 1, 2\] ended"):
        venv.step(action)
    before = venv.task.observation.copy()
    obs, infos = venv.reset(
        seed=[None, 21, None], options={"reset_mask": np.array([0, 1, 0], bool)}
    )
    # row 1 is a fresh episode seeded 21, the others keep their last observation
    np.testing.assert_array_equal(obs[1], single.reset(seed=21)[0])
    np.testing.assert_array_equal(obs[[0, 2]], before[[0, 2]])
    np.testing.assert_array_equal(infos["_time"], [False, True, False])
    with pytest.raises(ResetNeeded, match=r"rows \[0, 2\] ended"):
        venv.step(action)
    venv.reset(options={"reset_mask": np.array([True, False, True])})
    obs, _, _, truncated, _ = venv.step(action)
    assert not truncated.any()
    np.testing.assert_array_equal(obs[1], single.step(action[1])[0])
    venv.close()
    single.close()


@pytest.mark.parametrize(
    ("mask", "message"),
    [
        ([True, False], "boolean NumPy array of shape"),
        (np.array([1, 0]), "boolean NumPy array of shape"),
        (np.array([True]), r"shape \(2,\)"),
        (np.array([False, False]), "no True row"),
    ],
)
def test_a_bad_reset_mask_is_named(mask: Any, message: str) -> None:
    venv = _make_vec(2, "disabled", model="kinematic")
    with pytest.raises(ValueError, match=message):
        venv.reset(options={"reset_mask": mask})
    venv.close()
