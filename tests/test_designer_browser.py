"""The designer's page in headless Chromium (Playwright, the system's chromium; issue 16).

One real server (uvicorn in a thread, two solver workers) and two pages: an aided-spring
page, opened first so that its cold co-design solves while the unaided page is tested
(the unaided page: no console errors, the TOML export reproduced by ``sitstand predict
--scenario``, an impossible setting shows its status and keeps the last valid rise
greyed), then the aided page: moving the stiffness slider changes the device-force curve
and the verdict.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
import urllib.parse
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from test_report_browser import FLAGS, _chromium

from sitstand.designer.app import create_app
from sitstand.designer.state import default_bases

ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def server():
    import uvicorn

    port = _free_port()
    hosts = [f"127.0.0.1:{port}"]
    app = create_app(default_bases(), hosts=hosts, workers=2, warm_up=False)
    config = uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning",
                            ws="websockets-sansio", lifespan="on")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert srv.started
    yield f"http://127.0.0.1:{port}/", app
    srv.should_exit = True
    thread.join(timeout=20)


def _url(base: str, request: dict) -> str:
    return base + "#s=" + urllib.parse.quote(json.dumps(request))


def _set(page, key: str, value) -> None:
    """Move an input as a person would: its value, then its input/change event."""
    page.evaluate(
        """([key, value]) => {
            const el = document.querySelector(`[data-key="${key}"]`);
            if (el.type === "checkbox") {
                el.checked = value; el.dispatchEvent(new Event("change"));
            } else { el.value = value; el.dispatchEvent(new Event("input")); }
        }""",
        [key, value],
    )


def _settled(page, timeout_s: float) -> None:
    """Wait until the page has drawn (or refused) the answer to its latest change."""
    page.wait_for_function(
        """() => { const d = window.designer;
                   return d.seq > 0 && d.drawnSeq === d.seq
                       && document.body.dataset.state !== "solving"; }""",
        timeout=timeout_s * 1000)


def test_the_designer_page(server, tmp_path):
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    base, app = server
    config = default_bases()
    aided = {**config["aided-spring"].defaults(), "starts": 1}
    unaided = {**config["unaided"].defaults(), "starts": 1}
    problems: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, headless=True, args=FLAGS)
        try:
            context = browser.new_context(accept_downloads=True,
                                          viewport={"width": 1400, "height": 1000})
            pages = []
            for request in (aided, unaided):
                page = context.new_page()
                page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
                        if m.type in ("error", "warning") else None)
                page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
                page.on("requestfailed", lambda r: problems.append(f"request failed: {r.url}"))
                page.goto(_url(base, request), wait_until="load")
                page.wait_for_function("window.designer.seq > 0", timeout=20000)
                pages.append(page)
            aided_page, page = pages

            # --- the unaided page: the first rise, the TOML export reproduced -------------
            _settled(page, 60)
            assert page.get_attribute("#status", "data-status") == "solved"
            assert "physically valid" in page.inner_text("#verdict")
            first = page.evaluate("window.designer.lastValid.summary")
            with page.expect_download() as download:
                page.click("#export-toml")
            toml_path = tmp_path / "design.toml"
            download.value.save_as(toml_path)
            env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
            cli = subprocess.Popen(
                [sys.executable, "-c", "from sitstand.cli import main; main()", "predict",
                 "--scenario", str(toml_path), "--out", str(tmp_path / "cli"), "--frames",
                 "2", "--json"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True)

            with page.expect_download(timeout=120000) as download:
                page.click("#export-zip")
            zip_path = tmp_path / "results.zip"
            download.value.save_as(zip_path)
            with page.expect_download() as download:
                page.click("#export-png")
            png_path = tmp_path / "view.png"
            download.value.save_as(png_path)

            # --- an impossible setting: a knee at 5 % strength, held within strength ------
            _set(page, "strength.knee", 0.05)
            _set(page, "capacity", True)
            _settled(page, 90)
            assert page.get_attribute("#status", "data-status") == "invalid"
            status = page.evaluate("window.designer.last.status")
            assert status not in ("solved", "acceptable")
            assert status in page.inner_text("#status") + page.inner_text("#verdict")
            assert page.evaluate("document.getElementById('views').classList.contains('greyed')")
            kept = page.evaluate("window.designer.lastValid.summary")
            assert kept["status"] == "solved" and kept["capacity_model"]["strength"]["knee"] == 0.05
            state = json.loads(page.evaluate("decodeURIComponent(location.hash)")[3:])
            assert state["strength"]["knee"] == 0.05 and state["capacity"] is True  # the URL

            # --- the aided page: move the stiffness, the device force and verdict move ---
            _settled(aided_page, 120)
            assert aided_page.get_attribute("#status", "data-status") == "solved"
            before_peak = float(aided_page.get_attribute("#plot-device", "data-peak"))
            before_force = aided_page.evaluate(
                "window.designer.lastValid.trajectory.device_force_N")
            before_verdict = aided_page.inner_text("#verdict")
            _set(aided_page, "device.stiffness_N_m", 850)
            _settled(aided_page, 120)
            assert aided_page.get_attribute("#status", "data-status") == "solved"
            after = aided_page.evaluate("window.designer.lastValid")
            assert after["summary"]["design"] and after["solve"]["method"].startswith("warm")
            after_peak = float(aided_page.get_attribute("#plot-device", "data-peak"))
            assert after_peak != before_peak
            assert max(abs(a - b) for a, b in zip(after["trajectory"]["device_force_N"],
                                                  before_force)) > 1.0  # N
            assert aided_page.inner_text("#verdict") != before_verdict
            shared = json.loads(urllib.parse.unquote(aided_page.url.split("#s=")[1]))
            assert shared["device"]["stiffness_N_m"] == 850
            timings = aided_page.evaluate("window.designer.timings")
            print(f"aided: change to redraw {timings[-1]:.0f} ms")
            # a given free length: tick its box, move it; it is a parameter then, not chosen
            aided_page.evaluate("""() => {
                const box = document.querySelector(
                    'label[for="in-device-free_length_m"] input[type=checkbox]');
                box.checked = true; box.dispatchEvent(new Event("change")); }""")
            _settled(aided_page, 120)
            chosen = after["summary"]["design"]["free_length_m"]
            length = round(round(chosen / 0.005) * 0.005 + 0.01, 3)  # 1 cm longer
            _set(aided_page, "device.free_length_m", length)
            _settled(aided_page, 120)
            given = aided_page.evaluate("window.designer.lastValid")
            assert aided_page.get_attribute("#status", "data-status") == "solved"
            assert "free_length_m" not in given["summary"]["design"]
            shared = json.loads(urllib.parse.unquote(aided_page.url.split("#s=")[1]))
            assert shared["device"]["free_length_m"] == length
            assert max(abs(a - b) for a, b in zip(given["trajectory"]["device_force_N"],
                                                  after["trajectory"]["device_force_N"])) > 1.0

            out, err = cli.communicate(timeout=120)
            assert cli.returncode == 0, err
            reproduced = json.loads(out)
            for joint, value in first["peak_abs_torque_Nm"].items():
                assert reproduced["peak_abs_torque_Nm"][joint] == pytest.approx(value, rel=1e-6)
            assert reproduced["dynamic_effort"] == pytest.approx(first["dynamic_effort"],
                                                                 rel=1e-6)
            # the zip holds the folder the command writes, file for file
            with zipfile.ZipFile(zip_path) as z:
                names = {n.split("/", 1)[1] for n in z.namelist()}
                zipped = json.loads(z.read("unaided/summary.json"))
            written = {str(p.relative_to(tmp_path / "cli")) for p in (tmp_path / "cli").rglob("*")
                       if p.is_file()}
            assert names == written
            assert zipped["peak_abs_torque_Nm"] == pytest.approx(reproduced["peak_abs_torque_Nm"],
                                                                 rel=1e-6)
        finally:
            browser.close()
    assert problems == []
    with Image.open(png_path) as image:  # the view: the figure and the charts, not blank
        assert image.width > 800 and image.height > 500
        pixels = np.asarray(image.convert("L"), dtype=float)
    assert pixels.std() > 20 and (pixels < 128).mean() > 0.005
    assert app.state.pool.pending() == 0
