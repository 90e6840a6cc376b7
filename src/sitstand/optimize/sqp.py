"""A dense SQP for warm re-solves, on the problem's own exact derivatives.

Why not IPOPT here: a re-solve after a small change (a slider of the live designer)
starts next to the answer with the right active set. An interior-point method cannot use
that: it must move the multipliers of the hundreds of inactive rows back from the
barrier, and each of its iterations factorises a sparse KKT system with every row in it
(aided-spring: 1 800 rows for 48 variables, ~12 ms an iteration of IPOPT's own work,
6–44 iterations from a warm start). An active-set SQP carries the active set over: from
a neighbouring optimum its QPs change a handful of constraints (DAQP, a dual active-set
solver warm-started from the previous multipliers), and each iteration is one exact
Hessian, one Jacobian and a dense 48-variable QP. CasADi's own ``sqpmethod`` was tried
first on this problem: with ``convexify_strategy = "regularize"`` the Hessian's spread
(eigenvalues −5e4 to 7e7) made it crawl (100 iterations, not converged); with
``"eigen-clip"``/``"eigen-reflect"`` it stopped after iteration 0 without a message.

The method (Nocedal & Wright, *Numerical Optimization*, 2nd ed., Algorithm 18.3):

- QP at x: min ½ dᵀ H d + ∇fᵀ d  s.t.  lbx − x ≤ d ≤ ubx − x,  lbg − g ≤ J d ≤ ubg − g,
  with H the exact Hessian of the Lagrangian plus the least curvature in the span of
  the active rows that makes it positive definite where the reduced Hessian is (which
  leaves the QP's answer unchanged on the active face, see
  :func:`_convex_on_active_face`); where the reduced Hessian is not, H's negative
  eigenvalues are reflected (|λᵢ|, floored at 1e-8 of the largest), so that the QP is
  strictly convex;
- globalised by backtracking on the ℓ1 merit f + ν‖violation‖₁ (ν ≥ 1.1 max |λ|), where
  a trial point that cannot be evaluated (NaN) is a rejected step;
- second-order corrections when a full step is rejected, repeated while they cut the
  violation (the constraints' curvature would otherwise cut every step near the answer:
  the Maratos effect);
- converged when the step is below ``step_tol`` and the constraints hold to
  ``feasibility_tol``; then the QP's multipliers are the answer's.

A run that does not converge says so (``converged = False``) and the caller falls back
to IPOPT: the SQP is a fast path, never the only one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.optimize.dense import cholesky_solve, one_blas_thread

_INFINITY = 1e30  # DAQP's infinity
_EQUALITY = 5  # DAQP's sense flag of an equality row
_LEAST_CURVATURE = 1e-6  # of max |Hᵢᵢ|: the Schur complement's floor (_convex_on_active_face)
MAX_CORRECTIONS = 4  # second-order corrections of a rejected full step (_line_search)
_SCREEN = 1e-3  # a QP's first rows: those within this step of a bound (dense_qp)


class _Buffered:
    """A CasADi function called on preallocated NumPy arrays (no conversion per call).

    ``Function.buffer()`` evaluates straight into the arrays' memory: converting a
    1800 × 48 Jacobian from a DM costs 1–4 ms, more than evaluating it.
    """

    def __init__(self, f: ca.Function, *fixed: np.ndarray) -> None:
        self._buffer, self._eval = f.buffer()
        self.inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self.outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, array in enumerate(self.inputs):
            self._buffer.set_arg(i, memoryview(array))  # type: ignore[call-arg,arg-type]
        for i, array in enumerate(self.outputs):
            self._buffer.set_res(i, memoryview(array))  # type: ignore[call-arg,arg-type]
        for i, value in enumerate(fixed):
            self.inputs[i + 1][:] = value

    def __call__(self, *args: Any) -> list[np.ndarray]:
        for array, value in zip(self.inputs, args):
            if value is not None:  # None: keep the fixed value (p, σ)
                array[:] = value
        self._eval()
        return self.outputs


@dataclass
class NlpEvaluators:
    """The NLP's value, derivatives and Lagrangian Hessian as NumPy calls, at fixed p.

    Built from a structured :class:`~sitstand.optimize.nlp.CompiledProblem`
    (``derivative_options``: ``grad_f``, ``jac_g``, ``hess_lag``).

    The last first-order evaluation is kept, with the point it was taken at, until the
    parameters change: the back-off's next solve starts where the last one ended (the
    same x, the bounds moved), with what the last one's final iteration evaluated. (The
    last Hessian too, as a chord step, was tried: 1.3 ms a solve, but it moved where
    the spring preset's relaxed back-off ended, and the interior point then stalled
    from there on the full problem.)
    """

    value: _Buffered  # (x, p) -> (f, g)
    gradient: _Buffered  # (x, p) -> (f, ∇f)
    jacobian: _Buffered  # (x, p) -> (g, J nonzeros)
    hessian: _Buffered  # (x, p, σ, λ_g) -> triu(H) nonzeros
    jac_index: np.ndarray  # flat indices of J's nonzeros in a dense (m, n) array
    hess_rows: np.ndarray
    hess_cols: np.ndarray
    m: int
    n: int
    _first: tuple[np.ndarray, tuple[float, np.ndarray, np.ndarray, np.ndarray]] | None = None
    """(x, :meth:`first_order` at x) of the last call, or None."""

    @classmethod
    def of(cls, compiled: Any, p: np.ndarray) -> NlpEvaluators:
        """From a structured :class:`~sitstand.optimize.nlp.CompiledProblem`."""
        d = compiled.derivative_options
        return cls.of_functions(compiled.nlp_function, d["grad_f"], d["jac_g"], d["hess_lag"], p)

    @classmethod
    def of_functions(cls, value: ca.Function, gradient: ca.Function, jacobian: ca.Function,
                     hessian: ca.Function, p: np.ndarray) -> NlpEvaluators:
        """From CasADi functions shaped as IPOPT's: ``(x, p) -> (f, g)``,
        ``(x, p) -> (f, ∇f)``, ``(x, p) -> (g, J)``, ``(x, p, σ, λ_g) -> triu(H)``."""
        m, n = jacobian.sparsity_out(1).shape
        rows, cols = (np.asarray(v, dtype=int) for v in jacobian.sparsity_out(1).get_triplet())
        h_rows, h_cols = (np.asarray(v, dtype=int)
                          for v in hessian.sparsity_out(0).get_triplet())
        p = np.asarray(p, dtype=float)
        return cls(
            _Buffered(value, p), _Buffered(gradient, p), _Buffered(jacobian, p),
            _Buffered(hessian, p, np.ones(1)), rows * n + cols, h_rows, h_cols, m, n,
        )

    def set_parameters(self, p: np.ndarray) -> None:
        for f in (self.value, self.gradient, self.jacobian, self.hessian):
            f.inputs[1][:] = p
        self._first = None

    def f_g(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        f, g = self.value(x)
        return float(f[0]), g.copy()

    def first_order(self, x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """f, ∇f (n,), g (m,), J (m, n) dense; read-only arrays (kept for the next call
        at the same x: 0.55 ms for the aided-spring's)."""
        if self._first is not None and np.array_equal(self._first[0], x):
            return self._first[1]
        f, grad = self.gradient(x)
        g, nz = self.jacobian(x)
        J = np.zeros(self.m * self.n)
        J[self.jac_index] = nz
        out = (float(f[0]), grad.copy(), g.copy(), J.reshape(self.m, self.n))
        for array in out[1:]:
            array.flags.writeable = False
        self._first = (np.array(x, dtype=float), out)
        return out

    def lagrangian_hessian(self, x: np.ndarray, lam_g: np.ndarray) -> np.ndarray:
        """∇²(f + λ_gᵀ g) (n, n), symmetric."""
        (nz,) = self.hessian(x, None, None, lam_g)
        H = np.zeros((self.n, self.n))
        H[self.hess_rows, self.hess_cols] = nz
        return H + np.triu(H, 1).T


@dataclass(frozen=True)
class SQPOptions:
    """Stopping and globalisation settings (the defaults are what the tests use).

    Attributes:
        max_iter: SQP iterations before giving up (the caller falls back: a cold
            solve or IPOPT, 0.2–0.3 s on the six-bar). A re-solve next to an optimum takes 3–7;
            one that the change moves further, with the active set changing by a few
            rows each iteration, takes up to ~18. Measured on 30 changes of the spring
            rise at k = 800 N/m (the resolve benchmark's 10 and 20 seeded ones, each
            from the nominal prediction): 10 iterations answered 25 (the rest fell back,
            median 48.6 ms, p90 233 ms), 20 answered all 30 (p90 69 ms), and the same 27
            were at the cold solve's optimum from the same motion (the other 3, the
            same with both, 4–6e-5 below it). The designer's walk: p95 218–322 → 98–108
            ms, 46 → 49 of 50 steps answered by the SQP. (Before the interior point's
            projected start, whose optimum the benchmarks now start from, 10 answered 17
            and 18 of 20 seeded subject changes and 15 one more.)
        step_tol: converged when ‖d‖∞ ≤ step_tol …
        feasibility_tol: … and every bound and row holds to this (in their own units).
        resolved_step: a line search that fails on a step below this (and feasible) is
            convergence: the merit's change is then below its rounding (measured: an
            aided-spring re-solve converging linearly, by 4× an iteration, failed its
            line search at ‖d‖∞ = 2.8e-8 with the objective 2e-9 from IPOPT's).
        hessian_floor: reflected eigenvalues are at least this fraction of the largest.
        reuse_step: after a full step of at most this (‖·‖∞) that kept the active set,
            the next QP keeps the last Hessian instead of evaluating a new one (1.6 ms
            of an aided-spring iteration's ~3): the step it gives differs from Newton's
            by O(‖last step‖ · ‖step‖), below what the stopping rule sees. On the 20
            seeded subject changes it saved 3.7 of 13.4 Hessians a re-solve from
            IPOPT's rise and 4.1 of 14.9 from the interior point's (1e-5: 2.6 and 2.9),
            every answer the same to 1e-11.
        finishing, finish_step: after ``max_iter`` iterations, at most ``finishing``
            more while the last step was a full one of at most ``finish_step``
            (‖·‖∞). A run converging quadratically a step or two short of the stopping
            rule finishes: measured, ‖d‖∞ between 3.6e-8 and 5.0e-5 at iteration 10 in
            five aided-spring re-solves (of the benchmarks' changes), each a cold
            solve of ~0.2 s before. A run still travelling does not (then, with 10
            iterations, those that went on for 15–20 reached other optima). Of the
            five, two ended at another optimum than the cold solve from the same
            motion: 0.59 % below it (the best that a cold ``predict`` finds) and 8.9e-5
            above it.
    """

    max_iter: int = 20
    finishing: int = 3
    finish_step: float = 1e-4
    step_tol: float = 1e-8
    resolved_step: float = 1e-6
    feasibility_tol: float = 1e-8
    hessian_floor: float = 1e-8
    reuse_step: float = 1e-4


@dataclass
class SQPOutcome:
    """Where the SQP stopped. ``x``/``lam_x``/``lam_g`` are the last iterate's."""

    converged: bool
    message: str
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    f: float
    g: np.ndarray
    iterations: int
    qp_iterations: int
    worst_violation: float = np.inf
    stationarity: float = np.inf  # ‖∇f + Jᵀλ_g + λ_x‖∞ at x (= ‖H d‖∞ of the last QP)


def _violation(x: np.ndarray, g: np.ndarray, b: dict[str, np.ndarray]) -> float:
    """‖violation‖₁ of the bounds and rows (NaN counts as infinite)."""
    with np.errstate(invalid="ignore"):
        v = (np.maximum(np.maximum(b["lbx"] - x, x - b["ubx"]), 0.0).sum()
             + np.maximum(np.maximum(b["lbg"] - g, g - b["ubg"]), 0.0).sum())
    return float(v) if np.isfinite(v) else np.inf


def _worst(x: np.ndarray, g: np.ndarray, b: dict[str, np.ndarray]) -> float:
    with np.errstate(invalid="ignore"):
        v = max(np.maximum(np.maximum(b["lbx"] - x, x - b["ubx"]), 0.0).max(initial=0.0),
                np.maximum(np.maximum(b["lbg"] - g, g - b["ubg"]), 0.0).max(initial=0.0))
    return float(v) if np.isfinite(v) else np.inf


def _convex_on_active_face(H: np.ndarray, J: np.ndarray, dual: np.ndarray, n: int,
                           floor: float) -> np.ndarray:
    """H made positive definite with the least change, and none on the active face.

    The active rows (those with non-zero multipliers) fix the step's component in their
    span, ``Yᵀd`` for an orthonormal basis Y of it (from the SVD of the rows, each
    normalised); Z is the rest of the basis. H is positive definite exactly when the
    reduced Hessian ``ZᵀHZ`` and the Schur complement ``S = Hyy − Hyz Hzz⁻¹ Hzy`` are.
    So where the reduced Hessian is positive definite, only S's eigenvalues below
    ``ε = 1e-6 max |Hᵢᵢ|`` are lifted to ε, along their eigenvectors (in span Y): the
    QP's answer on the active face is unchanged, and the change elsewhere is as small
    as positive definiteness allows. H is indefinite along directions the active rows
    forbid (the ground point's, −5e4).

    Measured on 20 seeded subject changes of the spring rise (mass ±5 %, stature ±3 %,
    k = 800 N/m, re-solved from IPOPT's rise), against the two earlier forms:

    - ``Σ ρᵢ aᵢaᵢᵀ`` over the active rows, ρᵢ = max |Hᵢᵢ| / |aᵢ|², then H's negative
      eigenvalues reflected: the active rows include pairs of the same row at
      neighbouring samples, nearly parallel (singular values of 6e-4 normalised), and a
      penalty along each row barely reaches their difference, so H stayed indefinite,
      the reflection changed the reduced Hessian and the convergence was linear (|d|
      by a factor 0.18 an iteration). 10 of 20 re-solves converged within 10 iterations.
    - ``ρ Y Yᵀ`` with ρ = max(0, −λ_min(S)) + max |Hᵢᵢ|: quadratic on a fixed active set,
      but a penalty that large along every active row's direction bends the step
      whenever the QP drops one of them, and the active set cycled between two rows
      (10 of 20).
    - The least lift (this): 17 of 20, in 3–7 iterations (ε from 1e-8 to 1e-5 gave the
      same).

    Where the reduced Hessian is not positive definite (the active set still moving),
    ``H + max |Hᵢᵢ| Y Yᵀ``'s negative eigenvalues are reflected (|λᵢ|, floored at
    ``floor`` of the largest), so that the QP is strictly convex.
    """
    scale = float(np.abs(np.diag(H)).max()) or 1.0
    active = np.flatnonzero(dual != 0.0)
    if not active.size:
        return _convexified(H, floor)
    on_x, on_g = active[active < n], active[active >= n] - n  # rows of [I; J], in order
    A = np.concatenate([np.eye(n)[on_x], J[on_g]])
    A = A / np.maximum(np.linalg.norm(A, axis=1, keepdims=True), 1e-300)
    _, values, vt = np.linalg.svd(A)
    rank = int((values > 1e-10 * values[0]).sum())
    Y, Z = vt[:rank].T, vt[rank:].T
    HZ = H @ Z
    try:
        factor = np.linalg.cholesky(Z.T @ HZ)
    except np.linalg.LinAlgError:
        return _convexified(H + scale * (Y @ Y.T), floor)
    HYZ = Y.T @ HZ
    schur = Y.T @ H @ Y - HYZ @ cholesky_solve(factor, HYZ.T)
    s_values, s_vectors = np.linalg.eigh(schur)
    lift = np.maximum(_LEAST_CURVATURE * scale - s_values, 0.0)
    directions = Y @ s_vectors
    return H + (directions * lift) @ directions.T


def _convexified(H: np.ndarray, floor: float) -> np.ndarray:
    """H with its eigenvalues' magnitudes, floored at ``floor`` of the largest (and of 1).

    H itself where that changes nothing: every eigenvalue is at least the floor when
    ``H − floor·max(‖H‖_F, 1)·I`` has a Cholesky factor (‖H‖_F ≥ max |λ|), 10 µs on
    the unaided rise's 45 × 45 against 0.18 ms for the eigendecomposition, whose
    reconstruction would give H back only to rounding.
    """
    shift = floor * max(float(np.linalg.norm(H)), 1.0)
    try:  # (LAPACK's factorisation fails on a NaN too: then the eigenvalues decide)
        np.linalg.cholesky(H - shift * np.eye(len(H)))
        return H
    except np.linalg.LinAlgError:
        pass
    # On one BLAS thread (sqp): with OpenBLAS's two threads on busy cores, 24-28 ms.
    values, vectors = np.linalg.eigh(H)
    lowest = floor * max(float(np.abs(values).max()), 1.0)
    return (vectors * np.maximum(np.abs(values), lowest)) @ vectors.T


def dense_qp(H: np.ndarray, grad: np.ndarray, J: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             sense: np.ndarray, dual: np.ndarray) -> tuple[np.ndarray | None, np.ndarray, int]:
    """DAQP on min ½dᵀHd + gradᵀd, lo ≤ [I; J] d ≤ hi; (d, multipliers, iterations).

    On the rows that can bind only: DAQP's set-up is linear in the rows (0.44 ms for the
    aided-spring's 1 800, most of them far from their bounds). So it first sees the rows
    with a multiplier or within ``_SCREEN`` of a bound (in the row's own units scaled by
    its ℓ1 norm: the step ‖d‖∞ that could reach it); then every row left out is checked
    at the answer, the violated ones join and it solves again, from its multipliers,
    until none is. The answer is the whole QP's: the rows left out hold with zero
    multipliers, which completes its KKT conditions (H positive definite: unique).
    """
    import daqp

    n = len(grad)
    hi, lo = np.minimum(hi, _INFINITY), np.maximum(lo, -_INFINITY)
    lo_g, hi_g = lo[n:], hi[n:]
    reach = np.minimum(hi_g, -lo_g) / np.maximum(np.abs(J).sum(axis=1), 1e-300)
    keep = (reach <= _SCREEN) | (dual[n:] != 0) | (sense[n:] == _EQUALITY)
    iterations = 0
    while True:
        rows = np.flatnonzero(keep)
        picked = np.concatenate([np.arange(n), n + rows])
        # (a copy of grad: DAQP takes writable arrays, and first_order's are read-only)
        d, _, flag, info = daqp.solve(H, np.array(grad), J[rows], hi[picked], lo[picked],
                                      sense[picked], dual_start=dual[picked])
        iterations += int(info.get("iterations", 0))
        if flag < 1:
            return None, dual, iterations
        d = np.asarray(d)
        lin = J @ d
        joining = ~keep & ((lin > hi_g) | (lin < lo_g))
        if not joining.any():
            lam = np.zeros_like(dual)
            lam[picked] = info["lam"]
            return d, lam, iterations
        dual = dual.copy()
        dual[picked] = info["lam"]
        keep |= joining


def sqp(
    ev: NlpEvaluators,
    x: np.ndarray,
    lam_x: np.ndarray,
    lam_g: np.ndarray,
    bounds: dict[str, np.ndarray],
    options: SQPOptions = SQPOptions(),
) -> SQPOutcome:
    """Solve from (x, λ) by SQP; see the module docstring.

    Args:
        ev: the problem's evaluators at its parameter values.
        x: (n,) start; lam_x (n,), lam_g (m,): start multipliers (CasADi's signs:
            positive at an active upper bound).
        bounds: ``lbx``, ``ubx`` (n,), ``lbg``, ``ubg`` (m,).

    The dense algebra runs on one BLAS thread, as the interior point's
    (:func:`~sitstand.optimize.dense.one_blas_thread`).
    """
    with one_blas_thread():
        return _sqp(ev, x, lam_x, lam_g, bounds, options)


def _sqp(ev: NlpEvaluators, x: np.ndarray, lam_x: np.ndarray, lam_g: np.ndarray,
         bounds: dict[str, np.ndarray], options: SQPOptions) -> SQPOutcome:
    b = bounds
    n = len(x)
    x = np.asarray(x, dtype=float).copy()
    equal = np.concatenate([b["lbx"] == b["ubx"], b["lbg"] == b["ubg"]])
    sense = np.where(equal, _EQUALITY, 0).astype(np.int32)
    try:
        f, grad, g, J = ev.first_order(x)
    except RuntimeError as error:
        return SQPOutcome(False, f"evaluation failed: {error}", x, lam_x, lam_g, np.nan,
                          np.zeros(ev.m), 0, 0)
    dual = np.concatenate([lam_x, lam_g])
    # An interior-point solution's multipliers are never exactly zero (about μ/slack on
    # an inactive row); DAQP reads the initial active set from their signs, and the
    # active face's term from which are non-zero, so the tiny ones are inactive rows:
    # below 1e-6 of the largest, or moving f by less than 1e-10 of itself per unit. At
    # the unaided rise's optimum (no bound active) every multiplier is ≤ 2.5e-7, 1.6e-11
    # of f, and relative to the largest alone all 45 bounds looked active; at the spring
    # rise's the 20 above 1e-6 of the largest are ~1e-9 of f or more; 1e-8 of f dropped 11
    # of them (and changed where the back-off's walk ended). Not by the bounds' gaps:
    # the changed parameters move g off the previous optimum's bounds.
    tiny = max(1e-6 * float(np.abs(dual).max()), 1e-10 * max(1.0, abs(f)))
    dual = np.where(np.abs(dual) > tiny, dual, 0.0)
    penalty = 1.0
    qp_iterations = 0
    reuse = False  # the last iteration's H (see SQPOptions.reuse_step)
    last_step = np.inf  # ‖α d‖∞ of the last iteration
    iteration = 0
    while iteration < options.max_iter + options.finishing:
        if iteration >= options.max_iter and last_step > options.finish_step:
            break
        if not (np.isfinite(f) and np.all(np.isfinite(grad)) and np.all(np.isfinite(J))):
            return SQPOutcome(False, "not finite", x, dual[:n], dual[n:], f, g, iteration,
                              qp_iterations)
        if not reuse:
            H = _convex_on_active_face(ev.lagrangian_hessian(x, dual[n:]), J, dual, n,
                                       options.hessian_floor)
        lo = np.concatenate([b["lbx"] - x, b["lbg"] - g])
        hi = np.concatenate([b["ubx"] - x, b["ubg"] - g])
        d, new_dual, k = dense_qp(H, grad, J, lo, hi, sense, dual)
        qp_iterations += k
        if d is None:
            return SQPOutcome(False, "QP failed", x, dual[:n], dual[n:], f, g, iteration,
                              qp_iterations)
        violation = _violation(x, g, b)
        worst = _worst(x, g, b)
        if np.abs(d).max() <= options.step_tol and worst <= options.feasibility_tol:
            return SQPOutcome(True, "converged", x, new_dual[:n], new_dual[n:], f, g,
                              iteration, qp_iterations, worst, float(np.abs(H @ d).max()))
        penalty = max(penalty, 1.1 * float(np.abs(new_dual).max()))
        merit = f + penalty * violation
        slope = float(grad @ d) - penalty * violation  # directional derivative bound
        step = _line_search(ev, x, d, merit, slope, penalty, b, H, grad, J, g, sense, new_dual)
        if step is None:
            if np.abs(d).max() <= options.resolved_step and worst <= options.feasibility_tol:
                # Below what the merit resolves in double precision (its decrease would
                # be ~1e-12 of its value): x is the answer to that precision.
                return SQPOutcome(True, "converged (merit resolution)", x, new_dual[:n],
                                  new_dual[n:], f, g, iteration, qp_iterations, worst,
                                  float(np.abs(H @ d).max()))
            return SQPOutcome(False, "line search failed", x, dual[:n], dual[n:], f, g,
                              iteration, qp_iterations)
        alpha, x_new = step
        last_step = float(np.abs(x_new - x).max()) if alpha == 1.0 else np.inf
        reuse = (last_step <= options.reuse_step
                 and np.array_equal(new_dual != 0, dual != 0))
        x = x_new
        dual = dual + alpha * (new_dual - dual)
        try:
            f, grad, g, J = ev.first_order(x)
        except RuntimeError as error:
            return SQPOutcome(False, f"evaluation failed: {error}", x, dual[:n], dual[n:],
                              np.nan, g, iteration + 1, qp_iterations)
        iteration += 1
    return SQPOutcome(False, "maximum iterations", x, dual[:n], dual[n:], f, g,
                      iteration, qp_iterations)


def _line_search(
    ev: NlpEvaluators, x: np.ndarray, d: np.ndarray, merit: float, slope: float,
    penalty: float, b: dict[str, np.ndarray], H: np.ndarray, grad: np.ndarray,
    J: np.ndarray, g: np.ndarray, sense: np.ndarray, dual: np.ndarray,
) -> tuple[float, np.ndarray] | None:
    """(α, x + α d) with sufficient decrease of the ℓ1 merit, trying second-order
    corrections of the full step first when the full step is rejected."""

    def at(z: np.ndarray) -> tuple[float, float, np.ndarray | None]:
        """(ℓ1 merit, violation, g) at z; (inf, inf, None) where it cannot be evaluated."""
        try:
            fz, gz = ev.f_g(z)
        except RuntimeError:
            return np.inf, np.inf, None
        violation = _violation(z, gz, b)
        value = fz + penalty * violation
        return (value if np.isfinite(value) else np.inf), violation, gz

    decrease = 1e-4 * min(slope, 0.0)
    full = x + d
    value, new_violation, g_step = at(full)
    if value <= merit + decrease:
        return 1.0, full
    # Second-order corrections: the QP again with the rows' values at x + step, so that
    # the corrected step follows the constraints' curvature; repeated while each cuts
    # the violation by 1 % or more, at most MAX_CORRECTIONS times (IPOPT's max_soc and
    # kappa_soc). One was not always enough: on a curved face the first correction can
    # swap which rows bind and still overshoot (measured on a designer walk's change:
    # merit +0.033 after one, −0.040 after two, where the step was cut to 1/128 before).
    step, violation = d, np.inf
    for _ in range(MAX_CORRECTIONS):
        if g_step is None or not (np.isfinite(new_violation)
                                  and new_violation <= 0.99 * violation):
            break
        violation = new_violation
        shift = g_step - J @ step
        lo = np.concatenate([b["lbx"] - x, b["lbg"] - shift])
        hi = np.concatenate([b["ubx"] - x, b["ubg"] - shift])
        corrected, _, _ = dense_qp(H, grad, J, lo, hi, sense, dual)
        if corrected is None:
            break
        value, new_violation, g_step = at(x + corrected)
        if value <= merit + decrease:
            return 1.0, x + corrected
        step = corrected
    alpha = 0.5
    for _ in range(30):
        trial = x + alpha * d
        if at(trial)[0] <= merit + alpha * decrease:
            return alpha, trial
        alpha *= 0.5
    return None
