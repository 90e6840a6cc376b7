"""Physical identities of the open-chain dynamics (independent formulations must agree)."""

from __future__ import annotations

import casadi as ca
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from random_chains import chains, random_chain, state, symbols

from sitstand.dynamics.lagrange import lagrangian_terms
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.mechanism.chain import Chain, EndFrame, Joint, JointType, Link, symbolic_copy
from sitstand.mechanism.kinematics import end_point, forward_kinematics, numeric_frames

SETTINGS = settings(max_examples=25, deadline=None)


def _functions(chain: Chain) -> ca.Function:
    q, qd, qdd = symbols(chain.n)
    ne = rnea(chain, q, qd, qdd)
    lag = lagrangian_terms(chain, q, qd)
    return ca.Function(
        "f",
        [q, qd, qdd],
        [ne.tau, lag.M, lag.C, lag.G, lag.kinetic, lag.potential, ca.jacobian(ne.tau, qdd)],
    )


@SETTINGS
@given(chains)
def test_newton_euler_equals_lagrange(chain: Chain) -> None:
    f = _functions(chain)
    q, qd, qdd = state(hash(chain.name) % 1000, chain.n)
    tau, M, C, G, *_ = (np.array(v) for v in f(q, qd, qdd))
    lagrange = M @ qdd + C @ qd + G.ravel()
    assert np.allclose(tau.ravel(), lagrange, atol=1e-9, rtol=0)


@SETTINGS
@given(chains)
def test_mass_matrix_is_the_torque_jacobian_and_positive_definite(chain: Chain) -> None:
    f = _functions(chain)
    q, qd, qdd = state(7, chain.n)
    _, M, *_, dtau_dqdd = (np.array(v) for v in f(q, qd, qdd))
    assert np.allclose(M, dtau_dqdd, atol=1e-9)
    assert np.allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0


@SETTINGS
@given(chains)
def test_mdot_minus_2c_is_skew_symmetric(chain: Chain) -> None:
    q, qd, _ = symbols(chain.n)
    lag = lagrangian_terms(chain, q, qd)
    Mdot = ca.reshape(ca.jtimes(ca.vec(lag.M), q, qd), chain.n, chain.n)
    S = ca.Function("S", [q, qd], [Mdot - 2 * lag.C])
    x, xd, _ = state(3, chain.n)
    S_num = np.array(S(x, xd))
    assert np.allclose(S_num, -S_num.T, atol=1e-9)


@SETTINGS
@given(chains)
def test_gravity_is_gradient_of_potential(chain: Chain) -> None:
    q, qd, qdd = symbols(chain.n)
    lag = lagrangian_terms(chain, q, qd)
    # G from Newton–Euler at rest, against dV/dq from the energy.
    g_ne = rnea(chain, q, ca.DM.zeros(chain.n), ca.DM.zeros(chain.n)).tau
    f = ca.Function("g", [q], [g_ne, ca.gradient(lag.potential, q)])
    x, _, _ = state(5, chain.n)
    a, b = f(x)
    assert np.allclose(np.array(a), np.array(b), atol=1e-9)


@settings(max_examples=10, deadline=None)
@given(st.integers(0, 10_000))
def test_power_balance_along_a_trajectory(seed: int) -> None:
    """tau . qdot = d(T + V)/dt along q(t) = q0 + a sin(w t) + b t^2."""
    chain = random_chain(seed, 4)
    n = chain.n
    t = ca.SX.sym("t")
    rng = np.random.default_rng(seed)
    q0, a, b, w = (
        rng.normal(size=n),
        rng.normal(size=n),
        rng.normal(size=n) * 0.3,
        rng.uniform(1, 3, n),
    )
    q = ca.DM(q0) + ca.DM(a) * ca.sin(ca.DM(w) * t) + ca.DM(b) * t**2
    qd = ca.jacobian(q, t)
    qdd = ca.jacobian(qd, t)
    qs, qds, _ = symbols(n)
    lag = lagrangian_terms(chain, qs, qds)
    energy = ca.substitute(lag.kinetic + lag.potential, ca.vertcat(qs, qds), ca.vertcat(q, qd))
    tau = rnea(chain, q, qd, qdd).tau
    f = ca.Function("p", [t], [ca.dot(tau, qd), ca.jacobian(energy, t)])
    for time in np.linspace(0, 2, 7):
        power, dE = (float(v) for v in f(time))
        assert abs(power - dE) < 1e-8 * max(1.0, abs(power))


def test_double_pendulum_closed_form() -> None:
    """Two point masses on massless rods in the vertical plane: the textbook equations."""
    m1, m2, l1, l2, g = 1.3, 0.7, 0.9, 0.6, 9.81
    chain = Chain(
        "double-pendulum",
        (
            Joint("j1", JointType.REVOLUTE, link=Link(m1, np.array([l1, 0, 0]), np.zeros((3, 3)))),
            Joint(
                "j2",
                JointType.REVOLUTE,
                a=l1,
                link=Link(m2, np.array([l2, 0, 0]), np.zeros((3, 3))),
            ),
        ),
    )
    q, qd, qdd = np.array([0.4, -1.1]), np.array([1.5, -0.7]), np.array([-2.0, 3.0])
    expr = rnea(chain, ca.DM(q), ca.DM(qd), ca.DM(qdd)).tau
    tau = np.array(ca.evalf(expr)).ravel()
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
    M12 = m2 * l2**2 + m2 * l1 * l2 * c2
    M22 = m2 * l2**2
    h = m2 * l1 * l2 * s2
    # angles from the horizontal x axis, y up: V = g (m1 l1 s1 + m2 (l1 s1 + l2 s12))
    G1 = g * ((m1 + m2) * l1 * np.cos(q[0]) + m2 * l2 * np.cos(q[0] + q[1]))
    G2 = g * m2 * l2 * np.cos(q[0] + q[1])
    tau1 = M11 * qdd[0] + M12 * qdd[1] - h * (2 * qd[0] * qd[1] + qd[1] ** 2) + G1
    tau2 = M12 * qdd[0] + M22 * qdd[1] + h * qd[0] ** 2 + G2
    assert np.allclose(tau, [tau1, tau2], atol=1e-12)


def test_reactions_balance_each_link() -> None:
    """Newton's law on the whole chain: ground reaction = total mass x (CoM accel - g)."""
    chain = random_chain(11, 4, planar=False)
    q, qd, qdd = symbols(chain.n)
    result = rnea(chain, q, qd, qdd)
    frames = forward_kinematics(chain, q)
    momentum_rate = 0
    for i, joint in enumerate(chain.joints):
        c = frames[i].point(joint.link.com)
        acc = ca.jtimes(ca.jtimes(c, q, qd), q, qd) + ca.jtimes(c, q, qdd)
        momentum_rate = momentum_rate + joint.link.mass * (acc - ca.DM(chain.gravity))
    f = ca.Function("b", [q, qd, qdd], [result.forces[0], momentum_rate])
    a, b = f(*state(2, chain.n))
    assert np.allclose(np.array(a), np.array(b), atol=1e-9)


def test_external_force_equals_jacobian_transpose() -> None:
    """A force F at the end point costs tau = -J^T F (virtual work)."""
    chain = random_chain(5, 4)
    q, qd, qdd = symbols(chain.n)
    F = ca.DM([3.0, -2.0, 1.5])
    n = chain.n
    tip = end_point(chain, q)
    # the end point lies in the last link's frame at the end frame's origin
    local = ca.vertcat(chain.end.a, 0, 0)  # type: ignore[union-attr]
    zero = ca.DM.zeros(n)
    loaded = rnea(chain, q, zero, zero, [PointForce(n - 1, local, F)]).tau
    free = rnea(chain, q, zero, zero).tau
    f = ca.Function("e", [q], [loaded - free, -ca.jacobian(tip, q).T @ F])
    a, b = f(state(9, n)[0])
    assert np.allclose(np.array(a), np.array(b), atol=1e-9)


def test_parametric_chain_matches_numeric_chain() -> None:
    """Compiling with the chain's numbers as parameters changes nothing."""
    from sitstand.mechanism.chain import parameter_vector

    chain = random_chain(21, 5)
    chain_sym, p = symbolic_copy(chain)
    q, qd, qdd = symbols(chain.n)
    f = ca.Function("f", [q, qd, qdd, p], [rnea(chain_sym, q, qd, qdd).tau])
    g = ca.Function("g", [q, qd, qdd], [rnea(chain, q, qd, qdd).tau])
    x = state(4, chain.n)
    assert np.allclose(np.array(f(*x, parameter_vector(chain))), np.array(g(*x)), atol=1e-12)


def test_compiled_inverse_dynamics_all_variants_agree() -> None:
    """Baked-in or parametric, VM or JIT, one sample or many: the same numbers."""
    from sitstand.dynamics.compiled import InverseDynamics

    chain = random_chain(8, 3)
    other = random_chain(9, 3)
    other = Chain(
        other.name,
        tuple(
            j.__class__(**{**j.__dict__, "type": k.type})
            for j, k in zip(other.joints, chain.joints)
        ),
        end=other.end,
    )
    rng = np.random.default_rng(1)
    Q, QD, QDD = (rng.normal(size=(50, 3)) for _ in range(3))
    baked = InverseDynamics.build(chain, jit=False)(Q, QD, QDD)
    jit = InverseDynamics.build(chain, jit=True)(Q, QD, QDD)
    parametric = InverseDynamics.build(chain, jit=False, parametric=True)
    for a, b, c in zip(baked, jit, parametric(Q, QD, QDD)):
        assert np.allclose(a, b, atol=1e-10) and np.allclose(a, c, atol=1e-10)
    single = InverseDynamics.build(chain, jit=False)(Q[3], QD[3], QDD[3])
    assert np.allclose(single[0][0], baked[0][3])
    swapped = parametric.with_chain(other)(Q, QD, QDD)[0]
    assert np.allclose(swapped, InverseDynamics.build(other, jit=False)(Q, QD, QDD)[0], atol=1e-10)


@SETTINGS
@given(chains, st.floats(-np.pi, np.pi), st.floats(-0.5, 0.5))
def test_numeric_frames_equal_the_casadi_kinematics(chain: Chain, angle: float,
                                                    offset: float) -> None:
    # revolute and prismatic joints, twisted axes, and an end frame with all four numbers
    twisted = Chain(chain.name, chain.joints, end=EndFrame(angle, 0.2, offset, -angle))
    for c in (chain, twisted, Chain(chain.name, chain.joints)):
        q, *_ = state(hash(chain.name) % 1000, c.n)
        expected = forward_kinematics(c, q)
        got = numeric_frames(c, q)
        assert len(got) == len(expected)
        for f, e in zip(got, expected):
            assert np.allclose(f.p, np.array(e.p).ravel(), atol=1e-12, rtol=0)
            assert np.allclose(f.R, np.array(e.R), atol=1e-12, rtol=0)
