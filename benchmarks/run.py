"""Run every benchmark under benchmarks/ and print its figures.

Each ``benchmarks/bench_<topic>.py`` exposes ``run() -> list[tuple[str, float, str]]``
(label, value, unit). Targets are printed beside the figures as ratios or limits measured
in the same run; nothing here is a pass/fail test.
"""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path


def main() -> None:
    here = Path(__file__).parent
    only = sys.argv[1:]
    for path in sorted(here.glob("bench_*.py")):
        topic = path.stem.removeprefix("bench_")
        if only and topic not in only:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        assert spec and spec.loader
        module = importlib.util.module_from_spec(spec)
        sys.path.insert(0, str(here))
        spec.loader.exec_module(module)
        start = time.perf_counter()
        rows = module.run()
        print(f"\n== {topic} ({time.perf_counter() - start:.1f} s)")
        for label, value, unit in rows:
            print(f"  {label:<64} {value:>12.4g} {unit}")


if __name__ == "__main__":
    main()
