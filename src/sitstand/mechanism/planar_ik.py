"""Inverse kinematics of the planar 3R chain (the study's human), both branches.

Given the pose of the chain's end frame — its origin (x, y) and the absolute angle
φ = θ1 + θ2 + θ3 of its x axis — the wrist point (here: the hip) is found by stepping
back along the last link, and the two-link problem for the first two links has two
branches that meet at the Type I singularity θ2 = 0 (the knee straight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sitstand.errors import InputError


@dataclass(frozen=True)
class Planar3R:
    """Link lengths of a planar 3R chain, m (a1 = ankle→knee, a2 = knee→hip, a3 = hip→end)."""

    l1: float
    l2: float
    l3: float


def forward(chain: Planar3R, q: np.ndarray) -> np.ndarray:
    """End pose (x, y, φ) for joint angles q (..., 3), rad; returns (..., 3)."""
    q = np.asarray(q, dtype=float)
    a1 = q[..., 0]
    a12 = a1 + q[..., 1]
    a123 = a12 + q[..., 2]
    x = chain.l1 * np.cos(a1) + chain.l2 * np.cos(a12) + chain.l3 * np.cos(a123)
    y = chain.l1 * np.sin(a1) + chain.l2 * np.sin(a12) + chain.l3 * np.sin(a123)
    return np.stack([x, y, a123], axis=-1)


def inverse(chain: Planar3R, pose: np.ndarray, knee_sign: int) -> np.ndarray:
    """Joint angles reaching an end pose, on one branch.

    Args:
        pose: (x, y, φ), m and rad, shape (3,) or (N, 3).
        knee_sign: +1 for θ2 ≥ 0 (the human knee's branch), −1 for θ2 ≤ 0.

    Returns:
        q of the same leading shape, rad, with θ1 and θ3 wrapped to (−π, π].

    Raises:
        InputError: the hip point is out of the legs' reach.
    """
    if knee_sign not in (1, -1):
        raise ValueError("knee_sign must be +1 or -1")
    pose = np.asarray(pose, dtype=float)
    x, y, phi = pose[..., 0], pose[..., 1], pose[..., 2]
    xh = x - chain.l3 * np.cos(phi)
    yh = y - chain.l3 * np.sin(phi)
    c2 = (xh**2 + yh**2 - chain.l1**2 - chain.l2**2) / (2 * chain.l1 * chain.l2)
    if np.any(np.abs(c2) > 1 + 1e-12):
        reach = (abs(chain.l1 - chain.l2), chain.l1 + chain.l2)
        raise InputError(
            f"pose: hip point out of reach (distance from the ankle must be within "
            f"{reach[0]:.4g}-{reach[1]:.4g} m)"
        )
    c2 = np.clip(c2, -1.0, 1.0)
    q2 = knee_sign * np.arccos(c2)
    q1 = np.arctan2(yh, xh) - np.arctan2(chain.l2 * np.sin(q2), chain.l1 + chain.l2 * np.cos(q2))
    q3 = phi - q1 - q2
    wrap = lambda a: np.angle(np.exp(1j * a))  # noqa: E731
    return np.stack([wrap(q1), q2, wrap(q3)], axis=-1)
