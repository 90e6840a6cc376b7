"""Type I / II measures, closed forms for the six-bar, the monitor, refusal at a singular pose."""

from __future__ import annotations

import numpy as np
import pytest

from sitstand.body.human import Subject, three_link_body
from sitstand.dynamics.closed_loop import ClosedLoopInverseDynamics
from sitstand.errors import InputError
from sitstand.mechanism.human_device import FourBarParts, fourbar_loop, human_device_loop
from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.mechanism.loop_solve import LoopSolver
from sitstand.mechanism.singularity import (
    SingularityError,
    SingularityMonitor,
    human_device_type2_det,
    type1_measure,
    type2_measure,
)

BODY = three_link_body(Subject())
SEATED, STANDING = np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])


def _points(closed, q):
    frames = forward_kinematics(closed.chain, q)
    return (np.asarray(frames[3].p).ravel()[:2], np.asarray(frames[4].p).ravel()[:2])


@pytest.mark.parametrize("x_ground", [0.2, 0.35, 0.5])
@pytest.mark.parametrize("s", [0.0, 0.3, 0.7, 1.0])
def test_sixbar_type2_closed_form_matches_numeric(x_ground: float, s: float) -> None:
    closed = human_device_loop(BODY, ground_point_x=x_ground)
    q = LoopSolver(closed).solve(SEATED + s * (STANDING - SEATED))
    shoulder, tip = _points(closed, q)
    measure = type2_measure(closed, q)
    # det J_eta(ankle, shoulder) = (T - A) x (T - S) = -x_G y_S: ankle, shoulder, tip collinear.
    assert measure.det == pytest.approx(human_device_type2_det(shoulder, tip), rel=1e-10)
    assert measure.det == pytest.approx(-x_ground * shoulder[1], rel=1e-10)
    # Type I for the output (ankle, knee, hip): det = -d5.
    assert type1_measure(closed, q).det == pytest.approx(-q[4], rel=1e-10)


def _singular_fourbar():
    # At crank = pi the crank tip is 0.5 m from the ground pivot = coupler + rocker:
    # coupler and rocker are aligned (a Type II singularity for the actuated crank).
    return fourbar_loop(FourBarParts(crank_m=0.2, coupler_m=0.25, rocker_m=0.25, ground_m=0.3))


def test_monitor_reports_the_worst_point() -> None:
    closed = _singular_fourbar()
    solver = LoopSolver(closed)
    theta = np.linspace(np.pi - 0.5, np.pi, 26)[:, None]
    Q = solver.solve_path(theta)
    i, worst = SingularityMonitor(closed).worst(Q)
    assert i == 25 and worst.ratio < 1e-6 and worst.kind == "Type II"
    assert SingularityMonitor(closed).at(Q[0]).ratio > 1e-2


def test_inverse_dynamics_refuses_a_singular_pose_naming_the_measure() -> None:
    closed = _singular_fourbar()
    solver = LoopSolver(closed)
    q = solver.solve([np.pi])
    qd, qdd = solver.rates(q, [0.0], [0.0])
    inverse = ClosedLoopInverseDynamics.build(closed, jit=False)
    with pytest.raises(SingularityError) as err:
        inverse(q[None], np.zeros((1, 3)), np.zeros((1, 3)), labels=["t = 1.5 s"])
    msg = str(err.value)
    assert "Type II singularity" in msg and "t = 1.5 s" in msg
    assert "smallest singular value" in msg and "crank=180.00°" in msg
    # the six-bar with its device standing on the ankle is singular everywhere
    closed6 = human_device_loop(BODY, ground_point_x=0.0)
    q6 = LoopSolver(closed6).solve(SEATED)
    with pytest.raises(SingularityError, match="J_eta\\(ankle, shoulder\\)"):
        ClosedLoopInverseDynamics.build(closed6, jit=False)(q6[None], np.zeros((1, 5)),
                                                            np.zeros((1, 5)))


def test_unclosed_state_is_refused_with_its_residual() -> None:
    closed = human_device_loop(BODY)
    q = LoopSolver(closed).solve(SEATED)
    q[4] += 0.01
    with pytest.raises(InputError, match="not closed: residual 0.009"):
        ClosedLoopInverseDynamics.build(closed, jit=False)(q[None], np.zeros((1, 5)),
                                                           np.zeros((1, 5)))
