"""The benchmark's policies: built-ins and trained agents, each evaluated in the env settings
it was trained with; a trained agent runs only on its own scenario, and one trained on another
plant or scenario than today's is stale (:mod:`heave_gym.evaluation.trained_env`)."""

from __future__ import annotations

from typing import Any

from heave_gym.envs import ENV_IDS
from heave_gym.evaluation import (
    BUILTIN_POLICIES,
    Staleness,
    UsageError,
    agent_metadata,
    builtin_factory,
    load_model_file,
    model_path,
    pretrained_agents,
    staleness,
)

__all__ = [
    "SCENARIO_OF_ID",
    "agent_env_kwargs",
    "agent_scenario",
    "agent_staleness",
    "make_policy",
    "unknown_policy",
]

SCENARIO_OF_ID = {env_id: scenario for scenario, env_id in ENV_IDS.items()}


def agent_scenario(policy: str) -> str | None:
    """The scenario a trained agent was trained on (metadata.json's ``env_id``), else None."""
    env_id = agent_metadata(policy).get("env_id")
    return SCENARIO_OF_ID.get(str(env_id)) if env_id is not None else None


def agent_env_kwargs(policy: str) -> dict[str, Any]:
    """The env arguments an agent was trained with (its metadata.json's ``env_kwargs``,
    without ``scenario``), so it is evaluated in its own action mode; ``{}`` for built-ins."""
    kwargs = dict(agent_metadata(policy).get("env_kwargs") or {})
    kwargs.pop("scenario", None)
    return kwargs


def agent_staleness(policy: str) -> Staleness | None:
    """Why a trained agent's results are not results on today's env (no ``env_identity`` in
    its metadata.json, or one that differs from today's env for its ``env_id`` and
    ``env_kwargs``), or None: a built-in, or an agent trained on today's env."""
    if policy in BUILTIN_POLICIES:
        return None
    return staleness(agent_metadata(policy))


def unknown_policy(policy: str) -> UsageError | None:
    """The error for a policy name that is no built-in, shipped agent or model file."""
    if policy in BUILTIN_POLICIES or model_path(policy) is not None:
        return None
    return UsageError(
        f"--policies: unknown policy {policy!r}; expected one of "
        f"{[*BUILTIN_POLICIES, *pretrained_agents()]} or the path of a saved model"
    )


def make_policy(name: str, env: Any, trust_pickled: bool = False) -> Any:
    """The policy ``name`` for ``env``: a built-in, a shipped agent, or a model path (loaded
    from plain data; by unpickling only with ``trust_pickled``, see
    :func:`heave_gym.evaluation.load_model_file`)."""
    if name in BUILTIN_POLICIES:
        return builtin_factory(name)(env)
    path = model_path(name)
    if path is None:
        raise unknown_policy(name) or UsageError(f"policy {name!r}: no model file")
    model, _ = load_model_file(path, name, trust_pickled)
    return model
