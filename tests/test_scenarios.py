"""Scenario files and presets: parsing, units, and one-line errors naming the key."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from sitstand.errors import InputError
from sitstand.scenarios.model import structure_key
from sitstand.scenarios.scenario import (
    Device,
    file_keys,
    load_scenario,
    load_subject_file,
    parse_scenario,
    preset_names,
)


def preset_text(name: str) -> str:
    return (resources.files("sitstand") / "scenarios" / "presets" / f"{name}.toml").read_text()


def test_presets_exist_and_parse() -> None:
    assert {"unaided", "aided", "aided-spring"} <= set(preset_names())
    unaided = load_scenario("unaided")
    assert np.degrees(unaided.boundary.q_start) == pytest.approx([63.0, 110.0, -113.0])
    assert unaided.boundary.qd_start[2] == -0.85  # rad/s, the reading the text supports
    aided = load_scenario("aided")
    assert aided.model == "human-device" and aided.actuated == ("knee", "hip", "device")
    assert aided.effort_joints == ("knee", "hip") and aided.device.force == "push"
    spring = load_scenario("aided-spring")
    assert spring.duration_s == unaided.duration_s
    assert np.array_equal(spring.boundary.q_start, unaided.boundary.q_start)
    assert "ankle" in spring.actuated and spring.device.force == "spring"
    assert spring.constraint_stride == 1  # every sample unless a file says otherwise
    text = preset_text("aided").replace("seed = 0", "seed = 0\nconstraint_stride = 4", 1)
    strided = parse_scenario(tomllib.loads(text), "a.toml")
    assert strided.constraint_stride == 4
    assert structure_key(strided) != structure_key(load_scenario("aided"))  # a rebuild


@pytest.mark.parametrize(
    "old, new, message",
    [
        ("mass_kg = 70.0", "mass_kg = -1.0", "subject.mass_kg: must be within 20-250 kg"),
        ("height_m = 1.75", "height_m = 3.1", "subject.height_m: must be within 1-2.3 m"),
        (
            "q_end_deg = [90.0, 0.0, 0.0]",
            "q_end_deg = [90.0, 0.0, 80.0]",
            "boundary.q_end_deg: hip is outside",
        ),
        ("segments = 16", "segments = 0", "segments: must be an integer >= 1"),
        ("seed = 0", "seed = 0\nconstraint_stride = 0", "constraint_stride: must be an integer"),
        ("seed = 0", "seed = 0\ncolour = 1", "unknown key 'colour'"),
        (
            'effort_joints = ["ankle", "knee", "hip"]',
            'effort_joints = ["elbow"]',
            "unknown joint 'elbow'",
        ),
        ("dynamic_effort = 1.0", "dynamic_effort = -1.0", "criterion.dynamic_effort: must be >= 0"),
    ],
)
def test_bad_scenarios_name_the_key(old: str, new: str, message: str) -> None:
    text = preset_text("unaided")
    assert old in text
    with pytest.raises(InputError, match=message) as info:
        parse_scenario(tomllib.loads(text.replace(old, new, 1)), "bad.toml")
    assert str(info.value).startswith("bad.toml") and "\n" not in str(info.value)


def test_device_errors() -> None:
    text = preset_text("aided")
    with pytest.raises(InputError, match="device.force: must be one of"):
        parse_scenario(tomllib.loads(text.replace('force = "push"', 'force = "magic"')), "x")
    with pytest.raises(InputError, match="device: only for model"):
        parse_scenario(tomllib.loads(preset_text("unaided") + '\n[device]\nforce = "push"\n'), "x")


def test_every_device_key_of_the_file_is_a_device_field() -> None:
    """The file's [device] keys (FILE_KEYS, which sweeps derive their keys from) are the
    Device fields one for one: a key the parser accepted but never read would be lost."""
    assert file_keys("device") == set(Device.__dataclass_fields__)
    text = preset_text("aided")
    with pytest.raises(InputError, match=r"device: unknown key 'stiffness' \(allowed: force,"):
        parse_scenario(tomllib.loads(text.replace("[device]", "[device]\nstiffness = 1.0")), "x")


def test_unknown_preset() -> None:
    with pytest.raises(InputError, match="neither a file nor a preset"):
        load_scenario("sideways")


def test_subject_file(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        '[subject]\nmass_kg = 82.0\nheight_m = 1.80\nsex = "female"\n'
        "[subject.segments.shank]\nlength_m = 0.43\nmass_kg = 3.7\n"
        "com_from_proximal_m = 0.19\ninertia_about_com_kgm2 = 0.043\n"
    )
    subject = load_subject_file(path)
    assert subject.mass_kg == 82.0 and subject.sex == "female"
    assert subject.overrides["shank"]["inertia_about_com_kgm2"] == 0.043
    path.write_text("[subject]\nmass_kg = 82.0\n[subject.segments.arm]\nlength_m = 0.3\n")
    with pytest.raises(InputError, match="subject.segments.arm: unknown segment"):
        load_subject_file(path)


def test_a_folder_named_like_a_preset_does_not_hide_it(tmp_path, monkeypatch):
    """`sitstand predict --out unaided` writes a folder ./unaided; a later aided run in the
    same place loads the preset (and its unaided twin) all the same."""
    from sitstand.errors import InputError
    from sitstand.scenarios.predict import unaided_twin
    from sitstand.scenarios.scenario import load_scenario

    monkeypatch.chdir(tmp_path)
    (tmp_path / "unaided").mkdir()
    (tmp_path / "aided-spring").mkdir()
    assert load_scenario("unaided").name == "unaided"
    assert unaided_twin(load_scenario("aided-spring")).model == "human"
    (tmp_path / "mine").mkdir()
    with pytest.raises(InputError, match="mine: is a folder, not a scenario file$"):
        load_scenario("mine")
    preset = (resources.files("sitstand") / "scenarios" / "presets" / "unaided.toml").read_text()
    (tmp_path / "aided").write_text(preset.replace('name = "unaided"', 'name = "mine"'))
    assert 'name = "unaided"' in preset
    assert load_scenario("aided").name == "mine"  # a file of that name wins
