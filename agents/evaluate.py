"""Evaluate a saved agent, the analytic controller or the zero action next to the analytic baseline.

``heave-gym evaluate POLICY`` (or ``python agents/evaluate.py POLICY``) rolls POLICY out on each
chosen scenario × seed, all seeds of a scenario in one batch of
:func:`heave_gym.sb3.make_vec_env` (row i seeded with seed i, which reproduces a single
``gym.make`` env reset with that seed step for step), computes the metrics of
:mod:`heave_gym.metrics`, and prints per scenario a table of their mean ± 95 % confidence
half-width over seeds for POLICY and for the analytic controller on the same env settings and
seeds. ``--out file.json`` writes every episode's metrics and the summaries.

POLICY is a model file (``runs/.../model.zip``) or run folder, a shipped agent's name
(``agents/pretrained/<name>``), ``analytic``, ``analytic-nocomp`` or ``none``. A saved agent is
evaluated with the env arguments it was trained with (``env_kwargs`` in the ``metadata.json``
beside the model, e.g. ``action_mode=residual``); ``--env-kwargs`` may change others (the
model tier, sensor noise, randomisation) but not the action mode, which fixes the meaning of
the agent's actions and observations.

The default seeds are the training evaluation seeds (500–504), not the benchmark's
``EVALUATION_SEEDS``, which are kept for ``heave-gym benchmark``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import yaml

__all__ = [
    "BASELINE",
    "TRAIN_EVAL_SEEDS",
    "UsageError",
    "evaluate",
    "json_ready",
    "load_policy",
    "main",
    "package_versions",
    "parse_key_values",
    "restore_env_kwargs",
    "rollout",
    "summarize_metrics",
]

TRAIN_EVAL_SEEDS = (500, 501, 502, 503, 504)
"""Seeds of the evaluations during training and of ``heave-gym evaluate`` by default; disjoint
from :data:`heave_gym.benchmark.EVALUATION_SEEDS`."""

BASELINE = "analytic"
"""The policy every evaluation is compared with: the paper's controller with compensation."""

_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class UsageError(ValueError):
    """Bad input to a training run or an evaluation, reported as one line (exit code 2)."""


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose usage errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see --help)\n")


# --- small shared helpers -------------------------------------------------------------------
def _number_or_value(value: Any) -> Any:
    """``value`` with strings that spell a number read as one (YAML 1.1 reads ``3e-4`` as a
    string); mappings and lists are converted item by item."""
    if isinstance(value, str) and _FLOAT.match(value.strip()):
        try:
            return int(value)
        except ValueError:
            return float(value)
    if isinstance(value, Mapping):
        return {key: _number_or_value(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_number_or_value(item) for item in value]
    return value


def parse_key_values(items: Sequence[str] | None, flag: str) -> dict[str, Any]:
    """``["key=value", ...]`` as a dict, each value read with ``yaml.safe_load``.

    ``action_mode=residual`` gives a string, ``control_hz=25`` an int, ``sensor_noise=false``
    a bool, ``policy_kwargs={net_arch: [64, 64]}`` a mapping; ``3e-4`` a float.

    Raises
    ------
    UsageError
        For an item without ``=`` or with a value YAML cannot read, naming ``flag``.
    """
    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise UsageError(f"{flag} {item!r}: expected key=value")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as error:
            problem = str(error).splitlines()[0]
            raise UsageError(f"{flag} {item!r}: the value is not YAML ({problem})") from None
        out[key] = _number_or_value(value)
    return out


def json_ready(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python values, and inf/NaN as the strings
    ``"inf"``, ``"-inf"``, ``"nan"`` (JSON has no such numbers; ``float()`` reads them back)."""
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, Mapping):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, Path):
        return str(value)
    return value


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a training or evaluation result depends on."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in (
        "heave_gym",
        "gymnasium",
        "numpy",
        "numba",
        "scipy",
        "stable-baselines3",
        "sb3-contrib",
        "torch",
        "tensorboard",
        "pyyaml",
    ):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            continue
    return out


def jsonable_env_kwargs(env_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """Env arguments as JSON: a :class:`~heave_gym.envs.Scenario` as its fields, a path to a
    scenario or parameter file made absolute, dataclasses as dicts."""
    from dataclasses import asdict, is_dataclass

    from heave_gym.envs import Scenario

    out: dict[str, Any] = {}
    for key, value in env_kwargs.items():
        if isinstance(value, Scenario):
            value = {"__scenario__": value.model_dump(mode="json")}
        elif is_dataclass(value) and not isinstance(value, type):
            value = asdict(value)
        elif key in ("scenario", "params") and isinstance(value, (str, Path)):
            path = Path(value)
            value = str(path.resolve()) if path.suffix and path.exists() else str(value)
        out[key] = json_ready(value)
    return out


def restore_env_kwargs(data: Mapping[str, Any] | None) -> dict[str, Any]:
    """Env arguments as constructor values: those stored by :func:`jsonable_env_kwargs`, or
    read from a command line (``randomize_ranges`` given as a mapping of ranges).

    Raises
    ------
    TypeError, ValueError
        For a ``randomize_ranges`` mapping with unknown keys or bad ranges.
    """
    from heave_gym.envs import RandomizationRanges, Scenario

    out: dict[str, Any] = {}
    for key, value in (data or {}).items():
        if isinstance(value, Mapping) and "__scenario__" in value:
            value = Scenario.model_validate(value["__scenario__"])
        elif key == "randomize_ranges" and isinstance(value, Mapping):
            value = RandomizationRanges(**{name: tuple(pair) for name, pair in value.items()})
        out[key] = value
    return out


# --- rollouts -------------------------------------------------------------------------------
class ZeroPolicy:
    """The zero action for a batch of observations (the crane holds its joints still)."""

    def __init__(self, action_dim: int) -> None:
        self.action_dim = int(action_dim)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        shape = (self.action_dim,) if obs.ndim == 1 else (obs.shape[0], self.action_dim)
        return np.zeros(shape, dtype=np.float32), state


def rollout(
    policy: Any,
    venv: Any,
    seeds: Sequence[int],
    deterministic: bool = True,
    max_steps: int | None = None,
) -> list[Any]:
    """One episode per row of ``venv``, row i reset with ``seeds[i]``; a list of
    :class:`heave_gym.metrics.Episode`, as :func:`heave_gym.metrics.record_episode` records
    them (one row per step, the values after the step).

    Parameters
    ----------
    policy
        Anything with SB3's ``predict`` that takes a batch ``(n, n_obs)``; told
        ``episode_start`` True on each row's first step.
    venv
        A :class:`heave_gym.sb3.HeaveCraneSB3VecEnv` (or a wrapper of one) of ``len(seeds)``
        rows. Rows that have ended keep stepping (their steps are not recorded) until every
        row has.
    seeds
        One seed per row.
    deterministic
        Passed to ``predict``.
    max_steps
        Stop recording a row after this many steps (None: at its episode end).
    """
    from heave_gym.metrics import Episode

    base = venv.unwrapped
    n = base.num_envs
    if len(seeds) != n:
        raise ValueError(f"seeds of length {len(seeds)}: expected one per row ({n})")
    if max_steps is not None and not (isinstance(max_steps, int) and max_steps >= 1):
        raise ValueError(f"max_steps = {max_steps!r}: expected None or a positive integer")
    base.set_seeds(list(seeds))
    observation = venv.reset()
    limits = np.asarray(base.task.rig.joint_limits.as_list(), dtype=np.float64)
    infos: list[list[dict[str, Any]]] = [[] for _ in range(n)]
    rewards: list[list[float]] = [[] for _ in range(n)]
    actions: list[list[np.ndarray]] = [[] for _ in range(n)]
    ends = [(False, False)] * n
    live = np.ones(n, dtype=bool)
    starts = np.ones(n, dtype=bool)
    state: Any = None
    while live.any():
        action, state = policy.predict(
            observation, state=state, episode_start=starts, deterministic=deterministic
        )
        action = np.asarray(action)
        observation, _, dones, step_infos = venv.step(action)
        step_rewards = base.last_rewards  # float64, as the single env reports them
        for row in np.flatnonzero(live):
            info = step_infos[row]
            infos[row].append(info)
            rewards[row].append(float(step_rewards[row]))
            actions[row].append(action[row])
            if dones[row]:
                truncated = bool(info["TimeLimit.truncated"])
                ends[row] = (not truncated, truncated)
                live[row] = False
            elif max_steps is not None and len(infos[row]) >= max_steps:
                live[row] = False
        starts = dones
    return [
        Episode.from_steps(infos[row], rewards[row], actions[row], limits, *ends[row])
        for row in range(n)
    ]


def evaluate(
    policy: Any | Callable[[Any], Any],
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    seeds: Sequence[int],
    deterministic: bool = True,
    max_steps: int | None = None,
) -> list[Any]:
    """Metrics (:class:`heave_gym.metrics.EpisodeMetrics`) of one episode per seed.

    ``policy`` has ``predict``, or is a callable that builds one from the vector env (e.g.
    ``lambda venv: AnalyticController(venv.unwrapped.task)``).
    """
    from heave_gym.metrics import episode_metrics
    from heave_gym.sb3 import make_vec_env

    if not seeds:
        raise ValueError("seeds: expected at least one seed")
    venv = make_vec_env(env_id, len(seeds), monitor=False, **dict(env_kwargs or {}))
    try:
        if not hasattr(policy, "predict") and callable(policy):
            policy = policy(venv)
        episodes = rollout(policy, venv, seeds, deterministic, max_steps)
    finally:
        venv.close()
    return [episode_metrics(episode) for episode in episodes]


def summarize_metrics(metrics: Sequence[Any]) -> dict[str, dict[str, float]]:
    """Per metric: mean, 95 % confidence half-width (Student t) and count over episodes, as
    :func:`heave_gym.benchmark.summarize` computes them (non-finite values left out)."""
    from heave_gym.benchmark import summarize

    rows = [m.as_dict() for m in metrics]
    return {name: summarize([float(row[name]) for row in rows]) for name in rows[0]}


def analytic_factory(compensation: bool = True) -> Callable[[Any], Any]:
    """Builds the analytic controller for a vector env (the baseline with compensation)."""

    def build(venv: Any) -> Any:
        from heave_gym.controllers import AnalyticController

        return AnalyticController(venv.unwrapped.task, compensation=compensation)

    return build


def load_policy(name: str) -> tuple[Any, dict[str, Any], str]:
    """The policy ``name`` stands for: ``(policy or factory, metadata, label)``.

    ``analytic`` / ``analytic-nocomp`` / ``none`` give a factory taking the vector env; a
    shipped agent's name or a model path gives the loaded SB3 model and its metadata.

    Raises
    ------
    UsageError
        For a name that is none of these or a file that does not load.
    """
    if name == "analytic":
        return analytic_factory(True), {}, name
    if name == "analytic-nocomp":
        return analytic_factory(False), {}, name
    if name == "none":
        return (lambda venv: ZeroPolicy(venv.unwrapped.task.action_dim)), {}, name
    from heave_gym.benchmark import pretrained_agents
    from heave_gym.sb3 import load_model

    agents = pretrained_agents()
    path = agents.get(name, Path(name))
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise UsageError(
            f"policy {name!r}: not a model file, a run folder with model.zip, a shipped agent "
            f"({sorted(agents)}), 'analytic', 'analytic-nocomp' or 'none'"
        )
    try:
        model, metadata = load_model(path)
    except ValueError as error:
        raise UsageError(str(error)) from None
    return model, metadata, str(path)


def env_kwargs_for(
    metadata: Mapping[str, Any], overrides: Mapping[str, Any], name: str
) -> dict[str, Any]:
    """The env arguments to evaluate a saved agent with: those it was trained with
    (``metadata["env_kwargs"]``, without ``scenario``: the evaluation chooses it), then
    ``overrides``; the action mode may not change.

    Raises
    ------
    UsageError
        If ``overrides`` changes the agent's action mode or sets ``scenario``.
    """
    if "scenario" in overrides:
        raise UsageError(
            "--env-kwargs scenario=...: choose scenarios with --scenarios (A, B, C, SeaState)"
        )
    trained = restore_env_kwargs(metadata.get("env_kwargs"))
    trained.pop("scenario", None)
    trained_mode = trained.get("action_mode", "toolpoint_velocity")
    if metadata and overrides.get("action_mode", trained_mode) != trained_mode:
        raise UsageError(
            f"--env-kwargs action_mode={overrides['action_mode']}: {name} was trained with "
            f"action_mode={trained_mode!r} (its metadata.json); its actions mean nothing in "
            "another mode"
        )
    return {**trained, **overrides}


def _check_spaces(model: Any, venv_env_id: str, env_kwargs: Mapping[str, Any], name: str) -> None:
    from heave_gym.sb3 import make_vec_env

    venv = make_vec_env(venv_env_id, 1, monitor=False, **dict(env_kwargs))
    for space in ("observation_space", "action_space"):
        want = getattr(venv, space).shape
        got = getattr(model, space).shape
        if want != got:
            raise UsageError(
                f"policy {name!r}: its {space} has shape {got}, the env with env_kwargs "
                f"{dict(env_kwargs)} has {want}; pass the env arguments it was trained with "
                "(--env-kwargs action_mode=...)"
            )


# --- the command ----------------------------------------------------------------------------
def _format(value: float, scale: float) -> str:
    if not math.isfinite(value):
        return "∞" if value > 0 else "–"
    scaled = value * scale
    return f"{scaled:.3g}" if abs(scaled) < 1000 else f"{scaled:.0f}"


def format_table(summaries: Mapping[str, Mapping[str, Mapping[str, float]]]) -> str:
    """A Markdown table of the benchmark's summary metrics, one row per policy label."""
    from heave_gym.benchmark import SUMMARY_METRICS

    lines = [
        "| policy | " + " | ".join(label for _, label, _, _ in SUMMARY_METRICS) + " |",
        "|" + "---|" * (len(SUMMARY_METRICS) + 1),
    ]
    for label, summary in summaries.items():
        cells = []
        for name, _, scale, _ in SUMMARY_METRICS:
            stats = summary[name]
            text = _format(stats["mean"], scale)
            if math.isfinite(stats["ci95"]):
                text += f" ± {_format(stats['ci95'], scale)}"
            cells.append(text)
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def build_parser(prog: str = "heave-gym evaluate") -> argparse.ArgumentParser:
    parser = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument(
        "policy",
        help="model .zip or run folder, shipped agent name, analytic, analytic-nocomp or none",
    )
    parser.add_argument(
        "--scenarios", nargs="+", default=None, help="of A B C SeaState (default: all)"
    )
    parser.add_argument(
        "--seeds", nargs="+", type=int, default=list(TRAIN_EVAL_SEEDS), help="episode seeds"
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="env arguments over the agent's own (e.g. model=kinematic sensor_noise=false)",
    )
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON")
    parser.add_argument("--max-steps", type=int, default=None, help="cap each episode's steps")
    parser.add_argument(
        "--stochastic", action="store_true", help="sample the agent's actions (default: mean)"
    )
    parser.add_argument(
        "--no-baseline", action="store_true", help="do not evaluate the analytic baseline"
    )
    return parser


def run_evaluation(
    policy_name: str,
    scenarios: Sequence[str] | None = None,
    seeds: Sequence[int] = TRAIN_EVAL_SEEDS,
    env_kwargs: Mapping[str, Any] | None = None,
    max_steps: int | None = None,
    deterministic: bool = True,
    baseline: bool = True,
    command: Sequence[str] | None = None,
) -> dict[str, Any]:
    """Evaluate ``policy_name`` (and the baseline) on ``scenarios`` × ``seeds``; the results
    document that ``--out`` writes (see the module docstring)."""
    from heave_gym.benchmark import git_commit
    from heave_gym.envs import ENV_IDS

    names = list(scenarios) if scenarios else list(ENV_IDS)
    unknown = [s for s in names if s not in ENV_IDS]
    if unknown:
        raise UsageError(f"--scenarios {unknown}: expected some of {list(ENV_IDS)}")
    if not seeds:
        raise UsageError("--seeds: expected at least one seed")
    if max_steps is not None and max_steps < 1:
        raise UsageError(f"--max-steps {max_steps}: expected a positive number of steps")
    policy, metadata, label = load_policy(policy_name)
    try:
        overrides = restore_env_kwargs(env_kwargs)
    except (TypeError, ValueError) as error:
        raise UsageError(f"--env-kwargs {dict(env_kwargs or {})}: {error}") from None
    kwargs = env_kwargs_for(metadata, overrides, policy_name)
    labels = [label] + ([BASELINE] if baseline and label != BASELINE else [])
    try:
        if hasattr(policy, "predict"):
            _check_spaces(policy, ENV_IDS[names[0]], kwargs, policy_name)
    except (TypeError, ValueError) as error:
        raise UsageError(str(error)) from None
    results: dict[str, Any] = {}
    for scenario in names:
        env_id = ENV_IDS[scenario]
        results[scenario] = {}
        for which in labels:
            runner = policy if which == label else analytic_factory(True)
            try:
                metrics = evaluate(runner, env_id, kwargs, seeds, deterministic, max_steps)
            except (TypeError, ValueError) as error:
                raise UsageError(f"{env_id} with env_kwargs {kwargs}: {error}") from None
            results[scenario][which] = {
                "summary": summarize_metrics(metrics),
                "episodes": [
                    {"seed": seed, **m.as_dict()} for seed, m in zip(seeds, metrics, strict=True)
                ],
            }
    return {
        "policy": label,
        "algo": metadata.get("algo"),
        "trained_env_id": metadata.get("env_id"),
        "env_kwargs": jsonable_env_kwargs(kwargs),
        "scenarios": names,
        "seeds": list(seeds),
        "deterministic": deterministic,
        "max_steps": max_steps,
        "results": results,
        "command": list(command) if command is not None else None,
        "git_commit": git_commit(),
        "versions": package_versions(),
    }


def main(argv: Sequence[str] | None = None, prog: str = "heave-gym evaluate") -> int:
    """Entry point of ``heave-gym evaluate``; returns the exit code."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(args_list)
    try:
        env_kwargs = parse_key_values(args.env_kwargs, "--env-kwargs")
        document = run_evaluation(
            args.policy,
            args.scenarios,
            args.seeds,
            env_kwargs,
            args.max_steps,
            deterministic=not args.stochastic,
            baseline=not args.no_baseline,
            command=[*prog.split(), *args_list],
        )
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    for scenario, by_policy in document["results"].items():
        print(
            f"\n## Scenario {scenario}: seeds {document['seeds']}, env_kwargs "
            f"{document['env_kwargs']}\n"
        )
        print(format_table({label: entry["summary"] for label, entry in by_policy.items()}))
    if args.out is not None:
        from heave_gym.benchmark import write_atomic

        write_atomic(args.out, json.dumps(json_ready(document), indent=1).encode())
        print(f"\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(prog="agents/evaluate.py"))
