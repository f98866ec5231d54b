"""Per-episode randomisation of the rig, keyed by parameter path (the env's ``randomize`` and
``randomize_ranges`` settings).

:class:`RandomizationRanges` is the setting (``{path: range}``), :class:`Randomization` its
resolution against a rig: the matched parameters, both ends of each range validated, and
:meth:`Randomization.draw` for one episode. :data:`DEFAULT_RANDOMIZATION` is what
``randomize=True`` draws.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, RootModel, ValidationError, model_validator

from heave_gym.params import RigParams, format_validation_error

__all__ = [
    "DEFAULT_RANDOMIZATION",
    "FRICTION_ENVELOPE",
    "ParameterRange",
    "Randomization",
    "RandomizationRanges",
    "envelope_corners",
    "envelope_overrides",
]

DEFAULT_RANDOMIZATION: dict[str, Any] = {
    "pendulum.mass": [1.5, 2.5],  # kg
    "pendulum.length": [0.25, 0.35],  # m, hinge to CoM
    "pendulum.damping": [0.01, 0.04],  # N m s/rad
    "hydraulics.bulk_modulus": [6.0e8, 1.0e9],  # Pa
    "cylinders.*.valve_nominal_flow": {"relative": [0.9, 1.1]},  # one factor for all valves
    "cylinders.*.{coulomb_friction,viscous_friction}": {"relative": [0.5, 1.5]},
    # --- issue 11: latency, link masses, J_C, spool bandwidth (reasons in docs/model.md §14) ---
    "links.*.{mass,inertia}": {"relative": [1.0, 1.2]},  # one factor: hoses, welds (only add)
    "pendulum.inertia": {"relative": [1.0, 1.5]},  # J_C, kg m²: an elongated payload
    "valve.natural_frequency": {"relative": [0.75, 1.25]},  # spool bandwidth 30-50 Hz
    "sensors.encoder_latency": [0.0, 2.0e-3],  # s: 0-2 bus cycles of 1 ms
    "sensors.pressure_latency": [0.5e-3, 3.0e-3],  # s: transmitter rise plus up to a cycle
    "sensors.valve_command_latency": [0.0, 2.0e-3],  # s: 0-2 bus cycles of 1 ms
    "sensors.imu_latency": [1.0e-3, 5.0e-3],  # s: processing plus serial transmission
    "sensors.mru_latency": [0.0, 10.0e-3],  # s: age of a 100 Hz output, 0 to one period
    # --- valve null region (docs/model.md §3.2, §14) ---
    "cylinders.boom.null_region.bias": [-0.005, 0.005],  # fraction of stroke, per valve
    "cylinders.knuckle.null_region.bias": [-0.005, 0.005],
    "cylinders.telescope.null_region.bias": [-0.005, 0.005],
    "cylinders.*.null_region.leakage_flow": {"relative": [0.5, 1.5]},
    "cylinders.*.null_region.hysteresis": [0.0005, 0.002],  # fraction of stroke
    "cylinders.*.null_region.threshold": [0.0001, 0.0005],
    # --- seal stiction (docs/model.md §3.5): F_S/F_C and the Stribeck velocity, one draw for all
    "cylinders.*.breakaway_ratio": [1.2, 2.0],  # -
    "cylinders.*.stribeck_velocity": {"relative": [0.5, 2.0]},  # 2.5..10 mm/s
}
"""What ``randomize=True`` draws per episode (uniformly): payload mass, length and hinge
damping, bulk modulus (absolute ranges), one factor on every valve's nominal flow and one on
every cylinder's friction (relative ranges); one factor on every link's mass and inertia, the
payload's inertia J_C about its CoM and the spool bandwidth (relative), and each sensor's
latency (absolute, s).

The valve null region (docs/model.md §3.2): each valve's null bias in ±0.5 % of the stroke
(the factory-zeroed null drifts with oil temperature, supply pressure and wear; ±0.5 % is
assumed, the data sheet's zero-shift figures not being in a stored copy, and is 2.5× the median
boom spool command of scenario A, so a policy must hold the load against it); one factor in
[0.5, 1.5] on every valve's null leakage (a new valve below the assumed leakage, a worn one
above; the upper end keeps the leakage opening below its closing travel); hysteresis and
threshold between a quarter and all of the nominal values (0.2 %, 0.05 %; assumed, not
confirmed from the data sheet, docs/model.md §3.2). The overlap is not drawn: the nominal
spool is zero-lap, and an overlapped spool is another valve.

The friction and null ranges lie inside :data:`FRICTION_ENVELOPE` and are kept, not widened
to it (docs/model.md §14): they are the shipped agents' training distribution and the
``randomized`` split's; the envelope's ends are the ``friction-low`` and ``friction-high``
splits (configs/splits.yaml).

The seal stiction (docs/model.md §3.5): the breakaway ratio F_S/F_C (absolute, 1.2–2) and the
Stribeck velocity (× 0.5–2), one draw each for all cylinders: assumed spreads around the
assumed nominal values, since no published spread for hydraulic-cylinder seals was found
(docs/model.md §10.2)."""


FRICTION_ENVELOPE: dict[str, tuple[float, float]] = {
    # per cylinder (the same value on all three), SI units; reasons in docs/model.md §10.4
    "coulomb_friction": (25.0, 200.0),  # N: F_C x0.25-x2
    "breakaway_ratio": (1.1, 2.5),  # -: F_S / F_C
    "stribeck_velocity": (0.001, 0.02),  # m/s: v_s x0.2-x4
    "viscous_friction": (500.0, 4000.0),  # N s/m: F_v x0.25-x2
    "bristle_stiffness": (5.0e5, 3.0e6),  # N/m: sigma0, presliding F_S/sigma0 0.3-0.05 mm
    "bristle_damping": (300.0, 3000.0),  # N s/m: sigma1
    "null_region.leakage_flow": (8.3333e-7, 5.0e-6),  # m^3/s at 100 bar: 0.05-0.3 L/min
    "null_region.hysteresis": (0.0005, 0.005),  # fraction of the command: 0.05-0.5 %
    "null_region.threshold": (0.0001, 0.002),  # fraction of the command: 0.01-0.2 %
}
"""The plausible envelope of every assumed friction and valve-null value (docs/model.md
§10.4): (low, high) for each cylinder field, one value on all three cylinders. The drive is
held stable across it (tests/test_friction_envelope.py): the ``analytic`` baseline at each
end, one at a time, and at all-low and all-high, stays within 2x of its nominal metric."""


def envelope_overrides(values: Mapping[str, float]) -> dict[str, Any]:
    """Rig overrides setting each :data:`FRICTION_ENVELOPE` field of ``values`` (field: value,
    SI units) on every cylinder; e.g. ``{"coulomb_friction": 25.0}``."""
    cylinder: dict[str, Any] = {}
    for field, value in values.items():
        if field not in FRICTION_ENVELOPE:
            raise ValueError(
                f"envelope field {field!r}: expected one of {sorted(FRICTION_ENVELOPE)}"
            )
        head, _, tail = field.partition(".")
        if tail:
            cylinder.setdefault(head, {})[tail] = float(value)
        else:
            cylinder[head] = float(value)
    names = ("boom", "knuckle", "telescope")
    return {"cylinders": {name: copy.deepcopy(cylinder) for name in names}}


def envelope_corners() -> dict[str, dict[str, float]]:
    """The envelope's corners by name: ``<field>-low`` and ``<field>-high`` (that field at its
    end, the rest nominal), ``all-low``, ``all-high``, and ``friction-x0.25`` (F_C and F_v
    both at their low end, issue 27's limit cycle), each as ``{field: value}``."""
    corners: dict[str, dict[str, float]] = {}
    for field, (low, high) in FRICTION_ENVELOPE.items():
        corners[f"{field}-low"] = {field: low}
        corners[f"{field}-high"] = {field: high}
    corners["all-low"] = {field: low for field, (low, _) in FRICTION_ENVELOPE.items()}
    corners["all-high"] = {field: high for field, (_, high) in FRICTION_ENVELOPE.items()}
    corners["friction-x0.25"] = {
        "coulomb_friction": FRICTION_ENVELOPE["coulomb_friction"][0],
        "viscous_friction": FRICTION_ENVELOPE["viscous_friction"][0],
    }
    return corners


class ParameterRange(BaseModel):
    """A uniform draw in [low, high]: the parameter's value (``absolute``, SI units) or a
    factor on its nominal value (``relative``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    kind: Literal["absolute", "relative"]
    low: float
    high: float

    def as_json(self) -> dict[str, list[float]]:
        return {self.kind: [self.low, self.high]}


def _parse_range(key: str, value: object) -> ParameterRange:
    where = f"randomize_ranges[{key!r}]"
    expected = (
        "[low, high] (absolute, in the parameter's SI unit), {'absolute': [low, high]} or "
        "{'relative': [low, high]} (factors on the nominal value)"
    )
    kind = "absolute"
    pair = value
    if isinstance(value, ParameterRange):
        return value
    if isinstance(value, Mapping):
        if len(value) != 1 or next(iter(value)) not in ("absolute", "relative"):
            raise ValueError(f"{where} = {value!r}: expected {expected}")
        kind, pair = next(iter(value.items()))
    if isinstance(pair, (str, bytes, Mapping)) or not isinstance(pair, Sequence) or len(pair) != 2:
        raise ValueError(f"{where} = {value!r}: expected {expected}")
    numbers = []
    for bound in pair:
        if isinstance(bound, (bool, np.bool_)) or not isinstance(
            bound, (int, float, np.integer, np.floating)
        ):
            raise ValueError(f"{where} = {value!r}: expected real numbers in {expected}")
        numbers.append(float(bound))
    low, high = numbers
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ValueError(f"{where} = {value!r}: expected finite bounds with low <= high")
    return ParameterRange(kind=kind, low=low, high=high)


class RandomizationRanges(RootModel[dict[str, ParameterRange]]):
    """The ``randomize_ranges`` setting: ``{rig parameter path: range}`` (see
    :class:`Randomization` for the syntax), each range parsed into a :class:`ParameterRange`.

    Built from a mapping, ``RandomizationRanges({"pendulum.mass": [1.5, 3.0]})``, or keywords,
    ``RandomizationRanges(**{"pendulum.mass": [1.5, 3.0]})``; the paths are checked against the
    rig when an env is built.
    """

    model_config = ConfigDict(frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _parse(cls, value: object) -> object:
        if not isinstance(value, Mapping):
            raise ValueError(
                f"randomize_ranges = {value!r}: expected None or a mapping of rig parameter "
                "paths to ranges, e.g. {'pendulum.mass': [1.5, 3.0], "
                "'cylinders.*.valve_nominal_flow': {'relative': [0.9, 1.1]}}"
            )
        return {key: _parse_range(key, spec) for key, spec in value.items()}

    def as_json(self) -> dict[str, dict[str, list[float]]]:
        """``{path: {"absolute" | "relative": [low, high]}}``."""
        return {key: spec.as_json() for key, spec in self.root.items()}

    def keys(self) -> Any:
        return self.root.keys()

    def items(self) -> Any:
        return self.root.items()

    def __getitem__(self, key: str) -> ParameterRange:
        return self.root[key]

    def __len__(self) -> int:
        return len(self.root)


_NOT_DRAWABLE = ("workspace",)  # checked once when the env is built, not part of the plant


def _expand(data: Any, segments: Sequence[str], prefix: tuple[Any, ...]) -> list[tuple[Any, ...]]:
    """Leaf paths of ``data`` matching ``segments`` (``*`` any key, ``{a,b}`` alternatives)."""
    if not segments:
        return [prefix]
    head, rest = segments[0], segments[1:]
    if isinstance(data, Mapping):
        keys: list[Any] = list(data)
    elif isinstance(data, (list, tuple)):
        keys = list(range(len(data)))
    else:
        return []
    if head == "*":
        chosen = keys
    else:
        match = re.fullmatch(r"\{([^{}]+)\}", head)
        names = [part.strip() for part in match.group(1).split(",")] if match else [head]
        chosen = []
        for name in names:
            key: Any = int(name) if name.isdigit() and not isinstance(data, Mapping) else name
            if key not in keys:
                return []
            chosen.append(key)
    out = []
    for key in chosen:
        out += _expand(data[key], rest, (*prefix, key))
    return out


def _path_text(path: tuple[Any, ...]) -> str:
    return ".".join(str(part) for part in path)


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for part in path:
        data = data[part]
    return data


def _set(data: Any, path: tuple[Any, ...], value: float) -> None:
    for part in path[:-1]:
        data = data[part]
    data[path[-1]] = value


class Randomization:
    """Per-episode draws of rig parameters, keyed by parameter path.

    A key is a dotted path into the rig parameters (``configs/rig/nominal.yaml``), e.g.
    ``"pendulum.mass"`` or ``"cylinders.boom.valve_nominal_flow"``; a segment ``*`` matches
    every key at its level and ``{a,b}`` several, e.g.
    ``"cylinders.*.{coulomb_friction,viscous_friction}"``; a number indexes a pair
    (``"joint_limits.q1.1"``). One value is drawn per key and episode, uniformly, and applied
    to every parameter the key matches. A value is ``[low, high]`` or ``{"absolute": [low,
    high]}`` (the parameter's value, SI units) or ``{"relative": [low, high]}`` (a factor on
    its nominal value).

    Any rig parameter the simulation reads can be drawn (``workspace.*`` is a construction
    check, not part of the plant). The controller and the observation scaling keep the nominal
    rig. Both ends of each range are validated against the rig when the env is built; each
    drawn rig is validated again.

    Raises
    ------
    ValueError
        For a path that matches no number of the rig (naming the valid top-level keys), or a
        range whose ends make an invalid rig.
    """

    def __init__(self, ranges: RandomizationRanges, rig: RigParams) -> None:
        self.nominal = rig
        self._nominal_data = rig.model_dump()
        self.ranges = dict(ranges.items())
        self.leaves: dict[str, list[tuple[Any, ...]]] = {}
        for key, spec in self.ranges.items():
            self.leaves[key] = self._resolve(key)
            for bound in (spec.low, spec.high):
                data = copy.deepcopy(self._nominal_data)
                self._apply(data, key, spec, bound)
                try:
                    RigParams.model_validate(data)
                except ValidationError as error:
                    raise ValueError(
                        f"randomize_ranges[{key!r}] = {spec.as_json()}: at {bound:g} the rig is "
                        f"invalid ({format_validation_error(error)})"
                    ) from None

    @property
    def paths(self) -> list[str]:
        """The parameter paths drawn (every key expanded), in the order of the keys."""
        return [_path_text(leaf) for leaves in self.leaves.values() for leaf in leaves]

    def _resolve(self, key: str) -> list[tuple[Any, ...]]:
        where = f"randomize_ranges[{key!r}]"
        if not isinstance(key, str) or not key:
            raise ValueError(f"randomize_ranges key {key!r}: expected a dotted parameter path")
        segments = key.split(".")
        if segments[0] in _NOT_DRAWABLE:
            raise ValueError(
                f"{where}: the workspace is checked once when the env is built and is not "
                "part of the simulated plant; expected a parameter the simulation reads"
            )
        leaves = _expand(self._nominal_data, segments, ())
        numeric = [
            leaf
            for leaf in leaves
            if isinstance(_get(self._nominal_data, leaf), (int, float))
            and not isinstance(_get(self._nominal_data, leaf), bool)
        ]
        if not leaves or len(numeric) != len(leaves):
            sections = ", ".join(sorted(k for k in self._nominal_data if k not in _NOT_DRAWABLE))
            detail = (
                "matches no rig parameter"
                if not leaves
                else f"matches a section or pair, not a number ({_path_text(leaves[0])})"
            )
            raise ValueError(
                f"{where}: {detail}; expected a path to a number of the rig parameters, "
                f"e.g. 'pendulum.mass' (top-level sections: {sections})"
            )
        return numeric

    def _apply(self, data: dict[str, Any], key: str, spec: ParameterRange, draw: float) -> None:
        for leaf in self.leaves[key]:
            value = draw if spec.kind == "absolute" else draw * _get(self._nominal_data, leaf)
            _set(data, leaf, value)

    def draw(self, rng: np.random.Generator) -> tuple[RigParams, dict[str, float]]:
        """One episode's rig and the values drawn, ``{parameter path: value (SI)}``.

        One ``rng.uniform`` per key, in the order of the keys.
        """
        data = copy.deepcopy(self._nominal_data)
        for key, spec in self.ranges.items():
            self._apply(data, key, spec, float(rng.uniform(spec.low, spec.high)))
        drawn = {
            _path_text(leaf): float(_get(data, leaf))
            for leaves in self.leaves.values()
            for leaf in leaves
        }
        try:
            rig = RigParams.model_validate(data)
        except ValidationError as error:
            raise ValueError(
                f"randomisation drew an invalid rig {drawn}: {format_validation_error(error)}; "
                "narrow randomize_ranges"
            ) from None
        return rig, drawn
