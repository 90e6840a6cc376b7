"""The arms split out of the HAT, for the support strategies that use them (issue 17).

The study's HAT (:func:`sitstand.body.human.three_link_body`) carries both arms folded on
the chest: their mass sits on the trunk's axis at ``arms_com_below_shoulder`` of the
trunk's length below the shoulders, their own inertia neglected. Armrests and grab bars
need the arms as links of their own, so this module

* builds both arms from de Leva (1996): the **upper arm** (SJC–EJC; CoM 57.72 % of its
  length from the shoulder, male) and the **forearm + hand** as one rigid link (EJC–WJC
  and WJC–MET3 with the wrist held straight; its CoM and inertia combined by the
  parallel-axis theorem), both arms together (masses and inertias doubled), lengths
  scaled with stature, radius column as the HAT's (``transverse`` by default);
* finds the **held pose** (shoulder and elbow angles) that puts the arms' combined centre
  of mass exactly where the HAT's lumping put it (on the trunk's axis, the same distance
  below the shoulders): the upper arm hangs back along the trunk, the elbow flexed so the
  forearms come up in front of the chest, i.e. arms folded;
* **reduces the HAT** by exactly what the held arms contribute: mass, first moment about
  the hip and inertia about the hip. Held in that pose, the arms and the reduced HAT are
  one rigid body with the HAT's mass, centre of mass and inertia, so every open-chain
  result of the unaided model is unchanged (tested to 1e-9 N·m). Because the held arms'
  CoM is the lumping's point, the reduced HAT's CoM stays on the trunk's axis and its mass
  is head + trunk; its inertia is the HAT's less the arms' own inertia (the term the
  lumping neglected) and their parallel-axis term.

Angles (DH, relative, rad): the shoulder joint sits at the HAT's end (the shoulders), its
angle measured from the HAT's x axis (hip → shoulder); the upper arm hanging down along
the trunk is π, and shoulder flexion (arm forward) increases it. The elbow's angle is its
flexion (0 = straight arm), positive bringing the forearm forward of a hanging upper arm.
The HAT frame's y axis points backwards when standing (x up, rotated +90°), so "forward"
is the −y side of the trunk.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sitstand.body.deleva import REFERENCE_STATURE_M, SegmentRow, row
from sitstand.body.human import (
    LumpingOptions,
    Segment,
    Subject,
    ThreeLinkBody,
    human_chain,
    segment_link,
    three_link_body,
)
from sitstand.errors import InputError
from sitstand.mechanism.chain import Chain, EndFrame, Joint, JointType

ARM_JOINTS = ("shoulder", "elbow")

ARM_STRENGTH_NM = {"shoulder": 68.6, "elbow_per_kg": 0.67, "female_factor": 0.5}
"""The arms' strength, one arm (documented literature values, docs/strategies.md):

* shoulder: 68.6 N·m, young men's static shoulder flexion torque at 45° flexion (89.9 N·m
  at 0°; the lower of the two; "Dynamic shoulder flexion strength for use in occupational
  risk analysis and clinical assessment", KIN-COM, 26 men); extension is stronger (5:4,
  Ivey et al. 1985, Arch Phys Med Rehabil 66:384), so 68.6 bounds both directions
  conservatively;
* elbow: 0.67 N·m per kg of body mass, concentric isokinetic elbow extension of 199
  young men (Lategan & Krüger 2003, Afr J Phys Health Educ Recreat Dance; flexion 0.78);
* women: half (the shoulder study: "female subjects produced, on average, half"), used
  for the elbow too (no female elbow value found).
The subject's strength factors (ankle, knee, hip) do not scale the arms."""


@dataclass(frozen=True)
class Arms:
    """Both arms as two links, and where the hand touches a support.

    Attributes:
        upper_arm: both upper arms, shoulder (proximal) to elbow; CoM from the shoulder.
        forearm: both forearms + hands (wrist straight), elbow to the hands' far end
            (MET3); CoM from the elbow.
        hand_contact_m: elbow to the point that bears on an armrest or grips a bar (the
            hand's centre of mass, i.e. the palm), m.
        held: (shoulder, elbow) angles of the held pose, rad (see the module docstring).
    """

    upper_arm: Segment
    forearm: Segment
    hand_contact_m: float
    held: tuple[float, float]

    @property
    def mass_kg(self) -> float:
        return self.upper_arm.mass_kg + self.forearm.mass_kg


@dataclass(frozen=True)
class ArmedBody:
    """A subject's three-link body with the arms split out of its HAT.

    Attributes:
        body: the three links, the HAT reduced (head + trunk, less the arms' own inertia).
        arms: the two arm links.
        original_hat: the HAT before the split (arms folded in), for checks.
    """

    body: ThreeLinkBody
    arms: Arms
    original_hat: Segment


def arm_strength(subject: Subject) -> tuple[float, float]:
    """Shoulder and elbow strength of both arms together, N·m (:data:`ARM_STRENGTH_NM`)."""
    factor = 1.0 if subject.sex == "male" else ARM_STRENGTH_NM["female_factor"]
    shoulder = 2 * ARM_STRENGTH_NM["shoulder"] * factor
    elbow = 2 * ARM_STRENGTH_NM["elbow_per_kg"] * subject.mass_kg * factor
    return shoulder, elbow


def _radius(options: LumpingOptions, sagittal: float, transverse: float) -> float:
    return transverse if options.radius_column == "transverse" else sagittal


def arm_segments(subject: Subject, options: LumpingOptions | None = None) -> tuple[
        Segment, Segment, float]:
    """Both arms' upper-arm and forearm + hand segments from de Leva, and the elbow-to-palm
    distance (m). Masses kg (both arms), lengths m, inertias kg·m² about each CoM."""
    opt = options or LumpingOptions()
    sex, M = subject.sex, subject.mass_kg
    scale = subject.height_m / REFERENCE_STATURE_M[sex]
    ua, fa, hand = (row(sex, k) for k in ("upper_arm", "forearm", "hand"))

    def piece(r: SegmentRow) -> Segment:
        """Both arms' segment from a row: CoM from its proximal (first-named) end."""
        L = r.length_m * scale
        m = 2 * r.mass_fraction * M
        radius = _radius(opt, r.r_sagittal, r.r_transverse)
        return Segment(L, m, r.com_fraction * L, m * (radius * L) ** 2,
                       m * (r.r_longitudinal * L) ** 2)

    upper, fa_seg, hand_seg = piece(ua), piece(fa), piece(hand)
    L2, m2, c2, I2 = (fa_seg.length_m, fa_seg.mass_kg, fa_seg.com_from_proximal_m,
                      fa_seg.inertia_about_com_kgm2)
    L3, m3, c3, I3 = (hand_seg.length_m, hand_seg.mass_kg, hand_seg.com_from_proximal_m,
                      hand_seg.inertia_about_com_kgm2)
    c3_from_elbow = L2 + c3  # the hand continues the forearm (wrist straight)
    m = m2 + m3
    c = (m2 * c2 + m3 * c3_from_elbow) / m
    inertia = I2 + m2 * (c2 - c) ** 2 + I3 + m3 * (c3_from_elbow - c) ** 2
    forearm = Segment(L2 + L3, m, c, inertia,
                      fa_seg.inertia_longitudinal_kgm2 + hand_seg.inertia_longitudinal_kgm2)
    return upper, forearm, c3_from_elbow


def held_pose(upper: Segment, forearm: Segment, below_shoulder_m: float) -> tuple[float, float]:
    """Shoulder and elbow angles (rad) that put the arms' combined CoM on the trunk's axis
    ``below_shoulder_m`` below the shoulders.

    The combined CoM is ``a u(θs) + b u(θs + θe)`` from the shoulder (u: unit vector at
    that angle in the HAT frame), a two-link reach with ``a = (m1 c1 + m2 L1)/m`` and
    ``b = m2 c2 / m``; the law of cosines gives the elbow, the flexed (forward) branch.

    Raises:
        InputError: no pose reaches that point (segment overrides far from de Leva's).
    """
    m1, m2 = upper.mass_kg, forearm.mass_kg
    m = m1 + m2
    a = (m1 * upper.com_from_proximal_m + m2 * upper.length_m) / m
    b = m2 * forearm.com_from_proximal_m / m
    d = below_shoulder_m
    cos_e = (d**2 - a**2 - b**2) / (2 * a * b)
    if not -1.0 <= cos_e <= 1.0:
        raise InputError(
            f"subject.segments.hat: the arms cannot hold their mass {d:.3f} m below the "
            f"shoulders (their CoM reaches {abs(a - b):.3f}-{a + b:.3f} m)"
        )
    elbow = float(np.arccos(cos_e))
    # Hanging (π) less the angle the forearm's share swings the CoM forward; the forearm's
    # forward side is the HAT frame's -y, i.e. increasing angle from π: the CoM lies at
    # angle θs + atan2(b sin θe, a + b cos θe), which must be π.
    shoulder = float(np.pi - np.arctan2(b * np.sin(elbow), a + b * np.cos(elbow)))
    return shoulder, elbow


def arms_points(arms: Arms, shoulder: float, elbow: float) -> dict[str, np.ndarray]:
    """The arm's elbow, CoMs and hand contact in the HAT frame (origin at the shoulders),
    m, for the angles given (rad)."""
    u1 = np.array([np.cos(shoulder), np.sin(shoulder)])
    u2 = np.array([np.cos(shoulder + elbow), np.sin(shoulder + elbow)])
    elbow_at = arms.upper_arm.length_m * u1
    return {
        "elbow": elbow_at,
        "upper_com": arms.upper_arm.com_from_proximal_m * u1,
        "forearm_com": elbow_at + arms.forearm.com_from_proximal_m * u2,
        "hand": elbow_at + arms.hand_contact_m * u2,
    }


def split_arms(subject: Subject, options: LumpingOptions | None = None) -> ArmedBody:
    """The subject's body with the arms as two links and the HAT reduced to match.

    The reduction subtracts the held arms' mass, first moment and inertia about the hip
    (HAT frame, planar), so the HAT + arms held are exactly the original HAT.

    Raises:
        InputError: the reduced HAT would have no mass or a negative inertia.
    """
    opt = options or LumpingOptions()
    body = three_link_body(subject, opt)
    hat = body.hat
    upper, forearm, contact = arm_segments(subject, opt)
    held = held_pose(upper, forearm, opt.arms_com_below_shoulder * hat.length_m)
    arms = Arms(upper, forearm, contact, held)
    shoulder_at = np.array([hat.length_m, 0.0])
    points = arms_points(arms, *held)
    parts = [
        (upper.mass_kg, shoulder_at + points["upper_com"], upper.inertia_about_com_kgm2),
        (forearm.mass_kg, shoulder_at + points["forearm_com"], forearm.inertia_about_com_kgm2),
    ]
    m_arms = sum(p[0] for p in parts)
    first = sum(p[0] * p[1] for p in parts)  # about the hip, kg·m
    inertia_hip = sum(p[2] + p[0] * float(p[1] @ p[1]) for p in parts)  # kg·m²
    m = hat.mass_kg - m_arms
    if not m > 0:
        raise InputError(
            f"subject.segments.hat.mass_kg: {hat.mass_kg:g} kg cannot carry the arms' "
            f"{m_arms:.3g} kg"
        )
    com = (hat.mass_kg * np.array([hat.com_from_proximal_m, 0.0]) - first) / m
    hat_hip = hat.inertia_about_com_kgm2 + hat.mass_kg * hat.com_from_proximal_m**2
    inertia = hat_hip - inertia_hip - m * float(com @ com)
    if not inertia > 0:
        raise InputError(
            "subject.segments.hat.inertia_about_com_kgm2: too small to carry the arms' own "
            f"inertia (the reduced HAT would have {inertia:.3g} kg m^2)"
        )
    # The held CoM is on the axis, so com[1] is zero to rounding; a planar Segment keeps x.
    reduced = replace(hat, mass_kg=m, com_from_proximal_m=float(com[0]),
                      inertia_about_com_kgm2=float(inertia))
    return ArmedBody(replace(body, hat=reduced), arms, hat)


def armed_chain(armed: ArmedBody, name: str = "human-arms") -> Chain:
    """The open chain ankle, knee, hip, shoulder, elbow; end frame at the hand's contact.

    The shoulder sits at the (reduced) HAT's end, as the device's does in the six-bar."""
    body, arms = armed.body, armed.arms
    base = human_chain(body)
    joints = (
        *base.joints,
        Joint("shoulder", JointType.REVOLUTE, a=body.hat.length_m,
              link=segment_link(arms.upper_arm)),
        Joint("elbow", JointType.REVOLUTE, a=arms.upper_arm.length_m,
              link=segment_link(arms.forearm)),
    )
    return Chain(name=name, joints=joints, end=EndFrame(a=arms.hand_contact_m),
                 gravity=base.gravity)
