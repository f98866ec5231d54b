"""The checks SB3's ``predict(observation, state, episode_start, deterministic)`` arguments get
in every built-in and structured policy (one definition for :mod:`.analytic` and
:mod:`.structured`)."""

from __future__ import annotations

import numpy as np


def observation_batch(observation: np.ndarray, obs_dim: int) -> tuple[np.ndarray, bool]:
    """``observation`` as a float64 batch ``(n, obs_dim)`` and whether it was one row.

    Raises
    ------
    ValueError
        For a shape other than ``(obs_dim,)`` or ``(n, obs_dim)``, or non-finite entries.
    """
    obs = np.asarray(observation, dtype=np.float64)
    single = obs.ndim == 1
    batch = obs[None, :] if single else obs
    if batch.ndim != 2 or batch.shape[1] != obs_dim:
        raise ValueError(
            f"observation of shape {obs.shape}: expected ({obs_dim},) or (n, {obs_dim}) for "
            "this env's observation layout"
        )
    if not np.all(np.isfinite(batch)):
        raise ValueError("observation: expected finite values (got NaN or infinity)")
    return batch, single


def episode_starts(episode_start: np.ndarray | None, n: int) -> np.ndarray | None:
    """``episode_start`` as ``n`` booleans, one per observation row (None stays None).

    Raises
    ------
    ValueError
        For a number of flags other than ``n``.
    """
    if episode_start is None:
        return None
    starts = np.asarray(episode_start, dtype=bool).reshape(-1)
    if starts.shape != (n,):
        raise ValueError(
            f"episode_start of shape {np.shape(episode_start)}: expected ({n},), one flag per "
            "observation row"
        )
    return starts
