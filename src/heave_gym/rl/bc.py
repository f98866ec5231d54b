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
says how close it gets on the teacher's own states (issue 31: the partial observability of
the residual setup). Closed loop, the clone's small errors take it to states the teacher never
visited: on scenario A a clone fitted to 0.3 % RMS action error leaves a residual swing 4–20×
its teacher's. :func:`dagger` (Ross, Gordon & Bagnell 2011, *A Reduction of Imitation Learning
and Structured Prediction to No-Regret Online Learning*) closes that gap: it rolls the clone
out, labels the states it visits with the teacher's action (the built-in teacher run beside it
on the same observations, so its filters follow the clone's trajectory) and refits on the
aggregate (docs/training.md gives the figures).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from heave_gym.evaluation import UsageError

__all__ = [
    "DAGGER_SEED_START",
    "DEFAULT_BC_BATCH",
    "DEFAULT_BC_EPOCHS",
    "DEFAULT_BC_HOLDOUT",
    "DEFAULT_BC_LEARNING_RATE",
    "DEFAULT_DAGGER_EPISODES",
    "DEFAULT_DAGGER_EPOCHS",
    "CloneResult",
    "DaggerIteration",
    "clone_from_datasets",
    "clone_policy",
    "dagger",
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
DEFAULT_DAGGER_EPISODES = 20
"""Episodes (one batch) the clone is rolled out for in each DAgger iteration."""
DEFAULT_DAGGER_EPOCHS = 10
"""Passes over the aggregated pairs after each DAgger iteration (the weights carried over)."""
DAGGER_SEED_START = 2000
"""DAgger iteration i rolls out seeds ``DAGGER_SEED_START + i * episodes`` onwards: clear of
the dataset's default seeds (0–19), the evaluations during training (500–504) and the held-out
1000–1019."""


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
    dagger_iterations: int = 0,
    env_id: str | None = None,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """:func:`clone_policy` on the pairs of every dataset in ``sources`` (ids under ``root``
    or dataset folders, :func:`heave_gym.rl.datasets.load_demonstrations`), then
    ``dagger_iterations`` of :func:`dagger` with the datasets' teacher on ``env_id`` with
    ``env_kwargs`` (default: the first dataset's env); a summary for the run's metadata: the
    datasets (id, policy, scenario, split, seeds, env), the fit and each DAgger iteration.

    Raises
    ------
    UsageError
        For a dataset that does not load or fit the model, or DAgger over datasets of more
        than one teacher.
    """
    from heave_gym.rl.datasets import load_demonstrations

    loaded = [load_demonstrations(source, root) for source in sources]
    observations = np.concatenate([item.observations for item in loaded])
    actions = np.concatenate([item.actions for item in loaded])
    result = clone_policy(model, observations, actions,
                          np.concatenate([item.episode_starts for item in loaded]),
                          epochs=epochs, seed=seed)  # fmt: skip
    datasets = []
    for source, item in zip(sources, loaded, strict=True):
        described = item.metadata.get("heave_gym", {})
        keys = ("policy", "scenario", "split", "seeds", "env_id", "env_kwargs")
        datasets.append({"source": str(source), "dataset_id": item.metadata.get("dataset_id"),
                         **{key: described.get(key) for key in keys}})  # fmt: skip
    iterations: list[DaggerIteration] = []
    if dagger_iterations:
        teachers = sorted({str(entry["policy"]) for entry in datasets})
        if len(teachers) != 1:
            raise UsageError(
                f"DAgger: the datasets {list(sources)} have the teachers {teachers}; expected "
                "one teacher to label the clone's states"
            )
        first = datasets[0]
        iterations = dagger(
            model,
            teachers[0],
            env_id or str(first["env_id"]),
            env_kwargs if env_id is not None else dict(first["env_kwargs"] or {}),
            observations,
            actions,
            iterations=dagger_iterations,
        )
    return {"datasets": datasets, **result.as_dict(),
            "dagger": [asdict(iteration) for iteration in iterations]}  # fmt: skip


@dataclass(frozen=True)
class DaggerIteration:
    """One DAgger iteration: the clone's rollout and the refit after it.

    Attributes
    ----------
    seeds : list of int
        The rollout's seeds.
    pairs : int
        Aggregated (observation, teacher action) pairs after it.
    clone_primary, teacher_primary : float
        Mean over the rollout's episodes of the scenario's primary metric: the clone's
        (before the refit) and the teacher's on the same seeds.
    label_rmse : float
        RMS of (clone − teacher) on the states the clone visited (-), before the refit.
    cpu_s : float
        CPU seconds of the iteration (rollout, labels and refit).
    """

    seeds: list[int]
    pairs: int
    clone_primary: float
    teacher_primary: float
    label_rmse: float
    cpu_s: float


class _ShadowTeacher:
    """Acts with the clone and records the teacher's action on every observation: the
    teacher's ``predict`` sees the clone's trajectory, so its filters follow it."""

    def __init__(self, clone: Any, teacher: Any) -> None:
        from heave_gym.evaluation.inference import reproducible

        self.clone = reproducible(clone)
        self.teacher = teacher
        self.observations: list[np.ndarray] = []
        self.labels: list[np.ndarray] = []

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        label, _ = self.teacher.predict(observation, episode_start=episode_start)
        self.observations.append(np.array(observation, dtype=np.float32))
        self.labels.append(np.asarray(label, dtype=np.float32))
        action, _ = self.clone.predict(observation, episode_start=episode_start,
                                       deterministic=True)  # fmt: skip
        return action, state


def dagger(
    model: Any,
    teacher: str,
    env_id: str,
    env_kwargs: dict[str, Any] | None,
    observations: np.ndarray,
    actions: np.ndarray,
    *,
    iterations: int,
    episodes: int = DEFAULT_DAGGER_EPISODES,
    epochs: int = DEFAULT_DAGGER_EPOCHS,
    seed_start: int = DAGGER_SEED_START,
) -> list[DaggerIteration]:
    """DAgger from a clone (:func:`clone_policy` done): ``iterations`` times, roll
    ``model`` out on ``episodes`` seeds of ``env_id`` (``env_kwargs``), label every state
    it visits with the built-in ``teacher``'s action, add the pairs to ``observations``,
    ``actions`` (the demonstrations) and refit ``epochs`` passes on the aggregate.

    Raises
    ------
    UsageError
        For a teacher that is not a built-in, or a non-positive count.
    """
    from heave_gym.evaluation import builtin_factory, rollout
    from heave_gym.metrics import episode_metrics
    from heave_gym.sb3 import make_vec_env

    for name, value in (("iterations", iterations), ("episodes", episodes)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise UsageError(f"DAgger: {name} = {value!r}, expected an integer >= 1")
    factory = builtin_factory(teacher)
    pool_obs = [np.asarray(observations, dtype=np.float32)]
    pool_act = [np.asarray(actions, dtype=np.float32)]
    done: list[DaggerIteration] = []
    for iteration in range(iterations):
        cpu = time.process_time()
        seeds = list(range(seed_start + iteration * episodes, seed_start + (iteration + 1) *
                           episodes))  # fmt: skip
        venv = make_vec_env(env_id, episodes, monitor=False, **dict(env_kwargs or {}))
        try:
            primary = venv.unwrapped.task.scenario.primary_metric
            shadow = _ShadowTeacher(model, factory(venv))
            clone_episodes = rollout(shadow, venv, seeds)
        finally:
            venv.close()
        for row, episode in enumerate(clone_episodes):  # each row's own steps only
            pool_obs.append(np.stack([step[row] for step in shadow.observations[: len(episode)]]))
            pool_act.append(np.stack([step[row] for step in shadow.labels[: len(episode)]]))
        visited = np.concatenate(pool_obs[-episodes:])
        labels = np.concatenate(pool_act[-episodes:])
        label_error = _clone_error(model.policy, visited, labels)
        teacher_metrics = _primary(factory, env_id, env_kwargs, seeds, primary)
        clone_values = [getattr(episode_metrics(episode), primary) for episode in clone_episodes]
        clone_policy(model, np.concatenate(pool_obs), np.concatenate(pool_act), None,
                     epochs=epochs, seed=iteration + 1)  # fmt: skip
        done.append(
            DaggerIteration(
                seeds=seeds,
                pairs=int(sum(len(chunk) for chunk in pool_obs)),
                clone_primary=float(np.mean(clone_values)),
                teacher_primary=teacher_metrics,
                label_rmse=_rmse(label_error),
                cpu_s=time.process_time() - cpu,
            )
        )
    return done


def _primary(factory: Any, env_id: str, env_kwargs: Any, seeds: list[int], metric: str) -> float:
    """The teacher's mean primary metric on ``seeds`` (one batch)."""
    from heave_gym.evaluation import evaluate

    return float(np.mean([getattr(m, metric) for m in evaluate(factory, env_id, env_kwargs,
                                                               seeds)]))  # fmt: skip
