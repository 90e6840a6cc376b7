"""Re-run the predictions behind docs/validation.md ("Strength: capacity use against the
literature") and print the numbers as Markdown.

Run (single process, 185-203 s here)::

    PYTHONPATH=src .venv/bin/python scripts/strength_claims.py

Sections: (1) the capacity use of the unaided preset (capacity reported, not imposed)
for young, 60- and 70-year-old men and women of the preset's 70 kg and 1.75 m, and of a
measured rise (OpenCap STS1, ``examples/data/STS1.mot``);
(2) the lowest knee strength factor at which the unaided rise is possible within
strength (``[limits] capacity = true``) for a young man and a 70-year-old woman;
(3) the study's device with the capacities: the co-designed spring (aided-spring) for
the default subject and for weak knees, and the study's own aided model's capacity use.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from sitstand.api import comparison_scenarios
from sitstand.body.human import Subject
from sitstand.scenarios.predict import comparison, prepare
from sitstand.scenarios.scenario import load_scenario

JOINTS = ("ankle", "knee", "hip")
SATURATED = 0.99  # "at its strength": within 1 % of it on the reported samples
STARTS = 2  # for every capacity-on solve (an infeasible one costs 3-40 s)
STS1 = Path(__file__).resolve().parents[1] / "examples" / "data" / "STS1.mot"
# The worst-use direction of each joint, by the sign of its torque (docs/strength.md).
DIRECTION = {
    "ankle": ("plantarflexion", "dorsiflexion"),
    "knee": ("flexion", "extension"),
    "hip": ("extension", "flexion"),
}


def _capacity_on(sc):
    return replace(sc, limits=replace(sc.limits, capacity=True))


def _subject(sex: str, age: float | None, knee: float = 1.0) -> Subject:
    strength = {} if knee == 1.0 else {"knee": knee}
    return Subject(70.0, 1.75, sex, age_years=age, strength=strength)


def _who(s: Subject) -> str:
    age = "18-25 (age unset)" if s.age_years is None else f"{s.age_years:.0f}"
    return f"{s.sex}, {age}"


def _use(p) -> str:
    """Peak |τ|/strength per joint, %, with its instant and direction."""
    s, t = p.summary, p.trajectory
    out = []
    for j in JOINTS:
        if f"{j}_tau_Nm" not in t:  # a passive joint (the study's aided model's ankle)
            out.append("passive")
            continue
        k = int(np.nanargmax(t[f"{j}_capacity_use"]))
        side = DIRECTION[j][0] if t[f"{j}_tau_Nm"][k] >= 0 else DIRECTION[j][1]
        pct, at = s["capacity_use_pct"][j], s["capacity_use_peak_at_s"][j]
        out.append(f"{pct:.1f} ({side}, {at:.2f} s)")
    return " | ".join(out)


def _saturated(p) -> str:
    """When each joint is within 1 % of its strength (first … last reported sample)."""
    t = p.trajectory
    parts = []
    for j in JOINTS:
        at = t["time_s"][t[f"{j}_capacity_use"] >= SATURATED]
        if at.size:
            parts.append(f"{j} {at.min():.2f}–{at.max():.2f} s")
    return ", ".join(parts) or "none"


def _cop(p) -> str:
    c, f = p.summary["cop_x_m"], p.summary["foot_x_m"]
    if c is None:
        return "–"
    return f"{c['min']:+.3f} … {c['max']:+.3f} (foot {f['heel']:+.3f} … {f['toe']:+.3f})"


def _strength_check(p) -> str:
    """The audit's strength check when it failed (worst |τ|/strength), else ''."""
    for c in p.summary["validity"]:
        if c["name"] == "joint torques within strength" and not c["ok"]:
            return (f"; strength check: worst {c['worst']:.7f} at {c['at_time_s']:.3f} s "
                    f"({c['detail']})")
    return ""


def _status(p) -> str:
    s = p.summary
    if s["status"] == "physically_invalid":
        return f"physically_invalid{_strength_check(p)}"
    if not p.best.success:
        return f"{s['status']} ({s['solver']['message'][:100]})"
    return s["status"]


def section_1() -> None:
    print("## 1. Capacity use of the unaided preset (70 kg, 1.75 m; capacity reported)\n")
    sc = load_scenario("unaided")
    off, on = prepare(sc), prepare(_capacity_on(sc))
    print("| subject | status | ankle use % | knee use % | hip use % | knee above 100 % "
          "| knee peak N·m | knee strength at seat-off N·m | capacity on: status, effort, "
          "knee / hip / ankle use % |")
    print("|---|---|---|---|---|---|---|---|---|")
    from sitstand.body.strength import capacity

    for sex in ("male", "female"):
        for age in (None, 60.0, 70.0):
            subj = _subject(sex, age)
            p = off.predict(sc.with_subject(subj), processes=1)
            t = p.trajectory
            over = t["time_s"][t["knee_capacity_use"] > 1.0]
            above = f"{over.min():.2f}–{over.max():.2f} s" if over.size else "never"
            cap0 = capacity("knee", "extension", t["knee_q_rad"][0], 0.0, subj)
            c = on.predict(_capacity_on(sc).with_subject(subj), starts=STARTS, processes=1)
            u = c.summary["capacity_use_pct"]
            print(f"| {_who(subj)} | {p.status} | {_use(p)} | {above} "
                  f"| {p.summary['peak_abs_torque_Nm']['knee']:.1f} | {cap0:.1f} "
                  f"| {_status(c)}, {p.summary['dynamic_effort']:.0f} → "
                  f"{c.summary['dynamic_effort']:.0f}, "
                  f"{u['knee']:.1f} / {u['hip']:.1f} / {u['ankle']:.1f} |", flush=True)
    print(f"\nseated pose (q_start): {np.degrees(sc.boundary.q_start).round(1)} deg, "
          f"qd_start {sc.boundary.qd_start} rad/s; T = {sc.duration_s} s")
    strengths_at_seat_off(sc)
    print()
    measured()


def strengths_at_seat_off(sc) -> None:
    """The default subject's strengths (both legs) that decide the seat-off instant."""
    from sitstand.body.human import three_link_body
    from sitstand.body.strength import capacity

    s, q0, qd0 = sc.subject, sc.boundary.q_start, sc.boundary.qd_start
    m = s.mass_kg
    b = three_link_body(s)
    knee_y = b.foot.ankle_height_m + b.shank.length_m * np.sin(q0[0])
    hip_y = knee_y + b.thigh.length_m * np.sin(q0[0] + q0[1])
    print(f"seated pose: knee joint {knee_y:.3f} m and hip joint {hip_y:.3f} m above the floor; "
          f"standing knee joint height {b.foot.ankle_height_m + b.shank.length_m:.3f} m")
    for label, deg in (("110 deg (the preset)", 110.0), ("94.4 deg (STS1 rise 2)", 94.4),
                       ("65 deg (near Anderson's peak)", 65.0)):
        c = capacity("knee", "extension", np.radians(deg), 0.0, s)
        print(f"knee extension, isometric, at {label}: {c:.1f} N·m both legs "
              f"= {c / 2 / m:.2f} N·m/kg per leg")
    c = capacity("hip", "flexion", q0[2], qd0[2], s)
    print(f"hip flexion at the seated pose and its rate ({qd0[2]} rad/s): {c:.2f} N·m")
    c = capacity("ankle", "flexion", q0[0], qd0[0], s)
    print(f"ankle dorsiflexion at the seated pose: {c:.1f} N·m")


def measured() -> None:
    """The capacity use of the measured rises of STS1 (3-link inverse dynamics of the
    measured motion, no chair force) and of the prediction of rise 2."""
    if not STS1.exists():
        print(f"(STS1 not found at {STS1}: measured rows skipped)\n")
        return
    from sitstand.body.strength import torque_bounds
    from sitstand.io.opensim_files import read_storage
    from sitstand.measured.inverse import rise_inverse_dynamics
    from sitstand.measured.mapping import map_to_three_links
    from sitstand.measured.segment import segment_recording
    from sitstand.measured.validate import validate_motion

    subj = Subject(78.2, 1.96, "male")  # docs/validation.md; age unknown: 18-25 surfaces
    series = read_storage(STS1)
    mapped = map_to_three_links(series)
    print("### STS1 (78.2 kg, 1.96 m, male; measured motion, 3-link inverse dynamics)\n")
    print("| rise | seat-off knee deg | knee use % (at) | knee τ N·m / strength N·m there "
          "| hip use % | ankle use % | model-implied CoP at seat-off m | vertical force at "
          "seat-off BW |")
    print("|---|---|---|---|---|---|---|---|")
    for n, r in enumerate(segment_recording(series), 1):
        d = rise_inverse_dynamics(mapped.time, mapped.q, subj, window=(r.seat_off_s, r.end_s))
        peak = {}
        for k, j in enumerate(JOINTS):
            lo, hi = torque_bounds(j, d.q[:, k], d.qd[:, k], subj)
            use = np.where(d.tau[:, k] >= 0, d.tau[:, k] / hi, d.tau[:, k] / lo)
            i = int(np.argmax(use))
            strength = hi[i] if d.tau[i, k] >= 0 else -lo[i]
            peak[j] = (100 * use[i], d.time[i] - d.time[0], d.tau[i, k], strength)
        kn = peak["knee"]
        print(f"| {n}{' (truncated)' if r.truncated else ''} | {np.degrees(d.q[0, 1]):.1f} "
              f"| {kn[0]:.1f} ({kn[1]:.2f} s) | {abs(kn[2]):.0f} / {kn[3]:.0f} "
              f"| {peak['hip'][0]:.0f} | {peak['ankle'][0]:.0f} | {d.cop_x[0]:+.3f} "
              f"| {d.grf[0, 1] / d.body_weight_n:.2f} |", flush=True)
    v = validate_motion(STS1, subject=subj, processes=1)
    p = v.prediction
    print(f"\nprediction of rise 2 (measured boundary, T = {v.scenario.duration_s:.2f} s): "
          f"{p.status}; use % ankle | knee | hip: {_use(p)}; "
          f"knee peak {p.summary['peak_abs_torque_Nm']['knee']:.1f} N·m\n")


def lowest_knee(sex: str, age: float | None) -> None:
    """Grid 1.0, 0.9, … down to the first failure, then halve the last step twice."""
    sc = _capacity_on(load_scenario("unaided"))
    pr = prepare(sc)
    print(f"\n### {sex}, {'18-25 (age unset)' if age is None else f'{age:.0f}'}\n")
    print("| knee factor | status | ankle use % | knee use % | hip use % | within 1 % of strength "
          "| CoP x m | effort | iterations | s |")
    print("|---|---|---|---|---|---|---|---|---|---|")

    def run(k: float) -> bool:
        t0 = time.perf_counter()
        p = pr.predict(sc.with_subject(_subject(sex, age, k)), starts=STARTS, processes=1)
        s = p.summary
        print(f"| {k:.3f} | {_status(p)} | {_use(p)} | {_saturated(p)} | {_cop(p)} "
              f"| {s['dynamic_effort']:.0f} | {s['solver']['iterations']} "
              f"| {time.perf_counter() - t0:.1f} |", flush=True)
        return p.success

    ok, k = None, 1.0
    while k > 0.05 and run(k):
        ok, k = k, round(k - 0.1, 3)
    fail, step = k, 0.1
    for _ in range(2):  # 0.05, then 0.025
        step /= 2
        mid = round(fail + step, 3)
        if run(mid):
            ok = mid
        else:
            fail = mid
    print(f"\nlowest knee factor possible within strength: {ok} (impossible at {fail}; "
          f"{STARTS} starts each)")


def section_2() -> None:
    print("## 2. The weakest knee that still rises (unaided, capacity on)")
    lowest_knee("male", None)
    lowest_knee("female", 70.0)
    print()


def device_row(label: str, p, u=None) -> None:
    s = p.summary
    d = s["design"] or {}
    design = (f"k {d['stiffness_N_m']:.0f} N/m, L0 {d['free_length_m']:.3f} m, tip "
              f"{d['ground_x_m']:.2f} m, peak {s['peak_device_force_N']:.0f} N") if d else "–"
    pk = s["peak_abs_torque_Nm"]
    rel = ""
    if u is not None:
        c = comparison(u, p)
        rel = (f" | knee {-c['knee_peak_reduction_pct']:+.0f} %, hip "
               f"{-c['hip_peak_reduction_pct']:+.0f} %, "
               f"ankle {-c['ankle_peak_reduction_pct']:+.0f} %, "
               f"effort {-c['effort_reduction_pct']:+.0f} %")
    print(f"| {label} | {_status(p)} | {_use(p)} | {pk['ankle']:.1f} / {pk['knee']:.1f} / "
          f"{pk['hip']:.1f} | {s['dynamic_effort']:.0f} | {design} | {_cop(p)}{rel or ' | '} |",
          flush=True)


def section_3() -> None:
    print("## 3. The device with the capacities (default subject unless named)\n")
    print("| run | status | ankle use % | knee use % | hip use % | ankle / knee / hip peak N·m "
          "| effort | design | CoP x m | against the unaided rise of the same strength |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    u_sc, a_sc = comparison_scenarios("aided-spring")
    u = prepare(u_sc).predict(processes=1)
    device_row("unaided, capacity off (preset starts)", u)
    a = prepare(a_sc).predict(processes=1, start_from=u)
    device_row("aided-spring, capacity off (preset starts + the unaided motion)", a, u)
    pu, pa = prepare(_capacity_on(u_sc)), prepare(_capacity_on(a_sc))
    weak_u, weak_a = [], []
    for k in (1.0, 0.8, 0.55, 0.525, 0.5):
        subj = _subject("male", None, k)
        uk = pu.predict(_capacity_on(u_sc).with_subject(subj), starts=STARTS, processes=1,
                        start_from=weak_u[-1:] or None)
        device_row(f"unaided, capacity on, knee {k}", uk)
        # the aided rise also starts from the previous (stronger) aided rises that solved
        ak = pa.predict(_capacity_on(a_sc).with_subject(subj), starts=STARTS, processes=1,
                        start_from=[uk, *weak_a[-2:]] if uk.best.success else weak_a[-2:] or None)
        device_row(f"aided-spring, capacity on, knee {k}", ak, uk if uk.best.success else None)
        if uk.best.success:
            weak_u.append(uk)
        if ak.best.success:
            weak_a.append(ak)
    print()
    u, a = comparison_scenarios("aided")
    up = prepare(u).predict(processes=1)
    ap = prepare(a).predict(processes=1, start_from=up)
    print("study's aided model (Table 4.2, T = 5 s, ankle passive; capacity off):")
    print(f"  unaided twin: {up.status}; use % ankle | knee | hip: {_use(up)}")
    print(f"  aided:        {ap.status}; use % ankle | knee | hip: {_use(ap)}\n")


def main() -> None:
    start = time.perf_counter()
    section_1()
    section_2()
    section_3()
    print(f"total {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
