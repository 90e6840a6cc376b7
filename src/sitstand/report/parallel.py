"""Run independent rendering jobs (figures, animations) side by side in forked processes.

A results folder's figures, animation and snapshots are independent files, each a few
tenths of a second of matplotlib; on the 2 cores of a typical machine they take half the
time side by side. Forked children see the parent's data as it is (nothing is pickled
on the way in); each job's return value (a list of paths, say) comes back through a pipe.
Without ``fork``, with ``processes = 1`` or inside a daemonic process (a pool's worker,
which may not have children) the jobs run one after the other here.

A job may need another's result (``needs``): it starts once that job is done, with its
return value as its one argument (the solves of ``sitstand strategies``: three start
from the unaided rise's motion, two need nothing, so those two start at once).
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import traceback
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from multiprocessing.connection import wait
from typing import Any

Job = Callable[[], Any]


def _child(job: Job, send: Any) -> None:
    # No cyclic garbage collection in a job's process: its garbage goes when it exits.
    # matplotlib's figures are cyclic garbage, and each full pass of the collector went
    # over the parent's ~100 000 objects too: 0.1 s of a 0.3 s snapshots job, 11 % of a
    # figure set's. The folder's seven jobs took 8.3 -> 7.2 s of CPU (medians of six,
    # alternating), their processes at most 6 MB larger (89 -> 95 MB).
    gc.disable()
    try:
        send.send((True, job()))
    except OSError as error:  # disk full, read-only...: the parent raises it as it is
        send.send((False, OSError(error.errno, error.strerror, error.filename)))
    except BaseException as error:  # noqa: BLE001 - reported to the parent, which raises
        send.send((False, f"{type(error).__name__}: {error}\n{traceback.format_exc()}"))
    finally:
        send.close()


def default_processes() -> int:
    """The cores this process may use (at least 1)."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # not on Linux
        return max(os.cpu_count() or 1, 1)


def run_jobs(
    jobs: Sequence[Callable[..., Any]], processes: int | None = None,
    needs: Mapping[int, int] | None = None, meanwhile: Callable[[], Any] | None = None,
) -> list[Any]:
    """Run ``jobs`` (callables without arguments, or of one: see ``needs``), at most
    ``processes`` at a time.

    Args:
        needs: job index -> the index of an earlier job whose return value that job
            takes as its one argument. Each free process takes the first job, in the
            order of ``jobs``, whose needed job is done.
        meanwhile: called here once the first jobs have started: this process's own work
            while it would wait for its children (``sitstand strategies`` loads its
            plotting library). Its return value is dropped. Without children, before the
            jobs.

    Returns:
        Each job's return value, in the order of ``jobs``.

    Raises:
        RuntimeError: a job raised; the message is the first failure's, with its
            traceback from the child. Every other job has finished by then (those that
            need a failed one do not run).
        OSError: the first failure was an OSError (disk full...): raised as it was.
        KeyboardInterrupt (or any exception in this process): the running children are
            terminated and reaped first, so that none writes on afterwards.
    """
    count = default_processes() if processes is None else processes
    needs = dict(needs or {})
    if any(not 0 <= j < i for i, j in needs.items()):
        raise ValueError("needs: each job may need an earlier job only")
    if (
        count <= 1
        or len(jobs) <= 1
        or "fork" not in multiprocessing.get_all_start_methods()
        or multiprocessing.current_process().daemon  # a pool's worker may not have children
    ):
        if meanwhile is not None:
            meanwhile()
        here: list[Any] = []
        for i, job in enumerate(jobs):
            here.append(job(here[needs[i]]) if i in needs else job())
        return here
    context = multiprocessing.get_context("fork")
    results: list[Any] = [None] * len(jobs)
    done: set[int] = set()
    failed: set[int] = set()
    failures: list[Any] = []  # messages, or OSErrors
    running: list[tuple[int, Any, Any]] = []
    pending = list(enumerate(jobs))

    def startable() -> tuple[int, Callable[[], Any]] | None:
        for entry in pending:
            index, job = entry
            if index not in needs:
                pending.remove(entry)
                return index, job
            if needs[index] in done:
                pending.remove(entry)
                return index, partial(job, results[needs[index]])
        return None

    def collect(entry: tuple[int, Any, Any]) -> None:
        index, process, receive = entry
        try:
            ok, value = receive.recv()
        except EOFError:  # the child died without a word (killed, or os._exit)
            ok, value = False, "the rendering process ended unexpectedly"
        process.join()
        receive.close()
        if ok:
            results[index] = value
            done.add(index)
        else:
            failures.append(value)
            failed.add(index)

    try:
        while pending or running:
            # Jobs that need a failed one never run (nor those that need them).
            while dropped := [e for e in pending if needs.get(e[0], -1) in failed]:
                for waiting in dropped:
                    pending.remove(waiting)
                    failed.add(waiting[0])
            while len(running) < count and (chosen := startable()) is not None:
                index, job = chosen
                receive, send = context.Pipe(duplex=False)
                process = context.Process(target=_child, args=(job, send), daemon=True)
                process.start()
                send.close()  # the child holds the writing end now
                running.append((index, process, receive))
            if not running:
                break
            if meanwhile is not None:
                meanwhile()
                meanwhile = None
            ready = wait([receive for _, _, receive in running])  # whichever finishes first
            entry = next(e for e in running if e[2] in ready)
            running.remove(entry)
            collect(entry)
    except BaseException:
        for _, process, _receive in running:
            process.terminate()
        for _, process, receive in running:
            process.join()
            receive.close()
        raise
    if failures:
        if isinstance(failures[0], OSError):
            raise failures[0]
        raise RuntimeError(failures[0])
    return results
