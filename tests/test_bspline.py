"""Clamped cubic B-splines: exact basis and derivatives, boundary conditions, convex hull."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from sitstand.errors import InputError
from sitstand.trajectory.bspline import (
    BoundaryConditions,
    ClampedCubicBSpline,
    SplineParametrisation,
)


@pytest.mark.parametrize("segments", [1, 2, 3, 8, 13])
def test_basis_and_derivatives_match_scipy(segments: int) -> None:
    spline = ClampedCubicBSpline(segments)
    s = np.concatenate([np.linspace(0, 1, 257), np.random.default_rng(0).uniform(size=50)])
    ours = spline.basis_all(s)
    for j in range(spline.num_control_points):
        c = np.zeros(spline.num_control_points)
        c[j] = 1.0
        reference = BSpline(spline.knots, c, 3)
        for k in range(4):
            scale = max(1.0, np.abs(reference(s, nu=k)).max())
            assert np.allclose(ours[k, :, j], reference(s, nu=k), atol=1e-12 * scale)
    assert np.allclose(ours[0].sum(axis=1), 1.0, atol=1e-14)  # partition of unity
    assert np.allclose(ours[1].sum(axis=1), 0.0, atol=1e-10)


@pytest.mark.parametrize("segments", [1, 4, 16])
def test_the_basis_of_many_times_is_that_of_each_time_alone(segments: int) -> None:
    """The basis is evaluated for all times at once (A2.3 elementwise): the same numbers,
    bit for bit, as one time at a time, on the knots and at both ends too."""
    spline = ClampedCubicBSpline(segments)
    s = np.concatenate([[0.0, 1.0], spline.knots[4:-4], np.linspace(0, 1, 97),
                        np.random.default_rng(5).uniform(size=40)])
    together = spline.basis_all(s)
    alone = np.stack([spline.basis_all(s[i : i + 1])[:, 0] for i in range(len(s))], axis=1)
    np.testing.assert_array_equal(together, alone)


def test_time_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(1)
    spline = ClampedCubicBSpline(8)
    C = rng.normal(size=(11, 3))
    T = 2.5
    t = np.linspace(0.05, T - 0.05, 40)
    h = 1e-5
    B, Bd, Bdd, _ = spline.time_basis(t / T, T)
    value = lambda tt: spline.basis(tt / T) @ C  # noqa: E731
    fd1 = (value(t + h) - value(t - h)) / (2 * h)
    fd2 = (value(t + h) - 2 * value(t) + value(t - h)) / h**2
    assert np.allclose(Bd @ C, fd1, atol=1e-7)
    assert np.allclose(Bdd @ C, fd2, atol=1e-3)
    velocity = lambda tt: spline.time_basis(tt / T, T)[1] @ C  # noqa: E731
    assert np.allclose(Bdd @ C, (velocity(t + h) - velocity(t - h)) / (2 * h), atol=1e-6)


def test_time_basis_with_symbolic_duration() -> None:
    spline = ClampedCubicBSpline(5)
    s = np.linspace(0, 1, 9)
    T = ca.SX.sym("T")
    symbolic = spline.time_basis(s, T)
    numeric = spline.time_basis(s, 1.7)
    for k in range(4):
        f = ca.Function("f", [T], [ca.SX(symbolic[k])])
        assert np.allclose(np.asarray(f(1.7)), numeric[k], rtol=1e-14, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    segments=st.integers(3, 12),
    duration=st.floats(0.3, 6.0),
    with_acceleration=st.booleans(),
    seed=st.integers(0, 2**31 - 1),
)
def test_boundary_conditions_hold_exactly(
    segments: int, duration: float, with_acceleration: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    n = 3
    bc = BoundaryConditions(
        q_start=rng.normal(size=n), q_end=rng.normal(size=n),
        qd_start=rng.normal(size=n), qd_end=rng.normal(size=n),
        qdd_start=rng.normal(size=n) if with_acceleration else None,
        qdd_end=rng.normal(size=n) if with_acceleration else None,
    )
    param = SplineParametrisation.create(n, segments, bc)
    values = bc.values(n)
    free = rng.normal(size=(param.num_free_control_points(), n)) * 10
    C = param.control_points(free, param.condition_rhs(values, duration))
    trajectory = param.trajectory(C, duration)
    ends = np.array([0.0, duration])
    for order, (start, end) in enumerate([("q_start", "q_end"), ("qd_start", "qd_end"),
                                          ("qdd_start", "qdd_end")]):
        if getattr(bc, start) is None:
            continue
        got = trajectory.derivative(ends, order)
        scale = 1.0 + np.abs(C).max() / duration**order
        assert np.allclose(got[0], getattr(bc, start), rtol=0, atol=1e-12 * scale)
        assert np.allclose(got[1], getattr(bc, end), rtol=0, atol=1e-12 * scale)
    # The free control points come back unchanged.
    assert np.array_equal(param.free_from_control_points(C), free)


def test_non_nested_conditions_eliminate_the_right_points() -> None:
    # Velocity at the start without a position: the first point stays free.
    bc = BoundaryConditions(q_start=None, q_end=[1.0], qd_start=[2.0], qd_end=None)
    param = SplineParametrisation.create(1, 6, bc)
    assert 0 in param.free_indices()
    free = np.random.default_rng(3).normal(size=(param.num_free_control_points(), 1))
    C = param.control_points(free, param.condition_rhs(bc.values(1), 1.3))
    tr = param.trajectory(C, 1.3)
    assert np.isclose(tr.derivative([0.0], 1)[0, 0], 2.0, atol=1e-12)
    assert np.isclose(tr.value([1.3])[0, 0], 1.0, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(segments=st.integers(1, 10), seed=st.integers(0, 2**31 - 1))
def test_convex_hull_bounds_the_whole_curve(segments: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-1.0, 0.2]), np.array([0.5, 2.0])
    spline = ClampedCubicBSpline(segments)
    C = lo + rng.uniform(size=(spline.num_control_points, 2)) * (hi - lo)
    C[rng.integers(0, len(C))] = hi  # some points on the limit
    q = spline.basis(np.linspace(0, 1, 5001)) @ C
    assert np.all(q >= lo - 1e-12) and np.all(q <= hi + 1e-12)


def test_greville_reproduces_straight_lines() -> None:
    spline = ClampedCubicBSpline(7)
    g = spline.greville()
    s = np.linspace(0, 1, 33)
    assert np.allclose(spline.basis(s) @ (2 * g - 1), 2 * s - 1, atol=1e-14)


def test_bad_input() -> None:
    with pytest.raises(InputError, match="segments"):
        ClampedCubicBSpline(0)
    with pytest.raises(InputError, match="too few"):
        SplineParametrisation.create(
            1, 2, BoundaryConditions([0.0], [1.0], qdd_start=[0.0], qdd_end=[0.0])
        )
    with pytest.raises(InputError, match="q_start"):
        BoundaryConditions([0.0, 1.0], [1.0, 2.0, 3.0]).values(3)
