"""``sitstand derive``: the closed-form M(q), C(q, q̇), G(q) of a model (SymPy)."""

from __future__ import annotations

import click

from sitstand.cli import cli
from sitstand.io.modelfile import load_model


@cli.command("derive")
@click.option("--model", "model_file", required=True, help="Model TOML file or shipped model name.")
@click.option("--latex", is_flag=True, help="Print LaTeX instead of plain text.")
def derive(model_file: str, latex: bool) -> None:
    """Print the closed-form mass matrix M, Coriolis matrix C and gravity vector G.

    Numbers of the model become named symbols (l1 = a_1, m1, cx1, I1zz, g, ...; zeros
    stay zeros) and are listed at the end. A model with [[loops]] is derived cut open
    (its closed-loop dynamics add the constraint forces J^T lambda).

    \b
    Example:
      sitstand derive --model human-3r
      sitstand derive --model fourbar --latex
    """
    parsed = load_model(model_file)
    # SymPy takes a third of a second to import: only this command needs it.
    from sitstand.dynamics.symbolic import derive as derive_dynamics
    from sitstand.dynamics.symbolic import format_dynamics

    text = format_dynamics(derive_dynamics(parsed.chain), latex=latex)
    if "loops" in parsed.extra:
        note = "loops cut open: add J_eta^T lambda for the closed chain"
        text = (f"% {note}\n" if latex else f"({note})\n") + text
    click.echo(text)
