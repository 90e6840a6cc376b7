"""Designing the device for a person who cannot rise alone (issue 13).

Targets (issue 13): ``design --goal within-capacity`` ≤ 10 s end to end; a strength sweep
of 9 strengths × 4 settings ≤ 30 s on 2 cores. Measured here:

* the within-capacity goal in the library (``design_for_goal``: the least peak push within
  strength, then the least effort), for the weak-knee example (knee at 52 %), builds
  included (from the JIT cache when warm), one seeded start each;
* the whole command, ``sitstand design --goal within-capacity --strength knee=0.52
  --starts 1`` (both headline rises, the goal, the results folder), in a subprocess;
* the strength sweep ``knee = 0.2 … 1.0`` (9) × {unaided, device at its best, device
  fixed at the weak-knee design, device fixed at the min-effort design}.

For context, the baseline in the same run: one unaided prediction with capacity on (a
solve of the same kind), to read the others as multiples of it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from sitstand.scenarios.cycle import spring_of
from sitstand.scenarios.feasibility import strength_sweep
from sitstand.scenarios.goals import design_for_goal, with_capacity
from sitstand.scenarios.predict import prepare, unaided_twin
from sitstand.scenarios.scenario import load_scenario

GOAL_TARGET_S = 10.0
SWEEP_TARGET_S = 30.0


def run() -> list[tuple[str, float, str]]:
    aided = replace(load_scenario("aided-spring"), starts=1)
    weak = aided.with_subject(replace(aided.subject, strength={"knee": 0.52}))
    start = time.perf_counter()
    prepare(with_capacity(unaided_twin(aided))).predict(processes=1)
    baseline = time.perf_counter() - start

    free = prepare(unaided_twin(weak)).predict(processes=1)
    start = time.perf_counter()
    goal = design_for_goal(weak, "within-capacity", free, starts=1)
    goal_s = time.perf_counter() - start

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "design"
        start = time.perf_counter()
        command = str(Path(sys.executable).with_name("sitstand"))
        subprocess.run([command, "design", "--goal",
                        "within-capacity", "--strength", "knee=0.52", "--starts", "1",
                        "--quiet", "--out", str(out)], check=False)
        command_s = time.perf_counter() - start

    min_effort = prepare(aided).predict(processes=1, start_from=[free])
    fixed = {"device_fixed": spring_of(goal.prediction),
             "device_min_effort": spring_of(min_effort)}
    start = time.perf_counter()
    sweep = strength_sweep(aided, "knee", [0.2 + 0.1 * k for k in range(9)], fixed, starts=1,
                           processes=2)
    sweep_s = time.perf_counter() - start
    rows = [
        ("(baseline) unaided rise within strength, 1 start", baseline, "s"),
        ("within-capacity goal, knee 0.52 (library, builds included)", goal_s, "s"),
        (f"  met: {goal.met}; least peak push", goal.least_push.summary["peak_device_force_N"]
         if goal.least_push else float("nan"), "N"),
        ("design --goal within-capacity --strength knee=0.52 (command)", command_s, "s"),
        ("within-capacity goal: target", GOAL_TARGET_S, "s"),
        ("strength sweep 9 × 4 (knee 0.2-1.0), 2 processes", sweep_s, "s"),
        ("strength sweep: target", SWEEP_TARGET_S, "s"),
        ("strength sweep / baseline", sweep_s / baseline, "×"),
    ]
    for setting in sweep.cells:
        low = sweep.lowest(setting)
        rows.append((f"  lowest knee strength that rises: {setting}",
                     float("nan") if low is None else low, ""))
    return rows
