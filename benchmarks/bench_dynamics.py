"""Inverse dynamics of the 3-link human over 10,000 samples: ours against Pinocchio.

Target (issue 2): at most 0.2 µs per sample (aim 0.05), beside a Python loop over
Pinocchio's ``rnea`` on the same model in the same run.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.compiled import InverseDynamics

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))
from test_pinocchio import pinocchio_model  # noqa: E402
from timing import best_of  # noqa: E402

N = 10_000


def run() -> list[tuple[str, float, str]]:
    chain = human_chain(three_link_body(Subject()))
    rng = np.random.default_rng(0)
    Q, QD, QDD = (rng.uniform(-2, 2, (N, 3)) for _ in range(3))
    rows = []
    for jit in (False, True):
        start = time.perf_counter()
        inverse = InverseDynamics.build(chain, jit=jit)
        inverse(Q, QD, QDD)  # compiles the N-sample map
        build = time.perf_counter() - start
        t = best_of(lambda inv=inverse: inv(Q, QD, QDD))
        name = "JIT" if jit else "CasADi VM"
        rows.append((f"sitstand rnea + reactions, {name}: per sample", t / N * 1e6, "us"))
        rows.append((f"sitstand rnea + reactions, {name}: build incl. compile", build, "s"))
        ours = t
    model = pinocchio_model(chain)
    data = model.createData()

    def pinocchio_loop() -> None:
        for k in range(N):
            pin.rnea(model, data, Q[k], QD[k], QDD[k])

    t_pin = best_of(pinocchio_loop, repeats=3)
    rows.append(("Pinocchio rnea, Python loop: per sample", t_pin / N * 1e6, "us"))
    rows.append(("speed-up of sitstand JIT over the Pinocchio loop", t_pin / ours, "x"))
    rows.append(("target: per sample at most", 0.2, "us"))
    return rows
