"""Recursive Newton–Euler inverse dynamics with joint reactions (thesis eqs 2.13–2.22).

Craig's formulation in body-fixed frames: an outward recursion carries angular velocity,
angular acceleration and the linear acceleration of each frame origin; an inward
recursion carries the force ``f_i`` and moment ``n_i`` that link i-1 exerts on link i at
joint i. Gravity enters as an upward acceleration of the ground (``V̇_0 = -g``), so the
reactions include the weight of the links beyond the joint.

External point forces (a device pushing on a link, a loop cut open and its constraint
force applied at the cut) are accepted so that the closed-loop methods can reuse this
recursion unchanged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca

from sitstand.mechanism.chain import Chain
from sitstand.mechanism.kinematics import Frame, forward_kinematics, joint_transform


@dataclass(frozen=True)
class PointForce:
    """A force applied to a link at a point fixed in it.

    Attributes:
        link: index of the link (0-based, = joint index).
        point: shape (3,), m, in the link's frame.
        force: shape (3, 1), N, in the ground frame (a CasADi expression or numbers).
    """

    link: int
    point: Any
    force: Any


@dataclass(frozen=True)
class NewtonEulerResult:
    """Everything the recursion computes, as CasADi expressions.

    Attributes:
        tau: (n, 1) joint torques (N·m, revolute) or forces (N, prismatic), eq 2.22.
        forces: n vectors (3, 1): force on link i from link i-1 at joint i, ground frame, N.
        moments: n vectors (3, 1): moment on link i from link i-1 about the origin of
            frame i, ground frame, N·m.
        frames: the joint frames used (ground poses).
    """

    tau: Any
    forces: list[Any]
    moments: list[Any]
    frames: list[Frame]


def rnea(
    chain: Chain,
    q: Any,
    qd: Any,
    qdd: Any,
    external: Sequence[PointForce] = (),
) -> NewtonEulerResult:
    """Inverse dynamics of an open chain by recursive Newton–Euler.

    Args:
        chain: the mechanism (numbers or CasADi symbols in its fields).
        q: joint positions (rad, or m for a prismatic joint), (n, 1) CasADi or (n,).
        qd: joint rates (per s), same shape as ``q``.
        qdd: joint accelerations (per s²), same shape as ``q``.
        external: point forces acting on links (e.g. the device on the trunk).

    Returns:
        joint generalised forces and every joint's reaction (see :class:`NewtonEulerResult`).
    """
    n = chain.n
    z = ca.vertcat(0, 0, 1)
    # Outward recursion, all vectors in the body frame i (eqs 2.14–2.17).
    omega: Any = ca.vertcat(0, 0, 0)
    omega_dot: Any = ca.vertcat(0, 0, 0)
    v_dot: Any = -ca.vertcat(*[chain.gravity[k] for k in range(3)])
    rotations = []  # R_{i-1,i}: frame i in frame i-1
    offsets = []  # origin of frame i in frame i-1
    F, N = [], []
    for i, joint in enumerate(chain.joints):
        R, p = joint_transform(joint, q[i])
        Rt = R.T
        if joint.is_revolute:
            omega_new = Rt @ omega + qd[i] * z
            omega_dot_new = Rt @ omega_dot + ca.cross(Rt @ omega, qd[i] * z) + qdd[i] * z
            v_dot_new = Rt @ (ca.cross(omega_dot, p) + ca.cross(omega, ca.cross(omega, p)) + v_dot)
        else:
            omega_new = Rt @ omega
            omega_dot_new = Rt @ omega_dot
            v_dot_new = (
                Rt @ (ca.cross(omega_dot, p) + ca.cross(omega, ca.cross(omega, p)) + v_dot)
                + 2 * ca.cross(omega_new, qd[i] * z)
                + qdd[i] * z
            )
        omega, omega_dot, v_dot = omega_new, omega_dot_new, v_dot_new
        link = joint.link
        c = ca.vertcat(*[link.com[k] for k in range(3)])
        inertia = _as_matrix(link.inertia)
        vc_dot = v_dot + ca.cross(omega_dot, c) + ca.cross(omega, ca.cross(omega, c))
        F.append(link.mass * vc_dot)  # eq 2.18
        N.append(inertia @ omega_dot + ca.cross(omega, inertia @ omega))  # eq 2.19
        rotations.append(R)
        offsets.append(p)

    frames = forward_kinematics(chain, q)
    # External forces into body frames, grouped per link.
    ext_f: list[Any] = [ca.vertcat(0, 0, 0) for _ in range(n)]
    ext_n: list[Any] = [ca.vertcat(0, 0, 0) for _ in range(n)]
    for load in external:
        f_local = frames[load.link].R.T @ load.force
        point = ca.vertcat(*[load.point[k] for k in range(3)])
        ext_f[load.link] = ext_f[load.link] + f_local
        ext_n[load.link] = ext_n[load.link] + ca.cross(point, f_local)

    # Inward recursion (eqs 2.20–2.22).
    f_next: Any = ca.vertcat(0, 0, 0)
    n_next: Any = ca.vertcat(0, 0, 0)
    tau: list[Any] = [None] * n
    f_body: list[Any] = [None] * n
    n_body: list[Any] = [None] * n
    for i in reversed(range(n)):
        link = chain.joints[i].link
        c = ca.vertcat(*[link.com[k] for k in range(3)])
        if i + 1 < n:
            R_next, p_next = rotations[i + 1], offsets[i + 1]
            f_child = R_next @ f_next
            n_child = R_next @ n_next + ca.cross(p_next, f_child)
        else:
            f_child = ca.vertcat(0, 0, 0)
            n_child = ca.vertcat(0, 0, 0)
        f_i = f_child + F[i] - ext_f[i]
        n_i = n_child + ca.cross(c, F[i]) + N[i] - ext_n[i]
        f_body[i], n_body[i] = f_i, n_i
        tau[i] = n_i[2] if chain.joints[i].is_revolute else f_i[2]
        f_next, n_next = f_i, n_i

    forces = [frames[i].R @ f_body[i] for i in range(n)]
    moments = [frames[i].R @ n_body[i] for i in range(n)]
    return NewtonEulerResult(ca.vertcat(*tau), forces, moments, frames)


def _as_matrix(inertia: Any) -> Any:
    if isinstance(inertia, (ca.SX, ca.MX, ca.DM)):
        return inertia
    return ca.DM(inertia)
