"""Bad input is refused before solving; a solve that fails is a result, never a crash."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from optimize_human import DEG, LOWER, UPPER, human_signals, study_problem

from sitstand.errors import InputError
from sitstand.optimize import constraints as K
from sitstand.optimize.criteria import criterion
from sitstand.optimize.multistart import multistart
from sitstand.optimize.nlp import build
from sitstand.optimize.problem import Duration, Problem
from sitstand.trajectory.bspline import BoundaryConditions


def test_unknown_criterion_name() -> None:
    with pytest.raises(InputError, match="unknown criterion 'effrot'"):
        criterion("effrot")
    with pytest.raises(InputError, match="unknown criterion"):
        build(study_problem(criteria={"dynamic_effort": 1.0, "jerk": 1.0}))
    with pytest.raises(InputError, match="criteria.dynamic_effort"):
        criterion("dynamic_effort", colour="red")


def test_duration_outside_its_bounds() -> None:
    with pytest.raises(InputError, match="duration.value"):
        build(study_problem(duration=Duration(5.0, 1.5, 4.0)))
    compiled = build(study_problem())
    with pytest.raises(InputError, match="duration.value"):
        compiled.solve(duration=-1.0)


def test_boundary_conditions_outside_the_joint_ranges() -> None:
    upper = UPPER.copy()
    upper[2] = -5 * DEG  # the hip must end at 0
    compiled = build(study_problem(lower=LOWER, upper=upper))
    with pytest.raises(InputError, match=r"boundary.q_end: hip = 0 is outside its range"):
        compiled.solve()
    # The trunk's initial rate pushes the second control point past a hip limit of -114°
    # although the start itself (-113°) is inside: the convex-hull limit cannot hold.
    lower = LOWER.copy()
    lower[2] = -114 * DEG
    with pytest.raises(InputError, match="convex"):
        build(study_problem(lower=lower, upper=UPPER)).solve()


def test_bad_interfaces_and_names() -> None:
    q = ca.SX.sym("q", 3)
    no_qd = ca.Function("f", [q], [q], ["q"], ["tau"])
    with pytest.raises(InputError, match="'qd' is missing"):
        build(study_problem(signals=no_qd, parameters=None, fixed_parameters=None))
    with pytest.raises(InputError, match="signal 'torque'"):
        build(study_problem(constraints=[K.nonnegative("torque", 0)]))
    compiled = build(study_problem())
    with pytest.raises(InputError, match="parameters: expected"):
        compiled.solve(parameters=np.ones(3))
    _, p = human_signals()
    p = p.copy()
    p[0] = 0.3  # the first joint's twist is structural (baked in)
    with pytest.raises(InputError, match="structural"):
        compiled.solve(parameters=p)
    with pytest.raises(InputError, match="lower bound above upper"):
        build(study_problem(constraints=[K.signal_bound("grf", 1, lower=5.0, upper=1.0)]))


def test_impossible_torque_limit_is_reported_infeasible_naming_it() -> None:
    limits = K.torque_limits(lower=[None, -30, None], upper=[None, 30, None],
                             names=("ankle", "knee", "hip"))
    result = build(study_problem(bounded=True, constraints=[limits])).solve()
    assert result.status == "infeasible"
    assert not result.success
    assert "knee tau" in result.message and "cannot be met" in result.message
    assert result.constraint_violation > 100


def test_iteration_limit_and_evaluation_errors_are_results() -> None:
    result = build(study_problem(), ipopt_options={"max_iter": 2}).solve()
    assert result.status == "max_iterations" and result.iterations == 2
    q, qd, qdd = (ca.SX.sym(k, 1) for k in ("q", "qd", "qdd"))
    broken = ca.Function("f", [q, qd, qdd], [ca.sqrt(q) + qdd], ["q", "qd", "qdd"], ["tau"])
    problem = Problem(signals=broken, boundary=BoundaryConditions([-1.0], [-2.0]))
    result = build(problem).solve()  # sqrt of a negative angle: NaN everywhere
    assert result.status == "failed" and not result.success
    runs = multistart(build(problem), starts=2, processes=1)
    assert runs.best is None and runs.successes == 0
