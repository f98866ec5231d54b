"""Tests of the payload pendulum: the multibody q4 row against the paper's eq. 24, and the
small-angle free swing (frequency and damping) on both model tiers.

Eq. 24 (with eq. 25–26, ẍ_P2 global = local + z̈):

    J_P q̈4 = −(b q̇4 + m_C g L_C sin q4 + m_C ẍ_P2 L_C sin q4 + m_C ẍ_P1 L_C cos q4),
    J_P = J_C + m_C L_C²,  ẍ_P = J q̈ + J̇ q̇ (frame L).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from heave_gym.model.kinematics import jacobian, jdot_qdot
from heave_gym.model.layout import (
    N_STATE,
    P_BC,
    S_PA,
    S_PB,
    S_QD,
    S_U,
    S_UD,
    S_VHELD,
    pack_params,
)
from heave_gym.model.multibody import mass_matrix_and_bias
from heave_gym.params import load_rig
from heave_gym.sim.identification import holding_spools
from heave_gym.sim.kernel import TIER_HYDRAULIC, TIER_KINEMATIC, rates
from heave_gym.sim.simulator import CraneBatch, natural_frequency_hz

RIG = load_rig()
P = pack_params(RIG)
G = RIG.gravity
L1, L2 = RIG.link_lengths
MC, LC, JC, B = RIG.pendulum.mass, RIG.pendulum.length, RIG.pendulum.inertia, RIG.pendulum.damping
JP = JC + MC * LC**2
LIMITS = np.array(RIG.joint_limits.as_list())
MID_POSE = (0.785, 1.0, 0.25)  # q1, q2 (rad), q3 (m): mid-range of every joint
Q4_0 = 0.02  # rad, initial swing angle of the free-swing tests
SWING_TIME = 20.0  # s


def hinge_rate(qd: np.ndarray) -> float:
    """The hinge's rate (rad/s): the payload's q̇4 relative to the telescope it hangs from,
    whose angle is q1 − q2 (docs/model.md §4.2)."""
    return qd[3] - (qd[0] - qd[1])


def eq24(q: np.ndarray, qd: np.ndarray, qdd3: np.ndarray, zdd: float) -> float:
    """q̈4 from eq. 24 for joints q (4), rates qd (4), prescribed crane accelerations qdd3 (3)
    and heave acceleration zdd (m/s²), with the hinge damping on the hinge's own rate (the
    paper's eq. 21 damps q̇4; docs/model.md §4.2)."""
    j = np.array(jacobian(q[0], q[1], q[2], L1, L2)).reshape(2, 3)
    jdqd = np.array(jdot_qdot(q[0], q[1], q[2], qd[0], qd[1], qd[2], L1, L2))
    a1, a2_local = j @ qdd3 + jdqd
    a2 = a2_local + zdd  # eq. 26
    s4, c4 = math.sin(q[3]), math.cos(q[3])
    return -(B * hinge_rate(qd) + MC * G * LC * s4 + MC * a2 * LC * s4 + MC * a1 * LC * c4) / JP


def random_motion(n: int, seed: int) -> tuple[np.ndarray, ...]:
    """Random joints (q4 over a full turn), rates, crane accelerations and heave accelerations."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(np.append(LIMITS[:, 0], -np.pi), np.append(LIMITS[:, 1], np.pi), (n, 4))
    qd = rng.normal(0.0, [0.5, 0.5, 0.2, 3.0], size=(n, 4))
    qdd = rng.normal(0.0, [2.0, 2.0, 1.0], size=(n, 3))
    zdd = rng.normal(0.0, 3.0, size=n)
    return q, qd, qdd, zdd


def test_hinge_inertia_and_natural_frequency_from_rig_params() -> None:
    """J_P = J_C + m_C L_C² = 0.24 kg m² and f = √(m_C g L_C / J_P) / 2π = 0.7882 Hz."""
    assert pytest.approx(0.24, rel=1e-12) == JP
    assert RIG.pendulum.hinge_inertia == pytest.approx(JP, rel=1e-12)
    f = math.sqrt(MC * G * LC / JP) / (2.0 * math.pi)
    assert f == pytest.approx(0.788179, rel=1e-6)
    assert natural_frequency_hz(P) == pytest.approx(f, rel=1e-12)


def test_multibody_pendulum_row_with_prescribed_joints_is_eq_24() -> None:
    """Solving the q4 row of M q̈ + bias = τ (τ4 = −b (q̇4 − q̇1 + q̇2), g_eff = g + z̈) for q̈4
    with q̈1..3 prescribed reproduces eq. 24 to 1e-9 (relative, or absolute below 1 rad/s²)."""
    M = np.empty((4, 4))
    bias = np.empty(4)
    worst = 0.0
    for q, qd, qdd3, zdd in zip(*random_motion(500, seed=20), strict=True):
        mass_matrix_and_bias(P, q, qd, G + zdd, M, bias)
        tau4 = -B * hinge_rate(qd)
        qdd4 = (tau4 - M[3, :3] @ qdd3 - bias[3]) / M[3, 3]
        ref = eq24(q, qd, qdd3, zdd)
        worst = max(worst, abs(qdd4 - ref) / max(1.0, abs(ref)))
    assert worst <= 1e-9, f"max eq. 24 error {worst:.3e}"


def random_full_states(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Random full-model states (N, 20), spool commands (N, 3) and heave accelerations (N,)."""
    rng = np.random.default_rng(seed)
    q, qd, _, zdd = random_motion(n, seed)
    x = np.zeros((n, N_STATE))
    x[:, 0:4] = q
    x[:, S_QD : S_QD + 4] = qd
    x[:, S_U : S_U + 3] = rng.uniform(-1.0, 1.0, (n, 3))
    x[:, S_UD : S_UD + 3] = rng.normal(0.0, 10.0, (n, 3))
    x[:, S_PA : S_PA + 3] = rng.uniform(5e5, 9e6, (n, 3))
    x[:, S_PB : S_PB + 3] = rng.uniform(5e5, 9e6, (n, 3))
    return x, rng.uniform(-1.0, 1.0, (n, 3)), zdd


@pytest.mark.parametrize("tier", [TIER_HYDRAULIC, TIER_KINEMATIC], ids=["hydraulic", "kinematic"])
def test_kernel_pendulum_acceleration_is_eq_24(tier: int) -> None:
    """In both tiers the kernel's q̈4 is eq. 24 driven by the crane's own q̈1..3 of that
    instant (the full model's real accelerations, the kinematic tier's lagged ones)."""
    dx = np.empty(N_STATE)
    worst = 0.0
    for x, cmd, zdd in zip(*random_full_states(200, seed=21), strict=True):
        rates(P, x, cmd, float(zdd), tier, dx)
        ref = eq24(x[0:4], x[S_QD : S_QD + 4], dx[S_QD : S_QD + 3], float(zdd))
        worst = max(worst, abs(dx[S_QD + 3] - ref) / max(1.0, abs(ref)))
    assert worst <= 1e-9, f"max kernel eq. 24 error {worst:.3e}"


def test_hinge_damps_its_own_rate_and_loads_the_links_with_the_reaction() -> None:
    """The hinge's damping torque −b (q̇4 − q̇1 + q̇2) acts on the payload and, reversed, on the
    telescope (angle q1 − q2): the generalized forces it adds to the full model are
    (b ω, −b ω, 0, −b ω) for ω = q̇4 − q̇1 + q̇2, so it dissipates b ω² (W) and a payload
    turning with the link it hangs from (ω = 0) is not damped at all."""
    undamped = P.copy()
    undamped[P_BC] = 0.0
    M = np.empty((4, 4))
    bias = np.empty(4)
    with_b = np.empty(N_STATE)
    without = np.empty(N_STATE)
    worst = 0.0
    for x, cmd, zdd in zip(*random_full_states(100, seed=22), strict=True):
        rates(P, x, cmd, float(zdd), TIER_HYDRAULIC, with_b)
        rates(undamped, x, cmd, float(zdd), TIER_HYDRAULIC, without)
        mass_matrix_and_bias(P, x[0:4], x[S_QD : S_QD + 4], G + zdd, M, bias)
        added = M @ (with_b[S_QD : S_QD + 4] - without[S_QD : S_QD + 4])
        omega = hinge_rate(x[S_QD : S_QD + 4])
        expected = B * omega * np.array([1.0, -1.0, 0.0, -1.0])
        worst = max(worst, float(np.max(np.abs(added - expected))) / max(1.0, abs(B * omega)))
        power = float(added @ x[S_QD : S_QD + 4])
        assert power == pytest.approx(-B * omega**2, rel=1e-6, abs=1e-9)
    assert worst <= 1e-7, f"max hinge generalized-force error {worst:.3e}"
    # co-rotating: the same rate on the payload as on the telescope leaves no hinge torque
    x = random_full_states(1, seed=23)[0][0]
    x[S_QD + 3] = x[S_QD] - x[S_QD + 1]
    rates(P, x, np.zeros(3), 0.0, TIER_HYDRAULIC, with_b)
    rates(undamped, x, np.zeros(3), 0.0, TIER_HYDRAULIC, without)
    np.testing.assert_array_equal(with_b[S_QD : S_QD + 4], without[S_QD : S_QD + 4])


def _decaying_cosine(
    t: np.ndarray, amp: float, sigma: float, omega: float, phase: float, offset: float
) -> np.ndarray:
    """A e^(−σ t) cos(ω_d t + φ) + c."""
    return amp * np.exp(-sigma * t) * np.cos(omega * t + phase) + offset


def free_swing(tier: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and joint histories (n, 4) of a free swing from q4 = Q4_0 at MID_POSE with
    the valves closed (spool commands zero). In the full model the valves leak at null
    (docs/model.md §3.2), so there each valve holds its holding spool
    (:func:`holding_spools`), the closed valve's equivalent: the crane stands still."""
    batch = CraneBatch(RIG, tier=tier, control_period=0.02)
    batch.reset_row(0, q=(*MID_POSE, Q4_0))
    command = np.zeros((1, 3))
    if tier == "hydraulic":
        batch.state[0] = holding_spools(batch.plant[0], (*MID_POSE, Q4_0))
        command[0] = batch.state[0, S_VHELD : S_VHELD + 3]
    n = round(SWING_TIME / batch.control_period)
    t = np.empty(n + 1)
    q = np.empty((n + 1, 4))
    t[0], q[0] = batch.time[0], batch.state[0, 0:4]
    for k in range(n):
        batch.step(command, "valve")
        t[k + 1], q[k + 1] = batch.time[0], batch.state[0, 0:4]
    return t, q


def zero_crossing_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Mean oscillation frequency (Hz) from linearly interpolated zero crossings of y − mean."""
    y = y - np.mean(y)
    idx = np.flatnonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)
    tz = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    return 1.0 / (2.0 * np.mean(np.diff(tz)))


def peak_log_decrement(t: np.ndarray, y: np.ndarray, period: float) -> float:
    """Log decrement per period from a straight-line fit of ln|peak| against peak time."""
    y = y - np.mean(y)
    inner = np.flatnonzero((np.abs(y[1:-1]) >= np.abs(y[:-2])) & (np.abs(y[1:-1]) > np.abs(y[2:])))
    idx = inner + 1
    slope = np.polyfit(t[idx], np.log(np.abs(y[idx])), 1)[0]
    return -slope * period


@pytest.mark.parametrize("tier", ["kinematic", "hydraulic"])
def test_small_angle_free_swing_frequency_and_decay(tier: str) -> None:
    """A 0.02 rad free swing over 20 s: natural frequency within 0.5 % of √(m_C g L_C / J_P)/2π
    and log decrement within 10 % of δ = 2π ζ / √(1 − ζ²), ζ = b / (2 √(J_P m_C g L_C)).

    Kinematic tier: the crane is exactly still. Full model: the crane stands on its oil springs
    with the valves closed; its small motion (and the slow piston-leakage sag) barely couples.
    """
    t, q = free_swing(tier)
    f_pred = natural_frequency_hz(P)
    zeta = B / (2.0 * math.sqrt(JP * MC * G * LC))
    delta_pred = 2.0 * math.pi * zeta / math.sqrt(1.0 - zeta**2)

    y = q[:, 3]
    p0 = (Q4_0, zeta * 2 * math.pi * f_pred, 2 * math.pi * f_pred, 0.0, 0.0)
    (amp, sigma, omega_d, _, offset), _ = curve_fit(_decaying_cosine, t, y, p0=p0)
    f_fit = math.hypot(omega_d, sigma) / (2.0 * math.pi)  # undamped ω_n = √(ω_d² + σ²)
    delta_fit = 2.0 * math.pi * sigma / omega_d
    f_zero = zero_crossing_frequency(t, y) / math.sqrt(1.0 - zeta**2)
    delta_peak = peak_log_decrement(t, y, 1.0 / f_fit)

    assert abs(f_fit / f_pred - 1.0) <= 0.005, f"fit {f_fit:.6f} Hz vs {f_pred:.6f} Hz"
    assert abs(f_zero / f_pred - 1.0) <= 0.005, f"crossings {f_zero:.6f} Hz vs {f_pred:.6f} Hz"
    assert abs(delta_fit / delta_pred - 1.0) <= 0.10, f"δ fit {delta_fit:.5f} vs {delta_pred:.5f}"
    assert abs(delta_peak / delta_pred - 1.0) <= 0.10, f"δ peaks {delta_peak:.5f}"
    assert amp == pytest.approx(Q4_0, rel=0.02)
    assert abs(offset) < 1e-4  # the pendulum swings about the downward vertical

    if tier == "kinematic":
        # crane exactly still: the swing is the linear pendulum to the fit's precision
        np.testing.assert_array_equal(q[:, :3], np.broadcast_to(MID_POSE, (len(t), 3)))
        assert abs(f_fit / f_pred - 1.0) <= 1e-4
        assert abs(delta_fit / delta_pred - 1.0) <= 1e-3
    else:
        # holding valves: the crane barely moves (mrad over 20 s)
        assert np.max(np.ptp(q[:, :3], axis=0)) < 0.1
