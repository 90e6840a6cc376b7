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


def test_a_very_large_source_runs_in_the_virtual_machine_until_optimised(
        tmp_path, monkeypatch) -> None:
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    monkeypatch.setattr(jit, "TIERED_BYTES", 0)
    monkeypatch.setattr(jit, "INTERPRETED_BYTES", 0)  # every source counts as very large
    f = _function()
    x = np.linspace(-1.0, 1.3, 6)

    (first,) = jit.compile_functions([f], "tiers")
    assert first is f  # CasADi's own evaluation, nothing compiled at -O0
    libraries = _wait_for("*.so", tmp_path)
    assert len(libraries) == 1, "the optimised library was not compiled in the background"
    (second,) = jit.compile_functions([f], "tiers")
    assert second is not f and second.name() == f.name()
    for a, b in zip(first(x), second(x)):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # same numbers, bit for bit
