"""The single Gymnasium environment: one row of the batched :class:`CraneTask`."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from heave_gym.envs import layouts
from heave_gym.envs.config import EnvConfig, config_from
from heave_gym.envs.rendering import TRACE_LENGTH, render_modes
from heave_gym.envs.scenarios import Scenario
from heave_gym.envs.task import OBSERVATION_BOUND, CraneTask
from heave_gym.model.layout import P_LC

__all__ = ["HeaveCraneEnv", "observation_table"]


def observation_table(task: CraneTask) -> str:
    """The observation as a Markdown Num/Observation/Min/Max/Unit table."""
    lines = [
        "| Num | Observation | Min | Max | Unit | Scaling (value − center) / scale |",
        "|-----|-------------|-----|-----|------|------------------------------------|",
    ]
    layout = task.layout
    for k, (name, unit) in enumerate(zip(layout.names, layout.units, strict=True)):
        lines.append(
            f"| {k} | {name} | -{OBSERVATION_BOUND:g} | {OBSERVATION_BOUND:g} | {unit} | "
            f"center {layout.center[k]:.6g}, scale {layout.scale[k]:.6g} |"
        )
    return "\n".join(lines)


class HeaveCraneEnv(gym.Env[np.ndarray, np.ndarray]):
    """Set below from ``_DOC`` and the tables of :mod:`heave_gym.envs.layouts`."""

    # "human" needs pygame (extra render); "rgb_array" draws with NumPy when pygame is absent
    metadata: ClassVar[dict[str, Any]] = {"render_modes": render_modes(), "render_fps": 50}

    def __init__(
        self,
        config: EnvConfig | str | Path | Scenario | None = None,
        /,
        *,
        render_mode: str | None = None,
        **settings: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: expected None or one of "
                f"{self.metadata['render_modes']}"
            )
        self.config = config_from("HeaveCraneEnv", config, settings, extra=("render_mode",))
        self.task = CraneTask(1, self.config, batched=False)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(self.task.control_hz)}
        self.action_space = spaces.Box(-1.0, 1.0, (self.task.action_dim,), np.float32)
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.task.obs_dim,), np.float32
        )
        self._renderer: Any = None
        self._trace: deque[tuple[float, float]] = deque(maxlen=TRACE_LENGTH)
        self._stopped: str | None = None  # why step() needs a reset first (the task: before one)

    def observation_table(self) -> str:
        """The Num/Observation/Min/Max/Unit table of this configuration (Markdown)."""
        return observation_table(self.task)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, np.integer) and not isinstance(seed, np.bool_):
            seed = int(seed)  # Gymnasium's seeding takes Python integers only
        super().reset(seed=seed)
        self.task.reset_row(0, self.np_random)
        self._trace.clear()
        self._stopped = None
        info = self.task.row_info(0)
        if self.render_mode == "human":
            self.render()
        return self.task.observation[0].copy(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._stopped is not None:
            raise ResetNeeded(f"step() {self._stopped}: call reset() first")
        result = self.task.single_step(action)
        if result[2] or result[3]:  # the episode is over: a next step would run past its end
            self._stopped = "after the episode ended (terminated or truncated)"
        if self.render_mode == "human":
            self.render()
        return result

    def render(self) -> np.ndarray | None:
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or "
                "'human' to gym.make"
            )
            return None
        from heave_gym.envs.rendering import CraneRenderer

        if self._renderer is None:
            self._renderer = CraneRenderer(self.task.rig, self.render_mode, self.metadata)
        info = self.task.row_info(0)
        self._trace.append((float(info["tool_point"][0]), float(info["tool_point"][1])))
        return self._renderer.draw(
            q=info["q"],
            heave=info["platform_heave"],
            target=info["tool_point_ref"],
            trace=self._trace,
            time=info["time"],
            payload_length=float(self.task.batch.plant[0, P_LC]),  # the randomised one
            surge=float(info["platform_surge"]),
            pitch=float(info["platform_pitch"]),
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._stopped = "after close()"


_DOC = """
## Description

A redundant planar hydraulic crane (boom q1, knuckle q2, telescope q3, each driven by a
servo-valve-controlled cylinder) carries a payload on an unactuated hinge (angle q4 from the
downward vertical) while a Stewart platform heaves underneath it. The physics is the full hydraulic
model of ``heave_gym.model`` (4-DOF multibody, valve orifices, chamber pressures with bulk modulus,
friction, relief, end stops) or its fast ``kinematic`` tier, integrated with RK4 at 600 Hz
(kinematic tier: 100 Hz). The task is the source paper's (Kjelland et al.): keep the tool point on
a global reference and damp the payload. Scenarios: ``A`` (hold, payload released from 45°), ``B``
(straight line), ``C`` (sine heave 0.15 m at 0.2 Hz) and ``SeaState`` (JONSWAP heave, random
payload angle).

## Action Space

``Box(-1, 1, (n,), float32)``, scaled to physical limits; actions outside the box are
clipped to it and counted (``info["action_clipped"]``). NaN, infinite, non-real or wrongly
shaped actions raise ``ValueError``.

| action_mode | n | meaning of a = 1 |
|---|---|---|
| ``toolpoint_velocity`` (default) | 2 | tool-point velocity ``toolpoint_speed_limit``, frame L |
| ``joint_velocity`` | 3 | ``servo.joint_velocity_limits`` |
| ``valve`` | 3 | spool fully open |
| ``residual`` | 2 | ``residual_speed_limit`` added to the base controller's command |

The speed limits are analytic.yaml's (0.4 m/s and 0.05 m/s), the joint velocity limits
servo.yaml's (0.3 rad/s, 0.4 rad/s, 0.12 m/s); ``analytic=`` and ``servo=`` override them.

The inner layers (redundancy resolution, valve feed-forward + PID) run at the physics rate
inside the compiled kernel, the same code the analytic controller uses.

## Observation Space

``Box(-5, 5, (n_obs,), float32)``: measured values (sensor noise on by default), scaled
by (value − center) / scale and clipped to the box; ``HeaveCraneEnv.observation_table()``
prints the numbers of a given configuration.

{observation}

In the ``residual`` action mode the observation goes on with the base controller's command
and internal state (``residual_base``: ``"analytic"``, the paper's law, or ``"lqr-kf"``, the
model-based reference), as that base holds them after computing its command from this
observation:

{residual}

## Rewards

Dimensionless, per step, from the *true* state: the sum of the terms below
(``info["reward_terms"]``), with weights and scales set by ``reward_weights``
(``RewardWeights``: one field per term, ``<term>_scale`` for the scales).

{reward}

## Cost

``info["cost"]`` (Safety-Gymnasium convention) is the per-step sum of these terms
(``info["cost_terms"]``):

{cost}

## Info

The true (noise-free) quantities, plus ``reward_terms``, ``cost``, ``cost_terms``,
``action_clipped``, ``n_actions_clipped``, ``supply_energy`` (J) and, after a reset with
randomisation on, ``randomized`` (the drawn parameters ``{{path: value}}``):

{truth}

## Starting State

The scenario's tool point, reached by the joint configuration furthest from the joint
limits, at rest with holding pressures; the payload at the scenario's angle (plus a uniform
spread for SeaState). With ``randomize=True`` the rig parameters of ``randomize_ranges``
(default: payload mass, length and hinge damping, bulk modulus, valve flow, friction) are
drawn per episode.

## Episode End

Terminated when |q4| exceeds ``max_pendulum_angle`` (90°) or the global tool-point error
exceeds ``max_tool_point_error`` (0.5 m). Truncated at the scenario's duration, at any
``control_hz`` (the env keeps its own time limit; ``max_episode_steps`` ends it earlier).

## Arguments

``gym.make("HeaveCrane-ScenarioC-v0", **settings)`` or ``HeaveCraneEnv(config, **settings)``
with ``config`` an ``EnvConfig`` or a scenario; every setting is a field of
:class:`heave_gym.envs.EnvConfig`:

* ``scenario``: ``"A"``, ``"B"``, ``"C"``, ``"SeaState"``, a YAML path, a ``Scenario`` or a
  mapping of its fields (set by the id); ``scenario_overrides`` deep-merged onto it.
* ``model``: ``"hydraulic"`` (full model) or ``"kinematic"`` (steady-state actuators).
* ``action_mode``: see above.
* ``residual_base``: the residual mode's base controller, ``"analytic"`` (default) or
  ``"lqr-kf"`` (another value, or a base with another action mode, raises ``ValueError``).
* ``control_hz``, ``physics_hz``: agent and RK4 rates (Hz), the first a divisor of the second
  (``physics_hz`` default: the tier's rate).
* ``params``, ``servo``, ``analytic``: overrides merged onto ``configs/rig/nominal.yaml`` and
  ``configs/controllers/{{servo,analytic}}.yaml`` (nested mapping or YAML path).
* ``sensor_noise``: seeded sensor noise, in the observation and in the drive's pressures
  (quantisation and latency stay when off; docs/model.md §8).
* ``randomize`` / ``randomize_ranges``: per-episode rig randomisation, keyed by parameter
  path, e.g. ``randomize={{"pendulum.mass": [1.5, 3.0], "cylinders.*.valve_nominal_flow":
  {{"relative": [0.9, 1.1]}}}}`` (plain pairs are absolute values).
* ``reward_weights``: a ``RewardWeights`` or a mapping of its fields.
* ``max_pendulum_angle``, ``max_tool_point_error``, ``cost_pendulum_angle``: rad, m, rad.
* ``max_episode_steps``: an earlier truncation (steps).
* ``render_mode``: ``"human"`` (a pygame window, extra ``render``) or ``"rgb_array"`` (pygame
  when installed, else a NumPy rasteriser without the status line).

An unknown argument raises ``TypeError`` listing the valid ones; a bad value ``ValueError``
naming it. Stepping before ``reset()``, after the episode ended (terminated or truncated)
or after ``close()`` raises ``gymnasium.error.ResetNeeded``.

## Version History

* v0: initial release.
"""

HeaveCraneEnv.__doc__ = _DOC.format(
    observation=layouts.markdown("observation"),
    residual=layouts.markdown("residual"),
    reward=layouts.markdown("reward"),
    cost=layouts.markdown("cost"),
    truth=layouts.markdown("truth"),
)
