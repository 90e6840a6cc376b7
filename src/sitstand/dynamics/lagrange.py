"""Lagrangian form of the equations of motion, M(q) q̈ + C(q, q̇) q̇ + G(q) = τ (eq 2.12).

Built from the link Jacobians (not from Newton–Euler), so that the two formulations are
independent and their agreement is a real check:

* ``M = Σ m_i J_vi^T J_vi + J_ωi^T (R_i I_i R_i^T) J_ωi`` (kinetic energy Hessian);
* ``C_ij = Σ_k c_ijk q̇_k`` with Christoffel symbols
  ``c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`` (Murray, Li & Sastry eq 4.23), so
  that ``Ṁ − 2C`` is skew-symmetric;
* ``G = ∂V/∂q`` with ``V = −Σ m_i g · p_ci``.

``q`` must be a CasADi *symbol* (SX or MX ``sym``): the partial derivatives are taken
with respect to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from sitstand.mechanism.chain import Chain
from sitstand.mechanism.kinematics import angular_velocities, forward_kinematics


@dataclass(frozen=True)
class LagrangianTerms:
    """CasADi expressions: M (n, n), C (n, n), G (n, 1), kinetic T, potential V (J)."""

    M: Any
    C: Any
    G: Any
    kinetic: Any
    potential: Any


def mass_matrix(chain: Chain, q: Any) -> Any:
    """Joint-space inertia matrix M(q), (n, n), kg·m² / kg."""
    frames = forward_kinematics(chain, q)
    n = chain.n
    M: Any = ca.SX.zeros(n, n) if isinstance(q, ca.SX) else ca.MX.zeros(n, n)
    # Angular Jacobian: revolute joint j contributes its z axis to links j..n-1.
    for i in range(n):
        link = chain.joints[i].link
        com = frames[i].point(link.com)
        Jv = ca.jacobian(com, q)
        Jw = ca.horzcat(
            *[
                frames[j].R[:, 2]
                if (j <= i and chain.joints[j].is_revolute)
                else ca.vertcat(0, 0, 0)
                for j in range(n)
            ]
        )
        inertia = link.inertia if isinstance(link.inertia, (ca.SX, ca.MX)) else ca.DM(link.inertia)
        I_ground = frames[i].R @ inertia @ frames[i].R.T
        M = M + link.mass * (Jv.T @ Jv) + Jw.T @ I_ground @ Jw
    return M


def potential_energy(chain: Chain, q: Any) -> Any:
    """Gravitational potential energy V(q), J (zero at the ground origin's height)."""
    frames = forward_kinematics(chain, q)
    g = ca.vertcat(*[chain.gravity[k] for k in range(3)])
    V: Any = 0
    for i, joint in enumerate(chain.joints):
        V = V - joint.link.mass * ca.dot(g, frames[i].point(joint.link.com))
    return V


def kinetic_energy(chain: Chain, q: Any, qd: Any) -> Any:
    """Kinetic energy T(q, q̇), J, summed link by link from CoM velocity and ω."""
    frames = forward_kinematics(chain, q)
    omegas = angular_velocities(chain, q, qd)
    T: Any = 0
    for i, joint in enumerate(chain.joints):
        link = joint.link
        v = ca.jtimes(frames[i].point(link.com), q, qd)
        inertia = link.inertia if isinstance(link.inertia, (ca.SX, ca.MX)) else ca.DM(link.inertia)
        w_local = frames[i].R.T @ omegas[i]
        T = T + 0.5 * link.mass * ca.dot(v, v) + 0.5 * ca.dot(w_local, inertia @ w_local)
    return T


def coriolis_matrix(M: Any, q: Any, qd: Any) -> Any:
    """C(q, q̇) from the Christoffel symbols of M, (n, n)."""
    n = M.shape[0]
    # dM[k] = ∂M/∂q_k
    dM = [ca.jacobian(ca.vec(M), q[k]).reshape((n, n)) for k in range(n)]
    rows = []
    for i in range(n):
        row = []
        for j in range(n):
            c_ij: Any = 0
            for k in range(n):
                c_ijk = 0.5 * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
                c_ij = c_ij + c_ijk * qd[k]
            row.append(c_ij)
        rows.append(ca.horzcat(*row))
    return ca.vertcat(*rows)


def lagrangian_terms(chain: Chain, q: Any, qd: Any) -> LagrangianTerms:
    """M, C, G and the energies of an open chain (q, q̇ CasADi symbols of shape (n, 1))."""
    M = mass_matrix(chain, q)
    V = potential_energy(chain, q)
    return LagrangianTerms(
        M=M,
        C=coriolis_matrix(M, q, qd),
        G=ca.gradient(V, q),
        kinetic=kinetic_energy(chain, q, qd),
        potential=V,
    )


def lagrangian_inverse_dynamics(chain: Chain, q: Any, qd: Any, qdd: Any) -> Any:
    """τ = M q̈ + C q̇ + G, (n, 1)."""
    terms = lagrangian_terms(chain, q, qd)
    return terms.M @ qdd + terms.C @ qd + terms.G
