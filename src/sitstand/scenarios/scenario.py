"""Scenario files: what to predict, as validated data (TOML → dataclasses).

A scenario names the model (the open 3R human, or the human + device six-bar), the
subject, the boundary conditions, the limits, the criterion and the device. Units are
in the key names (``q_start_deg``, ``qd_start_rad_s``, ``force_max_N``); every field is
documented in ``docs/scenarios.md``. Presets are files in ``scenarios/presets/``; code
never branches on a preset's name.

Every error is an :class:`~sitstand.errors.InputError` naming the file and the dotted
key (``aided.toml: device.ground_x_m: must be a number``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import numpy as np

from sitstand.body.human import OVERRIDE_KEYS, SEGMENTS, Subject
from sitstand.errors import InputError
from sitstand.io import inputs
from sitstand.io.inputs import MAX_DURATION_S, MAX_SAMPLES, MAX_SEGMENTS, MAX_STARTS

HUMAN_JOINTS = ("ankle", "knee", "hip")
DEVICE_FORCE_MODES = ("free", "push", "spring")
FEET_MODES = ("contact", "pin")
SOLVERS = ("auto", "interior", "ipopt")
"""How a scenario's starts are solved (``Scenario.solver``)."""
DESIGN_GOALS = ("min-effort", "no-joint-higher", "within-capacity")
"""What ``sitstand design`` designs the device for (:mod:`sitstand.scenarios.goals`)."""


def check_goal(goal: Any, where: str = "--goal") -> str:
    """A design goal's name, or a one-line error naming ``where``."""
    if goal not in DESIGN_GOALS:
        raise InputError(f"{where}: unknown design goal {goal!r} (use {', '.join(DESIGN_GOALS)})")
    return str(goal)


FEET_FRICTION_MU = 0.5
"""Default shoe–floor friction coefficient: dry floors give 0.5–1.0, so 0.5 is the
cautious end; a rise needs about 0.1–0.2 unaided."""


@dataclass(frozen=True)
class Boundary:
    """Start and end of the rise for the three human angles (θ1 ankle, θ2 knee, θ3 hip).

    Attributes:
        q_start, q_end: (3,), rad.
        qd_start, qd_end: (3,), rad/s.
    """

    q_start: np.ndarray
    q_end: np.ndarray
    qd_start: np.ndarray
    qd_end: np.ndarray


@dataclass(frozen=True)
class Limits:
    """Joint ranges (rad, (3,) each), constant torque capacities (N·m, by joint name) and
    the person's strength.

    Attributes:
        capacity: hold every actuated human joint's torque within the subject's strength,
            ``−capacity_neg(θ, θ̇) ≤ τ ≤ capacity_pos(θ, θ̇)`` (:mod:`sitstand.body.strength`:
            Anderson et al. 2007, both legs, the subject's sex, age and strength factors),
            on every sample (and audited on the dense grid). Off by default: every run
            *reports* its capacity use either way.
    """

    q_min: np.ndarray
    q_max: np.ndarray
    torque_max: dict[str, float] = field(default_factory=dict)
    capacity: bool = False


@dataclass(frozen=True)
class Device:
    """The crutch-like device from the armpit (shoulder) to a point on the ground.

    Attributes:
        force: ``"free"`` — the study's literal mode, the device's force is whatever
            the optimiser likes (in sign and size) and nothing charges for it;
            ``"push"`` — an actuator that only pushes, at most ``force_max_N``;
            ``"spring"`` — the device as built: a spring force ``k (L0 − d)`` that only
            pushes, with stiffness and free length chosen with the motion (co-design).
        ground_x_m: where the tip stands, m in front of the ankle (fixed unless
            ``ground_x_range_m`` is given, in which case the optimiser chooses).
        force_max_N: upper bound of the device's push, N.
        stiffness_range_N_m, free_length_range_m: co-design bounds of the spring.
        stiffness_N_m: a fixed stiffness (an NLP parameter) instead of co-designing it.
        free_length_m: a fixed free length (an NLP parameter) instead of co-designing it
            within ``free_length_range_m``.
        friction_mu: friction coefficient of the tip (the cone |F_x| ≤ μ F_y is imposed
            in ``push`` and ``spring`` modes), dimensionless.
        sleeve_mass_kg, rod_mass_kg: the device's two parts (upper sleeve pinned at the
            armpit, lower rod sliding in it), kg.
    """

    force: Literal["free", "push", "spring"] = "push"
    ground_x_m: float = 0.35
    ground_x_range_m: tuple[float, float] | None = None
    force_max_N: float = 400.0
    stiffness_range_N_m: tuple[float, float] = (0.0, 20000.0)
    free_length_range_m: tuple[float, float] = (0.8, 2.0)
    stiffness_N_m: float | None = None
    free_length_m: float | None = None
    friction_mu: float = 0.5
    sleeve_mass_kg: float = 0.6
    rod_mass_kg: float = 0.4


ASSIST_KINDS = ("knee-spring", "knee-powered", "helper", "armrests", "grab-bar")
"""Assistance on the 3R human (``[assist] kind``; :mod:`sitstand.scenarios.model`)."""


@dataclass(frozen=True)
class Assist:
    """Help for the open 3R human that needs no loop (issue 17): a knee exoskeleton or a
    helper's lift.

    Attributes:
        kind: ``"knee-spring"`` — a torsional spring at the knee (both legs together) that
            engages once the knee flexes beyond an engagement angle: extension torque
            ``k · softplus(θ2 − θe)`` (softplus width ``SPRING_EDGE_RAD``: a smooth
            engagement), at most ``torque_max_Nm``; stiffness k and engagement θe are
            design variables within their ranges (a range of one value fixes one);
            ``"knee-powered"`` — a motor at the knee giving at each instant as much of the
            knee's torque as it can, up to ``torque_max_Nm`` (the effort-optimal use of a
            bounded torque; the person supplies the rest);
            ``"helper"`` — a helper's lift at a point of the HAT ``point_from_hip_m`` along
            it from the hip (default: a gait belt at the waist): a force of at most
            ``force_max_N`` within ``cone_half_angle_deg`` of vertical; magnitude and
            direction are piecewise linear in time through ``knots`` equally spaced knots,
            all design variables.
        stiffness_range_Nm_rad, engagement_range_deg: the spring's design ranges.
        torque_max_Nm: the exoskeleton's largest torque, both knees together, N·m.
            ``"armrests"`` / ``"grab-bar"`` — the hands on a support at
            ``support_from_hip_m`` (forward, up) from the hip joint's start position, the
            arm closing a loop from the shoulder to it until a hand-off time within
            ``handoff_range_s`` (a design variable); the hands' force through ``knots``
            knots: on armrests a push of at most ``force_max_N`` (both hands) within the
            friction cone ``friction_mu``; on a grab bar each component within
            ±``force_max_N`` (:mod:`sitstand.scenarios.arm_support`).
        force_max_N, cone_half_angle_deg, point_from_hip_m, knots: the helper's lift
            (``force_max_N`` and ``knots`` also the hands' on a support).
        support_from_hip_m, friction_mu, handoff_range_s: the armrest or bar.
    """

    kind: Literal["knee-spring", "knee-powered", "helper"]
    stiffness_range_Nm_rad: tuple[float, float] = (0.0, 200.0)
    engagement_range_deg: tuple[float, float] = (0.0, 110.0)
    torque_max_Nm: float = 40.0
    force_max_N: float = 200.0
    cone_half_angle_deg: float = 30.0
    point_from_hip_m: float = 0.10
    knots: int = 5
    support_from_hip_m: tuple[float, float] | None = None
    friction_mu: float = 0.5
    handoff_range_s: tuple[float, float] = (0.2, 1.7)


@dataclass(frozen=True)
class Scenario:
    """One prediction to make.

    Attributes:
        name: label (the preset's or the file's).
        model: ``"human"`` (the open 3R chain) or ``"human-device"`` (the six-bar).
        subject: the person.
        duration_s: T, s; when ``duration_range_s`` is set, T is free within it.
        segments: B-spline segments per angle (m; m + 3 control points).
        samples: time samples where dynamics and constraints are evaluated.
        constraint_stride: impose the signal constraints at every k-th sample (and the
            last) only; the dense re-check still holds them between the samples.
        boundary, limits: see their classes.
        actuated: joints with actuators (the rest of the mechanism is passive).
        effort_joints: joints whose torques enter the criterion.
        criterion: criterion name (``dynamic_effort`` …) to weights-by-name mapping.
        feet_grf_y_min_N: lower bound of the feet's vertical ground reaction, N (with
            ``feet = "contact"`` the bound is at least 0).
        com_x_window_m: bounds of the horizontal centre of mass from the ankle, m.
        feet: ``"contact"`` (default) — the feet stand on the floor: a unilateral
            contact (vertical force ≥ 0), the centre of pressure between heel and toe
            (``cop_x_window_m``, default the subject's foot) and friction
            (``feet_friction_mu``); ``"pin"`` — the study's literal pin joint at the
            ankle, which can pull on the floor and tip about any point (reported as such).
        cop_x_window_m: the centre of pressure's window, m from the ankle (heel
            negative); None: the subject's foot from heel to toe.
        feet_friction_mu: the feet's friction coefficient (|F_x| ≤ μ F_y).
        device: the device, for ``human-device``.
        starts: multistart count; ``seed`` seeds the random starts.
        solver: how each start is solved: ``"ipopt"`` (the reference), ``"interior"``
            (the dense interior point first, IPOPT where it does not converge:
            :mod:`sitstand.optimize.interior`) or ``"auto"`` (default: the interior
            point for each problem with per-sample rows, IPOPT for one without them
            and for the hands on a support;
            :func:`sitstand.scenarios.predict.solve_method`, ``docs/speed.md``).
        design_goal: what ``sitstand design`` designs the device for (``[design] goal``;
            :mod:`sitstand.scenarios.goals`); not part of a prediction.
    """

    name: str
    model: Literal["human", "human-device"]
    subject: Subject
    duration_s: float
    duration_range_s: tuple[float, float] | None
    segments: int
    samples: int
    boundary: Boundary
    limits: Limits
    actuated: tuple[str, ...]
    effort_joints: tuple[str, ...]
    criterion: dict[str, float]
    feet_grf_y_min_N: float | None
    com_x_window_m: tuple[float, float] | None
    device: Device | None
    starts: int = 8
    seed: int = 0
    source_text: str = ""
    constraint_stride: int = 1
    feet: Literal["contact", "pin"] = "contact"
    cop_x_window_m: tuple[float, float] | None = None
    feet_friction_mu: float = FEET_FRICTION_MU
    design_goal: str = "min-effort"
    assist: Assist | None = None
    solver: str = "auto"

    def with_subject(self, subject: Subject) -> Scenario:
        return replace(self, subject=subject)


# --- reading --------------------------------------------------------------------------

FILE_KEYS: dict[str, str] = {
    "name": "str",
    "description": "str",
    "model": "str",
    "duration_s": "float",
    "duration_range_s": "range",
    "segments": "int",
    "samples": "int",
    "constraint_stride": "int",
    "subject.mass_kg": "float",
    "subject.height_m": "float",
    "subject.sex": "str",
    "subject.age_years": "float",
    "subject.strength": "by_joint",
    "subject.segments": "segments",
    "boundary.q_start_deg": "joints",
    "boundary.q_end_deg": "joints",
    "boundary.qd_start_rad_s": "joints",
    "boundary.qd_end_rad_s": "joints",
    "limits.q_min_deg": "joints",
    "limits.q_max_deg": "joints",
    "limits.torque_max_Nm": "by_joint",
    "limits.capacity": "bool",
    "actuated": "names",
    "effort_joints": "names",
    "criterion": "weights",
    "constraints.feet_grf_y_min_N": "float",
    "constraints.com_x_window_m": "range",
    "constraints.cop_x_window_m": "range",
    "constraints.feet_friction_mu": "float",
    "device.force": "str",
    "device.ground_x_m": "float",
    "device.ground_x_range_m": "range",
    "device.force_max_N": "float",
    "device.stiffness_range_N_m": "range",
    "device.free_length_range_m": "range",
    "device.stiffness_N_m": "float",
    "device.free_length_m": "float",
    "device.friction_mu": "float",
    "device.sleeve_mass_kg": "float",
    "device.rod_mass_kg": "float",
    "starts": "int",
    "seed": "int",
    "solver": "str",
    "feet": "str",
    "design.goal": "str",
    "assist": "assist",
}
"""Every value a scenario file may hold: dotted path -> kind. The parser refuses a key
that is not here, and sweep keys (:data:`sitstand.batch.spec.KEYS`) are derived from it,
so a new field is this entry and its parsing. Kinds: ``float``, ``int``, ``str``,
``bool``; ``joints`` a list of one number per human joint (:data:`HUMAN_JOINTS`);
``by_joint`` a table of numbers by joint name; ``segments`` a table of segment tables
(:data:`~sitstand.body.human.OVERRIDE_KEYS`); ``range`` ``[low, high]``; ``names`` a list
of joint names; ``weights`` a table of criterion weights; ``assist`` the ``[assist]``
table, whose keys depend on its kind and are checked by its own parser (no sweep keys)."""


def file_keys(table: str = "") -> set[str]:
    """The keys one table of a scenario file may hold (``""``: the top level)."""
    prefix = f"{table}." if table else ""
    depth = prefix.count(".")
    return {k.split(".")[depth] for k in FILE_KEYS if k.startswith(prefix)}


TOP = file_keys()


def preset_names() -> list[str]:
    folder = resources.files("sitstand") / "scenarios" / "presets"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """A scenario from a file, or a preset by name.

    A file wins over a preset of the same name; anything else of that name (a results
    folder called ``unaided``, say, written by ``sitstand predict --out unaided``) does
    not hide the preset.
    """
    if not str(name_or_path).strip():
        raise InputError("--scenario: give a preset name or a scenario file, got ''")
    path = Path(name_or_path)
    if path.is_file():
        data, text = inputs.read_toml(path)
        return replace(parse_scenario(data, source=path.name, default_name=path.stem),
                       source_text=text)
    if _preset_path(str(name_or_path)) is not None:
        return load_preset(str(name_or_path))
    if path.exists():
        raise InputError(f"--scenario: {name_or_path}: is a folder, not a scenario file")
    raise InputError(
        f"--scenario: {name_or_path!r} is neither a file nor a preset "
        f"(presets: {', '.join(preset_names())})"
    )


def load_preset(name: str) -> Scenario:
    """A preset by name, never a file of the working directory (for the library's own
    use, e.g. the unaided twin)."""
    preset = _preset_path(name)
    if preset is None:
        raise InputError(f"--scenario: {name!r} is not a preset (presets: "
                         f"{', '.join(preset_names())})")
    data, text = inputs.read_toml(preset)
    return replace(parse_scenario(data, source=preset.name, default_name=preset.stem),
                   source_text=text)


def _preset_path(name: str) -> Path | None:
    if "/" in name or "\\" in name:
        return None
    preset = resources.files("sitstand") / "scenarios" / "presets" / f"{name}.toml"
    return Path(str(preset)) if preset.is_file() else None


def load_subject_file(path: str | Path) -> Subject:
    """A subject from a TOML file holding just a ``[subject]`` table."""
    data, _ = inputs.read_toml(path, f"--subject: {path}")
    where = Path(path).name
    inputs.known(data, {"subject"}, where)
    if "subject" not in data:
        raise InputError(f"{where}: subject: missing [subject] table")
    return parse_subject(data["subject"], f"{where}: subject")


def parse_subject(table: Any, where: str = "subject") -> Subject:
    """The ``[subject]`` table: mass, height, sex, age, per-joint strength and optional
    per-segment values."""
    inputs.table(table, where)
    inputs.known(table, file_keys("subject"), where)
    overrides: dict[str, dict[str, float]] = {}
    segments = table.get("segments", {})
    inputs.table(segments, f"{where}.segments")
    for name, values in segments.items():
        w = f"{where}.segments.{name}"
        if name not in SEGMENTS:
            raise InputError(f"{w}: unknown segment (use {', '.join(SEGMENTS)})")
        inputs.table(values, w)
        inputs.known(values, set(OVERRIDE_KEYS), w)
        overrides[name] = {k: inputs.positive(v, f"{w}.{k}") for k, v in values.items()}
    sex = table.get("sex", "male")
    if sex not in ("male", "female"):
        raise InputError(f"{where}.sex: must be 'male' or 'female', got {sex!r}")
    mass = inputs.number(table.get("mass_kg", 70.0), f"{where}.mass_kg")
    height = inputs.number(table.get("height_m", 1.75), f"{where}.height_m")
    age = None
    if "age_years" in table:
        age = inputs.within(table["age_years"], 18.0, 100.0, f"{where}.age_years", "years")
    strength = table.get("strength", {})
    inputs.table(strength, f"{where}.strength")
    inputs.known(strength, set(HUMAN_JOINTS), f"{where}.strength")
    factors = {
        j: inputs.within(v, 0.01, 2.0, f"{where}.strength.{j}") for j, v in strength.items()
    }
    return checked_subject(
        lambda: Subject(mass_kg=mass, height_m=height, sex=sex, overrides=overrides,
                        age_years=age, strength=factors),
        where,
    )


def checked_subject(make: Any, where: str) -> Subject:
    """``make()`` (a :class:`Subject`), its InputError re-labelled with ``where``."""
    try:
        subject: Subject = make()
    except InputError as exc:
        message = str(exc)
        if message.startswith("subject"):
            message = where + message[len("subject") :]
        raise InputError(message) from None
    return subject


def parse_scenario(
    data: dict[str, Any], source: str = "scenario", default_name: str = "custom"
) -> Scenario:
    """Validate a parsed scenario mapping; ``source`` names it in errors."""
    s = source
    inputs.known(data, TOP, s)
    inputs.string(data.get("description", ""), f"{s}: description")
    model = data.get("model", "human")
    if model not in ("human", "human-device"):
        raise InputError(f"{s}: model: must be 'human' or 'human-device', got {model!r}")
    subject = parse_subject(data.get("subject", {}), f"{s}: subject")
    duration = _duration_value(data.get("duration_s", 2.0), f"{s}: duration_s")
    duration_range = (
        inputs.pair(data["duration_range_s"], f"{s}: duration_range_s")
        if "duration_range_s" in data
        else None
    )
    if duration_range:
        for end in duration_range:
            _duration_value(end, f"{s}: duration_range_s")
    if duration_range and not duration_range[0] <= duration <= duration_range[1]:
        raise InputError(
            f"{s}: duration_s: {duration} is outside duration_range_s {list(duration_range)}"
        )
    segments = inputs.integer(data.get("segments", 16), f"{s}: segments", 1, MAX_SEGMENTS)
    samples = inputs.integer(data.get("samples", 200), f"{s}: samples", 4, MAX_SAMPLES)
    stride = inputs.integer(data.get("constraint_stride", 1), f"{s}: constraint_stride", 1, samples)

    b = data.get("boundary", {})
    inputs.table(b, f"{s}: boundary")
    inputs.known(b, file_keys("boundary"), f"{s}: boundary")
    for key in ("q_start_deg", "q_end_deg"):
        if key not in b:
            raise InputError(f"{s}: boundary.{key}: missing")
    boundary = Boundary(
        q_start=np.radians(_vec3(b["q_start_deg"], f"{s}: boundary.q_start_deg")),
        q_end=np.radians(_vec3(b["q_end_deg"], f"{s}: boundary.q_end_deg")),
        qd_start=_vec3(b.get("qd_start_rad_s", [0.0, 0.0, 0.0]), f"{s}: boundary.qd_start_rad_s"),
        qd_end=_vec3(b.get("qd_end_rad_s", [0.0, 0.0, 0.0]), f"{s}: boundary.qd_end_rad_s"),
    )

    lim = data.get("limits", {})
    inputs.table(lim, f"{s}: limits")
    inputs.known(lim, file_keys("limits"), f"{s}: limits")
    q_min = np.radians(_vec3(lim.get("q_min_deg", [0.0, -5.0, -150.0]), f"{s}: limits.q_min_deg"))
    q_max = np.radians(_vec3(lim.get("q_max_deg", [150.0, 150.0, 30.0]), f"{s}: limits.q_max_deg"))
    if np.any(q_min >= q_max):
        raise InputError(f"{s}: limits.q_min_deg: must be below limits.q_max_deg")
    torque_max = {}
    torque_table = lim.get("torque_max_Nm", {})
    inputs.table(torque_table, f"{s}: limits.torque_max_Nm")
    for joint, value in torque_table.items():
        if joint not in HUMAN_JOINTS:
            raise InputError(
                f"{s}: limits.torque_max_Nm.{joint}: unknown joint (use {', '.join(HUMAN_JOINTS)})"
            )
        torque_max[joint] = inputs.positive(value, f"{s}: limits.torque_max_Nm.{joint}")
    capacity = lim.get("capacity", False)
    if not isinstance(capacity, bool):
        raise InputError(f"{s}: limits.capacity: must be true or false, got {capacity!r}")
    limits = Limits(q_min, q_max, torque_max, capacity)
    for label, q in (("q_start_deg", boundary.q_start), ("q_end_deg", boundary.q_end)):
        outside = [
            HUMAN_JOINTS[i] for i in range(3) if not q_min[i] - 1e-12 <= q[i] <= q_max[i] + 1e-12
        ]
        if outside:
            raise InputError(
                f"{s}: boundary.{label}: {outside[0]} is outside limits.q_min_deg..q_max_deg"
            )

    device = None
    device_joints: tuple[str, ...] = ()
    if model == "human-device":
        device = _device(data.get("device", {}), f"{s}: device")
        device_joints = ("shoulder", "device")
    elif "device" in data:
        raise InputError(f"{s}: device: only for model = 'human-device'")
    joint_names = HUMAN_JOINTS + device_joints
    default_actuated = ("knee", "hip", "device") if device else HUMAN_JOINTS
    actuated = _names(data.get("actuated", list(default_actuated)), f"{s}: actuated")
    effort = _names(
        data.get("effort_joints", [j for j in actuated if j != "device"]), f"{s}: effort_joints"
    )
    for key, names in (("actuated", actuated), ("effort_joints", effort)):
        if not names:
            raise InputError(f"{s}: {key}: must name at least one joint")
        for j in names:
            if j not in joint_names:
                raise InputError(
                    f"{s}: {key}: unknown joint {j!r} (joints: {', '.join(joint_names)})"
                )
    for j in effort:
        if j not in actuated:
            raise InputError(f"{s}: effort_joints: {j!r} is not actuated")

    criterion = data.get("criterion", {"dynamic_effort": 1.0})
    inputs.table(criterion, f"{s}: criterion")
    from sitstand.optimize.criteria import CRITERIA

    for k in criterion:
        if k not in CRITERIA:
            raise InputError(
                f"{s}: criterion.{k}: unknown criterion (known: {', '.join(CRITERIA)})"
            )
    criterion = {
        k: inputs.positive(v, f"{s}: criterion.{k}", allow_zero=True) for k, v in criterion.items()
    }
    if not criterion or not any(criterion.values()):
        raise InputError(f"{s}: criterion: give at least one criterion with a weight > 0")

    c = data.get("constraints", {})
    inputs.table(c, f"{s}: constraints")
    inputs.known(c, file_keys("constraints"), f"{s}: constraints")
    solver = data.get("solver", "auto")
    if solver not in SOLVERS:
        raise InputError(f"{s}: solver: must be one of {', '.join(SOLVERS)}, got {solver!r}")
    feet = data.get("feet", "contact")
    if feet not in FEET_MODES:
        raise InputError(f"{s}: feet: must be one of {', '.join(FEET_MODES)}, got {feet!r}")
    grf_min = (
        inputs.within(c["feet_grf_y_min_N"], -1e4, 1e4, f"{s}: constraints.feet_grf_y_min_N", "N")
        if "feet_grf_y_min_N" in c
        else None
    )
    window = (
        inputs.pair(c["com_x_window_m"], f"{s}: constraints.com_x_window_m")
        if "com_x_window_m" in c
        else None
    )
    for x in window or ():
        inputs.within(x, -2.0, 2.0, f"{s}: constraints.com_x_window_m", "m")
    cop_window = None
    if "cop_x_window_m" in c:
        cop_window = inputs.pair(c["cop_x_window_m"], f"{s}: constraints.cop_x_window_m")
        for x in cop_window:
            inputs.within(x, -1.0, 1.0, f"{s}: constraints.cop_x_window_m", "m")
        if not cop_window[0] < 0.0 < cop_window[1]:
            raise InputError(
                f"{s}: constraints.cop_x_window_m: must run from behind the ankle (< 0) to "
                f"in front of it (> 0), got {list(cop_window)}"
            )
    feet_mu = FEET_FRICTION_MU
    if "feet_friction_mu" in c:
        feet_mu = inputs.within(
            c["feet_friction_mu"], 0.0, 2.0, f"{s}: constraints.feet_friction_mu", ""
        )
    if feet == "pin" and ("cop_x_window_m" in c or "feet_friction_mu" in c):
        raise InputError(
            f"{s}: constraints.cop_x_window_m: a pinned ankle (feet = 'pin') has no centre "
            "of pressure or friction to constrain; remove it or set feet = 'contact'"
        )
    if feet == "contact" and grf_min is not None and grf_min < 0:
        raise InputError(
            f"{s}: constraints.feet_grf_y_min_N: feet on the floor cannot pull on it "
            f"(got {grf_min} N); a negative bound needs feet = 'pin'"
        )

    design_table = data.get("design", {})
    inputs.table(design_table, f"{s}: design")
    inputs.known(design_table, file_keys("design"), f"{s}: design")
    goal = check_goal(design_table.get("goal", "min-effort"), f"{s}: design.goal")
    if "design" in data and device is None:
        raise InputError(f"{s}: design: only for model = 'human-device'")

    assist = None
    if "assist" in data:
        if model != "human":
            raise InputError(f"{s}: assist: only for model = 'human'")
        assist = _assist(data["assist"], f"{s}: assist")
        if assist.kind in ("helper", "armrests", "grab-bar") and duration_range is not None:
            raise InputError(
                f"{s}: duration_range_s: the {assist.kind} force is timed over a fixed "
                "duration; give duration_s only"
            )

    scenario = Scenario(
        name=_label(data.get("name", default_name), f"{s}: name"),
        model=model,
        subject=subject,
        duration_s=duration,
        duration_range_s=duration_range,
        segments=segments,
        samples=samples,
        constraint_stride=stride,
        boundary=boundary,
        limits=limits,
        actuated=actuated,
        effort_joints=effort,
        criterion=criterion,
        feet_grf_y_min_N=grf_min,
        com_x_window_m=window,
        device=device,
        starts=inputs.integer(data.get("starts", 8), f"{s}: starts", 1, MAX_STARTS),
        seed=inputs.integer(data.get("seed", 0), f"{s}: seed", 0, 2**32 - 1),
        feet=feet,
        cop_x_window_m=cop_window,
        feet_friction_mu=feet_mu,
        design_goal=goal,
        assist=assist,
        solver=solver,
    )
    check_scenario(scenario, s)
    return scenario


def check_scenario(scenario: Scenario, where: str) -> None:
    """The checks that depend on the subject and the task together, before any build:
    the device reaches its ground point from both poses, and the boundary rates keep the
    spline's eliminated control points inside the joint ranges for the duration."""
    if scenario.device is not None:
        from sitstand.body.human import three_link_body
        from sitstand.scenarios.model import check_reach, closed_chain

        body = three_link_body(scenario.subject)
        device = scenario.device
        ends = device.ground_x_range_m or (device.ground_x_m,)
        try:
            for x in ends:  # both ends of a range (the reachable points form an interval)
                check_reach(replace(scenario, device=replace(device, ground_x_m=x,
                                                             ground_x_range_m=None)), body)
        except InputError as exc:
            message = str(exc)
            prefix = f"{scenario.name}: "
            if message.startswith(prefix):
                message = message[len(prefix) :]
            raise InputError(f"{where}: {message}") from None
        try:  # the six-bar's actuation (under- or over-actuated), before anything is built
            closed_chain(scenario, body)
        except InputError as exc:
            message = str(exc)
            for prefix in ("human-device: ", "actuation.active: "):
                message = message[len(prefix) :] if message.startswith(prefix) else message
            message = message.split("; set actuation.redundant")[0]  # not a scenario key
            raise InputError(f"{where}: actuated: {message}") from None
    if scenario.assist is not None and scenario.assist.kind in ("armrests", "grab-bar"):
        from sitstand.scenarios.arm_support import check_support_reach

        try:
            check_support_reach(scenario)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    from sitstand.trajectory.bspline import BoundaryConditions, hull_advice

    b = scenario.boundary
    advice = hull_advice(
        BoundaryConditions(b.q_start, b.q_end, b.qd_start, b.qd_end),
        scenario.segments,
        scenario.limits.q_min,
        scenario.limits.q_max,
        [scenario.duration_s] if scenario.duration_range_s is None else scenario.duration_range_s,
        HUMAN_JOINTS,
    )
    if advice:
        key = "duration_s" if scenario.duration_range_s is None else "duration_range_s"
        raise InputError(f"{where}: {key}: {advice}")


def _device(table: Any, where: str) -> Device:
    inputs.table(table, where)
    inputs.known(table, file_keys("device"), where)
    force = table.get("force", "push")
    if force not in DEVICE_FORCE_MODES:
        raise InputError(
            f"{where}.force: must be one of {', '.join(DEVICE_FORCE_MODES)}, got {force!r}"
        )
    values: dict[str, Any] = {"force": force}
    for key in (
        "ground_x_m",
        "force_max_N",
        "friction_mu",
        "sleeve_mass_kg",
        "rod_mass_kg",
        "stiffness_N_m",
        "free_length_m",
    ):
        if key in table:
            values[key] = inputs.number(table[key], f"{where}.{key}")
    for key in ("force_max_N", "friction_mu", "sleeve_mass_kg", "rod_mass_kg", "stiffness_N_m"):
        if key in values and values[key] < 0:
            raise InputError(f"{where}.{key}: must be >= 0, got {values[key]}")
    for key in ("ground_x_range_m", "stiffness_range_N_m", "free_length_range_m"):
        if key in table:
            values[key] = inputs.pair(table[key], f"{where}.{key}")
    if "free_length_m" in values and force != "spring":
        raise InputError(f"{where}.free_length_m: only for device.force = 'spring'")
    if "free_length_m" in values and values["free_length_m"] <= 0:
        raise InputError(f"{where}.free_length_m: must be > 0, got {values['free_length_m']}")
    for key, (low, high, unit) in DEVICE_BOUNDS.items():
        value = values.get(key)
        for x in value if isinstance(value, tuple) else () if value is None else (value,):
            if not low <= x <= high:
                raise InputError(
                    f"{where}.{key}: must be within {low:g}-{high:g} {unit}, got {x:g}"
                )
    return Device(**values)


def _assist(table: Any, where: str) -> Assist:
    inputs.table(table, where)
    inputs.known(table, set(Assist.__dataclass_fields__), where)
    kind = table.get("kind")
    if kind not in ASSIST_KINDS:
        raise InputError(f"{where}.kind: must be one of {', '.join(ASSIST_KINDS)}, got {kind!r}")
    values: dict[str, Any] = {"kind": kind}
    for key, (low, high, unit) in ASSIST_BOUNDS.items():
        if key not in table:
            continue
        if key.endswith(("_range_Nm_rad", "_range_deg", "_range_s")):
            # [low, high], low = high allowed: a fixed stiffness or engagement
            low_high = inputs.vector(table[key], 2, f"{where}.{key}")
            if low_high[0] > low_high[1]:
                raise InputError(f"{where}.{key}: low {low_high[0]:g} is above high "
                                 f"{low_high[1]:g}")
            value: Any = (float(low_high[0]), float(low_high[1]))
            ends = value
        elif key == "knots":
            value = inputs.integer(table[key], f"{where}.{key}", int(low), int(high))
            ends = (value,)
        else:
            value = inputs.number(table[key], f"{where}.{key}")
            ends = (value,)
        for x in ends:
            if not low <= x <= high:
                raise InputError(
                    f"{where}.{key}: must be within {low:g}-{high:g} {unit}, got {x:g}"
                )
        values[key] = value
    if kind in ("armrests", "grab-bar"):
        if "support_from_hip_m" not in table:
            raise InputError(f"{where}.support_from_hip_m: missing (the support's [forward, "
                             "up] from the hip's start position, m)")
        point = inputs.vector(table["support_from_hip_m"], 2, f"{where}.support_from_hip_m")
        for x in point:
            inputs.within(x, -1.0, 1.5, f"{where}.support_from_hip_m", "m")
        values["support_from_hip_m"] = (float(point[0]), float(point[1]))
    elif "support_from_hip_m" in table:
        raise InputError(f"{where}.support_from_hip_m: only for kind armrests or grab-bar")
    return Assist(**values)


ASSIST_BOUNDS = {
    "stiffness_range_Nm_rad": (0.0, 2000.0, "N·m/rad"),
    "engagement_range_deg": (-5.0, 150.0, "deg"),
    "torque_max_Nm": (0.0, 500.0, "N·m"),
    "force_max_N": (0.0, 2000.0, "N"),
    "cone_half_angle_deg": (0.0, 89.0, "deg"),
    "point_from_hip_m": (0.0, 1.0, "m"),
    "knots": (2, 20, ""),
    "friction_mu": (0.0, 2.0, ""),
    "handoff_range_s": (0.0, MAX_DURATION_S, "s"),
}
"""Plausible assistance: springs of at most 2000 N·m/rad engaging within the knee's range,
at most 500 N·m at the knees (exoskeletons reach 20-140), a lift of at most 2 kN within
89° of vertical at a point within a metre of the hip, 2-20 time knots."""


DEVICE_BOUNDS = {
    "ground_x_m": (-1.0, 2.0, "m"),
    "ground_x_range_m": (-1.0, 2.0, "m"),
    "force_max_N": (0.0, 10000.0, "N"),
    "friction_mu": (0.0, 2.0, ""),
    "sleeve_mass_kg": (0.0, 20.0, "kg"),
    "rod_mass_kg": (0.0, 20.0, "kg"),
    "stiffness_N_m": (0.0, 1e6, "N/m"),
    "stiffness_range_N_m": (0.0, 1e6, "N/m"),
    "free_length_range_m": (0.0, 5.0, "m"),
    "free_length_m": (0.0, 5.0, "m"),
}
"""Plausible device values (ranges: both ends): a tip within a body length of the ankle,
at most a tonne of push, a friction coefficient of at most 2, parts of at most 20 kg,
springs of at most 1000 N/mm and free lengths of at most 5 m."""


# --- small validators -----------------------------------------------------------------


def _vec3(value: Any, where: str) -> np.ndarray:
    return inputs.vector(value, 3, where)


def _duration_value(value: Any, where: str) -> float:
    x = inputs.positive(value, where)
    if x > MAX_DURATION_S:
        raise InputError(f"{where}: at most {MAX_DURATION_S:g} s (one rise), got {x:g}")
    return x


def _label(value: Any, where: str) -> str:
    """A scenario's name: it labels outputs and folders, so one short line, no path."""
    text = inputs.string(value, where)
    if not 1 <= len(text) <= 100:
        raise InputError(f"{where}: must be 1-100 characters, got {len(text)}")
    bad = [c for c in text if not c.isprintable() or c in "/\\"]
    if bad or text.strip() in ("", ".", ".."):
        raise InputError(f"{where}: {text!r} is not a usable name (no slashes, no control codes)")
    return text


def _names(value: Any, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f"{where}: must be a list of joint names")
    if len(set(value)) != len(value):
        raise InputError(f"{where}: names a joint twice: {value}")
    return tuple(value)
