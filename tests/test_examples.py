"""The examples run, and say what they should: every script of ``examples/`` and the
notebook ``examples/tour.ipynb`` (executed with nbclient in a fresh kernel)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def example(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_example_is_tested() -> None:
    scripts = {p.stem for p in EXAMPLES.glob("*.py")}
    assert scripts == {"unaided_rise", "compare_device", "weak_knee", "measured_rise"}
    assert {p.name for p in EXAMPLES.glob("*.ipynb")} == {"tour.ipynb"}


def test_unaided_rise_as_a_user_runs_it(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, str(EXAMPLES / "unaided_rise.py"), "out/rise"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "solved: every validity check passes"
    assert lines[2].startswith("knee: peak ") and "both legs combined" in lines[2]
    assert (tmp_path / "out" / "rise" / "report.html").is_file()


def test_compare_device_example(tmp_path: Path) -> None:
    both = example("compare_device").main(starts=1, quiet=True)
    assert both.unaided.success and both.aided.success
    # the printed changes, recomputed from the two trajectories' own peaks
    u, a = both.unaided.trajectory, both.aided.trajectory
    for joint in ("ankle", "knee", "hip"):
        pu, pa = u[f"{joint}_tau_Nm"].abs().max(), a[f"{joint}_tau_Nm"].abs().max()
        assert both.changes[f"{joint}_peak_reduction_pct"] == pytest.approx(
            100 * (pu - pa) / pu, rel=1e-12)
    assert both.changes["knee_peak_reduction_pct"] > 0  # the device relieves the knee
    assert both.summary["runs"]["aided"]["device_force_mode"] == "spring"
    folder = both.write(tmp_path / "cmp", frames=2)  # summary.json is .summary
    assert json.loads((folder / "summary.json").read_text()) == both.summary
    assert json.loads((folder / "comparison.json").read_text()) == json.loads(
        json.dumps(both.record, default=str))


def test_weak_knee_example_rises_with_the_device_within_strength() -> None:
    """A 52 % knee: not alone, but with the device designed for within-capacity, every
    joint within strength on the audit's dense grid (the NumPy strength surfaces)."""
    from sitstand.body.strength import torque_bounds
    from sitstand.scenarios.predict import _numbers, prepare
    from sitstand.scenarios.scenario import HUMAN_JOINTS
    from sitstand.scenarios.validity import dense_times

    alone, device = example("weak_knee").main(quiet=True)
    assert not alone.success  # cannot rise alone within his strength
    assert device.met and device.prediction.status == "solved"
    p = device.prediction
    checks = {c.name: c for c in p.checks}
    assert checks["joint torques within strength"].ok
    compiled = prepare(device.scenario).compiled
    P = compiled.arguments(**_numbers(p.scenario))["p"]
    pr = compiled.problem
    ev = compiled.evaluate(np.asarray(p.best.x, float), P, dense_times(pr.samples,
                                                                       pr.dense_factor))
    q, qd, tau = ev["q"], ev["qd"], ev["signals"]["tau_human"]
    for i, j in enumerate(HUMAN_JOINTS):
        lower, upper = torque_bounds(j, q[:, i], qd[:, i], p.scenario.subject)
        assert np.all(tau[:, i] <= upper + 1e-3) and np.all(tau[:, i] >= lower - 1e-3), j
    # the least assistance: the push is capped just above the least peak push found
    least = device.least_push.summary["peak_device_force_N"]
    assert 0 < least <= p.summary["peak_device_force_N"] <= least * 1.02 + 1.0 + 1e-6


def test_measured_rise_example() -> None:
    result = example("measured_rise").main(quiet=True)
    assert result.success
    rise = result.record["meta"]["rise"]  # rise 1 began before the recording started
    assert (rise["number"], rise["of"]) == (2, 5)
    curves = {c.name: c for c in result.comparisons}
    angles = [c for c in result.comparisons if c.unit == "deg"]
    assert angles and all(c.correlation > 0.8 for c in angles), curves
    assert all(np.isfinite(c.rmse) for c in result.comparisons)


def test_tour_notebook_runs_in_a_fresh_kernel(tmp_path: Path) -> None:
    nbformat = pytest.importorskip("nbformat")
    from nbclient import NotebookClient

    notebook = nbformat.read(EXAMPLES / "tour.ipynb", as_version=4)
    assert all(not c.get("outputs") for c in notebook.cells if c.cell_type == "code"), \
        "the notebook is stored without outputs"
    NotebookClient(notebook, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [c.outputs for c in notebook.cells if c.cell_type == "code"]
    assert "'solved'" in outputs[0][0]["data"]["text/plain"]
    assert any("image/png" in o.get("data", {}) for o in outputs[3])  # rise.plot()
    assert (tmp_path / "out" / "tour" / "report.html").is_file()
