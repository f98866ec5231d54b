"""Cylinder geometry, servo-valve orifice flows and chamber pressure dynamics.

Numba-compiled scalar functions reading the packed parameter vector of
:mod:`heave_gym.model.layout`. Pressures are absolute (Pa), flows m³/s, forces N.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heave_gym.model._jit import FASTMATH
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_COS0,
    C_DPN,
    C_FC,
    C_FV,
    C_LCLOSED,
    C_LEAK,
    C_PINA,
    C_PINB,
    C_QN,
    C_SIN0,
    C_STROKE,
    C_V0A,
    C_V0B,
    CYL_STRIDE,
    FRICTION_LUGRE,
    L_FS,
    L_SIGMA0,
    L_SIGMA1,
    L_VS,
    LUGRE_STRIDE,
    P_BETA,
    P_CYL,
    P_ES_C,
    P_ES_CP,
    P_ES_K,
    P_ES_KP,
    P_FRIC_MODEL,
    P_FRIC_V,
    P_LUGRE,
    P_PLAM,
    P_PS,
    P_PT,
    P_QHI,
    P_QLO,
    P_STRIBECK_EXP,
    P_SW_DAMPING,
    P_SW_FRICTION,
    P_SW_LEAKAGE,
    P_VNULL,
    V_BIAS,
    V_HYST,
    V_LEAK_CLOSE,
    V_LEAK_CONDUCTANCE,
    V_OVERLAP,
    V_THRESH,
    VNULL_STRIDE,
)

__all__ = [
    "bristle_rate",
    "bristle_relaxation_rate",
    "bristle_update",
    "chamber_rates",
    "cylinder_force",
    "cylinder_geometry",
    "cylinder_geometry_trig",
    "friction_force",
    "joint_stop_force",
    "lugre_force",
    "orifice",
    "pressure_force",
    "quasi_static_actuator",
    "steady_friction",
    "stribeck_curve",
    "valve_command",
    "valve_flows",
]


@njit(cache=True, fastmath=FASTMATH, inline="always")
def cylinder_geometry_trig(
    p: np.ndarray, joint: int, q: float, sin_q: float, cos_q: float
) -> tuple[float, float]:
    """:func:`cylinder_geometry` given sin q and cos q (the kernel shares them)."""
    base = P_CYL + joint * CYL_STRIDE
    if joint == 2:
        return q - p[base + C_LCLOSED], 1.0
    a = p[base + C_PINA]
    b = p[base + C_PINB]
    # θ = θ0 + q by the angle-addition formulas
    cos_theta = p[base + C_COS0] * cos_q - p[base + C_SIN0] * sin_q
    sin_theta = p[base + C_SIN0] * cos_q + p[base + C_COS0] * sin_q
    length = math.sqrt(a * a + b * b - 2.0 * a * b * cos_theta)
    return length - p[base + C_LCLOSED], a * b * sin_theta / length


@njit(cache=True, fastmath=FASTMATH, inline="always")
def cylinder_geometry(p: np.ndarray, joint: int, q: float) -> tuple[float, float]:
    """Cylinder extension x (m) and moment arm r = dx/dq (m/rad, or 1) of ``joint`` at ``q``.

    Revolute joints (0, 1): law of cosines between the two pins, l = √(a² + b² − 2ab cos θ),
    θ = θ0 + q, r = ab sin θ / l. Telescope (2): the cylinder acts along the joint, l = q.
    """
    return cylinder_geometry_trig(p, joint, q, math.sin(q), math.cos(q))


@njit(cache=True, fastmath=FASTMATH, inline="always")
def orifice(dp: float, dp_lam: float) -> float:
    """Signed square root of a pressure drop with a smooth laminar core (√Pa).

    f(Δp) = Δp / (Δp² + Δp_lam²)^¼ → sign(Δp) √|Δp| for |Δp| ≫ Δp_lam (turbulent orifice,
    eq. 17) and linear near zero, as real orifices are; it keeps ∂Q/∂p finite at Δp = 0.
    """
    return dp / math.sqrt(math.sqrt(dp * dp + dp_lam * dp_lam))


@njit(cache=True, fastmath=FASTMATH, inline="always")
def valve_flows(
    p: np.ndarray, joint: int, u: float, p_a: float, p_b: float
) -> tuple[float, float, float]:
    """Flows into chambers A and B and out of the supply port (m³/s) at spool position ``u``.

    A 4-way valve with symmetric lands (docs/model.md §3.2). Each metering edge passes eq. 17
    through its opening past the overlap d: P→A and B→T open by max(u − d, 0), A→T and P→B by
    max(−u − d, 0). Each land also leaks through the spool-sleeve clearance, laminar,
    G (Δp across the land), with G = G_L max(0, 1 − |u| / u_c) closing with spool travel.
    With d = G_L = 0 this is the critically centred valve: u ≥ 0: P→A and B→T only; u < 0:
    A→T and P→B only. ``u`` is clipped to the spool stroke [−1, 1].
    """
    base = P_CYL + joint * CYL_STRIDE
    null = P_VNULL + joint * VNULL_STRIDE
    gain = p[base + C_QN] / math.sqrt(p[base + C_DPN])
    ps = p[P_PS]
    pt = p[P_PT]
    lam = p[P_PLAM]
    overlap = p[null + V_OVERLAP]
    u = min(max(u, -1.0), 1.0)
    edge_pos = max(u - overlap, 0.0)  # P→A and B→T
    edge_neg = max(-u - overlap, 0.0)  # A→T and P→B
    # a closed edge passes nothing: skip its orifice
    q_pa = gain * edge_pos * orifice(ps - p_a, lam) if edge_pos > 0.0 else 0.0
    q_bt = gain * edge_pos * orifice(p_b - pt, lam) if edge_pos > 0.0 else 0.0
    q_at = gain * edge_neg * orifice(p_a - pt, lam) if edge_neg > 0.0 else 0.0
    q_pb = gain * edge_neg * orifice(ps - p_b, lam) if edge_neg > 0.0 else 0.0
    leak = p[P_SW_LEAKAGE] * p[null + V_LEAK_CONDUCTANCE]
    if leak > 0.0:
        leak *= max(0.0, 1.0 - abs(u) / p[null + V_LEAK_CLOSE])
        q_pa += leak * (ps - p_a)
        q_bt += leak * (p_b - pt)
        q_at += leak * (p_a - pt)
        q_pb += leak * (ps - p_b)
    return q_pa - q_at, q_pb - q_bt, q_pa + q_pb


@njit(cache=True, fastmath=FASTMATH, inline="always")
def valve_command(
    p: np.ndarray, joint: int, command: float, play: float, held: float
) -> tuple[float, float, float]:
    """The spool command after hysteresis, threshold and null bias (docs/model.md §3.2).

    ``play`` and ``held`` are the valve's memories (state columns ``S_VPLAY``, ``S_VHELD``).
    Hysteresis: a play (backlash) operator of width h, whose output stays put until the
    command moves h/2 beyond it, so a slow command sweep traces a loop h wide. Threshold: the
    spool holds its command until the play output has moved by t or more, then follows it.
    The bias b is added last. Returns (play, held, spool command); with h = t = b = 0 the
    command passes unchanged.
    """
    null = P_VNULL + joint * VNULL_STRIDE
    half_width = 0.5 * p[null + V_HYST]
    if command > play + half_width:
        play = command - half_width
    elif command < play - half_width:
        play = command + half_width
    if abs(play - held) >= p[null + V_THRESH]:
        held = play
    return play, held, held + p[null + V_BIAS]


@njit(cache=True, fastmath=FASTMATH, inline="always")
def spool_transition(omega: float, zeta: float, tau: float) -> tuple[float, float, float, float]:
    """The exact transition Φ(τ) = exp(A τ) of the spool law ü = ω² (u_cmd − u) − 2 ζ ω u̇
    (docs/model.md §3.3) over ``tau`` s for a held command: (u − u_cmd, u̇) at τ is Φ times
    (u − u_cmd, u̇) at 0. ``omega`` ω (rad/s), ``zeta`` ζ (−), any ζ > 0. Returns Φ11 (−),
    Φ12 (s), Φ21 (1/s) and Φ22 (−).

    With a = ζω and b² = ω² (1 − ζ²), exp(A τ) = e^{−aτ} (C I + S (A + a I)), C = cos bτ and
    S = sin(bτ)/b (cosh and sinh/|b| when overdamped, 1 and τ when critically damped)."""
    a = zeta * omega
    b2 = omega * omega * (1.0 - zeta * zeta)
    if b2 > 0.0:
        b = math.sqrt(b2)
        c = math.cos(b * tau)
        s = math.sin(b * tau) / b
    elif b2 < 0.0:
        b = math.sqrt(-b2)
        c = math.cosh(b * tau)
        s = math.sinh(b * tau) / b
    else:
        c = 1.0
        s = tau
    decay = math.exp(-a * tau)
    return decay * (c + a * s), decay * s, -decay * omega * omega * s, decay * (c - a * s)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def stribeck_curve(p: np.ndarray, joint: int, v: float) -> float:
    """g(v) = F_C + (F_S − F_C) exp(−|v/v_s|^δ) (N): the sliding friction magnitude of the
    LuGre law at steady piston velocity ``v`` (m/s) without its viscous part (docs/model.md §3.5).
    """
    lugre = P_LUGRE + joint * LUGRE_STRIDE
    f_c = p[P_CYL + joint * CYL_STRIDE + C_FC]
    ratio = abs(v) / p[lugre + L_VS]
    delta = p[P_STRIBECK_EXP]
    # δ = 2 (the nominal Gaussian curve) without a pow call
    shape = ratio * ratio if delta == 2.0 else ratio**delta
    if shape > 40.0:  # e^{−40} = 4e-18: the Stribeck term is below rounding, skip the exp
        return f_c
    return f_c + (p[lugre + L_FS] - f_c) * math.exp(-shape)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def bristle_rate(p: np.ndarray, joint: int, z: float, v: float) -> float:
    """LuGre bristle rate ż = v − σ0 |v| z / g(v) (m/s) at deflection ``z`` (m) and piston
    velocity ``v`` (m/s) (Canudas de Wit et al. 1995, docs/model.md §3.5)."""
    return v - bristle_relaxation_rate(p, joint, v) * z


@njit(cache=True, fastmath=FASTMATH, inline="always")
def friction_force(p: np.ndarray, joint: int, v: float, z: float) -> float:
    """Seal friction force (N) opposing piston velocity ``v`` (m/s), bristle deflection ``z`` (m).

    LuGre: F = σ0 z + σ1 ż + F_v v; the earlier law: F = F_C tanh(v / v_c) + F_v v
    (``friction.model``, docs/model.md §3.5). Zero when ``P_SW_FRICTION`` is off.
    """
    if p[P_FRIC_MODEL] == FRICTION_LUGRE:
        return lugre_force(p, joint, v, z, bristle_rate(p, joint, z, v))
    base = P_CYL + joint * CYL_STRIDE
    force = p[base + C_FC] * math.tanh(v / p[P_FRIC_V]) + p[base + C_FV] * v
    return p[P_SW_FRICTION] * force


@njit(cache=True, fastmath=FASTMATH, inline="always")
def lugre_force(p: np.ndarray, joint: int, v: float, z: float, zd: float) -> float:
    """LuGre friction σ0 z + σ1 ż + F_v v (N) for a given bristle rate ``zd`` (m/s); zero when
    ``P_SW_FRICTION`` is off."""
    lugre = P_LUGRE + joint * LUGRE_STRIDE
    viscous = p[P_CYL + joint * CYL_STRIDE + C_FV] * v
    force = p[lugre + L_SIGMA0] * z + p[lugre + L_SIGMA1] * zd + viscous
    return p[P_SW_FRICTION] * force


@njit(cache=True, fastmath=FASTMATH, inline="always")
def steady_friction(p: np.ndarray, joint: int, v: float, direction: float) -> float:
    """Steady-state LuGre friction (N) at piston velocity ``v`` (m/s) for a cylinder driven in
    ``direction`` (±1): direction · g(v) + F_v v, the kinematic tier's friction (docs/model.md §5).

    Zero for the tanh law (the kinematic tier had no friction before issue 11) or with
    ``P_SW_FRICTION`` off.
    """
    if p[P_FRIC_MODEL] != FRICTION_LUGRE:
        return 0.0
    viscous = p[P_CYL + joint * CYL_STRIDE + C_FV] * v
    return p[P_SW_FRICTION] * (direction * stribeck_curve(p, joint, v) + viscous)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def bristle_relaxation_rate(p: np.ndarray, joint: int, v: float) -> float:
    """a = σ0 |v| / g(v) (1/s): the rate at which sliding at ``v`` (m/s) relaxes the bristles,
    ż = v − a z (docs/model.md §6)."""
    sigma0 = p[P_LUGRE + joint * LUGRE_STRIDE + L_SIGMA0]
    return sigma0 * abs(v) / stribeck_curve(p, joint, v)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def bristle_update(z: float, dx: float, y: float, decay: float) -> float:
    """Bristle deflection (m) after an interval in which the piston moved ``dx`` m at a
    constant velocity, for ``y`` = a·τ (−, :func:`bristle_relaxation_rate` times the interval)
    and ``decay`` = e^{−y}.

    The exact solution of ż = v − a z for constant v and a: z e^{−y} + dx (1 − e^{−y}) / y.
    It relaxes z to its sliding value g(v)/σ0 however fast a is (no step-size limit from
    sliding), and in sticking (y → 0) it moves z with the piston, z + dx, so a held piston
    never drifts (docs/model.md §6).
    """
    if y < 1e-6:
        return z * decay + dx * (1.0 - 0.5 * y)  # (1 − e^{−y})/y to O(y²)
    return z * decay + dx * (1.0 - decay) / y


@njit(cache=True, fastmath=FASTMATH, inline="always")
def pressure_force(p: np.ndarray, joint: int, p_a: float, p_b: float) -> float:
    """p_A A_A − p_B A_B (N)."""
    base = P_CYL + joint * CYL_STRIDE
    return p_a * p[base + C_AA] - p_b * p[base + C_AB]


@njit(cache=True, fastmath=FASTMATH, inline="always")
def cylinder_force(
    p: np.ndarray, joint: int, x: float, xd: float, p_a: float, p_b: float, z: float
) -> float:
    """Net piston force (N): pressure force − friction (:func:`friction_force`, bristle
    deflection ``z`` in m).

    The mechanical limits are joint stops (:func:`joint_stop_force`), which the joints meet
    before a cylinder bottoms.
    """
    return pressure_force(p, joint, p_a, p_b) - friction_force(p, joint, xd, z)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def joint_stop_force(p: np.ndarray, joint: int, q: float, qd: float) -> float:
    """Generalized force of the mechanical stop at ``joint``'s limits (N m, or N).

    A spring-damper in joint space beyond each limit that only pushes the joint back.
    """
    if joint == 2:
        k = p[P_ES_KP]
        c = p[P_ES_CP] * p[P_SW_DAMPING]
    else:
        k = p[P_ES_K]
        c = p[P_ES_C] * p[P_SW_DAMPING]
    lower = p[P_QLO + joint]
    upper = p[P_QHI + joint]
    if q < lower:
        return max(0.0, k * (lower - q) - c * qd)
    if q > upper:
        return min(0.0, -k * (q - upper) - c * qd)
    return 0.0


@njit(cache=True, fastmath=FASTMATH, inline="always")
def chamber_rates(
    p: np.ndarray,
    joint: int,
    x: float,
    xd: float,
    q_a: float,
    q_b: float,
    p_a: float,
    p_b: float,
    p_relief: float,
) -> tuple[float, float]:
    """ṗ_A, ṗ_B (Pa/s) from flow continuity with bulk modulus β and piston leakage A→B.

    V_A = V_A0 + A_A x, V_B = V_B0 + A_B (s − x). An ideal relief valve holds each chamber at or
    below ``p_relief`` and an ideal anti-cavitation check valve at or above tank pressure: at a
    bound the rate that would cross it is set to zero.
    """
    base = P_CYL + joint * CYL_STRIDE
    beta = p[P_BETA]
    area_a = p[base + C_AA]
    area_b = p[base + C_AB]
    # Volumes never below the dead volumes, even when an end stop is slightly overrun.
    stroke = p[base + C_STROKE]
    xc = min(max(x, 0.0), stroke)
    vol_a = p[base + C_V0A] + area_a * xc
    vol_b = p[base + C_V0B] + area_b * (stroke - xc)
    leak = p[P_SW_LEAKAGE] * p[base + C_LEAK] * (p_a - p_b)
    dpa = beta / vol_a * (q_a - area_a * xd - leak)
    dpb = beta / vol_b * (q_b + area_b * xd + leak)
    pt = p[P_PT]
    if (p_a >= p_relief and dpa > 0.0) or (p_a <= pt and dpa < 0.0):
        dpa = 0.0
    if (p_b >= p_relief and dpb > 0.0) or (p_b <= pt and dpb < 0.0):
        dpb = 0.0
    return dpa, dpb


@njit(cache=True, fastmath=FASTMATH, inline="always")
def quasi_static_actuator(
    p: np.ndarray, joint: int, u: float, load: float
) -> tuple[float, float, float, float]:
    """Steady-state cylinder velocity (m/s), chamber pressures (Pa) and supply flow (m³/s).

    The paper's steady-state assumption (eq. 16–18) for a differential cylinder pushing
    ``load`` (N, the piston force needed): both lands carry the same flow ratio, so with
    α = A_B/A_A, u ≥ 0 gives p_B − p_T = α² (p_S − p_A), u < 0 gives p_S − p_B = α² (p_A − p_T);
    with the force balance p_A A_A − p_B A_B = load this fixes both pressures, and the velocity
    follows from eq. 17. A load the valve cannot hold (p_A clamped to [p_T, p_S]) stalls a
    cylinder driven against it; an overrunning load beyond that range is not balanced and the
    cylinder keeps the valve's quasi-static speed (loads of the nominal rig stay far inside).
    """
    base = P_CYL + joint * CYL_STRIDE
    area_a = p[base + C_AA]
    area_b = p[base + C_AB]
    gain = p[base + C_QN] / math.sqrt(p[base + C_DPN])
    ps = p[P_PS]
    pt = p[P_PT]
    lam = p[P_PLAM]
    alpha2 = (area_b / area_a) ** 2
    u = min(max(u, -1.0), 1.0)
    if u >= 0.0:
        p_a = (load + area_b * (pt + alpha2 * ps)) / (area_a + alpha2 * area_b)
        p_a = min(max(p_a, pt), ps)
        p_b = pt + alpha2 * (ps - p_a)
        flow = gain * u * orifice(ps - p_a, lam)
        return flow / area_a, p_a, p_b, flow
    p_a = (load + area_b * (ps + alpha2 * pt)) / (area_a + alpha2 * area_b)
    p_a = min(max(p_a, pt), ps)
    p_b = ps - alpha2 * (p_a - pt)
    flow_a = gain * u * orifice(p_a - pt, lam)
    return flow_a / area_a, p_a, p_b, -flow_a * area_b / area_a
