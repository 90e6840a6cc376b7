"""OpenSim side of :mod:`sitstand.io.opensim_check`; runs in its own process.

OpenSim bundles its own CasADi, which must never share a process with the ``casadi``
package sitstand uses.  So this file imports only the standard library, NumPy and
``opensim`` — no ``sitstand`` module (the parent starts it by file path, so not even the
package's ``__init__`` runs here).

Usage: ``python _opensim_worker.py JOB.json`` where the job is::

    {"model": path, "output": path, "workdir": path,
     "motion": path | null,            # .mot/.sto of coordinates -> InverseDynamicsTool
     "external_loads": path | null,    # ExternalLoads .xml (its data file beside it)
     "time_range": [t0, t1] | null,    # for the tool (default: the whole motion)
     "setup": path | null,             # an InverseDynamicsTool setup .xml, run as it is
                                       # (from its own folder; results into workdir)
     "states": path | null,            # .npz with time (N,), q, qd, qdd (N, n_coords) in
                                       # the model's coordinate order -> ID solver, exact
     "tables": [path, ...]}            # .mot/.sto files to read with TimeSeriesTable

It writes ``output`` (JSON): the OpenSim version, the model as OpenSim sees it (gravity,
coordinates, bodies' mass / mass centre / inertia, constraints) and, when asked, the
generalised forces from the tool (``tool``: time, labels, data (N, n)) and from the
solver at the exact states (``solver``: time, labels = coordinate names, data, and
``constraint_error``: the largest position-constraint error at those states), and for
each of ``tables`` its column labels, row count, first and last time (``tables``); for a
``setup``, the generalised forces it writes (``setup_tool``: time, labels, data).
Exit status 0 on success; on failure a one-line message on stderr and status 1
(3 when ``opensim`` cannot be imported).
"""

from __future__ import annotations

import json
import os
import sys
import traceback
from pathlib import Path
from typing import Any

EXIT_NO_OPENSIM = 3


def _vec(v: Any, n: int) -> list[float]:
    return [float(v.get(i)) for i in range(n)]


def _model_info(osim: Any, model: Any, state: Any) -> dict[str, Any]:
    coords = model.getCoordinateSet()
    bodies = model.getBodySet()
    constraints = model.getConstraintSet()
    info: dict[str, Any] = {
        "name": model.getName(),
        "gravity": _vec(model.getGravity(), 3),
        "coordinates": [],
        "bodies": [],
        "constraints": [constraints.get(i).getName() for i in range(constraints.getSize())],
        "n_q": state.getNQ(),
        "n_u": state.getNU(),
    }
    for i in range(coords.getSize()):
        c = coords.get(i)
        info["coordinates"].append({
            "name": c.getName(),
            "motion_type": {1: "rotational", 2: "translational", 3: "coupled"}.get(
                int(c.getMotionType()), str(c.getMotionType())),
            "default_value": c.getDefaultValue(),
            "value": c.getValue(state),
            "range": [c.getRangeMin(), c.getRangeMax()],
            "joint": c.getJoint().getName(),
        })
    for i in range(bodies.getSize()):
        b = bodies.get(i)
        inertia = b.getInertia()
        moments, products = inertia.getMoments(), inertia.getProducts()
        info["bodies"].append({
            "name": b.getName(),
            "mass": b.getMass(),
            "mass_center": _vec(b.getMassCenter(), 3),
            "inertia": _vec(moments, 3) + _vec(products, 3),
        })
    return info


def _read_table(osim: Any, path: Path) -> dict[str, Any]:
    table = osim.TimeSeriesTable(str(path))
    labels = list(table.getColumnLabels())
    times = list(table.getIndependentColumn())
    data = [[table.getRowAtIndex(k)[j] for j in range(len(labels))] for k in range(len(times))]
    return {"time": times, "labels": labels, "data": data}


def _attach_external_loads(osim: Any, model: Any, xml: Path) -> None:
    loads = osim.ExternalLoads(str(xml), True)
    datafile = Path(loads.getDataFileName())
    if not datafile.is_absolute():
        loads.setDataFileName(str((xml.parent / datafile).resolve()))
    model.addModelComponent(loads)


def _run_tool(osim: Any, job: dict[str, Any], workdir: Path) -> dict[str, Any]:
    model = osim.Model(job["model"])
    tool = osim.InverseDynamicsTool()
    tool.setName("sitstand_check")
    tool.setModel(model)
    tool.setCoordinatesFileName(str(Path(job["motion"]).resolve()))
    # No filtering of the coordinates: the tool then fits them with splines and
    # differentiates those (the caller samples densely enough for that to be exact).
    tool.setLowpassCutoffFrequency(-1.0)
    if job.get("external_loads"):
        tool.setExternalLoadsFileName(str(Path(job["external_loads"]).resolve()))
    if job.get("time_range"):
        t0, t1 = job["time_range"]
    else:
        storage = osim.Storage(str(job["motion"]))
        t0, t1 = storage.getFirstTime(), storage.getLastTime()
    tool.setStartTime(float(t0))
    tool.setEndTime(float(t1))
    tool.setExcludedForces(osim.ArrayStr())
    tool.setResultsDir(str(workdir))
    tool.setOutputGenForceFileName("inverse_dynamics.sto")
    if not tool.run():
        raise RuntimeError("OpenSim InverseDynamicsTool.run() returned false")
    return _read_table(osim, workdir / "inverse_dynamics.sto")


def _run_setup(osim: Any, job: dict[str, Any], workdir: Path) -> dict[str, Any]:
    """Run an InverseDynamicsTool setup file as the GUI would, its results into workdir.

    Its paths are relative to its folder, so it is loaded and run from there; only the
    results directory is changed (the tool must not write into a folder it was given).
    """
    setup = Path(job["setup"]).resolve()
    here = os.getcwd()
    os.chdir(setup.parent)
    try:
        tool = osim.InverseDynamicsTool(str(setup), True)
        tool.setResultsDir(str(workdir))
        if not tool.run():
            raise RuntimeError(f"OpenSim InverseDynamicsTool.run() returned false for {setup}")
        return _read_table(osim, workdir / tool.getOutputGenForceFileName())
    finally:
        os.chdir(here)


def _mobility_indices(model: Any, state: Any) -> list[int]:
    """Index into the state's U (and udot, and the solver's output) of every coordinate.

    Found by setting one coordinate's speed at a time (the SWIG bindings do not expose
    the tree order); each coordinate must own exactly one mobility.
    """
    coords = model.getCoordinateSet()
    n_u = state.getNU()
    indices = []
    for i in range(coords.getSize()):
        state.updU().setToZero()
        coords.get(i).setSpeedValue(state, 1.0)
        u = state.getU()
        hits = [m for m in range(n_u) if u.get(m) != 0.0]
        if len(hits) != 1:
            raise RuntimeError(f"coordinate {coords.get(i).getName()} is not one mobility")
        indices.append(hits[0])
    if sorted(indices) != list(range(n_u)):
        raise RuntimeError("coordinates do not map one to one onto the mobilities")
    return indices


def _run_solver(osim: Any, job: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    model = osim.Model(job["model"])
    if job.get("external_loads"):
        _attach_external_loads(osim, model, Path(job["external_loads"]))
    state = model.initSystem()
    states = np.load(job["states"])
    time, Q, QD, QDD = (states[k] for k in ("time", "q", "qd", "qdd"))
    coords = model.getCoordinateSet()
    names = [coords.get(i).getName() for i in range(coords.getSize())]
    u_index = _mobility_indices(model, state)
    solver = osim.InverseDynamicsSolver(model)
    out = np.empty_like(Q)
    worst = 0.0
    udot = osim.Vector(state.getNU(), 0.0)
    for k in range(len(time)):
        state.setTime(float(time[k]))
        for i in range(len(names)):
            coords.get(i).setValue(state, float(Q[k, i]), False)
            coords.get(i).setSpeedValue(state, float(QD[k, i]))
            udot.set(u_index[i], float(QDD[k, i]))
        model.realizeVelocity(state)
        if state.getNQErr():
            qerr = state.getQErr()
            worst = max(worst, max(abs(qerr.get(m)) for m in range(qerr.size())))
        tau = solver.solve(state, udot)
        for i in range(len(names)):
            out[k, i] = tau.get(u_index[i])
    return {
        "time": [float(t) for t in time],
        "labels": names,
        "data": out.tolist(),
        "constraint_error": worst,
    }


def main(argv: list[str]) -> int:
    if "casadi" in sys.modules:  # never share a process with Python's casadi
        print("opensim worker: the casadi module is loaded in this process", file=sys.stderr)
        return 1
    try:
        import opensim as osim
    except Exception as exc:  # ImportError, or a broken native library
        print(f"opensim cannot be imported: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_NO_OPENSIM
    job = json.loads(Path(argv[1]).read_text())
    workdir = Path(job["workdir"])
    workdir.mkdir(parents=True, exist_ok=True)
    try:
        osim.Logger.setLevelString("warn")
        osim.Logger.removeFileSink()
    except Exception:  # older 4.x without the Logger API: log noise only
        pass
    try:
        model = osim.Model(job["model"])
        state = model.initSystem()
        result: dict[str, Any] = {
            "opensim_version": getattr(osim, "__version__", "unknown"),
            "model": _model_info(osim, model, state),
        }
        tables = {}
        for path in job.get("tables") or ():
            table = osim.TimeSeriesTable(str(path))
            times = table.getIndependentColumn()
            tables[path] = {
                "labels": list(table.getColumnLabels()),
                "n_rows": table.getNumRows(),
                "time_range": [times[0], times[len(times) - 1]] if len(times) else [],
                "in_degrees": table.getTableMetaDataAsString("inDegrees")
                if table.hasTableMetaDataKey("inDegrees") else None,
            }
        result["tables"] = tables
        if job.get("motion"):
            result["tool"] = _run_tool(osim, job, workdir)
        if job.get("setup"):
            result["setup_tool"] = _run_setup(osim, job, workdir)
        if job.get("states"):
            result["solver"] = _run_solver(osim, job)
    except Exception as exc:
        traceback.print_exc(file=sys.stderr)
        message = " ".join(str(exc).split())  # one line: OpenSim's messages span several
        print(f"opensim worker: {type(exc).__name__}: {message}", file=sys.stderr)
        return 1
    Path(job["output"]).write_text(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
