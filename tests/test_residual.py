"""Residual RL set up as the literature does it (issue 31; heave_gym.rl.residual).

An untrained residual agent, SB3's SAC built by ``heave-gym train``'s own model builder with the
project's residual config, acts exactly 0 and so reproduces its base controller's episodes
(the paper's law, or the model-based reference ``lqr-kf``); the observation carries the base's
command and internal state (equal to the same law run independently on the measurements); the
critic burn-in holds the actor and the entropy coefficient bit for bit while the critic learns.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.control.control_laws import ToolPointColumns, ToolPointLaw
from heave_gym.control.lqr_kf_law import LQRKFLaw
from heave_gym.envs import ENV_IDS, EnvConfig, HeaveCraneEnv, HeaveCraneVectorEnv, layouts
from heave_gym.evaluation import builtin_factory
from heave_gym.evaluation.policies import ZeroPolicy
from heave_gym.evaluation.rollout import evaluate
from heave_gym.params import load_lqr_kf
from heave_gym.rl.common import UsageError
from heave_gym.rl.hyperparameters import load_hyperparameters
from heave_gym.rl.residual import ResidualSAC, zero_residual_output
from heave_gym.rl.train import TrainOptions, build_model, plan_run
from heave_gym.sb3 import make_vec_env

SEEDS = [1000, 1001]
FAST = {"model": "kinematic"}  # the kinematic tier keeps the episodes fast


def _untrained(tmp_path: Path, env_id: str, env_kwargs: dict[str, Any], **options: Any) -> Any:
    """The model ``heave-gym train`` would start from (nothing is trained or written)."""
    plan = plan_run(
        TrainOptions(
            algo="sac", env_id=env_id, env_kwargs=env_kwargs, out=tmp_path / "run", verbose=0,
            n_envs=1, **options,
        )
    )  # fmt: skip
    return build_model(plan).model


def _primary(scenario: str, policy: Any, env_kwargs: dict[str, Any]) -> list[float]:
    """The scenario's primary metric (the benchmark ranks by it) of one episode per seed."""
    metric = EnvConfig(scenario=scenario).resolved.scenario.primary_metric
    runs = evaluate(policy, ENV_IDS[scenario], env_kwargs, SEEDS)
    return [float(getattr(m, metric)) for m in runs]


@pytest.mark.parametrize("base", ["analytic", "lqr-kf"])
@pytest.mark.parametrize("scenario", ["A", "SeaState"])
def test_untrained_residual_agent_is_its_base_controller(
    tmp_path: Path, base: str, scenario: str
) -> None:
    env_id = ENV_IDS[scenario]
    residual = {"action_mode": "residual", "residual_base": base, **FAST}
    model = _untrained(tmp_path, env_id, residual)
    assert isinstance(model, ResidualSAC) and model.actor_burn_in > 0
    assert model.use_sde and model.use_sde_at_warmup  # no uniform warm-up
    # the agent, deterministic: exactly the zero residual, i.e. the env's base command alone
    agent = _primary(scenario, model, residual)
    assert agent == _primary(scenario, ZeroPolicy(2), residual)
    # ... which is the base controller driving the rig itself, through the tool-point action
    alone = _primary(scenario, builtin_factory(base), FAST)
    assert agent == alone
    assert abs(alone[0] - alone[1]) > 1e-3 * alone[0]  # the seeds differ: the test can tell


def test_without_zero_init_the_untrained_agent_is_not_its_base(tmp_path: Path) -> None:
    """What the zero initialisation is for: SB3's default actor does not act 0 (issue 31: three
    untrained default residuals left 0.31-0.43° against the base's 0.30° on randomised A)."""
    env_id = ENV_IDS["A"]
    residual = {"action_mode": "residual", **FAST}
    model = _untrained(tmp_path, env_id, residual, hyperparams={"zero_init": False})
    action, _ = model.predict(
        np.zeros((1, model.observation_space.shape[0]), np.float32), deterministic=True
    )
    assert np.any(action != 0.0)
    zero_residual_output(model)
    action, _ = model.predict(
        np.ones((3, model.observation_space.shape[0]), np.float32), deterministic=True
    )
    assert np.all(action == 0.0)


def _law(base: str, task: Any) -> ToolPointLaw | LQRKFLaw:
    if base == "analytic":
        return ToolPointLaw(task.rig, task.analytic, task.control_period)
    return LQRKFLaw(task.rig, task.analytic, load_lqr_kf(), task.control_period)


@pytest.mark.parametrize("base", ["analytic", "lqr-kf"])
def test_observation_carries_the_base_controllers_state(base: str) -> None:
    """The last entries are the base's command and state after it read this observation: the
    same law run independently on the measured entries gives them (to float32 rounding)."""
    env = HeaveCraneEnv("A", action_mode="residual", residual_base=base, **FAST)
    task = env.task
    layout = task.layout
    entries = layouts.RESIDUAL_OBSERVATION[base]
    names = [e.name for e in entries]
    assert list(layout.names[-len(entries) :]) == names
    assert names[2:] == [f"base_{n}" for n in _law(base, task).STATE_NAMES]
    at = layout.index(names[0])
    law = _law(base, task)
    columns = ToolPointColumns.from_index(layout.index)
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=3)
    moved, measured = [], []
    for step in range(300):
        values = layout.decode(obs[None])
        command = law.command(values, columns)
        limit = task.analytic.toolpoint_speed_limit  # the command as a tool-point action gives it
        command = np.clip(command / limit, -1.0, 1.0).astype(np.float32).astype(float) * limit
        expected = np.concatenate([command[0], law.state()[0]])
        scale = layout.scale[at:]
        # float32 rounding of the scaled entries: well below a millionth of each scale
        assert np.all(np.abs(values[0, at:] - expected) <= 1e-6 * scale), step
        np.testing.assert_array_equal(task.baseline_command()[0], command[0])
        moved.append(expected)
        measured.append(values[0, layout.index("q4")])
        action = rng.uniform(-1.0, 1.0, 2).astype(np.float32) if step % 2 else np.zeros(2)
        obs, *_ = env.step(action)
    moved_array = np.array(moved)
    assert np.all(np.ptp(moved_array, axis=0) > 0.0)  # every entry was exercised
    # the base's angle is its own (filtered or estimated), not the measurement it read:
    # the state adds what the measured q4 does not hold
    lag = np.abs(moved_array[:, 2] - np.array(measured))
    assert lag.max() > 0.01  # rad


def test_vector_env_rows_are_single_envs_with_the_base_state() -> None:
    """Row i of a vector env seeded s is the single env seeded s + i, base entries included,
    across a reset of one row (the base's state of a reset row is computed for that row)."""
    settings = {"action_mode": "residual", "residual_base": "lqr-kf", **FAST}
    vector = HeaveCraneVectorEnv(num_envs=2, scenario="A", **settings)
    singles = [HeaveCraneEnv("A", **settings) for _ in range(2)]
    obs, _ = vector.reset(seed=7)
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(obs[i], single.reset(seed=7 + i)[0])
    rng = np.random.default_rng(1)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (2, 2)).astype(np.float32)
        obs, *_ = vector.step(actions)
        for i, single in enumerate(singles):
            np.testing.assert_array_equal(obs[i], single.step(actions[i])[0])
    # a reset of row 1 alone, as an autoreset does: row 0's base state goes on untouched
    vector.task.reset_row(1, np.random.default_rng(11))
    singles[1].task.reset_row(0, np.random.default_rng(11))
    np.testing.assert_array_equal(vector.task.observation[1], singles[1].task.observation[0])
    actions = np.zeros((2, 2), np.float32)
    vector.task.step(actions)
    for i, single in enumerate(singles):
        single.task.step(actions[i])
        np.testing.assert_array_equal(vector.task.observation[i], single.task.observation[0])


def test_residual_base_is_validated() -> None:
    with pytest.raises(ValueError, match=r"residual_base = 'pid': expected one of"):
        EnvConfig(action_mode="residual", residual_base="pid")
    with pytest.raises(ValueError, match=r"residual_base = 'lqr-kf' with action_mode"):
        EnvConfig(residual_base="lqr-kf")
    # the default leaves the other modes' identity as it was
    assert "residual_base" not in EnvConfig().to_dict()
    assert EnvConfig(**EnvConfig(action_mode="residual", residual_base="lqr-kf").to_dict()) == (
        EnvConfig(action_mode="residual", residual_base="lqr-kf")
    )


def test_residual_block_applies_to_residual_runs_only() -> None:
    env_id = ENV_IDS["SeaState"]
    plain = load_hyperparameters("sac", env_id)
    residual = load_hyperparameters("sac", env_id, residual=True)
    assert "zero_init" not in plain and not plain.get("use_sde_at_warmup", False)
    assert residual["zero_init"] is True and residual["use_sde_at_warmup"] is True
    assert residual["actor_burn_in"] > residual["learning_starts"]
    # the reward (not the observation) scaled in training: the saved agent needs no statistics
    from heave_gym.rl.hyperparameters import reward_normalization

    assert reward_normalization(plain) is None
    scaled = reward_normalization(residual)
    assert scaled is not None and scaled["norm_reward"] is True and scaled["norm_obs"] is False
    with pytest.raises(UsageError, match="actor_burn_in = -5"):
        load_hyperparameters("sac", env_id, overrides={"actor_burn_in": -5}, residual=True)
    with pytest.raises(UsageError, match="unknown hyperparameter"):
        load_hyperparameters("sac", env_id, overrides={"actor_burn_in": 5})  # not residual


def _parameters(module: torch.nn.Module) -> list[torch.Tensor]:
    return [p.detach().clone() for p in module.parameters()]


@pytest.mark.parametrize("burn_in", [10_000, 0])
def test_critic_burn_in_holds_the_actor(burn_in: int) -> None:
    """Within the burn-in the actor and the entropy coefficient stay bit for bit, the critic
    learns; without it (0) the actor moves as plain SAC's."""
    env = make_vec_env(ENV_IDS["A"], 1, seed=0, action_mode="residual", **FAST)
    model = ResidualSAC(
        "MlpPolicy", env, actor_burn_in=burn_in, learning_starts=50, batch_size=32,
        use_sde=True, use_sde_at_warmup=True, ent_coef="auto_0.01", seed=0, device="cpu",
        policy_kwargs={"net_arch": [16, 16]},
    )  # fmt: skip
    zero_residual_output(model)
    actor, critic = _parameters(model.actor), _parameters(model.critic)
    alpha = model.log_ent_coef.detach().clone()
    model.learn(200)
    same_actor = all(
        torch.equal(a, b) for a, b in zip(actor, model.actor.parameters(), strict=True)
    )
    critic_moved = any(
        not torch.equal(a, b) for a, b in zip(critic, model.critic.parameters(), strict=True)
    )
    assert critic_moved
    assert same_actor == (burn_in > 0)
    assert torch.equal(alpha, model.log_ent_coef.detach()) == (burn_in > 0)
