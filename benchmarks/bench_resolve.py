"""Warm re-solves (issue 14): ``Predictor.resolve(scenario, previous)`` after a small change.

Targets (issue 14): ≤ 10 ms median for aided-spring, ≤ 1.5 ms for unaided, the whole call
(the warm solve, the audit, the trajectory and the summary). Measured: the median over
the changes mass ±5 %, stature ±3 %, a joint's strength ±10 %, and for the device
stiffness ±10 % and ground point ±2 cm, each a re-solve from the nominal prediction;
beside it, in the same run, a cold one-start ``predict`` of the same changed scenarios
(the baseline) and the re-solves' iterations. Beside the median, the median of the
changes that move the solution (a uniform change of mass leaves the unaided optimum
where it is, and the knee's strength binds in neither preset: those re-solves are the
call's bookkeeping alone) and the slowest change (a fallback to the cold solve).

Same optimum (issue 14: "compare like with like"): a re-solve follows the previous
optimum, so its reference is a cold IPOPT solve of the changed scenario from the same
starting motion (the nominal prediction's, on the same problem, back-off walk included),
to 1e-6 relative. How often that is also the best a cold one-start ``predict`` finds
(its default start and the relaxed problem's optima) is counted beside it: the
co-design has several local optima, and a change can make another one the best.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from sitstand.scenarios.predict import _motion, _numbers, prepare, solve_method
from sitstand.scenarios.scenario import load_scenario


def _changes(sc):
    s = sc.subject
    out = []
    for f in (0.95, 1.05):
        out.append(sc.with_subject(replace(s, mass_kg=s.mass_kg * f)))
    for f in (0.97, 1.03):
        out.append(sc.with_subject(replace(s, height_m=s.height_m * f)))
    for f in (0.9, 1.1):
        out.append(sc.with_subject(replace(s, strength={"knee": f})))
    if sc.device is not None:
        d = sc.device
        for f in (0.9, 1.1):
            out.append(replace(sc, device=replace(d, stiffness_N_m=d.stiffness_N_m * f)))
        for dx in (-0.02, 0.02):
            out.append(replace(sc, device=replace(d, ground_x_m=d.ground_x_m + dx)))
    return out


def _measure(sc):
    predictor = prepare(sc)
    nominal = predictor.predict(starts=1, processes=1)
    predictor.resolve(sc, nominal)  # the warm solver's first build is not a re-solve
    rows = nominal.summary["solver"]["feet_contact_rows"]
    problem = predictor.relaxed if rows == "relaxed" else predictor
    warm, cold, iterations, moved, same, best, by_sqp = [], [], [], [], 0, 0, 0
    for changed in _changes(sc):
        start = time.perf_counter()
        p = predictor.resolve(changed, nominal)
        warm.append(time.perf_counter() - start)
        iterations.append(p.best.iterations)
        moved.append(float(np.abs(p.best.x - nominal.best.x).max()) > 1e-6)
        by_sqp += int(p.best.extra.get("method") == "sqp")
        start = time.perf_counter()
        c = predictor.predict(changed, starts=1, processes=1)
        cold.append(time.perf_counter() - start)
        # like with like: the cold solve from the same motion, by the scenario's method
        alike = problem.compiled.solve(initial=_motion(nominal.best),
                                       method=solve_method(changed, problem.compiled),
                                       **_numbers(changed))
        same += int(_equal(p.best.objective, alike.objective))
        best += int(_equal(p.best.objective, c.best.objective))
    # The changes that move the solution: a uniform change of mass scales every torque
    # by the same factor (the unaided optimum stays: no SQP iteration), and a knee
    # strength the rise does not reach is no constraint.
    moving = [w for w, m in zip(warm, moved) if m] or [float("nan")]
    return (statistics.median(warm), statistics.median(moving), len(moving), max(warm),
            statistics.median(cold), statistics.median(iterations), same, best, len(warm),
            by_sqp)


def _equal(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-6 * abs(b)


def run() -> list[tuple[str, float, str]]:
    rows = []
    spring = load_scenario("aided-spring")
    spring = replace(spring, device=replace(spring.device, ground_x_range_m=None,
                                            stiffness_N_m=800.0))
    for name, sc, target in (("unaided", load_scenario("unaided"), 1.5),
                             ("aided-spring (k, ground fixed)", spring, 10.0)):
        warm, moving, n_moving, slowest, cold, its, same, best, n, by_sqp = _measure(sc)
        rows += [
            (f"{name}: resolve, median of {n} changes (whole call)", warm * 1e3, "ms"),
            (f"{name}: resolve, median of the {n_moving} that move the solution",
             moving * 1e3, "ms"),
            (f"{name}: resolve, the slowest of the {n}", slowest * 1e3, "ms"),
            (f"{name}: (baseline) predict starts=1, same changes", cold * 1e3, "ms"),
            (f"{name}: resolve / predict", warm / cold, "×"),
            (f"{name}: resolve iterations (SQP or IPOPT), median", its, ""),
            (f"{name}: resolves answered by the SQP", by_sqp, f"of {n}"),
            (f"{name}: resolves at the cold solve's optimum from the same motion (1e-6)",
             same, f"of {n}"),
            (f"{name}: resolves at the best optimum of predict starts=1 (1e-6)", best,
             f"of {n}"),
            (f"{name}: target", target, "ms"),
        ]
    return rows
