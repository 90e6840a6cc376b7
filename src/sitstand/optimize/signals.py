"""The per-sample model the optimiser sees: (q, q̇, q̈, parameters) → named signals.

The engine knows nothing of humans or devices. A problem hands it a CasADi function
whose inputs are named (by ``Function.name_in``):

* ``"q"``, ``"qd"``, ``"qdd"`` (required): the trajectory's coordinates at one sample,
  each (n, 1);
* ``"p"`` (optional): numbers that are the same at every sample and are *not* optimised
  (a subject's masses and lengths, a device's geometry) — NLP parameters, so a new
  subject re-solves without rebuilding;
* ``"z"`` (optional): numbers that are the same at every sample and *are* optimised (a
  spring stiffness, a ground point: co-design), one per
  :class:`~sitstand.optimize.problem.DesignVariable`;
* ``"t"`` (optional): the sample's time, s.

and whose outputs are named column vectors (``"tau"`` (k, 1), ``"grf"`` (2, 1), …).
Criteria and constraints refer to signals by these names. Besides the outputs, every
sample offers ``"q"``, ``"qd"``, ``"qdd"``, ``"qddd"`` (the spline's third derivative,
constant per segment), ``"t"`` and ``"z"``, and each design variable by its name.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import casadi as ca

from sitstand.errors import InputError

KNOWN_INPUTS = ("q", "qd", "qdd", "p", "z", "t")
RESERVED = ("q", "qd", "qdd", "qddd", "t", "z")


def check_signals_function(function: ca.Function, n: int, n_design: int) -> dict[str, int]:
    """Validate the signals function's interface; return its input sizes by name.

    Raises:
        InputError: naming the input or output that does not fit.
    """
    sizes: dict[str, int] = {}
    for i in range(function.n_in()):
        name = function.name_in(i)
        if name not in KNOWN_INPUTS:
            raise InputError(
                f"signals: unknown input {name!r} (inputs are named from {KNOWN_INPUTS})"
            )
        if function.size2_in(i) != 1:
            raise InputError(f"signals: input {name!r} must be a column vector")
        sizes[name] = function.size1_in(i)
    for key in ("q", "qd", "qdd"):
        if key not in sizes:
            raise InputError(f"signals: input {key!r} is missing")
        if sizes[key] != n:
            raise InputError(f"signals: input {key!r} has size {sizes[key]}, expected {n}")
    if sizes.get("t", 1) != 1:
        raise InputError("signals: input 't' must be a scalar")
    if n_design and sizes.get("z") != n_design:
        raise InputError(
            f"signals: input 'z' has size {sizes.get('z', 0)}, but {n_design} design "
            "variables are declared"
        )
    if not n_design and sizes.get("z", 0):
        raise InputError("signals: input 'z' exists but no design variables are declared")
    for i in range(function.n_out()):
        name = function.name_out(i)
        if name in RESERVED:
            raise InputError(f"signals: output name {name!r} is reserved")
        if function.size2_out(i) != 1:
            raise InputError(f"signals: output {name!r} must be a column vector")
    return sizes


class SampleSignals(Mapping[str, Any]):
    """All signals at one (symbolic) sample, by name; each a CasADi column (k, 1).

    ``rate(name)`` is the signal's exact time derivative along the trajectory, by
    forward-mode differentiation: ``∂s/∂q q̇ + ∂s/∂q̇ q̈ + ∂s/∂q̈ q⃛ + ∂s/∂t``.
    """

    def __init__(self, values: dict[str, Any], design_names: tuple[str, ...]) -> None:
        self._values = dict(values)
        z = values["z"]
        for i, name in enumerate(design_names):
            self._values.setdefault(name, z[i])

    def __getitem__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            known = ", ".join(sorted(self._values))
            raise InputError(f"signal {key!r}: unknown (known signals: {known})") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def rate(self, key: str) -> Any:
        """d/dt of a signal, (k, 1)."""
        v = self._values
        state = ca.vertcat(v["q"], v["qd"], v["qdd"], v["t"])
        direction = ca.vertcat(v["qd"], v["qdd"], v["qddd"], 1)
        return ca.jtimes(self[key], state, direction)


def component(signals: Mapping[str, Any], name: str, index: int | None) -> Any:
    """One entry (or the whole column when ``index`` is None) of a signal.

    Raises:
        InputError: the index is out of range.
    """
    value = signals[name]
    if index is None:
        return value
    size = value.size1()
    if not (-size <= index < size):
        raise InputError(f"signal {name!r}: index {index} out of range (size {size})")
    return value[index]
