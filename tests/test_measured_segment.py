"""Finding rises in sit–stand–sit recordings (STS1, synthetic trials with force plates)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from sample_data import STS1

from sitstand.errors import InputError
from sitstand.io.opensim_files import (
    GroundReaction,
    TimeSeries,
    coordinates_in_si,
    read_storage,
    write_external_loads,
)
from sitstand.measured.segment import find_rises, segment_file, segment_recording

# README: standing phases (knee_angle_r < 30°) start at about these times.
README_STANDING_STARTS = (0.77, 2.44, 4.09, 5.61, 7.24)


def sts1_path() -> Path:
    return STS1


def test_sts1_every_rise_and_only_rises():
    s = read_storage(sts1_path())
    rises = segment_recording(s)
    assert len(rises) == 5
    knee = np.degrees(coordinates_in_si(s)["knee_angle_r"])
    at = {round(t, 2): k for t, k in zip(s.time, knee)}
    for rise, standing in zip(rises, README_STANDING_STARTS):
        assert rise.start_s <= rise.seat_off_s < rise.phase2_end_s < rise.end_s
        assert rise.seat_off_s < standing <= rise.end_s + 0.01
        assert at[round(rise.start_s, 2)] > 80  # seated by the README's knee criterion
        assert at[round(rise.seat_off_s, 2)] > 80
        assert at[round(rise.end_s, 2)] < 30  # standing
        assert rise.peak_velocity_m_s > 1.0  # going up: a sit-down would be negative
        assert 0.4 < rise.duration_s < 1.2
    assert rises[0].truncated and not any(r.truncated for r in rises[1:])


def _synthetic_trial(n_rises=2, dt=0.01, rate_force=None):
    """A smooth sit-stand-sit trial: hip height, trunk angle, and chair/feet forces.

    Each 3 s cycle: seated until 0.5 s, trunk swings forward 0.5-1.0 s, the hip rises
    (seat-off at 1.0 s exactly) to 1.6 s, stands, sits back down 2.2-2.8 s.
    """
    t = np.arange(0, 3.0 * n_rises, dt)
    def smooth(x):  # 0 -> 1 minimum-jerk step on [0, 1]
        x = np.clip(x, 0, 1)
        return 10 * x**3 - 15 * x**4 + 6 * x**5
    phase = t % 3.0
    up = smooth((phase - 1.0) / 0.6) - smooth((phase - 2.2) / 0.6)
    hip_y = 0.5 + 0.4 * up
    trunk = -0.6 * (smooth((phase - 0.5) / 0.5) - smooth((phase - 1.3) / 0.4))
    trunk -= -0.6 * (smooth((phase - 2.2) / 0.3) - smooth((phase - 2.5) / 0.3))
    weight = 700.0
    chair = np.where(up <= 0, 0.7 * weight * (1 - smooth((phase - 0.5) / 0.5)), 0.0)
    # the chair unloads completely at seat-off (1.0 s into each cycle) and is loaded again
    # after the sit-down.
    chair = np.where((phase > 2.8), 0.7 * weight, chair)
    feet = weight - chair + 300.0 * np.exp(-(((phase - 1.15) / 0.08) ** 2))
    return t, hip_y, trunk, chair, feet


def test_synthetic_seat_off_from_the_chair_plate_and_from_kinematics():
    t, hip_y, trunk, chair, feet = _synthetic_trial()
    from_plates = find_rises(t, hip_y, trunk_angle=trunk, chair_force_y=chair,
                             feet_force_y=feet, source="synthetic")
    assert len(from_plates) == 2
    # The chair force 490 (1 - s((t - 0.5)/0.5)) N, s the minimum-jerk step, falls below
    # max(20 N, 5 % of 700 N) = 35 N where s = 13/14, i.e. (solved here) at 0.5 + 0.5 x:
    x = np.linspace(0, 1, 100001)
    x35 = x[np.argmax(10 * x**3 - 15 * x**4 + 6 * x**5 > 1 - 35 / 490)]
    for k, r in enumerate(from_plates):
        assert r.seat_off_source == "chair force"
        assert r.seat_off_s == pytest.approx(3.0 * k + 0.5 + 0.5 * x35, abs=0.011)
        assert r.phase2_end_s == pytest.approx(3.0 * k + 1.15, abs=0.02)  # foot-force spike
        assert r.start_s == pytest.approx(3.0 * k + 0.5, abs=0.06)  # trunk swing onset
        assert r.end_s == pytest.approx(3.0 * k + 1.6, abs=0.08)
    kinematic = find_rises(t, hip_y, trunk_angle=trunk)
    for k, r in enumerate(kinematic):
        assert r.seat_off_source == "hip vertical velocity"
        # 20 % of the peak velocity of a minimum-jerk rise is reached ~0.09 of its duration
        # after it starts (1.0 s): 1.0 + 0.6 * 0.09
        assert r.seat_off_s == pytest.approx(3.0 * k + 1.05, abs=0.03)
    feet_only = find_rises(t, hip_y, trunk_angle=trunk, feet_force_y=feet)
    assert [r.seat_off_source for r in feet_only] == ["foot force peak"] * 2
    assert feet_only[1].seat_off_s == pytest.approx(4.15, abs=0.02)


def test_no_rise_is_an_error_naming_the_source():
    t = np.arange(0, 3, 0.01)
    with pytest.raises(InputError, match=r"^quiet.mot: no rise found \(the hip centre moves"):
        find_rises(t, 0.5 + 0.01 * np.sin(t), source="quiet.mot")
    # Only a sit-down (standing -> seated): no upward passage.
    down = 0.9 - 0.4 * np.clip(t - 1, 0, 1)
    with pytest.raises(InputError, match="never passes upward"):
        find_rises(t, down, source="down.mot")


def _motion_table(t, hip_y, trunk, source="m.mot"):
    return TimeSeries.from_columns(
        t, {"pelvis_tilt": np.zeros_like(t), "pelvis_ty": hip_y + 0.07849,
            "lumbar_extension": np.degrees(trunk)},
        in_degrees=True, source=source)


def test_force_file_and_motion_file_together(tmp_path):
    t, hip_y, trunk, chair, feet = _synthetic_trial()
    from sitstand.io.opensim_files import write_storage
    write_storage(tmp_path / "m.mot", _motion_table(t, hip_y, trunk))
    tf = np.arange(0, t[-1] + 1e-9, 0.001)  # forces at 1 kHz
    z = np.zeros((tf.size, 3))

    def at_1khz(f):
        out = z.copy()
        out[:, 1] = np.interp(tf, t, f)
        return out

    write_external_loads(tmp_path / "grf.mot", tf, {
        "chair": GroundReaction(at_1khz(chair), z, z),
        "r": GroundReaction(at_1khz(feet / 2), z, z),
        "l": GroundReaction(at_1khz(feet / 2), z, z)})
    rises = segment_file(tmp_path / "m.mot", tmp_path / "grf.mot")
    assert [r.seat_off_source for r in rises] == ["chair force"] * 2
    assert rises[0].seat_off_s == pytest.approx(0.90, abs=0.011)
    # Forces that stop before the motion does: mismatched sampling, one line.
    short = tf < 3.0
    write_external_loads(tmp_path / "short.mot", tf[short], {
        "chair": GroundReaction(at_1khz(chair)[short], z[short], z[short])})
    with pytest.raises(InputError, match=r"^short.mot: mismatched sampling: covers 0.000-2.999"):
        segment_file(tmp_path / "m.mot", tmp_path / "short.mot")


def test_motion_without_pelvis_height_is_named():
    s = TimeSeries.from_columns(np.arange(20) * 0.01, {"knee_angle_r": np.zeros(20)},
                                in_degrees=True, source="nohip.mot")
    with pytest.raises(InputError, match=r"^nohip.mot: missing column 'pelvis_ty'"):
        segment_recording(s)


def run_cli(*args):
    return subprocess.run([sys.executable, "-c", "from sitstand.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=120)


def test_cli_segment_table_and_json():
    path = str(sts1_path())
    out = run_cli("segment", path, "--json")
    assert out.returncode == 0, out.stderr
    rises = json.loads(out.stdout)
    assert len(rises) == 5
    assert all({"start_s", "seat_off_s", "end_s"} <= set(r) for r in rises)
    table = run_cli("segment", path)
    assert table.returncode == 0 and "seat-off" in table.stdout and "hip velocity" in table.stdout


def test_cli_segment_bad_input_exit_2_one_line(tmp_path):
    bad = tmp_path / "flat.mot"
    t = np.arange(0, 2, 0.01)
    from sitstand.io.opensim_files import write_storage
    write_storage(bad, _motion_table(t, 0.5 + 0 * t, 0 * t, source=str(bad)))
    out = run_cli("segment", str(bad))
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "flat.mot: no rise found" in out.stderr
