"""Compiled, vectorised evaluation of CasADi functions over many time samples.

Kinematics and dynamics are written once on symbols; this module turns a per-sample
``casadi.Function`` into a fast evaluator over N samples:

* ``Function.map(N)`` repeats it over the columns of its per-sample inputs;
* optional JIT compilation (``jit=True``: C code compiled by the system's C compiler,
  falling back to CasADi's virtual machine if no compiler is found);
* zero-copy calls through ``Function.buffer()`` on NumPy memory, because converting
  large NumPy arrays to ``casadi.DM`` costs more than the dynamics itself (measured:
  0.4 µs per sample for three 3×N inputs, against 0.13 µs for the compiled recursion).

Array layout: a per-sample input or output of size k over N samples is a NumPy array of
shape (N, k) in C order, which is exactly CasADi's column-major (k, N) matrix in memory.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from sitstand.dynamics.newton_euler import rnea
from sitstand.mechanism.chain import Chain, parameter_vector, symbolic_copy

JIT_OPTIONS: dict[str, Any] = {
    "jit": True,
    "compiler": "shell",
    "jit_options": {"flags": ["-O3"], "verbose": False},
}


def jit_available() -> bool:
    """Whether a C compiler for CasADi's shell JIT is on the PATH."""
    return shutil.which("gcc") is not None or shutil.which("cc") is not None


@dataclass
class Vectorised:
    """Evaluate a per-sample function over N samples at once.

    Args:
        function: CasADi function; inputs listed in ``shared`` are the same for all
            samples (parameters), every other input and every output is per sample.
        shared: indices of inputs that are not per sample.
        jit: compile the mapped function to C.
    """

    function: ca.Function
    shared: Sequence[int] = ()
    jit: bool = False
    _cache: dict[int, Any] = field(default_factory=dict, repr=False)

    def _mapped(self, n_samples: int) -> ca.Function:
        if n_samples not in self._cache:
            f = self.function
            mapped = f.map(n_samples, "serial")
            args = []
            for i in range(f.n_in()):
                rows = f.size1_in(i) * f.size2_in(i)
                cols = 1 if i in self.shared else n_samples
                args.append(ca.MX.sym(f.name_in(i), rows, cols))
            options = JIT_OPTIONS if (self.jit and jit_available()) else {}
            self._cache[n_samples] = ca.Function(
                f"{f.name()}_x{n_samples}", args, mapped.call(args), options
            )
        return self._cache[n_samples]

    def __call__(self, *inputs: Any) -> list[np.ndarray]:
        """Evaluate; per-sample inputs of shape (N, k) (or (N,) when k = 1).

        Returns:
            one array per output, shape (N, k).
        """
        f = self.function
        per_sample = [
            np.asarray(x, dtype=float) for i, x in enumerate(inputs) if i not in self.shared
        ]
        n_samples = per_sample[0].shape[0] if per_sample else 1
        mapped = self._mapped(n_samples)
        buffer_typed, evaluate = mapped.buffer()
        buffer: Any = buffer_typed  # the stub's (ptr, size) signature differs from the binding's
        keep = []  # the buffer holds raw pointers: keep the arrays alive until evaluated
        for i, x in enumerate(inputs):
            size = f.size1_in(i) * f.size2_in(i)
            shape = (size,) if i in self.shared else (n_samples, size)
            arr = np.ascontiguousarray(np.asarray(x, dtype=float).reshape(shape))
            keep.append(arr)
            buffer.set_arg(i, arr.data)
        outputs = []
        for i in range(f.n_out()):
            out = np.empty((n_samples, f.size1_out(i) * f.size2_out(i)))
            buffer.set_res(i, out.data)
            outputs.append(out)
        evaluate()
        del keep
        return outputs


@dataclass
class InverseDynamics:
    """Compiled Newton–Euler inverse dynamics of a chain, with joint reactions.

    ``inverse = InverseDynamics.build(chain)`` then ``tau, forces, moments =
    inverse(Q, QD, QDD)`` with Q, QD, QDD of shape (N, n). Outputs: ``tau`` (N, n) in
    N·m / N; ``forces`` and ``moments`` (N, n, 3) in the ground frame (see
    :func:`~sitstand.dynamics.newton_euler.rnea`).

    By default the chain's numbers are baked into the expression graph (measured: 180
    instead of 730 instructions for the 3-link human, 0.08 against 0.18 µs per sample
    with JIT). ``parametric=True`` makes them an input instead, so that
    :meth:`with_chain` swaps subject without rebuilding.
    """

    chain: Chain
    function: ca.Function
    vectorised: Vectorised
    parameters: np.ndarray | None

    @classmethod
    def build(cls, chain: Chain, jit: bool = True, parametric: bool = False) -> InverseDynamics:
        n = chain.n
        q, qd, qdd = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd"))
        if parametric:
            model, p = symbolic_copy(chain)
            inputs, names = [q, qd, qdd, p], ["q", "qd", "qdd", "p"]
        else:
            model = chain
            inputs, names = [q, qd, qdd], ["q", "qd", "qdd"]
        result = rnea(model, q, qd, qdd)
        function = ca.Function(
            "inverse_dynamics",
            inputs,
            [result.tau, ca.vertcat(*result.forces), ca.vertcat(*result.moments)],
            names,
            ["tau", "forces", "moments"],
        )
        shared = (3,) if parametric else ()
        parameters = parameter_vector(chain) if parametric else None
        return cls(chain, function, Vectorised(function, shared=shared, jit=jit), parameters)

    def with_chain(self, chain: Chain) -> InverseDynamics:
        """The same compiled function for another chain of identical structure.

        Raises:
            ValueError: the function was built with the numbers baked in.
        """
        if self.parameters is None:
            raise ValueError("built with parametric=False: build again for another chain")
        return InverseDynamics(chain, self.function, self.vectorised, parameter_vector(chain))

    def __call__(self, Q: Any, QD: Any, QDD: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.chain.n
        Q, QD, QDD = (np.asarray(x, dtype=float).reshape(-1, n) for x in (Q, QD, QDD))
        extra = [] if self.parameters is None else [self.parameters]
        tau, forces, moments = self.vectorised(Q, QD, QDD, *extra)
        N = Q.shape[0]
        return tau, forces.reshape(N, n, 3), moments.reshape(N, n, 3)
