"""The device's energy cycle (thesis ch. 5): sit down on the spring, lock, rise on it.

The device is a telescoping frame from the armpit to a tip on the floor, opened by a
compression spring ``F = k (L0 − d)`` (d the shoulder-to-tip length, m) and locked at
full extension; it "gives back force based on energy recovered in stand to sit motion".
:func:`predict_cycle` predicts, for one person:

1. **the rise** on a co-designed spring (stiffness, free length and, unless a lock
   length fixes it, the ground point chosen with the motion; as ``compare --device
   spring``);
2. **the sit-down**: the rise's task reversed in time (start = the standing end pose,
   end = the seated start pose, every boundary rate negated, so the preset's seat-off
   rate (0, 0, −0.85) rad/s becomes the sit-down's (0, 0, +0.85) at seat contact; same
   duration, criteria and constraints) on *the spring that was built*: the stiffness is
   fixed (``Device.stiffness_N_m``, an NLP parameter), the ground point is fixed
   (``ground_x_range_m = None``) and so is the free length (``Device.free_length_m``, an
   NLP parameter too): one build serves every spring;
3. **the lock** at L_lock = the device length at standing, and the load the locked
   frame carries there (:func:`locked_hold`);
4. **the energy**: the spring's work in each motion, by Gauss–Legendre quadrature of the
   power ``F ḋ`` on every spline span of the solution (:func:`spring_work`), which must
   agree with the closed form ``½ k [(L0 − d_seated)² − (L0 − d_standing)²]`` because the
   spring is conservative and both motions join the same two poses.

Modelling choices: the lock is a rigid link at the standing pose only (in the rise the
spring acts until the device reaches L_lock; the locked phase is not simulated), and the
locked load is the least-squares static hold of :func:`locked_hold`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from sitstand.body.human import human_chain, three_link_body
from sitstand.dynamics.constrained import cut_open_newton_euler
from sitstand.errors import InputError
from sitstand.mechanism.human_device import human_device_loop
from sitstand.mechanism.kinematics import numeric_frames
from sitstand.mechanism.loop_solve import closed_form_expression
from sitstand.scenarios.model import device_parts
from sitstand.scenarios.predict import Prediction, Predictor, prepare, unaided_twin
from sitstand.scenarios.scenario import (
    DEVICE_BOUNDS,
    HUMAN_JOINTS,
    Boundary,
    Scenario,
    check_scenario,
)

GAUSS_NODES = 10
"""Gauss–Legendre nodes per spline span for the spring's work. The power is smooth
within a span (the spline is a cubic polynomial there), so 10 nodes are exact to
rounding for the energies here (tested against 20)."""
LOCK_TOLERANCE_M = 1e-3
"""The lock engages when the device is within this of the locking length, m."""
LOCK_GRID = 4001
"""Samples of the rise on which the lock's engagement is looked for."""


@dataclass(frozen=True)
class Spring:
    """The spring that was built: stiffness k (N/m), free length L0 (m) and the tip's
    ground point (m in front of the ankle)."""

    stiffness_N_m: float
    free_length_m: float
    ground_x_m: float

    def force(self, length_m: Any) -> Any:
        """Its push at device length ``length_m`` (m; array or scalar), N."""
        return self.stiffness_N_m * (self.free_length_m - np.asarray(length_m, dtype=float))

    def energy(self, length_m: float) -> float:
        """Its stored energy ½ k (L0 − d)² at device length ``length_m``, J."""
        return 0.5 * self.stiffness_N_m * (self.free_length_m - length_m) ** 2


@dataclass(frozen=True)
class LockedHold:
    """The least-squares static hold of the locked frame at one pose (zero velocity).

    Attributes:
        load_N: λ, the frame's axial push at the lock (≥ 0: it can only push), N.
        body_weight_share: λ over the body's weight (links and feet), 1.
        human_torque_Nm: ankle, knee, hip torques with the frame carrying λ, N·m.
        human_torque_unloaded_Nm: the same with λ = 0 (the frame's own weight only), N·m.
        tip_force_N: the floor's force on the tip (x, y) with λ, N.
        clipped: the unconstrained optimum pulled (λ < 0) and was set to 0.
    """

    load_N: float
    body_weight_share: float
    human_torque_Nm: dict[str, float]
    human_torque_unloaded_Nm: dict[str, float]
    tip_force_N: tuple[float, float]
    clipped: bool


@dataclass(frozen=True)
class Lock:
    """The lock at full extension.

    Attributes:
        length_m: L_lock, the device length at standing, m.
        given: the length was given (it then fixed the ground point), not designed.
        engages_at_s: when the rise first comes within LOCK_TOLERANCE_M of L_lock, s.
        rise_longest_m: the rise's longest device length, m (beyond L_lock a real lock
            would have engaged earlier).
        preload_N: the spring's push at the lock, k (L0 − L_lock), N.
        hold: the locked frame's static load at standing.
    """

    length_m: float
    given: bool
    engages_at_s: float
    rise_longest_m: float
    preload_N: float
    hold: LockedHold


@dataclass(frozen=True)
class Cycle:
    """A predicted sit-down / rise pair on one spring, and its energy balance.

    Attributes:
        rise, sit_down: the two predictions (``sit_down`` on ``spring`` fixed).
        spring: the spring the rise designed.
        stored_J: the person's work on the spring in the sit-down, ∫ −F ḋ dt, J.
        returned_J: the spring's work on the person in the rise, ∫ F ḋ dt, J.
        closed_form_J: ½ k [(L0 − d_seated)² − (L0 − d_standing)²] at the rise's ends, J.
        seated_length_m, standing_length_m: d at the seated and the standing pose, m.
        lock: see :class:`Lock`.
        rise_predictor, sit_down_predictor: the built problems (to evaluate the motions
            on other grids, :meth:`Predictor.evaluate`).
    """

    rise: Prediction
    sit_down: Prediction
    spring: Spring
    stored_J: float
    returned_J: float
    closed_form_J: float
    seated_length_m: float
    standing_length_m: float
    lock: Lock
    rise_predictor: Predictor | None = field(default=None, repr=False, compare=False)
    sit_down_predictor: Predictor | None = field(default=None, repr=False, compare=False)

    @property
    def balance_relative_error(self) -> float:
        """|stored − returned| / |returned| (0 for a perfect conservative cycle)."""
        scale = abs(self.returned_J) or 1.0
        return abs(self.stored_J - self.returned_J) / scale

    @property
    def preload_after_sit_down_N(self) -> float:
        """The spring's push when seated at the end of the sit-down, k (L0 − d_seated):
        what the sit-down leaves for the rise, N."""
        return float(self.spring.force(self.sit_down.trajectory["device_length_m"][-1]))

    @property
    def success(self) -> bool:
        """Both motions solved and physically valid."""
        return self.rise.success and self.sit_down.success

    def summary(self) -> dict[str, Any]:
        """The cycle's JSON-ready top-level summary (``summary.json`` of ``sitstand cycle``)."""
        hold = self.lock.hold
        return {
            "scenario": self.rise.scenario.name,
            "subject": self.rise.summary["subject"],
            "spring_energy_stored_J": self.stored_J,
            "spring_energy_returned_J": self.returned_J,
            "spring_energy_closed_form_J": self.closed_form_J,
            "energy_balance_relative_error": self.balance_relative_error,
            "energy_quadrature": f"Gauss-Legendre, {GAUSS_NODES} nodes per spline span",
            "preload_after_sit_down_N": self.preload_after_sit_down_N,
            "device_length_seated_m": self.seated_length_m,
            "device_length_standing_m": self.standing_length_m,
            "spring": {
                "stiffness_N_m": self.spring.stiffness_N_m,
                "free_length_m": self.spring.free_length_m,
                "ground_x_m": self.spring.ground_x_m,
            },
            "lock": {
                "length_m": self.lock.length_m,
                "given": self.lock.given,
                "engages_at_s": self.lock.engages_at_s,
                "rise_longest_length_m": self.lock.rise_longest_m,
                "preload_N": self.lock.preload_N,
                "locked_load_N": hold.load_N,
                "locked_load_body_weight_share": hold.body_weight_share,
                "locked_load_clipped": hold.clipped,
                "human_torque_locked_Nm": hold.human_torque_Nm,
                "human_torque_unlocked_Nm": hold.human_torque_unloaded_Nm,
                "tip_force_locked_N": list(hold.tip_force_N),
                "model": "rigid link at the standing pose only; load = least-squares "
                "static hold (min |tau_human|^2 over the axial push >= 0)",
            },
            "motions": {
                name: {
                    "scenario": p.scenario.name,
                    "status": p.status,
                    "valid": bool(p.summary["valid"]),
                    "first_failed_check": p.summary["first_failed_check"],
                    "capacity_use_pct": p.summary["capacity_use_pct"],
                    "within_capacity": within_capacity(p),
                    "dynamic_effort": p.summary["dynamic_effort"],
                    "peak_abs_torque_Nm": p.summary["peak_abs_torque_Nm"],
                    "peak_device_force_N": p.summary["peak_device_force_N"],
                    "solve_wall_time_s": p.summary["solver"]["wall_time_s"],
                }
                for name, p in (("sit_down", self.sit_down), ("rise", self.rise))
            },
            "within_capacity": {
                "sit_down": within_capacity(self.sit_down),
                "rise": within_capacity(self.rise),
            },
            "status": {"sit_down": self.sit_down.status, "rise": self.rise.status},
            "success": self.success,
        }


def within_capacity(prediction: Prediction) -> bool:
    """Every human joint's peak capacity use (``summary["capacity_use_pct"]``) ≤ 100 %."""
    return all(v <= 100.0 for v in prediction.summary["capacity_use_pct"].values())


# --- the two motions --------------------------------------------------------------------


def reversed_boundary(boundary: Boundary) -> Boundary:
    """The rise's boundary conditions reversed in time: the poses swap ends and every
    rate changes sign (t → T − t), so the reversed rise satisfies them exactly."""
    return Boundary(
        q_start=np.array(boundary.q_end, dtype=float),
        q_end=np.array(boundary.q_start, dtype=float),
        qd_start=-np.array(boundary.qd_end, dtype=float),
        qd_end=-np.array(boundary.qd_start, dtype=float),
    )


def spring_of(rise: Prediction) -> Spring:
    """The spring a spring-device rise designed (or was given)."""
    device = rise.scenario.device
    assert device is not None and device.force == "spring"
    design = rise.best.design
    k = design.get("stiffness_N_m", device.stiffness_N_m)
    free_length = design.get("free_length_m", device.free_length_m)
    assert free_length is not None  # designed, or given
    return Spring(
        stiffness_N_m=float(k if k is not None else 0.0),
        free_length_m=float(free_length),
        ground_x_m=float(design.get("ground_x_m", device.ground_x_m)),
    )


def sit_down_scenario(rise: Scenario, spring: Spring, duration_s: float) -> Scenario:
    """The stand-to-sit scenario of a rise, on the given spring (nothing co-designed).

    Args:
        rise: the rise's scenario (a spring device).
        spring: the spring built for it (fixed: stiffness, free length and ground point
            as parameters).
        duration_s: the rise's (solved) duration, s; the sit-down takes as long.
    """
    return replace(
        fixed_spring(rise, spring),
        name=f"{rise.name}-sit-down",
        boundary=reversed_boundary(rise.boundary),
        duration_s=float(duration_s),
        duration_range_s=None,
        source_text=_sit_down_text(rise, spring, duration_s),
    )


def fixed_spring(scenario: Scenario, spring: Spring) -> Scenario:
    """A spring scenario on a given spring, nothing co-designed: stiffness, free length
    and ground point as NLP parameters."""
    device = scenario.device
    assert device is not None and device.force == "spring"
    return replace(scenario, device=replace(
        device, stiffness_N_m=spring.stiffness_N_m, ground_x_m=spring.ground_x_m,
        ground_x_range_m=None, free_length_m=spring.free_length_m))


def _sit_down_text(rise: Scenario, spring: Spring, duration_s: float) -> str:
    """What the report shows as the sit-down's scenario: how it was made from the rise."""
    return (
        f"# The sit-down of {rise.name!r}: its rise reversed in time (the poses swap ends,\n"
        "# the boundary rates change sign), same duration, criteria and constraints, on the\n"
        "# spring the rise designed (stiffness, free length and ground point fixed).\n"
        f"# duration_s = {duration_s:.6g}\n"
        f"# device.stiffness_N_m = {spring.stiffness_N_m:.6g}\n"
        f"# device.free_length_m = {spring.free_length_m:.6g}\n"
        f"# device.ground_x_m = {spring.ground_x_m:.6g}\n"
        "# The rise's scenario:\n" + rise.source_text
    )


def reversed_motion(prediction: Prediction) -> Prediction:
    """The prediction's motion played backwards, as a start of the reversed task.

    A clamped uniform B-spline reversed in time is the same spline with its control
    points in reverse order; only the fields ``Predictor.predict(start_from=...)`` reads
    (the motion and the scenario's name) are meaningful.
    """
    best = replace(prediction.best, control_points=prediction.best.control_points[::-1].copy())
    label = replace(prediction.scenario, name=f"{prediction.scenario.name} reversed")
    return Prediction(label, best, [best], {}, {})


# --- the lock ---------------------------------------------------------------------------


def standing_shoulder(scenario: Scenario) -> np.ndarray:
    """The shoulder (armpit) at the rise's end pose, (x, y) m from the ankle."""
    body = three_link_body(scenario.subject)
    return numeric_frames(human_chain(body), scenario.boundary.q_end)[-1].p[:2]


def ground_for_lock(scenario: Scenario, lock_length_m: float, where: str) -> float:
    """The ground point that makes ``lock_length_m`` the device's length at standing:
    ``x = shoulder_x + sqrt(L² − shoulder_y²)`` (the tip in front of the shoulder).

    Raises:
        InputError: naming ``where`` when the length cannot reach the floor from the
            standing shoulder, or the point is one the device cannot take (out of the
            device's ground-point bounds, or unreachable from the seated pose).
    """
    if not (math.isfinite(lock_length_m) and lock_length_m > 0):
        raise InputError(f"{where}: must be a length > 0 m, got {lock_length_m:g}")
    sx, sy = standing_shoulder(scenario)
    if lock_length_m < sy:
        raise InputError(
            f"{where}: {lock_length_m:g} m cannot reach the floor from the standing "
            f"shoulder ({sy:.3f} m high)"
        )
    x = float(sx + math.sqrt(lock_length_m**2 - sy**2))
    low, high, _ = DEVICE_BOUNDS["ground_x_m"]
    if not low <= x <= high:
        raise InputError(
            f"{where}: {lock_length_m:g} m puts the tip {x:.3f} m in front of the ankle "
            f"(the device's ground point must be within {low:g}-{high:g} m)"
        )
    assert scenario.device is not None
    check_scenario(
        replace(scenario, device=replace(scenario.device, ground_x_m=x, ground_x_range_m=None)),
        where,
    )
    return x


def locked_hold(scenario: Scenario, q: np.ndarray, ground_x_m: float) -> LockedHold:
    """The load the locked frame carries at pose ``q`` (zero velocity), least squares.

    Locked, the device is a rigid link pinned at the shoulder and at the tip; its axial
    push λ (the device joint's generalised force, N) is whatever the lock transmits. The
    person's torques are affine in it, ``τ(λ) = τ₀ + λ b`` (cut-open Newton–Euler on the
    six-bar at q̇ = q̈ = 0, the passive shoulder carrying no torque:
    :func:`~sitstand.dynamics.constrained.cut_open_newton_euler`), with τ₀ the static
    torques with the frame's own weight alone; the hold is the λ ≥ 0 minimising
    ``‖τ(λ)‖²``: ``λ = max(0, −b·τ₀ / b·b)`` (the frame can only push). For a massless
    frame ``b = −Jᵀu`` (J the shoulder's Jacobian, u the unit vector from tip to
    shoulder), i.e. ``τ = G(q) − Jᵀ (λ u)``.

    Args:
        scenario: gives the subject and the device's parts.
        q: (3,) the human angles (ankle, knee, hip), rad.
        ground_x_m: the tip's ground point, m in front of the ankle.
    """
    body = three_link_body(scenario.subject)
    # All three human joints carry torque in the hold (the feet stand on the floor); the
    # shoulder is passive and the device joint carries the given push.
    closed = human_device_loop(
        body, ground_x_m, device_parts(scenario), active=HUMAN_JOINTS, redundant=False
    )
    th, push = ca.SX.sym("q", 3), ca.SX.sym("push")
    q_full = closed_form_expression(closed, th).q
    zero = ca.SX.zeros(5)
    applied = ca.vertcat(0, 0, 0, 0, push)
    terms, _ = cut_open_newton_euler(closed, q_full, zero, zero, applied)
    hold = ca.Function("locked_hold", [th, push], [terms.tau, terms.lam[:2]])
    q = np.asarray(q, dtype=float)
    tau0 = np.asarray(hold(q, 0.0)[0], dtype=float).ravel()
    b = np.asarray(hold(q, 1.0)[0], dtype=float).ravel() - tau0
    free = -float(b @ tau0) / float(b @ b)
    load = max(0.0, free)
    tau, tip = (np.asarray(v, dtype=float).ravel() for v in hold(q, load))
    weight = body.weight_N
    return LockedHold(
        load_N=load,
        body_weight_share=load / weight,
        human_torque_Nm={j: float(tau[i]) for i, j in enumerate(HUMAN_JOINTS)},
        human_torque_unloaded_Nm={j: float(tau0[i]) for i, j in enumerate(HUMAN_JOINTS)},
        tip_force_N=(float(tip[0]), float(tip[1])),
        clipped=free < 0.0,
    )


def lock_engagement(t: np.ndarray, length: np.ndarray, lock_length_m: float) -> float:
    """The first time the device comes within LOCK_TOLERANCE_M of ``lock_length_m``, s
    (linear between samples; NaN if it never does).

    Args:
        t: (N,) times, s.  length: (N,) device length, m.
    """
    target = lock_length_m - LOCK_TOLERANCE_M
    hit = np.flatnonzero(length >= target)
    if hit.size == 0:
        return float("nan")
    k = int(hit[0])
    if k == 0:
        return float(t[0])
    d0, d1 = length[k - 1], length[k]
    return float(t[k - 1] + (target - d0) / (d1 - d0) * (t[k] - t[k - 1]))


# --- the energy -------------------------------------------------------------------------


def gauss_nodes(segments: int, nodes: int = GAUSS_NODES) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on every span of a uniform spline on [0, 1].

    Returns:
        (s, w): (segments·nodes,) normalised times and their weights (Σ w = 1).
    """
    x, w = np.polynomial.legendre.leggauss(nodes)
    edges = np.arange(segments) / segments
    half = 0.5 / segments
    s = (edges[:, None] + half * (x[None, :] + 1.0)).ravel()
    return s, np.tile(half * w, segments)


def spring_work(predictor: Predictor, prediction: Prediction, nodes: int = GAUSS_NODES) -> float:
    """The spring's work on the person over a predicted motion, ∫ F ḋ dt, J.

    F is the device's push (``device_force``, N) and ḋ its length's rate (the device
    joint's rate, m/s), both from the solved problem at Gauss–Legendre nodes on every
    spline span (the integrand is smooth within a span).
    """
    s, w = gauss_nodes(prediction.scenario.segments, nodes)
    ev = predictor.evaluate(prediction, s)
    power = ev["signals"]["device_force"][:, 0] * ev["signals"]["qd_full"][:, 4]
    return float(ev["T"] * (w @ power))


# --- the cycle --------------------------------------------------------------------------


def predict_cycle(
    scenario: Scenario,
    starts: int | None = None,
    lock_length_m: float | None = None,
    progress: Callable[[str], None] | None = None,
    lock_field: str = "lock_length_m",
) -> Cycle:
    """Predict the rise on a co-designed spring, then the sit-down on that spring.

    Args:
        scenario: a spring-device scenario (``device.force = "spring"``).
        starts: multistart count of each motion (default: the scenario's).
        lock_length_m: a given locking length, m; it fixes the ground point
            (:func:`ground_for_lock`); default: designed (the standing length of the
            co-designed rise).
        progress: called with a line before each step.
        lock_field: the name of ``lock_length_m`` in error messages.

    Raises:
        InputError: not a spring scenario; an unreachable lock length (naming
            ``lock_field``).
    """
    step = progress or (lambda _: None)
    device = scenario.device
    if device is None or device.force != "spring":
        raise InputError(f"{scenario.name}: device.force: the cycle needs a spring device")
    rise_sc = scenario
    if lock_length_m is not None:
        x = ground_for_lock(scenario, lock_length_m, lock_field)
        rise_sc = replace(scenario, device=replace(device, ground_x_m=x, ground_x_range_m=None))

    step("the unaided rise (a start of the aided one)")
    unaided = prepare(unaided_twin(rise_sc)).predict(starts=1)
    step(f"the rise on a co-designed spring: building {rise_sc.name}")
    rise_predictor = prepare(rise_sc)
    step(f"the rise: solving from {rise_sc.starts if starts is None else starts} starts")
    rise = rise_predictor.predict(starts=starts, start_from=unaided)
    spring = spring_of(rise)
    sit_sc = sit_down_scenario(rise_sc, spring, rise.best.duration)
    step("the sit-down on that spring: building")
    sit_predictor = prepare(sit_sc)
    step("the sit-down: solving (the reversed rise is one more start)")
    sit_down = sit_predictor.predict(starts=starts, start_from=reversed_motion(rise))

    step("the energy cycle and the lock")
    returned = spring_work(rise_predictor, rise)
    stored = -spring_work(sit_predictor, sit_down)
    seated = float(rise.trajectory["device_length_m"][0])
    standing = float(rise.trajectory["device_length_m"][-1])
    closed_form = spring.energy(seated) - spring.energy(standing)

    lock_length = standing if lock_length_m is None else float(lock_length_m)
    grid = rise_predictor.evaluate(rise, np.linspace(0.0, 1.0, LOCK_GRID))
    length = grid["signals"]["device_length"][:, 0]
    lock = Lock(
        length_m=lock_length,
        given=lock_length_m is not None,
        engages_at_s=lock_engagement(grid["t"], length, lock_length),
        rise_longest_m=float(length.max()),
        preload_N=float(spring.force(lock_length)),
        hold=locked_hold(rise_sc, rise_sc.boundary.q_end, spring.ground_x_m),
    )
    return Cycle(rise, sit_down, spring, stored, returned, float(closed_form), seated,
                 standing, lock, rise_predictor, sit_predictor)
