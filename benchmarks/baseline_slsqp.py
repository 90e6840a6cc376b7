"""The study's approach, for comparison only (not product code): SLSQP, finite differences.

The study solved eq 3.2 with MATLAB's ``fmincon`` and finite-difference gradients, over
all 33 control points of an 8-segment B-spline. Two baselines with scipy's SLSQP and
2-point finite-difference gradients:

* :func:`solve_slsqp_nlp` — the engine's own NLP: same 21 free control points, same
  bounds, same compiled objective function. Only the method differs (finite
  differences and a quasi-Newton Hessian against exact derivatives and IPOPT): the
  hardest comparison for the engine.
* :func:`solve_slsqp_study` — the study's formulation written directly: the 33 control
  points as variables, the boundary conditions as 12 linear equality constraints, and
  the objective evaluated per call from scipy's B-spline and the core's compiled
  inverse dynamics, trapezoid rule on the same 100 samples.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import BSpline
from scipy.optimize import Bounds, minimize


@dataclass(frozen=True)
class BaselineResult:
    """What SLSQP returned: success, objective, x, iterations, evaluations, wall time."""

    success: bool
    message: str
    objective: float
    x: np.ndarray
    iterations: int
    evaluations: int
    time_s: float


def solve_slsqp_nlp(compiled: Any, x0: np.ndarray | None = None, ftol: float = 1e-10,
                    max_iterations: int = 1000) -> BaselineResult:
    """SLSQP with finite differences on a built problem's own NLP (same x, f, g, bounds)."""
    from sitstand.optimize.solve import initial_x

    args = compiled.arguments()
    x0 = initial_x(compiled, None, args) if x0 is None else x0
    P = args["p"]
    nlp = compiled.nlp_function
    count = [0]

    def f(x: np.ndarray) -> float:
        count[0] += 1
        return float(nlp(x, P)[0])

    constraints = []
    lbg, ubg = args["lbg"], args["ubg"]
    if lbg.size:
        def g(x: np.ndarray) -> np.ndarray:
            values = np.asarray(nlp(x, P)[1]).reshape(-1)
            return np.concatenate([values[np.isfinite(lbg)] - lbg[np.isfinite(lbg)],
                                   ubg[np.isfinite(ubg)] - values[np.isfinite(ubg)]])

        constraints.append({"type": "ineq", "fun": g})
    start = time.perf_counter()
    result = minimize(f, x0, method="SLSQP", bounds=Bounds(args["lbx"], args["ubx"]),
                      constraints=constraints, options={"ftol": ftol, "maxiter": max_iterations})
    elapsed = time.perf_counter() - start
    return BaselineResult(bool(result.success), str(result.message), float(result.fun),
                          np.asarray(result.x), int(result.nit), count[0], elapsed)


def solve_slsqp_study(
    inverse: Any,
    q_start: np.ndarray,
    q_end: np.ndarray,
    qd_start: np.ndarray,
    qd_end: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    duration: float = 2.0,
    segments: int = 8,
    samples: int = 100,
    ftol: float = 1e-10,
    max_iterations: int = 1000,
) -> BaselineResult:
    """The study's formulation: all (m + 3)·n control points, boundary conditions as
    equality constraints, objective from scipy's B-spline and compiled inverse dynamics.

    Args:
        inverse: ``sitstand.dynamics.compiled.InverseDynamics`` of the chain.
        q_start, q_end, qd_start, qd_end: boundary conditions (n,), rad and rad/s.
        lower, upper: joint ranges (n,), imposed on every control point.

    Returns:
        x is the control points flattened row by row ((m + 3)·n,).
    """
    n, m, T = len(q_start), segments, duration
    knots = np.concatenate([np.zeros(4), np.arange(1, m) / m * T, np.full(4, T)])
    t = np.linspace(0.0, T, samples)
    weights = np.full(samples, t[1] - t[0])
    weights[[0, -1]] *= 0.5
    basis = [BSpline(knots, np.eye(m + 3), 3)(t, nu=k) for k in range(3)]  # (N, m + 3)
    count = [0]

    def effort(x: np.ndarray) -> float:
        count[0] += 1
        C = x.reshape(m + 3, n)
        tau, _, _ = inverse(basis[0] @ C, basis[1] @ C, basis[2] @ C)
        return float(weights @ (tau**2).sum(axis=1))

    ends = BSpline(knots, np.eye(m + 3), 3)
    rows = [ends(0.0), ends(T), ends(0.0, nu=1), ends(T, nu=1)]
    targets = [q_start, q_end, qd_start, qd_end]

    def equalities(x: np.ndarray) -> np.ndarray:
        C = x.reshape(m + 3, n)
        return np.concatenate([row @ C - target for row, target in zip(rows, targets)])

    # Start: the straight line between the end positions (as the engine's default).
    greville = np.array([knots[j + 1 : j + 4].mean() for j in range(m + 3)]) / T
    x0 = (q_start[None, :] + greville[:, None] * (q_end - q_start)[None, :]).reshape(-1)
    bounds = Bounds(np.tile(lower, m + 3), np.tile(upper, m + 3))
    start = time.perf_counter()
    result = minimize(effort, x0, method="SLSQP", bounds=bounds,
                      constraints=[{"type": "eq", "fun": equalities}],
                      options={"ftol": ftol, "maxiter": max_iterations})
    elapsed = time.perf_counter() - start
    return BaselineResult(bool(result.success), str(result.message), float(result.fun),
                          np.asarray(result.x), int(result.nit), count[0], elapsed)
