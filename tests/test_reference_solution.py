"""The fixed-step RK4 kernel against a tight-tolerance ``solve_ivp(method="Radau")`` reference.

Open-loop excitation in valve mode (sums of sines at 0.1–1 Hz, held over each 20 ms control
period) from a mid-workspace pose with the pendulum released from 0.3 rad, on a still and on a
sine-heaving platform (0.15 m, 0.2 Hz), for each model tier. Bounds (at every control step):
tool point within 0.1 mm, q4 within 0.01°, chamber pressures within 0.5 % of supply.

The reference integrates the same rate function (:func:`heave_gym.sim.kernel.rates`) with
Radau at rtol 1e-10 (absolute tolerances per state, :func:`_reference.reference_atol`); a run at
ten times tighter tolerances agrees to ~1e-8 mm and ~1e-9°, so its error is negligible here.
Helpers live in ``tests/_reference.py``. The 10 s comparisons are ``expensive``; a 1 s variant
of the same experiment runs by default.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from _reference import (
    CONTROL_PERIOD,
    Excitation,
    ReferenceRun,
    compare,
    envelope,
    kernel_run,
    reference_run,
)
from heave_gym.envs.randomization import (
    DEFAULT_RANDOMIZATION,
    Randomization,
    RandomizationRanges,
)
from heave_gym.model.layout import S_QD, S_U, pack_params
from heave_gym.params import RigParams, load_rig
from heave_gym.sim import kernel
from heave_gym.sim.simulator import PHYSICS_RATE, screen_states
from heave_gym.sim.simulator import TIERS as TIERS_BY_NAME
from heave_gym.sim.stiffness import fastest_modes

# Physics rates (Hz) per tier: the production rate (PHYSICS_RATE), a finer one and, for the
# hydraulic tier, 500 Hz; each reuses the same cached reference, a kernel run costs
# milliseconds. With the LuGre friction (issue 11) the hydraulic tier's errors are set by the
# bristle states' exact-exponential update (docs/model.md §6) and fall as rate⁻² (they fell as
# rate⁻⁴ with the tanh law). Measured over 1 s, worst of still and heaving: at 500 / 600 / 1000
# Hz the tool point is off by 6.5e-3 / 4.5e-3 / 1.8e-3 mm (bound 0.1), q4 by 4.1e-4 / 2.9e-4 /
# 1.0e-4° (bound 0.01), the pressures by 0.056 / 0.032 / 0.0094 % of supply (bound 0.5): a
# margin of 16x at the production 600 Hz. The kinematic tier (spools exact, docs/model.md §6) at
# 100 / 200 / 1000 Hz: 1.3e-2 / 8.1e-4 / 1.3e-6 mm, 3.6e-4 / 2.3e-5 / 3.6e-8°, 0.0081 / 0.00046 /
# 7e-7 % (at 50 Hz 0.135 mm, past the bound; over 10 s at 100 Hz 2.8e-2 mm, 3.3e-3°).
PHYSICS_RATES = {
    "hydraulic": (500.0, PHYSICS_RATE["hydraulic"], 1000.0, 2000.0),
    "kinematic": (PHYSICS_RATE["kinematic"], 200.0, 1000.0),
}

TOOL_POINT_TOL = 1e-4  # m
Q4_TOL = math.radians(0.01)  # rad
PRESSURE_TOL = 0.005  # fraction of supply pressure

SHORT_STEPS = 50  # 1 s
LONG_STEPS = 500  # 10 s

# The valve command's network delay is part of the experiment (the reference switches each
# command that late); 10 ms is a whole number of physics steps at every rate compared (an
# interpolated delay between steps blends two commands, which the reference does not model).
RIG = load_rig({"sensors": {"valve_command_latency": 10.0e-3}})
P = pack_params(RIG)
CASES = {
    "still": Excitation(),
    "heave": Excitation(heave_amplitude=0.15, heave_frequency=0.2),
}
TIERS = ("hydraulic", "kinematic")


@functools.cache
def _reference(tier: str, case: str, n_steps: int) -> ReferenceRun:
    """The Radau reference, computed once per session and shared by the tests below."""
    return reference_run(P, tier, CASES[case], n_steps)


def _check_reference_is_smooth(tier: str, case: str, run: ReferenceRun) -> None:
    """The reference must stay clear of every clamp the kernel applies (end stops, joint limits,
    relief/tank pressure, spool stroke), where a smooth reference would legitimately differ,
    and the excitation must actually move the crane and swing the payload."""
    env = envelope(P, tier, run, CASES[case])
    assert env.stroke_margin > 5e-3, f"{tier}/{case}: a cylinder comes within 5 mm of a stop: {env}"
    assert env.joint_margin > 0.05, f"{tier}/{case}: a joint comes near its limit: {env}"
    assert env.tank_margin > 2e5, f"{tier}/{case}: a chamber comes near tank pressure: {env}"
    assert env.relief_margin > 5e5, f"{tier}/{case}: a chamber comes near its upper bound: {env}"
    assert env.spool_margin > 0.1, f"{tier}/{case}: a spool comes near its stroke: {env}"
    x = run.states_all
    assert np.all(np.ptp(x[:, 0:3], axis=0) > 0.01), "the excitation barely moves the joints"
    assert np.max(np.abs(x[:, S_QD : S_QD + 3])) > 0.05, "the joints barely move"
    assert np.ptp(x[:, 3]) > 0.3, "the pendulum does not swing"
    assert np.max(np.abs(x[:, S_U : S_U + 3])) > 0.2, "the spools barely open"


def _check_kernel(tier: str, case: str, n_steps: int, physics_rate: float) -> None:
    """Kernel vs reference at every control step, within the issue's bounds."""
    ref = _reference(tier, case, n_steps)
    _check_reference_is_smooth(tier, case, ref)
    run = kernel_run(RIG, tier, physics_rate, CASES[case], n_steps)
    # the kernel itself reports no end-stop contact, relief or saturated command
    assert not run.diag[:, [kernel.D_STOP, kernel.D_RELIEF, kernel.D_SATURATION]].any()
    err = compare(P, tier, run.states, ref.states, CASES[case])
    where = f"{tier}/{case}, {n_steps * CONTROL_PERIOD:.1f} s at {physics_rate:.0f} Hz: "
    assert err.tool_point <= TOOL_POINT_TOL, where + err.summary()
    assert err.q4 <= Q4_TOL, where + err.summary()
    assert err.pressure <= PRESSURE_TOL * err.supply, where + err.summary()


RATE_CASES = [(tier, rate) for tier in TIERS for rate in PHYSICS_RATES[tier]]


@pytest.mark.parametrize(
    ("tier", "rate"), RATE_CASES, ids=lambda v: v if isinstance(v, str) else f"{v:.0f}Hz"
)
@pytest.mark.parametrize("case", sorted(CASES))
def test_kernel_matches_radau_short(tier: str, case: str, rate: float) -> None:
    """1 s of the open-loop experiment: the default suite's check of the kernel."""
    _check_kernel(tier, case, SHORT_STEPS, rate)


@pytest.mark.expensive
@pytest.mark.parametrize(
    ("tier", "rate"), RATE_CASES, ids=lambda v: v if isinstance(v, str) else f"{v:.0f}Hz"
)
@pytest.mark.parametrize("case", sorted(CASES))
def test_kernel_matches_radau_10s(tier: str, case: str, rate: float) -> None:
    """The issue's requirement: 10 s of open-loop excitation per tier, still and heaving."""
    _check_kernel(tier, case, LONG_STEPS, rate)


def _stiffest_draw(tier: str) -> RigParams:
    """Of 200 seeded draws of the default randomisation ranges, the hydraulic tier's rig whose
    fastest mode at rest mid-range comes nearest RK4's limit at the physics rate (h|λ| / limit
    0.67, ``benchmarks/stiffness.py``); the kinematic tier's rig with the fastest spools (its
    fastest RK4 mode, the velocity lag, is the same in every draw, and the spools are the
    fastest input it integrates); with the experiment's valve delay."""
    ranges = Randomization(RandomizationRanges(DEFAULT_RANDOMIZATION), RIG)
    rng = np.random.default_rng(0)
    rate, tier_id = PHYSICS_RATE[tier], TIERS_BY_NAME[tier]

    def margin(rig: RigParams) -> float:
        if tier == "kinematic":
            return rig.valve.natural_frequency
        p = pack_params(rig)
        rest = screen_states(p, tier_id)["at rest mid-range"]
        mode = fastest_modes(p, rest, tier_id, 1.0 / rate)[0]
        return mode.h_lambda / mode.limit

    draws = [ranges.draw(rng)[0] for _ in range(200)]
    stiffest = max(draws, key=margin)
    # the draw's own valve latency (0-2 ms) falls between physics steps, where the kernel
    # interpolates and the reference switches exactly; the experiment's 10 ms does not
    sensors = stiffest.sensors.model_copy(update={"valve_command_latency": 10.0e-3})
    return stiffest.model_copy(update={"sensors": sensors})


@pytest.mark.parametrize("tier", TIERS)
def test_kernel_matches_radau_on_the_stiffest_randomised_rig(tier: str) -> None:
    """1 s of the still experiment on the randomisation's stiffest rig at the production rate
    (measured: hydraulic 3.4e-3 mm, 2.4e-4°, 0.053 % of supply; kinematic 2.6e-2 mm, 6.2e-4°,
    0.013 %)."""
    rig = _stiffest_draw(tier)
    p = pack_params(rig)
    case = CASES["still"]
    ref = reference_run(p, tier, case, SHORT_STEPS)
    run = kernel_run(rig, tier, PHYSICS_RATE[tier], case, SHORT_STEPS)
    assert not run.diag[:, [kernel.D_STOP, kernel.D_RELIEF, kernel.D_SATURATION]].any()
    err = compare(p, tier, run.states, ref.states, case)
    assert err.tool_point <= TOOL_POINT_TOL, err.summary()
    assert err.q4 <= Q4_TOL, err.summary()
    assert err.pressure <= PRESSURE_TOL * err.supply, err.summary()


def test_excitation_heave_matches_what_the_kernel_is_given() -> None:
    """The reference's z̈(t) is the second derivative of the heave the kernel is given."""
    ex = CASES["heave"]
    heave = ex.heave()
    assert heave.amplitude.tolist() == [0.15]
    assert heave.omega.tolist() == [pytest.approx(2.0 * math.pi * 0.2)]
    t, h = 1.234, 1e-4
    z = [
        float(np.sum(heave.amplitude * np.sin(heave.omega * s + heave.phase)))
        for s in (t - h, t, t + h)
    ]
    assert ex.zdd(t) == pytest.approx((z[0] - 2.0 * z[1] + z[2]) / h**2, rel=1e-5)
    assert CASES["still"].zdd(t) == 0.0


def test_stage_angles_are_sin_and_cos_to_rounding() -> None:
    """The RK4 stages take sin and cos of q1, q2, q4 from the sub-step's start by angle
    addition and short series (``kernel._stage_angles``): within 2 ulp of 1 of libm's values
    for steps up to ``SERIES_ANGLE``, and libm's own beyond it."""
    rng = np.random.default_rng(3)
    worst = 0.0
    for step_bound, fallback in ((1e-6, False), (kernel.SERIES_ANGLE, False), (0.5, True)):
        for _ in range(2000):
            x = rng.uniform(-4.0, 4.0, 4)
            d = rng.uniform(-step_bound, step_bound, 4)
            if fallback:
                d = np.sign(d) * np.maximum(np.abs(d), 1.01 * kernel.SERIES_ANGLE)
            xs = x + d
            trig0, trig = np.empty(kernel.N_TRIG), np.empty(kernel.N_TRIG)
            kernel._angles(x, trig0)
            kernel._stage_angles(x, trig0, xs, trig)
            exact = [f(xs[j]) for j in (0, 1, 3) for f in (math.sin, math.cos)]
            error = np.max(np.abs(trig - exact))
            if fallback:
                assert error == 0.0  # libm's own values beyond the series' range
            worst = max(worst, float(error))
    assert worst <= 2 * np.spacing(1.0), worst


def test_a_scratch_of_the_wrong_size_is_refused() -> None:
    """``_advance_row`` carves its work arrays out of one scratch array; one that is not
    ``scratch_size(n_sub, K)`` floats (the layout and the size disagreeing) raises instead of
    truncating a work array or writing past the end."""
    from heave_gym.sim.simulator import CraneBatch

    batch = CraneBatch(load_rig())
    batch.reset_row(0, q=(0.785, 1.0, 0.25, 0.1))
    b, row = batch, 0
    args = (b.state[row], b.servo_state[row], b.plant[row], b.nominal, b.gains,
            b.heave_amp[row], b.heave_omega[row], b.heave_phase[row], b.surge_pitch[row],
            b.command[row], kernel.MODE_VALVE, b.tier, b.time[row], b.dt, b.n_sub, b.diag[row],
            b.sense[row], b.noise_keys[row], False)  # fmt: skip
    before = b.state[row].copy()
    size = kernel.scratch_size(b.n_sub, b.heave_amp.shape[1])
    for wrong in (size - 1, size + 1):
        with pytest.raises(ValueError, match=r"scratch_size\(n_sub, K\)"):
            kernel._advance_row(*args, np.empty(wrong))
    np.testing.assert_array_equal(b.state[row], before)  # refused before any sub-step
    kernel._advance_row(*args, np.empty(size))
    assert np.all(np.isfinite(b.state[row]))
