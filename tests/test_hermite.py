"""Two-point Hermite polynomials (sitstand.trajectory.hermite) against closed forms and SciPy."""

import subprocess
import sys
from math import factorial

import numpy as np
import pytest
from scipy.interpolate import BPoly

from sitstand.trajectory import hermite


@pytest.mark.parametrize("k", [3, 5])
def test_the_end_conditions_are_met(k):
    rng = np.random.default_rng(k)
    left, right = rng.normal(size=(4, k)) * 10, rng.normal(size=(4, k)) * 10
    h = np.array([0.05, 0.1, 1.0, 3.0])
    c = hermite.coefficients(left, right, h)
    assert c.shape == (4, 2 * k)
    for j in range(k):
        # the j-th derivative's rounding grows as 1 / hʲ (the same for SciPy's)
        tol = 1e-11 * np.abs(np.concatenate([left, right], axis=1)).max() / h**j
        for u, expected in ((0.0, left[:, j]), (1.0, right[:, j])):
            assert np.all(np.abs(hermite.evaluate(c, u, h, j) - expected) <= tol), (j, u)


def test_a_polynomial_of_its_degree_is_reproduced():
    """The minimum-jerk rise q(t) = 10τ³ − 15τ⁴ + 6τ⁵, τ = t / 2, from its own end states
    on [0.4, 0.9]: the quintic is the rise itself, derivatives 3 and 4 included."""
    T, t0, t1 = 2.0, 0.4, 0.9
    powers = {3: 10.0, 4: -15.0, 5: 6.0}

    def d(t, j):  # the j-th time derivative of q at t
        return sum(a * factorial(m) / factorial(m - j) * (t / T) ** (m - j) / T**j
                   for m, a in powers.items() if m >= j)

    c = hermite.coefficients([d(t0, j) for j in range(3)], [d(t1, j) for j in range(3)],
                             t1 - t0)
    t = np.linspace(t0, t1, 11)
    for j in range(5):
        np.testing.assert_allclose(hermite.evaluate(c, (t - t0) / (t1 - t0), t1 - t0, j),
                                   d(t, j), rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("k", [3, 5])
def test_it_is_scipys_hermite_polynomial(k):
    rng = np.random.default_rng(10 + k)
    t0, h = 1.3, 0.04
    left, right = rng.normal(size=k), rng.normal(size=k)
    reference = BPoly.from_derivatives([t0, t0 + h], [list(left), list(right)])
    c = hermite.coefficients(left, right, h)
    t = np.linspace(t0, t0 + h, 17)
    for j in range(2 * k):
        expected = reference.derivative(j)(t) if j else reference(t)
        scale = np.abs(expected).max() + 1.0
        np.testing.assert_allclose(hermite.evaluate(c, (t - t0) / h, h, j) / scale,
                                   expected / scale, atol=1e-9)


def test_writing_a_results_folder_does_not_load_scipy_interpolate():
    """Its import took 0.44 s of every results folder (see the module docstring)."""
    code = ("import sys, sitstand.report.folder; "
            "print('scipy.interpolate' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
