"""``report.html``: one self-contained page (no script, no network, images inlined).

Sections: the runs at a glance (metric table, side by side), the comparison (when
given), then per run its scenario (the TOML as written), its subject (body mass, height,
sex and the three links), the animation, the snapshot strip and its figures; then the
solver's log.  Every image is a ``data:`` URI (PNG, and the GIF), so the page reads
offline and can be mailed as one file.  Every ``<img>`` carries ``data-kind`` =
``figure``, ``animation`` or ``snapshots`` (what the browser test looks for).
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

from sitstand.report.figures import CAPTIONS
from sitstand.report.run import RunResult, json_ready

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
    if rows:
        out.append(_table(["check", "run", "result", "worst", "limit", "unit", "at t (s)",
                           "applies", "detail"], rows))
    out.append("</section>")
    return "".join(out)


def metrics_table(summaries: Mapping[str, Mapping[str, Any]]) -> str:
    """The summaries side by side: one row per (dotted) key, one column per run (the
    validity list has its own section)."""
    flat = {name: flatten(json_ready({k: v for k, v in s.items() if k != "validity"}))
            for name, s in summaries.items()}
    keys: list[str] = []
    for f in flat.values():
        keys += [k for k in f if k not in keys]
    rows = [[k, *(flat[n].get(k) for n in flat)] for k in keys]
    return _table(["metric", *flat], rows)


def _subject(run: RunResult) -> str:
    subject = run.summary.get("subject", {})
    rows: list[list[Any]] = []
    if isinstance(subject, Mapping):
        rows += [[k, v] for k, v in flatten(json_ready(subject)).items()]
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
    """The whole page as HTML text (``design``: a design section's HTML, shown first)."""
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
        design,
        validity_section(pages),
    ]
    if several:
        out.append("<nav><p>Runs: " + " · ".join(
            f'<a href="#run-{_esc(n)}">{_esc(n)}</a>' for n in names) + "</p></nav>")
    out.append("<h2>Metrics</h2>")
    out.append(metrics_table({p.run.name: p.run.summary for p in pages}))
    if comparison is not None:
        out.append('<section id="comparison"><h2>Comparison</h2>')
        scalars = {k: v for k, v in comparison.items() if not isinstance(v, Mapping)}
        out.append(_table(["measure", "value"], [[k, json_ready(v)] for k, v in scalars.items()]))
        out.append('<div class="grid">')
        for path in comparison_figures:
            out.append(_image(path, "figure", f"comparison: {CAPTIONS.get(path.name, path.name)}"))
        out.append("</div></section>")
    for page in pages:
        out.append(_run_section(page, several))
    out.append('<section id="solver-log"><h2>Solver log</h2>')
    out.append(f"<pre>{_esc(solver_log or '(no log given)')}</pre></section>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


__all__ = ["RunPage", "data_uri", "flatten", "metrics_table", "report_html"]
