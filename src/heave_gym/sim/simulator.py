"""Python-side owner of a batch of rigs: the arrays the kernel advances, and their set-up.

A single environment is a :class:`CraneBatch` of one row; a vector environment is N rows of the
same object. All physics happens in :func:`heave_gym.sim.kernel.advance`.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Sequence
from typing import Protocol

import numpy as np
from numba import get_num_threads

from heave_gym.control.servo import N_SERVO_STATE, pack_servo
from heave_gym.model.hydraulics import cylinder_geometry, quasi_static_actuator
from heave_gym.model.kinematics import forward
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_DPN,
    C_QN,
    N_STATE,
    P_G,
    P_JC,
    P_L1,
    P_L2,
    P_LC,
    P_MC,
    P_PRELIEF,
    P_PT,
    P_QHI,
    P_QLO,
    S_PA,
    S_PB,
    S_QD,
    cylinder_index,
    pack_params,
)
from heave_gym.model.sensors import N_SENSE, RING_DEPTH, sense_reset
from heave_gym.params import RigParams, ServoParams, load_servo
from heave_gym.sim import kernel
from heave_gym.sim.stiffness import CYLINDER_NAMES, Mode, StiffnessError, diagnose, fastest_modes

__all__ = [
    "MODES",
    "TIERS",
    "BaseMotionLike",
    "CraneBatch",
    "HeaveLike",
    "NonFiniteStateError",
    "PhysicalBoundsError",
    "StiffnessError",
    "StiffnessWarning",
    "check_latencies",
    "equilibrium_state",
    "joint_rate_bounds",
    "natural_frequency_hz",
    "payload_position",
    "screen_rig",
    "screen_states",
    "tool_point",
    "unstable_modes",
]

PARALLEL_MIN_ROWS = 16  # batches at least this large use the threaded kernel driver


def use_threads(n_rows: int) -> bool:
    """Whether a batch of ``n_rows`` rigs advances with the threaded kernel driver: threads pay
    off only for batches (:data:`PARALLEL_MIN_ROWS`), and only with more than one numba
    thread (``NUMBA_NUM_THREADS``)."""
    return n_rows >= PARALLEL_MIN_ROWS and get_num_threads() > 1


# A joint moving this many times faster than its valve can feed the cylinder has left the
# physics (an unstable integration or an unphysical parameter), see joint_rate_bounds.
JOINT_RATE_FACTOR = 10.0
STOP_OVERRUN = 2e-4  # rad or m past the limits where the screen presses the joints into the stops
STOP_STATES = ("on the lower end stops", "on the upper end stops")
RETRACTED_STATE = "at rest, telescope retracted"
JOINT_RATE_NAMES = ("q1 rate (boom, rad/s)", "q2 rate (knuckle, rad/s)", "q3 rate (telescope, m/s)")
TIERS = {"hydraulic": kernel.TIER_HYDRAULIC, "kinematic": kernel.TIER_KINEMATIC}
PHYSICS_RATE = {"hydraulic": 600.0, "kinematic": 100.0}
"""Each tier's default RK4 sub-step rate (Hz): the lowest multiple of the 50 Hz control rate that
keeps every mode RK4 integrates inside its stability region with a margin over the
randomisation ranges, and the Radau comparison's errors within its bounds (the hydraulic tier a
decade below them; the kinematic tier, whose spools are exact and whose fastest RK4 mode is
its 35 ms velocity lag, 3x below over 10 s at 100 Hz and past them at 50 Hz; docs/model.md §6,
``benchmarks/stiffness.py``)."""
MODES = {
    "valve": kernel.MODE_VALVE,
    "joint_velocity": kernel.MODE_JOINT_VELOCITY,
    "toolpoint_velocity": kernel.MODE_TOOLPOINT_VELOCITY,
}


class HeaveLike(Protocol):
    """A heave realisation z(t) = Σ a sin(ω t + φ): amplitude (m), omega (rad/s), phase (rad)."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray


class BaseMotionLike(Protocol):
    """A platform motion in the crane's plane on shared frequencies (docs/model.md §7):
    heave z = Σ a_z sin(ω t + φ_z) (m), surge x = Σ a_x sin(ω t + φ_x) (m) and pitch
    θ = Σ a_θ sin(ω t + φ_θ) (rad), as :class:`heave_gym.model.platform.PlatformMotion`."""

    heave: HeaveLike
    surge_amplitude: np.ndarray
    surge_phase: np.ndarray
    pitch_amplitude: np.ndarray
    pitch_phase: np.ndarray


class NonFiniteStateError(FloatingPointError):
    """The physics produced a non-finite state; the message shows the state and the command."""


class StiffnessWarning(RuntimeWarning):
    """A rig integrates stably at rest but not with a joint pressed into its end stop."""


class PhysicalBoundsError(NonFiniteStateError):
    """A joint rate left the bounds the valves allow (:func:`joint_rate_bounds`); the message
    names the row, the variable, its value, the bound and the likely cause."""


def equilibrium_state(p: np.ndarray, q: Sequence[float], g_eff: float | None = None) -> np.ndarray:
    """A state at rest at joint vector ``q`` (q1, q2, q3, q4) with chamber pressures that hold
    the static load, spools centred.

    The pressures are the valve's quasi-static operating point at zero opening (the limit
    u → 0⁺ of eq. 16–18), the point the servo loops settle to.
    """
    if len(q) != 4:
        raise ValueError(f"q = {list(q)!r}: expected 4 joint values (q1, q2, q3, q4)")
    x = np.zeros(N_STATE)
    x[0:4] = q
    g = p[0] if g_eff is None else g_eff
    loads = kernel.gravity_load(p, float(q[0]), float(q[1]), float(q[2]), float(g))
    for j in range(3):
        _, arm = cylinder_geometry(p, j, float(q[j]))
        _, p_a, p_b, _ = quasi_static_actuator(p, j, 0.0, loads[j] / arm)
        x[S_PA + j] = p_a
        x[S_PB + j] = p_b
    return x


def joint_rate_bounds(p: np.ndarray) -> np.ndarray:
    """The largest joint rates (3,) (rad/s, rad/s, m/s) a rig's valves can physically drive,
    times :data:`JOINT_RATE_FACTOR` (10).

    No land passes more than Q_max = Q_N √((p_relief − p_T)/Δp_N), its flow at the largest
    pressure drop the ideal relief valves allow, and the piston cannot move faster than
    Q_max over its smaller area; at the smallest moment arm over the joint range that is the
    fastest the joint can turn (eq. 16–18). Compression of the oil adds little, so ten times
    this is beyond any physical motion. Cached per rig.
    """
    return np.array(_joint_rate_bounds_cached(np.ascontiguousarray(p, dtype=np.float64).tobytes()))


def _writable_params(key: bytes) -> np.ndarray:
    """The packed parameters held in ``key`` (``ndarray.tobytes``) as a writable array.

    ``np.frombuffer`` gives a read-only array, which numba types apart from the writable ones
    the kernel sees: each compiled function it reached was compiled a second time for it in a
    fresh install's first process (docs/speed.md, "Cold start")."""
    return np.frombuffer(key, dtype=np.float64).copy()


@functools.lru_cache(maxsize=1024)
def _joint_rate_bounds_cached(key: bytes) -> tuple[float, float, float]:
    p = _writable_params(key)
    bounds = np.empty(3)
    for j in range(3):
        qn = p[cylinder_index(j, C_QN)]
        q_max = qn * math.sqrt((p[P_PRELIEF] - p[P_PT]) / p[cylinder_index(j, C_DPN)])
        speed = q_max / min(p[cylinder_index(j, C_AA)], p[cylinder_index(j, C_AB)])
        joints = np.linspace(p[P_QLO + j], p[P_QHI + j], 33)
        arm = min(abs(cylinder_geometry(p, j, float(q))[1]) for q in joints)
        bounds[j] = JOINT_RATE_FACTOR * speed / arm
    return (float(bounds[0]), float(bounds[1]), float(bounds[2]))


# the latencies read from the kernel's ring buffer (the MRU's heave is analytic in time)
LATENCY_FIELDS = (
    "encoder_latency",
    "pressure_latency",
    "imu_latency",
    "valve_command_latency",
)


def check_latencies(rig: RigParams, physics_rate: float) -> None:
    """Refuse latencies the kernel's ring buffer cannot hold (more than RING_DEPTH − 2 physics
    steps: a delay is read between two slots, :func:`heave_gym.model.sensors.delay_split`); the
    message names the field, its value and the largest allowed."""
    limit = (RING_DEPTH - 2) / physics_rate
    for name in LATENCY_FIELDS:
        value = getattr(rig.sensors, name)
        if value * physics_rate > RING_DEPTH - 2 + 1e-9:
            raise ValueError(
                f"sensors.{name} = {value:g} s: expected at most {limit:g} s "
                f"({RING_DEPTH - 2} physics steps at {physics_rate:g} Hz)"
            )


def screen_states(p: np.ndarray, tier: int) -> dict[str, np.ndarray]:
    """The states a rig is screened at on construction: at rest in the middle of the joint
    ranges and, in the hydraulic tier, at rest with the telescope retracted (its oil spring
    is stiffest there, the fastest mode at rest: docs/model.md §6) and pressed into the lower
    and into the upper end stops."""
    lo = p[P_QLO : P_QLO + 3]
    hi = p[P_QHI : P_QHI + 3]
    mid = 0.5 * (lo + hi)
    states = {"at rest mid-range": equilibrium_state(p, (*mid, 0.0))}
    if tier == kernel.TIER_HYDRAULIC:  # the kinematic tier has no oil, its limits no stops
        states[RETRACTED_STATE] = equilibrium_state(p, (mid[0], mid[1], lo[2], 0.0))
        lower, upper = STOP_STATES
        states[lower] = equilibrium_state(p, (*(lo - STOP_OVERRUN), 0.0))
        states[upper] = equilibrium_state(p, (*(hi + STOP_OVERRUN), 0.0))
    return states


def unstable_modes(
    p: np.ndarray, tier: int, physics_rate: float, states: dict[str, np.ndarray]
) -> list[tuple[Mode, np.ndarray]]:
    """The modes of rig ``p`` the RK4 step 1/``physics_rate`` amplifies at any of ``states``
    (name -> state), each with the state it was found at, fastest relative to its limit first."""
    found = []
    for name, x in states.items():
        for mode in fastest_modes(p, x, tier, 1.0 / physics_rate, state=name):
            if mode.unstable:
                found.append((mode, x))
    found.sort(key=lambda item: -item[0].h_lambda / item[0].limit)
    return found


def _verdict(
    p: np.ndarray, tier: int, physics_rate: float, found: list[tuple[Mode, np.ndarray]]
) -> str:
    """The screen's account of ``found`` (from :func:`unstable_modes`): its three fastest."""
    tier_name = next(name for name, value in TIERS.items() if value == tier)
    lines = [diagnose(p, x, tier, mode, physics_rate) for mode, x in found[:3]]
    return (
        f"the {tier_name} tier at physics_rate = {physics_rate:g} Hz (RK4 step h = "
        f"{1e3 / physics_rate:g} ms): {len(found)} mode(s) faster than the integration can "
        "carry, the fastest:\n  - " + "\n  - ".join(lines)
    )


@functools.lru_cache(maxsize=1024)
def _screen_cached(
    key: bytes, tier: int, physics_rate: float, initial_joints: tuple[float, ...] | None
) -> None:
    p = _writable_params(key)
    if initial_joints is None:
        states = screen_states(p, tier)
    else:
        states = {"at rest at the initial joint positions": equilibrium_state(p, initial_joints)}
    found = unstable_modes(p, tier, physics_rate, states)
    at_rest = [item for item in found if item[0].state not in STOP_STATES]
    if at_rest:
        raise StiffnessError("rig rejected for " + _verdict(p, tier, physics_rate, at_rest))
    if found:
        warnings.warn(
            StiffnessWarning(
                "rig accepted, but not integrated faithfully while a joint presses into its "
                "end stop (it chatters there, or leaves the physical bounds with a "
                "PhysicalBoundsError) for " + _verdict(p, tier, physics_rate, found)
            ),
            stacklevel=4,
        )


def screen_rig(
    p: np.ndarray,
    tier: str | int,
    physics_rate: float,
    initial_joints: Sequence[float] | None = None,
) -> None:
    """Reject a rig whose fastest modes the fixed-step RK4 kernel cannot integrate.

    The rig ``p`` (packed) is linearised at the states of :func:`screen_states`, or with
    ``initial_joints`` (q1, q2, q3) at rest there, and every eigenvalue λ is rated by h|λ|
    against RK4's limit along its ray (:mod:`heave_gym.sim.stiffness`). A mode the step cannot
    carry at rest (mid-range, with the telescope retracted, or at the initial joints)
    rejects the rig. One that exists only with the joints pressed into their end stops gives
    a :class:`StiffnessWarning` instead: a run that keeps off the stops integrates correctly
    (the 500 Hz convergence study of the nominal rig does); one that leans on a stop chatters
    there or, once a joint rate leaves :func:`joint_rate_bounds`, is stopped by
    :class:`PhysicalBoundsError`.
    Results are cached per rig, tier, rate and joints, so a rig seen before costs a dictionary
    look-up (and warns once).

    Raises
    ------
    StiffnessError
        Naming each offending mode (oil spring, friction, end stop, ... of which cylinder),
        λ, its frequency, h|λ| against the limit, and the parameters to change.

    Warns
    -----
    StiffnessWarning
        The same account for modes that exist only on the end stops.
    """
    tier_id = TIERS[tier] if isinstance(tier, str) else int(tier)
    joints = None if initial_joints is None else (*(float(q) for q in initial_joints[:3]), 0.0)
    key = np.ascontiguousarray(p, dtype=np.float64).tobytes()
    _screen_cached(key, tier_id, float(physics_rate), joints)


def _likely_cause(p: np.ndarray, tier: int, physics_rate: float) -> str:
    """What the stiffness screen says of rig ``p``, as the likely cause of a failed step."""
    found = unstable_modes(p, tier, physics_rate, screen_states(p, tier))
    if found:
        mode, x = found[0]
        return "likely cause: the integration is unstable, " + diagnose(
            p, x, tier, mode, physics_rate
        )
    return (
        f"the rig passes the stiffness screen at {physics_rate:g} Hz, so its integration is "
        "stable near rest; likely cause: a state set outside the model's range, parameters "
        "changed after the screen, or a command the valves cannot follow"
    )


def tool_point(p: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Local tool point (m) of each row of ``state`` (N, 20) -> (N, 2).

    ``p`` is one parameter vector or one per row (N, n_params).
    """
    rows = np.broadcast_to(p, (state.shape[0], p.shape[-1]))
    out = np.empty((state.shape[0], 2))
    for i in range(state.shape[0]):
        out[i] = forward(state[i, 0], state[i, 1], state[i, 2], rows[i, P_L1], rows[i, P_L2])
    return out


def payload_position(p: np.ndarray, state: np.ndarray) -> np.ndarray:
    """Local payload CoM C = P + L_C (sin q4, −cos q4) (m) -> (N, 2)."""
    point = tool_point(p, state)
    q4 = state[:, 3]
    lc = np.broadcast_to(p, (state.shape[0], p.shape[-1]))[:, P_LC, None]
    return point + lc * np.stack([np.sin(q4), -np.cos(q4)], axis=1)


class CraneBatch:
    """N rigs advanced together by the compiled kernel.

    Parameters
    ----------
    rigs
        One :class:`RigParams` for every row, or a single one shared by all ``n`` rows.
    n
        Number of rows when ``rigs`` is a single parameter set.
    tier
        ``"hydraulic"`` (full model) or ``"kinematic"``.
    control_period
        Length of one :meth:`step` (s).
    physics_rate
        Sub-steps per second (Hz); ``control_period * physics_rate`` must be an integer.
        Default: the tier's :data:`PHYSICS_RATE`.
    nominal
        Parameters the inner control layers use (default: the first rig's).
    servo
        Inner-loop gains (default: ``configs/controllers/servo.yaml``).

    Every distinct rig is screened on construction (:func:`screen_rig` at the states of
    :func:`screen_states`: at rest, and with a warning only, pressed into both sets of end
    stops) and again at each :meth:`reset_row` at rest at its initial joint positions, so
    that a rig drawn per episode (domain randomisation writes :attr:`plant` before the reset)
    is screened too. The screen is cached per rig; a rig not seen before costs one Jacobian
    per state (≈ 0.3 ms).
    :meth:`step` raises :class:`PhysicalBoundsError` when a joint rate leaves
    :func:`joint_rate_bounds`.

    Raises
    ------
    StiffnessError
        If a rig has a mode the RK4 step 1/``physics_rate`` cannot carry.
    """

    def __init__(
        self,
        rigs: RigParams | Sequence[RigParams],
        n: int = 1,
        tier: str = "hydraulic",
        control_period: float = 0.02,
        physics_rate: float | None = None,
        nominal: RigParams | None = None,
        servo: ServoParams | None = None,
    ) -> None:
        if tier not in TIERS:
            raise ValueError(f"tier = {tier!r}: expected one of {sorted(TIERS)}")
        if physics_rate is None:
            physics_rate = PHYSICS_RATE[tier]
        if isinstance(rigs, RigParams):
            if n < 1:
                raise ValueError(f"n = {n}: expected at least 1 rig")
            rigs = [rigs] * n
        if len(rigs) < 1:
            raise ValueError("rigs: expected at least one RigParams")
        n_sub = control_period * physics_rate
        if control_period <= 0 or abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
            raise ValueError(
                f"control_period = {control_period} s at physics_rate = {physics_rate} Hz: "
                "expected a positive whole number of physics steps per control period"
            )
        self.n = len(rigs)
        self.tier_name = tier
        self.tier = TIERS[tier]
        self.n_sub = round(n_sub)
        self.dt = 1.0 / physics_rate
        self.control_period = control_period
        self.plant = np.stack([pack_params(r) for r in rigs])
        self.nominal = pack_params(nominal if nominal is not None else rigs[0])
        self.gains = pack_servo(servo if servo is not None else load_servo())
        self.state = np.zeros((self.n, N_STATE))
        self.servo_state = np.zeros((self.n, N_SERVO_STATE))
        self.time = np.zeros(self.n)
        self.diag = np.zeros((self.n, kernel.N_DIAG))
        self.command = np.zeros((self.n, 3))
        self.heave_amp = np.zeros((self.n, 1))
        self.heave_omega = np.zeros((self.n, 1))
        self.heave_phase = np.zeros((self.n, 1))
        # surge and pitch on the heave's frequencies (kernel.advance: surge_pitch), zero: the
        # paper's pure heave
        self.surge_pitch = np.zeros((self.n, 4, 1))
        self._kernel_scratch = np.empty(0)  # kernel_scratch() sizes it at the first step
        self.physics_rate = float(physics_rate)
        for rig in {id(r): r for r in rigs}.values():
            check_latencies(rig, self.physics_rate)
        # the drive's sensing (docs/model.md §8): ring of delayed signals and rate filter per
        # row, the noise key of its pressure transmitters, and whether they are noisy
        self.sense = np.zeros((self.n, N_SENSE))
        self.noise_keys = np.zeros(self.n, dtype=np.uint64)
        self.sensor_noise = False
        for row in range(self.n):
            sense_reset(self.plant[row], self.sense[row], self.state[row])
        distinct = {row.tobytes(): row for row in self.plant}
        for row in distinct.values():
            screen_rig(row, self.tier, self.physics_rate)
        self.rate_bound = np.stack([joint_rate_bounds(row) for row in self.plant])

    # --- set-up ---------------------------------------------------------------------------
    def set_params(self, row: int, rig: RigParams) -> None:
        """Give row ``row`` new true parameters (domain randomisation), screened as on
        construction."""
        check_latencies(rig, self.physics_rate)
        packed = pack_params(rig)
        screen_rig(packed, self.tier, self.physics_rate)
        self.plant[row] = packed
        self.rate_bound[row] = joint_rate_bounds(packed)

    def set_heave(self, row: int, heave: HeaveLike) -> None:
        """Set row ``row``'s heave realisation, with no surge and no pitch (the paper's pure
        heave); arrays are zero-padded to a common length."""
        k = len(heave.amplitude)
        if k > self.heave_amp.shape[1]:
            pad = k - self.heave_amp.shape[1]
            self.heave_amp = np.pad(self.heave_amp, ((0, 0), (0, pad)))
            self.heave_omega = np.pad(self.heave_omega, ((0, 0), (0, pad)))
            self.heave_phase = np.pad(self.heave_phase, ((0, 0), (0, pad)))
            self.surge_pitch = np.pad(self.surge_pitch, ((0, 0), (0, 0), (0, pad)))
        for arr, src in (
            (self.heave_amp, heave.amplitude),
            (self.heave_omega, heave.omega),
            (self.heave_phase, heave.phase),
        ):
            arr[row] = 0.0
            arr[row, :k] = src
        self.surge_pitch[row] = 0.0

    def set_base_motion(self, row: int, motion: BaseMotionLike) -> None:
        """Set row ``row``'s platform motion: heave, surge and pitch on shared frequencies
        (docs/model.md §7); arrays are zero-padded to a common length."""
        self.set_heave(row, motion.heave)
        k = len(motion.heave.amplitude)
        for c, src in enumerate(
            (motion.surge_amplitude, motion.surge_phase, motion.pitch_amplitude, motion.pitch_phase)
        ):
            if len(src) != k:
                raise ValueError(
                    f"motion has {len(src)} surge/pitch entries against {k} heave components: "
                    "expected the same frequencies for all three motions"
                )
            self.surge_pitch[row, c, :k] = src

    def reset_row(self, row: int, q: Sequence[float], qd4: float = 0.0, time: float = 0.0) -> None:
        """Put row ``row`` at rest at ``q`` = (q1, q2, q3, q4) with holding pressures.

        Screens the row's rig at rest at ``q`` (:func:`screen_rig`) and renews its joint-rate
        bounds, since :attr:`plant` may have been redrawn since the last reset.
        """
        screen_rig(self.plant[row], self.tier, self.physics_rate, initial_joints=q)
        self.rate_bound[row] = joint_rate_bounds(self.plant[row])
        self.state[row] = equilibrium_state(self.plant[row], q)
        self.state[row, S_QD + 3] = qd4
        sense_reset(self.plant[row], self.sense[row], self.state[row])
        self.servo_state[row] = 0.0
        self.time[row] = time
        self.command[row] = 0.0

    # --- stepping -------------------------------------------------------------------------
    def step(self, command: np.ndarray, mode: str | int = "valve") -> np.ndarray:
        """Advance every row by one control period holding ``command`` (N, 3); return diag.

        Raises
        ------
        NonFiniteStateError
            If a row's state became non-finite; the row keeps its last finite state. The
            message says what the stiffness screen finds for the row's rig.
        PhysicalBoundsError
            If a row's joint rate exceeds :func:`joint_rate_bounds` (a subclass of the
            above): naming the row, the rate, its value, the bound and the likely cause.
        """
        mode_id = MODES[mode] if isinstance(mode, str) else int(mode)
        np.copyto(self.command, command)
        self.advance_kernel(mode_id)
        self.time += self.n_sub * self.dt
        error = self.step_error(mode)
        if error is not None:
            raise error
        return self.diag

    def advance_kernel(self, mode_id: int) -> None:
        """Run the compiled kernel over one control period for every row, holding
        :attr:`command` in the ``kernel.MODE_*`` ``mode_id``: the threaded driver where
        :func:`use_threads` says so, the serial one otherwise. No clock, no checks: that is
        :meth:`step` (and the env's fused step)."""
        args = (
            self.state, self.servo_state, self.plant, self.nominal, self.gains, self.heave_amp,
            self.heave_omega, self.heave_phase, self.surge_pitch, self.command, mode_id,
            self.tier, self.time, self.dt, self.n_sub, self.diag, self.sense, self.noise_keys,
            self.sensor_noise,
        )  # fmt: skip
        if use_threads(self.n):
            kernel.advance_parallel(*args)
        else:
            kernel.advance(*args, self.kernel_scratch())

    def kernel_scratch(self) -> np.ndarray:
        """The serial kernel's work space for this batch's sub-steps and base motion
        (:func:`heave_gym.sim.kernel.scratch_size` floats), kept between calls and renewed
        when :meth:`set_heave` or :meth:`set_base_motion` lengthen the motion arrays."""
        size = kernel.scratch_size(self.n_sub, self.heave_amp.shape[1])
        if self._kernel_scratch.shape[0] != size:
            self._kernel_scratch = np.empty(size)
        return self._kernel_scratch

    def step_error(self, mode: str | int) -> NonFiniteStateError | None:
        """What is wrong after the last step, or None: a row whose state became non-finite
        (:class:`NonFiniteStateError`) or, else, a joint rate beyond its bound
        (:class:`PhysicalBoundsError`, the rate furthest beyond); the message names the row,
        time, state, command (in ``mode``) and the stiffness screen's verdict. The env's fused
        step (``heave_gym.envs.task``) raises the same errors through it."""
        if self.diag[:, kernel.D_NONFINITE].any():
            row = int(np.flatnonzero(self.diag[:, kernel.D_NONFINITE])[0])
            return NonFiniteStateError(
                f"non-finite physics state in rig {row} at t = {self.time[row]:.4f} s; last "
                f"finite state {np.array2string(self.state[row], precision=6)}, command "
                f"{self.command[row].tolist()} (mode {mode}); "
                + _likely_cause(self.plant[row], self.tier, self.physics_rate)
            )
        if not kernel.joint_rates_exceed(self.state, self.rate_bound):
            return None
        ratio = np.abs(self.state[:, S_QD : S_QD + 3]) / self.rate_bound
        row, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        value = self.state[row, S_QD + j]
        return PhysicalBoundsError(
            f"rig {row} left its physical bounds at t = {self.time[row]:.4f} s: "
            f"{JOINT_RATE_NAMES[j]} = {value:.4g}, beyond the bound "
            f"{self.rate_bound[row, j]:.4g} ({JOINT_RATE_FACTOR:g} x the fastest the "
            f"{CYLINDER_NAMES[j]} valve can drive it); state "
            f"{np.array2string(self.state[row], precision=6)}, command "
            f"{self.command[row].tolist()} (mode {mode}); "
            + _likely_cause(self.plant[row], self.tier, self.physics_rate)
        )

    # --- read-outs ------------------------------------------------------------------------
    def tool_point(self) -> np.ndarray:
        """Local tool point of every row (m), (N, 2)."""
        return tool_point(self.plant, self.state)


def natural_frequency_hz(p: np.ndarray) -> float:
    """Small-angle free-swing frequency √(m_C g L_C / J_P) / 2π (Hz) of the payload."""
    jp = p[P_JC] + p[P_MC] * p[P_LC] ** 2
    return math.sqrt(p[P_MC] * p[P_G] * p[P_LC] / jp) / (2.0 * math.pi)
