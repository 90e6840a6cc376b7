"""OpenSim .mot/.sto reading and writing, ground reactions in ExternalLoads layout."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from sample_data import STS1, STS1_SHA256

from sitstand.errors import InputError
from sitstand.io.opensim_files import (
    GroundReaction,
    TimeSeries,
    coordinates_in_si,
    external_load_columns,
    read_ground_reactions,
    read_storage,
    write_coordinates,
    write_external_loads,
    write_external_loads_xml,
    write_storage,
)


def sts1() -> Path:
    return STS1


HAND_WRITTEN = """Coordinates
version=1
nRows=3
nColumns=4
inDegrees=yes
endheader
time\tknee_angle_r\tpelvis_ty\tknee_angle_r_beta
0.00\t90.0\t0.70\t1.5707963267948966
0.01\t45.0\t0.80\t0.7853981633974483
0.02\t0.0\t0.90\t0.0
"""


def test_reads_a_hand_written_file_and_converts_by_the_stated_rules(tmp_path):
    p = tmp_path / "tiny.mot"
    p.write_text(HAND_WRITTEN)
    s = read_storage(p)
    assert s.names == ("knee_angle_r", "pelvis_ty", "knee_angle_r_beta")
    assert s.in_degrees is True and s.name == "Coordinates"
    np.testing.assert_array_equal(s.time, [0.0, 0.01, 0.02])
    np.testing.assert_array_equal(s["knee_angle_r"], [90.0, 45.0, 0.0])
    si = coordinates_in_si(s)
    np.testing.assert_allclose(si["knee_angle_r"], [np.pi / 2, np.pi / 4, 0.0], rtol=1e-15)
    np.testing.assert_array_equal(si["pelvis_ty"], [0.7, 0.8, 0.9])  # metres, untouched
    np.testing.assert_array_equal(si["knee_angle_r_beta"], s["knee_angle_r_beta"])  # radians
    assert s.sample_interval() == pytest.approx(0.01)


def test_written_then_read_round_trips_exactly(tmp_path):
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.001, 0.02, 50))
    data = rng.normal(size=(50, 4)) * 10.0 ** rng.integers(-8, 8, size=(50, 4))
    s = TimeSeries(t, ("a", "b_tx", "c", "d"), data, in_degrees=True, name="Coordinates",
                   header={"OpenSimVersion": "4.5"})
    p = write_storage(tmp_path / "x.mot", s)
    back = read_storage(p)
    np.testing.assert_array_equal(back.time, s.time)
    np.testing.assert_array_equal(back.data, s.data)
    assert back.names == s.names and back.in_degrees is True
    assert back.header["OpenSimVersion"] == "4.5"


def test_sts1_reads_with_its_documented_facts_and_round_trips():
    path = sts1()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == STS1_SHA256
    s = read_storage(path)
    assert s.n_samples == 861 and len(s.names) == 35 and s.in_degrees is True
    assert s.time[0] == 0.0 and s.time[-1] == pytest.approx(8.6)
    assert s.sample_interval() == pytest.approx(0.01)
    si = coordinates_in_si(s)
    # The README's radians trap: *_beta is radians although the header says degrees.
    for side in ("r", "l"):
        np.testing.assert_allclose(si[f"knee_angle_{side}_beta"], si[f"knee_angle_{side}"],
                                   atol=1e-8)
    np.testing.assert_array_equal(si["pelvis_ty"], s["pelvis_ty"])


def test_sts1_written_then_read_is_identical(tmp_path):
    s = read_storage(sts1())
    back = read_storage(write_storage(tmp_path / "copy.mot", s))
    np.testing.assert_array_equal(back.data, s.data)
    np.testing.assert_array_equal(back.time, s.time)
    assert back.names == s.names


def test_write_coordinates_writes_degrees_and_reads_back_to_si(tmp_path):
    t = np.linspace(0, 1, 11)
    q = {"knee": np.sin(t), "hip": np.cos(t), "pelvis_ty": 0.9 + 0.1 * t}
    written = write_coordinates(tmp_path / "q.mot", t, q)
    assert written.in_degrees
    assert "inDegrees=yes" in (tmp_path / "q.mot").read_text()
    si = coordinates_in_si(read_storage(tmp_path / "q.mot"))
    for k, v in q.items():
        np.testing.assert_allclose(si[k], v, rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("Coordinates\nversion=1\ntime\ta\n0\t1\n", "no 'endheader'"),
        ("x\nendheader\nt\ta\n0\t1\n", "first column is 't'"),
        ("x\nnRows=2\nendheader\ntime\ta\n0\t1\n", "nRows=2 but there are 1"),
        ("x\nnColumns=3\nendheader\ntime\ta\n0\t1\n", "nColumns=3 but there are 2"),
        ("x\nendheader\ntime\ta\n0\t1\n0.01\n", "line 5 has 1 values, expected 2"),
        ("x\nendheader\ntime\ta\n0\tabc\n", "'abc' is not a number"),
        ("x\nendheader\ntime\ta\n0\t1\n0\t2\n", "time not strictly increasing"),
    ],
)
def test_bad_files_give_one_line_errors_naming_the_file(tmp_path, text, expected):
    p = tmp_path / "bad.mot"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        read_storage(p)
    message = str(err.value)
    assert message.startswith("bad.mot:") and expected in message and "\n" not in message


def test_missing_columns_and_uneven_sampling_are_named(tmp_path):
    s = TimeSeries(np.array([0.0, 0.01, 0.03]), ("a",), np.zeros((3, 1)), source="f.mot")
    with pytest.raises(InputError, match=r"^f.mot: missing columns 'b', 'c'$"):
        s.require("a", "b", "c")
    with pytest.raises(InputError, match=r"^f.mot: non-uniform sampling"):
        s.sample_interval()


def test_ground_reactions_round_trip_in_external_loads_layout(tmp_path):
    rng = np.random.default_rng(7)
    t = np.arange(20) * 0.001
    loads = {k: GroundReaction(rng.normal(size=(20, 3)), rng.normal(size=(20, 3)),
                               rng.normal(size=(20, 3))) for k in ("r", "l", "chair")}
    write_external_loads(tmp_path / "grf.mot", t, loads)
    s = read_storage(tmp_path / "grf.mot")
    assert s.in_degrees is False
    assert set(external_load_columns("r_")) <= set(s.names)
    assert "l_ground_force_vy" in s.names and "chair_ground_torque_z" in s.names
    back = read_ground_reactions(s)
    assert set(back) == {"r", "l", "chair"}
    for k, v in loads.items():
        np.testing.assert_array_equal(back[k].force, v.force)
        np.testing.assert_array_equal(back[k].point, v.point)
        np.testing.assert_array_equal(back[k].torque, v.torque)
    xml = write_external_loads_xml(tmp_path / "loads.xml", "grf.mot",
                                   {"r": "calcn_r", "l": "calcn_l"}).read_text()
    assert "<force_identifier>r_ground_force_v</force_identifier>" in xml
    assert "<applied_to_body>calcn_l</applied_to_body>" in xml


def test_single_unprefixed_body_and_an_incomplete_set(tmp_path):
    t = np.arange(3.0)
    z = np.zeros((3, 3))
    s = write_external_loads(tmp_path / "one.mot", t, {"": GroundReaction(z, z, z)})
    assert s.names[0] == "ground_force_vx"
    assert set(read_ground_reactions(s)) == {""}
    broken = TimeSeries(t, ("ground_force_vx", "ground_force_vy"), np.zeros((3, 2)),
                        source="g.mot")
    with pytest.raises(InputError, match=r"^g.mot: missing columns 'ground_force_vz'"):
        read_ground_reactions(broken)
