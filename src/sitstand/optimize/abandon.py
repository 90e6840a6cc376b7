"""Giving up on a random start that is getting nowhere (the hands on a support).

A seeded start is a random motion; on the hands-on strategies most are far from any
feasible rise (a hand out of the arm's reach for half the rise, shoulder torques tens of
times the arm's strength), and IPOPT then spends its 500 iterations without ever
becoming feasible (15-70 ms an iteration, two runs side by side). Measured on the
relaxed problems of the armrests and the grab bar (December 24), for 4 seeded subjects
each (mass ±20 %, stature ±7 %), from the default start and 7 seeded ones: every row's
violation at IPOPT's iterations 0, 50, 100, ... (what this watch sees) and each run's
outcome.

* Of the 56 seeded starts, 29 never became feasible: 28 reached 500 iterations (7-35 s
  each, two runs side by side), one was declared infeasible after 449. At iteration 100
  each of them still violated a row by more than 0.1, most by 2-240.
* Six other seeded starts were still farther than 1e-2 from feasible at iteration 100 or
  a later check: five ended at a local optimum 7-36 % above their subject's best, one
  at the best that the default start and another seeded one also reached.
* The best optimum of each of the 8 subjects came from a start that was feasible (to
  1e-2) by iteration 100.

So there a seeded start that still violates some row by more than ``FAR_FROM_FEASIBLE``
(in the row's own units) at iteration ``ABANDON_AFTER`` or a later check is abandoned
(status ``"abandoned"``), and the multistart's other starts decide: on the data above,
the same best optimum for all 8 subjects, and 17 675 IPOPT iterations down to 4 957.

It is not a rule for every problem, and the caller chooses where it applies
(:func:`~sitstand.optimize.multistart.solve_starts`' ``abandon_after``; predictions:
:func:`sitstand.scenarios.predict.abandon_after`, the hands on a support only). On the
pushing device's relaxed problem (IPOPT alone, 3 subjects, 7 seeded starts each), 17 of
the 18 seeded starts that converged were still violating a row by 39-6 400 at iteration
100, and all 18 reached their subject's best optimum, at iterations 211-424.

The default start and named motions (the unaided rise, a relaxed optimum) are never
abandoned: a scenario's verdict, infeasible included, never rests on a random start
alone. The check runs inside IPOPT (its iteration callback), so a run that is not
abandoned is exactly the run without the check (tested to the bit). The watch counts
IPOPT's calls of it, once an iteration and a few more around its restoration phase, so
a run stops at about its 100th iteration (IPOPT's count: 91-100).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

ABANDON_AFTER = 100
"""IPOPT iterations after which a seeded start that is still far from feasible stops."""
FAR_FROM_FEASIBLE = 1e-2
"""A row violated by more than this (its own units) is far from feasible."""
CHECK_EVERY = 50
"""The watch checks every this many iterations (IPOPT calls it at every one)."""
STOPPED = "User_Requested_Stop"
"""IPOPT's return status when the watch stopped it."""


class AbandonWatch(ca.Callback):
    """IPOPT's iteration callback that stops a run getting nowhere (module docstring).

    Disarmed, it never stops anything; :meth:`arm` sets the rows' bounds and the
    iteration from which a run may be abandoned, for one solve.
    """

    def __init__(self, n_x: int, n_g: int) -> None:
        ca.Callback.__init__(self)
        self.n_x, self.n_g = n_x, n_g
        self.disarm()
        self.construct("abandon_watch", {})

    def arm(self, lbg: np.ndarray, ubg: np.ndarray, after: int | None) -> None:
        """Watch the next solve: rows ``lbg <= g <= ubg`` (m,), from iteration ``after``
        (None: never stop)."""
        self._lbg, self._ubg = np.asarray(lbg, dtype=float), np.asarray(ubg, dtype=float)
        self.after = after
        self.calls = 0
        self.stopped: tuple[int, float] | None = None

    def disarm(self) -> None:
        self.arm(np.zeros(0), np.zeros(0), None)

    # --- CasADi's Callback interface: the solver's outputs in, a stop flag out ---
    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.n_x)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.n_g)
        return ca.Sparsity(0, 0)

    def eval(self, arg: Sequence[ca.DM]) -> list[int]:
        iteration = self.calls
        self.calls += 1
        if (self.after is None or iteration < self.after or iteration % CHECK_EVERY
                or not self._lbg.size):
            return [0]
        g = np.asarray(arg[2], dtype=float).reshape(-1)
        violation = float(np.max(np.maximum(self._lbg - g, g - self._ubg), initial=0.0))
        if not violation > FAR_FROM_FEASIBLE:  # NaN rows: let IPOPT decide
            return [0]
        self.stopped = (iteration, violation)
        return [1]
