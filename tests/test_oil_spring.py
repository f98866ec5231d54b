"""Each joint's oil-spring mode from a valve pulse against the linearised plant (docs/model.md
§3.2).

The expected value of every ζ comes from the plant linearised at the holding state with the
spools frozen (:func:`heave_gym.sim.identification.linearised_oil_spring_modes`): the damping
is the valve's null flow-pressure coefficient K_c (every land's leakage, docs/model.md §3.2),
the piston leakage and the seal friction at rest, which is presliding (the LuGre bristles add
the stiffness σ0 and the damping σ1 + F_v, docs/model.md §3.5). The range each ζ may take is
the linearisation's at the ends of the randomised friction and null-leakage ranges (×0.5 and
×1.5, docs/model.md §14). The boom and knuckle couple: a slow mode the boom dominates and a fast
one the knuckle dominates. Measured at the nominal pose [1.0, 1.0] m with a 2 % pulse for 10 ms
(docs/model.md §3.2 table).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from heave_gym.model.kinematics import inverse_kinematics_with_margin
from heave_gym.model.layout import S_QD, S_VHELD
from heave_gym.params import CYLINDER_NAMES, RigParams, load_rig, nominal_rig
from heave_gym.sim.identification import (
    fit_damped_sine,
    fit_two_damped_sines,
    holding_spools,
    linearised_oil_spring_modes,
    oil_spring_modes,
    oil_spring_ringing,
    pulse_response,
)
from heave_gym.sim.simulator import PHYSICS_RATE, CraneBatch

RATE = PHYSICS_RATE["hydraulic"]  # Hz: the production rate

RIG = nominal_rig()
NOMINAL = RIG.model_dump()
POSE = (1.0, 1.0)


def scaled_rig(factor: float) -> RigParams:
    """The nominal rig with every cylinder's friction (F_C, F_v, as the randomisation draws
    them) and every valve's null leakage scaled by ``factor``."""
    overrides: dict[str, Any] = {"cylinders": {}}
    for name in CYLINDER_NAMES:
        cylinder = NOMINAL["cylinders"][name]
        overrides["cylinders"][name] = {
            "coulomb_friction": cylinder["coulomb_friction"] * factor,
            "viscous_friction": cylinder["viscous_friction"] * factor,
            "null_region": {"leakage_flow": cylinder["null_region"]["leakage_flow"] * factor},
        }
    return load_rig(overrides)


@pytest.fixture(scope="module")
def linear() -> dict[str, tuple]:
    return {
        "nominal": linearised_oil_spring_modes(RIG),
        "low": linearised_oil_spring_modes(scaled_rig(0.5)),
        "high": linearised_oil_spring_modes(scaled_rig(1.5)),
    }


def test_each_mode_belongs_to_its_joint_and_the_boom_and_knuckle_couple(linear) -> None:
    boom, knuckle, telescope = linear["nominal"]
    for joint, mode in enumerate(linear["nominal"]):
        assert mode.joint == joint and mode.piston_share[joint] == 1.0
    # each of the two revolute modes moves the other piston by a quarter or more of its own
    assert boom.piston_share[1] > 0.25 and knuckle.piston_share[0] > 0.25
    assert boom.frequency_hz < knuckle.frequency_hz < telescope.frequency_hz


def test_boom_pulse_rings_in_the_slow_mode(linear) -> None:
    """Measured 7.36 Hz, ζ 0.050 (linearised 7.51 Hz, ζ 0.039; randomised range 0.024–0.054).
    The pulse moves the seal out of pure presliding, so it rings a little slower and more
    damped than the linearisation at rest (test_seal_friction_makes_the_damping_amplitude_
    dependent)."""
    fit = oil_spring_ringing(RIG, 0)
    expected = linear["nominal"][0]
    assert fit.relative_residual < 0.05
    assert fit.frequency_hz == pytest.approx(expected.frequency_hz, rel=0.05)
    assert fit.damping_ratio == pytest.approx(expected.damping_ratio, rel=0.35)
    assert linear["low"][0].damping_ratio < fit.damping_ratio < linear["high"][0].damping_ratio
    assert 0.02 < fit.damping_ratio < 0.2


def test_knuckle_pulse_rings_in_the_fast_mode(linear) -> None:
    """Measured 26.8 Hz, ζ 0.110 (linearised 27.5 Hz, ζ 0.111; randomised range 0.074–0.147),
    fitted beside the slow mode the knuckle's pulse rings too."""
    _, fast = oil_spring_modes(RIG, 1)
    expected = linear["nominal"][1]
    assert fast.relative_residual < 0.05
    assert fast.frequency_hz == pytest.approx(expected.frequency_hz, rel=0.05)
    assert fast.damping_ratio == pytest.approx(expected.damping_ratio, rel=0.1)
    assert linear["low"][1].damping_ratio < fast.damping_ratio < linear["high"][1].damping_ratio


def test_telescope_mode_lies_beyond_the_valve_and_does_not_ring(linear) -> None:
    """The light telescope on its seal: linearised 166 Hz, ζ 0.55 (range 0.37–0.74), four
    times the spool's 40 Hz, so a valve pulse cannot ring it: q3 moves without a reversal."""
    telescope = linear["nominal"][2]
    assert linear["low"][2].damping_ratio < telescope.damping_ratio
    assert telescope.damping_ratio < linear["high"][2].damping_ratio
    assert telescope.damping_ratio > 0.3
    assert telescope.frequency_hz > 3.0 * RIG.valve.natural_frequency / (2.0 * np.pi)
    _, q3 = pulse_response(RIG, 2, POSE, 0.02, 0.01, 0.3, RATE)
    assert q3[-1] > q3[0]
    assert np.all(np.diff(q3) > -1e-12)


@pytest.mark.parametrize(("joint", "mode"), [(0, 0), (1, 1)], ids=["boom", "knuckle"])
def test_without_friction_the_pulse_rings_as_the_linearisation(joint: int, mode: int) -> None:
    """With the seal friction off the plant is smooth at rest and the pulse meets the
    linearisation (boom 5.35 Hz, ζ 0.044; knuckle 16.9 Hz, ζ 0.015: the null leakage's share)."""
    expected = linearised_oil_spring_modes(RIG, switched_off=("friction",))[joint]
    t, q = pulse_response(RIG, joint, POSE, 0.02, 0.01, 1.0, RATE, ("friction",))
    fit = fit_two_damped_sines(t, q)[mode]
    assert fit.frequency_hz == pytest.approx(expected.frequency_hz, rel=0.01)
    assert fit.damping_ratio == pytest.approx(expected.damping_ratio, rel=0.05)


def test_without_friction_and_leakage_the_integrator_adds_no_damping() -> None:
    """Boom, both off: the pulse rings at ζ 0.0017 (linearised 0.0001): the integrator's own
    damping is below 0.005, a tenth of what the valve and the seal give."""
    t, q = pulse_response(RIG, 0, POSE, 0.02, 0.01, 0.6, RATE, ("friction", "leakage"))
    assert fit_damped_sine(t, q).damping_ratio < 0.005


def test_seal_friction_makes_the_damping_amplitude_dependent() -> None:
    """Boom: ζ 0.042 after a 0.5 % pulse, 0.071 after 5 % (the seal slides further into its
    Stribeck curve); without friction the two agree within 0.005."""
    small = pulse_response(RIG, 0, POSE, 0.005, 0.01, 0.6, RATE)
    large = pulse_response(RIG, 0, POSE, 0.05, 0.01, 0.6, RATE)
    assert fit_damped_sine(*large).damping_ratio > fit_damped_sine(*small).damping_ratio + 0.02
    off = ("friction",)
    small = pulse_response(RIG, 0, POSE, 0.005, 0.01, 0.6, RATE, off)
    large = pulse_response(RIG, 0, POSE, 0.05, 0.01, 0.6, RATE, off)
    zetas = (fit_damped_sine(*small).damping_ratio, fit_damped_sine(*large).damping_ratio)
    assert zetas[0] == pytest.approx(zetas[1], abs=0.005)


def rise_time(rig: RigParams, tier: str, joint: int, step: float) -> float:
    """Time (s) for q̇_joint to reach 63 % of its final value after the valve command steps by
    ``step`` from holding at the nominal pose (the final value: the mean over 0.4–0.6 s),
    sampled at every physics step (the rate at 0 is the holding one, zero)."""
    q = inverse_kinematics_with_margin(rig, POSE)
    dt = 1.0 / PHYSICS_RATE[tier]  # s: one physics step per sample
    batch = CraneBatch(rig, tier=tier, control_period=dt)
    batch.reset_row(0, (*q, 0.0))
    hold = np.zeros(3)
    if tier == "hydraulic":
        batch.state[0] = holding_spools(batch.plant[0], (*q, 0.0))
        hold = batch.state[0, S_VHELD : S_VHELD + 3].copy()
    command = hold.copy()
    command[joint] += step
    rates = np.empty(round(0.6 / dt))
    for k in range(rates.size):
        batch.step(command[None, :])
        rates[k] = batch.state[0, S_QD + joint]
    final = rates[round(0.4 / dt) :].mean()
    # the crossing interpolated between the samples (the kinematic tier's are 10 ms apart)
    k = int(np.argmax(rates >= 0.632 * final))
    before = rates[k - 1] if k > 0 else 0.0
    return (k + (0.632 * final - before) / (rates[k] - before)) * dt


@pytest.mark.parametrize("step", [0.02, 0.05])
def test_kinematic_lag_matches_the_hydraulic_boom_rise(step: float) -> None:
    """kinematic.velocity_lag (0.035 s) gives the boom the hydraulic tier's rise to 63 % after
    a valve step from holding: 0.044 s each (docs/model.md §10)."""
    hydraulic = rise_time(RIG, "hydraulic", 0, step)
    kinematic = rise_time(RIG, "kinematic", 0, step)
    assert kinematic == pytest.approx(hydraulic, rel=0.1)
