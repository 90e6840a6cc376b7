"""Sit-to-stand predictions (issue 5): one solve of each preset after building, the aided
preset's whole multistart prediction, and the ``sitstand compare`` command end to end.

Targets (issue 14's, which tightened issue 5's 5 ms, 50 ms and 10 s): unaided one solve
≤ 2.5 ms median after build; aided and aided-spring ≤ 30 ms median after build;
``sitstand compare`` end to end (Python start-up, build, solves, results folder) ≤ 2.5 s
with the compiled-C cache warm and ≤ 5 s with it empty. ``compare`` is measured twice:
with the compiled-C cache as it is (warm after a first run on this machine) and with an
empty cache (a new machine).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

from sitstand.optimize import SolveResult
from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import Scenario, load_scenario


def _median_solve(scenario: Scenario, repeats: int,
                  method: str = "ipopt") -> tuple[float, float, SolveResult]:
    """The full problem's solve from the default start, median of ``repeats``, by
    ``method`` (``solve``'s); its build time; the last result."""
    start = time.perf_counter()
    predictor = prepare(scenario)
    build = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        result = predictor.compiled.solve(method=method)
        times.append(result.solve_time_s)
    return statistics.median(times), build, result


def _floor(name: str, repeats: int) -> list[tuple[str, float, str]]:
    """An IPOPT solve of this NLP started at its own optimum, and one iteration's cost.

    Started at the primal optimum (no multipliers, as any cold start), IPOPT still takes
    its barrier iterations: on the spring problem a handful; on the study's model more
    than from the default start, as pushing the start into the interior loses the
    active set. The cost of an iteration is split into the exact Hessian and IPOPT's own
    work (mostly MUMPS on the KKT system, which grows with the constraint rows).
    """
    compiled = prepare(load_scenario(name)).compiled
    optimum = compiled.solve(refine=False)  # the optimum of this very NLP (no back-off)
    times = []
    for _ in range(repeats):
        again = compiled.solve(initial=optimum, refine=False)
        times.append(again.solve_time_s)
    stats = compiled.solver.stats()
    calls = max(int(stats["n_call_nlp_hess_l"]), 1)
    hessian = stats["t_wall_nlp_hess_l"] / calls
    functions = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp_"))
    own = (again.solve_time_s - functions) / max(int(stats["iter_count"]), 1)
    return [
        (f"{name}: re-solve from its own optimum, median ({again.iterations} iterations)",
         statistics.median(times) * 1e3, "ms"),
        (f"{name}: per iteration, exact Hessian", hessian * 1e3, "ms"),
        (f"{name}: per iteration, IPOPT's own work (KKT, {len(compiled.rows.kind)} rows)",
         own * 1e3, "ms"),
    ]


def _multistart(name: str) -> list[tuple[str, float, str]]:
    """A preset's whole prediction (its 8 starts on 2 processes) by ``auto`` against
    IPOPT alone in the same run: for the pushing device, the dense interior point,
    which restores its random starts' feasibility first (``InteriorOptions.
    restoration``), where IPOPT took 240-380 iterations from each."""
    sc = load_scenario(name)
    predictor = prepare(sc)
    walls, best = {}, {}
    for solver in ("auto", "ipopt"):
        start = time.perf_counter()
        prediction = predictor.predict(replace(sc, solver=solver), processes=2)
        walls[solver] = time.perf_counter() - start
        best[solver] = prediction.best.objective
    return [
        (f"{name}: predict, {sc.starts} starts on 2 processes, auto (wall)", walls["auto"], "s"),
        (f"{name}: (baseline) the same by IPOPT alone", walls["ipopt"], "s"),
        (f"{name}: auto / IPOPT", walls["auto"] / walls["ipopt"], "×"),
        (f"{name}: auto's best objective against IPOPT's",
         abs(best["auto"] / best["ipopt"] - 1.0), "rel"),
    ]


def _compare_wall(cache: str | None) -> float:
    env = dict(os.environ)
    if cache is not None:
        env["SITSTAND_CACHE"] = cache
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-c",
                "from sitstand.cli import main; main()",
                "compare",
                "--out",
                os.path.join(out, "c"),
                "--quiet",
            ],
            check=True,
            env=env,
            capture_output=True,
        )
        return time.perf_counter() - start


def run() -> list[tuple[str, float, str]]:
    rows = []
    objectives = {}
    for name, repeats, target in (
        ("unaided", 21, 2.5),
        ("aided", 7, 30.0),
        ("aided-spring", 7, 30.0),
    ):
        median, build, result = _median_solve(load_scenario(name), repeats)
        objectives[name] = result.objective
        rows.append((f"{name}: one solve after build, median ({result.iterations} iterations)",
                     median * 1e3, "ms"))
        rows.append((f"{name}: target", target, "ms"))
        rows.append((f"{name}: build (compiled-C cache as it is)", build, "s"))
    # What a prediction solves first: the problem with the feet's rows left out (and
    # checked on the dense grid after); for the unaided rise the answer.
    unaided = prepare(load_scenario("unaided")).relaxed
    assert unaided is not None
    times = [unaided.compiled.solve().solve_time_s for _ in range(21)]
    rows.append(("unaided: one solve of the relaxed problem (feet rows checked after), median",
                 statistics.median(times) * 1e3, "ms"))
    # The full problem (its feet's rows imposed) is solved where the relaxed answer fails
    # its audit or strength rows bind: "auto" gives it the dense interior point.
    median, _, result = _median_solve(load_scenario("unaided"), 21, "interior")
    rows.append(("unaided: one solve of the full problem by the dense interior point "
                 f"(auto's), median ({result.iterations} iterations, answered by "
                 f"{result.extra['method']})", median * 1e3, "ms"))
    rows.append(("unaided: the interior point's objective against IPOPT's",
                 abs(result.objective / objectives["unaided"] - 1.0), "rel"))
    for name in ("aided", "aided-spring"):
        # The default path of the six-bar (scenario solver "auto"): the dense interior
        # point, IPOPT where it does not converge; the same optimum (to 1e-6).
        median, _, result = _median_solve(load_scenario(name), 7, "interior")
        rows.append((f"{name}: one solve by the dense interior point, median "
                     f"({result.iterations} iterations, answered by "
                     f"{result.extra['method']})", median * 1e3, "ms"))
        rows.append((f"{name}: the interior point's objective against IPOPT's",
                     abs(result.objective / objectives[name] - 1.0), "rel"))
        rows += _floor(name, 5)
        # Fewer constraint rows: cheaper iterations, at the price of a larger back-off.
        strided = replace(load_scenario(name), constraint_stride=4)
        median, _, result = _median_solve(strided, 7)
        rows.append((f"{name}, constraint_stride = 4: one solve, median "
                     f"({result.iterations} iterations)", median * 1e3, "ms"))
        rows.append((f"{name}, constraint_stride = 4: objective against stride 1",
                     100.0 * (result.objective / objectives[name] - 1.0), "%"))
    rows += _multistart("aided")
    rows.append(("sitstand compare end to end, cache as it is", _compare_wall(None), "s"))
    with tempfile.TemporaryDirectory() as empty:
        rows.append(
            ("sitstand compare end to end, empty compiled-C cache", _compare_wall(empty), "s")
        )
    rows.append(("sitstand compare target, warm cache", 2.5, "s"))
    rows.append(("sitstand compare target, empty cache", 5.0, "s"))
    return rows
