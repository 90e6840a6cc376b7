"""Running a sweep on Dask: build each problem once per worker, re-solve every case.

``run_sweep(spec, out)`` expands the sweep (validating every case first), skips the cases
whose ``case_id`` is already in ``out``'s journal, and sends the rest to Dask in small
chunks: by default to a :class:`distributed.LocalCluster` of this machine's cores (one
process per core, one thread each), or to an existing scheduler (``tcp://host:port``).

**One build per structure per worker.** A worker keeps a cache of
:class:`~sitstand.scenarios.predict.Predictor` objects keyed by the problem's structure
(:func:`structure_key`); a case of a known structure is only a re-solve with its own
numbers (subject, boundary values, capacities, ground point: NLP parameters). Each
structure's predictor is built from one *representative* scenario — the sweep's first
case of that structure (a warm-started sweep's: its central case, below) — whichever
case a worker meets first, so that the numbers of a case never depend on which worker
ran it or what it ran before: the same spec and seed give the same rows bit for bit
with 1, 2 or 20 workers, and run one by one.

**Warm starts** (the sweep file's ``warm_start = true``). Each case's representative
is then the central case of its structure and of its values of the varied keys that are
not numbers (a central woman and a central man: :func:`representatives`). Each
representative is predicted once, as any case (its own starts), by a task of its own,
and its prediction is shipped to the tasks of its cases, which re-solve from it
(:meth:`~sitstand.scenarios.predict.Predictor.resolve`: the dense SQP from the
representative's solution, primal and dual; where it does not converge, the scenario's
cold method from the representative's motion). A case then costs one warm solve
instead of its starts' cold solves, and follows the representative's local optimum.
Measured on the aided-spring population sweep of ``make bench`` (mass 50–110 kg,
stature 1.5–1.85 m, either sex; 30 cases), every warm row had the cold row's status and
objective within 1.5e-8. The multistart explores each case, the warm start tracks one
optimum (the co-design has several): the cases' ``starts`` then count for the
representatives alone. The rows are again independent of the workers and of the order
of the cases: a representative's prediction is the same wherever it is made (a worker
that has none predicts it itself, the same way), and a case's ``case_id`` names its
representative as well (:func:`~sitstand.batch.cases.warm_cases`), so that a cold
sweep's journal is never resumed into a warm one. A row says which case it started
from (``solver.warm_from``, the representative's own ``case_id``; empty for a
representative, and where the representative's solve failed the case is predicted
cold).

**Rows.** Each case becomes one row: ``case_index``, ``case_id``, ``status`` (the
prediction's: ``solved``, ``acceptable``, ``physically_invalid`` (solved, but a validity
check failed: :mod:`sitstand.scenarios.validity`), the solver's ``infeasible``,
``max_iterations`` …, or ``error`` when the case raised), ``feasible`` (solved or
acceptable *and* physically valid: standing was possible under the case's limits),
``reason`` (why not, else empty: the failed check or the solver's message), ``valid``
and ``first_failed_check`` (the audit's verdict), one column per varied key named by
its dotted path, then the prediction's summary flattened with dots
(``peak_abs_torque_Nm.knee``, ``solver.iterations``, ``design.stiffness_N_m`` …),
without its timings (which differ from run to run). A summary key that equals a
varied key's path is written as ``result.<key>``.
"""

from __future__ import annotations

import json
import logging
import math
import os
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa

from sitstand.batch.cases import Case, case_id, expand, warm_cases
from sitstand.batch.spec import SweepSpec
from sitstand.batch.store import Journal, write_table
from sitstand.errors import InputError
from sitstand.io.results_folder import SWEEP_FILES, sweep_folder, write_marker
from sitstand.scenarios import predict as predict_module
from sitstand.scenarios.scenario import Scenario

SUCCESS = ("solved", "acceptable")
CONNECT_TIMEOUT_S = 4.0
WORKER_WAIT_S = 10.0
TIMING_KEYS = {"solver.solve_time_s", "solver.build_time_s", "solver.wall_time_s"}
"""Summary keys left out of the rows: timings differ between runs of the same case."""
LEFT_OUT = {"validity"}
"""Summary keys left out of the rows: the checks' list (its verdict is ``valid`` and
``first_failed_check``)."""
FIXED_COLUMNS = ("case_index", "case_id", "status", "feasible", "reason")


@dataclass(frozen=True)
class SweepReport:
    """What a run did.

    Attributes:
        folder: the output folder.
        cases: cases in the sweep.  skipped: already in the journal before this run.
        ran: solved (or failed) in this run.  failed: rows not feasible, all runs.
        duplicates: duplicate cases dropped at expansion.
        elapsed_s: wall time of the run, s (expansion to the compacted table).
        compute_s: from the first submission to the last result, s.
        workers: Dask workers used (0 when nothing was left to run).
        paths: files written (results.parquet, results.csv).
    """

    folder: Path
    cases: int
    skipped: int
    ran: int
    failed: int
    duplicates: int
    elapsed_s: float
    compute_s: float
    workers: int
    paths: tuple[Path, ...]

    @property
    def rate(self) -> float:
        """Cases per second of this run, overhead included (cluster start, compaction)."""
        return self.ran / self.elapsed_s if self.elapsed_s > 0 else math.nan


# --- the worker side ------------------------------------------------------------------


def structure_key(scenario: Scenario) -> Any:
    """A hashable key: scenarios with equal keys re-solve one built problem
    (:func:`sitstand.scenarios.model.structure_key`)."""
    from sitstand.scenarios.model import structure_key as key

    return ("predict", key(scenario))


_LOCAL = threading.local()


def _predictors() -> dict[Any, Any]:
    cache = getattr(_LOCAL, "predictors", None)
    if cache is None:
        cache = _LOCAL.predictors = {}
    return cache


def solve_case(
    scenario: Scenario, representative: Scenario | None = None,
    cache: dict[Any, Any] | None = None, warm: bool = False,
    previous: Any = None,
) -> dict[str, Any]:
    """Predict one case; the row's status, feasibility, reason and flattened metrics.

    Args:
        scenario: the case.
        representative: the scenario to build the problem from (default: ``scenario``);
            the sweep passes its first case of the same structure (with ``warm``, the
            central case: :func:`representatives`).
        cache: structure key -> Predictor (and, with ``warm``, each representative's
            prediction; default: this thread's cache); pass ``{}`` to build afresh.
        warm: re-solve the case from the representative's prediction (see the module
            docstring, "Warm starts").
        previous: with ``warm``, the representative's prediction if already made
            (:func:`predict_representative`, shipped by the sweep); else it is
            predicted here, once per cache.

    Never raises for a case that fails: the row says ``status = "error"`` and why.
    """
    cache = _predictors() if cache is None else cache
    rep = representative or scenario
    start = time.perf_counter()
    warm_from = None
    try:
        predictor = _predictor(rep, cache)
        try:
            if warm:
                prediction, warm_from = _warm_prediction(predictor, scenario, rep, cache,
                                                         previous)
            else:
                prediction = predictor.predict(scenario, processes=1)
        except InputError as exc:
            if "rebuild" not in str(exc):
                raise
            # A value the built problem holds as structure (e.g. an exact zero): build
            # this case's own problem; deterministic all the same.
            prediction = predict_module.prepare(scenario).predict(processes=1)
            warm_from = None
        summary = prediction.summary
        status = str(summary["status"])
        kept = {k: v for k, v in summary.items() if k not in LEFT_OUT}
        metrics = {k: v for k, v in flatten(kept).items() if k not in TIMING_KEYS}
        if warm:
            metrics["solver.warm_from"] = warm_from or ""
        feasible = status in SUCCESS
        if status == "physically_invalid":
            reason = f"physically invalid: {summary['first_failed_check']}"
        else:
            reason = "" if feasible else str(summary["solver"].get("message", status))
    except Exception as exc:  # a case that raises is a row, not a crash of the sweep
        status, feasible, metrics = "error", False, {}
        reason = _one_line(exc)
        logging.getLogger(__name__).debug("case failed:\n%s", traceback.format_exc())
    return {
        "status": status,
        "feasible": feasible,
        "reason": reason,
        "metrics": metrics,
        "seconds": time.perf_counter() - start,
    }


def _predictor(scenario: Scenario, cache: dict[Any, Any]) -> Any:
    """The cache's Predictor of ``scenario``'s structure, built from it the first time.
    (Which scenario of a structure builds it does not change a number: its values are
    the problem's parameters, and one it bakes in is part of the structure key.)"""
    key = structure_key(scenario)
    predictor = cache.get(key)
    if predictor is None:
        predictor = cache[key] = predict_module.prepare(scenario)
    return predictor


def predict_representative(rep: Scenario) -> Any:
    """Worker task of a warm-started sweep: ``rep``'s prediction (its own starts), on this
    worker's cached predictor; None if it raised (its cases then predict it again where
    they run, and each says why it failed)."""
    try:
        return _predictor(rep, _predictors()).predict(rep, processes=1)
    except Exception:  # noqa: BLE001 - the cases' rows report it
        logging.getLogger(__name__).debug("representative failed:\n%s",
                                          traceback.format_exc())
        return None


def _warm_prediction(predictor: Any, scenario: Scenario, rep: Scenario,
                     cache: dict[Any, Any], previous: Any = None) -> tuple[Any, str | None]:
    """The case's prediction re-solved from its representative's, and the representative's
    ``case_id`` (None: the case is the representative, or the representative's solve
    failed and the case is predicted cold). The representative's prediction is
    ``previous`` if given, else made once per cache, the first time one of its cases
    comes."""
    rep_id = case_id(rep)
    held = cache.get(("warm", rep_id))
    if held is None:
        held = previous if previous is not None else predictor.predict(rep, processes=1)
        cache[("warm", rep_id)] = held
    if case_id(scenario) == rep_id:
        return held, None
    if not held.best.success:  # no optimum to start from
        return predictor.predict(scenario, processes=1), None
    return predictor.resolve(scenario, held), rep_id


def solve_chunk(chunk: list[tuple[str, Scenario, Scenario]], warm: bool = False,
                previous: Any = None) -> list[dict[str, Any]]:
    """Worker task: solve (case_id, scenario, representative) triples, rows in order
    (``warm``, ``previous``: see :func:`solve_case`; ``previous`` is the prediction of
    every triple's representative)."""
    try:
        from distributed import get_worker

        worker = str(get_worker().name)
    except (ImportError, ValueError):  # not inside a Dask worker
        worker = ""
    out = []
    for cid, scenario, rep in chunk:
        row = solve_case(scenario, rep, warm=warm, previous=previous)
        row["case_id"] = cid
        row["worker"] = worker
        out.append(row)
    return out


def flatten(summary: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested summary -> dotted keys; lists become comma-separated text."""
    out: dict[str, Any] = {}
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, f"{name}."))
        elif isinstance(value, (list, tuple)):
            out[name] = ",".join(str(v) for v in value)
        elif value is None or isinstance(value, (bool, int, float, str)):
            out[name] = value
        else:
            out[name] = float(value)
    return out


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}"[:500]


# --- the client side ------------------------------------------------------------------


def representatives(cases: tuple[Case, ...], central: bool = False) -> list[Scenario]:
    """For each case, its representative (a scenario): the sweep's first case of its
    structure, or with ``central`` (warm-started sweeps: the case it is re-solved from)
    the central case of its group: the cases of its structure with its values
    of the varied keys that are not numbers (``subject.sex``, say).

    Central: the least sum of squares of each varied number's distance from its median
    over the group's cases, over their range (numbers that do not vary within the group
    count for nothing); the first such case on a tie. A warm start covers the cases
    around its representative: on the aided-spring population sweep (mass 50–110 kg,
    stature 1.5–1.85 m; 100 cases), from the first case (1.52 m) the SQP answered 69 of
    the other 99 and the others fell back to a cold solve (0.25–0.8 s: the tall ones);
    from the central case (77.7 kg, 1.67 m) 96 of 99. A value that is not a number is
    no distance: the 30-case sweep's central case was a woman's, and 5 of its 15 men
    fell back (0.32–0.68 s each), none with a central case of each sex (December 25:
    3.0 s of resolves and one representative's prediction, against 1.3 s and two).
    """
    groups: dict[Any, list[Case]] = {}
    if central:
        keys = [(structure_key(c.scenario), _labels(c)) for c in cases]
    else:
        keys = [structure_key(c.scenario) for c in cases]
    for key, c in zip(keys, cases):
        groups.setdefault(key, []).append(c)
    chosen = {key: (_central(group) if central else group[0]).scenario
              for key, group in groups.items()}
    return [chosen[key] for key in keys]


def _number(v: Any) -> float | None:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def _labels(case: Case) -> tuple[tuple[str, str], ...]:
    """The case's varied values that are not numbers, as (key, repr) pairs."""
    return tuple(sorted((k, repr(v)) for k, v in case.values.items() if _number(v) is None))


def _central(group: list[Case]) -> Case:
    """The case of ``group`` nearest the middle of its varied numbers (see
    :func:`representatives`)."""
    names = sorted({k for c in group for k, v in c.values.items() if _number(v) is not None})
    distance = [0.0] * len(group)
    for name in names:
        values = [_number(c.values.get(name)) for c in group]
        known = sorted(v for v in values if v is not None)
        span = known[-1] - known[0]
        if span <= 0:
            continue
        n = len(known)
        median = 0.5 * (known[(n - 1) // 2] + known[n // 2])
        for i, v in enumerate(values):
            if v is not None:
                distance[i] += ((v - median) / span) ** 2
    return group[min(range(len(group)), key=lambda i: (distance[i], i))]


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    scheduler: str | None = None,
    workers: int | None = None,
    csv: bool = False,
    progress: bool = True,
    chunk: int | None = None,
    retry_errors: bool = False,
    on_progress: Callable[[int, int, int], None] | None = None,
) -> SweepReport:
    """Run (or resume) a sweep into folder ``out``.

    Args:
        spec: the validated sweep.
        out: results folder (created; a folder holding a journal is resumed).
        scheduler: address of a running Dask scheduler, ``tcp://host:port``; None for a
            LocalCluster of ``workers`` processes (default: this machine's cores).
        csv: also write ``results.csv``.
        progress: show a Rich progress bar on stderr.
        chunk: cases per Dask task (default: small enough to keep every worker busy,
            at most 8, at least 16 chunks per worker; a kill loses at most the chunks in
            flight).
        retry_errors: run again the cases whose row says ``status = "error"``.
        on_progress: called with (done, failed, total) after each chunk.

    Returns:
        :class:`SweepReport`.

    Raises:
        InputError: a bad spec or case (before anything runs), both ``scheduler`` and
            ``workers``, an unreachable scheduler (within ~10 s), a folder in use, a
            folder that is neither new, empty nor a sweep's
            (``results_folder.check_sweep_folder``).
        OSError: the folder cannot be written (read-only, disk full...).
    """
    t0 = time.perf_counter()
    if scheduler is not None and workers is not None:
        raise InputError("--workers: not with --scheduler (the scheduler has its workers)")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be >= 1, got {workers}")
    if chunk is not None and chunk < 1:
        raise InputError(f"--chunk: must be >= 1, got {chunk}")
    expansion = expand(spec)
    cases = expansion.cases
    reps = representatives(cases, central=spec.warm_start)
    if spec.warm_start:
        cases = warm_cases(cases, reps)
    # new, empty or a sweep's; writable; a new one is removed again if nothing finished
    with sweep_folder(out) as folder, Journal(folder) as journal:
        write_marker(folder, "sweep", list(SWEEP_FILES))
        (folder / "sweep.toml").write_text(spec.text)
        (folder / "sweep.json").write_text(
            json.dumps(
                {
                    "source": spec.source,
                    "scenario": spec.scenario,
                    "sampling": spec.sampling,
                    "seed": spec.seed,
                    "cases": len(cases),
                    "varied": list(spec.varied_keys),
                    "set": spec.set,
                    "normal_torque_Nm": spec.normal_torque_Nm,
                    "normal_torque_Nm_per_kg": spec.normal_torque_Nm_per_kg,
                    "warm_start": spec.warm_start,
                },
                indent=2,
            )
        )
        done = {
            cid for cid, r in journal.rows.items() if not (retry_errors and r["status"] == "error")
        }
        pending = [(c, rep) for c, rep in zip(cases, reps) if c.case_id not in done]
        skipped = len(cases) - len(pending)
        compute_s, used = 0.0, 0
        if pending:
            with _client(scheduler, workers) as client:
                used = len(client.scheduler_info().get("workers", {}))
                compute_s = _dispatch(client, pending, journal, cases, chunk, used, progress,
                                      on_progress, spec.warm_start)
        rows = journal.rows
        table = results_table(cases, rows, spec.varied_keys)
        paths = write_table(folder, table, csv=csv)
    failed = sum(not rows[c.case_id]["feasible"] for c in cases)
    return SweepReport(
        folder=folder,
        cases=len(cases),
        skipped=skipped,
        ran=len(pending),
        failed=failed,
        duplicates=expansion.duplicates,
        elapsed_s=time.perf_counter() - t0,
        compute_s=compute_s,
        workers=used,
        paths=tuple(paths),
    )


def _dispatch(
    client: Any,
    pending: list[tuple[Case, Scenario]],
    journal: Journal,
    cases: tuple[Case, ...],
    chunk: int | None,
    workers: int,
    progress: bool,
    on_progress: Callable[[int, int, int], None] | None,
    warm: bool = False,
) -> float:
    from distributed import as_completed

    # Small chunks amortise the per-task overhead of quick cases; at least 16 chunks per
    # worker keep the tail (one worker busy, the others done) short.
    size = chunk or max(1, min(8, len(pending) // max(1, 16 * workers)))
    # A warm sweep's chunks hold one representative's cases each, and wait for its
    # prediction, made once (a task of its own) and shipped to them, instead of by every
    # worker that meets its cases.
    groups: dict[str, list[tuple[Case, Scenario]]] = {}
    for c, rep in pending:
        groups.setdefault(case_id(rep) if warm else "", []).append((c, rep))
    ids = {c.case_id for c in cases}
    done = sum(cid in ids for cid in journal.rows)
    failed = sum(not r["feasible"] for cid, r in journal.rows.items() if cid in ids)
    total = len(cases)
    start = time.perf_counter()
    chunks, futures = [], []
    for rep_id, group in groups.items():
        previous = None
        if warm:
            previous = client.submit(predict_representative, group[0][1],
                                     key=f"sitstand-representative-{rep_id}", pure=False,
                                     retries=1)
        for i in range(0, len(group), size):
            part = group[i : i + size]
            chunks.append(part)
            futures.append(client.submit(
                solve_chunk,
                [(c.case_id, c.scenario, rep) for c, rep in part],
                warm,
                previous,
                key=f"sitstand-case-{part[0][0].case_id}-{len(part)}",
                pure=False,
                retries=1,
            ))
    by_future = dict(zip((f.key for f in futures), chunks))
    ran = 0
    with _progress(progress, total, done, failed) as update:
        for future in as_completed(futures):
            try:
                rows = future.result()
            except Exception as exc:  # the worker died (twice) or the task was lost
                rows = [
                    {"case_id": c.case_id, "status": "error", "feasible": False,
                     "reason": f"worker: {_one_line(exc)}", "metrics": {}, "seconds": 0.0}
                    for c, _ in by_future[future.key]
                ]
            journal.append(rows)
            ran += len(rows)
            done += len(rows)
            failed += sum(not r["feasible"] for r in rows)
            update(done, failed, ran / max(time.perf_counter() - start, 1e-9))
            if on_progress is not None:
                on_progress(done, failed, total)
    return time.perf_counter() - start


@contextmanager
def _progress(enabled: bool, total: int, done: int, failed: int) -> Iterator[Any]:
    if not enabled:
        yield lambda *a: None
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        TextColumn("sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("failed {task.fields[failed]}"),
        TextColumn("{task.fields[rate]:.1f} cases/s"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
    ) as bar:
        task = bar.add_task("sweep", total=total, completed=done, failed=failed, rate=0.0)

        def update(done: int, failed: int, rate: float) -> None:
            bar.update(task, completed=done, failed=failed, rate=rate)

        yield update


def default_workers() -> int:
    """This machine's cores available to this process."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


TRIM_VARIABLE = "MALLOC_TRIM_THRESHOLD_"


def worker_environ() -> dict[str, Any]:
    """The environment a LocalCluster's nanny gives each worker before it starts.

    Dask's default (``distributed.nanny.pre-spawn-environ``) minus glibc's trim threshold:
    Dask sets ``MALLOC_TRIM_THRESHOLD_=65536`` so that freed memory goes back to the OS at
    once, and IPOPT allocates and frees its work space on every solve, so each case then
    faulted its pages in again (measured: 4,400 minor page faults per unaided 8-start
    case against 55 in-process, 20-30 % of the solve). The one-thread settings of the
    numerical libraries (``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``,
    ``MKL_NUM_THREADS`` = 1) are kept: one worker per core, one thread each.
    """
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    environ.pop(TRIM_VARIABLE, None)
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        environ.setdefault(name, 1)
    return environ


@contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if scheduler is None:
        import dask

        n = workers or default_workers()
        # The workers' statistical profiler samples every thread's stack every 10 ms:
        # nobody reads it here, and it competes with the solves for the GIL.
        with dask.config.set(
            {
                "distributed.worker.profile.enabled": False,
                "distributed.nanny.pre-spawn-environ": worker_environ(),
            }
        ):
            cluster = LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://", "ws://", "wss://")):
        raise InputError(f"--scheduler: {scheduler!r}: give an address like tcp://host:8786")
    try:
        client = Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise InputError(f"--scheduler: cannot reach {scheduler}: {_one_line(exc)}") from None
    try:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except (TimeoutError, OSError):
            raise InputError(
                f"--scheduler: {scheduler} has no workers (none joined within {WORKER_WAIT_S:g} s)"
            ) from None
        yield client
    finally:
        client.close()


# --- the table ------------------------------------------------------------------------


def results_table(
    cases: tuple[Case, ...], rows: dict[str, dict[str, Any]], varied: tuple[str, ...]
) -> pa.Table:
    """One row per case that has finished, sorted by case index (see the module docs)."""
    finished = [(c, rows[c.case_id]) for c in cases if c.case_id in rows]
    metric_names: dict[str, None] = {}
    for _, r in finished:
        for k in r["metrics"]:
            metric_names.setdefault(k, None)
    columns: dict[str, list[Any]] = {
        "case_index": [c.index for c, _ in finished],
        "case_id": [c.case_id for c, _ in finished],
        "status": [r["status"] for _, r in finished],
        "feasible": [bool(r["feasible"]) for _, r in finished],
        "reason": [r["reason"] for _, r in finished],
    }
    for key in varied:
        columns[key] = [c.values.get(key) for c, _ in finished]
    for name in metric_names:
        column = f"result.{name}" if name in columns else name
        columns[column] = [r["metrics"].get(name) for _, r in finished]
    arrays = {name: _array(values) for name, values in columns.items()}
    return pa.table(arrays)


def _array(values: list[Any]) -> pa.Array:
    kinds = {type(v) for v in values if v is not None}
    if kinds == {int} or kinds == {bool}:
        return pa.array(values)
    if kinds and kinds <= {int, float}:
        return pa.array([None if v is None else float(v) for v in values], type=pa.float64())
    if kinds and not kinds <= {str}:
        return pa.array([None if v is None else str(v) for v in values], type=pa.string())
    return pa.array(values)
