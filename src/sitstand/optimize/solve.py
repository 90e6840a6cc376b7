"""Solve a built problem once, and report: the :class:`SolveResult`.

A failed solve is a result with its status, never an exception; only input that is
wrong in a way visible before solving raises :class:`~sitstand.errors.InputError`.

Statuses: ``"solved"``, ``"acceptable"`` (IPOPT's acceptable level), ``"infeasible"``
(the message names the constraint that could not be met), ``"max_iterations"``,
``"time_limit"``, ``"violated_between_samples"`` (solved at the samples, but the dense
re-check still finds a violation above the tolerance), ``"abandoned"`` (a seeded start
still far from feasible after many iterations, :mod:`sitstand.optimize.abandon`),
``"failed"`` (anything else, including an evaluation error; the message says what).

The dense re-check: every signal constraint and the joint ranges are evaluated on
``dense_factor·(N − 1) + 1`` uniform times. A constraint that is active can dip between
samples; then the solve is repeated (warm, from its own solution) with that constraint's
bound tightened (a back-off, through ``lbg``/``ubg``: no rebuild), at most
``max_refinements`` times. The back-off is local: only the two constrained samples on
either side of a dip are tightened, by 1.5 times the deepest dip between them, so that a
constraint active for a moment does not cost margin along the whole motion.

The back-off depends on the path: different starting motions with the same untightened
optimum would end at different tightened ones, 1e-4 to 4e-3 apart in objective. So the
walk always starts at the untightened optimum, and a warm start (a re-solve after a
small change) walks the back-off again with the same rule, from the untightened optimum
on: it meets the cold solve's answer wherever the untightened optima meet. (Starting the
warm walk's k-th solve from the previous walk's k-th was measured: with a real change,
mass ±5 % or stature ±3 %, the SQP failed more often from there than from the walk's own
last solve.) The walk's solves are small moves from an optimum, which the dense
active-set SQP (:mod:`sitstand.optimize.sqp`) does in a few iterations where IPOPT takes
tens; IPOPT takes over when it does not converge.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.abandon import STOPPED
from sitstand.optimize.nlp import RowKind
from sitstand.trajectory.bspline import BSplineTrajectory, ClampedCubicBSpline

SUCCESS = ("solved", "acceptable")
METHODS = ("ipopt", "interior", "sqp")

_IPOPT_STATUS = {
    "Solve_Succeeded": "solved",
    "SQP_Converged": "solved",  # not IPOPT's: the fast path of method="sqp"
    "Interior_Converged": "solved",  # not IPOPT's: the fast path of method="interior"
    "Solved_To_Acceptable_Level": "acceptable",
    "Infeasible_Problem_Detected": "infeasible",
    "Restoration_Failed": "infeasible",
    "Maximum_Iterations_Exceeded": "max_iterations",
    "Maximum_CpuTime_Exceeded": "time_limit",
    "Maximum_WallTime_Exceeded": "time_limit",
}


@dataclass
class SolveResult:
    """The outcome of one solve (plain NumPy data: picklable, no CasADi objects).

    Attributes:
        status: see the module docstring; ``success`` is True for solved/acceptable.
        message: one line; names the worst constraint when one is violated.
        return_status: IPOPT's own status string.
        iterations: IPOPT iterations (summed over refinements).
        objective: the objective's value.
        objective_terms: each integral criterion's value (unweighted), by name.
        constraint_violation: largest violation, at the samples and on the dense re-check.
        violation_samples, violation_dense: the two parts of it.
        worst_constraint, worst_time_s: where the largest violation is (None if none).
        primal_infeasibility, dual_infeasibility: IPOPT's final residuals (first-order
            conditions, scaled as IPOPT reports them).
        build_time_s, solve_time_s: time to build (once), time inside IPOPT for this solve.
        total_time_s: this call's wall time, checks and re-check included.
        refinements: how many back-off re-solves were needed.
        walk: ``[{"x", "lam_x", "lam_g"}, …]``, the solution of each solve of the
            back-off's walk, the untightened one first (a warm start from this result
            starts there). Empty when the first solve failed.
        x, lam_x, lam_g: NLP primal and dual solution.
        duration: T, s.  control_points: (m + 3, n).  design: name -> value.
        time: (N,) sample times, s.  q, qd, qdd: (N, n).  signals: name -> (N, k).
    """

    status: str
    message: str
    return_status: str
    iterations: int
    objective: float
    objective_terms: dict[str, float]
    constraint_violation: float
    violation_samples: float
    violation_dense: float
    worst_constraint: str | None
    worst_time_s: float | None
    primal_infeasibility: float
    dual_infeasibility: float
    build_time_s: float
    solve_time_s: float
    total_time_s: float
    refinements: int
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    duration: float
    control_points: np.ndarray
    design: dict[str, float]
    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    signals: dict[str, np.ndarray]
    segments: int
    seed: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)
    walk: list[dict[str, np.ndarray]] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return self.status in SUCCESS

    @property
    def trajectory(self) -> BSplineTrajectory:
        """The optimal trajectory, evaluable at any time in [0, T]."""
        return BSplineTrajectory(ClampedCubicBSpline(self.segments), self.control_points,
                                 self.duration)

    def report(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready."""
        return {
            "status": self.status,
            "message": self.message,
            "iterations": self.iterations,
            "objective": self.objective,
            "constraint_violation_max": self.constraint_violation,
            "primal_infeasibility": self.primal_infeasibility,
            "dual_infeasibility": self.dual_infeasibility,
            "build_time_s": self.build_time_s,
            "solve_time_s": self.solve_time_s,
            "duration_s": self.duration,
        }


def initial_x(compiled: Any, initial: Any, args: dict[str, Any]) -> np.ndarray:
    """The starting point x0 from None (straight line), a result, an x vector or a dict.

    A dict may hold ``control_points`` (full (m+3, n) or free (n_free, n)), ``duration``
    and ``design`` (name -> value).
    """
    pr = compiled.problem
    lo, hi = pr.joint_limits()
    sp = compiled.spline
    T0 = float(args["T0"])
    z0 = np.array([d.start for d in pr.design])
    if initial is None:
        free = sp.initial_guess(args["bc"], T0, lo, hi)
        x = compiled.encode(free, T0, z0)
    elif isinstance(initial, SolveResult):
        x = np.asarray(initial.x, dtype=float).copy()
    elif isinstance(initial, dict):
        C = np.asarray(initial.get("control_points"), dtype=float)
        if C.shape == (sp.num_control_points(), compiled.n):
            C = sp.free_from_control_points(C)
        if C.shape != (compiled.n_free, compiled.n):
            raise InputError("initial.control_points: wrong shape")
        T = float(initial.get("duration", T0))
        design = initial.get("design", {})
        z = np.array([design.get(d.name, d.start) for d in pr.design])
        x = compiled.encode(C, T, z)
    else:
        x = np.asarray(initial, dtype=float).reshape(-1).copy()
    if x.shape != (compiled.nx,):
        raise InputError(f"initial: expected {compiled.nx} design values, got {x.size}")
    x = np.clip(x, args["lbx"], args["ubx"])
    if compiled.n_epigraph:  # epigraph variables start at the peaks of the starting motion
        epigraph = compiled.x_layout.epigraph
        x[epigraph] = 0.0
        E = compiled.evaluate(x, args["p"])["E"]
        row = 0
        for k, size in enumerate(compiled.peak_rows):
            x[epigraph.start + k] = max(float(E[row : row + size].max()), 0.0) * 1.01 + 1e-6
            row += size
    return x


def _violations(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        v = np.maximum(np.maximum(lo - values, values - hi), 0.0)
    return np.where(np.isnan(values), np.inf, v)


def needs_sqp(compiled: Any, method: str = "ipopt") -> bool:
    """Whether :func:`solve` may use :mod:`sitstand.optimize.sqp` (its evaluators, the
    back-off's re-solves): with any method but IPOPT, and on a problem with per-sample
    rows, the only kind whose dense re-check can start the back-off's walk."""
    return method != "ipopt" or bool(compiled.n_per_sample)


def solve(
    compiled: Any,
    parameters: Any = None,
    initial: Any = None,
    boundary: Any = None,
    duration: Any = None,
    warm_start: bool = False,
    refine: bool = True,
    max_refinements: int = 3,
    seed: int | None = None,
    method: str = "ipopt",
    cold: str = "ipopt",
    abandon_after: int | None = None,
) -> SolveResult:
    """Solve the built problem once.

    Args:
        compiled: a :class:`~sitstand.optimize.nlp.CompiledProblem`.
        parameters: the signals' ``p`` values (default: the problem's).
        initial: None (straight line between the end positions), a :class:`SolveResult`,
            an x vector, or a dict (see :func:`initial_x`).
        boundary: new boundary values of the same structure.
        duration: new fixed duration (s) or new bounds (a ``Duration``).
        warm_start: start from ``initial``'s (a ``SolveResult``) untightened solution,
            primal and dual, and walk the back-off from there (see the module
            docstring). Carrying the back-off over instead was measured on the
            aided-spring re-solves: faster (median 1054 → 716 ms, or 24 ms unchanged),
            but only 2 of 10 reached the cold solve's optimum.
        refine: back off constraints that dip between samples and re-solve.
        max_refinements: at most this many re-solves.
        seed: recorded in the result (multistart).
        method: ``"ipopt"``; ``"interior"``: the dense interior point of
            :mod:`sitstand.optimize.interior` first, and IPOPT from the same start where
            it does not converge or, with ``refine``, its answer is not solved (the
            back-off walk left a row violated between the samples; ``extra["fast_path"]``
            then says how the interior point's ended) (cold solves: a multistart's
            starts; with
            ``warm_start``, the SQP first and then IPOPT warm-started); or ``"sqp"``: the
            dense active-set SQP of
            :mod:`sitstand.optimize.sqp` (from ``initial``'s multipliers when
            ``warm_start``), and if it does not converge or, with ``refine``, its answer
            is not solved, its fallback: when ``warm_start`` a cold solve from
            ``initial``'s motion by the ``cold`` method (the reference a re-solve is
            held to), else IPOPT from the same start. The result's ``extra["method"]``
            says which answered the first solve. For re-solves next to a known optimum
            (:meth:`~sitstand.scenarios.predict.Predictor.resolve`). The back-off's
            re-solves try the SQP with any method.
        cold: the method of the SQP's fallback (``"ipopt"`` or ``"interior"``), the
            cold solve from ``initial``'s motion.
        abandon_after: IPOPT's cold solve from ``initial`` stops (status
            ``"abandoned"``) if some row is still far from feasible at this iteration or
            a later check (:mod:`sitstand.optimize.abandon`; the multistart's seeded
            starts). None: never.

    Raises:
        InputError: only for input that is wrong before solving.
    """
    if method not in METHODS:
        raise InputError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    if cold not in ("ipopt", "interior"):
        raise InputError(f"cold: expected ipopt or interior, got {cold!r}")
    t_start = time.perf_counter()
    args = compiled.arguments(parameters, boundary, duration)
    evaluators = compiled.evaluators(args["p"]) if method != "ipopt" else None
    answered_by = "ipopt"
    warm = warm_start and isinstance(initial, SolveResult)
    replay = initial.walk if warm else []
    x0 = initial_x(compiled, replay[0]["x"] if replay else initial, args)
    lbg, ubg = args["lbg"], args["ubg"]
    rows = compiled.rows
    per_sample = rows.kind == RowKind.SIGNAL
    r = compiled.n_per_sample
    margin_lo = np.zeros(int(per_sample.sum()))  # back-off of each per-sample row
    margin_hi = np.zeros_like(margin_lo)
    lam = None
    if warm:
        first = replay[0] if replay else {"lam_x": initial.lam_x, "lam_g": initial.lam_g}
        lam = (first["lam_x"], first["lam_g"])
    walk: list[dict[str, np.ndarray]] = []
    solve_time = 0.0
    iterations = 0
    refinements = 0
    x = x0
    while True:
        lbg_k, ubg_k = lbg.copy(), ubg.copy()
        lbg_k[per_sample] += margin_lo
        ubg_k[per_sample] -= margin_hi
        call: dict[str, Any] = {"x0": x, "p": args["p"], "lbx": args["lbx"], "ubx": args["ubx"],
                                "lbg": lbg_k, "ubg": ubg_k}
        solver = compiled.solver
        if lam is not None:
            call["lam_x0"], call["lam_g0"] = lam
            solver = compiled.warm_solver()
        t0 = time.perf_counter()
        stopped = None
        try:
            if evaluators is None:
                fast = None
            elif method == "interior" and not refinements and lam is None:
                fast = _interior_solution(evaluators, call)
            else:
                fast = _sqp_solution(evaluators, call, lam)
            if fast is not None:
                sol, stats = fast
                by = method
            elif method == "sqp" and warm and not refinements:
                # The fast path did not converge: the reference path, a cold solve from
                # the previous answer's motion by the ``cold`` method, as a new solve
                # from that motion runs (IPOPT warm-started from the previous optimum
                # found another local optimum on 1 of 20 seeded subject changes, 1.2 %
                # higher).
                cold_call = {**call, "x0": initial_x(compiled, initial, args)}
                del cold_call["lam_x0"], cold_call["lam_g0"]
                fallback = (_interior_solution(evaluators, cold_call) if cold == "interior"
                            else None)
                if fallback is not None:
                    (sol, stats), by = fallback, "interior"
                else:
                    sol, by = compiled.solver(**cold_call), "ipopt"
                    stats = compiled.solver.stats()
            else:
                watch = None
                if abandon_after is not None and lam is None and not refinements and len(lbg_k):
                    solver, watch = compiled.watched_solver()
                    watch.arm(lbg_k, ubg_k, abandon_after)
                try:
                    sol, by = solver(**call), "ipopt"
                finally:
                    if watch is not None:
                        stopped = watch.stopped
                        watch.disarm()
                stats = solver.stats()
            if not refinements:
                answered_by = by
        except Exception as error:  # an evaluation error, a solver crash: a failed result
            solve_time += time.perf_counter() - t0
            return _failed(compiled, x, args, f"failed: {error}".splitlines()[0], solve_time,
                           t_start, iterations, seed)
        solve_time += time.perf_counter() - t0
        iterations += int(stats.get("iter_count", 0))
        x = np.asarray(sol["x"], dtype=float).reshape(-1)
        lam = (np.asarray(sol["lam_x"]).reshape(-1), np.asarray(sol["lam_g"]).reshape(-1))
        g = np.asarray(sol["g"], dtype=float).reshape(-1)
        return_status = str(stats.get("return_status", "unknown"))
        status = _IPOPT_STATUS.get(return_status, "failed")
        if return_status == STOPPED and stopped is not None:
            status = "abandoned"
        if not np.all(np.isfinite(x)):
            status = "failed"
        if status in SUCCESS:
            walk.append({"x": x, "lam_x": lam[0], "lam_g": lam[1]})
        dense = _dense_check(compiled, x, args)
        if (
            refine and status in SUCCESS and r and refinements < max_refinements
            and dense["violation"] > compiled.problem.tolerance
        ):
            if evaluators is None:  # the walk's small moves: the SQP's job (IPOPT's if not)
                evaluators = compiled.evaluators(args["p"])
            tol = compiled.problem.tolerance
            margin_lo += 1.5 * np.where(dense["dip_lo"] > tol, dense["dip_lo"], 0.0)
            margin_hi += 1.5 * np.where(dense["dip_hi"] > tol, dense["dip_hi"], 0.0)
            refinements += 1
            continue
        break
    objective = float(np.asarray(sol["f"]).reshape(-1)[0])
    result = _result(compiled, x, g, lam, args, stats, status, return_status, dense,
                     solve_time, t_start, iterations, refinements, seed, objective)
    result.extra["method"] = answered_by
    result.walk = walk
    if refine and method != "ipopt" and answered_by == method and not result.success:
        # The fast path never decides a failure: an answer of the fast method that the
        # back-off walk left violated between the samples is solved again by its
        # fallback, as one that did not converge is (measured: a subject at k = 800 N/m,
        # 13 337.57 and violated there by the interior point's path, solved by IPOPT's
        # at 12 799.30; no warm SQP re-solve of 40 seeded changes of the six-bar presets
        # ended so, the guard is for the one that does). Not without the walk
        # (``refine=False``), where such an answer is what was asked.
        by_cold = method == "sqp" and warm  # the re-solve's reference: cold, from its motion
        reference = solve(compiled, parameters, initial, boundary, duration,
                          refine=refine, max_refinements=max_refinements, seed=seed,
                          method=cold if by_cold else "ipopt", abandon_after=abandon_after)
        reference.solve_time_s += result.solve_time_s
        reference.total_time_s = time.perf_counter() - t_start
        reference.extra["fast_path"] = result.message
        return reference
    return result


def _sqp_solution(
    evaluators: Any, call: dict[str, Any], lam: tuple[np.ndarray, np.ndarray] | None
) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The SQP's answer in IPOPT's shape (solution, stats), or None if it did not
    converge (the caller then runs IPOPT from the same start)."""
    from sitstand.optimize.sqp import sqp

    x0 = np.asarray(call["x0"], dtype=float)
    m = len(call["lbg"])
    lam_x, lam_g = lam if lam is not None else (np.zeros(len(x0)), np.zeros(m))
    bounds = {k: np.asarray(call[k], dtype=float) for k in ("lbx", "ubx", "lbg", "ubg")}
    try:
        out = sqp(evaluators, x0, lam_x, lam_g, bounds)
    except Exception:  # noqa: BLE001 - the fast path never decides a failure: IPOPT does
        return None
    if not out.converged:
        return None
    return _in_ipopts_shape(out, "SQP_Converged", out.worst_violation, out.stationarity)


def _interior_solution(
    evaluators: Any, call: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The dense interior point's answer in IPOPT's shape (solution, stats), or None if
    it did not converge (the caller then runs IPOPT from the same start)."""
    from sitstand.optimize.interior import interior_point

    bounds = {k: np.asarray(call[k], dtype=float) for k in ("lbx", "ubx", "lbg", "ubg")}
    try:  # equality rows (none in these problems) raise: IPOPT then solves
        out = interior_point(evaluators, np.asarray(call["x0"], dtype=float), bounds)
    except Exception:  # noqa: BLE001 - the fast path never decides a failure: IPOPT does
        return None
    if not out.converged:
        return None
    worst = float(_violations(out.g, bounds["lbg"], bounds["ubg"]).max(initial=0.0))
    return _in_ipopts_shape(out, "Interior_Converged", worst, out.kkt_error)


def _in_ipopts_shape(out: Any, status: str, inf_pr: float,
                     inf_du: float) -> tuple[dict[str, Any], dict[str, Any]]:
    """A fast path's converged outcome as IPOPT's (solution, stats)."""
    sol = {"x": out.x, "f": out.f, "g": out.g, "lam_x": out.lam_x, "lam_g": out.lam_g}
    stats = {"iter_count": out.iterations, "return_status": status,
             "iterations": {"inf_pr": [inf_pr], "inf_du": [inf_du]}}
    return sol, stats


def _dense_check(compiled: Any, x: np.ndarray, args: dict[str, Any]) -> dict[str, Any]:
    """Largest violation of signal constraints and joint ranges on a dense uniform grid."""
    pr = compiled.problem
    s = pr.dense_times()  # dense_evaluation's
    r = compiled.n_per_sample
    per = compiled.rows.kind == RowKind.SIGNAL
    n_rows = int(per.sum())
    out: dict[str, Any] = {"violation": 0.0, "label": None, "time": None,
                           "dip_lo": np.zeros(n_rows), "dip_hi": np.zeros(n_rows)}
    try:
        if r:
            ev = compiled.dense_evaluation(x, args["p"])  # the audit's too
        else:  # no signal constraints: only the joint ranges, from the spline alone
            C, T, _ = compiled.decode(x, args["p"])
            ev = {"q": compiled._basis(s)[0] @ C, "t": s * T}
    except Exception:  # noqa: BLE001 - a model that cannot be evaluated is reported, not raised
        out["violation"] = np.inf
        out["label"] = "evaluation of the model on the dense grid"
        return out
    lo, hi = pr.joint_limits()
    vq = _violations(ev["q"], lo[None, :], hi[None, :])
    if vq.size and vq.max() > 0:
        i, j = np.unravel_index(np.argmax(vq), vq.shape)
        out.update(violation=float(vq[i, j]), label=f"{pr.coordinate_names()[j]} range",
                   time=float(ev["t"][i]))
    if r:
        lo_g = args["lbg"][per][:r][:, None]
        hi_g = args["ubg"][per][:r][:, None]
        G = ev["G"]
        with np.errstate(invalid="ignore"):
            v_lo = np.where(np.isnan(G), np.inf, np.maximum(lo_g - G, 0.0))
            v_hi = np.where(np.isnan(G), np.inf, np.maximum(G - hi_g, 0.0))
        sample_s = compiled.s[compiled.rows.sample[per][::r]]  # (Nc,) constrained samples
        out["dip_lo"] = _dips_by_sample(v_lo, s, sample_s)
        out["dip_hi"] = _dips_by_sample(v_hi, s, sample_s)
        v = np.maximum(v_lo, v_hi)
        c, i = np.unravel_index(np.argmax(v), v.shape)
        if v[c, i] > out["violation"]:
            label = compiled.rows.labels[compiled.rows.label[per][c]]
            out.update(violation=float(v[c, i]), label=label, time=float(ev["t"][i]))
    return out


def _dips_by_sample(v: np.ndarray, s_dense: np.ndarray, s_samples: np.ndarray) -> np.ndarray:
    """The deepest violation next to each constrained sample, per row, flattened.

    Args:
        v: (r, M) violations of each per-sample row on the dense times ``s_dense`` (M,).
        s_samples: (Nc,) sorted normalised times of the constrained samples.

    Returns:
        (r·Nc,) in the order of g's per-sample rows (row fastest): for row c and sample
        k, the largest ``v[c, j]`` over the dense times between samples k − 1 and k + 1
        (a dip before the first or after the last sample goes to that sample).
    """
    r, _ = v.shape
    Nc = len(s_samples)
    right = np.clip(np.searchsorted(s_samples, s_dense), 0, Nc - 1)  # first sample >= s
    left = np.clip(right - 1, 0, Nc - 1)
    dips = np.zeros((r, Nc))
    if not len(s_dense):
        return dips.reshape(-1, order="F")
    for side in (left, right):
        # side is non-decreasing: each sample's dense times are one contiguous run, so
        # one reduceat per side (np.maximum.at took 1 ms on 9 rows × 1 991 times).
        first = np.flatnonzero(np.concatenate([[True], side[1:] != side[:-1]]))
        owner = side[first]
        dips[:, owner] = np.maximum(dips[:, owner], np.maximum.reduceat(v, first, axis=1))
    return dips.reshape(-1, order="F")


def _result(
    compiled: Any, x: np.ndarray, g: np.ndarray, lam: Any, args: dict[str, Any],
    stats: dict[str, Any], status: str, return_status: str, dense: dict[str, Any],
    solve_time: float, t_start: float, iterations: int, refinements: int, seed: int | None,
    objective: float,
) -> SolveResult:
    rows = compiled.rows
    v_x = _violations(x, args["lbx"], args["ubx"])
    v_g = _violations(g, args["lbg"], args["ubg"])
    worst, worst_t = None, None
    v_samples = 0.0
    if v_x.size and v_x.max() > 0:
        v_samples = float(v_x.max())
        worst = "variable bounds"
    ev = compiled.evaluate(x, args["p"])
    if v_g.size and v_g.max() > v_samples:
        k = int(np.argmax(v_g))
        v_samples = float(v_g[k])
        worst = rows.labels[rows.label[k]]
        worst_t = float(ev["t"][rows.sample[k]]) if rows.sample[k] >= 0 else None
    v_dense = float(dense["violation"])
    if v_dense > v_samples:
        worst, worst_t = dense["label"], dense["time"]
    violation = max(v_samples, v_dense)
    tol = compiled.problem.tolerance
    if status in SUCCESS and v_dense > tol:
        status = "violated_between_samples"
    where = f" at t = {worst_t:.3f} s" if worst_t is not None else ""
    if status == "abandoned":
        message = (f"{status}: still far from feasible after {iterations} iterations "
                   f"({worst!r} violated by {violation:.3g}{where})")
    elif status == "infeasible" or (status not in SUCCESS and violation > tol and worst):
        message = f"{status}: {worst!r} cannot be met (violated by {violation:.3g}{where})"
    elif status == "violated_between_samples":
        message = f"{status}: {worst!r} violated by {v_dense:.3g} at t = {dense['time']:.3f} s"
    else:
        solver_name = "" if return_status.startswith(("SQP", "Interior")) else "IPOPT "
        message = f"{status}: {solver_name}{return_status}"
    terms = {}
    if len(compiled.integrand_names):
        T = ev["T"]
        values = T * (ev["L"] @ compiled.w)
        terms = {name: float(v) for name, v in zip(compiled.integrand_names, values)}
    it = stats.get("iterations", {}) or {}
    inf_pr = float(it["inf_pr"][-1]) if it.get("inf_pr") else float("nan")
    inf_du = float(it["inf_du"][-1]) if it.get("inf_du") else float("nan")
    C, T, z = compiled.decode(x, args["p"])
    return SolveResult(
        status=status, message=message, return_status=return_status, iterations=iterations,
        objective=objective, objective_terms=terms,
        constraint_violation=violation, violation_samples=v_samples, violation_dense=v_dense,
        worst_constraint=worst if violation > 0 else None,
        worst_time_s=worst_t if violation > 0 else None,
        primal_infeasibility=inf_pr, dual_infeasibility=inf_du,
        build_time_s=compiled.build_time_s, solve_time_s=solve_time,
        total_time_s=time.perf_counter() - t_start, refinements=refinements,
        x=x, lam_x=lam[0], lam_g=lam[1], duration=T, control_points=C,
        design={d.name: float(z[i]) for i, d in enumerate(compiled.problem.design)},
        time=ev["t"], q=ev["q"], qd=ev["qd"], qdd=ev["qdd"], signals=ev["signals"],
        segments=compiled.problem.segments, seed=seed,
    )


def _failed(
    compiled: Any, x: np.ndarray, args: dict[str, Any], message: str, solve_time: float,
    t_start: float, iterations: int, seed: int | None,
) -> SolveResult:
    C, T, z = compiled.decode(x, args["p"])
    nan = float("nan")
    blank = np.full((len(compiled.s), compiled.n), nan)
    design = {d.name: float(z[i]) for i, d in enumerate(compiled.problem.design)}
    return SolveResult(
        status="failed", message=message, return_status="exception", iterations=iterations,
        objective=nan, objective_terms={}, constraint_violation=nan, violation_samples=nan,
        violation_dense=nan, worst_constraint=None, worst_time_s=None,
        primal_infeasibility=nan, dual_infeasibility=nan, build_time_s=compiled.build_time_s,
        solve_time_s=solve_time, total_time_s=time.perf_counter() - t_start, refinements=0,
        x=x, lam_x=np.zeros_like(x), lam_g=np.zeros(len(args["lbg"])), duration=T,
        control_points=C, design=design, time=compiled.s * T, q=blank, qd=blank.copy(),
        qdd=blank.copy(), signals={}, segments=compiled.problem.segments, seed=seed,
    )
