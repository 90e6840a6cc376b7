r"""Inverse dynamics of a measured rise with the study's 3-link model of the subject.

Pipeline: mapped angles θ(t) (:mod:`sitstand.measured.mapping`) → a cubic smoothing spline
per joint (``scipy.interpolate.make_smoothing_spline``) → θ, θ̇, θ̈ from the spline and its
derivatives → compiled Newton–Euler (:class:`sitstand.dynamics.compiled.InverseDynamics`)
→ joint torques and the ankle reaction → the ground reaction the model implies
(:func:`sitstand.dynamics.ground.ground_reaction`: ankle reaction plus the feet's
weight) → compared with force plates where there are any.

Smoothing. The spline minimises Σ (y_i − f(t_i))² + λ ∫ f''² dt. For samples every Δt the
sum is ≈ (1/Δt)∫(y − f)² dt, so a sinusoid of angular frequency ω is passed with gain
1 / (1 + λ Δt ω⁴). ``cutoff_hz`` f_c sets λ = 1 / (Δt (2π f_c)⁴): the gain is ½ at f_c
and falls as f⁻⁴ above it (tested). The default 6 Hz is a usual cut-off for
sit-to-stand kinematics. The settings used are returned with every result.

The spline is fitted to the whole recording (or a window padded by ``pad_s``) and
evaluated inside the rise, so that the rise's ends are not spline ends.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.interpolate import make_smoothing_spline

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.dynamics.ground import Feet, ground_reaction
from sitstand.errors import InputError
from sitstand.mechanism.chain import GRAVITY


def smoothing_lambda(cutoff_hz: float, dt: float) -> float:
    """λ of ``make_smoothing_spline`` whose gain is ½ at ``cutoff_hz`` for step ``dt``."""
    if not (cutoff_hz > 0 and dt > 0):
        raise InputError(f"cutoff_hz: must be > 0, got {cutoff_hz}")
    return 1.0 / (dt * (2.0 * np.pi * cutoff_hz) ** 4)


@dataclass(frozen=True)
class SplineSettings:
    """Smoothing of the measured angles.

    Attributes:
        cutoff_hz: half-gain frequency (sets λ, see the module docstring).
        lam: λ itself; when given it overrides ``cutoff_hz``.
        pad_s: extra recording each side of a window used for the fit, s.
    """

    cutoff_hz: float = 6.0
    lam: float | None = None
    pad_s: float = 0.5


def spline_derivatives(
    time: np.ndarray, values: np.ndarray, settings: SplineSettings | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
    """Smoothed values and first and second derivatives of each column.

    Args:
        time: (N,) s, uniformly sampled. values: (N, k).

    Returns:
        ``(y, yd, ydd, info)`` each (N, k); ``info`` records the method and λ.
    """
    st = settings or SplineSettings()
    t = np.asarray(time, dtype=float)
    Y = np.asarray(values, dtype=float).reshape(t.size, -1)
    dt = float(np.median(np.diff(t)))
    lam = st.lam if st.lam is not None else smoothing_lambda(st.cutoff_hz, dt)
    out = [np.empty_like(Y) for _ in range(3)]
    for j in range(Y.shape[1]):
        spline = make_smoothing_spline(t, Y[:, j], lam=lam)
        out[0][:, j] = spline(t)
        out[1][:, j] = spline.derivative(1)(t)
        out[2][:, j] = spline.derivative(2)(t)
    info = {
        "method": "scipy.interpolate.make_smoothing_spline (cubic)",
        "lam": lam,
        "cutoff_hz": None if st.lam is not None else st.cutoff_hz,
        "dt_s": dt,
    }
    return out[0], out[1], out[2], info


@dataclass(frozen=True, eq=False)
class RiseDynamics:
    """Inverse dynamics of a measured motion over a window.

    Attributes:
        time: (N,) s.
        q, qd, qdd: (N, 3) smoothed angles (rad) and derivatives.
        tau: (N, 3) N·m at ankle, knee, hip (torque of the proximal on the distal link).
        grf: (N, 2) N, ground force on the feet implied by the model (x forward, y up).
        cop_x: (N,) m from the ankle (NaN where the vertical force is ≤ 0).
        body_weight_n: subject mass × g, N.
        spline: the smoothing settings used.
        measured_grf: (N, 2) N from force plates (feet), when given.
    """

    time: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    grf: np.ndarray
    cop_x: np.ndarray
    body_weight_n: float
    spline: dict[str, Any]
    measured_grf: np.ndarray | None = None
    subject: Subject = field(default_factory=Subject)


def rise_inverse_dynamics(
    time: np.ndarray,
    q: np.ndarray,
    subject: Subject,
    *,
    window: tuple[float, float] | None = None,
    spline: SplineSettings | None = None,
    measured_grf: np.ndarray | None = None,
    gravity: float = GRAVITY,
    jit: bool = False,
) -> RiseDynamics:
    """Torques and implied ground reaction of a measured motion.

    Args:
        time: (N,) s; q: (N, 3) rad (θ1, θ2, θ3) as mapped from the recording.
        subject: mass and height for the 3-link model (de Leva).
        window: (t0, t1) s to report; default the whole recording.
        measured_grf: (N, 2) or (N, 3) ground force on the feet on the same ``time``.
    """
    st = spline or SplineSettings()
    t = np.asarray(time, dtype=float)
    Q = np.asarray(q, dtype=float).reshape(t.size, 3)
    t0, t1 = (t[0], t[-1]) if window is None else window
    if not (t[0] - 1e-9 <= t0 < t1 <= t[-1] + 1e-9):
        raise InputError(f"window: ({t0}, {t1}) s is not inside the recording "
                         f"({t[0]}-{t[-1]} s)")
    fit = (t >= t0 - st.pad_s) & (t <= t1 + st.pad_s)
    keep = (t[fit] >= t0 - 1e-9) & (t[fit] <= t1 + 1e-9)
    qs, qd, qdd, info = spline_derivatives(t[fit], Q[fit], st)
    qs, qd, qdd = qs[keep], qd[keep], qdd[keep]
    body = three_link_body(subject)
    chain = human_chain(body)
    tau, forces, moments = InverseDynamics.build(chain, jit=jit)(qs, qd, qdd)
    foot = body.foot  # the same feet as the predictions' (sitstand.body.human.FootGeometry)
    feet = Feet(body.feet_mass_kg, foot.com_x_m, foot.ankle_height_m, foot.heel_m, foot.toe_m)
    grf, cop = ground_reaction(forces[:, 0, :], moments[:, 0, 2], feet, gravity)
    meas = None
    if measured_grf is not None:
        m = np.asarray(measured_grf, dtype=float)
        if m.shape[0] != t.size:
            raise InputError(f"measured_grf: {m.shape[0]} samples for {t.size} motion samples")
        meas = m[fit][keep][:, :2]
    return RiseDynamics(t[fit][keep], qs, qd, qdd, tau, grf, cop,
                        subject.mass_kg * gravity, info, meas, subject)


def centre_of_mass_vertical_force(
    dyn: RiseDynamics, *, gravity: float = GRAVITY
) -> np.ndarray:
    """Independent check: the whole body's vertical force balance, (N,) N.

    Newton's second law for the whole body (three links plus feet at rest):
    F_y = m (g + ÿ_com) with ÿ_com from the chain's compiled CoM kinematics
    (``p̈ = J q̈ + J̇ q̇``), not from the Newton–Euler recursion.
    """
    import casadi as ca

    from sitstand.dynamics.compiled import Vectorised
    from sitstand.mechanism.kinematics import centre_of_mass, point_acceleration

    body = three_link_body(dyn.subject)
    chain = human_chain(body)
    q, qd, qdd = (ca.SX.sym(n, 3) for n in ("q", "qd", "qdd"))
    acc = point_acceleration(centre_of_mass(chain, q), q, qd, qdd)
    f = Vectorised(ca.Function("com_acc", [q, qd, qdd], [acc]))
    (a,) = f(dyn.q, dyn.qd, dyn.qdd)
    return body.mass_kg * (gravity + a[:, 1]) + body.feet_mass_kg * gravity


def compare_ground_reaction(dyn: RiseDynamics, n_points: int = 101) -> dict[str, Any]:
    """The model's implied vertical ground force against the force plates' (feet).

    Both over the same window, time-normalised 0–100 %; RMSE and peaks in N and in body
    weights. Raises InputError when the result has no measured force.
    """
    from sitstand.measured.compare import compare_curves

    if dyn.measured_grf is None:
        raise InputError("measured_grf: none given, nothing to compare the model's force with")
    c = compare_curves("grf_vertical", dyn.time, dyn.grf[:, 1], dyn.time,
                       dyn.measured_grf[:, 1], unit="N", peak_kind="max", n_points=n_points)
    out = c.as_dict()
    out["rmse_bw"] = c.rmse / dyn.body_weight_n
    out["peak_predicted_bw"] = c.peak_predicted / dyn.body_weight_n
    out["peak_measured_bw"] = c.peak_measured / dyn.body_weight_n
    return out
