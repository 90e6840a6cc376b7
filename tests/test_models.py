"""Model files: round trip, the shipped human, and one-line errors for bad files."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from sitstand.body.human import Subject, human_chain, three_link_body
from sitstand.errors import InputError
from sitstand.io.modelfile import dump_model, load_model, parse_model
from sitstand.mechanism.chain import parameter_vector

EXAMPLE = """
name = "human-3r"
gravity = [0.0, -9.81, 0.0]
[[joints]]
name = "ankle"
type = "revolute"
alpha = 0.0
a = 0.0
d = 0.0
theta = 0.0
[joints.link]
mass = 3.16
com = [0.19, 0.0, 0.0]
inertia = [[0.001, 0, 0], [0, 0.038, 0], [0, 0, 0.038]]
[[joints]]
name = "slide"
type = "prismatic"
alpha = -1.5707963267948966
a = 0.4
[joints.link]
mass = 1.0
com = [0.0, 0.0, 0.1]
inertia = [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.001]]
[end]
a = 0.5
"""


def test_the_issue_example_parses_and_round_trips() -> None:
    parsed = parse_model(tomllib.loads(EXAMPLE), "example")
    chain = parsed.chain
    assert chain.joint_names == ("ankle", "slide")
    assert chain.joints[1].type.value == "prismatic"
    again = parse_model(tomllib.loads(dump_model(chain)), "again").chain
    assert np.array_equal(parameter_vector(chain), parameter_vector(again))


def test_shipped_human_is_the_default_subject() -> None:
    shipped = load_model("human-3r").chain
    built = human_chain(three_link_body(Subject()))
    assert np.allclose(parameter_vector(shipped), parameter_vector(built), rtol=1e-15, atol=0)


def _bad(text_change: tuple[str, str]) -> str:
    old, new = text_change
    assert old in EXAMPLE
    return EXAMPLE.replace(old, new, 1)


@pytest.mark.parametrize(
    "change, message",
    [
        (("mass = 3.16", "mass = -3.16"), r"joints\[0\] \(ankle\): link.mass: must be >= 0"),
        (('type = "revolute"', 'type = "helical"'), "type: 'helical' is not a joint type"),
        (("theta = 0.0", "theta = 0.0\ncolour = 1"), "unknown key 'colour'"),
        (("inertia = [[0.001, 0, 0]", "inertia = [[0.001, 0.5, 0]"), "not symmetric"),
        (
            ("[0, 0.038, 0], [0, 0, 0.038]", "[0, -0.038, 0], [0, 0, 0.038]"),
            "positive semi-definite",
        ),
        (("com = [0.19, 0.0, 0.0]", "com = [0.19, 0.0]"), "link.com: must be a list of 3"),
        (("mass = 3.16", "mass = nan"), "must be a finite number"),
        (("mass = 3.16\n", ""), "link.mass: missing"),
        (('name = "human-3r"\n', ""), "name: missing"),
    ],
)
def test_bad_model_files_name_the_entry(
    change: tuple[str, str], message: str, tmp_path: Path
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_bad(change))
    with pytest.raises(InputError, match=message) as info:
        load_model(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_unknown_model_name() -> None:
    with pytest.raises(InputError, match="not a shipped model"):
        load_model("no-such-model")


def test_every_model_file_uses_the_programs_gravity():
    """One value of g: the model files' gravity is the chain's default (GRAVITY), which
    body weights and the strength model use too."""
    from importlib import resources

    from sitstand.io.modelfile import load_model
    from sitstand.mechanism.chain import GRAVITY

    for path in (resources.files("sitstand") / "models").iterdir():
        if path.name.endswith(".toml"):
            chain = load_model(str(path)).chain
            assert list(chain.gravity) == [0.0, -GRAVITY, 0.0], path.name
