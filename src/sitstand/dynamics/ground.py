"""Ground reaction of a chain pinned at the ankle, and the centre of pressure.

The chain's first joint is the ankle; the feet are not links of the chain. Treating the
feet as a rigid body at rest on the ground (mass ``feet_mass``, centre of mass at
``feet_com`` in the ground frame), the ground's force and moment on the feet balance the
ankle reaction that the feet transmit to the shank and the feet's weight:

    F_ground = f_ankle − m_feet g
    M_ground,z about the ankle = n_ankle,z + x_feet m_feet |g|

and the centre of pressure on the floor (``h`` = ankle height above the floor) is where a
pure force gives that moment about the ankle, ``x_cop F_y + h F_x = M_z``:

    x_cop = (M_z − h F_x) / F_y

All quantities in the ground frame (x forward, y up), SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sitstand.mechanism.chain import GRAVITY


@dataclass(frozen=True)
class Feet:
    """The feet under a chain pinned at the ankle.

    Attributes:
        mass_kg: both feet, kg.
        com_x_m: horizontal position of their centre of mass from the ankle, m.
        ankle_height_m: height of the ankle joint centre above the floor, m (0: pinned
            on the floor as in the study).
        heel_m, toe_m: extent of the support, horizontal distances behind (heel) and in
            front (toe) of the ankle, m (for the centre-of-pressure check).
    """

    mass_kg: float = 0.0
    com_x_m: float = 0.0
    ankle_height_m: float = 0.0
    heel_m: float = 0.05
    toe_m: float = 0.20


def ground_reaction(
    ankle_force: np.ndarray,
    ankle_moment_z: np.ndarray,
    feet: Feet,
    gravity: float = GRAVITY,
) -> tuple[np.ndarray, np.ndarray]:
    """Ground reaction on the feet and the centre of pressure.

    Args:
        ankle_force: (N, 2) or (N, 3): force of the feet on the shank at the ankle (the
            Newton–Euler reaction of joint 1), ground frame, N.
        ankle_moment_z: (N,): moment of the feet on the shank about the ankle, N·m.
        feet: the feet's mass and geometry.
        gravity: magnitude of g, m/s².

    Returns:
        ``(grf, cop_x)``: (N, 2) horizontal and vertical ground force on the feet, N; and
        (N,) centre of pressure, m from the ankle (NaN where the vertical force is ≤ 0).
    """
    f = np.asarray(ankle_force, dtype=float)[..., :2]
    weight = feet.mass_kg * gravity
    grf = f + np.array([0.0, weight])
    moment = np.asarray(ankle_moment_z, dtype=float) + feet.com_x_m * weight
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = (moment - feet.ankle_height_m * grf[..., 0]) / grf[..., 1]
    cop = np.where(grf[..., 1] > 0, cop, np.nan)
    return grf, cop
