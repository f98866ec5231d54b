"""Running the benchmark: cells (policy × scenario × seed), their execution on local worker
processes or Ray, and resuming from the cells already in the output folder.

A cell file records what determines its numbers (:func:`cell_identities`: package version and
source hash, policy and model-file hash, the env configuration's content hash over the
scenario, rig, servo and analytic settings it loads, env settings, seed); a rerun reuses a
cell only if its file passes :func:`check_cell` (schema and identity), and recomputes any
other with one line saying why.

Local workers start from a clean interpreter (``spawn``: never a fork of a parent that has
loaded torch), load their models themselves, run single-threaded by default
(``worker_threads``), ignore Ctrl-C (the parent stops them) and exit when the parent dies.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

import numpy as np

import heave_gym
from heave_gym.benchmark.cells import (
    BenchmarkConfig,
    BenchmarkError,
    Cell,
    env_id_of,
)
from heave_gym.benchmark.logs import read_progress
from heave_gym.benchmark.plots import learning_curves, make_plots
from heave_gym.benchmark.policies import (
    SCENARIO_OF_ID,
    agent_env_kwargs,
    agent_scenario,
    make_policy,
    unknown_policy,
)
from heave_gym.benchmark.report import write_report
from heave_gym.benchmark.statistics import results_csv, results_document
from heave_gym.benchmark.summary import primary_metrics, split_records
from heave_gym.benchmark.video import check_video, make_videos
from heave_gym.evaluation import (
    UsageError,
    check_model_spaces,
    check_seeds,
    file_sha256,
    from_json,
    json_ready,
    load_model_file,
    model_path,
    output_problem,
    write_atomic,
)
from heave_gym.evaluation.choices import EXECUTORS
from heave_gym.evaluation.splits import load_splits
from heave_gym.evaluation.trained_env import env_identity
from heave_gym.metrics import (
    PLATFORM_MOTIONS,
    Episode,
    EpisodeMetrics,
    episode_metrics,
    record_episode,
)

__all__ = [
    "DEFAULT_OUT",
    "REPORT_MEDIA",
    "SERIES_KEYS",
    "BenchmarkConfig",
    "BenchmarkError",
    "Cell",
    "cell_identities",
    "check_cell",
    "env_id_of",
    "remove_unwritten_media",
    "run_benchmark",
    "run_cell",
    "source_sha256",
    "validate",
]

DEFAULT_OUT = Path("reports") / "latest"
SERIES_KEYS = ("time", "tool_point", "tool_point_ref", "pendulum_angle", *PLATFORM_MOTIONS, "valve")
"""Arrays of a cell's ``series/<key>.npz`` (the representative seed's time series)."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "NUMBA_NUM_THREADS")  # fmt: skip
"""Read by torch, BLAS and numba when a worker imports them: set before the worker starts."""
PARENT_POLL = 0.5
"""Seconds between a worker's checks that its parent is alive."""
STOP_TIMEOUT = 5.0
"""Seconds a stopped worker is given to exit after SIGTERM before it is killed."""
REPORT_MEDIA = ("summary.png", "series_*.png", "metrics_*.png", "learning_curves.png",
                "video_*.gif")  # fmt: skip
"""Names of the figures and videos a run writes at the top of its report folder
(:mod:`heave_gym.benchmark.plots`, :mod:`heave_gym.benchmark.video`): each run removes those
it did not write itself, so that the folder holds only what ``report.md`` shows. Other files
are left alone, and so are ``cells/`` and ``series/``, which later runs reuse."""


# --- validation -----------------------------------------------------------------------------
def _check_out(out: Path) -> None:
    problem = output_problem(out / "cells", folder=True)
    if problem is not None:
        raise BenchmarkError(f"--out {str(out)!r}: {problem}")


def _check_models(config: BenchmarkConfig) -> None:
    """Each model loads and fits the observation and action spaces of every scenario it runs
    on (the same check and message as ``heave-gym evaluate``: with the agent's own env
    arguments, as the splits change the plant, never the spaces)."""
    import gymnasium as gym

    for policy in config.policies:
        path = model_path(policy)
        scenarios = [s for s in config.scenarios if policy in config.policies_on(s)]
        if path is None or not scenarios:
            continue
        model, _ = load_model_file(path, policy, config.trust_pickled_agents)
        for scenario in scenarios:
            kwargs = {**agent_env_kwargs(policy), "model": config.model}
            env_id = env_id_of(scenario)
            env = gym.make(env_id, **kwargs)
            try:
                check_model_spaces(model, env, policy, {"env_id": env_id, **kwargs})
            finally:
                env.close()


def _policy_identity(policy: str) -> str:
    """What a policy name stands for: a built-in's name, else its model file's resolved path
    (a shipped agent's name, its path and its run folder are one policy)."""
    path = model_path(policy)
    return policy if path is None else str(path.resolve())


def _check_distinct(flag: str, names: Sequence[str], identity: Callable[[str], str]) -> None:
    """Refuse a name given twice (or two names for one thing): its cells would be counted
    twice in every interval, as a repeated seed would."""
    first: dict[str, str] = {}
    for name in names:
        same = first.setdefault(identity(name), name)
        if same != name or list(names).count(name) > 1:
            what = repr(name) if same == name else f"{same!r} and {name!r} (one model file)"
            raise BenchmarkError(
                f"{flag} {list(names)}: {what} given more than once; its cells would be "
                "counted twice in every interval"
            )


def _idle_agents(config: BenchmarkConfig) -> dict[str, str | None]:
    """The trained agents with no cell (each runs only on its own scenario), and their
    scenarios; refuses a run with no cell at all."""
    idle = {policy: agent_scenario(policy) for policy in config.policies
            if not any(policy in config.policies_on(s) for s in config.scenarios)}  # fmt: skip
    if not config.cells():
        raise BenchmarkError(
            f"--policies {list(config.policies)} with --scenarios {list(config.scenarios)}: no "
            "cell to run; a trained agent runs only on its own scenario ("
            + ", ".join(f"{policy}: {scenario}" for policy, scenario in idle.items())
            + ")"
        )
    return idle


def validate(config: BenchmarkConfig, out: Path, jobs: int = 1) -> None:
    """Stop before any rollout on a bad scenario, policy, model file, seed, job count or
    output folder, on a repeated scenario or policy, or with no cell to run."""
    known = set(SCENARIO_OF_ID.values())
    for scenario in config.scenarios:
        if scenario not in known:
            raise BenchmarkError(
                f"--scenarios: unknown scenario {scenario!r}; expected some of {sorted(known)}"
            )
    try:  # a scenario file's primary metric is checked before any cell runs, not at the report
        primary_metrics(config.scenarios)
    except ValueError as error:
        raise BenchmarkError(str(error)) from None
    _check_distinct("--scenarios", config.scenarios, str)
    for policy in config.policies:
        error = unknown_policy(policy)
        if error is not None:
            raise BenchmarkError(str(error))
    _check_distinct("--policies", config.policies, _policy_identity)
    try:
        check_seeds(config.seeds)
    except UsageError as error:
        raise BenchmarkError(str(error)) from None
    splits = load_splits()
    for split in config.splits:
        if split not in splits:
            raise BenchmarkError(f"--splits: unknown split {split!r}; expected some of "
                                 f"{list(splits)} (configs/splits.yaml)")  # fmt: skip
    if len(set(config.splits)) != len(config.splits) or not config.splits:
        raise BenchmarkError(f"--splits {list(config.splits)}: expected distinct split names")
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise BenchmarkError(f"--jobs {jobs!r}: expected a positive number of worker processes")
    idle = _idle_agents(config)
    _check_models(config)
    _check_out(out)
    for policy, scenario in idle.items():  # the run goes on without them: said, not refused
        print(
            f"heave-gym benchmark: {policy} runs only on its own scenario {scenario}, not on "
            f"--scenarios {list(config.scenarios)}; it has no cell",
            file=sys.stderr,
        )


# --- what determines a cell -----------------------------------------------------------------
def source_sha256() -> str:
    """SHA-256 over the package's source and configuration files (``*.py``, ``*.yaml``,
    ``*.json``; the shipped agents count through their own file hashes)."""
    root = Path(heave_gym.__file__).parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root)
        if relative.parts[0] == "pretrained" or "__pycache__" in relative.parts:
            continue
        if path.suffix in (".py", ".yaml", ".yml", ".json") and path.is_file():
            digest.update(relative.as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def cell_identities(config: BenchmarkConfig) -> dict[str, dict[str, Any]]:
    """Per cell key, what determines the cell's numbers; a stored cell is reused only if its
    ``_identity`` equals this."""
    source = source_sha256()
    hashes: dict[str, dict[str, str]] = {}
    policy_files: dict[str, str | None] = {}
    out: dict[str, dict[str, Any]] = {}
    for cell in config.cells():
        kwargs = cell.env_kwargs
        settings = json_ready(kwargs)
        probe = json.dumps([cell.scenario, settings], sort_keys=True, default=str)
        if probe not in hashes:
            # the env configuration's content hash covers the scenario, rig, servo and
            # analytic settings it loads; the same identity a trained agent records
            identity = env_identity(env_id_of(cell.scenario), kwargs)
            hashes[probe] = {"env_config_sha256": identity["env_config_sha256"]}
        if cell.policy not in policy_files:
            path = model_path(cell.policy)
            policy_files[cell.policy] = file_sha256(path) if path is not None else None
        out[cell.key] = {
            "heave_gym": heave_gym.__version__,
            "source_sha256": source,
            "policy": cell.policy,
            "policy_sha256": policy_files[cell.policy],
            "scenario": cell.scenario,
            **hashes[probe],
            "split": cell.split,
            "env_settings": settings,
            "seed": cell.seed,
        }
    return out


# --- stored cells ---------------------------------------------------------------------------
def _field_kinds() -> dict[str, str]:
    kinds = {}
    for item in dataclasses.fields(EpisodeMetrics):
        kind = item.type if isinstance(item.type, str) else item.type.__name__
        kinds[item.name] = kind
    return kinds


def _kind_error(name: str, kind: str, value: Any) -> str | None:
    if kind == "bool":
        return None if isinstance(value, bool) else f"{name} = {value!r} is not a boolean"
    if isinstance(value, bool):
        return f"{name} = {value!r} is not a number"
    if kind == "int":
        return None if isinstance(value, int) else f"{name} = {value!r} is not an integer"
    if isinstance(value, (int, float)) or value in ("inf", "-inf", "nan"):
        return None
    return f"{name} = {value!r} is not a number"


def check_cell(
    data: Any, cell: Cell, identity: Mapping[str, Any]
) -> tuple[dict[str, Any] | None, str | None]:
    """A stored cell's record if it is whole and is this cell, else ``(None, why not)``."""
    if not isinstance(data, dict):
        return None, f"not a JSON object but {type(data).__name__}"
    if data.get("_identity") != identity:
        stored = data.get("_identity")
        if not isinstance(stored, dict):
            return None, "no record of what determines it"
        changed = sorted(k for k in set(stored) | set(identity) if stored.get(k) != identity.get(k))
        return None, f"recorded with other {', '.join(changed)}"
    own = {"policy": cell.policy, "scenario": cell.scenario, "seed": cell.seed,
           "model": cell.model, "split": cell.split}  # fmt: skip
    for key, value in own.items():
        if data.get(key) != value or isinstance(data.get(key), bool):
            return None, f"{key} = {data.get(key)!r}, expected {value!r} (another cell's file?)"
    kinds = _field_kinds()
    missing = sorted(set(kinds) - set(data))
    if missing:
        return None, f"missing {missing}"
    for name, kind in kinds.items():
        problem = _kind_error(name, kind, data[name])
        if problem:
            return None, problem
    record = {key: from_json(data[key]) for key in (*own, *kinds)}
    record["_identity"] = data["_identity"]
    return record, None


def _read_cell(
    path: Path, cell: Cell, identity: Mapping[str, Any]
) -> tuple[dict[str, Any] | None, str | None]:
    if not path.is_file():
        return None, None  # not run yet: nothing to say
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        return None, f"unreadable ({type(error).__name__})"
    return check_cell(data, cell, identity)


def _series_ok(path: Path) -> str | None:
    """None if ``path`` holds every series array whole, else what is wrong."""
    try:
        with np.load(path) as data:
            missing = [key for key in SERIES_KEYS if key not in data.files]
            if missing:
                return f"series {path.name} lacks {missing}"
            lengths = {len(data[key]) for key in SERIES_KEYS}  # reads (and checks) each array
    except FileNotFoundError:
        return f"series {path.name} missing"
    except Exception as error:  # a truncated zip raises BadZipFile, EOFError, ValueError...
        return f"series {path.name} unreadable ({type(error).__name__})"
    return None if len(lengths) == 1 else f"series {path.name} has arrays of unequal length"


# --- one cell -------------------------------------------------------------------------------
def run_cell(
    cell: Cell,
    out: Path,
    keep_series: bool,
    identity: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Roll out one cell through ``gym.make`` (the policy's env arguments with the cell's
    split laid over them, at the cell's model tier) and store its metrics (and series)."""
    import gymnasium as gym

    env = gym.make(env_id_of(cell.scenario), **cell.env_kwargs)
    try:
        policy = make_policy(cell.policy, env, cell.trust_pickled)
        episode = record_episode(env, policy, seed=cell.seed)
    finally:
        env.close()
    record: dict[str, Any] = {
        "policy": cell.policy,
        "scenario": cell.scenario,
        "seed": cell.seed,
        "model": cell.model,
        "split": cell.split,
        **episode_metrics(episode).as_dict(),
    }
    if identity is not None:
        record["_identity"] = dict(identity)
    if keep_series:
        _save_series(out / "series" / f"{cell.series_key}.npz", episode)
    write_atomic(
        out / "cells" / f"{cell.key}.json",
        json.dumps(json_ready(record), indent=1).encode(),
    )
    return record


def _save_series(path: Path, episode: Episode) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(
        buffer,
        time=episode.time,
        tool_point=episode.tool_point,
        tool_point_ref=episode.tool_point_ref,
        pendulum_angle=episode.pendulum_angle,
        valve=episode.valve,
        **{
            name: getattr(episode, name)
            if getattr(episode, name) is not None
            else np.zeros_like(episode.time)
            for name in PLATFORM_MOTIONS
        },
    )
    write_atomic(path, buffer.getvalue())


Job = tuple[Cell, str, bool, dict[str, Any]]


def _run_cell_job(args: Job) -> dict[str, Any]:
    cell, out, keep_series, identity = args
    return run_cell(cell, Path(out), keep_series, identity)


# --- workers --------------------------------------------------------------------------------
def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:  # re-parented: the benchmark's process is gone
            os._exit(1)
        time.sleep(PARENT_POLL)


def _worker_start(parent: int) -> None:
    """Runs first in each worker: exit with the parent (Ctrl-C is already ignored: the worker
    inherits it from :func:`_sigint_ignored`, so it holds while the worker imports too)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


@contextlib.contextmanager
def _sigint_handled(handler: Any = signal.SIG_IGN) -> Iterator[None]:
    """SIGINT goes to ``handler`` inside, ignored by default (in the main thread; elsewhere
    Python delivers no signals and nothing changes).

    A terminal's Ctrl-C goes to the whole process group: a worker started while it is ignored
    inherits that through ``exec``, so it never dies of a KeyboardInterrupt while it imports
    (before :func:`_worker_start` runs); the parent stops the workers itself."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _interrupt_once(signum: int, frame: Any) -> None:
    """The first Ctrl-C raises KeyboardInterrupt and ignores the next ones, so that no second
    one can break into the stopping of the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    raise KeyboardInterrupt


@contextlib.contextmanager
def _worker_environment(threads: int) -> Iterator[None]:
    """Thread counts for the workers started inside (they inherit the environment)."""
    saved = {name: os.environ.get(name) for name in THREAD_VARIABLES}
    os.environ.update({name: str(threads) for name in THREAD_VARIABLES})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _stop(pool: ProcessPoolExecutor, processes: Sequence[multiprocessing.process.BaseProcess]
          ) -> None:  # fmt: skip
    """Stop the pool now: cancel the cells not started, terminate the workers (a cell in
    progress is lost; its file is never half-written) and reap them, bounded in time.

    ``processes`` is the pool's workers, taken before: ``shutdown`` clears the pool's table.
    A second Ctrl-C meanwhile is ignored, so the cleanup always completes."""
    with _sigint_handled():
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        deadline = time.monotonic() + STOP_TIMEOUT
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join(STOP_TIMEOUT)


def _pooled(jobs_args: list[Job], jobs: int, threads: int) -> Iterator[tuple[Cell, dict[str, Any]]]:
    context = multiprocessing.get_context("spawn")  # never fork a parent that loaded torch
    with _worker_environment(threads), _sigint_handled():  # the workers start ignoring Ctrl-C
        pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context,
                                   initializer=_worker_start, initargs=(os.getpid(),))  # fmt: skip
        pending: dict[Future[dict[str, Any]], Cell] = {
            pool.submit(_run_cell_job, args): args[0] for args in jobs_args
        }  # the pool starts its workers in submit (spawn: all of them by the jobs-th)
        processes = list((getattr(pool, "_processes", None) or {}).values())
    with _sigint_handled(_interrupt_once):  # also while the caller handles a yielded cell
        try:
            while pending:
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    yield pending.pop(future), future.result()
        except BaseException:  # Ctrl-C, a failed cell, or the consumer closing the generator
            _stop(pool, processes)
            raise
        pool.shutdown(wait=True)


def _execute(
    jobs_args: list[Job], jobs: int, executor: str, address: str | None, threads: int
) -> Iterable[tuple[Cell, dict[str, Any]]]:
    if not jobs_args:
        return []
    if executor == "ray" or jobs > 1:
        # the kernel compiles per tier (envs._compiled.env_step_entry): one cell of each
        tiers = {args[0].env_kwargs.get("model"): args[0] for args in reversed(jobs_args)}
        for cell in tiers.values():
            _compile_once(cell)
    if executor == "ray":
        try:
            import ray
        except ImportError as error:
            raise BenchmarkError(
                '--executor ray: Ray is not installed (pip install "heave_gym[distributed]")'
            ) from error
        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        remote = ray.remote(_run_cell_job)
        refs = [(args[0], remote.remote(args)) for args in jobs_args]
        return ((cell, ray.get(ref)) for cell, ref in refs)
    if executor != "local":
        raise BenchmarkError(f"--executor {executor!r}: expected one of {list(EXECUTORS)}")
    if jobs <= 1:
        return ((args[0], _run_cell_job(args)) for args in jobs_args)
    return _pooled(jobs_args, jobs, threads)


def _compile_once(cell: Cell) -> None:
    """Step one env of ``cell`` here, before any worker starts: on a fresh install this
    compiles the physics kernels of its tier once (numba caches them on disk), and every
    worker then loads them, instead of each worker compiling the same functions at once
    (issue 29: a cold main job sat minutes at "0 cells" while two workers compiled side by
    side). Warm, it costs one step."""
    import gymnasium as gym
    import numpy as np

    env = gym.make(env_id_of(cell.scenario), **cell.env_kwargs)
    try:
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
    finally:
        env.close()


# --- the run --------------------------------------------------------------------------------
def _stored_cells(
    config: BenchmarkConfig,
    out: Path,
    identities: Mapping[str, dict[str, Any]],
    representative: set[tuple[str, int]],
) -> tuple[dict[str, dict[str, Any]], list[Cell]]:
    """The cells in ``out`` that can be reused, and those to run; one line on stderr per
    stored cell that is recomputed and why."""
    done: dict[str, dict[str, Any]] = {}
    todo: list[Cell] = []
    for cell in config.cells():
        path = out / "cells" / f"{cell.key}.json"
        record, problem = _read_cell(path, cell, identities[cell.key])
        if record is not None and _representative(cell, config, representative):
            problem = _series_ok(out / "series" / f"{cell.series_key}.npz")
            record = None if problem else record
        if record is not None:
            done[cell.key] = record
            continue
        if problem:
            print(f"heave-gym benchmark: cells/{path.name}: {problem}; recomputed", file=sys.stderr)
        todo.append(cell)
    return done, todo


def _representative(
    cell: Cell, config: BenchmarkConfig, representative: set[tuple[str, int]]
) -> bool:
    """Whether ``cell`` keeps its time series (the plots draw the first split's first seed)."""
    return cell.split == config.splits[0] and (cell.scenario, cell.seed) in representative


def _write_config(out: Path, config: BenchmarkConfig) -> None:
    """``config.json``: what the run evaluates, for a reader (the cells carry their own
    identity, so a damaged file is only rewritten)."""
    stamp = out / "config.json"
    if stamp.is_file():
        try:
            json.loads(stamp.read_bytes().decode("utf-8"))
        except (OSError, UnicodeDecodeError, ValueError):
            print("heave-gym benchmark: config.json unreadable; rewritten", file=sys.stderr)
    document = {"scenarios": list(config.scenarios), "policies": list(config.policies),
                "seeds": list(config.seeds), "model": config.model,
                "splits": list(config.splits)}  # fmt: skip
    write_atomic(stamp, json.dumps(document, indent=1).encode())


def run_benchmark(
    config: BenchmarkConfig,
    out: Path = DEFAULT_OUT,
    jobs: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    command: Sequence[str] | None = None,
    training_logs: Sequence[Path] = (),
    worker_threads: int = 1,
    video: bool = False,
) -> dict[str, Any]:
    """Run every cell not validly in ``out`` yet and write the results and the report.

    ``training_logs`` are training run folders (``heave-gym train --out``) whose
    ``evaluations.json`` or SB3 ``progress.csv`` is drawn as learning curves;
    ``worker_threads`` the torch/BLAS/numba threads of each local worker process; ``video``
    adds a GIF per scenario (:mod:`heave_gym.benchmark.video`). Returns the
    results document (also written to ``out/results.json``), whose ``reused`` counts the
    cells taken from an earlier run. The figures and videos an earlier run left in ``out``
    that this one did not write are removed (:func:`remove_unwritten_media`); ``cells/`` and
    ``series/`` are kept for the next run to reuse.
    """
    out = Path(out)
    for run in training_logs:
        read_progress(Path(run))  # a bad log stops the run before any rollout or folder
    validate(config, out, jobs)
    if (
        isinstance(worker_threads, bool)
        or not isinstance(worker_threads, int)
        or worker_threads < 1
    ):
        raise BenchmarkError(f"--worker-threads {worker_threads!r}: expected a positive integer")
    if video:
        check_video()  # before any rollout
    _write_config(out, config)
    identities = cell_identities(config)
    # the series of the first seed on the first split, for the plots
    representative = {(scenario, config.seeds[0]) for scenario in config.scenarios}
    done, todo = _stored_cells(config, out, identities, representative)
    reused = len(done)
    total = len(config.cells())
    if progress:
        progress(len(done), total)
    jobs_args: list[Job] = [
        (cell, str(out), _representative(cell, config, representative),
         identities[cell.key])
        for cell in todo
    ]  # fmt: skip
    executed = _execute(jobs_args, jobs, executor, address, worker_threads)
    try:
        for cell, record in executed:
            done[cell.key] = record
            if progress:
                progress(len(done), total)
    finally:
        # closed now, not when garbage collected: a Ctrl-C raised in this loop's body (not in
        # the pool's wait) stops the workers at once, not at exit after every cell has run
        close = getattr(executed, "close", None)
        if close is not None:
            close()
    records = [done[cell.key] for cell in config.cells()]
    results = results_document(config, records, command)
    first = split_records(records, config.splits[0])  # the per-scenario tables and plots
    results["reused"] = reused
    write_atomic(out / "results.json", json.dumps(json_ready(results), indent=1).encode())
    write_atomic(out / "results.csv", results_csv(records).encode())
    plots = make_plots(config, first, out)
    if training_logs:
        plots += learning_curves(training_logs, out)
    if video:
        plots += make_videos(config, first, out)
    write_report(config, results, plots, out)  # report.md and summary.csv
    remove_unwritten_media(out, plots)
    return results


def remove_unwritten_media(out: Path, written: Sequence[str]) -> list[str]:
    """Remove the figures and videos of :data:`REPORT_MEDIA` in ``out`` that are not in
    ``written`` (an earlier run's, e.g. ``series_B.png`` after a rerun on scenario A only, or
    ``learning_curves.png`` after a rerun without ``--training-logs``); the names removed."""
    keep = set(written)
    stale = sorted({path.name for pattern in REPORT_MEDIA for path in Path(out).glob(pattern)
                    if path.is_file() and path.name not in keep})  # fmt: skip
    for name in stale:
        (Path(out) / name).unlink(missing_ok=True)
    return stale
