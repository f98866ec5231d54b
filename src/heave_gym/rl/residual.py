"""Residual RL as the literature sets it up: start at the base controller, learn a correction.

In the env's ``residual`` action mode the action a ∈ [−1, 1]² is added, times
``analytic.residual_speed_limit``, to a base controller's tool-point velocity command
(``residual_base``: the paper's law or the model-based reference ``lqr-kf``), and the
observation ends with that base's command and internal state (``layouts.RESIDUAL_OBSERVATION``).
Three things make an untrained residual agent *be* its base controller and let it improve on it
without first making it worse (docs/training.md, "Residual RL"):

* **Zero-initialised output** (:func:`zero_residual_output`). The actor's mean layer has zero
  weights and bias, so the deterministic action is exactly 0 (tanh(0) = 0) whatever the
  observation: the untrained agent reproduces the base's episode bit for bit. Silver et al.
  (2018, *Residual Policy Learning*) initialise the residual's last layer to zero for this
  reason; Johannink et al. (2019, *Residual Reinforcement Learning for Robot Control*) add
  the learned policy to a hand-designed feedback controller, so learning starts from it.
* **No uniform warm-up.** SB3's off-policy algorithms act uniformly in [−1, 1] for their first
  ``learning_starts`` steps, which in residual mode means full-scale random corrections; with
  ``use_sde_at_warmup`` the warm-up acts with the (zero-mean, small) policy instead, so the
  replay buffer starts with the base controller's own transitions plus small exploration.
* **Critic burn-in** (:class:`ResidualSAC`, ``actor_burn_in``). For the first ``actor_burn_in``
  env steps only the critic learns: the actor and the entropy coefficient stay as initialised.
  An untrained critic's gradient would otherwise move the actor away from the base before the
  critic can tell a better correction from a worse one; Silver et al. (2018) train the critic
  alone for a burn-in period for this reason.

The config keys are ``configs/agents/sac.yaml``'s ``residual:`` block, merged over the env id's
block when the run's ``env_kwargs`` set ``action_mode: residual``
(:func:`heave_gym.rl.hyperparameters.load_hyperparameters`).
"""

from __future__ import annotations

from typing import Any

import torch
from stable_baselines3 import SAC

from heave_gym.rl.hyperparameters import RESIDUAL_KEYS, is_residual, residual_settings

__all__ = [
    "RESIDUAL_KEYS",
    "ResidualSAC",
    "is_residual",
    "residual_settings",
    "zero_residual_output",
]


def zero_residual_output(model: Any) -> None:
    """Zero the actor's mean layer (weights and bias) of an SB3 SAC (or TQC) model, so that its
    deterministic action is exactly 0 for every observation (module notes).

    The exploration is left to the policy's ``log_std_init``: with gSDE (``use_sde``) the
    noise of action k is ε_k = Σ_j z_j θ_jk, θ_jk ~ N(0, exp(log_std_init)²), z the last hidden
    layer's features; without gSDE the log-std layer is made state-independent, zero weights
    and bias ``log_std_init``.

    Raises
    ------
    ValueError
        For a model without a SAC-style actor (``actor.mu``).
    """
    actor = getattr(model, "actor", None)
    mu = getattr(actor, "mu", None)
    if mu is None:
        raise ValueError(
            f"zero_init: {type(model).__name__} has no SAC-style actor (actor.mu); expected "
            "SAC or TQC"
        )
    layers = [m for m in mu.modules() if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        for layer in layers:
            layer.weight.zero_()
            layer.bias.zero_()
        if not actor.use_sde and isinstance(actor.log_std, torch.nn.Linear):
            actor.log_std.weight.zero_()
            actor.log_std.bias.fill_(float(actor.log_std_init))


class ResidualSAC(SAC):
    """SB3's SAC with a critic burn-in: for the first ``actor_burn_in`` env steps of a run
    (``num_timesteps``, the warm-up included) the critic learns while the actor and the
    entropy coefficient keep their values (module notes; Silver et al. 2018, Johannink et al.
    2019).

    The burn-in sets the learning rate of the actor's and the entropy coefficient's Adam
    optimisers to 0 after SAC's own schedule update: Adam's step is then exactly 0, so their
    parameters do not move, while the critic and its target update as usual. A saved model
    loads as a plain :class:`~stable_baselines3.SAC` (the burn-in is a training matter only).

    Parameters
    ----------
    actor_burn_in
        Env steps during which the actor is not updated (0: plain SAC).
    *args, **kwargs
        SAC's.
    """

    def __init__(self, *args: Any, actor_burn_in: int = 0, **kwargs: Any) -> None:
        if (
            isinstance(actor_burn_in, bool)
            or int(actor_burn_in) != actor_burn_in
            or (actor_burn_in < 0)
        ):
            raise ValueError(
                f"actor_burn_in = {actor_burn_in!r}: expected a number of env steps >= 0"
            )
        self.actor_burn_in = int(actor_burn_in)
        super().__init__(*args, **kwargs)

    @property
    def actor_frozen(self) -> bool:
        """Whether the burn-in holds the actor at this step."""
        return self.num_timesteps < self.actor_burn_in

    def _update_learning_rate(self, optimizers: Any) -> None:
        super()._update_learning_rate(optimizers)
        frozen = self.actor_frozen
        self.logger.record("train/actor_frozen", int(frozen))
        if not frozen:
            return
        for optimizer in (self.actor.optimizer, self.ent_coef_optimizer):
            if optimizer is not None:
                for group in optimizer.param_groups:
                    group["lr"] = 0.0
