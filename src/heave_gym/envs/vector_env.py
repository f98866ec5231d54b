"""The vector environment: N rows of the same batched task and compiled kernel."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from heave_gym.envs.config import EnvConfig, config_from
from heave_gym.envs.scenarios import Scenario
from heave_gym.envs.task import OBSERVATION_BOUND, CraneTask

__all__ = ["HeaveCraneVectorEnv"]


def _is_integer(value: object) -> bool:
    """A Python or numpy integer, not a boolean (the seeds Gymnasium's single env takes)."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)


class HeaveCraneVectorEnv(VectorEnv):
    """``num_envs`` heave cranes advanced together by one call of the compiled kernel.

    Same arguments as :class:`heave_gym.envs.HeaveCraneEnv` (an :class:`~heave_gym.envs.
    EnvConfig` and/or its fields as keywords) plus ``num_envs``; ``max_episode_steps`` (which
    ``gym.make_vec`` passes when given) truncates earlier than the scenario's duration. Autoreset is
    Gymnasium's next-step mode: after a sub-environment ends, the next :meth:`step` resets it
    (its action is ignored) and returns the first observation of the new episode with zero
    reward. ``reset(seed=s)`` seeds sub-environment i with ``s + i``, so row i reproduces a
    single :class:`HeaveCraneEnv` reset with seed ``s + i`` step for step.

    ``infos`` holds the same keys as the single env's ``info``, each an array over the
    sub-environments with a boolean ``"_key"`` mask, as Gymnasium's vector envs do.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        config: EnvConfig | str | Path | Scenario | None = None,
        /,
        *,
        num_envs: int = 1,
        render_mode: str | None = None,
        **settings: Any,
    ) -> None:
        if isinstance(num_envs, (bool, np.bool_)) or not (
            isinstance(num_envs, (int, np.integer)) and num_envs >= 1
        ):
            raise ValueError(f"num_envs = {num_envs!r}: expected a positive integer")
        num_envs = int(num_envs)
        if render_mode is not None:
            raise ValueError(
                f"render_mode = {render_mode!r}: the vector env does not render; render a "
                "single HeaveCraneEnv instead"
            )
        self.config = config_from(
            "HeaveCraneVectorEnv", config, settings, extra=("num_envs", "render_mode")
        )
        self.task = CraneTask(num_envs, self.config)
        self.num_envs = num_envs
        self.render_mode = None
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.task.action_dim,), np.float32)
        self.single_observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.task.obs_dim,), np.float32
        )
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._needs_reset = np.zeros(num_envs, dtype=bool)
        self._np_random_seed: int | None = None
        self.closed = False

    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif _is_integer(seed):
            seeds = [int(seed) + i for i in range(self.num_envs)]  # type: ignore[arg-type]
        elif isinstance(seed, Sequence | np.ndarray) and not isinstance(seed, str | bytes):
            seeds = list(seed)
            for row_seed in seeds:
                if row_seed is not None and not _is_integer(row_seed):
                    raise ValueError(
                        f"seed = {seed!r}: {row_seed!r} is not an integer; expected one "
                        "integer (or None) per sub-environment"
                    )
            seeds = [None if s is None else int(s) for s in seeds]  # numpy integers too
            if len(seeds) != self.num_envs:
                raise ValueError(
                    f"seed of length {len(seeds)}: expected one seed per sub-environment "
                    f"({self.num_envs})"
                )
        else:
            raise ValueError(
                f"seed = {seed!r}: expected None, an integer or one integer (or None) per "
                f"sub-environment ({self.num_envs})"
            )
        for row, row_seed in enumerate(seeds):
            if row_seed is not None:
                rng, _ = seeding.np_random(row_seed)
            else:
                rng = self.task.rngs[row]
            self.task.reset_row(row, rng)
        self._needs_reset[:] = False
        return self.task.observation.copy(), self.task.batch_info()

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        restart = np.flatnonzero(self._needs_reset)
        if restart.size:
            # next-step autoreset: ignore these rows' actions
            actions = np.array(actions, dtype=np.float64, copy=True)
            if actions.shape == (self.num_envs, self.task.action_dim):
                actions[restart] = 0.0
        result = self.task.step(actions)  # new arrays: ours to change and return
        rewards, terminated, truncated = result["reward"], result["terminated"], result["truncated"]
        if restart.size:
            for row in restart:
                # reset_row zeroes this row's reward and cost terms, so infos report zeros
                self.task.reset_row(int(row), self.task.rngs[row])
            result["action_clipped"][restart] = False
            result["supply_energy"][restart] = 0.0
            rewards[restart] = 0.0
            terminated[restart] = False
            truncated[restart] = False
        self._needs_reset = terminated | truncated
        infos = self.task.batch_info(result, reset_rows=restart)
        return self.task.observation.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        self.closed = True
