"""Trajectory optimisation: B-spline motions, effort criteria, constraints, IPOPT.

The engine knows nothing of humans or devices: a :class:`Problem` takes a CasADi
function from ``(q, q̇, q̈, parameters[, design][, t])`` to named signals, and criteria and
constraints refer to the signals by name.

Typical use::

    problem = Problem(signals=f, boundary=BoundaryConditions(q0, qT, qd0, qdT),
                      lower=q_lo, upper=q_hi, segments=8, samples=100,
                      duration=Duration(2.0), criteria="dynamic_effort",
                      constraints=[nonnegative("grf", 1)], parameters=p)
    compiled = build(problem, jit=True)        # once per structure
    result = compiled.solve()                  # SolveResult: status, objective, …
    other = compiled.solve(parameters=p2)      # another subject, no rebuild
    fast = compiled.solve(method="interior")   # the dense interior point, IPOPT behind it
    runs = multistart(compiled, starts=20)     # best and distinct local optima

IPOPT is the reference solver; :mod:`sitstand.optimize.interior` (a dense interior point
for many rows and few variables) and :mod:`sitstand.optimize.sqp` (a dense active-set
SQP for re-solves next to an optimum) are fast paths that hand over to IPOPT where they
do not converge.
"""

from sitstand.optimize.constraints import (
    DesignConstraint,
    SignalConstraint,
    at_least,
    friction_cone,
    nonnegative,
    ratio_window,
    signal_bound,
    torque_limits,
    window,
)
from sitstand.optimize.criteria import CRITERIA, criterion
from sitstand.optimize.multistart import (
    MultistartResult,
    Optimum,
    multistart,
    random_starts,
    solve_starts,
)
from sitstand.optimize.nlp import CompiledProblem, build
from sitstand.optimize.problem import DesignVariable, Duration, Problem
from sitstand.optimize.solve import SolveResult, solve
from sitstand.trajectory.bspline import BoundaryConditions

__all__ = [
    "CRITERIA",
    "BoundaryConditions",
    "CompiledProblem",
    "DesignConstraint",
    "DesignVariable",
    "Duration",
    "MultistartResult",
    "Optimum",
    "Problem",
    "SignalConstraint",
    "SolveResult",
    "at_least",
    "build",
    "criterion",
    "friction_cone",
    "multistart",
    "nonnegative",
    "random_starts",
    "solve_starts",
    "ratio_window",
    "signal_bound",
    "solve",
    "torque_limits",
    "window",
]
