"""LuGre seal friction with the Stribeck effect on the full model (issue 11, docs/model.md §3.5).

The holds run the whole compiled kernel (:class:`~heave_gym.sim.simulator.CraneBatch`, hydraulic
tier, RK4 at the production 600 Hz with the exact bristle update). A force is prescribed on the
telescope cylinder by its chamber pressures: its dead volumes are made huge (10³ m³), so that its
own motion changes the pressures by nothing measurable (ΔV/V ≈ 10⁻⁷) and the piston force is what
the test writes into p_A. The pose's static gravity load is held by the pressures of the
equilibrium state (:func:`~heave_gym.sim.simulator.equilibrium_state`), so the net force the
friction must carry is exactly the added p_A A_A. The boom and knuckle get huge volumes too: no oil
spring and no leakage creep, held by their own stiction. The valves stay shut.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from heave_gym.model.hydraulics import friction_force, stribeck_curve
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_FC,
    C_FV,
    L_FS,
    L_VS,
    P_FRIC_V,
    P_G,
    S_PA,
    S_PB,
    S_QD,
    S_Z,
    cylinder_index,
    lugre_index,
)
from heave_gym.params import load_rig
from heave_gym.sim import kernel
from heave_gym.sim.simulator import PHYSICS_RATE, CraneBatch

POSE = (0.8, 1.3, 0.25, 0.0)  # rad, rad, m, rad: mid-range, telescope 0.5 rad below level
HUGE_VOLUME = 1.0e3  # m³: a chamber whose pressure the piston's motion does not change
PERIOD = 0.02  # s, control period
TELESCOPE = 2


def prescribed_force_batch(
    model: str = "lugre", cylinders: tuple[str, ...] = (), period: float = PERIOD
) -> CraneBatch:
    """The nominal rig at :data:`POSE` at rest, with the chambers of every cylinder except
    ``cylinders`` made huge (their force is then prescribed by their pressures); one
    :meth:`~CraneBatch.step` lasts ``period`` s."""
    names = ("boom", "knuckle", "telescope")
    overrides = {
        "friction": {"model": model},
        "cylinders": {
            name: {"dead_volume_a": HUGE_VOLUME, "dead_volume_b": HUGE_VOLUME}
            for name in names
            if name not in cylinders
        },
    }
    batch = CraneBatch(load_rig(overrides), control_period=period)
    batch.reset_row(0, POSE)
    return batch


def add_telescope_force(batch: CraneBatch, force: float) -> None:
    """Add ``force`` (N) to the telescope's piston force through its piston-side pressure."""
    batch.state[0, S_PA + TELESCOPE] += force / batch.plant[0, cylinder_index(TELESCOPE, C_AA)]


def breakaway_force(batch: CraneBatch) -> float:
    """F_S of the telescope cylinder as configured (N)."""
    return float(batch.plant[0, lugre_index(TELESCOPE, L_FS)])


HOLD_PERIOD = 2.0 / PHYSICS_RATE["hydraulic"]  # s: two physics steps; the force ramps in over 2 s


def hold(model: str, fraction: float) -> np.ndarray:
    """q3 (m) every :data:`HOLD_PERIOD`: the holding force ``fraction`` · F_S is ramped in over
    2 s, then held for 11 s."""
    batch = prescribed_force_batch(model, period=HOLD_PERIOD)
    target = fraction * breakaway_force(batch)
    ramp_steps = round(2.0 / HOLD_PERIOD)
    q3 = []
    for k in range(round(13.0 / HOLD_PERIOD)):
        if k < ramp_steps:
            add_telescope_force(batch, target / ramp_steps)
        batch.step(np.zeros((1, 3)))
        q3.append(batch.state[0, TELESCOPE])
    return np.array(q3)


def test_no_drift_at_rest_under_a_holding_load_below_breakaway() -> None:
    """80 % of F_S held for 10 s (from 3 s, the ramp's transient settled): the piston moves
    less than 1 µm (measured 0.07 µm). The presliding displacement before that is the LuGre
    law's quasi-static −(F_S/σ0) ln(1 − F/F_S) = 160.9 µm, within 0.5 % (measured +0.15 %, as
    at a 20 kHz physics rate; relaxing the bristles at the sub-step's starting velocity instead
    of its mean gave −2.2 %). The tanh law, which has no stiction, slides off under the same
    load: the measurement can fail."""
    q3 = hold("lugre", 0.8)
    start = round(3.0 / HOLD_PERIOD) - 1
    assert abs(q3[-1] - q3[start]) < 1e-6
    rig = load_rig()
    f_s = rig.cylinders.telescope.static_friction
    presliding = -(f_s / rig.cylinders.telescope.bristle_stiffness) * math.log(1.0 - 0.8)
    assert q3[start] - POSE[2] == pytest.approx(presliding, rel=0.005)
    slid = hold("tanh", 0.8)
    assert abs(slid[-1] - slid[start]) > 0.01


@pytest.mark.parametrize("rate", [5.0, 20.0])
def test_breakaway_at_the_configured_force(rate: float) -> None:
    """A force ramped at ``rate`` N/s from zero: the piston breaks away (its velocity passes
    the Stribeck velocity v_s) at F_S within 2 % (measured +0.8 % at both rates, the time the
    piston takes to accelerate to v_s once the bristles have reached F_S)."""
    batch = prescribed_force_batch()
    v_s = batch.plant[0, lugre_index(TELESCOPE, L_VS)]
    force = 0.0
    for _ in range(round(2.0 * breakaway_force(batch) / rate / PERIOD)):
        add_telescope_force(batch, rate * PERIOD)
        force += rate * PERIOD
        batch.step(np.zeros((1, 3)))
        if abs(batch.state[0, S_QD + TELESCOPE]) > v_s:
            break
    else:
        pytest.fail(f"no breakaway up to {force} N")
    assert force == pytest.approx(breakaway_force(batch), rel=0.02)
    assert force > breakaway_force(batch)  # not before the bristles reach F_S


# valve openings of the telescope (−) and its start q3 (m): steady sliding from 0.4 to 71 mm/s
# both ways, through the Stribeck dip (v_s = 5 mm/s)
SLIDING = [(0.0018, 0.05), (0.008, 0.05), (0.02, 0.05), (0.05, 0.05), (0.2, 0.05), (0.35, 0.05),
           (-0.003, 0.45), (-0.02, 0.45), (-0.2, 0.45)]  # fmt: skip


@pytest.mark.parametrize(("opening", "q3"), SLIDING)
def test_steady_friction_follows_the_stribeck_curve(opening: float, q3: float) -> None:
    """At a constant valve opening the telescope slides at a steady velocity v; the friction
    measured from the force balance, p_A A_A − p_B A_B − G3 (gravity along the telescope, no
    acceleration) averaged over 2 s, is the configured curve sign(v) g(v) + F_v v within 2 %
    (measured ≤ 0.03 %). The boom and knuckle are held by huge chambers; the telescope keeps
    its real ones, so its valve sets its velocity."""
    batch = prescribed_force_batch(cylinders=("telescope",))
    batch.reset_row(0, (POSE[0], POSE[1], q3, 0.0))
    p = batch.plant[0]
    command = np.array([[0.0, 0.0, opening]])
    settle = 3.0 if abs(opening) < 0.01 else 1.5  # slow sliding settles slowly
    for _ in range(round(settle / PERIOD)):
        batch.step(command)
    velocity, friction = [], []
    for _ in range(round(2.0 / PERIOD)):
        batch.step(command)
        x = batch.state[0]
        gravity = kernel.gravity_load(p, x[0], x[1], x[2], p[P_G])[2]
        pressure_force = (
            x[S_PA + TELESCOPE] * p[cylinder_index(TELESCOPE, C_AA)]
            - x[S_PB + TELESCOPE] * p[cylinder_index(TELESCOPE, C_AB)]
        )
        velocity.append(x[S_QD + TELESCOPE])
        friction.append(pressure_force - gravity)
    v = float(np.mean(velocity))
    # steady sliding, no stick-slip (what is left is the payload's swing from the start)
    assert np.std(velocity) < 0.05 * abs(v)
    assert 0.0 < batch.state[0, TELESCOPE] < 0.5  # inside the stroke throughout
    expected = math.copysign(stribeck_curve(p, TELESCOPE, v), v)
    expected += p[cylinder_index(TELESCOPE, C_FV)] * v
    assert float(np.mean(friction)) == pytest.approx(expected, rel=0.02)


AMPLITUDE = 0.02  # m/s, of the sine joint-velocity command
SINE_PERIOD = 2.5  # s, scenario A's heave period
STALL_SPEED = 1.0e-3  # m/s: below this the telescope counts as stalled


def reversal_stall_time(model: str) -> float:
    """Longest time (s) the telescope stays below :data:`STALL_SPEED` around a velocity
    reversal of a slow sine joint-velocity command (:data:`AMPLITUDE`, :data:`SINE_PERIOD`),
    the inner servo loops closing it, nominal rig; two periods after a first."""
    batch = CraneBatch(load_rig({"friction": {"model": model}}), control_period=HOLD_PERIOD)
    batch.reset_row(0, POSE)
    dt = batch.control_period
    stalled = longest = 0.0
    for k in range(round(3 * SINE_PERIOD / dt)):
        t = k * dt
        command = AMPLITUDE * math.sin(2.0 * math.pi * t / SINE_PERIOD)
        batch.step(np.array([[0.0, 0.0, command]]), mode="joint_velocity")
        if t < SINE_PERIOD:
            continue
        stalled = stalled + dt if abs(batch.state[0, S_QD + TELESCOPE]) < STALL_SPEED else 0.0
        longest = max(longest, stalled)
    return longest


def test_stick_slip_at_a_slow_velocity_reversal() -> None:
    """The command itself spends 2 v/(A ω) = 40 ms below 1 mm/s at each reversal. With the tanh
    law the telescope follows it (measured 38 ms); with stiction it sticks until the servo has
    built up the force to break away and then slips (measured 66 ms: ≥ 20 ms longer)."""
    command_time = 2.0 * STALL_SPEED / (AMPLITUDE * 2.0 * math.pi / SINE_PERIOD)
    sticking = reversal_stall_time("lugre")
    smooth = reversal_stall_time("tanh")
    assert sticking > command_time + 0.02
    assert smooth < command_time + 0.005


def test_tanh_law_is_todays_friction_and_ignores_the_lugre_parameters() -> None:
    """``friction.model: tanh`` is the law before issue 11: F_C tanh(v/v_c) + F_v v whatever
    the bristles hold, the bristle states stay zero, and a run does not depend on the LuGre
    parameters at all (bit for bit)."""
    rig = load_rig({"friction": {"model": "tanh"}})
    other = load_rig(
        {
            "friction": {"model": "tanh", "stribeck_exponent": 1.0},
            "cylinders": {
                name: {"breakaway_ratio": 3.0, "bristle_stiffness": 1e5, "bristle_damping": 0.0}
                for name in ("boom", "knuckle", "telescope")
            },
        }
    )
    runs = []
    for params in (rig, other):
        batch = CraneBatch(params)
        batch.reset_row(0, (1.1, 1.0, 0.15, 0.3))
        for k in range(100):
            batch.step(np.array([[0.3 * math.sin(0.1 * k), -0.2, 0.1]]))
        runs.append(batch.state[0].copy())
        p = batch.plant[0]
        for j, v in ((0, 0.01), (1, -0.2), (2, 0.03)):
            coulomb = p[cylinder_index(j, C_FC)] * math.tanh(v / p[P_FRIC_V])
            expected = coulomb + p[cylinder_index(j, C_FV)] * v
            assert friction_force(p, j, v, 1e-3) == pytest.approx(expected, rel=1e-14)
    assert np.array_equal(runs[0], runs[1])
    assert np.all(runs[0][S_Z : S_Z + 3] == 0.0)


@pytest.mark.parametrize("opening", [0.2, -0.2, 0.02])
def test_kinematic_tier_pushes_against_the_steady_friction(opening: float) -> None:
    """The kinematic tier's valve works against the static load plus the steady-state LuGre
    friction at the joint's velocity (docs/model.md §5): its quasi-static pressures give
    p_A A_A − p_B A_B − G3 = sign(u) g(v) + F_v v; with the tanh law, as before issue 11,
    they hold the gravity load alone."""
    for model in ("lugre", "tanh"):
        rig = load_rig({"friction": {"model": model}})
        batch = CraneBatch(rig, tier="kinematic", control_period=PERIOD)
        batch.reset_row(0, POSE)
        for _ in range(round(0.5 / PERIOD)):
            batch.step(np.array([[0.0, 0.0, opening]]))
        x, p = batch.state[0], batch.plant[0]
        gravity = kernel.gravity_load(p, x[0], x[1], x[2], p[P_G])[2]
        net = (
            x[S_PA + TELESCOPE] * p[cylinder_index(TELESCOPE, C_AA)]
            - x[S_PB + TELESCOPE] * p[cylinder_index(TELESCOPE, C_AB)]
            - gravity
        )
        v = x[S_QD + TELESCOPE]
        assert abs(v) > 1e-3  # sliding
        if model == "tanh":
            assert net == pytest.approx(0.0, abs=1e-6)
            continue
        expected = math.copysign(stribeck_curve(p, TELESCOPE, v), opening)
        expected += p[cylinder_index(TELESCOPE, C_FV)] * v
        assert net == pytest.approx(expected, rel=1e-9)
