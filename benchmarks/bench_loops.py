"""Closed-loop inverse dynamics of the human + device six-bar over 10,000 samples.

Target (issue 3): under 5 ms for 10,000 samples, method (d) Nakamura-Ghodoussi compiled
(JIT), including every joint's reaction, the closure residual and the Type II measure.
"""

from __future__ import annotations

import time

import numpy as np
from timing import best_of  # noqa: E402

from sitstand.body.human import Subject, three_link_body
from sitstand.dynamics.closed_loop import ClosedLoopInverseDynamics
from sitstand.mechanism.human_device import human_device_loop
from sitstand.mechanism.loop_solve import LoopSolver

N = 10_000


def run() -> list[tuple[str, float, str]]:
    closed = human_device_loop(three_link_body(Subject()))
    solver = LoopSolver(closed)
    t = np.linspace(0.0, 1.0, N)[:, None]
    a, b = np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])
    Th, Thd, Thdd = a + (b - a) * (3 * t**2 - 2 * t**3), (b - a) * (6 * t - 6 * t**2), \
        (b - a) * (6 - 12 * t)
    start = time.perf_counter()
    Q, QD, QDD = solver.trajectory(Th, Thd, Thdd)
    rows = [("six-bar loop kinematics (closed form + rates), 10k samples",
             (time.perf_counter() - start) * 1e3, "ms"),
            ("six-bar loop kinematics, 10k samples, best of repeats",
             best_of(lambda: solver.trajectory(Th, Thd, Thdd)) * 1e3, "ms")]
    for method in ("nakamura", "lagrange"):
        start = time.perf_counter()
        inverse = ClosedLoopInverseDynamics.build(closed, method=method, jit=True)
        inverse(Q, QD, QDD)
        build = time.perf_counter() - start
        checked = best_of(lambda inv=inverse: inv(Q, QD, QDD))
        raw = best_of(lambda inv=inverse: inv(Q, QD, QDD, check=False))
        rows.append((f"six-bar inverse dynamics ({method}, JIT, reactions + checks), 10k samples",
                     checked * 1e3, "ms"))
        rows.append((f"six-bar inverse dynamics ({method}, JIT, no checks), 10k samples",
                     raw * 1e3, "ms"))
        rows.append((f"six-bar inverse dynamics ({method}): build incl. compile", build, "s"))
    rows.append(("target: six-bar inverse dynamics over 10k samples under", 5.0, "ms"))
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"{label}: {value:.4g} {unit}")
