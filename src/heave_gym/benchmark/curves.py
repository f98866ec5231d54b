"""Learning curves of training runs against env steps and CPU time, with the references drawn:
``heave-gym curves RUN_DIR... --out curves.png``.

A run folder of ``heave-gym train`` holds ``evaluations.json`` (every periodic evaluation: env
steps, the CPU time of learning, means over the evaluation seeds of every metric of the agent
and of the analytic baseline) and ``metadata.json`` (env id, env arguments, evaluation seeds).
For each env id the figure has two rows, the evaluation return and the scenario's primary
metric (``primary_metric`` of its YAML file), and two columns, against env steps and against
the CPU time of learning (the protocol's budget clock, docs/protocol.md §2): one line per run,
a colour per policy (its training runs ``<name>_s0..``), a line style per run. The analytic
baseline and ``lqr-kf`` (the model-based reference) are horizontal lines at their means over
the same evaluation seeds on the same env, rolled out here
(:func:`reference_levels`), so they hold for runs whose logs predate ``lqr-kf``.

``--at SECONDS ...`` also prints, per policy (its runs grouped as the benchmark groups them) and
for each CPU time of learning given, the mean and range over its runs of the evaluation
return of each run's model at that time (its last evaluation at or before it) and of the best
one so far (the model a run would ship then): two configs' curves compared at equal CPU
(:func:`curve_table`).

A run whose log records no CPU time (before the field existed) is drawn against env steps
only. The data (:func:`read_run`, :func:`reference_levels`) is apart from the drawing
(:func:`curves_figure`), and is what the tests check.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.evaluation import (
    BASELINE,
    TRAIN_EVAL_SEEDS,
    UsageError,
    builtin_factory,
    evaluate,
    restore_env_kwargs,
)
from heave_gym.evaluation.statistics import metric_info

__all__ = [
    "REFERENCES",
    "RETURN",
    "RunCurve",
    "build_parser",
    "curve_table",
    "curves_figure",
    "main",
    "read_run",
    "reference_levels",
]

REFERENCES = (BASELINE, "lqr-kf")
"""The built-in controllers drawn as horizontal lines: the paper's controller (the baseline)
and the model-based reference."""
RETURN = "episode_return"
"""The return's name among the metrics of an evaluation record."""


@dataclass(frozen=True)
class RunCurve:
    """One training run's learning curve (evaluations in the order of their env steps).

    Attributes
    ----------
    label : str
        The run's name: its folder's, or ``<parent>_s<k>`` for ``heave-gym train --seeds``'s
        ``<parent>/seed_<k>`` folders, so that a policy's runs group as ``<name>_s<k>``.
    env_id : str
        The env the run trained and was evaluated on.
    env_kwargs : dict
        Its env arguments (as restored from ``metadata.json``).
    seeds : tuple of int
        The evaluation seeds.
    primary_metric : str
        The scenario's primary metric (a field of :class:`heave_gym.metrics.EpisodeMetrics`).
    timesteps : numpy.ndarray
        Env steps (all rows) at each evaluation.
    cpu_time : numpy.ndarray
        CPU time of learning (s) at each evaluation, over all the run's sessions; NaN in logs
        written before it was recorded.
    returns, primary : numpy.ndarray
        The agent's mean evaluation return and mean primary metric (SI) over the seeds.
    logged_baseline : numpy.ndarray
        The analytic baseline's mean return as the run logged it (its plant at the time).
    """

    label: str
    env_id: str
    env_kwargs: dict[str, Any]
    seeds: tuple[int, ...]
    primary_metric: str
    timesteps: np.ndarray
    cpu_time: np.ndarray
    returns: np.ndarray
    primary: np.ndarray
    logged_baseline: np.ndarray

    @property
    def has_cpu_time(self) -> bool:
        """Whether every evaluation records the CPU time of learning."""
        return bool(len(self.cpu_time)) and bool(np.isfinite(self.cpu_time).all())


def _label(run: Path) -> str:
    name = run.name
    if name.startswith("seed_") and name[5:].isdigit():
        return f"{run.parent.name}_s{name[5:]}"
    return name


def _read_json(path: Path, what: str) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise UsageError(f"{str(path.parent)!r}: no {what} (not a heave-gym train run)") from None
    except (OSError, ValueError) as error:
        raise UsageError(f"{str(path)!r}: not readable as JSON ({error})") from None


def read_run(run: str | Path) -> RunCurve:
    """The learning curve of a ``heave-gym train`` run folder.

    Raises
    ------
    UsageError
        For a folder without ``evaluations.json`` or ``metadata.json``, unreadable files, an
        evaluation without the return or the primary metric, or none at all.
    """
    from heave_gym.envs import load_scenario
    from heave_gym.sb3 import env_spec

    run = Path(run)
    metadata = _read_json(run / "metadata.json", "metadata.json")
    history = _read_json(run / "evaluations.json", "evaluations.json")
    if not isinstance(metadata, dict) or "env_id" not in metadata:
        raise UsageError(f"{str(run / 'metadata.json')!r}: expected a run's metadata (env_id)")
    if not isinstance(history, list) or not history:
        raise UsageError(f"{str(run / 'evaluations.json')!r}: no evaluation recorded yet")
    env_id = str(metadata["env_id"])
    env_kwargs = restore_env_kwargs(metadata.get("env_kwargs") or {})
    try:  # the run's own scenario (a name, a YAML file) over its env id's
        scenario = env_kwargs.get("scenario", env_spec(env_id).kwargs.get("scenario"))
        primary_metric = load_scenario(scenario).primary_metric
    except ValueError as error:
        raise UsageError(f"{str(run)!r}: {error}") from None
    history = sorted(history, key=lambda record: record["timesteps"])

    def column(who: str, name: str) -> np.ndarray:
        try:
            return np.array([float(record[who][name]) for record in history])
        except (KeyError, TypeError, ValueError):
            raise UsageError(
                f"{str(run / 'evaluations.json')!r}: an evaluation without {who}.{name}"
            ) from None

    cpu = [record.get("learning_cpu_time") for record in history]
    return RunCurve(
        label=_label(run),
        env_id=env_id,
        env_kwargs=env_kwargs,
        seeds=tuple(int(s) for s in (metadata.get("eval_seeds") or TRAIN_EVAL_SEEDS)),
        primary_metric=primary_metric,
        timesteps=np.array([float(record["timesteps"]) for record in history]),
        cpu_time=np.array([math.nan if value is None else float(value) for value in cpu]),
        returns=column("agent", RETURN),
        primary=column("agent", primary_metric),
        logged_baseline=column("analytic", RETURN),
    )


def curve_table(curves: Sequence[RunCurve], at: Sequence[float]) -> list[dict[str, Any]]:
    """Per policy (``<name>_s<k>`` runs grouped, :func:`heave_gym.benchmark.summary.run_groups`)
    and CPU time ``t`` (s) of ``at``: the runs' evaluation return at ``t`` (each run's last
    evaluation at or before ``t``) and best so far (its best evaluation at or before ``t``),
    mean, min and max over the runs that have an evaluation by ``t`` (``runs``; a run without
    CPU times in its log counts in none).

    Raises
    ------
    UsageError
        For a CPU time that is negative or not finite.
    """
    from heave_gym.benchmark.summary import run_groups

    for t in at:
        if not (math.isfinite(t) and t >= 0):
            raise UsageError(f"--at {t!r}: expected CPU times of learning >= 0 s")
    by_label = {curve.label: curve for curve in curves}
    rows: list[dict[str, Any]] = []
    for policy, labels in run_groups(list(by_label)).items():
        for t in at:
            now, best = [], []
            for label in labels:
                curve = by_label[label]
                seen = curve.returns[np.isfinite(curve.cpu_time) & (curve.cpu_time <= t)]
                if len(seen):
                    now.append(float(seen[-1]))
                    best.append(float(seen.max()))
            row: dict[str, Any] = {"policy": policy, "cpu_time": float(t), "runs": len(now)}
            for name, values in (("return", now), ("best_return", best)):
                row[name] = float(np.mean(values)) if values else math.nan
                row[f"{name}_min"] = min(values) if values else math.nan
                row[f"{name}_max"] = max(values) if values else math.nan
            rows.append(row)
    return rows


def reference_levels(
    env_id: str, env_kwargs: Mapping[str, Any], seeds: Sequence[int], metrics: Sequence[str]
) -> dict[str, dict[str, float]]:
    """Per reference controller (:data:`REFERENCES`), the mean of each of ``metrics`` (SI)
    over one deterministic episode per seed on ``env_id`` with ``env_kwargs``
    (:func:`heave_gym.evaluation.evaluate`: the batched rollout of the training's evaluation,
    one row per seed)."""
    levels: dict[str, dict[str, float]] = {}
    for name in REFERENCES:
        rows = [m.as_dict() for m in evaluate(builtin_factory(name), env_id, env_kwargs, seeds)]
        levels[name] = {m: float(np.mean([float(row[m]) for row in rows])) for m in metrics}
    return levels


def _reference_key(curve: RunCurve) -> tuple[str, str, tuple[int, ...]]:
    return curve.env_id, json.dumps(curve.env_kwargs, sort_keys=True, default=str), curve.seeds


def curves_figure(
    curves: Sequence[RunCurve],
    references: Mapping[tuple[str, str, tuple[int, ...]], Mapping[str, Mapping[str, float]]],
    out: Path,
) -> Path:
    """Draw ``curves`` (see the module docstring) with ``references`` (per
    :func:`_reference_key` of a run, :func:`reference_levels`) into the PNG ``out``."""
    from heave_gym.benchmark.plots import (
        REFERENCE_COLOURS,
        PolicyStyles,
        _pyplot,
        _title,
        save_figure,
    )

    plt = _pyplot()
    if plt is None:
        raise UsageError('matplotlib is not installed (pip install "heave_gym[plot]")')
    styles = PolicyStyles([curve.label for curve in curves])
    env_ids = list(dict.fromkeys(curve.env_id for curve in curves))
    fig, axes = plt.subplots(2 * len(env_ids), 2, figsize=(12, 3.4 * 2 * len(env_ids) + 0.8),
                             squeeze=False, layout="constrained")  # fmt: skip
    for block, env_id in enumerate(env_ids):
        mine = [curve for curve in curves if curve.env_id == env_id]
        metric = mine[0].primary_metric
        info = metric_info(metric)
        rows = ((RETURN, "evaluation return (-)", 1.0), (metric, info.label, info.scale))
        for row, (name, label, scale) in enumerate(rows):
            for col, x_label in enumerate(("environment steps", "CPU time of learning (s)")):
                axis = axes[2 * block + row, col]
                for curve in mine:
                    x = curve.timesteps if col == 0 else curve.cpu_time
                    y = curve.returns if name == RETURN else curve.primary * scale
                    if col == 1 and not curve.has_cpu_time:
                        continue
                    style = styles(curve.label)
                    axis.plot(x, y, color=style["color"], linestyle=style["linestyle"],
                              marker=style["marker"], markersize=3, label=curve.label)  # fmt: skip
                drawn = set()
                for curve in mine:
                    for ref, values in references[_reference_key(curve)].items():
                        level = values[name] * scale
                        if (ref, level) in drawn:
                            continue
                        drawn.add((ref, level))
                        axis.axhline(level, color=REFERENCE_COLOURS[ref], linestyle="--",
                                     linewidth=1.2, label=f"{ref} (same seeds)")  # fmt: skip
                if col == 1 and not any(curve.has_cpu_time for curve in mine):
                    axis.text(0.5, 0.5, "no CPU time in the logs", ha="center",
                              va="center", transform=axis.transAxes)  # fmt: skip
                if name == metric:  # a swing that falls by decades: a log axis
                    values = np.concatenate([curve.primary for curve in mine])
                    if values.min() > 0 and values.max() / values.min() > 20:
                        axis.set_yscale("log")
                axis.set_xlabel(x_label)
                axis.set_ylabel(label)
                axis.set_title(f"{env_id}: {label.split(' (')[0]} against {x_label.split(' (')[0]}",
                               fontsize=9)  # fmt: skip
                axis.grid(alpha=0.3)
                axis.legend(fontsize=7, loc="best")
    seeds = sorted({seed for curve in curves for seed in curve.seeds})
    _title(fig, "Learning curves: deterministic evaluation on seeds "
           f"{', '.join(map(str, seeds))} (never trained on), one line per training run; "
           "dashed: the references on the same seeds")  # fmt: skip
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_figure(fig, out)
    plt.close(fig)
    return out


def build_parser(prog: str = "heave-gym curves") -> argparse.ArgumentParser:
    """The options of ``heave-gym curves``."""
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN_DIR",
                        help="heave-gym train run folders, each with its evaluations.json and "
                        "metadata.json")  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("learning_curves.png"),
                        help="the PNG to write (default: %(default)s)")  # fmt: skip
    parser.add_argument(
        "--at", type=float, nargs="+", default=[], metavar="SECONDS",
        help="also print each policy's evaluation return (now and best so far; mean [min, max] "
        "over its runs) at these CPU times of learning (s; default: none, the figure only)",
    )  # fmt: skip
    return parser


def main(argv: Sequence[str] | None = None, prog: str = "heave-gym curves") -> int:
    """Entry point of ``heave-gym curves``; returns the exit code."""
    args = build_parser(prog).parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        curves = [read_run(run) for run in args.runs]
        references = {}
        for curve in curves:
            key = _reference_key(curve)
            if key not in references:
                references[key] = reference_levels(curve.env_id, curve.env_kwargs, curve.seeds,
                                                   (RETURN, curve.primary_metric))  # fmt: skip
            logged = float(np.mean(curve.logged_baseline))
            now = references[key][BASELINE][RETURN]
            if not math.isclose(logged, now, rel_tol=1e-6, abs_tol=1e-6):
                print(f"{prog}: note: {curve.label} logged the analytic baseline's return as "
                      f"{logged:.6g}, {now:.6g} on today's env: it trained on another plant "
                      "or reward", file=sys.stderr)  # fmt: skip
        table = curve_table(curves, args.at)
        path = curves_figure(curves, references, args.out)
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    for curve in curves:
        ref = references[_reference_key(curve)]
        info = metric_info(curve.primary_metric)
        last = (f"{curve.label}: {int(curve.timesteps[-1])} steps, "
                + (f"{curve.cpu_time[-1]:.0f} CPU s, " if curve.has_cpu_time else "")
                + f"return {curve.returns[-1]:.1f}, {curve.primary_metric} "
                f"{curve.primary[-1] * info.scale:.4g} {info.unit}")  # fmt: skip
        levels = "; ".join(f"{name} {values[RETURN]:.1f}, "
                           f"{values[curve.primary_metric] * info.scale:.4g} {info.unit}"
                           for name, values in ref.items())  # fmt: skip
        print(f"{last} (last evaluation) | {levels}")
    for row in table:
        cells = [f"{row[name]:.1f} [{row[name + '_min']:.1f}, {row[name + '_max']:.1f}]"
                 for name in ("return", "best_return")]  # fmt: skip
        print(f"{row['policy']} at {row['cpu_time']:g} CPU s ({row['runs']} runs): return "
              f"{cells[0]}, best so far {cells[1]}")  # fmt: skip
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
