"""The dense linear algebra of the fast solvers (:mod:`~sitstand.optimize.interior`,
:mod:`~sitstand.optimize.sqp`), on NumPy alone, and their BLAS on one thread.

Not SciPy's ``scipy.linalg``: importing it took 0.25–0.28 s of every process that
solves with these methods (a command, each worker of a sweep or of the designer), most
of it SciPy's array-API layer importing ``numpy.testing``, ``numpy.f2py`` and
``numpy.ma``; the matrices here are 45–60 square, where LAPACK's routines cost tens of
microseconds whichever wrapper calls them.

One BLAS thread (:func:`one_blas_thread`): OpenBLAS's two threads took 14–27 ms for the
interior point's (1800 × 48)ᵀ(1800 × 48) product with the other core busy (a
multistart's other worker), one thread 0.33–0.8 ms; NumPy's ``eigh`` of a 48 × 48
matrix took 24–28 ms on OpenBLAS's two threads with both cores busy (December 24; on
December 25, 0.17 ms on two threads and 0.19 ms on one, the other core busy).
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import numpy as np

_BLAS: Any = None  # threadpoolctl's controller, made on first use (it scans the libraries)


def one_blas_thread() -> AbstractContextManager[Any]:
    """A context in which BLAS and LAPACK run on one thread."""
    global _BLAS
    if _BLAS is None:
        from threadpoolctl import ThreadpoolController

        _BLAS = ThreadpoolController()
    return _BLAS.limit(limits=1, user_api="blas")


def cholesky_solve(L: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """(L Lᵀ)⁻¹ rhs for the lower factor L of ``numpy.linalg.cholesky`` (which raises
    ``LinAlgError`` where its matrix is not positive definite); rhs (n,) or (n, k)."""
    # NumPy has no triangular solver; LU on these 45-60 square triangles costs
    # microseconds, and the factor (not M) keeps the solve as accurate as Cholesky's.
    return np.linalg.solve(L.T, np.linalg.solve(L, rhs))


__all__ = ["cholesky_solve", "one_blas_thread"]
