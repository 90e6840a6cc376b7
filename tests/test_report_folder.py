"""The results folder: layout, exact tables, JSON, atomic writing and refusals."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from report_synthetic import aided_run, compare_folder, unaided_run

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.errors import InputError
from sitstand.io.atomic import new_partial
from sitstand.io.osim_model import six_bar_chain
from sitstand.mechanism.chain import parameter_vector
from sitstand.mechanism.human_device import human_device_loop
from sitstand.report import check_output_folder, write_results
from sitstand.report.run import json_ready, split_device_chain
from sitstand.report.tables import read_trajectory_csv

RUN_FILES = ("trajectory.csv", "summary.json", "model.osim", "motion.mot", "grf.mot",
             "external_loads.xml", "id_setup.xml", "README.txt", "joint_angles.png",
             "joint_torques.png", "ground_reactions.png", "com_cop.png", "animation.gif",
             "snapshots.png")
DEVICE_FILES = ("device.png", "singularity.png")


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return compare_folder(tmp_path_factory)


def test_compare_layout(folder):
    out, runs, _ = folder
    for name in runs:
        for file in RUN_FILES:
            assert (out / name / file).is_file(), f"{name}/{file}"
    assert all((out / "aided-spring" / f).is_file() for f in DEVICE_FILES)
    assert not any((out / "unaided" / f).exists() for f in DEVICE_FILES)  # no device data
    for file in ("report.html", "summary.json", "comparison.json", "solver.log",
                 "joint_torques.png", "device.png"):
        assert (out / file).is_file(), file
    # nothing left beside it: the partial folder was renamed, not copied
    assert sorted(p.name for p in out.parent.iterdir()) == ["compare"]


def test_trajectory_csv_reads_back_bit_for_bit(folder):
    out, runs, _ = folder
    for name, run in runs.items():
        table = read_trajectory_csv(out / name / "trajectory.csv")
        assert list(table)[0] == "time_s"
        assert set(table) == set(run.trajectory)
        for key, values in run.trajectory.items():
            assert np.array_equal(table[key], np.asarray(values), equal_nan=True), key
    header = (out / "aided-spring" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:5] == ["time_s", "ankle_q_rad", "ankle_qd_rad_s", "ankle_qdd_rad_s2",
                          "knee_q_rad"]
    assert "device_length_m" in header and "feet_grf_y_N" in header


def test_json_files(folder):
    out, runs, _ = folder
    top = json.loads((out / "summary.json").read_text())
    assert list(top["runs"]) == list(runs)
    for name, run in runs.items():
        own = json.loads((out / name / "summary.json").read_text())
        assert own == json_ready(run.summary) == top["runs"][name]
        assert own["solver"]["objective"] is None  # NaN is not JSON: written as null
        assert own["scenario"] == name
    comparison = json.loads((out / "comparison.json").read_text())
    assert comparison["knee_peak_reduction_pct"] == 2.7
    assert comparison["unaided"]["peak_abs_torque_Nm"]["knee"] == pytest.approx(
        float(np.abs(runs["unaided"].trajectory["knee_tau_Nm"]).max()))


def test_single_run_layout_and_overwrite(tmp_path):
    run = unaided_run(samples=41)
    steps: list[str] = []
    out = write_results(tmp_path / "a" / "b", run, frames=3, snapshots=2, progress=steps.append)
    assert out == tmp_path / "a" / "b"
    for file in RUN_FILES + ("report.html",):
        assert (out / file).is_file(), file
    assert not (out / "comparison.json").exists() and not (out / "solver.log").exists()
    assert steps[0].startswith("unaided:") and steps[-1] == "finishing"
    assert oct(out.stat().st_mode & 0o777) != oct(0o700)  # not mkdtemp's private mode

    with pytest.raises(InputError, match="exists .*--overwrite"):
        write_results(out, run)
    (out / "notes.txt").write_text("mine")  # a file sitstand did not write: kept
    with pytest.raises(InputError, match=r"holds files sitstand did not write \(notes.txt\)"):
        write_results(out, run, overwrite=True)
    assert (out / "notes.txt").read_text() == "mine"
    (out / "notes.txt").unlink()
    (out / "report.html").write_text("old")
    write_results(out, {"unaided": run}, overwrite=True, frames=2, snapshots=2)
    assert (out / "report.html").read_text() != "old"
    assert sorted(p.name for p in out.parent.iterdir()) == ["b"]  # no lock, no partial


def test_unwritable_or_bad_folders_are_refused_before_any_work(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for bad, message in ((a_file, "not a folder"), (a_file / "out", "not a folder")):
        with pytest.raises(InputError, match=message):
            check_output_folder(bad)
        with pytest.raises(InputError, match=message):
            write_results(bad, unaided_run(samples=11))
    if os.geteuid() == 0:
        locked = Path("/sys/sitstand-report-test")  # root may not create folders in sysfs
    else:
        (tmp_path / "locked").mkdir(mode=0o500)
        locked = tmp_path / "locked" / "out"
    with pytest.raises(InputError, match="cannot write in"):
        check_output_folder(locked)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"] + (
        [] if os.geteuid() == 0 else ["locked"])


def test_bad_runs_are_refused_before_anything_is_written(tmp_path):
    run = unaided_run(samples=21)
    short = dict(run.trajectory, knee_tau_Nm=run.trajectory["knee_tau_Nm"][:-1])
    missing = {k: v for k, v in run.trajectory.items() if k != "hip_q_rad"}
    cases = [
        (replace(run, trajectory=short), r"unaided\.trajectory\.knee_tau_Nm: shape"),
        (replace(run, trajectory=missing), r"unaided\.trajectory\.hip_q_rad: missing"),
        (replace(run, name="a b"), "name must be"),
        (replace(run, geometry=dict(run.geometry, thigh_m=-1.0)), r"geometry\.thigh_m"),
    ]
    for bad, message in cases:
        with pytest.raises(InputError, match=message):
            write_results(tmp_path / "out", bad)
    with pytest.raises(InputError, match="runs.x: the run is named"):
        write_results(tmp_path / "out", {"x": run})
    with pytest.raises(InputError, match="frames"):
        write_results(tmp_path / "out", run, frames=1)
    assert list(tmp_path.iterdir()) == []


def test_a_failure_midway_leaves_nothing(tmp_path):
    def fail(step: str) -> None:
        if step.endswith("figures"):
            raise RuntimeError("disk full")

    with pytest.raises(RuntimeError, match="disk full"):
        write_results(tmp_path / "out", unaided_run(samples=21), progress=fail)
    assert list(tmp_path.iterdir()) == []


def test_a_killed_process_leaves_no_folder_under_the_final_name(tmp_path):
    out = tmp_path / "results"
    script = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from report_synthetic import unaided_run
        from sitstand.report import write_results

        def progress(step):
            print(step, flush=True)
            if step.endswith("figures"):
                time.sleep(60)  # the parent kills us here, midway

        write_results({str(out)!r}, unaided_run(samples=21), progress=progress)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        seen = []
        deadline = time.monotonic() + 60
        assert proc.stdout is not None
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            seen.append(line.strip())
            if line.strip().endswith("figures"):
                break
        assert seen and seen[-1].endswith("figures"), seen
        partial = [p for p in tmp_path.iterdir() if p.name.startswith(".results.partial-")]
        assert len(partial) == 1 and (partial[0] / "trajectory.csv").is_file()  # midway
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    assert not out.exists()
    # The next write of the same folder deletes what the killed process left behind.
    write_results(out, unaided_run(samples=21))
    assert out.is_dir()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".results.")] == []


def test_a_live_writers_partial_folder_is_left_alone(tmp_path):
    out = tmp_path / "results"
    mine = new_partial(out)  # this process is alive: its folder is not stale
    write_results(out, unaided_run(samples=21))
    assert mine.is_dir() and out.is_dir()


def test_nan_and_numpy_values_become_json():
    value = {"a": np.float64("nan"), "b": [np.int64(3), math.inf], "c": np.array([1.0, 2.0]),
             "d": (np.bool_(True), None)}
    assert json_ready(value) == {"a": None, "b": [3, None], "c": [1.0, 2.0], "d": [True, None]}
    json.dumps(json_ready(value), allow_nan=False)


def test_a_run_with_angles_only(tmp_path):
    """The least a run can hold: time and the three angles (no rates, torques or loads)."""
    full = unaided_run(samples=31)
    keep = ("time_s", "ankle_q_rad", "knee_q_rad", "hip_q_rad")
    run = replace(full, trajectory={k: full.trajectory[k] for k in keep},
                  summary={"scenario": "bare", "where": Path("x")})
    out = write_results(tmp_path / "bare", run, frames=4, snapshots=2)
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["joint_angles.png", "snapshots.png"]
    assert not (out / "grf.mot").exists()  # no loads to write
    assert (out / "motion.mot").is_file() and (out / "model.osim").is_file()
    assert json.loads((out / "summary.json").read_text()) == {"scenario": "bare", "where": "x"}


def test_the_device_coordinates_must_close_the_models_loop(tmp_path):
    run = aided_run(samples=21)
    shifted = dict(run.trajectory, shoulder_q_rad=run.trajectory["shoulder_q_rad"] + np.pi / 2)
    with pytest.raises(InputError, match=r"shoulder_q_rad: 1.57 from the loop closure"):
        write_results(tmp_path / "out", replace(run, trajectory=shifted))
    wrapped = dict(run.trajectory, shoulder_q_rad=run.trajectory["shoulder_q_rad"] - 2 * np.pi)
    write_results(tmp_path / "ok", replace(run, trajectory=wrapped), frames=2, snapshots=2)
    with pytest.raises(InputError, match="split_device_chain"):
        write_results(tmp_path / "out", replace(run, chain=six_bar_chain(run.chain,
                                                                         run.device_spec)))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok"]


def test_split_device_chain_inverts_six_bar_chain():
    body = three_link_body(Subject(mass_kg=64.0, height_m=1.68, sex="female"))
    closed = human_device_loop(body, ground_point_x=0.3)
    human, spec = split_device_chain(closed.chain, closed.loops[0].ground)
    rebuilt = six_bar_chain(human, spec)
    assert rebuilt.joint_names == closed.chain.joint_names
    assert np.array_equal(parameter_vector(rebuilt), parameter_vector(closed.chain))
    assert np.array_equal(parameter_vector(human), parameter_vector(human_chain(body)))
    assert human.end.a == body.hat.length_m
    with pytest.raises(InputError, match="expected joints"):
        split_device_chain(human, (0.3, 0.0, 0.0))
