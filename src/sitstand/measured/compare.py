"""Comparing a predicted curve with a measured one over a rise.

Each curve is put on a common 0–100 % time base of its own rise (linear interpolation at
``n_points`` evenly spaced fractions of [t_start, t_end]), then:

* **RMSE** √(mean (p − m)²), in the curve's unit;
* **correlation**: Pearson's r of the normalised samples (NaN, and reported as null,
  when either curve is constant);
* **peak timing**: where each curve has its peak (``"max"``, ``"min"`` or ``"absmax"``),
  in % of the rise, their values, and the lag (predicted − measured, % points).

:func:`validation_record` gathers comparisons into a JSON-ready dict (plain floats,
lists and None) for a ``validation.json``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from sitstand.errors import InputError

PeakKind = Literal["max", "min", "absmax"]


def time_normalise(
    time: np.ndarray,
    values: np.ndarray,
    start_s: float | None = None,
    end_s: float | None = None,
    n_points: int = 101,
    name: str = "curve",
) -> tuple[np.ndarray, np.ndarray]:
    """A curve on 0–100 % of [start_s, end_s] (default: its own first and last time).

    Args:
        time: (N,) s, increasing. values: (N,) or (N, k).

    Returns:
        ``(percent (n_points,), values (n_points,) or (n_points, k))``.
    """
    t = np.asarray(time, dtype=float).reshape(-1)
    y = np.asarray(values, dtype=float)
    if y.shape[0] != t.size:
        raise InputError(f"{name}: {y.shape[0]} values for {t.size} times")
    t0 = t[0] if start_s is None else float(start_s)
    t1 = t[-1] if end_s is None else float(end_s)
    if not t1 > t0:
        raise InputError(f"{name}: rise end {t1} s is not after its start {t0} s")
    tol = 1e-9 * max(1.0, abs(t1))
    if t0 < t[0] - tol or t1 > t[-1] + tol:
        raise InputError(f"{name}: rise {t0:.3f}-{t1:.3f} s is outside the samples "
                         f"{t[0]:.3f}-{t[-1]:.3f} s")
    if not np.all(np.isfinite(y)):
        raise InputError(f"{name}: non-finite values")
    if n_points < 2:
        raise InputError(f"n_points: needs at least 2, got {n_points}")
    percent = np.linspace(0.0, 100.0, n_points)
    at = t0 + (t1 - t0) * percent / 100.0
    if y.ndim == 1:
        return percent, np.interp(at, t, y)
    return percent, np.column_stack([np.interp(at, t, y[:, j]) for j in range(y.shape[1])])


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root-mean-square difference of two equal-length curves."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InputError(f"curves: shapes {a.shape} and {b.shape} differ")
    return float(np.sqrt(np.mean((a - b) ** 2)))


def correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson's r of two equal-length curves (NaN if either is constant)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise InputError(f"curves: shapes {a.shape} and {b.shape} differ")
    da, db = a - a.mean(), b - b.mean()
    denom = math.sqrt(float(np.dot(da, da)) * float(np.dot(db, db)))
    if denom == 0.0:
        return float("nan")
    return float(np.clip(np.dot(da, db) / denom, -1.0, 1.0))


def peak(percent: np.ndarray, values: np.ndarray, kind: PeakKind = "max") -> tuple[float, float]:
    """(percent of the rise, value) at the curve's peak of the given kind."""
    v = np.asarray(values, dtype=float)
    if kind == "max":
        k = int(np.argmax(v))
    elif kind == "min":
        k = int(np.argmin(v))
    elif kind == "absmax":
        k = int(np.argmax(np.abs(v)))
    else:
        raise InputError(f"peak kind: {kind!r} is not 'max', 'min' or 'absmax'")
    return float(percent[k]), float(v[k])


@dataclass(frozen=True)
class CurveComparison:
    """Predicted against measured, both time-normalised to their rise.

    Attributes:
        name, unit: what the curve is (e.g. "theta2", "deg").
        rmse, correlation: see the module docstring (correlation NaN if undefined).
        peak_kind: which peak was timed.
        peak_predicted_pct, peak_measured_pct, peak_lag_pct: timing, % of the rise.
        peak_predicted, peak_measured: the peak values.
        percent, predicted, measured: the normalised curves (n_points,).
    """

    name: str
    unit: str
    rmse: float
    correlation: float
    peak_kind: str
    peak_predicted_pct: float
    peak_measured_pct: float
    peak_lag_pct: float
    peak_predicted: float
    peak_measured: float
    percent: tuple[float, ...]
    predicted: tuple[float, ...]
    measured: tuple[float, ...]

    def as_dict(self, curves: bool = False) -> dict[str, Any]:
        """JSON-ready numbers (NaN -> None); the curves only if asked."""
        d: dict[str, Any] = {
            "name": self.name, "unit": self.unit,
            "rmse": _num(self.rmse), "correlation": _num(self.correlation),
            "peak_kind": self.peak_kind,
            "peak_predicted_pct": _num(self.peak_predicted_pct),
            "peak_measured_pct": _num(self.peak_measured_pct),
            "peak_lag_pct": _num(self.peak_lag_pct),
            "peak_predicted": _num(self.peak_predicted),
            "peak_measured": _num(self.peak_measured),
        }
        if curves:
            d["percent"] = [float(x) for x in self.percent]
            d["predicted"] = [float(x) for x in self.predicted]
            d["measured"] = [float(x) for x in self.measured]
        return d


def _num(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def compare_curves(
    name: str,
    predicted_time: np.ndarray,
    predicted: np.ndarray,
    measured_time: np.ndarray,
    measured: np.ndarray,
    *,
    predicted_window: tuple[float, float] | None = None,
    measured_window: tuple[float, float] | None = None,
    unit: str = "",
    peak_kind: PeakKind = "absmax",
    n_points: int = 101,
) -> CurveComparison:
    """Compare one predicted and one measured curve over their own rises.

    Args:
        predicted_time, predicted: (Np,) s and values. measured_time, measured: (Nm,).
        predicted_window, measured_window: (start_s, end_s) of each rise (default: the
            whole of each curve).
    """
    pw = predicted_window or (None, None)
    mw = measured_window or (None, None)
    pct, p = time_normalise(predicted_time, predicted, pw[0], pw[1], n_points, f"{name} predicted")
    _, m = time_normalise(measured_time, measured, mw[0], mw[1], n_points, f"{name} measured")
    pp, pv = peak(pct, p, peak_kind)
    mp, mv = peak(pct, m, peak_kind)
    return CurveComparison(
        name=name, unit=unit, rmse=rmse(p, m), correlation=correlation(p, m),
        peak_kind=peak_kind, peak_predicted_pct=pp, peak_measured_pct=mp,
        peak_lag_pct=pp - mp, peak_predicted=pv, peak_measured=mv,
        percent=tuple(pct.tolist()), predicted=tuple(p.tolist()), measured=tuple(m.tolist()),
    )


def validation_record(
    comparisons: Iterable[CurveComparison],
    *,
    curves: bool = False,
    meta: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """A ``validation.json``-ready dict: ``{"meta": ..., "curves": {name: numbers}}``."""
    out: dict[str, Any] = {"meta": dict(meta or {}), "curves": {}}
    for c in comparisons:
        if c.name in out["curves"]:
            raise InputError(f"comparisons: the name {c.name!r} appears twice")
        out["curves"][c.name] = c.as_dict(curves=curves)
    return out
