"""The model-based reference controller ``lqr-kf``: full-state LQR with a Kalman filter.

The paper's law (:class:`~heave_gym.controllers.AnalyticController`) damps the swing with an LQR
on the pendulum alone, added to a separate position loop, and conditions the measured angle with
a low-pass and a leak. This controller designs one loop for both in the x direction
(docs/model.md §11.3):

* **Model** (the design rig, discretised with a zero-order hold at the control period): the
  tool-point error e = x − x_ref and its rate ė, a double integrator of the horizontal
  tool-point acceleration a, and the linearised pendulum of eq. 29–30
  (:func:`heave_gym.control.control_laws.pendulum_state_space`), driven by the same a.
* **LQR**: a = −K (e, ė, q4, q̇4) from :func:`control.dlqr` with Bryson's-rule weights
  (lqr_kf.yaml's ``lqr``), integrated into the velocity command, ẋ_cmd = ẋ_ref + ∫ a dt, held
  within ±``velocity_limit``. ė is the integrated command itself (what the inner loops track),
  so no differentiated encoder signal enters the loop.
* **Kalman filter** on (q4, q̇4, IMU angle bias) with the commanded a as input and the measured
  angle and rate as outputs: the steady-state gain of :func:`control.dlqe`, with measurement
  noise from the design rig's sensor settings and the process noise of lqr_kf.yaml's
  ``kalman``. It replaces the paper law's low-pass (the model predicts the swing, so the filter
  can be slow on the measurement without lagging the swing) and its leak (the bias is a state,
  so the position loop does not hold an offset against it).

In y the command is analytic.yaml's tracking law, as :class:`AnalyticController` without
compensation computes it; layers 3–4 (redundancy, servo) are :class:`AnalyticController`'s, so
the controller runs in the ``toolpoint_velocity``, ``joint_velocity`` and ``valve`` modes.

Design rig: the controller is designed from ``task.rig``, the rig the env was built for (the
nominal rig, or the user's own ``params``), never from a randomised draw or an evaluation split's
plant, which change the plant through the randomisation (docs/protocol.md §5).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from heave_gym.control.control_laws import pendulum_state_space
from heave_gym.controllers.analytic import AnalyticController, _resolve_task
from heave_gym.params import LQRKFParams, RigParams, load_lqr_kf

__all__ = ["LQRKFController", "LQRKFDesign", "LQRKFParams", "design_lqr_kf", "load_lqr_kf"]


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


class LQRKFController(AnalyticController):
    """The reference controller (module notes) as a policy with SB3's ``predict()``.

    Parameters
    ----------
    env_or_task
        A heave_gym env (single or vector, wrapped or not) or its task; read for its
        configuration only (observation layout, action mode, control period, design rig, the
        servo and analytic gains), as :class:`AnalyticController` reads it.
    lqr_kf
        Overrides merged onto ``configs/controllers/lqr_kf.yaml``, e.g.
        ``{"kalman": {"accel_noise": 1.0}}``.
    analytic, servo, rig
        Overrides for the y-direction tracking law and the layers 3–4 this controller runs,
        and the design rig (default the task's), as :class:`AnalyticController` takes them.

    Raises
    ------
    TypeError
        If ``env_or_task`` is not a heave_gym env or task.
    ValueError
        In ``action_mode='residual'`` (the env adds the paper's law to the action), and for
        bad overrides.
    """

    def __init__(
        self,
        env_or_task: object,
        *,
        lqr_kf: Mapping[str, Any] | None = None,
        analytic: Mapping[str, Any] | None = None,
        servo: Mapping[str, Any] | None = None,
        rig: RigParams | None = None,
    ) -> None:
        task = _resolve_task(env_or_task)
        if task.action_mode == "residual":
            raise ValueError(
                "action_mode='residual': the env adds the paper's tool-point law to the action, "
                "so a controller of its own cannot act; use action_mode='toolpoint_velocity'"
            )
        self.params = load_lqr_kf(lqr_kf)
        # compensation off: the law computes the tracking command, the x direction is replaced
        super().__init__(task, compensation=False, analytic=analytic, servo=servo, rig=rig)
        self.design = design_lqr_kf(self.rig, self.params, self.control_period)

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        self._estimate = np.zeros((n, 3))  # a priori (q4, q̇4, bias) per row
        self._velocity = np.zeros(n)  # the integrated x command (m/s)
        self._fresh = np.ones(n, dtype=bool)

    def reset(self, rows: np.ndarray | None = None) -> None:
        super().reset(rows)
        index: Any = slice(None) if rows is None else np.asarray(rows)
        self._estimate[index] = 0.0
        self._velocity[index] = 0.0
        self._fresh[index] = True

    def toolpoint_command(self, values: np.ndarray) -> np.ndarray:
        """Layers 1–2: tool-point velocity command ``(n, 2)`` (m/s, frame L).

        y: analytic.yaml's tracking law; x: ẋ_ref + ∫ a dt with a = −K (e, ė, q̂4, q̂̇4), ė the
        integrated command and (q̂4, q̂̇4) the Kalman filter's estimate after this period's
        measurement. Advances the filter and the integral by one control period.
        """
        c = self._columns
        command = self.law.command(values, c)  # tracking in both directions
        d = self.design
        measured = values[:, [c.q4, c.q4d]]
        fresh = self._fresh
        if fresh.any():  # start from the measurement, bias unknown (zero)
            self._estimate[fresh, :2] = measured[fresh]
            self._estimate[fresh, 2] = 0.0
            fresh[:] = False
        estimate = self._estimate + (measured - self._estimate @ d.C.T) @ d.M.T
        error = values[:, c.tool_point] - values[:, c.reference]
        state = np.column_stack([error, self._velocity, estimate[:, 0], estimate[:, 1]])
        accel = -(state @ d.K)
        limit = self.params.lqr.velocity_limit
        new_velocity = np.clip(self._velocity + accel * self.control_period, -limit, limit)
        applied = (new_velocity - self._velocity) / self.control_period  # after the clip
        self._velocity = new_velocity
        self._estimate = estimate @ d.F.T + applied[:, None] * d.G[:, 0]
        command[:, 0] = values[:, c.reference_rate] + new_velocity
        return command

    def __repr__(self) -> str:
        return (
            f"LQRKFController(action_mode={self.action_mode!r}, "
            f"control_period={self.control_period:g} s, K={np.round(self.design.K, 3).tolist()})"
        )
