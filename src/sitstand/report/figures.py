"""The figures of a results folder, as PNG (matplotlib, drawn off screen with Agg).

Each function takes one or several runs and draws them on shared axes, so the same code
draws one prediction and a comparison (with and without the device on one axis).  A
figure is skipped (None returned) when no run holds its series, e.g. the device's length
for an unaided run.

File names (``FIGURES``): ``joint_angles.png``, ``joint_torques.png``,
``ground_reactions.png``, ``com_cop.png``, ``device.png``, ``singularity.png``,
``capacity_use.png``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sitstand.report.run import (
    JOINTS,
    RunResult,
    effort_key,
    geometry_value,
    q_key,
    series,
)

DPI = 100
STYLES = ("-", "--", "-.", ":")
COLOURS = {"ankle": "#1b9e77", "knee": "#d95f02", "hip": "#7570b3", "shoulder": "#e7298a",
           "device": "#66a61e"}


def _figure(rows: int, cols: int = 1, height: float = 2.3) -> tuple[Figure, np.ndarray]:
    total = 0.95 + height * rows
    fig = Figure(figsize=(7.0, total), dpi=DPI)
    FigureCanvasAgg(fig)
    # fixed margins in inches: matplotlib's automatic layouts cost ~0.1 s a figure
    fig.subplots_adjust(left=0.85 / 7.0, right=1 - 0.15 / 7.0, top=1 - 0.4 / total,
                        bottom=0.55 / total, hspace=0.15)
    axes = fig.subplots(rows, cols, squeeze=False, sharex=True)
    return fig, axes.ravel()


def _time(run: RunResult) -> np.ndarray:
    return np.asarray(run.trajectory["time_s"], dtype=float)


def _save(fig: Figure, path: Path, title: str) -> Path:
    fig.suptitle(title, fontsize=11)
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
    fig.axes[-1].set_xlabel("time (s)")
    fig.savefig(str(path), dpi=DPI)
    return path


def _label(run: RunResult, what: str, several: bool) -> str:
    return f"{what} ({run.name})" if several else what


def joint_angles(path: Path, runs: Sequence[RunResult]) -> Path:
    """Human joint angles (deg), and the shoulder's where there is one; one axis."""
    fig, (ax,) = _figure(1, height=3.2)
    several = len(runs) > 1
    for r, run in enumerate(runs):
        for joint in JOINTS[:4]:
            q = series(run.trajectory, q_key(joint))
            if q is not None:
                ax.plot(_time(run), np.degrees(q), STYLES[r % 4], color=COLOURS[joint],
                        label=_label(run, joint, several))
    ax.set_ylabel("angle (deg)")
    ax.legend(fontsize=8, ncol=2)
    return _save(fig, path, "Joint angles (θ1 shank from the floor; θ2, θ3 relative)")


def joint_torques(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Actuator torques (N·m), one axis per joint with every run on it."""
    joints = [j for j in JOINTS[:4] if any(effort_key(j) in r.trajectory for r in runs)]
    if not joints:
        return None
    fig, axes = _figure(len(joints))
    for ax, joint in zip(axes, joints):
        for r, run in enumerate(runs):
            tau = series(run.trajectory, effort_key(joint))
            if tau is not None:
                ax.plot(_time(run), tau, STYLES[r % 4], color=COLOURS[joint], label=run.name)
        ax.set_ylabel(f"{joint} (N·m)")
        ax.legend(fontsize=8)
    return _save(fig, path, "Joint torques" + (" with and without the device"
                                               if len(runs) > 1 else ""))


def ground_reactions(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Feet and device-tip ground reactions, horizontal and vertical (N)."""
    if not any("feet_grf_y_N" in r.trajectory for r in runs):
        return None
    fig, axes = _figure(2)
    for r, run in enumerate(runs):
        t, s = _time(run), STYLES[r % 4]
        for ax, axis in zip(axes, ("y", "x")):
            feet = series(run.trajectory, f"feet_grf_{axis}_N")
            tip = series(run.trajectory, f"tip_grf_{axis}_N")
            if feet is not None:
                ax.plot(t, feet, s, color="#1f4e79", label=f"feet ({run.name})")
            if tip is not None:
                ax.plot(t, tip, s, color="#c55a11", label=f"device tip ({run.name})")
                if feet is not None:
                    ax.plot(t, feet + tip, s, color="0.4", lw=1,
                            label=f"feet + tip ({run.name})")
    axes[0].set_ylabel("vertical (N)")
    axes[1].set_ylabel("horizontal (N)")
    for ax in axes:
        ax.legend(fontsize=8)
    return _save(fig, path, "Ground reactions")


def com_cop(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """Centre of mass (x and y) and centre of pressure (x), m from the ankle."""
    if not any("com_x_m" in r.trajectory or "cop_x_m" in r.trajectory for r in runs):
        return None
    fig, axes = _figure(2)
    for r, run in enumerate(runs):
        t, s = _time(run), STYLES[r % 4]
        for key, colour, label in (("com_x_m", "#7570b3", "CoM x"),
                                   ("cop_x_m", "#d95f02", "CoP x")):
            v = series(run.trajectory, key)
            if v is not None:
                axes[0].plot(t, v, s, color=colour, label=f"{label} ({run.name})")
        v = series(run.trajectory, "com_y_m")
        if v is not None:
            axes[1].plot(t, v, s, color="#7570b3", label=f"CoM y ({run.name})")
    heel, toe = (float(geometry_value(runs[0], k)) for k in ("foot_heel_m", "foot_toe_m"))
    axes[0].axhspan(-heel, toe, color="0.85", alpha=0.5, label="foot (heel to toe)")
    axes[0].set_ylabel("horizontal (m)")
    axes[1].set_ylabel("height (m)")
    for ax in axes:
        ax.legend(fontsize=8)
    return _save(fig, path, "Centre of mass and centre of pressure (from the ankle)")


def device(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """The device's length (m), force (N) and the friction its tip needs."""
    keys = ("device_length_m", "device_force_N", "required_friction")
    if not any(k in r.trajectory for r in runs for k in keys):
        return None
    fig, axes = _figure(3)
    labels = ("length (m)", "force (N)", "|Fx|/Fy at tip")
    for r, run in enumerate(runs):
        for ax, key in zip(axes, keys):
            v = series(run.trajectory, key)
            if key == "device_length_m" and v is None:
                v = series(run.trajectory, "device_q_m")
            if v is not None:
                ax.plot(_time(run), v, STYLES[r % 4], color="#c55a11", label=run.name)
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        if ax.lines:
            ax.legend(fontsize=8)
    return _save(fig, path, "The device")


def singularity(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """The closed loop's singularity measure along the path (far from 0 = well posed)."""
    if not any("singularity_measure" in r.trajectory for r in runs):
        return None
    fig, (ax,) = _figure(1, height=2.8)
    for r, run in enumerate(runs):
        v = series(run.trajectory, "singularity_measure")
        if v is not None:
            ax.plot(_time(run), v, STYLES[r % 4], color="#e7298a", label=run.name)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("singularity measure")
    ax.legend(fontsize=8)
    return _save(fig, path, "Singularity measure along the path")


def capacity_use(path: Path, runs: Sequence[RunResult]) -> Path | None:
    """|τ| / strength per joint over the rise (%, both legs; 100 % = the person's limit)."""
    joints = [j for j in JOINTS[:3] if any(f"{j}_capacity_use" in r.trajectory for r in runs)]
    if not joints:
        return None
    fig, axes = _figure(len(joints))
    for ax, joint in zip(axes, joints):
        for r, run in enumerate(runs):
            use = series(run.trajectory, f"{joint}_capacity_use")
            if use is not None:
                ax.plot(_time(run), 100.0 * np.asarray(use, dtype=float), STYLES[r % 4],
                        color=COLOURS[joint], label=run.name)
        ax.axhline(100.0, color="0.4", linewidth=0.8)
        ax.set_ylabel(f"{joint} (%)")
        ax.legend(fontsize=8)
    return _save(fig, path, "Capacity use: |torque| / strength (both legs)")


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
    "joint_torques.png": "Joint torques",
    "ground_reactions.png": "Ground reactions of the feet and the device's tip",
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
