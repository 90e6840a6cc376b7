"""Rendering jobs side by side in forked processes: order, results, failures."""

from __future__ import annotations

import gc
import os

import pytest

from sitstand.report.parallel import run_jobs


def test_results_come_back_in_job_order_from_other_processes() -> None:
    jobs = [lambda k=k: (k, os.getpid()) for k in range(5)]
    results = run_jobs(jobs, processes=2)
    assert [k for k, _ in results] == list(range(5))
    assert all(pid != os.getpid() for _, pid in results)  # each ran in a child
    assert run_jobs(jobs, processes=1) == [(k, os.getpid()) for k in range(5)]  # here


def test_a_job_runs_without_the_cyclic_collector_and_the_parent_keeps_it() -> None:
    assert gc.isenabled()
    assert run_jobs([gc.isenabled, gc.isenabled], processes=2) == [False, False]
    assert gc.isenabled()


def test_a_failing_job_raises_with_its_message_after_the_others_finish(tmp_path) -> None:
    def fails() -> None:
        raise ValueError("no such axis")

    def writes() -> None:
        (tmp_path / "done").write_text("yes")

    with pytest.raises(RuntimeError, match="ValueError: no such axis"):
        run_jobs([fails, writes], processes=2)
    assert (tmp_path / "done").read_text() == "yes"


def test_a_child_that_dies_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="ended unexpectedly"):
        run_jobs([lambda: os._exit(3), lambda: 1], processes=2)


def test_a_job_that_needs_another_starts_with_its_result(tmp_path) -> None:
    def first() -> int:
        return os.getpid()

    def second(pid: int) -> tuple[int, int]:
        return pid, os.getpid()

    jobs = [first, lambda: "free", second, second]
    for processes in (2, 1):
        pid, free, (a, b), (c, _) = run_jobs(jobs, processes=processes, needs={2: 0, 3: 0})
        assert free == "free" and a == c == pid
        assert (b != pid) == (processes == 2)  # its own process, or here

    def fails() -> int:
        raise ValueError("no unaided rise")

    def records(_result: int) -> None:
        (tmp_path / "ran").write_text("yes")

    with pytest.raises(RuntimeError, match="no unaided rise"):
        run_jobs([fails, lambda: 1, records], processes=2, needs={2: 0})
    assert not (tmp_path / "ran").exists()  # what needs a failed job never runs
    with pytest.raises(ValueError, match="an earlier job only"):
        run_jobs([first, second], needs={0: 1})


def test_meanwhile_runs_here_once_while_the_children_work(tmp_path) -> None:
    calls: list[int] = []
    for processes in (2, 1):
        calls.clear()
        results = run_jobs([lambda: os.getpid()] * 3, processes=processes,
                           meanwhile=lambda: calls.append(os.getpid()))
        assert calls == [os.getpid()] and len(results) == 3
