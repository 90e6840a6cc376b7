"""sitstand: sit-to-stand prediction by optimal control on a multibody model.

The library in three lines (:mod:`sitstand.api`)::

    import sitstand as ss
    rise = ss.predict("unaided", mass=82, height=1.80)
    rise.write("out/unaided")

``predict``, ``compare``, ``design``, ``load_scenario``, ``Subject`` and the results'
classes are imported on first use (module ``__getattr__``), so ``import sitstand`` loads
neither CasADi nor matplotlib.
"""

from typing import Any

__version__ = "0.2.0.dev0"
"""The package's version (``pyproject.toml`` reads it from here). A literal, not
``importlib.metadata.version``: importing that module took 50-70 ms of every process's
start (each command, each designer and sweep worker), and nothing else here needs it."""

_LAZY = {
    "predict": "sitstand.api",
    "compare": "sitstand.api",
    "design": "sitstand.api",
    "Rise": "sitstand.api",
    "Comparison": "sitstand.api",
    "Design": "sitstand.api",
    "load_scenario": "sitstand.scenarios.scenario",
    "Scenario": "sitstand.scenarios.scenario",
    "Subject": "sitstand.body.human",
    "InputError": "sitstand.errors",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    """``sitstand.predict`` and the other names of :data:`_LAZY`, imported on first use."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'sitstand' has no attribute {name!r}")
    from importlib import import_module

    value = getattr(import_module(module), name)
    globals()[name] = value  # the next access is a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
