"""A trained agent's actions computed the same way in every evaluation, on every machine.

The crane's closed loop amplifies a last-bit difference in one action into a different
episode: a shipped agent's metric on one seed moved by up to 87 % when its float32 network
ran through another code path (docs/benchmark.md, "Which rows reproduce"). Measured on the
shipped agents, what changes the actions is

* the batch: PyTorch's CPU matrix product (Intel MKL's ``sgemm``) rounds a row of a batch of
  five differently from the same observation alone, so a batched ``heave-gym evaluate`` and
  the benchmark's one-env cells disagreed (and in a batch the thread count mattered too);
* MKL's code path, which it picks for the CPU at run time (``MKL_CBWR`` unset): a CPU with
  other vector units takes another path, with other roundings.

What does not, one observation per call (bit-identical actions): torch's thread count (1 or
2), ATen's own kernels (``ATEN_CPU_CAPABILITY`` default, AVX2 or AVX-512), oneDNN's ISA and
``torch.use_deterministic_algorithms``. So :func:`heave_gym.evaluation.rollout` predicts
through :class:`ReproduciblePolicy`: one observation at a time (as a benchmark cell, one
``gym.make`` env, already does), on one torch thread, with deterministic algorithms; and
loading a model (:func:`heave_gym.evaluation.load_model_file`) first calls
:func:`pin_mkl_code_path`, which fixes MKL's path (its conditional numerical reproducibility,
``MKL_CBWR``) before MKL first runs in the process. For one path and one thread MKL gives the
same results on every x86-64 CPU; a PyTorch without MKL (ARM builds) rounds otherwise.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

__all__ = ["MKL_CODE_PATH", "ReproduciblePolicy", "pin_mkl_code_path", "reproducible"]

MKL_CODE_PATH = "COMPATIBLE"
"""The ``MKL_CBWR`` branch evaluations pin: the one every x86-64 CPU runs. On the 2-core AMD
machine of the measurements the AVX2 and AVX-512 branches give the same actions as this one,
and MKL's automatic choice other ones."""


def pin_mkl_code_path() -> bool:
    """Set ``MKL_CBWR`` to :data:`MKL_CODE_PATH` unless the environment sets it.

    MKL reads the variable once, at its first call in the process: called before a model is
    built (its initialisation already runs MKL), this fixes the code path of every later
    product. Returns whether the variable now holds :data:`MKL_CODE_PATH` (False: the user's
    own setting is kept).
    """
    return os.environ.setdefault("MKL_CBWR", MKL_CODE_PATH) == MKL_CODE_PATH


@contextmanager
def _one_thread_deterministic() -> Iterator[None]:
    """One torch (and MKL) thread and deterministic algorithms inside, the caller's settings
    restored after."""
    import torch

    threads = torch.get_num_threads()
    deterministic = torch.are_deterministic_algorithms_enabled()
    warn_only = torch.is_deterministic_algorithms_warn_only_enabled()
    if threads != 1:
        torch.set_num_threads(1)
    if not deterministic:
        torch.use_deterministic_algorithms(True)
    try:
        yield
    finally:
        if threads != 1:
            torch.set_num_threads(threads)
        if not deterministic:
            torch.use_deterministic_algorithms(False, warn_only=warn_only)


class ReproduciblePolicy:
    """An SB3 policy or model whose ``predict`` gives each observation the actions it gives
    that observation alone, whatever the batch, on one torch thread.

    A batch ``(n, *obs_shape)`` is predicted row by row and stacked; one observation is passed
    as it is. A recurrent policy (sb3-contrib's) is passed whole batches (its state is per
    batch). Every other attribute is the wrapped policy's (``observation_space``,
    ``action_space``, ...).
    """

    def __init__(self, policy: Any) -> None:
        self.wrapped = policy
        self._obs_ndim = len(policy.observation_space.shape)
        self._recurrent = _is_recurrent(policy)

    def __getattr__(self, name: str) -> Any:
        if name == "wrapped":  # not set yet (unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.wrapped, name)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``, row by row for a batch of a non-recurrent policy."""
        obs = np.asarray(observation)
        with _one_thread_deterministic():
            if self._recurrent or obs.ndim != self._obs_ndim + 1:
                return self.wrapped.predict(observation, state, episode_start, deterministic)
            actions = [self.wrapped.predict(row, None, None, deterministic)[0] for row in obs]
        return np.stack(actions), None


def _is_recurrent(policy: Any) -> bool:
    try:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
    except ImportError:
        return False
    return isinstance(getattr(policy, "policy", policy), RecurrentActorCriticPolicy)


def reproducible(policy: Any) -> Any:
    """``policy`` as a :class:`ReproduciblePolicy` if it is a PyTorch one (an SB3 model or
    policy), else ``policy`` itself (the built-ins do not run PyTorch)."""
    if isinstance(policy, ReproduciblePolicy):
        return policy
    try:
        from stable_baselines3.common.base_class import BaseAlgorithm
        from stable_baselines3.common.policies import BasePolicy
    except ImportError:  # without the rl extra nothing is a torch policy
        return policy
    return ReproduciblePolicy(policy) if isinstance(policy, BaseAlgorithm | BasePolicy) else policy
