"""Spring sizing and the tip's friction check."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import trapezoid

from sitstand.device.design import check_tip, size_spring
from sitstand.errors import InputError


def test_an_exact_spring_is_recovered_and_its_energy_is_the_work_over_the_stroke() -> None:
    d = np.linspace(1.0, 1.4, 200)
    k, L0 = 1500.0, 1.6
    F = k * (L0 - d)
    design = size_spring(d, F)
    assert design.stiffness_N_m == pytest.approx(k)
    assert design.free_length_m == pytest.approx(L0)
    assert design.preload_N == pytest.approx(k * (L0 - 1.4))
    assert design.stroke_m == pytest.approx(0.4) and design.locking_length_m == pytest.approx(1.4)
    assert design.energy_J == pytest.approx(trapezoid(F, d), rel=1e-6)
    assert design.fit_rms_N == pytest.approx(0.0, abs=1e-8)


def test_imposed_stiffness_fits_the_preload() -> None:
    d = np.linspace(1.0, 1.4, 50)
    F = 800.0 * (1.7 - d) + 5 * np.sin(20 * d)
    design = size_spring(d, F, stiffness_N_m=800.0)
    assert design.stiffness_N_m == 800.0
    assert design.free_length_m == pytest.approx(1.7, abs=0.01)


def test_a_force_that_never_pushes_is_refused() -> None:
    with pytest.raises(InputError, match="never pushes"):
        size_spring(np.linspace(1, 1.4, 10), -np.ones(10))


def test_tip_friction_and_weight_share() -> None:
    fy = np.array([0.0, 200.0, 300.0, 100.0])
    fx = np.array([5.0, 20.0, -45.0, 5.0])
    check = check_tip(np.column_stack([fx, fy]), body_weight_N=700.0, friction_mu=0.1)
    assert check.required_friction == pytest.approx(0.15)
    assert not check.holds
    assert check.peak_body_weight_share == pytest.approx(300 / 700)
    assert check_tip(np.column_stack([fx, fy]), 700.0, friction_mu=0.5).holds
