"""Compiled, vectorised closed-loop inverse dynamics with checks and reactions.

``ClosedLoopInverseDynamics.build(closed)`` compiles one method of
:mod:`sitstand.dynamics.constrained` (default (d), Nakamura–Ghodoussi: one tree
Newton–Euler pass, the closure Jacobian and one m × m closed-form solve) together with
every joint's reaction, the closure residual and the passive Jacobian; calling it on
(N, n) arrays evaluates all samples through :class:`~sitstand.dynamics.compiled.Vectorised`.

Before returning numbers it refuses, with one line naming the sample and the pose,

* a state whose closure residual exceeds ``closure_tol`` (the q given is not closed);
* a Type II singular (or nearly singular) state, naming the measure
  (:class:`~sitstand.mechanism.singularity.SingularityError`),

so that nothing blows up silently. Redundantly actuated chains return the weighted
least-squares distribution and the null space (see :func:`~sitstand.dynamics.constrained.
redundant_terms`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.dynamics.compiled import Vectorised
from sitstand.dynamics.constrained import (
    choose_redundant_split,
    constrained_terms,
    default_weights,
    reactions,
    redundant_terms,
    weighted_distribution,
)
from sitstand.errors import InputError
from sitstand.mechanism.loop import (
    ClosedChain,
    closed_parameter_vector,
    closure,
    format_pose,
    symbolic_closed_copy,
    zero_pattern_compatible,
)
from sitstand.mechanism.singularity import DEFAULT_TOLERANCE, SingularityError, jacobian_measures

CLOSURE_TOLERANCE = 1e-6
"""m: a given q whose loop gap exceeds this is refused."""


@dataclass(frozen=True)
class ClosedLoopResult:
    """Numbers for N samples.

    Attributes:
        tau: (N, na) actuator torques (N·m) / forces (N), ``closed.active`` order.
        lam: (N, m) constraint forces on the loop points (ground frame components), N.
        forces: (N, n, 3) force on link i from link i−1 at joint i, ground frame, N.
        moments: (N, n, 3) moment on link i from link i−1 about frame i's origin, N·m.
        residual: (N,) max |η(q)|, m.
        singularity: (N,) σ_min/σ_max of J_ηφ (Type II measure; 1 if no passive joint).
        null_tau: (N, na, r) internal-load directions (redundant actuation; r = 0 otherwise).
        null_lam: (N, m, r).
        tau_particular, lam_particular: the particular solution the null space adds to.
    """

    tau: np.ndarray
    lam: np.ndarray
    forces: np.ndarray
    moments: np.ndarray
    residual: np.ndarray
    singularity: np.ndarray
    null_tau: np.ndarray
    null_lam: np.ndarray
    tau_particular: np.ndarray
    lam_particular: np.ndarray


def closed_loop_function(closed: ClosedChain, method: str = "nakamura",
                         with_reactions: bool = True, keep_zeros: bool = True,
                         ) -> tuple[ca.Function, tuple[str, ...]]:
    """Per-sample ``casadi.Function``; inputs (q, qd, qdd, p[, w]).

    Outputs, in order: tau, lam, forces (3n), moments (3n), residual, J_passive (m·np,
    column-major), and for redundant chains null_tau (na·r), null_lam (m·r), tau_p, lam_p.
    ``w`` (na actuator weights) exists only for redundant chains. Returns the function
    and the redundant split's ``extras`` (empty if not redundant). ``keep_zeros``: the
    chain's zero entries are structural (see :func:`symbolic_closed_copy`); common
    subexpressions are eliminated (CasADi ``cse``).
    """
    closed_sym, p = symbolic_closed_copy(closed, keep_zeros=keep_zeros)
    n = closed.n
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    eta = closure(closed_sym, q)
    J = ca.jacobian(eta, q)
    Jp = J[:, closed.indices(closed.passive)]
    residual = ca.mmax(ca.fabs(eta))
    inputs = [q, qd, qdd, p]
    names = ["q", "qd", "qdd", "p"]
    redundant = len(closed.passive) < closed.m
    extras: tuple[str, ...] = ()
    extra_out: list[Any] = []
    if redundant:
        extras, free = choose_redundant_split(closed)
        w = ca.SX.sym("w", len(closed.active))
        terms = redundant_terms(closed_sym, q, qd, qdd, extras, free)
        tau, lam, _ = weighted_distribution(terms, w)
        inputs.append(w)
        names.append("w")
        extra_out = [ca.vec(terms.N_tau), ca.vec(terms.N_lam), terms.tau_p, terms.lam_p]
    else:
        t = constrained_terms(closed_sym, q, qd, qdd, method)
        tau, lam = t.tau, t.lam
    outputs = [tau, lam]
    out_names = ["tau", "lam"]
    if with_reactions:
        ne = reactions(closed_sym, q, qd, qdd, lam)
        outputs += [ca.vertcat(*ne.forces), ca.vertcat(*ne.moments)]
    else:
        outputs += [ca.SX.zeros(3 * n), ca.SX.zeros(3 * n)]
    out_names += ["forces", "moments"]
    outputs += [residual, ca.vec(Jp)]
    out_names += ["residual", "J_passive"]
    if redundant:
        outputs += extra_out
        out_names += ["null_tau", "null_lam", "tau_p", "lam_p"]
    f = ca.Function(f"closed_inverse_dynamics_{method.replace('-', '_')}", inputs, outputs,
                    names, out_names, {"cse": True})
    return f, extras


@dataclass
class ClosedLoopInverseDynamics:
    """Compiled closed-loop inverse dynamics; ``result = inverse(Q, QD, QDD)``.

    Build with :meth:`build`. Chains of the same structure reuse the compiled function
    through :meth:`with_closed` (the numbers are a parameter).
    """

    closed: ClosedChain
    function: ca.Function
    vectorised: Vectorised
    parameters: np.ndarray
    extras: tuple[str, ...]
    weights: np.ndarray

    @classmethod
    def build(cls, closed: ClosedChain, method: str = "nakamura", jit: bool = True,
              with_reactions: bool = True, weights: Mapping[str, float] | None = None
              ) -> ClosedLoopInverseDynamics:
        f, extras = closed_loop_function(closed, method, with_reactions)
        shared = (3, 4) if f.n_in() == 5 else (3,)
        return cls(closed, f, Vectorised(f, shared=shared, jit=jit),
                   closed_parameter_vector(closed), extras, default_weights(closed, weights))

    def with_closed(self, closed: ClosedChain) -> ClosedLoopInverseDynamics:
        """The same compiled function for another chain of identical structure and zeros."""
        if not zero_pattern_compatible(self.closed, closed):
            raise InputError(
                f"{closed.name}: not the structure the function was compiled for (a number "
                "that was zero there is not zero here); build a new one"
            )
        return ClosedLoopInverseDynamics(closed, self.function, self.vectorised,
                                         closed_parameter_vector(closed), self.extras,
                                         self.weights)

    def __call__(self, Q: Any, QD: Any, QDD: Any, check: bool = True,
                 closure_tol: float = CLOSURE_TOLERANCE,
                 singular_tol: float = DEFAULT_TOLERANCE,
                 labels: Sequence[str] | None = None) -> ClosedLoopResult:
        """Evaluate N samples (Q, QD, QDD of shape (N, n)); see :class:`ClosedLoopResult`.

        ``check``: refuse unclosed or singular samples (InputError / SingularityError);
        ``labels``: names of the samples for messages (e.g. ``"t = 0.52 s"``).
        """
        closed = self.closed
        n, m, na, npas = closed.n, closed.m, len(closed.active), len(closed.passive)
        Q, QD, QDD = (np.asarray(x, dtype=float).reshape(-1, n) for x in (Q, QD, QDD))
        N = Q.shape[0]
        args = [Q, QD, QDD, self.parameters]
        if self.function.n_in() == 5:
            args.append(self.weights)
        out = self.vectorised(*args)
        tau, lam, forces, moments, residual, Jp = out[:6]
        residual = residual.reshape(N)
        Jp = Jp.reshape(N, npas, m).transpose(0, 2, 1)  # column-major per sample
        if npas:
            _, _, ratio = jacobian_measures(Jp)
        else:
            ratio = np.ones(N)
        if check:
            self._check(Q, residual, ratio, closure_tol, singular_tol, labels, Jp)
        r = len(self.extras)
        if r:
            null_tau = out[6].reshape(N, r, na).transpose(0, 2, 1)
            null_lam = out[7].reshape(N, r, m).transpose(0, 2, 1)
            tau_p, lam_p = out[8], out[9]
        else:
            null_tau, null_lam = np.zeros((N, na, 0)), np.zeros((N, m, 0))
            tau_p, lam_p = tau, lam
        return ClosedLoopResult(tau, lam, forces.reshape(N, n, 3), moments.reshape(N, n, 3),
                                residual, ratio, null_tau, null_lam, tau_p, lam_p)

    def _check(self, Q: np.ndarray, residual: np.ndarray, ratio: np.ndarray, closure_tol: float,
               singular_tol: float, labels: Sequence[str] | None, Jp: np.ndarray) -> None:
        closed = self.closed

        def where(i: int) -> str:
            return labels[i] if labels is not None else f"sample {i}"

        bad = np.flatnonzero(~(residual <= closure_tol))
        if bad.size:
            i = int(bad[np.argmax(residual[bad])])
            raise InputError(
                f"{closed.name}: {where(i)} ({format_pose(closed, Q[i])}): the loop is not "
                f"closed: residual {residual[i]:.3g} m exceeds {closure_tol:.1g} m "
                f"({bad.size} sample(s))"
            )
        bad = np.flatnonzero(~(ratio >= singular_tol))
        if bad.size:
            i = int(bad[np.argmin(ratio[bad])])
            det, smin, _ = jacobian_measures(Jp[i : i + 1])
            raise SingularityError(
                f"{closed.name}: {where(i)} ({format_pose(closed, Q[i])}) is at a Type II "
                f"singularity: J_eta({', '.join(closed.passive)}) has det = {det[0]:.3g}, "
                f"smallest singular value {smin[0]:.3g}, sigma_min/sigma_max = {ratio[i]:.3g} "
                f"(tolerance {singular_tol:.1g}); the actuated joints "
                f"({', '.join(closed.active)}) do not determine the passive ones, so the "
                "torques are unbounded there"
            )


def closed_loop_inverse_dynamics_columns(
    closed: ClosedChain, Q: Any, QD: Any, QDD: Any, labels: Sequence[str] | None = None,
    jit: bool = False,
) -> tuple[list[str], list[np.ndarray], float]:
    """The table a command writes: ``tau_<active>``, ``lambda_x``/``lambda_y`` (per loop
    component; ``lambda_<loop>_<axis>`` if several loops), and ``f<axis>_<joint>``
    reactions; plus the largest closure residual (m).
    """
    inverse = ClosedLoopInverseDynamics.build(closed, jit=jit)
    result = inverse(Q, QD, QDD, labels=labels)
    header: list[str] = [f"tau_{j}" for j in closed.active]
    columns: list[np.ndarray] = [result.tau[:, i] for i in range(len(closed.active))]
    k = 0
    for loop in closed.loops:
        for axis in loop.axes:
            label = "xyz"[axis]
            header.append(f"lambda_{label}" if len(closed.loops) == 1
                          else f"lambda_{loop.name}_{label}")
            columns.append(result.lam[:, k])
            k += 1
    for i, name in enumerate(closed.chain.joint_names):
        for a, component in enumerate("xyz"):
            header.append(f"f{component}_{name}")
            columns.append(result.forces[:, i, a])
    return header, columns, float(np.max(result.residual, initial=0.0))
