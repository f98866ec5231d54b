"""The source paper's analytic controller as a policy with Stable-Baselines3's ``predict()``.

The controller reads only what an agent reads, the (scaled, noisy) observation, plus the
*nominal* configuration of the task it is built for: the observation layout, the action mode,
the control period, the nominal rig and the servo and analytic gains. It never looks at the
simulator's state or at a randomised plant (docs/architecture.md §2).

It supplies exactly the layers the env's action mode leaves to the policy (docs/model.md §9.5):

==================== ===========================================================================
action mode          what the controller computes at the control rate
==================== ===========================================================================
toolpoint_velocity   1–2: tool-point command ẋ_cmd (tracking + LQR), scaled by the env's
                     ``toolpoint_speed_limit``; the kernel runs redundancy and servo per sub-step
joint_velocity       1–3: ẋ_cmd, then q̇_ref = J_W† ẋ_cmd + (I − J_W† J) q̇0 (eq. 12) from the
                     measured joints, scaled by the env's ``joint_velocity_limits``
valve                1–4: ẋ_cmd, q̇_ref, cylinder velocities through the moment arms C(q), and
                     the spool opening: feed-forward (eq. 19) from the measured p_A plus a PID
                     with anti-windup on the cylinder-velocity error, its state kept per row
residual             nothing: the env itself adds its base controller's command
                     (``residual_base``) and the controller returns a zero action
==================== ===========================================================================

Layers 1–2 are :class:`heave_gym.control.control_laws.ToolPointLaw` and layers 3–4 the compiled
functions of :mod:`heave_gym.control.servo`, the same code the env's inner loops and residual
mode run.

Pendulum signal conditioning
----------------------------
The paper feeds the raw payload angle and rate to the LQR and integrates its output into the
velocity reference (eq. 32). On the full hydraulic model that loop needs two additions, made by
:class:`~heave_gym.control.control_laws.ToolPointLaw` itself (so the env's ``residual`` mode and
this controller condition the signals alike) and configured in analytic.yaml's ``lqr`` section:

* ``filter_hz`` (1.0 Hz): a first-order low-pass on the measured angle and rate. The hinge
  couples tool-point acceleration straight into q̈4, so at high frequency the LQR acts as a
  position loop of gain |K2| m_C L_C / J_P (2.5 1/s with analytic.yaml's weights, 6.7 1/s
  with the earlier angle_max 0.1 rad, rate_max 0.5 rad/s) that closes through the crane's
  oil-spring modes (the boom's ≈ 7 Hz since issue 11, docs/model.md §3.2; ≈ 11 Hz before);
  unfiltered, it sustained an 11–12 Hz oscillation of the tool point and the payload on the
  pre-issue-11 plant (scenario A, seed 0, last 10 s: 2.7 mm RMS horizontal error and 0.39°
  RMS angle unfiltered, 0.5 mm and 0.07° filtered). The cut-off sits above the 0.79 Hz swing
  and 7× below the boom's oil spring; on the issue-11 plant 1.0 Hz measured best (A settles
  in 3.4 s against 3.7 s at 1.5 Hz, analytic.yaml).
* ``washout_time`` (0.75 s): eq. 32's integral has no restoring term: any value it holds when
  the payload is at rest is an equilibrium, offset from the reference by v / K_p, and the IMU's
  angle bias integrates into it. The integral leaks with this time constant,
  v̇ = i_ss − v / τ: about 1.6 swing periods (1.27 s), long enough to leave the damping of a
  swing intact, short enough that the offset it holds after a swing decays within a few
  seconds (1–4 s measured alike; seed 0, RMS tool-point error with the filter but no leak /
  with both: A 32.4 / 23.1 mm, sea state 26.5 / 7.0 mm).

``None`` switches either off; the paper's law exactly is
``AnalyticController(env, analytic={"lqr": {"filter_hz": None, "washout_time": None}})``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel, ValidationError

from heave_gym.control.control_laws import ToolPointColumns, ToolPointLaw
from heave_gym.control.servo import N_SERVO_STATE, pack_servo, resolve_redundancy, servo_opening
from heave_gym.controllers._predict import episode_starts, observation_batch
from heave_gym.envs.task import ACTION_MODES, CraneTask
from heave_gym.model.hydraulics import cylinder_geometry
from heave_gym.model.layout import pack_params
from heave_gym.params import (
    AnalyticParams,
    RigParams,
    ServoParams,
    format_validation_error,
    merge_overrides,
)

__all__ = [
    "VALVE_MODE_PID",
    "AnalyticController",
]

VALVE_MODE_PID: dict[str, list[float]] = {
    "kp": [0.0, 0.0, 0.0],
    "ki": [10.0, 10.0, 10.0],
    "kd": [0.0, 0.0, 0.0],
}
"""PID gains of the controller's own velocity loop in ``valve`` mode, at the control rate.

servo.yaml's gains are meant for the kernel's physics-rate loop; this loop runs at the control rate
(dt = control period) on the measured velocities and pressures, behind a one-period hold, so it
keeps gains of its own (today the same, integral only). The feed-forward (eq. 19) does the
tracking; the integral alone removes the load-dependent remainder, with K_v = K_i Q_N / A_A ≈
1.7 1/s (boom), below the tool-point position loop's bandwidth above it. Measured at 50 Hz on
the plant with the valve null region, the issue-11 sizing and the LuGre seals (hydraulic
model, noise on, seed 0, compensation on, RMS error A / B / C, A's settling time): K_i = 5 1/m
23.05 / 2.57 / 1.79 mm, 3.35 s; K_i = 10 1/m 23.15 / 2.21 / 1.66 mm, 3.37 s. Before issue 11
(critically centred valve, tanh friction) K_p = 0.5 s/m with K_i = 20 1/m left scenario A
with a sustained residual swing that never settled into ±2°.
"""

_Model = TypeVar("_Model", bound=BaseModel)


def _with_overrides(model: _Model, overrides: Mapping[str, Any] | None, name: str) -> _Model:
    """``model`` with ``overrides`` (a nested mapping of its fields) merged and re-validated."""
    if overrides is None:
        return model
    if not isinstance(overrides, Mapping):
        raise ValueError(f"{name} = {overrides!r}: expected None or a mapping of overrides")
    data = merge_overrides(model.model_dump(), overrides, name)
    try:
        return type(model).model_validate(data)
    except ValidationError as error:
        raise ValueError(format_validation_error(error, f"{name} overrides", root=name)) from None


def _resolve_task(env_or_task: object) -> CraneTask:
    """The :class:`CraneTask` behind a heave_gym env (single, vector, wrapped) or a task."""
    if isinstance(env_or_task, CraneTask):
        return env_or_task
    task = getattr(getattr(env_or_task, "unwrapped", env_or_task), "task", None)
    if not isinstance(task, CraneTask):
        raise TypeError(
            f"env_or_task of type {type(env_or_task).__name__}: expected a heave_gym env "
            "(HeaveCraneEnv or HeaveCraneVectorEnv, possibly wrapped) or a CraneTask"
        )
    return task


class AnalyticController:
    """The paper's controller (tracking, LQR pendulum damping, redundancy, servo) as a policy.

    Parameters
    ----------
    env_or_task
        A heave_gym env (``gym.make(...)``, :class:`~heave_gym.envs.HeaveCraneEnv` or
        :class:`~heave_gym.envs.HeaveCraneVectorEnv`, wrapped or not) or its
        :class:`~heave_gym.envs.task.CraneTask`. Read: the observation layout, action mode,
        control period, nominal rig and the servo and analytic gains (configuration only).
    compensation
        Whether the LQR pendulum damping (eq. 27–32) is on; off leaves plain tracking.
    analytic
        Overrides merged onto the task's ``analytic.yaml`` gains for this controller's
        tracking law and LQR, e.g. ``{"tracking": {"kp": 2.0}}``, or
        ``{"lqr": {"filter_hz": None, "washout_time": None}}`` for the paper's law without the
        pendulum signal conditioning (see the module notes). The action scaling always uses
        the env's own ``toolpoint_speed_limit``.
    servo
        Overrides merged onto the task's ``servo.yaml`` for the layers this controller runs
        itself (redundancy in ``joint_velocity`` and ``valve`` mode, the PID in ``valve``
        mode). In ``valve`` mode they are merged onto servo.yaml with its PID replaced by
        :data:`VALVE_MODE_PID`. The kernel's own inner loops (``toolpoint_velocity`` and
        ``joint_velocity`` mode) are the env's and are not affected.
    rig
        The design rig the LQR and layers 3–4 are built on; default the task's ``rig``: the
        nominal rig, or the rig of the env's own ``params``. A randomised draw or an evaluation
        split changes only the plant (``task.plants``), never this; an oracle passes the true
        plant here (:class:`heave_gym.controllers.OracleController`).

    Raises
    ------
    TypeError
        If ``env_or_task`` is not a heave_gym env or task.
    ValueError
        For bad overrides, and for ``compensation=False`` (or ``analytic``
        overrides) in ``residual`` mode, where the env adds its own baseline command.

    Notes
    -----
    Internal state (the tool-point law's LQR integral and payload-signal filter, the
    valve-mode PID) is kept per row of the observation batch. :meth:`predict` resets a row
    where ``episode_start`` is True, and all rows when the batch size changes.

    Examples
    --------
    >>> import gymnasium as gym, heave_gym, numpy as np
    >>> from heave_gym.controllers import AnalyticController
    >>> env = gym.make("HeaveCrane-ScenarioA-v0")
    >>> controller = AnalyticController(env)
    >>> obs, info = env.reset(seed=0)
    >>> action, _ = controller.predict(obs, episode_start=np.array([True]))
    >>> action.shape, action.dtype
    ((2,), dtype('float32'))
    """

    def __init__(
        self,
        env_or_task: object,
        compensation: bool = True,
        *,
        analytic: Mapping[str, Any] | None = None,
        servo: Mapping[str, Any] | None = None,
        rig: RigParams | None = None,
    ) -> None:
        task = _resolve_task(env_or_task)  # read for its configuration only, not kept
        self.action_mode: str = task.action_mode
        if self.action_mode not in ACTION_MODES:  # pragma: no cover - the task validates it
            raise ValueError(f"action_mode = {self.action_mode!r}: expected one of {ACTION_MODES}")
        self.compensation = bool(compensation)
        if self.action_mode == "residual":
            if not self.compensation:
                raise ValueError(
                    "compensation=False in action_mode='residual': the env adds its own "
                    "tool-point law (with LQR compensation) to the action, so the controller "
                    "can only return zero and cannot switch the compensation off; use "
                    "action_mode='toolpoint_velocity' to compare without compensation"
                )
            if analytic is not None:
                raise ValueError(
                    f"analytic = {dict(analytic)!r} in action_mode='residual': the env's "
                    "baseline uses its own analytic.yaml gains; overrides cannot apply"
                )
        self.control_period = float(task.control_period)
        # the design rig: the task's (nominal, or the user's params), never a randomised or a
        # split's plant (those change the plant through the randomisation, task.plants)
        self.rig: RigParams = task.rig if rig is None else rig
        self.analytic: AnalyticParams = _with_overrides(task.analytic, analytic, "analytic")
        servo_params = task.servo
        if self.action_mode == "valve":
            servo_params = _with_overrides(servo_params, {"pid": VALVE_MODE_PID}, "servo")
        self.servo: ServoParams = _with_overrides(servo_params, servo, "servo")

        self.layout = task.layout
        self.obs_dim = int(task.obs_dim)
        self.action_dim = int(task.action_dim)
        # env scalings (its own configuration, not this controller's overrides)
        self._speed_limit = float(task.analytic.toolpoint_speed_limit)
        self._joint_scale = np.asarray(task.servo.joint_velocity_limits, dtype=np.float64)
        self._nominal = pack_params(self.rig)
        self._gains = pack_servo(self.servo)
        ix = self.layout.index
        self._columns = ToolPointColumns.from_index(ix)
        self._i_q = ix("q1")
        self._i_qd = ix("q1_rate")
        self._i_pa = [ix(f"pressure_{name}_a") for name in ("boom", "knuckle", "telescope")]
        self._pinv = np.zeros((3, 2))
        self._qd_row = np.zeros(3)
        self._allocate(int(task.n))

    # --- state ------------------------------------------------------------------------------
    def _allocate(self, n: int) -> None:
        """Fresh per-row state for a batch of ``n`` rows."""
        self.n = n
        # layers 1-2, with the LQR integral and the payload-signal filter per row
        self.law = ToolPointLaw(
            self.rig, self.analytic, self.control_period, n, compensation=self.compensation
        )
        self._servo_state = np.zeros((n, N_SERVO_STATE))

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Reset the internal state of ``rows`` (a boolean mask or indices; all when None)."""
        index: Any = slice(None) if rows is None else np.asarray(rows)
        self.law.reset(index)  # the LQR integral and the payload-signal filter
        self._servo_state[index] = 0.0

    # --- policy interface ---------------------------------------------------------------------
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for ``observation``, as Stable-Baselines3's ``BasePolicy.predict``.

        Parameters
        ----------
        observation
            One observation ``(n_obs,)`` or a batch ``(n, n_obs)``, scaled as the env emits it.
        state
            Recurrent state; unused (the controller keeps its own) and returned unchanged.
        episode_start
            Per-row flags ``(n,)``; rows where it is True are reset before acting.
        deterministic
            Unused: the controller is deterministic.

        Returns
        -------
        action : ndarray of float32
            ``(n_act,)`` for one observation or ``(n, n_act)`` for a batch, in [-1, 1].
        state
            ``state`` as passed.

        Raises
        ------
        ValueError
            For an observation of the wrong shape or with non-finite entries, or an
            ``episode_start`` of the wrong length.
        """
        batch, single = observation_batch(observation, self.obs_dim)
        if batch.shape[0] != self.n:
            self._allocate(batch.shape[0])
        starts = episode_starts(episode_start, self.n)
        if starts is not None and starts.any():
            self.reset(starts)
        action = self.action_from_values(self.layout.decode(batch)).astype(np.float32)
        return (action[0] if single else action), state

    def action_from_values(self, values: np.ndarray) -> np.ndarray:
        """Actions ``(n, n_act)`` in [-1, 1] from decoded observation values ``(n, n_obs)``.

        ``values`` are physical (SI) quantities in the order of the env's observation layout,
        what ``layout.decode(obs)`` returns. Advances the internal state by one control period.
        """
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or values.shape[1] != self.obs_dim:
            raise ValueError(f"values of shape {values.shape}: expected (n, {self.obs_dim})")
        if values.shape[0] != self.n:
            self._allocate(values.shape[0])
        if self.action_mode == "residual":
            return np.zeros((self.n, self.action_dim))
        command = self.toolpoint_command(values)
        if self.action_mode == "toolpoint_velocity":
            action = command / self._speed_limit
        else:
            qd_ref = self.joint_velocity_reference(values, command)
            if self.action_mode == "joint_velocity":
                action = qd_ref / self._joint_scale
            else:
                action = self.valve_opening(values, qd_ref)
        return np.clip(action, -1.0, 1.0)

    # --- layers -----------------------------------------------------------------------------
    def toolpoint_command(self, values: np.ndarray) -> np.ndarray:
        """Layers 1–2: tool-point velocity command ``(n, 2)`` (m/s, frame L).

        ẋ_cmd = ẋ_ref + K_p (x_ref − x) + K_d (ẋ_ref − ẋ) + [v_LQR, 0], with ẋ = J(q) q̇ from
        the measured joints and v_LQR the integral of i_ss = −K (q4, q̇4), conditioned by the
        tool-point law as analytic.yaml's ``lqr`` section says (see the module notes):
        :meth:`ToolPointLaw.command`, the same function the env's residual mode calls.
        Advances the law's LQR integral and filter by one control period.
        """
        return self.law.command(values, self._columns)

    def joint_velocity_reference(self, values: np.ndarray, command: np.ndarray) -> np.ndarray:
        """Layer 3: joint velocity references ``(n, 3)`` (rad/s, rad/s, m/s), eq. 12.

        q̇ = J_W† ẋ_cmd + (I − J_W† J) q̇0 with q̇0 = −k_h ∂h/∂q, at the measured joints.
        """
        n = values.shape[0]
        q = np.ascontiguousarray(values[:, self._i_q : self._i_q + 3])
        out = np.empty((n, 3))
        for i in range(n):
            resolve_redundancy(
                self._nominal,
                self._gains,
                q[i],
                float(command[i, 0]),
                float(command[i, 1]),
                self._pinv,
                self._qd_row,
            )
            out[i] = self._qd_row
        return out

    def valve_opening(self, values: np.ndarray, qd_ref: np.ndarray) -> np.ndarray:
        """Layer 4: spool openings ``(n, 3)`` in [-1, 1] for joint velocity references.

        Cylinder velocities through the moment arms of the nominal rig at the measured joints,
        v = r(q) q̇; feed-forward (eq. 19) with the measured p_A plus the PID with
        anti-windup, stepped by the control period. Advances the PID state.
        """
        n = values.shape[0]
        dt = self.control_period
        out = np.empty((n, 3))
        for i in range(n):
            row_state = self._servo_state[i]
            for j in range(3):
                q = float(values[i, self._i_q + j])
                _, arm = cylinder_geometry(self._nominal, j, q)
                out[i, j] = servo_opening(
                    self._nominal,
                    self._gains,
                    j,
                    arm * float(qd_ref[i, j]),
                    arm * float(values[i, self._i_qd + j]),
                    float(values[i, self._i_pa[j]]),
                    row_state,
                    dt,
                )
        return out

    def __repr__(self) -> str:
        return (
            f"AnalyticController(action_mode={self.action_mode!r}, "
            f"compensation={self.compensation}, control_period={self.control_period:g} s)"
        )
