"""The drive across the plausible friction and valve-null envelope (issue 27, docs/model.md §10.4).

Every seal-friction and valve-null value of the rig is assumed; FRICTION_ENVELOPE
(envs/randomization.py) gives each one's plausible low and high end. At each corner (one value
at an end, the rest nominal; all low; all high; F_C and F_v both at their low end, the limit
cycle of issue 27) the ``analytic`` baseline's primary metric on A, C and SeaState must stay
within 2x of the nominal rig's, averaged over the seeds, and the drive must not limit-cycle:
the tool point's motion between 2 Hz and the control rate's Nyquist frequency (the band of the
oil-spring modes, where issue 27's 5 Hz cycle moved it by 14 mm RMS, above the 0.79 Hz swing)
in the episode's second half stays within 3x of the nominal rig's plus 0.1 mm. The default
run holds the two worst corners at the low end; the full sweep is ``expensive``.
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import pytest

from heave_gym.envs.randomization import FRICTION_ENVELOPE, envelope_corners, envelope_overrides
from heave_gym.envs.scenarios import load_scenario

SCENARIOS = {
    "A": "HeaveCrane-ScenarioA-v0",
    "C": "HeaveCrane-ScenarioC-v0",
    "SeaState": "HeaveCrane-SeaState-v0",
}
SEEDS = (1000, 1001)
BAND_HZ = 2.0  # Hz: the oscillation band starts here (above the 0.79 Hz swing)
CORNERS = envelope_corners()

ALL_HIGH = (
    "the stacked high end (F_C 200 N at F_S/F_C 2.5, v_s 20 mm/s, F_v 4000 N s/m, σ0 3e6 N/m, "
    "σ1 3000 N s/m, null leakage 0.3 L/min, hysteresis 0.5 %, threshold 0.2 %) measured 4.3x "
    "of nominal on A (0.79 deg), 2.1x on C (0.199 deg), 2.4x on SeaState (0.251 deg), seeds "
    "1000-1002: each end alone costs at most 1.73x, and together the seals' breakaway and the "
    "valve's dead band swallow the LQR's small commands, so the last swing decays on the hinge "
    "damping alone; no limit cycle (docs/model.md §10.4)"
)
"""Why the all-high corner misses the 2x bound (its strict xfail)."""


@functools.cache
def _run(scenario: str, corner: str) -> tuple[float, float]:
    """(mean primary metric, mean tool-point RMS in the oscillation band, m) of the analytic
    baseline over SEEDS on ``scenario`` at ``corner`` ("nominal" or a key of CORNERS)."""
    from heave_gym.evaluation.policies import builtin_factory
    from heave_gym.evaluation.rollout import rollout
    from heave_gym.metrics import episode_metrics
    from heave_gym.sb3 import make_vec_env

    values = {} if corner == "nominal" else CORNERS[corner]
    venv = make_vec_env(
        SCENARIOS[scenario], len(SEEDS), monitor=False, params=envelope_overrides(values)
    )
    try:
        episodes = rollout(builtin_factory("analytic")(venv), venv, list(SEEDS))
    finally:
        venv.close()
    primary = load_scenario(scenario).primary_metric
    metric = float(np.mean([getattr(episode_metrics(e), primary) for e in episodes]))
    band = []
    for episode in episodes:
        t = np.asarray(episode.time)
        point = np.asarray(episode.tool_point)[t > 0.5 * t[-1]]
        spectrum = np.fft.rfft(point - point.mean(axis=0), axis=0)
        freq = np.fft.rfftfreq(len(point), t[1] - t[0])
        power = np.abs(spectrum[freq >= BAND_HZ]) ** 2  # both axes: the distance's RMS
        band.append(float(np.sqrt(2.0 * power.sum()) / len(point)))
    return metric, float(np.mean(band))


def _check(scenario: str, corner: str) -> None:
    nominal, nominal_band = _run(scenario, "nominal")
    metric, band = _run(scenario, corner)
    assert band <= 3.0 * nominal_band + 1e-4, (
        f"{scenario} at {corner}: tool-point RMS {band * 1e3:.3g} mm above {BAND_HZ} Hz against "
        f"{nominal_band * 1e3:.3g} mm nominal: a limit cycle"
    )
    assert metric <= 2.0 * nominal, (
        f"{scenario} at {corner}: primary metric {metric:.4g} against {nominal:.4g} nominal"
    )


def test_envelope_brackets_every_nominal_value() -> None:
    """Each envelope end lies on its side of the nominal rig's value (of every cylinder), and
    every corner builds at the default physics rate (the split seal damping, docs/model.md §6)."""
    from heave_gym.params import CYLINDER_NAMES, load_rig, nominal_rig
    from heave_gym.sim.simulator import CraneBatch

    nominal = nominal_rig().model_dump()["cylinders"]
    for field, (low, high) in FRICTION_ENVELOPE.items():
        head, _, tail = field.partition(".")
        for name in CYLINDER_NAMES:
            value = nominal[name][head][tail] if tail else nominal[name][head]
            assert low < value < high, (field, name, low, value, high)
    for values in CORNERS.values():
        CraneBatch(load_rig(envelope_overrides(values)))


@pytest.mark.parametrize("corner", ["all-low", "friction-x0.25"])
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_worst_low_corners_keep_the_baseline(scenario: str, corner: str) -> None:
    _check(scenario, corner)


def _sweep() -> list[Any]:
    out = []
    for corner in CORNERS:
        for scenario in sorted(SCENARIOS):
            marks = [pytest.mark.expensive]
            if corner == "all-high":
                marks.append(pytest.mark.xfail(strict=True, reason=ALL_HIGH))
            out.append(pytest.param(scenario, corner, marks=marks, id=f"{scenario}-{corner}"))
    return out


@pytest.mark.parametrize(("scenario", "corner"), _sweep())
def test_every_corner_keeps_the_baseline(scenario: str, corner: str) -> None:
    _check(scenario, corner)


@pytest.mark.expensive
@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_the_stacked_high_end_does_not_limit_cycle(scenario: str) -> None:
    """The all-high corner misses the 2x bound (ALL_HIGH) but does not oscillate."""
    _, nominal_band = _run(scenario, "nominal")
    _, band = _run(scenario, "all-high")
    assert band <= 3.0 * nominal_band + 1e-4, (band, nominal_band)


def test_friction_splits_are_the_envelope_ends() -> None:
    """configs/splits.yaml's friction-low and friction-high set every cylinder to the
    envelope's all-low and all-high corner (one definition: the split data must follow
    FRICTION_ENVELOPE)."""
    from heave_gym.evaluation.splits import load_splits

    splits = load_splits()
    for name, corner in (("friction-low", "all-low"), ("friction-high", "all-high")):
        split = splits[name]
        ranges = split.env_kwargs("A")["randomize_ranges"]
        assert all(low == high for low, high in ranges.values()), name  # no draw: point ranges
        # the plant only (a split never changes the controllers' design rig)
        assert "params" not in split.env_kwargs("A"), name
        expected = {f"cylinders.*.{field}": value for field, value in CORNERS[corner].items()}
        assert split.plant == pytest.approx(expected, rel=1e-4), name
        assert set(envelope_overrides(CORNERS[corner])["cylinders"]["boom"])  # fields exist


def test_default_randomisation_lies_inside_the_envelope() -> None:
    """DEFAULT_RANDOMIZATION's friction and null ranges are kept (the shipped agents' training
    distribution and the ``randomized`` split, docs/model.md §14) and lie inside the envelope."""
    from heave_gym.envs.randomization import DEFAULT_RANDOMIZATION
    from heave_gym.params import nominal_rig

    nominal = nominal_rig().model_dump()["cylinders"]["boom"]
    checked = 0
    for key, spec in DEFAULT_RANDOMIZATION.items():
        if not key.startswith("cylinders.*."):
            continue
        fields = key.removeprefix("cylinders.*.").strip("{}").split(",")
        for field in fields:
            if field not in FRICTION_ENVELOPE:
                continue
            head, _, tail = field.partition(".")
            value = nominal[head][tail] if tail else nominal[head]
            if isinstance(spec, dict):
                low, high = (f * value for f in spec["relative"])
            else:
                low, high = spec
            lo, hi = FRICTION_ENVELOPE[field]
            assert lo <= low * (1 + 1e-12) and high <= hi * (1 + 1e-12), (field, low, high)
            checked += 1
    assert checked >= 7
