"""Drawing of the heave crane, in the manner of Gymnasium's classic-control envs.

Two canvases draw the same scene: pygame's (anti-aliased, with the status line; needed for
``"human"``, extra ``render``) and a small NumPy rasteriser (:class:`ArrayCanvas`, no
dependency), which ``"rgb_array"`` uses when pygame is not installed, so that Gymnasium's
``check_env`` (which renders every advertised mode) passes on every install.

:class:`CraneRenderer` draws one frame of the rig in a fixed window of the *global* frame
(metres, axis 1 horizontal toward the tool, axis 2 up): the fixed ground/sea line, the Stewart
platform whose deck heaves by z, the crane pedestal on the deck, the boom, link 2 with the
telescope beam sliding out of it, the three cylinders between their pins, the pendulum with its
payload, the target tool point, a trace of recent tool points and a status line. The crane's
geometry is computed in its local frame L (origin at joint 1) and shifted by (0, z).

Cylinder drawing convention (the model only fixes the pin distances and the angle between the
pin rays, θ = angle_offset + q, docs/model.md §3.1; this is one layout that realises it exactly):

* boom cylinder (q1): base pin on the pedestal at ``pin_base`` from joint 1 along the fixed
  direction −angle_offset (below the horizontal, toward the tool); boom pin at ``pin_link``
  along the boom, direction q1. The angle between the rays is q1 + angle_offset.
* knuckle cylinder (q2): boom pin at ``pin_base`` from joint 2 along q1 + π + angle_offset
  (behind joint 2, below the boom); link-2 pin on a lever at ``pin_link`` behind joint 2 along
  q1 − q2 + π (link 2 continued backwards). The angle between the rays is q2 + angle_offset.
* telescope cylinder (q3): parallel to link 2, barrel on the outer tube, rod end on the beam.

Reflecting both pins of a cylinder through its joint leaves the pin distance unchanged, so the
mirrored layout would be equally valid; this one is the usual knuckle-boom arrangement.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from heave_gym.params import RigParams

__all__ = ["TRACE_LENGTH", "ArrayCanvas", "CraneRenderer", "pygame_available", "render_modes"]

TRACE_LENGTH = 300  # recent tool points drawn as the trace

# fixed world window (global frame, m) and scenery; the screen's aspect sets the top edge
WORLD_LEFT, WORLD_RIGHT, WORLD_BOTTOM = -0.8, 2.2, -1.0
GROUND_Y = -0.95  # global height of the fixed ground/sea line (m)
BASE_PLATE = (-0.65, 0.65, GROUND_Y, GROUND_Y + 0.05)  # x0, x1, y0, y1 of the fixed base (global)
DECK = (-0.6, 0.6, -0.50, -0.45)  # Stewart platform deck (local frame, moves with z)
PEDESTAL_HALF_WIDTH = 0.07  # m
# Stewart platform legs in side view: (x on the base plate, x on the deck)
LEGS = ((-0.55, -0.40), (-0.25, -0.45), (-0.15, 0.05), (0.15, -0.05), (0.25, 0.45), (0.55, 0.40))
TELESCOPE_CYLINDER = (0.05, 0.45, 0.045)  # barrel start and end along link 2, offset (m)

# colours (RGB)
SKY = (246, 246, 242)
SEA = (96, 146, 196)
GROUND = (40, 60, 90)
STEEL = (120, 124, 132)
DECK_COLOUR = (90, 94, 104)
BOOM = (232, 150, 36)
KNUCKLE = (214, 120, 30)
BEAM = (200, 202, 208)
BARREL = (64, 68, 78)
ROD = (176, 180, 190)
JOINT = (30, 30, 30)
ROPE = (20, 20, 20)
PAYLOAD = (196, 44, 52)
TARGET = (0, 150, 60)
TRACE = (40, 90, 210)
TEXT = (10, 10, 10)


def _unit(angle: float) -> tuple[float, float]:
    return math.cos(angle), math.sin(angle)


def _platform_point(
    point: tuple[float, float], surge: float, heave: float, pitch: float
) -> tuple[float, float]:
    """The global point (m) of ``point`` (m) given in frame L: (x, z) + R(θ) l for the
    platform's surge x, heave z (m) and pitch θ (rad)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return surge + c * point[0] - s * point[1], heave + s * point[0] + c * point[1]


def pygame_available() -> bool:
    """Whether pygame can be imported (without importing it)."""
    import importlib.util
    import sys

    if "pygame" in sys.modules:
        return sys.modules["pygame"] is not None  # None: an import that is made to fail
    try:
        return importlib.util.find_spec("pygame") is not None
    except (ImportError, ValueError):
        return False


def render_modes() -> list[str]:
    """The render modes this install offers: ``"rgb_array"`` always (NumPy), ``"human"`` with
    pygame (a window)."""
    return ["human", "rgb_array"] if pygame_available() else ["rgb_array"]


Point = tuple[float, float]
Colour = tuple[int, int, int]


class ArrayCanvas:
    """A NumPy rasteriser of the few primitives the crane is drawn with: filled convex
    polygons, discs and polylines, in pixels (x right, y down). No anti-aliasing and no text
    (the status line needs pygame's fonts)."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = int(width), int(height)
        self.pixels = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def fill(self, colour: Colour, rect: tuple[int, int, int, int] | None = None) -> None:
        """Fill the canvas, or the rectangle (x, y, width, height)."""
        if rect is None:
            self.pixels[:] = colour
            return
        x, y, w, h = rect
        self.pixels[max(y, 0) : max(y + h, 0), max(x, 0) : max(x + w, 0)] = colour

    def polygon(self, points: Sequence[Point], colour: Colour) -> None:
        """Fill the convex polygon through ``points`` (either winding)."""
        pts = np.asarray(points, dtype=np.float64)
        x0, y0 = np.floor(pts.min(axis=0)).astype(int)
        x1, y1 = np.ceil(pts.max(axis=0)).astype(int)
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, self.width - 1), min(y1, self.height - 1)
        if x1 < x0 or y1 < y0:
            return
        ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        inside_pos = np.ones(xs.shape, dtype=bool)
        inside_neg = np.ones(xs.shape, dtype=bool)
        for (ax, ay), (bx, by) in zip(pts, np.roll(pts, -1, axis=0), strict=True):
            cross = (bx - ax) * (ys - ay) - (by - ay) * (xs - ax)
            inside_pos &= cross >= -0.5
            inside_neg &= cross <= 0.5
        self.pixels[y0 : y1 + 1, x0 : x1 + 1][inside_pos | inside_neg] = colour

    def circle(self, cx: int, cy: int, radius: int, colour: Colour) -> None:
        """Fill the disc of ``radius`` pixels around (cx, cy)."""
        x0, x1 = max(cx - radius, 0), min(cx + radius, self.width - 1)
        y0, y1 = max(cy - radius, 0), min(cy + radius, self.height - 1)
        if x1 < x0 or y1 < y0:
            return
        ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
        disc = (xs - cx) ** 2 + (ys - cy) ** 2 <= radius * radius
        self.pixels[y0 : y1 + 1, x0 : x1 + 1][disc] = colour

    def polyline(self, points: Sequence[Point], colour: Colour, width: float) -> None:
        """Segments through ``points``, ``width`` pixels wide."""
        half = max(0.5 * width, 0.75)
        for (ax, ay), (bx, by) in itertools.pairwise(points):
            norm = math.hypot(bx - ax, by - ay)
            if norm < 1e-9:
                continue
            nx, ny = -(by - ay) / norm * half, (bx - ax) / norm * half
            self.polygon(
                [(ax + nx, ay + ny), (bx + nx, by + ny), (bx - nx, by - ny), (ax - nx, ay - ny)],
                colour,
            )

    def text(self, text: str, colour: Colour, at: tuple[int, int]) -> None:
        """No fonts here: the status line is left out."""

    def frame(self) -> np.ndarray:
        """The (H, W, 3) uint8 pixels (a copy)."""
        return self.pixels.copy()


class _PygameCanvas:
    """The same primitives on a pygame surface, anti-aliased, with the status line."""

    def __init__(self, width: int, height: int) -> None:
        self._pygame, self._gfxdraw = _import_pygame()
        self.width, self.height = int(width), int(height)
        self.surface = self._pygame.Surface((self.width, self.height))
        self._font: Any = None
        self._font_failed = False

    def fill(self, colour: Colour, rect: tuple[int, int, int, int] | None = None) -> None:
        self.surface.fill(colour, rect)

    def polygon(self, points: Sequence[Point], colour: Colour) -> None:
        pixels = [(round(x), round(y)) for x, y in points]
        self._gfxdraw.aapolygon(self.surface, pixels, colour)
        self._gfxdraw.filled_polygon(self.surface, pixels, colour)

    def circle(self, cx: int, cy: int, radius: int, colour: Colour) -> None:
        self._gfxdraw.aacircle(self.surface, cx, cy, radius, colour)
        self._gfxdraw.filled_circle(self.surface, cx, cy, radius, colour)

    def polyline(self, points: Sequence[Point], colour: Colour, width: float) -> None:
        draw = self._pygame.draw
        if width <= 1:
            draw.aalines(self.surface, colour, False, [list(p) for p in points])
            return
        for a, b in itertools.pairwise(points):
            draw.line(self.surface, colour, a, b, round(width))

    def text(self, text: str, colour: Colour, at: tuple[int, int]) -> None:
        """The status line; skipped when pygame's font module is unavailable."""
        if self._font_failed:
            return
        try:
            if self._font is None:
                self._pygame.font.init()
                self._font = self._pygame.font.Font(None, 20)
            self.surface.blit(self._font.render(text, True, colour), at)
        except (ImportError, NotImplementedError, OSError, RuntimeError):
            # pygame.error subclasses RuntimeError; a missing SDL_ttf raises NotImplementedError
            self._font_failed = True
            self._font = None

    def frame(self) -> np.ndarray:
        # copy out of the surface (the pixel view locks it); (W, H, 3) -> (H, W, 3)
        view = self._pygame.surfarray.pixels3d(self.surface)
        frame = np.transpose(view, (1, 0, 2)).copy(order="C")
        del view
        return frame


class CraneRenderer:
    """Draws the crane; ``"human"`` opens a pygame window, ``"rgb_array"`` returns pixels.

    Parameters
    ----------
    rig
        The rig whose link lengths, cylinder pins and payload length are drawn.
    render_mode
        ``"human"`` (a pygame window ticked at ``metadata["render_fps"]``) or ``"rgb_array"``.
    metadata
        The env's metadata; only ``"render_fps"`` is read.
    width, height
        Screen size in pixels (600 × 450 by default).
    canvas
        ``"pygame"``, ``"array"`` (the NumPy rasteriser, :class:`ArrayCanvas`) or None
        (default): pygame when it is installed, else the array canvas for ``"rgb_array"``.

    Raises
    ------
    gymnasium.error.DependencyNotInstalled
        For ``"human"`` (or ``canvas="pygame"``) without pygame
        (``pip install "heave_gym[render]"``).
    """

    def __init__(
        self,
        rig: RigParams,
        render_mode: str,
        metadata: Mapping[str, Any] | None = None,
        width: int = 600,
        height: int = 450,
        canvas: str | None = None,
    ) -> None:
        if render_mode not in ("human", "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: expected 'human' or 'rgb_array'")
        if width < 1 or height < 1:
            raise ValueError(f"screen size {width}×{height}: expected positive pixels")
        if canvas is None:
            canvas = "pygame" if render_mode == "human" or pygame_available() else "array"
        if canvas not in ("pygame", "array"):
            raise ValueError(f"canvas = {canvas!r}: expected 'pygame', 'array' or None")
        if render_mode == "human" and canvas != "pygame":
            raise ValueError("render_mode 'human' draws into a pygame window: canvas 'pygame'")
        if canvas == "pygame":
            _import_pygame()  # a missing pygame is said now, not at the first frame
        self.canvas_kind = canvas
        self.rig = rig
        self.render_mode = render_mode
        self.fps = float((metadata or {}).get("render_fps", 50))
        self.width, self.height = int(width), int(height)
        self.scale = self.width / (WORLD_RIGHT - WORLD_LEFT)  # px per m
        self.world_top = WORLD_BOTTOM + self.height / self.scale
        self._reset_handles()

    def _reset_handles(self) -> None:
        # the canvas and pygame's window and clock, created lazily on the first draw (and
        # dropped on pickling)
        self._canvas: Any = None
        self._window: Any = None
        self._clock: Any = None

    # --- geometry (no pygame) ---------------------------------------------------------------
    def geometry(
        self,
        q: Sequence[float],
        heave: float,
        payload_length: float | None = None,
        surge: float = 0.0,
        pitch: float = 0.0,
    ) -> dict[str, tuple[float, float]]:
        """Key points of the rig (global frame, m) at joints ``q`` = (q1, q2, q3, q4) and the
        platform's pose: heave z (m), surge x (m), pitch θ (rad). The crane's points are in
        frame L, whose origin (joint 1) sits at (x, z) turned by θ (docs/model.md §4.4): a
        point l of frame L is drawn at (x, z) + R(θ) l; q4 is the payload's angle in frame L,
        so it hangs at q4 + θ from the true vertical.

        ``payload_length`` is the true L_C (m) of a randomised plant (default: the rig's).

        Keys: ``joint1``, ``joint2``, ``link2_end``, ``beam_start``, ``tool_point`` (P),
        ``payload`` (C = P + L_C (sin q4, −cos q4)), ``boom_cyl_base``, ``boom_cyl_link``,
        ``knuckle_cyl_base``, ``knuckle_cyl_link``, ``tele_cyl_start``, ``tele_cyl_end``,
        ``tele_rod_end``.
        """
        q1, q2, q3, q4 = (float(v) for v in q[:4])
        links, cyl = self.rig.links, self.rig.cylinders
        L1, L2 = links.boom.length, links.knuckle.length
        e1, e2 = _unit(q1), _unit(q1 - q2)
        n2 = (-e2[1], e2[0])  # link 2's upward normal

        def at(
            origin: tuple[float, float], d: tuple[float, float], s: float
        ) -> tuple[float, float]:
            return origin[0] + s * d[0], origin[1] + s * d[1]

        j1 = (0.0, 0.0)  # frame L; mapped to the global frame at the end
        j2 = at(j1, e1, L1)
        tip = at(j2, e2, L2 + q3)
        lc = self.rig.pendulum.length if payload_length is None else float(payload_length)
        payload = (tip[0] + lc * math.sin(q4), tip[1] - lc * math.cos(q4))
        b0, b1, offset = TELESCOPE_CYLINDER
        local = {
            "joint1": j1,
            "joint2": j2,
            "link2_end": at(j2, e2, L2),
            "beam_start": at(j2, e2, L2 + q3 - links.telescope.length),
            "tool_point": tip,
            "payload": payload,
            "boom_cyl_base": at(j1, _unit(-cyl.boom.angle_offset), cyl.boom.pin_base),
            "boom_cyl_link": at(j1, e1, cyl.boom.pin_link),
            "knuckle_cyl_base": at(
                j2, _unit(q1 + math.pi + cyl.knuckle.angle_offset), cyl.knuckle.pin_base
            ),
            "knuckle_cyl_link": at(j2, _unit(q1 - q2 + math.pi), cyl.knuckle.pin_link),
            "tele_cyl_start": at(at(j2, e2, b0), n2, offset),
            "tele_cyl_end": at(at(j2, e2, b1), n2, offset),
            "tele_rod_end": at(at(j2, e2, b1 + q3), n2, offset),
        }
        return {key: _platform_point(point, surge, heave, pitch) for key, point in local.items()}

    def to_screen(self, x: float, y: float) -> tuple[int, int]:
        """Pixel of the global point (x, y) m (screen y grows downwards)."""
        return (
            round((x - WORLD_LEFT) * self.scale),
            round(self.height - (y - WORLD_BOTTOM) * self.scale),
        )

    # --- drawing ------------------------------------------------------------------------------
    def draw(
        self,
        q: Sequence[float],
        heave: float,
        target: Sequence[float],
        trace: Iterable[tuple[float, float]] = (),
        time: float = 0.0,
        payload_length: float | None = None,
        surge: float = 0.0,
        pitch: float = 0.0,
    ) -> np.ndarray | None:
        """Draw one frame; return an (H, W, 3) uint8 array in ``"rgb_array"`` mode, else None.

        Parameters
        ----------
        q
            True joint values (q1, q2 rad, q3 m, q4 rad).
        heave
            Platform heave z (m); the whole crane is drawn shifted up by z.
        target
            Reference tool point, global frame (m), drawn as a cross.
        trace
            Recent global tool points (m), oldest first (a list, tuple or deque); the last
            :data:`TRACE_LENGTH` are drawn.
        time
            Simulation time (s) for the status line.
        payload_length
            True hinge-to-payload length L_C (m) when the plant is randomised (default: the
            rig's).
        surge, pitch
            The platform's surge x (m) and pitch θ (rad): the deck and the crane on it are
            drawn at the platform's full pose (:meth:`geometry`).
        """
        if self._canvas is None:
            make = _PygameCanvas if self.canvas_kind == "pygame" else ArrayCanvas
            self._canvas = make(self.width, self.height)
        surf = self._canvas
        surf.fill(SKY)
        g = self.geometry(q, heave, payload_length, surge, pitch)
        z = float(heave)
        x_o, theta = float(surge), float(pitch)

        def deck(x: float, y: float) -> tuple[float, float]:
            # a point of the deck, given at zero pose relative to the heaving origin
            return _platform_point((x, y), x_o, z, theta)

        px = self.scale  # m -> px

        # fixed scenery: sea below the ground line, the platform's base plate
        ground = self.to_screen(WORLD_LEFT, GROUND_Y)[1]
        surf.fill(SEA, (0, ground, self.width, max(self.height - ground, 0)))
        surf.fill(GROUND, (0, ground, self.width, 1))
        x0, x1, y0, y1 = BASE_PLATE
        self._rect(surf, x0, x1, y0, y1, STEEL)

        # Stewart platform: legs from the base plate to the heaving deck, then deck and pedestal
        x0, x1, y0, y1 = DECK
        for x_base, x_deck in LEGS:
            self._line(surf, (x_base, BASE_PLATE[3]), deck(x_deck, y0), 0.025, STEEL)
        self._quad(surf, [deck(x0, y0), deck(x1, y0), deck(x1, y1), deck(x0, y1)])
        w = PEDESTAL_HALF_WIDTH
        self._quad(surf, [deck(-w, y1), deck(w, y1), deck(w, 0.0), deck(-w, 0.0)])
        # bracket from the pedestal to the boom cylinder's base pin
        self._line(surf, deck(0.0, y1), g["boom_cyl_base"], 0.03, DECK_COLOUR)

        # boom with its cylinder
        self._cylinder(surf, g["boom_cyl_base"], g["boom_cyl_link"], 0)
        self._line(surf, g["joint1"], g["joint2"], 0.07, BOOM)
        # knuckle: bracket on the boom, lever on link 2, cylinder between them
        self._line(surf, g["joint2"], g["knuckle_cyl_base"], 0.03, BOOM)
        self._line(surf, g["joint2"], g["knuckle_cyl_link"], 0.035, KNUCKLE)
        self._cylinder(surf, g["knuckle_cyl_base"], g["knuckle_cyl_link"], 1)
        # telescope beam inside the outer tube (link 2), then its cylinder on top
        self._line(surf, g["beam_start"], g["tool_point"], 0.035, BEAM)
        self._line(surf, g["joint2"], g["link2_end"], 0.06, KNUCKLE)
        self._line(surf, g["tele_cyl_start"], g["tele_rod_end"], 0.012, ROD)
        self._line(surf, g["tele_cyl_start"], g["tele_cyl_end"], 0.028, BARREL)
        rod_end = g["tele_rod_end"]
        e2 = _unit(float(q[0]) - float(q[1]) + theta)  # the beam's direction, global
        offset = TELESCOPE_CYLINDER[2]
        rod_foot = (rod_end[0] + offset * e2[1], rod_end[1] - offset * e2[0])
        self._line(surf, rod_end, rod_foot, 0.012, BARREL)
        for name in ("joint1", "joint2"):
            self._disc(surf, g[name], 0.022, JOINT)

        # trace of recent global tool points
        if not isinstance(trace, (list, tuple)):
            trace = list(trace)  # a deque or other iterable
        if len(trace) >= 2:
            pts = np.asarray(trace[-TRACE_LENGTH:], dtype=np.float64)
            if pts.shape[1:] == (2,) and np.all(np.isfinite(pts)):
                sx = np.rint((pts[:, 0] - WORLD_LEFT) * px)
                sy = np.rint(self.height - (pts[:, 1] - WORLD_BOTTOM) * px)
                surf.polyline(list(zip(sx.tolist(), sy.tolist(), strict=True)), TRACE, 1)

        # target cross (global)
        tx, ty = self.to_screen(float(target[0]), float(target[1]))
        arm = 8
        surf.polyline([(tx - arm, ty - arm), (tx + arm, ty + arm)], TARGET, 2)
        surf.polyline([(tx - arm, ty + arm), (tx + arm, ty - arm)], TARGET, 2)

        # pendulum: rod from the tool point to the payload's centre of mass
        self._line(surf, g["tool_point"], g["payload"], 0.012, ROPE)
        self._disc(surf, g["tool_point"], 0.015, JOINT)
        self._disc(surf, g["payload"], 0.055, PAYLOAD)

        status = f"t = {time:6.2f} s   heave z = {z:+.3f} m"
        if x_o != 0.0 or theta != 0.0:
            status += f"   surge x = {x_o:+.3f} m   pitch = {math.degrees(theta):+.2f}°"
        surf.text(status, TEXT, (8, 6))

        if self.render_mode == "human":
            pygame, _ = _import_pygame()
            if self._window is None:
                pygame.display.init()
                pygame.display.set_caption("heave_gym: HeaveCrane")
                self._window = pygame.display.set_mode((self.width, self.height))
                self._clock = pygame.time.Clock()
            self._window.blit(surf.surface, (0, 0))
            pygame.event.pump()
            self._clock.tick(self.fps)
            pygame.display.flip()
            return None
        return surf.frame()

    def close(self) -> None:
        """Close the window (human mode) and drop the surfaces; safe to call repeatedly."""
        if self._window is not None:
            import pygame

            pygame.display.quit()
        self._reset_handles()

    # --- pickling: pygame objects are recreated on the next draw -------------------------------
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in ("_canvas", "_window", "_clock"):
            state[key] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    # --- primitives (global metres to the canvas's pixels) -----------------------------------
    def _line(
        self,
        surf: Any,
        a: tuple[float, float],
        b: tuple[float, float],
        width: float,
        colour: tuple[int, int, int],
    ) -> None:
        """A thick segment a–b (global m) of ``width`` m as a filled quad."""
        dx, dy = b[0] - a[0], b[1] - a[1]
        norm = math.hypot(dx, dy)
        if norm < 1e-12:
            return
        h = 0.5 * width
        nx, ny = -dy / norm * h, dx / norm * h
        quad = [
            self.to_screen(a[0] + nx, a[1] + ny),
            self.to_screen(b[0] + nx, b[1] + ny),
            self.to_screen(b[0] - nx, b[1] - ny),
            self.to_screen(a[0] - nx, a[1] - ny),
        ]
        surf.polygon(quad, colour)

    def _rect(
        self,
        surf: Any,
        x0: float,
        x1: float,
        y0: float,
        y1: float,
        colour: tuple[int, int, int],
    ) -> None:
        corners = [self.to_screen(x0, y0), self.to_screen(x1, y0)]
        corners += [self.to_screen(x1, y1), self.to_screen(x0, y1)]
        surf.polygon(corners, colour)

    def _quad(self, surf: Any, corners: Sequence[tuple[float, float]]) -> None:
        """A filled deck-coloured polygon through ``corners`` (global m): the deck and pedestal,
        which turn with the platform's pitch."""
        surf.polygon([self.to_screen(*c) for c in corners], DECK_COLOUR)

    def _disc(
        self,
        surf: Any,
        centre: tuple[float, float],
        radius: float,
        colour: tuple[int, int, int],
    ) -> None:
        cx, cy = self.to_screen(*centre)
        surf.circle(cx, cy, max(round(radius * self.scale), 1), colour)

    def _cylinder(
        self,
        surf: Any,
        base: tuple[float, float],
        link: tuple[float, float],
        joint: int,
    ) -> None:
        """A revolute cylinder: rod over the full pin distance, barrel of closed length at base."""
        cyl = self.rig.cylinders.as_list()[joint]
        length = math.hypot(link[0] - base[0], link[1] - base[1])
        if length < 1e-12:
            return
        barrel = min(cyl.closed_length, length) / length
        barrel_end = (
            base[0] + barrel * (link[0] - base[0]),
            base[1] + barrel * (link[1] - base[1]),
        )
        self._line(surf, base, link, 0.014, ROD)
        self._line(surf, base, barrel_end, 0.03, BARREL)
        for pin in (base, link):
            self._disc(surf, pin, 0.012, JOINT)


def _import_pygame() -> tuple[Any, Any]:
    """pygame and pygame.gfxdraw, or DependencyNotInstalled with the install hint."""
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # no banner on import
    try:
        import pygame
        from pygame import gfxdraw
    except ImportError as error:
        raise DependencyNotInstalled(
            'pygame is not installed; rendering needs it: pip install "heave_gym[render]"'
        ) from error
    return pygame, gfxdraw
