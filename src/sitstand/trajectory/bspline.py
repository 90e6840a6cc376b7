"""Clamped cubic B-splines on [0, T] with exact derivatives (thesis eqs 2.37, 3.3–3.5).

A joint trajectory is ``q(t) = Σ_k B_k(t/T) c_k`` with ``m`` uniform segments and
``m + 3`` control points per joint; the knot vector on the normalised time ``s = t/T``
is clamped (the end knots repeated four times), so the curve starts at the first control
point and ends at the last.

Time and duration, in the manner of Drake's ``KinematicTrajectoryOptimization``: the
basis is evaluated once on ``s ∈ [0, 1]``; derivatives with respect to time follow as
``q̇ = B'(s) C / T``, ``q̈ = B''(s) C / T²``, ``q⃛ = B'''(s) C / T³``, so every basis
matrix is exact for a numeric ``T`` and also for a CasADi symbol ``T`` (free duration).

Boundary conditions (position, velocity, optionally acceleration at either end) are
linear in the control points: the spline at ``s = 0`` involves only ``c_0 … c_k`` for the
k-th derivative, and at ``s = 1`` only the last ``k + 1`` points. They are imposed by
*elimination*: the "dependent" control points (``c_0, c_1, c_2`` at the start and
``c_{m+2}, c_{m+1}, c_m`` at the end, one per condition) are solved for, so that

    C = Z · C_free + W · r(T),    r = (q_0, q̇_0 T, q̈_0 T², …)   (per joint column)

holds exactly and the conditions are satisfied to rounding, whatever the optimiser does.

Joint limits through the convex hull: a B-spline lies in the convex hull of its control
points, so ``q_lo ≤ c_k ≤ q_hi`` for every k bounds the whole curve (sufficient, slightly
conservative).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from sitstand.errors import InputError

DEGREE = 3


def clamped_uniform_knots(segments: int) -> np.ndarray:
    """Knot vector on [0, 1] of a clamped cubic B-spline with ``segments`` equal spans.

    Returns:
        shape (segments + 7,): four zeros, the interior knots ``1/m … (m-1)/m``, four ones.
    """
    interior = np.arange(1, segments) / segments
    return np.concatenate([np.zeros(DEGREE + 1), interior, np.ones(DEGREE + 1)])


def basis_functions(knots: np.ndarray, s: np.ndarray, derivatives: int = 3) -> np.ndarray:
    """All B-spline basis functions and their derivatives at parameters ``s``.

    The NURBS Book's algorithm A2.3 (Piegl & Tiller), exact in floating point; on the
    interior knots the right-hand limit is taken, at ``s = 1`` the left-hand one.

    Args:
        knots: clamped knot vector of a cubic spline, shape (n_control + 4,).
        s: parameters in [knots[0], knots[-1]], shape (N,).
        derivatives: highest derivative order wanted (≤ 3 for cubics; higher are 0).

    Returns:
        shape (derivatives + 1, N, n_control): ``out[k, i, j] = d^k B_j / ds^k (s_i)``.
    """
    p = DEGREE
    knots = np.asarray(knots, dtype=float)
    s = np.atleast_1d(np.asarray(s, dtype=float))
    n_control = len(knots) - p - 1
    spans = _find_spans(knots, n_control, s)
    ders = _ders_basis(knots, spans, s, derivatives)  # (nd + 1, p + 1, N)
    out = np.zeros((derivatives + 1, len(s), n_control))
    rows = np.arange(len(s))
    for r in range(p + 1):
        out[:, rows, spans - p + r] = ders[:, r, :]
    return out


def _find_spans(knots: np.ndarray, n_control: int, u: np.ndarray) -> np.ndarray:
    """The knot span of each parameter, (N,) int."""
    spans = np.searchsorted(knots, u, side="right") - 1
    spans = np.where(u <= knots[DEGREE], DEGREE, spans)
    return np.where(u >= knots[n_control], n_control - 1, spans)  # s = 1: the last span


def _ders_basis(knots: np.ndarray, span: np.ndarray, u: np.ndarray, nd: int) -> np.ndarray:
    """Piegl & Tiller A2.3 for every parameter at once: the p + 1 non-zero basis functions
    and their derivatives up to nd, (nd + 1, p + 1, N).

    The algorithm's branches depend on the indices alone, so each line below is the
    book's scalar operation done elementwise over the N parameters, in the same order:
    the same numbers as the scalar loop it replaced (compared bit for bit on 20 grids of
    1 to 40 spans, knots and ends included), and each time's independent of the others
    (tested); 0.8 ms instead of 39 ms for the audit's 1 991 times."""
    p = DEGREE
    N = len(u)
    ndu = np.zeros((p + 1, p + 1, N))
    left = np.zeros((p + 1, N))
    right = np.zeros((p + 1, N))
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = np.zeros(N)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]  # lower triangle: knot differences
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((nd + 1, p + 1, N))
    ders[0] = ndu[:, p]
    a = np.zeros((2, p + 1, N))
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, min(nd, p) + 1):
            d = np.zeros(N)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            ders[k, r] = d
            s1, s2 = s2, s1
    factor = float(p)
    for k in range(1, min(nd, p) + 1):
        ders[k] *= factor
        factor *= p - k
    return ders


@lru_cache(maxsize=64)
def _greville(segments: int) -> np.ndarray:
    t = clamped_uniform_knots(segments)
    return np.array([t[j + 1 : j + 1 + DEGREE].mean() for j in range(segments + DEGREE)])


@dataclass(frozen=True)
class ClampedCubicBSpline:
    """The basis of a clamped cubic B-spline with ``segments`` uniform spans on s ∈ [0, 1].

    Attributes:
        segments: m ≥ 1.
    """

    segments: int

    def __post_init__(self) -> None:
        if not (isinstance(self.segments, (int, np.integer)) and self.segments >= 1):
            raise InputError(f"trajectory.segments: must be an integer >= 1, got {self.segments}")

    @property
    def num_control_points(self) -> int:
        """m + 3."""
        return self.segments + DEGREE

    @property
    def knots(self) -> np.ndarray:
        """Normalised knot vector, shape (m + 7,)."""
        return clamped_uniform_knots(self.segments)

    def basis(self, s: Any, derivative: int = 0) -> np.ndarray:
        """``d^k B / ds^k`` at normalised times ``s`` (N,), shape (N, m + 3)."""
        return basis_functions(self.knots, np.asarray(s, dtype=float), derivative)[derivative]

    def basis_all(self, s: Any) -> np.ndarray:
        """Basis and its first three s-derivatives, shape (4, N, m + 3)."""
        return basis_functions(self.knots, np.asarray(s, dtype=float), 3)

    def time_basis(self, s: Any, duration: Any) -> tuple[Any, Any, Any, Any]:
        """Basis matrices in time for a duration ``T`` (float or CasADi symbol).

        Returns:
            ``(B, Ḃ, B̈, B⃛)``, each (N, m + 3), such that ``q = B C``, ``q̇ = Ḃ C``, … at
            the times ``t = s T`` (``Ḃ = B'/T``, ``B̈ = B''/T²``, ``B⃛ = B'''/T³``).
        """
        b = self.basis_all(s)
        T = duration
        return b[0], b[1] / T, b[2] / T**2, b[3] / T**3

    def greville(self) -> np.ndarray:
        """Greville abscissae (m + 3,): the control points' natural parameter positions.

        Control points at ``f(greville)`` reproduce any linear ``f`` exactly.
        """
        return _greville(self.segments).copy()

    def jerk_per_segment(self) -> np.ndarray:
        """``d³B/ds³`` on each span (constant there), shape (m, m + 3)."""
        mids = (np.arange(self.segments) + 0.5) / self.segments
        return self.basis(mids, 3)


@dataclass(frozen=True)
class BoundaryConditions:
    """Values at both ends, for all n joints; ``None`` leaves that quantity free.

    Attributes:
        q_start, q_end: positions, shape (n,), rad or m.
        qd_start, qd_end: rates, shape (n,), rad/s or m/s (default: zero).
        qdd_start, qdd_end: accelerations, shape (n,), rad/s² (default: free).
    """

    q_start: Any
    q_end: Any
    qd_start: Any = "zero"
    qd_end: Any = "zero"
    qdd_start: Any = None
    qdd_end: Any = None

    def values(self, n: int) -> dict[tuple[str, int], np.ndarray]:
        """The given conditions keyed by (end, order): end in ``{"start", "end"}``."""
        raw = {
            ("start", 0): self.q_start,
            ("start", 1): self.qd_start,
            ("start", 2): self.qdd_start,
            ("end", 0): self.q_end,
            ("end", 1): self.qd_end,
            ("end", 2): self.qdd_end,
        }
        names = {0: "q", 1: "qd", 2: "qdd"}
        out: dict[tuple[str, int], np.ndarray] = {}
        for key, value in raw.items():
            if value is None:
                continue
            if isinstance(value, str) and value == "zero":
                value = np.zeros(n)
            arr = np.asarray(value, dtype=float).reshape(-1)
            field_name = f"boundary.{names[key[1]]}_{key[0]}"
            if arr.shape != (n,):
                raise InputError(f"{field_name}: expected {n} values, got {arr.size}")
            if not np.all(np.isfinite(arr)):
                raise InputError(f"{field_name}: values must be finite")
            out[key] = arr
        return out


@dataclass(frozen=True)
class SplineParametrisation:
    """n joint trajectories as clamped cubic B-splines, boundary conditions eliminated.

    The structure (which conditions exist) is fixed here; their values, the duration and
    the free control points are numbers (or symbols) supplied per evaluation.

    Attributes:
        spline: the basis.
        n: number of trajectories (joints / independent coordinates).
        conditions: the (end, order) pairs that are imposed, e.g.
            ``(("start", 0), ("start", 1), ("end", 0), ("end", 1))``.
    """

    spline: ClampedCubicBSpline
    n: int
    conditions: tuple[tuple[str, int], ...]
    _Z: np.ndarray = field(init=False, repr=False)
    _W: np.ndarray = field(init=False, repr=False)
    _free: np.ndarray = field(init=False, repr=False)
    _dependent: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        nc = self.spline.num_control_points
        for end, order in self.conditions:
            if end not in ("start", "end") or order not in (0, 1, 2):
                raise InputError(f"boundary: unknown condition {(end, order)!r}")
        dep = [k if end == "start" else nc - 1 - k for end, k in self.conditions]
        if len(set(dep)) != len(dep):
            raise InputError(
                f"trajectory.segments: {self.spline.segments} segments are too few for "
                f"{len(self.conditions)} boundary conditions (need m >= 3 with accelerations)"
            )
        ends = self.spline.basis_all(np.array([0.0, 1.0]))
        A = np.array([ends[k, 0 if end == "start" else 1] for end, k in self.conditions])
        A = A.reshape(len(self.conditions), nc)
        free = np.array([j for j in range(nc) if j not in dep], dtype=int)
        dep_arr = np.array(dep, dtype=int)
        A_D = A[:, dep_arr] if len(dep) else np.zeros((0, 0))
        A_F = A[:, free]
        Z = np.zeros((nc, len(free)))
        W = np.zeros((nc, len(dep)))
        Z[free, np.arange(len(free))] = 1.0
        if len(dep):
            A_D_inv = np.linalg.inv(A_D)
            Z[dep_arr, :] = -A_D_inv @ A_F
            W[dep_arr, :] = A_D_inv
        object.__setattr__(self, "_Z", Z)
        object.__setattr__(self, "_W", W)
        object.__setattr__(self, "_free", free)
        object.__setattr__(self, "_dependent", dep_arr)

    @classmethod
    def create(
        cls, n: int, segments: int, boundary: BoundaryConditions
    ) -> SplineParametrisation:
        """The parametrisation whose eliminated conditions are those given in ``boundary``."""
        keys = tuple(boundary.values(n).keys())
        return cls(ClampedCubicBSpline(segments), n, keys)

    # --- accessors in the manner of Drake's KinematicTrajectoryOptimization -------------

    def basis(self) -> ClampedCubicBSpline:
        """The B-spline basis (on the normalised time s = t / T)."""
        return self.spline

    def num_positions(self) -> int:
        return self.n

    def num_control_points(self) -> int:
        return self.spline.num_control_points

    def num_free_control_points(self) -> int:
        """Free control points per joint (the design variables per joint)."""
        return len(self._free)

    def free_indices(self) -> np.ndarray:
        return self._free.copy()

    def dependent_indices(self) -> np.ndarray:
        """Indices of eliminated control points, in the order of ``conditions``."""
        return self._dependent.copy()

    def elimination(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Z, W)`` of ``C = Z C_free + W r`` (shapes (m+3, n_free), (m+3, n_cond))."""
        return self._Z.copy(), self._W.copy()

    def condition_rhs(self, values: dict[tuple[str, int], Any], duration: Any) -> Any:
        """``r`` (n_cond, n): condition values times ``T**order`` (numbers or symbols).

        Args:
            values: (end, order) -> (n,) values (numbers), or a (n_cond, n) matrix
                (numbers or symbols) in the order of ``conditions``.
            duration: T (float or CasADi symbol).
        """
        if isinstance(values, dict):
            missing = [key for key in self.conditions if key not in values]
            if missing:
                raise InputError(f"boundary: condition {missing[0]} is not given")
            rows = np.array([values[key] for key in self.conditions]).reshape(-1, self.n)
            powers = np.array([float(duration) ** k for _, k in self.conditions])
            return rows * powers[:, None]
        scale = [duration**k for _, k in self.conditions]
        import casadi as ca

        return ca.vertcat(*[scale[i] * values[i, :] for i in range(len(self.conditions))])

    def control_points(self, free: Any, rhs: Any) -> Any:
        """All control points (m + 3, n) from the free ones (n_free, n) and ``rhs``."""
        if len(self.conditions) == 0:
            return self._Z @ free
        return self._Z @ free + self._W @ rhs

    def free_from_control_points(self, control_points: np.ndarray) -> np.ndarray:
        """The free rows (n_free, n) of a full control point matrix."""
        return np.asarray(control_points, dtype=float)[self._free, :]

    def initial_guess(
        self, values: dict[tuple[str, int], Any], duration: float, lower: Any = None,
        upper: Any = None
    ) -> np.ndarray:
        """Free control points (n_free, n) of the straight line between the end positions.

        Without both end positions the guess is constant at the one given (or zero);
        the guess is clipped to the limits when they are given.
        """
        g = self.spline.greville()
        start = values.get(("start", 0))
        end = values.get(("end", 0))
        if start is None and end is None:
            start = end = np.zeros(self.n)
        start = end if start is None else start
        end = start if end is None else end
        assert start is not None and end is not None
        line = start[None, :] + g[:, None] * (end - start)[None, :]
        free = line[self._free, :]
        if lower is not None and upper is not None:
            free = np.clip(free, lower, upper)
        return free

    def trajectory(self, control_points: np.ndarray, duration: float) -> BSplineTrajectory:
        """The numeric trajectory for given full control points and duration."""
        return BSplineTrajectory(self.spline, np.asarray(control_points, dtype=float), duration)


@dataclass(frozen=True)
class BSplineTrajectory:
    """A numeric trajectory: control points (m + 3, n) and a duration T (s).

    ``value(t)``, ``derivative(t, k)`` accept times in [0, T] (shape (N,)) and return
    (N, n) arrays; ``start_time``/``end_time`` mirror Drake's trajectory interface.
    """

    spline: ClampedCubicBSpline
    control_points: np.ndarray
    duration: float

    @property
    def start_time(self) -> float:
        return 0.0

    @property
    def end_time(self) -> float:
        return float(self.duration)

    def rows(self) -> int:
        """Number of trajectories n."""
        return int(self.control_points.shape[1])

    def derivative(self, t: Any, order: int) -> np.ndarray:
        """d^order q / dt^order at times ``t`` (N,), shape (N, n)."""
        s = np.clip(np.atleast_1d(np.asarray(t, dtype=float)) / self.duration, 0.0, 1.0)
        B = self.spline.basis(s, order)
        return (B @ self.control_points) / self.duration**order

    def value(self, t: Any) -> np.ndarray:
        """q(t), shape (N, n)."""
        return self.derivative(t, 0)


@lru_cache(maxsize=64)
def _parametrisation(n: int, segments: int,
                     conditions: tuple[tuple[str, int], ...]) -> SplineParametrisation:
    """One parametrisation per structure, for :func:`hull_advice`, which only reads it:
    it runs on every scenario parsed (a designer request, each case of a sweep), and
    making the parametrisation was 0.3–0.4 ms of it."""
    return SplineParametrisation(ClampedCubicBSpline(segments), n, conditions)


def hull_advice(
    boundary: BoundaryConditions,
    segments: int,
    lower: Any,
    upper: Any,
    durations: Any,
    names: Any,
) -> str | None:
    """Why boundary rates push an eliminated control point out of its range, and the fix.

    The control points next to each end sit at ``q_0 ± q̇_0 T / (3 m) …`` (one per rate
    condition): a longer duration T, or fewer segments m, moves them further from the
    end. With only positions and rates given this is affine in T, so every T up to a
    largest one keeps them inside (the positions themselves being inside).

    Args:
        durations: ``[T]`` for a fixed duration, ``[T_lo, T_hi]`` for a free one (refused
            only when both ends are outside).

    Returns:
        None when the points lie inside, else one line naming the joint and giving the
        largest duration that keeps them inside.
    """
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    n = lo.size
    spline = _parametrisation(n, segments, tuple(boundary.values(n)))
    dep = spline.dependent_indices()
    Z, W = spline.elimination()
    if not len(dep) or np.any(Z[dep] != 0):
        return None
    values = boundary.values(n)

    def points(T: float) -> np.ndarray:
        return np.asarray(W @ spline.condition_rhs(values, T))[dep]

    def outside(T: float) -> np.ndarray:
        C = points(T)
        return (C < lo - 1e-12) | (C > hi + 1e-12)

    Ts = [float(T) for T in durations]
    bad = np.logical_and.reduce([outside(T) for T in Ts])
    if not np.any(bad):
        return None
    k, j = np.argwhere(bad)[0]
    end = spline.conditions[k][0]
    where = f"the {names[j]}'s {end} rate"
    span = f"T = {Ts[0]:g} s" if len(Ts) == 1 else f"T within [{Ts[0]:g}, {Ts[-1]:g}] s"
    fixes = "use more segments, widen the joint range or reduce the rate"
    if max(order for _, order in spline.conditions) > 1:
        return f"with {span}, {where} carries the spline outside the joint range; " + fixes
    a = points(0.0)
    b = points(1.0) - a
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(b > 0, (hi - a) / b, np.where(b < 0, (lo - a) / b, np.inf))
    t_max = float(np.min(limit[limit >= 0])) if np.any(limit >= 0) else 0.0
    return (
        f"with {span}, {where} carries the spline outside the joint range (the convex hull "
        f"of its control points); shorten T to at most {t_max:.3g} s, or {fixes}"
    )
