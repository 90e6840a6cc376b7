"""``sitstand strategies``: the table's keys, its numbers against each rise's summary, the
results folder's rules and one-line errors (issue 17)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

KEYS = ["strategy", "status", "knee_peak_reduction_pct", "hip_peak_reduction_pct",
        "ankle_peak_reduction_pct", "effort_reduction_pct", "arm_load_body_weight_share",
        "valid"]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from sitstand.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=600)


def test_strategies_writes_the_table(tmp_path: Path) -> None:
    out = tmp_path / "s"
    # three of the five (the grab bar and the device cost as much again; every strategy
    # runs in benchmarks/bench_strategies.py and its library is tested on its own)
    result = run("strategies", "--starts", "1", "--mass", "80", "--out", str(out), "--quiet",
                 "--strategy", "helper", "--strategy", "armrests", "--strategy", "knee-assist")
    assert result.returncode == 0, result.stderr
    table = json.loads((out / "strategies.json").read_text())
    info = json.loads((out / "details.json").read_text())
    assert [e["strategy"] for e in table] == ["armrests", "knee-assist", "helper"]
    for entry, detail in zip(table, info["strategies"], strict=True):
        assert list(entry) == KEYS
        assert entry["valid"] is True and entry["status"] == "solved"
        # recomputed from the two rises' own summaries
        for j in ("knee", "hip", "ankle"):
            u = info["unaided"]["peak_abs_torque_Nm"][j]
            a = detail["peak_abs_torque_Nm"][j]
            assert abs(entry[f"{j}_peak_reduction_pct"] - 100 * (u - a) / u) < 1e-9
        u = info["unaided"]["dynamic_effort_human_joints"]
        a = detail["dynamic_effort_human_joints"] + detail["dynamic_effort_arms"]
        assert (detail["dynamic_effort_arms"] > 0) == (entry["strategy"] in ("armrests",
                                                                            "grab-bar"))
        assert abs(entry["effort_reduction_pct"] - 100 * (u - a) / u) < 1e-9
        assert entry["effort_reduction_pct"] > 0  # every strategy spares effort
        share = detail["load_elsewhere"]["body_weight_share"]
        assert entry["arm_load_body_weight_share"] == share
    weight = info["body_weight_N"]
    assert abs(weight - 80 * 9.81) < 0.01 * weight  # the --mass option reached every rise
    by_name = {e["strategy"]: (e, d["load_elsewhere"]) for e, d in
               zip(table, info["strategies"], strict=True)}
    entry, helper = by_name["helper"]
    assert 0 < helper["peak_force_N"] <= 200.0 + 1e-3
    assert entry["arm_load_body_weight_share"] == helper["peak_force_N"] / weight
    assert by_name["knee-assist"][0]["arm_load_body_weight_share"] == 0.0
    entry, hands = by_name["armrests"]
    assert 0 < hands["peak_force_N"] <= 400.0 * np.hypot(1.0, 0.5) + 1e-3  # normal, friction
    assert 0 < hands["shoulder_strength_use_pct"] <= 100.0 + 1e-4
    # the armrests lower the knee's and the hip's peaks (the literature's direction)
    assert entry["knee_peak_reduction_pct"] > 20 and entry["hip_peak_reduction_pct"] > 20
    marker = json.loads((out / ".sitstand").read_text())
    assert marker["command"] == "strategies"
    assert set(marker["files"]) == {"strategies.json", "details.json", "strategies.png",
                                    "torques.png", "report.html"}
    assert "knee-assist" in (out / "report.html").read_text()


def test_the_command_knows_every_strategy() -> None:
    from sitstand.cli.strategies import STRATEGY_NAMES
    from sitstand.scenarios.strategies import SOLVE_ORDER, STRATEGIES

    assert STRATEGY_NAMES == tuple(STRATEGIES)
    assert sorted(SOLVE_ORDER) == sorted(STRATEGIES)  # each solved, once


def test_strategies_refuses_a_foreign_folder_and_bad_input(tmp_path: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    result = run("strategies", "--out", str(mine), "--overwrite")
    assert result.returncode == 2
    assert (mine / "notes.txt").read_text() == "keep"
    result = run("strategies", "--duration", "-1", "--out", str(tmp_path / "x"))
    assert result.returncode == 2
    assert result.stderr.startswith("error: --duration") and "Traceback" not in result.stderr
    assert not (tmp_path / "x").exists()
    result = run("strategies", "--strength", "knee=7", "--out", str(tmp_path / "y"))
    assert result.returncode == 2 and "--strength" in result.stderr
    result = run("strategies", "--strategy", "crane", "--out", str(tmp_path / "z"))
    assert result.returncode == 2 and "--strategy" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
