"""Methods (a)-(e) agree; reactions balance momentum; power balance; redundant actuation."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitstand.body.human import Subject, three_link_body
from sitstand.dynamics import constrained as C
from sitstand.dynamics.closed_loop import ClosedLoopInverseDynamics
from sitstand.dynamics.lagrange import kinetic_energy, lagrangian_terms, potential_energy
from sitstand.dynamics.newton_euler import rnea
from sitstand.dynamics.space_fixed import (
    space_fixed_body_actuated,
    space_fixed_map,
    space_fixed_space_actuated,
    space_fixed_terms,
)
from sitstand.mechanism.human_device import fourbar_loop, human_device_loop
from sitstand.mechanism.kinematics import forward_kinematics, point_acceleration
from sitstand.mechanism.loop import closed_parameter_vector, closure, symbolic_closed_copy
from sitstand.mechanism.loop_solve import LoopSolver

BODY = three_link_body(Subject())
SIXBAR = human_device_loop(BODY)
FOURBAR = fourbar_loop()
SEATED, STANDING = np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])


def _method_function(closed):
    cs, p = symbolic_closed_copy(closed)
    n = closed.n
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    outs = []
    for method in ("lagrange", "active", "newton-euler", "nakamura"):
        t = C.constrained_terms(cs, q, qd, qdd, method)
        outs += [t.tau, t.lam]
    t = space_fixed_body_actuated(cs, q, qd, qdd, numeric=closed)
    outs += [t.tau, t.lam]
    return ca.Function("methods", [q, qd, qdd, p], outs), closed_parameter_vector(closed)


FUNCS = {"six": _method_function(SIXBAR), "four": _method_function(FOURBAR)}
SOLVERS = {"six": LoopSolver(SIXBAR), "four": LoopSolver(FOURBAR)}


def _state(kind: str, s: float, d: list[float], rates: list[float], accs: list[float]):
    solver = SOLVERS[kind]
    if kind == "six":
        theta = SEATED + s * (STANDING - SEATED) + np.radians(d)
        thd, thdd = np.array(rates), np.array(accs)
    else:
        theta, thd, thdd = np.array([2 * np.pi * s]), np.array(rates[:1]), np.array(accs[:1])
    q = solver.solve(theta)
    qd, qdd = solver.rates(q, thd, thdd)
    return q, qd, qdd


state_args = (
    st.floats(0, 1),
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.lists(st.floats(-3, 3), min_size=3, max_size=3),
    st.lists(st.floats(-20, 20), min_size=3, max_size=3),
)


@pytest.mark.parametrize("kind", ["four", "six"])
@settings(max_examples=30, deadline=None)
@given(*state_args)
def test_methods_a_to_e_agree(kind: str, s, d, rates, accs) -> None:
    q, qd, qdd = _state(kind, s, d, rates, accs)
    f, p = FUNCS[kind]
    out = [np.asarray(x).ravel() for x in f(q, qd, qdd, p)]
    taus, lams = out[0::2], out[1::2]
    scale = 1.0 + np.max(np.abs(taus[0]))
    for tau in taus[1:]:
        assert np.max(np.abs(tau - taus[0])) < 1e-8 * scale
    lscale = 1.0 + np.max(np.abs(lams[0]))
    for lam in lams[1:]:
        assert np.max(np.abs(lam - lams[0])) < 1e-8 * lscale


def test_reactions_balance_momentum_and_passive_torques_vanish() -> None:
    closed = SIXBAR
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    t, ne = C.cut_open_newton_euler(cs, q, qd, qdd)
    frames = forward_kinematics(cs.chain, q)
    momentum_rate = ca.SX.zeros(3)
    weight = ca.SX.zeros(3)
    g = ca.vertcat(*[cs.chain.gravity[k] for k in range(3)])
    for i, joint in enumerate(cs.chain.joints):
        pc = frames[i].point(joint.link.com)
        momentum_rate += joint.link.mass * point_acceleration(pc, q, qd, qdd)
        weight += joint.link.mass * g
    lam3 = ca.vertcat(t.lam[0], t.lam[1], 0)
    # Newton for the whole mechanism: ankle reaction + tip reaction + weight = m a_c.
    balance = ne.forces[0] + lam3 + weight - momentum_rate
    f = ca.Function("f", [q, qd, qdd, p], [balance, ne.tau, t.tau])
    qv, qdv, qddv = _state("six", 0.4, [2, -3, 5], [0.5, -1.0, 1.2], [3.0, -2.0, 4.0])
    pv = closed_parameter_vector(closed)
    bal, tau_all, tau_act = (np.asarray(x).ravel() for x in f(qv, qdv, qddv, pv))
    assert np.max(np.abs(bal)) < 1e-9
    act, pas = closed.indices(closed.active), closed.indices(closed.passive)
    assert np.max(np.abs(tau_all[pas])) < 1e-9  # ankle and shoulder carry no torque
    assert np.allclose(tau_all[act], tau_act, atol=1e-9)


def test_power_balance_along_a_closed_motion() -> None:
    """Actuator power = d(T + V)/dt: the pinned tip does no work."""
    closed = SIXBAR
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    total = kinetic_energy(cs.chain, q, qd) + potential_energy(cs.chain, q)
    energy = ca.Function("E", [q, qd, p], [total])
    solver = SOLVERS["six"]
    inverse = ClosedLoopInverseDynamics.build(closed, jit=False)
    t = np.linspace(0.0, 1.0, 2001)
    s = 3 * t**2 - 2 * t**3
    Th = SEATED + np.outer(s, STANDING - SEATED)
    Thd = np.outer(6 * t - 6 * t**2, STANDING - SEATED)
    Thdd = np.outer(6 - 12 * t, STANDING - SEATED)
    Q, QD, QDD = solver.trajectory(Th, Thd, Thdd)
    res = inverse(Q, QD, QDD)
    act = closed.indices(closed.active)
    power = np.sum(res.tau * QD[:, act], axis=1)
    pv = closed_parameter_vector(closed)
    E = np.array([float(energy(Q[i], QD[i], pv)) for i in range(len(t))])
    dE = np.gradient(E, t, edge_order=2)
    assert np.max(np.abs(power - dE)[5:-5]) < 1e-3 * np.max(np.abs(power))


def test_space_fixed_terms_transform_as_the_map_says() -> None:
    closed = SIXBAR
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    sf = space_fixed_map(closed)
    qs, qds, qdds = (ca.SX.sym(s, n) for s in ("qs", "qds", "qdds"))
    terms = space_fixed_terms(cs, sf, qs, qds)
    qb, qdb = ca.SX.sym("qb", n), ca.SX.sym("qdb", n)
    body = lagrangian_terms(cs.chain, qb, qdb)
    sa = space_fixed_space_actuated(cs, sf, qs, qds, qdds)
    f = ca.Function("f", [qs, qds, qdds, qb, qdb, p],
                    [terms.M, terms.J, body.M, sa.tau, sa.lam, sa.det,
                     terms.M @ qdds + terms.C @ qds + terms.G])
    qv, qdv, qddv = _state("six", 0.3, [1, 2, 3], [0.3, -0.8, 0.5], [1.0, 2.0, -1.0])
    L = sf.L
    pv = closed_parameter_vector(closed)
    Ms, Js, Mb, tau_s, lam_s, det_s, B_s = (np.asarray(x) for x in
                                           f(sf.to_space(qv), L @ qdv, L @ qddv, qv, qdv, pv))
    Linv = np.linalg.inv(L)
    assert np.allclose(Ms, Linv.T @ Mb @ Linv, atol=1e-10)
    # The study's space-fixed Type II condition: det = l1 d5 sin(q4 - q1) = -k sin(q1 - q4).
    q_s = sf.to_space(qv)
    l1 = BODY.shank.length_m
    assert det_s.item() == pytest.approx(l1 * qv[4] * np.sin(q_s[3] - q_s[0]), rel=1e-10)
    # The space-actuated solution satisfies the body-fixed equations with τ_b = Lᵀ S_sᵀ τ_s.
    act = closed.indices(closed.active)
    F_s = np.zeros(n)
    F_s[act] = tau_s.ravel()
    B_b = L.T @ B_s.ravel()
    Jb = Js @ L
    assert np.allclose(L.T @ F_s + Jb.T @ lam_s.ravel(), B_b, atol=1e-9)


def _redundant():
    return human_device_loop(BODY, active=("ankle", "knee", "hip", "device"))


def test_redundant_actuation_null_space_and_weighted_least_squares() -> None:
    closed = _redundant()
    qv, qdv, qddv = _state("six", 0.5, [0, 0, 0], [0.4, -1.0, 1.0], [2.0, -3.0, 1.0])
    inverse = ClosedLoopInverseDynamics.build(closed, jit=False)
    res = inverse(qv[None], qdv[None], qddv[None])
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    tau_o = ca.Function("t", [q, qd, qdd, p], [rnea(cs.chain, q, qd, qdd).tau,
                                               ca.jacobian(closure(cs, q), q)])
    pv = closed_parameter_vector(closed)
    To, J = (np.asarray(x) for x in tau_o(qv, qdv, qddv, pv))
    act = closed.indices(closed.active)
    S = np.zeros((len(act), n))
    S[range(len(act)), act] = 1

    def residual(tau, lam):
        return np.max(np.abs(S.T @ tau + J.T @ lam - To.ravel()))

    tau, lam = res.tau[0], res.lam[0]
    assert residual(tau, lam) < 1e-9
    N_tau, N_lam = res.null_tau[0], res.null_lam[0]
    assert N_tau.shape == (4, 1)
    assert residual(tau + N_tau[:, 0] * 37.0, lam + N_lam[:, 0] * 37.0) < 1e-9
    # The null-space load is a tip force along the device (it passes through the shoulder).
    frames = forward_kinematics(closed.chain, qv)
    axis = np.asarray(ca.evalf(frames[4].p - frames[3].p)).ravel()[:2]
    cross = axis[0] * N_lam[1, 0] - axis[1] * N_lam[0, 0]
    assert abs(cross) < 1e-9 * np.linalg.norm(N_lam[:, 0]) * np.linalg.norm(axis)
    # Weighted least squares: the minimum of τᵀτ over the null space.
    cost = lambda z: np.sum((tau + N_tau[:, 0] * z) ** 2)  # noqa: E731
    assert cost(0.0) <= min(cost(1e-3), cost(-1e-3))
    # A heavy weight on the ankle drives it to zero: the non-redundant solution returns.
    heavy = ClosedLoopInverseDynamics.build(closed, jit=False, weights={"ankle": 1e12})
    r2 = heavy(qv[None], qdv[None], qddv[None])
    plain = ClosedLoopInverseDynamics.build(SIXBAR, jit=False)(qv[None], qdv[None], qddv[None])
    assert abs(r2.tau[0, 0]) < 1e-6
    assert np.allclose(r2.tau[0, 1:], plain.tau[0], atol=1e-5)
    assert np.allclose(r2.lam[0], plain.lam[0], atol=1e-5)


def test_known_passive_force_e_g_a_spring_in_the_device() -> None:
    """Ankle, knee, hip actuated; the device passive with a known force (issue 5's spring)."""
    closed = human_device_loop(BODY, active=("ankle", "knee", "hip"))
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    spring = ca.SX.sym("F")
    applied = ca.vertcat(0, 0, 0, 0, spring)
    a = C.complete_joint_space(cs, q, qd, qdd, applied)
    c, ne = C.cut_open_newton_euler(cs, q, qd, qdd, applied)
    d = C.nakamura_ghodoussi(cs, q, qd, qdd, applied)
    f = ca.Function("f", [q, qd, qdd, p, spring], [a.tau, c.tau, d.tau, a.lam, c.lam, ne.tau])
    qv, qdv, qddv = _state("six", 0.2, [0, 0, 0], [0.4, -1.0, 1.0], [2.0, -3.0, 1.0])
    out = [np.asarray(x).ravel() for x in f(qv, qdv, qddv, closed_parameter_vector(closed), 250.0)]
    assert np.allclose(out[0], out[1], atol=1e-8) and np.allclose(out[0], out[2], atol=1e-8)
    assert np.allclose(out[3], out[4], atol=1e-8)
    assert out[5][4] == pytest.approx(250.0)  # the device joint carries the spring force
