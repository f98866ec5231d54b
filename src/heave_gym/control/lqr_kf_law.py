"""The x-direction law of the model-based reference ``lqr-kf``: full-state LQR and Kalman filter.

:class:`heave_gym.controllers.LQRKFController` (the benchmark policy, its module notes say what
the design is and why; docs/model.md §11.3) and the env's ``residual`` mode with
``residual_base="lqr-kf"`` both compute their command with :class:`LQRKFLaw`, so the reference
has one implementation, as the paper's law has one in :class:`~heave_gym.control.control_laws.
ToolPointLaw`.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from heave_gym.control.control_laws import ToolPointColumns, ToolPointLaw, pendulum_state_space
from heave_gym.params import AnalyticParams, LQRKFParams, RigParams

__all__ = ["LQRKFDesign", "LQRKFLaw", "design_lqr_kf"]


@dataclass(frozen=True)
class LQRKFDesign:
    """The discrete design of :func:`design_lqr_kf` at one control period.

    Attributes
    ----------
    K : (4,) ndarray
        LQR gain, a = −K (e, ė, q4, q̇4), in (1/s², 1/s, m/s² per rad, m/s² per rad/s).
    A, B : ndarray
        The discrete model (4×4, 4×1) of (e, ė, q4, q̇4) with input a.
    poles : (4,) ndarray
        Closed-loop eigenvalues of A − B K (discrete, |z| < 1).
    F, G : ndarray
        The filter's model (3×3, 3×1) of (q4, q̇4, bias) with input a.
    C : (2, 3) ndarray
        Its outputs: measured angle q4 + bias and rate q̇4.
    M : (3, 2) ndarray
        Steady-state measurement-update gain, x̂ ← x̂⁻ + M (y − C x̂⁻).
    filter_poles : (3,) ndarray
        Eigenvalues of the estimator, F − L C with L = F M (discrete).
    """

    K: np.ndarray
    A: np.ndarray
    B: np.ndarray
    poles: np.ndarray
    F: np.ndarray
    G: np.ndarray
    C: np.ndarray
    M: np.ndarray
    filter_poles: np.ndarray


def design_lqr_kf(rig: RigParams, params: LQRKFParams, control_period: float) -> LQRKFDesign:
    """The LQR gain and the Kalman filter of the reference controller for ``rig``.

    The continuous model (pendulum of eq. 29–30 and the tool point's double integrator, both
    driven by the tool-point acceleration) is discretised with a zero-order hold
    (:func:`control.c2d`); K from :func:`control.dlqr`, the filter gain from :func:`control.dlqe`
    with the measurement noise of ``rig.sensors`` (IMU angle and rate).
    """
    if not control_period > 0:
        raise ValueError(f"control_period = {control_period}: expected a positive time (s)")
    Ap, Bp = pendulum_state_space(rig)
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[2:, 2:] = Ap
    B = np.zeros((4, 1))
    B[1, 0] = 1.0
    B[2:, :] = Bp
    discrete = control.c2d(control.ss(A, B, np.eye(4), np.zeros((4, 1))), control_period, "zoh")
    Ad, Bd = np.asarray(discrete.A), np.asarray(discrete.B)
    w = params.lqr
    bounds = np.array([w.error_max, w.error_rate_max, w.angle_max, w.rate_max])
    K, _, poles = control.dlqr(Ad, Bd, np.diag(1.0 / bounds**2), np.array([[1.0 / w.accel_max**2]]))

    # filter on (q4, q̇4, bias): the pendulum block of the discrete model and a constant bias
    F = np.eye(3)
    F[:2, :2] = Ad[2:, 2:]
    G = np.zeros((3, 1))
    G[:2, :] = Bd[2:, :]
    C = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    noise = params.kalman
    process = np.zeros((3, 2))
    process[:, :1] = G  # the unknown part of the acceleration enters as the input does
    process[2, 1] = 1.0
    sensing = rig.sensors
    measurement = np.diag([sensing.imu_angle_noise**2, sensing.imu_rate_noise**2])
    _, P, filter_poles = control.dlqe(
        F, process, C, np.diag([noise.accel_noise**2, noise.bias_drift**2]), measurement
    )
    P = np.asarray(P)  # the a priori covariance
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + measurement)
    return LQRKFDesign(
        K=np.asarray(K, dtype=np.float64)[0],
        A=Ad,
        B=Bd,
        poles=np.asarray(poles),
        F=F,
        G=G,
        C=C,
        M=M,
        filter_poles=np.asarray(filter_poles),
    )


class LQRKFLaw:
    """Batched tool-point velocity command of the reference (frame L, m/s), one row per rig.

    y: analytic.yaml's tracking law (:class:`ToolPointLaw` without compensation); x:
    ẋ_ref + ∫ a dt with a = −K (e, ė, q̂4, q̂̇4), ė the integrated command and (q̂4, q̂̇4) the
    Kalman filter's estimate after this period's measurement, the integral held within
    ±``lqr.velocity_limit``.

    Parameters
    ----------
    rig
        The design rig (never a randomised plant).
    analytic
        The y tracking gains (``configs/controllers/analytic.yaml``).
    params
        The LQR weights and the filter's noise (``configs/controllers/lqr_kf.yaml``).
    control_period
        Step of the filter and the integral (s).
    n
        Number of rows.
    """

    STATE_NAMES = ("q4", "q4_rate", "imu_bias", "velocity")
    """What :meth:`state` returns, column by column: the filter's a-priori estimate of the
    payload angle (rad), its rate (rad/s) and the IMU angle bias (rad) for the next period, and
    the integrated x command ∫ a dt (m/s)."""

    def __init__(
        self,
        rig: RigParams,
        analytic: AnalyticParams,
        params: LQRKFParams,
        control_period: float,
        n: int = 1,
    ) -> None:
        self.tracking = ToolPointLaw(rig, analytic, control_period, n, compensation=False)
        self.design = design_lqr_kf(rig, params, control_period)
        self.velocity_limit = params.lqr.velocity_limit
        self.control_period = control_period
        self.estimate = np.zeros((n, 3))  # a priori (q4, q̇4, bias) per row
        self.velocity = np.zeros(n)  # the integrated x command (m/s)
        self.fresh = np.ones(n, dtype=bool)

    def reset(self, rows: np.ndarray | slice | None = None) -> None:
        """Forget the estimate and the integral of ``rows`` (all when None)."""
        index = slice(None) if rows is None else rows
        self.tracking.reset(index)
        self.estimate[index] = 0.0
        self.velocity[index] = 0.0
        self.fresh[index] = True

    def command(
        self, values: np.ndarray, columns: ToolPointColumns, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """Command (N, 2) (m/s, frame L) from rows of measured observation values (N, n_obs).

        Advances the filter and the integral by one control period (with ``rows``, indices of
        the law's rows that ``values`` holds, of those rows only).
        """
        c = columns
        command = self.tracking.command(values, c, rows)  # tracking in both directions
        index: np.ndarray | slice = slice(None) if rows is None else rows
        d = self.design
        measured = values[:, [c.q4, c.q4d]]
        prior = self.estimate[index]
        fresh = self.fresh[index]
        if fresh.any():  # start from the measurement, bias unknown (zero)
            prior[fresh, :2] = measured[fresh]
            prior[fresh, 2] = 0.0
            self.fresh[index] = False
        estimate = prior + (measured - prior @ d.C.T) @ d.M.T
        velocity = self.velocity[index]
        error = values[:, c.tool_point] - values[:, c.reference]
        state = np.column_stack([error, velocity, estimate[:, 0], estimate[:, 1]])
        accel = -(state @ d.K)
        new_velocity = np.clip(
            velocity + accel * self.control_period, -self.velocity_limit, self.velocity_limit
        )
        applied = (new_velocity - velocity) / self.control_period  # after the clip
        self.velocity[index] = new_velocity
        self.estimate[index] = estimate @ d.F.T + applied[:, None] * d.G[:, 0]
        command[:, 0] = values[:, c.reference_rate] + new_velocity
        return command

    def state(self, rows: np.ndarray | None = None) -> np.ndarray:
        """The law's internal state (N, 4) of every row (or of ``rows``), the columns of
        :data:`STATE_NAMES`."""
        index: np.ndarray | slice = slice(None) if rows is None else rows
        return np.column_stack([self.estimate[index], self.velocity[index]])
