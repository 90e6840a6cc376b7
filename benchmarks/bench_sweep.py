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

The warm-started sweeps (``warm_start = true``: each case re-solved from its
representative's prediction, docs/sweeps.md; a central case of each structure and sex,
predicted once by a task of its own) run the same cases as the cold ones beside them;
"objective against the cold sweep" is the largest relative difference of a case's
objective between the two, and "statuses other than the cold sweep's" counts the cases
whose status differs. A warm sweep's in-process figure leaves out the representatives
(their predictions are the sweep's start-up, as the builds are), and so do its "first
cases" (a worker's first row: the representatives are not rows of their tasks).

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

import pyarrow.parquet as pq

from sitstand.batch.cases import expand, warm_cases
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


def _spec(scenario: str, cases: int, starts: int, warm: bool = False):
    # the spring device cannot reach its ground point from the tallest standing poses
    height_max = 1.85 if scenario.startswith("aided") else 1.95
    text = SPEC.format(scenario=scenario, cases=cases, starts=starts, height_max=height_max)
    if warm:
        text = "warm_start = true\n" + text
    return parse_spec(tomllib.loads(text), source=f"bench-{scenario}.toml", text=text)


def _single(spec, rows: dict, count: int) -> tuple[float, float]:
    """(mean in-process seconds, median of in-worker / in-process) over ``count`` cases
    of the sweep, evenly spaced, each solved with the sweep's representative."""
    expansion = expand(spec)
    warm = spec.warm_start
    cases, reps = expansion.cases, representatives(expansion.cases, central=warm)
    if warm:
        cases = warm_cases(cases, reps)
    cache: dict = {}
    for rep in {id(r): r for r in reps}.values():  # build (and the representatives' rises)
        solve_case(rep, cache=cache, warm=warm)
    step = max(1, len(cases) // count)
    times, ratios = [], []
    chosen = [(c, rep) for c, rep in zip(cases, reps) if not (warm and c.scenario is rep)]
    for c, rep in chosen[::step][:count]:
        t = time.perf_counter()
        solve_case(c.scenario, representative=rep, cache=cache, warm=warm)
        times.append(time.perf_counter() - t)
        ratios.append(rows[c.case_id]["seconds"] / times[-1])
    return statistics.mean(times), statistics.median(ratios)


def _sweep(spec, cases: int, workers: int):
    """(report, journal rows, median seconds of a case inside a worker, the results
    table's columns)."""
    with tempfile.TemporaryDirectory() as tmp:
        report = run_sweep(spec, Path(tmp) / "out", workers=workers, progress=False)
        rows, _, _ = read_journal(Path(tmp) / "out" / "journal.jsonl")
        table = pq.read_table(Path(tmp) / "out" / "results.parquet").to_pydict()
    assert report.ran == cases, report
    return report, rows, statistics.median(r["seconds"] for r in rows.values()), table


def _against(table: dict, cold: dict) -> tuple[float, int]:
    """(largest relative objective difference, statuses that differ), case by case."""
    worst, differ = 0.0, 0
    for a, b, sa, sb in zip(table["solver.objective"], cold["solver.objective"],
                            table["status"], cold["status"], strict=True):
        differ += sa != sb
        if a is not None and b is not None:
            worst = max(worst, abs(a - b) / abs(b))
    return worst, differ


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
    colds: dict[tuple[str, int, int], dict] = {}
    for scenario, starts, cases, warm in (
        ("unaided", 1, 1000, False),
        ("unaided", 8, 200, False),
        ("aided-spring", 1, 30, False),
        ("unaided", 8, 200, True),
        ("aided-spring", 1, 30, True),
        ("aided-spring", 1, 100, True),
    ):
        spec = _spec(scenario, cases, starts, warm)
        r, journal, in_worker, table = _sweep(spec, cases, workers)
        # (a warm sweep's cases are answered by the SQP or by a cold solve: 20 of them)
        single, same = _single(spec, journal, count=20 if warm or scenario == "unaided" else 5)
        per_case = workers * r.compute_s / cases
        steady, starting = _after_first(journal)
        tag = f"{scenario}, {starts} start{'s' if starts > 1 else ''}"
        if warm:
            tag = f"warm {tag}"
        else:
            colds[(scenario, starts, cases)] = table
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
        cold = colds.get((scenario, starts, cases)) if warm else None
        if cold is not None:
            worst, differ = _against(table, cold)
            rows += [(f"{tag}: objective against the cold sweep (largest, relative)", worst, ""),
                     (f"{tag}: statuses other than the cold sweep's", differ, "cases")]
        if scenario == "unaided" and starts == 1:
            rows.append(
                (f"{tag}: 1000 cases in (target < 60 s)", r.elapsed_s * 1000 / cases, "s")
            )
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"  {label:<64} {value:>12.4g} {unit}")
