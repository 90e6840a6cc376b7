"""Planar 3R inverse kinematics round-trips on both branches."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sitstand.errors import InputError
from sitstand.mechanism.kinematics import end_point
from sitstand.mechanism.planar_ik import Planar3R, forward, inverse

LEGS = Planar3R(0.44, 0.42, 0.52)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-np.pi, np.pi),
    st.floats(0.05, np.pi - 0.05),
    st.floats(-np.pi, np.pi),
    st.sampled_from([1, -1]),
)
def test_round_trip_on_both_branches(q1: float, q2_abs: float, q3: float, sign: int) -> None:
    q = np.array([q1, sign * q2_abs, q3])
    back = inverse(LEGS, forward(LEGS, q), knee_sign=sign)
    wrap = lambda a: np.angle(np.exp(1j * a))  # noqa: E731
    assert np.allclose(wrap(back - q), 0.0, atol=1e-9)


def test_the_two_branches_reach_the_same_pose() -> None:
    pose = forward(LEGS, np.array([1.1, 1.9, -2.0]))
    up, down = inverse(LEGS, pose, 1), inverse(LEGS, pose, -1)
    assert up[1] == pytest.approx(-down[1])
    assert np.allclose(forward(LEGS, up), forward(LEGS, down), atol=1e-12)


def test_forward_matches_the_dh_chain() -> None:
    from sitstand.body.human import Subject, human_chain, three_link_body

    body = three_link_body(Subject())
    chain = human_chain(body)
    legs = Planar3R(body.shank.length_m, body.thigh.length_m, body.hat.length_m)
    q = np.radians([63.0, 110.0, -113.0])
    assert np.allclose(forward(legs, q)[:2], np.array(end_point(chain, q)).ravel()[:2], atol=1e-12)


def test_out_of_reach_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="out of reach"):
        inverse(LEGS, np.array([3.0, 0.0, 0.0]), 1)
