"""Maximum voluntary joint torque (strength) of ankle, knee and hip, **both legs combined**.

Source
======

Anderson, Madigan & Nussbaum (2007), *Maximum voluntary joint torque as a function of
joint angle and angular velocity: model development and application to the lower limb*,
J Biomech 40(14):3105–3113, Table 3 (mean coefficients per joint, direction, sex and age
group). The numbers are read from RBDL's muscle addon, repository ``rbdl/rbdl``, file
``addons/muscle/Millard2016TorqueMuscle.cc`` at commit
``3d3ee4c092bd8e05fd1e7895c2d6fb737eebe9bf`` (array ``Anderson2007Table3Mean``, columns
4–9 = c1…c6; its comment: "This data is taken from Table 3 of Anderson et al. …").
How the coefficients are used is read from the same file, from
``addons/muscle/Millard2016TorqueMuscle.h`` (same commit), from
``addons/muscle/TorqueMuscleFunctionFactory.cc`` and ``.h`` (commits
``a9164a5a65d56eaa73947404be3a014ab8f8481a`` / ``88c0cb4f9de6ee674901940b365b91f5300fb01b``)
and from ``addons/muscle/tests/testTorqueMuscleFunctionFactory.cc`` (commit
``88c0cb4f9de6ee674901940b365b91f5300fb01b``):

* **Scale.** Anderson's torques are normalised by body weight times stature: the peak
  isometric torque is ``c1 · m · g · h`` (N·m) with ``g = 9.81`` m/s² (RBDL:
  ``scaleFactorAnderson2007 = subjectHeightInMeters*subjectMassInKg*gravity``,
  ``maxActiveIsometricTorque = scaleFactorAnderson2007*c1``). This is **one leg**.
* **Angle.** ``cos(c2 · (φ − c3))`` with φ, c3 in rad and c2 = π/(φ_max − φ_min) in 1/rad;
  c3 is the angle of the largest torque. (Not ``c1·c2·cos``: c2 is only inside.)
* **Velocity, concentric** (ω ≥ 0 shortens the muscles of that direction; rad/s; RBDL
  "Eqn. 9"): ``(2 c4 c5 + ω (c5 − 3 c4)) / (2 c4 c5 + ω (2 c5 − 4 c4))``; c4 is the
  velocity at 75 % and c5 at 50 % of the isometric torque (RBDL's factory header), which
  this formula reproduces exactly. It reaches zero at ``ω_max = 2 c4 c5 / (3 c4 − c5)``
  when ``c5 < 3 c4`` (RBDL's ``omegaMax``); for the ankle plantarflexors
  ``c5 > 3 c4`` and it never crosses zero (RBDL notes this too), levelling off at
  0.05–0.19 of isometric — harmless at sit-to-stand ankle speeds (≤ 2 rad/s), where the
  factor is 0.48–0.62 anyway.
* **Velocity, eccentric** (ω < 0). Anderson's own eccentric branch (with c6, "E, where
  eccentric slope = (1+E)·concentricSlope" in RBDL's test) has a slope jump at ω = 0 and
  falls to zero and below at moderate eccentric speeds (RBDL's header: "tends to large
  negative values for fast eccentric contractions"); RBDL does not use it, and neither do
  we. We take RBDL's eccentric plateau ``f_ecc = 1.1 + 0.2 · c6`` (its
  ``createAnderson2007ActiveTorqueVelocityCurve``: ``tvMaxEcc = 1.1 + c6*0.2``, 1.12–1.38
  over the table) and join it to the concentric curve with our own rational branch,
  ``f = f_ecc − (f_ecc − 1) / (1 + a u + r u²)`` with ``u = −ω ≥ 0``, whose value, slope
  and curvature at ω = 0 equal the concentric curve's (C² there), rising monotonically to
  ``f_ecc``. ``a`` and ``r`` follow from c4, c5, c6 (see :func:`velocity_factor`); the
  denominator has no real root (``r > a²``). This branch is *our* choice, not Anderson's.

Passive torques (b1, k1, b2, k2 in the same table) are not part of a *capacity*: not used.

Our conventions and the mapping
===============================

The chain (``sitstand.body.human``, modified DH about the out-of-plane z axis, x forward,
y up, counter-clockwise positive): θ1 = the shank's angle from the ground's forward x
axis at the ankle (standing 90°), θ2 = knee, relative, positive = flexed (standing 0,
seated 110°), θ3 = hip, relative: the HAT against the thigh, 0 in line, **negative = the
trunk folded forward onto the thigh** (seated −113°). Torques are the generalised forces
of θ1, θ2, θ3; a torque does positive work when it has the sign of the joint's rate.

Anderson's angles, zero at the anatomical neutral posture, positive as below. RBDL
defines them only by a figure; the signs are inferred (docs/strength.md) from c3 (the
peaks fall where physiology puts them only with these signs), from the table's passive
columns (rising towards the stretch of each row's muscles) and from RBDL's Gymnast table
in the same convention:

========  ===========================  ==========================  ===================
joint     Anderson's angle φ           from ours                   seated / standing
========  ===========================  ==========================  ===================
ankle     dorsiflexion (+), foot flat  φ = π/2 − θ1                27° / 0°
knee      flexion (+)                  φ = θ2                      110° / 0°
hip       flexion (+)                  φ = −θ3                     113° / 0°
========  ===========================  ==========================  ===================

Worked example, seated preset q = [63°, 110°, −113°]: ankle dorsiflexion 90 − 63 = 27°
(the shank leans forward over the flat foot), knee flexion 110°, hip flexion 113° (the
thigh is 7° above horizontal pointing back, the trunk leans 30° forward of vertical:
90 + 30 − 7 = 113). Standing [90°, 0°, 0°] maps to 0, 0, 0. Our hip angle is the
HAT–thigh angle, i.e. hip flexion plus any lumbar flexion (the HAT is rigid): an
approximation.

Which sign each direction's torque has in our convention, and its concentric rate:

==========================  ===========  ===================
direction                   torque sign  concentric when
==========================  ===========  ===================
ankle plantarflexion (ext)  τ1 > 0       θ̇1 > 0 (shank back)
ankle dorsiflexion (flex)   τ1 < 0       θ̇1 < 0
knee extension              τ2 < 0       θ̇2 < 0 (extending)
knee flexion                τ2 > 0       θ̇2 > 0
hip extension               τ3 > 0       θ̇3 > 0 (trunk up)
hip flexion                 τ3 < 0       θ̇3 < 0
==========================  ===========  ===================

so Anderson's ω = sign · θ̇ (concentric ⇔ positive power), and the bounds are
``−capacity(flexion-like) ≤ τ ≤ capacity(extension-like)`` with the signs of the table
(:func:`torque_bounds`). In RBDL's terms (``fiberAngle = signOfJointAngle·(jointAngle −
offset)``): ankle sign −1, offset π/2; knee +1, 0; hip −1, 0; ``signOfJointTorque`` as in
the table.

Capacity
========

``capacity = legs · strength · c1 · m · g · h · s(cos(c2 (φ − c3))) · s(f(ω))`` with
``legs = 2`` by default (**both legs**: our links are both legs lumped), ``strength`` the
per-joint factor of the subject (e.g. ``knee = 0.5``), and ``s`` a smooth floor,
``s(x) = ε + softplus_β(x − ε)`` with ε = 0.01 and β = 100: within 10⁻⁶ of x for
x ≥ 0.15, never below ε (1 % of the peak isometric torque), C^∞. It matters only where
Anderson's cosine or velocity curve would go negative: the cosine is positive on
c3 ± π/(2 c2) — e.g. young male hip flexors only up to 110° of hip flexion (seated 113°:
there the hip-flexor capacity is at its floor), knee extensors only from −7° to 137° — and
the concentric curve past ω_max (6–9 rad/s at the hip, 15–27 rad/s at the knee). Each
factor is floored on its own so that two negative factors can never multiply into a
positive capacity.

Age: 18–25, 55–65 and over 65 are Anderson's groups. Between 25 and 55 (no data) the
capacity is interpolated linearly in age between the young (≤ 25) and the middle-aged
(55) surfaces; 65 < age is the senior group (a step at 65, as in the source); age
``None`` means the young group. Ages outside 18–100 are refused.

All functions take floats, NumPy arrays, or CasADi ``SX``/``MX``/``DM`` for the angle and
the rate (NumPy in, NumPy out; CasADi in, CasADi out), with the same numbers either way.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import casadi as ca
import numpy as np

from sitstand.body.deleva import Sex
from sitstand.errors import InputError
from sitstand.mechanism.chain import GRAVITY

JointName = Literal["ankle", "knee", "hip"]
Direction = Literal["extension", "flexion"]
AgeGroup = Literal["18-25", "55-65", "over-65"]

JOINTS: tuple[JointName, ...] = ("ankle", "knee", "hip")
DIRECTIONS: tuple[Direction, ...] = ("extension", "flexion")
AGE_GROUPS: tuple[AgeGroup, ...] = ("18-25", "55-65", "over-65")
SEXES: tuple[Sex, ...] = ("male", "female")
# GRAVITY (9.81 m/s²) is also the value RBDL uses to undo Anderson's body-weight × height
# normalisation.

FLOOR = 0.01
"""Smooth floor of each normalised factor (1 % of the peak isometric torque)."""

SHARPNESS = 100.0
"""β of the softplus floor (per unit of normalised torque)."""

ECC_MIN, ECC_SLOPE = 1.1, 0.2
"""RBDL's eccentric plateau: ``f_ecc = 1.1 + 0.2 · c6``."""

YOUNG_UNTIL, MIDDLE_FROM, SENIOR_AFTER = 25.0, 55.0, 65.0
AGE_MIN, AGE_MAX = 18.0, 100.0
STRENGTH_MAX = 2.0

_ALIASES: dict[tuple[str, str], Direction] = {
    ("ankle", "plantarflexion"): "extension",
    ("ankle", "dorsiflexion"): "flexion",
}

_TORQUE_SIGN: dict[tuple[str, str], int] = {
    ("ankle", "extension"): 1,  # plantarflexion: shank pulled back, θ1 up
    ("ankle", "flexion"): -1,  # dorsiflexion
    ("knee", "extension"): -1,  # θ2 is flexion-positive
    ("knee", "flexion"): 1,
    ("hip", "extension"): 1,  # θ3 up = trunk raised relative to the thigh
    ("hip", "flexion"): -1,
}


@dataclass(frozen=True)
class StrengthSurface:
    """One block of Anderson et al. (2007) Table 3: one leg, one joint, one direction.

    Attributes:
        joint, direction, sex, age_group: which block.
        c1: peak isometric torque / (body weight · stature), N·m/(N·m).
        c2: π / (width of the positive cosine), 1/rad.
        c3: Anderson's joint angle of the peak (rad; see the module docstring).
        c4: concentric velocity at 75 % of isometric, rad/s.
        c5: concentric velocity at 50 % of isometric, rad/s.
        c6: Anderson's eccentric slope factor (used here only for the plateau).
    """

    joint: JointName
    direction: Direction
    sex: Sex
    age_group: AgeGroup
    c1: float
    c2: float
    c3: float
    c4: float
    c5: float
    c6: float

    @property
    def omega_max(self) -> float:
        """Concentric velocity of zero torque, rad/s (``inf`` if the curve never crosses)."""
        b = self.c5 - 3 * self.c4
        return 2 * self.c4 * self.c5 / -b if b < 0 else math.inf

    @property
    def eccentric_plateau(self) -> float:
        """The eccentric torque-velocity factor at high lengthening speed (RBDL's)."""
        return ECC_MIN + ECC_SLOPE * self.c6

    @property
    def angle_range(self) -> tuple[float, float]:
        """Anderson-angle interval where the cosine factor is positive, rad."""
        half = math.pi / (2 * self.c2)
        return self.c3 - half, self.c3 + half

    def peak_isometric_nm(self, mass_kg: float, height_m: float) -> float:
        """One leg's peak isometric torque, N·m: c1 · m · g · h."""
        return self.c1 * mass_kg * GRAVITY * height_m


# Anderson2007Table3Mean rows, columns 4-9 (c1..c6), in RBDL's order: joint
# hip0/knee1/ankle2, direction ext0/flex1, sex male0/female1, age 18-25/55-65/>65.
_RBDL_JOINT: tuple[JointName, ...] = ("hip", "knee", "ankle")
_RBDL_ROWS: tuple[tuple[int, int, int, int, float, float, float, float, float, float], ...] = (
    (0, 0, 0, 0, 0.161, 0.958, 0.932, 1.578, 3.19, 0.242),
    (0, 0, 1, 0, 0.181, 0.697, 1.242, 1.567, 3.164, 0.164),
    (0, 0, 0, 1, 0.171, 0.922, 1.176, 1.601, 3.236, 0.32),
    (0, 0, 1, 1, 0.14, 0.83, 1.241, 1.444, 2.919, 0.317),
    (0, 0, 0, 2, 0.144, 0.896, 1.125, 1.561, 3.152, 0.477),
    (0, 0, 1, 2, 0.138, 0.707, 1.542, 1.613, 3.256, 0.36),
    (0, 1, 0, 0, 0.113, 0.738, -0.214, 2.095, 4.267, 0.218),
    (0, 1, 1, 0, 0.127, 0.65, -0.35, 2.136, 4.349, 0.156),
    (0, 1, 0, 1, 0.107, 0.712, -0.192, 2.038, 4.145, 0.206),
    (0, 1, 1, 1, 0.091, 0.812, -0.196, 2.145, 4.366, 0.186),
    (0, 1, 0, 2, 0.101, 0.762, -0.269, 1.875, 3.819, 0.296),
    (0, 1, 1, 2, 0.081, 0.625, -0.422, 2.084, 4.245, 0.196),
    (1, 0, 0, 0, 0.163, 1.258, 1.133, 1.517, 3.952, 0.095),
    (1, 0, 1, 0, 0.159, 1.187, 1.274, 1.393, 3.623, 0.173),
    (1, 0, 0, 1, 0.156, 1.225, 1.173, 1.518, 3.954, 0.266),
    (1, 0, 1, 1, 0.128, 1.286, 1.141, 1.332, 3.469, 0.233),
    (1, 0, 0, 2, 0.137, 1.31, 1.067, 1.141, 3.152, 0.386),
    (1, 0, 1, 2, 0.124, 1.347, 1.14, 1.066, 2.855, 0.464),
    (1, 1, 0, 0, 0.087, 0.869, 0.522, 2.008, 5.233, 0.304),
    (1, 1, 1, 0, 0.08, 0.873, 0.635, 1.698, 4.412, 0.175),
    (1, 1, 0, 1, 0.081, 0.986, 0.523, 1.83, 4.777, 0.23),
    (1, 1, 1, 1, 0.06, 0.967, 0.402, 1.693, 4.41, 0.349),
    (1, 1, 0, 2, 0.069, 0.838, 0.437, 1.718, 4.476, 0.414),
    (1, 1, 1, 2, 0.06, 0.897, 0.445, 1.121, 2.922, 0.389),
    (2, 0, 0, 0, 0.095, 1.391, 0.408, 0.987, 3.558, 0.295),
    (2, 0, 1, 0, 0.104, 1.399, 0.424, 0.862, 3.109, 0.189),
    (2, 0, 0, 1, 0.114, 1.444, 0.551, 0.593, 2.128, 0.35),
    (2, 0, 1, 1, 0.093, 1.504, 0.381, 0.86, 3.126, 0.349),
    (2, 0, 0, 2, 0.106, 1.465, 0.498, 0.49, 1.767, 0.571),
    (2, 0, 1, 2, 0.125, 1.299, 0.58, 0.587, 1.819, 0.348),
    (2, 1, 0, 0, 0.033, 1.51, -0.187, 0.699, 1.94, 0.828),
    (2, 1, 1, 0, 0.027, 1.079, -0.302, 0.864, 2.399, 0.771),
    (2, 1, 0, 1, 0.028, 1.293, -0.284, 0.634, 1.759, 0.999),
    (2, 1, 1, 1, 0.024, 1.308, -0.254, 0.596, 1.654, 1.006),
    (2, 1, 0, 2, 0.029, 1.419, -0.174, 0.561, 1.558, 1.198),
    (2, 1, 1, 2, 0.022, 1.096, -0.369, 0.458, 1.242, 1.401),
)

ANDERSON_2007_TABLE3: tuple[StrengthSurface, ...] = tuple(
    StrengthSurface(
        joint=_RBDL_JOINT[j],
        direction=DIRECTIONS[d],
        sex=SEXES[s],
        age_group=AGE_GROUPS[a],
        c1=c1, c2=c2, c3=c3, c4=c4, c5=c5, c6=c6,
    )
    for (j, d, s, a, c1, c2, c3, c4, c5, c6) in _RBDL_ROWS
)
"""The 36 surfaces (3 joints × 2 directions × 2 sexes × 3 age groups), one leg each."""

_BY_KEY = {(t.joint, t.direction, t.sex, t.age_group): t for t in ANDERSON_2007_TABLE3}


# --------------------------------------------------------------------------- naming


def direction_name(joint: str, direction: str) -> Direction:
    """Canonical direction: ``"extension"``/``"flexion"`` (ankle: plantar-/dorsiflexion)."""
    if joint not in JOINTS:
        raise InputError(f"strength: unknown joint {joint!r} (use {JOINTS})")
    d = _ALIASES.get((joint, direction), direction)
    if d not in DIRECTIONS:
        extra = " or plantarflexion/dorsiflexion" if joint == "ankle" else ""
        raise InputError(f"strength: unknown direction {direction!r} for the {joint} "
                         f"(use extension/flexion{extra})")
    return d  # type: ignore[return-value]


def surface(joint: str, direction: str, sex: str, age_group: str) -> StrengthSurface:
    """The Table 3 block of one joint, direction, sex and age group (one leg)."""
    d = direction_name(joint, direction)
    if sex not in SEXES:
        raise InputError(f"strength: sex must be 'male' or 'female', got {sex!r}")
    if age_group not in AGE_GROUPS:
        raise InputError(f"strength: unknown age group {age_group!r} (use {AGE_GROUPS})")
    return _BY_KEY[(joint, d, sex, age_group)]  # type: ignore[index]


def torque_sign(joint: str, direction: str) -> int:
    """+1 or −1: the sign, in our DH convention, of the torque this direction produces."""
    return _TORQUE_SIGN[(joint, direction_name(joint, direction))]


def age_weights(age_years: float | None) -> tuple[tuple[AgeGroup, float], ...]:
    """Age groups and their weights (summing to 1) for an age; see the module docstring."""
    if age_years is None:
        return (("18-25", 1.0),)
    a = float(age_years)
    if not (AGE_MIN <= a <= AGE_MAX):
        raise InputError(f"strength: age_years must be within {AGE_MIN:g}-{AGE_MAX:g}, got {a}")
    if a <= YOUNG_UNTIL:
        return (("18-25", 1.0),)
    if a < MIDDLE_FROM:
        w = (a - YOUNG_UNTIL) / (MIDDLE_FROM - YOUNG_UNTIL)
        return (("18-25", 1.0 - w), ("55-65", w))
    if a <= SENIOR_AFTER:
        return (("55-65", 1.0),)
    return (("over-65", 1.0),)


def check_strength_factor(value: float, where: str = "strength") -> float:
    """A per-joint strength factor must be in (0, 2]."""
    v = float(value)
    if not (0.0 < v <= STRENGTH_MAX):
        raise InputError(f"{where}: strength factor must be in (0, {STRENGTH_MAX:g}], got {value}")
    return v


# --------------------------------------------------------------------------- maths


def _is_casadi(*xs: Any) -> bool:
    return any(isinstance(x, (ca.SX, ca.MX, ca.DM)) for x in xs)


def _promote(x: Any, casadi: bool) -> Any:
    if casadi:
        return x if isinstance(x, (ca.SX, ca.MX, ca.DM)) else ca.DM(np.asarray(x, float))
    return np.asarray(x, dtype=float)


def _floor(x: Any, casadi: bool) -> Any:
    """Smooth floor ``ε + softplus_β(x − ε)``: ≈ x above ~0.15, → ε below 0, C^∞."""
    z = SHARPNESS * (x - FLOOR)
    if casadi:
        # x ≤ 1.4 for every curve here, so z ≤ 140 and exp cannot overflow.
        return FLOOR + ca.log1p(ca.exp(z)) / SHARPNESS
    return FLOOR + np.logaddexp(0.0, z) / SHARPNESS


def angle_factor(s: StrengthSurface, phi: Any) -> Any:
    """Anderson's ``cos(c2 (φ − c3))`` at his angle φ (rad), not floored."""
    return ca.cos(s.c2 * (phi - s.c3)) if _is_casadi(phi) else np.cos(s.c2 * (phi - s.c3))


def _eccentric_coefficients(s: StrengthSurface) -> tuple[float, float, float]:
    """``(f_ecc, a, r)`` of the eccentric branch, matching value, slope, curvature at 0."""
    A, B, C = 2 * s.c4 * s.c5, s.c5 - 3 * s.c4, 2 * s.c5 - 4 * s.c4
    slope = (B - C) / A  # df/dω of the concentric curve at 0 (< 0)
    curvature = -2 * C * (B - C) / A**2  # d²f/dω² at 0
    f_ecc = s.eccentric_plateau
    a = -slope / (f_ecc - 1.0)
    r = a * a + curvature / (2 * (f_ecc - 1.0))
    return f_ecc, a, r


def velocity_factor(s: StrengthSurface, omega: Any) -> Any:
    """Torque-velocity factor at Anderson's ω (rad/s, concentric > 0), not floored.

    ω ≥ 0: Anderson's ``(2c4c5 + ω(c5 − 3c4)) / (2c4c5 + ω(2c5 − 4c4))``.
    ω < 0: ``f_ecc − (f_ecc − 1)/(1 + a u + r u²)``, u = −ω, with ``f_ecc = 1.1 + 0.2 c6``,
    ``a = −f'(0)/(f_ecc − 1)``, ``r = a² + f''(0)/(2 (f_ecc − 1))``: C² at ω = 0.
    """
    A, B, C = 2 * s.c4 * s.c5, s.c5 - 3 * s.c4, 2 * s.c5 - 4 * s.c4
    f_ecc, a, r = _eccentric_coefficients(s)
    if _is_casadi(omega):
        conc = (A + B * omega) / (A + C * omega)
        u = -omega
        ecc = f_ecc - (f_ecc - 1.0) / (1.0 + a * u + r * u * u)
        return ca.if_else(omega >= 0, conc, ecc)
    w = np.asarray(omega, dtype=float)
    # The concentric hyperbola has a pole at ω = −A/C < 0: evaluate it only where used.
    wc = np.where(w >= 0, w, 0.0)
    conc = (A + B * wc) / (A + C * wc)
    u = np.where(w < 0, -w, 0.0)
    ecc = f_ecc - (f_ecc - 1.0) / (1.0 + a * u + r * u * u)
    return np.where(w >= 0, conc, ecc)


def anderson_angle(joint: str, angle_rad: Any) -> Any:
    """Our joint angle (θ1, θ2 or θ3, rad) as Anderson's (dorsiflexion / flexion, rad)."""
    if joint == "ankle":
        return math.pi / 2 - angle_rad
    if joint == "knee":
        return angle_rad
    if joint == "hip":
        return -angle_rad
    raise InputError(f"strength: unknown joint {joint!r} (use {JOINTS})")


def our_angle(joint: str, anderson_rad: Any) -> Any:
    """Anderson's angle back to ours (each mapping is its own inverse)."""
    return anderson_angle(joint, anderson_rad)


def anderson_rate(joint: str, direction: str, rate_rad_s: Any) -> Any:
    """Our joint rate as Anderson's ω for one direction (positive = concentric)."""
    return torque_sign(joint, direction) * rate_rad_s


def normalised_capacity(s: StrengthSurface, joint_angle_rad: Any, rate_rad_s: Any) -> Any:
    """Capacity / peak isometric torque at our angle and rate, floored factors (≤ ~1.4)."""
    casadi = _is_casadi(joint_angle_rad, rate_rad_s)
    q = _promote(joint_angle_rad, casadi)
    qd = _promote(rate_rad_s, casadi)
    phi = anderson_angle(s.joint, q)
    omega = anderson_rate(s.joint, s.direction, qd)
    return _floor(angle_factor(s, phi), casadi) * _floor(velocity_factor(s, omega), casadi)


def surface_capacity(
    s: StrengthSurface,
    joint_angle_rad: Any,
    rate_rad_s: Any,
    mass_kg: float,
    height_m: float,
    *,
    legs: int = 2,
) -> Any:
    """Capacity of one surface in N·m (magnitude), ``legs`` = 2 for both legs (default)."""
    if legs not in (1, 2):
        raise InputError(f"strength: legs must be 1 or 2, got {legs}")
    peak = s.peak_isometric_nm(mass_kg, height_m)
    return legs * peak * normalised_capacity(s, joint_angle_rad, rate_rad_s)


def capacity(
    joint: str,
    direction: str,
    angle_rad: Any,
    rate_rad_s: Any,
    subject: Any,
    age_years: float | None = None,
    strength_factor: float | None = None,
    *,
    legs: int = 2,
) -> Any:
    """Maximum voluntary torque magnitude, N·m, **both legs combined** by default.

    Args:
        joint: ``"ankle"``, ``"knee"`` or ``"hip"``.
        direction: ``"extension"`` or ``"flexion"`` (ankle: also ``"plantarflexion"`` =
            extension, ``"dorsiflexion"`` = flexion). The torque it bounds has the sign
            :func:`torque_sign` in our convention.
        angle_rad: our joint angle θ1/θ2/θ3 (rad): float, NumPy array or CasADi.
        rate_rad_s: our joint rate (rad/s), same kinds.
        subject: anything with ``mass_kg``, ``height_m``, ``sex`` (and optionally
            ``age_years``, ``strength``), e.g. :class:`sitstand.body.human.Subject`.
        age_years: overrides ``subject.age_years`` (``None``: the subject's; if that is
            ``None`` too, the 18–25 group).
        strength_factor: overrides ``subject.strength[joint]`` (default 1.0); multiplies
            the capacity; must be in (0, 2].
        legs: 2 (both legs, the lumped model) or 1.

    Returns:
        ≥ 0, the same kind as the inputs (CasADi if either is CasADi).
    """
    d = direction_name(joint, direction)
    age = age_years if age_years is not None else getattr(subject, "age_years", None)
    if strength_factor is None:
        table: Mapping[str, float] = getattr(subject, "strength", None) or {}
        strength_factor = table.get(joint, 1.0)
    k = check_strength_factor(strength_factor, f"strength.{joint}")
    total: Any = 0.0
    for group, w in age_weights(age):
        s = surface(joint, d, subject.sex, group)
        total = total + w * surface_capacity(
            s, angle_rad, rate_rad_s, subject.mass_kg, subject.height_m, legs=legs
        )
    return k * total


def torque_bounds(
    joint: str,
    angle_rad: Any,
    rate_rad_s: Any,
    subject: Any,
    age_years: float | None = None,
    strength_factor: float | None = None,
    *,
    legs: int = 2,
) -> tuple[Any, Any]:
    """``(lower, upper)`` on the joint's generalised force in our sign convention.

    ``lower = −capacity(direction with sign −1)``, ``upper = capacity(direction with
    sign +1)``; e.g. the knee: ``−capacity(extension) ≤ τ2 ≤ capacity(flexion)``.
    """
    caps = {
        torque_sign(joint, d): capacity(joint, d, angle_rad, rate_rad_s, subject,
                                        age_years, strength_factor, legs=legs)
        for d in DIRECTIONS
    }
    return -caps[-1], caps[1]


# --------------------------------------------------------------------------- as NLP data

SLOT_FIELDS = ("scale", "c2", "c3", "A", "B", "C", "f_ecc", "a", "r")
"""One age group's surface as numbers: ``scale`` = weight · strength · legs · c1 · m g h
(N·m), then the angle's c2, c3 and the velocity curve's A = 2 c4 c5, B = c5 − 3 c4,
C = 2 c5 − 4 c4 and eccentric f_ecc, a, r (see :func:`velocity_factor`)."""

SLOTS = 2
"""Age groups blended per joint and direction (25 < age < 55 blends two)."""

COEFFICIENTS_PER_JOINT = 2 * SLOTS * len(SLOT_FIELDS)
"""Numbers per joint: (torque sign +1 direction, then −1) × slots × fields."""


def capacity_coefficients(
    joint: str, subject: Any, age_years: float | None = None,
    strength_factor: float | None = None, *, legs: int = 2,
) -> np.ndarray:
    """A joint's capacity surfaces for one subject as a flat vector (COEFFICIENTS_PER_JOINT,):
    the direction whose torque is positive in our convention first, then the negative one;
    each as SLOTS age-group slots of SLOT_FIELDS. An unused slot has scale 0 (and the first
    slot's shape, so that it evaluates finitely).

    These are the numbers :func:`capacity_from_coefficients` turns into N·m; as NLP
    parameters they let one built problem re-solve for another subject, sex, age or
    strength (the subject's numbers enter only here).
    """
    age = age_years if age_years is not None else getattr(subject, "age_years", None)
    if strength_factor is None:
        table: Mapping[str, float] = getattr(subject, "strength", None) or {}
        strength_factor = table.get(joint, 1.0)
    k = check_strength_factor(strength_factor, f"strength.{joint}")
    if legs not in (1, 2):
        raise InputError(f"strength: legs must be 1 or 2, got {legs}")
    out: list[float] = []
    for sign in (1, -1):
        d = next(x for x in DIRECTIONS if torque_sign(joint, x) == sign)
        groups = list(age_weights(age))
        groups += [(groups[0][0], 0.0)] * (SLOTS - len(groups))
        for group, w in groups:
            s = surface(joint, d, subject.sex, group)
            f_ecc, a, r = _eccentric_coefficients(s)
            scale = w * k * legs * s.peak_isometric_nm(subject.mass_kg, subject.height_m)
            out += [scale, s.c2, s.c3, 2 * s.c4 * s.c5, s.c5 - 3 * s.c4,
                    2 * s.c5 - 4 * s.c4, f_ecc, a, r]
    return np.asarray(out, dtype=float)


def _velocity_from(omega: Any, A: Any, B: Any, C: Any, f_ecc: Any, a: Any, r: Any,
                   casadi: bool) -> Any:
    """:func:`velocity_factor` from its numbers (which may be CasADi symbols)."""
    if casadi:
        conc = (A + B * omega) / (A + C * omega)
        u = -omega
        return ca.if_else(omega >= 0, conc, f_ecc - (f_ecc - 1.0) / (1.0 + a * u + r * u * u))
    wc = np.where(omega >= 0, omega, 0.0)
    u = np.where(omega < 0, -omega, 0.0)
    conc = (A + B * wc) / (A + C * wc)
    return np.where(omega >= 0, conc, f_ecc - (f_ecc - 1.0) / (1.0 + a * u + r * u * u))


def capacity_from_coefficients(
    joint: str, angle_rad: Any, rate_rad_s: Any, coefficients: Any
) -> tuple[Any, Any]:
    """``(positive, negative)`` capacity magnitudes, N·m, of a joint from its
    :func:`capacity_coefficients` (NumPy or CasADi, (COEFFICIENTS_PER_JOINT,)).

    ``−negative ≤ τ ≤ positive`` is the joint's strength; the numbers equal
    :func:`torque_bounds`' (the same formula, a test).
    """
    casadi = _is_casadi(angle_rad, rate_rad_s, coefficients)
    q = _promote(angle_rad, casadi)
    qd = _promote(rate_rad_s, casadi)
    cos = ca.cos if casadi else np.cos
    phi = anderson_angle(joint, q)
    n = len(SLOT_FIELDS)
    caps = []
    for d_index, sign in enumerate((1, -1)):
        omega = sign * qd
        total: Any = 0.0
        for slot in range(SLOTS):
            base = (d_index * SLOTS + slot) * n
            scale, c2, c3, A, B, C, f_ecc, a, r = (coefficients[base + i] for i in range(n))
            factor = _floor(cos(c2 * (phi - c3)), casadi) * _floor(
                _velocity_from(omega, A, B, C, f_ecc, a, r, casadi), casadi)
            total = total + scale * factor
        caps.append(total)
    return caps[0], caps[1]


def strength_scale(coefficients: Any) -> Any:
    """The largest of a joint's two directions' isometric peaks (sum of the age slots'
    scales), N·m, from :func:`capacity_coefficients`: a constant of the subject that
    scales the strength rows to order one."""
    n = len(SLOT_FIELDS)
    peaks = [sum(coefficients[(d * SLOTS + slot) * n] for slot in range(SLOTS))
             for d in range(2)]
    return ca.fmax(*peaks) if _is_casadi(coefficients) else max(peaks)
