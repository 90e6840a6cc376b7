"""OpenSim coordinates -> the study's (θ1, θ2, θ3): signs, offsets, invariances, STS1."""

from __future__ import annotations

import numpy as np
import pytest
from sample_data import STS1

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.errors import InputError
from sitstand.io.opensim_files import TimeSeries, read_storage, write_coordinates
from sitstand.measured.mapping import (
    LAI_ARNOLD_2017,
    coordinates_from_three_links,
    hat_direction,
    hip_height,
    map_to_three_links,
    recorded_hip_height,
)
from sitstand.measured.segment import segment_recording

NAMES = ["pelvis_tilt", "lumbar_extension"] + [
    f"{b}_{s}" for b in ("hip_flexion", "knee_angle", "ankle_angle") for s in ("r", "l")]


def sts1():
    return read_storage(STS1)


def table(**deg) -> TimeSeries:
    """A one-sample coordinates table in degrees; unspecified coordinates are 0."""
    cols = {n: np.atleast_1d(np.asarray(deg.get(n, 0.0), dtype=float)) for n in NAMES}
    n = len(next(iter(cols.values())))
    cols = {k: np.broadcast_to(v, (n,)) for k, v in cols.items()}
    return TimeSeries.from_columns(np.arange(n) * 0.01, cols, in_degrees=True, source="t.mot")


def deg(m) -> np.ndarray:
    return np.degrees(m.q)


def test_reference_pose_and_the_hat_offset_by_hand():
    m = map_to_three_links(table())
    # Hip -> lumbar (-0.044424, 0.15999) plus lumbar -> shoulder (0.003155, 0.3715):
    # w = (-0.041269, 0.531490), 94.440° from x; the thigh is at 90°, so
    # θ3 = atan(0.041269 / 0.53149) = 4.43998°.
    np.testing.assert_allclose(deg(m)[0], [90.0, 0.0, 4.43998], atol=1e-4)
    np.testing.assert_allclose(deg(map_to_three_links(table(), trunk="torso"))[0], [90, 0, 0],
                               atol=1e-12)


@pytest.mark.parametrize("theta1", ["chain", "foot-flat"])
def test_signs_of_each_coordinate(theta1):
    base = deg(map_to_three_links(table(), theta1=theta1))[0]
    knee = deg(map_to_three_links(table(knee_angle_r=30, knee_angle_l=30, ankle_angle_r=30,
                                        ankle_angle_l=30), theta1=theta1))[0]
    # Knee flexion with thigh and foot kept still (the ankle dorsiflexes as much): θ2 = +30
    # and the shank tips forward, θ1 = 90 - 30; the thigh stays vertical (θ1 + θ2 = 90).
    np.testing.assert_allclose(knee - base, [-30, 30, 0], atol=1e-9)
    dorsi = deg(map_to_three_links(table(ankle_angle_r=10, ankle_angle_l=10,
                                         pelvis_tilt=-10), theta1=theta1))[0]
    # Dorsiflexion with a flat foot tips the shank forward: θ1 = 90 - 10.
    assert dorsi[0] == pytest.approx(80.0, abs=1e-9)
    hip = deg(map_to_three_links(table(hip_flexion_r=20, hip_flexion_l=20, pelvis_tilt=-20),
                                 theta1=theta1))[0]
    # Hip flexion with the thigh kept still (pelvis tilts forward): trunk comes to the
    # thigh, θ3 falls by 20; θ1, θ2 unchanged.
    np.testing.assert_allclose(hip - base, [0, 0, -20], atol=1e-9)


def test_invariances_rigid_rotations():
    # Rotating pelvis + trunk about the hip, thigh fixed: θ3 follows the rotation exactly.
    a = deg(map_to_three_links(table(pelvis_tilt=-25, hip_flexion_r=25, hip_flexion_l=25,
                                     lumbar_extension=-15)))[0]
    b = deg(map_to_three_links(table(pelvis_tilt=-35, hip_flexion_r=35, hip_flexion_l=35,
                                     lumbar_extension=-15)))[0]
    np.testing.assert_allclose(b - a, [0, 0, -10], atol=1e-9)
    # Tilting the whole body about the ankle (pelvis tilt, the rest relative) changes θ1
    # alone with the chain rule.
    c = deg(map_to_three_links(table(pelvis_tilt=7, knee_angle_r=40, knee_angle_l=40,
                                     hip_flexion_r=50, hip_flexion_l=50)))[0]
    d = deg(map_to_three_links(table(pelvis_tilt=12, knee_angle_r=40, knee_angle_l=40,
                                     hip_flexion_r=50, hip_flexion_l=50)))[0]
    np.testing.assert_allclose(d - c, [5, 0, 0], atol=1e-9)


def test_left_right_mean_and_one_side():
    s = table(knee_angle_r=40, knee_angle_l=60)
    assert deg(map_to_three_links(s, side="mean"))[0, 1] == pytest.approx(50)
    assert deg(map_to_three_links(s, side="r"))[0, 1] == pytest.approx(40)
    assert deg(map_to_three_links(s, side="l"))[0, 1] == pytest.approx(60)
    right_only = TimeSeries.from_columns(
        [0.0], {n: [0.0] for n in NAMES if not n.endswith("_l")}, in_degrees=True,
        source="r.mot")
    map_to_three_links(right_only, side="r")
    with pytest.raises(InputError, match=r"^r.mot: missing columns 'hip_flexion_l', "
                                         r"'knee_angle_l', 'ankle_angle_l'$"):
        map_to_three_links(right_only)


@pytest.mark.parametrize("trunk", ["hip-shoulder", "torso"])
@pytest.mark.parametrize("theta1", ["chain", "foot-flat"])
def test_inverse_mapping_round_trips_through_a_mot_file(tmp_path, trunk, theta1):
    rng = np.random.default_rng(5)
    t = np.linspace(0, 2, 201)
    q = np.column_stack([np.radians(63 + 27 * t / 2), np.radians(110 * (1 - t / 2)),
                         np.radians(-113 * (1 - t / 2))]) + 0.01 * rng.normal(size=(201, 3))
    tilt = np.radians(-20 * np.sin(np.pi * t / 2))
    coords = coordinates_from_three_links(q, pelvis_tilt=tilt, trunk=trunk)
    write_coordinates(tmp_path / "pred.mot", t, coords)
    back = map_to_three_links(read_storage(tmp_path / "pred.mot"), theta1=theta1, trunk=trunk)
    np.testing.assert_allclose(back.q, q, atol=1e-12)
    np.testing.assert_allclose(back.foot_pitch, 0.0, atol=1e-12)


def test_hat_direction_is_the_hip_to_shoulder_line_of_the_model():
    # Independent: place the model's joints explicitly with 2-D rotation matrices.
    rng = np.random.default_rng(2)
    tilt, lumbar = rng.uniform(-0.8, 0.5, 50), rng.uniform(-0.9, 0.3, 50)
    g = LAI_ARNOLD_2017

    def R(a):
        return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    for p, lum, alpha in zip(tilt, lumbar, hat_direction(tilt, tilt + lumbar)):
        pelvis_origin = np.array([0.3, 0.9])
        hip = pelvis_origin + R(p) @ g.hip_in_pelvis
        lumbar_joint = pelvis_origin + R(p) @ g.lumbar_in_pelvis
        shoulder = lumbar_joint + R(p) @ R(lum) @ g.shoulder_in_torso
        d = shoulder - hip
        assert alpha == pytest.approx(np.arctan2(d[1], d[0]), abs=1e-12)


def test_bad_choices_are_named():
    with pytest.raises(InputError, match="^side:"):
        map_to_three_links(table(), side="both")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="^trunk:"):
        map_to_three_links(table(), trunk="spine")  # type: ignore[arg-type]


def test_sts1_standing_is_near_upright_and_foot_stays_flat():
    s = sts1()
    rises = segment_recording(s)
    m = map_to_three_links(s)
    standing = np.array([deg(m)[int(round(r.end_s / 0.01))] for r in rises])
    # Seen at the end of each rise: θ1 86.2-88.6°, θ2 8.7-12.6°, θ3 -13.7 to -7.4°.
    # Tolerances: the knee never straightens in this trial (README: 5-10° at best), and
    # each rise ends with the hip still ~10° flexed before the next sit-down.
    assert np.all(np.abs(standing[:, 0] - 90) < 5)
    assert np.all((standing[:, 1] > 0) & (standing[:, 1] < 15))
    assert np.all(np.abs(standing[:, 2]) < 15)
    # Foot pitch implied by the chain: mean -0.2°, sd 3.5° (a wrong pelvis-tilt sign would
    # make it swing by twice the tilt, ±60°).
    fp = np.degrees(m.foot_pitch)
    assert abs(fp.mean()) < 2 and fp.std() < 5 and np.ptp(fp) < 20
    # Seated at t = 0: knee ~93°, HAT leaning forward of the thigh.
    assert deg(m)[0, 1] == pytest.approx(93.2, abs=0.5)


def test_sts1_hip_height_from_mapped_angles_tracks_the_recording():
    s = sts1()
    recorded = recorded_hip_height(s)
    chain = human_chain(three_link_body(Subject(mass_kg=70, height_m=1.75)))
    model = hip_height(chain, map_to_three_links(s).q)
    # Closed form for the 3R chain: y = l1 sin θ1 + l2 sin(θ1 + θ2).
    body = three_link_body(Subject(mass_kg=70, height_m=1.75))
    q = map_to_three_links(s).q
    closed = body.shank.length_m * np.sin(q[:, 0]) + body.thigh.length_m * np.sin(q[:, 0] + q[:, 1])
    np.testing.assert_allclose(model, closed, atol=1e-12)
    r = np.corrcoef(model, recorded)[0, 1]
    diff = (model - recorded) - np.mean(model - recorded)
    rmse = np.sqrt(np.mean(diff ** 2))
    # Seen: r = 0.9996, RMSE 0.027 m after removing the 0.18 m offset; the model's
    # excursion is 0.417 m against 0.486 m recorded (the subject looks taller than 1.75 m).
    assert r > 0.999
    assert rmse < 0.035
    assert 0.75 < np.ptp(model) / np.ptp(recorded) < 1.0
    # pelvis_ty alone (no hip-offset correction) tracks less well but still closely.
    assert np.corrcoef(model, s["pelvis_ty"])[0, 1] > 0.99
