"""Expanding a sweep into cases, each with a content hash (``case_id``).

**Grid**: the full product of every key's values (``values``, or ``steps`` points across
``range``), the first key varying slowest.

**Latin hypercube**: ``cases`` samples of the keys that are not ``cross``-ed, from
:class:`scipy.stats.qmc.LatinHypercube` seeded with the sweep's ``seed`` (one dimension
per key, in file order). A unit coordinate u becomes ``low + u (high − low)`` for a
number range, the integer ``low + ⌊u (high − low + 1)⌋`` for an integer range, and
``values[⌊u · len(values)⌋]`` for a list. Each sample is then run with every combination
of the crossed keys (``cross = true``), the crossed keys varying fastest.

**case_id**: the first 16 hex digits of the SHA-256 of the case's fully resolved scenario
(every field, arrays as exact floats; the label ``name`` and the file's text
``source_text`` excluded) — not of its index or
of how it was sampled. Two sweeps that reach the same scenario share the case; a case
that appears twice within one sweep (e.g. a hypercube over lists only) is run once and
kept at its first index. In a sweep with ``warm_start`` a case's result depends on the
representative it starts from too, and its id says so (:func:`warm_cases`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitstand.batch.spec import KEYS, SweepSpec, Vary, grid_values, resolve
from sitstand.errors import InputError
from sitstand.scenarios.scenario import Scenario

HASH_VERSION = "sitstand-case-2"
"""Bumped when a case's result changes for the same scenario: 2, the feet became a
unilateral contact with the centre of pressure in the foot (a journal of version 1 holds
rises that need not be physically possible, and must not be resumed into)."""


@dataclass(frozen=True)
class Case:
    """One experiment of a sweep.

    Attributes:
        index: position in the sweep (rows are sorted by it).
        case_id: content hash of ``scenario`` (16 hex digits).
        values: the varied keys' values for this case (dotted key -> value; keys that do
            not apply to its scenario are absent).
        scenario: the resolved scenario to predict.
    """

    index: int
    case_id: str
    values: dict[str, Any]
    scenario: Scenario


@dataclass(frozen=True)
class Expansion:
    """The cases of a sweep and how many duplicates were dropped."""

    cases: tuple[Case, ...]
    duplicates: int


def expand(spec: SweepSpec) -> Expansion:
    """All cases of a sweep, validated (raises InputError naming the case's values)."""
    combos = _combinations(spec)
    out: list[Case] = []
    seen: set[str] = set()
    duplicates = 0
    for values in combos:
        scenario, applied = resolve(spec, values)
        cid = case_id(scenario)
        if cid in seen:
            duplicates += 1
            continue
        seen.add(cid)
        out.append(Case(len(out), cid, applied, scenario))
    return Expansion(tuple(out), duplicates)


def _combinations(spec: SweepSpec) -> list[dict[str, Any]]:
    if spec.sampling == "grid":
        keys = [v.key for v in spec.vary]
        grids = [grid_values(v) for v in spec.vary]
        return [dict(zip(keys, combo)) for combo in itertools.product(*grids)]
    sampled = [v for v in spec.vary if not v.cross]
    crossed = [v for v in spec.vary if v.cross]
    assert spec.cases is not None
    if sampled:
        # Imported here: SciPy's stats took 0.6-0.8 s to load, which every sweep worker
        # paid (it imports this module with the worker's task) and never used.
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(sampled), seed=spec.seed).random(spec.cases)
    else:
        unit = np.zeros((1, 0))
    cross_keys = [v.key for v in crossed]
    cross_grid = list(itertools.product(*[list(v.values or ()) for v in crossed]))
    out = []
    for row in unit:
        base = {v.key: _from_unit(v, float(u)) for v, u in zip(sampled, row)}
        for combo in cross_grid:
            values = dict(base)
            values.update(zip(cross_keys, combo))
            # file order of keys, whatever was sampled or crossed
            out.append({v.key: values[v.key] for v in spec.vary})
    return out


def _from_unit(v: Vary, u: float) -> Any:
    if v.values is not None:
        k = min(int(math.floor(u * len(v.values))), len(v.values) - 1)
        return v.values[k]
    assert v.range is not None
    low, high = v.range
    if KEYS[v.key].kind == "int":
        return int(min(low + math.floor(u * (high - low + 1)), high))
    return low + u * (high - low)


def warm_cases(cases: tuple[Case, ...], representatives: list[Scenario]) -> tuple[Case, ...]:
    """The cases of a warm-started sweep: each ``case_id`` is the hash of the case's own id
    and its representative's (the case of its structure that it is re-solved from,
    :func:`sitstand.batch.run.representatives`), so that no row of a cold sweep, or of
    another representative, is taken for one of these (the journal resumes by id)."""
    out = []
    for case, rep in zip(cases, representatives, strict=True):
        text = f"{HASH_VERSION}:warm:{case.case_id}:{case_id(rep)}"
        warm_id = hashlib.sha256(text.encode()).hexdigest()[:16]
        out.append(dataclasses.replace(case, case_id=warm_id))
    return tuple(out)


def case_id(scenario: Scenario) -> str:
    """Content hash of a resolved scenario: 16 hex digits of SHA-256 of its canonical JSON."""
    payload = {"hash": HASH_VERSION, "scenario": canonical(scenario)}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def canonical(scenario: Scenario) -> dict[str, Any]:
    """The scenario as plain JSON data (floats exact via repr), without its ``name``."""
    data = _plain(scenario)
    assert isinstance(data, dict)
    data.pop("name", None)
    data.pop("source_text", None)  # a display copy of the file, not an input
    return data


def _plain(x: Any) -> Any:
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: _plain(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, np.ndarray):
        return [_plain(v) for v in x.tolist()]
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, (bool, str, int)) or x is None:
        return x
    if isinstance(x, (float, np.floating)):
        f = float(x)
        if not math.isfinite(f):
            raise InputError(f"scenario: non-finite value {f} cannot be hashed")
        # repr is the shortest string that reads back to the same double: exact.
        return {"f": repr(f)}
    if isinstance(x, np.integer):
        return int(x)
    raise TypeError(f"cannot hash {type(x).__name__}")
