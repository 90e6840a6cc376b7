"""The live designer (issue 16): request round trips, rapid changes, the page's redraw.

A real server (uvicorn in a thread of this process, one solver worker) and a client on
the same machine (httpx, keep-alive), as the targets are stated:

* ``POST /api/predict``, warm small changes (mass ±, stature ±, a joint's strength ±,
  and for aided-spring the stiffness ± and the ground point ±), median and p95 of
  ``SITSTAND_BENCH_DESIGNER_CHANGES`` (default 50) changes, each a round trip: validation,
  the worker's warm re-solve (and the unaided twin's, for the aided scenario), the
  answer's JSON, until its last byte is received. Targets (issue 16): median ≤ 50 ms,
  p95 ≤ 100 ms for aided-spring. Decoding the answer is the client's work and is timed
  apart (its own row): the standard library's ``json.loads`` here takes 4–13 ms for an
  aided-spring answer (~260 kB), where the page's ``JSON.parse`` takes 0.5–0.7 ms
  (headless Chromium, median of 30, measured December 25).
  Two sequences: a slider moved up and back around the default (the same ten designs
  over and over: from the 11th on each was solved before, and the worker answers it with
  the kept rise), and a walk of small random steps that never comes back to a design
  (every change a warm solve). Each row says which.
* 200 rapid changes on one page, all sent at once: how many were solved and how many
  superseded, the most jobs ever pending (target: one running and one waiting per
  page), and the server's and the worker's memory before and after (target: within
  50 MB).
* The page in headless Chromium (the system's chromium, as tests/test_report_browser.py):
  an input change to its redrawn figures (``window.designer.timings``), 30 changes of
  the unaided page's mass, median and p95. Target: p95 ≤ 150 ms. Skipped (no row) when
  chromium is missing.
"""

from __future__ import annotations

import asyncio
import json
import os
import shutil
import socket
import statistics
import threading
import time
import urllib.parse
from pathlib import Path
from typing import Any

TOKEN = "bench"


def _rss_mb(pid: int | None) -> float:
    if pid is None:
        return float("nan")
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return float(line.split()[1]) / 1024.0
    return float("nan")


class Server:
    """uvicorn serving the designer in a thread; ``url`` and ``app`` (its pool)."""

    def __init__(self) -> None:
        import uvicorn

        from sitstand.designer.app import create_app
        from sitstand.designer.state import default_bases

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = int(s.getsockname()[1])
        self.bases = default_bases()
        self.app = create_app(self.bases, token=TOKEN, hosts=[f"127.0.0.1:{port}"],
                              workers=1, warm_up=False)
        config = uvicorn.Config(self.app, host="127.0.0.1", port=port, log_level="warning",
                                ws="websockets-sansio", lifespan="on")
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.url = f"http://127.0.0.1:{port}"

    def __enter__(self) -> Server:
        self.thread.start()
        while not self.server.started:
            time.sleep(0.02)
        return self

    def __exit__(self, *exc: Any) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=30)


def _changes(request: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """``n`` small changes around ``request``, alternating up and down (each from the
    previous answer, as a slider moves)."""
    out = []
    for k in range(n):
        sign = 1 if k % 2 == 0 else -1
        r = json.loads(json.dumps(request))
        kind = k // 2 % (5 if "device" in r else 3)
        if kind == 0:
            r["subject"]["mass_kg"] *= 1 + 0.03 * sign
        elif kind == 1:
            r["subject"]["height_m"] *= 1 + 0.02 * sign
        elif kind == 2:
            r["strength"]["knee"] = 1 + 0.1 * sign
        elif kind == 3:
            r["device"]["stiffness_N_m"] *= 1 + 0.05 * sign
        else:
            r["device"]["ground_x_m"] += 0.01 * sign
        out.append(r)
    return out


def _walk(request: dict[str, Any], n: int, seed: int = 16) -> list[dict[str, Any]]:
    """``n`` small random steps, each from the previous design (mass 0.5–3 %, stature
    0.3–2 %, the knee's strength 0.015–0.09, and for aided-spring the stiffness 1–6 % and
    the ground point 1.7–10 mm, in turn, either way): no design comes twice."""
    import numpy as np

    rng = np.random.default_rng(seed)
    r = json.loads(json.dumps(request))
    out = []
    for k in range(n):
        step = rng.uniform(0.005, 0.03) * rng.choice([-1.0, 1.0])
        kind = k % (5 if "device" in r else 3)
        if kind == 0:
            r["subject"]["mass_kg"] *= 1 + step
        elif kind == 1:
            r["subject"]["height_m"] *= 1 + 2 * step / 3
        elif kind == 2:
            r["strength"]["knee"] = min(max(r["strength"]["knee"] + 3 * step, 0.5), 1.5)
        elif kind == 3:
            r["device"]["stiffness_N_m"] *= 1 + 2 * step
        else:
            r["device"]["ground_x_m"] += step / 3
        out.append(json.loads(json.dumps(r)))
    return out


def _round_trips(server: Server, name: str, n: int) -> list[tuple[str, float, str]]:
    import httpx

    request = {**server.bases[name].defaults(), "starts": 1}
    rows: list[tuple[str, float, str]] = []
    sequences = (("up and back", _changes(request, n)), ("walk", _walk(request, n)))
    for label, sequence in sequences:
        headers = {"X-Sitstand-Token": TOKEN, "X-Sitstand-Session": f"bench-{name}"}
        with httpx.Client(base_url=server.url, headers=headers, timeout=600) as client:
            start = time.perf_counter()
            first = client.post("/api/predict", json=request).json()
            cold = time.perf_counter() - start
            times, decoding, solves, valid, kept, methods = [], [], [], 0, 0, []
            for changed in sequence:
                start = time.perf_counter()
                body = client.post("/api/predict", json=changed).content
                times.append(time.perf_counter() - start)
                start = time.perf_counter()
                answer = json.loads(body)  # the client's own work, timed apart
                decoding.append(time.perf_counter() - start)
                solves.append(answer["solve"]["total_s"])
                valid += int(bool(answer.get("valid")))
                kept += int(answer["solve"]["method"] == "kept")
                methods.append(answer["solve"].get("solver"))
        times.sort()
        p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
        if label == "up and back":
            rows.append((f"{name}: first request (build + cold solve; {first['status']})",
                         cold, "s"))
        rows += [
            (f"{name}, {label}: POST /api/predict change, median of {n}",
             statistics.median(times) * 1e3, "ms"),
            (f"{name}, {label}: POST /api/predict change, p95 of {n}", p95 * 1e3, "ms"),
            (f"{name}, {label}: of which the worker's solves, median",
             statistics.median(solves) * 1e3, "ms"),
            (f"{name}, {label}: then this client's json.loads of the answer, median",
             statistics.median(decoding) * 1e3, "ms"),
            (f"{name}, {label}: answered with a kept rise (solved before)", kept, f"of {n}"),
            (f"{name}, {label}: solved by the SQP (a kept rise counts as its solver)",
             methods.count("sqp"), f"of {n}"),
            (f"{name}, {label}: changes answered valid", valid, f"of {n}"),
        ]
    return rows


def _rapid(server: Server, n: int = 200) -> list[tuple[str, float, str]]:
    import httpx

    pool = server.app.state.pool
    request = {**server.bases["unaided"].defaults(), "starts": 1}
    headers = {"X-Sitstand-Token": TOKEN, "X-Sitstand-Session": "bench-rapid"}
    worker_pid = pool.pids()[0]
    before = (_rss_mb(os.getpid()), _rss_mb(worker_pid))
    most = 0
    done = threading.Event()

    def watch() -> None:
        nonlocal most
        while not done.is_set():
            most = max(most, pool.pending())
            time.sleep(0.001)

    async def fire() -> list[int]:
        async with httpx.AsyncClient(base_url=server.url, headers=headers,
                                     timeout=600) as client:
            posts = [client.post("/api/predict", json=r) for r in _changes(request, n)]
            return [r.status_code for r in await asyncio.gather(*posts)]

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    start = time.perf_counter()
    codes = asyncio.run(fire())
    wall = time.perf_counter() - start
    done.set()
    watcher.join()
    after = (_rss_mb(os.getpid()), _rss_mb(worker_pid))
    return [
        (f"rapid: {n} changes at once, wall time", wall, "s"),
        ("rapid: solved (200)", codes.count(200), f"of {n}"),
        ("rapid: superseded (409)", codes.count(409), f"of {n}"),
        ("rapid: most jobs pending at once (one page)", most, "jobs"),
        ("rapid: server memory change", after[0] - before[0], "MB"),
        ("rapid: worker memory change", after[1] - before[1], "MB"),
    ]


def _browser(server: Server, n: int = 30) -> list[tuple[str, float, str]]:
    executable = shutil.which("chromium") or shutil.which("chromium-browser")
    if executable is None:
        return []
    from playwright.sync_api import sync_playwright

    request = {**server.bases["unaided"].defaults(), "starts": 1}
    url = server.url + "/#s=" + urllib.parse.quote(json.dumps(request))
    settled = """() => { const d = window.designer;
        return d.seq > 0 && d.drawnSeq === d.seq && document.body.dataset.state !== "solving"; }"""
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=executable, headless=True,
                                    args=["--no-sandbox", "--disable-gpu"])
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url)
            page.wait_for_function(settled, timeout=120000)
            for k in range(n):
                page.evaluate("""(v) => { const el = document.querySelector(
                    '[data-key="subject.mass_kg"]'); el.value = v;
                    el.dispatchEvent(new Event("input")); }""", 70 + (k % 2) * 1.5)
                page.wait_for_function(settled, timeout=60000)
            times = sorted(page.evaluate("window.designer.timings")[-n:])
        finally:
            browser.close()
    return [
        (f"page (unaided): input change to redrawn figures, median of {n}",
         statistics.median(times), "ms"),
        (f"page (unaided): input change to redrawn figures, p95 of {n}",
         times[min(n - 1, int(0.95 * n))], "ms"),
    ]


def run() -> list[tuple[str, float, str]]:
    changes = int(os.environ.get("SITSTAND_BENCH_DESIGNER_CHANGES", "50"))
    rows: list[tuple[str, float, str]] = []
    with Server() as server:
        rows += _round_trips(server, "unaided", changes)
        rows += _round_trips(server, "aided-spring", changes)
        rows += _rapid(server)
        rows += _browser(server)
    rows += [("target: aided-spring POST median", 50.0, "ms"),
             ("target: aided-spring POST p95", 100.0, "ms"),
             ("target: page redraw p95", 150.0, "ms"),
             ("target: memory change", 50.0, "MB")]
    return rows


if __name__ == "__main__":
    for label, value, unit in run():
        print(f"  {label:<64} {value:>12.4g} {unit}")
