"""Closed-form M(q), C(q, q̇), G(q) with SymPy, and a SymPy Newton–Euler to check them.

The study verified its Lagrangian and Newton–Euler formulations "with each other in
closed form"; this module does the same, independently of the CasADi code:

* :func:`symbolic_parameters` turns a chain's numbers into named symbols (``l1`` for a
  link length ``a``, ``m1``, ``cx1`` …, ``I1zz`` …, ``g``); entries that are zero stay
  structural zeros, and twists that are multiples of π/2 stay exact;
* :func:`lagrangian` builds M from link Jacobians, C from Christoffel symbols and G from
  the potential energy (planar or spatial, revolute or prismatic joints);
* :func:`newton_euler` is the recursive Newton–Euler (Craig) on the same symbols;
* ``sitstand derive --model NAME [--latex]`` prints the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import sympy as sp

from sitstand.mechanism.chain import Chain


@dataclass
class SymbolicChain:
    """A chain's structure with SymPy numbers.

    Attributes:
        rows: per joint ``(revolute, alpha, a, d, theta)`` SymPy expressions.
        links: per joint ``(m, com (3×1 Matrix), inertia (3×3 Matrix))``.
        gravity: 3×1 Matrix.
        values: every symbol -> its number in the chain.
        q, qd, qdd: joint symbol vectors (n×1).
    """

    names: tuple[str, ...]
    rows: list[tuple[bool, Any, Any, Any, Any]]
    links: list[tuple[Any, sp.Matrix, sp.Matrix]]
    gravity: sp.Matrix
    values: dict[sp.Symbol, float] = field(default_factory=dict)
    q: sp.Matrix = field(default_factory=lambda: sp.Matrix([]))
    qd: sp.Matrix = field(default_factory=lambda: sp.Matrix([]))
    qdd: sp.Matrix = field(default_factory=lambda: sp.Matrix([]))


def _exact_angle(x: float) -> Any:
    for k in range(-4, 5):
        if abs(x - k * math.pi / 2) < 1e-12:
            return k * sp.pi / 2
    return None


def symbolic_parameters(chain: Chain) -> SymbolicChain:
    """Named symbols for a numeric chain (zeros structural, right-angle twists exact)."""
    values: dict[sp.Symbol, float] = {}

    def sym(name: str, value: float, positive: bool = False) -> Any:
        if value == 0.0:
            return sp.Integer(0)
        s = sp.Symbol(name, positive=positive, real=True)
        values[s] = float(value)
        return s

    rows, links = [], []
    n = chain.n
    for i, j in enumerate(chain.joints, start=1):
        alpha = _exact_angle(float(j.alpha))
        if alpha is None:
            alpha = sym(f"alpha{i - 1}", float(j.alpha))
        theta = _exact_angle(float(j.theta))
        if theta is None:
            theta = sym(f"theta0_{i}", float(j.theta))
        a = sym(f"l{i - 1}", float(j.a), positive=True)
        d = sym(f"d0_{i}", float(j.d))
        rows.append((j.is_revolute, alpha, a, d, theta))
        com = np.asarray(j.link.com, dtype=float)
        inertia = np.asarray(j.link.inertia, dtype=float)
        c = sp.Matrix([sym(f"c{ax}{i}", com[k]) for k, ax in enumerate("xyz")])
        names = [["xx", "xy", "xz"], ["xy", "yy", "yz"], ["xz", "yz", "zz"]]
        entries = [[sym(f"I{i}{names[r][s]}", inertia[r, s], positive=r == s) for s in range(3)]
                   for r in range(3)]
        I = sp.Matrix(entries)
        links.append((sym(f"m{i}", float(j.link.mass), positive=True), c, I))
    g = np.asarray(chain.gravity, dtype=float)
    if g[0] == 0 and g[2] == 0 and g[1] < 0:
        gs = sp.Symbol("g", positive=True)
        values[gs] = float(-g[1])
        gravity = sp.Matrix([0, -gs, 0])
    else:
        gravity = sp.Matrix([sym(f"g{ax}", g[k]) for k, ax in enumerate("xyz")])
    q = sp.Matrix(sp.symbols(f"q1:{n + 1}", real=True))
    qd = sp.Matrix(sp.symbols(f"qd1:{n + 1}", real=True))
    qdd = sp.Matrix(sp.symbols(f"qdd1:{n + 1}", real=True))
    return SymbolicChain(chain.joint_names, rows, links, gravity, values, q, qd, qdd)


def _rx(a: Any) -> sp.Matrix:
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[1, 0, 0], [0, c, -s], [0, s, c]])


def _rz(a: Any) -> sp.Matrix:
    c, s = sp.cos(a), sp.sin(a)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def joint_transforms(sc: SymbolicChain, q: sp.Matrix) -> list[tuple[sp.Matrix, sp.Matrix]]:
    """Frame i in frame i−1 (R, p) per joint, modified DH (Craig)."""
    out = []
    for i, (rev, alpha, a, d, theta) in enumerate(sc.rows):
        th = theta + q[i] if rev else theta
        dd = d if rev else d + q[i]
        R = _rx(alpha) * _rz(th)
        p = sp.Matrix([a, -sp.sin(alpha) * dd, sp.cos(alpha) * dd])
        out.append((R, p))
    return out


def forward_kinematics(sc: SymbolicChain, q: sp.Matrix) -> list[tuple[sp.Matrix, sp.Matrix]]:
    """Ground poses (R, p) of frames 1..n.

    Rotations are kept as ``K · Rz(φ)`` with φ the running sum of the angles about
    parallel axes (a zero twist), so that planar chains come out in compact angle sums
    (``cos(q1 + q2)``) rather than products that need trigonometric simplification.
    """
    K, phi, p = sp.eye(3), sp.Integer(0), sp.zeros(3, 1)
    frames: list[tuple[sp.Matrix, sp.Matrix]] = []
    for (rev, alpha, _a, _d, theta), (_, pi) in zip(sc.rows, joint_transforms(sc, q)):
        R_prev = K * _rz(phi)
        p = p + R_prev * pi
        th = theta + q[len(frames)] if rev else theta
        if alpha == 0:
            phi = phi + th
        else:
            K, phi = R_prev * _rx(alpha), th
        frames.append((K * _rz(phi), p))
    return frames


@dataclass
class ClosedFormDynamics:
    """M (n×n), C (n×n), G (n×1) as SymPy matrices; ``sc`` holds the symbols."""

    M: sp.Matrix
    C: sp.Matrix
    G: sp.Matrix
    sc: SymbolicChain


def _simp(e: Any, simplify: bool) -> Any:
    # TR10i (products of sines and cosines to functions of sums) is the only rewrite the
    # compact kinematics needs, and is far cheaper than a general trigsimp.
    from sympy.simplify.fu import TR10i

    e = sp.expand(e)
    if not simplify:
        return e
    e = sp.expand(TR10i(e))
    # sin² x + cos² x = 1 for every argument present.
    squares = {sp.sin(s.args[0]) ** 2: 1 - sp.cos(s.args[0]) ** 2 for s in e.atoms(sp.sin)}
    return sp.expand(e.subs(squares))


def lagrangian(sc: SymbolicChain, simplify: bool = True) -> ClosedFormDynamics:
    """M from link Jacobians, C from Christoffel symbols of M, G = ∂V/∂q."""
    n = len(sc.rows)
    q, qd = sc.q, sc.qd
    frames = forward_kinematics(sc, q)
    M = sp.zeros(n, n)
    V = sp.Integer(0)
    for i in range(n):
        R, p = frames[i]
        m, c, I = sc.links[i]
        pc = p + R * c
        Jv = pc.jacobian(q)
        Jw = sp.zeros(3, n)
        for j in range(i + 1):
            if sc.rows[j][0]:
                Jw[:, j] = frames[j][0][:, 2]
        M += m * Jv.T * Jv + Jw.T * (R * I * R.T) * Jw
        V += -m * (sc.gravity.T * pc)[0, 0]
    M = M.applyfunc(lambda e: _simp(e, simplify))
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(
                sp.Rational(1, 2)
                * (sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i]))
                * qd[k]
                for k in range(n)
            )
    C = C.applyfunc(lambda e: _simp(e, simplify))
    G = sp.Matrix([V]).jacobian(q).T.applyfunc(lambda e: _simp(e, simplify))
    return ClosedFormDynamics(M, C, G, sc)


def newton_euler(sc: SymbolicChain) -> sp.Matrix:
    """τ (n×1) by recursive Newton–Euler, Craig's body-frame recursion (eqs 2.14–2.22)."""
    n = len(sc.rows)
    q, qd, qdd = sc.q, sc.qd, sc.qdd
    z = sp.Matrix([0, 0, 1])
    w, wd, vd = sp.zeros(3, 1), sp.zeros(3, 1), -sc.gravity
    transforms = joint_transforms(sc, q)
    F, N = [], []
    for i, (R, p) in enumerate(transforms):
        Rt = R.T
        if sc.rows[i][0]:
            w_new = Rt * w + qd[i] * z
            wd_new = Rt * wd + (Rt * w).cross(qd[i] * z) + qdd[i] * z
            vd_new = Rt * (wd.cross(p) + w.cross(w.cross(p)) + vd)
        else:
            w_new = Rt * w
            wd_new = Rt * wd
            vd_new = Rt * (wd.cross(p) + w.cross(w.cross(p)) + vd) + 2 * w_new.cross(
                qd[i] * z) + qdd[i] * z
        w, wd, vd = w_new, wd_new, vd_new
        m, c, I = sc.links[i]
        vcd = vd + wd.cross(c) + w.cross(w.cross(c))
        F.append(m * vcd)
        N.append(I * wd + w.cross(I * w))
    f, nn = sp.zeros(3, 1), sp.zeros(3, 1)
    tau = [sp.Integer(0)] * n
    for i in reversed(range(n)):
        m, c, I = sc.links[i]
        if i + 1 < n:
            R1, p1 = transforms[i + 1]
            f_child = R1 * f
            n_child = R1 * nn + p1.cross(f_child)
        else:
            f_child, n_child = sp.zeros(3, 1), sp.zeros(3, 1)
        f = f_child + F[i]
        nn = n_child + c.cross(F[i]) + N[i]
        tau[i] = nn[2] if sc.rows[i][0] else f[2]
    return sp.Matrix(tau)


def derive(chain: Chain, simplify: bool = True) -> ClosedFormDynamics:
    """The closed-form M, C, G of a chain (its loops, if any, cut open)."""
    return lagrangian(symbolic_parameters(chain), simplify)


def format_dynamics(dyn: ClosedFormDynamics, latex: bool = False) -> str:
    """Readable text (or LaTeX) of M, C, G and the symbol table."""
    sc = dyn.sc
    lines = []
    names = ", ".join(f"q{i + 1} = {name}" for i, name in enumerate(sc.names))
    if latex:
        lines.append(f"% joints: {names}")
        for label, mat in (("M", dyn.M), ("C", dyn.C), ("G", dyn.G)):
            lines.append(f"{label}(q) = " + sp.latex(mat))
        ordered = sorted(sc.values.items(), key=lambda kv: str(kv[0]))
        lines.append("% parameters: " + ", ".join(f"{sp.latex(s)} = {v:.6g}" for s, v in ordered))
        return "\n".join(lines)
    lines.append(f"joints: {names}  (qd = rates)")
    n = dyn.M.shape[0]
    for label, mat in (("M", dyn.M), ("C", dyn.C)):
        for i in range(n):
            for j in range(i if label == "M" else 0, n):
                if mat[i, j] != 0:
                    lines.append(f"{label}[{i + 1},{j + 1}] = {sp.sstr(mat[i, j])}")
        if label == "M":
            lines.append("(M is symmetric; entries below the diagonal omitted)")
    for i in range(n):
        lines.append(f"G[{i + 1}] = {sp.sstr(dyn.G[i])}")
    lines.append("parameters: " + ", ".join(
        f"{s} = {v:.6g}" for s, v in sorted(sc.values.items(), key=lambda kv: str(kv[0]))))
    return "\n".join(lines)
