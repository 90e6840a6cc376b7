"""A trajectory optimisation problem, as data (thesis eq 3.2, generalised).

    minimise    Σ_c w_c J_c[q(·), z, T]
    over        free control points C_free (n_free, n), duration T (if free),
                design variables z (co-design), epigraph variables (peak criteria)
    subject to  q(t) = B(t/T) C, C = Z C_free + W r(T)     (boundary conditions, exact)
                q_lo ≤ C ≤ q_hi                           (joint ranges, convex hull)
                lower ≤ h(signals(q, q̇, q̈, p, z, t)) ≤ upper at every sample
                T_lo ≤ T ≤ T_hi,  z_lo ≤ z ≤ z_hi,  design constraints

The :class:`Problem` fixes the *structure*; the numbers that change between solves (the
parameters ``p`` of the signals function, boundary values, a fixed duration) are
arguments of :meth:`~sitstand.optimize.nlp.CompiledProblem.solve`, so one build serves
many subjects.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.constraints import DesignConstraint, SignalConstraint, flatten
from sitstand.optimize.criteria import Criterion, criteria_from
from sitstand.trajectory.bspline import BoundaryConditions

QUADRATURES = ("trapezoid", "gauss")


@dataclass(frozen=True)
class Duration:
    """The motion's duration T, s: fixed (``lower``/``upper`` None) or free within bounds.

    Attributes:
        value: the fixed duration, or the initial guess when free, s.
        lower, upper: bounds of a free duration, s.
    """

    value: float = 2.0
    lower: float | None = None
    upper: float | None = None

    @classmethod
    def fixed(cls, value: float) -> Duration:
        return cls(value)

    @classmethod
    def free(cls, lower: float, upper: float, initial: float | None = None) -> Duration:
        return cls(0.5 * (lower + upper) if initial is None else initial, lower, upper)

    @property
    def is_free(self) -> bool:
        return self.lower is not None or self.upper is not None

    def check(self) -> None:
        """Raises InputError for a non-positive duration or one outside its bounds."""
        if not (np.isfinite(self.value) and self.value > 0):
            raise InputError(f"duration.value: must be > 0 s, got {self.value}")
        if self.is_free:
            if self.lower is None or self.upper is None:
                raise InputError("duration: a free duration needs both lower and upper bounds")
            if not (0 < self.lower <= self.upper):
                raise InputError(
                    f"duration: bounds must satisfy 0 < lower <= upper, got "
                    f"[{self.lower}, {self.upper}]"
                )
            if not (self.lower <= self.value <= self.upper):
                raise InputError(
                    f"duration.value: {self.value} s is outside the bounds "
                    f"[{self.lower}, {self.upper}] s"
                )


@dataclass(frozen=True)
class DesignVariable:
    """A number optimised together with the motion (co-design), entering input ``"z"``.

    Attributes:
        name: also the signal name under which criteria and constraints see it.
        lower, upper: bounds (finite, for the random starts).
        initial: default start (default: the midpoint).
        scale: nominal size; the NLP variable is ``value / scale`` (default: the larger
            of |lower| and |upper|), so that a stiffness in N/m and a position in m
            are equally well conditioned.
    """

    name: str
    lower: float
    upper: float
    initial: float | None = None
    scale: float | None = None

    @property
    def nominal(self) -> float:
        if self.scale is not None:
            return float(self.scale)
        size = max(abs(self.lower), abs(self.upper))
        return float(size) if size > 0 else 1.0

    @property
    def start(self) -> float:
        return 0.5 * (self.lower + self.upper) if self.initial is None else float(self.initial)

    def check(self) -> None:
        if not (np.isfinite(self.lower) and np.isfinite(self.upper) and self.lower <= self.upper):
            raise InputError(
                f"design.{self.name}: bounds must be finite with lower <= upper, got "
                f"[{self.lower}, {self.upper}]"
            )
        if self.scale is not None and not (np.isfinite(self.scale) and self.scale > 0):
            raise InputError(f"design.{self.name}: scale must be > 0, got {self.scale}")
        if not (self.lower <= self.start <= self.upper):
            raise InputError(
                f"design.{self.name}: initial {self.start} outside [{self.lower}, {self.upper}]"
            )


@dataclass(frozen=True)
class Problem:
    """Everything that defines one optimisation, with default numbers for each solve.

    Attributes:
        signals: CasADi function ``(q, qd, qdd[, p][, z][, t])`` -> named signals (see
            :mod:`sitstand.optimize.signals`).
        boundary: boundary conditions; which of them are given fixes the structure, their
            values are defaults that :meth:`solve` may replace.
        lower, upper: joint ranges (n,), rad or m, imposed on the control points (convex
            hull); default unbounded.
        segments: B-spline segments m (m + 3 control points per coordinate).
        samples: number of sample times N on [0, T] where the integrals and constraints
            are evaluated.
        duration: fixed or free duration.
        criteria: ``"dynamic_effort"``, ``{"dynamic_effort": 1, "torque_change": 1e-3}``,
            or criterion objects (:mod:`sitstand.optimize.criteria`).
        constraints: :class:`SignalConstraint` / :class:`DesignConstraint` (or lists).
        design: design variables (co-design), in the order of the input ``"z"``.
        parameters: default values of the input ``"p"`` (shape (n_p,)).
        fixed_parameters: entries of ``p`` that are structural (a boolean mask (n_p,) or
            indices): they are baked into the expression graph as the numbers in
            ``parameters`` (exact zeros then vanish from the graph: a planar chain's
            twists and off-axis inertias), and a later solve must pass the same values.
            The other entries stay NLP parameters.
        names: names of the n coordinates, for messages.
        quadrature: ``"trapezoid"`` (N uniform samples including both ends) or
            ``"gauss"`` (N / m Gauss–Legendre points on each span; N a multiple of m).
        dense_factor: the dense re-check uses ``dense_factor·(N − 1) + 1`` uniform samples.
        tolerance: largest constraint violation accepted on the dense re-check.
        constraint_stride: impose the signal constraints at every k-th sample only (and
            at the last): fewer rows make IPOPT's linear algebra cheaper (its cost grows
            with the rows); the dense re-check and its back-off still guarantee the
            constraints between the samples.
        left_out: labels of signal constraints that this problem does not impose (a
            relaxation): the per-sample model still computes their rows, so the problem
            with and without them compiles the same per-sample value, Hessian and probe
            (one C compilation serves both, :mod:`sitstand.optimize.jit`); only the
            constraint Jacobian is the imposed rows' own. They bind nothing: not in g,
            not in the dense re-check.
        report_samples: a further count of uniform samples (both ends included) that
            :meth:`~sitstand.optimize.nlp.CompiledProblem.evaluate` is asked for on every
            solution (a prediction's reported trajectory), whose evaluation is compiled
            with the samples' and the dense grid's; any other count is evaluated by
            CasADi's virtual machine (the six-bar's 201 samples: 0.63 ms against 0.16 ms
            compiled). None: no other.
    """

    signals: ca.Function
    boundary: BoundaryConditions
    lower: Any = None
    upper: Any = None
    segments: int = 8
    samples: int = 100
    duration: Duration = field(default_factory=Duration)
    criteria: Any = "dynamic_effort"
    constraints: Sequence[Any] = ()
    design: Sequence[DesignVariable] = ()
    parameters: Any = None
    fixed_parameters: Any = None
    names: Sequence[str] | None = None
    quadrature: str = "trapezoid"
    dense_factor: int = 10
    tolerance: float = 1e-6
    constraint_stride: int = 1
    left_out: Sequence[str] = ()
    report_samples: int | None = None

    @property
    def n(self) -> int:
        """Number of coordinates of the trajectory."""
        for i in range(self.signals.n_in()):
            if self.signals.name_in(i) == "q":
                return int(self.signals.size1_in(i))
        raise InputError("signals: input 'q' is missing")

    def coordinate_names(self) -> tuple[str, ...]:
        if self.names is None:
            return tuple(f"q{j}" for j in range(self.n))
        if len(self.names) != self.n:
            raise InputError(f"names: expected {self.n} coordinate names")
        return tuple(self.names)

    def criteria_list(self) -> tuple[Criterion, ...]:
        return criteria_from(self.criteria)

    def signal_constraints(self) -> tuple[SignalConstraint, ...]:
        """Every signal constraint, those left out (:attr:`left_out`) too."""
        return tuple(c for c in flatten(self.constraints) if isinstance(c, SignalConstraint))

    def design_constraints(self) -> tuple[DesignConstraint, ...]:
        return tuple(c for c in flatten(self.constraints) if isinstance(c, DesignConstraint))

    @property
    def dense_samples(self) -> int:
        """How many times the dense re-check has: ``dense_factor·(samples − 1) + 1``."""
        return self.dense_factor * (self.samples - 1) + 1

    def dense_times(self) -> np.ndarray:
        """The dense re-check's normalised times in [0, 1], :attr:`dense_samples` uniform
        ones (the audit's too: :func:`sitstand.scenarios.validity.dense_times`)."""
        return np.linspace(0.0, 1.0, self.dense_samples)

    def joint_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower (n,), upper (n,)), ±inf where not given."""
        n = self.n
        lo = np.full(n, -np.inf) if self.lower is None else np.asarray(self.lower, float)
        hi = np.full(n, np.inf) if self.upper is None else np.asarray(self.upper, float)
        if lo.shape != (n,) or hi.shape != (n,):
            raise InputError(f"limits: lower and upper need {n} values each")
        names = self.coordinate_names()
        for j in range(n):
            if np.isnan(lo[j]) or np.isnan(hi[j]) or lo[j] > hi[j]:
                raise InputError(f"limits.{names[j]}: lower {lo[j]} is not <= upper {hi[j]}")
        return lo, hi

    def check(self) -> None:
        """Structural checks that need no building (raises InputError)."""
        if not isinstance(self.samples, (int, np.integer)) or self.samples < 2:
            raise InputError(f"samples: must be an integer >= 2, got {self.samples}")
        if self.quadrature not in QUADRATURES:
            raise InputError(f"quadrature: must be one of {QUADRATURES}, got {self.quadrature!r}")
        if self.quadrature == "gauss" and self.samples % self.segments:
            raise InputError(
                f"samples: {self.samples} is not a multiple of segments {self.segments} "
                "(needed by gauss quadrature)"
            )
        if self.dense_factor < 1:
            raise InputError("dense_factor: must be >= 1")
        stride = self.constraint_stride
        if not (isinstance(stride, (int, np.integer)) and stride >= 1):
            raise InputError(f"constraint_stride: must be an integer >= 1, got {stride}")
        self.duration.check()
        labels = {c.label for c in self.signal_constraints()}
        unknown = [label for label in self.left_out if label not in labels]
        if unknown:
            raise InputError(f"left_out: no signal constraint is labelled {unknown[0]!r}")
        names = [d.name for d in self.design]
        if len(set(names)) != len(names):
            raise InputError("design: duplicate design variable names")
        for d in self.design:
            d.check()
        self.joint_limits()
        self.criteria_list()
        self.boundary.values(self.n)


def fixed_mask(problem: Problem, n_p: int) -> np.ndarray:
    """The structural entries of ``p`` as a boolean mask (n_p,)."""
    spec = problem.fixed_parameters
    mask = np.zeros(n_p, dtype=bool)
    if spec is None:
        return mask
    arr = np.asarray(spec)
    if arr.dtype == bool:
        if arr.shape != (n_p,):
            raise InputError(f"fixed_parameters: a mask needs {n_p} entries, got {arr.size}")
        mask[:] = arr
    else:
        idx = arr.astype(int).reshape(-1)
        if np.any(idx < 0) or np.any(idx >= n_p):
            raise InputError(f"fixed_parameters: indices must lie in [0, {n_p})")
        mask[idx] = True
    if mask.any() and problem.parameters is None:
        raise InputError("fixed_parameters: needs the problem's parameters (their values)")
    return mask


def constraint_samples(problem: Problem, count: int) -> np.ndarray:
    """Indices of the samples where signal constraints are imposed (every k-th, and the last)."""
    chosen = np.arange(0, count, problem.constraint_stride)
    if chosen[-1] != count - 1:
        chosen = np.append(chosen, count - 1)
    return chosen


def sample_points(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """Normalised sample times s (N,) in [0, 1] and quadrature weights (N,) summing to 1."""
    N, m = problem.samples, problem.segments
    if problem.quadrature == "trapezoid":
        s = np.linspace(0.0, 1.0, N)
        w = np.full(N, 1.0 / (N - 1))
        w[[0, -1]] *= 0.5
        return s, w
    k = N // m
    x, wx = np.polynomial.legendre.leggauss(k)
    s = ((np.arange(m)[:, None] + 0.5 * (x[None, :] + 1)) / m).ravel()
    w = np.tile(wx / (2 * m), m)
    return s, w
