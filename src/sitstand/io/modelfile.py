"""Chain description files (TOML) — reading, validating and writing.

The shape (extra optional keys are listed in :data:`OPTIONAL_TOP`)::

    name = "human-3r"
    gravity = [0.0, -9.81, 0.0]
    [[joints]]
    name = "ankle"
    type = "revolute"     # or "prismatic"
    alpha = 0.0           # alpha_{i-1} [rad]
    a = 0.0               # a_{i-1} [m]
    d = 0.0               # d_i [m]
    theta = 0.0           # theta_i [rad]
    [joints.link]
    mass = 3.16                          # kg
    com = [0.19, 0.0, 0.0]               # m, in this joint's frame
    inertia = [[0.001, 0, 0], [0, 0.038, 0], [0, 0, 0.038]]   # kg m^2 about the CoM
    [end]                 # optional fixed tool frame
    a = 0.5

Every error is an :class:`~sitstand.errors.InputError` whose one-line message names the
file, the entry and what is wrong. Tables this module does not know (``loops``,
``actuation``) are kept in :attr:`ModelFile.extra` for the closed-loop layer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.errors import InputError
from sitstand.io import inputs
from sitstand.mechanism.chain import GRAVITY, Chain, EndFrame, Joint, JointType, Link, validate

TOP_KEYS = {"name", "gravity", "joints", "end"}
OPTIONAL_TOP = {"description", "loops", "actuation", "units"}
JOINT_KEYS = {"name", "type", "alpha", "a", "d", "theta", "link"}
LINK_KEYS = {"mass", "com", "inertia"}
END_KEYS = {"alpha", "a", "d", "theta"}
MAX_JOINTS = 64
"""Joints of one model file (the human + device six-bar has 6)."""
MAX_LENGTH_M = 100.0
"""Largest |a|, |d| and CoM coordinate, m (a person is 2 m; a lab 20)."""
MAX_ANGLE_RAD = 2 * np.pi
"""Largest |alpha|, |theta|, rad (a larger angle is the same as one within ±2π)."""
MAX_MASS_KG = 10_000.0
MAX_INERTIA_KGM2 = 10_000.0
MAX_GRAVITY = 100.0
"""Largest gravity component, m/s² (ten times the Earth's)."""


@dataclass(frozen=True)
class ModelFile:
    """A parsed model file: the chain, and any tables for higher layers."""

    chain: Chain
    source: str
    extra: dict[str, Any] = field(default_factory=dict)


def shipped_models() -> list[str]:
    """Names of the models shipped with the package (``sitstand model show NAME``)."""
    folder = resources.files("sitstand") / "models"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def resolve(name_or_path: str | Path) -> Path:
    """A model file path from a path or the name of a shipped model."""
    path = Path(name_or_path)
    if path.exists():
        return path
    shipped = resources.files("sitstand") / "models" / f"{name_or_path}.toml"
    if shipped.is_file():
        return Path(str(shipped))
    raise InputError(
        f"{name_or_path}: no such file, and not a shipped model "
        f"(shipped: {', '.join(shipped_models())})"
    )


def load_model(name_or_path: str | Path) -> ModelFile:
    """Read and validate a model file (or a shipped model by name)."""
    path = resolve(name_or_path)
    data, _ = inputs.read_toml(path)
    return parse_model(data, str(path))


def parse_model(data: dict[str, Any], source: str = "model") -> ModelFile:
    """Build a chain from a parsed TOML mapping; ``source`` names it in errors."""
    inputs.known(data, TOP_KEYS | OPTIONAL_TOP, source)
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise InputError(f"{source}: name: missing or not a string")
    inputs.string(data.get("description", ""), f"{source}: description")
    gravity = inputs.vector(data.get("gravity", [0.0, -GRAVITY, 0.0]), 3, f"{source}: gravity")
    _bounded(gravity, MAX_GRAVITY, "m/s^2", f"{source}: gravity")
    rows = data.get("joints")
    if not isinstance(rows, list) or not rows:
        raise InputError(f"{source}: joints: missing; a model needs at least one [[joints]] entry")
    if len(rows) > MAX_JOINTS:
        raise InputError(f"{source}: joints: at most {MAX_JOINTS}, got {len(rows)}")
    joints = [_joint(row, f"{source}: joints[{i}]") for i, row in enumerate(rows)]
    end = None
    if "end" in data:
        end_data = data["end"]
        if not isinstance(end_data, dict):
            raise InputError(f"{source}: end: must be a table")
        inputs.known(end_data, END_KEYS, f"{source}: end")
        end_values = {
            k: inputs.number(end_data.get(k, 0.0), f"{source}: end.{k}") for k in END_KEYS
        }
        _geometry(end_values, f"{source}: end", ".")
        end = EndFrame(**end_values)
    chain = Chain(name=name, joints=tuple(joints), gravity=gravity, end=end)
    validate(chain, source)
    extra = {k: data[k] for k in OPTIONAL_TOP if k in data}
    return ModelFile(chain=chain, source=source, extra=extra)


def _joint(row: Any, where: str) -> Joint:
    if not isinstance(row, dict):
        raise InputError(f"{where}: must be a table")
    inputs.known(row, JOINT_KEYS, where)
    name = row.get("name")
    if not isinstance(name, str) or not name:
        raise InputError(f"{where}: name: missing or not a string")
    where = f"{where} ({name})"
    kind = row.get("type")
    try:
        joint_type = JointType(str(kind))
    except ValueError:
        raise InputError(
            f"{where}: type: {kind!r} is not a joint type (use 'revolute' or 'prismatic')"
        ) from None
    link_data = row.get("link")
    if not isinstance(link_data, dict):
        raise InputError(f"{where}: link: missing [joints.link] table")
    inputs.known(link_data, LINK_KEYS, f"{where}.link")
    for key in LINK_KEYS:
        if key not in link_data:
            raise InputError(f"{where}: link.{key}: missing")
    mass = inputs.number(link_data["mass"], f"{where}: link.mass")
    if mass < 0:
        raise InputError(f"{where}: link.mass: must be >= 0, got {mass}")
    if mass > MAX_MASS_KG:
        raise InputError(f"{where}: link.mass: at most {MAX_MASS_KG:g} kg, got {mass:g}")
    com = _bounded(inputs.vector(link_data["com"], 3, f"{where}: link.com"), MAX_LENGTH_M, "m",
                   f"{where}: link.com")
    raw = link_data["inertia"]
    if not (isinstance(raw, list) and len(raw) == 3
            and all(isinstance(r, list) and len(r) == 3 for r in raw)):
        raise InputError(f"{where}: link.inertia: must be a 3x3 matrix")
    inertia = np.array(
        [[inputs.number(v, f"{where}: link.inertia") for v in r] for r in link_data["inertia"]]
    )
    _bounded(inertia, MAX_INERTIA_KGM2, "kg m^2", f"{where}: link.inertia")
    if not np.allclose(inertia, inertia.T, atol=1e-12):
        raise InputError(f"{where}: link.inertia: not symmetric")
    if np.linalg.eigvalsh(inertia).min() < -1e-12:
        raise InputError(f"{where}: link.inertia: not positive semi-definite")
    values = {
        k: inputs.number(row.get(k, 0.0), f"{where}: {k}") for k in ("alpha", "a", "d", "theta")
    }
    _geometry(values, where)
    return Joint(name=name, type=joint_type, link=Link(mass, com, inertia), **values)


def _bounded(values: np.ndarray, limit: float, unit: str, where: str) -> np.ndarray:
    worst = float(np.max(np.abs(values)))
    if worst > limit:
        raise InputError(f"{where}: entries must be within ±{limit:g} {unit}, got {worst:g}")
    return values


def _geometry(values: dict[str, float], where: str, sep: str = ": ") -> None:
    """DH numbers within the plausible bounds (lengths ±MAX_LENGTH_M, angles ±2π)."""
    for key, value in values.items():
        limit, unit = (MAX_ANGLE_RAD, "rad") if key in ("alpha", "theta") else (MAX_LENGTH_M, "m")
        if abs(value) > limit:
            raise InputError(
                f"{where}{sep}{key}: must be within ±{limit:.4g} {unit}, got {value:g}"
            )


def dump_model(chain: Chain) -> str:
    """The TOML text of a numeric chain (inverse of :func:`parse_model`)."""

    def num(x: Any) -> str:
        return repr(float(x))

    def vec(v: Any) -> str:
        return "[" + ", ".join(num(x) for x in np.asarray(v, dtype=float)) + "]"

    lines = [f'name = "{chain.name}"', f"gravity = {vec(chain.gravity)}", ""]
    for j in chain.joints:
        lines += [
            "[[joints]]",
            f'name = "{j.name}"',
            f'type = "{j.type.value}"',
            f"alpha = {num(j.alpha)}",
            f"a = {num(j.a)}",
            f"d = {num(j.d)}",
            f"theta = {num(j.theta)}",
            "[joints.link]",
            f"mass = {num(j.link.mass)}",
            f"com = {vec(j.link.com)}",
            "inertia = [" + ", ".join(vec(r) for r in np.asarray(j.link.inertia)) + "]",
            "",
        ]
    if chain.end is not None:
        e = chain.end
        lines += [
            "[end]",
            f"alpha = {num(e.alpha)}",
            f"a = {num(e.a)}",
            f"d = {num(e.d)}",
            f"theta = {num(e.theta)}",
            "",
        ]
    return "\n".join(lines)
