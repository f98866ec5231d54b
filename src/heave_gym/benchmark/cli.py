"""``heave-gym benchmark`` (and ``python -m heave_gym.benchmark``): the command line."""

from __future__ import annotations

import argparse
import importlib.util
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from heave_gym.benchmark.cells import DEFAULT_MODEL, BenchmarkConfig
from heave_gym.benchmark.policies import SCENARIO_OF_ID
from heave_gym.benchmark.run import DEFAULT_OUT, run_benchmark
from heave_gym.envs import MODEL_TIERS
from heave_gym.evaluation import (
    BUILTIN_POLICIES,
    EVALUATION_SEEDS,
    UsageError,
    pretrained_agents,
)
from heave_gym.evaluation.choices import EXECUTORS, policy_choices, scenario_choices
from heave_gym.evaluation.progress import Progress
from heave_gym.evaluation.splits import DEFAULT_SPLITS, load_splits

__all__ = ["build_parser", "main"]

DESCRIPTION = "The benchmark: policies × scenarios × seeds, rolled out through gym.make, reported."


def _spaced(values: Sequence[object]) -> str:
    """``values`` as typed on the command line: ``1000 1001 1002``."""
    return " ".join(str(value) for value in values)


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """The options of ``heave-gym benchmark``; every list of choices comes from the registries
    (:mod:`heave_gym.evaluation.choices`), every help names its default."""
    parser = parser or argparse.ArgumentParser(prog="heave-gym benchmark", description=DESCRIPTION)
    scenarios = list(SCENARIO_OF_ID.values())
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=scenarios,
        metavar="SCENARIO",
        help=f"scenarios, of {scenario_choices()} (default: all)",
    )
    parser.add_argument(
        "--policies",
        nargs="+",
        default=None,
        metavar="POLICY",
        help=f"policies: {policy_choices()} (default: the built-ins and every shipped agent)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=list(EVALUATION_SEEDS),
        metavar="SEED",
        help=f"evaluation seeds (default: EVALUATION_SEEDS, {_spaced(EVALUATION_SEEDS)})",
    )
    parser.add_argument(
        "--out",
        default=str(DEFAULT_OUT),
        help="report folder; a rerun reuses its cells/ and series/ and replaces the report "
        "and its figures (default: %(default)s)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: the CPU count, here %(default)s; results do not "
        "depend on it)",
    )
    parser.add_argument(
        "--worker-threads",
        type=int,
        default=1,
        help="torch/BLAS/numba threads of each worker process (default: %(default)s, so that "
        "--jobs processes share the cores)",
    )
    parser.add_argument(
        "--model",
        choices=MODEL_TIERS,
        default=DEFAULT_MODEL,
        help="model tier (default: %(default)s)",
    )
    parser.add_argument("--quick", action="store_true", help="the first seed only (default: all)")
    parser.add_argument(
        "--splits",
        nargs="+",
        default=list(DEFAULT_SPLITS),
        metavar="SPLIT",
        help=f"robustness splits of configs/splits.yaml, of {', '.join(load_splits())} "
        f"(default: {_spaced(DEFAULT_SPLITS)}; each split adds a full set of cells)",
    )
    parser.add_argument(
        "--video",
        action="store_true",
        help="a GIF per scenario of the analytic baseline beside the best agent (an extra "
        "render; default: none)",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTORS,
        default=EXECUTORS[0],
        help="where the cells run: local worker processes (--jobs) or Ray tasks on the cluster "
        "at --address (extra distributed) (default: %(default)s)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="Ray cluster address for --executor ray (default: start a local Ray)",
    )
    parser.add_argument(
        "--training-logs",
        nargs="+",
        type=Path,
        default=[],
        metavar="RUN",
        help="training run folders (evaluations.json or SB3 progress.csv) to draw learning "
        "curves from (default: none)",
    )
    parser.add_argument(
        "--trust-pickled-agents",
        action="store_true",
        help="also load a model only unpickling rebuilds (runs code from its file; default: "
        "refused)",
    )
    return parser


class _CellProgress:
    """The benchmark's progress callback: cells done of all cells (those found done in
    ``--out`` count as done before this session), shown by :class:`Progress`."""

    def __init__(self) -> None:
        self.progress: Progress | None = None

    def __call__(self, done: int, total: int) -> None:
        if self.progress is None:
            self.progress = Progress(total, "benchmark", "cells", initial=done)
        self.progress.update(done)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.close()


def default_policies() -> tuple[str, ...]:
    """The built-ins and every shipped agent (when the rl extra can load them)."""
    agents = list(pretrained_agents())
    if agents and importlib.util.find_spec("stable_baselines3") is None:
        print(
            f"heave-gym benchmark: {len(agents)} shipped agents skipped: loading them needs "
            'the rl extra (pip install "heave_gym[rl]")',
            file=sys.stderr,
        )
        agents = []
    return (*BUILTIN_POLICIES, *agents)


def _ignore_interrupts() -> None:
    """Ignore SIGINT from now on (the command is exiting; the workers are already stopped)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``heave-gym benchmark``; returns the exit code."""
    args = build_parser().parse_args(argv)
    if not args.out:  # Path("") is the current directory: never meant
        print("heave-gym benchmark: --out '': expected a folder path", file=sys.stderr)
        return 2
    args.out = Path(args.out)
    policies = tuple(args.policies) if args.policies else default_policies()
    seeds = tuple(args.seeds[:1] if args.quick else args.seeds)
    config = BenchmarkConfig(tuple(args.scenarios), policies, seeds, args.model,
                             tuple(args.splits), args.trust_pickled_agents)  # fmt: skip
    command = ["heave-gym", "benchmark", *(sys.argv[1:] if argv is None else argv)]
    started = time.perf_counter()
    progress = _CellProgress()
    try:
        run_benchmark(
            config,
            args.out,
            args.jobs,
            args.executor,
            args.address,
            progress,
            command,
            args.training_logs,
            args.worker_threads,
            args.video,
        )
    except UsageError as error:
        print(f"heave-gym benchmark: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        _ignore_interrupts()  # a second Ctrl-C while exiting prints no traceback
        progress.close()  # the last count before the line that says why the run ended
        print(
            f"\nheave-gym benchmark: interrupted; the finished cells are kept in {args.out}, "
            "the same command resumes",
            file=sys.stderr,
        )
        return 130
    finally:
        progress.close()
    print(
        f"wrote {args.out / 'report.md'} ({len(config.cells())} cells, "
        f"{time.perf_counter() - started:.0f} s)"
    )
    return 0
