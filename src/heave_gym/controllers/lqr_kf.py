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
from typing import Any

import numpy as np

from heave_gym.control.lqr_kf_law import LQRKFDesign, LQRKFLaw, design_lqr_kf
from heave_gym.controllers.analytic import AnalyticController, _resolve_task
from heave_gym.params import LQRKFParams, RigParams, load_lqr_kf

__all__ = ["LQRKFController", "LQRKFDesign", "LQRKFParams", "design_lqr_kf", "load_lqr_kf"]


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
        In ``action_mode='residual'`` (the env adds its base controller's command), and for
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
                "action_mode='residual': the env adds its base controller's command to the "
                "action, so a controller of its own cannot act; use "
                "action_mode='toolpoint_velocity', or residual_base='lqr-kf' for this "
                "controller as the residual's base"
            )
        self.params = load_lqr_kf(lqr_kf)
        # compensation off: the law computes the tracking command, the x direction is replaced
        super().__init__(task, compensation=False, analytic=analytic, servo=servo, rig=rig)
        self.design: LQRKFDesign = self.reference_law.design

    def _allocate(self, n: int) -> None:
        super()._allocate(n)
        # layers 1-2 (control.lqr_kf_law, the env's residual base "lqr-kf" runs the same law)
        self.reference_law = LQRKFLaw(self.rig, self.analytic, self.params, self.control_period, n)

    def reset(self, rows: np.ndarray | None = None) -> None:
        super().reset(rows)
        self.reference_law.reset(slice(None) if rows is None else np.asarray(rows))

    def toolpoint_command(self, values: np.ndarray) -> np.ndarray:
        """Layers 1–2: tool-point velocity command ``(n, 2)`` (m/s, frame L).

        y: analytic.yaml's tracking law; x: ẋ_ref + ∫ a dt with a = −K (e, ė, q̂4, q̂̇4), ė the
        integrated command and (q̂4, q̂̇4) the Kalman filter's estimate after this period's
        measurement (:class:`~heave_gym.control.lqr_kf_law.LQRKFLaw`). Advances the filter and
        the integral by one control period.
        """
        return self.reference_law.command(values, self._columns)

    def __repr__(self) -> str:
        return (
            f"LQRKFController(action_mode={self.action_mode!r}, "
            f"control_period={self.control_period:g} s, K={np.round(self.design.K, 3).tolist()})"
        )
