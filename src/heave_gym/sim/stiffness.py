"""Linear stability of the fixed-step RK4 integration: the rig's fastest modes against the step.

The kernel (:mod:`heave_gym.sim.kernel`) integrates with classical RK4 at a fixed step h. A
mode with eigenvalue λ of the linearised rates ẋ = f(x) is integrated stably only while h λ
lies inside RK4's stability region |R(hλ)| ≤ 1, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24. Along the
negative real axis the region ends at h|λ| ≈ 2.785 (:data:`RK4_REAL_LIMIT`), along the
imaginary axis at 2√2 ≈ 2.83 (:data:`RK4_IMAGINARY_LIMIT`), and nowhere in the left half-plane
before 2.61 (:data:`RK4_SAFE_RADIUS`).

:func:`jacobian` linearises :func:`heave_gym.sim.kernel.rates` by central differences,
:func:`fastest_modes` rates every eigenvalue against the limit along its own ray, and
:func:`diagnose` names an offending mode by the rig parameters it is most sensitive to (its
logarithmic sensitivity d ln|λ| / d ln θ to each parameter θ): an oil spring, a friction, an
end stop, the kinematic tier's velocity lag, and which of them to change (the spools are
advanced exactly, not by RK4, and are not rated). Which states to screen, and when, is decided by
:func:`heave_gym.sim.simulator.screen_rig`, which :class:`~heave_gym.sim.simulator.CraneBatch`
calls on construction and at every reset.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from heave_gym.model.layout import (
    C_FC,
    C_FV,
    C_V0A,
    C_V0B,
    L_FS,
    L_SIGMA0,
    L_SIGMA1,
    L_VS,
    N_INTEGRATED,
    N_STATE,
    P_BC,
    P_BETA,
    P_ES_C,
    P_ES_CP,
    P_ES_K,
    P_ES_KP,
    P_FRIC_V,
    P_I1,
    P_I2,
    P_I3,
    P_JC,
    P_KIN_LAG,
    P_M1,
    P_M2,
    P_M3,
    P_MC,
    P_WV,
    S_U,
    S_UD,
    cylinder_index,
    lugre_index,
    pack_params,
)
from heave_gym.params import nominal_rig
from heave_gym.sim import kernel

__all__ = [
    "RK4_COLUMNS",
    "RK4_IMAGINARY_LIMIT",
    "RK4_REAL_LIMIT",
    "RK4_SAFE_RADIUS",
    "Mode",
    "StiffnessError",
    "diagnose",
    "fastest_modes",
    "jacobian",
    "rk4_jacobian",
    "rk4_limit",
    "sensitivities",
]

RK4_REAL_LIMIT = 2.785  # h|λ| where RK4's stability region ends on the negative real axis
RK4_IMAGINARY_LIMIT = 2.0 * math.sqrt(2.0)  # ... and on the imaginary axis
RK4_SAFE_RADIUS = 2.61  # every left-half-plane ray stays stable up to this h|λ| (min ≈ 2.616)
CYLINDER_NAMES = ("boom", "knuckle", "telescope")
_SENSITIVITY_STEP = 1.01  # parameters are scaled by 1 % to measure the sensitivities


RK4_COLUMNS = np.array([c for c in range(N_INTEGRATED) if not S_U <= c < S_UD + 3])
"""The state columns whose modes the kernel's RK4 integrates: the integrated ones but the
spools' positions and rates (which it advances by their exact transition) and the valve
memories (which change between sub-steps)."""


class StiffnessError(ValueError):
    """A rig has a mode the fixed-step RK4 integration cannot carry at its physics rate."""


def _rk4_gain(z: complex) -> float:
    """|R(z)| of classical RK4, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24."""
    return abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))))


def rk4_limit(eigenvalue: complex) -> float:
    """The largest h|λ| for which RK4 is stable along the ray of ``eigenvalue`` (−).

    Right-half-plane rays (growing modes, which no step size makes decay) are given the
    imaginary-axis limit, so that only fast modes are judged by it.
    """
    if eigenvalue.real >= 0.0 or eigenvalue == 0:
        return RK4_IMAGINARY_LIMIT
    direction = eigenvalue / abs(eigenvalue)
    lo, hi = RK4_SAFE_RADIUS, 3.0  # the boundary lies in [2.616, 2.96] on every ray
    for _ in range(24):  # to 2e-8
        mid = 0.5 * (lo + hi)
        if _rk4_gain(mid * direction) <= 1.0:
            lo = mid
        else:
            hi = mid
    return lo


def jacobian(p: np.ndarray, x: np.ndarray, tier: int, dt: float | None = None) -> np.ndarray:
    """∂ẋ/∂x (N_STATE, N_STATE) of :func:`heave_gym.sim.kernel.rates` at state ``x``, valves
    commanded shut, no heave acceleration, by central differences (steps 10⁻⁷ relative).

    With the physics step ``dt`` (s) the rates are those the kernel's RK4 integrates at that
    step: without the part of the telescope's seal damping it advances exactly
    (:func:`heave_gym.sim.kernel.split_seal_damping`); None: the whole model."""
    split = 0.0
    if dt is not None and tier == kernel.TIER_HYDRAULIC:
        split = float(kernel.split_seal_damping(np.asarray(p, dtype=np.float64), float(dt)))
    jac = np.empty((N_STATE, N_STATE))
    plus = np.array(x, dtype=np.float64)
    minus = plus.copy()
    f_plus = np.empty(N_STATE)
    f_minus = np.empty(N_STATE)
    cmd = np.zeros(3)
    for i in range(N_STATE):
        step = 1e-7 * max(1.0, abs(x[i]))
        plus[i] = x[i] + step
        minus[i] = x[i] - step
        kernel.rates(p, plus, cmd, 0.0, tier, f_plus, 0.0, 0.0, 0.0, 0.0, split)
        kernel.rates(p, minus, cmd, 0.0, tier, f_minus, 0.0, 0.0, 0.0, 0.0, split)
        jac[:, i] = (f_plus - f_minus) / (2.0 * step)
        plus[i] = minus[i] = x[i]
    return jac


def rk4_jacobian(p: np.ndarray, x: np.ndarray, tier: int, dt: float | None = None) -> np.ndarray:
    """:func:`jacobian` on :data:`RK4_COLUMNS`. The spools' rates depend on nothing but the
    held command, so the full Jacobian is block-triangular and these rows and columns carry
    exactly the other modes."""
    return jacobian(p, x, tier, dt)[np.ix_(RK4_COLUMNS, RK4_COLUMNS)]


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of the linearised rig, rated against the integrator.

    ``eigenvalue`` λ (1/s); ``h_lambda`` = h|λ| (−) for the step h (s); ``state`` the name
    of the state it was linearised at.
    """

    eigenvalue: complex
    h_lambda: float
    state: str

    @cached_property
    def limit(self) -> float:
        """The RK4 limit of h|λ| along λ's ray (−), :func:`rk4_limit`."""
        return rk4_limit(self.eigenvalue)

    @property
    def frequency_hz(self) -> float:
        """|λ|/2π (Hz): the undamped natural frequency of a complex pair, the corner
        frequency of a real mode."""
        return abs(self.eigenvalue) / (2.0 * math.pi)

    @property
    def unstable(self) -> bool:
        """True if the integration amplifies this mode (h|λ| beyond the limit)."""
        # below the safe radius no left-half-plane ray is unstable: no search needed
        return self.h_lambda >= RK4_SAFE_RADIUS and self.h_lambda > self.limit

    def describe(self) -> str:
        """λ, its frequency and h|λ| against the limit, in one phrase."""
        lam = self.eigenvalue
        real = abs(lam.imag) < 1e-6 * abs(lam)
        value = f"{lam.real:.4g}" if real else f"{lam.real:.4g} {lam.imag:+.4g}j"
        return (
            f"λ = {value} 1/s ({'real, ' if real else ''}{self.frequency_hz:.4g} Hz) {self.state}: "
            f"h·|λ| = {self.h_lambda:.3g} against the RK4 limit {self.limit:.3f} on its ray"
        )


def fastest_modes(
    p: np.ndarray,
    x: np.ndarray,
    tier: int,
    dt: float,
    state: str = "",
) -> list[Mode]:
    """Every mode of the rig linearised at ``x`` (named ``state``) that RK4 integrates,
    fastest first, rated for the step ``dt`` (s). One eigenvalue of each complex-conjugate
    pair is kept.

    The spools are left out (:func:`rk4_jacobian`): the kernel advances them by their exact
    transition (docs/model.md §6), not by RK4, and so is the part of the telescope's seal
    damping that :func:`heave_gym.sim.kernel.split_seal_damping` splits off at this step."""
    eig = np.linalg.eigvals(rk4_jacobian(p, x, tier, dt))
    if not np.all(np.isfinite(eig)):
        raise FloatingPointError(f"the rates are not finite near the state {state or x}")
    eig = eig[eig.imag >= 0.0]
    eig = eig[np.argsort(-np.abs(eig))]
    return [Mode(complex(lam), float(dt * abs(lam)), state) for lam in eig]


def _sensitivity_table() -> list[tuple[int, str, str]]:
    """Parameters a mode's speed is measured against: (index in the packed vector, config
    field, the mechanism it stands for or "" for an inertia)."""
    table = [
        (P_BETA, "hydraulics.bulk_modulus", "oil spring"),
        (P_FRIC_V, "friction.coulomb_velocity", "Coulomb friction"),
        (P_WV, "valve.natural_frequency", "valve spool"),
        (P_ES_K, "end_stops.revolute_stiffness", "end stop of a revolute joint"),
        (P_ES_C, "end_stops.revolute_damping", "end stop of a revolute joint"),
        (P_ES_KP, "end_stops.prismatic_stiffness", "end stop of the telescope joint"),
        (P_ES_CP, "end_stops.prismatic_damping", "end stop of the telescope joint"),
        (P_KIN_LAG, "kinematic.velocity_lag", "velocity lag of the kinematic tier"),
        (P_BC, "pendulum.damping", "payload hinge damping"),
    ]
    for j, name in enumerate(CYLINDER_NAMES):
        # the seal friction: its viscous and Coulomb parts and the LuGre bristles (a bristle
        # spring σ0 on the piston mass, damped by σ1, is the stick mode)
        friction = f"bristle/friction of the {name} cylinder"
        spring = f"oil spring of the {name} cylinder"
        table += [
            (cylinder_index(j, C_FV), f"cylinders.{name}.viscous_friction", friction),
            (cylinder_index(j, C_FC), f"cylinders.{name}.coulomb_friction", friction),
            (lugre_index(j, L_FS), f"cylinders.{name}.breakaway_ratio", friction),
            (lugre_index(j, L_VS), f"cylinders.{name}.stribeck_velocity", friction),
            (lugre_index(j, L_SIGMA0), f"cylinders.{name}.bristle_stiffness", friction),
            (lugre_index(j, L_SIGMA1), f"cylinders.{name}.bristle_damping", friction),
            (cylinder_index(j, C_V0A), f"cylinders.{name}.dead_volume_a", spring),
            (cylinder_index(j, C_V0B), f"cylinders.{name}.dead_volume_b", spring),
        ]
    # inertias: they say what to change, not which mechanism the mode is
    for index, field in (
        (P_M1, "links.boom.mass"), (P_I1, "links.boom.inertia"),
        (P_M2, "links.knuckle.mass"), (P_I2, "links.knuckle.inertia"),
        (P_M3, "links.telescope.mass"), (P_I3, "links.telescope.inertia"),
        (P_MC, "pendulum.mass"), (P_JC, "pendulum.inertia"),
    ):  # fmt: skip
        table.append((index, field, ""))
    return table


SENSITIVITY_TABLE = _sensitivity_table()


def sensitivities(
    p: np.ndarray, x: np.ndarray, tier: int, eigenvalue: complex, dt: float | None = None
) -> list[tuple[str, str, float]]:
    """(config field, mechanism, d ln|λ| / d ln θ) of the mode ``eigenvalue`` for every
    parameter θ of :data:`SENSITIVITY_TABLE` that is non-zero, largest magnitude first.

    Each parameter is scaled by 1 % and the perturbed eigenvalue nearest to λ is followed;
    ``dt`` as for :func:`jacobian`.
    """
    out = []
    for index, field, mechanism in SENSITIVITY_TABLE:
        if p[index] == 0.0:
            continue
        perturbed = p.copy()
        perturbed[index] *= _SENSITIVITY_STEP
        eig = np.linalg.eigvals(rk4_jacobian(perturbed, x, tier, dt))
        nearest = eig[np.argmin(np.abs(eig - eigenvalue))]
        value = math.log(abs(nearest) / abs(eigenvalue)) / math.log(_SENSITIVITY_STEP)
        out.append((field, mechanism, value))
    out.sort(key=lambda item: -abs(item[2]))
    return out


def _mechanism(ranked: list[tuple[str, str, float]]) -> str:
    """The mechanism whose parameters the mode's speed depends on most, summed over them.

    The shared bulk modulus counts for the cylinder whose dead volumes matter most, the shared
    Coulomb smoothing velocity for the cylinder whose Coulomb friction matters most.
    """

    def strongest(prefix: str) -> str | None:
        local = [item for item in ranked if item[1].startswith(prefix)]
        return max(local, key=lambda item: abs(item[2]))[1] if local else None

    totals: dict[str, float] = {}
    for _, mechanism, value in ranked:
        if not mechanism:
            continue
        if mechanism == "oil spring":
            mechanism = strongest("oil spring of the") or mechanism
        elif mechanism == "Coulomb friction":
            mechanism = strongest("bristle/friction of the") or mechanism
        totals[mechanism] = totals.get(mechanism, 0.0) + abs(value)
    best = max(totals.items(), key=lambda item: item[1], default=("mode", 0.0))
    return best[0] if best[1] > 0.05 else "mode"


_BREAKAWAY = {lugre_index(j, L_FS): cylinder_index(j, C_FC) for j in range(3)}


def _config_value(p: np.ndarray, index: int) -> float:
    """The value of :data:`SENSITIVITY_TABLE`'s config field at packed ``index``: the packed
    vector holds the breakaway force F_S (N), the config its ratio F_S / F_C (−)."""
    if index in _BREAKAWAY:
        return float(p[index] / p[_BREAKAWAY[index]])
    return float(p[index])


@functools.cache
def _nominal() -> np.ndarray:
    return pack_params(nominal_rig())


def diagnose(p: np.ndarray, x: np.ndarray, tier: int, mode: Mode, physics_rate: float) -> str:
    """Name ``mode`` (one of :func:`fastest_modes` at ``x``) and say what to change.

    The mechanism is the one whose parameters the mode's speed depends on most; the advice
    lists the three parameters it depends on most, with the direction that slows it, the
    parameters that differ from the nominal rig, and the physics rate (Hz) that would carry it.
    """
    ranked = sensitivities(p, x, tier, mode.eigenvalue, 1.0 / physics_rate)
    advice = [
        f"{'lower' if value > 0 else 'raise'} {field} (d ln|λ|/d ln θ = {value:+.2f})"
        for field, _, value in ranked[:3]
        if abs(value) > 0.05
    ]
    needed = physics_rate * mode.h_lambda / mode.limit
    advice.append(f"or raise physics_rate above {math.ceil(needed)} Hz (now {physics_rate:g} Hz)")
    nominal = _nominal()
    changed = [
        f"{field} = {_config_value(p, index):.4g} (nominal {_config_value(nominal, index):.4g})"
        for index, field, _ in SENSITIVITY_TABLE
        if not math.isclose(_config_value(p, index), _config_value(nominal, index), rel_tol=1e-9)
    ]
    text = f"{_mechanism(ranked)}, {mode.describe()}; to slow it: " + ", ".join(advice)
    if changed:
        text += "; changed from the nominal rig: " + ", ".join(changed[:4])
    return text
