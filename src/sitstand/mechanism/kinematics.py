"""Forward kinematics of a modified-DH chain, written on CasADi symbols.

Every function takes the chain and a joint-variable vector ``q`` (CasADi SX/MX of shape
(n, 1), or a NumPy array of shape (n,)) and returns CasADi expressions; compile them
with ``casadi.Function`` (or use :mod:`sitstand.dynamics.compiled`) to get numbers.
:func:`numeric_frames` is the one NumPy exception: the frames of one numeric pose, for
the checks of a scenario before anything is built and the OpenSim export.
Velocities and accelerations of points follow from their Jacobians (eq 2.1):
``ṗ = J q̇`` and ``p̈ = J q̈ + J̇ q̇``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.mechanism.chain import Chain, EndFrame, Joint


@dataclass(frozen=True)
class Frame:
    """A frame's pose in the ground frame: ``x_ground = R · x_local + p``.

    Attributes:
        R: rotation, CasADi (3, 3) (NumPy (3, 3) from :func:`numeric_frames`).
        p: origin, CasADi (3, 1), m (NumPy (3,) from :func:`numeric_frames`).
    """

    R: Any
    p: Any

    def point(self, local: Any) -> Any:
        """Ground coordinates (3, 1) of a point given in this frame (m)."""
        return self.R @ ca.vertcat(*[local[k] for k in range(3)]) + self.p


def rot_x(angle: Any) -> Any:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_z(angle: Any) -> Any:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def dh_transform(alpha: Any, a: Any, d: Any, theta: Any) -> tuple[Any, Any]:
    """Frame i in frame i-1 for one modified-DH row (Craig eq 3.6).

    Returns:
        ``(R, p)``: rotation (3, 3) and origin (3, 1) of frame i in frame i-1, where
        ``T = Rot_x(alpha) · Trans_x(a) · Rot_z(theta) · Trans_z(d)``.
    """
    R = rot_x(alpha) @ rot_z(theta)
    p = ca.vertcat(a, -ca.sin(alpha) * d, ca.cos(alpha) * d)
    return R, p


def joint_transform(joint: Joint, qi: Any) -> tuple[Any, Any]:
    """Frame i in frame i-1 with joint variable ``qi`` (rad or m) added to theta or d."""
    if joint.is_revolute:
        return dh_transform(joint.alpha, joint.a, joint.d, joint.theta + qi)
    return dh_transform(joint.alpha, joint.a, joint.d + qi, joint.theta)


def end_transform(end: EndFrame) -> tuple[Any, Any]:
    """The fixed end frame in the last joint's frame."""
    return dh_transform(end.alpha, end.a, end.d, end.theta)


def forward_kinematics(chain: Chain, q: Any) -> list[Frame]:
    """Poses of every joint frame in the ground frame.

    Returns:
        ``n`` frames (frame i of joint i, i = 1..n), then the end frame if the chain has one.
    """
    # Numbers in, numbers out (DM); symbols in, expressions of the same kind out.
    kind = ca.MX if isinstance(q, ca.MX) else ca.SX if isinstance(q, ca.SX) else ca.DM
    R = kind.eye(3)
    p = ca.vertcat(0, 0, 0)
    frames: list[Frame] = []
    for i, joint in enumerate(chain.joints):
        Ri, pi = joint_transform(joint, q[i])
        p = p + R @ pi
        R = R @ Ri
        frames.append(Frame(R, p))
    if chain.end is not None:
        Re, pe = end_transform(chain.end)
        frames.append(Frame(R @ Re, p + R @ pe))
    return frames


def numeric_frames(chain: Chain, q: Any) -> list[Frame]:
    """:func:`forward_kinematics` at one numeric pose, in NumPy: the same frames, their
    ``R`` (3, 3) and ``p`` (3,) NumPy arrays.

    The same products (Craig eq 3.6), without CasADi: the scenario checks evaluate a
    pose or two on every designer request and every case of a sweep, where CasADi's
    ``DM`` arithmetic took 1.2 ms a pose of the three-link human against 40 µs here;
    the OpenSim export places its joints with it (``tests/test_dynamics.py`` holds the
    two to each other).

    Args:
        chain: a chain with numeric DH parameters.
        q: (n,) joint variables, rad or m.
    """
    q = np.asarray(q, dtype=float).ravel()
    rows = [(j.alpha, j.a, j.d + (0.0 if j.is_revolute else q[i]),
             j.theta + (q[i] if j.is_revolute else 0.0)) for i, j in enumerate(chain.joints)]
    if chain.end is not None:
        rows.append((chain.end.alpha, chain.end.a, chain.end.d, chain.end.theta))
    R, p = np.eye(3), np.zeros(3)
    frames = []
    for alpha, a, d, theta in ((float(v) for v in row) for row in rows):
        ca_, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
        p = p + R @ np.array([a, -sa * d, ca_ * d])
        R = R @ np.array([[ct, -st, 0.0], [ca_ * st, ca_ * ct, -sa], [sa * st, sa * ct, ca_]])
        frames.append(Frame(R, p))
    return frames


def end_point(chain: Chain, q: Any) -> Any:
    """Origin (3, 1) of the last frame (the end frame if there is one), m."""
    return forward_kinematics(chain, q)[-1].p


def centre_of_mass(chain: Chain, q: Any, links: Sequence[int | str] | None = None) -> Any:
    """Centre of mass (3, 1) of the whole chain, or of a set of its links, m."""
    frames = forward_kinematics(chain, q)
    chosen = range(chain.n) if links is None else [_idx(chain, k) for k in links]
    mass: Any = 0
    moment: Any = ca.vertcat(0, 0, 0)
    for i in chosen:
        link = chain.joints[i].link
        mass = mass + link.mass
        moment = moment + link.mass * frames[i].point(link.com)
    return moment / mass


def point_acceleration(position: Any, q: Any, qd: Any, qdd: Any) -> Any:
    """p̈ = J q̈ + J̇ q̇ for any position expression built from ``q`` (symbolic q only)."""
    velocity = ca.jtimes(position, q, qd)
    return ca.jtimes(position, q, qdd) + ca.jtimes(velocity, q, qd)


def angular_velocities(chain: Chain, q: Any, qd: Any) -> list[Any]:
    """Angular velocity (3, 1) of every link in the ground frame, rad/s."""
    frames = forward_kinematics(chain, q)
    omegas = []
    omega: Any = ca.vertcat(0, 0, 0)
    for i, joint in enumerate(chain.joints):
        if joint.is_revolute:
            omega = omega + frames[i].R[:, 2] * qd[i]
        omegas.append(omega)
    return omegas


def _idx(chain: Chain, link: int | str) -> int:
    return link if isinstance(link, int) else chain.index(link)
