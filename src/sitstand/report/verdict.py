"""The report's opening sentences: what the prediction says, in words, from its numbers.

Every number in a sentence is read from the run's ``summary.json`` (or ``comparison.json``)
or from :mod:`sitstand.report.phases` (seat-off and the end of the rise), never computed
another way, so the words and the tables agree.  A sentence whose numbers are absent
(a run without a device has no device sentence) is left out.

With a comparison (``compare``, ``design``): the knee's peak change, the joints whose
peak is higher with the device (or none), the effort change, the device's peak push as a
share of body weight, the friction its tip needs, the validity checks passed (n of m,
per run) and how long the rise takes.  With one run: its peak torques, the device's
numbers if it has one, its checks and the rise's duration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from sitstand.report.phases import phases
from sitstand.report.run import HUMAN_JOINTS, RunResult


def _num(value: Any) -> float | None:
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    return None


def _signed_pct(value: float) -> str:
    return f"{value:+.1f} %".replace("-", "−")


def checks_passed(summary: Mapping[str, Any]) -> tuple[int, int] | None:
    """(passed, applicable) physical checks of a run's validity list, or None if unaudited."""
    checks = summary.get("validity")
    if not isinstance(checks, list) or not checks:
        return None
    applies = [c for c in checks if c.get("applies", True)]
    return sum(bool(c.get("ok")) for c in applies), len(applies)


def feet_friction_needed(summary: Mapping[str, Any]) -> float | None:
    """The feet's worst |F_x|/F_y on the dense grid (the validity check ``feet friction``)."""
    for c in summary.get("validity") or ():
        if c.get("name") == "feet friction":
            return _num(c.get("worst"))
    return None


def _peak(summary: Mapping[str, Any], joint: str, key: str = "peak_abs_torque_Nm") -> (
        float | None):
    peaks = summary.get(key)
    return _num(peaks.get(joint)) if isinstance(peaks, Mapping) else None


def _comparison_sentences(comparison: Mapping[str, Any]) -> list[str]:
    unaided = comparison.get("unaided") or {}
    aided = comparison.get("aided") or {}
    out: list[str] = []
    knee = _num(comparison.get("knee_peak_reduction_pct"))
    if knee is not None:
        change = -knee
        direction = "lower" if change < 0 else "higher"
        text = (f"With the device the knee's peak torque is {abs(change):.1f} % {direction}"
                if abs(change) >= 0.05 else "With the device the knee's peak torque is unchanged")
        before, after = _peak(unaided, "knee"), _peak(aided, "knee")
        if before is not None and after is not None:
            text += f" ({before:.0f} → {after:.0f} N·m, both legs combined"
            b_kg, a_kg = (_peak(s, "knee", "peak_abs_torque_Nm_per_kg") for s in (unaided, aided))
            if b_kg is not None and a_kg is not None:
                text += f"; {b_kg:.2f} → {a_kg:.2f} N·m/kg"
            text += ")"
        out.append(text + ".")
    higher = comparison.get("joints_peak_higher_with_device")
    if isinstance(higher, list):
        if not higher:
            out.append("No joint's peak torque is higher with the device.")
        else:
            parts = []
            for j in higher:
                before, after = _peak(unaided, j), _peak(aided, j)
                pct = _num(comparison.get(f"{j}_peak_reduction_pct"))
                detail = []
                if before is not None and after is not None:
                    detail.append(f"{before:.0f} → {after:.0f} N·m")
                if pct is not None:
                    detail.append(_signed_pct(-pct))
                parts.append(f"the {j}" + (f" ({', '.join(detail)})" if detail else ""))
            out.append("Higher with the device: " + " and ".join(parts) + ".")
    effort = _num(comparison.get("effort_reduction_pct"))
    if effort is not None:
        out.append(f"The dynamic effort (∫ Σ τ² dt) changes by {_signed_pct(-effort)}.")
    return out


def _device_sentences(summary: Mapping[str, Any]) -> list[str]:
    out: list[str] = []
    share = _num(summary.get("device_peak_body_weight_share"))
    force = _num(summary.get("peak_device_force_N"))
    if share is not None:
        text = (f"The device's vertical push on the floor peaks at {100 * share:.1f} % of body "
                "weight")
        out.append(text + (f" (its axial force at most {force:.0f} N)." if force is not None
                           else "."))
    elif force is not None:
        out.append(f"The device's axial force peaks at {force:.0f} N.")
    mu = _num(summary.get("required_friction"))
    if mu is not None:
        out.append(f"Its tip needs a friction coefficient of at least {mu:.2f} (the largest "
                   "|Fx|/Fy at the tip) not to slip.")
    return out


def _single_run_sentences(run: RunResult) -> list[str]:
    s = run.summary
    parts = []
    for j in HUMAN_JOINTS:
        tau, per_kg = _peak(s, j), _peak(s, j, "peak_abs_torque_Nm_per_kg")
        if tau is not None:
            parts.append(f"{j} {tau:.0f} N·m" + (f" ({per_kg:.2f} N·m/kg)" if per_kg is not None
                                                   else ""))
    return ["Peak torques, both legs combined: " + ", ".join(parts) + "."] if parts else []


def verdict_sentences(runs: Sequence[RunResult],
                      comparison: Mapping[str, Any] | None = None) -> list[str]:
    """The report's opening sentences, in order (see the module docstring)."""
    out: list[str] = []
    if comparison is not None:
        out += _comparison_sentences(comparison)
        aided = comparison.get("aided")
        if isinstance(aided, Mapping):
            out += _device_sentences(aided)
    else:
        for run in runs:  # several runs without a comparison (a cycle): each by name
            own = _single_run_sentences(run) + _device_sentences(run.summary)
            out += [f"{run.name}: {s}" for s in own] if len(runs) > 1 else own
    feet = [(run.name, feet_friction_needed(run.summary)) for run in runs]
    feet_known = [(n, mu) for n, mu in feet if mu is not None]
    if feet_known:
        out.append("The feet need a friction coefficient of at least "
                   + ", ".join(f"{mu:.2f} ({n})" for n, mu in feet_known) + ".")
    checks = [(run.name, checks_passed(run.summary)) for run in runs]
    known = [(n, c) for n, c in checks if c is not None]
    if known:
        out.append("Physical validity: " + "; ".join(
            f"{n}: {c[0]} of {c[1]} checks pass" for n, c in known) + ".")
    timing = []
    for run in runs:
        ph = phases(run)
        timing.append(f"{ph.movement_s:.2f} s ({run.name}, of {ph.last_s - ph.first_s:.2f} s "
                      "simulated)")
    what = "From seat-off to standing takes " if all(phases(r).rising for r in runs) else (
        "The movement takes ")
    out.append(what + ", ".join(timing) + ".")
    return out


__all__ = ["checks_passed", "feet_friction_needed", "verdict_sentences"]
