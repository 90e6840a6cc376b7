"""The figures of a results folder, as PNG (matplotlib, drawn off screen with Agg).

Each function takes one or several runs and draws them on shared axes, so the same code
draws one prediction and a comparison (with and without the device on one axis).  A
figure is skipped (None returned) when no run holds its series, e.g. the device's length
for an unaided run.

Time runs as **% of the rise** (:mod:`sitstand.report.phases`): 0 % at seat-off,
100 % at the end of the rise, both marked; the standing tail after it is shaded and
drawn up to :data:`TAIL_PCT` only (the rest is quiet standing, and the figure says until
when).  With one run a second axis on top gives the time in seconds.

Torques are **per kg of body mass, both legs combined** (the model's links carry both
legs), with N·m on a second axis when every run has the same mass, the literature's
range of peak moments as a band (:mod:`sitstand.report.literature`: Yoshioka 2007, per
leg ×2) and the joint-angle splines' knots as ticks along the bottom (the torques have
kinks there: ``docs/report.md``).  Ground reactions are in **body weights**.

File names (``FIGURES``): ``joint_angles.png``, ``joint_torques.png``,
``ground_reactions.png``, ``com_cop.png``, ``device.png``, ``singularity.png``,
``capacity_use.png``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sitstand.report.literature import (
    PEAK_MOMENT_PER_LEG,
    SIGN_WORDS,
    both_legs_band,
)
from sitstand.report.phases import Phases, phases
from sitstand.report.run import (
    JOINTS,
    RunResult,
    body_mass_kg,
    body_weight_N,
    effort_key,
    geometry_value,
    q_key,
    series,
)

DPI = 100
STYLES = ("-", "--", "-.", ":")
COLOURS = {"ankle": "#1b9e77", "knee": "#d95f02", "hip": "#7570b3", "shoulder": "#e7298a",
           "device": "#66a61e"}
TAIL_PCT = 150.0
"""The standing tail is drawn up to this % of the rise (a sit-down's standing head from
100 − this); the rest is trimmed."""


def _figure(rows: int, cols: int = 1, height: float = 2.3) -> tuple[Figure, np.ndarray]:
    total = 1.25 + height * rows
    fig = Figure(figsize=(7.0, total), dpi=DPI)
    FigureCanvasAgg(fig)
    # fixed margins in inches: matplotlib's automatic layouts cost ~0.1 s a figure
    fig.subplots_adjust(left=0.85 / 7.0, right=1 - 0.75 / 7.0, top=1 - 0.75 / total,
                        bottom=0.55 / total, hspace=0.15)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    return fig, axes.ravel()


class _Clock:
    """One run's time axis: % of its rise, and which samples are drawn."""

    def __init__(self, run: RunResult) -> None:
        self.phases: Phases = phases(run)
        t = np.asarray(run.trajectory["time_s"], dtype=float)
        self.x = self.phases.percent(t)
        self.shown = (self.x <= TAIL_PCT) & (self.x >= 100.0 - TAIL_PCT)

    def plot(self, ax: Axes, values: np.ndarray, *args, **kwargs) -> None:
        ax.plot(self.x[self.shown], np.asarray(values, dtype=float)[self.shown], *args, **kwargs)


def _clocks(runs: Sequence[RunResult]) -> list[_Clock]:
    return [_Clock(run) for run in runs]


def _mark_phases(fig: Figure, axes: Sequence[Axes], runs: Sequence[RunResult],
                 clocks: Sequence[_Clock]) -> None:
    """Seat-off and end-of-rise lines, the standing tail shaded, the time axes labelled."""
    lo = min(float(c.x[c.shown].min()) for c in clocks)
    hi = max(float(c.x[c.shown].max()) for c in clocks)
    first = clocks[0].phases
    for ax in axes:
        ax.set_xlim(lo, hi)
        ax.axvline(0.0, color="0.3", lw=0.9, ls="--")
        ax.axvline(100.0, color="0.3", lw=0.9, ls="--")
        if hi > 100.0:
            ax.axvspan(100.0, hi, color="0.85", alpha=0.5, lw=0)
        if lo < 0.0:
            ax.axvspan(lo, 0.0, color="0.85", alpha=0.5, lw=0)
    top = axes[0]
    same = len({c.phases.rising for c in clocks}) == 1  # a cycle has a rise and a sit-down
    start_label = first.start_label if same else "start"
    end_label = first.end_label if same else "end"
    for x, text, side in ((0.0, f" {start_label}", "left"), (100.0, f"{end_label} ", "right")):
        top.text(x, 0.98, text, transform=top.get_xaxis_transform(), ha=side, va="top",
                 fontsize=8, color="0.3")
    for a, b in ((100.0, hi), (lo, 0.0)):
        if b > a:
            top.text((a + b) / 2, 0.98, "standing", transform=top.get_xaxis_transform(),
                     ha="center", va="top", fontsize=8, color="0.4")
    movement = first.movement if same else "movement"
    if len(runs) == 1:
        axes[-1].set_xlabel(f"% of the {movement} (0 % {first.start_label}, 100 % "
                            f"{first.end_label} at t = {first.end_s:.2f} s)")
        functions: Any = (first.seconds, first.percent)
        sec = top.secondary_xaxis("top", functions=functions)
        sec.set_xlabel("time (s)", fontsize=8, labelpad=10)
        sec.tick_params(labelsize=7)
    else:  # no seconds axis on top: take back its margin
        fig.subplots_adjust(top=1 - 0.45 / fig.get_figheight())
        ends = ", ".join(f"{r.name} {c.phases.end_s:.2f} s" for r, c in zip(runs, clocks))
        axes[-1].set_xlabel(f"% of each run's {movement} (0 % {start_label}; 100 % "
                            f"{end_label}: {ends})", fontsize=9)
    trimmed = [c.phases.last_s for c in clocks if not c.shown[-1]]
    if trimmed:
        fig.text(0.99, 0.005, f"quiet standing after {TAIL_PCT:.0f} % not drawn (runs end at "
                 f"t = {max(trimmed):.2f} s)", ha="right", va="bottom", fontsize=7, color="0.4")
    early = [c.phases.first_s for c in clocks if not c.shown[0]]
    if early:
        fig.text(0.01, 0.005, f"quiet standing before {100 - TAIL_PCT:.0f} % not drawn (runs "
                 f"start at t = {min(early):.2f} s)", ha="left", va="bottom", fontsize=7,
                 color="0.4")


def _save(fig: Figure, path: Path, title: str, runs: Sequence[RunResult],
          clocks: Sequence[_Clock]) -> Path:
    fig.suptitle(title, fontsize=11)
    axes = [ax for ax in fig.axes if ax.get_label() != "<secondary>"]
    for ax in axes:
        ax.grid(True, alpha=0.3)
    _mark_phases(fig, axes, runs, clocks)
    fig.savefig(str(path), dpi=DPI)
    return path


def _label(run: RunResult, what: str, several: bool) -> str:
    return f"{what} ({run.name})" if several else what


def _common(values: Sequence[float | None]) -> float | None:
    """The one value all runs share, else None (a second axis needs one scale)."""
    known = {v for v in values}
    return known.pop() if len(known) == 1 and None not in known else None


def _second_y_axis(ax: Axes, scale: float, label: str) -> None:
    """A right-hand axis showing the left one's values times ``scale``."""
    def forward(v: Any) -> Any:
        return np.asarray(v, dtype=float) * scale

    def inverse(v: Any) -> Any:
        return np.asarray(v, dtype=float) / scale

    sec = ax.secondary_yaxis("right", functions=(forward, inverse))
    sec.set_ylabel(label, fontsize=8)
    sec.tick_params(labelsize=7)


def joint_angles(path: Path, runs: Sequence[RunResult]) -> Path:
    """Human joint angles (deg), and the shoulder's where there is one; one axis."""
    fig, (ax,) = _figure(1, height=3.2)
    several = len(runs) > 1
    clocks = _clocks(runs)
    for r, (run, clock) in enumerate(zip(runs, clocks)):
        for joint in JOINTS[:4]:
            q = series(run.trajectory, q_key(joint))
            if q is not None:
                clock.plot(ax, np.degrees(q), STYLES[r % 4], color=COLOURS[joint],
                           label=_label(run, joint, several))
    ax.set_ylabel("angle (deg)")
    ax.legend(fontsize=8, ncol=2)
    return _save(fig, path, "Joint angles (θ1 shank from the floor; θ2 knee flexion; θ3 hip, "
                 "− = trunk forward)", runs, clocks)


def joint_torques(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Actuator torques per kg of body mass, both legs combined, one axis per joint, with
    the literature's band and the spline knots (see the module docstring)."""
    joints = [j for j in JOINTS[:4] if any(effort_key(j) in r.trajectory for r in runs)]
    if not joints:
        return None
    fig, axes = _figure(len(joints))
    clocks = _clocks(runs)
    masses = [body_mass_kg(r) for r in runs]
    per_kg = all(m is not None for m in masses)
    mass = _common(masses)
    for ax, joint in zip(axes, joints):
        if per_kg and joint in PEAK_MOMENT_PER_LEG:
            band = both_legs_band(joint)
            ax.axhspan(band.low, band.high, color=COLOURS[joint], alpha=0.12, lw=0,
                       label=band.label)
        for r, (run, clock) in enumerate(zip(runs, clocks)):
            tau = series(run.trajectory, effort_key(joint))
            if tau is None:
                continue
            m = masses[r]
            scale = 1.0 / m if m is not None else 1.0
            clock.plot(ax, tau * scale, STYLES[r % 4], color=COLOURS[joint], label=run.name)
            knots = clock.phases.percent(np.asarray(run.knot_times_s, dtype=float))
            knots = knots[(knots >= clock.x[clock.shown].min())
                          & (knots <= clock.x[clock.shown].max())]
            if knots.size:
                ax.plot(knots, np.full(knots.size, 0.04), "|", color="0.35", ms=7,
                        transform=ax.get_xaxis_transform(),
                        label="spline knots" if r == 0 else None)
        ax.axhline(0.0, color="k", lw=0.6)
        unit = "N·m/kg" if per_kg else "N·m"
        sign = SIGN_WORDS.get(joint)
        ax.set_ylabel(f"{joint} ({unit})" + (f"\n{sign}" if sign else ""))
        if per_kg and mass is not None:
            _second_y_axis(ax, mass, "N·m")
        ax.legend(fontsize=7)
    what = "per kg of body mass, " if per_kg else ""
    return _save(fig, path, f"Joint torques, {what}both legs combined"
                 + (", with and without the device" if len(runs) > 1 else ""), runs, clocks)


def ground_reactions(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Feet and device-tip ground reactions, vertical and horizontal, in body weights (N
    without a body mass)."""
    if not any("feet_grf_y_N" in r.trajectory for r in runs):
        return None
    fig, axes = _figure(2)
    clocks = _clocks(runs)
    weights = [body_weight_N(r) for r in runs]
    in_bw = all(w is not None for w in weights)
    for r, (run, clock) in enumerate(zip(runs, clocks)):
        s = STYLES[r % 4]
        w = weights[r]
        scale = 1.0 / w if w is not None and in_bw else 1.0
        for ax, axis in zip(axes, ("y", "x")):
            feet = series(run.trajectory, f"feet_grf_{axis}_N")
            tip = series(run.trajectory, f"tip_grf_{axis}_N")
            if feet is not None:
                clock.plot(ax, feet * scale, s, color="#1f4e79", label=f"feet ({run.name})")
            if tip is not None:
                clock.plot(ax, tip * scale, s, color="#c55a11", label=f"device tip ({run.name})")
                if feet is not None:
                    clock.plot(ax, (feet + tip) * scale, s, color="0.4", lw=1,
                               label=f"feet + tip ({run.name})")
    unit = "body weights" if in_bw else "N"
    axes[0].set_ylabel(f"vertical ({unit})")
    axes[1].set_ylabel(f"horizontal ({unit})")
    weight = _common(weights)
    for ax in axes:
        if in_bw and weight is not None:
            _second_y_axis(ax, weight, "N")
        ax.legend(fontsize=8)
    if in_bw:
        axes[0].axhline(1.0, color="0.4", lw=0.8, ls=":")
    return _save(fig, path, "Ground reactions" + (" (1 = body weight)" if in_bw else ""),
                 runs, clocks)


def com_cop(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Centre of mass (x and y) and centre of pressure (x), m from the ankle."""
    if not any("com_x_m" in r.trajectory or "cop_x_m" in r.trajectory for r in runs):
        return None
    fig, axes = _figure(2)
    clocks = _clocks(runs)
    for r, (run, clock) in enumerate(zip(runs, clocks)):
        s = STYLES[r % 4]
        for key, colour, label in (("com_x_m", "#7570b3", "CoM x"),
                                   ("cop_x_m", "#d95f02", "CoP x")):
            v = series(run.trajectory, key)
            if v is not None:
                clock.plot(axes[0], v, s, color=colour, label=f"{label} ({run.name})")
        v = series(run.trajectory, "com_y_m")
        if v is not None:
            clock.plot(axes[1], v, s, color="#7570b3", label=f"CoM y ({run.name})")
    heel, toe = (float(geometry_value(runs[0], k)) for k in ("foot_heel_m", "foot_toe_m"))
    axes[0].axhspan(-heel, toe, color="0.85", alpha=0.5, label="foot (heel to toe)")
    axes[0].set_ylabel("horizontal (m)")
    axes[1].set_ylabel("height (m)")
    for ax in axes:
        ax.legend(fontsize=8)
    return _save(fig, path, "Centre of mass and centre of pressure (from the ankle)", runs,
                 clocks)


def device(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """The device's length (m), force (N) and the friction its tip needs."""
    keys = ("device_length_m", "device_force_N", "required_friction")
    if not any(k in r.trajectory for r in runs for k in keys):
        return None
    fig, axes = _figure(3)
    clocks = _clocks(runs)
    labels = ("length (m)", "force (N)", "|Fx|/Fy at tip")
    for r, (run, clock) in enumerate(zip(runs, clocks)):
        for ax, key in zip(axes, keys):
            v = series(run.trajectory, key)
            if key == "device_length_m" and v is None:
                v = series(run.trajectory, "device_q_m")
            if v is not None:
                clock.plot(ax, v, STYLES[r % 4], color="#c55a11", label=run.name)
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        if ax.lines:
            ax.legend(fontsize=8)
    return _save(fig, path, "The device", runs, clocks)


def singularity(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """The closed loop's singularity measure along the path (far from 0 = well posed)."""
    if not any("singularity_measure" in r.trajectory for r in runs):
        return None
    fig, (ax,) = _figure(1, height=2.8)
    clocks = _clocks(runs)
    for r, (run, clock) in enumerate(zip(runs, clocks)):
        v = series(run.trajectory, "singularity_measure")
        if v is not None:
            clock.plot(ax, v, STYLES[r % 4], color="#e7298a", label=run.name)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("singularity measure")
    ax.legend(fontsize=8)
    return _save(fig, path, "Singularity measure along the path", runs, clocks)


def capacity_use(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """|τ| / strength per joint over the rise (%, both legs; 100 % = the person's limit)."""
    joints = [j for j in JOINTS[:3] if any(f"{j}_capacity_use" in r.trajectory for r in runs)]
    if not joints:
        return None
    fig, axes = _figure(len(joints))
    clocks = _clocks(runs)
    for ax, joint in zip(axes, joints):
        for r, (run, clock) in enumerate(zip(runs, clocks)):
            use = series(run.trajectory, f"{joint}_capacity_use")
            if use is not None:
                clock.plot(ax, 100.0 * np.asarray(use, dtype=float), STYLES[r % 4],
                           color=COLOURS[joint], label=run.name)
        ax.axhline(100.0, color="0.4", linewidth=0.8)
        ax.set_ylabel(f"{joint} (%)")
        ax.legend(fontsize=8)
    return _save(fig, path, "Capacity use: |torque| / strength (both legs)", runs, clocks)


FIGURES: dict[str, Callable[[Path, Sequence[RunResult]], Path | None]] = {
    "joint_angles.png": joint_angles,
    "joint_torques.png": joint_torques,
    "ground_reactions.png": ground_reactions,
    "com_cop.png": com_cop,
    "device.png": device,
    "singularity.png": singularity,
    "capacity_use.png": capacity_use,
}
"""File name -> drawing function, in the report's order."""

CAPTIONS = {
    "joint_angles.png": "Joint angles",
    "joint_torques.png": ("Joint torques per kg of body mass, both legs combined (+ = ankle "
                          "plantarflexion, knee flexion, hip extension); shaded: Yoshioka "
                          "2007's range of peak moments, per leg ×2; ticks: the spline knots, "
                          "where the torques have kinks"),
    "ground_reactions.png": "Ground reactions of the feet and the device's tip, in body weights",
    "com_cop.png": "Centre of mass and centre of pressure",
    "device.png": "The device's length, force and the friction its tip needs",
    "singularity.png": "Singularity measure of the closed loop",
    "capacity_use.png": "Capacity use per joint: |torque| / strength (100 %: the limit)",
}


def write_figures(folder: Path, runs: Sequence[RunResult]) -> list[Path]:
    """Draw every figure that has data into ``folder``; returns the files written."""
    written = []
    for name, draw in FIGURES.items():
        path = draw(folder / name, runs)
        if path is not None:
            written.append(path)
    return written


__all__ = ["CAPTIONS", "FIGURES", "write_figures"]
