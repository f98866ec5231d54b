"""Rendering without pygame: ``rgb_array`` draws with the NumPy canvas, so Gymnasium's
``check_env`` (which renders every advertised render mode) passes on an install without the
``render`` extra (README command 1's ``.[plot,rl]``)."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.envs import HeaveCraneEnv, rendering
from heave_gym.envs.rendering import ArrayCanvas, CraneRenderer
from heave_gym.model.kinematics import inverse_kinematics
from heave_gym.params import load_rig


@pytest.fixture
def no_pygame(monkeypatch: pytest.MonkeyPatch) -> None:
    """An install without pygame: its import fails, and the env offers what that leaves."""
    monkeypatch.setitem(sys.modules, "pygame", None)
    monkeypatch.setitem(sys.modules, "pygame.gfxdraw", None)
    modes = rendering.render_modes()
    monkeypatch.setattr(
        HeaveCraneEnv, "metadata", {**HeaveCraneEnv.metadata, "render_modes": modes}
    )


def test_without_pygame_only_rgb_array_is_offered(no_pygame: None) -> None:
    assert not rendering.pygame_available()
    assert rendering.render_modes() == ["rgb_array"]
    with pytest.raises(ValueError, match="render_mode"):
        HeaveCraneEnv(render_mode="human")  # (gym.make would wrap it in HumanRendering)


@pytest.mark.parametrize("env_id", ["HeaveCrane-ScenarioC-v0", "HeaveCrane-Vessel-v0"])
def test_check_env_passes_without_pygame(no_pygame: None, env_id: str) -> None:
    env = gym.make(env_id)
    check_env(env.unwrapped)
    env.close()


def test_rgb_array_without_pygame_draws_the_payload_where_it_hangs(no_pygame: None) -> None:
    rig = load_rig()
    start = inverse_kinematics(rig, (1.0, 1.0))
    assert start is not None
    r = CraneRenderer(rig, "rgb_array", {"render_fps": 50})
    assert r.canvas_kind == "array"
    frames = {}
    for q4 in (0.0, 0.4):
        frame = r.draw(q=(*start, q4), heave=0.0, target=(1.0, 1.0))
        assert frame is not None and frame.shape == (450, 600, 3) and frame.dtype == np.uint8
        x, y = r.to_screen(*r.geometry((*start, q4), 0.0)["payload"])
        assert tuple(frame[y, x]) == rendering.PAYLOAD
        frames[q4] = frame
    assert not np.array_equal(frames[0.0], frames[0.4])  # the swing moves the payload
    env = gym.make("HeaveCrane-ScenarioC-v0", render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert isinstance(image, np.ndarray) and image.shape == (450, 600, 3)
    env.close()


def test_array_canvas_primitives() -> None:
    canvas = ArrayCanvas(20, 10)
    canvas.fill((1, 2, 3))
    canvas.polygon([(2, 2), (8, 2), (8, 6), (2, 6)], (9, 9, 9))
    assert tuple(canvas.pixels[4, 5]) == (9, 9, 9) and tuple(canvas.pixels[8, 5]) == (1, 2, 3)
    canvas.circle(15, 5, 2, (7, 7, 7))
    assert tuple(canvas.pixels[5, 15]) == (7, 7, 7) and tuple(canvas.pixels[5, 18]) == (1, 2, 3)
    canvas.polyline([(0, 9), (19, 9)], (5, 5, 5), 1)
    assert (canvas.pixels[9, :, 0] == 5).all()
    canvas.polygon([(-50, -50), (-40, -50), (-40, -40)], (0, 0, 0))  # off the canvas: nothing
    frame = canvas.frame()
    frame[0, 0] = (0, 0, 0)
    assert tuple(canvas.pixels[0, 0]) == (1, 2, 3)  # a copy
