"""The designer's solver worker in this process (issue 16): kept rises and nearest starts.

A worker keeps the valid rises it solved, per build. A design solved before is answered
with its kept rise; any other starts warm from the kept rise nearest to it. The unaided
preset (ms a solve).
"""

from __future__ import annotations

import copy

import pytest

from sitstand.designer import worker
from sitstand.designer.state import default_bases, design_from_request
from sitstand.designer.worker import Solver, change, design_point

BASES = default_bases()
BASE = {**BASES["unaided"].defaults(), "starts": 1}


def _request(mass_factor: float = 1.0, height_factor: float = 1.0,
             knee: float | None = None) -> dict:
    r = copy.deepcopy(BASE)
    r["subject"]["mass_kg"] *= mass_factor
    r["subject"]["height_m"] *= height_factor
    if knee is not None:
        r["strength"]["knee"] = knee
    return r


def _design(request: dict):
    return design_from_request(request, BASES)


def _starts(solver: Solver, monkeypatch: pytest.MonkeyPatch) -> list:
    """Records the ``previous`` of every warm re-solve of ``solver``'s unaided build."""
    _, predictor, _ = solver.predictor(_design(BASE).scenario)
    seen: list = []
    resolve = predictor.resolve

    def recording(scenario, previous):
        seen.append(previous)
        return resolve(scenario, previous)

    monkeypatch.setattr(predictor, "resolve", recording)
    return seen


def test_change_counts_each_number_that_moves():
    point = {name: design_point(_design(r).scenario) for name, r in {
        "base": _request(), "knee": _request(knee=0.9),
        "knee and stature": _request(height_factor=1.02, knee=0.9),
        "stature": _request(height_factor=1.02)}.items()}
    assert change(point["base"], point["base"]) == 0.0
    # the knee's strength alone is nearer the default than stature and strength together
    assert change(point["knee"], point["base"]) < change(point["knee"], point["stature"])
    assert change(point["knee"], point["knee and stature"]) < change(
        point["knee"], point["stature"])


def test_a_design_solved_before_is_answered_with_its_kept_rise(monkeypatch):
    solver = Solver()
    first, _, info = solver.solve(_design(BASE))
    assert info["method"] == "cold" and first.success
    seen = _starts(solver, monkeypatch)
    heavier, _, info = solver.solve(_design(_request(mass_factor=1.03)))
    assert info["method"] == "warm" and seen == [first]
    again, _, info = solver.solve(_design(BASE))
    assert info["method"] == "kept" and again is first and seen == [first]
    # 3 % lighter: the default (3 % away) is nearer than the heavier design (6 %), which
    # was solved last
    lighter, _, info = solver.solve(_design(_request(mass_factor=0.97)))
    assert info["method"] == "warm" and seen[-1] is first
    assert lighter.summary["subject"]["mass_kg"] == pytest.approx(0.97 * 70.0)
    # the zip export of the design on the page uses the rise kept for it
    assert solver.find(_design(_request(mass_factor=1.03)).scenario) is heavier


def test_a_worker_keeps_at_most_max_kept_rises_a_build(monkeypatch):
    monkeypatch.setattr(worker, "MAX_KEPT", 2)
    solver = Solver()
    for factor in (1.0, 1.01, 1.02):
        solver.solve(_design(_request(mass_factor=factor)))
    (kept,) = solver.kept.values()
    assert len(kept) == 2
    assert solver.find(_design(_request()).scenario) is None  # the oldest went first
    _, _, info = solver.solve(_design(_request(mass_factor=1.02)))
    assert info["method"] == "kept"


def test_the_answer_is_encoded_from_its_arrays_as_from_its_lists():
    """``prediction_bytes`` (orjson writing the NumPy arrays) is the document of
    ``prediction_json`` (the arrays made lists first), byte for byte: a NaN in a series
    written as null, a strided array as its values."""
    import numpy as np
    import orjson

    from sitstand.designer.results import prediction_bytes, prediction_json

    prediction, twin, info = Solver().solve(_design(BASE))
    prediction.trajectory["cop_x_m"][5] = np.nan  # a sample where the feet do not press
    prediction.trajectory["strided"] = np.arange(10.0)[::2]
    got = prediction_bytes(prediction, twin, "min-effort", info)
    assert got == orjson.dumps(prediction_json(prediction, twin, "min-effort", info))
    document = orjson.loads(got)
    assert document["trajectory"]["cop_x_m"][5] is None
    assert document["trajectory"]["strided"] == [0.0, 2.0, 4.0, 6.0, 8.0]
