"""The batched task behind both environments: N rigs, their scenario, sensors, reward and cost.

:class:`HeaveCraneEnv` is a :class:`CraneTask` of one row and :class:`HeaveCraneVectorEnv` one
of N rows, so the single and the vector environment share every line of physics and task
logic. Every row has its own random generator, sensor-noise key and episode, so row i of a
vector env seeded ``s`` reproduces a single env seeded ``s + i`` exactly.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded

from heave_gym.control.control_laws import ToolPointColumns, ToolPointLaw
from heave_gym.control.lqr_kf_law import LQRKFLaw
from heave_gym.envs._compiled import (
    STEP_BAD_ACTION,
    STEP_OK,
    StepArrays,
    clip_and_scale,
    env_step_blocks,
    env_step_entry,
    info_rows,
    new_step_arrays,
    post_step,
    post_step_work,
    step_outcome,
)
from heave_gym.envs.config import ACTION_MODES, MODEL_TIERS, EnvConfig, RewardWeights
from heave_gym.envs.drivers import DriverChoice
from heave_gym.envs.layouts import (
    COST_TERMS,
    N_TRUTH,
    RESIDUAL_OBSERVATION,
    REWARD_TERMS,
    TRUTH,
    T,
    observation_rows,
)
from heave_gym.envs.scenarios import reference_vector
from heave_gym.model import sensors
from heave_gym.model.kinematics import inverse_kinematics
from heave_gym.params import AnalyticParams, RigParams, ServoParams, load_lqr_kf
from heave_gym.sim import kernel
from heave_gym.sim.simulator import (
    CraneBatch,
    NonFiniteStateError,
    use_threads,
)

__all__ = [
    "ACTION_MODES",
    "MODEL_TIERS",
    "OBSERVATION_BOUND",
    "CraneTask",
    "ObservationLayout",
    "RewardWeights",
]

OBSERVATION_BOUND = 5.0  # the observation Box is [-5, 5]; values are clipped into it
REWARD_NAMES = tuple(term.name for term in REWARD_TERMS)
COST_NAMES = tuple(term.name for term in COST_TERMS)
RESIDUAL_SWING_METRICS = ("residual_pendulum_angle_deg", "rms_residual_pendulum_angle_deg")
"""Primary metrics that count the swing from ``residual_from`` on: a scenario ranked by one
pays the ``stillness`` reward bonus in that window (issue 28, docs/protocol.md §3)."""
_TRUTH_SPANS = tuple((field.name, getattr(T, field.name), field.width) for field in TRUTH)
"""(name, first column, width) of each truth field, in the order of ``layouts.TRUTH``."""


_N_INFO = N_TRUTH + len(REWARD_TERMS) + 1 + len(COST_TERMS) + 3
"""Columns of a row of info values (``_compiled.info_rows``): truth, reward terms, cost, cost
terms, clipped (0/1), clipped count, supply energy (J)."""
_TERMS_AT = N_TRUTH  # where the reward terms start in a row of info values
_COST_AT = _TERMS_AT + len(REWARD_TERMS)
_COSTS_AT = _COST_AT + 1
_CLIPPED_AT = _COSTS_AT + len(COST_TERMS)


def _info_builder_source(batch: bool) -> str:
    """Python source of the info dict builders, one dict display each, generated from the
    layouts' tables as ``collections.namedtuple`` generates its class (a display of constant
    keys builds a dict in about a third of the time of ``dict(zip(...))``).

    ``_info_dict(values, row)``: the single env's info of one row of info values; ``values``
    is the row's ``tolist()``, ``row`` the row itself (a copy the caller does not change: the
    truth arrays are views of it). With ``batch``, ``_batch_info_dict(columns, mask)``: the
    vector env's arrays over rows from ``columns``, the transposed rows of info values (a copy
    the caller does not change: the arrays are views of it), each key, nested ones too, with
    Gymnasium's ``"_key"`` mask ``mask``."""
    # how one value and one array of ``width`` values are read at column ``k``
    scalar, vector = (
        ("columns[{k}]", "columns[{k}:{end}].T") if batch else ("values[{k}]", "row[{k}:{end}]")
    )

    def entry(name: str, value: str) -> str:  # with its mask for the vector env
        return f"{name!r}: {value}" + (f", '_{name}': mask" if batch else "")

    entries = [
        entry(name, scalar.format(k=k) if width == 1 else vector.format(k=k, end=k + width))
        for name, k, width in _TRUTH_SPANS
    ]
    terms = ", ".join(
        entry(name, scalar.format(k=_TERMS_AT + k)) for k, name in enumerate(REWARD_NAMES)
    )
    costs = ", ".join(
        entry(name, scalar.format(k=_COSTS_AT + k)) for k, name in enumerate(COST_NAMES)
    )
    count = scalar.format(k=_CLIPPED_AT + 1)
    entries += [
        entry("reward_terms", f"{{{terms}}}"),
        entry("cost", scalar.format(k=_COST_AT)),
        entry("cost_terms", f"{{{costs}}}"),
        entry("action_clipped", f"{scalar.format(k=_CLIPPED_AT)} != 0.0"),
        entry("n_actions_clipped", f"{count}.astype(np.int64)" if batch else f"int({count})"),
        entry("supply_energy", scalar.format(k=_N_INFO - 1)),
    ]
    head = "def _batch_info_dict(columns, mask):" if batch else "def _info_dict(values, row):"
    return head + "\n    return {" + ", ".join(entries) + "}\n"


_namespace: dict[str, Any] = {"np": np}
for _batch in (False, True):
    exec(_info_builder_source(_batch), _namespace)  # the source is built from the layout tables
_info_dict = _namespace["_info_dict"]
"""The info dict of a row of info values: ``_info_dict(row.tolist(), row)``; its keys are
the truth fields in the order of ``layouts.TRUTH``, then ``reward_terms``, ``cost``,
``cost_terms``, ``action_clipped``, ``n_actions_clipped`` and ``supply_energy``
(:func:`_info_builder_source`)."""
_batch_info_dict = _namespace["_batch_info_dict"]
"""The vector env's infos of rows of info values ``values``: ``_batch_info_dict(values.T.copy(),
mask)``, the keys of :data:`_info_dict` with arrays over rows, each with its ``"_key"`` mask."""


_FLOAT_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


@dataclass(frozen=True)
class ObservationLayout:
    """Names, units and scaling of the observation: obs = (value − center) / scale
    (the rows of ``layouts.OBSERVATION`` for one configuration)."""

    names: tuple[str, ...]
    units: tuple[str, ...]
    center: np.ndarray
    scale: np.ndarray

    def decode(self, obs: np.ndarray) -> np.ndarray:
        """Physical values (float64) from observations (…, n_obs)."""
        return np.asarray(obs, dtype=np.float64) * self.scale + self.center

    def index(self, name: str) -> int:
        return self.names.index(name)


def _observation_layout(
    rig: RigParams,
    servo: ServoParams,
    action_dim: int,
    platform_pose: bool,
    residual_base: str | None = None,
) -> ObservationLayout:
    rows = observation_rows(rig, servo, action_dim, platform_pose, residual_base)
    names, units, center, scale = zip(*rows, strict=True)
    return ObservationLayout(names, units, np.array(center), np.array(scale))


def _action_error(action: object, shape: tuple[int, ...], mode: str, problem: str) -> ValueError:
    text = repr(action)
    text = text if len(text) <= 80 else text[:77] + "..."
    return ValueError(
        f"action = {text}: {problem}; expected an array of shape {shape} of real numbers "
        f"(float or int) for action_mode={mode!r}"
    )


class CraneTask:
    """N rigs running one scenario under one :class:`~heave_gym.envs.config.EnvConfig`.

    ``batched`` says how :meth:`step` takes actions: ``(n, dim)`` (vector envs; ``(dim,)`` is
    also accepted for n = 1) or, for the single env, exactly ``(dim,)``.

    ``rig`` is the *design* rig, what a model-based controller is built on: the nominal rig with
    the config's ``params``. ``plants[row]`` is the row's true rig this episode: ``rig`` itself,
    or its randomised draw (``randomize``; the evaluation splits change the plant this way,
    docs/protocol.md §5).
    """

    def __init__(self, n: int, config: EnvConfig, batched: bool = True) -> None:
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config = {config!r}: expected an EnvConfig")
        resolved = config.resolved
        self.config = config
        self.n = n
        self.batched = batched
        self.scenario = resolved.scenario
        self.model = config.model
        self.action_mode = config.action_mode
        self.control_hz = float(config.control_hz)
        self.physics_hz = float(config.physics_hz)
        self.control_period = 1.0 / self.control_hz
        self.max_steps = config.episode_steps
        self.rig: RigParams = resolved.rig
        self.servo: ServoParams = resolved.servo
        self.analytic: AnalyticParams = resolved.analytic
        self.sensor_noise = config.sensor_noise
        self.randomize = config.randomize
        self.randomization = resolved.randomization
        self.reward_weights = config.reward_weights
        self.max_pendulum_angle = float(config.max_pendulum_angle)
        self.max_tool_point_error = float(config.max_tool_point_error)
        self.cost_pendulum_angle = float(config.cost_pendulum_angle)

        self.action_dim = config.action_dim
        # a vessel scenario's platform surges and pitches: the observation gains its pose
        self.platform_pose = self.scenario.heave.kind == "vessel"
        # the residual mode's base controller, whose command and state end the observation
        self.residual_base = config.residual_base if self.action_mode == "residual" else None
        self.layout = _observation_layout(
            self.rig, self.servo, self.action_dim, self.platform_pose, self.residual_base
        )
        self.obs_dim = len(self.layout.names)
        self.batch = CraneBatch(
            self.rig,
            n=n,
            tier=self.model,
            control_period=self.control_period,
            physics_rate=self.physics_hz,
            servo=self.servo,
        )
        self.batch.sensor_noise = bool(self.sensor_noise)  # the drive's pressure noise too
        self.nominal_plant = self.batch.plant[0].copy()
        self.kernel_mode = {
            "toolpoint_velocity": kernel.MODE_TOOLPOINT_VELOCITY,
            "residual": kernel.MODE_TOOLPOINT_VELOCITY,
            "joint_velocity": kernel.MODE_JOINT_VELOCITY,
            "valve": kernel.MODE_VALVE,
        }[self.action_mode]
        self.residual_law: ToolPointLaw | LQRKFLaw | None = None
        if self.residual_base == "analytic":
            self.residual_law = ToolPointLaw(self.rig, self.analytic, self.control_period, n)
        elif self.residual_base == "lqr-kf":
            self.residual_law = LQRKFLaw(
                self.rig, self.analytic, load_lqr_kf(), self.control_period, n
            )
        self._columns = ToolPointColumns.from_index(self.layout.index)
        # the base's command for the current observation (m/s, frame L), which the residual
        # is added to, and where its entries start in the observation (docs/training.md)
        self._base_command = np.zeros((n, 2))
        self._base_at = self.obs_dim
        if self.residual_base is not None:
            self._base_at -= len(RESIDUAL_OBSERVATION[self.residual_base])
        start = inverse_kinematics(self.rig, self.scenario.initial.tool_point)
        assert start is not None  # EnvConfig's check_scenario refuses an unreachable start
        self.start_joints = start
        nominal_sensors = sensors.sensor_vector(self.rig.sensors)
        self.sensor_vec = np.tile(nominal_sensors, (n, 1))  # per row: a drawn rig may differ

        # per-row episode state
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        self.started = np.zeros(n, dtype=bool)  # reset since construction
        self.drawn: list[dict[str, float]] = [{} for _ in range(n)]  # randomised parameters
        # the true rig per row (the plant): ``rig`` (the design rig) or its randomised draw
        self.plants: list[RigParams] = [self.rig] * n
        self.in_plane = np.zeros(n, dtype=bool)  # the row's platform surges or pitches
        self.keys = np.zeros(n, dtype=np.uint64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.imu_bias = np.zeros(n)
        self.previous_action = np.zeros((n, self.action_dim))
        self.measurement = np.zeros((n, sensors.N_MEAS))
        self.observation = np.zeros((n, self.obs_dim), dtype=np.float32)
        self.clipped_actions = np.zeros(n, dtype=np.int64)
        self.truth = np.zeros((n, N_TRUTH))
        self.terms = np.zeros((n, len(REWARD_TERMS)))
        self.costs = np.zeros((n, len(COST_TERMS)))
        self._all_rows = np.arange(n)
        # the compiled action path's buffers: physical units per unit action, the clipped
        # actions and which rows were clipped (the kernel's command is the batch's own array)
        self._action_scale = self._unit_action_scale()
        self._clipped = np.zeros((n, self.action_dim))
        self._was_clipped = np.zeros(n, dtype=bool)
        # the action's shape; a batch of one row also takes (dim,)
        self._action_shape = (n, self.action_dim) if self.batched else (self.action_dim,)
        self._action_shapes = {self._action_shape}
        if self.batched and n == 1:
            self._action_shapes.add((self.action_dim,))
        self._zero_diag = np.zeros((n, kernel.N_DIAG))
        self._weights = self._reward_weight_vector()
        self._scales = self.reward_weights.scale_vector()
        self._reference_vector = reference_vector(self.scenario.reference)
        # the fused step's outcome, overwritten by each advance() (read them before the next)
        self.reward = np.zeros(n)
        self.cost = np.zeros(n)
        self.terminated = np.zeros(n, dtype=bool)
        self.truncated = np.zeros(n, dtype=bool)
        self.supply_energy = np.zeros(n)
        self._info = np.zeros((n, _N_INFO))  # each row's info values, by the fused step
        # post_step's scratch: row 0 for the serial step, a row per block for the threaded one
        self._post_work = np.empty(
            (kernel.PARALLEL_BLOCKS, post_step_work(self.observation.shape[1]))
        )
        self._step_arrays: StepArrays | None = None  # built at the first step after a reset
        self.drivers = DriverChoice()  # threaded or serial, where both may run
        # env_step_entry per action dtype and dimensions
        self._step_entries: dict[tuple[np.dtype, int], Any] = {}
        # row 0's observation and info values, for single_step (views, so rebuilt with
        # the step arrays: a copy of the task must view its own arrays)
        self._first_row: tuple[np.ndarray, np.ndarray] | None = None

    def _reward_weight_vector(self) -> np.ndarray:
        """The compiled reward's weights: one per reward term, the ``stillness`` bonus's set to
        0 unless the scenario's primary metric is a residual swing (:data:`RESIDUAL_SWING_
        METRICS`), then the time (s) from which the bonus is paid, the scenario's
        ``metrics.residual_from`` (``_compiled.STILLNESS_FROM``; docs/model.md §13)."""
        weights = self.reward_weights.weight_vector()
        if self.scenario.primary_metric not in RESIDUAL_SWING_METRICS:
            weights[REWARD_NAMES.index("stillness")] = 0.0
        return np.append(weights, float(self.scenario.metrics.residual_from))

    def __getstate__(self) -> dict[str, Any]:
        """Pickle and deepcopy without the fused step's structure: it points at this task's
        arrays (a copy's must point at its own), and the copy rebuilds it at its next step."""
        state = self.__dict__.copy()
        state["_step_arrays"] = None
        state["_step_entries"] = {}
        state["_first_row"] = None
        return state

    # --- reset ----------------------------------------------------------------------------
    def reset_row(self, row: int, rng: np.random.Generator) -> None:
        """Start a new episode on ``row`` drawing everything random from ``rng``."""
        self.rngs[row] = rng
        rig = self.rig
        if self.randomization is not None:
            rig, self.drawn[row] = self.randomization.draw(rng)
            self.batch.set_params(row, rig)
            self.sensor_vec[row] = sensors.sensor_vector(rig.sensors)
        self.plants[row] = rig
        motion = self.scenario.draw_motion(rng, rig.platform)
        self.batch.set_base_motion(row, motion)
        self.in_plane[row] = self.platform_pose
        initial = self.scenario.initial
        spread = initial.pendulum_angle_spread
        angle = initial.pendulum_angle + (rng.uniform(-spread, spread) if spread > 0 else 0.0)
        self.batch.reset_row(row, (*self.start_joints, angle), qd4=initial.pendulum_rate)
        self.keys[row] = sensors.draw_key(rng)
        self.batch.noise_keys[row] = self.keys[row]  # the drive uses channels >= N_MEAS
        self.imu_bias[row] = sensors.draw_imu_bias(rng, rig.sensors)
        self.steps[row] = 0
        self.clipped_actions[row] = 0
        if self.residual_law is not None:
            self.residual_law.reset(np.array([row]))
        self.previous_action[row] = 0.0
        self._post_step(np.array([row]), self.previous_action, self._zero_diag)
        self._advance_base(np.array([row]))
        self.terms[row] = 0.0
        self.costs[row] = 0.0
        self.started[row] = True
        # a reset may replace the batch's motion arrays (padding) and re-read the settings
        self._step_arrays = None

    # --- step -----------------------------------------------------------------------------
    def validate_action(self, action: object) -> tuple[np.ndarray, np.ndarray]:
        """(clipped float64 actions (N, dim), per-row clipped flag).

        Raises
        ------
        ValueError
            Saying it is the action, for anything but an array of real numbers (a dict, a
            string, complex or boolean values), for the wrong shape and for NaN or infinity.
        """
        expected = (self.n, self.action_dim) if self.batched else (self.action_dim,)
        mode = self.action_mode
        if isinstance(action, (str, bytes, Mapping)):
            raise _action_error(action, expected, mode, f"a {type(action).__name__}")
        try:
            given = np.asarray(action)
        except (TypeError, ValueError) as error:
            raise _action_error(action, expected, mode, f"not an array ({error})") from None
        if given.dtype.kind not in "iuf":
            raise _action_error(action, expected, mode, f"values of dtype {given.dtype}")
        array = given.astype(np.float64)
        shape_ok = array.shape == expected or (
            self.batched and self.n == 1 and array.shape == expected[1:]
        )
        if not shape_ok:
            raise ValueError(
                f"action of shape {array.shape}: expected {expected} for action_mode={mode!r}"
            )
        array = array.reshape(self.n, self.action_dim)
        if not np.all(np.isfinite(array)):
            raise ValueError(
                f"action = {given.tolist()}: expected finite values (got NaN or infinity)"
            )
        clipped = np.clip(array, -1.0, 1.0)
        return clipped, np.any(clipped != array, axis=1)

    def _unit_action_scale(self) -> np.ndarray:
        """Physical command per unit action, per action column (the residual mode's is added to
        the baseline's command)."""
        mode = self.action_mode
        if mode == "valve":
            return np.ones(self.action_dim)
        if mode == "joint_velocity":
            return np.asarray(self.servo.joint_velocity_limits, dtype=float)
        if mode == "toolpoint_velocity":
            return np.full(self.action_dim, self.analytic.toolpoint_speed_limit)
        return np.full(self.action_dim, self.analytic.residual_speed_limit)

    def _fast_command(self, action: object) -> tuple[np.ndarray, np.ndarray] | None:
        """The compiled path of :meth:`validate_action` and :meth:`physical_command` for a
        float array of the expected shape: (clipped actions, clipped flags), the command
        written into the batch's command array; None for anything else (the checked path
        then validates it, and names what is wrong)."""
        if type(action) is not np.ndarray or action.dtype not in _FLOAT_DTYPES:
            return None
        if action.shape not in self._action_shapes:
            return None
        rows = action.reshape(self._clipped.shape)
        command = self.batch.command
        if not clip_and_scale(rows, self._action_scale, self._clipped, self._was_clipped, command):
            return None
        if self.action_mode == "residual":
            command[:, :2] += self._base_command
        return self._clipped, self._was_clipped.copy()

    def physical_command(self, action: np.ndarray) -> np.ndarray:
        """Kernel command (N, 3) for clipped actions in [-1, 1] (the checked path; the compiled
        one, :meth:`_fast_command`, scales by the same :meth:`_unit_action_scale`)."""
        command = np.zeros((self.n, 3))
        command[:, : self.action_dim] = action * self._action_scale
        if self.action_mode == "residual":
            command[:, :2] += self._base_command
        return command

    def baseline_command(self) -> np.ndarray:
        """The residual base's command (N, 2) (m/s, frame L) for the current observation, which
        the residual action is added to (a copy)."""
        assert self.residual_law is not None
        return self._base_command.copy()

    def _advance_base(self, rows: np.ndarray | None = None) -> None:
        """The residual mode, after a step or a reset of ``rows`` (all when None): the base
        controller computes its command from the new observation (advancing its filter and
        integrator by one period), passed through the ``toolpoint_velocity`` action as
        :meth:`AnalyticController.predict <heave_gym.controllers.AnalyticController.predict>`
        gives it (clipped to ±``toolpoint_speed_limit``, rounded to float32), and that command
        and the base's state are written into the
        observation's last entries (``layouts.RESIDUAL_OBSERVATION``), scaled and clipped as
        every entry. The compiled post-step does not know these entries and leaves whatever
        in them; this overwrites them before anyone reads the observation."""
        law = self.residual_law
        if law is None:
            return
        index: np.ndarray | slice = slice(None) if rows is None else rows
        # the law reads the measured entries only (before _base_at)
        command = law.command(self.layout.decode(self.observation[index]), self._columns, rows)
        # through the toolpoint_velocity action as the controller as a policy gives it (clipped
        # to the speed limit, a float32 action), so that a zero residual is that policy's
        # episode bit for bit (tests/test_residual.py)
        limit = self.analytic.toolpoint_speed_limit
        action = np.clip(command / limit, -1.0, 1.0).astype(np.float32)
        command = action.astype(np.float64) * limit
        self._base_command[index] = command
        base = np.column_stack([command, law.state(rows)])
        at = self._base_at
        scaled = (base - self.layout.center[at:]) / self.layout.scale[at:]
        bound = OBSERVATION_BOUND
        self.observation[index, at:] = np.clip(scaled, -bound, bound)

    def advance(self, action: object) -> None:
        """Advance all rows one control period: the fused compiled step (:func:`~heave_gym.
        envs._compiled.env_step`) for a float array of the expected shape, the checked path
        (:meth:`validate_action`, :meth:`physical_command`, then the same step) for anything
        else. The outcome is in :attr:`reward`, :attr:`cost`, :attr:`terminated`,
        :attr:`truncated`, :attr:`supply_energy` (J) and the clipped flags
        :attr:`action_clipped`, until the next call.

        Raises
        ------
        gymnasium.error.ResetNeeded
            If a row has not been reset since the task was built.
        ValueError
            For a bad action (:meth:`validate_action` says what is wrong with it).
        NonFiniteStateError
            ``CraneBatch.step``'s error (or its :class:`PhysicalBoundsError`), with the agent's
            action added; the episode cannot continue.
        """
        arrays = self._step_arrays
        timed = arrays is not None  # the first step after a reset builds arrays: not timed
        if arrays is None:  # the first step since a reset (rows never lose their episode)
            self._require_started()
            arrays = self._step_arrays = self._new_step_arrays()
            self._step_entries = {}
            self._first_row = (self.observation[0], self._info[0])
        # where threads may run, the faster driver by the step times (envs/drivers.py)
        choosing = use_threads(self.n)
        threaded = choosing and self.drivers.threaded
        start = time.perf_counter() if choosing else 0.0  # a single env's step is never timed
        tier = self.batch.tier
        if threaded:  # the threaded step, which a compiled call cannot run
            self._write_command(action)
            status = env_step_blocks(arrays, tier)
        else:
            status = STEP_BAD_ACTION
            if self.residual_law is None and type(action) is np.ndarray:
                if action.shape == self._action_shape and action.flags.c_contiguous:
                    # the usual action: env_step's compiled function without the dispatch
                    entry = self._step_entry(action)
                    if entry is not None:
                        status = entry(arrays, action, True, tier)
                elif action.dtype in _FLOAT_DTYPES and action.shape in self._action_shapes:
                    action = np.ascontiguousarray(action)  # what the entries take
                    status = self._step_entry(action)(arrays, action, True, tier)
            if status == STEP_BAD_ACTION:  # the residual mode, or an action to check
                self._write_command(action)
                status = self._step_entry(self._clipped)(arrays, self._clipped, False, tier)
        if choosing and timed:
            self.drivers.record(threaded, time.perf_counter() - start)
        if status != STEP_OK:
            error = self._physics_error(status)
            raise type(error)(  # keeps PhysicalBoundsError's type
                f"{error}; agent action {self._clipped.tolist()} "
                f"(action_mode={self.action_mode!r}). The episode cannot continue: call reset()."
            ) from error
        if self.residual_law is not None:
            self._advance_base()

    def _step_entry(self, action: np.ndarray) -> Any:
        """:func:`~heave_gym.envs._compiled.env_step_entry` for the step arrays, this batch's
        tier and a C-contiguous ``action`` of its dtype and dimensions (None for a dtype other
        than float32 and float64), kept per dtype and dimensions."""
        key = (action.dtype, action.ndim)
        entry = self._step_entries.get(key)
        if entry is None and action.dtype in _FLOAT_DTYPES:
            assert self._step_arrays is not None
            entry = env_step_entry(self._step_arrays, action.dtype, action.ndim, self.batch.tier)
            self._step_entries[key] = entry
        return entry

    def _require_started(self) -> None:
        """Raise gymnasium's ResetNeeded, naming the rows, unless every row has an episode."""
        if not self.started.all():
            raise ResetNeeded(
                "step() before reset(): call reset() first (the rows "
                f"{np.flatnonzero(~self.started).tolist()} have no episode)"
            )

    def _write_command(self, action: object) -> None:
        """Clip and scale ``action`` into the fused step's buffers and the kernel's command:
        the compiled :meth:`_fast_command` where it can, the checked path otherwise."""
        if self._fast_command(action) is None:
            clipped, was_clipped = self.validate_action(action)  # raises for a bad action
            self._clipped[:] = clipped
            self._was_clipped[:] = was_clipped
            self.batch.command[:] = self.physical_command(clipped)

    @property
    def action_clipped(self) -> np.ndarray:
        """(N,) bool: which rows' last action left [-1, 1] (overwritten by each step)."""
        return self._was_clipped

    def step(self, action: object) -> dict[str, Any]:
        """Advance all rows one control period (:meth:`advance`); return per-row step results:
        new arrays ``reward``, ``terminated``, ``truncated``, ``cost``, ``action_clipped`` and
        ``supply_energy`` (J), the caller's to change.

        Raises
        ------
        gymnasium.error.ResetNeeded
            If a row has not been reset since the task was built.
        """
        self.advance(action)
        return {
            "reward": self.reward.copy(),
            "terminated": self.terminated.copy(),
            "truncated": self.truncated.copy(),
            "cost": self.cost.copy(),
            "action_clipped": self._was_clipped.copy(),
            "supply_energy": self.supply_energy.copy(),
        }

    def _new_step_arrays(self) -> StepArrays:
        """The fused step's view of this task's and its batch's arrays (no copies), the kernel's
        scratch (``CraneBatch.kernel_scratch``) among them."""
        b = self.batch
        kernel_work = b.kernel_scratch()
        return new_step_arrays(
            b.state, b.servo_state, b.plant, b.nominal, b.gains, b.heave_amp, b.heave_omega,
            b.heave_phase, b.surge_pitch, b.command, self.kernel_mode, b.tier, b.time, b.dt,
            b.n_sub, b.diag, b.sense, b.noise_keys, bool(b.sensor_noise), b.rate_bound,
            kernel_work, self.nominal_plant, self.in_plane, self.keys, self.steps, self.imu_bias,
            self.sensor_vec, bool(self.sensor_noise), self._reference_vector, self.layout.center,
            self.layout.scale, OBSERVATION_BOUND, self.previous_action, self._weights,
            self._scales, self.cost_pendulum_angle, self._all_rows, self.measurement,
            self.observation, self.truth, self.terms, self.costs, self._post_work,
            self._action_scale, self._clipped, self._was_clipped, self.clipped_actions,
            self.max_pendulum_angle, self.max_tool_point_error, int(self.max_steps), self.reward,
            self.cost, self.terminated, self.truncated, self.supply_energy, self._info,
        )  # fmt: skip

    def _physics_error(self, status: int) -> NonFiniteStateError:
        """The error ``CraneBatch.step`` raises for the fused step's ``status`` (a non-finite
        state, or a joint rate beyond its bound): :meth:`CraneBatch.step_error`, one message
        for both paths (tests/test_step_path.py compares them)."""
        error = self.batch.step_error(self.kernel_mode)
        if error is None:
            raise AssertionError(f"fused step status {status} without a physics error")
        return error

    def step_checked(self, action: object) -> dict[str, Any]:
        """:meth:`step` as separate calls (the action checks, ``CraneBatch.step``, post_step,
        step_outcome, the rows of info values): the reference the fused step is tested against
        (tests/test_step_path.py)."""
        self._require_started()
        fast = self._fast_command(action)
        if fast is None:
            clipped, was_clipped = self.validate_action(action)  # raises for a bad action
            command = self.physical_command(clipped)
        else:
            clipped, was_clipped = fast
            command = self.batch.command
        try:
            diag = self.batch.step(command, self.kernel_mode)
        except NonFiniteStateError as error:
            raise type(error)(  # keeps PhysicalBoundsError's type
                f"{error}; agent action {clipped.tolist()} (action_mode={self.action_mode!r}). "
                "The episode cannot continue: call reset()."
            ) from error
        self.steps += 1
        self.clipped_actions += was_clipped
        self._post_step(self._all_rows, clipped, diag)
        self._advance_base()
        self.previous_action[:] = clipped
        n = self.n
        result = {
            "reward": np.empty(n),
            "terminated": np.empty(n, dtype=bool),
            "truncated": np.empty(n, dtype=bool),
            "cost": np.empty(n),
        }
        step_outcome(
            self.truth, self.terms, self.costs, self.steps, self.max_pendulum_angle,
            self.max_tool_point_error, self.max_steps, result["reward"], result["cost"],
            result["terminated"], result["truncated"],
        )  # fmt: skip
        result["action_clipped"] = was_clipped
        result["supply_energy"] = diag[:, kernel.D_SUPPLY_ENERGY].copy()
        # the rows of info values, as the fused step's finish_step writes them
        self._info[:] = self._info_values(slice(None), was_clipped, result["supply_energy"])
        return result

    def _post_step(self, rows: np.ndarray, action: np.ndarray, diag: np.ndarray) -> None:
        """:func:`~heave_gym.envs._compiled.post_step` of ``rows`` on the task's arrays, for
        the clipped ``action`` and the kernel's ``diag``."""
        b = self.batch
        post_step(
            rows,
            self._post_work[0],
            b.state,
            b.plant,
            self.nominal_plant,
            b.heave_amp,
            b.heave_omega,
            b.heave_phase,
            b.surge_pitch,
            self.in_plane,
            b.time,
            self.keys,
            self.steps,
            self.imu_bias,
            self.sensor_vec,
            self.sensor_noise,
            self._reference_vector,
            self.layout.center,
            self.layout.scale,
            OBSERVATION_BOUND,
            action,
            self.previous_action,
            self._weights,
            self._scales,
            diag,
            self.cost_pendulum_angle,
            b.sense,
            b.dt,
            self.measurement,
            self.observation,
            self.truth,
            self.terms,
            self.costs,
        )

    # --- measurements, observations, truth ---------------------------------------------------
    def _info_values(
        self, rows: np.ndarray | slice, clipped: np.ndarray, energy: np.ndarray
    ) -> np.ndarray:
        """Rows of info values (``_compiled.info_rows``) of ``rows`` from the task's arrays as
        they are now, with the given clipped flags and supply energies (J), as the fused step
        writes them into ``_info``."""
        costs = self.costs[rows]
        values = np.empty((costs.shape[0], _N_INFO))
        info_rows(
            self.truth[rows], self.terms[rows], costs.sum(axis=1), costs, clipped,
            self.clipped_actions[rows], energy, values,
        )  # fmt: skip
        return values

    def row_info(self, row: int, result: Mapping[str, np.ndarray] | None = None) -> dict[str, Any]:
        """The single env's ``info`` for ``row``: true values, reward and cost terms.

        ``result`` is the return of :meth:`step`; ``None`` after a reset (zero reward, cost),
        when, with randomisation on, ``info["randomized"]`` holds the episode's drawn
        parameters ``{path: value}`` (SI units).
        """
        one = slice(row, row + 1)
        if result is None:
            clipped, energy = np.zeros(1, dtype=bool), np.zeros(1)
        else:
            clipped, energy = result["action_clipped"][one], result["supply_energy"][one]
        values = self._info_values(one, clipped, energy)[0]
        info = _info_dict(values.tolist(), values)
        if result is None and self.randomization is not None:
            info["randomized"] = dict(self.drawn[row])
        return info

    def single_step(self, action: object) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The single env's step of row 0: :meth:`advance`, then a copy of the observation,
        the reward, terminated, truncated and the info dict (:meth:`row_info`'s, from the row
        of info values the fused step wrote, ``_compiled.info_rows``)."""
        self.advance(action)
        observation, info = self._first_row  # views, taken at the first step after a reset
        values = info.copy()  # the info's arrays are views of it
        return (
            observation.copy(),
            self.reward.item(0),  # a Python float, as float(self.reward[0]) but faster
            self.terminated.item(0),
            self.truncated.item(0),
            _info_dict(values.tolist(), values),
        )

    def step_infos(self) -> list[dict[str, Any]]:
        """The info dict of every row after :meth:`advance` (the SB3 adapter's list of infos),
        as :meth:`single_step` builds row 0's, with one copy and one ``tolist`` for all rows."""
        rows = self._info.copy()  # the infos' arrays are views of it
        return [_info_dict(values, row) for values, row in zip(rows.tolist(), rows, strict=True)]

    def batch_info(
        self,
        result: Mapping[str, np.ndarray] | None = None,
        reset_rows: np.ndarray | None = None,
    ) -> dict[str, Any]:
        """The vector env's ``infos``: the same keys as :meth:`row_info`, arrays over rows,
        each with Gymnasium's boolean ``"_key"`` mask.

        ``result`` is the return of the last :meth:`step` (None after a reset: zero supply
        energy, no clipped actions): the rows of info values that step wrote (``_info``), where
        the rows ``reset_rows`` that were reset since are read afresh, with ``result``'s clipped
        flags and supply energies. With randomisation on, ``infos["randomized"]`` holds the
        drawn parameters of the rows that started an episode in this call (``reset_rows``, all
        rows when ``result`` is None), its masks True for those rows only.
        """
        n = self.n
        if result is None:
            columns = self._info_values(slice(None), np.zeros(n, dtype=bool), np.zeros(n)).T.copy()
        else:
            columns = self._info.T.copy()
            if reset_rows is not None and reset_rows.size:
                columns[:, reset_rows] = self._info_values(
                    reset_rows,
                    result["action_clipped"][reset_rows],
                    result["supply_energy"][reset_rows],
                ).T
        mask = np.ones(n, dtype=bool)
        # its arrays are views of ``columns`` (n_info, N), a copy no one else holds
        infos = _batch_info_dict(columns, mask)
        if self.randomization is not None:
            fresh = np.zeros(n, dtype=bool)
            if result is None:
                fresh[:] = True
            elif reset_rows is not None:
                fresh[reset_rows] = True
            if fresh.any():
                drawn: dict[str, np.ndarray] = {}
                for path in self.randomization.paths:
                    drawn[path] = np.array(
                        [self.drawn[row][path] if fresh[row] else 0.0 for row in range(n)]
                    )
                    drawn[f"_{path}"] = fresh
                infos["randomized"] = drawn
                infos["_randomized"] = fresh
        return infos
