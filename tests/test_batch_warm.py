"""Warm-started sweeps (``warm_start = true``): every case re-solved from its
representative's prediction, the rows independent of the workers and of the order of
the cases, at the optimum of each case's own cold prediction."""

from __future__ import annotations

import dataclasses
import tomllib

import pyarrow.parquet as pq

from sitstand.batch.cases import case_id, expand
from sitstand.batch.report import write_report
from sitstand.batch.run import (
    predict_representative,
    representatives,
    run_sweep,
    solve_case,
)
from sitstand.batch.spec import parse_spec

SPEC = """
{warm}
scenario = "{scenario}"
sampling = "latin-hypercube"
cases = {cases}
seed = 3
[[vary]]
key = "subject.mass_kg"
range = [55.0, 100.0]
[[vary]]
key = "subject.height_m"
range = [1.55, {height_max}]
[[vary]]
key = "subject.sex"
values = ["male", "female"]
"""


def spec(scenario: str, cases: int, warm: bool = True):
    text = SPEC.format(warm="warm_start = true" if warm else "", scenario=scenario,
                       cases=cases, height_max=1.8 if scenario.startswith("aided") else 1.9)
    return parse_spec(tomllib.loads(text), source="warm.toml", text=text)


def rows(cases, warm: bool, order=None) -> dict[str, dict]:
    """Each case's row, solved in ``order`` (indices) on one fresh cache."""
    reps = representatives(cases, central=warm)
    cache: dict = {}
    out = {}
    for k in order if order is not None else range(len(cases)):
        out[cases[k].case_id] = solve_case(cases[k].scenario, reps[k], cache=cache, warm=warm)
    return out


def relative(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def test_warm_rows_follow_the_representative_whatever_the_order():
    cases = expand(spec("unaided", 5)).cases
    reps = representatives(cases, central=True)
    rep_ids = [case_id(r) for r in reps]
    forward = rows(cases, warm=True)
    backward = rows(cases, warm=True, order=range(len(cases) - 1, -1, -1))
    for c in cases:
        assert forward[c.case_id]["metrics"] == backward[c.case_id]["metrics"]  # bit for bit
    # a representative is its own prediction; every other case starts from its sex's
    anchors = {c.case_id for c in cases if case_id(c.scenario) in rep_ids}
    assert len(anchors) == len({c.scenario.subject.sex for c in cases}) == 2
    for c, rep, rep_id in zip(cases, reps, rep_ids):
        row = forward[c.case_id]
        assert rep.subject.sex == c.scenario.subject.sex
        if c.case_id in anchors:  # predicted from its own starts
            assert row["metrics"]["solver.warm_from"] == ""
        else:
            assert row["metrics"]["solver.warm_from"] == rep_id
            assert row["metrics"]["solver.starts"] == 1
    # at each case's own cold optimum (the unaided rise has one)
    cold = rows(cases, warm=False)
    for c in cases:
        w, k = forward[c.case_id], cold[c.case_id]
        assert w["status"] == k["status"] == "solved"
        assert relative(w["metrics"]["solver.objective"], k["metrics"]["solver.objective"]) < 1e-6
        assert "solver.warm_from" not in k["metrics"]


def test_warm_spring_cases_reach_their_cold_optimum():
    """As on the aided-spring population sweep of ``make bench`` (docs/sweeps.md): the
    cold rows' statuses, and objectives within 1.5e-8 of theirs (30 cases)."""
    cases = expand(spec("aided-spring", 4)).cases
    warm = rows(cases, warm=True)
    cold = rows(cases, warm=False)
    for c in cases:
        w, k = warm[c.case_id], cold[c.case_id]
        assert w["status"] == k["status"], (w["reason"], k["reason"])
        assert w["feasible"]
        assert relative(w["metrics"]["solver.objective"], k["metrics"]["solver.objective"]) < 1e-6
        assert relative(w["metrics"]["peak_abs_torque_Nm.knee"],
                        k["metrics"]["peak_abs_torque_Nm.knee"]) < 1e-4
    assert sum(warm[c.case_id]["metrics"]["solver.method"] == "sqp" for c in cases) >= 2


def test_warm_sweep_on_two_workers_equals_one_and_takes_nothing_from_a_cold_journal(tmp_path):
    warm = spec("unaided", 8)
    two = run_sweep(warm, tmp_path / "two", workers=2, progress=False, chunk=2)
    one = run_sweep(warm, tmp_path / "one", workers=1, progress=False, chunk=5)
    assert two.ran == one.ran == 8
    a = (tmp_path / "two" / "results.parquet").read_bytes()
    assert a == (tmp_path / "one" / "results.parquet").read_bytes()
    table = pq.read_table(tmp_path / "two" / "results.parquet").to_pydict()
    assert table["solver.warm_from"].count("") == 2  # a central case of each sex
    write_report(tmp_path / "two")
    text = (tmp_path / "two" / "report" / "report.md").read_text()
    assert "6 of 8 cases were re-solved from a central case" in text
    by_sqp = sum(m == "sqp" and w != "" for m, w in zip(table["solver.method"],
                                                       table["solver.warm_from"]))
    assert f"the SQP answered {by_sqp}; {6 - by_sqp} took a cold solve" in text
    # A cold sweep's journal holds other rows: the same folder run warm solves every case.
    cold = run_sweep(spec("unaided", 8, warm=False), tmp_path / "mixed", workers=1,
                     progress=False)
    assert cold.ran == 8
    again = run_sweep(warm, tmp_path / "mixed", workers=1, progress=False)
    assert again.ran == 8 and again.skipped == 0
    assert (tmp_path / "mixed" / "results.parquet").read_bytes() == a


def test_a_shipped_representative_gives_the_rows_it_would_have_given_here():
    """The sweep predicts each representative once and ships it to its cases' tasks:
    their rows are those of a worker that predicts it itself, bit for bit."""
    cases = expand(spec("unaided", 4)).cases
    reps = representatives(cases, central=True)
    shipped = predict_representative(reps[0])
    here: dict = {}
    there: dict = {}
    for c, rep in zip(cases, reps):
        if rep is not reps[0]:
            continue
        mine = solve_case(c.scenario, rep, cache=here, warm=True)
        theirs = solve_case(c.scenario, rep, cache=there, warm=True, previous=shipped)
        assert mine["metrics"] == theirs["metrics"]
    assert there[("warm", case_id(reps[0]))] is shipped  # not predicted again


def test_the_cases_of_a_representative_that_was_not_solved_are_predicted_cold():
    """No optimum to start from: each case is predicted from its own starts, its row
    the cold sweep's, and it says it started from nothing."""
    cases = expand(spec("unaided", 4)).cases
    reps = representatives(cases, central=True)
    shipped = predict_representative(reps[0])
    failed = dataclasses.replace(
        shipped, best=dataclasses.replace(shipped.best, status="infeasible"))
    others = [(c, rep) for c, rep in zip(cases, reps)
              if rep is reps[0] and case_id(c.scenario) != case_id(rep)]
    assert others
    for c, rep in others:
        row = solve_case(c.scenario, rep, cache={}, warm=True, previous=failed)
        cold = solve_case(c.scenario, rep, cache={})
        assert row["metrics"]["solver.warm_from"] == ""
        assert {k: v for k, v in row["metrics"].items() if k != "solver.warm_from"} == (
            cold["metrics"])
