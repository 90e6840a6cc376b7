"""``sitstand demo``: the main job on the default subject, as far as it exists.

Until the prediction lands this runs the inverse dynamics of a sample rise — a
minimum-jerk blend between the study's seated and standing poses (Table 3.2) over
2 s — for the default subject, and prints the torques' peaks.
"""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.cli import cli
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.io.motion import write_table_atomic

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
def demo(out: str) -> None:
    """Run the main job on the default subject (70 kg, 1.75 m, male) and print where it went.

    \b
    Example:
      sitstand demo --out out/demo
    """
    subject = Subject()
    chain = human_chain(three_link_body(subject))
    t, q, qd, qdd = minimum_jerk_rise(2.0, 201)
    tau, forces, _ = InverseDynamics.build(chain, jit=False)(q, qd, qdd)
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "sample-rise-torques.csv"
    header = ["time"] + [f"tau_{j}" for j in chain.joint_names] + ["fx_ankle", "fy_ankle"]
    write_table_atomic(path, header, [t, *tau.T, forces[:, 0, 0], forces[:, 0, 1]])
    click.echo(f"subject: {subject.mass_kg} kg, {subject.height_m} m, {subject.sex}")
    click.echo("sample rise: minimum-jerk blend, seated (63, 110, -113) deg -> standing in 2 s")
    for i, name in enumerate(chain.joint_names):
        k = int(np.argmax(np.abs(tau[:, i])))
        click.echo(f"  peak |tau_{name}| = {abs(tau[k, i]):7.2f} N m at t = {t[k]:.2f} s")
    click.echo(f"report: {path}")
