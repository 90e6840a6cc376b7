"""The support strategies side by side, for one person and one task (issue 17).

The study's Fig. 4.1 sketches several ways to help someone stand up and models one, the
device. This module predicts the same rise (the ``unaided`` preset's boundary
conditions, duration, joint ranges and discretisation, the same subject) with each
strategy and compares it with the unaided rise:

==============  =========================================  ==================================
strategy        preset                                     load it puts elsewhere
==============  =========================================  ==================================
``armrests``    ``armrests``: hands push on the armrests    hand force; shoulder, elbow torque
``grab-bar``    ``grab-bar``: hands on a bar in front       hand force; shoulder, elbow torque
``knee-assist`` ``knee-assist``: knee exoskeleton spring   the exoskeleton's knee torque
``helper``      ``helper``: a lift at a gait belt           the helper's force
``device``      ``aided-spring``: the study's device        the push under the armpits
==============  =========================================  ==================================

Each entry of :func:`strategy_table` has exactly the issue's keys; reductions are in per
cent of the unaided rise (positive: the strategy lowers it), as
:func:`sitstand.scenarios.predict.comparison` computes them. ``arm_load_body_weight_share``
is the largest force the strategy puts on the upper body from outside, over body weight:
the hands' force on armrests or bar, the device's ground force (it pushes under the
armpits), the helper's lift; 0 for the knee exoskeleton (its load is a knee torque,
reported in the details).

``effort_reduction_pct`` counts the arms' work: the effort is the integral of the squared
torques of ankle, knee and hip plus, with hands on a support, the shoulder's and elbow's
(as charged in the criterion, :mod:`sitstand.scenarios.arm_support`), against the
unaided rise's ankle, knee and hip.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from sitstand.body.human import Subject, three_link_body
from sitstand.report.parallel import run_jobs
from sitstand.scenarios.predict import (
    Prediction,
    comparison,
    prepare,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario, check_scenario, load_preset

STRATEGIES = {"armrests": "armrests", "grab-bar": "grab-bar", "knee-assist": "knee-assist",
              "helper": "helper", "device": "aided-spring"}
"""Strategy name -> its preset."""
SOLVE_ORDER = ("device", "armrests", "grab-bar", "helper", "knee-assist")
"""The strategies by their cost, the longest first: measured build and solve in the
command's pool, warm / with an empty compiled-C cache (tcc installed), 2.5 / 4.5 s (the
device: two problems), 1.1 / 2.7 s (armrests), 0.8 / 2.0 s (grab bar), 0.3 / 0.55 s
(helper), 0.3 / 0.6 s (knee assist); the unaided rise before the device, 0.4 / 1.3 s."""

HANDS_ON_SUPPORT = ("armrests", "grab-bar")
"""The strategies that do not start from the unaided motion: from it (arms idle, the
hand-off early) the armrests' solve took 44 iterations, 4.2 s, to a worse optimum (effort
8117 against 7059 from the default start; 16 iterations, 1.4 s), measured on the default
subject."""

TABLE_KEYS = ("strategy", "status", "knee_peak_reduction_pct", "hip_peak_reduction_pct",
              "ankle_peak_reduction_pct", "effort_reduction_pct", "arm_load_body_weight_share",
              "valid")
"""The keys of every ``strategies.json`` entry (issue 17), in this order."""


@dataclass
class StrategyRun:
    """One strategy's solved rise.

    Attributes:
        name: the strategy.
        prediction: its prediction (its trajectory has the strategy's help: hand,
            helper or exoskeleton).
    """

    name: str
    prediction: Prediction


def task_scenarios(subject: Subject, duration_s: float | None = None,
                   starts: int | None = None, names: Sequence[str] | None = None,
                   ) -> tuple[Scenario, dict[str, Scenario]]:
    """The unaided rise and each strategy's scenario (``names``, default all, in the order
    of :data:`STRATEGIES`) for one subject and task.

    Every strategy takes the unaided rise's boundary conditions, duration, joint limits,
    discretisation and seed (as :func:`sitstand.scenarios.predict.unaided_twin` does for
    the device),
    so the comparison differs by the strategy alone.

    Raises:
        InputError: from :func:`check_scenario`, naming ``--duration`` when a duration
            does not fit the boundary rates.
    """
    base = load_preset("unaided").with_subject(subject)
    if duration_s is not None:
        base = replace(base, duration_s=duration_s)
        check_scenario(base, "--duration")
    if starts is not None:
        base = replace(base, starts=starts)
    out = {}
    for name, preset in STRATEGIES.items():
        if names is not None and name not in names:
            continue
        sc = load_preset(preset)
        sc = replace(sc, subject=subject, boundary=base.boundary, duration_s=base.duration_s,
                     duration_range_s=None, limits=replace(sc.limits, q_min=base.limits.q_min,
                                                           q_max=base.limits.q_max),
                     segments=base.segments, samples=base.samples, seed=base.seed,
                     starts=base.starts if starts is None else starts)
        check_scenario(sc, "--duration" if duration_s is not None else name)
        out[name] = sc
    return base, out


def solve_strategies(
    subject: Subject,
    duration_s: float | None = None,
    starts: int | None = None,
    progress: Callable[[str], None] | None = None,
    names: Sequence[str] | None = None,
    meanwhile: Callable[[], Any] | None = None,
) -> tuple[StrategyRun, list[StrategyRun]]:
    """Solve the unaided rise and each strategy from its seeded starts and (but for the
    hands on a support, see below) from the unaided motion, one more start: those
    strategies' problems contain the unaided rise when their help is nil.

    Args:
        meanwhile: the caller's own work, done in this process while the solves run in
            others (:func:`~sitstand.report.parallel.run_jobs`).
    """
    say = progress or (lambda _text: None)
    base, scenarios = task_scenarios(subject, duration_s, starts, names)
    # Side by side, a forked process a core (each solves its own starts one after the
    # other): independent problems, so the same answers as one after the other here
    # (run_jobs falls back to that where it cannot fork). The unaided rise first; the
    # strategies that start from its motion wait for it, the hands-on ones start at once
    # on the second core. Then the longest first (SOLVE_ORDER), so that no core idles at
    # the end.
    say(f"unaided, {', '.join(scenarios)}: solving")
    order = sorted(scenarios, key=SOLVE_ORDER.index)
    jobs = [partial(_unaided, base)] + [partial(_strategy, name, scenarios[name])
                                        for name in order]
    needs = {1 + k: 0 for k, name in enumerate(order) if name not in HANDS_ON_SUPPORT}
    unaided, *solved = run_jobs(jobs, needs=needs, meanwhile=meanwhile)
    say(f"unaided: {unaided.prediction.status}")
    by_name = dict(zip(order, solved, strict=True))
    runs = [by_name[name] for name in scenarios]
    for run in runs:
        say(f"{run.name}: {run.prediction.status}")
    return unaided, runs


def _unaided(base: Scenario) -> StrategyRun:
    return StrategyRun("unaided", prepare(base).predict())


def _strategy(name: str, sc: Scenario, unaided: StrategyRun | None = None) -> StrategyRun:
    start_from = None if unaided is None else unaided.prediction
    return StrategyRun(name, prepare(sc).predict(start_from=start_from))


def loads(run: StrategyRun) -> dict[str, Any]:
    """The load a strategy puts elsewhere, on the dense reported grid (201 samples):
    peak force (N and share of body weight) or exoskeleton torque (N·m), and its design."""
    p = run.prediction
    sc = p.scenario
    weight = three_link_body(sc.subject).weight_N
    out: dict[str, Any] = {"design": dict(p.summary.get("design", {}))}
    if sc.device is not None:
        force = float(np.max(p.trajectory["tip_grf_y_N"]))
        out.update(kind="device push under the armpits (its ground force, vertical)",
                   peak_force_N=force, body_weight_share=force / weight,
                   peak_device_force_N=p.summary["peak_device_force_N"])
        return out
    assist = sc.assist
    if assist is None:
        out.update(kind="none", body_weight_share=0.0)
        return out
    traj = p.trajectory
    if assist.kind in ("armrests", "grab-bar"):
        s = p.summary  # the arms' peaks (predict's _add_arms), on the same grid
        out.update(kind=f"both hands on the {'armrests' if assist.kind == 'armrests' else 'bar'}",
                   peak_force_N=s["peak_hand_force_N"],
                   body_weight_share=s["hand_force_body_weight_share"],
                   peak_shoulder_torque_Nm=s["peak_abs_torque_arms_Nm"]["shoulder"],
                   peak_elbow_torque_Nm=s["peak_abs_torque_arms_Nm"]["elbow"],
                   shoulder_strength_use_pct=float(
                       100 * np.max(np.abs(traj["shoulder_strength_use"]))),
                   elbow_strength_use_pct=float(100 * np.max(np.abs(traj["elbow_strength_use"]))),
                   handoff_s=float(p.best.design["handoff_s"]))
        return out
    if assist.kind == "helper":
        F = np.column_stack([traj["helper_force_x_N"], traj["helper_force_y_N"]])
        size = np.hypot(F[:, 0], F[:, 1])
        out.update(kind="helper's lift at a gait belt", peak_force_N=float(size.max()),
                   body_weight_share=float(size.max() / weight),
                   helper_force_N=F.tolist())
    else:
        E = traj["knee_assist_tau_Nm"]
        out.update(kind=f"knee exoskeleton ({assist.kind}) extension torque, both knees",
                   peak_torque_Nm=float(np.max(np.abs(E))), body_weight_share=0.0,
                   assist_torque_Nm=E.tolist())
    return out


def arm_effort(run: StrategyRun) -> float:
    """The shoulder's and elbow's share of the effort as charged (N²·m²·s; 0 without
    hands on a support), on the reported grid (the summary's ``dynamic_effort_arms``)."""
    return float(run.prediction.summary.get("dynamic_effort_arms", 0.0))


def strategy_entry(unaided: Prediction, run: StrategyRun) -> dict[str, Any]:
    """One ``strategies.json`` entry (exactly :data:`TABLE_KEYS`)."""
    c = comparison(unaided, run.prediction)
    before = unaided.summary["dynamic_effort_human_joints"]
    after = run.prediction.summary["dynamic_effort_human_joints"] + arm_effort(run)
    c["effort_reduction_pct"] = 100.0 * (before - after) / before if before else 0.0
    entry = {
        "strategy": run.name,
        "status": run.prediction.status,
        **{f"{j}_peak_reduction_pct": float(c[f"{j}_peak_reduction_pct"]) for j in
           ("knee", "hip", "ankle")},
        "effort_reduction_pct": float(c["effort_reduction_pct"]),
        "arm_load_body_weight_share": float(loads(run)["body_weight_share"]),
        "valid": bool(run.prediction.summary["valid"]) and bool(unaided.summary["valid"]),
    }
    return {k: entry[k] for k in TABLE_KEYS}


def strategy_table(unaided: StrategyRun, runs: list[StrategyRun]) -> list[dict[str, Any]]:
    return [strategy_entry(unaided.prediction, r) for r in runs]


def details(unaided: StrategyRun, runs: list[StrategyRun]) -> dict[str, Any]:
    """Everything behind the table: each rise's peaks, effort, loads and validity."""

    def one(run: StrategyRun) -> dict[str, Any]:
        s = run.prediction.summary
        load = loads(run)
        load.pop("helper_force_N", None)
        load.pop("assist_torque_Nm", None)
        return {
            "strategy": run.name,
            "scenario": run.prediction.scenario.name,
            "status": s["status"],
            "valid": s["valid"],
            "first_failed_check": s["first_failed_check"],
            "peak_abs_torque_Nm": s["peak_abs_torque_Nm"],
            "dynamic_effort_human_joints": s["dynamic_effort_human_joints"],
            "dynamic_effort_arms": arm_effort(run),
            "capacity_use_pct": s["capacity_use_pct"],
            "feet_grf_vertical_N": s["feet_grf_vertical_N"],
            "load_elsewhere": load,
        }

    sc = unaided.prediction.scenario
    return {
        "subject": {"mass_kg": sc.subject.mass_kg, "height_m": sc.subject.height_m,
                    "sex": sc.subject.sex, "age_years": sc.subject.age_years,
                    "strength": {j: sc.subject.strength_factor(j) for j in HUMAN_JOINTS}},
        "duration_s": sc.duration_s,
        "body_weight_N": three_link_body(sc.subject).weight_N,
        "unaided": one(unaided),
        "strategies": [one(r) for r in runs],
    }
