"""Wiring a scenario's mechanism into the optimiser: the per-sample signals function.

The optimiser (:mod:`sitstand.optimize`) knows nothing of humans or devices; it takes a
CasADi function of the trajectory's coordinates — here always the human's three angles
θ = (θ1 ankle, θ2 knee, θ3 hip) — to named signals. This module builds that function.

**Unaided** (the open 3R chain, thesis Table 3.1): Newton–Euler on the chain.

**Aided** (the six-bar of Table 4.1): the human pose fixes the device's length d5 and
shoulder angle θ4 in closed form (the tip is pinned to its ground point), and their rates
follow by exact differentiation of that closed form. The loop is cut open at the tip and
the tip's ground force λ is found from the joints whose generalised force is *known*
(method (c) of the study, :func:`sitstand.dynamics.constrained.cut_open_newton_euler`):

* device as an actuator (``push`` / ``free``; actuated knee, hip, device): the passive
  ankle and shoulder carry no torque → a 2×2 system in λ, singular when the ankle, the
  shoulder and the tip line up (Type II; ``det`` below);
* device as a spring (``spring``; actuated ankle, knee, hip): the shoulder carries no
  torque and the device joint carries the spring's push ``k (L0 − d5)`` → a 2×2 system
  that is singular only at d5 = 0.

The design variables of a co-design (spring stiffness, free length, the tip's
ground point) enter through the input ``z``; the subject's and device's numbers through
``p`` (NLP parameters: a new subject re-solves without rebuilding).

Signals (column vectors):

``tau``            torques of ``effort_joints`` (the criterion's signal), N·m
``tau_human``      generalised forces at ankle, knee, hip (0 where passive), N·m
``torque_use``     tau_human over each joint's torque capacity (a parameter), 1
``strength_margin`` with ``[limits] capacity``: ((cap₊ − τ) for ankle, knee, hip, then
                   (cap₋ + τ)) over each joint's peak isometric strength: ≥ 0 for all =
                   within the subject's strength (:mod:`sitstand.body.strength`), 1
``grf``            ground force on the feet (x, y), N (ankle reaction + feet weight)
``ground_moment``  the ground's moment on the feet about the floor point below the
                   ankle, N·m (the ankle reaction's, the feet's weight's, and the
                   horizontal force's lever of the ankle's height; CoP x = this / grf_y,
                   :mod:`sitstand.dynamics.ground`)
``cop_margin``     (M + heel·F_y, toe·F_y − M), N·m: both ≥ 0 iff the centre of pressure
                   lies between heel and toe (with F_y ≥ 0), written without the division
``com``            centre of mass of the links (x, y), m
and, with the device:
``device_force``   push along the device (its prismatic joint's generalised force), N
``tip``            ground force on the device's tip (x, y), N
``device_length``  d5, shoulder to tip, m
``det``            the determinant of the λ system (Type II measure: 0 at a singularity)
``q_full``, ``qd_full``, ``qdd_full``  all five joint variables and rates (rad, m)
"""

from __future__ import annotations

from dataclasses import dataclass, fields, is_dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from sitstand.body.human import Subject, ThreeLinkBody, human_chain, three_link_body
from sitstand.body.strength import (
    COEFFICIENTS_PER_JOINT,
    capacity_coefficients,
    capacity_from_coefficients,
    strength_scale,
)
from sitstand.dynamics.constrained import cut_open_newton_euler
from sitstand.dynamics.newton_euler import rnea
from sitstand.errors import InputError
from sitstand.mechanism.chain import parameter_vector, symbolic_copy
from sitstand.mechanism.human_device import DeviceParts, human_device_loop
from sitstand.mechanism.kinematics import centre_of_mass, numeric_frames
from sitstand.mechanism.loop import (
    ClosedChain,
    closed_parameter_vector,
    closure,
    symbolic_closed_copy,
)
from sitstand.mechanism.loop_solve import closed_form_expression
from sitstand.optimize import (
    DesignVariable,
    SignalConstraint,
    friction_cone,
    signal_bound,
    torque_limits,
    window,
)
from sitstand.scenarios.arm_support import (
    support_constraints,
    support_design,
    support_parameters,
    support_signals,
    uses_arms,
)
from sitstand.scenarios.assist import (
    assist_constraints,
    assist_design,
    helper_forces,
    knee_assist,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS, Boundary, Scenario

_NO_BOUNDARY = Boundary(*(np.zeros(3) for _ in range(4)))


@dataclass(frozen=True)
class ScenarioModel:
    """What the optimiser needs from a scenario, and what post-processing needs back.

    Attributes:
        signals: per-sample CasADi function (q, qd, qdd, p[, z]) -> named signals.
        parameters: values of ``p`` for this scenario's subject and device.
        fixed: mask of ``p`` entries that are structural (exact zeros of a planar chain).
        design: co-design variables (input ``z``), possibly empty.
        constraints: the scenario's signal constraints.
        body: the subject's lumped segments.
        closed: the six-bar (None without the device).
        actuated: the actuated joints.
        closure: with the device, (q_full (5,), p[, z]) -> η (2,), m: the loop's closure
            error, for the validity audit (the closed form closes it by construction; this
            recomputes it from the chain's forward kinematics).
    """

    signals: ca.Function
    parameters: np.ndarray
    fixed: np.ndarray
    design: tuple[DesignVariable, ...]
    constraints: tuple[Any, ...]
    body: ThreeLinkBody
    closed: ClosedChain | None
    actuated: tuple[str, ...]
    closure: ca.Function | None = None


def device_parts(scenario: Scenario) -> DeviceParts:
    assert scenario.device is not None
    return DeviceParts(
        sleeve_mass_kg=scenario.device.sleeve_mass_kg, rod_mass_kg=scenario.device.rod_mass_kg
    )


def scenario_model(scenario: Scenario) -> ScenarioModel:
    """Build the signals function, parameters and constraints of a scenario."""
    body = three_link_body(scenario.subject)
    if uses_arms(scenario.assist):  # hands on armrests or a grab bar (issue 17)
        assert scenario.assist is not None
        signals, values = support_signals(scenario)
        closed = None
        design: tuple[DesignVariable, ...] = support_design(scenario.assist,
                                                            scenario.duration_s)
        closure_fn = None
    elif scenario.model == "human":
        signals, values = _unaided_signals(scenario, body)
        closed = None
        design = assist_design(scenario.assist)
        closure_fn = None
    else:
        check_reach(scenario, body)
        signals, values, closed, design, closure_fn = _aided_signals(scenario, body)
    constraints = _constraints(scenario, closed)
    # Exact zeros of the planar chain (twists, off-axis inertia, gravity's x and z) are
    # structure and are baked into the graph; the subject's numbers, the feet, the spring,
    # the torque capacities and the device's ground point stay parameters.
    fixed = values == 0.0
    n_numbers = (
        parameter_vector(human_chain(body)).size
        if closed is None
        else (closed_parameter_vector(closed).size)
    )
    fixed[n_numbers:] = False
    if closed is not None:
        fixed[parameter_vector(closed.chain).size + 3] = False  # the ground point's x
    return ScenarioModel(
        signals=signals,
        parameters=values,
        fixed=fixed,
        design=design,
        constraints=tuple(constraints),
        body=body,
        closed=closed,
        actuated=scenario.actuated,
        closure=closure_fn,
    )


def cop_window(scenario: Scenario, body: ThreeLinkBody | None = None) -> tuple[float, float]:
    """The centre of pressure's window (x from the ankle, m; heel negative): the scenario's
    ``cop_x_window_m``, or the subject's foot from heel to toe."""
    if scenario.cop_x_window_m is not None:
        return scenario.cop_x_window_m
    foot = (body or three_link_body(scenario.subject)).foot
    return (-foot.heel_m, foot.toe_m)


def parameters_for(scenario: Scenario) -> np.ndarray:
    """The ``p`` values of a scenario: the chain's (or the six-bar's) numbers, the feet
    (mass, centre of mass x, ankle height, the CoP window's heel and toe distances), a
    fixed spring stiffness, the torque capacity of ankle, knee and hip (1 N·m where a
    joint has no limit: its ``torque_use`` signal is then not constrained) and the
    strength surfaces of ankle, knee and hip
    (:func:`sitstand.body.strength.capacity_coefficients`, 36 numbers a joint; always
    there, so that a problem with ``[limits] capacity`` and its relaxation without the
    strength rows take the same numbers; unused without)."""
    body = three_link_body(scenario.subject)
    caps = [scenario.limits.torque_max.get(j, 1.0) for j in HUMAN_JOINTS]
    spring: list[float] = []
    arm_numbers: list[float] = []
    if uses_arms(scenario.assist):  # the five-link chain; the support's numbers at the end
        numbers, arm_numbers = support_parameters(scenario)
    elif scenario.model == "human":
        numbers = parameter_vector(human_chain(body))
    else:
        numbers = closed_parameter_vector(closed_chain(scenario, body))
        device = scenario.device
        if device is not None and device.force == "spring":  # the fixed ones, in this order
            spring = [v for v in (device.stiffness_N_m, device.free_length_m) if v is not None]
    lo, hi = cop_window(scenario, body)
    foot = body.foot
    feet = [body.feet_mass_kg, foot.com_x_m, foot.ankle_height_m, -lo, hi]
    strength = [capacity_coefficients(j, scenario.subject) for j in HUMAN_JOINTS]
    # a helper's lift is timed over the (fixed) duration
    timing = [scenario.duration_s] if scenario.assist and scenario.assist.kind == "helper" else []
    return np.concatenate([numbers, feet, spring, caps, *strength, timing, arm_numbers])


def _strength_signal(scenario: Scenario, q: Any, qd: Any, tau_human: Any) -> tuple[Any, Any]:
    """``(strength_margin (6,), its parameter symbols)`` with ``[limits] capacity``, else
    ``(None, the symbols)`` (unused parameters).

    The margins are ``(cap₊ − τ, cap₋ + τ) / S`` for ankle, knee, hip (S: the joint's
    largest isometric strength, a number of the subject): ≥ 0 for both = within strength.
    Written without dividing by the capacity: where a capacity sits at its floor (the
    hip's flexors when seated) τ / cap would have derivatives a hundred times the rest
    and IPOPT took hundreds of iterations. Smooth (the capacities are C² in θ̇ and C^∞ in
    θ), so IPOPT's derivatives stay exact."""
    symbols = [ca.SX.sym(f"strength_{j}", COEFFICIENTS_PER_JOINT) for j in HUMAN_JOINTS]
    if not scenario.limits.capacity:
        return None, symbols
    pos, neg = [], []
    for i, j in enumerate(HUMAN_JOINTS):
        up, down = capacity_from_coefficients(j, q[i], qd[i], symbols[i])
        scale = strength_scale(symbols[i])
        pos.append((up - tau_human[i]) / scale)
        neg.append((down + tau_human[i]) / scale)
    return ca.vertcat(*pos, *neg), symbols


def _feet_signals(forces0: Any, moments0: Any, g: Any) -> tuple[Any, Any, Any, list[Any]]:
    """Ground force, moment about the floor below the ankle and CoP margin rows on the
    feet, from the ankle's Newton–Euler reaction (see :mod:`sitstand.dynamics.ground`).

    Returns ``(grf (2,), ground_moment, cop_margin (2,), feet parameter symbols)``.
    """
    mass, com_x, height, heel, toe = (
        ca.SX.sym(k) for k in ("feet_mass", "feet_com_x", "ankle_height", "heel", "toe")
    )
    grf = forces0[:2] - mass * g[:2]
    weight = -mass * g[1]
    moment = moments0[2] + com_x * weight - height * grf[0]
    margin = ca.vertcat(moment + heel * grf[1], toe * grf[1] - moment)
    return grf, moment, margin, [mass, com_x, height, heel, toe]


def structure_key(scenario: Scenario) -> str:
    """What fixes a built problem: scenarios with equal keys re-solve one build.

    The subject, the boundary values, a fixed duration, the torque capacities' values, a
    fixed ground point, stiffness or free length of the device, the centre of pressure's window, the
    seed, the number of starts and the solver are parameters; all else is structure.
    """
    device = scenario.device
    if device is not None and device.ground_x_range_m is None:
        device = replace(device, ground_x_m=0.0)
    if device is not None and device.stiffness_N_m is not None:
        device = replace(device, stiffness_N_m=0.0)
    if device is not None and device.free_length_m is not None:
        device = replace(device, free_length_m=0.0)
    canonical = replace(
        scenario,
        name="",
        source_text="",
        subject=Subject(),
        boundary=_NO_BOUNDARY,
        device=device,
        starts=0,
        seed=0,
        limits=replace(scenario.limits, torque_max={k: 0.0 for k in scenario.limits.torque_max}),
        cop_x_window_m=None,
        design_goal="min-effort",  # what `design` does with the scenario, not its problem
        solver="auto",  # how it is solved, not what
        # a fixed duration is a number of every solve; a free one's bounds are structure
        duration_s=0.0 if scenario.duration_range_s is None else scenario.duration_s,
    )
    return repr(_plain(canonical))


def _plain(value: Any) -> Any:
    """``value`` as nested tuples of Python scalars, exactly (the key's content).

    Not ``repr`` of the dataclasses: NumPy's array printing took 0.4 ms of a 3.4 ms
    unaided re-solve, and it prints 8 significant digits, so that arrays differing in
    the ninth had one key.
    """
    if is_dataclass(value) and not isinstance(value, type):
        return (type(value).__name__,
                tuple((f.name, _plain(getattr(value, f.name))) for f in fields(value)
                      if f.repr))  # as repr: caches and derived fields are not content
    if isinstance(value, np.ndarray):
        return ("ndarray", value.dtype.str, value.shape, tuple(value.ravel().tolist()))
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return ("dict", tuple((k, _plain(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(_plain(v) for v in value))
    return value


def _unaided_signals(scenario: Scenario, body: ThreeLinkBody) -> tuple[ca.Function, np.ndarray]:
    chain = human_chain(body)
    chain_sym, p_chain = symbolic_copy(chain)
    q, qd, qdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    # Assistance without a loop (issue 17, :mod:`sitstand.scenarios.assist`): a helper's
    # lift is an external force on the HAT, a knee exoskeleton a torque at the knee.
    assist = scenario.assist
    n_z = len(assist_design(assist))
    z = ca.SX.sym("z", n_z)
    t, duration = ca.SX.sym("t"), ca.SX.sym("duration")
    extra_in: list[Any] = [z] if n_z else []
    extra_names = ["z"] if n_z else []
    p_timing: list[Any] = []
    external: list[Any] = []
    assist_out: list[Any] = []
    assist_names: list[str] = []
    if assist is not None and assist.kind == "helper":
        external, force = helper_forces(assist, z, t, duration)
        extra_in.append(t)
        extra_names.append("t")
        p_timing.append(duration)
        assist_out, assist_names = [force], ["helper_force"]
    result = rnea(chain_sym, q, qd, qdd, external)
    tau = result.tau
    if assist is not None and assist.kind != "helper":
        extension = knee_assist(assist, q, tau, z)
        tau = tau + ca.vertcat(0, extension, 0)  # the person's share (θ2 is flexion)
        assist_out, assist_names = [extension], ["assist_torque"]
    g = ca.vertcat(*[chain_sym.gravity[k] for k in range(3)])
    grf, moment, margin, p_feet = _feet_signals(result.forces[0], result.moments[0], g)
    effort = [HUMAN_JOINTS.index(j) for j in scenario.effort_joints]
    tau_human = tau * ca.DM([1.0 if j in scenario.actuated else 0.0 for j in HUMAN_JOINTS])
    caps = ca.SX.sym("torque_capacity", 3)
    use, p_strength = _strength_signal(scenario, q, qd, tau_human)
    outputs = [tau[effort], tau_human, tau_human / caps, grf, moment, margin,
               centre_of_mass(chain_sym, q)[:2], *assist_out]
    names = ["tau", "tau_human", "torque_use", "grf", "ground_moment", "cop_margin", "com",
             *assist_names]
    if use is not None:
        outputs.append(use)
        names.append("strength_margin")
    function = ca.Function(
        "unaided_signals",
        [q, qd, qdd, ca.vertcat(p_chain, *p_feet, caps, *p_strength, *p_timing), *extra_in],
        outputs,
        ["q", "qd", "qdd", "p", *extra_names],
        names,
    )
    return function, parameters_for(scenario)


def check_reach(scenario: Scenario, body: ThreeLinkBody) -> None:
    """Refuse, before anything is built, a device that cannot reach its ground point from
    the start or end pose (the loop could not close there).

    Raises:
        InputError: naming the pose and the device's reachable range.
    """
    device = scenario.device
    assert device is not None
    parts = device_parts(scenario)
    chain = human_chain(body)
    grounds = device.ground_x_range_m or (device.ground_x_m, device.ground_x_m)
    for label, q in (
        ("q_start_deg", scenario.boundary.q_start),
        ("q_end_deg", scenario.boundary.q_end),
    ):
        shoulder = numeric_frames(chain, q)[-1].p[:2]
        lengths = [float(np.hypot(x - shoulder[0], shoulder[1])) for x in grounds]
        if max(lengths) < parts.min_length_m or min(lengths) > parts.max_length_m:
            raise InputError(
                f"{scenario.name}: boundary.{label}: the device cannot reach its ground point "
                f"from this pose (needs {min(lengths):.3f} m; its length range is "
                f"{parts.min_length_m}-{parts.max_length_m} m)"
            )


def closed_chain(scenario: Scenario, body: ThreeLinkBody) -> ClosedChain:
    """The six-bar of a scenario: the spring is no actuator, so in spring mode the device
    joint is passive (its generalised force is the spring's)."""
    device = scenario.device
    assert device is not None
    if device.force == "spring":
        active = tuple(j for j in scenario.actuated if j != "device")
    else:
        active = scenario.actuated
    return human_device_loop(
        body, device.ground_x_m, device_parts(scenario), active=active, redundant=False
    )


def _aided_signals(
    scenario: Scenario, body: ThreeLinkBody
) -> tuple[ca.Function, np.ndarray, ClosedChain, tuple[DesignVariable, ...], ca.Function]:
    device = scenario.device
    assert device is not None
    closed = closed_chain(scenario, body)
    closed_sym, p_closed = symbolic_closed_copy(closed)

    design: list[DesignVariable] = []
    z_parts: list[Any] = []
    p_spring: list[Any] = []
    if device.force == "spring":
        stiffness = ca.SX.sym("stiffness")
        free_length = ca.SX.sym("free_length")
        if device.stiffness_N_m is None:
            lo, hi = device.stiffness_range_N_m
            design.append(DesignVariable("stiffness_N_m", lo, hi, initial=0.25 * (lo + hi)))
            z_parts.append(stiffness)
        else:
            p_spring.append(stiffness)
        if device.free_length_m is None:
            lo, hi = device.free_length_range_m
            design.append(DesignVariable("free_length_m", lo, hi))
            z_parts.append(free_length)
        else:
            p_spring.append(free_length)
    if device.ground_x_range_m is not None:
        ground_x = ca.SX.sym("ground_x")
        lo, hi = device.ground_x_range_m
        design.append(DesignVariable("ground_x_m", lo, hi, initial=device.ground_x_m))
        z_parts.append(ground_x)
        loop = closed_sym.loops[0]
        moved = replace(loop, ground=ca.vertcat(ground_x, loop.ground[1], loop.ground[2]))
        closed_sym = replace(closed_sym, loops=(moved,))

    th, thd, thdd = (ca.SX.sym(k, 3) for k in ("q", "qd", "qdd"))
    q = closed_form_expression(closed_sym, th).q
    qd = ca.jtimes(q, th, thd)
    qdd = ca.jtimes(q, th, thdd) + ca.jtimes(qd, th, thd)
    length = q[4]
    if device.force == "spring":
        push = stiffness * (free_length - length)
        applied = ca.vertcat(0, 0, 0, 0, push)
    else:
        applied = ca.SX.zeros(5)
    terms, ne = cut_open_newton_euler(closed_sym, q, qd, qdd, applied)
    names = closed.chain.joint_names
    tau_all = ne.tau - applied  # every joint's actuator force (0 where passive)
    device_force = ne.tau[4] if device.force != "spring" else push
    g = ca.vertcat(*[closed_sym.chain.gravity[k] for k in range(3)])
    grf, moment, margin, p_feet = _feet_signals(ne.forces[0], ne.moments[0], g)
    effort = [names.index(j) for j in scenario.effort_joints]
    human_mask = ca.DM([1.0 if j in closed.active else 0.0 for j in HUMAN_JOINTS])
    # Centre of mass of the human's three links (the device's parts are light and are
    # not part of "the body" whose window the study bounded).
    com = centre_of_mass(closed_sym.chain, q, links=list(HUMAN_JOINTS))[:2]
    caps = ca.SX.sym("torque_capacity", 3)
    tau_human = tau_all[:3] * human_mask
    use, p_strength = _strength_signal(scenario, th, thd, tau_human)
    inputs = [th, thd, thdd, ca.vertcat(p_closed, *p_feet, *p_spring, caps, *p_strength)]
    input_names = ["q", "qd", "qdd", "p"]
    if z_parts:
        inputs.append(ca.vertcat(*z_parts))
        input_names.append("z")
    extra_out, extra_names = ([use], ["strength_margin"]) if use is not None else ([], [])
    function = ca.Function(
        "aided_signals",
        inputs,
        [
            tau_all[effort],
            tau_human,
            tau_human / caps,
            grf,
            moment,
            margin,
            com,
            device_force,
            terms.lam[:2],
            length,
            terms.det,
            q,
            qd,
            qdd,
            *extra_out,
        ],
        input_names,
        [
            "tau",
            "tau_human",
            "torque_use",
            "grf",
            "ground_moment",
            "cop_margin",
            "com",
            "device_force",
            "tip",
            "device_length",
            "det",
            "q_full",
            "qd_full",
            "qdd_full",
            *extra_names,
        ],
    )
    q_full = ca.SX.sym("q_full", 5)
    closure_fn = ca.Function(
        "loop_closure", [q_full, *inputs[3:]], [closure(closed_sym, q_full)],
        ["q_full", *input_names[3:]], ["eta"],
    )
    return function, parameters_for(scenario), closed, tuple(design), closure_fn


def feet_contact_constraints(scenario: Scenario) -> list[SignalConstraint]:
    """The feet's contact rows (``feet = "contact"``): the feet push (F_y ≥ the
    scenario's minimum, at least 0), the centre of pressure stays between heel and toe,
    and the floor's friction holds them."""
    grf_min = max(0.0, scenario.feet_grf_y_min_N or 0.0)
    return [
        *signal_bound("grf", 1, lower=grf_min, label="feet vertical GRF"),
        SignalConstraint("feet centre of pressure in the foot",
                         lambda s: s["cop_margin"], 0.0, np.inf),
        *friction_cone("grf", 0, 1, scenario.feet_friction_mu, label="feet friction cone"),
    ]


def _constraints(scenario: Scenario, closed: ClosedChain | None) -> list[Any]:
    out: list[Any] = [*assist_constraints(scenario), *support_constraints(scenario)]
    if scenario.limits.torque_max:
        # |tau / capacity| <= 1 with the capacity an NLP parameter: a weaker or stronger
        # joint re-solves the same build.
        limited = [j in scenario.limits.torque_max for j in HUMAN_JOINTS]
        out += torque_limits(
            lower=[-1.0 if on else None for on in limited],
            upper=[1.0 if on else None for on in limited],
            signal="torque_use",
            names=HUMAN_JOINTS,
        )
    if scenario.limits.capacity:
        # Within the person's strength, in both directions of every joint.
        out.append(SignalConstraint("joint torques within strength",
                                    lambda s: s["strength_margin"], 0.0, np.inf))
    if scenario.feet == "contact":
        out += feet_contact_constraints(scenario)
    elif scenario.feet_grf_y_min_N is not None:
        out += signal_bound("grf", 1, lower=scenario.feet_grf_y_min_N, label="feet vertical GRF")
    if scenario.com_x_window_m is not None:
        lo, hi = scenario.com_x_window_m
        out += window("com", 0, lo, hi, label="horizontal centre of mass")
    device = scenario.device
    if device is not None and closed is not None:
        lo, hi = closed.limits["device"]
        out += window("device_length", 0, lo, hi, label="device stroke")
        if device.force in ("push", "spring"):
            out += signal_bound(
                "device_force",
                0,
                lower=0.0,
                upper=device.force_max_N,
                label="device push (compression only)",
            )
            out += friction_cone("tip", 0, 1, device.friction_mu, label="device tip friction cone")
    return out
