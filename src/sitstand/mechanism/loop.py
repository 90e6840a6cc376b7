"""Closed chains: a serial chain plus loop-closure constraints (thesis section 2.1.2).

A :class:`ClosedChain` is a :class:`~sitstand.mechanism.chain.Chain` whose links are
additionally tied by *cut joints*: a point of a link pinned to a ground point, or to a
point of another link of the chain (a revolute cut joint in the plane). The closure

    η(q) = p_link(q) − p_ground            (or p_link(q) − p_other(q)),   eq 2.3

keeps the components listed in ``axes`` (x, y for a planar loop: a revolute cut joint
about the ground's z axis leaves the rotation free and fixes the two in-plane position
components). For a named split of ``q`` into independent ``θ`` and dependent ``φ``:

* ``J_ηθ = ∂η/∂θ``, ``J_ηφ = ∂η/∂φ`` (m × k and m × m);
* ``φ̇ = J_φθ θ̇`` with ``J_φθ = −J_ηφ⁻¹ J_ηθ`` (eq 2.6);
* ``φ̈ = J_φθ θ̈ − J_ηφ⁻¹ (J̇_ηq q̇)``, from differentiating ``J_ηq q̇ = 0`` once more.

The independent set used to *solve* the loop need not be the *actuated* set (the study
optimises the human's three angles while knee, hip and device are actuated); every
function here takes the split by joint names. ``J_ηφ`` is inverted by a closed form for
m ≤ 3 (:func:`small_solve`) so that the expressions stay cheap inside an optimisation.

Mobility: Grübler's count (planar ``3(N−1) − 2 j``, spatial ``6(N−1) − 5 j₁ − 3 j_s``)
and the rank count ``n − rank J_ηq`` at a pose; :func:`check_actuation` compares the
actuated set with the mobility before anything runs.

Solving the loop (zeroth order) lives in :mod:`sitstand.mechanism.loop_solve`,
singularity measures in :mod:`sitstand.mechanism.singularity`, the shipped mechanisms
(four-bar, human + device six-bar) in :mod:`sitstand.mechanism.human_device`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from sitstand.errors import InputError
from sitstand.mechanism.chain import Chain, parameter_vector, with_parameters
from sitstand.mechanism.kinematics import forward_kinematics

LOOP_PARAMETERS = 6
"""Per loop: the link point (3) and the ground point / other link's point (3)."""


@dataclass(frozen=True)
class LoopClosure:
    """One cut joint: a point of ``link`` held at a ground point or at a point of ``other``.

    Attributes:
        link: name of the joint whose link carries the point.
        point: shape (3,), m, in that link's (joint) frame.
        ground: shape (3,), m: the ground point (if ``other`` is None), or the point in
            the ``other`` link's frame.
        other: name of a second link of the chain, or None for the ground.
        axes: ground-frame components that close (``(0, 1)``: planar revolute cut joint).
        name: a label for messages.
    """

    link: str
    point: Any = field(default_factory=lambda: np.zeros(3))
    ground: Any = field(default_factory=lambda: np.zeros(3))
    other: str | None = None
    axes: tuple[int, ...] = (0, 1)
    name: str = "loop"


@dataclass(frozen=True)
class ClosedChain:
    """A chain with loop closures and an active (actuated) / passive split.

    Attributes:
        chain: the serial chain (the loops cut open).
        loops: the cut joints.
        active: names of the actuated joints (the rest are passive).
        redundant: allow more actuators than degrees of freedom (redundant actuation).
        limits: joint name -> (low, high), rad or m: the range within which the loop may
            close (e.g. the device's stroke); checked after every solve.
        closed_form: name of a closed-form loop solver (``"four-bar"``,
            ``"shoulder-device"``) or None for Newton iteration.
        branch: +1 / −1, the branch of the closed form (assembly mode).
        independent: the joints the closed form (and, by default, the Newton solve)
            takes as given; None means the active set.
        space_fixed_offsets: joint name -> rad added to that joint's absolute angle in the
            space-fixed coordinates (e.g. π/2 on the shoulder, so that q4 is the device's
            direction rather than frame 4's x axis).
    """

    chain: Chain
    loops: tuple[LoopClosure, ...]
    active: tuple[str, ...]
    redundant: bool = False
    limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    closed_form: str | None = None
    branch: int = 1
    independent: tuple[str, ...] | None = None
    space_fixed_offsets: Mapping[str, float] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.chain.name

    @property
    def n(self) -> int:
        """Number of joint variables (the open chain's)."""
        return self.chain.n

    @property
    def m(self) -> int:
        """Number of closure equations."""
        return sum(len(loop.axes) for loop in self.loops)

    @property
    def dof(self) -> int:
        """Mobility by Grübler's count."""
        return grubler_mobility(self)

    @property
    def passive(self) -> tuple[str, ...]:
        return tuple(j for j in self.chain.joint_names if j not in self.active)

    @property
    def independent_set(self) -> tuple[str, ...]:
        return self.independent if self.independent is not None else self.active

    def indices(self, names: Sequence[str]) -> list[int]:
        """Positions of joints in q, by name."""
        return [self.chain.index(name) for name in names]

    def complement(self, names: Sequence[str]) -> tuple[str, ...]:
        """The joints not in ``names``, in chain order."""
        return tuple(j for j in self.chain.joint_names if j not in names)


# --- parameters ----------------------------------------------------------------------


def closed_parameter_vector(closed: ClosedChain) -> np.ndarray:
    """The chain's parameters (see :func:`parameter_vector`), then 6 per loop (point, ground)."""
    values = [parameter_vector(closed.chain)]
    for loop in closed.loops:
        values.append(np.asarray(loop.point, dtype=float).reshape(3))
        values.append(np.asarray(loop.ground, dtype=float).reshape(3))
    return np.concatenate(values)


def with_closed_parameters(closed: ClosedChain, p: Any) -> ClosedChain:
    """A copy whose numbers (chain and loop points) are the entries of ``p``."""
    n_chain = parameter_vector(closed.chain).size
    chain = with_parameters(closed.chain, p[:n_chain] if isinstance(p, np.ndarray) else p)
    loops = []
    k = n_chain
    for loop in closed.loops:
        point = _vec(p, k)
        ground = _vec(p, k + 3)
        loops.append(replace(loop, point=point, ground=ground))
        k += LOOP_PARAMETERS
    return replace(closed, chain=chain, loops=tuple(loops))


def symbolic_closed_copy(closed: ClosedChain, keep_zeros: bool = False
                         ) -> tuple[ClosedChain, Any]:
    """The closed chain with every number a CasADi SX symbol; ``(closed_sym, p)``.

    Pass :func:`closed_parameter_vector` for ``p`` at call time. ``keep_zeros``: entries
    that are exactly zero in ``closed`` stay structural zeros (planar chains have many:
    out-of-plane CoM offsets, products of inertia, gravity's x and z), which roughly
    halves the compiled work; a chain evaluated with such a function must have zeros at
    least there (:func:`zero_pattern_compatible`).
    """
    values = closed_parameter_vector(closed)
    p = ca.SX.sym("p", values.size)
    if keep_zeros:
        used = ca.vertcat(*[0 if values[i] == 0.0 else p[i] for i in range(values.size)])
        return with_closed_parameters(closed, used), p
    return with_closed_parameters(closed, p), p


def zero_pattern_compatible(reference: ClosedChain, other: ClosedChain) -> bool:
    """Whether ``other`` is zero wherever ``reference`` is (same parameter layout)."""
    a, b = closed_parameter_vector(reference), closed_parameter_vector(other)
    return a.shape == b.shape and bool(np.all(b[a == 0.0] == 0.0))


def _vec(p: Any, k: int) -> Any:
    if isinstance(p, np.ndarray):
        return p[k : k + 3].astype(float)
    return ca.vertcat(p[k], p[k + 1], p[k + 2])


# --- closure and its Jacobians -------------------------------------------------------


def loop_points(closed: ClosedChain, q: Any) -> list[tuple[Any, Any]]:
    """Per loop, the ground coordinates (3, 1) of the two points that must coincide."""
    frames = forward_kinematics(closed.chain, q)
    out = []
    for loop in closed.loops:
        a = frames[closed.chain.index(loop.link)].point(loop.point)
        if loop.other is None:
            b = ca.vertcat(*[loop.ground[k] for k in range(3)])
        else:
            b = frames[closed.chain.index(loop.other)].point(loop.ground)
        out.append((a, b))
    return out


def closure(closed: ClosedChain, q: Any) -> Any:
    """η(q), shape (m, 1), m: the closing components of ``p_link − p_ground`` per loop."""
    parts = []
    for loop, (a, b) in zip(closed.loops, loop_points(closed, q)):
        gap = a - b
        parts += [gap[k] for k in loop.axes]
    return ca.vertcat(*parts)


def closure_jacobian(closed: ClosedChain, q: Any) -> Any:
    """J_ηq = ∂η/∂q, shape (m, n); ``q`` must be a CasADi symbol."""
    return ca.jacobian(closure(closed, q), q)


def small_solve(A: Any, B: Any) -> Any:
    """A⁻¹ B for a small square symbolic A: closed forms (adjugate) up to 3 × 3.

    Keeps expression graphs free of symbolic LU/QR factorisations (cheap to evaluate and
    to differentiate inside an optimisation); larger systems fall back to ``ca.solve``.
    """
    k = A.shape[0]
    if k == 0:
        return B
    if k == 1:
        return B / A[0, 0]
    if k == 2:
        det = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
        inv = ca.vertcat(ca.horzcat(A[1, 1], -A[0, 1]), ca.horzcat(-A[1, 0], A[0, 0])) / det
        return inv @ B
    if k == 3:
        return adjugate3(A) @ B / det3(A)
    return ca.solve(A, B)


def det3(A: Any) -> Any:
    return (
        A[0, 0] * (A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1])
        - A[0, 1] * (A[1, 0] * A[2, 2] - A[1, 2] * A[2, 0])
        + A[0, 2] * (A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0])
    )


def adjugate3(A: Any) -> Any:
    def c(i: int, j: int) -> Any:
        r = [k for k in range(3) if k != i]
        s = [k for k in range(3) if k != j]
        minor = A[r[0], s[0]] * A[r[1], s[1]] - A[r[0], s[1]] * A[r[1], s[0]]
        return minor if (i + j) % 2 == 0 else -minor

    return ca.vertcat(*[ca.horzcat(*[c(j, i) for j in range(3)]) for i in range(3)])


def small_det(A: Any) -> Any:
    """det A for a small square symbolic A (closed form up to 3 × 3)."""
    k = A.shape[0]
    if k == 0:
        return 1
    if k == 1:
        return A[0, 0]
    if k == 2:
        return A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    if k == 3:
        return det3(A)
    return ca.det(A)


@dataclass(frozen=True)
class LoopRates:
    """First- and second-order loop kinematics for one split, CasADi expressions.

    Attributes:
        J_phi_theta: (m, k) J_φθ = −J_ηφ⁻¹ J_ηθ.
        J_q_theta: (n, k) J_qθ: identity rows at θ, J_φθ rows at φ (q order), eq 2.27.
        qd: (n, 1) full joint rates from θ̇.
        qdd: (n, 1) full joint accelerations from θ̈ (and θ̇).
        det: det J_ηφ (the Type II measure when θ is the actuated set).
    """

    J_phi_theta: Any
    J_q_theta: Any
    qd: Any
    qdd: Any
    det: Any


def loop_rates(
    closed: ClosedChain, q: Any, theta_dot: Any, theta_ddot: Any, independent: Sequence[str]
) -> LoopRates:
    """φ̇ and φ̈ from θ̇, θ̈ at a closed pose ``q`` (a CasADi symbol of shape (n, 1)).

    ``φ̈ = −J_ηφ⁻¹ (J_ηθ θ̈ + J̇_ηq q̇)`` where the convective term ``J̇_ηq q̇`` is the
    second directional derivative of η along q̇ (computed with q̇ as a free symbol and
    then substituted, so that q̇'s own dependence on q is not differentiated).
    """
    n = closed.n
    ind = closed.indices(independent)
    dep = closed.indices(closed.complement(independent))
    eta = closure(closed, q)
    J = ca.jacobian(eta, q)
    J_t, J_p = J[:, ind], J[:, dep]
    J_pt = -small_solve(J_p, J_t)
    J_qt = _scatter_rows(n, ind, dep, ca.SX.eye(len(ind)), J_pt)
    qd = J_qt @ theta_dot
    v = ca.SX.sym("v", n)
    convective = ca.jtimes(ca.jtimes(eta, q, v), q, v)
    convective = ca.substitute(convective, v, qd)
    phi_dd = -small_solve(J_p, J_t @ theta_ddot + convective)
    qdd = _scatter_rows(n, ind, dep, theta_ddot, phi_dd)
    return LoopRates(J_pt, J_qt, qd, qdd, small_det(J_p))


def _scatter_rows(n: int, ind: list[int], dep: list[int], top: Any, bottom: Any) -> Any:
    """Rows of ``top`` at positions ``ind`` and of ``bottom`` at ``dep`` (n rows)."""
    rows: list[Any] = [None] * n
    for r, i in enumerate(ind):
        rows[i] = top[r, :]
    for r, i in enumerate(dep):
        rows[i] = bottom[r, :]
    return ca.vertcat(*rows)


# --- mobility and actuation ----------------------------------------------------------


def is_planar(closed: ClosedChain) -> bool:
    """All loops close two in-plane components (planar revolute cut joints)."""
    return all(tuple(sorted(loop.axes)) == (0, 1) for loop in closed.loops)


def grubler_mobility(closed: ClosedChain) -> int:
    """Mobility by the Grübler–Kutzbach count.

    Links: the ground and the chain's n links (N = n + 1). Joints: the chain's n
    one-dof joints and one cut joint per loop. Planar (every loop closes x, y):
    ``3(N − 1) − 2 (n + loops)``; otherwise spatial, with each cut a spherical joint
    closing three components: ``6(N − 1) − 5 n − 3 loops`` (loops closing other sets of
    components are counted by the number of components they close).
    """
    n = closed.n
    if is_planar(closed):
        return 3 * n - 2 * (n + len(closed.loops))
    return 6 * n - 5 * n - sum(len(loop.axes) for loop in closed.loops)


def rank_mobility(closed: ClosedChain, q: Any, p: Any | None = None) -> int:
    """``n − rank J_ηq`` at the pose ``q`` (n,), numerically (SVD, relative tolerance 1e-9)."""
    J = closure_jacobian_function(closed)(np.asarray(q, dtype=float), _p(closed, p))
    s = np.linalg.svd(np.asarray(J), compute_uv=False)
    rank = int(np.sum(s > 1e-9 * max(1.0, s.max(initial=0.0))))
    return closed.n - rank


def closure_function(closed: ClosedChain) -> ca.Function:
    """Compiled ``(q (n,), p) -> (eta (m,), J (m, n))``."""
    closed_sym, p = symbolic_closed_copy(closed)
    q = ca.SX.sym("q", closed.n)
    eta = closure(closed_sym, q)
    return ca.Function("closure", [q, p], [eta, ca.jacobian(eta, q)], ["q", "p"], ["eta", "J"])


def closure_jacobian_function(closed: ClosedChain) -> ca.Function:
    closed_sym, p = symbolic_closed_copy(closed)
    q = ca.SX.sym("q", closed.n)
    return ca.Function("closure_jacobian", [q, p], [closure_jacobian(closed_sym, q)])


def _p(closed: ClosedChain, p: Any | None) -> np.ndarray:
    return closed_parameter_vector(closed) if p is None else np.asarray(p, dtype=float)


def check_actuation(closed: ClosedChain, source: str = "model") -> None:
    """Refuse a model whose actuated set does not match its mobility.

    Raises:
        InputError: under-actuated (fewer actuators than degrees of freedom), or
            over-actuated without ``redundant`` (more actuators than degrees of freedom).
    """
    dof = grubler_mobility(closed)
    na = len(closed.active)
    names = ", ".join(closed.active) or "none"
    if dof < 1:
        raise InputError(
            f"{source}: loops: the mechanism has mobility {dof} (Grübler); it cannot move"
        )
    if na < dof:
        raise InputError(
            f"{source}: actuation.active: under-actuated: {na} actuated joint(s) ({names}) "
            f"for mobility {dof}"
        )
    if na > dof and not closed.redundant:
        raise InputError(
            f"{source}: actuation.active: over-actuated: {na} actuated joints ({names}) for "
            f"mobility {dof}; set actuation.redundant = true for redundant actuation"
        )


def validate_closed(closed: ClosedChain, source: str = "model") -> None:
    """Check names, axes, limits and actuation of a closed chain (InputError naming the field)."""
    names = set(closed.chain.joint_names)
    if not closed.loops:
        raise InputError(f"{source}: loops: a closed chain needs at least one [[loops]] entry")
    for i, loop in enumerate(closed.loops):
        where = f"{source}: loops[{i}]"
        if loop.link not in names:
            raise InputError(f"{where}.link: no joint named {loop.link!r}")
        if loop.other is not None and loop.other not in names:
            raise InputError(f"{where}.other: no joint named {loop.other!r}")
        if not loop.axes or len(set(loop.axes)) != len(loop.axes) or any(
            a not in (0, 1, 2) for a in loop.axes
        ):
            raise InputError(f"{where}.axes: must be distinct components among 0, 1, 2")
        for key in ("point", "ground"):
            v = np.asarray(getattr(loop, key), dtype=float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                raise InputError(f"{where}.{key}: must be 3 finite numbers")
    seen: set[str] = set()
    for name in closed.active:
        if name not in names:
            raise InputError(f"{source}: actuation.active: no joint named {name!r}")
        if name in seen:
            raise InputError(f"{source}: actuation.active: {name!r} listed twice")
        seen.add(name)
    for name, (lo, hi) in closed.limits.items():
        if name not in names:
            raise InputError(f"{source}: loops.limits: no joint named {name!r}")
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise InputError(f"{source}: loops.limits.{name}: need finite low < high")
    if closed.independent is not None:
        for name in closed.independent:
            if name not in names:
                raise InputError(f"{source}: loops.independent: no joint named {name!r}")
        if len(closed.independent) != grubler_mobility(closed):
            raise InputError(
                f"{source}: loops.independent: {len(closed.independent)} joints for mobility "
                f"{grubler_mobility(closed)}"
            )
    if closed.branch not in (1, -1):
        raise InputError(f"{source}: loops.branch: must be 1 or -1")
    check_actuation(closed, source)


# --- from model-file tables ----------------------------------------------------------

LOOP_KEYS = {
    "name", "link", "point", "ground", "other", "other_point", "axes", "closed_form",
    "branch", "limits", "independent", "space_fixed_offsets",
}
ACTUATION_KEYS = {"active", "redundant"}


def closed_chain_from_tables(chain: Chain, extra: Mapping[str, Any], source: str) -> ClosedChain:
    """Build a :class:`ClosedChain` from a model file's ``[[loops]]`` and ``[actuation]``.

    ``[[loops]]`` keys: ``link``, ``point`` (m, link frame), ``ground`` (m, ground frame) or
    ``other`` + ``other_point`` (a point of another link), ``axes`` (default [0, 1]),
    ``name``; mechanism-wide keys may sit in any loop entry: ``closed_form``, ``branch``,
    ``independent`` (list of joints), ``limits`` (table joint -> [low, high], rad or m),
    ``space_fixed_offsets`` (table joint -> rad). ``[actuation]``: ``active`` (list of
    joints), ``redundant`` (bool, default false).
    """
    rows = extra.get("loops")
    if not isinstance(rows, list) or not rows:
        raise InputError(f"{source}: loops: must be a list of [[loops]] tables")
    loops = []
    options: dict[str, Any] = {}
    limits: dict[str, tuple[float, float]] = {}
    offsets: dict[str, float] = {}
    for i, row in enumerate(rows):
        where = f"{source}: loops[{i}]"
        if not isinstance(row, dict):
            raise InputError(f"{where}: must be a table")
        unknown = sorted(set(row) - LOOP_KEYS)
        if unknown:
            allowed = ", ".join(sorted(LOOP_KEYS))
            raise InputError(f"{where}: unknown key {unknown[0]!r} (allowed: {allowed})")
        link = row.get("link")
        if not isinstance(link, str):
            raise InputError(f"{where}.link: missing or not a joint name")
        other = row.get("other")
        if other is not None and not isinstance(other, str):
            raise InputError(f"{where}.other: must be a joint name")
        if other is not None and "ground" in row:
            raise InputError(f"{where}: give either ground or other + other_point, not both")
        target_key = "other_point" if other is not None else "ground"
        point = _vector3(row.get("point", [0.0, 0.0, 0.0]), f"{where}.point")
        if target_key not in row:
            raise InputError(f"{where}.{target_key}: missing")
        target = _vector3(row[target_key], f"{where}.{target_key}")
        axes = row.get("axes", [0, 1])
        if not isinstance(axes, list) or not all(isinstance(a, int) for a in axes):
            raise InputError(f"{where}.axes: must be a list of component indices (0, 1, 2)")
        loops.append(
            LoopClosure(link=link, point=point, ground=target, other=other, axes=tuple(axes),
                        name=str(row.get("name", f"loop{i}")))
        )
        for key in ("closed_form", "branch", "independent"):
            if key in row:
                options[key] = row[key]
        for name, rng in dict(row.get("limits", {})).items():
            if not (isinstance(rng, list) and len(rng) == 2):
                raise InputError(f"{where}.limits.{name}: must be [low, high]")
            key = f"{where}.limits.{name}"
            limits[name] = (_num(rng[0], key), _num(rng[1], key))
        for name, value in dict(row.get("space_fixed_offsets", {})).items():
            offsets[name] = _num(value, f"{where}.space_fixed_offsets.{name}")
    actuation = extra.get("actuation")
    if not isinstance(actuation, dict):
        raise InputError(f"{source}: actuation: missing [actuation] table (active = [...])")
    unknown = sorted(set(actuation) - ACTUATION_KEYS)
    if unknown:
        raise InputError(f"{source}: actuation: unknown key {unknown[0]!r}")
    active = actuation.get("active")
    if not isinstance(active, list) or not all(isinstance(a, str) for a in active):
        raise InputError(f"{source}: actuation.active: must be a list of joint names")
    redundant = actuation.get("redundant", False)
    if not isinstance(redundant, bool):
        raise InputError(f"{source}: actuation.redundant: must be true or false")
    closed_form = options.get("closed_form")
    if closed_form is not None and not isinstance(closed_form, str):
        raise InputError(f"{source}: loops.closed_form: must be a string")
    independent = options.get("independent")
    if independent is not None:
        if not isinstance(independent, list) or not all(isinstance(a, str) for a in independent):
            raise InputError(f"{source}: loops.independent: must be a list of joint names")
        independent = tuple(independent)
    branch = options.get("branch", 1)
    if branch not in (1, -1):
        raise InputError(f"{source}: loops.branch: must be 1 or -1")
    closed = ClosedChain(
        chain=chain, loops=tuple(loops), active=tuple(active), redundant=redundant,
        limits=limits, closed_form=closed_form, branch=int(branch), independent=independent,
        space_fixed_offsets=offsets,
    )
    validate_closed(closed, source)
    return closed


def _num(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _vector3(value: Any, where: str) -> np.ndarray:
    if not isinstance(value, list) or len(value) != 3:
        raise InputError(f"{where}: must be a list of 3 numbers")
    return np.array([_num(v, where) for v in value])


def format_pose(closed: ClosedChain, q: Any, names: Sequence[str] | None = None) -> str:
    """``ankle=63.0°, knee=110.0°, device=1.200 m`` for messages (q of shape (n,))."""
    q = np.asarray(q, dtype=float).reshape(-1)
    chosen = closed.chain.joint_names if names is None else names
    parts = []
    for name in chosen:
        i = closed.chain.index(name)
        if closed.chain.joints[i].is_revolute:
            parts.append(f"{name}={math.degrees(q[i]):.2f}°")
        else:
            parts.append(f"{name}={q[i]:.4f} m")
    return ", ".join(parts)


