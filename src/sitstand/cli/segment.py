"""``sitstand segment``: find the rises in a sit–stand–sit recording."""

from __future__ import annotations

import json

import click
from rich.console import Console
from rich.table import Table

from sitstand.cli import cli
from sitstand.io.opensim_files import read_storage

SHORT = {"hip vertical velocity": "hip velocity", "chair force": "chair force",
         "foot force peak": "foot-force peak"}


def precheck_tables(motion: str, forces: str | None) -> None:
    """Read the .mot/.sto files once before the analysis modules load (SciPy takes half
    a second), so that a bad file is refused at once."""
    read_storage(motion)
    if forces is not None and not forces.lower().endswith(".c3d"):
        read_storage(forces)


@cli.command("segment")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("--forces", "forces_file", type=click.Path(dir_okay=False), default=None,
              help="Ground reactions: ExternalLoads .mot/.sto or .c3d force plates.")
@click.option("--chair", "chair", multiple=True,
              help="Which force set is the chair (repeatable; default: names containing "
                   "chair/seat/stool).")
@click.option("--json", "as_json", is_flag=True, help="Print a JSON list, one object per rise.")
def segment(file: str, forces_file: str | None, chair: tuple[str, ...], as_json: bool) -> None:
    """Find each rise in FILE (OpenSim coordinates .mot/.sto): start, seat-off, phases, end.

    Seat-off comes from the chair's force plate when --forces has one, else from the
    hip centre's vertical velocity. Sit-downs are not rises.

    \b
    Examples:
      sitstand segment examples/data/STS1.mot
      sitstand segment trial.mot --forces trial_grf.mot --json
    """
    precheck_tables(file, forces_file)
    from sitstand.measured.segment import segment_file  # SciPy: only once the files read

    rises = segment_file(file, forces_file, chair_keys=chair or None)
    if as_json:
        click.echo(json.dumps([r.as_dict() for r in rises], indent=2))
        return
    table = Table(title=f"rises in {file} (times in s)")
    for col in ("rise", "start", "seat-off", "phase-2 end", "end", "duration", "v_hip max",
                "seat-off by"):
        table.add_column(col, no_wrap=True)
    for i, r in enumerate(rises, start=1):
        table.add_row(str(i), f"{r.start_s:.2f}" + ("*" if r.truncated else ""),
                      f"{r.seat_off_s:.2f}", f"{r.phase2_end_s:.2f}", f"{r.end_s:.2f}",
                      f"{r.duration_s:.2f}", f"{r.peak_velocity_m_s:.2f} m/s",
                      SHORT.get(r.seat_off_source, r.seat_off_source))
    console = Console(width=max(100, Console().width))
    console.print(table)
    if any(r.truncated for r in rises):
        console.print("* the rise had begun before the recording started", markup=False)
