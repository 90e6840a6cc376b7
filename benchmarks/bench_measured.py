"""Measured motion: reading STS1, mapping, segmentation, inverse dynamics of a recording.

Uses ``examples/data/STS1.mot`` (861 samples at 100 Hz); returns no rows when the file
is missing.
"""

from __future__ import annotations

import time
from pathlib import Path

STS1 = Path(__file__).parents[1] / "examples" / "data" / "STS1.mot"


def _best(f, repeats: int = 5) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - start)
    return best


def run() -> list[tuple[str, float, str]]:
    if not STS1.is_file():
        return []
    from sitstand.body.human import Subject
    from sitstand.io.opensim_files import read_storage
    from sitstand.measured.inverse import rise_inverse_dynamics
    from sitstand.measured.mapping import map_to_three_links
    from sitstand.measured.segment import segment_recording

    series = read_storage(STS1)
    mapped = map_to_three_links(series)
    subject = Subject(70.0, 1.75)
    rows = [
        ("read STS1.mot (861 x 36)", _best(lambda: read_storage(STS1)) * 1e3, "ms"),
        ("map to 3 links", _best(lambda: map_to_three_links(series)) * 1e3, "ms"),
        ("segment 5 rises", _best(lambda: segment_recording(series)) * 1e3, "ms"),
        ("inverse dynamics, whole recording (spline + build + NE, no JIT)",
         _best(lambda: rise_inverse_dynamics(mapped.time, mapped.q, subject), 3) * 1e3, "ms"),
    ]
    return rows
