"""de Leva tables and the lumped three-link human."""

from __future__ import annotations

import numpy as np
import pytest

from sitstand.body.deleva import MAIN_SEGMENTS, TABLE, row
from sitstand.body.human import LumpingOptions, Subject, human_chain, three_link_body
from sitstand.errors import InputError


@pytest.mark.parametrize("sex", ["male", "female"])
def test_mass_fractions_sum_to_one(sex: str) -> None:
    doubled = {"upper_arm", "forearm", "hand", "thigh", "shank", "foot"}
    total = sum(row(sex, s).mass_fraction * (2 if s in doubled else 1) for s in MAIN_SEGMENTS)
    assert total == pytest.approx(1.0, abs=2e-4)


def test_reference_values_of_the_reference_page() -> None:
    """The derived absolute values quoted by the transcriptions of de Leva (1996)."""
    thigh, shank, trunk = row("male", "thigh"), row("male", "shank_ajc"), row("male", "trunk")
    assert thigh.mass_fraction * 73 == pytest.approx(10.337, abs=1e-3)
    assert thigh.com_fraction * thigh.length_m == pytest.approx(0.1729, abs=1e-4)
    m = thigh.mass_fraction * 73
    assert m * (thigh.r_transverse * thigh.length_m) ** 2 == pytest.approx(0.1994, abs=1e-4)
    ms = shank.mass_fraction * 73
    assert ms == pytest.approx(3.161, abs=1e-3)
    assert ms * (shank.r_sagittal * shank.length_m) ** 2 == pytest.approx(0.0386, abs=1e-4)
    assert ms * (shank.r_transverse * shank.length_m) ** 2 == pytest.approx(0.0371, abs=1e-4)
    mt = trunk.mass_fraction * 73
    assert mt * (trunk.r_sagittal * trunk.length_m) ** 2 == pytest.approx(1.242, abs=1e-3)
    assert mt * (trunk.r_transverse * trunk.length_m) ** 2 == pytest.approx(1.081, abs=1e-3)


def test_transcription_traps() -> None:
    assert TABLE["female"]["head"].mass_fraction == pytest.approx(0.0668)
    assert TABLE["female"]["foot"].r_longitudinal == pytest.approx(0.139)
    assert TABLE["male"]["trunk"].mass_fraction == pytest.approx(0.4346)


@pytest.mark.parametrize("sex", ["male", "female"])
def test_three_links_and_feet_carry_the_whole_body(sex: str) -> None:
    body = three_link_body(Subject(80.0, 1.8, sex))  # type: ignore[arg-type]
    assert body.mass_kg + body.feet_mass_kg == pytest.approx(80.0, rel=2e-4)
    hat_fraction = {"male": 0.6028, "female": 0.5823}[sex]
    assert body.hat.mass_kg / 80.0 == pytest.approx(hat_fraction, abs=2e-4)


def test_scaling_with_height_and_mass() -> None:
    a = three_link_body(Subject(70.0, 1.0))
    b = three_link_body(Subject(140.0, 2.0))  # double mass and height
    assert b.thigh.length_m == pytest.approx(2 * a.thigh.length_m)
    assert b.thigh.mass_kg == pytest.approx(2 * a.thigh.mass_kg)
    assert b.hat.inertia_about_com_kgm2 == pytest.approx(8 * a.hat.inertia_about_com_kgm2)


def test_hat_com_between_hip_and_head() -> None:
    body = three_link_body(Subject())
    assert 0.3 * body.hat.length_m < body.hat.com_from_proximal_m < body.hat.length_m


def test_radius_column_is_switchable() -> None:
    trans = three_link_body(Subject(), LumpingOptions(radius_column="transverse"))
    sag = three_link_body(Subject(), LumpingOptions(radius_column="sagittal"))
    ratio = sag.hat.inertia_about_com_kgm2 / trans.hat.inertia_about_com_kgm2
    assert ratio > 1.0  # the trunk's sagittal radius (38.4 %) exceeds its transverse one (35.8 %)


def test_overrides_one_by_one() -> None:
    subject = Subject(overrides={"shank": {"length_m": 0.43, "mass_kg": 3.7}})
    body = three_link_body(subject)
    assert body.shank.length_m == 0.43 and body.shank.mass_kg == 3.7
    assert body.thigh == three_link_body(Subject()).thigh
    chain = human_chain(body)
    assert chain.joints[1].a == 0.43


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"height_m": 3.0}, "height_m"),
        ({"sex": "x"}, "sex"),
        ({"overrides": {"foot": {}}}, "segments.foot"),
        ({"overrides": {"shank": {"colour": 1.0}}}, "colour"),
    ],
)
def test_non_physical_subject_is_refused(kwargs: dict, field: str) -> None:
    with pytest.raises(InputError, match=field):
        Subject(**kwargs)


def test_standing_pose_puts_the_shoulder_at_the_top() -> None:
    from sitstand.mechanism.kinematics import end_point

    body = three_link_body(Subject())
    chain = human_chain(body)
    top = np.array(end_point(chain, np.array([np.pi / 2, 0.0, 0.0]))).ravel()
    assert top[0] == pytest.approx(0.0, abs=1e-12)
    assert top[1] == pytest.approx(body.shank.length_m + body.thigh.length_m + body.hat.length_m)
