"""The physical validity audit: each check catches what it is for, and the verdict.

The checks are tested on signals built by hand (each broken in one way), then on real
predictions: the feet's centre of pressure of a predicted rise equals the one computed
independently from the chain's inverse dynamics and :func:`ground_reaction`; a rise too
fast for feet that cannot pull is never reported as solved; the study's literal pinned
feet are reported as such.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from sitstand.body.human import human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.dynamics.ground import Feet, ground_reaction
from sitstand.scenarios.model import ScenarioModel, cop_window, scenario_model
from sitstand.scenarios.predict import Prediction, Predictor, prepare
from sitstand.scenarios.scenario import load_scenario
from sitstand.scenarios.validity import audit, verdict


@cache
def unaided_model() -> ScenarioModel:
    return scenario_model(load_scenario("unaided"))


def good_signals(m: int = 11) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A motion whose every check passes: feet pressing 600 N with the CoP at +2 cm."""
    t = np.linspace(0.0, 2.0, m)
    q = np.tile(np.radians([80.0, 30.0, -20.0]), (m, 1))
    fy = np.full(m, 600.0)
    moment = 0.02 * fy
    foot = three_link_body(load_scenario("unaided").subject).foot
    signals = {
        "grf": np.column_stack([np.full(m, 20.0), fy]),
        "ground_moment": moment[:, None],
        "cop_margin": np.column_stack([moment + foot.heel_m * fy, foot.toe_m * fy - moment]),
        "tau_human": np.zeros((m, 3)),
        "com": np.zeros((m, 2)),
    }
    return t, q, signals


def run_audit(t: np.ndarray, q: np.ndarray, signals: dict[str, np.ndarray], **changes):
    sc = replace(load_scenario("unaided"), **changes)
    return audit(sc, unaided_model(), t, q, signals, np.zeros(1), {})


def by_name(checks, name):
    return next(c for c in checks if c.name == name)


def test_a_good_motion_passes_every_check() -> None:
    checks = run_audit(*good_signals())
    assert verdict(checks) is None
    assert {c.name for c in checks} >= {"finite numbers", "feet vertical force",
                                         "feet centre of pressure in the foot", "feet friction",
                                         "joint ranges"}


def test_a_check_as_a_dict_is_what_dataclasses_asdict_gives() -> None:
    from dataclasses import asdict

    for check in run_audit(*good_signals()):
        out = check.as_dict()
        assert out == asdict(check)
        if isinstance(check.limit, list):
            assert out["limit"] is not check.limit  # a copy, as asdict's


def test_feet_pulling_on_the_floor_fail_at_the_right_time() -> None:
    t, q, s = good_signals()
    s["grf"][7, 1] = -50.0
    s["cop_margin"][7] = [s["ground_moment"][7, 0] - 50.0 * 0.06, -50.0 * 0.19]
    c = by_name(run_audit(t, q, s), "feet vertical force")
    assert not c.ok and c.worst == -50.0 and c.at_time_s == pytest.approx(t[7])
    assert verdict(run_audit(t, q, s)).name == "feet vertical force"


def test_a_centre_of_pressure_behind_the_heel_fails_and_is_reported_in_metres() -> None:
    t, q, s = good_signals()
    foot = three_link_body(load_scenario("unaided").subject).foot
    cop = -(foot.heel_m + 0.10)  # 10 cm behind the heel
    s["ground_moment"][3, 0] = cop * 600.0
    s["cop_margin"][3] = [cop * 600.0 + foot.heel_m * 600.0, foot.toe_m * 600.0 - cop * 600.0]
    c = by_name(run_audit(t, q, s), "feet centre of pressure in the foot")
    assert not c.ok and c.worst == pytest.approx(cop) and c.at_time_s == pytest.approx(t[3])
    assert c.limit == pytest.approx([-foot.heel_m, foot.toe_m]) and "heel" in c.detail


def test_too_little_friction_fails() -> None:
    t, q, s = good_signals()
    s["grf"][5, 0] = 400.0  # 400 N sideways on 600 N: needs 0.67 > 0.5
    c = by_name(run_audit(t, q, s), "feet friction")
    assert not c.ok and c.worst == pytest.approx(400 / 600) and c.limit == 0.5


def test_a_joint_out_of_range_and_a_nan_fail() -> None:
    t, q, s = good_signals()
    q[2, 1] = np.radians(160.0)  # knee max 150 deg
    c = by_name(run_audit(t, q, s), "joint ranges")
    assert not c.ok and "knee" in c.detail
    s["tau_human"][4, 0] = np.nan
    c = by_name(run_audit(t, q, s), "finite numbers")
    assert not c.ok and c.worst == 1 and c.at_time_s == pytest.approx(t[4])


def test_a_capacity_fails_only_where_the_scenario_sets_one() -> None:
    t, q, s = good_signals()
    s["tau_human"][6, 1] = 130.0
    assert "torque capacities" not in {c.name for c in run_audit(t, q, s)}
    sc = load_scenario("unaided")
    checks = run_audit(t, q, s, limits=replace(sc.limits, torque_max={"knee": 120.0}))
    c = by_name(checks, "torque capacities")
    assert not c.ok and c.worst == pytest.approx(130 / 120) and "knee" in c.detail


def test_pinned_feet_are_evaluated_but_do_not_decide_the_verdict() -> None:
    t, q, s = good_signals()
    s["grf"][7, 1] = -50.0
    checks = run_audit(t, q, s, feet="pin")
    c = by_name(checks, "feet vertical force")
    assert not c.ok and not c.applies
    assert verdict(checks) is None


@cache
def solved(name: str, **changes) -> tuple[Predictor, Prediction]:
    sc = replace(load_scenario(name), **changes)
    predictor = prepare(sc)
    return predictor, predictor.predict(starts=1)


@pytest.mark.parametrize("name", ["unaided", "aided-spring"])
def test_the_predicted_centre_of_pressure_equals_an_independent_computation(name: str) -> None:
    """CoP from the scenario's signals (symbolic, in the NLP) against the chain's compiled
    inverse dynamics and dynamics.ground's formula (numbers, outside the NLP) on the
    predicted motion of the human (for the aided rise: the tip's force enters the ankle
    through the loop, so only the unaided chain is recomputed from the motion alone)."""
    _, p = solved(name)
    assert p.status == "solved" and p.summary["valid"]
    t = p.trajectory
    s = p.summary
    assert s["foot_x_m"]["heel"] < 0 < s["foot_x_m"]["toe"]
    assert s["cop_x_m"]["min"] >= s["foot_x_m"]["heel"] - 1e-6
    assert s["cop_x_m"]["max"] <= s["foot_x_m"]["toe"] + 1e-6
    # the reported samples (201) and the audit's grid (1991) are not nested: close, not equal
    assert np.nanmin(t["cop_x_m"]) == pytest.approx(s["cop_x_m"]["min"], abs=1e-3)
    assert np.nanmax(t["cop_x_m"]) == pytest.approx(s["cop_x_m"]["max"], abs=1e-3)
    assert s["foot_x_m"]["heel"] - 1e-6 <= np.nanmin(t["cop_x_m"])
    assert np.nanmax(t["cop_x_m"]) <= s["foot_x_m"]["toe"] + 1e-6
    if name != "unaided":
        return
    body = three_link_body(p.scenario.subject)
    q = np.column_stack([t[f"{j}_q_rad"] for j in ("ankle", "knee", "hip")])
    qd = np.column_stack([t[f"{j}_qd_rad_s"] for j in ("ankle", "knee", "hip")])
    qdd = np.column_stack([t[f"{j}_qdd_rad_s2"] for j in ("ankle", "knee", "hip")])
    _, forces, moments = InverseDynamics.build(human_chain(body), jit=False)(q, qd, qdd)
    foot = body.foot
    feet = Feet(body.feet_mass_kg, foot.com_x_m, foot.ankle_height_m, foot.heel_m, foot.toe_m)
    grf, cop = ground_reaction(forces[:, 0, :], moments[:, 0, 2], feet)
    np.testing.assert_allclose(grf[:, 1], t["feet_grf_y_N"], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(cop, t["cop_x_m"], rtol=1e-7, atol=1e-9)


def test_a_rise_too_fast_for_feet_that_cannot_pull_is_never_solved() -> None:
    """0.2 s: on main before the audit this 'solved' with the feet pulling at -10 kN."""
    _, p = solved("unaided", duration_s=0.2)
    assert p.status != "solved" and not p.success
    if p.best.success:
        assert p.status == "physically_invalid" and p.summary["first_failed_check"]


def test_the_studys_pinned_feet_are_reported_and_their_excursion_shown() -> None:
    """With feet = "pin" the co-designed rise puts the CoP behind the heel (the headline's
    flaw on main); the run says so: solved as a pinned model, the CoP check failing but
    not applying, and the CoP's range outside the foot in the summary."""
    _, p = solved("aided-spring", feet="pin")
    s = p.summary
    assert s["feet"] == "pin" and p.best.success
    cop = next(c for c in p.checks if c.name == "feet centre of pressure in the foot")
    assert not cop.applies
    low, _ = cop_window(p.scenario)
    assert not cop.ok and s["cop_x_m"]["min"] < low  # the CoP leaves the foot (-0.7 m)
    assert p.status == p.best.status  # the verdict ignores checks that do not apply


def test_a_narrower_cop_window_is_honoured_and_reported() -> None:
    _, p = solved("unaided", cop_x_window_m=(-0.01, 0.10))
    s = p.summary
    assert s["cop_x_window_m"] == {"min": -0.01, "max": 0.10}
    assert p.success, s["status"]
    assert s["cop_x_m"]["min"] >= -0.01 - 1e-6 and s["cop_x_m"]["max"] <= 0.10 + 1e-6


def test_the_report_opens_with_the_verdict() -> None:
    """report.html: the first failed check above everything else; a valid run says so."""
    from dataclasses import replace as swap

    from report_synthetic import unaided_run

    from sitstand.report.html import RunPage, report_html

    run = unaided_run()
    bad = {"name": "feet centre of pressure in the foot", "ok": False, "worst": -0.22,
           "limit": [-0.065, 0.195], "at_time_s": 0.0, "unit": "m", "applies": True,
           "detail": "behind the heel"}
    line = "feet centre of pressure in the foot: -0.22 m at t = 0.000 s"
    invalid = swap(run, summary={**run.summary, "validity": [bad], "first_failed_check": line,
                                 "status": "physically_invalid"})
    text = report_html([RunPage(invalid)])
    assert text.index('data-verdict="invalid"') < text.index("<h2>Metrics</h2>")
    assert line in text and "physically invalid" in text
    good = swap(run, summary={**run.summary, "validity": [{**bad, "ok": True}],
                              "first_failed_check": None, "status": "solved"})
    assert 'data-verdict="valid"' in report_html([RunPage(good)])


def test_a_physically_invalid_run_exits_1_with_the_failed_check_first(
    tmp_path, monkeypatch, capsys
) -> None:
    """The CLI's plumbing: the audit is forced to fail one check (with the default
    constraints a solved preset passes every check, so nothing else fails it on demand)."""
    import json

    import sitstand.scenarios.predict as predict_module
    from sitstand.cli import main
    from sitstand.scenarios.validity import Check

    real = predict_module.audit

    def failing(*args, **kwargs):
        checks = real(*args, **kwargs)
        return [Check("feet vertical force", False, -12.5, 0.0, 0.31, "N"), *checks]

    monkeypatch.setattr(predict_module, "audit", failing)
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as stop:
        main(["predict", "--scenario", "unaided", "--starts", "1", "--frames", "2",
              "--out", str(out)])
    assert stop.value.code == 1
    captured = capsys.readouterr()
    first = captured.out.splitlines()[0]
    assert first.startswith("unaided: physically invalid: feet vertical force: -12.5 N")
    assert "physically invalid" in captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "physically_invalid" and summary["valid"] is False
    assert summary["validity"][0]["ok"] is False
    assert 'data-verdict="invalid"' in (out / "report.html").read_text()
