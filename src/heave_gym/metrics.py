"""Episode metrics of the benchmark: tracking, payload swing, actuator use and safety.

An :class:`Episode` holds what an env reports per step in ``info`` (true, noise-free values),
plus the rewards, costs and actions, and the rig's joint limits. :func:`episode_metrics` turns
it into the numbers of the benchmark tables (:class:`EpisodeMetrics`), and
:func:`record_episode` rolls out any object with Stable-Baselines3's ``predict()`` (an SB3
model or :class:`heave_gym.controllers.AnalyticController`) through a Gymnasium env.

Conventions: one record per :meth:`step`, with the values *after* the step (the reset state is
not a row); times in s from the reset; the tool point and its reference in the global frame
(m); angles in rad unless a name ends in ``_deg``. The windowed metrics start at the times the
scenario's ``metrics`` section states (docs/model.md §12): the RMS tool-point error after the
transient from ``tracking_from``, the residual swing from ``residual_from``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np

__all__ = [
    "PLATFORM_MOTIONS",
    "SATURATION_THRESHOLD",
    "SETTLING_BAND",
    "Episode",
    "EpisodeContext",
    "EpisodeMetrics",
    "Policy",
    "episode_context",
    "episode_metrics",
    "payload_error",
    "record_episode",
    "settling_time",
]

SETTLING_BAND = math.radians(2.0)
"""Half-width (rad) of the band |q4| ≤ 2° the payload settles into."""

PLATFORM_MOTIONS = ("platform_heave", "platform_surge", "platform_pitch")
"""The platform's motions an :class:`Episode` keeps when the env's info reports them (the
env's truth fields: heave z and surge x in m, pitch θ in rad)."""

SATURATION_THRESHOLD = 0.999
"""|spool position| at or above which a valve counts as saturated (-)."""


@dataclass(frozen=True)
class EpisodeContext:
    """What the metrics need from the task beyond the per-step records.

    Attributes
    ----------
    tracking_from, residual_from : float
        Start (s from the reset) of the RMS tool-point error after the transient and of the
        residual payload swing (the scenario's ``metrics`` section; 0 = the whole episode).
    pendulum_length : float
        L_C, hinge to payload centre of mass of the nominal rig (m); NaN when unknown (the
        payload error is then NaN).
    swing_period : float
        The nominal payload's small-swing period 2π √(J_P / (m_C g L_C)) (s, docs/model.md
        §10.1): how long the payload must stay in the band at the end of the record to count
        as settled (:func:`settling_time`'s ``hold``); 0 when unknown.
    """

    tracking_from: float = 0.0
    residual_from: float = 0.0
    pendulum_length: float = math.nan
    swing_period: float = 0.0


def episode_context(env_or_task: Any) -> EpisodeContext:
    """The :class:`EpisodeContext` of a heave_gym env (single, vector, wrapped) or its task:
    the scenario's metric windows and the nominal rig's pendulum length."""
    unwrapped = getattr(env_or_task, "unwrapped", env_or_task)
    task = getattr(unwrapped, "task", unwrapped)
    scenario = getattr(task, "scenario", None)
    rig = getattr(task, "rig", None)
    if scenario is None or rig is None:
        raise ValueError(
            f"env of type {type(env_or_task).__name__}: expected a heave_gym env (its task's "
            "scenario and rig give the metric windows and the pendulum length)"
        )
    pendulum = rig.pendulum
    return EpisodeContext(
        tracking_from=float(scenario.metrics.tracking_from),
        residual_from=float(scenario.metrics.residual_from),
        pendulum_length=float(pendulum.length),
        swing_period=2.0
        * math.pi
        * math.sqrt(pendulum.hinge_inertia / (pendulum.mass * rig.gravity * pendulum.length)),
    )


class Policy(Protocol):
    """Anything with Stable-Baselines3's ``predict()``."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]: ...


@dataclass(frozen=True)
class Episode:
    """One recorded episode: per-step arrays (T rows) from the env's ``info`` dicts.

    Attributes
    ----------
    time : (T,) ndarray
        Time after each step (s).
    tool_point, tool_point_ref : (T, 2) ndarray
        True global tool point and its reference (m).
    tool_point_error : (T,) ndarray
        |tool_point − tool_point_ref| (m).
    pendulum_angle : (T,) ndarray
        True payload angle q4 from the downward vertical (rad).
    q : (T, 4) ndarray
        True joints q1 (rad), q2 (rad), q3 (m), q4 (rad).
    valve : (T, 3) ndarray
        Spool positions (-), |u| ≤ 1.
    pressures : (T, 6) ndarray
        Chamber pressures p_A then p_B of boom, knuckle, telescope (Pa).
    supply_energy : (T,) ndarray
        Hydraulic energy drawn from the supply during each step (J).
    reward, cost : (T,) ndarray
        Per-step reward and cost (-).
    action : (T, n_act) ndarray
        The policy's actions (-), as passed to ``step``.
    joint_limits : (3, 2) ndarray
        [lower, upper] of q1 (rad), q2 (rad), q3 (m).
    valve_saturation, joint_stop : (T,) ndarray or None
        ``info["cost_terms"]`` flags (1 when a spool command saturated, or a cylinder touched
        an end stop, during the step), when the env reports them.
    platform_heave, platform_surge, platform_pitch : (T,) ndarray or None
        Platform heave z (m), surge x (m) and pitch θ (rad) after each step, when the env
        reports them.
    terminated, truncated : bool
        How the episode ended.
    context : EpisodeContext
        The scenario's metric windows and the pendulum length.
    """

    time: np.ndarray
    tool_point: np.ndarray
    tool_point_ref: np.ndarray
    tool_point_error: np.ndarray
    pendulum_angle: np.ndarray
    q: np.ndarray
    valve: np.ndarray
    pressures: np.ndarray
    supply_energy: np.ndarray
    reward: np.ndarray
    cost: np.ndarray
    action: np.ndarray
    joint_limits: np.ndarray
    valve_saturation: np.ndarray | None = None
    joint_stop: np.ndarray | None = None
    platform_heave: np.ndarray | None = None
    platform_surge: np.ndarray | None = None
    platform_pitch: np.ndarray | None = None
    terminated: bool = False
    truncated: bool = False
    context: EpisodeContext = EpisodeContext()

    def __post_init__(self) -> None:
        steps = np.shape(self.time)[0] if np.ndim(self.time) == 1 else None
        if steps is None:
            raise ValueError(f"time of shape {np.shape(self.time)}: expected (T,)")
        expected = {
            "tool_point": (steps, 2),
            "tool_point_ref": (steps, 2),
            "tool_point_error": (steps,),
            "pendulum_angle": (steps,),
            "q": (steps, 4),
            "valve": (steps, 3),
            "pressures": (steps, 6),
            "supply_energy": (steps,),
            "reward": (steps,),
            "cost": (steps,),
            "joint_limits": (3, 2),
        }
        for name, shape in expected.items():
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(
                    f"Episode.{name} of shape {np.shape(getattr(self, name))}: expected {shape}"
                )
        if np.ndim(self.action) != 2 or np.shape(self.action)[0] != steps:
            raise ValueError(
                f"Episode.action of shape {np.shape(self.action)}: expected ({steps}, n_act)"
            )
        for name in ("valve_saturation", "joint_stop", *PLATFORM_MOTIONS):
            value = getattr(self, name)
            if value is not None and np.shape(value) != (steps,):
                raise ValueError(
                    f"Episode.{name} of shape {np.shape(value)}: expected ({steps},) or None"
                )

    def __len__(self) -> int:
        return int(np.shape(self.time)[0])

    @classmethod
    def from_steps(
        cls,
        infos: Sequence[Mapping[str, Any]],
        rewards: Sequence[float],
        actions: Sequence[np.ndarray],
        joint_limits: np.ndarray | Sequence[Sequence[float]],
        terminated: bool = False,
        truncated: bool = False,
        context: EpisodeContext | None = None,
    ) -> Episode:
        """Build an episode from the per-step ``info`` dicts, rewards and actions of an env
        (``context``: its :func:`episode_context`; None measures every window from 0)."""
        if not (len(infos) == len(rewards) == len(actions)):
            raise ValueError(
                f"{len(infos)} infos, {len(rewards)} rewards, {len(actions)} actions: expected "
                "one of each per step"
            )
        if len(infos) == 0:
            raise ValueError("infos: expected at least one step")

        def column(key: str) -> np.ndarray:
            try:
                return np.array([info[key] for info in infos], dtype=np.float64)
            except KeyError:
                raise ValueError(
                    f"info[{key!r}] missing: expected a heave_gym env's info"
                ) from None

        def cost_term(name: str) -> np.ndarray | None:
            if not all(name in info.get("cost_terms", {}) for info in infos):
                return None
            return np.array([info["cost_terms"][name] for info in infos], dtype=np.float64)

        return cls(
            time=column("time"),
            tool_point=column("tool_point"),
            tool_point_ref=column("tool_point_ref"),
            tool_point_error=column("tool_point_error"),
            pendulum_angle=column("pendulum_angle"),
            q=column("q"),
            valve=column("valve"),
            pressures=column("pressures"),
            supply_energy=column("supply_energy"),
            reward=np.asarray(rewards, dtype=np.float64),
            cost=column("cost"),
            action=np.array([np.asarray(a, dtype=np.float64).reshape(-1) for a in actions]),
            joint_limits=np.asarray(joint_limits, dtype=np.float64),
            valve_saturation=cost_term("valve_saturation"),
            joint_stop=cost_term("joint_stop"),
            **{
                name: column(name) if all(name in i for i in infos) else None
                for name in PLATFORM_MOTIONS
            },
            terminated=bool(terminated),
            truncated=bool(truncated),
            context=context if context is not None else EpisodeContext(),
        )


@dataclass(frozen=True)
class EpisodeMetrics:
    """The benchmark's per-episode numbers (SI units; ``_deg`` in degrees).

    Attributes
    ----------
    rms_tool_point_error, peak_tool_point_error : float
        RMS and maximum global tool-point error (m).
    rms_tool_point_error_after_transient : float
        RMS global tool-point error over the steps at or after the scenario's
        ``metrics.tracking_from`` (m).
    rms_payload_error : float
        RMS distance of the payload's centre of mass from where it would hang at rest below
        the reference, P_ref − (0, L_C), global frame (m): the line followed *and* the payload
        still; NaN without the pendulum length.
    rms_pendulum_angle, peak_pendulum_angle : float
        RMS and maximum |q4| (rad); ``*_deg`` the same in degrees.
    residual_pendulum_angle, rms_residual_pendulum_angle : float
        Maximum and RMS |q4| over the steps at or after the scenario's
        ``metrics.residual_from`` (rad): the swing left after the transient; ``*_deg`` the
        same in degrees.
    settling_time : float
        Time (s) after which |q4| stays within ±2°: 0 if never outside, ``inf`` if outside at
        the end of the record or back inside for less than one swing period (see
        :func:`settling_time`).
    valve_saturation_fraction : float
        Fraction of steps with any |spool position| ≥ :data:`SATURATION_THRESHOLD`.
    valve_command_saturation_fraction : float
        Fraction of steps the env flagged a saturated spool *command*
        (``info["cost_terms"]["valve_saturation"]``); NaN if not recorded.
    joint_stop_steps : int
        Steps with end-stop contact (``info["cost_terms"]["joint_stop"]``); -1 if not recorded.
    min_joint_limit_margin : float
        Smallest distance of q1..q3 to a joint limit over the episode, as a fraction of that
        joint's range (0.5 at mid-range, negative beyond a limit).
    min_joint_limit_margin_joint : int
        Which joint (0, 1, 2 for q1, q2, q3) had that smallest margin.
    supply_energy : float
        Hydraulic energy drawn from the supply over the episode (J).
    episode_return, total_cost : float
        Sum of rewards and of costs (-).
    length : int
        Number of steps.
    duration : float
        Time of the last record (s).
    terminated : bool
        Whether the episode ended by termination (not by the time limit).
    """

    rms_tool_point_error: float
    peak_tool_point_error: float
    rms_tool_point_error_after_transient: float
    rms_payload_error: float
    rms_pendulum_angle: float
    peak_pendulum_angle: float
    rms_pendulum_angle_deg: float
    peak_pendulum_angle_deg: float
    residual_pendulum_angle: float
    residual_pendulum_angle_deg: float
    rms_residual_pendulum_angle: float
    rms_residual_pendulum_angle_deg: float
    settling_time: float
    valve_saturation_fraction: float
    valve_command_saturation_fraction: float
    joint_stop_steps: int
    min_joint_limit_margin: float
    min_joint_limit_margin_joint: int
    supply_energy: float
    episode_return: float
    total_cost: float
    length: int
    duration: float
    terminated: bool

    def as_dict(self) -> dict[str, float | int | bool]:
        """The metrics as a plain dict (JSON-ready apart from ``inf``/``nan``)."""
        return asdict(self)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values))))


def _window(time: np.ndarray, start: float) -> np.ndarray:
    """Mask of the steps at or after ``start`` (s); the last step when ``start`` lies beyond
    the record (an episode ended early still has a value)."""
    mask = time >= start
    if not mask.any():
        mask = np.zeros(time.shape, dtype=bool)
        mask[-1] = True
    return mask


def payload_error(episode: Episode) -> np.ndarray:
    """Per step, the distance (m) of the payload's centre of mass, P + L_C (sin q4, −cos q4),
    from where it hangs at rest below the reference, P_ref − (0, L_C), global frame (q4 from
    the downward vertical, docs/model.md eqs. 22–23). NaN without the pendulum length."""
    length = episode.context.pendulum_length
    angle = episode.pendulum_angle
    dx = episode.tool_point[:, 0] + length * np.sin(angle) - episode.tool_point_ref[:, 0]
    dy = episode.tool_point[:, 1] - length * np.cos(angle) - (episode.tool_point_ref[:, 1] - length)
    return np.hypot(dx, dy)


def settling_time(
    time: np.ndarray, angle: np.ndarray, band: float = SETTLING_BAND, hold: float = 0.0
) -> float:
    """Time (s) after which |angle| stays within ``band`` (rad) until the end of the record.

    The last exit from the band is located by linear interpolation between the last sample
    outside (|angle| > band) and the next sample: the time at which |angle| crosses ``band``.
    A swing larger than the band passes through it twice a period, so a record that ends
    less than ``hold`` (s) after the last exit cannot show that the payload settled: with
    ``hold`` one swing period, a swing caught near zero at the end is not taken for settled.

    Returns
    -------
    float
        0.0 if |angle| never exceeds ``band``; ``math.inf`` if the last sample is still outside,
        or the record ends less than ``hold`` after the last exit (the payload did not settle
        within the record); otherwise the crossing time (s).
    """
    time = np.asarray(time, dtype=np.float64)
    magnitude = np.abs(np.asarray(angle, dtype=np.float64))
    if time.shape != magnitude.shape or time.ndim != 1:
        raise ValueError(
            f"time of shape {time.shape} and angle of shape {magnitude.shape}: expected two "
            "equal 1-D shapes"
        )
    if not band > 0:
        raise ValueError(f"band = {band!r}: expected a positive angle (rad)")
    if not hold >= 0:
        raise ValueError(f"hold = {hold!r}: expected a non-negative time (s)")
    outside = np.flatnonzero(magnitude > band)
    if outside.size == 0:
        return 0.0
    last = int(outside[-1])
    if last == magnitude.size - 1:
        return math.inf
    t0, t1 = time[last], time[last + 1]
    a0, a1 = magnitude[last], magnitude[last + 1]
    crossing = float(t0 + (a0 - band) / (a0 - a1) * (t1 - t0))
    return crossing if time[-1] - crossing >= hold else math.inf


def episode_metrics(episode: Episode, band: float = SETTLING_BAND) -> EpisodeMetrics:
    """Compute the benchmark metrics of ``episode`` (see :class:`EpisodeMetrics`).

    Parameters
    ----------
    episode
        The recorded episode.
    band
        Settling band half-width for q4 (rad), 2° by default.
    """
    if len(episode) == 0:
        raise ValueError("episode: expected at least one step")
    angle = np.abs(episode.pendulum_angle)
    limits = episode.joint_limits
    span = limits[:, 1] - limits[:, 0]
    joints = episode.q[:, :3]
    margin = np.minimum(joints - limits[:, 0], limits[:, 1] - joints) / span
    worst = np.unravel_index(int(np.argmin(margin)), margin.shape)
    saturated = np.any(np.abs(episode.valve) >= SATURATION_THRESHOLD, axis=1)
    command_saturation = (
        float(np.mean(episode.valve_saturation > 0))
        if episode.valve_saturation is not None
        else math.nan
    )
    stops = int(np.sum(episode.joint_stop > 0)) if episode.joint_stop is not None else -1
    tracking = _window(episode.time, episode.context.tracking_from)
    residual = _window(episode.time, episode.context.residual_from)
    return EpisodeMetrics(
        rms_tool_point_error=_rms(episode.tool_point_error),
        peak_tool_point_error=float(np.max(episode.tool_point_error)),
        rms_tool_point_error_after_transient=_rms(episode.tool_point_error[tracking]),
        rms_payload_error=_rms(payload_error(episode)),
        rms_pendulum_angle=_rms(angle),
        peak_pendulum_angle=float(np.max(angle)),
        rms_pendulum_angle_deg=math.degrees(_rms(angle)),
        peak_pendulum_angle_deg=math.degrees(float(np.max(angle))),
        residual_pendulum_angle=float(np.max(angle[residual])),
        residual_pendulum_angle_deg=math.degrees(float(np.max(angle[residual]))),
        rms_residual_pendulum_angle=_rms(angle[residual]),
        rms_residual_pendulum_angle_deg=math.degrees(_rms(angle[residual])),
        settling_time=settling_time(
            episode.time, episode.pendulum_angle, band, episode.context.swing_period
        ),
        valve_saturation_fraction=float(np.mean(saturated)),
        valve_command_saturation_fraction=command_saturation,
        joint_stop_steps=stops,
        min_joint_limit_margin=float(margin[worst]),
        min_joint_limit_margin_joint=int(worst[1]),
        supply_energy=float(np.sum(episode.supply_energy)),
        episode_return=float(np.sum(episode.reward)),
        total_cost=float(np.sum(episode.cost)),
        length=len(episode),
        duration=float(episode.time[-1]),
        terminated=episode.terminated,
    )


def _joint_limits(env: Any) -> np.ndarray:
    task = getattr(getattr(env, "unwrapped", env), "task", None)
    rig = getattr(task, "rig", None)
    if rig is None:
        raise ValueError(
            f"env of type {type(env).__name__}: expected a heave_gym env (its task's rig gives "
            "the joint limits)"
        )
    return np.asarray(rig.joint_limits.as_list(), dtype=np.float64)


def record_episode(
    env: Any,
    policy: Policy,
    seed: int | None = None,
    deterministic: bool = True,
    max_steps: int | None = None,
) -> Episode:
    """Roll out ``policy`` for one episode of ``env`` and record it.

    Parameters
    ----------
    env
        A single (not vectorised) heave_gym Gymnasium env, wrapped or not.
    policy
        Anything with Stable-Baselines3's ``predict(obs, state, episode_start,
        deterministic) -> (action, state)``; it is told ``episode_start=[True]`` on the first
        step and its recurrent state is passed back in.
    seed
        Seed of ``env.reset``.
    deterministic
        Passed to ``predict``.
    max_steps
        Stop after this many steps even if the episode has not ended (``truncated`` is then
        False unless the env truncated too).

    Returns
    -------
    Episode
        One row per step.
    """
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps = {max_steps!r}: expected None or a positive integer")
    limits = _joint_limits(env)
    context = episode_context(env)
    observation, _ = env.reset(seed=seed)
    infos: list[Mapping[str, Any]] = []
    rewards: list[float] = []
    actions: list[np.ndarray] = []
    state: Any = None
    start = np.ones(1, dtype=bool)
    terminated = truncated = False
    while not (terminated or truncated):
        action, state = policy.predict(
            observation, state=state, episode_start=start, deterministic=deterministic
        )
        start = np.zeros(1, dtype=bool)
        observation, reward, terminated, truncated, info = env.step(action)
        infos.append(info)
        rewards.append(float(reward))
        actions.append(np.asarray(action))
        if max_steps is not None and len(infos) >= max_steps:
            break
    return Episode.from_steps(infos, rewards, actions, limits, terminated, truncated, context)
