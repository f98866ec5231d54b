"""Frameworks that wrap the Gymnasium envs, beside the Gymnasium and SB3 checkers
(tests/test_env_conformance.py): TorchRL's ``GymEnv`` (built from the id) and ``GymWrapper``
over the vector env pass ``check_env_specs``, and the data they collect is the env's own.

Needs the ``torchrl`` extra (``pip install -e ".[torchrl]"``); skipped without it.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heave_gym
from heave_gym.envs import ACTION_MODES

torchrl_envs = pytest.importorskip("torchrl.envs", reason="the torchrl extra is not installed")
torch = pytest.importorskip("torch")
check_env_specs = pytest.importorskip("torchrl.envs.utils").check_env_specs

ENV_ID = "HeaveCrane-ScenarioA-v0"
STEPS = 6  # short rollouts: this file is in the default suite


def _actions(n: int, shape: tuple[int, ...], seed: int = 7) -> list[np.ndarray]:
    return list(np.random.default_rng(seed).uniform(-1.0, 1.0, (n, *shape)).astype(np.float32))


def _policy(actions: list[np.ndarray]) -> Any:
    """A TorchRL policy replaying ``actions``, one per call."""
    feed: Iterator[np.ndarray] = iter(actions)

    def policy(td: Any) -> Any:
        td["action"] = torch.as_tensor(next(feed))
        return td

    return policy


@pytest.mark.parametrize("env_id", sorted(heave_gym.ENV_IDS))
def test_gym_env_from_the_id_passes_check_env_specs(env_id: str) -> None:
    # GymEnv passes frameskip=1 and drops it on Python's "unexpected keyword argument" error
    env = torchrl_envs.GymEnv(env_id)
    assert env.wrapper_frame_skip == 1
    check_env_specs(env, seed=0)
    env.close()


@pytest.mark.parametrize(
    "action_mode", [mode for mode in ACTION_MODES if mode != "toolpoint_velocity"]
)
def test_gym_env_takes_every_action_mode(action_mode: str) -> None:
    env = torchrl_envs.GymEnv(ENV_ID, action_mode=action_mode)
    reference = gym.make(ENV_ID, action_mode=action_mode)
    assert tuple(env.action_spec.shape) == reference.action_space.shape
    check_env_specs(env, seed=0)
    env.close()
    reference.close()


def test_gym_env_collects_the_envs_own_transitions() -> None:
    """TorchRL's rollout is the Gymnasium env's, bit for bit (observation as float32)."""
    env = torchrl_envs.GymEnv(ENV_ID)
    actions = _actions(STEPS, tuple(env.action_spec.shape))
    env.set_seed(3)  # resets with seed 3; the rollout's reset continues that stream
    data = env.rollout(STEPS, policy=_policy(actions), break_when_any_done=False)
    env.close()
    reference = gym.make(ENV_ID)
    reference.reset(seed=3)
    obs, _ = reference.reset()
    np.testing.assert_array_equal(data["observation"][0].numpy(), obs)
    for k, action in enumerate(actions):
        obs, reward, terminated, truncated, _ = reference.step(action)
        assert data["next", "truncated"][k].item() == truncated
        np.testing.assert_array_equal(data["next", "observation"][k].numpy(), obs)
        assert data["next", "reward"][k].item() == np.float32(reward)
        assert data["next", "terminated"][k].item() == terminated
    reference.close()


def test_gym_wrapper_over_the_vector_env() -> None:
    """``make_vec``'s vector env in TorchRL's preferred autoreset mode (DISABLED): specs check,
    and rows that end mid-rollout are reset by TorchRL through ``reset_mask`` and go on."""
    vec = gym.make_vec(
        ENV_ID,
        num_envs=4,
        vectorization_mode="vector_entry_point",
        autoreset_mode="disabled",
        max_episode_steps=3,
    )
    assert vec.autoreset_mode is gym.vector.AutoresetMode.DISABLED
    env = torchrl_envs.GymWrapper(vec)
    assert tuple(env.batch_size) == (4,)
    check_env_specs(env, seed=0)
    data = env.rollout(STEPS, break_when_any_done=False)
    done = data["next", "done"].squeeze(-1).numpy()
    # every row ends at its 3rd and 6th step (max_episode_steps=3) and was reset in between
    np.testing.assert_array_equal(done.sum(axis=1), [2, 2, 2, 2])
    np.testing.assert_array_equal(np.flatnonzero(done[0]), [2, 5])
    assert np.isfinite(data["next", "observation"].numpy()).all()
    env.close()


def test_gym_wrapper_refuses_the_default_next_step_mode_with_its_own_error() -> None:
    """Without the attribute this was an AttributeError; TorchRL now reads the mode and asks for
    one it supports, as it does for Gymnasium's own SyncVectorEnv."""
    vec = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    assert vec.autoreset_mode is gym.vector.AutoresetMode.NEXT_STEP
    with pytest.raises(RuntimeError, match="SAME_STEP or DISABLED"):
        torchrl_envs.GymWrapper(vec)
    vec.close()
