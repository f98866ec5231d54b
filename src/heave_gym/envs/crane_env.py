"""The single Gymnasium environment: one row of the batched :class:`CraneTask`."""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from heave_gym.envs.rendering import TRACE_LENGTH
from heave_gym.envs.scenarios import Scenario
from heave_gym.envs.task import OBSERVATION_BOUND, CraneTask, RandomizationRanges, RewardWeights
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
    """
    ## Description

    A redundant planar hydraulic crane (boom q1, knuckle q2, telescope q3, each driven by a
    servo-valve-controlled cylinder) carries a payload on an unactuated hinge (angle q4 from
    the downward vertical) while a Stewart platform heaves underneath it. The physics is the
    full hydraulic model of ``heave_gym.model`` (4-DOF multibody, valve orifices, chamber
    pressures with bulk modulus, friction, relief, end stops) or its fast ``kinematic`` tier,
    integrated at 1 kHz with RK4. The task is the source paper's (Kjelland et al.): keep the
    tool point on a global reference and damp the payload. Scenarios: ``A`` (hold, payload
    released from 45°), ``B`` (straight line), ``C`` (sine heave 0.15 m at 0.2 Hz) and
    ``SeaState`` (JONSWAP heave, random payload angle).

    ## Action Space

    ``Box(-1, 1, (n,), float32)``, scaled to physical limits; actions outside the box are
    clipped to it and counted (``info["action_clipped"]``). NaN, infinite or wrongly shaped
    actions raise ``ValueError``.

    | action_mode | n | meaning of a = 1 |
    |---|---|---|
    | ``toolpoint_velocity`` (default) | 2 | tool-point velocity 0.4 m/s, frame L |
    | ``joint_velocity`` | 3 | joint velocity limits 0.3 rad/s, 0.4 rad/s, 0.12 m/s |
    | ``valve`` | 3 | spool fully open |
    | ``residual`` | 2 | 0.1 m/s added to the analytic baseline's tool-point velocity command |

    The inner layers (redundancy resolution, valve feed-forward + PID) run at the 1 kHz physics
    rate inside the compiled kernel, the same code the analytic controller uses.

    ## Observation Space

    ``Box(-5, 5, (n_obs,), float32)``: measured values (sensor noise on by default), scaled
    to about [-1, 1] and clipped to the box; ``HeaveCraneEnv.observation_table()`` prints the
    table for a given configuration. With the default action mode:

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0–2 | joint positions q1, q2 (encoders), q3 (potentiometer) | rad, rad, m |
    | 3–5 | joint rates | rad/s, rad/s, m/s |
    | 6–7 | payload angle q4 and rate (IMU) | rad, rad/s |
    | 8–9 | tool point, frame L (from measured joints) | m |
    | 10–11 | reference, frame L (global reference minus measured heave) | m |
    | 12–13 | reference velocity, frame L | m/s |
    | 14–15 | tracking error, reference − tool point, frame L | m |
    | 16–17 | platform heave and heave rate (MRU) | m, m/s |
    | 18–23 | chamber pressures p_A then p_B (boom, knuckle, telescope) | Pa |
    | 24– | previous action | - |

    ## Rewards

    Dimensionless, per step, from the *true* state (``RewardWeights``):
    ``alive − tracking (e/0.1 m)² − 0.5 (q4/0.5 rad)² − 0.1 (q̇4/2 rad/s)² − 0.01 |a|²/n −
    0.05 |Δa|²/n``, with e the global tool-point error. The terms are in
    ``info["reward_terms"]`` and sum to the reward.

    ## Cost

    ``info["cost"]`` (Safety-Gymnasium convention) counts, per step, joint-stop contact, a
    chamber at relief pressure, valve saturation, and the payload beyond
    ``cost_pendulum_angle`` (30° by default); the parts are in ``info["cost_terms"]``.

    ## Starting State

    The scenario's tool point, reached by the joint configuration furthest from the joint
    limits, at rest with holding pressures; the payload at the scenario's angle (plus a uniform
    spread for SeaState). With ``randomize=True`` the plant's payload mass and length, hinge
    damping, bulk modulus, valve flow and friction are drawn per episode.

    ## Episode End

    Terminated when |q4| exceeds ``max_pendulum_angle`` (90°) or the global tool-point error
    exceeds ``max_tool_point_error`` (0.5 m). Truncated at the scenario's duration. The
    registered ``max_episode_steps`` (Gymnasium's ``TimeLimit``) assumes ``control_hz=50``; with
    another rate pass ``max_episode_steps=round(duration * control_hz)`` to ``gym.make``, or the
    time limit cuts the episode at the 50 Hz step count.

    ## Arguments

    ``gym.make("HeaveCrane-ScenarioC-v0", model="hydraulic", action_mode="toolpoint_velocity",
    control_hz=50, params=None, sensor_noise=True, randomize=False, reward_weights=None,
    render_mode=None)``

    * ``scenario``: ``"A"``, ``"B"``, ``"C"``, ``"SeaState"`` or a YAML path (set by the id).
    * ``model``: ``"hydraulic"`` (full model) or ``"kinematic"`` (steady-state actuators).
    * ``action_mode``: see above.
    * ``control_hz``: agent rate, a divisor of 1000 Hz.
    * ``params``: overrides merged onto ``configs/rig/nominal.yaml`` (nested dict or YAML path).
    * ``sensor_noise``: seeded sensor noise and quantisation (quantisation stays when off).
    * ``randomize`` / ``randomize_ranges``: per-episode plant randomisation.
    * ``reward_weights``: a ``RewardWeights`` or a mapping of its fields.
    * ``max_pendulum_angle``, ``max_tool_point_error``, ``cost_pendulum_angle``: rad, m, rad.
    * ``render_mode``: ``"human"`` or ``"rgb_array"`` (pygame).

    An unknown argument raises ``TypeError`` listing the valid ones.

    ## Version History

    * v0: initial release.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        scenario: str | Path | Scenario = "A",
        model: str = "hydraulic",
        action_mode: str = "toolpoint_velocity",
        control_hz: float = 50.0,
        params: Mapping[str, Any] | str | Path | None = None,
        sensor_noise: bool = True,
        randomize: bool = False,
        randomize_ranges: RandomizationRanges | None = None,
        reward_weights: RewardWeights | Mapping[str, float] | None = None,
        max_pendulum_angle: float = math.pi / 2,
        max_tool_point_error: float = 0.5,
        cost_pendulum_angle: float = math.radians(30.0),
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: expected None or one of "
                f"{self.metadata['render_modes']}"
            )
        self.task = CraneTask(
            1,
            scenario=scenario,
            model=model,
            action_mode=action_mode,
            control_hz=control_hz,
            params=params,
            sensor_noise=sensor_noise,
            randomize=randomize,
            randomize_ranges=randomize_ranges,
            reward_weights=reward_weights,
            max_pendulum_angle=max_pendulum_angle,
            max_tool_point_error=max_tool_point_error,
            cost_pendulum_angle=cost_pendulum_angle,
        )
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(self.task.control_hz)}
        self.action_space = spaces.Box(-1.0, 1.0, (self.task.action_dim,), np.float32)
        self.observation_space = spaces.Box(
            -OBSERVATION_BOUND, OBSERVATION_BOUND, (self.task.obs_dim,), np.float32
        )
        self._renderer: Any = None
        self._trace: deque[tuple[float, float]] = deque(maxlen=TRACE_LENGTH)
        self._closed = False

    # gymnasium passes unknown kwargs straight to __init__; list the valid ones in the error
    def __new__(cls, *args: Any, **kwargs: Any) -> HeaveCraneEnv:
        import inspect

        valid = [name for name in inspect.signature(cls.__init__).parameters if name != "self"]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise TypeError(
                f"{cls.__name__} got unknown argument(s) {unknown}; valid arguments: {valid}"
            )
        return super().__new__(cls)

    def observation_table(self) -> str:
        """The Num/Observation/Min/Max/Unit table of this configuration (Markdown)."""
        return observation_table(self.task)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.task.reset_row(0, self.np_random)
        self._trace.clear()
        info = self.task.row_info(0)
        if self.render_mode == "human":
            self.render()
        return self.task.observation[0].copy(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self.task.step(action)
        info = self.task.row_info(0, result)
        if self.render_mode == "human":
            self.render()
        return (
            self.task.observation[0].copy(),
            float(result["reward"][0]),
            bool(result["terminated"][0]),
            bool(result["truncated"][0]),
            info,
        )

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
        )

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self._closed = True
