"""What the page is sent for one solve: the rise, the drawing, the capacity band, the verdict.

Runs in the solver worker (:mod:`sitstand.designer.worker`), which holds the
:class:`~sitstand.scenarios.predict.Prediction`; the page gets plain JSON.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sitstand.report.drawing import stick_frames
from sitstand.report.prediction import run_result
from sitstand.report.run import json_ready
from sitstand.scenarios.predict import Prediction
from sitstand.scenarios.scenario import HUMAN_JOINTS

UNAIDED_KEYS = ("time_s", "ankle_tau_Nm", "knee_tau_Nm", "hip_tau_Nm", "cop_x_m",
                "feet_grf_x_N", "feet_grf_y_N")
"""The unaided twin's series the page draws beside the aided ones."""


def prediction_json(prediction: Prediction, twin: Prediction | None, goal: str | None,
                    info: dict[str, Any]) -> dict[str, Any]:
    """The page's (and ``POST /api/predict``'s) answer for one solve (JSON-ready).

    Keys: ``status``, ``valid``, ``summary`` (as ``summary.json``), ``trajectory`` (every
    series of ``trajectory.csv``, (201,) each, NaN as null), ``capacity`` (per human joint
    ``lower``/``upper``, N·m, (201,): the subject's strength at each sample's angle and
    rate), ``figure`` (the stick figure's points at every sample, m, see
    :func:`figure_json`), ``unaided`` (the twin's status, summary and torques, when the
    device is on), ``verdict`` (lines of words), ``solve`` (``info``: method, times).
    """
    result: dict[str, Any] = plain(_answer(prediction, twin, goal, info))
    return result


def prediction_bytes(prediction: Prediction, twin: Prediction | None, goal: str | None,
                     info: dict[str, Any]) -> bytes:
    """:func:`prediction_json` encoded as JSON (what the worker sends), the same document:
    orjson writes the NumPy arrays itself (NaN and ±inf as null, as :func:`plain`), so
    that they are not made into lists of Python floats first (an aided-spring answer
    with its unaided twin, encoding included: 5.3 → 0.9 ms; the same bytes, a test)."""
    import orjson

    return orjson.dumps(_answer(prediction, twin, goal, info),
                        option=orjson.OPT_SERIALIZE_NUMPY, default=_encodable)


def _encodable(value: Any) -> Any:
    """What orjson does not write itself: a strided NumPy array as a contiguous copy, the
    rest as :func:`sitstand.report.run.json_ready` makes it."""
    if isinstance(value, np.ndarray):
        return np.ascontiguousarray(value)
    return json_ready(value)


def _answer(prediction: Prediction, twin: Prediction | None, goal: str | None,
            info: dict[str, Any]) -> dict[str, Any]:
    """:func:`prediction_json`'s content, its arrays as they are."""
    from sitstand.body.strength import torque_bounds

    traj = prediction.trajectory
    subject = prediction.scenario.subject
    capacity = {}
    for j in HUMAN_JOINTS:
        low, high = torque_bounds(j, traj[f"{j}_q_rad"], traj[f"{j}_qd_rad_s"], subject)
        capacity[j] = {"lower": np.asarray(low), "upper": np.asarray(high)}
    out: dict[str, Any] = {
        "status": prediction.status,
        "valid": prediction.success,
        "summary": prediction.summary,
        "trajectory": traj,
        "capacity": capacity,
        "figure": figure_json(prediction),
        "verdict": verdict_lines(prediction, twin, goal),
        "goal": goal,
        "solve": info,
    }
    if twin is not None:
        out["unaided"] = {
            "status": twin.status,
            "valid": twin.success,
            "summary": twin.summary,
            "trajectory": {k: twin.trajectory[k] for k in UNAIDED_KEYS if k in twin.trajectory},
        }
    return out


def plain(value: Any) -> Any:
    """:func:`sitstand.report.run.json_ready` with a fast path for float arrays (NaN and
    ±inf become None), which are most of an answer: ~4 ms instead of ~15 ms a solve."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        finite = np.isfinite(value)
        if finite.all():
            return value.tolist()
        return [v if ok else None for v, ok in zip(value.tolist(), finite.tolist())]
    if isinstance(value, list | tuple) and value and isinstance(value[0], np.ndarray):
        return [plain(v) for v in value]
    return json_ready(value)


def figure_json(prediction: Prediction) -> dict[str, Any]:
    """The stick figure at every reported sample (:func:`sitstand.report.drawing.stick_frames`,
    as the animation draws it): points (N, 2) m, forces (N, 2) N, the chair, the foot and
    the arrows' scale (m per N)."""
    f = stick_frames(run_result(prediction))
    return {
        "time_s": f.time, "ankle": f.ankle, "knee": f.knee, "hip": f.hip,
        "shoulder": f.shoulder, "head_centre": f.head_centre, "head_radius": f.head_radius,
        "com": f.com, "tip": f.tip, "feet_point": f.feet_point, "feet_force": f.feet_force,
        "tip_force": f.tip_force, "arrow_m_per_N": f.arrow_m_per_N,
        "seat_height": f.seat_height, "seat_x": list(f.seat_x), "foot": list(f.foot),
        "bounds": list(f.bounds),
    }


def verdict_lines(prediction: Prediction, twin: Prediction | None, goal: str | None) -> list[str]:
    """The verdict in words, first the line the report opens with (the physical validity
    or the solver's failure), then the strength used, the device's effect against the
    unaided rise of the same task, and whether the design goal holds."""
    s = prediction.summary
    name = prediction.scenario.name
    if prediction.status == "physically_invalid":
        return [f"{name}: physically invalid — {s['first_failed_check']}"]
    if not prediction.success:
        return [f"{name}: {prediction.status}: {s['solver']['message']}"]
    n = sum(bool(c.applies) for c in prediction.checks)
    lines = [f"{name}: physically valid — all {n} physical checks pass on the dense grid "
             f"(feet {s.get('feet', 'contact')})."]
    use = s["capacity_use_pct"]
    worst = max(HUMAN_JOINTS, key=lambda j: use[j])
    uses = ", ".join(f"{j} {use[j]:.0f} %" for j in HUMAN_JOINTS)
    if use[worst] <= 100.0:
        lines.append(f"Within the person's strength: peak use {uses}.")
    else:
        lines.append(f"Beyond the person's strength at the {worst}: {use[worst]:.0f} % at "
                     f"t = {s['capacity_use_peak_at_s'][worst]:.2f} s (peak use {uses}).")
    if twin is None or not twin.success:
        if twin is not None:
            lines.append(f"The unaided rise of the same task did not solve ({twin.status}).")
        return lines
    u = twin.summary
    change = {j: _pct(s["peak_abs_torque_Nm"][j], u["peak_abs_torque_Nm"][j])
              for j in HUMAN_JOINTS}
    effort = _pct(s["dynamic_effort_human_joints"], u["dynamic_effort_human_joints"])
    peaks = ", ".join(f"{j} {change[j]:+.0f} %" for j in HUMAN_JOINTS)
    push = s.get("peak_device_force_N")
    share = s.get("device_peak_body_weight_share")
    lines.append(f"With the device against unaided: peak torque {peaks}; effort {effort:+.0f} %; "
                 f"the device pushes at most {push:.0f} N "
                 f"({100 * share:.0f} % of body weight at the tip)." if push is not None
                 and share is not None else
                 f"With the device against unaided: peak torque {peaks}; effort {effort:+.0f} %.")
    unaided_use = max(u["capacity_use_pct"].values())
    if goal == "no-joint-higher":
        higher = [j for j in HUMAN_JOINTS if change[j] > 1e-4]
        lines.append("Goal no-joint-higher: met, no joint's peak torque is above unaided."
                     if not higher else
                     f"Goal no-joint-higher: not met, {', '.join(higher)} peak above unaided.")
    elif goal == "within-capacity":
        met = use[worst] <= 100.0
        lines.append(f"Goal within-capacity: {'met' if met else 'not met'} — the rise uses "
                     f"{use[worst]:.0f} % of the {worst}'s strength (unaided: "
                     f"{unaided_use:.0f} % at its weakest joint).")
    elif goal == "min-effort":
        lines.append(f"Goal min-effort: the effort is {100 + effort:.0f} % of unaided.")
    return lines


def _pct(a: float, b: float) -> float:
    """Change of ``a`` against ``b``, per cent."""
    return 100.0 * (a - b) / b if b else 0.0
