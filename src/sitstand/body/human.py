"""The study's sagittal three-link human: shank, thigh and HAT, pinned at the ankle.

Modelling choices (each switchable through :class:`LumpingOptions`):

* **Both legs together.** The shank link is both shanks, the thigh link both thighs;
  the model is planar and symmetric, so masses and inertias add.
* **Shank end points KJC–AJC** (de Leva's alternative row): the chain is pinned at the
  ankle joint centre, so the shank must end there, not at the lateral malleolus.
* **HAT = head + trunk + both arms folded on the chest** (the study's "arms folded and
  close to chest"), one rigid link from the hip (MIDH) to the shoulders (MIDS), so that
  the device's armpit attachment lies at the link's end. Trunk row: MIDS–MIDH. The head
  (VERT–CERV row) sits on the trunk's axis above the shoulders, its CoM 50 % of its
  length above C7, taken at shoulder level (C7 and the shoulder joint centres differ by a
  few centimetres; the choice is stated, not hidden). The arms' combined CoM is put on the
  trunk axis at ``arms_com_below_shoulder`` of the trunk length below the shoulders
  (default 0.35: folded forearms and hands on the chest); their own inertia is neglected
  beside the parallel-axis term.
* **Radius column "transverse"** for rotation in the sagittal plane. de Leva's columns
  are labelled sagittal / transverse / longitudinal; following Gurchiek's argument (see
  the reference page), the *transverse* radius is the one about the medio-lateral axis,
  i.e. the axis normal to the sagittal plane. ``radius_column="sagittal"`` switches.
* **Feet** are not part of the chain (pinned at the ankle, massless for the dynamics);
  their mass is reported separately so that ground reactions can add their weight.
* **Foot geometry** (:class:`FootGeometry`, for the centre of pressure): the support runs
  from the heel to the toe tip, de Leva's HEEL–TTIP length scaled with stature; the ankle
  joint centre stands ``ankle_from_heel`` of that length in front of the heel (default
  0.25: the value the report used before the CoP was a constraint; OpenSim's gait2392
  puts the talus 4.9 cm in front of its heel point, 18 % of its foot) and
  ``ankle_height_per_stature`` of stature above the floor (default 0.039, Winter's
  anthropometric proportions: 6.8 cm at 1.75 m). The feet's centre of mass is de Leva's
  (44 % of the length from the heel, male; 40 % female), so 19 % (15 %) of the foot's
  length in front of the ankle; both switchable in :class:`LumpingOptions`.

Lengths scale with stature (``height / reference stature``), masses with body mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from sitstand.body.deleva import REFERENCE_STATURE_M, Sex, row
from sitstand.errors import InputError
from sitstand.mechanism.chain import GRAVITY, Chain, EndFrame, Joint, JointType, Link

SEGMENTS = ("shank", "thigh", "hat")
OVERRIDE_KEYS = ("length_m", "mass_kg", "com_from_proximal_m", "inertia_about_com_kgm2")
"""Segment values a subject may give explicitly (``[subject.segments.<name>]``)."""
STRENGTH_JOINTS = ("ankle", "knee", "hip")


@dataclass(frozen=True)
class Segment:
    """A planar segment of the lumped model.

    Attributes:
        length_m: proximal joint to distal joint (for the HAT: hip to shoulders), m.
        mass_kg: kg.
        com_from_proximal_m: along the segment from its proximal joint (shank: the
            ankle; thigh: the knee; HAT: the hip), m.
        inertia_about_com_kgm2: about the axis normal to the sagittal plane, kg·m².
        inertia_longitudinal_kgm2: about the segment's own long axis, kg·m² (only to
            make the 3-D inertia tensor physical; it does not enter planar dynamics).
    """

    length_m: float
    mass_kg: float
    com_from_proximal_m: float
    inertia_about_com_kgm2: float
    inertia_longitudinal_kgm2: float = 0.0


@dataclass(frozen=True)
class LumpingOptions:
    """How de Leva's segments are lumped into three links (see the module docstring)."""

    radius_column: Literal["transverse", "sagittal"] = "transverse"
    arms_com_below_shoulder: float = 0.35
    ankle_from_heel: float = 0.25
    ankle_height_per_stature: float = 0.039


@dataclass(frozen=True)
class FootGeometry:
    """The feet under the ankle, in the ground frame's x (forward) and y (up), m.

    Attributes:
        heel_m: the heel's distance behind the ankle (> 0).
        toe_m: the toe tip's distance in front of the ankle (> 0).
        ankle_height_m: the ankle joint centre's height above the floor.
        com_x_m: the feet's centre of mass, horizontally from the ankle (forward +).
    """

    heel_m: float
    toe_m: float
    ankle_height_m: float
    com_x_m: float

    @property
    def length_m(self) -> float:
        return self.heel_m + self.toe_m


@dataclass(frozen=True)
class Subject:
    """A person: body mass, stature, sex, and optional per-segment overrides.

    Attributes:
        mass_kg: body mass, kg, within 20–250 (see :meth:`check`).
        height_m: stature, m, within 1.0–2.3.
        sex: ``"male"`` or ``"female"`` (selects de Leva's table).
        overrides: per segment (``"shank"``, ``"thigh"``, ``"hat"``) a mapping of
            :class:`Segment` field names to values that replace de Leva's.
        age_years: age, 18-100, or ``None`` (unknown: the strength model then uses its
            18-25 group); selects the age group of :mod:`sitstand.body.strength`.
        strength: per joint (``"ankle"``, ``"knee"``, ``"hip"``) a factor in (0, 2] that
            multiplies that joint's capacity (both directions); a joint left out is 1.0,
            e.g. ``{"knee": 0.5}`` for knees at half strength. See
            :meth:`strength_factor`.
    """

    mass_kg: float = 70.0
    height_m: float = 1.75
    sex: Sex = "male"
    overrides: dict[str, dict[str, float]] = field(default_factory=dict)
    age_years: float | None = None
    strength: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.check()

    def check(self, where: str = "subject") -> None:
        """Refuse an implausible person (bounds: :mod:`sitstand.io.inputs`).

        Body mass within :data:`~sitstand.io.inputs.MASS_RANGE_KG`, stature within
        :data:`~sitstand.io.inputs.HEIGHT_RANGE_M`; explicit segment values positive and
        finite, the three links (explicit values, de Leva's for the rest) weighing at most
        the body mass, each explicit length within
        :data:`~sitstand.io.inputs.SEGMENT_LENGTH_FACTOR` of de Leva's for this stature
        and sex, each CoM on its segment and each radius of gyration at most its length.
        """
        from sitstand.io.inputs import (
            HEIGHT_RANGE_M,
            MASS_RANGE_KG,
            SEGMENT_LENGTH_FACTOR,
            within,
        )

        within(self.mass_kg, *MASS_RANGE_KG, f"{where}.mass_kg", "kg")
        within(self.height_m, *HEIGHT_RANGE_M, f"{where}.height_m", "m")
        if self.sex not in ("male", "female"):
            raise InputError(f"{where}.sex: must be 'male' or 'female', got {self.sex!r}")
        for name, values in self.overrides.items():
            if name not in SEGMENTS:
                raise InputError(
                    f"{where}.segments.{name}: unknown segment (use {', '.join(SEGMENTS)})"
                )
            for key, value in values.items():
                w = f"{where}.segments.{name}.{key}"
                if key not in OVERRIDE_KEYS:
                    raise InputError(f"{w}: unknown key (use {', '.join(OVERRIDE_KEYS)})")
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise InputError(f"{w}: must be a number, got {value!r}")
                if not (np.isfinite(value) and value > 0):
                    raise InputError(f"{w}: must be a finite number > 0, got {value}")
        if self.age_years is not None and not (18.0 <= self.age_years <= 100.0):
            raise InputError(f"subject.age_years: must be within 18-100, got {self.age_years}")
        for joint, factor in self.strength.items():
            if joint not in STRENGTH_JOINTS:
                raise InputError(f"subject.strength.{joint}: unknown joint (use {STRENGTH_JOINTS})")
            if not (0.0 < factor <= 2.0):
                raise InputError(f"subject.strength.{joint}: must be in (0, 2], got {factor}")
        if not self.overrides:
            return
        plain = three_link_body(replace(self, overrides={}))
        body = apply_overrides(plain, self.overrides)
        low, high = SEGMENT_LENGTH_FACTOR
        for name in SEGMENTS:
            seg, ref = getattr(body, name), getattr(plain, name)
            w = f"{where}.segments.{name}"
            given = self.overrides.get(name, {})
            fits = low * ref.length_m <= seg.length_m <= high * ref.length_m
            if "length_m" in given and not fits:
                raise InputError(
                    f"{w}.length_m: {seg.length_m:g} m is not within {low:g}-{high:g} times "
                    f"de Leva's {ref.length_m:.3f} m for {self.height_m:g} m ({self.sex})"
                )
            moved = "com_from_proximal_m" in given or "length_m" in given
            if moved and not seg.com_from_proximal_m < seg.length_m:
                raise InputError(
                    f"{w}.com_from_proximal_m: {seg.com_from_proximal_m:g} m is not on the "
                    f"segment (length {seg.length_m:.3f} m)"
                )
            inertia = "inertia_about_com_kgm2" in given
            if inertia and seg.inertia_about_com_kgm2 > seg.mass_kg * seg.length_m**2:
                raise InputError(
                    f"{w}.inertia_about_com_kgm2: {seg.inertia_about_com_kgm2:g} kg m^2 exceeds "
                    f"mass x length^2 = {seg.mass_kg * seg.length_m**2:.3g} (a radius of "
                    "gyration longer than the segment)"
                )
        links = body.shank.mass_kg + body.thigh.mass_kg + body.hat.mass_kg
        if links > self.mass_kg:
            explicit = [n for n in SEGMENTS if "mass_kg" in self.overrides.get(n, {})]
            w = f"{where}.segments.{explicit[0]}.mass_kg" if explicit else f"{where}.mass_kg"
            raise InputError(
                f"{w}: the segments weigh {links:.4g} kg (shank {body.shank.mass_kg:.3g}, "
                f"thigh {body.thigh.mass_kg:.3g}, hat {body.hat.mass_kg:.3g}), more than the "
                f"body mass {self.mass_kg:g} kg"
            )

    def strength_factor(self, joint: str) -> float:
        """The strength factor of one joint (1.0 unless :attr:`strength` sets it)."""
        if joint not in STRENGTH_JOINTS:
            raise InputError(f"subject.strength.{joint}: unknown joint (use {STRENGTH_JOINTS})")
        return float(self.strength.get(joint, 1.0))


@dataclass(frozen=True)
class ThreeLinkBody:
    """The lumped segments of one subject, and what the chain leaves out.

    Attributes:
        shank, thigh, hat: the three links.
        feet_mass_kg: both feet, kg (not in the chain).
        foot: where the feet are under the ankle (the centre of pressure's support).
    """

    shank: Segment
    thigh: Segment
    hat: Segment
    feet_mass_kg: float
    foot: FootGeometry

    @property
    def foot_length_m(self) -> float:
        """Heel to toe tip, m."""
        return self.foot.length_m

    @property
    def mass_kg(self) -> float:
        """Mass of the three links (the body less the feet), kg."""
        return self.shank.mass_kg + self.thigh.mass_kg + self.hat.mass_kg

    @property
    def weight_N(self) -> float:
        """The whole body's weight, feet included, N."""
        return (self.mass_kg + self.feet_mass_kg) * GRAVITY


def _radius(options: LumpingOptions, r_sag: float, r_trans: float) -> float:
    return r_trans if options.radius_column == "transverse" else r_sag


def three_link_body(subject: Subject, options: LumpingOptions | None = None) -> ThreeLinkBody:
    """Lump de Leva's segments into the study's three links for one subject."""
    opt = options or LumpingOptions()
    sex, M = subject.sex, subject.mass_kg
    scale = subject.height_m / REFERENCE_STATURE_M[sex]

    def leg(key: str) -> Segment:
        r = row(sex, key)
        L = r.length_m * scale
        m = 2 * r.mass_fraction * M
        # The table's CoM is from the proximal (upper) end; our links run distal -> proximal.
        return Segment(
            length_m=L,
            mass_kg=m,
            com_from_proximal_m=(1 - r.com_fraction) * L,
            inertia_about_com_kgm2=m * (_radius(opt, r.r_sagittal, r.r_transverse) * L) ** 2,
            inertia_longitudinal_kgm2=m * (r.r_longitudinal * L) ** 2,
        )

    shank, thigh = leg("shank_ajc"), leg("thigh")

    trunk, head = row(sex, "trunk_mids"), row(sex, "head_cerv")
    L_trunk = trunk.length_m * scale
    m_trunk = trunk.mass_fraction * M
    x_trunk = (1 - trunk.com_fraction) * L_trunk  # from the hip
    I_trunk = m_trunk * (_radius(opt, trunk.r_sagittal, trunk.r_transverse) * L_trunk) ** 2
    L_head = head.length_m * scale
    m_head = head.mass_fraction * M
    x_head = L_trunk + (1 - head.com_fraction) * L_head
    I_head = m_head * (_radius(opt, head.r_sagittal, head.r_transverse) * L_head) ** 2
    m_arms = 2 * M * sum(row(sex, k).mass_fraction for k in ("upper_arm", "forearm", "hand"))
    x_arms = (1 - opt.arms_com_below_shoulder) * L_trunk
    m_hat = m_trunk + m_head + m_arms
    x_hat = (m_trunk * x_trunk + m_head * x_head + m_arms * x_arms) / m_hat
    I_hat = (
        I_trunk
        + m_trunk * (x_trunk - x_hat) ** 2
        + I_head
        + m_head * (x_head - x_hat) ** 2
        + m_arms * (x_arms - x_hat) ** 2
    )
    I_hat_long = m_trunk * (trunk.r_longitudinal * L_trunk) ** 2
    hat = Segment(L_trunk, m_hat, x_hat, I_hat, I_hat_long)

    foot = row(sex, "foot")
    L_foot = foot.length_m * scale
    heel = opt.ankle_from_heel * L_foot
    body = ThreeLinkBody(
        shank=shank,
        thigh=thigh,
        hat=hat,
        feet_mass_kg=2 * foot.mass_fraction * M,
        foot=FootGeometry(
            heel_m=heel,
            toe_m=L_foot - heel,
            ankle_height_m=opt.ankle_height_per_stature * subject.height_m,
            com_x_m=foot.com_fraction * L_foot - heel,  # de Leva's CoM is from the heel
        ),
    )
    return apply_overrides(body, subject.overrides)


def apply_overrides(body: ThreeLinkBody, overrides: dict[str, dict[str, float]]) -> ThreeLinkBody:
    """Replace de Leva's values segment by segment, key by key."""
    changes = {}
    for name, values in overrides.items():
        segment = getattr(body, name)
        for key, value in values.items():
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"subject.segments.{name}.{key}: must be >= 0, got {value}")
        changes[name] = replace(segment, **values)
    return replace(body, **changes)


def segment_link(segment: Segment) -> Link:
    """A link whose frame's x axis runs along the segment from its proximal joint."""
    I = segment.inertia_about_com_kgm2
    inertia = np.diag([segment.inertia_longitudinal_kgm2, I, I])
    return Link(segment.mass_kg, np.array([segment.com_from_proximal_m, 0.0, 0.0]), inertia)


def human_chain(body: ThreeLinkBody, name: str = "human-3r") -> Chain:
    """The study's 3R chain (Table 3.1): ankle, knee, hip; end frame at the shoulders.

    Joint angles: θ1 = shank from the ground's x axis (forward), θ2 = knee, θ3 = hip,
    both relative (DH); standing upright is (π/2, 0, 0).
    """
    joints = (
        Joint("ankle", JointType.REVOLUTE, link=segment_link(body.shank)),
        Joint("knee", JointType.REVOLUTE, a=body.shank.length_m, link=segment_link(body.thigh)),
        Joint("hip", JointType.REVOLUTE, a=body.thigh.length_m, link=segment_link(body.hat)),
    )
    return Chain(name=name, joints=joints, end=EndFrame(a=body.hat.length_m))
