"""A shipped agent acts the same in every evaluation (heave_gym.evaluation.inference): a
batched ``evaluate`` row and the benchmark's one-env cell of the same seed take bit-identical
actions under 1 and 2 torch threads, and a fresh process pins MKL's code path before its
first product, as ``MKL_CBWR`` set at its start would
(docs/benchmark.md, "Which rows reproduce")."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from heave_gym.evaluation import load_policy, rollout  # noqa: E402
from heave_gym.evaluation.inference import (  # noqa: E402
    MKL_CODE_PATH,
    ReproduciblePolicy,
    pin_mkl_code_path,
    reproducible,
)
from heave_gym.metrics import record_episode  # noqa: E402
from heave_gym.sb3 import make_vec_env  # noqa: E402

AGENT = "ppo_A_s1"  # its closed loop turns a last-bit difference into another episode
ENV_ID = "HeaveCrane-ScenarioA-v0"
STEPS = 150  # 3 s of the episode: the batched rows had parted from the single env by then


def _set_threads(n: int) -> int:
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    return before


@pytest.fixture(scope="module")
def agent() -> Any:
    model, _, _ = load_policy(AGENT)  # the SB3 policy, as the benchmark's cells run it
    return model


@pytest.mark.parametrize("threads", [1, 2])
def test_a_batch_row_acts_as_the_one_env_cell(agent: Any, threads: int) -> None:
    """The rows of a batch of three (``heave-gym evaluate``, which predicts row by row)
    against single ``gym.make`` envs (benchmark cells, one observation per call), seed for
    seed: the same actions bit for bit."""
    before = _set_threads(threads)
    try:
        seeds = [1000, 1001, 1004]
        venv = make_vec_env(ENV_ID, len(seeds), monitor=False)
        batched = rollout(agent, venv, seeds, max_steps=STEPS)
        venv.close()
        for seed, episode in zip(seeds, batched, strict=True):
            env = gym.make(ENV_ID)
            single = record_episode(env, agent, seed=seed, max_steps=STEPS)
            env.close()
            np.testing.assert_array_equal(episode.action, single.action, err_msg=f"seed {seed}")
            np.testing.assert_array_equal(episode.pendulum_angle, single.pendulum_angle)
        assert torch.get_num_threads() == threads  # the caller's setting is left as it was
    finally:
        _set_threads(before)


def test_one_and_two_threads_give_the_same_episode(agent: Any) -> None:
    """A benchmark cell (one observation per call) under 1 and 2 torch threads."""
    episodes = []
    for threads in (1, 2):
        before = _set_threads(threads)
        try:
            env = gym.make(ENV_ID)
            episodes.append(record_episode(env, agent, seed=1002, max_steps=STEPS))
            env.close()
        finally:
            _set_threads(before)
    np.testing.assert_array_equal(episodes[0].action, episodes[1].action)
    np.testing.assert_array_equal(episodes[0].tool_point, episodes[1].tool_point)


class _Recorder:
    """A stand-in policy recording how it is called and under which torch settings."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.calls: list[tuple[tuple[int, ...], int, bool]] = []

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:  # fmt: skip
        obs = np.asarray(observation)
        self.calls.append(
            (obs.shape, torch.get_num_threads(), torch.are_deterministic_algorithms_enabled())
        )
        return obs[..., :2] * 2.0, None


def test_a_batch_is_predicted_row_by_row_on_one_deterministic_thread() -> None:
    inner = _Recorder()
    policy = ReproduciblePolicy(inner)
    assert policy.observation_space is inner.observation_space  # attributes pass through
    before = _set_threads(2)
    try:
        batch = np.arange(12, dtype=np.float32).reshape(4, 3)
        actions, state = policy.predict(batch)
        np.testing.assert_array_equal(actions, batch[:, :2] * 2.0)
        assert state is None
        assert inner.calls == [((3,), 1, True)] * 4
        inner.calls.clear()
        policy.predict(batch[0])  # one observation: passed as it is
        assert inner.calls == [((3,), 1, True)]
        # the caller's settings again
        assert torch.get_num_threads() == 2 and not torch.are_deterministic_algorithms_enabled()
    finally:
        _set_threads(before)
    assert reproducible(policy) is policy
    assert reproducible(inner) is inner  # not a torch policy: left alone


def test_pin_keeps_a_users_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MKL_CBWR", raising=False)
    assert pin_mkl_code_path() and os.environ["MKL_CBWR"] == MKL_CODE_PATH
    monkeypatch.setenv("MKL_CBWR", "AVX2")
    assert not pin_mkl_code_path() and os.environ["MKL_CBWR"] == "AVX2"


_CHILD = f"""
import hashlib, os, sys
import gymnasium as gym
from heave_gym.evaluation import load_policy
from heave_gym.metrics import record_episode
model, _, _ = load_policy({AGENT!r})
env = gym.make({ENV_ID!r})
episode = record_episode(env, model, seed=1000, max_steps={STEPS})
print(os.environ.get("MKL_CBWR"), hashlib.sha256(episode.action.tobytes()).hexdigest())
"""


def _start(mkl_cbwr: str | None) -> subprocess.Popen[str]:
    env = {k: v for k, v in os.environ.items() if k != "MKL_CBWR"}
    if mkl_cbwr is not None:
        env["MKL_CBWR"] = mkl_cbwr
    return subprocess.Popen(
        [sys.executable, "-c", _CHILD], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip


def _output(child: subprocess.Popen[str]) -> list[str]:
    out, err = child.communicate(timeout=600)
    assert child.returncode == 0, err
    return out.split()


def test_a_fresh_process_pins_mkls_code_path_before_its_first_product() -> None:
    """Loading the agent sets ``MKL_CBWR`` in time: its actions are those of a process
    started with it (unpinned, this AVX-512 machine's MKL takes another path and other
    actions within these 150 steps)."""
    unset, preset = _start(None), _start(MKL_CODE_PATH)  # side by side: mostly imports
    pinned, digest = _output(unset)
    assert pinned == MKL_CODE_PATH
    assert _output(preset) == [MKL_CODE_PATH, digest]
    assert len(digest) == len(hashlib.sha256().hexdigest())
