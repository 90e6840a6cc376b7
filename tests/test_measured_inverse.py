"""Inverse dynamics of measured rises: smoothing, .mot round trip, whole-body balance."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from sample_data import STS1
from scipy.interpolate import make_smoothing_spline

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.dynamics.lagrange import lagrangian_inverse_dynamics
from sitstand.errors import InputError
from sitstand.io.opensim_files import read_storage, write_coordinates
from sitstand.measured.inverse import (
    SplineSettings,
    centre_of_mass_vertical_force,
    compare_ground_reaction,
    rise_inverse_dynamics,
    smoothing_lambda,
    spline_derivatives,
)
from sitstand.measured.mapping import coordinates_from_three_links, map_to_three_links
from sitstand.measured.segment import segment_recording

SUBJECT = Subject(mass_kg=70.0, height_m=1.75)  # STS1 has no anthropometrics: assumed


def lagrange_function(chain):
    """τ = M q̈ + C q̇ + G from the Lagrangian terms, compiled (symbolic q needed)."""
    q, qd, qdd = (ca.SX.sym(n, 3) for n in ("q", "qd", "qdd"))
    f = ca.Function("lagrange", [q, qd, qdd], [lagrangian_inverse_dynamics(chain, q, qd, qdd)])
    return lambda *x: np.array(f(*x)).ravel()


def sts1():
    return read_storage(STS1)


def gain(freq_hz, cutoff_hz, dt=0.01, seconds=20.0):
    t = np.arange(0, seconds, dt)
    y = np.sin(2 * np.pi * freq_hz * t)
    f = make_smoothing_spline(t, y, lam=smoothing_lambda(cutoff_hz, dt))(t)
    mid = slice(len(t) // 4, 3 * len(t) // 4)
    return np.sqrt(np.mean(f[mid] ** 2) / np.mean(y[mid] ** 2))


def test_cutoff_sets_half_gain_and_fourth_power_roll_off():
    # Derived gain 1 / (1 + (f / fc)^4): 0.5 at fc, 1/17 at 2 fc, 0.9961 at fc / 2.
    assert gain(6.0, 6.0) == pytest.approx(0.5, abs=0.02)
    assert gain(12.0, 6.0) == pytest.approx(1 / 17, abs=0.01)
    assert gain(3.0, 6.0) == pytest.approx(1 / (1 + 1 / 16), abs=0.01)
    with pytest.raises(InputError, match="^cutoff_hz"):
        smoothing_lambda(0.0, 0.01)


def test_spline_derivatives_of_a_slow_signal_match_the_analytic_ones():
    t = np.arange(0, 4, 0.01)
    w = 2 * np.pi * 0.5
    y = np.column_stack([np.sin(w * t), 0.3 * np.cos(2 * w * t)])
    s, sd, sdd, info = spline_derivatives(t, y, SplineSettings(cutoff_hz=6.0))
    inner = slice(50, -50)
    np.testing.assert_allclose(s[inner], y[inner], atol=1e-3)
    np.testing.assert_allclose(sd[inner, 0], w * np.cos(w * t[inner]), atol=0.01 * w)
    np.testing.assert_allclose(sdd[inner, 0], -w**2 * np.sin(w * t[inner]), atol=0.03 * w**2)
    assert info["cutoff_hz"] == 6.0 and info["lam"] == pytest.approx(smoothing_lambda(6, 0.01))


def predicted_rise(n=201, duration=1.5):
    """A smooth rise between the study's seated and standing poses (rad)."""
    t = np.linspace(0, duration, n)
    x = t / duration
    s = 10 * x**3 - 15 * x**4 + 6 * x**5
    q0, q1 = np.radians([63.0, 110.0, -113.0]), np.radians([90.0, 0.0, 0.0])
    return t, q0 + (q1 - q0) * s[:, None]


def test_predicted_motion_written_as_mot_gives_the_same_torques(tmp_path):
    t, q = predicted_rise()
    tilt = np.radians(-15 * np.sin(np.pi * t / t[-1]))
    write_coordinates(tmp_path / "pred.mot", t, coordinates_from_three_links(q, pelvis_tilt=tilt))
    back = map_to_three_links(read_storage(tmp_path / "pred.mot"))
    spline = SplineSettings(cutoff_hz=8.0)
    before = rise_inverse_dynamics(t, q, SUBJECT, spline=spline)
    after = rise_inverse_dynamics(back.time, back.q, SUBJECT, spline=spline)
    np.testing.assert_allclose(after.tau, before.tau, atol=1e-6)
    np.testing.assert_allclose(after.grf, before.grf, atol=1e-6)
    # And against the Lagrangian formulation on the spline states (another method).
    lagrange = lagrange_function(human_chain(three_link_body(SUBJECT)))
    for k in (20, 100, 180):
        tau_l = lagrange(after.q[k], after.qd[k], after.qdd[k])
        np.testing.assert_allclose(after.tau[k], tau_l, atol=1e-9)


def test_smoothed_torques_approach_the_exact_ones_inside_the_rise():
    t, q = predicted_rise(n=301, duration=2.0)
    dyn = rise_inverse_dynamics(t, q, SUBJECT, spline=SplineSettings(cutoff_hz=10.0))
    x = t / t[-1]
    ds = (30 * x**2 - 60 * x**3 + 30 * x**4) / t[-1]
    dds = (60 * x - 180 * x**2 + 120 * x**3) / t[-1] ** 2
    dq = np.radians([27.0, -110.0, 113.0])
    lagrange = lagrange_function(human_chain(three_link_body(SUBJECT)))
    for k in range(40, 261, 40):
        exact = lagrange(q[k], dq * ds[k], dq * dds[k])
        np.testing.assert_allclose(dyn.tau[k], exact, atol=0.02 * np.abs(exact).max() + 0.5)


def test_sts1_rise_whole_body_balance_and_plausible_torques():
    s = sts1()
    rise = segment_recording(s)[1]
    m = map_to_three_links(s)
    dyn = rise_inverse_dynamics(m.time, m.q, SUBJECT, window=(rise.seat_off_s, rise.end_s))
    assert dyn.time[0] == pytest.approx(rise.seat_off_s) and dyn.spline["lam"] > 0
    # Newton for the whole body (CoM kinematics) = the recursion's ankle reaction + feet.
    fy = centre_of_mass_vertical_force(dyn)
    np.testing.assert_allclose(fy, dyn.grf[:, 1], rtol=1e-10, atol=1e-8)
    # Plausibility (70 kg, 1.75 m assumed): seen peaks 137-230 N·m on rise 1 at 6 Hz.
    assert np.all(np.abs(dyn.tau).max(axis=0) < 400)
    assert 1.1 < dyn.grf[:, 1].max() / dyn.body_weight_n < 2.0
    cop = dyn.cop_x[np.isfinite(dyn.cop_x)]
    assert cop.min() > -0.3 and cop.max() < 0.4


def test_measured_grf_is_windowed_with_the_motion_and_bad_windows_are_named():
    t, q = predicted_rise()
    fake = np.column_stack([np.zeros_like(t), 700 + t])
    dyn = rise_inverse_dynamics(t, q, SUBJECT, window=(0.3, 1.2), measured_grf=fake)
    assert dyn.measured_grf is not None
    np.testing.assert_allclose(dyn.measured_grf[:, 1], 700 + dyn.time)
    # The model's own force as "measured" agrees exactly; an offset of 70 N shows as such.
    same = rise_inverse_dynamics(t, q, SUBJECT)
    ok = compare_ground_reaction(rise_inverse_dynamics(t, q, SUBJECT, measured_grf=same.grf))
    assert ok["rmse"] == pytest.approx(0.0, abs=1e-9) and ok["correlation"] == pytest.approx(1)
    off = compare_ground_reaction(rise_inverse_dynamics(
        t, q, SUBJECT, measured_grf=same.grf + np.array([0.0, 70.0])))
    assert off["rmse"] == pytest.approx(70.0, rel=1e-9)
    assert off["rmse_bw"] == pytest.approx(70.0 / (70.0 * 9.81))
    with pytest.raises(InputError, match="^measured_grf: none given"):
        compare_ground_reaction(same)
    with pytest.raises(InputError, match="^window:"):
        rise_inverse_dynamics(t, q, SUBJECT, window=(1.0, 9.0))
    with pytest.raises(InputError, match="^measured_grf:"):
        rise_inverse_dynamics(t, q, SUBJECT, measured_grf=fake[:10])
