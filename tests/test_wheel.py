"""The package as a user installs it: a wheel built by ``python -m build``, installed into a
fresh virtual environment, runs ``sitstand demo`` there.

The build reads a copy of the checkout (``pyproject.toml``, ``README.md``, ``src/``), so it
writes nothing into the checkout; it runs without build isolation (``--no-isolation``:
setuptools and wheel come from the test extra instead of a download).  The fresh venv has
no pip and no packages of its own: a ``.pth`` file adds this interpreter's site-packages
(the dependencies) to its path, which adds that directory only, not the ``.pth`` files in
it, so an editable install of the checkout there stays invisible; the wheel goes in with
``pip --python … install --no-deps --no-index``.  Everything runs from an empty temporary
folder without ``PYTHONPATH``, and the ``sitstand`` imported must be the wheel's: a
missing model file, preset or other package data fails the demo.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "sitstand"
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")

pytestmark = pytest.mark.slow


def _clean_env() -> dict[str, str]:
    """This environment without what would put the checkout or another venv on the path."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "PYTHONSTARTUP")}
    env["PYTHONNOUSERSITE"] = "1"
    return env


def _run(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    proc = subprocess.run(args, cwd=cwd, env=_clean_env(), capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{args[:4]} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def _version() -> str:
    """The source's version (``sitstand.__version__``, which pyproject.toml reads)."""
    assert "version" in tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dynamic"]
    text = (PACKAGE / "__init__.py").read_text()
    return re.search(r'^__version__ = "([^"]+)"$', text, re.M).group(1)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    pytest.importorskip("build", reason="the test extra's 'build' is not installed")
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"
    shutil.copytree(ROOT / "src", source / "src", ignore=IGNORE)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, source / name)
    _run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir",
          str(tmp / "dist"), str(source)], cwd=tmp)
    (built,) = (tmp / "dist").glob("*.whl")
    return built


def test_the_wheel_holds_every_file_of_the_package(wheel):
    assert wheel.name == f"sitstand-{_version()}-py3-none-any.whl"
    names = set(zipfile.ZipFile(wheel).namelist())
    files = {p.relative_to(PACKAGE.parent).as_posix() for p in PACKAGE.rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    data = {f for f in files if not f.endswith(".py")}
    assert {"sitstand/models/human-3r.toml", "sitstand/scenarios/presets/unaided.toml"} <= data
    assert files - names == set(), "files of src/sitstand missing from the wheel"
    entry = zipfile.ZipFile(wheel).read(f"sitstand-{_version()}.dist-info/entry_points.txt")
    assert re.search(rb"^sitstand = sitstand\.cli:main$", entry, re.M)


def test_the_wheel_installs_in_a_fresh_venv_and_runs_the_demo(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path)
    python = venv / "bin" / "python"
    own = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
               cwd=tmp_path).stdout.strip()
    deps = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    (Path(own) / "sitstand-test-dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet",
          "--no-deps", "--no-index", str(wheel)], cwd=tmp_path)

    work = tmp_path / "work"
    work.mkdir()
    where = _run([str(python), "-c", "import sitstand; print(sitstand.__file__); "
                  "print(sitstand.__version__)"], cwd=work).stdout.split()
    assert Path(where[0]).is_relative_to(Path(own)), f"imported {where[0]}, not the wheel's"
    assert where[1] == _version()

    # One start a rise: the wheel's contents are under test here, not the multistart.
    proc = _run([str(venv / "bin" / "sitstand"), "demo", "--out", "demo", "--starts", "1"],
                cwd=work)
    assert "report: demo/report.html" in proc.stdout
    out = work / "demo"
    for name in ("report.html", "comparison.json", "unaided/trajectory.csv",
                 "aided/model.osim", "aided/id_setup.xml"):
        assert (out / name).is_file(), name
