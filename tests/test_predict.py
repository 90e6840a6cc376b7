"""Sit-to-stand predictions, unaided and aided: every preset solves, and physics holds."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import casadi as ca
import numpy as np
import pytest

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.mechanism.kinematics import forward_kinematics, point_acceleration
from sitstand.scenarios.model import closed_chain, structure_key
from sitstand.scenarios.predict import (
    Prediction,
    Predictor,
    _motion,
    _numbers,
    comparison,
    prepare,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS, load_scenario

G = 9.81


@cache
def predictor(name: str) -> Predictor:
    return prepare(load_scenario(name))


@cache
def prediction(name: str) -> Prediction:
    return predictor(name).predict(starts=1)


def full_q(p: Prediction, suffix: str) -> np.ndarray:
    names = HUMAN_JOINTS if p.scenario.device is None else (*HUMAN_JOINTS, "shoulder", "device")
    keys = {
        "q": ("_q_rad", "_q_m"),
        "qd": ("_qd_rad_s", "_qd_m_s"),
        "qdd": ("_qdd_rad_s2", "_qdd_m_s2"),
    }[suffix]
    cols = [p.trajectory[f"{j}{keys[1] if j == 'device' else keys[0]}"] for j in names]
    return np.column_stack(cols)


@pytest.mark.parametrize("name", ["unaided", "aided", "aided-spring"])
def test_each_preset_solves_with_its_constraints_on_a_dense_resampling(name: str) -> None:
    p = prediction(name)
    assert p.success, p.summary["solver"]["message"]
    # the engine re-checks every constraint on a grid 10x denser than the optimisation's
    assert p.best.violation_dense <= 1e-6
    s = p.summary
    sc = p.scenario
    t = p.trajectory
    assert np.degrees(t["ankle_q_rad"][0]) == pytest.approx(
        np.degrees(sc.boundary.q_start[0]), abs=1e-9
    )
    assert t["hip_q_rad"][-1] == pytest.approx(sc.boundary.q_end[2], abs=1e-12)
    if sc.feet_grf_y_min_N is not None:
        assert t["feet_grf_y_N"].min() >= sc.feet_grf_y_min_N - 1e-6
    if sc.device is not None:
        assert t["device_force_N"].min() >= -1e-6
        assert t["device_force_N"].max() <= sc.device.force_max_N + 1e-6
        assert np.nanmax(t["required_friction"]) <= sc.device.friction_mu + 1e-6
        assert s["min_singularity_measure"] > 1e-3


@pytest.mark.parametrize("name", ["aided", "aided-spring"])
def test_the_loop_is_closed_along_the_whole_solution(name: str) -> None:
    p = prediction(name)
    body = three_link_body(p.scenario.subject)
    closed = closed_chain(p.scenario, body)
    ground = np.array([p.summary["device_ground_x_m"], 0.0])
    q = ca.SX.sym("q", 5)
    tip = ca.Function("tip", [q], [forward_kinematics(closed.chain, q)[-1].p[:2]])
    Q = full_q(p, "q")
    worst = max(np.linalg.norm(np.array(tip(Q[k])).ravel() - ground) for k in range(len(Q)))
    assert worst < 1e-9


@pytest.mark.parametrize("name", ["unaided", "aided", "aided-spring"])
def test_ground_reactions_balance_weight_and_momentum(name: str) -> None:
    """feet + tip = total weight + total rate of momentum, at every sample; the momentum
    from kinematics alone (the centre of mass's acceleration), not from the dynamics."""
    p = prediction(name)
    sc = p.scenario
    body = three_link_body(sc.subject)
    chain = human_chain(body) if sc.device is None else closed_chain(sc, body).chain
    n = chain.n
    q, qd, qdd = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd"))
    frames = forward_kinematics(chain, q)
    rate = 0
    mass = 0.0
    for i, joint in enumerate(chain.joints):
        c = frames[i].point(joint.link.com)
        rate = rate + joint.link.mass * point_acceleration(c, q, qd, qdd)[:2]
        mass += float(joint.link.mass)
    f = ca.Function("rate", [q, qd, qdd], [rate])
    Q, QD, QDD = full_q(p, "q"), full_q(p, "qd"), full_q(p, "qdd")
    t = p.trajectory
    total = mass + body.feet_mass_kg
    for k in range(len(Q)):
        momentum = np.array(f(Q[k], QD[k], QDD[k])).ravel()
        ground = np.array([t["feet_grf_x_N"][k], t["feet_grf_y_N"][k]])
        if sc.device is not None:
            ground = ground + np.array([t["tip_grf_x_N"][k], t["tip_grf_y_N"][k]])
        assert ground == pytest.approx(momentum + np.array([0.0, total * G]), abs=1e-6)


def test_the_spring_device_relieves_the_knee_on_the_same_task() -> None:
    unaided, aided = prediction("unaided"), prediction("aided-spring")
    assert np.array_equal(unaided.scenario.boundary.q_start, aided.scenario.boundary.q_start)
    assert unaided.scenario.duration_s == aided.scenario.duration_s
    result = comparison(unaided, aided)
    assert result["knee_peak_reduction_pct"] > 10.0
    assert result["effort_reduction_pct"] > 0.0


def test_heavier_subjects_need_larger_torques_and_reuse_the_build() -> None:
    base = load_scenario("unaided")
    pr = predictor("unaided")
    light = pr.predict(base.with_subject(Subject(mass_kg=55.0, height_m=1.60)), starts=1)
    heavy = pr.predict(base.with_subject(Subject(mass_kg=110.0, height_m=1.90)), starts=1)
    assert light.success and heavy.success
    for joint in ("knee", "hip"):
        assert (
            heavy.summary["peak_abs_torque_Nm"][joint] > light.summary["peak_abs_torque_Nm"][joint]
        )
    fresh = prepare(base.with_subject(Subject(mass_kg=110.0, height_m=1.90))).predict(starts=1)
    assert fresh.summary["dynamic_effort"] == pytest.approx(
        heavy.summary["dynamic_effort"], rel=1e-6
    )
    assert structure_key(light.scenario) == structure_key(base)


def test_reproducible_bit_for_bit_with_the_same_seed() -> None:
    pr = predictor("unaided")
    a = pr.predict(starts=3, processes=2)
    b = pr.predict(starts=3, processes=1)
    assert np.array_equal(a.best.x, b.best.x)
    for key in a.trajectory:
        assert np.array_equal(a.trajectory[key], b.trajectory[key], equal_nan=True)


def test_a_weak_knee_is_a_torque_limit_that_holds_or_fails_with_a_status() -> None:
    base = load_scenario("unaided")
    unlimited = prediction("unaided").summary["peak_abs_torque_Nm"]["knee"]
    weak = replace(base, limits=replace(base.limits, torque_max={"knee": 0.8 * unlimited}))
    pr = prepare(weak)
    p = pr.predict(starts=1)
    assert p.success
    assert p.summary["peak_abs_torque_Nm"]["knee"] <= 0.8 * unlimited * (1 + 1e-6)
    impossible = replace(base, limits=replace(base.limits, torque_max={"knee": 20.0}))
    q = pr.predict(impossible, starts=1)
    assert not q.success and q.summary["solver"]["status"] != "solved"


def test_a_rebuilt_and_a_re_solved_scenario_agree_for_another_task() -> None:
    """Another boundary and duration re-solve the same build: identical to a fresh build."""
    base = load_scenario("unaided")
    other = replace(
        base,
        duration_s=1.3,
        boundary=replace(base.boundary, q_start=np.radians([70.0, 100.0, -100.0])),
    )
    again = predictor("unaided").predict(other, starts=1)
    fresh = prepare(other).predict(starts=1)
    assert again.trajectory["time_s"][-1] == pytest.approx(1.3)
    assert np.degrees(again.trajectory["knee_q_rad"][0]) == pytest.approx(100.0)
    for key in ("knee_q_rad", "knee_tau_Nm", "feet_grf_y_N"):
        assert again.trajectory[key] == pytest.approx(fresh.trajectory[key], rel=1e-6, abs=1e-6)


def test_a_ground_point_the_device_cannot_reach_is_refused_before_building() -> None:
    from sitstand.errors import InputError

    aided = load_scenario("aided")
    far = replace(aided, device=replace(aided.device, ground_x_m=3.0))
    with pytest.raises(InputError, match="boundary.q_start_deg: the device cannot reach"):
        prepare(far)


def test_structure_key_ignores_parameters_and_sees_structure() -> None:
    spring = load_scenario("aided-spring")
    fixed = replace(
        spring, device=replace(spring.device, ground_x_range_m=None, stiffness_N_m=800.0)
    )
    stiffer = replace(fixed, device=replace(fixed.device, stiffness_N_m=1600.0, ground_x_m=0.3))
    assert structure_key(fixed) == structure_key(replace(stiffer, source_text="# other file"))
    assert structure_key(fixed) != structure_key(spring)
    assert structure_key(spring) != structure_key(replace(spring, samples=50))
    # a joint range is structure to its last digit (the key once printed arrays to 8)
    q_min = spring.limits.q_min.copy()
    q_min[0] *= 1 + 1e-12
    assert structure_key(replace(spring, limits=replace(spring.limits, q_min=q_min))) != \
        structure_key(spring)


def test_the_unaided_rise_is_one_more_start_for_the_co_design() -> None:
    """The unaided motion is one more start of the co-design, reported as its own start,
    and the best of the starts is the reported one. (With the feet's centre of pressure
    free the unaided start reached a better optimum, 7840 against 7881 N²·m²·s; with the
    CoP held in the foot both starts reach the same one, docs/validation.md.)"""
    unaided = prediction("unaided")  # the same task as aided-spring (Table 3.2, T = 2 s)
    built = predictor("aided-spring")
    spring = built.predict(starts=1, start_from=unaided)
    # The heel binds: the full problem starts from the relaxed problem's optima, each
    # labelled with the starts that reached it, the unaided motion among them.
    assert spring.summary["solver"]["feet_contact_rows"] == "imposed"
    labels = [r.extra["start"] for r in spring.results]
    assert all(label.startswith("the relaxed optimum ") for label in labels), labels
    assert any("the unaided motion" in label for label in labels), labels
    best = min((r for r in spring.results if r.success), key=lambda r: r.objective)
    assert spring.best is best and spring.summary["solver"]["starts"] == len(spring.results)
    # The relaxed problem from the unaided motion reaches an optimum at least as good as
    # from the default start.
    assert built.relaxed is not None
    relaxed = built.relaxed._solve_all(spring.scenario, _numbers(spring.scenario), 1, 1,
                                       [("the unaided motion", _motion(unaided.best))])
    assert relaxed[1].success and relaxed[1].objective <= relaxed[0].objective * (1 + 1e-6)


def test_a_rise_infeasible_without_the_contact_rows_is_not_solved_again_with_them() -> None:
    """A spring twice as stiff as the co-design's at a near ground point cannot be
    used (every start of the relaxed problem ends infeasible, IPOPT's verdict): the full
    problem, whose feasible set lies inside the relaxed one's, is not built or solved
    (on the design sweep's 40 such cases it ended infeasible too, as long again)."""
    spring = load_scenario("aided-spring")
    stiff = replace(spring.device, ground_x_range_m=None, ground_x_m=0.15,
                    stiffness_N_m=1554.0)
    built = prepare(replace(spring, device=stiff))
    p = built.predict(starts=1, processes=1)
    assert p.status == "infeasible" and not p.success
    assert p.best.return_status == "Infeasible_Problem_Detected"
    assert "the full problem was not solved" in p.summary["solver"]["message"]
    assert p.summary["solver"]["feet_contact_rows"] == "relaxed"
    assert built._compiled is None  # never built: only the relaxed problem was
