"""Constraints on signals at every sample, and on design variables.

One generic form, :class:`SignalConstraint`: a per-sample expression built from the
named signals, with constant lower and upper bounds (NumPy arrays, ±inf for none). The
bounds are numbers handed to IPOPT (``lbg``/``ubg``), not part of the expression graph.
Everything else is a convenience constructor over it:

* :func:`signal_bound`: ``lower ≤ s_i ≤ upper`` with constant bounds, or bounds that
  are functions of the signals (an angle-dependent torque limit ``|τ_knee| ≤ τ_max(q)``
  is ``signal_bound("tau", 1, lower=lambda s: -f(s["q"]), upper=lambda s: f(s["q"]))``);
* :func:`torque_limits`: per joint, constant or callable, several joints at once;
* :func:`nonnegative`: e.g. the feet's vertical ground reaction, a push-only device;
* :func:`window`: e.g. the horizontal centre of mass, a device's stroke;
* :func:`ratio_window`: ``lower ≤ a / b ≤ upper`` for ``b > 0``, written without the
  division (``a − lower·b ≥ 0``, ``upper·b − a ≥ 0``): the centre of pressure within the
  foot (a = ground moment about the ankle, b = vertical ground force);
* :func:`friction_cone`: ``|F_t| ≤ μ F_n`` as two smooth inequalities;
* :func:`at_least`: a margin, e.g. from a loop's singularity.

Joint ranges are not here: they are bounds on the spline's control points (convex hull),
set on the :class:`~sitstand.optimize.problem.Problem`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.optimize.signals import component

Expression = Callable[[Mapping[str, Any]], Any]
Bound = float | Callable[[Mapping[str, Any]], Any] | None


@dataclass(frozen=True)
class SignalConstraint:
    """``lower ≤ expression(signals) ≤ upper`` at every sample.

    Attributes:
        label: names the constraint in reports (``"knee torque <= limit"``).
        expression: signals -> CasADi column (r, 1) (or a scalar).
        lower, upper: (r,) or scalars; ``-inf``/``inf`` where unbounded.
    """

    label: str
    expression: Expression
    lower: Any = -np.inf
    upper: Any = np.inf

    def bounds(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (rows,); raises InputError if they do not fit."""
        return _bounds(self.label, self.lower, self.upper, rows)


def _bounds(label: str, lower: Any, upper: Any, rows: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        lo = np.broadcast_to(np.asarray(lower, dtype=float), (rows,)).copy()
        hi = np.broadcast_to(np.asarray(upper, dtype=float), (rows,)).copy()
    except ValueError:
        raise InputError(f"constraint {label!r}: bounds do not fit {rows} rows") from None
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)):
        raise InputError(f"constraint {label!r}: bounds must not be NaN")
    if np.any(lo > hi):
        raise InputError(f"constraint {label!r}: lower bound above upper bound")
    return lo, hi


@dataclass(frozen=True)
class DesignConstraint:
    """``lower ≤ expression(design) ≤ upper`` on the design variables (once, not per sample).

    Attributes:
        label: names it in reports.
        expression: mapping of design-variable names (and ``"p"``) -> CasADi column.
        lower, upper: as in :class:`SignalConstraint`.
    """

    label: str
    expression: Expression
    lower: Any = -np.inf
    upper: Any = np.inf

    def bounds(self, rows: int) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each (rows,); raises InputError if they do not fit."""
        return _bounds(self.label, self.lower, self.upper, rows)


def signal_bound(
    signal: str,
    index: int | None = None,
    lower: Bound = None,
    upper: Bound = None,
    label: str | None = None,
) -> list[SignalConstraint]:
    """``lower ≤ signal[index] ≤ upper``; each bound a number, a callable, or None.

    A callable bound ``f(signals) -> expression`` becomes ``signal − f ≥ 0`` (or ``≤ 0``).
    """
    name = label or (signal if index is None else f"{signal}[{index}]")
    out: list[SignalConstraint] = []
    constant_lo = lower if not callable(lower) else None
    constant_hi = upper if not callable(upper) else None
    if constant_lo is not None or constant_hi is not None:
        lo = -np.inf if constant_lo is None else constant_lo
        hi = np.inf if constant_hi is None else constant_hi
        text = _range_text(name, lo, hi)
        out.append(SignalConstraint(text, lambda s: component(s, signal, index), lo, hi))
    if callable(lower):
        f_lo = lower
        out.append(
            SignalConstraint(
                f"{name} >= lower limit",
                lambda s: component(s, signal, index) - f_lo(s),
                0.0,
                np.inf,
            )
        )
    if callable(upper):
        f_hi = upper
        out.append(
            SignalConstraint(
                f"{name} <= upper limit",
                lambda s: component(s, signal, index) - f_hi(s),
                -np.inf,
                0.0,
            )
        )
    if not out:
        raise InputError(f"constraint on {name}: give a lower or an upper bound")
    return out


def _range_text(name: str, lo: Any, hi: Any) -> str:
    lo_f, hi_f = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    if lo_f.size == 1 and hi_f.size == 1:
        parts = []
        if np.isfinite(lo_f):
            parts.append(f"{float(lo_f):g} <=")
        parts.append(name)
        if np.isfinite(hi_f):
            parts.append(f"<= {float(hi_f):g}")
        return " ".join(parts)
    return f"{name} within bounds"


def torque_limits(
    lower: Sequence[Bound] | None = None,
    upper: Sequence[Bound] | None = None,
    signal: str = "tau",
    names: Sequence[str] | None = None,
) -> list[SignalConstraint]:
    """Per-joint torque limits, each a constant, a callable of the signals, or None.

    Example (a weak knee whose strength falls with flexion, the other joints free):
    ``torque_limits(upper=[None, lambda s: 120 * ca.cos(s["q"][1] / 2), None])``.
    A two-sided limit needs both ``lower`` and ``upper``; ``None`` leaves that side open.
    """
    lows = list(lower) if lower is not None else []
    highs = list(upper) if upper is not None else []
    k = max(len(lows), len(highs))
    lows += [None] * (k - len(lows))
    highs += [None] * (k - len(highs))
    out: list[SignalConstraint] = []
    for j in range(k):
        if lows[j] is None and highs[j] is None:
            continue
        name = f"{signal}[{j}]" if names is None else f"{names[j]} {signal}"
        lo_j, hi_j = lows[j], highs[j]
        if not callable(lo_j) and not callable(hi_j) and lo_j is not None and hi_j is not None:
            if float(lo_j) > float(hi_j):  # type: ignore[arg-type]
                raise InputError(f"torque_limits: {name}: lower limit above upper limit")
        out += signal_bound(signal, j, lo_j, hi_j, label=name)
    return out


def nonnegative(
    signal: str, index: int | None = None, label: str | None = None
) -> list[SignalConstraint]:
    """``signal[index] ≥ 0`` (a contact that only pushes, a compression-only spring)."""
    return signal_bound(signal, index, lower=0.0, label=label)


def window(
    signal: str, index: int | None, lower: float, upper: float, label: str | None = None
) -> list[SignalConstraint]:
    """``lower ≤ signal[index] ≤ upper`` with constants (a centre-of-mass window, a stroke)."""
    if lower > upper:
        raise InputError(f"window on {label or signal}: lower {lower} above upper {upper}")
    return signal_bound(signal, index, lower=lower, upper=upper, label=label)


def ratio_window(
    numerator: tuple[str, int],
    denominator: tuple[str, int],
    lower: float,
    upper: float,
    label: str | None = None,
) -> list[SignalConstraint]:
    """``lower ≤ a / b ≤ upper`` for ``b ≥ 0``, as ``a − lower b ≥ 0`` and ``upper b − a ≥ 0``.

    The centre of pressure ``x = M / F_y`` within the foot ``[−heel, toe]`` is
    ``ratio_window(("ground_moment", 0), ("grf", 1), -heel, toe)``; where ``b = 0`` both
    rows force ``a = 0`` (no moment without a normal force), which is the physical limit.
    """
    if lower > upper:
        raise InputError(f"ratio window {label}: lower {lower} above upper {upper}")
    (na, ia), (nb, ib) = numerator, denominator
    name = label or f"{lower:g} <= {na}[{ia}]/{nb}[{ib}] <= {upper:g}"

    def rows(s: Mapping[str, Any]) -> Any:
        a, b = component(s, na, ia), component(s, nb, ib)
        return ca.vertcat(a - lower * b, upper * b - a)

    return [SignalConstraint(name, rows, 0.0, np.inf)]


def friction_cone(
    signal: str, tangential: int, normal: int, mu: float, label: str | None = None
) -> list[SignalConstraint]:
    """``|F_t| ≤ μ F_n`` (implies ``F_n ≥ 0``) as ``μ F_n ∓ F_t ≥ 0``."""
    if not (np.isfinite(mu) and mu >= 0):
        raise InputError(f"friction_cone: mu must be a finite number >= 0, got {mu}")
    name = label or f"|{signal}[{tangential}]| <= {mu:g} {signal}[{normal}]"

    def rows(s: Mapping[str, Any]) -> Any:
        ft, fn = component(s, signal, tangential), component(s, signal, normal)
        return ca.vertcat(mu * fn - ft, mu * fn + ft)

    return [SignalConstraint(name, rows, 0.0, np.inf)]


def at_least(
    signal: str, index: int | None, margin: float, label: str | None = None
) -> list[SignalConstraint]:
    """``signal[index] ≥ margin`` (a distance from a singularity, a minimum force)."""
    return signal_bound(signal, index, lower=margin, label=label)


def flatten(constraints: Sequence[Any]) -> tuple[Any, ...]:
    """Accept constraints and lists of constraints mixed; return a flat tuple."""
    out: list[Any] = []
    for c in constraints:
        if isinstance(c, (SignalConstraint, DesignConstraint)):
            out.append(c)
        elif isinstance(c, Sequence) and not isinstance(c, str):
            out.extend(flatten(c))
        else:
            raise InputError(f"constraints: cannot read {c!r}")
    return tuple(out)
