"""Method (e): the same planar mechanism in space-fixed (absolute-angle) coordinates.

The study solved the aided stand both in body-fixed DH coordinates q_b (eq 4.2: relative
joint angles and the device length) and in space-fixed ones q (eq 4.1: each link's
angle from the ground's x axis). For a planar chain (every revolute axis along the
ground's ±z) the map is affine and constant:

    q_s = L q_b + c,     L_ij = s_j for revolute i, j ≤ i (s_j = ±1, the axis' sense),
                         L_ii = 1 for prismatic i, else 0;
    c_i = Σ_{j ≤ i, revolute} s_j θ_j(const) + offset_i.

Velocities map by L, generalised forces by the power balance τ_bᵀ q̇_b = τ_sᵀ q̇_s:
``τ_s = L⁻ᵀ τ_b``, ``τ_b = Lᵀ τ_s``. (So a torque "at" an absolute angle is not the torque
of one joint: the study's remark that the power τ_i q̇_i in space-fixed coordinates is
not delivered by joint i alone.)

The Lagrangian is rebuilt in q_s (kinetic energy T(q_s, q̇_s) with M_s its Hessian in
q̇_s, C_s from M_s's Christoffel symbols, G_s = ∂V/∂q_s) and the closure in q_s; then

* :func:`space_fixed_body_actuated` — actuators at the body joints: ``Lᵀ B_s`` and
  ``J_ηs L`` give the body-fixed system, whose solution must equal method (a);
* :func:`space_fixed_space_actuated` — the absolute coordinates themselves actuated
  (the study's alternative split): τ_s and λ from the complete joint space system in
  q_s, with Type II determinant ``det ∂η/∂(q_s, passive)`` (for the human + device:
  ``l1 d5 sin(q4 − q1)``, eq 4.4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.dynamics.constrained import ConstrainedTerms
from sitstand.dynamics.lagrange import coriolis_matrix, kinetic_energy, potential_energy
from sitstand.errors import InputError
from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.mechanism.loop import ClosedChain, closure, small_det, small_solve


@dataclass(frozen=True)
class SpaceFixedMap:
    """``q_s = L q_b + c``; L (n, n) numbers, c (n,) numbers or a CasADi vector."""

    L: np.ndarray
    c: Any

    def to_space(self, q_b: Any) -> Any:
        return self.L @ q_b + self.c

    def to_body(self, q_s: Any) -> Any:
        if isinstance(q_s, np.ndarray):
            return np.linalg.solve(self.L, q_s - np.asarray(self.c, dtype=float))
        return ca.DM(np.linalg.inv(self.L)) @ (q_s - self.c)

    def rates_to_space(self, qd_b: Any) -> Any:
        return self.L @ qd_b

    def forces_to_space(self, tau_b: Any) -> Any:
        """τ_s = L⁻ᵀ τ_b."""
        return np.linalg.solve(self.L.T, np.asarray(tau_b, dtype=float))

    def forces_to_body(self, tau_s: Any) -> Any:
        """τ_b = Lᵀ τ_s."""
        return self.L.T @ tau_s


def space_fixed_map(closed: ClosedChain, symbolic: ClosedChain | None = None) -> SpaceFixedMap:
    """The map for a planar chain (InputError if a revolute axis leaves the ground's z).

    ``symbolic``: a symbolic copy of ``closed`` whose θ constants ``c`` should use.
    """
    chain = closed.chain
    n = chain.n
    frames = forward_kinematics(chain, np.zeros(n))
    sense = []
    for i, joint in enumerate(chain.joints):
        z = np.asarray(ca.DM(ca.evalf(frames[i].R[:, 2]))).reshape(-1)
        if joint.is_revolute and not np.allclose(np.abs(z), [0.0, 0.0, 1.0], atol=1e-12):
            raise InputError(
                f"{closed.name}: joint {joint.name!r}: axis not normal to the plane; "
                "space-fixed angles need a planar chain"
            )
        sense.append(float(np.sign(z[2])) if joint.is_revolute else 0.0)
    L = np.zeros((n, n))
    src = (symbolic or closed).chain
    c_entries: list[Any] = []
    for i, joint in enumerate(chain.joints):
        if joint.is_revolute:
            const: Any = 0.0
            for j in range(i + 1):
                if chain.joints[j].is_revolute:
                    L[i, j] = sense[j]
                    const = const + sense[j] * src.joints[j].theta
            c_entries.append(const + closed.space_fixed_offsets.get(joint.name, 0.0))
        else:
            L[i, i] = 1.0
            c_entries.append(0.0)
    if symbolic is None:
        c: Any = np.array([float(v) for v in c_entries])
    else:
        c = ca.vertcat(*c_entries)
    return SpaceFixedMap(L, c)


@dataclass(frozen=True)
class SpaceFixedTerms:
    """M_s (n, n), C_s (n, n), G_s (n, 1), closure J_ηs (m, n) as CasADi expressions of q_s."""

    M: Any
    C: Any
    G: Any
    J: Any
    eta: Any


def space_fixed_terms(closed_sym: ClosedChain, sf: SpaceFixedMap, q_s: Any, qd_s: Any
                      ) -> SpaceFixedTerms:
    """The Lagrangian terms and closure in space-fixed coordinates (q_s, q̇_s symbols)."""
    n = closed_sym.n
    qb, qdb = ca.SX.sym("qb", n), ca.SX.sym("qdb", n)
    T_b = kinetic_energy(closed_sym.chain, qb, qdb)
    V_b = potential_energy(closed_sym.chain, qb)
    eta_b = closure(closed_sym, qb)
    Linv = ca.DM(np.linalg.inv(sf.L))
    qb_of = Linv @ (q_s - sf.c)
    qdb_of = Linv @ qd_s
    T_s, V_s, eta_s = ca.substitute([T_b, V_b, eta_b], [qb, qdb], [qb_of, qdb_of])
    M_s = ca.hessian(T_s, qd_s)[0]
    C_s = coriolis_matrix(M_s, q_s, qd_s)
    G_s = ca.gradient(V_s, q_s)
    return SpaceFixedTerms(M_s, C_s, G_s, ca.jacobian(eta_s, q_s), eta_s)


def space_fixed_body_actuated(closed_sym: ClosedChain, q: Any, qd: Any, qdd: Any,
                              applied: Any | None = None,
                              numeric: ClosedChain | None = None) -> ConstrainedTerms:
    """(e) τ (body-joint actuators) and λ through the space-fixed Lagrangian.

    ``q, qd, qdd`` are body-fixed (n, 1); they are mapped to q_s, the space-fixed terms
    evaluated there, and ``Lᵀ B_s``, ``J_ηs L`` solved as in method (a).
    ``numeric``: the numeric chain for the map's structure (default: ``closed_sym`` if
    its alphas are numbers).
    """
    sf = space_fixed_map(numeric or closed_sym, symbolic=closed_sym if numeric else None)
    n = closed_sym.n
    q_s_sym, qd_s_sym, qdd_s_sym = (ca.SX.sym(s, n) for s in ("q_s", "qd_s", "qdd_s"))
    t = space_fixed_terms(closed_sym, sf, q_s_sym, qd_s_sym)
    B_s = t.M @ qdd_s_sym + t.C @ qd_s_sym + t.G
    Lc = ca.DM(sf.L)
    q_s, qd_s, qdd_s = Lc @ q + sf.c, Lc @ qd, Lc @ qdd
    B_s, J_s = ca.substitute([B_s, t.J], [q_s_sym, qd_s_sym, qdd_s_sym], [q_s, qd_s, qdd_s])
    B = Lc.T @ B_s - (ca.SX.zeros(n, 1) if applied is None else applied)
    J = J_s @ Lc
    act = closed_sym.indices(closed_sym.active)
    pas = closed_sym.indices(closed_sym.passive)
    lam = small_solve(J[:, pas].T, B[pas])
    tau = B[act] - J[:, act].T @ lam
    return ConstrainedTerms(tau, lam, small_det(J[:, pas]))


def space_fixed_space_actuated(closed_sym: ClosedChain, sf: SpaceFixedMap, q_s: Any, qd_s: Any,
                               qdd_s: Any) -> ConstrainedTerms:
    """The absolute coordinates at the active positions actuated (the study's q split).

    Returns τ_s (na, 1) on the space-fixed coordinates at the positions of
    ``closed.active``, λ, and det ∂η/∂(q_s at passive positions).
    """
    t = space_fixed_terms(closed_sym, sf, q_s, qd_s)
    B = t.M @ qdd_s + t.C @ qd_s + t.G
    act = closed_sym.indices(closed_sym.active)
    pas = closed_sym.indices(closed_sym.passive)
    lam = small_solve(t.J[:, pas].T, B[pas])
    tau = B[act] - t.J[:, act].T @ lam
    return ConstrainedTerms(tau, lam, small_det(t.J[:, pas]))
