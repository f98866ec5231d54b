"""The benchmark: policies × scenarios × seeds, rolled out through ``gym.make``, reported.

``heave-gym benchmark`` (or ``python -m heave_gym.benchmark``) with no arguments runs the
embedded default: every registered scenario × {zero action, analytic without compensation,
analytic, the shipped pretrained agents} × :data:`EVALUATION_SEEDS`, on the full hydraulic
model with sensor noise, and writes to ``reports/latest/``:

* ``cells/``: one JSON file per (policy, scenario, seed) with every metric of
  :mod:`heave_gym.metrics`, written atomically; a rerun skips the cells already there, so an
  interrupted benchmark resumes where it stopped; ``series/`` keeps the time series of each
  scenario's representative (first) seed for the plots;
* ``results.json`` and ``results.csv``: every cell, and mean and 95 % confidence interval per
  policy × scenario, with package versions, git commit and the command;
* ``report.md`` with a summary table per scenario (best value in bold) and PNG plots.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib.util
import io
import json
import math
import os
import platform as _platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import heave_gym
from heave_gym.envs import ENV_IDS
from heave_gym.metrics import Episode, episode_metrics, record_episode

__all__ = [
    "BUILTIN_POLICIES",
    "DEFAULT_OUT",
    "EVALUATION_SEEDS",
    "BenchmarkConfig",
    "Cell",
    "main",
    "run_benchmark",
    "run_cell",
]

EVALUATION_SEEDS = (1000, 1001, 1002, 1003, 1004)
"""Seeds the benchmark evaluates on; training scripts never use them."""
BUILTIN_POLICIES = ("none", "analytic-nocomp", "analytic")
DEFAULT_OUT = Path("reports") / "latest"
PRETRAINED_DIR = Path(__file__).resolve().parents[2] / "agents" / "pretrained"
SUMMARY_METRICS = (
    ("rms_tool_point_error", "RMS error (mm)", 1e3, "min"),
    ("peak_tool_point_error", "peak error (mm)", 1e3, "min"),
    ("rms_pendulum_angle_deg", "RMS q4 (°)", 1.0, "min"),
    ("peak_pendulum_angle_deg", "peak q4 (°)", 1.0, "min"),
    ("settling_time", "settling (s)", 1.0, "min"),
    ("valve_saturation_fraction", "valve sat. (%)", 100.0, "min"),
    ("supply_energy", "supply energy (kJ)", 1e-3, "min"),
    ("episode_return", "return", 1.0, "max"),
    ("total_cost", "cost", 1.0, "min"),
)
SCENARIO_OF_ID = {env_id: scenario for scenario, env_id in ENV_IDS.items()}


class BenchmarkError(ValueError):
    """Bad benchmark input, reported as one line before any rollout."""


@dataclass(frozen=True)
class Cell:
    """One rollout: a policy on a scenario with a seed."""

    policy: str
    scenario: str
    seed: int

    @property
    def key(self) -> str:
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in self.policy)
        return f"{safe}__{self.scenario}__{self.seed}"


@dataclass(frozen=True)
class BenchmarkConfig:
    """What a benchmark run evaluates (stored beside the cells; a resume must match it)."""

    scenarios: tuple[str, ...]
    policies: tuple[str, ...]
    seeds: tuple[int, ...]
    model: str = "hydraulic"

    def cells(self) -> list[Cell]:
        """Every (policy, scenario, seed); a trained agent runs only on its own scenario."""
        return [
            Cell(policy, scenario, seed)
            for scenario in self.scenarios
            for policy in self.policies
            if agent_scenario(policy) in (None, scenario)
            for seed in self.seeds
        ]

    def policies_on(self, scenario: str) -> list[str]:
        return [p for p in self.policies if agent_scenario(p) in (None, scenario)]

    def fingerprint(self) -> str:
        """Identity of the settings that change a cell's numbers (not which cells run)."""
        return hashlib.sha256(json.dumps({"model": self.model}).encode()).hexdigest()[:16]


# --- policies -------------------------------------------------------------------------------
class ZeroPolicy:
    """The zero action (the crane holds its joints still through the inner loops)."""

    def __init__(self, env: Any) -> None:
        self.shape = env.action_space.shape

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        return np.zeros(self.shape, dtype=np.float32), state


def pretrained_agents(directory: Path = PRETRAINED_DIR) -> dict[str, Path]:
    """Shipped agents by name: ``agents/pretrained/<name>/model.zip``."""
    if not directory.is_dir():
        return {}
    return {
        path.parent.name: path for path in sorted(directory.glob("*/model.zip")) if path.is_file()
    }


def _load_sb3(path: Path) -> tuple[Any, dict[str, Any]]:
    """An SB3 model from ``path`` and its sibling metadata.json (``{}`` if none)."""
    try:
        from heave_gym.sb3 import load_model
    except ImportError as error:
        raise BenchmarkError(
            f"--policies {str(path)!r}: loading a model needs the rl extra "
            '(pip install "heave_gym[rl]")'
        ) from error
    try:
        return load_model(path)
    except Exception as error:  # SB3 raises many types for a foreign file
        raise BenchmarkError(
            f"--policies {str(path)!r}: the model file does not load ({error})"
        ) from None


def agent_scenario(policy: str) -> str | None:
    """The scenario a trained agent was trained on (metadata.json's ``env_id``), else None."""
    if policy in BUILTIN_POLICIES:
        return None
    path = pretrained_agents().get(policy, Path(policy))
    metadata = path.parent / "metadata.json"
    if not metadata.is_file():
        return None
    try:
        env_id = json.loads(metadata.read_text()).get("env_id")
    except (OSError, json.JSONDecodeError):
        return None
    return SCENARIO_OF_ID.get(str(env_id))


def agent_env_kwargs(policy: str) -> dict[str, Any]:
    """The env arguments an agent was trained with (its metadata.json's ``env_kwargs``,
    without ``scenario``), so it is evaluated in its own action mode; ``{}`` for built-ins."""
    if policy in BUILTIN_POLICIES:
        return {}
    from heave_gym.sb3 import read_metadata

    path = pretrained_agents().get(policy, Path(policy))
    kwargs = dict(read_metadata(path).get("env_kwargs") or {})
    kwargs.pop("scenario", None)
    return kwargs


def make_policy(name: str, env: Any) -> Any:
    """The policy ``name`` for ``env``: a built-in, a shipped agent, or a model path."""
    from heave_gym.controllers import AnalyticController

    if name == "none":
        return ZeroPolicy(env)
    if name == "analytic":
        return AnalyticController(env, compensation=True)
    if name == "analytic-nocomp":
        return AnalyticController(env, compensation=False)
    agents = pretrained_agents()
    model, _ = _load_sb3(agents.get(name, Path(name)))
    return model


def validate(config: BenchmarkConfig, out: Path) -> None:
    """Stop before any rollout on a bad scenario, policy, model file or output folder."""
    known = set(SCENARIO_OF_ID.values())
    for scenario in config.scenarios:
        if scenario not in known:
            raise BenchmarkError(
                f"--scenarios: unknown scenario {scenario!r}; expected some of {sorted(known)}"
            )
    agents = pretrained_agents()
    for policy in config.policies:
        if policy in BUILTIN_POLICIES or policy in agents:
            continue
        path = Path(policy)
        if not path.is_file():
            raise BenchmarkError(
                f"--policies: unknown policy {policy!r}; expected one of "
                f"{[*BUILTIN_POLICIES, *agents]} or the path of a saved model"
            )
        _load_sb3(path)
    if not config.seeds:
        raise BenchmarkError("--seeds: expected at least one seed")
    try:
        (out / "cells").mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("ok")
        probe.unlink()
    except OSError as error:
        raise BenchmarkError(f"--out {str(out)!r}: not writable ({error.strerror})") from None


# --- running cells --------------------------------------------------------------------------
def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old file or the new, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    os.fchmod(handle, 0o666 & ~umask)  # mkstemp's 0600 would hide results from other users
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _json_ready(value: Any) -> Any:
    """JSON has no inf or NaN: write them as strings that read back with float()."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return _json_ready(value.item())
    return value


def _from_json(value: Any) -> Any:
    if value in ("inf", "-inf", "nan"):
        return float(value)
    return value


def env_id_of(scenario: str) -> str:
    for env_id, name in SCENARIO_OF_ID.items():
        if name == scenario:
            return env_id
    raise BenchmarkError(f"unknown scenario {scenario!r}")


def run_cell(cell: Cell, model: str, out: Path, keep_series: bool) -> dict[str, Any]:
    """Roll out one cell through ``gym.make`` and store its metrics (and series)."""
    import gymnasium as gym

    env = gym.make(env_id_of(cell.scenario), **{**agent_env_kwargs(cell.policy), "model": model})
    try:
        policy = make_policy(cell.policy, env)
        episode = record_episode(env, policy, seed=cell.seed)
    finally:
        env.close()
    record = {
        "policy": cell.policy,
        "scenario": cell.scenario,
        "seed": cell.seed,
        "model": model,
        **episode_metrics(episode).as_dict(),
    }
    if keep_series:
        _save_series(out / "series" / f"{cell.key}.npz", episode)
    write_atomic(
        out / "cells" / f"{cell.key}.json",
        json.dumps(_json_ready(record), indent=1).encode(),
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
        platform_heave=(
            episode.platform_heave
            if episode.platform_heave is not None
            else np.zeros_like(episode.time)
        ),
        valve=episode.valve,
    )
    write_atomic(path, buffer.getvalue())


def _read_cell(path: Path) -> dict[str, Any] | None:
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None  # a damaged cell is recomputed
    return {key: _from_json(value) for key, value in record.items()}


def _run_cell_job(args: tuple[Cell, str, str, bool]) -> dict[str, Any]:
    cell, model, out, keep_series = args
    return run_cell(cell, model, Path(out), keep_series)


def run_benchmark(
    config: BenchmarkConfig,
    out: Path = DEFAULT_OUT,
    jobs: int = 1,
    executor: str = "local",
    address: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    command: Sequence[str] | None = None,
    training_logs: Sequence[Path] = (),
) -> dict[str, Any]:
    """Run every cell not yet in ``out`` and write the results and the report.

    ``training_logs`` are training run folders (``agents/train.py --out``) whose SB3
    ``progress.csv`` is drawn as learning curves. Returns the results document (also written
    to ``out/results.json``).
    """
    out = Path(out)
    validate(config, out)
    stamp = out / "config.json"
    fingerprint = config.fingerprint()
    if stamp.is_file() and json.loads(stamp.read_text()).get("fingerprint") != fingerprint:
        raise BenchmarkError(
            f"--out {str(out)!r} holds cells of another model setting; use another --out"
        )
    write_atomic(stamp, json.dumps({"fingerprint": fingerprint, "model": config.model}).encode())
    cells = config.cells()
    representative = {(scenario, config.seeds[0]) for scenario in config.scenarios}
    done: dict[str, dict[str, Any]] = {}
    todo: list[Cell] = []
    for cell in cells:
        record = _read_cell(out / "cells" / f"{cell.key}.json")
        if record is not None:
            done[cell.key] = record
        else:
            todo.append(cell)
    total = len(cells)
    if progress:
        progress(len(done), total)
    jobs_args = [
        (cell, config.model, str(out), (cell.scenario, cell.seed) in representative)
        for cell in todo
    ]
    for cell, record in zip(todo, _execute(jobs_args, jobs, executor, address), strict=True):
        done[cell.key] = record
        if progress:
            progress(len(done), total)
    records = [done[cell.key] for cell in cells]
    results = _results_document(config, records, command)
    write_atomic(out / "results.json", json.dumps(_json_ready(results), indent=1).encode())
    write_atomic(out / "results.csv", _csv(records).encode())
    plots = _plots(config, records, out)
    if training_logs:
        plots += _learning_curves(training_logs, out)
    write_atomic(out / "report.md", _report(config, results, plots).encode())
    return results


def _execute(
    jobs_args: list[tuple[Cell, str, str, bool]], jobs: int, executor: str, address: str | None
) -> Iterable[dict[str, Any]]:
    if not jobs_args:
        return []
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
        refs = [remote.remote(args) for args in jobs_args]

        def ordered() -> Iterable[dict[str, Any]]:
            for ref in refs:
                yield ray.get(ref)

        return ordered()
    if executor != "local":
        raise BenchmarkError(f"--executor {executor!r}: expected 'local' or 'ray'")
    if jobs <= 1:
        return (_run_cell_job(args) for args in jobs_args)
    pool = ProcessPoolExecutor(max_workers=jobs)

    def pooled() -> Iterable[dict[str, Any]]:
        with pool:
            yield from pool.map(_run_cell_job, jobs_args)

    return pooled()


# --- results ------------------------------------------------------------------------------
def _t_quantile_975(dof: int) -> float:
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


def summarize(values: Sequence[float]) -> dict[str, float]:
    """Mean and 95 % confidence half-width (Student t) of the finite ``values``; n counts them.

    Non-finite values (an infinite settling time) are left out of the mean; if no value is
    finite the mean is inf (some were +inf) or NaN.
    """
    finite = np.array([v for v in values if math.isfinite(v)], dtype=np.float64)
    n = len(finite)
    if n == 0:
        # e.g. a payload that never settles in any seed: its settling time is infinite
        infinite = any(math.isinf(v) and v > 0 for v in values)
        return {"mean": math.inf if infinite else math.nan, "ci95": math.nan, "n": 0}
    mean = float(finite.mean())
    if n == 1:
        return {"mean": mean, "ci95": math.nan, "n": 1}
    half = _t_quantile_975(n - 1) * float(finite.std(ddof=1)) / math.sqrt(n)
    return {"mean": mean, "ci95": half, "n": n}


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": _platform.python_version(), "heave_gym": heave_gym.__version__}
    for name in ("gymnasium", "numpy", "numba", "scipy", "stable-baselines3", "torch"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def git_commit() -> str | None:
    """The checkout's commit (with ``-dirty`` for local changes), or None outside git."""
    root = Path(__file__).resolve().parents[2]
    try:
        commit = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("-dirty" if dirty else "")


def _results_document(
    config: BenchmarkConfig, records: list[dict[str, Any]], command: Sequence[str] | None
) -> dict[str, Any]:
    metric_names = [key for key in records[0] if key not in ("policy", "scenario", "seed", "model")]
    summary: dict[str, dict[str, dict[str, dict[str, float]]]] = {}
    for scenario in config.scenarios:
        summary[scenario] = {}
        for policy in config.policies_on(scenario):
            rows = [r for r in records if r["scenario"] == scenario and r["policy"] == policy]
            summary[scenario][policy] = {
                name: summarize([float(r[name]) for r in rows]) for name in metric_names
            }
    return {
        "config": {
            "scenarios": list(config.scenarios),
            "policies": list(config.policies),
            "seeds": list(config.seeds),
            "model": config.model,
        },
        "command": list(command) if command is not None else None,
        "git_commit": git_commit(),
        "versions": _versions(),
        "cells": records,
        "summary": summary,
    }


def _csv(records: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(records[0]))
    writer.writeheader()
    writer.writerows(records)
    return buffer.getvalue()


def _format(value: float, scale: float) -> str:
    if not math.isfinite(value):
        return "∞" if value > 0 else "–"
    scaled = value * scale
    return f"{scaled:.3g}" if abs(scaled) < 1000 else f"{scaled:.0f}"


def _report(config: BenchmarkConfig, results: dict[str, Any], plots: list[str]) -> str:
    lines = [
        "# heave_gym benchmark",
        "",
        f"Model `{config.model}`, seeds {list(config.seeds)}; mean ± 95 % CI (Student t) over "
        "seeds; best value in bold. Git commit "
        f"`{results['git_commit']}`. Command: `{' '.join(results['command'] or [])}`.",
        "",
    ]
    for scenario in config.scenarios:
        lines += [f"## Scenario {scenario}", ""]
        header = "| policy | " + " | ".join(label for _, label, _, _ in SUMMARY_METRICS) + " |"
        lines += [header, "|" + "---|" * (len(SUMMARY_METRICS) + 1)]
        table = results["summary"][scenario]
        best: dict[str, float] = {}
        for name, _, _, direction in SUMMARY_METRICS:
            means = [table[p][name]["mean"] for p in config.policies_on(scenario)]
            finite = [m for m in means if math.isfinite(m)]
            if finite:
                best[name] = min(finite) if direction == "min" else max(finite)
        for policy in config.policies_on(scenario):
            cells = []
            for name, _, scale, _ in SUMMARY_METRICS:
                stats = table[policy][name]
                text = _format(stats["mean"], scale)
                if math.isfinite(stats["ci95"]):
                    text += f" ± {_format(stats['ci95'], scale)}"
                if name in best and stats["mean"] == best[name]:
                    text = f"**{text}**"
                cells.append(text)
            lines.append(f"| {policy} | " + " | ".join(cells) + " |")
        lines.append("")
        for plot in plots:
            if f"_{scenario}." in plot:
                lines += [f"![{plot}]({plot})", ""]
    others = [p for p in plots if p.startswith(("bars_", "learning_"))]
    for plot in others:
        lines += [f"![{plot}]({plot})", ""]
    return "\n".join(lines)


def _plots(config: BenchmarkConfig, records: list[dict[str, Any]], out: Path) -> list[str]:
    """Time series per scenario and bar charts; returns the PNG names written."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print(
            'heave-gym benchmark: matplotlib missing, no plots (pip install "heave_gym[plot]")',
            file=sys.stderr,
        )
        return []
    names: list[str] = []
    seed = config.seeds[0]
    for scenario in config.scenarios:
        fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
        drew = False
        for policy in config.policies:
            path = out / "series" / f"{Cell(policy, scenario, seed).key}.npz"
            if not path.is_file():
                continue
            drew = True
            data = np.load(path)
            t = data["time"]
            line = axes[0].plot(t, data["tool_point"][:, 0], label=f"{policy} x")[0]
            axes[0].plot(t, data["tool_point"][:, 1], color=line.get_color(), ls="--")
            axes[1].plot(t, np.degrees(data["pendulum_angle"]), label=policy)
            axes[2].plot(t, data["platform_heave"], label=policy)
            axes[3].plot(t, data["valve"][:, 0], label=f"{policy} boom")
        if drew:
            ref = np.load(out / "series" / f"{Cell(config.policies[0], scenario, seed).key}.npz")
            axes[0].plot(ref["time"], ref["tool_point_ref"][:, 0], "k:", label="reference x")
            axes[0].plot(ref["time"], ref["tool_point_ref"][:, 1], "k-.", label="reference y")
        axes[0].set_ylabel("tool point, global (m)\n(solid x, dashed y)")
        axes[1].set_ylabel("payload angle q4 (°)")
        axes[2].set_ylabel("platform heave (m)")
        axes[3].set_ylabel("boom spool (-)")
        axes[3].set_xlabel("time (s)")
        for axis in axes:
            axis.grid(alpha=0.3)
        axes[0].legend(fontsize=7, ncol=2)
        axes[1].legend(fontsize=7)
        fig.suptitle(f"Scenario {scenario}, seed {seed}")
        fig.tight_layout()
        name = f"series_{scenario}.png"
        _save_figure(fig, out / name)
        plt.close(fig)
        names.append(name)
    for metric, label, scale, _ in SUMMARY_METRICS[:4] + SUMMARY_METRICS[7:8]:
        fig, axis = plt.subplots(figsize=(9, 4))
        width = 0.8 / len(config.policies)
        for k, policy in enumerate(config.policies):
            stats = [
                summarize(
                    [
                        float(r[metric])
                        for r in records
                        if r["scenario"] == scenario and r["policy"] == policy
                    ]
                )
                for scenario in config.scenarios
            ]
            means = np.array([s["mean"] for s in stats]) * scale
            errors = np.nan_to_num(np.array([s["ci95"] for s in stats]) * scale)
            positions = (
                np.arange(len(config.scenarios)) + (k - (len(config.policies) - 1) / 2) * width
            )
            axis.bar(positions, means, width, yerr=errors, capsize=3, label=policy)
        axis.set_xticks(np.arange(len(config.scenarios)), config.scenarios)
        axis.set_ylabel(label)
        axis.legend(fontsize=8)
        axis.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        name = f"bars_{metric}.png"
        _save_figure(fig, out / name)
        plt.close(fig)
        names.append(name)
    return names


def read_progress(run: Path) -> dict[str, np.ndarray]:
    """Learning-curve columns of a training run folder (NaN where empty).

    Reads ``evaluations.json`` (``agents/train.py``'s periodic evaluations of the agent and
    the analytic baseline) or else an SB3 ``progress.csv``.
    """
    evaluations = run / "evaluations.json" if run.is_dir() else run
    if evaluations.name == "evaluations.json" and evaluations.is_file():
        try:
            history = json.loads(evaluations.read_text())
            return {
                "time/total_timesteps": np.array([float(r["timesteps"]) for r in history]),
                "eval/mean_reward": np.array(
                    [float(r["agent"]["episode_return"]) for r in history]
                ),
                "eval/analytic_mean_reward": np.array(
                    [float(r["analytic"]["episode_return"]) for r in history]
                ),
            }
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise BenchmarkError(
                f"--training-logs {str(run)!r}: unreadable evaluations.json ({error})"
            ) from None
    path = run / "progress.csv" if run.is_dir() else run
    if not path.is_file():
        raise BenchmarkError(
            f"--training-logs {str(run)!r}: no evaluations.json or progress.csv found"
        )
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise BenchmarkError(f"--training-logs {str(run)!r}: progress.csv has no rows")
    columns: dict[str, np.ndarray] = {}
    for key in rows[0]:
        values = []
        for row in rows:
            try:
                values.append(float(row[key]))
            except (TypeError, ValueError):
                values.append(math.nan)
        columns[key] = np.array(values)
    return columns


LEARNING_CURVES = (
    ("eval/mean_reward", "evaluation return (agent)"),
    ("eval/analytic_mean_reward", "evaluation return (analytic, same seeds)"),
    ("rollout/ep_rew_mean", "training episode return"),
)


def _learning_curves(runs: Sequence[Path], out: Path) -> list[str]:
    """One PNG of the learning curves in ``runs``' progress.csv files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axis = plt.subplots(figsize=(9, 4.5))
    drew = False
    for run in runs:
        columns = read_progress(Path(run))
        steps = columns.get("time/total_timesteps")
        if steps is None:
            continue
        for key, label in LEARNING_CURVES:
            values = columns.get(key)
            if values is None:
                continue
            keep = np.isfinite(values) & np.isfinite(steps)
            if keep.any():
                style = "--" if "analytic" in key else "-"
                axis.plot(steps[keep], values[keep], style, label=f"{Path(run).name}: {label}")
                drew = True
    if not drew:
        plt.close(fig)
        return []
    axis.set_xlabel("environment steps")
    axis.set_ylabel("episode return")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7)
    fig.tight_layout()
    name = "learning_curves.png"
    _save_figure(fig, out / name)
    plt.close(fig)
    return [name]


def _save_figure(fig: Any, path: Path) -> None:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    write_atomic(path, buffer.getvalue())


# --- command line -------------------------------------------------------------------------
def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    parser = parser or argparse.ArgumentParser(
        prog="heave-gym benchmark", description=__doc__.splitlines()[0]
    )
    scenarios = list(SCENARIO_OF_ID.values())
    parser.add_argument("--scenarios", nargs="+", default=scenarios, help=f"of {scenarios}")
    parser.add_argument(
        "--policies",
        nargs="+",
        default=None,
        help="none, analytic, analytic-nocomp, a shipped agent's name or a model path "
        "(default: the built-ins and every shipped agent)",
    )
    parser.add_argument(
        "--seeds", nargs="+", type=int, default=list(EVALUATION_SEEDS), help="evaluation seeds"
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    parser.add_argument(
        "--jobs",
        type=int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: the CPU count; results do not depend on it)",
    )
    parser.add_argument(
        "--model", choices=("hydraulic", "kinematic"), default="hydraulic", help="model tier"
    )
    parser.add_argument("--quick", action="store_true", help="one seed only")
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address", default=None, help="Ray cluster address (--executor ray)")
    parser.add_argument(
        "--training-logs",
        nargs="+",
        type=Path,
        default=[],
        help="training run folders (with SB3 progress.csv) to draw learning curves from",
    )
    return parser


def _progress(done: int, total: int) -> None:
    width = 30
    filled = round(width * done / total) if total else width
    end = "\n" if done == total else ""
    print(f"\rbenchmark [{'#' * filled}{'.' * (width - filled)}] {done}/{total}", end=end,
          file=sys.stderr, flush=True)  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``heave-gym benchmark``; returns the exit code."""
    args = build_parser().parse_args(argv)
    if args.policies:
        policies = tuple(args.policies)
    else:
        agents = list(pretrained_agents())
        if agents and importlib.util.find_spec("stable_baselines3") is None:
            print(
                f"heave-gym benchmark: {len(agents)} shipped agents skipped: loading them needs "
                'the rl extra (pip install "heave_gym[rl]")',
                file=sys.stderr,
            )
            agents = []
        policies = (*BUILTIN_POLICIES, *agents)
    seeds = tuple(args.seeds[:1] if args.quick else args.seeds)
    config = BenchmarkConfig(tuple(args.scenarios), policies, seeds, args.model)
    command = ["heave-gym", "benchmark", *(sys.argv[1:] if argv is None else argv)]
    started = time.perf_counter()
    try:
        for run in args.training_logs:
            read_progress(run)  # a bad log stops the run before any rollout
        run_benchmark(
            config,
            args.out,
            args.jobs,
            args.executor,
            args.address,
            _progress,
            command,
            args.training_logs,
        )
    except BenchmarkError as error:
        print(f"heave-gym benchmark: {error}", file=sys.stderr)
        return 2
    print(
        f"wrote {args.out / 'report.md'} ({len(config.cells())} cells, "
        f"{time.perf_counter() - started:.0f} s)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
