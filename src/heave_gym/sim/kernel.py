"""The one physics implementation: a compiled, fixed-step kernel advancing N rigs by one period.

:func:`advance` integrates every row of ``state`` over one control period with ``n_sub``
classical Runge–Kutta (RK4) sub-steps of ``dt`` seconds. The command is held over the period;
the inner control layers a mode needs (redundancy resolution, valve feed-forward + PID) are
evaluated once per sub-step, at the physics rate, and held over it (zero-order hold).

Model tiers
-----------
``TIER_HYDRAULIC``
    4-DOF multibody crane + pendulum, spool dynamics, chamber pressures with bulk modulus,
    leakage, seal friction (LuGre with stick-slip and the Stribeck effect, or the earlier tanh
    law), ideal relief and anti-cavitation valves, cylinder end stops.
``TIER_KINEMATIC``
    The paper's steady-state actuator assumption: each joint velocity follows the valve's
    quasi-static velocity (eq. 16–18 against the static load) through a first-order lag; no
    pressure dynamics (the static load includes the steady-state seal friction); the pendulum
    driven by eq. 24 from the crane's prescribed motion.

Command modes
-------------
``MODE_VALVE``: spool commands (−). ``MODE_JOINT_VELOCITY``: joint velocity references (rad/s,
m/s). ``MODE_TOOLPOINT_VELOCITY``: tool-point velocity (m/s, frame L) in columns 0–1.

Per-step diagnostics (``diag`` columns)
---------------------------------------
``D_STOP`` fraction of sub-steps with a cylinder on an end stop (or a joint at its limit in
the kinematic tier), ``D_RELIEF`` fraction with a chamber at relief pressure, ``D_SATURATION``
fraction with a saturated spool command, ``D_SUPPLY_ENERGY`` hydraulic energy drawn from the
supply (J), ``D_NONFINITE`` 1 when the row's state became non-finite (the row is then frozen at
its last finite state so the caller can report it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.core.errors import TypingError
from numba.extending import overload

from heave_gym.control.servo import G_PF, resolve_redundancy_trig, servo_opening
from heave_gym.model._jit import FASTMATH, IEEE_DIVISION, NO_REFCOUNT, flush_tiny
from heave_gym.model.hydraulics import (
    bristle_rate,
    bristle_relaxation_rate,
    bristle_update,
    chamber_rates,
    cylinder_force,
    cylinder_geometry,
    cylinder_geometry_trig,
    joint_stop_force,
    lugre_force,
    pressure_force,
    quasi_static_actuator,
    spool_transition,
    steady_friction,
    valve_command,
    valve_flows,
)
from heave_gym.model.kinematics import jacobian_trig, jdot_qdot_trig
from heave_gym.model.layout import (
    C_FV,
    CYL_STRIDE,
    FRICTION_LUGRE,
    L_SIGMA1,
    LUGRE_STRIDE,
    N_INTEGRATED,
    N_STATE,
    P_BC,
    P_COM1,
    P_COM2,
    P_COM3TIP,
    P_CYL,
    P_FRIC_MODEL,
    P_G,
    P_JC,
    P_KIN_LAG,
    P_L1,
    P_L2,
    P_LC,
    P_LUGRE,
    P_M1,
    P_M2,
    P_M3,
    P_MC,
    P_PRELIEF,
    P_PS,
    P_PT,
    P_QHI,
    P_QLO,
    P_SW_DAMPING,
    P_SW_FRICTION,
    P_SW_SENSING,
    P_VEL_CUTOFF,
    P_WV,
    P_ZV,
    S_MEMORY_END,
    S_PA,
    S_PB,
    S_QD,
    S_U,
    S_UD,
    S_VHELD,
    S_VPLAY,
    S_Z,
)
from heave_gym.model.multibody import (
    BASE_HEAVE_ACC,
    BASE_PITCH,
    BASE_PITCH_ACC,
    BASE_PITCH_RATE,
    BASE_SURGE_ACC,
    N_BASE,
    add_base_rotation_trig,
    add_field_x_trig,
    base_field,
    mass_matrix_and_bias_trig,
    solve_spd4,
)
from heave_gym.model.sensors import (
    delayed_command,
    drive_latencies,
    inner_measure,
    sense_push,
    velocity_filter_gain,
)

TIER_HYDRAULIC = 0
TIER_KINEMATIC = 1
MODE_VALVE = 0
MODE_JOINT_VELOCITY = 1
MODE_TOOLPOINT_VELOCITY = 2

D_STOP = 0
D_RELIEF = 1
D_SATURATION = 2
D_SUPPLY_ENERGY = 3
D_NONFINITE = 4
N_DIAG = 5

__all__ = [
    "D_NONFINITE",
    "D_RELIEF",
    "D_SATURATION",
    "D_STOP",
    "D_SUPPLY_ENERGY",
    "MODE_JOINT_VELOCITY",
    "MODE_TOOLPOINT_VELOCITY",
    "MODE_VALVE",
    "N_DIAG",
    "TIER_HYDRAULIC",
    "TIER_KINEMATIC",
    "advance",
    "advance_parallel",
    "gravity_load",
    "joint_rates_exceed",
    "rates",
    "split_seal_damping",
]


@njit(cache=True, fastmath=FASTMATH, inline="always")
def gravity_load_trig(
    p: np.ndarray, c1: float, s12: float, c12: float, q3: float, g_eff: float
) -> tuple[float, float, float]:
    """:func:`gravity_load` given cos q1 and sin/cos of q1 − q2."""
    L1 = p[P_L1]
    L2 = p[P_L2]
    m2, m3, mc = p[P_M2], p[P_M3], p[P_MC]
    outer = m2 * p[P_COM2] + m3 * (L2 + q3 - p[P_COM3TIP]) + mc * (L2 + q3)
    g1 = p[P_M1] * p[P_COM1] * c1 + (m2 + m3 + mc) * L1 * c1 + outer * c12
    return g1 * g_eff, -outer * c12 * g_eff, (m3 + mc) * s12 * g_eff


@njit(cache=True, fastmath=FASTMATH, inline="always")
def base_load_trig(
    p: np.ndarray, s1: float, c1: float, s12: float, c12: float, q3: float, fx: float, fy: float
) -> tuple[float, float, float]:
    """Static generalized forces on joints 1–3 (N m, N m, N) of the base's effective gravity
    (fx, fy) in frame L (docs/model.md eq. B2): :func:`gravity_load_trig` for fy plus the
    surge/pitch part Σ m_i ∂x_i/∂q fx (exactly the former when fx = 0)."""
    g1, g2, g3 = gravity_load_trig(p, c1, s12, c12, q3, fy)
    if fx == 0.0:
        return g1, g2, g3
    m2, m3, mc = p[P_M2], p[P_M3], p[P_MC]
    outer = m2 * p[P_COM2] + m3 * (p[P_L2] + q3 - p[P_COM3TIP]) + mc * (p[P_L2] + q3)
    x1 = -(p[P_M1] * p[P_COM1] + (m2 + m3 + mc) * p[P_L1]) * s1 - outer * s12
    return g1 + x1 * fx, g2 + outer * s12 * fx, g3 + (m3 + mc) * c12 * fx


@njit(cache=True, fastmath=FASTMATH)
def gravity_load(p: np.ndarray, q1: float, q2: float, q3: float, g_eff: float) -> tuple:
    """Static generalized gravity forces G_j g_eff on joints 1–3 (N m, N m, N).

    Includes the hanging payload, whose weight acts at the tool point.
    """
    return gravity_load_trig(p, math.cos(q1), math.sin(q1 - q2), math.cos(q1 - q2), q3, g_eff)


N_TRIG = 6
"""Entries of a state's angle table: sin q1, cos q1, sin q2, cos q2, sin q4, cos q4."""
SERIES_ANGLE = 0.03
"""rad: the largest angle step an RK4 stage takes by the series of :func:`_rotate`
(its first omitted terms, d⁹/9! and d¹⁰/10!, are 2e-19 there); larger ones call sin and cos."""


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _angles(x: np.ndarray, trig: np.ndarray) -> None:
    """sin and cos of the angles q1, q2, q4 of state ``x`` into ``trig`` (:data:`N_TRIG`)."""
    # the angles read once, before any store to ``trig``: each sin and cos of one value
    # then compile to one sincos call (glibc's gives the bits of sin and of cos)
    q1, q2, q4 = x[0], x[1], x[3]
    s1, c1 = math.sin(q1), math.cos(q1)
    s2, c2 = math.sin(q2), math.cos(q2)
    s4, c4 = math.sin(q4), math.cos(q4)
    trig[0], trig[1], trig[2], trig[3], trig[4], trig[5] = s1, c1, s2, c2, s4, c4


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _turn(s0: float, c0: float, sin_d: float, cos_d: float) -> tuple[float, float]:
    """(sin, cos) of a0 + d from s0 = sin a0, c0 = cos a0 and sin d, cos d (the angle-addition
    formulas): how the kernel advances an angle or a phasor without calling sin and cos."""
    return s0 * cos_d + c0 * sin_d, c0 * cos_d - s0 * sin_d


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _rotate(s0: float, c0: float, a0: float, a: float) -> tuple[float, float]:
    """(sin a, cos a) from s0 = sin a0 and c0 = cos a0 by the angle-addition formulas, for the
    small step d = a − a0 of an RK4 stage: sin d and cos d from their Taylor series, exact to
    rounding for |d| ≤ :data:`SERIES_ANGLE` (beyond it, sin and cos of ``a``)."""
    d = a - a0
    if abs(d) > SERIES_ANGLE:
        return math.sin(a), math.cos(a)
    d2 = d * d
    sin_d = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)))
    cos_d = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)))
    return _turn(s0, c0, sin_d, cos_d)


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # called, not inlined: see _row_kernel
def _stage_angles(x: np.ndarray, trig0: np.ndarray, xs: np.ndarray, trig: np.ndarray) -> None:
    """:func:`_angles` of an RK4 stage state ``xs`` from those of the sub-step's start ``x``
    (``trig0``) by :func:`_rotate`: six sin/cos calls per stage become a few multiplications,
    which is 9 of the 12 per sub-step."""
    trig[0], trig[1] = _rotate(trig0[0], trig0[1], x[0], xs[0])
    trig[2], trig[3] = _rotate(trig0[2], trig0[3], x[1], xs[1])
    trig[4], trig[5] = _rotate(trig0[4], trig0[5], x[3], xs[3])


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _hinge_damping(p: np.ndarray, x: np.ndarray) -> float:
    """The hinge's damping torque (N m): b_C times the payload's rate relative to the link it
    hangs from, q̇4 − (q̇1 − q̇2) (q1 − q2 is the telescope's angle; docs/model.md §4.2), one
    definition for both tiers."""
    return p[P_SW_DAMPING] * p[P_BC] * (x[S_QD + 3] - x[S_QD] + x[S_QD + 1])


# Not inlined into _advance_row by numba (inline="always" copies its IR into each of RK4's four
# stages): a call passes each array as seven words and spills the caller's registers, a few %
# of a control step, but the inlined copies made the first compile of a fresh install take
# about four times as long (docs/speed.md, "Cold start"). The larger per-sub-step pieces are
# called too (see _row_kernel).
@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT, **IEEE_DIVISION)
def _hydraulic_rates(
    p: np.ndarray,
    x: np.ndarray,
    cmd: np.ndarray,
    base: np.ndarray,
    dx: np.ndarray,
    M: np.ndarray,
    rhs: np.ndarray,
    acc: np.ndarray,
    split_bristles: bool,
    relax: np.ndarray,
    trig: np.ndarray,
    split_c: float,
) -> float:
    """Fill ``dx`` with the full model's state rates; return the supply power (W). ``trig``
    holds the state's :func:`_angles`. ``split_c`` (N s/m) is the part of the telescope's
    linear seal damping left out of the rates, which the kernel advances exactly instead
    (:func:`split_seal_damping`; 0 leaves the rates whole).

    ``base`` is the base motion (``N_BASE`` entries, :mod:`heave_gym.model.multibody`:
    ẍ_O, z̈_O, θ, θ̇, θ̈; docs/model.md §4.4).

    With ``split_bristles`` (LuGre only) the bristle columns receive the piston velocities
    instead of ż: the kernel's RK4 then integrates the piston displacement, from which
    :func:`~heave_gym.model.hydraulics.bristle_update` advances z exactly (docs/model.md §6).
    The bristles' relaxation rates at this state go into ``relax`` (1/s): the kernel keeps
    those of the sub-step's first stage, which the exact update uses over the whole sub-step,
    and passes a scratch for the other stages (no flag argument: numba compiled a literal
    True and a literal False apart, docs/speed.md "Cold start").
    """
    g_eff = p[P_G] + base[BASE_HEAVE_ACC]
    fx, fy = base_field(g_eff, base[BASE_SURGE_ACC], base[BASE_PITCH])
    # three sin/cos pairs serve the multibody terms and the cylinder geometry
    s1, c1, s2, c2, s4, c4 = trig[0], trig[1], trig[2], trig[3], trig[4], trig[5]
    s12 = s1 * c2 - c1 * s2
    c12 = c1 * c2 + s1 * s2
    mass_matrix_and_bias_trig(p, s1, c1, s12, c12, s4, c4, x[2], x[S_QD : S_QD + 4], fy, M, rhs)
    if fx != 0.0:
        add_field_x_trig(p, s1, c1, s12, c12, c4, x[2], fx, rhs)
    if base[BASE_PITCH_RATE] != 0.0 or base[BASE_PITCH_ACC] != 0.0:
        add_base_rotation_trig(
            p, s1, c1, s12, c12, s4, c4, x[2], x[S_QD : S_QD + 4], base[BASE_PITCH_RATE],
            base[BASE_PITCH_ACC], rhs,
        )  # fmt: skip
    wv = p[P_WV]
    zv = p[P_ZV]
    power = 0.0
    # the three pistons' geometry, velocities and bristle relaxation rates first, side by
    # side: each is a long dependent chain (square root, divisions, exp) that the CPU can
    # then overlap with the others'
    pos0, arm0 = cylinder_geometry_trig(p, 0, x[0], s1, c1)
    pos1, arm1 = cylinder_geometry_trig(p, 1, x[1], s2, c2)
    pos2, arm2 = cylinder_geometry(p, 2, x[2])
    vel0 = arm0 * x[S_QD]
    vel1 = arm1 * x[S_QD + 1]
    vel2 = arm2 * x[S_QD + 2]
    rate0 = rate1 = rate2 = 0.0
    if split_bristles:
        rate0 = bristle_relaxation_rate(p, 0, vel0)
        rate1 = bristle_relaxation_rate(p, 1, vel1)
        rate2 = bristle_relaxation_rate(p, 2, vel2)
    for j in range(3):
        if j == 0:
            pos, arm, vel, rate = pos0, arm0, vel0, rate0
        elif j == 1:
            pos, arm, vel, rate = pos1, arm1, vel1, rate1
        else:
            pos, arm, vel, rate = pos2, arm2, vel2, rate2
        p_a = x[S_PA + j]
        p_b = x[S_PB + j]
        q_a, q_b, q_s = valve_flows(p, j, x[S_U + j], p_a, p_b)
        z = x[S_Z + j]
        if split_bristles:
            # ż at the stage's own velocity
            relax[j] = rate
            zd = vel - rate * z
            force = pressure_force(p, j, p_a, p_b) - lugre_force(p, j, vel, z, zd)
            dx[S_Z + j] = vel
        else:
            force = cylinder_force(p, j, pos, vel, p_a, p_b, z)
            if p[P_FRIC_MODEL] == FRICTION_LUGRE:
                dx[S_Z + j] = bristle_rate(p, j, z, vel)
            else:
                dx[S_Z + j] = 0.0  # the tanh law has no bristles
        if j == 2:
            force += split_c * vel  # that part of the friction is the exact step's
        stop = joint_stop_force(p, j, x[j], x[S_QD + j])
        rhs[j] = force * arm + stop - rhs[j]
        dpa, dpb = chamber_rates(p, j, pos, vel, q_a, q_b, p_a, p_b, p[P_PRELIEF])
        dx[S_PA + j] = dpa
        dx[S_PB + j] = dpb
        power += p[P_PS] * q_s
        ud = x[S_UD + j]
        dx[S_U + j] = ud
        dx[S_UD + j] = wv * wv * (cmd[j] - x[S_U + j]) - 2.0 * zv * wv * ud
    # the hinge's reaction acts on the link the payload hangs from (docs/model.md §4.2)
    hinge = _hinge_damping(p, x)
    rhs[0] += hinge
    rhs[1] -= hinge
    rhs[3] = -hinge - rhs[3]
    solve_spd4(M, rhs, acc)
    for k in range(4):
        dx[k] = x[S_QD + k]
        dx[S_QD + k] = acc[k]
    return power


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _kinematic_actuators(
    p: np.ndarray, x: np.ndarray, base: np.ndarray, s1: float, c1: float, s2: float, c2: float,
    targets: np.ndarray, aux: np.ndarray,
) -> float:  # fmt: skip
    """Quasi-static joint-velocity targets (3) and pressures ``aux`` (p_A then p_B) of the
    kinematic tier for the base motion ``base``; returns the supply power (W). The static load
    is the base's uniform effective gravity (eq. B2); like the crane's own accelerations, the
    base's rotational accelerations are left out of it (quasi-static)."""
    s12 = s1 * c2 - c1 * s2
    c12 = c1 * c2 + s1 * s2
    fx, fy = base_field(p[P_G] + base[BASE_HEAVE_ACC], base[BASE_SURGE_ACC], base[BASE_PITCH])
    loads = base_load_trig(p, s1, c1, s12, c12, x[2], fx, fy)
    power = 0.0
    for j in range(3):
        if j == 0:
            _, arm = cylinder_geometry_trig(p, 0, x[0], s1, c1)
        elif j == 1:
            _, arm = cylinder_geometry_trig(p, 1, x[1], s2, c2)
        else:
            arm = 1.0
        u = x[S_U + j]
        # seal friction at the joint's present velocity, against the valve's driving direction
        friction = steady_friction(p, j, arm * x[S_QD + j], 1.0 if u >= 0.0 else -1.0)
        vel, p_a, p_b, flow = quasi_static_actuator(p, j, u, loads[j] / arm + friction)
        aux[j] = p_a
        aux[3 + j] = p_b
        power += p[P_PS] * flow
        target = vel / arm
        # joint limits are hard in this tier: the valve cannot drive past them
        if (x[j] <= p[P_QLO + j] and target < 0.0) or (x[j] >= p[P_QHI + j] and target > 0.0):
            target = 0.0
        targets[j] = target
    return power


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # not inlined: see _hydraulic_rates
def _kinematic_rates(
    p: np.ndarray,
    x: np.ndarray,
    cmd: np.ndarray,
    base: np.ndarray,
    dx: np.ndarray,
    aux: np.ndarray,
    known_power: float,
    trig: np.ndarray,
) -> float:
    """Fill ``dx`` with the kinematic tier's rates and ``aux`` with its quasi-static pressures
    (p_A then p_B, 6 entries); return the supply power (W). ``trig`` holds the state's
    :func:`_angles`.

    A finite ``known_power`` says that :func:`_kinematic_actuators` has already been evaluated
    at this state and base motion ``base`` (``N_BASE`` entries): its joint-velocity targets are
    in ``dx[S_PA : S_PA + 3]``, its pressures in ``aux``, and ``known_power`` is its supply
    power."""
    g_eff = p[P_G] + base[BASE_HEAVE_ACC]
    fx, fy = base_field(g_eff, base[BASE_SURGE_ACC], base[BASE_PITCH])
    s1, c1, s2, c2, s4, c4 = trig[0], trig[1], trig[2], trig[3], trig[4], trig[5]
    s12 = s1 * c2 - c1 * s2
    c12 = c1 * c2 + s1 * s2
    targets = dx[S_PA : S_PA + 3]  # scratch: the pressure rates are zero in this tier
    if math.isfinite(known_power):
        power = known_power
    else:
        power = _kinematic_actuators(p, x, base, s1, c1, s2, c2, targets, aux)
    wv = p[P_WV]
    zv = p[P_ZV]
    lag = p[P_KIN_LAG]
    for j in range(3):
        dx[j] = x[S_QD + j]
        dx[S_QD + j] = (targets[j] - x[S_QD + j]) / lag
        ud = x[S_UD + j]
        dx[S_U + j] = ud
        dx[S_UD + j] = wv * wv * (cmd[j] - x[S_U + j]) - 2.0 * zv * wv * ud
    for j in range(6):
        dx[S_PA + j] = 0.0
    for j in range(3):
        dx[S_Z + j] = 0.0  # no bristle dynamics in the quasi-static tier
    # eq. 24 driven by the crane's tool-point acceleration ẍ_P = J q̈ + J̇ q̇ (frame L) and the
    # base's effective gravity (fx, fy); on a rotating base eq. B4 adds the frame's terms
    L1 = p[P_L1]
    L2 = p[P_L2]
    j11, j12, j13, j21, j22, j23 = jacobian_trig(s1, c1, s12, c12, x[2], L1, L2)
    b1, b2 = jdot_qdot_trig(s1, c1, s12, c12, x[2], x[S_QD], x[S_QD + 1], x[S_QD + 2], L1, L2)
    a1 = j11 * dx[S_QD] + j12 * dx[S_QD + 1] + j13 * dx[S_QD + 2] + b1
    a2 = j21 * dx[S_QD] + j22 * dx[S_QD + 1] + j23 * dx[S_QD + 2] + b2
    mc = p[P_MC]
    lc = p[P_LC]
    jp = p[P_JC] + mc * lc * lc
    dx[3] = x[S_QD + 3]
    dx[S_QD + 3] = (
        -(
            _hinge_damping(p, x)  # no reaction: the kinematic tier prescribes the crane
            + mc * (fy + a2) * lc * s4
            + mc * (a1 + fx) * lc * c4
        )
        / jp
    )
    wd = base[BASE_PITCH_RATE]
    wdd = base[BASE_PITCH_ACC]
    if wd != 0.0 or wdd != 0.0:
        # eq. B4: the payload CoM C = P + L_C (sin q4, −cos q4) in the rotating frame
        reach = L2 + x[2]
        cx = L1 * c1 + reach * c12 + lc * s4
        cy = L1 * s1 + reach * s12 - lc * c4
        vx = j11 * x[S_QD] + j12 * x[S_QD + 1] + j13 * x[S_QD + 2] + lc * c4 * x[S_QD + 3]
        vy = j21 * x[S_QD] + j22 * x[S_QD + 1] + j23 * x[S_QD + 2] + lc * s4 * x[S_QD + 3]
        rx = -wdd * cy - wd * wd * cx - 2.0 * wd * vy
        ry = wdd * cx - wd * wd * cy + 2.0 * wd * vx
        dx[S_QD + 3] -= (mc * lc * (rx * c4 + ry * s4) + p[P_JC] * wdd) / jp
    return power


def rates(
    p: np.ndarray,
    x: np.ndarray,
    cmd: np.ndarray,
    zdd: float,
    tier: int,
    dx: np.ndarray,
    surge_acc: float = 0.0,
    pitch: float = 0.0,
    pitch_rate: float = 0.0,
    pitch_acc: float = 0.0,
    split_c: float = 0.0,
) -> float:
    """State rates ``dx`` of one rig for spool commands ``cmd`` (3) and heave acceleration
    ``zdd`` (m/s²); returns the supply power (W). A surging and pitching base adds
    ``surge_acc`` ẍ_O (m/s²), ``pitch`` θ (rad), ``pitch_rate`` θ̇ (rad/s) and ``pitch_acc``
    θ̈ (rad/s², docs/model.md §4.4). ``split_c`` (N s/m) leaves that part of the telescope's
    linear seal damping out (:func:`split_seal_damping`: the rates the kernel's RK4 sees).
    Allocates scratch space: for tests, reference solvers and the stiffness screen, not for
    the hot loop. The valve memories' rates are zero (they change between sub-steps,
    :func:`_apply_valve_memory`).

    Called from Python, it calls the kernel's compiled rate function of ``tier`` alone, with
    the kernel's argument types: a fresh install compiles that function once for both (the
    screen at ``gym.make``, then the first step) and never the other tier's."""
    base = np.empty(N_BASE)
    base[BASE_SURGE_ACC] = surge_acc
    base[BASE_HEAVE_ACC] = zdd
    base[BASE_PITCH] = pitch
    base[BASE_PITCH_RATE] = pitch_rate
    base[BASE_PITCH_ACC] = pitch_acc
    dx[S_VPLAY:S_MEMORY_END] = 0.0
    trig = np.empty(N_TRIG)
    _angles(x, trig)
    if tier == TIER_HYDRAULIC:
        M = np.zeros((4, 4))
        rhs = np.zeros(4)
        acc = np.zeros(4)
        relax = np.zeros(3)  # unused: the plain ODE, ż from the LuGre law itself
        return float(
            _hydraulic_rates(p, x, cmd, base, dx, M, rhs, acc, False, relax, trig, float(split_c))
        )
    aux = np.zeros(6)
    return float(_kinematic_rates(p, x, cmd, base, dx, aux, math.nan, trig))


@njit(cache=True)
def joint_rates_exceed(state: np.ndarray, bound: np.ndarray) -> bool:
    """True if any row's |q̇_j| (j = 1..3) of ``state`` (N, N_STATE) exceeds ``bound`` (N, 3).

    A NaN compares False: non-finite rows are reported through ``D_NONFINITE``. Compiled
    because the simulator checks every control step (0.3 µs against numpy's 3 µs).
    """
    for i in range(state.shape[0]):
        for j in range(3):
            if abs(state[i, S_QD + j]) > bound[i, j]:
                return True
    return False


SPLIT_DAMPING_RATE = 1.5
"""h c / (m_3 + m_C) (−) beyond which the kernel splits the telescope's linear seal damping
c = σ1 + F_v off its RK4 (:func:`split_seal_damping`). On the light telescope this damping is
the rig's fastest mode, λ ≈ −c (M⁻¹)_33 (real; (M⁻¹)_33 ≈ 1.7/(m_3 + m_C)), at RK4's limit
h|λ| = 2.785 for c ≈ 1.6 (m_3 + m_C)/h; what RK4 keeps of it stays at h|λ| ≈ 2.5. Below the
rate nothing is split: the nominal rig at 600 Hz (1.0) and at 500 Hz (1.2), and every draw of
the default randomisation at 600 Hz (at most 1.48), are integrated by RK4 alone, as before."""


@njit(cache=True, fastmath=FASTMATH, inline="always")
def split_seal_damping(p: np.ndarray, dt: float) -> float:
    """The part of the telescope's linear seal damping (N s/m) that the kernel advances by its
    exact flow instead of RK4, for the physics step ``dt`` (s): the excess of c = σ1 + F_v
    (F_v for the tanh law; 0 with friction off) over SPLIT_DAMPING_RATE (m_3 + m_C)/h.

    Over a sub-step of h it takes a half-step of M v̇ = −c_s e_3 e_3ᵀ v before the RK4 step and
    one after (Strang splitting, docs/model.md §6): exp(A τ) of that rank-one A is exact, so
    any c_s is stable, and what RK4 carries keeps h|λ| ≈ 2.5, inside its limit. Rigs at or
    below the rate (the nominal one) are integrated exactly as before (0 returned)."""
    c = p[P_CYL + 2 * CYL_STRIDE + C_FV]
    if p[P_FRIC_MODEL] == FRICTION_LUGRE:
        c += p[P_LUGRE + 2 * LUGRE_STRIDE + L_SIGMA1]
    c *= p[P_SW_FRICTION]
    cap = SPLIT_DAMPING_RATE * (p[P_M3] + p[P_MC]) / dt
    return max(0.0, c - cap)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _damping_step(x: np.ndarray, column: np.ndarray, split_c: float, tau: float) -> None:
    """Advance the joint rates of ``x`` by ``tau`` s of M v̇ = −c_s e_3 e_3ᵀ v exactly, for
    ``column`` = M⁻¹ e_3 (the telescope's column of the inverse mass matrix) and c_s =
    ``split_c`` (N s/m): v + column (v_3 / column_3) (e^{−c_s column_3 τ} − 1)."""
    m33 = column[2]
    factor = x[S_QD + 2] / m33 * (math.exp(-split_c * m33 * tau) - 1.0)
    for k in range(4):
        x[S_QD + k] += column[k] * factor


# Not inlined: only rigs beyond SPLIT_DAMPING_RATE call it, and the mass matrix it builds would
# otherwise enlarge every rig's sub-step loop.
@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)
def _split_start(
    p: np.ndarray,
    x: np.ndarray,
    trig0: np.ndarray,
    M: np.ndarray,
    rhs: np.ndarray,
    unit: np.ndarray,
    column: np.ndarray,
    split_c: float,
    tau: float,
) -> None:
    """The split damping's first half-step at a sub-step's start: ``column`` = M⁻¹ e_3 at the
    state ``x`` (its angles' sines and cosines in ``trig0``; ``M``, ``rhs`` and ``unit``
    scratch), then :func:`_damping_step` over ``tau`` s."""
    s12 = trig0[0] * trig0[3] - trig0[1] * trig0[2]
    c12 = trig0[1] * trig0[3] + trig0[0] * trig0[2]
    mass_matrix_and_bias_trig(
        p, trig0[0], trig0[1], s12, c12, trig0[4], trig0[5], x[2], x[S_QD : S_QD + 4], p[P_G],
        M, rhs,
    )  # fmt: skip
    for k in range(4):
        unit[k] = 1.0 if k == 2 else 0.0
    solve_spd4(M, unit, column)
    _damping_step(x, column, split_c, tau)


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)
def _base_motion(
    amp: np.ndarray,
    omega: np.ndarray,
    phase: np.ndarray,
    surge_pitch: np.ndarray,
    t0: float,
    half: float,
    out: np.ndarray,
    work: np.ndarray,
) -> None:
    """The base motion (row m of ``out``: ẍ_O, z̈_O, θ, θ̇, θ̈, docs/model.md §4.4) at
    t0 + m·half for m = 0..len(out)−1, by rotating each component's phasor instead of calling
    sin at every sub-step. Heave z = Σ amp sin(ω t + phase); surge and pitch share the
    frequencies ω: ``surge_pitch`` rows are the surge amplitudes (m) and phases (rad), then the
    pitch amplitudes (rad) and phases (rad). ``work`` holds :func:`base_motion_work` floats.

    The heave's phasors turn all components at once per row, in one loop over the components
    (a sea state has 64), into a table of every row's sines; each row's heave acceleration then
    sums its components in component order (IEEE arithmetic, :mod:`heave_gym.model._jit`),
    four rows side by side so that their sums' additions overlap."""
    n = amp.shape[0]
    rows = out.shape[0]
    if work.shape[0] < base_motion_work(rows, n):
        raise ValueError("_base_motion: work must hold base_motion_work(len(out), K) floats")
    s = work[0:n]  # sin and cos of each component's phase at the current row
    c = work[n : 2 * n]
    sd = work[2 * n : 3 * n]  # and of the phase's turn over half a sub-step
    cd = work[3 * n : 4 * n]
    coef = work[4 * n : 5 * n]  # −a ω²: z̈ = Σ coef sin(ω t + φ)
    table = work[5 * n : 5 * n + rows * n]  # row m's sines at m * n .. m * n + n − 1
    for k in range(n):
        w = omega[k]
        turn = w * half
        angle = w * t0 + phase[k]
        # each angle's sin and cos from one sincos call (locals, not the arrays, between them)
        sin_turn, cos_turn = math.sin(turn), math.cos(turn)
        sin_angle, cos_angle = math.sin(angle), math.cos(angle)
        sd[k], cd[k], s[k], c[k] = sin_turn, cos_turn, sin_angle, cos_angle
        coef[k] = -amp[k] * w * w
    for m in range(rows):
        for k in range(n):
            table[m * n + k] = s[k]
            s[k], c[k] = _turn(s[k], c[k], sd[k], cd[k])
    m = 0
    while m < rows:
        if m + 4 <= rows:
            acc0 = acc1 = acc2 = acc3 = 0.0
            for k in range(n):
                acc0 += coef[k] * table[m * n + k]
                acc1 += coef[k] * table[(m + 1) * n + k]
                acc2 += coef[k] * table[(m + 2) * n + k]
                acc3 += coef[k] * table[(m + 3) * n + k]
            out[m, BASE_HEAVE_ACC] = acc0
            out[m + 1, BASE_HEAVE_ACC] = acc1
            out[m + 2, BASE_HEAVE_ACC] = acc2
            out[m + 3, BASE_HEAVE_ACC] = acc3
            m += 4
        else:
            acc0 = 0.0
            for k in range(n):
                acc0 += coef[k] * table[m * n + k]
            out[m, BASE_HEAVE_ACC] = acc0
            m += 1
    for m in range(rows):
        for col in range(N_BASE):
            if col != BASE_HEAVE_ACC:
                out[m, col] = 0.0
    for k in range(n):
        w = omega[k]
        sd_k = sd[k]
        cd_k = cd[k]
        a = surge_pitch[0, k]
        if a != 0.0:
            angle = w * t0 + surge_pitch[1, k]
            sin_k, cos_k = math.sin(angle), math.cos(angle)
            surge_coef = -a * w * w
            for m in range(rows):
                out[m, BASE_SURGE_ACC] += surge_coef * sin_k
                sin_k, cos_k = _turn(sin_k, cos_k, sd_k, cd_k)
        a = surge_pitch[2, k]
        if a != 0.0:
            angle = w * t0 + surge_pitch[3, k]
            sin_k, cos_k = math.sin(angle), math.cos(angle)
            for m in range(rows):
                out[m, BASE_PITCH] += a * sin_k
                out[m, BASE_PITCH_RATE] += a * w * cos_k
                out[m, BASE_PITCH_ACC] -= a * w * w * sin_k
                sin_k, cos_k = _turn(sin_k, cos_k, sd_k, cd_k)


@njit(cache=True, inline="always")
def base_motion_work(rows: int, n_components: int) -> int:
    """Floats of :func:`_base_motion`'s work space for ``rows`` instants (a control period of
    n sub-steps has 2 n + 1) and ``n_components`` frequencies."""
    return (5 + rows) * n_components


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # called, not inlined: see _row_kernel
def _substep_command(
    p: np.ndarray,
    nominal: np.ndarray,
    gains: np.ndarray,
    x: np.ndarray,
    command: np.ndarray,
    mode: int,
    servo_state: np.ndarray,
    dt: float,
    pinv: np.ndarray,
    qd_ref: np.ndarray,
    cmd: np.ndarray,
    sense: np.ndarray,
    meas: np.ndarray,
    filter_gain: float,
    key: np.uint64,
    counter: np.int64,
    noise_on: bool,
    meas_trig: np.ndarray,
    latencies: tuple,
) -> bool:
    """Spool commands ``cmd`` the valves receive at this sub-step; True if the drive's command
    was saturated.

    The inner layers use the nominal parameters ``nominal`` (what a controller knows) and what
    the drive measures, ``meas`` (12 scratch: q1..q3, their rates, p_A, p_B): with the sensing
    switch on, the delayed, quantised signals of :func:`heave_gym.model.sensors.inner_measure`,
    and the command reaches the valves after the network delay; with it off, the true state,
    undelayed.
    ``latencies`` are the rig's ``sensors.drive_latencies``, split once per control period.
    """
    sensing = p[P_SW_SENSING] != 0.0
    if sensing:
        sense_push(sense, x)
    saturated = False
    # the rod-side pressures only feed the pressure feedback: read them when it is on
    read_pb = gains[G_PF] != 0.0 or gains[G_PF + 1] != 0.0 or gains[G_PF + 2] != 0.0
    if mode == MODE_VALVE:
        for j in range(3):
            u = command[j]
            if u >= 1.0 or u <= -1.0:
                saturated = True
            cmd[j] = min(max(u, -1.0), 1.0)
    else:
        if sensing:
            inner_measure(
                p, sense, dt, latencies, filter_gain, key, counter, noise_on, meas, read_pb
            )
        else:
            for j in range(3):
                meas[j] = x[j]
                meas[3 + j] = x[S_QD + j]
                meas[6 + j] = x[S_PA + j]
                meas[9 + j] = x[S_PB + j]
        # one sin/cos pair per measured angle serves the Jacobian and the cylinder geometry;
        # ``meas_trig`` keeps each angle with its pair, reused while the encoder's count holds
        for j in range(2):
            held = meas_trig[3 * j]  # NaN at a period's start: no match
            if meas[j] != held or math.copysign(1.0, meas[j]) != math.copysign(1.0, held):
                meas_trig[3 * j] = meas[j]
                meas_trig[3 * j + 1] = math.sin(meas[j])
                meas_trig[3 * j + 2] = math.cos(meas[j])
        s1, c1 = meas_trig[1], meas_trig[2]
        s2, c2 = meas_trig[4], meas_trig[5]
        if mode == MODE_TOOLPOINT_VELOCITY:
            resolve_redundancy_trig(
                nominal, gains, meas, s1, c1, s2, c2, command[0], command[1], pinv, qd_ref
            )
        else:
            for j in range(3):
                qd_ref[j] = command[j]
        for j in range(3):
            if j == 0:
                _, arm = cylinder_geometry_trig(nominal, 0, meas[0], s1, c1)
            elif j == 1:
                _, arm = cylinder_geometry_trig(nominal, 1, meas[1], s2, c2)
            else:
                arm = 1.0  # the telescope's cylinder acts along the joint
            u = servo_opening(
                nominal, gains, j, arm * qd_ref[j], arm * meas[3 + j], meas[6 + j], servo_state,
                dt, meas[9 + j],
            )  # fmt: skip
            if u >= 1.0 or u <= -1.0:
                saturated = True
            cmd[j] = u
    if sensing:
        delayed_command(sense, latencies, cmd)
    return saturated


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _apply_valve_memory(p: np.ndarray, x: np.ndarray, cmd: np.ndarray) -> None:
    """Pass the sub-step's spool commands ``cmd`` through each valve's hysteresis, threshold and
    null bias (:func:`heave_gym.model.hydraulics.valve_command`), updating the memories in
    ``x`` (both tiers: the command path is the same)."""
    for j in range(3):
        play, held, u = valve_command(p, j, cmd[j], x[S_VPLAY + j], x[S_VHELD + j])
        x[S_VPLAY + j] = play
        x[S_VHELD + j] = held
        cmd[j] = u


@njit(cache=True, fastmath=FASTMATH, inline="always", **NO_REFCOUNT)
def _project(p: np.ndarray, x: np.ndarray, tier: int, aux: np.ndarray) -> tuple:
    """Enforce hard bounds after a sub-step; return (end-stop contact, relief reached).

    Spools stay within their stroke; pressures within [tank, relief] (ideal valves); in the
    kinematic tier the joints stop at their limits and pressures take their quasi-static value.
    """
    for j in range(3):
        u = x[S_U + j]
        if u > 1.0:
            x[S_U + j] = 1.0
            x[S_UD + j] = min(x[S_UD + j], 0.0)
        elif u < -1.0:
            x[S_U + j] = -1.0
            x[S_UD + j] = max(x[S_UD + j], 0.0)
    contact = False
    relief = False
    if tier == TIER_KINEMATIC:
        for j in range(3):
            if x[j] <= p[P_QLO + j]:
                x[j] = p[P_QLO + j]
                x[S_QD + j] = max(x[S_QD + j], 0.0)
                contact = True
            elif x[j] >= p[P_QHI + j]:
                x[j] = p[P_QHI + j]
                x[S_QD + j] = min(x[S_QD + j], 0.0)
                contact = True
            x[S_PA + j] = aux[j]
            x[S_PB + j] = aux[3 + j]
        return contact, relief
    pt = p[P_PT]
    pr = p[P_PRELIEF]
    for j in range(3):
        for col in (S_PA + j, S_PB + j):
            if x[col] >= pr:
                x[col] = pr
                relief = True
            elif x[col] < pt:
                x[col] = pt
        if x[j] < p[P_QLO + j] or x[j] > p[P_QHI + j]:
            contact = True
    return contact, relief


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # called, not inlined: see _row_kernel
def _bristle_stage(
    x: np.ndarray, k: np.ndarray, tau: float, relax: np.ndarray, decay: np.ndarray, xs: np.ndarray
) -> None:
    """Bristle deflections of an RK4 stage state ``xs`` at ``tau`` s into the sub-step: the
    exact update from the sub-step's start ``x`` for the stage's piston velocities ``k`` (the
    bristle columns of a split-bristle rate), with the relaxation rates ``relax`` (1/s) of the
    sub-step's start and their decay factors ``decay`` = e^{−relax·tau} (docs/model.md §6),
    not the explicit x + τ k."""
    for j in range(3):
        xs[S_Z + j] = bristle_update(x[S_Z + j], tau * k[S_Z + j], relax[j] * tau, decay[j])


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # called, not inlined: see _row_kernel
def _spool_solution(
    x: np.ndarray, cmd: np.ndarray, phi: tuple[float, float, float, float], out: np.ndarray
) -> None:
    """The spools' exact positions then rates (6, into ``out``) after the transition ``phi``
    (:func:`~heave_gym.model.hydraulics.spool_transition`) from the state ``x`` under the
    held commands ``cmd``."""
    f11, f12, f21, f22 = phi
    for j in range(3):
        e = x[S_U + j] - cmd[j]
        v = x[S_UD + j]
        out[j] = cmd[j] + f11 * e + f12 * v
        out[3 + j] = f21 * e + f22 * v


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)  # called, not inlined: see _row_kernel
def _set_spools(x: np.ndarray, spools: np.ndarray) -> None:
    """Write the spools' positions then rates ``spools`` (6) into the state ``x``."""
    for j in range(3):
        x[S_U + j] = spools[j]
        x[S_UD + j] = spools[3 + j]


@njit(cache=True, inline="always")
def scratch_size(n_sub: int, n_components: int) -> int:
    """Floats of one rig's scratch space for :func:`_advance_row` over ``n_sub`` sub-steps,
    for a base motion of ``n_components`` frequencies."""
    base = 6 * N_STATE + 16 + 4 + 4 + 6 + 6 + 3 + 3 + 12 + 6 + (2 * n_sub + 4) * N_BASE + 12 + 12
    base += 4 + 4  # the split damping's unit vector and column of M⁻¹
    return base + 2 * N_TRIG + base_motion_work(2 * n_sub + 1, n_components)


def _row_kernel(tier: int):  # type: ignore[no-untyped-def]
    """:func:`_advance_row` compiled for the one tier ``tier`` (``TIER_*``).

    ``tier`` is a constant of the compiled function (a closure variable, which numba's cache
    keys on): numba drops the other tier's branches before typing them, so a fresh install's
    first process compiles only the tier it steps (docs/speed.md, "Cold start").

    The per-sub-step command (:func:`_substep_command`), the stage angles, the spools' exact
    solution and the bristle stage are called, not inlined at numba's IR level: inlined, the one
    large function's first compile took 15 s of CPU, called 10 s with theirs; LLVM still
    inlines the small ones where it pays (``kernel_ab.py envs``: no slower step)."""

    # IEEE_DIVISION: the divisions keep their IEEE semantics (model/_jit.py)
    @njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT, **IEEE_DIVISION)
    def _advance_row(
        x: np.ndarray,
        servo_state: np.ndarray,
        p: np.ndarray,
        nominal: np.ndarray,
        gains: np.ndarray,
        heave_amp: np.ndarray,
        heave_omega: np.ndarray,
        heave_phase: np.ndarray,
        surge_pitch: np.ndarray,
        command: np.ndarray,
        mode: int,
        t0: float,
        dt: float,
        n_sub: int,
        diag: np.ndarray,
        sense: np.ndarray,
        key: np.uint64,
        noise_on: bool,
        scratch: np.ndarray,
    ) -> None:
        """Advance one rig by ``n_sub`` RK4 sub-steps (see :func:`advance`), with ``scratch``
        (:func:`scratch_size` floats, contents irrelevant) for its work arrays: the caller
        allocates once, and this function, which allocates nothing, skips reference counting."""
        k1 = scratch[0:N_STATE]
        k2 = scratch[N_STATE : 2 * N_STATE]
        k3 = scratch[2 * N_STATE : 3 * N_STATE]
        k4 = scratch[3 * N_STATE : 4 * N_STATE]
        xs = scratch[4 * N_STATE : 5 * N_STATE]
        backup = scratch[5 * N_STATE : 6 * N_STATE]
        at = 6 * N_STATE
        M = scratch[at : at + 16].reshape((4, 4))
        rhs = scratch[at + 16 : at + 20]
        acc = scratch[at + 20 : at + 24]
        aux = scratch[at + 24 : at + 30]
        pinv = scratch[at + 30 : at + 36].reshape((3, 2))
        qd_ref = scratch[at + 36 : at + 39]
        cmd = scratch[at + 39 : at + 42]
        meas = scratch[at + 42 : at + 54]
        meas_trig = scratch[at + 54 : at + 60]  # the measured q1, q2, each with its sin and cos
        at += 60
        n_motion = 2 * n_sub + 1
        # the base motion every half sub-step
        motion = scratch[at : at + n_motion * N_BASE].reshape((n_motion, N_BASE))
        at += n_motion * N_BASE
        # the sub-step's start, middle and end rows, copied out of ``motion``
        z0 = scratch[at : at + N_BASE]
        zm = scratch[at + N_BASE : at + 2 * N_BASE]
        z1 = scratch[at + 2 * N_BASE : at + 3 * N_BASE]
        at += 3 * N_BASE
        relax = scratch[at : at + 3]  # bristle relaxation rates of the sub-step (1/s)
        decay_half = scratch[at + 3 : at + 6]  # their e^{−a h/2}
        decay_full = scratch[at + 6 : at + 9]  # and e^{−a h}
        stage_relax = scratch[at + 9 : at + 12]  # the later stages' rates, not used
        at += 12
        spool_mid = scratch[at : at + 6]  # the spools' exact u then u̇ at the sub-step's middle
        spool_end = scratch[at + 6 : at + 12]  # and at its end
        at += 12
        trig0 = scratch[at : at + N_TRIG]  # the angles' sin and cos at the sub-step's start
        trig = scratch[at + N_TRIG : at + 2 * N_TRIG]  # and at an RK4 stage
        at += 2 * N_TRIG
        unit = scratch[at : at + 4]  # e_3, then M⁻¹ e_3: the split damping's
        column = scratch[at + 4 : at + 8]
        at += 8
        motion_work = scratch[at : at + base_motion_work(n_motion, heave_amp.shape[0])]
        at += base_motion_work(n_motion, heave_amp.shape[0])
        if at != scratch.shape[0]:  # the layout above and scratch_size must agree
            raise ValueError("_advance_row: scratch must hold scratch_size(n_sub, K) floats")
        filter_gain = velocity_filter_gain(p[P_VEL_CUTOFF], dt)
        latencies = drive_latencies(p, dt)
        first_step = np.int64(t0 / dt + 0.5)  # the physics-step index: the noise counter
        half = 0.5 * dt
        lugre = tier == TIER_HYDRAULIC and p[P_FRIC_MODEL] == FRICTION_LUGRE
        split_c = split_seal_damping(p, dt) if tier == TIER_HYDRAULIC else 0.0
        # the spools' law is linear with the command held over a sub-step: their exact transitions
        # over h/2 and h (docs/model.md §6) replace RK4, on which the 40 Hz spools would bind the
        # kinematic tier's rate
        mid = spool_transition(p[P_WV], p[P_ZV], half)
        end = spool_transition(p[P_WV], p[P_ZV], dt)
        for c in range(diag.shape[0]):
            diag[c] = 0.0
        meas_trig[0] = meas_trig[3] = math.nan
        _base_motion(
            heave_amp, heave_omega, heave_phase, surge_pitch, t0, half, motion, motion_work
        )
        n_contact = 0
        n_relief = 0
        n_saturated = 0
        energy = 0.0
        end_power = math.nan  # kinematic tier: supply power at the end of the last sub-step
        for sub in range(n_sub):
            for c in range(N_STATE):
                backup[c] = x[c]
            if _substep_command(
                p, nominal, gains, x, command, mode, servo_state, dt, pinv, qd_ref, cmd, sense,
                meas, filter_gain, key, first_step + sub, noise_on, meas_trig, latencies,
            ):  # fmt: skip
                n_saturated += 1
            _apply_valve_memory(p, x, cmd)
            _spool_solution(x, cmd, mid, spool_mid)
            _spool_solution(x, cmd, end, spool_end)
            for c in range(N_BASE):  # the base motion at the sub-step's start, middle and end
                z0[c] = motion[2 * sub, c]
                zm[c] = motion[2 * sub + 1, c]
                z1[c] = motion[2 * sub + 2, c]
            _angles(x, trig0)
            if split_c > 0.0:
                # Strang splitting: half the exact damping step, RK4, the other half (the column
                # of M⁻¹ at the sub-step's start serves both)
                _split_start(p, x, trig0, M, rhs, unit, column, split_c, half)
            if tier == TIER_HYDRAULIC:
                e1 = _hydraulic_rates(p, x, cmd, z0, k1, M, rhs, acc, lugre, relax, trig0, split_c)
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + half * k1[c]
                _set_spools(xs, spool_mid)
                if lugre:
                    # one relaxation rate per sub-step, from its start (set by the first stage)
                    for j in range(3):
                        decay_half[j] = math.exp(-relax[j] * half)
                        decay_full[j] = decay_half[j] * decay_half[j]
                    _bristle_stage(x, k1, half, relax, decay_half, xs)
                _stage_angles(x, trig0, xs, trig)
                e2 = _hydraulic_rates(
                    p, xs, cmd, zm, k2, M, rhs, acc, lugre, stage_relax, trig, split_c
                )
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + half * k2[c]
                _set_spools(xs, spool_mid)
                if lugre:
                    _bristle_stage(x, k2, half, relax, decay_half, xs)
                _stage_angles(x, trig0, xs, trig)
                e3 = _hydraulic_rates(
                    p, xs, cmd, zm, k3, M, rhs, acc, lugre, stage_relax, trig, split_c
                )
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + dt * k3[c]
                _set_spools(xs, spool_end)
                if lugre:
                    _bristle_stage(x, k3, dt, relax, decay_full, xs)
                _stage_angles(x, trig0, xs, trig)
                e4 = _hydraulic_rates(
                    p, xs, cmd, z1, k4, M, rhs, acc, lugre, stage_relax, trig, split_c
                )
            else:
                e1 = _kinematic_rates(p, x, cmd, z0, k1, aux, end_power, trig0)
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + half * k1[c]
                _set_spools(xs, spool_mid)
                _stage_angles(x, trig0, xs, trig)
                e2 = _kinematic_rates(p, xs, cmd, zm, k2, aux, math.nan, trig)
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + half * k2[c]
                _set_spools(xs, spool_mid)
                _stage_angles(x, trig0, xs, trig)
                e3 = _kinematic_rates(p, xs, cmd, zm, k3, aux, math.nan, trig)
                for c in range(N_INTEGRATED):
                    xs[c] = x[c] + dt * k3[c]
                _set_spools(xs, spool_end)
                _stage_angles(x, trig0, xs, trig)
                e4 = _kinematic_rates(p, xs, cmd, z1, k4, aux, math.nan, trig)
            for c in range(N_INTEGRATED):
                x[c] += dt / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
            _set_spools(x, spool_end)
            if split_c > 0.0:
                _damping_step(x, column, split_c, half)
            energy += dt / 6.0 * (e1 + 2.0 * e2 + 2.0 * e3 + e4)
            if lugre:
                # the bristle columns integrated the piston displacement Δx: advance z exactly,
                # relaxing at the sub-step's mean velocity Δx/h (the start's would misplace the
                # presliding path by 2 % at 1 kHz, tests/test_friction.py)
                for j in range(3):
                    z = backup[S_Z + j]
                    moved = x[S_Z + j] - z
                    y = bristle_relaxation_rate(p, j, moved / dt) * dt
                    x[S_Z + j] = bristle_update(z, moved, y, math.exp(-y))
            if tier == TIER_KINEMATIC:
                # quasi-static pressures belong to the state at the end of the sub-step; the
                # targets go where the next sub-step's first stage keeps them (its k1), which
                # reuses them instead of evaluating the friction's 3 exp again at the same state
                end_power = _kinematic_actuators(
                    p, x, z1, math.sin(x[0]), math.cos(x[0]), math.sin(x[1]), math.cos(x[1]),
                    k1[S_PA : S_PA + 3], aux,
                )  # fmt: skip
            for c in range(N_INTEGRATED):
                x[c] = flush_tiny(x[c])
            contact, relief = _project(p, x, tier, aux)
            if contact:
                # a joint clamped to its limit changed the state: evaluate afresh (clipping a
                # spool to ±1 changes nothing the actuators read: they clip it and take its sign)
                end_power = math.nan
            n_contact += contact
            n_relief += relief
            finite = True
            for c in range(N_STATE):
                if not math.isfinite(x[c]):
                    finite = False
            if not finite:
                for c in range(N_STATE):
                    x[c] = backup[c]
                diag[D_NONFINITE] = 1.0
                break
        diag[D_STOP] = n_contact / n_sub
        diag[D_RELIEF] = n_relief / n_sub
        diag[D_SATURATION] = n_saturated / n_sub
        diag[D_SUPPLY_ENERGY] = energy

    return _advance_row


_advance_row_hydraulic = _row_kernel(TIER_HYDRAULIC)
_advance_row_kinematic = _row_kernel(TIER_KINEMATIC)


@njit(cache=True, inline="always")
def _advance_row(
    x: np.ndarray,
    servo_state: np.ndarray,
    p: np.ndarray,
    nominal: np.ndarray,
    gains: np.ndarray,
    heave_amp: np.ndarray,
    heave_omega: np.ndarray,
    heave_phase: np.ndarray,
    surge_pitch: np.ndarray,
    command: np.ndarray,
    mode: int,
    tier: int,
    t0: float,
    dt: float,
    n_sub: int,
    diag: np.ndarray,
    sense: np.ndarray,
    key: np.uint64,
    noise_on: bool,
    scratch: np.ndarray,
) -> None:
    """Advance one rig by ``n_sub`` RK4 sub-steps of the tier ``tier``, known only when it
    runs (:func:`advance`, :func:`advance_parallel`): both tiers' kernels are compiled."""
    if tier == TIER_HYDRAULIC:
        _advance_row_hydraulic(
            x, servo_state, p, nominal, gains, heave_amp, heave_omega, heave_phase, surge_pitch,
            command, mode, t0, dt, n_sub, diag, sense, key, noise_on, scratch,
        )  # fmt: skip
    else:
        _advance_row_kinematic(
            x, servo_state, p, nominal, gains, heave_amp, heave_omega, heave_phase, surge_pitch,
            command, mode, t0, dt, n_sub, diag, sense, key, noise_on, scratch,
        )  # fmt: skip


def advance_tier(
    state: np.ndarray,
    servo_state: np.ndarray,
    plant: np.ndarray,
    nominal: np.ndarray,
    gains: np.ndarray,
    heave_amp: np.ndarray,
    heave_omega: np.ndarray,
    heave_phase: np.ndarray,
    surge_pitch: np.ndarray,
    command: np.ndarray,
    mode: int,
    tier: int,
    t0: np.ndarray,
    dt: float,
    n_sub: int,
    diag: np.ndarray,
    sense: np.ndarray,
    keys: np.ndarray,
    noise_on: bool,
    scratch: np.ndarray,
) -> None:
    """:func:`advance` for compiled callers that know the tier when they are compiled: a
    literal ``tier`` (numba's ``types.IntegerLiteral``, e.g. an argument of a signature given
    as ``types.literal(TIER_HYDRAULIC)``) calls that tier's kernel alone, so that only it is
    compiled (``envs._compiled.env_step_entry``). From Python it is :func:`advance`."""
    advance(
        state, servo_state, plant, nominal, gains, heave_amp, heave_omega, heave_phase,
        surge_pitch, command, mode, tier, t0, dt, n_sub, diag, sense, keys, noise_on, scratch,
    )  # fmt: skip


@overload(advance_tier, jit_options={"fastmath": FASTMATH, **NO_REFCOUNT})
def _advance_tier_overload(
    state, servo_state, plant, nominal, gains, heave_amp, heave_omega, heave_phase,
    surge_pitch, command, mode, tier, t0, dt, n_sub, diag, sense, keys, noise_on, scratch,
):  # type: ignore[no-untyped-def]  # fmt: skip
    if not isinstance(tier, types.IntegerLiteral):
        raise TypingError(f"advance_tier: tier is {tier}, expected a literal TIER_* constant")
    if tier.literal_value not in (TIER_HYDRAULIC, TIER_KINEMATIC):
        raise TypingError(f"advance_tier: tier = {tier.literal_value}, expected a TIER_* value")
    row = _advance_row_hydraulic if tier.literal_value == TIER_HYDRAULIC else _advance_row_kinematic

    def impl(
        state, servo_state, plant, nominal, gains, heave_amp, heave_omega, heave_phase,
        surge_pitch, command, mode, tier, t0, dt, n_sub, diag, sense, keys, noise_on, scratch,
    ):  # type: ignore[no-untyped-def]  # fmt: skip
        for i in range(state.shape[0]):
            row(
                state[i], servo_state[i], plant[i], nominal, gains, heave_amp[i],
                heave_omega[i], heave_phase[i], surge_pitch[i], command[i], mode, t0[i], dt,
                n_sub, diag[i], sense[i], keys[i], noise_on, scratch,
            )  # fmt: skip

    return impl


_ADVANCE_DOC = """Advance every rig by ``n_sub`` RK4 sub-steps of ``dt`` seconds, in place.

    Parameters
    ----------
    state : (N, N_STATE) float64
        Rig states (layout in :mod:`heave_gym.model.layout`); updated in place.
    servo_state : (N, 6) float64
        PID integrals and previous errors of the inner velocity loops; updated in place.
    plant : (N, n_params) float64
        The true parameters of each rig (possibly randomised).
    nominal : (n_params,) float64
        The nominal parameters the inner control layers use.
    gains : (n_gains,) float64
        Servo gains, :func:`heave_gym.control.servo.pack_servo`.
    heave_amp, heave_omega, heave_phase : (N, K) float64
        Each rig's heave z(t) = Σ a sin(ω t + φ) (m, rad/s, rad).
    surge_pitch : (N, 4, K) float64
        Each rig's surge x(t) = Σ a_x sin(ω t + φ_x) and pitch θ(t) = Σ a_θ sin(ω t + φ_θ) on
        the heave's frequencies ω: rows a_x (m), φ_x (rad), a_θ (rad), φ_θ (rad); all zero is
        the paper's pure heave (docs/model.md §4.4).
    command : (N, 3) float64
        Held command, in the units of ``mode``.
    mode, tier : int
        ``MODE_*`` and ``TIER_*`` constants.
    t0 : (N,) float64
        Each rig's time at the start of the period (s).
    dt : float
        Physics step (s).
    n_sub : int
        Sub-steps per call.
    diag : (N, N_DIAG) float64
        Per-period diagnostics, overwritten.
    sense : (N, N_SENSE) float64
        Each rig's sensing buffer (:mod:`heave_gym.model.sensors`: the ring of delayed
        signals and the drive's rate filter), filled by ``sense_reset``; updated in place.
    keys : (N,) uint64
        Each rig's noise key (the drive's pressure-transmitter noise).
    noise_on : bool
        False: the drive's pressures carry no noise (they are still delayed and quantised).
    """


@njit(cache=True, fastmath=FASTMATH, **NO_REFCOUNT)
def advance(
    state: np.ndarray,
    servo_state: np.ndarray,
    plant: np.ndarray,
    nominal: np.ndarray,
    gains: np.ndarray,
    heave_amp: np.ndarray,
    heave_omega: np.ndarray,
    heave_phase: np.ndarray,
    surge_pitch: np.ndarray,
    command: np.ndarray,
    mode: int,
    tier: int,
    t0: np.ndarray,
    dt: float,
    n_sub: int,
    diag: np.ndarray,
    sense: np.ndarray,
    keys: np.ndarray,
    noise_on: bool,
    scratch: np.ndarray,
) -> None:
    for i in range(state.shape[0]):
        _advance_row(
            state[i], servo_state[i], plant[i], nominal, gains, heave_amp[i], heave_omega[i],
            heave_phase[i], surge_pitch[i], command[i], mode, tier, t0[i], dt, n_sub, diag[i],
            sense[i], keys[i], noise_on, scratch,
        )  # fmt: skip


PARALLEL_BLOCKS = 16
"""Blocks of rows the threaded drivers (:func:`advance_parallel`, ``envs._compiled.
env_step_blocks``) hand to the threads (a constant: asking numba for its thread count inside
a compiled function would keep it out of the cache)."""


@njit(cache=True, inline="always")
def block_rows(block: int, n: int) -> tuple[int, int]:
    """Rows ``lo .. hi − 1`` of block ``block`` when the threaded drivers split ``n`` rows into
    ``min(PARALLEL_BLOCKS, n)`` blocks."""
    n_blocks = min(PARALLEL_BLOCKS, n)
    return block * n // n_blocks, (block + 1) * n // n_blocks


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def advance_parallel(
    state: np.ndarray,
    servo_state: np.ndarray,
    plant: np.ndarray,
    nominal: np.ndarray,
    gains: np.ndarray,
    heave_amp: np.ndarray,
    heave_omega: np.ndarray,
    heave_phase: np.ndarray,
    surge_pitch: np.ndarray,
    command: np.ndarray,
    mode: int,
    tier: int,
    t0: np.ndarray,
    dt: float,
    n_sub: int,
    diag: np.ndarray,
    sense: np.ndarray,
    keys: np.ndarray,
    noise_on: bool,
) -> None:
    # Rows are independent, and with IEEE arithmetic (model/_jit.py) the threads give the
    # serial driver's bits. They share PARALLEL_BLOCKS blocks of rows, one scratch per block.
    size = scratch_size(n_sub, heave_amp.shape[1])
    n = state.shape[0]
    for b in prange(min(PARALLEL_BLOCKS, n)):
        scratch = np.empty(size)
        lo, hi = block_rows(b, n)
        for i in range(lo, hi):
            _advance_row(
                state[i], servo_state[i], plant[i], nominal, gains, heave_amp[i],
                heave_omega[i], heave_phase[i], surge_pitch[i], command[i], mode, tier, t0[i],
                dt, n_sub, diag[i], sense[i], keys[i], noise_on, scratch,
            )  # fmt: skip


advance.__doc__ = (
    _ADVANCE_DOC.rstrip()
    + """
    scratch : (scratch_size(n_sub, K),) float64
        Work space, contents irrelevant (:func:`scratch_size`), which the rows use in turn:
        this driver allocates nothing, so it runs without reference counting.
    """
)
advance_parallel.__doc__ = _ADVANCE_DOC.replace(
    "Advance every", "Threaded :func:`advance`: advance every", 1
)
