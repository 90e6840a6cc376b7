"""Strength as a constraint, the design goals and the strength sweep (issue 13).

Every check here is made on the audit's dense grid or with the NumPy strength surfaces,
not with the NLP's own expressions.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from sitstand.body.strength import torque_bounds
from sitstand.errors import InputError
from sitstand.scenarios.feasibility import strength_sweep
from sitstand.scenarios.goals import design_for_goal, with_capacity
from sitstand.scenarios.model import scenario_model
from sitstand.scenarios.predict import Predictor, prepare, unaided_twin
from sitstand.scenarios.scenario import HUMAN_JOINTS, load_scenario, parse_scenario
from sitstand.scenarios.validity import dense_times

ROOT = Path(__file__).resolve().parents[1]


def _aided():
    return replace(load_scenario("aided-spring"), starts=1)


def _person(sc, **strength):
    return sc.with_subject(replace(sc.subject, strength=strength))


def _dense(predictor: Predictor, prediction):
    """The motion on the audit's dense grid: t, q, qd (M, 3), tau_human (M, 3)."""
    from sitstand.scenarios.predict import _numbers

    compiled = predictor.compiled
    P = compiled.arguments(**_numbers(prediction.scenario))["p"]
    pr = compiled.problem
    ev = compiled.evaluate(np.asarray(prediction.best.x, float), P,
                           dense_times(pr.samples, pr.dense_factor))
    return ev["t"], ev["q"], ev["qd"], ev["signals"]["tau_human"]


# --- the constraint's expression ------------------------------------------------------


def test_strength_margin_signal_equals_the_numpy_surfaces():
    sc = with_capacity(_person(load_scenario("unaided"), knee=0.7, hip=1.3))
    sc = sc.with_subject(replace(sc.subject, age_years=40.0, sex="female"))
    model = scenario_model(sc)
    rng = np.random.default_rng(3)
    q = rng.uniform([0.6, 0.0, -2.0], [1.7, 2.0, 0.2], (40, 3))
    qd = rng.uniform(-3.0, 3.0, (40, 3))
    qdd = rng.uniform(-5.0, 5.0, (40, 3))
    f = model.signals
    for k in range(len(q)):
        out = f(q=q[k], qd=qd[k], qdd=qdd[k], p=model.parameters)
        tau = np.asarray(out["tau_human"]).ravel()
        margin = np.asarray(out["strength_margin"]).ravel()
        for i, j in enumerate(HUMAN_JOINTS):
            lower, upper = torque_bounds(j, q[k, i], qd[k, i], sc.subject)
            # the rows are scaled by one positive number per joint: compare the signs and
            # the ratio of the two rows to the capacities' own
            assert np.sign(margin[i]) == np.sign(upper - tau[i])
            assert np.sign(margin[3 + i]) == np.sign(tau[i] - lower)
            scale = (upper - tau[i]) / margin[i]
            assert scale > 0
            assert (tau[i] - lower) / margin[3 + i] == pytest.approx(scale, rel=1e-9)


def test_capacity_and_design_goal_are_read_from_a_scenario():
    base = {"model": "human-device", "boundary": {"q_start_deg": [63, 110, -113],
                                                  "q_end_deg": [90, 0, 0]},
            "device": {"force": "spring"}, "actuated": ["ankle", "knee", "hip", "device"]}
    sc = parse_scenario({**base, "limits": {"capacity": True},
                         "design": {"goal": "within-capacity"}})
    assert sc.limits.capacity and sc.design_goal == "within-capacity"
    with pytest.raises(InputError, match=r"limits\.capacity: must be true or false"):
        parse_scenario({**base, "limits": {"capacity": "yes"}})
    with pytest.raises(InputError, match=r"design\.goal: unknown design goal 'strongest'"):
        parse_scenario({**base, "design": {"goal": "strongest"}})
    with pytest.raises(InputError, match=r"design: unknown key 'colour'"):
        parse_scenario({**base, "design": {"colour": 1}})
    unaided = {k: v for k, v in base.items() if k not in ("device", "actuated")}
    unaided["model"] = "human"
    with pytest.raises(InputError, match=r"design: only for model = 'human-device'"):
        parse_scenario({**unaided, "design": {"goal": "min-effort"}})


# --- within strength, on the dense grid ---------------------------------------------------


def test_unaided_rise_within_strength_holds_on_the_dense_grid_and_weakness_is_refused():
    sc = with_capacity(unaided_twin(_aided()))
    predictor = prepare(sc)
    strong = predictor.predict(processes=1)
    assert strong.status == "solved"
    assert strong.summary["solver"]["strength_rows"] in ("imposed", "relaxed")
    t, q, qd, tau = _dense(predictor, strong)
    for i, j in enumerate(HUMAN_JOINTS):
        lower, upper = torque_bounds(j, q[:, i], qd[:, i], sc.subject)
        assert np.all(tau[:, i] <= upper + 1e-3) and np.all(tau[:, i] >= lower - 1e-3), j
    # without the constraint the same person's knee is beyond its strength: it binds
    free = prepare(unaided_twin(_aided())).predict(processes=1)
    assert free.summary["capacity_use_pct"]["knee"] > 120.0
    assert strong.summary["capacity_use_pct"]["knee"] == pytest.approx(100.0, abs=0.1)
    weak = predictor.predict(_person(sc, knee=0.4), processes=1)
    assert not weak.success


# --- the goals ------------------------------------------------------------------------


def test_no_joint_higher_holds_on_the_dense_grid():
    aided = _aided()
    unaided = prepare(unaided_twin(aided)).predict(processes=1)
    goal = design_for_goal(aided, "no-joint-higher", unaided, starts=1)
    assert goal.met, goal.prediction.summary["first_failed_check"]
    predictor = prepare(goal.scenario)
    t, q, qd, tau = _dense(predictor, goal.prediction)
    peaks = unaided.summary["peak_abs_torque_Nm"]
    for i, j in enumerate(HUMAN_JOINTS):
        assert np.max(np.abs(tau[:, i])) <= peaks[j] * (1 + 1e-6) + 1e-3, j
    from sitstand.scenarios.predict import comparison

    assert comparison(unaided, goal.prediction)["any_joint_peak_higher_with_device"] is False
    # the min-effort design does raise a joint (the ankle): the goal changed the design
    me = prepare(aided).predict(processes=1, start_from=[unaided])
    assert comparison(unaided, me)["any_joint_peak_higher_with_device"] is True


# --- can this person stand up? --------------------------------------------------------


def test_feasibility_is_monotone_in_strength_and_backed_by_audited_motions():
    aided = _aided()
    f = strength_sweep(replace(aided, starts=1), "knee", [1.0, 0.45, 0.7, 0.6], {})
    assert f.strengths == (0.45, 0.6, 0.7, 1.0)
    for setting in ("unaided", "device_best"):
        possible = f.possible(setting)
        # a stronger person never fails where a weaker one rises
        first = possible.index(True) if True in possible else len(possible)
        assert possible == [False] * first + [True] * (len(possible) - first), setting
        assert possible[-1]  # the model's full strength rises
    assert f.possible("unaided")[0] is False
    assert [c.how for c in f.cells["unaided"]][-2:] == ["witness", "witness"]
    assert f.cells["unaided"][0].how == "confirmed"  # the boundary, with IPOPT's defaults
    record = f.as_json()
    json.dumps(record)
    assert record["lowest_strength_unaided"] == 0.6
    assert record["device_fixed_possible"] is None
    assert len(record["unaided_possible"]) == 4


def test_a_witness_that_fails_the_stronger_persons_audit_is_not_used(monkeypatch):
    """The witness shortcut is an audit, not an assumption: when the weaker person's
    motion does not pass the stronger person's checks, the stronger person is solved."""
    from sitstand.scenarios import feasibility as F

    calls = []
    original = Predictor.predict

    def counting(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(Predictor, "predict", counting)
    monkeypatch.setattr(F, "witness_holds", lambda predictor, person, witness: False)
    f = F.strength_sweep(_aided(), "knee", [0.8, 1.0], {}, starts=1)
    assert [c.how for c in f.cells["unaided"]] == ["solved", "solved"]
    assert f.possible("unaided") == [True, True]
    assert len(calls) == 4  # two settings, two strengths, no confirmation (0.8 rises)


def test_the_strength_sweep_on_two_processes_is_the_sweep_on_one():
    """The settings are independent sweeps: side by side in forked processes they give
    the same cells (their times aside)."""
    aided = _aided()

    def cells(processes: int) -> dict:
        f = strength_sweep(aided, "knee", [0.8, 1.0], {}, starts=1, processes=processes)
        return {name: [replace(c, wall_time_s=0.0) for c in row] for name, row in f.cells.items()}

    two = cells(2)
    assert list(two) == ["unaided", "device_best"]
    assert two == cells(1)


def _without_times(value):
    if isinstance(value, dict):
        return {k: _without_times(v) for k, v in value.items() if not k.endswith("time_s")}
    if isinstance(value, list):
        return [_without_times(v) for v in value]
    return value


def test_the_design_study_side_by_side_is_the_study_one_after_the_other():
    """The goal's design and the rise within strength are independent solves: in forked
    processes side by side they give the study that one after the other gives."""
    from sitstand.scenarios.design import design_study

    aided = _aided()
    unaided = prepare(unaided_twin(aided)).predict(starts=1)
    min_effort = prepare(aided).predict(starts=1)

    def record(processes: int) -> dict:
        study = design_study(unaided, min_effort, "within-capacity", [], [], starts=1,
                             processes=processes)
        return _without_times(json.loads(json.dumps(study.record(), default=str)))

    two = record(2)
    assert two["goal"]["goal"] == "within-capacity"
    assert two == record(1)
    # a bad goal is the one-line input error, not a forked job's failure
    with pytest.raises(InputError, match="--goal: unknown design goal 'strongest'"):
        design_study(unaided, min_effort, "strongest", [], [], processes=2)


def test_design_cli_goal_and_sweep_bad_input(tmp_path):
    from click.testing import CliRunner

    from sitstand.cli import cli

    runner = CliRunner()
    for args, message in (
        (["--goal", "strongest"], "--goal: unknown design goal 'strongest'"),
        (["--strength-sweep", "elbow=0.2:1:9"], "--strength-sweep: 'elbow=0.2:1:9': give"),
        (["--strength-sweep", "knee=0.2:1"], "FIRST:LAST:COUNT must be"),
        (["--strength-sweep", "knee=1:0.2:9"], "need 0 < FIRST < LAST <= 2"),
        (["--strength-sweep", "knee=0.2:1:99"], "COUNT must be within 2-50"),
    ):
        result = runner.invoke(cli, ["design", *args, "--out", str(tmp_path / "o")])
        assert result.exit_code != 0
        assert message in str(result.exception or result.output), (args, result.output)
        assert not (tmp_path / "o").exists()


def test_capacity_coefficients_of_an_unknown_age_are_refused():
    from sitstand.body.human import Subject
    from sitstand.body.strength import capacity_coefficients

    with pytest.raises(InputError, match="age_years"):
        capacity_coefficients("knee", Subject(), age_years=12.0)
    c = capacity_coefficients("knee", Subject())
    assert ca.DM(c).shape[0] == 36
