"""Behaviour cloning: an SB3 policy pre-trained on demonstrations (docs/training.md,
"Demonstrations"), the start of ``heave-gym train --bc-from DATASET``.

A short supervised fit in torch of the policy's *deterministic* action on the dataset's
(observation, action) pairs (:func:`heave_gym.rl.datasets.load_demonstrations`): for SAC and TQC
the actor's squashed mean (what ``predict(deterministic=True)`` returns), for TD3 the actor
(its target copied after), for PPO the mean of the action distribution. Mean squared error,
Adam, minibatches; the log-standard deviation, the critics and the value function are left as
the algorithm initialised them. ``imitation``'s BC is not used: its 1.0.1 release pins
``stable-baselines3~=2.2.1`` and ``gymnasium~=0.29``, older than this project's SB3 2.x and
Gymnasium 1.x.

The teachers (``analytic``, ``lqr-kf``) carry internal state (the payload-signal filter and
the washout integrator, the Kalman filter), which a memoryless MLP on the observation sees only
through the observation's previous action; the held-out error :func:`clone_policy` reports
says how close it gets (issue 31: the partial observability of the residual setup).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from heave_gym.evaluation import UsageError

__all__ = [
    "DEFAULT_BC_BATCH",
    "DEFAULT_BC_EPOCHS",
    "DEFAULT_BC_HOLDOUT",
    "DEFAULT_BC_LEARNING_RATE",
    "CloneResult",
    "clone_policy",
    "deterministic_action",
]

DEFAULT_BC_EPOCHS = 30
"""Passes over the training pairs (20 episodes of scenario A, 16 000 pairs: 1 900 Adam steps)."""
DEFAULT_BC_BATCH = 256
"""Pairs per Adam step."""
DEFAULT_BC_LEARNING_RATE = 1e-3
"""Adam's step size (SB3's own learning rates are for RL, 10–30× smaller)."""
DEFAULT_BC_HOLDOUT = 0.2
"""Fraction of the episodes (the last ones) held out to measure the fit, at least one."""


@dataclass(frozen=True)
class CloneResult:
    """What a fit did and how close it got.

    Attributes
    ----------
    pairs_train, pairs_holdout : int
        (observation, action) pairs fitted and held out (whole episodes held out).
    epochs : int
    train_rmse, holdout_rmse : float
        RMS over pairs and action components of (clone − teacher), actions in [-1, 1] (-).
    holdout_max_abs : float
        Largest |clone − teacher| on the held-out pairs (-).
    holdout_rmse_per_action : list of float
        The held-out RMS per action component (-).
    fit_cpu_s, fit_wall_s : float
        CPU and wall seconds of the fit (this process).
    """

    pairs_train: int
    pairs_holdout: int
    epochs: int
    train_rmse: float
    holdout_rmse: float
    holdout_max_abs: float
    holdout_rmse_per_action: list[float]
    fit_cpu_s: float
    fit_wall_s: float

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def deterministic_action(policy: Any, observation: Any) -> Any:
    """The action ``policy`` (an SB3 policy) takes on the observation tensor
    ``observation`` with ``deterministic=True``, differentiable: its ``_predict`` (SAC, TQC:
    the actor's squashed mean; TD3: the actor; PPO: the distribution's mean, which
    ``predict`` clips to [-1, 1])."""
    return policy._predict(observation, deterministic=True)


def _holdout_split(episode_starts: np.ndarray, fraction: float) -> np.ndarray:
    """A mask of the pairs of the last ``fraction`` of episodes (at least one episode; none
    for a single episode, which is then fitted and measured whole)."""
    starts = np.flatnonzero(episode_starts)
    if len(starts) < 2 or fraction <= 0:
        return np.zeros(len(episode_starts), dtype=bool)
    held = max(1, round(len(starts) * fraction))
    mask = np.zeros(len(episode_starts), dtype=bool)
    mask[starts[len(starts) - held] :] = True
    return mask


def _rmse(error: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(error)))) if error.size else float("nan")


def clone_policy(
    model: Any,
    observations: np.ndarray,
    actions: np.ndarray,
    episode_starts: np.ndarray | None = None,
    *,
    epochs: int = DEFAULT_BC_EPOCHS,
    batch_size: int = DEFAULT_BC_BATCH,
    learning_rate: float = DEFAULT_BC_LEARNING_RATE,
    holdout: float = DEFAULT_BC_HOLDOUT,
    seed: int = 0,
) -> CloneResult:
    """Fit ``model.policy``'s deterministic action to ``actions`` on ``observations`` in
    place (an SB3 PPO, SAC, TD3 or TQC model).

    Parameters
    ----------
    observations, actions
        ``(N, n_obs)`` and ``(N, n_act)``, the model's spaces' shapes; actions in [-1, 1].
    episode_starts
        ``(N,)``, True on each episode's first pair: the last ``holdout`` fraction of the
        episodes is held out (None: one episode, nothing held out).
    epochs, batch_size, learning_rate
        Passes over the training pairs, pairs per Adam step, Adam's step size.
    seed
        Seeds the minibatch order (torch's generator is not touched otherwise).

    Raises
    ------
    UsageError
        For shapes that do not match the model's spaces, actions outside [-1, 1], non-finite
        values, or a non-positive epoch count, batch size or learning rate.
    """
    import torch

    policy = model.policy
    obs = np.asarray(observations, dtype=np.float32)
    act = np.asarray(actions, dtype=np.float32)
    _check_pairs(model, obs, act, epochs, batch_size, learning_rate)
    starts = (
        np.zeros(len(obs), dtype=bool)
        if episode_starts is None
        else np.asarray(episode_starts, dtype=bool)
    )
    if starts.shape != (len(obs),):
        raise UsageError(f"episode_starts of shape {starts.shape}: expected ({len(obs)},)")
    held = _holdout_split(starts, holdout)
    train_obs, train_act = obs[~held], act[~held]
    device = policy.device
    x = torch.as_tensor(train_obs, device=device)
    y = torch.as_tensor(train_act, device=device)
    optimizer = torch.optim.Adam(policy.parameters(), lr=learning_rate)
    rng = np.random.default_rng(seed)
    cpu, wall = time.process_time(), time.perf_counter()
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = rng.permutation(len(train_obs))
        for first in range(0, len(order), batch_size):
            index = torch.as_tensor(order[first : first + batch_size], device=device)
            loss = torch.mean((deterministic_action(policy, x[index]) - y[index]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    policy.set_training_mode(False)
    if hasattr(policy, "actor_target"):  # TD3: the target starts as the cloned actor
        policy.actor_target.load_state_dict(policy.actor.state_dict())
    fit_cpu, fit_wall = time.process_time() - cpu, time.perf_counter() - wall
    train_error = _clone_error(policy, train_obs, train_act)
    holdout_error = _clone_error(policy, obs[held], act[held]) if held.any() else train_error
    return CloneResult(
        pairs_train=int((~held).sum()),
        pairs_holdout=int(held.sum()),
        epochs=int(epochs),
        train_rmse=_rmse(train_error),
        holdout_rmse=_rmse(holdout_error),
        holdout_max_abs=float(np.max(np.abs(holdout_error))),
        holdout_rmse_per_action=[_rmse(column) for column in holdout_error.T],
        fit_cpu_s=fit_cpu,
        fit_wall_s=fit_wall,
    )


def _clone_error(policy: Any, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """(clone − teacher) on the pairs, the clone's action as ``predict`` returns it
    (clipped to [-1, 1])."""
    import torch

    with torch.no_grad():
        predicted = deterministic_action(policy, torch.as_tensor(observations))
    return np.clip(predicted.cpu().numpy(), -1.0, 1.0) - actions


def _check_pairs(
    model: Any,
    obs: np.ndarray,
    act: np.ndarray,
    epochs: int,
    batch_size: int,
    learning_rate: float,
) -> None:
    want_obs = tuple(model.observation_space.shape)
    want_act = tuple(model.action_space.shape)
    if obs.ndim != 2 or tuple(obs.shape[1:]) != want_obs:
        raise UsageError(
            f"demonstrations: observations of shape {obs.shape}, expected (N, {want_obs[0]}) "
            "for the model's observation space; record the dataset with the env arguments "
            "the model trains with (--env-kwargs)"
        )
    if act.shape != (len(obs), *want_act):
        raise UsageError(
            f"demonstrations: actions of shape {act.shape}, expected ({len(obs)}, "
            f"{want_act[0]}) for the model's action space (the same action mode)"
        )
    if len(obs) == 0:
        raise UsageError("demonstrations: no (observation, action) pairs")
    if not (np.isfinite(obs).all() and np.isfinite(act).all()):
        raise UsageError("demonstrations: non-finite observations or actions")
    if np.abs(act).max() > 1.0:
        raise UsageError(
            f"demonstrations: actions up to {np.abs(act).max():g}, expected within [-1, 1]"
        )
    for name, value in (("epochs", epochs), ("batch size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise UsageError(f"behaviour cloning: {name} = {value!r}, expected an integer >= 1")
    if not learning_rate > 0:
        raise UsageError(f"behaviour cloning: learning rate = {learning_rate!r}, expected > 0")


def clone_from_datasets(
    model: Any,
    sources: Sequence[str],
    root: Any = None,
    *,
    epochs: int = DEFAULT_BC_EPOCHS,
    seed: int = 0,
) -> dict[str, Any]:
    """:func:`clone_policy` on the pairs of every dataset in ``sources`` (ids under ``root``
    or dataset folders, :func:`heave_gym.rl.datasets.load_demonstrations`); a summary for
    the run's metadata: the datasets (id, policy, scenario, split, seeds) and the fit."""
    from heave_gym.rl.datasets import load_demonstrations

    loaded = [load_demonstrations(source, root) for source in sources]
    result = clone_policy(
        model,
        np.concatenate([item.observations for item in loaded]),
        np.concatenate([item.actions for item in loaded]),
        np.concatenate([item.episode_starts for item in loaded]),
        epochs=epochs,
        seed=seed,
    )
    datasets = []
    for source, item in zip(sources, loaded, strict=True):
        described = item.metadata.get("heave_gym", {})
        datasets.append(
            {
                "source": str(source),
                "dataset_id": item.metadata.get("dataset_id"),
                **{
                    key: described.get(key)
                    for key in ("policy", "scenario", "split", "seeds", "env_id", "env_kwargs")
                },
            }
        )
    return {"datasets": datasets, **result.as_dict()}
