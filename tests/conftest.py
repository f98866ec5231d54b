"""Fixtures shared by test modules: the one small benchmark run the report's and the figures'
tests read (tests/test_report.py, tests/test_figures.py), run once per session."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from heave_gym.evaluation import BUILTIN_POLICIES

SMALL_SCENARIO = "A"
SMALL_AGENT = "sac_A_s0"
SMALL_POLICIES = (*BUILTIN_POLICIES, SMALL_AGENT)
SMALL_SEEDS = (11, 12)


@pytest.fixture(scope="session")
def small_benchmark(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    """A small benchmark: scenario A, the built-in policies and one shipped agent, two seeds,
    one process; its folder and results.json."""
    from heave_gym import benchmark

    out = tmp_path_factory.mktemp("small_benchmark")
    config = benchmark.BenchmarkConfig((SMALL_SCENARIO,), SMALL_POLICIES, SMALL_SEEDS)
    results = benchmark.run_benchmark(config, out, jobs=1, command=["heave-gym", "benchmark"])
    return out, results
