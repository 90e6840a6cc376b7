"""Sweep files: which scenario to vary, which keys, over what, how sampled (TOML).

A sweep file names a scenario (a preset or a scenario file), a sampling plan and the
keys to vary::

    scenario = "unaided"            # preset name, or a scenario file (relative to this file)
    sampling = "latin-hypercube"    # or "grid"
    cases = 20                      # latin-hypercube: how many samples
    seed = 7                        # seed of the sampling (not the multistart's)
    warm_start = false              # true: each case re-solved from its representative

    [set]                           # fixed for every case (optional)
    starts = 2
    "subject.sex" = "female"

    [[vary]]
    key = "subject.mass_kg"
    range = [50.0, 110.0]           # sampled within (grid: also give steps = N)
    [[vary]]
    key = "subject.sex"
    values = ["male", "female"]     # chosen among
    [[vary]]
    key = "scenario"
    values = ["unaided", "aided"]
    cross = true                    # every sampled case is run with each value

**Dotted keys** are paths into the *scenario file* (``docs/scenarios.md``): a key sets
the value that the scenario file would hold at that path, and the scenario is then
validated as if the file said so (so a bad value fails with the scenario's own
message). Vectors of the three human joints take the joint's name as the last part
(``boundary.q_start_deg.hip``, ``limits.q_max_deg.knee``). A few keys are *derived*:

* ``limits.torque_fraction.<joint>``: a weak joint as a fraction of a normal capacity;
  sets ``limits.torque_max_Nm.<joint>`` = fraction × ``[normal_torque_Nm]`` (N·m), or
  × ``[normal_torque_Nm_per_kg]`` × the case's body mass, from this sweep file;
* ``device.ground_x_m``: the tip's ground point; a varied or set ground point is an
  input of the case, so a scenario that would optimise it (``device.ground_x_range_m``)
  gets it fixed;

``device.free_length_m`` and ``device.stiffness_N_m`` are scenario keys: a given spring's
free length and stiffness instead of co-designed ones. Both are NLP parameters, so the
cases of a sweep over them share one build.

``scenario`` may itself be varied (``values`` only). A ``device.*`` key does not apply to
a scenario without the device: it is left out of that case (its column is empty there).

Everything is checked here, before any case is scheduled: unknown keys, empty ranges,
non-physical values (each range's ends and each listed value go through the scenario's
own validation), and every expanded case (:mod:`sitstand.batch.cases`). Errors are
:class:`~sitstand.errors.InputError` naming the file, ``vary[i]`` and the key.
"""

from __future__ import annotations

import copy
import difflib
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

from sitstand.body.human import OVERRIDE_KEYS, SEGMENTS
from sitstand.errors import InputError
from sitstand.io import inputs
from sitstand.io.inputs import MAX_SWEEP_CASES
from sitstand.scenarios.scenario import (
    FILE_KEYS,
    HUMAN_JOINTS,
    Scenario,
    parse_scenario,
    preset_names,
)

SAMPLINGS = ("grid", "latin-hypercube")
TOP = {
    "scenario",
    "sampling",
    "cases",
    "seed",
    "description",
    "set",
    "vary",
    "normal_torque_Nm",
    "normal_torque_Nm_per_kg",
    "warm_start",
}
VARY_KEYS = {"key", "range", "values", "steps", "cross"}

Kind = Literal["float", "int", "str", "scenario"]


@dataclass(frozen=True)
class KeyInfo:
    """What a dotted key is.

    Attributes:
        kind: value type (``"int"`` keys sample integers from a range, ends included).
        path: where it lives in the scenario file's tables.
        element: index into a 3-vector of the human joints (None for a scalar).
        derived: how a derived key is applied (None: written at ``path``).
        device: True for keys that apply only to scenarios with the device.
    """

    kind: Kind
    path: tuple[str, ...]
    element: int | None = None
    derived: str | None = None
    device: bool = False


NOT_SWEPT = {
    "name",  # labels, not inputs of a case
    "description",
    "model",  # the model's structure: vary the key "scenario" instead
    "feet",
    "design.goal",  # what `sitstand design` designs for; a sweep predicts
    "solver",  # how each case is solved, not an input of it (set it in the scenario file)
    # Not offered by sweeps (yet; docs/sweeps.md lists the keys). Taking one out of this
    # set makes it a sweep key, checked by the scenario's own validation.
    "constraint_stride",
    "subject.age_years",
    "subject.strength",
    "constraints.feet_friction_mu",
}
"""Scenario file values (:data:`~sitstand.scenarios.scenario.FILE_KEYS`) a sweep does not
set or vary. Ranges, name lists, weights and booleans are not sweep keys either: a key
varies one number or string."""


def _registry() -> dict[str, KeyInfo]:
    """The sweep keys, from the scenario file's own keys (:data:`FILE_KEYS`), and the
    derived keys."""
    keys: dict[str, KeyInfo] = {"scenario": KeyInfo("scenario", ())}
    for dotted, kind in FILE_KEYS.items():
        if dotted in NOT_SWEPT:
            continue
        path = tuple(dotted.split("."))
        device = path[0] == "device"
        if kind in ("float", "int", "str"):
            keys[dotted] = KeyInfo(cast(Kind, kind), path, device=device)
        elif kind == "joints":  # one element of a 3-vector: the joint is the last part
            for i, joint in enumerate(HUMAN_JOINTS):
                keys[f"{dotted}.{joint}"] = KeyInfo("float", path, element=i, device=device)
        elif kind == "by_joint":
            for joint in HUMAN_JOINTS:
                keys[f"{dotted}.{joint}"] = KeyInfo("float", (*path, joint), device=device)
        elif kind == "segments":
            for seg in SEGMENTS:
                for f in OVERRIDE_KEYS:
                    keys[f"{dotted}.{seg}.{f}"] = KeyInfo("float", (*path, seg, f))
    for joint in HUMAN_JOINTS:
        keys[f"limits.torque_fraction.{joint}"] = KeyInfo(
            "float", ("limits", "torque_max_Nm", joint), derived="fraction"
        )
    keys["device.ground_x_m"] = replace(keys["device.ground_x_m"], derived="ground")
    return keys


KEYS: dict[str, KeyInfo] = _registry()
"""Every dotted key a sweep may set or vary (see the module docstring)."""


@dataclass(frozen=True)
class Vary:
    """One varied key.

    Attributes:
        key: dotted path (see :data:`KEYS`).
        range: (low, high) to sample within, or None.
        values: the values to choose among, or None (exactly one of range/values).
        steps: grid points across ``range`` (grid sampling only).
        cross: run every sampled case with each of ``values`` (a full factor crossed
            with the hypercube) instead of making the key a dimension of it.
    """

    key: str
    range: tuple[float, float] | None = None
    values: tuple[Any, ...] | None = None
    steps: int | None = None
    cross: bool = False


@dataclass(frozen=True)
class BaseScenario:
    """A scenario named by the sweep: its file's tables and the parsed scenario."""

    name: str
    source: str
    data: dict[str, Any]
    scenario: Scenario


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes:
        source: the file's name (for messages).
        scenario: the scenario named at the top (preset name or path as written).
        sampling: ``"grid"`` or ``"latin-hypercube"``.
        cases: number of hypercube samples (None for grid).
        seed: seed of the sampling.
        set: dotted key -> value applied to every case before the varied values.
        vary: the varied keys, in file order (the order of the result columns).
        normal_torque_Nm, normal_torque_Nm_per_kg: normal joint capacities for
            ``limits.torque_fraction.*`` keys.
        bases: scenario reference -> its tables and parsed scenario.
        text: the file's text (kept with the results).
        warm_start: each case is re-solved from its representative's prediction
            (:meth:`~sitstand.scenarios.predict.Predictor.resolve`) instead of predicted
            from its own starts (:mod:`sitstand.batch.run`).
    """

    source: str
    scenario: str
    sampling: Literal["grid", "latin-hypercube"]
    cases: int | None
    seed: int
    set: dict[str, Any]
    vary: tuple[Vary, ...]
    normal_torque_Nm: dict[str, float] = field(default_factory=dict)
    normal_torque_Nm_per_kg: dict[str, float] = field(default_factory=dict)
    bases: dict[str, BaseScenario] = field(default_factory=dict)
    text: str = ""
    warm_start: bool = False

    @property
    def varied_keys(self) -> tuple[str, ...]:
        return tuple(v.key for v in self.vary)


# --- reading --------------------------------------------------------------------------


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (scenario files are found relative to it)."""
    p = Path(path)
    text = inputs.read_text(p, f"--spec: {path}")
    data = inputs.parse_toml(text, p.name)
    return parse_spec(data, source=p.name, base_dir=p.parent, text=text)


def parse_spec(
    data: dict[str, Any], source: str = "sweep", base_dir: Path | None = None, text: str = ""
) -> SweepSpec:
    """Validate a parsed sweep mapping; ``source`` names it in errors."""
    s = source
    for key in data:
        if key not in TOP:
            raise InputError(f"{s}: unknown key {key!r} (known: {', '.join(sorted(TOP))})")
    inputs.string(data.get("description", ""), f"{s}: description")
    if "scenario" not in data:
        raise InputError(f"{s}: scenario: missing (a preset name or a scenario file)")
    scenario = data["scenario"]
    if not isinstance(scenario, str) or not scenario:
        raise InputError(f"{s}: scenario: must be a preset name or a file path")
    sampling = data.get("sampling", "grid")
    if sampling not in SAMPLINGS:
        raise InputError(f"{s}: sampling: must be 'grid' or 'latin-hypercube', got {sampling!r}")
    seed = inputs.integer(data.get("seed", 0), f"{s}: seed", 0, 2**32 - 1)
    warm_start = data.get("warm_start", False)
    if not isinstance(warm_start, bool):
        raise InputError(f"{s}: warm_start: must be true or false, got {warm_start!r}")
    cases = data.get("cases")
    if sampling == "latin-hypercube":
        if isinstance(cases, bool) or not isinstance(cases, int) or cases < 1:
            raise InputError(f"{s}: cases: latin-hypercube needs an integer >= 1, got {cases!r}")
    elif cases is not None and (isinstance(cases, bool) or not isinstance(cases, int)):
        raise InputError(f"{s}: cases: must be an integer, got {cases!r}")
    if cases is not None:
        inputs.integer(cases, f"{s}: cases", 1, MAX_SWEEP_CASES)

    normal: dict[str, dict[str, float]] = {}
    for table in ("normal_torque_Nm", "normal_torque_Nm_per_kg"):
        values = data.get(table, {})
        if not isinstance(values, dict):
            raise InputError(f"{s}: {table}: must be a table of joint = value")
        normal[table] = {}
        for joint, v in values.items():
            if joint not in HUMAN_JOINTS:
                raise InputError(
                    f"{s}: {table}.{joint}: unknown joint (use {', '.join(HUMAN_JOINTS)})"
                )
            normal[table][joint] = inputs.positive(v, f"{s}: {table}.{joint}")

    fixed = _flatten(data.get("set", {}), f"{s}: set")
    for key, value in fixed.items():
        info = _key_info(key, f"{s}: set.{key}")
        if info.kind == "scenario":
            raise InputError(f"{s}: set.scenario: name the scenario at the top instead")
        _check_type(info, value, f"{s}: set.{key}")

    raw = data.get("vary", [])
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{s}: vary: give at least one [[vary]] table")
    vary: list[Vary] = []
    seen: set[str] = set()
    for i, table in enumerate(raw):
        vary.append(_vary(table, f"{s}: vary[{i}]", sampling))
        if vary[-1].key in seen:
            raise InputError(f"{s}: vary[{i}].key: {vary[-1].key!r} is varied twice")
        if vary[-1].key in fixed:
            raise InputError(f"{s}: vary[{i}].key: {vary[-1].key!r} is also in [set]")
        seen.add(vary[-1].key)
    size = case_count(sampling, cases, vary)
    if size > MAX_SWEEP_CASES:
        raise InputError(f"{s}: cases: at most {MAX_SWEEP_CASES}, the sweep has {size}")

    refs = [scenario]
    for v in vary:
        if v.key == "scenario":
            refs = [str(x) for x in v.values or ()]
    bases = {ref: _base(ref, base_dir, f"{s}: scenario") for ref in dict.fromkeys(refs)}
    spec = SweepSpec(
        source=s,
        scenario=scenario,
        sampling=sampling,
        cases=cases if sampling == "latin-hypercube" else None,
        seed=seed,
        set=fixed,
        vary=tuple(vary),
        normal_torque_Nm=normal["normal_torque_Nm"],
        normal_torque_Nm_per_kg=normal["normal_torque_Nm_per_kg"],
        bases=bases,
        text=text,
        warm_start=warm_start,
    )
    if not any(b.scenario.model == "human-device" for b in bases.values()):
        for key in [*fixed, *(v.key for v in vary)]:
            if KEYS[key].device:
                raise InputError(
                    f"{s}: {key}: no scenario of this sweep has the device "
                    f"({', '.join(repr(r) for r in bases)})"
                )
    _check_values(spec)
    if sampling == "grid" and cases is not None:
        if cases != size:
            raise InputError(f"{s}: cases: the grid has {size} cases, not {cases}")
    return spec


def _vary(table: Any, where: str, sampling: str) -> Vary:
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table")
    for k in table:
        if k not in VARY_KEYS:
            raise InputError(f"{where}: unknown key {k!r} (use key, range or values, steps, cross)")
    key = table.get("key")
    if not isinstance(key, str):
        raise InputError(f"{where}.key: missing (a dotted path such as 'subject.mass_kg')")
    info = _key_info(key, f"{where}.key")
    w = f"{where} {key}"
    if ("range" in table) == ("values" in table):
        raise InputError(f"{w}: give either range = [low, high] or values = [...]")
    cross = table.get("cross", False)
    if not isinstance(cross, bool):
        raise InputError(f"{w}: cross: must be true or false")
    steps = table.get("steps")
    if steps is not None:
        if "range" not in table or sampling != "grid":
            raise InputError(f"{w}: steps: only with range under sampling = 'grid'")
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise InputError(f"{w}: steps: must be an integer >= 1, got {steps!r}")
    if "range" in table:
        if info.kind not in ("float", "int"):
            raise InputError(f"{w}: range: only for numbers; give values = [...]")
        if cross:
            raise InputError(f"{w}: cross: only with values = [...]")
        r = table["range"]
        if not isinstance(r, list) or len(r) != 2:
            raise InputError(f"{w}: range: must be [low, high]")
        low, high = (inputs.number(x, f"{w}: range") for x in r)
        if info.kind == "int" and not (float(low).is_integer() and float(high).is_integer()):
            raise InputError(f"{w}: range: must be whole numbers, got {r}")
        if not low < high:
            raise InputError(f"{w}: empty range {r} (low must be below high)")
        if sampling == "grid" and steps is None:
            raise InputError(f"{w}: grid sampling of a range needs steps = N (or give values)")
        if info.kind == "int" and steps is not None and steps > high - low + 1:
            raise InputError(f"{w}: steps: {steps} whole numbers do not fit in {r}")
        return Vary(key, range=(float(low), float(high)), steps=steps)
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise InputError(f"{w}: values: must be a non-empty list")
    for x in values:
        _check_type(info, x, f"{w}: values")
    if len({repr(x) for x in values}) != len(values):
        raise InputError(f"{w}: values: {values} repeats a value")
    return Vary(key, values=tuple(values), cross=cross)


def case_count(sampling: str, cases: int | None, vary: list[Vary]) -> int:
    """How many cases a sweep expands to, counted without expanding it (grid: the product
    of the factors' sizes; hypercube: ``cases`` times the crossed factors' sizes)."""

    def size(v: Vary) -> int:
        return len(v.values) if v.values is not None else int(v.steps or 1)

    if sampling == "grid":
        return math.prod(size(v) for v in vary)
    return int(cases or 0) * math.prod(size(v) for v in vary if v.cross)


def grid_values(v: Vary) -> list[Any]:
    """The values a grid takes for one varied key (``values`` or ``steps`` across ``range``)."""
    if v.values is not None:
        return list(v.values)
    assert v.range is not None and v.steps is not None
    low, high = v.range
    if v.steps == 1:
        points = [0.5 * (low + high)]
    else:
        points = [low + (high - low) * k / (v.steps - 1) for k in range(v.steps)]
    if KEYS[v.key].kind == "int":
        return [int(round(x)) for x in points]
    return points


def _base(ref: str, base_dir: Path | None, where: str) -> BaseScenario:
    candidates = [Path(ref)] if Path(ref).is_absolute() else []
    if base_dir is not None and not Path(ref).is_absolute():
        candidates.append(base_dir / ref)
    for path in candidates:
        if path.is_file():
            return _read_base(ref, path)
    preset = resources.files("sitstand") / "scenarios" / "presets" / f"{ref}.toml"
    if preset.is_file():
        return _read_base(ref, Path(str(preset)))
    raise InputError(
        f"{where}: {ref!r} is neither a scenario file nor a preset "
        f"(presets: {', '.join(preset_names())})"
    )


def _read_base(ref: str, path: Path) -> BaseScenario:
    data, _ = inputs.read_toml(path, path.name)
    scenario = parse_scenario(data, source=path.name, default_name=path.stem)
    return BaseScenario(ref, path.name, data, scenario)


# --- applying keys --------------------------------------------------------------------


def resolve(spec: SweepSpec, values: dict[str, Any]) -> tuple[Scenario, dict[str, Any]]:
    """The scenario of one case: the base, then ``[set]``, then the varied ``values``.

    Args:
        spec: the sweep.
        values: dotted key -> value of this case (``scenario`` picks the base).

    Returns:
        (scenario, applied) where ``applied`` holds the varied values that apply to this
        case's scenario (a ``device.*`` key on a scenario without the device is left out).

    Raises:
        InputError: a value the scenario refuses (the message names the key).
    """
    ref = str(values.get("scenario", spec.scenario))
    base = spec.bases[ref]
    has_device = base.scenario.model == "human-device"
    data = copy.deepcopy(base.data)
    applied: dict[str, Any] = {}
    fractions: dict[str, float] = {}
    settings = {**spec.set, **values}
    for key, value in settings.items():
        info = KEYS[key]
        if info.kind == "scenario":
            applied[key] = value
            continue
        if info.device and not has_device:
            continue
        if key in values:
            applied[key] = value
        if info.derived == "fraction":
            fractions[info.path[-1]] = float(value)
        else:
            _write(data, info, value, base.scenario)
            if info.derived == "ground":
                data["device"].pop("ground_x_range_m", None)
    where = f"{spec.source}: {_describe(values)}"
    for joint, fraction in fractions.items():
        key = f"limits.torque_fraction.{joint}"
        if fraction <= 0:
            raise InputError(f"{where}: {key}: must be > 0, got {fraction}")
        if joint in spec.normal_torque_Nm:
            normal = spec.normal_torque_Nm[joint]
        elif joint in spec.normal_torque_Nm_per_kg:
            mass = float(data.get("subject", {}).get("mass_kg", 70.0))
            normal = spec.normal_torque_Nm_per_kg[joint] * mass
        else:
            raise InputError(
                f"{where}: {key}: give normal_torque_Nm.{joint} or "
                f"normal_torque_Nm_per_kg.{joint} in the sweep file"
            )
        _write(data, KEYS[key], fraction * normal, base.scenario)
    try:
        scenario = parse_scenario(data, source=base.source, default_name=base.scenario.name)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    return scenario, applied


def _write(data: dict[str, Any], info: KeyInfo, value: Any, base: Scenario) -> None:
    table = data
    for part in info.path[:-1]:
        table = table.setdefault(part, {})
        if not isinstance(table, dict):
            raise InputError(f"{'.'.join(info.path)}: the scenario has a non-table here")
    last = info.path[-1]
    if info.element is None:
        table[last] = value
        return
    vector = table.get(last)
    if not isinstance(vector, list) or len(vector) != 3:
        vector = _default_vector(info, base)
    vector = list(vector)
    vector[info.element] = value
    table[last] = vector


def _default_vector(info: KeyInfo, base: Scenario) -> list[float]:
    """A 3-vector the scenario file left out, from the parsed base (degrees where the key
    says so)."""
    import numpy as np

    section, name = info.path
    source = base.boundary if section == "boundary" else base.limits
    attr = name.replace("_deg", "").replace("_rad_s", "")
    arr = np.asarray(getattr(source, attr), dtype=float)
    if name.endswith("_deg"):
        arr = np.degrees(arr)
    return [float(x) for x in arr]


def _describe(values: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v!r}" for k, v in values.items()) or "base"


def _check_values(spec: SweepSpec) -> None:
    """Every range's ends and every listed value through the scenario's own validation."""
    probes: list[tuple[str, dict[str, Any]]] = [("set", {})]
    for i, v in enumerate(spec.vary):
        where = f"vary[{i}] {v.key}"
        if v.range is not None:
            low, high = v.range
            if KEYS[v.key].kind == "int":
                low, high = int(low), int(high)
            probes += [(where, {v.key: low}), (where, {v.key: high})]
        else:
            probes += [(where, {v.key: x}) for x in v.values or ()]
    refs = list(spec.bases)
    for where, values in probes:
        for ref in refs if "scenario" not in values else [values["scenario"]]:
            trial = {"scenario": ref, **values} if len(refs) > 1 else values
            try:
                resolve(spec, trial)
            except InputError as exc:
                message = _strip(str(exc), spec.source)
                raise InputError(f"{spec.source}: {where}: {message}") from None


def _strip(message: str, source: str) -> str:
    prefix = f"{source}: "
    return message[len(prefix) :] if message.startswith(prefix) else message


# --- small validators -----------------------------------------------------------------


def _key_info(key: str, where: str) -> KeyInfo:
    if key in KEYS:
        return KEYS[key]
    close = difflib.get_close_matches(key, list(KEYS), n=3)
    hint = f" (did you mean {', '.join(close)}?)" if close else " (see docs/sweeps.md)"
    raise InputError(f"{where}: unknown key {key!r}{hint}")


def _check_type(info: KeyInfo, value: Any, where: str) -> None:
    if info.kind in ("str", "scenario"):
        if not isinstance(value, str):
            raise InputError(f"{where}: must be a string, got {value!r}")
    elif info.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise InputError(f"{where}: must be an integer, got {value!r}")
    else:
        inputs.number(value, where)


def _flatten(table: Any, where: str, prefix: str = "") -> dict[str, Any]:
    """``[set]`` with quoted dotted keys or nested tables, as dotted key -> value."""
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table")
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, where, f"{path}."))
        else:
            out[path] = value
    return out
