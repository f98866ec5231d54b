"""The stiffness screen and the physical bounds of the simulator (heave_gym.sim).

A rig whose fastest modes the RK4 step (600 Hz in the hydraulic tier) cannot carry is rejected
on construction with the mode named; a state that leaves the bounds the valves allow is an error
with its cause, while a legitimate episode end (the payload angle limit) stays a termination.
"""

from __future__ import annotations

import itertools
import math
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.envs.config import EnvConfig
from heave_gym.envs.randomization import DEFAULT_RANDOMIZATION
from heave_gym.envs.task import CraneTask
from heave_gym.model.layout import (
    C_AB,
    C_DPN,
    C_QN,
    P_PRELIEF,
    P_PT,
    P_QLO,
    S_PA,
    S_QD,
    S_VHELD,
    cylinder_index,
    pack_params,
)
from heave_gym.params import load_rig
from heave_gym.sim import kernel, stiffness
from heave_gym.sim.identification import holding_spools
from heave_gym.sim.simulator import (
    JOINT_RATE_FACTOR,
    PHYSICS_RATE,
    RETRACTED_STATE,
    TIERS,
    CraneBatch,
    NonFiniteStateError,
    PhysicalBoundsError,
    StiffnessError,
    StiffnessWarning,
    _screen_cached,
    joint_rate_bounds,
    screen_rig,
    screen_states,
)

POSE = (0.8, 1.0, 0.25, 0.0)  # rad, rad, m, rad: mid-range, payload hanging
ALL_CYLINDERS = ("boom", "knuckle", "telescope")


def rejected(overrides: dict[str, Any], *fragments: str) -> str:
    """Assert that a CraneBatch of the overridden rig is refused naming every fragment."""
    with pytest.raises(StiffnessError) as info:
        CraneBatch(load_rig(overrides))
    message = str(info.value)
    rate = f"physics_rate = {PHYSICS_RATE['hydraulic']:g} Hz"
    for fragment in (rate, "h·|λ| = ", "RK4 limit", " Hz)", *fragments):
        assert fragment in message, f"{fragment!r} missing from {message!r}"
    return message


# --- the integrator's limit -----------------------------------------------------------------
def test_rk4_limits_on_the_axes() -> None:
    """The stability boundary of classical RK4: 2.785 on the real axis, 2√2 on the imaginary."""
    assert stiffness.rk4_limit(-1.0 + 0j) == pytest.approx(2.7853, abs=1e-3)
    assert stiffness.rk4_limit(complex(-1e-9, 1.0)) == pytest.approx(2.0 * math.sqrt(2.0), abs=1e-3)
    for angle in np.linspace(math.pi / 2 + 1e-6, math.pi, 50):
        limit = stiffness.rk4_limit(complex(math.cos(angle), math.sin(angle)))
        assert limit >= stiffness.RK4_SAFE_RADIUS
        z_in = 0.999 * limit * complex(math.cos(angle), math.sin(angle))
        z_out = 1.001 * limit * complex(math.cos(angle), math.sin(angle))
        gain = np.polynomial.polynomial.polyval  # R(z) = Σ z^k / k!, k ≤ 4
        coefficients = [1.0, 1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0]
        assert abs(gain(z_in, coefficients)) <= 1.0 < abs(gain(z_out, coefficients))


# --- rejected at construction ---------------------------------------------------------------
def test_light_telescope_is_rejected_with_its_mode() -> None:
    """Issue 10: a 0.05 kg telescope diverged without a NaN; now it never runs. Until issue
    27 its fastest mode was the seal damping on the light beam (real); the kernel now advances
    that part exactly (split seal damping), and what rejects the rig is its oil spring and
    bristle spring on the light beam, an oscillatory mode."""
    message = rejected(
        {"links": {"telescope": {"mass": 0.05}}},
        "of the telescope cylinder",
        "links.telescope.mass = 0.05 (nominal 3)",
        "raise physics_rate above",
    )
    assert "(real, " not in message.split("\n")[1]


HIGH_FRICTION = {
    "cylinders": {
        name: {"coulomb_friction": 400.0, "viscous_friction": 8000.0} for name in ALL_CYLINDERS
    }
}  # the friction envelope's high end (×4, docs/model.md §10.4)


@pytest.mark.parametrize("cylinders", [("telescope",), ALL_CYLINDERS])
def test_large_viscous_friction_is_split_off_and_accepted(cylinders: tuple[str, ...]) -> None:
    """Issue 10: 10⁴ N s/m of viscous friction ended in a NonFiniteStateError with no cause;
    issue 13 refused it (h·|λ| 5.1 at 600 Hz for ×4). Since issue 27 the kernel advances the
    telescope's linear seal damping beyond SPLIT_DAMPING_RATE by its exact flow: the rig
    builds at the production rate, and what RK4 still carries is inside its limit."""
    _screen_cached.cache_clear()
    rig = load_rig({"cylinders": {name: {"viscous_friction": 1e4} for name in cylinders}})
    p = pack_params(rig)
    h = 1.0 / PHYSICS_RATE["hydraulic"]
    assert kernel.split_seal_damping(p, h) > 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CraneBatch(rig)
    # what RK4 carries at this step is inside its limit; the whole model's mode is not
    tier = TIERS["hydraulic"]
    x = screen_states(p, tier)["at rest mid-range"]
    assert not stiffness.fastest_modes(p, x, tier, h)[0].unstable
    whole = np.linalg.eigvals(stiffness.rk4_jacobian(p, x, tier))
    assert h * np.max(np.abs(whole)) > stiffness.RK4_REAL_LIMIT


def test_nominal_rig_is_not_split_at_the_production_rate() -> None:
    """The split changes nothing for the nominal rig at 500 Hz or faster (h c / (m_3 + m_C) =
    1.0 at 600 Hz against SPLIT_DAMPING_RATE 1.5), nor for any corner of the default
    randomisation at 600 Hz, so their trajectories are those of the plain RK4."""
    p = pack_params(load_rig())
    for rate in (500.0, PHYSICS_RATE["hydraulic"], 1000.0):
        assert kernel.split_seal_damping(p, 1.0 / rate) == 0.0
    assert kernel.split_seal_damping(p, 1.0 / 300.0) > 0.0
    heaviest_seals = load_rig(
        {
            "pendulum": {"mass": 1.5},
            "cylinders": {"telescope": {"viscous_friction": 3000.0, "coulomb_friction": 150.0}},
        }
    )  # the randomisation's friction x1.5 with its lightest payload
    h = 1.0 / PHYSICS_RATE["hydraulic"]
    assert kernel.split_seal_damping(pack_params(heaviest_seals), h) == 0.0


def _valve_run(rig: Any, rate: float) -> np.ndarray:
    """Joint and pressure histories (steps, 9) of 1.5 s of valve pulses from POSE at ``rate``."""
    batch = CraneBatch(rig, physics_rate=rate)
    batch.reset_row(0, POSE)
    batch.state[0] = holding_spools(batch.plant[0], POSE)
    hold = batch.state[0, S_VHELD : S_VHELD + 3].copy()
    out = []
    for k in range(75):
        phase = (k // 15) % 2
        command = hold + (0.04 if phase else -0.04) * np.array([1.0, -1.0, 1.0])
        batch.step(command[None, :], "valve")
        out.append(
            np.concatenate(
                [
                    batch.state[0, 0:3],
                    batch.state[0, S_QD : S_QD + 3],
                    batch.state[0, S_PA : S_PA + 3] * 1e-6,
                ]
            )
        )
    return np.array(out)


def test_split_damping_reproduces_the_fine_step_solution() -> None:
    """The friction envelope's high end (×4, stick-slip on the telescope) at 600 Hz with the
    split seal damping against plain RK4 at 6 kHz (unsplit there), over 1.5 s of valve pulses:
    joints and pressures agree to 2.5 % of their range; and the split converges at second order
    (Strang splitting): at 1200 Hz every column's largest error is at most a third of 600 Hz's
    (measured: the telescope's rate, whose stick-slip spikes are the least accurate column,
    38 % and 10 % of its 10 mm/s range)."""
    rig = load_rig(HIGH_FRICTION)
    assert kernel.split_seal_damping(pack_params(rig), 1.0 / 6000.0) == 0.0
    fine = _valve_run(rig, 6000.0)
    scale = np.ptp(fine, axis=0) + 1e-9
    coarse = np.max(np.abs(_valve_run(rig, PHYSICS_RATE["hydraulic"]) - fine) / scale, axis=0)
    finer = np.max(np.abs(_valve_run(rig, 1200.0) - fine) / scale, axis=0)
    joints_and_pressures = np.r_[0:3, 6:9]
    assert np.all(coarse[joints_and_pressures] < 0.025), coarse
    assert np.all(finer <= coarse / 3.0 + 1e-4), (coarse, finer)


def test_stiff_oil_is_rejected_and_named() -> None:
    rejected(
        {"hydraulics": {"bulk_modulus": 1e13}},
        "oil spring of the",
        "lower hydraulics.bulk_modulus",
        "at rest mid-range",
    )


def test_the_retracted_telescope_is_screened_at_rest() -> None:
    """The telescope's oil spring is stiffest with the telescope retracted (least oil in its
    chamber A): stiff seals (σ0 = 6·10⁶ N/m) pass at rest mid-range at the production rate
    but not there, so the screen rejects the rig instead of accepting it with a warning for
    the end stops only."""
    overrides = {"cylinders": {name: {"bristle_stiffness": 6e6} for name in ALL_CYLINDERS}}
    p = pack_params(load_rig(overrides))
    tier = TIERS["hydraulic"]
    h = 1.0 / PHYSICS_RATE["hydraulic"]
    states = screen_states(p, tier)
    mid = stiffness.fastest_modes(p, states["at rest mid-range"], tier, h)[0]
    retracted = stiffness.fastest_modes(p, states[RETRACTED_STATE], tier, h)[0]
    assert not mid.unstable and retracted.unstable
    assert states[RETRACTED_STATE][2] == p[P_QLO + 2]  # the telescope at its lower limit
    rejected(overrides, "bristle/friction of the telescope cylinder", RETRACTED_STATE)


def test_modes_only_on_the_end_stops_warn_and_lean_on_a_stop_raises() -> None:
    """Stiff stops cannot be integrated while a joint presses into one, but a run that keeps
    off them can: a warning at construction, and PhysicalBoundsError once a joint leans on a
    stop (here the knuckle, its valve fully open towards its upper limit). At 10⁸ N m/rad the
    knuckle chatters on the stop at up to 46 rad/s, within the bound; 5 × 10⁸ leaves it. With
    the issue-11 bores (knuckle 20 mm) the bound is 135 rad/s (was 55), and with the LuGre seal
    friction (issue 11) the chatter leaves the floating-point range within the control step
    that crosses it, before the once-a-period rate check: the run then stops with the parent
    NonFiniteStateError, naming the same cause."""
    _screen_cached.cache_clear()  # the warning is given once per rig
    rig = load_rig({"end_stops": {"revolute_stiffness": 5e8}})
    with pytest.warns(StiffnessWarning, match="end stop of a revolute joint") as record:
        batch = CraneBatch(rig)
    assert "lower end_stops.revolute_stiffness" in str(record[0].message)
    batch.reset_row(0, (1.2, 1.8, 0.5, 0.0))
    with pytest.raises(NonFiniteStateError, match="end stop of a revolute joint"):
        for _ in range(500):
            batch.step(np.array([[0.0, 1.0, 0.0]]))


def test_nominal_rig_warns_at_500_hz_only() -> None:
    """At the production 600 Hz (and 1 kHz) the nominal rig is clean everywhere; at 500 Hz its
    telescope's oil spring in
    parallel with the LuGre bristles on the stops (h|λ| ≈ 2.72 against 2.715 on its ray; before
    issue 11 its viscous friction, 2.96) is beyond RK4's limit, yet runs off the stops are
    accurate there (tests/test_reference_solution.py), so it is accepted with a warning."""
    _screen_cached.cache_clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CraneBatch(load_rig(), physics_rate=1000.0)
        CraneBatch(load_rig())  # the tier's PHYSICS_RATE
    with pytest.warns(StiffnessWarning, match="of the telescope cylinder"):
        CraneBatch(load_rig(), physics_rate=500.0)


def test_the_env_refuses_an_unstable_rig_at_construction() -> None:
    with pytest.raises(StiffnessError, match="of the telescope cylinder"):
        gym.make("HeaveCrane-ScenarioA-v0", params={"links": {"telescope": {"mass": 0.05}}})


def test_a_redrawn_plant_is_screened_at_reset() -> None:
    """Domain randomisation writes the plant row before the reset: the reset screens it."""
    batch = CraneBatch(load_rig())
    batch.plant[0] = pack_params(load_rig({"hydraulics": {"bulk_modulus": 1e13}}))
    with pytest.raises(StiffnessError, match="at rest at the initial joint positions"):
        batch.reset_row(0, POSE)


# --- accepted -------------------------------------------------------------------------------
@pytest.mark.parametrize("tier", sorted(TIERS))
def test_nominal_rig_is_accepted_and_a_second_construction_is_cached(tier: str) -> None:
    rig = load_rig()
    CraneBatch(rig, tier=tier).reset_row(0, POSE)
    screen_rig(pack_params(rig), tier, 1000.0)
    # the same rig again: a cache hit, far below one Jacobian (≈ 0.1 ms)
    calls_before = stiffness_calls()
    for _ in range(10):
        CraneBatch(rig, n=64, tier=tier).reset_row(3, POSE)
    assert stiffness_calls() == calls_before


def stiffness_calls() -> int:
    return _screen_cached.cache_info().misses


class CornerGenerator:
    """Stands in for the episode's generator: the k-th uniform(low, high) draw returns low or
    high as bit ``varied.index(k)`` of ``corner`` says (low for draws not in ``varied``), so
    the task draws one corner of its randomisation box."""

    def __init__(self, corner: int, varied: list[int]) -> None:
        self.corner = corner
        self.varied = varied
        self.draws = 0

    def uniform(self, low: float, high: float) -> float:
        k = self.draws
        self.draws += 1
        if k not in self.varied:
            return low
        return high if (self.corner >> self.varied.index(k)) & 1 else low


COMMAND_PATH_KEYS = ("sensors.", ".null_region.bias", ".null_region.hysteresis", ".threshold")
STRIBECK_KEYS = (".breakaway_ratio", ".stribeck_velocity")


@pytest.mark.parametrize("tier", sorted(TIERS))
def test_stribeck_curve_does_not_change_the_screened_modes(tier: str) -> None:
    """The reason the corner test holds the Stribeck keys low: at the screened states (at rest,
    bristles relaxed) the fastest modes are the same with F_S/F_C and v_s at either end of
    their ranges, while the bristle stiffness, which does enter, moves them."""
    tier_id = TIERS[tier]

    def modes(**overrides: float) -> np.ndarray:
        """The eight fastest eigenvalues (1/s) at each screened state."""
        p = pack_params(load_rig({"cylinders": {name: overrides for name in ALL_CYLINDERS}}))
        return np.array(
            [
                [mode.eigenvalue for mode in stiffness.fastest_modes(p, x, tier_id, 1e-3)[:8]]
                for x in screen_states(p, tier_id).values()
            ]
        )

    low = modes(breakaway_ratio=1.2, stribeck_velocity=0.0025)
    high = modes(breakaway_ratio=2.0, stribeck_velocity=0.01)
    assert np.allclose(low, high, rtol=1e-9)
    if tier == "hydraulic":  # the bristles act in this tier only
        stiffer = modes(breakaway_ratio=1.2, stribeck_velocity=0.0025, bristle_stiffness=6e6)
        assert not np.allclose(low, stiffer, rtol=1e-3)


@pytest.mark.parametrize("tier", sorted(TIERS))
def test_every_corner_of_the_randomisation_ranges_is_accepted(tier: str) -> None:
    task = CraneTask(
        1, EnvConfig(scenario="SeaState", model=tier, randomize=True, sensor_noise=False)
    )
    randomization = task.randomization
    assert randomization is not None
    n_ranges = len(randomization.ranges)
    # The sensor latencies and the valves' command-path memories (bias, hysteresis, threshold)
    # do not enter the linearised plant the screen rates (they act on the command before the
    # rate function), so their corners are the same rig: hold them low. So is the seal's
    # Stribeck curve g(v) (breakaway ratio, Stribeck velocity): every screened state is at rest
    # with the bristles relaxed (q̇ = 0, z = 0), where the LuGre law linearises to the bristle
    # spring σ0 and the damping σ1 + F_v (g enters only through σ0 |v| z / g(v), whose
    # derivatives vanish there), and the kinematic tier's steady friction only shifts the
    # pressures at a shut valve, whose target velocity is zero whatever the load
    # (test_stribeck_curve_does_not_change_the_screened_modes holds both).
    held_low = (*COMMAND_PATH_KEYS, *STRIBECK_KEYS)
    varied = [
        k for k, key in enumerate(randomization.ranges) if not any(part in key for part in held_low)
    ]
    assert len(varied) <= 10  # at most 2^10 corners per tier (measured 3.6 s, hydraulic)
    payload_masses = set()
    with warnings.catch_warnings():
        # at the production rate, at rest and on the end stops alike: no warning (at 600 Hz
        # the corners reach 0.91 of RK4's limit, at rest with the telescope retracted and on
        # the upper stops)
        warnings.simplefilter("error", StiffnessWarning)
        for corner in range(2 ** len(varied)):
            generator = CornerGenerator(corner, varied)
            rig, drawn = randomization.draw(generator)  # type: ignore[arg-type]
            assert generator.draws == n_ranges  # every range was drawn, at one of its ends
            payload_masses.add(drawn["pendulum.mass"])
            task.batch.set_params(0, rig)  # screens the drawn rig as an episode's reset does
            screen_rig(task.batch.plant[0], tier, PHYSICS_RATE[tier])  # every screened state
            task.batch.reset_row(0, (*task.start_joints, 0.0))
    assert payload_masses == set(DEFAULT_RANDOMIZATION["pendulum.mass"])


# --- physical bounds ------------------------------------------------------------------------
def test_joint_rate_bounds_follow_the_valve_capacity() -> None:
    """The telescope (moment arm 1): 10 × Q_N √((p_relief − p_T)/Δp_N) / A_B, in m/s; a valve
    held fully open for 1 s never drives any joint beyond a tenth of its bound."""
    rig = load_rig()
    p = pack_params(rig)
    flow = p[cylinder_index(2, C_QN)] * math.sqrt(
        (p[P_PRELIEF] - p[P_PT]) / p[cylinder_index(2, C_DPN)]
    )
    bounds = joint_rate_bounds(p)
    assert bounds[2] == pytest.approx(JOINT_RATE_FACTOR * flow / p[cylinder_index(2, C_AB)])
    for j, sign in itertools.product(range(3), (1.0, -1.0)):
        batch = CraneBatch(rig)
        batch.reset_row(0, POSE)
        command = np.zeros((1, 3))
        command[0, j] = sign
        peak = 0.0
        for _ in range(50):
            batch.step(command)
            peak = max(peak, abs(float(batch.state[0, S_QD + j])))
        assert 0.0 < peak < bounds[j] / JOINT_RATE_FACTOR, (j, sign, peak, bounds[j])


def test_forced_out_of_bounds_state_raises_with_its_cause() -> None:
    batch = CraneBatch(load_rig())
    batch.reset_row(0, POSE)
    # rad/s: a knuckle that fast (2.2× its 135 rad/s bound) is no physical state. The test set
    # the telescope to 100 m/s until issue 11; with the new bores that kick's energy spreads
    # into joints whose bounds grew, and the step ended inside every bound. A boom kicked to
    # 300 rad/s (4× its 70 rad/s bound) leaves the floating-point range within the first
    # control step with the LuGre friction (measured; with σ1 = 0 or the tanh law it ends in
    # this error), so the rate check never sees it and the error is the parent
    # NonFiniteStateError: the knuckle's kick keeps this test on the rate bound (at 600 Hz a
    # 300 rad/s knuckle leaves the range too; 200 rad/s, 1.5x its bound, ends in the bound check)
    batch.state[0, S_QD + 1] = 200.0
    with pytest.raises(PhysicalBoundsError) as info:
        batch.step(np.zeros((1, 3)))
    message = str(info.value)
    assert isinstance(info.value, NonFiniteStateError)  # callers catching the old error see it
    for fragment in ("rig 0", "rate", "beyond the bound", "x the fastest the", "likely cause"):
        assert fragment in message, (fragment, message)
    assert "passes the stiffness screen" in message  # a nominal rig: the state was the cause


def test_a_diverging_rig_stops_with_the_screen_as_its_cause() -> None:
    """A plant changed after the screen, here issue 10's 0.05 kg telescope, which diverged to a
    silent termination: now it raises, naming the mode. With the LuGre bristles (σ0 on a
    0.05 kg beam, h ω ≈ 5.5) it turns non-finite within the first control period, before the
    rate check (PhysicalBoundsError, a NonFiniteStateError) would see it."""
    batch = CraneBatch(load_rig())
    batch.reset_row(0, POSE)
    batch.plant[0] = pack_params(load_rig({"links": {"telescope": {"mass": 0.05}}}))
    with pytest.raises(NonFiniteStateError) as info:
        for _ in range(10):
            batch.step(np.array([[0.5, -0.5, 0.5]]))
    message = str(info.value)
    assert "likely cause: the integration is unstable, " in message
    assert "of the telescope" in message.split("likely cause")[1]


def test_non_finite_state_names_its_cause() -> None:
    batch = CraneBatch(load_rig())
    batch.reset_row(0, POSE)
    batch.plant[0] = pack_params(load_rig({"hydraulics": {"bulk_modulus": 1e13}}))
    with pytest.raises(NonFiniteStateError) as info:
        for _ in range(10):
            batch.step(np.array([[0.5, -0.5, 0.5]]))
    assert "likely cause: the integration is unstable, oil spring of the" in str(info.value)


def test_payload_angle_limit_is_still_a_termination() -> None:
    """Only physically impossible states are errors: a payload swung past 90° ends the episode."""
    env = gym.make("HeaveCrane-ScenarioA-v0")
    env.reset(seed=0)
    batch = env.unwrapped.task.batch  # type: ignore[attr-defined]
    batch.state[0, 3] = 2.0  # rad, past the default 90° termination angle
    _, _, terminated, truncated, info = env.step(env.action_space.sample() * 0.0)
    assert terminated and not truncated
    assert abs(info["pendulum_angle"]) > math.pi / 2
