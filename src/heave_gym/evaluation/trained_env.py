"""The env an agent was trained on: its arguments as ``metadata.json`` stores them, the
identity training records (``env_identity``), and whether today's env is still that env.

A trained agent is *stale* when the env its ``env_id`` and ``env_kwargs`` build today differs
from the one it was trained on (the rig, servo, analytic or scenario YAMLs changed, or the
package version), or when its metadata records no ``env_identity`` (trained before it was
recorded, as the shipped agents of ``heave_gym/pretrained`` were). The benchmark and
``heave-gym evaluate`` say so beside every result of a stale agent.

The identity hashes what the configuration loads (:meth:`heave_gym.envs.EnvConfig.
content_hash`); a change of the dynamics' code alone is caught only through the package
version, which is recorded for that reason.
"""

from __future__ import annotations

import json
import shlex
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from heave_gym.evaluation.records import NOT_A_GIT_CHECKOUT, json_ready

__all__ = [
    "Staleness",
    "env_identity",
    "jsonable_env_kwargs",
    "restore_env_kwargs",
    "retrain_command",
    "staleness",
]


def jsonable_env_kwargs(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Env arguments as JSON, with no path of this machine: a
    :class:`~heave_gym.envs.Scenario`, or a scenario YAML file, as its fields (so a resumed or
    evaluated run needs no file); dataclasses as dicts; other values as given."""
    from dataclasses import asdict, is_dataclass

    from heave_gym.envs import Scenario, load_scenario

    out: dict[str, Any] = {}
    for key, value in env_kwargs.items():
        if key == "scenario" and isinstance(value, (str, Path)) and Path(value).suffix:
            value = load_scenario(value)  # a file: its content, not where it lies
        if isinstance(value, Scenario):
            value = {"__scenario__": value.model_dump(mode="json")}
        elif is_dataclass(value) and not isinstance(value, type):
            value = asdict(value)
        out[key] = json_ready(value)
    return out


def restore_env_kwargs(data: Mapping[str, Any] | None) -> dict[str, Any]:
    """Env arguments as constructor values: those stored by :func:`jsonable_env_kwargs`, or
    read from a command line (``randomize_ranges`` given as a mapping of ranges).

    Raises
    ------
    TypeError, ValueError
        For a ``randomize_ranges`` mapping with unknown keys or bad ranges.
    """
    from heave_gym.envs import RandomizationRanges, Scenario

    out: dict[str, Any] = {}
    for key, value in (data or {}).items():
        if isinstance(value, Mapping) and "__scenario__" in value:
            value = Scenario.model_validate(value["__scenario__"])
        elif key == "randomize_ranges" and isinstance(value, Mapping):
            value = RandomizationRanges(**{name: tuple(pair) for name, pair in value.items()})
        out[key] = value
    return out


def env_identity(env_id: str, env_kwargs: Mapping[str, Any] | None = None) -> dict[str, str]:
    """What determines the env ``gym.make(env_id, **env_kwargs)`` builds today:
    ``env_config_sha256``, the :meth:`~heave_gym.envs.EnvConfig.content_hash` of its
    configuration (the id's registered scenario unless ``env_kwargs`` gives one), and the
    ``heave_gym`` package version.

    Raises
    ------
    ValueError
        If ``env_id`` is not a registered heave_gym env; ``TypeError``/``ValueError`` from
        :class:`~heave_gym.envs.EnvConfig` for bad arguments.
    """
    import gymnasium as gym

    import heave_gym
    from heave_gym.envs import ENV_IDS, EnvConfig

    spec = gym.registry.get(env_id)
    if spec is None or env_id not in ENV_IDS.values():
        raise ValueError(f"env_id = {env_id!r}: expected one of {list(ENV_IDS.values())}")
    settings = {**dict(spec.kwargs), **dict(env_kwargs or {})}
    return {
        "env_config_sha256": EnvConfig(**settings).content_hash(),
        "heave_gym": heave_gym.__version__,
    }


def retrain_command(metadata: Mapping[str, Any]) -> str:
    """The command that trains an agent like the one ``metadata`` describes on today's env
    (its algorithm, env id, seed and env arguments): ``heave-gym train``, or ``heave-gym
    evolve`` for a structured policy (algorithm ``cma-es``, with its split, start, step size,
    seeds per candidate and CPU budget)."""
    algo = metadata.get("algo") or "<algo>"
    env_id = metadata.get("env_id") or "<env id>"
    if algo == "cma-es":  # heave_gym.rl.evolution's ALGO
        words = ["heave-gym", "evolve", "--env", str(env_id)]
        for flag, key in (("--split", "split"), ("--init", "init"), ("--sigma", "sigma0"),
                          ("--seeds-per-candidate", "seeds_per_candidate"),
                          ("--cpu-budget", "cpu_budget")):  # fmt: skip
            if metadata.get(key) is not None:
                words += [flag, f"{metadata[key]:g}" if isinstance(metadata[key], float)
                          else str(metadata[key])]  # fmt: skip
    else:
        words = ["heave-gym", "train", "--algo", str(algo), "--env", str(env_id)]
    if metadata.get("seed") is not None:
        words += ["--seed", str(metadata["seed"])]
    env_kwargs = metadata.get("env_kwargs") or {}
    if env_kwargs:
        # values as YAML flow (JSON is YAML), as --env-kwargs reads them
        words += ["--env-kwargs"] + [
            f"{key}={value if isinstance(value, str) else json.dumps(value)}"
            for key, value in env_kwargs.items()
        ]
    return shlex.join(words)


@dataclass(frozen=True)
class Staleness:
    """Why a trained agent's results are not results on today's env.

    ``reason`` says what differs, ``trained_commit`` the git commit it was trained at (as its
    metadata records it), ``command`` the command that retrains it."""

    reason: str
    trained_commit: str
    command: str

    @property
    def note(self) -> str:
        """The one line the report and ``heave-gym evaluate`` print for a stale agent."""
        return (
            f"stale: trained on a different plant/scenario ({self.reason}; trained at commit "
            f"{self.trained_commit}); retrain with `{self.command}`"
        )


def _short_commit(commit: object) -> str:
    text = str(commit) if commit else "not recorded"
    if text in (NOT_A_GIT_CHECKOUT, "not recorded"):
        return text
    head, dirty, _ = text.partition("-dirty")
    return head[:10] + ("-dirty" if dirty else "")


def staleness(metadata: Mapping[str, Any]) -> Staleness | None:
    """None if the agent ``metadata`` (its ``metadata.json``) describes was trained on the env
    its ``env_id`` and ``env_kwargs`` build today; else why not.

    Stale: no metadata or no ``env_identity`` in it, an env id or env arguments that no longer
    build an env, or an identity that differs from today's (:func:`env_identity`).
    """
    recorded = metadata.get("env_identity")
    reason: str | None = None
    if not isinstance(recorded, Mapping) or not recorded:
        reason = "its metadata.json records no env_identity"
    else:
        try:
            today = env_identity(str(metadata.get("env_id")), restore_env_kwargs(
                metadata.get("env_kwargs")))  # fmt: skip
        except (TypeError, ValueError) as error:
            reason = f"its env_id and env_kwargs no longer build an env ({error})"
        else:
            if recorded.get("env_config_sha256") != today["env_config_sha256"]:
                reason = "the env configuration's content hash differs from today's"
            elif recorded.get("heave_gym") != today["heave_gym"]:
                reason = (
                    f"trained with heave_gym {recorded.get('heave_gym')}, today "
                    f"{today['heave_gym']}"
                )
    if reason is None:
        return None
    return Staleness(reason, _short_commit(metadata.get("git_commit")), retrain_command(metadata))
