"""The shipped closed chains: the four-bar and the human + device six-bar.

**Human + device** (thesis Table 4.1, Fig. 4.2): the 3R human (ankle, knee, hip) carries
a revolute *shoulder* joint at the end of the HAT (``a = l34``, the hip-to-shoulder
length) and a prismatic *device* joint whose DH row has ``α₄ = −π/2``, so that its axis
z5 is frame 4's y axis; ``d5`` is the device's length from the shoulder (armpit) to its
tip, and the tip (origin of frame 5) is pinned to the ground point G by a revolute cut
joint. Links: ground, shank, thigh, HAT, the device's upper sleeve (moves with the
shoulder joint) and lower rod (slides along z5): six links, six one-dof joints,
mobility 3 (Grübler). Active: knee, hip, device; passive: ankle, shoulder (and the tip).

The device's two parts are slender rods (inertia m L²/12 about their centres, about
the axis normal to the sagittal plane): the sleeve hangs from the shoulder along y4 with
its centre ``sleeve_length/2`` below the armpit; the rod's centre is ``rod_length/2``
up from the tip along −z5. The sagittal-plane normal is z in frame 4 but −y in frame 5
(α₄ = −π/2 turns the frame), which is why the rod's in-plane inertia sits in I_yy.

This module must not import :mod:`sitstand.body` (same layer); it reads a
``ThreeLinkBody``-like object by its attributes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from sitstand.mechanism.chain import Chain, Joint, JointType, Link
from sitstand.mechanism.loop import ClosedChain, LoopClosure, validate_closed

if TYPE_CHECKING:  # pragma: no cover
    from sitstand.body.human import Segment, ThreeLinkBody

DEFAULT_GROUND_POINT_X_M = 0.35
"""Default device ground point: 0.35 m in front of the ankle."""


@dataclass(frozen=True)
class DeviceParts:
    """Inertial data and stroke of the telescoping device.

    Attributes:
        sleeve_mass_kg: upper sleeve (attached at the armpit), kg.
        sleeve_length_m: its length from the armpit, m.
        rod_mass_kg: lower rod (touches the ground), kg.
        rod_length_m: its length from the tip, m.
        min_length_m, max_length_m: the shoulder-to-tip length range (stroke), m; a pose
            needing a length outside it cannot close the loop.
    """

    sleeve_mass_kg: float = 0.6
    sleeve_length_m: float = 0.5
    rod_mass_kg: float = 0.4
    rod_length_m: float = 0.6
    min_length_m: float = 0.5
    max_length_m: float = 1.6


def _rod_inertia(mass: float, length: float) -> float:
    return mass * length**2 / 12.0


def _segment_link(segment: Segment) -> Link:
    inertia = np.diag(
        [segment.inertia_longitudinal_kgm2, segment.inertia_about_com_kgm2,
         segment.inertia_about_com_kgm2]
    )
    return Link(segment.mass_kg, np.array([segment.com_from_proximal_m, 0.0, 0.0]), inertia)


def human_device_chain(body: ThreeLinkBody, device: DeviceParts | None = None,
                       name: str = "human-device") -> Chain:
    """The six-bar cut open at the device tip: Table 4.1's five DH rows."""
    dev = device or DeviceParts()
    I_sleeve = _rod_inertia(dev.sleeve_mass_kg, dev.sleeve_length_m)
    I_rod = _rod_inertia(dev.rod_mass_kg, dev.rod_length_m)
    sleeve = Link(dev.sleeve_mass_kg, np.array([0.0, dev.sleeve_length_m / 2, 0.0]),
                  np.diag([I_sleeve, 0.0, I_sleeve]))
    rod = Link(dev.rod_mass_kg, np.array([0.0, 0.0, -dev.rod_length_m / 2]),
               np.diag([I_rod, I_rod, 0.0]))
    joints = (
        Joint("ankle", JointType.REVOLUTE, link=_segment_link(body.shank)),
        Joint("knee", JointType.REVOLUTE, a=body.shank.length_m, link=_segment_link(body.thigh)),
        Joint("hip", JointType.REVOLUTE, a=body.thigh.length_m, link=_segment_link(body.hat)),
        Joint("shoulder", JointType.REVOLUTE, a=body.hat.length_m, link=sleeve),
        Joint("device", JointType.PRISMATIC, alpha=-math.pi / 2, link=rod),
    )
    return Chain(name=name, joints=joints)


def human_device_loop(
    body: ThreeLinkBody,
    ground_point_x: float = DEFAULT_GROUND_POINT_X_M,
    device: DeviceParts | None = None,
    active: tuple[str, ...] = ("knee", "hip", "device"),
    redundant: bool | None = None,
    name: str = "human-device",
) -> ClosedChain:
    """The human + device six-bar for any subject.

    Args:
        body: the subject's lumped segments (``sitstand.body.human.three_link_body``).
        ground_point_x: where the device's tip stands, m in front of the ankle (y = 0).
        device: the device's parts and stroke.
        active: the actuated joints; ``("ankle", "knee", "hip", "device")`` is redundant
            actuation (then ``redundant`` defaults to True).
    """
    dev = device or DeviceParts()
    if redundant is None:
        redundant = len(active) > 3
    closed = ClosedChain(
        chain=human_device_chain(body, dev, name),
        loops=(LoopClosure(link="device", point=np.zeros(3),
                           ground=np.array([ground_point_x, 0.0, 0.0]), name="device-tip"),),
        active=tuple(active),
        redundant=redundant,
        limits={"device": (dev.min_length_m, dev.max_length_m)},
        closed_form="shoulder-device",
        branch=1,
        independent=("ankle", "knee", "hip"),
        space_fixed_offsets={"shoulder": math.pi / 2},
    )
    validate_closed(closed, name)
    return closed


@dataclass(frozen=True)
class FourBarParts:
    """A planar four-bar: crank, coupler, rocker (uniform bars) and the ground link.

    Default: a Grashof crank-rocker (shortest link the crank: it turns fully).
    """

    crank_m: float = 0.10
    coupler_m: float = 0.35
    rocker_m: float = 0.30
    ground_m: float = 0.30
    crank_kg: float = 1.0
    coupler_kg: float = 2.0
    rocker_kg: float = 1.5


def fourbar_loop(parts: FourBarParts | None = None, branch: int = 1,
                 name: str = "fourbar") -> ClosedChain:
    """The four-bar as a 3R chain (crank, coupler, rocker) pinned back to the ground.

    The rocker's far end, ``(rocker_m, 0, 0)`` in frame 3, is pinned at
    ``(ground_m, 0, 0)``; the crank is actuated.
    """
    f = parts or FourBarParts()

    def bar(mass: float, length: float) -> Link:
        I = _rod_inertia(mass, length)
        return Link(mass, np.array([length / 2, 0.0, 0.0]), np.diag([0.0, I, I]))

    chain = Chain(
        name=name,
        joints=(
            Joint("crank", JointType.REVOLUTE, link=bar(f.crank_kg, f.crank_m)),
            Joint("coupler", JointType.REVOLUTE, a=f.crank_m, link=bar(f.coupler_kg, f.coupler_m)),
            Joint("rocker", JointType.REVOLUTE, a=f.coupler_m, link=bar(f.rocker_kg, f.rocker_m)),
        ),
    )
    closed = ClosedChain(
        chain=chain,
        loops=(LoopClosure(link="rocker", point=np.array([f.rocker_m, 0.0, 0.0]),
                           ground=np.array([f.ground_m, 0.0, 0.0]), name="rocker-pivot"),),
        active=("crank",),
        closed_form="four-bar",
        branch=branch,
    )
    validate_closed(closed, name)
    return closed
