"""The stick-figure animation (GIF) and the strip of snapshots (PNG, like thesis Fig. 3.8).

Both draw :class:`~sitstand.report.drawing.StickFrames`: shank, thigh, trunk and head,
the device (shoulders to its ground point), the ground, the chair's seat, the feet, the
centre of mass, and the ground reactions as arrows at the centre of pressure and at the
device's tip (one scale for the whole run, stated in the legend).

Matplotlib draws off screen (``Figure`` with the Agg canvas, no pyplot state); Pillow
writes the GIF (one 64-colour palette for all frames).  Every frame carries its time, the
time as % of the rise, the phase (seat-off, rising, end of rise, standing:
:mod:`sitstand.report.phases`) and a progress bar, so no two frames are identical (Pillow
merges identical consecutive GIF frames, which would change the frame count).

**Real time**: the GIF plays as long as the motion lasts.  Frame k, at time t_k, is shown
from the midpoint with the frame before to the midpoint with the frame after (the first
from t_0, the last until t_N), rounded to the GIF's unit of 10 ms on the running total,
so the delays add up to the motion's duration (within 5 ms).  Browsers show a delay
under 20 ms as 100 ms, so the frame count is capped to keep every delay at 20 ms or more
(:data:`MIN_FRAME_INTERVAL_S` between frames: 51 frames for a 2 s rise).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.text import Text
from PIL import Image

from sitstand.report.drawing import StickFrames, frame_times, stick_frames
from sitstand.report.phases import Phases, phases
from sitstand.report.run import RunResult

BODY = "#1f4e79"
DEVICE = "#c55a11"
FORCE = "#2e7d32"
MIN_FRAME_INTERVAL_S = 0.04
"""The least time between two frames of the GIF, s (half of it is the first and the last
frame's delay, which browsers honour from 20 ms on)."""


def real_time_frames(duration_s: float, n_frames: int) -> int:
    """The frame count used: ``n_frames``, capped so that frames are at least
    :data:`MIN_FRAME_INTERVAL_S` apart over ``duration_s`` (and at least 2)."""
    most = 1 + int(np.floor(duration_s / MIN_FRAME_INTERVAL_S + 1e-9))
    return max(2, min(int(n_frames), most))


def frame_delays_ms(times: np.ndarray) -> list[int]:
    """Each frame's display time, ms, multiples of 10: frame k from the midpoint with
    frame k − 1 to the midpoint with frame k + 1 (the ends from the first and until the
    last time), rounded on the running total, so the delays add up to the span."""
    t = np.asarray(times, dtype=float) - float(times[0])
    edges = np.concatenate([[0.0], 0.5 * (t[:-1] + t[1:]), [t[-1]]])
    centis = np.round(edges * 100.0).astype(int)
    return [int(d) * 10 for d in np.diff(centis)]


class _Pose:
    """The artists of one stick figure on an axes; :meth:`show` moves them to frame k."""

    def __init__(self, ax: Axes, frames: StickFrames, label_time: bool = True,
                 timing: Phases | None = None) -> None:
        self.frames = frames
        self.timing = timing
        x0, x1, y0, y1 = frames.bounds
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for side in ("top", "right", "left", "bottom"):
            ax.spines[side].set_visible(False)
        # ground, feet and chair (fixed)
        ax.axhline(0.0, color="0.35", lw=1.5, zorder=1)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, -y0, color="0.9", zorder=0))
        heel, toe = frames.foot
        ax.plot([heel, toe], [0.01, 0.01], color=BODY, lw=5, solid_capstyle="round", zorder=3)
        front, back = frames.seat_x
        h = frames.seat_height
        ax.add_patch(Rectangle((back, h - 0.04), front - back, 0.04, color="0.6", zorder=1))
        for x in (back + 0.02, front - 0.02):
            ax.plot([x, x], [0.0, h - 0.04], color="0.6", lw=2, zorder=1)
        ax.plot([back + 0.02, back + 0.02], [h, h + 0.35], color="0.6", lw=2, zorder=1)
        # the figure
        (self.body,) = ax.plot([], [], "-o", color=BODY, lw=4, ms=5, zorder=5,
                               solid_capstyle="round")
        self.head = Circle((0.0, 0.0), frames.head_radius, color=BODY, zorder=5)
        ax.add_patch(self.head)
        (self.com,) = ax.plot([], [], "o", mfc="white", mec="k", ms=7, zorder=6)
        self.device = None
        if frames.tip is not None:
            (self.device,) = ax.plot([], [], "-", color=DEVICE, lw=3, zorder=4)
        self.arrows = ax.quiver(
            np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), angles="xy", scale_units="xy",
            scale=1.0, color=FORCE, width=0.012, zorder=7,
        )
        self.text: Text | None = None
        self.bar: Line2D | None = None
        if label_time:
            self.text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
            (self.bar,) = ax.plot([], [], color=BODY, lw=3, transform=ax.transAxes)

    @property
    def moving(self) -> list[Artist]:
        """The artists that change from frame to frame (drawn over a fixed background)."""
        artists: list[Artist] = [self.body, self.head, self.com, self.arrows]
        artists += [a for a in (self.device, self.text, self.bar) if a is not None]
        return artists

    def show(self, k: int) -> None:
        f = self.frames
        chain = np.vstack([f.ankle[k], f.knee[k], f.hip[k], f.shoulder[k]])
        self.body.set_data(chain[:, 0], chain[:, 1])
        self.head.center = (float(f.head_centre[k, 0]), float(f.head_centre[k, 1]))
        self.com.set_data([f.com[k, 0]], [f.com[k, 1]])
        origins = [f.feet_point[k]]
        vectors = [f.feet_force[k] * f.arrow_m_per_N]
        if self.device is not None and f.tip is not None and f.tip_force is not None:
            self.device.set_data([f.shoulder[k, 0], f.tip[k, 0]], [f.shoulder[k, 1], f.tip[k, 1]])
            origins.append(f.tip[k])
            vectors.append(f.tip_force[k] * f.arrow_m_per_N)
        else:
            origins.append(f.feet_point[k])
            vectors.append(np.zeros(2))
        o, v = np.array(origins), np.array(vectors)
        self.arrows.set_offsets(o)
        self.arrows.set_UVC(v[:, 0], v[:, 1])
        if self.text is not None and self.bar is not None:
            # the frame number keeps every frame distinct, however close the times
            text = f"t = {f.time[k]:.2f} s   ({k + 1}/{f.n_frames})"
            if self.timing is not None:
                pct = float(self.timing.percent(f.time[k]))
                text += (f"\n{pct:.0f} % of the {self.timing.movement}: "
                         f"{self.timing.phase(float(f.time[k]))}")
            self.text.set_text(text)
            span = f.time[-1] - f.time[0]
            share = (f.time[k] - f.time[0]) / span if span > 0 else 1.0
            self.bar.set_data([0.02, 0.02 + 0.96 * share], [0.01, 0.01])


def _legend_text(frames: StickFrames) -> str:
    if frames.arrow_m_per_N <= 0:
        return "no ground reactions given"
    newtons = 0.1 / frames.arrow_m_per_N
    return f"arrows: ground reactions, 0.1 m = {newtons:.0f} N"


def write_animation(
    path: str | Path, run: RunResult, n_frames: int = 40, dpi: int = 80
) -> StickFrames:
    """Write the animation as a real-time GIF from the first to the last sample.

    Args:
        n_frames: frames wanted; capped by :func:`real_time_frames` for a short motion.

    Returns:
        the drawing data of the frames (what was drawn, for checks).
    """
    time = np.asarray(run.trajectory["time_s"], dtype=float)
    count = real_time_frames(float(time[-1] - time[0]), n_frames)
    frames = stick_frames(run, frame_times(time, count))
    x0, x1, y0, y1 = frames.bounds
    width = 4.5
    fig = Figure(figsize=(width, max(2.5, width * (y1 - y0) / (x1 - x0))), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.text(0.98, 0.97, f"{run.name}\n{_legend_text(frames)}\nplays in real time",
            transform=ax.transAxes, ha="right", va="top", fontsize=7, color="0.3")
    pose = _Pose(ax, frames, timing=phases(run))
    # Blitting: the ground, chair and labels are drawn once; each frame restores that
    # background and draws only the moving artists (7x faster than redrawing all).
    for artist in pose.moving:
        artist.set_animated(True)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images: list[Image.Image] = []
    palette: Image.Image | None = None
    for k in range(frames.n_frames):
        pose.show(k)
        canvas.restore_region(background)
        for artist in pose.moving:
            ax.draw_artist(artist)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3])
        if palette is None:  # one palette for all frames, from the first (all colours in it)
            palette = rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
    images[0].save(str(path), save_all=True, append_images=images[1:],
                   duration=frame_delays_ms(frames.time), loop=0, optimize=False)
    return frames


def write_snapshots(path: str | Path, run: RunResult, n_snapshots: int = 6, dpi: int = 100) -> (
        StickFrames):
    """Write a strip of ``n_snapshots`` poses side by side, as one PNG: at even times from
    seat-off to the end of the rise (a sit-down: from leaving standing to seat contact),
    not over the standing tail."""
    timing = phases(run)
    times = np.linspace(timing.start_s, timing.end_s, max(1, int(n_snapshots)))
    frames = stick_frames(run, times)
    x0, x1, y0, y1 = frames.bounds
    panel = 2.0
    height = panel * (y1 - y0) / (x1 - x0)
    fig = Figure(figsize=(panel * frames.n_frames, height + 0.7), dpi=dpi)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, frames.n_frames, squeeze=False)[0]
    for k, ax in enumerate(axes):
        pose = _Pose(ax, frames, label_time=False)
        pose.show(k)
        t = float(frames.time[k])
        ax.set_title(f"t = {t:.2f} s\n{float(timing.percent(t)):.0f} %: {timing.phase(t)}",
                     fontsize=9)
    fig.suptitle(f"{run.name}: {'sit to stand' if timing.rising else 'stand to sit'}, "
                 f"% of the {timing.movement} ({_legend_text(frames)})", fontsize=10)
    fig.savefig(str(path), dpi=dpi, bbox_inches="tight")
    return frames


__all__ = ["MIN_FRAME_INTERVAL_S", "frame_delays_ms", "real_time_frames", "write_animation",
           "write_snapshots"]
