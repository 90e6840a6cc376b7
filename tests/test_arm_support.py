"""Hands on armrests (issue 17): switched off it is the unaided rise; on, the loop closes
while the hand is on the armrest (forward kinematics recomputed here), the push is
unilateral and in its friction cone, zero once the hand is off, the torques are Newton–
Euler's for that force, and the arms stay within their strength."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from sitstand.body.arms import arm_strength, armed_chain, split_arms
from sitstand.body.human import Subject
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.errors import InputError
from sitstand.mechanism.kinematics import end_point
from sitstand.scenarios.arm_support import support_point
from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import load_scenario, parse_scenario


def _cheap(name: str, **assist: object):  # type: ignore[no-untyped-def]
    sc = replace(load_scenario(name), segments=8, samples=60, starts=1)
    if assist:
        assert sc.assist is not None
        sc = replace(sc, assist=replace(sc.assist, **assist))
    return sc


def test_arm_strength_is_the_documented_value() -> None:
    shoulder, elbow = arm_strength(Subject(mass_kg=70.0))
    assert shoulder == pytest.approx(2 * 68.6) and elbow == pytest.approx(2 * 0.67 * 70)
    assert arm_strength(Subject(sex="female"))[0] == pytest.approx(68.6)


@pytest.mark.parametrize("name", ["armrests", "grab-bar"])
def test_support_off_is_the_unaided_rise(name: str) -> None:
    """No force: the five-link chain with the arms held, no arm torque charged."""
    unaided = prepare(_cheap("unaided")).predict(starts=1)
    off = prepare(_cheap(name, force_max_N=0.0)).predict(starts=1)
    assert off.success
    assert off.best.objective == pytest.approx(unaided.best.objective, rel=1e-6)


@pytest.mark.parametrize("name", ["armrests", "grab-bar"])
def test_support_contact_forces_and_loop(name: str) -> None:
    # the preset's 16 segments on 200 samples: 16 iterations from the default start, where
    # 8 on 60 needed the contact rows and four starts (three times as long)
    sc = replace(load_scenario(name), starts=1)
    pr = prepare(sc)
    p = pr.predict(starts=1)
    assert p.success, p.summary["first_failed_check"]
    names = {c.name for c in p.checks}
    own = ({"armrest friction", "armrest normal force (push only)"} if name == "armrests"
           else {"grab-bar force (within force_max_N)"})
    assert {"hand on the support: loop closure", "no hand force off the support",
            "shoulder and elbow within the arms' strength", *own} <= names
    t_off = p.best.design["handoff_s"]
    assert 0.2 <= t_off <= 1.7
    # the summary reports the arms' part of what was minimised (criterion: effort only)
    summary, traj = p.summary, p.trajectory
    assert summary["effort_joints"][-2:] == ["shoulder", "elbow"]
    assert summary["dynamic_effort_arms"] > 0.0
    assert summary["dynamic_effort"] == pytest.approx(p.best.objective, rel=1e-3)
    assert summary["peak_abs_torque_arms_Nm"]["shoulder"] == np.abs(
        traj["shoulder_tau_Nm"]).max()
    assert summary["peak_hand_force_N"] == pytest.approx(
        np.hypot(traj["hand_force_x_N"], traj["hand_force_y_N"]).max(), rel=1e-12)
    for joint in ("shoulder", "elbow"):  # within the arms' strength, as imposed
        assert np.abs(traj[f"{joint}_strength_use"]).max() <= 1 + 1e-6
    s = np.linspace(0.0, 1.0, 81)
    ev = pr.evaluate(p, s)
    sig = ev["signals"]
    t, F, q5 = ev["t"], sig["hand_force"], sig["q_arms"]
    if name == "armrests":
        mu = sc.assist.friction_mu
        assert np.all(F[:, 1] >= -1e-6) and np.all(np.abs(F[:, 0]) <= mu * F[:, 1] + 1e-6)
    else:
        assert np.all(np.abs(F) <= sc.assist.force_max_N + 1e-3)
    assert np.all(F[t >= t_off] == 0.0)
    assert np.abs(F).max() > 50.0  # the hands do work
    armed = split_arms(sc.subject)
    chain = armed_chain(armed)
    A = support_point(sc)
    strength = np.array(arm_strength(sc.subject))
    for i in range(0, 81, 4):
        q = q5[i]
        if t[i] <= t_off:  # on the armrest: the hand's contact point is on it
            hand = np.array(end_point(chain, ca.DM(q))).ravel()[:2]  # the end frame
            np.testing.assert_allclose(hand, A, atol=1e-9)
        load = PointForce(4, [armed.arms.hand_contact_m, 0.0, 0.0], ca.DM([*F[i], 0.0]))
        tau = np.array(rnea(chain, ca.DM(q), ca.DM(sig["qd_arms"][i]),
                            ca.DM(sig["qdd_arms"][i]), [load]).tau).ravel()
        np.testing.assert_allclose(sig["tau_human"][i], tau[:3], atol=1e-7)
        np.testing.assert_allclose(sig["arm_torque"][i], tau[3:], atol=1e-7)
        assert np.all(np.abs(tau[3:]) <= strength * (1 + 1e-6))
    # after the hand-off and the fold, the arms are held on the chest
    late = t >= t_off + 0.3
    np.testing.assert_allclose(q5[late, 3:], np.tile(armed.arms.held, (late.sum(), 1)),
                               atol=1e-12)
    # the rates are the closed form's total derivatives: compare with finite differences
    fine = pr.evaluate(p, np.linspace(0.0, 1.0, 4001))
    arms, rates = fine["signals"]["q_arms"][:, 3:], fine["signals"]["qd_arms"][:, 3:]
    accels = fine["signals"]["qdd_arms"][:, 3:]
    dt = fine["t"][1] - fine["t"][0]
    for value, rate in ((arms, rates), (rates, accels)):
        fd = np.gradient(value, dt, axis=0)
        np.testing.assert_allclose(rate[1:-1], fd[1:-1], atol=0.01 * np.abs(rate).max())


def test_support_input_errors() -> None:
    base = {"model": "human", "boundary": {"q_start_deg": [63, 110, -113],
                                           "q_end_deg": [90, 0, 0]}}
    with pytest.raises(InputError, match=r"assist.support_from_hip_m: missing"):
        parse_scenario({**base, "assist": {"kind": "armrests"}}, "x.toml")
    with pytest.raises(InputError, match=r"assist.support_from_hip_m: must be within"):
        parse_scenario({**base, "assist": {"kind": "grab-bar",
                                           "support_from_hip_m": [0.5, 9.0]}}, "x.toml")
    with pytest.raises(InputError, match=r"x.toml: assist.support_from_hip_m: the hands "
                       r"cannot hold the armrests from the start pose"):
        parse_scenario({**base, "assist": {"kind": "armrests",
                                           "support_from_hip_m": [1.2, 0.0]}}, "x.toml")
    with pytest.raises(InputError, match=r"assist.friction_mu: must be within"):
        parse_scenario({**base, "assist": {"kind": "armrests", "friction_mu": 3.0,
                                           "support_from_hip_m": [0.1, 0.1]}}, "x.toml")
