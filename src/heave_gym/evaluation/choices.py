"""What the commands' ``--help`` lists, generated from the registries so that it cannot drift:
the scenarios (:data:`heave_gym.envs.ENV_IDS`), the policies (:data:`BUILTIN_POLICIES` and the
shipped agents of :func:`pretrained_agents`)."""

from __future__ import annotations

from heave_gym.envs import ENV_IDS
from heave_gym.evaluation.policies import BUILTIN_POLICIES, pretrained_agents

__all__ = ["EXECUTORS", "policy_choices", "scenario_choices"]

EXECUTORS = ("local", "ray")
"""Where ``heave-gym benchmark`` runs its cells and ``heave-gym train --seeds`` its runs: local
processes (the default) or Ray tasks (extra ``distributed``)."""


def scenario_choices() -> str:
    """Every registered scenario, e.g. ``"A, B, C, SeaState, Vessel"``."""
    return ", ".join(ENV_IDS)


def policy_choices() -> str:
    """What a policy argument may name: the built-ins, the shipped agents (their count and
    first and last name) and a model file or run folder."""
    agents = list(pretrained_agents())
    if not agents:
        shipped = "no shipped agents in this install"
    elif len(agents) <= 2:
        shipped = "shipped: " + ", ".join(agents)
    else:
        shipped = f"{len(agents)} shipped: {agents[0]} … {agents[-1]}"
    builtins = ", ".join(BUILTIN_POLICIES)
    return (
        f"{builtins}, a shipped agent's name ({shipped}), a model .zip or run folder, or a "
        "structured policy's policy.json (heave-gym evolve)"
    )
