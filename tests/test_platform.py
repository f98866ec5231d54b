"""Tests of the platform heave model (heave_gym.model.platform)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from heave_gym.model import platform as pf
from heave_gym.params import nominal_rig

HEAVE_LIMIT = nominal_rig().platform.heave_limit  # 0.30 m


def rng(seed: int) -> np.random.Generator:
    return np.random.default_rng(seed)


def heave_at_many(c: pf.HeaveComponents, t: np.ndarray) -> np.ndarray:
    """(len(t), 3) array of the compiled heave_at."""
    return np.array([pf.heave_at(float(ti), c.amplitude, c.omega, c.phase) for ti in t])


# --- exact regular heave ------------------------------------------------------------------


@pytest.mark.parametrize(("a", "f", "phi"), [(0.15, 0.2, 0.0), (0.07, 0.9, 1.3), (0.3, 0.05, -2.0)])
def test_sine_is_exact(a: float, f: float, phi: float) -> None:
    c = pf.sine(a, f, phi)
    t = np.linspace(0.0, 60.0, 1201)
    w = 2.0 * math.pi * f
    z_ref = a * np.sin(w * t + phi)
    zd_ref = a * w * np.cos(w * t + phi)
    zdd_ref = -a * w * w * np.sin(w * t + phi)
    z, zd, zdd = pf.evaluate(c, t)
    np.testing.assert_allclose(z, z_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(zd, zd_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(zdd, zdd_ref, rtol=0.0, atol=1e-12)
    compiled = heave_at_many(c, t)
    np.testing.assert_allclose(compiled[:, 0], z_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(compiled[:, 1], zd_ref, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(compiled[:, 2], zdd_ref, rtol=0.0, atol=1e-12)
    accel = [pf.heave_accel_at(float(ti), c.amplitude, c.omega, c.phase) for ti in t]
    np.testing.assert_allclose(accel, zdd_ref, rtol=0.0, atol=1e-12)


def test_paper_scenario_c_heave() -> None:
    c = pf.sine(0.15, 0.2)
    assert c.n_components == 1
    assert c.amplitude[0] == 0.15
    assert c.omega[0] == pytest.approx(2.0 * math.pi * 0.2, rel=1e-15)
    assert pf.max_abs_heave(c, 10.0) == pytest.approx(0.15, rel=1e-12)


def test_still_is_zero_and_nonempty() -> None:
    c = pf.still()
    assert c.n_components == 1
    t = np.linspace(0.0, 10.0, 11)
    for arr in pf.evaluate(c, t):
        assert np.all(arr == 0.0)
    assert pf.heave_at(3.0, c.amplitude, c.omega, c.phase) == (0.0, 0.0, 0.0)
    assert pf.heave_accel_at(3.0, c.amplitude, c.omega, c.phase) == 0.0
    assert pf.max_abs_heave(c, 10.0) == 0.0


# --- derivatives of an irregular sea ------------------------------------------------------


def test_derivatives_match_finite_differences() -> None:
    c = pf.jonswap(0.2, 6.0, 3.3, rng(3), 300.0, HEAVE_LIMIT)
    t = np.linspace(1.0, 299.0, 997)
    z, zd, zdd = pf.evaluate(c, t)
    # Central differences: O(h²) truncation; h chosen well above the rounding floor.
    h1, h2 = 1e-4, 1e-3
    zp, _, _ = pf.evaluate(c, t + h1)
    zm, _, _ = pf.evaluate(c, t - h1)
    fd1 = (zp - zm) / (2.0 * h1)
    zp, _, _ = pf.evaluate(c, t + h2)
    zm, _, _ = pf.evaluate(c, t - h2)
    fd2 = (zp - 2.0 * z + zm) / h2**2
    assert np.max(np.abs(fd1 - zd)) <= 1e-6 * np.max(np.abs(zd))
    assert np.max(np.abs(fd2 - zdd)) <= 1e-5 * np.max(np.abs(zdd))
    # The compiled kernels agree with numpy.
    compiled = heave_at_many(c, t[::50])
    np.testing.assert_allclose(compiled[:, 0], z[::50], rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(compiled[:, 1], zd[::50], rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(compiled[:, 2], zdd[::50], rtol=0.0, atol=1e-13)
    accel = [pf.heave_accel_at(float(ti), c.amplitude, c.omega, c.phase) for ti in t[::50]]
    np.testing.assert_allclose(accel, zdd[::50], rtol=0.0, atol=1e-13)


@settings(max_examples=25, deadline=None)
@given(
    amplitude=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=6),
    t=st.floats(-1e3, 1e3),
    data=st.data(),
)
def test_heave_at_equals_evaluate(amplitude: list[float], t: float, data: st.DataObject) -> None:
    k = len(amplitude)
    omega = data.draw(st.lists(st.floats(0.0, 20.0), min_size=k, max_size=k))
    phase = data.draw(st.lists(st.floats(-10.0, 10.0), min_size=k, max_size=k))
    c = pf.HeaveComponents(np.array(amplitude), np.array(omega), np.array(phase))
    z, zd, zdd = pf.evaluate(c, t)
    got = pf.heave_at(t, c.amplitude, c.omega, c.phase)
    np.testing.assert_allclose(got, (z, zd, zdd), rtol=1e-12, atol=1e-12)
    assert pf.heave_accel_at(t, c.amplitude, c.omega, c.phase) == pytest.approx(
        float(zdd), rel=1e-12, abs=1e-12
    )


# --- the spectrum -------------------------------------------------------------------------


def test_spectrum_closed_forms() -> None:
    hs, tp = 0.5, 7.0
    wp = 2.0 * math.pi / tp
    assert pf.jonswap_spectrum(0.0, hs, tp)[()] == 0.0
    # gamma = 1 is Pierson–Moskowitz, which integrates exactly to Hs²/16.
    m0_pm = quad(lambda w: pf.jonswap_spectrum(w, hs, tp, 1.0)[()], 0.0, np.inf, limit=200)[0]
    assert m0_pm == pytest.approx(hs**2 / 16.0, rel=1e-6)
    # A_γ is an approximate normalisation: within 1 % for the mean JONSWAP γ = 3.3.
    m0 = sum(
        quad(lambda w: pf.jonswap_spectrum(w, hs, tp, 3.3)[()], lo, hi, limit=200)[0]
        for lo, hi in ((0.0, wp), (wp, np.inf))
    )
    assert m0 == pytest.approx(hs**2 / 16.0, rel=0.01)
    # The peak is at ωp, and γ is the enhancement there over Pierson–Moskowitz.
    w = np.linspace(0.2 * wp, 3.0 * wp, 28001)
    assert w[np.argmax(pf.jonswap_spectrum(w, hs, tp, 3.3))] == pytest.approx(wp, rel=1e-3)
    ratio = pf.jonswap_spectrum(wp, hs, tp, 3.3) / pf.jonswap_spectrum(wp, hs, tp, 1.0)
    assert ratio[()] == pytest.approx(3.3 * (1.0 - 0.287 * math.log(3.3)), rel=1e-12)


def test_spectrum_has_no_overflow_near_zero() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = pf.jonswap_spectrum(np.array([0.0, 1e-300, 1e-3, 0.01]), 1.0, 8.0)
    assert np.all(s == 0.0)
    assert s.shape == (4,)


def test_band_holds_the_energy() -> None:
    # Σ a_k²/2 is a Riemann sum of ∫S over 0.5…4 ωp, which holds 99.7 % of m0 for γ = 3.3.
    hs, tp = 1.0, 8.0
    c = pf.jonswap_components(hs, tp, 3.3, rng(0))
    variance = 0.5 * float(np.sum(c.amplitude**2))
    assert variance == pytest.approx(hs**2 / 16.0, rel=0.01)
    wp = 2.0 * math.pi / tp
    assert np.all(c.omega >= pf.BAND_LOW * wp)
    assert np.all(c.omega <= pf.BAND_HIGH * wp)
    assert np.all(np.diff(c.omega) > 0.0)
    assert c.n_components == 128


# --- statistics of a long realisation -----------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_long_realisation_has_requested_hs_and_tp(seed: int) -> None:
    # dt = 0.5 s: Nyquist 1 Hz, twice the highest component (4 ωp = 0.5 Hz).
    hs, tp, duration, dt = 0.1, 8.0, 3.0 * 3600.0, 0.5
    c = pf.jonswap(hs, tp, 3.3, rng(seed), duration, HEAVE_LIMIT)
    unscaled = pf.jonswap_components(hs, tp, 3.3, rng(seed))
    # No scaling happened: the stroke limit is far above this sea's peaks.
    assert np.array_equal(c.amplitude, unscaled.amplitude)
    assert pf.max_abs_heave(c, duration) < HEAVE_LIMIT
    z, _, _ = pf.evaluate(c, np.arange(0.0, duration, dt))
    hs_est, tp_est = pf.hs_tp_from_series(z, dt)
    assert hs_est == pytest.approx(hs, rel=0.05)
    assert tp_est == pytest.approx(tp, rel=0.05)


def test_hs_tp_of_a_sine() -> None:
    a, f, dt = 0.15, 0.2, 0.05
    z, _, _ = pf.evaluate(pf.sine(a, f), np.arange(0.0, 600.0, dt))
    hs, tp = pf.hs_tp_from_series(z, dt)
    assert hs == pytest.approx(4.0 * a / math.sqrt(2.0), rel=1e-3)
    assert tp == pytest.approx(1.0 / f, rel=0.01)


# --- reproducibility ----------------------------------------------------------------------


def test_same_seed_same_series_different_seed_different() -> None:
    t = np.linspace(0.0, 120.0, 2401)
    a = pf.jonswap(0.5, 7.0, 3.3, rng(42), 120.0, HEAVE_LIMIT)
    b = pf.jonswap(0.5, 7.0, 3.3, rng(42), 120.0, HEAVE_LIMIT)
    other = pf.jonswap(0.5, 7.0, 3.3, rng(43), 120.0, HEAVE_LIMIT)
    for name in ("amplitude", "omega", "phase"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    za, zb, zo = (pf.evaluate(c, t)[0] for c in (a, b, other))
    assert np.array_equal(za, zb)
    assert not np.array_equal(a.phase, other.phase)
    assert np.max(np.abs(za - zo)) > 0.1 * np.max(np.abs(za))


def test_jittered_frequencies_do_not_repeat() -> None:
    c = pf.jonswap_components(0.5, 8.0, 3.3, rng(5))
    spacing = np.diff(c.omega)
    # Equal spacing would make z periodic with period 2π/Δω; the jitter breaks that.
    assert np.std(spacing) > 0.2 * np.mean(spacing)


# --- stroke limit -------------------------------------------------------------------------


def test_scaling_keeps_the_stroke_without_clipping() -> None:
    hs, tp, duration, limit = 1.0, 8.0, 600.0, 0.30
    c = pf.jonswap(hs, tp, 3.3, rng(7), duration, limit)
    unscaled = pf.jonswap_components(hs, tp, 3.3, rng(7))
    t = np.linspace(0.0, duration, 120_001)  # 5 ms: 25x finer than the 16/period search grid
    z, _, zdd = pf.evaluate(c, t)
    peak = np.max(np.abs(z))
    assert peak <= limit + 1e-9
    assert peak >= 0.99 * limit
    # Scaled, not clipped: one factor on every amplitude, frequencies and phases untouched.
    factor = c.amplitude / unscaled.amplitude
    assert factor[0] < 0.9
    np.testing.assert_allclose(factor, factor[0], rtol=1e-12)
    assert np.array_equal(c.omega, unscaled.omega)
    assert np.array_equal(c.phase, unscaled.phase)
    z_unscaled, _, _ = pf.evaluate(unscaled, t)
    np.testing.assert_allclose(z, factor[0] * z_unscaled, rtol=0.0, atol=1e-12)
    # No flat tops: the acceleration stays smooth where |z| is largest.
    assert abs(zdd[np.argmax(np.abs(z))]) > 0.0


def test_max_abs_heave_is_the_true_maximum() -> None:
    c = pf.jonswap_components(0.4, 5.0, 3.3, rng(11))
    duration = 100.0
    found = pf.max_abs_heave(c, duration)
    fine = np.max(np.abs(pf.evaluate(c, np.linspace(0.0, duration, 200_001))[0]))
    assert fine <= found + 1e-12
    assert found - fine < 1e-8  # a 0.5 ms grid misses at most ½ z̈ (0.25 ms)² of the peak


def test_limit_heave_reports_factor() -> None:
    c = pf.sine(0.5, 0.1)
    limited, factor = pf.limit_heave(c, 20.0, 0.3)
    assert factor == pytest.approx(0.6, rel=1e-12)
    assert limited.amplitude[0] == pytest.approx(0.3, rel=1e-12)
    same, one = pf.limit_heave(c, 20.0, 0.6)
    assert same is c
    assert one == 1.0
    assert pf.limit_heave(c, 20.0, math.inf) == (c, 1.0)


# --- containers ---------------------------------------------------------------------------


def test_components_are_immutable_copies() -> None:
    a = np.array([0.1, 0.2])
    c = pf.HeaveComponents(a, [1.0, 2.0], [0.0, 1.0])
    a[0] = 5.0
    assert c.amplitude[0] == 0.1
    assert c.omega.dtype == np.float64
    with pytest.raises(ValueError, match="read-only"):
        c.amplitude[0] = 1.0
    with pytest.raises(AttributeError):
        c.amplitude = np.zeros(2)  # type: ignore[misc]


def test_stack_components_pads_with_silent_sines() -> None:
    sea = pf.jonswap_components(0.3, 6.0, 3.3, rng(1), n_components=5)
    cs = [pf.sine(0.15, 0.2), sea, pf.still()]
    a, w, p = pf.stack_components(cs)
    assert a.shape == w.shape == p.shape == (3, 5)
    for i, c in enumerate(cs):
        for t in (0.0, 1.7, 33.3):
            assert pf.heave_at(t, a[i], w[i], p[i]) == pytest.approx(
                pf.heave_at(t, c.amplitude, c.omega, c.phase), abs=1e-15
            )


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"amplitude": [-0.1], "omega": [1.0], "phase": [0.0]}, "amplitude"),
        ({"amplitude": [0.1], "omega": [-1.0], "phase": [0.0]}, "omega"),
        ({"amplitude": [0.1], "omega": [1.0], "phase": [np.nan]}, "phase"),
        ({"amplitude": [0.1], "omega": [np.inf], "phase": [0.0]}, "omega"),
        ({"amplitude": [0.1, 0.2], "omega": [1.0], "phase": [0.0]}, "shapes"),
        ({"amplitude": [], "omega": [], "phase": []}, "amplitude"),
        ({"amplitude": [[0.1]], "omega": [[1.0]], "phase": [[0.0]]}, "amplitude"),
    ],
)
def test_components_validation(kwargs: dict[str, list[float]], field: str) -> None:
    with pytest.raises(ValueError, match=field):
        pf.HeaveComponents(**kwargs)  # type: ignore[arg-type]


def _jonswap(**overrides: object) -> pf.HeaveComponents:
    args: dict[str, object] = {
        "hs": 0.5,
        "tp": 8.0,
        "gamma": 3.3,
        "rng": rng(0),
        "duration_s": 60.0,
        "heave_limit_m": 0.3,
        "n_components": 16,
    }
    args.update(overrides)
    return pf.jonswap(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("hs", 0.0),
        ("hs", -1.0),
        ("hs", np.nan),
        ("tp", 0.0),
        ("tp", np.inf),
        ("gamma", 0.9),
        ("duration_s", 0.0),
        ("heave_limit_m", 0.0),
        ("heave_limit_m", np.nan),
        ("n_components", 0),
        ("n_components", 2.5),
        ("n_components", True),
        ("rng", 42),
    ],
)
def test_jonswap_rejects_bad_input(name: str, value: object) -> None:
    with pytest.raises(ValueError, match=name):
        _jonswap(**{name: value})


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((-0.1, 0.2), "amplitude_m"),
        ((0.1, -0.2), "frequency_hz"),
        ((0.1, np.nan), "frequency_hz"),
        ((0.1, 0.2, np.inf), "phase_rad"),
        (("big", 0.2), "amplitude_m"),
    ],
)
def test_sine_rejects_bad_input(args: tuple[object, ...], name: str) -> None:
    with pytest.raises(ValueError, match=name):
        pf.sine(*args)  # type: ignore[arg-type]


def test_other_functions_reject_bad_input() -> None:
    with pytest.raises(ValueError, match="omega"):
        pf.jonswap_spectrum([-1.0, 1.0], 1.0, 8.0)
    with pytest.raises(ValueError, match="gamma"):
        pf.jonswap_spectrum(1.0, 1.0, 8.0, gamma=0.5)
    with pytest.raises(ValueError, match="hs"):
        pf.jonswap_spectrum(1.0, -1.0, 8.0)
    with pytest.raises(ValueError, match="duration_s"):
        pf.max_abs_heave(pf.sine(0.1, 0.2), -1.0)
    with pytest.raises(ValueError, match="dt"):
        pf.hs_tp_from_series(np.ones(100), 0.0)
    with pytest.raises(ValueError, match="z"):
        pf.hs_tp_from_series(np.ones(100), 0.1)
    with pytest.raises(ValueError, match="z"):
        pf.hs_tp_from_series(np.ones(5), 0.1)
    with pytest.raises(ValueError, match="segment_s"):
        pf.hs_tp_from_series(np.sin(np.arange(100.0)), 0.1, segment_s=-1.0)
    with pytest.raises(ValueError, match="factor"):
        pf.sine(0.1, 0.2).scaled(-1.0)
    with pytest.raises(ValueError, match="components"):
        pf.stack_components([])
