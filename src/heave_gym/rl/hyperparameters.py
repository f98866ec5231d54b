"""Hyperparameters of ``heave-gym train``: rl-zoo style YAML files (``configs/agents/<algo>.yaml``,
package data), merged ``default`` → env id → overrides, and turned into the algorithm's
constructor arguments."""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from heave_gym.rl.common import UsageError, parse_key_values

__all__ = [
    "OFF_POLICY",
    "RESIDUAL_KEYS",
    "RUN_KEYS",
    "algorithm_kwargs",
    "config_identity",
    "config_path",
    "is_residual",
    "load_hyperparameters",
    "residual_settings",
    "reward_normalization",
]

OFF_POLICY = ("sac", "td3", "tqc")
RUN_KEYS = ("policy", "n_envs", "n_timesteps", "noise_type", "noise_std", "normalize")
"""rl-zoo keys of a config block that are not constructor arguments of the algorithm."""
RESIDUAL_KEYS = ("zero_init", "actor_burn_in")
"""Keys of the ``residual:`` block that are not constructor arguments of SB3's SAC:
``zero_init`` (bool, :func:`heave_gym.rl.residual.zero_residual_output`) and
``actor_burn_in`` (env steps, :class:`heave_gym.rl.residual.ResidualSAC`)."""


def is_residual(env_kwargs: Mapping[str, Any] | None) -> bool:
    """Whether env arguments select the residual action mode."""
    return (env_kwargs or {}).get("action_mode") == "residual"


def residual_settings(hyperparameters: Mapping[str, Any]) -> tuple[bool, int]:
    """(``zero_init``, ``actor_burn_in``) of resolved hyperparameters (default False, 0).

    Raises
    ------
    UsageError
        For a ``zero_init`` that is not a bool or an ``actor_burn_in`` that is not a
        non-negative integer number of env steps.
    """
    zero = hyperparameters.get("zero_init", False)
    burn_in = hyperparameters.get("actor_burn_in", 0)
    if not isinstance(zero, bool):
        raise UsageError(f"zero_init = {zero!r}: expected true or false")
    if isinstance(burn_in, bool) or not isinstance(burn_in, (int, float)) or burn_in < 0:
        raise UsageError(f"actor_burn_in = {burn_in!r}: expected a number of env steps >= 0")
    if burn_in != int(burn_in):
        raise UsageError(f"actor_burn_in = {burn_in!r}: expected a whole number of env steps")
    return zero, int(burn_in)


SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU")
"""``policy_kwargs.activation_fn`` names, classes of ``torch.nn``."""
NOISE_TYPES = ("normal", "ornstein-uhlenbeck")
_MANAGED = (
    "self",
    "policy",
    "env",
    "tensorboard_log",
    "seed",
    "device",
    "verbose",
    "_init_setup_model",
)


def config_path(algo: str) -> Path:
    """``configs/agents/<algo>.yaml``."""
    from heave_gym.params import config_dir

    return config_dir() / "agents" / f"{algo}.yaml"


def _number_strings(value: Any) -> Any:
    # YAML 1.1 reads 3e-4 (no dot) as a string; parse_key_values reads such strings as numbers
    if isinstance(value, str):
        return parse_key_values([f"x={value}"], "config")["x"] if value.strip() else value
    if isinstance(value, Mapping):
        return {key: _number_strings(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_number_strings(item) for item in value]
    return value


def load_hyperparameters(
    algo: str,
    env_id: str,
    config: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    residual: bool = False,
) -> dict[str, Any]:
    """The hyperparameters of ``algo`` for ``env_id``: the config's ``default:`` block, then
    the ``env_id`` block over it (key by key, as rl-zoo's ``<<:`` merge), then, with
    ``residual`` (a run in the env's residual action mode), the config's ``residual:`` block,
    then ``overrides``. The ``residual:`` block may also hold :data:`heave_gym.rl.residual.
    RESIDUAL_KEYS` (``zero_init``, ``actor_burn_in``; docs/training.md, "Residual RL").

    Values are plain YAML (numbers, strings, lists, mappings; no code). ``lin_<x>`` for
    ``learning_rate`` / ``clip_range`` is a schedule falling linearly from x to 0.

    Raises
    ------
    UsageError
        For a missing or malformed file, a top-level key that is neither ``default``,
        ``residual`` nor a heave_gym env id, or a key the algorithm does not accept (named with
        the file).
    """
    from heave_gym.sb3 import algorithm_class, env_spec

    path = Path(config) if config is not None else config_path(algo)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as error:
        raise UsageError(f"--config {str(path)!r}: not readable ({error.strerror})") from None
    except yaml.YAMLError as error:
        problem = str(error).splitlines()[0]
        raise UsageError(f"--config {str(path)!r}: not valid YAML ({problem})") from None
    if not isinstance(data, dict) or not isinstance(data.get("default"), dict):
        raise UsageError(f"--config {str(path)!r}: expected a mapping with a 'default:' block")
    for key, block in data.items():
        if key not in ("default", "residual"):
            try:
                env_spec(str(key))
            except ValueError as error:
                raise UsageError(
                    f"--config {str(path)!r}: top-level key {key!r}: {error}"
                ) from None
        if not isinstance(block, dict):
            raise UsageError(f"--config {str(path)!r}: block {key!r} is not a mapping")
    merged = {**data["default"], **data.get(env_id, {})}
    if residual:
        merged.update(data.get("residual", {}))
    merged.update(overrides or {})
    merged = _number_strings(merged)
    cls = algorithm_class(algo)
    accepted = [p for p in inspect.signature(cls.__init__).parameters if p not in _MANAGED]
    extra = RUN_KEYS + (RESIDUAL_KEYS if residual else ())
    unknown = sorted(set(merged) - set(accepted) - set(extra))
    if unknown:
        raise UsageError(
            f"{str(path)!r} ({env_id}, with overrides {dict(overrides or {})}): unknown "
            f"hyperparameter(s) {unknown} for {cls.__name__}; expected some of "
            f"{sorted([*accepted, *extra])}"
        )
    if residual and (set(merged) & set(RESIDUAL_KEYS)) and algo not in ("sac",):
        raise UsageError(
            f"{str(path)!r} ({env_id}): {sorted(set(merged) & set(RESIDUAL_KEYS))} are set "
            f"for the residual mode, which heave_gym.rl.residual implements for sac only "
            f"(got algo {algo!r})"
        )
    if residual:
        residual_settings(merged)  # refuses bad values with the file's name
    for key in ("n_envs", "n_timesteps"):
        value = merged.get(key)
        if value is not None and not (isinstance(value, (int, float)) and value >= 1):
            raise UsageError(f"{str(path)!r} ({env_id}): {key} = {value!r}: expected >= 1")
    if str(algo).lower() in OFF_POLICY:
        _check_off_policy(merged, f"{str(path)!r} ({env_id})")
    merged["policy"] = merged.get("policy", "MlpPolicy")
    return merged


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_count(value: Any) -> bool:
    """An integer, or a float that is one (``1e6`` in YAML)."""
    return _is_int(value) or (isinstance(value, float) and value.is_integer())


def _check_off_policy(merged: Mapping[str, Any], where: str) -> None:
    """The collection keys of an off-policy config, which set its env steps per CPU second
    (configs/agents/sac.yaml): SB3 accepts a ``gradient_steps: 0`` or a ``batch_size`` above
    ``buffer_size`` and then learns nothing or fails at its first sample.

    Raises
    ------
    UsageError
        Naming the key, its value and what was expected.
    """
    expected = {
        "train_freq": "a positive integer of vector steps, or [n, 'step' | 'episode']",
        "gradient_steps": "a positive integer, or -1 (as many as env steps collected)",
        "learning_starts": "an integer >= 0 of env steps",
        "batch_size": "a positive integer",
        "buffer_size": "a positive integer",
    }
    checks = {
        "train_freq": lambda v: (_is_int(v) and v >= 1)
        or (isinstance(v, (list, tuple)) and len(v) == 2 and _is_int(v[0]) and v[0] >= 1
            and v[1] in ("step", "episode")),
        "gradient_steps": lambda v: _is_int(v) and (v >= 1 or v == -1),
        "learning_starts": lambda v: _is_count(v) and v >= 0,
        "batch_size": lambda v: _is_int(v) and v >= 1,
        "buffer_size": lambda v: _is_count(v) and v >= 1,
    }  # fmt: skip
    for key, ok in checks.items():
        if key in merged and not ok(merged[key]):
            raise UsageError(f"{where}: {key} = {merged[key]!r}: expected {expected[key]}")
    batch, buffer = merged.get("batch_size"), merged.get("buffer_size")
    if batch is not None and buffer is not None and batch > buffer:
        raise UsageError(
            f"{where}: batch_size = {batch!r} exceeds buffer_size = {buffer!r}: expected a "
            "batch no larger than the replay buffer"
        )


def _schedule(key: str, value: Any) -> Any:
    if isinstance(value, str) and value.startswith("lin_"):
        from stable_baselines3.common.utils import LinearSchedule

        try:
            start = float(value[4:])
        except ValueError:
            raise UsageError(f"{key} = {value!r}: expected lin_<number>") from None
        return LinearSchedule(start, 0.0, 1.0)
    return value


def reward_normalization(hyperparameters: Mapping[str, Any]) -> dict[str, Any] | None:
    """``VecNormalize`` arguments from rl-zoo's ``normalize`` key, or None (no wrapper).

    Only the reward is normalised: the env scales its observations already, and a saved agent
    acts on raw observations, so it needs no statistics to be evaluated or benchmarked.
    ``normalize: {norm_obs: false, norm_reward: true}`` (``gamma`` defaults to the
    algorithm's).

    Raises
    ------
    UsageError
        For ``normalize: true`` or ``norm_obs: true``, or unknown keys.
    """
    value = hyperparameters.get("normalize")
    if value in (None, False):
        return None
    allowed = ("norm_obs", "norm_reward", "clip_reward", "gamma", "epsilon")
    if not isinstance(value, Mapping) or value.get("norm_obs", True) or set(value) - set(allowed):
        raise UsageError(
            f"normalize = {value!r}: expected {{norm_obs: false, norm_reward: true}} (keys of "
            f"{list(allowed)}); observations are scaled by the env already, and an agent that "
            "needs observation statistics cannot be evaluated or benchmarked without them"
        )
    kwargs = {"norm_obs": False, "gamma": float(hyperparameters.get("gamma", 0.99)), **value}
    return kwargs


def algorithm_kwargs(
    algo: str, hyperparameters: Mapping[str, Any], action_dim: int
) -> dict[str, Any]:
    """Constructor keyword arguments from resolved hyperparameters: schedules, the
    ``policy_kwargs`` activation by name, rl-zoo's ``noise_type``/``noise_std`` as an action
    noise object, ``train_freq: [n, "episode"]`` as a tuple.

    Raises
    ------
    UsageError
        For an unknown activation or noise type.
    """
    import torch.nn

    kwargs = {k: v for k, v in hyperparameters.items() if k not in RUN_KEYS + RESIDUAL_KEYS}
    for key in SCHEDULE_KEYS:
        if key in kwargs:
            kwargs[key] = _schedule(key, kwargs[key])
    policy_kwargs = dict(kwargs.get("policy_kwargs") or {})
    if "activation_fn" in policy_kwargs:
        name = policy_kwargs["activation_fn"]
        if name not in ACTIVATIONS:
            raise UsageError(
                f"policy_kwargs.activation_fn = {name!r}: expected one of {list(ACTIVATIONS)}"
            )
        policy_kwargs["activation_fn"] = getattr(torch.nn, name)
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise_type = hyperparameters.get("noise_type")
    if noise_type is not None:
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        if algo not in OFF_POLICY or noise_type not in NOISE_TYPES:
            raise UsageError(
                f"noise_type = {noise_type!r}: expected one of {list(NOISE_TYPES)}, for "
                f"{list(OFF_POLICY)} only"
            )
        sigma = float(hyperparameters.get("noise_std", 0.1)) * np.ones(action_dim)
        noise_class = NormalActionNoise if noise_type == "normal" else OrnsteinUhlenbeckActionNoise
        kwargs["action_noise"] = noise_class(mean=np.zeros(action_dim), sigma=sigma)
    return kwargs


def config_identity(config: str | Path | None, algo: str) -> dict[str, str]:
    """The hyperparameter file a run reads, as recorded in ``metadata.json``: its file name
    and the SHA-256 of its content (no path of the machine), and ``"packaged"`` for the
    package's own ``configs/agents/<algo>.yaml``."""
    path = Path(config) if config is not None else config_path(algo)
    return {
        "name": path.name,
        "source": "packaged" if config is None else "user",
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
    }
