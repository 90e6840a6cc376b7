"""``sitstand sweep-report DIR``: the population questions, answered from a sweep's rows.

Writes ``DIR/report/`` with ``report.md`` (every table, in words and numbers), CSV
tables and PNG figures. Each question is answered from whatever the sweep holds, and
``report.md`` says when a sweep cannot answer one (and what to vary so that it can):

1. **Who can stand unaided for a given knee capacity** (rows of the model ``human``).
   When the knee's capacity was varied (``limits.torque_max_Nm.knee`` or
   ``limits.torque_fraction.knee``), the share of cases that could stand (``feasible``:
   the optimiser found a rise within the capacity) per capacity bin. Always, from the
   rows without a knee limit, the share whose predicted peak knee torque is within a
   capacity C, as a function of C (``knee_capacity.csv``/``.png``) — the effort-optimal
   rise's need, an upper bound of the least capacity a person needs; and, for
   ``--knee-capacity C``, the list of who can and who cannot (``who_can_stand.csv``).
2. **How much the device relieves the knee across body sizes**: rows with and without the
   device for the same subject (vary ``scenario`` over an unaided and an aided scenario
   with ``cross = true``) are paired on the subject's mass, height and sex and on every
   varied key other than ``scenario`` and ``device.*``; relief = 1 − aided/unaided peak
   knee torque, in per cent, by height and mass bins (``device_relief*.csv``/``.png``).
3. **The spring stiffness and ground point that serve the most people**: when device
   settings were varied (``device.ground_x_m``, ``device.stiffness_N_m``,
   ``device.free_length_m``), the share of aided cases that could stand per setting (bins
   of each), best first, with the mean peak knee torque as the tie-break
   (``device_settings.csv``/``.png``); when they were co-designed per person
   (``design.*`` columns), the distribution of everyone's optimum and the narrowest
   window holding most people (``device_optimum.csv``/``.png``).
4. **The friction the tip needs across the population**: the quantiles of
   ``required_friction`` among the aided cases that stood, and the share a tip of
   friction μ serves (``friction.csv``/``.png``).
"""

from __future__ import annotations

import csv
import itertools
import json
import math
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sitstand.batch.store import read_results
from sitstand.errors import InputError

KNEE_CAP_KEYS = ("limits.torque_max_Nm.knee", "limits.torque_fraction.knee")
DEVICE_KEYS = ("device.ground_x_m", "device.stiffness_N_m", "device.free_length_m")
DESIGN_KEYS = ("design.ground_x_m", "design.stiffness_N_m", "design.free_length_m")
FRICTION_LEVELS = (0.3, 0.5, 0.7, 1.0)
BINS = 5


class _Rows:
    """The results table as columns of Python values (one list per column)."""

    def __init__(self, columns: dict[str, list[Any]], varied: Sequence[str]):
        self.columns = columns
        self.varied = list(varied)
        self.n = len(next(iter(columns.values()))) if columns else 0

    def has(self, name: str) -> bool:
        return name in self.columns

    def get(self, name: str) -> list[Any]:
        return self.columns.get(name, [None] * self.n)

    def summary(self, name: str) -> list[Any]:
        """A summary column, also when a varied key of the same path took its name."""
        return self.get(f"result.{name}") if self.has(f"result.{name}") else self.get(name)

    def numbers(self, name: str) -> np.ndarray:
        return np.array([np.nan if v is None else float(v) for v in self.get(name)])


def write_report(
    folder: str | Path, knee_capacity_Nm: float | None = None, friction_mu: float = 0.5
) -> list[Path]:
    """Write ``folder/report/`` from ``folder/results.parquet``; returns the files written.

    Args:
        folder: a sweep's results folder.
        knee_capacity_Nm: capacity for ``who_can_stand.csv`` (default: the median of the
            unaided peak knee torques).
        friction_mu: the tip's friction coefficient to judge the population against.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"sweep-report: {folder}: no such folder")
    cap = knee_capacity_Nm
    if cap is not None and not (cap > 0 and math.isfinite(cap)):
        raise InputError(f"--knee-capacity: must be > 0, got {knee_capacity_Nm}")
    if not (friction_mu > 0 and math.isfinite(friction_mu)):
        raise InputError(f"--friction: must be > 0, got {friction_mu}")
    table = read_results(folder)
    meta_path = folder / "sweep.json"
    meta = json.loads(meta_path.read_text()) if meta_path.is_file() else {}
    rows = _Rows(table.to_pydict(), meta.get("varied", []))
    out = folder / "report"
    out.mkdir(exist_ok=True)
    written: list[Path] = []
    lines = [f"# Sweep report: {folder.name}", ""]
    if meta.get("warm_start"):
        warm = [m for w, m in zip(rows.get("solver.warm_from"), rows.get("solver.method"))
                if w]
        by_sqp = sum(m == "sqp" for m in warm)
        lines += [f"Warm-started (`warm_start = true`, docs/sweeps.md): {len(warm)} of "
                  f"{rows.n} cases were re-solved from a central case (of their "
                  "structure and their values that are not numbers) and follow its "
                  f"local optimum; the other {rows.n - len(warm)} (the central cases, "
                  "and those whose central case was not solved) were predicted from "
                  f"their own starts. Of the re-solved cases the SQP answered {by_sqp}; "
                  f"{len(warm) - by_sqp} took a cold solve (`solver.method`: the SQP "
                  "did not converge from the central case, or rows the relaxed problem "
                  "leaves out had to be imposed).", ""]
    lines += _status(rows, out, written)
    lines += _knee_capacity(rows, out, written, knee_capacity_Nm)
    lines += _device_relief(rows, out, written)
    lines += _device_settings(rows, out, written)
    lines += _friction(rows, out, written, friction_mu)
    md = out / "report.md"
    md.write_text("\n".join(lines) + "\n")
    written.append(md)
    return written


# --- the questions --------------------------------------------------------------------


def _status(rows: _Rows, out: Path, written: list[Path]) -> list[str]:
    counts: dict[tuple[str, str], int] = defaultdict(int)
    for model, status in zip(rows.summary("model"), rows.get("status")):
        counts[(model or "?", status)] += 1
    table = [["model", "status", "cases"]] + [[m, s, n] for (m, s), n in sorted(counts.items())]
    written.append(_csv(out / "status.csv", table))
    reasons: dict[str, int] = defaultdict(int)
    for r, ok in zip(rows.get("reason"), rows.get("feasible")):
        if not ok:
            reasons[(r or "")[:120]] += 1
    statuses = rows.get("status")
    invalid = sum(s == "physically_invalid" for s in statuses)
    unsolved = sum(s not in ("solved", "acceptable", "physically_invalid") for s in statuses)
    lines = [f"{rows.n} cases: {rows.n - invalid - unsolved} physically valid rises, "
             f"{invalid} solved but physically invalid (a validity check failed), "
             f"{unsolved} not solved.", "", *_md(table), ""]
    if reasons:
        lines += ["Reasons of the cases that could not stand (most frequent first):", ""]
        top = sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0]))[:8]
        lines += _md([["reason", "cases"], *[[r, n] for r, n in top]]) + [""]
    return lines


def _knee_capacity(
    rows: _Rows, out: Path, written: list[Path], capacity: float | None
) -> list[str]:
    lines = ["## 1. Who can stand unaided for a given knee capacity", ""]
    unaided = np.array([m == "human" for m in rows.summary("model")])
    if not unaided.any():
        return lines + ["No unaided cases in this sweep (vary `scenario` to include one).", ""]
    feasible = np.array(rows.get("feasible"), dtype=bool)
    knee = rows.numbers("peak_abs_torque_Nm.knee")
    cap_key = next((k for k in KNEE_CAP_KEYS if k in rows.varied), None)
    fig_series: list[tuple[str, np.ndarray, np.ndarray]] = []
    if cap_key is not None:
        cap = rows.numbers(cap_key)
        sel = unaided & np.isfinite(cap)
        table: list[list[Any]] = [[cap_key, "cases", "could stand", "share"]]
        xs, ys = [], []
        for label, centre, inside in _groups(cap, sel):
            n = int(inside.sum())
            k = int((inside & feasible).sum())
            table.append([label, n, k, _f(k / n)])
            xs.append(centre)
            ys.append(k / n)
        written.append(_csv(out / "knee_capacity_varied.csv", table))
        fig_series.append((f"could stand ({cap_key} varied)", np.array(xs), np.array(ys)))
        lines += [
            f"The knee's capacity was varied (`{cap_key}`): share of unaided cases for which "
            "the optimiser found a rise within it:",
            "",
            *_md(table),
            "",
        ]
        free = unaided & ~np.isfinite(cap) & feasible & np.isfinite(knee)
    else:
        free = unaided & feasible & np.isfinite(knee)
    if free.any():
        need = np.sort(knee[free])
        grid = np.quantile(need, [0.0, 0.1, 0.25, 0.5, 0.75, 0.9, 1.0])
        table = [["knee capacity N·m", "share whose effort-optimal rise needs no more"]]
        table += [[_f(c), _f(float(np.mean(need <= c + 1e-9)))] for c in grid]
        written.append(_csv(out / "knee_capacity.csv", table))
        shares = np.arange(1, need.size + 1) / need.size
        fig_series.append(("peak knee torque within capacity (no limit)", need, shares))
        lines += [
            f"From the {int(free.sum())} unaided cases without a knee limit: the share whose "
            "predicted peak knee torque is within a capacity (the effort-optimal rise; a "
            "weaker knee may still manage with another motion, see the varied-capacity table):",
            "",
            *_md(table),
            "",
        ]
        c = float(np.median(need)) if capacity is None else float(capacity)
        who = [["case_index", "subject.mass_kg", "subject.height_m", "subject.sex",
                 "peak knee N·m", f"within {c:.4g} N·m"]]
        index = rows.get("case_index")
        mass, height, sex = (rows.summary(f"subject.{k}") for k in ("mass_kg", "height_m", "sex"))
        for i in np.flatnonzero(free):
            who.append([index[i], _f(mass[i]), _f(height[i]), sex[i], _f(knee[i]),
                        "yes" if knee[i] <= c + 1e-9 else "no"])
        written.append(_csv(out / "who_can_stand.csv", who))
        lines += [
            f"`who_can_stand.csv` lists each subject against a knee capacity of {c:.4g} N·m: "
            f"{sum(r[-1] == 'yes' for r in who[1:])} of {len(who) - 1} within it.",
            "",
        ]
    if fig_series:
        fig, ax = _figure()
        for label, x, y in fig_series:
            if "no limit" in label:
                ax.step(x, y, where="post", label=label)
            else:
                ax.plot(x, y, "o-", label=label)
        ax.set_xlabel("knee capacity (N·m, or fraction of normal when so varied)")
        ax.set_ylabel("share of cases that can stand")
        ax.set_ylim(-0.02, 1.02)
        ax.legend(fontsize=8)
        written.append(_save(fig, out / "knee_capacity.png"))
        lines += ["![knee capacity](knee_capacity.png)", ""]
    if len(lines) == 2:
        lines += ["No unaided case stood; nothing to tabulate.", ""]
    return lines


def _pair_key(rows: _Rows, i: int) -> tuple[Any, ...]:
    keys = [k for k in rows.varied if k != "scenario" and not k.startswith("device.")]
    subject = tuple(rows.summary(f"subject.{k}")[i] for k in ("mass_kg", "height_m", "sex"))
    return subject + tuple(rows.get(k)[i] for k in keys if not k.startswith("subject."))


def _device_relief(rows: _Rows, out: Path, written: list[Path]) -> list[str]:
    lines = ["## 2. How much the device relieves the knee across body sizes", ""]
    model = rows.summary("model")
    feasible = rows.get("feasible")
    knee = rows.numbers("peak_abs_torque_Nm.knee")
    unaided: dict[tuple[Any, ...], int] = {}
    for i in range(rows.n):
        if model[i] == "human" and feasible[i]:
            unaided.setdefault(_pair_key(rows, i), i)
    pairs = [
        (unaided[_pair_key(rows, i)], i)
        for i in range(rows.n)
        if model[i] == "human-device" and feasible[i] and _pair_key(rows, i) in unaided
    ]
    if not pairs:
        return lines + [
            "No subject was solved both without and with the device. Vary `scenario` over "
            'e.g. `["unaided", "aided"]` with `cross = true` to pair them.',
            "",
        ]
    mass, height, sex = (rows.summary(f"subject.{k}") for k in ("mass_kg", "height_m", "sex"))
    device_cols = [k for k in DEVICE_KEYS if k in rows.varied]
    table = [["subject.mass_kg", "subject.height_m", "subject.sex", *device_cols,
              "knee unaided N·m", "knee aided N·m", "relief %"]]
    relief = []
    for u, a in pairs:
        r = 100.0 * (1.0 - knee[a] / knee[u]) if knee[u] > 0 else math.nan
        relief.append(r)
        settings = [_f(rows.get(k)[a]) for k in device_cols]
        table.append([_f(mass[a]), _f(height[a]), sex[a], *settings,
                      _f(knee[u]), _f(knee[a]), _f(r)])
    written.append(_csv(out / "device_relief.csv", table))
    rel = np.array(relief)
    h = np.array([float(height[a]) for _, a in pairs])
    m = np.array([float(mass[a]) for _, a in pairs])
    by: list[list[Any]] = [["stature m", "body mass kg", "pairs", "mean relief %", "min", "max"]]
    ok = np.isfinite(rel)
    for h_label, _, h_in in _groups(h, ok, 3):
        for m_label, _, m_in in _groups(m, ok, 3):
            inside = h_in & m_in
            if inside.any():
                by.append([h_label, m_label, int(inside.sum()), _f(float(rel[inside].mean())),
                           _f(float(rel[inside].min())), _f(float(rel[inside].max()))])
    written.append(_csv(out / "device_relief_by_size.csv", by))
    fig, ax = _figure()
    points = ax.scatter(h, rel, c=m, cmap="viridis", s=18)
    fig.colorbar(points, ax=ax, label="body mass (kg)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("stature (m)")
    ax.set_ylabel("knee peak torque relief by the device (%)")
    written.append(_save(fig, out / "device_relief.png"))
    lines += [
        f"{len(pairs)} pairs (the same subject without and with the device). Relief of the "
        f"peak knee torque: median {_f(float(np.nanmedian(rel)))} %, range "
        f"{_f(float(np.nanmin(rel)))} to {_f(float(np.nanmax(rel)))} %. By body size:",
        "",
        *_md(by),
        "",
        "![device relief](device_relief.png)",
        "",
    ]
    return lines


def _device_settings(rows: _Rows, out: Path, written: list[Path]) -> list[str]:
    lines = ["## 3. The device setting that serves the most people", ""]
    aided = np.array([m == "human-device" for m in rows.summary("model")])
    if not aided.any():
        return lines + ["No aided cases in this sweep.", ""]
    feasible = np.array(rows.get("feasible"), dtype=bool)
    knee = rows.numbers("peak_abs_torque_Nm.knee")
    varied = [k for k in DEVICE_KEYS if k in rows.varied]
    if varied:
        per_key = [_groups(rows.numbers(k), aided) for k in varied]
        table_rows = []
        for combo in itertools.product(*per_key):
            members = np.logical_and.reduce([g[2] for g in combo])
            if not members.any():
                continue
            ok = members & feasible
            share = float(ok.sum() / members.sum())
            mean_knee = float(np.mean(knee[ok])) if ok.any() else math.nan
            labels = [g[0] for g in combo]
            order = (-share, mean_knee if ok.any() else math.inf, [g[1] for g in combo])
            table_rows.append((order, labels, int(members.sum()), int(ok.sum()), share, mean_knee))
        table_rows.sort(key=lambda r: r[0])
        table: list[list[Any]] = [[*varied, "cases", "could stand", "share", "mean peak knee N·m"]]
        table += [[*r[1], r[2], r[3], _f(r[4]), _f(r[5])] for r in table_rows]
        written.append(_csv(out / "device_settings.csv", table))
        best = table[1]
        fig, ax = _figure()
        centres = [g[1] for g in per_key[0]]
        shares = [float(feasible[g[2]].mean()) for g in per_key[0]]
        ax.plot(centres, shares, "o-")
        ax.set_xlabel(varied[0])
        ax.set_ylabel("share of aided cases that can stand")
        ax.set_ylim(-0.02, 1.02)
        written.append(_save(fig, out / "device_settings.png"))
        header = varied
        lines += [
            f"Device settings varied ({', '.join(f'`{k}`' for k in varied)}). Best first: "
            f"the setting {', '.join(f'{h} = {v}' for h, v in zip(header, best))} lets "
            f"{best[-3]} of {best[-4]} cases stand.",
            "",
            *_md(table),
            "",
            "![device settings](device_settings.png)",
            "",
        ]
    design = [k for k in DESIGN_KEYS if rows.has(k)]
    if design:
        table = [["co-designed value", "people", "p10", "median", "p90",
                  "densest window (10 % of the spread)", "people in it"]]
        fig, axes = _figures(len(design))
        for ax, k in zip(axes, design):
            v = rows.numbers(k)[aided & feasible]
            v = v[np.isfinite(v)]
            if not v.size:
                continue
            lo, hi, count = _densest(v)
            table.append([k, v.size, _f(float(np.quantile(v, 0.1))), _f(float(np.median(v))),
                          _f(float(np.quantile(v, 0.9))), f"{_f(lo)} to {_f(hi)}", count])
            ax.hist(v, bins=min(20, max(5, v.size // 3)))
            ax.axvspan(lo, hi, color="tab:orange", alpha=0.3)
            ax.set_xlabel(k)
            ax.set_ylabel("people")
        written.append(_csv(out / "device_optimum.csv", table))
        written.append(_save(fig, out / "device_optimum.png"))
        lines += [
            "The device was co-designed per person: everyone's own optimum, and the window "
            "(a tenth of the spread wide) that holds the most of them:",
            "",
            *_md(table),
            "",
            "![device optimum](device_optimum.png)",
            "",
        ]
    if not varied and not design:
        lines += [
            "Neither varied device settings nor co-designed ones in this sweep: vary "
            "`device.ground_x_m` or `device.stiffness_N_m`, or use a co-design scenario "
            "such as `aided-spring`.",
            "",
        ]
    return lines


def _friction(rows: _Rows, out: Path, written: list[Path], mu: float) -> list[str]:
    lines = ["## 4. The friction the tip needs across the population", ""]
    need = rows.numbers("required_friction")
    feasible = np.array(rows.get("feasible"), dtype=bool)
    sel = feasible & np.isfinite(need)
    if not sel.any():
        return lines + ["No aided case stood; no friction to report.", ""]
    v = np.sort(need[sel])
    table: list[list[Any]] = [["quantile", "required tip friction μ"]]
    for q in (0.5, 0.9, 0.95, 0.99, 1.0):
        table.append([f"{q:g}" if q < 1 else "max", _f(float(np.quantile(v, q)))])
    served = [["tip μ", "share of aided cases served"]]
    for level in sorted({mu, *FRICTION_LEVELS}):
        served.append([_f(level), _f(float(np.mean(v <= level + 1e-12)))])
    written.append(_csv(out / "friction.csv", table + [[]] + served))
    fig, axes = _figures(2)
    axes[0].step(v, np.arange(1, v.size + 1) / v.size, where="post")
    axes[0].axvline(mu, color="tab:red", lw=0.8, label=f"μ = {mu:g}")
    axes[0].set_xlabel("required tip friction |F_x| / F_y")
    axes[0].set_ylabel("share of aided cases")
    axes[0].legend(fontsize=8)
    mass = rows.numbers("result.subject.mass_kg" if rows.has("result.subject.mass_kg")
                        else "subject.mass_kg")
    axes[1].scatter(mass[sel], need[sel], s=14)
    axes[1].set_xlabel("body mass (kg)")
    axes[1].set_ylabel("required tip friction")
    written.append(_save(fig, out / "friction.png"))
    lines += [
        f"Over the {v.size} aided cases that stood (the tip is bounded by its friction cone "
        "in push and spring modes, so the need is at most the scenario's μ there):",
        "",
        *_md(table),
        "",
        *_md(served),
        "",
        "![friction](friction.png)",
        "",
    ]
    return lines


# --- helpers --------------------------------------------------------------------------


def _groups(x: np.ndarray, mask: np.ndarray, bins: int = BINS) -> list[tuple[str, float, Any]]:
    """Groups of the finite ``x[mask]``: each distinct value when there are at most
    ``bins`` of them, else equal-count bins; (label, centre, member mask) each."""
    sel = mask & np.isfinite(x)
    distinct = np.unique(x[sel])
    if distinct.size <= bins:
        return [(_f(v), float(v), sel & (x == v)) for v in distinct]
    edges = np.unique(np.quantile(x[sel], np.linspace(0.0, 1.0, bins + 1)))
    out = []
    for i, (lo, hi) in enumerate(zip(edges[:-1], edges[1:])):
        upper = x <= hi if i == len(edges) - 2 else x < hi
        inside = sel & (x >= lo) & upper
        if inside.any():
            out.append((f"{_f(lo)} to {_f(hi)}", 0.5 * (lo + hi), inside))
    return out


def _densest(v: np.ndarray) -> tuple[float, float, int]:
    """The window of width a tenth of the spread holding the most values: (lo, hi, count)."""
    v = np.sort(v)
    width = 0.1 * (v[-1] - v[0]) or 1e-12
    ends = np.searchsorted(v, v + width, side="right")
    k = int(np.argmax(ends - np.arange(v.size)))
    return float(v[k]), float(v[k] + width), int(ends[k] - k)


def _f(x: Any) -> str:
    if x is None:
        return ""
    if isinstance(x, str):
        return x
    x = float(x)
    if not math.isfinite(x):
        return "" if math.isnan(x) else str(x)
    return f"{x:.4g}"


def _csv(path: Path, table: list[list[Any]]) -> Path:
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows(table)
    return path


def _md(table: list[list[Any]]) -> list[str]:
    if not table:
        return []
    head, *body = table
    lines = ["| " + " | ".join(str(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return lines


def _figure() -> tuple[Any, Any]:
    fig, axes = _figures(1)
    return fig, axes[0]


def _figures(n: int) -> tuple[Any, list[Any]]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.0 * n, 3.6), layout="constrained")
    return fig, list(np.atleast_1d(fig.subplots(1, n)))


def _save(fig: Any, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    return path
