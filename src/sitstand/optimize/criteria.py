"""Effort criteria, selectable by name and combinable with weights.

Each criterion contributes to the objective in up to three ways (hooks):

* ``integrand(s)``: a per-sample scalar integrated over [0, T] by the problem's
  quadrature (dynamic effort, work, torque change);
* ``peak(s)``: per-sample expressions bounded above by one epigraph variable ``u`` that
  the problem adds and minimises (peak torque: ``min u`` s.t. ``|τ_j| ≤ u``);
* ``spline_term(C, T, spline)``: an exact closed-form term on the control points
  (angular jerk: the third derivative is constant on every span).

The study (section 3.2, eq 3.1) minimises dynamic effort ``∫ τ·τ dt``; it reports that the
other measures of ref [17] gave motions less like a person's — they are here so that this
can be seen.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.trajectory.bspline import ClampedCubicBSpline


def _scaled(value: Any, weights: Any, strength: Any, indices: Any, label: str) -> Any:
    """``sqrt(w_j) · value_j / strength_j`` for the chosen components, (k', 1)."""
    k = value.size1()
    idx = list(range(k)) if indices is None else list(indices)
    for i in idx:
        if not (0 <= i < k):
            raise InputError(f"criterion {label}: index {i} out of range for a signal of size {k}")
    w = np.ones(k) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    sigma = np.ones(k) if strength is None else np.asarray(strength, dtype=float).reshape(-1)
    if w.size != k or sigma.size != k:
        raise InputError(f"criterion {label}: weights/strength need {k} entries")
    if np.any(w < 0) or np.any(sigma <= 0):
        raise InputError(f"criterion {label}: weights must be >= 0 and strengths > 0")
    return ca.vertcat(*[np.sqrt(w[i]) * value[i] / sigma[i] for i in idx])


@dataclass(frozen=True)
class Criterion:
    """Base: a named, weighted term of the objective."""

    weight: float = 1.0

    name = "criterion"

    def integrand(self, s: Mapping[str, Any]) -> Any:
        return None

    def peak(self, s: Mapping[str, Any]) -> Any:
        return None

    def spline_term(self, C: Any, T: Any, spline: ClampedCubicBSpline) -> Any:
        return None


@dataclass(frozen=True)
class DynamicEffort(Criterion):
    """``∫ Σ_j w_j (s_j / σ_j)² dt`` of a signal (default ``"tau"``), N²·m²·s (eq 3.1).

    Attributes:
        signal: the signal's name.
        weights: per-component weights (k,), default ones (0 leaves a joint out).
        strength: per-component normalisation σ (k,), e.g. each joint's maximal torque.
        indices: the components taken (default all), e.g. ``(1, 2)`` for knee and hip.
    """

    signal: str = "tau"
    weights: Any = None
    strength: Any = None
    indices: Any = None
    name = "dynamic_effort"

    def integrand(self, s: Mapping[str, Any]) -> Any:
        v = _scaled(s[self.signal], self.weights, self.strength, self.indices, self.name)
        return ca.dot(v, v)


@dataclass(frozen=True)
class TotalWork(Criterion):
    """``∫ Σ_j w_j |τ_j q̇_j| dt``, J, with ``|x| ≈ sqrt(x² + ε²) − ε`` (smooth).

    Attributes:
        torque, rate: signal names of the generalised forces and the matching rates
            (default ``"tau"`` and ``"qd"``; a closed loop passes its actuators' rates).
        smoothing: ε, W.
        weights, indices: as in :class:`DynamicEffort`.
    """

    torque: str = "tau"
    rate: str = "qd"
    smoothing: float = 1.0
    weights: Any = None
    indices: Any = None
    name = "total_work"

    def integrand(self, s: Mapping[str, Any]) -> Any:
        tau, qd = s[self.torque], s[self.rate]
        if tau.size1() != qd.size1():
            raise InputError(
                f"criterion total_work: {self.torque!r} and {self.rate!r} differ in size"
            )
        power = tau * qd
        k = power.size1()
        idx = list(range(k)) if self.indices is None else list(self.indices)
        w = np.ones(k) if self.weights is None else np.asarray(self.weights, float).reshape(-1)
        if w.size != k or np.any(w < 0) or any(not 0 <= i < k for i in idx):
            raise InputError(f"criterion total_work: weights/indices do not fit {k} components")
        eps = float(self.smoothing)
        if eps <= 0:
            raise InputError("criterion total_work: smoothing must be > 0")
        terms = [w[i] * (ca.sqrt(power[i] ** 2 + eps**2) - eps) for i in idx]
        return ca.sum1(ca.vertcat(*terms))


@dataclass(frozen=True)
class TorqueChange(Criterion):
    """``∫ Σ_j w_j (dτ_j/dt / σ_j)² dt``, N²·m²/s, with the exact rate of the signal."""

    signal: str = "tau"
    weights: Any = None
    strength: Any = None
    indices: Any = None
    name = "torque_change"

    def integrand(self, s: Mapping[str, Any]) -> Any:
        rate = s.rate(self.signal)  # type: ignore[attr-defined]
        v = _scaled(rate, self.weights, self.strength, self.indices, self.name)
        return ca.dot(v, v)


@dataclass(frozen=True)
class AngularJerk(Criterion):
    """``∫ Σ_j w_j q⃛_j² dt`` of the trajectory's coordinates, rad²/s⁵, exact.

    The cubic spline's third derivative is constant on each of the m spans of length
    T/m, so the integral is ``Σ_spans (T/m) |q⃛|² = ‖D₃ C W^½‖² / (m T⁵)``.
    """

    weights: Any = None
    name = "angular_jerk"

    def spline_term(self, C: Any, T: Any, spline: ClampedCubicBSpline) -> Any:
        D3 = spline.jerk_per_segment()
        n = C.size2()
        w = np.ones(n) if self.weights is None else np.asarray(self.weights, float).reshape(-1)
        if w.size != n or np.any(w < 0):
            raise InputError(f"criterion angular_jerk: weights need {n} entries >= 0")
        J = ca.mtimes(D3, C) @ ca.diag(np.sqrt(w))
        return ca.sumsqr(J) / (spline.segments * T**5)


@dataclass(frozen=True)
class PeakTorque(Criterion):
    """``max_{t, j} |s_j(t)| / σ_j`` over the samples, by an epigraph variable (N·m)."""

    signal: str = "tau"
    strength: Any = None
    indices: Any = None
    name = "peak_torque"

    def peak(self, s: Mapping[str, Any]) -> Any:
        v = _scaled(s[self.signal], None, self.strength, self.indices, self.name)
        return ca.vertcat(v, -v)


@dataclass(frozen=True)
class PeakDeviceForce(PeakTorque):
    """``max_t |F_device(t)|`` (N): the device's largest push, by an epigraph variable;
    the design goal ``within-capacity``'s measure of assistance. Needs a device."""

    signal: str = "device_force"
    name = "peak_device_force"


CRITERIA: dict[str, type[Criterion]] = {
    "dynamic_effort": DynamicEffort,
    "total_work": TotalWork,
    "torque_change": TorqueChange,
    "angular_jerk": AngularJerk,
    "peak_torque": PeakTorque,
    "peak_device_force": PeakDeviceForce,
}
"""Criteria by name."""


def criterion(name: str, weight: float = 1.0, **options: Any) -> Criterion:
    """A criterion by name, e.g. ``criterion("dynamic_effort", strength=[150, 300, 200])``.

    Raises:
        InputError: an unknown name or option, or a weight that is not ≥ 0.
    """
    if name not in CRITERIA:
        raise InputError(f"criteria: unknown criterion {name!r} (known: {', '.join(CRITERIA)})")
    if not (np.isfinite(weight) and weight >= 0):
        raise InputError(f"criteria.{name}: weight must be a finite number >= 0")
    try:
        return CRITERIA[name](weight=float(weight), **options)
    except TypeError as error:
        raise InputError(f"criteria.{name}: {error}") from None


def criteria_from(spec: Any) -> tuple[Criterion, ...]:
    """Normalise ``"name"``, ``{"name": weight}``, or a sequence of names/criteria."""
    if isinstance(spec, Criterion):
        return (spec,)
    if isinstance(spec, str):
        return (criterion(spec),)
    if isinstance(spec, Mapping):
        return tuple(criterion(k, v) for k, v in spec.items())
    if isinstance(spec, Sequence):
        out: list[Criterion] = []
        for item in spec:
            out.extend(criteria_from(item))
        if not out:
            raise InputError("criteria: at least one criterion is needed")
        return tuple(out)
    raise InputError(f"criteria: cannot read {spec!r}")
