"""A person who cannot stand up alone rises with the device: design it for them.

A 70 kg, 1.75 m man whose knees have 52 % of the modelled strength (Anderson et al.
2007, both legs) cannot rise from the preset's chair within his strength; the device,
designed for the goal ``within-capacity`` (the least peak push that makes the rise
possible, then the least effort), lets him. Run it::

    python examples/weak_knee.py

It is also a test (``tests/test_examples.py``).
"""

from __future__ import annotations

from dataclasses import replace

from sitstand.scenarios.goals import GoalDesign, design_for_goal, with_capacity
from sitstand.scenarios.predict import Prediction, prepare, unaided_twin
from sitstand.scenarios.scenario import load_scenario

KNEE_STRENGTH = 0.52


def main(knee: float = KNEE_STRENGTH, quiet: bool = False) -> tuple[Prediction, GoalDesign]:
    """Returns (the unaided rise within strength, the device designed for it)."""
    aided = replace(load_scenario("aided-spring"), starts=1)
    aided = aided.with_subject(replace(aided.subject, strength={"knee": knee}))
    unaided = unaided_twin(aided)
    alone = prepare(with_capacity(unaided)).predict(processes=1)
    free = prepare(unaided).predict(processes=1)  # the rise he would need, strength aside
    device = design_for_goal(aided, "within-capacity", free, starts=1)
    if not quiet:
        need = free.summary["capacity_use_pct"]["knee"]
        print(f"knee strength {knee:.0%}: alone {alone.status} "
              f"(unconstrained, the knee would need {need:.0f} % of its strength)")
        s = device.prediction.summary
        print(f"with the device ({device.prediction.status}): k = "
              f"{s['design']['stiffness_N_m']:.0f} N/m, free length "
              f"{s['design']['free_length_m']:.3f} m, tip {s['design']['ground_x_m']:.2f} m, "
              f"peak push {s['peak_device_force_N']:.0f} N; capacity use "
              + ", ".join(f"{j} {v:.0f} %" for j, v in s["capacity_use_pct"].items()))
    return alone, device


if __name__ == "__main__":
    main()
