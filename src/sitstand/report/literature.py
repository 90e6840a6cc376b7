"""Literature numbers the report draws on its torque plots, with their sources by title.

**Yoshioka, Nagano, Himeno & Fukashiro 2007**, "Computation of the kinematics and the
minimum peak joint moments of sit-to-stand movements", BioMedical Engineering OnLine
6:26: over 85 measured and more than 5,000,000 computed sit-to-stand patterns (seat
0.40 m), the peak joint moments ranged over

* hip 0.24 to 1.92 N·m/kg,
* knee 0.51 to 1.97 N·m/kg,
* ankle −0.11 to 1.32 N·m/kg,

extension (ankle: plantarflexion) positive, normalised by body mass.  The abstract does
not say "per leg"; they are read here as **one leg's** moments, as inverse-dynamics
sit-to-stand moments are usually reported (the 1993 study "An analysis of sit-to-stand
movements", Arch Phys Med Rehabil 74(10):1095, gives unilateral minimum extension
torques of 0.7 N·m/kg at the hip and 0.9 at the knee, the same order).  This is an
assumption of the report, stated wherever the bands are drawn.

sitstand's model lumps **both legs** into one shank and one thigh, so its torques are
both legs combined: a both-leg band is twice the per-leg range.  Its sign convention
(``docs/strength.md``, "Angles and signs"): τ1 > 0 ankle plantarflexion, τ2 > 0 knee
*flexion* (so knee extension is negative), τ3 > 0 hip extension.  So the knee's band
lies on the negative side.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

YOSHIOKA_2007 = ("Yoshioka, Nagano, Himeno & Fukashiro 2007, \"Computation of the kinematics "
                 "and the minimum peak joint moments of sit-to-stand movements\", BioMedical "
                 "Engineering OnLine 6:26")
"""The source of :data:`PEAK_MOMENT_PER_LEG`, by title."""

PEAK_MOMENT_PER_LEG: dict[str, tuple[float, float]] = {
    "ankle": (-0.11, 1.32),
    "knee": (0.51, 1.97),
    "hip": (0.24, 1.92),
}
"""Range of peak moments, N·m/kg of body mass, one leg, extension (plantarflexion) positive."""

EXTENSION_SIGN = {"ankle": 1.0, "knee": -1.0, "hip": 1.0}
"""The sign of an extension (ankle: plantarflexion) torque in sitstand's convention."""

LEGS = 2
"""sitstand's links carry both legs (``sitstand.body.human``)."""

SIGN_CONVENTION = ("positive torque = ankle plantarflexion, knee flexion, hip extension "
                   "(so a knee extension torque is negative)")
"""sitstand's torque signs in words (``docs/strength.md``, "Angles and signs")."""

SIGN_WORDS = {"ankle": "+ plantarflexion", "knee": "− extension", "hip": "+ extension"}
"""Per joint, which sign an extending (ankle: plantarflexing) torque has."""


@dataclass(frozen=True)
class Band:
    """A literature range on one joint's torque-per-kg axis (both legs, sitstand's signs).

    Attributes:
        joint: ``ankle``, ``knee`` or ``hip``.
        low, high: N·m/kg, both legs combined, in sitstand's sign convention.
        per_leg: the source's range, N·m/kg, one leg, extension positive.
        source: the source by title.
    """

    joint: str
    low: float
    high: float
    per_leg: tuple[float, float]
    source: str

    @property
    def label(self) -> str:
        lo, hi = self.per_leg
        what = "plantarflexion" if self.joint == "ankle" else "extension"
        return f"Yoshioka 2007: peak {what} {lo:g} to {hi:g} N·m/kg per leg, ×{LEGS}"


def both_legs_band(joint: str) -> Band:
    """Yoshioka 2007's range of peak moments for ``joint`` as both legs in sitstand's signs.

    Raises:
        KeyError: a joint the source does not give (the shoulder, the device).
    """
    lo, hi = PEAK_MOMENT_PER_LEG[joint]
    ends = sorted(LEGS * EXTENSION_SIGN[joint] * v for v in (lo, hi))
    return Band(joint, ends[0], ends[1], (lo, hi), YOSHIOKA_2007)


def per_leg_extension(joint: str, tau_per_kg_both_legs: Any) -> Any:
    """A both-leg torque per kg in sitstand's signs (a number or an array) as one leg's,
    extension (ankle: plantarflexion) positive."""
    return EXTENSION_SIGN[joint] * tau_per_kg_both_legs / LEGS


__all__ = ["EXTENSION_SIGN", "LEGS", "PEAK_MOMENT_PER_LEG", "SIGN_CONVENTION", "SIGN_WORDS",
           "YOSHIOKA_2007",
           "Band", "both_legs_band", "per_leg_extension"]
