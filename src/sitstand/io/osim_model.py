"""OpenSim 4 model files (``.osim``) generated from a sitstand chain, without OpenSim.

The model is the chain itself, joint for joint, so that a sitstand motion plays in the
OpenSim GUI and OpenSim's inverse dynamics can be compared with ours:

* one OpenSim ``Body`` per link, its frame **equal to the chain's DH frame i** (so the
  mass, centre of mass and inertia about the centre of mass are copied unchanged);
* one ``PinJoint`` per revolute joint and one ``SliderJoint`` per prismatic joint, named
  ``<joint>_joint``, each with one ``Coordinate`` named exactly as the sitstand joint
  (``ankle``, ``knee``, ``hip``; with the device also ``shoulder``, ``device``).  The
  coordinate's value is the DH joint variable: radians (degrees in a ``.mot`` with
  ``inDegrees=yes``) for revolute joints, metres for prismatic ones;
* gravity as in the chain ((0, -9.81, 0): y up); the ground frame is the chain's frame 0
  (at the ankle);
* with ``feet=`` (:class:`sitstand.dynamics.ground.Feet`), a body ``foot`` **welded to the
  ground** at the ankle (``foot_weld``, a ``WeldJoint``) and the ankle's ``PinJoint``
  hung from it.  sitstand's feet are not links of the chain: they rest on the floor, and
  the ground reaction is that of the feet (the ankle's reaction plus the feet's weight,
  :mod:`sitstand.dynamics.ground`).  So the foot is the chain's fixed base, with the feet's
  mass at their centre of mass (``com_x_m`` in front of the ankle; its height does not
  matter for a body at rest, it is put halfway down to the floor) and no rotational
  inertia (it never turns).  The feet's ground reaction is applied to that body (see
  :mod:`sitstand.report.opensim_export`); being inboard of the ankle it does not enter the
  ankle's moment, which is then the moment the feet exert on the shank, as sitstand's.
  The weld carries the reaction; with a planar joint in its place the foot's residuals
  vanish when the reaction is right (``tests/test_opensim_roundtrip.py``);
* each coordinate's ``range`` is the given ``ranges`` (the scenario's joint limits), else
  ±2π rad (±2 m for a slider), widened to hold the default value.

How a modified-DH row becomes an OpenSim joint (Craig:
``T = Rot_x(alpha) · Trans_x(a) · Rot_z(theta0 [+ q]) · Trans_z(d0 [+ q])``, q adding to
theta for a revolute joint and to d for a prismatic one):

* ``Rot_x`` and ``Trans_x`` commute, so the parent offset frame sits at ``(a, 0, 0)`` in
  the previous body, oriented ``Rot_x(alpha) · Rot_z(theta0)`` (XYZ body-fixed angles
  ``(alpha, 0, theta0)``);
* a ``PinJoint`` turns about the z axis of its frames, as DH does; the constant offset
  ``d0`` becomes the child offset frame at ``(0, 0, -d0)`` in the child body;
* a ``SliderJoint`` slides along the x axis of its frames, so both offset frames carry
  an extra ``Rot_y(-pi/2)`` (which maps x onto z): the slide then runs along the DH z
  axis, and ``d0`` again goes into the child offset frame.

The device (thesis Table 4.1, the human+device six-bar) adds two bodies: a sleeve pinned
at the shoulders (row 4: ``a = l34``, the HAT's length, revolute ``shoulder``) and a rod
sliding in it (row 5: ``alpha = -pi/2``, prismatic ``device``; because of that twist the
slide runs along the sleeve frame's y axis).  Frame 5's origin is the rod's tip, ``d5``
from the shoulder; a ``PointConstraint`` pins it to its point on the ground.  OpenSim's
inverse dynamics ignores constraint forces (its multipliers are taken as zero), so its
generalised forces are those of the open five-link chain, plus whatever external loads
are given; see ``tests/test_osim_export.py`` for how the loop's force is compared.
Any other closed chain is written with ``loops=`` (cut joints as ``PointConstraint``s):
pass a ``ClosedChain``'s ``.chain`` and ``.loops``.

Bodies are drawn as ellipsoids from each frame's origin to the next joint (or, where
there is none, through the centre of mass); that is for the GUI only.

For OpenSim's InverseDynamicsTool to reproduce our torques, the ``.mot`` must be sampled
densely and should extend past the analysed window: the tool differentiates splines
fitted to the samples, and their end conditions are wrong for a motion that still
accelerates at its ends (measured on a 2 s rise at 100 Hz: 1.3 N·m at the last sample
without extra samples, 3e-7 N·m with 0.25 s of them; see :mod:`.opensim_check`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.dynamics.ground import Feet
from sitstand.errors import InputError
from sitstand.mechanism.chain import Chain, Joint, JointType, Link, validate
from sitstand.mechanism.kinematics import numeric_frames

OSIM_VERSION = "40000"
"""The document version written (OpenSim 4.0 layout; read by every 4.x)."""

SHOULDER = "shoulder"
DEVICE = "device"
FOOT = "foot"
"""The feet's body, welded to the ground at the ankle by the joint ``FOOT_WELD``."""
FOOT_WELD = "foot_weld"


@dataclass(frozen=True)
class DeviceSpec:
    """The assistive device of the six-bar: a sleeve at the shoulders and a sliding rod.

    Attributes:
        ground_point: shape (3,), m, ground frame: where the rod's tip is pinned.
        sleeve: inertial data of body 4, in frame 4 (origin at the shoulders, y axis
            along the device towards the tip).
        rod: inertial data of body 5, in frame 5 (origin at the tip, z axis along the
            device pointing away from the shoulders; the rod lies along -z).

    (:mod:`sitstand.mechanism.human_device` builds the same five DH rows with slender
    rods for the two parts; its ``ClosedChain`` can be written with ``loops=`` instead.)
    """

    ground_point: Any
    sleeve: Link = field(default_factory=lambda: Link(mass=0.0))
    rod: Link = field(default_factory=lambda: Link(mass=0.0))


def six_bar_chain(human: Chain, device: DeviceSpec) -> Chain:
    """The human chain extended by the device's two rows (Table 4.1) as an open chain.

    Row 4 (``shoulder``, revolute) takes the human's end frame (the shoulders) as its
    fixed part; row 5 (``device``, prismatic) has ``alpha = -pi/2``.  Joint variables are
    ``(theta1, theta2, theta3, theta4, d5)``; the loop closes when frame 5's origin is at
    ``device.ground_point``.  The result has no end frame.
    """
    if human.end is None:
        raise InputError(f"{human.name}: chain has no end frame (the shoulders) for the device")
    end = human.end
    shoulder = Joint(
        SHOULDER, JointType.REVOLUTE, alpha=end.alpha, a=end.a, d=end.d, theta=end.theta,
        link=device.sleeve,
    )
    slide = Joint(DEVICE, JointType.PRISMATIC, alpha=-math.pi / 2, link=device.rod)
    return Chain(
        name=f"{human.name}+device", joints=human.joints + (shoulder, slide),
        gravity=human.gravity, end=None,
    )


def device_closure(
    human: Chain, device: DeviceSpec, q_human: Sequence[float] | np.ndarray
) -> tuple[float, float]:
    """The device's coordinates ``(theta4 rad, d5 m)`` that close the loop at a human pose.

    Planar: the shoulders, the ground point and the sleeve's y axis lie in one plane
    normal to the shoulder axis (as for the sagittal six-bar).
    """
    chain = six_bar_chain(human, device)
    q = np.concatenate([np.asarray(q_human, dtype=float), [0.0, 0.0]])
    frame = numeric_frames(chain, q)[3]
    R, p = frame.R, frame.p
    w = R.T @ (np.asarray(device.ground_point, dtype=float) - p)
    # Rot_z(theta4) maps frame 4's y axis to (-sin, cos, 0); it must point along w.
    return math.atan2(-w[0], w[1]), float(math.hypot(w[0], w[1]))


# --- XML -------------------------------------------------------------------------------

@dataclass(frozen=True)
class PinToPoint:
    """A cut joint written as an OpenSim ``PointConstraint``.

    The same fields as :class:`sitstand.mechanism.loop.LoopClosure` (whose objects can
    be passed directly): a point of one link held at a ground point or at a point of
    another link.  OpenSim's constraint holds all three components; for a planar loop
    the out-of-plane one holds anyway (it is redundant, which Simbody accepts).

    Attributes:
        link: name of the joint whose link carries the point.
        point: shape (3,), m, in that link's frame.
        ground: shape (3,), m: the ground point, or the point in ``other``'s frame.
        other: name of a second joint of the chain (its link), or None for the ground.
        name: the constraint's name.
    """

    link: str
    point: Any = field(default_factory=lambda: np.zeros(3))
    ground: Any = field(default_factory=lambda: np.zeros(3))
    other: str | None = None
    name: str = "loop"


def osim_model_xml(
    chain: Chain,
    name: str | None = None,
    device: DeviceSpec | None = None,
    default_q: Sequence[float] | np.ndarray | None = None,
    loops: Sequence[Any] = (),
    feet: Feet | None = None,
    ranges: Sequence[tuple[float, float] | None] | None = None,
) -> str:
    """The OpenSim model of a chain (and optionally the device) as ``.osim`` XML text.

    Args:
        chain: an open chain pinned at the ground (the human: ``human_chain``; or a
            closed chain's ``.chain`` with its ``.loops``).
        name: the model's name (default: the chain's).
        device: add the sleeve, the rod and the tip's ``PointConstraint`` (the six-bar
            of :func:`six_bar_chain`).
        default_q: the pose the model opens in, one value per chain joint (rad / m);
            with a device, the device's two coordinates are solved from it
            (:func:`device_closure`).  Default: all zeros.  With ``loops`` it should
            close them (OpenSim assembles the model to the nearest closed pose).
        loops: cut joints (:class:`PinToPoint` or ``LoopClosure`` objects) written as
            ``PointConstraint``s.
        feet: add the body ``foot`` welded to the ground at the ankle, the chain hung
            from it (mass ``feet.mass_kg`` kg; see the module docstring).
        ranges: per coordinate (chain joints first, then the device's two) its
            ``(low, high)`` range, rad (m for a slider), or None for the default ±2π
            (±2 m); fewer entries than coordinates leave the rest at the default.

    Returns:
        the XML document (UTF-8 text).
    """
    validate(chain, source=chain.name)
    q0 = np.zeros(chain.n) if default_q is None else np.asarray(default_q, dtype=float)
    if q0.shape != (chain.n,) or not np.all(np.isfinite(q0)):
        raise InputError(f"default_q: expected {chain.n} finite numbers, got {list(q0)}")
    full, closures = chain, list(loops)
    if device is not None:
        ground_point = np.asarray(device.ground_point, dtype=float)
        if ground_point.shape != (3,) or not np.all(np.isfinite(ground_point)):
            raise InputError("device.ground_point: must be 3 finite numbers (m)")
        full = six_bar_chain(chain, device)
        validate(full, source=full.name)
        q0 = np.concatenate([q0, device_closure(chain, device, q0)])
        closures.append(PinToPoint(DEVICE, np.zeros(3), ground_point, None, "device_tip"))
    names = [_body_name(j) for j in full.joints]
    if len(set(names + ([FOOT] if feet is not None else []))) != len(names) + (feet is not None):
        raise InputError(f"{chain.name}: body names are not unique: {names}")
    limits = _ranges(full, ranges)

    doc = ET.Element("OpenSimDocument", Version=OSIM_VERSION)
    model = _sub(doc, "Model", name=name or chain.name)
    _text(model, "credits", "Generated by sitstand.io.osim_model from a modified-DH chain")
    _text(model, "publications", "")
    _text(model, "length_units", "meters")
    _text(model, "force_units", "N")
    _text(model, "gravity", _vec(chain.gravity))
    ground = _sub(model, "Ground", name="ground")
    _frame_geometry(ground, 0.2)

    bodies = _sub(_sub(model, "BodySet", name="bodyset"), "objects")
    if feet is not None:
        _foot_body(bodies, feet)
    for i, joint in enumerate(full.joints):
        _body(bodies, names[i], joint.link, _segment_vector(full, i))

    joints = _sub(_sub(model, "JointSet", name="jointset"), "objects")
    base = "/ground"
    if feet is not None:
        _weld(joints, FOOT_WELD, "/ground", f"/bodyset/{FOOT}")
        base = f"/bodyset/{FOOT}"
    for i, joint in enumerate(full.joints):
        parent = base if i == 0 else f"/bodyset/{names[i - 1]}"
        _joint(joints, joint, parent, f"/bodyset/{names[i]}", float(q0[i]), limits[i])

    constraints = _sub(_sub(model, "ConstraintSet", name="constraintset"), "objects")
    for k, loop in enumerate(closures):
        _point_constraint(constraints, full, names, loop, k)
    _sub(_sub(model, "ForceSet", name="forceset"), "objects")
    ET.indent(doc, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(doc, encoding="unicode") + "\n"


def write_osim(
    path: str | Path,
    chain: Chain,
    name: str | None = None,
    device: DeviceSpec | None = None,
    default_q: Sequence[float] | np.ndarray | None = None,
    loops: Sequence[Any] = (),
    feet: Feet | None = None,
    ranges: Sequence[tuple[float, float] | None] | None = None,
) -> Path:
    """Write :func:`osim_model_xml` to ``path`` (a ``.osim`` file); returns the path."""
    path = Path(path)
    text = osim_model_xml(chain, name=name, device=device, default_q=default_q, loops=loops,
                          feet=feet, ranges=ranges)
    path.write_text(text)
    return path


# --- pieces ----------------------------------------------------------------------------

_BODY_NAMES = {"ankle": "shank", "knee": "thigh", "hip": "hat", SHOULDER: "sleeve", DEVICE: "rod"}


def _body_name(joint: Joint) -> str:
    """The body a joint moves: the study's segment names, else ``<joint>_link``."""
    return _BODY_NAMES.get(joint.name, f"{joint.name}_link")


def _sub(parent: ET.Element, tag: str, **attrs: str) -> ET.Element:
    return ET.SubElement(parent, tag, attrs)


def _text(parent: ET.Element, tag: str, text: str) -> ET.Element:
    e = ET.SubElement(parent, tag)
    e.text = text
    return e


def _num(x: Any) -> str:
    return repr(float(x))  # shortest text that reads back to the same double


def _vec(v: Any) -> str:
    return " ".join(_num(x) for x in np.asarray(v, dtype=float).ravel())


def _frame_geometry(parent: ET.Element, scale: float) -> None:
    g = _sub(parent, "FrameGeometry", name="frame_geometry")
    _text(g, "socket_frame", "..")
    _text(g, "scale_factors", _vec([scale] * 3))


def _body(parent: ET.Element, name: str, link: Link, segment: np.ndarray) -> None:
    b = _sub(parent, "Body", name=name)
    _frame_geometry(b, 0.1)
    length = float(np.linalg.norm(segment))
    if length > 1e-9:
        # The drawing: an ellipsoid along the segment, on a frame at its midpoint.
        components = _sub(b, "components")
        f = _sub(components, "PhysicalOffsetFrame", name=f"{name}_geometry_frame")
        _text(f, "socket_parent", "..")
        _text(f, "translation", _vec(segment / 2))
        _text(f, "orientation", _vec(_xyz_angles_aligning_x(segment / length)))
        geometry = _sub(f, "attached_geometry")
        e = _sub(geometry, "Ellipsoid", name=f"{name}_geometry")
        _text(e, "socket_frame", "..")
        _text(e, "radii", _vec([length / 2, 0.04, 0.04]))
    I = np.asarray(link.inertia, dtype=float)
    _text(b, "mass", _num(link.mass))
    _text(b, "mass_center", _vec(link.com))
    _text(b, "inertia", _vec([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))


def _ranges(
    chain: Chain, ranges: Sequence[tuple[float, float] | None] | None
) -> list[tuple[float, float]]:
    """Every coordinate's (low, high): as given, else ±2π rad / ±2 m."""
    given = list(ranges or ())
    if len(given) > chain.n:
        raise InputError(f"ranges: {len(given)} entries for {chain.n} coordinates")
    out = []
    for i, joint in enumerate(chain.joints):
        default = (-2 * math.pi, 2 * math.pi) if joint.is_revolute else (-2.0, 2.0)
        pair = given[i] if i < len(given) and given[i] is not None else default
        low, high = (float(x) for x in pair)  # type: ignore[union-attr]
        if not (math.isfinite(low) and math.isfinite(high) and low < high):
            raise InputError(f"ranges.{joint.name}: expected finite low < high, got {pair}")
        out.append((low, high))
    return out


def _joint(
    parent: ET.Element, joint: Joint, parent_path: str, child_path: str, q0: float,
    limits: tuple[float, float],
) -> None:
    revolute = joint.type is JointType.REVOLUTE
    j = _sub(parent, "PinJoint" if revolute else "SliderJoint", name=f"{joint.name}_joint")
    _text(j, "socket_parent_frame", "parent_offset")
    _text(j, "socket_child_frame", "child_offset")
    c = _sub(_sub(j, "coordinates"), "Coordinate", name=joint.name)
    _text(c, "default_value", _num(q0))
    low, high = limits
    _text(c, "range", _vec([min(low, q0), max(high, q0)]))
    _text(c, "clamped", "false")
    _text(c, "locked", "false")
    frames = _sub(j, "frames")
    alpha, a, d0, theta0 = (float(x) for x in (joint.alpha, joint.a, joint.d, joint.theta))
    # Parent side: Rot_x(alpha)·Trans_x(a)·Rot_z(theta0) (Rot_x and Trans_x commute); a
    # slider also turns x onto z (Rot_y(-pi/2)) so that it slides along the DH z axis.
    R_parent = _rot_x(alpha) @ _rot_z(theta0)
    R_slide = np.eye(3) if revolute else _rot_y(-math.pi / 2)
    _offset_frame(frames, "parent_offset", parent_path, [a, 0.0, 0.0], R_parent @ R_slide)
    # Child side: the constant offset d0 along z, then the same x-onto-z turn.
    _offset_frame(frames, "child_offset", child_path, [0.0, 0.0, -d0], R_slide)


def _weld(parent: ET.Element, name: str, parent_path: str, child_path: str) -> None:
    """A ``WeldJoint`` whose two frames coincide (the child's frame is the parent's)."""
    j = _sub(parent, "WeldJoint", name=name)
    _text(j, "socket_parent_frame", "parent_offset")
    _text(j, "socket_child_frame", "child_offset")
    frames = _sub(j, "frames")
    _offset_frame(frames, "parent_offset", parent_path, np.zeros(3), np.eye(3))
    _offset_frame(frames, "child_offset", child_path, np.zeros(3), np.eye(3))


def _foot_body(parent: ET.Element, feet: Feet) -> None:
    """The feet: frame at the ankle (the ground's), drawn from heel to toe on the floor."""
    for label, value in (("mass_kg", feet.mass_kg), ("com_x_m", feet.com_x_m),
                         ("ankle_height_m", feet.ankle_height_m), ("heel_m", feet.heel_m),
                         ("toe_m", feet.toe_m)):
        if not math.isfinite(float(value)):
            raise InputError(f"feet.{label}: must be a finite number, got {value}")
    if feet.mass_kg < 0:
        raise InputError(f"feet.mass_kg: must be >= 0, got {feet.mass_kg}")
    h = float(feet.ankle_height_m)
    b = _sub(parent, "Body", name=FOOT)
    _frame_geometry(b, 0.1)
    length = float(feet.heel_m + feet.toe_m)
    if length > 1e-9:
        components = _sub(b, "components")
        f = _sub(components, "PhysicalOffsetFrame", name=f"{FOOT}_geometry_frame")
        _text(f, "socket_parent", "..")
        _text(f, "translation", _vec([(feet.toe_m - feet.heel_m) / 2, -h / 2, 0.0]))
        _text(f, "orientation", _vec(np.zeros(3)))
        geometry = _sub(f, "attached_geometry")
        e = _sub(geometry, "Ellipsoid", name=f"{FOOT}_geometry")
        _text(e, "socket_frame", "..")
        _text(e, "radii", _vec([length / 2, max(h / 2, 0.01), 0.04]))
    _text(b, "mass", _num(feet.mass_kg))
    # at rest: the centre of mass's height and the inertia never matter
    _text(b, "mass_center", _vec([feet.com_x_m, -h / 2, 0.0]))
    _text(b, "inertia", _vec(np.zeros(6)))


def _offset_frame(
    parent: ET.Element, name: str, socket: str, translation: Any, R: np.ndarray
) -> None:
    f = _sub(parent, "PhysicalOffsetFrame", name=name)
    _text(f, "socket_parent", socket)
    _text(f, "translation", _vec(translation))
    _text(f, "orientation", _vec(_xyz_angles(R)))


def _segment_vector(chain: Chain, i: int) -> np.ndarray:
    """What to draw for body i, in its frame: from its origin to the next joint's.

    Where the next joint sits at the origin (the device's sleeve, whose slider starts at
    the shoulder) or there is none (the rod), draw a uniform bar through the centre of
    mass instead: from the origin to twice the centre of mass.
    """
    nxt = chain.joints[i + 1] if i + 1 < chain.n else chain.end
    vector = np.zeros(3)
    if nxt is not None:
        alpha, a, d = float(nxt.alpha), float(nxt.a), float(nxt.d)
        vector = np.array([a, -math.sin(alpha) * d, math.cos(alpha) * d])
    if np.linalg.norm(vector) < 1e-9:
        vector = 2 * np.asarray(chain.joints[i].link.com, dtype=float)
    return vector


def _point_constraint(
    parent: ET.Element, chain: Chain, names: list[str], loop: Any, k: int
) -> None:
    label = str(getattr(loop, "name", "") or f"loop{k}")
    try:
        body = names[chain.index(loop.link)]
        other = None if loop.other is None else names[chain.index(loop.other)]
    except KeyError as exc:
        raise InputError(f"loops.{label}: {exc.args[0]}") from None
    point, ground = (np.asarray(x, dtype=float) for x in (loop.point, loop.ground))
    if point.shape != (3,) or ground.shape != (3,):
        raise InputError(f"loops.{label}: point and ground must be 3 numbers each (m)")
    c = _sub(parent, "PointConstraint", name=f"{label.replace('-', '_')}_on_"
             f"{'ground' if other is None else other}")
    _text(c, "socket_body_1", "/ground" if other is None else f"/bodyset/{other}")
    _text(c, "socket_body_2", f"/bodyset/{body}")
    _text(c, "location_body_1", _vec(ground))
    _text(c, "location_body_2", _vec(point))


def _rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _xyz_angles(R: np.ndarray) -> np.ndarray:
    """Body-fixed X-Y-Z angles (OpenSim's ``orientation``): R = Rx(a)·Ry(b)·Rz(c)."""
    b = math.asin(max(-1.0, min(1.0, R[0, 2])))
    a = math.atan2(-R[1, 2], R[2, 2])
    c = math.atan2(-R[0, 1], R[0, 0])
    angles = np.array([a, b, c])
    return np.where(np.abs(angles) < 1e-15, 0.0, angles)


def _xyz_angles_aligning_x(u: np.ndarray) -> np.ndarray:
    """Angles of a rotation that takes the x axis onto the unit vector u."""
    x = np.array([1.0, 0.0, 0.0])
    axis = np.cross(x, u)
    s, c = float(np.linalg.norm(axis)), float(np.dot(x, u))
    if s < 1e-12:
        return np.zeros(3) if c > 0 else np.array([0.0, 0.0, math.pi])
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    R = np.eye(3) + s * K + (1 - c) * K @ K
    return _xyz_angles(R)


__all__ = [
    "DEVICE",
    "FOOT",
    "FOOT_WELD",
    "SHOULDER",
    "DeviceSpec",
    "PinToPoint",
    "device_closure",
    "osim_model_xml",
    "six_bar_chain",
    "write_osim",
]
