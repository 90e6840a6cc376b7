"""OpenSim storage files (``.mot``, ``.sto``): read, write, and ground reactions.

The format: a header of ``key=value`` lines (the first line may be a bare table name),
closed by ``endheader``; then one line of column names, the first being ``time``; then one
row of numbers per sample. Columns are tab-separated (whitespace is accepted on reading).
``inDegrees=yes`` means *rotational* values are in degrees; translations, forces and
points are always SI. Which columns are rotational is a property of the model, not of the
file, so :func:`coordinates_in_si` uses a stated naming rule that callers can override:

* translational: names ending in ``_tx``, ``_ty``, ``_tz`` (OpenSim's free-joint
  convention, e.g. ``pelvis_ty``);
* already in radians despite ``inDegrees=yes``: names ending in ``_beta``. These are the
  coupled (patellar) knee coordinates of the LaiArnold/Rajagopal models; in the OpenCap
  recording ``examples/data/STS1.mot`` they equal ``knee_angle_*`` × π/180 although the
  header says degrees (see ``examples/data/PROVENANCE.md``).

Ground reactions use OpenSim's ExternalLoads layout: per body a prefix ``P`` (``""`` for
one body, else e.g. ``"r_"``) and nine columns ``Pground_force_v{x,y,z}`` (N),
``Pground_force_p{x,y,z}`` (point of application, m) and ``Pground_torque_{x,y,z}``
(free moment, N·m), all in the ground frame.

Writing uses the shortest decimal text that reads back to the same double, so a file
written by :func:`write_storage` reads back bit-for-bit.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from html import escape  # not xml.sax.saxutils: it imports urllib.request (30 ms)
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.errors import InputError

TRANSLATIONAL_SUFFIXES = ("_tx", "_ty", "_tz")
RADIAN_SUFFIXES = ("_beta",)
_RESERVED = ("nrows", "ncolumns", "indegrees", "version")


@dataclass(frozen=True, eq=False)
class TimeSeries:
    """Named columns sampled at common times.

    Attributes:
        time: (N,) s, strictly increasing.
        names: k column names (the ``time`` column excluded), unique.
        data: (N, k) values as stored (degrees or radians per ``in_degrees``).
        in_degrees: the file's ``inDegrees`` flag; None when the file did not say.
        name: the table's name (first header line, e.g. ``Coordinates``).
        header: other ``key=value`` header entries, kept for writing back.
        source: where it came from (a path), used in error messages.
    """

    time: np.ndarray
    names: tuple[str, ...]
    data: np.ndarray
    in_degrees: bool | None = None
    name: str = ""
    header: Mapping[str, str] = field(default_factory=dict)
    source: str = "series"

    def __post_init__(self) -> None:
        time = np.asarray(self.time, dtype=float).reshape(-1)
        data = np.asarray(self.data, dtype=float)
        if data.ndim == 1 and len(self.names) == 1:
            data = data.reshape(-1, 1)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "names", tuple(self.names))
        if data.ndim != 2 or data.shape != (time.size, len(self.names)):
            raise InputError(
                f"{self.source}: data shape {data.shape} does not match "
                f"{time.size} samples x {len(self.names)} columns"
            )
        dup = sorted({n for n in self.names if self.names.count(n) > 1})
        if dup:
            raise InputError(f"{self.source}: duplicate column names {dup}")
        if time.size > 1 and not np.all(np.diff(time) > 0):
            k = int(np.argmin(np.diff(time) > 0))
            raise InputError(f"{self.source}: time not strictly increasing at row {k + 2}")

    @classmethod
    def from_columns(
        cls, time: Any, columns: Mapping[str, Any], **kwargs: Any
    ) -> TimeSeries:
        """Build from a mapping of name -> (N,) array."""
        names = tuple(columns)
        t = np.asarray(time, dtype=float).reshape(-1)
        data = np.column_stack([np.asarray(columns[n], dtype=float).reshape(-1) for n in names])
        return cls(t, names, data.reshape(t.size, len(names)), **kwargs)

    @property
    def n_samples(self) -> int:
        return int(self.time.size)

    def __contains__(self, name: object) -> bool:
        return name in self.names

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def column(self, name: str) -> np.ndarray:
        """One column, (N,), as stored."""
        self.require(name)
        return self.data[:, self.names.index(name)]

    def require(self, *names: str) -> None:
        """Raise one InputError naming every missing column."""
        missing = [n for n in names if n not in self.names]
        if missing:
            listed = ", ".join(repr(n) for n in missing)
            raise InputError(f"{self.source}: missing column{'s' if len(missing) > 1 else ''} "
                             f"{listed}")

    def as_dict(self) -> dict[str, np.ndarray]:
        return {n: self.data[:, i].copy() for i, n in enumerate(self.names)}

    def sample_interval(self, rel_tol: float = 1e-6) -> float:
        """The constant time step, s; InputError if the sampling is not uniform."""
        if self.time.size < 2:
            raise InputError(f"{self.source}: fewer than two samples")
        dt = np.diff(self.time)
        step = float(np.median(dt))
        if np.max(np.abs(dt - step)) > rel_tol * step + 1e-12:
            k = int(np.argmax(np.abs(dt - step)))
            raise InputError(
                f"{self.source}: non-uniform sampling (step {dt[k]:.6g} s at t={self.time[k]:.6g}"
                f" s, median {step:.6g} s)"
            )
        return step

    def window(self, t0: float, t1: float) -> TimeSeries:
        """Samples with t0 <= time <= t1."""
        keep = (self.time >= t0) & (self.time <= t1)
        return TimeSeries(self.time[keep], self.names, self.data[keep], self.in_degrees,
                          self.name, dict(self.header), self.source)


# ---------------------------------------------------------------- reading


def _parse_header(lines: list[str], source: str) -> tuple[str, dict[str, str], int]:
    """Table name, key=value entries (keys as written), index of the endheader line."""
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise InputError(f"{source}: no 'endheader' line (not an OpenSim .mot/.sto file)")
    name, entries = "", {}
    for i, raw in enumerate(lines[:end]):
        line = raw.strip()
        if not line:
            continue
        if "=" in line:
            key, _, value = line.partition("=")
            entries[key.strip()] = value.strip()
        elif i == 0:
            name = line
        else:
            # Legacy SIMM headers: "datacolumns 5", "datarows 100", "range 0 1".
            parts = line.split()
            if parts[0].lower() in ("datacolumns", "datarows") and len(parts) == 2:
                key = "nColumns" if parts[0].lower() == "datacolumns" else "nRows"
                entries[key] = parts[1]
    return name, entries, end


def _lookup(entries: Mapping[str, str], key: str) -> str | None:
    for k, v in entries.items():
        if k.lower() == key.lower():
            return v
    return None


def read_storage(path: str | Path) -> TimeSeries:
    """Read an OpenSim ``.mot``/``.sto`` file.

    Values are returned as stored; ``in_degrees`` carries the header's flag (use
    :func:`coordinates_in_si` for radians). Raises InputError naming the file for a
    missing header end, a first column other than ``time``, rows of the wrong width,
    non-numbers, or counts that disagree with ``nRows``/``nColumns``.
    """
    p = Path(path)
    source = p.name
    from sitstand.io.inputs import read_text

    lines = read_text(p, str(path)).splitlines()
    name, entries, end = _parse_header(lines, source)
    body = [(i, ln) for i, ln in enumerate(lines[end + 1:], start=end + 2) if ln.strip()]
    if not body:
        raise InputError(f"{source}: no column-name line after 'endheader'")
    sep = "\t" if "\t" in body[0][1] else None
    columns = [c.strip() for c in body[0][1].strip("\r\n").split(sep)]
    if sep == "\t":
        columns = [c for c in columns if c != ""]
    if not columns or columns[0].lower() != "time":
        raise InputError(f"{source}: first column is {columns[0]!r}, expected 'time'")
    width = len(columns)
    rows = np.empty((len(body) - 1, width))
    for r, (lineno, line) in enumerate(body[1:]):
        fields = line.split()
        if len(fields) != width:
            raise InputError(f"{source}: line {lineno} has {len(fields)} values, "
                             f"expected {width} (one per column)")
        try:
            rows[r] = [float(f) for f in fields]
        except ValueError:
            bad = next(f for f in fields if not _is_float(f))
            raise InputError(f"{source}: line {lineno}: {bad!r} is not a number") from None
        if not np.all(np.isfinite(rows[r])):
            bad = next(f for f, v in zip(fields, rows[r], strict=True) if not math.isfinite(v))
            raise InputError(f"{source}: line {lineno}: {bad!r} is not a finite number")
    n_rows, n_cols = _lookup(entries, "nRows"), _lookup(entries, "nColumns")
    if n_rows is not None and n_rows.isdigit() and int(n_rows) != rows.shape[0]:
        raise InputError(f"{source}: header says nRows={n_rows} but there are "
                         f"{rows.shape[0]} data rows")
    if n_cols is not None and n_cols.isdigit() and int(n_cols) != width:
        raise InputError(f"{source}: header says nColumns={n_cols} but there are "
                         f"{width} columns")
    flag = _lookup(entries, "inDegrees")
    in_degrees = None if flag is None else flag.strip().lower() in ("yes", "true", "1")
    extra = {k: v for k, v in entries.items() if k.lower() not in _RESERVED}
    return TimeSeries(rows[:, 0], tuple(columns[1:]), rows[:, 1:], in_degrees, name, extra,
                      source)


read_mot = read_storage
read_sto = read_storage


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------- writing


def _fmt(value: float) -> str:
    # repr() of a Python float is the shortest text that reads back to the same double.
    return repr(float(value))


def write_storage(
    path: str | Path,
    series: TimeSeries,
    *,
    name: str | None = None,
    in_degrees: bool | None = None,
) -> Path:
    """Write ``series`` as an OpenSim storage file, values exactly as held.

    Args:
        path: ``.mot`` or ``.sto`` target.
        series: the table; its ``in_degrees`` (or the override) sets the header flag
            (``no`` when neither says).
        name: table name for the first header line (default: the series' name, else
            ``"Coordinates"`` for .mot and ``"Storage"`` otherwise).
    """
    p = Path(path)
    flag = series.in_degrees if in_degrees is None else in_degrees
    title = name or series.name or ("Coordinates" if p.suffix.lower() == ".mot" else "Storage")
    header = [
        title,
        "version=1",
        f"nRows={series.n_samples}",
        f"nColumns={len(series.names) + 1}",
        f"inDegrees={'yes' if flag else 'no'}",
    ]
    header += [f"{k}={v}" for k, v in series.header.items() if k.lower() not in _RESERVED]
    out = header + ["endheader", "\t".join(("time", *series.names))]
    table = np.column_stack([series.time, series.data])
    out += ["\t".join(_fmt(v) for v in row) for row in table]
    p.write_text("\n".join(out) + "\n", encoding="utf-8")
    return p


def _is_translational(name: str, translational: Iterable[str] | None) -> bool:
    if translational is not None:
        return name in set(translational)
    return name.endswith(TRANSLATIONAL_SUFFIXES)


def write_coordinates(
    path: str | Path,
    time: Any,
    coordinates: Mapping[str, Any],
    *,
    translational: Iterable[str] | None = None,
) -> TimeSeries:
    """Write model coordinates given in SI as a ``.mot`` in degrees (``inDegrees=yes``).

    Args:
        time: (N,) s.
        coordinates: name -> (N,) values; rotational ones in rad, translational in m.
        translational: names not to convert (default: names ending in _tx/_ty/_tz).

    Returns:
        the series as written (degrees).
    """
    cols = {
        n: (np.asarray(v, dtype=float) if _is_translational(n, translational)
            else np.degrees(np.asarray(v, dtype=float)))
        for n, v in coordinates.items()
    }
    series = TimeSeries.from_columns(time, cols, in_degrees=True, name="Coordinates",
                                     source=str(path))
    write_storage(path, series)
    return series


def coordinates_in_si(
    series: TimeSeries,
    *,
    translational: Iterable[str] | None = None,
    already_radians: Iterable[str] | None = None,
) -> dict[str, np.ndarray]:
    """All columns with rotational ones in radians (see the module docstring's rules).

    Args:
        translational: names left as they are (default: names ending _tx/_ty/_tz).
        already_radians: rotational names whose values are radians whatever the header
            says (default: names ending ``_beta``).
    """
    cols = series.as_dict()
    if not series.in_degrees:
        return cols
    rad = None if already_radians is None else set(already_radians)
    for n in cols:
        if _is_translational(n, translational):
            continue
        if (n in rad) if rad is not None else n.endswith(RADIAN_SUFFIXES):
            continue
        cols[n] = np.radians(cols[n])
    return cols


# ---------------------------------------------------------------- ground reactions


@dataclass(frozen=True, eq=False)
class GroundReaction:
    """One body's ground reaction, ground frame.

    Attributes:
        force: (N, 3) N, acting on the body.
        point: (N, 3) m, point of application (centre of pressure).
        torque: (N, 3) N·m, free moment about that point.
    """

    force: np.ndarray
    point: np.ndarray
    torque: np.ndarray

    def __post_init__(self) -> None:
        f = np.asarray(self.force, dtype=float)
        shape = f.shape
        for key in ("force", "point", "torque"):
            arr = np.asarray(getattr(self, key), dtype=float)
            if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape != shape:
                raise InputError(f"ground reaction {key}: shape {arr.shape}, expected (N, 3) "
                                 f"like force {shape}")
            object.__setattr__(self, key, arr)


_AXES = ("x", "y", "z")


def external_load_columns(prefix: str) -> list[str]:
    """The nine column names of one body: force v, point p, torque, each x, y, z."""
    return ([f"{prefix}ground_force_v{a}" for a in _AXES]
            + [f"{prefix}ground_force_p{a}" for a in _AXES]
            + [f"{prefix}ground_torque_{a}" for a in _AXES])


def _prefix(key: str) -> str:
    return "" if key == "" else (key if key.endswith("_") else key + "_")


def write_external_loads(
    path: str | Path, time: Any, loads: Mapping[str, GroundReaction]
) -> TimeSeries:
    """Write ground reactions in OpenSim's ExternalLoads data layout (``.mot``).

    Args:
        time: (N,) s.
        loads: key -> reaction; the key becomes the column prefix (``""`` -> no prefix,
            ``"r"`` -> ``r_ground_force_vx`` ...).

    Returns:
        the series as written (SI, ``inDegrees=no``).
    """
    cols: dict[str, np.ndarray] = {}
    for key, load in loads.items():
        names = external_load_columns(_prefix(key))
        values = np.column_stack([load.force, load.point, load.torque])
        for i, n in enumerate(names):
            cols[n] = values[:, i]
    series = TimeSeries.from_columns(time, cols, in_degrees=False, name="ExternalLoads",
                                     source=str(path))
    write_storage(path, series)
    return series


def read_ground_reactions(series: TimeSeries) -> dict[str, GroundReaction]:
    """Find every ``*ground_force_vx`` set in a table; key = prefix without the ``_``.

    Raises InputError naming the missing columns of an incomplete set.
    """
    found: dict[str, GroundReaction] = {}
    for n in series.names:
        m = re.fullmatch(r"(.*)ground_force_vx", n)
        if not m:
            continue
        prefix = m.group(1)
        names = external_load_columns(prefix)
        series.require(*names)
        values = np.column_stack([series.column(c) for c in names])
        found[prefix.rstrip("_")] = GroundReaction(values[:, 0:3], values[:, 3:6], values[:, 6:9])
    return found


def write_external_loads_xml(
    path: str | Path, data_file: str, bodies: Mapping[str, str], name: str = "externalloads"
) -> Path:
    """Write the ExternalLoads ``.xml`` that applies a file's reactions to model bodies.

    Args:
        data_file: the ``.mot`` written by :func:`write_external_loads` (as referenced
            from the XML, usually a bare file name).
        bodies: prefix key (as given to :func:`write_external_loads`) -> body name in the
            model (e.g. ``{"r": "calcn_r", "l": "calcn_l"}``).
    """
    forces = []
    for key, body in bodies.items():
        pre = _prefix(key)
        label = escape(key or "ground")
        forces.append(
            f'\t\t\t\t<ExternalForce name="{label}">\n'
            f"\t\t\t\t\t<applied_to_body>{escape(body)}</applied_to_body>\n"
            "\t\t\t\t\t<force_expressed_in_body>ground</force_expressed_in_body>\n"
            "\t\t\t\t\t<point_expressed_in_body>ground</point_expressed_in_body>\n"
            f"\t\t\t\t\t<force_identifier>{pre}ground_force_v</force_identifier>\n"
            f"\t\t\t\t\t<point_identifier>{pre}ground_force_p</point_identifier>\n"
            f"\t\t\t\t\t<torque_identifier>{pre}ground_torque_</torque_identifier>\n"
            f"\t\t\t\t\t<data_source_name>{escape(data_file)}</data_source_name>\n"
            "\t\t\t\t</ExternalForce>\n"
        )
    text = (
        '<?xml version="1.0" encoding="UTF-8" ?>\n<OpenSimDocument Version="40000">\n'
        f'\t<ExternalLoads name="{escape(name)}">\n\t\t<objects>\n'
        + "".join(forces)
        + "\t\t</objects>\n\t\t<groups />\n"
        f"\t\t<datafile>{escape(data_file)}</datafile>\n"
        "\t</ExternalLoads>\n</OpenSimDocument>\n"
    )
    p = Path(path)
    p.write_text(text, encoding="utf-8")
    return p
