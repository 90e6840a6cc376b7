"""``sitstand cycle``: the sit-down on the device's spring, the lock, and the rise on it."""

from __future__ import annotations

import json
import math
from typing import Any

import click

from sitstand.api import solver_log
from sitstand.cli import cli
from sitstand.cli.output import claim_out
from sitstand.cli.predict import (
    Common,
    Reporter,
    finish,
    print_verdict,
    spring_scenario_option,
    subject_options,
)
from sitstand.errors import InputError
from sitstand.scenarios.scenario import load_scenario


@cli.command()
@spring_scenario_option
@click.option(
    "--lock-length",
    type=float,
    default=None,
    help="Locking length, m (the device's length at standing); it fixes the tip's ground "
    "point. Default: designed with the rise.",
)
@subject_options
def cycle(scenario_file: str | None, lock_length: float | None, **options: Any) -> None:
    """Predict the rise on a co-designed spring, then the sit-down on that spring (the
    rise reversed in time, stiffness, free length and ground point fixed), and report
    the energy the sit-down stores and the rise gets back, and the lock.

    Writes the results folder with both motions (sit_down/, rise/) and a top-level
    summary.json with spring_energy_stored_J, spring_energy_returned_J,
    energy_balance_relative_error, preload_after_sit_down_N, lock, spring,
    within_capacity and status (also in cycle.json, which --json prints). Exit 1 unless
    both motions are solved and physically valid.

    \b
    Example:
      sitstand cycle --mass 70 --height 1.75 --out out/cycle
    """
    o = Common(**options)
    scenario = o.subject_of(load_scenario(scenario_file or "aided-spring"))
    if scenario.device is None or scenario.device.force != "spring":
        raise InputError(
            f"--scenario: {scenario.name}: the cycle needs a device with force = 'spring'"
        )
    from sitstand.scenarios.cycle import ground_for_lock

    if lock_length is not None:  # refused before anything is built
        if not math.isfinite(lock_length):
            raise InputError(f"--lock-length: must be a finite length in m, got {lock_length}")
        ground_for_lock(scenario, lock_length, "--lock-length")
    from sitstand.report import write_results  # heavy: only once the input is good
    from sitstand.report.prediction import run_result
    from sitstand.report.run import json_ready
    from sitstand.scenarios.cycle import predict_cycle

    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    result = predict_cycle(
        scenario, o.starts, lock_length, progress=reporter.step, lock_field="--lock-length"
    )
    record = json_ready(result.summary())
    motions = [result.rise, result.sit_down]
    runs = {
        "sit_down": run_result(result.sit_down, "sit_down"),
        "rise": run_result(result.rise, "rise"),
    }
    write_results(
        out,
        runs,
        overwrite=o.overwrite,
        frames=o.frames,
        solver_log=solver_log(motions),
        progress=reporter.step,
        summary=record,
        extra_files={"cycle.json": json.dumps(record, indent=2)},
    )
    if not o.as_json:
        print_verdict(motions, o.quiet)
    if not (o.quiet or o.as_json):
        s, lock = result.spring, result.lock
        click.echo(
            f"spring: k = {s.stiffness_N_m:.0f} N/m, free length {s.free_length_m:.3f} m, "
            f"tip {s.ground_x_m:.3f} m in front of the ankle"
        )
        click.echo(
            f"energy: sit-down stores {result.stored_J:.2f} J, rise gets back "
            f"{result.returned_J:.2f} J (balance {result.balance_relative_error:.1e}); "
            f"seated preload {result.preload_after_sit_down_N:.0f} N"
        )
        click.echo(
            f"lock: {lock.length_m:.3f} m, engages {lock.engages_at_s:.2f} s into the rise, "
            f"preload {lock.preload_N:.1f} N, locked load {lock.hold.load_N:.1f} N "
            f"({lock.hold.body_weight_share:.2%} of body weight)"
        )
        for name, p in (("sit-down", result.sit_down), ("rise", result.rise)):
            use = ", ".join(f"{j} {v:.0f} %" for j, v in p.summary["capacity_use_pct"].items())
            click.echo(f"{name}: {p.status}; capacity use {use}")
    finish(out, record, motions, o.quiet, o.as_json)
