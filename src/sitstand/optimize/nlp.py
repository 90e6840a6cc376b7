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

NLP vector layouts:

* ``x = [vec(C_free) (n_free·n, column j = coordinate j), T (if free), z (n_z), u (n_u)]``
* ``P = [p (n_p), vec(R) (n_cond·n, R[c, j] = condition c of coordinate j), T (if fixed)]``
* ``g = [eliminated control points (if they depend on x), per-sample rows (r·N, sample
  after sample), peak rows (e·N), design rows]``
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.criteria import Criterion
from sitstand.optimize.jit import compile_functions
from sitstand.optimize.problem import Problem, constraint_samples, fixed_mask, sample_points
from sitstand.optimize.signals import SampleSignals, check_signals_function
from sitstand.optimize.structured import (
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


@dataclass(frozen=True)
class RowInfo:
    """What each entry of g is: a label index, its sample (−1: not per sample), its kind.

    Kinds: 0 eliminated control point (joint range), 1 signal constraint, 2 peak
    (epigraph) row, 3 design constraint.
    """

    label: np.ndarray
    sample: np.ndarray
    kind: np.ndarray
    labels: tuple[str, ...]


@dataclass
class CompiledProblem:
    """A problem built into an IPOPT solver; :meth:`solve` as often as wanted.

    Attributes:
        problem: the problem it was built from.
        spline: the trajectory parametrisation.
        build_time_s: wall time of :func:`build`, s.
    """

    problem: Problem
    spline: SplineParametrisation
    solver: Any
    nlp_function: ca.Function
    probe: ca.Function
    s: np.ndarray
    w: np.ndarray
    n_p: int
    n_cond: int
    free_T: bool
    n_z: int
    n_u: int
    dep_in_g: bool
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
    r_rows: int = 0
    design_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    derivative_options: dict[str, Any] = field(default_factory=dict, repr=False)
    baked: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _probes: dict[int, ca.Function] = field(default_factory=dict, repr=False)
    _bases: dict[Any, np.ndarray] = field(default_factory=dict, repr=False)
    _warm_solver: Any = field(default=None, repr=False)
    _evaluators: Any = field(default=None, repr=False)
    _default_arguments: dict[str, Any] | None = field(default=None, repr=False)

    # --- sizes ---------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.spline.n

    @property
    def n_free(self) -> int:
        return self.spline.num_free_control_points()

    @property
    def nx(self) -> int:
        return self.n_free * self.n + int(self.free_T) + self.n_z + self.n_u

    @property
    def n_per_sample(self) -> int:
        """Signal-constraint rows per constrained sample (r)."""
        return self.r_rows

    def x_slices(self) -> dict[str, slice]:
        k = self.n_free * self.n
        T = slice(k, k + int(self.free_T))
        z = slice(T.stop, T.stop + self.n_z)
        u = slice(z.stop, z.stop + self.n_u)
        return {"ctrl": slice(0, k), "T": T, "z": z, "u": u}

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
        sl = self.x_slices()
        lbx = np.full(self.nx, -np.inf)
        ubx = np.full(self.nx, np.inf)
        lbx[sl["ctrl"]] = np.repeat(lo, self.n_free)
        ubx[sl["ctrl"]] = np.repeat(hi, self.n_free)
        if self.free_T:
            lbx[sl["T"]], ubx[sl["T"]] = dur.lower, dur.upper
        for i, d in enumerate(pr.design):
            k = sl["z"].start + i
            lbx[k], ubx[k] = d.lower / d.nominal, d.upper / d.nominal
        lbx[sl["u"]] = 0.0
        lbg, ubg = self.lbg.copy(), self.ubg.copy()
        if self.dep_in_g:
            nd = len(dep)
            lbg[: nd * self.n] = np.repeat(lo, nd)
            ubg[: nd * self.n] = np.repeat(hi, nd)
        out = {"p": P, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg, "T0": dur.value,
               "bc": values, "duration": dur}
        if default:
            self._default_arguments = out
            return self.arguments()
        return out

    # --- decoding x -------------------------------------------------------------------
    def decode(self, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Full control points (m + 3, n), duration T (s) and design values (n_z,) from x."""
        sl = self.x_slices()
        free = np.asarray(x[sl["ctrl"]]).reshape(self.n, self.n_free).T
        T = float(x[sl["T"]][0]) if self.free_T else float(P[-1])
        bc = P[self.n_p : self.n_p + self.n_cond * self.n].reshape(self.n, self.n_cond).T
        powers = np.array([T**k for _, k in self.spline.conditions]).reshape(-1, 1)
        C = self.spline.control_points(free, bc * powers)
        return C, T, np.asarray(x[sl["z"]], dtype=float) * self.design_scale

    def encode(self, free: np.ndarray, T: float, z: Any = None, u: Any = None) -> np.ndarray:
        """x from free control points (n_free, n), T, design values and epigraph values."""
        parts = [np.asarray(free, dtype=float).T.reshape(-1)]
        if self.free_T:
            parts.append(np.array([T], dtype=float))
        parts.append(np.zeros(self.n_z) if z is None
                     else np.asarray(z, dtype=float) / self.design_scale)
        parts.append(np.zeros(self.n_u) if u is None else np.asarray(u, dtype=float))
        return np.concatenate(parts)

    def evaluate(self, x: np.ndarray, P: np.ndarray, s: np.ndarray | None = None) -> dict[str, Any]:
        """The per-sample model at normalised times ``s`` (default: the samples).

        Returns:
            dict with ``t`` (N,), ``q``/``qd``/``qdd`` (N, n), ``signals`` (name -> (N, k)),
            ``L`` (n_integrands, N), ``G`` (r, N), ``E`` (e, N).
        """
        s = self.s if s is None else np.asarray(s, dtype=float)
        C, T, _ = self.decode(x, P)
        B = self._basis(s)
        Q, Qd, Qdd, Qddd = (B[k] @ C / T**k for k in range(4))
        probe: Any = self._probe(len(s))
        sl = self.x_slices()
        y = np.concatenate([x[sl["z"]], x[sl["u"]]])
        # Zero-copy call: a (N, k) C-ordered array is CasADi's (k, N) column-major matrix.
        inputs = [np.ascontiguousarray(a) for a in (Q, Qd, Qdd, Qddd, s * T)]
        inputs += [np.ascontiguousarray(P[: self.n_p], dtype=float), y]
        outputs = [np.empty((len(s), probe.size1_out(i))) for i in range(probe.n_out())]
        buffer, run = probe.buffer()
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
        return {"t": s * T, "q": Q, "qd": Qd, "qdd": Qdd, "qddd": Qddd, "signals": signals,
                "L": L.T, "G": G.T, "E": E.T, "T": T, "C": C}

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
            self._probes[count] = _mapped_probe(self.probe, count)
        return self._probes[count]

    def warm_solver(self) -> Any:
        """The same NLP with IPOPT's warm-start options (built on first use)."""
        if self._warm_solver is None:
            options = _solver_options(
                {**self.ipopt_options, "warm_start_init_point": "yes",
                 "warm_start_bound_push": 1e-9, "warm_start_mult_bound_push": 1e-9,
                 "mu_init": 1e-5},
                expand=self.expand, jit=self.jit and self.mode != "structured",
            )
            options.update(self.derivative_options)
            self._warm_solver = ca.nlpsol("nlp_warm", "ipopt", self.nlp_function, options)
        return self._warm_solver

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


def _mapped_probe(probe: ca.Function, count: int) -> ca.Function:
    """The probe over ``count`` samples (parameters and y shared), as one function."""
    mapped = probe.map(f"probe_map_{count}", "serial", count, [5, 6], [])
    args: list[Any] = [
        ca.MX.sym(probe.name_in(i), mapped.sparsity_in(i)) for i in range(probe.n_in())
    ]
    outputs: Any = mapped(*args)
    return ca.Function(f"probe_{count}", args, list(outputs))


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

    Raises:
        InputError: unknown criterion, bad signals interface, unknown signal name, a
            duration outside its bounds, and the other structural checks of
            :meth:`Problem.check`.
    """
    t_start = time.perf_counter()
    if mode not in ("structured", "expand", "mx"):
        raise InputError(f"mode: must be 'structured', 'expand' or 'mx', got {mode!r}")
    problem.check()
    n = problem.n
    names_z = tuple(d.name for d in problem.design)
    n_z = len(names_z)
    sizes = check_signals_function(problem.signals, n, n_z)
    n_p = sizes.get("p", 0)
    spline = SplineParametrisation.create(n, problem.segments, problem.boundary)
    criteria = problem.criteria_list()
    s_pts, w_pts = sample_points(problem)
    N = len(s_pts)

    # --- the per-sample model, one SX function --------------------------------------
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
    peak_criteria = [c for c in criteria if type(c).peak is not Criterion.peak]
    n_u = len(peak_criteria)
    y = ca.SX.sym("y", n_z + n_u)
    # Design variables enter the NLP divided by their nominal size (IPOPT scales f and g
    # but not x; a stiffness of 1e4 N/m beside angles of 1 rad would stall it).
    design_scale = np.array([d.nominal for d in problem.design], dtype=float)
    z, u = (y[:n_z] * ca.DM(design_scale) if n_z else y[:0]), y[n_z:]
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
    per_sample_label = []
    for con in problem.signal_constraints():
        expr = ca.vec(ca.SX(con.expression(s)))
        lo_c, hi_c = con.bounds(expr.numel())
        g_rows.append(expr)
        lo_rows.append(lo_c)
        hi_rows.append(hi_c)
        labels.append(con.label)
        per_sample_label += [len(labels) - 1] * expr.numel()
    G = ca.vertcat(*g_rows) if g_rows else ca.SX(0, 1)
    r = G.numel()

    e_rows, peak_rows = [], []
    for k, c in enumerate(peak_criteria):
        expr = ca.vec(ca.SX(c.peak(s)))
        e_rows.append(expr - u[k])
        peak_rows.append(expr.numel())
    E = ca.vertcat(*e_rows) if e_rows else ca.SX(0, 1)

    signal_layout = tuple((k, int(ca.SX(v).numel())) for k, v in outputs.items())
    stack = ca.vertcat(*[ca.vec(ca.SX(v)) for v in outputs.values()])
    inputs = [q, qd, qdd, qddd, t, p, y]
    in_names = ["q", "qd", "qdd", "qddd", "t", "p", "y"]
    sample_fn = ca.Function("sample", inputs, [L, G, E], in_names, ["L", "G", "E"])
    probe = ca.Function("probe", inputs, [stack, L, G, E], in_names, ["signals", "L", "G", "E"])

    # --- the NLP -----------------------------------------------------------------------
    structured = mode == "structured"
    sym: Any = ca.MX if structured else (ca.SX if mode == "expand" else ca.MX)
    n_free = spline.num_free_control_points()
    n_cond = len(spline.conditions)
    free_T = problem.duration.is_free
    nx = n_free * n + int(free_T) + n_z + n_u
    X: Any = sym.sym("x", nx)
    P: Any = sym.sym("P", n_p + n_cond * n + int(not free_T))
    k0 = n_free * n
    free = ca.reshape(X[:k0], n_free, n)
    T = X[k0] if free_T else P[-1]
    y_x = X[k0 + int(free_T) :]
    R = ca.reshape(P[n_p : n_p + n_cond * n], n_cond, n)
    Z, W = spline.elimination()
    if n_cond:
        scale = ca.vertcat(*[T**order for _, order in spline.conditions])
        C = ca.mtimes(Z, free) + ca.mtimes(W, R * ca.repmat(scale, 1, n))
    else:
        C = ca.mtimes(Z, free)

    # Terms outside the samples: epigraph variables, closed-form spline terms.
    f_global: Any = sym(0)
    u_x: Any = X[nx - n_u :] if n_u else None
    for k, c in enumerate(peak_criteria):
        f_global = f_global + c.weight * u_x[k]
    for c in criteria:
        term = c.spline_term(C, T, spline.spline)
        if term is not None:
            f_global = f_global + c.weight * term

    dep = spline.dependent_indices()
    dep_in_g = bool(len(dep)) and (free_T or bool(np.any(Z[dep] != 0)))
    row_label: list[np.ndarray] = []
    row_sample: list[np.ndarray] = []
    row_kind: list[np.ndarray] = []
    all_labels = list(labels)
    lbg_parts: list[np.ndarray] = []
    ubg_parts: list[np.ndarray] = []
    coord = problem.coordinate_names()
    g_head: Any = sym(0, 1)
    if dep_in_g:
        g_head = ca.vec(C[dep.tolist(), :])
        for j in range(n):
            for k_dep in dep:
                all_labels.append(f"{coord[j]} range (control point {k_dep})")
                row_label.append(np.array([len(all_labels) - 1]))
                row_sample.append(np.array([-1]))
                row_kind.append(np.array([0]))
        lbg_parts.append(np.full(len(dep) * n, -np.inf))
        ubg_parts.append(np.full(len(dep) * n, np.inf))
    chosen = constraint_samples(problem, N)
    Nc = len(chosen)
    if r:
        row_label.append(np.tile(np.array(per_sample_label), Nc))
        row_sample.append(np.repeat(chosen, r))
        row_kind.append(np.ones(r * Nc, dtype=int))
        lbg_parts.append(np.tile(np.concatenate(lo_rows), Nc))
        ubg_parts.append(np.tile(np.concatenate(hi_rows), Nc))
    e = E.numel()
    if e:
        peak_labels = []
        for k, c in enumerate(peak_criteria):
            all_labels.append(f"{c.name} epigraph")
            peak_labels += [len(all_labels) - 1] * peak_rows[k]
        row_label.append(np.tile(np.array(peak_labels), N))
        row_sample.append(np.repeat(np.arange(N), e))
        row_kind.append(np.full(e * N, 2))
        lbg_parts.append(np.full(e * N, -np.inf))
        ubg_parts.append(np.zeros(e * N))
    g_tail_parts = []
    for dcon in problem.design_constraints():
        z_x = y_x[:n_z] * ca.DM(design_scale) if n_z else y_x[:0]
        dvals: dict[str, Any] = {nm: z_x[i] for i, nm in enumerate(names_z)}
        dvals["z"] = z_x
        dvals["p"] = P[:n_p]
        dvals["T"] = T
        dexpr: Any = ca.vec(dcon.expression(dvals))
        lo_c, hi_c = dcon.bounds(dexpr.numel())
        g_tail_parts.append(dexpr)
        all_labels.append(dcon.label)
        row_label.append(np.full(dexpr.numel(), len(all_labels) - 1))
        row_sample.append(np.full(dexpr.numel(), -1))
        row_kind.append(np.full(dexpr.numel(), 3))
        lbg_parts.append(lo_c)
        ubg_parts.append(hi_c)
    g_tail = ca.vertcat(*g_tail_parts) if g_tail_parts else sym(0, 1)

    derivative_options: dict[str, Any] = {}
    probes: dict[int, ca.Function] = {}
    if structured:
        local = local_sample_functions(sample_fn, spline, s_pts, n_z + n_u, n_p, free_T,
                                       np.asarray(weights, dtype=float))
        asm = assembly(local, spline, free_T, n_z + n_u)
        per_sample = map_samples(local, asm)
        counts = list(dict.fromkeys((N, problem.dense_factor * (problem.samples - 1) + 1)))
        maps = [_mapped_probe(probe, k) for k in counts]
        if jit:  # the loops over the samples as C (cached on disk); the glue stays MX
            compiled_fns = compile_functions([*per_sample, *maps], "sitstand_nlp")
            per_sample = compiled_fns[: len(per_sample)]
            probes = dict(zip(counts, compiled_fns[len(per_sample) :]))
        xi = ca.vertcat(ca.vec(C), T if free_T else sym(0, 1), y_x)
        nlp_function, grad_f, jac_g, hess_l = structured_functions(
            local, per_sample, asm, X, P, xi, n_p, T if not free_T else sym(1.0), s_pts,
            w_pts, r, e, f_global, g_head, g_tail, chosen,
        )
        derivative_options = {"grad_f": grad_f, "jac_g": jac_g, "hess_lag": hess_l}
    else:
        Bs = spline.spline.basis_all(s_pts)
        Q = ca.mtimes(Bs[0], C).T
        Qd = ca.mtimes(Bs[1], C).T / T
        Qdd = ca.mtimes(Bs[2], C).T / T**2
        Qddd = ca.mtimes(Bs[3], C).T / T**3
        times = ca.DM(s_pts).T * T
        mapped = sample_fn.map("samples", "serial", N, [5, 6], [])
        Lm, Gm, Em = mapped(Q, Qd, Qdd, Qddd, times, P[:n_p], y_x)
        f: Any = f_global
        if integrands:
            f = f + T * ca.dot(ca.DM(weights), ca.mtimes(Lm, ca.DM(w_pts)))
        g = ca.vertcat(g_head, ca.vec(Gm[:, chosen.tolist()]), ca.vec(Em), g_tail)
        nlp_function = ca.Function("nlp", [X, P], [f, g], ["x", "p"], ["f", "g"])

    def cat(parts: list[np.ndarray], dtype: Any = float) -> np.ndarray:
        return np.concatenate(parts).astype(dtype) if parts else np.zeros(0, dtype=dtype)

    rows = RowInfo(cat(row_label, int), cat(row_sample, int), cat(row_kind, int),
                   tuple(all_labels))
    ipopt = {**DEFAULT_IPOPT, **(ipopt_options or {})}
    options = _solver_options(ipopt, expand=mode == "expand", jit=jit and mode != "structured")
    options.update(derivative_options)
    solver = ca.nlpsol("nlp", "ipopt", nlp_function, options)
    compiled = CompiledProblem(
        problem=problem, spline=spline, solver=solver, nlp_function=nlp_function, probe=probe,
        s=s_pts, w=w_pts, n_p=n_p, n_cond=n_cond, free_T=free_T, n_z=n_z, n_u=n_u,
        dep_in_g=dep_in_g, rows=rows, lbg=cat(lbg_parts), ubg=cat(ubg_parts),
        signal_layout=signal_layout, integrand_names=tuple(integrand_names),
        peak_rows=tuple(peak_rows), peak_weights=np.array([c.weight for c in peak_criteria]),
        criteria=criteria, build_time_s=0.0, ipopt_options=ipopt, expand=mode == "expand",
        jit=jit, fixed=fixed, baked=p_baked, mode=mode, derivative_options=derivative_options,
        _probes=probes, design_scale=design_scale, r_rows=r,
    )
    compiled.build_time_s = time.perf_counter() - t_start
    return compiled
