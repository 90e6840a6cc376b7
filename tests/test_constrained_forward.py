"""Independent check: the four-bar driven by the computed torque retraces the motion.

Forward dynamics of the chain cut open with the loop held by Lagrange multipliers
(index-1 DAE, Baumgarte-stabilised) is integrated by scipy's solve_ivp; the crank torque
comes from the closed-loop inverse dynamics of the prescribed crank motion.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from sitstand.dynamics.closed_loop import ClosedLoopInverseDynamics
from sitstand.dynamics.lagrange import lagrangian_terms
from sitstand.mechanism.human_device import fourbar_loop
from sitstand.mechanism.loop import closed_parameter_vector, closure, symbolic_closed_copy
from sitstand.mechanism.loop_solve import LoopSolver


def crank(t: float) -> tuple[float, float, float]:
    return (0.3 + 1.5 * t + 0.5 * np.sin(2 * t), 1.5 + np.cos(2 * t), -2 * np.sin(2 * t))


def test_fourbar_forward_integration_retraces_the_prescribed_motion() -> None:
    closed = fourbar_loop()
    n = closed.n
    cs, p = symbolic_closed_copy(closed)
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    terms = lagrangian_terms(cs.chain, q, qd)
    eta = closure(cs, q)
    J = ca.jacobian(eta, q)
    conv = ca.jtimes(ca.jtimes(eta, q, qd), q, qd)
    model = ca.Function("model", [q, qd, p], [terms.M, terms.C @ qd + terms.G, J, conv, eta])
    pv = closed_parameter_vector(closed)
    solver = LoopSolver(closed)
    inverse = ClosedLoopInverseDynamics.build(closed, jit=False)

    def torque(t: float) -> float:
        th, thd, thdd = crank(t)
        qr = solver.solve([th])
        qdr, qddr = solver.rates(qr, [thd], [thdd])
        return float(inverse(qr[None], qdr[None], qddr[None]).tau[0, 0])

    alpha, beta = 20.0, 20.0  # Baumgarte: drives closure drift to zero

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        qv, qdv = x[:n], x[n:]
        M, h, Jv, c, e = (np.asarray(v) for v in model(qv, qdv, pv))
        tau = np.array([torque(t), 0.0, 0.0])
        m = Jv.shape[0]
        A = np.block([[M, -Jv.T], [Jv, np.zeros((m, m))]])
        b = np.concatenate([tau - h.ravel(),
                            -c.ravel() - 2 * alpha * (Jv @ qdv) - beta**2 * e.ravel()])
        qdd = np.linalg.solve(A, b)[:n]
        return np.concatenate([qdv, qdd])

    th0, thd0, _ = crank(0.0)
    q0 = solver.solve([th0])
    qd0, _ = solver.rates(q0, [thd0], [0.0])
    times = np.linspace(0.0, 2.0, 21)
    sol = solve_ivp(rhs, (0.0, 2.0), np.concatenate([q0, qd0]), t_eval=times,
                    rtol=1e-10, atol=1e-12, method="DOP853")
    assert sol.success
    prescribed = np.array([crank(t)[0] for t in times])
    assert np.max(np.abs(sol.y[0] - prescribed)) < 1e-6
    # the passive joints follow the closed-form solution too, and the loop stays closed
    Q_ref = solver.solve_path(prescribed[:, None])
    assert np.max(np.abs(sol.y[:n].T - Q_ref)) < 1e-6
    assert max(solver.residual(sol.y[:n, k]) for k in range(len(times))) < 1e-8
