"""An unaided rise for one person: predict it, read its numbers, write its report.

An 82 kg, 1.80 m man rises from the preset's chair in 2 s. Run it::

    python examples/unaided_rise.py              # prints the peaks
    python examples/unaided_rise.py out/rise     # also writes the results folder

It is also a test (``tests/test_examples.py``).
"""

from __future__ import annotations

import sys

import sitstand as ss


def main(out: str | None = None, quiet: bool = False) -> ss.Rise:
    """Returns the predicted rise (``.summary``, ``.trajectory``, ``.write``, ``.plot``)."""
    rise = ss.predict("unaided", mass=82, height=1.80)
    if not quiet:
        s = rise.summary
        print(f"{rise.status}: every validity check passes" if rise.success else rise.status)
        for joint, peak in s["peak_abs_torque_Nm"].items():
            per_kg = s["peak_abs_torque_Nm_per_kg"][joint]
            print(f"{joint}: peak {peak:.0f} N·m ({per_kg:.2f} N·m/kg, both legs combined)")
        knee = rise.trajectory.set_index("time_s")["knee_tau_Nm"]
        print(f"knee torque peaks at t = {knee.abs().idxmax():.2f} s of {s['duration_s']:g} s")
    if out is not None:
        print(f"report: {rise.write(out) / 'report.html'}")
    return rise


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
