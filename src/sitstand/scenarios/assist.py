"""Assistance on the open 3R human that needs no loop (issue 17): a knee exoskeleton (a
torsional spring or a bounded motor) and a helper's lift at the trunk.

Both enter :func:`sitstand.scenarios.model._unaided_signals` as generalised forces:

* **knee exoskeleton**: a torque between shank and thigh, internal to the body, so the
  ground's reaction on the feet is unchanged and the person's knee torque is the one
  Newton–Euler needs less the exoskeleton's. The knee's DH angle θ2 is its flexion, so an
  *extension* torque E ≥ 0 is the generalised force −E on θ2:
  ``tau_human_knee = tau_knee + E``.

  - spring: ``E = k · w · log(1 + exp((θ2 − θe) / w))`` (a softplus of width
    ``w = SPRING_EDGE_RAD``: the spring engages smoothly over a few degrees around the
    engagement angle θe, and ``k = 0`` is exactly no assistance);
  - powered: ``E = −clip(tau_knee, −M, M)``, i.e. the motor supplies the knee's torque up
    to its bound M and the person the rest, ``tau_knee − clip(tau_knee, −M, M)``: for an
    effort that charges the person's torques only this is the best a torque-bounded motor
    can do at each instant, without a control signal of its own (``M = 0``: none).

* **helper**: a force F on the HAT at ``point_from_hip_m`` along it, in the ground frame,
  magnitude ``f(t)`` and angle from vertical ``φ(t)`` (forward +) piecewise linear through
  ``knots`` knots equally spaced over the fixed duration, each knot's ``f_k ∈ [0, F_max]``
  and ``φ_k ∈ [−α, α]`` a design variable, so the force stays in its cone by its bounds.
  It enters Newton–Euler as an external point force, so it lowers the feet's ground force
  too.

Signals added: ``assist_torque`` (the exoskeleton's extension torque E, N·m) or
``helper_force`` (x, y, N).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from sitstand.dynamics.newton_euler import PointForce
from sitstand.optimize import DesignVariable, SignalConstraint, signal_bound
from sitstand.scenarios.scenario import Assist, Scenario

SPRING_EDGE_RAD = np.radians(2.0)
"""Width of the spring's smooth engagement (softplus), rad: 2°, the play of a strap-on
exoskeleton's cuffs; IPOPT needs a smooth torque."""

KNEE = 1  # the knee's index in (ankle, knee, hip)


def assist_design(assist: Assist | None) -> tuple[DesignVariable, ...]:
    """The assistance's design variables, in the order of the input ``z``."""
    if assist is None or assist.kind == "knee-powered":
        return ()
    if assist.kind == "knee-spring":
        k_lo, k_hi = assist.stiffness_range_Nm_rad
        e_lo, e_hi = np.radians(assist.engagement_range_deg)
        return (
            DesignVariable("knee_stiffness_Nm_rad", k_lo, k_hi, initial=0.5 * (k_lo + k_hi),
                           scale=max(k_hi, 1.0)),
            DesignVariable("knee_engagement_rad", float(e_lo), float(e_hi), scale=1.0),
        )
    alpha = float(np.radians(assist.cone_half_angle_deg))
    out = []
    for k in range(assist.knots):
        out.append(DesignVariable(f"helper_force_N_{k}", 0.0, assist.force_max_N,
                                  initial=0.5 * assist.force_max_N,
                                  scale=max(assist.force_max_N, 1.0)))
    for k in range(assist.knots):
        out.append(DesignVariable(f"helper_angle_rad_{k}", -alpha, alpha, initial=0.0,
                                  scale=1.0))
    return tuple(out)


def helper_profile(assist: Assist, z: Any, t: Any, duration: Any) -> Any:
    """The helper's force (2,) in the ground frame at time t (s): magnitude and angle
    interpolated linearly between the knots (hat functions of ``t / duration``)."""
    K = assist.knots
    s = t / duration * (K - 1)
    f: Any = 0
    phi: Any = 0
    for k in range(K):
        w = ca.fmax(0, 1 - ca.fabs(s - k))
        f = f + w * z[k]
        phi = phi + w * z[K + k]
    return ca.vertcat(f * ca.sin(phi), f * ca.cos(phi))


def helper_forces(assist: Assist, z: Any, t: Any, duration: Any) -> tuple[list[PointForce], Any]:
    """The helper's point force on the HAT (link 2) for Newton–Euler, and the force (2,)."""
    force = helper_profile(assist, z, t, duration)
    load = PointForce(2, [assist.point_from_hip_m, 0.0, 0.0], ca.vertcat(force, 0))
    return [load], force


def knee_assist(assist: Assist, q: Any, tau: Any, z: Any) -> Any:
    """The exoskeleton's knee extension torque E (N·m) for the needed torques ``tau``."""
    if assist.kind == "knee-spring":
        stiffness, engagement = z[0], z[1]
        w = SPRING_EDGE_RAD
        x = (q[KNEE] - engagement) / w
        # softplus, written to stay finite for large x: log(1 + e^x) = max(x, 0) + log(1 + e^-|x|)
        softplus = ca.fmax(x, 0) + ca.log(1 + ca.exp(-ca.fabs(x)))
        return stiffness * w * softplus
    M = assist.torque_max_Nm
    return -ca.fmin(ca.fmax(tau[KNEE], -M), M)


def assist_constraints(scenario: Scenario) -> list[SignalConstraint]:
    """The spring's torque within the exoskeleton's bound (a motor's is by construction;
    the helper's force by its design variables' bounds)."""
    assist = scenario.assist
    if assist is None or assist.kind != "knee-spring":
        return []
    return signal_bound("assist_torque", 0, upper=assist.torque_max_Nm,
                        label="knee exoskeleton torque (at most torque_max_Nm)")
