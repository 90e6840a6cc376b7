"""``sitstand design``: size the device's spring from the co-designed prediction."""

from __future__ import annotations

import json
import math
from typing import Any

import click

from sitstand import api
from sitstand.api import MAX_STRENGTHS, MAX_SWEEP_POINTS, option_name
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
from sitstand.scenarios.scenario import HUMAN_JOINTS as JOINTS


def number_list(text: str, option: str, positive: bool = False) -> list[float]:
    """Comma-separated finite numbers (> 0 with ``positive``), at most MAX_SWEEP_POINTS."""
    parts = text.split(",")
    if len(parts) > MAX_SWEEP_POINTS:
        raise InputError(f"{option}: at most {MAX_SWEEP_POINTS} values, got {len(parts)}")
    try:
        values = [float(v) for v in parts]
    except ValueError:
        raise InputError(f"{option}: must be comma-separated numbers, got {text!r}") from None
    for v in values:
        if not math.isfinite(v) or (positive and v <= 0):
            kind = "finite numbers > 0" if positive else "finite numbers"
            raise InputError(f"{option}: must be {kind}, got {v:g}")
    return values


def parse_strength_sweep(text: str, where: str = "--strength-sweep") -> tuple[str, list[float]]:
    """``"knee=0.2:1.0:9"`` (JOINT=FIRST:LAST:COUNT) as ``("knee", [0.2, 0.3, …, 1.0])``."""
    joint, sep, spec = text.partition("=")
    joint = joint.strip()
    if not sep or joint not in JOINTS:
        raise InputError(f"{where}: {text!r}: give JOINT=FIRST:LAST:COUNT, JOINT one of "
                         f"{', '.join(JOINTS)} (e.g. knee=0.2:1.0:9)")
    parts = spec.split(":")
    try:
        first, last, count = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError):
        raise InputError(f"{where}: {text!r}: FIRST:LAST:COUNT must be two numbers and a "
                         "whole number (e.g. 0.2:1.0:9)") from None
    if len(parts) != 3:
        raise InputError(f"{where}: {text!r}: give exactly FIRST:LAST:COUNT")
    if not (0.0 < first < last <= 2.0):
        raise InputError(f"{where}: need 0 < FIRST < LAST <= 2, got {first:g}:{last:g}")
    if not (2 <= count <= MAX_STRENGTHS):
        raise InputError(f"{where}: COUNT must be within 2-{MAX_STRENGTHS}, got {count}")
    return joint, [first + (last - first) * k / (count - 1) for k in range(count)]


@cli.command()
@spring_scenario_option
@click.option(
    "--ground-points",
    default=None,
    help="Tip positions in front of the ankle for the sweep, m (default for the goal "
    "min-effort: 0.15,0.25,0.35,0.45; for the other goals no sweep; \"\" for none).",
)
@click.option(
    "--stiffness-factors",
    default="0.5,1,2",
    show_default=True,
    help="Multiples of the co-designed stiffness for the sweep.",
)
@click.option(
    "--goal",
    default=None,
    help="What to design for: min-effort, no-joint-higher or within-capacity "
    "(default: the scenario's [design] goal, min-effort).",
)
@click.option(
    "--strength-sweep",
    default=None,
    metavar="JOINT=FIRST:LAST:COUNT",
    help="Sweep one joint's strength factor (e.g. knee=0.2:1.0:9): can the person "
    "rise unaided, with the device at its best, at the designed setting?",
)
@subject_options
def design(
    scenario_file: str | None, ground_points: str | None, stiffness_factors: str,
    goal: str | None,
    strength_sweep: str | None, **options: Any,
) -> None:
    """Design the device for a goal (--goal: min-effort, no-joint-higher or
    within-capacity), size its spring (stiffness, preload, free length, stroke, energy,
    locking length), check the tip's friction and load share, sweep ground point and
    stiffness, and, with --strength-sweep, find down to which strength the person can
    rise unaided, with the device at its best and at the designed setting
    (feasibility.json).

    Every sweep point is solved warm from the co-designed rise and from the unaided one
    (the headline's starts); the co-designed point itself is the sweep's last row
    (co_designed = True) and reproduces the headline's objective.

    \b
    Examples:
      sitstand design --mass 70 --height 1.75 --out out/design
      sitstand design --goal within-capacity --strength knee=0.5 --out out/weak-knee
      sitstand design --goal within-capacity --strength-sweep knee=0.2:1.0:9 --out out/sweep
    """
    sweep = parse_strength_sweep(strength_sweep) if strength_sweep is not None else None
    factors = number_list(stiffness_factors, "--stiffness-factors", positive=True)
    grounds = None
    if ground_points is not None:
        grounds = [] if ground_points.strip() == "" else number_list(ground_points,
                                                                     "--ground-points")
    o = Common(**options)
    given = api.design_inputs(scenario_file or "aided-spring", goal, **o.subject(),
                              ground_points=grounds, stiffness_factors=factors,
                              strength_sweep=sweep, names=option_name)
    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    result = api.design(given.aided, given.goal, ground_points=given.ground_points_m,
                        stiffness_factors=given.stiffness_factors,
                        strength_sweep=given.strength_sweep, starts=o.starts,
                        progress=reporter)
    result.write(out, overwrite=o.overwrite, frames=o.frames, progress=reporter.step)
    study = result.study
    chosen = study.goal.prediction
    record = result.record
    predictions = [study.unaided, chosen]
    if not o.as_json:
        print_verdict(predictions, o.quiet)
    if not (o.quiet or o.as_json):
        click.echo(study.verdict())
        if study.device is not None:
            s, t = study.device.spring, study.device.tip
            click.echo(
                f"spring: k = {s.stiffness_N_m:.0f} N/m, preload {s.preload_N:.0f} N, free "
                f"length {s.free_length_m:.3f} m, stroke {s.stroke_m:.3f} m, locking length "
                f"{s.locking_length_m:.3f} m, energy {s.energy_J:.1f} J"
            )
            click.echo(
                f"tip: peak {t.peak_body_weight_share:.0%} of body weight, needs friction "
                f"{t.required_friction:.2f} (mu = {t.friction_mu:g}: "
                f"{'holds' if t.holds else 'SLIPS'})"
            )
        if study.feasibility is not None:
            f = study.feasibility
            for setting in f.cells:
                low = f.lowest(setting)
                click.echo(f"{setting}: rises down to {f.joint} strength "
                           + (f"{low:.2f}" if low is not None else "none of the sweep's"))
    if o.as_json:
        click.echo(json.dumps(record, indent=2))
    finish(out, chosen.summary, predictions, o.quiet or o.as_json, False)
