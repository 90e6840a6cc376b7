"""The engine against optima known in closed form (a single link)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from sitstand.dynamics.newton_euler import rnea
from sitstand.mechanism.chain import Chain, Joint, JointType, Link, parameter_vector, symbolic_copy
from sitstand.optimize.nlp import build
from sitstand.optimize.problem import Duration, Problem
from sitstand.trajectory.bspline import BoundaryConditions

MASS, COM, IZZ = 2.0, 0.4, 0.05
J = IZZ + MASS * COM**2  # inertia about the joint


def single_link(gravity: float) -> tuple[ca.Function, np.ndarray]:
    link = Link(MASS, np.array([COM, 0.0, 0.0]), np.diag([0.0, IZZ, IZZ]))
    chain = Chain("link", (Joint("j", JointType.REVOLUTE, link=link),),
                  gravity=np.array([0.0, -gravity, 0.0]))
    chain_sym, p = symbolic_copy(chain)
    q, qd, qdd = (ca.SX.sym(k, 1) for k in ("q", "qd", "qdd"))
    tau = rnea(chain_sym, q, qd, qdd).tau
    f = ca.Function("signals", [q, qd, qdd, p], [tau], ["q", "qd", "qdd", "p"], ["tau"])
    return f, parameter_vector(chain)


@pytest.mark.parametrize("mode", ["structured", "expand"])
def test_free_link_effort_optimum_is_the_cubic(mode: str) -> None:
    """No gravity: τ = J θ̈, and min ∫τ² with rest-to-rest ends is θ = A(3s² − 2s³).

    The cubic lies in the spline space and Gauss quadrature (4 points a span) integrates
    the piecewise quadratic θ̈² exactly, so the discrete optimum is the continuous one:
    ∫ τ² dt = 12 J² A² / T³.
    """
    f, p = single_link(0.0)
    A, T = 0.8, 1.5
    problem = Problem(signals=f, boundary=BoundaryConditions([0.0], [A]), segments=6,
                      samples=24, duration=Duration(T), parameters=p, quadrature="gauss")
    result = build(problem, mode=mode).solve()
    assert result.success, result.message
    assert result.objective == pytest.approx(12 * J**2 * A**2 / T**3, rel=1e-10)
    t = np.linspace(0, T, 301)
    s = t / T
    assert np.allclose(result.trajectory.value(t)[:, 0], A * (3 * s**2 - 2 * s**3), atol=1e-8)
    # IPOPT's own first-order residuals at the optimum.
    assert result.dual_infeasibility < 1e-8
    assert result.primal_infeasibility < 1e-8


def _linear_pendulum_optimum(T: float, A: float) -> tuple[float, object]:
    """min ∫ (J φ̈ + k φ)² dt, φ(0) = φ̇(0) = φ̇(T) = 0, φ(T) = A, in closed form.

    Euler–Lagrange: (J D² + k)² φ = 0, so φ = (a + b t) cos ωt + (c + d t) sin ωt with
    ω² = k / J; the four boundary conditions fix a, b, c, d.
    """
    k = MASS * 9.81 * COM
    w = np.sqrt(k / J)

    def basis(t: float, order: int) -> np.ndarray:
        c, s = np.cos(w * t), np.sin(w * t)
        if order == 0:
            return np.array([c, t * c, s, t * s])
        if order == 1:
            return np.array([-w * s, c - w * t * s, w * c, s + w * t * c])
        return np.array([-w * w * c, -2 * w * s - w * w * t * c, -w * w * s,
                         2 * w * c - w * w * t * s])

    M = np.array([basis(0, 0), basis(0, 1), basis(T, 0), basis(T, 1)])
    coef = np.linalg.solve(M, [0.0, 0.0, A, 0.0])
    cost = quad(lambda t: (J * basis(t, 2) @ coef + k * basis(t, 0) @ coef) ** 2, 0, T,
                epsabs=1e-15, epsrel=1e-12)[0]
    return cost, lambda t: np.array([basis(ti, 0) @ coef for ti in np.atleast_1d(t)])


def test_small_pendulum_swing_matches_the_linearised_closed_form() -> None:
    """A hanging link, 0.01 rad swing: the nonlinear optimum ≈ the linear closed form."""
    f, p = single_link(9.81)
    T, A = 1.0, 0.01
    cost, phi = _linear_pendulum_optimum(T, A)
    bottom = -np.pi / 2
    errors = []
    for segments in (8, 16):
        problem = Problem(signals=f, boundary=BoundaryConditions([bottom], [bottom + A]),
                          segments=segments, samples=4 * segments, duration=Duration(T),
                          parameters=p, quadrature="gauss")
        result = build(problem).solve()
        assert result.success, result.message
        t = np.linspace(0, T, 201)
        error = np.abs(result.trajectory.value(t)[:, 0] - bottom - phi(t)).max() / A
        errors.append(error)
        assert result.objective == pytest.approx(cost, rel=2e-3 if segments == 8 else 1e-4)
    assert errors[1] < 2e-4
    assert errors[1] < errors[0] / 4  # converges as the spline is refined
