"""The results folder's OpenSim files, checked by OpenSim itself (in a subprocess).

``motion.mot`` and ``grf.mot`` must load in OpenSim's ``TimeSeriesTable``, ``model.osim``
must load, and OpenSim's InverseDynamicsTool on our motion with our model must give our
torques to 1e-3 N·m: without loads the open human's; with ``external_loads.xml`` (feet on
the foot, welded to the ground, at the centre of pressure; device tip on the rod) the
same, the ankle's included (the feet's reaction acts inboard of it), and the shoulder's
moment vanishes (the tip's force is the one that frees it).  A run that starts and
ends in motion and is sampled coarsely checks the refinement and the padding; the same run
written naively (its samples only, pose held) shows that the check can fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from report_synthetic import FEET_COM_X, compare_folder, subject_chain, unaided_run

from sitstand.io.opensim_check import opensim_check
from sitstand.io.opensim_files import read_storage, write_coordinates
from sitstand.report.opensim_export import (
    MAX_STEP_S,
    PAD_S,
    motion_samples,
    motion_window,
    write_opensim_files,
)

TOLERANCE_NM = 1e-3


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return compare_folder(tmp_path_factory)


def _at(run_time: np.ndarray, tool_time: np.ndarray) -> np.ndarray:
    """Indices of the tool's rows at the run's sample times."""
    k = np.searchsorted(tool_time, run_time - 1e-9)
    assert np.allclose(tool_time[k], run_time, atol=1e-9)
    return k


def test_unaided_files_load_and_inverse_dynamics_matches(opensim, folder):
    out, runs, _ = folder
    run, sub = runs["unaided"], out / "unaided"
    motion, grf, model = sub / "motion.mot", sub / "grf.mot", sub / "model.osim"
    report = opensim_check(model, motion=motion, time_range=motion_window(run),
                           tables=[motion, grf])
    assert report.coordinate_names == ("ankle", "knee", "hip")
    assert report.model["constraints"] == []
    foot = report.body("foot")  # the feet's mass at their centre of mass
    assert foot["mass"] == pytest.approx(subject_chain()[2], rel=1e-15)
    assert foot["mass_center"][0] == pytest.approx(FEET_COM_X, rel=1e-15)
    t = run.trajectory["time_s"]
    table = report.tables[str(motion)]
    assert table["labels"] == ["ankle", "knee", "hip"] and table["in_degrees"] == "yes"
    pads = round(PAD_S / MAX_STEP_S)
    refined = round((t[-1] - t[0]) / MAX_STEP_S) + 1  # the 100 Hz run written at 1 kHz
    assert table["n_rows"] == refined + 2 * pads
    assert table["time_range"] == pytest.approx([t[0] - PAD_S, t[-1] + PAD_S])
    table = report.tables[str(grf)]
    assert table["labels"][:6] == ["feet_ground_force_vx", "feet_ground_force_vy",
                                   "feet_ground_force_vz", "feet_ground_force_px",
                                   "feet_ground_force_py", "feet_ground_force_pz"]
    assert table["in_degrees"] == "no"

    tool = report.tool
    k = _at(t, tool.time)
    ours = np.column_stack([run.trajectory[f"{j}_tau_Nm"] for j in ("ankle", "knee", "hip")])
    assert np.abs(ours).max() > 50.0  # a real rise
    diff = np.abs(tool.columns(["ankle", "knee", "hip"])[k] - ours).max()
    assert diff < TOLERANCE_NM, f"OpenSim's inverse dynamics differs by {diff:.3g} N·m"

    # the feet's reaction acts on the welded foot, inboard of the ankle: nothing changes
    loaded = opensim_check(model, motion=motion, external_loads=sub / "external_loads.xml",
                           time_range=motion_window(run)).tool
    assert loaded is not None
    got = loaded.columns(["ankle", "knee", "hip"])[_at(t, loaded.time)]
    assert np.abs(got - ours).max() < TOLERANCE_NM


def test_aided_files_with_the_device_and_its_tip_load(opensim, folder):
    out, runs, _ = folder
    run, sub = runs["aided-spring"], out / "aided-spring"
    motion = sub / "motion.mot"
    report = opensim_check(sub / "model.osim", motion=motion,
                           external_loads=sub / "external_loads.xml",
                           time_range=motion_window(run), tables=[motion, sub / "grf.mot"])
    names = ("ankle", "knee", "hip", "shoulder", "device")
    assert report.coordinate_names == names
    assert report.model["constraints"] == ["device_tip_on_ground"]
    assert report.tables[str(motion)]["labels"] == list(names)
    labels = report.tables[str(sub / "grf.mot")]["labels"]
    assert "device_ground_force_vy" in labels and "feet_ground_force_vy" in labels

    tool = report.tool
    t = run.trajectory["time_s"]
    k = _at(t, tool.time)
    traj = run.trajectory
    # the run starts and ends accelerating (a cosine rise): the padding must cope
    assert abs(traj["knee_qdd_rad_s2"][0]) > 0.5 and abs(traj["knee_qdd_rad_s2"][-1]) > 0.5
    for name, ours in (("knee", traj["knee_tau_Nm"]), ("hip", traj["hip_tau_Nm"]),
                       ("device", traj["device_force_N"]), ("shoulder", 0 * t),
                       ("ankle", 0 * t)):  # both passive: the tip's force frees them
        diff = np.abs(tool.column(name)[k] - ours).max()
        assert diff < TOLERANCE_NM, f"{name}: OpenSim differs by {diff:.3g}"
    assert np.abs(traj["device_force_N"]).max() > 50.0


def test_a_coarse_run_that_starts_and_ends_moving(opensim, tmp_path):
    # 25 Hz samples of the rise from 0.32 s to 1.68 s: fast at both ends
    run = unaided_run(samples=51, window=(8, 43))
    t = run.trajectory["time_s"]
    assert abs(run.trajectory["knee_qd_rad_s"][0]) > 0.5
    assert abs(run.trajectory["knee_qd_rad_s"][-1]) > 0.5
    write_opensim_files(tmp_path, run)
    names, time, q = motion_samples(run)
    assert np.diff(time).max() <= MAX_STEP_S * (1 + 1e-9)
    stored = read_storage(tmp_path / "motion.mot")
    k = _at(t, stored.time)  # the run's samples are all there, exactly
    q_run = np.column_stack([run.trajectory[f"{j}_q_rad"] for j in names])
    assert np.abs(np.radians(stored.data[k]) - q_run).max() < 1e-12

    # the naive file: the run's samples only, the pose held before and after
    n_pad = round(PAD_S / 0.04)
    held = np.concatenate([t[0] - 0.04 * np.arange(n_pad, 0, -1), t,
                           t[-1] + 0.04 * np.arange(1, n_pad + 1)])
    q_held = np.vstack([np.repeat(q_run[:1], n_pad, 0), q_run, np.repeat(q_run[-1:], n_pad, 0)])
    write_coordinates(tmp_path / "naive.mot", held, {n: q_held[:, i] for i, n in enumerate(names)})

    ours = np.column_stack([run.trajectory[f"{j}_tau_Nm"] for j in names])
    diffs = {}
    for label in ("motion", "naive"):
        tool = opensim_check(tmp_path / "model.osim", motion=tmp_path / f"{label}.mot",
                             time_range=motion_window(run)).tool
        diffs[label] = np.abs(tool.columns(list(names))[_at(t, tool.time)] - ours).max()
    assert diffs["motion"] < TOLERANCE_NM, diffs
    assert diffs["naive"] > 100 * TOLERANCE_NM, diffs  # the check can fail
