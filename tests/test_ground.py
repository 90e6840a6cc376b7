"""Ground reaction and centre of pressure of the human pinned at the ankle."""

from __future__ import annotations

import numpy as np
import pytest

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.cli.demo import minimum_jerk_rise
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.dynamics.ground import Feet, ground_reaction
from sitstand.mechanism.kinematics import centre_of_mass, forward_kinematics, point_acceleration


def test_static_pose_cop_is_under_the_centre_of_mass() -> None:
    """At rest the vertical reaction is the weight and the CoP lies below the whole CoM."""
    body = three_link_body(Subject())
    chain = human_chain(body)
    q = np.radians([80.0, 30.0, -20.0])
    zero = np.zeros(3)
    _, forces, moments = InverseDynamics.build(chain, jit=False)(q, zero, zero)
    feet = Feet(mass_kg=body.feet_mass_kg, com_x_m=0.05, ankle_height_m=0.08)
    grf, cop = ground_reaction(forces[:, 0], moments[:, 0, 2], feet)
    total = body.mass_kg + body.feet_mass_kg
    assert grf[0] == pytest.approx([0.0, total * 9.81], abs=1e-9)
    com_legs = float(np.array(centre_of_mass(chain, q))[0, 0])
    expected = (body.mass_kg * com_legs + body.feet_mass_kg * 0.05) / total
    assert cop[0] == pytest.approx(expected, abs=1e-9)


def test_dynamic_cop_has_no_moment_about_it() -> None:
    """Independent of the Newton–Euler moments: about the CoP on the floor, the rate of
    angular momentum of the links equals the moment of their weight (the ground force
    passes through the CoP), computed from kinematics alone."""
    import casadi as ca

    body = three_link_body(Subject())
    chain = human_chain(body)
    _, Q, QD, QDD = minimum_jerk_rise(2.0, 41)
    _, forces, moments = InverseDynamics.build(chain, jit=False)(Q, QD, QDD)
    h = 0.07
    grf, cop = ground_reaction(forces[:, 0], moments[:, 0, 2], Feet(ankle_height_m=h))
    q, qd, qdd, P = (ca.SX.sym(n, 3) for n in ("q", "qd", "qdd", "P"))
    frames = forward_kinematics(chain, q)
    residual = 0
    for i, joint in enumerate(chain.joints):
        c = frames[i].point(joint.link.com)
        a = point_acceleration(c, q, qd, qdd)
        alpha = ca.sum1(qdd[: i + 1])  # planar chain: absolute angular acceleration
        izz = float(joint.link.inertia[2][2])
        r = c - P
        inertial = r[0] * joint.link.mass * a[1] - r[1] * joint.link.mass * a[0] + izz * alpha
        weight = r[0] * (-joint.link.mass * 9.81)
        residual = residual + inertial - weight
    f = ca.Function("r", [q, qd, qdd, P], [residual])
    for k in range(len(Q)):
        point = np.array([cop[k], -h, 0.0])
        assert abs(float(f(Q[k], QD[k], QDD[k], point))) < 1e-9
    assert np.all(grf[:, 1] > 0)
