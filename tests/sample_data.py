"""The recordings the tests read, shipped in the repository (``examples/data/``, with
their provenance in ``examples/data/PROVENANCE.md``), so that a fresh clone runs every
check."""

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
STS1 = DATA / "STS1.mot"
"""OpenCap LabValidation subject2's sit-to-stand trial STS1 (five rises, 100 Hz)."""
STS1_SHA256 = "d3c7d2fff927c6bda0db4f96e37503ba2e05031b9dd3af291a848aeea5d5fe62"
