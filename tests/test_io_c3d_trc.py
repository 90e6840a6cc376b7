""".trc markers and C3D (markers, analogs, force plates) readers."""

from __future__ import annotations

import numpy as np
import pytest

from sitstand.errors import InputError
from sitstand.io.c3d import Z_UP_TO_Y_UP, read_c3d, rotate_points
from sitstand.io.trc import Markers, read_trc, write_trc

TRC_TEXT = (
    "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
    "OrigDataStartFrame\tOrigNumFrames\n"
    "100\t100\t3\t2\tmm\t100\t1\t3\n"
    "Frame#\tTime\tRASI\t\t\tLASI\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0.00\t100\t900\t120\t110\t905\t-120\n"
    "2\t0.01\t101\t901\t121\t\t\t\n"
    "3\t0.02\t102\t902\t122\t112\t907\t-118\n"
)


def test_trc_hand_written_file_in_mm_reads_in_metres_with_gaps_as_nan(tmp_path):
    p = tmp_path / "small.trc"
    p.write_text(TRC_TEXT)
    m = read_trc(p)
    assert m.names == ("RASI", "LASI") and m.rate_hz == 100.0
    np.testing.assert_allclose(m.marker("RASI")[2], [0.102, 0.902, 0.122], rtol=1e-15)
    assert np.all(np.isnan(m.marker("LASI")[1]))
    np.testing.assert_allclose(m.marker("LASI")[2], [0.112, 0.907, -0.118], rtol=1e-15)
    with pytest.raises(InputError, match=r"^small.trc: missing marker 'C7'$"):
        m.marker("C7")


def test_trc_write_then_read(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(25, 3, 3))
    x[4, 1] = np.nan
    m = Markers(np.arange(25) / 60.0, ("A", "B", "C"), x, 60.0)
    for units in ("m", "mm"):
        back = read_trc(write_trc(tmp_path / f"m_{units}.trc", m, units=units))
        np.testing.assert_allclose(back.positions, x, rtol=1e-14, atol=1e-15, equal_nan=True)
        np.testing.assert_array_equal(back.time, m.time)
    exact = read_trc(tmp_path / "m_m.trc")
    np.testing.assert_array_equal(exact.positions, x)  # metres: no scaling, exact


def test_trc_bad_header_is_named(tmp_path):
    p = tmp_path / "bad.trc"
    p.write_text(TRC_TEXT.replace("\t3\t2\tmm", "\t4\t2\tmm"))
    with pytest.raises(InputError, match=r"^bad.trc: NumFrames=4 but 3 data rows$"):
        read_trc(p)


def _write_c3d(path, *, origin=(0.0, 0.0, 0.0)):
    """A small C3D written by ezc3d itself: 2 markers at 100 Hz, 7 analogs at 400 Hz,
    one type-2 force plate (channels 1-6) whose axes are the lab's (corners chosen so)."""
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d()
    n_frames, ratio = 12, 4
    rng = np.random.default_rng(1)
    points = np.ones((4, 2, n_frames))
    points[:3] = rng.uniform(-1000, 1000, size=(3, 2, n_frames))
    c["parameters"]["POINT"]["RATE"]["value"] = [100]
    c["parameters"]["POINT"]["LABELS"]["value"] = ("HEAD", "TOE")
    c["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    c["data"]["points"] = points
    n_analog = n_frames * ratio
    k = np.arange(n_analog)
    fx, fy, fz = 10.0 + 0 * k, -5.0 + 0 * k, -(600.0 + 5.0 * k)  # plate frame: z down
    mx, my, mz = 3.0e4 + 100 * k, -2.0e4 + 0 * k, 1.0e3 + 0 * k  # N·mm
    analogs = np.zeros((1, 7, n_analog))
    analogs[0, :6] = [fx, fy, fz, mx, my, mz]
    analogs[0, 6] = np.sin(k)
    c["parameters"]["ANALOG"]["RATE"]["value"] = [100 * ratio]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ("Fx", "Fy", "Fz", "Mx", "My", "Mz", "EMG")
    c["parameters"]["ANALOG"]["UNITS"]["value"] = ["N", "N", "N", "Nmm", "Nmm", "Nmm", "V"]
    c["data"]["analogs"] = analogs
    fp = c["parameters"]["FORCE_PLATFORM"]
    fp["USED"]["value"] = [1]
    fp["TYPE"]["value"] = [2]
    # Corners 1..4 in the plate's +x+y, -x+y, -x-y, +x-y quadrants, plate centre (250, 300)
    # in the lab; listing them so makes the plate's x = lab x, y = -lab y, z = -lab z.
    corners = np.array([[500, 0, 0], [0, 0, 0], [0, 600, 0], [500, 600, 0]], float).T
    fp["CORNERS"]["value"] = corners.reshape(3, 4, 1)
    fp["ORIGIN"]["value"] = np.array(origin, float).reshape(3, 1)
    fp["CHANNEL"]["value"] = np.arange(1, 7).reshape(6, 1)
    fp["CAL_MATRIX"]["value"] = np.zeros((6, 6, 1))
    c.write(str(path))
    plate_local = np.column_stack([fx, fy, fz, mx, my, mz])
    return points, analogs, plate_local


def test_c3d_markers_analogs_and_force_plate(tmp_path):
    path = tmp_path / "trial.c3d"
    points, analogs, local = _write_c3d(path)
    data = read_c3d(path)
    m = data.markers
    assert m.names == ("HEAD", "TOE") and m.rate_hz == 100.0
    np.testing.assert_allclose(m.positions, np.transpose(points[:3], (2, 1, 0)) / 1000.0,
                               atol=1e-7)  # C3D stores floats (single precision)
    np.testing.assert_allclose(m.time, np.arange(12) / 100.0)
    a = data.analogs
    assert a.names[:3] == ("Fx", "Fy", "Fz") and a.n_samples == 48
    np.testing.assert_allclose(a["EMG"], analogs[0, 6], atol=1e-6)
    np.testing.assert_allclose(a.time, np.arange(48) / 400.0)

    assert len(data.plates) == 1
    plate = data.plates[0]
    fx, fy, fz, mx, my, mz = local.T
    # Independent: plate -> lab is diag(1, -1, -1); force on the subject, lab frame, N.
    np.testing.assert_allclose(plate.force, np.column_stack([fx, -fy, -fz]), rtol=1e-6)
    # Centre of pressure with a zero ORIGIN: (-My/Fz, Mx/Fz) in the plate frame (mm), then
    # to the lab about the plate centre.
    cop_plate = np.column_stack([-my / fz, mx / fz])
    cop_lab = np.column_stack([250 + cop_plate[:, 0], 300 - cop_plate[:, 1]]) / 1000.0
    np.testing.assert_allclose(plate.cop[:, :2], cop_lab, rtol=1e-6)
    np.testing.assert_allclose(plate.cop[:, 2], 0.0, atol=1e-9)
    # Free moment about the CoP: Tz = Mz - x_cop Fy + y_cop Fx (plate frame), N·m.
    tz_plate = (mz - cop_plate[:, 0] * fy + cop_plate[:, 1] * fx) / 1000.0
    np.testing.assert_allclose(plate.free_moment[:, 2], -tz_plate, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(plate.corners[0], [0.5, 0.0, 0.0])
    reaction = plate.ground_reaction()
    assert reaction.force.shape == (48, 3)


def test_c3d_not_a_c3d_is_named(tmp_path):
    p = tmp_path / "junk.c3d"
    p.write_bytes(b"not a c3d file at all" * 10)
    with pytest.raises(InputError, match=r"^junk.c3d: not a readable C3D file"):
        read_c3d(p)
    with pytest.raises(InputError, match="no such file"):
        read_c3d(tmp_path / "absent.c3d")


def test_z_up_to_y_up_is_a_proper_rotation_mapping_up_to_up():
    R = Z_UP_TO_Y_UP
    np.testing.assert_allclose(R @ R.T, np.eye(3))
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(rotate_points(R, [0.0, 0.0, 1.0]), [0.0, 1.0, 0.0])
    np.testing.assert_allclose(rotate_points(R, [1.0, 0.0, 0.0]), [1.0, 0.0, 0.0])
