"""Inverse dynamics of closed chains, by every method of the study (section 2.2.2).

The equations of motion of the chain cut open, with the loop closed by constraint
forces (eq 2.25):

    M(q) q̈ + C(q, q̇) q̇ + G(q) = τ + J_ηqᵀ λ,

where τ is zero at passive joints (or a known ``applied`` force, e.g. a spring), and λ
(m) is the force the ground (or the other link) exerts on the loop's link point, in the
ground frame's closing components (N). The thesis prints the matrix of eq 2.32 without
transposes; with them, for actuated θ and passive φ (na + np = n, np = m):

    [ I  J_ηθᵀ ] [τ]   [B_θ]
    [ 0  J_ηφᵀ ] [λ] = [B_φ],     B = M q̈ + C q̇ + G,

so ``λ = J_ηφ⁻ᵀ B_φ`` and ``τ = B_θ − J_ηθᵀ λ``. Methods (all symbolic on CasADi, every
input ``q``, ``qd``, ``qdd`` an SX symbol of shape (n, 1)):

(a) :func:`complete_joint_space` — the system above with B from the *Lagrangian*
    (M from link Jacobians, C from Christoffel symbols, G from the potential);
(b) :func:`active_joint_space` — eq 2.30, ``M_θ θ̈ + C_θ θ̇ + G_θ = τ_θ`` with
    ``M_θ = J_qθᵀ M J_qθ``, ``C_θ = J_qθᵀ (M J̇_qθ + C J_qθ)``, ``G_θ = J_qθᵀ G``
    (only the active accelerations enter; J̇_qθ by automatic differentiation);
(c) :func:`cut_open_newton_euler` — Fig. 2.1: recursive Newton–Euler on the loop cut
    open with λ as an unknown external force at the cut; the passive joints' torques are
    linear in λ and set to zero (or to the applied force), a small solve gives λ;
(d) :func:`nakamura_ghodoussi` — eq 2.35, ``τ = J_qθᵀ τ_o`` with τ_o the tree's
    Newton–Euler torques;
(e) :mod:`sitstand.dynamics.space_fixed` — the same mechanism in space-fixed
    (absolute-angle) coordinates, with the map to the body-fixed DH ones.

Every joint's reaction comes from one Newton–Euler pass with the loop forces applied
(:func:`reactions`); the cut joint's reaction is λ itself.

**Redundant actuation** (more actuators than degrees of freedom, e.g. the ankle also
actuated): the solutions form ``X = X_p + N z`` (X = (τ, λ)), with ``N`` a basis of
internal loads: constraint forces μ that the passive joints do not feel
(``J_ηφᵀ μ = 0``), balanced by actuator torques ``−J_ηθᵀ μ``. ``z`` has units of force
(components of μ at the cut). :func:`redundant_terms` exposes X_p and N for an optimiser;
:func:`weighted_distribution` picks the weighted least-squares ``τᵀ W τ`` minimiser.

Only small solves (m × m, closed forms for m ≤ 3) appear in the expression graphs.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.dynamics.lagrange import lagrangian_terms
from sitstand.dynamics.newton_euler import NewtonEulerResult, PointForce, rnea
from sitstand.mechanism.loop import (
    ClosedChain,
    closed_parameter_vector,
    closure,
    closure_function,
    loop_rates,
    small_det,
    small_solve,
)

METHODS = ("lagrange", "active", "newton-euler", "nakamura", "space-fixed")
"""(a) complete joint space, (b) active joint space, (c) cut-open Newton–Euler,
(d) Nakamura–Ghodoussi, (e) space-fixed coordinates."""


@dataclass(frozen=True)
class ConstrainedTerms:
    """Result of one method, CasADi expressions.

    Attributes:
        tau: (na, 1) actuator torques (N·m) / forces (N), in ``closed.active`` order.
        lam: (m, 1) constraint forces on the loop points, N (None for method (b)).
        det: det J_ηφ, the Type II measure (None if not computed).
    """

    tau: Any
    lam: Any
    det: Any = None


def loop_forces(closed: ClosedChain, lam: Any) -> list[PointForce]:
    """λ (m, 1) as point forces: +F on each loop's link point, −F on the other link's."""
    loads = []
    k = 0
    for loop in closed.loops:
        comps: list[Any] = [0, 0, 0]
        for axis in loop.axes:
            comps[axis] = lam[k]
            k += 1
        force = ca.vertcat(*comps)
        loads.append(PointForce(closed.chain.index(loop.link), loop.point, force))
        if loop.other is not None:
            loads.append(PointForce(closed.chain.index(loop.other), loop.ground, -force))
    return loads


def _split(closed: ClosedChain) -> tuple[list[int], list[int]]:
    return closed.indices(closed.active), closed.indices(closed.passive)


def _require_square(closed: ClosedChain) -> None:
    if len(closed.passive) != closed.m:
        raise ValueError(
            f"{closed.name}: {len(closed.active)} actuators for {closed.n - closed.m} degrees "
            "of freedom: use redundant_terms / weighted_distribution"
        )


def _applied(closed: ClosedChain, applied: Any | None) -> Any:
    return ca.SX.zeros(closed.n, 1) if applied is None else applied


def _solve_multipliers(J: Any, B: Any, act: list[int], pas: list[int]) -> tuple[Any, Any]:
    """λ = J_ηφ⁻ᵀ B_φ, τ = B_θ − J_ηθᵀ λ."""
    lam = small_solve(J[:, pas].T, B[pas])
    tau = B[act] - J[:, act].T @ lam
    return tau, lam


def complete_joint_space(closed: ClosedChain, q: Any, qd: Any, qdd: Any,
                         applied: Any | None = None) -> ConstrainedTerms:
    """(a) A X = B (eqs 2.31–2.34) with B = M q̈ + C q̇ + G − applied from the Lagrangian."""
    _require_square(closed)
    act, pas = _split(closed)
    terms = lagrangian_terms(closed.chain, q, qd)
    B = terms.M @ qdd + terms.C @ qd + terms.G - _applied(closed, applied)
    J = ca.jacobian(closure(closed, q), q)
    tau, lam = _solve_multipliers(J, B, act, pas)
    return ConstrainedTerms(tau, lam, small_det(J[:, pas]))


def active_joint_space(closed: ClosedChain, q: Any, qd: Any, qdd: Any,
                       applied: Any | None = None) -> ConstrainedTerms:
    """(b) eq 2.30 with θ = the actuated joints; uses θ̇, θ̈ only (λ is eliminated)."""
    _require_square(closed)
    act, _ = _split(closed)
    th_d, th_dd = qd[act], qdd[act]
    rates = loop_rates(closed, q, th_d, th_dd, closed.active)
    Jqt = rates.J_q_theta
    terms = lagrangian_terms(closed.chain, q, qd)
    M, C, G = terms.M, terms.C, terms.G
    Jqt_dot = ca.jtimes(Jqt, q, qd)  # d/dt J_qθ along the (consistent) q̇
    M_t = Jqt.T @ M @ Jqt
    C_t = Jqt.T @ (M @ Jqt_dot + C @ Jqt)
    G_t = Jqt.T @ G
    tau = M_t @ th_dd + C_t @ th_d + G_t - Jqt.T @ _applied(closed, applied)
    return ConstrainedTerms(tau, None, rates.det)


def cut_open_newton_euler(closed: ClosedChain, q: Any, qd: Any, qdd: Any,
                          applied: Any | None = None) -> tuple[ConstrainedTerms, NewtonEulerResult]:
    """(c) Newton–Euler on the tree with λ at the cut; passive torques = applied ⇒ λ.

    Returns the torques and λ, and the Newton–Euler result with the loop forces applied
    (every joint's reaction).
    """
    _require_square(closed)
    act, pas = _split(closed)
    lam_sym = ca.SX.sym("lambda", closed.m)
    result = rnea(closed.chain, q, qd, qdd, loop_forces(closed, lam_sym))
    app = _applied(closed, applied)
    tau_p = result.tau[pas]
    K = ca.jacobian(tau_p, lam_sym)  # the recursion is linear in λ
    tau_p0 = ca.substitute(tau_p, lam_sym, ca.SX.zeros(closed.m))
    lam = small_solve(K, app[pas] - tau_p0)

    def at(expr: Any) -> Any:
        return ca.substitute(expr, lam_sym, lam)

    tau = at(result.tau[act]) - app[act]
    solved = NewtonEulerResult(
        at(result.tau), [at(f) for f in result.forces], [at(m) for m in result.moments],
        result.frames,
    )
    return ConstrainedTerms(tau, lam, small_det(K)), solved


def nakamura_ghodoussi(closed: ClosedChain, q: Any, qd: Any, qdd: Any,
                       applied: Any | None = None) -> ConstrainedTerms:
    """(d) τ = J_qθᵀ τ_o (eq 2.35); λ = J_ηφ⁻ᵀ τ_o,φ from the same factor."""
    _require_square(closed)
    act, pas = _split(closed)
    tau_o = rnea(closed.chain, q, qd, qdd).tau - _applied(closed, applied)
    J = ca.jacobian(closure(closed, q), q)
    Jp, Ja = J[:, pas], J[:, act]
    # J_qθᵀ τ_o = τ_o,θ + J_φθᵀ τ_o,φ with J_φθ = −J_ηφ⁻¹ J_ηθ; write it through λ so the
    # one small solve serves both outputs.
    lam = small_solve(Jp.T, tau_o[pas])
    tau = tau_o[act] - Ja.T @ lam
    return ConstrainedTerms(tau, lam, small_det(Jp))


def reactions(closed: ClosedChain, q: Any, qd: Any, qdd: Any, lam: Any) -> NewtonEulerResult:
    """Newton–Euler with the loop forces λ applied: every joint's reaction.

    ``forces[i]`` is the force on link i from link i−1 (the ground for i = 0) at joint i,
    ground frame, N; ``moments[i]`` about frame i's origin. ``tau`` equals the actuator
    torques at active joints and zero (or the applied force) at passive ones.
    """
    return rnea(closed.chain, q, qd, qdd, loop_forces(closed, lam))


def constrained_terms(closed: ClosedChain, q: Any, qd: Any, qdd: Any, method: str = "nakamura",
                      applied: Any | None = None) -> ConstrainedTerms:
    """Dispatch to one of :data:`METHODS` (τ and λ; (b) computes λ as in (d))."""
    if method == "lagrange":
        return complete_joint_space(closed, q, qd, qdd, applied)
    if method == "active":
        terms = active_joint_space(closed, q, qd, qdd, applied)
        lam = nakamura_ghodoussi(closed, q, qd, qdd, applied).lam
        return ConstrainedTerms(terms.tau, lam, terms.det)
    if method == "newton-euler":
        return cut_open_newton_euler(closed, q, qd, qdd, applied)[0]
    if method == "nakamura":
        return nakamura_ghodoussi(closed, q, qd, qdd, applied)
    if method == "space-fixed":
        from sitstand.dynamics.space_fixed import space_fixed_body_actuated

        return space_fixed_body_actuated(closed, q, qd, qdd, applied)
    raise ValueError(f"unknown method {method!r} (use one of {', '.join(METHODS)})")


# --- redundant actuation --------------------------------------------------------------


@dataclass(frozen=True)
class RedundantTerms:
    """All solutions of a redundantly actuated loop: τ = tau_p + N_tau z, λ = lam_p + N_lam z.

    Attributes:
        tau_p: (na, 1) a particular solution (zero on the ``extras`` actuators).
        lam_p: (m, 1).
        N_tau: (na, r) internal-load directions in actuator space, r = na − dof.
        N_lam: (m, r) the same loads as constraint forces (z in N: components ``free``
            of the cut force).
        extras: the actuators set to zero in the particular solution.
        free: indices into λ of the components parametrised by z.
    """

    tau_p: Any
    lam_p: Any
    N_tau: Any
    N_lam: Any
    extras: tuple[str, ...]
    free: tuple[int, ...]


def choose_redundant_split(closed: ClosedChain, samples: int = 16, seed: int = 0
                           ) -> tuple[tuple[str, ...], tuple[int, ...]]:
    """Pick which actuators to zero in the particular solution, and which λ components
    parametrise the null space, so that the small solves are best conditioned.

    Scored on random joint vectors (seeded; the loop need not close for a rank test):
    the worst σ_min/σ_max over the samples, highest wins.
    """
    dof = closed.n - closed.m
    r = len(closed.active) - dof
    f = closure_function(closed)
    p = closed_parameter_vector(closed)
    rng = np.random.default_rng(seed)
    Js = []
    for _ in range(samples):
        q = rng.uniform(-np.pi, np.pi, closed.n)
        for i, j in enumerate(closed.chain.joints):
            if not j.is_revolute:
                q[i] = rng.uniform(0.5, 1.5)
        Js.append(np.asarray(f(q, p)[1]))

    def score(mats: list[np.ndarray]) -> float:
        worst = np.inf
        for A in mats:
            s = np.linalg.svd(A, compute_uv=False)
            worst = min(worst, s[-1] / s[0] if s.size and s[0] > 0 else 0.0)
        return float(worst)

    best_extras: tuple[str, ...] = ()
    best = -1.0
    for extras in itertools.combinations(closed.active, r):
        cols = closed.indices(list(closed.passive) + list(extras))
        value = score([J[:, cols] for J in Js])
        if value > best:
            best, best_extras = value, tuple(extras)
    pas = closed.indices(closed.passive)
    best_free: tuple[int, ...] = tuple(range(closed.m - r, closed.m))
    if pas:
        best = -1.0
        for free in itertools.combinations(range(closed.m), r):
            rows = [k for k in range(closed.m) if k not in free]
            value = score([J[np.ix_(rows, pas)] for J in Js])
            if value > best:
                best, best_free = value, tuple(free)
    return best_extras, best_free


def redundant_terms(closed: ClosedChain, q: Any, qd: Any, qdd: Any,
                    extras: Sequence[str], free: Sequence[int],
                    applied: Any | None = None) -> RedundantTerms:
    """The affine family of actuator torques and constraint forces (see the module doc).

    ``extras`` and ``free`` from :func:`choose_redundant_split` (on the numeric chain).
    """
    act = closed.indices(closed.active)
    pas = closed.indices(closed.passive)
    m = closed.m
    r = len(extras)
    tau_o = rnea(closed.chain, q, qd, qdd).tau - _applied(closed, applied)
    J = ca.jacobian(closure(closed, q), q)
    # Particular solution: the extra actuators treated as passive (zero torque).
    pas_x = closed.indices(list(closed.passive) + list(extras))
    lam_p = small_solve(J[:, pas_x].T, tau_o[pas_x])
    tau_p = tau_o[act] - J[:, act].T @ lam_p
    # Null space: μ with J_ηφᵀ μ = 0, parametrised by its `free` components.
    rows_b = [k for k in range(m) if k not in free]
    N_rows: list[Any] = [None] * m
    if pas:
        Jp = J[:, pas]
        mu_b = -small_solve(Jp[rows_b, :].T, Jp[list(free), :].T)
        for i, k in enumerate(rows_b):
            N_rows[k] = mu_b[i, :]
    eye = ca.SX.eye(r)
    for i, k in enumerate(free):
        N_rows[k] = eye[i, :]
    N_lam = ca.vertcat(*N_rows)
    N_tau = -J[:, act].T @ N_lam
    return RedundantTerms(tau_p, lam_p, N_tau, N_lam, tuple(extras), tuple(free))


def weighted_distribution(terms: RedundantTerms, weights: Any) -> tuple[Any, Any, Any]:
    """Minimise Σ w_i τ_i² over the null space: ``(tau, lam, z)``.

    ``weights`` (na,) positive (numbers or a CasADi vector).
    """
    na = terms.tau_p.shape[0]
    W = ca.diag(ca.vertcat(*[weights[i] for i in range(na)]))
    NtW = terms.N_tau.T @ W
    z = -small_solve(NtW @ terms.N_tau, NtW @ terms.tau_p)
    return terms.tau_p + terms.N_tau @ z, terms.lam_p + terms.N_lam @ z, z


def default_weights(closed: ClosedChain, weights: Mapping[str, float] | None = None) -> np.ndarray:
    """Actuator weights in ``closed.active`` order (default 1 each)."""
    w = dict(weights or {})
    unknown = set(w) - set(closed.active)
    if unknown:
        from sitstand.errors import InputError

        raise InputError(f"weights: {sorted(unknown)[0]!r} is not an actuated joint")
    values = np.array([float(w.get(name, 1.0)) for name in closed.active])
    if np.any(values <= 0):
        from sitstand.errors import InputError

        raise InputError("weights: must be > 0")
    return values
