"""The stick figure's geometry: where every drawn point is, computed once for all frames.

The animation and the snapshot strip only draw what this module computes, so tests can
check the drawing's numbers (the head rises, the device's drawn length equals its
coordinate) without reading pixels.

Planar kinematics of the study's three links (ground frame: x forward, y up, the ankle
at the origin): the shank points at θ1 from the x axis, the thigh at θ1 + θ2, the trunk
(HAT, hip to shoulders) at θ1 + θ2 + θ3, as the DH chain has it (standing is
(π/2, 0, 0)).  The head is a disc of diameter ``head_m`` on the trunk's axis above the
shoulders.  The device runs from the shoulders to its ground point ``(x_G, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sitstand.report.run import RunResult, geometry_value, q_key, series


@dataclass(frozen=True, eq=False)
class StickFrames:
    """Drawing data of F frames; points are (F, 2) arrays in m, ground frame.

    Attributes:
        time: (F,) s, the frames' times.
        ankle, knee, hip, shoulder: joint centres.
        head_centre: centre of the head's disc; ``head_radius`` m.
        com: the centre of mass (from the trajectory's ``com_x_m``/``com_y_m``; NaN if
            absent).
        tip: the device's tip on the ground, or None without a device.
        feet_point: where the feet's ground reaction acts (the centre of pressure on the
            floor; the ankle where it is undefined).
        feet_force, tip_force: (F, 2) N, ground reactions (tip None without a device).
        arrow_m_per_N: drawing scale of the force arrows, m per N (the largest force of
            the whole run is drawn ``ARROW_MAX_M`` long).
        seat_height: m; seat_x: (front, back) edge positions of the seat, m.
        foot: (heel x, toe x), m.
        bounds: (x_min, x_max, y_min, y_max) that contain every frame, m.
    """

    time: np.ndarray
    ankle: np.ndarray
    knee: np.ndarray
    hip: np.ndarray
    shoulder: np.ndarray
    head_centre: np.ndarray
    head_radius: float
    com: np.ndarray
    tip: np.ndarray | None
    feet_point: np.ndarray
    feet_force: np.ndarray
    tip_force: np.ndarray | None
    arrow_m_per_N: float
    seat_height: float
    seat_x: tuple[float, float]
    foot: tuple[float, float]
    bounds: tuple[float, float, float, float]

    @property
    def n_frames(self) -> int:
        return int(self.time.size)

    @property
    def device_length(self) -> np.ndarray | None:
        """(F,) m: the drawn device's length, shoulders to tip."""
        if self.tip is None:
            return None
        return np.asarray(np.linalg.norm(self.shoulder - self.tip, axis=1))


ARROW_MAX_M = 0.5


def frame_times(time: np.ndarray, n_frames: int) -> np.ndarray:
    """``n_frames`` times evenly spread from the first to the last sample, s."""
    return np.linspace(float(time[0]), float(time[-1]), max(1, int(n_frames)))


def stick_frames(run: RunResult, times: np.ndarray | None = None) -> StickFrames:
    """The drawing of ``run`` at ``times`` (default: every sample).

    Series are interpolated linearly between samples (angles too: frames are close).
    """
    traj = run.trajectory
    t_all = np.asarray(traj["time_s"], dtype=float)
    t = t_all if times is None else np.asarray(times, dtype=float)

    def at(key: str) -> np.ndarray | None:
        values = series(traj, key)
        return None if values is None else np.interp(t, t_all, values)

    th1, th2, th3 = (at(q_key(j)) for j in ("ankle", "knee", "hip"))
    assert th1 is not None and th2 is not None and th3 is not None  # validated
    shank, thigh, hat = (float(run.geometry[k]) for k in ("shank_m", "thigh_m", "hat_m"))
    head = float(geometry_value(run, "head_m"))

    def unit(angle: np.ndarray) -> np.ndarray:
        return np.column_stack([np.cos(angle), np.sin(angle)])

    ankle = np.zeros((t.size, 2))
    knee = ankle + shank * unit(th1)
    hip = knee + thigh * unit(th1 + th2)
    trunk = unit(th1 + th2 + th3)
    shoulder = hip + hat * trunk
    head_centre = shoulder + 0.5 * head * trunk

    nan = np.full(t.size, np.nan)
    com = np.column_stack([_or(at("com_x_m"), nan), _or(at("com_y_m"), nan)])
    zeros = np.zeros(t.size)
    feet_force = np.column_stack([_or(at("feet_grf_x_N"), zeros), _or(at("feet_grf_y_N"), zeros)])
    cop = _or(at("cop_x_m"), zeros)
    feet_point = np.column_stack([np.where(np.isfinite(cop), cop, 0.0), zeros])

    ground_x = geometry_value(run, "device_ground_x_m")
    if ground_x is None and run.device_spec is not None:
        ground_x = float(np.asarray(run.device_spec.ground_point, dtype=float)[0])
    tip = tip_force = None
    if ground_x is not None:
        tip = np.column_stack([np.full(t.size, float(ground_x)), zeros])
        tip_force = np.column_stack([_or(at("tip_grf_x_N"), zeros), _or(at("tip_grf_y_N"), zeros)])

    # one arrow scale for the whole run (every sample, not only the frames drawn)
    forces = [np.column_stack([_or(series(traj, f"{p}_grf_x_N"), 0 * t_all),
                               _or(series(traj, f"{p}_grf_y_N"), 0 * t_all)])
              for p in ("feet", "tip")]
    largest = max(float(np.nanmax(np.linalg.norm(f, axis=1), initial=0.0)) for f in forces)
    scale = ARROW_MAX_M / largest if largest > 0 else 0.0

    # the chair: its seat under the thighs of the first pose (all samples, not frames)
    q0 = [float(np.asarray(traj[q_key(j)], dtype=float)[0]) for j in ("ankle", "knee", "hip")]
    knee0 = shank * np.array([np.cos(q0[0]), np.sin(q0[0])])
    hip0 = knee0 + thigh * np.array([np.cos(q0[0] + q0[1]), np.sin(q0[0] + q0[1])])
    seat_height = geometry_value(run, "seat_height_m")
    seat_height = float(hip0[1]) if seat_height is None else float(seat_height)
    front = float(min(hip0[0] + 0.6 * thigh, knee0[0] - 0.05))
    seat_x = (front, float(hip0[0] - 0.25))
    foot = (-float(geometry_value(run, "foot_heel_m")), float(geometry_value(run, "foot_toe_m")))

    points = [ankle, knee, hip, shoulder, head_centre + head / 2, head_centre - head / 2]
    if tip is not None:
        points.append(tip)
    xs = np.concatenate([p[:, 0] for p in points] + [np.array([*seat_x, *foot])])
    ys = np.concatenate([p[:, 1] for p in points] + [np.array([0.0, seat_height])])
    pad = 0.15
    bounds = (float(xs.min() - pad), float(xs.max() + pad), -0.1, float(ys.max() + pad))
    return StickFrames(
        time=t, ankle=ankle, knee=knee, hip=hip, shoulder=shoulder, head_centre=head_centre,
        head_radius=head / 2, com=com, tip=tip, feet_point=feet_point, feet_force=feet_force,
        tip_force=tip_force, arrow_m_per_N=scale, seat_height=seat_height, seat_x=seat_x,
        foot=foot, bounds=bounds,
    )


def _or(value: np.ndarray | None, default: np.ndarray) -> np.ndarray:
    return default if value is None else value


__all__ = ["ARROW_MAX_M", "StickFrames", "frame_times", "stick_frames"]
