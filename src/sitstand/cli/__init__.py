"""The ``sitstand`` command. Only this package knows about the command line.

Each sub-command lives in a module of its own here and registers itself on :data:`cli`
when imported (the imports at the bottom).

Exit status: 0 done; 1 a solver failure or a physically invalid run (the command says
so); 2 bad input (:class:`~sitstand.errors.InputError`, one line ``error: ...``) or an
OS error (disk full, read-only, permission denied: one line naming the path; the
results folder being written is deleted); 130 interrupted (SIGINT, Ctrl-C: ``interrupted``,
nothing left behind). ``--debug`` shows the traceback instead of the one line.
"""

from __future__ import annotations

import sys

import click

from sitstand import __version__
from sitstand.errors import InputError
from sitstand.io import interrupt


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sitstand")
@click.option("--debug", is_flag=True, help="Show full tracebacks on errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Predict how a person stands up from a chair, with and without an assistive device.

    \b
    Examples:
      sitstand model show human-3r
      sitstand predict --scenario unaided --mass 82 --height 1.80 --out out/unaided
      sitstand inverse-dynamics --model human-3r --motion examples/data/rise.csv --out torques.csv
    """
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


def os_error_line(exc: OSError) -> str:
    """One line for an OSError: the path(s) and the system's reason."""
    reason = exc.strerror or str(exc)
    if exc.filename is None:
        return reason
    if exc.filename2 is not None:
        return f"{exc.filename} -> {exc.filename2}: {reason}"
    return f"{exc.filename}: {reason}"


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the command group; exit statuses in the module docstring."""
    args = sys.argv[1:] if argv is None else argv
    debug = "--debug" in args
    interrupt.install()
    try:
        cli.main(args=args, prog_name="sitstand", standalone_mode=False)
        interrupt.check()  # a SIGINT the solver swallowed still means "interrupted"
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        if debug:
            raise
        # One line, as for InputError (click's own show() adds the usage lines).
        command = exc.ctx.command_path if isinstance(exc, click.UsageError) and exc.ctx else ""
        prefix = f"{command}: " if command and command != "sitstand" else ""
        click.echo(f"error: {prefix}{' '.join(exc.format_message().split())}", err=True)
        sys.exit(2)
    except click.exceptions.Abort as exc:
        # click turns KeyboardInterrupt (and EOF at a prompt) into Abort
        if isinstance(exc.__cause__, KeyboardInterrupt) or interrupt.interrupted():
            click.echo("interrupted", err=True)
            sys.exit(130)
        click.echo("aborted", err=True)
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except InputError as exc:
        if debug:
            raise
        click.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except OSError as exc:
        if debug:
            raise
        click.echo(f"error: {os_error_line(exc)}", err=True)
        sys.exit(2)


# Sub-commands register themselves on import.
from sitstand.cli import cycle as _cycle  # noqa: E402,F401
from sitstand.cli import demo as _demo  # noqa: E402,F401
from sitstand.cli import derive as _derive  # noqa: E402,F401
from sitstand.cli import design as _design  # noqa: E402,F401
from sitstand.cli import designer as _designer  # noqa: E402,F401
from sitstand.cli import inverse_dynamics as _inverse_dynamics  # noqa: E402,F401
from sitstand.cli import model as _model  # noqa: E402,F401
from sitstand.cli import predict as _predict  # noqa: E402,F401
from sitstand.cli import segment as _segment  # noqa: E402,F401
from sitstand.cli import strategies as _strategies  # noqa: E402,F401
from sitstand.cli import sweep as _sweep  # noqa: E402,F401
from sitstand.cli import validate as _validate  # noqa: E402,F401
