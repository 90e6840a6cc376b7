"""A dense primal-dual interior point for small NLPs with many rows (the fast cold path).

Why not IPOPT alone: these problems have tens of variables and thousands of rows (the
aided-spring rise: 48 variables, 1 800 rows). IPOPT factorises the sparse KKT system of
every row and slack (3 648 unknowns) with MUMPS, and on this problem's indefinite
Hessian it refactorises several times an iteration to correct the inertia (38 of 63
iterations of the aided-spring solve): 13–17 ms an iteration, of which the exact
Hessian is 2.3 ms. Here the rows' slacks and multipliers are eliminated (each row is a
diagonal term), which leaves one dense n × n system,

    (W + Σₓ + Aᵀ Σ_s A) dx = r,

formed by one (m × n)ᵀ(m × n) product and factorised by Cholesky (48 × 48: microseconds),
so an inertia correction costs almost nothing.

The method is IPOPT's, simplified (Wächter & Biegler, *Math. Program.* 106, 2006):

- the problem ``min f(x)  s.t.  lbx ≤ x ≤ ubx,  lbg ≤ g(x) ≤ ubg``, scaled as IPOPT's
  gradient-based scaling does (the objective and each row so that its gradient at the
  start is at most 100), its bounds relaxed by 1e-8 relative (IPOPT's
  ``bound_relax_factor``); each row gets a slack s, ``g(x) − s = 0``, and every finite
  bound of x and s a logarithmic barrier with weight μ;
- primal-dual Newton steps on the barrier problem's optimality conditions, the bound
  multipliers and the slacks eliminated (above); where the condensed matrix is not
  positive definite, δI is added (IPOPT's rule: 1e-4 first, then ×100, then ×8; a
  third of the last δ to start the next iteration);
- the fraction-to-the-boundary rule (τ = max(0.99, 1 − μ)) for primal and dual steps;
- a filter line search on (infeasibility, barrier objective) with IPOPT's switching
  and Armijo conditions; no second-order corrections, and no restoration phase inside
  the iterations (but see below);
- the monotone barrier update (μ ← min(0.2 μ, μ^1.5) when the barrier problem is
  solved to 10 μ) from μ = 0.01, down until the barrier's gap (about μ per bound) is
  below 1e-10 of the scaled objective: stopping at IPOPT's floor (1e-9) left the
  objective 1e-6–1e-5 above IPOPT's where the start's gradient made the scaling small.
  IPOPT's own first μ, 0.1, took 30 % fewer iterations on the aided-spring rise, but
  on the cycle's sit-down it carried the start (the reversed rise, near the optimum)
  away to another local optimum, 10 564 against the 8 562 that IPOPT and μ = 0.01 (and
  1e-3, 1e-4) reach from it and from the default start;
- converged when the scaled KKT error (IPOPT's, with its s_d and s_c) is below
  ``tol``.

A start that violates rows is first moved onto them by a few Gauss–Newton projections
(:func:`_projected`: the shortest step to the rows' linearisation, a dense QP), where
they admit one: from an infeasible start the slacks' fraction-to-the-boundary rule
otherwise cuts the first barrier problem's steps short (``InteriorOptions.projection``).
From a start far from feasible (the random starts of a multistart) its steps can
shrink to nothing: the fraction-to-the-boundary rule cuts each to the slacks' 1e-3
while the rows stay violated by ~1e4. After ``stall`` very short steps in a row or
``crawl`` short ones, it begins once more from the start made feasible by a
Levenberg–Marquardt restoration of the rows alone (:func:`_restored`; IPOPT's
restoration phase, simplified: outside the iterations, without the objective). Where
that fails too, or the line search does, it says so (``converged = False``) and the
caller solves with IPOPT from the same start (:func:`sitstand.optimize.solve.solve`): a
fast path, never the only one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sitstand.optimize.dense import cholesky_solve, one_blas_thread

_RELAX = 1e-8  # IPOPT's bound_relax_factor
_PUSH = 1e-2  # IPOPT's bound_push and bound_frac


@dataclass(frozen=True)
class InteriorOptions:
    """Stopping rules (defaults: IPOPT's where it has one).

    Attributes:
        tol: the scaled KKT error to stop at (IPOPT's ``tol``).
        max_iter: iterations before giving up.
        mu_init: the first barrier weight (IPOPT's is 0.1; see the module docstring).
        mu_min: the barrier weight's floor, unless the gap rule asks for less.
        gap: the barrier's gap to reach, relative to the scaled objective.
        stall: give up after this many steps in a row shorter than ``short_step``.
        short_step: a step length (fraction of the Newton step) that counts as short.
        crawl: give up after this many steps in a row shorter than ``crawl_step``: the
            fraction-to-the-boundary rule cutting every step from a start far from
            feasible. Measured on the aided-spring preset's 8 relaxed starts: the one
            such start took 188 steps below 0.05 in a row and then failed its line
            search (0.72 s; IPOPT then solved it from the same start); the 6 that
            converged had at most 12 in a row, the other failure 16.
        crawl_step: see ``crawl``.
        retries: a failed line search is tried again this many times, each with the
            step regularised more (δ at least 100 × the last, and 1e-5, 1e-4, 1e-3 of
            the condensed matrix's largest diagonal entry: a shorter step, nearer
            steepest descent). On the aided-spring preset's relaxed starts it turned
            a failure at iteration 100 (a nearly singular matrix, |dx|∞ = 91) into
            convergence at 129, at the optimum the other starts reach; the starts
            that converged without it are unchanged (it acts only on a failure).
        restoration: a run that stalls or crawls (above) is begun again once, from
            its start made feasible by at most this many Levenberg–Marquardt steps on
            the rows' violation (:func:`_restored`; 0: give up at once). Measured
            (December 24, late) on the 7 random starts of the aided preset's relaxed
            problem, which violate its rows by 8e3–6e5: 6 were made feasible (to 6e-7)
            in 27–60 steps, and from there the barrier method reached IPOPT's optimum
            (13 991.15): 133–184 iterations and 0.29–0.34 s a start, the crawl and the
            restoration included, where IPOPT took 241–347 iterations and 1.3–2.1 s;
            the seventh stayed infeasible (IPOPT: infeasible, 380 iterations, 2 s)
            and goes to IPOPT after 0.14 s. The spring rise's one random start that
            crawled reaches the others' optimum (6 165.68). A run that converges
            never restores.
        projection: a start that violates rows is first moved onto them by at most
            this many Gauss–Newton projections (:func:`_projected`; 0: from the start
            as it is). From an infeasible start the slacks' fraction-to-the-boundary
            rule cut the first barrier problem's steps to 0.002–0.3 of the Newton
            step: from the aided-spring's default start (589 rows violated, by up to
            1 816) 54 of its 87 iterations were at the first μ, each barrier problem
            after it 7–9. Measured (December 25) from the default and 5 seeded starts
            of the aided-spring and aided presets' relaxed and full problems, and from
            the relaxed optimum of 6 subjects' full problems (mass ±20 %, stature
            ±7 %): where the projection reached the rows (3–6 steps, 5–7 ms) the
            barrier method took 33–62 iterations against 51–99, the same optimum (to
            4e-8; once 9.6e-7 lower); from the random starts far from feasible the
            first linearisation has no feasible step, and nothing changes. With the
            device fixed (k = 800 N/m) the nearest point on the rows can lie in another
            basin: of 27 subjects' full problems from the relaxed optimum, 4 ended
            lower and 4 higher (±3 %; docs/speed.md, "A projected start").
    """

    tol: float = 1e-8
    max_iter: int = 300
    mu_init: float = 0.01
    mu_min: float = 1e-11
    gap: float = 1e-10
    stall: int = 8
    short_step: float = 1e-3
    crawl: int = 20
    crawl_step: float = 0.05
    retries: int = 3
    restoration: int = 60
    projection: int = 10


@dataclass
class InteriorOutcome:
    """Where the interior point stopped (CasADi's signs for the multipliers: positive at
    an active upper bound)."""

    converged: bool
    message: str
    x: np.ndarray  # (n,)
    lam_x: np.ndarray  # (n,)
    lam_g: np.ndarray  # (m,)
    f: float
    g: np.ndarray  # (m,)
    iterations: int
    factorizations: int
    kkt_error: float  # the scaled KKT error at x (μ = 0)


def _pushed(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """v moved inside [lo, hi] by IPOPT's bound push (1e-2 relative, at most half the
    range)."""
    both = np.isfinite(lo) & np.isfinite(hi)
    half = np.where(both, 0.5 * (hi - lo), np.inf)
    low_push = np.minimum(np.where(np.isfinite(lo), _PUSH * np.maximum(1, np.abs(lo)), 0), half)
    high_push = np.minimum(np.where(np.isfinite(hi), _PUSH * np.maximum(1, np.abs(hi)), 0), half)
    v = np.where(np.isfinite(lo), np.maximum(v, lo + low_push), v)
    return np.where(np.isfinite(hi), np.minimum(v, hi - high_push), v)


def _relaxed(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return lo - _RELAX * np.maximum(1, np.abs(lo)), hi + _RELAX * np.maximum(1, np.abs(hi))


def _longest(v: np.ndarray, dv: np.ndarray, tau: float) -> float:
    """The largest α ≤ 1 with v + α dv ≥ (1 − τ) v (v > 0)."""
    shrinking = dv < 0
    if not shrinking.any():
        return 1.0
    return min(1.0, float(np.min(-tau * v[shrinking] / dv[shrinking])))


class _Barrier:
    """Variables w with log barriers on their finite bounds, and the bounds' multipliers.

    ``w`` (k,), ``lo``/``hi`` (k,) (±inf where unbounded), ``zl``/``zu`` (k,) ≥ 0.
    """

    def __init__(self, w: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        self.w, self.lo, self.hi = w, lo, hi
        self.has_lo, self.has_hi = np.isfinite(lo), np.isfinite(hi)
        self.zl = self.has_lo.astype(float)  # IPOPT's bound_mult_init_val = 1
        self.zu = self.has_hi.astype(float)
        self.count = int(self.has_lo.sum() + self.has_hi.sum())
        self._gaps_of: np.ndarray | None = None
        self._gaps: tuple[np.ndarray, np.ndarray] = (w, w)

    def gaps(self, w: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The distances to the lower and upper bounds at w (default: ``self.w``); 1 where
        there is none. Kept for the last w asked about: an iteration asks ~10 times about
        the same point (the iterates are new arrays, never changed in place)."""
        w = self.w if w is None else w
        if w is not self._gaps_of:
            self._gaps = (np.where(self.has_lo, w - self.lo, 1.0),
                          np.where(self.has_hi, self.hi - w, 1.0))
            self._gaps_of = w
        return self._gaps

    def sigma(self) -> np.ndarray:
        """The barrier's primal-dual Hessian, diagonal (k,)."""
        low, high = self.gaps()
        return np.where(self.has_lo, self.zl / low, 0) + np.where(self.has_hi, self.zu / high, 0)

    def gradient(self, mu: float) -> np.ndarray:
        low, high = self.gaps()
        return -np.where(self.has_lo, mu / low, 0) + np.where(self.has_hi, mu / high, 0)

    def value(self, mu: float, w: np.ndarray) -> float:
        """−μ Σ log(gaps) at w (inf outside the bounds)."""
        low, high = self.gaps(w)
        if np.any(low[self.has_lo] <= 0) or np.any(high[self.has_hi] <= 0):
            return np.inf
        return float(-mu * (np.log(low[self.has_lo]).sum() + np.log(high[self.has_hi]).sum()))

    def dual_steps(self, mu: float, dw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        low, high = self.gaps()
        dzl = np.where(self.has_lo, mu / low - self.zl - self.zl / low * dw, 0)
        dzu = np.where(self.has_hi, mu / high - self.zu + self.zu / high * dw, 0)
        return dzl, dzu

    def longest_primal(self, dw: np.ndarray, tau: float) -> float:
        low, high = self.gaps()
        return min(_longest(low[self.has_lo], dw[self.has_lo], tau),
                   _longest(high[self.has_hi], -dw[self.has_hi], tau))

    def longest_dual(self, dzl: np.ndarray, dzu: np.ndarray, tau: float) -> float:
        return min(_longest(self.zl[self.has_lo], dzl[self.has_lo], tau),
                   _longest(self.zu[self.has_hi], dzu[self.has_hi], tau))

    def gap_products(self) -> np.ndarray:
        """Each finite bound's gap times its multiplier (the complementarity is this − μ)."""
        low, high = self.gaps()
        return np.concatenate([(low * self.zl)[self.has_lo], (high * self.zu)[self.has_hi]])

    def keep_near_central(self, mu: float, kappa: float = 1e10) -> None:
        """IPOPT's κ_Σ safeguard: each multiplier within [μ/(κ gap), κ μ/gap]."""
        low, high = self.gaps()
        self.zl = np.where(self.has_lo, np.clip(self.zl, mu / (kappa * low), kappa * mu / low), 0)
        self.zu = np.where(self.has_hi, np.clip(self.zu, mu / (kappa * high), kappa * mu / high),
                           0)


def interior_point(
    ev: Any,
    x0: np.ndarray,
    bounds: dict[str, np.ndarray],
    options: InteriorOptions = InteriorOptions(),
) -> InteriorOutcome:
    """Solve from x0; see the module docstring.

    The dense algebra runs on one BLAS thread (:func:`~sitstand.optimize.dense.
    one_blas_thread`): OpenBLAS's two threads took 1.25 ms for the (1800 × 48)ᵀ(1800 ×
    48) product on an idle machine and 14–27 ms with the other core busy (a
    multistart's other worker), one thread 0.33–0.8 ms.

    Args:
        ev: the problem's :class:`~sitstand.optimize.sqp.NlpEvaluators` at its parameters.
        x0: (n,) start (clipped into the bounds, then pushed inside them).
        bounds: ``lbx``, ``ubx`` (n,), ``lbg``, ``ubg`` (m,). Rows with equal bounds are
            not supported (the problems here have none): ValueError.
    """
    with one_blas_thread():
        return _interior_point(ev, x0, bounds, options)


def _interior_point(
    ev: Any, x0: np.ndarray, bounds: dict[str, np.ndarray], options: InteriorOptions
) -> InteriorOutcome:
    """The barrier method from x0 and, where it stalls or crawls, once more from x0
    made feasible (``InteriorOptions.restoration``)."""
    start, projections = np.asarray(x0, dtype=float), 0
    if options.projection:
        projected, projections = _projected(ev, start, bounds, options.projection)
        if projected is not None:
            start = projected
    out = _barrier_method(ev, start, bounds, options)
    out.iterations += projections
    if out.converged or not options.restoration or not out.message.endswith("(short steps)"):
        return out
    restored, steps = _restored(ev, np.asarray(x0, dtype=float), bounds, options.restoration)
    if restored is None:
        return out
    again = _barrier_method(ev, restored, bounds, options)
    again.iterations += out.iterations + steps
    again.factorizations += out.factorizations
    again.message = f"{again.message} (after restoring feasibility: {out.message}, then " \
                    f"{steps} steps)"
    return again


def _projected(ev: Any, x0: np.ndarray, bounds: dict[str, np.ndarray],
               max_steps: int) -> tuple[np.ndarray | None, int]:
    """x0 moved onto the rows by Gauss–Newton projections: each step the shortest d
    (‖d‖₂) that keeps x + d within x's bounds and the rows' linearisation
    ``lbg ≤ g + J d ≤ ubg`` (a dense QP: :func:`sitstand.optimize.sqp.dense_qp`),
    halved until the rows' ℓ1 violation falls; until every row holds to 1e-6 (in its
    own units) or ``max_steps``. Quadratic near the rows, where the Levenberg–Marquardt
    restoration (:func:`_restored`) converges linearly (28–60 of its steps against 3–6).

    Returns (the last point, steps), or (None, steps) if no step was taken: the start
    already holds the rows, or its linearisation admits no step (a start far from
    feasible), or no shorter step lowered the violation.
    """
    from sitstand.optimize.sqp import dense_qp  # DAQP, loaded only where a start needs it

    lbx, ubx = np.asarray(bounds["lbx"], dtype=float), np.asarray(bounds["ubx"], dtype=float)
    lbg, ubg = np.asarray(bounds["lbg"], dtype=float), np.asarray(bounds["ubg"], dtype=float)
    x = np.clip(x0, lbx, ubx)
    n, m = len(x), len(lbg)
    sense, dual, shortest = np.zeros(n + m, dtype=np.int32), np.zeros(n + m), np.eye(n)

    def violation(g: np.ndarray) -> np.ndarray:
        return np.maximum(lbg - g, 0.0) + np.maximum(g - ubg, 0.0)

    moved, steps = False, 0
    while steps < max_steps:
        try:
            _, _, g, J = ev.first_order(x)
        except RuntimeError:
            break
        v = violation(g)
        if v.max(initial=0.0) <= 1e-6:
            break
        d, _, _ = dense_qp(shortest, np.zeros(n), J, np.concatenate([lbx - x, lbg - g]),
                           np.concatenate([ubx - x, ubg - g]), sense, dual)
        if d is None:  # the linearisation admits no step
            break
        steps += 1
        trial = _lower_violation(ev, x, d, float(v.sum()), lbx, ubx, violation)
        if trial is None:
            break
        x, moved = trial, True
    return (x if moved else None), steps


def _lower_violation(ev: Any, x: np.ndarray, d: np.ndarray, before: float,
                     lbx: np.ndarray, ubx: np.ndarray, violation: Any) -> np.ndarray | None:
    """x + α d (within x's bounds) for the first α of 1, ½, ¼, … (down to 1e-4) whose
    rows' ℓ1 violation is below ``before``; None if there is none."""
    alpha = 1.0
    while alpha > 1e-4:
        trial = np.clip(x + alpha * d, lbx, ubx)
        try:
            _, g_t = ev.f_g(trial)
            if np.all(np.isfinite(g_t)) and violation(g_t).sum() < before:
                return trial
        except RuntimeError:  # an evaluation error (a loop that does not close)
            pass
        alpha *= 0.5
    return None


def _restored(ev: Any, x0: np.ndarray, bounds: dict[str, np.ndarray],
              max_steps: int) -> tuple[np.ndarray | None, int]:
    """x0 moved towards feasibility: Levenberg–Marquardt on ½‖v(x)‖², v the rows'
    violation (g − clip(g, lbg, ubg)), each step kept within x's bounds, with
    Marquardt's scaling diag(JᵀJ); until every row holds to 1e-6 (in its own units) or
    ``max_steps``. The objective plays no part (IPOPT's restoration phase without its
    proximity term). Returns (the last point, steps), or (None, steps) if no step
    lowered the violation."""
    lbx, ubx = np.asarray(bounds["lbx"], dtype=float), np.asarray(bounds["ubx"], dtype=float)
    lbg, ubg = np.asarray(bounds["lbg"], dtype=float), np.asarray(bounds["ubg"], dtype=float)
    x = np.clip(x0, lbx, ubx)
    try:
        _, _, g, J = ev.first_order(x)
    except RuntimeError:
        return None, 0
    v = g - np.clip(g, lbg, ubg)
    cost = 0.5 * float(v @ v)
    moved = False
    lam = 1e-3
    step = 0
    while step < max_steps and np.abs(v).max(initial=0.0) > 1e-6 and np.isfinite(cost):
        step += 1
        violated = v != 0
        Jv, r = J[violated], v[violated]
        JtJ = Jv.T @ Jv
        gradient = Jv.T @ r
        scale = np.maximum(np.diag(JtJ), 1e-12)
        while True:
            try:
                d = np.linalg.solve(JtJ + lam * np.diag(scale), gradient)
                trial = np.clip(x - d, lbx, ubx)
                _, g_t = ev.f_g(trial)
                v_t = g_t - np.clip(g_t, lbg, ubg)
                cost_t = 0.5 * float(v_t @ v_t)
            except (RuntimeError, np.linalg.LinAlgError):
                cost_t = np.inf
            if np.isfinite(cost_t) and cost_t < cost:
                x, cost, lam, moved = trial, cost_t, max(lam / 3.0, 1e-9), True
                break
            lam *= 4.0
            if lam > 1e8:
                return (x if moved else None), step
        try:
            _, _, g, J = ev.first_order(x)
        except RuntimeError:
            break
        v = g - np.clip(g, lbg, ubg)
    return (x if moved else None), step


def _barrier_method(
    ev: Any, x0: np.ndarray, bounds: dict[str, np.ndarray], options: InteriorOptions
) -> InteriorOutcome:
    lbx, ubx, lbg, ubg = (np.asarray(bounds[k], dtype=float) for k in ("lbx", "ubx", "lbg", "ubg"))
    if np.any(lbg == ubg):
        raise ValueError("interior_point: equality rows are not supported")
    n = len(lbx)
    fixed = lbx == ubx
    x = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
    f, grad, g, J = ev.first_order(x)
    # IPOPT's gradient-based scaling, from the start
    sf = min(1.0, 100.0 / max(float(np.abs(grad).max(initial=0.0)), 1e-300))
    dg = np.minimum(1.0, 100.0 / np.maximum(np.abs(J).max(axis=1, initial=0.0), 1e-300))
    lx, ux = _relaxed(np.where(fixed, -np.inf, lbx), np.where(fixed, np.inf, ubx))
    ls, us = _relaxed(dg * lbg, dg * ubg)
    x = np.where(fixed, x, _pushed(x, lx, ux))
    f, grad, g, J = ev.first_order(x)
    F, gF, G, A = sf * f, sf * grad, dg * g, dg[:, None] * J
    X = _Barrier(x, lx, ux)
    S = _Barrier(_pushed(G, ls, us), ls, us)
    y = np.zeros(len(G))  # the multipliers of g(x) − s = 0 (scaled)
    n_bounds = X.count + S.count
    mu = options.mu_init
    delta_last = 0.0
    factorizations = 0
    short_steps = 0
    crawling = 0
    filter_: list[tuple[float, float]] = []
    theta_max = theta_min = 0.0
    new_mu = True

    kkt_parts: tuple[float, float, np.ndarray, float] | None = None

    def kkt_error(mu_t: float) -> float:
        # The parts that do not depend on μ, once per iterate (asked 2-4 times each).
        nonlocal kkt_parts
        if kkt_parts is None:
            rx = gF + A.T @ y - X.zl + X.zu
            rx[fixed] = 0.0
            rs = -y - S.zl + S.zu
            multipliers = (np.abs(y).sum() + X.zl.sum() + X.zu.sum() + S.zl.sum() + S.zu.sum())
            bound_multipliers = X.zl.sum() + X.zu.sum() + S.zl.sum() + S.zu.sum()
            s_d = max(100.0, multipliers / max(len(y) + n_bounds, 1)) / 100.0
            s_c = max(100.0, bound_multipliers / max(n_bounds, 1)) / 100.0
            kkt_parts = (max(np.abs(rx).max(initial=0.0), np.abs(rs).max(initial=0.0)) / s_d,
                         float(np.abs(G - S.w).max(initial=0.0)),
                         np.concatenate([X.gap_products(), S.gap_products()]), s_c)
        dual, primal, products, s_c = kkt_parts
        return max(dual, primal, np.abs(products - mu_t).max(initial=0.0) / s_c)

    def barrier_and_infeasibility(xv: np.ndarray, sv: np.ndarray, Fv: float,
                                  Gv: np.ndarray) -> tuple[float, float]:
        return (Fv + X.value(mu, xv) + S.value(mu, sv), float(np.abs(Gv - sv).sum()))

    def filter_line_search(
        dx: np.ndarray, ds: np.ndarray, alpha: float, phi: float, theta: float, slope: float,
    ) -> tuple[bool, bool, float, np.ndarray, np.ndarray]:
        """Halve α until the trial point is acceptable to the filter (IPOPT's switching
        and Armijo conditions): (accepted, an f-type step, α, x, s)."""
        while alpha > 1e-14:
            x_t, s_t = X.w + alpha * dx, S.w + alpha * ds
            try:
                f_t, g_t = ev.f_g(x_t)
            except RuntimeError:  # an evaluation error (a loop that does not close)
                f_t, g_t = np.nan, None
            if g_t is not None and np.isfinite(f_t) and np.all(np.isfinite(g_t)):
                phi_t, theta_t = barrier_and_infeasibility(x_t, s_t, sf * f_t, dg * g_t)
                if (np.isfinite(phi_t) and theta_t <= theta_max
                        and not any(theta_t >= a and phi_t >= b for a, b in filter_)):
                    switching = slope < 0 and alpha * (-slope) ** 2.3 > theta**1.1
                    if theta <= theta_min and switching:
                        if phi_t <= phi + 1e-4 * alpha * slope:
                            return True, True, alpha, x_t, s_t
                    elif theta_t <= (1 - 1e-5) * theta or phi_t <= phi - 1e-5 * theta:
                        return True, False, alpha, x_t, s_t
            alpha *= 0.5
        return False, False, alpha, X.w, S.w

    def outcome(converged: bool, message: str, iterations: int) -> InteriorOutcome:
        return InteriorOutcome(converged, message, X.w.copy(), (X.zu - X.zl) / sf,
                               y * dg / sf, float(f), np.asarray(g, dtype=float).copy(),
                               iterations, factorizations, kkt_error(0.0))

    for iteration in range(options.max_iter):
        floor = max(1e-16, min(options.mu_min, options.gap * abs(F) / max(n_bounds, 1)))
        while mu > floor and kkt_error(mu) <= 10.0 * mu:
            mu = max(floor, min(0.2 * mu, mu**1.5))
            new_mu = True
        if mu <= 10.0 * floor and kkt_error(0.0) <= options.tol:
            return outcome(True, "converged", iteration)
        # The Newton step, the slacks and bound multipliers eliminated.
        sigma_x, sigma_s = X.sigma(), S.sigma()
        W = sf * ev.lagrangian_hessian(X.w, y * dg / sf)
        bx = gF + X.gradient(mu)
        bs = S.gradient(mu)
        residual = G - S.w
        q = y - bs  # −dy + Σ_s ds = q  (the slacks' rows)
        K = W + np.diag(sigma_x) + (A.T * sigma_s) @ A
        rhs = -(bx + A.T @ y) - A.T @ (sigma_s * residual - q)
        K[fixed, :] = 0.0
        K[:, fixed] = 0.0
        K[fixed, fixed] = 1.0
        rhs[fixed] = 0.0
        # A line search that fails is tried again with the step regularised (see
        # InteriorOptions.retries).
        least_delta = 0.0
        for retry in range(options.retries + 1):
            delta = max(least_delta, delta_last / 3.0 if delta_last > 0 else 0.0)
            while True:
                try:
                    factor = np.linalg.cholesky(K + delta * np.eye(n))
                    factorizations += 1
                    break
                except np.linalg.LinAlgError:
                    factorizations += 1
                    delta = 1e-4 if delta == 0 else delta * (100.0 if delta_last == 0 else 8.0)
                    if delta > 1e40:
                        return outcome(False, "no positive definite correction", iteration)
            delta_last = delta
            dx = cholesky_solve(factor, rhs)
            dx[fixed] = 0.0
            ds = A @ dx + residual
            dy = sigma_s * ds - q
            dz_x, dz_s = X.dual_steps(mu, dx), S.dual_steps(mu, ds)
            tau = max(0.99, 1.0 - mu)
            alpha = min(X.longest_primal(dx, tau), S.longest_primal(ds, tau))
            alpha_dual = min(X.longest_dual(*dz_x, tau), S.longest_dual(*dz_s, tau))
            # The filter line search.
            phi, theta = barrier_and_infeasibility(X.w, S.w, F, G)
            slope = float(bx @ dx + bs @ ds)
            if new_mu:  # IPOPT resets the filter when μ changes
                filter_ = []
                theta_max = 1e4 * max(1.0, theta)
                theta_min = 1e-4 * max(1.0, theta)
                new_mu = False
            accepted, f_type, alpha, x_t, s_t = filter_line_search(dx, ds, alpha, phi, theta,
                                                                    slope)
            if accepted:
                break
            least_delta = max(1e2 * delta, 10.0 ** (retry - 5) * float(np.abs(np.diag(K)).max()))
        if not accepted:
            return outcome(False, "line search failed", iteration)
        if not f_type:
            filter_.append(((1 - 1e-5) * theta, phi - 1e-5 * theta))
        short_steps = short_steps + 1 if alpha < options.short_step else 0
        if short_steps >= options.stall:
            return outcome(False, "stalled (short steps)", iteration)
        crawling = crawling + 1 if alpha < options.crawl_step else 0
        if crawling >= options.crawl:
            return outcome(False, "crawling (short steps)", iteration)
        X.w, S.w = x_t, s_t
        y = y + alpha * dy
        for block, (dzl, dzu) in ((X, dz_x), (S, dz_s)):
            block.zl = block.zl + alpha_dual * dzl
            block.zu = block.zu + alpha_dual * dzu
            block.keep_near_central(mu)
        f, grad, g, J = ev.first_order(X.w)
        F, gF, G, A = sf * f, sf * grad, dg * g, dg[:, None] * J
        kkt_parts = None
    return outcome(False, "maximum iterations", options.max_iter)
