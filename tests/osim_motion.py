"""Motions with exact derivatives for the OpenSim export tests."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from sitstand.mechanism.chain import Chain
from sitstand.mechanism.kinematics import forward_kinematics

SEATED = np.radians([63.0, 110.0, -113.0])
STANDING = np.radians([90.0, 0.0, 0.0])


def rise(
    time: np.ndarray,
    duration: float = 2.0,
    start: np.ndarray = SEATED,
    end: np.ndarray = STANDING,
    seed: int | None = 0,
    wobble_rad: float = 0.08,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth random rise from ``start`` to ``end`` over ``duration`` s, analytically.

    ``q(t) = start + (end - start)·(1 - cos(pi t/T))/2 + sum_k c_k sin(k pi t/T)``,
    k = 1..3, with random ``|c_k| <= wobble_rad`` (seeded), which vanish at t = 0 and T.
    The formula is smooth for every t, so samples outside [0, T] are valid too.

    Returns:
        q, qd, qdd, each shape (N, n): rad, rad/s, rad/s².
    """
    t = np.asarray(time, dtype=float)[:, None]
    w = np.pi / duration
    delta = (np.asarray(end) - np.asarray(start))[None, :]
    q = np.asarray(start)[None, :] + delta * (1 - np.cos(w * t)) / 2
    qd = delta * w * np.sin(w * t) / 2
    qdd = delta * w**2 * np.cos(w * t) / 2
    if seed is not None:
        c = np.random.default_rng(seed).uniform(-wobble_rad, wobble_rad, (3, delta.shape[1]))
        for k in range(1, 4):
            s, co = np.sin(k * w * t), np.cos(k * w * t)
            q = q + c[k - 1] * s
            qd = qd + c[k - 1] * k * w * co
            qdd = qdd - c[k - 1] * (k * w) ** 2 * s
    return q, qd, qdd


def six_bar_motion(
    human: Chain, ground_point: Sequence[float], time: np.ndarray, **rise_options: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The human's rise plus the device's (theta4, d5) that keep the rod's tip on the ground.

    The device coordinates follow from the loop closure (planar): the sleeve's y axis
    (Table 4.1: row 5 has alpha = -pi/2) points from the shoulders to the ground point;
    their time derivatives come from CasADi's AD of that closed form in t (exact).

    Returns:
        q, qd, qdd, each shape (N, 5).
    """
    t = ca.SX.sym("t")
    # the same rise, written on a symbol so that AD differentiates it
    qs = _rise_symbolic(t, **rise_options)
    shoulders = forward_kinematics(human, qs)[-1]
    w = shoulders.R.T @ (ca.DM(list(ground_point)) - shoulders.p)
    theta4 = ca.atan2(-w[0], w[1])
    d5 = ca.sqrt(w[0] ** 2 + w[1] ** 2)
    q = ca.vertcat(qs, theta4, d5)
    qd = ca.jacobian(q, t)
    qdd = ca.jacobian(qd, t)
    f = ca.Function("six_bar_motion", [t], [q, qd, qdd]).map(len(time))
    Q, QD, QDD = (np.asarray(x).T for x in f(np.asarray(time, dtype=float)[None, :]))
    Q[:, 3] = np.unwrap(Q[:, 3])
    return Q, QD, QDD


def _rise_symbolic(
    t: ca.SX,
    duration: float = 2.0,
    seed: int | None = 0,
    wobble_rad: float = 0.08,
) -> ca.SX:
    w = np.pi / duration
    delta = STANDING - SEATED
    q = ca.DM(SEATED) + ca.DM(delta) * (1 - ca.cos(w * t)) / 2
    if seed is not None:
        c = np.random.default_rng(seed).uniform(-wobble_rad, wobble_rad, (3, delta.size))
        for k in range(1, 4):
            q = q + ca.DM(c[k - 1]) * ca.sin(k * w * t)
    return q
