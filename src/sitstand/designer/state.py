"""The designer's request (JSON) as a scenario file's table, validated as scenario files are.

A request names a base scenario (a preset, or the file given to ``sitstand designer
--scenario``: never a path from the page) and the values the page's inputs set::

    {"scenario": "aided-spring",
     "subject": {"mass_kg": 82, "height_m": 1.8, "sex": "male", "age_years": 60},
     "strength": {"knee": 0.6},
     "device": {"on": true, "stiffness_N_m": 900, "ground_x_m": 0.3, "force_max_N": 600},
     "duration_s": 2.0, "capacity": false, "goal": "min-effort", "starts": 1}

:func:`design_from_request` copies the base scenario's TOML table, writes the request's
values into it under the scenario file's own keys (``subject.strength.knee``,
``device.stiffness_N_m`` ...) and hands the table to
:func:`sitstand.scenarios.scenario.parse_scenario`, so that every value is bounded and
every error is the one line a scenario file would get (``request: device.stiffness_N_m:
must be within 0-1e+06 N/m, got -5``). Unknown keys are refused naming the key. The
validated table is also what the page exports as TOML (:func:`toml_text`), so the file
and the solve cannot disagree.

A fixed stiffness and ground point make a slider move a change of the NLP's parameters
(one build, warm re-solves); a request without them co-designs them (another build).
"""

from __future__ import annotations

import copy
import functools
import json
import math
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from sitstand.errors import InputError
from sitstand.io import inputs
from sitstand.scenarios.scenario import (
    DESIGN_GOALS,
    HUMAN_JOINTS,
    Scenario,
    check_goal,
    load_scenario,
    parse_scenario,
    preset_names,
)

MAX_REQUEST_BYTES = 16_384
"""A request is a few hundred bytes; anything larger is refused before it is parsed."""
MAX_DESIGNER_STARTS = 8
"""Starts of a cold solve from the page: each start of the co-design costs seconds."""
WHERE = "request"

REQUEST_KEYS = {"scenario", "subject", "strength", "device", "duration_s", "capacity", "goal",
                "starts"}
SUBJECT_KEYS = {"mass_kg", "height_m", "sex", "age_years"}
DEVICE_KEYS = {"on", "stiffness_N_m", "ground_x_m", "force_max_N", "free_length_m",
               "free_length_range_m",
               "friction_mu"}


@dataclass(frozen=True)
class Base:
    """A scenario the page may start from: its TOML table and what the page shows first.

    Attributes:
        name: what requests call it.
        data: the parsed TOML table (never modified).
        scenario: ``data`` validated.
    """

    name: str
    data: dict[str, Any]
    scenario: Scenario

    def defaults(self) -> dict[str, Any]:
        """The page's first state for this base (a valid request)."""
        sc = self.scenario
        s = sc.subject
        out: dict[str, Any] = {
            "scenario": self.name,
            "subject": {"mass_kg": s.mass_kg, "height_m": s.height_m, "sex": s.sex},
            "strength": {j: s.strength_factor(j) for j in HUMAN_JOINTS},
            "duration_s": sc.duration_s,
            "capacity": sc.limits.capacity,
            "starts": 1,
        }
        if s.age_years is not None:
            out["subject"]["age_years"] = s.age_years
        if sc.device is not None:
            d = sc.device
            out["device"] = {"on": True, "ground_x_m": d.ground_x_m, "force_max_N": d.force_max_N}
            if d.force == "spring":
                out["device"]["stiffness_N_m"] = (
                    d.stiffness_N_m if d.stiffness_N_m is not None else DEFAULT_STIFFNESS_N_M
                )
            out["goal"] = sc.design_goal
        return out

    def describe(self) -> dict[str, Any]:
        """What the page needs to lay out its inputs for this base."""
        sc = self.scenario
        return {
            "name": self.name,
            "model": sc.model,
            "device_force": sc.device.force if sc.device else None,
            "defaults": self.defaults(),
        }


DEFAULT_STIFFNESS_N_M = 800.0
"""The stiffness the page starts from when the base co-designs it (a spring that carries
a few hundred newtons over the rise's stroke, near the co-designed optima)."""


@dataclass(frozen=True)
class Design:
    """A validated request.

    Attributes:
        data: the scenario file's table that was validated (TOML-ready).
        scenario: what is solved (the unaided twin's data when the device is off).
        twin: the unaided rise of the same task, when the device is on (None otherwise).
        goal: the design goal the verdict judges (None without a device).
        request: the request as given (for the URL and the page).
    """

    data: dict[str, Any]
    scenario: Scenario
    twin: Scenario | None
    goal: str | None
    request: dict[str, Any] = field(default_factory=dict)


def load_base(name_or_path: str | Path) -> Base:
    """A base scenario from a preset name or a file (the CLI's ``--scenario``)."""
    scenario = load_scenario(name_or_path)  # its errors name the file
    path = Path(name_or_path)
    if not path.exists():
        path = Path(str(resources.files("sitstand") / "scenarios" / "presets" /
                        f"{name_or_path}.toml"))
    data, _ = inputs.read_toml(path)
    return Base(scenario.name, data, scenario)


def default_bases(extra: str | Path | None = None) -> dict[str, Base]:
    """The presets and, if given, the CLI's scenario (which may shadow a preset's name)."""
    bases = {name: load_base(name) for name in preset_names()}
    if extra is not None:
        base = load_base(extra)
        bases[base.name] = base
    return bases


def parse_json(body: bytes) -> Any:
    """The request body as JSON, or a one-line InputError (size, encoding, syntax, NaN)."""
    if len(body) > MAX_REQUEST_BYTES:
        raise InputError(f"{WHERE}: larger than {MAX_REQUEST_BYTES} bytes ({len(body)})")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{WHERE}: not UTF-8 text") from None

    def constant(name: str) -> Any:
        raise InputError(f"{WHERE}: {name} is not a number JSON allows")

    try:
        return json.loads(text, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise InputError(f"{WHERE}: malformed JSON: {exc.msg} (line {exc.lineno}, column "
                         f"{exc.colno})") from None
    except RecursionError:
        raise InputError(f"{WHERE}: nested too deeply") from None


def design_from_request(request: Any, bases: dict[str, Base]) -> Design:
    """Validate a request against its base scenario; one-line InputError naming the field."""
    inputs.table(request, WHERE)
    inputs.known(request, REQUEST_KEYS, WHERE)
    name = request.get("scenario")
    if not isinstance(name, str) or name not in bases:
        raise InputError(f"{WHERE}: scenario: must be one of {', '.join(sorted(bases))}, "
                         f"got {_show(name)}")
    base = bases[name]
    data = copy.deepcopy(base.data)
    data["starts"] = inputs.integer(request.get("starts", 1), f"{WHERE}: starts", 1,
                                    MAX_DESIGNER_STARTS)
    subject = request.get("subject", {})
    inputs.table(subject, f"{WHERE}: subject")
    inputs.known(subject, SUBJECT_KEYS, f"{WHERE}: subject")
    data.setdefault("subject", {}).update(subject)
    strength = request.get("strength", {})
    inputs.table(strength, f"{WHERE}: strength")
    inputs.known(strength, set(HUMAN_JOINTS), f"{WHERE}: strength")
    if strength:
        data["subject"]["strength"] = {**data["subject"].get("strength", {}), **strength}
    if "duration_s" in request:
        data["duration_s"] = request["duration_s"]
        data.pop("duration_range_s", None)  # the page sets the duration itself
    if "capacity" in request:
        data.setdefault("limits", {})["capacity"] = request["capacity"]
    device = request.get("device", {})
    inputs.table(device, f"{WHERE}: device")
    inputs.known(device, DEVICE_KEYS, f"{WHERE}: device")
    on = device.get("on", base.scenario.device is not None)
    if not isinstance(on, bool):
        raise InputError(f"{WHERE}: device.on: must be true or false, got {_show(on)}")
    if base.scenario.device is None and (on or set(device) - {"on"}):
        raise InputError(f"{WHERE}: device: the scenario {name!r} has no device "
                         "(model = 'human')")
    goal = request.get("goal")
    if base.scenario.device is not None:
        values = {k: v for k, v in device.items() if k != "on"}
        table = data.setdefault("device", {})
        if "ground_x_m" in values:
            table.pop("ground_x_range_m", None)  # fixed: a parameter of the build
        if "stiffness_N_m" in values:
            table.pop("stiffness_range_N_m", None)
        table.update(values)
        if goal is not None:
            data.setdefault("design", {})["goal"] = check_goal(goal, f"{WHERE}: goal")
    elif goal is not None:
        raise InputError(f"{WHERE}: goal: only with a device (use {', '.join(DESIGN_GOALS)} "
                         "on an aided scenario)")
    aided = _parse(data)
    if aided.device is None or on:
        twin = _unaided_data(data) if aided.device is not None else None
        return Design(data=data, scenario=aided,
                      twin=_parse(twin) if twin is not None else None,
                      goal=aided.design_goal if aided.device is not None else None,
                      request=request)
    own = _unaided_data(data)
    return Design(data=own, scenario=_parse(own), twin=None, goal=None, request=request)


def _parse(data: dict[str, Any]) -> Scenario:
    """``parse_scenario`` with the request's names in its messages; the source text is
    the TOML the page exports (the report shows it)."""
    try:
        scenario = parse_scenario(data, source=WHERE, default_name="designer")
    except InputError as exc:
        message = str(exc).replace(f"{WHERE}: subject.strength.", f"{WHERE}: strength.")
        raise InputError(message) from None
    return replace(scenario, source_text=toml_text(data))


def _unaided_data(aided: dict[str, Any]) -> dict[str, Any]:
    """The table of :func:`sitstand.scenarios.predict.unaided_twin`: the ``unaided``
    preset with the aided table's subject, task, limits, discretisation, starts and seed."""
    data = copy.deepcopy(_unaided_preset())
    for key in ("subject", "boundary", "duration_s", "duration_range_s", "limits", "segments",
                "samples", "starts", "seed"):
        if key in aided:
            data[key] = copy.deepcopy(aided[key])
        else:
            data.pop(key, None)
    data["name"] = f"{aided.get('name', 'designer')}-unaided"
    data["description"] = f"The unaided rise of {aided.get('name', 'the design')}'s task."
    return data


@functools.cache
def _unaided_preset() -> dict[str, Any]:
    """The ``unaided`` preset's table, read once (a file read and a parse: ~6 ms)."""
    return load_base("unaided").data


def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# --- TOML -----------------------------------------------------------------------------


def toml_text(data: dict[str, Any]) -> str:
    """A scenario table as TOML text (top-level keys first, then each table), which
    :func:`sitstand.scenarios.scenario.load_scenario` reads back to the same values."""
    lines = ["# Written by sitstand designer; `sitstand predict --scenario FILE` solves it."]
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in data.items() if isinstance(v, dict)}
    lines += [f"{k} = {_toml_value(v)}" for k, v in scalars.items()]
    _tables(lines, tables, "")
    return "\n".join(lines) + "\n"


def _tables(lines: list[str], tables: dict[str, Any], prefix: str) -> None:
    for name, table in tables.items():
        lines.append("")
        lines.append(f"[{prefix}{name}]")
        inner = {k: v for k, v in table.items() if isinstance(v, dict)}
        lines += [f"{k} = {_toml_value(v)}" for k, v in table.items() if not isinstance(v, dict)]
        _tables(lines, inner, f"{prefix}{name}.")


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"not a TOML number: {value}")  # validated before: never
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ValueError(f"no TOML for {type(value).__name__}")
