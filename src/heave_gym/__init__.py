"""heave_gym: an offshore hydraulic crane with a swinging payload on a heaving platform.

``import heave_gym`` registers the Gymnasium environments ``HeaveCrane-ScenarioA-v0``,
``-ScenarioB-v0``, ``-ScenarioC-v0`` and ``HeaveCrane-SeaState-v0``. The physics lives in
:mod:`heave_gym.model` (batched, numba-compiled), its parameters in :mod:`heave_gym.params`.
"""

from __future__ import annotations

import gymnasium as gym

from heave_gym._numba_cache import purge_stale_caches

purge_stale_caches()  # before any compiled module is imported

__version__ = "0.1.0"

__all__ = ["ENV_IDS", "__version__", "register_envs"]

# id -> scenario; durations (s) fix max_episode_steps at the default 50 Hz control rate
_SCENARIOS = {
    "HeaveCrane-ScenarioA-v0": ("A", 20.0),
    "HeaveCrane-ScenarioB-v0": ("B", 14.0),
    "HeaveCrane-ScenarioC-v0": ("C", 30.0),
    "HeaveCrane-SeaState-v0": ("SeaState", 60.0),
}
ENV_IDS = tuple(_SCENARIOS)


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent; done on import)."""
    for env_id, (scenario, duration) in _SCENARIOS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="heave_gym.envs.crane_env:HeaveCraneEnv",
            vector_entry_point="heave_gym.envs.vector_env:HeaveCraneVectorEnv",
            max_episode_steps=round(duration * 50),
            kwargs={"scenario": scenario},
        )


register_envs()
