"""Train what is missing of the shipped agents, under the protocol (docs/protocol.md §2, §7).

    python agents/train_pretrained.py              # two runs at a time, 480 s each
    python agents/train_pretrained.py --dry-run    # list what it would train
    python agents/train_pretrained.py --executor ray --address ADDR   # one Ray task per run

The shipped set is :data:`SHIPPED` × :data:`SEEDS`: SAC and PPO on scenarios A, B and C,
residual SAC on SeaState and a structured residual policy by CMA-ES on scenarios A and C
(``heave-gym evolve`` with :data:`CMA_OPTIONS`, on the randomized split), three training seeds
each, every run single-threaded with the same budget (:data:`BUDGET_SECONDS` of one core; the
SB3 configs' common env-step cap). Each run trains in ``runs/pretrained/<name>/``
(checkpoints, TensorBoard logs, the CMA-ES state; not shipped) and resumes from its latest
checkpoint (its ``state.json`` for CMA-ES) when the script is run again. A finished run is
copied into a temporary folder beside ``src/heave_gym/pretrained/<name>/`` and renamed into
place in one step (:func:`ship`), with its logs (:func:`shipped_files`): for an SB3 agent
``model.zip`` (the run's best model, :data:`SHIPPED_FROM`), ``metadata.json``,
``evaluations.json`` (the periodic evaluation against the analytic baseline) and
``progress.csv`` when SB3 wrote one; for a structured policy
``policy.json``, ``metadata.json`` and ``progress.csv`` (its learning curve, one row per
generation); the package's manifest of the shipped agents' SHA-256 is then rewritten
(:mod:`heave_gym.evaluation.manifest`; ``--write-manifest`` rewrites it alone).
An agent folder that exists is never retrained (delete it to retrain).

With ``--executor ray`` every run is a Ray task of one CPU (each still single-threaded) on the
cluster at ``--address`` (a local Ray when none is given), and each is shipped as it finishes;
the runs are the same as the local executor's. On a cluster every node needs heave_gym and
this checkout at the same path on storage all nodes share (the runs write into ``runs/``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from heave_gym.evaluation.choices import EXECUTORS

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "src" / "heave_gym" / "pretrained"
RUNS = ROOT / "runs" / "pretrained"
BUDGET_SECONDS = 480.0
"""CPU time of one run's learning on one core, over all its sessions (docs/protocol.md §2)."""
SEEDS = (0, 1, 2)
"""Training seeds of every shipped (algorithm, scenario)."""
SHIPPED: tuple[tuple[str, str, Mapping[str, Any]], ...] = (
    ("sac", "A", {}),
    ("sac", "B", {}),
    ("sac", "C", {}),
    ("sac", "SeaState", {"action_mode": "residual"}),
    ("ppo", "A", {}),
    ("ppo", "B", {}),
    ("ppo", "C", {}),
    ("cma", "A", {"action_mode": "residual"}),
    ("cma", "C", {"action_mode": "residual"}),
)
"""(algorithm, scenario, env arguments) of the shipped agents; ``cma`` is ``heave-gym evolve``
(a structured policy), the others ``agents/train.py`` (Stable-Baselines3)."""
CMA = "cma"
"""The algorithm name of :data:`SHIPPED` trained by ``heave-gym evolve``."""
CMA_OPTIONS = ("--split", "randomized", "--init", "zero", "--sigma", "0.004",
               "--seeds-per-candidate", "4")  # fmt: skip
"""``heave-gym evolve``'s options of the shipped CMA-ES runs: trained on the randomized split,
from the zero parameters (in residual mode: the analytic baseline), 4 training seeds per
candidate and generation, CMA-ES's default population, step size 0.004: the measurement of
docs/training.md ("Structured policies by CMA-ES") used 0.002 with ``residual_speed_limit``
0.1 m/s, and the limit is now 0.05 m/s, so 0.004 explores the same tool-point speeds."""
SHIPPED_FILES = ("model.zip", "metadata.json", "evaluations.json")
"""The files every shipped SB3 agent holds; ``progress.csv`` is copied too when present."""
SHIPPED_FROM = {"model.zip": "best_model.zip"}
"""Run file of a shipped file, where the names differ: a shipped SB3 agent's ``model.zip`` is
its run's best model (the highest mean evaluation return on the training evaluation seeds
500-504, the untrained policy's at 0 steps included: heave_gym.rl.callbacks), as the zoo
keeps ``best_model.zip``; the held-out seeds never choose it. The metadata's
``shipped_model`` says so."""
STRUCTURED_FILES = ("policy.json", "metadata.json", "progress.csv")
"""A ``heave-gym evolve`` run's files a shipped structured policy holds (not its CMA-ES
``state.json``: ≈ 1 MB of covariance that only ``--resume`` needs)."""
OPTIONAL_FILES = ("progress.csv",)
"""Copied when the run wrote them."""
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                    "NUMBA_NUM_THREADS")  # fmt: skip


@dataclass(frozen=True)
class Job:
    """One training run of the shipped set."""

    algo: str
    scenario: str
    seed: int
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        """``<algo>[_<action mode>]_<scenario>_s<seed>`` (docs/protocol.md §2)."""
        mode = self.env_kwargs.get("action_mode")
        middle = f"_{mode}" if mode else ""
        return f"{self.algo}{middle}_{self.scenario}_s{self.seed}"

    @property
    def env_id(self) -> str:
        from heave_gym.envs import ENV_IDS

        return ENV_IDS[self.scenario]

    @property
    def files(self) -> tuple[str, ...]:
        """The run's files its shipped folder must hold (:func:`shipped_files`)."""
        return shipped_files(self.algo)


def shipped_files(algo: str) -> tuple[str, ...]:
    """The files a shipped agent of ``algo`` holds: :data:`STRUCTURED_FILES` for
    :data:`CMA`, :data:`SHIPPED_FILES` for the SB3 algorithms."""
    return STRUCTURED_FILES if algo == CMA else SHIPPED_FILES


def missing(pretrained: Path = PRETRAINED, seeds: Sequence[int] = SEEDS) -> list[Job]:
    """The jobs of the shipped set whose agent folder does not exist yet."""
    jobs = [Job(algo, scenario, seed, kwargs) for algo, scenario, kwargs in SHIPPED
            for seed in seeds]  # fmt: skip
    return [job for job in jobs if not (pretrained / job.name).exists()]


def command(job: Job, runs: Path = RUNS, budget: float = BUDGET_SECONDS) -> list[str]:
    """The command of ``job``: ``agents/train.py`` (SB3) or ``heave-gym evolve`` (CMA-ES,
    :data:`CMA_OPTIONS`), one thread, the budget, ``--resume`` when its run folder holds a
    checkpoint (CMA-ES: its ``state.json``)."""
    run = runs / job.name
    # paths relative to the checkout (the run's cwd): the metadata records the command, and
    # a shipped agent names no folder of the machine it was trained on
    out = os.path.relpath(run, ROOT)
    if job.algo == CMA:
        from heave_gym.rl.evolution import STATE_FILE

        args = [sys.executable, "-m", "heave_gym.cli", "evolve", "--env", job.env_id,
                "--seed", str(job.seed), "--out", out, "--cpu-budget", f"{budget:g}",
                *CMA_OPTIONS, "--quiet"]  # fmt: skip
        resume = (run / STATE_FILE).is_file()
    else:
        args = [sys.executable, os.path.join("agents", "train.py"), "--algo", job.algo,
                "--env", job.env_id, "--seed", str(job.seed), "--out", out,
                "--cpu-budget", f"{budget:g}", "--threads", "1", "--no-progress-bar",
                "--verbose", "0"]  # fmt: skip
        resume = any((run / "checkpoints").glob("*.zip"))
    if resume:
        args.append("--resume")
    if job.env_kwargs:
        args += ["--env-kwargs", *(f"{k}={v}" for k, v in job.env_kwargs.items())]
    return args


def ship(run: Path, target: Path, files: Sequence[str] = SHIPPED_FILES) -> None:
    """Copy a finished run's ``files`` (and :data:`OPTIONAL_FILES` it wrote) into ``target``
    atomically: into a temporary folder beside it, then one rename, so ``target`` never exists
    half-written.

    Raises
    ------
    FileNotFoundError
        Naming the run file that is missing (nothing is shipped then).
    FileExistsError
        When ``target`` exists already.
    """
    if target.exists():
        raise FileExistsError(f"{target.name}: already shipped; delete it to retrain")
    sources = {name: SHIPPED_FROM.get(name, name) for name in files}
    absent = [source for source in sources.values() if not (run / source).is_file()]
    if absent:
        raise FileNotFoundError(f"run {run.name}: missing {absent}; nothing shipped")
    partial = target.parent / f".{target.name}.partial"
    shutil.rmtree(partial, ignore_errors=True)  # a copy that an earlier call did not finish
    partial.mkdir(parents=True)
    try:
        for name in dict.fromkeys((*files, *OPTIONAL_FILES)):
            source = sources.get(name, name)
            if (run / source).is_file():
                shutil.copy2(run / source, partial / name)
        if any(name != source for name, source in sources.items()):
            _record_shipped_model(partial / "metadata.json", sources)
        os.replace(partial, target)
    finally:
        shutil.rmtree(partial, ignore_errors=True)


def _record_shipped_model(metadata: Path, sources: Mapping[str, str]) -> None:
    """Add ``shipped_model`` to a shipped agent's ``metadata.json``: which run file its model
    is and that model's evaluation (the run's ``best_evaluation``; for a run of an earlier
    version, the best record of the ``evaluations.json`` copied beside it)."""
    from heave_gym.rl.callbacks import best_evaluation

    data = json.loads(metadata.read_text())
    history = json.loads((metadata.parent / "evaluations.json").read_text())
    # a run of an earlier version has no best_evaluation: the best of its log, the one it kept
    best = data.get("best_evaluation") or best_evaluation(history) or {}
    untrained = any(h["timesteps"] == 0 for h in history)  # runs before it: no 0-step evaluation
    data["shipped_model"] = {
        "file": sources["model.zip"],
        "rule": "the highest mean evaluation return on the training evaluation seeds"
                + (", the untrained policy at 0 steps included" if untrained else ""),
        "timesteps": best.get("timesteps"),
        "learning_cpu_time": best.get("learning_cpu_time"),
    }  # fmt: skip
    metadata.write_text(json.dumps(data, indent=1))


def write_manifest(pretrained: Path = PRETRAINED) -> None:
    """Rewrite the package's manifest of the shipped agents' files (SHA-256)."""
    from heave_gym.evaluation.manifest import write_manifest as write

    write(pretrained)


def _environment() -> dict[str, str]:
    """One thread for torch, BLAS and numba, set before the run imports them."""
    return {**os.environ, **{name: "1" for name in THREAD_VARIABLES}}


def run_all(
    jobs: Sequence[Job],
    parallel: int,
    budget: float,
    *,
    executor: str = "local",
    address: str | None = None,
    runs: Path = RUNS,
    pretrained: Path = PRETRAINED,
    extra: Sequence[str] = (),
) -> int:
    """Train ``jobs`` (``parallel`` at a time locally; as Ray tasks of one CPU each with
    ``executor="ray"``), shipping each into ``pretrained`` as it finishes; the number of runs
    that failed. ``extra`` arguments are appended to every run's command (smoke tests: a
    ``--timesteps`` or ``--generations`` cap; not the protocol)."""
    commands = {job.name: [*command(job, runs=runs, budget=budget), *extra] for job in jobs}
    files = {job.name: job.files for job in jobs}
    failed = 0

    def finished(name: str, code: int) -> None:
        nonlocal failed
        if code == 0:
            ship(runs / name, pretrained / name, files[name])
            write_manifest(pretrained)  # a shipped agent loads only as the manifest lists
            print(f"shipped {name}", flush=True)
        else:
            failed += 1
            print(f"{name}: exit code {code}; rerun to resume", flush=True)

    if executor == "ray":
        from heave_gym.rl.train import ray_command_runs

        for name in commands:
            print(f"training {name} (Ray task)", flush=True)
        for name, code in ray_command_runs(commands, _environment(), str(ROOT), 1, address):
            finished(name, code)
        return failed
    if executor != "local":
        raise ValueError(f"executor = {executor!r}: expected one of {list(EXECUTORS)}")
    pending = list(commands)
    running: dict[subprocess.Popen[bytes], str] = {}
    while pending or running:
        while pending and len(running) < parallel:
            name = pending.pop(0)
            print(f"training {name}", flush=True)
            running[subprocess.Popen(commands[name], env=_environment(), cwd=ROOT)] = name
        for process in [p for p in running if p.poll() is not None]:
            finished(running.pop(process), process.returncode)
        time.sleep(1.0)
    return failed


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2, help="runs at the same time (default 2)")
    parser.add_argument("--budget", type=float, default=BUDGET_SECONDS,
                        help="CPU s of learning per run (default: the protocol's 480)")  # fmt: skip
    parser.add_argument("--dry-run", action="store_true", help="list the missing runs only")
    parser.add_argument("--write-manifest", action="store_true",
                        help="only rewrite the shipped agents' manifest")  # fmt: skip
    parser.add_argument("--executor", choices=EXECUTORS, default=EXECUTORS[0],
                        help="local processes (default) or one Ray task of one CPU per run "
                        "(extra distributed)")  # fmt: skip
    parser.add_argument("--address", default=None,
                        help="Ray cluster address (--executor ray; default: local)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.write_manifest:
        write_manifest(PRETRAINED)
        return 0
    if args.jobs < 1:
        parser.error(f"--jobs {args.jobs}: expected a positive number of runs")
    if not args.budget > 0:
        parser.error(f"--budget {args.budget}: expected a positive number of CPU seconds")
    jobs = missing()
    if args.dry_run:
        for job in jobs:
            print(" ".join(command(job, budget=args.budget)))
        return 0
    failed = run_all(jobs, args.jobs, args.budget, executor=args.executor, address=args.address)
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
