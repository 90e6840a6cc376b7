"""Fixtures shared by the test files."""

from __future__ import annotations

import pytest

from sitstand.io.opensim_check import opensim_available


@pytest.fixture(scope="session")
def opensim() -> str:
    """The Python that imports OpenSim (in a subprocess: never with CasADi), or a skip
    that says how to install it."""
    ok, detail = opensim_available()
    if not ok:
        pytest.skip(f"OpenSim cannot be imported ({detail}); install it: pip install opensim")
    return detail
