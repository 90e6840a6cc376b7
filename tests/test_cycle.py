"""The sit-down on the device's spring, the lock, and the energy cycle (``sitstand cycle``).

One cycle of a small version of the aided-spring preset (8 segments, 60 samples, one
seeded start per motion) is predicted once for the module; the static locked hold is
checked against the principle of virtual work by finite differences of the potential
energy, independently of the Newton–Euler recursion the product uses.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sitstand.body.human import human_chain, three_link_body
from sitstand.errors import InputError
from sitstand.mechanism.human_device import human_device_loop
from sitstand.mechanism.kinematics import forward_kinematics
from sitstand.mechanism.loop_solve import solve_loop
from sitstand.scenarios.cycle import (
    Cycle,
    ground_for_lock,
    lock_engagement,
    locked_hold,
    predict_cycle,
    spring_work,
)
from sitstand.scenarios.model import device_parts
from sitstand.scenarios.scenario import HUMAN_JOINTS, Scenario, load_scenario

G = 9.81


def small(scenario: Scenario) -> Scenario:
    return replace(scenario, segments=8, samples=60, starts=1, name="small-spring")


@pytest.fixture(scope="module")
def preset() -> Scenario:
    return load_scenario("aided-spring")


@pytest.fixture(scope="module")
def cycle(preset: Scenario) -> Cycle:
    return predict_cycle(small(preset))


def shoulder(scenario: Scenario, q: np.ndarray) -> np.ndarray:
    body = three_link_body(scenario.subject)
    return np.array(forward_kinematics(human_chain(body), q)[-1].p, dtype=float).ravel()[:2]


def length_at(scenario: Scenario, q: np.ndarray, ground_x: float) -> float:
    s = shoulder(scenario, q)
    return float(np.hypot(ground_x - s[0], s[1]))


# --- the energy -------------------------------------------------------------------------


def test_the_sit_down_stores_what_the_rise_gets_back(cycle: Cycle) -> None:
    """Both quadratures against each other and against the closed form at the two poses
    (their device lengths from the forward kinematics, not from the solutions)."""
    sc, k = cycle.rise.scenario, cycle.spring
    seated = length_at(sc, sc.boundary.q_start, k.ground_x_m)
    standing = length_at(sc, sc.boundary.q_end, k.ground_x_m)
    closed = 0.5 * k.stiffness_N_m * (
        (k.free_length_m - seated) ** 2 - (k.free_length_m - standing) ** 2
    )
    assert closed > 10.0  # a real charge, not a vanishing one
    assert cycle.stored_J == pytest.approx(cycle.returned_J, rel=1e-6)
    assert cycle.stored_J == pytest.approx(closed, rel=1e-6)
    assert cycle.returned_J == pytest.approx(closed, rel=1e-6)
    assert cycle.balance_relative_error < 1e-6
    assert cycle.preload_after_sit_down_N == pytest.approx(
        k.stiffness_N_m * (k.free_length_m - seated), rel=1e-9
    )


def test_the_quadrature_has_converged_and_agrees_with_simpson(cycle: Cycle) -> None:
    """10 Gauss nodes a span against 20; and an independent Simpson rule on the reported
    201 samples of force and rate (less accurate: the power has kinks of its second
    derivative at the knots)."""
    assert cycle.rise_predictor is not None and cycle.sit_down_predictor is not None
    finer = spring_work(cycle.rise_predictor, cycle.rise, nodes=20)
    assert finer == pytest.approx(cycle.returned_J, rel=1e-10)
    finer = -spring_work(cycle.sit_down_predictor, cycle.sit_down, nodes=20)
    assert finer == pytest.approx(cycle.stored_J, rel=1e-10)
    for p, sign, value in ((cycle.rise, 1.0, cycle.returned_J),
                           (cycle.sit_down, -1.0, cycle.stored_J)):
        tr = p.trajectory
        power = tr["device_force_N"] * tr["device_qd_m_s"]
        t = tr["time_s"]
        h = t[1] - t[0]
        simpson = h / 3 * (power[0] + power[-1] + 4 * power[1:-1:2].sum()
                           + 2 * power[2:-1:2].sum())
        assert sign * simpson == pytest.approx(value, rel=1e-4)


# --- the sit-down -----------------------------------------------------------------------


def test_the_sit_down_is_the_rise_reversed_on_the_same_spring(cycle: Cycle) -> None:
    rise, sit = cycle.rise.trajectory, cycle.sit_down.trajectory
    assert sit["time_s"][-1] == pytest.approx(rise["time_s"][-1], rel=1e-12)
    for j in HUMAN_JOINTS:
        assert sit[f"{j}_q_rad"][0] == pytest.approx(rise[f"{j}_q_rad"][-1], abs=1e-12)
        assert sit[f"{j}_q_rad"][-1] == pytest.approx(rise[f"{j}_q_rad"][0], abs=1e-12)
        assert sit[f"{j}_qd_rad_s"][0] == pytest.approx(-rise[f"{j}_qd_rad_s"][-1], abs=1e-9)
        assert sit[f"{j}_qd_rad_s"][-1] == pytest.approx(-rise[f"{j}_qd_rad_s"][0], abs=1e-9)
    # the preset's seat-off rate, reversed at seat contact
    assert rise["hip_qd_rad_s"][0] == pytest.approx(-0.85, abs=1e-9)
    assert sit["hip_qd_rad_s"][-1] == pytest.approx(0.85, abs=1e-9)
    # the spring is the one built: nothing co-designed in the sit-down
    device = cycle.sit_down.scenario.device
    assert device is not None and device.ground_x_range_m is None
    assert device.stiffness_N_m == cycle.spring.stiffness_N_m
    assert device.ground_x_m == cycle.spring.ground_x_m
    assert device.free_length_m == cycle.rise.best.design["free_length_m"]
    assert cycle.sit_down.best.design == {}  # stiffness, free length, ground: parameters
    assert cycle.sit_down.summary["device_ground_x_m"] == cycle.spring.ground_x_m
    assert sit["device_length_m"][-1] == pytest.approx(rise["device_length_m"][0], abs=1e-12)
    # the model is symmetric under time reversal (no friction, the spring conservative, an
    # effort criterion), so the reversed rise is a feasible sit-down of the same effort;
    # the sit-down, started from it too, finds one at least as good
    assert cycle.sit_down.best.objective <= cycle.rise.best.objective * (1 + 1e-3)
    assert cycle.success and cycle.sit_down.status == "solved"
    assert set(cycle.sit_down.summary["capacity_use_pct"]) == set(HUMAN_JOINTS)


# --- the lock ---------------------------------------------------------------------------


def test_the_lock_engages_where_the_rise_first_reaches_its_length(cycle: Cycle) -> None:
    lock, k = cycle.lock, cycle.spring
    tr = cycle.rise.trajectory
    assert lock.length_m == pytest.approx(tr["device_length_m"][-1], abs=1e-12)
    assert lock.preload_N == pytest.approx(
        k.stiffness_N_m * (k.free_length_m - lock.length_m), rel=1e-12
    )
    assert 0.0 < lock.engages_at_s <= tr["time_s"][-1]
    before = tr["time_s"] < lock.engages_at_s - 0.02
    assert np.all(tr["device_length_m"][before] < lock.length_m - 1e-3)
    at = np.interp(lock.engages_at_s, tr["time_s"], tr["device_length_m"])
    assert at == pytest.approx(lock.length_m - 1e-3, abs=2e-4)
    assert lock.rise_longest_m >= lock.length_m - 1e-12


def test_lock_engagement_on_a_known_ramp() -> None:
    t = np.linspace(0.0, 1.0, 11)
    d = 1.0 + 0.1 * t  # reaches 1.099 (1 mm short of 1.1) at t = 0.99
    assert lock_engagement(t, d, 1.1) == pytest.approx(0.99, abs=1e-12)
    assert np.isnan(lock_engagement(t, d, 1.2))
    assert lock_engagement(t, d, 1.0) == 0.0


def _virtual_work_torques(scenario: Scenario, q: np.ndarray, ground_x: float,
                          push: float) -> np.ndarray:
    """τ = ∇_θ V − push ∇_θ d on the six-bar by central differences (static, locked):
    the human's torques and the frame's push do the work the potential energy of every
    link (human and frame) takes up along any motion the loop allows."""
    body = three_link_body(scenario.subject)
    closed = human_device_loop(body, ground_x, device_parts(scenario), redundant=False)
    chain = closed.chain

    def energy_and_length(theta: np.ndarray) -> tuple[float, float]:
        q_full = solve_loop(closed, theta)
        frames = forward_kinematics(chain, q_full)
        V = sum(j.link.mass * G * float(np.array(frames[i].point(j.link.com)).ravel()[1])
                for i, j in enumerate(chain.joints))
        return V, float(q_full[4])

    h = 1e-6
    grad_V, grad_d = np.zeros(3), np.zeros(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        (Vp, dp), (Vm, dm) = energy_and_length(q + e), energy_and_length(q - e)
        grad_V[i], grad_d[i] = (Vp - Vm) / (2 * h), (dp - dm) / (2 * h)
    return grad_V - push * grad_d


POSES_DEG = [(85.0, 5.0, -10.0), (80.0, 20.0, -30.0), (70.0, 60.0, -60.0), (90.0, 0.0, 20.0)]


@pytest.mark.parametrize("pose", POSES_DEG)
@pytest.mark.parametrize("ground_x", [0.15, 0.35, -0.1])
def test_the_locked_hold_by_virtual_work(preset: Scenario, pose: tuple[float, ...],
                                         ground_x: float) -> None:
    q = np.radians(pose)
    hold = locked_hold(preset, q, ground_x)
    tau = np.array([hold.human_torque_Nm[j] for j in HUMAN_JOINTS])
    expected = _virtual_work_torques(preset, q, ground_x, hold.load_N)
    np.testing.assert_allclose(tau, expected, atol=1e-5)
    unloaded = np.array([hold.human_torque_unloaded_Nm[j] for j in HUMAN_JOINTS])
    np.testing.assert_allclose(unloaded, _virtual_work_torques(preset, q, ground_x, 0.0),
                               atol=1e-5)
    # the least-squares push over push >= 0, by a scan of the independent torques
    a = _virtual_work_torques(preset, q, ground_x, 0.0)
    c = a - _virtual_work_torques(preset, q, ground_x, 1.0)
    pushes = np.linspace(0.0, 1000.0, 200001)
    best = pushes[np.argmin(np.linalg.norm(a[None, :] - pushes[:, None] * c[None, :], axis=1))]
    assert hold.load_N == pytest.approx(best, abs=0.01)
    assert hold.clipped == (best == 0.0)
    body = three_link_body(preset.subject)
    assert hold.body_weight_share == pytest.approx(
        hold.load_N / ((body.mass_kg + body.feet_mass_kg) * G), rel=1e-12
    )


def test_a_leaning_pose_is_propped_and_a_backward_one_is_not(preset: Scenario) -> None:
    """Both branches of the clip: the frame in front props a forward lean (a real push),
    and would have to pull on a backward one (so it carries nothing)."""
    forward = locked_hold(preset, np.radians([90.0, 0.0, -20.0]), 0.15)
    backward = locked_hold(preset, np.radians([90.0, 0.0, 20.0]), 0.15)
    assert forward.load_N > 100.0 and not forward.clipped
    assert sum(v**2 for v in forward.human_torque_Nm.values()) < 0.1 * sum(
        v**2 for v in forward.human_torque_unloaded_Nm.values())
    assert backward.load_N == 0.0 and backward.clipped
    assert backward.human_torque_Nm == backward.human_torque_unloaded_Nm


def test_a_massless_frame_holds_with_g_minus_j_transpose_f(preset: Scenario) -> None:
    """The brief's form τ = G(q) − Jᵀ(λ u) on the human chain alone, for a frame of no mass
    (G and J by central differences of the human's potential and shoulder position)."""
    device = preset.device
    assert device is not None
    massless = replace(preset, device=replace(device, sleeve_mass_kg=0.0, rod_mass_kg=0.0))
    q, ground_x = np.radians([80.0, 20.0, -30.0]), 0.2
    hold = locked_hold(massless, q, ground_x)
    body = three_link_body(preset.subject)
    chain = human_chain(body)

    def potential(theta: np.ndarray) -> float:
        frames = forward_kinematics(chain, theta)
        return sum(j.link.mass * G * float(np.array(frames[i].point(j.link.com)).ravel()[1])
                   for i, j in enumerate(chain.joints))

    h = 1e-6
    grav, J = np.zeros(3), np.zeros((2, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        grav[i] = (potential(q + e) - potential(q - e)) / (2 * h)
        J[:, i] = (shoulder(preset, q + e) - shoulder(preset, q - e)) / (2 * h)
    s = shoulder(preset, q)
    u = (s - np.array([ground_x, 0.0])) / np.linalg.norm(s - np.array([ground_x, 0.0]))
    tau = np.array([hold.human_torque_Nm[j] for j in HUMAN_JOINTS])
    np.testing.assert_allclose(tau, grav - J.T @ (hold.load_N * u), atol=1e-5)
    assert hold.load_N > 100.0
    # the floor takes the frame's push at the tip
    np.testing.assert_allclose(hold.tip_force_N, hold.load_N * u, atol=1e-8)


def test_a_given_lock_length_fixes_the_ground_point(preset: Scenario) -> None:
    x = ground_for_lock(preset, 1.45, "lock_length_m")
    assert length_at(preset, preset.boundary.q_end, x) == pytest.approx(1.45, abs=1e-12)
    assert x > shoulder(preset, preset.boundary.q_end)[0]
    with pytest.raises(InputError, match=r"^lock_length_m: 1 m cannot reach the floor"):
        ground_for_lock(preset, 1.0, "lock_length_m")
    with pytest.raises(InputError, match=r"^--lock-length: .*cannot reach"):
        ground_for_lock(preset, 1.65, "--lock-length")  # longer than the frame opens


# --- the command ------------------------------------------------------------------------


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", "from sitstand.cli import main; main()", *args],
        capture_output=True, text=True, timeout=600,
    )


def small_scenario_file(tmp_path: Path) -> Path:
    text = load_scenario("aided-spring").source_text
    for key, value in (("segments", "8"), ("samples", "60"), ("starts", "1")):
        text = re.sub(rf"(?m)^{key} = .*$", f"{key} = {value}", text)
    path = tmp_path / "small-spring.toml"
    path.write_text(text.replace('name = "aided-spring"', 'name = "small-spring"'))
    return path


def test_the_command_writes_both_motions_and_the_cycle(tmp_path: Path) -> None:
    out = tmp_path / "cycle"
    result = run("cycle", "--scenario", str(small_scenario_file(tmp_path)), "--starts", "1",
                 "--frames", "2", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "physically valid" in result.stdout and "energy: sit-down stores" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    for key in ("spring_energy_stored_J", "spring_energy_returned_J",
                "energy_balance_relative_error", "preload_after_sit_down_N", "lock", "spring",
                "within_capacity", "status", "runs"):
        assert key in summary, key
    assert summary["energy_balance_relative_error"] < 1e-6
    assert summary["spring_energy_stored_J"] > 10.0
    assert set(summary["lock"]) >= {"length_m", "engages_at_s", "preload_N", "locked_load_N",
                                    "locked_load_body_weight_share"}
    assert set(summary["spring"]) == {"stiffness_N_m", "free_length_m", "ground_x_m"}
    assert summary["status"] == {"sit_down": "solved", "rise": "solved"}
    for motion in ("sit_down", "rise"):
        use = summary["runs"][motion]["capacity_use_pct"]
        assert summary["within_capacity"][motion] == all(v <= 100 for v in use.values())
        assert (out / motion / "trajectory.csv").exists()
        assert (out / motion / "summary.json").exists()
    assert json.loads((out / "cycle.json").read_text())["spring"] == summary["spring"]
    assert (out / "report.html").exists()


@pytest.mark.parametrize(
    ("args", "field"),
    [
        (("--scenario", "unaided"), "--scenario"),
        (("--lock-length", "1.0"), "--lock-length"),
        (("--lock-length", "nan"), "--lock-length"),
        (("--mass", "5"), "--mass"),
    ],
)
def test_bad_input_is_one_line_naming_the_field(tmp_path: Path, args: tuple[str, ...],
                                                field: str) -> None:
    out = tmp_path / "bad"
    result = run("cycle", *args, "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and field in lines[0], lines
    assert not out.exists()
