"""Knee exoskeleton and helper on the 3R human (issue 17): switched off they are the
unaided rise; switched on, their forces are what the person is spared, checked against
Newton–Euler recomputed here, within their bounds and cones, and the audit passes."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from sitstand.body.human import human_chain, three_link_body
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.errors import InputError
from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import load_scenario, parse_scenario


def _cheap(name: str, **assist: object):  # type: ignore[no-untyped-def]
    sc = load_scenario(name)
    sc = replace(sc, segments=8, samples=60, starts=1)
    if assist:
        assert sc.assist is not None
        sc = replace(sc, assist=replace(sc.assist, **assist))
    return sc


@pytest.fixture(scope="module")
def unaided():  # type: ignore[no-untyped-def]
    return prepare(_cheap("unaided")).predict(starts=1)


@pytest.mark.parametrize(
    "name, off",
    [
        ("knee-assist", {"stiffness_range_Nm_rad": (0.0, 0.0)}),
        ("knee-assist", {"kind": "knee-powered", "torque_max_Nm": 0.0}),
        ("helper", {"force_max_N": 0.0}),
    ],
)
def test_assistance_off_is_the_unaided_rise(unaided, name: str, off: dict) -> None:  # type: ignore[no-untyped-def]
    p = prepare(_cheap(name, **off)).predict(starts=1)
    assert p.success
    assert p.best.objective == pytest.approx(unaided.best.objective, rel=1e-6)
    np.testing.assert_allclose(p.trajectory["knee_tau_Nm"], unaided.trajectory["knee_tau_Nm"],
                               atol=1e-3)


def _needed(sc, q, qd, qdd, external=()):  # type: ignore[no-untyped-def]
    chain = human_chain(three_link_body(sc.subject))
    return np.array(rnea(chain, ca.DM(q), ca.DM(qd), ca.DM(qdd), external).tau).ravel()


@pytest.mark.parametrize("kind", ["knee-spring", "knee-powered"])
def test_knee_exoskeleton_spares_the_knee(unaided, kind: str) -> None:  # type: ignore[no-untyped-def]
    sc = _cheap("knee-assist", kind=kind)
    pr = prepare(sc)
    p = pr.predict(starts=1)
    assert p.success, p.failed_check
    names = [c.name for c in p.checks]
    assert "knee exoskeleton torque (within torque_max_Nm)" in names
    s = np.linspace(0, 1, 41)
    ev = pr.evaluate(p, s)
    E = ev["signals"]["assist_torque"][:, 0]
    assert E.max() <= sc.assist.torque_max_Nm + 1e-3
    assert E.max() > 0.5 * sc.assist.torque_max_Nm  # it does help
    if kind == "knee-spring":
        assert E.min() >= 0.0  # a spring only extends
        k, e = p.best.design["knee_stiffness_Nm_rad"], p.best.design["knee_engagement_rad"]
        q2 = ev["q"][:, 1]
        w = np.radians(2.0)
        np.testing.assert_allclose(E, k * w * np.logaddexp(0, (q2 - e) / w), atol=1e-8)
    for i in range(0, 41, 8):
        needed = _needed(sc, ev["q"][i], ev["qd"][i], ev["qdd"][i])
        human = ev["signals"]["tau_human"][i]
        np.testing.assert_allclose(human, needed + [0.0, E[i], 0.0], atol=1e-7)
    assert p.summary["dynamic_effort"] < unaided.summary["dynamic_effort"]
    # the reported trajectory has the exoskeleton's torque, on its own grid
    reported = pr.evaluate(p, np.linspace(0, 1, len(p.trajectory["time_s"])))
    np.testing.assert_array_equal(p.trajectory["knee_assist_tau_Nm"],
                                  reported["signals"]["assist_torque"][:, 0])
    # the knee's peak falls, the exoskeleton is internal: the feet's force is unchanged
    assert p.summary["peak_abs_torque_Nm"]["knee"] < unaided.summary["peak_abs_torque_Nm"]["knee"]


def test_helper_lift_within_its_cone_and_spares_the_legs(unaided) -> None:  # type: ignore[no-untyped-def]
    sc = _cheap("helper")
    pr = prepare(sc)
    p = pr.predict(starts=1)
    assert p.success, p.failed_check
    assert {"helper force (at most force_max_N)", "helper force within its cone"} <= {
        c.name for c in p.checks}
    s = np.linspace(0, 1, 41)
    ev = pr.evaluate(p, s)
    F = ev["signals"]["helper_force"]
    alpha = np.radians(sc.assist.cone_half_angle_deg)
    assert np.all(np.hypot(*F.T) <= sc.assist.force_max_N + 1e-3)  # IPOPT relaxes bounds by 1e-8
    assert np.all(np.abs(F[:, 0]) <= np.tan(alpha) * F[:, 1] + 1e-3)
    chain = human_chain(three_link_body(sc.subject))
    for i in range(0, 41, 8):
        load = PointForce(2, [sc.assist.point_from_hip_m, 0.0, 0.0], ca.DM([*F[i], 0.0]))
        needed = _needed(sc, ev["q"][i], ev["qd"][i], ev["qdd"][i], [load])
        np.testing.assert_allclose(ev["signals"]["tau_human"][i], needed, atol=1e-7)
        # independently: the helper's generalised force is J^T F at its point
        qs = ca.SX.sym("q", 3)
        J = ca.Function("J", [qs], [ca.jacobian(forward_kinematics(chain, qs)[2].point([
            sc.assist.point_from_hip_m, 0, 0])[:2], qs)])(ev["q"][i])
        free = _needed(sc, ev["q"][i], ev["qd"][i], ev["qdd"][i])
        np.testing.assert_allclose(needed, free - np.array(J).T @ F[i], atol=1e-7)
    reported = pr.evaluate(p, np.linspace(0, 1, len(p.trajectory["time_s"])))
    for k, axis in enumerate("xy"):  # the reported trajectory has the helper's force
        np.testing.assert_array_equal(p.trajectory[f"helper_force_{axis}_N"],
                                      reported["signals"]["helper_force"][:, k])
    # the lift carries part of the weight: the feet's peak vertical force is lower
    weight = p.trajectory["feet_grf_y_N"]
    assert weight.min() < unaided.trajectory["feet_grf_y_N"].min()
    assert p.summary["dynamic_effort"] < 0.9 * unaided.summary["dynamic_effort"]


def test_assist_input_errors() -> None:
    base = {"model": "human", "boundary": {"q_start_deg": [63, 110, -113],
                                           "q_end_deg": [90, 0, 0]}}
    with pytest.raises(InputError, match=r"assist.kind: must be one of"):
        parse_scenario({**base, "assist": {"kind": "crane"}}, "x.toml")
    with pytest.raises(InputError, match=r"assist.force_max_N: must be within"):
        parse_scenario({**base, "assist": {"kind": "helper", "force_max_N": -1}}, "x.toml")
    with pytest.raises(InputError, match=r"assist.stiffness_range_Nm_rad: low 5 is above"):
        parse_scenario({**base, "assist": {"kind": "knee-spring",
                                           "stiffness_range_Nm_rad": [5, 1]}}, "x.toml")
    with pytest.raises(InputError, match=r"assist: only for model = 'human'"):
        parse_scenario({**base, "model": "human-device", "assist": {"kind": "helper"}},
                       "x.toml")
    with pytest.raises(InputError, match=r"duration_range_s: the helper"):
        parse_scenario({**base, "duration_range_s": [1.5, 3.0],
                        "assist": {"kind": "helper"}}, "x.toml")
