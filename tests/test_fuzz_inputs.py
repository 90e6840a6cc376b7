"""Fuzz: every malformed input is refused in one line naming the file or the option.

Cases come from a seeded generator that breaks valid inputs (a scenario, a subject, a
model, a sweep file, a motion CSV, OpenSim .mot files) in one way each: wrong types,
NaN/inf, out-of-range and huge values, missing and unknown keys, encodings (UTF-16
without a byte-order mark, Latin-1, NUL bytes), junk bytes, folders and missing files,
and bad command-line options. Each runs in-process through :func:`sitstand.cli.main`
(the user-facing path: an InputError or a click error becomes one line and status 2)
in a fresh working directory, and must exit 2 within 10 s with exactly one line of
output that names the file or the option, no traceback, and nothing written.

The expensive steps (a solve, a sweep's run, inverse dynamics, segmentation, printing a
model) are replaced by a sentinel: reaching one means the case was valid by accident, so
it is skipped, not run; at most a few percent may be.

``SITSTAND_FUZZ_CASES`` sets the number of cases (default 640, about 80 per command);
``make fuzz`` runs 5000 with another seed (``SITSTAND_FUZZ_SEED``).
"""

from __future__ import annotations

import codecs
import csv
import io
import json
import math
import os
import random
import re
import time
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from sitstand.cli import main
from sitstand.cli.demo import minimum_jerk_rise
from sitstand.errors import InputError

N_CASES = int(os.environ.get("SITSTAND_FUZZ_CASES", "640"))
SEED = int(os.environ.get("SITSTAND_FUZZ_SEED", "20261215"))
COMMANDS = (
    "predict",
    "compare",
    "design",
    "sweep",
    "validate",
    "segment",
    "inverse-dynamics",
    "model show",
)
TIME_LIMIT_S = 10.0


class Reached(Exception):
    """The case got past input checking to the expensive step: it was valid."""


# --- valid inputs to break ---------------------------------------------------------------


def _preset(name: str) -> str:
    return (resources.files("sitstand") / "scenarios" / "presets" / f"{name}.toml").read_text()


UNAIDED = _preset("unaided")
AIDED = _preset("aided-spring")
MODEL = (resources.files("sitstand") / "models" / "human-3r.toml").read_text()
SUBJECT = "[subject]\nmass_kg = 70.0\nheight_m = 1.75\nsex = \"male\"\n"
SPEC = """scenario = "unaided"
sampling = "grid"
seed = 1
[set]
starts = 1
[[vary]]
key = "subject.mass_kg"
values = [60.0, 80.0]
[[vary]]
key = "subject.height_m"
range = [1.6, 1.8]
steps = 2
"""
COORDINATES = [
    "pelvis_tilt",
    "lumbar_extension",
    "hip_flexion_r",
    "hip_flexion_l",
    "knee_angle_r",
    "knee_angle_l",
    "ankle_angle_r",
    "ankle_angle_l",
    "pelvis_ty",
]


def _motion_csv() -> str:
    t, q, _, _ = minimum_jerk_rise(2.0, 41)
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["time", "q_ankle", "q_knee", "q_hip"])
    w.writerows(np.column_stack([t, q]).round(6).tolist())
    return out.getvalue()


def _mot(columns: list[str], rows: np.ndarray, degrees: bool = True) -> str:
    head = [
        "fuzz",
        "version=1",
        f"nRows={rows.shape[0]}",
        f"nColumns={len(columns)}",
        f"inDegrees={'yes' if degrees else 'no'}",
        "endheader",
        "\t".join(columns),
    ]
    return "\n".join(head + ["\t".join(f"{v:.6f}" for v in r) for r in rows]) + "\n"


def _coordinates_mot() -> str:
    t = np.linspace(0.0, 3.0, 31)
    s = 0.5 - 0.5 * np.cos(np.pi * np.clip(t - 0.5, 0, 2) / 2)
    knee = 100 * (1 - s)
    cols = [t, -10 * (1 - s), 0 * t, 90 * (1 - s), 90 * (1 - s), knee, knee, 0 * t, 0 * t]
    cols.append(0.55 + 0.4 * s)
    return _mot(["time", *COORDINATES], np.column_stack(cols))


def _forces_mot() -> str:
    t = np.linspace(0.0, 3.0, 31)
    names = []
    cols = [t]
    for prefix in ("", "1_"):
        for q in ("force_v", "force_p", "torque_"):
            for axis in "xyz":
                names.append(f"{prefix}ground_{q}{axis}")
                cols.append(np.full_like(t, 300.0 if q == "force_v" and axis == "y" else 0.0))
    return _mot(["time", *names], np.column_stack(cols), degrees=False)


MOTION_CSV = _motion_csv()
COORDINATES_MOT = _coordinates_mot()
FORCES_MOT = _forces_mot()


# --- a small TOML writer (the standard library only reads) -------------------------------


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def dumps(data: dict[str, Any], prefix: tuple[str, ...] = ()) -> str:
    lines = [f"{_key(k)} = {_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in data.items():
        if isinstance(v, dict):
            path = (*prefix, k)
            text += "\n[" + ".".join(_key(p) for p in path) + "]\n" + dumps(v, path)
    return text


# --- mutations -----------------------------------------------------------------------------

WRONG_TYPES: list[Any] = ["text", True, [1, "two"], {"x": 1}, [], ""]
NON_FINITE = [math.nan, math.inf, -math.inf]
HUGE = [1e300, -1e300, 1e6, -1e6, 10**9, -(10**9), 10**15]
HUGE_SIZES = {"segments": 100_000, "samples": 10_000_000, "starts": 10**6}


def _leaves(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _leaves(v, (*path, k)) or [(*path, k)]
    elif isinstance(data, list) and data and not all(isinstance(x, (int, float)) for x in data):
        for i, v in enumerate(data):
            out += _leaves(v, (*path, i)) or [(*path, i)]
    return out


def _tables(data: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [path] if isinstance(data, dict) else []
    if isinstance(data, dict):
        for k, v in data.items():
            out += _tables(v, (*path, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out += _tables(v, (*path, i))
    return out


def _get(data: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        data = data[p]
    return data


def _numeric(leaf: Any) -> bool:
    return isinstance(leaf, (int, float)) and not isinstance(leaf, bool)


def mutate_data(rng: random.Random, data: dict[str, Any], required: list[tuple[str, ...]]) -> str:
    """Break one thing of a parsed TOML mapping (in place); returns what was done."""
    kind = rng.choice(["type", "nonfinite", "huge", "missing", "unknown", "size", "element"])
    leaves = _leaves(data)
    path = rng.choice(leaves)
    parent, last = _get(data, path[:-1]), path[-1]
    leaf = parent[last]
    if kind == "type":
        wrong = [w for w in WRONG_TYPES if type(w) is not type(leaf)]
        if _numeric(leaf):
            wrong = [w for w in wrong if not _numeric(w)]
        parent[last] = rng.choice(wrong)
    elif kind == "nonfinite" and _numeric(leaf):
        parent[last] = rng.choice(NON_FINITE)
    elif kind in ("huge", "nonfinite") and _numeric(leaf):
        parent[last] = rng.choice(HUGE)
    elif kind == "element":
        vectors = [p for p in leaves if isinstance(_get(data, p), list) and _get(data, p)]
        if not vectors:
            return mutate_data(rng, data, required)
        path = rng.choice(vectors)
        vector = _get(data, path)
        i = rng.randrange(len(vector))
        vector[i] = rng.choice([*NON_FINITE, *HUGE, "x", None, [1.0]])
        if vector[i] is None:
            del vector[i]
    elif kind == "missing" and required:
        path = rng.choice(required)
        holder = _get(data, path[:-1])
        holder.pop(path[-1], None)
    elif kind == "unknown":
        tables = _tables(data)
        table = _get(data, rng.choice(tables))
        table[rng.choice(["colour", "masse", "q_start", "Segments", "ünknown"])] = 1.0
    elif kind == "size" and "segments" in data:
        key = rng.choice(sorted(set(HUGE_SIZES) & set(data) | {"segments"}))
        data[key] = HUGE_SIZES[key] * rng.choice([1, 10, 1000])
    else:
        parent[last] = rng.choice([True, [1, "two"], {"x": 1}])
    return f"{kind} {'.'.join(map(str, path))}"


def mutate_bytes(rng: random.Random, text: str) -> tuple[bytes | None, str]:
    """Break a text file as bytes; ``None`` means: make a folder of that name."""
    kind = rng.choice(
        ["junk", "utf16-no-bom", "latin1", "nul", "folder", "empty", "bom-junk", "binary"]
    )
    raw = text.encode()
    if kind == "junk":
        return b"\xff" + rng.randbytes(rng.randint(1, 3000)), kind
    if kind == "binary":
        return rng.randbytes(rng.randint(100, 5000)), kind
    if kind == "utf16-no-bom":
        return text.encode("utf-16-le"), kind
    if kind == "latin1":
        i = rng.randrange(len(raw))
        return raw[:i] + "é".encode("latin-1") + raw[i:], kind
    if kind == "nul":
        i = rng.randrange(len(raw))
        return raw[:i] + b"\x00" + raw[i:], kind
    if kind == "folder":
        return None, kind
    if kind == "bom-junk":
        return codecs.BOM_UTF16_LE + b"\x00\xd8" + rng.randbytes(64), kind
    return b"", kind


def encode(rng: random.Random, text: str) -> bytes:
    """Valid encodings too: a broken *content* must be found whatever the encoding."""
    choice = rng.choice(["utf-8", "utf-8", "utf-8-sig", "utf-16-le-bom", "utf-16-be-bom"])
    if choice == "utf-16-le-bom":
        return codecs.BOM_UTF16_LE + text.encode("utf-16-le")
    if choice == "utf-16-be-bom":
        return codecs.BOM_UTF16_BE + text.encode("utf-16-be")
    return text.encode(choice)


REQUIRED_SCENARIO = [("boundary", "q_start_deg"), ("boundary", "q_end_deg"), ("boundary",)]
REQUIRED_SPEC = [("scenario",), ("vary",), ("vary", 0, "key")]
REQUIRED_MODEL = [("name",), ("joints",), ("joints", 0, "link", "mass"), ("joints", 0, "name")]


def broken_toml(rng: random.Random, text: str, required: list[tuple[Any, ...]]) -> tuple[
    bytes | None, str
]:
    """A TOML file broken as bytes (a third) or in its content (two thirds)."""
    if rng.random() < 0.33:
        return mutate_bytes(rng, text)
    data = tomllib.loads(text)
    what = mutate_data(rng, data, [r for r in required])
    return encode(rng, dumps(data)), what


def broken_table(rng: random.Random, text: str) -> tuple[bytes | None, str]:
    """A CSV or .mot broken as bytes or in one cell, row or header line."""
    if rng.random() < 0.4:
        return mutate_bytes(rng, text)
    lines = text.splitlines()
    kind = rng.choice(["cell", "short-row", "header", "truncate", "cell", "endheader"])
    sep = "\t" if "\t" in lines[-1] else ","
    first_data = next(i for i, ln in enumerate(lines) if ln[:1].isdigit() or ln[:2] == "0.")
    i = rng.randrange(first_data, len(lines))
    if kind == "cell":
        cells = lines[i].split(sep)
        bad = ["nan", "inf", "-inf", "x", "1,5", "", "1e999"]
        cells[rng.randrange(len(cells))] = rng.choice(bad)
        lines[i] = sep.join(cells)
    elif kind == "short-row":
        lines[i] = sep.join(lines[i].split(sep)[:-1])
    elif kind == "header":
        h = first_data - 1
        cells = lines[h].split(sep)
        cells[0] = rng.choice(["tiempo", "t", "", "timé"])
        lines[h] = sep.join(cells)
    elif kind == "truncate":
        lines = lines[: first_data + rng.randrange(0, 4)]
    else:
        lines = [ln for ln in lines if ln.strip().lower() != "endheader"]
        if len(lines) == len(text.splitlines()):  # a CSV has none: break the time column
            lines[first_data], lines[first_data + 1] = lines[first_data + 1], lines[first_data]
    return encode(rng, "\n".join(lines) + "\n"), kind


# --- cases ---------------------------------------------------------------------------------


@dataclass
class Case:
    """One command line, its files (None: a folder), and what its error must name."""

    label: str
    args: list[str]
    files: dict[str, bytes | None] = field(default_factory=dict)
    names: tuple[str, ...] = ()


OPTION_BREAKS: dict[str, list[tuple[list[str], str]]] = {
    "common": [
        (["--starts", "0"], "--starts"),
        (["--starts", "-3"], "--starts"),
        (["--starts", "100000000"], "--starts"),
        (["--starts", "two"], "--starts"),
        (["--frames", "0"], "--frames"),
        (["--frames", "1"], "--frames"),
        (["--out", "s.toml"], "s.toml"),
        (["--frames", "-1"], "--frames"),
        (["--frames", "99999999"], "--frames"),
        (["--mass", "nan"], "--mass"),
        (["--mass", "inf"], "--mass"),
        (["--mass", "-70"], "--mass"),
        (["--mass", "1e6"], "--mass"),
        (["--mass", "seventy"], "--mass"),
        (["--height", "0.2"], "--height"),
        (["--height", "-inf"], "--height"),
        (["--height", "1e300"], "--height"),
        (["--sex", "other"], "--sex"),
        (["--subject", "nosuch.toml"], "nosuch.toml"),
        (["--colour", "red"], "--colour"),
        (["--scenario", "nosuch"], "--scenario"),
    ],
    "compare": [(["--device", "rocket"], "--device")],
    "design": [
        (["--ground-points", "a,b"], "--ground-points"),
        (["--ground-points", "nan"], "--ground-points"),
        (["--ground-points", "0.2,1e9"], "--ground-points"),
        (["--ground-points", ",".join(["0.3"] * 1000)], "--ground-points"),
        (["--stiffness-factors", "0"], "--stiffness-factors"),
        (["--stiffness-factors", "-1,2"], "--stiffness-factors"),
        (["--stiffness-factors", "inf"], "--stiffness-factors"),
    ],
    "validate": [
        (["--rise", "0"], "--rise"),
        (["--rise", "-2"], "--rise"),
        (["--rise", "first"], "--rise"),
        (["--sex", "x"], "--sex"),
        (["--mass", "nan"], "--mass"),
        (["--mass", "0"], "--mass"),
        (["--height", "9"], "--height"),
        (["--height", "tall"], "--height"),
        (["--scenario", "nosuch"], "--scenario"),
        (["--colour", "1"], "--colour"),
    ],
    "sweep": [
        (["--workers", "0"], "--workers"),
        (["--workers", "-1"], "--workers"),
        (["--chunk", "0"], "--chunk"),
        (["--chunk", "10000000000"], "--chunk"),
        (["--spec", "nosuch.toml"], "nosuch.toml"),
        (["--colour", "1"], "--colour"),
    ],
    "segment": [(["--json", "--colour"], "--colour"), (["--forces", "nosuch.mot"], "nosuch.mot")],
    "inverse-dynamics": [
        (["--smoothing", "nan"], "--smoothing"),
        (["--smoothing", "-1"], "--smoothing"),
        (["--smoothing", "x"], "--smoothing"),
        (["--model", "nosuch"], "nosuch"),
        (["--out", "missing/tau.csv"], "--out"),
        (["--colour", "1"], "--colour"),
    ],
    "model show": [(["nosuch"], "nosuch"), (["--colour"], "--colour")],
}


def _with_option(base: list[str], extra: list[str]) -> list[str]:
    """``base`` with ``extra`` added (an option already in ``base`` is replaced)."""
    args = list(base)
    if extra and extra[0] in args and extra[0].startswith("--") and len(extra) == 2:
        i = args.index(extra[0])
        args[i + 1] = extra[1]
        return args
    return args + extra


def case_for(command: str, rng: random.Random, index: int) -> Case:
    """One broken input for ``command``: an option (a quarter) or a file."""
    if command in ("predict", "compare", "design"):
        name = "s.toml"
        base = [command, "--scenario", name, "--out", "out"]
        valid = {name: (UNAIDED if command == "predict" else AIDED).encode()}
        if rng.random() < 0.25:
            breaks = OPTION_BREAKS["common"] + OPTION_BREAKS.get(command, [])
            extra, names = rng.choice(breaks)
            return Case(f"{command} {extra[:2]}", _with_option(base, extra), valid, (names,))
        if rng.random() < 0.15:  # a broken --subject file
            raw, what = broken_toml(rng, SUBJECT, [("subject",)])
            files = {**valid, "who.toml": raw}
            return Case(f"{command} --subject {what}", base + ["--subject", "who.toml"], files,
                        ("who.toml", "--subject"))
        if command != "predict" and rng.random() < 0.1:  # an unaided scenario
            return Case(f"{command} unaided", base, {name: UNAIDED.encode()}, (name,))
        raw, what = broken_toml(rng, valid[name].decode(), REQUIRED_SCENARIO)
        return Case(f"{command} {what}", base, {name: raw}, (name,))
    if command == "sweep":
        base = ["sweep", "--spec", "sw.toml", "--out", "out"]
        valid = {"sw.toml": SPEC.encode()}
        if rng.random() < 0.2:
            extra, names = rng.choice(OPTION_BREAKS["sweep"])
            return Case(f"sweep {extra[:2]}", _with_option(base, extra), valid, (names,))
        roll = rng.random()
        if roll < 0.15:  # huge sweeps, refused on their count before expanding
            n = rng.choice([10**6, 10**8, 10**12])
            if rng.random() < 0.5:
                text = f'scenario = "unaided"\nsampling = "latin-hypercube"\ncases = {n}\n'
                text += '[[vary]]\nkey = "subject.mass_kg"\nrange = [50.0, 90.0]\n'
            else:
                text = 'scenario = "unaided"\nsampling = "grid"\n'
                for key in ("subject.mass_kg", "subject.height_m", "duration_s"):
                    lo, hi = {"subject.mass_kg": (50, 90), "subject.height_m": (1.5, 1.9),
                              "duration_s": (1.5, 2.5)}[key]
                    text += f'[[vary]]\nkey = "{key}"\nrange = [{lo}, {hi}]\nsteps = {n}\n'
            return Case(f"sweep huge {n}", base, {"sw.toml": text.encode()}, ("sw.toml",))
        if roll < 0.3:  # a broken scenario file named by the sweep
            raw, what = broken_toml(rng, UNAIDED, REQUIRED_SCENARIO)
            text = SPEC.replace('scenario = "unaided"', 'scenario = "base.toml"')
            return Case(f"sweep scenario {what}", base, {"sw.toml": text.encode(),
                                                         "base.toml": raw},
                        ("base.toml", "sw.toml"))
        raw, what = broken_toml(rng, SPEC, REQUIRED_SPEC)
        return Case(f"sweep {what}", base, {"sw.toml": raw}, ("sw.toml",))
    if command == "validate":
        base = ["validate", "--motion", "m.mot", "--mass", "70", "--height", "1.75",
                "--out", "out"]
        valid = {"m.mot": COORDINATES_MOT.encode()}
        roll = rng.random()
        if roll < 0.25:
            extra, names = rng.choice(OPTION_BREAKS["validate"])
            return Case(f"validate {extra[:2]}", _with_option(base, extra), valid, (names,))
        if roll < 0.4:
            raw, what = broken_table(rng, FORCES_MOT)
            return Case(f"validate --forces {what}", base + ["--forces", "f.mot"],
                        {**valid, "f.mot": raw}, ("f.mot",))
        if roll < 0.5:
            raw, what = broken_toml(rng, UNAIDED, REQUIRED_SCENARIO)
            return Case(f"validate --scenario {what}", base + ["--scenario", "s.toml"],
                        {**valid, "s.toml": raw}, ("s.toml",))
        raw, what = broken_table(rng, COORDINATES_MOT)
        return Case(f"validate {what}", base, {"m.mot": raw}, ("m.mot",))
    if command == "segment":
        base = ["segment", "m.mot"]
        valid = {"m.mot": COORDINATES_MOT.encode()}
        roll = rng.random()
        if roll < 0.15:
            extra, names = rng.choice(OPTION_BREAKS["segment"])
            return Case(f"segment {extra}", base + extra, valid, (names,))
        if roll < 0.4:
            raw, what = broken_table(rng, FORCES_MOT)
            return Case(f"segment --forces {what}", base + ["--forces", "f.mot"],
                        {**valid, "f.mot": raw}, ("f.mot",))
        raw, what = broken_table(rng, COORDINATES_MOT)
        return Case(f"segment {what}", base, {"m.mot": raw}, ("m.mot",))
    if command == "inverse-dynamics":
        base = ["inverse-dynamics", "--model", "human-3r", "--motion", "r.csv",
                "--out", "tau.csv"]
        valid = {"r.csv": MOTION_CSV.encode()}
        roll = rng.random()
        if roll < 0.2:
            extra, names = rng.choice(OPTION_BREAKS["inverse-dynamics"])
            return Case(f"inverse-dynamics {extra[:2]}", _with_option(base, extra), valid,
                        (names,))
        if roll < 0.45:
            raw, what = broken_toml(rng, MODEL, REQUIRED_MODEL)
            return Case(f"inverse-dynamics --model {what}", _with_option(base, ["--model",
                        "mdl.toml"]), {**valid, "mdl.toml": raw}, ("mdl.toml",))
        raw, what = broken_table(rng, MOTION_CSV)
        return Case(f"inverse-dynamics {what}", base, {"r.csv": raw}, ("r.csv",))
    assert command == "model show"
    if rng.random() < 0.1:
        extra, names = rng.choice(OPTION_BREAKS["model show"])
        return Case(f"model show {extra}", ["model", "show", *extra], {}, (names,))
    raw, what = broken_toml(rng, MODEL, REQUIRED_MODEL)
    return Case(f"model show {what}", ["model", "show", "mdl.toml"], {"mdl.toml": raw},
                ("mdl.toml",))


def generate(seed: int, n: int) -> list[Case]:
    rng = random.Random(seed)
    return [case_for(COMMANDS[i % len(COMMANDS)], rng, i) for i in range(n)]


CASES = generate(SEED, N_CASES)


# --- running -------------------------------------------------------------------------------


def _sentinel(*_: Any, **__: Any) -> Any:
    raise Reached()


@pytest.fixture
def guarded(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every expensive step raises Reached instead of running."""
    import sitstand.batch.run
    import sitstand.cli.inverse_dynamics
    import sitstand.cli.model
    import sitstand.cli.predict
    import sitstand.measured.segment
    import sitstand.measured.validate
    import sitstand.scenarios.predict

    monkeypatch.setattr(sitstand.scenarios.predict, "solve", _sentinel)
    monkeypatch.setattr(sitstand.batch.run, "run_sweep", _sentinel)
    monkeypatch.setattr(sitstand.measured.segment, "segment_recording", _sentinel)
    monkeypatch.setattr(sitstand.measured.validate, "segment_recording", _sentinel)
    monkeypatch.setattr(sitstand.cli.model, "Console", _sentinel)

    class NoInverseDynamics:
        build = staticmethod(_sentinel)

    monkeypatch.setattr(sitstand.cli.inverse_dynamics, "InverseDynamics", NoInverseDynamics)


def run_main(args: list[str]) -> tuple[int | None, str]:
    """``sitstand ARGS`` in-process: (exit status, or None if a sentinel was reached; output)."""
    runner = CliRunner()
    with runner.isolation() as (_, _, output):
        try:
            main(args)
            code: int | None = 0
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except Reached:
            code = None
        except Exception as exc:  # a traceback for the user: report it as such
            import traceback

            return -1, "Traceback:\n" + "".join(traceback.format_exception(exc))
        text = output.getvalue().decode(errors="replace")
    return code, text


def _tree(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}


def check(case: Case, folder: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """Run one case in ``folder``; returns "refused" or "valid" (the sentinel), or fails."""
    folder.mkdir()
    for name, raw in case.files.items():
        if raw is None:
            (folder / name).mkdir()
        else:
            (folder / name).write_bytes(raw)
    before = _tree(folder)
    monkeypatch.chdir(folder)
    start = time.perf_counter()
    code, text = run_main(case.args)
    elapsed = time.perf_counter() - start
    if code is None:
        return "valid"
    lines = [ln for ln in text.splitlines() if ln.strip()]
    where = f"{case.label}: {case.args[:6]}\n{text[-3000:]}"
    assert "Traceback" not in text, where
    assert code == 2, where
    assert len(lines) == 1, where
    assert any(n in lines[0] for n in case.names), where
    assert lines[0].startswith("error: "), where
    assert elapsed < TIME_LIMIT_S, f"{where}\n{elapsed:.1f} s"
    assert _tree(folder) == before, f"{where}\nwrote {sorted(_tree(folder) - before)}"
    return "refused"


@pytest.mark.parametrize("command", COMMANDS)
def test_malformed_inputs_are_refused_in_one_line(
    command: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, guarded: None
) -> None:
    cases = [c for c in CASES if _command_of(c) == command]
    assert cases
    outcomes = [check(c, tmp_path / f"case{i}", monkeypatch) for i, c in enumerate(cases)]
    valid = [c.label for c, o in zip(cases, outcomes, strict=True) if o == "valid"]
    assert len(valid) <= max(2, len(cases) // 10), f"valid by accident: {valid}"


def _command_of(case: Case) -> str:
    return "model show" if case.args[0] == "model" else case.args[0]


def test_the_fuzz_covers_every_command_with_enough_cases() -> None:
    counts = {c: sum(_command_of(k) == c for k in CASES) for c in COMMANDS}
    assert sum(counts.values()) >= min(N_CASES, 500)
    assert all(n >= N_CASES // len(COMMANDS) for n in counts.values()), counts


# --- the issue's examples, and the encodings that are read ----------------------------------


def one_line_error(args: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                   files: dict[str, bytes]) -> str:
    folder = tmp_path / "run"
    folder.mkdir(parents=True)
    for name, raw in files.items():
        (folder / name).write_bytes(raw)
    monkeypatch.chdir(folder)
    start = time.perf_counter()
    code, text = run_main(args)
    assert time.perf_counter() - start < 1.0, text
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1, text
    return lines[0]


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ("[subject.segments.hat]\nmass_kg = 1e6\n", "subject.segments.hat.mass_kg: the segments "
         "weigh"),
        ("[subject.segments.thigh]\nlength_m = 2.0\n", "thigh.length_m: 2 m is not within 0.5-2"),
        ("segments = 100000\n", "segments: at most 64, got 100000"),
        ("samples = 10000000\n", "samples: at most 2000, got 10000000"),
        ("starts = 100000\n", "starts: at most 200, got 100000"),
        ("duration_s = 60.0\n", "duration_s: at most 20 s"),
        ("[criterion]\nelegance = 1.0\n", "criterion.elegance: unknown criterion"),
        ('name = "../../etc"\n', "name: '../../etc' is not a usable name"),
        ('name = "two\\nlines"\n', "is not a usable name"),
    ],
)
def test_the_issues_examples(change: str, message: str, tmp_path: Path,
                             monkeypatch: pytest.MonkeyPatch, guarded: None) -> None:
    data = tomllib.loads(UNAIDED)
    data.update(tomllib.loads(change))
    line = one_line_error(["predict", "--scenario", "s.toml", "--out", "out"], tmp_path,
                          monkeypatch, {"s.toml": dumps(data).encode("utf-16")})
    assert line.startswith("error: s.toml: ") and message in line, line


def test_the_duration_advice_shortens_a_long_rise(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, guarded: None
) -> None:
    data = tomllib.loads(UNAIDED)
    data["duration_s"] = 20.0  # the hip's start rate then overshoots its range
    data["segments"] = 8  # (with 16 the first span is short enough for 20 s)
    line = one_line_error(["predict", "--scenario", "s.toml", "--out", "out"], tmp_path,
                          monkeypatch, {"s.toml": dumps(data).encode()})
    assert "duration_s: with T = 20 s" in line and "shorten T to at most" in line, line
    t_max = float(re.search(r"at most ([0-9.]+) s", line).group(1))  # type: ignore[union-attr]
    data["duration_s"] = t_max - 0.05  # the advice fixes it
    from sitstand.scenarios.scenario import parse_scenario

    assert parse_scenario(data).duration_s == pytest.approx(t_max - 0.05)


def test_a_huge_sweep_is_refused_on_its_count_before_expanding(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, guarded: None
) -> None:
    text = 'scenario = "unaided"\n' + "".join(
        f'[[vary]]\nkey = "{k}"\nrange = [{lo}, {hi}]\nsteps = 1000000\n'
        for k, lo, hi in (("subject.mass_kg", 50, 90), ("subject.height_m", 1.5, 1.9))
    )
    line = one_line_error(["sweep", "--spec", "sw.toml", "--out", "out"], tmp_path, monkeypatch,
                          {"sw.toml": text.encode()})
    assert "sw.toml: cases: at most 100000, the sweep has 1000000000000" in line, line


def test_compare_refuses_an_unaided_scenario_as_design_does(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, guarded: None
) -> None:
    for command in ("compare", "design"):
        line = one_line_error([command, "--scenario", "unaided", "--out", "out"], tmp_path /
                              command, monkeypatch, {})
        assert "--scenario: unaided: has no device" in line, line


@pytest.mark.parametrize("encoding", ["utf-8", "utf-8-sig", "utf-16", "utf-16-le", "utf-16-be"])
def test_text_files_are_read_in_utf8_and_utf16_with_a_bom(encoding: str, tmp_path: Path) -> None:
    from sitstand.body.human import Subject, human_chain, three_link_body
    from sitstand.io.inputs import read_text
    from sitstand.io.modelfile import load_model
    from sitstand.io.motion import read_motion
    from sitstand.io.opensim_files import read_storage
    from sitstand.scenarios.scenario import load_scenario

    def write(name: str, text: str) -> Path:
        raw = text.encode(encoding)
        bom = {"utf-16-le": codecs.BOM_UTF16_LE, "utf-16-be": codecs.BOM_UTF16_BE}
        (tmp_path / name).write_bytes(bom.get(encoding, b"") + raw)
        return tmp_path / name

    assert read_text(write("t.txt", "héllo\n")) == "héllo\n"
    assert load_scenario(write("s.toml", UNAIDED)).segments == load_scenario("unaided").segments
    assert load_model(write("m.toml", MODEL)).chain.n == 3
    motion = read_motion(write("r.csv", MOTION_CSV), human_chain(three_link_body(Subject())))
    assert motion.q.shape == (41, 3)
    assert read_storage(write("m.mot", COORDINATES_MOT)).time.size == 31


def test_unreadable_files_are_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sitstand.io.inputs import read_text

    (tmp_path / "d.toml").mkdir()
    with pytest.raises(InputError, match=r"d.toml: is a folder, not a file$"):
        read_text(tmp_path / "d.toml")
    with pytest.raises(InputError, match=r"gone.toml: no such file$"):
        read_text(tmp_path / "gone.toml")
    locked = tmp_path / "locked.toml"
    locked.write_text("x = 1\n")

    def denied(self: Path) -> bytes:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(InputError, match=r"locked.toml: cannot read: permission denied$"):
        read_text(locked)


def test_a_generated_case_is_reproducible() -> None:
    a, b = generate(7, 40), generate(7, 40)
    assert [(c.args, c.files) for c in a] == [(c.args, c.files) for c in b]




def test_the_command_line_refuses_before_loading_the_heavy_modules(tmp_path: Path) -> None:
    """A refusal within a second: matplotlib, SciPy's interpolation and Dask (seconds to
    import on a loaded machine) are not loaded by the command line until the inputs are
    read."""
    import subprocess
    import sys

    (tmp_path / "s.toml").write_bytes(b"\xff\xfe junk")
    code = (
        "import sys\nfrom sitstand.cli import main\n"
        "for args in (['predict', '--scenario', 's.toml', '--out', 'o'],\n"
        "             ['sweep', '--spec', 's.toml', '--out', 'o'], ['segment', 's.toml'],\n"
        "             ['validate', '--motion', 's.toml', '--mass', '70', '--height', '1.7',\n"
        "              '--out', 'o']):\n"
        "    try:\n        main(args)\n    except SystemExit:\n        pass\n"
        "heavy = [m for m in ('matplotlib', 'dask', 'scipy.interpolate', 'scipy.stats')\n"
        "         if m in sys.modules]\nprint(heavy)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=tmp_path, timeout=120)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
