"""Curve comparison: time normalisation, RMSE, correlation, peak timing, validation dict."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sitstand.errors import InputError
from sitstand.measured.compare import (
    compare_curves,
    correlation,
    rmse,
    time_normalise,
    validation_record,
)


def bump(t, t0, t1, at):
    """A Gaussian bump peaking at fraction ``at`` of [t0, t1]."""
    x = (t - t0) / (t1 - t0)
    return np.exp(-(((x - at) / 0.1) ** 2))


def test_identical_and_time_stretched_curves_agree():
    tp = np.linspace(0.0, 1.5, 151)
    tm = np.linspace(2.0, 4.0, 401)  # a measured rise twice as long, elsewhere in time
    c = compare_curves("theta2", tp, bump(tp, 0, 1.5, 0.4), tm, bump(tm, 2.0, 4.0, 0.4),
                       unit="deg", peak_kind="max")
    assert c.rmse < 1e-3 and c.correlation == pytest.approx(1.0, abs=1e-5)
    assert c.peak_lag_pct == 0.0 and c.peak_measured_pct == pytest.approx(40.0)


def test_closed_forms():
    x = np.linspace(0, 1, 101)
    a = np.sin(3 * x)
    assert rmse(a, a + 0.25) == pytest.approx(0.25)
    assert correlation(a, 2 * a + 5) == pytest.approx(1.0)
    assert correlation(a, -a) == pytest.approx(-1.0)
    assert correlation(np.cos(2 * np.pi * x[:-1]), np.sin(2 * np.pi * x[:-1])) == pytest.approx(
        0.0, abs=1e-12)
    assert np.isnan(correlation(a, np.ones_like(a)))


def test_peak_timing_and_windows():
    t = np.linspace(0, 10, 1001)
    pred = bump(t, 1.0, 3.0, 0.3)
    meas = -2.0 * bump(t, 5.0, 7.0, 0.5)  # negative peak: absmax finds it
    c = compare_curves("tau_knee", t, pred, t, meas, predicted_window=(1.0, 3.0),
                       measured_window=(5.0, 7.0), peak_kind="absmax")
    assert c.peak_predicted_pct == pytest.approx(30.0)
    assert c.peak_measured_pct == pytest.approx(50.0)
    assert c.peak_lag_pct == pytest.approx(-20.0)
    assert c.peak_measured == pytest.approx(-2.0, abs=1e-3)


def test_time_normalise_linear_interpolation_is_exact_for_lines():
    t = np.array([0.0, 0.3, 1.1, 2.0])
    pct, y = time_normalise(t, 3 * t + 1, 0.5, 1.5, n_points=11)
    np.testing.assert_allclose(pct, np.linspace(0, 100, 11))
    np.testing.assert_allclose(y, 3 * np.linspace(0.5, 1.5, 11) + 1)
    _, both = time_normalise(t, np.column_stack([t, -t]), n_points=5)
    assert both.shape == (5, 2)
    with pytest.raises(InputError, match="outside the samples"):
        time_normalise(t, t, 0.5, 2.5)
    with pytest.raises(InputError, match="not after its start"):
        time_normalise(t, t, 1.0, 1.0)
    with pytest.raises(InputError, match="non-finite"):
        time_normalise(t, np.array([0, np.nan, 1, 2]))


def test_validation_record_is_json_ready():
    t = np.linspace(0, 1, 50)
    cs = [compare_curves("theta1", t, np.sin(t), t, np.sin(t) + 0.1, unit="deg"),
          compare_curves("flat", t, np.ones_like(t), t, t, unit="N")]
    rec = validation_record(cs, curves=True, meta={"rise": 1})
    text = json.dumps(rec, allow_nan=False)  # NaN correlation became null
    back = json.loads(text)
    assert back["curves"]["flat"]["correlation"] is None
    assert back["curves"]["theta1"]["rmse"] == pytest.approx(0.1)
    assert len(back["curves"]["theta1"]["percent"]) == 101
    with pytest.raises(InputError, match="appears twice"):
        validation_record([cs[0], cs[0]])
