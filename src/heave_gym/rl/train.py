"""Train a Stable-Baselines3 agent (PPO, SAC, TD3, TQC) on a heave_gym environment.

``heave-gym train --algo sac --env HeaveCrane-ScenarioA-v0`` (or ``python agents/train.py
...``) trains on :func:`heave_gym.sb3.make_vec_env` (``--n-envs`` rows of one compiled batch)
with the hyperparameters of ``configs/agents/<algo>.yaml`` for the env id, and writes to
``--out`` (default ``runs/<algo>_<env>_<seed>``):

* ``model.zip``: the final model; ``best_model.zip``: the one with the best mean evaluation
  return so far, the untrained model's evaluation at 0 steps included (its record in
  ``best_model.json`` and ``metadata.json``'s ``best_evaluation``; the shipped agents are
  these, agents/train_pretrained.py);
* ``checkpoints/model_<steps>_steps.zip`` every ``--checkpoint-freq`` env steps and at the end,
  with the replay buffer of the latest one (off-policy algorithms; only the transitions
  collected, not the preallocated capacity);
* ``tb/``: TensorBoard logs (SB3's training scalars and ``eval/agent/*``,
  ``eval/analytic/*``);
* ``evaluations.json``: every periodic evaluation: the agent and the analytic controller
  (:class:`heave_gym.controllers.AnalyticController`, same env settings) on the same fixed seeds
  (``--eval-seeds``, 500–504 by default, never the held-out ``HELD_OUT_SEEDS``);
* ``metadata.json`` (rewritten atomically at the start, at each checkpoint and at the end): the
  command, git commit (or "not a git checkout", and the hash of the diff when the checkout
  has local changes), package versions, the hyperparameter file by name and content hash,
  seed, algorithm, env id and env arguments, ``env_identity`` (the content hash of the env's
  configuration and the package version: :func:`heave_gym.evaluation.env_identity`, by which
  the benchmark tells an agent trained on an older plant or scenario), the resolved
  hyperparameters, timesteps done, wall time, throughput and the final evaluation of agent
  and baseline.

``--bc-from DATASET ...`` starts a new run from a policy behaviour-cloned on Minari datasets of
demonstrations (:mod:`heave_gym.rl.bc`, :mod:`heave_gym.rl.datasets`; the fit is recorded in
``metadata.json``'s ``behaviour_cloning``).

``--resume`` continues a run from its latest checkpoint (replay buffer included, the step
count and the TensorBoard curve continuing) up to ``--timesteps`` in total. Bad input (an
unknown algorithm or env id, a bad env argument or hyperparameter) stops with one line on
stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback, CallbackList

from heave_gym.evaluation import (
    HELD_OUT_SEEDS,
    TRAIN_EVAL_SEEDS,
    UsageError,
    env_identity,
    git_state,
    json_ready,
    package_versions,
    save_atomic,
    write_atomic,
)
from heave_gym.evaluation.choices import EXECUTORS
from heave_gym.rl.bc import DEFAULT_BC_EPOCHS, clone_from_datasets
from heave_gym.rl.callbacks import (
    BEST_MODEL,
    AtomicCheckpoint,
    BaselineEvalCallback,
    CpuTimeBudget,
    ProgressCallback,
    WallTimeLimit,
    load_replay_buffer,
)
from heave_gym.rl.common import (
    OneLineParser,
    jsonable_env_kwargs,
    parse_key_values,
    restore_env_kwargs,
)
from heave_gym.rl.hyperparameters import (
    OFF_POLICY,
    algorithm_kwargs,
    config_identity,
    is_residual,
    load_hyperparameters,
    residual_settings,
    reward_normalization,
)

__all__ = [
    "DEFAULT_CHECKPOINT_FREQ",
    "DEFAULT_EVAL_FREQ",
    "RunPlan",
    "TrainOptions",
    "TrainResult",
    "build_model",
    "main",
    "plan_run",
    "train",
]

DEFAULT_EVAL_FREQ = 25_000
"""Env steps between evaluations (all rows together)."""
DEFAULT_CHECKPOINT_FREQ = 50_000
"""Env steps between checkpoints (all rows together)."""
_CHECKPOINT = re.compile(r"^model_(\d+)_steps\.zip$")


@dataclass(frozen=True)
class TrainOptions:
    """What a training run is asked for (the command's options); see :func:`train`."""

    algo: str | None = None
    env_id: str | None = None
    timesteps: int | None = None
    seed: int | None = None
    n_envs: int | None = None
    env_kwargs: Mapping[str, Any] | None = None
    config: str | Path | None = None
    hyperparams: Mapping[str, Any] | None = None
    out: str | Path | None = None
    resume: bool = False
    eval_freq: int | None = None
    eval_seeds: Sequence[int] | None = None
    checkpoint_freq: int | None = None
    time_limit: float | None = None
    cpu_budget: float | None = None
    progress_bar: bool = True
    verbose: int = 1
    command: Sequence[str] | None = None
    bc_from: Sequence[str] | None = None
    bc_epochs: int = DEFAULT_BC_EPOCHS
    bc_dagger: int = 0
    datasets_dir: str | Path | None = None


@dataclass
class RunPlan:
    """A validated run: every setting resolved (from the options, the config file, or the
    stored run on ``resume``), before any env or model is built."""

    algo: str
    env_id: str
    seed: int
    n_envs: int
    env_kwargs: dict[str, Any]
    hyperparameters: dict[str, Any]
    config: dict[str, str]
    timesteps: int
    out: Path
    options: TrainOptions
    eval_seeds: list[int]
    stored: dict[str, Any] = field(default_factory=dict)
    checkpoints: list[tuple[int, Path]] = field(default_factory=list)

    @property
    def checkpoint_dir(self) -> Path:
        return self.out / "checkpoints"


@dataclass
class BuiltModel:
    """The model of a run (new, or loaded from a checkpoint), its evaluator and the notes
    made on the way (checkpoints that did not load, statistics started afresh)."""

    model: Any
    evaluator: BaselineEvalCallback
    env_seed: int
    notes: list[str]
    behaviour_cloning: dict[str, Any] | None = None


@dataclass
class TrainResult:
    """What :func:`train` returns: the trained model, the metadata written, the run folder."""

    model: Any
    metadata: dict[str, Any]
    out: Path


def _write_metadata(out: Path, metadata: Mapping[str, Any]) -> None:
    write_atomic(out / "metadata.json", json.dumps(json_ready(metadata), indent=1).encode())


def _latest_checkpoints(folder: Path) -> list[tuple[int, Path]]:
    found = []
    for path in folder.glob("model_*_steps.zip"):
        match = _CHECKPOINT.match(path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found, reverse=True)


def _check_seeds(seed: int, n_envs: int, eval_seeds: Sequence[int]) -> None:
    rows = set(range(seed, seed + n_envs))
    held_out = set(HELD_OUT_SEEDS)
    span = f"{HELD_OUT_SEEDS[0]}..{HELD_OUT_SEEDS[-1]}"
    if rows & held_out:
        raise UsageError(
            f"--seed {seed} with --n-envs {n_envs} seeds training rows {seed}..{seed + n_envs - 1}"
            f", which include the held-out evaluation seeds {span} (HELD_OUT_SEEDS, with the "
            "benchmark's EVALUATION_SEEDS)"
        )
    if set(eval_seeds) & held_out:
        raise UsageError(
            f"--eval-seeds {list(eval_seeds)}: include the held-out evaluation seeds {span} "
            "(HELD_OUT_SEEDS, with the benchmark's EVALUATION_SEEDS), which training never uses"
        )
    if rows & set(eval_seeds):
        raise UsageError(
            f"--seed {seed} with --n-envs {n_envs} seeds training rows {seed}..{seed + n_envs - 1}"
            f", which include the evaluation seeds {list(eval_seeds)}"
        )


def _resume_seed(seed: int, steps: int, n_envs: int, avoid: set[int]) -> int:
    """A fresh seed for a resumed session's env rows (not replaying the first session's
    episodes), derived from the run's seed and step count, clear of ``avoid``."""
    value = int(np.random.SeedSequence([seed, steps]).generate_state(1)[0])
    while set(range(value, value + n_envs)) & avoid:
        value += n_envs
    return value


def _same(name: str, given: Any, stored: Any) -> Any:
    if given is not None and stored is not None and given != stored:
        raise UsageError(
            f"--resume: {name} = {given!r} differs from the run's {stored!r} (its metadata.json);"
            f" omit {name} or start a new --out"
        )
    return stored if given is None else given


def check_out_writable(out: Path) -> None:
    """Refuse a run folder that is a file or cannot be written, before any work.

    Raises
    ------
    UsageError
        Naming ``--out``, the path and the reason.
    """
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r}: is a file, expected a folder for the run")
    existing = out
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise UsageError(f"--out {str(out)!r}: {str(existing)!r} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise UsageError(f"--out {str(out)!r}: {str(existing)!r} is not writable")


def _stored_run(options: TrainOptions) -> tuple[Path | None, dict[str, Any]]:
    """The run folder and its metadata.json on ``resume`` (``{}`` otherwise)."""
    if not options.resume:
        return (Path(options.out) if options.out is not None else None), {}
    if options.out is None and None in (options.algo, options.env_id, options.seed):
        raise UsageError("--resume: give the run's --out (or --algo, --env and --seed)")
    out = (
        Path(options.out)
        if options.out is not None
        else Path("runs") / f"{options.algo}_{options.env_id}_{options.seed}"
    )
    meta_path = out / "metadata.json"
    if not meta_path.is_file():
        raise UsageError(f"--resume: {str(meta_path)!r} not found; nothing to resume")
    try:
        stored = json.loads(meta_path.read_text())
    except (OSError, ValueError) as error:
        raise UsageError(f"--resume: {str(meta_path)!r} does not read as JSON ({error})") from None
    if options.hyperparams:
        raise UsageError(
            f"--resume with --hyperparams {dict(options.hyperparams)}: a resumed run keeps the "
            "hyperparameters it was started with"
        )
    return out, stored


def _resolved_identity(options: TrainOptions, stored: Mapping[str, Any]) -> dict[str, Any]:
    """algo, env id, seed, rows, env arguments, evaluation seeds and target steps: the
    options', or on resume the stored run's (an option that differs is an error)."""
    given = {
        "algo": options.algo,
        "env_id": options.env_id,
        "seed": options.seed,
        "n_envs": options.n_envs,
        "env_kwargs": dict(options.env_kwargs or {}),
        "eval_seeds": list(options.eval_seeds) if options.eval_seeds else None,
        "timesteps": options.timesteps,
    }
    if not stored:
        return given
    flags = {"algo": "--algo", "env_id": "--env", "seed": "--seed", "n_envs": "--n-envs",
             "eval_seeds": "--eval-seeds"}  # fmt: skip
    for key, flag in flags.items():
        given[key] = _same(flag, given[key], stored[key])
    if given["env_kwargs"]:
        _same("--env-kwargs", jsonable_env_kwargs(given["env_kwargs"]), stored["env_kwargs"])
    given["env_kwargs"] = stored["env_kwargs"]
    if given["timesteps"] is None:
        given["timesteps"] = stored["timesteps_requested"]
    return given


def _checked_algo_and_env(algo: Any, env_id: Any) -> tuple[str, str]:
    from heave_gym.sb3 import ALGORITHMS, algorithm_class, env_spec

    if algo is None:
        raise UsageError(f"--algo: required, one of {list(ALGORITHMS)}")
    if env_id is None:
        raise UsageError("--env: required, a heave_gym env id (e.g. HeaveCrane-ScenarioA-v0)")
    if str(algo).lower() not in ALGORITHMS:
        raise UsageError(f"--algo {algo!r}: unknown algorithm; expected one of {list(ALGORITHMS)}")
    try:
        algorithm_class(str(algo).lower())
        spec = env_spec(str(env_id))
    except ValueError as error:
        raise UsageError(str(error).replace("env_id = ", "--env ")) from None
    return str(algo).lower(), spec.id


def _resolved_frequencies(options: TrainOptions, stored: Mapping[str, Any]) -> TrainOptions:
    """``options`` with ``eval_freq`` and ``checkpoint_freq`` given: the ones asked for, else
    on resume the stored run's (a resumed run keeps its learning curve's and checkpoints'
    spacing unless told otherwise), else :data:`DEFAULT_EVAL_FREQ` and
    :data:`DEFAULT_CHECKPOINT_FREQ`."""
    resolved = {}
    for key, default in (("eval_freq", DEFAULT_EVAL_FREQ),
                         ("checkpoint_freq", DEFAULT_CHECKPOINT_FREQ)):  # fmt: skip
        value = getattr(options, key)
        resolved[key] = int(stored.get(key, default) if value is None else value)
    return replace(options, **resolved)


def _check_frequencies(options: TrainOptions) -> None:
    for name, value in (
        ("--eval-freq", options.eval_freq),
        ("--checkpoint-freq", options.checkpoint_freq),
    ):
        if value < 0:
            raise UsageError(f"{name} {value}: expected a number of env steps >= 0")
    if options.time_limit is not None and not options.time_limit > 0:
        raise UsageError(
            f"--time-limit {options.time_limit}: expected a positive number of seconds"
        )
    if options.cpu_budget is not None and not options.cpu_budget > 0:
        raise UsageError(
            f"--cpu-budget {options.cpu_budget}: expected a positive number of CPU seconds"
        )


def plan_run(options: TrainOptions) -> RunPlan:
    """Step 1: resolve and validate every setting of the run (no env, no model, no file
    written).

    Raises
    ------
    UsageError
        For bad input: an unknown algorithm or env id, a bad hyperparameter or number, seeds
        that overlap the benchmark's, an ``--out`` that holds a run already, is a file or is
        not writable, or a ``--resume`` without a run or checkpoint.
    """
    if options.bc_from and options.resume:
        raise UsageError(
            "--bc-from with --resume: behaviour cloning starts a new run; a resumed run "
            "continues from its checkpoint's weights"
        )
    if options.bc_from is not None and not options.bc_from:
        raise UsageError("--bc-from: expected at least one dataset id or folder")
    out, stored = _stored_run(options)
    options = _resolved_frequencies(options, stored)
    given = _resolved_identity(options, stored)
    algo, env_id = _checked_algo_and_env(given["algo"], given["env_id"])
    seed = 0 if given["seed"] is None else int(given["seed"])
    eval_seeds = [int(s) for s in (given["eval_seeds"] or TRAIN_EVAL_SEEDS)]
    try:
        env_kwargs = restore_env_kwargs(given["env_kwargs"])
    except (TypeError, ValueError) as error:
        raise UsageError(f"--env-kwargs {given['env_kwargs']}: {error}") from None
    if stored:
        hyperparameters = dict(stored["hyperparameters"])
        config = stored.get("config")
        config = config if isinstance(config, dict) else {"name": str(config)}
    else:
        hyperparameters = load_hyperparameters(
            algo, env_id, options.config, options.hyperparams, residual=is_residual(env_kwargs)
        )
        config = config_identity(options.config, algo)
    n_envs = int(
        given["n_envs"] if given["n_envs"] is not None else hyperparameters.get("n_envs", 1)
    )
    timesteps = given["timesteps"]
    timesteps = int(timesteps if timesteps is not None else hyperparameters.get("n_timesteps", 0))
    hyperparameters["n_envs"] = n_envs  # the values in force, as recorded in the metadata
    hyperparameters["n_timesteps"] = timesteps
    if n_envs < 1:
        raise UsageError(f"--n-envs {n_envs}: expected a positive number of rows")
    if timesteps < 1:
        raise UsageError(f"--timesteps {timesteps}: expected a positive number of env steps")
    _check_frequencies(options)
    _check_seeds(seed, n_envs, eval_seeds)
    out = out if out is not None else Path("runs") / f"{algo}_{env_id}_{seed}"
    check_out_writable(out)
    if not options.resume and (out / "metadata.json").exists():
        raise UsageError(
            f"--out {str(out)!r} holds a run already; pass --resume to continue it or choose "
            "another --out"
        )
    plan = RunPlan(algo, env_id, seed, n_envs, env_kwargs, hyperparameters, config, timesteps,
                   out, options, eval_seeds, stored)  # fmt: skip
    if options.resume:
        plan.checkpoints = _latest_checkpoints(plan.checkpoint_dir)
        if not plan.checkpoints:
            raise UsageError(f"--resume: no checkpoint in {str(plan.checkpoint_dir)!r}")
    return plan


def _training_env(plan: RunPlan, base_env: Any, steps: int | None, notes: list[str]) -> Any:
    """The training env: ``base_env``, under VecNormalize (its statistics of checkpoint
    ``steps`` on resume) if the config normalises rewards."""
    normalize = reward_normalization(plan.hyperparameters)
    if normalize is None:
        return base_env
    from stable_baselines3.common.vec_env import VecNormalize

    if steps is not None:
        stats = plan.checkpoint_dir / f"model_vecnormalize_{steps}_steps.pkl"
        if stats.is_file():
            wrapped = VecNormalize.load(str(stats), base_env)
            wrapped.training = True
            return wrapped
        notes.append(f"no VecNormalize statistics for step {steps}: starting them afresh")
    return VecNormalize(base_env, **normalize)


def _resumed_model(plan: RunPlan, base_env: Any, env_seed: int, notes: list[str]) -> Any:
    """The latest checkpoint that loads (a checkpoint cut short by a kill is skipped), with
    its replay buffer."""
    cls = _algorithm_class(plan)
    verbose = plan.options.verbose
    for steps, path in plan.checkpoints:
        venv = _training_env(plan, base_env, steps, notes)
        try:
            model = cls.load(str(path), env=venv, device="cpu",
                             tensorboard_log=str(plan.out / "tb"), verbose=verbose)  # fmt: skip
        except Exception as error:  # a checkpoint cut short by a kill: use the one before
            notes.append(f"checkpoint {path.name} does not load ({type(error).__name__})")
            continue
        buffer = plan.checkpoint_dir / f"model_replay_buffer_{steps}_steps.pkl"
        if plan.algo in OFF_POLICY:
            if buffer.is_file():
                load_replay_buffer(model, buffer)
            else:
                notes.append(f"no replay buffer for {path.name}: resumed with an empty one")
        model.set_random_seed(env_seed)
        return model
    raise UsageError(f"--resume: no checkpoint in {str(plan.checkpoint_dir)!r} loads ({notes})")


def _algorithm_class(plan: RunPlan) -> type[Any]:
    """The algorithm's SB3 class; :class:`~heave_gym.rl.residual.ResidualSAC` (critic burn-in)
    for a residual run whose hyperparameters set ``actor_burn_in``."""
    from heave_gym.sb3 import algorithm_class

    if plan.algo == "sac" and residual_settings(plan.hyperparameters)[1] > 0:
        from heave_gym.rl.residual import ResidualSAC

        return ResidualSAC
    return algorithm_class(plan.algo)


def _new_model(plan: RunPlan, base_env: Any, notes: list[str]) -> Any:
    cls = _algorithm_class(plan)
    venv = _training_env(plan, base_env, None, notes)
    zero_init, burn_in = residual_settings(plan.hyperparameters)
    try:
        kwargs = algorithm_kwargs(plan.algo, plan.hyperparameters, venv.action_space.shape[0])
        if burn_in > 0:
            kwargs["actor_burn_in"] = burn_in
        model = cls(
            plan.hyperparameters["policy"],
            venv,
            seed=plan.seed,
            tensorboard_log=str(plan.out / "tb"),
            verbose=plan.options.verbose,
            device="cpu",
            **kwargs,
        )
        if zero_init:  # the residual's untrained action is exactly 0 (heave_gym.rl.residual)
            from heave_gym.rl.residual import zero_residual_output

            zero_residual_output(model)
        return model
    except (TypeError, ValueError, AssertionError) as error:
        raise UsageError(
            f"{cls.__name__} does not accept the hyperparameters: {error} (resolved from "
            f"{plan.config['name']}, --hyperparams {dict(plan.options.hyperparams or {})})"
        ) from None


def _warmup_note(plan: RunPlan) -> list[str]:
    """Why an off-policy run may not collect with its cloned policy at first: SB3 samples
    uniform random actions for ``learning_starts`` steps unless gSDE is used at warm-up."""
    hyper = plan.hyperparameters
    if plan.algo not in OFF_POLICY or int(hyper.get("learning_starts", 100)) <= 0:
        return []
    if hyper.get("use_sde") and hyper.get("use_sde_at_warmup"):
        return []
    return [
        f"the first learning_starts = {hyper.get('learning_starts', 100)} steps collect with "
        "uniform random actions, not the cloned policy: pass --hyperparams "
        "use_sde_at_warmup=true (with use_sde) or learning_starts=0 to collect with it"
    ]


def build_model(plan: RunPlan) -> BuiltModel:
    """Step 2: the training env, the evaluator and the model (new, or the latest checkpoint
    that loads on resume)."""
    from heave_gym.sb3 import make_vec_env

    done_before = plan.checkpoints[0][0] if plan.checkpoints else 0
    avoid = set(HELD_OUT_SEEDS) | set(plan.eval_seeds)
    resume = plan.options.resume
    env_seed = _resume_seed(plan.seed, done_before, plan.n_envs, avoid) if resume else plan.seed
    try:
        base_env = make_vec_env(
            plan.env_id, plan.n_envs, seed=env_seed, infos="lean", **plan.env_kwargs
        )
        evaluator = BaselineEvalCallback(
            plan.env_id,
            plan.env_kwargs,
            plan.eval_seeds,
            plan.options.eval_freq,
            plan.out,
            history=_read_history(plan.out) if resume else None,
            verbose=plan.options.verbose,
        )
    except (TypeError, ValueError) as error:
        raise UsageError(f"--env-kwargs {plan.env_kwargs}: {error}") from None
    notes: list[str] = []
    cloned = None
    if resume:
        model = _resumed_model(plan, base_env, env_seed, notes)
        evaluator.continue_from(model.num_timesteps)
    else:
        model = _new_model(plan, base_env, notes)
        if plan.options.bc_from:
            cloned = clone_from_datasets(
                model,
                list(plan.options.bc_from),
                plan.options.datasets_dir,
                epochs=plan.options.bc_epochs,
                seed=plan.seed,
                dagger_iterations=plan.options.bc_dagger,
                env_id=plan.env_id,
                env_kwargs=plan.env_kwargs,
            )
            notes.append(
                f"behaviour-cloned from {list(plan.options.bc_from)}: {cloned['pairs_train']} "
                f"pairs, {cloned['epochs']} epochs, {cloned['fit_cpu_s']:.1f} CPU s; held-out "
                f"action RMS error {cloned['holdout_rmse']:.4f}; {len(cloned['dagger'])} "
                "DAgger iterations"
            )
            notes.extend(_warmup_note(plan))
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    return BuiltModel(model, evaluator, env_seed, notes, cloned)


class RunRecord:
    """Step 3: the run's ``metadata.json``, rewritten atomically at the start, at each
    checkpoint and at the end, with this session's timing."""

    def __init__(self, plan: RunPlan, built: BuiltModel, started: float) -> None:
        self.plan = plan
        self.model = built.model
        self.started = started
        self.learn_start = time.time()
        self.learn_end: float | None = None
        stored = plan.stored
        self.session: dict[str, Any] = {
            "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
            "command": list(plan.options.command) if plan.options.command is not None else None,
            "timesteps_from": int(self.model.num_timesteps),
            "env_seed": built.env_seed,
            "notes": built.notes,
            "process": os.getpid(),
            "git": git_state(),
        }
        self.session["env_identity"] = env_identity(plan.env_id, plan.env_kwargs)
        self.wall_before = float(stored.get("wall_time", 0.0))
        # CPU seconds spent inside learn(), over every session: what --cpu-budget counts
        self.learning_cpu_before = float(stored.get("learning_cpu_time", 0.0))
        self.learning_cpu: Callable[[], float] = lambda: self.learning_cpu_before
        git = self.session["git"]
        self.metadata: dict[str, Any] = {
            "algo": plan.algo,
            "env_id": plan.env_id,
            "env_kwargs": jsonable_env_kwargs(plan.env_kwargs),
            "env_identity": _run_identity(stored, self.session["env_identity"]),
            "seed": plan.seed,
            "n_envs": plan.n_envs,
            "config": plan.config,
            "hyperparameters": plan.hyperparameters,
            "timesteps_requested": plan.timesteps,
            "timesteps_done": int(self.model.num_timesteps),
            "eval_seeds": plan.eval_seeds,
            "eval_freq": plan.options.eval_freq,
            "checkpoint_freq": plan.options.checkpoint_freq,
            "status": "running",
            "command": self.session["command"] or stored.get("command"),
            "git_commit": str(git["commit"]) + ("-dirty" if git.get("dirty") else ""),
            "git_diff_sha256": git.get("diff_sha256"),
            "versions": package_versions(),
            "cpu_count": os.cpu_count(),
            "torch_threads": _torch_threads(),
            "wall_time": self.wall_before,
            "learning_cpu_time": self.learning_cpu_before,
            "sessions": [*stored.get("sessions", []), self.session],
            "final_evaluation": stored.get("final_evaluation"),
            "best_evaluation": stored.get("best_evaluation"),
            "behaviour_cloning": built.behaviour_cloning or stored.get("behaviour_cloning"),
        }

    def refresh(self, status: str | None = None) -> None:
        """Update the step count, timing and status, and rewrite ``metadata.json``."""
        now = time.time()
        steps = int(self.model.num_timesteps)
        self.metadata["timesteps_done"] = steps
        self.metadata["wall_time"] = self.wall_before + (now - self.started)
        self.metadata["learning_cpu_time"] = self.learning_cpu()
        self.session["timesteps_to"] = steps
        self.session["wall_time"] = now - self.started
        learning = (self.learn_end or now) - self.learn_start
        self.session["learn_time"] = learning
        self.session["throughput_steps_per_s"] = (steps - self.session["timesteps_from"]) / max(
            learning, 1e-9
        )
        replay = getattr(self.model, "replay_buffer", None)
        if replay is not None:
            self.metadata["replay_buffer_transitions"] = int(replay.size() * replay.n_envs)
        if status is not None:
            self.metadata["status"] = status
        self.plan.out.mkdir(parents=True, exist_ok=True)
        write_atomic(
            self.plan.out / "metadata.json",
            json.dumps(json_ready(self.metadata), indent=1).encode(),
        )


def _run_identity(stored: Mapping[str, Any], identity: dict[str, str]) -> dict[str, str] | None:
    """The run's ``env_identity``: this session's, or None when a resumed run's earlier
    sessions trained on another env or recorded none (the agent then counts as stale)."""
    earlier = [session.get("env_identity") for session in stored.get("sessions", [])]
    if any(previous != identity for previous in earlier):
        print(
            "note: earlier sessions of this run trained on another env (or recorded no "
            "env_identity); the run records none, so it counts as stale",
            file=sys.stderr,
        )
        return None
    return identity


def learn(plan: RunPlan, built: BuiltModel, record: RunRecord) -> str:
    """Step 4: train up to the target step count with checkpoints, evaluations, the time
    limit and progress; the status reached. A Ctrl-C saves a checkpoint and re-raises."""
    model, options = built.model, plan.options
    checkpoint_steps = options.checkpoint_freq // plan.n_envs if options.checkpoint_freq else 0
    checkpoint = AtomicCheckpoint(
        max(checkpoint_steps, 1) if options.checkpoint_freq else 2**62,
        plan.checkpoint_dir,
        record.refresh,
    )
    callbacks: list[BaseCallback] = [checkpoint, built.evaluator]
    limit = WallTimeLimit(options.time_limit) if options.time_limit is not None else None
    if limit is not None:
        callbacks.append(limit)
    budget = (
        CpuTimeBudget(options.cpu_budget, record.learning_cpu_before)
        if (options.cpu_budget is not None)
        else CpuTimeBudget(math.inf, record.learning_cpu_before)
    )  # counts without stopping
    callbacks.append(budget)
    record.learning_cpu = lambda: budget.spent
    built.evaluator.cpu_clock = lambda: budget.spent  # one clock for the budget and the curves
    if options.progress_bar:
        callbacks.append(ProgressCallback(plan.timesteps, int(model.num_timesteps)))
    remaining = plan.timesteps - int(model.num_timesteps)
    checkpoint.model = model  # learn() sets it too; a Ctrl-C before that still saves
    record.learn_start = time.time()
    try:
        if remaining > 0 and not budget.reached:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                progress_bar=False,  # ProgressCallback: a bar on a terminal, lines in a log
                reset_num_timesteps=not options.resume,
                tb_log_name=plan.algo.upper(),
            )
        elif budget.reached:
            print(f"{plan.out}: the CPU budget of {options.cpu_budget:g} s is spent already")
        else:
            print(f"{plan.out}: {model.num_timesteps} of {plan.timesteps} steps done already")
    except KeyboardInterrupt:
        record.learn_end = time.time()
        checkpoint.save()
        record.refresh("interrupted")
        raise
    record.learn_end = time.time()
    if remaining > 0:
        checkpoint.save()
    if budget.reached and options.cpu_budget is not None:
        return "stopped_by_cpu_budget"
    return "stopped_by_time_limit" if limit is not None and limit.reached else "finished"


def finish(plan: RunPlan, built: BuiltModel, record: RunRecord, status: str) -> TrainResult:
    """Step 5: save the final model, evaluate it next to the baseline, record the result."""
    model = built.model
    save_atomic(model.save, plan.out / "model.zip")
    final = built.evaluator.last_result
    if final is None or final["timesteps"] != model.num_timesteps:
        final = built.evaluator.evaluate(model)
    record.metadata["final_evaluation"] = {
        key: final[key] for key in ("timesteps", "seeds", "agent", "analytic")
    }
    best = built.evaluator.best
    kept = ("timesteps", "learning_cpu_time", "seeds", "agent", "analytic")
    record.metadata["best_evaluation"] = (
        None if best is None else {"file": BEST_MODEL, **{key: best[key] for key in kept}}
    )
    record.refresh(status)
    if plan.options.verbose >= 1:
        print(
            f"{plan.out}: {model.num_timesteps} steps ({status}), "
            f"{record.session['throughput_steps_per_s']:.0f} steps/s this session; "
            f"model {plan.out / 'model.zip'}"
        )
    return TrainResult(model, record.metadata, plan.out)


def train(algo: str | None = None, env_id: str | None = None, **options: Any) -> TrainResult:
    """Train (or, with ``resume=True``, continue) an agent; see the module docstring.

    ``options`` are the fields of :class:`TrainOptions`: ``timesteps`` (total env steps of
    the run, resumed sessions included; default the config's ``n_timesteps``), ``seed`` (row
    i of the training env is seeded ``seed + i``; default 0), ``n_envs``, ``env_kwargs``
    (arguments of :class:`heave_gym.envs.HeaveCraneEnv`), ``config`` (hyperparameter YAML,
    default the package's ``configs/agents/<algo>.yaml``), ``hyperparams`` (overrides),
    ``out`` (default ``runs/<algo>_<env_id>_<seed>``), ``resume``, ``eval_freq`` and
    ``checkpoint_freq`` (env steps; 0: only at the end; default 25 000 and 50 000, a resumed
    run's own on resume), ``eval_seeds`` (default 500–504),
    ``time_limit`` (s of training in this session), ``cpu_budget`` (CPU s of learning over
    every session of the run), ``progress_bar``, ``verbose`` (SB3's) and
    ``command`` (recorded in the metadata).

    The run goes through named steps: :func:`plan_run`, :func:`build_model`,
    :class:`RunRecord`, :func:`learn`, :func:`finish`.

    Raises
    ------
    UsageError
        For bad input (before any training step).
    TypeError
        For an option that is not a field of :class:`TrainOptions`.
    """
    started = time.time()
    plan = plan_run(TrainOptions(algo=algo, env_id=env_id, **options))
    built = build_model(plan)
    record = RunRecord(plan, built, started)
    record.refresh()
    status = learn(plan, built, record)
    return finish(plan, built, record, status)


def _torch_threads() -> int | None:
    try:
        import torch
    except ImportError:  # pragma: no cover
        return None
    return int(torch.get_num_threads())


def _read_history(out: Path) -> list[dict[str, Any]]:
    path = out / "evaluations.json"
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return []
    return data if isinstance(data, list) else []


# --- the command ----------------------------------------------------------------------------
def build_parser(prog: str = "heave-gym train") -> argparse.ArgumentParser:
    """The options of ``heave-gym train``; every list of choices comes from the registries
    (:data:`heave_gym.sb3.ALGORITHMS`, :data:`heave_gym.envs.ENV_IDS`), every help names its
    default."""
    from heave_gym.envs import ENV_IDS
    from heave_gym.sb3 import ALGORITHMS

    parser = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument(
        "--algo", default=None, help=f"algorithm, of {', '.join(ALGORITHMS)} (required)"
    )
    parser.add_argument(
        "--env", default=None, help=f"env id, of {', '.join(ENV_IDS.values())} (required)"
    )
    parser.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="total env steps of the run, resumed sessions included (default: the config's "
        "n_timesteps, the protocol's env-step cap, hours of training: bound the run with "
        "--cpu-budget)",
    )
    parser.add_argument(
        "--seed",
        type=int,
        default=None,
        help="seed; training row i is seeded seed + i (default: 0)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=None,
        metavar="SEED",
        help="train one run per seed, each in its own process (--out gets seed_<s>/ folders; "
        "default: one run, --seed)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=1,
        help="runs of --seeds at the same time (default: %(default)s)",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=EXECUTORS[0],
        help="where --seeds runs: local processes, or Ray tasks (extra distributed) "
        "(default: %(default)s)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster address for --executor ray (default: start a local Ray)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads of each run (default: %(default)s, so that parallel runs share the "
        "cores)",
    )
    parser.add_argument(
        "--n-envs",
        type=int,
        default=None,
        help="rows of the batched env (default: the config's n_envs)",
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env arguments, values read as YAML (e.g. action_mode=residual model=kinematic; "
        "default: none, the env's defaults)",
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        help="hyperparameter YAML (default: the package's configs/agents/<algo>.yaml)",
    )
    parser.add_argument(
        "--hyperparams",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="override hyperparameters, values read as YAML (e.g. learning_rate=1e-4; "
        "default: none)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="run folder (default: runs/<algo>_<env>_<seed>)"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the run in --out from its latest checkpoint (default: start a new run)",
    )
    parser.add_argument(
        "--eval-freq",
        type=int,
        default=None,
        help=f"env steps between evaluations, 0: only at the end (default: {DEFAULT_EVAL_FREQ}; "
        "a resumed run: its own)",
    )
    parser.add_argument(
        "--eval-seeds",
        nargs="+",
        type=int,
        default=None,
        metavar="SEED",
        help="evaluation seeds (default: TRAIN_EVAL_SEEDS, "
        f"{' '.join(str(seed) for seed in TRAIN_EVAL_SEEDS)})",
    )
    parser.add_argument(
        "--checkpoint-freq",
        type=int,
        default=None,
        help=f"env steps between checkpoints, 0: only at the end (default: "
        f"{DEFAULT_CHECKPOINT_FREQ}; a resumed run: its own)",
    )
    parser.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop this session after so many seconds of wall time; --resume continues "
        "(default: no limit)",
    )
    parser.add_argument(
        "--cpu-budget",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop the run once learning has used so many CPU seconds, over all its sessions "
        "(the protocol's budget, docs/protocol.md §2; default: no budget, --timesteps alone)",
    )
    parser.add_argument(
        "--bc-from",
        nargs="+",
        default=None,
        metavar="DATASET",
        help="start from a policy behaviour-cloned on these Minari datasets (ids under "
        "--datasets-dir, or dataset folders; heave-gym dataset writes them; extra datasets) "
        "(default: the algorithm's random initialisation)",
    )
    parser.add_argument(
        "--bc-epochs",
        type=int,
        default=DEFAULT_BC_EPOCHS,
        help="passes over the demonstrations of --bc-from (default: %(default)s)",
    )
    parser.add_argument(
        "--bc-dagger",
        type=int,
        default=0,
        metavar="ITERATIONS",
        help="DAgger iterations after cloning: roll the clone out, label its states with the "
        "datasets' teacher, refit (default: %(default)s, cloning alone)",
    )
    parser.add_argument(
        "--datasets-dir",
        type=Path,
        default=None,
        help="where --bc-from's dataset ids are (default: Minari's own folder, "
        "$MINARI_DATASETS_PATH or ~/.minari/datasets)",
    )
    parser.add_argument(
        "--no-progress-bar",
        action="store_true",
        help="no progress bar or progress lines (default: a bar on a terminal, a line every "
        "few seconds in a log; SB3's tables and the evaluations print above the bar)",
    )
    parser.add_argument(
        "--verbose",
        type=int,
        choices=(0, 1, 2),
        default=1,
        help="SB3 verbosity: 0 quiet, 1 log tables and evaluations, 2 debug (default: %(default)s)",
    )
    return parser


THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "NUMBA_NUM_THREADS")  # fmt: skip
"""Read by torch, BLAS and numba when a run's process imports them."""


def _seed_runs(args: argparse.Namespace, args_list: Sequence[str], prog: str) -> int:
    """``--seeds``: one ``heave-gym train`` process per seed, ``--jobs`` at a time, each with
    ``--threads`` threads set before it imports anything; the worst exit code."""
    import subprocess

    seeds = _checked_seeds(args)
    base = [
        *_without(args_list, ("--seeds", "--jobs", "--out", "--executor", "--address")),
        "--jobs",
        "1",
    ]
    environment = {**os.environ, **{name: str(args.threads) for name in THREAD_VARIABLES}}

    def seed_command(seed: int) -> list[str]:
        out = (Path(args.out) / f"seed_{seed}") if args.out is not None else None
        argv = [*base, "--seed", str(seed), *(["--out", str(out)] if out else [])]
        return [sys.executable, "-m", "heave_gym.cli", "train", *argv]

    if args.executor == "ray":
        codes = _ray_seed_runs(
            {seed: seed_command(seed) for seed in seeds}, environment, args.threads, args.address
        )
        return _report_seeds(prog, seeds, codes)
    pending = list(seeds)
    running: dict[int, subprocess.Popen[bytes]] = {}
    codes: dict[int, int] = {}
    try:
        while pending or running:
            while pending and len(running) < args.jobs:
                seed = pending.pop(0)
                running[seed] = subprocess.Popen(seed_command(seed), env=environment)
            for seed, process in list(running.items()):
                if process.poll() is not None:
                    codes[seed] = process.returncode
                    del running[seed]
            time.sleep(0.2)
    except KeyboardInterrupt:
        for process in running.values():
            process.wait()  # each run saves its checkpoint on the same Ctrl-C
        raise
    return _report_seeds(prog, seeds, codes)


def _report_seeds(prog: str, seeds: Sequence[int], codes: Mapping[int, int]) -> int:
    """Print which seeds failed (or that all finished); the worst exit code."""
    failed = {seed: code for seed, code in codes.items() if code != 0}
    print(f"{prog}: seeds {list(seeds)}: " + (f"failed {failed}" if failed else "all finished"),
          file=sys.stderr)  # fmt: skip
    return max(codes.values(), default=0)


def _run_command(command: Sequence[str], environment: Mapping[str, str], cwd: str) -> int:
    """Run one seed's ``heave-gym train`` process (a Ray task's body); its exit code."""
    import subprocess

    return subprocess.run(list(command), env=dict(environment), cwd=cwd, check=False).returncode


def _ray_seed_runs(
    commands: Mapping[int, list[str]],
    environment: Mapping[str, str],
    threads: int,
    address: str | None,
) -> dict[int, int]:
    """Each seed's command as a Ray task of ``threads`` CPUs on the cluster at ``address``
    (a local one when None); exit codes by seed. On a cluster every node needs heave_gym
    installed and ``--out`` on storage all nodes share (the runs write there)."""
    return dict(ray_command_runs(commands, environment, os.getcwd(), threads, address))


def ray_command_runs(
    commands: Mapping[Any, Sequence[str]],
    environment: Mapping[str, str],
    cwd: str,
    cpus: int,
    address: str | None,
) -> Iterator[tuple[Any, int]]:
    """Run each command (a ``heave-gym train`` or ``agents/train.py`` process) as a Ray task
    of ``cpus`` CPUs in ``cwd``, on the cluster at ``address`` (a local one when None), and
    yield ``(key, exit code)`` as each finishes, so that a caller can ship a run at once.
    Closing the generator early (or Ctrl-C) cancels the tasks that have not finished.

    Raises
    ------
    UsageError
        When Ray is not installed.
    """
    try:
        import ray
    except ImportError:
        raise UsageError(
            '--executor ray: Ray is not installed (pip install "heave_gym[distributed]")'
        ) from None
    if not ray.is_initialized():
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=True)
    task = ray.remote(num_cpus=cpus)(_run_command)
    keys = {task.remote(list(command), dict(environment), cwd): key
            for key, command in commands.items()}  # fmt: skip
    pending = list(keys)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield keys[ref], int(ray.get(ref))
    finally:
        for ref in pending:
            ray.cancel(ref)


def _checked_seeds(args: argparse.Namespace) -> list[int]:
    seeds = list(args.seeds)
    if args.seed is not None:
        raise UsageError("--seed and --seeds: give one of them")
    repeated = sorted({seed for seed in seeds if seeds.count(seed) > 1})
    if repeated:
        raise UsageError(f"--seeds {seeds}: {repeated} given more than once")
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: expected a positive number of processes")
    if args.algo is None or args.env is None:
        raise UsageError("--seeds: give --algo and --env (each seed is a run of its own)")
    return seeds


def _without(args_list: Sequence[str], options: Sequence[str]) -> list[str]:
    """``args_list`` without ``options`` and their values."""
    kept: list[str] = []
    skipping = False
    for item in args_list:
        if item in options or any(item.startswith(f"{o}=") for o in options):
            skipping = item in options
            continue
        if skipping and not item.startswith("--"):
            continue
        skipping = False
        kept.append(item)
    return kept


def main(
    argv: Sequence[str] | None = None,
    prog: str = "heave-gym train",
    command_prefix: Sequence[str] | None = None,
) -> int:
    """Entry point of ``heave-gym train``; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(args_list)
    command = [*(command_prefix or prog.split()), *args_list]
    try:
        if args.seeds is not None:
            return _seed_runs(args, args_list, prog)
        if args.threads < 1:
            raise UsageError(f"--threads {args.threads}: expected a positive number")
        import torch

        torch.set_num_threads(args.threads)
        train(
            args.algo,
            args.env,
            timesteps=args.timesteps,
            seed=args.seed,
            n_envs=args.n_envs,
            env_kwargs=parse_key_values(args.env_kwargs, "--env-kwargs"),
            config=args.config,
            hyperparams=parse_key_values(args.hyperparams, "--hyperparams"),
            out=args.out,
            resume=args.resume,
            eval_freq=args.eval_freq,
            eval_seeds=args.eval_seeds,
            checkpoint_freq=args.checkpoint_freq,
            time_limit=args.time_limit,
            cpu_budget=args.cpu_budget,
            progress_bar=not args.no_progress_bar,
            verbose=args.verbose,
            command=command,
            bc_from=args.bc_from,
            bc_epochs=args.bc_epochs,
            bc_dagger=args.bc_dagger,
            datasets_dir=args.datasets_dir,
        )
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            f"{prog}: interrupted (a run that had started training saved a checkpoint; "
            "continue it with --resume)",
            file=sys.stderr,
        )
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
