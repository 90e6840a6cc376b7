"""predict / compare / design on the command line: outputs, exit codes, bad input."""

from __future__ import annotations

import html
import json
import subprocess
import sys
from pathlib import Path

import pytest


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "from sitstand.cli import main; main()", *args],
        capture_output=True,
        text=True,
        timeout=600,
    )


REQUIRED = {
    "sitstand_version",
    "scenario",
    "subject",
    "duration_s",
    "solver",
    "dynamic_effort",
    "peak_abs_torque_Nm",
    "peak_device_force_N",
    "feet_grf_vertical_N",
    "com_x_m",
    "required_friction",
    "min_singularity_measure",
    "constraint_violation_max",
}


def test_predict_writes_the_agreed_summary(tmp_path: Path) -> None:
    out = tmp_path / "p"
    result = run(
        "predict",
        "--scenario",
        "unaided",
        "--mass",
        "82",
        "--height",
        "1.8",
        "--starts",
        "2",
        "--frames",
        "4",
        "--out",
        str(out),
        "--json",
    )
    assert result.returncode == 0, result.stderr
    printed = json.loads(result.stdout)
    on_disk = json.loads((out / "summary.json").read_text())
    assert REQUIRED <= set(on_disk) and printed == on_disk
    assert on_disk["subject"] == {"mass_kg": 82.0, "height_m": 1.8, "sex": "male"}
    assert on_disk["solver"]["status"] == "solved" and on_disk["solver"]["starts"] == 2
    assert (out / "trajectory.csv").exists() and (out / "report.html").exists()
    again = run("predict", "--scenario", "unaided", "--out", str(out), "--frames", "4")
    assert again.returncode == 2 and "exists" in again.stderr


def test_compare_writes_comparison_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "c"
    result = run("compare", "--out", str(out), "--starts", "1", "--frames", "4", "--quiet")
    assert result.returncode == 0, result.stderr
    assert result.stdout == ""
    comparison = json.loads((out / "comparison.json").read_text())
    for key in (
        "knee_peak_reduction_pct",
        "hip_peak_reduction_pct",
        "ankle_peak_reduction_pct",
        "effort_reduction_pct",
        "any_joint_peak_higher_with_device",
    ):
        assert key in comparison
    assert comparison["unaided"]["duration_s"] == comparison["aided"]["duration_s"]
    summary = json.loads((out / "summary.json").read_text())
    assert REQUIRED <= set(summary) and set(summary["runs"]) == {"unaided", "aided"}
    # The aided rise also starts from the unaided one (same task), and says so: the heel
    # binds, so the full problem starts from the relaxed optima, each naming the starts
    # that reached it.
    log = (out / "solver.log").read_text()
    aided_log = log[log.index("[aided"):]
    assert summary["runs"]["aided"]["solver"]["starts"] == aided_log.count("  start ") >= 1
    assert "start the relaxed optimum 1 (reached from " in aided_log
    assert "the unaided motion" in aided_log


def test_a_failed_solve_writes_its_summary_and_exits_1(tmp_path: Path) -> None:
    scenario = tmp_path / "weak.toml"
    text = (Path(__file__).parents[1] / "src/sitstand/scenarios/presets/unaided.toml").read_text()
    scenario.write_text(
        text.replace("[criterion]", "[limits.torque_max_Nm]\nknee = 10.0\n\n[criterion]")
    )
    out = tmp_path / "f"
    result = run(
        "predict", "--scenario", str(scenario), "--starts", "1", "--frames", "4", "--out", str(out)
    )
    assert result.returncode == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["solver"]["status"] != "solved"


@pytest.mark.parametrize(
    "args, message",
    [
        (["predict", "--scenario", "sideways"], "neither a file nor a preset"),
        (["predict", "--mass", "-3"], "--mass: must be within 20-250 kg"),
        (["predict", "--height", "3.2"], "--height: must be within 1-2.3 m"),
        (["compare", "--subject", "no-such.toml"], "no such file"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args: list[str], message: str, tmp_path: Path) -> None:
    out = tmp_path / "x"
    result = run(*args, "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_unwritable_output_is_refused_before_solving(tmp_path: Path) -> None:
    result = run("predict", "--out", "/proc/sitstand-cannot-write-here")
    assert result.returncode == 2 and "Traceback" not in result.stderr


def test_design_sizes_the_spring_and_sweeps(tmp_path: Path) -> None:
    out = tmp_path / "d"
    result = run(
        "design",
        "--out",
        str(out),
        "--starts",
        "1",
        "--frames",
        "4",
        "--ground-points",
        "0.2,0.3",
        "--stiffness-factors",
        "1",
    )
    assert result.returncode == 0, result.stderr
    assert "spring: k =" in result.stdout and "needs friction" in result.stdout
    record = json.loads((out / "design.json").read_text())
    # each run's capacity use over the rise, and the design section opening the report
    assert (out / "aided" / "capacity_use.png").is_file()
    assert (out / "unaided" / "capacity_use.png").is_file()
    page = (out / "report.html").read_text()
    assert page.index('id="design"') < page.index("<h2>Metrics</h2>")
    assert html.escape(record["verdict"]) in page
    # the default subject rises alone within strength; the min-effort device overloads
    # the ankle's dorsiflexors (130 %), and the verdict says so rather than "can stand up"
    assert record["unaided_within_strength"] is True
    assert "can stand up alone within their strength" in record["verdict"]
    assert "needs more than their modelled strength (ankle" in record["verdict"]
    spring = record["design"]["spring"]
    assert spring["stroke_m"] > 0 and spring["energy_J"] > 0
    assert spring["locking_length_m"] >= spring["shortest_length_m"]
    sweep = record["design"]["sweep"]
    assert [p["ground_x_m"] for p in sweep if not p["co_designed"]] == [0.2, 0.3]
    assert all(p["status"] == "solved" for p in sweep)
    assert (out / "design_sweep.csv").read_text().count("\n") == 4
    # The co-designed point is re-solved as the sweep's last row, and reproduces the
    # headline (it once got effort 10 719 from one cold start against the headline's 7 834).
    headline = json.loads((out / "summary.json").read_text())
    co = sweep[-1]
    assert co["co_designed"] and [p["co_designed"] for p in sweep].count(True) == 1
    assert co["ground_x_m"] == pytest.approx(headline["design"]["ground_x_m"])
    assert co["stiffness_N_m"] == pytest.approx(headline["design"]["stiffness_N_m"])
    assert co["objective"] == pytest.approx(headline["solver"]["objective"], rel=1e-3)
    assert co["effort"] == pytest.approx(headline["dynamic_effort_human_joints"], rel=1e-3)
    assert co["free_length_m"] == pytest.approx(headline["design"]["free_length_m"], rel=1e-3)


def test_compare_takes_the_aided_scenario_files_subject(tmp_path: Path) -> None:
    """The unaided twin gets the aided file's [subject], not the unaided preset's."""
    presets = Path(__file__).parents[1] / "src/sitstand/scenarios/presets"
    scenario = tmp_path / "heavy-spring.toml"
    scenario.write_text((presets / "aided-spring.toml").read_text().replace(
        "mass_kg = 70.0", "mass_kg = 90.0", 1))
    out = tmp_path / "c"
    result = run("compare", "--scenario", str(scenario), "--starts", "1", "--frames", "4",
                 "--out", str(out), "--quiet")
    assert result.returncode == 0, result.stderr
    runs = json.loads((out / "summary.json").read_text())["runs"]
    assert runs["unaided"]["subject"]["mass_kg"] == runs["aided"]["subject"]["mass_kg"] == 90.0
