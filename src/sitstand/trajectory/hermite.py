"""Two-point Hermite polynomials: the value and first k − 1 derivatives given at both ends.

Degree 2k − 1 on each interval [t₀, t₀ + h]: k = 3 is the quintic Hermite interpolant of
(q, q̇, q̈) that ``motion.mot`` is refined with, k = 5 the come-to-rest pad of degree 9
(:mod:`sitstand.report.opensim_export`). Written as coefficients in powers of
v = u − ½, u = (t − t₀) / h ∈ [0, 1], where the conditions' linear system is small (2k ×
2k, the same for every interval) and vectorised over any number of intervals. About the
middle of the interval, not its start: powers of u lost 1e-10 of the 4th derivative's
scale at u = 1 on degree 9 (its alternating terms), powers of v at most 6e-13 at either
end, as SciPy's Bernstein form (3e-13).

Why not SciPy's ``BPoly.from_derivatives``, which computes the same polynomials (the
tests compare them to ~1e-13): importing ``scipy.interpolate`` took 0.44–0.5 s of every
results folder written, and building its polynomials for one run's motion 40–66 ms
(here 3 ms); ``sitstand predict`` with its folder takes 2–4 s.
"""

from __future__ import annotations

from functools import cache
from math import factorial

import numpy as np


@cache
def _inverse(k: int) -> np.ndarray:
    """The inverse of the conditions' matrix: rows 0…k−1 the derivatives 0…k−1 at u = 0
    (v = −½), rows k…2k−1 those at u = 1 (v = ½); column m is vᵐ."""
    A = np.zeros((2 * k, 2 * k))
    for j in range(k):
        for m in range(j, 2 * k):
            falling = factorial(m) / factorial(m - j)
            A[j, m] = falling * (-0.5) ** (m - j)
            A[k + j, m] = falling * 0.5 ** (m - j)
    inverse = np.linalg.inv(A)
    inverse.flags.writeable = False  # shared by every call (cached)
    return inverse


def coefficients(left: np.ndarray, right: np.ndarray, h: np.ndarray | float) -> np.ndarray:
    """The polynomials' coefficients in ascending powers of v = (t − t₀) / h − ½.

    Args:
        left: (..., k) the value and its first k − 1 time derivatives at t₀.
        right: (..., k) the same at t₀ + h.
        h: (...,) or a number: each interval's length (s, > 0).

    Returns:
        (..., 2k).
    """
    left, right = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
    k = left.shape[-1]
    scale = np.asarray(h, dtype=float)[..., None] ** np.arange(k)  # d/dt = (1/h) d/du
    conditions = np.concatenate([left * scale, right * scale], axis=-1)
    return conditions @ _inverse(k).T


def evaluate(c: np.ndarray, u: np.ndarray | float, h: np.ndarray | float,
             derivative: int = 0) -> np.ndarray:
    """The ``derivative``-th time derivative of the polynomials ``c`` (..., 2k) at
    u = (t − t₀) / h (...,) (broadcast against c's leading shape), each on its interval
    of length h."""
    c = np.asarray(c, dtype=float)
    v = np.asarray(u, dtype=float) - 0.5
    degree = c.shape[-1] - 1
    out = np.zeros(np.broadcast_shapes(c.shape[:-1], v.shape))
    for m in range(degree, derivative - 1, -1):  # Horner's rule on the derivative's terms
        out = out * v + c[..., m] * (factorial(m) / factorial(m - derivative))
    return out / np.asarray(h, dtype=float) ** derivative


__all__ = ["coefficients", "evaluate"]
