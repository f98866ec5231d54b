"""The task's layouts, each defined once: observation entries, reward terms, cost terms and the
true quantities of ``info``.

Every table below is the single definition of its layout. From it come

* the named column constants the compiled task (:mod:`heave_gym.envs._compiled`) indexes by
  (``OBS.q1``, ``R.tracking``, ``K.joint_stop``, ``T.tool_point``: namedtuples, which numba
  reads as compile-time constants);
* the keys of ``info["reward_terms"]``, ``info["cost_terms"]`` and the truth fields of
  ``info``, in table order;
* the fields and defaults of :class:`heave_gym.envs.config.RewardWeights`;
* the Markdown tables of the env's docstring (:func:`markdown`).

Adding a reward term is one :class:`RewardTerm` row in :data:`REWARD_TERMS` plus its formula
line ``terms[i, R.<name>] = …`` in :func:`heave_gym.envs._compiled.post_step`; a test fails if
a column of any table is left unwritten.

This module holds compiled code (:func:`scaled`) on purpose: the compiled task inlines these
tables' indices, and the package's cache check (``heave_gym._numba_cache``) hashes exactly the
modules that hold compiled code, so an edit here recompiles the task.
"""

from __future__ import annotations

import math
from collections import namedtuple
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from numba import njit

from heave_gym.params import RigParams, ServoParams

__all__ = [
    "COST_TERMS",
    "OBS",
    "OBSERVATION",
    "RESIDUAL_BASES",
    "RESIDUAL_OBSERVATION",
    "REWARD_TERMS",
    "TRUTH",
    "CostTerm",
    "K",
    "ObservationEntry",
    "R",
    "RewardTerm",
    "Scaling",
    "T",
    "TruthField",
    "markdown",
    "scaled",
]


@dataclass(frozen=True)
class Scaling:
    """How an observation entry is scaled: ``rule(rig, servo)`` gives (center, scale) in the
    entry's unit; ``text`` says it in the docstring's table."""

    rule: Callable[[RigParams, ServoParams], tuple[float, float]]
    text: str

    def __call__(self, rig: RigParams, servo: ServoParams) -> tuple[float, float]:
        return self.rule(rig, servo)


@dataclass(frozen=True)
class ObservationEntry:
    """One observation entry: obs = clip((value − center) / scale, ±bound).

    ``width`` > 1 gives the entries ``name_0 … name_{width-1}``; ``width=0`` means one entry
    per action dimension (the previous action, last in the layout).
    """

    name: str
    unit: str
    meaning: str
    scaling: Scaling
    width: int = 1


@dataclass(frozen=True)
class RewardTerm:
    """One reward term: its formula (text), default weight w and, if it has one, the scale s
    (in ``scale_unit``) its quantity is divided by."""

    name: str
    formula: str
    weight: float
    scale: float | None = None
    scale_unit: str = ""


@dataclass(frozen=True)
class CostTerm:
    """One cost term (0 or 1 per step): when it is 1."""

    name: str
    meaning: str


@dataclass(frozen=True)
class TruthField:
    """One true (noise-free) quantity in ``info``: ``width`` columns of the truth array."""

    name: str
    unit: str
    meaning: str
    width: int = 1


# --- scaling rules of the observation ------------------------------------------------------
def _fixed(center: float, scale: float, text: str = "") -> Scaling:
    return Scaling(lambda rig, servo: (center, scale), text or f"{center:g}, {scale:g}")


def _joint_range(j: int) -> Scaling:
    def rule(rig: RigParams, servo: ServoParams) -> tuple[float, float]:
        lo, hi = rig.joint_limits.as_list()[j]
        return 0.5 * (lo + hi), 0.5 * (hi - lo)

    return Scaling(rule, "centre and half-width of the joint range (rig.joint_limits)")


def _joint_rate(j: int) -> Scaling:
    return Scaling(
        lambda rig, servo: (0.0, servo.joint_velocity_limits[j]),
        "0 and the joint velocity limit (servo.joint_velocity_limits)",
    )


def _pressure_rule(rig: RigParams, servo: ServoParams) -> tuple[float, float]:
    ps, pt = rig.hydraulics.supply_pressure, rig.hydraulics.tank_pressure
    return 0.5 * (ps + pt), 0.5 * (ps - pt)


_PRESSURE = Scaling(_pressure_rule, "centre and half-width of [p_T, p_S] (rig.hydraulics)")
_HEAVE = Scaling(
    lambda rig, servo: (0.0, rig.platform.heave_limit),
    "0 and the stroke (rig.platform.heave_limit)",
)
_CYLINDERS = ("boom", "knuckle", "telescope")

OBSERVATION: tuple[ObservationEntry, ...] = (
    ObservationEntry("q1", "rad", "boom angle (encoder)", _joint_range(0)),
    ObservationEntry("q2", "rad", "knuckle angle (encoder)", _joint_range(1)),
    ObservationEntry("q3", "m", "telescope extension (potentiometer)", _joint_range(2)),
    ObservationEntry("q1_rate", "rad/s", "boom rate", _joint_rate(0)),
    ObservationEntry("q2_rate", "rad/s", "knuckle rate", _joint_rate(1)),
    ObservationEntry("q3_rate", "m/s", "telescope rate", _joint_rate(2)),
    ObservationEntry("q4", "rad", "payload angle (IMU)", _fixed(0.0, math.pi / 2, "0, π/2")),
    ObservationEntry("q4_rate", "rad/s", "payload rate (IMU)", _fixed(0.0, 5.0)),
    ObservationEntry("tool_point_x", "m", "tool point x, frame L, from the measured joints",
                     _fixed(1.0, 1.0)),
    ObservationEntry("tool_point_y", "m", "tool point y", _fixed(0.8, 1.0)),
    ObservationEntry("reference_x", "m", "reference x, frame L (global minus measured heave)",
                     _fixed(1.0, 1.0)),
    ObservationEntry("reference_y", "m", "reference y", _fixed(0.8, 1.0)),
    ObservationEntry("reference_rate_x", "m/s", "reference velocity x, frame L", _fixed(0.0, 0.5)),
    ObservationEntry("reference_rate_y", "m/s", "reference velocity y", _fixed(0.0, 0.5)),
    ObservationEntry("error_x", "m", "tracking error x, reference − tool point, frame L",
                     _fixed(0.0, 0.5)),
    ObservationEntry("error_y", "m", "tracking error y", _fixed(0.0, 0.5)),
    ObservationEntry("heave", "m", "platform heave (MRU)", _HEAVE),
    ObservationEntry("heave_rate", "m/s", "platform heave rate (MRU)", _fixed(0.0, 0.6)),
    *(
        ObservationEntry(f"pressure_{name}_{side}", "Pa",
                         f"chamber pressure p_{side.upper()}, {name}", _PRESSURE)
        for side in ("a", "b")
        for name in _CYLINDERS
    ),
    ObservationEntry("previous_action", "-", "the previous (clipped) action, one per dimension",
                     _fixed(0.0, 1.0), width=0),
)  # fmt: skip

POSE_OBSERVATION: tuple[ObservationEntry, ...] = (
    ObservationEntry("surge", "m", "platform surge (MRU)",
                     Scaling(lambda rig, servo: (0.0, rig.platform.surge_limit),
                             "0 and the stroke (rig.platform.surge_limit)")),
    ObservationEntry("surge_rate", "m/s", "platform surge rate (MRU)", _fixed(0.0, 0.6)),
    ObservationEntry("pitch", "rad", "platform pitch (MRU), positive raising the tool side",
                     Scaling(lambda rig, servo: (0.0, rig.platform.pitch_limit),
                             "0 and the limit (rig.platform.pitch_limit)")),
    ObservationEntry("pitch_rate", "rad/s", "platform pitch rate (MRU)", _fixed(0.0, 0.5)),
)  # fmt: skip
"""Appended after the previous action when the platform surges and pitches (a ``vessel``
scenario, docs/model.md §7.3); the heave-only scenarios keep the layout without them."""
N_POSE_OBSERVATION = len(POSE_OBSERVATION)

RESIDUAL_BASES = ("analytic", "lqr-kf")
"""The base controllers of the ``residual`` action mode (``EnvConfig.residual_base``): the
paper's law (:class:`heave_gym.control.control_laws.ToolPointLaw`) and the model-based reference
(:class:`heave_gym.control.lqr_kf_law.LQRKFLaw`)."""
_BASE_COMMAND = (
    ObservationEntry(
        "base_command_x",
        "m/s",
        "the base controller's tool-point velocity command x, frame L, for this "
        "observation, as its tool-point action gives it (within ±toolpoint_speed_limit); "
        "the residual is added to it",
        _fixed(0.0, 0.5),
    ),
    ObservationEntry("base_command_y", "m/s", "its command y", _fixed(0.0, 0.5)),
)
RESIDUAL_OBSERVATION: dict[str, tuple[ObservationEntry, ...]] = {
    "analytic": (
        *_BASE_COMMAND,
        ObservationEntry("base_q4", "rad",
                         "the base's low-passed payload angle (analytic.yaml's lqr.filter_hz)",
                         _fixed(0.0, math.pi / 2, "0, π/2 (as q4)")),
        ObservationEntry("base_q4_rate", "rad/s", "the base's low-passed payload rate",
                         _fixed(0.0, 5.0, "0, 5 (as q4_rate)")),
        ObservationEntry("base_lqr_velocity", "m/s",
                         "the base's LQR integral v, v̇ = i_ss − v/τ (lqr.washout_time)",
                         _fixed(0.0, 0.5)),
    ),
    "lqr-kf": (
        *_BASE_COMMAND,
        ObservationEntry("base_q4", "rad",
                         "the base's Kalman estimate of the payload angle (a priori, next "
                         "period)", _fixed(0.0, math.pi / 2, "0, π/2 (as q4)")),
        ObservationEntry("base_q4_rate", "rad/s", "its estimate of the payload rate",
                         _fixed(0.0, 5.0, "0, 5 (as q4_rate)")),
        ObservationEntry("base_imu_bias", "rad", "its estimate of the IMU angle bias",
                         _fixed(0.0, 0.01)),
        ObservationEntry("base_velocity", "m/s", "the base's integrated x command ∫ a dt",
                         _fixed(0.0, 0.5)),
    ),
}  # fmt: skip
"""Appended last in the ``residual`` action mode, per base controller: the base's command and
its internal state after it computed that command from this observation, so that the critic
sees what the residual corrects and the state the base carries between steps (its filter and
its integrator), which the measured values alone do not determine (docs/training.md,
"Residual RL"). The residual policy takes the base's action as input as in Silver et al. 2018
(*Residual Policy Learning*)."""

REWARD_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("alive", "+w per step (an early end forfeits the rest)", 1.0),
    RewardTerm("tracking", "−w (e/s)², e the global tool-point error", 1.0, 0.1, "m"),
    # w = 2 (was 0.5): SeaState's primary metric is the payload angle, and at 0.5 the return
    # ranked analytic-nocomp above analytic there (the LQR's damping costs a few mm of
    # tracking); at 2 the return follows the angle (docs/protocol.md §3, tests/test_reward.py)
    RewardTerm("pendulum_angle", "−w (q4/s)², the true payload angle", 2.0, 0.5, "rad"),
    RewardTerm("pendulum_rate", "−w (q̇4/s)², the true payload rate", 0.1, 2.0, "rad/s"),
    # issue 28: B's, C's, SeaState's and Vessel's primary metric is the RMS payload error, which
    # the tool-point and angle terms see only in part (on B the 0.5 Hz payload filter leaves
    # less of it than tracking.kp x2 at the same return to 0.01 %); s = 0.1 m as the tracking
    # term's, w = 0.5: at 1 a payload released at 15° (C) started below the floor, where the
    # reward has no gradient (docs/protocol.md §3)
    RewardTerm(
        "payload",
        "−w (e_p/s)², e_p the payload's distance from its rest below the reference "
        "(the metrics' payload error)",
        0.5,
        0.1,
        "m",
    ),
    RewardTerm("action", "−w ‖a‖²/n, a the clipped action of dimension n", 0.01),
    RewardTerm("action_rate", "−w ‖a − a_prev‖²/n", 0.05),
    # issue 28: a bonus for a still payload from the scenario's residual_from on, only where
    # the primary metric is that residual swing (A): the swing after 5 s, which a reward summed
    # over the whole episode cannot see (docs/protocol.md §3). ≥ 0, so it never pays to end.
    # s = 0.015 rad and w = 30 (were 0.01 and 20): on the round-3 plant a 0.5 Hz payload
    # filter (1.4° left) earned less than tracking.kp x2 (3.1°) at 0.01 rad; 0.015-0.02 rad
    # with w 20-40 ranks the family on seeds 1000-1004 and 1005-1009 (docs/protocol.md §3)
    RewardTerm(
        "stillness",
        "+w exp(−(q4/s)²) from the scenario's residual_from on, where its "
        "primary metric is a residual swing (else 0)",
        30.0,
        0.015,
        "rad",
    ),
    # Last: it reads the terms above but the stillness bonus. With w = 1 a step's reward is
    # max(0, their sum) plus the bonus, so no step is worth less than the end of the episode and
    # driving into termination never pays.
    RewardTerm("floor", "+w max(0, −(sum of the terms above but stillness))", 1.0),
)

COST_TERMS: tuple[CostTerm, ...] = (
    CostTerm("joint_stop", "a joint is in contact with its end stop"),
    CostTerm("pressure_relief", "a chamber is at the relief pressure"),
    CostTerm("valve_saturation", "a spool is fully open"),
    CostTerm("pendulum_angle", "q4 beyond ±cost_pendulum_angle (30° by default)"),
)

TRUTH: tuple[TruthField, ...] = (
    TruthField("time", "s", "time since the episode start"),
    TruthField("tool_point", "m", "tool point, global frame", 2),
    TruthField("tool_point_ref", "m", "reference, global frame", 2),
    TruthField("tool_point_error", "m", "distance of the two (global)"),
    TruthField(
        "pendulum_angle",
        "rad",
        "payload angle from the true downward vertical, q4 + θ (q4 in pure heave)",
    ),
    TruthField("pendulum_rate", "rad/s", "its rate q̇4 + θ̇"),
    TruthField("platform_heave", "m", "platform heave z"),
    TruthField("platform_surge", "m", "platform surge x (0 in heave-only scenarios)"),
    TruthField("platform_pitch", "rad", "platform pitch θ (0 in heave-only scenarios)"),
    TruthField("q", "rad, rad, m, rad", "joints q1, q2, q3 and the payload angle q4", 4),
    TruthField("qd", "rad/s, rad/s, m/s, rad/s", "their rates", 4),
    TruthField("pressures", "Pa", "chamber pressures p_A (boom, knuckle, telescope), then p_B", 6),
    TruthField("valve", "-", "spool positions in [-1, 1]", 3),
)


def _index(kind: str, names: Sequence[str], starts: Sequence[int]) -> Any:
    return namedtuple(kind, names)(*starts)  # type: ignore[misc]


def _starts(widths: Sequence[int]) -> list[int]:
    out, k = [], 0
    for width in widths:
        out.append(k)
        k += width
    return out


N_FIXED_OBSERVATION = sum(e.width for e in OBSERVATION if e.width > 0)
"""Observation entries before the previous action (which has one entry per action dimension)."""
OBS = _index("OBS", [e.name for e in OBSERVATION], _starts([max(e.width, 1) for e in OBSERVATION]))
"""First observation column of each entry (``OBS.previous_action`` is the first of its n)."""
R = _index("R", [t.name for t in REWARD_TERMS], range(len(REWARD_TERMS)))
"""Column of each reward term in the terms array and in the weight and scale vectors."""
K = _index("K", [t.name for t in COST_TERMS], range(len(COST_TERMS)))
"""Column of each cost term."""
T = _index("T", [f.name for f in TRUTH], _starts([f.width for f in TRUTH]))
"""First column of each truth field."""
N_TRUTH = sum(f.width for f in TRUTH)
N_REWARD_TERMS = len(REWARD_TERMS)
N_COST_TERMS = len(COST_TERMS)


def observation_rows(
    rig: RigParams,
    servo: ServoParams,
    action_dim: int,
    platform_pose: bool = False,
    residual_base: str | None = None,
) -> list[tuple[str, str, float, float]]:
    """(name, unit, center, scale) of every observation column of a configuration; with
    ``platform_pose`` the measured surge and pitch (:data:`POSE_OBSERVATION`), then with
    ``residual_base`` (the residual mode) that base's entries (:data:`RESIDUAL_OBSERVATION`),
    at the end."""
    rows = []
    entries = OBSERVATION + (POSE_OBSERVATION if platform_pose else ())
    if residual_base is not None:
        entries += RESIDUAL_OBSERVATION[residual_base]
    for entry in entries:
        center, scale = entry.scaling(rig, servo)
        width = action_dim if entry.width == 0 else entry.width
        if width == 1 and entry.width == 1:
            rows.append((entry.name, entry.unit, center, scale))
        else:
            rows += [(f"{entry.name}_{k}", entry.unit, center, scale) for k in range(width)]
    return rows


@njit(cache=True)
def scaled(value: float, center: float, scale: float, bound: float) -> float:
    """An observation entry: (value − center) / scale, clipped to ±bound."""
    return min(max((value - center) / scale, -bound), bound)


def markdown(table: str) -> str:
    """The Markdown table of ``"observation"``, ``"residual"`` (the residual mode's appended
    entries), ``"reward"``, ``"cost"`` or ``"truth"`` (the env docstring's tables)."""
    if table == "observation":
        lines = [
            "| Num | Observation | Unit | Meaning | Scaling (center, scale) |",
            "|---|---|---|---|---|",
        ]
        for entry in OBSERVATION:
            start = getattr(OBS, entry.name)
            num = f"{start}–" if entry.width == 0 else str(start)
            lines.append(
                f"| {num} | {entry.name} | {entry.unit} | {entry.meaning} | {entry.scaling.text} |"
            )
    elif table == "residual":
        lines = [
            "| Base (residual_base) | Observation | Unit | Meaning | Scaling (center, scale) |",
            "|---|---|---|---|---|",
        ]
        for base, entries in RESIDUAL_OBSERVATION.items():
            lines += [
                f"| {base} | {e.name} | {e.unit} | {e.meaning} | {e.scaling.text} |"
                for e in entries
            ]
    elif table == "reward":
        lines = ["| Term | Formula | Default weight w | Scale s |", "|---|---|---|---|"]
        for term in REWARD_TERMS:
            scale = "" if term.scale is None else f"{term.scale:g} {term.scale_unit}"
            lines.append(f"| {term.name} | {term.formula} | {term.weight:g} | {scale} |")
    elif table == "cost":
        lines = ["| Term | 1 when |", "|---|---|"]
        lines += [f"| {term.name} | {term.meaning} |" for term in COST_TERMS]
    elif table == "truth":
        lines = ["| Key | Width | Unit | Meaning |", "|---|---|---|---|"]
        lines += [f"| {f.name} | {f.width} | {f.unit} | {f.meaning} |" for f in TRUTH]
    else:
        raise ValueError(
            f"table = {table!r}: expected 'observation', 'residual', 'reward', 'cost' or 'truth'"
        )
    return "\n".join(lines)
