"""The designer's HTTP API (issue 16): validation, security, latest wins, a killed worker.

The app runs in-process (Starlette's TestClient); its solver workers are real spawned
processes. Solves use the unaided preset (tens of ms warm) except the killed worker's
job, an aided-spring co-design whose cold solve takes seconds (long enough to kill).
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import tomllib
import urllib.request
import warnings
from dataclasses import replace
from pathlib import Path

import pytest

with warnings.catch_warnings():  # starlette 1.x prefers httpx2; httpx still works
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from sitstand.designer.app import create_app
from sitstand.designer.state import MAX_REQUEST_BYTES, default_bases, toml_text
from sitstand.scenarios.model import structure_key
from sitstand.scenarios.scenario import load_scenario

TOKEN = "test-token"
H = {"X-Sitstand-Token": TOKEN}
ROOT = Path(__file__).resolve().parents[1]
UNAIDED = {"scenario": "unaided", "subject": {"mass_kg": 70.0, "height_m": 1.75}, "starts": 1}


@pytest.fixture(scope="module")
def client():
    app = create_app(default_bases(), token=TOKEN, hosts=["testserver"], warm_up=False)
    with TestClient(app) as c:
        yield c


def test_health(client):
    response = client.get("/api/health")
    assert response.status_code == 200 and response.json() == {"ok": True}


# (body, a piece of the one-line message: the field it names)
MALFORMED = [
    (b"{", "malformed JSON"),
    (b"", "malformed JSON"),
    (b"[1, 2]", "must be a table"),
    (b'"unaided"', "must be a table"),
    (b"\xff\xfe", "not UTF-8"),
    (b'{"scenario": "unaided", "subject": {"mass_kg": NaN}}', "NaN"),
    (b'{"scenario": "unaided", "subject": {"mass_kg": Infinity}}', "Infinity"),
    (b"[" * 5000 + b"]" * 5000, "nested too deeply"),
    (b'{"scenario": "../../etc/passwd"}', "scenario"),
    (b'{"scenario": "unaided", "file": "/tmp/x.toml"}', "unknown key 'file'"),
    (b'{"scenario": "unaided", "subject": {"mass_kg": 1e6}}', "subject.mass_kg"),
    (b'{"scenario": "unaided", "subject": {"mass_kg": "heavy"}}', "subject.mass_kg"),
    (b'{"scenario": "unaided", "subject": {"mass_kg": true}}', "subject.mass_kg"),
    (b'{"scenario": "unaided", "subject": {"height_m": 0.2}}', "subject.height_m"),
    (b'{"scenario": "unaided", "subject": {"sex": "x"}}', "subject.sex"),
    (b'{"scenario": "unaided", "subject": {"age_years": 7}}', "subject.age_years"),
    (b'{"scenario": "unaided", "subject": {"segments": {}}}', "unknown key 'segments'"),
    (b'{"scenario": "unaided", "strength": {"knee": 3}}', "strength.knee"),
    (b'{"scenario": "unaided", "strength": {"elbow": 1}}', "unknown key 'elbow'"),
    (b'{"scenario": "unaided", "duration_s": -1}', "duration_s"),
    (b'{"scenario": "unaided", "duration_s": 1e300}', "duration_s"),
    (b'{"scenario": "unaided", "starts": 1000}', "starts"),
    (b'{"scenario": "unaided", "capacity": "yes"}', "limits.capacity"),
    (b'{"scenario": "unaided", "device": {"on": true}}', "device"),
    (b'{"scenario": "unaided", "goal": "min-effort"}', "goal"),
    (b'{"scenario": "aided-spring", "device": {"stiffness_N_m": -5}}', "device.stiffness_N_m"),
    (b'{"scenario": "aided-spring", "device": {"stiffness_N_m": 1e9}}', "device.stiffness_N_m"),
    (b'{"scenario": "aided-spring", "device": {"ground_x_m": 5}}', "device.ground_x_m"),
    (b'{"scenario": "aided-spring", "device": {"on": 1}}', "device.on"),
    (b'{"scenario": "aided-spring", "goal": "fly"}', "goal"),
]


def test_thirty_malformed_requests_then_a_valid_one(client):
    assert len(MALFORMED) == 30
    for body, needle in MALFORMED:
        response = client.post("/api/predict", content=body, headers=H)
        assert response.status_code == 400, (body[:60], response.text)
        message = response.json()["error"]
        assert "\n" not in message and message.startswith("request"), message
        assert needle in message, (needle, message)
    response = client.post("/api/predict", json=UNAIDED, headers=H)
    assert response.status_code == 200, response.text
    result = response.json()
    assert result["status"] == "solved" and result["valid"]
    assert set(result["summary"]) >= {"peak_abs_torque_Nm", "dynamic_effort", "validity"}
    t = result["trajectory"]["time_s"]
    assert len(t) == 201 and t[0] == 0.0 and t[-1] == pytest.approx(2.0)
    assert len(result["trajectory"]["knee_tau_Nm"]) == 201
    assert result["verdict"][0].startswith("unaided: physically valid")


def test_a_change_resolves_warm_and_moves_the_answer(client):
    first = client.post("/api/predict", json=UNAIDED, headers=H).json()
    heavier = {**UNAIDED, "subject": {"mass_kg": 80.0, "height_m": 1.75}}
    second = client.post("/api/predict", json=heavier, headers=H).json()
    assert second["solve"]["method"] == "warm"
    assert second["summary"]["subject"]["mass_kg"] == 80.0
    # a heavier person needs more knee torque for the same rise (about in proportion)
    ratio = (second["summary"]["peak_abs_torque_Nm"]["knee"]
             / first["summary"]["peak_abs_torque_Nm"]["knee"])
    assert 1.05 < ratio < 1.2


def test_security_rules(client):
    assert client.post("/api/predict", json=UNAIDED).status_code == 403  # no token
    wrong = {"X-Sitstand-Token": "guess"}
    assert client.post("/api/predict", json=UNAIDED, headers=wrong).status_code == 403
    evil = {**H, "Origin": "http://evil.example"}
    response = client.post("/api/predict", json=UNAIDED, headers=evil)
    assert response.status_code == 403 and "Origin" in response.json()["error"]
    rebound = {**H, "Host": "evil.example"}
    assert client.post("/api/predict", json=UNAIDED, headers=rebound).status_code == 400
    big = b'{"scenario": "unaided", "x": "' + b"a" * MAX_REQUEST_BYTES + b'"}'
    assert client.post("/api/predict", content=big, headers=H).status_code == 413
    assert client.post("/api/predict", json=UNAIDED,
                       headers={**H, "X-Sitstand-Session": "../x"}).status_code == 400
    page = client.get("/")
    assert page.status_code == 200 and TOKEN in page.text
    policy = page.headers["content-security-policy"]  # its own scripts only, never framed
    assert "script-src 'self'" in policy and "frame-ancestors 'none'" in policy
    assert client.get("/", headers={"Host": "evil.example"}).status_code == 400
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect), client.websocket_connect("/api/ws") as ws:
        ws.receive_text()  # refused: no token


def test_export_toml_reads_back_as_the_same_scenario(client, tmp_path):
    request = {"scenario": "aided-spring", "subject": {"mass_kg": 77.5, "age_years": 64},
               "strength": {"knee": 0.7}, "device": {"stiffness_N_m": 1234.0,
                                                     "ground_x_m": 0.3}, "duration_s": 2.2}
    response = client.post("/api/export/toml", json=request, headers=H)
    assert response.status_code == 200
    path = tmp_path / "design.toml"
    path.write_text(response.text)
    scenario = load_scenario(path)
    assert scenario.subject.mass_kg == 77.5 and scenario.subject.age_years == 64
    assert scenario.subject.strength_factor("knee") == 0.7
    assert scenario.device.stiffness_N_m == 1234.0 and scenario.device.ground_x_m == 0.3
    assert scenario.device.ground_x_range_m is None and scenario.duration_s == 2.2
    # the rest is the preset's, so the exported file solves the preset's problem
    preset = load_scenario("aided-spring")
    same = replace(preset, device=scenario.device, duration_s=scenario.duration_s)
    assert structure_key(scenario) == structure_key(same)
    assert toml_text(tomllib.loads(response.text)).splitlines()[1:] == \
        response.text.splitlines()[1:]


def test_latest_wins_and_a_killed_worker(client):
    pool = client.app.state.pool
    slow = {"scenario": "aided-spring", "starts": 1}  # a cold co-design: seconds
    session = {**H, "X-Sitstand-Session": "kill-test"}
    answers: dict[str, object] = {}

    def post(label, body):
        answers[label] = client.post("/api/predict", json=body, headers=session)

    running = threading.Thread(target=post, args=("slow", slow))
    running.start()
    deadline = time.monotonic() + 30
    while not any(w.running is not None and w.running.session == "kill-test"
                  for w in pool.workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    # two more changes while it runs: the first waits, the second replaces it
    waiting = threading.Thread(target=post, args=("replaced", UNAIDED))
    waiting.start()
    while pool.pending() < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    latest = threading.Thread(target=post, args=("latest", {**UNAIDED, "starts": 2}))
    latest.start()
    waiting.join(timeout=10)
    assert answers["replaced"].status_code == 409 and answers["replaced"].json() == {
        "superseded": True}
    assert pool.pending() == 2  # one running, one waiting: never a backlog
    pid = next(w.pid for w in pool.workers if w.running and w.running.session == "kill-test")
    os.kill(pid, signal.SIGKILL)
    running.join(timeout=30)
    killed = answers["slow"]
    assert killed.status_code == 500
    message = killed.json()["error"]
    assert "worker stopped" in message and "\n" not in message
    latest.join(timeout=60)  # runs on a new worker
    assert answers["latest"].status_code == 200, answers["latest"].text
    assert answers["latest"].json()["status"] == "solved"
    assert pid not in pool.pids()


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            text = status.read_text()
        except OSError:
            continue
        if f"\nPPid:\t{pid}\n" in text:
            out.append(int(status.parent.name))
    return out


def _command(*args: str, **kwargs) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.Popen([sys.executable, "-c", "from sitstand.cli import main; main()",
                             *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, **kwargs)


def test_the_command_serves_until_ctrl_c():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = _command("designer", "--port", str(port), "--scenario", "unaided")
    try:
        line = proc.stdout.readline()
        assert f"http://127.0.0.1:{port}/" in line
        deadline = time.monotonic() + 30
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health") as r:
                    assert json.loads(r.read()) == {"ok": True}
                break
            except OSError:
                assert time.monotonic() < deadline
                time.sleep(0.1)
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/") as r:
            assert b"sitstand designer" in r.read()
        workers = _children(proc.pid)
        assert workers  # the solver worker runs beside the server
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
        err = proc.stderr.read()
        assert "Traceback" not in err, err
        deadline = time.monotonic() + 10  # the workers (and spawn's resource tracker) end
        while [p for p in workers if Path(f"/proc/{p}").exists()]:
            assert time.monotonic() < deadline, "a solver worker outlived the designer"
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_command_refuses_bad_input_in_one_line():
    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    for args, needle in ((["--scenario", "nope"], "--scenario"),
                         (["--port", str(busy.getsockname()[1])], "in use"),
                         (["--port", "0"], "--port"),
                         (["--host", "a b"], "--host")):
        proc = _command("designer", *args)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, (args, err)
        assert err.count("\n") == 1 and err.startswith("error:") and needle in err, err
    busy.close()


def _fake(name, peaks, use, effort, status="solved"):
    """A prediction as verdict_lines reads it (summary numbers, status, checks)."""
    from types import SimpleNamespace

    summary = {"first_failed_check": "feet centre of pressure in the foot: 0.3 m",
               "solver": {"message": "Converged"}, "feet": "contact",
               "capacity_use_pct": use, "capacity_use_peak_at_s": {j: 0.1 for j in use},
               "peak_abs_torque_Nm": peaks, "dynamic_effort_human_joints": effort,
               "peak_device_force_N": 300.0, "device_peak_body_weight_share": 0.4}
    return SimpleNamespace(summary=summary, status=status, success=status == "solved",
                           checks=[SimpleNamespace(applies=True)] * 4,
                           scenario=SimpleNamespace(name=name))


def test_the_verdict_judges_the_goal_against_the_unaided_rise():
    from sitstand.designer.results import verdict_lines

    unaided = _fake("unaided", {"ankle": 10.0, "knee": 200.0, "hip": 100.0},
                    {"ankle": 20.0, "knee": 120.0, "hip": 80.0}, 1000.0)
    lower = _fake("aided", {"ankle": 9.0, "knee": 150.0, "hip": 90.0},
                  {"ankle": 18.0, "knee": 90.0, "hip": 70.0}, 800.0)
    higher = _fake("aided", {"ankle": 12.0, "knee": 150.0, "hip": 90.0},
                   {"ankle": 25.0, "knee": 101.0, "hip": 70.0}, 800.0)
    lines = verdict_lines(lower, unaided, "no-joint-higher")
    assert lines[0].startswith("aided: physically valid — all 4 physical checks")
    assert lines[1].startswith("Within the person's strength")
    assert "knee -25 %" in lines[2] and "effort -20 %" in lines[2] and "300 N" in lines[2]
    assert lines[3] == "Goal no-joint-higher: met, no joint's peak torque is above unaided."
    lines = verdict_lines(higher, unaided, "no-joint-higher")
    assert lines[1].startswith("Beyond the person's strength at the knee: 101 %")
    assert lines[3] == "Goal no-joint-higher: not met, ankle peak above unaided."
    assert verdict_lines(lower, unaided, "within-capacity")[3].startswith(
        "Goal within-capacity: met")
    assert verdict_lines(higher, unaided, "within-capacity")[3].startswith(
        "Goal within-capacity: not met — the rise uses 101 % of the knee's strength")
    assert verdict_lines(lower, unaided, "min-effort")[3] == \
        "Goal min-effort: the effort is 80 % of unaided."
    invalid = _fake("aided", lower.summary["peak_abs_torque_Nm"],
                    lower.summary["capacity_use_pct"], 800.0, status="physically_invalid")
    assert verdict_lines(invalid, unaided, "min-effort") == [
        "aided: physically invalid — feet centre of pressure in the foot: 0.3 m"]
    failed = _fake("aided", {}, {}, 0.0, status="infeasible")
    assert verdict_lines(failed, unaided, None) == ["aided: infeasible: Converged"]
