"""The model-based reference controller ``lqr-kf`` (heave_gym.controllers.lqr_kf).

Its design against the model it is built on (stable closed loop and estimator, a steady-state
filter that removes a constant bias), its policy interface, and the closed-loop claim it is the
reference for: on scenario A it beats the paper's controller on residual swing, tool-point error
and settling at once (nominal rig) and leaves at most a third of its residual swing on the
randomised rig (issue 28). Rankings with margin, not figures: the plant is being refined.
"""

from __future__ import annotations

import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.control.control_laws import pendulum_state_space
from heave_gym.controllers import AnalyticController, LQRKFController
from heave_gym.controllers.lqr_kf import design_lqr_kf, load_lqr_kf
from heave_gym.envs import ENV_IDS
from heave_gym.evaluation import builtin_factory
from heave_gym.evaluation.rollout import evaluate
from heave_gym.params import load_rig

RIG = load_rig()
PARAMS = load_lqr_kf()
DT = 0.02
SEEDS = [1000, 1001, 1002]


def test_design_is_stable_and_follows_the_rig() -> None:
    d = design_lqr_kf(RIG, PARAMS, DT)
    assert np.all(np.abs(d.poles) < 1.0)
    assert np.all(np.abs(d.filter_poles) < 1.0)
    closed = d.A - d.B @ d.K[None, :]
    assert np.allclose(np.sort(np.abs(np.linalg.eigvals(closed))), np.sort(np.abs(d.poles)))
    # the pendulum block of the model is the paper's eq. 29-30, discretised
    Ap, _ = pendulum_state_space(RIG)
    assert np.allclose(d.A[2:, 2:], np.eye(2) + Ap * DT, atol=0.05 * DT * np.abs(Ap).max())
    # the tool point is a double integrator of the input
    assert d.A[0, 1] == pytest.approx(DT) and d.B[1, 0] == pytest.approx(DT)
    # a longer payload is another design
    longer = load_rig({"pendulum": {"length": RIG.pendulum.length * 1.5}})
    assert not np.allclose(design_lqr_kf(longer, PARAMS, DT).K, d.K)


def test_filter_learns_a_constant_angle_bias() -> None:
    """At rest with a biased angle reading the estimate converges to zero angle and the bias:
    the filter's bias state is observable through the unbiased rate."""
    d = design_lqr_kf(RIG, PARAMS, DT)
    bias = 3.0e-3
    x = np.zeros(3)
    y = np.array([bias, 0.0])
    for _ in range(5000):  # 100 s
        post = x + d.M @ (y - d.C @ x)
        x = d.F @ post
    assert post[2] == pytest.approx(bias, rel=0.05)
    assert abs(post[0]) < 0.05 * bias


def test_bad_input_is_named() -> None:
    with pytest.raises(ValueError, match="accel_noise"):
        load_lqr_kf({"kalman": {"accel_noise": -1.0}})
    with pytest.raises(ValueError, match="control_period"):
        design_lqr_kf(RIG, PARAMS, 0.0)
    import gymnasium as gym

    env = gym.make(ENV_IDS["A"], action_mode="residual")
    with pytest.raises(ValueError, match="residual"):
        LQRKFController(env)
    env.close()


@pytest.mark.parametrize("mode", ["toolpoint_velocity", "joint_velocity", "valve"])
def test_predict_contract(mode: str) -> None:
    import gymnasium as gym

    env = gym.make(ENV_IDS["A"], action_mode=mode)
    controller = LQRKFController(env)
    obs, _ = env.reset(seed=0)
    action, state = controller.predict(obs, episode_start=np.array([True]))
    assert action.shape == env.action_space.shape and action.dtype == np.float32
    assert np.all(np.abs(action) <= 1.0) and state is None
    batch, _ = controller.predict(np.stack([obs, obs]))
    assert batch.shape == (2, *env.action_space.shape)
    env.close()


def _means(policy: object, **env_kwargs: object) -> dict[str, float]:
    runs = evaluate(policy, ENV_IDS["A"], env_kwargs, SEEDS)
    names = ("residual_pendulum_angle_deg", "rms_tool_point_error", "settling_time")
    return {name: float(np.mean([getattr(m, name) for m in runs])) for name in names}


def test_beats_analytic_on_scenario_a() -> None:
    """Nominal: better on all three of A's metrics at once; randomised: ≤ 1/3 of the residual
    swing (issue 28: 0.091° vs 0.150° nominal, 0.093° vs 0.481° randomised)."""
    reference = builtin_factory("lqr-kf")
    analytic = builtin_factory("analytic")
    ours, theirs = _means(reference), _means(analytic)
    assert ours["residual_pendulum_angle_deg"] < 0.8 * theirs["residual_pendulum_angle_deg"]
    assert ours["rms_tool_point_error"] < theirs["rms_tool_point_error"]
    assert ours["settling_time"] < 0.8 * theirs["settling_time"]
    ours_r, theirs_r = _means(reference, randomize=True), _means(analytic, randomize=True)
    assert ours_r["residual_pendulum_angle_deg"] * 3.0 <= theirs_r["residual_pendulum_angle_deg"]


def test_builtin_is_the_controller() -> None:
    import gymnasium as gym

    env = gym.make(ENV_IDS["A"])
    assert isinstance(builtin_factory("lqr-kf")(env), LQRKFController)
    assert type(builtin_factory("analytic")(env)) is AnalyticController
    env.close()
