"""The dense interior point of cold solves (:mod:`sitstand.optimize.interior`).

Checked against IPOPT on a closed-form problem (a disc, an indefinite Lagrangian Hessian
at the start, a fixed variable), against IPOPT on the aided-spring and the aided rise
from their default starts (the same optimum, on the presets and 20 subjects around each),
on the knee spring's preset and on 20 subjects rising unaided within a weak knee's strength,
by the first-order conditions with its own multipliers, and its fallback: a run that does
not converge hands over to IPOPT from the same start.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from forked import side_by_side

from sitstand.errors import InputError
from sitstand.optimize import random_starts, solve_starts
from sitstand.optimize.interior import InteriorOptions, _projected, _restored, interior_point
from sitstand.optimize.solve import initial_x
from sitstand.optimize.sqp import NlpEvaluators
from sitstand.scenarios.goals import with_capacity
from sitstand.scenarios.predict import _motion, _numbers, prepare, solve_method
from sitstand.scenarios.scenario import load_scenario


def _disc():
    """min (x − a)² + (y − b)² − 0.5·x·y + (z − 1)²  s.t.  x² + y² ≤ 1,  −1 ≤ x − y ≤ 3,
    x ≥ 0, z fixed at 0.25 (p = (a, b))."""
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", 2)
    f = ca.sumsqr(x[:2] - p) - 0.5 * x[0] * x[1] + (x[2] - 1) ** 2
    g = ca.vertcat(ca.sumsqr(x[:2]), x[0] - x[1])
    H = ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])
    ev = NlpEvaluators.of_functions(
        ca.Function("v", [x, p], [f, g]), ca.Function("gf", [x, p], [f, ca.gradient(f, x)]),
        ca.Function("jg", [x, p], [g, ca.jacobian(g, x)]),
        ca.Function("h", [x, p, lam_f, lam_g], [H]), [2.0, 1.0],
    )
    bounds = {"lbx": np.array([0.0, -np.inf, 0.25]), "ubx": np.array([np.inf, np.inf, 0.25]),
              "lbg": np.array([-np.inf, -1.0]), "ubg": np.array([1.0, 3.0])}
    reference = ca.nlpsol("s", "ipopt", {"x": x, "f": ca.substitute(f, p, ca.DM([2.0, 1.0])),
                                         "g": g},
                          {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12},
                           "print_time": False})
    return ev, bounds, reference


def test_interior_point_matches_ipopt_on_a_disc():
    ev, bounds, reference = _disc()
    start = np.array([0.1, -0.9, 0.25])
    out = interior_point(ev, start, bounds)
    assert out.converged, out.message
    ref = reference(x0=start, **bounds)
    np.testing.assert_allclose(out.x, np.asarray(ref["x"]).ravel(), atol=1e-7)
    np.testing.assert_allclose(out.lam_g, np.asarray(ref["lam_g"]).ravel(), atol=1e-6)
    # First-order conditions with its own multipliers (z's bound multiplier carries
    # its gradient: z is fixed), and the disc's edge active.
    _, grad, g, J = ev.first_order(out.x)
    stationarity = grad + J.T @ out.lam_g
    assert np.abs(stationarity[:2] + out.lam_x[:2]).max() < 1e-6
    assert out.x[2] == 0.25
    assert g[0] == pytest.approx(1.0, abs=1e-7)
    assert out.lam_g[1] == pytest.approx(0.0, abs=1e-8)  # x − y inside its range


def test_interior_point_that_cannot_progress_says_so():
    ev, bounds, _ = _disc()
    out = interior_point(ev, np.array([0.1, -0.9, 0.25]), bounds, InteriorOptions(max_iter=2))
    assert not out.converged
    assert out.message == "maximum iterations"
    # Every step counted as short (below 1.01 of Newton's): the crawl rule stops at 3.
    out = interior_point(ev, np.array([0.1, -0.9, 0.25]), bounds,
                         InteriorOptions(crawl=3, crawl_step=1.01))
    assert (out.converged, out.message, out.iterations) == (False, "crawling (short steps)", 2)
    with pytest.raises(ValueError, match="equality rows"):
        interior_point(ev, np.zeros(3), {**bounds, "lbg": np.array([1.0, -1.0])})


@pytest.mark.parametrize("move, start, allowed, most", [
    (_restored, [6.0, -8.0, 0.25], 60, 60),  # the disc's row at 100 (≤ 1), the other at 14 (≤ 3)
    (_projected, [1.5, -0.5, 0.25], 10, 6),  # the disc's row at 2.5 (≤ 1)
], ids=["restoration", "projection"])
def test_an_infeasible_start_is_moved_onto_the_rows_within_the_bounds(move, start, allowed,
                                                                       most):
    """On the disc: the Levenberg–Marquardt restoration (from far, in up to 60 steps) and
    the Gauss–Newton projection (from nearer, quadratic: in a few) reach a point where
    both rows hold, x ≥ 0 and z fixed kept; from a feasible start nothing moves (None,
    no step)."""
    ev, bounds, _ = _disc()
    x, steps = move(ev, np.array(start), bounds, allowed)
    assert x is not None and 0 < steps <= most
    _, g = ev.f_g(x)
    assert np.all(g <= bounds["ubg"] + 1e-6) and np.all(g >= bounds["lbg"] - 1e-6)
    assert x[0] >= 0.0 and x[2] == 0.25
    assert move(ev, np.array([0.1, 0.2, 0.25]), bounds, allowed) == (None, 0)


def test_a_start_projected_onto_the_rows_converges_sooner_at_the_same_optimum():
    """The aided-spring's full problem from its default start (589 rows violated): the
    barrier method from the projected start takes about half the iterations, the
    projections' included (46 against 87 when measured), to the same optimum; where the
    start's linearisation admits no step (a random start) nothing changes, bit for bit."""
    compiled = prepare(load_scenario("aided-spring")).compiled
    args = compiled.arguments()
    ev = compiled.evaluators(args["p"])
    bounds = {k: args[k] for k in ("lbx", "ubx", "lbg", "ubg")}
    x0 = initial_x(compiled, None, args)
    projected = interior_point(ev, x0, bounds)
    plain = interior_point(ev, x0, bounds, InteriorOptions(projection=0))
    assert projected.converged and plain.converged
    assert projected.iterations < 0.75 * plain.iterations
    assert projected.f == pytest.approx(plain.f, rel=1e-7)
    (far,) = random_starts(compiled, 1, 0, args=args)
    assert _projected(ev, far, bounds, 10)[0] is None
    a, b = interior_point(ev, far, bounds), interior_point(ev, far, bounds,
                                                           InteriorOptions(projection=0))
    assert a.iterations == b.iterations and np.array_equal(a.x, b.x)


@pytest.fixture(scope="module")
def spring_relaxed():
    return prepare(load_scenario("aided-spring")).relaxed.compiled


def test_interior_point_reaches_ipopts_optimum_on_the_spring_rise(spring_relaxed):
    compiled = spring_relaxed
    args = compiled.arguments()
    x0 = initial_x(compiled, None, args)
    ev = compiled.evaluators(args["p"])
    bounds = {k: args[k] for k in ("lbx", "ubx", "lbg", "ubg")}
    out = interior_point(ev, x0, bounds)
    assert out.converged, out.message
    reference = compiled.solve(initial=x0, refine=False)
    assert out.f == pytest.approx(reference.objective, rel=1e-7)
    # the rows hold to IPOPT's bound relaxation (1e-8 of the bound, at least 1e-8)
    below = np.maximum(bounds["lbg"] - out.g, 0.0) / np.maximum(1.0, np.abs(bounds["lbg"]))
    above = np.maximum(out.g - bounds["ubg"], 0.0) / np.maximum(1.0, np.abs(bounds["ubg"]))
    assert max(below.max(), above.max()) <= 1.01e-8
    # the same active rows as IPOPT's (multipliers above 1e-3 of the largest; an
    # interior point's inactive rows keep multipliers of about μ/slack)
    active = np.abs(out.lam_g) > 1e-3 * np.abs(out.lam_g).max()
    ref_active = np.abs(reference.lam_g) > 1e-3 * np.abs(reference.lam_g).max()
    assert np.array_equal(active, ref_active)
    np.testing.assert_allclose(out.lam_g, reference.lam_g, atol=1e-3 * np.abs(out.lam_g).max())


def test_solve_with_the_interior_method_and_its_fallback(spring_relaxed, monkeypatch):
    compiled = spring_relaxed
    fast = compiled.solve(method="interior")
    reference = compiled.solve()
    assert fast.extra["method"] == "interior"
    assert fast.status == reference.status == "solved"
    assert fast.objective == pytest.approx(reference.objective, rel=1e-6)
    assert fast.refinements == reference.refinements
    import sitstand.optimize.interior as interior

    original = interior.interior_point

    def never(ev, x0, bounds, options=None):
        out = original(ev, x0, bounds, InteriorOptions(max_iter=1))
        assert not out.converged
        return out

    monkeypatch.setattr(interior, "interior_point", never)
    fallback = compiled.solve(method="interior")
    assert fallback.extra["method"] == "ipopt"
    assert fallback.objective == pytest.approx(reference.objective, rel=1e-12)
    with pytest.raises(InputError, match="^method: expected one of ipopt, interior, sqp"):
        compiled.solve(method="newton")
    with pytest.raises(InputError, match="^cold: expected ipopt or interior"):
        compiled.solve(method="sqp", cold="sqp")


@pytest.mark.parametrize("name", ["aided", "aided-spring", "knee-assist"])
def test_the_interior_method_equals_ipopt_on_the_presets(name):
    """Issue 14: the fast cold path against the IPOPT reference, the whole prediction
    (relaxed problem, audit, full problem where the feet's rows bind), on each preset
    whose problems ``"auto"`` gives the interior point: objective to 1e-6 and the same
    validity verdict."""
    sc = replace(load_scenario(name), starts=1)
    predictor = prepare(sc)
    assert solve_method(sc, predictor.compiled) == "interior"  # auto
    fast = predictor.predict(replace(sc, solver="interior"), processes=1)
    reference = predictor.predict(replace(sc, solver="ipopt"), processes=1)
    assert fast.summary["solver"]["method"] == "interior"
    assert reference.summary["solver"]["method"] == "ipopt"
    assert fast.best.objective == pytest.approx(reference.best.objective, rel=1e-6)
    assert fast.success == reference.success
    assert fast.summary["first_failed_check"] == reference.summary["first_failed_check"]


def _twenty_subjects(sc):
    """Twenty seeded subjects around ``sc``'s: mass ±20 %, stature ±7 %."""
    rng = np.random.default_rng(20)
    s = sc.subject
    for _ in range(20):
        yield replace(s, mass_kg=s.mass_kg * rng.uniform(0.8, 1.2),
                      height_m=s.height_m * rng.uniform(0.93, 1.07))


def _at_ipopts_optimum(fast, reference, k) -> bool:
    """The fast solve at IPOPT's optimum (to 1e-6); else at another, never a higher one;
    the same status either way."""
    assert fast.status == reference.status, k
    if fast.objective == pytest.approx(reference.objective, rel=1e-6):
        return True
    assert fast.objective < reference.objective, k
    return False


def test_the_interior_point_equals_ipopt_on_20_random_subjects(spring_relaxed):
    """Twenty seeded subjects around the spring device's (mass ±20 %, stature ±7 %), each
    solved from the default start by both, on the relaxed problem: the same optimum,
    but for one subject where IPOPT stops at a higher one.

    That one shows how finely IPOPT's path can branch on this problem: with the span
    Hessian taken in the samples' own inputs (equal to the former to 1e-11), IPOPT
    went from this subject's start to 4131.5 in 50 iterations instead of 3510.5 in 70;
    the interior point reaches 3510.5 either way."""
    compiled = spring_relaxed
    sc = load_scenario("aided-spring")

    def case(item):
        k, subject = item
        numbers = _numbers(sc.with_subject(subject))
        fast = compiled.solve(method="interior", refine=False, **numbers)
        same = _at_ipopts_optimum(fast, compiled.solve(refine=False, **numbers), k)
        return same, fast.extra["method"] == "interior"

    outcomes = side_by_side(case, enumerate(_twenty_subjects(sc)))
    same, answered = (sum(column) for column in zip(*outcomes))
    assert same >= 18  # 19 measured: one to spare, as rounding moves IPOPT's path
    assert answered >= 18


def test_the_unaided_rise_within_strength_on_20_random_subjects():
    """The unaided rise within a weak knee's strength (70 %): its strength rows make the
    full problem the one solved (1 000 rows), which ``"auto"`` gives the interior point.
    Twenty seeded subjects around the preset's, each predicted by ``"auto"`` and by IPOPT
    alone: the same status, and the same optimum (20 of 20 measured, all answered by the
    interior point, the largest difference 3.7e-10)."""
    sc = load_scenario("unaided")
    sc = replace(with_capacity(sc.with_subject(replace(sc.subject, strength={"knee": 0.7}))),
                 starts=1)
    predictor = prepare(sc)
    assert solve_method(sc, predictor.compiled) == "interior"

    def case(item):
        k, subject = item
        person = sc.with_subject(subject)
        fast = predictor.predict(person, processes=1)
        reference = predictor.predict(replace(person, solver="ipopt"), processes=1)
        assert fast.status == reference.status, k
        assert fast.summary["solver"]["strength_rows"] == "imposed", k
        same = _at_ipopts_optimum(fast.best, reference.best, k)
        return same, fast.summary["solver"]["method"] == "interior"

    outcomes = side_by_side(case, enumerate(_twenty_subjects(sc)))
    same, answered = (sum(column) for column in zip(*outcomes))
    assert same >= 19
    assert answered >= 19


def test_the_seeded_starts_of_the_spring_preset(spring_relaxed):
    """The relaxed problem's 8 starts of an aided-spring prediction: all 8 are the
    interior point's, at the optimum IPOPT reaches from them. The one far from feasible
    crawls and is begun again from its start made feasible (``restoration``); before,
    it handed over to IPOPT. Before the line search's retry (``InteriorOptions.retries``)
    one more failed (a nearly singular step at iteration 100), and before the crawl rule
    (``crawl``) the first failure took 187 iterations."""
    compiled = spring_relaxed
    sc = load_scenario("aided-spring")
    args = compiled.arguments(**_numbers(sc))
    jobs = [(None, initial_x(compiled, None, args), None)]
    jobs += [(k, x0, None) for k, x0 in
             enumerate(random_starts(compiled, sc.starts - 1, sc.seed, args=args))]
    assert len(jobs) == 8
    fast, _ = solve_starts(compiled, jobs, 2, method="interior", **_numbers(sc))
    reference, _ = solve_starts(compiled, jobs, 2, method="ipopt", **_numbers(sc))
    assert [r.extra["method"] for r in fast].count("interior") == 8
    for a, b in zip(fast, reference):
        assert a.success and b.success
        assert a.objective == pytest.approx(b.objective, rel=1e-6)


def test_auto_chooses_by_problem():
    """``"auto"``: the interior point for a problem with per-sample rows, IPOPT for one
    without them and for the hands on a support; an explicit solver is kept."""
    methods = {}
    for name in ("unaided", "aided", "aided-spring", "knee-assist", "helper", "armrests"):
        predictor = prepare(load_scenario(name))
        sc = predictor.scenario
        methods[name] = (solve_method(sc, predictor.relaxed.compiled),
                         solve_method(sc, predictor.compiled))
    assert methods == {
        "unaided": ("ipopt", "interior"),  # the relaxed problem has no rows
        "aided": ("interior", "interior"),
        "aided-spring": ("interior", "interior"),
        "knee-assist": ("interior", "interior"),  # its torque limit: 200 rows
        "helper": ("ipopt", "interior"),
        "armrests": ("ipopt", "ipopt"),
    }
    compiled = prepare(load_scenario("aided")).compiled
    for solver in ("ipopt", "interior"):
        assert solve_method(replace(load_scenario("aided"), solver=solver), compiled) == solver


@pytest.fixture(scope="module")
def pushing():
    sc = load_scenario("aided")
    return prepare(sc), sc


def test_a_start_far_from_feasible_is_restored_first(pushing):
    """Two of the aided preset's random starts, which violate its rows by ~1e4: the
    barrier method crawls from each, and from the start made feasible it reaches IPOPT's
    optimum from the same start (to 1e-6), where IPOPT took ~250 iterations; without the
    restoration it gives up. Then the preset's prediction with these starts, every one
    the interior point's, its best equal to IPOPT's (to 1e-6)."""
    predictor, sc = pushing
    compiled = predictor.relaxed.compiled
    numbers = _numbers(sc)
    args = compiled.arguments(**numbers)
    ev = compiled.evaluators(args["p"])
    bounds = {k: args[k] for k in ("lbx", "ubx", "lbg", "ubg")}
    for x0 in random_starts(compiled, 2, sc.seed, args=args):
        out = interior_point(ev, x0, bounds)
        assert out.converged and "after restoring feasibility" in out.message, out.message
        reference = compiled.solve(initial=x0, refine=False, **numbers)
        assert reference.iterations > 200
        assert out.f == pytest.approx(reference.objective, rel=1e-6)
        alone = interior_point(ev, x0, bounds, InteriorOptions(restoration=0))
        assert not alone.converged and alone.message.endswith("(short steps)")
    sc = replace(sc, starts=3)
    fast = predictor.predict(sc, processes=1)
    reference = predictor.predict(replace(sc, solver="ipopt"), processes=1)
    assert [r.extra["method"] for r in fast.results] == ["interior"] * 3
    assert fast.best.objective == pytest.approx(reference.best.objective, rel=1e-6)
    assert fast.success == reference.success


def test_the_interior_point_equals_ipopt_on_20_subjects_with_the_pushing_device(pushing):
    """Twenty seeded subjects around the pushing device's preset (mass ±20 %, stature
    ±7 %), from the default start: the relaxed problem (the prediction's first solve), and
    for every fourth the full problem from the relaxed optimum (where the feet's rows
    bind). All 25 at IPOPT's optimum to 1e-6 when this was written, all answered by the
    interior point, in 5.8 s against IPOPT's 13.1 s for the relaxed ones."""
    predictor, sc = pushing
    assert predictor.compiled is not None  # built here once, not in each child

    def case(item):
        k, subject = item
        numbers = _numbers(sc.with_subject(subject))
        problems = [(predictor.relaxed.compiled, None)]
        if k % 4 == 0:
            relaxed = predictor.relaxed.compiled.solve(method="interior", **numbers)
            problems.append((predictor.compiled, _motion(relaxed)))
        same = answered = 0
        for compiled, start in problems:
            fast = compiled.solve(initial=start, method="interior", refine=False, **numbers)
            reference = compiled.solve(initial=start, refine=False, **numbers)
            same += _at_ipopts_optimum(fast, reference, k)
            answered += fast.extra["method"] == "interior"
        return same, answered

    outcomes = side_by_side(case, enumerate(_twenty_subjects(sc)))
    same, answered = (sum(column) for column in zip(*outcomes))
    assert same >= 24  # 25 of 25 measured: one to spare, as rounding moves IPOPT's path
    assert answered >= 24


def test_an_answer_left_violated_between_samples_is_solved_again_by_ipopt():
    """The spring device fixed at k = 800 N/m, a subject of 57.8 kg and 1.74 m (one of 20
    seeded subjects, where the fast path's verdict differed from IPOPT's): the interior
    point's full problem from the relaxed optimum ends with a row violated between the
    samples (13 337.57); IPOPT from the same start solves it (12 799.30). That is the
    answer, and the fast path's own ending is kept in ``extra``."""
    spring = load_scenario("aided-spring")
    sc = replace(spring, device=replace(spring.device, ground_x_range_m=None,
                                        stiffness_N_m=800.0))
    sc = sc.with_subject(replace(sc.subject, mass_kg=57.78790508802338,
                                 height_m=1.7388932106483317))
    predictor = prepare(sc)
    numbers = _numbers(sc)
    (relaxed,) = predictor.relaxed._solve_all(sc, numbers, 1, 1, [])
    answer = predictor.compiled.solve(initial=_motion(relaxed), method="interior", **numbers)
    assert answer.extra["fast_path"].startswith("violated_between_samples")
    assert answer.success and answer.extra["method"] == "ipopt"
    reference = predictor.compiled.solve(initial=_motion(relaxed), **numbers)
    assert reference.success
    assert answer.objective == pytest.approx(reference.objective, rel=1e-9)
