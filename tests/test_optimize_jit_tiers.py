"""Tiered C compilation: a large source is compiled fast (-O0) first, optimised later.

The two tiers must give the same numbers bit for bit (same operations, same order), and
the next build must pick the optimised library up once the background compiler is done.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np
import pytest

from sitstand.optimize import jit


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


def test_a_predictor_rebuilds_once_the_optimised_libraries_are_there(tmp_path, monkeypatch):
    """A build with an empty cache that interpreted a function is replaced by the
    compiled one once the background compiler is done: same answers, bit for bit."""
    if jit.compiler() is None:
        pytest.skip("no C compiler")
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
    predictor = prepare(load_preset("unaided"))  # builds the relaxed problem
    relaxed = {p.name for p in tmp_path.glob("*.so")}
    predictor.compiled  # noqa: B018 - the full problem
    added = {p.name for p in tmp_path.glob("*.so")} - relaxed
    assert len(added) == 1 and next(iter(added)).startswith("sitstand_nlp_sample_jacobian")
    assert predictor.relaxed is not None
    assert predictor.relaxed.problem.left_out and predictor.relaxed.model is predictor.model
