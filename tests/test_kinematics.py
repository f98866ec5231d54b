"""Tests of the planar crane kinematics (heave_gym.model.kinematics, eq. 2–6 of the paper).

Every analytic quantity is checked against an independent construction: the forward map against
eq. 2–3 written out here, the Jacobian and the velocity-product term J̇q̇ against central finite
differences, and ẋ_P = J q̇ against the time derivative of the position along a path.
"""

from __future__ import annotations

import numpy as np
import pytest

from heave_gym.model.kinematics import (
    forward,
    jacobian,
    jacobian_array,
    jdot_qdot,
    tool_point_velocity,
)
from heave_gym.params import load_rig

RIG = load_rig()
L1, L2 = RIG.link_lengths
LIMITS = np.array(RIG.joint_limits.as_list())  # (3, 2): lower, upper of q1, q2, q3

# Central-difference steps: truncation O(h²) and round-off O(eps/h) both well below 1e-6.
H_POS = 1e-6
H_PATH = 1e-5
H_SECOND = 1e-4


def joint_samples(n_grid: int = 5, n_random: int = 200, seed: int = 0) -> np.ndarray:
    """Joint vectors (N, 3): a grid over the rig's joint limits plus random points in a box
    20 % wider than the limits (the kinematics hold everywhere, not only inside the limits)."""
    axes = [np.linspace(lo, hi, n_grid) for lo, hi in LIMITS]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    rng = np.random.default_rng(seed)
    span = LIMITS[:, 1] - LIMITS[:, 0]
    lo, hi = LIMITS[:, 0] - 0.2 * span, LIMITS[:, 1] + 0.2 * span
    return np.vstack([grid, rng.uniform(lo, hi, size=(n_random, 3))])


def rate_samples(n: int, seed: int = 1) -> np.ndarray:
    """Random joint rates (N, 3) of order 1 rad/s and 0.3 m/s."""
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, [1.0, 1.0, 0.3], size=(n, 3))


def fwd(q: np.ndarray) -> np.ndarray:
    """forward() as an array (2,)."""
    return np.array(forward(float(q[0]), float(q[1]), float(q[2]), L1, L2))


def jac(q: np.ndarray) -> np.ndarray:
    """jacobian() as a 2×3 array, built from the scalar tuple (not via jacobian_array)."""
    return np.array(jacobian(float(q[0]), float(q[1]), float(q[2]), L1, L2)).reshape(2, 3)


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """Norm-wise relative error ‖a − b‖ / ‖b‖ (with a floor of 1e-12 on ‖b‖)."""
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


def test_forward_equals_eq_2_3() -> None:
    """x_P1 = L1 cos q1 + (L2 + q3) cos(q1 − q2), x_P2 = L1 sin q1 + (L2 + q3) sin(q1 − q2)."""
    qs = joint_samples()
    q1, q2, q3 = qs.T
    expected = np.column_stack(
        [
            L1 * np.cos(q1) + (L2 + q3) * np.cos(q1 - q2),
            L1 * np.sin(q1) + (L2 + q3) * np.sin(q1 - q2),
        ]
    )
    got = np.array([fwd(q) for q in qs])
    np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)


def test_forward_known_poses() -> None:
    """Hand-checked poses: everything stretched horizontally, boom up with link 2 horizontal."""
    np.testing.assert_allclose(fwd(np.array([0.0, 0.0, 0.2])), [L1 + L2 + 0.2, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        fwd(np.array([np.pi / 2, np.pi / 2, 0.1])), [L2 + 0.1, L1], atol=1e-15
    )


def test_jacobian_matches_central_differences() -> None:
    """J = ∂x_P/∂q against central differences of forward(), relative error ≤ 1e-6."""
    worst = 0.0
    for q in joint_samples():
        j_fd = np.empty((2, 3))
        for k in range(3):
            dq = np.zeros(3)
            dq[k] = H_POS
            j_fd[:, k] = (fwd(q + dq) - fwd(q - dq)) / (2.0 * H_POS)
        worst = max(worst, rel_err(jac(q), j_fd))
    assert worst <= 1e-6, f"max relative Jacobian error {worst:.3e}"


def test_jacobian_array_matches_jacobian() -> None:
    """jacobian_array is the 2×3 layout of jacobian's (J11, J12, J13, J21, J22, J23)."""
    for q in joint_samples(n_grid=3, n_random=20):
        arr = jacobian_array(q, L1, L2)
        assert arr.shape == (2, 3)
        np.testing.assert_array_equal(arr, jac(q))


def test_jdot_qdot_matches_derivative_of_jacobian_along_path() -> None:
    """J̇q̇ = d/dt [J(q + t q̇)] q̇ at t = 0, by central differences; relative error ≤ 1e-6."""
    qs = joint_samples()
    qds = rate_samples(len(qs))
    worst = 0.0
    for q, qd in zip(qs, qds, strict=True):
        djdt = (jac(q + H_PATH * qd) - jac(q - H_PATH * qd)) / (2.0 * H_PATH)
        expected = djdt @ qd
        got = np.array(jdot_qdot(*map(float, q), *map(float, qd), L1, L2))
        worst = max(worst, rel_err(got, expected))
    assert worst <= 1e-6, f"max relative J̇q̇ error {worst:.3e}"


def test_jdot_qdot_is_tool_point_acceleration_at_zero_joint_acceleration() -> None:
    """With q̈ = 0 (q(t) = q + t q̇), ẍ_P = J̇q̇ = d²/dt² x_P(q(t)): second central difference."""
    qs = joint_samples(n_grid=4, n_random=100, seed=2)
    qds = rate_samples(len(qs), seed=3)
    worst = 0.0
    for q, qd in zip(qs, qds, strict=True):
        h = H_SECOND
        expected = (fwd(q + h * qd) - 2.0 * fwd(q) + fwd(q - h * qd)) / (h * h)
        got = np.array(jdot_qdot(*map(float, q), *map(float, qd), L1, L2))
        # round-off of the second difference is ~4 eps |x_P| / h² ≈ 1e-7 m/s²
        worst = max(worst, float(np.linalg.norm(got - expected) / (np.linalg.norm(expected) + 1)))
    assert worst <= 1e-6, f"max second-difference J̇q̇ error {worst:.3e}"


def test_jdot_qdot_zero_at_rest_and_quadratic_in_rates() -> None:
    """J̇q̇ vanishes for q̇ = 0 and scales with the square of the rates."""
    q = np.array([0.7, 1.1, 0.3])
    qd = np.array([0.4, -0.6, 0.2])
    assert jdot_qdot(*q, 0.0, 0.0, 0.0, L1, L2) == (0.0, 0.0)
    base = np.array(jdot_qdot(*q, *qd, L1, L2))
    scaled = np.array(jdot_qdot(*q, *(3.0 * qd), L1, L2))
    np.testing.assert_allclose(scaled, 9.0 * base, rtol=1e-13)


def test_tool_point_velocity_is_jacobian_times_rates() -> None:
    """ẋ_P = J q̇ (eq. 5), and equals the time derivative of x_P along q + t q̇."""
    qs = joint_samples()
    qds = rate_samples(len(qs), seed=4)
    worst_fd = 0.0
    for q, qd in zip(qs, qds, strict=True):
        got = np.array(tool_point_velocity(*map(float, q), *map(float, qd), L1, L2))
        np.testing.assert_allclose(got, jac(q) @ qd, rtol=1e-13, atol=1e-14)
        fd = (fwd(q + H_POS * qd) - fwd(q - H_POS * qd)) / (2.0 * H_POS)
        worst_fd = max(worst_fd, rel_err(got, fd))
    assert worst_fd <= 1e-6, f"max relative ẋ_P error {worst_fd:.3e}"


@pytest.mark.parametrize("q2", [0.0, np.pi])
def test_jacobian_rank_drops_only_where_expected(q2: float) -> None:
    """At q2 = 0 or π the boom and links 2–3 are collinear: the 2×3 Jacobian keeps rank 2
    thanks to the telescope, but its revolute columns become parallel to each other."""
    q = np.array([0.5, q2, 0.25])
    J = jac(q)
    assert np.linalg.matrix_rank(J) == 2
    cross = J[0, 0] * J[1, 1] - J[1, 0] * J[0, 1]
    assert abs(cross) < 1e-12
