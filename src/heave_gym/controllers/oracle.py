"""Oracle variants of the model-based controllers: designed on each episode's true plant.

A benchmark controller is designed on the task's design rig (``task.rig``: the nominal rig or
the user's own ``params``) whatever a randomised draw or an evaluation split does to the plant
(docs/protocol.md §5). An oracle is the same controller redesigned at every episode start for
the row's true rig (``task.plants[row]``): what knowing the plant exactly would be worth. It
reads the simulator's configuration, which no agent can, so it is labelled ``-oracle`` in every
table and is never a baseline.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heave_gym.controllers.analytic import AnalyticController, _resolve_task

__all__ = ["OracleController"]


class OracleController:
    """``controller_class`` redesigned per row and episode for the row's true plant.

    Parameters
    ----------
    env_or_task
        A heave_gym env (single or vector, wrapped or not) or its task; kept, since the oracle
        reads each new episode's plant (``task.plants``).
    controller_class
        :class:`AnalyticController` or a subclass taking ``rig=`` (e.g.
        :class:`~heave_gym.controllers.LQRKFController`).
    **kwargs
        Passed to ``controller_class`` (e.g. ``compensation``, ``analytic``).

    Notes
    -----
    One controller of one row per row of the batch, rebuilt where ``episode_start`` is True
    (and for every row when the batch size changes), so call :meth:`predict` with
    ``episode_start`` after each reset, as the evaluators do.
    """

    def __init__(
        self,
        env_or_task: object,
        controller_class: type[AnalyticController] = AnalyticController,
        **kwargs: Any,
    ) -> None:
        self.task = _resolve_task(env_or_task)
        self.controller_class = controller_class
        self.kwargs = kwargs
        self.rows: list[AnalyticController] = []
        self._allocate(int(self.task.n))

    def _build(self, row: int) -> AnalyticController:
        plant = self.task.plants[row] if row < len(self.task.plants) else self.task.rig
        controller = self.controller_class(self.task, rig=plant, **self.kwargs)
        controller._allocate(1)
        return controller

    def _allocate(self, n: int) -> None:
        self.rows = [self._build(row) for row in range(n)]

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Action for ``observation`` (``(n_obs,)`` or ``(n, n_obs)``), as SB3's ``predict``;
        rows where ``episode_start`` is True are redesigned for their new plant first."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs[None, :] if single else obs
        if batch.ndim != 2:
            raise ValueError(f"observation of shape {obs.shape}: expected (n_obs,) or (n, n_obs)")
        if batch.shape[0] != len(self.rows):
            self._allocate(batch.shape[0])
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            if starts.shape != (len(self.rows),):
                raise ValueError(
                    f"episode_start of shape {np.shape(episode_start)}: expected "
                    f"({len(self.rows)},), one flag per observation row"
                )
            for row in np.flatnonzero(starts):
                self.rows[row] = self._build(int(row))
        actions = [
            controller.predict(batch[row : row + 1])[0][0]
            for row, controller in enumerate(self.rows)
        ]
        action = np.asarray(actions, dtype=np.float32)
        return (action[0] if single else action), state

    def __repr__(self) -> str:
        return f"OracleController({self.controller_class.__name__}, {self.kwargs})"
