"""The engine on the study's unaided 3R problem (thesis Table 3.2), checked independently."""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
from optimize_human import DEG, STUDY_BOUNDARY, human_signals, study_problem
from scipy.interpolate import BSpline

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.errors import InputError
from sitstand.optimize import constraints as K
from sitstand.optimize.criteria import criterion
from sitstand.optimize.multistart import multistart
from sitstand.optimize.nlp import build
from sitstand.optimize.problem import DesignVariable, Duration, Problem
from sitstand.optimize.solve import _dips_by_sample


@pytest.fixture(scope="module")
def bounded():
    compiled = build(study_problem(bounded=True))
    return compiled, compiled.solve()


def independent_effort(x: np.ndarray, inverse: InverseDynamics, T: float = 2.0) -> float:
    """∫ τ·τ dt from the 21 free control points, without the engine's code.

    Clamped cubic on [0, T] with m = 8: q̇(0) = 3m/T (c1 − c0), so c1 = q0 + q̇0 T/(3m);
    scipy's BSpline for the derivatives; the core's compiled Newton–Euler for τ; the
    trapezoid rule on 100 uniform samples.
    """
    m = 8
    q0 = np.asarray(STUDY_BOUNDARY.q_start)
    qT = np.asarray(STUDY_BOUNDARY.q_end)
    v0 = np.asarray(STUDY_BOUNDARY.qd_start)
    C = np.zeros((m + 3, 3))
    C[0], C[1] = q0, q0 + v0 * T / (3 * m)
    C[m + 2] = C[m + 1] = qT
    C[2 : m + 1] = x.reshape(3, m - 1).T
    knots = np.concatenate([np.zeros(4), np.arange(1, m) / m * T, np.full(4, T)])
    t = np.linspace(0, T, 100)
    spline = BSpline(knots, C, 3)
    tau, _, _ = inverse(spline(t), spline(t, 1), spline(t, 2))
    integrand = (tau**2).sum(axis=1)
    return float(np.sum((integrand[1:] + integrand[:-1]) / 2) * (t[1] - t[0]))


def test_optimum_satisfies_first_order_conditions_independently(bounded) -> None:
    compiled, result = bounded
    assert result.success, result.message
    assert result.dual_infeasibility < 1e-6  # IPOPT's own residual
    inverse = InverseDynamics.build(human_chain(three_link_body(Subject())), jit=False)
    x = result.x
    assert independent_effort(x, inverse) == pytest.approx(result.objective, rel=1e-10)
    # No joint range is active at this optimum, so the gradient itself must vanish.
    lo, hi = compiled.arguments()["lbx"], compiled.arguments()["ubx"]
    assert np.all(x > lo + 1e-3) and np.all(x < hi - 1e-3)
    h = 1e-6
    grad = np.array([(independent_effort(x + h * e, inverse) - independent_effort(x - h * e,
                      inverse)) / (2 * h) for e in np.eye(len(x))])
    start = compiled.encode(compiled.spline.initial_guess(compiled.arguments()["bc"], 2.0), 2.0)
    grad0 = np.array([(independent_effort(start + h * e, inverse)
                       - independent_effort(start - h * e, inverse)) / (2 * h)
                      for e in np.eye(len(x))])
    assert np.abs(grad).max() < 1e-6 * np.abs(grad0).max()


def test_twelve_seeded_starts_reach_the_same_optimum(bounded) -> None:
    compiled, reference = bounded
    runs = multistart(compiled, starts=12, seed=7, processes=2)
    assert runs.successes == 12
    assert len(runs.optima) == 1 and runs.optima[0].count == 12
    objectives = np.array([r.objective for r in runs.results])
    assert np.ptp(objectives) <= 1e-8 * reference.objective
    assert runs.best.objective == pytest.approx(reference.objective, rel=1e-9)
    for r in runs.results:
        assert np.abs(r.control_points - reference.control_points).max() < 1e-5
    # Same seed, one process: bit-for-bit the same answers.
    again = multistart(compiled, starts=3, seed=7, processes=1)
    for a, b in zip(again.results, runs.results[:3]):
        assert np.array_equal(a.x, b.x)


def test_switched_on_constraints_hold_on_a_dense_resampling() -> None:
    hip_limit = lambda q, cos=np.cos: 100 + 50 * cos(q)  # noqa: E731 - weaker when flexed
    constraints = [
        K.torque_limits(lower=[None, -200, None], upper=[None, 200, None],
                        names=("ankle", "knee", "hip")),
        K.signal_bound("tau", 2, lower=lambda s: -hip_limit(s["q"][2], ca.cos),
                       upper=lambda s: hip_limit(s["q"][2], ca.cos), label="hip torque"),
        K.nonnegative("grf", 1, label="vertical ground reaction"),
        K.window("com", 0, -0.05, 0.20, label="centre of mass x"),
        K.ratio_window(("ground_moment", 0), ("grf", 1), -0.05, 0.20, label="CoP in foot"),
    ]
    free = build(study_problem(bounded=True)).solve()
    assert np.abs(free.signals["tau"][:, 1]).max() > 240  # so the knee limit is active
    result = build(study_problem(bounded=True, constraints=constraints)).solve()
    assert result.success, result.message
    assert result.violation_dense <= 1e-6 and result.constraint_violation <= 1e-6
    # Independent re-check at 4000 random times with the core's inverse dynamics.
    inverse = InverseDynamics.build(human_chain(three_link_body(Subject())), jit=False)
    t = np.sort(np.random.default_rng(5).uniform(0, result.duration, 4000))
    tr = result.trajectory
    q = tr.value(t)
    tau, forces, _ = inverse(q, tr.derivative(t, 1), tr.derivative(t, 2))
    assert np.abs(tau[:, 1]).max() <= 200 + 1e-6
    assert np.all(np.abs(tau[:, 2]) <= hip_limit(q[:, 2]) + 1e-6)
    assert np.abs(tau[:, 1]).max() > 199.9  # active: the limit shaped the motion
    feet = three_link_body(Subject()).feet_mass_kg * 9.81
    assert np.all(forces[:, 0, 1] + feet >= -1e-6)


def test_free_duration_finds_an_interior_effort_optimum() -> None:
    compiled = build(study_problem(bounded=True, duration=Duration.free(1.0, 6.0, 2.0)))
    result = compiled.solve()
    assert result.success, result.message
    T = result.duration
    assert 1.0 + 1e-3 < T < 6.0 - 1e-3
    fixed = build(study_problem(bounded=True))
    for other in (0.85 * T, 1.15 * T):
        assert fixed.solve(duration=other).objective > result.objective


@pytest.mark.parametrize(
    "spec",
    [
        {"total_work": 1.0},
        {"torque_change": 1.0},
        {"angular_jerk": 1.0},
        {"peak_torque": 1.0},
        {"dynamic_effort": 1.0, "torque_change": 1e-3},
    ],
)
def test_each_criterion_solves(spec: dict) -> None:
    result = build(study_problem(bounded=True, criteria=spec)).solve()
    assert result.success, result.message
    assert np.isfinite(result.objective)
    if "peak_torque" in spec:
        u = result.x[-1]
        assert u == pytest.approx(np.abs(result.signals["tau"]).max(), abs=1e-6)
        assert result.objective == pytest.approx(u, rel=1e-9)


def test_angular_jerk_is_the_exact_integral() -> None:
    compiled = build(study_problem(bounded=True, criteria={"angular_jerk": 1.0}))
    args = compiled.arguments()
    x = compiled.encode(compiled.spline.initial_guess(args["bc"], 2.0) + 0.1, 2.0)
    C, T, _ = compiled.decode(x, args["p"])
    # Midpoint rule on a fine grid: exact for a piecewise-constant integrand away from knots.
    t = (np.arange(80000) + 0.5) * T / 80000
    jerk = compiled.spline.trajectory(C, T).derivative(t, 3)
    assert compiled.objective(x, args["p"]) == pytest.approx((jerk**2).sum() * T / 80000,
                                                             rel=1e-8)


def test_new_subject_resolves_without_rebuilding(bounded) -> None:
    compiled, light = bounded
    _, heavy_p = human_signals(Subject(mass_kg=95.0, height_m=1.85))
    heavy = compiled.solve(parameters=heavy_p)
    assert heavy.success and heavy.objective > 1.5 * light.objective
    fresh = build(study_problem(bounded=True, parameters=heavy_p)).solve()
    assert heavy.objective == pytest.approx(fresh.objective, rel=1e-9)
    warm = compiled.solve(parameters=heavy_p, initial=light, warm_start=True)
    assert warm.objective == pytest.approx(fresh.objective, rel=1e-8)
    assert warm.iterations < heavy.iterations


def rich_problem() -> Problem:
    """Free T, every criterion, constraints, and a co-design variable (a knee spring)."""
    function, p = human_signals()
    q, qd, qdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    pp, z = ca.SX.sym("p", p.size), ca.SX.sym("z", 1)
    tau, grf, com, moment = function(q, qd, qdd, pp)
    spring = -z[0] * q[1]  # extends the knee
    motor = tau - ca.vertcat(0, spring, 0)
    signals = ca.Function("signals", [q, qd, qdd, pp, z], [motor, grf, com, moment],
                          ["q", "qd", "qdd", "p", "z"], ["tau", "grf", "com", "ground_moment"])
    return study_problem(
        bounded=True, signals=signals, duration=Duration.free(1.2, 4.0, 2.0),
        design=[DesignVariable("k_knee", 0.0, 150.0, 20.0)],
        criteria=[criterion("dynamic_effort"), criterion("torque_change", 1e-4),
                  criterion("angular_jerk", 1e-2), criterion("peak_torque", 5.0),
                  criterion("total_work", 0.1)],
        constraints=[K.nonnegative("grf", 1), K.torque_limits(upper=[None, 300, None]),
                     K.friction_cone("grf", 0, 1, 0.8)],
    )


def free_duration_problem() -> Problem:
    """Free T, no criterion of the third derivative (jerk, torque change): the Hessian
    in (q, q̇, q̈, T, y), carried to the control points through the curvature of
    q̇ = B₁c/T and q̈ = B₂c/T²."""
    problem = rich_problem()
    return replace(problem, criteria=[c for c in problem.criteria
                                      if c.name not in ("angular_jerk", "torque_change")])


def fixed_constrained_problem() -> Problem:
    """Fixed T (the chain rule is a re-indexing), per-sample constraints, peak epigraph."""
    return study_problem(
        bounded=True, criteria={"dynamic_effort": 1.0, "peak_torque": 3.0},
        constraints=[K.nonnegative("grf", 1), K.window("com", 0, -0.1, 0.3),
                     K.ratio_window(("ground_moment", 0), ("grf", 1), -0.05, 0.2)],
    )


def strided_problem() -> Problem:
    """Constraints at every 3rd sample only; free T keeps the general chain rule."""
    return replace(rich_problem(), constraint_stride=3)


def left_out_problem() -> Problem:
    """The strided problem without its vertical-force row (still computed, not imposed)."""
    problem = strided_problem()
    return replace(problem, left_out=(problem.signal_constraints()[0].label,))


@pytest.mark.parametrize("make", [rich_problem, free_duration_problem,
                                  fixed_constrained_problem, strided_problem, left_out_problem])
def test_structured_derivatives_equal_casadis_own(make) -> None:
    problem = make()
    structured, expanded = build(problem, mode="structured"), build(problem, mode="expand")
    args = structured.arguments()
    rng = np.random.default_rng(2)
    z = [40.0] if structured.n_z else None
    x = np.clip(structured.encode(structured.spline.initial_guess(args["bc"], 2.0), 2.3,
                                  z, [200.0]), args["lbx"], args["ubx"])
    x = x + 0.02 * rng.standard_normal(x.size)
    P = args["p"]
    lam = rng.standard_normal(structured.constraint_values(x, P).size)
    for name in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        a = structured.solver.get_function(name)
        b = expanded.solver.get_function(name)
        inputs = [x, P] if name != "nlp_hess_l" else [x, P, 0.7, lam]
        out_a, out_b = a(*inputs), b(*inputs)
        out_a = out_a if isinstance(out_a, (list, tuple)) else [out_a]
        out_b = out_b if isinstance(out_b, (list, tuple)) else [out_b]
        for u, v in zip(out_a, out_b):
            u, v = np.asarray(ca.densify(u)), np.asarray(ca.densify(v))
            assert np.abs(u - v).max() <= 1e-11 * max(1.0, np.abs(v).max()), name


def test_co_design_variable_is_optimised() -> None:
    problem = rich_problem()
    compiled = build(problem)
    result = compiled.solve()
    assert result.success, result.message
    k = result.design["k_knee"]
    assert 0.0 <= k <= 150.0 and k > 1.0  # a knee-extending spring helps
    assert result.constraint_violation <= 1e-6
    # The NLP sees k / 150 (its nominal size); unscaled, the same optimum comes out.
    unscaled = replace(problem, design=[DesignVariable("k_knee", 0.0, 150.0, 20.0, scale=1.0)])
    other = build(unscaled).solve()
    assert other.design["k_knee"] == pytest.approx(k, rel=1e-6)
    assert other.objective == pytest.approx(result.objective, rel=1e-9)


@pytest.mark.parametrize("trunk_rate_deg", [-0.85 / DEG])
def test_study_problem_reads_the_trunk_rate_in_rad_per_s(trunk_rate_deg: float) -> None:
    result = build(study_problem()).solve()
    assert result.qd[0, 2] == pytest.approx(trunk_rate_deg * DEG, abs=1e-12)
    assert np.allclose(result.q[0], np.array([63, 110, -113]) * DEG, atol=1e-12)
    assert np.allclose(result.q[-1], np.array([90, 0, 0]) * DEG, atol=1e-12)
    assert np.allclose(result.qd[-1], 0.0, atol=1e-12)


def test_jit_build_is_cached_and_solves_the_same(tmp_path, monkeypatch, bounded) -> None:
    from sitstand.optimize.jit import compiler

    if compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    first = build(study_problem(bounded=True), jit=True)
    libraries = sorted(p.name for p in tmp_path.glob("*.so"))
    assert libraries  # compiled
    second = build(study_problem(bounded=True), jit=True)
    assert sorted(p.name for p in tmp_path.glob("*.so")) == libraries  # reused, not rebuilt
    _, reference = bounded
    for compiled in (first, second):
        result = compiled.solve()
        assert result.objective == pytest.approx(reference.objective, rel=1e-12)
        assert np.allclose(result.x, reference.x, atol=1e-9)
    runs = multistart(second, starts=4, seed=1, processes=2)  # forked workers use the C too
    assert runs.successes == 4 and len(runs.optima) == 1


def test_resampled_signals_match_the_core_inverse_dynamics(bounded) -> None:
    compiled, result = bounded
    dense = compiled.resample(result, samples=777)
    inverse = InverseDynamics.build(human_chain(three_link_body(Subject())), jit=False)
    tau, _, _ = inverse(dense["q"], dense["qd"], dense["qdd"])
    assert np.allclose(dense["signals"]["tau"], tau, atol=1e-9)
    assert np.allclose(dense["q"], result.trajectory.value(dense["t"]), atol=1e-12)


def test_mx_mode_agrees(bounded) -> None:
    _, reference = bounded
    result = build(study_problem(bounded=True), mode="mx").solve()
    assert result.objective == pytest.approx(reference.objective, rel=1e-10)


def test_duration_dependent_control_point_limit_is_enforced() -> None:
    """Free T moves the trunk's second control point (c1 = q0 + q̇0 T / 3m): a row of g."""
    lower = np.array([40.0, -5.0, -116.5]) * DEG
    compiled = build(study_problem(lower=lower, upper=np.array([120.0, 140.0, 20.0]) * DEG,
                                   duration=Duration.free(1.0, 6.0, 1.2),
                                   criteria={"angular_jerk": 1.0}))
    assert compiled.dep_in_g
    result = compiled.solve()
    assert result.success, result.message
    # Jerk prefers the longest motion; the hull limit on c1 stops it at T = 3m·Δ/|q̇0|.
    T_max = 3 * 8 * (lower[2] - (-113 * DEG)) / -0.85
    assert result.duration == pytest.approx(T_max, rel=1e-6)
    # IPOPT relaxes bounds by 1e-8 (relative): the reported violation says so.
    assert result.control_points[1, 2] >= lower[2] - 1e-7
    assert result.constraint_violation <= 1e-7


def test_multistart_reports_distinct_optima_best_first() -> None:
    """Total work (a smoothed |τ q̇|) has several local optima from random starts."""
    compiled = build(study_problem(bounded=True, criteria={"total_work": 1.0}))
    runs = multistart(compiled, starts=6, seed=0, processes=2)
    objectives = [o.result.objective for o in runs.optima]
    assert objectives == sorted(objectives)
    assert sum(o.count for o in runs.optima) == runs.successes
    assert runs.best is runs.optima[0].result
    assert runs.best.objective == min(r.objective for r in runs.results if r.success)
    assert len(runs.optima) >= 2


def test_back_off_goes_to_the_samples_around_a_dip() -> None:
    """A dip between two constrained samples tightens those two only, by row."""
    s_samples = np.array([0.0, 0.5, 1.0])
    s_dense = np.linspace(0.0, 1.0, 9)
    v = np.zeros((2, 9))
    v[0, 2] = 0.3  # row 0 dips at s = 0.25, between samples 0 and 1
    v[1, 7] = 0.1  # row 1 dips at s = 0.875, between samples 1 and 2
    v[1, 6] = 0.2  # … and deeper at s = 0.75
    dips = _dips_by_sample(v, s_dense, s_samples).reshape(3, 2)  # (sample, row)
    assert np.array_equal(dips, [[0.3, 0.0], [0.3, 0.2], [0.0, 0.2]])


def test_dips_by_sample_equal_a_scatter_maximum() -> None:
    """The contiguous-run maximum against the plain scatter one (``np.maximum.at``), on
    random rows: unequal sample spacing, dense times on samples and outside them, inf."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        s_samples = np.sort(rng.uniform(0.1, 0.9, rng.integers(1, 12)))
        s_dense = np.sort(np.concatenate([rng.uniform(0.0, 1.0, rng.integers(1, 80)),
                                          s_samples[rng.random(len(s_samples)) < 0.5]]))
        v = np.maximum(rng.standard_normal((rng.integers(0, 5), len(s_dense))), 0.0)
        if v.size:
            v.flat[rng.integers(v.size)] = np.inf
        Nc = len(s_samples)
        right = np.clip(np.searchsorted(s_samples, s_dense), 0, Nc - 1)
        reference = np.zeros((v.shape[0], Nc))
        for side in (np.clip(right - 1, 0, Nc - 1), right):
            np.maximum.at(reference.T, side, v.T)
        assert np.array_equal(_dips_by_sample(v, s_dense, s_samples),
                              reference.reshape(-1, order="F"))


def test_strided_constraints_still_hold_densely() -> None:
    constraints = [K.torque_limits(lower=[None, -200, None], upper=[None, 200, None]),
                   K.nonnegative("grf", 1), K.window("com", 0, -0.05, 0.20)]
    every = build(study_problem(bounded=True, constraints=constraints)).solve()
    strided_compiled = build(study_problem(bounded=True, constraints=constraints,
                                           constraint_stride=4))
    assert strided_compiled.constraint_values(every.x, strided_compiled.arguments()["p"]).size \
        == 3 * 26  # samples 0, 4, …, 96 and 99
    strided = strided_compiled.solve()
    assert strided.success, strided.message
    assert strided.violation_dense <= 1e-6
    assert strided.objective == pytest.approx(every.objective, rel=1e-3)


@pytest.mark.parametrize("make", [rich_problem, fixed_constrained_problem])
def test_a_left_out_constraint_is_as_if_it_were_not_there(make) -> None:
    """Leaving a constraint out (``Problem.left_out``) gives the NLP of the problem
    without it: the same g and derivatives at any point, and the same optimum."""
    problem = make()
    dropped = problem.signal_constraints()[0].label
    without = replace(problem, constraints=[c for c in problem.signal_constraints()
                                            if c.label != dropped])
    left, plain = build(replace(problem, left_out=(dropped,))), build(without)
    assert left.rows.labels.count(dropped) == 1  # named, never imposed
    assert not np.any(left.rows.label == left.rows.labels.index(dropped))
    args = plain.arguments()
    assert left.arguments()["lbg"].size == args["lbg"].size
    rng = np.random.default_rng(5)
    z = [40.0] if plain.n_z else None
    x = np.clip(plain.encode(plain.spline.initial_guess(args["bc"], 2.0), 2.3, z, [200.0]),
                args["lbx"], args["ubx"]) + 0.02 * rng.standard_normal(plain.nx)
    P = args["p"]
    lam = rng.standard_normal(args["lbg"].size)
    for name in ("nlp_grad_f", "nlp_jac_g", "nlp_hess_l"):
        inputs = [x, P] if name != "nlp_hess_l" else [x, P, 0.7, lam]
        out_a = left.solver.get_function(name)(*inputs)
        out_b = plain.solver.get_function(name)(*inputs)
        out_a = out_a if isinstance(out_a, (list, tuple)) else [out_a]
        out_b = out_b if isinstance(out_b, (list, tuple)) else [out_b]
        for u, v in zip(out_a, out_b):
            u, v = np.asarray(ca.densify(u)), np.asarray(ca.densify(v))
            assert np.abs(u - v).max() <= 1e-11 * max(1.0, np.abs(v).max()), name
    a, b = left.solve(), plain.solve()
    assert a.success and b.success
    assert a.objective == pytest.approx(b.objective, rel=1e-9)
    assert np.allclose(a.x, b.x, rtol=1e-6, atol=1e-6)
    assert left.evaluate(a.x, P)["G"].shape == plain.evaluate(b.x, P)["G"].shape


def test_left_out_names_a_constraint() -> None:
    problem = replace(rich_problem(), left_out=("no such row",))
    with pytest.raises(InputError, match="left_out: no signal constraint is labelled"):
        build(problem)
