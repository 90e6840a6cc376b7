"""Exact NLP derivatives assembled from per-sample derivatives (the fast path).

CasADi's automatic Hessian of a mapped per-sample function pushes all n_x directions
through every sample, although one sample depends on few variables: the 4 control
points of its span for each coordinate (a cubic B-spline is local), the duration and the
design variables. Here each sample's value, gradient, constraint Jacobian and Lagrangian
Hessian are taken with respect to exactly those *local* variables ``u_i`` (SX, small),
mapped over the samples, and scattered into the derivatives with respect to

    ξ = (vec(C) (n_c·n, all control points), T (if free), y = (z, u_epigraph))

by constant sparse matrices; the chain rule from ξ to the NLP variables x (the
eliminated boundary conditions, ``C = Z C_free + W r(T)``) is a small MX expression:

    ∇_x ℓ = Dᵀ ∇_ξ ℓ,    ∇²_x ℓ = Dᵀ ∇²_ξ ℓ D + ∇²_x (γᵀ ξ(x)) |_{γ = ∇_ξ ℓ},   D = ∂ξ/∂x.

The result is the exact Hessian (tests compare it with CasADi's own); its cost per
sample is that of one small dense Hessian, and the per-sample functions are small
enough to compile to C in a fraction of a second (:mod:`sitstand.optimize.jit`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sitstand.trajectory.bspline import DEGREE, SplineParametrisation


@dataclass(frozen=True)
class SampleFunctions:
    """The per-sample SX functions (or their compiled equivalents), and where samples sit.

    Inputs of every function: ``ul`` (n_u,) local variables (control points of the
    span, column-major (4, n); then T if free; then y), ``b`` (16,) basis values
    (4 orders × 4 functions, row-major), ``s`` normalised time, ``wq`` quadrature weight
    times the criteria's weights' carrier, ``p`` parameters, ``T`` (fixed duration; unused
    when free); the Hessian also ``sigma`` and ``lam`` (r + e,).
    """

    value: Any
    gradient: Any
    jacobian: Any
    hessian: Any
    n_u: int
    first: np.ndarray  # (N,) index of the first active control point of each sample
    b: np.ndarray  # (16, N)


def local_sample_functions(
    sample_fn: ca.Function,
    spline: SplineParametrisation,
    s_pts: np.ndarray,
    n_y: int,
    n_p: int,
    free_T: bool,
    criteria_weights: np.ndarray,
) -> SampleFunctions:
    """Build the per-sample functions of the local variables (SX, not yet mapped)."""
    n = spline.n
    nc_loc = (DEGREE + 1) * n
    ul = ca.SX.sym("ul", nc_loc + int(free_T) + n_y)
    b = ca.SX.sym("b", 4 * (DEGREE + 1))
    s = ca.SX.sym("s")
    wq = ca.SX.sym("wq")
    p = ca.SX.sym("p", n_p)
    T_in = ca.SX.sym("T")
    c_loc = ca.reshape(ul[:nc_loc], DEGREE + 1, n)
    T = ul[nc_loc] if free_T else T_in
    y = ul[nc_loc + int(free_T) :]
    rows = ca.reshape(b, DEGREE + 1, 4).T  # (4 orders, 4 functions)
    derivs = [ca.mtimes(rows[k, :], c_loc).T / T**k for k in range(4)]
    L, G, E = sample_fn(derivs[0], derivs[1], derivs[2], derivs[3], s * T, p, y)
    phi = T * wq * ca.dot(ca.DM(criteria_weights), L) if L.numel() else ca.SX(0)
    GE = ca.vertcat(G, E)
    sigma = ca.SX.sym("sigma")
    lam = ca.SX.sym("lam", GE.numel())
    lag = sigma * phi + ca.dot(lam, GE)
    H, grad_lag = ca.hessian(lag, ul)
    common = [ul, b, s, wq, p, T_in]
    names = ["ul", "b", "s", "wq", "p", "T"]
    value = ca.Function("sample_value", common, [phi, GE], names, ["phi", "GE"])
    gradient = ca.Function("sample_gradient", common, [ca.gradient(phi, ul)], names, ["grad"])
    jacobian = ca.Function(
        "sample_jacobian", common, [ca.densify(ca.jacobian(GE, ul))], names, ["jac"]
    )
    hessian = ca.Function(
        "sample_hessian",
        common + [sigma, lam],
        [ca.densify(grad_lag), ca.densify(H)],
        names + ["sigma", "lam"],
        ["grad", "hess"],
    )
    spans = spline.spline
    B = spans.basis_all(s_pts)  # (4, N, nc)
    m = spans.segments
    first = np.minimum(np.floor(s_pts * m).astype(int), m - 1)
    bvals = np.zeros((4 * (DEGREE + 1), len(s_pts)))
    for i, k in enumerate(first):
        block = B[:, i, k : k + DEGREE + 1]  # (4 orders, 4 functions)
        bvals[:, i] = block.reshape(-1)  # b[order * 4 + function]
    # Check the window: every basis value outside it is zero (locality of B-splines).
    for i, k in enumerate(first):
        outside = np.delete(B[:, i, :], np.arange(k, k + DEGREE + 1), axis=1)
        assert np.all(outside == 0.0), "sample outside its span window"
    return SampleFunctions(value, gradient, jacobian, hessian, ul.numel(), first, bvals)


def _column(a: np.ndarray) -> ca.DM:
    return ca.DM(np.asarray(a, dtype=float).reshape(-1, 1))


@dataclass(frozen=True)
class Assembly:
    """Index maps from the per-sample local variables to ξ, and the scatter matrices."""

    idx: np.ndarray  # (n_u, N) ξ index of each local variable of each sample
    n_xi: int
    K_grad: ca.DM  # (n_xi, n_u·N)
    K_hess: ca.DM  # (n_xi², n_u²·N)


def assembly(functions: SampleFunctions, nc: int, n: int, free_T: bool, n_y: int) -> Assembly:
    N = len(functions.first)
    n_u = functions.n_u
    n_xi = nc * n + int(free_T) + n_y
    idx = np.zeros((n_u, N), dtype=int)
    for i, k in enumerate(functions.first):
        local = [(k + a) + nc * j for j in range(n) for a in range(DEGREE + 1)]
        tail = list(range(nc * n, n_xi))
        idx[:, i] = local + tail
    cols = np.arange(n_u * N)
    rows, hcols = [], []
    for i in range(N):
        g = idx[:, i]
        aa, bb = np.meshgrid(np.arange(n_u), np.arange(n_u), indexing="ij")
        rows.append((g[aa] + n_xi * g[bb]).reshape(-1, order="F"))
        hcols.append((aa + n_u * bb).reshape(-1, order="F") + n_u * n_u * i)
    r = np.concatenate(rows)
    c = np.concatenate(hcols)
    K_hess = _summing_matrix(n_xi * n_xi, n_u * n_u * N, r, c)
    return Assembly(idx, n_xi, _summing_matrix(n_xi, n_u * N, idx.T.reshape(-1), cols), K_hess)


def _summing_matrix(nrow: int, ncol: int, rows: np.ndarray, cols: np.ndarray) -> ca.DM:
    """Sparse 0/1 matrix with ones at (rows, cols); each column has exactly one entry."""
    sp = ca.Sparsity.triplet(nrow, ncol, [int(v) for v in rows], [int(v) for v in cols])
    return ca.DM(sp, 1.0)


def jacobian_sparsity(
    idx: np.ndarray, n_xi: int, r: int, e: int
) -> tuple[ca.Sparsity, np.ndarray, ca.Sparsity, np.ndarray]:
    """Sparsity of ∂G/∂ξ (r·N × n_xi) and ∂E/∂ξ, and the order of the mapped nonzeros.

    The mapped per-sample Jacobian is a dense (r + e, n_u·N) block row; its column-major
    nonzeros are permuted into the column-major order of the sparse global Jacobians.
    """
    n_u, N = idx.shape
    out: list[Any] = []
    for lo, size in ((0, r), (r, e)):
        rows, cols, src = [], [], []
        for i in range(N):
            for a in range(n_u):
                for c in range(size):
                    rows.append(i * size + c)
                    cols.append(int(idx[a, i]))
                    src.append((lo + c) + (r + e) * (a + n_u * i))
        rows_a, cols_a, src_a = np.array(rows), np.array(cols), np.array(src)
        order = np.lexsort((rows_a, cols_a))
        sp = ca.Sparsity.triplet(size * N, n_xi, rows_a[order].tolist(), cols_a[order].tolist())
        out += [sp, src_a[order]]
    return out[0], out[1], out[2], out[3]  # type: ignore[return-value]


def structured_functions(
    functions: SampleFunctions,
    compiled: list[Any],
    asm: Assembly,
    X: ca.MX,
    P: ca.MX,
    xi: ca.MX,
    n_p: int,
    T_fixed: Any,
    s_pts: np.ndarray,
    w_pts: np.ndarray,
    r: int,
    e: int,
    f_global: Any,
    g_head: Any,
    g_tail: Any,
) -> tuple[ca.Function, ca.Function, ca.Function, ca.Function]:
    """The NLP's f/g, ∇f, ∂g/∂x and the Lagrangian's Hessian for IPOPT (MX functions).

    Args:
        functions: the per-sample functions (their sizes and the sample windows).
        compiled: the four per-sample functions to call (SX or compiled C):
            value, gradient, jacobian, hessian.
        asm: the scatter maps.
        X, P: NLP variables and parameters (MX symbols).
        xi: ξ(X, P) (n_xi, 1).
        T_fixed: the fixed duration (an entry of P), or 1 if free (unused).
        r, e: per-sample signal-constraint and epigraph rows.
        f_global: objective terms outside the samples (MX of X, P).
        g_head, g_tail: constraint rows before / after the per-sample ones (MX).

    Returns:
        ``nlp(x, p) -> (f, g)``, ``grad_f(x, p) -> (f, grad_f_x)``,
        ``jac_g(x, p) -> (g, jac_g_x)``, ``hess_lag(x, p, lam_f, lam_g) ->
        triu_hess_gamma_x_x``.
    """
    value_fn, gradient_fn, jacobian_fn, hessian_fn = compiled
    N = len(s_pts)
    n_u, n_xi = functions.n_u, asm.n_xi
    U = ca.reshape(xi[asm.idx.reshape(-1, order="F").tolist()], n_u, N)
    Bm, Sm, Wm = ca.DM(functions.b), ca.DM(s_pts).T, ca.DM(w_pts).T
    pp = P[:n_p]
    shared = [4, 5]
    value_m = value_fn.map("sample_value_map", "serial", N, shared, [])
    phi, GE = value_m(U, Bm, Sm, Wm, pp, T_fixed)
    f = ca.sum2(phi) + f_global
    G, E = ca.vec(GE[:r, :]), ca.vec(GE[r:, :])
    g = ca.vertcat(g_head, G, E, g_tail)
    D = ca.jacobian(xi, X)

    grad_m = gradient_fn.map("sample_gradient_map", "serial", N, shared, [])
    grad_xi = ca.mtimes(asm.K_grad, ca.vec(grad_m(U, Bm, Sm, Wm, pp, T_fixed)))
    grad_f = ca.mtimes(D.T, grad_xi) + ca.gradient(f_global, X)

    jac_parts = [ca.jacobian(g_head, X)]
    if r + e:
        jac_m = jacobian_fn.map("sample_jacobian_map", "serial", N, shared, [])
        nz = ca.vec(jac_m(U, Bm, Sm, Wm, pp, T_fixed))
        spG, srcG, spE, srcE = jacobian_sparsity(asm.idx, n_xi, r, e)
        if r:
            jac_parts.append(ca.mtimes(ca.MX(spG, nz[srcG.tolist()]), D))
        if e:
            jac_parts.append(ca.mtimes(ca.MX(spE, nz[srcE.tolist()]), D))
    jac_parts.append(ca.jacobian(g_tail, X))
    jac_g = ca.vertcat(*jac_parts)

    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    n_head = g_head.numel()
    lam_G = ca.reshape(lam_g[n_head : n_head + r * N], r, N)
    lam_E = ca.reshape(lam_g[n_head + r * N : n_head + (r + e) * N], e, N)
    lam_s = ca.vertcat(lam_G, lam_E) if r + e else ca.MX(0, N)
    hess_m = hessian_fn.map("sample_hessian_map", "serial", N, shared + [6], [])
    grad_l, H_all = hess_m(U, Bm, Sm, Wm, pp, T_fixed, lam_f, lam_s)
    grad_l_xi = ca.mtimes(asm.K_grad, ca.vec(grad_l))
    H_xi = ca.reshape(ca.mtimes(asm.K_hess, ca.vec(H_all)), n_xi, n_xi)
    gamma = ca.MX.sym("gamma", n_xi)
    chain = ca.hessian(ca.dot(gamma, xi), X)[0]
    chain_fn = ca.Function("chain_rule", [X, P, gamma], [chain])
    lam_head = lam_g[:n_head]
    lam_tail = lam_g[n_head + (r + e) * N :]
    lag_global = lam_f * f_global + ca.dot(lam_head, g_head) + ca.dot(lam_tail, g_tail)
    H_global = ca.hessian(lag_global, X)[0]
    H = ca.mtimes([D.T, H_xi, D]) + chain_fn(X, P, grad_l_xi) + H_global
    H = ca.triu(0.5 * (H + H.T))

    nlp = ca.Function("nlp", [X, P], [f, g], ["x", "p"], ["f", "g"])
    grad = ca.Function("nlp_grad_f", [X, P], [f, grad_f], ["x", "p"], ["f", "grad_f_x"])
    jac = ca.Function("nlp_jac_g", [X, P], [g, jac_g], ["x", "p"], ["g", "jac_g_x"])
    hess = ca.Function(
        "nlp_hess_l", [X, P, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return nlp, grad, jac, hess
