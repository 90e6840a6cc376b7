"""Sizing the device's spring from the force it must give over its stroke (thesis ch. 5).

The device is a telescoping frame on a guide rail with a spring that pushes it open and a
lock at full extension. Given a predicted rise — the device's length ``d(t)`` (shoulder
to tip) and the force ``F(t)`` it must push with along its axis — this module sizes a
linear spring ``F = k (L0 − d)`` acting over the stroke:

* **stiffness and preload** by least squares of ``F ≈ k (L0 − d)`` over the samples where
  the device pushes (a prescribed stiffness may be given instead);
* **locking length** = the longest length reached (standing), where the lock engages;
* **stroke** = longest − shortest length;
* **energy** = the spring's work over the stroke, ``½ k [(L0 − d_min)² − (L0 − d_max)²]``
  — stored when the person sits down on it (stand-to-sit recompresses it) and given back
  in the next rise;
* **share of body weight** carried by the tip, and the **friction** the tip needs,
  ``max |F_x| / F_y``, against a tip's coefficient μ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sitstand.errors import InputError


@dataclass(frozen=True)
class SpringDesign:
    """A linear compression spring for the device, SI units.

    Attributes:
        stiffness_N_m: k, N/m.
        free_length_m: device length at which the spring force vanishes, L0, m.
        preload_N: force at the locking length (full extension), N.
        locking_length_m: length where the lock engages (standing), m.
        shortest_length_m: length at the start of the rise, m.
        stroke_m: locking − shortest length, m.
        energy_J: work the spring does over the stroke (= energy it can recover in
            stand-to-sit), J.
        peak_force_N: largest spring force, at the shortest length, N.
        fit_rms_N: RMS difference between the required force and the spring's, N.
    """

    stiffness_N_m: float
    free_length_m: float
    preload_N: float
    locking_length_m: float
    shortest_length_m: float
    stroke_m: float
    energy_J: float
    peak_force_N: float
    fit_rms_N: float


@dataclass(frozen=True)
class TipCheck:
    """What the device's ground contact must carry.

    Attributes:
        peak_vertical_N: largest vertical force at the tip, N.
        peak_body_weight_share: that force over the body's weight.
        mean_body_weight_share: mean over the rise.
        required_friction: max |F_x| / F_y over samples where F_y > 0.
        friction_mu: the tip's coefficient the check was made against.
        holds: whether ``required_friction <= friction_mu``.
    """

    peak_vertical_N: float
    peak_body_weight_share: float
    mean_body_weight_share: float
    required_friction: float
    friction_mu: float
    holds: bool


def size_spring(
    length_m: np.ndarray, force_N: np.ndarray, stiffness_N_m: float | None = None
) -> SpringDesign:
    """Fit a linear spring to the push the device must give along its stroke.

    Args:
        length_m: (N,) device length over the rise, m.
        force_N: (N,) required push along the device (positive pushes it open), N.
        stiffness_N_m: impose this stiffness and fit only the free length.

    Raises:
        InputError if the arrays differ in length, are not finite, or never push.
    """
    d = np.asarray(length_m, dtype=float)
    F = np.asarray(force_N, dtype=float)
    if d.shape != F.shape or d.ndim != 1 or len(d) < 2:
        raise InputError("device: length and force must be 1-D arrays of the same length")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(F))):
        raise InputError("device: length and force must be finite")
    pushing = F > 0
    if not np.any(pushing):
        raise InputError("device: the required force never pushes; there is no spring to size")
    dp, Fp = d[pushing], F[pushing]
    if stiffness_N_m is None:
        # F = k L0 - k d: linear in (k L0, k)
        A = np.column_stack([np.ones_like(dp), -dp])
        (kL0, k), *_ = np.linalg.lstsq(A, Fp, rcond=None)
        if k <= 0:  # a force that grows with length is no compression spring: fit a constant
            k = 0.0
            preload = float(np.mean(Fp))
        else:
            preload = float(kL0 - k * d.max())
    else:
        k = float(stiffness_N_m)
        preload = float(np.mean(Fp + k * (dp - d.max())))
    d_max, d_min = float(d.max()), float(d.min())
    free = d_max + preload / k if k > 0 else float("inf")
    spring = preload + k * (d_max - d)
    energy = preload * (d_max - d_min) + 0.5 * k * (d_max - d_min) ** 2
    return SpringDesign(
        stiffness_N_m=float(k),
        free_length_m=free,
        preload_N=preload,
        locking_length_m=d_max,
        shortest_length_m=d_min,
        stroke_m=d_max - d_min,
        energy_J=float(energy),
        peak_force_N=float(spring.max()),
        fit_rms_N=float(np.sqrt(np.mean((spring[pushing] - Fp) ** 2))),
    )


def check_tip(tip_force_N: np.ndarray, body_weight_N: float, friction_mu: float = 0.5) -> TipCheck:
    """Vertical load share and required friction at the device's ground contact.

    Args:
        tip_force_N: (N, 2) horizontal and vertical force of the ground on the tip, N.
        body_weight_N: m g of the whole body, N.
        friction_mu: the tip's friction coefficient.
    """
    f = np.asarray(tip_force_N, dtype=float)
    if f.ndim != 2 or f.shape[1] < 2:
        raise InputError("device: tip force must have shape (N, 2)")
    fy = f[:, 1]
    loaded = fy > 1e-9
    required = float(np.max(np.abs(f[loaded, 0]) / fy[loaded])) if np.any(loaded) else 0.0
    return TipCheck(
        peak_vertical_N=float(fy.max()),
        peak_body_weight_share=float(fy.max() / body_weight_N),
        mean_body_weight_share=float(fy.mean() / body_weight_N),
        required_friction=required,
        friction_mu=friction_mu,
        holds=required <= friction_mu,
    )
