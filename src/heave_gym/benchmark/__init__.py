"""The benchmark: policies × scenarios × seeds, rolled out through ``gym.make``, reported.

``heave-gym benchmark`` (or ``python -m heave_gym.benchmark``) with no arguments runs the
embedded default: every registered scenario × {zero action, analytic without compensation,
analytic, the shipped pretrained agents} × :data:`EVALUATION_SEEDS`, on the full hydraulic
model with sensor noise, and writes to ``reports/latest/``:

* ``cells/``: one JSON file per (policy, scenario, seed) with every metric of
  :mod:`heave_gym.metrics` and the identity that determines it (package and source hash,
  policy file hash, the env configuration's content hash over the scenario, rig, servo
  and analytic settings it loads, env settings, seed), written atomically; a rerun
  reuses a cell only when its identity still matches and recomputes damaged or stale ones, so
  an interrupted benchmark resumes where it stopped; ``series/`` keeps the time series of each
  scenario's representative (first) seed for the plots;
* ``results.json`` (every cell and the run's provenance), ``results.csv`` (one row per
  policy × scenario × seed, SI units) and ``summary.csv`` (mean, 95 % interval, n, or "settled
  in k of n" and the median, in the report's units);
* ``report.md``: what was run, a metric glossary, the normalised-score summary, a table per
  scenario (best marked only among policies that attempt the task and only outside the
  intervals) and the PNG figures.

Modules: :mod:`~heave_gym.benchmark.cells` (what a run evaluates, its cells),
:mod:`~heave_gym.benchmark.run` (execution, resume),
:mod:`~heave_gym.benchmark.policies`, :mod:`~heave_gym.benchmark.statistics` (the results
document), :mod:`~heave_gym.benchmark.report`, :mod:`~heave_gym.benchmark.plots`,
:mod:`~heave_gym.benchmark.logs` (training logs) and :mod:`~heave_gym.benchmark.cli`. Policy
loading, rollouts, statistics and result files are :mod:`heave_gym.evaluation`, shared with
``heave-gym evaluate``.
"""

from __future__ import annotations

from heave_gym.benchmark.cells import BenchmarkConfig, BenchmarkError, Cell
from heave_gym.benchmark.cli import main
from heave_gym.benchmark.logs import read_progress
from heave_gym.benchmark.run import DEFAULT_OUT, run_benchmark, run_cell
from heave_gym.evaluation import (
    BUILTIN_POLICIES,
    EVALUATION_SEEDS,
    METRICS,
    summarize,
    write_atomic,
)

__all__ = [
    "BUILTIN_POLICIES",
    "DEFAULT_OUT",
    "EVALUATION_SEEDS",
    "METRICS",
    "BenchmarkConfig",
    "BenchmarkError",
    "Cell",
    "main",
    "read_progress",
    "run_benchmark",
    "run_cell",
    "summarize",
    "write_atomic",
]
