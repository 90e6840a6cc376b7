"""Solver worker processes, and the server's side of them: latest wins, never a backlog.

**In a worker** (:func:`serve`, a spawned process: CasADi and IPOPT never run in the
server's process, and it never imports OpenSim) a :class:`Solver` keeps

* the built problems, by structure (:func:`sitstand.scenarios.model.structure_key`), the
  ``MAX_BUILDS`` used last: a slider that only moves a parameter (mass, stature, a
  joint's strength, the stiffness, the ground point, the duration) re-solves one build;
* per page (session) and per role (the rise solved, and the unaided rise of the same
  task beside it) the last *valid* prediction, to re-solve warm from
  (:meth:`Predictor.resolve`). A page with none yet starts from another page's of the
  same build, else from a cold :meth:`Predictor.predict`. A warm re-solve that fails
  (the change was too large to track) is followed by one cold solve, whose answer is
  reported either way.

**In the server** a :class:`Pool` holds the workers. Each page is pinned to one worker
(its warm starts live there) and has one *slot* per kind of job: a request arriving while
the page's previous one still waits replaces it (the replaced one is answered
``superseded`` at once), so a page has at most one solve running and one waiting,
however fast the sliders move. A worker that dies (killed, out of memory) fails the job
it was running with a one-line error; the next job starts a new worker. The event loop
only sends and receives pickles: it never waits for a solve.
"""

from __future__ import annotations

import asyncio
import itertools
import multiprocessing as mp
import tempfile
import threading
import time
import zipfile
from collections import OrderedDict
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

MAX_BUILDS = 6
"""Built problems a worker keeps (a build of the six-bar holds tens of MB)."""
MAX_SESSIONS = 64
"""Pages whose last predictions a worker keeps (the oldest is forgotten first)."""
JOB_TIMEOUT_S = 600.0
"""A job running longer is taken to be stuck: its worker is stopped and replaced."""
SUPERSEDED = {"superseded": True}


# --- the worker process -----------------------------------------------------------------


@dataclass
class Solver:
    """A worker's builds and last predictions (see the module docstring)."""

    builds: OrderedDict[str, Any] = field(default_factory=OrderedDict)
    last: OrderedDict[tuple[str, str], tuple[str, Any]] = field(default_factory=OrderedDict)
    by_build: dict[str, Any] = field(default_factory=dict)

    def predictor(self, scenario: Any) -> tuple[str, Any, float]:
        """(structure key, the scenario's built problem, build time s)."""
        from sitstand.scenarios.model import structure_key
        from sitstand.scenarios.predict import prepare

        key = structure_key(scenario)
        start = time.perf_counter()
        if key in self.builds:
            self.builds.move_to_end(key)
        else:
            self.builds[key] = prepare(scenario)
            while len(self.builds) > MAX_BUILDS:
                old, _ = self.builds.popitem(last=False)
                self.by_build.pop(old, None)
        return key, self.builds[key], time.perf_counter() - start

    def solve_one(self, session: str, role: str, scenario: Any,
                  start_from: Any = None) -> tuple[Any, dict[str, Any]]:
        """The prediction of ``scenario`` for ``session``'s ``role`` and how it was made."""
        key, predictor, build_s = self.predictor(scenario)
        kept = self.last.get((session, role))
        previous = kept[1] if kept is not None and kept[0] == key else self.by_build.get(key)
        start = time.perf_counter()
        method = "cold"
        if previous is not None:
            prediction = predictor.resolve(scenario, previous)
            method = "warm"
            if not prediction.success:
                cold = predictor.predict(scenario, processes=1, start_from=start_from)
                method = "warm, then cold"
                if cold.success or not prediction.best.success:
                    prediction = cold
        else:
            prediction = predictor.predict(scenario, processes=1, start_from=start_from)
        if prediction.success:
            self.last[(session, role)] = (key, prediction)
            self.last.move_to_end((session, role))
            while len(self.last) > 2 * MAX_SESSIONS:
                self.last.popitem(last=False)
            self.by_build[key] = prediction
        info = {"method": method, "build_s": build_s, "solve_s": time.perf_counter() - start,
                "iterations": int(prediction.best.iterations),
                "solver": prediction.best.extra.get("method")}
        return prediction, info

    def solve(self, session: str, design: Any) -> tuple[Any, Any, dict[str, Any]]:
        """(prediction, unaided twin's prediction or None, info) of a validated design."""
        start = time.perf_counter()
        twin = None
        if design.twin is not None:
            twin, _ = self.solve_one(session, "twin", design.twin)
        prediction, info = self.solve_one(session, "main", design.scenario,
                                          twin if twin is not None and twin.success else None)
        info["total_s"] = time.perf_counter() - start
        return prediction, twin, info

    def handle(self, session: str, kind: str, design: Any) -> Any:
        if kind == "solve":
            from sitstand.designer.results import prediction_json

            prediction, twin, info = self.solve(session, design)
            return prediction_json(prediction, twin, design.goal, info)
        if kind == "zip":
            kept = self.last.get((session, "main"))
            if kept is not None and kept[1].scenario.source_text == design.scenario.source_text:
                prediction = kept[1]  # the rise on the page, as it is
            else:
                prediction, _, _ = self.solve(session, design)
            return results_zip(prediction)
        raise ValueError(f"unknown job kind {kind!r}")


def results_zip(prediction: Any) -> bytes:
    """The results folder ``sitstand predict`` writes for this prediction
    (:func:`sitstand.report.write_results`), zipped: the folder's name is the scenario's."""
    from sitstand.api import solver_log
    from sitstand.report import write_results
    from sitstand.report.prediction import run_result

    with tempfile.TemporaryDirectory(prefix="sitstand-designer-") as tmp:
        out = Path(tmp) / prediction.scenario.name
        write_results(out, run_result(prediction), solver_log=solver_log([prediction]))
        archive = Path(tmp) / "results.zip"
        with zipfile.ZipFile(archive, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(out.rglob("*")):
                if path.is_file():
                    z.write(path, str(path.relative_to(tmp)))
        return archive.read_bytes()


def serve(conn: Connection) -> None:
    """A worker process's loop: ``(job id, session, kind, design)`` in, ``(job id, ok,
    result or one-line error)`` out; ``None`` stops it."""
    import json
    import signal

    from sitstand.errors import InputError

    # Ctrl-C in the terminal reaches the whole process group: the server stops the
    # workers itself, after answering what it can.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    solver = Solver()
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        job_id, session, kind, design = message
        try:
            result = solver.handle(session, kind, design)
            if isinstance(result, dict):  # encoded here, so that the server never does
                result = json.dumps(result, allow_nan=False).encode()
            reply = (job_id, True, result)
        except InputError as exc:  # a scenario the build refuses: the user's to fix
            reply = (job_id, False, f"input: {exc}")
        except Exception as exc:  # noqa: BLE001 - reported to the page, the worker goes on
            reply = (job_id, False, f"{type(exc).__name__}: {' '.join(str(exc).split())}")
        try:
            conn.send(reply)
        except (EOFError, OSError):
            return


# --- the server's side --------------------------------------------------------------------


class WorkerError(Exception):
    """A job that failed in (or with) its worker: the message is one line."""


@dataclass
class Job:
    id: int
    session: str
    kind: str
    design: Any
    future: asyncio.Future[Any]


class Worker:
    """One worker process, started on first use and again after it dies."""

    def __init__(self, pool: Pool, index: int) -> None:
        self.pool = pool
        self.index = index
        self.process: Any = None
        self.conn: Connection | None = None
        self.running: Job | None = None
        self.waiting: OrderedDict[tuple[str, str], Job] = OrderedDict()
        self.generation = 0

    @property
    def pid(self) -> int | None:
        return self.process.pid if self.process is not None else None

    def start(self) -> None:
        parent, child = self.pool.context.Pipe()
        process = self.pool.context.Process(target=serve, args=(child,),
                                            name=f"sitstand-designer-{self.index}")
        process.start()
        child.close()
        self.process, self.conn = process, parent
        self.generation += 1
        threading.Thread(target=self._read, args=(parent, self.generation), daemon=True,
                         name=f"designer-reader-{self.index}").start()

    def _read(self, conn: Connection, generation: int) -> None:
        """The reader thread: every reply to the event loop; EOF means the worker died."""
        loop = self.pool.loop
        while True:
            try:
                reply = conn.recv()
            except (EOFError, OSError):
                self._call(loop, self._died, generation)
                return
            self._call(loop, self._done, reply)

    @staticmethod
    def _call(loop: asyncio.AbstractEventLoop, function: Any, argument: Any) -> None:
        try:
            loop.call_soon_threadsafe(function, argument)
        except RuntimeError:  # the loop has closed: the server is gone
            pass

    def submit(self, job: Job) -> None:
        old = self.waiting.pop((job.session, job.kind), None)
        if old is not None and not old.future.done():
            old.future.set_result(SUPERSEDED)  # latest wins: never a backlog
        self.waiting[(job.session, job.kind)] = job
        self._next()

    def _next(self) -> None:
        if self.running is not None or not self.waiting or self.pool.closed:
            return
        _, job = self.waiting.popitem(last=False)
        if job.future.done():  # its client has gone
            self._next()
            return
        if self.process is None or not self.process.is_alive():
            self.start()
        assert self.conn is not None
        self.running = job
        try:
            self.conn.send((job.id, job.session, job.kind, job.design))
        except (OSError, ValueError):
            self._died(self.generation)
            return
        self.pool.loop.call_later(JOB_TIMEOUT_S, self._timeout, job)

    def _done(self, reply: tuple[int, bool, Any]) -> None:
        job_id, ok, result = reply
        job = self.running
        if job is None or job.id != job_id:
            return
        self.running = None
        if not job.future.done():
            if ok:
                job.future.set_result(result)
            else:
                job.future.set_exception(WorkerError(result))
        self._next()

    def _died(self, generation: int) -> None:
        if generation != self.generation:
            return
        code = self.process.exitcode if self.process is not None else None
        if self.process is not None:
            self.process.join(timeout=1.0)
            code = self.process.exitcode
        self.process, self.conn = None, None
        job, self.running = self.running, None
        if job is not None and not job.future.done():
            job.future.set_exception(WorkerError(
                f"the solver worker stopped (exit code {code}) during this solve; "
                "the next request starts a new one"))
        self._next()

    def _timeout(self, job: Job) -> None:
        if self.running is job and self.process is not None:
            self.process.kill()  # the reader thread sees EOF and fails the job

    def stop(self) -> None:
        for job in [*self.waiting.values(), *([self.running] if self.running else [])]:
            if not job.future.done():
                job.future.set_exception(WorkerError("the designer is shutting down"))
        self.waiting.clear()
        if self.process is None:
            return
        try:
            assert self.conn is not None
            self.conn.send(None)
        except (OSError, ValueError, AssertionError):
            pass
        self.process.join(timeout=2.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=2.0)


class Pool:
    """The workers, and the pages pinned to them (module docstring).

    Args:
        workers: worker processes (each holds its own builds; 1–2 on a two-core machine).
        loop: the server's event loop (default: the running one).
    """

    def __init__(self, workers: int = 1, loop: asyncio.AbstractEventLoop | None = None) -> None:
        self.context = mp.get_context("spawn")  # never fork a process with threads
        self.loop = loop or asyncio.get_running_loop()
        self.workers = [Worker(self, i) for i in range(max(1, workers))]
        self.pages: OrderedDict[str, int] = OrderedDict()
        self.ids = itertools.count(1)
        self.closed = False

    def _worker_for(self, session: str) -> Worker:
        if session not in self.pages:
            busy = {i: 0 for i in range(len(self.workers))}
            for index in self.pages.values():
                busy[index] += 1
            self.pages[session] = min(busy, key=lambda i: busy[i])
            while len(self.pages) > MAX_SESSIONS:
                self.pages.popitem(last=False)
        self.pages.move_to_end(session)
        return self.workers[self.pages[session]]

    async def run(self, session: str, kind: str, design: Any) -> Any:
        """The job's result (JSON bytes for ``solve``, zip bytes for ``zip``), or
        :data:`SUPERSEDED` if a newer job of the page replaced it before it started.

        Raises:
            WorkerError: the job failed in its worker, or the worker died running it.
        """
        if self.closed:
            raise WorkerError("the designer is shutting down")
        future: asyncio.Future[Any] = self.loop.create_future()
        self._worker_for(session).submit(Job(next(self.ids), session, kind, design, future))
        return await future

    def start(self) -> None:
        """Start every worker now (their imports take a second or two)."""
        for worker in self.workers:
            if worker.process is None:
                worker.start()

    def pending(self) -> int:
        """Jobs waiting or running, over all pages."""
        return sum(len(w.waiting) + (w.running is not None) for w in self.workers)

    def pids(self) -> list[int | None]:
        return [w.pid for w in self.workers]

    def close(self) -> None:
        self.closed = True
        for worker in self.workers:
            worker.stop()


__all__ = ["JOB_TIMEOUT_S", "SUPERSEDED", "Pool", "Solver", "WorkerError"]
