"""Is a solved rise physically possible? One list of checks, one verdict.

The optimiser's own dense re-check holds *the constraints a scenario imposes*. This audit
asks a different question, of every reported motion whatever its scenario imposed: do the
contacts hold (the feet push on the floor, their centre of pressure stays in the foot,
friction suffices; the device's tip likewise), does the loop close, do the joints stay in
range, the device in its stroke and the torques within the capacities, and are all the
numbers finite? It is evaluated on a dense uniform grid (``dense_factor·(N − 1) + 1``
times, the solver's re-check grid; 991 for 100 samples), independently of which rows the
NLP had.

Each check is a :class:`Check`; :func:`audit` returns them all, and a run is ``solved``
only if every check that *applies* passes. A check does not apply where the scenario
says so explicitly: ``feet = "pin"`` (the study's literal pin joint at the ankle) turns
the feet's contact checks off, and a ``force = "free"`` device (the study's literal
device, an actuator pinned to the ground that may pull) turns off those of its tip.
Such checks are still evaluated and reported, with ``applies: false``.

Tolerances are absolute and small beside the quantities (a force of 1 mN, a moment of
1 mN·m, a length of 1 µm, an angle of 1 µrad): the optimiser holds its rows to 1e-6.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from typing import Any

import casadi as ca
import numpy as np

from sitstand.mechanism.numpy_function import NumpyFunction
from sitstand.scenarios.model import ScenarioModel, cop_window
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario

FORCE_TOL_N = 1e-3
MOMENT_TOL_NM = 1e-3
LENGTH_TOL_M = 1e-6
ANGLE_TOL_RAD = 1e-6
RATIO_TOL = 1e-6


@dataclass(frozen=True)
class Check:
    """One physical check of a motion on the dense grid.

    Attributes:
        name: what is checked (``"feet centre of pressure in the foot"``).
        ok: it holds everywhere on the grid (within the tolerance).
        worst: the checked quantity at its worst instant (units in ``unit``).
        limit: what ``worst`` is held to: a number, or ``[low, high]``.
        at_time_s: the worst instant, s.
        unit: of ``worst`` and ``limit``.
        applies: False where the scenario explicitly leaves it out (a pinned ankle, a
            free device); such a check does not decide the verdict.
        detail: one line for people (which joint, which side).
    """

    name: str
    ok: bool
    worst: float
    limit: float | list[float]
    at_time_s: float | None
    unit: str
    applies: bool = True
    detail: str = ""

    def line(self) -> str:
        """``feet centre of pressure in the foot: -0.221 m at t = 0.000 s (limit …)``."""
        at = "" if self.at_time_s is None else f" at t = {self.at_time_s:.3f} s"
        limit = (f"[{self.limit[0]:.4g}, {self.limit[1]:.4g}]" if isinstance(self.limit, list)
                 else f"{self.limit:.4g}")
        text = f"{self.name}: {self.worst:.4g} {self.unit}{at} (limit {limit} {self.unit})"
        return f"{text}; {self.detail}" if self.detail else text

    def as_dict(self) -> dict[str, Any]:
        # As dataclasses.asdict gives it (the limit's list copied), without its deep
        # copy's recursion: 1 µs a check instead of 7 µs, 15 checks in a summary.
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        if isinstance(self.limit, list):
            out["limit"] = list(self.limit)
        return out


def verdict(checks: list[Check]) -> Check | None:
    """The first failed check that applies, or None if the motion is physically valid."""
    return next((c for c in checks if c.applies and not c.ok), None)


def dense_times(samples: int, dense_factor: int = 10) -> np.ndarray:
    """The audit's normalised times in [0, 1]: ``dense_factor·(samples − 1) + 1``."""
    return np.linspace(0.0, 1.0, dense_factor * (samples - 1) + 1)


def audit(
    scenario: Scenario,
    model: ScenarioModel,
    t: np.ndarray,
    q: np.ndarray,
    signals: dict[str, np.ndarray],
    parameters: np.ndarray,
    design: dict[str, float],
    qd: np.ndarray | None = None,
) -> list[Check]:
    """Every physical check of one motion.

    Args:
        t: (M,) times of the dense grid, s.
        q: (M, 3) the human's angles, rad.
        signals: the scenario's signals on that grid, name -> (M, k) (see
            :mod:`sitstand.scenarios.model`).
        parameters: the signals' ``p`` values, (n_p,).
        design: the co-design's values (name -> value), for the loop's closure.
        qd: (M, 3) the human's angular rates, rad/s: needed with ``[limits] capacity``
            (the strength depends on the rate).
    """
    checks = [_finite(t, q, signals)]
    feet_apply = scenario.feet == "contact"
    grf, margin = signals["grf"], signals["cop_margin"]
    floor = max(0.0, scenario.feet_grf_y_min_N or 0.0) if feet_apply else 0.0
    checks.append(_lower("feet vertical force", t, grf[:, 1], floor, "N", FORCE_TOL_N,
                         feet_apply))
    checks.append(_cop(scenario, t, grf, margin, signals["ground_moment"][:, 0], feet_apply))
    checks.append(_friction("feet friction", t, grf[:, 0], grf[:, 1],
                            scenario.feet_friction_mu, feet_apply))
    checks.append(_ranges(scenario, t, q))
    if scenario.com_x_window_m is not None:
        lo, hi = scenario.com_x_window_m
        checks.append(_within("centre of mass window", t, signals["com"][:, 0], lo, hi, "m",
                              LENGTH_TOL_M))
    device = scenario.device
    if device is not None and model.closed is not None:
        tip_apply = device.force != "free"
        tip = signals["tip"]
        checks.append(_lower("device tip normal force", t, tip[:, 1], 0.0, "N", FORCE_TOL_N,
                             tip_apply))
        checks.append(_friction("device tip friction", t, tip[:, 0], tip[:, 1],
                                device.friction_mu, tip_apply))
        if device.force != "free":
            checks.append(_within("device force (push only, at most force_max_N)", t,
                                  signals["device_force"][:, 0], 0.0, device.force_max_N, "N",
                                  FORCE_TOL_N))
        lo, hi = model.closed.limits["device"]
        checks.append(_within("device stroke", t, signals["device_length"][:, 0], lo, hi, "m",
                              LENGTH_TOL_M))
        checks.append(_closure(model, t, signals["q_full"], parameters, design))
    checks += _assist_checks(scenario, t, signals)
    if scenario.limits.torque_max:
        checks.append(_capacities(scenario, t, signals["tau_human"]))
    if scenario.limits.capacity:
        assert qd is not None, "the strength check needs the rates"
        checks.append(_strength(scenario, t, q, qd, signals["tau_human"]))
    return checks


# --- the checks -----------------------------------------------------------------------


def _at(t: np.ndarray, i: Any) -> float:
    return float(t[i])


def _finite(t: np.ndarray, q: np.ndarray, signals: dict[str, np.ndarray]) -> Check:
    arrays = [t, q, *signals.values()]
    bad = sum(int(np.size(a) - np.count_nonzero(np.isfinite(a))) for a in arrays)
    first = None
    if bad:
        rows = np.zeros(len(t), dtype=bool)
        for a in arrays:
            a2 = np.asarray(a).reshape(len(t), -1)
            rows |= ~np.all(np.isfinite(a2), axis=1)
        first = _at(t, int(np.argmax(rows))) if np.isfinite(t).all() else None
    return Check("finite numbers", bad == 0, float(bad), 0.0, first, "values")


def _lower(name: str, t: np.ndarray, x: np.ndarray, low: float, unit: str, tol: float,
           applies: bool = True) -> Check:
    i = int(np.argmin(x))
    return Check(name, bool(x[i] >= low - tol), float(x[i]), float(low), _at(t, i), unit,
                 applies, "" if x[i] >= low - tol else f"below {low:g} {unit}")


def _within(name: str, t: np.ndarray, x: np.ndarray, low: float, high: float, unit: str,
            tol: float) -> Check:
    margin = np.minimum(x - low, high - x)
    i = int(np.argmin(margin))
    ok = bool(margin[i] >= -tol)
    side = "below its lower limit" if x[i] - low < high - x[i] else "above its upper limit"
    return Check(name, ok, float(x[i]), [float(low), float(high)], _at(t, i), unit, True,
                 "" if ok else side)


def _cop(scenario: Scenario, t: np.ndarray, grf: np.ndarray, margin: np.ndarray,
         moment: np.ndarray, applies: bool) -> Check:
    """In the moment form (no division; holds where F_y = 0 too), reported as the CoP x."""
    low, high = cop_window(scenario)  # the scenario's subject (not the built one's)
    deficit = np.maximum(-margin[:, 0], -margin[:, 1])  # > 0 outside the foot, N·m
    i = int(np.argmax(deficit))
    ok = bool(deficit[i] <= MOMENT_TOL_NM)
    fy = grf[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        cop = np.where(fy > 0, moment / fy, np.nan)
    if ok:  # the CoP nearest an edge, for the record
        inside = np.where(np.isfinite(cop), np.minimum(cop - low, high - cop), np.inf)
        i = int(np.argmin(inside))
    worst = float(cop[i])
    detail = ""
    if not ok:
        where = "behind the heel" if margin[i, 0] < margin[i, 1] else "beyond the toe"
        detail = (f"{where} (no vertical force)" if not fy[i] > 0 else where)
    return Check("feet centre of pressure in the foot", ok, worst, [float(low), float(high)],
                 _at(t, i), "m", applies, detail)


def _friction(name: str, t: np.ndarray, tangential: np.ndarray, normal: np.ndarray,
              mu: float, applies: bool) -> Check:
    """In the cone form μ F_n − |F_t| ≥ 0, reported as the friction needed |F_t| / F_n."""
    slack = mu * normal - np.abs(tangential)
    i = int(np.argmin(slack))
    ok = bool(slack[i] >= -FORCE_TOL_N)
    with np.errstate(divide="ignore", invalid="ignore"):
        need = np.where(normal > 0, np.abs(tangential) / normal, np.inf)
    if ok:
        i = int(np.argmax(np.where(np.isfinite(need), need, -np.inf)))
    return Check(name, ok, float(need[i]), float(mu), _at(t, i), "(|F_x|/F_y)", applies,
                 "" if ok else f"needs {float(need[i]):.3g}, the floor gives {mu:g}")


def _ranges(scenario: Scenario, t: np.ndarray, q: np.ndarray) -> Check:
    lo, hi = scenario.limits.q_min, scenario.limits.q_max
    margin = np.minimum(q - lo[None, :], hi[None, :] - q)  # (M, 3), rad
    i, j = np.unravel_index(int(np.argmin(margin)), margin.shape)
    ok = bool(margin[i, j] >= -ANGLE_TOL_RAD)
    side = "min" if q[i, j] - lo[j] < hi[j] - q[i, j] else "max"
    detail = (f"{HUMAN_JOINTS[j]} at {np.degrees(q[i, j]):.2f} deg "
              f"({side} {np.degrees(lo[j] if side == 'min' else hi[j]):.1f} deg)")
    return Check("joint ranges", ok, float(q[i, j]), [float(lo[j]), float(hi[j])], _at(t, i),
                 "rad", True, detail)


def _closure(model: ScenarioModel, t: np.ndarray, q_full: np.ndarray, parameters: np.ndarray,
             design: dict[str, float]) -> Check:
    assert model.closure is not None
    args: list[Any] = [q_full, parameters]
    if model.design:
        args.append(np.array([design[d.name] for d in model.design]))
    eta = _closure_numpy(model.closure)(*args)[0].T  # (2, M)
    error = np.hypot(eta[0], eta[1]) if eta.shape[0] >= 2 else np.abs(eta[0])
    error = np.where(np.isfinite(error), error, np.inf)
    i = int(np.argmax(error))
    return Check("loop closure", bool(error[i] <= LENGTH_TOL_M), float(error[i]), LENGTH_TOL_M,
                 _at(t, i), "m", True, "the device's tip off its ground point")


@functools.lru_cache(maxsize=8)
def _closure_numpy(closure: ca.Function) -> NumpyFunction:
    """The closure evaluated over all M audit times in one NumPy pass, built once per model.

    ``closure.map(M)`` ran CasADi's virtual machine per sample: 30-50 ms for M = 1991,
    most of the aided audit; this is ~2 ms with the same numbers (to rounding).
    """
    return NumpyFunction(closure)


def _capacities(scenario: Scenario, t: np.ndarray, tau: np.ndarray) -> Check:
    caps = scenario.limits.torque_max
    joints = [j for j in HUMAN_JOINTS if j in caps]
    use = np.column_stack([np.abs(tau[:, HUMAN_JOINTS.index(j)]) / caps[j] for j in joints])
    i, k = np.unravel_index(int(np.argmax(use)), use.shape)
    ok = bool(use[i, k] <= 1.0 + RATIO_TOL)
    return Check("torque capacities", ok, float(use[i, k]), 1.0, _at(t, i), "(|tau|/capacity)",
                 True, f"{joints[k]} at {100 * use[i, k]:.1f} % of {caps[joints[k]]:g} N·m")


def _strength(scenario: Scenario, t: np.ndarray, q: np.ndarray, qd: np.ndarray,
              tau: np.ndarray) -> Check:
    """Every actuated joint's torque within the subject's strength at its angle and rate
    (:func:`sitstand.body.strength.torque_bounds`, NumPy: not the NLP's expression), as the
    largest ``|τ| / strength`` in the direction of the torque's sign."""
    from sitstand.body.strength import torque_bounds

    use = np.zeros_like(tau)
    excess = np.zeros_like(tau)  # N·m beyond the strength (≤ 0 within)
    for c, j in enumerate(HUMAN_JOINTS):
        lower, upper = torque_bounds(j, q[:, c], qd[:, c], scenario.subject)
        use[:, c] = np.where(tau[:, c] >= 0, tau[:, c] / upper, tau[:, c] / lower)
        excess[:, c] = np.maximum(tau[:, c] - upper, lower - tau[:, c])
    i, k = np.unravel_index(int(np.argmax(use)), use.shape)
    # Held to a torque (the NLP's rows are torques over the joint's peak strength), not a
    # ratio: 1e-6 of a small capacity is below what the solver's 1e-6 guarantees.
    ok = bool(excess.max() <= MOMENT_TOL_NM)
    return Check("joint torques within strength", ok, float(use[i, k]), 1.0, _at(t, i),
                 "(|tau|/strength)", True,
                 f"{HUMAN_JOINTS[k]} at {100 * use[i, k]:.1f} % of its strength")


def _assist_checks(scenario: Scenario, t: np.ndarray,
                   signals: dict[str, np.ndarray]) -> list[Check]:
    """A knee exoskeleton's torque within its bound (a spring only extends); a helper's
    force within its bound and its cone about vertical (issue 17)."""
    assist = scenario.assist
    if assist is None:
        return []
    if assist.kind in ("armrests", "grab-bar"):
        return _support_checks(scenario, t, signals)
    if assist.kind == "helper":
        force = signals["helper_force"]
        size = np.hypot(force[:, 0], force[:, 1])
        return [
            _within("helper force (at most force_max_N)", t, size, -np.inf, assist.force_max_N,
                    "N", FORCE_TOL_N),
            _friction("helper force within its cone", t, force[:, 0], force[:, 1],
                      float(np.tan(np.radians(assist.cone_half_angle_deg))), True),
        ]
    low = 0.0 if assist.kind == "knee-spring" else -assist.torque_max_Nm
    return [_within("knee exoskeleton torque (within torque_max_Nm)", t,
                    signals["assist_torque"][:, 0], low, assist.torque_max_Nm, "N·m",
                    MOMENT_TOL_NM)]


def _support_checks(scenario: Scenario, t: np.ndarray,
                    signals: dict[str, np.ndarray]) -> list[Check]:
    """Hands on armrests or a grab bar: the loop closes while the hand is on the support
    (forward kinematics of the hand against the support's point), the hand's force is
    zero off it, pushes (armrests) within the friction cone or stays within its bound
    (grab bar), and shoulder and elbow stay within the arms' strength."""
    assist = scenario.assist
    assert assist is not None
    on = signals["contact"][:, 0] >= 1.0 - 1e-12
    gap = np.hypot(signals["hand_gap"][:, 0], signals["hand_gap"][:, 1])
    gap_on = np.where(on, gap, 0.0)
    i = int(np.argmax(gap_on))
    checks = [Check("hand on the support: loop closure", bool(gap_on[i] <= LENGTH_TOL_M),
                    float(gap_on[i]), LENGTH_TOL_M, _at(t, i), "m", True,
                    "the hand's contact point off the support")]
    force = signals["hand_force"]
    off = np.where(on, 0.0, np.hypot(force[:, 0], force[:, 1]))
    k = int(np.argmax(off))
    checks.append(Check("no hand force off the support", bool(off[k] <= FORCE_TOL_N),
                        float(off[k]), 0.0, _at(t, k), "N", True, ""))
    if assist.kind == "armrests":
        checks.append(_lower("armrest normal force (push only)", t, force[:, 1], 0.0, "N",
                             FORCE_TOL_N))
        checks.append(_within("armrest normal force (at most force_max_N)", t, force[:, 1],
                              -np.inf, assist.force_max_N, "N", FORCE_TOL_N))
        checks.append(_friction("armrest friction", t, force[:, 0], force[:, 1],
                                assist.friction_mu, True))
    else:
        worst = np.max(np.abs(force), axis=1)
        checks.append(_within("grab-bar force (within force_max_N)", t, worst, -np.inf,
                              assist.force_max_N, "N", FORCE_TOL_N))
    use = np.max(np.abs(signals["arm_use"]), axis=1)
    checks.append(_within("shoulder and elbow within the arms' strength", t, use, -np.inf, 1.0,
                          "(|tau|/strength)", RATIO_TOL))
    return checks
