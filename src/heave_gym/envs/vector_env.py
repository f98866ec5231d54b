"""The vector environment: N rows of the same batched task and compiled kernel."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded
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

    ``autoreset_mode`` (default ``AutoresetMode.NEXT_STEP``, the mode above) takes Gymnasium's
    other two modes as ``SyncVectorEnv`` does, an ``AutoresetMode``, its value (``"SameStep"``)
    or its name (``"same_step"``); TorchRL's ``GymWrapper`` accepts only these two.
    ``SAME_STEP`` resets a row in the step that ends it, whose reward and flags it returns,
    with that row's last observation in ``infos["final_obs"]`` and its infos in
    ``infos["final_info"]``. ``DISABLED`` never resets: a row that ended must be reset with
    ``reset(options={"reset_mask": mask})`` (a boolean array over the rows; the rows not in it
    keep their episode) before the next :meth:`step`, which raises
    ``gymnasium.error.ResetNeeded`` otherwise.

    ``infos`` holds the same keys as the single env's ``info``, each an array over the
    sub-environments with a boolean ``"_key"`` mask, as Gymnasium's vector envs do.
    """

    # the default mode; Gymnasium's own vector envs carry the mode as an attribute besides
    # metadata["autoreset_mode"], and wrappers (TorchRL's GymWrapper) read the attribute
    autoreset_mode: AutoresetMode = AutoresetMode.NEXT_STEP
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
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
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
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.config = config_from(
            "HeaveCraneVectorEnv",
            config,
            settings,
            extra=("num_envs", "render_mode", "autoreset_mode"),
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
        mask = _reset_mask(options, self.num_envs)
        for row, row_seed in enumerate(seeds):
            if mask is not None and not mask[row]:
                continue
            if row_seed is not None:
                rng, _ = seeding.np_random(row_seed)
            else:
                rng = self.task.rngs[row]
            self.task.reset_row(row, rng)
        if mask is None:
            self._needs_reset[:] = False
            return self.task.observation.copy(), self.task.batch_info()
        self._needs_reset[mask] = False
        # as SyncVectorEnv: the infos of the rows reset, the others masked out
        return self.task.observation.copy(), _restrict(self.task.batch_info(), mask)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        restart = np.flatnonzero(self._needs_reset)
        if self.autoreset_mode is not AutoresetMode.NEXT_STEP:
            return self._step_without_next_step_reset(actions, restart)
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

    def _step_without_next_step_reset(
        self, actions: np.ndarray, ended: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """:meth:`step` in the modes ``SAME_STEP`` and ``DISABLED`` (``ended``: the rows whose
        episode ended and was not reset, only ever non-empty in ``DISABLED``)."""
        if ended.size:
            raise ResetNeeded(
                f"the rows {ended.tolist()} ended and autoreset_mode is 'disabled': reset them "
                "with reset(options={'reset_mask': mask}) before the next step()"
            )
        result = self.task.step(actions)
        rewards, terminated, truncated = result["reward"], result["terminated"], result["truncated"]
        done = terminated | truncated
        if self.autoreset_mode is AutoresetMode.DISABLED or not done.any():
            self._needs_reset = done
            return (
                self.task.observation.copy(),
                rewards,
                terminated,
                truncated,
                self.task.batch_info(result),
            )
        rows = np.flatnonzero(done)
        final_obs = np.full(self.num_envs, None, dtype=object)  # as SyncVectorEnv's _add_info
        for row in rows:
            final_obs[row] = self.task.observation[row].copy()
        final_info = _restrict(self.task.batch_info(result), done)
        for row in rows:
            self.task.reset_row(int(row), self.task.rngs[row])
        infos = self.task.batch_info(result, reset_rows=rows)
        infos.update(final_obs=final_obs, _final_obs=done, final_info=final_info, _final_info=done)
        return self.task.observation.copy(), rewards, terminated, truncated, infos

    def close_extras(self, **kwargs: Any) -> None:
        self.closed = True


def _autoreset_mode(mode: object) -> AutoresetMode:
    """An :class:`AutoresetMode`, its value (``"SameStep"``) or its name (``"same_step"``)."""
    if isinstance(mode, AutoresetMode):
        return mode
    for member in AutoresetMode:
        if isinstance(mode, str) and mode in (member.value, member.name, member.name.lower()):
            return member
    raise ValueError(
        f"autoreset_mode = {mode!r}: expected an AutoresetMode, one of "
        f"{[member.value for member in AutoresetMode]} or "
        f"{[member.name.lower() for member in AutoresetMode]}"
    )


def _reset_mask(options: dict[str, Any] | None, num_envs: int) -> np.ndarray | None:
    """``options["reset_mask"]`` checked as ``SyncVectorEnv`` checks it (None when absent)."""
    if options is None or options.get("reset_mask") is None:
        return None
    mask = options["reset_mask"]
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (num_envs,):
        raise ValueError(
            f"options['reset_mask'] = {mask!r}: expected a boolean NumPy array of shape "
            f"({num_envs},)"
        )
    if not mask.any():
        raise ValueError("options['reset_mask'] has no True row: expected at least one to reset")
    return mask


def _restrict(infos: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``infos`` with every ``"_key"`` mask, nested ones too, replaced by ``mask``."""
    return {
        key: mask.copy()
        if key.startswith("_")
        else _restrict(value, mask)
        if isinstance(value, dict)
        else value
        for key, value in infos.items()
    }
