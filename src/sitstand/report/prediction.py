"""A prediction as the results folder sees it (:class:`sitstand.report.RunResult`).

Here rather than in ``scenarios`` because the report is the layer above the predictions."""

from __future__ import annotations

import numpy as np

from sitstand.body.human import human_chain, three_link_body
from sitstand.dynamics.ground import Feet
from sitstand.report import RunResult
from sitstand.report.run import split_device_chain
from sitstand.scenarios.model import closed_chain
from sitstand.scenarios.predict import Prediction
from sitstand.scenarios.scenario import Scenario


def geometry(scenario: Scenario, ground_x_m: float | None) -> dict[str, float | None]:
    """Drawing dimensions of a scenario's subject (m)."""
    body = three_link_body(scenario.subject)
    return {
        "shank_m": body.shank.length_m,
        "thigh_m": body.thigh.length_m,
        "hat_m": body.hat.length_m,
        "head_m": 0.13 * scenario.subject.height_m,
        "device_ground_x_m": ground_x_m,
        "seat_height_m": None,
        "foot_heel_m": body.foot.heel_m,
        "foot_toe_m": body.foot.toe_m,
    }


def run_result(prediction: Prediction, name: str | None = None) -> RunResult:
    """The results-folder view of a prediction (its chain, device and drawing data)."""
    sc = prediction.scenario
    body = three_link_body(sc.subject)
    if sc.device is None:
        chain = human_chain(body)
        spec = None
        ground = None
    else:
        ground = float(prediction.summary["device_ground_x_m"])
        closed = closed_chain(sc, body)
        chain, spec = split_device_chain(closed.chain, np.array([ground, 0.0, 0.0]))
    time = np.asarray(prediction.trajectory["time_s"], dtype=float)
    span = float(time[-1] - time[0])
    knots = tuple(float(time[0]) + span * i / sc.segments for i in range(1, sc.segments))
    return RunResult(
        name=name or sc.name,
        trajectory=prediction.trajectory,
        summary=prediction.summary,
        geometry=geometry(sc, ground),
        chain=chain,
        device_spec=spec,
        scenario_text=sc.source_text,
        feet=Feet(body.feet_mass_kg, body.foot.com_x_m, body.foot.ankle_height_m,
                  body.foot.heel_m, body.foot.toe_m),
        joint_limits=(sc.limits.q_min, sc.limits.q_max),
        knot_times_s=knots,
    )
