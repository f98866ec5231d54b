"""``--video``: a short GIF per scenario of the analytic baseline and the best agent side by
side, drawn by the env's own ``rgb_array`` renderer (:mod:`heave_gym.envs.rendering`).

The best agent of a scenario is the trained agent with the highest normalised score of the
scenario's primary metric (:mod:`heave_gym.benchmark.summary`) among those that are not stale
(a stale agent was trained on another plant or scenario, so it is never shown as the best); a
run without such agents shows the paper's own comparison, the analytic controller without
pendulum damping.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from heave_gym.benchmark.cells import BenchmarkConfig, env_id_of
from heave_gym.benchmark.policies import agent_env_kwargs, agent_staleness, make_policy
from heave_gym.benchmark.summary import normalised_scores, primary_metrics
from heave_gym.evaluation import BASELINE, BUILTIN_POLICIES, UsageError, write_atomic
from heave_gym.metrics import record_episode

__all__ = [
    "VIDEO_FPS",
    "VIDEO_SECONDS",
    "check_video",
    "contender",
    "make_videos",
    "render_frames",
]

VIDEO_SECONDS = 15.0
"""Length of each video (s of simulated time; shorter scenarios are shown whole)."""
VIDEO_FPS = 10
"""Frames per second of simulated time (every fifth 50 Hz step)."""
FRAME_SCALE = 0.5
"""Each side is the renderer's 600 × 450 frame at this scale, to keep a GIF near 1 MB."""
LABEL_HEIGHT = 22
"""Pixels of the label strip above each side."""


def check_video() -> None:
    """Stop before any rollout if ``--video`` cannot draw or write its GIFs.

    Raises
    ------
    UsageError
        Without pygame (the env's renderer) or Pillow (the GIF writer).
    """
    import importlib.util

    missing = [name for name in ("pygame", "PIL") if importlib.util.find_spec(name) is None]
    if missing:
        raise UsageError(
            f"--video: {' and '.join(missing)} not installed; the renderer needs pygame and the "
            'GIF writer Pillow (pip install "heave_gym[render,plot]")'
        )


class _FrameGrabber:
    """Wraps an env so that every ``every``-th ``step`` keeps a downscaled ``render()``."""

    def __init__(self, env: Any, every: int) -> None:
        self.env = env
        self.every = every
        self.frames: list[np.ndarray] = []
        self._steps = 0

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, **kwargs: Any) -> Any:
        self._steps = 0
        result = self.env.reset(**kwargs)
        self._grab()
        return result

    def step(self, action: Any) -> Any:
        result = self.env.step(action)
        self._steps += 1
        if self._steps % self.every == 0:
            self._grab()
        return result

    def _grab(self) -> None:
        from PIL import Image

        frame = Image.fromarray(self.env.render())
        size = (round(frame.width * FRAME_SCALE), round(frame.height * FRAME_SCALE))
        self.frames.append(np.asarray(frame.resize(size, Image.Resampling.LANCZOS)))


def render_frames(
    policy: str, scenario: str, seed: int, model: str, seconds: float, fps: int,
    trust_pickled: bool = False,
) -> list[np.ndarray]:  # fmt: skip
    """Frames (H, W, 3 uint8) of ``policy`` on ``scenario`` from ``reset(seed)``, ``fps`` per
    second of simulated time, for at most ``seconds`` (``trust_pickled``: see
    :func:`heave_gym.benchmark.policies.make_policy`)."""
    import gymnasium as gym

    env = gym.make(
        env_id_of(scenario),
        **{**agent_env_kwargs(policy), "model": model, "render_mode": "rgb_array"},
    )
    try:
        control_hz = env.unwrapped.metadata["render_fps"]
        grabber = _FrameGrabber(env, every=max(1, round(control_hz / fps)))
        record_episode(
            grabber,
            make_policy(policy, env, trust_pickled),
            seed=seed,
            max_steps=max(1, round(seconds * control_hz)),
        )
    finally:
        env.close()
    return grabber.frames


def contender(
    records: Sequence[Mapping[str, Any]], scenario: str, policies: Sequence[str]
) -> str | None:
    """The policy shown beside the baseline: the agent that is not stale with the highest
    normalised score on ``scenario``, else ``analytic-nocomp`` if it ran, else None."""
    agents = [p for p in policies if p not in BUILTIN_POLICIES and agent_staleness(p) is None]
    if agents:
        primary = primary_metrics([scenario])[scenario]
        scores, _ = normalised_scores(records, scenario, primary, agents)
        if scores:
            return max(scores, key=lambda p: scores[p].mean)
        return agents[0]
    return "analytic-nocomp" if "analytic-nocomp" in policies else None


def _labelled(frame: np.ndarray, label: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    strip = Image.new("RGB", (frame.shape[1], LABEL_HEIGHT), (255, 255, 255))
    ImageDraw.Draw(strip).text((6, 5), label, fill=(0, 0, 0))
    return np.concatenate([np.asarray(strip), frame], axis=0)


def side_by_side_gif(
    left: Sequence[np.ndarray], right: Sequence[np.ndarray], labels: tuple[str, str], fps: int
) -> bytes:
    """A looping GIF of two frame sequences side by side (the shorter one holds its last
    frame, e.g. an episode that terminated early)."""
    from PIL import Image

    count = max(len(left), len(right))
    images = []
    for k in range(count):
        a = _labelled(left[min(k, len(left) - 1)], labels[0])
        b = _labelled(right[min(k, len(right) - 1)], labels[1])
        gap = np.full((a.shape[0], 4, 3), 255, dtype=np.uint8)
        images.append(Image.fromarray(np.concatenate([a, gap, b], axis=1)).quantize(64))
    buffer = io.BytesIO()
    images[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
    )
    return buffer.getvalue()


def make_videos(
    config: BenchmarkConfig,
    records: Sequence[Mapping[str, Any]],
    out: Path,
    seconds: float = VIDEO_SECONDS,
    fps: int = VIDEO_FPS,
) -> list[str]:
    """``video_<scenario>.gif`` per scenario: the baseline beside :func:`contender`, on the
    first seed; returns the names written (none for a scenario without a contender or
    without the baseline)."""
    check_video()
    names = []
    seed = config.seeds[0]
    for scenario in config.scenarios:
        policies = config.policies_on(scenario)
        other = contender(records, scenario, policies)
        if other is None or BASELINE not in policies:
            continue
        left = render_frames(BASELINE, scenario, seed, config.model, seconds, fps)
        right = render_frames(other, scenario, seed, config.model, seconds, fps,
                              config.trust_pickled_agents)  # fmt: skip
        role = "best agent" if other not in BUILTIN_POLICIES else "no pendulum damping"
        labels = (f"{BASELINE} (baseline), seed {seed}", f"{other} ({role})")
        name = f"video_{scenario}.gif"
        write_atomic(Path(out) / name, side_by_side_gif(left, right, labels, fps))
        names.append(name)
    return names
