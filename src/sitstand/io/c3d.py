"""C3D files (markers, analog channels, force plates) through ``ezc3d``.

``ezc3d`` parses the binary format, applies the analog scales and offsets, and turns each
force platform's channels into the lab (global) frame: force on the subject, moment at
the platform centre, centre of pressure and free moment (``extract_forceplat_data``).
This module only wraps its output in small dataclasses and converts units to SI (the
file's POINT:UNITS and the platform's force/moment/position units).

Everything stays in the file's lab frame. Many labs are z-up; the study's frame is y-up
(x forward, y up, z out of the sagittal plane): :data:`Z_UP_TO_Y_UP` and
:func:`rotate_points` convert.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.errors import InputError
from sitstand.io.opensim_files import GroundReaction, TimeSeries
from sitstand.io.trc import UNIT_TO_M, Markers

# v_model = Z_UP_TO_Y_UP @ v_lab for a lab frame x forward, y left, z up.
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])

_FORCE_TO_N = {"N": 1.0, "kN": 1e3}
_MOMENT_TO_NM = {"Nmm": 1e-3, "N.mm": 1e-3, "Nm": 1.0, "N.m": 1.0, "Nmm ": 1e-3}


@dataclass(frozen=True, eq=False)
class ForcePlate:
    """One force platform, lab frame, SI, sampled at the analog rate.

    Attributes:
        time: (Na,) s.
        force: (Na, 3) N, force on the subject.
        moment: (Na, 3) N·m, about the platform's centre.
        cop: (Na, 3) m, centre of pressure (on the plate's surface).
        free_moment: (Na, 3) N·m, the free moment about the centre of pressure.
        corners: (4, 3) m; origin: (3,) m as stored in FORCE_PLATFORM:ORIGIN.
    """

    time: np.ndarray
    force: np.ndarray
    moment: np.ndarray
    cop: np.ndarray
    free_moment: np.ndarray
    corners: np.ndarray
    origin: np.ndarray

    def ground_reaction(self) -> GroundReaction:
        """As an OpenSim-style ground reaction (force at the CoP plus free moment)."""
        return GroundReaction(self.force, self.cop, self.free_moment)


@dataclass(frozen=True, eq=False)
class C3DData:
    """What a C3D file holds: markers (point rate), analogs and plates (analog rate)."""

    markers: Markers
    analogs: TimeSeries
    plates: tuple[ForcePlate, ...]
    source: str


def _labels(params: Any, group: str) -> list[str]:
    try:
        return [str(s).strip() for s in params[group]["LABELS"]["value"]]
    except KeyError:
        return []


def _unit(value: Any, table: dict[str, float], what: str, source: str) -> float:
    text = str(value).strip()
    if text in table:
        return table[text]
    raise InputError(f"{source}: {what} unit {text!r} not one of {sorted(table)}")


def read_c3d(path: str | Path) -> C3DData:
    """Read a C3D file (markers, analog channels, force platforms), SI units."""
    import ezc3d  # imported here: only this reader needs the compiled extension

    p = Path(path)
    source = p.name
    if not p.is_file():
        raise InputError(f"{path}: no such file")
    try:
        c = ezc3d.c3d(str(p), extract_forceplat_data=True)
    except Exception as exc:  # ezc3d raises RuntimeError/IndexError on bad files
        raise InputError(f"{source}: not a readable C3D file ({exc})") from None
    params, header = c["parameters"], c["header"]

    point_rate = float(header["points"]["frame_rate"])
    first = int(header["points"]["first_frame"])
    points = np.asarray(c["data"]["points"], dtype=float)  # (4, M, N)
    names = _labels(params, "POINT")[: points.shape[1]]
    units = "mm"
    try:
        units = str(params["POINT"]["UNITS"]["value"][0]).strip() or "mm"
    except (KeyError, IndexError):
        pass
    if units not in UNIT_TO_M:
        raise InputError(f"{source}: POINT:UNITS {units!r} not one of {sorted(UNIT_TO_M)}")
    n_frames = points.shape[2]
    t_points = (first + np.arange(n_frames)) / point_rate if point_rate > 0 else np.arange(
        n_frames, dtype=float)
    xyz = np.transpose(points[:3], (2, 1, 0)) * UNIT_TO_M[units]  # (N, M, 3)
    markers = Markers(t_points, tuple(names), xyz, point_rate, source)

    analogs = np.asarray(c["data"]["analogs"], dtype=float)  # (1, C, Na)
    analog_rate = float(header["analogs"]["frame_rate"]) if analogs.size else 0.0
    channel_names = _labels(params, "ANALOG")[: analogs.shape[1]]
    n_analog = analogs.shape[2] if analogs.ndim == 3 else 0
    t_analog = (first / point_rate if point_rate > 0 else 0.0) + (
        np.arange(n_analog) / analog_rate if analog_rate > 0 else np.arange(n_analog, dtype=float))
    analog_series = TimeSeries(t_analog, tuple(channel_names),
                               analogs[0].T if n_analog else np.zeros((0, len(channel_names))),
                               None, "ANALOG", {}, source)

    plates = []
    for pf in c["data"].get("platform", []):
        f_scale = _unit(pf["unit_force"], _FORCE_TO_N, "force", source)
        m_scale = _unit(pf["unit_moment"], _MOMENT_TO_NM, "moment", source)
        x_scale = UNIT_TO_M.get(str(pf["unit_position"]).strip())
        if x_scale is None:
            raise InputError(f"{source}: force-plate position unit {pf['unit_position']!r}")
        plates.append(ForcePlate(
            time=t_analog,
            force=np.asarray(pf["force"], dtype=float).T * f_scale,
            moment=np.asarray(pf["moment"], dtype=float).T * m_scale,
            cop=np.asarray(pf["center_of_pressure"], dtype=float).T * x_scale,
            free_moment=np.asarray(pf["Tz"], dtype=float).T * m_scale,
            corners=np.asarray(pf["corners"], dtype=float).T * x_scale,
            origin=np.asarray(pf["origin"], dtype=float).reshape(3) * x_scale,
        ))
    return C3DData(markers, analog_series, tuple(plates), source)


def rotate_points(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Apply a 3×3 rotation to points/vectors in the last axis: (..., 3) -> (..., 3)."""
    return np.asarray(x, dtype=float) @ np.asarray(R, dtype=float).T
