"""The paper's inner control layers, compiled: redundancy resolution and valve feed-forward + PID.

These run at the physics rate inside the kernel for the env's ``joint_velocity`` and
``toolpoint_velocity`` action modes, and the analytic controller calls the same functions, so
there is one implementation of each layer (docs/model.md §9, layers 3–4).

* :func:`resolve_redundancy`: q̇ = J_W† ẋ + (I − J_W† J) q̇0 (eq. 12), J_W† = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹
  (eq. 11), W_i = 1/(v_i^U − v_i^L)² (eq. 10), q̇0 = −k_h ∂h/∂q with h of eq. 14 (descending h
  keeps the joints away from their limits; eq. 13 prints the gradient without the minus sign).
  The gradient is taken in the metric W (q̇0 = −k_h W⁻¹ ∂h/∂q), so the self-motion descends h
  everywhere; the plain gradient does not under the W-weighted projector.
* :func:`valve_feedforward`: eq. 19 with Δp by eq. 18 from the measured pressures.
* :func:`servo_opening`: feed-forward plus a PID on the cylinder-velocity error, saturated to
  |u| ≤ 1 with conditional-integration anti-windup, and at the physics rate a dynamic pressure
  feedback: the high-passed load pressure p_L = p_A − (A_B/A_A) p_B of the chamber pressure
  transmitters subtracted from the opening (docs/model.md §9.4). The feed-forward's pressure
  compensation cancels the valve's flow-pressure coefficient K_c, the damping a valve gives
  the oil-spring mode; this term restores it as an equivalent K_c = K_q k_pf above its corner,
  so the mode's damping no longer rests on the seal friction alone.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heave_gym.model._jit import FASTMATH, NO_REFCOUNT
from heave_gym.model.kinematics import jacobian_trig
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_DPN,
    C_QN,
    CYL_STRIDE,
    P_CYL,
    P_L1,
    P_L2,
    P_PS,
    P_PT,
    P_QHI,
    P_QLO,
)
from heave_gym.params import ServoParams

__all__ = [
    "G_KD",
    "G_KH",
    "G_KI",
    "G_KP",
    "G_MIN_DP",
    "G_PF",
    "G_PF_HZ",
    "G_VLIM",
    "N_GAINS",
    "N_SERVO_STATE",
    "limit_cost_gradient",
    "pack_servo",
    "resolve_redundancy",
    "servo_opening",
    "valve_feedforward",
    "weighted_pseudo_inverse",
]

# servo gain vector layout
G_VLIM = 0  # 3 joint velocity limits
G_KH = 3
G_MIN_DP = 4
G_KP = 5  # 3
G_KI = 8  # 3
G_KD = 11  # 3
G_PF = 14  # 3: dynamic pressure feedback gains k_pf (1/Pa)
G_PF_HZ = 17  # its high-pass corner (Hz)
N_GAINS = 18
# per-rig servo state: integral of the velocity error (3, m), the previous error (3, m/s), the
# low-passed load pressure the high-pass subtracts (3, Pa) and 1 once that filter is primed (3)
SV_INT = 0
SV_PREV = 3
SV_PLOW = 6
SV_PRIMED = 9
N_SERVO_STATE = 12


def pack_servo(servo: ServoParams) -> np.ndarray:
    """Pack ``servo`` into the float64 gain vector the kernel reads (length ``N_GAINS``)."""
    g = np.zeros(N_GAINS)
    g[G_VLIM : G_VLIM + 3] = servo.joint_velocity_limits
    g[G_KH] = servo.nullspace_gain
    g[G_MIN_DP] = servo.min_pressure_drop
    g[G_KP : G_KP + 3] = servo.pid.kp
    g[G_KI : G_KI + 3] = servo.pid.ki
    g[G_KD : G_KD + 3] = servo.pid.kd
    g[G_PF : G_PF + 3] = servo.pressure_feedback.gain
    g[G_PF_HZ] = servo.pressure_feedback.corner_hz
    return g


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)
def weighted_pseudo_inverse(
    j11: float,
    j12: float,
    j13: float,
    j21: float,
    j22: float,
    j23: float,
    w1: float,
    w2: float,
    w3: float,
    out: np.ndarray,
) -> None:
    """Fill ``out`` (3×2) with J_W† = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ for J = [[j11 j12 j13], [j21 j22 j23]].

    ``w1..w3`` are the diagonal of W⁻¹ (the inverse weights).
    """
    a11 = w1 * j11 * j11 + w2 * j12 * j12 + w3 * j13 * j13
    a12 = w1 * j11 * j21 + w2 * j12 * j22 + w3 * j13 * j23
    a22 = w1 * j21 * j21 + w2 * j22 * j22 + w3 * j23 * j23
    det = a11 * a22 - a12 * a12
    i11 = a22 / det
    i12 = -a12 / det
    i22 = a11 / det
    out[0, 0] = w1 * (j11 * i11 + j21 * i12)
    out[0, 1] = w1 * (j11 * i12 + j21 * i22)
    out[1, 0] = w2 * (j12 * i11 + j22 * i12)
    out[1, 1] = w2 * (j12 * i12 + j22 * i22)
    out[2, 0] = w3 * (j13 * i11 + j23 * i12)
    out[2, 1] = w3 * (j13 * i12 + j23 * i22)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def limit_cost_gradient(p: np.ndarray, joint: int, q: float) -> float:
    """∂h/∂q_i of the joint-limit cost h(q) = (1/3) Σ ((q_i − a_i)/(a_i − y_i^U))² (eq. 14)."""
    lo = p[P_QLO + joint]
    hi = p[P_QHI + joint]
    mid = 0.5 * (lo + hi)
    half = mid - hi
    return (2.0 / 3.0) * (q - mid) / (half * half)


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)
def resolve_redundancy(
    p: np.ndarray,
    gains: np.ndarray,
    q: np.ndarray,
    xd1: float,
    xd2: float,
    pinv: np.ndarray,
    qd_out: np.ndarray,
) -> None:
    """Joint velocity reference ``qd_out`` (3) for tool-point velocity (xd1, xd2) (m/s), eq. 12.

    ``pinv`` is a 3×2 scratch array for J_W†; ``q`` holds at least q1..q3.
    """
    resolve_redundancy_trig(
        p, gains, q, math.sin(q[0]), math.cos(q[0]), math.sin(q[1]), math.cos(q[1]), xd1, xd2,
        pinv, qd_out,
    )  # fmt: skip


@njit(cache=True, fastmath=FASTMATH, inline="always")
def resolve_redundancy_trig(
    p: np.ndarray,
    gains: np.ndarray,
    q: np.ndarray,
    s1: float,
    c1: float,
    s2: float,
    c2: float,
    xd1: float,
    xd2: float,
    pinv: np.ndarray,
    qd_out: np.ndarray,
) -> None:
    """:func:`resolve_redundancy` given sin and cos of q1 and q2 (the kernel's drive shares
    them with the cylinder geometry)."""
    s12 = s1 * c2 - c1 * s2  # sin(q1 − q2)
    c12 = c1 * c2 + s1 * s2
    j11, j12, j13, j21, j22, j23 = jacobian_trig(s1, c1, s12, c12, q[2], p[P_L1], p[P_L2])
    # W_i = 1/(v^U − v^L)² so W⁻¹_i = (2 v_lim)²
    w1 = (2.0 * gains[G_VLIM]) ** 2
    w2 = (2.0 * gains[G_VLIM + 1]) ** 2
    w3 = (2.0 * gains[G_VLIM + 2]) ** 2
    weighted_pseudo_inverse(j11, j12, j13, j21, j22, j23, w1, w2, w3, pinv)
    kh = gains[G_KH]
    # q̇0 = −k_h W⁻¹ ∂h/∂q: the gradient in the metric W that the pseudo-inverse uses, so the
    # projected self-motion (I − J_W† J) q̇0 descends h everywhere (the Euclidean gradient
    # projected by the W-weighted projector raises h in about 15 % of the joint box)
    g1 = -kh * w1 * limit_cost_gradient(p, 0, q[0])
    g2 = -kh * w2 * limit_cost_gradient(p, 1, q[1])
    g3 = -kh * w3 * limit_cost_gradient(p, 2, q[2])
    # task-space velocity that q̇0 would produce, removed again through J_W†
    e1 = xd1 - (j11 * g1 + j12 * g2 + j13 * g3)
    e2 = xd2 - (j21 * g1 + j22 * g2 + j23 * g3)
    qd_out[0] = g1 + pinv[0, 0] * e1 + pinv[0, 1] * e2
    qd_out[1] = g2 + pinv[1, 0] * e1 + pinv[1, 1] * e2
    qd_out[2] = g3 + pinv[2, 0] * e1 + pinv[2, 1] * e2


@njit(cache=True, fastmath=FASTMATH, inline="always")
def valve_feedforward(
    p: np.ndarray, gains: np.ndarray, joint: int, v_ref: float, p_a: float
) -> float:
    """Spool opening (unsaturated) that passes the flow A_A v_ref into chamber A (eq. 19).

    Δp follows eq. 18 with this rig's tank pressure: p_S − p_A when extending (u ≥ 0),
    p_A − p_T when retracting; it is floored at ``min_pressure_drop``.
    """
    base = P_CYL + joint * CYL_STRIDE
    dp = p[P_PS] - p_a if v_ref >= 0.0 else p_a - p[P_PT]
    dp = max(dp, gains[G_MIN_DP])
    return p[base + C_AA] * v_ref / p[base + C_QN] * math.sqrt(p[base + C_DPN] / dp)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def servo_opening(
    p: np.ndarray,
    gains: np.ndarray,
    joint: int,
    v_ref: float,
    v_meas: float,
    p_a: float,
    servo_state: np.ndarray,
    dt: float,
    p_b: float = math.nan,
) -> float:
    """Saturated spool command in [−1, 1]: feed-forward + PID on the velocity error (m/s),
    less the dynamic pressure feedback k_pf · HP(p_L) when the rod-side pressure ``p_b`` (Pa)
    is given (the kernel's physics-rate loop; NaN, the default, leaves it out).

    Advances the PID state in ``servo_state`` (integral, previous error) by ``dt`` (s). The
    integral is frozen while the command is saturated in the direction of the error
    (conditional integration), so it cannot wind up. HP is a first-order high-pass of corner
    ``G_PF_HZ`` (p_L less its low-passed value, backward Euler, primed at the first call
    after a reset), so the static load pressure, which the feed-forward and integral serve,
    is not fed back.
    """
    err = v_ref - v_meas
    integral = servo_state[SV_INT + joint]
    deriv = (err - servo_state[SV_PREV + joint]) / dt
    u_ff = valve_feedforward(p, gains, joint, v_ref, p_a)
    u = u_ff + gains[G_KP + joint] * err + gains[G_KI + joint] * integral
    u += gains[G_KD + joint] * deriv
    k_pf = gains[G_PF + joint]
    if k_pf != 0.0 and not math.isnan(p_b):
        base = P_CYL + joint * CYL_STRIDE
        load = p_a - p[base + C_AB] / p[base + C_AA] * p_b
        if servo_state[SV_PRIMED + joint] == 0.0:
            servo_state[SV_PLOW + joint] = load
            servo_state[SV_PRIMED + joint] = 1.0
        low = servo_state[SV_PLOW + joint]
        w = 2.0 * math.pi * gains[G_PF_HZ] * dt
        low += w / (1.0 + w) * (load - low)  # backward Euler of the low-pass
        servo_state[SV_PLOW + joint] = low
        u -= k_pf * (load - low)
    saturated = (u >= 1.0 and err > 0.0) or (u <= -1.0 and err < 0.0)
    if not saturated:
        servo_state[SV_INT + joint] = integral + err * dt
    servo_state[SV_PREV + joint] = err
    return min(max(u, -1.0), 1.0)
