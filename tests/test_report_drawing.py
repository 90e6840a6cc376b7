"""The stick figure: its geometry against the chain's kinematics, the GIF and the strip."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from PIL import Image
from report_synthetic import GROUND_X, aided_run, compare_folder, unaided_run

from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.report.animation import write_animation, write_snapshots
from sitstand.report.drawing import ARROW_MAX_M, frame_times, stick_frames


def _frames_by_chain(chain, q: np.ndarray) -> np.ndarray:
    """Ground positions (N, n+1, 2) of frames 1..n and the end frame, by sitstand's DH FK."""
    qs = ca.SX.sym("q", chain.n)
    points = ca.horzcat(*[f.p[:2] for f in forward_kinematics(chain, qs)])
    f = ca.Function("fk", [qs], [ca.vec(points)]).map(q.shape[0])
    return np.asarray(f(q.T)).T.reshape(q.shape[0], -1, 2)


def test_drawing_agrees_with_the_chains_kinematics():
    run = unaided_run(samples=41)
    q = np.column_stack([run.trajectory[f"{j}_q_rad"] for j in ("ankle", "knee", "hip")])
    by_chain = _frames_by_chain(run.chain, q)  # ankle, knee, hip origins, then shoulders
    drawn = stick_frames(run)
    for k, points in enumerate((drawn.ankle, drawn.knee, drawn.hip, drawn.shoulder)):
        assert np.abs(points - by_chain[:, k]).max() < 1e-12
    # the head sits on the trunk's axis above the shoulders
    trunk = (drawn.shoulder - drawn.hip) / run.geometry["hat_m"]
    assert np.abs(drawn.head_centre - drawn.shoulder - 0.125 * trunk).max() < 1e-12
    # the seat is at the hip's first height, under the thighs
    assert drawn.seat_height == pytest.approx(drawn.hip[0, 1])
    assert drawn.seat_x[1] < drawn.hip[0, 0] < drawn.seat_x[0]


def test_device_drawn_from_the_shoulders_to_its_ground_point():
    run = aided_run(samples=31)
    drawn = stick_frames(run)
    assert drawn.tip is not None and np.all(drawn.tip == [GROUND_X, 0.0])
    # the device's coordinate comes from the DH loop closure; the drawing from planar trig
    assert np.abs(drawn.device_length - run.trajectory["device_q_m"]).max() < 1e-9
    # arrows: one scale for the run, the largest force drawn ARROW_MAX_M long
    lengths = np.concatenate([np.linalg.norm(drawn.feet_force, axis=1),
                              np.linalg.norm(drawn.tip_force, axis=1)]) * drawn.arrow_m_per_N
    assert lengths.max() == pytest.approx(ARROW_MAX_M)
    assert np.all(drawn.feet_point[:, 1] == 0.0)
    assert np.abs(drawn.feet_point[:, 0] - run.trajectory["cop_x_m"]).max() < 1e-12


@pytest.mark.parametrize("n_frames", [2, 13, 250])  # 250: more than a real-time GIF can show
def test_gif_has_the_frames_asked_and_the_head_rises(tmp_path, n_frames):
    run = unaided_run()
    frames = write_animation(tmp_path / "a.gif", run, n_frames=n_frames)
    # at most one frame per 40 ms of the 2 s rise (real time: browsers slow shorter delays)
    expected = min(n_frames, 51)
    assert frames.n_frames == expected
    n_frames = expected
    assert frames.time[0] == run.trajectory["time_s"][0]
    assert frames.time[-1] == run.trajectory["time_s"][-1]
    head = frames.head_centre[:, 1]
    assert head[-1] > head[0] + 0.3  # seated to standing: the head rises by ~0.5 m
    with Image.open(tmp_path / "a.gif") as gif:
        assert gif.format == "GIF" and gif.n_frames == n_frames
        gif.seek(n_frames - 1)
        assert gif.size[0] > 100 and gif.size[1] > 100


def test_the_results_folders_animations(tmp_path_factory):
    out, runs, frames = compare_folder(tmp_path_factory)
    for name, run in runs.items():
        with Image.open(out / name / "animation.gif") as gif:
            assert gif.n_frames == frames
        drawn = stick_frames(run, frame_times(run.trajectory["time_s"], frames))
        assert drawn.head_centre[-1, 1] > drawn.head_centre[0, 1] + 0.3


def test_snapshot_strip(tmp_path):
    run = aided_run(samples=51)
    frames = write_snapshots(tmp_path / "s.png", run, n_snapshots=5)
    assert frames.n_frames == 5 and np.all(np.diff(frames.head_centre[:, 1]) > 0)
    with Image.open(tmp_path / "s.png") as image:
        width, height = image.size
        assert width > 2 * height  # a strip
        pixels = np.asarray(image.convert("L"))
        assert pixels.std() > 10  # something drawn


def _delays_ms(path) -> list[int]:
    with Image.open(path) as gif:
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(int(gif.info["duration"]))
    return delays


@pytest.mark.parametrize(("duration", "samples", "n_frames"),
                         [(2.0, 201, 40), (0.56, 57, 40), (3.3, 100, 24), (1.234, 30, 7)])
def test_the_gif_plays_in_real_time(tmp_path, duration, samples, n_frames):
    """The GIF's delays add up to the motion's duration; none is below the 20 ms that
    browsers honour; frames are at least 40 ms apart, so a short motion gets fewer."""
    run = unaided_run(samples=samples, duration=duration)
    frames = write_animation(tmp_path / "a.gif", run, n_frames=n_frames)
    delays = _delays_ms(tmp_path / "a.gif")
    span = float(run.trajectory["time_s"][-1] - run.trajectory["time_s"][0])
    assert len(delays) == frames.n_frames == min(n_frames, int(span / 0.04 + 1e-9) + 1)
    assert abs(sum(delays) - 1000.0 * span) <= 5.0
    assert min(delays) >= 20
    # each frame is shown around its own time: its start is within 10 ms of the midpoint
    starts = np.cumsum([0, *delays[:-1]]) / 1000.0
    mids = np.concatenate([[0.0], 0.5 * (frames.time[1:] + frames.time[:-1]) - frames.time[0]])
    assert np.abs(starts - mids).max() <= 0.0101


def test_each_frame_is_labelled_with_its_time_and_phase():
    from matplotlib.figure import Figure

    from sitstand.report.animation import _Pose
    from sitstand.report.phases import phases

    run = unaided_run(samples=201, duration=2.0, window=(0, 201))
    frames = stick_frames(run, frame_times(run.trajectory["time_s"], 5))
    fig = Figure()
    pose = _Pose(fig.add_subplot(), frames, timing=phases(run))
    texts = []
    for k in range(frames.n_frames):
        pose.show(k)
        assert pose.text is not None
        texts.append(pose.text.get_text())
    assert texts[0].startswith("t = 0.00 s") and "0 % of the rise: seat-off" in texts[0]
    assert "rising" in texts[1] and texts[-1].startswith("t = 2.00 s")
    assert len(set(texts)) == len(texts)
