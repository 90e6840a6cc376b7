"""``sitstand predict``, ``compare`` and ``design``: the mission's three commands.

Each writes a results folder (``sitstand.report.write_results``: atomic; refused if it
exists unless ``--overwrite``, which replaces only a folder sitstand wrote; an unwritable,
refused or busy folder is refused before any solving, and the folder stays locked until
it is written, see ``sitstand.cli.output``) and exits 0 on success, 1 if the solver
failed (the folder and its summary are still written, with the failure status), 2 on
bad input or an OS error, 130 when interrupted.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console

from sitstand.body.human import Subject
from sitstand.cli import cli
from sitstand.cli.output import claim_out
from sitstand.errors import InputError
from sitstand.io import interrupt
from sitstand.io.inputs import HEIGHT_RANGE_M, MASS_RANGE_KG, MAX_FRAMES, MAX_STARTS, within
from sitstand.scenarios.scenario import (
    Scenario,
    check_scenario,
    checked_subject,
    load_scenario,
    load_subject_file,
)

if TYPE_CHECKING:
    from sitstand.scenarios.predict import Prediction

# The results folder's and the solver's modules (matplotlib, SciPy, CasADi) are imported
# where they are used, so that a bad input is refused before they load (well within a
# second).


def subject_options(function: Callable[..., Any]) -> Callable[..., Any]:
    """The options every prediction command shares."""
    options = [
        click.option(
            "--subject",
            "subject_file",
            type=click.Path(dir_okay=False),
            help="TOML file with a [subject] table; replaces the scenario's subject.",
        ),
        click.option("--mass", type=float, help="Body mass, kg (overrides the subject)."),
        click.option("--height", type=float, help="Stature, m (overrides the subject)."),
        click.option("--sex", type=click.Choice(["male", "female"]), help="de Leva table."),
        click.option("--age", type=float, help="Age, years (18-100): the strength model's group."),
        click.option(
            "--strength",
            multiple=True,
            metavar="JOINT=FACTOR",
            help="A joint's strength against the model's (e.g. knee=0.5); repeatable.",
        ),
        click.option(
            "--out",
            "out_dir",
            required=True,
            type=click.Path(file_okay=False),
            help="Results folder to create.",
        ),
        click.option(
            "--overwrite",
            is_flag=True,
            help="Replace an existing results folder (only one sitstand wrote).",
        ),
        click.option(
            "--starts",
            type=click.IntRange(1, MAX_STARTS),
            help="Multistart count (default: the scenario's).",
        ),
        click.option(
            "--frames",
            type=click.IntRange(2, MAX_FRAMES),
            default=40,
            show_default=True,
            help="Frames of animation.gif.",
        ),
        click.option("--quiet", is_flag=True, help="Print nothing but errors."),
        click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON."),
    ]
    for option in reversed(options):
        function = option(function)
    return function


spring_scenario_option = click.option(
    "--scenario",
    "scenario_file",
    default=None,
    help="A spring scenario file (default: the aided-spring preset).",
)
"""``--scenario`` of the commands that need the spring device (design, cycle)."""


@dataclass(frozen=True)
class Common:
    """The shared options of predict, compare and design (see :func:`subject_options`)."""

    subject_file: str | None
    mass: float | None
    height: float | None
    sex: str | None
    age: float | None
    strength: tuple[str, ...]
    out_dir: str
    overwrite: bool
    starts: int | None
    frames: int
    quiet: bool
    as_json: bool

    def subject_of(self, scenario: Scenario) -> Scenario:
        return with_subject(scenario, self.subject_file, self.mass, self.height, self.sex,
                            self.age, self.strength)


def strength_factors(items: tuple[str, ...]) -> dict[str, float]:
    """``--strength knee=0.5 --strength hip=0.8`` as ``{"knee": 0.5, "hip": 0.8}``."""
    out: dict[str, float] = {}
    for item in items:
        joint, _, value = item.partition("=")
        joint = joint.strip()
        if joint not in ("ankle", "knee", "hip"):
            raise InputError(f"--strength: {item!r}: give JOINT=FACTOR, JOINT one of ankle, "
                             "knee, hip")
        try:
            factor = float(value)
        except ValueError:
            raise InputError(f"--strength: {item!r}: the factor must be a number") from None
        out[joint] = within(factor, 0.01, 2.0, f"--strength {joint}")
    return out


def with_subject(
    scenario: Scenario,
    subject_file: str | None,
    mass: float | None,
    height: float | None,
    sex: str | None,
    age: float | None = None,
    strength: tuple[str, ...] = (),
) -> Scenario:
    """The scenario with ``--subject`` and then ``--mass/--height/--sex/--age/--strength``
    applied; a subject the scenario cannot take (a device that no longer reaches its
    ground point, say) is refused naming the options."""
    subject = load_subject_file(subject_file) if subject_file else scenario.subject
    changes: dict[str, Any] = {}
    if mass is not None:
        changes["mass_kg"] = within(mass, *MASS_RANGE_KG, "--mass", "kg")
    if height is not None:
        changes["height_m"] = within(height, *HEIGHT_RANGE_M, "--height", "m")
    if sex is not None:
        changes["sex"] = sex
    if age is not None:
        changes["age_years"] = within(age, 18.0, 100.0, "--age", "years")
    if strength:
        changes["strength"] = {**subject.strength, **strength_factors(strength)}
    if not (changes or subject_file):
        return scenario
    given = [k for k, v in (("--subject", subject_file), ("--mass", mass), ("--height", height),
                            ("--sex", sex), ("--age", age), ("--strength", strength or None))
             if v is not None]
    where = "/".join(given) + ": subject"
    if changes:
        base = subject
        subject = checked_subject(lambda: Subject(**{**base.__dict__, **changes}), where)
    out = scenario.with_subject(subject)
    check_scenario(out, "/".join(given))
    return out


class Reporter:
    """Progress on the terminal (Rich), silent with ``--quiet`` or ``--json``."""

    def __init__(self, quiet: bool) -> None:
        self.console = Console(stderr=True, quiet=quiet)

    def step(self, text: str) -> None:
        interrupt.check()  # a Ctrl-C the solver swallowed stops the run at its next step
        self.console.print(f"[dim]…[/dim] {text}", highlight=False)

    def solve(
        self, scenario: Scenario, starts: int | None, start_from: Prediction | None = None
    ) -> Prediction:
        from sitstand.scenarios.predict import prepare

        with self.console.status(f"building {scenario.name}"):
            predictor = prepare(scenario)
        self.step(f"{scenario.name}: built in {predictor.build_time_s:.2f} s")
        n = scenario.starts if starts is None else starts
        if n < 1:
            raise InputError(f"--starts: must be >= 1, got {n}")
        with self.console.status(f"solving {scenario.name} from {n} starts"):
            prediction = predictor.predict(starts=n, start_from=start_from)
        interrupt.check()  # the solver swallows a Ctrl-C as a failed start
        s = prediction.summary["solver"]
        self.step(
            f"{scenario.name}: {prediction.status} ({s['successes']}/{s['starts']} starts "
            f"solved, best in {s['iterations']} iterations, {s['wall_time_s']:.2f} s)"
        )
        return prediction

    def solve_pair(
        self, unaided: Scenario, aided: Scenario, options: Common
    ) -> tuple[Prediction, Prediction]:
        """Both rises of a comparison, for the same subject (the command's options)."""
        subject = options.subject_of(unaided).subject
        without = self.solve(unaided.with_subject(subject), options.starts)
        # The unaided rise (same task) is one more start for the aided one.
        return without, self.solve(aided.with_subject(subject), options.starts, without)


def solver_log(predictions: list[Prediction]) -> str:
    lines = []
    for p in predictions:
        lines.append(f"[{p.scenario.name}]")
        for r in p.results:
            start = r.extra.get("start") or ("default" if r.seed is None else str(r.seed))
            lines.append(
                f"  start {start}: {r.status}, {r.iterations} iterations, objective "
                f"{r.objective:.6g}, violation {r.constraint_violation:.2g}, "
                f"{r.solve_time_s * 1e3:.1f} ms — {r.message}"
            )
    return "\n".join(lines) + "\n"


def verdict_line(predictions: list[Prediction]) -> str | None:
    """The first line a user must read: the first run that is not a physically valid rise,
    and why (None when every run is)."""
    for p in predictions:
        if p.status == "physically_invalid":
            return f"{p.scenario.name}: physically invalid: {p.summary['first_failed_check']}"
        if not p.success:
            return f"{p.scenario.name}: {p.status}: {p.summary['solver']['message']}"
    return None


def print_verdict(predictions: list[Prediction], quiet: bool) -> None:
    """Before anything else of the result: the failed check (or the solver's failure), or
    that every validity check passed."""
    line = verdict_line(predictions)
    if line is not None:
        click.echo(line)
    elif not quiet:
        n = sum(len(p.checks) for p in predictions)
        click.echo(f"physically valid: all {n} checks pass on the dense grid")


def finish(
    report: Path,
    summary: dict[str, Any],
    predictions: list[Prediction],
    quiet: bool,
    as_json: bool,
) -> None:
    """Print the result's last lines and exit 1 unless every run is a solved, physically
    valid rise (the folder is written either way)."""
    from sitstand.report.run import json_ready

    if as_json:
        click.echo(json.dumps(json_ready(summary), indent=2))
    elif not quiet:
        click.echo(f"report: {report / 'report.html'}")
    line = verdict_line(predictions)
    if line is not None:
        click.echo(f"error: {line}", err=True)
        sys.exit(1)


@cli.command()
@click.option(
    "--scenario",
    "scenario_name",
    default="unaided",
    show_default=True,
    help="Preset name (unaided, aided, aided-spring) or a scenario TOML file.",
)
@subject_options
def predict(scenario_name: str, **options: Any) -> None:
    """Predict one rise by optimal control and write its results folder.

    For an aided scenario the unaided rise of the same task is solved first (one start)
    and its motion is one more start of the aided solve, as in compare.

    \b
    Example:
      sitstand predict --scenario unaided --mass 82 --height 1.80 --out out/unaided
    """
    o = Common(**options)
    scenario = o.subject_of(load_scenario(scenario_name))
    from sitstand.report import write_results
    from sitstand.report.prediction import run_result
    from sitstand.scenarios.predict import unaided_twin

    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    start_from = None
    if scenario.device is not None:  # as in compare: the unaided rise is one more start
        start_from = reporter.solve(unaided_twin(scenario), 1)
    prediction = reporter.solve(scenario, o.starts, start_from)
    write_results(
        out,
        run_result(prediction),
        overwrite=o.overwrite,
        frames=o.frames,
        solver_log=solver_log([prediction]),
        progress=reporter.step,
    )
    if not o.as_json:
        print_verdict([prediction], o.quiet)
    finish(out, prediction.summary, [prediction], o.quiet, o.as_json)


def comparison_pair(device: str, scenario_file: str | None) -> tuple[Scenario, Scenario]:
    """(unaided, aided) scenarios that differ by the device alone; a scenario file
    without the device is refused (there would be nothing to compare)."""
    from sitstand.scenarios.predict import unaided_twin

    if device == "spring":
        aided = load_scenario(scenario_file or "aided-spring")
    else:
        aided = load_scenario(scenario_file or "aided")
    if aided.device is None:
        raise InputError(
            f"--scenario: {scenario_file}: has no device (model = 'human'); "
            "compare and design need an aided scenario (model = 'human-device')"
        )
    return unaided_twin(aided), aided


@cli.command()
@click.option(
    "--device",
    type=click.Choice(["spring", "study"]),
    default="spring",
    show_default=True,
    help="spring: the device as built (aided-spring); study: the study's aided model.",
)
@click.option(
    "--scenario",
    "scenario_file",
    default=None,
    help="An aided scenario file to compare instead of the preset.",
)
@subject_options
def compare(device: str, scenario_file: str | None, **options: Any) -> None:
    """Predict the same rise with and without the device and compare them.

    The unaided rise gets the aided scenario's boundary conditions, duration and joint
    limits, so that the difference is the device's alone; its motion is also one more
    start of the aided solve (after the scenario's seeded starts).

    \b
    Example:
      sitstand compare --out out/compare
      sitstand compare --device study --out out/compare-study
    """
    o = Common(**options)
    unaided, aided = comparison_pair(device, scenario_file)
    o.subject_of(aided)  # the subject options, checked against the aided scenario
    from sitstand.report import write_results
    from sitstand.report.prediction import run_result
    from sitstand.report.run import json_ready
    from sitstand.scenarios.predict import comparison

    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    without, with_device = reporter.solve_pair(unaided, aided, o)
    result = comparison(without, with_device)
    runs = {"unaided": run_result(without, "unaided"), "aided": run_result(with_device, "aided")}
    summary = {
        **with_device.summary,
        "comparison": {k: v for k, v in result.items() if k not in ("unaided", "aided")},
    }
    write_results(
        out,
        runs,
        overwrite=o.overwrite,
        comparison=result,
        frames=o.frames,
        solver_log=solver_log([without, with_device]),
        progress=reporter.step,
        summary=summary,
    )
    ok = without.success and with_device.success
    if o.as_json:
        click.echo(json.dumps(json_ready(result), indent=2))
        if not ok:
            sys.exit(1)
        return
    print_verdict([without, with_device], o.quiet)
    if not o.quiet:
        for joint in ("ankle", "knee", "hip"):
            click.echo(
                f"{joint} peak torque change with the device: "
                f"{-result[f'{joint}_peak_reduction_pct']:+.1f} %"
            )
        click.echo(f"dynamic effort change: {-result['effort_reduction_pct']:+.1f} %")
    finish(out, with_device.summary, [without, with_device], o.quiet, False)
