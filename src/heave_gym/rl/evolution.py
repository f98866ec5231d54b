"""Structured policies trained by CMA-ES on the batched env: ``heave-gym evolve``.

Each generation, CMA-ES (the reference implementation ``cma.purecma`` of the ``cma`` library,
extra ``es``) proposes ``popsize`` parameter vectors of a :class:`~heave_gym.controllers.
structured.StructuredPolicy` (a linear dynamic output-feedback controller: the observation and
low-pass filtered payload and error signals). All of them, and the distribution's mean, are
rolled out in **one** ``gym.make_vec(..., vectorization_mode="vector_entry_point")`` batch:
row ``r · S + s`` runs candidate r on training seed s, ``S = --seeds-per-candidate`` seeds per
candidate, the same S seeds (and, on the randomized split, the same S drawn rigs) for every
candidate of a generation. A candidate's fitness is its mean episode return (the env's reward,
docs/protocol.md §3) over its S episodes.

Training seeds are drawn per generation from ``numpy.random.default_rng([seed, 0, generation])``
in [2000, 2³¹), clear of the held-out evaluation seeds 1000–1019 and the training evaluation
seeds 500–504.

Why not sb3-contrib's ARS: its update evaluates one candidate at a time, loading the
candidate's weights into the single policy and running ``evaluate_policy`` on the whole vector
env (or one env per worker process with ``async_eval``), so the rows of one batch cannot hold
different candidates; here each row holds its own parameters (:func:`~heave_gym.controllers.
structured.ControllerState`).

The run folder (``--out``, default ``runs/cma_<env id>_<seed>``) holds, rewritten atomically
after every generation:

* ``policy.json``: the distribution's mean as a structured policy (plain JSON, no pickle) with
  its metadata; ``heave-gym evaluate`` and ``heave-gym benchmark`` take the file or the folder;
* ``state.json``: the CMA-ES state (mean, step size, paths, covariance and its
  eigendecomposition), its random generator, the counters and the learning curve, from which
  ``--resume`` continues bit for bit as an uninterrupted run would;
* ``metadata.json``: as ``heave-gym train`` writes it (algorithm, env id and arguments,
  ``env_identity``, seeds, env steps, CPU seconds, command, git commit, versions);
* ``progress.csv``: the learning curve, one row per generation (:data:`PROGRESS_COLUMNS`,
  named as SB3's ``progress.csv`` so ``heave-gym benchmark --training-logs`` draws it): the
  mean's return on that generation's training seeds against env steps, wall and CPU time.

``--cpu-budget SECONDS`` bounds the CPU time of the run over all its sessions (the initial fit
and the generations; a generation that would end past the budget is cut off and not counted);
``--time-limit`` bounds this session's wall time. Ctrl-C stops within a few env steps and
keeps the last finished generation.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.controllers.structured import (
    DEFAULT_CUTOFFS_HZ,
    DEFAULT_SIGNALS,
    POLICY_FILE,
    ControllerState,
    PolicyStructure,
    StructuredPolicy,
)
from heave_gym.evaluation import (
    HELD_OUT_SEEDS,
    TRAIN_EVAL_SEEDS,
    UsageError,
    builtin_factory,
    env_identity,
    git_state,
    json_ready,
    jsonable_env_kwargs,
    package_versions,
    restore_env_kwargs,
    write_atomic,
)
from heave_gym.evaluation.splits import split_env_kwargs
from heave_gym.rl.common import OneLineParser, parse_key_values

__all__ = [
    "ALGO",
    "INITS",
    "CMAState",
    "EvolutionOptions",
    "EvolutionResult",
    "build_parser",
    "evolve",
    "main",
    "teacher_data",
]

ALGO = "cma-es"
INITS = ("zero", "analytic", "lqr-kf")
"""Start points: the zero parameters (zero action; the baseline in ``action_mode=residual``),
or a least-squares fit of the policy to a built-in teacher's actions along its own episodes."""
STATE_FILE = "state.json"
PROGRESS_FILE = "progress.csv"
PROGRESS_COLUMNS = {
    "time/total_timesteps": "env_steps",
    "time/wall_time": "wall_time",
    "time/learning_cpu_time": "cpu_time",
    "rollout/ep_rew_mean": "mean_return",
    "cma/generation": "generation",
    "cma/best_return": "best_return",
    "cma/median_return": "median_return",
    "cma/sigma": "sigma",
}
"""``progress.csv``'s columns and the learning-curve entries (``state.json``'s ``history``)
they hold: env steps, wall and CPU seconds (s, over all sessions, the start's rollout
included) at the generation's end, the distribution mean's and the best and median
candidates' mean episode return on the generation's training seeds, the step size after it.
SB3's names where they mean the same (``rollout/ep_rew_mean``: a return on training
episodes, as SB3's is)."""
STATE_FORMAT = "heave_gym.cma_state"
SEED_LOW = 2000
"""Training seeds are drawn from [SEED_LOW, 2³¹): above every seed the protocol reserves."""
RIDGE = 1e-3
"""Ridge weight of the teacher fit, per sample (standardised features). Closed-loop data
make the regressors collinear (joints, tool point and error move together); on A nominal
(8 lqr-kf episodes of seed 0's start seeds; returns on seeds 3000 and 3001) the fit returned
16 212 / 16 015 at 1e-4, 21 577 / 22 303 at 1e-3 and 16 577 / 16 237 at 1e-2 (lqr-kf 23 390,
analytic 23 294)."""
SCALE_FLOOR = 0.01
"""Least feature scale (scaled observation units, where 1 is an entry's half range): a feature
nearly constant along the start's episodes (a reference, a pressure) would otherwise be
magnified so that a small weight on it moves the action far once a candidate's loop leaves
the start's path."""
_CHECK_EVERY = 25  # env steps between budget and time checks inside a generation


@dataclass(frozen=True)
class EvolutionOptions:
    """A CMA-ES run's settings (the command's options); see :func:`evolve`."""

    env_id: str | None = None
    env_kwargs: Mapping[str, Any] | None = None
    split: str | None = None
    seed: int | None = None
    popsize: int | None = None
    seeds_per_candidate: int = 4
    sigma: float = 0.05
    init: str = "zero"
    init_seeds: int = 8
    hidden: int = 0
    signals: Sequence[str] = DEFAULT_SIGNALS
    cutoffs_hz: Sequence[float] = DEFAULT_CUTOFFS_HZ
    generations: int | None = None
    cpu_budget: float | None = None
    time_limit: float | None = None
    out: str | Path | None = None
    resume: bool = False
    verbose: int = 1
    command: Sequence[str] | None = None


@dataclass
class EvolutionResult:
    """What :func:`evolve` returns: the final policy (the distribution's mean), the metadata
    written, the run folder and the status."""

    policy: StructuredPolicy
    metadata: dict[str, Any]
    out: Path
    status: str


class _StopRunError(Exception):
    """Raised inside a generation when the CPU budget or the time limit is reached."""

    def __init__(self, status: str) -> None:
        super().__init__(status)
        self.status = status


# --- CMA-ES with its state as plain data ------------------------------------------------------
def _purecma() -> Any:
    try:
        from cma import purecma
    except ImportError:
        raise UsageError('CMA-ES needs the es extra (pip install "heave_gym[es]")') from None
    return purecma


class CMAState:
    """``cma.purecma.CMAES`` (Hansen's reference CMA-ES) with its normal samples drawn from a
    NumPy generator, and its whole state as plain data (:meth:`as_data`, :meth:`from_data`), so
    that a run saved after any generation continues bit for bit. Minimises."""

    def __init__(self, x0: Sequence[float], sigma: float, popsize: int | None, seed: int) -> None:
        if not (sigma > 0 and math.isfinite(sigma)):
            raise UsageError(f"--sigma {sigma}: expected a positive step size")
        if popsize is not None and popsize < 2:
            raise UsageError(f"--popsize {popsize}: expected at least 2 candidates")
        self.rng = np.random.default_rng([int(seed), 1])
        self.es = _purecma().CMAES([float(v) for v in x0], float(sigma), popsize=popsize,
                                   randn=self._randn)  # fmt: skip

    def _randn(self, mean: float, std: float) -> float:
        return float(self.rng.normal(mean, std))

    @property
    def popsize(self) -> int:
        return int(self.es.params.lam)

    @property
    def mean(self) -> np.ndarray:
        return np.array(self.es.xmean, dtype=np.float64)

    @property
    def sigma(self) -> float:
        return float(self.es.sigma)

    @property
    def generation(self) -> int:
        return int(self.es.counteval // self.es.params.lam)

    def ask(self) -> np.ndarray:
        """(popsize, n) candidates."""
        return np.array(self.es.ask(), dtype=np.float64)

    def tell(self, candidates: np.ndarray, losses: np.ndarray) -> None:
        self.es.tell([[float(v) for v in row] for row in candidates],
                     [float(v) for v in losses])  # fmt: skip

    def as_data(self) -> dict[str, Any]:
        es, c = self.es, self.es.C
        return {
            "popsize": self.popsize,
            "xmean": list(es.xmean), "sigma": es.sigma, "pc": list(es.pc), "ps": list(es.ps),
            "C": [list(row) for row in c], "eigenbasis": [list(row) for row in c.eigenbasis],
            "eigenvalues": list(c.eigenvalues), "condition_number": c.condition_number,
            "invsqrt": [list(row) for row in c.invsqrt], "updated_eval": c.updated_eval,
            "counteval": es.counteval, "fitvals": list(es.fitvals),
            "best": {"x": es.best.x, "f": es.best.f, "evals": es.best.evals},
            "rng": self.rng.bit_generator.state,
        }  # fmt: skip

    @classmethod
    def from_data(cls, data: Mapping[str, Any]) -> CMAState:
        self = cls(data["xmean"], data["sigma"], int(data["popsize"]), 0)
        es, c = self.es, self.es.C
        es.pc, es.ps = list(data["pc"]), list(data["ps"])
        c[:] = [list(row) for row in data["C"]]
        c.eigenbasis = [list(row) for row in data["eigenbasis"]]
        c.eigenvalues = list(data["eigenvalues"])
        c.condition_number = data["condition_number"]
        c.invsqrt = [list(row) for row in data["invsqrt"]]
        c.updated_eval = data["updated_eval"]
        es.counteval = data["counteval"]
        es.fitvals = list(data["fitvals"])
        best = data["best"]
        es.best.x, es.best.f, es.best.evals = best["x"], best["f"], best["evals"]
        self.rng.bit_generator.state = data["rng"]
        return self


# --- rollouts on the batched env ---------------------------------------------------------------
def _make_batch(env_id: str, n: int, env_kwargs: Mapping[str, Any]) -> Any:
    import gymnasium as gym

    import heave_gym  # noqa: F401  (registers the env ids)

    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                        **dict(env_kwargs))  # fmt: skip


def _draw_seeds(key: Sequence[int], count: int) -> list[int]:
    seeds = [int(s) for s in np.random.default_rng(list(key)).integers(SEED_LOW, 2**31 - 1, count)]
    assert not set(seeds) & (set(HELD_OUT_SEEDS) | set(TRAIN_EVAL_SEEDS))
    return seeds


def training_seeds(seed: int, generation: int, count: int) -> list[int]:
    """The ``count`` training seeds of ``generation`` (module notes): drawn from
    ``numpy.random.default_rng([seed, 0, generation])`` in [``SEED_LOW``, 2³¹), never a seed
    the protocol reserves for evaluation."""
    return _draw_seeds([int(seed), 0, int(generation)], count)


def init_seeds(seed: int, count: int) -> list[int]:
    """The seeds of the start's rollout: ``default_rng([seed, 3])``, as :func:`training_seeds`."""
    return _draw_seeds([int(seed), 3], count)


def population_returns(
    venv: Any,
    structure: PolicyStructure,
    candidates: np.ndarray,
    seeds: Sequence[int],
    check: Callable[[], None] | None = None,
) -> tuple[np.ndarray, int]:
    """Episode returns ``(n_candidates, n_seeds)`` of each candidate on each seed, all in one
    batch of ``venv`` (``n_candidates · n_seeds`` rows, row ``r · S + s``), and the env steps
    taken (all rows). ``check`` is called every few steps (it raises to stop)."""
    n_candidates, n_seeds = candidates.shape[0], len(seeds)
    rows = n_candidates * n_seeds
    if venv.num_envs != rows:
        raise ValueError(f"venv of {venv.num_envs} rows: expected {rows}")
    parameters = structure.unflatten(np.repeat(candidates, n_seeds, axis=0))
    # row r * S + s: candidate r (np.repeat above), seed s (tiled here)
    observation, _ = venv.reset(seed=[int(s) for s in seeds] * n_candidates)
    state = ControllerState(structure, rows)
    total = np.zeros(rows)
    live = np.ones(rows, dtype=bool)
    steps = 0
    while live.any():
        action = state.act(observation, parameters)
        observation, reward, terminated, truncated, _ = venv.step(action)
        total += np.where(live, reward, 0.0)
        live &= ~(terminated | truncated)
        steps += 1
        if check is not None and steps % _CHECK_EVERY == 0:
            check()
    return total.reshape(n_candidates, n_seeds), steps * rows


def teacher_data(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    teacher: str,
    seeds: Sequence[int],
    structure: PolicyStructure,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Along the teacher's own episodes on ``seeds`` (one batch): the raw features (unit
    standardisation) ``(steps, n, n_features)``, its actions ``(steps, n, action_dim)``, which
    rows were still in their episode ``(steps, n)``, and the env steps taken. ``teacher`` is a
    built-in name; ``zero`` is the zero action."""
    venv = _make_batch(env_id, len(seeds), env_kwargs)
    try:
        policy = builtin_factory("none" if teacher == "zero" else teacher)(venv)
        observation, _ = venv.reset(seed=[int(s) for s in seeds])
        unit = PolicyStructure.for_layout(structure.observation_names, structure.action_dim,
                                          structure.control_period, structure.signals,
                                          structure.cutoffs_hz)  # fmt: skip
        state = ControllerState(unit, len(seeds))
        live = np.ones(len(seeds), dtype=bool)
        starts = np.ones(len(seeds), dtype=bool)
        features, actions, alive, steps = [], [], [], 0
        while live.any():
            features.append(state.features(observation))
            action, _ = policy.predict(observation, episode_start=starts)
            actions.append(np.asarray(action, dtype=np.float64))
            alive.append(live.copy())
            observation, _, terminated, truncated, _ = venv.step(action)
            live &= ~(terminated | truncated)
            starts = terminated | truncated
            steps += len(seeds)
    finally:
        venv.close()
    return np.stack(features), np.stack(actions), np.stack(alive), steps


def fit_start(
    structure: PolicyStructure,
    features: np.ndarray,
    actions: np.ndarray,
    alive: np.ndarray,
    fit: bool,
) -> tuple[PolicyStructure, np.ndarray]:
    """The structure standardised by the features' mean and standard deviation over the live
    steps (at least :data:`SCALE_FLOOR`), and the start parameters: zeros (the zero action),
    or with ``fit`` a ridge least-squares fit of the teacher's actions in equation-error form.

    The policy's a_k = W f_k + b + v_k with v_k = v_{k−1} + Δt (W_i f_k + b_i) gives, between
    two steps of an episode, a_k − a_{k−1} = W (f_k − f_{k−1}) + Δt (W_i f_k + b_i): linear in
    (W, W_i, b_i), fitted over every pair of live steps; b then matches the first actions.
    """
    live = features[alive]
    center = live.mean(axis=0)
    spread = live.std(axis=0)
    scale = np.maximum(spread, SCALE_FLOOR)
    structure = structure.with_standardisation(center, scale)
    x0 = np.zeros(structure.n_parameters)
    if not fit:
        return structure, x0
    if structure.hidden:
        raise ValueError("fit_start: fitting a teacher needs the linear policy (hidden = 0)")
    f = (features - center) / scale
    pair = alive[1:] & alive[:-1]
    dt = structure.control_period
    design = np.concatenate([(f[1:] - f[:-1])[pair], dt * f[1:][pair],
                             dt * np.ones((int(pair.sum()), 1))], axis=1)  # fmt: skip
    target = (actions[1:] - actions[:-1])[pair]
    gram = design.T @ design + RIDGE * len(design) * np.eye(design.shape[1])
    solution = np.linalg.solve(gram, design.T @ target)
    n = structure.n_features
    weights, integral_weights = solution[:n].T, solution[n : 2 * n].T
    integral_bias = solution[2 * n]
    first = f[0]  # v_0 = Δt (W_i f_0 + b_i), a_0 = W f_0 + b + v_0
    v0 = dt * (first @ integral_weights.T + integral_bias)
    bias = (actions[0] - first @ weights.T - v0).mean(axis=0)
    x0 = structure.flatten({"weights": weights, "bias": bias,
                            "integral_weights": integral_weights,
                            "integral_bias": integral_bias})  # fmt: skip
    return structure, x0


# --- the run -----------------------------------------------------------------------------------
@dataclass
class _Run:
    """A run's resolved settings and its mutable progress."""

    env_id: str
    env_kwargs: dict[str, Any]
    options: EvolutionOptions
    out: Path
    structure: PolicyStructure
    cma: CMAState
    env_steps: int = 0
    cpu_time: float = 0.0
    wall_time: float = 0.0
    history: list[dict[str, Any]] = field(default_factory=list)
    sessions: list[dict[str, Any]] = field(default_factory=list)
    start: dict[str, Any] = field(default_factory=dict)


def _resolve_env(options: EvolutionOptions) -> tuple[str, dict[str, Any]]:
    from heave_gym.envs import ENV_IDS

    if options.env_id is None:
        raise UsageError("--env: required, a heave_gym env id (e.g. HeaveCrane-ScenarioA-v0)")
    scenario = {env_id: name for name, env_id in ENV_IDS.items()}.get(options.env_id)
    if scenario is None:
        raise UsageError(f"--env {options.env_id!r}: expected one of {list(ENV_IDS.values())}")
    kwargs = dict(options.env_kwargs or {})
    if options.split is not None:
        try:
            kwargs = split_env_kwargs([options.split], scenario, kwargs)[options.split]
        except ValueError as error:
            raise UsageError(str(error).replace("--splits", "--split")) from None
    return options.env_id, kwargs


def _check_options(options: EvolutionOptions) -> None:
    if options.init not in INITS:
        raise UsageError(f"--init {options.init!r}: expected one of {list(INITS)}")
    for flag, value in (("--seeds-per-candidate", options.seeds_per_candidate),
                        ("--init-seeds", options.init_seeds)):  # fmt: skip
        if value < 1:
            raise UsageError(f"{flag} {value}: expected a positive number of seeds")
    if options.hidden < 0:
        raise UsageError(f"--hidden {options.hidden}: expected 0 (linear) or more units")
    if options.hidden and options.init != "zero":
        raise UsageError(
            f"--init {options.init} with --hidden {options.hidden}: fitting a teacher needs the "
            "linear policy (--hidden 0); the hidden policy starts with --init zero"
        )
    if options.generations is not None and options.generations < 1:
        raise UsageError(f"--generations {options.generations}: expected a positive number")
    for flag, value in (("--cpu-budget", options.cpu_budget),
                        ("--time-limit", options.time_limit)):  # fmt: skip
        if value is not None and not value > 0:
            raise UsageError(f"{flag} {value}: expected a positive number of seconds")
    if options.seed is not None and options.seed < 0:
        raise UsageError(f"--seed {options.seed}: expected a non-negative integer")


def _new_run(options: EvolutionOptions, out: Path) -> _Run:
    """Build the structure for the env's layout, the start point (a teacher fit or zeros, its
    features standardising the policy's) and the CMA-ES state."""
    env_id, kwargs = _resolve_env(options)
    probe = _env_checked(lambda: _make_batch(env_id, 1, kwargs), env_id, kwargs)
    task = probe.unwrapped.task
    try:
        structure = PolicyStructure.for_layout(task.layout.names, task.action_dim,
                                               task.control_period, tuple(options.signals),
                                               tuple(options.cutoffs_hz),
                                               options.hidden)  # fmt: skip
    except ValueError as error:
        raise UsageError(f"--signals/--cutoffs: {error}") from None
    finally:
        probe.close()
    seed = 0 if options.seed is None else options.seed
    start_seeds = init_seeds(seed, options.init_seeds)
    cpu_start = time.process_time()
    features, actions, alive, steps = _env_checked(
        lambda: teacher_data(env_id, kwargs, options.init, start_seeds, structure), env_id, kwargs
    )
    structure, x0 = fit_start(structure, features, actions, alive, fit=options.init != "zero")
    if options.hidden:  # the hidden layer starts random and small; the output layer at zero
        arrays = structure.unflatten(x0)
        rng = np.random.default_rng([seed, 2])
        arrays["hidden_weights"] = rng.normal(0.0, 1.0 / math.sqrt(structure.n_features),
                                              arrays["hidden_weights"].shape)  # fmt: skip
        x0 = structure.flatten(arrays)
    cma = CMAState(x0, options.sigma, options.popsize, seed)
    run = _Run(
        env_id, kwargs, EvolutionOptions(**{**options.__dict__, "seed": seed}), out, structure, cma
    )
    run.env_steps = steps
    run.cpu_time = time.process_time() - cpu_start
    run.start = {"init": options.init, "init_seeds": start_seeds, "parameters": x0.tolist(),
                 "env_steps": steps, "sigma0": options.sigma}  # fmt: skip
    return run


def _env_checked(function: Callable[[], Any], env_id: str, kwargs: Mapping[str, Any]) -> Any:
    try:
        return function()
    except UsageError:
        raise
    except (TypeError, ValueError) as error:
        raise UsageError(f"{env_id} with env_kwargs {dict(kwargs)}: {error}") from None


def _state_data(run: _Run) -> dict[str, Any]:
    o = run.options
    return {
        "format": STATE_FORMAT,
        "env_id": run.env_id,
        "env_kwargs": jsonable_env_kwargs(run.env_kwargs),
        "split": o.split,
        "seed": o.seed,
        "seeds_per_candidate": o.seeds_per_candidate,
        "structure": run.structure.as_data(),
        "cma": run.cma.as_data(),
        "env_steps": run.env_steps,
        "cpu_time": run.cpu_time,
        "wall_time": run.wall_time,
        "history": run.history,
        "sessions": run.sessions,
        "start": run.start,
    }


def _resumed_run(options: EvolutionOptions, out: Path) -> _Run:
    from heave_gym.controllers.structured import PolicyFileError, structure_from_data

    path = out / STATE_FILE
    try:
        data = json.loads(path.read_text())
    except OSError:
        raise UsageError(f"--resume: {str(path)!r} not found; nothing to resume") from None
    except ValueError as error:
        raise UsageError(f"--resume: {str(path)!r} is not JSON ({error})") from None
    if not isinstance(data, Mapping) or data.get("format") != STATE_FORMAT:
        raise UsageError(f"--resume: {str(path)!r}: field 'format': expected {STATE_FORMAT!r}")
    for flag, key, given in (("--env", "env_id", options.env_id), ("--split", "split",
                             options.split), ("--seed", "seed", options.seed)):  # fmt: skip
        if given is not None and given != data.get(key):
            raise UsageError(f"--resume: {flag} {given!r} differs from the run's "
                             f"{data.get(key)!r} ({STATE_FILE}); omit it")  # fmt: skip
    try:
        structure = structure_from_data(data["structure"], path)
        cma = CMAState.from_data(data["cma"])
        kwargs = restore_env_kwargs(data["env_kwargs"])
    except (KeyError, TypeError, ValueError, PolicyFileError) as error:
        raise UsageError(f"--resume: {str(path)!r} does not load ({error})") from None
    stored = EvolutionOptions(**{
        **options.__dict__, "env_id": data["env_id"], "split": data["split"],
        "seed": int(data["seed"]), "seeds_per_candidate": int(data["seeds_per_candidate"]),
    })  # fmt: skip
    run = _Run(data["env_id"], kwargs, stored, out, structure, cma)
    run.env_steps, run.cpu_time = int(data["env_steps"]), float(data["cpu_time"])
    run.wall_time = float(data["wall_time"])
    run.history, run.sessions = list(data["history"]), list(data["sessions"])
    run.start = dict(data["start"])
    return run


def _metadata(run: _Run, status: str, session: Mapping[str, Any]) -> dict[str, Any]:
    o, s = run.options, run.structure
    git = session["git"]
    identity = session["env_identity"]
    earlier = [entry.get("env_identity") for entry in run.sessions[:-1]]
    return {
        "algo": ALGO,
        "policy": "linear" if s.hidden == 0 else f"mlp({s.hidden})",
        "env_id": run.env_id,
        "env_kwargs": jsonable_env_kwargs(run.env_kwargs),
        "split": o.split,
        # None when an earlier session trained on another env: the policy then counts as stale
        "env_identity": identity if all(e == identity for e in earlier) else None,
        "seed": o.seed,
        "training_seeds": f"{o.seeds_per_candidate} per candidate and generation, "
        f"numpy.random.default_rng([{o.seed}, 0, generation]).integers({SEED_LOW}, 2**31 - 1)",
        "init": run.start.get("init"),
        "init_seeds": run.start.get("init_seeds"),
        "popsize": run.cma.popsize,
        "seeds_per_candidate": o.seeds_per_candidate,
        "sigma0": run.start.get("sigma0"),
        "structure": {
            "signals": list(s.signals),
            "cutoffs_hz": list(s.cutoffs_hz),
            "hidden": s.hidden,
            "n_features": s.n_features,
            "n_parameters": s.n_parameters,
        },
        "generations": run.cma.generation,
        "timesteps_done": run.env_steps,
        "learning_cpu_time": run.cpu_time,
        "wall_time": run.wall_time,
        "cpu_budget": o.cpu_budget,
        "status": status,
        "command": session.get("command"),
        "git_commit": str(git["commit"]) + ("-dirty" if git.get("dirty") else ""),
        "git_diff_sha256": git.get("diff_sha256"),
        "versions": {**package_versions(), "cma": _cma_version()},
        "cpu_count": os.cpu_count(),
        "last_generation": run.history[-1] if run.history else None,
        "sessions": run.sessions,
    }


def _cma_version() -> str | None:
    try:
        import cma
    except ImportError:  # pragma: no cover - the run needs it
        return None
    return str(cma.__version__)


def _progress_csv(history: Sequence[Mapping[str, Any]]) -> bytes:
    """``progress.csv`` of a learning curve (:data:`PROGRESS_COLUMNS`; empty where a row of
    an older run lacks an entry)."""
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(PROGRESS_COLUMNS)
    for row in history:
        writer.writerow([repr(row[key]) if isinstance(row.get(key), float) else row.get(key, "")
                         for key in PROGRESS_COLUMNS.values()])  # fmt: skip
    return buffer.getvalue().encode()


def _save(run: _Run, status: str, session: dict[str, Any]) -> StructuredPolicy:
    """policy.json (the mean), state.json (the commit point of a generation), metadata.json,
    progress.csv, each atomically."""
    metadata = json_ready(_metadata(run, status, session))
    policy = StructuredPolicy(run.structure, run.cma.mean, metadata)
    policy.save(run.out / POLICY_FILE)
    encoded = json.dumps(json_ready(_state_data(run)), allow_nan=False).encode()
    write_atomic(run.out / STATE_FILE, encoded)
    write_atomic(run.out / "metadata.json", json.dumps(metadata, indent=1).encode())
    write_atomic(run.out / PROGRESS_FILE, _progress_csv(run.history))
    return policy


def evolve(**options: Any) -> EvolutionResult:
    """Train (or, with ``resume=True``, continue) a structured policy by CMA-ES; see the module
    notes. ``options`` are the fields of :class:`EvolutionOptions`: ``env_id``,
    ``env_kwargs``, ``split`` (a name of configs/splits.yaml laid over ``env_kwargs``),
    ``seed``, ``popsize`` (default CMA-ES's 4 + ⌊3 ln n⌋), ``seeds_per_candidate``, ``sigma``
    (initial step size, in weights on standardised features), ``init`` (of :data:`INITS`),
    ``init_seeds`` (episodes of the start's rollout), ``hidden`` (0: linear), ``signals``,
    ``cutoffs_hz``, ``generations`` (in total), ``cpu_budget`` (CPU s over all sessions),
    ``time_limit`` (wall s of this session), ``out``, ``resume``, ``verbose``, ``command``.

    Raises
    ------
    UsageError
        For bad input, before any rollout.
    KeyboardInterrupt
        On Ctrl-C, after saving the last finished generation (status ``interrupted``).
    """
    opts = EvolutionOptions(**options)
    _check_options(opts)
    _purecma()  # the es extra, before any rollout
    default = Path("runs") / f"cma_{opts.env_id}_{0 if opts.seed is None else opts.seed}"
    out = Path(opts.out) if opts.out is not None else default
    if not opts.resume and (out / STATE_FILE).exists():
        raise UsageError(f"--out {str(out)!r} holds a run already; pass --resume or another --out")
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {str(out)!r}: is a file, expected a folder for the run")
    wall_start = time.time()
    run = _resumed_run(opts, out) if opts.resume else _new_run(opts, out)
    session = {
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(wall_start)),
        "command": list(opts.command) if opts.command is not None else None,
        "generation_from": run.cma.generation,
        "process": os.getpid(),
        "git": git_state(),
        "env_identity": env_identity(run.env_id, run.env_kwargs),
    }
    run.sessions.append(session)
    wall_before = run.wall_time
    status = _loop(run, opts, wall_start, wall_before, session)
    run.wall_time = wall_before + time.time() - wall_start
    policy = _save(run, status, session)
    if opts.verbose:
        print(f"{out}: {run.cma.generation} generations, {run.env_steps} env steps, "
              f"{run.cpu_time:.0f} CPU s ({status}); policy {out / POLICY_FILE}")  # fmt: skip
    return EvolutionResult(policy, dict(policy.metadata), out, status)


def _loop(
    run: _Run, opts: EvolutionOptions, wall_start: float, wall_before: float,
    session: dict[str, Any],
) -> str:  # fmt: skip
    """Generations until the budget, the time limit or the generation count; the status."""
    s = run.options.seeds_per_candidate
    rows = (run.cma.popsize + 1) * s  # the candidates and the mean
    venv = _env_checked(lambda: _make_batch(run.env_id, rows, run.env_kwargs), run.env_id,
                        run.env_kwargs)  # fmt: skip
    cpu_session = time.process_time()
    cpu_before = run.cpu_time
    budget = math.inf if opts.cpu_budget is None else opts.cpu_budget
    deadline = math.inf if opts.time_limit is None else wall_start + opts.time_limit

    def spent() -> float:
        return cpu_before + time.process_time() - cpu_session

    def check() -> None:
        if spent() >= budget:
            raise _StopRunError("stopped_by_cpu_budget")
        if time.time() >= deadline:
            raise _StopRunError("stopped_by_time_limit")

    status = "finished"
    try:
        _save(run, "running", session)
        while opts.generations is None or run.cma.generation < opts.generations:
            check()
            generation = run.cma.generation
            seeds = training_seeds(run.options.seed, generation, s)
            candidates = run.cma.ask()
            batch = np.vstack([candidates, run.cma.mean[None, :]])
            returns, steps = population_returns(venv, run.structure, batch, seeds, check)
            fitness = returns.mean(axis=1)
            run.cma.tell(candidates, -fitness[:-1])
            run.env_steps += steps
            run.cpu_time = spent()
            run.wall_time = wall_before + time.time() - wall_start
            run.history.append({
                "generation": generation, "env_steps": run.env_steps, "cpu_time": run.cpu_time,
                "mean_return": float(fitness[-1]), "best_return": float(fitness[:-1].max()),
                "median_return": float(np.median(fitness[:-1])), "sigma": run.cma.sigma,
                "wall_time": run.wall_time, "seeds": seeds,
            })  # fmt: skip
            _save(run, "running", session)
            if opts.verbose:
                print(f"generation {generation}: mean {fitness[-1]:.1f}, best "
                      f"{fitness[:-1].max():.1f}, sigma {run.cma.sigma:.4f}, "
                      f"{run.cpu_time:.0f} CPU s", flush=True)  # fmt: skip
    except _StopRunError as stop:
        status = stop.status  # the cut generation is not counted (its steps and CPU neither)
    except KeyboardInterrupt:
        run.wall_time = wall_before + time.time() - wall_start
        _save(run, "interrupted", session)
        raise
    finally:
        venv.close()
    return status


# --- the command -------------------------------------------------------------------------------
def build_parser(prog: str = "heave-gym evolve") -> argparse.ArgumentParser:
    """The options of ``heave-gym evolve``; every help names its default."""
    from heave_gym.envs import ENV_IDS
    from heave_gym.evaluation.splits import load_splits

    parser = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    add = parser.add_argument
    add("--env", default=None, help=f"env id, of {', '.join(ENV_IDS.values())} (required)")
    add("--split", default=None,
        help=f"train on an evaluation split's env, of {', '.join(load_splits())} "
        "(default: none, the env's own settings)")  # fmt: skip
    add(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env arguments, values read as YAML (e.g. action_mode=residual; default: none)",
    )
    add("--seed", type=int, default=None, help="seed of CMA-ES and of the training seeds "
        "(default: 0)")  # fmt: skip
    add(
        "--popsize",
        type=int,
        default=None,
        help="candidates per generation (default: CMA-ES's 4 + floor(3 ln n), n parameters)",
    )
    add("--seeds-per-candidate", type=int, default=EvolutionOptions.seeds_per_candidate,
        help="episodes per candidate and generation, on seeds shared by all candidates "
        "(default: %(default)s)")  # fmt: skip
    add(
        "--sigma",
        type=float,
        default=EvolutionOptions.sigma,
        help="initial step size, in weights on standardised features (default: %(default)s)",
    )
    add("--init", choices=INITS, default=EvolutionOptions.init,
        help="start point: zero parameters (the zero action; the baseline in "
        "action_mode=residual) or a least-squares fit of a built-in's actions "
        "(default: %(default)s)")  # fmt: skip
    add(
        "--init-seeds",
        type=int,
        default=EvolutionOptions.init_seeds,
        help="episodes of the start's rollout (default: %(default)s)",
    )
    add(
        "--hidden",
        type=int,
        default=0,
        help="hidden tanh units, 0 for the linear policy (default: %(default)s)",
    )
    add("--signals", nargs="+", default=list(DEFAULT_SIGNALS), metavar="NAME",
        help="observation entries low-pass filtered into features (default: "
        f"{' '.join(DEFAULT_SIGNALS)})")  # fmt: skip
    add("--cutoffs", nargs="+", type=float, default=list(DEFAULT_CUTOFFS_HZ), metavar="HZ",
        help="the filters' cut-off frequencies, Hz (default: "
        f"{' '.join(f'{c:g}' for c in DEFAULT_CUTOFFS_HZ)})")  # fmt: skip
    add(
        "--generations",
        type=int,
        default=None,
        help="stop after so many generations in total (default: no limit)",
    )
    add("--cpu-budget", type=float, default=None, metavar="SECONDS",
        help="stop once the run has used so many CPU seconds over all its sessions (the "
        "protocol's budget, docs/protocol.md §2; default: no budget)")  # fmt: skip
    add(
        "--time-limit",
        type=float,
        default=None,
        metavar="SECONDS",
        help="stop this session after so many seconds of wall time (default: no limit)",
    )
    add("--out", type=Path, default=None, help="run folder (default: runs/cma_<env>_<seed>)")
    add(
        "--resume",
        action="store_true",
        help="continue the run in --out from its last generation (default: a new run)",
    )
    add("--quiet", action="store_true", help="no line per generation (default: one per line)")
    return parser


def main(argv: Sequence[str] | None = None, prog: str = "heave-gym evolve") -> int:
    """Entry point of ``heave-gym evolve``; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(args_list)
    try:
        evolve(
            env_id=args.env,
            env_kwargs=parse_key_values(args.env_kwargs, "--env-kwargs"),
            split=args.split,
            seed=args.seed,
            popsize=args.popsize,
            seeds_per_candidate=args.seeds_per_candidate,
            sigma=args.sigma,
            init=args.init,
            init_seeds=args.init_seeds,
            hidden=args.hidden,
            signals=args.signals,
            cutoffs_hz=args.cutoffs,
            generations=args.generations,
            cpu_budget=args.cpu_budget,
            time_limit=args.time_limit,
            out=args.out,
            resume=args.resume,
            verbose=0 if args.quiet else 1,
            command=[*prog.split(), *args_list],
        )
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; the last finished generation is saved (--resume "
              "continues)", file=sys.stderr)  # fmt: skip
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
