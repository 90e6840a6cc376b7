"""Plain-language names and units of the summary's keys, for the report's tables.

``summary.json`` keeps its dotted keys (``solver.build_time_s``,
``peak_abs_torque_Nm.knee``, ``knee_peak_reduction_pct`` …): scripts read them.  The
report shows each as a :class:`Label` (what it is, in words, and its unit), with the raw
key beside it; a key without a label is shown only in the report's appendix, raw.

Some keys are shown transformed, and say so: a ``*_reduction_pct`` as the *change* with
the device (its negative: −21 % means the device lowers the peak), a body-weight share
in per cent.
"""

from __future__ import annotations

from dataclasses import dataclass

JOINT_NAMES = ("ankle", "knee", "hip")


@dataclass(frozen=True)
class Label:
    """How the report shows one summary key.

    Attributes:
        text: the plain-language name.
        unit: the unit as shown (``""`` for none).
        factor: the value shown is the key's value times this (e.g. −1 for a reduction
            shown as a change, 100 for a share shown in per cent).
        digits: significant digits shown.
    """

    text: str
    unit: str = ""
    factor: float = 1.0
    digits: int = 4


def _joint_labels() -> dict[str, Label]:
    out: dict[str, Label] = {}
    for j in JOINT_NAMES:
        out[f"peak_abs_torque_Nm.{j}"] = Label(f"{j} peak torque, both legs combined", "N·m")
        out[f"peak_abs_torque_Nm_per_kg.{j}"] = Label(
            f"{j} peak torque per kg of body mass, both legs combined", "N·m/kg")
        out[f"capacity_use_pct.{j}"] = Label(f"{j} peak torque as a share of strength", "%")
        out[f"capacity_use_peak_at_s.{j}"] = Label(f"{j}: time of that peak", "s", digits=3)
    return out


def _comparison_labels() -> dict[str, Label]:
    out = {f"{j}_peak_reduction_pct": Label(f"{j} peak torque, change with the device", "%",
                                            -1.0) for j in JOINT_NAMES}
    out["effort_reduction_pct"] = Label("dynamic effort, change with the device", "%", -1.0)
    out["joints_peak_higher_with_device"] = Label("joints whose peak is higher with the device")
    out["any_joint_peak_higher_with_device"] = Label("any joint's peak higher with the device")
    return out


LABELS: dict[str, Label] = {
    "status": Label("result"),
    "scenario": Label("scenario"),
    "subject.mass_kg": Label("body mass", "kg"),
    "subject.height_m": Label("height", "m"),
    "subject.sex": Label("sex"),
    "subject.age_years": Label("age", "years"),
    "duration_s": Label("simulated duration (seat-off to the last sample)", "s"),
    **_joint_labels(),
    "dynamic_effort_human_joints": Label("dynamic effort ∫ Σ τ² dt, human joints", "N²·m²·s"),
    "feet_grf_vertical_N.max": Label("feet: peak vertical ground force", "N"),
    "feet_grf_vertical_N.min": Label("feet: least vertical ground force", "N"),
    "cop_x_m.min": Label("feet: centre of pressure, rearmost (from the ankle)", "m"),
    "cop_x_m.max": Label("feet: centre of pressure, foremost (from the ankle)", "m"),
    "peak_device_force_N": Label("device: peak axial force", "N"),
    "device_peak_body_weight_share": Label(
        "device: peak vertical push on the floor, share of body weight", "%", 100.0),
    "required_friction": Label("device tip: friction coefficient needed, max |Fx|/Fy", ""),
    "tip_grf_x_abs_max_N": Label("device tip: peak horizontal force", "N"),
    "design.stiffness_N_m": Label("device: spring stiffness", "N/m"),
    "design.free_length_m": Label("device: spring free length", "m"),
    "design.ground_x_m": Label("device: tip position in front of the ankle", "m"),
    "device_length_m.min": Label("device: shortest length", "m"),
    "device_length_m.max": Label("device: longest length", "m"),
    "min_singularity_measure": Label("device loop: least singularity measure (0 = singular)"),
    "device_force_mode": Label("device: force model"),
    "feet": Label("feet model"),
    "solver.status": Label("solver: status"),
    "solver.iterations": Label("solver: iterations of the best start"),
    "solver.starts": Label("solver: starts run"),
    "solver.successes": Label("solver: starts that converged"),
    "solver.abandoned": Label("solver: seeded starts abandoned, still far from feasible"),
    "solver.build_time_s": Label("solver: time to build the problem", "s", digits=3),
    "solver.solve_time_s": Label("solver: time of the best start's solve", "s", digits=3),
    "solver.wall_time_s": Label("solver: wall time, all starts", "s", digits=3),
    "constraint_violation_max": Label("solver: largest constraint violation", "", digits=2),
    **_comparison_labels(),
}
"""Dotted summary (or comparison) key -> how the report shows it, in the report's order."""


def shown_value(key: str, value: object) -> object:
    """``value`` as the report shows it under ``key``'s label (scaled when numeric)."""
    label = LABELS.get(key)
    if label is None or label.factor == 1.0:
        return value
    if isinstance(value, int | float) and not isinstance(value, bool):
        return value * label.factor
    return value


__all__ = ["LABELS", "Label", "shown_value"]
