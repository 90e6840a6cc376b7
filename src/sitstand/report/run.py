"""One finished prediction as the report sees it: :class:`RunResult`, and reading its series.

The contract with the prediction (the lead's ``predict``/``compare``/``design``):

* ``trajectory``: equal-length 1-D arrays keyed with their units: ``time_s``; per joint j
  of ``ankle, knee, hip[, shoulder, device]``: ``{j}_q_rad`` (``device_q_m`` for the
  prismatic device), ``{j}_qd_rad_s``, ``{j}_qdd_rad_s2`` (for the device
  ``device_qd_m_s``/``device_qdd_m_s2``; the ``_rad_`` spellings are accepted too), and
  for actuated joints ``{j}_tau_Nm`` (the device: ``device_force_N``);
  ``feet_grf_x_N``, ``feet_grf_y_N``, ``cop_x_m``, ``com_x_m``, ``com_y_m``; with a
  device also ``device_length_m``, ``device_force_N``, ``tip_grf_x_N``, ``tip_grf_y_N``,
  ``lambda_x_N``, ``lambda_y_N``, ``singularity_measure``, ``required_friction``.
  Any further key is kept and written to ``trajectory.csv``.
* ``summary``: JSON-able dict (the keys of summary.json; docs/report.md).
* ``geometry``: ``shank_m``, ``thigh_m``, ``hat_m`` (required), ``head_m`` (default
  0.25), ``device_ground_x_m`` (or None), ``seat_height_m`` (None: the hip's height at
  the first sample), ``foot_heel_m``, ``foot_toe_m`` (defaults 0.05 and 0.20, m behind
  and in front of the ankle).
* ``chain``: the human's :class:`~sitstand.mechanism.chain.Chain` (``human_chain``), and
  optionally the device as a :class:`~sitstand.io.osim_model.DeviceSpec`.
* ``feet`` and ``joint_limits`` (optional, for ``model.osim``): the feet under the ankle
  (:class:`~sitstand.dynamics.ground.Feet`) and the scenario's ``(q_min, q_max)`` of the
  human joints, rad.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitstand.dynamics.ground import Feet
from sitstand.errors import InputError
from sitstand.io.osim_model import DeviceSpec, device_closure
from sitstand.mechanism.chain import Chain, EndFrame, JointType

JOINTS = ("ankle", "knee", "hip", "shoulder", "device")
"""Every joint a trajectory may hold, in chain order."""
HUMAN_JOINTS = ("ankle", "knee", "hip")
PRISMATIC = ("device",)

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
GEOMETRY_DEFAULTS: dict[str, float | None] = {
    "head_m": 0.25,
    "device_ground_x_m": None,
    "seat_height_m": None,
    "foot_heel_m": 0.05,
    "foot_toe_m": 0.20,
}
REQUIRED_GEOMETRY = ("shank_m", "thigh_m", "hat_m")


@dataclass(frozen=True, eq=False)
class RunResult:
    """A finished prediction, everything the results folder is made from.

    Attributes:
        name: the run's name (``unaided``, ``aided-spring`` …); with several runs it
            names their subfolders, so letters, digits, ``.``, ``_`` and ``-`` only.
        trajectory: name -> (N,) array, see the module docstring for the keys.
        summary: the run's ``summary.json`` content (JSON-able).
        geometry: drawing dimensions, see the module docstring.
        chain: the human's chain (joints ``ankle``, ``knee``, ``hip``; end frame at the
            shoulders), for ``model.osim``.
        device_spec: the device for ``model.osim`` (its ground point is where the tip's
            reaction is applied), or None for an unaided run.
        scenario_text: the scenario as the person wrote it (TOML), shown in the report.
        feet: the feet under the ankle (mass, centre of mass, the ankle's height above
            the floor), for ``model.osim``'s foot and where ``grf.mot`` applies the
            feet's reaction; None: massless feet with the ankle on the floor.
        joint_limits: ``(q_min, q_max)``, each shape (3,), rad: the human joints'
            ranges in ``model.osim``; None: ±2π.
        knot_times_s: the interior knots of the joint angles' splines, s (the report
            marks them on the torque plots: the torques have kinks there); empty if
            unknown.
    """

    name: str
    trajectory: Mapping[str, Any]
    summary: Mapping[str, Any]
    geometry: Mapping[str, Any]
    chain: Chain
    device_spec: DeviceSpec | None = None
    scenario_text: str = ""
    feet: Feet | None = None
    joint_limits: tuple[Any, Any] | None = None
    knot_times_s: tuple[float, ...] = ()


def q_key(joint: str) -> str:
    """The trajectory key of a joint's coordinate (rad, or m for the device)."""
    return f"{joint}_q_m" if joint in PRISMATIC else f"{joint}_q_rad"


def effort_key(joint: str) -> str:
    """The trajectory key of a joint's actuator effort (N·m, or N for the device)."""
    return "device_force_N" if joint in PRISMATIC else f"{joint}_tau_Nm"


def rate_keys(joint: str, order: int) -> tuple[str, ...]:
    """Accepted keys of a joint's first (order 1) or second (order 2) time derivative."""
    rad = ("_qd_rad_s", "_qdd_rad_s2")[order - 1]
    metre = ("_qd_m_s", "_qdd_m_s2")[order - 1]
    if joint in PRISMATIC:
        return (joint + metre, joint + rad)
    return (joint + rad,)


def joints_of(trajectory: Mapping[str, Any]) -> tuple[str, ...]:
    """The joints whose coordinate the trajectory holds, in chain order."""
    return tuple(j for j in JOINTS if q_key(j) in trajectory)


def series(trajectory: Mapping[str, Any], *keys: str) -> np.ndarray | None:
    """The first of ``keys`` present in the trajectory, as a float array, else None."""
    for key in keys:
        if key in trajectory and trajectory[key] is not None:
            return np.asarray(trajectory[key], dtype=float)
    return None


def has_device(run: RunResult) -> bool:
    """Whether the run has a device (a device coordinate, a length or a spec)."""
    t = run.trajectory
    return run.device_spec is not None or "device_q_m" in t or "device_length_m" in t


def geometry_value(run: RunResult, key: str) -> Any:
    """A geometry entry, with the documented default when it is absent."""
    value = run.geometry.get(key)
    return GEOMETRY_DEFAULTS.get(key) if value is None else value


def body_mass_kg(run: RunResult) -> float | None:
    """The subject's body mass from the summary (``subject.mass_kg``), kg, or None."""
    subject = run.summary.get("subject")
    mass = subject.get("mass_kg") if isinstance(subject, Mapping) else None
    if not isinstance(mass, int | float) or isinstance(mass, bool):
        return None
    return float(mass) if math.isfinite(mass) and mass > 0 else None


def body_weight_N(run: RunResult) -> float | None:
    """Body mass times the chain's gravity, N, or None without a body mass."""
    mass = body_mass_kg(run)
    if mass is None:
        return None
    return mass * float(np.linalg.norm(np.asarray(run.chain.gravity, dtype=float)))


def validate_run(run: RunResult) -> None:
    """Raise InputError (naming the run and the field) for a result the report cannot use."""
    label = run.name if isinstance(run.name, str) else repr(run.name)
    if not isinstance(run.name, str) or not _NAME.match(run.name):
        raise InputError(f"run {label!r}: name must be letters, digits, '.', '_' or '-'")
    t = run.trajectory
    if "time_s" not in t:
        raise InputError(f"{label}.trajectory.time_s: missing")
    time = np.asarray(t["time_s"], dtype=float)
    if time.ndim != 1 or time.size < 2:
        raise InputError(f"{label}.trajectory.time_s: needs a 1-D array of at least 2 samples")
    if not np.all(np.isfinite(time)) or not np.all(np.diff(time) > 0):
        raise InputError(f"{label}.trajectory.time_s: must be finite and strictly increasing")
    for key, value in t.items():
        if not isinstance(key, str) or not key:
            raise InputError(f"{label}.trajectory: key {key!r} is not a column name")
        arr = np.asarray(value, dtype=float) if value is not None else None
        if arr is None or arr.shape != time.shape:
            shape = None if arr is None else arr.shape
            raise InputError(f"{label}.trajectory.{key}: shape {shape}, expected {time.shape}")
    for joint in HUMAN_JOINTS:
        key = q_key(joint)
        if key not in t:
            raise InputError(f"{label}.trajectory.{key}: missing")
    for joint in joints_of(t):
        if not np.all(np.isfinite(np.asarray(t[q_key(joint)], dtype=float))):
            raise InputError(f"{label}.trajectory.{q_key(joint)}: not finite everywhere")
    for key in REQUIRED_GEOMETRY:
        value = run.geometry.get(key)
        if value is None or not (isinstance(value, int | float) and math.isfinite(value)
                                 and value > 0):
            raise InputError(f"{label}.geometry.{key}: must be a length > 0 (m), got {value!r}")
    if tuple(run.chain.joint_names[:3]) != HUMAN_JOINTS:
        raise InputError(f"{label}.chain: joints must start with {HUMAN_JOINTS}, "
                         f"got {run.chain.joint_names}")
    if run.chain.n != 3 or run.chain.end is None:
        raise InputError(f"{label}.chain: expected the human's 3-joint chain with its end frame "
                         "at the shoulders (split a human+device chain with split_device_chain)")
    if not isinstance(run.summary, Mapping):
        raise InputError(f"{label}.summary: must be a mapping")
    if run.device_spec is not None:
        _check_closure(run, label, time)


CLOSURE_TOLERANCE = 1e-6
"""How far (rad, m) the trajectory's shoulder and device coordinates may be from the loop
closure of ``model.osim`` (the optimiser closes the loop to ~1e-9)."""


def _check_closure(run: RunResult, label: str, time: np.ndarray) -> None:
    """The device's coordinates must be the DH joint variables of the model's six-bar."""
    t = run.trajectory
    present = [j for j in ("shoulder", "device") if q_key(j) in t]
    if not present:
        return
    assert run.device_spec is not None
    q_h = np.column_stack([np.asarray(t[q_key(j)], dtype=float) for j in HUMAN_JOINTS])
    closure = np.array([device_closure(run.chain, run.device_spec, row) for row in q_h])
    for joint in present:
        column = 0 if joint == "shoulder" else 1
        diff = np.asarray(t[q_key(joint)], dtype=float) - closure[:, column]
        if joint == "shoulder":
            diff = (diff + math.pi) % (2 * math.pi) - math.pi
        k = int(np.argmax(np.abs(diff)))
        if abs(diff[k]) > CLOSURE_TOLERANCE:
            raise InputError(
                f"{label}.trajectory.{q_key(joint)}: {diff[k]:.3g} from the loop closure of the "
                f"model at t={time[k]:.3g} s (expected the six-bar's DH joint variable with the "
                "tip on device_spec.ground_point)")


def split_device_chain(chain: Chain, ground_point: Any) -> tuple[Chain, DeviceSpec]:
    """The human's chain and the :class:`DeviceSpec` of a human+device six-bar chain.

    For ``sitstand.mechanism.human_device.human_device_chain`` (Table 4.1): joints
    ``ankle, knee, hip, shoulder, device``; the shoulder's fixed row becomes the human's
    end frame (the shoulders), the sleeve's and rod's links the spec's.  Inverse of
    :func:`sitstand.io.osim_model.six_bar_chain`.

    Args:
        ground_point: shape (3,), m: where the tip stands (the loop closure's ground).
    """
    names = chain.joint_names
    if names != (*HUMAN_JOINTS, "shoulder", "device"):
        raise InputError(f"{chain.name}: expected joints {HUMAN_JOINTS + ('shoulder', 'device')},"
                         f" got {names}")
    shoulder, slide = chain.joints[3], chain.joints[4]
    standard = (shoulder.type is JointType.REVOLUTE and slide.type is JointType.PRISMATIC
                and abs(float(slide.alpha) + math.pi / 2) < 1e-12
                and all(abs(float(x)) < 1e-12 for x in (slide.a, slide.d, slide.theta)))
    if not standard:
        raise InputError(f"{chain.name}: the device rows are not Table 4.1's (revolute shoulder;"
                         " prismatic device with alpha = -pi/2, a = d = theta = 0)")
    end = EndFrame(alpha=shoulder.alpha, a=shoulder.a, d=shoulder.d, theta=shoulder.theta)
    human = Chain(name=chain.name, joints=chain.joints[:3], gravity=chain.gravity, end=end)
    spec = DeviceSpec(np.asarray(ground_point, dtype=float), sleeve=shoulder.link, rod=slide.link)
    return human, spec


def json_ready(value: Any) -> Any:
    """A copy of ``value`` that ``json.dumps(allow_nan=False)`` accepts.

    NumPy scalars and arrays become Python numbers and lists; NaN and ±inf become None
    (JSON has no such numbers); tuples become lists; mapping keys become strings.
    """
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, np.bool_ | bool):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        return x if math.isfinite(x) else None
    return value


__all__ = [
    "GEOMETRY_DEFAULTS",
    "HUMAN_JOINTS",
    "JOINTS",
    "RunResult",
    "body_mass_kg",
    "body_weight_N",
    "effort_key",
    "geometry_value",
    "has_device",
    "joints_of",
    "json_ready",
    "q_key",
    "rate_keys",
    "series",
    "split_device_chain",
    "validate_run",
]
