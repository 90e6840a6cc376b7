"""The results folder of a run (``predict``, ``design``) or of several (``compare``), atomically.

Layout, one run (``runs`` a :class:`RunResult` or a dict holding one)::

    out_dir/
      report.html          the page to open (self-contained)
      trajectory.csv       every series, units in the column names
      summary.json         the run's summary (its keys: docs/report.md)
      comparison.json      when ``comparison`` is given
      model.osim  motion.mot  grf.mot  external_loads.xml     (see .opensim_export)
      joint_angles.png  joint_torques.png  ground_reactions.png  com_cop.png
      device.png  singularity.png                             (those with data)
      animation.gif  snapshots.png
      solver.log           when ``solver_log`` is given

Several runs (``compare``): each run's files in a subfolder named after the run
(``out_dir/unaided/trajectory.csv``, ``out_dir/aided-spring/model.osim`` …); at the top
``report.html``, ``comparison.json``, ``solver.log``, the figures with every run on the
same axes (joint torques with and without the device on one axis per joint), and
``summary.json`` = ``{"runs": {name: that run's summary, …}}`` (each subfolder also has
its own ``summary.json``).

Every results folder also holds ``.sitstand``, the marker listing every file sitstand
wrote in it (see :mod:`sitstand.io.results_folder`, which owns the writing).

Atomic: everything is written into a temporary sibling folder
(``.<name>.partial-<pid>@<host>-XXXX`` next to ``out_dir``), which is renamed to
``out_dir`` only at the end; a process killed midway leaves no folder under the final
name (only that hidden partial one, which the next write of the same folder deletes).
With ``overwrite`` an existing folder that sitstand wrote (its marker lists every file in
it) is swapped out by renames and then deleted; any other is refused. The folder is
locked while it is written (``.<name>.lock`` beside it), so a concurrent run is refused.
:func:`check_output_folder` refuses, before any work, an existing folder (unless
``overwrite``), a folder holding files sitstand did not write, ``""``, the working
directory and its parents, the home directory, and a parent that cannot be written; the
command line claims the folder (check and lock, ``results_folder.claim``) before solving.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from sitstand.errors import InputError
from sitstand.io.results_folder import check_output_folder, writing
from sitstand.report.animation import write_animation, write_snapshots
from sitstand.report.figures import write_figures
from sitstand.report.html import RunPage, report_html
from sitstand.report.opensim_export import write_opensim_files
from sitstand.report.parallel import Job, run_jobs
from sitstand.report.run import RunResult, validate_run
from sitstand.report.tables import write_json, write_trajectory_csv

Progress = Callable[[str], None]
"""Called with a short description of the step about to start (e.g. for a spinner)."""

REPORT = "report.html"
ANIMATION = "animation.gif"
SNAPSHOTS = "snapshots.png"


def _as_runs(runs: Mapping[str, RunResult] | RunResult) -> list[RunResult]:
    if isinstance(runs, RunResult):
        items = [runs]
    elif isinstance(runs, Mapping):
        items = []
        for key, run in runs.items():
            if not isinstance(run, RunResult):
                raise InputError(f"runs.{key}: expected a RunResult, got {type(run).__name__}")
            if run.name != key:
                raise InputError(f"runs.{key}: the run is named {run.name!r}")
            items.append(run)
    else:
        raise InputError(f"runs: expected a RunResult or a dict of them, got {type(runs).__name__}")
    if not items:
        raise InputError("runs: no run given")
    for run in items:
        validate_run(run)
    return items


def _write_run(folder: Path, run: RunResult, step: Progress) -> None:
    """The run's tables and OpenSim files (fast; its pictures are jobs, see below)."""
    folder.mkdir(exist_ok=True)
    step(f"{run.name}: trajectory.csv, summary.json")
    write_trajectory_csv(folder / "trajectory.csv", run.trajectory)
    write_json(folder / "summary.json", run.summary)
    step(f"{run.name}: OpenSim files")
    write_opensim_files(folder, run)


def _picture_jobs(folder: Path, run: RunResult, frames: int, snapshots: int) -> list[Job]:
    """The run's figures (returning their paths), animation and snapshots, as jobs."""
    return [
        lambda: write_figures(folder, [run]),
        lambda: write_animation(folder / ANIMATION, run, n_frames=frames),
        lambda: write_snapshots(folder / SNAPSHOTS, run, n_snapshots=snapshots),
    ]


def write_results(
    out_dir: str | Path,
    runs: Mapping[str, RunResult] | RunResult,
    overwrite: bool = False,
    comparison: Mapping[str, Any] | None = None,
    solver_log: str = "",
    *,
    frames: int = 40,
    snapshots: int = 6,
    progress: Progress | None = None,
    summary: Mapping[str, Any] | None = None,
    extra_files: Mapping[str, str] | None = None,
    design: Mapping[str, Any] | None = None,
) -> Path:
    """Write the results folder (layout in the module docstring); returns ``out_dir``.

    Args:
        out_dir: the folder to create (its parents are created as needed).
        runs: one run, or name -> run (the names must equal the runs' names).
        overwrite: replace an existing ``out_dir``.
        comparison: written as ``comparison.json`` and shown in the report.
        solver_log: the solver's output, shown in the report and kept as ``solver.log``.
        frames: the animation's frame count (≥ 2), first to last sample.
        snapshots: poses in ``snapshots.png`` (≥ 2).
        progress: called with each step's description before it starts.
        summary: with several runs, the top-level ``summary.json`` (default
            ``{"runs": {name: summary}}``); ``"runs"`` is added to it.
        extra_files: file name -> text, written at the top level before the folder
            appears (e.g. ``design.json``), so they share its atomicity.
        design: a ``design`` record (``design.json``): its figures are drawn into the
            folder and its section opens the report (:mod:`sitstand.report.design`).

    Raises:
        InputError: a bad output folder (see :func:`check_output_folder`), one another
            run is writing, a run the report cannot use, or bad counts; all before
            anything is written.
        OSError: writing failed (disk full, read-only...); ``filename`` is ``out_dir``
            and nothing is left behind.
        KeyboardInterrupt: a SIGINT arrived; nothing is left behind.
    """
    final = check_output_folder(out_dir, overwrite)
    items = _as_runs(runs)
    for label, count in (("frames", frames), ("snapshots", snapshots)):
        if not isinstance(count, int) or count < 2:
            raise InputError(f"{label}: must be a whole number >= 2, got {count!r}")
    step: Progress = progress or (lambda _: None)
    with writing(final, overwrite) as partial:
        several = len(items) > 1
        folders = [partial / run.name if several else partial for run in items]
        for folder, run in zip(folders, items):
            _write_run(folder, run, step)
        # The pictures side by side, the longest first (the comparison's figures, then
        # each run's figures, animation, snapshots) so that no core idles at the end.
        jobs: list[Job] = [lambda: write_figures(partial, items)] if several else []
        per_run = [_picture_jobs(f, r, frames, snapshots) for f, r in zip(folders, items)]
        for kind in range(3):  # figures, animation, snapshots
            jobs += [pictures[kind] for pictures in per_run]
        step("animations, snapshots and figures")
        done = run_jobs(jobs)
        top_figures: list[Path] = list(done.pop(0)) if several else []
        pages = [
            RunPage(run, tuple(done[k]), folder / ANIMATION, folder / SNAPSHOTS,
                    run.name if several else "")
            for k, (folder, run) in enumerate(zip(folders, items))
        ]
        if several:
            every = {r.name: r.summary for r in items}
            write_json(partial / "summary.json", {**(summary or {}), "runs": every})
        if comparison is not None:
            write_json(partial / "comparison.json", comparison)
        if solver_log:
            (partial / "solver.log").write_text(solver_log, encoding="utf-8")
        for file_name, content in (extra_files or {}).items():
            (partial / file_name).write_text(content, encoding="utf-8")
        section = ""
        if design is not None:
            from sitstand.report.design import design_figures, design_section

            step("design figures")
            section = design_section(design, design_figures(partial, design))
        step("report.html")
        text = report_html(pages, comparison, top_figures, solver_log, design=section)
        (partial / REPORT).write_text(text, encoding="utf-8")
        step("finishing")
    return final


__all__ = ["ANIMATION", "REPORT", "SNAPSHOTS", "Progress", "check_output_folder",
           "write_results"]
