"""The dense SQP of warm re-solves (:mod:`sitstand.optimize.sqp`).

Checked against a closed form (a point's projection on a disc, with an indefinite
Lagrangian Hessian at the start), against IPOPT on the aided-spring rise after a change
of the subject, and its fallback: a run that does not converge hands over to IPOPT. Its
QP's convexification is checked against its defining identities.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

import sitstand.optimize.sqp as sqp_module
from sitstand.optimize.sqp import NlpEvaluators, SQPOptions, _convex_on_active_face, sqp
from sitstand.scenarios.predict import _numbers, prepare
from sitstand.scenarios.scenario import load_scenario


def _disc_problem():
    """min (x − a)² + (y − b)² − 0.5·x·y  s.t.  x² + y² ≤ 1,  x ≥ 0 (p = (a, b))."""
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 2)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", 1)
    f = ca.sumsqr(x - p) - 0.5 * x[0] * x[1]
    g = ca.sumsqr(x)
    H = ca.triu(ca.hessian(lam_f * f + lam_g * g, x)[0])
    return NlpEvaluators.of_functions(
        ca.Function("v", [x, p], [f, g]), ca.Function("gf", [x, p], [f, ca.gradient(f, x)]),
        ca.Function("jg", [x, p], [g, ca.jacobian(g, x)]),
        ca.Function("h", [x, p, lam_f, lam_g], [H]), [2.0, 1.0],
    )


def test_sqp_matches_ipopt_on_a_disc_with_an_indefinite_hessian():
    ev = _disc_problem()
    bounds = {"lbx": np.array([0.0, -np.inf]), "ubx": np.array([np.inf, np.inf]),
              "lbg": np.array([-np.inf]), "ubg": np.array([1.0])}
    out = sqp(ev, np.array([0.1, -0.9]), np.zeros(2), np.zeros(1), bounds)
    assert out.converged, out.message
    # The reference: IPOPT on the same problem.
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": ca.sumsqr(x - ca.DM([2.0, 1.0])) - 0.5 * x[0] * x[1],
           "g": ca.sumsqr(x)}
    ref = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-12},
                                         "print_time": False})(
        x0=[0.1, -0.9], lbx=[0, -np.inf], ubg=1.0)
    np.testing.assert_allclose(out.x, np.asarray(ref["x"]).ravel(), atol=1e-8)
    assert out.lam_g[0] == pytest.approx(float(ref["lam_g"]), rel=1e-6)
    # First-order conditions hold with the SQP's own multipliers, to what its stopping
    # rule (the last step below 1e-8) leaves: the residual is −H d, H of order 1.
    _, grad, g, J = ev.first_order(out.x)
    assert np.abs(grad + J.T @ out.lam_g + out.lam_x).max() < 5e-8
    assert g[0] == pytest.approx(1.0, abs=1e-8)  # the disc's edge is active (feasibility_tol)


def test_first_order_is_kept_for_the_same_point_until_the_parameters_change():
    ev = _disc_problem()
    x = np.array([0.3, 0.4])
    f, grad, g, J = ev.first_order(x)
    assert ev.first_order(x.copy())[1] is grad  # kept, not evaluated again
    with pytest.raises(ValueError):
        grad[0] = 1.0  # read-only: a caller cannot change what the next one is given
    assert ev.first_order(x + 1e-12)[1] is not grad
    ev.set_parameters(np.array([0.0, 0.0]))  # (a, b) = 0: f = |x|² − 0.5 x y
    f0, grad0, _, _ = ev.first_order(x)
    assert f0 == pytest.approx(0.25 - 0.06)
    np.testing.assert_allclose(grad0, [0.6 - 0.2, 0.8 - 0.15])


def test_finishing_iterations_extend_only_a_run_about_to_converge():
    """After ``max_iter``, up to ``finishing`` more iterations while the last step was a
    full one below ``finish_step``: the disc converges at its 7th QP (6 steps)."""
    ev = _disc_problem()
    bounds = {"lbx": np.array([0.0, -np.inf]), "ubx": np.array([np.inf, np.inf]),
              "lbg": np.array([-np.inf]), "ubg": np.array([1.0])}
    x0, run = np.array([0.1, -0.9]), dict(lam_x=np.zeros(2), lam_g=np.zeros(1))
    free = sqp(ev, x0, bounds=bounds, **run)
    assert free.converged and free.iterations == 6
    cut = sqp(ev, x0, bounds=bounds, options=SQPOptions(max_iter=6, finishing=0), **run)
    assert not cut.converged and cut.iterations == 6
    finished = sqp(ev, x0, bounds=bounds, options=SQPOptions(max_iter=6, finishing=3), **run)
    assert finished.converged
    np.testing.assert_allclose(finished.x, free.x, atol=1e-12)
    # Three steps in, the last step is still long: no extension.
    early = sqp(ev, x0, bounds=bounds, options=SQPOptions(max_iter=3, finishing=3), **run)
    assert not early.converged and early.iterations == 3


@pytest.mark.parametrize("seed", range(5))
def test_the_screened_qp_is_the_whole_qp(seed):
    """``dense_qp`` gives DAQP first only the rows near their bounds, then adds the left-out
    rows the answer violates: the same step and multipliers as DAQP on every row. Built
    so that a left-out row must bind: the near rows hold at the unconstrained minimiser
    d*, 20 far ones do not (so the QP on the near rows alone would answer d*)."""
    import daqp

    rng = np.random.default_rng(seed)
    n, m = 8, 300
    B = rng.standard_normal((n, n))
    H = B @ B.T + 0.1 * np.eye(n)
    grad = 100.0 * rng.standard_normal(n)
    free = -np.linalg.solve(H, grad)
    J = rng.standard_normal((m, n))
    J *= -np.sign(J @ free)[:, None]  # every row decreases towards d* ...
    far = np.arange(m) < 20
    J[far] *= -1.0  # ... but the far ones, which d* violates
    slack = np.where(far, rng.uniform(0.3, 0.9, m) * (J @ free), rng.choice([1e-5, 1.0], size=m))
    assert np.all(slack[far] / np.abs(J[far]).sum(axis=1) > sqp_module._SCREEN)
    lo = np.concatenate([np.full(n, -1e3), np.full(m, -np.inf)])
    hi = np.concatenate([np.full(n, 1e3), slack])
    sense = np.zeros(n + m, dtype=np.int32)
    dual = np.zeros(n + m)
    d, lam, _ = sqp_module.dense_qp(H, grad, J, lo, hi, sense, dual)
    reference, _, flag, info = daqp.solve(H, grad, J, np.minimum(hi, 1e30),
                                          np.maximum(lo, -1e30), sense, dual_start=dual)
    assert flag >= 1 and d is not None
    assert (np.abs(info["lam"][n:][far]) > 0).any()  # a row left out at first binds
    np.testing.assert_allclose(d, reference, atol=1e-9)
    np.testing.assert_allclose(lam, info["lam"], atol=1e-7)


def _circle_problem():
    """Nocedal & Wright's Maratos example (Example 15.4): min 2(x² + y² − 1) − x
    s.t. x² + y² = 1, the answer (1, 0) with λ = −3/2."""
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 0)
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", 1)
    f = 2 * (ca.sumsqr(x) - 1) - x[0]
    g = ca.sumsqr(x)
    H = ca.triu(ca.hessian(lam_f * f + lam_g * g, x)[0])
    return NlpEvaluators.of_functions(
        ca.Function("v", [x, p], [f, g]), ca.Function("gf", [x, p], [f, ca.gradient(f, x)]),
        ca.Function("jg", [x, p], [g, ca.jacobian(g, x)]),
        ca.Function("h", [x, p, lam_f, lam_g], [H]), np.zeros(0),
    )


@pytest.mark.parametrize("corrections, alpha", [(0, 0.125), (1, 0.125), (2, 1.0), (4, 1.0)])
def test_a_second_correction_saves_the_full_step_on_a_curved_constraint(
        monkeypatch, corrections, alpha):
    """From (cos 1.2, sin 1.2) on the circle the full SQP step raises the merit (the
    Maratos effect), and so does it once corrected; corrected twice it is accepted. So
    the line search corrects while the violation falls, up to MAX_CORRECTIONS times."""
    ev = _circle_problem()
    b = {"lbx": np.full(2, -np.inf), "ubx": np.full(2, np.inf), "lbg": np.ones(1),
         "ubg": np.ones(1)}
    x = np.array([np.cos(1.2), np.sin(1.2)])
    dual = np.array([0.0, 0.0, -1.5])
    f, grad, g, J = ev.first_order(x)
    H = _convex_on_active_face(ev.lagrangian_hessian(x, dual[2:]), J, dual, 2, 1e-8)
    sense = np.array([0, 0, 5], dtype=np.int32)  # the row is an equality
    d, new_dual, _ = sqp_module.dense_qp(H, grad, J,
                                         np.concatenate([b["lbx"] - x, b["lbg"] - g]),
                                         np.concatenate([b["ubx"] - x, b["ubg"] - g]), sense,
                                         dual)
    penalty = 1.1 * float(np.abs(new_dual).max())
    monkeypatch.setattr(sqp_module, "MAX_CORRECTIONS", corrections)
    step = sqp_module._line_search(ev, x, d, f, float(grad @ d), penalty, b, H, grad, J, g,
                                   sense, new_dual)
    assert step is not None and step[0] == alpha
    if alpha == 1.0:  # the corrected step is nearer the circle (0.09 off, not 0.87)
        _, g_new = ev.f_g(step[1])
        assert abs(g_new[0] - 1.0) < 0.2 * abs(np.sum((x + d) ** 2) - 1.0)


@pytest.fixture(scope="module")
def spring_rise():
    sc = replace(load_scenario("aided-spring"), starts=1)  # stiffness, length, ground free
    predictor = prepare(sc)
    full = predictor.compiled
    # At the samples only (no back-off), so that a change of the subject is all that
    # moves the optimum; the back-off's re-solves are solve()'s, tested elsewhere.
    nominal = full.solve(refine=False, **_numbers(sc))
    assert nominal.status in ("solved", "violated_between_samples")
    return sc, full, nominal


def test_sqp_warm_resolve_equals_ipopt_after_a_mass_change(spring_rise):
    sc, full, nominal = spring_rise
    changed = sc.with_subject(replace(sc.subject, mass_kg=sc.subject.mass_kg * 1.05))
    numbers = _numbers(changed)
    fast = full.solve(initial=nominal, warm_start=True, method="sqp", refine=False, **numbers)
    ipopt = full.solve(initial=nominal, warm_start=True, refine=False, **numbers)
    assert fast.extra["method"] == "sqp", fast.message
    assert fast.return_status == "SQP_Converged" and ipopt.return_status == "Solve_Succeeded"
    assert fast.iterations < ipopt.iterations
    assert fast.objective == pytest.approx(ipopt.objective, rel=1e-6)
    assert fast.violation_samples <= 1e-8


def test_sqp_that_does_not_converge_falls_back_to_ipopt(spring_rise, monkeypatch):
    sc, full, nominal = spring_rise
    import sitstand.optimize.sqp as module

    calls = []

    def stopped_early(ev, x, lam_x, lam_g, bounds, options=None):
        calls.append(1)
        return module.sqp(ev, x, lam_x, lam_g, bounds, SQPOptions(max_iter=1))

    monkeypatch.setattr(module, "sqp", stopped_early)
    changed = sc.with_subject(replace(sc.subject, height_m=sc.subject.height_m * 1.03))
    result = full.solve(initial=nominal, warm_start=True, method="sqp", refine=False,
                        **_numbers(changed))
    assert calls and result.extra["method"] == "ipopt"
    assert result.return_status == "Solve_Succeeded"


def test_a_warm_sqp_answer_left_violated_is_solved_again_cold(spring_rise):
    """The fast path never decides a failure: with the back-off's walk cut to no step
    (``max_refinements=0``), the warm SQP's answer dips between the samples, so it is
    not solved; the answer is then the cold solve's from the previous motion (the
    reference of a re-solve), with the SQP's own ending kept in ``extra``."""
    sc, full, nominal = spring_rise
    numbers = _numbers(sc.with_subject(replace(sc.subject, mass_kg=sc.subject.mass_kg * 1.05)))
    fast = full.solve(initial=nominal, warm_start=True, method="sqp", refine=False, **numbers)
    assert fast.extra["method"] == "sqp" and fast.violation_dense > full.problem.tolerance
    answer = full.solve(initial=nominal, warm_start=True, method="sqp", max_refinements=0,
                        **numbers)
    assert answer.extra["fast_path"].startswith("violated_between_samples")
    assert answer.extra["method"] == "ipopt"
    cold = full.solve(initial=nominal, max_refinements=0, **numbers)
    assert answer.objective == pytest.approx(cold.objective, rel=1e-12)
    assert answer.status == cold.status


def test_the_convexification_changes_nothing_on_the_active_face():
    """``_convex_on_active_face``: positive definite, the same reduced Hessian, the same
    step on the active face; and nothing changed where H needs nothing. The two active
    rows are nearly parallel (as pairs of neighbouring samples of one row are), and H is
    indefinite along their difference, which the rows forbid."""
    rng = np.random.default_rng(3)
    n = 6
    a = rng.standard_normal(n)
    J = np.vstack([a, a + 1e-3 * rng.standard_normal(n), rng.standard_normal(n)])
    Y, _ = np.linalg.qr(J[:2].T)  # the active rows' span
    Z = scipy.linalg.null_space(J[:2])
    B = rng.standard_normal((n - 2, n - 2))
    H = (Z @ (B @ B.T + np.eye(n - 2)) @ Z.T + Y @ np.diag([-5e4, 3.0]) @ Y.T
         + 0.1 * (Y @ rng.standard_normal((2, n - 2)) @ Z.T))
    H = 0.5 * (H + H.T)
    dual = np.zeros(n + 3)
    dual[n:n + 2] = [2.0, -1.0]  # rows 0 and 1 active, row 2 not
    lifted = _convex_on_active_face(H, J, dual, n, 1e-8)
    assert np.linalg.eigvalsh(H).min() < 0
    assert np.linalg.eigvalsh(lifted).min() > 0
    np.testing.assert_allclose(Z.T @ (lifted - H), 0.0, atol=1e-9 * np.abs(H).max())

    def face_step(M):  # min ½dᵀMd + cᵀd  s.t.  J[:2] d = r
        c, r = rng.standard_normal(n), rng.standard_normal(2)
        K = np.block([[M, J[:2].T], [J[:2], np.zeros((2, 2))]])
        return np.linalg.solve(K, np.concatenate([-c, r]))[:n]

    state = rng.bit_generator.state
    d_h = face_step(H)
    rng.bit_generator.state = state
    np.testing.assert_allclose(face_step(lifted), d_h, rtol=1e-7, atol=1e-12)
    # Where H is already well inside positive definiteness, it is returned as it was.
    P = B @ B.T + np.eye(n - 2)
    well = Z @ P @ Z.T + Y @ np.diag([4.0, 3.0]) @ Y.T
    np.testing.assert_array_equal(_convex_on_active_face(well, J, dual, n, 1e-8), well)


def test_the_reflection_is_skipped_only_where_it_would_change_nothing():
    """``_convexified``: H itself when every eigenvalue is above the floor (the Cholesky
    test), which the eigendecomposition's route gives back only to rounding; the
    reflection where one is not (negative, or positive below the floor)."""
    rng = np.random.default_rng(8)
    Q, _ = np.linalg.qr(rng.standard_normal((7, 7)))
    floor = 1e-8

    def reflected(values):  # the eigendecomposition's route, written out
        H = (Q * values) @ Q.T
        lowest = floor * max(np.abs(values).max(), 1.0)
        return H, (Q * np.maximum(np.abs(values), lowest)) @ Q.T

    H, expected = reflected(np.array([1e6, 3e4, 50.0, 2.0, 1.0, 0.3, 1e-1]))
    assert sqp_module._convexified(H, floor) is H
    np.testing.assert_allclose(H, expected, rtol=0, atol=1e-9)
    for values in ([1e6, 3e4, 50.0, 2.0, 1.0, 0.3, -40.0],  # indefinite: reflected
                   [1e6, 3e4, 50.0, 2.0, 1.0, 0.3, 1e-4]):  # below the floor: lifted
        H, expected = reflected(np.array(values))
        out = sqp_module._convexified(H, floor)
        assert out is not H
        np.testing.assert_allclose(out, expected, rtol=0, atol=1e-8 * 1e6)
        assert np.linalg.eigvalsh(out).min() >= 0.99 * floor * 1e6
