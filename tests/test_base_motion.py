"""The moving, rotating base (docs/model.md §4.4, eq. B1–B4): surge, heave and pitch of the
platform in every body's equations.

The references are independent of the model's formulas: the global CoM positions
r_i = r_O + R(θ) p_i(q) of ``tests/test_multibody.py``'s bodies differentiated numerically
(Newton–Euler in the global frame), the closed-form response of the linearised pendulum, and the
energy balance with the base's work. Pure heave, the paper's g + z̈, must reproduce the kernel
from before the base moved (``tests/data/pure_heave_main.npz``, ``tests/_pure_heave_run.py``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from _pure_heave_run import pure_heave_run
from heave_gym.model.layout import N_STATE, P_BETA, S_PA, S_PB, S_QD, without_dissipation
from heave_gym.model.multibody import mass_matrix_and_bias, solve_spd4
from heave_gym.model.platform import HeaveComponents, PlatformMotion
from heave_gym.sim.kernel import TIER_HYDRAULIC, TIER_KINEMATIC, rates
from heave_gym.sim.simulator import CraneBatch
from test_energy import PRESSURE_KICK, chamber_volumes, helmholtz_energy
from test_multibody import (
    INERTIAS,
    MASSES,
    RIG,
    G,
    P,
    body_angles,
    com_positions,
    random_poses,
    random_rates,
)

DATA = Path(__file__).parent / "data" / "pure_heave_main.npz"
MC, LC, JC = RIG.pendulum.mass, RIG.pendulum.length, RIG.pendulum.inertia
B = RIG.pendulum.damping
JP = JC + MC * LC**2
HOLD = np.array([0.785, 1.0, 0.25])  # q1, q2 (rad), q3 (m): the crane held mid-range


def rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def global_coms(q: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Global CoMs (4, 2) for joints q and base pose (x_O, z_O, θ)."""
    return base[:2] + com_positions(q) @ rotation(base[2]).T


# --- pure heave is the paper's model, unchanged ----------------------------------------------
@pytest.mark.parametrize("tier", ["hydraulic", "kinematic"])
def test_pure_heave_reproduces_the_kernel_before_the_moving_base(tier: str) -> None:
    """2 s of scenario C's heave with every joint moving (sensor noise on) give the states the
    pure-heave kernel gave, to round-off: per column within 1e-11 of its largest magnitude
    (measured: bit-identical in the hydraulic tier, 1e-14 of q4 in the kinematic one)."""
    reference = np.load(DATA)[tier]
    states = pure_heave_run(tier)
    assert states.shape == reference.shape
    scale = np.maximum(np.max(np.abs(reference), axis=0), 1e-300)
    worst = float(np.max(np.abs(states - reference) / scale))
    assert worst <= 1e-11, f"pure heave departs from the former kernel by {worst:.2e}"


# --- the equations against Newton–Euler in the global frame ----------------------------------
def newton_euler_forces(
    q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, base: np.ndarray, h: float = 1e-4
) -> np.ndarray:
    """Generalized forces Σ (∂r_i/∂q)ᵀ m_i (r̈_i + g ŷ) + I_i (∂α_i/∂q)ᵀ α̈_i (4,) needed for
    q̈, with r_i(t) and the absolute angles α_i(t) = body angle + θ differentiated along
    q(t) = q + q̇ t + ½ q̈ t² and the base (x_O, z_O, θ)(t) = base[0:3] + base[3:6] t +
    ½ base[6:9] t² (fourth-order central differences in t and in q)."""

    def pose(t: float) -> tuple[np.ndarray, np.ndarray]:
        qt = q + qd * t + 0.5 * qdd * t * t
        bt = base[0:3] + base[3:6] * t + 0.5 * base[6:9] * t * t
        return global_coms(qt, bt), body_angles(qt) + bt[2]

    def second(f: object) -> np.ndarray:
        vals = [f(k * h) for k in (-2, -1, 0, 1, 2)]  # type: ignore[operator]
        return (-vals[0] + 16 * vals[1] - 30 * vals[2] + 16 * vals[3] - vals[4]) / (12 * h * h)

    acc = second(lambda t: pose(t)[0])
    alpha = second(lambda t: pose(t)[1])
    force = MASSES[:, None] * (acc + np.array([0.0, G]))
    torque = INERTIAS * alpha
    out = np.zeros(4)
    e = 1e-6
    for k in range(4):
        dq = np.zeros(4)
        dq[k] = e
        dr = (global_coms(q + dq, base[:3]) - global_coms(q - dq, base[:3])) / (2 * e)
        da = (body_angles(q + dq) - body_angles(q - dq)) / (2 * e)
        out[k] = np.sum(dr * force) + np.sum(da * torque)
    return out


def test_moving_base_equations_match_newton_euler_in_the_global_frame() -> None:
    """M q̈ + bias(q, q̇, ẍ_O, z̈_O, θ, θ̇, θ̈) equals the generalized Newton–Euler forces of
    the bodies' global accelerations (relative 1e-6 of their size) at random poses, rates,
    joint and base accelerations, pitch angles up to ±0.3 rad."""
    rng = np.random.default_rng(40)
    M = np.empty((4, 4))
    bias = np.empty(4)
    worst = 0.0
    for q, qd in zip(random_poses(60, seed=41), random_rates(60, seed=42), strict=True):
        qdd = rng.normal(0.0, [2.0, 2.0, 1.0, 3.0])
        pose = np.array([rng.normal(0, 0.5), rng.normal(0, 0.5), rng.uniform(-0.3, 0.3)])
        rate = rng.normal(0.0, [0.5, 0.5, 0.4])
        accel = rng.normal(0.0, [2.0, 2.0, 1.5])
        mass_matrix_and_bias(P, q, qd, G + accel[1], M, bias, accel[0], pose[2], rate[2], accel[2])
        model = M @ qdd + bias
        ref = newton_euler_forces(q, qd, qdd, np.concatenate([pose, rate, accel]))
        worst = max(worst, float(np.max(np.abs(model - ref)) / np.max(np.abs(ref))))
    assert worst <= 1e-6, f"moving-base equations depart from Newton–Euler by {worst:.2e}"


def test_translation_alone_is_the_heave_model_with_a_tilted_field() -> None:
    """Surge and pitch angle without pitch rate: the bias is the pure-heave bias with the base's
    field f = Rᵀ(θ) (ẍ_O, g + z̈) (eq. B2), i.e. the same crane in a tilted gravity. Checked
    through the potential: bias(q, 0) = ∂/∂q Σ m_i p_i·f."""
    h = 1e-6
    M = np.empty((4, 4))
    bias = np.empty(4)
    for q in random_poses(30, seed=43):
        theta, xdd, zdd = 0.2, 1.3, -0.7
        mass_matrix_and_bias(P, q, np.zeros(4), G + zdd, M, bias, xdd, theta, 0.0, 0.0)
        field = rotation(theta).T @ np.array([xdd, G + zdd])
        grad = np.empty(4)
        for k in range(4):
            dq = np.zeros(4)
            dq[k] = h
            up = np.sum(MASSES * (com_positions(q + dq) @ field))
            down = np.sum(MASSES * (com_positions(q - dq) @ field))
            grad[k] = (up - down) / (2 * h)
        np.testing.assert_allclose(bias, grad, rtol=0, atol=1e-7 * np.max(np.abs(grad)))


# --- both kernel tiers carry the base into the pendulum --------------------------------------
@pytest.mark.parametrize("tier", [TIER_HYDRAULIC, TIER_KINEMATIC], ids=["hydraulic", "kinematic"])
def test_kernel_pendulum_row_on_a_moving_base(tier: int) -> None:
    """In both tiers the kernel's q̈4 solves the multibody q4 row on the moving base, given the
    crane's own q̈1..3 of that instant (the kinematic tier's eq. B4, the full model's solve):
    relative 1e-9."""
    rng = np.random.default_rng(44)
    M = np.empty((4, 4))
    bias = np.empty(4)
    dx = np.empty(N_STATE)
    worst = 0.0
    for q, qd in zip(random_poses(100, seed=45), random_rates(100, seed=46), strict=True):
        x = np.zeros(N_STATE)
        x[0:4] = q
        x[S_QD : S_QD + 4] = qd
        x[12:15] = rng.uniform(5e5, 9e6, 3)  # p_A
        x[15:18] = rng.uniform(5e5, 9e6, 3)  # p_B
        base = (rng.normal(0, 2.0), rng.normal(0, 2.0), rng.uniform(-0.3, 0.3),
                rng.normal(0, 0.4), rng.normal(0, 1.5))  # fmt: skip
        cmd = rng.uniform(-1.0, 1.0, 3)
        rates(P, x, cmd, base[1], tier, dx, base[0], base[2], base[3], base[4])
        mass_matrix_and_bias(P, q, qd, G + base[1], M, bias, base[0], base[2], base[3], base[4])
        qdd3 = dx[S_QD : S_QD + 3]
        hinge = qd[3] - (qd[0] - qd[1])  # the hinge damps its own rate (docs/model.md §4.2)
        ref = (-B * hinge - M[3, :3] @ qdd3 - bias[3]) / M[3, 3]
        worst = max(worst, abs(dx[S_QD + 3] - ref) / max(1.0, abs(ref)))
    assert worst <= 1e-9, f"kernel q4 row departs from the multibody row by {worst:.2e}"


# --- closed-form response of the pendulum with the crane held --------------------------------
def linear_response(
    t: np.ndarray, surge: tuple[float, float], pitch: tuple[float, float], omega: float
) -> np.ndarray:
    """q4(t) of the linearised pendulum J_P q̈4 + b q̇4 + m g L_C q4 = F(t) from rest, with
    F = −m L_C ẍ_O − m g L_C θ + (m L_C (y_P − L_C) − J_C) θ̈ (docs/model.md eq. B5) for
    x_O = a_x sin(ω t + φ_x), θ = a_θ sin(ω t + φ_θ) and the hinge P at height y_P in frame L:
    the steady state plus the decaying transient that starts it from rest."""
    py = com_positions(np.array([*HOLD, 0.0]))[3, 1] + LC  # the hinge P's height
    k = MC * G * LC
    # complex forcing amplitude F̂ with F = Im(F̂ e^{iωt})
    xh = surge[0] * np.exp(1j * surge[1])
    th = pitch[0] * np.exp(1j * pitch[1])
    force = MC * LC * omega**2 * xh - k * th - (MC * LC * (py - LC) - JC) * omega**2 * th
    response = force / (k - JP * omega**2 + 1j * B * omega)
    y_p = np.imag(response * np.exp(1j * omega * t))
    y0 = np.imag(response)
    yd0 = np.imag(1j * omega * response)
    sigma = B / (2 * JP)
    wd = math.sqrt(k / JP - sigma**2)
    c1 = -y0
    c2 = (sigma * c1 - yd0) / wd
    return y_p + np.exp(-sigma * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t))


def held_crane_swing(
    t_end: float, surge: tuple[float, float], pitch: tuple[float, float], omega: float
) -> tuple[np.ndarray, np.ndarray]:
    """q4(t) of the nonlinear multibody q4 row with q1..q3 held at HOLD (q̇, q̈ = 0) on the
    prescribed base motion (tight DOP853)."""
    M = np.empty((4, 4))
    bias = np.empty(4)

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        a_x = -surge[0] * omega**2 * math.sin(omega * t + surge[1])
        theta = pitch[0] * math.sin(omega * t + pitch[1])
        thd = pitch[0] * omega * math.cos(omega * t + pitch[1])
        thdd = -pitch[0] * omega**2 * math.sin(omega * t + pitch[1])
        q = np.array([*HOLD, y[0]])
        qd = np.array([0.0, 0.0, 0.0, y[1]])
        mass_matrix_and_bias(P, q, qd, G, M, bias, a_x, theta, thd, thdd)
        return np.array([y[1], (-B * y[1] - bias[3]) / M[3, 3]])

    t = np.linspace(0.0, t_end, 2001)
    sol = solve_ivp(rhs, (0.0, t_end), [0.0, 0.0], method="DOP853", t_eval=t, rtol=1e-10,
                    atol=1e-12)  # fmt: skip
    assert sol.success
    return t, sol.y[0]


@pytest.mark.parametrize(
    ("surge", "pitch"),
    [((0.02, 0.0), (0.0, 0.0)), ((0.0, 0.0), (0.004, 0.0)), ((0.02, 0.7), (0.004, -0.4))],
    ids=["surge", "pitch", "both"],
)
def test_held_crane_pendulum_follows_the_closed_form_linear_response(
    surge: tuple[float, float], pitch: tuple[float, float]
) -> None:
    """Surge 2 cm and/or pitch 0.23° at 0.5 Hz, crane held: the payload swing (≈ 0.6–2°) follows
    the closed-form linear response within 1.5 % of its peak over 20 s (the rest is the
    linearisation: sin q4 ≈ q4 and the products of small angles)."""
    omega = 2.0 * math.pi * 0.5
    t, q4 = held_crane_swing(20.0, surge, pitch, omega)
    ref = linear_response(t, surge, pitch, omega)
    peak = float(np.max(np.abs(ref)))
    assert peak > math.radians(0.5)
    error = float(np.max(np.abs(q4 - ref)))
    print(f"closed-form error {error / peak:.3%} of the {math.degrees(peak):.2f}° peak")
    assert error <= 0.015 * peak, f"closed-form error {error / peak:.2%} of the peak"


# --- energy balance with the base's work -------------------------------------------------------
BASE_W = 2.0 * math.pi * 0.4  # rad/s
BASE_AMP = np.array([0.1, 0.15, 0.05])  # surge (m), heave (m), pitch (rad)
BASE_PHASE = np.array([0.3, 0.0, 1.1])  # rad


def base_at(t: float, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pose (x_O, z_O, θ), its rate and acceleration at t of the test's base motion."""
    s = np.sin(BASE_W * t + BASE_PHASE)
    c = np.cos(BASE_W * t + BASE_PHASE)
    amp = scale * BASE_AMP
    return amp * s, amp * BASE_W * c, -amp * BASE_W**2 * s


def energy_and_base_power(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    base: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> tuple[float, float]:
    """The bodies' global energy Σ ½ m |ṙ|² + ½ I α̇² + m g y (J) and the power of the base on
    them, F·ṙ_O + M_O θ̇ with F = Σ m (r̈ + g ŷ), M_O = Σ (r − r_O) × m (r̈ + g ŷ) + I α̈ (W),
    from five-point stencils (truncation h⁴, round-off eps / h²) of the global CoMs and angles
    along the motion's quadratic expansion."""
    pose, rate, accel = base
    h = 1e-3
    pos, ang = [], []
    for k in (-2, -1, 0, 1, 2):
        dt = k * h
        qt = q + qd * dt + 0.5 * qdd * dt * dt
        bt = pose + rate * dt + 0.5 * accel * dt * dt
        pos.append(global_coms(qt, bt))
        ang.append(body_angles(qt) + bt[2])
    r = pos[2]
    v = (pos[0] - 8 * pos[1] + 8 * pos[3] - pos[4]) / (12 * h)
    a = (-pos[0] + 16 * pos[1] - 30 * pos[2] + 16 * pos[3] - pos[4]) / (12 * h * h)
    av = (ang[0] - 8 * ang[1] + 8 * ang[3] - ang[4]) / (12 * h)
    aa = (-ang[0] + 16 * ang[1] - 30 * ang[2] + 16 * ang[3] - ang[4]) / (12 * h * h)
    energy = float(np.sum(0.5 * MASSES * np.sum(v * v, axis=1) + 0.5 * INERTIAS * av**2
                          + MASSES * G * r[:, 1]))  # fmt: skip
    force = MASSES[:, None] * (a + np.array([0.0, G]))
    arm = r - pose[:2]
    moment = np.sum(arm[:, 0] * force[:, 1] - arm[:, 1] * force[:, 0]) + np.sum(INERTIAS * aa)
    return energy, float(np.sum(force.sum(axis=0) * rate[:2]) + moment * rate[2])


def test_free_crane_on_a_moving_base_gains_exactly_the_base_work() -> None:
    """No joint forces, base surging, heaving and pitching: the crane's global energy changes
    by the work of the base on it (:func:`energy_and_base_power`), to 1e-6 of the energy
    exchanged over 1.5 s (measured 2·10⁻⁷ J of 15 J)."""
    M = np.empty((4, 4))
    bias = np.empty(4)
    acc = np.empty(4)

    def qdd_at(t: float, y: np.ndarray) -> np.ndarray:
        pose, rate, accel = base_at(t)
        mass_matrix_and_bias(P, y[:4], y[4:8], G + accel[1], M, bias, accel[0], pose[2],
                             rate[2], accel[2])  # fmt: skip
        solve_spd4(M, -bias, acc)
        return acc.copy()

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        qdd = qdd_at(t, y)
        power = energy_and_base_power(y[:4], y[4:8], qdd, base_at(t))[1]
        return np.concatenate([y[4:8], qdd, [power]])

    y0 = np.array([0.8, 1.0, 0.25, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (0.0, 1.5), y0, method="DOP853", rtol=1e-9, atol=1e-9,
                    t_eval=np.linspace(0.0, 1.5, 31))  # fmt: skip
    assert sol.success
    energies = np.array([
        energy_and_base_power(y[:4], y[4:8], qdd_at(t, y), base_at(t))[0]
        for t, y in zip(sol.t, sol.y.T, strict=True)
    ])  # fmt: skip
    work = sol.y[8]
    exchanged = float(np.max(np.abs(work)))
    assert exchanged > 1.0, "the base should do substantial work on the crane"
    residual = float(np.max(np.abs(energies - energies[0] - work)))
    print(f"energy residual {residual:.3e} J of {exchanged:.3g} J of base work")
    assert residual <= 1e-6 * exchanged, f"energy residual {residual:.3e} J of {exchanged:.3g} J"


def test_full_model_energy_balance_includes_the_base_work() -> None:
    """The full hydraulic model with all dissipation off (``tests/test_energy.py``'s
    conservative rig), valves closed, chamber pressures kicked, for 3 s at 5 kHz on a base
    surging 5 cm, heaving 7.5 cm and pitching 0.025 rad at 0.4 Hz: kinetic (global) +
    potential (global) + stored hydraulic energy changes by the base's work (trapezoid over
    every physics step) to 1·10⁻⁴ of that work (measured 8·10⁻⁵ J of 19 J). Without the base's
    work the balance fails."""
    scale = 0.5
    amp, phase = scale * BASE_AMP, BASE_PHASE
    motion = PlatformMotion(HeaveComponents([amp[1]], [BASE_W], [phase[1]]), [amp[0]],
                            [phase[0]], [amp[2]], [phase[2]])  # fmt: skip
    rate_hz = 5000.0
    batch = CraneBatch(RIG, control_period=1.0 / rate_hz, physics_rate=rate_hz)
    batch.plant[:] = without_dissipation(batch.plant)
    p = batch.plant[0]
    batch.set_base_motion(0, motion)
    batch.reset_row(0, (0.7, 1.2, 0.25, 0.3))
    batch.state[0, S_PA : S_PA + 3] += PRESSURE_KICK
    n = round(3.0 * rate_hz)
    states = np.empty((n + 1, N_STATE))
    states[0] = batch.state[0]
    closed = np.zeros((1, 3))
    for k in range(n):
        batch.step(closed)
        states[k + 1] = batch.state[0]
    times = np.arange(n + 1) / rate_hz
    dx = np.empty(N_STATE)
    mech = np.empty(n + 1)
    power = np.empty(n + 1)
    for k, (t, x) in enumerate(zip(times, states, strict=True)):
        base = base_at(float(t), scale)
        pose, rate, accel = base
        rates(p, x, np.zeros(3), accel[1], TIER_HYDRAULIC, dx, accel[0], pose[2], rate[2],
              accel[2])  # fmt: skip
        mech[k], power[k] = energy_and_base_power(x[:4], x[S_QD : S_QD + 4],
                                                  dx[S_QD : S_QD + 4].copy(), base)  # fmt: skip
    vol_a, vol_b = chamber_volumes(p, states)
    pressures = np.concatenate([states[:, S_PA : S_PA + 3], states[:, S_PB : S_PB + 3]], axis=1)
    psi = helmholtz_energy(pressures, np.concatenate([vol_a, vol_b], axis=1), p[P_BETA])
    total = mech + psi.sum(axis=1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) / rate_hz)])
    exchanged = float(np.max(np.abs(work)))
    residual = float(np.max(np.abs(total - total[0] - work)))
    print(f"full-model energy residual {residual:.3e} J of {exchanged:.3g} J of base work")
    assert exchanged > 0.5
    assert residual <= 1e-4 * exchanged
    assert float(np.max(np.abs(total - total[0]))) > 10 * residual  # the work is needed
