"""Rendering: the pygame drawing of :class:`heave_gym.envs.rendering.CraneRenderer` and the
env's ``render()`` (rgb_array, human under SDL's dummy video driver, RecordVideo)."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame is imported anywhere
os.environ["SDL_AUDIODRIVER"] = "dummy"
os.environ["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"

import copy
import math
import sys
from collections import deque
from collections.abc import Iterator
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.envs import rendering
from heave_gym.envs.rendering import TRACE_LENGTH, CraneRenderer
from heave_gym.model.hydraulics import cylinder_geometry
from heave_gym.model.kinematics import inverse_kinematics
from heave_gym.model.layout import pack_params
from heave_gym.params import load_rig
from heave_gym.sim.simulator import payload_position, tool_point

pygame = pytest.importorskip("pygame")

RIG = load_rig()
START = inverse_kinematics(RIG, (1.0, 1.0))
assert START is not None
METADATA = {"render_fps": 50}


@pytest.fixture
def renderer() -> Iterator[CraneRenderer]:
    r = CraneRenderer(RIG, "rgb_array", METADATA)
    yield r
    r.close()


def _frame(r: CraneRenderer, q4: float = 0.0, heave: float = 0.0, **kw: object) -> np.ndarray:
    frame = r.draw(q=(*START, q4), heave=heave, target=(1.0, 1.0), **kw)
    assert frame is not None
    return frame


def _colours(frame: np.ndarray) -> int:
    return len(np.unique(frame.reshape(-1, 3), axis=0))


# --- the renderer -------------------------------------------------------------------------------
def test_rgb_array_is_an_image(renderer: CraneRenderer) -> None:
    trace = [(1.0 + 0.01 * k, 1.0) for k in range(20)]
    frame = _frame(renderer, q4=0.3, trace=trace, time=1.5)
    assert frame.shape == (450, 600, 3)
    assert frame.dtype == np.uint8
    assert frame.flags["C_CONTIGUOUS"]
    assert _colours(frame) >= 8  # sky, sea, steel, boom, cylinders, payload, target, trace…
    # every drawn colour of the palette is present
    for colour in (rendering.SKY, rendering.SEA, rendering.BOOM, rendering.PAYLOAD):
        assert np.any(np.all(frame == colour, axis=2)), colour


def test_frame_is_a_copy(renderer: CraneRenderer) -> None:
    first = _frame(renderer, q4=0.0)
    kept = first.copy()
    _frame(renderer, q4=1.0)  # redrawing the shared surface must not change the old frame
    np.testing.assert_array_equal(first, kept)


def test_payload_angle_changes_the_frame(renderer: CraneRenderer) -> None:
    a = _frame(renderer, q4=0.0)
    b = _frame(renderer, q4=0.8)
    assert np.any(a != b)
    # the payload disc sits at C = P + L_C (sin q4, −cos q4)
    for q4, frame in ((0.0, a), (0.8, b)):
        cx, cy = renderer.to_screen(*renderer.geometry((*START, q4), 0.0)["payload"])
        assert tuple(frame[cy, cx]) == rendering.PAYLOAD


def test_heave_moves_the_platform_and_the_crane(renderer: CraneRenderer) -> None:
    a = _frame(renderer, heave=0.0)
    b = _frame(renderer, heave=0.2)
    assert np.any(a != b)
    x0, x1, y0, y1 = rendering.DECK
    x, y = 0.5 * (x0 + x1) + 0.3, 0.5 * (y0 + y1)  # a point on the deck, off the pedestal
    for z, frame, other in ((0.0, a, b), (0.2, b, a)):
        col, row = renderer.to_screen(x, y + z)
        assert tuple(frame[row, col]) == rendering.DECK_COLOUR
        assert tuple(other[row, col]) != rendering.DECK_COLOUR
    # the ground line is fixed
    ground = renderer.to_screen(0.0, rendering.GROUND_Y - 0.02)
    assert tuple(a[ground[1], 5]) == tuple(b[ground[1], 5]) == rendering.SEA


def test_surge_and_pitch_move_the_crane_and_the_payload_where_they_should() -> None:
    """The platform's full pose: every drawn point of frame L is (x, z) + R(θ) l, so the tool
    point is where the simulator's frame-L tool point lands in the global frame (eq. P4
    inverted), the payload hangs at q4 + θ from the true vertical, and a pitched frame
    differs from an unpitched one on the deck: a deck point off the pedestal is deck-coloured
    in the pitched frame only at its pitched place."""
    r = CraneRenderer(RIG, "rgb_array", METADATA)
    p = pack_params(RIG)
    q = np.array([*START, 0.1])
    surge, heave, pitch = 0.15, -0.1, 0.2
    flat = {k: np.array(v) for k, v in r.geometry(q, heave).items()}
    moved = {k: np.array(v) for k, v in r.geometry(q, heave, surge=surge, pitch=pitch).items()}
    c, s_ = math.cos(pitch), math.sin(pitch)
    rotation = np.array([[c, -s_], [s_, c]])
    state = np.zeros((1, 20))
    state[0, :4] = q
    local_tip = tool_point(p, state)[0]
    origin = np.array([surge, heave])
    np.testing.assert_allclose(moved["joint1"], origin, atol=1e-12)
    np.testing.assert_allclose(moved["tool_point"], origin + rotation @ local_tip, atol=1e-12)
    hang = moved["payload"] - moved["tool_point"]
    assert math.atan2(hang[0], -hang[1]) == pytest.approx(q[3] + pitch, abs=1e-12)
    # the pose moves the tool point by more than the surge and heave alone
    assert np.linalg.norm(moved["tool_point"] - (flat["tool_point"] + [surge, 0.0])) > 0.1
    a = r.draw(q=q, heave=heave, target=(1.0, 1.0))
    b = r.draw(q=q, heave=heave, target=(1.0, 1.0), surge=surge, pitch=pitch)
    assert a is not None and b is not None and np.any(a != b)
    _, x1, y0, y1 = rendering.DECK
    point = (x1 - 0.1, 0.5 * (y0 + y1))  # on the deck, near its end, off the pedestal
    pitched = r.to_screen(*(origin + rotation @ np.array(point)))
    flat_place = r.to_screen(point[0], point[1] + heave)
    for frame, here, there in ((b, pitched, flat_place), (a, flat_place, pitched)):
        assert tuple(frame[here[1], here[0]]) == rendering.DECK_COLOUR
        assert tuple(frame[there[1], there[0]]) != rendering.DECK_COLOUR
    r.close()


def test_the_env_draws_the_vessel_pose() -> None:
    """A Vessel env's frame is drawn at the platform's surge and pitch: it differs from the
    frame the heave alone would give at the same joints."""
    env = gym.make("HeaveCrane-Vessel-v0", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        for _ in range(50):
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        frame = env.render()
        info = env.unwrapped.task.row_info(0)
        assert abs(info["platform_pitch"]) > 1e-3
        heave_only = env.unwrapped._renderer.draw(
            q=info["q"], heave=info["platform_heave"], target=info["tool_point_ref"],
            time=info["time"],
        )  # fmt: skip
        assert np.any(frame != heave_only)
    finally:
        env.close()


def test_geometry_matches_the_model() -> None:
    """Drawn points are the model's: tool point, payload, and the cylinder pin distances."""
    r = CraneRenderer(RIG, "rgb_array", METADATA)
    p = pack_params(RIG)
    rng = np.random.default_rng(3)
    (lo1, hi1), (lo2, hi2), (lo3, hi3) = RIG.joint_limits.as_list()
    for _ in range(50):
        q = np.array([rng.uniform(lo1, hi1), rng.uniform(lo2, hi2), rng.uniform(lo3, hi3), 0.0])
        q[3] = rng.uniform(-math.pi, math.pi)
        z = rng.uniform(-0.3, 0.3)
        g = {k: np.array(v) for k, v in r.geometry(q, z).items()}
        state = np.zeros((1, 20))
        state[0, :4] = q
        shift = np.array([0.0, z])
        np.testing.assert_allclose(g["joint1"], shift, atol=1e-12)
        np.testing.assert_allclose(g["tool_point"], tool_point(p, state)[0] + shift, atol=1e-12)
        np.testing.assert_allclose(g["payload"], payload_position(p, state)[0] + shift, atol=1e-12)
        for joint, name in ((0, "boom"), (1, "knuckle")):
            extension, _ = cylinder_geometry(p, joint, float(q[joint]))
            cyl = RIG.cylinders.as_list()[joint]
            drawn = np.linalg.norm(g[f"{name}_cyl_link"] - g[f"{name}_cyl_base"])
            assert drawn == pytest.approx(extension + cyl.closed_length, abs=1e-12)
        # the telescope beam ends at the tool point and has the rig's length
        beam = np.linalg.norm(g["tool_point"] - g["beam_start"])
        assert beam == pytest.approx(RIG.links.telescope.length, abs=1e-12)
        rod = np.linalg.norm(g["tele_rod_end"] - g["tele_cyl_end"])
        assert rod == pytest.approx(q[2], abs=1e-12)
    r.close()


def test_long_trace_and_offscreen_points(renderer: CraneRenderer) -> None:
    trace = [(5.0 * math.cos(k / 50), 5.0 * math.sin(k / 50)) for k in range(1000)]
    frame = _frame(renderer, trace=trace)
    assert frame.shape == (450, 600, 3)
    # a non-finite trace (never produced by the env) is skipped, not drawn
    _frame(renderer, trace=[(math.nan, 0.0), (1.0, 1.0)])


def test_trace_as_deque_and_payload_length(renderer: CraneRenderer) -> None:
    trace = deque(((1.0 + 0.001 * k, 1.0) for k in range(500)), maxlen=TRACE_LENGTH)
    from_deque = _frame(renderer, trace=trace)
    np.testing.assert_array_equal(from_deque, _frame(renderer, trace=list(trace)))
    # a randomised plant's payload length moves the disc
    long = renderer.geometry((*START, 0.0), 0.0, payload_length=0.35)["payload"]
    short = renderer.geometry((*START, 0.0), 0.0)["payload"]
    assert long[1] == pytest.approx(short[1] - 0.05)
    frame = _frame(renderer, payload_length=0.35)
    assert tuple(frame[renderer.to_screen(*long)[::-1]]) == rendering.PAYLOAD


def test_text_is_skipped_without_fonts(
    renderer: CraneRenderer, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken_font(*args: object) -> None:
        raise pygame.error("no fonts")

    monkeypatch.setattr(pygame.font, "Font", broken_font)
    frame = _frame(renderer, time=3.0)
    assert _colours(frame) >= 8
    assert renderer._canvas._font_failed


def test_missing_pygame_raises_dependency_not_installed(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pygame", None)  # makes `import pygame` fail
    for mode, canvas in (("human", None), ("rgb_array", "pygame")):
        with pytest.raises(gym.error.DependencyNotInstalled, match=r"heave_gym\[render\]"):
            CraneRenderer(RIG, mode, METADATA, canvas=canvas)
    assert CraneRenderer(RIG, "rgb_array", METADATA).canvas_kind == "array"  # no pygame needed


def test_the_array_canvas_draws_the_scene_where_pygame_does() -> None:
    """Both canvases draw one scene: the same pixels carry the payload, the boom and the sky."""
    frames = {}
    for canvas in ("pygame", "array"):
        r = CraneRenderer(RIG, "rgb_array", METADATA, canvas=canvas)
        frames[canvas] = _frame(r, q4=0.3)
    probe = CraneRenderer(RIG, "rgb_array", METADATA, canvas="array")
    g = probe.geometry((*START, 0.3), 0.0)
    mid_boom = tuple(0.5 * (a + b) for a, b in zip(g["joint1"], g["joint2"], strict=True))
    for point, colour in ((g["payload"], rendering.PAYLOAD), (mid_boom, rendering.BOOM)):
        x, y = probe.to_screen(*point)
        for canvas, frame in frames.items():
            assert tuple(frame[y, x]) == colour, (canvas, point)
    # away from the edges (anti-aliasing, the status line) the two agree almost everywhere
    same = np.all(frames["pygame"][40:] == frames["array"][40:], axis=-1)
    assert same.mean() > 0.97, same.mean()


def test_bad_render_mode() -> None:
    with pytest.raises(ValueError, match="render_mode"):
        CraneRenderer(RIG, "ansi", METADATA)


def test_renderer_close_is_idempotent_and_drawing_resumes() -> None:
    r = CraneRenderer(RIG, "rgb_array", METADATA)
    _frame(r)
    r.close()
    r.close()
    assert _frame(r).shape == (450, 600, 3)
    r.close()


# --- through the env ------------------------------------------------------------------------------
def test_env_rgb_array_shows_heave() -> None:
    env = gym.make("HeaveCrane-ScenarioC-v0", render_mode="rgb_array", model="kinematic")
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray)
    assert first.shape == (450, 600, 3)
    assert first.dtype == np.uint8
    assert _colours(first) >= 8
    for _ in range(50):  # 1 s: the sine heave is at 0.15 sin(0.4 π) ≈ 0.14 m
        env.step(np.zeros(2, dtype=np.float32))
    second = env.render()
    assert np.any(first != second)
    env.close()
    env.close()


def test_env_human_mode_runs() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0", render_mode="human", model="kinematic")
    env.reset(seed=0)  # renders
    for _ in range(3):
        assert env.render() is None
        env.step(env.action_space.sample())
    env.close()
    env.close()
    assert env.unwrapped._renderer is None


def test_env_render_without_mode_warns() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    env.close()


def test_env_with_renderer_deep_copies() -> None:
    env = gym.make("HeaveCrane-ScenarioA-v0", render_mode="rgb_array", model="kinematic")
    env.reset(seed=0)
    frame = env.render()
    twin = copy.deepcopy(env)
    np.testing.assert_array_equal(twin.render(), frame)  # same state, same picture
    twin.close()
    env.close()


def test_record_video_writes_mp4(tmp_path: Path) -> None:
    pytest.importorskip("moviepy")
    # scenario C with zero action drifts 0.05 m off the global target in ≈ 0.28 s: a short episode
    env = gym.make(
        "HeaveCrane-ScenarioC-v0",
        render_mode="rgb_array",
        model="kinematic",
        max_tool_point_error=0.05,
    )
    folder = tmp_path / "videos"  # RecordVideo warns if its folder already exists
    env = gym.wrappers.RecordVideo(
        env, video_folder=str(folder), episode_trigger=lambda _: True, disable_logger=True
    )
    env.reset(seed=0)
    for _ in range(100):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated
    env.close()
    videos = list(folder.glob("*.mp4"))
    assert videos, list(folder.iterdir())
    assert videos[0].stat().st_size > 0
