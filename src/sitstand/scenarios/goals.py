"""What the device is designed for: the design goals of ``sitstand design --goal``.

The device's design variables are the spring's stiffness and free length and the tip's
ground point (co-designed with the motion, :mod:`sitstand.scenarios.model`); its lock
length is the device's standing length, which the ground point fixes
(:mod:`sitstand.scenarios.cycle`); its force cap is ``device.force_max_N``.

* ``min-effort`` — the least dynamic effort of the human joints (the study's criterion).
* ``no-joint-higher`` — every human joint's peak |τ| at most its peak in the unaided rise
  of the same task (the study's claim "no joint torque is elevated", imposed rather than
  hoped for: the unaided peaks become the torque capacities ``limits.torque_max``), then
  the least effort.
* ``within-capacity`` — the person's own (possibly weakened) strength must suffice
  (``limits.capacity``, :mod:`sitstand.body.strength`): among the settings that make the
  rise possible, **the least assistance, measured as the device's peak push** (the force
  the armpit bears and the spring's size; the stored energy would favour a long soft
  spring that pushes as hard), then the least effort. Lexicographic, in two solves:
  (1) the least peak push F* within strength (criterion ``peak_device_force``, with a
  10⁻⁶ weight of effort to pick one motion among those of equal peak); (2) the least
  effort with the push capped at ``F* · (1 + ASSISTANCE_MARGIN) + 1 N`` (the margin keeps
  the second solve's feasible set from being a single point).

A goal that cannot be met is reported as such (status ``infeasible`` or
``physically_invalid``), never as a design.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

from sitstand.scenarios.predict import Prediction, prepare
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario, check_goal

ASSISTANCE_MARGIN = 0.02
"""Relative slack on the least peak push in the second solve of ``within-capacity``."""
LEAST_PUSH_EFFORT_WEIGHT = 1e-6
"""Weight of effort (N²·m²·s, ~10⁴) beside the peak push (N) in the first solve."""


def with_capacity(scenario: Scenario) -> Scenario:
    """The scenario with the subject's strength imposed (``[limits] capacity = true``)."""
    return replace(scenario, limits=replace(scenario.limits, capacity=True))


def no_joint_higher(aided: Scenario, unaided: Prediction) -> Scenario:
    """The aided scenario with each actuated human joint's |τ| capped at its unaided peak."""
    peaks = unaided.summary["peak_abs_torque_Nm"]
    caps = {j: float(peaks[j]) for j in HUMAN_JOINTS if j in aided.actuated and peaks[j] > 0}
    return replace(aided, limits=replace(aided.limits, torque_max=caps))


def least_push(aided: Scenario) -> Scenario:
    """First solve of ``within-capacity``: the least peak push within strength."""
    return replace(with_capacity(aided),
                   criterion={"peak_device_force": 1.0,
                              "dynamic_effort": LEAST_PUSH_EFFORT_WEIGHT})


def capped_push(aided: Scenario, peak_push_N: float) -> Scenario:
    """Second solve of ``within-capacity``: the least effort within strength, the push
    capped just above the least peak push."""
    assert aided.device is not None
    cap = peak_push_N * (1.0 + ASSISTANCE_MARGIN) + 1.0
    return replace(with_capacity(aided), device=replace(aided.device, force_max_N=cap))


@dataclass(frozen=True)
class GoalDesign:
    """The device designed for a goal.

    Attributes:
        goal: one of :data:`GOALS`.
        prediction: the rise with the designed device (its ``best.design``: stiffness,
            free length, ground point).
        scenario: the scenario that prediction solved (with the goal's limits).
        least_push: ``within-capacity``: the first solve (the least peak push), else None.
        met: the goal holds: the prediction is a solved, physically valid rise (which,
            with the goal's limits imposed and audited, is the goal).
    """

    goal: str
    prediction: Prediction
    scenario: Scenario
    least_push: Prediction | None = None

    @property
    def met(self) -> bool:
        return self.prediction.success

    def as_dict(self) -> dict[str, Any]:
        s = self.prediction.summary
        out: dict[str, Any] = {
            "goal": self.goal,
            "met": self.met,
            "status": s["status"],
            "design": s["design"],
            "peak_device_force_N": s["peak_device_force_N"],
            "peak_abs_torque_Nm": s["peak_abs_torque_Nm"],
            "capacity_use_pct": s["capacity_use_pct"],
            "dynamic_effort_human_joints": s["dynamic_effort_human_joints"],
            "assistance_measure": "peak device push, N" if self.goal == "within-capacity"
            else None,
        }
        if self.goal == "no-joint-higher":
            out["torque_caps_Nm"] = dict(self.scenario.limits.torque_max)
        if self.least_push is not None:
            out["least_peak_push_N"] = self.least_push.summary["peak_device_force_N"]
            out["least_push_status"] = self.least_push.summary["status"]
            assert self.scenario.device is not None
            out["push_cap_N"] = self.scenario.device.force_max_N
        return out


def design_for_goal(
    aided: Scenario,
    goal: str,
    unaided: Prediction,
    starts: int | None = None,
    progress: Callable[[str], None] | None = None,
    also_from: Sequence[Prediction] = (),
) -> GoalDesign:
    """Co-design the device (and the motion) for a goal.

    Args:
        aided: a spring scenario (the design variables are its co-design's).
        unaided: the same subject's unaided rise of the same task (the ``no-joint-higher``
            reference, and a start of the ``min-effort`` and ``no-joint-higher`` solves;
            ``within-capacity`` starts from the seeded starts, see below).
        starts: seeded starts of each solve (default: the scenario's).
        also_from: further starts (predictions of the same task).
    """
    check_goal(goal)
    say = progress or (lambda _: None)
    others = [unaided, *also_from]
    if goal == "min-effort":
        say("design goal min-effort: the least effort")
        p = prepare(aided).predict(starts=starts, processes=1, start_from=others)
        return GoalDesign(goal, p, aided)
    if goal == "no-joint-higher":
        sc = no_joint_higher(aided, unaided)
        say("design goal no-joint-higher: every joint at most its unaided peak")
        p = prepare(sc).predict(starts=starts, processes=1, start_from=others)
        return GoalDesign(goal, p, sc)
    first = least_push(aided)
    say("design goal within-capacity: the least peak push within the person's strength")
    # From the seeded starts alone: from the unaided motion (beyond the person's strength)
    # IPOPT ran into its 500 iterations (33 s) at knee 0.52, where the default start
    # solved in 127 (2.6 s).
    push = prepare(first).predict(starts=starts, processes=1)
    if not push.success:  # no setting in the design ranges makes the rise possible
        return GoalDesign(goal, push, first, push)
    second = capped_push(aided, float(push.summary["peak_device_force_N"]))
    say(f"design goal within-capacity: the least effort with the push at most "
        f"{second.device.force_max_N:.0f} N" if second.device else "")
    # The least-push motion is feasible here (its push is below the cap): the one start
    # besides the default that this solve needs.
    p = prepare(second).predict(starts=1, processes=1, start_from=[push])
    return GoalDesign(goal, p, second, push)
