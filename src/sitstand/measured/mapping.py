r"""From a full-body OpenSim coordinate set to the study's three links (θ1, θ2, θ3).

Frames. OpenSim's ground is x forward, y up, z to the subject's right; the study's ground
is x forward, y up, z out of the sagittal plane (``z = x × y``): the same axes. All angles
below are rotations about +z (counter-clockwise seen from the subject's right side),
in radians. Only the sagittal coordinates enter; list, rotation, adduction and bending
are ignored (their effect on the sagittal projection is second order).

Coordinates used (LaiArnoldModified2017 / Rajagopal 2016, as used by OpenCap), each a
rotation about the parent's z axis, zero at the model's upright reference pose:

* ``pelvis_tilt`` φp: pelvis in ground (ground_pelvis rotation1, axis z). Positive =
  posterior tilt (top of the pelvis backwards).
* ``hip_flexion_*``: femur in pelvis (axis z); positive = flexion (knee forwards).
* ``knee_angle_*``: knee flexion, positive = flexion (shank swings backwards relative to
  the thigh, i.e. a rotation of −knee about z).
* ``ankle_angle_*``: foot in shank; positive = dorsiflexion (toes up, +z).
* ``lumbar_extension``: torso in pelvis (back joint, axis z); positive = extension.

Absolute (ground) segment angles, zero when upright:

    femur  φf = φp + hip_flexion
    shank  φs = φf − knee_angle
    foot   φft = φs + ankle_angle
    torso  φt = φp + lumbar_extension

The study's angles (DH, Table 3.1): θ1 is the shank (ankle → knee) from the ground's x
axis, θ2 the knee, θ3 the hip (HAT relative to the thigh); upright = (π/2, 0, 0):

    θ1 = π/2 + φs
       = π/2 + φp + hip_flexion − knee_angle   ("chain", default: the shank's own angle)
       = π/2 + φft − ankle_angle               ("foot-flat": φft = foot_pitch, default 0)
    θ2 = knee_angle                            (exactly: (π/2+φf) − (π/2+φs))
    θ3 = α_HAT − (π/2 + φf)                    (HAT direction minus thigh direction)

where α_HAT is the direction of the HAT link from the ground's x axis. Two choices:

* ``trunk="torso"``: the HAT is the torso's long axis, α_HAT = π/2 + φt, so
  ``θ3 = lumbar_extension − hip_flexion``: pelvis tilt cancels, since θ3 is relative.
* ``trunk="hip-shoulder"`` (default): the study's HAT link runs from the hip joint
  centre to the shoulders (see :mod:`sitstand.body.human`), which in the OpenSim model
  is hip → lumbar joint (fixed in the pelvis) then lumbar joint → shoulder (fixed in
  the torso):

      w = R(φp)·(lumbar − hip)_pelvis + R(φt)·(shoulder − lumbar)_torso,
      α_HAT = atan2(w_y, w_x)

  with the generic model's offsets (:data:`LAI_ARNOLD_2017`; uniform scaling of the
  model leaves the angle unchanged). Pelvis tilt then matters: the pelvis part of the
  line leans 15.5° behind the pelvis's y axis.

Which θ1. "chain" is the shank's ground angle itself, so the heavy segments' ground
angles (θ1+θ2 for the thigh, θ1+θ2+θ3 for the HAT) come from the pelvis, which the
markers track best. "foot-flat" (θ1 from the ankle angle, assuming the foot stays flat)
routes the ankle angle's errors into every segment's ground angle: on STS1 the foot's
implied pitch wanders by −8.6° … +5.0°, and inverse dynamics of the first rise then gives
a 1040 N·m ankle torque spike at the end of the rise and a centre of pressure 1.8 m
behind the ankle, against 137 N·m and −0.16 … +0.29 m with "chain" (70 kg, 1.75 m,
6 Hz). Use "foot-flat" when the pelvis pose is not available.

``foot_pitch`` = φp + hip − knee + ankle is returned as a diagnostic: with the foot flat
and the chain's signs right it stays near a constant (on STS1: −0.2° ± 3.5°). A wrong
``pelvis_tilt`` sign would make it swing by twice the tilt (±60°).

Left and right are combined by the mean of each coordinate (``side="mean"``), or one side
is taken (``"r"``/``"l"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from sitstand.dynamics.compiled import Vectorised
from sitstand.errors import InputError
from sitstand.io.opensim_files import TimeSeries, coordinates_in_si
from sitstand.mechanism.chain import Chain
from sitstand.mechanism.kinematics import forward_kinematics

Side = Literal["mean", "r", "l"]
Theta1 = Literal["foot-flat", "chain"]
Trunk = Literal["hip-shoulder", "torso"]


@dataclass(frozen=True)
class TrunkGeometry:
    """Sagittal (x, y) offsets of the generic OpenSim model, m (only ratios matter).

    Attributes:
        hip_in_pelvis: hip joint centre in the pelvis frame.
        lumbar_in_pelvis: back (lumbar) joint in the pelvis frame.
        shoulder_in_torso: shoulder (acromial) joint in the torso frame, whose origin is
            the lumbar joint.
    """

    hip_in_pelvis: tuple[float, float]
    lumbar_in_pelvis: tuple[float, float]
    shoulder_in_torso: tuple[float, float]


# Read from LaiArnoldModified2017_poly_withArms_weldHand.osim (opencap-core): joint
# hip_l/hip_r parent offset (-0.056276, -0.07849, ∓0.07726); back (-0.1007, 0.0815, 0);
# acromial torso offset (0.003155, 0.3715, ±0.17). The same numbers as Rajagopal 2016.
LAI_ARNOLD_2017 = TrunkGeometry(
    hip_in_pelvis=(-0.056276, -0.07849),
    lumbar_in_pelvis=(-0.1007, 0.0815),
    shoulder_in_torso=(0.003155, 0.3715),
)


@dataclass(frozen=True, eq=False)
class MappedAngles:
    """The study's joint angles from a recording.

    Attributes:
        time: (N,) s.
        q: (N, 3) rad: θ1 (shank from the ground's x axis), θ2 (knee), θ3 (hip).
        foot_pitch: (N,) rad, the foot's ground pitch implied by the chain (diagnostic).
        side, theta1, trunk: the choices made.
        source: the file.
    """

    time: np.ndarray
    q: np.ndarray
    foot_pitch: np.ndarray
    side: str
    theta1: str
    trunk: str
    source: str


def _rot(angle: np.ndarray, v: tuple[float, float]) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[0] - s * v[1], s * v[0] + c * v[1]], axis=-1)


def hat_direction(
    pelvis_tilt: np.ndarray, torso: np.ndarray, geometry: TrunkGeometry = LAI_ARNOLD_2017
) -> np.ndarray:
    """α_HAT (rad from the ground's x axis) of the hip → shoulder line; see the module doc.

    Args:
        pelvis_tilt: (N,) φp, rad. torso: (N,) φt = φp + lumbar_extension, rad.
    """
    g = geometry
    a = (g.lumbar_in_pelvis[0] - g.hip_in_pelvis[0], g.lumbar_in_pelvis[1] - g.hip_in_pelvis[1])
    w = _rot(np.asarray(pelvis_tilt, float), a) + _rot(np.asarray(torso, float),
                                                       g.shoulder_in_torso)
    return np.arctan2(w[..., 1], w[..., 0])


def sagittal_columns(side: Side) -> list[str]:
    """The OpenSim coordinates the mapping needs for a side choice."""
    sides = ("r", "l") if side == "mean" else (side,)
    cols = ["pelvis_tilt", "lumbar_extension"]
    for base in ("hip_flexion", "knee_angle", "ankle_angle"):
        cols += [f"{base}_{s}" for s in sides]
    return cols


def map_to_three_links(
    series: TimeSeries,
    *,
    side: Side = "mean",
    theta1: Theta1 = "chain",
    trunk: Trunk = "hip-shoulder",
    foot_pitch_rad: float = 0.0,
    geometry: TrunkGeometry = LAI_ARNOLD_2017,
) -> MappedAngles:
    """θ1, θ2, θ3 from an OpenSim coordinates table (formulas in the module docstring).

    Raises:
        InputError naming the file and every missing coordinate column.
    """
    if side not in ("mean", "r", "l"):
        raise InputError(f"side: {side!r} is not 'mean', 'r' or 'l'")
    if theta1 not in ("foot-flat", "chain"):
        raise InputError(f"theta1: {theta1!r} is not 'foot-flat' or 'chain'")
    if trunk not in ("hip-shoulder", "torso"):
        raise InputError(f"trunk: {trunk!r} is not 'hip-shoulder' or 'torso'")
    series.require(*sagittal_columns(side))
    c = coordinates_in_si(series)
    sides = ("r", "l") if side == "mean" else (side,)

    def coord(base: str) -> np.ndarray:
        return np.mean([c[f"{base}_{s}"] for s in sides], axis=0)

    pelvis, lumbar = c["pelvis_tilt"], c["lumbar_extension"]
    hip, knee, ankle = coord("hip_flexion"), coord("knee_angle"), coord("ankle_angle")
    femur = pelvis + hip
    shank_chain = femur - knee
    foot_pitch = shank_chain + ankle
    if theta1 == "foot-flat":
        q1 = np.pi / 2 + foot_pitch_rad - ankle
    else:
        q1 = np.pi / 2 + shank_chain
    if trunk == "torso":
        q3 = lumbar - hip
    else:
        q3 = hat_direction(pelvis, pelvis + lumbar, geometry) - (np.pi / 2 + femur)
        q3 = (q3 + np.pi) % (2 * np.pi) - np.pi  # keep in (-π, π]
    q = np.column_stack([q1, knee, q3])
    return MappedAngles(series.time.copy(), q, foot_pitch, side, theta1, trunk, series.source)


def coordinates_from_three_links(
    q: np.ndarray,
    *,
    pelvis_tilt: float | np.ndarray = 0.0,
    trunk: Trunk = "hip-shoulder",
    foot_pitch_rad: float = 0.0,
    geometry: TrunkGeometry = LAI_ARNOLD_2017,
) -> dict[str, np.ndarray]:
    """OpenSim sagittal coordinates (rad, both sides equal) that map back to ``q``.

    The inverse of :func:`map_to_three_links` for either θ1 rule: the foot is put flat
    (pitch ``foot_pitch_rad``), so both rules give back ``q``. Three angles do not fix
    five coordinates, so the pelvis tilt is chosen (default 0) and the lumbar extension
    solved for. Used to write predicted motions as ``.mot`` files.

    Args:
        q: (N, 3) rad.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 3)
    n = q.shape[0]
    pelvis = np.broadcast_to(np.asarray(pelvis_tilt, dtype=float), (n,)).copy()
    knee = q[:, 1]
    ankle = np.pi / 2 + foot_pitch_rad - q[:, 0]
    shank = q[:, 0] - np.pi / 2  # φs
    femur = shank + knee
    hip = femur - pelvis
    alpha = q.sum(axis=1)  # HAT direction from the ground's x axis (θ1+θ2+θ3)
    if trunk == "torso":
        lumbar = alpha - np.pi / 2 - pelvis
    else:
        lumbar = _solve_lumbar(pelvis, alpha, geometry)
    out = {"pelvis_tilt": pelvis, "lumbar_extension": lumbar}
    for s in ("r", "l"):
        out[f"hip_flexion_{s}"] = hip.copy()
        out[f"knee_angle_{s}"] = knee.copy()
        out[f"ankle_angle_{s}"] = ankle.copy()
    return out


def _solve_lumbar(pelvis: np.ndarray, alpha: np.ndarray, g: TrunkGeometry) -> np.ndarray:
    """Lumbar extension that points the hip → shoulder line at α (closed form).

    In the pelvis frame the line is w = a + R(λ) b; it points along γ = α − φp when
    n·w = 0 with n = (−sin γ, cos γ) and (cos γ, sin γ)·w > 0. Writing n·R(λ)b as
    A cos λ + B sin λ gives λ = atan2(B, A) ± acos(−n·a / hypot(A, B)).
    """
    a = np.array([g.lumbar_in_pelvis[0] - g.hip_in_pelvis[0],
                  g.lumbar_in_pelvis[1] - g.hip_in_pelvis[1]])
    b = np.array(g.shoulder_in_torso)
    gamma = alpha - pelvis
    sg, cg = np.sin(gamma), np.cos(gamma)
    A = -sg * b[0] + cg * b[1]
    B = cg * b[0] + sg * b[1]
    rhs = -(-sg * a[0] + cg * a[1])
    R = np.hypot(A, B)
    if np.any(np.abs(rhs) > R):
        raise InputError("q: a HAT direction that the trunk geometry cannot reach")
    base, half = np.arctan2(B, A), np.arccos(rhs / R)
    best = None
    for lam in (base + half, base - half):
        lam = (lam + np.pi) % (2 * np.pi) - np.pi
        w = a[None, :] + np.column_stack([np.cos(lam) * b[0] - np.sin(lam) * b[1],
                                          np.sin(lam) * b[0] + np.cos(lam) * b[1]])
        forward = cg * w[:, 0] + sg * w[:, 1] > 0
        cand = np.where(forward, lam, np.nan)
        best = cand if best is None else np.where(np.isnan(best), cand, best)
    assert best is not None
    return best


def hip_position_function(chain: Chain) -> Vectorised:
    """Compiled forward kinematics of the hip joint centre (frame 3 origin), (N,3)->(N,3).

    Written on CasADi symbols with :func:`sitstand.mechanism.kinematics.forward_kinematics`.
    """
    q = ca.SX.sym("q", chain.n)
    frames = forward_kinematics(chain, q)
    hip_index = [j.name for j in chain.joints].index("hip")
    f = ca.Function("hip_position", [q], [frames[hip_index].p])
    return Vectorised(f)


def hip_height(chain: Chain, q: np.ndarray) -> np.ndarray:
    """(N,) m: the hip joint centre's height above the ankle for angles ``q`` (N, 3)."""
    (p,) = hip_position_function(chain)(np.asarray(q, dtype=float).reshape(-1, chain.n))
    return p[:, 1]


def recorded_hip_height(
    series: TimeSeries, *, geometry: TrunkGeometry = LAI_ARNOLD_2017, scale: float = 1.0
) -> np.ndarray:
    """(N,) m: the hip joint centre's height in the recording, from the pelvis pose.

    ``pelvis_ty + (R(φp)·hip_in_pelvis)_y · scale``: the pelvis origin's height corrected
    for the hip centre's offset in the (tilted) pelvis; ``scale`` is the model's scale
    factor (unknown here; 1 = generic model). Needs ``pelvis_ty`` and ``pelvis_tilt``.
    """
    series.require("pelvis_ty", "pelvis_tilt")
    c = coordinates_in_si(series)
    offset = _rot(c["pelvis_tilt"], geometry.hip_in_pelvis)[:, 1]
    return c["pelvis_ty"] + scale * offset
