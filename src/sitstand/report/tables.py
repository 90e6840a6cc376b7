"""``trajectory.csv`` and the JSON files of a results folder.

``trajectory.csv``: one header line of column names with their units (the trajectory's
keys: ``time_s``, ``knee_q_rad``, ``knee_tau_Nm``, ``feet_grf_y_N``, ``device_length_m``
…), then one line per sample.  Columns: ``time_s``; per joint in chain order its q, q̇,
q̈ and effort; then the contract's other series in a fixed order; then any further key in
sorted order.  Numbers are written as the shortest text that reads back to the same
double (so the file reads back bit for bit); NaN as ``nan`` (e.g. the centre of pressure
where the feet carry no weight).

JSON: ``json_ready`` values, NaN/inf written as ``null``, any other object that JSON
cannot hold (a Path, an enum) as its ``str``; keys in the given order, two-space indent,
a final newline.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.report.run import JOINTS, effort_key, json_ready, q_key, rate_keys

OTHER_SERIES = (
    "feet_grf_x_N", "feet_grf_y_N", "cop_x_m", "com_x_m", "com_y_m", "device_length_m",
    "tip_grf_x_N", "tip_grf_y_N", "lambda_x_N", "lambda_y_N", "singularity_measure",
    "required_friction",
)


def column_order(trajectory: Mapping[str, Any]) -> list[str]:
    """The trajectory's keys in ``trajectory.csv`` order (see the module docstring)."""
    ordered = ["time_s"]
    for joint in JOINTS:
        ordered += [q_key(joint), *rate_keys(joint, 1), *rate_keys(joint, 2), effort_key(joint)]
    ordered += list(OTHER_SERIES)
    seen: list[str] = []
    for key in ordered:
        if key in trajectory and key not in seen:
            seen.append(key)
    return seen + sorted(k for k in trajectory if k not in seen)


def write_trajectory_csv(path: Path, trajectory: Mapping[str, Any]) -> Path:
    """Write every series of a trajectory as ``trajectory.csv``; returns the path."""
    names = column_order(trajectory)
    table = np.column_stack([np.asarray(trajectory[n], dtype=float) for n in names])
    lines = [",".join(names)]
    lines += [",".join(repr(float(v)) for v in row) for row in table]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def read_trajectory_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a ``trajectory.csv`` back: column name -> (N,) array."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    names = lines[0].split(",")
    data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]], dtype=float)
    data = data.reshape(len(lines) - 1, len(names))
    return {n: data[:, i] for i, n in enumerate(names)}


def write_json(path: Path, value: Any) -> Path:
    """Write ``value`` as JSON (NaN/inf as null); returns the path."""
    text = json.dumps(json_ready(value), indent=2, allow_nan=False, default=str)
    path.write_text(text + "\n", encoding="utf-8")
    return path


__all__ = ["OTHER_SERIES", "column_order", "read_trajectory_csv", "write_json",
           "write_trajectory_csv"]
