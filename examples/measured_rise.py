"""A measured rise against the prediction for the same person and the same task.

The recording is OpenCap's LabValidation trial STS1 (``examples/data/STS1.mot``, see
``examples/data/PROVENANCE.md``): subject 2, 78.2 kg, about 1.96 m, five sit-stand-sit
cycles. The first rise that starts seated is found in it (the second: the first began
before the recording did), seat-off to standing. Its poses, rates and duration become
the prediction's boundary conditions, and the predicted angles and torques are compared
with the measured ones (the measured torques by inverse dynamics of the measured angles
on the same three-link model) over 0-100 % of the rise. Run it::

    python examples/measured_rise.py

The command line does the same and writes a results folder:
``sitstand validate --motion examples/data/STS1.mot --mass 78.2 --height 1.96 --out out/v``.
It is also a test (``tests/test_examples.py``).
"""

from __future__ import annotations

from pathlib import Path

import sitstand as ss
from sitstand.measured.validate import Validation, validate_motion

RECORDING = Path(__file__).resolve().parent / "data" / "STS1.mot"


def main(starts: int | None = 1, quiet: bool = False) -> Validation:
    """Returns the validation (``.comparisons``: one curve each, r, RMSE, peaks)."""
    subject = ss.Subject(mass_kg=78.2, height_m=1.96)
    result = validate_motion(RECORDING, subject=subject, starts=starts, processes=1)
    if not quiet:
        meta = result.record["meta"]
        print(f"rise {meta['window_s'][0]:.2f}-{meta['window_s'][1]:.2f} s "
              f"(T = {meta['duration_s']:.2f} s); prediction {meta['status']}")
        for c in result.comparisons:
            print(f"{c.name:>24}: r = {c.correlation:+.2f}, RMSE {c.rmse:.3g} {c.unit}, "
                  f"peak predicted {c.peak_predicted:.4g} against measured "
                  f"{c.peak_measured:.4g}")
    return result


if __name__ == "__main__":
    main()
