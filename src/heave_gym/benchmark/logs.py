"""Training logs the benchmark draws as learning curves: ``heave-gym train``'s
``evaluations.json`` or an SB3 ``progress.csv``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from heave_gym.evaluation import UsageError

__all__ = ["read_progress"]


def read_progress(run: Path) -> dict[str, np.ndarray]:
    """Learning-curve columns of a training run folder (NaN where empty).

    Reads ``evaluations.json`` (``heave-gym train``'s periodic evaluations of the agent and
    the analytic baseline) or else an SB3 ``progress.csv``.
    """
    evaluations = run / "evaluations.json" if run.is_dir() else run
    if evaluations.name == "evaluations.json" and evaluations.is_file():
        try:
            history = json.loads(evaluations.read_text())
            return {
                "time/total_timesteps": np.array([float(r["timesteps"]) for r in history]),
                # s since the run started (training and evaluations; NaN in older logs)
                "time/wall_time": np.array([float(r.get("wall_time", math.nan)) for r in history]),
                # CPU s of learning, the protocol's budget clock (NaN in older logs)
                "time/learning_cpu_time": np.array(
                    [float(r.get("learning_cpu_time", math.nan)) for r in history]
                ),
                "eval/mean_reward": np.array(
                    [float(r["agent"]["episode_return"]) for r in history]
                ),
                "eval/analytic_mean_reward": np.array(
                    [float(r["analytic"]["episode_return"]) for r in history]
                ),
            }
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise UsageError(
                f"--training-logs {str(run)!r}: unreadable evaluations.json ({error})"
            ) from None
    path = run / "progress.csv" if run.is_dir() else run
    if not path.is_file():
        raise UsageError(f"--training-logs {str(run)!r}: no evaluations.json or progress.csv found")
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise UsageError(f"--training-logs {str(run)!r}: progress.csv has no rows")
    columns: dict[str, np.ndarray] = {}
    for key in rows[0]:
        values = []
        for row in rows:
            try:
                values.append(float(row[key]))
            except (TypeError, ValueError):
                values.append(math.nan)
        columns[key] = np.array(values)
    if "time/time_elapsed" in columns:  # SB3's name for the wall time since the start
        columns["time/wall_time"] = columns["time/time_elapsed"]
    return columns
