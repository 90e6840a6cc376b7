"""The OpenSim round trip of real predictions: a results folder run through OpenSim.

For the unaided and the aided-spring preset (one start each), a run folder's tables and
OpenSim files are written as ``sitstand predict`` writes them (``report.folder`` calls the
same two functions; the figures are left out, they cost the most and OpenSim reads none of
them; ``tests/test_report_folder.py`` checks the full folder's files); then OpenSim's
InverseDynamicsTool runs from
the folder's own ``id_setup.xml`` (in a subprocess, as the GUI runs it: model, motion,
external loads, time range and filter all from that file) and every coordinate of the
model is matched against ``trajectory.csv``: within 1e-2 N·m (N for the device's slide)
at the median sample and 1 N·m at every sample.  A joint the scenario leaves passive has
no torque column: OpenSim must find no moment there.

What is left at the samples is OpenSim differentiating quintic splines through
``motion.mot``: our cubic B-spline's third derivative jumps at its knots, which the
splines smooth over a few samples; the error is proportional to the motion's step
(measured on the unaided preset at the knot t = 0.25 s: ankle 0.53 N·m with 100 Hz
samples, 0.26 at 200 Hz, 0.11 at 500 Hz, 0.053 at 1 kHz, what is written).

The feet's reaction is checked too, by freeing the foot: the same model with a planar
joint in place of the weld gives the foot's three residuals, which vanish only if
``grf.mot``'s force, its point on the floor (the ankle's height below the ankle) and the
foot's mass balance what the ankle passes down.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sitstand.io.opensim_check import opensim_check
from sitstand.report.opensim_export import ID_SETUP, README, write_opensim_files
from sitstand.report.prediction import run_result
from sitstand.report.tables import read_trajectory_csv, write_trajectory_csv
from sitstand.scenarios.predict import predict
from sitstand.scenarios.scenario import load_scenario

MEDIAN_NM = 1e-2
EVERY_NM = 1.0
PRESETS = ("unaided", "aided-spring")


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, tuple[Path, object]]:
    out = {}
    for name in PRESETS:
        scenario = load_scenario(name)
        prediction = predict(scenario, starts=1)
        assert prediction.summary["solver"]["status"] == "solved", name
        folder = tmp_path_factory.mktemp(name)
        run = run_result(prediction)
        write_trajectory_csv(folder / "trajectory.csv", run.trajectory)
        write_opensim_files(folder, run)
        out[name] = (folder, scenario)
    return out


def _rows_at(run_time: np.ndarray, tool_time: np.ndarray) -> np.ndarray:
    k = np.searchsorted(tool_time, run_time - 1e-9)
    assert np.allclose(tool_time[k], run_time, atol=1e-9)
    return k


def _ours(traj: dict[str, np.ndarray], coordinate: str) -> np.ndarray:
    """trajectory.csv's generalised force of a coordinate; 0 for a passive joint."""
    key = "device_force_N" if coordinate == "device" else f"{coordinate}_tau_Nm"
    return traj.get(key, np.zeros_like(traj["time_s"]))


@pytest.mark.parametrize("name", PRESETS)
def test_inverse_dynamics_from_the_folders_setup_matches_trajectory_csv(opensim, folders, name):
    folder, scenario = folders[name]
    assert (folder / README).is_file()
    traj = read_trajectory_csv(folder / "trajectory.csv")
    t = traj["time_s"]
    report = opensim_check(folder / "model.osim", setup=folder / ID_SETUP)
    tool = report.setup_tool
    assert tool is not None
    # the setup's time range is the run's, not motion.mot's padded ends
    assert tool.time[0] == pytest.approx(t[0]) and tool.time[-1] == pytest.approx(t[-1])
    k = _rows_at(t, tool.time)
    coordinates = report.coordinate_names
    expected = ("ankle", "knee", "hip") + (("shoulder", "device") if name != "unaided" else ())
    assert coordinates == expected
    for c in coordinates:
        ours = _ours(traj, c)
        diff = np.abs(tool.column(c)[k] - ours)
        assert np.median(diff) < MEDIAN_NM, f"{name}.{c}: median {np.median(diff):.3g}"
        assert diff.max() < EVERY_NM, f"{name}.{c}: {diff.max():.3g} at t={t[diff.argmax()]}"
    assert np.abs(traj["ankle_tau_Nm"]).max() > 10.0  # the ankle does work (not 0 = 0)

    # the coordinate ranges are the scenario's joint limits
    ranges = {c["name"]: c["range"] for c in report.model["coordinates"]}
    for i, joint in enumerate(("ankle", "knee", "hip")):
        low, high = scenario.limits.q_min[i], scenario.limits.q_max[i]
        assert ranges[joint] == pytest.approx([low, high], abs=1e-12), joint
    foot = report.body("foot")
    assert foot["mass"] > 0.5  # the feet's mass, both feet


def _free_foot(model: Path, out: Path) -> Path:
    """The model with the foot on a planar joint (foot_rz, foot_tx, foot_ty at 0)."""
    tree = ET.parse(model)
    joints = tree.getroot().find("Model/JointSet/objects")
    weld = joints.find("WeldJoint[@name='foot_weld']")
    weld.tag = "PlanarJoint"
    coords = ET.Element("coordinates")
    for label in ("foot_rz", "foot_tx", "foot_ty"):
        c = ET.SubElement(coords, "Coordinate", name=label)
        ET.SubElement(c, "default_value").text = "0"
    weld.insert(list(weld).index(weld.find("frames")), coords)
    tree.write(out, encoding="unicode")
    return out


def _with_foot_columns(motion: Path, out: Path) -> Path:
    """motion.mot with the foot's three coordinates held at 0."""
    lines = motion.read_text().splitlines()
    end = lines.index("endheader")
    head = [ln if not ln.startswith("nColumns=") else f"nColumns={int(ln[9:]) + 3}"
            for ln in lines[:end + 1]]
    body = [lines[end + 1] + "\tfoot_rz\tfoot_tx\tfoot_ty"]
    body += [ln + "\t0\t0\t0" for ln in lines[end + 2:] if ln.strip()]
    out.write_text("\n".join(head + body) + "\n")
    return out


@pytest.mark.parametrize("name", PRESETS)
def test_the_feet_reaction_balances_a_freed_foot(opensim, folders, name, tmp_path):
    folder, _ = folders[name]
    traj = read_trajectory_csv(folder / "trajectory.csv")
    t = traj["time_s"]
    free = _free_foot(folder / "model.osim", tmp_path / "free_foot.osim")
    motion = _with_foot_columns(folder / "motion.mot", tmp_path / "motion.mot")
    window = (float(t[0]), float(t[-1]))
    loaded = opensim_check(free, motion=motion, external_loads=folder / "external_loads.xml",
                           time_range=window).tool
    bare = opensim_check(free, motion=motion, time_range=window).tool
    k = _rows_at(t, loaded.time)
    residuals = np.abs(loaded.columns(["foot_rz", "foot_tx", "foot_ty"])[k])
    assert np.median(residuals, axis=0).max() < MEDIAN_NM, residuals.max(axis=0)
    assert residuals.max() < EVERY_NM, residuals.max(axis=0)
    # without the loads the freed foot would need the whole body's weight: the check bites
    assert np.abs(bare.column("foot_ty")[k]).min() > 100.0
    # and the joints' moments do not depend on how the foot is held
    for c in ("ankle", "knee", "hip"):
        assert np.abs(loaded.column(c)[k] - _ours(traj, c)).max() < EVERY_NM, c
