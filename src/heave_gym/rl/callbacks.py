"""Callbacks of ``heave-gym train``: atomic checkpoints (with a replay buffer file holding only
the transitions collected), a wall-time limit, periodic evaluation against the analytic
baseline, and progress (a bar with SB3's log tables printed above it, or lines in a log)."""

from __future__ import annotations

import json
import math
import pickle
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from heave_gym.evaluation import (
    BASELINE,
    builtin_factory,
    json_ready,
    rollout,
    save_atomic,
    summarize_metrics,
    write_atomic,
)
from heave_gym.evaluation.progress import Progress

__all__ = [
    "LOGGED_METRICS",
    "AboveTheBar",
    "AtomicCheckpoint",
    "BaselineEvalCallback",
    "CpuTimeBudget",
    "ProgressCallback",
    "WallTimeLimit",
    "load_replay_buffer",
    "print_above_bar",
    "save_replay_buffer",
]

LOGGED_METRICS = (
    "episode_return",
    "rms_tool_point_error",
    "peak_tool_point_error",
    "rms_pendulum_angle_deg",
    "peak_pendulum_angle_deg",
    "settling_time",
    "valve_saturation_fraction",
    "supply_energy",
    "total_cost",
    "length",
)
"""Metrics (means over the evaluation seeds) logged to TensorBoard as ``eval/<who>/<name>``;
every metric goes to ``evaluations.json``."""


def _row_arrays(buffer: Any) -> list[str]:
    """Names of the buffer's per-transition arrays (first axis: the buffer's rows)."""
    return [
        name
        for name, value in vars(buffer).items()
        if isinstance(value, np.ndarray) and value.ndim >= 1 and len(value) == buffer.buffer_size
    ]


def save_replay_buffer(buffer: Any, path: Path) -> None:
    """Pickle an SB3 replay buffer holding only the rows collected so far, not the whole
    preallocated capacity (``buffer_size`` rows of every array); :func:`load_replay_buffer`
    restores the capacity."""
    import copy

    rows = buffer.buffer_size if buffer.full else buffer.pos
    saved = copy.copy(buffer)  # shallow: the arrays are replaced by views of the filled rows
    for name in _row_arrays(buffer):
        setattr(saved, name, getattr(buffer, name)[:rows])
    saved.saved_rows = rows

    def write(target: Path) -> None:
        with Path(target).open("wb") as stream:
            pickle.dump(saved, stream, protocol=pickle.HIGHEST_PROTOCOL)

    save_atomic(write, path)


def load_replay_buffer(model: Any, path: Path) -> None:
    """Load a buffer written by :func:`save_replay_buffer` into ``model`` at its full capacity
    (the rows after the saved ones zero, as SB3 preallocates them)."""
    with Path(path).open("rb") as stream:
        saved = pickle.load(stream)  # our own checkpoint file, written by save_replay_buffer
    current = model.replay_buffer
    for name in _row_arrays(current):
        part = getattr(saved, name)
        if len(part) < saved.buffer_size:
            full = np.zeros_like(getattr(current, name))
            full[: len(part)] = part
            setattr(saved, name, full)
    saved.device = model.device
    model.replay_buffer = saved


class AboveTheBar:
    """A text stream that writes through ``tqdm.write``: each write clears the progress bars,
    writes to ``target`` and redraws the bars, so that text printed while a bar runs (SB3's
    log tables, the evaluation lines) lands above the bar and the bar stays on the last line
    (with no bar it is a plain write)."""

    def __init__(self, target: IO[str]) -> None:
        self.target = target

    def write(self, text: str) -> int:
        from tqdm import tqdm

        if text:
            tqdm.write(text, file=self.target, end="")
        return len(text)

    def flush(self) -> None:
        self.target.flush()

    def isatty(self) -> bool:
        return bool(getattr(self.target, "isatty", lambda: False)())


class ProgressCallback(BaseCallback):
    """Training progress (env steps of ``total``) through :class:`Progress`: a bar on a
    terminal, a line every few seconds in a log.

    While the bar runs, SB3's log tables (its logger's ``HumanOutputFormat``, at ``verbose``
    >= 1) and the evaluation lines of :class:`BaselineEvalCallback` go through
    :class:`AboveTheBar`, so that they print above the bar instead of into it; the logger's
    stream is restored when training ends."""

    def __init__(self, total: int, initial: int) -> None:
        super().__init__()
        self.total = int(total)
        self.initial = int(initial)
        self.progress: Progress | None = None
        self.rerouted: list[tuple[Any, IO[str]]] = []  # (output format, its own stream)

    def _on_training_start(self) -> None:
        self.progress = Progress(self.total, "train", "steps", initial=self.initial)
        if self.progress.bar is not None:
            self._reroute_tables()

    def _reroute_tables(self) -> None:
        from stable_baselines3.common.logger import HumanOutputFormat

        for output in getattr(self.model.logger, "output_formats", []):
            if isinstance(output, HumanOutputFormat) and not isinstance(output.file, AboveTheBar):
                self.rerouted.append((output, output.file))
                output.file = AboveTheBar(output.file)

    def _on_step(self) -> bool:
        if self.progress is not None:
            self.progress.update(self.model.num_timesteps)
        return True

    def _on_training_end(self) -> None:
        for output, stream in self.rerouted:
            output.file = stream
        self.rerouted = []
        if self.progress is not None:
            self.progress.close()
            self.progress = None


def print_above_bar(text: str) -> None:
    """Print ``text`` on stdout above any running progress bar (``tqdm.write``; a plain print
    when none runs)."""
    from tqdm import tqdm

    tqdm.write(text, file=sys.stdout)
    sys.stdout.flush()


def _remove_others(keep: Path, pattern: str) -> None:
    for old in keep.parent.glob(pattern):
        if old != keep:
            old.unlink(missing_ok=True)


def _means(summary: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    return {name: stats["mean"] for name, stats in summary.items()}


class AtomicCheckpoint(CheckpointCallback):
    """SB3's ``CheckpointCallback`` writing each file atomically and keeping only the latest
    replay buffer (the transitions collected, see :func:`save_replay_buffer`) and
    VecNormalize statistics; ``on_save`` runs after every save.

    ``save_freq`` counts vector steps (``n_envs`` env steps each), as SB3's does.
    """

    def __init__(self, save_freq: int, save_path: Path, on_save: Callable[[], None]) -> None:
        super().__init__(save_freq, str(save_path), "model", save_replay_buffer=True)
        self.on_save = on_save

    def _on_step(self) -> bool:
        if self.n_calls % self.save_freq == 0:
            self.save()
        return True

    def save(self) -> Path:
        """Write ``model_<steps>_steps.zip`` (and the replay buffer) now; its path."""
        self.num_timesteps = self.model.num_timesteps
        path = Path(self._checkpoint_path(extension="zip"))
        save_atomic(self.model.save, path)
        if getattr(self.model, "replay_buffer", None) is not None:
            buffer = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
            save_replay_buffer(self.model.replay_buffer, buffer)
            _remove_others(buffer, "model_replay_buffer_*_steps.pkl")
        vec_normalize = self.model.get_vec_normalize_env()
        if vec_normalize is not None:
            stats = Path(self._checkpoint_path("vecnormalize_", extension="pkl"))
            save_atomic(vec_normalize.save, stats)
            _remove_others(stats, "model_vecnormalize_*_steps.pkl")
        self.on_save()
        return path


class WallTimeLimit(BaseCallback):
    """Stops training after ``seconds`` (s) of wall time in this session."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = float(seconds)
        self.deadline = math.inf
        self.reached = False

    def _on_training_start(self) -> None:
        self.deadline = time.monotonic() + self.seconds

    def _on_step(self) -> bool:
        if time.monotonic() >= self.deadline:
            self.reached = True
            return False
        return True


class CpuTimeBudget(BaseCallback):
    """Stops training once the run has spent ``seconds`` (s) of CPU time learning, counted over
    every session: ``spent`` (s) from earlier sessions plus this process's CPU time since
    learning started (docs/protocol.md §2). Unlike a wall-time limit it does not shrink when
    another process shares the core, and a resumed run does not get a fresh budget."""

    def __init__(self, seconds: float, spent: float = 0.0) -> None:
        super().__init__()
        if not seconds > 0:
            raise ValueError(f"seconds = {seconds!r}: expected a positive CPU time budget")
        self.seconds = float(seconds)
        self.spent_before = float(spent)
        self.start = math.nan
        self.reached = self.spent_before >= self.seconds

    def _on_training_start(self) -> None:
        self.start = time.process_time()

    @property
    def spent(self) -> float:
        """CPU seconds of learning so far, earlier sessions included."""
        if math.isnan(self.start):
            return self.spent_before
        return self.spent_before + time.process_time() - self.start

    def _on_step(self) -> bool:
        if self.spent >= self.seconds:
            self.reached = True
            return False
        return True


BEST_MODEL = "best_model.zip"
"""A training run's best model so far (:class:`BaselineEvalCallback`)."""
BEST_RECORD = "best_model.json"
"""The evaluation record of :data:`BEST_MODEL` (its steps, CPU time and mean metrics)."""


def best_evaluation(history: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The evaluation record of highest mean return in ``history`` (None if it is empty): the
    rule that chooses a run's best model."""
    return max(history, key=lambda h: h["agent"]["episode_return"], default=None)


def _read_best(out: Path, history: Sequence[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The evaluation record of ``out``'s best model: its ``best_model.json``; for a run of an
    older version (no record) the best of ``history``, the one it saved; None when there is
    no model, or when the record is not the model's (written, then killed before the model:
    the record is newer), so that the next evaluation replaces both."""
    model, record = out / BEST_MODEL, out / BEST_RECORD
    if not model.is_file():
        return None
    if not record.is_file():
        return best_evaluation(history)
    if record.stat().st_mtime_ns > model.stat().st_mtime_ns:
        return None
    return json.loads(record.read_text())


def _last_time(history: Sequence[Mapping[str, Any]], key: str) -> float:
    """The last evaluation's ``key`` (s) in ``history``, or 0 (none, or a log without it)."""
    value = history[-1].get(key) if history else None
    return float(value) if value is not None else 0.0


class BaselineEvalCallback(BaseCallback):
    """Every ``eval_freq`` env steps, evaluate the agent and the analytic baseline on the same
    fixed seeds; log both to TensorBoard (``eval/agent/*``, ``eval/analytic/*``) and stdout.

    Parameters
    ----------
    env_id, env_kwargs
        The evaluation env: the training env's id and arguments (one row per seed).
    seeds
        Episode seeds, one batched rollout of all of them.
    eval_freq
        Env steps between evaluations (0: only when :meth:`evaluate` is called).
    out
        Run folder: ``evaluations.json``, ``best_model.zip`` and ``best_model.json`` are
        written there.
    history
        Earlier evaluations (a resumed run's ``evaluations.json``).
    cpu_clock
        The run's CPU time of learning (s, earlier sessions included), recorded with each
        evaluation as ``learning_cpu_time``: ``heave-gym train`` passes its budget's clock
        (:attr:`CpuTimeBudget.spent`), so the curve's CPU axis and the budget are one clock.
        None: this process's CPU time since learning started, after the last evaluation's.

    A fresh run (no earlier evaluations, 0 steps done) is evaluated before its first step:
    the untrained policy is a candidate of the best model, so a residual agent (which starts
    as its base controller) or a behaviour-cloned start is kept when no later evaluation beats
    it, and the learning curve starts at 0 steps. The best model is the one with the highest
    mean evaluation return on ``seeds`` (:func:`best_evaluation`; the reward ranks controllers
    like the primary metric: docs/protocol.md §3): it is saved as ``best_model.zip`` with its
    evaluation record in ``best_model.json``, the two written together, so a resumed run keeps
    the pair even when it repeats the steps after it.
    """

    def __init__(
        self,
        env_id: str,
        env_kwargs: Mapping[str, Any],
        seeds: Sequence[int],
        eval_freq: int,
        out: Path,
        history: list[dict[str, Any]] | None = None,
        verbose: int = 1,
        cpu_clock: Callable[[], float] | None = None,
    ) -> None:
        super().__init__(verbose)
        from heave_gym.sb3 import make_vec_env

        self.env_id = env_id
        self.seeds = list(seeds)
        self.eval_freq = int(eval_freq)
        self.out = Path(out)
        self.venv = make_vec_env(env_id, len(self.seeds), monitor=False, **dict(env_kwargs))
        self.history = list(history or [])
        self.cpu_clock = cpu_clock
        self.baseline: dict[str, Any] | None = None
        self.last_result: dict[str, Any] | None = None
        self.last_eval = -1
        self.best: Mapping[str, Any] | None = None
        self.continue_from(math.inf)
        # wall and CPU time of the run: earlier sessions' (a resumed run) plus this one's
        self.wall_offset = _last_time(self.history, "wall_time")
        self.cpu_offset = _last_time(self.history, "learning_cpu_time")
        self.session_start = time.monotonic()
        self.session_cpu_start = time.process_time()

    def continue_from(self, steps: float) -> None:
        """Keep only the earlier evaluations at or before ``steps`` env steps: a run resumed
        from a checkpoint older than its last evaluations (a killed session) repeats those
        steps, and its curve must not step back."""
        self.history = [h for h in self.history if h["timesteps"] <= steps]
        self.best = _read_best(self.out, self.history)
        self.wall_offset = _last_time(self.history, "wall_time")
        self.cpu_offset = _last_time(self.history, "learning_cpu_time")

    def learning_cpu_time(self) -> float:
        """The run's CPU time of learning now (s): ``cpu_clock``, or this process's since
        learning started after the last earlier evaluation's."""
        if self.cpu_clock is not None:
            return float(self.cpu_clock())
        return self.cpu_offset + time.process_time() - self.session_cpu_start

    @property
    def best_return(self) -> float:
        """The best model's mean evaluation return (−inf before the first evaluation)."""
        return self.best["agent"]["episode_return"] if self.best is not None else -math.inf

    def _on_training_start(self) -> None:
        self.last_eval = self.model.num_timesteps
        self.session_start = time.monotonic()
        self.session_cpu_start = time.process_time()
        if not self.history and self.model.num_timesteps == 0:
            self.evaluate(self.model)

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.num_timesteps - self.last_eval >= self.eval_freq:
            self.evaluate(self.model)
        return True

    def baseline_summary(self) -> dict[str, Any]:
        """The analytic controller's metrics on the seeds (computed once: it is
        deterministic on seeded episodes)."""
        if self.baseline is None:
            policy = builtin_factory(BASELINE)(self.venv)
            self.baseline = self._summary(rollout(policy, self.venv, self.seeds))
        return self.baseline

    def _summary(self, episodes: Sequence[Any]) -> dict[str, Any]:
        from heave_gym.metrics import episode_metrics

        metrics = [episode_metrics(episode) for episode in episodes]
        return {
            "summary": summarize_metrics(metrics),
            "episodes": [
                {"seed": seed, **m.as_dict()} for seed, m in zip(self.seeds, metrics, strict=True)
            ],
        }

    def evaluate(self, model: Any) -> dict[str, Any]:
        """Evaluate ``model`` (deterministic actions) and the baseline now; log, record, keep
        the best model; the evaluation record."""
        baseline = self.baseline_summary()
        agent = self._summary(rollout(model, self.venv, self.seeds, deterministic=True))
        steps = int(model.num_timesteps)
        self.last_eval = steps
        record = {
            "timesteps": steps,
            "time": time.time(),
            "wall_time": self.wall_offset + time.monotonic() - self.session_start,
            # the budget's clock (CpuTimeBudget): CPU s of learning over the run's sessions
            "learning_cpu_time": self.learning_cpu_time(),
            "seeds": self.seeds,
            "agent": _means(agent["summary"]),
            "analytic": _means(baseline["summary"]),
        }
        self.history.append(record)
        write_atomic(
            self.out / "evaluations.json", json.dumps(json_ready(self.history), indent=1).encode()
        )
        if record["agent"]["episode_return"] > self.best_return:
            # the record first, then the model: a kill between the two leaves a record whose
            # model is older, never a better model than its record says (_read_best checks)
            write_atomic(self.out / BEST_RECORD, json.dumps(json_ready(record), indent=1).encode())
            save_atomic(model.save, self.out / BEST_MODEL)
            self.best = record
        logger = getattr(model, "_logger", None)  # None before a model's first learn()
        if logger is not None:
            for who in ("agent", "analytic"):
                for name in LOGGED_METRICS:
                    value = record[who][name]
                    if math.isfinite(value):
                        logger.record(f"eval/{who}/{name}", float(value))
            logger.dump(steps)
        if self.verbose >= 1:
            a, b = record["agent"], record["analytic"]
            print_above_bar(
                f"eval at {steps} steps, seeds {self.seeds}: agent return {a['episode_return']:.1f}"
                f", RMS error {a['rms_tool_point_error'] * 1e3:.2f} mm, RMS q4 "
                f"{a['rms_pendulum_angle_deg']:.2f}° | analytic return "
                f"{b['episode_return']:.1f}, {b['rms_tool_point_error'] * 1e3:.2f} mm, "
                f"{b['rms_pendulum_angle_deg']:.2f}°"
            )
        self.last_result = {
            "timesteps": steps,
            "seeds": self.seeds,
            "agent": agent,
            "analytic": baseline,
        }
        return self.last_result
