"""Tests of the validated rig and servo parameters (heave_gym.params).

Every rejection is checked through the message: it must name the dotted field path and the bad
value (docs/architecture.md §9: "errors name the bad value").
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml

from heave_gym.model.kinematics import (
    check_workspace,
    forward,
    inverse_kinematics_with_margin,
)
from heave_gym.params import (
    RigParams,
    ServoParams,
    load_rig,
    load_servo,
    nominal_rig,
)


def rejects(overrides: dict[str, Any], *fragments: str) -> str:
    """Assert ``load_rig(overrides)`` raises ValueError containing every fragment; return it."""
    with pytest.raises(ValueError, match=re.escape(fragments[0])) as info:
        load_rig(overrides)
    message = str(info.value)
    for fragment in fragments[1:]:
        assert fragment in message, f"{fragment!r} missing from {message!r}"
    return message


# --- loading and immutability ----------------------------------------------------------------


def test_load_rig_returns_the_nominal_values() -> None:
    rig = load_rig()
    assert isinstance(rig, RigParams)
    assert rig.link_lengths == (0.9, 0.5)
    assert rig.hydraulics.supply_pressure == pytest.approx(7.0e6)  # issue-11 sizing
    # derived geometry in SI units: boom bore 25 mm, rod 16 mm
    boom = rig.cylinders.boom
    assert boom.area_a == pytest.approx(math.pi * 0.025**2 / 4.0)
    assert boom.area_b == pytest.approx(math.pi * (0.025**2 - 0.016**2) / 4.0)
    assert nominal_rig() is nominal_rig()


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("gravity",), 1.0),
        (("links", "boom", "mass"), 1.0),
        (("cylinders", "telescope", "stroke"), 1.0),
        (("hydraulics", "supply_pressure"), 1.0),
        (("joint_limits", "q1"), (0.0, 1.0)),
    ],
)
def test_rig_is_frozen(path: tuple[str, ...], value: object) -> None:
    """Assigning to any field, at any depth, raises (pydantic frozen models)."""
    obj: Any = load_rig()
    for name in path[:-1]:
        obj = getattr(obj, name)
    before = getattr(obj, path[-1])
    with pytest.raises((ValueError, TypeError, AttributeError)):
        setattr(obj, path[-1], value)
    assert getattr(obj, path[-1]) == before


def test_overrides_as_nested_dict_merge() -> None:
    rig = load_rig({"pendulum": {"mass": 3.0}, "links": {"boom": {"inertia": 0.7}}})
    nominal = load_rig()
    assert rig.pendulum.mass == 3.0
    assert rig.links.boom.inertia == 0.7
    # untouched siblings keep their nominal values
    assert rig.pendulum.length == nominal.pendulum.length
    assert rig.links.boom.mass == nominal.links.boom.mass
    assert rig.cylinders == nominal.cylinders


def test_overrides_as_yaml_file_merge(tmp_path: Path) -> None:
    path = tmp_path / "heavy.yaml"
    path.write_text(
        yaml.safe_dump({"pendulum": {"mass": 2.5}, "hydraulics": {"bulk_modulus": 1.2e9}}),
        encoding="utf-8",
    )
    for overrides in (path, str(path)):
        rig = load_rig(overrides)
        assert rig.pendulum.mass == 2.5
        assert rig.hydraulics.bulk_modulus == 1.2e9
        assert rig.hydraulics.supply_pressure == load_rig().hydraulics.supply_pressure


def test_bad_override_sources(tmp_path: Path) -> None:
    missing = tmp_path / "missing.yaml"
    with pytest.raises(ValueError, match=re.escape("missing.yaml")):
        load_rig(missing)
    listing = tmp_path / "list.yaml"
    listing.write_text("- 1\n- 2\n", encoding="utf-8")
    with pytest.raises(ValueError, match="expected a YAML mapping"):
        load_rig(listing)
    with pytest.raises(ValueError, match="overrides = 3"):
        load_rig(3)  # type: ignore[arg-type]
    broken = tmp_path / "broken.yaml"
    broken.write_text("pendulum:\n  mass: [2.5\n", encoding="utf-8")  # an unclosed list
    with pytest.raises(ValueError, match=r"broken\.yaml' is not valid YAML: .*\(line 3, column 1;"):
        load_rig(broken)


def test_a_vessel_file_that_is_not_yaml_is_a_clear_error(tmp_path: Path) -> None:
    from heave_gym.model.platform import load_vessel

    broken = tmp_path / "ship.yaml"
    broken.write_text("heave: {a: 1\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"ship\.yaml.*not valid YAML"):
        load_vessel(str(broken))
    with pytest.raises(ValueError, match=r"absent\.yaml.*expected an existing YAML file"):
        load_vessel(str(tmp_path / "absent.yaml"))


# --- rejections ------------------------------------------------------------------------------


def test_unknown_key_top_level() -> None:
    rejects({"gravty": 9.81}, "gravty: unknown key", "gravity")


def test_unknown_key_nested() -> None:
    rejects({"links": {"boom": {"mas": 9.0}}}, "links.boom.mas: unknown key", "mass")
    rejects({"cylinders": {"boom": {"stroke_length": 0.2}}}, "cylinders.boom.stroke_length")


def test_mapping_expected_for_a_section() -> None:
    rejects({"links": {"boom": 3.0}}, "links.boom = 3.0", "expected a mapping")


@pytest.mark.parametrize(
    ("section", "value"),
    [
        ("links.boom.mass", -1.0),
        ("links.knuckle.mass", 0.0),
        ("links.telescope.mass", -3.0),
        ("pendulum.mass", 0.0),
        ("links.boom.length", 0.0),
        ("links.knuckle.length", -0.5),
        ("links.telescope.length", 0.0),
        ("pendulum.length", -0.3),
        ("cylinders.boom.bore", -0.04),
        ("cylinders.knuckle.bore", 0.0),
        ("cylinders.boom.rod", 0.0),
        ("cylinders.telescope.rod", -0.016),
        ("cylinders.boom.stroke", 0.0),
        ("hydraulics.supply_pressure", 0.0),
        ("hydraulics.supply_pressure", -1.0e7),
        ("hydraulics.relief_pressure", -5.0),
        ("hydraulics.tank_pressure", -1.0),
        ("hydraulics.bulk_modulus", 0.0),
        ("cylinders.knuckle.valve_nominal_flow", -1.0e-5),
        ("cylinders.boom.valve_nominal_pressure_drop", 0.0),
        ("gravity", 0.0),
    ],
)
def test_non_positive_values_rejected(section: str, value: float) -> None:
    *parents, leaf = section.split(".")
    overrides: dict[str, Any] = {leaf: value}
    for name in reversed(parents):
        overrides = {name: overrides}
    message = rejects(overrides, f"{section} = {value!r}", "expected greater than")
    assert "0" in message.split(f"{section} = {value!r}")[1]


def test_rod_thicker_than_bore_rejected() -> None:
    # names the cylinder, the rod and the bore it must fit
    rejects({"cylinders": {"boom": {"rod": 0.05}}}, "cylinders.boom", "rod = 0.05", "0.025")


@pytest.mark.parametrize(
    ("joint", "limits"),
    [("q1", [1.0, 0.5]), ("q2", [1.0, 1.0]), ("q3", [0.5, 0.0])],
)
def test_joint_limits_lower_not_below_upper(joint: str, limits: list[float]) -> None:
    rejects(
        {"joint_limits": {joint: limits}},
        f"joint_limits.{joint} = [{limits[0]}, {limits[1]}]",
        "expected lower < upper",
    )


@pytest.mark.parametrize(
    ("cylinder", "field", "value"),
    [
        ("boom", "stroke", 0.1),  # too short for 0..90 deg
        ("knuckle", "stroke", 0.15),
        ("telescope", "stroke", 0.4),  # 0.4 m cannot cover q3 in [0, 0.5]
        ("boom", "closed_length", 0.25),  # longer than l(q1 = 0)
    ],
)
def test_stroke_must_cover_joint_range(cylinder: str, field: str, value: float) -> None:
    message = rejects(
        {"cylinders": {cylinder: {field: value}}},
        f"cylinders.{cylinder}.stroke = ",
        "joint range",
    )
    assert str(value) in message


def test_pin_angle_must_keep_moment_arm_sign() -> None:
    rejects(
        {"cylinders": {"boom": {"angle_offset": 2.0}}},
        "cylinders.boom.angle_offset = 2.0",
        "(0, pi)",
    )


@pytest.mark.parametrize(
    ("overrides", "unreachable"),
    [
        ({"links": {"boom": {"length": 0.5}}}, "[1.0, 1.0]"),  # shrunk boom: out of reach
        ({"links": {"knuckle": {"length": 0.2}}}, "[1.4, 0.7]"),
        ({"joint_limits": {"q1": [0.0, 0.5]}}, "[1.0, 1.0]"),  # boom cannot rise far enough
    ],
)
def test_workspace_must_hold_targets_with_margin(
    overrides: dict[str, Any], unreachable: str
) -> None:
    """The message names the field, the first target missed and the required margin."""
    with pytest.raises(ValueError, match=re.escape("workspace.targets")) as info:
        check_workspace(load_rig(overrides))
    assert f"cannot reach {unreachable} m" in str(info.value)
    assert "20% margin" in str(info.value)


def test_supply_not_above_tank_rejected() -> None:
    rejects(
        {"hydraulics": {"supply_pressure": 2.0e5}},
        "hydraulics.supply_pressure = 200000.0",
        "hydraulics.tank_pressure = 200000.0",
    )
    rejects(
        {"hydraulics": {"tank_pressure": 2.0e7, "relief_pressure": 3.0e7}},
        "hydraulics.supply_pressure = 7000000.0",
        "expected a value above hydraulics.tank_pressure = 20000000.0",
    )


def test_relief_below_supply_rejected() -> None:
    rejects(
        {"hydraulics": {"relief_pressure": 6.0e6}},
        "hydraulics.relief_pressure = 6000000.0",
        "hydraulics.supply_pressure",
    )


def test_wrong_type_rejected() -> None:
    rejects({"pendulum": {"mass": "heavy"}}, "pendulum.mass = 'heavy'", "expected")


@pytest.mark.parametrize(
    "overrides",
    [{"links": {"boom": {"mass": math.inf}}}, {"hydraulics": {"bulk_modulus": math.inf}}],
)
def test_infinite_values_rejected(overrides: dict[str, Any]) -> None:
    with pytest.raises(ValueError, match="inf"):
        load_rig(overrides)


# --- workspace margin of the nominal rig -----------------------------------------------------


def test_nominal_workspace_targets_reachable_with_margin() -> None:
    """Each target has an IK solution that really reaches it (forward kinematics, eq. 2–3) and
    keeps ≥ 20 % of every joint range free at both ends."""
    rig = load_rig()
    L1, L2 = rig.link_lengths
    margin = rig.workspace.margin
    assert margin >= 0.2
    assert len(rig.workspace.targets) >= 2
    for target in rig.workspace.targets:
        joints = inverse_kinematics_with_margin(rig, target)
        assert joints is not None, f"{target} unreachable with margin"
        x, y = forward(*joints, L1, L2)
        assert x == pytest.approx(target[0], abs=1e-9)
        assert y == pytest.approx(target[1], abs=1e-9)
        for q, (lo, hi) in zip(joints, rig.joint_limits.as_list(), strict=True):
            free = margin * (hi - lo)
            assert lo + free - 1e-12 <= q <= hi - free + 1e-12


def test_paper_targets_are_in_the_workspace_list() -> None:
    targets = {tuple(t) for t in load_rig().workspace.targets}
    assert {(1.0, 1.0), (1.4, 0.7)} <= targets


def test_inverse_kinematics_returns_none_out_of_reach() -> None:
    assert inverse_kinematics_with_margin(load_rig(), (3.0, 0.0)) is None


# --- servo parameters ------------------------------------------------------------------------


def test_load_servo() -> None:
    servo = load_servo()
    assert isinstance(servo, ServoParams)
    assert len(servo.joint_velocity_limits) == 3
    assert all(v > 0 for v in servo.joint_velocity_limits)
    tuned = load_servo({"nullspace_gain": 0.25, "pid": {"kp": [1.0, 2.0, 3.0]}})
    assert tuned.nullspace_gain == 0.25
    assert tuned.pid.kp == (1.0, 2.0, 3.0)
    assert tuned.pid.ki == servo.pid.ki
    with pytest.raises((ValueError, TypeError, AttributeError)):
        servo.nullspace_gain = 1.0  # type: ignore[misc]


def test_load_servo_from_yaml(tmp_path: Path) -> None:
    path = tmp_path / "servo.yaml"
    path.write_text("min_pressure_drop: 5.0e5\n", encoding="utf-8")
    assert load_servo(path).min_pressure_drop == 5.0e5


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        ({"pid": {"kp": [-1.0, 6.0, 4.0]}}, "pid.kp.0 = -1.0"),
        ({"pid": {"ki": [1.0, -2.0, 1.0]}}, "pid.ki.1 = -2.0"),
        ({"nullspace_gain": -0.5}, "nullspace_gain = -0.5"),
    ],
)
def test_load_servo_rejects_negative_gain(overrides: dict[str, Any], fragment: str) -> None:
    with pytest.raises(ValueError, match=re.escape(fragment)) as info:
        load_servo(overrides)
    assert "servo" in str(info.value)
    assert "expected greater than or equal to 0" in str(info.value)


def test_load_servo_rejects_unknown_key() -> None:
    with pytest.raises(ValueError, match=re.escape("pid.kq: unknown key")):
        load_servo({"pid": {"kq": [1.0, 1.0, 1.0]}})
