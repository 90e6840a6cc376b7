"""A seeded start that is getting nowhere is abandoned; no other start ever is
(sitstand.optimize.abandon)."""

from __future__ import annotations

import importlib
from dataclasses import replace
from functools import cache

import casadi as ca
import numpy as np
import pytest

from sitstand.optimize.abandon import (
    ABANDON_AFTER,
    CHECK_EVERY,
    FAR_FROM_FEASIBLE,
    STOPPED,
    AbandonWatch,
)
from sitstand.optimize.multistart import random_starts, solve_starts
from sitstand.optimize.nlp import CompiledProblem
from sitstand.optimize.solve import SolveResult, initial_x, solve
from sitstand.scenarios.predict import _best, abandon_after, prepare, seeded_draw
from sitstand.scenarios.scenario import load_preset

abandon = importlib.import_module("sitstand.optimize.abandon")
predict_module = importlib.import_module("sitstand.scenarios.predict")


def _toy(watch: AbandonWatch | None) -> ca.Function:
    """min (x−2)² + (y−1)² s.t. x + y ≤ 1 and x·y ≥ −4: IPOPT takes several iterations."""
    v = ca.MX.sym("v", 2)
    nlp = {"x": v, "f": (v[0] - 2) ** 2 + (v[1] - 1) ** 2,
           "g": ca.vertcat(v[0] + v[1], v[0] * v[1])}
    options = {"ipopt": {"print_level": 0, "sb": "yes"}, "print_time": False,
               "error_on_fail": False}
    if watch is not None:
        options.update(iteration_callback=watch, iteration_callback_step=1)
    return ca.nlpsol("toy", "ipopt", nlp, options)


TOY_BOUNDS = {"lbg": [-np.inf, -4.0], "ubg": [1.0, np.inf]}


def test_a_disarmed_watch_changes_nothing_and_an_armed_one_stops_far_from_feasible():
    plain = _toy(None)
    x0 = [8.0, 9.0]  # x + y = 17: 16 above its bound
    reference = plain(x0=x0, **TOY_BOUNDS)
    watch = AbandonWatch(2, 2)
    watched = _toy(watch)
    same = watched(x0=x0, **TOY_BOUNDS)  # disarmed: the same run, to the bit
    assert watched.stats()["iter_count"] == plain.stats()["iter_count"] > 2
    assert np.array_equal(np.asarray(same["x"]), np.asarray(reference["x"]))
    assert watch.stopped is None

    watch.arm(np.array(TOY_BOUNDS["lbg"]), np.array(TOY_BOUNDS["ubg"]), after=0)
    watched(x0=x0, **TOY_BOUNDS)
    assert watched.stats()["return_status"] == STOPPED
    iteration, violation = watch.stopped
    assert iteration == 0 and violation == pytest.approx(16.0)

    # from a feasible start, armed from iteration 0, nothing is far from feasible
    watch.arm(np.array(TOY_BOUNDS["lbg"]), np.array(TOY_BOUNDS["ubg"]), after=0)
    near = watched(x0=[0.0, 0.0], **TOY_BOUNDS)
    assert watched.stats()["return_status"] == "Solve_Succeeded"
    assert watch.stopped is None
    assert np.allclose(np.asarray(near["x"]).ravel(), [1.0, 0.0], atol=1e-6)


@cache
def _unaided_full() -> tuple[CompiledProblem, np.ndarray, np.ndarray]:
    """The unaided rise's full problem (the feet's rows), its default start and a seeded
    start that violates a row by more than FAR_FROM_FEASIBLE."""
    compiled = prepare(load_preset("unaided")).compiled
    args = compiled.arguments()
    for x0 in random_starts(compiled, 10, seed=3, args=args):
        _, g = compiled.evaluators(args["p"]).f_g(x0)
        worst = np.max(np.maximum(args["lbg"] - g, g - args["ubg"]))
        if worst > 10 * FAR_FROM_FEASIBLE:
            return compiled, initial_x(compiled, None, args), x0
    raise AssertionError("no seeded start far from feasible")


def test_solve_abandons_from_the_given_iteration_and_says_where():
    compiled, _, far = _unaided_full()
    gave_up = solve(compiled, initial=far, seed=0, abandon_after=0)
    assert gave_up.status == "abandoned" and not gave_up.success
    assert gave_up.iterations == 0
    assert gave_up.message.startswith("abandoned: still far from feasible after 0 iterations")
    assert gave_up.worst_constraint and gave_up.worst_constraint in gave_up.message
    assert gave_up.constraint_violation > FAR_FROM_FEASIBLE

    assert compiled.watched_solver()[1].after is None  # disarmed after each solve


def test_a_watched_run_that_is_not_abandoned_is_the_run_without_the_watch(monkeypatch):
    compiled, _, far = _unaided_full()
    plain = solve(compiled, initial=far, seed=0)
    # every check from iteration 0 on measures the rows, and none is far enough to stop
    monkeypatch.setattr(abandon, "FAR_FROM_FEASIBLE", np.inf)
    watched = solve(compiled, initial=far, seed=0, abandon_after=0)
    assert plain.iterations > CHECK_EVERY  # checked at least twice
    for key in ("status", "message", "iterations", "objective", "dual_infeasibility",
                "primal_infeasibility", "refinements"):
        assert getattr(watched, key) == getattr(plain, key), key
    assert np.array_equal(watched.x, plain.x) and np.array_equal(watched.lam_g, plain.lam_g)


def test_only_seeded_starts_are_abandoned():
    compiled, default, far = _unaided_full()
    optimum = solve(compiled, initial=default).x  # feasible: nothing to abandon there
    jobs = [(None, far, "a named motion"), (-1, far, None), (0, far, None), (1, optimum, None)]
    results, _ = solve_starts(compiled, jobs, processes=1, abandon_after=0)
    assert [r.status == "abandoned" for r in results] == [False, False, True, False]
    assert results[3].success
    unwatched, _ = solve_starts(compiled, jobs[2:3], processes=1)  # abandon_after None: never
    assert unwatched[0].status != "abandoned"


def test_only_the_hands_on_a_support_abandon_seeded_starts():
    assert [abandon_after(load_preset(name)) for name in
            ("armrests", "grab-bar", "unaided", "aided", "aided-spring", "helper")] == \
        [ABANDON_AFTER, ABANDON_AFTER, None, None, None, None]


def _failed(status: str, violation: float, objective: float) -> SolveResult:
    compiled, default, _ = _unaided_full()
    r = solve(compiled, initial=default, refine=False)
    r.status, r.constraint_violation, r.objective = status, violation, objective
    return r


def test_a_verdict_never_rests_on_an_abandoned_start_alone():
    abandoned = _failed("abandoned", 0.5, 1e3)
    infeasible = _failed("infeasible", 2.0, 1e6)
    assert _best([abandoned, infeasible]) is infeasible
    assert _best([abandoned]) is abandoned
    solved = _failed("solved", 0.0, 5e3)
    assert _best([abandoned, infeasible, solved]) is solved


def test_a_prediction_counts_its_abandoned_starts_and_answers_from_the_others(monkeypatch):
    """The unaided rise with the knee's torque at most 140 N·m (200 rows in its relaxed
    problem, IPOPT's), every seeded start watched from iteration 0 (the hands on a
    support's rule, here so that it runs in seconds): those far from feasible at their
    start are abandoned there, and the summary counts them."""
    sc = load_preset("unaided")
    sc = replace(sc, starts=4, solver="ipopt",
                 limits=replace(sc.limits, torque_max={"knee": 140.0}))
    predictor = prepare(sc)
    reference = predictor.predict(processes=1)
    assert abandon_after(sc) is None
    monkeypatch.setattr(predict_module, "abandon_after", lambda scenario: 0)
    watched = predictor.predict(processes=1)
    abandoned = [r for r in watched.results if r.status == "abandoned"]
    assert abandoned and all(r.seed is not None and r.iterations == 0 for r in abandoned)
    assert watched.summary["solver"]["abandoned"] == len(abandoned)
    assert reference.summary["solver"]["abandoned"] == 0
    assert watched.results[0].status == reference.results[0].status  # the default start
    assert watched.success and watched.best.objective >= reference.best.objective - 1e-9


def test_the_hands_on_a_support_draw_closer_starts_with_the_default_design():
    """Their seeded starts: half the spread, the default start's hand-off and forces
    (``seeded_draw``); the pushing device's: half the spread, its design drawn; every
    other problem's draws are uniform."""
    assert seeded_draw(load_preset("armrests")) == {"spread": 0.5, "random_design": False}
    assert seeded_draw(load_preset("grab-bar")) == {"spread": 0.5, "random_design": False}
    assert seeded_draw(load_preset("aided")) == {"spread": 0.5, "random_design": True}
    for name in ("unaided", "aided-spring", "helper", "knee-assist"):
        assert seeded_draw(load_preset(name)) == {"spread": 1.0, "random_design": True}


def test_starts_without_random_design_keep_its_initial_values_and_the_same_motions():
    compiled = prepare(load_preset("aided-spring")).compiled
    drawn = random_starts(compiled, 3, seed=5)
    kept = random_starts(compiled, 3, seed=5, random_design=False)
    z = compiled.x_layout.z
    start = np.array([d.start for d in compiled.problem.design]) / compiled.design_scale
    assert np.allclose(kept[:, z], start) and not np.allclose(drawn[:, z], start)
    others = np.ones(compiled.nx, dtype=bool)
    others[z] = False
    assert np.array_equal(kept[:, others], drawn[:, others])  # the same motions
