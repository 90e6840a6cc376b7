"""Exact NLP derivatives assembled from per-sample derivatives (the fast path).

CasADi's automatic Hessian of a mapped per-sample function pushes all n_x directions
through every sample, although one sample depends on few variables: the 4 control
points of its span for each coordinate (a cubic B-spline is local), the duration and the
design variables. Here each sample's value, gradient, constraint Jacobian and Lagrangian
Hessian are taken with respect to exactly those *local* variables ``u_i`` (SX, small),
mapped over the samples, and scattered into the derivatives with respect to

    ξ = (vec(C) (n_c·n, all control points), T (if free), y = (z, epigraph))

by constant sparse matrices; the chain rule from ξ to the NLP variables x (the
eliminated boundary conditions, ``C = Z C_free + W r(T)``) is a small MX expression:

    ∇_x ℓ = Dᵀ ∇_ξ ℓ,    ∇²_x ℓ = Dᵀ ∇²_ξ ℓ D + ∇²_x (γᵀ ξ(x)) |_{γ = ∇_ξ ℓ},   D = ∂ξ/∂x.

The result is the exact Hessian (tests compare it with CasADi's own); its cost per
sample is that of one small dense Hessian, and the per-sample functions are small
enough to compile to C in a fraction of a second (:mod:`sitstand.optimize.jit`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import casadi as ca
import numpy as np

from sitstand.optimize.jit import MappedFunction, map_function
from sitstand.trajectory.bspline import DEGREE, SplineParametrisation


@dataclass(frozen=True)
class SampleFunctions:
    """The per-sample SX functions (or their compiled equivalents), and where samples sit.

    Inputs of every function: ``ul`` (n_local,) local variables (control points of the
    span, column-major (4, n); then T if free; then y), ``b`` (16,) basis values
    (4 orders × 4 functions, row-major), ``s`` normalised time, ``wq`` quadrature weight
    times the criteria's weights' carrier, ``p`` parameters, ``T`` (fixed duration; unused
    when free); the Hessian also ``sigma`` and ``lam`` (n_rows + e,).

    The value and the Hessian cover every row of the per-sample model's G (``n_rows``),
    the Jacobian only the ``imposed`` ones: a problem that leaves some rows out
    (``Problem.left_out``) shares the full problem's value, gradient and Hessian (their
    multipliers are zero), hence its compiled C.
    """

    value: Any
    gradient: Any
    jacobian: Any
    hessian: Any
    n_local: int
    first: np.ndarray  # (N,) index of the first active control point of each sample
    b: np.ndarray  # (16, N)
    n_rows: int  # rows of G (value, Hessian)
    imposed: np.ndarray  # (r,) rows of G in the Jacobian


def local_sample_functions(
    sample_fn: ca.Function,
    spline: SplineParametrisation,
    s_pts: np.ndarray,
    n_y: int,
    n_p: int,
    free_T: bool,
    criteria_weights: np.ndarray,
    imposed: np.ndarray | None = None,
    like: SampleFunctions | None = None,
) -> SampleFunctions:
    """Build the per-sample functions of the local variables (SX, not yet mapped).

    Args:
        imposed: the rows of the model's G that the constraint Jacobian covers (default:
            all).
        like: the functions of the same per-sample model, samples and spline with other
            rows imposed (a problem and its twin that leaves rows out): their value,
            gradient and Hessian cover every row, so they are taken as they are and
            only the Jacobian is built (the Hessian's graph took 56 of the aided-spring
            full build's ~450 ms).
    """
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
    phi = _sample_objective(L, T, wq, criteria_weights)
    GE = ca.vertcat(G, E)
    n_rows = G.numel()
    imposed = np.arange(n_rows) if imposed is None else np.asarray(imposed, dtype=int)
    # The full GE when every row is imposed, so that the function (and its C) is the same
    # as before left-out rows existed.
    GE_imposed = GE if len(imposed) == n_rows else ca.vertcat(G[imposed.tolist()], E)
    common = [ul, b, s, wq, p, T_in]
    names = ["ul", "b", "s", "wq", "p", "T"]
    jacobian = ca.Function(
        "sample_jacobian", common, [ca.densify(ca.jacobian(GE_imposed, ul))], names, ["jac"]
    )
    if like is not None:
        assert like.n_rows == n_rows and like.n_local == ul.numel(), "not the same model"
        return replace(like, jacobian=jacobian, imposed=imposed)
    sigma = ca.SX.sym("sigma")
    lam = ca.SX.sym("lam", GE.numel())
    H, grad_lag = _lagrangian_hessian(sample_fn, derivs, T, y, ul, s, p, wq, sigma, lam,
                                      criteria_weights, free_T)
    value = ca.Function("sample_value", common, [phi, GE], names, ["phi", "GE"])
    gradient = ca.Function("sample_gradient", common, [phi, ca.gradient(phi, ul)], names,
                           ["phi", "grad"])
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
    return SampleFunctions(value, gradient, jacobian, hessian, ul.numel(), first, bvals,
                           n_rows, imposed)


def _sample_objective(L: Any, T: Any, wq: Any, criteria_weights: np.ndarray) -> Any:
    """One sample's share of the objective: T · (quadrature weight) · Σ wₖ Lₖ."""
    return T * wq * ca.dot(ca.DM(criteria_weights), L) if L.numel() else ca.SX(0)


def _lagrangian_hessian(
    sample_fn: ca.Function, derivs: list[Any], T: Any, y: Any, ul: Any, s: Any, p: Any,
    wq: Any, sigma: Any, lam: Any, criteria_weights: np.ndarray, free_T: bool,
) -> tuple[Any, Any]:
    """∇²ℓ and ∇ℓ of one sample's ℓ = σ φ + λᵀ(G; E) with respect to the local variables.

    Taken in the sample's own inputs v = (q, q̇, q̈, [q⃛ if the model reads it], [T if
    free], y) and carried to ``ul`` by the chain rule: ∇ℓ = Bᵀ ∇_v ℓ and
    ∇²ℓ = Bᵀ ∇²_v ℓ B + Σᵢ ∂ℓ/∂vᵢ ∇²vᵢ, with B = ∂v/∂ul (the basis values over T^k;
    the second term only where T is free). Forward-over-reverse costs one sweep per
    variable, so v's 10 (the six-bar: 3 joints, no jerk, one design variable) against
    ul's 13 made the six-bar's per-sample Hessian 30.0k operations instead of 45.8k. The
    same Hessian, not an approximation: the tests compare it with CasADi's own.
    """
    n = derivs[0].numel()
    q_sym, qd_sym, qdd_sym, qddd_sym = (ca.SX.sym(k, n) for k in ("q", "qd", "qdd", "qddd"))
    probe = sample_fn(q_sym, qd_sym, qdd_sym, qddd_sym, ca.SX.sym("t"), p, y)
    jerk = any(o.numel() and ca.depends_on(o, qddd_sym) for o in probe)
    orders = 4 if jerk else 3
    v_map = ca.vertcat(*derivs[:orders], *([T] if free_T else []), y)
    v = ca.SX.sym("v", v_map.numel())
    parts = [v[k * n : (k + 1) * n] for k in range(orders)]
    parts += [ca.SX.zeros(n)] * (4 - orders)
    T_v = v[orders * n] if free_T else T
    y_v = v[orders * n + int(free_T) :]
    L, G, E = sample_fn(parts[0], parts[1], parts[2], parts[3], s * T_v, p, y_v)
    phi = _sample_objective(L, T_v, wq, criteria_weights)
    H_v, grad_v = ca.hessian(sigma * phi + ca.dot(lam, ca.vertcat(G, E)), v)
    H_v, grad_v = (ca.substitute(e, v, v_map) for e in (H_v, grad_v))
    B = ca.jacobian(v_map, ul)
    H = ca.mtimes([B.T, H_v, B])
    if free_T:  # v is not linear in ul: the curvature of v (q̇ = B₁c/T, …) weighted by ∇_v ℓ
        gamma = ca.SX.sym("gamma", v.numel())
        curvature = ca.hessian(ca.dot(gamma, v_map), ul)[0]
        H = H + ca.substitute(curvature, gamma, grad_v)
    return H, ca.mtimes(B.T, grad_v)


@dataclass(frozen=True)
class Assembly:
    """Where the local variables go, and the scatter matrices.

    The samples of one span share their local variables, so their gradients and
    Hessians are summed inside the compiled loop (``map`` with reduced outputs) and only
    one local block per span is scattered: 8 blocks instead of 100.

    Attributes:
        idx: (n_local, N) ξ index of each local variable of each sample.
        n_xi: size of ξ.
        groups: per span, the slice of its (consecutive) samples.
        target: (n_local, G) index of each span's local variables in the target space (x
            itself when ``selection``, else ξ); −1 for a constant (an eliminated point).
        n_target: size of the target space.
        selection: True if ξ(x) is a constant 0/1 selection of x (fixed duration,
            boundary conditions that fix whole control points): then the chain rule is a
            mere re-indexing and ``D``, its products and the second-order term vanish.
        K_grad, K_hess: sparse 0/1 summing matrices from the stacked local blocks to the
            target gradient (n_target) and Hessian (vec, n_target²).
        sample_target: (n_local, N) target index of each sample's local variables (−1:
            constant), for the constraint Jacobian.
    """

    idx: np.ndarray
    n_xi: int
    groups: tuple[slice, ...]
    target: np.ndarray
    n_target: int
    selection: bool
    K_grad: ca.DM
    K_hess: ca.DM
    sample_target: np.ndarray


def assembly(
    functions: SampleFunctions, spline: SplineParametrisation, free_T: bool, n_y: int
) -> Assembly:
    n = spline.n
    nc = spline.num_control_points()
    N = len(functions.first)
    n_local = functions.n_local
    n_xi = nc * n + int(free_T) + n_y
    idx = np.zeros((n_local, N), dtype=int)
    for i, k in enumerate(functions.first):
        local = [(k + a) + nc * j for j in range(n) for a in range(DEGREE + 1)]
        idx[:, i] = local + list(range(nc * n, n_xi))
    Z, _ = spline.elimination()
    n_free = spline.num_free_control_points()
    nonzero = Z != 0
    selection = (not free_T) and bool(
        np.all(nonzero.sum(axis=1) <= 1) and np.all(Z[nonzero] == 1.0)
    )
    if selection:
        xi_to_target = np.full(n_xi, -1, dtype=int)
        for j in range(n):
            for c in range(nc):
                cols = np.flatnonzero(nonzero[c])
                if cols.size:
                    xi_to_target[c + nc * j] = j * n_free + int(cols[0])
        xi_to_target[nc * n :] = n_free * n + np.arange(n_y)
        n_target = n_free * n + n_y
    else:
        xi_to_target = np.arange(n_xi)
        n_target = n_xi
    # Consecutive samples on the same span form a group.
    bounds = np.flatnonzero(np.diff(functions.first)) + 1
    starts = np.concatenate([[0], bounds])
    stops = np.concatenate([bounds, [N]])
    groups = tuple(slice(int(a), int(b)) for a, b in zip(starts, stops))
    G = len(groups)
    target = np.stack([xi_to_target[idx[:, g.start]] for g in groups], axis=1)
    grad_rows, grad_cols, hess_rows, hess_cols = [], [], [], []
    for k in range(G):
        t = target[:, k]
        for a in range(n_local):
            if t[a] >= 0:
                grad_rows.append(t[a])
                grad_cols.append(a + n_local * k)
            for b in range(n_local):
                if t[a] >= 0 and t[b] >= 0:
                    hess_rows.append(t[a] + n_target * t[b])
                    hess_cols.append(a + n_local * b + n_local * n_local * k)
    K_grad = _summing_matrix(n_target, n_local * G, np.array(grad_rows), np.array(grad_cols))
    K_hess = _summing_matrix(n_target**2, n_local * n_local * G, np.array(hess_rows),
                             np.array(hess_cols))
    return Assembly(idx, n_xi, groups, target, n_target, selection, K_grad, K_hess,
                    xi_to_target[idx])


def _summing_matrix(nrow: int, ncol: int, rows: np.ndarray, cols: np.ndarray) -> ca.DM:
    """Sparse 0/1 matrix with ones at (rows, cols); each column has at most one entry."""
    sp = ca.Sparsity.triplet(nrow, ncol, [int(v) for v in rows], [int(v) for v in cols])
    return ca.DM(sp, 1.0)


def jacobian_sparsity(
    targets: np.ndarray, n_target: int, r: int, e: int, chosen: np.ndarray | None = None
) -> tuple[ca.Sparsity, np.ndarray, ca.Sparsity, np.ndarray]:
    """Sparsity of ∂G/∂target (r·N × n_target) and ∂E/∂target, and their nonzeros' sources.

    The mapped per-sample Jacobian is a dense (r + e, n_local·N) block row; its column-major
    nonzeros are picked (constants dropped) into the column-major order of the sparse
    global Jacobians.
    """
    n_local, N = targets.shape
    chosen = np.arange(N) if chosen is None else chosen
    out: list[Any] = []
    for lo, size, samples in ((0, r, chosen), (r, e, np.arange(N))):
        rows, cols, src = [], [], []
        for position, i in enumerate(samples):
            for a in range(n_local):
                if targets[a, i] < 0:
                    continue
                for c in range(size):
                    rows.append(position * size + c)
                    cols.append(int(targets[a, i]))
                    src.append((lo + c) + (r + e) * (a + n_local * i))
        rows_a, cols_a, src_a = np.array(rows, int), np.array(cols, int), np.array(src, int)
        order = np.lexsort((rows_a, cols_a))
        sp = ca.Sparsity.triplet(size * len(samples), n_target, rows_a[order].tolist(),
                                 cols_a[order].tolist())
        out += [sp, src_a[order]]
    return out[0], out[1], out[2], out[3]  # type: ignore[return-value]


def mapped(functions: SampleFunctions, asm: Assembly) -> list[MappedFunction]:
    """The per-sample functions repeated over the samples, as a flat list (each with its
    recipe for the compiled-C cache, :func:`~sitstand.optimize.jit.map_function`).

    ``[value (all N), jacobian (all N), gradient, hessian (summed over the samples of
    a span, for the largest span)]``; p, T (and sigma) are shared. A smaller span is
    padded to the largest with copies of its last sample carrying zero weight and zero
    multipliers (exact zeros added to the sums): one span Hessian to compile, not one
    per span size (it is the largest function by far: ~1 MB of C for the six-bar).
    """
    N = len(functions.first)
    size = max(g.stop - g.start for g in asm.groups)
    return [map_function(functions.value, f"sample_value_x{N}", N, [4, 5], []),
            map_function(functions.jacobian, f"sample_jacobian_x{N}", N, [4, 5], []),
            map_function(functions.gradient, f"span_gradient_x{size}", size, [4, 5], [0, 1]),
            map_function(functions.hessian, f"span_hessian_x{size}", size, [4, 5, 6], [0, 1])]


def _padded(M: Any, group: slice, width: int, zero: bool = False) -> Any:
    """Columns ``group`` of M, widened to ``width`` by its last column (or zeros)."""
    block = M[:, group]
    missing = width - (group.stop - group.start)
    if missing <= 0:
        return block
    fill = type(M)(M.size1(), missing) if zero else ca.repmat(M[:, group.stop - 1], 1, missing)
    return ca.horzcat(block, fill)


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
    chosen: np.ndarray | None = None,
) -> tuple[ca.Function, ca.Function, ca.Function, ca.Function]:
    """The NLP's f/g, ∇f, ∂g/∂x and the Lagrangian's Hessian for IPOPT (MX functions).

    Args:
        functions: the per-sample functions (their sizes and the sample windows).
        compiled: :func:`mapped`'s functions, as CasADi functions or compiled C.
        asm: the scatter maps.
        X: NLP variables (MX symbol).
        P: NLP parameters (MX symbol).
        xi: ξ(X, P) (n_xi, 1).
        T_fixed: the fixed duration (an entry of P), or 1 if free (unused).
        r: per-sample signal-constraint rows in g (``functions.imposed``).
        e: per-sample epigraph rows.
        f_global: objective terms outside the samples (MX of X, P).
        g_head: constraint rows before the per-sample ones (MX).
        g_tail: constraint rows after the per-sample ones (MX).
        chosen: the samples whose signal-constraint rows enter g (default: all).

    Returns:
        ``nlp(x, p) -> (f, g)``, ``grad_f(x, p) -> (f, grad_f_x)``,
        ``jac_g(x, p) -> (g, jac_g_x)``, ``hess_lag(x, p, lam_f, lam_g) ->
        triu_hess_gamma_x_x``.
    """
    value_m, jac_m = compiled[0], compiled[1]
    width = max(g.stop - g.start for g in asm.groups)
    grad_map, hess_map = compiled[2], compiled[3]
    N = len(s_pts)
    chosen = np.arange(N) if chosen is None else np.asarray(chosen, dtype=int)
    Nc = len(chosen)
    n_local = functions.n_local
    U = ca.reshape(xi[asm.idx.reshape(-1, order="F").tolist()], n_local, N)
    Bm, Sm, Wm = ca.DM(functions.b), ca.DM(s_pts).T, ca.DM(w_pts).T
    pp = P[:n_p]
    phi, GE = value_m(U, Bm, Sm, Wm, pp, T_fixed)
    f = ca.sum2(phi) + f_global
    n_rows, imposed = functions.n_rows, functions.imposed
    assert len(imposed) == r, "imposed rows and r disagree"
    G, E = ca.vec(GE[imposed.tolist(), chosen.tolist()]), ca.vec(GE[n_rows:, :])
    g = ca.vertcat(g_head, G, E, g_tail)
    D = None if asm.selection else ca.jacobian(xi, X)

    def to_x_gradient(v: Any) -> Any:
        return v if D is None else ca.mtimes(D.T, v)

    # Gradient: one summed local block per span.
    f_parts, grads = [], []
    for gr in asm.groups:
        phi_k, grad_k = grad_map(_padded(U, gr, width), _padded(Bm, gr, width),
                                 _padded(Sm, gr, width), _padded(Wm, gr, width, zero=True),
                                 pp, T_fixed)
        f_parts.append(phi_k)
        grads.append(grad_k)
    grad_target = ca.mtimes(asm.K_grad, ca.vec(ca.horzcat(*grads)))
    grad_f = to_x_gradient(grad_target) + ca.gradient(f_global, X)
    f_grad = ca.sum1(ca.vertcat(*f_parts)) + f_global

    jac_parts = [ca.jacobian(g_head, X)]
    if r + e:
        nz = ca.vec(jac_m(U, Bm, Sm, Wm, pp, T_fixed))
        targets = asm.sample_target if asm.selection else asm.idx
        n_t = asm.n_target if asm.selection else asm.n_xi
        spG, srcG, spE, srcE = jacobian_sparsity(targets, n_t, r, e, chosen)
        for sp, src, rows in ((spG, srcG, r), (spE, srcE, e)):
            if rows:
                J = ca.MX(sp, nz[src.tolist()]) if src.size else ca.MX(sp)
                jac_parts.append(J if D is None else ca.mtimes(J, D))
    jac_parts.append(ca.jacobian(g_tail, X))
    jac_g = ca.vertcat(*jac_parts)

    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    n_head = g_head.numel()
    lam_G = ca.reshape(lam_g[n_head : n_head + r * Nc], r, Nc)
    if Nc != N:  # multipliers of the constrained samples, zero elsewhere
        spread = ca.DM(ca.Sparsity.triplet(Nc, N, list(range(Nc)), chosen.tolist()), 1.0)
        lam_G = ca.mtimes(lam_G, spread)
    if r != n_rows:  # multipliers of the imposed rows, zero for those left out
        place = ca.DM(ca.Sparsity.triplet(n_rows, r, imposed.tolist(), list(range(r))), 1.0)
        lam_G = ca.mtimes(place, lam_G)
    lam_E = ca.reshape(lam_g[n_head + r * Nc : n_head + r * Nc + e * N], e, N)
    lam_s = ca.vertcat(lam_G, lam_E) if n_rows + e else ca.MX(0, N)
    grad_l, hessians = [], []
    for gr in asm.groups:
        gl_k, H_k = hess_map(_padded(U, gr, width), _padded(Bm, gr, width),
                             _padded(Sm, gr, width), _padded(Wm, gr, width, zero=True),
                             pp, T_fixed, lam_f, _padded(lam_s, gr, width, zero=True))
        grad_l.append(gl_k)
        hessians.append(H_k)
    n_t = asm.n_target
    H_target = ca.reshape(ca.mtimes(asm.K_hess, ca.vec(ca.horzcat(*hessians))), n_t, n_t)
    lam_head = lam_g[:n_head]
    lam_tail = lam_g[n_head + r * Nc + e * N :]
    lag_global = lam_f * f_global + ca.dot(lam_head, g_head) + ca.dot(lam_tail, g_tail)
    H_global = ca.hessian(lag_global, X)[0]
    if D is None:
        H = H_target + H_global
    else:  # chain rule through ξ(x): Dᵀ H D + second-order term of ξ
        gl_xi = ca.mtimes(asm.K_grad, ca.vec(ca.horzcat(*grad_l)))
        gamma = ca.MX.sym("gamma", asm.n_xi)
        chain = ca.hessian(ca.dot(gamma, xi), X)[0]
        chain_fn = ca.Function("chain_rule", [X, P, gamma], [chain])
        H = ca.mtimes([D.T, H_target, D]) + chain_fn(X, P, gl_xi) + H_global
    H = ca.triu(0.5 * (H + H.T))

    nlp = ca.Function("nlp", [X, P], [f, g], ["x", "p"], ["f", "g"])
    grad = ca.Function("nlp_grad_f", [X, P], [f_grad, grad_f], ["x", "p"], ["f", "grad_f_x"])
    jac = ca.Function("nlp_jac_g", [X, P], [g, jac_g], ["x", "p"], ["g", "jac_g_x"])
    hess = ca.Function(
        "nlp_hess_l", [X, P, lam_f, lam_g], [H], ["x", "p", "lam_f", "lam_g"],
        ["triu_hess_gamma_x_x"],
    )
    return nlp, grad, jac, hess
