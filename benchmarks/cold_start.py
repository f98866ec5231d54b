"""What a new user waits for: the README's "Use" snippet and the main job, cold and warm.

A fresh machine has an empty numba cache, so its first process compiles every physics kernel
it touches. This script copies the installed ``heave_gym`` package (with its configs, as a
wheel holds them) into a temporary folder without any cache (a fresh install, as far as numba
can tell), then times in new processes:

1. ``use``: the README's "Use" snippet (``gym.make``, ``reset``, one ``step`` of
   ``HeaveCrane-ScenarioC-v0``), cold (the copy's first process) and warm (the next one);
2. ``main``: the main job, ``heave-gym benchmark`` on its embedded defaults (``--jobs 2``,
   what README command 1 runs), cold and then warm into a second output folder.

    python benchmarks/cold_start.py                 # both parts (the main job takes minutes)
    python benchmarks/cold_start.py --part use      # the snippet only

It ends with the targets of issue 29 against the measured figures: the snippet cold ≤ 30 s
and the main job cold ≤ 3 min, on a 2-core machine. Run it alone on the machine: a busy
second core slows the compile (numba compiles on one thread); each figure comes with the CPU
time of its processes, which the machine's other jobs change much less.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

USE_SNIPPET = """
import gymnasium as gym
import heave_gym  # registers the environments

env = gym.make("HeaveCrane-ScenarioC-v0")
obs, info = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
"""
TARGETS = {"use": 30.0, "main": 180.0}
"""Cold-start targets (s) on a 2-core machine with an empty cache (issue 29)."""


def fresh_copy(into: Path) -> Path:
    """A copy of the installed package under ``into/src`` with no numba or bytecode cache;
    the path to put first on ``PYTHONPATH``."""
    import heave_gym
    from heave_gym.params import config_dir

    source = Path(heave_gym.__file__).resolve().parent
    target = into / "src" / "heave_gym"
    shutil.copytree(source, target, ignore=shutil.ignore_patterns("__pycache__"))
    if not (target / "configs").is_dir():  # a checkout: the configs ship inside, as in a wheel
        shutil.copytree(config_dir(), target / "configs")
    return into / "src"


def _children_cpu() -> float:
    """CPU time (s, user + system) of this process's finished children and theirs."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(command: list[str], env: dict[str, str], cwd: Path) -> tuple[float, float]:
    """Wall time and CPU time (s) of ``command`` and its workers; raises if it fails. On a
    shared machine the wall time grows with the other jobs' load; the CPU time much less."""
    start, cpu = time.perf_counter(), _children_cpu()
    result = subprocess.run(command, env=env, cwd=cwd, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({result.returncode}):\n{result.stderr}")
    return elapsed, _children_cpu() - cpu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("use", "main", "all"), default="all")
    args = parser.parse_args(argv)
    figures: dict[str, tuple[float, float]] = {}  # wall times (s), cold and warm
    with tempfile.TemporaryDirectory(prefix="heave_gym_cold_") as scratch:
        root = Path(scratch)
        env = {**os.environ, "PYTHONPATH": str(fresh_copy(root))}
        env.pop("NUMBA_CACHE_DIR", None)  # the caches go beside the fresh copy's sources
        if args.part in ("use", "all"):
            snippet = [sys.executable, "-c", USE_SNIPPET]
            cold, cold_cpu = timed(snippet, env, root)
            warm, warm_cpu = timed(snippet, env, root)
            figures["use"] = (cold, warm)
            print(
                f"README 'Use' snippet: cold {cold:.1f} s (CPU {cold_cpu:.1f} s), "
                f"warm {warm:.1f} s (CPU {warm_cpu:.1f} s)",
                flush=True,
            )
        if args.part in ("main", "all"):
            job = [sys.executable, "-m", "heave_gym.cli", "benchmark", "--jobs", "2"]
            cold, cold_cpu = timed([*job, "--out", str(root / "cold")], env, root)
            warm, warm_cpu = timed([*job, "--out", str(root / "warm")], env, root)
            figures["main"] = (cold, warm)
            print(
                f"main job (heave-gym benchmark): cold {cold:.1f} s (CPU {cold_cpu:.1f} s), "
                f"warm {warm:.1f} s (CPU {warm_cpu:.1f} s)"
            )
    print("\ntarget | cold (s) | bound (s) | met")
    for part, (cold, _) in figures.items():
        bound = TARGETS[part]
        print(f"{part} | {cold:.1f} | {bound:.0f} | {'yes' if cold <= bound else 'no'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
