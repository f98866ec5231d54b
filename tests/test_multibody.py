"""Tests of the 4-DOF rigid-body model M(q) q̈ + c(q, q̇) + G(q) g_eff = τ
(heave_gym.model.multibody).

The reference is a Lagrangian written out here from the body definitions alone (the multibody
module docstring): each body's CoM position and absolute angle as functions of q, with masses and
inertias read from the rig parameters, not from the packed vector. Kinetic energy comes from body
velocities by finite differences, potential energy from the CoM heights; M, c and G must agree
with them, and the free (unforced) system must conserve T + V.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from heave_gym.model.layout import pack_params
from heave_gym.model.multibody import mass_matrix_and_bias, solve_spd4
from heave_gym.params import load_rig
from heave_gym.sim.kernel import gravity_load

RIG = load_rig()
P = pack_params(RIG)
G = RIG.gravity
L1, L2 = RIG.link_lengths
BOOM, KNUCKLE, TELE = RIG.links.boom, RIG.links.knuckle, RIG.links.telescope
PEND = RIG.pendulum
MASSES = np.array([BOOM.mass, KNUCKLE.mass, TELE.mass, PEND.mass])
INERTIAS = np.array([BOOM.inertia, KNUCKLE.inertia, TELE.inertia, PEND.inertia])  # about CoMs
LIMITS = np.array(RIG.joint_limits.as_list())


# --- the independent reference model ---------------------------------------------------------
def com_positions(q: np.ndarray) -> np.ndarray:
    """CoM positions (4, 2) in frame L of boom, link 2, telescope beam and pendulum."""
    q1, q2, q3, q4 = q
    e1 = np.array([np.cos(q1), np.sin(q1)])
    e12 = np.array([np.cos(q1 - q2), np.sin(q1 - q2)])
    joint2 = L1 * e1
    tool = joint2 + (L2 + q3) * e12
    return np.array(
        [
            BOOM.com * e1,
            joint2 + KNUCKLE.com * e12,
            joint2 + (L2 + q3 - TELE.com_from_tip) * e12,
            tool + PEND.length * np.array([np.sin(q4), -np.cos(q4)]),
        ]
    )


def body_angles(q: np.ndarray) -> np.ndarray:
    """Absolute body angles (4,): q1, q1 − q2 (links 2 and 3), q4."""
    return np.array([q[0], q[0] - q[1], q[0] - q[1], q[3]])


def kinetic_energy_reference(q: np.ndarray, qd: np.ndarray, h: float = 1e-6) -> float:
    """T = Σ ½ m_i |v_i|² + ½ I_i ω_i², with v_i and ω_i by central differences of the body
    positions and angles along q + t q̇."""
    v = (com_positions(q + h * qd) - com_positions(q - h * qd)) / (2.0 * h)
    w = (body_angles(q + h * qd) - body_angles(q - h * qd)) / (2.0 * h)
    return float(0.5 * np.sum(MASSES * np.sum(v * v, axis=1)) + 0.5 * np.sum(INERTIAS * w * w))


def potential_energy(q: np.ndarray, g: float = G) -> float:
    """V = g Σ m_i y_i (gravity along −axis 2 of frame L)."""
    return float(g * np.sum(MASSES * com_positions(q)[:, 1]))


# --- the model under test ------------------------------------------------------------------
def model(q: np.ndarray, qd: np.ndarray, g_eff: float) -> tuple[np.ndarray, np.ndarray]:
    """(M, bias) from mass_matrix_and_bias."""
    M = np.empty((4, 4))
    bias = np.empty(4)
    mass_matrix_and_bias(P, np.asarray(q, float), np.asarray(qd, float), float(g_eff), M, bias)
    return M, bias


def kinetic_energy(q: np.ndarray, qd: np.ndarray) -> float:
    """T = ½ q̇ᵀ M(q) q̇."""
    M, _ = model(q, qd, 0.0)
    return float(0.5 * qd @ M @ qd)


def random_poses(n: int, seed: int) -> np.ndarray:
    """Random (N, 4) joint vectors inside the rig's limits, q4 in ±π/2."""
    rng = np.random.default_rng(seed)
    lo = np.append(LIMITS[:, 0], -np.pi / 2)
    hi = np.append(LIMITS[:, 1], np.pi / 2)
    return rng.uniform(lo, hi, size=(n, 4))


def random_rates(n: int, seed: int) -> np.ndarray:
    """Random (N, 4) joint rates of order 1 rad/s (q3: 0.3 m/s)."""
    return np.random.default_rng(seed).normal(0.0, [1.0, 1.0, 0.3, 2.0], size=(n, 4))


# --- tests ---------------------------------------------------------------------------------
def test_mass_matrix_symmetric_positive_definite_over_workspace() -> None:
    """M is symmetric to 1e-12 and positive definite on a 6⁴ grid of the joint space."""
    axes = [np.linspace(lo, hi, 6) for lo, hi in LIMITS] + [np.linspace(-np.pi / 2, np.pi / 2, 6)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 4)
    min_eig = np.inf
    for q in grid:
        M, _ = model(q, np.zeros(4), G)
        assert np.max(np.abs(M - M.T)) <= 1e-12 * np.max(np.abs(M))
        eig = np.linalg.eigvalsh(M)
        assert eig[0] > 0.0, f"M not positive definite at q = {q}: eigenvalues {eig}"
        min_eig = min(min_eig, eig[0])
    # the smallest eigenvalue is bounded away from zero by the bodies' own inertias
    assert min_eig > 1e-3


def test_mass_matrix_independent_of_rates_and_gravity() -> None:
    """M depends on q only; q̇ and g_eff enter the bias alone."""
    q = np.array([0.6, 1.2, 0.3, 0.4])
    M0, _ = model(q, np.zeros(4), 0.0)
    M1, _ = model(q, np.array([1.0, -2.0, 0.5, 3.0]), 25.0)
    np.testing.assert_array_equal(M0, M1)


def test_solve_spd4_matches_numpy() -> None:
    """The LDLᵀ solve against numpy.linalg.solve on crane mass matrices and random SPD
    matrices (condition numbers up to ~1e6)."""
    rng = np.random.default_rng(5)
    mats = [model(q, np.zeros(4), G)[0] for q in random_poses(50, seed=6)]
    for _ in range(50):
        A = rng.normal(size=(4, 4))
        mats.append(A @ A.T + 10.0 ** rng.uniform(-6, 0) * np.eye(4))
    out = np.empty(4)
    for M in mats:
        rhs = rng.normal(size=4)
        solve_spd4(M, rhs, out)
        ref = np.linalg.solve(M, rhs)
        cond = np.linalg.cond(M)
        np.testing.assert_allclose(out, ref, rtol=0, atol=1e-13 * cond * np.linalg.norm(ref))
        np.testing.assert_allclose(M @ out, rhs, rtol=0, atol=1e-12 * np.linalg.norm(rhs) * cond)


def test_kinetic_energy_matches_body_velocities() -> None:
    """½ q̇ᵀ M q̇ equals Σ ½ m |v_CoM|² + ½ I ω² from finite-differenced body motion (≤ 1e-7)."""
    worst = 0.0
    for q, qd in zip(random_poses(300, seed=7), random_rates(300, seed=8), strict=True):
        t_model = kinetic_energy(q, qd)
        t_ref = kinetic_energy_reference(q, qd)
        worst = max(worst, abs(t_model - t_ref) / t_ref)
    assert worst <= 1e-7, f"max relative kinetic energy error {worst:.3e}"


def test_mass_matrix_entries_by_polarisation() -> None:
    """Every entry of M from the reference kinetic energy: M_ij = T(e_i + e_j) − T(e_i) − T(e_j),
    M_ii = 2 T(e_i) (so off-diagonal couplings are checked one by one)."""
    eye = np.eye(4)
    for q in random_poses(20, seed=9):
        M, _ = model(q, np.zeros(4), 0.0)
        t1 = [kinetic_energy_reference(q, eye[i]) for i in range(4)]
        M_ref = np.empty((4, 4))
        for i in range(4):
            M_ref[i, i] = 2.0 * t1[i]
            for j in range(i + 1, 4):
                M_ref[i, j] = M_ref[j, i] = (
                    kinetic_energy_reference(q, eye[i] + eye[j]) - t1[i] - t1[j]
                )
        np.testing.assert_allclose(M, M_ref, rtol=0, atol=1e-7 * np.max(np.abs(M)))


def test_gravity_term_is_potential_gradient() -> None:
    """bias(q, 0, g) = ∂V/∂q, and kernel.gravity_load equals its first three entries (the
    payload's weight acts at the tool point whatever q4 is)."""
    h = 1e-6
    for q in random_poses(100, seed=10):
        _, bias = model(q, np.zeros(4), G)
        grad = np.empty(4)
        for k in range(4):
            dq = np.zeros(4)
            dq[k] = h
            grad[k] = (potential_energy(q + dq) - potential_energy(q - dq)) / (2.0 * h)
        np.testing.assert_allclose(bias, grad, rtol=0, atol=1e-6 * np.max(np.abs(grad)))
        loads = np.array(gravity_load(P, q[0], q[1], q[2], G))
        np.testing.assert_allclose(loads, bias[:3], rtol=1e-12, atol=1e-12)


def test_bias_is_affine_in_effective_gravity() -> None:
    """bias(q, q̇, g_eff) = c(q, q̇) + G(q) g_eff: the platform's heave acts as extra gravity."""
    for q, qd in zip(random_poses(30, seed=11), random_rates(30, seed=12), strict=True):
        _, b0 = model(q, qd, 0.0)
        _, b1 = model(q, np.zeros(4), 1.0)
        _, b = model(q, qd, 7.3)
        np.testing.assert_allclose(b, b0 + 7.3 * b1, rtol=1e-12, atol=1e-12)


def test_velocity_terms_match_lagrange_equations() -> None:
    """c(q, q̇) = bias(q, q̇, 0) = d/dt(M q̇) − ∂T/∂q along q + t q̇ (finite differences)."""
    h = 1e-6
    worst = 0.0
    for q, qd in zip(random_poses(200, seed=13), random_rates(200, seed=14), strict=True):
        _, c = model(q, qd, 0.0)
        Mp, _ = model(q + h * qd, qd, 0.0)
        Mm, _ = model(q - h * qd, qd, 0.0)
        mdot_qd = (Mp - Mm) @ qd / (2.0 * h)
        dT = np.empty(4)
        for k in range(4):
            dq = np.zeros(4)
            dq[k] = h
            dT[k] = (kinetic_energy(q + dq, qd) - kinetic_energy(q - dq, qd)) / (2.0 * h)
        ref = mdot_qd - dT
        worst = max(worst, float(np.linalg.norm(c - ref) / np.linalg.norm(ref)))
    assert worst <= 1e-6, f"max relative Coriolis/centrifugal error {worst:.3e}"


def test_free_multibody_conserves_energy() -> None:
    """M q̈ + bias(q, q̇, g) = 0 (no joint forces): T + V constant to 1e-6 of the energy
    exchanged, over 3 s of a tumbling crane and swinging pendulum (DOP853, tight tolerances).

    With no cylinder force the telescope slides freely and is flung out to tens of metres, so
    the run sweeps far through the configuration space; the kinetic energy peaks at ~2 kJ.
    """
    M = np.empty((4, 4))
    bias = np.empty(4)
    acc = np.empty(4)

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        mass_matrix_and_bias(P, y[:4], y[4:], G, M, bias)
        solve_spd4(M, -bias, acc)
        return np.concatenate([y[4:], acc])

    y0 = np.array([0.8, 1.0, 0.25, 0.5, 0.3, -0.5, 0.1, 1.0])
    sol = solve_ivp(
        rhs, (0.0, 3.0), y0, method="DOP853", rtol=1e-11, atol=1e-12, dense_output=False
    )
    assert sol.success
    energy = np.array(
        [
            kinetic_energy(y[:4], y[4:]) + potential_energy(y[:4])
            for y in sol.y.T[:: max(1, sol.y.shape[1] // 400)]
        ]
    )
    kinetic = np.array([kinetic_energy(y[:4], y[4:]) for y in sol.y.T])
    exchanged = np.max(kinetic)
    assert exchanged > 10.0, "the free system should pick up substantial kinetic energy"
    drift = np.max(np.abs(energy - energy[0])) / exchanged
    assert drift <= 1e-6, f"relative energy drift {drift:.3e}"
