"""The unaided study problem (3R, 8 segments, 100 samples, T = 2 s, dynamic effort).

Targets (issue 4), side by side in one run: one solve after building ≤ 5 ms median;
building ≤ 0.5 s; ≥ 50 times faster than the SLSQP finite-difference baseline; a
20-start multistart < 1 s on 2 cores. The machine is shared: medians of many solves,
with the minimum beside them.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
sys.path.insert(0, str(Path(__file__).parent))
from baseline_slsqp import solve_slsqp_nlp, solve_slsqp_study  # noqa: E402
from optimize_human import LOWER, STUDY_BOUNDARY, UPPER, human_signals, study_problem  # noqa: E402

from sitstand.body.human import Subject, human_chain, three_link_body  # noqa: E402
from sitstand.dynamics.compiled import InverseDynamics  # noqa: E402
from sitstand.optimize.multistart import multistart  # noqa: E402
from sitstand.optimize.nlp import build  # noqa: E402

REPEATS = 60


def _solves(compiled, repeats: int = REPEATS, **kwargs) -> np.ndarray:
    compiled.solve(**kwargs)
    return np.array([compiled.solve(**kwargs).total_time_s for _ in range(repeats)])


def run() -> list[tuple[str, float, str]]:
    rows: list[tuple[str, float, str]] = []
    problem = study_problem(bounded=True)

    # Builds: without C, C from a cold cache, C from the cache.
    start = time.perf_counter()
    plain = build(problem)
    rows.append(("build, structured derivatives, no JIT", time.perf_counter() - start, "s"))
    previous = os.environ.get("SITSTAND_CACHE")
    with tempfile.TemporaryDirectory() as cache:
        os.environ["SITSTAND_CACHE"] = cache
        start = time.perf_counter()
        build(problem, jit=True)
        rows.append(("build, JIT, cold cache (C compiled)", time.perf_counter() - start, "s"))
        start = time.perf_counter()
        fast = build(problem, jit=True)
        cached_build = time.perf_counter() - start
        rows.append(("build, JIT, cached C (target <= 0.5 s)", cached_build, "s"))
        fast.solve()
    if previous is None:
        os.environ.pop("SITSTAND_CACHE", None)
    else:
        os.environ["SITSTAND_CACHE"] = previous

    # One solve from the default start, after building.
    result = fast.solve()
    times = _solves(fast)
    solve_median = float(np.median(times))
    rows.append(("solve, JIT, median (target <= 5 ms)", solve_median * 1e3, "ms"))
    rows.append(("solve, JIT, min", float(times.min()) * 1e3, "ms"))
    rows.append(("  of which IPOPT (last solve)", result.solve_time_s * 1e3, "ms"))
    rows.append(("IPOPT iterations", float(result.iterations), ""))
    rows.append(("dynamic effort at the optimum", result.objective, "N^2 m^2 s"))
    rows.append(("IPOPT dual infeasibility at the optimum", result.dual_infeasibility, ""))
    rows.append(("solve, no JIT, median", float(np.median(_solves(plain, 20))) * 1e3, "ms"))
    expanded = build(problem, mode="expand")
    rows.append(("solve, CasADi's own derivatives (expand), no JIT, median",
                 float(np.median(_solves(expanded, 10))) * 1e3, "ms"))

    # With constraints switched on (knee torque limit active, vertical GRF, CoM window).
    from sitstand.optimize import constraints as K

    switched_on = [
        K.torque_limits(lower=[None, -200, None], upper=[None, 200, None]),
        K.nonnegative("grf", 1), K.window("com", 0, -0.05, 0.20),
    ]
    for stride in (1, 4):
        constrained = build(study_problem(bounded=True, constraints=switched_on,
                                          constraint_stride=stride), jit=True)
        last = constrained.solve()
        where = "each sample" if stride == 1 else f"every {stride}th sample"
        rows.append((f"solve, knee/GRF/CoM constraints at {where}, median",
                     float(np.median(_solves(constrained, 10))) * 1e3, "ms"))
        rows.append(("  iterations (all re-solves), dense violation",
                     float(last.iterations), f"it, {last.violation_dense:.1e}"))

    # A new subject without rebuilding, warm-started from the previous optimum.
    _, heavy = human_signals(Subject(mass_kg=95.0, height_m=1.85))
    warm = _solves(fast, 30, parameters=heavy, initial=result, warm_start=True)
    rows.append(("re-solve, new subject (95 kg), warm start, median", float(np.median(warm)) * 1e3,
                 "ms"))

    # The study's approach: SLSQP with finite-difference gradients, same run.
    inverse = InverseDynamics.build(human_chain(three_link_body(Subject())), jit=False)
    study = solve_slsqp_study(inverse, STUDY_BOUNDARY.q_start, STUDY_BOUNDARY.q_end,
                              STUDY_BOUNDARY.qd_start, np.zeros(3), LOWER, UPPER)
    rows.append(("SLSQP+FD, study formulation (33 points, 12 equalities)", study.time_s, "s"))
    rows.append(("  its objective / ours - 1", study.objective / result.objective - 1, ""))
    rows.append(("  speed-up of one solve (target >= 50)", study.time_s / solve_median, "x"))
    same = solve_slsqp_nlp(fast)
    rows.append(("SLSQP+FD on the engine's own compiled NLP (21 points)", same.time_s, "s"))
    rows.append(("  its objective / ours - 1", same.objective / result.objective - 1, ""))
    rows.append(("  speed-up of one solve", same.time_s / solve_median, "x"))

    # Multistart: 20 seeded random starts within the joint ranges.
    for processes in (2, 1):
        runs = multistart(fast, starts=20, seed=0, processes=processes)
        label = f"multistart 20 starts, {processes} process{'es' if processes > 1 else ''}"
        rows.append((label + (" (target < 1 s)" if processes == 2 else ""), runs.wall_time_s, "s"))
        if processes == 2:
            rows.append(("  successful starts", float(runs.successes), ""))
            rows.append(("  distinct local optima", float(len(runs.optima)), ""))
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"{label:<64} {value:>12.4g} {unit}")
