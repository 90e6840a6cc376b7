"""The design section of a ``sitstand design`` report: the verdict in words, the spring
table, capacity use per joint, the sweep's and the strength sweep's figures and tables.

Everything here reads the JSON-ready ``design.json`` record
(:meth:`sitstand.scenarios.design.DesignStudy.record`), so the page shows exactly what
the folder's files say.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sitstand.report.html import _esc, _image, _table

SWEEP_FIGURE = "design_sweep.png"
FEASIBILITY_FIGURE = "feasibility.png"


def design_figures(folder: Path, record: Mapping[str, Any]) -> list[Path]:
    """Draw the sweep's and the strength sweep's figures into ``folder``."""
    out = []
    sweep = record.get("design", {}).get("sweep")
    if sweep:
        out.append(_sweep_figure(folder / SWEEP_FIGURE, sweep))
    if record.get("feasibility"):
        out.append(_feasibility_figure(folder / FEASIBILITY_FIGURE, record["feasibility"]))
    return out


def _sweep_figure(path: Path, sweep: Sequence[Mapping[str, Any]]) -> Path:
    fig = Figure(figsize=(7.0, 3.6), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    stiffnesses = sorted({round(p["stiffness_N_m"], 6) for p in sweep if not p["co_designed"]})
    for k in stiffnesses:
        pts = sorted((p for p in sweep if not p["co_designed"]
                      and round(p["stiffness_N_m"], 6) == k), key=lambda p: p["ground_x_m"])
        x = [p["ground_x_m"] for p in pts]
        y = [p["knee_relief_pct"] if p["status"] in ("solved", "acceptable") else np.nan
             for p in pts]
        ax.plot(x, y, "o-", label=f"k = {k:.0f} N/m")
    for p in sweep:
        if p["co_designed"]:
            ax.plot([p["ground_x_m"]], [p["knee_relief_pct"]], "k*", markersize=12,
                    label="the design")
    ax.set_xlabel("tip in front of the ankle (m)")
    ax.set_ylabel("knee peak relief (%)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("design sweep: ground point × stiffness (missing: not solved, or not "
                 "physically valid)", fontsize=11)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.15, top=0.88)
    fig.savefig(str(path), dpi=100)
    return path


def _feasibility_figure(path: Path, f: Mapping[str, Any]) -> Path:
    """Strength (x) × setting (y): filled = the rise is possible, colour = the largest
    joint capacity use of the motion found (%), hollow grey = not possible."""
    settings = list(f["settings"])
    strengths = list(f["strengths"])
    fig = Figure(figsize=(7.0, 1.2 + 0.55 * len(settings)), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    use = np.full((len(settings), len(strengths)), np.nan)
    for i, s in enumerate(settings):
        for k, cell in enumerate(f["cells"][s]):
            use[i, k] = max(cell["capacity_use_pct"].values())
    ok = np.array([[c["possible"] for c in f["cells"][s]] for s in settings])
    xs, ys = np.meshgrid(strengths, np.arange(len(settings)))
    scatter = ax.scatter(xs[ok], ys[ok], c=np.minimum(use[ok], 150.0), cmap="viridis",
                         vmin=0.0, vmax=150.0, s=160, marker="s")
    ax.scatter(xs[~ok], ys[~ok], facecolors="none", edgecolors="0.5", s=160, marker="s")
    ax.set_yticks(range(len(settings)), settings)
    ax.set_xlabel(f"{f['joint']} strength factor")
    ax.set_ylim(-0.6, len(settings) - 0.4)
    fig.colorbar(scatter, ax=ax, label="peak capacity use (%)")
    fig.suptitle("can the person stand up? (filled: yes; hollow: not found)", fontsize=11)
    fig.subplots_adjust(left=0.25, right=0.98, bottom=0.28 if len(settings) < 4 else 0.2,
                        top=0.85)
    fig.savefig(str(path), dpi=100)
    return path


def design_section(record: Mapping[str, Any], figures: Sequence[Path]) -> str:
    """The section's HTML."""
    out = ['<section id="design"><h2>Design</h2>',
           f'<p class="verdict"><strong>{_esc(record["verdict"])}</strong></p>']
    goal = record["goal"]
    out.append(_table(["goal", "value"], [
        ["goal", goal["goal"]], ["met", goal["met"]], ["status", goal["status"]],
        ["assistance measure", goal.get("assistance_measure") or "—"],
        ["least peak push, N", goal.get("least_peak_push_N")],
        ["push cap, N", goal.get("push_cap_N")],
        ["unaided rise within strength", record["unaided_within_strength"]],
        ["any joint peak higher with the device",
         record["comparison"]["any_joint_peak_higher_with_device"]],
    ]))
    spring = record.get("design", {}).get("spring")
    if spring:
        body_weight = record.get("body_weight_N")
        share = (spring["peak_force_N"] / body_weight) if body_weight else None
        out.append("<h3>The spring</h3>")
        out.append(_table(["quantity", "value"], [
            ["stiffness, N/m", spring["stiffness_N_m"]],
            ["free length, m", spring["free_length_m"]],
            ["preload at the lock, N", spring["preload_N"]],
            ["stroke, m", spring["stroke_m"]],
            ["lock length (standing), m", spring["locking_length_m"]],
            ["stored energy over the stroke, J", spring["energy_J"]],
            ["peak force, N", spring["peak_force_N"]],
            ["peak force / body weight", share],
        ]))
    out.append("<h3>Capacity use per joint (peak |τ| / strength, %)</h3>")
    use = record.get("capacity_use_pct", {})
    rows = [[name] + [values.get(j) for j in ("ankle", "knee", "hip")]
            for name, values in use.items()]
    out.append(_table(["rise", "ankle", "knee", "hip"], rows))
    f = record.get("feasibility")
    if f:
        out.append("<h3>Can this person stand up?</h3>")
        rows = []
        for k, s in enumerate(f["strengths"]):
            rows.append([f"{s:.3g}"] + [
                ("yes" if f["cells"][name][k]["possible"] else "no")
                + f" ({max(f['cells'][name][k]['capacity_use_pct'].values()):.0f} %)"
                for name in f["settings"]])
        out.append(_table([f"{f['joint']} strength"] + list(f["settings"]), rows))
        out.append("<p>In brackets: the largest joint capacity use of the motion found. "
                   f"Lowest strength that rises unaided: {_esc(f['lowest_strength_unaided'])}; "
                   f"with the device at its best: {_esc(f['lowest_strength_device'])}.</p>")
    out.append('<div class="grid">')
    for path in figures:
        out.append(_image(path, "figure", f"design: {path.stem.replace('_', ' ')}"))
    out.append("</div></section>")
    return "\n".join(out)
