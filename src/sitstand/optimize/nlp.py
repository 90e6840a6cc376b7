"""Build a :class:`~sitstand.optimize.problem.Problem` once into an IPOPT solver.

Formulation (why it is fast):

* the design vector is small: the *free* control points only (the boundary conditions
  are eliminated, :mod:`sitstand.trajectory.bspline`), plus T, design and epigraph
  variables;
* the sampled trajectory is linear in the control points, ``Q = B C`` with constant
  basis matrices, ``Q̇ = B' C / T``, …;
* the per-sample model (signals, integrands, constraint rows) is one SX function,
  repeated over the samples by ``Function.map``; the whole NLP is expanded to SX (one
  flat expression graph, evaluated by CasADi's virtual machine, or compiled by JIT);
* exact Hessian of the Lagrangian by CasADi's algorithmic differentiation;
* every number that may change between solves is an NLP parameter or a bound: the
  signals' parameters ``p``, the boundary values, a fixed duration; joint limits and
  constraint bounds are IPOPT's ``lbx/ubx/lbg/ubg``.

NLP vector layouts (:class:`XLayout`, :class:`PLayout`, :class:`GLayout`):

* ``x = [vec(C_free) (n_free·n, column j = coordinate j), T (if free), z (n_z),
  epigraph (n_epigraph)]``
* ``P = [p (n_p), vec(R) (n_cond·n, R[c, j] = condition c of coordinate j), T (if fixed)]``
* ``g = [eliminated control points (if they depend on x), per-sample rows (r·N_c, sample
  after sample), peak rows (e·N), design rows]``

:func:`build` takes the steps in that order: the per-sample model
(:func:`_sample_model`), the control points as functions of x and P
(:func:`_control_points`), the constraint rows (:func:`_constraint_rows`), the
derivatives (:func:`_derivatives`) and the IPOPT solver.
"""

from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.abandon import AbandonWatch
from sitstand.optimize.criteria import Criterion
from sitstand.optimize.jit import MappedFunction, compile_tracked, map_function
from sitstand.optimize.problem import Problem, constraint_samples, fixed_mask, sample_points
from sitstand.optimize.signals import SampleSignals, check_signals_function
from sitstand.optimize.structured import (
    SampleFunctions,
    assembly,
    local_sample_functions,
    structured_functions,
)
from sitstand.optimize.structured import mapped as map_samples
from sitstand.trajectory.bspline import BoundaryConditions, SplineParametrisation

JIT_OPTIONS: dict[str, Any] = {
    "jit": True,
    "compiler": "shell",
    "jit_options": {"flags": ["-O1"], "verbose": False},
}

INTERPRET_JACOBIAN_BYTES = 250_000
"""Without the quick compiler (:data:`sitstand.optimize.jit.QUICK_COMPILER`, which
compiles any of these in milliseconds), a first build (its optimised library not yet
cached) runs the mapped per-sample Jacobian interpreted when its C source is larger than
this (:mod:`sitstand.optimize.jit`).
It is called once an iteration: the six-bar's full problem's (286 kB) took 1.34 s to
compile at ``-Og`` and costs 3.6 ms interpreted against 0.6 ms compiled, so compiling
pays after ~450 iterations; the five-link models' (410 kB) 0.54 s at ``-O0`` against
6.2 / 0.7 ms, after ~100, and their solves take 16–17."""
INTERPRET_HESSIAN_BYTES = 1_500_000
"""The same for the span Hessian, called once per spline span an iteration (16 calls):
the five-link models' (2 MB) took 2.7 s at ``-O0`` and cost 75 ms an iteration
interpreted (compiling pays after ~45 iterations; their solves take 16–17); the
six-bar's (1.1–1.2 MB; ~110 iterations a prediction) stays compiled: interpreted, its
prediction took 7.3 s against 3.7 s at ``-O0``."""

DEFAULT_IPOPT: dict[str, Any] = {
    "print_level": 0,
    "sb": "yes",
    "tol": 1e-8,
    "max_iter": 500,
    # Measured on the unaided problem and its constrained, free-duration, co-design and
    # peak variants from 7 starts each: fewer iterations than the monotone default in
    # nearly all (constrained: median 63 against 161), same optima.
    "mu_strategy": "adaptive",
}


class RowKind(enum.IntEnum):
    """What a row of g constrains (the values of :attr:`RowInfo.kind`)."""

    CONTROL_POINT = 0  # an eliminated control point, kept in its joint range
    SIGNAL = 1  # a signal constraint at one sample
    PEAK = 2  # a peak criterion's epigraph row at one sample: value − bound ≤ 0
    DESIGN = 3  # a design constraint (not per sample)


@dataclass(frozen=True)
class RowInfo:
    """What each entry of g is: a label index, its sample (−1: not per sample), its kind.

    Attributes:
        label: (n_g,) index into ``labels`` of each row.
        sample: (n_g,) sample index of each row, −1 for rows not per sample.
        kind: (n_g,) :class:`RowKind` of each row, as integers.
        labels: the row labels.
    """

    label: np.ndarray
    sample: np.ndarray
    kind: np.ndarray
    labels: tuple[str, ...]


@dataclass(frozen=True)
class XLayout:
    """Where each block of the NLP variables sits in x.

    ``x = [vec(C_free) (n_free·n, column j = coordinate j), T (if free), z (n_z),
    epigraph (n_epigraph)]``; ``y = [z, epigraph]`` is what the per-sample model sees.

    Attributes:
        n: coordinates.
        n_free: free control points per coordinate.
        free_T: True if the duration T (s) is a variable.
        n_z: design variables (each divided by its nominal size).
        n_epigraph: epigraph variables, one per peak criterion.
    """

    n: int
    n_free: int
    free_T: bool
    n_z: int
    n_epigraph: int

    @property
    def ctrl(self) -> slice:
        return slice(0, self.n_free * self.n)

    @property
    def T(self) -> slice:
        return slice(self.ctrl.stop, self.ctrl.stop + int(self.free_T))

    @property
    def z(self) -> slice:
        return slice(self.T.stop, self.T.stop + self.n_z)

    @property
    def epigraph(self) -> slice:
        return slice(self.z.stop, self.z.stop + self.n_epigraph)

    @property
    def y(self) -> slice:
        return slice(self.z.start, self.epigraph.stop)

    @property
    def size(self) -> int:
        return self.epigraph.stop


@dataclass(frozen=True)
class PLayout:
    """Where each block of the NLP parameters sits in P.

    ``P = [p (n_p), vec(R) (n_cond·n, R[c, j] = condition c of coordinate j), T (if
    fixed)]``.

    Attributes:
        n: coordinates.
        n_p: values of the signals' input ``p``.
        n_cond: boundary conditions per coordinate.
        free_T: True if the duration is a variable (then not in P).
    """

    n: int
    n_p: int
    n_cond: int
    free_T: bool

    @property
    def p(self) -> slice:
        return slice(0, self.n_p)

    @property
    def bc(self) -> slice:
        return slice(self.n_p, self.n_p + self.n_cond * self.n)

    @property
    def T(self) -> slice:
        return slice(self.bc.stop, self.bc.stop + int(not self.free_T))

    @property
    def size(self) -> int:
        return self.T.stop


@dataclass(frozen=True)
class GLayout:
    """Where each block of the NLP constraints sits in g.

    ``g = [eliminated control points (n_head), per-sample rows (r·n_constrained, sample
    after sample), peak rows (e·n_samples, sample after sample), design rows
    (n_design)]``.

    Attributes:
        n_head: eliminated control point rows (0 unless they depend on x).
        r: signal-constraint rows per constrained sample.
        n_constrained: constrained samples.
        e: peak (epigraph) rows per sample.
        n_samples: samples.
        n_design: design-constraint rows.
    """

    n_head: int
    r: int
    n_constrained: int
    e: int
    n_samples: int
    n_design: int

    @property
    def head(self) -> slice:
        return slice(0, self.n_head)

    @property
    def signal(self) -> slice:
        return slice(self.n_head, self.n_head + self.r * self.n_constrained)

    @property
    def peak(self) -> slice:
        return slice(self.signal.stop, self.signal.stop + self.e * self.n_samples)

    @property
    def design(self) -> slice:
        return slice(self.peak.stop, self.peak.stop + self.n_design)

    @property
    def size(self) -> int:
        return self.design.stop


@dataclass
class CompiledProblem:
    """A problem built into an IPOPT solver; :meth:`solve` as often as wanted.

    Attributes:
        problem: the problem it was built from.
        spline: the trajectory parametrisation.
        x_layout: where the variables sit in x.
        p_layout: where the parameters sit in P.
        g_layout: where the constraints sit in g.
        rows: what each row of g is.
        build_time_s: wall time of :func:`build`, s.
    """

    problem: Problem
    spline: SplineParametrisation
    solver: Any
    nlp_function: ca.Function
    probe: ca.Function
    s: np.ndarray
    w: np.ndarray
    x_layout: XLayout
    p_layout: PLayout
    g_layout: GLayout
    rows: RowInfo
    lbg: np.ndarray
    ubg: np.ndarray
    signal_layout: tuple[tuple[str, int], ...]
    integrand_names: tuple[str, ...]
    peak_rows: tuple[int, ...]
    peak_weights: np.ndarray
    criteria: tuple[Criterion, ...]
    build_time_s: float
    ipopt_options: dict[str, Any]
    expand: bool
    jit: bool
    fixed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    mode: str = "structured"
    design_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    derivative_options: dict[str, Any] = field(default_factory=dict, repr=False)
    baked: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _probes: dict[int, ca.Function] = field(default_factory=dict, repr=False)
    awaited_libraries: tuple[Path, ...] = ()
    """Optimised C libraries the build did not find (:func:`~sitstand.optimize.jit.
    compile_tracked`): see :meth:`upgradable`."""
    imposed: np.ndarray | None = None
    """(r,) the rows of the per-sample model's G that g imposes (None: all); the others
    belong to constraints left out (``Problem.left_out``)."""
    kernels: Kernels | None = field(default=None, repr=False)
    """The per-sample functions this build compiled (a structured build with ``jit``),
    for a twin's build to reuse (:func:`build`'s ``twin``)."""
    _bases: dict[Any, np.ndarray] = field(default_factory=dict, repr=False)
    _warm_solver: Any = field(default=None, repr=False)
    _evaluators: Any = field(default=None, repr=False)
    _default_arguments: dict[str, Any] | None = field(default=None, repr=False)
    _watched: tuple[Any, AbandonWatch] | None = field(default=None, repr=False)
    _dense: tuple[tuple[bytes, bytes], dict[str, Any]] | None = field(default=None, repr=False)
    _buffers: dict[int, tuple[Any, Any, Any]] = field(default_factory=dict, repr=False)

    def upgradable(self) -> bool:
        """True once every optimised library this build waited for exists: a new
        :func:`build` is then faster (a build with an empty cache ran some functions at
        ``-O0`` or interpreted), with the same numbers bit for bit."""
        return bool(self.awaited_libraries) and all(
            path.exists() for path in self.awaited_libraries)

    # --- sizes ---------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.spline.n

    @property
    def n_free(self) -> int:
        return self.x_layout.n_free

    @property
    def nx(self) -> int:
        return self.x_layout.size

    @property
    def n_p(self) -> int:
        return self.p_layout.n_p

    @property
    def n_cond(self) -> int:
        return self.p_layout.n_cond

    @property
    def free_T(self) -> bool:
        return self.x_layout.free_T

    @property
    def n_z(self) -> int:
        return self.x_layout.n_z

    @property
    def n_epigraph(self) -> int:
        return self.x_layout.n_epigraph

    @property
    def dep_in_g(self) -> bool:
        """True if the eliminated control points are rows of g (they depend on x)."""
        return self.g_layout.n_head > 0

    @property
    def n_per_sample(self) -> int:
        """Signal-constraint rows per constrained sample (r)."""
        return self.g_layout.r

    # --- numbers for one solve --------------------------------------------------------
    def parameter_values(self, parameters: Any = None) -> np.ndarray:
        p = self.problem.parameters if parameters is None else parameters
        if self.n_p == 0:
            return np.zeros(0)
        if p is None:
            raise InputError("parameters: the signals function takes 'p' but none were given")
        arr = np.asarray(p, dtype=float).reshape(-1)
        if arr.shape != (self.n_p,):
            raise InputError(f"parameters: expected {self.n_p} values, got {arr.size}")
        if not np.all(np.isfinite(arr)):
            raise InputError("parameters: values must be finite")
        if self.fixed.any():
            differ = self.fixed & (arr != self.baked)
            if differ.any():
                k = int(np.argmax(differ))
                raise InputError(
                    f"parameters[{k}]: {arr[k]:.6g} differs from the structural value "
                    f"{self.baked[k]:.6g} baked in at build; rebuild to change it"
                )
        return arr

    def boundary_values(self, boundary: BoundaryConditions | None) -> dict[Any, np.ndarray]:
        bc = self.problem.boundary if boundary is None else boundary
        values = bc.values(self.n)
        if tuple(values.keys()) != self.spline.conditions:
            raise InputError(
                "boundary: the given conditions differ from those the problem was built with "
                f"({self.spline.conditions}); rebuild for a new structure"
            )
        return values

    def arguments(
        self,
        parameters: Any = None,
        boundary: BoundaryConditions | None = None,
        duration: Any = None,
    ) -> dict[str, Any]:
        """NLP parameter vector and bounds for one solve; checks what can be seen in advance.

        Args:
            parameters: values of the signals' input ``p`` (default: the problem's).
            boundary: boundary values of the same structure (default: the problem's).
            duration: a fixed duration T in s (fixed-duration problems), or a
                :class:`~sitstand.optimize.problem.Duration` with new bounds (free ones).

        Returns:
            dict with ``p``, ``lbx``, ``ubx``, ``lbg``, ``ubg``, ``T0`` (initial/fixed T),
            ``bc`` (the boundary values).

        Raises:
            InputError: boundary positions (or eliminated control points) outside the
                joint ranges, a duration outside its bounds, bad parameter sizes.
        """
        from sitstand.optimize.problem import Duration

        default = parameters is None and boundary is None and duration is None
        if default and self._default_arguments is not None:
            cached = self._default_arguments
            return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in cached.items()}
        pr = self.problem
        names = pr.coordinate_names()
        dur = pr.duration
        if duration is not None:
            if isinstance(duration, Duration):
                if duration.is_free != self.free_T:
                    raise InputError("duration: fixed/free differs from the built problem")
                dur = duration
            else:
                if self.free_T:
                    raise InputError("duration: give a Duration with bounds for a free duration")
                dur = Duration(float(duration))
        dur.check()
        p = self.parameter_values(parameters)
        values = self.boundary_values(boundary)
        lo, hi = pr.joint_limits()
        for (end, order), v in values.items():
            if order:
                continue
            for j in range(self.n):
                if not (lo[j] <= v[j] <= hi[j]):
                    raise InputError(
                        f"boundary.q_{end}: {names[j]} = {v[j]:.6g} is outside its range "
                        f"[{lo[j]:.6g}, {hi[j]:.6g}]"
                    )
        # Eliminated control points must also lie in the range (convex hull).
        dep = self.spline.dependent_indices()
        Z, W = self.spline.elimination()
        if len(dep) and not np.any(Z[dep] != 0):
            T_checks = [dur.value] if not self.free_T else [dur.lower, dur.upper]
            outside = []
            for T in T_checks:
                C = W @ self.spline.condition_rhs(values, T)
                Cd = C[dep]
                outside.append((Cd < lo - 1e-12) | (Cd > hi + 1e-12))
            bad = np.logical_and.reduce(outside) if self.free_T else outside[0]
            if np.any(bad):
                from sitstand.trajectory.bspline import BoundaryConditions, hull_advice

                given = BoundaryConditions(
                    *(values.get((end, order)) for order in (0,) for end in ("start", "end")),
                    *(values.get((end, order)) for order in (1, 2) for end in ("start", "end")),
                )
                advice = hull_advice(
                    given, pr.segments, lo, hi, T_checks, names
                ) or "the boundary rates put the spline outside the joint range"
                raise InputError(f"boundary: {advice}")
        bc_vec = np.array([values[key] for key in self.spline.conditions]).reshape(-1, self.n)
        P = np.concatenate([p, bc_vec.T.reshape(-1), [dur.value] if not self.free_T else []])
        xl = self.x_layout
        lbx = np.full(self.nx, -np.inf)
        ubx = np.full(self.nx, np.inf)
        lbx[xl.ctrl] = np.repeat(lo, self.n_free)
        ubx[xl.ctrl] = np.repeat(hi, self.n_free)
        if self.free_T:
            lbx[xl.T], ubx[xl.T] = dur.lower, dur.upper
        for i, d in enumerate(pr.design):
            k = xl.z.start + i
            lbx[k], ubx[k] = d.lower / d.nominal, d.upper / d.nominal
        lbx[xl.epigraph] = 0.0
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        if self.dep_in_g:
            nd = len(dep)
            lbg[self.g_layout.head] = np.repeat(lo, nd)
            ubg[self.g_layout.head] = np.repeat(hi, nd)
        out = {"p": P, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "T0": dur.value,
               "bc": values, "duration": dur}
        if default:
            self._default_arguments = out
            return self.arguments()
        return out

    # --- decoding x -------------------------------------------------------------------
    def decode(self, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Full control points (m + 3, n), duration T (s) and design values (n_z,) from x."""
        xl = self.x_layout
        free = np.asarray(x[xl.ctrl]).reshape(self.n, self.n_free).T
        T = float(x[xl.T][0]) if self.free_T else float(P[-1])
        bc = P[self.p_layout.bc].reshape(self.n, self.n_cond).T
        powers = np.array([T**k for _, k in self.spline.conditions]).reshape(-1, 1)
        C = self.spline.control_points(free, bc * powers)
        return C, T, np.asarray(x[xl.z], dtype=float) * self.design_scale

    def encode(
        self, free: np.ndarray, T: float, z: Any = None, epigraph: Any = None
    ) -> np.ndarray:
        """x from free control points (n_free, n), T (s), design values (n_z,) and
        epigraph values (n_epigraph,; default zeros)."""
        parts = [np.asarray(free, dtype=float).T.reshape(-1)]
        if self.free_T:
            parts.append(np.array([T], dtype=float))
        parts.append(np.zeros(self.n_z) if z is None
                     else np.asarray(z, dtype=float) / self.design_scale)
        parts.append(np.zeros(self.n_epigraph) if epigraph is None
                     else np.asarray(epigraph, dtype=float))
        return np.concatenate(parts)

    def evaluate(self, x: np.ndarray, P: np.ndarray, s: np.ndarray | None = None) -> dict[str, Any]:
        """The per-sample model at normalised times ``s`` (default: the samples).

        Returns:
            dict with ``t`` (N,), ``q``/``qd``/``qdd`` (N, n), ``signals`` (name -> (N, k)),
            ``L`` (n_integrands, N), ``G`` (r, N: the imposed rows), ``E`` (e, N).
        """
        s = self.s if s is None else np.asarray(s, dtype=float)
        C, T, _ = self.decode(x, P)
        B = self._basis(s)
        Q, Qd, Qdd, Qddd = (B[k] @ C / T**k for k in range(4))
        probe: Any = self._probe(len(s))
        y = np.array(x[self.x_layout.y], dtype=float)  # a contiguous copy, for the buffer
        # Zero-copy call: a (N, k) C-ordered array is CasADi's (k, N) column-major matrix.
        inputs = [np.ascontiguousarray(a) for a in (Q, Qd, Qdd, Qddd, s * T)]
        inputs += [np.ascontiguousarray(P[: self.n_p], dtype=float), y]
        outputs = [np.empty((len(s), probe.size1_out(i))) for i in range(probe.n_out())]
        buffer, run = self._buffer(probe, len(s))
        for i, a in enumerate(inputs):
            buffer.set_arg(i, a.data)
        for i, a in enumerate(outputs):
            buffer.set_res(i, a.data)
        run()
        stack, L, G, E = outputs
        signals: dict[str, np.ndarray] = {}
        row = 0
        for name, size in self.signal_layout:
            signals[name] = stack[:, row : row + size].copy()
            row += size
        rows = G.T if self.imposed is None else G.T[self.imposed]
        return {"t": s * T, "q": Q, "qd": Qd, "qdd": Qdd, "qddd": Qddd, "signals": signals,
                "L": L.T, "G": rows, "E": E.T, "T": T, "C": C}

    def dense_evaluation(self, x: np.ndarray, P: np.ndarray) -> dict[str, Any]:
        """:meth:`evaluate` on the dense re-check's grid (:meth:`Problem.dense_times
        <sitstand.optimize.problem.Problem.dense_times>`, the audit's too).

        Kept for the next call at the same (x, P), so that the solver's re-check of a
        solution (:mod:`sitstand.optimize.solve`) and the prediction's audit of it
        evaluate the model there once (an evaluation of the 1 991 times: 0.6 ms for the
        unaided rise, which has no rows to re-check, 2.4 ms for the aided-spring's). The
        arrays are read-only, as they are shared by both.
        """
        x, P = np.asarray(x, dtype=float), np.asarray(P, dtype=float)
        key = (x.tobytes(), P.tobytes())
        if self._dense is None or self._dense[0] != key:
            out = self.evaluate(x, P, self.problem.dense_times())
            for value in [*out.values(), *out["signals"].values()]:
                if isinstance(value, np.ndarray):
                    value.flags.writeable = False
            self._dense = (key, out)
        out = self._dense[1]
        return {**out, "signals": dict(out["signals"])}

    def resample(self, result: Any, samples: int = 1001, parameters: Any = None) -> dict[str, Any]:
        """A solution's trajectory and every signal on ``samples`` uniform times.

        Returns:
            dict with ``t`` (samples,), ``q``/``qd``/``qdd`` (samples, n) and ``signals``
            (name -> (samples, k)).
        """
        P = self.arguments(parameters)["p"]
        out = self.evaluate(np.asarray(result.x, dtype=float), P, np.linspace(0.0, 1.0, samples))
        return {k: out[k] for k in ("t", "q", "qd", "qdd", "signals")}

    def objective(self, x: np.ndarray, P: np.ndarray) -> float:
        """The NLP objective f(x; P)."""
        return float(self.nlp_function(x, P)[0])

    def constraint_values(self, x: np.ndarray, P: np.ndarray) -> np.ndarray:
        """The NLP constraint vector g(x; P)."""
        return np.asarray(self.nlp_function(x, P)[1], dtype=float).reshape(-1)

    def _basis(self, s: np.ndarray) -> np.ndarray:
        key = (len(s), float(s[0]), float(s[-1]), float(s.sum()))
        if key not in self._bases:
            self._bases[key] = self.spline.spline.basis_all(s)
        return self._bases[key]

    def _probe(self, count: int) -> ca.Function:
        if count not in self._probes:
            self._probes[count] = _mapped_probe(self.probe, count).function
        return self._probes[count]

    def _buffer(self, probe: ca.Function, count: int) -> tuple[Any, Any]:
        """``probe.buffer()``, made once per probe: its work vector for the dense grid is
        4.9 MB on the six-bar, and allocating it afresh for each evaluation took 0.3–0.7
        ms (the memory's first touch). Each call sets its own arguments and results (one
        caller at a time, as everywhere in this class)."""
        kept = self._buffers.get(count)
        if kept is None or kept[0] is not probe:
            kept = (probe, *probe.buffer())
            self._buffers[count] = kept
        return kept[1], kept[2]

    def watched_solver(self) -> tuple[Any, AbandonWatch]:
        """The same NLP and IPOPT options, with an iteration callback that may abandon a
        seeded start (:mod:`sitstand.optimize.abandon`), and that callback (built on
        first use). A separate solver: the callback runs at every iteration (CasADi
        keeps IPOPT's iteration history only where it calls it), and the other solves
        keep the solver without it."""
        if self._watched is None:
            watch = AbandonWatch(self.x_layout.size, len(self.lbg))
            self._watched = (self._another_solver("nlp_watched", {}, iteration_callback=watch,
                                                  iteration_callback_step=1), watch)
        return self._watched

    def warm_solver(self) -> Any:
        """The same NLP with IPOPT's warm-start options (built on first use)."""
        if self._warm_solver is None:
            self._warm_solver = self._another_solver(
                "nlp_warm", {"warm_start_init_point": "yes", "warm_start_bound_push": 1e-9,
                             "warm_start_mult_bound_push": 1e-9, "mu_init": 1e-5})
        return self._warm_solver

    def _another_solver(self, name: str, ipopt: dict[str, Any], **options: Any) -> Any:
        """IPOPT on the same NLP and derivatives as ``solver``, with these IPOPT options
        over the problem's and these solver options added."""
        settings = _solver_options({**self.ipopt_options, **ipopt}, expand=self.expand,
                                   jit=self.jit and self.mode != "structured")
        settings.update(self.derivative_options, **options)
        return ca.nlpsol(name, "ipopt", self.nlp_function, settings)

    def evaluators(self, P: np.ndarray) -> Any:
        """The NLP's value and exact derivatives as NumPy calls at parameters ``P``
        (:class:`~sitstand.optimize.sqp.NlpEvaluators`, built on first use), or None when
        the problem has no structured derivatives (``mode`` other than structured)."""
        if not self.derivative_options:
            return None
        from sitstand.optimize.sqp import NlpEvaluators

        if self._evaluators is None:
            self._evaluators = NlpEvaluators.of(self, P)
        self._evaluators.set_parameters(P)
        return self._evaluators

    def solve(self, **kwargs: Any) -> Any:
        """Solve once; see :func:`sitstand.optimize.solve.solve` for the arguments."""
        from sitstand.optimize.solve import solve

        return solve(self, **kwargs)


@dataclass(frozen=True)
class Kernels:
    """A structured build's per-sample functions, symbolic and compiled.

    Attributes:
        local: the per-sample SX functions (:func:`~sitstand.optimize.structured.
            local_sample_functions`).
        compiled: their maps over the samples as called (compiled C, or as they are
            where interpreted): value, Jacobian, span gradient, span Hessian.
    """

    local: SampleFunctions
    compiled: tuple[Any, ...]


def _mapped_probe(probe: ca.Function, count: int) -> MappedFunction:
    """The probe over ``count`` samples (parameters and y shared), as one function."""
    return map_function(probe, f"probe_{count}", count, [5, 6], [])


def _solver_options(ipopt: dict[str, Any], expand: bool, jit: bool) -> dict[str, Any]:
    options: dict[str, Any] = {
        "ipopt": dict(ipopt),
        "print_time": False,
        "expand": expand,
        "error_on_fail": False,
        "calc_lam_p": False,
        "no_nlp_grad": True,
    }
    if jit:
        from sitstand.dynamics.compiled import jit_available

        if jit_available():
            options.update(JIT_OPTIONS)
    return options


def build(
    problem: Problem,
    jit: bool = False,
    mode: str = "structured",
    ipopt_options: dict[str, Any] | None = None,
    twin: CompiledProblem | None = None,
) -> CompiledProblem:
    """Build the NLP and its IPOPT solver once.

    Args:
        problem: the problem's structure and default numbers.
        jit: compile to C (slower first build, faster solves). In ``"structured"`` mode
            the per-sample functions are compiled once and cached on disk
            (:mod:`sitstand.optimize.jit`); otherwise CasADi's JIT compiles the NLP.
        mode: ``"structured"`` (default: exact derivatives assembled from per-sample
            derivatives with respect to each sample's local variables,
            :mod:`sitstand.optimize.structured`), ``"expand"`` (the whole NLP as one SX
            graph, CasADi's own derivatives) or ``"mx"`` (MX graph over the mapped
            per-sample function, CasADi's own derivatives). All give the same numbers.
        ipopt_options: IPOPT options added to (or replacing) :data:`DEFAULT_IPOPT`.
        twin: a build of the same problem but for ``left_out`` (a predictor's relaxed
            problem, for its full one): its compiled value, gradient, Hessian and
            probes are used as they are, and only the constraint Jacobian is built
            (:func:`_reusable` says when; otherwise it is ignored). The same functions,
            so the same numbers bit for bit; the aided-spring's full build 0.42–0.49 →
            0.17 s (0.07 s with the compiled-C cache's recipes, :mod:`sitstand.optimize.
            jit`).

    Raises:
        InputError: unknown criterion, bad signals interface, unknown signal name, a
            duration outside its bounds, and the other structural checks of
            :meth:`Problem.check`.
    """
    t_start = time.perf_counter()
    if mode not in ("structured", "expand", "mx"):
        raise InputError(f"mode: must be 'structured', 'expand' or 'mx', got {mode!r}")
    problem.check()
    spline = SplineParametrisation.create(problem.n, problem.segments, problem.boundary)
    criteria = problem.criteria_list()
    s_pts, w_pts = sample_points(problem)
    model = _sample_model(problem, criteria)
    x_layout = XLayout(problem.n, spline.num_free_control_points(), problem.duration.is_free,
                       len(problem.design), len(model.peak_criteria))
    p_layout = PLayout(problem.n, model.n_p, len(spline.conditions), problem.duration.is_free)
    sym: Any = ca.SX if mode == "expand" else ca.MX
    nlp = _control_points(spline, x_layout, p_layout, sym)
    f_global = _objective_outside_samples(criteria, model.peak_criteria, nlp, spline, sym)
    rows = _constraint_rows(problem, model, spline, nlp, len(s_pts), sym)
    nlp_function, derivative_options, probes, awaited, kernels = _derivatives(
        problem, model, spline, nlp, rows, f_global, s_pts, w_pts, mode, jit,
        _reusable(twin, problem, mode, jit),
    )
    ipopt = {**DEFAULT_IPOPT, **(ipopt_options or {})}
    options = _solver_options(ipopt, expand=mode == "expand", jit=jit and mode != "structured")
    options.update(derivative_options)
    solver = ca.nlpsol("nlp", "ipopt", nlp_function, options)
    compiled = CompiledProblem(
        problem=problem, spline=spline, solver=solver, nlp_function=nlp_function,
        probe=model.probe, s=s_pts, w=w_pts, x_layout=x_layout, p_layout=p_layout,
        g_layout=rows.layout, rows=rows.info, lbg=rows.lbg, ubg=rows.ubg,
        signal_layout=model.signal_layout, integrand_names=model.integrand_names,
        peak_rows=model.peak_rows,
        peak_weights=np.array([c.weight for c in model.peak_criteria]),
        criteria=criteria, build_time_s=0.0, ipopt_options=ipopt, expand=mode == "expand",
        jit=jit, fixed=model.fixed, baked=model.baked, mode=mode,
        derivative_options=derivative_options, _probes=probes,
        design_scale=model.design_scale, awaited_libraries=awaited,
        imposed=None if model.r == model.n_rows else model.imposed, kernels=kernels,
    )
    compiled.build_time_s = time.perf_counter() - t_start
    return compiled


# --- the steps of build ------------------------------------------------------------------


def _reusable(twin: CompiledProblem | None, problem: Problem, mode: str, jit: bool
              ) -> CompiledProblem | None:
    """``twin`` if its per-sample functions are this build's, else None.

    They are when both are structured builds compiled to C and the problems are the
    same objects field by field but for ``left_out``, which only selects the rows of g
    (and so the Jacobian's; the value and the Hessian cover every row): how
    :func:`~sitstand.scenarios.predict.prepare` makes a relaxed problem from the full
    one. Not when the twin is :meth:`~CompiledProblem.upgradable` (its optimised
    libraries now exist: a new build finds them); a twin still waiting for them passes
    its wait on (this build's ``awaited_libraries`` include the twin's).
    """
    if (twin is None or twin.kernels is None or not jit or mode != "structured"
            or twin.upgradable()):
        return None
    same = all(getattr(twin.problem, f.name) is getattr(problem, f.name)
               for f in fields(Problem) if f.name != "left_out")
    return twin if same else None


@dataclass(frozen=True)
class _SampleModel:
    """The per-sample model (one SX function of one sample) and what its outputs are.

    Attributes:
        function: ``(q, qd, qdd, qddd (n,), t, p (n_p), y (n_z + n_epigraph)) ->
            (L (integrands), G (r), E (e))``.
        probe: the same inputs -> ``(signals (stacked), L, G, E)``.
        n_p: size of the signals' input ``p``.
        fixed: (n_p,) the parameters baked in as constants.
        baked: (n_p,) their values (zeros when none is fixed).
        design_scale: (n_z,) nominal size of each design variable.
        signal_layout: (name, size) of each signal in the probe's stack.
        integrand_names: criteria with an integrand, in the order of L.
        weights: their weights.
        constraint_labels: one per signal constraint.
        row_constraint: (n_rows,) index into ``constraint_labels`` of each row of G.
        lower, upper: (n_rows,) bounds of the rows of G.
        imposed: (r,) the rows of G that g imposes (all but those of
            ``Problem.left_out``), in order.
        peak_criteria: criteria with a peak (an epigraph variable each).
        peak_rows: rows of E of each peak criterion (together e).
    """

    function: ca.Function
    probe: ca.Function
    n_p: int
    fixed: np.ndarray
    baked: np.ndarray
    design_scale: np.ndarray
    signal_layout: tuple[tuple[str, int], ...]
    integrand_names: tuple[str, ...]
    weights: tuple[float, ...]
    constraint_labels: tuple[str, ...]
    row_constraint: tuple[int, ...]
    lower: np.ndarray
    upper: np.ndarray
    peak_criteria: tuple[Criterion, ...]
    peak_rows: tuple[int, ...]
    imposed: np.ndarray

    @property
    def n_rows(self) -> int:
        """Rows of G, the model's signal-constraint rows of one sample."""
        return len(self.row_constraint)

    @property
    def r(self) -> int:
        """Rows of G imposed at each constrained sample."""
        return len(self.imposed)

    @property
    def e(self) -> int:
        return sum(self.peak_rows)


def _sample_model(problem: Problem, criteria: tuple[Criterion, ...]) -> _SampleModel:
    """The per-sample model: the signals, the criteria's integrands, the signal
    constraints and the peak criteria's epigraph rows of one sample, as SX functions."""
    n = problem.n
    names_z = tuple(d.name for d in problem.design)
    n_z = len(names_z)
    sizes = check_signals_function(problem.signals, n, n_z)
    n_p = sizes.get("p", 0)
    q, qd, qdd, qddd = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd", "qddd"))
    t = ca.SX.sym("t")
    p = ca.SX.sym("p", n_p)
    fixed = fixed_mask(problem, n_p)
    p_baked = np.zeros(n_p)
    if fixed.any():
        p_baked = np.asarray(problem.parameters, dtype=float).reshape(-1)
        if p_baked.shape != (n_p,):
            raise InputError(f"parameters: expected {n_p} values, got {p_baked.size}")
        p_model = ca.vertcat(*[ca.SX(p_baked[i]) if fixed[i] else p[i] for i in range(n_p)])
    else:
        p_model = p
    peak_criteria = tuple(c for c in criteria if type(c).peak is not Criterion.peak)
    y = ca.SX.sym("y", n_z + len(peak_criteria))
    # Design variables enter the NLP divided by their nominal size (IPOPT scales f and g
    # but not x; a stiffness of 1e4 N/m beside angles of 1 rad would stall it).
    design_scale = np.array([d.nominal for d in problem.design], dtype=float)
    z, epigraph = (y[:n_z] * ca.DM(design_scale) if n_z else y[:0]), y[n_z:]
    call = {"q": q, "qd": qd, "qdd": qdd}
    if "p" in sizes:
        call["p"] = p_model
    if "z" in sizes:
        call["z"] = z
    if "t" in sizes:
        call["t"] = t
    outputs = problem.signals.call(call)
    values = {"q": q, "qd": qd, "qdd": qdd, "qddd": qddd, "t": t, "z": z}
    values.update({k: ca.SX(v) for k, v in outputs.items()})
    s = SampleSignals(values, names_z)

    integrands, integrand_names, weights = [], [], []
    for c in criteria:
        value = c.integrand(s)
        if value is not None:
            integrands.append(value)
            integrand_names.append(c.name)
            weights.append(c.weight)
    L = ca.vertcat(*integrands) if integrands else ca.SX(0, 1)

    g_rows, lo_rows, hi_rows, labels = [], [], [], []
    row_constraint: list[int] = []
    for con in problem.signal_constraints():
        expr = ca.vec(ca.SX(con.expression(s)))
        lo_c, hi_c = con.bounds(expr.numel())
        g_rows.append(expr)
        lo_rows.append(lo_c)
        hi_rows.append(hi_c)
        labels.append(con.label)
        row_constraint += [len(labels) - 1] * expr.numel()
    G = ca.vertcat(*g_rows) if g_rows else ca.SX(0, 1)
    left_out = set(problem.left_out)
    imposed = np.array([k for k, c in enumerate(row_constraint) if labels[c] not in left_out],
                       dtype=int)

    e_rows, peak_rows = [], []
    for k, c in enumerate(peak_criteria):
        expr = ca.vec(ca.SX(c.peak(s)))
        e_rows.append(expr - epigraph[k])
        peak_rows.append(expr.numel())
    E = ca.vertcat(*e_rows) if e_rows else ca.SX(0, 1)

    signal_layout = tuple((k, int(ca.SX(v).numel())) for k, v in outputs.items())
    stack = ca.vertcat(*[ca.vec(ca.SX(v)) for v in outputs.values()])
    inputs = [q, qd, qdd, qddd, t, p, y]
    in_names = ["q", "qd", "qdd", "qddd", "t", "p", "y"]
    function = ca.Function("sample", inputs, [L, G, E], in_names, ["L", "G", "E"])
    probe = ca.Function("probe", inputs, [stack, L, G, E], in_names, ["signals", "L", "G", "E"])
    return _SampleModel(
        function=function, probe=probe, n_p=n_p, fixed=fixed, baked=p_baked,
        design_scale=design_scale, signal_layout=signal_layout,
        integrand_names=tuple(integrand_names), weights=tuple(weights),
        constraint_labels=tuple(labels), row_constraint=tuple(row_constraint),
        lower=_concatenated(lo_rows), upper=_concatenated(hi_rows),
        peak_criteria=peak_criteria, peak_rows=tuple(peak_rows), imposed=imposed,
    )


@dataclass(frozen=True)
class _Symbols:
    """The NLP's symbols and the control points they give.

    Attributes:
        X: (n_x,) the variables; P: (n_P,) the parameters (SX or MX).
        C: (m + 3, n) all control points, ``C = Z C_free + W (R ∘ T^order)``.
        T: the duration, s (an entry of X if free, else of P).
        y: (n_z + n_epigraph,) design (scaled) and epigraph variables.
        x_layout, p_layout: where the blocks sit in X and P.
    """

    X: Any
    P: Any
    C: Any
    T: Any
    y: Any
    x_layout: XLayout
    p_layout: PLayout


def _control_points(
    spline: SplineParametrisation, x_layout: XLayout, p_layout: PLayout, sym: Any
) -> _Symbols:
    """The NLP's variables and parameters, and the control points as their function."""
    n = x_layout.n
    X: Any = sym.sym("x", x_layout.size)
    P: Any = sym.sym("P", p_layout.size)
    free = ca.reshape(X[x_layout.ctrl], x_layout.n_free, n)
    T = X[x_layout.T.start] if x_layout.free_T else P[-1]
    R = ca.reshape(P[p_layout.bc], p_layout.n_cond, n)
    Z, W = spline.elimination()
    if p_layout.n_cond:
        scale = ca.vertcat(*[T**order for _, order in spline.conditions])
        C = ca.mtimes(Z, free) + ca.mtimes(W, R * ca.repmat(scale, 1, n))
    else:
        C = ca.mtimes(Z, free)
    return _Symbols(X, P, C, T, X[x_layout.y.start :], x_layout, p_layout)


def _objective_outside_samples(
    criteria: tuple[Criterion, ...],
    peak_criteria: tuple[Criterion, ...],
    nlp: _Symbols,
    spline: SplineParametrisation,
    sym: Any,
) -> Any:
    """Terms of f outside the samples: the weighted epigraph variables, and the
    criteria's closed-form spline terms."""
    f_global: Any = sym(0)
    epigraph: Any = nlp.X[nlp.x_layout.epigraph.start :] if peak_criteria else None
    for k, c in enumerate(peak_criteria):
        f_global = f_global + c.weight * epigraph[k]
    for c in criteria:
        term = c.spline_term(nlp.C, nlp.T, spline.spline)
        if term is not None:
            f_global = f_global + c.weight * term
    return f_global


@dataclass(frozen=True)
class _Rows:
    """The rows of g outside the samples' model, and what every row of g is.

    Attributes:
        head: the eliminated control points' rows (symbolic, ``layout.n_head``).
        tail: the design constraints' rows (symbolic, ``layout.n_design``).
        chosen: (n_constrained,) the samples where the signal constraints are imposed.
        layout: where each block sits in g.
        info: label, sample and kind of each row.
        lbg, ubg: (n_g,) default bounds (the head's are set per solve).
    """

    head: Any
    tail: Any
    chosen: np.ndarray
    layout: GLayout
    info: RowInfo
    lbg: np.ndarray
    ubg: np.ndarray


def _constraint_rows(
    problem: Problem,
    model: _SampleModel,
    spline: SplineParametrisation,
    nlp: _Symbols,
    N: int,
    sym: Any,
) -> _Rows:
    """The constraint rows of g in their order (see :class:`GLayout`): their labels,
    samples, kinds and default bounds; the eliminated control points' and the design
    constraints' rows as expressions of X and P."""
    n = problem.n
    n_z = nlp.x_layout.n_z
    Z, _ = spline.elimination()
    dep = spline.dependent_indices()
    dep_in_g = bool(len(dep)) and (nlp.x_layout.free_T or bool(np.any(Z[dep] != 0)))
    row_label: list[np.ndarray] = []
    row_sample: list[np.ndarray] = []
    row_kind: list[np.ndarray] = []
    all_labels = list(model.constraint_labels)
    lbg_parts: list[np.ndarray] = []
    ubg_parts: list[np.ndarray] = []
    coord = problem.coordinate_names()

    def add(labels: np.ndarray, samples: np.ndarray, kind: RowKind, lo: np.ndarray,
            hi: np.ndarray) -> None:
        row_label.append(labels)
        row_sample.append(samples)
        row_kind.append(np.full(len(labels), int(kind)))
        lbg_parts.append(lo)
        ubg_parts.append(hi)

    head: Any = sym(0, 1)
    if dep_in_g:
        head = ca.vec(nlp.C[dep.tolist(), :])
        first = len(all_labels)
        all_labels += [f"{coord[j]} range (control point {k_dep})"
                       for j in range(n) for k_dep in dep]
        add(np.arange(first, len(all_labels)), np.full(len(dep) * n, -1),
            RowKind.CONTROL_POINT, np.full(len(dep) * n, -np.inf), np.full(len(dep) * n, np.inf))
    chosen = constraint_samples(problem, N)
    Nc = len(chosen)
    r, e = model.r, model.e
    if r:
        imposed = model.imposed
        add(np.tile(np.array(model.row_constraint)[imposed], Nc), np.repeat(chosen, r),
            RowKind.SIGNAL, np.tile(model.lower[imposed], Nc), np.tile(model.upper[imposed], Nc))
    if e:
        peak_labels: list[int] = []
        for k, c in enumerate(model.peak_criteria):
            all_labels.append(f"{c.name} epigraph")
            peak_labels += [len(all_labels) - 1] * model.peak_rows[k]
        add(np.tile(np.array(peak_labels), N), np.repeat(np.arange(N), e), RowKind.PEAK,
            np.full(e * N, -np.inf), np.zeros(e * N))
    tail_parts = []
    names_z = [d.name for d in problem.design]
    for dcon in problem.design_constraints():
        z_x = nlp.y[:n_z] * ca.DM(model.design_scale) if n_z else nlp.y[:0]
        dvals: dict[str, Any] = {nm: z_x[i] for i, nm in enumerate(names_z)}
        dvals["z"] = z_x
        dvals["p"] = nlp.P[: model.n_p]
        dvals["T"] = nlp.T
        dexpr: Any = ca.vec(dcon.expression(dvals))
        lo_c, hi_c = dcon.bounds(dexpr.numel())
        tail_parts.append(dexpr)
        all_labels.append(dcon.label)
        add(np.full(dexpr.numel(), len(all_labels) - 1), np.full(dexpr.numel(), -1),
            RowKind.DESIGN, lo_c, hi_c)
    tail = ca.vertcat(*tail_parts) if tail_parts else sym(0, 1)
    layout = GLayout(n_head=len(dep) * n if dep_in_g else 0, r=r, n_constrained=Nc, e=e,
                     n_samples=N, n_design=int(tail.numel()))
    info = RowInfo(_concatenated(row_label, int), _concatenated(row_sample, int),
                   _concatenated(row_kind, int), tuple(all_labels))
    assert len(info.kind) == layout.size, "rows and layout disagree"
    return _Rows(head, tail, chosen, layout, info, _concatenated(lbg_parts),
                 _concatenated(ubg_parts))


def _derivatives(
    problem: Problem,
    model: _SampleModel,
    spline: SplineParametrisation,
    nlp: _Symbols,
    rows: _Rows,
    f_global: Any,
    s_pts: np.ndarray,
    w_pts: np.ndarray,
    mode: str,
    jit: bool,
    twin: CompiledProblem | None = None,
) -> tuple[ca.Function, dict[str, Any], dict[int, ca.Function], tuple[Any, ...],
           Kernels | None]:
    """The NLP function ``(x, p) -> (f, g)``, IPOPT's derivative options, the probes
    over the sample counts ``evaluate`` uses (compiled ones; else built on first use),
    the optimised libraries the build waited for (:func:`~sitstand.optimize.jit.
    compile_tracked`) and the compiled per-sample functions (with ``jit``).
    ``twin``: a build whose per-sample functions but the Jacobian are these
    (:func:`_reusable`).

    Structured mode assembles the exact derivatives from the per-sample ones
    (:mod:`sitstand.optimize.structured`); the other modes map the per-sample model over
    the samples and leave the derivatives to CasADi.
    """
    X, P, C, T, y = nlp.X, nlp.P, nlp.C, nlp.T, nlp.y
    free_T = nlp.x_layout.free_T
    N = len(s_pts)
    n_y = nlp.x_layout.n_z + nlp.x_layout.n_epigraph
    r, e = model.r, model.e
    if mode != "structured":
        Bs = spline.spline.basis_all(s_pts)
        Q = ca.mtimes(Bs[0], C).T
        Qd = ca.mtimes(Bs[1], C).T / T
        Qdd = ca.mtimes(Bs[2], C).T / T**2
        Qddd = ca.mtimes(Bs[3], C).T / T**3
        times = ca.DM(s_pts).T * T
        mapped = model.function.map("samples", "serial", N, [5, 6], [])
        Lm, Gm, Em = mapped(Q, Qd, Qdd, Qddd, times, P[: model.n_p], y)
        f: Any = f_global
        if model.integrand_names:
            f = f + T * ca.dot(ca.DM(list(model.weights)), ca.mtimes(Lm, ca.DM(w_pts)))
        G = Gm[model.imposed.tolist(), rows.chosen.tolist()]
        g = ca.vertcat(rows.head, ca.vec(G), ca.vec(Em), rows.tail)
        return ca.Function("nlp", [X, P], [f, g], ["x", "p"], ["f", "g"]), {}, {}, (), None
    like = twin.kernels if twin is not None else None  # (_reusable: jit, with kernels)
    local = local_sample_functions(model.function, spline, s_pts, n_y, model.n_p, free_T,
                                   np.asarray(model.weights, dtype=float), model.imposed,
                                   like=like.local if like is not None else None)
    asm = assembly(local, spline, free_T, n_y)
    maps = map_samples(local, asm)
    per_sample: list[Any]
    counts = list(dict.fromkeys((N, problem.dense_samples,
                                 *([problem.report_samples] if problem.report_samples else []))))
    probes: dict[int, ca.Function] = {}
    awaited: tuple[Path, ...] = ()
    kernels = None
    if twin is not None and like is not None:  # the twin's but the Jacobian
        (jacobian,), awaited = compile_tracked([maps[1]], "sitstand_nlp",
                                               [INTERPRET_JACOBIAN_BYTES])
        per_sample = [like.compiled[0], jacobian, *like.compiled[2:]]
        probes = dict(twin._probes)
        awaited = tuple(dict.fromkeys((*twin.awaited_libraries, *awaited)))
        kernels = Kernels(local, tuple(per_sample))
    elif jit:  # the loops over the samples as C (cached on disk); the glue stays MX
        probe_maps = [_mapped_probe(model.probe, k) for k in counts]
        interpret = [None, INTERPRET_JACOBIAN_BYTES, None, INTERPRET_HESSIAN_BYTES,
                     *([None] * len(probe_maps))]
        compiled_fns, awaited = compile_tracked([*maps, *probe_maps], "sitstand_nlp",
                                                interpret)
        per_sample = compiled_fns[: len(maps)]
        probes = dict(zip(counts, compiled_fns[len(maps) :]))
        kernels = Kernels(local, tuple(per_sample))
    else:  # CasADi's virtual machine evaluates the maps
        per_sample = [m.function for m in maps]
    xi = ca.vertcat(ca.vec(C), T if free_T else ca.MX(0, 1), y)
    nlp_function, grad_f, jac_g, hess_l = structured_functions(
        local, per_sample, asm, X, P, xi, model.n_p, T if not free_T else ca.MX(1.0), s_pts,
        w_pts, r, e, f_global, rows.head, rows.tail, rows.chosen,
    )
    return (nlp_function, {"grad_f": grad_f, "jac_g": jac_g, "hess_lag": hess_l}, probes,
            awaited, kernels)


def _concatenated(parts: list[Any], dtype: Any = float) -> np.ndarray:
    return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)
