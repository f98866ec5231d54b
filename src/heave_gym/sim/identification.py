"""Identification of the plant's oil-spring modes from a valve pulse (docs/model.md §3.2).

:func:`oil_spring_ringing` holds the hydraulic tier at rest at a pose with each valve at the
spool position that balances its flows (:func:`holding_spools`), pulses one valve, and fits
the joint's ringing with :func:`fit_damped_sine`: q(t) = c0 + c1 t + c2 t² + A e^(−σ t)
sin(ω_d t + φ), giving the natural frequency f_n = √(σ² + ω_d²) / 2π and ζ = σ / √(σ² + ω_d²).
The polynomial absorbs the slow drift a leaking valve and the payload swing add.

:func:`linearised_oil_spring_modes` gives the value each fit should find: the hydraulic tier
linearised at the same holding state with the spools frozen at their holding openings (the
pulse is over when the ringing is fitted), so the valve's null flow-pressure coefficient, the
piston leakage and the slope of the cylinder friction at rest set the damping.

Used by tests/test_valve_null.py and tests/test_oil_spring.py and for the ζ figures of
docs/model.md §3.2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit, fsolve

from heave_gym.model.hydraulics import cylinder_geometry, valve_flows
from heave_gym.model.kinematics import inverse_kinematics_with_margin
from heave_gym.model.layout import (
    C_AA,
    C_AB,
    C_LEAK,
    P_SW_FRICTION,
    P_SW_LEAKAGE,
    S_PA,
    S_PB,
    S_U,
    S_VHELD,
    S_VPLAY,
    V_BIAS,
    V_LEAK_CONDUCTANCE,
    cylinder_index,
    pack_params,
    valve_index,
)
from heave_gym.params import RigParams
from heave_gym.sim import kernel
from heave_gym.sim.simulator import (
    PHYSICS_RATE,
    TIERS,
    CraneBatch,
    equilibrium_state,
    natural_frequency_hz,
)
from heave_gym.sim.stiffness import rk4_jacobian

__all__ = [
    "SWITCHES",
    "LinearMode",
    "Ringing",
    "fit_damped_sine",
    "fit_two_damped_sines",
    "holding_spools",
    "linearised_oil_spring_modes",
    "oil_spring_modes",
    "oil_spring_ringing",
    "pulse_response",
]


SWITCHES = {"friction": P_SW_FRICTION, "leakage": P_SW_LEAKAGE}
"""Dissipation an identification can switch off, by name: the cylinders' seal friction, and
the piston leakage with the valves' null leakage (they share ``P_SW_LEAKAGE``)."""


def _switched_off(p: np.ndarray, switched_off: Sequence[str]) -> np.ndarray:
    """A copy of parameter vector ``p`` with the :data:`SWITCHES` named in ``switched_off`` off."""
    out = np.array(p, dtype=np.float64, copy=True)
    for name in switched_off:
        if name not in SWITCHES:
            raise ValueError(f"switched_off: {name!r}: expected names from {sorted(SWITCHES)}")
        out[SWITCHES[name]] = 0.0
    return out


@dataclass(frozen=True)
class Ringing:
    """A fitted damped oscillation: natural frequency (Hz), damping ratio (-), amplitude (the
    signal's unit) and the fit's RMS residual relative to that amplitude (-)."""

    frequency_hz: float
    damping_ratio: float
    amplitude: float
    relative_residual: float


def _model(t: np.ndarray, c0: float, c1: float, c2: float, amp: float, sigma: float,
           omega: float, phase: float) -> np.ndarray:  # fmt: skip
    return c0 + c1 * t + c2 * t * t + amp * np.exp(-sigma * t) * np.sin(omega * t + phase)


def fit_damped_sine(t: np.ndarray, y: np.ndarray) -> Ringing:
    """Fit a damped sine on a quadratic trend to samples ``y`` at times ``t`` (s).

    The start frequency is the periodogram peak of the detrended signal. Raises ValueError
    for fewer than 20 samples or mismatched lengths.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.shape != y.shape or t.size < 20:
        raise ValueError(f"t, y: expected equal lengths of at least 20, got {t.size}, {y.size}")
    t = t - t[0]
    trend = np.polyval(np.polyfit(t, y, 2), t)
    rest = y - trend
    dt = float(np.mean(np.diff(t)))
    spectrum = np.abs(np.fft.rfft(rest * np.hanning(rest.size)))
    freqs = np.fft.rfftfreq(rest.size, dt)
    peak = int(np.argmax(spectrum[1:])) + 1
    omega0 = 2.0 * math.pi * freqs[peak]
    amp0 = float(np.max(np.abs(rest))) or 1e-12
    coef = np.polyfit(t, y, 2)
    best = None
    for phase0 in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
        start = [coef[2], coef[1], coef[0], amp0, 0.05 * omega0, omega0, phase0]
        try:
            params, _ = curve_fit(_model, t, y, p0=start, maxfev=20000)
        except RuntimeError:
            continue
        residual = float(np.sqrt(np.mean((_model(t, *params) - y) ** 2)))
        if best is None or residual < best[1]:
            best = (params, residual)
    if best is None:
        raise ValueError("fit_damped_sine: the fit did not converge")
    params, residual = best
    amp, sigma, omega = abs(params[3]), params[4], abs(params[5])
    omega_n = math.hypot(sigma, omega)
    return Ringing(
        frequency_hz=omega_n / (2.0 * math.pi),
        damping_ratio=sigma / omega_n,
        amplitude=amp,
        relative_residual=residual / amp if amp > 0 else math.inf,
    )


def _two_modes(t: np.ndarray, c0: float, c1: float, c2: float, a1: float, s1: float, w1: float,
               f1: float, a2: float, s2: float, w2: float, f2: float) -> np.ndarray:  # fmt: skip
    return _model(t, c0, c1, c2, a1, s1, w1, f1) + a2 * np.exp(-s2 * t) * np.sin(w2 * t + f2)


def fit_two_damped_sines(
    t: np.ndarray, y: np.ndarray, early: float = 0.2
) -> tuple[Ringing, Ringing]:
    """Fit two damped sines on a quadratic trend; returns the modes ordered by frequency.

    For a joint whose response holds its own mode and a coupled one (the knuckle rings at its
    own oil-spring frequency and at the boom's): the slow, long-lived mode is fitted on the
    whole record, the other on the first ``early`` seconds of what is left, and both together
    from there. Each mode's amplitude and the joint fit's residual relative to the larger
    amplitude are reported.
    """
    t = np.asarray(t, dtype=float) - float(np.asarray(t)[0])
    y = np.asarray(y, dtype=float)
    slow = fit_damped_sine(t, y)
    coef = np.polyfit(t, y, 2)
    best_slow = None
    w_s = 2.0 * math.pi * slow.frequency_hz
    for phase in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
        start = [coef[2], coef[1], coef[0], slow.amplitude, slow.damping_ratio * w_s, w_s, phase]
        try:
            params, _ = curve_fit(_model, t, y, p0=start, maxfev=20000)
        except RuntimeError:
            continue
        err = float(np.sum((_model(t, *params) - y) ** 2))
        if best_slow is None or err < best_slow[1]:
            best_slow = (params, err)
    if best_slow is None:
        raise ValueError("fit_two_damped_sines: the slow mode did not converge")
    rest = y - _model(t, *best_slow[0])
    window = t <= early
    fast = fit_damped_sine(t[window], rest[window])
    w_f = 2.0 * math.pi * fast.frequency_hz
    best = None
    for phase in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
        start = [*best_slow[0], fast.amplitude, fast.damping_ratio * w_f, w_f, phase]
        try:
            params, _ = curve_fit(_two_modes, t, y, p0=start, maxfev=40000)
        except RuntimeError:
            continue
        err = float(np.sqrt(np.mean((_two_modes(t, *params) - y) ** 2)))
        if best is None or err < best[1]:
            best = (params, err)
    if best is None:
        raise ValueError("fit_two_damped_sines: the joint fit did not converge")
    params, err = best
    modes = []
    scale = max(abs(params[3]), abs(params[7]))
    for amp, sigma, omega in ((params[3], params[4], params[5]), (params[7], params[8], params[9])):
        omega_n = math.hypot(sigma, omega)
        modes.append(Ringing(omega_n / (2.0 * math.pi), sigma / omega_n, abs(amp), err / scale))
    modes.sort(key=lambda mode: mode.frequency_hz)
    return modes[0], modes[1]


def holding_spools(p: np.ndarray, q: Sequence[float]) -> np.ndarray:
    """State at rest at joints ``q`` (q1..q4) whose spools hold it: for each valve the spool
    position and chamber pressures where both chamber flows vanish (valve flow = piston
    leakage) and the pressure force balances the static load. With null leakage that spool
    sits off centre. A valve without null leakage has no smooth holding point (its flows kink
    at null): it keeps :func:`equilibrium_state`'s centred spool, which holds but for the
    piston leakage. The valve memories are set so that the same command keeps the spool there.
    """
    x = equilibrium_state(p, q)
    loads = kernel.gravity_load(p, float(q[0]), float(q[1]), float(q[2]), float(p[0]))
    for j in range(3):
        if p[valve_index(j, V_LEAK_CONDUCTANCE)] * p[P_SW_LEAKAGE] == 0.0:
            command = -p[valve_index(j, V_BIAS)]
            x[S_VPLAY + j] = command
            x[S_VHELD + j] = command
            continue
        _, arm = cylinder_geometry(p, j, float(q[j]))
        load = loads[j] / arm
        area_a = p[cylinder_index(j, C_AA)]
        area_b = p[cylinder_index(j, C_AB)]
        leak = p[cylinder_index(j, C_LEAK)] * p[P_SW_LEAKAGE]

        def residual(z: np.ndarray, j: int = j, load: float = load, area_a: float = area_a,
                     area_b: float = area_b, leak: float = leak) -> list[float]:  # fmt: skip
            u, p_a, p_b = z[0] * 1e-3, z[1] * 1e6, z[2] * 1e6
            q_a, q_b, _ = valve_flows(p, j, u, p_a, p_b)
            q_leak = leak * (p_a - p_b)
            return [
                (q_a - q_leak) * 1e7,
                (q_b + q_leak) * 1e7,
                (p_a * area_a - p_b * area_b - load) * 1e-3,
            ]

        z0 = [0.0, x[S_PA + j] / 1e6, x[S_PB + j] / 1e6]
        z, _, ok, message = fsolve(residual, z0, xtol=1e-12, full_output=True)
        if ok != 1:
            raise ValueError(f"holding_spools: valve {j} found no holding spool ({message})")
        u = z[0] * 1e-3
        x[S_U + j] = u
        x[S_PA + j] = z[1] * 1e6
        x[S_PB + j] = z[2] * 1e6
        command = u - p[valve_index(j, V_BIAS)]
        x[S_VPLAY + j] = command
        x[S_VHELD + j] = command
    return x


def pulse_response(
    rig: RigParams,
    joint: int,
    pose: tuple[float, float],
    pulse: float,
    pulse_time: float,
    duration: float,
    physics_rate: float,
    switched_off: Sequence[str] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) from the end of the pulse and the samples of q_joint (rad, or m for the
    telescope) of the pulse experiment :func:`oil_spring_ringing` describes, with the
    dissipation named in ``switched_off`` (:data:`SWITCHES`) off."""
    if joint not in (0, 1, 2):
        raise ValueError(f"joint = {joint}: expected 0 (boom), 1 (knuckle) or 2 (telescope)")
    q = inverse_kinematics_with_margin(rig, pose)
    if q is None:
        raise ValueError(f"pose = {pose}: outside the rig's workspace margin")
    dt = 1.0 / physics_rate
    batch = CraneBatch(rig, control_period=dt, physics_rate=physics_rate)
    batch.plant[0] = _switched_off(batch.plant[0], switched_off)
    batch.reset_row(0, (*q, 0.0))
    batch.state[0] = holding_spools(batch.plant[0], (*q, 0.0))
    hold = batch.state[0, S_VHELD : S_VHELD + 3].copy()
    command = hold.copy()
    command[joint] += pulse
    for _ in range(round(pulse_time / dt)):
        batch.step(command[None, :])
    n = round(duration / dt)
    samples = np.empty(n)
    for k in range(n):
        batch.step(hold[None, :])
        samples[k] = batch.state[0, joint]
    return np.arange(n) * dt, samples


def oil_spring_ringing(
    rig: RigParams,
    joint: int,
    pose: tuple[float, float] = (1.0, 1.0),
    pulse: float = 0.02,
    pulse_time: float = 0.01,
    duration: float = 0.6,
    physics_rate: float = PHYSICS_RATE["hydraulic"],
) -> Ringing:
    """Ringing of ``joint`` (0 boom, 1 knuckle, 2 telescope) after a valve pulse at ``pose``,
    as one damped mode.

    The hydraulic tier starts at rest at the tool point ``pose`` (m, local) with holding
    spools; valve ``joint`` gets ``pulse`` (fraction of the stroke) on top of its holding
    command for ``pulse_time`` (s), then the holding command again; q_joint is sampled every
    physics step for ``duration`` (s) from the end of the pulse and fitted
    (:func:`fit_damped_sine`). A joint that rings in two modes (the knuckle) needs
    :func:`oil_spring_modes`; the fit's ``relative_residual`` shows it (≳ 0.1).
    """
    t, y = pulse_response(rig, joint, pose, pulse, pulse_time, duration, physics_rate)
    return fit_damped_sine(t, y)


def oil_spring_modes(
    rig: RigParams,
    joint: int,
    pose: tuple[float, float] = (1.0, 1.0),
    pulse: float = 0.02,
    pulse_time: float = 0.01,
    duration: float = 1.0,
    physics_rate: float = PHYSICS_RATE["hydraulic"],
) -> tuple[Ringing, Ringing]:
    """The two modes of ``joint``'s response to the pulse of :func:`oil_spring_ringing`,
    ordered by frequency (:func:`fit_two_damped_sines`)."""
    t, y = pulse_response(rig, joint, pose, pulse, pulse_time, duration, physics_rate)
    return fit_two_damped_sines(t, y)


@dataclass(frozen=True)
class LinearMode:
    """One joint's oil-spring mode of the linearised plant: natural frequency (Hz), damping
    ratio (-, above 1 for an overdamped mode, from its two real eigenvalues), the joint whose
    piston moves most in it (0 boom, 1 knuckle, 2 telescope) and each piston's travel in the
    mode relative to the largest (-)."""

    frequency_hz: float
    damping_ratio: float
    joint: int
    piston_share: tuple[float, float, float]


def linearised_oil_spring_modes(
    rig: RigParams, pose: tuple[float, float] = (1.0, 1.0), switched_off: Sequence[str] = ()
) -> tuple[LinearMode, LinearMode, LinearMode]:
    """Each joint's (0, 1, 2) oil-spring mode of the hydraulic tier linearised at the holding
    state of :func:`oil_spring_ringing` at ``pose`` (m, local), spools frozen, the dissipation
    named in ``switched_off`` (:data:`SWITCHES`) off.

    At rest the seal friction is in its presliding regime (docs/model.md §3.5): the bristles add
    the stiffness σ0 and the damping σ1 + F_v, so the mode is stiffer than the oil spring alone
    and a pulse that makes the seal slide (a larger one) rings slower and more damped.

    The eigenvectors are compared in piston travel (joint amplitude times the moment arm,
    m), the one unit the revolute and prismatic joints share. A joint's mode is the lowest
    complex pair it dominates, the payload's swing (the pair nearest the pendulum frequency)
    left out; a joint that dominates no pair is overdamped, and its mode is the two fastest real
    eigenvalues it dominates, λ1 λ2 = ω_n², λ1 + λ2 = −2 ζ ω_n. Raises ValueError for a pose
    outside the workspace or a joint with neither.
    """
    q = inverse_kinematics_with_margin(rig, pose)
    if q is None:
        raise ValueError(f"pose = {pose}: outside the rig's workspace margin")
    p = _switched_off(pack_params(rig), switched_off)
    x = holding_spools(p, (*q, 0.0))
    # every integrated state but the spools' positions and rates (frozen)
    eigenvalues, vectors = np.linalg.eig(rk4_jacobian(p, x, TIERS["hydraulic"]))
    arms = np.array([cylinder_geometry(p, j, float(q[j]))[1] for j in range(3)])
    pistons = np.abs(vectors[:3, :]) * arms[:, None]
    shares = pistons / np.maximum(pistons.max(axis=0), 1e-300)
    dominant = np.argmax(pistons, axis=0)
    # the zero modes (bristles and memories at rest) come out of the finite differences as
    # round-off, possibly as a "pair" of 1e-16 Hz: a mode is at least 1e-9 of the fastest
    modal = np.abs(eigenvalues) > 1e-9 * np.abs(eigenvalues).max()
    pairs = np.flatnonzero(modal & (eigenvalues.imag > 1e-9 * np.abs(eigenvalues)))
    swing = 2.0 * math.pi * natural_frequency_hz(p)
    pairs = pairs[np.argsort(np.abs(eigenvalues[pairs]))]
    payload = pairs[np.argmin(np.abs(np.abs(eigenvalues[pairs]) - swing))]
    modes = []
    for j in range(3):
        own = [k for k in pairs if dominant[k] == j and k != payload]
        if own:
            lam = complex(eigenvalues[own[0]])
            omega_n, zeta, share = abs(lam), -lam.real / abs(lam), shares[:, own[0]]
        else:
            real = np.flatnonzero(modal & (np.abs(eigenvalues.imag) <= 1e-9 * np.abs(eigenvalues))
                                  & (dominant == j) & (eigenvalues.real < 0.0))  # fmt: skip
            if real.size < 2:
                raise ValueError(f"joint {j}: no oil-spring mode in the linearised plant")
            fast = real[np.argsort(eigenvalues[real].real)[:2]]
            lam1, lam2 = eigenvalues[fast].real
            omega_n = math.sqrt(lam1 * lam2)
            zeta = -(lam1 + lam2) / (2.0 * omega_n)
            share = shares[:, fast[0]]
        modes.append(LinearMode(omega_n / (2.0 * math.pi), float(zeta), j,
                                (float(share[0]), float(share[1]), float(share[2]))))  # fmt: skip
    return modes[0], modes[1], modes[2]
