"""Seeded multistart: the solver is local, so search from several random starts.

The study (section 3.3.1) chose "more than five sets of random starting points" for each
boundary condition. Here the starts are random control points within the joint ranges
(and a random duration and design within their bounds), drawn from one seeded generator
in the parent process, so the set of starts, and therefore the result, does not depend
on how many processes solve them.

Parallel solving forks worker processes that inherit the built problem (nothing is
rebuilt or pickled but the starts and the results); ``processes=1`` solves in-process.
"""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.solve import SolveResult, initial_x, needs_sqp, solve


@dataclass
class Optimum:
    """A distinct local optimum: its best result and which starts reached it."""

    result: SolveResult
    members: list[SolveResult] = field(default_factory=list)
    """Every result that reached it (``result`` first), in the order of their objectives."""

    @property
    def starts(self) -> list[int]:
        """The seeds of the starts that reached it (−1: the default start)."""
        return [r.seed if r.seed is not None else -1 for r in self.members]

    @property
    def count(self) -> int:
        return len(self.members)


@dataclass
class MultistartResult:
    """All results of a multistart, the best, and the distinct local optima.

    Attributes:
        best: the successful result with the least objective (None if none succeeded).
        optima: distinct local optima, best first.
        results: every start's result, in the order of the starts.
        starts: the starting points x0 (n_starts, n_x).
        wall_time_s: the whole multistart, s.
        processes: how many processes solved.
    """

    best: SolveResult | None
    optima: list[Optimum]
    results: list[SolveResult]
    starts: np.ndarray
    wall_time_s: float
    processes: int

    @property
    def successes(self) -> int:
        return sum(r.success for r in self.results)


def random_starts(
    compiled: Any,
    count: int,
    seed: int = 0,
    spread: float = 1.0,
    args: dict[str, Any] | None = None,
    random_design: bool = True,
) -> np.ndarray:
    """``count`` random starting points x0 (count, n_x), reproducible from ``seed``.

    Free control points are drawn uniformly in the joint ranges and mixed with the
    straight-line guess: ``x = line + spread · (uniform − line)`` (``spread = 1``: uniform
    in the ranges; smaller: closer to the straight line). Where a range is unbounded, a
    normal perturbation of ``spread`` times the joint's travel (at least 1) is used.
    The design variables are drawn uniformly in their bounds, or with ``random_design =
    False`` kept at their initial values (the default start's); their draws are made
    either way, so that a start's motion does not depend on it.
    """
    if count < 1:
        raise InputError(f"starts: must be >= 1, got {count}")
    if not (0 < spread <= 1):
        raise InputError(f"spread: must be within (0, 1], got {spread}")
    args = compiled.arguments() if args is None else args
    pr = compiled.problem
    lo, hi = pr.joint_limits()
    sp = compiled.spline
    dur = args["duration"]
    line = sp.initial_guess(args["bc"], float(args["T0"]), lo, hi)  # (n_free, n)
    start = args["bc"].get(("start", 0), np.zeros(compiled.n))
    end = args["bc"].get(("end", 0), start)
    travel = np.maximum(np.abs(np.asarray(end) - np.asarray(start)), 1.0)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        u = rng.uniform(size=line.shape)
        bounded = np.isfinite(lo) & np.isfinite(hi)
        box = np.where(bounded, np.where(bounded, lo, 0) + u * np.where(bounded, hi - lo, 0),
                       np.nan)
        normal = line + spread * travel[None, :] * rng.standard_normal(line.shape)
        free = np.where(np.isnan(box), normal, line + spread * (np.nan_to_num(box) - line))
        T = float(rng.uniform(dur.lower, dur.upper)) if compiled.free_T else float(args["T0"])
        z = np.array([rng.uniform(d.lower, d.upper) for d in pr.design])
        if not random_design:
            z = np.array([d.start for d in pr.design])
        x = compiled.encode(free, T, z)
        out.append(np.clip(x, args["lbx"], args["ubx"]))
    return np.array(out)


Start = tuple[int | None, np.ndarray, str | None]
"""One start of :func:`solve_starts`: ``(seed, x0, label)``. ``seed`` is recorded in the
result (None or negative: not a random start); ``label`` goes to its ``extra["start"]``.
A random start may be abandoned (:func:`solve_starts`' ``abandon_after``), the others
never."""

_WORKER: dict[str, Any] = {}


def _solve_one(job: Start) -> SolveResult:
    seed, x0, label = job
    kwargs = _WORKER["kwargs"]
    seeded = seed is not None and seed >= 0
    result = solve(_WORKER["compiled"], initial=x0, seed=seed,
                   abandon_after=_WORKER["abandon_after"] if seeded else None, **kwargs)
    if label is not None:
        result.extra["start"] = label
    return result


def solve_starts(
    compiled: Any, jobs: list[Start], processes: int = 2, abandon_after: int | None = None,
    **numbers: Any,
) -> tuple[list[SolveResult], int]:
    """Solve from each start, side by side in ``processes`` forked workers (1, or in a
    daemonic process, which may not fork: in this process, one after the other).

    Each solve is independent of the others and of where it runs, so the results, in the
    order of ``jobs``, do not depend on ``processes``.

    Args:
        abandon_after: a random start's IPOPT solve stops if it is still far from
            feasible at this iteration or a later check (:mod:`sitstand.optimize.abandon`;
            predictions: the hands on a support). None: never.
        numbers: ``parameters``, ``boundary``, ``duration``, as in
            :func:`~sitstand.optimize.solve.solve`.

    Returns:
        ``(results, processes used)``.
    """
    if processes < 1:
        raise InputError(f"processes: must be >= 1, got {processes}")
    _WORKER.update(compiled=compiled, kwargs=numbers, abandon_after=abandon_after)
    used = min(processes, len(jobs))
    try:
        if (used <= 1 or "fork" not in multiprocessing.get_all_start_methods()
                or multiprocessing.current_process().daemon):
            return [_solve_one(job) for job in jobs], 1
        if needs_sqp(compiled, numbers.get("method", "ipopt")):
            # Loaded here once, not in each worker, which would import it again (5 ms
            # apiece since the solvers' linear algebra is NumPy's, optimize.dense; 0.2 s
            # when it loaded SciPy's linalg). Where no worker uses it, not at all.
            import sitstand.optimize.sqp  # noqa: F401
        context = multiprocessing.get_context("fork")
        with context.Pool(used) as pool:
            return pool.map(_solve_one, jobs, chunksize=1), used
    finally:
        _WORKER.clear()


def multistart(
    compiled: Any,
    starts: int = 20,
    seed: int = 0,
    processes: int = 2,
    spread: float = 1.0,
    parameters: Any = None,
    boundary: Any = None,
    duration: Any = None,
    include_default: bool = False,
    x_tolerance: float = 1e-3,
    f_tolerance: float = 1e-6,
) -> MultistartResult:
    """Solve from ``starts`` seeded random starts; return the best and the distinct optima.

    Args:
        compiled: a built problem.
        starts: number of random starts.
        seed: seed of the generator of the starts (same seed, same result).
        processes: worker processes (forked; 1 = in this process).
        spread: see :func:`random_starts`.
        parameters: as in :func:`~sitstand.optimize.solve.solve`.
        boundary: as in :func:`~sitstand.optimize.solve.solve`.
        duration: as in :func:`~sitstand.optimize.solve.solve`.
        include_default: also solve from the default straight-line start (index −1).
        x_tolerance: two optima are the same if their control points differ by at most
            this (rad or m) and ...
        f_tolerance: ... their objectives by at most this, relative.

    Raises:
        InputError: input visible before solving (as in ``solve``).
    """
    t0 = time.perf_counter()
    if processes < 1:
        raise InputError(f"processes: must be >= 1, got {processes}")
    args = compiled.arguments(parameters, boundary, duration)
    x_starts = random_starts(compiled, starts, seed, spread, args)
    jobs: list[Start] = [(k, x0, None) for k, x0 in enumerate(x_starts)]
    if include_default:
        jobs.insert(0, (-1, initial_x(compiled, None, args), None))
    results, used = solve_starts(compiled, jobs, processes, parameters=parameters,
                                 boundary=boundary, duration=duration)
    optima = distinct_optima(results, x_tolerance, f_tolerance)
    best = optima[0].result if optima else None
    return MultistartResult(best, optima, results, np.array([j[1] for j in jobs]),
                            time.perf_counter() - t0, used)


def distinct_optima(
    results: list[SolveResult], x_tolerance: float = 1e-3, f_tolerance: float = 1e-6
) -> list[Optimum]:
    """Group successful results into distinct optima (best first)."""
    ok = sorted((r for r in results if r.success), key=lambda r: r.objective)
    optima: list[Optimum] = []
    for r in ok:
        for o in optima:
            ref = o.result
            same_f = abs(r.objective - ref.objective) <= f_tolerance * max(1.0, abs(ref.objective))
            same_x = (
                r.control_points.shape == ref.control_points.shape
                and float(np.max(np.abs(r.control_points - ref.control_points))) <= x_tolerance
                and abs(r.duration - ref.duration) <= x_tolerance
            )
            if same_f and same_x:
                o.members.append(r)
                break
        else:
            optima.append(Optimum(r, [r]))
    return optima
