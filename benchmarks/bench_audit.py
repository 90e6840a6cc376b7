"""The validity audit's share of a prediction (scenarios/validity.py).

Target: the audit (the dense-grid evaluation of the solution plus every check,
``Predictor.audit``) costs at most 5 % of ``Predictor.predict``'s wall time, for the
unaided and the aided-spring presets at their default starts. Both are measured in the
same run; the audit is timed as the best of 20 calls, ``predict`` as the best of 2.
For context, also against a one-start ``predict`` (not the target's measure). Most of
the aided audit was the loop's closure under ``Function.map`` (~20 ms); it is now one
NumPy pass (``sitstand.mechanism.numpy_function``), ~2 ms for the whole aided audit.
"""

from __future__ import annotations

import time

from timing import best_of

from sitstand.optimize import BoundaryConditions
from sitstand.scenarios.model import parameters_for
from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import load_scenario

TARGET_PCT = 5.0


def _share(name: str) -> list[tuple[str, float, str]]:
    scenario = load_scenario(name)
    predictor = prepare(scenario)
    walls = []
    for _ in range(2):
        start = time.perf_counter()
        prediction = predictor.predict()
        walls.append(time.perf_counter() - start)
    wall = min(walls)
    single = best_of(lambda: predictor.predict(starts=1), repeats=2)
    b = scenario.boundary
    boundary = BoundaryConditions(q_start=b.q_start, q_end=b.q_end, qd_start=b.qd_start,
                                  qd_end=b.qd_end)
    P = predictor.compiled.arguments(parameters=parameters_for(scenario), boundary=boundary,
                                     duration=scenario.duration_s)["p"]
    best = prediction.best
    audit = best_of(lambda: predictor.audit(scenario, best, P), repeats=20)
    pr = predictor.compiled.problem
    grid = pr.dense_factor * (pr.samples - 1) + 1
    return [
        (f"{name}: predict, {scenario.starts} starts (wall)", wall, "s"),
        (f"{name}: audit ({grid} times, {len(prediction.checks)} checks)", audit * 1e3, "ms"),
        (f"{name}: audit / predict", 100.0 * audit / wall, "%"),
        (f"{name}: (context) predict, 1 start (wall)", single, "s"),
        (f"{name}: (context) audit / predict with 1 start", 100.0 * audit / single, "%"),
    ]


def run() -> list[tuple[str, float, str]]:
    rows = []
    for name in ("unaided", "aided-spring"):
        rows += _share(name)
    rows.append(("audit ≤ 5 % of predict: target", TARGET_PCT, "%"))
    return rows
