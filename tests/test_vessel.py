"""Vessel motion (docs/model.md §7.2–7.4): RAOs, the seeded realisation within the platform's
limits, the kernel's base motion, and the ``HeaveCrane-Vessel-v0`` env (the MRU's pose in the
observation, the reference mapped through it, the analytic controller compensating it)."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401
from heave_gym.controllers import AnalyticController
from heave_gym.envs.layouts import OBS
from heave_gym.model import platform
from heave_gym.model.multibody import (
    BASE_HEAVE_ACC,
    BASE_PITCH,
    BASE_PITCH_ACC,
    BASE_PITCH_RATE,
    BASE_SURGE_ACC,
    N_BASE,
)
from heave_gym.params import load_rig
from heave_gym.sim import kernel
from heave_gym.sim.simulator import CraneBatch

VESSEL = platform.load_vessel("workboat")
RIG = load_rig()
LIMITS = (RIG.platform.surge_limit, RIG.platform.heave_limit, RIG.platform.pitch_limit)


def test_raos_have_the_long_wave_limits_and_the_lever_arm() -> None:
    """ω → 0: the vessel follows the surface (H_z → 1), pitches with its slope (H_θ → i k) and
    surges with the particles (H_x → i); the crane's lever arm adds x_c H_θ to heave and
    −z_c H_θ to surge (eq. P2)."""
    at_ref = dataclasses.replace(VESSEL, crane_x=0.0, crane_z=0.0)
    w = np.array([1e-6])
    k = w**2 / platform.STANDARD_GRAVITY
    surge, heave, pitch = at_ref.rao(w)
    assert heave[0] == pytest.approx(1.0, abs=1e-6)
    assert pitch[0] / (1j * k[0]) == pytest.approx(1.0, abs=1e-6)
    assert surge[0] == pytest.approx(1j, abs=1e-6)
    omega = np.linspace(0.2, 2.5, 30)
    s0, h0, p0 = at_ref.rao(omega)
    s1, h1, p1 = VESSEL.rao(omega)
    np.testing.assert_allclose(h1, h0 + VESSEL.crane_x * p0, rtol=1e-12)
    np.testing.assert_allclose(s1, s0 - VESSEL.crane_z * p0, rtol=1e-12)
    np.testing.assert_allclose(p1, p0, rtol=1e-12)
    # short waves cancel over the hull: far below the long-wave response
    assert abs(h0[-1]) < 0.1 and abs(p0[-1]) < 0.02 * 2.5**2 / 9.81 * 10


def test_unknown_vessel_and_bad_file_are_named(tmp_path: object) -> None:
    with pytest.raises(ValueError, match="vessel = 'nosuch': expected one of \\['workboat'\\]"):
        platform.load_vessel("nosuch")
    path = tmp_path / "v.yaml"  # type: ignore[operator]
    path.write_text("name: x\nlength: 10\n")
    with pytest.raises(ValueError, match=r"missing .*heave_period"):
        platform.load_vessel(str(path))


def test_vessel_motion_is_seeded_within_limits_and_only_scaled() -> None:
    """Same seed, same motion bit for bit; the elevation is the pure-heave JONSWAP draw; each
    motion's maximum is at most its limit, and the motion is the unlimited one times the
    reported factor (never clipped)."""
    draw = lambda seed, lim: platform.vessel_motion(  # noqa: E731
        VESSEL, 2.0, 7.0, 3.3, np.random.default_rng(seed), 60.0, lim, 64
    )
    a, fa = draw(3, LIMITS)
    b, fb = draw(3, LIMITS)
    assert fa == fb and np.array_equal(a.pitch_amplitude, b.pitch_amplitude)
    assert np.array_equal(a.heave.phase, b.heave.phase)
    free, f_free = draw(3, (math.inf, math.inf, math.inf))
    assert f_free == 1.0 and 0.0 < fa < 1.0
    sea = platform.jonswap_components(2.0, 7.0, 3.3, np.random.default_rng(3), 64)
    np.testing.assert_array_equal(free.heave.omega, sea.omega)
    _, heave_rao, pitch_rao = VESSEL.rao(sea.omega)
    np.testing.assert_allclose(free.heave.amplitude, sea.amplitude * np.abs(heave_rao), rtol=1e-12)
    np.testing.assert_allclose(free.pitch_amplitude, sea.amplitude * np.abs(pitch_rao), rtol=1e-12)
    np.testing.assert_allclose(a.surge_amplitude, fa * free.surge_amplitude, rtol=1e-12)
    peaks = [platform.max_abs_heave(m, 60.0) for m in (a.surge, a.heave, a.pitch)]
    assert all(p <= lim * (1 + 1e-9) for p, lim in zip(peaks, LIMITS, strict=True))
    assert max(p / lim for p, lim in zip(peaks, LIMITS, strict=True)) == pytest.approx(1.0)


def test_kernel_base_motion_is_the_analytic_motion() -> None:
    """The kernel's phasor-rotated base motion every half sub-step equals the motion's
    analytic surge acceleration, heave acceleration and pitch angle, rate and acceleration."""
    motion, _ = platform.vessel_motion(VESSEL, 1.5, 6.0, 3.3, np.random.default_rng(4), 60.0,
                                       LIMITS, 64)  # fmt: skip
    batch = CraneBatch(RIG, tier="kinematic")
    batch.set_base_motion(0, motion)
    t0, half, n = 13.37, 5e-4, 41
    out = np.empty((n, N_BASE))
    work = np.empty(kernel.base_motion_work(n, batch.heave_amp.shape[1]))
    motion_args = (batch.heave_amp[0], batch.heave_omega[0], batch.heave_phase[0],
                   batch.surge_pitch[0], t0, half, out)  # fmt: skip
    with pytest.raises(ValueError, match="base_motion_work"):  # a short work space is refused
        kernel._base_motion(*motion_args, work[:-1])
    kernel._base_motion(*motion_args, work)
    t = t0 + half * np.arange(n)
    _, _, xdd = platform.evaluate(motion.surge, t)
    _, _, zdd = platform.evaluate(motion.heave, t)
    th, thd, thdd = platform.evaluate(motion.pitch, t)
    for col, ref in ((BASE_SURGE_ACC, xdd), (BASE_HEAVE_ACC, zdd), (BASE_PITCH, th),
                     (BASE_PITCH_RATE, thd), (BASE_PITCH_ACC, thdd)):  # fmt: skip
        np.testing.assert_allclose(out[:, col], ref, rtol=0, atol=1e-10 * np.max(np.abs(ref)))


def _vessel_env(**kwargs: object) -> gym.Env:
    return gym.make("HeaveCrane-Vessel-v0", **kwargs)


def test_vessel_observation_exposes_the_measured_pose_and_maps_the_reference() -> None:
    """Noise off: the four pose columns after the previous action are the MRU's pose (the
    analytic motion at t − mru_latency), and the local reference is Rᵀ(θ_m)(r − r_m) (eq. P4).
    The heave-only ids have no pose columns."""
    env = _vessel_env(sensor_noise=False)
    obs, _ = env.reset(seed=5)
    task = env.unwrapped.task
    heave_only = gym.make("HeaveCrane-SeaState-v0").unwrapped.task
    assert task.obs_dim == heave_only.obs_dim + 4
    for _ in range(60):
        obs, *_ = env.step(np.zeros(task.action_dim))
    values = task.layout.center + task.layout.scale * obs.astype(np.float64)
    b = task.batch
    t = float(b.time[0]) - RIG.sensors.mru_latency
    x, xd, z, _zd, th, thd = platform.base_pose_at(t, b.heave_amp[0], b.heave_omega[0],
                                                   b.heave_phase[0], b.surge_pitch[0])  # fmt: skip
    pose = OBS.previous_action + task.action_dim
    np.testing.assert_allclose(values[pose : pose + 4], [x, xd, th, thd], rtol=1e-5, atol=1e-7)
    gx, gy = 1.0 - x, 1.0 - z
    local = (math.cos(th) * gx + math.sin(th) * gy, math.cos(th) * gy - math.sin(th) * gx)
    np.testing.assert_allclose(values[[OBS.reference_x, OBS.reference_y]], local, atol=1e-6)
    assert abs(th) > 1e-3, "the platform should pitch in this episode"


def _episode(seed: int, compensation: bool, pose_map: bool) -> tuple[float, float]:
    env = _vessel_env()
    obs, _ = env.reset(seed=seed)
    task = env.unwrapped.task
    task.in_plane[:] = pose_map
    task._post_step(np.array([0]), task.previous_action, task._zero_diag)
    obs = task.observation[0].copy()
    controller = AnalyticController(env, compensation=compensation)
    angles, errors, done = [], [], False
    while not done:
        obs, _, terminated, truncated, info = env.step(controller.predict(obs)[0])
        angles.append(info["pendulum_angle"])
        errors.append(info["tool_point_error"])
        done = terminated or truncated
    return float(np.degrees(np.sqrt(np.mean(np.square(angles))))), float(
        np.sqrt(np.mean(np.square(errors)))
    )


def test_analytic_controller_compensates_the_measured_pose() -> None:
    """Full model, default noise, seed 1000, 60 s: mapping the reference through the measured
    pose cuts the global tool-point error against the paper's heave-only map (measured 3.7 vs
    44 mm), and the LQR cuts the swing the vessel excites (0.20° vs 0.53° without it)."""
    angle, error = _episode(1000, compensation=True, pose_map=True)
    _, error_heave_only = _episode(1000, compensation=True, pose_map=False)
    angle_nocomp, _ = _episode(1000, compensation=False, pose_map=True)
    assert error < 0.25 * error_heave_only, (error, error_heave_only)
    assert angle < 0.6 * angle_nocomp, (angle, angle_nocomp)


def test_platform_motion_names_bad_input() -> None:
    heave = platform.sine(0.1, 0.2)
    with pytest.raises(ValueError, match=r"surge_amplitude has shape \(2,\): expected \(1,\)"):
        platform.PlatformMotion(heave, [0.1, 0.2], [0.0], [0.0], [0.0])
    with pytest.raises(ValueError, match=r"pitch_amplitude\[0\] = -0.1: expected a number >= 0"):
        platform.PlatformMotion(heave, [0.0], [0.0], [-0.1], [0.0])
    with pytest.raises(ValueError, match=r"pitch_limit = 0: expected a number > 0"):
        platform.vessel_motion(VESSEL, 1.0, 6.0, 3.3, np.random.default_rng(0), 10.0,
                               (0.25, 0.3, 0))  # fmt: skip
    pure = platform.PlatformMotion.pure_heave(heave)
    assert not pure.moves_in_plane and pure.heave is heave
