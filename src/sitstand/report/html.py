"""``report.html``: one self-contained page (no script, no network, images inlined).

Sections: the result in words (:mod:`sitstand.report.verdict`), the design (when
given), the physical validity, the key numbers in plain language with their units
(:mod:`sitstand.report.labels`; the raw ``summary.json`` key in each row's ``title``),
the comparison (when given), how to read the numbers and figures (both legs combined,
the sign convention, % of the rise, body weights, the literature bands, the kinks at the
spline knots), then per run its scenario (the TOML as written), its subject (body mass,
height, sex and the three links), the animation, the snapshot strip and its figures;
then an appendix with every summary key raw, and the solver's log.  Every image is a
``data:`` URI (PNG, and the GIF), so the page reads offline and can be mailed as one
file.  Every ``<img>`` carries ``data-kind`` = ``figure``, ``animation`` or
``snapshots`` (what the browser test looks for).
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.report.figures import CAPTIONS, TAIL_PCT
from sitstand.report.labels import LABELS, Label, shown_value
from sitstand.report.literature import (
    SIGN_CONVENTION,
    YOSHIOKA_2007,
    both_legs_band,
    per_leg_extension,
)
from sitstand.report.phases import STANDING_TOLERANCE_DEG, phases
from sitstand.report.run import (
    HUMAN_JOINTS,
    RunResult,
    body_mass_kg,
    body_weight_N,
    effort_key,
    json_ready,
    series,
)
from sitstand.report.verdict import verdict_sentences

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 980px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .5em 0 1em; font-size: .9em; }
th, td { border: 1px solid #ccc; padding: .2em .6em; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f0f3f7; }
pre { background: #f6f8fa; border: 1px solid #ddd; padding: .7em; overflow-x: auto;
      font-size: .85em; max-height: 30em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(460px, 1fr));
        gap: 0 1em; }
figcaption { font-size: .9em; color: #555; }
.files { font-size: .85em; color: #555; }
.invalid { background: #fde8e8; border: 1px solid #c62828; color: #8e0000; padding: .6em; }
.valid { background: #e8f5e9; border: 1px solid #2e7d32; color: #1b5e20; padding: .6em; }
ul.verdict { background: #f0f3f7; border-left: 4px solid #1f4e79; padding: .6em 1em .6em 2em;
             font-size: 1.05em; }
th[title] { cursor: help; }
"""


@dataclass(frozen=True)
class RunPage:
    """What the page shows of one run: the run and the image files drawn for it.

    Attributes:
        run: the prediction.
        figures: PNG files in report order.
        animation: the GIF, or None.
        snapshots: the snapshot strip PNG, or None.
        folder: where its files are, relative to the report (``""`` for the same folder).
    """

    run: RunResult
    figures: Sequence[Path] = field(default_factory=tuple)
    animation: Path | None = None
    snapshots: Path | None = None
    folder: str = ""


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (PNG or GIF by its suffix)."""
    kind = {".png": "image/png", ".gif": "image/gif"}[path.suffix.lower()]
    return f"data:{kind};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _format(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "—" if not math.isfinite(value) else f"{value:.4g}"
    if isinstance(value, list | tuple):
        return json.dumps(json_ready(value))
    return str(value)


def flatten(value: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings as one level with dotted keys (``solver.status``)."""
    out: dict[str, Any] = {}
    for key, v in value.items():
        name = f"{prefix}{key}"
        if isinstance(v, Mapping):
            out.update(flatten(v, name + "."))
        else:
            out[name] = v
    return out


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = []
    for row in rows:
        cells = [f"<th>{_esc(row[0])}</th>"]
        for v in row[1:]:
            numeric = isinstance(v, int | float) and not isinstance(v, bool)
            cells.append(f'<td class="num">{_esc(_format(v))}</td>' if numeric
                         else f"<td>{_esc(_format(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def validity_section(pages: Sequence[RunPage]) -> str:
    """The verdict first: per run, whether every physical check passed on the dense grid
    (and the first that failed), then the checks' table (``summary["validity"]``)."""
    out = ['<section id="validity"><h2>Physical validity</h2>']
    rows: list[list[Any]] = []
    for page in pages:
        s = page.run.summary
        checks = s.get("validity")
        if not isinstance(checks, list):
            continue
        name = page.run.name
        if s.get("first_failed_check"):
            out.append(f'<p class="invalid" data-verdict="invalid">{_esc(name)}: physically '
                       f"invalid — {_esc(s['first_failed_check'])}</p>")
        elif checks:
            out.append(f'<p class="valid" data-verdict="valid">{_esc(name)}: all '
                       f"{sum(bool(c.get('applies', True)) for c in checks)} physical checks "
                       "pass on the dense grid (feet "
                       f"{_esc(s.get('feet', 'contact'))}).</p>")
        else:
            out.append(f'<p class="invalid" data-verdict="unchecked">{_esc(name)}: not '
                       f"audited (the solver did not succeed: {_esc(s.get('status'))}).</p>")
        for c in checks:
            limit = c.get("limit")
            if isinstance(limit, list):  # a [low, high] window, as people read it
                limit = "[" + ", ".join(f"{float(v):.4g}" for v in limit) + "]"
            rows.append([c.get("name"), name, "pass" if c.get("ok") else "FAIL",
                         c.get("worst"), limit, c.get("unit"), c.get("at_time_s"),
                         "yes" if c.get("applies", True) else "no (scenario)",
                         c.get("detail", "")])
    if rows:  # the checks' table open only when one failed
        failed = any(r[2] == "FAIL" for r in rows)
        out.append(f"<details{' open' if failed else ''}><summary>the {len(rows)} checks, "
                   "worst values and limits</summary>")
        out.append(_table(["check", "run", "result", "worst", "limit", "unit", "at t (s)",
                           "applies", "detail"], rows))
        out.append("</details>")
    out.append("</section>")
    return "".join(out)


def metrics_table(summaries: Mapping[str, Mapping[str, Any]]) -> str:
    """The summaries side by side, raw: one row per (dotted) key, one column per run (the
    validity list has its own section).  The report's appendix."""
    flat = {name: flatten(json_ready({k: v for k, v in s.items() if k != "validity"}))
            for name, s in summaries.items()}
    keys: list[str] = []
    for f in flat.values():
        keys += [k for k in f if k not in keys]
    rows = [[k, *(flat[n].get(k) for n in flat)] for k in keys]
    return _table(["summary.json key", *flat], rows)


def _cell(value: Any, digits: int = 4) -> str:
    numeric = isinstance(value, int | float) and not isinstance(value, bool)
    if numeric and isinstance(value, float) and math.isfinite(value):
        return f'<td class="num">{_esc(f"{value:.{digits}g}")}</td>'
    return f'<td class="num">{_esc(_format(value))}</td>' if numeric else (
        f"<td>{_esc(_format(value))}</td>")


def _labelled_row(key: str, label: Label, values: Sequence[Any]) -> str:
    cells = "".join(_cell(shown_value(key, v), label.digits) for v in values)
    return (f'<tr data-key="{_esc(key)}"><th title="{_esc(key)}">{_esc(label.text)}</th>'
            f"<td>{_esc(label.unit)}</td>{cells}</tr>")


def key_numbers_table(pages: Sequence[RunPage]) -> str:
    """The labelled summary keys (plain name, unit, one column per run; the raw key in the
    row's ``title`` and ``data-key``), plus the rise's duration and the feet's peak force
    in body weights, computed from the trajectory and the body mass."""
    flat = {p.run.name: flatten(json_ready({k: v for k, v in p.run.summary.items()
                                            if k != "validity"})) for p in pages}
    head = "".join(f"<th>{_esc(n)}</th>" for n in flat)
    rows = []
    timing = [phases(p.run) for p in pages]
    rows.append(_labelled_row("(trajectory: seat-off to standing)",
                              Label("rise: seat-off to standing (joints within "
                                    f"{STANDING_TOLERANCE_DEG:g}° of standing)", "s", digits=3),
                              [ph.movement_s for ph in timing]))
    for key, label in LABELS.items():
        values = [flat[n].get(key) for n in flat]
        if all(v is None for v in values):
            continue
        rows.append(_labelled_row(key, label, values))
        if key == "feet_grf_vertical_N.max":
            weights = [body_weight_N(p.run) for p in pages]
            in_bw = [v / w if isinstance(v, int | float) and w else None
                     for v, w in zip(values, weights)]
            rows.append(_labelled_row("feet_grf_vertical_N.max / (body mass × g)",
                                      Label("feet: peak vertical ground force", "body weights",
                                            digits=3), in_bw))
    return (f'<table id="key-numbers"><thead><tr><th>measure</th><th>unit</th>{head}</tr>'
            f"</thead><tbody>{''.join(rows)}</tbody></table>")


def comparison_table(comparison: Mapping[str, Any]) -> str:
    """The comparison's scalars with their labels (a reduction shown as a change)."""
    rows = []
    for key, value in comparison.items():
        if isinstance(value, Mapping):
            continue
        label = LABELS.get(key, Label(key))
        value = ", ".join(value) if isinstance(value, list) and all(
            isinstance(v, str) for v in value) and value else value
        rows.append(_labelled_row(key, label, [json_ready(value)]))
    return ('<table id="comparison-numbers"><thead><tr><th>measure</th><th>unit</th>'
            f"<th>value</th></tr></thead><tbody>{''.join(rows)}</tbody></table>")


def verdict_section(pages: Sequence[RunPage], comparison: Mapping[str, Any] | None) -> str:
    """The result in words, first on the page (:func:`verdict_sentences`)."""
    sentences = verdict_sentences([p.run for p in pages], comparison)
    items = "".join(f"<li>{_esc(s)}</li>" for s in sentences)
    alarms = []  # a physically invalid or unaudited run is said before anything else
    for page in pages:
        s = page.run.summary
        if s.get("first_failed_check"):
            alarms.append(f'<p class="invalid" data-verdict="invalid">{_esc(page.run.name)}: '
                          f"physically invalid — {_esc(s['first_failed_check'])}</p>")
    return (f'<section id="verdict"><h2>Result</h2>{"".join(alarms)}'
            f'<ul class="verdict">{items}</ul></section>')


def _literature_table(pages: Sequence[RunPage]) -> str:
    """Each run's peak extension (ankle: plantarflexion) moment per leg and kg, from its
    trajectory, against Yoshioka 2007's ranges of the same."""
    rows = []
    for joint in HUMAN_JOINTS:
        band = both_legs_band(joint)
        values: list[Any] = []
        for p in pages:
            tau = series(p.run.trajectory, effort_key(joint))
            mass = body_mass_kg(p.run)
            values.append(None if tau is None or mass is None else
                          float(np.max(per_leg_extension(joint, tau / mass))))
        lo, hi = band.per_leg
        what = "plantarflexion" if joint == "ankle" else "extension"
        rows.append([f"{joint}: peak {what} moment per leg", *values, f"{lo:g} to {hi:g}",
                     f"{band.low:g} to {band.high:g}"])
    header = ["N·m/kg", *(p.run.name for p in pages), "Yoshioka 2007, per leg",
              "drawn band, both legs, our signs"]
    return _table(header, rows)


def reading_section(pages: Sequence[RunPage]) -> str:
    """How to read the numbers and the figures (the conventions the page uses)."""
    segments = sorted({len(p.run.knot_times_s) + 1 for p in pages if p.run.knot_times_s})
    knots = (f"{' or '.join(str(m) for m in segments)} equal segments, so "
             f"{' or '.join(str(m - 1) for m in segments)} interior knots"
             if segments else "equal segments")
    return "".join([
        '<section id="reading"><h2>How to read this report</h2>',
        "<p><b>Both legs combined.</b> The model lumps both legs into one shank and one "
        "thigh (de Leva's segments ×2), so every joint torque is the sum of the two legs' "
        "torques: halve it for one leg. Per kg means per kg of body mass.</p>",
        f"<p><b>Signs.</b> {_esc(SIGN_CONVENTION[0].upper() + SIGN_CONVENTION[1:])}. The "
        "angles: θ1 the shank from the floor's forward axis (90° standing), θ2 knee "
        "flexion (0° standing), θ3 the trunk against the thigh (0° standing, negative "
        "with the trunk forward).</p>",
        "<p><b>Time.</b> A prediction starts at <i>seat-off</i>, when the thighs leave the "
        "chair with the trunk already swinging forward (the study's simulation covers "
        "seat-off to standing), and the figures give time as % of the rise: 0 % at "
        f"seat-off, 100 % at the <i>end of the rise</i>, the first instant after which "
        f"every joint stays within {STANDING_TOLERANCE_DEG:g}° of standing. The shaded "
        f"part after it is quiet standing, drawn up to {TAIL_PCT:.0f} % of the rise.</p>",
        "<p><b>Forces</b> on the ground are in body weights (body mass × g); 1 is the "
        "person's weight.</p>",
        "<p><b>Literature bands.</b> The shaded band on each torque plot is the range of "
        f"peak moments in {_esc(YOSHIOKA_2007)}, over 85 measured and more than 5 million "
        "computed rises: read as one leg's moments (the paper's abstract does not say), "
        "doubled for both legs and given our signs, so the knee's (an extension) lies "
        "below zero. It is a range of peaks, not of curves: a curve's peak should fall "
        "in it.</p>",
        _literature_table(pages),
        "<p><b>Kinks in the torque curves.</b> Each joint angle is a clamped cubic B-spline "
        f"in time ({knots}, marked as ticks along the bottom of the torque plots). A cubic "
        "spline's acceleration is piecewise linear and continuous, and its jerk (the "
        "acceleration's rate) jumps at every knot. The torques follow from the angles, "
        "rates and accelerations by inverse dynamics, so they are continuous but their "
        "slope jumps at the knots: the kinks are the motion's parametrisation, not a "
        "physical event. More segments put them closer together (docs/report.md).</p>",
        "</section>",
    ])


def _subject(run: RunResult) -> str:
    subject = run.summary.get("subject", {})
    rows: list[list[Any]] = []
    if isinstance(subject, Mapping):
        for k, v in flatten(json_ready(subject)).items():
            label = LABELS.get(f"subject.{k}")
            rows.append([f"{label.text} ({label.unit})" if label and label.unit else
                         label.text if label else k, v])
    parts = _table(["subject", "value"], rows) if rows else ""
    links = []
    lengths = {"ankle": "shank_m", "knee": "thigh_m", "hip": "hat_m"}
    for joint in run.chain.joints:
        link = joint.link
        com = np.asarray(link.com, dtype=float).ravel()
        inertia = np.asarray(link.inertia, dtype=float)
        length = run.geometry.get(lengths.get(joint.name, ""), None)
        links.append([joint.name, float(link.mass), length, float(com[0]), float(inertia[2, 2])])
    parts += _table(["link (moved by joint)", "mass (kg)", "length (m)", "CoM from joint (m)",
                     "Izz about CoM (kg·m²)"], links)
    if run.device_spec is not None:
        g = np.asarray(run.device_spec.ground_point, dtype=float)
        parts += (f"<p>Device: tip on the ground at x = {g[0]:.3f} m from the ankle; sleeve "
                  f"{run.device_spec.sleeve.mass:.3g} kg, rod {run.device_spec.rod.mass:.3g} kg."
                  "</p>")
    return parts


def _image(path: Path, kind: str, caption: str) -> str:
    return (f'<figure><img src="{data_uri(path)}" alt="{_esc(caption)}" '
            f'data-kind="{kind}" data-file="{_esc(path.name)}">'
            f"<figcaption>{_esc(caption)}</figcaption></figure>")


def _run_section(page: RunPage, several: bool) -> str:
    run = page.run
    where = f"{page.folder}/" if page.folder else ""
    out = [f'<section id="run-{_esc(run.name)}"><h2>{"Run: " if several else ""}'
           f"{_esc(run.name)}</h2>"]
    out.append("<h3>Scenario</h3>")
    out.append(f"<pre>{_esc(run.scenario_text or '(no scenario text given)')}</pre>")
    out.append("<h3>Subject</h3>" + _subject(run))
    if page.animation is not None:
        out.append("<h3>Animation</h3>" + _image(page.animation, "animation",
                                                 f"{run.name}: stick figure standing up"))
    if page.snapshots is not None:
        out.append(_image(page.snapshots, "snapshots", f"{run.name}: snapshots"))
    if page.figures:
        out.append('<h3>Figures</h3><div class="grid">')
        for path in page.figures:
            out.append(_image(path, "figure", f"{run.name}: {CAPTIONS.get(path.name, path.name)}"))
        out.append("</div>")
    files = ", ".join(f"{where}{n}" for n in ("trajectory.csv", "summary.json", "motion.mot",
                                              "grf.mot", "model.osim"))
    out.append(f'<p class="files">Files: {_esc(files)}</p></section>')
    return "".join(out)


def report_html(
    pages: Sequence[RunPage],
    comparison: Mapping[str, Any] | None = None,
    comparison_figures: Sequence[Path] = (),
    solver_log: str = "",
    title: str | None = None,
    design: str = "",
) -> str:
    """The whole page as HTML text (``design``: a design section's HTML, shown after the
    result in words)."""
    names = [p.run.name for p in pages]
    title = title or ("sitstand: " + " vs ".join(names))
    several = len(pages) > 1
    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        '<link rel="icon" href="data:,">',  # no favicon request (offline, no console error)
        f"<title>{_esc(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{_esc(title)}</h1>",
        verdict_section(pages, comparison),
        design,
        validity_section(pages),
    ]
    if several:
        out.append("<nav><p>Runs: " + " · ".join(
            f'<a href="#run-{_esc(n)}">{_esc(n)}</a>' for n in names) + "</p></nav>")
    out.append('<section id="metrics"><h2>Metrics</h2>')
    out.append('<p class="files">Torques are both legs combined; hover a name for its '
               'summary.json key (all keys: <a href="#appendix">appendix</a>).</p>')
    out.append(key_numbers_table(pages) + "</section>")
    if comparison is not None:
        out.append('<section id="comparison"><h2>Comparison</h2>')
        out.append(comparison_table(comparison))
        out.append('<div class="grid">')
        for path in comparison_figures:
            out.append(_image(path, "figure", f"comparison: {CAPTIONS.get(path.name, path.name)}"))
        out.append("</div></section>")
    out.append(reading_section(pages))
    for page in pages:
        out.append(_run_section(page, several))
    out.append('<section id="appendix"><h2>Appendix: every summary key</h2>')
    out.append("<p>As written in summary.json (comparison.json below), unscaled.</p>")
    out.append(metrics_table({p.run.name: p.run.summary for p in pages}))
    if comparison is not None:
        scalars = {k: v for k, v in comparison.items() if not isinstance(v, Mapping)}
        out.append(_table(["comparison.json key", "value"],
                          [[k, json_ready(v)] for k, v in scalars.items()]))
    out.append("</section>")
    out.append('<section id="solver-log"><h2>Solver log</h2>')
    out.append(f"<pre>{_esc(solver_log or '(no log given)')}</pre></section>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


__all__ = ["RunPage", "comparison_table", "data_uri", "flatten", "key_numbers_table",
           "metrics_table", "reading_section", "report_html", "verdict_section"]
