"""The same rise without and with the spring device: what does the device change?

The default person (70 kg, 1.75 m) rises from the same chair, with the same start and
end poses and duration, once alone and once with the spring device co-designed with the
motion (stiffness, free length and the tip's ground point). Run it::

    python examples/compare_device.py            # prints the changes
    python examples/compare_device.py out/cmp    # also writes the results folder

It is also a test (``tests/test_examples.py``), with one start per solve to keep it short.
"""

from __future__ import annotations

import sys

import sitstand as ss


def main(out: str | None = None, starts: int | None = None,
         quiet: bool = False) -> ss.Comparison:
    """Returns the comparison (``.unaided``, ``.aided``, ``.changes``, ``.write``)."""
    both = ss.compare("aided-spring", starts=starts)
    if not quiet:
        for joint in ("ankle", "knee", "hip"):
            change = -both.changes[f"{joint}_peak_reduction_pct"]
            print(f"{joint} peak torque with the device: {change:+.1f} %")
        print(f"effort with the device: {-both.changes['effort_reduction_pct']:+.1f} %")
        s = both.aided.summary
        print(f"device: k = {s['design']['stiffness_N_m']:.0f} N/m, tip "
              f"{s['design']['ground_x_m']:.2f} m in front of the ankle, peak push "
              f"{s['peak_device_force_N']:.0f} N ({s['device_peak_body_weight_share']:.0%} of "
              f"body weight), friction needed {s['required_friction']:.2f}")
    if out is not None:
        print(f"report: {both.write(out) / 'report.html'}")
    return both


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)
