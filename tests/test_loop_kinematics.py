"""Loop closure, closed-form and Newton solves, first and second order, mobility, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitstand.body.human import Subject, three_link_body
from sitstand.errors import InputError
from sitstand.mechanism.human_device import FourBarParts, fourbar_loop, human_device_loop
from sitstand.mechanism.loop import (
    ClosedChain,
    check_actuation,
    grubler_mobility,
    rank_mobility,
)
from sitstand.mechanism.loop_solve import LoopSolver, loop_kinematics_function, wrap

BODY = three_link_body(Subject())
SIXBAR = human_device_loop(BODY)
FOURBAR = fourbar_loop()
SIX = LoopSolver(SIXBAR)
FOUR = LoopSolver(FOURBAR)
SIX_NEWTON = LoopSolver(SIXBAR, method="newton")
FOUR_NEWTON = LoopSolver(FOURBAR, method="newton")

SEATED, STANDING = np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])
# Poses along the rise (seated -> standing) with ±10° on every joint.
human_pose = st.builds(
    lambda s, d1, d2, d3: tuple(SEATED + s * (STANDING - SEATED) + np.radians([d1, d2, d3])),
    st.floats(0, 1), *(st.floats(-10, 10) for _ in range(3)),
)


def test_grubler_and_rank_mobility() -> None:
    assert grubler_mobility(SIXBAR) == 3
    assert grubler_mobility(FOURBAR) == 1
    assert rank_mobility(SIXBAR, SIX.solve(np.radians([63, 110, -113]))) == 3
    assert rank_mobility(FOURBAR, FOUR.solve([0.4])) == 1


@settings(max_examples=40, deadline=None)
@given(human_pose)
def test_sixbar_closed_form_closes_and_newton_agrees(pose: tuple[float, float, float]) -> None:
    q = SIX.solve(pose)
    assert SIX.residual(q) < 1e-12
    assert q[4] > 0  # the device's length, on the physical branch
    # Newton from a perturbed guess lands on the same solution.
    guess = q + np.array([0, 0, 0, 0.2, 0.1])
    qn = SIX_NEWTON.solve(pose, guess=guess)
    assert np.allclose(wrap(qn - q), 0, atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.floats(-np.pi, np.pi))
def test_fourbar_closed_form_both_branches(crank: float) -> None:
    for branch in (1, -1):
        solver = LoopSolver(fourbar_loop(branch=branch))
        q = solver.solve([crank])
        assert solver.residual(q) < 1e-12
    up, down = LoopSolver(fourbar_loop(branch=1)).solve([crank]), FOUR.solve([crank])
    assert np.allclose(up, down)
    other = LoopSolver(fourbar_loop(branch=-1)).solve([crank])
    assert not np.allclose(wrap(other - up), 0, atol=1e-3)  # a different assembly mode


def test_continuation_over_a_full_crank_turn_stays_on_the_branch() -> None:
    theta = np.linspace(0.0, 2 * np.pi, 73)[:, None]
    Q_newton = FOUR_NEWTON.solve_path(theta, guess=FOUR.solve([0.0]))
    Q_closed = FOUR.solve_path(theta)
    assert np.max(np.abs(wrap(Q_newton - Q_closed))) < 1e-10
    # started on the other branch, continuation stays there
    other = LoopSolver(fourbar_loop(branch=-1)).solve([0.0])
    Q_other = FOUR_NEWTON.solve_path(theta, guess=other)
    Q_ref = LoopSolver(fourbar_loop(branch=-1)).solve_path(theta)
    assert np.max(np.abs(wrap(Q_other - Q_ref))) < 1e-10


def _fd_jacobian(solver: LoopSolver, theta: np.ndarray, h: float = 1e-6) -> np.ndarray:
    dep = solver.closed.indices(solver.closed.complement(solver.independent))
    cols = []
    for k in range(theta.size):
        e = np.zeros(theta.size)
        e[k] = h
        qp, qm = solver.solve(theta + e), solver.solve(theta - e)
        cols.append(wrap(qp[dep] - qm[dep]) / (2 * h))
    return np.column_stack(cols)


@pytest.mark.parametrize("solver, theta", [
    (SIX, np.radians([63.0, 110.0, -113.0])),
    (SIX, np.radians([80.0, 40.0, -50.0])),
    (FOUR, np.array([0.3])),
    (FOUR, np.array([2.5])),
])
def test_J_phi_theta_matches_finite_differences(solver: LoopSolver, theta: np.ndarray) -> None:
    q = solver.solve(theta)
    assert np.allclose(solver.jacobian(q), _fd_jacobian(solver, theta), atol=1e-7, rtol=1e-6)


@pytest.mark.parametrize("solver, a, b", [
    (SIX, np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])),
    (FOUR, np.array([0.2]), np.array([3.0])),
])
def test_phi_ddot_matches_finite_differences(solver: LoopSolver, a: np.ndarray,
                                             b: np.ndarray) -> None:
    # theta(t) = a + (b - a) s(t), a smooth path; φ(t) from the closed form at t ± h.
    def theta(t: float) -> np.ndarray:
        return a + (b - a) * np.sin(t) ** 2

    def theta_d(t: float) -> np.ndarray:
        return (b - a) * np.sin(2 * t)

    def theta_dd(t: float) -> np.ndarray:
        return (b - a) * 2 * np.cos(2 * t)

    h = 1e-4
    for t in (0.3, 0.7, 1.1):
        q0, qp, qm = (solver.solve(theta(x)) for x in (t, t + h, t - h))
        qd, qdd = solver.rates(q0, theta_d(t), theta_dd(t))
        fd_d = wrap(qp - qm) / (2 * h)
        fd_dd = (wrap(qp - q0) - wrap(q0 - qm)) / h**2
        assert np.allclose(qd, fd_d, atol=1e-6)
        assert np.allclose(qdd, fd_dd, atol=1e-4)


def test_trajectory_vectorised_matches_pointwise_and_symbolic_function() -> None:
    t = np.linspace(0, 1, 7)[:, None]
    a, b = np.radians([63.0, 110.0, -113.0]), np.radians([88.0, 5.0, -15.0])
    Th, Thd, Thdd = a + (b - a) * t**2, 2 * (b - a) * t, 2 * (b - a) * np.ones_like(t)
    Q, QD, QDD = SIX.trajectory(Th, Thd, Thdd)
    f = loop_kinematics_function(SIXBAR)
    for i in range(len(t)):
        qd, qdd = SIX.rates(Q[i], Thd[i], Thdd[i])
        assert np.allclose(QD[i], qd) and np.allclose(QDD[i], qdd)
        q_f, qd_f, qdd_f, det = f(Th[i], Thd[i], Thdd[i], SIX.p)
        assert np.allclose(np.asarray(q_f).ravel(), Q[i])
        assert np.allclose(np.asarray(qdd_f).ravel(), qdd)
        assert float(det) == pytest.approx(-Q[i, 4])  # Type I det = -d5


def test_unreachable_device_names_pose_and_range() -> None:
    far = human_device_loop(BODY, ground_point_x=2.5)
    with pytest.raises(InputError) as err:
        LoopSolver(far).solve(np.radians([63.0, 110.0, -113.0]))
    msg = str(err.value)
    assert "cannot close" in msg and "ankle=63.00°" in msg
    assert "device" in msg and "[0.5, 1.6]" in msg


def test_unreachable_fourbar_names_pose_and_range() -> None:
    # Non-Grashof: the crank cannot turn fully; at crank = pi the loop cannot close.
    closed = fourbar_loop(FourBarParts(crank_m=0.3, coupler_m=0.2, rocker_m=0.2, ground_m=0.25))
    solver = LoopSolver(closed)
    solver.solve([0.0])
    with pytest.raises(InputError) as err:
        solver.solve([np.pi])
    msg = str(err.value)
    assert "crank=180.00°" in msg and "reachable range [0, 0.4]" in msg
    with pytest.raises(InputError, match="cannot close"):
        LoopSolver(closed, method="newton").solve([np.pi], guess=solver.solve([0.0]))


def test_under_and_over_actuation_are_refused() -> None:
    under = ClosedChain(SIXBAR.chain, SIXBAR.loops, active=("knee", "hip"))
    with pytest.raises(InputError, match="under-actuated: 2 actuated joint.*mobility 3"):
        check_actuation(under)
    over = ClosedChain(SIXBAR.chain, SIXBAR.loops, active=("ankle", "knee", "hip", "device"))
    with pytest.raises(InputError, match="over-actuated.*redundant = true"):
        check_actuation(over)
    check_actuation(human_device_loop(BODY, active=("ankle", "knee", "hip", "device")))


def _reference_trajectory(solver: LoopSolver, Th: np.ndarray, Thd: np.ndarray,
                          Thdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The path trajectory() took before it was vectorised: CasADi's closed form on the
    symbolic parameters, then the closure-Jacobian rates (loop_rates), sample by sample."""
    f = loop_kinematics_function(solver.closed)
    out = [np.asarray(o).T for o in f.map(len(Th))(Th.T, Thd.T, Thdd.T, solver.p)[:3]]
    return out[0], out[1], out[2]


@pytest.mark.parametrize("name", ["six", "four up", "four down"])
def test_vectorised_trajectory_equals_reference_path_and_closes(name: str) -> None:
    rng = np.random.default_rng(14)
    N = 400
    t = np.linspace(0, 1, N)[:, None]
    if name == "six":
        solver = SIX
        a, b = SEATED, STANDING
        Th = a + (b - a) * t + np.radians(5) * np.sin(7 * t) * rng.uniform(-1, 1, 3)
    else:
        solver = FOUR if name == "four down" else LoopSolver(fourbar_loop(branch=1))
        Th = np.linspace(-np.pi, np.pi, N)[:, None]
    k = Th.shape[1]
    Thd, Thdd = rng.normal(0, 2, (N, k)), rng.normal(0, 20, (N, k))
    Q, QD, QDD = solver.trajectory(Th, Thd, Thdd)
    assert Q.shape == QD.shape == QDD.shape == (N, solver.closed.n)
    Q_ref, QD_ref, QDD_ref = _reference_trajectory(solver, Th, Thd, Thdd)
    for new, ref in ((Q, Q_ref), (QD, QD_ref), (QDD, QDD_ref)):
        assert np.max(np.abs(new - ref) / np.maximum(1.0, np.abs(ref))) < 1e-12
    # Independent of CasADi's closed form: the loop closes (forward kinematics), and
    # positions, rates agree with the one-sample solve and the closure-Jacobian rates.
    assert max(solver.residual(q) for q in Q[::20]) < 1e-12
    for i in range(0, N, 40):
        qd, qdd = solver.rates(Q[i], Thd[i], Thdd[i])
        assert np.allclose(Q[i], solver.solve(Th[i]), rtol=0, atol=1e-13)
        assert np.allclose(QD[i], qd, rtol=1e-12, atol=1e-12)
        assert np.allclose(QDD[i], qdd, rtol=1e-12, atol=1e-12)


def test_vectorised_trajectory_rates_match_finite_differences_in_time() -> None:
    t = np.linspace(0, 1, 2001)
    h = t[1] - t[0]
    a, b = SEATED[:, None], STANDING[:, None]
    s = 3 * t**2 - 2 * t**3
    Th = (a + (b - a) * s).T
    Thd = ((b - a) * (6 * t - 6 * t**2)).T
    Thdd = ((b - a) * (6 - 12 * t)).T
    Q, QD, QDD = SIX.trajectory(Th, Thd, Thdd)
    assert np.allclose(QD[1:-1], (Q[2:] - Q[:-2]) / (2 * h), atol=1e-5)
    assert np.allclose(QDD[1:-1], (Q[2:] - 2 * Q[1:-1] + Q[:-2]) / h**2, atol=1e-3)


def test_vectorised_trajectory_names_first_unreachable_sample() -> None:
    far = human_device_loop(BODY, ground_point_x=2.5)
    Th = np.repeat(SEATED[None, :], 5, axis=0)
    with pytest.raises(InputError, match="reachable range"):
        LoopSolver(far).trajectory(Th, np.zeros_like(Th), np.zeros_like(Th))
