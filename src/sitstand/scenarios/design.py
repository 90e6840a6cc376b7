"""Designing the device from predictions (thesis ch. 5): size the spring, check the tip,
and sweep the ground point and stiffness to see how the knee's relief depends on them.

The co-designed prediction (``aided-spring``: motion, stiffness, free length and ground
point optimised together) gives the force the device must give over its stroke; the
spring is sized from it (:func:`sitstand.device.design.size_spring`). The sweep fixes
the ground point and the stiffness at each grid point — one build, re-solved with them
as NLP parameters — and co-designs only the free length with the motion.

Every sweep point is solved from the problem's default start and warm from the
co-designed prediction (its motion and free length) and from any further predictions
given (the command gives the unaided rise, one of the headline's starts too). Its own
seeded starts would cost a multistart per point; one cold start alone found a worse
local optimum at the co-designed point itself (effort 10 719 against the headline's
7 834). The co-designed point is re-solved as the sweep's last row (``co_designed``),
so that the folder shows the sweep reproducing the headline (objective within 0.1 %,
tested).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from sitstand.device.design import SpringDesign, TipCheck, check_tip, size_spring
from sitstand.mechanism.chain import GRAVITY
from sitstand.report.parallel import run_jobs
from sitstand.scenarios.predict import Prediction, comparison, prepare
from sitstand.scenarios.scenario import Scenario


@dataclass(frozen=True)
class SweepPoint:
    """One point of the design sweep (``co_designed``: the headline's own point).

    ``status`` is the prediction's (``solved``, ``acceptable``, ``physically_invalid``:
    solved, but a validity check failed, named by ``reason``; or the solver's
    ``infeasible``, ``max_iterations`` …, with its message). ``effort`` is the human
    joints' dynamic effort, ``objective`` the solver's. A point the solver did not solve
    has no numbers (NaN: its last iterate's mean nothing).
    """

    ground_x_m: float
    stiffness_N_m: float
    status: str
    knee_peak_Nm: float
    knee_relief_pct: float
    effort: float
    peak_device_force_N: float
    required_friction: float
    objective: float = float("nan")
    free_length_m: float = float("nan")
    co_designed: bool = False
    reason: str = ""


@dataclass(frozen=True)
class DeviceDesign:
    spring: SpringDesign
    tip: TipCheck
    sweep: tuple[SweepPoint, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "spring": asdict(self.spring),
            "tip": asdict(self.tip),
            "sweep": [asdict(p) for p in self.sweep],
        }


def design_device(
    aided: Prediction,
    unaided_knee_peak_Nm: float,
    ground_points_m: Sequence[float] = (0.15, 0.25, 0.35, 0.45),
    stiffness_factors: Sequence[float] = (0.5, 1.0, 2.0),
    progress: Callable[[str], None] | None = None,
    also_from: Sequence[Prediction] = (),
    processes: int = 1,
) -> DeviceDesign:
    """Size the spring from a co-designed prediction and sweep ground point × stiffness.

    Args:
        aided: a prediction of a spring scenario (its ``device_force_N`` is the spring's).
        unaided_knee_peak_Nm: the same subject's unaided peak knee torque (the reference
            of the relief).
        ground_points_m: tip positions in front of the ankle, m.
        stiffness_factors: multiples of the co-designed stiffness.
        also_from: further predictions of the same task whose motions start every sweep
            point's solve (after the default start and the co-design's), e.g. the
            unaided rise.
        processes: sweep points solved side by side in forked processes (1: in this one;
            the rows are the same either way).
    """
    sc = aided.scenario
    device = sc.device
    assert device is not None and device.force == "spring"
    traj = aided.trajectory
    k = aided.best.design.get("stiffness_N_m", device.stiffness_N_m)
    spring = size_spring(traj["device_length_m"], traj["device_force_N"], stiffness_N_m=k)
    body_weight = sc.subject.mass_kg * GRAVITY
    tip = check_tip(
        np.column_stack([traj["tip_grf_x_N"], traj["tip_grf_y_N"]]),
        body_weight,
        device.friction_mu,
    )
    fixed_device = replace(device, ground_x_range_m=None, stiffness_N_m=float(k or 1.0))
    fixed = replace(sc, starts=1, device=fixed_device)
    grid = [(float(x), float(k or 1.0) * factor, False)
            for x in ground_points_m for factor in stiffness_factors]
    if not grid:  # no sweep asked for: nothing to re-solve
        return DeviceDesign(spring, tip, ())
    co_x = aided.best.design.get("ground_x_m", device.ground_x_m)
    grid.append((float(co_x), float(k or 1.0), True))
    predictor = prepare(fixed)
    predictor.compiled  # noqa: B018 - the full problem, built here once, not in each worker
    starts_from = [aided, *also_from]
    jobs = [partial(_sweep_point, predictor, fixed, starts_from, unaided_knee_peak_Nm,
                    progress, *point) for point in grid]
    # Independent solves of one built problem: side by side in forked processes (each
    # sees the predictor as it is; only the rows come back), or here one by one.
    points = run_jobs(jobs, processes=processes)
    return DeviceDesign(spring, tip, tuple(points))


def _sweep_point(
    predictor: Any, fixed: Scenario, starts_from: list[Prediction],
    unaided_knee_peak_Nm: float, progress: Callable[[str], None] | None,
    x: float, stiffness: float, co_designed: bool,
) -> SweepPoint:
    """One point of the design sweep: the fixed spring at its ground point and stiffness,
    from the default start and the given predictions' motions."""
    assert fixed.device is not None
    case = replace(fixed, device=replace(fixed.device, ground_x_m=x, stiffness_N_m=stiffness))
    if progress:
        what = "the co-designed point" if co_designed else "ground point"
        progress(f"design sweep: {what} {x:.2f} m, stiffness {stiffness:.0f} N/m")
    p = predictor.predict(case, starts=1, processes=1, start_from=starts_from)
    if not p.best.success:  # the last iterate's numbers describe no rise
        nan = float("nan")
        return SweepPoint(x, stiffness, p.status, nan, nan, nan, nan, nan,
                          co_designed=co_designed, reason=str(p.best.message))
    knee = p.summary["peak_abs_torque_Nm"]["knee"]
    return SweepPoint(
        ground_x_m=x,
        stiffness_N_m=stiffness,
        status=p.status,
        knee_peak_Nm=knee,
        knee_relief_pct=100.0 * (1 - knee / unaided_knee_peak_Nm),
        effort=p.summary["dynamic_effort_human_joints"],
        peak_device_force_N=float(p.summary["peak_device_force_N"]),
        required_friction=float(p.summary["required_friction"]),
        objective=float(p.best.objective),
        free_length_m=float(p.best.design.get("free_length_m", float("nan"))),
        co_designed=co_designed,
        reason=str(p.summary["first_failed_check"] or ""),
    )


def sweep_csv(points: Sequence[SweepPoint]) -> str:
    """``design_sweep.csv``: one row per point, a column per field (a reason with a
    comma is quoted)."""
    header = list(SweepPoint.__dataclass_fields__)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    for p in points:
        writer.writerow([str(getattr(p, h)) for h in header])
    return out.getvalue()


# --- the design study: a goal, the spring, the sweeps, the verdict --------------------


@dataclass
class DesignStudy:
    """Everything ``sitstand design`` finds for one person.

    Attributes:
        unaided: the person's unaided rise (strength reported, not imposed).
        min_effort: the min-effort co-design (the headline device).
        goal: the device designed for the chosen goal (:mod:`.goals`).
        device: the goal design's spring, tip check and ground × stiffness sweep; None
            when the goal needs no push at all (the spring cannot be sized).
        alone: the unaided rise with the person's strength imposed (can they rise alone?).
        feasibility: the strength sweep, if asked for.
    """

    unaided: Prediction
    min_effort: Prediction
    goal: Any
    device: DeviceDesign | None
    alone: Prediction
    feasibility: Any = None

    @property
    def unaided_within_strength(self) -> bool:
        """The person can stand up alone within their strength (a solved, valid rise)."""
        return self.alone.success

    def verdict(self) -> str:
        """The design in one or two sentences, for the top of the report."""
        sc = self.goal.prediction.scenario
        subject = sc.subject
        weak = {j: subject.strength_factor(j) for j in ("ankle", "knee", "hip")
                if subject.strength_factor(j) != 1.0}
        who = ("A person with " + ", ".join(f"{100 * v:.0f} % {j}" for j, v in weak.items())
               + " strength") if weak else "This person (the model's full strength)"
        if subject.age_years is not None:
            who += f", aged {subject.age_years:g},"
        alone = ("can stand up alone within their strength" if self.unaided_within_strength
                 else "cannot stand up alone within their strength")
        p = self.goal.prediction
        if not self.goal.met:
            return (f"{who} {alone}; the goal {self.goal.goal} cannot be met with this device "
                    f"within its design ranges ({p.status}: "
                    f"{p.summary['first_failed_check'] or p.summary['solver']['message']}).")
        pushes = float(p.summary["peak_device_force_N"] or 0.0)
        if self.goal.goal == "within-capacity" and pushes < NO_PUSH_N:
            return (f"{who} {alone}: the least assistance that makes the rise possible is no "
                    "push at all, so the device is not needed for this rise.")
        d = p.summary["design"]
        k = d.get("stiffness_N_m", sc.device.stiffness_N_m if sc.device else None)
        x = d.get("ground_x_m", sc.device.ground_x_m if sc.device else None)
        use = p.summary["capacity_use_pct"]
        top = max(use, key=lambda j: use[j])
        within = all(v <= 100.0 + 1e-3 for v in use.values())
        higher = comparison(self.unaided, p)["joints_peak_higher_with_device"]
        strength = (f"every joint within their strength (peak {top} use {use[top]:.0f} %)"
                    if within else
                    f"the rise needs more than their modelled strength ({top} "
                    f"{use[top]:.0f} %)")
        peaks = ("no joint above its unaided peak" if not higher else
                 "above its unaided peak: " + ", ".join(higher))
        return (f"{who} {alone}. With the device designed for {self.goal.goal} (k = {k:.0f} "
                f"N/m, tip {x:.2f} m in front of the ankle, peak push {pushes:.0f} N): "
                f"{strength}; {peaks}.")

    def record(self) -> dict[str, Any]:
        """``design.json``."""
        out: dict[str, Any] = {
            "verdict": self.verdict(),
            "goal": self.goal.as_dict(),
            "unaided_within_strength": self.unaided_within_strength,
            "unaided_within_strength_status": self.alone.status,
            "body_weight_N": self.unaided.scenario.subject.mass_kg * GRAVITY,
            "capacity_use_pct": {
                "unaided": self.unaided.summary["capacity_use_pct"],
                "unaided, strength imposed": self.alone.summary["capacity_use_pct"],
                "device (min-effort design)": self.min_effort.summary["capacity_use_pct"],
                f"device ({self.goal.goal} design)":
                    self.goal.prediction.summary["capacity_use_pct"],
            },
            "comparison": {k: v for k, v in comparison(self.unaided, self.goal.prediction)
                           .items() if k not in ("unaided", "aided")},
        }
        if self.device is not None:  # the layout design.json has always had
            out["design"] = self.device.as_dict()
        if self.feasibility is not None:
            out["feasibility"] = self.feasibility.as_json()
        return out


NO_PUSH_N = 1.0
"""A least peak push below this (N) means the person needs no device."""


def design_study(
    unaided: Prediction,
    min_effort: Prediction,
    goal: str,
    ground_points_m: Sequence[float],
    stiffness_factors: Sequence[float],
    strength_sweep: tuple[str, Sequence[float]] | None = None,
    starts: int | None = None,
    progress: Callable[[str], None] | None = None,
    processes: int = 2,
) -> DesignStudy:
    """Design the device for ``goal`` from the person's two headline rises.

    Args:
        unaided: the unaided rise of the person and task (as ``compare --device
            spring`` solves it).
        min_effort: the min-effort co-design of the same person and task.
        goal: one of :data:`sitstand.scenarios.goals.GOALS`.
        ground_points_m: the goal design's sweep of ground points (see
            :func:`design_device`); empty skips the sweep.
        stiffness_factors: the same sweep's stiffness factors.
        strength_sweep: ``(joint, strengths)`` for :func:`.feasibility.strength_sweep`,
            with the goal design's spring and the min-effort one as fixed settings.
        processes: the goal's design and the rise within strength, then the design
            sweep's points, then the strength sweep's settings, side by side (forked
            processes; 1: one after the other here, the same numbers).
    """
    from sitstand.scenarios.cycle import spring_of
    from sitstand.scenarios.feasibility import strength_sweep as sweep
    from sitstand.scenarios.goals import GoalDesign, check_goal, design_for_goal, with_capacity

    check_goal(goal)  # here, as an InputError, not as a forked job's failure
    aided = min_effort.scenario

    def goal_design() -> GoalDesign:
        if goal == "min-effort":
            return GoalDesign(goal, min_effort, aided)
        return design_for_goal(aided, goal, unaided, starts=starts, progress=progress,
                               also_from=[min_effort])

    def rises_alone() -> Prediction:
        if progress:
            progress("can the person stand up alone within their strength?")
        return prepare(with_capacity(unaided.scenario)).predict(starts=1, processes=1)

    # Independent, and each on one core: side by side. The goal's solves take 1-10 s;
    # so does the rise within strength of a person who cannot rise alone (IPOPT then
    # needs ~200 iterations to say so).
    chosen, alone = run_jobs([goal_design, rises_alone], processes=processes)
    device = None
    pushes = chosen.prediction.trajectory["device_force_N"]
    if chosen.met and float(np.max(pushes)) >= NO_PUSH_N:
        device = design_device(chosen.prediction,
                               unaided.summary["peak_abs_torque_Nm"]["knee"],
                               ground_points_m if ground_points_m else (),
                               stiffness_factors if ground_points_m else (),
                               progress=progress, also_from=[unaided],
                               processes=processes)
    feasibility = None
    if strength_sweep is not None:
        joint, strengths = strength_sweep
        fixed = {"device_min_effort": spring_of(min_effort)}
        if device is not None and goal != "min-effort":
            fixed = {"device_fixed": spring_of(chosen.prediction), **fixed}
        else:
            fixed = {"device_fixed": spring_of(min_effort)}
        feasibility = sweep(aided, joint, strengths, fixed, starts=1, progress=progress,
                            processes=processes)
    return DesignStudy(unaided, min_effort, chosen, device, alone, feasibility)
