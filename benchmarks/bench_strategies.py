"""All five support strategies for one subject, end to end (issue 17).

Target (issue 17): ``sitstand strategies`` (the unaided rise, then armrests, grab-bar,
knee-assist, helper and the device, one seeded start each, the results folder with its
figures and report) ≤ 10 s with an empty compiled-C cache (``SITSTAND_CACHE`` pointed at
a new folder) and ≤ 5 s warm (the same cache, second run). Each run is a subprocess, so
imports are included; for context, the library's solves alone (warm, in this process).

"Warm" waits for the cold run's background compilations (the optimised tier of large
functions, :mod:`sitstand.optimize.jit`) to finish first: they go on after the command
exits, and a run beside them shares the cores with the compiler (measured: 10.5 s
against 6.7 s).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sitstand.body.human import Subject
from sitstand.scenarios.strategies import solve_strategies

COLD_TARGET_S = 10.0
WARM_TARGET_S = 5.0


def _command(out: Path, cache: Path) -> float:
    env = {**os.environ, "SITSTAND_CACHE": str(cache)}
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", "from sitstand.cli import main; main()",
                    "strategies", "--starts", "1", "--quiet", "--out", str(out)],
                   check=True, env=env, capture_output=True)
    return time.perf_counter() - start


def run() -> list[tuple[str, float, str]]:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        cold = _command(root / "cold", root / "cache")
        start = time.perf_counter()
        while any((root / "cache").rglob("*.pending")) and time.perf_counter() - start < 900:
            time.sleep(0.5)
        background = time.perf_counter() - start
        warm = _command(root / "warm", root / "cache")
    start = time.perf_counter()
    solve_strategies(Subject(), starts=1)
    library = time.perf_counter() - start
    return [
        ("strategies, 5 + unaided, empty compiled-C cache (wall)", cold, "s"),
        ("strategies: cold target", COLD_TARGET_S, "s"),
        ("(context) background compilations still running after the cold run", background,
         "s"),
        ("strategies, warm cache (wall)", warm, "s"),
        ("strategies: warm target", WARM_TARGET_S, "s"),
        ("(context) the library's builds and solves, warm, in process", library, "s"),
    ]
