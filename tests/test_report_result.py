"""The report reads like a result: the verdict's words against the numbers, the phases of
the rise, the literature bands (per leg to both legs), torques per kg, body weights and
the plain-language labels."""

from __future__ import annotations

import re
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from report_synthetic import aided_run, unaided_run

from sitstand.report.figures import joint_torques
from sitstand.report.html import RunPage, report_html
from sitstand.report.literature import both_legs_band, per_leg_extension
from sitstand.report.phases import phases
from sitstand.report.verdict import verdict_sentences
from sitstand.scenarios.predict import comparison

MASS = 70.0
G = 9.81


def _peaks(traj: dict) -> dict[str, float]:
    """max |τ| per human joint, straight from the trajectory (0 for a passive joint)."""
    return {j: float(np.abs(traj.get(f"{j}_tau_Nm", np.zeros(1))).max())
            for j in ("ankle", "knee", "hip")}


def _audited(run, checks):
    traj = run.trajectory
    peaks = _peaks(traj)
    effort = float(np.trapezoid(sum(np.asarray(traj.get(f"{j}_tau_Nm", 0.0)) ** 2
                                    for j in peaks), traj["time_s"]))
    summary = {**run.summary, "peak_abs_torque_Nm": peaks,
               "peak_abs_torque_Nm_per_kg": {j: v / MASS for j, v in peaks.items()},
               "dynamic_effort_human_joints": effort, "validity": checks}
    if "tip_grf_y_N" in traj:
        summary["device_peak_body_weight_share"] = float(traj["tip_grf_y_N"].max()) / (MASS * G)
        summary["required_friction"] = float(np.nanmax(traj["required_friction"]))
    return replace(run, summary=summary)


def _check(name, ok=True, applies=True, worst=0.0):
    return {"name": name, "ok": ok, "applies": applies, "worst": worst, "limit": 0.0,
            "unit": "", "at_time_s": None, "detail": ""}


@pytest.fixture(scope="module")
def pair():
    unaided = _audited(unaided_run(), [_check("finite numbers"),
                                       _check("feet friction", worst=0.0713)])
    aided = _audited(aided_run(), [_check("finite numbers"), _check("loop closure", ok=False),
                                   _check("device tip friction", applies=False)])
    result = comparison(SimpleNamespace(summary=unaided.summary),
                        SimpleNamespace(summary=aided.summary))
    return unaided, aided, result


def _numbers(text: str) -> list[float]:
    return [float(x.replace("−", "-")) for x in re.findall(r"[−+-]?\d+(?:\.\d+)?", text)]


def test_the_verdict_says_what_the_numbers_say(pair):
    unaided, aided, result = pair
    sentences = verdict_sentences([unaided, aided], result)
    text = " ".join(sentences)
    pu, pa = _peaks(unaided.trajectory), _peaks(aided.trajectory)

    knee = next(s for s in sentences if "knee's peak" in s)
    change = 100.0 * (pa["knee"] - pu["knee"]) / pu["knee"]
    word = "lower" if change < 0 else "higher"
    assert f"{abs(change):.1f} % {word}" in knee
    assert f"{pu['knee']:.0f} → {pa['knee']:.0f} N·m, both legs combined" in knee
    assert f"{pu['knee'] / MASS:.2f} → {pa['knee'] / MASS:.2f} N·m/kg" in knee

    higher = [j for j in pu if pa[j] > pu[j] * (1 + 1e-6)]
    line = next(s for s in sentences if "higher with the device" in s.lower()
                and "knee's" not in s)
    if higher:
        for j in higher:
            assert f"the {j} ({pu[j]:.0f} → {pa[j]:.0f} N·m" in line
    else:
        assert line == "No joint's peak torque is higher with the device."
    for j in set(pu) - set(higher):
        assert f"the {j} (" not in line

    share = float(aided.trajectory["tip_grf_y_N"].max()) / (MASS * G)
    assert f"peaks at {100 * share:.1f} % of body weight" in text
    mu = float(np.nanmax(aided.trajectory["required_friction"]))
    assert f"friction coefficient of at least {mu:.2f} (the largest |Fx|/Fy at the tip)" in text
    assert "at least 0.07 (unaided)" in text  # the feet's check, only where it was audited
    # n of m over the checks that apply: the aided run's tip friction does not
    assert "unaided: 2 of 2 checks pass; aided-spring: 1 of 2 checks pass" in text
    effort = next(s for s in sentences if "effort" in s)
    assert _numbers(effort)[-1] == pytest.approx(-result["effort_reduction_pct"], abs=0.05)


def test_a_single_run_verdict_gives_its_peaks_per_kg():
    run = _audited(unaided_run(), [_check("finite numbers")])
    (peaks, *_rest) = verdict_sentences([run])
    p = _peaks(run.trajectory)
    for j in ("ankle", "knee", "hip"):
        assert f"{j} {p[j]:.0f} N·m ({p[j] / MASS:.2f} N·m/kg)" in peaks
    assert "device" not in " ".join(_rest)


def _ramp_run(t_stand: float, rising: bool = True):
    """Angles going linearly between seated and standing over [0, t_stand], then still."""
    run = unaided_run(samples=201, duration=2.0)
    t = run.trajectory["time_s"]
    seated = np.radians([63.0, 110.0, -113.0])
    standing = np.radians([90.0, 0.0, 0.0])
    s = np.clip(t / t_stand, 0.0, 1.0)[:, None]
    q = seated + s * (standing - seated)
    if not rising:  # a sit-down: standing still, then down to the seat at the end
        s = np.clip((t - (2.0 - t_stand)) / t_stand, 0.0, 1.0)[:, None]
        q = standing + s * (seated - standing)
    traj = dict(run.trajectory)
    for i, j in enumerate(("ankle", "knee", "hip")):
        traj[f"{j}_q_rad"] = q[:, i]
    return replace(run, trajectory=traj)


def test_seat_off_and_the_end_of_the_rise():
    ph = phases(_ramp_run(1.2))
    # the hip moves furthest (113°): within 2° of standing from 1.2 (1 - 2/113) s on
    expected = 1.2 * (1 - 2.0 / 113.0)
    assert ph.rising and ph.start_s == 0.0 and ph.start_label == "seat-off"
    assert expected <= ph.end_s < expected + 0.01  # the first sample at or after it
    assert ph.percent(ph.end_s) == pytest.approx(100.0) and ph.percent(0.0) == 0.0
    assert ph.phase(0.0) == "seat-off" and ph.phase(0.5) == "rising"
    assert ph.phase(ph.end_s) == "end of rise" and ph.phase(1.9) == "standing"
    assert ph.seconds(ph.percent(0.77)) == pytest.approx(0.77)

    down = phases(_ramp_run(0.8, rising=False))
    assert not down.rising and down.end_s == 2.0 and down.end_label == "seat contact"
    assert 1.2 <= down.start_s < 1.2 + 0.8 * 2.0 / 113.0 + 1e-12
    assert down.phase(0.5) == "standing" and down.phase(1.9) == "sitting down"


def test_the_literature_bands_are_per_leg_doubled_in_our_signs():
    # Yoshioka 2007 (per leg, extension positive): hip 0.24-1.92, knee 0.51-1.97,
    # ankle -0.11-1.32 N·m/kg; ours: both legs, knee extension negative
    for joint, (lo, hi) in {"hip": (0.48, 3.84), "knee": (-3.94, -1.02),
                            "ankle": (-0.22, 2.64)}.items():
        band = both_legs_band(joint)
        assert (band.low, band.high) == pytest.approx((lo, hi), abs=1e-12)
        assert band.low < band.high and "Computation of the kinematics" in band.source
    assert per_leg_extension("knee", -3.94) == pytest.approx(1.97)
    assert per_leg_extension("hip", 3.84) == pytest.approx(1.92)


def test_the_torque_figure_is_per_kg_with_the_bands(tmp_path, monkeypatch):
    """The drawn curves are τ / body mass; each joint's band is its both-leg range."""
    from matplotlib.figure import Figure

    drawn: list[Figure] = []
    real = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: (drawn.append(self),
                                                                  real(self, *a, **k)))
    run = unaided_run()
    joint_torques(tmp_path / "t.png", [run])
    (fig,) = drawn
    axes = [ax for ax in fig.axes if ax.get_ylabel().split(" ")[0] in ("ankle", "knee", "hip")]
    assert [ax.get_ylabel().split(" ")[0] for ax in axes] == ["ankle", "knee", "hip"]
    ph = phases(run)
    for ax in axes:
        joint = ax.get_ylabel().split(" ")[0]
        assert "N·m/kg" in ax.get_ylabel()
        (curve,) = [ln for ln in ax.lines if ln.get_label() == run.name]
        x, y = curve.get_data()
        tau = run.trajectory[f"{joint}_tau_Nm"]
        t_pct = ph.percent(run.trajectory["time_s"])
        shown = t_pct <= 150.0
        assert np.allclose(x, t_pct[shown]) and np.allclose(y, tau[shown] / MASS)
        band = both_legs_band(joint)
        spans = [p for p in ax.patches if p.get_label().startswith("Yoshioka 2007")]
        (span,) = spans
        ys = span.get_path().transformed(span.get_patch_transform()).vertices[:, 1]
        assert (ys.min(), ys.max()) == pytest.approx((band.low, band.high))


def test_the_page_opens_with_words_and_labels_its_numbers(pair):
    unaided, aided, result = pair
    text = report_html([RunPage(unaided), RunPage(aided)], result)
    assert text.index('id="verdict"') < text.index('id="validity"') < text.index('id="metrics"')
    # a labelled row: the plain name, the unit, the raw key in the title and data-key
    row = re.search(r'<tr data-key="peak_abs_torque_Nm.knee"><th title="peak_abs_torque_Nm.knee">'
                    r"knee peak torque, both legs combined</th><td>N·m</td>"
                    r'<td class="num">([^<]+)</td><td class="num">([^<]+)</td></tr>', text)
    assert row is not None
    pu, pa = _peaks(unaided.trajectory), _peaks(aided.trajectory)
    assert [float(v) for v in row.groups()] == pytest.approx([pu["knee"], pa["knee"]], rel=1e-3)
    # a reduction is shown as the change with the device (its negative)
    row = re.search(r'<tr data-key="knee_peak_reduction_pct">.*?<td>%</td>'
                    r'<td class="num">([^<]+)</td>', text)
    assert row is not None
    assert float(row.group(1)) == pytest.approx(-result["knee_peak_reduction_pct"], rel=1e-3)
    # the feet's peak in body weights
    row = re.search(r'data-key="feet_grf_vertical_N.max / \(body mass × g\)">.*?'
                    r'<td class="num">([^<]+)</td>', text)
    assert row is not None
    peak = float(unaided.trajectory["feet_grf_y_N"].max())
    assert float(row.group(1)) == pytest.approx(peak / (MASS * G), rel=1e-2)
    # the literature table: the peak knee extension moment per leg and kg, from τ2 < 0
    row = re.search(r"<th>knee: peak extension moment per leg</th>"
                    r'<td class="num">([^<]+)</td><td class="num">([^<]+)</td>'
                    r"<td>0.51 to 1.97</td><td>-3.94 to -1.02</td>", text)
    assert row is not None
    expected = [float(np.max(-r.trajectory["knee_tau_Nm"])) / MASS / 2 for r in (unaided, aided)]
    assert [float(v) for v in row.groups()] == pytest.approx(expected, rel=1e-3)
    # the conventions are stated, the raw keys kept in the appendix
    for needle in ("both legs combined", "knee flexion, hip extension", "seat-off",
                   "end of the rise", "body weights", "per leg", "jerk",
                   "<h2>Appendix: every summary key</h2>", ">knee_peak_reduction_pct<"):
        assert needle in text, needle


def test_the_marked_knots_are_where_the_jerk_jumps():
    """run_result's knot times against the motion itself: q̈ of a cubic spline is linear
    on each span, so its slope (the jerk) changes only across a knot."""
    from sitstand.report.prediction import run_result
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_scenario

    scenario = replace(load_scenario("unaided"), segments=8, samples=81)
    run = run_result(prepare(scenario).predict(starts=1))
    t = run.trajectory["time_s"]
    assert len(run.knot_times_s) == 7
    assert np.allclose(run.knot_times_s, t[0] + (t[-1] - t[0]) * np.arange(1, 8) / 8)
    qdd = np.column_stack([run.trajectory[f"{j}_qdd_rad_s2"] for j in ("ankle", "knee", "hip")])
    jerk = np.diff(qdd, axis=0) / np.diff(t)[:, None]  # per sample interval
    change = np.abs(np.diff(jerk, axis=0)).max(axis=1)  # at each interior sample
    # a sample interval pair [t_k-1, t_k+1] straddling a knot may change; no other may
    near = np.array([any(t[k - 1] < kt < t[k + 1] for kt in run.knot_times_s)
                     for k in range(1, t.size - 1)])
    assert near.sum() >= 7
    assert change[~near].max() < 1e-6 * change[near].max()
    assert change[near].max() > 0
