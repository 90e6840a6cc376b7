"""Sweeps on Dask: cases per second on this machine's cores, all overhead included.

Each figure comes from a real ``run_sweep`` into a fresh folder: expansion and checks,
starting a LocalCluster (one process per core, one thread each), building each worker's
problem, solving, journaling, compacting to Parquet. "compute" rates count from the
first submission to the last result (no cluster start). The per-case cost on the
cluster (core-seconds per case: workers × compute time / cases) is set against a single
solve of the same kind of case in this process, measured in the same run, so the cost
of distribution shows as a ratio.

Targets (issue 8): unaided ≥ 20 cases/s on 2 cores (aim 40), aided ≥ 4 cases/s,
1,000 unaided cases in under a minute.
"""

from __future__ import annotations

import statistics
import tempfile
import time
import tomllib
from pathlib import Path

from sitstand.batch.cases import expand
from sitstand.batch.run import default_workers, run_sweep, solve_case
from sitstand.batch.spec import parse_spec
from sitstand.batch.store import read_journal

SPEC = """
scenario = "{scenario}"
sampling = "latin-hypercube"
cases = {cases}
seed = 1
[set]
starts = {starts}
[[vary]]
key = "subject.mass_kg"
range = [50.0, 110.0]
[[vary]]
key = "subject.height_m"
range = [1.5, 1.95]
[[vary]]
key = "subject.sex"
values = ["male", "female"]
"""


def _spec(scenario: str, cases: int, starts: int):
    text = SPEC.format(scenario=scenario, cases=cases, starts=starts)
    return parse_spec(tomllib.loads(text), source=f"bench-{scenario}.toml", text=text)


def _single(scenario: str, starts: int, repeats: int) -> float:
    """Median wall time of one warm in-process solve of a case (its cache built first)."""
    cases = expand(_spec(scenario, repeats + 1, starts)).cases
    cache: dict = {}
    solve_case(cases[0].scenario, cache=cache)  # build
    times = []
    for c in cases[1:]:
        t = time.perf_counter()
        solve_case(c.scenario, representative=cases[0].scenario, cache=cache)
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def _sweep(scenario: str, cases: int, starts: int, workers: int):
    """(report, median seconds of a case inside a worker, as the journal recorded it)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = run_sweep(
            _spec(scenario, cases, starts), Path(tmp) / "out", workers=workers, progress=False
        )
        rows, _, _ = read_journal(Path(tmp) / "out" / "journal.jsonl")
    assert report.ran == cases, report
    return report, statistics.median(r["seconds"] for r in rows.values())


def run() -> list[tuple[str, float, str]]:
    workers = min(2, default_workers())
    rows: list[tuple[str, float, str]] = [("workers (LocalCluster processes)", workers, "")]
    for scenario, starts, cases in (
        ("unaided", 1, 1000),
        ("unaided", 8, 200),
        ("aided", 1, 40),
    ):
        single = _single(scenario, starts, repeats=5 if scenario == "aided" else 20)
        r, in_worker = _sweep(scenario, cases, starts, workers)
        per_case = workers * r.compute_s / cases
        tag = f"{scenario}, {starts} start{'s' if starts > 1 else ''}"
        rows += [
            (f"{tag}: {cases} cases, total wall (incl. cluster start)", r.elapsed_s, "s"),
            (f"{tag}: cases/s, all overhead included", cases / r.elapsed_s, "1/s"),
            (f"{tag}: cases/s, compute (first submit to last row)", cases / r.compute_s, "1/s"),
            (f"{tag}: single in-process solve of a case", single * 1e3, "ms"),
            (f"{tag}: per-case core time on the cluster", per_case * 1e3, "ms"),
            (f"{tag}: median case inside a worker (solve only)", in_worker * 1e3, "ms"),
            (f"{tag}: per-case cost / single solve", per_case / single, "x"),
        ]
        if scenario == "unaided" and starts == 1:
            rows.append(
                (f"{tag}: 1000 cases in (target < 60 s)", r.elapsed_s * 1000 / cases, "s")
            )
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"  {label:<64} {value:>12.4g} {unit}")
