"""Stable-Baselines3 adapter: the rows of one batched ``CraneTask`` as an SB3 ``VecEnv``.

SB3's own ``make_vec_env`` builds N single envs in a ``DummyVecEnv`` and steps them one by one
in Python. :func:`make_vec_env` instead runs the N rows of one ``CraneTask``, so the compiled
kernel advances all of them in a single call per step, with SB3's semantics:

* ``step`` returns ``(obs, rewards, dones, infos)``; rewards are float32 and dones bool, as
  ``DummyVecEnv`` returns them.
* Same-step autoreset: when row i ends, ``infos[i]["terminal_observation"]`` holds its final
  observation, ``infos[i]["TimeLimit.truncated"]`` is ``truncated and not terminated``, the row
  is reset at once and ``obs[i]`` is the first observation of its next episode.
* ``infos[i]`` carries the keys of the single env's ``info``
  (:meth:`~heave_gym.envs.task.CraneTask.row_info`) plus the two above; with ``infos="lean"``
  only ``cost`` and SB3's own keys, which is all an SB3 algorithm reads (training uses it:
  building 256 rows' full dicts costs as much as a tenth of the physics).
* ``seed(s)`` seeds row i with ``gymnasium.utils.seeding.np_random(s + i)`` at the next
  ``reset()``, like :class:`~heave_gym.envs.HeaveCraneVectorEnv` and like ``DummyVecEnv`` over
  ``gym.make`` envs, so row i reproduces a single env reset with seed ``s + i`` step for step;
  later episodes of a row continue its generator, as the single env's do.

The module also loads saved agents (:func:`load_model`) together with the env settings they
were trained with, read from the model's sibling ``metadata.json``
(:func:`read_metadata`). It needs the ``rl`` extra (Stable-Baselines3).

Examples
--------
>>> import heave_gym.sb3
>>> from stable_baselines3 import PPO
>>> venv = heave_gym.sb3.make_vec_env("HeaveCrane-ScenarioA-v0", n_envs=8, seed=0)
>>> model = PPO("MlpPolicy", venv, n_steps=64)  # doctest: +SKIP
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv, VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from heave_gym.envs.config import EnvConfig, config_from
from heave_gym.envs.crane_env import observation_table
from heave_gym.envs.task import OBSERVATION_BOUND, CraneTask

__all__ = [
    "ALGORITHMS",
    "STEP_INFOS",
    "HeaveCraneSB3VecEnv",
    "algorithm_class",
    "env_spec",
    "load_model",
    "make_vec_env",
    "read_metadata",
]

STEP_INFOS = ("full", "lean")
"""What :class:`HeaveCraneSB3VecEnv` puts into each step's ``infos[i]``: ``full``, the single
env's info; ``lean``, only ``cost`` and SB3's keys (``terminal_observation``,
``TimeLimit.truncated``)."""

ALGORITHMS = ("ppo", "sac", "td3", "tqc")
"""Algorithms the training scripts support (TQC from sb3-contrib)."""

_ENTRY_POINT = "heave_gym.envs.crane_env:HeaveCraneEnv"
# what env_method supports, and the attributes set_attr refuses (shared or read-only)
_ROW_METHODS = ("reset", "render", "observation_table", "get_wrapper_attr")
_READ_ONLY = ("observation_space", "action_space", "render_mode", "metadata", "spec", "task")


def env_spec(env_id: str) -> gym.envs.registration.EnvSpec:
    """The registered spec of a heave_gym env id (``"heave_gym:"`` prefix allowed).

    Raises
    ------
    ValueError
        If ``env_id`` is not registered or not a heave_gym env, naming the known ids.
    """
    import heave_gym  # noqa: F401  (registers the ids)

    name = env_id.split(":", 1)[1] if env_id.startswith("heave_gym:") else env_id
    known = sorted(
        spec.id for spec in gym.registry.values() if str(spec.entry_point) == _ENTRY_POINT
    )
    spec = gym.registry.get(name)
    if spec is None or str(spec.entry_point) != _ENTRY_POINT:
        raise ValueError(
            f"env_id = {env_id!r}: not a heave_gym environment; expected one of {known}"
        )
    return spec


class HeaveCraneSB3VecEnv(VecEnv):
    """``n_envs`` heave cranes as one SB3 ``VecEnv``: the rows of one batched ``CraneTask``.

    Parameters
    ----------
    env_id
        A registered heave_gym id, e.g. ``"HeaveCrane-ScenarioA-v0"``; its registered
        ``kwargs`` (the scenario) and ``max_episode_steps`` apply as in ``gym.make``.
    n_envs
        Number of rows (sub-environments), ≥ 1.
    max_episode_steps
        A step limit, as ``gym.make(..., max_episode_steps=...)``. Episodes also end at the
        scenario's duration (at any ``control_hz``), whichever comes first.
    config
        An :class:`~heave_gym.envs.EnvConfig`; the id's registered ``kwargs`` then do not
        apply and ``env_kwargs`` replace its fields.
    **env_kwargs
        Fields of :class:`~heave_gym.envs.EnvConfig` (``model``, ``action_mode``,
        ``control_hz``, ``scenario``, ...), merged over the registered ones. ``render_mode``
        must be None: the batch does not render.

    Raises
    ------
    ValueError
        For an unknown id, ``n_envs`` < 1, a ``render_mode``, or a bad env argument value.
    TypeError
        For an unknown env argument, listing the valid ones.

    Notes
    -----
    ``observation_space`` and ``action_space`` are the single env's (SB3's convention).
    ``get_attr`` / ``set_attr`` / ``env_method`` address the single env each row stands for:
    ``np_random`` is the row's generator; ``observation_space``, ``action_space``,
    ``render_mode``, ``metadata``, ``spec`` are the single env's; ``task`` is the shared
    batched task and any other name the task has (``action_mode``, ``control_hz``, ``rig``,
    ...) is read from it. ``set_attr`` of a name the env does not have stores a per-row value.
    ``env_method`` supports ``reset`` (one row, with ``seed=``), ``render`` (None),
    ``observation_table`` and ``get_wrapper_attr``. ``last_rewards`` holds the float64 rewards
    of the last step (SB3 is given them as float32, as ``DummyVecEnv`` gives them).
    """

    def __init__(
        self,
        env_id: str,
        n_envs: int = 1,
        max_episode_steps: int | None = None,
        *,
        config: EnvConfig | None = None,
        infos: str = "full",
        **env_kwargs: Any,
    ) -> None:
        if infos not in STEP_INFOS:
            raise ValueError(f"infos = {infos!r}: expected one of {list(STEP_INFOS)}")
        self.lean_infos = infos == "lean"
        if isinstance(n_envs, (bool, np.bool_)) or not (
            isinstance(n_envs, (int, np.integer)) and n_envs >= 1
        ):
            raise ValueError(f"n_envs = {n_envs!r}: expected a positive integer")
        spec = env_spec(env_id)
        render_mode = env_kwargs.pop("render_mode", None)
        if render_mode is not None:
            raise ValueError(
                f"render_mode = {render_mode!r}: the SB3 vector env does not render; render a "
                "single gym.make(..., render_mode='rgb_array') env instead"
            )
        limit = spec.max_episode_steps if max_episode_steps is None else max_episode_steps
        settings = dict(env_kwargs)
        if limit is not None:
            # gym.make's TimeLimit; the task also truncates at the scenario's duration
            settings["max_episode_steps"] = limit
        if config is None:
            settings = {**dict(spec.kwargs), **settings}  # the id's scenario unless given
        self.env_id = spec.id
        self.env_kwargs = dict(env_kwargs)
        self.config = config_from(
            "HeaveCraneSB3VecEnv", config, settings, extra=("render_mode", "config")
        )
        self.task = CraneTask(int(n_envs), self.config)
        self.spec = spec
        self._row_attrs: list[dict[str, Any]] = [{} for _ in range(int(n_envs))]
        self._actions: np.ndarray | None = None
        # float64 rewards of the last step (SB3 is given them cast to float32)
        self.last_rewards = np.zeros(int(n_envs))
        self.closed = False
        observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.task.obs_dim,), np.float32
        )
        action_space = spaces.Box(-1.0, 1.0, (self.task.action_dim,), np.float32)
        super().__init__(int(n_envs), observation_space, action_space)
        self.metadata = {"render_modes": [], "render_fps": round(self.task.control_hz)}

    # --- seeding --------------------------------------------------------------------------
    def set_seeds(self, seeds: Sequence[int | None]) -> None:
        """Seeds for the next :meth:`reset`, one per row (None keeps that row's generator).

        ``seed(s)`` is ``set_seeds([s, s + 1, ...])``; this form seeds rows with arbitrary
        seeds, e.g. an evaluation over chosen seeds in one batch.
        """
        seeds = list(seeds)
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"seeds of length {len(seeds)}: expected one per sub-environment ({self.num_envs})"
            )
        for seed in seeds:
            if seed is not None and not isinstance(seed, (int, np.integer)):
                raise ValueError(f"seeds: {seed!r} is not an integer or None")
        self._seeds = [None if seed is None else int(seed) for seed in seeds]

    # --- VecEnv API -----------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every row (seeded where :meth:`seed` / :meth:`set_seeds` said); the first
        observations ``(n_envs, n_obs)``. Each row's info is in ``reset_infos``."""
        task = self.task
        for row, seed in enumerate(self._seeds):
            rng = seeding.np_random(seed)[0] if seed is not None else task.rngs[row]
            task.reset_row(row, rng)
            self.reset_infos[row] = task.row_info(row)
        # the single env ignores reset options; so does the batch
        self._reset_seeds()
        self._reset_options()
        return task.observation.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async(actions)")
        actions, self._actions = self._actions, None
        task = self.task
        result = task.step(actions)
        terminated = result["terminated"]
        truncated = result["truncated"]
        dones = terminated | truncated
        self.last_rewards = result["reward"]
        rewards = self.last_rewards.astype(np.float32)
        observation = task.observation.copy()
        time_limits = (truncated & ~terminated).tolist()
        if self.lean_infos:
            infos = [
                {"cost": cost, "TimeLimit.truncated": time_limit}
                for cost, time_limit in zip(result["cost"].tolist(), time_limits, strict=True)
            ]
        else:
            infos = task.step_infos()
            for info, time_limit in zip(infos, time_limits, strict=True):
                info["TimeLimit.truncated"] = time_limit
        for row in np.flatnonzero(dones):
            row = int(row)
            infos[row]["terminal_observation"] = observation[row].copy()
            task.reset_row(row, task.rngs[row])
            observation[row] = task.observation[row]
            self.reset_infos[row] = task.row_info(row)
        return observation, rewards, dones.copy(), infos

    def close(self) -> None:
        self.closed = True

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """Not supported: warns and returns None (render a single env instead)."""
        warnings.warn(
            "HeaveCraneSB3VecEnv does not render; render a single "
            "gym.make(env_id, render_mode='rgb_array') env instead",
            stacklevel=2,
        )
        return None

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Not supported: warns and returns one None per row."""
        self.render()
        return [None] * self.num_envs

    def _row_attr(self, name: str, row: int) -> Any:
        if name in self._row_attrs[row]:
            return self._row_attrs[row][name]
        if name == "np_random":
            return self.task.rngs[row]
        if name in ("observation_space", "action_space"):
            return getattr(self, name)
        if name == "render_mode":
            return None
        if name == "metadata":
            return self.metadata
        if name == "spec":
            return self.spec
        if name == "task":
            return self.task
        if not name.startswith("_") and hasattr(self.task, name):
            return getattr(self.task, name)
        raise AttributeError(
            f"attribute {name!r}: not an attribute of the heave_gym env or its task "
            f"(row attributes: np_random, {', '.join(_READ_ONLY)})"
        )

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``attr_name`` of the single env each row in ``indices`` stands for (see class notes)."""
        return [self._row_attr(attr_name, row) for row in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set ``attr_name`` of the rows in ``indices``: ``np_random`` replaces a row's
        generator, any name the env and its task do not have is stored per row.

        Raises
        ------
        AttributeError
            For the read-only attributes and the task's settings, which all rows share.
        """
        rows = list(self._get_indices(indices))
        if attr_name == "np_random":
            if not isinstance(value, np.random.Generator):
                raise AttributeError(f"np_random = {value!r}: expected a numpy Generator")
            for row in rows:
                self.task.rngs[row] = value
            return
        if attr_name in _READ_ONLY or hasattr(self.task, attr_name):
            raise AttributeError(
                f"attribute {attr_name!r} is shared by all rows of the batched task (or "
                "read-only); build a new vector env with the setting instead"
            )
        for row in rows:
            self._row_attrs[row][attr_name] = value

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of the single env each row in ``indices`` stands for.

        ``reset(seed=None, options=None)`` restarts one row and returns ``(obs, info)`` (the
        algorithm's last observation is then stale, as with ``DummyVecEnv``); ``render()``
        returns None; ``observation_table()`` the Markdown table;
        ``get_wrapper_attr(name)`` is :meth:`get_attr`.
        """
        rows = list(self._get_indices(indices))
        if method_name == "reset":
            return [self._reset_one(row, *method_args, **method_kwargs) for row in rows]
        if method_name == "render":
            self.render()
            return [None] * len(rows)
        if method_name == "observation_table":
            return [observation_table(self.task)] * len(rows)
        if method_name == "get_wrapper_attr":
            return [self._row_attr(*method_args, row=row) for row in rows]
        raise AttributeError(
            f"env_method({method_name!r}): not supported by the batched env; supported: "
            f"{list(_ROW_METHODS)}"
        )

    def _reset_one(
        self, row: int, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        rng = seeding.np_random(seed)[0] if seed is not None else self.task.rngs[row]
        self.task.reset_row(row, rng)
        info = self.task.row_info(row)
        self.reset_infos[row] = info
        return self.task.observation[row].copy(), info

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """False for every row: the rows are not gym envs and carry no wrappers."""
        return [False for _ in self._get_indices(indices)]

    def __repr__(self) -> str:
        return (
            f"HeaveCraneSB3VecEnv({self.env_id!r}, n_envs={self.num_envs}, "
            f"model={self.task.model!r}, action_mode={self.task.action_mode!r})"
        )


def make_vec_env(
    env_id: str,
    n_envs: int = 1,
    seed: int | None = None,
    *,
    monitor: bool = True,
    **env_kwargs: Any,
) -> VecEnv:
    """An SB3 ``VecEnv`` of ``n_envs`` rows of one batched heave_gym task.

    Parameters
    ----------
    env_id
        A registered heave_gym id, e.g. ``"HeaveCrane-ScenarioA-v0"``.
    n_envs
        Number of sub-environments (rows of the compiled batch).
    seed
        Row i is seeded ``seed + i`` at the first ``reset()`` (None: unseeded); the action
        space is seeded ``seed`` too, as SB3's ``make_vec_env`` does.
    monitor
        Wrap in SB3's ``VecMonitor`` so that episode returns and lengths reach the logger
        (``infos[i]["episode"]``), as SB3's ``make_vec_env`` wraps each env in ``Monitor``.
    **env_kwargs
        Fields of :class:`~heave_gym.envs.EnvConfig`, ``config`` (an ``EnvConfig``),
        ``max_episode_steps`` and ``infos`` (:data:`STEP_INFOS`: ``"full"``, the default, or
        ``"lean"``).

    Returns
    -------
    VecEnv
        :class:`HeaveCraneSB3VecEnv`, inside a ``VecMonitor`` if ``monitor``; the batch is
        ``venv.unwrapped`` and its task ``venv.unwrapped.task``.
    """
    venv = HeaveCraneSB3VecEnv(env_id, n_envs, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
        venv.action_space.seed(seed)
    return VecMonitor(venv) if monitor else venv


# --- saved agents ---------------------------------------------------------------------------
def algorithm_class(name: str) -> type[Any]:
    """The SB3 algorithm class for ``name`` (``ppo``, ``sac``, ``td3``, ``tqc``; any case).

    Raises
    ------
    ValueError
        For an unknown name, listing the known ones; for ``tqc`` without sb3-contrib.
    """
    key = str(name).lower()
    if key not in ALGORITHMS:
        raise ValueError(f"algo = {name!r}: expected one of {list(ALGORITHMS)}")
    if key == "tqc":
        try:
            from sb3_contrib import TQC
        except ImportError as error:  # pragma: no cover - the rl extra installs it
            raise ValueError(
                'algo = "tqc" needs sb3-contrib (pip install "heave_gym[rl]")'
            ) from error
        return TQC
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[key]


def read_metadata(model_path: str | Path) -> dict[str, Any]:
    """The ``metadata.json`` beside a saved model (``{}`` if there is none).

    Raises
    ------
    ValueError
        If the file exists but is not a JSON object.
    """
    path = Path(model_path).parent / "metadata.json"
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{str(path)!r}: not readable as JSON ({error})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{str(path)!r}: expected a JSON object, got {type(data).__name__}")
    return data


def load_model(
    path: str | Path, env: VecEnv | None = None, device: str = "cpu", **kwargs: Any
) -> tuple[Any, dict[str, Any]]:
    """Load a saved agent and the metadata it was saved with.

    This is Stable-Baselines3's ``load``, which unpickles the zip's ``data`` and so runs code
    from the file: for runs of your own (training resumes with it) and agents you trust.
    :func:`heave_gym.safe_load.load_agent` rebuilds an agent's policy without unpickling;
    ``heave-gym evaluate`` and ``heave-gym benchmark`` load through it.

    Parameters
    ----------
    path
        A model ``.zip`` (or a run folder holding ``model.zip``). The algorithm is the
        sibling ``metadata.json``'s ``"algo"``; without one, each algorithm is tried.
    env
        Passed to ``load`` (to continue training); None for prediction only.
    device
        Torch device.
    **kwargs
        Passed to the algorithm's ``load``.

    Returns
    -------
    model, metadata
        The SB3 model, and the metadata dict (``{}`` if none): ``metadata["env_kwargs"]``
        holds the env arguments the agent was trained with (e.g. ``action_mode``), which an
        evaluation must use too.

    Raises
    ------
    ValueError
        If the file is missing or loads with no algorithm.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "model.zip"
    if not path.is_file():
        raise ValueError(f"model {str(path)!r}: no such file")
    metadata = read_metadata(path)
    algo = str(metadata.get("algo", "")).lower()
    names = [algo] if algo in ALGORITHMS else list(ALGORITHMS)
    errors = []
    for name in names:
        try:
            cls = algorithm_class(name)
            return cls.load(str(path), env=env, device=device, **kwargs), metadata
        except Exception as error:  # SB3 raises many types for a foreign file
            errors.append(f"{name}: {type(error).__name__}: {error}")
    raise ValueError(f"model {str(path)!r} does not load: {'; '.join(errors)}")
