"""``sitstand demo``: the main job on the default subject.

Runs ``sitstand compare`` (unaided against the spring device, same subject, same task)
for the default subject into ``out/demo`` and prints where the report is. Like compare,
it refuses an existing folder unless ``--overwrite`` (which replaces only a folder
sitstand wrote; ``make demo`` passes it, so a second ``make demo`` works). The sample
rise below (a minimum-jerk blend between the study's seated and standing poses) is kept
for tests and examples that need a smooth rise without solving.
"""

from __future__ import annotations

import click
import numpy as np

from sitstand.cli import cli

SEATED_DEG = np.array([63.0, 110.0, -113.0])
STANDING_DEG = np.array([90.0, 0.0, 0.0])


def minimum_jerk_rise(duration: float, samples: int) -> tuple[np.ndarray, ...]:
    """A sample rise: (time (N,), q, qd, qdd (N, 3)) in s and rad, zero end rates."""
    t = np.linspace(0.0, duration, samples)
    s = t / duration
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    d_blend = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    dd_blend = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    start, delta = np.radians(SEATED_DEG), np.radians(STANDING_DEG - SEATED_DEG)
    return t, start + np.outer(blend, delta), np.outer(d_blend, delta), np.outer(dd_blend, delta)


@cli.command()
@click.option("--out", default="out/demo", show_default=True, help="Folder for the results.")
@click.option("--overwrite", is_flag=True,
              help="Replace an existing results folder (only one sitstand wrote).")
@click.option("--starts", type=click.IntRange(1, 200), default=None,
              help="Multistart count of each rise (default: the preset's, 8).")
@click.pass_context
def demo(ctx: click.Context, out: str, overwrite: bool, starts: int | None) -> None:
    """Compare the rise with and without the device for the default subject
    (70 kg, 1.75 m, male) and print where the report is.

    \b
    Example:
      sitstand demo --out out/demo --overwrite
    """
    from sitstand.cli.predict import compare

    ctx.invoke(compare, out_dir=out, overwrite=overwrite, device="spring", scenario_file=None,
               subject_file=None, mass=None, height=None, sex=None, age=None, strength=(),
               starts=starts, frames=40, quiet=False, as_json=False)
