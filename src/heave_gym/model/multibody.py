"""Rigid-body dynamics of links 1–3 and the pendulum as one 4-DOF system.

    M(q) q̈ + c(q, q̇) + G(q) (g + z̈) = τ

in the local frame L, whose vertical acceleration z̈ acts as extra gravity (the paper's pure
heave). On a base that also surges and pitches (docs/model.md §4.4, eq. B1–B4) the uniform
field becomes f = Rᵀ(θ) (ẍ_O, g + z̈), the base's effective gravity seen in frame L, and every
body gains the frame's rotational accelerations θ̈ k × p − θ̇² p + 2 θ̇ k × ṗ and I θ̈. Each body's CoM
position p_i(q) is written explicitly; with the CoM Jacobian J_i = ∂p_i/∂q and the constant
angular Jacobian w_i (planar bodies), Newton–Euler projected on the joints gives

    M = Σ m_i J_iᵀ J_i + I_i w_iᵀ w_i,   c = Σ m_i J_iᵀ (J̇_i q̇),   G = Σ m_i ∂y_i/∂q,

which is the Lagrangian result without symbolic differentiation. Bodies: 1 boom (angle q1),
2 link 2 (angle q1 − q2), 3 telescope beam (angle q1 − q2, sliding by q3), 4 pendulum (absolute
angle q4 from the downward vertical, hinged at the tool point P).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heave_gym.model._jit import FASTMATH, IEEE_DIVISION
from heave_gym.model.layout import (
    P_COM1,
    P_COM2,
    P_COM3TIP,
    P_I1,
    P_I2,
    P_I3,
    P_JC,
    P_L1,
    P_L2,
    P_LC,
    P_M1,
    P_M2,
    P_M3,
    P_MC,
)

__all__ = [
    "BASE_HEAVE_ACC",
    "BASE_PITCH",
    "BASE_PITCH_ACC",
    "BASE_PITCH_RATE",
    "BASE_SURGE_ACC",
    "N_BASE",
    "add_base_rotation_trig",
    "add_field_x_trig",
    "base_field",
    "mass_matrix_and_bias",
    "mass_matrix_and_bias_trig",
    "solve_spd4",
]

# Columns of a base-motion vector (docs/model.md §4.4): the motion of frame L's origin (joint 1)
# in the global frame and the frame's pitch θ (counter-clockwise in the crane's plane, so a
# positive θ raises the tool side).
BASE_SURGE_ACC = 0  # ẍ_O, m/s²
BASE_HEAVE_ACC = 1  # z̈_O, m/s²
BASE_PITCH = 2  # θ, rad
BASE_PITCH_RATE = 3  # θ̇, rad/s
BASE_PITCH_ACC = 4  # θ̈, rad/s²
N_BASE = 5


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _add_body(
    M: np.ndarray,
    bias: np.ndarray,
    mass: float,
    j0x: float,
    j0y: float,
    j1x: float,
    j1y: float,
    j2x: float,
    j2y: float,
    j3x: float,
    j3y: float,
    ax: float,
    ay: float,
    g_eff: float,
) -> None:
    """Accumulate one body's translational part: J columns (jkx, jky), J̇q̇ = (ax, ay), and the
    vertical effective gravity ``g_eff`` of frame L (pure heave: g + z̈; the base's horizontal
    field is :func:`add_field_x_trig`)."""
    # written out: indexing a tuple with a loop variable defeats numba's unrolling
    M[0, 0] += mass * (j0x * j0x + j0y * j0y)
    M[0, 1] += mass * (j0x * j1x + j0y * j1y)
    M[0, 2] += mass * (j0x * j2x + j0y * j2y)
    M[0, 3] += mass * (j0x * j3x + j0y * j3y)
    M[1, 1] += mass * (j1x * j1x + j1y * j1y)
    M[1, 2] += mass * (j1x * j2x + j1y * j2y)
    M[1, 3] += mass * (j1x * j3x + j1y * j3y)
    M[2, 2] += mass * (j2x * j2x + j2y * j2y)
    M[2, 3] += mass * (j2x * j3x + j2y * j3y)
    M[3, 3] += mass * (j3x * j3x + j3y * j3y)
    # velocity-product and gravity terms (gravity acts along −y of frame L)
    fy = ay + g_eff
    bias[0] += mass * (j0x * ax + j0y * fy)
    bias[1] += mass * (j1x * ax + j1y * fy)
    bias[2] += mass * (j2x * ax + j2y * fy)
    bias[3] += mass * (j3x * ax + j3y * fy)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def base_field(g_eff: float, surge_acc: float, pitch: float) -> tuple[float, float]:
    """The base's effective gravity f = Rᵀ(θ) (ẍ_O, g + z̈) in frame L (m/s², eq. B2).

    ``g_eff`` = g + z̈ (m/s²), ``surge_acc`` = ẍ_O (m/s²), ``pitch`` = θ (rad). Pure heave
    (ẍ_O = θ = 0) gives exactly (0, g_eff)."""
    if pitch == 0.0 and surge_acc == 0.0:
        return 0.0, g_eff
    s, c = math.sin(pitch), math.cos(pitch)
    return c * surge_acc + s * g_eff, c * g_eff - s * surge_acc


@njit(cache=True, fastmath=FASTMATH)
def mass_matrix_and_bias(
    p: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    g_eff: float,
    M: np.ndarray,
    bias: np.ndarray,
    surge_acc: float = 0.0,
    pitch: float = 0.0,
    pitch_rate: float = 0.0,
    pitch_acc: float = 0.0,
) -> None:
    """Fill ``M`` (4×4, kg m² / kg m / kg) and ``bias`` = c + G g_eff (N m, N) in place.

    ``q``, ``qd`` hold at least four entries (q1..q4 and rates); ``g_eff`` = g + z̈ (m/s²).
    On a surging and pitching base (docs/model.md §4.4) ``surge_acc`` = ẍ_O (m/s²),
    ``pitch`` = θ (rad), ``pitch_rate`` = θ̇ (rad/s) and ``pitch_acc`` = θ̈ (rad/s²) add
    their terms to ``bias`` (eq. B3); all zero is the paper's pure heave.
    """
    q1, q2 = q[0], q[1]
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 - q2), math.cos(q1 - q2)
    s4, c4 = math.sin(q[3]), math.cos(q[3])
    fx, fy = base_field(g_eff, surge_acc, pitch)
    mass_matrix_and_bias_trig(p, s1, c1, s12, c12, s4, c4, q[2], qd, fy, M, bias)
    if fx != 0.0:
        add_field_x_trig(p, s1, c1, s12, c12, c4, q[2], fx, bias)
    if pitch_rate != 0.0 or pitch_acc != 0.0:
        add_base_rotation_trig(p, s1, c1, s12, c12, s4, c4, q[2], qd, pitch_rate, pitch_acc, bias)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def mass_matrix_and_bias_trig(
    p: np.ndarray,
    s1: float,
    c1: float,
    s12: float,
    c12: float,
    s4: float,
    c4: float,
    q3: float,
    qd: np.ndarray,
    g_eff: float,
    M: np.ndarray,
    bias: np.ndarray,
) -> None:
    """M and the bias given the sines and cosines of q1, q1 − q2 and q4 and the vertical
    effective gravity ``g_eff`` of frame L (m/s²; pure heave: g + z̈; on a moving base f_y of
    :func:`base_field`). The base's horizontal field adds :func:`add_field_x_trig`, its
    rotation :func:`add_base_rotation_trig` (kept apart so that pure heave runs the paper's
    terms alone, at their cost)."""
    L1 = p[P_L1]
    L2 = p[P_L2]
    qd1, qd2, qd3, qd4 = qd[0], qd[1], qd[2], qd[3]
    phid = qd1 - qd2
    for r in range(4):
        bias[r] = 0.0
        for c in range(4):
            M[r, c] = 0.0

    # body 1: boom, CoM at com1 along e1 = (c1, s1); n1 = (−s1, c1)
    d1 = p[P_COM1]
    _add_body(
        M, bias, p[P_M1],
        -d1 * s1, d1 * c1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        -d1 * c1 * qd1 * qd1, -d1 * s1 * qd1 * qd1, g_eff,
    )  # fmt: skip
    # body 2: link 2, CoM at joint 2 + com2 e12
    d2 = p[P_COM2]
    acc_e1x = -L1 * c1 * qd1 * qd1
    acc_e1y = -L1 * s1 * qd1 * qd1
    _add_body(
        M, bias, p[P_M2],
        -L1 * s1 - d2 * s12, L1 * c1 + d2 * c12, d2 * s12, -d2 * c12, 0.0, 0.0, 0.0, 0.0,
        acc_e1x - d2 * c12 * phid * phid, acc_e1y - d2 * s12 * phid * phid, g_eff,
    )  # fmt: skip
    # body 3: telescope beam, CoM at joint 2 + d3 e12 with d3 = L2 + q3 − com_from_tip
    d3 = L2 + q3 - p[P_COM3TIP]
    _add_body(
        M, bias, p[P_M3],
        -L1 * s1 - d3 * s12, L1 * c1 + d3 * c12, d3 * s12, -d3 * c12, c12, s12, 0.0, 0.0,
        acc_e1x - d3 * c12 * phid * phid - 2.0 * s12 * phid * qd3,
        acc_e1y - d3 * s12 * phid * phid + 2.0 * c12 * phid * qd3,
        g_eff,
    )  # fmt: skip
    # body 4: pendulum CoM C = P + L_C (sin q4, −cos q4), P = joint 2 + (L2 + q3) e12
    reach = L2 + q3
    lc = p[P_LC]
    _add_body(
        M, bias, p[P_MC],
        -L1 * s1 - reach * s12, L1 * c1 + reach * c12, reach * s12, -reach * c12, c12, s12,
        lc * c4, lc * s4,
        acc_e1x - reach * c12 * phid * phid - 2.0 * s12 * phid * qd3 - lc * s4 * qd4 * qd4,
        acc_e1y - reach * s12 * phid * phid + 2.0 * c12 * phid * qd3 + lc * c4 * qd4 * qd4,
        g_eff,
    )  # fmt: skip
    # rotational inertias about the CoMs: ω1 = q̇1, ω2 = ω3 = q̇1 − q̇2, ω4 = q̇4
    i1 = p[P_I1]
    i23 = p[P_I2] + p[P_I3]
    M[0, 0] += i1 + i23
    M[0, 1] -= i23
    M[1, 1] += i23
    M[3, 3] += p[P_JC]
    for r in range(4):
        for c in range(r):
            M[r, c] = M[c, r]


@njit(cache=True, fastmath=FASTMATH, inline="always")
def add_field_x_trig(
    p: np.ndarray,
    s1: float,
    c1: float,
    s12: float,
    c12: float,
    c4: float,
    q3: float,
    fx: float,
    bias: np.ndarray,
) -> None:
    """Add the base's horizontal field f_x (m/s², eq. B2) to ``bias``: Σ m_i (∂x_i/∂q) f_x,
    the gradient of the bodies' CoM x-coordinates in frame L (N m, N)."""
    m2, m3, mc = p[P_M2], p[P_M3], p[P_MC]
    outer = m2 * p[P_COM2] + m3 * (p[P_L2] + q3 - p[P_COM3TIP]) + mc * (p[P_L2] + q3)
    bias[0] += (-(p[P_M1] * p[P_COM1] + (m2 + m3 + mc) * p[P_L1]) * s1 - outer * s12) * fx
    bias[1] += outer * s12 * fx
    bias[2] += (m3 + mc) * c12 * fx
    bias[3] += mc * p[P_LC] * c4 * fx


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _rotating_frame_body(
    bias: np.ndarray,
    mass: float,
    px: float,
    py: float,
    j0x: float,
    j0y: float,
    j1x: float,
    j1y: float,
    j2x: float,
    j2y: float,
    j3x: float,
    j3y: float,
    vx: float,
    vy: float,
    wd: float,
    wdd: float,
) -> None:
    """One body's share of eq. B3: m Jᵀ (θ̈ k × p − θ̇² p + 2 θ̇ k × ṗ) for the CoM at (px, py)
    moving at ṗ = (vx, vy) in frame L, θ̇ = ``wd``, θ̈ = ``wdd``."""
    rx = -wdd * py - wd * wd * px - 2.0 * wd * vy
    ry = wdd * px - wd * wd * py + 2.0 * wd * vx
    bias[0] += mass * (j0x * rx + j0y * ry)
    bias[1] += mass * (j1x * rx + j1y * ry)
    bias[2] += mass * (j2x * rx + j2y * ry)
    bias[3] += mass * (j3x * rx + j3y * ry)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def add_base_rotation_trig(
    p: np.ndarray,
    s1: float,
    c1: float,
    s12: float,
    c12: float,
    s4: float,
    c4: float,
    q3: float,
    qd: np.ndarray,
    pitch_rate: float,
    pitch_acc: float,
    bias: np.ndarray,
) -> None:
    """Add the rotating base's terms to ``bias`` (N m, N): for every body the frame's
    tangential, centripetal and Coriolis accelerations θ̈ k × p − θ̇² p + 2 θ̇ k × ṗ projected by
    m Jᵀ, and each body's rotary inertia I θ̈ on its angular Jacobian (docs/model.md eq. B3).
    ``pitch_rate`` θ̇ (rad/s), ``pitch_acc`` θ̈ (rad/s²); the CoMs as in
    :func:`mass_matrix_and_bias_trig`, measured from frame L's origin (joint 1)."""
    L1 = p[P_L1]
    L2 = p[P_L2]
    qd1, qd2, qd3, qd4 = qd[0], qd[1], qd[2], qd[3]
    wd = pitch_rate
    wdd = pitch_acc
    # body 1: p = d1 e1, J = [d1 n1, 0, 0, 0]
    d1 = p[P_COM1]
    j0x, j0y = -d1 * s1, d1 * c1
    _rotating_frame_body(
        bias, p[P_M1], d1 * c1, d1 * s1, j0x, j0y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        j0x * qd1, j0y * qd1, wd, wdd,
    )  # fmt: skip
    # bodies 2 and 3 and the pendulum sit at joint 2 + d e12 (+ the pendulum's arm)
    for body in range(3):
        if body == 0:
            d = p[P_COM2]
            mass = p[P_M2]
            slide = 0.0  # link 2 does not slide with q3
        elif body == 1:
            d = L2 + q3 - p[P_COM3TIP]
            mass = p[P_M3]
            slide = 1.0
        else:
            d = L2 + q3
            mass = p[P_MC]
            slide = 1.0
        j0x = -L1 * s1 - d * s12
        j0y = L1 * c1 + d * c12
        j1x = d * s12
        j1y = -d * c12
        j2x = slide * c12
        j2y = slide * s12
        px = L1 * c1 + d * c12
        py = L1 * s1 + d * s12
        j3x = 0.0
        j3y = 0.0
        if body == 2:
            lc = p[P_LC]
            j3x = lc * c4
            j3y = lc * s4
            px += lc * s4
            py -= lc * c4
        vx = j0x * qd1 + j1x * qd2 + j2x * qd3 + j3x * qd4
        vy = j0y * qd1 + j1y * qd2 + j2y * qd3 + j3y * qd4
        _rotating_frame_body(
            bias, mass, px, py, j0x, j0y, j1x, j1y, j2x, j2y, j3x, j3y, vx, vy, wd, wdd
        )
    # rotary inertias: every body's absolute angle gains θ, so I θ̈ on its angular Jacobian
    # (w1 = (1, 0, 0, 0), w2 = w3 = (1, −1, 0, 0), w4 = (0, 0, 0, 1))
    i1 = p[P_I1]
    i23 = p[P_I2] + p[P_I3]
    bias[0] += (i1 + i23) * wdd
    bias[1] -= i23 * wdd
    bias[3] += p[P_JC] * wdd


@njit(cache=True, fastmath=FASTMATH, inline="always", **IEEE_DIVISION)
def solve_spd4(M: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:
    """Solve M out = rhs for a symmetric positive definite 4×4 M (no allocation).

    By the square-root-free Cholesky factorisation M = L D Lᵀ (L unit lower triangular, D
    diagonal): four reciprocals and no square root, which shortens the chain of dependent
    divisions and roots that every evaluation of the model waits on.
    """
    # column 0
    d0 = M[0, 0]
    i0 = 1.0 / d0
    l10 = M[1, 0] * i0
    l20 = M[2, 0] * i0
    l30 = M[3, 0] * i0
    # column 1 (e_ij = l_ij d_j, the unscaled entries)
    d1 = M[1, 1] - l10 * M[1, 0]
    i1 = 1.0 / d1
    e21 = M[2, 1] - l20 * M[1, 0]
    e31 = M[3, 1] - l30 * M[1, 0]
    l21 = e21 * i1
    l31 = e31 * i1
    # column 2
    d2 = M[2, 2] - l20 * M[2, 0] - l21 * e21
    i2 = 1.0 / d2
    e32 = M[3, 2] - l30 * M[2, 0] - l31 * e21
    l32 = e32 * i2
    # column 3
    d3 = M[3, 3] - l30 * M[3, 0] - l31 * e31 - l32 * e32
    # L z = rhs, then Lᵀ out = D⁻¹ z
    z0 = rhs[0]
    z1 = rhs[1] - l10 * z0
    z2 = rhs[2] - l20 * z0 - l21 * z1
    z3 = rhs[3] - l30 * z0 - l31 * z1 - l32 * z2
    out[3] = z3 / d3
    out[2] = z2 * i2 - l32 * out[3]
    out[1] = z1 * i1 - l21 * out[2] - l31 * out[3]
    out[0] = z0 * i0 - l10 * out[1] - l20 * out[2] - l30 * out[3]
