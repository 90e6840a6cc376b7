"""Sit-to-stand predictions (issue 5): one solve of each preset after building, and the
``sitstand compare`` command end to end.

Targets: unaided one solve ≤ 5 ms median after build; aided and aided-spring ≤ 50 ms
median after build; ``sitstand compare`` end to end, cold (Python start-up, build,
solves, results folder) ≤ 10 s. "Cold" is measured twice: with the compiled-C cache as
it is (warm after a first run on this machine) and with an empty cache (a new machine).
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import load_scenario


def _median_solve(name: str, repeats: int) -> tuple[float, float, int]:
    start = time.perf_counter()
    predictor = prepare(load_scenario(name))
    build = time.perf_counter() - start
    times, iterations = [], 0
    for _ in range(repeats):
        result = predictor.compiled.solve()
        times.append(result.solve_time_s)
        iterations = result.iterations
    return statistics.median(times), build, iterations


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
    for name, repeats, target in (
        ("unaided", 21, 5.0),
        ("aided", 7, 50.0),
        ("aided-spring", 7, 50.0),
    ):
        median, build, iterations = _median_solve(name, repeats)
        rows.append(
            (f"{name}: one solve after build, median ({iterations} iterations)", median * 1e3, "ms")
        )
        rows.append((f"{name}: target", target, "ms"))
        rows.append((f"{name}: build (compiled-C cache as it is)", build, "s"))
    rows.append(("sitstand compare end to end, cache as it is", _compare_wall(None), "s"))
    with tempfile.TemporaryDirectory() as empty:
        rows.append(
            ("sitstand compare end to end, empty compiled-C cache", _compare_wall(empty), "s")
        )
    rows.append(("sitstand compare target", 10.0, "s"))
    return rows
