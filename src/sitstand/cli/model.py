"""``sitstand model show``: print a chain's DH table and inertial data."""

from __future__ import annotations

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from sitstand.cli import cli
from sitstand.io.modelfile import load_model, shipped_models


@cli.group()
def model() -> None:
    """Inspect model files (TOML chains) and the models shipped with sitstand."""


@model.command("show")
@click.argument("file")
def show(file: str) -> None:
    """Print the modified-DH table and inertial data of FILE (a path or a shipped name).

    \b
    Example:
      sitstand model show human-3r
    """
    parsed = load_model(file)
    chain = parsed.chain
    console = Console()
    table = Table(title=f"{chain.name} — modified DH (Craig)")
    for col in (
        "i",
        "joint",
        "type",
        "alpha_{i-1} [rad]",
        "a_{i-1} [m]",
        "d_i [m]",
        "theta_i [rad]",
    ):
        table.add_column(col)
    for i, j in enumerate(chain.joints, start=1):
        table.add_row(
            str(i),
            j.name,
            j.type.value,
            f"{j.alpha:.4g}",
            f"{j.a:.4g}",
            f"{j.d:.4g}",
            f"{j.theta:.4g}",
        )
    if chain.end is not None:
        e = chain.end
        table.add_row(
            str(chain.n + 1),
            "(end)",
            "fixed",
            f"{e.alpha:.4g}",
            f"{e.a:.4g}",
            f"{e.d:.4g}",
            f"{e.theta:.4g}",
        )
    console.print(table)
    inertial = Table(title="links (CoM and inertia in the joint's frame)")
    for col in ("link", "mass [kg]", "com [m]", "Ixx", "Iyy", "Izz [kg m^2]"):
        inertial.add_column(col)
    for j in chain.joints:
        inertia = np.asarray(j.link.inertia)
        com = ", ".join(f"{v:.4g}" for v in np.asarray(j.link.com))
        inertial.add_row(
            j.name,
            f"{j.link.mass:.4g}",
            f"({com})",
            f"{inertia[0, 0]:.4g}",
            f"{inertia[1, 1]:.4g}",
            f"{inertia[2, 2]:.4g}",
        )
    console.print(inertial)
    console.print(
        f"gravity: {list(np.asarray(chain.gravity))} m/s^2; total mass {chain.total_mass:.4g} kg",
        markup=False,
    )


@model.command("list")
def list_models() -> None:
    """List the models shipped with sitstand."""
    for name in shipped_models():
        click.echo(name)
