"""Find the rises in a sit–stand–sit recording, their seat-off, end and phases.

The study (Ch. 3.1, after its ref. [9]) divides a rise into three phases: (1) the trunk
swings forward while the chair still carries the weight, ending at seat-off; (2) a
transition in which the chair's force falls and the weight moves onto the feet, ending
with the spike of the vertical ground reaction; (3) lifting the body to standing.

Events, per rise, from the hip joint centre's height ``y(t)`` (from the pelvis pose:
:func:`~sitstand.measured.mapping.recorded_hip_height`; ``pelvis_ty`` alone if there is
no tilt; forward kinematics of the mapped angles if there is no pelvis translation) and
its velocity ``v`` from a smoothing spline (``cutoff_hz``, see
:func:`~sitstand.measured.inverse.smoothing_lambda`):

* **a rise** is an upward passage of ``y`` from below 20 % to above 80 % of the way
  from the seated level (5th percentile of y) to the standing level (95th percentile).
  Sit-downs pass the other way and are never counted. A total excursion under 0.10 m
  means no rise at all (InputError);
* **seat-off**: with a chair force plate, the first instant its vertical force falls
  below ``max(20 N, 5 % of body weight)``; with foot plates only, the instant of the peak
  vertical foot force (a common proxy); without plates, going back from the rise's
  peak upward hip velocity ``v_peak``, the first instant ``v`` exceeds
  ``seat_off_fraction`` (20 %) of it — the hip centre sits on the chair until the body
  leaves it;
* **start**: onset of the forward trunk swing — going back from the fastest forward
  trunk rotation between the end of the previous sit-down and seat-off, the instant its
  angular velocity falls below 10 % of that peak; never before the previous landing
  (the last instant before seat-off at which the hip still descended faster than 20 % of
  ``v_peak``) nor before the recording (then ``truncated`` is set);
* **end**: after ``v_peak``, the first instant ``v`` falls below 5 % of ``v_peak``;
* **end of phase 2**: the peak of the vertical foot force between seat-off and end when
  there are plates, else the maximum of ankle dorsiflexion (the end of "momentum
  transfer" in Schenkman's four-phase description) or, without an ankle angle, the
  instant of ``v_peak``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import make_smoothing_spline

from sitstand.errors import InputError
from sitstand.io.opensim_files import (
    GroundReaction,
    TimeSeries,
    coordinates_in_si,
    read_ground_reactions,
    read_storage,
)
from sitstand.measured.inverse import smoothing_lambda
from sitstand.measured.mapping import recorded_hip_height

MIN_EXCURSION_M = 0.10
CHAIR_WORDS = ("chair", "seat", "stool")


@dataclass(frozen=True)
class Rise:
    """One rise; times in s from the recording's time origin.

    Attributes:
        start_s: onset of the forward trunk swing (phase 1 begins).
        seat_off_s: the body leaves the chair (phase 2 begins).
        phase2_end_s: end of the weight transfer (phase 3 begins).
        end_s: standing reached (hip centre stops rising).
        peak_velocity_s, peak_velocity_m_s: fastest upward hip velocity, when and how fast.
        seat_off_source: "chair force", "foot force peak" or "hip vertical velocity".
        truncated: the rise's start lies at the beginning of the recording.
    """

    start_s: float
    seat_off_s: float
    phase2_end_s: float
    end_s: float
    peak_velocity_s: float
    peak_velocity_m_s: float
    seat_off_source: str
    truncated: bool = False

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["duration_s"] = self.duration_s
        return d


@dataclass(frozen=True)
class SegmentSettings:
    """Thresholds of the event rules (see the module docstring)."""

    cutoff_hz: float = 6.0
    seat_off_fraction: float = 0.20
    end_fraction: float = 0.05
    onset_fraction: float = 0.10
    low_level: float = 0.20
    high_level: float = 0.80


def _smooth_derivative(time: np.ndarray, y: np.ndarray, cutoff_hz: float) -> np.ndarray:
    dt = float(np.median(np.diff(time)))
    spline = make_smoothing_spline(time, y, lam=smoothing_lambda(cutoff_hz, dt))
    return spline.derivative(1)(time)


def _upward_passages(y: np.ndarray, low: float, high: float) -> list[tuple[int, int]]:
    """(last index below ``low``, first index above ``high``) of each upward passage."""
    passages, last_low = [], None
    for k, value in enumerate(y):
        if value < low:
            last_low = k
        elif value > high and last_low is not None:
            passages.append((last_low, k))
            last_low = None
    return passages


def find_rises(
    time: np.ndarray,
    hip_y: np.ndarray,
    *,
    trunk_angle: np.ndarray | None = None,
    ankle_angle: np.ndarray | None = None,
    chair_force_y: np.ndarray | None = None,
    feet_force_y: np.ndarray | None = None,
    body_weight_n: float | None = None,
    settings: SegmentSettings | None = None,
    source: str = "recording",
) -> list[Rise]:
    """Rises in sampled signals (all (N,) on ``time``); rules in the module docstring.

    Args:
        hip_y: hip centre height, m. trunk_angle: trunk inclination, rad (forward swing
            = decreasing). ankle_angle: dorsiflexion, rad. chair_force_y, feet_force_y:
            vertical forces on the body, N. body_weight_n: for the chair threshold
            (default: the median of chair + feet force while the chair is loaded).

    Raises:
        InputError("<source>: no rise found ...") when there is none.
    """
    st = settings or SegmentSettings()
    t = np.asarray(time, dtype=float)
    y = np.asarray(hip_y, dtype=float)
    if t.size < 10:
        raise InputError(f"{source}: too few samples ({t.size}) to find a rise")
    if not np.all(np.isfinite(y)):
        raise InputError(f"{source}: the hip height has non-finite samples")
    v = _smooth_derivative(t, y, st.cutoff_hz)
    w = None if trunk_angle is None else _smooth_derivative(t, trunk_angle, st.cutoff_hz)
    seated, standing = np.percentile(y, 5), np.percentile(y, 95)
    excursion = standing - seated
    if excursion < MIN_EXCURSION_M:
        raise InputError(f"{source}: no rise found (the hip centre moves only "
                         f"{excursion:.3f} m; a rise needs {MIN_EXCURSION_M} m)")
    passages = _upward_passages(y, seated + st.low_level * excursion,
                                seated + st.high_level * excursion)
    if not passages:
        raise InputError(f"{source}: no rise found (the hip centre never passes upward from "
                         "the seated to the standing level)")
    weight = body_weight_n
    if chair_force_y is not None and weight is None:
        total = chair_force_y + (0.0 if feet_force_y is None else feet_force_y)
        loaded = chair_force_y > 0.2 * np.max(chair_force_y)
        weight = float(np.median(total[loaded]))
    rises, previous_end = [], 0
    n = t.size
    for lo, hi in passages:
        k_peak = lo + int(np.argmax(v[lo:hi + 1]))
        v_peak = float(v[k_peak])
        k = k_peak
        while k > previous_end and v[k] > st.seat_off_fraction * v_peak:
            k -= 1
        seat_off = k
        k = k_peak
        while k < n - 1 and v[k] > st.end_fraction * v_peak:
            k += 1
        end = k
        # The previous landing: the last clear descent before seat-off.
        descending = np.nonzero(v[previous_end:seat_off] < -st.seat_off_fraction * v_peak)[0]
        landing = previous_end + (int(descending[-1]) + 1 if descending.size else 0)
        start = landing
        if w is not None and seat_off > landing:
            k_w = landing + int(np.argmin(w[landing:seat_off + 1]))
            if w[k_w] < 0:
                k = k_w
                while k > landing and w[k] < st.onset_fraction * w[k_w]:
                    k -= 1
                start = k
        source_name = "hip vertical velocity"
        if chair_force_y is not None and weight is not None:
            threshold = max(20.0, 0.05 * weight)
            after = np.nonzero(chair_force_y[start:end + 1] < threshold)[0]
            if after.size:
                seat_off = start + int(after[0])
                source_name = "chair force"
        elif feet_force_y is not None:
            seat_off = start + int(np.argmax(feet_force_y[start:end + 1]))
            source_name = "foot force peak"
        if feet_force_y is not None and source_name == "chair force":
            phase2 = seat_off + int(np.argmax(feet_force_y[seat_off:end + 1]))
        elif ankle_angle is not None:
            phase2 = seat_off + int(np.argmax(ankle_angle[seat_off:end + 1]))
        else:
            phase2 = max(k_peak, seat_off)
        rises.append(Rise(
            start_s=float(t[start]), seat_off_s=float(t[seat_off]),
            phase2_end_s=float(t[phase2]), end_s=float(t[end]),
            peak_velocity_s=float(t[k_peak]), peak_velocity_m_s=v_peak,
            seat_off_source=source_name, truncated=bool(start == 0),
        ))
        previous_end = end
    return rises


def _resample(t_from: np.ndarray, values: np.ndarray, t_to: np.ndarray, what: str) -> np.ndarray:
    tol = 0.5 * float(np.median(np.diff(t_to)))
    if t_from[0] > t_to[0] + tol or t_from[-1] < t_to[-1] - tol:
        raise InputError(
            f"{what}: mismatched sampling: covers {t_from[0]:.3f}-{t_from[-1]:.3f} s, the "
            f"motion {t_to[0]:.3f}-{t_to[-1]:.3f} s"
        )
    return np.interp(t_to, t_from, values)


def segment_recording(
    motion: TimeSeries,
    forces: Mapping[str, GroundReaction] | None = None,
    *,
    force_time: np.ndarray | None = None,
    chair_keys: tuple[str, ...] | None = None,
    body_weight_n: float | None = None,
    settings: SegmentSettings | None = None,
    forces_source: str = "forces",
) -> list[Rise]:
    """Rises of an OpenSim coordinates recording, optionally with ground reactions.

    Args:
        motion: coordinates table (needs ``pelvis_ty``; ``pelvis_tilt``,
            ``lumbar_extension`` and ``ankle_angle_*`` are used when present).
        forces: key -> ground reaction (e.g. from
            :func:`~sitstand.io.opensim_files.read_ground_reactions`), sampled at
            ``force_time`` (default: the motion's time); resampled onto the motion.
        chair_keys: which keys are the chair (default: keys containing chair/seat/stool).
    """
    c = coordinates_in_si(motion)
    if "pelvis_ty" not in motion:
        raise InputError(f"{motion.source}: missing column 'pelvis_ty' (the pelvis height, "
                         "needed to find the rises)")
    motion.sample_interval()
    if "pelvis_tilt" in motion:
        hip_y = recorded_hip_height(motion)
        trunk = c["pelvis_tilt"] + c.get("lumbar_extension", 0.0)
    else:
        hip_y, trunk = c["pelvis_ty"], None
    ankles = [c[k] for k in ("ankle_angle_r", "ankle_angle_l") if k in c]
    ankle = np.mean(ankles, axis=0) if ankles else None
    chair_y = feet_y = None
    if forces:
        ft = motion.time if force_time is None else np.asarray(force_time, dtype=float)
        keys = chair_keys if chair_keys is not None else tuple(
            k for k in forces if any(wd in k.lower() for wd in CHAIR_WORDS))
        unknown = [k for k in keys if k not in forces]
        if unknown:
            raise InputError(f"{forces_source}: no ground reaction named {unknown[0]!r} "
                             f"(have {sorted(forces)})")
        for key, load in forces.items():
            if load.force.shape[0] != ft.size:
                raise InputError(f"{forces_source}: mismatched sampling: {load.force.shape[0]} "
                                 f"force samples for {ft.size} times")
            fy = _resample(ft, load.force[:, 1], motion.time, forces_source)
            if key in keys:
                chair_y = fy if chair_y is None else chair_y + fy
            else:
                feet_y = fy if feet_y is None else feet_y + fy
    return find_rises(motion.time, hip_y, trunk_angle=trunk, ankle_angle=ankle,
                      chair_force_y=chair_y, feet_force_y=feet_y, body_weight_n=body_weight_n,
                      settings=settings, source=motion.source)


def load_forces(path: str | Path) -> tuple[np.ndarray, dict[str, GroundReaction]]:
    """Ground reactions from an ExternalLoads ``.mot``/``.sto`` or a ``.c3d``.

    C3D plates are named ``plate1``, ``plate2``, ... and rotated from a z-up lab frame to
    the study's y-up frame (:data:`sitstand.io.c3d.Z_UP_TO_Y_UP`).

    Returns:
        ``(time (Nf,), {key: GroundReaction})``.
    """
    p = Path(path)
    if p.suffix.lower() == ".c3d":
        from sitstand.io.c3d import Z_UP_TO_Y_UP, read_c3d, rotate_points

        data = read_c3d(p)
        if not data.plates:
            raise InputError(f"{p.name}: no force platforms in the file")
        loads = {
            f"plate{i}": GroundReaction(rotate_points(Z_UP_TO_Y_UP, pl.force),
                                        rotate_points(Z_UP_TO_Y_UP, pl.cop),
                                        rotate_points(Z_UP_TO_Y_UP, pl.free_moment))
            for i, pl in enumerate(data.plates, start=1)
        }
        return data.plates[0].time, loads
    series = read_storage(p)
    loads = read_ground_reactions(series)
    if not loads:
        raise InputError(f"{p.name}: no ground reaction columns (expected "
                         "'<prefix>ground_force_vx' and the rest of each set)")
    return series.time, loads


def segment_file(
    motion_path: str | Path,
    forces_path: str | Path | None = None,
    *,
    chair_keys: tuple[str, ...] | None = None,
    settings: SegmentSettings | None = None,
) -> list[Rise]:
    """Rises of a coordinates file (``.mot``/``.sto``), with an optional forces file."""
    motion = read_storage(motion_path)
    if forces_path is None:
        return segment_recording(motion, settings=settings)
    time, loads = load_forces(forces_path)
    return segment_recording(motion, loads, force_time=time, chair_keys=chair_keys,
                             settings=settings, forces_source=Path(forces_path).name)
