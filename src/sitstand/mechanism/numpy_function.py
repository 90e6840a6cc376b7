"""A CasADi SX function evaluated on NumPy arrays: N samples in one call.

Why: ``Function.map(N)`` runs CasADi's scalar virtual machine once per sample, about
5 ns per instruction, so a closed form with its exact first and second derivatives
(~350 instructions) costs ~15-20 ms over 10,000 samples, and building the map adds
10-50 ms more on every call with a new N. Replaying the same instruction list once, with
every instruction a NumPy operation on a length-N array, costs ~300 array operations of
a few µs each: ~2-3 ms for 10,000 samples, no compiler needed, nothing to cache per N.

The translation is exact: the same elementary operations in the same order as CasADi's
own evaluation (NumPy's ``sin``/``cos``/``arctan2`` may differ from the C library's by an
ulp), so results agree to ~1e-15 relative. Operations CasADi would evaluate to NaN or inf
(0/0, sqrt of a negative) do the same here, silently, as in CasADi.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

# One NumPy expression per CasADi elementary operation; {0}, {1} are the operands.
# (OP_SQ and OP_TWICE are x*x and x+x in CasADi; 2*x is the same number.)
_TEMPLATES: dict[int, str] = {
    ca.OP_ASSIGN: "{0}",
    ca.OP_ADD: "{0} + {1}",
    ca.OP_SUB: "{0} - {1}",
    ca.OP_MUL: "{0} * {1}",
    ca.OP_DIV: "{0} / {1}",
    ca.OP_NEG: "-{0}",
    ca.OP_SQ: "{0} * {0}",
    ca.OP_TWICE: "{0} + {0}",
    ca.OP_INV: "1.0 / {0}",
    ca.OP_SQRT: "np.sqrt({0})",
    ca.OP_EXP: "np.exp({0})",
    ca.OP_LOG: "np.log({0})",
    ca.OP_POW: "np.power({0}, {1})",
    ca.OP_CONSTPOW: "np.power({0}, {1})",
    ca.OP_SIN: "np.sin({0})",
    ca.OP_COS: "np.cos({0})",
    ca.OP_TAN: "np.tan({0})",
    ca.OP_ASIN: "np.arcsin({0})",
    ca.OP_ACOS: "np.arccos({0})",
    ca.OP_ATAN: "np.arctan({0})",
    ca.OP_ATAN2: "np.arctan2({0}, {1})",
    ca.OP_SINH: "np.sinh({0})",
    ca.OP_COSH: "np.cosh({0})",
    ca.OP_TANH: "np.tanh({0})",
    ca.OP_FABS: "np.abs({0})",
    ca.OP_SIGN: "np.sign({0})",
    ca.OP_FMIN: "np.fmin({0}, {1})",
    ca.OP_FMAX: "np.fmax({0}, {1})",
    ca.OP_FMOD: "np.fmod({0}, {1})",
    ca.OP_HYPOT: "np.hypot({0}, {1})",
    ca.OP_COPYSIGN: "np.copysign({0}, {1})",
    ca.OP_FLOOR: "np.floor({0})",
    ca.OP_CEIL: "np.ceil({0})",
    ca.OP_LT: "1.0 * ({0} < {1})",
    ca.OP_LE: "1.0 * ({0} <= {1})",
    ca.OP_EQ: "1.0 * ({0} == {1})",
    ca.OP_NE: "1.0 * ({0} != {1})",
    ca.OP_NOT: "1.0 * np.logical_not({0})",
    ca.OP_AND: "1.0 * np.logical_and({0}, {1})",
    ca.OP_OR: "1.0 * np.logical_or({0}, {1})",
    ca.OP_IF_ELSE_ZERO: "np.where({0} != 0, {1}, 0.0)",
}


class NumpyFunction:
    """``f`` evaluated over N samples at once with NumPy.

    Args:
        f: a CasADi function (MX functions are expanded to SX) whose inputs and outputs
            are dense column vectors.

    Raises:
        NotImplementedError: ``f`` uses an operation without a NumPy counterpart here
            (calls to other functions, for instance); use ``f.map(N)`` for such a function.
    """

    def __init__(self, f: ca.Function) -> None:
        if not f.is_a("SXFunction"):
            f = f.expand()
        for kind, n, sparsity in (("input", f.n_in(), f.sparsity_in),
                                  ("output", f.n_out(), f.sparsity_out)):
            for i in range(n):
                sp = sparsity(i)
                if sp.size2() != 1 or (kind == "input" and not sp.is_dense()):
                    raise NotImplementedError(
                        f"{f.name()}: {kind} {i} must be a dense column vector, is {sp.dim()}"
                    )
        if not all(f.sparsity_out(i).is_dense() for i in range(f.n_out())):
            # Structural zeros (a Jacobian's, say) become explicit zeros, so that output
            # nonzero j is row j.
            args = f.sx_in()
            f = ca.Function(f.name(), args, [ca.densify(o) for o in f.call(args)],
                            f.name_in(), f.name_out())
        self.function = f
        self.sizes_in = [f.size1_in(i) for i in range(f.n_in())]
        self.sizes_out = [f.size1_out(i) for i in range(f.n_out())]
        self._evaluate = self._compile(f)

    @staticmethod
    def _compile(f: ca.Function) -> Callable[..., None]:
        """Python source of ``f``'s instruction list, one NumPy statement per instruction.

        The generated function takes the inputs as (k, N) arrays ``x0, x1, ...`` and
        fills preallocated (m, N) outputs ``y0, y1, ...``; ``w<i>`` are CasADi's work
        registers (reused as CasADi reuses them, so the live set stays small).
        """
        n_in, n_out = f.n_in(), f.n_out()
        args = ", ".join([f"x{i}" for i in range(n_in)] + [f"y{i}" for i in range(n_out)])
        lines = [f"def evaluate({args}):"]
        for k in range(f.n_instructions()):
            op = f.instruction_id(k)
            inp, out = f.instruction_input(k), f.instruction_output(k)
            if op == ca.OP_INPUT:  # inp = (input index, nonzero), out = (register,)
                lines.append(f"    w{out[0]} = x{inp[0]}[{inp[1]}]")
            elif op == ca.OP_OUTPUT:  # inp = (register,), out = (output index, nonzero)
                lines.append(f"    y{out[0]}[{out[1]}] = w{inp[0]}")
            elif op == ca.OP_CONST:
                lines.append(f"    w{out[0]} = {float(f.instruction_constant(k))!r}")
            elif op in _TEMPLATES:
                operands = [f"w{j}" for j in inp]
                lines.append(f"    w{out[0]} = " + _TEMPLATES[op].format(*operands))
            else:
                raise NotImplementedError(
                    f"{f.name()}: CasADi operation {op} (instruction {k}) has no NumPy "
                    f"counterpart in sitstand.mechanism.numpy_function"
                )
        lines.append("    return None")
        namespace: dict[str, Any] = {"np": np, "inf": np.inf, "nan": np.nan}
        exec(compile("\n".join(lines), f"<numpy {f.name()}>", "exec"), namespace)  # noqa: S102
        return namespace["evaluate"]

    def __call__(self, *inputs: Any) -> list[np.ndarray]:
        """Evaluate over N samples.

        Args:
            inputs: one array per input of ``f``, shape (N, k) (or (N,) when k = 1),
                in the input's own units; an input the same for every sample (parameters)
                may be given once, shape (k,) or (1, k), and is broadcast.

        Returns:
            one array per output, shape (N, m).
        """
        if len(inputs) != len(self.sizes_in):
            raise ValueError(f"{self.function.name()}: {len(self.sizes_in)} inputs expected")
        arrays = [np.asarray(x, dtype=float) for x in inputs]
        # Per-sample inputs have N rows; shared ones have k entries in all (one row).
        rows = [a.size // k if k else 1 for a, k in zip(arrays, self.sizes_in)]
        N = max(rows, default=1)
        if any(r not in (1, N) for r in rows):
            raise ValueError(f"{self.function.name()}: inputs of {rows} samples (1 or N each)")
        # (k, N) contiguous rows: each input nonzero is then one contiguous length-N array
        # (length 1 for a shared input, which NumPy broadcasts).
        xs = [np.ascontiguousarray(a.reshape(r, k).T)
              for a, r, k in zip(arrays, rows, self.sizes_in)]
        ys = [np.empty((m, N)) for m in self.sizes_out]
        with np.errstate(all="ignore"):  # NaN/inf pass through as in CasADi
            self._evaluate(*xs, *ys)
        return [y.T for y in ys]
