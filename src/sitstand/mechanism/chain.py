"""Serial chains described by modified Denavit–Hartenberg parameters (Craig).

A chain is plain data, in the manner of Pinocchio's ``Model`` and Featherstone's
``spatial_v2``: joints ordered from the ground, each carrying the link it moves.
Algorithms (kinematics, dynamics) are free functions elsewhere that take a chain.

Conventions (Craig, *Introduction to Robotics*, modified DH):

* frame ``i`` is reached from frame ``i-1`` by
  ``Rot_x(alpha) · Trans_x(a) · Rot_z(theta_i) · Trans_z(d_i)``,
  where ``alpha = alpha_{i-1}`` and ``a = a_{i-1}`` belong to the *previous* axis;
* for a revolute joint the joint variable adds to ``theta``; for a prismatic joint it
  adds to ``d``; the stored ``theta``/``d`` are constant offsets;
* link ``i`` is rigidly attached to frame ``i``; its centre of mass and its inertia
  about the centre of mass are expressed in frame ``i``.

Every numeric field may also hold a CasADi symbol (see :func:`symbolic_copy`), which is
how a compiled function takes a subject's masses and lengths as parameters rather than
baking them in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any

import numpy as np

Scalar = Any  # float, or a casadi.SX / casadi.MX scalar
"""A number, or a CasADi scalar expression standing for one."""


class JointType(StrEnum):
    """The two one-degree-of-freedom lower pairs."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


@dataclass(frozen=True)
class Link:
    """Inertial data of the body a joint moves.

    Attributes:
        mass: kg, ≥ 0.
        com: centre of mass, shape (3,), m, in the joint's own frame.
        inertia: shape (3, 3), kg·m², about the centre of mass, axes of the joint's frame.
    """

    mass: Scalar
    com: Any = field(default_factory=lambda: np.zeros(3))
    inertia: Any = field(default_factory=lambda: np.zeros((3, 3)))


@dataclass(frozen=True)
class Joint:
    """One modified-DH row and the link it carries.

    Attributes:
        name: unique within the chain (``"ankle"``, ``"knee"`` …).
        type: revolute or prismatic.
        alpha: alpha_{i-1}, rad, twist of the previous axis.
        a: a_{i-1}, m, length of the previous common normal.
        d: d_i, m, offset along this axis (the variable itself adds to it if prismatic).
        theta: theta_i, rad, angle about this axis (the variable adds to it if revolute).
        link: the body rigidly attached to this joint's frame.
    """

    name: str
    type: JointType
    alpha: Scalar = 0.0
    a: Scalar = 0.0
    d: Scalar = 0.0
    theta: Scalar = 0.0
    link: Link = field(default_factory=lambda: Link(mass=0.0))

    @property
    def is_revolute(self) -> bool:
        return self.type is JointType.REVOLUTE


@dataclass(frozen=True)
class EndFrame:
    """A fixed frame after the last joint (a tool frame, Table 3.1's row 4).

    Same meaning of the four numbers as in :class:`Joint`, none of them variable.
    """

    alpha: Scalar = 0.0
    a: Scalar = 0.0
    d: Scalar = 0.0
    theta: Scalar = 0.0


GRAVITY = 9.81
"""Standard gravity, m/s²: the one value of the program (the model files' ``gravity``,
the chain's default, body weights, the strength model's ``c1·m·g·h``)."""


@dataclass(frozen=True)
class Chain:
    """An open serial chain pinned to the ground at its first joint.

    Attributes:
        name: a label.
        joints: ordered from the ground outwards; joint ``i`` moves link ``i``.
        gravity: shape (3,), m/s², in the ground frame (default (0, -9.81, 0): y is up).
        end: optional fixed end frame.
    """

    name: str
    joints: tuple[Joint, ...]
    gravity: Any = field(default_factory=lambda: np.array([0.0, -GRAVITY, 0.0]))
    end: EndFrame | None = None

    @property
    def n(self) -> int:
        """Number of joints (= degrees of freedom of the open chain)."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def index(self, joint_name: str) -> int:
        """Position of a joint in the chain, by name; KeyError if absent."""
        for i, joint in enumerate(self.joints):
            if joint.name == joint_name:
                return i
        raise KeyError(f"no joint named {joint_name!r} in chain {self.name!r}")

    @property
    def total_mass(self) -> Scalar:
        total: Scalar = 0.0
        for joint in self.joints:
            total = total + joint.link.mass
        return total


# --- parameters as a flat vector ------------------------------------------------------

PARAMETERS_PER_JOINT = 4 + 1 + 3 + 6
"""alpha, a, d, theta, mass, com (3), inertia (xx, yy, zz, xy, xz, yz)."""


def parameter_vector(chain: Chain) -> np.ndarray:
    """All numbers of a chain (DH rows, inertial data, gravity, end frame) in one vector.

    Returns:
        shape (14·n + 3 + 4,): per joint ``alpha, a, d, theta, mass, com_x, com_y, com_z,
        Ixx, Iyy, Izz, Ixy, Ixz, Iyz``; then gravity (3); then the end frame's
        ``alpha, a, d, theta`` (zeros if there is none).
    """
    values: list[float] = []
    for j in chain.joints:
        inertia = np.asarray(j.link.inertia, dtype=float)
        values += [j.alpha, j.a, j.d, j.theta, j.link.mass]
        values += list(np.asarray(j.link.com, dtype=float))
        values += [inertia[0, 0], inertia[1, 1], inertia[2, 2]]
        values += [inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    values += list(np.asarray(chain.gravity, dtype=float))
    end = chain.end or EndFrame()
    values += [end.alpha, end.a, end.d, end.theta]
    return np.asarray(values, dtype=float)


def parameter_count(n_joints: int) -> int:
    """Length of :func:`parameter_vector` for a chain of ``n_joints``."""
    return PARAMETERS_PER_JOINT * n_joints + 3 + 4


def with_parameters(chain: Chain, p: Any) -> Chain:
    """A copy of ``chain`` whose numbers are the entries of ``p`` (numbers or symbols).

    The structure (joint names and types, whether an end frame exists) is kept; ``p``
    is laid out as in :func:`parameter_vector`.
    """
    joints = []
    for i, j in enumerate(chain.joints):
        k = PARAMETERS_PER_JOINT * i
        ixx, iyy, izz, ixy, ixz, iyz = (p[k + 8 + m] for m in range(6))
        inertia = _matrix3([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        link = Link(mass=p[k + 4], com=_vector3([p[k + 5], p[k + 6], p[k + 7]]), inertia=inertia)
        joints.append(replace(j, alpha=p[k], a=p[k + 1], d=p[k + 2], theta=p[k + 3], link=link))
    k = PARAMETERS_PER_JOINT * chain.n
    gravity = _vector3([p[k], p[k + 1], p[k + 2]])
    end = EndFrame(p[k + 3], p[k + 4], p[k + 5], p[k + 6]) if chain.end is not None else None
    return Chain(name=chain.name, joints=tuple(joints), gravity=gravity, end=end)


def symbolic_copy(chain: Chain, symbol_type: Any = None) -> tuple[Chain, Any]:
    """The chain with every number replaced by a CasADi symbol.

    Returns:
        ``(chain_sym, p)`` where ``p`` is the symbol vector (shape (n_p, 1)) laid out as in
        :func:`parameter_vector`; pass ``parameter_vector(chain)`` for it at call time.
    """
    import casadi as ca

    sym = symbol_type or ca.SX
    p = sym.sym("p", parameter_count(chain.n))
    return with_parameters(chain, p), p


def _vector3(entries: list[Any]) -> Any:
    if all(isinstance(e, (int, float, np.floating)) for e in entries):
        return np.asarray(entries, dtype=float)
    import casadi as ca

    return ca.vertcat(*entries)


def _matrix3(rows: list[list[Any]]) -> Any:
    if all(isinstance(e, (int, float, np.floating)) for row in rows for e in row):
        return np.asarray(rows, dtype=float)
    import casadi as ca

    return ca.vertcat(*[ca.horzcat(*row) for row in rows])


def validate(chain: Chain, source: str = "chain") -> None:
    """Check a numeric chain for physical sense.

    Raises:
        sitstand.errors.InputError: naming the joint and field: a negative mass, an
            inertia that is not symmetric positive semi-definite (zero is allowed, for
            massless links), non-finite numbers, duplicate joint names.
    """
    from sitstand.errors import InputError

    seen: set[str] = set()
    for j in chain.joints:
        where = f"{source}: joint {j.name!r}"
        if j.name in seen:
            raise InputError(f"{where}: duplicate joint name")
        seen.add(j.name)
        for key in ("alpha", "a", "d", "theta"):
            value = getattr(j, key)
            if not math.isfinite(float(value)):
                raise InputError(f"{where}: {key} is not a finite number")
        mass = float(j.link.mass)
        if not math.isfinite(mass) or mass < 0:
            raise InputError(f"{where}: link.mass must be a finite number >= 0, got {mass}")
        com = np.asarray(j.link.com, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise InputError(f"{where}: link.com must be 3 finite numbers")
        inertia = np.asarray(j.link.inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise InputError(f"{where}: link.inertia must be a 3x3 matrix of finite numbers")
        if not np.allclose(inertia, inertia.T, atol=1e-12):
            raise InputError(f"{where}: link.inertia is not symmetric")
        eig = np.linalg.eigvalsh(inertia)
        if eig.min() < -1e-12:
            raise InputError(f"{where}: link.inertia is not positive semi-definite")
    gravity = np.asarray(chain.gravity, dtype=float)
    if gravity.shape != (3,) or not np.all(np.isfinite(gravity)):
        raise InputError(f"{source}: gravity must be 3 finite numbers")
