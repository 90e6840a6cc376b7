"""Tiered C compilation: a first build compiles quickly (tcc, or gcc's -O0 for a large
source), the optimised library comes later from the background compiler.

The tiers must give the same numbers bit for bit (same operations, same order), and the
next build must pick the optimised library up once the background compiler is done.
The tests of gcc's own tiers switch the quick compiler off (``SITSTAND_QUICK_CC=""``).
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from sitstand.optimize import jit


@pytest.fixture(autouse=True)
def _background_at_normal_priority(monkeypatch):
    """The background compiler at normal priority here: with the test files side by side
    on every core (pytest-xdist), the other core runs another file's tests, and a compiler
    in the idle class waited past these tests' 60 s (both cores busy the whole time)."""
    monkeypatch.setattr(jit, "background_priority", lambda: "")


def _function() -> ca.Function:
    x = ca.SX.sym("x", 6)
    y = x
    for k in range(12):  # enough arithmetic that -O0 and -Og code differ
        y = ca.sin(y) * ca.cos(y[::-1]) + 0.1 * k * y**2 / (1 + y**2)
    return ca.Function("tiered_probe", [x], [y, ca.hessian(ca.sum1(y), x)[0]])


def _wait_for(pattern: str, directory, timeout: float = 60.0) -> list:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not list(directory.glob("*.pending")):
            break
        time.sleep(0.2)
    return sorted(p.name for p in directory.glob(pattern))


def test_large_source_is_compiled_fast_first_then_optimised(tmp_path, monkeypatch) -> None:
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.setenv("SITSTAND_QUICK_CC", "")
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    monkeypatch.setattr(jit, "TIERED_BYTES", 0)  # every source counts as large
    f = _function()
    x = np.linspace(-1.0, 1.3, 6)
    reference = [np.asarray(v) for v in f(x)]

    (first,) = jit.compile_functions([f], "tiers")
    fast_libraries = sorted(p.name for p in tmp_path.glob("*.so"))
    assert len(fast_libraries) == 1
    libraries = _wait_for("*.so", tmp_path)
    assert len(libraries) == 2, "the optimised library was not compiled in the background"
    assert not list(tmp_path.glob("*.c")) and not list(tmp_path.glob("*.tmp"))

    (second,) = jit.compile_functions([f], "tiers")
    assert sorted(p.name for p in tmp_path.glob("*.so")) == libraries  # nothing new
    for compiled in (first, second):
        for got, want in zip(compiled(x), reference):
            assert np.allclose(np.asarray(got), want, rtol=1e-13, atol=1e-13)
    for a, b in zip(first(x), second(x)):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # same numbers, bit for bit


def test_custom_flags_switch_tiers_off(tmp_path, monkeypatch) -> None:
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.setenv("SITSTAND_CFLAGS", "-O1")
    monkeypatch.setattr(jit, "TIERED_BYTES", 0)
    jit.compile_functions([_function()], "tiers")
    assert len(list(tmp_path.glob("*.so"))) == 1
    assert not list(tmp_path.glob("*.pending"))


def test_a_source_above_its_limit_runs_in_the_virtual_machine_until_optimised(
        tmp_path, monkeypatch) -> None:
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.setenv("SITSTAND_QUICK_CC", "")
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    z = ca.SX.sym("z")
    f, other = _function(), ca.Function("small_probe", [z], [2.0 * z])
    x = np.linspace(-1.0, 1.3, 6)

    (first, small), awaited = jit.compile_tracked([f, other], "tiers", [0, None])
    assert first is f  # CasADi's own evaluation, nothing compiled at -O0
    assert small is not other  # no limit: compiled as always
    assert len(awaited) == 1 and not awaited[0].exists()
    libraries = _wait_for("*.so", tmp_path)
    assert awaited[0].exists(), "the optimised library was not compiled in the background"
    assert len(libraries) == 2
    (second,), again = jit.compile_tracked([f], "tiers", [0])
    assert second is not f and second.name() == f.name() and again == ()
    for a, b in zip(first(x), second(x)):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # same numbers, bit for bit


@pytest.mark.parametrize("quick", ["", jit.QUICK_COMPILER])
def test_a_predictor_rebuilds_once_the_optimised_libraries_are_there(
        tmp_path, monkeypatch, quick):
    """A build with an empty cache that interpreted a function (gcc alone) or compiled
    them all with the quick compiler is replaced by the optimised one once the
    background compiler is done: same answers, bit for bit."""
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    if quick and shutil.which(quick) is None:
        pytest.skip(f"no {quick}")
    monkeypatch.setenv("SITSTAND_QUICK_CC", quick)
    monkeypatch.setattr(jit, "QUICK_ABOVE_BYTES", 0)  # every source to the quick compiler
    from sitstand.optimize import nlp
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    monkeypatch.setattr(nlp, "INTERPRET_HESSIAN_BYTES", 0)  # the unaided one too
    predictor = prepare(load_preset("unaided"))
    solver = predictor.relaxed
    assert solver is not None
    first = solver.compiled
    assert first.awaited_libraries and not first.upgradable()
    before = predictor.predict(starts=1)
    _wait_for("*.so", tmp_path)
    assert first.upgradable()
    second = solver.compiled
    assert second is not first and not second.awaited_libraries
    after = predictor.predict(starts=1)
    assert after.best.objective == before.best.objective
    assert np.array_equal(after.best.x, before.best.x)


def test_the_relaxed_and_full_problems_share_their_compiled_functions(tmp_path, monkeypatch):
    """The relaxed problem leaves the feet's rows out of g but computes them, so the full
    problem's first build compiles one library more: its constraint Jacobian."""
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    monkeypatch.setenv("SITSTAND_QUICK_CC", "")  # no background libraries to count
    predictor = prepare(load_preset("unaided"))  # builds the relaxed problem
    relaxed = {p.name for p in tmp_path.glob("*.so")}
    predictor.compiled  # noqa: B018 - the full problem
    added = {p.name for p in tmp_path.glob("*.so")} - relaxed
    assert len(added) == 1 and next(iter(added)).startswith("sitstand_nlp_sample_jacobian")
    assert predictor.relaxed is not None
    assert predictor.relaxed.problem.left_out and predictor.relaxed.model is predictor.model
    # ... and takes the relaxed build's compiled functions as they are (build's twin)
    full, relaxed_build = predictor.compiled, predictor.relaxed.compiled
    assert full.kernels is not None and relaxed_build.kernels is not None
    for k in (0, 2, 3):  # value, span gradient, span Hessian
        assert full.kernels.compiled[k] is relaxed_build.kernels.compiled[k]
    assert full.kernels.compiled[1] is not relaxed_build.kernels.compiled[1]
    assert all(full._probes[k] is f for k, f in relaxed_build._probes.items())


def test_a_build_from_its_twin_is_the_build_alone_bit_for_bit() -> None:
    """The full problem built from its relaxed twin's functions and built on its own:
    the same f, g, ∇f, Jacobian and Hessian at any point, bit for bit, and the same
    prediction."""
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    from sitstand.optimize.nlp import build
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    predictor = prepare(load_preset("aided-spring"))
    assert predictor.relaxed is not None
    twin = predictor.relaxed.compiled
    shared = build(predictor.problem, jit=True, twin=twin)
    alone = build(predictor.problem, jit=True)
    assert shared.kernels.compiled[3] is twin.kernels.compiled[3]  # type: ignore[union-attr]
    assert alone.kernels.compiled[3] is not twin.kernels.compiled[3]  # type: ignore[union-attr]
    P = alone.arguments()["p"]
    rng = np.random.default_rng(3)
    x0 = np.asarray(alone.solve().x, dtype=float)
    lam = rng.normal(size=alone.lbg.size)
    for x in (x0, x0 + 1e-2 * rng.normal(size=x0.size)):
        for name, args in (("grad_f", (x, P)), ("jac_g", (x, P)),
                           ("hess_lag", (x, P, 1.0, lam))):
            a = shared.derivative_options[name].call(list(args))
            b = alone.derivative_options[name].call(list(args))
            assert len(a) == len(b)
            for u, v in zip(a, b):
                assert np.array_equal(np.asarray(u), np.asarray(v)), name
        for u, v in zip(shared.nlp_function(x, P), alone.nlp_function(x, P)):
            assert np.array_equal(np.asarray(u), np.asarray(v))
        dense_a, dense_b = shared.evaluate(x, P), alone.evaluate(x, P)
        assert np.array_equal(dense_a["G"], dense_b["G"])
    a, b = shared.solve(method="ipopt"), alone.solve(method="ipopt")
    assert a.objective == b.objective and np.array_equal(a.x, b.x)


def test_a_twin_is_not_used_where_its_functions_differ_or_are_upgradable(monkeypatch):
    """Another problem (more samples) is no twin; nor a build whose optimised libraries
    now exist (the new build must find them), while a twin still waiting passes its wait
    on to the build."""
    from dataclasses import replace

    from sitstand.optimize import nlp
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    predictor = prepare(load_preset("unaided"))
    assert predictor.relaxed is not None
    twin = predictor.relaxed.compiled
    problem = predictor.problem
    assert nlp._reusable(twin, problem, "structured", True) is twin
    assert nlp._reusable(twin, replace(problem, samples=problem.samples + 10),
                         "structured", True) is None
    assert nlp._reusable(twin, problem, "structured", False) is None
    assert nlp._reusable(twin, problem, "expand", True) is None
    missing = twin.awaited_libraries
    try:
        twin.awaited_libraries = (Path(__file__),)  # "waiting for", and it exists
        assert twin.upgradable() and nlp._reusable(twin, problem, "structured", True) is None
        twin.awaited_libraries = (Path(__file__).with_suffix(".missing"),)
        assert nlp._reusable(twin, problem, "structured", True) is twin
        full = nlp.build(problem, jit=True, twin=twin)
        assert Path(__file__).with_suffix(".missing") in full.awaited_libraries
    finally:
        twin.awaited_libraries = missing


def test_the_quick_compiler_compiles_first_and_gcc_optimises_later(tmp_path, monkeypatch):
    if jit.compiler() is None or shutil.which(jit.QUICK_COMPILER) is None:
        pytest.skip(f"no C compiler or no {jit.QUICK_COMPILER}")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    monkeypatch.delenv("SITSTAND_QUICK_CC", raising=False)
    monkeypatch.setattr(jit, "QUICK_ABOVE_BYTES", 0)
    f = _function()
    x = np.linspace(-1.0, 1.3, 6)
    (first,), awaited = jit.compile_tracked([f], "quick", [0])  # never interpreted
    assert first is not f and len(awaited) == 1
    assert len(list(tmp_path.glob("*.so"))) == 1  # the quick library, at once
    _wait_for("*.so", tmp_path)
    assert awaited[0].exists(), "gcc did not make the optimised library"
    (second,), again = jit.compile_tracked([f], "quick", [0])
    assert again == () and len(list(tmp_path.glob("*.so"))) == 2
    for a, b, c in zip(first(x), second(x), f(x)):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # same numbers, bit for bit
        assert np.array_equal(np.asarray(a), np.asarray(c))  # as CasADi's own evaluation
