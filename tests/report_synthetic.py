"""Synthetic finished predictions for the report tests (no optimiser involved).

* :func:`unaided_run`: the minimum-jerk rise of ``sitstand demo`` (Table 3.2's poses, or
  a window of it), its torques by sitstand's compiled Newton–Euler, the feet's ground
  reaction and centre of pressure by ``sitstand.dynamics.ground``, the centre of mass by
  the chain's kinematics.
* :func:`aided_run`: the six-bar (human + device, Table 4.1): the cosine rise of
  ``osim_motion.six_bar_motion`` with the device's coordinates closing the loop, the tip's
  ground force that leaves the ankle and the shoulder torque-free, the torques with that
  force, and a made-up singularity measure (the passive-joint Jacobian's determinant).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
from osim_motion import six_bar_motion

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.cli.demo import minimum_jerk_rise
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.dynamics.ground import Feet, ground_reaction
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.io.osim_model import DeviceSpec, six_bar_chain
from sitstand.mechanism.chain import Chain, Link
from sitstand.mechanism.kinematics import centre_of_mass, forward_kinematics
from sitstand.report import RunResult

FEET_COM_X = 0.06  # m in front of the ankle
GROUND_X = 0.40  # the device's tip, m in front of the ankle


def subject_chain(mass: float = 70.0, height: float = 1.75) -> tuple[Chain, dict, float]:
    body = three_link_body(Subject(mass_kg=mass, height_m=height))
    geometry = {"shank_m": body.shank.length_m, "thigh_m": body.thigh.length_m,
                "hat_m": body.hat.length_m, "head_m": 0.25, "device_ground_x_m": None,
                "seat_height_m": None, "foot_heel_m": 0.05,
                "foot_toe_m": body.foot_length_m - 0.05}
    return human_chain(body), geometry, body.feet_mass_kg


def _feet(geometry: dict, mass: float) -> Feet:
    """The feet the ground reactions are computed with (the ankle on the floor)."""
    return Feet(mass, FEET_COM_X, 0.0, geometry["foot_heel_m"], geometry["foot_toe_m"])


def _com(chain: Chain, q: np.ndarray) -> np.ndarray:
    qs = ca.SX.sym("q", chain.n)
    f = ca.Function("com", [qs], [centre_of_mass(chain, qs)[:2]]).map(q.shape[0])
    return np.asarray(f(q.T)).T


def _summary(name: str, traj: dict, joints: tuple[str, ...]) -> dict:
    peaks = {j: float(np.abs(traj[f"{j}_tau_Nm"]).max()) for j in joints}
    return {
        "sitstand_version": "test", "scenario": name,
        "subject": {"mass_kg": 70.0, "height_m": 1.75, "sex": "male"},
        "duration_s": float(traj["time_s"][-1] - traj["time_s"][0]),
        "solver": {"status": "solved", "iterations": 0, "solve_time_s": 0.0,
                   "build_time_s": 0.0, "starts": 1, "objective": float("nan")},
        "peak_abs_torque_Nm": peaks,
        "peak_device_force_N": (float(np.abs(traj["device_force_N"]).max())
                                if "device_force_N" in traj else None),
        "feet_grf_vertical_N": {"min": float(traj["feet_grf_y_N"].min()),
                                "max": float(traj["feet_grf_y_N"].max())},
    }


def unaided_run(samples: int = 201, duration: float = 2.0, window: tuple[int, int] | None = None,
                name: str = "unaided") -> RunResult:
    """The minimum-jerk rise; ``window`` = (first, stop) sample indices keeps a part of it."""
    chain, geometry, feet_mass = subject_chain()
    t, q, qd, qdd = minimum_jerk_rise(duration, samples)
    if window is not None:
        t, q, qd, qdd = (x[window[0]:window[1]] for x in (t, q, qd, qdd))
    tau, forces, moments = InverseDynamics.build(chain, jit=False)(q, qd, qdd)
    grf, cop = ground_reaction(forces[:, 0], moments[:, 0, 2], Feet(feet_mass, FEET_COM_X))
    com = _com(chain, q)
    traj = {"time_s": t}
    for i, j in enumerate(("ankle", "knee", "hip")):
        traj |= {f"{j}_q_rad": q[:, i], f"{j}_qd_rad_s": qd[:, i], f"{j}_qdd_rad_s2": qdd[:, i],
                 f"{j}_tau_Nm": tau[:, i]}
    traj |= {"feet_grf_x_N": grf[:, 0], "feet_grf_y_N": grf[:, 1], "cop_x_m": cop,
             "com_x_m": com[:, 0], "com_y_m": com[:, 1]}
    summary = _summary(name, traj, ("ankle", "knee", "hip"))
    return RunResult(name, traj, summary, geometry, chain, None,
                     f'# synthetic\nscenario = "{name}"\nduration_s = {duration}\n',
                     feet=_feet(geometry, feet_mass))


def device_spec() -> DeviceSpec:
    sleeve = Link(0.6, np.array([0.0, 0.25, 0.0]), np.diag([0.0125, 0.0, 0.0125]))
    rod = Link(0.4, np.array([0.0, 0.0, -0.3]), np.diag([0.012, 0.012, 0.0]))
    return DeviceSpec((GROUND_X, 0.0, 0.0), sleeve=sleeve, rod=rod)


def aided_run(samples: int = 201, duration: float = 2.0, name: str = "aided-spring") -> RunResult:
    chain, geometry, feet_mass = subject_chain()
    spec = device_spec()
    six = six_bar_chain(chain, spec)
    time = np.linspace(0.0, duration, samples)
    Q, QD, QDD = six_bar_motion(chain, spec.ground_point, time, seed=None)
    n = six.n
    q, qd, qdd = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd"))
    J = ca.jacobian(forward_kinematics(six, q)[-1].p[:2], q)
    passive = [six.index("ankle"), six.index("shoulder")]
    tau_open = rnea(six, q, qd, qdd).tau
    F = ca.vertcat(ca.solve(J[:, passive].T, tau_open[passive]), 0)  # ground on the tip
    closed = rnea(six, q, qd, qdd, [PointForce(n - 1, ca.DM.zeros(3), F)])
    f = ca.Function("aided", [q, qd, qdd], [closed.tau, F, closed.forces[0],
                                           closed.moments[0], ca.det(J[:, passive]),
                                           centre_of_mass(six, q)[:2]]).map(samples)
    tau, force, f_ankle, m_ankle, det, com = (np.asarray(x).T for x in f(Q.T, QD.T, QDD.T))
    grf, cop = ground_reaction(f_ankle, m_ankle[:, 2], Feet(feet_mass, FEET_COM_X))
    traj = {"time_s": time}
    for i, j in enumerate(("ankle", "knee", "hip", "shoulder")):
        traj |= {f"{j}_q_rad": Q[:, i], f"{j}_qd_rad_s": QD[:, i], f"{j}_qdd_rad_s2": QDD[:, i]}
    traj |= {"device_q_m": Q[:, 4], "device_qd_m_s": QD[:, 4], "device_qdd_m_s2": QDD[:, 4]}
    traj |= {"knee_tau_Nm": tau[:, 1], "hip_tau_Nm": tau[:, 2], "device_force_N": tau[:, 4]}
    traj |= {"feet_grf_x_N": grf[:, 0], "feet_grf_y_N": grf[:, 1], "cop_x_m": cop,
             "com_x_m": com[:, 0], "com_y_m": com[:, 1], "device_length_m": Q[:, 4],
             "tip_grf_x_N": force[:, 0], "tip_grf_y_N": force[:, 1],
             "lambda_x_N": force[:, 0], "lambda_y_N": force[:, 1],
             "singularity_measure": det[:, 0],
             "required_friction": np.abs(force[:, 0]) / force[:, 1]}
    geometry = dict(geometry, device_ground_x_m=GROUND_X)
    summary = _summary(name, traj, ("knee", "hip"))
    return RunResult(name, traj, summary, geometry, chain, spec,
                     f'# synthetic\nscenario = "{name}"\n', feet=_feet(geometry, feet_mass))


_FOLDERS: dict[str, object] = {}


def compare_folder(tmp_path_factory, frames: int = 24):
    """A ``compare`` results folder of the two synthetic runs, written once per session."""
    from sitstand.report import write_results

    if "compare" not in _FOLDERS:
        out = tmp_path_factory.mktemp("report") / "compare"
        runs = {"unaided": unaided_run(), "aided-spring": aided_run()}
        comparison = {"knee_peak_reduction_pct": 2.7, "any_joint_peak_higher_with_device": True,
                      "unaided": runs["unaided"].summary}
        write_results(out, runs, comparison=comparison, solver_log="EXIT: synthetic <ok>\n",
                      frames=frames)
        _FOLDERS["compare"] = (out, runs, frames)
    return _FOLDERS["compare"]
