"""Rendering jobs side by side in forked processes: order, results, failures."""

from __future__ import annotations

import os

import pytest

from sitstand.report.parallel import run_jobs


def test_results_come_back_in_job_order_from_other_processes() -> None:
    jobs = [lambda k=k: (k, os.getpid()) for k in range(5)]
    results = run_jobs(jobs, processes=2)
    assert [k for k, _ in results] == list(range(5))
    assert all(pid != os.getpid() for _, pid in results)  # each ran in a child
    assert run_jobs(jobs, processes=1) == [(k, os.getpid()) for k in range(5)]  # here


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
