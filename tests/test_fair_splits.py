"""Fair splits (issue 28): a split or a randomised draw changes the plant, never the design model
of a benchmark controller; the oracle is redesigned for the true plant; a user's own ``params``
(outside a split) is the design rig."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.controllers import AnalyticController, LQRKFController, OracleController
from heave_gym.envs import ENV_IDS
from heave_gym.evaluation import builtin_factory
from heave_gym.evaluation.splits import load_splits, split_env_kwargs
from heave_gym.sb3 import make_vec_env


def _nominal_gains() -> tuple[np.ndarray, np.ndarray]:
    env = gym.make(ENV_IDS["A"])
    try:
        return AnalyticController(env).law.design.K, LQRKFController(env).design.K
    finally:
        env.close()


@pytest.mark.parametrize("split", ["ood", "randomized"])
def test_a_split_changes_the_plant_not_the_design(split: str) -> None:
    analytic_k, reference_k = _nominal_gains()
    kwargs = split_env_kwargs([split], "A", {})[split]
    venv = make_vec_env(ENV_IDS["A"], 2, monitor=False, **kwargs)
    try:
        venv.unwrapped.set_seeds([1000, 1001])
        obs = venv.reset()
        task = venv.unwrapped.task
        plant = task.plants[0].pendulum
        if split == "ood":
            assert plant.mass == load_splits()["ood"].plant["pendulum.mass"]
        assert task.rig.pendulum.mass != plant.mass  # the simulated payload is not nominal
        starts = np.ones(2, dtype=bool)
        # the benchmark's controllers: the nominal design whatever the split
        for name, gain in (("analytic", analytic_k), ("lqr-kf", reference_k)):
            controller = builtin_factory(name)(venv)
            controller.predict(obs, episode_start=starts)
            k = controller.law.design.K if name == "analytic" else controller.design.K
            assert np.array_equal(k, gain), name
        # the oracle: one design per row, for its true plant
        oracle = builtin_factory("analytic-oracle")(venv)
        assert isinstance(oracle, OracleController)
        action, _ = oracle.predict(obs, episode_start=starts)
        assert action.shape == (2, 2) and np.all(np.abs(action) <= 1.0)
        for row, controller in enumerate(oracle.rows):
            assert controller.rig == task.plants[row]
            assert not np.allclose(controller.law.design.K, analytic_k)
    finally:
        venv.close()


def test_user_params_outside_a_split_are_the_design_rig() -> None:
    """A user's env for a 3.5 kg payload gets a baseline designed for 3.5 kg; the ood split's
    3.5 kg plant does not (its design stays nominal)."""
    analytic_k, _ = _nominal_gains()
    env = gym.make(ENV_IDS["A"], params={"pendulum": {"mass": 3.5}})
    try:
        own = AnalyticController(env)
        assert own.rig.pendulum.mass == 3.5
        assert not np.allclose(own.law.design.K, analytic_k)
        ood = split_env_kwargs(["ood"], "A", {})["ood"]
        oracle_env = make_vec_env(ENV_IDS["A"], 1, monitor=False, **ood)
        oracle_env.unwrapped.set_seeds([1000])
        obs = oracle_env.reset()
        oracle = OracleController(oracle_env)
        oracle.predict(obs, episode_start=np.array([True]))
        # the oracle on the ood plant designs what the user's own 3.5 kg rig designs
        assert np.allclose(oracle.rows[0].law.design.K, own.law.design.K)
        oracle_env.close()
    finally:
        env.close()


def test_a_split_may_not_change_the_design_rig(tmp_path) -> None:
    from heave_gym.evaluation.splits import _load

    path = tmp_path / "splits.yaml"
    path.write_text(
        "bad:\n  env: {params: {pendulum: {mass: 3.0}}}\n  plant: {pendulum.mass: 3.0}\n"
    )
    with pytest.raises(ValueError, match=r"env\.params with plant"):
        _load(path)
    path.write_text("bad:\n  plant: {pendulum.mass: heavy}\n")
    with pytest.raises(ValueError, match=r"plant\['pendulum.mass'\] = 'heavy'"):
        _load(path)
