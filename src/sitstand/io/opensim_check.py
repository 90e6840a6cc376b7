"""Run OpenSim on a model (and a motion) in a separate process and read back its answers.

OpenSim (the ``opensim`` package) bundles its own CasADi and must not be imported in a
process that has imported ``casadi``; sitstand's dynamics use ``casadi``.  So this module
never imports ``opensim``: it writes a job file, starts ``_opensim_worker.py`` (by file
path, with the same Python interpreter), and parses its JSON result.

Two ways to get OpenSim's inverse dynamics:

* ``motion=`` a ``.mot`` of coordinates: OpenSim's ``InverseDynamicsTool`` (no low-pass
  filter), which fits splines to the coordinates and differentiates them — the path a
  user of the GUI takes;
* ``states=`` exact ``(time, q, qd, qdd)``: OpenSim's ``InverseDynamicsSolver`` at those
  states, no splines — separates modelling differences from differentiation error;
* ``setup=`` an InverseDynamicsTool setup file (a results folder's ``id_setup.xml``), run
  as it is, from its own folder, as the GUI runs it (only its results go elsewhere).

OpenSim's inverse dynamics ignores constraint forces (its multipliers are zero); loads
that close a loop must be given as external loads.

Measured with ``tests/test_osim_export.py`` (OpenSim 4.6): the solver matches sitstand's
Newton–Euler to 5e-13 N·m; the tool on a 100 Hz ``.mot`` padded by 0.25 s beyond the
window to 1e-6 N·m (2e-5 at 50 Hz, 3e-8 at 200 Hz), but to only ~1 N·m near the ends
when the file stops where the window does (the splines' end conditions).  One call costs
about 0.3 s, mostly OpenSim's start-up.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.errors import InputError

WORKER = Path(__file__).with_name("_opensim_worker.py")
EXIT_NO_OPENSIM = 3  # the worker's status when ``import opensim`` fails


class OpenSimUnavailable(RuntimeError):
    """``opensim`` cannot be imported by the worker's interpreter."""


class OpenSimError(RuntimeError):
    """The OpenSim worker failed: the message is its one-line summary.

    Attributes:
        stderr: everything the worker printed on stderr (OpenSim's log, the traceback).
    """

    def __init__(self, message: str, stderr: str = "") -> None:
        super().__init__(message)
        self.stderr = stderr


@dataclass(frozen=True)
class GeneralisedForces:
    """A table of OpenSim's inverse-dynamics output.

    Attributes:
        time: shape (N,), s.
        labels: column names (the tool: ``<coordinate>_moment`` / ``_force``; the solver:
            the coordinate names).
        data: shape (N, n), N·m for rotational and N for translational coordinates.
    """

    time: np.ndarray
    labels: tuple[str, ...]
    data: np.ndarray

    def column(self, coordinate: str) -> np.ndarray:
        """The series of one coordinate, shape (N,), by coordinate or column name."""
        for key in (coordinate, f"{coordinate}_moment", f"{coordinate}_force"):
            if key in self.labels:
                return self.data[:, self.labels.index(key)]
        raise KeyError(f"no column for {coordinate!r} in {self.labels}")

    def columns(self, coordinates: tuple[str, ...] | list[str]) -> np.ndarray:
        """Several coordinates' series side by side, shape (N, len(coordinates))."""
        return np.column_stack([self.column(c) for c in coordinates])


@dataclass(frozen=True)
class OpenSimReport:
    """What the worker found.

    Attributes:
        version: OpenSim's version string.
        model: the model as OpenSim read it: ``gravity`` (3), ``coordinates`` (name,
            motion_type, default_value, value after assembly, range [min, max] rad or
            m, joint), ``bodies`` (name,
            mass kg, mass_center (3) m, inertia (6) kg·m² as Ixx Iyy Izz Ixy Ixz Iyz about
            the mass centre), ``constraints`` (names), ``n_q``, ``n_u``.
        tool: the InverseDynamicsTool's output, if a motion was given.
        solver: the InverseDynamicsSolver's output at exact states, if given.
        constraint_error: largest position-constraint error at those states (m), if any.
        tables: per file given in ``tables``, what OpenSim's ``TimeSeriesTable`` read:
            ``labels``, ``n_rows``, ``time_range`` (s), ``in_degrees`` (header text).
        setup_tool: the generalised forces of the ``setup`` file's tool, if given.
    """

    version: str
    model: dict[str, Any]
    tool: GeneralisedForces | None = None
    solver: GeneralisedForces | None = None
    constraint_error: float | None = None
    tables: dict[str, dict[str, Any]] = field(default_factory=dict)
    setup_tool: GeneralisedForces | None = None

    @property
    def coordinate_names(self) -> tuple[str, ...]:
        return tuple(c["name"] for c in self.model["coordinates"])

    def body(self, name: str) -> dict[str, Any]:
        """One body's entry of :attr:`model` by name."""
        for b in self.model["bodies"]:
            if b["name"] == name:
                return b
        raise KeyError(f"no body {name!r} in the OpenSim model")


def opensim_check(
    model: str | Path,
    motion: str | Path | None = None,
    external_loads: str | Path | None = None,
    states: tuple[Any, Any, Any, Any] | None = None,
    time_range: tuple[float, float] | None = None,
    tables: Sequence[str | Path] = (),
    setup: str | Path | None = None,
    python: str | None = None,
    timeout_s: float = 300.0,
) -> OpenSimReport:
    """Load a model in OpenSim (in a subprocess) and optionally run its inverse dynamics.

    Args:
        model: ``.osim`` file.
        motion: coordinates file (``.mot``/``.sto``) for the InverseDynamicsTool.
        external_loads: ExternalLoads ``.xml`` (its data file named relative to it).
        states: ``(time (N,), q, qd, qdd (N, n))`` for the InverseDynamicsSolver; columns
            in the model's coordinate order (rad, rad/s, rad/s²; m … for sliders).
        time_range: ``(t0, t1)`` s for the tool (default: the whole motion).
        tables: storage files (``.mot``/``.sto``) to read with OpenSim's
            ``TimeSeriesTable`` (reported in :attr:`OpenSimReport.tables`, keyed by the
            path as given).
        setup: an InverseDynamicsTool setup ``.xml`` to run as it is (its paths relative
            to its folder); its results are read back, not left beside it.
        python: interpreter to run the worker (default: this one).
        timeout_s: give up after this long.

    Raises:
        InputError: a named file does not exist.
        OpenSimUnavailable: the interpreter cannot import ``opensim``.
        OpenSimError: OpenSim failed (its stderr is kept in the exception).
    """
    named = [("model", model), ("motion", motion), ("external_loads", external_loads),
             ("setup", setup)]
    for label, path in named + [("table", t) for t in tables]:
        if path is not None and not Path(path).is_file():
            raise InputError(f"{path}: no such {label} file")
    table_paths = {str(Path(t).resolve()): str(t) for t in tables}
    with tempfile.TemporaryDirectory(prefix="sitstand-opensim-") as tmp:
        folder = Path(tmp)
        job: dict[str, Any] = {
            "model": str(Path(model).resolve()),
            "output": str(folder / "result.json"),
            "workdir": str(folder / "work"),
            "motion": str(Path(motion).resolve()) if motion is not None else None,
            "external_loads": str(Path(external_loads).resolve()) if external_loads else None,
            "time_range": list(time_range) if time_range is not None else None,
            "states": None,
            "tables": list(table_paths),
            "setup": str(Path(setup).resolve()) if setup is not None else None,
        }
        if states is not None:
            time, q, qd, qdd = (np.asarray(x, dtype=float) for x in states)
            q, qd, qdd = (x.reshape(time.shape[0], -1) for x in (q, qd, qdd))
            np.savez(folder / "states.npz", time=time, q=q, qd=qd, qdd=qdd)
            job["states"] = str(folder / "states.npz")
        (folder / "job.json").write_text(json.dumps(job))
        proc = subprocess.run(
            [python or sys.executable, str(WORKER), str(folder / "job.json")],
            capture_output=True, text=True, timeout=timeout_s, cwd=folder,
        )
        if proc.returncode == EXIT_NO_OPENSIM:
            raise OpenSimUnavailable(proc.stderr.strip().splitlines()[-1])
        if proc.returncode != 0:
            lines = proc.stderr.strip().splitlines() or ["(no message)"]
            summary = next((ln for ln in reversed(lines) if ln.startswith("opensim worker:")),
                           lines[-1])
            raise OpenSimError(f"OpenSim failed (status {proc.returncode}): {summary}",
                               proc.stderr)
        result = json.loads((folder / "result.json").read_text())
    solver = result.get("solver")
    return OpenSimReport(
        version=result["opensim_version"],
        model=result["model"],
        tool=_table(result.get("tool")),
        solver=_table(solver),
        constraint_error=solver.get("constraint_error") if solver else None,
        tables={table_paths[k]: v for k, v in result.get("tables", {}).items()},
        setup_tool=_table(result.get("setup_tool")),
    )


def opensim_available(python: str | None = None) -> tuple[bool, str]:
    """Whether ``opensim`` imports in a fresh interpreter, and why not if it does not."""
    proc = subprocess.run(
        [python or sys.executable, "-c", "import opensim; print(opensim.__version__)"],
        capture_output=True, text=True, timeout=120,
    )
    if proc.returncode == 0:
        return True, proc.stdout.strip()
    lines = proc.stderr.strip().splitlines()
    return False, lines[-1] if lines else f"exit status {proc.returncode}"


def _table(raw: dict[str, Any] | None) -> GeneralisedForces | None:
    if raw is None:
        return None
    return GeneralisedForces(
        time=np.asarray(raw["time"], dtype=float),
        labels=tuple(raw["labels"]),
        data=np.asarray(raw["data"], dtype=float).reshape(len(raw["time"]), len(raw["labels"])),
    )
