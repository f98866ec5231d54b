"""The analytic controller: each layer on its own, the policy interface, and closed-loop scores.

Layers: the pendulum LQR against the closed-form solution of the 2-state Riccati equation; the
weighted pseudo-inverse and the null-space motion (eq. 11–14); the valve feed-forward against
eq. 17; the PID's anti-windup; the tracking law. Then the controller driven from observations
against the controller driven from the true state, its ``predict()`` contract in every action
mode, and its episode return against zero and uniform random actions on every scenario.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # registers the environments; ENV_IDS
from heave_gym.control.control_laws import ToolPointLaw, pendulum_lqr, pendulum_state_space
from heave_gym.control.servo import (
    G_MIN_DP,
    N_SERVO_STATE,
    limit_cost_gradient,
    pack_servo,
    resolve_redundancy,
    servo_opening,
    valve_feedforward,
    weighted_pseudo_inverse,
)
from heave_gym.controllers import VALVE_MODE_PID, AnalyticController
from heave_gym.envs.randomization import DEFAULT_RANDOMIZATION, Randomization, RandomizationRanges
from heave_gym.envs.scenarios import reference_at
from heave_gym.metrics import episode_metrics, record_episode
from heave_gym.model.hydraulics import valve_flows
from heave_gym.model.kinematics import (
    forward,
    inverse_kinematics,
    inverse_kinematics_with_margin,
    jacobian_array,
    tool_point_velocity_batch,
)
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_DPN,
    C_QN,
    P_PS,
    P_PT,
    P_SW_LEAKAGE,
    S_QD,
    cylinder_index,
    pack_params,
)
from heave_gym.params import load_analytic, load_rig, load_servo
from heave_gym.sim.simulator import PHYSICS_RATE, CraneBatch

RIG = load_rig()
P = pack_params(RIG)
SERVO = load_servo()
GAINS = pack_servo(SERVO)
LIMITS = np.array(RIG.joint_limits.as_list())
L1, L2 = RIG.link_lengths

# analytic.yaml overrides that switch the tool-point law's pendulum signal conditioning off:
# the paper's law exactly (eq. 32, a pure integral of the unfiltered LQR output)
PAPER_LAW = {"lqr": {"filter_hz": None, "washout_time": None}}


def random_joints(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` joint vectors (q1, q2, q3) uniform inside the joint limits."""
    return LIMITS[:, 0] + rng.random((n, 3)) * (LIMITS[:, 1] - LIMITS[:, 0])


# --- layer 2: pendulum LQR -------------------------------------------------------------------
def closed_form_lqr(
    a: float, c: float, beta: float, q1: float, q2: float, r: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K, S and the closed-loop eigenvalues for A = [[0, 1], [−a, −c]], B = [0, −β]ᵀ,
    Q = diag(q1, q2), R = r, by solving AᵀS + SA − S B R⁻¹ Bᵀ S + Q = 0 by hand.

    With S = [[s1, s2], [s2, s3]] and γ = β²/r the three scalar equations are
      (1,1)  γ s2² + 2a s2 − q1 = 0
      (2,2)  γ s3² + 2c s3 − (2 s2 + q2) = 0
      (1,2)  s1 = a s3 + c s2 + γ s2 s3
    and the stabilising (positive definite) solution takes the positive roots. K = R⁻¹BᵀS =
    −(β/r)(s2, s3); A − BK = [[0, 1], [−(a + γ s2), −(c + γ s3)]].
    """
    gamma = beta**2 / r
    s2 = (-a + math.sqrt(a * a + gamma * q1)) / gamma
    s3 = (-c + math.sqrt(c * c + gamma * (2.0 * s2 + q2))) / gamma
    s1 = a * s3 + c * s2 + gamma * s2 * s3
    K = np.array([[-beta / r * s2, -beta / r * s3]])
    S = np.array([[s1, s2], [s2, s3]])
    stiffness = a + gamma * s2  # = √(a² + γ q1)
    damping = c + gamma * s3  # = √(c² + γ (2 s2 + q2))
    disc = complex(damping * damping - 4.0 * stiffness)
    E = np.array([(-damping + disc**0.5) / 2.0, (-damping - disc**0.5) / 2.0])
    return K, S, E


@pytest.mark.parametrize(
    ("rig_overrides", "weights"),
    [
        (None, None),
        (None, {"angle_max": 1.0, "rate_max": 1.0}),
        ({"pendulum": {"mass": 3.0, "length": 0.5, "damping": 0.2}}, {"accel_max": 4.0}),
        ({"pendulum": {"inertia": 0.0, "damping": 0.0}}, {"angle_max": 0.02, "rate_max": 5.0}),
    ],
)
def test_lqr_gain_matches_the_closed_form_riccati_solution(
    rig_overrides: dict[str, Any] | None, weights: dict[str, float] | None
) -> None:
    rig = load_rig(rig_overrides)
    design = pendulum_lqr(rig, load_analytic(None if weights is None else {"lqr": weights}))
    A, B = pendulum_state_space(rig)
    a, c, beta = -A[1, 0], -A[1, 1], -B[1, 0]
    K, S, E = closed_form_lqr(a, c, beta, design.Q[0, 0], design.Q[1, 1], design.R[0, 0])
    np.testing.assert_allclose(design.K, K, rtol=1e-9, atol=0)
    np.testing.assert_allclose(design.S, S, rtol=1e-9, atol=0)
    by_imag = np.argsort(np.imag(design.E))
    np.testing.assert_allclose(design.E[by_imag], E[np.argsort(np.imag(E))], rtol=1e-9, atol=0)
    assert np.all(np.linalg.eigvalsh(S) > 0) and np.all(np.real(E) < 0)


# --- layer 3: redundancy resolution ---------------------------------------------------------
def test_weighted_pseudo_inverse_identities() -> None:
    rng = np.random.default_rng(0)
    w_inv = (2.0 * np.asarray(SERVO.joint_velocity_limits)) ** 2  # W⁻¹ = (v^U − v^L)²
    out = np.zeros((3, 2))
    for q in random_joints(rng, 200):
        J = jacobian_array(q, L1, L2)
        weighted_pseudo_inverse(*J.ravel(), *w_inv, out)
        np.testing.assert_allclose(J @ out, np.eye(2), atol=1e-12)
        null = np.eye(3) - out @ J
        np.testing.assert_allclose(J @ null, 0.0, atol=1e-12)
        expected = np.diag(w_inv) @ J.T @ np.linalg.inv(J @ np.diag(w_inv) @ J.T)
        np.testing.assert_allclose(out, expected, rtol=1e-10, atol=1e-13)


def _joint_cost(q: np.ndarray) -> float:
    """h(q) of eq. 14."""
    mid = LIMITS.mean(axis=1)
    return float(np.sum(((q - mid) / (mid - LIMITS[:, 1])) ** 2) / 3.0)


def _null_motion(q: np.ndarray, gains: np.ndarray = GAINS) -> np.ndarray:
    qd = np.zeros(3)
    resolve_redundancy(P, gains, np.array([*q, 0.0]), 0.0, 0.0, np.zeros((3, 2)), qd)
    return qd


def test_redundancy_resolution_tracks_the_command_and_self_motion_keeps_the_tool() -> None:
    rng = np.random.default_rng(1)
    for q in random_joints(rng, 200):
        J = jacobian_array(q, L1, L2)
        np.testing.assert_allclose(J @ _null_motion(q), 0.0, atol=1e-12)
        xd = rng.uniform(-0.3, 0.3, 2)
        qd = np.zeros(3)
        resolve_redundancy(P, GAINS, q, xd[0], xd[1], np.zeros((3, 2)), qd)
        np.testing.assert_allclose(J @ qd, xd, atol=1e-12)
    # the analytic gradient is the derivative of h
    q = random_joints(rng, 1)[0]
    step = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = step
        numeric = (_joint_cost(q + dq) - _joint_cost(q - dq)) / (2 * step)
        assert limit_cost_gradient(P, j, q[j]) == pytest.approx(numeric, rel=1e-6)


def test_self_motion_lowers_h_with_equal_joint_weights() -> None:
    """With W ∝ I the projector is orthogonal, so −k_h ∂h/∂q projected is a descent direction."""
    gains = pack_servo(load_servo({"joint_velocity_limits": [0.3, 0.3, 0.3]}))
    rng = np.random.default_rng(2)
    for q in random_joints(rng, 500):
        grad = np.array([limit_cost_gradient(P, j, q[j]) for j in range(3)])
        qd = _null_motion(q, gains)
        if np.linalg.norm(qd) < 1e-9:  # at the constrained optimum of h
            continue
        assert grad @ qd < 0.0


def _manifold(target: tuple[float, float], q3: float) -> np.ndarray | None:
    """The joints reaching ``target`` (m) with telescope ``q3`` (elbow q2 ≥ 0), or None."""
    x, y = target
    reach = L2 + q3
    cos_q2 = (x * x + y * y - L1 * L1 - reach * reach) / (2.0 * L1 * reach)
    if abs(cos_q2) > 1.0:
        return None
    q2 = math.acos(cos_q2)
    q1 = math.atan2(y, x) + math.atan2(reach * math.sin(q2), L1 + reach * math.cos(q2))
    q = np.array([q1, q2, q3])
    return q if np.all((q >= LIMITS[:, 0]) & (q <= LIMITS[:, 1])) else None


@pytest.mark.parametrize("target", [(1.0, 1.0), (1.4, 0.7)])
def test_self_motion_lowers_h_away_from_its_optimum_on_the_scenario_manifolds(
    target: tuple[float, float],
) -> None:
    """Along the self-motion manifold of the scenario targets, away from the optimum of h, the
    null-space motion keeps the tool point (J q̇ = 0) and lowers h (∂h/∂q · q̇ < 0)."""
    best = inverse_kinematics(RIG, target)
    assert best is not None
    checked = 0
    for q3 in np.linspace(0.0, 0.5, 51):
        q = _manifold(target, float(q3))
        if q is None or abs(q3 - best[2]) < 0.08:
            continue
        grad = np.array([limit_cost_gradient(P, j, q[j]) for j in range(3)])
        qd = _null_motion(q)
        np.testing.assert_allclose(jacobian_array(q, L1, L2) @ qd, 0.0, atol=1e-12)
        assert grad @ qd < 0.0, f"h rises at q = {q}"
        checked += 1
    assert checked >= 10


def test_weighted_self_motion_lowers_h_everywhere() -> None:
    """q̇0 = −k_h W⁻¹ ∂h/∂q projected by I − J_W† J (a W-orthogonal projector) descends h
    everywhere in the joint box, whatever the joint weights."""
    rng = np.random.default_rng(3)
    for q in random_joints(rng, 2000):
        grad = np.array([limit_cost_gradient(P, j, q[j]) for j in range(3)])
        assert grad @ _null_motion(q) <= 0.0


# --- layer 4: valve feed-forward and PID ----------------------------------------------------
def _cylinder(joint: int, offset: int) -> float:
    from heave_gym.model.layout import cylinder_index

    return float(P[cylinder_index(joint, offset)])


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_feedforward_inverts_the_orifice_equation(joint: int) -> None:
    """u = valve_feedforward(v) passes Q_N u √(Δp/Δp_N) = A_A v (eq. 17, 19) for Δp by eq. 18."""
    rng = np.random.default_rng(10 + joint)
    area, flow_n, dp_n = _cylinder(joint, C_AA), _cylinder(joint, C_QN), _cylinder(joint, C_DPN)
    ps, pt, min_dp = P[P_PS], P[P_PT], GAINS[G_MIN_DP]
    checked = 0
    for _ in range(400):
        v = rng.uniform(-0.08, 0.08)
        p_a = rng.uniform(pt, ps)
        u = valve_feedforward(P, GAINS, joint, v, p_a)
        dp = ps - p_a if v >= 0 else p_a - pt
        assert math.copysign(1.0, u) == math.copysign(1.0, v)
        if dp >= min_dp:
            assert flow_n * u * math.sqrt(dp / dp_n) == pytest.approx(area * v, rel=1e-12)
            checked += 1
        else:  # the floor: the drop it divides by is min_pressure_drop
            assert u == pytest.approx(area * v / flow_n * math.sqrt(dp_n / min_dp), rel=1e-12)
    assert checked > 300


_P_IDEAL = P.copy()
_P_IDEAL[P_SW_LEAKAGE] = 0.0


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_feedforward_opening_gives_the_demanded_flow_in_the_plant_valve(joint: int) -> None:
    """The plant's valve (eq. 17 with a laminar core of width Δp_lam) at the feed-forward opening
    delivers A_A v into chamber A, up to its laminar factor (1 + (Δp_lam/Δp)²)^(−1/4). Eq. 19
    inverts the critically centred valve: the plant's null leakage (docs/model.md §3.2) is
    switched off here; near null it is a deviation the PID takes up."""
    P = _P_IDEAL
    rng = np.random.default_rng(20 + joint)
    area = _cylinder(joint, C_AA)
    ps, pt, lam = P[P_PS], P[P_PT], RIG.hydraulics.laminar_pressure
    for _ in range(200):
        v = rng.uniform(-0.05, 0.05)
        p_a = rng.uniform(pt + 1.0e6, ps - 1.0e6)
        u = valve_feedforward(P, GAINS, joint, v, p_a)
        if abs(u) > 1.0:
            continue
        q_a, _, _ = valve_flows(P, joint, u, p_a, 0.5 * (ps + pt))
        dp = ps - p_a if v >= 0 else p_a - pt
        assert q_a == pytest.approx(area * v * (1.0 + (lam / dp) ** 2) ** -0.25, rel=1e-9)


def test_servo_pid_terms_and_anti_windup() -> None:
    gains = pack_servo(load_servo({"pid": {"kp": [2.0] * 3, "ki": [30.0] * 3, "kd": [0.01] * 3}}))
    state = np.zeros(N_SERVO_STATE)
    dt, p_a = 0.001, 4.0e6
    # unsaturated: u = ff + kp e + ki ∫e + kd ė, and the integral advances by e dt
    u = servo_opening(P, gains, 0, 0.02, 0.01, p_a, state, dt)
    ff = valve_feedforward(P, gains, 0, 0.02, p_a)
    assert u == pytest.approx(ff + 2.0 * 0.01 + 0.01 * 0.01 / dt)
    assert state[0] == pytest.approx(0.01 * dt)
    u = servo_opening(P, gains, 0, 0.02, 0.01, p_a, state, dt)
    assert u == pytest.approx(ff + 2.0 * 0.01 + 30.0 * 0.01 * dt)
    # saturated in the direction of the error: the integral is frozen, the output clipped
    before = state.copy()
    for _ in range(100):
        assert servo_opening(P, gains, 0, 0.5, 0.0, p_a, state, dt) == 1.0
    assert state[0] == before[0]
    # an error that pulls out of saturation integrates again. The reference is chosen so that
    # the unsaturated output lies inside the stroke: with the issue-11 boom bore (25 mm) the
    # feed-forward of 0.85 m/s is ≈ 5.4 against k_d ė ≈ −6 (0.5 m/s would saturate at −1)
    u = servo_opening(P, gains, 0, 0.85, 0.95, p_a, state, dt)
    assert -1.0 < u < 1.0
    assert state[0] == pytest.approx(before[0] - 0.1 * dt)


def test_dynamic_pressure_feedback_is_a_high_passed_load_pressure() -> None:
    """u = ff − k_pf (p_L − p_low), p_L = p_A − (A_B/A_A) p_B, p_low its backward-Euler
    low-pass of corner f_c primed at the first call: a load-pressure step Δ after priming
    takes Δ k_pf / (1 + w) off the opening (w = 2π f_c dt), and that decays by 1/(1 + w) per
    step, so a held load pressure is not fed back; without p_B (the control-rate valve loop)
    there is no such term. The filter keeps its state in the row's own N_SERVO_STATE
    columns: a neighbouring row's are untouched."""
    k_pf, corner, dt = 4.0e-8, 2.0, 0.001
    gains = pack_servo(
        load_servo(
            {
                "pid": {"ki": [0.0] * 3},
                "pressure_feedback": {"gain": [k_pf] * 3, "corner_hz": corner},
            }
        )
    )
    rows = np.zeros((2, N_SERVO_STATE))
    state = rows[0]
    ratio = P[cylinder_index(0, C_AB)] / P[cylinder_index(0, C_AA)]
    p_a, p_b = 3.0e6, 1.5e6
    ff = valve_feedforward(P, gains, 0, 0.0, p_a)
    assert servo_opening(P, gains, 0, 0.0, 0.0, p_a, state, dt, p_b) == pytest.approx(ff)
    step = 5.0e5
    w = 2.0 * math.pi * corner * dt
    expected = step / (1.0 + w)
    for _ in range(50):
        ff = valve_feedforward(P, gains, 0, 0.0, p_a + step)
        u = servo_opening(P, gains, 0, 0.0, 0.0, p_a + step, state, dt, p_b)
        assert u == pytest.approx(ff - k_pf * expected, rel=1e-9, abs=1e-12)
        expected /= 1.0 + w
    # the rod side enters through the area ratio
    before = state.copy()
    u = servo_opening(P, gains, 0, 0.0, 0.0, p_a + step, state, dt, p_b + step / ratio)
    low = before[6] + w / (1.0 + w) * (p_a + step - step - ratio * p_b - before[6])
    assert u == pytest.approx(ff - k_pf * (p_a - ratio * p_b - low), rel=1e-9, abs=1e-12)
    assert np.all(rows[1] == 0.0)
    # without p_B: feed-forward alone
    assert servo_opening(P, gains, 0, 0.0, 0.0, p_a, np.zeros(N_SERVO_STATE), dt) == (
        pytest.approx(valve_feedforward(P, gains, 0, 0.0, p_a))
    )


# --- layers 1-2: tracking law -----------------------------------------------------------------
def test_tracking_law_without_compensation() -> None:
    analytic = load_analytic({"tracking": {"kp": 2.5, "kd": 0.4}})
    law = ToolPointLaw(RIG, analytic, 0.02, n=3, compensation=False)
    rng = np.random.default_rng(4)
    x, xd, x_ref, xd_ref = (rng.normal(size=(3, 2)) for _ in range(4))
    command = law(x, xd, x_ref, xd_ref, rng.normal(size=3), rng.normal(size=3))
    np.testing.assert_allclose(command, xd_ref + 2.5 * (x_ref - x) + 0.4 * (xd_ref - xd))


def test_tracking_law_adds_the_integrated_lqr_command() -> None:
    analytic = load_analytic(PAPER_LAW)
    law = ToolPointLaw(RIG, analytic, 0.02, n=1, compensation=True)
    k = law.design.K[0]
    zeros = np.zeros((1, 2))
    q4, q4d = np.array([0.01]), np.array([-0.02])
    expected = 0.0
    for _ in range(5):
        command = law(zeros, zeros, zeros, zeros, q4, q4d)
        expected += -(k[0] * q4[0] + k[1] * q4d[0]) * 0.02
        np.testing.assert_allclose(command, [[expected, 0.0]], rtol=1e-12)
    # the integral is held within ±velocity_limit
    for _ in range(10_000):
        command = law(zeros, zeros, zeros, zeros, np.array([1.0]), np.array([0.0]))
    assert command[0, 0] == pytest.approx(analytic.lqr.velocity_limit)


def test_tracking_law_conditions_the_payload_signals_as_analytic_yaml_says() -> None:
    """Default analytic.yaml: the angle and rate pass a first-order low-pass (started at the
    first sample) and the integral leaks, v_k = e^(−dt/τ) v_(k−1) − K x̄_k dt; reset restarts
    both for the flagged rows only."""
    analytic = load_analytic()
    lqr = analytic.lqr
    assert lqr.filter_hz is not None and lqr.washout_time is not None
    dt = 0.02
    law = ToolPointLaw(RIG, analytic, dt, n=2, compensation=True)
    gain = 1.0 - math.exp(-2.0 * math.pi * lqr.filter_hz * dt)
    leak = math.exp(-dt / lqr.washout_time)
    k = law.design.K[0]
    zeros = np.zeros((2, 2))
    samples = [(0.05, -0.1), (-0.02, 0.3), (0.04, 0.2), (0.0, -0.25)]
    filtered = np.array(samples[0])
    velocity = 0.0
    for step, (q4, q4d) in enumerate(samples):
        sample = np.array([q4, q4d])
        filtered = sample if step == 0 else filtered + gain * (sample - filtered)
        velocity = leak * velocity - float(k @ filtered) * dt
        command = law(zeros, zeros, zeros, zeros, np.full(2, q4), np.full(2, q4d))
        np.testing.assert_allclose(command[:, 0], velocity, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(law.filtered, [filtered, filtered], rtol=1e-12)
    law.reset(np.array([True, False]))
    assert law.lqr_velocity[0] == 0.0 and law.fresh[0] and np.all(law.filtered[0] == 0.0)
    assert law.lqr_velocity[1] == pytest.approx(velocity) and not law.fresh[1]
    command = law(zeros, zeros, zeros, zeros, np.full(2, 0.03), np.full(2, 0.1))
    assert command[0, 0] == pytest.approx(-(k[0] * 0.03 + k[1] * 0.1) * dt, rel=1e-12)


# --- the controller ---------------------------------------------------------------------------
def _heave(task: Any) -> tuple[float, float]:
    b = task.batch
    phase = b.heave_omega[0] * b.time[0] + b.heave_phase[0]
    return (
        float(np.sum(b.heave_amp[0] * np.sin(phase))),
        float(np.sum(b.heave_amp[0] * b.heave_omega[0] * np.cos(phase))),
    )


def _true_values(task: Any, previous_action: np.ndarray) -> np.ndarray:
    """The observation values (SI, the layout's order) an ideal sensor suite would give."""
    state = task.batch.state[0]
    q, qd = state[0:3], state[4:7]
    z, zd = _heave(task)
    ref, ref_rate = reference_at(task.scenario.reference, float(task.batch.time[0]))
    ref_local = ref - np.array([0.0, z])
    rate_local = ref_rate - np.array([0.0, zd])
    point = np.array(forward(q[0], q[1], q[2], L1, L2))
    parts = [q, qd, state[3:4], state[7:8], point, ref_local, rate_local, ref_local - point]
    return np.concatenate([*parts, [z, zd], state[14:20], previous_action])


# The sensors' latencies at zero (docs/model.md §8): the observation is then the state now.
NO_LATENCY = {
    "encoder_latency": 0.0,
    "pressure_latency": 0.0,
    "imu_latency": 0.0,
    "mru_latency": 0.0,
}


@pytest.mark.parametrize("mode", ["toolpoint_velocity", "joint_velocity", "valve"])
def test_controller_from_observations_equals_controller_from_true_state(mode: str) -> None:
    """Sensor noise off, no sensor latency and ideal encoders (``encoder_resolution = 0``; by
    default the encoders stay quantised to 1.5e-4 rad even without noise): the controller fed
    the env's observations and one fed values built from the true state give the same actions.
    They differ only by the float32 rounding of the observation (≤ 6e-8 of each scale)."""
    env = gym.make(
        "HeaveCrane-ScenarioC-v0",
        action_mode=mode,
        sensor_noise=False,
        params={"sensors": {"encoder_resolution": 0.0, **NO_LATENCY}},
    )
    task = env.unwrapped.task
    from_obs = AnalyticController(env)
    from_truth = AnalyticController(env)
    obs, _ = env.reset(seed=5)
    previous = np.zeros(task.action_dim)
    for step in range(150):
        np.testing.assert_allclose(
            task.layout.decode(obs), _true_values(task, previous), rtol=1e-6, atol=1e-6
        )
        action, _ = from_obs.predict(obs)
        reference = from_truth.action_from_values(_true_values(task, previous)[None])[0]
        np.testing.assert_allclose(action, reference, atol=1e-6, err_msg=f"step {step}")
        obs, _, terminated, _, _ = env.step(action)
        previous = np.asarray(action, dtype=np.float64)
        assert not terminated


def test_controller_from_quantised_encoders_stays_within_the_quantisation_effect() -> None:
    """With the default encoders (1.5e-4 rad per count, kept when noise is off) the actions
    differ from the true-state controller's by at most what half a count on q1 and q2 does to
    the tool point through K_p: K_p (|J11| + |J12| + |J21| + |J22|) δ/2 / toolpoint_speed_limit
    (about 1.5e-3 here; measured 1.0e-3). The latencies are off, so that only the
    quantisation separates the two."""
    env = gym.make("HeaveCrane-ScenarioC-v0", sensor_noise=False, params={"sensors": NO_LATENCY})
    task = env.unwrapped.task
    from_obs, from_truth = AnalyticController(env), AnalyticController(env)
    half_count = 0.5 * task.rig.sensors.encoder_resolution
    obs, _ = env.reset(seed=5)
    previous = np.zeros(task.action_dim)
    worst = 0.0
    for _ in range(500):
        action, _ = from_obs.predict(obs)
        reference = from_truth.action_from_values(_true_values(task, previous)[None])[0]
        J = jacobian_array(task.batch.state[0, :3], L1, L2)
        bound = (
            from_obs.analytic.tracking.kp
            * np.abs(J[:, :2]).sum()
            * half_count
            / task.analytic.toolpoint_speed_limit
        )
        worst = max(worst, float(np.max(np.abs(action - reference))))
        assert np.all(np.abs(action - reference) <= bound + 1e-6)
        obs, *_ = env.step(action)
        previous = np.asarray(action, dtype=np.float64)
    assert worst > 0.0  # the quantisation is really there


def test_controller_reads_no_hidden_state() -> None:
    """After construction the controller needs nothing but observations: the task it was built
    from may lose its simulator entirely."""
    donor = gym.make("HeaveCrane-ScenarioA-v0")
    controller = AnalyticController(donor)
    reference = AnalyticController(gym.make("HeaveCrane-ScenarioA-v0"))
    donor.unwrapped.task.batch = None
    env = gym.make("HeaveCrane-ScenarioA-v0")
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        action, _ = controller.predict(obs)
        np.testing.assert_array_equal(action, reference.predict(obs)[0])
        obs, *_ = env.step(action)


@pytest.mark.parametrize("overrides", [None, PAPER_LAW], ids=["default", "paper"])
def test_controller_command_is_the_envs_tool_point_law(overrides: dict[str, Any] | None) -> None:
    """The command is ToolPointLaw's (the residual mode's baseline) on the decoded
    observation, scaled by the env's tool-point speed limit, with analytic.yaml's signal
    conditioning (default) or without it (the paper's law)."""
    env = gym.make("HeaveCrane-ScenarioA-v0")
    task = env.unwrapped.task
    controller = AnalyticController(env, analytic=overrides)
    law = ToolPointLaw(task.rig, load_analytic(overrides), task.control_period, 1)
    obs, _ = env.reset(seed=1)
    for _ in range(50):
        values = task.layout.decode(obs[None])
        ix = task.layout.index
        q, qd = values[:, ix("q1") : ix("q3") + 1], values[:, ix("q1_rate") : ix("q3_rate") + 1]
        xd = np.empty((1, 2))
        tool_point_velocity_batch(q.copy(), qd.copy(), L1, L2, xd)
        command = law(
            values[:, ix("tool_point_x") : ix("tool_point_y") + 1],
            xd,
            values[:, ix("reference_x") : ix("reference_y") + 1],
            values[:, ix("reference_rate_x") : ix("reference_rate_y") + 1],
            values[:, ix("q4")],
            values[:, ix("q4_rate")],
        )
        expected = np.clip(command[0] / task.analytic.toolpoint_speed_limit, -1, 1)
        action, _ = controller.predict(obs)
        np.testing.assert_allclose(action, expected, rtol=1e-6, atol=1e-7)
        obs, *_ = env.step(action)


def _pendulum_values(task: Any, q4: float, q4d: float) -> np.ndarray:
    """Observation values (1, n_obs) at the task's reset pose with the tool point on its
    reference, the crane at rest and the payload at (q4, q̇4): the command is the LQR's alone."""
    ix = task.layout.index
    values = task.layout.decode(task.observation[:1]).copy()
    values[:, ix("q1_rate") : ix("q3_rate") + 1] = 0.0
    values[:, ix("reference_x") : ix("reference_y") + 1] = values[
        :, ix("tool_point_x") : ix("tool_point_y") + 1
    ]
    values[:, ix("reference_rate_x") : ix("reference_rate_y") + 1] = 0.0
    values[:, ix("q4")] = q4
    values[:, ix("q4_rate")] = q4d
    return values


def test_paper_law_override_gives_the_pure_integral_of_the_unfiltered_lqr() -> None:
    """``analytic={"lqr": {"filter_hz": None, "washout_time": None}}``: the LQR velocity is
    Σ −K x_k dt of the raw samples, by hand; the defaults filter and leak it."""
    env = gym.make("HeaveCrane-ScenarioA-v0")
    task = env.unwrapped.task
    env.reset(seed=0)
    dt, limit = task.control_period, task.analytic.toolpoint_speed_limit
    paper = AnalyticController(env, analytic=PAPER_LAW)
    default = AnalyticController(env)
    assert paper.law.filter_gain == 1.0 and paper.law.washout == 1.0
    k = paper.law.design.K[0]
    x1, x2 = np.array([0.05, -0.1]), np.array([-0.02, 0.3])
    first = paper.action_from_values(_pendulum_values(task, *x1))
    assert first[0, 0] == pytest.approx(-float(k @ x1) * dt / limit, rel=1e-12)
    assert first[0, 1] == pytest.approx(0.0, abs=1e-12)
    second = paper.action_from_values(_pendulum_values(task, *x2))
    v2 = -float(k @ x1) * dt - float(k @ x2) * dt
    assert second[0, 0] == pytest.approx(v2 / limit, rel=1e-12)
    # the defaults: the same first step (the filter starts at the first sample), then the
    # low-passed sample and the leak
    lqr = default.analytic.lqr
    gain = 1.0 - math.exp(-2.0 * math.pi * lqr.filter_hz * dt)
    leak = math.exp(-dt / lqr.washout_time)
    np.testing.assert_allclose(default.action_from_values(_pendulum_values(task, *x1)), first)
    filtered = x1 + gain * (x2 - x1)
    v2_default = leak * -float(k @ x1) * dt - float(k @ filtered) * dt
    second_default = default.action_from_values(_pendulum_values(task, *x2))
    assert second_default[0, 0] == pytest.approx(v2_default / limit, rel=1e-12)
    assert abs(second_default[0, 0] - second[0, 0]) > 1e-4


@pytest.mark.parametrize(
    ("mode", "dim"),
    [("toolpoint_velocity", 2), ("joint_velocity", 3), ("valve", 3), ("residual", 2)],
)
def test_predict_contract(mode: str, dim: int) -> None:
    env = gym.make("HeaveCrane-ScenarioB-v0", action_mode=mode)
    controller = AnalyticController(env)
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(controller.predict(obs)[0])
    action, state = controller.predict(obs, state="kept")
    assert action.shape == (dim,) and action.dtype == np.float32 and state == "kept"
    assert np.all(np.abs(action) <= 1.0)
    batch, _ = controller.predict(np.stack([obs, obs, obs]))
    assert batch.shape == (3, dim) and batch.dtype == np.float32
    # a new batch size restarts every row; episode_start restarts the flagged rows only
    fresh = AnalyticController(env)
    np.testing.assert_array_equal(batch[0], fresh.predict(obs[None])[0][0])
    again, _ = controller.predict(np.stack([obs, obs, obs]), episode_start=[True, False, True])
    restarted, _ = AnalyticController(env).predict(obs[None])
    np.testing.assert_array_equal(again[0], restarted[0])
    np.testing.assert_array_equal(again[2], restarted[0])
    controller.reset()
    after_reset, _ = controller.predict(np.stack([obs, obs, obs]))
    np.testing.assert_array_equal(after_reset, np.stack([restarted[0]] * 3))
    if mode == "residual":
        assert np.all(batch == 0.0)


def test_predict_rejects_bad_input() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0")
    controller = AnalyticController(env)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"observation of shape \(25,\)"):
        controller.predict(obs[:-1])
    with pytest.raises(ValueError, match="finite"):
        controller.predict(np.full_like(obs, np.nan))
    with pytest.raises(ValueError, match="episode_start"):
        controller.predict(np.stack([obs, obs]), episode_start=[True])
    with pytest.raises(TypeError, match="heave_gym env"):
        AnalyticController(object())
    with pytest.raises(ValueError, match=r"analytic\.tracking\.gain: unknown key"):
        AnalyticController(env, analytic={"tracking": {"gain": 1.0}})
    with pytest.raises(ValueError, match=r"analytic\.lqr\.filter_hz = -1"):
        AnalyticController(env, analytic={"lqr": {"filter_hz": -1.0}})
    with pytest.raises(ValueError, match=r"analytic\.lqr\.washout_time = 'slow'"):
        AnalyticController(env, analytic={"lqr": {"washout_time": "slow"}})


def test_conditioning_is_the_tool_point_laws() -> None:
    """The controller conditions the payload signals only through its ToolPointLaw, with
    analytic.yaml's ``lqr.filter_hz`` / ``washout_time``; episode_start resets the law's
    integral and filter of the flagged rows."""
    env = gym.make("HeaveCrane-ScenarioA-v0")
    task = env.unwrapped.task
    controller = AnalyticController(env)
    lqr, dt = task.analytic.lqr, task.control_period
    assert controller.analytic == task.analytic
    assert controller.law.filter_gain == pytest.approx(
        1.0 - math.exp(-2.0 * math.pi * lqr.filter_hz * dt), rel=1e-15
    )
    assert controller.law.washout == pytest.approx(math.exp(-dt / lqr.washout_time), rel=1e-15)
    obs, _ = env.reset(seed=0)
    batch = np.stack([obs, obs])
    for _ in range(10):
        controller.predict(batch)
    assert not controller.law.fresh.any() and np.all(controller.law.lqr_velocity != 0.0)
    kept = controller.law.filtered[1].copy()
    controller.reset(np.array([True, False]))
    law = controller.law
    assert law.fresh[0] and law.lqr_velocity[0] == 0.0 and np.all(law.filtered[0] == 0.0)
    assert not law.fresh[1] and np.array_equal(law.filtered[1], kept)
    with pytest.raises(TypeError):
        AnalyticController(env, imu_lowpass_hz=None)  # type: ignore[call-arg]


def test_residual_mode_leaves_the_baseline_to_the_env() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0", action_mode="residual")
    with pytest.raises(ValueError, match="compensation=False in action_mode='residual'"):
        AnalyticController(env, compensation=False)
    with pytest.raises(ValueError, match="overrides cannot apply"):
        AnalyticController(env, analytic={"tracking": {"kp": 1.0}})
    obs, _ = env.reset(seed=0)
    action, _ = AnalyticController(env).predict(obs)
    np.testing.assert_array_equal(action, np.zeros(2, dtype=np.float32))


def test_valve_mode_runs_its_own_pid() -> None:
    env = gym.make("HeaveCrane-ScenarioB-v0", action_mode="valve")
    assert AnalyticController(env).servo.pid.ki == tuple(VALVE_MODE_PID["ki"])
    custom = AnalyticController(env, servo={"pid": {"ki": [1.0, 1.0, 1.0]}})
    assert custom.servo.pid.ki == (1.0, 1.0, 1.0)
    assert custom.servo.pid.kp == tuple(VALVE_MODE_PID["kp"])
    # the other modes leave servo.yaml's PID to the kernel and do not touch it
    joint = AnalyticController(gym.make("HeaveCrane-ScenarioB-v0", action_mode="joint_velocity"))
    assert joint.servo == SERVO


@pytest.mark.parametrize(
    ("mode", "model"),
    [("joint_velocity", "kinematic"), ("joint_velocity", "hydraulic"), ("valve", "hydraulic")],
)
def test_lower_layers_track_the_line(mode: str, model: str) -> None:
    """In the modes where the controller runs redundancy (and the servo) itself, plain tracking
    follows scenario B's line to a few mm (1.4 mm RMS measured in each case, seed 0)."""
    env = gym.make("HeaveCrane-ScenarioB-v0", action_mode=mode, model=model)
    metrics = episode_metrics(record_episode(env, AnalyticController(env, False), seed=0))
    assert metrics.rms_tool_point_error < 3.0e-3
    assert metrics.joint_stop_steps == 0 and metrics.valve_saturation_fraction == 0.0


class _ZeroPolicy:
    def __init__(self, dim: int) -> None:
        self.dim = dim

    def predict(self, observation: np.ndarray, **_: Any) -> tuple[np.ndarray, None]:
        return np.zeros(self.dim, dtype=np.float32), None


class _RandomPolicy:
    def __init__(self, dim: int, seed: int) -> None:
        self.dim = dim
        self.rng = np.random.default_rng(seed)

    def predict(self, observation: np.ndarray, **_: Any) -> tuple[np.ndarray, None]:
        return self.rng.uniform(-1.0, 1.0, self.dim).astype(np.float32), None


@pytest.mark.parametrize("env_id", heave_gym.ENV_IDS)
def test_controller_beats_zero_and_random_actions(env_id: str) -> None:
    """Full episodes, default env (hydraulic model, sensor noise): the return beats zero action
    and uniform random actions by at least 0.1 per step (the alive bonus is 1 per step)."""
    env = gym.make(env_id)
    controller = AnalyticController(env)
    ours = episode_metrics(record_episode(env, controller, seed=0))
    margin = 0.1 * ours.length
    zero = episode_metrics(record_episode(env, _ZeroPolicy(2), seed=0))
    random = episode_metrics(record_episode(env, _RandomPolicy(2, seed=0), seed=0))
    assert not ours.terminated
    assert ours.episode_return > zero.episode_return + margin
    assert ours.episode_return > random.episode_return + margin


# --- the kernel's velocity PID on the oil springs (servo.yaml, docs/model.md §11.1) ----------

# the randomisation's least damped corner: stiffer oil, faster valves, less friction and null
# leakage, slower spools, the longest latencies and the heaviest links (docs/model.md §14)
_HIGH_AT_THE_CORNER = ("bulk_modulus", "valve_nominal_flow", "latency", "links.")


class _LeastDampedCorner:
    """Stands in for the episode's generator: each draw is the end of its range that damps the
    oil springs least (the high end for the keys of _HIGH_AT_THE_CORNER, else the low end)."""

    def __init__(self, keys: list[str]) -> None:
        self.keys = keys
        self.draws = 0

    def uniform(self, low: float, high: float) -> float:
        key = self.keys[self.draws]
        self.draws += 1
        return high if any(part in key for part in _HIGH_AT_THE_CORNER) else low


def least_damped_rig() -> Any:
    randomization = Randomization(RandomizationRanges(DEFAULT_RANDOMIZATION), RIG)
    rig, _ = randomization.draw(_LeastDampedCorner(list(randomization.ranges)))  # type: ignore[arg-type]
    return rig


def ringing_after_a_velocity_step(
    rig: Any, pid: dict[str, list[float]], pressure_feedback: bool = True
) -> np.ndarray:
    """RMS joint rate (rad/s) 2.5–3 s after a 0.5 s joint-velocity step (0.1, 0.1 rad/s,
    0.03 m/s) is released, over the RMS 0.1–0.6 s after, per joint: the kernel's servo at
    the production rate on its measured signals, hydraulic tier, nominal pose [1.0, 1.0] m;
    servo.yaml's dynamic pressure feedback on or off."""
    q = inverse_kinematics_with_margin(rig, (1.0, 1.0))
    period = 1.0 / PHYSICS_RATE["hydraulic"]  # s: one physics step per sample
    overrides: dict[str, Any] = {"pid": pid}
    if not pressure_feedback:
        overrides["pressure_feedback"] = {"gain": [0.0, 0.0, 0.0]}
    batch = CraneBatch(rig, control_period=period, servo=load_servo(overrides))
    batch.reset_row(0, (*q, 0.0))
    step = np.array([[0.1, 0.1, 0.03]])

    def index(t: float) -> int:  # the sample at t s
        return round(t / period)

    rates = np.empty((index(3.0), 3))
    for k in range(rates.shape[0]):
        batch.step(step if k < index(0.5) else 0.0 * step, mode="joint_velocity")
        rates[k] = batch.state[0, S_QD : S_QD + 3]
    early = np.sqrt(np.mean(rates[index(0.6) : index(1.1)] ** 2, axis=0))
    late = np.sqrt(np.mean(rates[index(2.5) :] ** 2, axis=0))
    return late / early


@pytest.mark.parametrize("corner", [False, True], ids=["nominal", "least_damped_corner"])
def test_servo_pid_settles_the_oil_springs(corner: bool) -> None:
    """servo.yaml's integral-only PID leaves the boom and knuckle still after a step (measured
    late/early 0.012 and 0.025 nominal, 0.012 and 0.012 at the corner, at 600 Hz; 0.009, 0.026
    and 0.012, 0.012 at 1 kHz). A proportional term
    with K_i = 20 1/m rings on and grows: K_p = 3 s/m at the nominal rig (1.8), K_p = 1 s/m at
    the corner (2.4) without the dynamic pressure feedback (issue 27); with it the corner's
    K_p = 1 s/m settles (measured 0.15, 0.15: the feedback damps the boom's oil spring, which
    also damps the knuckle it couples to), the nominal K_p = 3 s/m still grows; docs/model.md
    §11.1 gives the scenario figures that keep K_p at 0."""
    rig = least_damped_rig() if corner else RIG
    ratio = ringing_after_a_velocity_step(rig, SERVO.pid.model_dump())
    assert np.all(ratio[:2] < 0.1), ratio
    kp = 1.0 if corner else 3.0
    pid = {"kp": [kp, kp, kp], "ki": [20.0, 20.0, 20.0], "kd": [0.0, 0.0, 0.0]}
    without = ringing_after_a_velocity_step(rig, pid, pressure_feedback=False)
    assert np.all(without[:2] > 1.0), without
    with_p = ringing_after_a_velocity_step(rig, pid)
    if corner:
        assert np.all(with_p[:2] < 0.5), with_p
    else:
        assert np.all(with_p[:2] > 1.0), with_p


def test_numbers_the_docs_quote_are_the_configs() -> None:
    """Issue 27 §5: docstrings and docs that quote a setting agree with the config holding it:
    the payload filter's cut-off in analytic.py's module notes (analytic.yaml), the valve-mode
    loop's K_i in docs/model.md §11.1 (VALVE_MODE_PID), and servo.yaml's dynamic pressure
    feedback in docs/model.md §11.1."""
    import re
    from pathlib import Path

    import heave_gym.controllers.analytic as analytic_module

    docs = (Path(__file__).resolve().parent.parent / "docs" / "model.md").read_text("utf-8")
    quoted = re.search(r"``filter_hz`` \(([0-9.]+) Hz\)", analytic_module.__doc__ or "")
    assert quoted is not None
    assert float(quoted.group(1)) == load_analytic().lqr.filter_hz
    line = next(t for t in docs.splitlines() if "`VALVE_MODE_PID` in `controllers" in t)
    k_i = re.search(r"K_i = ([0-9.]+) 1/m", line)
    assert k_i is not None and {float(k_i.group(1))} == set(VALVE_MODE_PID["ki"])
    row = next(text for text in docs.splitlines() if text.startswith("| dynamic pressure feedback"))
    gain = re.search(r"boom ([0-9.]+)·10⁻⁹ 1/Pa", row)
    assert gain is not None
    assert float(gain.group(1)) * 1e-9 == pytest.approx(SERVO.pressure_feedback.gain[0])
    assert SERVO.pressure_feedback.gain[1:] == (0.0, 0.0)
    corner = re.search(r"; ([0-9.]+) Hz \|", row)
    assert corner is not None and float(corner.group(1)) == SERVO.pressure_feedback.corner_hz
