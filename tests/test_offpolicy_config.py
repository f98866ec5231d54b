"""Validation of the off-policy collection keys (``train_freq``, ``gradient_steps``,
``learning_starts``, ``batch_size``, ``buffer_size``), which set SAC's env steps per CPU
second (configs/agents/sac.yaml): a bad value stops with one line naming the key, the value
and what was expected, before any env or model is built."""

from __future__ import annotations

from typing import Any

import pytest

pytest.importorskip("stable_baselines3")

from heave_gym.evaluation import UsageError
from heave_gym.rl import hyperparameters as hp

ENV_ID = "HeaveCrane-ScenarioA-v0"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"gradient_steps": 0}, "gradient_steps = 0: expected a positive integer, or -1"),
        ({"gradient_steps": 2.5}, "gradient_steps = 2.5: expected a positive integer"),
        ({"train_freq": 0}, "train_freq = 0: expected a positive integer of vector steps"),
        ({"train_freq": [1, "epoch"]}, "train_freq = [1, 'epoch']: expected"),
        ({"learning_starts": -1}, "learning_starts = -1: expected an integer >= 0"),
        ({"batch_size": True}, "batch_size = True: expected a positive integer"),
        ({"batch_size": 512, "buffer_size": 256}, "batch_size = 512 exceeds buffer_size = 256"),
    ],
)
@pytest.mark.parametrize("algo", ["sac", "td3", "tqc"])
def test_bad_collection_keys_stop_with_the_key_and_value(
    algo: str, overrides: dict[str, Any], message: str
) -> None:
    with pytest.raises(UsageError, match=message.replace("[", r"\[").replace("]", r"\]")):
        hp.load_hyperparameters(algo, ENV_ID, overrides=overrides)


def test_good_collection_keys_pass_as_given() -> None:
    good = {"train_freq": [1, "episode"], "gradient_steps": -1, "learning_starts": 0,
            "buffer_size": 1e6, "batch_size": 64}  # fmt: skip
    merged = hp.load_hyperparameters("sac", ENV_ID, overrides=good)
    assert {key: merged[key] for key in good} == good
    # PPO's batch_size is a minibatch of its rollout, not checked against a replay buffer
    assert hp.load_hyperparameters("ppo", ENV_ID, overrides={"batch_size": 64})["batch_size"] == 64
