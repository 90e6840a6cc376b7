"""The journal and the results table, without Dask."""

from __future__ import annotations

import json
import tomllib

import pyarrow.parquet as pq
import pytest

from sitstand.batch.cases import expand
from sitstand.batch.run import flatten, results_table, solve_case
from sitstand.batch.spec import parse_spec
from sitstand.batch.store import Journal, read_journal, write_table
from sitstand.errors import InputError


def row(cid: str, status: str = "solved") -> dict:
    return {"case_id": cid, "status": status, "feasible": status == "solved", "reason": "",
            "metrics": {"peak_abs_torque_Nm.knee": 1.5}, "seconds": 0.0}


def test_journal_appends_and_reads_back(tmp_path):
    with Journal(tmp_path) as j:
        j.append([row("a"), row("b")])
        j.append([row("c", "infeasible")])
    rows, end, partial = read_journal(tmp_path / "journal.jsonl")
    assert list(rows) == ["a", "b", "c"] and not partial
    assert end == (tmp_path / "journal.jsonl").stat().st_size
    with Journal(tmp_path) as j:
        assert set(j.rows) == {"a", "b", "c"}
        assert j.rows["c"]["status"] == "infeasible"


def test_a_line_cut_by_a_kill_is_dropped_and_truncated_before_appending(tmp_path):
    path = tmp_path / "journal.jsonl"
    whole = json.dumps(row("a")) + "\n"
    cut = json.dumps(row("b"))[:25]  # a kill -9 in the middle of a write
    path.write_text(whole + cut)
    with Journal(tmp_path) as j:
        assert set(j.rows) == {"a"} and j.dropped_partial
        j.append([row("c")])
    lines = path.read_text().splitlines()
    assert [json.loads(x)["case_id"] for x in lines] == ["a", "c"]


def test_a_damaged_middle_line_is_an_error(tmp_path):
    (tmp_path / "journal.jsonl").write_text('{"case_id": "a"\n' + json.dumps(row("b")) + "\n")
    with pytest.raises(InputError, match="damaged"):
        read_journal(tmp_path / "journal.jsonl")


def test_two_sweeps_cannot_write_one_folder(tmp_path):
    with Journal(tmp_path):
        with pytest.raises(InputError, match="another sweep"):
            with Journal(tmp_path):
                pass
    with Journal(tmp_path):  # released
        pass


def test_results_table_rows_and_columns(tmp_path):
    spec = parse_spec(
        tomllib.loads(
            'scenario = "unaided"\nsampling = "grid"\n[set]\nstarts = 1\n'
            '[[vary]]\nkey = "subject.mass_kg"\nvalues = [60.0, 80.0, 45.0]\n'
            '[[vary]]\nkey = "limits.torque_max_Nm.knee"\nvalues = [400.0, 60.0]\n'
        ),
        source="t.toml",
    )
    cases = expand(spec).cases
    rows = {}
    for c in reversed(cases):  # finishing order does not matter
        r = solve_case(c.scenario, cache={})
        r["case_id"] = c.case_id
        rows[c.case_id] = r
    table = results_table(cases, rows, spec.varied_keys)
    cols = table.column_names
    assert cols[:7] == ["case_index", "case_id", "status", "feasible", "reason",
                        "subject.mass_kg", "limits.torque_max_Nm.knee"]
    assert "peak_abs_torque_Nm.knee" in cols and "solver.iterations" in cols
    assert "result.subject.mass_kg" in cols  # the summary's echo of a varied key
    assert not any("time_s" in c for c in cols)  # timings would break reproducibility
    data = table.to_pydict()
    assert data["case_index"] == list(range(6))
    assert data["subject.mass_kg"] == [60.0, 60.0, 80.0, 80.0, 45.0, 45.0]
    assert len(set(data["case_id"])) == 6
    for i in range(6):
        knee, cap = data["peak_abs_torque_Nm.knee"][i], data["limits.torque_max_Nm.knee"][i]
        if data["feasible"][i]:
            assert data["status"][i] in ("solved", "acceptable") and data["reason"][i] == ""
            assert knee <= cap * (1 + 1e-6)
        else:
            assert data["reason"][i]
    # a 60 kg person with a 400 N·m knee stands; an 80 kg one with 60 N·m does not
    assert data["feasible"][0] and not data["feasible"][3]
    assert table.schema.field("feasible").type == "bool"
    write_table(tmp_path, table, csv=True)
    assert pq.read_table(tmp_path / "results.parquet").equals(table)
    assert (tmp_path / "results.csv").read_text().count("\n") == 7


def test_flatten():
    assert flatten({"a": {"b": 1, "c": {"d": None}}, "e": [1, 2], "f": "x"}) == {
        "a.b": 1, "a.c.d": None, "e": "1,2", "f": "x"}
