"""Re-run the configurations behind docs/validation.md ("The study's claims") and print
the numbers as Markdown. Run: ``.venv/bin/python scripts/study_claims.py``."""

from __future__ import annotations

from dataclasses import replace

from sitstand.api import comparison_scenarios
from sitstand.scenarios.predict import comparison, prepare
from sitstand.scenarios.scenario import load_scenario

G = 9.81


def _effort(prediction, joints) -> float:
    """The unaided run's effort over the aided run's effort joints (like for like)."""
    import numpy as np

    t = prediction.trajectory
    return float(np.trapezoid(sum(t[f"{j}_tau_Nm"] ** 2 for j in joints), t["time_s"]))


def _cop(prediction) -> str:
    """The feet's centre of pressure, m from the ankle (min … max), and the foot."""
    s = prediction.summary
    c, f = s["cop_x_m"], s["foot_x_m"]
    return f"{c['min']:.3f} … {c['max']:.3f} (foot {f['heel']:.3f} … {f['toe']:.3f})"


def run(label: str, unaided, aided) -> None:
    u = prepare(unaided).predict()
    a = prepare(aided).predict(start_from=u)  # as ``sitstand compare`` does
    c = comparison(u, a)
    s = a.summary
    print(
        f"| {label} | {u.summary['status']}/{s['status']} "
        f"| {u.summary['peak_abs_torque_Nm']['knee']:.0f} → {s['peak_abs_torque_Nm']['knee']:.0f} "
        f"({-c['knee_peak_reduction_pct']:+.0f} %) "
        f"| {u.summary['peak_abs_torque_Nm']['hip']:.0f} → {s['peak_abs_torque_Nm']['hip']:.0f} "
        f"({-c['hip_peak_reduction_pct']:+.0f} %) "
        f"| {u.summary['peak_abs_torque_Nm']['ankle']:.0f} → "
        f"{s['peak_abs_torque_Nm']['ankle']:.0f} "
        f"| {c['any_joint_peak_higher_with_device']} "
        f"| {round(s['min_device_force_N']) + 0:.0f} … {s['peak_device_force_N']:.0f} "
        f"| {s['device_peak_body_weight_share']:.0%} "
        f"| {s['tip_grf_x_abs_max_N']:.0f} N ({s['tip_grf_x_abs_max_N'] / G:.1f} kg) "
        f"| {s['required_friction']:.2f} "
        f"| {s['device_ground_x_m']:.2f} "
        f"| {u.summary['com_x_m']['min']:.3f} … {u.summary['com_x_m']['max']:.3f} "
        f"| {_cop(u)} | {_cop(a)} "
        f"| {-c['effort_reduction_pct']:+.0f} % "
        f"| {_effort(u, aided.effort_joints):.0f} → {s['dynamic_effort']:.0f} |",
        flush=True,
    )


def main() -> None:
    print(
        "| configuration | status (unaided/aided) | knee peak N·m | hip peak N·m | ankle peak N·m "
        "| any joint higher | device force N | tip peak share of body weight "
        "| tip max horizontal | tip friction needed | ground point m | unaided CoM x m "
        "| unaided CoP x m | aided CoP x m "
        "| effort change, ankle+knee+hip | effort over the aided run's effort joints |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    u, a = comparison_scenarios("aided")
    run("study's aided model (push ≤ 400 N, Table 4.2, T = 5 s, ankle passive)", u, a)
    literal = replace(a, name="aided-free", device=replace(a.device, force="free"))
    run("the same, taken literally (device force free)", u, literal)
    u, a = comparison_scenarios("aided-spring")
    run("spring co-designed with the motion (Table 3.2, T = 2 s, ankle actuated)", u, a)
    for x in (0.25, 0.40):
        fixed = replace(
            a, name=f"spring-at-{x}", device=replace(a.device, ground_x_m=x, ground_x_range_m=None)
        )
        run(f"spring co-designed, tip fixed {x:.2f} m in front of the ankle", u, fixed)
    unaided = load_scenario("unaided")
    print(f"\nunaided preset: T = {unaided.duration_s} s")


if __name__ == "__main__":
    main()
