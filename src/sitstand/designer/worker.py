"""Solver worker processes, and the server's side of them: latest wins, never a backlog.

**In a worker** (:func:`serve`, a spawned process: no build or solve runs in the
server's process, whose checks of a design's scenario, the device's reach among them,
are NumPy arithmetic, and which never imports OpenSim) a :class:`Solver` keeps

* the built problems, by structure (:func:`sitstand.scenarios.model.structure_key`), the
  ``MAX_BUILDS`` used last: a slider that only moves a parameter (mass, stature, a
  joint's strength, the stiffness, the ground point, the duration) re-solves one build;
* per build the last ``MAX_KEPT`` *valid* predictions (of any page; the rise solved and
  the unaided rise of the same task beside it alike). A design solved before is answered
  with its kept prediction: the same page state shows the same rise, whichever way the
  sliders came back to it. Any other design re-solves warm (:meth:`Predictor.resolve`)
  from the kept prediction *nearest* to it (in the relative changes of the problem's
  numbers, :func:`change`): a slider moved up and back starts from where it
  was, a small change away, not from the other end, twice as far. With none kept yet, a
  cold :meth:`Predictor.predict`, its starts side by side in the processes the cores
  leave each worker (``Pool.solve_processes``: one worker on two cores, two). A warm
  re-solve that fails (the change was too large to track) is followed by one cold
  solve, whose answer is reported either way.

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
import gc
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

import numpy as np

from sitstand.report.parallel import default_processes

MAX_BUILDS = 6
"""Built problems a worker keeps (a build of the six-bar holds tens of MB)."""
MAX_SESSIONS = 64
"""Pages the server keeps pinned to their worker (the oldest is forgotten first)."""
MAX_KEPT = 32
"""Valid predictions a worker keeps per build, to answer again and to start from (the
oldest is forgotten first; an aided-spring prediction pickles to 0.19 MB, so at most
~6 MB a build)."""
JOB_TIMEOUT_S = 600.0
"""A job running longer is taken to be stuck: its worker is stopped and replaced."""
SUPERSEDED = {"superseded": True}


# --- the worker process -----------------------------------------------------------------


def settle_heap() -> None:
    """Collect this process's garbage once, then leave every object it has now (the
    modules, mostly) out of later garbage collections.

    CPython's full collections traverse every tracked object: a worker's ~45 000 (all
    but ~2 000 of them its imports, after a build and 32 kept predictions) took 40–65 ms
    a pass, which fell in the middle of a request's solve; frozen, a pass takes 0.2 ms.
    Called once a process has imported what its requests need (the worker, the server).
    """
    gc.collect()
    gc.freeze()


def design_point(scenario: Any) -> np.ndarray:
    """The numbers a slider changes within one build: the NLP's parameters (subject,
    strength, fixed spring, feet; :func:`sitstand.scenarios.model.parameters_for`) and
    the duration, s."""
    from sitstand.scenarios.model import parameters_for

    return np.append(parameters_for(scenario), scenario.duration_s)


def change(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two designs of one build are: the root sum of squares of the relative
    differences of their :func:`design_point` entries (0 for the same; 1e-3 keeps
    entries near zero, metres or radians, from counting as 100 % changes). A sum, not the
    largest: the design that differs in fewer numbers is the nearer (the knee's strength
    at 0.9 is nearer the default than a design with the strength at 1.0 and the stature
    2 % up)."""
    return float(np.linalg.norm((a - b) / (np.maximum(np.abs(a), np.abs(b)) + 1e-3)))


@dataclass
class Kept:
    """A valid prediction kept by a worker, with its design's numbers."""

    point: np.ndarray
    prediction: Any


@dataclass
class Solver:
    """A worker's builds and kept predictions (see the module docstring)."""

    builds: OrderedDict[str, Any] = field(default_factory=OrderedDict)
    kept: dict[str, OrderedDict[str, Kept]] = field(default_factory=dict)
    """build key -> the design's scenario text -> what was kept (oldest first)."""
    processes: int = 1
    """Processes for a cold prediction's starts (:meth:`Predictor.predict`)."""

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
                self.kept.pop(old, None)
        return key, self.builds[key], time.perf_counter() - start

    def solve_one(self, scenario: Any, start_from: Any = None) -> tuple[Any, dict[str, Any]]:
        """The prediction of ``scenario`` and how it was made (module docstring)."""
        key, predictor, build_s = self.predictor(scenario)
        kept = self.kept.setdefault(key, OrderedDict())
        text = scenario.source_text
        start = time.perf_counter()
        same = kept.get(text)
        if same is not None:
            kept.move_to_end(text)
            prediction, method = same.prediction, "kept"
        else:
            point = design_point(scenario)
            nearest = min(reversed(kept.values()), key=lambda k: change(k.point, point),
                          default=None)  # the latest of equally near ones
            if nearest is not None:
                prediction = predictor.resolve(scenario, nearest.prediction)
                method = "warm"
                if not prediction.success:
                    cold = predictor.predict(scenario, processes=self.processes,
                                              start_from=start_from)
                    method = "warm, then cold"
                    if cold.success or not prediction.best.success:
                        prediction = cold
            else:
                prediction = predictor.predict(scenario, processes=self.processes,
                                               start_from=start_from)
                method = "cold"
            if prediction.success:
                kept[text] = Kept(point, prediction)
                while len(kept) > MAX_KEPT:
                    kept.popitem(last=False)
        info = {"method": method, "build_s": build_s, "solve_s": time.perf_counter() - start,
                "iterations": int(prediction.best.iterations),
                "solver": prediction.best.extra.get("method")}
        return prediction, info

    def find(self, scenario: Any) -> Any:
        """The kept prediction of exactly this scenario (its text), or None."""
        for kept in self.kept.values():
            if scenario.source_text in kept:
                return kept[scenario.source_text].prediction
        return None

    def solve(self, design: Any) -> tuple[Any, Any, dict[str, Any]]:
        """(prediction, unaided twin's prediction or None, info) of a validated design."""
        start = time.perf_counter()
        twin = None
        if design.twin is not None:
            twin, _ = self.solve_one(design.twin)
        prediction, info = self.solve_one(design.scenario,
                                          twin if twin is not None and twin.success else None)
        info["total_s"] = time.perf_counter() - start
        return prediction, twin, info

    def handle(self, kind: str, design: Any) -> Any:
        if kind == "solve":  # encoded here, so that the server never does
            from sitstand.designer.results import prediction_bytes

            prediction, twin, info = self.solve(design)
            return prediction_bytes(prediction, twin, design.goal, info)
        if kind == "zip":
            prediction = self.find(design.scenario)  # the rise on the page, as it is
            if prediction is None:
                prediction, _, _ = self.solve(design)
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


def serve(conn: Connection, processes: int = 1) -> None:
    """A worker process's loop: ``(job id, session, kind, design)`` in, ``(job id, ok,
    result or one-line error)`` out; ``None`` stops it. ``processes``: for a cold
    prediction's starts."""
    import signal

    from sitstand.errors import InputError

    # Ctrl-C in the terminal reaches the whole process group: the server stops the
    # workers itself, after answering what it can.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # What a job needs, imported before the first request (the worker starts with the
    # server) and then settled out of the collector's passes.
    import sitstand.designer.results  # noqa: F401
    import sitstand.optimize.interior  # noqa: F401
    import sitstand.optimize.sqp  # noqa: F401
    import sitstand.scenarios.predict  # noqa: F401

    settle_heap()
    solver = Solver(processes=processes)
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):
            return
        if message is None:
            return
        job_id, _session, kind, design = message  # the session pins a page to a worker
        try:
            reply = (job_id, True, solver.handle(kind, design))  # bytes: JSON or a zip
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
        process = self.pool.context.Process(target=serve,
                                            args=(child, self.pool.solve_processes),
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
        self.solve_processes = max(1, default_processes() // len(self.workers))
        """Processes each worker's cold predictions use: the cores shared among the
        workers (the warm re-solves, one process each, are most of a session)."""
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
