"""Spring sizing and the tip's friction check."""

from __future__ import annotations

import csv
import io
from dataclasses import asdict

import numpy as np
import pytest
from scipy.integrate import trapezoid

from sitstand.device.design import check_tip, size_spring
from sitstand.errors import InputError
from sitstand.scenarios.design import design_device, sweep_csv
from sitstand.scenarios.predict import prepare
from sitstand.scenarios.scenario import load_scenario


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


def test_a_fixed_free_length_is_a_parameter_that_equals_pinning_its_range() -> None:
    """``device.free_length_m`` fixes L0 as an NLP parameter (one build for every L0),
    and gives the optimum of the co-design with the range pinned at that L0."""
    from dataclasses import replace

    from sitstand.scenarios.model import structure_key
    from sitstand.scenarios.predict import _motion, _numbers

    base = load_scenario("aided-spring")
    base = replace(base, starts=1, device=replace(base.device, stiffness_N_m=800.0,
                                                  ground_x_range_m=None))
    free = prepare(base).compiled.solve(**_numbers(base))  # L0 co-designed, k fixed
    assert free.success
    L0 = free.design["free_length_m"]
    pinned = replace(base, device=replace(base.device, free_length_range_m=(L0, L0)))
    fixed = replace(base, device=replace(base.device, free_length_m=L0))
    other = replace(base, device=replace(base.device, free_length_m=L0 + 0.01))
    assert structure_key(fixed) == structure_key(other) != structure_key(pinned)
    a = prepare(pinned).compiled.solve(initial=free, **_numbers(pinned))
    predictor = prepare(fixed)
    b = predictor.compiled.solve(initial=_motion(free), **_numbers(fixed))
    assert a.success and b.success
    assert a.design["free_length_m"] == pytest.approx(L0, abs=1e-9)
    assert "free_length_m" not in b.design  # a parameter, not a design variable
    assert b.objective == pytest.approx(a.objective, rel=1e-8)
    c = predictor.compiled.solve(initial=b, **_numbers(other))  # the same build, another L0
    assert c.success and abs(c.objective - b.objective) > 1e-4 * b.objective


def test_a_fixed_free_length_is_checked_like_any_device_value() -> None:
    import tomllib
    from importlib import resources

    from sitstand.scenarios.scenario import parse_scenario

    text = (resources.files("sitstand") / "scenarios" / "presets" / "aided-spring.toml").read_text()

    def device(**values):
        data = tomllib.loads(text)
        data["device"].update(values)
        return parse_scenario(data, source="s.toml")

    assert device(force="spring", free_length_m=1.5).device.free_length_m == 1.5
    only_spring = r"device.free_length_m: only for device.force = 'spring'$"
    with pytest.raises(InputError, match=only_spring):
        device(force="push", free_length_m=1.5)
    with pytest.raises(InputError, match=r"device.free_length_m: must be > 0, got 0.0$"):
        device(force="spring", free_length_m=0.0)
    with pytest.raises(InputError, match=r"device.free_length_m: must be within 0-5 m, got 7$"):
        device(force="spring", free_length_m=7.0)


def test_the_design_sweep_on_two_processes_is_the_sweep_on_one() -> None:
    """The sweep's points are independent solves: side by side in forked processes they
    give the same rows, bit for bit, a spring too stiff to use (infeasible) among them."""
    aided = prepare(load_scenario("aided-spring")).predict(starts=1)
    one = design_device(aided, 300.0, (0.15,), (1.0, 2.0), processes=1)
    two = design_device(aided, 300.0, (0.15,), (1.0, 2.0), processes=2)
    assert [p.status for p in one.sweep] == ["solved", "infeasible", "solved"]
    assert one.sweep[-1].co_designed
    np.testing.assert_equal([asdict(p) for p in two.sweep], [asdict(p) for p in one.sweep])
    # the point that cannot be solved has no numbers (its last iterate's mean nothing),
    # and says why; the solved ones have theirs
    stiff = one.sweep[1]
    assert "infeasib" in stiff.reason.lower()
    for name in ("knee_peak_Nm", "knee_relief_pct", "effort", "peak_device_force_N",
                 "required_friction", "objective", "free_length_m"):
        assert np.isnan(getattr(stiff, name))
        assert np.isfinite(getattr(one.sweep[0], name))
    assert one.sweep[0].reason == ""
    # the CSV holds a reason with commas in one column
    rows = list(csv.DictReader(io.StringIO(sweep_csv(one.sweep))))
    assert [r["status"] for r in rows] == ["solved", "infeasible", "solved"]
    assert rows[1]["reason"] == stiff.reason and rows[1]["effort"] == "nan"
    assert float(rows[0]["effort"]) == one.sweep[0].effort
