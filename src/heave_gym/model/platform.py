"""Platform motion: the paper's sine and irregular JONSWAP heave, and a vessel's surge, heave
and pitch from a wave spectrum through its RAOs (docs/model.md §7).

In the paper's scenarios the Stewart platform moves purely vertically. Its heave (m, up
positive) is always a finite sum of sines,

    z(t) = Σ_k a_k sin(ω_k t + φ_k),

so ż and z̈ are analytic and exact at any time the integrator asks for (no interpolation, no
stored time series, no z̈ jumps). One realisation is a :class:`HeaveComponents`; the env draws
one per reset from its seeded generator and hands the three arrays to the compiled kernel, which
needs only z̈ (the frame-L effective gravity is g + z̈; the kernel rotates each component's
phasor per half sub-step instead of calling sin, and the env's measurements use
:func:`heave_at`).

Builders:

- :func:`vessel_motion` – surge, heave and pitch (a :class:`PlatformMotion`, all three on the
  same frequencies) of a vessel (:class:`VesselRAO`, ``configs/vessels/*.yaml``) in a JONSWAP
  sea, scaled by one factor into the platform's surge, heave and pitch limits;
- :func:`still` – no heave (one zero-amplitude component, so kernels never see empty arrays);
- :func:`sine` – the paper's scenario C heave (0.15 m at 0.2 Hz);
- :func:`jonswap` – irregular heave from :func:`jonswap_spectrum`, scaled (never clipped) to the
  platform's stroke; :func:`jonswap_components` and :func:`limit_heave` are its two halves.

:func:`hs_tp_from_series` estimates (Hs, Tp) back from a sampled series, for validation.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit
from scipy.signal import welch

from heave_gym.params import config_dir, parse_yaml

__all__ = [
    "BAND_HIGH",
    "BAND_LOW",
    "MAX_GRID_SAMPLES_PER_PERIOD",
    "HeaveComponents",
    "PlatformMotion",
    "VesselRAO",
    "base_pose_at",
    "evaluate",
    "heave_accel_at",
    "heave_at",
    "hs_tp_from_series",
    "jonswap",
    "jonswap_components",
    "jonswap_spectrum",
    "limit_heave",
    "load_vessel",
    "max_abs_heave",
    "sine",
    "stack_components",
    "still",
    "vessel_motion",
]

# Discretisation band of the JONSWAP spectrum, in multiples of the peak frequency ωp.
# Below 0.5 ωp the factor exp(-1.25 (ωp/ω)^4) <= e^-20 leaves no energy at all. The band up to
# 4 ωp holds 99.7 % of m0 for γ = 3.3 (99.5 % for γ = 1), so Hs comes out 0.2 % (0.3 %) low.
# The cut-off matters for z̈ rather than z: the tail S ∝ ω^-5 gives an acceleration spectrum
# ω^4 S ∝ 1/ω, whose integral grows with the log of the cut-off; a fixed 4 ωp (0.5 Hz at
# Tp = 8 s) keeps z̈ well defined and within what a real platform follows.
BAND_LOW = 0.5
BAND_HIGH = 4.0

# Samples per period of the fastest component on the grid that looks for max |z| (see
# :func:`max_abs_heave`). Eight times the Nyquist rate: every local maximum of |z| shows up as
# a local maximum on the grid, which Newton's method then refines to the exact peak.
MAX_GRID_SAMPLES_PER_PERIOD = 16

# Rows of the (time x component) phase matrix evaluated at once, to bound memory on long series.
_CHUNK = 8192

# Welch segment of hs_tp_from_series, in (rough) peak periods.
_SEGMENT_PERIODS = 16.0


# --- validation helpers ---------------------------------------------------------------------


def _finite(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {value!r}: expected a real number") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} = {value!r}: expected a finite number")
    return x


def _positive(name: str, value: float) -> float:
    x = _finite(name, value)
    if not x > 0.0:
        raise ValueError(f"{name} = {value!r}: expected a number > 0")
    return x


def _non_negative(name: str, value: float) -> float:
    x = _finite(name, value)
    if not x >= 0.0:
        raise ValueError(f"{name} = {value!r}: expected a number >= 0")
    return x


def _gamma(value: float) -> float:
    x = _finite("gamma", value)
    if not x >= 1.0:
        raise ValueError(f"gamma = {value!r}: expected a peak enhancement factor >= 1")
    return x


def _heave_limit(value: float) -> float:
    # inf is allowed and means "no stroke limit" (no scaling).
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"heave_limit_m = {value!r}: expected a real number") from None
    if not x > 0.0:  # also rejects NaN
        raise ValueError(f"heave_limit_m = {value!r}: expected a number > 0 (inf: no limit)")
    return x


# --- the realisation ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class HeaveComponents:
    """One heave realisation z(t) = Σ_k a_k sin(ω_k t + φ_k).

    The arrays are copied to contiguous, read-only float64 arrays on construction, so a
    realisation is immutable and can be handed to numba kernels directly. Equality is identity
    (compare the arrays with ``np.array_equal`` for value equality).

    Parameters
    ----------
    amplitude
        a_k (m), shape (K,), finite and >= 0.
    omega
        ω_k (rad/s), shape (K,), finite and >= 0.
    phase
        φ_k (rad), shape (K,), finite.

    Raises
    ------
    ValueError
        Naming the field, the offending value and what was expected (K >= 1, equal shapes,
        finite, amplitude >= 0, omega >= 0).
    """

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("amplitude", "omega", "phase"):
            raw = getattr(self, name)
            try:
                arr = np.array(raw, dtype=np.float64, copy=True, order="C")
            except (TypeError, ValueError):
                raise ValueError(f"{name} = {raw!r}: expected a 1-D array of numbers") from None
            if arr.ndim != 1:
                raise ValueError(f"{name} has shape {arr.shape}: expected a 1-D array")
            if arr.size == 0:
                raise ValueError(f"{name} has shape (0,): expected at least one component")
            bad = np.flatnonzero(~np.isfinite(arr))
            if bad.size:
                k = int(bad[0])
                raise ValueError(f"{name}[{k}] = {arr[k]}: expected a finite number")
            arrays[name] = arr
        shapes = {name: arr.shape for name, arr in arrays.items()}
        if len(set(shapes.values())) != 1:
            raise ValueError(
                f"amplitude, omega, phase have shapes {shapes['amplitude']}, {shapes['omega']}, "
                f"{shapes['phase']}: expected equal shapes"
            )
        for name in ("amplitude", "omega"):
            bad = np.flatnonzero(arrays[name] < 0.0)
            if bad.size:
                k = int(bad[0])
                raise ValueError(f"{name}[{k}] = {arrays[name][k]}: expected a number >= 0")
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_components(self) -> int:
        """K, the number of sines."""
        return int(self.amplitude.shape[0])

    @property
    def max_omega(self) -> float:
        """The highest component frequency max ω_k (rad/s) among non-zero amplitudes (0 if none)."""
        active = self.omega[self.amplitude > 0.0]
        return float(active.max()) if active.size else 0.0

    def scaled(self, factor: float) -> HeaveComponents:
        """The same sea with every amplitude multiplied by ``factor`` (>= 0)."""
        factor = _non_negative("factor", factor)
        return HeaveComponents(self.amplitude * factor, self.omega, self.phase)


def still() -> HeaveComponents:
    """No heave: z = ż = z̈ = 0 (one zero-amplitude component, so kernels never see K = 0)."""
    return HeaveComponents(np.zeros(1), np.zeros(1), np.zeros(1))


def sine(amplitude_m: float, frequency_hz: float, phase_rad: float = 0.0) -> HeaveComponents:
    """Regular heave z(t) = A sin(2π f t + φ), the paper's scenario C (A = 0.15 m, f = 0.2 Hz).

    Parameters
    ----------
    amplitude_m
        A (m), >= 0.
    frequency_hz
        f (Hz), >= 0.
    phase_rad
        φ (rad).

    Returns
    -------
    HeaveComponents
        One component.
    """
    a = _non_negative("amplitude_m", amplitude_m)
    f = _non_negative("frequency_hz", frequency_hz)
    phi = _finite("phase_rad", phase_rad)
    return HeaveComponents(np.array([a]), np.array([2.0 * math.pi * f]), np.array([phi]))


def stack_components(
    components: Sequence[HeaveComponents],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pack several realisations into (N, K_max) arrays for a batched kernel.

    Shorter realisations are padded with zero-amplitude components (ω = φ = 0), which add
    nothing to z, ż or z̈, so row i of the result describes ``components[i]`` exactly.

    Returns
    -------
    amplitude, omega, phase
        Contiguous float64 arrays of shape (N, K_max), units m, rad/s, rad.
    """
    if len(components) == 0:
        raise ValueError("components = []: expected at least one HeaveComponents")
    for i, c in enumerate(components):
        if not isinstance(c, HeaveComponents):
            raise ValueError(f"components[{i}] = {c!r}: expected a HeaveComponents")
    k_max = max(c.n_components for c in components)
    out = tuple(np.zeros((len(components), k_max)) for _ in range(3))
    for i, c in enumerate(components):
        k = c.n_components
        out[0][i, :k], out[1][i, :k], out[2][i, :k] = c.amplitude, c.omega, c.phase
    return out


# --- evaluation -----------------------------------------------------------------------------


@njit(cache=True)
def heave_at(
    t: float, amplitude: np.ndarray, omega: np.ndarray, phase: np.ndarray
) -> tuple[float, float, float]:
    """Heave, heave rate and heave acceleration at time ``t`` (compiled, scalar).

    Parameters
    ----------
    t
        Time (s).
    amplitude, omega, phase
        The arrays of a :class:`HeaveComponents` (m, rad/s, rad), shape (K,).

    Returns
    -------
    z, zd, zdd
        z (m), ż (m/s), z̈ (m/s²).
    """
    z = 0.0
    zd = 0.0
    zdd = 0.0
    for k in range(amplitude.shape[0]):
        arg = omega[k] * t + phase[k]
        s = math.sin(arg)
        a = amplitude[k]
        w = omega[k]
        z += a * s
        zd += a * w * math.cos(arg)
        zdd -= a * w * w * s
    return z, zd, zdd


@njit(cache=True)
def heave_accel_at(t: float, amplitude: np.ndarray, omega: np.ndarray, phase: np.ndarray) -> float:
    """Heave acceleration z̈(t) (m/s²) only, for the physics kernel (compiled, scalar).

    Same arguments as :func:`heave_at`; t in s.
    """
    zdd = 0.0
    for k in range(amplitude.shape[0]):
        w = omega[k]
        zdd -= amplitude[k] * w * w * math.sin(w * t + phase[k])
    return zdd


def evaluate(
    components: HeaveComponents, t: np.ndarray | Sequence[float] | float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """z, ż, z̈ at the times ``t`` (vectorised numpy, for plots and tests).

    Parameters
    ----------
    components
        The realisation.
    t
        Times (s), any shape.

    Returns
    -------
    z, zd, zdd
        Arrays of the shape of ``t``: z (m), ż (m/s), z̈ (m/s²).
    """
    t_arr = np.asarray(t, dtype=np.float64)
    flat = t_arr.reshape(-1)
    a, w, p = components.amplitude, components.omega, components.phase
    aw, aww = a * w, a * w * w
    z, zd, zdd = (np.empty(flat.shape) for _ in range(3))
    for start in range(0, flat.size, _CHUNK):
        sl = slice(start, start + _CHUNK)
        arg = np.multiply.outer(flat[sl], w) + p
        s = np.sin(arg)
        z[sl] = s @ a
        zd[sl] = np.cos(arg) @ aw
        zdd[sl] = -(s @ aww)
    return z.reshape(t_arr.shape), zd.reshape(t_arr.shape), zdd.reshape(t_arr.shape)


def _z_only(components: HeaveComponents, t: np.ndarray) -> np.ndarray:
    """z(t) (m) for a 1-D time array, chunked; cheaper than :func:`evaluate` (no derivatives)."""
    z = np.empty(t.shape)
    for start in range(0, t.size, _CHUNK):
        sl = slice(start, start + _CHUNK)
        z[sl] = np.sin(np.multiply.outer(t[sl], components.omega) + components.phase) @ (
            components.amplitude
        )
    return z


# --- stroke limit ---------------------------------------------------------------------------


def max_abs_heave(components: HeaveComponents, duration_s: float) -> float:
    """max |z(t)| over t in [0, duration_s] (m), to rounding precision.

    A uniform grid with :data:`MAX_GRID_SAMPLES_PER_PERIOD` samples per period of the fastest
    component brackets every peak of |z|. Each grid peak that could hold the maximum (within
    the grid's worst-case error ½ Σ a_k ω_k² (Δt/2)² of the best grid value) is refined by
    Newton's method on ż = 0, using the analytic z̈, kept inside its bracket [t_i − Δt, t_i + Δt].
    So the result is the true maximum, not a grid value that a finer grid could exceed.

    Parameters
    ----------
    components
        The realisation.
    duration_s
        Length of the interval (s), > 0.
    """
    duration = _positive("duration_s", duration_s)
    w_max = components.max_omega
    if w_max == 0.0:  # constant heave: z(t) = Σ a_k sin φ_k
        return float(abs(np.sum(components.amplitude * np.sin(components.phase))))
    dt_target = 2.0 * math.pi / w_max / MAX_GRID_SAMPLES_PER_PERIOD
    n = max(2, math.ceil(duration / dt_target) + 1)
    t = np.linspace(0.0, duration, n)
    dt = t[1] - t[0]
    mag = np.abs(_z_only(components, t))
    padded = np.concatenate(([-np.inf], mag, [-np.inf]))
    peak = (mag >= padded[:-2]) & (mag >= padded[2:])
    best = float(mag.max())
    bound = 0.5 * float(np.sum(components.amplitude * components.omega**2)) * (0.5 * dt) ** 2
    idx = np.flatnonzero(peak & (mag >= best - bound))
    lo = np.maximum(t[idx] - dt, 0.0)
    hi = np.minimum(t[idx] + dt, duration)
    tc = t[idx].copy()
    for _ in range(12):  # quadratic convergence from within a sixteenth of a period
        _, zd, zdd = evaluate(components, tc)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(zdd != 0.0, zd / zdd, 0.0)
        tc = np.clip(tc - step, lo, hi)
    refined = np.abs(_z_only(components, tc))
    return float(max(best, refined.max()))


def limit_heave(
    components: HeaveComponents, duration_s: float, heave_limit_m: float
) -> tuple[HeaveComponents, float]:
    """Scale ``components`` so that max |z| over [0, duration_s] is at most ``heave_limit_m``.

    All amplitudes are multiplied by the same factor heave_limit_m / max|z| when the maximum
    (:func:`max_abs_heave`) exceeds the limit; otherwise the input is returned unchanged.
    Scaling keeps z a smooth sum of sines; clipping would make ż and z̈ jump.

    Parameters
    ----------
    components
        The realisation.
    duration_s
        The interval (s) over which the limit must hold, > 0 (the episode length).
    heave_limit_m
        The platform's heave stroke (m), > 0; ``math.inf`` disables the limit.

    Returns
    -------
    components, factor
        The (possibly) scaled realisation and the factor applied (1.0 when not scaled).
    """
    duration = _positive("duration_s", duration_s)
    limit = _heave_limit(heave_limit_m)
    if math.isinf(limit):
        return components, 1.0
    peak = max_abs_heave(components, duration)
    if peak <= limit:
        return components, 1.0
    factor = limit / peak
    return components.scaled(factor), factor


# --- JONSWAP --------------------------------------------------------------------------------


def jonswap_spectrum(
    omega: np.ndarray | Sequence[float] | float, hs: float, tp: float, gamma: float = 3.3
) -> np.ndarray:
    """JONSWAP heave spectrum S(ω) (m² s/rad).

    .. math::

        S(ω) = A_γ \\frac{5}{16} H_s^2 ω_p^4 ω^{-5} \\exp\\left(-\\frac54 (ω_p/ω)^4\\right)
               γ^{\\exp\\left(-(ω-ω_p)^2 / (2σ^2ω_p^2)\\right)},

    with A_γ = 1 − 0.287 ln γ (which makes ∫S dω ≈ Hs²/16; exact for γ = 1, the
    Pierson–Moskowitz spectrum), ω_p = 2π/Tp, σ = 0.07 for ω <= ω_p, else 0.09. S(0) = 0.

    Parameters
    ----------
    omega
        Angular frequencies (rad/s), >= 0, any shape.
    hs
        Significant wave height Hs (m), > 0.
    tp
        Peak period Tp (s), > 0.
    gamma
        Peak enhancement factor γ (-), >= 1.

    Returns
    -------
    numpy.ndarray
        S(ω), the shape of ``omega``.
    """
    hs = _positive("hs", hs)
    tp = _positive("tp", tp)
    gamma = _gamma(gamma)
    w = np.asarray(omega, dtype=np.float64)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"omega = {omega!r}: expected finite frequencies")
    if np.any(w < 0.0):
        raise ValueError(f"omega (min {float(w.min())}): expected frequencies >= 0 rad/s")
    wp = 2.0 * math.pi / tp
    out = np.zeros(w.shape)
    pos = w > 0.0
    wk = w[pos]
    sigma = np.where(wk <= wp, 0.07, 0.09)
    # Work in logs: ω^-5 overflows near ω = 0 where the exponential underflows (inf * 0).
    with np.errstate(over="ignore"):
        log_s = (
            math.log((1.0 - 0.287 * math.log(gamma)) * (5.0 / 16.0) * hs**2 * wp**4)
            - 5.0 * np.log(wk)
            - 1.25 * (wp / wk) ** 4
            + math.log(gamma) * np.exp(-((wk - wp) ** 2) / (2.0 * sigma**2 * wp**2))
        )
    out[pos] = np.exp(log_s)
    return out


def jonswap_components(
    hs: float, tp: float, gamma: float, rng: np.random.Generator, n_components: int = 128
) -> HeaveComponents:
    """Irregular heave from the JONSWAP spectrum, before any stroke limit.

    The band [:data:`BAND_LOW`, :data:`BAND_HIGH`] · ωp is split into ``n_components`` equal
    bins; ω_k is drawn uniformly inside bin k (the jitter makes the sum aperiodic, where equally
    spaced lines would repeat every 2π/Δω). Each ω_k gets the cell between the midpoints to its
    neighbours, Δω_k (the band's ends close the outer cells; Σ Δω_k is the band), and the
    amplitude a_k = √(2 S(ω_k) Δω_k). Using the actual cell rather than the nominal bin width
    keeps the realised spectral density equal to S where jittered lines happen to cluster.
    Phases are uniform on [0, 2π). The generator is used in a fixed order (jitter, then
    phases), so the same seed gives bitwise the same components.

    Parameters
    ----------
    hs, tp, gamma
        Hs (m) > 0, Tp (s) > 0, γ (-) >= 1, as in :func:`jonswap_spectrum`.
    rng
        The seeded generator (the env's).
    n_components
        K >= 1.
    """
    hs = _positive("hs", hs)
    tp = _positive("tp", tp)
    gamma = _gamma(gamma)
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r}: expected a numpy.random.Generator")
    if isinstance(n_components, bool):
        raise ValueError(f"n_components = {n_components!r}: expected an integer >= 1")
    try:
        k = operator.index(n_components)
    except TypeError:
        raise ValueError(f"n_components = {n_components!r}: expected an integer >= 1") from None
    if k < 1:
        raise ValueError(f"n_components = {n_components!r}: expected an integer >= 1")
    wp = 2.0 * math.pi / tp
    w_lo, w_hi = BAND_LOW * wp, BAND_HIGH * wp
    bin_width = (w_hi - w_lo) / k
    omega = w_lo + (np.arange(k) + rng.uniform(0.0, 1.0, size=k)) * bin_width
    edges = np.concatenate(([w_lo], 0.5 * (omega[1:] + omega[:-1]), [w_hi]))
    cell = np.diff(edges)
    amplitude = np.sqrt(2.0 * jonswap_spectrum(omega, hs, tp, gamma) * cell)
    phase = rng.uniform(0.0, 2.0 * math.pi, size=k)
    return HeaveComponents(amplitude, omega, phase)


def jonswap(
    hs: float,
    tp: float,
    gamma: float,
    rng: np.random.Generator,
    duration_s: float,
    heave_limit_m: float,
    n_components: int = 128,
) -> HeaveComponents:
    """Irregular JONSWAP heave that stays within the platform's stroke.

    :func:`jonswap_components` draws the sea (band 0.5…4 ωp, jittered frequencies, amplitudes
    √(2 S(ω_k) Δω_k), uniform phases from ``rng``); then :func:`limit_heave` evaluates
    max |z| over [0, duration_s] exactly (grid of 16 samples per period of the fastest
    component, peaks refined by Newton's method) and, if it exceeds ``heave_limit_m``, SCALES
    all amplitudes by heave_limit_m / max|z|. It never clips: clipping would make ż and z̈
    jump, and z̈ drives the pendulum and the crane. A scaled sea is thus gentler than the
    requested Hs; the realised Hs is (scale factor) · Hs.

    Parameters
    ----------
    hs
        Significant wave height Hs (m), > 0.
    tp
        Peak period Tp (s), > 0.
    gamma
        Peak enhancement γ (-), >= 1 (3.3: mean JONSWAP; 1: Pierson–Moskowitz).
    rng
        The seeded generator; same state → bitwise the same realisation.
    duration_s
        The interval (s) over which |z| <= heave_limit_m must hold, > 0 (the episode length;
        beyond it the limit is not guaranteed).
    heave_limit_m
        Platform heave stroke (m), > 0 (±0.30 m nominal); ``math.inf`` disables scaling.
    n_components
        K >= 1 (128 by default).

    Returns
    -------
    HeaveComponents
        K components (m, rad/s, rad).
    """
    components = jonswap_components(hs, tp, gamma, rng, n_components)
    limited, _ = limit_heave(components, duration_s, heave_limit_m)
    return limited


# --- validation -----------------------------------------------------------------------------


def _welch_peak_frequency(z: np.ndarray, fs: float, nperseg: int) -> float:
    """Peak frequency (Hz) of a Welch PSD, refined by a parabola through the log-PSD peak."""
    f, pxx = welch(z, fs=fs, nperseg=nperseg)
    i = int(np.argmax(pxx[1:])) + 1  # skip the DC bin
    if i + 1 < f.size and np.all(pxx[i - 1 : i + 2] > 0.0):
        y0, y1, y2 = np.log(pxx[i - 1 : i + 2])
        curvature = y0 - 2.0 * y1 + y2
        if curvature < 0.0:
            return float(f[i] + 0.5 * (y0 - y2) / curvature * (f[1] - f[0]))
    return float(f[i])


def hs_tp_from_series(
    z: np.ndarray | Sequence[float], dt: float, segment_s: float | None = None
) -> tuple[float, float]:
    """Estimate significant wave height and peak period from a sampled heave series.

    Hs = 4 √m0 with m0 the series' variance (= ∫S df, without the window's leakage). Tp is the
    inverse of the peak frequency of a Welch PSD (Hann window, 50 % overlap), refined by a
    parabola through the log-PSD at the peak bin and its neighbours.

    A sum-of-sines series has a line spectrum; a long Welch segment resolves the individual
    lines and its peak lands on whichever line is largest. Segments of about 16 peak periods
    instead average several lines per bin (resolution fp/16, refined by the parabola; 8, 12
    and 24 periods gave larger errors over 20 seeds and γ = 1, 3.3, 7). With
    ``segment_s=None`` a first, long-segment pass finds a rough peak and sets the segment to
    16 of its periods (capped at the series length).

    Parameters
    ----------
    z
        Heave samples (m), 1-D, at least 16 of them, not constant.
    dt
        Sample interval (s), > 0.
    segment_s
        Welch segment length (s); ``None`` chooses it as above.

    Returns
    -------
    hs, tp
        Hs (m), Tp (s).
    """
    dt = _positive("dt", dt)
    series = np.asarray(z, dtype=np.float64)
    if series.ndim != 1 or series.size < 16:
        raise ValueError(f"z has shape {series.shape}: expected a 1-D series of >= 16 samples")
    if not np.all(np.isfinite(series)):
        raise ValueError("z: expected finite samples")
    variance = float(np.var(series))
    if not variance > 0.0:
        raise ValueError("z: expected a series with non-zero variance")
    fs = 1.0 / dt
    n = series.size
    if segment_s is None:
        rough = _welch_peak_frequency(series, fs, max(16, n // 8))
        nperseg = round(_SEGMENT_PERIODS / rough / dt) if rough > 0.0 else n
    else:
        nperseg = round(_positive("segment_s", segment_s) / dt)
    nperseg = int(min(max(nperseg, 16), n))
    fp = _welch_peak_frequency(series, fs, nperseg)
    return 4.0 * math.sqrt(variance), 1.0 / fp


# --- surge and pitch: a vessel's motion in the crane's plane (docs/model.md §7.2) -----------


def _component_array(name: str, raw: object, k: int) -> np.ndarray:
    try:
        arr = np.array(raw, dtype=np.float64, copy=True, order="C")
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {raw!r}: expected a 1-D array of numbers") from None
    if arr.shape != (k,):
        raise ValueError(f"{name} has shape {arr.shape}: expected ({k},), one per heave component")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}[{int(bad[0])}] = {arr[int(bad[0])]}: expected a finite number")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class PlatformMotion:
    """Surge, heave and pitch of the platform on the heave's frequencies ω_k:

        z = Σ a_k sin(ω_k t + φ_k),  x = Σ s_k sin(ω_k t + ψ_k),  θ = Σ p_k sin(ω_k t + χ_k),

    the motion of frame L's origin (the crane's joint 1) in the global frame; θ is
    counter-clockwise in the crane's plane, so θ > 0 raises the tool side (docs/model.md §4.4).
    Pure heave has zero surge and pitch amplitudes.

    Parameters
    ----------
    heave
        The heave (m, rad/s, rad); its ω_k are the frequencies of all three.
    surge_amplitude, surge_phase
        s_k (m, >= 0) and ψ_k (rad), shape (K,).
    pitch_amplitude, pitch_phase
        p_k (rad, >= 0) and χ_k (rad), shape (K,).
    """

    heave: HeaveComponents
    surge_amplitude: np.ndarray
    surge_phase: np.ndarray
    pitch_amplitude: np.ndarray
    pitch_phase: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.heave, HeaveComponents):
            raise ValueError(f"heave = {self.heave!r}: expected a HeaveComponents")
        k = self.heave.n_components
        for name in ("surge_amplitude", "surge_phase", "pitch_amplitude", "pitch_phase"):
            arr = _component_array(name, getattr(self, name), k)
            if name.endswith("amplitude") and np.any(arr < 0.0):
                i = int(np.flatnonzero(arr < 0.0)[0])
                raise ValueError(f"{name}[{i}] = {arr[i]}: expected a number >= 0")
            object.__setattr__(self, name, arr)

    @classmethod
    def pure_heave(cls, heave: HeaveComponents) -> PlatformMotion:
        """The paper's case: ``heave`` with no surge and no pitch."""
        zeros = np.zeros(heave.n_components)
        return cls(heave, zeros, zeros, zeros, zeros)

    @property
    def surge(self) -> HeaveComponents:
        """The surge x(t) as a sum of sines (m, rad/s, rad)."""
        return HeaveComponents(self.surge_amplitude, self.heave.omega, self.surge_phase)

    @property
    def pitch(self) -> HeaveComponents:
        """The pitch θ(t) as a sum of sines (rad, rad/s, rad)."""
        return HeaveComponents(self.pitch_amplitude, self.heave.omega, self.pitch_phase)

    @property
    def moves_in_plane(self) -> bool:
        """True if the platform surges or pitches (False: the paper's pure heave)."""
        return bool(np.any(self.surge_amplitude > 0.0) or np.any(self.pitch_amplitude > 0.0))

    def scaled(self, factor: float) -> PlatformMotion:
        """The same motion with every amplitude multiplied by ``factor`` (>= 0)."""
        factor = _non_negative("factor", factor)
        return PlatformMotion(
            self.heave.scaled(factor),
            self.surge_amplitude * factor,
            self.surge_phase,
            self.pitch_amplitude * factor,
            self.pitch_phase,
        )


@njit(cache=True)
def base_pose_at(
    t: float,
    amplitude: np.ndarray,
    omega: np.ndarray,
    phase: np.ndarray,
    surge_pitch: np.ndarray,
) -> tuple[float, float, float, float, float, float]:
    """Surge, heave and pitch and their rates at time ``t`` (s) (compiled, scalar).

    ``amplitude``, ``omega``, ``phase`` are the heave's arrays (m, rad/s, rad), ``surge_pitch``
    (4, K) the surge amplitudes (m) and phases (rad), then the pitch amplitudes (rad) and phases
    (rad), as the kernel takes them (:func:`heave_gym.sim.kernel.advance`).

    Returns
    -------
    x, xd, z, zd, theta, theta_d
        m, m/s, m, m/s, rad, rad/s.
    """
    z, zd, _ = heave_at(t, amplitude, omega, phase)
    x = 0.0
    xd = 0.0
    th = 0.0
    thd = 0.0
    for k in range(amplitude.shape[0]):
        w = omega[k]
        a = surge_pitch[0, k]
        if a != 0.0:
            arg = w * t + surge_pitch[1, k]
            x += a * math.sin(arg)
            xd += a * w * math.cos(arg)
        a = surge_pitch[2, k]
        if a != 0.0:
            arg = w * t + surge_pitch[3, k]
            th += a * math.sin(arg)
            thd += a * w * math.cos(arg)
    return x, xd, z, zd, th, thd


def _length_factors(kl_half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The hull-length averages of the wave's force and moment, x = kL/2:
    sin x / x (heave, surge) and 3 (sin x − x cos x) / x³ (pitch); both 1 in long waves."""
    x = np.asarray(kl_half, dtype=np.float64)
    small = x < 1e-3
    xs = np.where(small, 1.0, x)
    force = np.where(small, 1.0 - x * x / 6.0, np.sin(xs) / xs)
    moment = np.where(small, 1.0 - x * x / 10.0, 3.0 * (np.sin(xs) - xs * np.cos(xs)) / xs**3)
    return force, moment


@dataclass(frozen=True)
class VesselRAO:
    """Response amplitude operators of a vessel in head seas, surge, heave and pitch per metre
    of wave amplitude (docs/model.md §7.2, eq. P1–P3), from ``configs/vessels/<name>.yaml``.

    Heave and pitch are the zero-speed head-sea closed forms of a box-shaped hull of length L
    (the length averages of :func:`_length_factors`) times a single-degree-of-freedom
    amplification with the natural period and damping ratio given; surge follows the wave's
    horizontal particle motion averaged over the length. The crane stands at ``crane_x``,
    ``crane_z`` (m) from the point the RAOs refer to, which adds pitch × lever arm to its surge
    and heave (linearised).
    """

    name: str
    source: str
    length: float
    heave_period: float
    heave_damping: float
    pitch_period: float
    pitch_damping: float
    crane_x: float
    crane_z: float

    def __post_init__(self) -> None:
        for field_name in ("length", "heave_period", "pitch_period"):
            _positive(field_name, getattr(self, field_name))
        for field_name in ("heave_damping", "pitch_damping"):
            _positive(field_name, getattr(self, field_name))
        for field_name in ("crane_x", "crane_z"):
            _finite(field_name, getattr(self, field_name))

    def rao(self, omega: np.ndarray | Sequence[float] | float) -> tuple[np.ndarray, ...]:
        """Complex RAOs (surge m/m, heave m/m, pitch rad/m) at the crane at the wave
        frequencies ``omega`` (rad/s, > 0, deep water k = ω²/g): a wave elevation
        Im(ζ e^{iωt}) at the reference point moves the crane by Im(H ζ e^{iωt})."""
        w = np.asarray(omega, dtype=np.float64)
        if np.any(~np.isfinite(w)) or np.any(w <= 0.0):
            raise ValueError(f"omega = {omega!r}: expected finite frequencies > 0 rad/s")
        k = w * w / STANDARD_GRAVITY
        force, moment = _length_factors(0.5 * k * self.length)
        r_z = w * self.heave_period / (2.0 * math.pi)
        r_t = w * self.pitch_period / (2.0 * math.pi)
        heave = force / (1.0 - r_z**2 + 2j * self.heave_damping * r_z)
        # waves from ahead: the slope k ζ leads the elevation by 90°, and so does the
        # particles' horizontal motion (toward the stern under a crest)
        pitch = 1j * k * moment / (1.0 - r_t**2 + 2j * self.pitch_damping * r_t)
        surge = 1j * force
        # the crane at (crane_x, crane_z) from the reference point: R(θ) r ≈ r + θ k × r
        return surge - self.crane_z * pitch, heave + self.crane_x * pitch, pitch


STANDARD_GRAVITY = 9.80665  # m/s², for the deep-water dispersion k = ω²/g


@functools.lru_cache(maxsize=32)
def load_vessel(name_or_path: str | Path) -> VesselRAO:
    """A vessel by name (a file in ``configs/vessels``) or YAML path; unknown or missing fields
    raise ``ValueError`` naming them."""
    path = Path(name_or_path)
    if not path.suffix:
        path = config_dir() / "vessels" / f"{name_or_path}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in (config_dir() / "vessels").glob("*.yaml"))
            raise ValueError(f"vessel = {str(name_or_path)!r}: expected one of {known}")
    if not path.is_file():
        raise ValueError(f"vessel file {str(path)!r}: expected an existing YAML file")
    data = parse_yaml(path.read_text(encoding="utf-8"), path, what="vessel file")
    fields = {f.name for f in dataclasses.fields(VesselRAO)}
    if not isinstance(data, dict) or set(data) != fields:
        got = set(data) if isinstance(data, dict) else set()
        raise ValueError(
            f"vessel file {path.name}: missing {sorted(fields - got)}, unknown "
            f"{sorted(got - fields)}: expected exactly the fields {sorted(fields)}"
        )
    return VesselRAO(**data)


def vessel_motion(
    vessel: VesselRAO,
    hs: float,
    tp: float,
    gamma: float,
    rng: np.random.Generator,
    duration_s: float,
    limits: tuple[float, float, float],
    n_components: int = 64,
) -> tuple[PlatformMotion, float]:
    """The crane's surge, heave and pitch on ``vessel`` in a JONSWAP sea, within the platform.

    The sea is :func:`jonswap_components` (the wave elevation at the vessel's reference point,
    drawn from ``rng`` exactly as the pure-heave sea is); each component goes through the
    vessel's RAOs (:meth:`VesselRAO.rao`). Then the three motions are SCALED by one common
    factor, the smallest of limit / max|motion| over [0, duration_s] (:func:`max_abs_heave`
    applied to each), when a motion exceeds its platform limit: the motion keeps its shape and
    the ratio of surge, heave and pitch, as :func:`limit_heave` does for heave alone.

    Parameters
    ----------
    limits
        The platform's surge (m), heave (m) and pitch (rad) limits, each > 0 (inf: none).

    Returns
    -------
    motion, factor
        The motion and the scale factor applied (1.0 when within all limits).
    """
    lims = []
    for name, value in zip(("surge_limit", "heave_limit", "pitch_limit"), limits, strict=True):
        x = float(value)
        if not x > 0.0:  # also rejects NaN; inf means no limit
            raise ValueError(f"{name} = {value!r}: expected a number > 0 (inf: no limit)")
        lims.append(x)
    duration = _positive("duration_s", duration_s)
    sea = jonswap_components(hs, tp, gamma, rng, n_components)
    surge, heave, pitch = vessel.rao(sea.omega)
    motions = []
    for h in (surge, heave, pitch):
        c = sea.amplitude * h  # complex amplitude of Im(c e^{i(ωt + φ)})
        motions.append((np.abs(c), sea.phase + np.angle(c)))
    motion = PlatformMotion(
        HeaveComponents(motions[1][0], sea.omega, motions[1][1]),
        motions[0][0],
        motions[0][1],
        motions[2][0],
        motions[2][1],
    )
    factor = 1.0
    for part, limit in zip((motion.surge, motion.heave, motion.pitch), lims, strict=True):
        if math.isinf(limit):
            continue
        peak = max_abs_heave(part, duration)
        if peak > limit:
            factor = min(factor, limit / peak)
    return (motion.scaled(factor) if factor < 1.0 else motion), factor
