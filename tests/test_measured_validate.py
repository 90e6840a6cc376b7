"""Prediction against measurement (issue 7 part 5): ``validate_motion`` and ``sitstand validate``.

The .mot → inverse-dynamics round trip of a predicted motion is in
``test_measured_inverse.py``; here the predicted.mot written by the results folder is
checked to map back to the predicted angles.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from sample_data import STS1

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.cli import main
from sitstand.dynamics.compiled import InverseDynamics
from sitstand.errors import InputError
from sitstand.io.opensim_files import (
    GroundReaction,
    TimeSeries,
    read_storage,
    write_external_loads,
    write_storage,
)
from sitstand.io.results_folder import MARKER
from sitstand.measured.compare import time_normalise
from sitstand.measured.inverse import rise_inverse_dynamics
from sitstand.measured.mapping import map_to_three_links
from sitstand.measured.segment import segment_recording
from sitstand.measured.validate import (
    FIGURES,
    GRF_MODEL,
    GRF_PLATES,
    choose_rise,
    validate_motion,
    write_validation,
)
from sitstand.scenarios.scenario import HUMAN_JOINTS

SUBJECT = Subject(mass_kg=70.0, height_m=1.75)  # STS1 holds no anthropometrics: assumed
CURVES = [f"{j}_{k}" for k in ("angle", "rate", "torque") for j in HUMAN_JOINTS] + [
    "grf_vertical"]
FAST = 'name = "fast"\nmodel = "human"\nstarts = 2\n' \
       '[boundary]\nq_start_deg = [63.0, 110.0, -113.0]\nq_end_deg = [90.0, 0.0, 0.0]\n'


def need_sts1() -> Path:
    return STS1


@pytest.fixture(scope="module")
def sts1_validation():
    return validate_motion(need_sts1(), subject=SUBJECT, starts=2, processes=1)


def run_cli(*args: str) -> int:
    try:
        main(list(args))
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def numbers(value):
    """Every number in a JSON-ready structure."""
    if isinstance(value, dict):
        for v in value.values():
            yield from numbers(v)
    elif isinstance(value, list):
        for v in value:
            yield from numbers(v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value


# ---------------------------------------------------------------- STS1 end to end


def test_default_rise_is_the_first_whose_start_is_seated(sts1_validation):
    v = sts1_validation
    rises = segment_recording(read_storage(STS1))
    assert rises[0].truncated and not rises[1].truncated  # rise 1 begins at t = 0
    assert v.choice.number == 2 and v.choice.rise == rises[1]
    assert "first whose start is seated" in v.choice.reason
    # Asked for explicitly, rise 1 is taken and said to be cut.
    first = choose_rise(rises, 1, "STS1.mot")
    assert first.rise == rises[0] and "phase 1 is cut" in first.reason
    with pytest.raises(InputError, match=r"^--rise: STS1.mot has 5 rises, no rise 6$"):
        choose_rise(rises, 6, "STS1.mot")


def test_prediction_starts_and_ends_on_the_measured_states(sts1_validation):
    v = sts1_validation
    assert v.success
    tr, dyn = v.prediction.trajectory, v.measured
    q = np.column_stack([tr[f"{j}_q_rad"] for j in HUMAN_JOINTS])
    qd = np.column_stack([tr[f"{j}_qd_rad_s"] for j in HUMAN_JOINTS])
    np.testing.assert_allclose(q[[0, -1]], dyn.q[[0, -1]], atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], dyn.qd[[0, -1]], atol=1e-6)
    assert tr["time_s"][-1] == pytest.approx(dyn.time[-1] - dyn.time[0], abs=1e-12)
    assert dyn.time[0] == pytest.approx(v.choice.rise.seat_off_s)
    assert dyn.time[-1] == pytest.approx(v.choice.rise.end_s)


def test_predicted_torques_are_the_inverse_dynamics_of_the_predicted_motion(sts1_validation):
    # An independent formulation: the compiled recursion on the reported q, q', q''.
    tr = sts1_validation.prediction.trajectory
    Q, QD, QDD = (np.column_stack([tr[f"{j}_{s}"] for j in HUMAN_JOINTS])
                  for s in ("q_rad", "qd_rad_s", "qdd_rad_s2"))
    tau, _, _ = InverseDynamics.build(human_chain(three_link_body(SUBJECT)), jit=False)(
        Q, QD, QDD)
    predicted = np.column_stack([tr[f"{j}_tau_Nm"] for j in HUMAN_JOINTS])
    np.testing.assert_allclose(predicted, tau, atol=1e-6)


def test_record_has_the_keys_and_finite_numbers(sts1_validation):
    rec = sts1_validation.record
    assert set(rec) >= {"meta", "curves", "summary", "prediction"}
    assert list(rec["curves"]) == CURVES
    for name, c in rec["curves"].items():
        for key in ("rmse", "correlation", "peak_predicted_pct", "peak_measured_pct",
                    "peak_lag_pct", "peak_predicted", "peak_measured"):
            assert isinstance(c[key], float) and math.isfinite(c[key]), (name, key)
        assert len(c["percent"]) == len(c["predicted"]) == len(c["measured"]) == 101
    meta = rec["meta"]
    assert meta["grf_source"] == GRF_MODEL and meta["forces"] is None
    assert meta["rise"]["number"] == 2 and meta["success"] is True
    assert meta["duration_s"] == pytest.approx(meta["rise"]["end_s"] - meta["rise"]["seat_off_s"])
    assert meta["scenario"]["limits_widened"] == []  # STS1's poses lie inside "unaided"
    assert all(math.isfinite(x) for x in numbers(rec))
    json.dumps(rec, allow_nan=False)


def test_knee_angle_and_torque_correlate_with_the_measurement(sts1_validation):
    # Observed (rise 2, 70 kg, 1.75 m): knee angle r = 0.996 (0.994-0.996 over the five
    # rises), RMSE 3.8 deg; knee torque r = 0.91 (0.83-0.91). Both curves share their
    # end points, so any smooth monotone extension correlates well; the thresholds catch
    # a prediction made with other boundary values or duration (re-solving the "unaided"
    # build's 2 s, Table 3.2 boundary gives r = 0.65-0.70 for the knee angle).
    c = sts1_validation.record["curves"]
    assert c["knee_angle"]["correlation"] > 0.98
    assert c["knee_angle"]["rmse"] < 10.0
    assert c["knee_torque"]["correlation"] > 0.75
    # Recomputed here from the raw series: the record's knee-angle RMSE.
    v = sts1_validation
    tr = v.prediction.trajectory
    _, p = time_normalise(tr["time_s"], np.degrees(tr["knee_q_rad"]))
    _, m = time_normalise(v.measured.time, np.degrees(v.measured.q[:, 1]))
    assert c["knee_angle"]["rmse"] == pytest.approx(float(np.sqrt(np.mean((p - m) ** 2))))


def test_results_folder_and_predicted_mot(sts1_validation, tmp_path):
    out = write_validation(tmp_path / "val", sts1_validation)
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([*FIGURES, "validation.json", "predicted.mot", MARKER])
    assert [p.name for p in tmp_path.iterdir()] == ["val"]  # no partial folder left
    for fig in FIGURES:
        assert (out / fig).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = json.loads((out / "validation.json").read_text())
    assert back["curves"]["knee_angle"]["rmse"] == pytest.approx(
        sts1_validation.record["curves"]["knee_angle"]["rmse"])
    mapped = map_to_three_links(read_storage(out / "predicted.mot"))
    tr = sts1_validation.prediction.trajectory
    q = np.column_stack([tr[f"{j}_q_rad"] for j in HUMAN_JOINTS])
    np.testing.assert_allclose(mapped.q, q, atol=1e-9)
    with pytest.raises(InputError, match="folder exists"):
        write_validation(tmp_path / "val", sts1_validation)
    (out / "stale.txt").write_text("old")  # not sitstand's: --overwrite refuses
    with pytest.raises(InputError, match=r"did not write \(stale.txt\)"):
        write_validation(tmp_path / "val", sts1_validation, overwrite=True)
    (out / "stale.txt").unlink()
    (out / "angles.png").write_text("old")
    write_validation(tmp_path / "val", sts1_validation, overwrite=True)
    assert (out / "angles.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["val"]


def test_force_plates_are_the_measured_vertical_force(tmp_path):
    # A foot plate carrying exactly the force the model implies for the measured motion:
    # the comparison then uses the plates, and model vs plates agree (same motion, the
    # spline fitted on a different span only).
    s = read_storage(need_sts1())
    m = map_to_three_links(s)
    full = rise_inverse_dynamics(m.time, m.q, SUBJECT)
    n = s.n_samples
    plate = GroundReaction(np.column_stack([full.grf, np.zeros(n)]), np.zeros((n, 3)),
                           np.zeros((n, 3)))
    write_external_loads(tmp_path / "grf.mot", s.time, {"feet": plate})
    v = validate_motion(STS1, tmp_path / "grf.mot", subject=SUBJECT, starts=1, processes=1)
    assert v.grf_source == GRF_PLATES and v.record["meta"]["forces"] == "grf.mot"
    assert v.choice.rise.seat_off_source == "foot force peak"
    np.testing.assert_allclose(v.measured_grf_y, np.interp(v.measured.time, s.time,
                                                           full.grf[:, 1]))
    plates = v.record["measured_model_vs_plates"]
    assert plates["rmse"] < 0.01 * full.body_weight_n and plates["correlation"] > 0.999


# ---------------------------------------------------------------- the command


def test_cli_end_to_end_json_and_folder_rules(tmp_path, capsys):
    need_sts1()
    scenario = tmp_path / "fast.toml"
    scenario.write_text(FAST)
    out = tmp_path / "out"
    args = ["validate", "--motion", str(STS1), "--mass", "70", "--height", "1.75",
            "--scenario", str(scenario), "--out", str(out)]
    assert run_cli(*args, "--json") == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["meta"]["rise"]["number"] == 2 and "percent" not in printed["curves"][
        "knee_angle"]
    saved = json.loads((out / "validation.json").read_text())
    assert saved["curves"]["knee_angle"]["rmse"] == printed["curves"]["knee_angle"]["rmse"]
    assert saved["meta"]["scenario"]["name"] == "fast"
    assert run_cli(*args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "folder exists" in err and "\n" not in err
    assert run_cli(*args, "--overwrite", "--rise", "3") == 0
    assert "rise 3 as asked" in capsys.readouterr().out
    assert json.loads((out / "validation.json").read_text())["meta"]["rise"]["number"] == 3


def test_cli_solver_failure_exits_1_and_still_writes_the_json(tmp_path, capsys):
    need_sts1()
    weak = tmp_path / "weak.toml"
    weak.write_text(FAST.replace("starts = 2", "starts = 1")
                    + "[limits]\ntorque_max_Nm = { knee = 5.0 }\n")
    out = tmp_path / "out"
    code = run_cli("validate", "--motion", str(STS1), "--mass", "70", "--height", "1.75",
                   "--scenario", str(weak), "--out", str(out))
    assert code == 1
    assert "solver failed" in capsys.readouterr().err
    rec = json.loads((out / "validation.json").read_text())
    assert rec["meta"]["success"] is False and rec["meta"]["status"] != "solved"


# ---------------------------------------------------------------- bad input


def sts1_without(tmp_path: Path, drop: str) -> Path:
    s = read_storage(need_sts1())
    keep = [i for i, n in enumerate(s.names) if n != drop]
    cut = TimeSeries(s.time, tuple(s.names[i] for i in keep), s.data[:, keep], s.in_degrees,
                     s.name)
    return write_storage(tmp_path / f"no_{drop}.mot", cut)


def bad(capsys, tmp_path, *extra: str, motion: Path | None = None) -> str:
    code = run_cli("validate", "--motion", str(motion or STS1), "--mass", "70",
                   "--height", "1.75", "--out", str(tmp_path / "never"), *extra)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.startswith("error: ") and "\n" not in err
    assert not (tmp_path / "never").exists()
    return err


def test_missing_columns_are_named(tmp_path, capsys):
    err = bad(capsys, tmp_path, motion=sts1_without(tmp_path, "knee_angle_l"))
    assert err == "error: no_knee_angle_l.mot: missing column 'knee_angle_l'"
    err = bad(capsys, tmp_path, motion=sts1_without(tmp_path, "pelvis_ty"))
    assert "no_pelvis_ty.mot: missing column 'pelvis_ty'" in err


def test_no_rise_found(tmp_path, capsys):
    s = read_storage(need_sts1())
    seated = TimeSeries(s.time[:200], s.names, np.repeat(s.data[:1], 200, axis=0),
                        s.in_degrees, s.name)
    path = write_storage(tmp_path / "seated.mot", seated)
    assert "seated.mot: no rise found" in bad(capsys, tmp_path, motion=path)


def test_mismatched_sampling_of_the_forces(tmp_path, capsys):
    s = read_storage(need_sts1())
    half = s.n_samples // 2
    z = np.zeros((half, 3))
    load = GroundReaction(np.column_stack([z[:, 0], np.full(half, 700.0), z[:, 0]]), z, z)
    write_external_loads(tmp_path / "short.mot", s.time[:half], {"feet": load})
    err = bad(capsys, tmp_path, "--forces", str(tmp_path / "short.mot"))
    assert "short.mot: mismatched sampling" in err


def test_other_bad_input(tmp_path, capsys):
    need_sts1()
    assert "--rise: STS1.mot has 5 rises, no rise 9" in bad(capsys, tmp_path, "--rise", "9")
    assert "--scenario: 'aided'" in bad(capsys, tmp_path, "--scenario", "aided")
    assert "--scenario: 'nonesuch'" in bad(capsys, tmp_path, "--scenario", "nonesuch")
    assert "missing.mot: no such file" in bad(capsys, tmp_path, motion=tmp_path / "missing.mot")
    code = run_cli("validate", "--motion", str(STS1), "--mass", "-3", "--height", "1.75",
                   "--out", str(tmp_path / "never"))
    assert code == 2 and "--mass: must be within 20-250 kg" in capsys.readouterr().err
    assert "--height: must be within" in bad(capsys, tmp_path, "--height", "17")
