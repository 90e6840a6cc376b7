"""Singularities of closed chains (thesis section 2.1.3): measures, monitor, refusal.

For a split of q into a set ``s`` of given joints and the rest ``r``, the closure
η(q) = 0 determines ``r`` from ``s`` locally iff ``J_ηr = ∂η/∂r`` (m × m) is regular:

* **Type II** (forward kinematics; "gain of degrees of freedom"): ``s`` = the actuated
  joints, ``r`` = the passive ones. At ``det J_ηφ = 0`` the actuators no longer fix the
  passive joints and cannot resist some load: every closed-loop inverse-dynamics method
  (A of eq 2.32, M_θ of eq 2.30) breaks down.
* **Type I** (inverse kinematics; "loss of degrees of freedom"): ``s`` = the output
  (independent) joints the motion is prescribed in, ``r`` = the rest. At
  ``det J_ηr = 0`` branches of the inverse solution meet and the output cannot move in
  some direction.

Measures: the determinant (closed form, units of the columns' product) and the smallest
singular value ``σ_min``; the refusal test uses ``σ_min / σ_max`` (dimension-free for
all-revolute columns; the device's prismatic column is a unit vector while revolute
columns are lever arms in m, so the ratio is in "per metre" for mixed columns — stated
in every message).

**The human + device six-bar**, closed forms (checked against the numeric measures in
``tests/test_loop_singularity.py``; see ``docs/loops.md``):

* body-fixed DH coordinates, active (θ2, θ3, d5), passive (θ1, θ4): the columns of
  ``J_ηφ`` are the tip's velocity per unit ankle rate, ``ẑ × (T − A)``, and per unit
  shoulder rate, ``ẑ × (T − S)``, so ``det J_ηφ = (T − A) × (T − S)``: singular when the
  **ankle A, the shoulder S and the device tip T are collinear**. With T = G on the floor
  through the ankle this is ``det = −x_G · y_S``: the shoulder at floor height, or the
  device standing on the ankle — never reached while standing up.
* space-fixed (absolute) angles q1 = shank, q4 = device direction, active (q2, q3, q5)
  (thigh and trunk *absolute* angles held by the actuators): holding the thigh's and the
  trunk's orientation, the ankle rate translates everything above the knee, so the
  column is ``ẑ × (K − A)`` and ``det = l1 · d5 · sin(q4 − q1)``, i.e. the study's
  ``k · sin(q1 − q4) = 0`` (eq 4.4) with ``k = −l1 d5``: singular when **the shank and
  the device are parallel**. The two conditions differ because "active" means different
  things in the two coordinate sets (relative joint angles held vs absolute link angles
  held).
* Type I for the output (θ1, θ2, θ3): ``J_η(θ4, d5) = [ẑ × (T − S), (T − S)/d5]``,
  ``det = −d5``: only a zero-length device.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.mechanism.loop import (
    ClosedChain,
    closed_parameter_vector,
    closure_jacobian_function,
    format_pose,
)

DEFAULT_TOLERANCE = 1e-8
"""Refuse when σ_min / σ_max of the relevant Jacobian falls below this."""


class SingularityError(InputError):
    """The motion passes through (or too near) a singular pose; the message names the
    singularity, the pose and the measure."""


@dataclass(frozen=True)
class SingularityMeasure:
    """One Jacobian's distance from singularity at one pose.

    Attributes:
        kind: ``"Type I"`` or ``"Type II"``.
        given: the joints held (actuated for Type II, output for Type I).
        solved: the joints the closure determines from them.
        det: det J_η,solved (nan if not square, i.e. redundant actuation).
        sigma_min: smallest singular value.
        ratio: σ_min / σ_max (0 at the singularity).
    """

    kind: str
    given: tuple[str, ...]
    solved: tuple[str, ...]
    det: float
    sigma_min: float
    ratio: float

    def describe(self) -> str:
        return (
            f"{self.kind} singularity measure of J_eta({', '.join(self.solved)}): "
            f"det = {self.det:.3g}, smallest singular value = {self.sigma_min:.3g}, "
            f"sigma_min/sigma_max = {self.ratio:.3g}"
        )


def jacobian_measures(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """det, σ_min, σ_min/σ_max of a stack of matrices J (N, m, k).

    det is nan unless m = k.
    """
    J = np.asarray(J, dtype=float)
    if J.shape[-2:] == (2, 2):
        # Closed form (a batched SVD costs ~1 µs per matrix, more than the dynamics):
        # σ_max² + σ_min² = ‖J‖_F², σ_max σ_min = |det J|.
        det = J[..., 0, 0] * J[..., 1, 1] - J[..., 0, 1] * J[..., 1, 0]
        fro2 = np.sum(J * J, axis=(-2, -1))
        smax = np.sqrt(0.5 * (fro2 + np.sqrt(np.maximum(fro2**2 - 4 * det**2, 0.0))))
        with np.errstate(divide="ignore", invalid="ignore"):
            smin = np.where(smax > 0, np.abs(det) / smax, 0.0)
            ratio = np.where(smax > 0, smin / smax, 0.0)
        return det, smin, ratio
    s = np.linalg.svd(J, compute_uv=False)
    smin = s[..., -1] if s.shape[-1] else np.ones(J.shape[0])
    smax = s[..., 0] if s.shape[-1] else np.ones(J.shape[0])
    det = np.linalg.det(J) if J.shape[-1] == J.shape[-2] else np.full(J.shape[0], np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(smax > 0, smin / smax, 0.0)
    return det, smin, ratio


@dataclass
class SingularityMonitor:
    """Measures along a trajectory; build once, call on Q (N, n).

    Args:
        closed: the mechanism.
        kind: ``"II"`` (held = active) or ``"I"`` (held = ``output``).
        output: the output joints for Type I (default: the closed form's independent
            set, else ``closed.independent_set``).
    """

    closed: ClosedChain
    kind: str = "II"
    output: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("I", "II"):
            raise ValueError("kind must be 'I' or 'II'")
        closed = self.closed
        if self.kind == "II":
            self.given = tuple(closed.active)
        else:
            if self.output is None:
                from sitstand.mechanism.loop_solve import closed_form_independent

                self.output = (
                    closed_form_independent(closed) if closed.closed_form
                    else closed.independent_set
                )
            self.given = tuple(self.output)
        self.solved = closed.complement(self.given)
        self._cols = closed.indices(self.solved)
        self._jac = closure_jacobian_function(closed)
        self._p = closed_parameter_vector(closed)

    def jacobians(self, Q: Any) -> np.ndarray:
        """J_η,solved for each sample, (N, m, len(solved))."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        f = self._jac.map(Q.shape[0])
        J = np.asarray(f(Q.T, ca.repmat(ca.DM(self._p), 1, Q.shape[0])))
        m = self.closed.m
        # map() puts sample i's (m, n) block at columns i*n .. i*n + n - 1
        J = J.reshape(m, self.closed.n, Q.shape[0], order="F").transpose(2, 0, 1)
        return J[:, :, self._cols]

    def measures(self, Q: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """det (N,), σ_min (N,), σ_min/σ_max (N,)."""
        return jacobian_measures(self.jacobians(Q))

    def at(self, q: Any) -> SingularityMeasure:
        det, smin, ratio = self.measures(np.asarray(q, dtype=float).reshape(1, -1))
        return SingularityMeasure(f"Type {self.kind}", self.given, self.solved,
                                  float(det[0]), float(smin[0]), float(ratio[0]))

    def worst(self, Q: Any) -> tuple[int, SingularityMeasure]:
        """The sample nearest to singularity (smallest ratio) and its measure."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        det, smin, ratio = self.measures(Q)
        i = int(np.argmin(ratio))
        return i, SingularityMeasure(f"Type {self.kind}", self.given, self.solved,
                                     float(det[i]), float(smin[i]), float(ratio[i]))

    def check(self, Q: Any, tol: float = DEFAULT_TOLERANCE, labels: Sequence[str] | None = None
              ) -> None:
        """Raise :class:`SingularityError` if any sample's ratio is below ``tol``."""
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        i, worst = self.worst(Q)
        if worst.ratio < tol:
            where = labels[i] if labels is not None else f"sample {i}"
            raise SingularityError(
                f"{self.closed.name}: {where} ({format_pose(self.closed, Q[i])}) is at a "
                f"{worst.kind} singularity: {worst.describe()} (tolerance {tol:.1g}); the "
                f"{'actuated' if self.kind == 'II' else 'output'} joints "
                f"({', '.join(self.given)}) do not determine {', '.join(self.solved)} there"
            )


def type2_measure(closed: ClosedChain, q: Any) -> SingularityMeasure:
    """Type II measure at one pose (held: the actuated joints)."""
    return SingularityMonitor(closed, "II").at(q)


def type1_measure(closed: ClosedChain, q: Any, output: Sequence[str] | None = None
                  ) -> SingularityMeasure:
    """Type I measure at one pose (held: the output joints)."""
    return SingularityMonitor(closed, "I", None if output is None else tuple(output)).at(q)


# --- closed forms for the human + device loop ----------------------------------------


def human_device_type2_det(shoulder_xy: Any, tip_xy: Any, ankle_xy: Any = (0.0, 0.0)) -> float:
    """det J_ηφ (active θ2, θ3, d5; passive θ1, θ4) = (T − A) × (T − S), m²."""
    A, S, T = (np.asarray(v, dtype=float) for v in (ankle_xy, shoulder_xy, tip_xy))
    a, s = T - A, T - S
    return float(a[0] * s[1] - a[1] * s[0])


