"""de Leva (1996) segment inertia parameters, Table 4 (adjusted Zatsiorsky–Seluyanov).

P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
*Journal of Biomechanics* 29(9), 1996. Values read from three public transcriptions
that agree (copy A, Gurchiek's ``deleva.m``, for the lengths and the bottom-half rows).
Fractions: mass as a fraction of body mass, CoM as a fraction of the segment length from
the *first-named* (proximal/cranial) end point, radii of gyration as fractions of the
segment length. Lengths are those of de Leva's reference subjects, in metres, and scale
with stature.

Traps avoided (see the reference page): the female head mass is 6.68 %, not 6.69 %; the
female foot's longitudinal radius is 13.9 %, not the male 12.4 %; the female hand's
sagittal radius is 53.1 % (two copies) against 63.1 % (one copy) — unresolved, and not
used by the sagittal three-link model.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Sex = Literal["male", "female"]

REFERENCE_STATURE_M = {"male": 1.741, "female": 1.735}
REFERENCE_MASS_KG = {"male": 73.0, "female": 61.9}


@dataclass(frozen=True)
class SegmentRow:
    """One row of de Leva's Table 4 for one sex.

    Attributes:
        endpoints: the landmarks, proximal first (``"KJC-AJC"``).
        length_m: segment length of the reference subject, m.
        mass_fraction: of body mass.
        com_fraction: of the length, from the first-named end point.
        r_sagittal, r_transverse, r_longitudinal: radii of gyration as fractions of the
            length, in de Leva's column order.
    """

    endpoints: str
    length_m: float
    mass_fraction: float
    com_fraction: float
    r_sagittal: float
    r_transverse: float
    r_longitudinal: float


def _row(
    endpoints: str,
    length_mm: float,
    mass_pct: float,
    com_pct: float,
    r_sag: float,
    r_trans: float,
    r_long: float,
) -> SegmentRow:
    return SegmentRow(
        endpoints,
        length_mm / 1000.0,
        mass_pct / 100.0,
        com_pct / 100.0,
        r_sag / 100.0,
        r_trans / 100.0,
        r_long / 100.0,
    )


# Alternative rows (bottom half of Table 4) keep the main rows' mass fractions.
TABLE: dict[Sex, dict[str, SegmentRow]] = {
    "male": {
        "head": _row("VERT-MIDG", 203.3, 6.94, 59.76, 36.2, 37.6, 31.2),
        "head_cerv": _row("VERT-CERV", 242.9, 6.94, 50.02, 30.3, 31.5, 26.1),
        "trunk": _row("SUPR-MIDH", 531.9, 43.46, 44.86, 37.2, 34.7, 19.1),
        "trunk_cerv": _row("CERV-MIDH", 603.3, 43.46, 51.38, 32.8, 30.6, 16.9),
        "trunk_mids": _row("MIDS-MIDH", 515.5, 43.46, 43.10, 38.4, 35.8, 19.7),
        "upper_arm": _row("SJC-EJC", 281.7, 2.71, 57.72, 28.5, 26.9, 15.8),
        "forearm": _row("EJC-WJC", 268.9, 1.62, 45.74, 27.6, 26.5, 12.1),
        "hand": _row("WJC-MET3", 86.2, 0.61, 79.00, 62.8, 51.3, 40.1),
        "thigh": _row("HJC-KJC", 422.2, 14.16, 40.95, 32.9, 32.9, 14.9),
        "shank": _row("KJC-LMAL", 434.0, 4.33, 44.59, 25.5, 24.9, 10.3),
        "shank_ajc": _row("KJC-AJC", 440.3, 4.33, 43.95, 25.1, 24.6, 10.2),
        "foot": _row("HEEL-TTIP", 258.1, 1.37, 44.15, 25.7, 24.5, 12.4),
    },
    "female": {
        "head": _row("VERT-MIDG", 200.2, 6.68, 58.94, 33.0, 35.9, 31.8),
        "head_cerv": _row("VERT-CERV", 243.7, 6.68, 48.41, 27.1, 29.5, 26.1),
        "trunk": _row("SUPR-MIDH", 529.3, 42.57, 41.51, 35.7, 33.9, 17.1),
        "trunk_cerv": _row("CERV-MIDH", 614.8, 42.57, 49.64, 30.7, 29.2, 14.7),
        "trunk_mids": _row("MIDS-MIDH", 497.9, 42.57, 37.82, 37.9, 36.1, 18.2),
        "upper_arm": _row("SJC-EJC", 275.1, 2.55, 57.54, 27.8, 26.0, 14.8),
        "forearm": _row("EJC-WJC", 264.3, 1.38, 45.59, 26.1, 25.7, 9.4),
        "hand": _row("WJC-MET3", 78.0, 0.56, 74.74, 53.1, 45.4, 33.5),
        "thigh": _row("HJC-KJC", 368.5, 14.78, 36.12, 36.9, 36.4, 16.2),
        "shank": _row("KJC-LMAL", 432.3, 4.81, 44.16, 27.1, 26.7, 9.3),
        "shank_ajc": _row("KJC-AJC", 438.6, 4.81, 43.52, 26.7, 26.3, 9.2),
        "foot": _row("HEEL-TTIP", 228.3, 1.29, 40.14, 29.9, 27.9, 13.9),
    },
}

MAIN_SEGMENTS = ("head", "trunk", "upper_arm", "forearm", "hand", "thigh", "shank", "foot")
"""The top-half rows; with arms and legs counted twice their masses sum to 100 %."""


def row(sex: Sex, segment: str) -> SegmentRow:
    """The table row for a sex and segment key (``"shank_ajc"``, ``"trunk_mids"`` …)."""
    try:
        return TABLE[sex][segment]
    except KeyError:
        raise KeyError(f"de Leva table has no row {segment!r} for sex {sex!r}") from None
