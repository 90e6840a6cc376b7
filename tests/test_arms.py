"""The arms split out of the HAT (issue 17): the body's totals and the unaided dynamics
are unchanged with the arms held to the trunk."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from sitstand.body.arms import armed_chain, arms_points, split_arms
from sitstand.body.deleva import row
from sitstand.body.human import LumpingOptions, Subject, human_chain, three_link_body
from sitstand.dynamics.newton_euler import rnea
from sitstand.mechanism.kinematics import centre_of_mass

SUBJECTS = [Subject(), Subject(mass_kg=58.0, height_m=1.62, sex="female"),
            Subject(mass_kg=95.0, height_m=1.88)]


def _hip_moments(mass: float, com: np.ndarray, inertia_com: float) -> tuple[float, np.ndarray,
                                                                          float]:
    return mass, mass * com, inertia_com + mass * float(com @ com)


@pytest.mark.parametrize("subject", SUBJECTS)
def test_arm_segments_are_de_levas(subject: Subject) -> None:
    """Independent arithmetic from the table: both arms' masses, the upper arm's CoM."""
    armed = split_arms(subject)
    scale = subject.height_m / {"male": 1.741, "female": 1.735}[subject.sex]
    ua, fa, hand = (row(subject.sex, k) for k in ("upper_arm", "forearm", "hand"))
    assert armed.arms.upper_arm.mass_kg == pytest.approx(2 * ua.mass_fraction * subject.mass_kg)
    assert armed.arms.forearm.mass_kg == pytest.approx(
        2 * (fa.mass_fraction + hand.mass_fraction) * subject.mass_kg)
    assert armed.arms.upper_arm.com_from_proximal_m == pytest.approx(
        ua.com_fraction * ua.length_m * scale)
    assert armed.arms.forearm.length_m == pytest.approx((fa.length_m + hand.length_m) * scale)
    # the reduced HAT is head + trunk in mass
    head, trunk = row(subject.sex, "head_cerv"), row(subject.sex, "trunk_mids")
    assert armed.body.hat.mass_kg == pytest.approx(
        (head.mass_fraction + trunk.mass_fraction) * subject.mass_kg)


@pytest.mark.parametrize("subject", SUBJECTS)
def test_split_keeps_the_hats_totals(subject: Subject) -> None:
    """Reduced HAT + held arms = the original HAT: mass, CoM and inertia about the hip."""
    armed = split_arms(subject)
    hat, old, arms = armed.body.hat, armed.original_hat, armed.arms
    shoulder = np.array([hat.length_m, 0.0])
    pts = arms_points(arms, *arms.held)
    parts = [
        _hip_moments(hat.mass_kg, np.array([hat.com_from_proximal_m, 0.0]),
                     hat.inertia_about_com_kgm2),
        _hip_moments(arms.upper_arm.mass_kg, shoulder + pts["upper_com"],
                     arms.upper_arm.inertia_about_com_kgm2),
        _hip_moments(arms.forearm.mass_kg, shoulder + pts["forearm_com"],
                     arms.forearm.inertia_about_com_kgm2),
    ]
    mass = sum(p[0] for p in parts)
    first = sum(p[1] for p in parts)
    inertia = sum(p[2] for p in parts)
    assert mass == pytest.approx(old.mass_kg, rel=1e-12)
    np.testing.assert_allclose(first / mass, [old.com_from_proximal_m, 0.0], atol=1e-12)
    assert inertia == pytest.approx(
        old.inertia_about_com_kgm2 + old.mass_kg * old.com_from_proximal_m**2, rel=1e-12)
    # the held arms' CoM is where the lumping put them: on the axis, 35 % of L below
    arms_com = (arms.upper_arm.mass_kg * pts["upper_com"]
                + arms.forearm.mass_kg * pts["forearm_com"]) / arms.mass_kg
    np.testing.assert_allclose(
        arms_com, [-LumpingOptions().arms_com_below_shoulder * hat.length_m, 0.0], atol=1e-12)
    # folded: the elbow flexed beyond a right angle, the forearms in front (-y)
    assert np.degrees(arms.held[1]) > 90.0
    assert pts["hand"][1] < 0.0


def test_whole_body_mass_is_unchanged() -> None:
    subject = Subject()
    armed = split_arms(subject)
    plain = three_link_body(subject)
    total = armed.body.mass_kg + armed.arms.mass_kg + armed.body.feet_mass_kg
    assert total == pytest.approx(plain.mass_kg + plain.feet_mass_kg, rel=1e-12)
    assert total == pytest.approx(subject.mass_kg, rel=1e-3)  # de Leva's rows sum to 100 %


@pytest.mark.parametrize("subject", SUBJECTS[:2])
def test_unaided_torques_unchanged_with_arms_held(subject: Subject) -> None:
    """RNEA of ankle-knee-hip-shoulder-elbow with the arms locked in the held pose gives
    the 3R chain's ankle, knee and hip torques and ankle reaction to 1e-9 (random states
    spanning a rise), and the same whole-body centre of mass."""
    armed = split_arms(subject)
    three, five = human_chain(three_link_body(subject)), armed_chain(armed)
    q, qd, qdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    held = ca.DM(armed.arms.held)
    r3 = rnea(three, q, qd, qdd)
    r5 = rnea(five, ca.vertcat(q, held), ca.vertcat(qd, 0, 0), ca.vertcat(qdd, 0, 0))
    f = ca.Function("f", [q, qd, qdd],
                    [r3.tau, r5.tau[:3], r3.forces[0], r5.forces[0], r3.moments[0],
                     r5.moments[0], centre_of_mass(three, q),
                     centre_of_mass(five, ca.vertcat(q, held))])
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = [rng.uniform([0.9, 0.0, -2.2], [1.7, 2.0, 0.2]), rng.normal(0, 2, 3),
             rng.normal(0, 10, 3)]
        out = [np.array(o).ravel() for o in f(*x)]
        for a, b in zip(out[::2], out[1::2], strict=True):
            np.testing.assert_allclose(b, a, atol=1e-9, rtol=0)
    # and the test can fail: moving the arms changes the hip torque
    moved = rnea(five, ca.DM([1.2, 1.0, -1.0, 2.0, 0.5]), ca.DM.zeros(5), ca.DM.zeros(5))
    still = rnea(three, ca.DM([1.2, 1.0, -1.0]), ca.DM.zeros(3), ca.DM.zeros(3))
    assert abs(float(moved.tau[2] - still.tau[2])) > 1.0
