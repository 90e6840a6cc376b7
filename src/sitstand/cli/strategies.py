"""``sitstand strategies``: every support strategy beside the unaided rise (issue 17).

Writes a results folder (atomic, refused if it exists unless ``--overwrite``, which
replaces only a folder sitstand wrote; see :mod:`sitstand.io.results_folder`):

* ``strategies.json``: a list, one entry per strategy, with exactly the keys of
  :data:`sitstand.scenarios.strategies.TABLE_KEYS`;
* ``details.json``: each rise's peaks, effort, capacity use, the load elsewhere and the
  strategy's design;
* ``strategies.png`` (peak torques of every rise, effort reductions), ``torques.png`` (the
  person's knee, hip and ankle torques over the rise, every strategy);
* ``report.html``: the table and the figures.

Exit status as ``compare``: 0 every rise solved and physically valid, 1 otherwise (the
folder is written either way), 2 bad input.
"""

from __future__ import annotations

import html
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from sitstand.cli import cli
from sitstand.cli.output import claim_out
from sitstand.cli.predict import Common, Reporter, subject_options_without_frames, verdict_line
from sitstand.io.inputs import MAX_DURATION_S, within

if TYPE_CHECKING:
    from sitstand.scenarios.strategies import StrategyRun

JOINTS = ("knee", "hip", "ankle")
STRATEGY_NAMES = ("armrests", "grab-bar", "knee-assist", "helper", "device")
"""``sitstand.scenarios.strategies.STRATEGIES``' names (kept equal by a test; that module
imports the solver, which a bad option must not wait for)."""


@cli.command()
@click.option("--duration", type=float, default=None,
              help="Duration of the rise, s (default: the unaided preset's, 2 s).")
@click.option("--strategy", "chosen", multiple=True, type=click.Choice(STRATEGY_NAMES),
              help="A strategy to compare (repeatable; default: all five).")
@subject_options_without_frames
def strategies(duration: float | None, chosen: tuple[str, ...], **options: Any) -> None:
    """Predict the same rise with every support strategy and compare them.

    Strategies: armrests (hands push on the armrests), grab-bar (hands on a bar in
    front), knee-assist (a knee exoskeleton spring), helper (a lift at a gait belt) and
    device (the study's spring device), each for the same person and task as the unaided
    rise.

    \b
    Example:
      sitstand strategies --mass 82 --height 1.80 --strength knee=0.6 --out out/strategies
    """
    o = Common(**options)
    if duration is not None:
        within(duration, 0.1, MAX_DURATION_S, "--duration", "s")
    from sitstand.scenarios.scenario import load_preset

    subject = o.subject_of(load_preset("unaided")).subject
    from sitstand.io.results_folder import writing
    from sitstand.report.run import json_ready
    from sitstand.scenarios.strategies import (
        details,
        solve_strategies,
        strategy_table,
        task_scenarios,
    )

    # every scenario checked (the duration against each preset) before the folder is claimed
    names = chosen or None
    task_scenarios(subject, duration, o.starts, names)
    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    unaided, runs = solve_strategies(subject, duration, o.starts, reporter.step, names,
                                     meanwhile=_load_plotting)
    table = strategy_table(unaided, runs)
    info = details(unaided, runs)
    with writing(out, o.overwrite, command="strategies") as folder:
        (folder / "strategies.json").write_text(
            json.dumps(json_ready(table), indent=2, allow_nan=False) + "\n", encoding="utf-8")
        (folder / "details.json").write_text(
            json.dumps(json_ready(info), indent=2, allow_nan=False) + "\n", encoding="utf-8")
        _figures(folder, unaided, runs, table)
        (folder / "report.html").write_text(_report(table, info), encoding="utf-8")
    predictions = [unaided.prediction, *(r.prediction for r in runs)]
    if o.as_json:
        click.echo(json.dumps(json_ready(table), indent=2))
    elif not o.quiet:
        click.echo(f"{'strategy':<12} {'knee':>7} {'hip':>7} {'ankle':>7} {'effort':>7} "
                   f"{'load/BW':>8}  valid")
        for e in table:
            click.echo(f"{e['strategy']:<12} {e['knee_peak_reduction_pct']:>+6.1f}% "
                       f"{e['hip_peak_reduction_pct']:>+6.1f}% "
                       f"{e['ankle_peak_reduction_pct']:>+6.1f}% "
                       f"{e['effort_reduction_pct']:>+6.1f}% "
                       f"{e['arm_load_body_weight_share']:>8.2f}  {e['valid']}")
        click.echo("(reductions: positive = lower than the unaided rise)")
        click.echo(f"report: {out / 'report.html'}")
    line = verdict_line(predictions)
    if line is not None:
        click.echo(f"error: {line}", err=True)
        sys.exit(1)


def _load_plotting() -> None:
    """matplotlib with its file backend (0.4 s to import: done while the solves run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot  # noqa: F401


def _figures(folder: Path, unaided: StrategyRun, runs: list[StrategyRun],
             table: list[dict[str, Any]]) -> None:
    """``strategies.png`` and ``torques.png``, side by side in two processes."""
    from functools import partial

    from sitstand.report.parallel import run_jobs

    _load_plotting()
    run_jobs([partial(_peaks_figure, folder, unaided, runs, table),
              partial(_torques_figure, folder, unaided, runs)])


def _peaks_figure(folder: Path, unaided: StrategyRun, runs: list[StrategyRun],
                  table: list[dict[str, Any]]) -> None:
    import matplotlib.pyplot as plt
    import numpy as np

    # Peaks in N·m (a percentage of the unaided ankle's small peak would dwarf the rest),
    # the effort as a change.
    rises = [unaided, *runs]
    names = [r.name for r in rises]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.0, 4.0),
                                      gridspec_kw={"width_ratios": [2, 1]})
    x = np.arange(len(names))
    width = 0.8 / len(JOINTS)
    for k, joint in enumerate(JOINTS):
        peaks = [r.prediction.summary["peak_abs_torque_Nm"][joint] for r in rises]
        left.bar(x + (k - 1) * width, peaks, width, label=joint)
    left.set_xticks(x, names, fontsize=8)
    left.set_ylabel("peak |torque| of the person, N·m (both legs)")
    left.set_title("Peak joint torques")
    left.legend(fontsize=8)
    right.bar(np.arange(len(table)), [e["effort_reduction_pct"] for e in table],
              color="tab:red")
    right.axhline(0.0, color="black", linewidth=0.8)
    right.set_xticks(np.arange(len(table)), [e["strategy"] for e in table], fontsize=8,
                     rotation=30)
    right.set_ylabel("effort reduction against unaided, %")
    right.set_title("Effort spared (arms' work counted)")
    fig.tight_layout()
    fig.savefig(folder / "strategies.png", dpi=110)
    plt.close(fig)


def _torques_figure(folder: Path, unaided: StrategyRun, runs: list[StrategyRun]) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.6), sharex=True)
    for ax, joint in zip(axes, JOINTS, strict=True):
        for run in [unaided, *runs]:
            traj = run.prediction.trajectory
            style = {"color": "black", "linewidth": 2.0} if run is unaided else {}
            ax.plot(traj["time_s"], traj[f"{joint}_tau_Nm"], label=run.name, **style)
        ax.set_title(f"{joint}: the person's torque")
        ax.set_xlabel("time, s")
        ax.set_ylabel("N·m")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "torques.png", dpi=110)
    plt.close(fig)


def _report(table: list[dict[str, Any]], info: dict[str, Any]) -> str:
    """A small self-contained page: the subject, the table, the figures, the loads."""
    esc = html.escape
    subject = info["subject"]
    rows = []
    for e, d in zip(table, info["strategies"], strict=True):
        load = d["load_elsewhere"]
        extra = ""
        if "peak_force_N" in load:
            extra = f"{load['peak_force_N']:.0f} N ({100 * load['body_weight_share']:.0f} % BW)"
        elif "peak_torque_Nm" in load:
            extra = f"{load['peak_torque_Nm']:.0f} N·m at the knees"
        design = ", ".join(f"{esc(k)} = {v:.3g}" for k, v in load["design"].items())
        rows.append(
            "<tr>" + "".join(f"<td>{c}</td>" for c in (
                esc(e["strategy"]), esc(e["status"]),
                *(f"{e[f'{j}_peak_reduction_pct']:+.1f}" for j in JOINTS),
                f"{e['effort_reduction_pct']:+.1f}", esc(load["kind"]) + "<br>" + extra,
                "yes" if e["valid"] else "<b>no</b>", design or "–")) + "</tr>")
    u = info["unaided"]
    peaks = ", ".join(f"{j} {u['peak_abs_torque_Nm'][j]:.0f} N·m" for j in JOINTS)
    head = ("<tr><th>strategy</th><th>status</th><th>knee peak −%</th><th>hip peak −%</th>"
            "<th>ankle peak −%</th><th>effort −%</th><th>load elsewhere (peak)</th>"
            "<th>valid</th><th>design</th></tr>")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>sitstand: support strategies</title>
<style>body{{font-family:sans-serif;max-width:70em;margin:2em auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #bbb;padding:.3em .6em;
font-size:90%}}</style></head><body>
<h1>Support strategies for one person</h1>
<p>Subject: {subject['mass_kg']:g} kg, {subject['height_m']:g} m, {esc(subject['sex'])},
strength factors {esc(json.dumps(subject['strength']))}; rise of {info['duration_s']:g} s
(the unaided preset's task). Unaided: {esc(u['status'])}, peaks {peaks}.</p>
<p>Reductions are in per cent of the unaided rise of the same task (positive: the strategy
lowers the person's torque or effort; negative: it raises it). "Valid" means both the
strategy's rise and the unaided one pass every physical check on the dense grid.</p>
<table>{head}{''.join(rows)}</table>
<h2>Side by side</h2><img src="strategies.png" alt="reductions per strategy">
<h2>The person's joint torques</h2><img src="torques.png" alt="torques over the rise"
style="max-width:100%">
<p>Details (every number above and more): <code>details.json</code>. Modelling choices and
the literature check: <code>docs/strategies.md</code> in the sitstand sources.</p>
</body></html>
"""
