"""Loading a saved Stable-Baselines3 agent without running code from its file.

Stable-Baselines3's ``load`` unpickles, with cloudpickle, every entry of the zip's ``data``
that it could not write as JSON (``stable_baselines3/common/save_util.py``, ``json_to_data``):
the policy class, the spaces, the schedules, the policy kwargs when they hold a class.
Unpickling calls whatever the pickle names, so a crafted ``model.zip`` runs arbitrary code on
the machine that loads it. :func:`load_agent` never unpickles. It reads

* ``policy.pth``, the policy's weights, with ``torch.load(..., weights_only=True)``, which
  builds tensors and plain containers only;
* the ``data`` entry as JSON: its plain values (``use_sde``, ``seed``, ``learning_rate``, the
  policy kwargs when SB3 could write them as JSON) and the plain fields SB3 writes beside each
  pickled entry for readers (a space's ``_shape``, ``dtype``, ``low`` and ``high``; each item
  of the policy kwargs, a class as its ``str``);
* the pickled policy class and policy kwargs only as opcodes (:func:`pickletools.genops`
  decodes them and executes nothing), to check that they name the algorithm's own policy
  class and hold nothing but plain values and the classes of :data:`CLASSES`.

From these it builds the algorithm's own ``MlpPolicy`` (:data:`POLICIES`: PPO/A2C's
``ActorCriticPolicy``, ``SACPolicy``, ``TD3Policy``, sb3-contrib's ``TQCPolicy``) exactly as
SB3's ``load`` would (the same constructor arguments after the same ``set_random_seed`` of
the saved seed, the same resampling of a gSDE exploration matrix at the end, so even sampled
actions agree) and loads the weights into it, every key and shape checked (``strict``).
The result is the SB3 policy object: its ``predict`` is the one ``model.predict`` calls, with
the same ``observation_space`` and ``action_space``.

An agent that cannot be rebuilt this way (a custom policy class or features extractor, an
activation outside :data:`CLASSES`, a space other than a ``Box``, weights that do not fit the
described network) raises :class:`NeedsUnpicklingError`; a file that is no SB3 model raises
:class:`AgentFileError`. The optional ``metadata.json`` beside the model, when it names the
algorithm (``"algo"``), must agree with the policy class the zip holds.

Observation normalisation (a ``VecNormalize`` pickle) is never read: heave_gym trains without
it (``rl/hyperparameters.py`` refuses ``norm_obs``), and reward normalisation does not change
the actions.
"""

from __future__ import annotations

import base64
import binascii
import inspect
import io
import json
import math
import pickletools
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.sb2_compat.rmsprop_tf_like import RMSpropTFLike
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.utils import set_random_seed
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy

__all__ = [
    "CLASSES",
    "POLICIES",
    "AgentFileError",
    "AgentSpec",
    "NeedsUnpicklingError",
    "agent_spec",
    "build_policy",
    "load_agent",
]


class AgentFileError(ValueError):
    """The file is not a Stable-Baselines3 model this loader (or SB3) can read."""


class NeedsUnpicklingError(ValueError):
    """The agent's policy cannot be rebuilt from plain data: only unpickling its ``data``
    (which runs code from the file) would rebuild it."""


def _policy_classes() -> dict[tuple[str, str], tuple[type[BasePolicy], str]]:
    """Each known policy class by its pickled reference ``(module, qualname)``, with the
    algorithm family that builds it (``on-policy``: ``use_sde`` is an argument of its own)."""
    found: dict[tuple[str, str], tuple[type[BasePolicy], str]] = {}
    for cls, family in ((ActorCriticPolicy, "on-policy"), (SACPolicy, "off-policy"),
                        (TD3Policy, "off-policy")):  # fmt: skip
        found[(cls.__module__, cls.__qualname__)] = (cls, family)
    try:
        from sb3_contrib.tqc.policies import TQCPolicy
    except ImportError:  # pragma: no cover - the rl extra installs sb3-contrib
        pass
    else:
        found[(TQCPolicy.__module__, TQCPolicy.__qualname__)] = (TQCPolicy, "off-policy")
    return found


POLICIES = _policy_classes()
"""The policies rebuilt from plain data: each algorithm's ``MlpPolicy``, by the reference
(module, qualified name) a pickle of the class holds."""
ALGORITHM_POLICIES = {
    "ppo": "ActorCriticPolicy",
    "a2c": "ActorCriticPolicy",
    "sac": "SACPolicy",
    "td3": "TD3Policy",
    "tqc": "TQCPolicy",
}
"""The policy class an algorithm's ``MlpPolicy`` is (a metadata.json's ``algo`` is checked
against the zip's)."""

_ACTIVATIONS = (torch.nn.ReLU, torch.nn.Tanh, torch.nn.ELU, torch.nn.LeakyReLU, torch.nn.GELU,
                torch.nn.SiLU, torch.nn.Sigmoid, torch.nn.Softplus, torch.nn.Mish,
                torch.nn.SELU, torch.nn.CELU, torch.nn.ReLU6, torch.nn.Hardtanh,
                torch.nn.Hardswish, torch.nn.Softsign)  # fmt: skip
_OPTIMIZERS = (torch.optim.Adam, torch.optim.AdamW, torch.optim.RMSprop, torch.optim.SGD,
               RMSpropTFLike)  # fmt: skip
CLASSES: dict[str, tuple[type, ...]] = {
    "activation_fn": _ACTIVATIONS,
    "optimizer_class": _OPTIMIZERS,
    "features_extractor_class": (FlattenExtractor,),
}
"""The classes a policy kwarg may name (torch's parameter-free activations, torch's usual
optimizers, SB3's flattening features extractor); any other class is code of the file's."""
_CLASS_OF = {
    key: {str(cls): cls for cls in classes} for key, classes in CLASSES.items()
}  # SB3 writes a class-valued item as str(cls): "<class 'torch.nn.modules.activation.ReLU'>"
_KNOWN_GLOBALS = {(cls.__module__, cls.__qualname__) for group in CLASSES.values() for cls in group}

# opcodes of a pickle that builds only plain values (containers, numbers, strings, bytes) and
# looks up globals; anything else (REDUCE, BUILD, NEWOBJ, INST, OBJ, EXT*, PERSID, buffers)
# calls or instantiates something
_PLAIN_OPCODES = frozenset(
    ("PROTO", "FRAME", "STOP", "MARK", "POP", "POP_MARK", "DUP", "MEMOIZE", "PUT", "BINPUT",
     "LONG_BINPUT", "GET", "BINGET", "LONG_BINGET", "NONE", "NEWTRUE", "NEWFALSE", "INT",
     "BININT", "BININT1", "BININT2", "LONG", "LONG1", "LONG4", "FLOAT", "BINFLOAT", "STRING",
     "BINSTRING", "SHORT_BINSTRING", "UNICODE", "BINUNICODE", "SHORT_BINUNICODE", "BINUNICODE8",
     "BINBYTES", "SHORT_BINBYTES", "BINBYTES8", "EMPTY_DICT", "DICT", "SETITEM", "SETITEMS",
     "EMPTY_LIST", "LIST", "APPEND", "APPENDS", "EMPTY_TUPLE", "TUPLE", "TUPLE1", "TUPLE2",
     "TUPLE3", "EMPTY_SET", "ADDITEMS", "FROZENSET", "GLOBAL", "STACK_GLOBAL")
)  # fmt: skip
_NO_PUSH = frozenset({"PROTO", "FRAME", "STOP", "MEMOIZE", "PUT", "BINPUT", "LONG_BINPUT"})
# numpy prints an array element with at most 8 fractional digits (its default precision);
# fewer means it printed the shortest string that reads back as exactly that number
_PRINT_PRECISION = 8


def _globals_of(entry: Mapping[str, Any], key: str) -> list[tuple[str, str]]:
    """The globals (module, name) a pickled ``data`` entry refers to, read from its opcodes
    (nothing is executed).

    Raises
    ------
    NeedsUnpicklingError
        If the pickle calls or instantiates anything (not plain values and class lookups).
    AgentFileError
        If the entry is not a readable pickle.
    """
    try:
        raw = base64.b64decode(str(entry[":serialized:"]).encode(), validate=True)
        opcodes = list(pickletools.genops(raw))
    except (binascii.Error, ValueError) as error:
        raise AgentFileError(f"data[{key!r}] is not a readable pickle ({error})") from None
    memo: dict[int, Any] = {}
    pushed: list[Any] = []  # what each opcode pushed: a string's value, else None
    found: list[tuple[str, str]] = []
    for opcode, argument, _ in opcodes:
        name = opcode.name
        if name not in _PLAIN_OPCODES:
            raise NeedsUnpicklingError(
                f"data[{key!r}] is a pickle that calls or builds objects ({name})"
            )
        if name == "MEMOIZE":
            memo[len(memo)] = pushed[-1] if pushed else None
        elif name in ("PUT", "BINPUT", "LONG_BINPUT"):
            memo[int(argument)] = pushed[-1] if pushed else None
        elif name in ("GET", "BINGET", "LONG_BINGET"):
            pushed.append(memo.get(int(argument)))
        elif name == "STACK_GLOBAL":
            module, qualname = pushed[-2:] if len(pushed) >= 2 else (None, None)
            if not (isinstance(module, str) and isinstance(qualname, str)):
                raise NeedsUnpicklingError(f"data[{key!r}] looks up a global it computes")
            found.append((module, qualname))
            pushed[-2:] = [None]
        elif name == "GLOBAL":
            module, _, qualname = str(argument).partition(" ")
            found.append((module, qualname))
            pushed.append(None)
        elif name not in _NO_PUSH:
            pushed.append(argument if isinstance(argument, str) else None)
    return found


def _policy_class(data: Mapping[str, Any]) -> tuple[type[BasePolicy], str]:
    entry = data.get("policy_class")
    if not isinstance(entry, Mapping) or ":serialized:" not in entry:
        raise AgentFileError("its data holds no policy_class")
    found = _globals_of(entry, "policy_class")
    if len(found) != 1:
        raise NeedsUnpicklingError("data['policy_class'] is not a reference to one class")
    reference = found[0]
    if reference not in POLICIES:
        raise NeedsUnpicklingError(
            f"its policy class {'.'.join(reference)} is not an algorithm's MlpPolicy "
            f"(known: {sorted(cls.__name__ for cls, _ in POLICIES.values())})"
        )
    return POLICIES[reference]


def _class_item(key: str, value: Any) -> type:
    """The class a class-valued policy kwarg names (SB3 wrote it as ``str(cls)``)."""
    cls = _CLASS_OF[key].get(value) if isinstance(value, str) else None
    if cls is None:
        known = sorted(c.__name__ for c in CLASSES[key])
        raise NeedsUnpicklingError(f"its policy kwarg {key} = {value!r} is not one of {known}")
    return cls


def _plain(value: Any) -> bool:
    """Whether ``value`` is plain JSON data (no class written as a string by SB3)."""
    if isinstance(value, str):
        return not value.startswith("<")  # str() of a class, function or object SB3 wrote
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    if isinstance(value, Mapping):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    return value is None or isinstance(value, (bool, int, float))


def _policy_kwargs(data: Mapping[str, Any], cls: type[BasePolicy]) -> dict[str, Any]:
    """The policy kwargs SB3's ``load`` would pass, from their plain form."""
    entry = data.get("policy_kwargs", {})
    if not isinstance(entry, Mapping):
        raise AgentFileError(f"data['policy_kwargs'] = {entry!r} is not a mapping")
    if ":serialized:" in entry:
        unknown = sorted(set(_globals_of(entry, "policy_kwargs")) - _KNOWN_GLOBALS)
        if unknown:
            names = ", ".join(".".join(reference) for reference in unknown)
            raise NeedsUnpicklingError(f"its policy kwargs hold the class {names}")
    given = {k: v for k, v in entry.items() if not k.startswith(":")}
    given.pop("device", None)  # as SB3's load: the device is the loader's
    net_arch = given.get("net_arch")
    if isinstance(net_arch, list) and net_arch and isinstance(net_arch[0], dict):
        given["net_arch"] = net_arch[0]  # SB3 < 1.8's form, converted as SB3's load does
    accepted = set(inspect.signature(cls.__init__).parameters) - {
        "self", "observation_space", "action_space", "lr_schedule"}  # fmt: skip
    kwargs: dict[str, Any] = {}
    for key, value in given.items():
        if key not in accepted:
            raise NeedsUnpicklingError(f"its policy kwarg {key!r} is not one of {cls.__name__}'s")
        if key in CLASSES:
            kwargs[key] = _class_item(key, value)
        elif _plain(value):
            kwargs[key] = value
        else:
            raise NeedsUnpicklingError(f"its policy kwarg {key} = {value!r} is not plain data")
    return kwargs


def _exact_token(token: str, dtype: np.dtype) -> bool:
    """Whether numpy's printed ``token`` reads back as exactly the element it printed: an
    integer, inf/nan, or a float printed with fewer than its maximum fractional digits."""
    if dtype.kind in "iub":
        return True
    mantissa = token.lower().split("e")[0].lstrip("+-")
    if mantissa in ("inf", "nan"):
        return True
    return len(mantissa.partition(".")[2]) < _PRINT_PRECISION


def _bounds(entry: Mapping[str, Any], key: str, which: str, shape: tuple[int, ...],
            dtype: np.dtype) -> np.ndarray:  # fmt: skip
    text = entry.get(which)
    if not isinstance(text, (str, int, float)):
        raise NeedsUnpicklingError(f"its {key} has no plain {which}")
    tokens = str(text).replace("[", " ").replace("]", " ").split()
    count = math.prod(shape)
    if "..." in tokens or len(tokens) != count or not all(_exact_token(t, dtype) for t in tokens):
        raise NeedsUnpicklingError(f"its {key}'s {which} is not written out exactly ({text!r})")
    try:
        values = np.array([float(t) for t in tokens]).astype(dtype)
    except ValueError:
        raise AgentFileError(f"its {key}'s {which} is not numbers ({text!r})") from None
    return values.reshape(shape)


def _space(data: Mapping[str, Any], key: str) -> spaces.Box:
    """A ``Box`` from the plain fields SB3 writes beside the pickled space."""
    entry = data.get(key)
    if not isinstance(entry, Mapping):
        raise AgentFileError(f"its data holds no {key}")
    kind = str(entry.get(":type:"))
    if kind not in ("<class 'gymnasium.spaces.box.Box'>", "<class 'gym.spaces.box.Box'>"):
        raise NeedsUnpicklingError(f"its {key} is a {kind}, not a Box")
    shape = entry.get("_shape", entry.get("shape"))
    if not (isinstance(shape, list) and all(isinstance(n, int) and n >= 0 for n in shape)):
        raise AgentFileError(f"its {key} has no plain shape ({shape!r})")
    try:
        dtype = np.dtype(str(entry.get("dtype")))
    except TypeError:
        raise AgentFileError(f"its {key} has no plain dtype ({entry.get('dtype')!r})") from None
    low = _bounds(entry, key, "low", tuple(shape), dtype)
    high = _bounds(entry, key, "high", tuple(shape), dtype)
    return spaces.Box(low=low, high=high, shape=tuple(shape), dtype=dtype)


@dataclass(frozen=True)
class AgentSpec:
    """What rebuilds an agent's policy, all of it read as plain data."""

    policy_class: type[BasePolicy]
    observation_space: spaces.Box
    action_space: spaces.Box
    kwargs: dict[str, Any]
    """The constructor's keyword arguments besides the spaces and the schedule."""
    seed: int | None
    """The saved seed, set before building as SB3's ``load`` sets it."""
    learning_rate: float
    """The optimizer's rate (no influence on actions)."""
    reset_noise: bool
    """Whether the algorithm explores with gSDE (``use_sde``): SB3's ``load`` then samples
    the exploration matrix once more, from the loaded ``log_std``."""


def _read_zip(path: Path) -> tuple[dict[str, Any], bytes]:
    try:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise AgentFileError("not a Stable-Baselines3 model (no data or policy.pth)")
            text = archive.read("data").decode("utf-8")
            weights = archive.read("policy.pth")
    except (OSError, zipfile.BadZipFile, UnicodeDecodeError) as error:
        raise AgentFileError(f"not a readable zip ({error})") from None
    try:
        data = json.loads(text)
    except ValueError as error:
        raise AgentFileError(f"its data is not JSON ({error})") from None
    if not isinstance(data, dict):
        raise AgentFileError("its data is not a JSON object")
    return data, weights


def agent_spec(data: Mapping[str, Any], algo: str | None = None) -> AgentSpec:
    """The policy a model's ``data`` (its JSON, pickled entries left encoded) describes.

    ``algo`` (a metadata.json's ``"algo"``), if given, must be the algorithm whose
    ``MlpPolicy`` the data names.

    Raises
    ------
    NeedsUnpicklingError
        If only unpickling would rebuild it (see the module docstring).
    AgentFileError
        If the data is not an SB3 model's.
    """
    cls, family = _policy_class(data)
    if algo is not None:
        expected = ALGORITHM_POLICIES.get(str(algo).lower())
        if expected is not None and expected != cls.__name__:
            raise AgentFileError(
                f"its metadata.json says algo {algo!r}, whose policy is {expected}, but the "
                f"model holds a {cls.__name__}"
            )
    use_sde = data.get("use_sde", False)
    if not isinstance(use_sde, bool):
        raise AgentFileError(f"its use_sde = {use_sde!r} is not a plain boolean")
    kwargs = _policy_kwargs(data, cls)
    if family == "on-policy":
        if "use_sde" in kwargs:
            raise AgentFileError("its policy kwargs repeat use_sde, an argument of PPO's own")
        kwargs["use_sde"] = use_sde  # as OnPolicyAlgorithm._setup_model passes it
    seed = data.get("seed")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
        raise AgentFileError(f"its seed = {seed!r} is not an integer")
    rate = data.get("learning_rate")
    return AgentSpec(
        policy_class=cls,
        observation_space=_space(data, "observation_space"),
        action_space=_space(data, "action_space"),
        kwargs=kwargs,
        seed=seed,
        learning_rate=float(rate) if isinstance(rate, (int, float)) else 0.0,
        reset_noise=use_sde,
    )


def build_policy(spec: AgentSpec, weights: Mapping[str, torch.Tensor]) -> BasePolicy:
    """The policy ``spec`` describes with ``weights`` (a state dict) loaded into it.

    Raises
    ------
    NeedsUnpicklingError
        If the weights do not fit the network the spec describes.
    AgentFileError
        If the policy class refuses the spec's arguments (as it would in SB3's ``load``).
    """
    if spec.seed is not None:
        set_random_seed(spec.seed)  # SB3's load seeds before building: the same initial draws
    rate = spec.learning_rate
    try:
        policy = spec.policy_class(spec.observation_space, spec.action_space,
                                   lambda _: rate, **spec.kwargs)  # fmt: skip
    except (TypeError, ValueError, AssertionError) as error:
        raise AgentFileError(f"{spec.policy_class.__name__} refuses its kwargs ({error})") from None
    policy = policy.to("cpu")
    try:
        policy.load_state_dict(dict(weights), strict=True)
    except (RuntimeError, TypeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise NeedsUnpicklingError(
            f"its weights do not fit the {spec.policy_class.__name__} its plain data describe "
            f"({first})"
        ) from None
    if spec.reset_noise:
        policy.reset_noise()  # as SB3's load ends, for gSDE: the same exploration matrix
    return policy


def load_agent(path: str | Path, metadata: Mapping[str, Any] | None = None) -> BasePolicy:
    """The policy of the SB3 model at ``path``, rebuilt from plain data (never unpickled).

    Parameters
    ----------
    path
        A model ``.zip`` as SB3's ``save`` writes it.
    metadata
        The agent's ``metadata.json`` (its ``"algo"`` is checked against the zip), or None.

    Returns
    -------
    BasePolicy
        The SB3 policy: ``predict(observation, state, episode_start, deterministic)`` as the
        model's, ``observation_space`` and ``action_space`` as saved.

    Raises
    ------
    NeedsUnpicklingError
        If the policy cannot be rebuilt from plain data.
    AgentFileError
        If the file is not an SB3 model.
    """
    data, raw = _read_zip(Path(path))
    algo = (metadata or {}).get("algo")
    spec = agent_spec(data, str(algo) if algo is not None else None)
    try:
        weights = torch.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises UnpicklingError, RuntimeError, EOFError...
        raise AgentFileError(
            f"its policy.pth is not a weights-only state dict ({type(error).__name__})"
        ) from None
    if not isinstance(weights, Mapping):
        raise AgentFileError("its policy.pth is not a state dict")
    return build_policy(spec, weights)
