"""The command line never destroys what sitstand did not write, refuses a second run for
the same --out, and turns OS errors (exit 2), SIGINT (exit 130) and SIGKILL into nothing
left behind."""

from __future__ import annotations

import errno
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

import pytest

from sitstand.io.results_folder import MARKER, claim

SITSTAND = [sys.executable, "-c", "from sitstand.cli import main; main()"]
QUICK = ["--starts", "1", "--frames", "2"]
BUSY = "another sitstand run is writing this folder"


def run(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None
        ) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SITSTAND, *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd, env=env)


def one_line_error(result: subprocess.CompletedProcess[str], code: int = 2) -> str:
    assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.fixture(autouse=True)
def _sigint_handler():
    """``main`` in this process installs its SIGINT handler: put pytest's back after."""
    from sitstand.io import interrupt

    before = signal.getsignal(signal.SIGINT)
    yield
    signal.signal(signal.SIGINT, before)
    interrupt.reset()


def listing(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.fixture
def here(tmp_path: Path) -> Path:
    """A working directory holding a user's files, inside a home directory."""
    folder = tmp_path / "home" / "work"
    folder.mkdir(parents=True)
    (folder / "thesis.docx").write_text("a user's document")
    (folder / "data").mkdir()
    (folder / "data" / "rise.csv").write_text("t,q\n")
    return folder


@pytest.mark.parametrize("out, reason", [
    ("", "empty path"),
    (".", "is the current folder"),
    ("..", "is the home folder"),
    ("../..", "is a parent of the current folder"),
    ("/", "is the root folder"),
    ("~", "is the home folder"),
])
def test_dangerous_out_folders_are_refused(here: Path, out: str, reason: str) -> None:
    refused_before_any_work(here, ["predict"], out, reason)


@pytest.mark.parametrize("command", [
    ["compare"], ["design"], ["cycle"], ["demo"],
    ["validate", "--motion", "no-such.mot", "--mass", "70", "--height", "1.75"],
    ["sweep", "--spec", "no-such.toml"],
])
def test_every_writer_refuses_them(here: Path, command: list[str]) -> None:
    if command[0] == "sweep":  # sweep reads its spec first, and has no --overwrite
        (here / "s.toml").write_text('scenario = "unaided"\nsampling = "grid"\n[[vary]]\n'
                                     'key = "subject.mass_kg"\nvalues = [60.0, 80.0]\n')
        command = ["sweep", "--spec", "s.toml"]
    refused_before_any_work(here, command, ".", "is the current folder")


def refused_before_any_work(here: Path, command: list[str], out: str, reason: str) -> None:
    import os

    home = here.parent
    real = Path.home()  # caches stay where they are (matplotlib's, fontconfig's)
    env = {"XDG_CACHE_HOME": str(real / ".cache"), "XDG_CONFIG_HOME": str(real / ".config"),
           "MPLCONFIGDIR": str(real / ".config" / "matplotlib"), **os.environ,
           "HOME": str(home)}
    target = str(home) if out == "~" else out  # the shell expands ~
    flags = [] if command[0] == "sweep" else ["--overwrite"]
    result = run(*command, "--out", target, *flags, cwd=here, env=env)
    assert reason in one_line_error(result)
    assert listing(here) == sorted(["data", "thesis.docx", *(["s.toml"] * (command[0] == "sweep"))])
    assert listing(home) == ["work"] and listing(here / "data") == ["rise.csv"]


def test_overwrite_refuses_a_users_folder_before_solving(here: Path) -> None:
    start = time.monotonic()
    result = run("predict", *QUICK, "--out", "data", "--overwrite", cwd=here)
    line = one_line_error(result)
    assert line.startswith("error: data: not a folder sitstand wrote") and "rise.csv" in line
    assert time.monotonic() - start < 30
    assert (here / "data" / "rise.csv").read_text() == "t,q\n"


def test_demo_deletes_nothing_without_overwrite(here: Path) -> None:
    line = one_line_error(run("demo", "--out", "data", cwd=here))
    assert "folder exists (use --overwrite" in line
    line = one_line_error(run("demo", "--out", "data", "--overwrite", cwd=here))
    assert "not a folder sitstand wrote" in line
    assert listing(here / "data") == ["rise.csv"]


def test_overwrite_replaces_what_sitstand_wrote_but_not_a_file_added_to_it(
        tmp_path: Path) -> None:
    out = tmp_path / "p"
    assert run("predict", *QUICK, "--out", str(out)).returncode == 0
    marker = json.loads((out / MARKER).read_text())
    assert marker["command"] == "predict" and "summary.json" in marker["files"]
    first = (out / "summary.json").stat().st_mtime_ns
    assert run("predict", *QUICK, "--out", str(out), "--overwrite").returncode == 0
    assert (out / "summary.json").stat().st_mtime_ns != first
    (out / "my-notes.txt").write_text("mine")
    line = one_line_error(run("predict", *QUICK, "--out", str(out), "--overwrite"))
    assert "holds files sitstand did not write (my-notes.txt)" in line
    assert (out / "my-notes.txt").read_text() == "mine"
    assert listing(tmp_path) == ["p"]


def test_a_second_run_for_a_claimed_folder_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "new"
    with claim(out):  # as a first run does, from before its solve to the swap
        line = one_line_error(run("predict", *QUICK, "--out", str(out)))
        assert line == f"error: {out}: {BUSY}"
    assert listing(tmp_path) == []


def start(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen([*SITSTAND, *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for(proc: subprocess.Popen[str], text: str, timeout: float = 120) -> list[str]:
    """Read the process's stderr until a line starting with '… <text>'."""
    seen: list[str] = []
    deadline = time.monotonic() + timeout
    stream: IO[str] | None = proc.stderr
    assert stream is not None
    while time.monotonic() < deadline:
        line = stream.readline()
        if not line:
            break
        seen.append(line.strip())
        if line.startswith(f"… {text}"):
            return seen
    raise AssertionError(f"never saw {text!r}: {seen}")


def test_two_runs_at_once_for_the_same_folder(tmp_path: Path) -> None:
    out = tmp_path / "same"
    first = start("predict", "--scenario", "aided", "--frames", "2", "--out", str(out))
    try:
        wait_for(first, "aided: built")  # claimed, now solving for seconds
        second = run("predict", "--scenario", "aided", "--frames", "2", "--out", str(out),
                     "--overwrite")
        assert one_line_error(second) == f"error: {out}: {BUSY}"
        _, err = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
    assert first.returncode == 0, err
    assert (out / "report.html").is_file() and listing(tmp_path) == ["same"]


@pytest.mark.parametrize("when", ["aided: built", "animations"])
def test_sigint_exits_130_and_leaves_nothing(tmp_path: Path, when: str) -> None:
    out = tmp_path / "x"
    proc = start("predict", "--scenario", "aided", "--frames", "20", "--out", str(out))
    try:
        wait_for(proc, when)
        if when.endswith("built"):
            time.sleep(0.5)  # inside the solve (where CasADi swallows KeyboardInterrupt)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err
    assert listing(tmp_path) == []  # no folder, no .x.partial-*, no .x.lock


@pytest.mark.parametrize("when", ["aided: built", "animations"])
def test_sigkill_leaves_no_half_folder_and_the_next_run_succeeds(tmp_path: Path,
                                                                 when: str) -> None:
    out = tmp_path / "x"
    proc = start("predict", "--scenario", "aided", "--frames", "20", "--out", str(out))
    try:
        wait_for(proc, when)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert not out.exists()  # never half-written under its name
    again = run("predict", *QUICK, "--out", str(out))  # not refused: the lock died with it
    assert again.returncode == 0, again.stderr
    assert (out / "report.html").is_file() and not (tmp_path / ".x.lock").exists()


def test_disk_full_is_one_line_exit_2_and_nothing_left(tmp_path: Path, monkeypatch,
                                                       capsys) -> None:
    import sitstand.report.folder as folder
    from sitstand.cli import main

    def full(path, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(folder, "write_json", full)
    out = tmp_path / "deep" / "p"
    with pytest.raises(SystemExit) as exit_:
        main(["predict", *QUICK, "--quiet", "--out", str(out)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out}: cannot write the results folder (No space left on device)"]
    assert listing(tmp_path) == []


def test_sweep_on_a_read_only_or_foreign_folder(tmp_path: Path, monkeypatch, capsys) -> None:
    import sitstand.batch.run as batch_run
    from sitstand.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text('scenario = "unaided"\nsampling = "grid"\n[[vary]]\n'
                    'key = "subject.mass_kg"\nvalues = [60.0, 80.0]\n')
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.csv").write_text("the user's")
    line = one_line_error(run("sweep", "--spec", str(spec), "--out", str(mine)))
    assert "not a sweep's folder" in line and listing(mine) == ["results.csv"]
    line = one_line_error(run("sweep", "--spec", str(spec), "--out", "/proc/sitstand-sweep"))
    assert "cannot write in" in line

    def read_only(folder, *args, **kwargs):
        raise OSError(errno.EROFS, "Read-only file system", str(folder / MARKER))

    monkeypatch.setattr(batch_run, "write_marker", read_only)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", "--spec", str(spec), "--out", str(out), "--quiet"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"error: {out / MARKER}: Read-only file system"]
    assert listing(tmp_path) == ["mine", "s.toml"]  # the new folder was removed again
