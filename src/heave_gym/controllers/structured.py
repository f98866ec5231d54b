"""Structured policies: a linear (or one-hidden-layer) map of the observation and of low-pass
filtered signals, saved as plain JSON data (no pickle: loading a file never runs its code).

The policy is a linear dynamic output-feedback controller
(docs/training.md, "Structured policies by CMA-ES"). At every control period Δt it

1. advances a bank of first-order low-pass filters, one per chosen observation entry
   (``signals``, by name) and cut-off frequency (``cutoffs_hz``):
   z ← α z + (1 − α) s with α = exp(−2π f_c Δt); at an episode's start each filter starts at
   its signal's first value (no start-up transient);
2. forms the features f = (observation, z), both in the env's scaled units, standardised as
   (f − ``feature_center``) / ``feature_scale`` (constants saved with the policy);
3. advances an integral per action dimension, v ← clip(v + Δt (W_i f + b_i), −1, 1), zero at an
   episode's start;
4. acts a = clip(W f + b + v, −1, 1) (``hidden = 0``), or
   a = clip(W₂ tanh(W₁ f + b₁) + b₂ + v, −1, 1).

The integral is the structure of the paper's LQR (its output integrated into the velocity
command, eq. 32) and of ``lqr-kf`` (the integrated acceleration); the filters stand in for their
payload-signal low-pass and Kalman estimate. The integrator is fixed rather than learned as a
weight of one on the previous action (which the observation holds), so that perturbing the
weights never moves its pole off z = 1.
Zero parameters are the zero action (in ``action_mode="residual"``: the analytic baseline
exactly).

The same arithmetic acts for one parameter set (:class:`StructuredPolicy`) and for a
population, one parameter set per row (:class:`ControllerState` with stacked parameters, what
:mod:`heave_gym.rl.evolution` trains with): each row's action is a sum over its own features in
a fixed order, so a row's actions do not depend on the batch it is computed in.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from heave_gym.controllers._predict import episode_starts, observation_batch

__all__ = [
    "DEFAULT_CUTOFFS_HZ",
    "DEFAULT_SIGNALS",
    "FORMAT",
    "FORMAT_VERSION",
    "POLICY_FILE",
    "ControllerState",
    "PolicyFileError",
    "PolicyStructure",
    "StructuredPolicy",
    "is_structured_policy_file",
    "load_structured_policy",
    "structure_from_data",
]

FORMAT = "heave_gym.structured_policy"
"""The ``format`` field of a structured policy file."""
FORMAT_VERSION = 1
POLICY_FILE = "policy.json"
"""A structured policy's file name in its run folder."""
DEFAULT_SIGNALS = ("q4", "q4_rate", "error_x", "error_y")
"""Filtered by default: the payload angle and rate (IMU) and the tool-point error."""
DEFAULT_CUTOFFS_HZ = (0.25, 1.0, 4.0)
"""Default filter cut-offs (Hz): below, at (the analytic law's ``filter_hz``, analytic.yaml)
and above the 0.79 Hz swing."""
_OBSERVATION_BOUND = 5.0  # the env's observation box (envs.task.OBSERVATION_BOUND)


class PolicyFileError(ValueError):
    """A structured policy file that does not read: names the file and the field."""


@dataclass(frozen=True)
class PolicyStructure:
    """What a parameter vector means: the observation layout it reads, the filter bank, the
    feature standardisation and the hidden width.

    Attributes
    ----------
    observation_names
        The env's observation entries in order (``task.layout.names``).
    action_dim
        Action dimensions.
    control_period
        The env's control period Δt (s); sets the filters' α.
    signals
        Observation entries filtered (names of ``observation_names``).
    cutoffs_hz
        Cut-off frequencies f_c (Hz), each applied to every signal.
    feature_center, feature_scale
        (n_features,) standardisation of the features (scaled observation units).
    hidden
        Hidden units of the one-hidden-layer (tanh) policy; 0 for the linear policy.
    """

    observation_names: tuple[str, ...]
    action_dim: int
    control_period: float
    signals: tuple[str, ...]
    cutoffs_hz: tuple[float, ...]
    feature_center: np.ndarray
    feature_scale: np.ndarray
    hidden: int = 0

    def __post_init__(self) -> None:
        unknown = [s for s in self.signals if s not in self.observation_names]
        if unknown:
            raise ValueError(
                f"signals {list(unknown)}: not observation entries; expected some of "
                f"{list(self.observation_names)}"
            )
        if not (self.control_period > 0 and math.isfinite(self.control_period)):
            raise ValueError(f"control_period = {self.control_period}: expected a time > 0 (s)")
        for cutoff in self.cutoffs_hz:
            if not (cutoff > 0 and math.isfinite(cutoff)):
                raise ValueError(f"cutoffs_hz: {cutoff}: expected frequencies > 0 (Hz)")
        if self.action_dim < 1 or self.hidden < 0:
            raise ValueError(
                f"action_dim = {self.action_dim}, hidden = {self.hidden}: expected >= 1, >= 0"
            )
        for name in ("feature_center", "feature_scale"):
            value = getattr(self, name)
            if np.shape(value) != (self.n_features,):
                raise ValueError(
                    f"{name} of shape {np.shape(value)}: expected ({self.n_features},)"
                )
        if not np.all(np.asarray(self.feature_scale) > 0):
            raise ValueError("feature_scale: expected positive values")

    @classmethod
    def for_layout(
        cls,
        observation_names: Sequence[str],
        action_dim: int,
        control_period: float,
        signals: Sequence[str] = DEFAULT_SIGNALS,
        cutoffs_hz: Sequence[float] = DEFAULT_CUTOFFS_HZ,
        hidden: int = 0,
    ) -> PolicyStructure:
        """A structure with unit standardisation (center 0, scale 1)."""
        n = len(observation_names) + len(signals) * len(cutoffs_hz)
        return cls(tuple(observation_names), int(action_dim), float(control_period),
                   tuple(signals), tuple(float(c) for c in cutoffs_hz), np.zeros(n),
                   np.ones(n), int(hidden))  # fmt: skip

    def with_standardisation(self, center: np.ndarray, scale: np.ndarray) -> PolicyStructure:
        """This structure with other feature constants."""
        return PolicyStructure(self.observation_names, self.action_dim, self.control_period,
                               self.signals, self.cutoffs_hz, np.asarray(center, dtype=float),
                               np.asarray(scale, dtype=float), self.hidden)  # fmt: skip

    @property
    def obs_dim(self) -> int:
        return len(self.observation_names)

    @property
    def n_features(self) -> int:
        return self.obs_dim + len(self.signals) * len(self.cutoffs_hz)

    @property
    def signal_index(self) -> np.ndarray:
        return np.array([self.observation_names.index(s) for s in self.signals], dtype=np.intp)

    @property
    def alphas(self) -> np.ndarray:
        """(n_cutoffs,) the filters' α = exp(−2π f_c Δt)."""
        return np.exp(-2.0 * np.pi * np.asarray(self.cutoffs_hz) * self.control_period)

    def shapes(self) -> dict[str, tuple[int, ...]]:
        """The parameter arrays by name and shape, in the order of the flat vector: the
        direct part (``weights``, ``bias``; behind ``hidden_*`` for ``hidden > 0``) and the
        integral's (``integral_weights``, ``integral_bias``, in 1/s)."""
        f, a, h = self.n_features, self.action_dim, self.hidden
        direct = (
            {"weights": (a, f), "bias": (a,)}
            if h == 0
            else {"hidden_weights": (h, f), "hidden_bias": (h,), "weights": (a, h), "bias": (a,)}
        )
        return {**direct, "integral_weights": (a, f), "integral_bias": (a,)}

    @property
    def n_parameters(self) -> int:
        return sum(math.prod(shape) for shape in self.shapes().values())

    def unflatten(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """Parameter arrays from flat vectors ``(..., n_parameters)`` (leading axes kept)."""
        flat = np.asarray(flat, dtype=np.float64)
        if flat.shape[-1] != self.n_parameters:
            raise ValueError(f"parameters of length {flat.shape[-1]}: expected {self.n_parameters}")
        out, k = {}, 0
        for name, shape in self.shapes().items():
            size = math.prod(shape)
            out[name] = flat[..., k : k + size].reshape(*flat.shape[:-1], *shape)
            k += size
        return out

    def flatten(self, arrays: Mapping[str, np.ndarray]) -> np.ndarray:
        """The flat vector of one parameter set."""
        return np.concatenate([np.asarray(arrays[name], dtype=np.float64).reshape(-1)
                               for name in self.shapes()])  # fmt: skip

    def as_data(self) -> dict[str, Any]:
        return {
            "observation_names": list(self.observation_names),
            "action_dim": self.action_dim,
            "control_period": self.control_period,
            "signals": list(self.signals),
            "cutoffs_hz": list(self.cutoffs_hz),
            "feature_center": np.asarray(self.feature_center).tolist(),
            "feature_scale": np.asarray(self.feature_scale).tolist(),
            "hidden": self.hidden,
        }


class ControllerState:
    """The per-row state of a :class:`PolicyStructure`: its low-pass filters and integrals
    (module notes), for ``n`` rows."""

    def __init__(self, structure: PolicyStructure, n: int) -> None:
        self.structure = structure
        self._index = structure.signal_index
        self._alpha = structure.alphas
        self.filters = np.zeros((n, len(self._index), len(self._alpha)))
        self.integral = np.zeros((n, structure.action_dim))
        self.fresh = np.ones(n, dtype=bool)

    @property
    def n(self) -> int:
        return self.filters.shape[0]

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Restart ``rows`` (mask or indices; all when None): the integrals at zero, the
        filters from their signals' next values."""
        index: Any = slice(None) if rows is None else rows
        self.fresh[index] = True
        self.integral[index] = 0.0

    def features(self, obs: np.ndarray) -> np.ndarray:
        """Standardised features ``(n, n_features)`` of scaled observations ``(n, obs_dim)``;
        advances the filters by one control period."""
        signal = obs[:, self._index]
        if self.fresh.any():  # start from the first value: no start-up transient
            self.filters[self.fresh] = signal[self.fresh, :, None]
            self.fresh[:] = False
        alpha = self._alpha
        self.filters = alpha * self.filters + (1.0 - alpha) * signal[:, :, None]
        raw = np.concatenate([obs, self.filters.reshape(self.n, -1)], axis=1)
        s = self.structure
        return (raw - s.feature_center) / s.feature_scale

    def act(self, obs: np.ndarray, parameters: Mapping[str, np.ndarray]) -> np.ndarray:
        """Actions ``(n, action_dim)`` in [-1, 1] for scaled observations ``(n, obs_dim)``;
        ``parameters`` from :meth:`PolicyStructure.unflatten`, one set shared by the rows or
        one per row (leading axis n). Advances the filters and the integrals."""
        x = self.features(obs)
        rate = _affine(x, parameters["integral_weights"], parameters["integral_bias"])
        self.integral = np.clip(self.integral + self.structure.control_period * rate, -1.0, 1.0)
        if self.structure.hidden:
            x = np.tanh(_affine(x, parameters["hidden_weights"], parameters["hidden_bias"]))
        direct = _affine(x, parameters["weights"], parameters["bias"])
        return np.clip(direct + self.integral, -1.0, 1.0)


def _affine(x: np.ndarray, weights: np.ndarray, bias: np.ndarray) -> np.ndarray:
    """x W^T + b per row, each row's sum over its own inputs in a fixed order (no BLAS
    product, whose rounding depends on the batch): ``x (n, i)``, ``weights (o, i)`` or
    ``(n, o, i)``, ``bias (o,)`` or ``(n, o)``."""
    return (x[:, None, :] * weights).sum(axis=-1) + bias


class StructuredPolicy:
    """A saved structured policy with Stable-Baselines3's ``predict`` (module notes).

    Parameters
    ----------
    structure
        What the parameters mean.
    parameters
        The flat parameter vector (:meth:`PolicyStructure.flatten`'s order).
    metadata
        Plain data saved with it (algorithm, env id and arguments, seeds, budget, ...).

    Notes
    -----
    The filter and integral states are kept per row of the observation batch; :meth:`predict`
    restarts a row where ``episode_start`` is True, and all rows when the batch size changes.
    """

    def __init__(
        self,
        structure: PolicyStructure,
        parameters: np.ndarray,
        metadata: Mapping[str, Any] | None = None,
    ) -> None:
        self.structure = structure
        self.parameters = np.array(parameters, dtype=np.float64).reshape(-1)
        self._arrays = structure.unflatten(self.parameters)
        self.metadata = dict(metadata or {})
        self.observation_space = spaces.Box(
            -_OBSERVATION_BOUND, _OBSERVATION_BOUND, (structure.obs_dim,), np.float32
        )
        self.action_space = spaces.Box(-1.0, 1.0, (structure.action_dim,), np.float32)
        self._state = ControllerState(structure, 1)

    def reset(self, rows: np.ndarray | None = None) -> None:
        """Restart the filters and integrals of ``rows`` (mask or indices; all when None)."""
        self._state.reset(rows)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for one observation ``(n_obs,)`` or a batch ``(n, n_obs)`` (float32, in
        [-1, 1]), as SB3's ``predict``; ``state`` is returned unchanged (the filters are kept
        here with the integrals), ``deterministic`` is unused (the policy is deterministic).

        Raises
        ------
        ValueError
            For an observation of the wrong shape or with non-finite entries, or an
            ``episode_start`` of the wrong length.
        """
        batch, single = observation_batch(observation, self.structure.obs_dim)
        if batch.shape[0] != self._state.n:
            self._state = ControllerState(self.structure, batch.shape[0])
        starts = episode_starts(episode_start, batch.shape[0])
        if starts is not None:
            self._state.reset(starts)
        action = self._state.act(batch, self._arrays).astype(np.float32)
        return (action[0] if single else action), state

    # --- the file -----------------------------------------------------------------------------
    def as_data(self) -> dict[str, Any]:
        """The policy file's content (plain JSON data)."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "structure": self.structure.as_data(),
            "parameters": {name: value.tolist() for name, value in self._arrays.items()},
            "metadata": self.metadata,
        }

    def save(self, path: str | Path) -> Path:
        """Write the policy to ``path`` as JSON, atomically (a temporary file renamed).
        Floats are written in full (``repr``), so a reload acts bit for bit the same."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(self.as_data(), indent=1, allow_nan=False)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(handle, 0o666 & ~umask)  # mkstemp's 0600 would hide a shipped policy
        try:
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                stream.write(text)
            os.replace(temporary, path)
        except BaseException:
            Path(temporary).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def load(cls, path: str | Path) -> StructuredPolicy:
        """:func:`load_structured_policy`."""
        return load_structured_policy(path)

    def __repr__(self) -> str:
        s = self.structure
        kind = "linear" if s.hidden == 0 else f"mlp({s.hidden})"
        return (f"StructuredPolicy({kind}, {s.n_features} features, signals {list(s.signals)} "
                f"at {list(s.cutoffs_hz)} Hz, {s.n_parameters} parameters)")  # fmt: skip


# --- reading a file, checked field by field ---------------------------------------------------
def _fail(path: Path, field: str, problem: str) -> PolicyFileError:
    return PolicyFileError(f"{str(path)!r}: field {field!r}: {problem}")


def _get(data: Mapping[str, Any], key: str, path: Path, where: str = "") -> Any:
    if key not in data:
        raise _fail(path, where + key, "missing")
    return data[key]


def _number_array(value: Any, shape: tuple[int, ...], path: Path, field: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise _fail(path, field, f"expected numbers of shape {shape}") from None
    if array.shape != shape:
        raise _fail(path, field, f"has shape {array.shape}, expected {shape}")
    if not np.all(np.isfinite(array)):
        raise _fail(path, field, "expected finite numbers (got NaN or infinity)")
    return array


def _integer(value: Any, path: Path, field: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise _fail(path, field, f"= {value!r}, expected an integer >= {least}")
    return value


def _strings(value: Any, path: Path, field: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise _fail(path, field, f"= {value!r}, expected a list of names")
    return tuple(value)


def structure_from_data(data: Any, path: Path) -> PolicyStructure:
    """A :class:`PolicyStructure` from its plain data (:meth:`PolicyStructure.as_data`),
    checked field by field; errors name ``path`` and the field."""
    if not isinstance(data, Mapping):
        raise _fail(path, "structure", "expected a mapping")
    w = "structure."
    names = _strings(_get(data, "observation_names", path, w), path, w + "observation_names")
    action_dim = _integer(_get(data, "action_dim", path, w), path, w + "action_dim", 1)
    hidden = _integer(_get(data, "hidden", path, w), path, w + "hidden", 0)
    period = _get(data, "control_period", path, w)
    if isinstance(period, bool) or not isinstance(period, (int, float)) or not period > 0:
        raise _fail(path, w + "control_period", f"= {period!r}, expected a time > 0 (s)")
    signals = _strings(_get(data, "signals", path, w), path, w + "signals")
    unknown = [s for s in signals if s not in names]
    if unknown:
        raise _fail(path, w + "signals", f"{unknown} are not in observation_names")
    cutoffs = _get(data, "cutoffs_hz", path, w)
    if not isinstance(cutoffs, list):
        raise _fail(path, w + "cutoffs_hz", f"= {cutoffs!r}, expected a list of frequencies")
    cutoff_array = _number_array(cutoffs, (len(cutoffs),), path, w + "cutoffs_hz")
    if not np.all(cutoff_array > 0):
        raise _fail(path, w + "cutoffs_hz", f"= {cutoffs!r}, expected frequencies > 0 (Hz)")
    n = len(names) + len(signals) * len(cutoffs)
    center = _number_array(_get(data, "feature_center", path, w), (n,), path,
                           w + "feature_center")  # fmt: skip
    scale = _number_array(_get(data, "feature_scale", path, w), (n,), path, w + "feature_scale")
    if not np.all(scale > 0):
        raise _fail(path, w + "feature_scale", "expected positive values")
    return PolicyStructure(names, action_dim, float(period), signals,
                           tuple(float(c) for c in cutoff_array), center, scale,
                           hidden)  # fmt: skip


def load_structured_policy(path: str | Path) -> StructuredPolicy:
    """Read a structured policy file (JSON, plain data only: nothing in it runs).

    Raises
    ------
    PolicyFileError
        For a file that is not JSON, another format or version, or a field that is missing
        or malformed: the message names the file and the field, and says what was expected.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise PolicyFileError(f"{str(path)!r}: does not read ({error})") from None
    except ValueError as error:
        raise PolicyFileError(f"{str(path)!r}: not JSON ({error})") from None
    if not isinstance(data, Mapping):
        raise PolicyFileError(f"{str(path)!r}: expected a JSON object")
    if data.get("format") != FORMAT:
        raise _fail(path, "format", f"= {data.get('format')!r}, expected {FORMAT!r}")
    if data.get("format_version") != FORMAT_VERSION:
        raise _fail(path, "format_version",
                    f"= {data.get('format_version')!r}, expected {FORMAT_VERSION}")  # fmt: skip
    structure = structure_from_data(_get(data, "structure", path), path)
    given = _get(data, "parameters", path)
    if not isinstance(given, Mapping):
        raise _fail(path, "parameters", "expected a mapping of arrays")
    shapes = structure.shapes()
    extra = sorted(set(given) - set(shapes))
    if extra:
        raise _fail(path, "parameters", f"unknown arrays {extra}; expected {list(shapes)}")
    arrays = {name: _number_array(_get(given, name, path, "parameters."), shape, path,
                                  f"parameters.{name}")
              for name, shape in shapes.items()}  # fmt: skip
    metadata = data.get("metadata", {})
    if not isinstance(metadata, Mapping):
        raise _fail(path, "metadata", "expected a mapping")
    return StructuredPolicy(structure, structure.flatten(arrays), metadata)


def is_structured_policy_file(path: str | Path) -> bool:
    """Whether ``path`` is a file named like a structured policy (``*.json``); its content
    is checked by :func:`load_structured_policy`."""
    path = Path(path)
    return path.suffix == ".json" and path.is_file()
