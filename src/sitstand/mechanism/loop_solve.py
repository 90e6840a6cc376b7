"""Solving a loop for its dependent coordinates (zeroth, first and second order).

Two ways, one interface (:class:`LoopSolver`):

* **Closed forms**, written on CasADi symbols (so that an optimiser can differentiate
  through them):

  - ``"four-bar"``: three revolute joints in the plane, the third link's point pinned to
    the ground; given the crank angle the coupler joint lies on the intersection of two
    circles (centre: crank tip, radius a₃; centre: ground point, radius |point|);
    ``branch`` = ±1 picks the assembly mode. Closes only if the crank tip's distance
    to the ground point lies in ``[|a₃ − r|, a₃ + r]``.
  - ``"shoulder-device"``: the human + device six-bar (thesis Table 4.1). The human pose
    (θ1, θ2, θ3) fixes the shoulder S; the device runs from S along frame 4's y axis
    (α₄ = −π/2) to its tip pinned at the ground point G, so ``d5 = |G − S|`` and θ4 turns
    frame 4 until its y axis points at G. ``branch`` = −1 is the mirror solution with a
    negative length (not physical; kept for completeness).

* **Newton iteration** on η(θ, φ) = 0 for any loop, from a guess (which selects the
  branch), with backtracking, and along a path by continuation: each sample starts from
  the previous one plus the first-order predictor ``J_φθ Δθ``; a step that fails is cut
  in halves.

With a closed form, :meth:`LoopSolver.trajectory` evaluates the closed form and its exact
derivatives over all N samples at once in NumPy
(:mod:`sitstand.mechanism.numpy_function`); the Newton path goes sample by sample.

After every solve the residual is checked (below 1e-12 m for the closed forms in normal
poses) and the joint ``limits`` (e.g. the device's stroke) are enforced: a loop that
cannot close raises :class:`~sitstand.errors.InputError` naming the pose and the
reachable range.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.mechanism.loop import (
    ClosedChain,
    closed_parameter_vector,
    closure,
    format_pose,
    loop_rates,
    symbolic_closed_copy,
)
from sitstand.mechanism.numpy_function import NumpyFunction

CLOSED_FORMS = ("four-bar", "shoulder-device")


def wrap(angle: Any) -> Any:
    """Angle wrapped to (−π, π] (CasADi or NumPy)."""
    if isinstance(angle, (ca.SX, ca.MX)):
        x: Any = angle
        return ca.atan2(ca.sin(x), ca.cos(x))
    return np.arctan2(np.sin(angle), np.cos(angle))


@dataclass(frozen=True)
class ClosedForm:
    """A closed-form solution as CasADi expressions.

    Attributes:
        independent: the joints it takes as given, in this order.
        q: (n, 1) the full joint vector.
        reach: (1, 1) the quantity that decides whether the loop closes (m).
        reach_low, reach_high: its admissible range (expressions; m).
        reach_label: what ``reach`` is, for messages.
    """

    independent: tuple[str, ...]
    q: Any
    reach: Any
    reach_low: Any
    reach_high: Any
    reach_label: str


def _require(cond: bool, closed: ClosedChain, what: str) -> None:
    if not cond:
        raise InputError(f"{closed.name}: loops.closed_form: {what}")


def fourbar_closed_form(closed: ClosedChain, theta: Any) -> ClosedForm:
    """Four-bar: coupler and rocker angles from the crank angle ``theta`` (1, 1)."""
    chain = closed.chain
    _require(chain.n == 3 and all(j.is_revolute for j in chain.joints), closed,
             "'four-bar' needs three revolute joints")
    _require(len(closed.loops) == 1 and closed.loops[0].other is None, closed,
             "'four-bar' needs one loop pinned to the ground")
    loop = closed.loops[0]
    _require(loop.link == chain.joints[2].name, closed, "'four-bar' loop must be on the third link")
    for j in chain.joints:
        _require(_is_zero(j.alpha) and _is_zero(j.d), closed,
                 "'four-bar' must be planar (alpha = d = 0)")
    j1, j2, j3 = chain.joints
    sigma = closed.branch
    # Crank tip A (origin of frame 2) and the crank's absolute angle.
    frames = forward_kinematics(chain, ca.vertcat(theta, 0, 0))
    A = frames[1].p[:2]
    phi1 = theta + j1.theta
    G = ca.vertcat(loop.ground[0], loop.ground[1])
    l2 = j3.a
    px, py = loop.point[0], loop.point[1]
    r = ca.sqrt(px**2 + py**2)
    beta = ca.atan2(py, px)
    AG = G - A
    dist = ca.sqrt(ca.dot(AG, AG))
    u = AG / dist
    along = (l2**2 - r**2 + dist**2) / (2 * dist)
    h = ca.sqrt(ca.fmax(l2**2 - along**2, 0))
    C = A + along * u + sigma * h * ca.vertcat(-u[1], u[0])
    phi2 = ca.atan2(C[1] - A[1], C[0] - A[0])
    phi3 = ca.atan2(G[1] - C[1], G[0] - C[0]) - beta
    q2 = wrap(phi2 - phi1 - j2.theta)
    q3 = wrap(phi3 - phi2 - j3.theta)
    return ClosedForm(
        independent=(j1.name,),
        q=ca.vertcat(theta, q2, q3),
        reach=dist,
        reach_low=ca.fabs(l2 - r),
        reach_high=l2 + r,
        reach_label=f"distance from the {j2.name} joint to the ground point",
    )


def shoulder_device_closed_form(closed: ClosedChain, theta: Any) -> ClosedForm:
    """Human + device: shoulder angle and device length from the human pose ``theta``.

    ``theta`` holds the joints before the shoulder (the human's ankle, knee, hip).
    """
    chain = closed.chain
    n = chain.n
    _require(n >= 3, closed, "'shoulder-device' needs at least a shoulder and a device joint")
    shoulder, device = chain.joints[-2], chain.joints[-1]
    _require(shoulder.is_revolute and not device.is_revolute, closed,
             "'shoulder-device' needs a revolute shoulder then a prismatic device as last joints")
    _require(len(closed.loops) == 1 and closed.loops[0].other is None, closed,
             "'shoulder-device' needs one loop pinned to the ground")
    loop = closed.loops[0]
    _require(loop.link == device.name, closed, "'shoulder-device' loop must be on the device link")
    _require(_is_zero(shoulder.alpha) and _is_zero(device.a) and _is_zero(loop.point[0])
             and _is_zero(loop.point[1]), closed,
             "'shoulder-device' needs alpha_shoulder = 0, a_device = 0 and the point on "
             "the device axis")
    alpha = float(device.alpha) if not isinstance(device.alpha, (ca.SX, ca.MX)) else None
    # The device axis z5 in frame 4 is (0, -sin alpha, cos alpha): with alpha = -pi/2 it is
    # frame 4's y axis, i.e. pi/2 ahead of frame 4's x axis.
    axis_offset = ca.atan2(-ca.sin(device.alpha), ca.cos(device.alpha)) if alpha is None else (
        math.atan2(-math.sin(alpha), math.cos(alpha))
    )
    sigma = closed.branch
    q_open = ca.vertcat(theta, 0, 0)
    frames = forward_kinematics(chain, q_open)
    S = frames[n - 2].p[:2]  # shoulder: origin of frame 4, independent of theta4 and d5
    R3 = frames[n - 3].R
    phi3 = ca.atan2(R3[1, 0], R3[0, 0])
    G = ca.vertcat(loop.ground[0], loop.ground[1])
    v = G - S
    length = ca.sqrt(ca.dot(v, v))
    psi = ca.atan2(sigma * v[1], sigma * v[0])
    q4 = wrap(psi - phi3 - shoulder.theta - axis_offset)
    q5 = sigma * length - device.d - loop.point[2]
    return ClosedForm(
        independent=tuple(j.name for j in chain.joints[:-2]),
        q=ca.vertcat(theta, q4, q5),
        reach=length,
        reach_low=0.0,
        reach_high=ca.inf,
        reach_label="distance from the shoulder to the ground point",
    )


def closed_form_expression(closed: ClosedChain, theta: Any) -> ClosedForm:
    """The closed form named by ``closed.closed_form`` (symbolic ``closed`` allowed)."""
    if closed.closed_form == "four-bar":
        return fourbar_closed_form(closed, theta)
    if closed.closed_form == "shoulder-device":
        return shoulder_device_closed_form(closed, theta)
    raise InputError(
        f"{closed.name}: loops.closed_form: {closed.closed_form!r} is not known "
        f"(use one of {', '.join(CLOSED_FORMS)})"
    )


def _is_zero(x: Any) -> bool:
    # Structure is checked on the numeric chain (LoopSolver builds the closed form once on
    # numbers first); on a symbolic copy every entry is a parameter symbol and passes.
    if isinstance(x, (ca.SX, ca.MX)):
        return bool(x.is_zero()) or bool(x.is_symbolic())
    return float(x) == 0.0


def closed_form_independent(closed: ClosedChain) -> tuple[str, ...]:
    """The independent joints of the chain's closed form."""
    names = closed.chain.joint_names
    if closed.closed_form == "four-bar":
        return names[:1]
    if closed.closed_form == "shoulder-device":
        return names[:-2]
    raise InputError(f"{closed.name}: loops.closed_form: {closed.closed_form!r} is not known")


def loop_kinematics_function(closed: ClosedChain) -> ca.Function:
    """Compiled closed-form loop kinematics for an optimiser.

    ``(theta (k,), theta_d (k,), theta_dd (k,), p) -> (q (n,), qd (n,), qdd (n,),
    det_type1)``, with k the closed form's independent joints; ``det_type1`` is
    det ∂η/∂(dependent), zero where the closed form's branches meet.
    """
    independent = closed_form_independent(closed)
    closed_sym, p = symbolic_closed_copy(closed)
    k = len(independent)
    th, thd, thdd = (ca.SX.sym(s, k) for s in ("theta", "theta_d", "theta_dd"))
    q = ca.SX.sym("q", closed.n)
    rates = loop_rates(closed_sym, q, thd, thdd, independent)
    rates_f = ca.Function("rates", [q, thd, thdd, p], [rates.qd, rates.qdd, rates.det])
    form = closed_form_expression(closed_sym, th)
    qd, qdd, det = rates_f(form.q, thd, thdd, p)
    return ca.Function(
        "loop_kinematics", [th, thd, thdd, p], [form.q, qd, qdd, det],
        ["theta", "theta_d", "theta_dd", "p"], ["q", "qd", "qdd", "det_type1"],
    )


@dataclass
class LoopSolver:
    """Numbers for a closed chain's loop: positions, rates, accelerations.

    Args:
        closed: the mechanism.
        independent: the joints taken as given; default: the closed form's set if the
            chain has one, else the active set.
        method: ``"auto"`` (closed form if available for this independent set),
            ``"closed-form"`` or ``"newton"``.
        tol: closure tolerance of the Newton iteration, m.
    """

    closed: ClosedChain
    independent: tuple[str, ...] | None = None
    method: str = "auto"
    tol: float = 1e-13

    def __post_init__(self) -> None:
        closed = self.closed
        form_set = closed_form_independent(closed) if closed.closed_form else None
        if self.independent is None:
            self.independent = form_set if form_set is not None else closed.independent_set
        self.independent = tuple(self.independent)
        use_form = (
            self.method in ("auto", "closed-form") and form_set is not None
            and tuple(form_set) == self.independent
        )
        if self.method == "closed-form" and not use_form:
            raise InputError(
                f"{closed.name}: no closed form for independent joints {self.independent}"
            )
        if use_form:  # built on the numbers: raises InputError if the structure does not fit
            self._build_closed_form(len(self.independent))
        self.uses_closed_form = use_form
        self.p = closed_parameter_vector(closed)
        self._ind = closed.indices(self.independent)
        self._dep = closed.indices(closed.complement(self.independent))
        closed_sym, p = symbolic_closed_copy(closed)
        q = ca.SX.sym("q", closed.n)
        eta = closure(closed_sym, q)
        self._closure = ca.Function("closure", [q, p], [eta, ca.jacobian(eta, q)])
        k = len(self.independent)
        thd, thdd = ca.SX.sym("thd", k), ca.SX.sym("thdd", k)
        rates = loop_rates(closed_sym, q, thd, thdd, self.independent)
        self._rates = ca.Function(
            "rates", [q, thd, thdd, p], [rates.qd, rates.qdd, rates.J_phi_theta, rates.det]
        )

    def _build_closed_form(self, k: int) -> None:
        """The closed form and its exact rates, as NumPy evaluators over N samples.

        Built on the numeric chain (this solver's parameters folded in as constants, so
        ``cos(alpha = 0)`` and the like vanish) and evaluated by
        :class:`~sitstand.mechanism.numpy_function.NumpyFunction`: one NumPy operation
        per instruction on length-N arrays instead of CasADi's per-sample ``map(N)``
        (10,000 samples: ~3 ms against ~210 ms for mapping the generic closure rates).

        The rates differentiate the closed form itself (``jtimes``): q̇ = (∂q/∂θ) θ̇,
        q̈ = (∂q/∂θ) θ̈ + ∂((∂q/∂θ) θ̇)/∂θ · θ̇. On a closed pose these equal the rates
        from the closure Jacobian (:func:`~sitstand.mechanism.loop.loop_rates`, used by
        :meth:`rates`) to rounding; both are singular where the branches meet.
        """
        th, thd, thdd = (ca.SX.sym(s, k) for s in ("theta", "theta_d", "theta_dd"))
        form = closed_form_expression(self.closed, th)
        qd = ca.jtimes(form.q, th, thd)
        qdd = ca.jtimes(form.q, th, thdd) + ca.jtimes(qd, th, thd)
        reach = [ca.SX(x) for x in (form.reach, form.reach_low, form.reach_high)]
        # cse: the derivatives repeat the position's sines, cosines and distances.
        self._form = NumpyFunction(ca.Function(
            "closed_form", [th], ca.cse([form.q, *reach]),
            ["theta"], ["q", "reach", "reach_low", "reach_high"],
        ))
        self._form_rates = NumpyFunction(ca.Function(
            "closed_form_rates", [th, thd, thdd], ca.cse([form.q, qd, qdd, *reach]),
            ["theta", "theta_d", "theta_dd"],
            ["q", "qd", "qdd", "reach", "reach_low", "reach_high"],
        ))
        self._reach_label = form.reach_label

    # --- zeroth order ---------------------------------------------------------------

    def residual(self, q: Any) -> float:
        """max |η(q)|, m."""
        eta, _ = self._closure(np.asarray(q, dtype=float), self.p)
        return float(np.max(np.abs(np.asarray(eta)))) if eta.numel() else 0.0

    def solve(self, theta: Any, guess: Any | None = None) -> np.ndarray:
        """The full q (n,) for the independent values ``theta`` (k,), rad or m.

        ``guess`` (n,) selects the Newton branch (ignored by the closed form, whose
        branch is ``closed.branch``).
        """
        theta = np.asarray(theta, dtype=float).reshape(-1)
        if self.uses_closed_form:
            return self._solve_closed_form(theta)
        q0 = np.zeros(self.closed.n) if guess is None else np.asarray(guess, dtype=float).copy()
        q0[self._ind] = theta
        q, ok, res = self._newton(q0)
        if not ok:
            raise InputError(
                f"{self.closed.name}: the loop cannot close at "
                f"{format_pose(self.closed, q0, self.independent)}: Newton iteration stopped "
                f"at residual {res:.3g} m{self._limits_note()}"
            )
        self._check_limits(q)
        return q

    def solve_path(self, Theta: Any, guess: Any | None = None) -> np.ndarray:
        """q (N, n) along a path of independent values ``Theta`` (N, k), by continuation."""
        Theta = np.asarray(Theta, dtype=float).reshape(len(Theta), -1)
        if self.uses_closed_form:
            return self._closed_form_batch(Theta)
        out = np.empty((len(Theta), self.closed.n))
        q = self.solve(Theta[0], guess)
        out[0] = q
        for i in range(1, len(Theta)):
            q = self._continue(q, Theta[i - 1], Theta[i], depth=0)
            out[i] = q
        return out

    def _continue(self, q: np.ndarray, t0: np.ndarray, t1: np.ndarray, depth: int) -> np.ndarray:
        _, _, J_pt, _ = self._rates(q, np.zeros(len(t0)), np.zeros(len(t0)), self.p)
        pred = q.copy()
        pred[self._ind] = t1
        pred[self._dep] = q[self._dep] + np.asarray(J_pt) @ (t1 - t0)
        new, ok, res = self._newton(pred)
        if ok and self._same_branch(q, new, t1 - t0):
            self._check_limits(new)
            return new
        if depth >= 8:
            raise InputError(
                f"{self.closed.name}: the loop cannot close (or changes branch) at "
                f"{format_pose(self.closed, pred, self.independent)}: residual {res:.3g} m"
                f"{self._limits_note()}"
            )
        mid = 0.5 * (t0 + t1)
        q_mid = self._continue(q, t0, mid, depth + 1)
        return self._continue(q_mid, mid, t1, depth + 1)

    def _same_branch(self, q: np.ndarray, new: np.ndarray, dtheta: np.ndarray) -> bool:
        # A continuation step must move the dependent joints by a small amount: a jump
        # to another assembly mode shows as a step far larger than the predictor's scale.
        step = np.max(np.abs(wrap(new[self._dep] - q[self._dep])), initial=0.0)
        return bool(step <= 0.5 + 10 * np.max(np.abs(dtheta), initial=0.0))

    def _newton(self, q: np.ndarray, max_iter: int = 60) -> tuple[np.ndarray, bool, float]:
        q = q.copy()
        dep = self._dep
        eta, J = self._closure(q, self.p)
        eta = np.asarray(eta).reshape(-1)
        norm = np.max(np.abs(eta), initial=0.0)
        for _ in range(max_iter):
            if norm < self.tol:
                return q, True, norm
            Jp = np.asarray(J)[:, dep]
            try:
                step = -np.linalg.solve(Jp, eta)
            except np.linalg.LinAlgError:
                step = -np.linalg.lstsq(Jp, eta, rcond=None)[0]
            scale = 1.0
            for _ in range(30):  # backtracking: accept the first step that reduces |eta|
                trial = q.copy()
                trial[dep] += scale * step
                eta_t, J_t = self._closure(trial, self.p)
                eta_t = np.asarray(eta_t).reshape(-1)
                norm_t = np.max(np.abs(eta_t), initial=0.0)
                if norm_t < norm or norm_t < self.tol:
                    break
                scale *= 0.5
            else:
                return q, False, norm
            q, eta, J, norm = trial, eta_t, J_t, norm_t
        return q, norm < self.tol, norm

    def _solve_closed_form(self, theta: np.ndarray) -> np.ndarray:
        return self._closed_form_batch(theta.reshape(1, -1))[0]

    def _closed_form_batch(self, Theta: np.ndarray) -> np.ndarray:
        """Q (N, n) from the closed form at ``Theta`` (N, k), checked."""
        Q, reach, low, high = self._form(Theta)
        self._check_closed_form(Theta, Q, reach, low, high)
        return Q

    def _check_closed_form(self, Theta: np.ndarray, Q: np.ndarray, reach: np.ndarray,
                           low: np.ndarray, high: np.ndarray) -> None:
        """Raise InputError at the first sample whose loop cannot close or breaks a limit."""
        ok = (low[:, 0] - 1e-12 <= reach[:, 0]) & (reach[:, 0] <= high[:, 0] + 1e-12)
        ok &= np.all(np.isfinite(Q), axis=1)
        if not np.all(ok):
            i = int(np.flatnonzero(~ok)[0])
            q = np.zeros(self.closed.n)
            q[self._ind] = Theta[i]
            raise InputError(
                f"{self.closed.name}: the loop cannot close at "
                f"{format_pose(self.closed, q, self.independent)}: {self._reach_label} is "
                f"{reach[i, 0]:.4g} m, reachable range [{low[i, 0]:.4g}, {high[i, 0]:.4g}] m"
            )
        for q in self._limit_violations(Q):
            self._check_limits(q)

    def _limit_violations(self, Q: np.ndarray) -> list[np.ndarray]:
        """The first sample outside the joint limits, if any (as a one-item list)."""
        for name, (lo, hi) in self.closed.limits.items():
            col = Q[:, self.closed.chain.index(name)]
            bad = np.flatnonzero(~((col >= lo) & (col <= hi)))
            if bad.size:
                return [Q[bad[0]]]
        return []

    def _check_limits(self, q: np.ndarray) -> None:
        for name, (lo, hi) in self.closed.limits.items():
            i = self.closed.chain.index(name)
            v = q[i]
            if not (lo <= v <= hi):
                unit = "rad" if self.closed.chain.joints[i].is_revolute else "m"
                raise InputError(
                    f"{self.closed.name}: the loop cannot close at "
                    f"{format_pose(self.closed, q, self.independent)}: it needs {name} = "
                    f"{v:.4g} {unit}, outside its reachable range [{lo:.4g}, {hi:.4g}] {unit}"
                )

    def _limits_note(self) -> str:
        if not self.closed.limits:
            return ""
        return "; joint ranges: " + ", ".join(
            f"{k} [{lo:.4g}, {hi:.4g}]" for k, (lo, hi) in self.closed.limits.items()
        )

    # --- first and second order -----------------------------------------------------

    def rates(self, q: Any, theta_d: Any, theta_dd: Any) -> tuple[np.ndarray, np.ndarray]:
        """Full ``(qd (n,), qdd (n,))`` at a closed pose from θ̇, θ̈ of the independent joints."""
        qd, qdd, _, _ = self._rates(np.asarray(q, dtype=float), np.asarray(theta_d, dtype=float),
                                    np.asarray(theta_dd, dtype=float), self.p)
        return np.asarray(qd).reshape(-1), np.asarray(qdd).reshape(-1)

    def jacobian(self, q: Any) -> np.ndarray:
        """J_φθ (m, k) at a closed pose."""
        k = len(self._ind)
        _, _, J, _ = self._rates(np.asarray(q, dtype=float), np.zeros(k), np.zeros(k), self.p)
        return np.asarray(J)

    def trajectory(
        self, Theta: Any, Theta_d: Any, Theta_dd: Any, guess: Any | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full Q, QD, QDD (N, n) along a path of independent values and their derivatives.

        Args:
            Theta: (N, k) independent joints, rad or m.
            Theta_d: (N, k) their first time derivatives, per s.
            Theta_dd: (N, k) their second time derivatives, per s².
            guess: (n,) Newton start selecting the branch (ignored by the closed form).

        With a closed form, all N samples are one vectorised evaluation of the closed
        form and its exact derivatives (see :meth:`_build_closed_form`); otherwise
        positions by continuation, then the closure-Jacobian rates mapped over N.
        """
        if self.uses_closed_form:
            Theta = np.asarray(Theta, dtype=float).reshape(len(Theta), -1)
            N = Theta.shape[0]
            Theta_d = np.asarray(Theta_d, dtype=float).reshape(N, -1)
            Theta_dd = np.asarray(Theta_dd, dtype=float).reshape(N, -1)
            Q, QD, QDD, reach, low, high = self._form_rates(Theta, Theta_d, Theta_dd)
            self._check_closed_form(Theta, Q, reach, low, high)
            return Q, QD, QDD
        Q = self.solve_path(Theta, guess)
        Theta_d = np.asarray(Theta_d, dtype=float).reshape(Q.shape[0], -1)
        Theta_dd = np.asarray(Theta_dd, dtype=float).reshape(Q.shape[0], -1)
        QD, QDD, _, _ = _map_eval(self._rates, (3,), Q, Theta_d, Theta_dd, self.p)
        return Q, QD, QDD


def _map_eval(f: ca.Function, shared: Sequence[int], *inputs: Any) -> list[np.ndarray]:
    """Evaluate ``f`` over N samples: per-sample inputs (N, k), outputs (N, k).

    Used for the Newton path's rates (the closed form has its own NumPy evaluator).
    (``sitstand.dynamics.compiled.Vectorised`` is the fast path for large N; the
    mechanism layer must not import the dynamics layer, and here N is moderate.)
    """
    N = next(np.asarray(x).shape[0] for i, x in enumerate(inputs) if i not in shared)
    args = [ca.DM(np.asarray(x, dtype=float)) if i in shared
            else ca.DM(np.asarray(x, dtype=float).reshape(N, -1).T)
            for i, x in enumerate(inputs)]
    result: Any = f.map(N)(*args)
    outs = list(result) if isinstance(result, (list, tuple)) else [result]
    return [np.asarray(o).reshape(-1, N).T if o.size2() == N else
            np.asarray(o).reshape(o.size1(), -1, order="F") for o in outs]


def solve_loop(closed: ClosedChain, theta: Sequence[float], **kwargs: Any) -> np.ndarray:
    """One-shot :meth:`LoopSolver.solve` (builds the solver; reuse one for many poses)."""
    return LoopSolver(closed, **kwargs).solve(theta)
