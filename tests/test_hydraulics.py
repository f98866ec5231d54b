"""Tests of cylinder geometry, valve orifices and chamber dynamics (heave_gym.model.hydraulics).

The headline check (docs/model.md §3, paper eq. 16–17): a single cylinder with the rig's parameters,
a piston of mass m, a constant spool opening u and a constant external load F, integrated with
the model's own ``valve_flows``, ``chamber_rates`` and ``cylinder_force``, settles to the
velocity the steady-state equations predict.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq, fsolve

from heave_gym.model.hydraulics import (
    chamber_rates,
    cylinder_force,
    cylinder_geometry,
    joint_stop_force,
    orifice,
    quasi_static_actuator,
    spool_transition,
    valve_flows,
)
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_DPN,
    C_FC,
    C_FV,
    C_LEAK,
    C_QN,
    C_STROKE,
    P_ES_C,
    P_ES_CP,
    P_ES_K,
    P_ES_KP,
    P_FRIC_V,
    P_PLAM,
    P_PRELIEF,
    P_PS,
    P_PT,
    P_QHI,
    P_QLO,
    P_SW_LEAKAGE,
    P_WV,
    P_ZV,
    S_U,
    S_UD,
    cylinder_index,
    pack_params,
)
from heave_gym.params import load_rig
from heave_gym.sim.simulator import CraneBatch

# The steady-state valve tests use the tanh friction law (friction.model: tanh), whose force is
# a function of velocity alone; the LuGre law is held by tests/test_friction.py.
RIG = load_rig({"friction": {"model": "tanh"}})
P = pack_params(RIG)
PS, PT, PR, LAM = P[P_PS], P[P_PT], P[P_PRELIEF], P[P_PLAM]
JOINTS = (0, 1, 2)
PISTON_MASS = 100.0  # kg, moving mass of the single-cylinder test (any value; steady state)


def cyl(p: np.ndarray, joint: int, offset: int) -> float:
    """One entry of cylinder ``joint``'s parameter block."""
    return float(p[cylinder_index(joint, offset)])


def valve_gain(p: np.ndarray, joint: int) -> float:
    """K = Q_N / √Δp_N (m³/(s √Pa)), the eq. 17 gain."""
    return cyl(p, joint, C_QN) / math.sqrt(cyl(p, joint, C_DPN))


def friction(p: np.ndarray, joint: int, v: float) -> float:
    """The model's friction force (N) at piston velocity v: tanh-smoothed Coulomb + viscous."""
    return cyl(p, joint, C_FC) * math.tanh(v / p[P_FRIC_V]) + cyl(p, joint, C_FV) * v


# --- spool ------------------------------------------------------------------------------------


@pytest.mark.parametrize("zeta", [0.3, 0.7, 1.0, 1.6])
@pytest.mark.parametrize("tau", [1e-4, 2.5e-3, 0.02])
def test_spool_transition_is_the_matrix_exponential(zeta: float, tau: float) -> None:
    """Φ(τ) of the spool law (docs/model.md §3.3) under- (ζ < 1), critically and overdamped is
    exp(A τ) of A = [[0, 1], [−ω², −2ζω]] (scipy's Padé approximant)."""
    omega = 2.0 * math.pi * 40.0
    expected = expm(np.array([[0.0, 1.0], [-omega * omega, -2.0 * zeta * omega]]) * tau)
    phi = np.array(spool_transition(omega, zeta, tau)).reshape(2, 2)
    np.testing.assert_allclose(phi, expected, rtol=1e-10, atol=1e-13 * np.abs(expected).max())


@pytest.mark.parametrize(("tier", "rate"), [("hydraulic", 600.0), ("kinematic", 100.0)])
def test_kernel_spools_follow_their_exact_step_response(tier: str, rate: float) -> None:
    """A held valve command: after one 20 ms control period the kernel's spools sit on the
    second-order step response u_cmd + Φ(T) (u₀ − u_cmd, u̇₀) to rounding, at a rate where RK4
    would be off by percent (h|λ| = 2.5 at 100 Hz), with the command path's null region and
    latency switched off so the spools see the command itself."""
    null = {"hysteresis": 0.0, "threshold": 0.0, "bias": 0.0}
    rig = load_rig(
        {
            "sensors": {"valve_command_latency": 0.0},
            "cylinders": {name: {"null_region": null} for name in ("boom", "knuckle", "telescope")},
        }
    )
    batch = CraneBatch(rig, tier=tier, control_period=0.02, physics_rate=rate)
    batch.reset_row(0, (0.8, 1.0, 0.2, 0.0))
    command = np.array([0.3, -0.2, 0.1])
    u0, ud0 = batch.state[0, S_U : S_U + 3].copy(), batch.state[0, S_UD : S_UD + 3].copy()
    batch.step(command[None, :], "valve")
    p = pack_params(rig)
    phi = np.array(spool_transition(p[P_WV], p[P_ZV], 0.02)).reshape(2, 2)
    expected_u = command + phi[0, 0] * (u0 - command) + phi[0, 1] * ud0
    expected_ud = phi[1, 0] * (u0 - command) + phi[1, 1] * ud0
    x = batch.state[0]
    np.testing.assert_allclose(x[S_U : S_U + 3], expected_u, rtol=0, atol=1e-12)
    np.testing.assert_allclose(x[S_UD : S_UD + 3], expected_ud, rtol=1e-9, atol=1e-9)


# --- orifice ---------------------------------------------------------------------------------


@pytest.mark.parametrize("dp", [1.0e7, 3.5e6, 1.0e6, 100.0 * LAM])
def test_orifice_is_signed_square_root_for_large_drops(dp: float) -> None:
    """f(Δp) → sign(Δp) √|Δp| for |Δp| ≫ Δp_lam: relative error ≤ (Δp_lam/Δp)²/4."""
    bound = 0.25 * (LAM / dp) ** 2 * 1.01 + 1e-15
    for signed in (dp, -dp):
        ideal = math.copysign(math.sqrt(abs(signed)), signed)
        assert orifice(signed, LAM) == pytest.approx(ideal, rel=bound)
    assert 0.25 * (LAM / 1.0e6) ** 2 < 3e-3  # ≤ 0.3 % at any working drop ≥ 1 MPa


@pytest.mark.parametrize("dp", [0.0, 1e-3 * LAM, -1e-3 * LAM, 1e-6 * LAM])
def test_orifice_is_linear_near_zero(dp: float) -> None:
    """f(Δp) ≈ Δp / √Δp_lam for |Δp| ≪ Δp_lam (laminar core: finite slope at zero)."""
    assert orifice(dp, LAM) == pytest.approx(dp / math.sqrt(LAM), rel=1e-6, abs=0.0)


def test_orifice_is_odd_smooth_and_increasing() -> None:
    dp = np.linspace(-5.0 * LAM, 5.0 * LAM, 20001)
    f = np.array([orifice(float(d), LAM) for d in dp])
    assert np.allclose(f, -f[::-1], rtol=0.0, atol=1e-12)
    assert np.all(np.diff(f) > 0.0)
    # the slope is largest (finite) at zero: 1/√Δp_lam
    slope = np.diff(f) / np.diff(dp)
    assert slope.max() == pytest.approx(1.0 / math.sqrt(LAM), rel=1e-6)


# --- valve flows -----------------------------------------------------------------------------


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize(("p_a", "p_b"), [(3.0e6, 1.0e6), (6.0e6, 5.0e6), (PT, PS), (PS, PT)])
def test_valve_flows_continuous_at_zero_opening(joint: int, p_a: float, p_b: float) -> None:
    """The critically centred valve (null leakage switched off; the nominal spool is zero-lap):
    no flow at null. The null region itself is tested in tests/test_valve_null.py."""
    ideal = P.copy()
    ideal[P_SW_LEAKAGE] = 0.0
    assert valve_flows(ideal, joint, 0.0, p_a, p_b) == (0.0, 0.0, 0.0)
    q_nominal = cyl(ideal, joint, C_QN)
    for eps in (1e-6, 1e-9, 1e-12):
        for u in (eps, -eps):
            flows = valve_flows(ideal, joint, u, p_a, p_b)
            # |Q| ≤ Q_N |u| √(max drop / Δp_N): vanishes linearly with u from both sides
            limit = q_nominal * eps * math.sqrt((PS - PT) / cyl(P, joint, C_DPN)) * 1.001
            assert all(abs(q) <= limit for q in flows)


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("u", [1.0, 0.5, 0.1, -0.1, -0.5, -1.0])
def test_valve_flows_follow_eq17_at_large_drops(joint: int, u: float) -> None:
    """u > 0: Q_A = Q_N u √((p_S − p_A)/Δp_N), Q_B = −Q_N u √((p_B − p_T)/Δp_N), supply = Q_A;
    u < 0: Q_A = Q_N u √((p_A − p_T)/Δp_N), Q_B = −Q_N u √((p_S − p_B)/Δp_N), supply = Q_B."""
    qn, dpn = cyl(P, joint, C_QN), cyl(P, joint, C_DPN)
    p_a, p_b = 4.0e6, 3.0e6  # every land drop ≥ 2.8 MPa ≫ Δp_lam
    q_a, q_b, q_s = valve_flows(P, joint, u, p_a, p_b)
    if u > 0:
        want_a = qn * u * math.sqrt((PS - p_a) / dpn)
        want_b = -qn * u * math.sqrt((p_b - PT) / dpn)
        want_s = want_a
    else:
        want_a = qn * u * math.sqrt((p_a - PT) / dpn)
        want_b = -qn * u * math.sqrt((PS - p_b) / dpn)
        want_s = want_b
    rel = 0.25 * (LAM / 2.8e6) ** 2 + 1e-12  # laminar-core deviation bound
    assert q_a == pytest.approx(want_a, rel=rel)
    assert q_b == pytest.approx(want_b, rel=rel)
    assert q_s == pytest.approx(want_s, rel=rel)
    assert q_s > 0.0  # the supply always delivers


@pytest.mark.parametrize("joint", JOINTS)
def test_valve_opening_clipped_to_spool_stroke(joint: int) -> None:
    assert valve_flows(P, joint, 3.0, 4e6, 3e6) == valve_flows(P, joint, 1.0, 4e6, 3e6)
    assert valve_flows(P, joint, -3.0, 4e6, 3e6) == valve_flows(P, joint, -1.0, 4e6, 3e6)


# --- cylinder geometry -----------------------------------------------------------------------


def joint_grid(joint: int, n: int = 2001) -> np.ndarray:
    return np.linspace(P[P_QLO + joint], P[P_QHI + joint], n)


@pytest.mark.parametrize("joint", JOINTS)
def test_moment_arm_is_derivative_of_extension(joint: int) -> None:
    h = 1e-6
    for q in joint_grid(joint, 101):
        x, r = cylinder_geometry(P, joint, float(q))
        x_plus, _ = cylinder_geometry(P, joint, float(q) + h)
        x_minus, _ = cylinder_geometry(P, joint, float(q) - h)
        assert r == pytest.approx((x_plus - x_minus) / (2.0 * h), rel=1e-7, abs=1e-10)
        # the same geometry as the validated parameters (params.CylinderParams)
        params = RIG.cylinders.as_list()[joint]
        assert x == pytest.approx(params.length(float(q), joint == 2) - params.closed_length)
        assert r == pytest.approx(params.moment_arm(float(q), joint == 2))


@pytest.mark.parametrize("joint", [0, 1])
def test_nominal_moment_arm_at_least_40_mm(joint: int) -> None:
    """Design rule (docs/model.md §3.1): arm ≥ 40 mm across each revolute joint's whole range."""
    arms = np.array([cylinder_geometry(P, joint, float(q))[1] for q in joint_grid(joint)])
    assert arms.min() >= 0.040
    assert cylinder_geometry(P, 2, 0.3)[1] == 1.0  # telescope: direct drive


@pytest.mark.parametrize("joint", JOINTS)
def test_stroke_covers_joint_range(joint: int) -> None:
    """0 ≤ x(q) ≤ stroke over the whole joint range, and x grows with q (r > 0), so the end
    stops sit just beyond the joint limits."""
    x = np.array([cylinder_geometry(P, joint, float(q))[0] for q in joint_grid(joint)])
    assert x.min() >= 0.0
    assert x.max() <= cyl(P, joint, C_STROKE)
    assert np.all(np.diff(x) > 0.0)
    # the clearance to the stops is small: the stroke is used, not oversized
    assert x[0] < 2e-3
    assert cyl(P, joint, C_STROKE) - x[-1] < 2e-3


@pytest.mark.parametrize("joint", JOINTS)
def test_cylinder_force_is_pressure_minus_friction(joint: int) -> None:
    """Inside or outside the stroke, the piston force is p_A A_A − p_B A_B minus friction: the
    mechanical limits are joint stops, not cylinder forces."""
    p = P.copy()
    stroke = cyl(p, joint, C_STROKE)
    for x in (-1e-3, 0.0, 0.5 * stroke, stroke + 1e-3):
        for xd in (-0.1, 0.0, 0.1):
            expected = 3e6 * cyl(p, joint, C_AA) - 2e6 * cyl(p, joint, C_AB)
            expected -= cyl(p, joint, C_FC) * math.tanh(xd / p[P_FRIC_V])
            expected -= cyl(p, joint, C_FV) * xd
            got = cylinder_force(p, joint, x, xd, 3e6, 2e6, 0.0)
            assert got == pytest.approx(expected, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("joint", JOINTS)
def test_joint_stops_only_push(joint: int) -> None:
    """Zero inside the joint range, ≥ 0 below the lower limit, ≤ 0 beyond the upper one,
    k·depth − c·q̇ when engaged, and a joint leaving a stop fast is released, not pulled."""
    p = P.copy()
    lo, hi = p[P_QLO + joint], p[P_QHI + joint]
    k = p[P_ES_KP] if joint == 2 else p[P_ES_K]
    c = p[P_ES_CP] if joint == 2 else p[P_ES_C]
    for qd in (-2.0, -0.1, 0.0, 0.1, 2.0):
        for q in np.linspace(lo, hi, 7):
            assert joint_stop_force(p, joint, float(q), qd) == 0.0
        for depth in (1e-5, 1e-3, 5e-3):
            low = joint_stop_force(p, joint, lo - depth, qd)
            high = joint_stop_force(p, joint, hi + depth, qd)
            assert low >= 0.0
            assert high <= 0.0
            assert low == pytest.approx(max(0.0, k * depth - c * qd))
            assert high == pytest.approx(min(0.0, -k * depth - c * qd))
    assert joint_stop_force(p, joint, lo - 1e-5, 10.0) == 0.0
    assert joint_stop_force(p, joint, hi + 1e-5, -10.0) == 0.0


# --- quasi-static actuator (the kinematic tier's eq. 16–18) ----------------------------------


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize("u", [1.0, 0.6, 0.2, 0.0, -0.2, -0.6, -1.0])
@pytest.mark.parametrize("load_fraction", [-0.08, 0.0, 0.15, 0.3])
def test_quasi_static_actuator_balances_force_and_both_lands(
    joint: int, u: float, load_fraction: float
) -> None:
    """Force balance p_A A_A − p_B A_B = load; land A: A_A v = K u f(p_S − p_A) (u ≥ 0) or
    K u f(p_A − p_T) (u < 0); land B in closed form (ideal √): A_B |v| = K |u| √(p_B − p_T)
    (u ≥ 0) or √(p_S − p_B) (u < 0), i.e. p_B − p_T = α² (p_S − p_A) or p_S − p_B = α² (p_A −
    p_T); supply flow = the inflow of the chamber fed from P."""
    area_a, area_b = cyl(P, joint, C_AA), cyl(P, joint, C_AB)
    alpha2 = (area_b / area_a) ** 2
    load = load_fraction * PS * area_a
    v, p_a, p_b, flow = quasi_static_actuator(P, joint, u, load)
    # loads inside the valve's pressure range: no clamping at tank or supply pressure
    assert PT < p_a < PS
    assert PT < p_b < PS
    assert p_a * area_a - p_b * area_b == pytest.approx(load, abs=1e-9 * PS * area_a)
    gain = valve_gain(P, joint)
    if u >= 0.0:
        assert area_a * v == pytest.approx(gain * u * orifice(PS - p_a, LAM), rel=1e-12, abs=0)
        assert p_b - PT == pytest.approx(alpha2 * (PS - p_a), rel=1e-12, abs=1e-6)
        assert flow == pytest.approx(area_a * v, rel=1e-12, abs=0)
        drop_b = p_b - PT
    else:
        assert area_a * v == pytest.approx(gain * u * orifice(p_a - PT, LAM), rel=1e-12, abs=0)
        assert PS - p_b == pytest.approx(alpha2 * (p_a - PT), rel=1e-12, abs=1e-6)
        assert flow == pytest.approx(-area_b * v, rel=1e-12, abs=0)
        drop_b = PS - p_b
    # the B land with the ideal orifice of eq. 17 carries the flow the piston displaces
    assert area_b * abs(v) == pytest.approx(gain * abs(u) * math.sqrt(drop_b), rel=5e-3)
    assert np.sign(v) == np.sign(u)


@pytest.mark.parametrize("joint", JOINTS)
def test_quasi_static_actuator_stalls_beyond_pressure_range(joint: int) -> None:
    area_a = cyl(P, joint, C_AA)
    v, p_a, _, flow = quasi_static_actuator(P, joint, 0.8, 1.5 * PS * area_a)  # too heavy
    assert (v, p_a, flow) == (0.0, PS, 0.0)
    v, p_a, _, _ = quasi_static_actuator(P, joint, -0.8, -1.5 * PS * area_a)  # pulled out
    assert (v, p_a) == (0.0, PT)


# --- single cylinder: constant opening against a constant load (eq. 16–17) -------------------


def simulate_cylinder(
    p: np.ndarray, joint: int, u: float, load: float, duration: float
) -> tuple[np.ndarray, np.ndarray]:
    """Piston of mass m, spool held at u, external force −load; from mid-stroke at rest with the
    holding pressures. Returns sample times and states (x, v, p_A, p_B) × time."""
    stroke = cyl(p, joint, C_STROKE)

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        x, v, p_a, p_b = y
        q_a, q_b, _ = valve_flows(p, joint, u, p_a, p_b)
        force = cylinder_force(p, joint, x, v, p_a, p_b, 0.0)
        dpa, dpb = chamber_rates(p, joint, x, v, q_a, q_b, p_a, p_b, p[P_PRELIEF])
        return [v, (force - load) / PISTON_MASS, dpa, dpb]

    _, p_a0, p_b0, _ = quasi_static_actuator(p, joint, 0.0, load)
    sol = solve_ivp(
        rhs,
        (0.0, duration),
        [0.5 * stroke, 0.0, p_a0, p_b0],
        method="LSODA",
        rtol=1e-9,
        atol=[1e-10, 1e-10, 1e-2, 1e-2],
        dense_output=True,
    )
    assert sol.success, sol.message
    t = np.linspace(0.0, duration, 601)
    return t, sol.sol(t)


def steady_velocity_eq17(p: np.ndarray, joint: int, u: float, load: float) -> float:
    """Closed-form steady state of eq. 16–17 with the piston force balance.

    Continuity (eq. 16) on both lands, ideal orifice (eq. 17): for a trial velocity v the lands
    fix the pressures, u > 0: p_A = p_S − (A_A v / K u)², p_B = p_T + (A_B v / K u)²;
    u < 0: p_A = p_T + (A_A v / K u)², p_B = p_S − (A_B v / K u)². The force balance
    p_A A_A − p_B A_B − F_fric(v) = load, monotone in v, then fixes v (root bracketing).
    """
    area_a, area_b, gain = cyl(p, joint, C_AA), cyl(p, joint, C_AB), valve_gain(p, joint)

    def residual(v: float) -> float:
        ra, rb = (area_a * v / (gain * u)) ** 2, (area_b * v / (gain * u)) ** 2
        p_a, p_b = (PS - ra, PT + rb) if u > 0 else (PT + ra, PS - rb)
        return p_a * area_a - p_b * area_b - friction(p, joint, v) - load

    v_max = gain * abs(u) * math.sqrt(PS - PT) / area_b
    lo, hi = (0.0, v_max) if u > 0 else (-v_max, 0.0)
    return float(brentq(residual, lo, hi, xtol=1e-15, rtol=1e-14))


def steady_velocity_with_leakage(p: np.ndarray, joint: int, u: float, load: float) -> float:
    """Steady state of eq. 16–17 with the piston-seal leakage in continuity:
    Q_A = A_A v + C_L (p_A − p_B), Q_B = −A_B v − C_L (p_A − p_B), plus the force balance."""
    area_a, area_b, gain = cyl(p, joint, C_AA), cyl(p, joint, C_AB), valve_gain(p, joint)
    leak = cyl(p, joint, C_LEAK) * p[P_SW_LEAKAGE]

    def sqrt_signed(d: float) -> float:
        return math.copysign(math.sqrt(abs(d)), d)

    def residual(z: np.ndarray) -> list[float]:
        v, p_a, p_b = z[0], z[1] * 1e6, z[2] * 1e6
        if u > 0:
            q_a, q_b = gain * u * sqrt_signed(PS - p_a), -gain * u * sqrt_signed(p_b - PT)
        else:
            q_a, q_b = gain * u * sqrt_signed(p_a - PT), -gain * u * sqrt_signed(PS - p_b)
        q_leak = leak * (p_a - p_b)
        return [
            (q_a - area_a * v - q_leak) * 1e5,
            (q_b + area_b * v + q_leak) * 1e5,
            (p_a * area_a - p_b * area_b - friction(p, joint, v) - load) * 1e-3,
        ]

    v0 = steady_velocity_eq17(p, joint, u, load)
    _, p_a0, p_b0, _ = quasi_static_actuator(p, joint, u, load + friction(p, joint, v0))
    z, _, ok, msg = fsolve(residual, [v0, p_a0 / 1e6, p_b0 / 1e6], xtol=1e-13, full_output=True)
    assert ok == 1, msg
    assert max(abs(r) for r in residual(z)) < 1e-6
    return float(z[0])


# (u, load as a fraction of p_S A_A): lifting, free, overrunning; extending and retracting
CASES = [(0.5, 0.2), (1.0, 0.0), (0.3, -0.12), (-0.5, 0.2), (-1.0, 0.0), (-0.3, -0.1), (0.8, 0.5)]
DURATION = 0.6  # s: settled (oil spring ≈ 20–100 Hz, valve-damped) well before a stroke end
# The issue-11 bores (boom 25 mm) move the free full-open piston ≈ 0.35 m/s, beyond half the real
# stroke in DURATION: the runs lengthen a shorter stroke to MIN_STROKE, which changes the chamber
# volumes (the transient) but not the steady state (no volume enters eq. 16–17).
MIN_STROKE = 0.8  # m


def settle(p: np.ndarray, joint: int, u: float, load: float) -> float:
    """Run the single-cylinder model; check it stayed clear of the stops, relief and tank and
    that the velocity has settled; return the settled velocity (m/s)."""
    p = p.copy()
    stroke = cylinder_index(joint, C_STROKE)
    p[stroke] = max(p[stroke], MIN_STROKE)
    t, y = simulate_cylinder(p, joint, u, load, DURATION)
    x, v, pressures = y[0], y[1], y[2:]
    assert x.min() > 0.0 and x.max() < cyl(p, joint, C_STROKE), "reached an end stop"
    assert pressures.min() > PT and pressures.max() < PR, "reached tank or relief pressure"
    window = v[t >= DURATION - 0.1]
    assert np.ptp(window) < 2e-3 * abs(v[-1]), "not settled"
    return float(v[-1])


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize(("u", "load_fraction"), CASES)
def test_constant_opening_velocity_matches_eq17(joint: int, u: float, load_fraction: float) -> None:
    """Leakage switched off (eq. 16 has none): the settled velocity of the dynamic model is the
    closed-form eq. 16–17 prediction within 2 % (measured: ≤ 0.05 %, from the orifice's laminar
    core, which eq. 17 lacks)."""
    p = P.copy()
    p[P_SW_LEAKAGE] = 0.0
    load = load_fraction * PS * cyl(p, joint, C_AA)
    v = settle(p, joint, u, load)
    predicted = steady_velocity_eq17(p, joint, u, load)
    assert np.sign(predicted) == np.sign(u)
    assert abs(v - predicted) <= 0.02 * abs(predicted)  # the requirement
    # regression guard: the only modelled difference is the laminar core (≤ 0.05 % measured),
    # so a friction, area or gain error of a few tenths of a percent would show here
    assert abs(v - predicted) <= 0.002 * abs(predicted)


@pytest.mark.parametrize("joint", JOINTS)
@pytest.mark.parametrize(("u", "load_fraction"), CASES)
def test_constant_opening_velocity_with_leakage(joint: int, u: float, load_fraction: float) -> None:
    """The full nominal cylinder (leakage on) against eq. 16–17 with the leakage flow added to
    continuity: within 2 % (measured: ≤ 0.05 %). Ignoring the leakage costs up to 0.6 % in these
    cases (≈ 2 % at u = 0.3 against an 8 MPa chamber difference), which the 0.2 % guard sees."""
    load = load_fraction * PS * cyl(P, joint, C_AA)
    v = settle(P, joint, u, load)
    predicted = steady_velocity_with_leakage(P, joint, u, load)
    assert abs(v - predicted) <= 0.02 * abs(predicted)  # the requirement
    assert abs(v - predicted) <= 0.002 * abs(predicted)  # regression guard, as above
