"""``sitstand predict``, ``compare`` and ``design``: the mission's three commands.

Each writes a results folder (``sitstand.report.write_results``: atomic; refused if it
exists unless ``--overwrite``, which replaces only a folder sitstand wrote; an unwritable,
refused or busy folder is refused before any solving, and the folder stays locked until
it is written, see ``sitstand.cli.output``) and exits 0 on success, 1 if the solver
failed (the folder and its summary are still written, with the failure status), 2 on
bad input or an OS error, 130 when interrupted.

They are shells over :mod:`sitstand.api`: the options are checked by its functions
(named as options: ``--mass``), the solves are its calls, and the folder is its
results' ``write``; what is here is the terminal (progress, the verdict, exit status).
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable
from contextlib import AbstractContextManager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console

from sitstand import api
from sitstand.api import option_name
from sitstand.cli import cli
from sitstand.cli.output import claim_out
from sitstand.errors import InputError
from sitstand.io import interrupt
from sitstand.io.inputs import MAX_FRAMES, MAX_STARTS, within
from sitstand.scenarios.scenario import Scenario

if TYPE_CHECKING:
    from sitstand.scenarios.predict import Prediction

# The results folder's and the solver's modules (matplotlib, SciPy, CasADi) are imported
# where they are used, so that a bad input is refused before they load (well within a
# second).


def subject_options(function: Callable[..., Any]) -> Callable[..., Any]:
    """The options every prediction command shares."""
    return _with_options(function, frames=True)


def subject_options_without_frames(function: Callable[..., Any]) -> Callable[..., Any]:
    """:func:`subject_options` less ``--frames``, for a command that writes no animation
    (an option that is accepted and then ignored would mislead)."""
    return _with_options(function, frames=False)


def _with_options(function: Callable[..., Any], frames: bool) -> Callable[..., Any]:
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
        frames_option := click.option(
            "--frames",
            type=click.IntRange(2, MAX_FRAMES),
            default=40,
            show_default=True,
            help="Frames of animation.gif.",
        ),
        click.option("--quiet", is_flag=True, help="Print nothing but errors."),
        click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON."),
    ]
    if not frames:
        options = [o for o in options if o is not frames_option]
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
    quiet: bool
    as_json: bool
    frames: int = 40  # not an option of every command (strategies writes no animation)

    def subject(self) -> dict[str, Any]:
        """The subject options as :func:`sitstand.api.with_subject`'s arguments."""
        return {"subject": self.subject_file, "mass": self.mass, "height": self.height,
                "sex": self.sex, "age": self.age,
                "strength": strength_factors(self.strength) or None}

    def subject_of(self, scenario: Scenario) -> Scenario:
        """The scenario with ``--subject`` and then ``--mass/--height/--sex/--age/
        --strength`` applied (:func:`sitstand.api.with_subject`)."""
        return api.with_subject(scenario, **self.subject(), names=option_name)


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


class Reporter:
    """Progress on the terminal (Rich), silent with ``--quiet`` or ``--json``: the
    library's :class:`~sitstand.scenarios.predict.Progress` (a line per finished step, a
    spinner while one runs)."""

    def __init__(self, quiet: bool) -> None:
        self.console = Console(stderr=True, quiet=quiet)

    def step(self, text: str) -> None:
        interrupt.check()  # a Ctrl-C the solver swallowed stops the run at its next step
        self.console.print(f"[dim]…[/dim] {text}", highlight=False)

    __call__ = step

    def busy(self, text: str) -> AbstractContextManager[Any]:
        return self.console.status(text)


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
@click.option(
    "--duration",
    type=float,
    default=None,
    help="Duration of the rise, s (default: the scenario's; fixes a free duration).",
)
@subject_options
def predict(scenario_name: str, duration: float | None, **options: Any) -> None:
    """Predict one rise by optimal control and write its results folder.

    For an aided scenario the unaided rise of the same task is solved first (one start)
    and its motion is one more start of the aided solve (``sitstand.predict`` does the
    same).

    \b
    Example:
      sitstand predict --scenario unaided --mass 82 --height 1.80 --out out/unaided
    """
    o = Common(**options)
    scenario = api.checked_scenario(scenario_name, **o.subject(), duration=duration,
                                    names=option_name)
    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    rise = api.predict(scenario, starts=o.starts, progress=reporter)
    rise.write(out, overwrite=o.overwrite, frames=o.frames, progress=reporter.step)
    prediction = rise.prediction
    if not o.as_json:
        print_verdict([prediction], o.quiet)
    finish(out, prediction.summary, [prediction], o.quiet, o.as_json)


DEVICE_PRESETS = {"spring": "aided-spring", "study": "aided"}
"""``--device``: the preset compared when no ``--scenario`` is given."""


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
    _, aided = api.comparison_scenarios(scenario_file or DEVICE_PRESETS[device], **o.subject(),
                                        names=option_name)
    out = claim_out(o.out_dir, o.overwrite)
    reporter = Reporter(o.quiet or o.as_json)
    both = api.compare(aided, starts=o.starts, progress=reporter)
    both.write(out, overwrite=o.overwrite, frames=o.frames, progress=reporter.step)
    without, with_device = both.unaided.prediction, both.aided.prediction
    result = both.record
    ok = without.success and with_device.success
    if o.as_json:
        from sitstand.report.run import json_ready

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
