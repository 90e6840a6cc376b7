"""report.html in a real browser: headless Chromium (Debian's ``chromium``) via Playwright.

Playwright drives the system's Chromium (``executable_path``); it never downloads a
browser.  The page must load with no console error and no failed request, request
nothing but itself (everything inlined), show every figure and the animation (natural
size > 0), and a full-page screenshot must not be blank.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from report_synthetic import compare_folder

FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    if Path("/usr/bin/chromium").exists():
        return "/usr/bin/chromium"
    pytest.skip("chromium not found: install it with `apt-get install -y chromium` "
                "(`make test` does so when it is missing)")


def test_report_opens_in_headless_chromium(tmp_path_factory, tmp_path):
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    out, runs, _ = compare_folder(tmp_path_factory)
    report = out / "report.html"
    figures = sorted(out.glob("*.png")) + sorted(out.glob("*/*.png"))
    expected_figures = len([p for p in figures if p.name != "snapshots.png"])

    problems: list[str] = []
    requests: list[str] = []
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(tmp_path / "profile"), executable_path=executable, headless=True, args=FLAGS,
        )
        try:
            page = context.new_page()
            page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
                    if m.type in ("error", "warning") else None)
            page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
            page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
            page.on("request", lambda r: requests.append(r.url))
            page.goto(report.as_uri(), wait_until="load")
            images = page.evaluate(
                """() => Array.from(document.images).map(i => ({
                    kind: i.dataset.kind, file: i.dataset.file, complete: i.complete,
                    width: i.naturalWidth, height: i.naturalHeight,
                    inline: i.src.startsWith('data:')}))"""
            )
            text = page.inner_text("body")
            shot = tmp_path / "report.png"
            page.screenshot(path=str(shot), full_page=True)
        finally:
            context.close()

    assert problems == []
    assert all(u == report.as_uri() or u.startswith("data:") for u in requests), requests
    kinds = [i["kind"] for i in images]
    assert kinds.count("figure") == expected_figures
    assert kinds.count("animation") == len(runs) and kinds.count("snapshots") == len(runs)
    for image in images:
        assert image["complete"] and image["inline"], image
        assert image["width"] > 0 and image["height"] > 0, image
    gif_sizes = {Image.open(out / name / "animation.gif").size for name in runs}
    assert {(i["width"], i["height"]) for i in images if i["kind"] == "animation"} == gif_sizes
    for needle in ("EXIT: synthetic <ok>", 'scenario = "aided-spring"', "knee_peak_reduction_pct",
                   "peak_abs_torque_Nm.knee", "Solver log"):
        assert needle in text, needle

    with Image.open(shot) as image:
        pixels = np.asarray(image.convert("L"), dtype=float)
    assert pixels.shape[0] > 2000  # the whole page: tables, figures, animations
    assert pixels.std() > 20 and (pixels < 128).mean() > 0.01  # not blank
