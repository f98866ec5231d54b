"""heave_gym: an offshore hydraulic crane with a swinging payload on a heaving platform.

``import heave_gym`` registers the Gymnasium environments ``HeaveCrane-ScenarioA-v0``,
``-ScenarioB-v0``, ``-ScenarioC-v0``, ``HeaveCrane-SeaState-v0`` (pure heave) and
``HeaveCrane-Vessel-v0`` (surge, heave and pitch of a vessel). The physics lives in
:mod:`heave_gym.model` (batched, numba-compiled), its parameters in :mod:`heave_gym.params`.
"""

from __future__ import annotations

import gymnasium as gym

from heave_gym._numba_cache import announce_first_compile, purge_stale_caches

purge_stale_caches()  # before any compiled module is imported
announce_first_compile()  # one line on a terminal while a fresh install compiles

__version__ = "0.3.0"  # bumped when the dynamics change: shipped agents then count as stale

__all__ = ["ENV_IDS", "__version__", "register_envs"]

# id -> scenario
_SCENARIOS = {
    "HeaveCrane-ScenarioA-v0": "A",
    "HeaveCrane-ScenarioB-v0": "B",
    "HeaveCrane-ScenarioC-v0": "C",
    "HeaveCrane-SeaState-v0": "SeaState",
    "HeaveCrane-Vessel-v0": "Vessel",
}
ENV_IDS = tuple(_SCENARIOS)


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; done on import).

    No ``max_episode_steps`` is registered: the env truncates itself at the scenario's
    duration at whatever ``control_hz`` it runs (a step count fixed at registration would
    hold for one rate only). ``gym.make(..., max_episode_steps=n)`` still adds a TimeLimit.
    """
    for env_id, scenario in _SCENARIOS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="heave_gym.envs.crane_env:HeaveCraneEnv",
            vector_entry_point="heave_gym.envs.vector_env:HeaveCraneVectorEnv",
            kwargs={"scenario": scenario},
        )


register_envs()
