"""Demonstrations as Minari datasets: ``heave-gym dataset`` (docs/training.md, "Demonstrations").

One dataset per policy × scenario × split: every episode of a built-in controller
(:data:`DATASET_POLICIES`, the paper's ``analytic`` controller and the model-based reference
``lqr-kf``) on one scenario and one robustness split (``configs/splits.yaml``), one episode per
seed, recorded through the batched env (:func:`heave_gym.sb3.make_vec_env`, row i seeded
``seeds[i]``, which reproduces ``gym.make(...).reset(seed=seeds[i])`` step for step) and
written in Minari's format (the Farama Foundation's standard for offline RL, extra
``datasets``). The id is ``heave_gym/<scenario>-<policy>-<split>-v<version>``, e.g.
``heave_gym/ScenarioA-analytic-nominal-v0`` (:func:`dataset_id`).

Each dataset holds, per episode, the T + 1 observations (reset included, float32 as the env
emits them), the T actions the policy took (float32, in [-1, 1]), the T rewards (float64, the
env's own), the termination and truncation flags, the episode's seed and, as infos, a few true
values (:data:`INFO_KEYS`); its metadata the env
spec (the registered id with the split's env arguments, so ``dataset.recover_environment()``
builds the env the data came from), and under ``heave_gym`` the policy, scenario, split, seeds,
env arguments, the env's identity (:func:`heave_gym.evaluation.env_identity`), the package
version and git commit, and each episode's primary metric and drawn plant parameters.

A dataset is written under ``--out`` (default: Minari's own folder, ``$MINARI_DATASETS_PATH``
or ``~/.minari/datasets``) into a staging folder first and renamed into place whole, so a
reader finds the dataset complete or not at all; an existing dataset is never replaced unless
``--overwrite`` says so. The held-out evaluation seeds (``HELD_OUT_SEEDS``, 1000–1019) are
refused: a policy cloned from a dataset must still be evaluated on seeds it never saw.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnvWrapper

from heave_gym.evaluation import (
    HELD_OUT_SEEDS,
    UsageError,
    builtin_factory,
    check_seeds,
    env_identity,
    git_commit,
    jsonable_env_kwargs,
    output_problem,
)
from heave_gym.evaluation.splits import load_splits, split_env_kwargs
from heave_gym.rl.common import OneLineParser, parse_key_values

__all__ = [
    "DATASET_NAMESPACE",
    "DATASET_POLICIES",
    "DEFAULT_SEEDS",
    "INFO_KEYS",
    "Demonstrations",
    "RecordedEpisode",
    "dataset_id",
    "datasets_root",
    "load_demonstrations",
    "main",
    "record_episodes",
    "write_dataset",
]

DATASET_NAMESPACE = "heave_gym"
"""Minari namespace of every dataset this module writes."""
DATASET_POLICIES = ("analytic", "lqr-kf")
"""The teachers: the paper's controller with compensation and the model-based reference
(full-state LQR with a Kalman filter), :data:`heave_gym.evaluation.BUILTIN_POLICIES`."""
DEFAULT_SEEDS = tuple(range(20))
"""Seeds of ``heave-gym dataset`` without ``--seeds``: 0–19, one episode each, clear of the
held-out 1000–1019 and of the evaluations during training (500–504)."""
INFO_KEYS = ("time", "tool_point", "tool_point_ref", "pendulum_angle", "q", "cost")
"""The env's ``info`` entries a dataset keeps per step (T + 1 rows, the reset's first; true,
noise-free values, float64): time (s), tool point and its reference (m, global frame), the
payload angle q4 (rad), the joints q1, q2 (rad), q3 (m), q4 (rad) and the step's cost (-), so
the metrics can be computed from a dataset offline."""
_MINARI_HINT = 'pip install "heave_gym[datasets]" (minari 0.5, Python >= 3.11)'


def _minari() -> Any:
    try:
        import minari
    except ImportError as error:
        message = f"Minari datasets need the datasets extra: {_MINARI_HINT} ({error})"
        raise UsageError(message) from None
    return minari


def _scenario_stem(scenario: str) -> str:
    """``ScenarioA`` for ``A``: the registered env id without ``HeaveCrane-`` and ``-v0``."""
    from heave_gym.envs import ENV_IDS

    return ENV_IDS[scenario].removeprefix("HeaveCrane-").rsplit("-v", 1)[0]


def dataset_id(scenario: str, policy: str, split: str, version: int = 0) -> str:
    """The Minari id of a dataset, e.g. ``heave_gym/ScenarioA-analytic-nominal-v0``.

    Raises
    ------
    UsageError
        For an unknown scenario, policy or split, or a negative version.
    """
    from heave_gym.envs import ENV_IDS

    if scenario not in ENV_IDS:
        raise UsageError(f"--scenarios {scenario!r}: expected some of {list(ENV_IDS)}")
    if policy not in DATASET_POLICIES:
        raise UsageError(f"--policies {policy!r}: expected some of {list(DATASET_POLICIES)}")
    splits = load_splits()
    if split not in splits:
        raise UsageError(f"--splits {split!r}: expected some of {list(splits)}")
    if isinstance(version, bool) or not isinstance(version, int) or version < 0:
        raise UsageError(f"--version {version!r}: expected an integer >= 0")
    return f"{DATASET_NAMESPACE}/{_scenario_stem(scenario)}-{policy}-{split}-v{version}"


def datasets_root(out: str | Path | None = None) -> Path:
    """Where datasets are written and read: ``out``, else Minari's own folder
    (``$MINARI_DATASETS_PATH``, else ``~/.minari/datasets``)."""
    if out is not None:
        return Path(out)
    configured = os.environ.get("MINARI_DATASETS_PATH")
    return Path(configured) if configured else Path.home() / ".minari" / "datasets"


# --- recording ------------------------------------------------------------------------------
@dataclass(frozen=True)
class RecordedEpisode:
    """One episode as a dataset holds it.

    Attributes
    ----------
    seed : int
        The reset seed.
    observations : (T + 1, n_obs) float32 ndarray
        The reset observation, then the observation after each step (the terminal one last).
    actions : (T, n_act) float32 ndarray
        The actions passed to ``step``.
    rewards : (T,) float64 ndarray
        The env's rewards.
    terminations, truncations : (T,) bool ndarray
        Set on the last step only, as the episode ended.
    infos : dict of (T + 1, ...) float64 ndarrays
        The :data:`INFO_KEYS` at the reset and after each step.
    randomized : dict or None
        The plant parameters drawn for the episode ``{path: value}`` (SI), None without
        randomisation.
    primary : float
        The scenario's primary metric of the episode (its unit: ``metric_info``).
    """

    seed: int
    observations: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    terminations: np.ndarray
    truncations: np.ndarray
    infos: dict[str, np.ndarray]
    randomized: dict[str, float] | None
    primary: float


class _ObservationRecorder(VecEnvWrapper):
    """Keeps every row's observations and the :data:`INFO_KEYS` of its infos: the reset
    ones, then each step's (the terminal observation where a row ended, not the next
    episode's first), and each row's drawn parameters (``info["randomized"]`` at reset)."""

    def __init__(self, venv: Any) -> None:
        super().__init__(venv)
        self.observations: list[list[np.ndarray]] = [[] for _ in range(venv.num_envs)]
        self.infos: list[list[dict[str, Any]]] = [[] for _ in range(venv.num_envs)]
        self.randomized: list[dict[str, float] | None] = [None] * venv.num_envs

    def reset(self) -> np.ndarray:
        observation = self.venv.reset()
        for row, value in enumerate(observation):
            info = self.venv.reset_infos[row]
            self.observations[row] = [value.copy()]
            self.infos[row] = [{key: info[key] for key in INFO_KEYS}]
            drawn = info.get("randomized")
            self.randomized[row] = dict(drawn) if drawn is not None else None
        return observation

    def step_wait(self) -> Any:
        observation, rewards, dones, infos = self.venv.step_wait()
        for row, value in enumerate(observation):
            last = infos[row]["terminal_observation"] if dones[row] else value
            self.observations[row].append(np.array(last, copy=True))
            self.infos[row].append({key: infos[row][key] for key in INFO_KEYS})
        return observation, rewards, dones, infos


def _info_columns(infos: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    return {key: np.asarray([info[key] for info in infos], np.float64) for key in INFO_KEYS}


def record_episodes(
    policy: str,
    env_id: str,
    env_kwargs: Mapping[str, Any] | None,
    seeds: Sequence[int],
    max_steps: int | None = None,
) -> list[RecordedEpisode]:
    """One episode of the built-in ``policy`` per seed, all seeds in one batch
    (:func:`heave_gym.evaluation.rollout`, which the dataset's actions and rewards are).

    ``max_steps`` cuts each episode after so many steps (marked truncated there).
    """
    from heave_gym.evaluation import rollout
    from heave_gym.metrics import episode_metrics
    from heave_gym.sb3 import make_vec_env

    venv = make_vec_env(env_id, len(seeds), monitor=False, **dict(env_kwargs or {}))
    recorder = _ObservationRecorder(venv)
    try:
        controller = builtin_factory(policy)(venv)
        episodes = rollout(controller, recorder, seeds, True, max_steps)
        primary = venv.unwrapped.task.scenario.primary_metric
    finally:
        venv.close()
    recorded = []
    for row, (seed, episode) in enumerate(zip(seeds, episodes, strict=True)):
        steps = len(episode)
        terminations = np.zeros(steps, dtype=bool)
        truncations = np.zeros(steps, dtype=bool)
        terminations[-1] = episode.terminated
        truncations[-1] = episode.truncated or not episode.terminated  # a cut episode
        recorded.append(
            RecordedEpisode(
                seed=int(seed),
                observations=np.asarray(recorder.observations[row][: steps + 1], np.float32),
                actions=np.asarray(episode.action, dtype=np.float32),
                rewards=np.asarray(episode.reward, dtype=np.float64),
                terminations=terminations,
                truncations=truncations,
                infos=_info_columns(recorder.infos[row][: steps + 1]),
                randomized=recorder.randomized[row],
                primary=float(getattr(episode_metrics(episode), primary)),
            )
        )
    return recorded


# --- writing --------------------------------------------------------------------------------
@contextlib.contextmanager
def _minari_root(root: Path) -> Iterator[None]:
    """Minari's dataset folder set to ``root`` for the block (Minari reads
    ``MINARI_DATASETS_PATH`` at each call)."""
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(root)
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("MINARI_DATASETS_PATH", None)
        else:
            os.environ["MINARI_DATASETS_PATH"] = before


def _env_spec(env_id: str, env_kwargs: Mapping[str, Any]) -> Any:
    """The registered spec of ``env_id`` with ``env_kwargs`` over its kwargs (JSON-ready):
    what ``gym.make(spec)`` needs to rebuild the env the data came from."""
    from heave_gym.sb3 import env_spec

    spec = env_spec(env_id)
    return replace(spec, kwargs={**dict(spec.kwargs), **jsonable_env_kwargs(env_kwargs)})


def write_dataset(
    scenario: str,
    policy: str,
    split: str,
    seeds: Sequence[int],
    out: str | Path | None = None,
    *,
    env_kwargs: Mapping[str, Any] | None = None,
    version: int = 0,
    overwrite: bool = False,
    max_steps: int | None = None,
    author: str | None = None,
) -> dict[str, Any]:
    """Record ``policy`` on ``scenario`` under ``split`` (one episode per seed) and write it
    as the Minari dataset :func:`dataset_id` under ``out`` (:func:`datasets_root`).

    ``env_kwargs`` are the policy's own env arguments (e.g. ``model="kinematic"``), the split
    laid over them. Returns a summary: id, path, episodes, steps, bytes on disk, CPU and wall
    seconds.

    Raises
    ------
    UsageError
        For an unknown scenario, policy or split, bad seeds (held-out ones included), an
        ``out`` that cannot be written, a dataset that exists without ``overwrite``, or no
        ``minari``.
    """
    from heave_gym.envs import ENV_IDS

    minari = _minari()
    name = dataset_id(scenario, policy, split, version)
    _check_dataset_seeds(seeds)
    root = datasets_root(out)
    problem = output_problem(root, folder=True)
    if problem:
        raise UsageError(f"--out {str(root)!r}: {problem}")
    final = root / name
    if final.exists() and not overwrite:
        raise UsageError(
            f"dataset {name!r} exists at {str(final)!r}; pass --overwrite to replace it, or "
            "choose another --version or --out"
        )
    env_id = ENV_IDS[scenario]
    try:
        kwargs = split_env_kwargs([split], scenario, dict(env_kwargs or {}))[split]
        spec = _env_spec(env_id, kwargs)
        identity = env_identity(env_id, kwargs)  # builds the env's configuration: checks it
    except (TypeError, ValueError) as error:
        raise UsageError(f"--env-kwargs {dict(env_kwargs or {})}: {error}") from None
    cpu, wall = time.process_time(), time.perf_counter()
    episodes = record_episodes(policy, env_id, kwargs, seeds, max_steps)
    record_cpu = time.process_time() - cpu
    from heave_gym.envs.scenarios import load_scenario

    buffers = [
        minari.data_collector.EpisodeBuffer(
            id=index,
            seed=episode.seed,
            observations=episode.observations,
            actions=episode.actions,
            rewards=episode.rewards,
            terminations=episode.terminations,
            truncations=episode.truncations,
            infos=episode.infos,
        )
        for index, episode in enumerate(episodes)
    ]
    import heave_gym

    described = {
        "policy": policy,
        "scenario": scenario,
        "split": split,
        "seeds": [int(seed) for seed in seeds],
        "env_id": env_id,
        "env_kwargs": jsonable_env_kwargs(kwargs),
        "policy_env_kwargs": jsonable_env_kwargs(dict(env_kwargs or {})),
        "env_identity": identity,
        "heave_gym_version": heave_gym.__version__,
        "git_commit": git_commit(),
        "max_steps": max_steps,
        "primary_metric": load_scenario(scenario).primary_metric,
        "primary_values": [episode.primary for episode in episodes],
        "randomized": [episode.randomized for episode in episodes],
    }
    description = (
        f"heave_gym's {policy!r} controller on scenario {scenario} ({env_id}), split "
        f"{split!r}: one episode per seed {described['seeds'][0]}..{described['seeds'][-1]} "
        f"({len(seeds)} seeds); written by heave-gym dataset (docs/training.md)"
    )
    staging = Path(tempfile.mkdtemp(dir=root, prefix=".staging-"))
    try:
        with _minari_root(staging), warnings.catch_warnings():
            # Minari warns of every optional field left empty (permalink, author, eval env)
            warnings.simplefilter("ignore", UserWarning)
            dataset = minari.create_dataset_from_buffers(
                dataset_id=name,
                buffer=buffers,
                env=spec,
                algorithm_name=policy,
                author=author,
                description=description,
                requirements=[f"heave_gym=={heave_gym.__version__}"],
            )
            dataset.storage.update_metadata({"heave_gym": described})
        _move_into_place(staging / name, final, overwrite)
        _ensure_namespace(root)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    size = sum(path.stat().st_size for path in final.rglob("*") if path.is_file())
    return {
        "dataset_id": name,
        "path": str(final),
        "episodes": len(episodes),
        "steps": int(sum(len(episode.rewards) for episode in episodes)),
        "bytes": int(size),
        "record_cpu_s": record_cpu,
        "cpu_s": time.process_time() - cpu,
        "wall_s": time.perf_counter() - wall,
        "primary_metric": described["primary_metric"],
        "primary_mean": float(np.mean(described["primary_values"])),
    }


def _move_into_place(staged: Path, final: Path, overwrite: bool) -> None:
    """Rename the finished dataset folder onto ``final`` (the old one, with ``overwrite``,
    renamed aside first and removed after)."""
    final.parent.mkdir(parents=True, exist_ok=True)
    aside = None
    if final.exists():
        if not overwrite:  # another writer finished first
            raise UsageError(f"dataset folder {str(final)!r} appeared meanwhile; not replaced")
        aside = staged.parent / f".old-{final.name}"
        os.rename(final, aside)
    os.rename(staged, final)
    if aside is not None:
        shutil.rmtree(aside, ignore_errors=True)


def _ensure_namespace(root: Path) -> None:
    """Minari's namespace marker for :data:`DATASET_NAMESPACE` (so ``minari list local``
    and ``minari.list_local_datasets`` see the datasets)."""
    marker = root / DATASET_NAMESPACE / "namespace_metadata.json"
    if not marker.exists():
        marker.write_text('{"description": "heave_gym demonstrations (heave-gym dataset)"}')


def _check_dataset_seeds(seeds: Sequence[int]) -> None:
    check_seeds(seeds)
    held = sorted(set(seeds) & set(HELD_OUT_SEEDS))
    if held:
        raise UsageError(
            f"--seeds {held}: held-out evaluation seeds ({HELD_OUT_SEEDS[0]}.."
            f"{HELD_OUT_SEEDS[-1]}, HELD_OUT_SEEDS), which no training data may use"
        )


# --- reading --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Demonstrations:
    """(observation, action) pairs of a dataset, for behaviour cloning.

    Attributes
    ----------
    observations : (N, n_obs) float32 ndarray
        The observation each action was taken on (every episode's last observation dropped).
    actions : (N, n_act) float32 ndarray
    episode_starts : (N,) bool ndarray
        True on each episode's first pair.
    metadata : dict
        The dataset's metadata (Minari's, ``heave_gym`` among them).
    dataset : Any
        The :class:`minari.MinariDataset`.
    """

    observations: np.ndarray
    actions: np.ndarray
    episode_starts: np.ndarray
    metadata: dict[str, Any]
    dataset: Any


def load_demonstrations(source: str | Path, root: str | Path | None = None) -> Demonstrations:
    """The dataset ``source``, a dataset id (looked up under ``root``,
    :func:`datasets_root`) or the path of a dataset folder.

    Raises
    ------
    UsageError
        For a source that is neither, or a dataset that does not read.
    """
    minari = _minari()
    path = Path(source)
    if not path.is_dir():
        path = datasets_root(root) / str(source)
    data = path / "data" if (path / "data").is_dir() else path
    if not (data / "metadata.json").is_file():
        raise UsageError(
            f"dataset {str(source)!r}: not a Minari dataset folder, nor a dataset id under "
            f"{str(datasets_root(root))!r} (write one with heave-gym dataset)"
        )
    try:
        dataset = minari.MinariDataset(data)
        observations, actions, starts = [], [], []
        for episode in dataset.iterate_episodes():
            steps = len(episode.actions)
            observations.append(np.asarray(episode.observations[:steps], np.float32))
            actions.append(np.asarray(episode.actions, np.float32))
            start = np.zeros(steps, dtype=bool)
            start[0] = True
            starts.append(start)
    except (OSError, ValueError, KeyError) as error:
        raise UsageError(f"dataset {str(source)!r}: does not read ({error})") from None
    if not observations:
        raise UsageError(f"dataset {str(source)!r}: holds no episodes")
    return Demonstrations(
        np.concatenate(observations),
        np.concatenate(actions),
        np.concatenate(starts),
        dict(dataset.storage.metadata),
        dataset,
    )


# --- the command ----------------------------------------------------------------------------
def build_parser(prog: str = "heave-gym dataset") -> argparse.ArgumentParser:
    """The options of ``heave-gym dataset``; the lists of choices come from the registries."""
    from heave_gym.envs import ENV_IDS

    splits = list(load_splits())
    parser = OneLineParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument(
        "--policies",
        nargs="+",
        default=list(DATASET_POLICIES),
        metavar="POLICY",
        help=f"teachers, of {', '.join(DATASET_POLICIES)} (default: all of them)",
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=list(ENV_IDS),
        metavar="SCENARIO",
        help=f"scenarios, of {', '.join(ENV_IDS)} (default: all of them)",
    )
    parser.add_argument(
        "--splits",
        nargs="+",
        default=splits,
        metavar="SPLIT",
        help=f"robustness splits of configs/splits.yaml, of {', '.join(splits)} (default: all "
        "of them)",
    )
    parser.add_argument(
        "--seeds",
        nargs="+",
        type=int,
        default=list(DEFAULT_SEEDS),
        metavar="SEED",
        help=f"one episode per seed, never the held-out {HELD_OUT_SEEDS[0]}-"
        f"{HELD_OUT_SEEDS[-1]} (default: {DEFAULT_SEEDS[0]}-{DEFAULT_SEEDS[-1]})",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="datasets folder (default: Minari's own, $MINARI_DATASETS_PATH or ~/.minari/datasets)",
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="the policies' own env arguments under each split, values read as YAML (e.g. "
        "model=kinematic; default: none, the env's defaults); give such datasets another "
        "--version",
    )
    parser.add_argument(
        "--version",
        type=int,
        default=0,
        help="the datasets' version, the id's -v<version> (default: %(default)s)",
    )
    parser.add_argument(
        "--max-steps",
        type=int,
        default=None,
        help="cut each episode after so many steps (default: the whole episode)",
    )
    parser.add_argument(
        "--author",
        default=None,
        help="author recorded in the datasets' metadata (default: no author recorded)",
    )
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help="replace datasets that exist (default: refuse, naming the dataset)",
    )
    return parser


def main(argv: Sequence[str] | None = None, prog: str = "heave-gym dataset") -> int:
    """Entry point of ``heave-gym dataset``; returns the exit code."""
    args = build_parser(prog).parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        if args.max_steps is not None and args.max_steps < 1:
            raise UsageError(f"--max-steps {args.max_steps}: expected a positive number of steps")
        env_kwargs = parse_key_values(args.env_kwargs, "--env-kwargs")
        _check_dataset_seeds(args.seeds)
        jobs = [(s, p, x) for s in args.scenarios for p in args.policies for x in args.splits]
        for scenario, policy, split in jobs:  # every name checked before any work
            name = dataset_id(scenario, policy, split, args.version)
            if (datasets_root(args.out) / name).exists() and not args.overwrite:
                raise UsageError(
                    f"dataset {name!r} exists under {str(datasets_root(args.out))!r}; pass "
                    "--overwrite to replace it, or choose another --version or --out"
                )
        for scenario, policy, split in jobs:
            summary = write_dataset(scenario, policy, split, args.seeds, args.out,
                                    env_kwargs=env_kwargs, version=args.version,
                                    overwrite=args.overwrite, max_steps=args.max_steps,
                                    author=args.author)  # fmt: skip
            print(
                f"{summary['dataset_id']}: {summary['episodes']} episodes, {summary['steps']} "
                f"steps, {summary['bytes'] / 1e6:.2f} MB, {summary['cpu_s']:.1f} CPU s; "
                f"mean {summary['primary_metric']} {summary['primary_mean']:.4g}; "
                f"{summary['path']}"
            )
    except UsageError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
