"""``import sitstand as ss``: the public API, and that it answers as the command line does."""

from __future__ import annotations

import html
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sitstand as ss
from sitstand.errors import InputError
from sitstand.report.tables import read_trajectory_csv
from sitstand.scenarios.scenario import preset_names

TIMING = {"solve_time_s", "build_time_s", "wall_time_s"}
"""The summary's keys that measure time, not the answer (they differ run to run)."""


def without_timing(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: without_timing(v) for k, v in value.items() if k not in TIMING}
    if isinstance(value, list):
        return [without_timing(v) for v in value]
    return value


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", "from sitstand.cli import main; main()", *args],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def rise() -> ss.Rise:
    return ss.predict("unaided", mass=82, height=1.80, starts=1)


def test_import_is_fast_and_loads_no_solver() -> None:
    code = ("import sys, time; t = time.perf_counter(); import sitstand; "
            "print(time.perf_counter() - t, *(m in sys.modules for m in "
            "('casadi', 'matplotlib', 'pandas', 'numpy')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert float(out[0]) <= 0.5
    assert out[1:] == ["False"] * 4
    assert callable(ss.predict) and callable(ss.compare) and callable(ss.design)
    assert ss.load_scenario("unaided").name == "unaided"
    assert ss.Subject(mass_kg=60.0).mass_kg == 60.0
    with pytest.raises(AttributeError):
        ss.no_such_name  # noqa: B018


# The hands-on-a-support presets (issue 17) cost 10-45 s each here (for 75 kg their feet's
# contact rows bind and each iteration of the five-link model is dear); test_arm_support
# and test_strategies_cli run them.
@pytest.mark.parametrize(
    "preset", [p for p in preset_names() if p not in ("armrests", "grab-bar")])
def test_python_and_the_command_line_give_the_same_summary(preset: str, tmp_path: Path) -> None:
    """Bit for bit, apart from the timings: summary.json and trajectory.csv of
    ``sitstand predict`` against ``ss.predict`` (an aided preset's twin start included)."""
    out = tmp_path / preset
    done = cli("predict", "--scenario", preset, "--mass", "75", "--starts", "1", "--frames", "2",
               "--out", str(out), "--quiet")
    assert done.returncode == 0, done.stderr
    python = ss.predict(preset, mass=75, starts=1)
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["subject"]["mass_kg"] == 75.0
    assert without_timing(python.summary) == without_timing(on_disk)
    table = read_trajectory_csv(out / "trajectory.csv")
    frame = python.trajectory
    assert list(frame.columns) == list(table)
    for name, column in table.items():
        np.testing.assert_array_equal(frame[name].to_numpy(), column, err_msg=name)
    log = (out / "solver.log").read_text()
    # one line per start of the reported problem (with the feet's rows imposed: the
    # relaxed problem's distinct optima, each naming the starts that reached it)
    assert on_disk["solver"]["starts"] == log.count("  start ") >= 1
    imposed = on_disk["solver"]["feet_contact_rows"] == "imposed"
    if ss.load_scenario(preset).device is not None:  # the policy itself: the unaided
        # twin's motion is a start of an aided preset
        if imposed:
            assert "the unaided motion" in log  # within a relaxed optimum's start
        else:
            assert "start default: solved" in log and "start the unaided motion: solved" in log
            assert any(r.extra.get("start") == "the unaided motion"
                       for r in python.prediction.results)
    if imposed:
        assert "start the relaxed optimum 1 (reached from " in log


def test_a_rise_as_a_table_a_figure_and_a_folder(rise: ss.Rise, tmp_path: Path) -> None:
    assert rise.success and rise.status == "solved"
    assert rise.summary["subject"] == {"mass_kg": 82.0, "height_m": 1.8, "sex": "male"}
    frame = rise.trajectory
    assert len(frame) == 201 and frame["time_s"].iloc[-1] == pytest.approx(2.0)
    peak = float(frame["knee_tau_Nm"].abs().max())
    assert peak == rise.summary["peak_abs_torque_Nm"]["knee"]
    fig = rise.plot()
    knee = fig.axes[1].lines[0]
    np.testing.assert_array_equal(knee.get_ydata(), frame["knee_tau_Nm"].to_numpy())
    assert "both legs" in fig.axes[0].get_ylabel()
    folder = rise.write(tmp_path / "rise", frames=2)
    assert json.loads((folder / "summary.json").read_text()) == rise.summary
    assert (folder / ".sitstand").exists() and (folder / "report.html").exists()
    with pytest.raises(InputError, match="exists"):
        rise.write(folder, frames=2)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("not sitstand's")
    with pytest.raises(InputError):  # a folder sitstand did not write, even with overwrite
        rise.write(tmp_path / "mine", overwrite=True, frames=2)
    assert (tmp_path / "mine" / "notes.txt").read_text() == "not sitstand's"
    rise.write(folder, overwrite=True, frames=2)


def test_duration_and_subject_arguments() -> None:
    sc = ss.load_scenario("unaided")
    faster = ss.predict(sc, ss.Subject(mass_kg=60.0, height_m=1.65, sex="female"),
                        strength={"knee": 0.8}, age=70, duration=1.5, starts=1)
    s = faster.summary
    assert s["duration_s"] == 1.5 and faster.trajectory["time_s"].iloc[-1] == 1.5
    assert s["subject"] == {"mass_kg": 60.0, "height_m": 1.65, "sex": "female"}
    assert s["capacity_model"]["age_years"] == 70.0
    assert s["capacity_model"]["strength"]["knee"] == 0.8


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"mass": 300}, "mass: must be within 20-250 kg, got 300"),
        ({"height": "tall"}, "height: must be a number"),
        ({"sex": "other"}, "sex: must be 'male' or 'female'"),
        ({"strength": {"elbow": 0.5}}, "strength: unknown joint 'elbow'"),
        ({"strength": {"knee": 3}}, "strength knee: must be within 0.01-2"),
        ({"duration": 0}, "duration: must be > 0"),
        ({"duration": 25}, "duration: at most 20 s"),
        ({"starts": 0}, "starts: must be a whole number >= 1"),
        ({"scenario": "no-such-preset"}, "neither a file nor a preset"),
        ({"scenario": 3}, "scenario: give a preset name"),
    ],
)
def test_bad_arguments_are_one_line_naming_the_argument(kwargs: dict[str, Any],
                                                        message: str) -> None:
    with pytest.raises(InputError, match=message.replace("(", r"\(")) as caught:
        ss.predict(**kwargs)
    assert "\n" not in str(caught.value)


def test_bad_starts_are_refused_before_any_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    import sitstand.scenarios.predict as library

    def no_build(*_: Any, **__: Any) -> None:
        raise AssertionError("a problem was built before the bad starts were refused")

    monkeypatch.setattr(library, "prepare", no_build)
    with pytest.raises(InputError, match="starts: must be a whole number >= 1, got 0"):
        ss.predict("aided-spring", starts=0)  # before the unaided twin is solved
    with pytest.raises(InputError, match="got 1.5"):
        ss.compare(starts=1.5)  # type: ignore[arg-type]


def test_bad_design_and_compare_arguments() -> None:
    with pytest.raises(InputError, match="scenario: unaided: has no device"):
        ss.compare("unaided")
    with pytest.raises(InputError, match="goal"):
        ss.design(goal="cheapest")
    with pytest.raises(InputError, match="ground_points: 5: "):
        ss.design(ground_points=[5.0])
    with pytest.raises(InputError, match="stiffness_factors: must be finite numbers > 0"):
        ss.design(stiffness_factors=[1.0, -1.0])
    with pytest.raises(InputError, match="strength_sweep: 'elbow'"):
        ss.design(strength_sweep=("elbow", [0.5, 1.0]))


@pytest.mark.parametrize(("value", "message"), [("-1", "--duration: must be > 0, got -1"),
                                               ("30", "--duration: at most 20 s"),
                                               ("abc", "--duration")])
def test_predict_duration_option_is_checked(value: str, message: str, tmp_path: Path) -> None:
    done = cli("predict", "--duration", value, "--out", str(tmp_path / "d"))
    assert done.returncode == 2 and message in done.stderr
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert not (tmp_path / "d").exists()


def test_a_design_and_its_folder(tmp_path: Path) -> None:
    """ss.design's summary and record are the folder's summary.json and design.json."""
    result = ss.design(goal="min-effort", ground_points=[], starts=1)
    assert result.goal == "min-effort" and result.aided.success
    assert result.summary["design_goal"] == "min-effort"
    assert result.summary["design_spring"]["stiffness_N_m"] == pytest.approx(
        result.aided.summary["design"]["stiffness_N_m"])
    folder = result.write(tmp_path / "design", frames=2)
    assert json.loads((folder / "summary.json").read_text()) == result.summary
    assert json.loads((folder / "design.json").read_text()) == result.record
    assert result.verdict in html.unescape((folder / "report.html").read_text())
    assert list(result.trajectory.index.get_level_values("run").unique()) == ["unaided", "aided"]
