"""Sweeps on real Dask clusters: a LocalCluster, an external scheduler with two workers
started as separate processes, a sweep killed with SIGKILL and resumed, and bad input."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pyarrow.parquet as pq

from sitstand.batch.cases import expand
from sitstand.batch.run import run_sweep, solve_case
from sitstand.batch.spec import load_spec

BIN = Path(sys.executable).parent
SITSTAND = str(BIN / "sitstand")
DASK = str(BIN / "dask")

SPEC = """
scenario = "unaided"
sampling = "latin-hypercube"
cases = {cases}
seed = 7
[set]
starts = {starts}
[[vary]]
key = "subject.mass_kg"
range = [50.0, 110.0]
[[vary]]
key = "subject.height_m"
range = [1.5, 1.95]
[[vary]]
key = "subject.sex"
values = ["male", "female"]
[[vary]]
key = "limits.torque_max_Nm.knee"
values = [400.0, 250.0, 150.0]
"""


def write_spec(folder: Path, cases: int = 20, starts: int = 1) -> Path:
    path = folder / "sweep.toml"
    path.write_text(SPEC.format(cases=cases, starts=starts))
    return path


def one_by_one(spec_path: Path):
    """The same cases, each built afresh and solved one after another (no Dask, no cache)
    in a new process: an infeasible case's last iterate follows IPOPT's restoration phase,
    which amplifies 1e-16 differences of the process's state (earlier tests in this one
    leave some behind; the rows then differ in the 14th digit)."""
    out = spec_path.parent / "one_by_one.parquet"
    subprocess.run([sys.executable, "-c", ONE_BY_ONE, str(spec_path), str(out)], check=True,
                   timeout=600)
    return pq.read_table(out)


ONE_BY_ONE = """
import sys
import pyarrow.parquet as pq
from sitstand.batch.cases import expand
from sitstand.batch.run import results_table, solve_case
from sitstand.batch.spec import load_spec

spec = load_spec(sys.argv[1])
cases = expand(spec).cases
rows = {}
for c in cases:
    r = solve_case(c.scenario, cache={})
    r["case_id"] = c.case_id
    rows[c.case_id] = r
pq.write_table(results_table(cases, rows, spec.varied_keys), sys.argv[2])
"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop(processes: list[subprocess.Popen]) -> None:
    """Terminate, then kill, the processes we started and their children (by pid)."""
    family = []
    for p in processes:
        try:
            family += psutil.Process(p.pid).children(recursive=True)
        except psutil.NoSuchProcess:
            pass
    for p in processes:
        if p.poll() is None:
            p.terminate()
    deadline = time.monotonic() + 5
    for p in processes:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
    for child in family:
        try:
            child.kill()
        except psutil.NoSuchProcess:
            pass
    psutil.wait_procs(family, timeout=5)


def test_local_cluster_of_two_equals_one_by_one_and_one_worker_bit_for_bit(tmp_path):
    spec_path = write_spec(tmp_path, cases=20)
    spec = load_spec(spec_path)
    two = run_sweep(spec, tmp_path / "two", workers=2, progress=False, chunk=2)
    assert two.workers == 2 and two.ran == 20 and two.cases == 20
    table = pq.read_table(tmp_path / "two" / "results.parquet")
    assert table.num_rows == 20
    assert table.column("case_index").to_pylist() == list(range(20))
    # some cases cannot stand with a 150 N·m knee, and they are rows with their reason
    data = table.to_pydict()
    assert 0 < sum(data["feasible"]) < 20
    assert all(r for r, ok in zip(data["reason"], data["feasible"]) if not ok)
    # the same rows as every case built afresh and solved alone
    assert table.equals(one_by_one(spec_path))
    # and the same file, byte for byte, from one worker in other chunks
    run_sweep(spec, tmp_path / "one", workers=1, progress=False, chunk=7)
    a = (tmp_path / "two" / "results.parquet").read_bytes()
    b = (tmp_path / "one" / "results.parquet").read_bytes()
    assert a == b


def test_external_scheduler_and_two_worker_processes(tmp_path):
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    started: list[subprocess.Popen] = []
    logs = [open(tmp_path / f"dask{i}.log", "w") for i in range(3)]
    try:
        started.append(subprocess.Popen(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"], stdout=logs[0], stderr=subprocess.STDOUT, env=env))
        for i in (1, 2):
            started.append(subprocess.Popen(
                [DASK, "worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--name", f"w{i}"],
                stdout=logs[i], stderr=subprocess.STDOUT, env=env))
        from distributed import Client

        deadline = time.monotonic() + 60
        while True:
            try:
                with Client(address, timeout="2s") as client:
                    client.wait_for_workers(2, timeout=max(1, deadline - time.monotonic()))
                break
            except (OSError, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.3)
        spec_path = write_spec(tmp_path, cases=10)
        out = tmp_path / "out"
        done = subprocess.run(
            [SITSTAND, "sweep", "--spec", str(spec_path), "--out", str(out),
             "--scheduler", address, "--quiet"],
            capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert "10 cases: 10 run now" in done.stdout
        table = pq.read_table(out / "results.parquet")
        assert table.num_rows == 10 and len(set(table.column("case_id").to_pylist())) == 10
        rows = [json.loads(x) for x in (out / "journal.jsonl").read_text().splitlines()]
        assert len(rows) == 10
        assert len({r["worker"] for r in rows}) == 2  # both workers took part
        assert table.equals(one_by_one(spec_path))
    finally:
        stop(started)
        for f in logs:
            f.close()


def test_killed_with_sigkill_and_rerun_finishes_every_case_exactly_once(tmp_path):
    spec_path = write_spec(tmp_path, cases=40, starts=2)
    out = tmp_path / "out"
    journal = out / "journal.jsonl"
    cmd = [SITSTAND, "sweep", "--spec", str(spec_path), "--out", str(out),
           "--workers", "2", "--chunk", "1", "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    family: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            family = psutil.Process(proc.pid).children(recursive=True) or family
            if journal.exists() and journal.read_bytes().count(b"\n") >= 5:
                break
            time.sleep(0.01)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        stop([proc])
        for child in family:
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass
    before = journal.read_bytes().count(b"\n")
    assert 5 <= before < 40
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr
    assert f"{40 - before} run now, {before} already done" in again.stdout
    lines = journal.read_text().splitlines()
    ids = [json.loads(x)["case_id"] for x in lines]
    assert len(ids) == len(set(ids)) == 40  # every case exactly once
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 40
    assert table.column("case_index").to_pylist() == list(range(40))
    # the rows finished before the kill and after it are the rows of cases solved alone
    spec = load_spec(spec_path)
    cases = expand(spec).cases
    check = [cases[0], cases[len(cases) // 2], cases[-1]]
    data = table.to_pydict()
    for c in check:
        r = solve_case(c.scenario, cache={})
        assert data["case_id"][c.index] == c.case_id
        assert data["peak_abs_torque_Nm.knee"][c.index] == r["metrics"]["peak_abs_torque_Nm.knee"]
    # a third run has nothing to do and starts no cluster
    third = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert "0 run now, 40 already done" in third.stdout


def test_cli_end_to_end_with_csv_resume_and_report(tmp_path):
    spec_path = write_spec(tmp_path, cases=12)
    out = tmp_path / "out"
    from sitstand.cli import main

    main(["sweep", "--spec", str(spec_path), "--out", str(out), "--workers", "1", "--csv",
          "--quiet"])
    assert (out / "results.csv").read_text().count("\n") == 13
    main(["sweep-report", str(out), "--knee-capacity", "200"])
    report = out / "report"
    for name in ("report.md", "knee_capacity.png", "knee_capacity_varied.csv", "status.csv"):
        assert (report / name).is_file(), name
    text = (report / "report.md").read_text()
    assert "limits.torque_max_Nm.knee" in text and "No aided cases" in text
    # the verdict of every case, and invalid cases counted apart from unsolved ones
    rows = pq.read_table(out / "results.parquet").to_pydict()
    assert all(v == (s in ("solved", "acceptable")) for v, s in zip(rows["valid"], rows["status"])
               if s != "error")
    valid = sum(s in ("solved", "acceptable") for s in rows["status"])
    invalid = rows["status"].count("physically_invalid")
    assert f"12 cases: {valid} physically valid rises, {invalid} solved but physically " in text


def test_unreachable_scheduler_is_a_one_line_error_within_ten_seconds(tmp_path):
    spec_path = write_spec(tmp_path, cases=4)
    start = time.monotonic()
    done = subprocess.run(
        [SITSTAND, "sweep", "--spec", str(spec_path), "--out", str(tmp_path / "out"),
         "--scheduler", f"tcp://127.0.0.1:{free_port()}"],
        capture_output=True, text=True, timeout=30)
    assert time.monotonic() - start < 10
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "--scheduler" in done.stderr, done.stderr


def test_bad_spec_is_refused_before_anything_is_scheduled(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.format(cases=4, starts=1).replace("[50.0, 110.0]", "[50.0, -110.0]"))
    done = subprocess.run(
        [SITSTAND, "sweep", "--spec", str(spec), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "subject.mass_kg" in done.stderr and done.stderr.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_worker_environ_drops_trimming_keeps_one_thread():
    from sitstand.batch.run import TRIM_VARIABLE, worker_environ

    env = worker_environ()
    assert TRIM_VARIABLE not in env
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        assert str(env[name]) == "1"
