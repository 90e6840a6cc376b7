"""The solution on the dense grid, evaluated once for the solver's re-check and the audit
(``CompiledProblem.dense_evaluation``)."""

from dataclasses import replace

import numpy as np
import pytest

from sitstand.optimize import nlp
from sitstand.scenarios.predict import _numbers, prepare
from sitstand.scenarios.scenario import load_preset
from sitstand.scenarios.validity import dense_times


@pytest.fixture(scope="module")
def aided():
    sc = load_preset("aided-spring")
    predictor = prepare(sc)
    return sc, predictor, predictor.predict(starts=1, processes=1)


def test_it_is_evaluate_on_the_audits_times_and_read_only(aided):
    sc, predictor, prediction = aided
    compiled = predictor.compiled
    P = compiled.arguments(**_numbers(sc))["p"]
    x = np.asarray(prediction.best.x, dtype=float)
    pr = compiled.problem
    expected = compiled.evaluate(x, P, dense_times(pr.samples, pr.dense_factor))
    got = compiled.dense_evaluation(x, P)
    for key in ("t", "q", "qd", "G"):
        assert np.array_equal(got[key], expected[key]), key
    for name, value in expected["signals"].items():
        assert np.array_equal(got["signals"][name], value), name
    with pytest.raises(ValueError):
        got["q"][0, 0] = 0.0  # shared with the next caller: read-only
    again = compiled.dense_evaluation(x, P)
    assert again["q"] is got["q"] and again is not got
    other = compiled.dense_evaluation(x + 1e-9, P)  # another point: evaluated anew
    assert other["q"] is not got["q"]


def test_a_re_solve_evaluates_no_point_twice_on_the_dense_grid(aided, monkeypatch):
    """The warm solve's own re-checks (its back-off's walk) evaluate other points; the
    answer's re-check and its audit share one evaluation (before: one more each time)."""
    sc, predictor, prediction = aided
    changed = sc.with_subject(replace(sc.subject, mass_kg=sc.subject.mass_kg * 1.05))
    predictor.resolve(changed, prediction)  # the warm solver's first build
    pr = predictor.compiled.problem
    dense = pr.dense_factor * (pr.samples - 1) + 1
    calls = []
    evaluate = nlp.CompiledProblem.evaluate

    def counted(self, x, P, s=None):
        if s is not None and len(s) == dense:
            calls.append((id(self), np.asarray(x, dtype=float).tobytes()))
        return evaluate(self, x, P, s)

    monkeypatch.setattr(nlp.CompiledProblem, "evaluate", counted)
    answer = predictor.resolve(changed, prediction)
    assert answer.summary["valid"] and answer.summary["validity"]  # audited
    assert calls and len(calls) == len(set(calls)), "a point evaluated twice on the grid"


def test_the_reported_grid_is_compiled_and_gives_the_interpreted_numbers(aided):
    """The reported trajectory's 201 samples (``Problem.report_samples``) have a compiled
    evaluation, built with the samples' and the dense grid's; it gives the numbers of
    CasADi's virtual machine bit for bit (the same operations in the same order)."""
    from sitstand.scenarios.predict import DENSE_SAMPLES

    sc, predictor, prediction = aided
    compiled = predictor.compiled
    assert compiled.problem.report_samples == DENSE_SAMPLES
    probe = compiled._probe(DENSE_SAMPLES)
    assert probe is not compiled.probe and not probe.is_a("MXFunction")  # compiled C
    P = compiled.arguments(**_numbers(sc))["p"]
    x = np.asarray(prediction.best.x, dtype=float)
    s = np.linspace(0.0, 1.0, DENSE_SAMPLES)
    got = compiled.evaluate(x, P, s)
    compiled._probes[DENSE_SAMPLES] = nlp._mapped_probe(compiled.probe, DENSE_SAMPLES).function
    try:
        interpreted = compiled.evaluate(x, P, s)
    finally:
        compiled._probes[DENSE_SAMPLES] = probe
    for key in ("q", "qd", "L", "G", "E"):
        assert np.array_equal(got[key], interpreted[key]), key
    for name, value in interpreted["signals"].items():
        assert np.array_equal(got["signals"][name], value), name
