"""Validated, immutable rig parameters (the leftmost stage of docs/architecture.md §2).

The nominal rig lives in ``configs/rig/nominal.yaml``. :func:`load_rig` merges overrides (a
nested dict or the path of a YAML file) onto it and returns a frozen :class:`RigParams`. Every
value is in SI units (m, kg, s, rad, Pa, m³/s, N).

Bad input raises :class:`ValueError` whose message names the field path, the value and what
was expected, e.g. ``links.boom.mass = -1.0: expected a number > 0``.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal, TypeVar

import numpy as np
import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)
from pydantic_core import PydanticCustomError

__all__ = [
    "CylinderParams",
    "Integer",
    "KalmanNoise",
    "LQRKFParams",
    "LQRKFWeights",
    "NonNegative",
    "Positive",
    "Real",
    "RigParams",
    "ValveNullRegion",
    "config_dir",
    "format_validation_error",
    "load_analytic",
    "load_controller_config",
    "load_lqr_kf",
    "load_rig",
    "load_servo",
    "load_yaml",
    "merge_overrides",
    "nominal_rig",
    "parse_yaml",
]


def _real_number(value: object) -> object:
    """A real number as float: int, float or a numpy integer/floating scalar; never a bool or
    a string (``mass: true`` or ``mass: "2"`` is a typo, not 1 kg or 2 kg)."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(
        value, (int, float, np.integer, np.floating)
    ):
        raise PydanticCustomError(
            "real_number",
            "a real number (int or float), not {kind}",
            {"kind": type(value).__name__},
        )
    number = float(value)
    if not math.isfinite(number):
        raise PydanticCustomError("finite_number", "a finite number", {})
    return number


def _integer(value: object) -> object:
    """An integer: int or a numpy integer scalar; never a bool, a float or a string."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise PydanticCustomError(
            "integer", "an integer, not {kind}", {"kind": type(value).__name__}
        )
    return int(value)


Real = Annotated[float, BeforeValidator(_real_number)]
"""A finite real number; bools, strings and None are refused, numpy scalars accepted."""
Integer = Annotated[int, BeforeValidator(_integer)]
"""An integer; bools, floats and strings are refused, numpy integers accepted."""
Positive = Annotated[Real, Field(gt=0.0)]
NonNegative = Annotated[Real, Field(ge=0.0)]

CYLINDER_NAMES = ("boom", "knuckle", "telescope")
JOINT_NAMES = ("q1", "q2", "q3")


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", strict=False, allow_inf_nan=False)


class LinkParams(_Frozen):
    """A revolute link: length, mass, CoM distance from its proximal joint (m), inertia (kg m²)."""

    length: Positive
    mass: Positive
    com: NonNegative
    inertia: Positive


class TelescopeParams(_Frozen):
    """The telescope's inner beam; its CoM is ``com_from_tip`` (m) back from the tool point."""

    length: Positive
    mass: Positive
    com_from_tip: NonNegative
    inertia: Positive


class Links(_Frozen):
    boom: LinkParams
    knuckle: LinkParams
    telescope: TelescopeParams


class PendulumParams(_Frozen):
    """Payload on an unactuated hinge at P: mass (kg), hinge-to-CoM length L_C (m),
    inertia J_C about the CoM (kg m²), hinge damping b (N m s/rad).

    The mass is at most 1000 kg: about 36 kg already takes the knuckle cylinder to its relief
    pressure at the nominal pose; far beyond, the rates lose their precision (1e20 kg divided
    by zero in the stiffness screen)."""

    mass: Annotated[Positive, Field(le=1000.0)]
    length: Positive
    inertia: NonNegative
    damping: NonNegative

    @property
    def hinge_inertia(self) -> float:
        """J_P = J_C + m_C L_C² (kg m²), the inertia about the hinge P."""
        return self.inertia + self.mass * self.length**2


class JointLimits(_Frozen):
    """Mechanical joint limits [lower, upper]: q1, q2 in rad, q3 in m."""

    q1: tuple[Real, Real]
    q2: tuple[Real, Real]
    q3: tuple[Real, Real]

    @model_validator(mode="after")
    def _ordered(self) -> JointLimits:
        for name in JOINT_NAMES:
            lower, upper = getattr(self, name)
            if not lower < upper:
                raise ValueError(
                    f"joint_limits.{name} = [{lower}, {upper}]: expected lower < upper"
                )
        return self

    def as_list(self) -> list[tuple[float, float]]:
        return [self.q1, self.q2, self.q3]


class HydraulicParams(_Frozen):
    """Supply, tank and relief pressure (Pa), effective bulk modulus (Pa), laminar band (Pa)."""

    supply_pressure: Positive
    tank_pressure: NonNegative
    relief_pressure: Positive
    bulk_modulus: Positive
    laminar_pressure: Positive

    @model_validator(mode="after")
    def _pressures_ordered(self) -> HydraulicParams:
        if not self.supply_pressure > self.tank_pressure:
            raise ValueError(
                f"hydraulics.supply_pressure = {self.supply_pressure}: expected a value above "
                f"hydraulics.tank_pressure = {self.tank_pressure}"
            )
        if not self.relief_pressure >= self.supply_pressure:
            raise ValueError(
                f"hydraulics.relief_pressure = {self.relief_pressure}: expected a value at or "
                f"above hydraulics.supply_pressure = {self.supply_pressure}"
            )
        return self


class ValveParams(_Frozen):
    """Second-order spool dynamics: natural frequency ω_v (rad/s), damping ratio ζ_v (-)."""

    natural_frequency: Positive
    damping_ratio: Positive


Fraction = Annotated[Real, Field(ge=0.0, lt=1.0)]
"""A non-negative fraction of the full spool stroke, below 1."""


class ValveNullRegion(_Frozen):
    """One valve's null region (docs/model.md §3.2); travels are fractions of the full stroke.

    ``leakage_flow`` (m³/s) is the datasheet's internal leakage P→T at null with blocked ports,
    measured at the pressure drop ``leakage_pressure`` (Pa); it is laminar (the spool-sleeve
    clearance) and closes linearly over ``leakage_closing_travel``. ``overlap`` is the metering
    edges' lap (deadband), ``hysteresis`` the width of the command hysteresis loop,
    ``threshold`` the smallest command change that moves the spool, ``bias`` the null bias
    added to the command. All zero (the defaults) is the critically centred ideal valve.
    """

    leakage_flow: NonNegative = 0.0
    leakage_pressure: Positive = 1.0e7
    leakage_closing_travel: Annotated[Real, Field(gt=0.0, lt=1.0)] = 0.03
    overlap: Fraction = 0.0
    hysteresis: Fraction = 0.0
    threshold: Fraction = 0.0
    bias: Annotated[Real, Field(gt=-1.0, lt=1.0)] = 0.0


class CylinderParams(_Frozen):
    """One differential cylinder with its servo valve.

    Geometry (m): bore and rod diameters; pins at ``pin_base`` and ``pin_link`` from the joint,
    the angle between the pin rays being ``angle_offset + q`` (rad); the cylinder extension is
    ``x = l(q) - closed_length`` with ``0 <= x <= stroke``. For the telescope the cylinder acts
    along the joint and ``l(q) = q``. Dead volumes (m³), leakage A→B (m³/(s Pa)), Coulomb (N)
    and viscous (N s/m) friction, valve nominal flow per land (m³/s) at its pressure drop (Pa).
    Seal friction of the LuGre law (docs/model.md §3.5): breakaway force as a multiple of the
    Coulomb force, F_S = ``breakaway_ratio`` · F_C (−, ≥ 1), Stribeck velocity v_s (m/s),
    bristle stiffness σ0 (N/m) and bristle damping σ1 (N s/m).
    """

    bore: Positive
    rod: Positive
    pin_base: NonNegative
    pin_link: NonNegative
    angle_offset: Real
    closed_length: Real
    stroke: Positive
    dead_volume_a: Positive
    dead_volume_b: Positive
    leakage: NonNegative
    coulomb_friction: NonNegative
    viscous_friction: NonNegative
    valve_nominal_flow: Positive
    valve_nominal_pressure_drop: Positive
    breakaway_ratio: Annotated[Real, Field(ge=1.0)]
    stribeck_velocity: Positive
    bristle_stiffness: Positive
    bristle_damping: NonNegative
    null_region: ValveNullRegion = ValveNullRegion()

    @model_validator(mode="after")
    def _rod_fits(self) -> CylinderParams:
        if not self.rod < self.bore:
            raise ValueError(f"rod = {self.rod}: expected a rod thinner than bore = {self.bore}")
        closing = self.null_region.leakage_closing_travel
        # the opening land's flow must grow with travel: at Δp_N its leakage, which closes
        # over u_c, stays below what the metering edge passes at u_c
        if not self.null_leakage_conductance * self.valve_nominal_pressure_drop < (
            closing * self.valve_nominal_flow
        ):
            raise ValueError(
                f"null_region.leakage_flow = {self.null_region.leakage_flow}: a land's leakage "
                f"at dp_N ({self.null_leakage_conductance * self.valve_nominal_pressure_drop:.3g}"
                f" m^3/s) must stay below the metering flow at null_region."
                f"leakage_closing_travel = {closing} ({closing * self.valve_nominal_flow:.3g})"
            )
        return self

    @property
    def null_leakage_conductance(self) -> float:
        """G_L, each land's laminar leakage conductance at null (m³/(s Pa)).

        At null with blocked ports the four lands leak G_L Δp each, both control ports sit at
        the mid pressure and the leakage runs P→A→T and P→B→T, two lands in series per path:
        Q_L = 2 (G_L / 2) Δp_L, so G_L = Q_L / Δp_L (docs/model.md §3.2).
        """
        return self.null_region.leakage_flow / self.null_region.leakage_pressure

    @property
    def static_friction(self) -> float:
        """Breakaway (static) friction force F_S = breakaway_ratio · F_C (N)."""
        return self.breakaway_ratio * self.coulomb_friction

    @property
    def area_a(self) -> float:
        """Piston-side area A_A (m²)."""
        return math.pi * self.bore**2 / 4.0

    @property
    def area_b(self) -> float:
        """Rod-side (annulus) area A_B (m²)."""
        return math.pi * (self.bore**2 - self.rod**2) / 4.0

    def length(self, q: float, prismatic: bool) -> float:
        """Pin-to-pin length l(q) (m); for the prismatic joint, l = q."""
        if prismatic:
            return q
        theta = self.angle_offset + q
        return math.sqrt(
            self.pin_base**2
            + self.pin_link**2
            - 2.0 * self.pin_base * self.pin_link * math.cos(theta)
        )

    def moment_arm(self, q: float, prismatic: bool) -> float:
        """r(q) = dl/dq (m per rad, or 1 for the prismatic joint)."""
        if prismatic:
            return 1.0
        theta = self.angle_offset + q
        return self.pin_base * self.pin_link * math.sin(theta) / self.length(q, False)


class Cylinders(_Frozen):
    boom: CylinderParams
    knuckle: CylinderParams
    telescope: CylinderParams

    def as_list(self) -> list[CylinderParams]:
        return [self.boom, self.knuckle, self.telescope]


class FrictionParams(_Frozen):
    """Cylinder friction law (docs/model.md §3.5), shared by the three cylinders.

    ``model``: ``"lugre"`` (stick-slip with the Stribeck effect) or ``"tanh"`` (the earlier
    tanh-smoothed Coulomb + viscous law); ``coulomb_velocity`` (m/s) the tanh law's smoothing
    velocity; ``stribeck_exponent`` δ (−) the shape of the Stribeck curve
    g(v) = F_C + (F_S − F_C) exp(−|v/v_s|^δ).
    """

    model: Literal["lugre", "tanh"]
    coulomb_velocity: Positive
    stribeck_exponent: Positive


class EndStopParams(_Frozen):
    """Joint-limit stops, spring-dampers in joint space: revolute N m/rad and N m s/rad,
    prismatic N/m and N s/m."""

    revolute_stiffness: Positive
    revolute_damping: NonNegative
    prismatic_stiffness: Positive
    prismatic_damping: NonNegative


class KinematicTierParams(_Frozen):
    """The kinematic tier's first-order joint-velocity lag (s)."""

    velocity_lag: Positive


class PlatformParams(_Frozen):
    """Stewart platform in the crane's plane: heave stroke ±heave_limit (m), surge stroke
    ±surge_limit (m) and pitch ±pitch_limit (rad) (docs/model.md §7.2; see nominal.yaml)."""

    heave_limit: Positive
    surge_limit: Positive = 0.25
    pitch_limit: Positive = 0.26


class SensorParams(_Frozen):
    """Sensor resolutions and noise standard deviations, SI units (see nominal.yaml)."""

    encoder_resolution: NonNegative
    encoder_velocity_noise: NonNegative
    potentiometer_noise: NonNegative
    potentiometer_velocity_noise: NonNegative
    imu_angle_noise: NonNegative
    imu_rate_noise: NonNegative
    imu_bias_max: NonNegative
    pressure_noise: NonNegative
    mru_heave_noise: NonNegative
    mru_heave_rate_noise: NonNegative
    mru_surge_noise: NonNegative = 5.0e-3
    """m, std of the MRU's surge."""
    mru_surge_rate_noise: NonNegative = 5.0e-3
    """m/s, std of the MRU's surge rate."""
    mru_pitch_noise: NonNegative = 3.5e-4
    """rad, std of the MRU's pitch."""
    mru_pitch_rate_noise: NonNegative = 1.0e-3
    """rad/s, std of the MRU's pitch rate."""
    # --- latency and the inner loops' sensing (docs/model.md §8) ---
    encoder_latency: NonNegative
    """s, joint angles, the telescope's transducer and the rates derived from them."""
    pressure_latency: NonNegative
    """s, chamber pressure transmitters."""
    imu_latency: NonNegative
    """s, payload angle and rate (observation only)."""
    mru_latency: NonNegative
    """s, platform heave and heave rate (observation only)."""
    valve_command_latency: NonNegative
    """s, control network between the drive computer and the valve electronics."""
    linear_transducer_resolution: NonNegative
    """m per count of the telescope's position transducer in the inner loop; 0 = exact."""
    pressure_resolution: NonNegative
    """Pa per count of the pressure transmitters' converter in the inner loop; 0 = exact."""
    velocity_filter_cutoff: NonNegative
    """Hz, first-order filter of the drive's difference-quotient joint rates; 0 = the drive
    reads the true (delayed) joint rates, as an ideal tachometer would."""


class WorkspaceParams(_Frozen):
    """Local-frame targets (m) the rig must reach keeping ``margin`` of each joint range free."""

    targets: tuple[tuple[Real, Real], ...]
    margin: Annotated[Real, Field(ge=0.0, lt=0.5)]


class RigParams(_Frozen):
    """The whole rig. Immutable; build it with :func:`load_rig`."""

    gravity: Positive
    links: Links
    pendulum: PendulumParams
    joint_limits: JointLimits
    hydraulics: HydraulicParams
    valve: ValveParams
    cylinders: Cylinders
    friction: FrictionParams
    end_stops: EndStopParams
    kinematic: KinematicTierParams
    platform: PlatformParams
    sensors: SensorParams
    workspace: WorkspaceParams

    @model_validator(mode="after")
    def _strokes_cover_joint_ranges(self) -> RigParams:
        for i, (name, cyl) in enumerate(zip(CYLINDER_NAMES, self.cylinders.as_list(), strict=True)):
            prismatic = i == 2
            lower, upper = self.joint_limits.as_list()[i]
            if not prismatic:
                for q in (lower, upper):
                    theta = cyl.angle_offset + q
                    if not 0.0 < theta < math.pi:
                        raise ValueError(
                            f"cylinders.{name}.angle_offset = {cyl.angle_offset}: the pin angle "
                            f"angle_offset + q = {theta:.4f} rad at joint limit {q} must lie in "
                            "(0, pi) so that the moment arm keeps its sign"
                        )
                if cyl.pin_base <= 0.0 or cyl.pin_link <= 0.0:
                    raise ValueError(
                        f"cylinders.{name}.pin_base/pin_link = {cyl.pin_base}/{cyl.pin_link}: "
                        "expected both > 0 for a revolute joint"
                    )
            l_lower = cyl.length(lower, prismatic)
            l_upper = cyl.length(upper, prismatic)
            closed, extended = cyl.closed_length, cyl.closed_length + cyl.stroke
            if l_lower < closed or l_upper > extended:
                raise ValueError(
                    f"cylinders.{name}.stroke = {cyl.stroke} (closed_length = {closed}): the "
                    f"cylinder spans [{closed:.5f}, {extended:.5f}] m but joint range "
                    f"[{lower}, {upper}] needs [{l_lower:.5f}, {l_upper:.5f}] m"
                )
        return self

    @property
    def link_lengths(self) -> tuple[float, float]:
        """(L1, L2) in m."""
        return self.links.boom.length, self.links.knuckle.length


class PIDGains(_Frozen):
    """Per-cylinder PID gains on the cylinder-velocity error: kp (s/m), ki (1/m), kd (s²/m)."""

    kp: tuple[NonNegative, NonNegative, NonNegative]
    ki: tuple[NonNegative, NonNegative, NonNegative]
    kd: tuple[NonNegative, NonNegative, NonNegative]


class PressureFeedback(_Frozen):
    """Dynamic pressure feedback of the kernel's servo (docs/model.md §9.4): per-cylinder gains
    k_pf (spool fraction per Pa of high-passed load pressure, 1/Pa) and the high-pass corner
    (Hz). Zero gains switch it off."""

    gain: tuple[NonNegative, NonNegative, NonNegative] = (0.0, 0.0, 0.0)
    corner_hz: Positive = 1.0


class ServoParams(_Frozen):
    """Inner control layers run inside the kernel (``configs/controllers/servo.yaml``).

    Joint velocity limits (rad/s, rad/s, m/s), null-space gain k_h (1/s), smallest pressure drop
    the feed-forward divides by (Pa), the velocity PID and the dynamic pressure feedback.
    """

    joint_velocity_limits: tuple[Positive, Positive, Positive]
    nullspace_gain: NonNegative
    min_pressure_drop: Positive
    pid: PIDGains
    pressure_feedback: PressureFeedback = PressureFeedback()


class TrackingGains(_Frozen):
    """Tool-point tracking: K_p (1/s) on the position error, K_d (-) on the velocity error."""

    kp: NonNegative
    kd: NonNegative


class LQRWeights(_Frozen):
    """Bryson's-rule scales of the pendulum LQR: angle (rad), rate (rad/s), input (m/s²); the
    bound on the integrated LQR velocity (m/s); the low-pass cut-off on the measured payload
    signals (Hz) and the leak time of the integral (s), each None for the paper's law."""

    angle_max: Positive
    rate_max: Positive
    accel_max: Positive
    velocity_limit: Positive
    filter_hz: Positive | None = None
    washout_time: Positive | None = None


class AnalyticParams(_Frozen):
    """The analytic controller's top layers (``configs/controllers/analytic.yaml``)."""

    tracking: TrackingGains
    lqr: LQRWeights
    toolpoint_speed_limit: Positive
    residual_speed_limit: Positive


class LQRKFWeights(_Frozen):
    """Bryson's-rule bounds of the x-direction LQR (lqr_kf.yaml's ``lqr``)."""

    error_max: Positive  # m
    error_rate_max: Positive  # m/s
    angle_max: Positive  # rad
    rate_max: Positive  # rad/s
    accel_max: Positive  # m/s²
    velocity_limit: Positive  # m/s


class KalmanNoise(_Frozen):
    """Process noise of the pendulum's Kalman filter (lqr_kf.yaml's ``kalman``)."""

    accel_noise: Positive  # m/s²
    bias_drift: Positive  # rad per control period


class LQRKFParams(_Frozen):
    """``configs/controllers/lqr_kf.yaml``: the LQR weights and the filter's process noise."""

    lqr: LQRKFWeights
    kalman: KalmanNoise


def config_dir() -> Path:
    """The folder holding ``rig/``, ``scenarios/``, ``controllers/``, ``agents/`` and
    ``splits.yaml``: the checkout's top-level ``configs/`` (the source of truth, what a user
    edits), which the wheel ships as package data ``heave_gym/configs``."""
    packaged = Path(str(resources.files("heave_gym") / "configs"))
    if packaged.is_dir():  # an installed wheel
        return packaged
    checkout = Path(__file__).resolve().parents[2] / "configs"  # src/heave_gym/params.py
    if checkout.is_dir():  # a source checkout (an editable install)
        return checkout
    raise FileNotFoundError(
        f"heave_gym's configs: neither {packaged} (a wheel) nor {checkout} (a checkout) exists"
    )


class _YamlLoader(yaml.SafeLoader):
    """PyYAML's safe loader reading ``1e9`` and ``-2E-5`` as floats, as YAML 1.2 does (YAML 1.1
    wants a dot, ``1.0e9``, and reads ``1e9`` as a string, which the strict number fields would
    then refuse)."""


_YamlLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _yaml_problem(error: yaml.YAMLError) -> str:
    """PyYAML's account of a parse error on one line: the problem and where (1-based)."""
    if not isinstance(error, yaml.MarkedYAMLError) or error.problem_mark is None:
        return " ".join(str(error).split())
    mark = error.problem_mark
    text = f"{error.problem} (line {mark.line + 1}, column {mark.column + 1}"
    if error.context and error.context_mark is not None:
        where = error.context_mark
        text += f"; {error.context} from line {where.line + 1}, column {where.column + 1}"
    return text + ")"


def parse_yaml(
    stream: Any, path: Path, loader: type[yaml.SafeLoader] = yaml.SafeLoader,
    what: str = "config file",
) -> Any:  # fmt: skip
    """``stream`` parsed as YAML with ``loader`` (SafeLoader or a subclass: no code runs); bad
    YAML raises ValueError naming the ``what`` at ``path``, the problem and where the parser
    stopped (a user's file is input, not a crash; docs/howto.md promises ValueError)."""
    try:
        return yaml.load(stream, Loader=loader)
    except yaml.YAMLError as error:
        problem = _yaml_problem(error)
        raise ValueError(f"{what} {str(path)!r} is not valid YAML: {problem}") from None


def load_yaml(path: str | Path, what: str = "config file") -> dict[str, Any]:
    """Read a YAML mapping; a missing file, a file that is not YAML (:func:`parse_yaml`) or a
    non-mapping raises ValueError naming the ``what`` and its path."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} {str(path)!r}: expected an existing YAML file")
    with path.open(encoding="utf-8") as handle:
        data = parse_yaml(handle, path, _YamlLoader, what)  # a SafeLoader subclass
    if not isinstance(data, dict):
        raise ValueError(f"{what} {str(path)!r}: expected a YAML mapping at the top level")
    return data


def merge_overrides(
    base: Mapping[str, Any], override: Mapping[str, Any], path: str = ""
) -> dict[str, Any]:
    """Deep-merge ``override`` onto ``base``: the one merge of rig, scenario and controller
    overrides. A mapping merges into a mapping key by key; anything else replaces the value.

    Neither argument is modified. ``path`` prefixes the key paths in error messages.

    Raises
    ------
    ValueError
        For a key absent from ``base`` (listing the valid ones) and for a non-mapping given
        where ``base`` holds a mapping, naming the key path.
    """
    if not isinstance(override, Mapping):
        raise ValueError(f"{path or 'overrides'} = {override!r}: expected a mapping")
    merged = copy.deepcopy(dict(base))
    for key, value in override.items():
        where = f"{path}.{key}" if path else str(key)
        if key not in merged:
            valid = ", ".join(sorted(map(str, merged)))
            raise ValueError(f"{where}: unknown key; expected one of {valid}")
        if isinstance(merged[key], Mapping):
            if not isinstance(value, Mapping):
                raise ValueError(f"{where} = {value!r}: expected a mapping")
            merged[key] = merge_overrides(merged[key], value, where)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def format_validation_error(
    error: ValidationError, what: str = "rig parameters", root: str = ""
) -> str:
    """``invalid <what>: `` and one entry per failed field, ``path = value: expected …``;
    ``root`` prefixes every field path (e.g. ``"analytic"``)."""
    lines = []
    for item in error.errors():
        where = ".".join([root, *map(str, item["loc"])] if root else map(str, item["loc"]))
        message = item["msg"]
        if message.startswith("Value error, "):
            message = message[len("Value error, ") :]
            # Cross-field checks already name their full field path; a check inside one
            # object names the bare field ("rod = …"), which gets the object's path.
            if re.match(r"^\w+ = ", message) and where and not message.startswith(where):
                lines.append(f"{where}.{message}")
            elif not where or message.startswith(where.split(".")[0]):
                lines.append(message)
            else:
                lines.append(f"{where}: {message}")
            continue
        if item["type"] == "missing":
            lines.append(f"{where}: missing; expected a value for it")
            continue
        expected = message[0].lower() + message[1:] if message else "a valid value"
        for filler in ("input should be ", "should be ", "input "):
            expected = expected.replace(filler, "")
        lines.append(f"{where} = {item.get('input')!r}: expected {expected}")
    return f"invalid {what}: " + "; ".join(lines)


def load_rig(overrides: Mapping[str, Any] | str | Path | None = None) -> RigParams:
    """Load the nominal rig and merge ``overrides`` onto it.

    Parameters
    ----------
    overrides
        ``None`` for the nominal rig, a nested mapping (e.g. ``{"pendulum": {"mass": 3.0}}``),
        or the path of a YAML file holding such a mapping.

    Returns
    -------
    RigParams
        Frozen, validated parameters in SI units.

    Raises
    ------
    ValueError
        Naming the field path, the value and what was expected.
    """
    base = load_yaml(config_dir() / "rig" / "nominal.yaml")
    if overrides is None:
        data = base
    elif isinstance(overrides, (str, Path)):
        data = merge_overrides(base, load_yaml(overrides))
    elif isinstance(overrides, Mapping):
        data = merge_overrides(base, overrides)
    else:
        raise ValueError(f"overrides = {overrides!r}: expected None, a mapping or a YAML file path")
    try:
        return RigParams.model_validate(data)
    except ValidationError as error:
        raise ValueError(format_validation_error(error)) from None


_Model = TypeVar("_Model", bound=BaseModel)


def load_controller_config(
    model: type[_Model], file: str, overrides: Mapping[str, Any] | str | Path | None
) -> _Model:
    """``configs/controllers/<file>`` validated as ``model``, with ``overrides`` (a nested
    mapping or a YAML path) merged; a bad value raises ``ValueError`` naming the field."""
    base = load_yaml(config_dir() / "controllers" / file)
    if overrides is not None:
        extra = load_yaml(overrides) if isinstance(overrides, (str, Path)) else overrides
        base = merge_overrides(base, extra)
    try:
        return model.model_validate(base)
    except ValidationError as error:
        raise ValueError(format_validation_error(error, f"{file} parameters")) from None


def load_servo(overrides: Mapping[str, Any] | str | Path | None = None) -> ServoParams:
    """Load ``configs/controllers/servo.yaml`` with ``overrides`` merged (as :func:`load_rig`)."""
    return load_controller_config(ServoParams, "servo.yaml", overrides)


def load_analytic(overrides: Mapping[str, Any] | str | Path | None = None) -> AnalyticParams:
    """Load ``configs/controllers/analytic.yaml`` with ``overrides`` merged."""
    return load_controller_config(AnalyticParams, "analytic.yaml", overrides)


def load_lqr_kf(overrides: Mapping[str, Any] | str | Path | None = None) -> LQRKFParams:
    """Load ``configs/controllers/lqr_kf.yaml`` (the ``lqr-kf`` reference) with ``overrides``
    merged."""
    return load_controller_config(LQRKFParams, "lqr_kf.yaml", overrides)


_NOMINAL: RigParams | None = None


def nominal_rig() -> RigParams:
    """The nominal rig, loaded once (it is immutable)."""
    global _NOMINAL
    if _NOMINAL is None:
        _NOMINAL = load_rig()
    return _NOMINAL
