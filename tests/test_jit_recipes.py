"""Recipes: a later build loads a mapped function's library without generating its C.

A :class:`~sitstand.optimize.jit.MappedFunction`'s recipe (the map's arguments and the
per-sample function's serialisation) names the source the first build generated; the
library that source names is loaded as it is. Tested here: nothing is generated the
second time, the numbers are CasADi's own bit for bit, another function gets another
library, and a recipe that names a library of another signature is found out and
rewritten.
"""

from __future__ import annotations

import warnings

import casadi as ca
import numpy as np
import pytest

from sitstand.optimize import jit


def _per_sample(scale: float = 1.0) -> ca.Function:
    x = ca.SX.sym("x", 3)
    p = ca.SX.sym("p", 2)
    y = ca.sin(x) * p[0] + scale * x**2 * p[1]
    return ca.Function("kernel", [x, p], [y, ca.sum1(y)], ["x", "p"], ["y", "s"])


def _mapped(scale: float = 1.0, count: int = 5) -> jit.MappedFunction:
    return jit.map_function(_per_sample(scale), f"kernel_x{count}", count, [1], [1])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    if jit.compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("SITSTAND_CACHE", str(tmp_path))
    monkeypatch.setenv("SITSTAND_QUICK_CC", "")  # gcc alone: no background tier here
    monkeypatch.delenv("SITSTAND_CFLAGS", raising=False)
    generated: list[str] = []
    source = jit._source

    def counted(f, tmp):
        generated.append(f.name())
        return source(f, tmp)

    monkeypatch.setattr(jit, "_source", counted)
    return tmp_path, generated


def _values(f: ca.Function, count: int = 5) -> list[np.ndarray]:
    X = np.linspace(-1.0, 2.0, 3 * count).reshape(3, count)
    return [np.asarray(v) for v in f(X, np.array([0.7, -1.3]))]


def test_a_second_build_loads_the_library_without_generating_c(cache) -> None:
    directory, generated = cache
    (first,), _ = jit.compile_tracked([_mapped()], "recipes")
    assert generated == ["kernel_x5"] and len(list(directory.glob("*.recipe"))) == 1
    again = _mapped()  # built anew, as by a new build in another process
    (second,), _ = jit.compile_tracked([again], "recipes")
    assert generated == ["kernel_x5"]  # nothing generated the second time
    assert second.name() == "kernel_x5"
    for a, b, c in zip(_values(first), _values(second), _values(again.function)):
        assert np.array_equal(a, b) and np.array_equal(a, c)  # CasADi's own, bit for bit


def test_another_function_or_map_gets_its_own_library(cache) -> None:
    directory, generated = cache
    jit.compile_tracked([_mapped()], "recipes")
    (other,), _ = jit.compile_tracked([_mapped(scale=2.0)], "recipes")
    (longer,), _ = jit.compile_tracked([_mapped(count=7)], "recipes")
    assert generated == ["kernel_x5", "kernel_x5", "kernel_x7"]
    assert len(list(directory.glob("*.so"))) == 3 and len(list(directory.glob("*.recipe"))) == 3
    for a, b in zip(_values(other), _values(_mapped(scale=2.0).function)):
        assert np.array_equal(a, b)
    for a, b in zip(_values(longer, 7), _values(_mapped(count=7).function, 7)):
        assert np.array_equal(a, b)


def test_a_recipe_naming_a_library_of_another_signature_is_rewritten(cache) -> None:
    directory, generated = cache
    jit.compile_tracked([_mapped(count=7)], "recipes")
    jit.compile_tracked([_mapped()], "recipes")
    recipes = {p.read_text(): p for p in directory.glob("*.recipe")}
    assert len(recipes) == 2
    seven = next(text for text, p in recipes.items() if p.name.startswith("recipes_kernel_x7"))
    five = next(p for p in recipes.values() if p.name.startswith("recipes_kernel_x5"))
    # A stand-in for a stale recipe: x5's names the x7 source, and the x7 library is
    # where that source's x5 library would be.
    five.write_text(seven)
    final = jit._final_flags(int(seven.split()[1]), None, None, True, jit.flags(),
                             (*jit.OPTIMISED_FLAGS, *jit.REQUIRED))
    wrong = jit._library(directory, "recipes", "kernel_x5", seven.split()[0], final)
    right = jit._library(directory, "recipes", "kernel_x7", seven.split()[0], final)
    wrong.write_bytes(right.read_bytes())
    generated.clear()
    with pytest.raises(RuntimeError):  # the x7 library's own name inside is kernel_x7
        jit._compile([_mapped()], "recipes", jit.compiler() or "cc", [None])
    assert not five.exists()  # the stale recipe is deleted
    five.write_text(seven)  # planted again: compile_tracked recovers on its own
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback to CasADi's virtual machine
        (fixed,), _ = jit.compile_tracked([_mapped()], "recipes")
    assert generated == ["kernel_x5"]  # found out: generated and rewritten
    assert five.read_text() != seven
    for a, b in zip(_values(fixed), _values(_mapped().function)):
        assert np.array_equal(a, b)


def test_a_second_build_of_a_scenario_generates_no_c(cache, monkeypatch) -> None:
    """The NLP's mapped functions all carry recipes: a second build of the same scenario
    loads every library without code generation, to the same numbers."""
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    _, generated = cache
    monkeypatch.setenv("SITSTAND_CFLAGS", "-O0")  # one tier: the libraries exist at once
    first = prepare(load_preset("unaided"))
    assert len(generated) >= 7  # value, Jacobian, gradient, Hessian, three probes
    generated.clear()
    second = prepare(load_preset("unaided"))
    assert generated == []
    a, b = first.predict(starts=1, processes=1), second.predict(starts=1, processes=1)
    assert a.best.objective == b.best.objective and np.array_equal(a.best.x, b.best.x)


def test_a_maps_signature_is_the_signature_of_the_map_itself() -> None:
    """The recipe's check compares a library with the signature the map would have,
    without making the map: that signature is the map's, for every map the NLP
    compiles."""
    from sitstand.optimize import nlp
    from sitstand.optimize.structured import assembly, mapped
    from sitstand.scenarios.predict import prepare
    from sitstand.scenarios.scenario import load_preset

    def same(m: jit.MappedFunction) -> bool:
        inputs, outputs = m.signature()
        return jit._has_signature(m.function, inputs, outputs)

    assert same(_mapped()) and same(jit.map_function(_per_sample(), "k", 4, [], []))
    assert same(jit.map_function(_per_sample(), "k", 4, [0, 1], [0, 1]))
    assert not jit._has_signature(_mapped(count=5).function, *_mapped(count=7).signature())
    compiled = prepare(load_preset("aided-spring")).relaxed.compiled  # type: ignore[union-attr]
    assert compiled.kernels is not None
    xl = compiled.x_layout
    asm = assembly(compiled.kernels.local, compiled.spline, xl.free_T, xl.n_z + xl.n_epigraph)
    for m in [*mapped(compiled.kernels.local, asm), nlp._mapped_probe(compiled.probe, 1991)]:
        assert same(m), m.name
