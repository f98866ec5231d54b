"""Latency and the measured inner loops (docs/model.md §8): the valve command's network delay,
quantised joint readings, the drive's filtered rates, the ideal-sensing limit, reproducibility."""

from __future__ import annotations

import math
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from baselines.reproduce_paper import rollout

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.metrics import episode_metrics
from heave_gym.model import sensors
from heave_gym.model.layout import (
    N_STATE,
    P_RES_ENCODER,
    P_RES_TRANSDUCER,
    S_Q,
    S_U,
    pack_params,
    with_ideal_sensing,
)
from heave_gym.model.platform import heave_at
from heave_gym.params import load_rig
from heave_gym.sim.simulator import PHYSICS_RATE, CraneBatch

POSE = (1.1, 1.0, 0.15, 0.1)  # rad, rad, m, rad
DT = 1e-3  # s, the physics step
ALL_OFF = {
    "encoder_latency": 0.0,
    "pressure_latency": 0.0,
    "imu_latency": 0.0,
    "mru_latency": 0.0,
    "valve_command_latency": 0.0,
    "encoder_resolution": 0.0,
    "linear_transducer_resolution": 0.0,
    "pressure_resolution": 0.0,
    "velocity_filter_cutoff": 0.0,
}
HEAVE = SimpleNamespace(
    amplitude=np.array([0.15]), omega=np.array([2 * math.pi * 0.2]), phase=np.array([0.3])
)


def _rig(**sensor_overrides: float):
    return load_rig({"sensors": sensor_overrides})


def _batch(
    rig, tier: str = "hydraulic", control_period: float = 0.02, physics_rate: float = 1.0 / DT
) -> CraneBatch:
    """A batch at 1 kHz by default, so that a delay of k ms is k whole physics steps."""
    batch = CraneBatch(rig, tier=tier, control_period=control_period, physics_rate=physics_rate)
    batch.set_heave(0, HEAVE)
    batch.reset_row(0, POSE)
    return batch


def _run(batch: CraneBatch, commands: np.ndarray, mode: str) -> np.ndarray:
    states = np.empty((len(commands), N_STATE))
    for k, command in enumerate(commands):
        batch.step(command[None, :], mode)
        states[k] = batch.state[0]
    return states


def _toolpoint_commands(n: int) -> np.ndarray:
    t = np.arange(n) * 0.02
    out = np.zeros((n, 3))
    out[:, 0] = 0.05 * np.sin(2 * math.pi * 0.5 * t)
    out[:, 1] = -0.15 * 2 * math.pi * 0.2 * np.cos(2 * math.pi * 0.2 * t + 0.3)  # ride the heave
    return out


@pytest.mark.parametrize("tier", ["hydraulic", "kinematic"])
@pytest.mark.parametrize("k", [1, 3, 7])
def test_valve_command_delay_of_k_steps_shifts_the_step_response_by_k(tier: str, k: int) -> None:
    # one physics step per control step, so the spool can be read after every step
    n = 30
    step = np.zeros((n, 3))
    step[:, :] = (0.4, -0.3, 0.2)
    prompt = _run(_batch(_rig(valve_command_latency=0.0), tier, DT), step, "valve")
    late = _run(_batch(_rig(valve_command_latency=k * DT), tier, DT), step, "valve")
    spools = slice(S_U, S_U + 3)
    # the spools are at rest on a zero command until the delayed step reaches them ...
    np.testing.assert_array_equal(late[:k, spools], 0.0)
    assert np.all(np.abs(late[k, spools]) > 0.0)
    # ... and then follow the undelayed response exactly k steps later (the spool dynamics do
    # not depend on the plant's state)
    np.testing.assert_allclose(late[k:, spools], prompt[: n - k, spools], rtol=0, atol=1e-15)


@pytest.mark.parametrize("tier", ["hydraulic", "kinematic"])
def test_a_latency_between_physics_steps_interpolates_the_two_around_it(tier: str) -> None:
    """At the tier's production rate a valve command latency of 1.4 physics steps gives the
    spools the command interpolated 0.6 / 0.4 between the ones 1 and 2 steps old: with the
    valve's hysteresis and threshold off the spool is linear in its input, so its response is
    that blend of the responses to 1 and 2 whole steps (docs/model.md §8.1)."""
    rate = PHYSICS_RATE[tier]
    dt = 1.0 / rate
    linear = {"hysteresis": 0.0, "threshold": 0.0}
    cylinders = {name: {"null_region": linear} for name in ("boom", "knuckle", "telescope")}
    step = np.zeros((25, 3))
    step[:, :] = (0.4, -0.3, 0.2)

    def spools(steps: float) -> np.ndarray:
        rig = load_rig({"cylinders": cylinders, "sensors": {"valve_command_latency": steps * dt}})
        states = _run(_batch(rig, tier, dt, rate), step, "valve")
        return states[:, S_U : S_U + 3]

    blend = 0.6 * spools(1.0) + 0.4 * spools(2.0)
    assert np.abs(spools(2.0) - spools(1.0)).max() > 1e-2  # the two delays differ visibly
    np.testing.assert_allclose(spools(1.4), blend, rtol=0, atol=1e-12)


def test_inner_position_reading_is_quantised_at_the_configured_resolution() -> None:
    rig = _rig(encoder_latency=0.0, pressure_latency=0.0)
    p = pack_params(rig)
    latencies = sensors.drive_latencies(p, DT)
    res_q, res_t = p[P_RES_ENCODER], p[P_RES_TRANSDUCER]
    assert res_q == rig.sensors.encoder_resolution > 0.0
    assert res_t == rig.sensors.linear_transducer_resolution > 0.0
    rng = np.random.default_rng(3)
    sense = np.zeros(sensors.N_SENSE)
    out = np.empty(12)
    for _ in range(200):
        x = np.zeros(N_STATE)
        x[S_Q : S_Q + 3] = rng.uniform((0.2, 0.2, 0.05), (1.4, 1.8, 0.45))
        sensors.sense_reset(p, sense, x)
        sensors.sense_push(sense, x)
        sensors.inner_measure(p, sense, DT, latencies, 0.0, np.uint64(1), np.int64(0), False, out)
        for j, res in enumerate((res_q, res_q, res_t)):
            counts = out[j] / res
            assert abs(counts - round(counts)) < 1e-6, (j, counts)
            assert abs(out[j] - x[j]) <= 0.5 * res * (1 + 1e-9), (j, out[j], x[j])
    # a move of less than half a count leaves the reading where it was
    x = np.zeros(N_STATE)
    x[S_Q] = 100.0 * res_q
    sensors.sense_reset(p, sense, x)
    readings = []
    for shift in (0.0, 0.3 * res_q, -0.3 * res_q, 0.7 * res_q):
        y = x.copy()
        y[S_Q] += shift
        sensors.sense_push(sense, y)
        sensors.inner_measure(p, sense, DT, latencies, 0.0, np.uint64(1), np.int64(0), False, out)
        readings.append(out[0] / res_q)
    np.testing.assert_allclose(readings, [100.0, 100.0, 100.0, 101.0], atol=1e-9)


@pytest.mark.parametrize("lag", [0, 2])
def test_filtered_rate_of_a_ramp_follows_the_first_order_closed_form(lag: int) -> None:
    cutoff = 20.0  # Hz
    rig = _rig(**{**ALL_OFF, "velocity_filter_cutoff": cutoff, "encoder_latency": lag * DT})
    p = pack_params(rig)
    latencies = sensors.drive_latencies(p, DT)
    gain = sensors.velocity_filter_gain(cutoff, DT)
    assert gain == pytest.approx(1.0 - math.exp(-2 * math.pi * cutoff * DT), rel=1e-15)
    rates = np.array([0.08, -0.05, 0.03])  # rad/s, rad/s, m/s
    x = np.zeros(N_STATE)
    x[S_Q : S_Q + 3] = (0.7, 1.1, 0.2)
    sense = np.zeros(sensors.N_SENSE)
    sensors.sense_reset(p, sense, x)  # at rest before the ramp starts
    out = np.empty(12)
    for k in range(1, 120):
        y = x.copy()
        y[S_Q : S_Q + 3] += rates * k * DT
        sensors.sense_push(sense, y)
        sensors.inner_measure(p, sense, DT, latencies, gain, np.uint64(1), np.int64(k), False, out)
        # the derivative of the ramp is a step of height r at the (delayed) start: through
        # 1/(1 + s/ω_c) it is r (1 − exp(−ω_c t)), sampled exactly by the held-input filter
        steps_seen = max(k - lag, 0)
        expected = rates * (1.0 - math.exp(-2 * math.pi * cutoff * steps_seen * DT))
        np.testing.assert_allclose(out[3:6], expected, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("tier", ["hydraulic", "kinematic"])
@pytest.mark.parametrize("mode", ["toolpoint_velocity", "joint_velocity", "valve"])
def test_every_new_effect_off_reproduces_the_true_state_drive(tier: str, mode: str) -> None:
    """Delays 0, quantisation and filter off: the same trajectory as the drive reading the true
    state (the sensing switch off, the path before docs/model.md §8's sensing)."""
    n = 60
    commands = _toolpoint_commands(n)
    if mode == "joint_velocity":
        commands = np.column_stack([commands[:, 0], -commands[:, 0], commands[:, 1]])
    elif mode == "valve":
        commands = 0.2 * np.column_stack([np.sin(np.arange(n) * 0.3), commands[:, :2] * 5])
    measured = _batch(_rig(**ALL_OFF), tier)
    true_state = _batch(_rig(**ALL_OFF), tier)
    true_state.plant[:] = with_ideal_sensing(true_state.plant)
    a = _run(measured, commands, mode)
    b = _run(true_state, commands, mode)
    scale = np.maximum(np.abs(b).max(axis=0), 1e-3)
    assert np.max(np.abs(a - b) / scale) <= 1e-12
    if mode != "valve":
        # the defaults are not a no-op: the same run with them moves the trajectory
        default = _run(_batch(load_rig(), tier), commands, mode)
        assert np.max(np.abs(default - b) / scale) > 1e-6


def test_latency_beyond_the_ring_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match=r"sensors\.valve_command_latency = 0\.06 s: expected at"):
        CraneBatch(_rig(valve_command_latency=0.06))  # 36 steps at 600 Hz; the ring holds 30


def test_observation_sees_the_heave_its_latency_ago() -> None:
    env = gym.make("HeaveCrane-ScenarioC-v0", sensor_noise=False)
    try:
        env.reset(seed=4)
        task = env.unwrapped.task
        latency = task.rig.sensors.mru_latency
        assert latency > 0.0
        for _ in range(5):
            env.step(np.zeros(env.action_space.shape))
        b = task.batch
        t = b.time[0]
        z_late, zd_late, _ = heave_at(
            t - latency, b.heave_amp[0], b.heave_omega[0], b.heave_phase[0]
        )
        z_now, _, _ = heave_at(t, b.heave_amp[0], b.heave_omega[0], b.heave_phase[0])
        assert task.measurement[0, sensors.M_HEAVE] == pytest.approx(z_late, abs=1e-12)
        assert task.measurement[0, sensors.M_HEAVE_RATE] == pytest.approx(zd_late, abs=1e-12)
        assert abs(z_late - z_now) > 1e-5  # the delay is visible
    finally:
        env.close()


def test_noisy_inner_loop_reproduces_from_its_key() -> None:
    commands = _toolpoint_commands(40)

    def run(key: int, noise: bool) -> np.ndarray:
        batch = _batch(load_rig())
        batch.noise_keys[0] = key
        batch.sensor_noise = noise
        return _run(batch, commands, "toolpoint_velocity")

    first = run(11, True)
    np.testing.assert_array_equal(first, run(11, True))
    assert np.max(np.abs(first - run(12, True))) > 0.0  # the key draws the noise
    assert np.max(np.abs(first - run(11, False))) > 0.0  # the noise reaches the drive


def test_env_with_a_seed_reproduces_with_the_new_sensing() -> None:
    def episode(seed: int) -> tuple[np.ndarray, np.ndarray]:
        env = gym.make("HeaveCrane-ScenarioC-v0")
        try:
            obs, _ = env.reset(seed=seed)
            rng = np.random.default_rng(0)
            observations, truths = [obs], []
            for _ in range(50):
                obs, _, _, _, info = env.step(rng.uniform(-0.3, 0.3, env.action_space.shape))
                observations.append(obs)
                truths.append(info["tool_point"])
            return np.array(observations), np.array(truths)
        finally:
            env.close()

    obs_a, truth_a = episode(5)
    obs_b, truth_b = episode(5)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(truth_a, truth_b)
    _, truth_c = episode(6)
    assert np.max(np.abs(truth_a - truth_c)) > 0.0


def test_analytic_baseline_runs_scenario_c_with_the_new_defaults() -> None:
    for seed in (0, 1):
        metrics = episode_metrics(rollout("C", True, seed))
        values = (metrics.rms_tool_point_error, metrics.rms_residual_pendulum_angle_deg)
        assert all(math.isfinite(v) for v in values), values
        # the paper's scenario C swing targets still hold (tests/test_paper_targets.py)
        assert metrics.settling_time <= 5.0, metrics.settling_time
        assert metrics.rms_residual_pendulum_angle_deg <= 0.5, values
