"""Batched rollouts: one episode per row of a :func:`heave_gym.sb3.make_vec_env` batch, row i
seeded ``seeds[i]``, which reproduces a single ``gym.make`` env reset with that seed step for
step (tests/test_agents.py holds it). A PyTorch policy predicts one row at a time
(:class:`~heave_gym.evaluation.inference.ReproduciblePolicy`), so row i's actions are those the
benchmark's one-env cell of seed ``seeds[i]`` computes, bit for bit."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from heave_gym.evaluation.inference import reproducible
from heave_gym.evaluation.policies import PolicyFactory

__all__ = ["evaluate", "rollout"]


def rollout(
    policy: Any,
    venv: Any,
    seeds: Sequence[int],
    deterministic: bool = True,
    max_steps: int | None = None,
) -> list[Any]:
    """One episode per row of ``venv``, row i reset with ``seeds[i]``; a list of
    :class:`heave_gym.metrics.Episode`, as :func:`heave_gym.metrics.record_episode` records
    them (one row per step, the values after the step).

    Parameters
    ----------
    policy
        Anything with SB3's ``predict`` that takes a batch ``(n, n_obs)``; told
        ``episode_start`` True on each row's first step. An SB3 model or policy predicts row
        by row (:func:`~heave_gym.evaluation.inference.reproducible`).
    venv
        A :class:`heave_gym.sb3.HeaveCraneSB3VecEnv` (or a wrapper of one) of ``len(seeds)``
        rows. Rows that have ended keep stepping (their steps are not recorded) until every
        row has.
    seeds
        One seed per row.
    deterministic
        Passed to ``predict``.
    max_steps
        Stop recording a row after this many steps (None: at its episode end).
    """
    from heave_gym.metrics import Episode, episode_context

    base = venv.unwrapped
    n = base.num_envs
    if len(seeds) != n:
        raise ValueError(f"seeds of length {len(seeds)}: expected one per row ({n})")
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps = {max_steps!r}: expected None or a positive integer")
    policy = reproducible(policy)
    base.set_seeds(list(seeds))
    observation = venv.reset()
    limits = np.asarray(base.task.rig.joint_limits.as_list(), dtype=np.float64)
    context = episode_context(base.task)
    infos: list[list[dict[str, Any]]] = [[] for _ in range(n)]
    rewards: list[list[float]] = [[] for _ in range(n)]
    actions: list[list[np.ndarray]] = [[] for _ in range(n)]
    ends = [(False, False)] * n
    live = np.ones(n, dtype=bool)
    starts = np.ones(n, dtype=bool)
    state: Any = None
    while live.any():
        action, state = policy.predict(
            observation, state=state, episode_start=starts, deterministic=deterministic
        )
        action = np.asarray(action)
        observation, _, dones, step_infos = venv.step(action)
        step_rewards = base.last_rewards  # float64, as the single env reports them
        for row in np.flatnonzero(live):
            info = step_infos[row]
            infos[row].append(info)
            rewards[row].append(float(step_rewards[row]))
            actions[row].append(action[row])
            if dones[row]:
                truncated = bool(info["TimeLimit.truncated"])
                ends[row] = (not truncated, truncated)
                live[row] = False
            elif max_steps is not None and len(infos[row]) >= max_steps:
                live[row] = False
        starts = dones
    return [
        Episode.from_steps(infos[row], rewards[row], actions[row], limits, *ends[row], context)
        for row in range(n)
    ]


def evaluate(
    policy: Any | PolicyFactory,
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    seeds: Sequence[int],
    deterministic: bool = True,
    max_steps: int | None = None,
) -> list[Any]:
    """Metrics (:class:`heave_gym.metrics.EpisodeMetrics`) of one episode per seed, all seeds
    in one batch.

    ``policy`` has ``predict``, or is a factory that builds one from the vector env (see
    :func:`heave_gym.evaluation.policies.builtin_factory`).
    """
    from heave_gym.metrics import episode_metrics
    from heave_gym.sb3 import make_vec_env

    if not seeds:
        raise ValueError("seeds: expected at least one seed")
    venv = make_vec_env(env_id, len(seeds), monitor=False, **dict(env_kwargs or {}))
    try:
        if not hasattr(policy, "predict") and callable(policy):
            policy = policy(venv)
        episodes = rollout(policy, venv, seeds, deterministic, max_steps)
    finally:
        venv.close()
    return [episode_metrics(episode) for episode in episodes]
