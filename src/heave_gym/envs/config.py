"""The environment's one configuration: :class:`EnvConfig`, validated like the rig parameters.

Every setting of :class:`~heave_gym.envs.HeaveCraneEnv`, :class:`~heave_gym.envs.
HeaveCraneVectorEnv` and the SB3 adapter is a field of :class:`EnvConfig`; the three take an
``EnvConfig`` or forward their keyword arguments to it, so ``gym.make(env_id, control_hz=25)``
and ``HeaveCraneEnv(EnvConfig(control_hz=25))`` are the same env. Unknown keys raise
``TypeError`` listing the valid ones; a bad value raises ``ValueError`` naming the argument, the
value and what was expected.

Randomisation (``randomize_ranges``) is data keyed by rig parameter path; see
:class:`heave_gym.envs.randomization.Randomization` for the path and range syntax and
:data:`~heave_gym.envs.randomization.DEFAULT_RANDOMIZATION` for the default set.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    create_model,
    field_validator,
    model_validator,
)

from heave_gym.envs.layouts import RESIDUAL_BASES, REWARD_TERMS
from heave_gym.envs.randomization import (
    DEFAULT_RANDOMIZATION,
    Randomization,
    RandomizationRanges,
)
from heave_gym.envs.scenarios import SCENARIO_NAMES, Scenario, check_scenario, load_scenario
from heave_gym.model.kinematics import check_workspace
from heave_gym.params import (
    AnalyticParams,
    Integer,
    NonNegative,
    Positive,
    RigParams,
    ServoParams,
    format_validation_error,
    load_analytic,
    load_rig,
    load_servo,
)
from heave_gym.sim.simulator import PHYSICS_RATE

__all__ = [
    "ACTION_MODES",
    "DEFAULT_RANDOMIZATION",
    "MODEL_TIERS",
    "EnvConfig",
    "ResolvedConfig",
    "RewardWeights",
    "config_from",
]

ACTION_MODES = ("toolpoint_velocity", "joint_velocity", "valve", "residual")
MODEL_TIERS = ("hydraulic", "kinematic")


# --- reward weights, from the reward table ---------------------------------------------------
class _RewardWeightsBase(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")

    def weight_vector(self) -> np.ndarray:
        """Weights w in the order of :data:`heave_gym.envs.layouts.REWARD_TERMS`."""
        return np.array([getattr(self, term.name) for term in REWARD_TERMS], dtype=np.float64)

    def scale_vector(self) -> np.ndarray:
        """Scales s in the same order (1 for a term without one)."""
        return np.array(
            [
                1.0 if term.scale is None else getattr(self, f"{term.name}_scale")
                for term in REWARD_TERMS
            ],
            dtype=np.float64,
        )


MAX_REWARD_WEIGHT = 1e6
"""Largest reward weight (dimensionless; the defaults are 0.01–2)."""
MIN_REWARD_SCALE = 1e-6
"""Smallest reward scale, in the term's unit (the defaults are 0.1–2). With the weight bound a
term is at most 1e18 (e/unit)², finite for every error below 1e145 units (the physics stops
far sooner), so a step's reward is finite; ``tracking = 1e308`` with ``tracking_scale =
1e-308`` made every reward NaN (inf − inf with the floor term)."""


def _reward_fields() -> dict[str, Any]:
    weight = Annotated[NonNegative, Field(le=MAX_REWARD_WEIGHT)]
    scale = Annotated[Positive, Field(ge=MIN_REWARD_SCALE)]
    fields: dict[str, Any] = {}
    for term in REWARD_TERMS:
        fields[term.name] = (weight, term.weight)
        if term.scale is not None:
            fields[f"{term.name}_scale"] = (scale, term.scale)
    return fields


RewardWeights = create_model(  # type: ignore[call-overload]
    "RewardWeights",
    __base__=_RewardWeightsBase,
    __module__=__name__,
    **_reward_fields(),
)
RewardWeights.__doc__ = (
    f"Weights (0 to {MAX_REWARD_WEIGHT:g}, dimensionless) and scales (at least "
    f"{MIN_REWARD_SCALE:g}, in the term's unit) of the per-step reward: "
    "one field per row of ``layouts.REWARD_TERMS`` named after the term, and "
    "``<term>_scale`` for the terms with a scale. The reward is the sum of the terms."
)


# --- the configuration -----------------------------------------------------------------------
@dataclass(frozen=True)
class ResolvedConfig:
    """What an :class:`EnvConfig` loads: the rig, the inner-layer and analytic-law settings,
    the scenario and the randomisation (None when off)."""

    rig: RigParams
    servo: ServoParams
    analytic: AnalyticParams
    scenario: Scenario
    randomization: Randomization | None


def _field_errors(error: ValidationError, root: str) -> str:
    """The failed fields of a nested model's error, each path under ``root``."""
    text = format_validation_error(error, "fields", root=root)
    return text.removeprefix("invalid fields: ")


def _overrides(name: str, value: object) -> dict[str, Any] | str | None:
    if value is None:
        return None
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return copy.deepcopy(dict(value))
    raise ValueError(
        f"{name} = {value!r}: expected None, a nested mapping of overrides or a YAML file path"
    )


_Loaded = TypeVar("_Loaded")


def _loaded(
    name: str, overrides: dict[str, Any] | str | None, load: Callable[[Any], _Loaded]
) -> _Loaded:
    """``load(overrides)``, its error prefixed with the argument that gave the overrides."""
    try:
        return load(overrides)
    except ValueError as error:
        shown = repr(overrides) if len(repr(overrides)) <= 80 else "{...}"
        raise ValueError(f"{name} = {shown}: {error}") from None


def _strict_bool(name: str, value: object) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} = {value!r}: expected True or False")


class EnvConfig(BaseModel):
    """Every setting of the heave-crane environments (immutable, validated).

    Fields (SI units)
    -----------------
    scenario
        ``"A"``, ``"B"``, ``"C"``, ``"SeaState"``, a scenario YAML path, a
        :class:`~heave_gym.envs.Scenario` or a mapping of its fields.
    scenario_overrides
        Nested mapping deep-merged onto the scenario (e.g. ``{"heave": {"amplitude": 0.1}}``).
    model
        ``"hydraulic"`` (full model) or ``"kinematic"`` (steady-state actuators).
    action_mode
        ``"toolpoint_velocity"``, ``"joint_velocity"``, ``"valve"`` or ``"residual"``.
    residual_base
        The residual mode's base controller, whose command the action corrects: ``"analytic"``
        (the paper's law, default) or ``"lqr-kf"`` (the model-based reference); its command
        and internal state end the observation (docs/training.md, "Residual RL").
    control_hz, physics_hz
        Agent rate and RK4 sub-step rate (Hz); ``physics_hz / control_hz`` must be an integer.
        ``physics_hz`` None (default) is the tier's rate,
        :data:`heave_gym.sim.simulator.PHYSICS_RATE` (600 Hz hydraulic, 100 Hz kinematic).
    params, servo, analytic
        Overrides deep-merged onto ``configs/rig/nominal.yaml``, ``configs/controllers/
        servo.yaml`` (inner layers, joint velocity limits: the ``joint_velocity`` action scale)
        and ``analytic.yaml`` (tool-point law: ``toolpoint_speed_limit`` and
        ``residual_speed_limit`` scale the tool-point and residual actions): a nested mapping
        or a YAML file path.
    sensor_noise
        Seeded sensor noise, in the observation and in the drive's pressures (quantisation
        and latency stay when off).
    randomize, randomize_ranges
        Per-episode rig randomisation (see :class:`Randomization`); ``randomize=<mapping>`` is
        short for ``randomize=True, randomize_ranges=<mapping>``. Default ranges:
        :data:`DEFAULT_RANDOMIZATION`.
    reward_weights
        A :class:`RewardWeights` or a mapping of some of its fields.
    max_pendulum_angle, max_tool_point_error
        Termination when |q4| (rad) or the global tool-point error (m) exceeds them.
    cost_pendulum_angle
        |q4| (rad) above which the ``pendulum_angle`` cost is 1.
    max_episode_steps
        Truncation after this many steps; None: at the scenario's duration, whatever the
        ``control_hz`` (episodes also end there when this is larger).

    Raises
    ------
    TypeError
        For an unknown key, listing the valid ones.
    ValueError
        For a bad value, naming the field, the value and what was expected; for a scenario the
        rig cannot run (heave beyond the platform's stroke, start angle beyond
        ``max_pendulum_angle``, a reference outside the workspace).
    """

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    scenario: str | Scenario = "A"
    scenario_overrides: dict[str, Any] | None = None
    model: str = "hydraulic"  # one of MODEL_TIERS (checked by _choices)
    action_mode: str = "toolpoint_velocity"  # one of ACTION_MODES
    residual_base: str = "analytic"  # one of RESIDUAL_BASES, for action_mode="residual"
    control_hz: Positive = 50.0
    physics_hz: Positive | None = None  # None: the model tier's PHYSICS_RATE
    params: dict[str, Any] | str | None = None
    servo: dict[str, Any] | str | None = None
    analytic: dict[str, Any] | str | None = None
    sensor_noise: bool = True
    randomize: bool = False
    randomize_ranges: RandomizationRanges = Field(
        default_factory=lambda: RandomizationRanges(DEFAULT_RANDOMIZATION)
    )
    reward_weights: RewardWeights = Field(default_factory=RewardWeights)  # type: ignore[valid-type]
    max_pendulum_angle: Positive = math.pi / 2
    max_tool_point_error: Positive = 0.5
    cost_pendulum_angle: Positive = math.radians(30.0)
    max_episode_steps: Annotated[Integer, Field(ge=1)] | None = None

    _resolved: ResolvedConfig | None = PrivateAttr(default=None)

    def __init__(self, **data: Any) -> None:
        unknown = [key for key in data if key not in type(self).model_fields]
        if unknown:
            raise unexpected_arguments(type(self).__name__, unknown, type(self).model_fields)
        try:
            super().__init__(**data)
        except ValidationError as error:
            raise ValueError(format_validation_error(error, "env arguments")) from None

    # --- field checks ----------------------------------------------------------------------
    @model_validator(mode="before")
    @classmethod
    def _shorthands_and_defaults(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and isinstance(data.get("randomize"), Mapping):
            if data.get("randomize_ranges") is not None:
                raise ValueError(
                    "randomize = <mapping> and randomize_ranges given: expected the ranges in "
                    "one of them"
                )
            data = {**data, "randomize_ranges": data["randomize"], "randomize": True}
        if isinstance(data, Mapping) and data.get("randomize_ranges", 0) is None:
            data = {k: v for k, v in data.items() if k != "randomize_ranges"}
        if isinstance(data, Mapping) and data.get("reward_weights", 0) is None:
            data = {k: v for k, v in data.items() if k != "reward_weights"}
        if isinstance(data, Mapping) and data.get("physics_hz") is None:
            # the tier's rate, written into the config so that its dict and hash say it
            model = data.get("model", "hydraulic")
            if isinstance(model, str) and model in PHYSICS_RATE:
                data = {**data, "physics_hz": PHYSICS_RATE[model]}
        return data

    @field_validator("scenario", mode="before")
    @classmethod
    def _scenario(cls, value: object) -> object:
        if isinstance(value, Scenario):
            return value
        if isinstance(value, Path):
            return str(value)
        if isinstance(value, str):
            return value
        if isinstance(value, Mapping):
            try:
                return Scenario.model_validate(dict(value))
            except ValidationError as error:
                raise ValueError(_field_errors(error, "scenario")) from None
        raise ValueError(
            f"scenario = {value!r}: expected one of {list(SCENARIO_NAMES)}, a scenario YAML "
            "file path, a Scenario or a mapping of scenario fields"
        )

    @field_validator("scenario_overrides", mode="before")
    @classmethod
    def _scenario_overrides(cls, value: object) -> object:
        if value is None or isinstance(value, Mapping):
            return None if value is None else copy.deepcopy(dict(value))
        raise ValueError(f"scenario_overrides = {value!r}: expected None or a nested mapping")

    @field_validator("params", "servo", "analytic", mode="before")
    @classmethod
    def _override_sources(cls, value: object, info: Any) -> object:
        return _overrides(info.field_name, value)

    @field_validator("sensor_noise", "randomize", mode="before")
    @classmethod
    def _bools(cls, value: object, info: Any) -> object:
        return _strict_bool(info.field_name, value)

    @field_validator("model", "action_mode", "residual_base", mode="before")
    @classmethod
    def _choices(cls, value: object, info: Any) -> object:
        choices = {"model": MODEL_TIERS, "action_mode": ACTION_MODES}.get(
            info.field_name, RESIDUAL_BASES
        )
        if value not in choices:
            raise ValueError(f"{info.field_name} = {value!r}: expected one of {list(choices)}")
        return value

    @field_validator("randomize_ranges", mode="before")
    @classmethod
    def _ranges(cls, value: object) -> object:
        if isinstance(value, RandomizationRanges):
            return value
        try:
            return RandomizationRanges.model_validate(value)
        except ValidationError as error:
            messages = [item["msg"].removeprefix("Value error, ") for item in error.errors()]
            raise ValueError("; ".join(messages)) from None

    @field_validator("reward_weights", mode="before")
    @classmethod
    def _weights(cls, value: object) -> object:
        if isinstance(value, RewardWeights):
            return value
        valid = list(RewardWeights.model_fields)
        if not isinstance(value, Mapping):
            raise ValueError(
                f"reward_weights = {value!r}: expected None, a RewardWeights or a mapping of "
                f"some of its fields {valid}"
            )
        unknown = sorted(set(value) - set(valid))
        if unknown:
            raise ValueError(f"reward_weights: unknown keys {unknown}; expected some of {valid}")
        try:
            return RewardWeights(**value)
        except ValidationError as error:
            raise ValueError(_field_errors(error, "reward_weights")) from None

    @model_validator(mode="after")
    def _residual_base_needs_residual_mode(self) -> EnvConfig:
        if self.residual_base != "analytic" and self.action_mode != "residual":
            raise ValueError(
                f"residual_base = {self.residual_base!r} with action_mode = "
                f"{self.action_mode!r}: a base controller is what the residual mode corrects; "
                "expected action_mode='residual' (or the default residual_base='analytic')"
            )
        return self

    @model_validator(mode="after")
    def _rates(self) -> EnvConfig:
        assert self.physics_hz is not None  # _shorthands_and_defaults fills in the tier's rate
        ratio = self.physics_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            divisors = [
                f"{self.physics_hz / k:g}" for k in range(1, 121) if (self.physics_hz / k) % 1 == 0
            ][:8]
            raise ValueError(
                f"control_hz = {self.control_hz:g}: expected a divisor of physics_hz = "
                f"{self.physics_hz:g} Hz (e.g. {', '.join(reversed(divisors))}), or a "
                "physics_hz that is a multiple of control_hz"
            )
        return self

    def model_post_init(self, context: Any) -> None:
        self._resolved = self._resolve()

    # --- what the configuration loads ----------------------------------------------------------
    def _resolve(self) -> ResolvedConfig:
        rig = _loaded("params", self.params, load_rig)
        check_workspace(rig)
        if isinstance(self.scenario, Scenario):
            scenario = self.scenario
            if self.scenario_overrides:
                scenario = load_scenario(scenario, self.scenario_overrides)
        else:
            scenario = load_scenario(self.scenario, self.scenario_overrides)
        analytic = _loaded("analytic", self.analytic, load_analytic)
        check_scenario(scenario, rig, self.max_pendulum_angle, analytic.toolpoint_speed_limit)
        randomization = Randomization(self.randomize_ranges, rig) if self.randomize else None
        return ResolvedConfig(
            rig=rig,
            servo=_loaded("servo", self.servo, load_servo),
            analytic=analytic,
            scenario=scenario,
            randomization=randomization,
        )

    @property
    def resolved(self) -> ResolvedConfig:
        """The rig, servo and analytic settings, scenario and randomisation this config loads."""
        assert self._resolved is not None
        return self._resolved

    @property
    def action_dim(self) -> int:
        """Dimension of the action: 2 for the tool-point modes, 3 for the joint and valve ones."""
        return 2 if self.action_mode in ("toolpoint_velocity", "residual") else 3

    @property
    def episode_steps(self) -> int:
        """Steps until truncation: the scenario's duration at ``control_hz``, or
        ``max_episode_steps`` if that is smaller."""
        steps = round(self.resolved.scenario.duration * self.control_hz)
        return steps if self.max_episode_steps is None else min(steps, self.max_episode_steps)

    @classmethod
    def from_arguments(cls, config: EnvConfig | None = None, **settings: Any) -> EnvConfig:
        """``config`` with ``settings`` replacing its fields (the envs' keyword arguments), or
        a new config from ``settings`` alone."""
        if config is None:
            return cls(**settings)
        if not isinstance(config, EnvConfig):
            raise ValueError(f"config = {config!r}: expected an EnvConfig or None")
        if not settings:
            return config
        return cls(**{**config._fields(), **settings})

    def __eq__(self, other: object) -> bool:
        # the settings decide; what they load (rig, scenario, ...) follows from them
        return isinstance(other, EnvConfig) and self._fields() == other._fields()

    __hash__ = None  # type: ignore[assignment]  (fields hold mappings)

    def _fields(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in type(self).model_fields}

    def to_dict(self) -> dict[str, Any]:
        """The settings as JSON-able data (for metadata); ``EnvConfig(**config.to_dict())``
        rebuilds the same config. A scenario object becomes its mapping of fields; paths stay
        as given."""
        out: dict[str, Any] = {}
        for name, value in self._fields().items():
            if name == "residual_base" and value == "analytic":
                continue  # the default: the configs that do not set it keep their content_hash
            if isinstance(value, RandomizationRanges):
                value = value.as_json()
            elif isinstance(value, BaseModel):
                value = value.model_dump(mode="json")
            out[name] = copy.deepcopy(value)
        return out

    def content_hash(self) -> str:
        """SHA-256 of everything that determines the env: the settings and the content of the
        rig, servo, analytic and scenario they load (so an edited YAML changes it too)."""
        resolved = self.resolved
        data = {
            **self.to_dict(),
            "scenario": resolved.scenario.model_dump(mode="json"),
            "params": resolved.rig.model_dump(mode="json"),
            "servo": resolved.servo.model_dump(mode="json"),
            "analytic": resolved.analytic.model_dump(mode="json"),
        }
        text = json.dumps(data, sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()


def unexpected_arguments(owner: str, unknown: Sequence[str], valid: Iterable[str]) -> TypeError:
    """The ``TypeError`` for keyword arguments ``owner.__init__`` does not take.

    Worded as Python's own (``"X.__init__() got an unexpected keyword argument 'k'"``, once
    per key, in the order given) because frameworks probe constructors that way: TorchRL's
    ``GymEnv`` passes ``frameskip`` and drops it only when the error says so. The valid
    arguments follow, which Python's message lacks.
    """
    got = " and ".join(f"an unexpected keyword argument {key!r}" for key in unknown)
    return TypeError(f"{owner}.__init__() got {got}; valid arguments: {list(valid)}")


def config_from(
    owner: str,
    config: EnvConfig | str | Path | Scenario | None,
    settings: Mapping[str, Any],
    extra: Sequence[str] = (),
) -> EnvConfig:
    """The :class:`EnvConfig` of an env built as ``owner(config, **settings)``.

    ``config`` is an ``EnvConfig`` (``settings`` then replace its fields), a scenario (name,
    path or :class:`Scenario`, the first positional argument of the envs) or None.
    ``extra`` are the owner's own arguments, listed with the valid ones in the ``TypeError``
    for an unknown key.
    """
    unknown = [key for key in settings if key not in EnvConfig.model_fields]
    if unknown:
        raise unexpected_arguments(owner, unknown, [*EnvConfig.model_fields, *extra])
    if config is None or isinstance(config, EnvConfig):
        return EnvConfig.from_arguments(config, **settings)
    if "scenario" in settings:
        raise TypeError(
            f"{owner} got the scenario twice: {config!r} (positional) and "
            f"scenario={settings['scenario']!r}"
        )
    return EnvConfig(scenario=config, **settings)
