"""The scenarios' reference timing laws against their closed forms, and their schema
(docs/model.md §12)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heave_gym.envs.scenarios import Scenario, load_scenario, reference_at

MINIMUM_JERK = {"reference": {"timing": "minimum_jerk", "ramp_time": None}}


def test_b_is_a_trapezoidal_velocity_profile() -> None:
    """Constant acceleration v/t_r for t_r, constant speed v = L / (T − t_r), constant
    deceleration for t_r; the position is the integral of that velocity, from start to end."""
    reference = load_scenario("B").reference
    start, end = np.array(reference.start), np.array(reference.end)
    length = float(np.linalg.norm(end - start))
    t0, duration, ramp = reference.hold_before, reference.move_duration, reference.ramp_time
    assert reference.timing == "trapezoidal" and ramp is not None
    speed = length / (duration - ramp)
    assert reference.peak_speed == pytest.approx(speed)
    dt = 1e-4
    t = np.arange(0.0, t0 + duration + 1.0, dt)
    position, velocity = reference_at(reference, t)
    speed_along = velocity @ (end - start) / length
    # the closed-form speed profile
    elapsed = np.clip(t - t0, 0.0, duration)
    expected = np.minimum.reduce([elapsed / ramp, np.ones_like(t), (duration - elapsed) / ramp])
    np.testing.assert_allclose(speed_along, speed * expected, atol=1e-12)
    # the velocity is along the line and the position its integral
    np.testing.assert_allclose(velocity, np.outer(speed_along, (end - start) / length),
                               atol=1e-12)  # fmt: skip
    integral = start + np.cumsum(velocity, axis=0) * dt - velocity[0] * dt
    np.testing.assert_allclose(position, integral, atol=speed * dt)
    np.testing.assert_allclose(position[0], start, atol=1e-15)
    np.testing.assert_allclose(position[-1], end, atol=1e-12)
    # the ramps' acceleration, v / t_r
    accel = np.gradient(speed_along, dt)
    on_ramp = (t > t0 + 0.1 * ramp) & (t < t0 + 0.9 * ramp)
    np.testing.assert_allclose(accel[on_ramp], speed / ramp, rtol=1e-6)


def test_the_minimum_jerk_law_stays_selectable() -> None:
    """B with ``timing: minimum_jerk``: s = 10τ³ − 15τ⁴ + 6τ⁵ and its derivative."""
    reference = load_scenario("B", overrides=MINIMUM_JERK).reference
    start, end = np.array(reference.start), np.array(reference.end)
    t0, duration = reference.hold_before, reference.move_duration
    t = np.linspace(0.0, t0 + duration + 1.0, 777)
    tau = np.clip((t - t0) / duration, 0.0, 1.0)
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    ds = 30 * tau**2 * (1 - tau) ** 2 / duration
    position, velocity = reference_at(reference, t)
    np.testing.assert_allclose(position, start + np.outer(s, end - start), atol=1e-12)
    np.testing.assert_allclose(velocity, np.outer(ds, end - start), atol=1e-12)
    assert reference.peak_speed == pytest.approx(
        1.875 * float(np.linalg.norm(end - start)) / duration
    )


def test_bs_speed_makes_the_ramps_swings_add() -> None:
    """The ramps' midpoints are L / v apart; 2.5 periods of the nominal 0.788 Hz swing make the
    stop ramp's kick add to the start ramp's (B.yaml)."""
    reference = load_scenario("B").reference
    length = math.dist(reference.start, reference.end)
    periods = length / reference.peak_speed * 0.78818
    assert periods == pytest.approx(2.5, abs=0.01)
    assert reference.move_end == pytest.approx(load_scenario("B").metrics.residual_from)


def test_bs_ramps_leave_the_payload_swinging_by_the_closed_form() -> None:
    """Eq. 24 linearised, q̈4 + ω² q4 = −(ω²/g) ẍ_P1 (ω² = m_C g L_C / J_P), driven by the
    horizontal acceleration of B's reference: each ramp leaves a swing of the closed-form
    amplitude (v_x ω/g)·|sin(ω t_r/2)|/(ω t_r/2), and 2.5 periods between the ramps make the
    stop ramp's swing add to the start ramp's (docs/model.md §12)."""
    from scipy.integrate import solve_ivp

    from heave_gym.params import load_rig

    reference = load_scenario("B").reference
    pendulum, gravity = load_rig().pendulum, load_rig().gravity
    omega = math.sqrt(pendulum.mass * gravity * pendulum.length / pendulum.hinge_inertia)
    ramp, t0 = reference.ramp_time, reference.hold_before
    assert ramp is not None
    dt = 1e-4
    t = np.arange(0.0, reference.move_end + 1.0, dt)
    _, velocity = reference_at(reference, t)
    accel = np.gradient(velocity[:, 0], dt)  # ẍ_P1 of the reference (m/s²)

    def rhs(time: float, y: np.ndarray) -> list[float]:
        return [y[1], -(omega**2) * y[0] - omega**2 / gravity * np.interp(time, t, accel)]

    def amplitude_at(time: float) -> float:
        q, rate = solve_ivp(rhs, (0.0, time), [0.0, 0.0], max_step=1e-3, rtol=1e-10,
                            atol=1e-12).y[:, -1]  # fmt: skip
        return math.hypot(q, rate / omega)

    speed_x = (
        reference.peak_speed
        * abs(reference.end[0] - reference.start[0])
        / math.dist(reference.start, reference.end)
    )
    half = omega * ramp / 2
    closed_form = speed_x * omega / gravity * abs(math.sin(half)) / half
    after_start_ramp = amplitude_at(t0 + ramp + 0.5)
    after_move = amplitude_at(reference.move_end + 0.5)
    assert after_start_ramp == pytest.approx(closed_form, rel=2e-3)
    assert math.degrees(closed_form) == pytest.approx(3.3, abs=0.05)
    assert after_move == pytest.approx(2 * closed_form, rel=5e-3)  # the two swings add


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"reference": {"ramp_time": None}}, r"reference.ramp_time = None"),
        ({"reference": {"ramp_time": 2.0}}, r"ramp_time = 2\.0: expected .* at most half"),
        ({"reference": {"timing": "cubic"}}, r"timing"),
        ({"metrics": {"residual_from": -1.0}}, r"residual_from"),
    ],
)
def test_bad_timing_and_windows_are_named(overrides: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        load_scenario("B", overrides=overrides)


def test_a_scenario_without_a_metrics_section_measures_whole_episodes() -> None:
    data = load_scenario("A").model_dump()
    del data["metrics"]
    scenario = load_scenario(Scenario.model_validate(data))
    assert (scenario.metrics.tracking_from, scenario.metrics.residual_from) == (0.0, 0.0)
    shifted = load_scenario(scenario, overrides={"metrics": {"residual_from": 5.0}})
    assert shifted.metrics.residual_from == 5.0


def test_vessel_reference_is_checked_over_the_platform_pose_envelope() -> None:
    """Issue 27: the workspace check ignored the pitch lever arm. A vessel's reference is
    checked at every corner of the platform's surge, heave and pitch limits, seen from frame L
    (l = Rᵀ(θ) (r − (x, z)), eq. P4): the paper's line end [1.4, 0.7] m is reachable under
    ±0.30 m of heave alone, but not when the platform also pitches by its 15°, and the error
    names the pose; the Vessel scenario's own [1.0, 1.0] m passes."""
    from heave_gym.envs.scenarios import check_scenario, load_scenario
    from heave_gym.model.kinematics import inverse_kinematics
    from heave_gym.params import load_rig

    rig = load_rig()
    check_scenario(load_scenario("Vessel"), rig, 0.8)
    point = (1.4, 0.7)
    for dz in (-0.3, 0.0, 0.3):
        assert inverse_kinematics(rig, (point[0], point[1] - dz), n_scan=101) is not None
    scenario = load_scenario("Vessel", {"reference": {"start": list(point)}})
    with pytest.raises(ValueError, match=r"pitch [+-]0\.260 rad\) is outside the rig's workspace"):
        check_scenario(scenario, rig, 0.8)
