"""Can this person stand up? A sweep of one joint's strength against device settings.

For each strength factor of one joint (the subject's other joints as they are) and each
*setting*, the rise is predicted with the subject's strength imposed
(``[limits] capacity``) and is *possible* when it is a solved, physically valid rise:

* ``unaided`` — the unaided rise of the same task;
* ``device_best`` — the device co-designed for that strength: the least peak push within
  strength (the first solve of the ``within-capacity`` goal, :mod:`.goals`); possible iff
  some setting in the device's design ranges makes the rise possible;
* fixed settings — a given spring (stiffness, free length, ground point), e.g. the one
  designed for the nominal subject, nothing co-designed.

**Monotone by witness, never by assumption.** A motion within a weaker person's strength
is within a stronger one's (the capacity grows with the strength factor). The sweep runs
from the weakest strength up; once a strength is possible, its motion is audited against
the next stronger person before anything is solved: if the audit passes, that motion is
the stronger person's *witness* (``how = "witness"``) and no solve is needed; otherwise
the stronger person is solved, warm from it. So a stronger person never fails where a
weaker one rises (a test), and every "possible" is backed by a motion that passed every
check for that person. Below the weakest possible strength each "not possible" is the
solver's: IPOPT with its quick infeasibility heuristic (:data:`QUICK_INFEASIBILITY`,
20 times faster on an infeasible rise), and the one just below the weakest possible
strength again with IPOPT's defaults, from the possible motion above it
(``how = "confirmed"``; if that finds a rise, the next one down is confirmed too). A local
solver that finds no feasible point does not prove that none exists.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any

from sitstand.body.human import Subject
from sitstand.errors import InputError
from sitstand.report.parallel import run_jobs
from sitstand.scenarios.cycle import Spring, fixed_spring
from sitstand.scenarios.goals import least_push, with_capacity
from sitstand.scenarios.predict import (
    Prediction,
    Predictor,
    capacity_use,
    prepare,
    unaided_twin,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario


@dataclass(frozen=True)
class Cell:
    """One strength × setting: possible or not, how it was decided, and its capacity use.

    Attributes:
        strength: the joint's strength factor.
        possible: a solved, physically valid rise within strength exists (found).
        how: ``"solved"`` (with IPOPT's quick infeasibility heuristic,
            :data:`QUICK_INFEASIBILITY`), ``"witness"`` (a weaker person's motion, audited)
            or ``"confirmed"`` (the strength just below the weakest possible one, solved
            again with IPOPT's defaults).
        status: the prediction's status.
        capacity_use_pct: peak use per joint, % (of the motion found, possible or not).
        peak_device_force_N: the device's peak push (None unaided).
        wall_time_s: s.
    """

    strength: float
    possible: bool
    how: str
    status: str
    capacity_use_pct: dict[str, float]
    peak_device_force_N: float | None
    wall_time_s: float


@dataclass(frozen=True)
class Feasibility:
    """The strength sweep: ``cells[setting][k]`` for ``strengths[k]``."""

    joint: str
    strengths: tuple[float, ...]
    cells: dict[str, tuple[Cell, ...]]
    fixed_settings: dict[str, Spring] = field(default_factory=dict)

    def possible(self, setting: str) -> list[bool]:
        return [c.possible for c in self.cells[setting]]

    def lowest(self, setting: str) -> float | None:
        """The weakest strength at which the rise was possible (None: at none)."""
        ok = [s for s, p in zip(self.strengths, self.possible(setting)) if p]
        return min(ok) if ok else None

    def as_json(self) -> dict[str, Any]:
        """``feasibility.json``: the verdict per strength and setting, then every cell."""
        fixed = next(iter(self.fixed_settings), None)
        return {
            "joint": self.joint,
            "strengths": list(self.strengths),
            "unaided_possible": self.possible("unaided"),
            "device_best_possible": self.possible("device_best"),
            "device_fixed_possible": self.possible(fixed) if fixed else None,
            "lowest_strength_unaided": self.lowest("unaided"),
            "lowest_strength_device": self.lowest("device_best"),
            "lowest_strength_device_fixed": self.lowest(fixed) if fixed else None,
            "device_fixed_setting": fixed,
            "fixed_settings": {k: vars(v) for k, v in self.fixed_settings.items()},
            "settings": list(self.cells),
            "cells": {k: [vars(c) for c in v] for k, v in self.cells.items()},
            "possible_means": "a solved, physically valid rise with every joint's torque "
                              "within the subject's strength (capacity imposed and audited)",
        }


QUICK_INFEASIBILITY = {"expect_infeasible_problem": "yes"}
"""IPOPT's heuristic for problems expected to be infeasible: on the unaided rise within
strength it declared knee 0.5, 0.4 and 0.3 infeasible in 48-52 iterations (0.5 s) against
147-477 (3-11 s) without it, and solved 0.6 and 0.55 in the same iterations."""


def strength_sweep(
    aided: Scenario,
    joint: str,
    strengths: Sequence[float],
    fixed_settings: Mapping[str, Spring] | None = None,
    starts: int = 1,
    progress: Callable[[str], None] | None = None,
    start_from: Sequence[Prediction] = (),
    processes: int = 1,
) -> Feasibility:
    """Sweep ``joint``'s strength factor over ``strengths`` for every setting.

    Args:
        aided: a spring scenario (its subject is the person; its design ranges bound
            ``device_best``).
        fixed_settings: name -> spring (e.g. ``{"device_fixed": the design's spring}``).
        starts: seeded starts per solve (besides the warm ones).
        start_from: further starts of every solve (predictions of the same task).
        processes: settings swept side by side in forked processes (1: in this one).
    """
    if joint not in HUMAN_JOINTS:
        raise InputError(f"strength sweep: unknown joint {joint!r}")
    order = sorted(float(s) for s in strengths)
    say = progress or (lambda _: None)
    scenarios: dict[str, Scenario] = {
        "unaided": with_capacity(unaided_twin(aided)),
        "device_best": least_push(aided),
    }
    for name, spring in (fixed_settings or {}).items():
        scenarios[name] = with_capacity(fixed_spring(aided, spring))
    # Independent sweeps, one a setting: side by side in forked processes (each sees
    # its inputs as they are; only the cells come back), or here one by one.
    jobs = [partial(_sweep_setting, sc, joint, order, starts, list(start_from),
                    partial(_told, say, name)) for name, sc in scenarios.items()]
    done = run_jobs(jobs, processes=processes)
    cells = {name: tuple(c) for name, c in zip(scenarios, done)}
    return Feasibility(joint, tuple(order), cells, dict(fixed_settings or {}))


def _told(say: Callable[[str], None], name: str, text: str) -> None:
    say(f"{name}: {text}")


def _person(sc: Scenario, joint: str, factor: float) -> Scenario:
    subject: Subject = sc.subject
    return sc.with_subject(replace(subject, strength={**subject.strength, joint: factor}))


def _sweep_setting(
    sc: Scenario, joint: str, order: list[float], starts: int,
    start_from: Sequence[Prediction], say: Callable[[str], None],
) -> list[Cell]:
    """One setting, weakest first: quick solves, witnesses, then the boundary confirmed."""
    quick = prepare(sc, ipopt_options=QUICK_INFEASIBILITY)
    cells: list[Cell] = []
    motions: dict[int, Prediction] = {}  # a possible strength's motion (solved or witness)
    witness: Prediction | None = None  # the weakest possible motion found so far
    for i, factor in enumerate(order):
        person = _person(sc, joint, factor)
        t0 = time.perf_counter()
        if witness is not None and witness_holds(quick, person, witness):
            # the witness's capacity use for this person (a copy: the report's columns
            # of the witness stay its own)
            use = capacity_use(person, dict(witness.trajectory))["capacity_use_pct"]
            cells.append(Cell(factor, True, "witness", "solved", use,
                              witness.summary["peak_device_force_N"],
                              time.perf_counter() - t0))
            motions[i] = witness
            say(f"{joint} {factor:.2f}: possible (the weaker person's motion)")
            continue
        warm = [witness] if witness is not None else []
        p = quick.predict(person, starts=starts, processes=1, start_from=[*warm, *start_from])
        if p.success:
            witness = motions[i] = p
        cells.append(_cell(factor, p, "solved", t0))
        say(f"{joint} {factor:.2f}: {'possible' if p.success else p.status}")
    # The quick heuristic may give up on a feasible problem: the strength just below the
    # weakest possible one is solved again with IPOPT's defaults, from the possible
    # motion above it, and so on down while that finds a rise.
    boundary = min(motions) if motions else len(order)
    careful: Predictor | None = None
    while boundary > 0:
        i = boundary - 1
        careful = careful or prepare(sc)
        t0 = time.perf_counter()
        above = [motions[boundary]] if boundary in motions else []
        p = careful.predict(_person(sc, joint, order[i]), starts=starts, processes=1,
                            start_from=[*above, *start_from])
        cells[i] = _cell(order[i], p, "confirmed", t0)
        say(f"{joint} {order[i]:.2f}: {'possible' if p.success else p.status} (confirmed)")
        if not p.success:
            break
        motions[i] = p
        boundary = i
    return cells


def witness_holds(predictor: Predictor, person: Scenario, witness: Prediction) -> bool:
    """Every check of ``person``'s scenario passes for the (weaker person's) motion."""
    checks, _ = predictor.audit(person, witness.best)
    return bool(checks) and all(c.ok or not c.applies for c in checks)


def _cell(factor: float, p: Prediction, how: str, t0: float) -> Cell:
    return Cell(factor, p.success, how, p.status, p.summary["capacity_use_pct"],
                p.summary["peak_device_force_N"], time.perf_counter() - t0)

