"""Hands on a support: armrests and a grab bar (issue 17), the arm closing a loop from
the shoulder to the support while the hand is on it.

**Model.** The human with the arms split out of the HAT (:mod:`sitstand.body.arms`):
ankle, knee, hip, shoulder, elbow (both arms together; forearm and hand one link). The
trajectory's coordinates stay the human's three angles θ; the arm's two angles follow:

* **on the support** (t ≤ t_off): the hand's contact point is pinned at the support's
  point A (ground frame; the loop shoulder → elbow → hand → A closes): the shoulder and
  elbow angles are the closed-form two-link solution for the shoulder at S(θ), the elbow
  behind (flexion ≥ 0, the posture of pushing on an armrest). Rows keep the pose
  within reach and the elbow's range (``REACH_COS``) so that the closed form is exact
  there;
* **hand-off** at t_off, a design variable within ``handoff_range_s``: the hand force has
  ramped to zero over the ``FORCE_RAMP_S`` before t_off (the hand leaves when its force
  reaches zero); the hand's target then moves from A to where the held pose of
  :mod:`sitstand.body.arms` (arms on the chest) puts the hand, which moves with the
  trunk, over ``FOLD_S`` (C², quintic smoothstep), the same closed form following it
  (the rows above hold there too), so that it returns the held pose exactly at the end.
  (Blending the angles instead swung the arm through the out-of-reach saturation, and
  the accelerations broke the feet's friction.) Afterwards the body is exactly the
  unaided model's (arms held: tested to 1e-9).

The arm's angles are thus a function of (θ, t, t_off), and their rates and accelerations
are its exact total derivatives (time enters through the blend).

**Forces.** The support's force on the hands (both together, ground frame) is piecewise
linear in time through ``knots`` knots, each a design variable, times the ramp:

* armrests: normal (up) ``N_k ∈ [0, force_max_N]`` and friction ratio ``r_k ∈ [−μ, μ]``,
  F = (r N, N): unilateral and inside the friction cone by the variables' bounds;
* grab bar: ``F_x, F_y ∈ [−force_max_N, force_max_N]`` (a grip pulls or pushes).

With the motion and the hand force given, Newton–Euler on the five-link chain gives all
five joint torques (the loop is redundantly actuated: how hard the person pushes is the
optimiser's choice, charged through the arms' torques), and the feet's ground force.

**Effort and strength.** The criterion's ``tau`` signal adds the shoulder and elbow
torques, weighted by (1 − blend): the arms' work on the support is charged; once the arms
are folded again their holding torques are not, exactly as the unaided model does not
charge holding folded arms. Shoulder and elbow torques stay within the arms' strength
(:data:`sitstand.body.arms.ARM_STRENGTH_NM`, both arms) on every sample.

**Switched off** (``force_max_N = 0``): no contact at all; the arms are held throughout,
and the rise is the unaided one (tested to 1e-6 in objective).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from sitstand.body.arms import ArmedBody, arm_strength, armed_chain, split_arms
from sitstand.dynamics.newton_euler import PointForce, rnea
from sitstand.errors import InputError
from sitstand.mechanism.chain import parameter_vector, symbolic_copy
from sitstand.mechanism.kinematics import centre_of_mass, forward_kinematics, numeric_frames
from sitstand.optimize import DesignVariable, SignalConstraint, signal_bound
from sitstand.scenarios.scenario import Assist, Scenario

SUPPORT_KINDS = ("armrests", "grab-bar")
REACH_COS = (-0.8, 0.99)
"""The cosine of the elbow's flexion while the hand is on the support: within reach
(flexion at least 8.1°: the closed form's sine stays well away from 0) and within the
elbow's range (flexion at most 143°, about the anatomical limit of 145°)."""
FORCE_RAMP_S = 0.10
"""The hand's force falls to zero over this long before the hand-off, s."""
FOLD_S = 0.30
"""After the hand-off the arm folds back to the held pose over this long, s."""


def uses_arms(assist: Assist | None) -> bool:
    return assist is not None and assist.kind in SUPPORT_KINDS


def in_contact(assist: Assist) -> bool:
    """False when switched off (no force): the arms are then held throughout."""
    return assist.force_max_N > 0


def support_point(scenario: Scenario, armed: ArmedBody | None = None) -> np.ndarray:
    """The support's point A (x, y) from the ankle, m: ``support_from_hip_m`` from the
    hip joint's position in the start pose (so a chair's armrest scales with the legs)."""
    assist = scenario.assist
    assert assist is not None and assist.support_from_hip_m is not None
    armed = armed or split_arms(scenario.subject)
    chain = armed_chain(armed)
    q = np.concatenate([scenario.boundary.q_start, armed.arms.held])
    hip = numeric_frames(chain, q)[2].p[:2]
    return hip + np.asarray(assist.support_from_hip_m, dtype=float)


def check_support_reach(scenario: Scenario) -> None:
    """Refuse, before anything is built, a support the hand cannot hold in the start pose
    (the elbow's cosine outside ``REACH_COS`` there: out of reach or too close).

    Raises:
        InputError: naming ``assist.support_from_hip_m``.
    """
    assist = scenario.assist
    if not uses_arms(assist) or assist is None or not in_contact(assist):
        return
    armed = split_arms(scenario.subject)
    chain = armed_chain(armed)
    q = np.concatenate([scenario.boundary.q_start, armed.arms.held])
    shoulder = numeric_frames(chain, q)[3].p[:2]
    d = float(np.hypot(*(support_point(scenario, armed) - shoulder)))
    l1, l2 = armed.arms.upper_arm.length_m, armed.arms.hand_contact_m
    cos_e = (d**2 - l1**2 - l2**2) / (2 * l1 * l2)
    lo, hi = REACH_COS
    if not lo <= cos_e <= hi:
        near, far = (np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * c) for c in (lo, hi))
        raise InputError(
            f"assist.support_from_hip_m: the hands cannot hold the {assist.kind} from the "
            f"start pose (the support is {d:.3f} m from the shoulders; the arms hold "
            f"{near:.3f}-{far:.3f} m)"
        )


def support_design(assist: Assist, duration_s: float) -> tuple[DesignVariable, ...]:
    """Hand-off time, then the knots' force components (see the module docstring)."""
    if not in_contact(assist):
        return ()
    lo, hi = assist.handoff_range_s
    hi = min(hi, duration_s)
    # start early: the hands of a fast rise are soon out of reach of a low support
    out = [DesignVariable("handoff_s", lo, hi, initial=min(lo + 0.15, hi), scale=1.0)]
    K, F = assist.knots, assist.force_max_N
    if assist.kind == "armrests":
        out += [DesignVariable(f"hand_normal_N_{k}", 0.0, F, initial=0.25 * F, scale=F)
                for k in range(K)]
        mu = assist.friction_mu
        out += [DesignVariable(f"hand_friction_ratio_{k}", -mu, mu, initial=0.0, scale=1.0)
                for k in range(K)]
    else:
        out += [DesignVariable(f"hand_force_x_N_{k}", -F, F, initial=0.0, scale=F)
                for k in range(K)]
        out += [DesignVariable(f"hand_force_y_N_{k}", -F, F, initial=0.25 * F, scale=F)
                for k in range(K)]
    return tuple(out)


def support_parameters(scenario: Scenario) -> tuple[np.ndarray, list[float]]:
    """(the five-link chain's numbers, the rest: A (2), held pose (2), arm strength (2),
    hand contact distance, duration) for ``p``."""
    armed = split_arms(scenario.subject)
    chain = parameter_vector(armed_chain(armed))
    A = support_point(scenario, armed)
    shoulder, elbow = arm_strength(scenario.subject)
    rest = [*A, *armed.arms.held, shoulder, elbow, armed.arms.hand_contact_m,
            scenario.duration_s]
    return chain, rest


def _smoothstep(x: Any) -> Any:
    """0 below 0, 1 above 1, C² between (6x⁵ − 15x⁴ + 10x³)."""
    s = ca.fmin(ca.fmax(x, 0), 1)
    return s**3 * (10 - 15 * s + 6 * s**2)


def _soft_cos(c: Any) -> Any:
    """The elbow's cosine, exact up to ``REACH_COS`` and saturating C² beyond, towards
    ``c0 + (1 − c0)/2`` < 1 (only where the hand is off the support: the arm keeps a
    defined pose, and acos and the sine keep finite derivatives; both branches are
    evaluated, so both must be finite everywhere)."""
    lo, hi = REACH_COS
    a, b = 0.5 * (1 - hi), 0.5 * (1 + lo)
    above = hi + a * ca.tanh((c - hi) / a)
    below = lo + b * ca.tanh((c - lo) / b)
    return ca.if_else(c > hi, above, ca.if_else(c < lo, below, c))


def _profile(z: Any, start: int, K: int, s: Any) -> Any:
    """Piecewise-linear interpolation of ``z[start:start+K]`` at ``s`` ∈ [0, K − 1]."""
    out: Any = 0
    for k in range(K):
        out = out + ca.fmax(0, 1 - ca.fabs(s - k)) * z[start + k]
    return out


def support_signals(scenario: Scenario) -> tuple[ca.Function, np.ndarray]:
    """The signals function of an armrest or grab-bar scenario (inputs q, qd, qdd, p[, z],
    t; outputs as :func:`sitstand.scenarios.model._unaided_signals` plus ``arm_torque``
    (shoulder, elbow, N·m), ``arm_use`` (over their strength), ``hand_force`` (x, y, N),
    ``contact`` (1 on the support, → 0 as the arm folds), ``hand_gap`` (the hand's
    contact point less A by forward kinematics, m), ``reach_margin`` (≥ 0 within reach
    and the elbow's range, weighted by the force's ramp: > 0 exactly before the hand-off,
    0 from it on) and ``elbow_cos``)."""
    from sitstand.scenarios.model import _feet_signals, _strength_signal, parameters_for
    from sitstand.scenarios.scenario import HUMAN_JOINTS

    assist = scenario.assist
    assert assist is not None
    chain_sym, p_chain = symbolic_copy(armed_chain(split_arms(scenario.subject)))
    A = ca.SX.sym("support", 2)
    held = ca.SX.sym("held", 2)
    strength = ca.SX.sym("arm_strength", 2)
    contact_m, duration = ca.SX.sym("hand_contact"), ca.SX.sym("duration")
    th, thd, thdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    t = ca.SX.sym("t")
    n_z = len(support_design(assist, scenario.duration_s))
    z = ca.SX.sym("z", n_z)

    # the shoulder and the HAT's direction from the human's angles
    frames = forward_kinematics(chain_sym, ca.vertcat(th, 0, 0))
    shoulder = frames[3].p[:2]  # frame 4 (the shoulder joint) sits at the HAT's end
    hat_angle = th[0] + th[1] + th[2]
    upper = chain_sym.joints[4].a  # the elbow's DH a: the upper arm's length
    # The hand's target: the support until the hand-off, then blended (C², over FOLD_S) to
    # where the held pose puts the hand, which moves with the trunk. The two-link closed
    # form on the elbow-flexed branch returns the held pose exactly at the end.
    u1 = ca.vertcat(ca.cos(hat_angle + held[0]), ca.sin(hat_angle + held[0]))
    u2 = ca.vertcat(ca.cos(hat_angle + held[0] + held[1]), ca.sin(hat_angle + held[0] + held[1]))
    hand_held = shoulder + upper * u1 + contact_m * u2
    if in_contact(assist):
        t_off = z[0]
        fold = _smoothstep((t - t_off) / FOLD_S)
        ramp = 1 - _smoothstep((t - (t_off - FORCE_RAMP_S)) / FORCE_RAMP_S)
        target = A + fold * (hand_held - A)
    else:
        fold, ramp = ca.SX(1), ca.SX(0)
        target = hand_held
    v = target - shoulder
    d2 = ca.dot(v, v)
    cos_raw = (d2 - upper**2 - contact_m**2) / (2 * upper * contact_m)
    cos_e = _soft_cos(cos_raw)
    elbow = ca.acos(cos_e)
    sin_e = ca.sqrt(1 - cos_e**2)
    # The direction to the hand's target relative to the held upper arm's (in (-pi, pi]): the
    # atan2's cut then lies where the support would be straight up the trunk, far from
    # any armrest or bar, and the blend to the held pose never turns the arm a full turn.
    held_dir = hat_angle + held[0]
    c_h, s_h = ca.cos(held_dir), ca.sin(held_dir)
    towards = ca.atan2(c_h * v[1] - s_h * v[0], c_h * v[0] + s_h * v[1])
    shoulder_angle = held[0] + towards - ca.atan2(contact_m * sin_e, upper + contact_m * cos_e)
    arms = ca.vertcat(shoulder_angle, elbow) if in_contact(assist) else held
    q = ca.vertcat(th, arms)
    # exact total derivatives: time enters through the blend
    state, rate, accel = ca.vertcat(th, t), ca.vertcat(thd, 1), ca.vertcat(thdd, 0)
    qd = ca.jtimes(q, state, rate)
    qdd = ca.jtimes(q, state, accel) + ca.jtimes(qd, state, rate)

    if in_contact(assist):
        K = assist.knots
        s = t / duration * (K - 1)
        if assist.kind == "armrests":
            normal = _profile(z, 1, K, s)
            force = ramp * ca.vertcat(_profile(z, 1 + K, K, s) * normal, normal)
        else:
            force = ramp * ca.vertcat(_profile(z, 1, K, s), _profile(z, 1 + K, K, s))
    else:
        force = ca.SX.zeros(2)
    load = PointForce(4, ca.vertcat(contact_m, 0, 0), ca.vertcat(force, 0))
    result = rnea(chain_sym, q, qd, qdd, [load])
    tau = result.tau
    g = ca.vertcat(*[chain_sym.gravity[k] for k in range(3)])
    grf, moment, margin, p_feet = _feet_signals(result.forces[0], result.moments[0], g)
    effort = [HUMAN_JOINTS.index(j) for j in scenario.effort_joints]
    tau_human = tau[:3] * ca.DM([1.0 if j in scenario.actuated else 0.0 for j in HUMAN_JOINTS])
    arm_tau = tau[3:5]
    charged = (1 - fold) * arm_tau  # the arms' work on the support (module docstring)
    caps = ca.SX.sym("torque_capacity", 3)
    use, p_strength = _strength_signal(scenario, th, thd, tau_human)
    gap = forward_kinematics(chain_sym, q)[4].point(ca.vertcat(contact_m, 0, 0))[:2] - A
    com = centre_of_mass(chain_sym, q)[:2]  # the whole body, arms included
    outputs = [ca.vertcat(tau[effort], charged), tau_human, tau_human / caps, grf, moment,
               margin, com, arm_tau, arm_tau / strength, force, 1 - fold, gap,
               ca.vertcat(REACH_COS[1] - cos_raw, cos_raw - REACH_COS[0]),
               cos_raw, q, qd, qdd]
    names = ["tau", "tau_human", "torque_use", "grf", "ground_moment", "cop_margin", "com",
             "arm_torque", "arm_use", "hand_force", "contact", "hand_gap", "reach_margin",
             "elbow_cos", "q_arms", "qd_arms", "qdd_arms"]
    if use is not None:
        outputs.append(use)
        names.append("strength_margin")
    inputs = [th, thd, thdd,
              ca.vertcat(p_chain, *p_feet, caps, *p_strength, A, held, strength, contact_m,
                         duration)]
    input_names = ["q", "qd", "qdd", "p"]
    if n_z:
        inputs.append(z)
        input_names.append("z")
    inputs.append(t)
    input_names.append("t")
    function = ca.Function("support_signals", inputs, outputs, input_names, names)
    return function, parameters_for(scenario)


def support_constraints(scenario: Scenario) -> list[SignalConstraint]:
    """Within reach while on the support; shoulder and elbow within the arms' strength."""
    assist = scenario.assist
    if not uses_arms(assist):
        return []
    out = signal_bound("arm_use", 0, lower=-1.0, upper=1.0, label="shoulder within strength")
    out += signal_bound("arm_use", 1, lower=-1.0, upper=1.0, label="elbow within strength")
    if assist is not None and in_contact(assist):
        out += signal_bound("reach_margin", 0, lower=0.0,
                            label="hand on the support within the arm's reach")
        out += signal_bound("reach_margin", 1, lower=0.0,
                            label="hand on the support within the elbow's flexion")
    return out
