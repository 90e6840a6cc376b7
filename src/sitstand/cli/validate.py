"""``sitstand validate``: predict a measured rise and compare prediction and measurement."""

from __future__ import annotations

import json
import math
import sys

import click
from rich.console import Console
from rich.table import Table

from sitstand.body.human import Subject
from sitstand.cli import cli
from sitstand.io.inputs import HEIGHT_RANGE_M, MASS_RANGE_KG, within


@cli.command("validate")
@click.option("--motion", "motion_file", required=True, type=click.Path(dir_okay=False),
              help="OpenSim coordinates .mot/.sto (e.g. OpenCap's).")
@click.option("--forces", "forces_file", type=click.Path(dir_okay=False), default=None,
              help="Ground reactions: ExternalLoads .mot/.sto or .c3d force plates.")
@click.option("--chair", "chair", multiple=True,
              help="Which force set is the chair (repeatable; default: names containing "
                   "chair/seat/stool).")
@click.option("--mass", "mass_kg", required=True, type=float, help="Body mass, kg.")
@click.option("--height", "height_m", required=True, type=float, help="Body height, m.")
@click.option("--sex", type=click.Choice(["male", "female"]), default="male", show_default=True,
              help="For the de Leva segment tables.")
@click.option("--rise", "rise", type=click.IntRange(min=1), default=None,
              help="Which rise (1-based; default: the first whose start is seated).")
@click.option("--scenario", default="unaided", show_default=True,
              help="Preset name or scenario TOML (model 'human'); its subject, boundary and "
                   "duration are replaced by the measured ones.")
@click.option("--out", "out_dir", required=True, type=click.Path(file_okay=False),
              help="Results folder to create.")
@click.option("--overwrite", is_flag=True,
              help="Replace an existing results folder (only one sitstand wrote).")
@click.option("--json", "as_json", is_flag=True, help="Print validation.json's numbers.")
def validate(motion_file: str, forces_file: str | None,
             chair: tuple[str, ...], mass_kg: float, height_m: float, sex: str,
             rise: int | None, scenario: str, out_dir: str, overwrite: bool,
             as_json: bool) -> None:
    """Predict a measured rise for the subject and compare it with the measurement.

    Boundary conditions are the measured poses and rates at seat-off and at the end of
    the rise, T its measured duration. Angles, rates, joint torques (inverse dynamics of
    the measured angles) and the vertical ground reaction (force plates with --forces,
    else the one the model implies for the measured motion) are compared on 0-100 % of
    the rise. Writes validation.json, figures and predicted.mot into --out. Exit status
    1 when the solver failed (the folder is still written).

    \b
    Example:
      sitstand validate --motion examples/data/STS1.mot \\
        --mass 78.2 --height 1.96 --out sts1-validation
    """
    from sitstand.cli.output import claim_out
    from sitstand.cli.segment import precheck_tables
    from sitstand.scenarios.scenario import load_scenario

    # The inputs first, before the analysis modules load (SciPy, matplotlib: seconds):
    # the output folder (refused at once if it is no place for results; locked until
    # written), then the numbers and the files.
    claim_out(out_dir, overwrite)
    within(mass_kg, *MASS_RANGE_KG, "--mass", "kg")
    within(height_m, *HEIGHT_RANGE_M, "--height", "m")
    load_scenario(scenario)
    precheck_tables(motion_file, forces_file)
    from sitstand.measured.validate import validate_motion, write_validation  # SciPy, CasADi

    subject = Subject(mass_kg=mass_kg, height_m=height_m,
                      sex="female" if sex == "female" else "male")
    result = validate_motion(motion_file, forces_file, subject=subject,
                             rise=rise, scenario=scenario, chair_keys=chair or None)
    folder = write_validation(out_dir, result, overwrite=overwrite)
    record = result.record
    if as_json:
        numbers = {k: v for k, v in record.items() if k != "prediction"}
        numbers["curves"] = {name: {k: v for k, v in c.items()
                                    if k not in ("percent", "predicted", "measured")}
                             for name, c in record["curves"].items()}
        click.echo(json.dumps(numbers, indent=2, allow_nan=False, default=str))
    else:
        meta = record["meta"]
        click.echo(f"{meta['motion']}: {meta['rise']['reason']}; seat-off "
                   f"{meta['window_s'][0]:.2f} s to {meta['window_s'][1]:.2f} s "
                   f"(T = {meta['duration_s']:.2f} s); solver {meta['status']}")
        table = Table(title="predicted vs measured (0-100 % of the rise)")
        for col in ("curve", "unit", "r", "RMSE", "peak pred", "peak meas", "lag (%)"):
            table.add_column(col, no_wrap=True)
        for c in result.comparisons:
            r = "n/a" if not math.isfinite(c.correlation) else f"{c.correlation:.3f}"
            table.add_row(c.name, c.unit, r, f"{c.rmse:.3g}", f"{c.peak_predicted:.4g}",
                          f"{c.peak_measured:.4g}", f"{c.peak_lag_pct:+.0f}")
        console = Console(width=max(100, Console().width))
        console.print(table)
        console.print(f"vertical ground reaction measured: {result.grf_source}", markup=False)
        console.print(f"wrote {folder}", markup=False)
    if not result.success:
        click.echo(f"solver failed: {record['prediction']['solver']['message']}", err=True)
        sys.exit(1)  # click returns (not raises) ctx.exit codes outside standalone mode
