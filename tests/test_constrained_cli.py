"""`sitstand inverse-dynamics` on a model with [[loops]]."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from sitstand.cli import main
from sitstand.io.modelfile import load_model
from sitstand.mechanism.loop import closed_chain_from_tables
from sitstand.mechanism.loop_solve import LoopSolver


def _write_motion(path: Path, Q: np.ndarray, t: np.ndarray, names) -> None:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time", *[f"q_{j}" for j in names]])
        for ti, q in zip(t, Q):
            w.writerow([ti, *q])


def test_closed_loop_inverse_dynamics_command(tmp_path: Path, capsys) -> None:
    parsed = load_model("human-device")
    closed = closed_chain_from_tables(parsed.chain, parsed.extra, parsed.source)
    t = np.linspace(0, 2, 41)
    a, b = np.radians([63, 100, -110]), np.radians([88, 5, -15])
    x = (t / 2)[:, None]
    Q = LoopSolver(closed).solve_path(a + (b - a) * (10 * x**3 - 15 * x**4 + 6 * x**5))
    motion = tmp_path / "m.csv"
    _write_motion(motion, Q, t, closed.chain.joint_names)
    out = tmp_path / "o.csv"
    try:
        main(["inverse-dynamics", "--model", "human-device", "--motion", str(motion),
              "--out", str(out)])
    except SystemExit as exc:
        assert exc.code in (0, None)
    printed = capsys.readouterr().out
    assert "loop closure residual: max" in printed
    header = out.read_text().splitlines()[0].split(",")
    for col in ("tau_knee", "tau_hip", "tau_device", "lambda_x", "lambda_y", "fy_ankle"):
        assert col in header
    assert "tau_ankle" not in header
    # an unclosed motion is refused, exit status 2, nothing written
    Q[:, 4] += 0.05
    _write_motion(motion, Q, t, closed.chain.joint_names)
    bad = tmp_path / "bad.csv"
    try:
        main(["inverse-dynamics", "--model", "human-device", "--motion", str(motion),
              "--out", str(bad)])
    except SystemExit as exc:
        assert exc.code == 2
    assert "not closed" in capsys.readouterr().err and not bad.exists()
