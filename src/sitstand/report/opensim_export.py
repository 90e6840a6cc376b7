"""A run's OpenSim files: ``model.osim``, ``motion.mot``, ``grf.mot``, ``external_loads.xml``,
``id_setup.xml`` and ``README.txt``.

* ``model.osim`` — :func:`sitstand.io.osim_model.write_osim` of the run's human chain (and
  its device, with the tip pinned to the ground point), opening in the first pose, on a
  body ``foot`` welded to the ground at the ankle (the run's feet: their mass at their
  centre of mass; massless without ``run.feet``).  Coordinate ranges: the scenario's
  joint limits (``run.joint_limits``).
* ``motion.mot`` — the coordinates ``ankle``, ``knee``, ``hip`` (and ``shoulder``,
  ``device``) as OpenSim wants them: degrees with ``inDegrees=yes``, the device's slide in
  metres.  OpenSim's InverseDynamicsTool differentiates splines fitted to these samples,
  so the file is made for that (see :mod:`sitstand.io.opensim_check`, which measured it):

  - **dense**: where the run's samples are more than ``MAX_STEP_S`` apart, samples are
    added in between by the quintic Hermite interpolant of (q, q̇, q̈) (exact at the
    run's samples, and C² in between); the run's own samples are all kept;
  - **padded**: ``PAD_S`` of extra samples before the first and after the last, so that
    the splines' end conditions fall outside the run.  The pad *comes to a held pose*:
    it is the polynomial that leaves the end state (q and four derivatives) and comes
    to rest (derivatives zero) after P = ``PAD_S``, the pose then held.  Holding the pose
    outright would put a kink in the data at the run's end (in q̇ for a trunk moving at
    seat-off, in q⃛ even for a rise that ends at rest) and spoil OpenSim's derivatives
    there, which the blend avoids (see :func:`end_states` for the figures).

  The pad is not part of the prediction: analyse ``[time_s[0], time_s[-1]]`` (the
  ``time_range`` of ``id_setup.xml``), as :func:`motion_window` says; over the pads the
  tool reports the torques of a made-up motion.
* ``grf.mot`` — the ground reactions in OpenSim's ExternalLoads layout
  (:func:`sitstand.io.opensim_files.write_external_loads`): prefix ``feet_`` — the
  feet's reaction (``feet_grf_x_N``, ``feet_grf_y_N``) acting at the centre of pressure on
  the floor ``(cop_x_m, -h, 0)``, h the ankle's height above the floor (the floor point
  below the ankle where the centre of pressure is undefined), applied to body ``foot``;
  prefix ``device_`` — the device tip's reaction (``tip_grf_x_N``, ``tip_grf_y_N``) at its
  ground point, applied to body ``rod``.  No free moments.  Sampled at the run's times,
  with the end values held over the same pads as the motion.
* ``external_loads.xml`` — the ExternalLoads file naming ``grf.mot`` and those bodies.
* ``id_setup.xml`` — the InverseDynamicsTool's setup: this model, this motion, these
  loads, the run's time range, no filtering (the coordinates are exact), generalised
  forces to ``inverse_dynamics.sto`` (in this folder when the tool runs).
* ``README.txt`` — how to open and run it all in the OpenSim GUI, and what to expect.

What OpenSim's inverse dynamics then gives, with ``external_loads.xml``: every joint as
sitstand's (the ankle's moment is the feet's on the shank: the feet's reaction acts on the
foot, inboard of the ankle), and the device's force; the shoulder's moment 0 (the tip's
reaction is what frees it).  The feet's reaction enters none of them: the weld carries
it.  Freed from the ground (a planar joint instead of the weld), the foot's three
residual forces vanish when the reaction, its point on the floor and the feet's weight
balance what the ankle passes down, which ``tests/test_opensim_roundtrip.py`` checks.
"""

from __future__ import annotations

import math
import textwrap
from html import escape  # not xml.sax.saxutils: it imports urllib.request (30 ms)
from pathlib import Path

import numpy as np

from sitstand.dynamics.ground import Feet
from sitstand.errors import InputError
from sitstand.io.opensim_files import (
    GroundReaction,
    write_coordinates,
    write_external_loads,
    write_external_loads_xml,
)
from sitstand.io.osim_model import FOOT, device_closure, write_osim
from sitstand.report.run import (
    HUMAN_JOINTS,
    PRISMATIC,
    RunResult,
    geometry_value,
    joints_of,
    q_key,
    rate_keys,
    series,
)
from sitstand.trajectory import hermite

MAX_STEP_S = 0.001
"""Largest step between samples of ``motion.mot``, s (1 kHz).  OpenSim's quintic splines
are good to ~1e-6 N·m on a smooth rise at 100 Hz already (:mod:`.opensim_check`), but a
prediction is a cubic B-spline whose third derivative jumps at its knots, which the
splines smooth over a few samples; that error is proportional to the step (measured on
the unaided preset, at its knot t = 0.25 s: ankle 0.53 N·m at 100 Hz, 0.26 at 200 Hz,
0.11 at 500 Hz, 0.053 at 1 kHz; the median sample ~1e-7 N·m at 1 kHz)."""
PAD_S = 0.25
"""Extra time before and after the run in ``motion.mot`` and ``grf.mot``, s."""

MODEL = "model.osim"
MOTION = "motion.mot"
GRF = "grf.mot"
LOADS = "external_loads.xml"
ID_SETUP = "id_setup.xml"
README = "README.txt"
ID_OUTPUT = "inverse_dynamics.sto"


def coordinates(run: RunResult) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, np.ndarray]:
    """The model's coordinates over the run: ``(names, q, qd, qdd)``, arrays (N, n).

    With a ``device_spec`` the chain has the device's ``shoulder`` and ``device``
    coordinates; they come from the trajectory, or, where it lacks them, from the loop
    closure at each sample (:func:`~sitstand.io.osim_model.device_closure`; rates then
    unknown, so NaN).  Missing rates are NaN (the motion is then not refined).
    """
    traj = run.trajectory
    names = list(HUMAN_JOINTS)
    if run.device_spec is not None:
        names += ["shoulder", "device"]
    present = set(joints_of(traj))
    n_samples = np.asarray(traj["time_s"]).size
    closure = None
    if run.device_spec is not None and not {"shoulder", "device"} <= present:
        q_h = np.column_stack([np.asarray(traj[q_key(j)], dtype=float) for j in HUMAN_JOINTS])
        closure = np.array([device_closure(run.chain, run.device_spec, row) for row in q_h])
        closure[:, 0] = np.unwrap(closure[:, 0])
    nan = np.full(n_samples, np.nan)
    q, qd, qdd = [], [], []
    for joint in names:
        value = series(traj, q_key(joint))
        if value is None:
            assert closure is not None
            value = closure[:, names.index(joint) - 3]
        q.append(value)
        d1, d2 = series(traj, *rate_keys(joint, 1)), series(traj, *rate_keys(joint, 2))
        qd.append(nan if d1 is None or joint not in present else d1)
        qdd.append(nan if d2 is None or joint not in present else d2)
    return tuple(names), *(np.column_stack(x) for x in (q, qd, qdd))  # type: ignore[return-value]


def _pad(end: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Values of the come-to-rest polynomial at ``offsets`` (s, ≥ 0, away from the end).

    ``end`` (n, 5) is the end state (q and its first four time derivatives), taken in
    the direction away from the run (so the backward pad negates the odd derivatives).
    The polynomial (degree 9) matches it at the end and is at rest (derivatives 1–4
    zero) after ``PAD_S``, at ``q + q̇ P/2 + q̈ P²/10 + …`` (a pose near where the end
    state carries it).
    """
    P = PAD_S
    rest = end[:, 0] + end[:, 1] * P / 2 + end[:, 2] * P**2 / 10 + end[:, 3] * P**3 / 120
    at_rest = np.column_stack([rest, np.zeros((end.shape[0], 4))])
    c = hermite.coefficients(end, at_rest, P)  # (n, 10)
    return hermite.evaluate(c, (np.minimum(offsets, P) / P)[:, None], P)  # (M, n)


def end_states(time: np.ndarray, q: np.ndarray, qd: np.ndarray,
               qdd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q and its first four time derivatives at the first and the last sample, (n, 5) each.

    q, q̇, q̈ as given; the third and fourth derivatives from the quintic Hermite
    interpolant of (q, q̇, q̈) over the first and the last interval (exact for a quintic
    such as a minimum-jerk rise).  NaN rates count as zero (the pose then simply held).

    Why the pads match them: OpenSim's tool fits interpolating quintic splines, which are
    C⁴; a jump in a derivative up to the fourth where the pad meets the run rings for a
    few samples.  Measured on a 2 s minimum-jerk rise at 100 Hz (OpenSim 4.6): pose held
    outright (jump in q⃛) 0.074 N·m at the run's ends; pads matching up to q⃛ 2.4e-3
    N·m; up to the fourth derivative (what is written) 1.1e-4 N·m.
    """
    n = q.shape[1]
    first, last = np.zeros((n, 5)), np.zeros((n, 5))
    first[:, 0], last[:, 0] = q[0], q[-1]
    if not (np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))):
        return first, last
    first[:, 1], first[:, 2], last[:, 1], last[:, 2] = qd[0], qdd[0], qd[-1], qdd[-1]
    for (a, b), out, u in (((0, 1), first, 0.0), ((-2, -1), last, 1.0)):
        h = time[b] - time[a]
        c = hermite.coefficients(np.column_stack([q[a], qd[a], qdd[a]]),
                                 np.column_stack([q[b], qd[b], qdd[b]]), h)  # (n, 6)
        out[:, 3] = hermite.evaluate(c, u, h, derivative=3)
        out[:, 4] = hermite.evaluate(c, u, h, derivative=4)
    return first, last


def motion_samples(run: RunResult) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """What ``motion.mot`` holds: ``(names, time (M,), q (M, n))``, SI units.

    The run's samples, refined to steps ≤ ``MAX_STEP_S`` and padded by ``PAD_S`` at both
    ends (see the module docstring).
    """
    names, q, qd, qdd = coordinates(run)
    time = np.asarray(run.trajectory["time_s"], dtype=float)
    steps = np.diff(time)
    have_rates = bool(np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd)))
    if steps.max() > MAX_STEP_S * (1 + 1e-9) and have_rates:
        parts = [np.ceil(s / MAX_STEP_S - 1e-9).astype(int) for s in steps]
        fine = np.concatenate(
            [time[k] + np.arange(m) * steps[k] / m for k, m in enumerate(parts)] + [time[-1:]]
        )
        # the quintic Hermite interpolant of (q, q̇, q̈) on each interval between samples
        k = np.clip(np.searchsorted(time, fine, side="right") - 1, 0, time.size - 2)
        states = np.stack([q, qd, qdd], axis=-1)  # (N, n, 3)
        c = hermite.coefficients(states[:-1], states[1:], steps[:, None])  # (N - 1, n, 6)
        q_fine = hermite.evaluate(c[k], ((fine - time[k]) / steps[k])[:, None],
                                  steps[k][:, None])
        # the run's own samples exactly as given (the interpolant reproduces them anyway)
        index = np.searchsorted(fine, time)
        q_fine[index] = q
        time, q_run = fine, q_fine
    else:
        q_run = q
    first, last = float(steps[0]), float(steps[-1])
    first, last = min(first, MAX_STEP_S), min(last, MAX_STEP_S)
    before = np.arange(math.ceil(PAD_S / first - 1e-9), 0, -1) * first
    after = np.arange(1, math.ceil(PAD_S / last - 1e-9) + 1) * last
    t0, t1 = float(run.trajectory["time_s"][0]), float(run.trajectory["time_s"][-1])
    t_run = np.asarray(run.trajectory["time_s"], dtype=float)
    start, end = end_states(t_run, q, qd, qdd)
    head = _pad(start * np.array([1.0, -1.0, 1.0, -1.0, 1.0]), before)
    tail = _pad(end, after)
    all_time = np.concatenate([t0 - before, time, t1 + after])
    return names, all_time, np.vstack([head, q_run, tail])


def motion_window(run: RunResult) -> tuple[float, float]:
    """The run's own time range in ``motion.mot`` (the rest is padding), s."""
    time = np.asarray(run.trajectory["time_s"], dtype=float)
    return float(time[0]), float(time[-1])


def _held(values: np.ndarray, n_before: int, n_after: int) -> np.ndarray:
    return np.concatenate([np.repeat(values[:1], n_before, axis=0), values,
                           np.repeat(values[-1:], n_after, axis=0)])


def run_feet(run: RunResult) -> Feet:
    """The run's feet, or massless feet with the ankle on the floor (drawn heel to toe)."""
    if run.feet is not None:
        return run.feet
    return Feet(0.0, 0.0, 0.0, float(geometry_value(run, "foot_heel_m")),
                float(geometry_value(run, "foot_toe_m")))


def joint_ranges(run: RunResult) -> list[tuple[float, float]] | None:
    """``model.osim``'s human coordinate ranges: the run's joint limits, rad (or None)."""
    if run.joint_limits is None:
        return None
    low, high = (np.asarray(x, dtype=float).reshape(-1) for x in run.joint_limits)
    if low.shape != (3,) or high.shape != (3,):
        raise InputError(f"{run.name}.joint_limits: expected (q_min, q_max) of 3 joints each")
    return [(float(a), float(b)) for a, b in zip(low, high)]


def write_opensim_files(folder: Path, run: RunResult) -> list[Path]:
    """Write ``model.osim``, ``motion.mot``, ``grf.mot``, ``external_loads.xml``,
    ``id_setup.xml`` and ``README.txt`` (the loads' two files only when the run has
    ground reactions); returns the paths written."""
    names, time, q = motion_samples(run)
    feet = run_feet(run)
    model = write_osim(folder / MODEL, run.chain, name=run.name, device=run.device_spec,
                       default_q=q[np.searchsorted(time, motion_window(run)[0]), :3],
                       feet=feet, ranges=joint_ranges(run))
    motion = folder / MOTION
    write_coordinates(motion, time, {n: q[:, i] for i, n in enumerate(names)},
                      translational=[n for n in names if n in PRISMATIC])
    written = [model, motion]

    traj = run.trajectory
    t = np.asarray(traj["time_s"], dtype=float)
    n = t.size
    loads: dict[str, GroundReaction] = {}
    bodies: dict[str, str] = {}
    fx, fy = series(traj, "feet_grf_x_N"), series(traj, "feet_grf_y_N")
    if fx is not None and fy is not None:
        cop = series(traj, "cop_x_m")
        cop = np.zeros(n) if cop is None else np.where(np.isfinite(cop), cop, 0.0)
        force = np.column_stack([fx, fy, np.zeros(n)])
        # on the floor, h below the ankle (the ground frame's origin)
        point = np.column_stack([cop, np.full(n, -float(feet.ankle_height_m)), np.zeros(n)])
        loads["feet"] = GroundReaction(force, point, np.zeros((n, 3)))
        bodies["feet"] = FOOT
    tx, ty = series(traj, "tip_grf_x_N"), series(traj, "tip_grf_y_N")
    if run.device_spec is not None and tx is not None and ty is not None:
        ground = np.asarray(run.device_spec.ground_point, dtype=float)
        force = np.column_stack([tx, ty, np.zeros(n)])
        loads["device"] = GroundReaction(force, np.tile(ground, (n, 1)), np.zeros((n, 3)))
        bodies["device"] = "rod"
    if loads:
        for key, load in loads.items():
            if not (np.all(np.isfinite(load.force))):
                raise InputError(f"{run.name}.trajectory: {key} ground reaction is not finite")
        # the same pads as the motion, the end values held
        step0, step1 = t[1] - t[0], t[-1] - t[-2]  # held values: any step will do
        n0, n1 = math.ceil(PAD_S / step0 - 1e-9), math.ceil(PAD_S / step1 - 1e-9)
        padded_time = np.concatenate([t[0] - np.arange(n0, 0, -1) * step0, t,
                                      t[-1] + np.arange(1, n1 + 1) * step1])
        padded = {k: GroundReaction(_held(v.force, n0, n1), _held(v.point, n0, n1),
                                    _held(v.torque, n0, n1)) for k, v in loads.items()}
        write_external_loads(folder / GRF, padded_time, padded)
        write_external_loads_xml(folder / LOADS, GRF, bodies)
        written += [folder / GRF, folder / LOADS]
    window = motion_window(run)
    setup = folder / ID_SETUP
    setup.write_text(id_setup_xml(run.name, window, loads=bool(loads)), encoding="utf-8")
    readme = folder / README
    readme.write_text(readme_text(run, window, names, loads=bool(loads)), encoding="utf-8")
    return written + [setup, readme]


def id_setup_xml(name: str, window: tuple[float, float], loads: bool = True) -> str:
    """The InverseDynamicsTool setup of a run's folder (paths relative to the folder).

    Args:
        name: the tool's name (the run's).
        window: ``(t0, t1)`` s, the run's own time range (not the pads of ``motion.mot``).
        loads: name ``external_loads.xml`` (else the open chain's torques).
    """
    t0, t1 = window
    external = LOADS if loads else "Unassigned"
    return (
        '<?xml version="1.0" encoding="UTF-8" ?>\n'
        '<OpenSimDocument Version="40000">\n'
        f'\t<InverseDynamicsTool name="{escape(name)}">\n'
        "\t\t<!--Written by sitstand. Paths are relative to this file's folder.-->\n"
        "\t\t<results_directory>.</results_directory>\n"
        f"\t\t<model_file>{MODEL}</model_file>\n"
        "\t\t<!--The run's own time range; motion.mot is padded beyond it.-->\n"
        f"\t\t<time_range>{t0!r} {t1!r}</time_range>\n"
        "\t\t<forces_to_exclude />\n"
        f"\t\t<external_loads_file>{external}</external_loads_file>\n"
        f"\t\t<coordinates_file>{MOTION}</coordinates_file>\n"
        "\t\t<!--No filtering: the coordinates are the prediction's, exact.-->\n"
        "\t\t<lowpass_cutoff_frequency_for_coordinates>-1</lowpass_cutoff_frequency_for_coordinates>\n"
        f"\t\t<output_gen_force_file>{ID_OUTPUT}</output_gen_force_file>\n"
        "\t</InverseDynamicsTool>\n"
        "</OpenSimDocument>\n"
    )


def readme_text(run: RunResult, window: tuple[float, float], names: tuple[str, ...],
                loads: bool = True) -> str:
    """``README.txt``: what the OpenSim files are, how to run them in the GUI, what to expect."""
    t0, t1 = window
    device = run.device_spec is not None

    def item(name: str, text: str) -> str:
        return textwrap.fill(text, 79, initial_indent=f"  {name:19s} ",
                             subsequent_indent=" " * 22)

    def para(text: str) -> str:
        return textwrap.fill(text, 79, initial_indent="  ", subsequent_indent="  ")

    bodies = "foot (welded to the ground at the ankle), shank, thigh, hat" + (
        ", sleeve and rod (the device, its tip pinned to its ground point)" if device else "")
    files = [
        item(MODEL, f"the model: bodies {bodies}; coordinates {', '.join(names)} "
                    "(sitstand's joint variables).  Coordinate ranges: the scenario's joint "
                    "limits."),
        item(MOTION, f"the coordinates (degrees; the device's slide in metres) from "
                     f"{t0 - PAD_S:g} to {t1 + PAD_S:g} s.  The run is {t0:g} to {t1:g} s; "
                     f"the {PAD_S:g} s before and after it are padding for OpenSim's "
                     "splines."),
    ]
    if loads:
        files += [
            item(GRF, "the ground reactions: the feet's on body 'foot', at the centre of "
                      "pressure on the floor" + ("; the device tip's on body 'rod', at its "
                                                  "ground point." if device else ".")),
            item(LOADS, f"the ExternalLoads that apply {GRF} to the model."),
        ]
    files.append(item(ID_SETUP, "the Inverse Dynamics setup: this model and motion, the "
                                "run's time range, no filtering" +
                                (", the external loads attached." if loads else ".")))
    expect = [f"  {j + '_moment (N.m)':21s}= " + (
        f"trajectory.csv's {j}_tau_Nm" if f"{j}_tau_Nm" in run.trajectory
        else "0 (a passive joint in this scenario)") for j in HUMAN_JOINTS]
    if device:
        expect += [f"  {'device_force (N)':21s}= trajectory.csv's device_force_N",
                   f"  {'shoulder_moment':21s}= 0 (the sleeve turns freely at the shoulders)"]
    lines = [
        f"OpenSim files of the run {run.name!r}, written by sitstand.",
        "",
        "Files",
        *files,
        "",
        "In the OpenSim GUI (4.x)",
        f"  1. File > Open Model...         choose {MODEL}",
        f"  2. File > Load Motion...        choose {MOTION}, and play it",
        f"  3. Tools > Inverse Dynamics...  Load... (the settings): choose {ID_SETUP},",
        f"     then Run.  The tool writes {ID_OUTPUT} (the generalised forces)",
        "     in this folder; Tools > Plot... shows them against time.",
        para(f"Keep the time range {t0:g} to {t1:g} s: over the padding the tool sees a "
             "made-up motion and reports torques that are not the prediction's."),
        "",
        "Or from Python, in this folder:",
        "  import opensim",
        f'  opensim.InverseDynamicsTool("{ID_SETUP}").run()',
        "",
        f"What to expect in {ID_OUTPUT}, at trajectory.csv's times",
        *expect,
        para("The torques are both legs combined (one sagittal model for the two legs).  "
             "Each acts about the z axis its coordinate turns about (x forward, y up, z to "
             "the subject's right) and is positive where it would increase the coordinate.  "
             "What differs (well under 1 N.m) is OpenSim differentiating splines through "
             "the samples."),
        para("The foot is welded to the ground, as sitstand's feet rest on the floor: the "
             "feet's reaction goes into the weld and changes no joint's moment, so the "
             "ankle's is the moment the feet exert on the shank, as in sitstand."),
        "",
    ]
    return "\n".join(lines)

__all__ = [
    "GRF",
    "ID_OUTPUT",
    "ID_SETUP",
    "LOADS",
    "MAX_STEP_S",
    "MODEL",
    "MOTION",
    "PAD_S",
    "README",
    "coordinates",
    "id_setup_xml",
    "joint_ranges",
    "motion_samples",
    "motion_window",
    "readme_text",
    "run_feet",
    "write_opensim_files",
]
