"""Every ``sitstand ...`` command in README.md works as written from a fresh clone.

Each command is taken from README's code blocks. For every one: the sub-command exists,
click parses its options and values as written (without running it), and each input
file it names is in the repository (or is written by a command above it). The cheap
ones (:data:`RUN`, a few seconds each) are also run as written, in a scratch folder
holding the repository's ``examples/`` (so that the outputs land there); the others
(solves of tens of seconds to minutes: compare, design, cycle, validate, sweep) are
run by their own tests (test_predict_cli, test_cycle, test_measured_validate,
test_batch_run) and by ``tests/test_examples.py``. README's three-line Python use is run
as written too.
"""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import click
import pytest

from sitstand.cli import cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RUN = {"predict", "inverse-dynamics", "segment", "model", "derive"}
"""Sub-commands run as written; of predict the first line only (the unaided preset, ~3 s,
whose trajectory.csv a later command reads; the others solve the same way)."""
INPUTS = {"--motion", "--spec", "--subject", "--forces"}
"""Options that name an input file."""


def readme_commands() -> list[list[str]]:
    """Each ``sitstand`` line of README's shell code blocks, comments dropped."""
    blocks = re.findall(r"^```([a-z]*)\n(.*?)^```", README.read_text(), re.S | re.M)
    lines = [ln for lang, body in blocks if lang in ("", "sh", "bash", "console")
             for ln in body.splitlines()]
    return [shlex.split(ln, comments=True) for ln in lines if ln.startswith("sitstand ")]


COMMANDS = readme_commands()


def resolve(args: list[str]) -> tuple[click.Command, list[str], list[str]]:
    """(the sub-command, its name path, its own arguments) of ``sitstand ARGS``."""
    command: click.Command = cli
    path: list[str] = []
    rest = list(args)
    while isinstance(command, click.Group):
        name = rest.pop(0)
        found = command.get_command(click.Context(command), name)
        assert found is not None, f"no command {' '.join([*path, name])}"
        command, path = found, [*path, name]
    return command, path, rest


def test_readme_lists_every_command() -> None:
    listed = {tuple(resolve(c[1:])[1][:1]) for c in COMMANDS}
    every = {(name,) for name in cli.list_commands(click.Context(cli))}
    assert every - listed == set(), "commands missing from README's list"


@pytest.mark.parametrize("command", COMMANDS, ids=[" ".join(c[1:4]) for c in COMMANDS])
def test_each_command_parses_and_its_files_exist(command: list[str]) -> None:
    sub, path, rest = resolve(command[1:])
    sub.make_context(" ".join(["sitstand", *path]), list(rest))  # UsageError if not
    written = set()  # files earlier README commands write (--out folders)
    for earlier in COMMANDS[: COMMANDS.index(command)]:
        if "--out" in earlier:
            written.add(earlier[earlier.index("--out") + 1])
    names = [rest[i + 1] for i, a in enumerate(rest[:-1]) if a in INPUTS]
    if path == ["segment"]:
        names.append(rest[0])
    for name in names:
        made = any(name.startswith(folder + "/") for folder in written)
        assert made or (ROOT / name).is_file(), f"{' '.join(command)}: {name} does not exist"


def test_the_cheap_commands_run_as_written(tmp_path: Path) -> None:
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    ran = []
    for command in COMMANDS:
        name = resolve(command[1:])[1][0]
        if name not in RUN or (name == "predict" and "predict" in ran):
            continue
        done = subprocess.run([sys.executable, "-c", "from sitstand.cli import main; main()",
                               *command[1:]], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, f"{' '.join(command)}\n{done.stderr}"
        ran.append(command[1])
    assert set(ran) == RUN
    assert (tmp_path / "out" / "unaided" / "report.html").is_file()
    assert (tmp_path / "torques.csv").is_file() and (tmp_path / "tau.csv").is_file()


def python_blocks() -> list[str]:
    return [body for lang, body in re.findall(r"^```([a-z]*)\n(.*?)^```", README.read_text(),
                                              re.S | re.M) if lang == "python"]


def test_the_three_line_python_use_runs_as_written(tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """README's first Python block, as written (the others are parsed here, and their
    calls run by tests/test_api.py and the examples)."""
    blocks = python_blocks()
    for block in blocks:
        compile(block, "README.md", "exec")
    first = blocks[0]
    assert len(first.strip().splitlines()) == 3 and first.startswith("import sitstand as ss")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(first, "README.md", "exec"), namespace)
    assert (tmp_path / "out" / "from-python" / "report.html").is_file()
    assert namespace["rise"].summary["subject"]["mass_kg"] == 82.0  # type: ignore[attr-defined]
