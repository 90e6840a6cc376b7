"""Shipped closed-loop models equal their builders; bad [[loops]] / [actuation] tables."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from sitstand.body.human import Subject, three_link_body
from sitstand.errors import InputError
from sitstand.io.modelfile import load_model
from sitstand.mechanism.chain import parameter_vector
from sitstand.mechanism.human_device import fourbar_loop, human_device_loop
from sitstand.mechanism.loop import closed_chain_from_tables, closed_parameter_vector


@pytest.mark.parametrize("name, built", [
    ("human-device", human_device_loop(three_link_body(Subject()))),
    ("fourbar", fourbar_loop()),
])
def test_shipped_model_equals_builder(name, built) -> None:
    parsed = load_model(name)
    closed = closed_chain_from_tables(parsed.chain, parsed.extra, parsed.source)
    assert np.allclose(closed_parameter_vector(closed), closed_parameter_vector(built), atol=1e-15)
    assert parsed.chain.joint_names == built.chain.joint_names
    for field in ("active", "redundant", "closed_form", "branch", "independent"):
        assert getattr(closed, field) == getattr(built, field)
    assert dict(closed.limits) == dict(built.limits)
    assert dict(closed.space_fixed_offsets) == dict(built.space_fixed_offsets)


def test_sixbar_table_4_1() -> None:
    body = three_link_body(Subject())
    chain = human_device_loop(body).chain
    assert [j.name for j in chain.joints] == ["ankle", "knee", "hip", "shoulder", "device"]
    assert chain.joints[3].a == body.hat.length_m  # l34: the shoulder along the trunk
    assert chain.joints[4].alpha == pytest.approx(-np.pi / 2) and not chain.joints[4].is_revolute
    assert parameter_vector(chain).size == 14 * 5 + 7


def _tables():
    parsed = load_model("human-device")
    return parsed.chain, copy.deepcopy(parsed.extra)


@pytest.mark.parametrize("edit, message", [
    (lambda e: e["actuation"].update(active=["knee", "hip"]), "under-actuated"),
    (lambda e: e["actuation"].update(active=["ankle", "knee", "hip", "device"]), "over-actuated"),
    (lambda e: e["actuation"].update(active=["knee", "hip", "elbow"]), "no joint named 'elbow'"),
    (lambda e: e["loops"][0].update(link="arm"), "loops\\[0\\].link: no joint named 'arm'"),
    (lambda e: e["loops"][0].update(colour="red"), "unknown key 'colour'"),
    (lambda e: e["loops"][0].pop("ground"), "loops\\[0\\].ground: missing"),
    (lambda e: e["loops"][0].update(closed_form="five-bar"), None),
    (lambda e: e.pop("actuation"), "missing \\[actuation\\]"),
])
def test_bad_tables(edit, message) -> None:
    chain, extra = _tables()
    edit(extra)
    if message is None:  # an unknown closed form is refused when the loop is solved
        from sitstand.mechanism.loop_solve import LoopSolver

        closed = closed_chain_from_tables(chain, extra, "m.toml")
        with pytest.raises(InputError, match="five-bar"):
            LoopSolver(closed)
        return
    with pytest.raises(InputError, match=message):
        closed_chain_from_tables(chain, extra, "m.toml")


def test_redundant_flag_allows_over_actuation() -> None:
    chain, extra = _tables()
    extra["actuation"].update(active=["ankle", "knee", "hip", "device"], redundant=True)
    closed = closed_chain_from_tables(chain, extra, "m.toml")
    assert closed.redundant and closed.passive == ("shoulder",)
