"""The generated OpenSim model against OpenSim itself (run in a separate process).

OpenSim loads our ``.osim``, reports the coordinates, masses and inertias it sees, and
computes inverse dynamics of our motions two ways: its InverseDynamicsTool on a ``.mot``
(splines fitted to the samples, no filter) and its InverseDynamicsSolver at the exact
states.  Both must match sitstand's Newton–Euler torques.  For the six-bar, OpenSim's
inverse dynamics ignores the loop's constraint force, so the loop is compared the way it
is comparable: the tip's ground force that makes the passive joints (ankle, shoulder)
torque-free is computed by sitstand and given to OpenSim as an external load; then
OpenSim's ankle and shoulder torques must vanish and its knee, hip and device forces
equal ours.
"""

from __future__ import annotations

import ast
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from osim_motion import SEATED, rise, six_bar_motion
from random_chains import random_chain

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.dynamics.ground import Feet
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.errors import InputError
from sitstand.io.opensim_check import WORKER, opensim_check
from sitstand.io.opensim_files import (
    GroundReaction,
    write_coordinates,
    write_external_loads,
    write_external_loads_xml,
)
from sitstand.io.osim_model import (
    DeviceSpec,
    PinToPoint,
    device_closure,
    osim_model_xml,
    six_bar_chain,
    write_osim,
)
from sitstand.mechanism.chain import Chain, Link
from sitstand.mechanism.kinematics import forward_kinematics

DURATION = 2.0
DT = 0.01  # 100 Hz; the tool's spline derivatives are then good to ~1e-6 N·m
PAD = 0.25  # samples beyond [0, T]: the spline's end conditions stay outside the window
TOLERANCE_NM = 1e-3
GROUND_POINT = (0.45, 0.0, 0.0)  # the device's tip, in front of the ankle, m


@pytest.fixture(scope="module")
def human() -> Chain:
    return human_chain(three_link_body(Subject(mass_kg=78.0, height_m=1.82, sex="male")))


@pytest.fixture(scope="module")
def device() -> DeviceSpec:
    sleeve = Link(0.6, np.array([0.01, 0.2, 0.0]), np.diag([0.010, 0.002, 0.010]))
    rod = Link(0.4, np.array([0.0, 0.0, -0.3]), np.diag([0.012, 0.012, 0.0004]))
    return DeviceSpec(GROUND_POINT, sleeve=sleeve, rod=rod)


def _samples() -> np.ndarray:
    steps = round(PAD / DT), round((DURATION + PAD) / DT)
    return np.arange(-steps[0], steps[1] + 1) * DT


def _at(time: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    k = np.searchsorted(time, wanted - 1e-9)
    assert np.allclose(time[k], wanted, atol=1e-9)
    return k


def _write_motion(path: Path, chain: Chain, time: np.ndarray, q: np.ndarray) -> Path:
    """The coordinates as a .mot in degrees (sliders in metres), by sitstand's writer."""
    columns = {name: q[:, i] for i, name in enumerate(chain.joint_names)}
    sliders = [j.name for j in chain.joints if not j.is_revolute]
    write_coordinates(path, time, columns, translational=sliders)
    return path


# --- the model as OpenSim reads it -------------------------------------------------------


def test_model_loads_with_the_chains_coordinates_and_inertia(opensim, human, tmp_path):
    q0 = SEATED
    model = write_osim(tmp_path / "human.osim", human, name="subject", default_q=q0)
    report = opensim_check(model)
    assert report.model["name"] == "subject"
    assert report.model["gravity"] == pytest.approx([0.0, -9.81, 0.0], abs=1e-15)
    assert report.coordinate_names == ("ankle", "knee", "hip")
    assert [c["motion_type"] for c in report.model["coordinates"]] == ["rotational"] * 3
    assert [c["default_value"] for c in report.model["coordinates"]] == pytest.approx(q0)
    assert report.model["constraints"] == []
    assert report.model["n_u"] == 3
    for body, joint in zip(("shank", "thigh", "hat"), human.joints):
        seen = report.body(body)
        I = np.asarray(joint.link.inertia)
        assert seen["mass"] == pytest.approx(joint.link.mass, rel=1e-15)
        assert seen["mass_center"] == pytest.approx(list(joint.link.com), abs=1e-15)
        expected = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        assert seen["inertia"] == pytest.approx(expected, rel=1e-15, abs=1e-15)
    total = sum(b["mass"] for b in report.model["bodies"])
    assert total == pytest.approx(float(human.total_mass), rel=1e-14)


# --- inverse dynamics of the open 3-link human ---------------------------------------


def test_opensim_inverse_dynamics_of_a_rise_matches_newton_euler(opensim, human, tmp_path):
    time = _samples()
    q, qd, qdd = rise(time, DURATION, seed=3)
    model = write_osim(tmp_path / "human.osim", human, default_q=q[0])
    motion = _write_motion(tmp_path / "motion.mot", human, time, q)
    report = opensim_check(
        model, motion=motion, states=(time, q, qd, qdd), time_range=(0.0, DURATION)
    )
    tau, _, _ = InverseDynamics.build(human, jit=False)(q, qd, qdd)
    assert np.abs(tau).max() > 50.0  # a real rise, not a trivial motion

    exact = np.abs(report.solver.columns(human.joint_names) - tau).max()
    assert exact < 1e-9, f"OpenSim's ID solver at exact states differs by {exact:.3g} N·m"

    tool = report.tool
    assert tool.labels == ("ankle_moment", "knee_moment", "hip_moment")
    assert tool.time[0] == pytest.approx(0.0) and tool.time[-1] == pytest.approx(DURATION)
    k = _at(time, tool.time)
    spline = np.abs(tool.columns(human.joint_names) - tau[k]).max()
    assert spline < TOLERANCE_NM, f"OpenSim's ID tool differs by {spline:.3g} N·m"


def test_dh_rows_with_twists_offsets_and_sliders_map_exactly(opensim, tmp_path):
    """Random spatial chains (alpha, d, theta offsets, prismatic joints, full inertia)."""
    rng = np.random.default_rng(11)
    for seed in (0, 2, 4):
        chain = random_chain(seed, 5)
        kinds = {j.is_revolute for j in chain.joints}
        assert kinds == {True, False}, "the seeds are chosen to mix both joint types"
        model = write_osim(tmp_path / f"random{seed}.osim", chain)
        Q, QD, QDD = (rng.uniform(-2, 2, (12, chain.n)) for _ in range(3))
        report = opensim_check(model, states=(np.arange(12.0), Q, QD, QDD))
        expected_types = ["rotational" if j.is_revolute else "translational" for j in chain.joints]
        assert [c["motion_type"] for c in report.model["coordinates"]] == expected_types
        tau, _, _ = InverseDynamics.build(chain, jit=False)(Q, QD, QDD)
        diff = np.abs(report.solver.columns(chain.joint_names) - tau).max()
        assert diff < 1e-9 * max(1.0, np.abs(tau).max()), f"seed {seed}: {diff:.3g}"


# --- the human + device six-bar --------------------------------------------------------


def _six_bar_dynamics(six: Chain):
    """Open-chain torques, the tip's closing ground force, and torques with that force."""
    n = six.n
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    tip = forward_kinematics(six, q)[-1].p
    J = ca.jacobian(tip[:2], q)
    tau_open = rnea(six, q, qd, qdd).tau
    passive = [six.index("ankle"), six.index("shoulder")]
    # passive joints torque-free: tau_open[p] = J[:, p]^T F  (F: ground on the tip)
    F = ca.vertcat(ca.solve(J[:, passive].T, tau_open[passive]), 0)
    tau = rnea(six, q, qd, qdd, [PointForce(n - 1, ca.DM.zeros(3), F)]).tau
    return ca.Function("six_bar", [q, qd, qdd], [tau_open, F, tau, tip])


def test_six_bar_model_and_its_loop_force(opensim, human, device, tmp_path):
    six = six_bar_chain(human, device)
    assert six.joint_names == ("ankle", "knee", "hip", "shoulder", "device")
    time = _samples()
    Q, QD, QDD = six_bar_motion(human, GROUND_POINT, time, seed=5)
    f = _six_bar_dynamics(six).map(len(time))
    tau_open, force, tau, tip = (np.asarray(x).T for x in f(Q.T, QD.T, QDD.T))
    assert np.abs(tip - np.array(GROUND_POINT)).max() < 1e-12  # the motion closes the loop
    assert np.abs(tau[:, [0, 3]]).max() < 1e-9  # and the force frees the passive joints

    model = write_osim(tmp_path / "six_bar.osim", human, device=device, default_q=Q[0, :3])
    motion = _write_motion(tmp_path / "motion.mot", six, time, Q)
    reaction = GroundReaction(force, np.tile(GROUND_POINT, (len(time), 1)), np.zeros_like(force))
    write_external_loads(tmp_path / "grf.mot", time, {"device": reaction})
    loads = write_external_loads_xml(tmp_path / "loads.xml", "grf.mot", {"device": "rod"})

    report = opensim_check(model, motion=motion, external_loads=loads,
                           states=(time, Q, QD, QDD), time_range=(0.0, DURATION),
                           tables=[motion, tmp_path / "grf.mot"])
    assert report.coordinate_names == six.joint_names
    # OpenSim's own reader sees our files' columns (what the GUI matches by name)
    read = report.tables[str(motion)]
    assert read["labels"] == list(six.joint_names) and read["n_rows"] == len(time)
    assert read["in_degrees"] == "yes"
    read = report.tables[str(tmp_path / "grf.mot")]
    assert read["labels"][:3] == ["device_ground_force_vx", "device_ground_force_vy",
                                  "device_ground_force_vz"]
    assert read["time_range"] == pytest.approx([time[0], time[-1]])
    types = [c["motion_type"] for c in report.model["coordinates"]]
    assert types == ["rotational"] * 4 + ["translational"]
    assert report.model["constraints"] == ["device_tip_on_ground"]
    for name, joint in zip(("sleeve", "rod"), six.joints[3:]):
        assert report.body(name)["mass"] == joint.link.mass
        assert report.body(name)["mass_center"] == pytest.approx(list(joint.link.com))
    # OpenSim's own kinematics put the rod's tip on its ground point along our motion
    assert report.constraint_error < 1e-9

    exact = np.abs(report.solver.columns(six.joint_names) - tau).max()
    assert exact < 1e-9, f"ID solver with the loop force differs by {exact:.3g}"
    k = _at(time, report.tool.time)
    spline = np.abs(report.tool.columns(six.joint_names) - tau[k]).max()
    assert spline < TOLERANCE_NM, f"ID tool with the loop force differs by {spline:.3g}"
    passive = np.abs(report.tool.columns(["ankle", "shoulder"])).max()
    assert passive < TOLERANCE_NM
    assert np.abs(report.tool.column("device_force")).max() > 50.0  # the device does work

    free = opensim_check(model, states=(time, Q, QD, QDD))  # no loads: the open chain
    assert np.abs(free.solver.columns(six.joint_names) - tau_open).max() < 1e-9


# --- without OpenSim -------------------------------------------------------------------


def test_device_closure_puts_the_tip_on_the_ground_point(human, device):
    six = six_bar_chain(human, device)
    for q_human in (SEATED, np.radians([90.0, 0.0, 0.0]), np.radians([75.0, 60.0, -50.0])):
        theta4, d5 = device_closure(human, device, q_human)
        tip = forward_kinematics(six, np.concatenate([q_human, [theta4, d5]]))[-1].p
        assert np.asarray(ca.DM(tip)).ravel() == pytest.approx(GROUND_POINT, abs=1e-12)
        assert d5 > 0


def test_xml_names_bodies_joints_and_coordinates(human, device):
    root = ET.fromstring(osim_model_xml(human, device=device, default_q=SEATED))
    model = root.find("Model")
    assert model is not None and model.findtext("gravity") == "0.0 -9.81 0.0"
    bodies = [b.get("name") for b in model.iter("Body")]
    assert bodies == ["shank", "thigh", "hat", "sleeve", "rod"]
    pins = [j.get("name") for j in model.iter("PinJoint")]
    sliders = [j.get("name") for j in model.iter("SliderJoint")]
    assert pins == ["ankle_joint", "knee_joint", "hip_joint", "shoulder_joint"]
    assert sliders == ["device_joint"]
    coords = [c.get("name") for c in model.iter("Coordinate")]
    assert coords == ["ankle", "knee", "hip", "shoulder", "device"]
    # the device joint's parent frame is at the shoulders: a = the HAT's length
    slide_parent = next(model.iter("PinJoint"))  # ankle: at the ground origin
    assert slide_parent.find("frames/PhysicalOffsetFrame/translation").text == "0.0 0.0 0.0"
    shoulder = [j for j in model.iter("PinJoint") if j.get("name") == "shoulder_joint"][0]
    offset = shoulder.find("frames/PhysicalOffsetFrame/translation").text.split()
    assert float(offset[0]) == human.end.a


def test_the_foot_is_welded_under_the_ankle_and_ranges_are_written(human):
    feet = Feet(mass_kg=2.1, com_x_m=0.06, ankle_height_m=0.07, heel_m=0.05, toe_m=0.2)
    limits = [(0.5, 2.1), (-0.1, 2.6), (-2.6, 0.5)]
    root = ET.fromstring(osim_model_xml(human, default_q=SEATED, feet=feet, ranges=limits))
    model = root.find("Model")
    assert [b.get("name") for b in model.iter("Body")] == ["foot", "shank", "thigh", "hat"]
    foot = next(model.iter("Body"))
    assert foot.findtext("mass") == "2.1"
    assert foot.findtext("mass_center").split()[0] == "0.06"
    weld = model.find("JointSet/objects/WeldJoint")
    assert weld.get("name") == "foot_weld"
    sockets = [f.findtext("socket_parent") for f in weld.iter("PhysicalOffsetFrame")]
    assert sockets == ["/ground", "/bodyset/foot"]
    ankle = model.find("JointSet/objects/PinJoint[@name='ankle_joint']")
    assert ankle.find("frames/PhysicalOffsetFrame").findtext("socket_parent") == "/bodyset/foot"
    ranges = [[float(x) for x in c.findtext("range").split()] for c in model.iter("Coordinate")]
    assert ranges == [list(r) for r in limits]
    with pytest.raises(InputError, match="ranges.knee"):
        osim_model_xml(human, ranges=[None, (1.0, 1.0)])
    with pytest.raises(InputError, match="feet.mass_kg"):
        osim_model_xml(human, feet=Feet(mass_kg=-1.0))


def test_bad_input_is_refused(human, device):
    with pytest.raises(InputError, match="default_q"):
        osim_model_xml(human, default_q=[0.0, 1.0])
    headless = Chain(name="no-end", joints=human.joints)
    with pytest.raises(InputError, match="end frame"):
        osim_model_xml(headless, device=device)
    with pytest.raises(InputError, match="ground_point"):
        osim_model_xml(human, device=DeviceSpec((math.nan, 0.0, 0.0)))


def test_missing_files_are_refused_before_opensim_starts(tmp_path):
    with pytest.raises(InputError, match="no such model file"):
        opensim_check(tmp_path / "absent.osim")
    model = write_osim(tmp_path / "m.osim", random_chain(0, 2))
    with pytest.raises(InputError, match="no such motion file"):
        opensim_check(model, motion=tmp_path / "absent.mot")


def test_loops_write_the_same_model_as_the_device(human, device):
    """A closed chain's ``.chain`` and ``.loops`` give the device's model exactly."""
    six = six_bar_chain(human, device)
    q0 = np.concatenate([SEATED, device_closure(human, device, SEATED)])
    tip = PinToPoint("device", np.zeros(3), np.asarray(GROUND_POINT), None, "device_tip")
    via_loops = osim_model_xml(six, name="m", default_q=q0, loops=[tip])
    via_device = osim_model_xml(human, name="m", device=device, default_q=SEATED)
    assert via_loops == via_device
    with pytest.raises(InputError, match="loops.tip"):
        osim_model_xml(six, default_q=q0, loops=[PinToPoint("elbow", name="tip")])


def test_worker_imports_neither_casadi_nor_sitstand():
    tree = ast.parse(WORKER.read_text())
    imported = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            imported |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module.split(".")[0])
    assert imported <= {"__future__", "json", "os", "sys", "traceback", "pathlib", "typing",
                        "numpy", "opensim"}, imported
