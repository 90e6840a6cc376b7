"""Sweeps on Dask: cases per second on this machine's cores, all overhead included.

Each figure comes from a real ``run_sweep`` into a fresh folder: expansion and checks,
starting a LocalCluster (one process per core, one thread each), building each worker's
problem, solving, journaling, compacting to Parquet. "compute" rates count from the
first submission to the last result (no cluster start). The per-case cost on the
cluster (core-seconds per case: workers × compute time / cases) is set against the mean
in-process time of the *same* cases (every k-th case of the sweep, with the sweep's
representative, solved one by one in this process after the sweep), so the cost of
distribution shows as a ratio; "same case, inside a worker / in-process" is the median
over those cases of the journal's solve time against this process's. The journal's case
times add up to the cluster's core time within 2–3 % (measured December 25): what the
ratio adds is each worker's first case (its builds, 1.0–1.8 s a worker on the
aided-spring sweep) and the two cores' contention; "the first cases left out" gives the
steady state.

Targets (issue 8): unaided ≥ 20 cases/s on 2 cores (aim 40), aided ≥ 4 cases/s,
1,000 unaided cases in under a minute. Issue 14: unaided 8 starts ≥ 40 cases/s,
aided-spring 1 start ≥ 25 cases/s, per-case cost ≤ 1.2× in-process.
"""

from __future__ import annotations

import statistics
import tempfile
import time
import tomllib
from pathlib import Path

from sitstand.batch.cases import expand
from sitstand.batch.run import default_workers, representatives, run_sweep, solve_case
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
range = [1.5, {height_max}]
[[vary]]
key = "subject.sex"
values = ["male", "female"]
"""


def _spec(scenario: str, cases: int, starts: int):
    # the spring device cannot reach its ground point from the tallest standing poses
    height_max = 1.85 if scenario.startswith("aided") else 1.95
    text = SPEC.format(scenario=scenario, cases=cases, starts=starts, height_max=height_max)
    return parse_spec(tomllib.loads(text), source=f"bench-{scenario}.toml", text=text)


def _single(spec, rows: dict, count: int) -> tuple[float, float]:
    """(mean in-process seconds, median of in-worker / in-process) over ``count`` cases
    of the sweep, evenly spaced, each solved with the sweep's representative."""
    expansion = expand(spec)
    cases, reps = expansion.cases, representatives(expansion.cases)
    cache: dict = {}
    solve_case(reps[0], cache=cache)  # build
    step = max(1, len(cases) // count)
    times, ratios = [], []
    for c, rep in list(zip(cases, reps))[::step][:count]:
        t = time.perf_counter()
        solve_case(c.scenario, representative=rep, cache=cache)
        times.append(time.perf_counter() - t)
        ratios.append(rows[c.case_id]["seconds"] / times[-1])
    return statistics.mean(times), statistics.median(ratios)


def _sweep(spec, cases: int, workers: int):
    """(report, journal rows, median seconds of a case inside a worker)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = run_sweep(spec, Path(tmp) / "out", workers=workers, progress=False)
        rows, _, _ = read_journal(Path(tmp) / "out" / "journal.jsonl")
    assert report.ran == cases, report
    return report, rows, statistics.median(r["seconds"] for r in rows.values())


def _after_first(rows: dict) -> tuple[float, float]:
    """(mean seconds of a case inside a worker, each worker's first case left out; the
    first cases' seconds in all). A worker's first case (the first of its rows in the
    journal, which is written as cases finish) imports the solver's modules and builds
    the problem: the cost of starting a worker, not of a case."""
    first: dict[str, float] = {}
    rest = []
    for row in rows.values():
        if row["worker"] in first:
            rest.append(row["seconds"])
        else:
            first[row["worker"]] = row["seconds"]
    return statistics.mean(rest), sum(first.values())


def run() -> list[tuple[str, float, str]]:
    workers = min(2, default_workers())
    rows: list[tuple[str, float, str]] = [("workers (LocalCluster processes)", workers, "")]
    for scenario, starts, cases in (
        ("unaided", 1, 1000),
        ("unaided", 8, 200),
        ("aided-spring", 1, 30),
    ):
        spec = _spec(scenario, cases, starts)
        r, journal, in_worker = _sweep(spec, cases, workers)
        single, same = _single(spec, journal, count=5 if scenario != "unaided" else 20)
        per_case = workers * r.compute_s / cases
        steady, starting = _after_first(journal)
        tag = f"{scenario}, {starts} start{'s' if starts > 1 else ''}"
        rows += [
            (f"{tag}: {cases} cases, total wall (incl. cluster start)", r.elapsed_s, "s"),
            (f"{tag}: cases/s, all overhead included", cases / r.elapsed_s, "1/s"),
            (f"{tag}: cases/s, compute (first submit to last row)", cases / r.compute_s, "1/s"),
            (f"{tag}: in-process solve of the sweep's cases (mean)", single * 1e3, "ms"),
            (f"{tag}: per-case core time on the cluster", per_case * 1e3, "ms"),
            (f"{tag}: median case inside a worker (solve only)", in_worker * 1e3, "ms"),
            (f"{tag}: per-case cost / in-process (target <= 1.2)", per_case / single, "x"),
            (f"{tag}: same case, inside a worker / in-process (median)", same, "x"),
            (f"{tag}: the workers' first cases (imports, build), in all", starting, "s"),
            (f"{tag}: per-case cost / in-process, the first cases left out", steady / single,
             "x"),
        ]
        if scenario == "unaided" and starts == 1:
            rows.append(
                (f"{tag}: 1000 cases in (target < 60 s)", r.elapsed_s * 1000 / cases, "s")
            )
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"  {label:<64} {value:>12.4g} {unit}")
