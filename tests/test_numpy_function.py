"""NumpyFunction: a CasADi SX function replayed on NumPy arrays equals CasADi's map."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from sitstand.mechanism.numpy_function import NumpyFunction


def test_equals_casadi_map_on_many_operations_including_nan_and_inf() -> None:
    x, y = ca.SX.sym("x", 2), ca.SX.sym("y")
    exprs = ca.vertcat(
        ca.atan2(x[0], x[1]) * y - ca.sqrt(x[0]) / y, ca.fmax(x[0], y) + ca.fmin(x[1], 0.3),
        ca.fabs(x[1]) ** 1.5 + x[0] ** y, ca.if_else(x[0] > y, ca.sin(y), ca.cos(x[1])),
        ca.exp(-x[0] ** 2) + ca.log(ca.fabs(y)) + ca.tanh(x[1]) + 1 / x[1],
        ca.sign(y) * ca.floor(3 * x[0]) + ca.fmod(y, 0.7), 2.5, ca.inf,
    )
    f = ca.Function("f", [x, y], [exprs, ca.jacobian(exprs, x) @ x])
    rng = np.random.default_rng(0)
    X, Y = rng.normal(size=(500, 2)), rng.normal(size=(500, 1))
    X[:3] = [[0.0, 0.0], [-1.0, 0.0], [np.inf, 1.0]]
    want = [np.asarray(o).T for o in f.map(500)(X.T, Y.T)]
    got = NumpyFunction(f)(X, Y)
    for g, w in zip(got, want):
        assert g.shape == w.shape
        np.testing.assert_allclose(g, w, rtol=1e-14, atol=1e-14, equal_nan=True)


def test_operation_without_numpy_counterpart_is_refused() -> None:
    x = ca.SX.sym("x")
    with pytest.raises(NotImplementedError, match="no NumPy counterpart"):
        NumpyFunction(ca.Function("f", [x], [ca.erf(x)]))


def test_shared_input_given_once_is_broadcast() -> None:
    q, p = ca.SX.sym("q", 2), ca.SX.sym("p", 3)
    f = ca.Function("f", [q, p], [ca.vertcat(p[0] * ca.sin(q[0]) + p[1], q[1] * p[2])])
    Q, P = np.random.default_rng(1).normal(size=(50, 2)), np.array([0.5, -1.0, 2.0])
    want = np.asarray(f.map(50)(Q.T, P)).T
    np.testing.assert_allclose(NumpyFunction(f)(Q, P)[0], want, rtol=1e-14, atol=1e-15)
