"""Controllers that act on a heave_gym environment through its observations.

:class:`AnalyticController` is the source paper's controller (docs/model.md §9) with the
Stable-Baselines3 ``predict()`` interface, so one evaluator serves it and the RL agents;
:class:`LQRKFController` the model-based reference (``lqr-kf``: full-state LQR with a Kalman
filter, docs/model.md §11.3). Both are designed on the task's design rig, never on a randomised
or a split's plant; :class:`OracleController` redesigns either for each episode's true plant.
:class:`StructuredPolicy` is a learned linear dynamic output-feedback controller, saved as plain
JSON (:func:`load_structured_policy`; trained by ``heave-gym evolve``, docs/training.md,
"Structured policies by CMA-ES").
"""

from __future__ import annotations

from heave_gym.controllers.analytic import VALVE_MODE_PID, AnalyticController
from heave_gym.controllers.lqr_kf import LQRKFController
from heave_gym.controllers.oracle import OracleController
from heave_gym.controllers.structured import StructuredPolicy, load_structured_policy

__all__ = [
    "VALVE_MODE_PID",
    "AnalyticController",
    "LQRKFController",
    "OracleController",
    "StructuredPolicy",
    "load_structured_policy",
]
