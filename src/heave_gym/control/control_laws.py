"""The analytic controller's top layers: tool-point tracking and the pendulum LQR.

These sit above the compiled servo layers (:mod:`heave_gym.control.servo`) and run at the control
rate on measured quantities. The env's ``residual`` action mode adds an agent's action to the
command of :class:`ToolPointLaw`, and :class:`heave_gym.controllers.AnalyticController` is built
from the same object, so there is one implementation of each layer.

Pendulum LQR (eq. 27–32). Linearised about q4 = 0, with state x = (q4, q̇4) and input the
horizontal tool-point acceleration i = ẍ_P1,

    ẋ = A x + B i,   A = [[0, 1], [−m_C g L_C / J_P, −b / J_P]],   B = [0, −m_C L_C / J_P]ᵀ,

the gain K minimises J = ∫ (xᵀ Q x + R i²) dt, and i_ss = −K x is integrated into the
horizontal velocity command: ẋ_cmd,1 += ∫ i_ss dt (eq. 32).

Two additions beyond the paper, each set in ``analytic.yaml`` and switched off by ``null``:
a first-order low-pass (``lqr.filter_hz``) on the measured angle and rate, without which the
LQR closes a loop through the hinge coupling and the crane's oil-spring modes (the boom's
≈ 7 Hz, docs/model.md §3.2), and a leak
(``lqr.washout_time``, v̇ = i_ss − v/τ) of the integral, which otherwise holds any offset v/K_p
and integrates the IMU's angle bias.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import control
import numpy as np

from heave_gym.model.kinematics import tool_point_velocity_batch
from heave_gym.params import AnalyticParams, RigParams

__all__ = [
    "LQRDesign",
    "ToolPointColumns",
    "ToolPointLaw",
    "pendulum_lqr",
    "pendulum_state_space",
]


@dataclass(frozen=True)
class LQRDesign:
    """Result of :func:`pendulum_lqr`.

    Attributes
    ----------
    K : (1, 2) ndarray
        State feedback gain, i_ss = −K x, units (m/s² per rad, m/s² per rad/s).
    S : (2, 2) ndarray
        Solution of the algebraic Riccati equation.
    E : (2,) ndarray
        Closed-loop eigenvalues of A − B K (1/s).
    A, B, Q, R : ndarray
        The design's model and weights.
    """

    K: np.ndarray
    S: np.ndarray
    E: np.ndarray
    A: np.ndarray
    B: np.ndarray
    Q: np.ndarray
    R: np.ndarray


def pendulum_state_space(rig: RigParams) -> tuple[np.ndarray, np.ndarray]:
    """A (2×2) and B (2×1) of the linearised pendulum, eq. 29–30."""
    pend = rig.pendulum
    jp = pend.hinge_inertia
    A = np.array([[0.0, 1.0], [-pend.mass * rig.gravity * pend.length / jp, -pend.damping / jp]])
    B = np.array([[0.0], [-pend.mass * pend.length / jp]])
    return A, B


def pendulum_lqr(rig: RigParams, analytic: AnalyticParams) -> LQRDesign:
    """LQR gain for the pendulum with Bryson's-rule weights.

    Q = diag(1/q4_max², 1/q̇4_max²), R = 1/a_max², from ``analytic.lqr``; K from
    :func:`control.lqr`.
    """
    A, B = pendulum_state_space(rig)
    weights = analytic.lqr
    Q = np.diag([1.0 / weights.angle_max**2, 1.0 / weights.rate_max**2])
    R = np.array([[1.0 / weights.accel_max**2]])
    K, S, E = control.lqr(A, B, Q, R)
    return LQRDesign(
        K=np.asarray(K, dtype=np.float64),
        S=np.asarray(S, dtype=np.float64),
        E=np.asarray(E),
        A=A,
        B=B,
        Q=Q,
        R=R,
    )


@dataclass(frozen=True)
class ToolPointColumns:
    """Where the tool-point law's inputs sit in a row of (decoded) observation values: the
    first column of q1..q3, of their rates, of the tool point (x, y), of the reference and its
    rate, and the columns of the payload angle and rate."""

    q: int
    qd: int
    tool_point: int
    reference: int
    reference_rate: int
    q4: int
    q4d: int

    @classmethod
    def from_index(cls, index: Callable[[str], int]) -> ToolPointColumns:
        """From an observation layout's ``index(name)`` (the env's observation names)."""
        return cls(
            q=index("q1"),
            qd=index("q1_rate"),
            tool_point=index("tool_point_x"),
            reference=index("reference_x"),
            reference_rate=index("reference_rate_x"),
            q4=index("q4"),
            q4d=index("q4_rate"),
        )


class ToolPointLaw:
    """Batched tool-point velocity command of the analytic controller (frame L, m/s).

        ẋ_cmd = ẋ_ref + K_p (x_ref − x) + K_d (ẋ_ref − ẋ) + [∫ i_ss dt, 0]

    with i_ss = −K (q4, q̇4) the pendulum LQR (switched off by ``compensation=False``). The
    integral is held within ±``velocity_limit`` (anti-windup). One row per rig.

    Parameters
    ----------
    rig
        Nominal parameters (the controller never sees a randomised plant).
    analytic
        Gains and weights (``configs/controllers/analytic.yaml``).
    control_period
        Step of the integral (s).
    n
        Number of rows.
    compensation
        Whether the LQR pendulum damping is on.
    """

    def __init__(
        self,
        rig: RigParams,
        analytic: AnalyticParams,
        control_period: float,
        n: int = 1,
        compensation: bool = True,
    ) -> None:
        if control_period <= 0:
            raise ValueError(f"control_period = {control_period}: expected a positive time (s)")
        self.design = pendulum_lqr(rig, analytic)
        self.link_lengths = rig.link_lengths
        self.kp = analytic.tracking.kp
        self.kd = analytic.tracking.kd
        self.velocity_limit = analytic.lqr.velocity_limit
        self.control_period = control_period
        self.compensation = compensation
        self.lqr_velocity = np.zeros(n)
        lqr = analytic.lqr
        # first-order low-pass of the measured angle and rate (1 = unfiltered)
        self.filter_gain = (
            1.0 - math.exp(-2.0 * math.pi * lqr.filter_hz * control_period)
            if lqr.filter_hz is not None
            else 1.0
        )
        # leak of the integral per period, v̇ = i_ss − v/τ (1 = pure integral, eq. 32)
        self.washout = (
            math.exp(-control_period / lqr.washout_time) if lqr.washout_time is not None else 1.0
        )
        self.filtered = np.zeros((n, 2))
        self.fresh = np.ones(n, dtype=bool)

    def reset(self, rows: np.ndarray | slice | None = None) -> None:
        """Zero the LQR integral and the filter of ``rows`` (all when None)."""
        index = slice(None) if rows is None else rows
        self.lqr_velocity[index] = 0.0
        self.filtered[index] = 0.0
        self.fresh[index] = True

    STATE_NAMES = ("q4", "q4_rate", "lqr_velocity")
    """What :meth:`state` returns, column by column: the low-passed payload angle (rad) and rate
    (rad/s) and the LQR integral v (m/s); the env's residual observation carries them."""

    def __call__(
        self,
        x: np.ndarray,
        xd: np.ndarray,
        x_ref: np.ndarray,
        xd_ref: np.ndarray,
        q4: np.ndarray,
        q4d: np.ndarray,
        rows: np.ndarray | None = None,
    ) -> np.ndarray:
        """Command (N, 2) from positions and velocities (N, 2) and pendulum angle/rate (N,).

        Advances the LQR integral by one control period: of every row, or with ``rows``
        (indices) of those rows only, the inputs then holding one entry per row of ``rows``.
        """
        command = xd_ref + self.kp * (x_ref - x) + self.kd * (xd_ref - xd)
        if self.compensation:
            index: np.ndarray | slice = slice(None) if rows is None else rows
            measured = np.stack([q4, q4d], axis=1)
            filtered = self.filtered[index]
            fresh = self.fresh[index]
            filtered[fresh] = measured[fresh]
            filtered += self.filter_gain * (measured - filtered)
            self.filtered[index] = filtered
            self.fresh[index] = False
            k = self.design.K[0]
            accel = -(k[0] * filtered[:, 0] + k[1] * filtered[:, 1])
            velocity = np.clip(
                self.washout * self.lqr_velocity[index] + accel * self.control_period,
                -self.velocity_limit,
                self.velocity_limit,
            )
            self.lqr_velocity[index] = velocity
            command = command.copy()
            command[:, 0] += velocity
        return command

    def state(self, rows: np.ndarray | None = None) -> np.ndarray:
        """The law's internal state (N, 3) of every row (or of ``rows``), the columns of
        :data:`STATE_NAMES`: filtered angle (rad), filtered rate (rad/s), LQR integral (m/s)."""
        index: np.ndarray | slice = slice(None) if rows is None else rows
        return np.column_stack([self.filtered[index], self.lqr_velocity[index]])

    def command(
        self, values: np.ndarray, columns: ToolPointColumns, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """Command (N, 2) (m/s, frame L) from rows of measured observation values (N, n_obs).

        The tool-point velocity is ẋ = J(q) q̇ at the measured joints (nominal link lengths);
        the one implementation behind the env's ``residual`` baseline and the analytic
        controller. Advances the LQR integral by one control period (with ``rows``, indices
        of the law's rows that ``values`` holds, of those rows only).
        """
        c = columns
        q = np.ascontiguousarray(values[:, c.q : c.q + 3])
        qd = np.ascontiguousarray(values[:, c.qd : c.qd + 3])
        xd = np.empty((values.shape[0], 2))
        tool_point_velocity_batch(q, qd, *self.link_lengths, xd)
        return self(
            values[:, c.tool_point : c.tool_point + 2],
            xd,
            values[:, c.reference : c.reference + 2],
            values[:, c.reference_rate : c.reference_rate + 2],
            values[:, c.q4],
            values[:, c.q4d],
            rows,
        )
