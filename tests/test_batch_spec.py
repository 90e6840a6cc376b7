"""Sweep files and case expansion: validation, dotted keys, sampling, content hashes."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from sitstand.batch.cases import case_id, expand, warm_cases
from sitstand.batch.run import representatives
from sitstand.batch.spec import KEYS, load_spec, parse_spec
from sitstand.errors import InputError
from sitstand.scenarios.scenario import load_scenario


def spec_of(text: str, tmp_path: Path | None = None):
    return parse_spec(tomllib.loads(text), source="t.toml", base_dir=tmp_path)


BASE = """
scenario = "unaided"
sampling = "latin-hypercube"
cases = 12
seed = 7
[[vary]]
key = "subject.mass_kg"
range = [50.0, 110.0]
[[vary]]
key = "subject.height_m"
range = [1.5, 1.9]
[[vary]]
key = "subject.sex"
values = ["male", "female"]
"""


def test_issue_example_expands_to_seeded_latin_hypercube():
    spec = spec_of(BASE)
    cases = expand(spec).cases
    assert len(cases) == 12
    mass = np.array([c.values["subject.mass_kg"] for c in cases])
    height = np.array([c.values["subject.height_m"] for c in cases])
    # Latin hypercube: each of the 12 equal strata of each range holds exactly one sample.
    for x, (lo, hi) in ((mass, (50.0, 110.0)), (height, (1.5, 1.9))):
        strata = np.floor((x - lo) / (hi - lo) * 12).astype(int)
        assert sorted(strata) == list(range(12))
    sexes = [c.values["subject.sex"] for c in cases]
    assert sexes.count("male") == sexes.count("female") == 6
    # the values reach the scenario
    for c in cases:
        assert c.scenario.subject.mass_kg == c.values["subject.mass_kg"]
        assert c.scenario.subject.sex == c.values["subject.sex"]
    # same seed, same cases; another seed, other cases
    again = expand(spec_of(BASE)).cases
    assert [c.case_id for c in again] == [c.case_id for c in cases]
    other = expand(spec_of(BASE.replace("seed = 7", "seed = 8"))).cases
    assert not {c.case_id for c in other} & {c.case_id for c in cases}


def test_grid_is_the_full_product_first_key_slowest():
    spec = spec_of(
        """
scenario = "unaided"
sampling = "grid"
[[vary]]
key = "subject.mass_kg"
range = [60.0, 80.0]
steps = 3
[[vary]]
key = "subject.sex"
values = ["male", "female"]
"""
    )
    cases = expand(spec).cases
    got = [(c.values["subject.mass_kg"], c.values["subject.sex"]) for c in cases]
    assert got == [(m, s) for m in (60.0, 70.0, 80.0) for s in ("male", "female")]
    assert [c.index for c in cases] == list(range(6))


def test_crossed_key_runs_every_sample_with_each_value():
    spec = spec_of(
        BASE
        + """
[[vary]]
key = "scenario"
values = ["unaided", "aided"]
cross = true
[[vary]]
key = "device.ground_x_m"
values = [0.25, 0.35]
cross = true
"""
    )
    expansion = expand(spec)
    cases = expansion.cases
    # 12 samples x (unaided once: the ground point does not apply, so its two crossings
    # coincide and are one case; aided twice)
    assert len(cases) == 36 and expansion.duplicates == 12
    unaided = [c for c in cases if c.scenario.model == "human"]
    aided = [c for c in cases if c.scenario.model == "human-device"]
    assert len(unaided) == 12 and len(aided) == 24
    assert all("device.ground_x_m" not in c.values for c in unaided)
    for c in aided:
        assert c.scenario.device.ground_x_m == c.values["device.ground_x_m"]
    subjects_u = {(c.scenario.subject.mass_kg, c.scenario.subject.sex) for c in unaided}
    subjects_a = {(c.scenario.subject.mass_kg, c.scenario.subject.sex) for c in aided}
    assert subjects_u == subjects_a  # paired: the same people with and without the device


def test_dotted_keys_map_onto_the_scenario(tmp_path):
    spec = spec_of(
        """
scenario = "aided-spring"
sampling = "grid"
[normal_torque_Nm_per_kg]
knee = 3.0
[set]
"subject.mass_kg" = 80.0
samples = 40
starts = 1
[[vary]]
key = "boundary.q_start_deg.hip"
values = [-100.0]
[[vary]]
key = "limits.torque_fraction.knee"
values = [0.5]
[[vary]]
key = "device.ground_x_m"
values = [0.3]
[[vary]]
key = "device.free_length_m"
values = [1.2]
[[vary]]
key = "device.stiffness_N_m"
values = [4000.0]
[[vary]]
key = "limits.q_max_deg.knee"
values = [140.0]
"""
    )
    (case,) = expand(spec).cases
    sc = case.scenario
    base = load_scenario("aided-spring")
    assert sc.subject.mass_kg == 80.0 and sc.samples == 40 and sc.starts == 1
    assert sc.boundary.q_start[2] == pytest.approx(math.radians(-100.0), abs=0, rel=1e-15)
    np.testing.assert_array_equal(sc.boundary.q_start[:2], base.boundary.q_start[:2])
    assert sc.limits.torque_max == {"knee": 0.5 * 3.0 * 80.0}
    # a varied ground point is fixed, not optimised
    assert sc.device.ground_x_m == 0.3 and sc.device.ground_x_range_m is None
    assert sc.device.free_length_m == 1.2  # a parameter: one build for every value
    assert sc.device.stiffness_N_m == 4000.0
    assert sc.limits.q_max[1] == pytest.approx(math.radians(140.0))
    np.testing.assert_array_equal(sc.limits.q_min, base.limits.q_min)


def test_case_id_is_a_content_hash():
    a = load_scenario("unaided")
    assert case_id(a) == case_id(load_scenario("unaided"))
    assert case_id(replace(a, name="other", source_text="# comment")) == case_id(a)
    heavier = replace(a, subject=replace(a.subject, mass_kg=np.nextafter(70.0, 100.0)))
    assert case_id(heavier) != case_id(a)
    assert case_id(replace(a, samples=99)) != case_id(a)
    assert case_id(replace(a, starts=2)) != case_id(a)
    assert len(case_id(a)) == 16 and int(case_id(a), 16) >= 0


@pytest.mark.parametrize(
    "text, words",
    [
        ('[[vary]]\nkey = "subject.weight"\nrange = [50.0, 60.0]', ["subject.weight", "unknown"]),
        ('[[vary]]\nkey = "subject.mass_kg"\nrange = [60.0, 60.0]', ["subject.mass_kg", "empty"]),
        ('[[vary]]\nkey = "subject.mass_kg"\nrange = [80.0, 60.0]', ["subject.mass_kg", "empty"]),
        ('[[vary]]\nkey = "subject.mass_kg"\nrange = [-10.0, 60.0]', ["subject.mass_kg", "20-250"]),
        ('[[vary]]\nkey = "subject.height_m"\nrange = [1.5, 3.5]', ["subject.height_m", "2.3"]),
        ('[[vary]]\nkey = "subject.sex"\nvalues = ["male", "other"]', ["subject.sex", "female"]),
        ('[[vary]]\nkey = "subject.sex"\nvalues = []', ["subject.sex", "non-empty"]),
        ('[[vary]]\nkey = "subject.sex"\nvalues = ["male", "male"]', ["subject.sex", "repeats"]),
        ('[[vary]]\nkey = "subject.sex"\nrange = [1.0, 2.0]', ["subject.sex", "only for numbers"]),
        ('[[vary]]\nkey = "duration_s"\nrange = [0.0, 2.0]', ["duration_s", "> 0"]),
        ('[[vary]]\nkey = "samples"\nrange = [2, 50]', ["samples", ">= 4"]),
        ('[[vary]]\nkey = "limits.torque_max_Nm.knee"\nvalues = [-5.0]', ["torque_max_Nm.knee"]),
        ('[[vary]]\nkey = "limits.torque_fraction.knee"\nvalues = [0.5]', ["normal_torque"]),
        ('[[vary]]\nkey = "device.ground_x_m"\nvalues = [0.3]', ["device.ground_x_m", "device"]),
        ('[[vary]]\nkey = "boundary.q_start_deg.knee"\nvalues = [170.0]', ["q_start_deg"]),
        ('[[vary]]\nkey = "subject.mass_kg"\nrange = [50.0, 60.0]\nsteps = 3', ["steps"]),
        ('[[vary]]\nkey = "subject.mass_kg"\nvalues = [1e400]', ["subject.mass_kg", "finite"]),
        ("", ["vary"]),
    ],
)
def test_bad_sweeps_are_refused_naming_the_key(text, words):
    head = 'scenario = "unaided"\nsampling = "latin-hypercube"\ncases = 4\n'
    with pytest.raises(InputError) as info:
        expand(spec_of(head + text))
    message = str(info.value)
    assert "\n" not in message
    for w in words:
        assert w in message, message


def test_bad_top_level_is_refused():
    for text, word in [
        ('scenario = "nope"\n[[vary]]\nkey = "seed"\nvalues = [1]', "nope"),
        ('scenario = "unaided"\nsampling = "sobol"\n[[vary]]\nkey = "seed"\nvalues = [1]',
         "sampling"),
        ('scenario = "unaided"\nsampling = "latin-hypercube"\n[[vary]]\nkey = "seed"\nvalues = [1]',
         "cases"),
        ('scenario = "unaided"\ncolour = 1\n[[vary]]\nkey = "seed"\nvalues = [1]', "colour"),
        ('scenario = "unaided"\ncases = 3\n[[vary]]\nkey = "seed"\nvalues = [1, 2]', "cases"),
        ('scenario = "unaided"\n[set]\nstarts = 0\n[[vary]]\nkey = "seed"\nvalues = [1]', "starts"),
        ('scenario = "unaided"\nwarm_start = "yes"\n[[vary]]\nkey = "seed"\nvalues = [1]',
         "warm_start: must be true or false"),
    ]:
        with pytest.raises(InputError, match=word):
            spec_of(text)


def test_scenario_file_relative_to_the_sweep_file(tmp_path):
    preset = resources.files("sitstand") / "scenarios" / "presets" / "unaided.toml"
    (tmp_path / "mine.toml").write_text(preset.read_text().replace("samples = 200", "samples = 30"))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('scenario = "mine.toml"\n[[vary]]\nkey = "seed"\nvalues = [1, 2]\n')
    cases = expand(load_spec(sweep)).cases
    assert [c.scenario.samples for c in cases] == [30, 30]
    assert [c.scenario.seed for c in cases] == [1, 2]
    with pytest.raises(InputError, match="no such file"):
        load_spec(tmp_path / "missing.toml")


def test_shipped_examples_are_valid():
    folder = resources.files("sitstand") / "batch" / "examples"
    names = sorted(p.name for p in folder.iterdir() if p.name.endswith(".toml"))
    assert names, "no example sweep files shipped"
    for name in names:
        spec = load_spec(Path(str(folder / name)))
        assert expand(spec).cases


def _probe_value(key: str, info, base) -> object:
    """A valid value for ``key`` that differs from the base scenario's."""
    if info.kind == "int":
        return 3 if key == "seed" else 5
    if key == "subject.sex":
        return "female"
    if key == "device.force":
        return "free"
    if info.element is not None:
        section, name = info.path
        attr = name.replace("_deg", "").replace("_rad_s", "")
        holder = base.boundary if section == "boundary" else base.limits
        v = float(getattr(holder, attr)[info.element])
        if name.endswith("_deg"):
            v = math.degrees(v)
        delta = -1.0 if "q_min" in name or "q_end" in name else 1.0
        return v + (0.1 if name.endswith("_rad_s") else delta)
    # within the subject bounds, and a ground point the device reaches
    plausible = {"subject.mass_kg": 65.0, "subject.height_m": 1.7, "device.ground_x_m": 0.4}
    if key.endswith((".length_m", ".com_from_proximal_m")) and key.startswith("subject."):
        return 0.4 if key.endswith(".length_m") else 0.1  # on the segment, near de Leva's
    return plausible.get(key, 0.9)


def test_every_registered_key_changes_the_scenario():
    for key, info in KEYS.items():
        if info.kind == "scenario":
            continue
        scenario = "aided-spring" if info.device else "unaided"
        if key == "device.force":  # a push device from the aided preset's three actuators
            scenario = "aided"
        base = load_scenario(scenario)
        value = _probe_value(key, info, base)
        literal = f'"{value}"' if isinstance(value, str) else repr(value)
        text = (
            f'scenario = "{scenario}"\n[normal_torque_Nm]\nknee = 100.0\nhip = 100.0\n'
            f'ankle = 100.0\n[[vary]]\nkey = "{key}"\nvalues = [{literal}]\n'
        )
        (case,) = expand(spec_of(text)).cases
        assert case_id(case.scenario) != case_id(base), key


def test_warm_case_ids_name_the_representative_too():
    cold = spec_of(BASE)
    warm = spec_of("warm_start = true\n" + BASE)
    assert not cold.warm_start and warm.warm_start
    cases = expand(warm).cases
    # the same scenarios: the ids change in a run (run_sweep), not in the expansion
    assert [c.case_id for c in cases] == [c.case_id for c in expand(cold).cases]
    reps = representatives(cases)
    ids = [c.case_id for c in warm_cases(cases, reps)]
    assert len(set(ids)) == len(ids)
    assert not set(ids) & {c.case_id for c in cases}  # a cold journal is not resumed
    assert ids == [c.case_id for c in warm_cases(cases, reps)]  # a content hash
    # another representative, another id for the same scenario
    other = warm_cases(cases, [cases[1].scenario] * len(cases))
    assert [c.case_id for c in other][2:] != ids[2:]
    assert [case_id(c.scenario) for c in other] == [c.case_id for c in cases]


def test_a_warm_sweeps_representative_is_its_central_case():
    grid = spec_of("""
scenario = "unaided"
[[vary]]
key = "subject.mass_kg"
range = [50.0, 110.0]
steps = 5
[[vary]]
key = "subject.sex"
values = ["male", "female"]
""")
    cases = expand(grid).cases  # mass slowest: 50 50 65 65 80 80 ...
    assert {r.subject.mass_kg for r in representatives(cases)} == {50.0}
    central = representatives(cases, central=True)
    # one central case of each sex (a value that is not a number is no distance)
    assert {case_id(r) for r in central} == {cases[4].case_id, cases[5].case_id}  # 80 kg
    for c, r in zip(cases, central):
        assert r.subject.mass_kg == 80.0 and r.subject.sex == c.scenario.subject.sex
