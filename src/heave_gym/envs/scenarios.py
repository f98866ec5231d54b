"""Scenario definitions (``configs/scenarios/*.yaml``): duration, reference, start and heave.

A scenario's reference is a path of the tool point in the *global* frame (the frame of the
quay or the target vessel). The env gives the controller the local reference, the global one
minus the platform heave measured by the MRU, as the paper does for scenario C.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from heave_gym.envs._compiled import (
    REF_HOLD,
    REF_LINE,
    TIMING_MINIMUM_JERK,
    TIMING_TRAPEZOIDAL,
)
from heave_gym.envs._compiled import reference as compiled_reference
from heave_gym.model import platform
from heave_gym.model.kinematics import inverse_kinematics
from heave_gym.params import (
    Integer,
    NonNegative,
    PlatformParams,
    Positive,
    Real,
    RigParams,
    config_dir,
    format_validation_error,
    load_yaml,
    merge_overrides,
)

__all__ = [
    "SCENARIO_NAMES",
    "Scenario",
    "check_scenario",
    "load_scenario",
    "reference_at",
    "reference_vector",
]

SCENARIO_NAMES = ("A", "B", "C", "SeaState", "Vessel")

Point = tuple[Real, Real]


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Reference(_Frozen):
    """Global tool-point reference: ``hold`` at ``start``, or a ``line`` from ``start`` to
    ``end`` beginning at ``hold_before`` and lasting ``move_duration`` (m, s) on its ``timing``
    law: ``minimum_jerk`` (s = 10τ³ − 15τ⁴ + 6τ⁵), or ``trapezoidal``, a path planner's
    constant speed with constant-acceleration ramps of ``ramp_time`` (s) at both ends
    (docs/model.md §12)."""

    kind: Literal["hold", "line"]
    start: Point
    end: Point | None = None
    hold_before: NonNegative = 0.0
    move_duration: Positive = 1.0
    timing: Literal["minimum_jerk", "trapezoidal"] = "minimum_jerk"
    ramp_time: Positive | None = None

    @model_validator(mode="after")
    def _line_has_end(self) -> Reference:
        if self.kind == "line" and self.end is None:
            raise ValueError("reference.end: expected an end point [x, y] (m) for kind 'line'")
        if self.timing == "trapezoidal":
            ramp = self.ramp_time
            if ramp is None or not ramp <= 0.5 * self.move_duration:
                raise ValueError(
                    f"reference.ramp_time = {ramp}: expected a ramp time (s) of at most half "
                    f"of move_duration = {self.move_duration} s for timing 'trapezoidal'"
                )
        return self

    @property
    def peak_speed(self) -> float:
        """Largest reference speed along the line (m/s); 0 for ``hold``."""
        if self.kind == "hold" or self.end is None:
            return 0.0
        length = float(np.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1]))
        if self.timing == "trapezoidal":
            assert self.ramp_time is not None
            return length / (self.move_duration - self.ramp_time)
        return 1.875 * length / self.move_duration  # ds/dτ peaks at 30/16 at τ = ½

    @property
    def move_end(self) -> float:
        """Time the line reaches ``end`` (s); 0 for ``hold``."""
        return self.hold_before + self.move_duration if self.kind == "line" else 0.0


class Metrics(_Frozen):
    """When a scenario's windowed metrics start (s from the reset; docs/model.md §12):
    ``tracking_from`` for the RMS tool-point error after the transient, ``residual_from``
    for the residual payload swing (its largest and RMS |q4|). 0 measures the whole episode;
    a window that starts after an episode's end (a shortened or terminated episode) measures
    its last step."""

    tracking_from: NonNegative = 0.0
    residual_from: NonNegative = 0.0


class Initial(_Frozen):
    """Start: local tool point (m), payload angle (rad) ± a uniform spread, payload rate."""

    tool_point: Point
    pendulum_angle: Real
    pendulum_angle_spread: NonNegative = 0.0
    pendulum_rate: Real = 0.0


class Heave(_Frozen):
    """Platform motion: ``still``, the paper's ``sine`` heave (m, Hz, rad), ``jonswap`` heave
    with Hs (m) and Tp (s) drawn uniformly per episode from the given ranges, or ``vessel``:
    the surge, heave and pitch of the vessel ``vessel`` (``configs/vessels/<name>.yaml``) in
    such a JONSWAP sea (docs/model.md §7.2)."""

    kind: Literal["still", "sine", "jonswap", "vessel"]
    amplitude: NonNegative = 0.0
    frequency: Positive = 1.0
    phase: Real = 0.0
    hs: tuple[Positive, Positive] | None = None
    tp: tuple[Positive, Positive] | None = None
    gamma: Annotated[Real, Field(ge=1.0)] = 3.3
    n_components: Annotated[Integer, Field(ge=1)] = 64
    vessel: str | None = None

    @model_validator(mode="after")
    def _jonswap_ranges(self) -> Heave:
        if self.kind == "vessel":
            if self.vessel is None:
                raise ValueError("heave.vessel: expected a vessel name for kind 'vessel'")
            platform.load_vessel(self.vessel)  # raises naming the known vessels
        if self.kind in ("jonswap", "vessel"):
            for name in ("hs", "tp"):
                value = getattr(self, name)
                if value is None or not value[0] <= value[1]:
                    raise ValueError(
                        f"heave.{name} = {value}: expected a range [low, high] with low <= high"
                    )
        return self


class Scenario(_Frozen):
    """One task: its name, what it asks for and the paper's claim it tests
    (``description``, one line), the metric its benchmark summary ranks policies by
    (``primary_metric``, a name in :class:`heave_gym.metrics.EpisodeMetrics`), duration (s),
    global reference, initial state, heave and the windows of its metrics."""

    name: str
    description: str
    primary_metric: str
    duration: Positive
    reference: Reference
    initial: Initial
    heave: Heave
    metrics: Metrics = Metrics()

    @model_validator(mode="after")
    def _line_starts_in_time(self) -> Scenario:
        ref = self.reference
        if ref.kind == "line" and ref.hold_before >= self.duration:
            raise ValueError(
                f"reference.hold_before = {ref.hold_before}: expected a start of the line "
                f"before the end of the episode (duration = {self.duration} s)"
            )
        return self

    def draw_motion(
        self, rng: np.random.Generator, limits: PlatformParams
    ) -> platform.PlatformMotion:
        """This episode's platform motion (the JONSWAP draws consume ``rng``): heave alone for
        every kind but ``vessel``, whose three motions are scaled into ``limits``."""
        heave = self.heave
        if heave.kind != "vessel":
            return platform.PlatformMotion.pure_heave(self.draw_heave(rng, limits.heave_limit))
        assert heave.hs is not None and heave.tp is not None and heave.vessel is not None
        hs = float(rng.uniform(*heave.hs))
        tp = float(rng.uniform(*heave.tp))
        motion, _ = platform.vessel_motion(
            platform.load_vessel(heave.vessel), hs, tp, heave.gamma, rng, self.duration,
            (limits.surge_limit, limits.heave_limit, limits.pitch_limit), heave.n_components,
        )  # fmt: skip
        return motion

    def draw_heave(self, rng: np.random.Generator, heave_limit: float) -> platform.HeaveComponents:
        """This episode's heave realisation (the JONSWAP draws consume ``rng``); a ``vessel``
        scenario's heave is part of :meth:`draw_motion`."""
        heave = self.heave
        if heave.kind == "vessel":
            raise ValueError("heave.kind = 'vessel': draw the platform's motion with draw_motion")
        if heave.kind == "still":
            return platform.still()
        if heave.kind == "sine":
            return platform.sine(heave.amplitude, heave.frequency, heave.phase)
        assert heave.hs is not None and heave.tp is not None
        hs = float(rng.uniform(*heave.hs))
        tp = float(rng.uniform(*heave.tp))
        return platform.jonswap(
            hs, tp, heave.gamma, rng, self.duration, heave_limit, heave.n_components
        )


def load_scenario(
    name_or_path: str | Path | Scenario, overrides: Mapping[str, Any] | None = None
) -> Scenario:
    """Load a scenario by name (``"A"``, ``"B"``, ``"C"``, ``"SeaState"``), YAML path or
    :class:`Scenario`, with ``overrides`` deep-merged onto it (``params.merge_overrides``).

    Raises
    ------
    ValueError
        For an unknown name, a missing file, an unknown override key, or a field that fails
        validation (named, with its value and what was expected; NaN and infinity are refused).
    """
    if isinstance(name_or_path, Scenario):
        data, source = name_or_path.model_dump(), repr(name_or_path.name)
    else:
        path = Path(name_or_path)
        if not path.suffix:
            if str(name_or_path) not in SCENARIO_NAMES:
                raise ValueError(
                    f"scenario = {name_or_path!r}: expected one of {list(SCENARIO_NAMES)} or a "
                    "YAML file path"
                )
            path = config_dir() / "scenarios" / f"{name_or_path}.yaml"
        data = load_yaml(path, "scenario file")  # ValueError for a bad file (docs/howto.md)
        source = repr(str(path))
    if overrides:
        # optional fields absent from the file can be set too
        data = merge_overrides(_with_optional_fields(data), overrides, "")
    try:
        return Scenario.model_validate(data)
    except ValidationError as error:
        raise ValueError(
            format_validation_error(error, f"scenario {source}").replace(
                f"invalid scenario {source}: ", f"scenario {source} is invalid: "
            )
        ) from None


def _with_optional_fields(data: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` with every optional field of the scenario's sections present (as its default),
    so overrides can set fields a YAML file leaves out."""
    out = dict(data)
    sections = (("reference", Reference), ("initial", Initial), ("heave", Heave),
                ("metrics", Metrics))  # fmt: skip
    for name, model in sections:
        optional = not Scenario.model_fields[name].is_required()
        section = out.get(name, {} if optional else None)  # an optional section may be absent
        if isinstance(section, Mapping):
            defaults = {
                key: field.default
                for key, field in model.model_fields.items()
                if not field.is_required()
            }
            out[name] = {**defaults, **section}
    return out


def check_scenario(
    scenario: Scenario,
    rig: RigParams,
    max_pendulum_angle: float,
    speed_limit: float | None = None,
) -> None:
    """Refuse a scenario the rig cannot run, naming the field.

    Checked: the heave amplitude within the platform's stroke ``platform.heave_limit``; the
    initial payload angle (with its spread) below the termination angle
    ``max_pendulum_angle``; the initial tool point, and the reference along its whole path
    seen from the heaving platform (global reference minus heave, frame L), inside the rig's
    workspace (:func:`heave_gym.model.kinematics.inverse_kinematics`); the line's peak
    reference speed (:attr:`Reference.peak_speed`) within ``speed_limit`` (m/s, the
    tool-point command's full scale, analytic.yaml ``toolpoint_speed_limit``), when given.

    Raises
    ------
    ValueError
        Naming the scenario, the field, its value and the limit.
    """
    name = f"scenario {scenario.name!r}"
    stroke = rig.platform.heave_limit
    heave = scenario.heave
    if heave.kind == "sine" and heave.amplitude > stroke:
        raise ValueError(
            f"{name}: heave.amplitude = {heave.amplitude} m: expected at most the platform's "
            f"stroke platform.heave_limit = {stroke} m"
        )
    initial = scenario.initial
    widest = abs(initial.pendulum_angle) + initial.pendulum_angle_spread
    if widest >= max_pendulum_angle:
        raise ValueError(
            f"{name}: initial.pendulum_angle = {initial.pendulum_angle} rad (spread "
            f"{initial.pendulum_angle_spread} rad): expected |angle| + spread below the "
            f"termination angle max_pendulum_angle = {max_pendulum_angle:.4g} rad"
        )
    if inverse_kinematics(rig, tuple(initial.tool_point), n_scan=101) is None:
        raise ValueError(
            f"{name}: initial.tool_point = {list(initial.tool_point)} m: expected a point inside "
            "the rig's workspace (reachable within the joint limits)"
        )
    swing = {"still": 0.0, "sine": heave.amplitude, "jonswap": stroke, "vessel": stroke}[heave.kind]
    # a vessel's motion is scaled into the platform's surge, heave and pitch limits together
    # (docs/model.md §7.2): its pose envelope is every corner of those limits
    surge = rig.platform.surge_limit if heave.kind == "vessel" else 0.0
    pitch = rig.platform.pitch_limit if heave.kind == "vessel" else 0.0
    ref = scenario.reference
    field = "reference.start" if ref.kind == "hold" else "reference.start/end"
    if ref.kind == "hold":
        points = [np.asarray(ref.start, dtype=np.float64)]
    else:
        start, end = np.asarray(ref.start), np.asarray(ref.end)
        points = [start + s * (end - start) for s in np.linspace(0.0, 1.0, 6)]
    for point in points:
        for dx, dz, theta in itertools.product(
            sorted({-surge, 0.0, surge}), sorted({-swing, 0.0, swing}), sorted({-pitch, 0.0, pitch})
        ):
            # frame L of the platform at surge dx, heave dz, pitch θ: l = Rᵀ(θ) (r − (dx, dz))
            # (eq. P4), so the pitch turns the reference about joint 1 by its lever arm
            gx, gy = float(point[0]) - dx, float(point[1]) - dz
            c, s_ = math.cos(theta), math.sin(theta)
            local = (c * gx + s_ * gy, -s_ * gx + c * gy)
            if inverse_kinematics(rig, local, n_scan=101) is None:
                raise ValueError(
                    f"{name}: {field} = {_point_text(ref)}: the local reference "
                    f"[{local[0]:.3f}, {local[1]:.3f}] m (global seen from the platform at "
                    f"surge {dx:+.3f} m, heave {dz:+.3f} m, pitch {theta:+.3f} rad) is outside "
                    "the rig's workspace; expected a path the rig can reach over the "
                    "platform's whole pose envelope"
                )
    speed = scenario.reference.peak_speed
    if speed_limit is not None and speed > speed_limit:
        raise ValueError(
            f"{name}: reference.move_duration = {scenario.reference.move_duration} s gives a "
            f"peak reference speed of {speed:.3g} m/s: expected at most the tool-point "
            f"command's toolpoint_speed_limit = {speed_limit} m/s (a longer move_duration)"
        )


def _point_text(ref: Reference) -> str:
    return str(list(ref.start)) if ref.kind == "hold" else f"{list(ref.start)} -> {list(ref.end)}"


def reference_vector(reference: Reference) -> np.ndarray:
    """The packed reference (kind, x0, y0, x1, y1, hold_before, move_duration, timing,
    ramp_time) the compiled task reads (``envs._compiled.reference``)."""
    end = reference.end if reference.end is not None else reference.start
    kind = REF_LINE if reference.kind == "line" else REF_HOLD
    trapezoidal = reference.timing == "trapezoidal"
    timing = TIMING_TRAPEZOIDAL if trapezoidal else TIMING_MINIMUM_JERK
    ramp = reference.ramp_time if trapezoidal and reference.ramp_time is not None else 0.0
    return np.array(
        [kind, *reference.start, *end, reference.hold_before, reference.move_duration, timing,
         ramp],
        dtype=np.float64,
    )  # fmt: skip


def reference_at(reference: Reference, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Global reference position (…, 2) (m) and velocity (…, 2) (m/s) at times ``t`` (s)."""
    times = np.asarray(t, dtype=np.float64)
    packed = reference_vector(reference)
    values = np.array([compiled_reference(packed, float(time)) for time in times.ravel()])
    values = values.reshape(*times.shape, 4)
    return values[..., :2], values[..., 2:]
