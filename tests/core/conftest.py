"""Fixtures shared by the core tests: the bundled sample and a small simulated block.

The core tests need no Qt and no QGIS. Session-scoped results are computed once; tests
must not change them (copy first).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from aerotri_core import run
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_DIR = ROOT / "resources" / "sample"
SAMPLE = SAMPLE_DIR / "project.toml"
SXB = ROOT / "tests" / "data" / "sxb" / "project.toml"

# a 2-strip block with 3 µm image noise, check points and edge control: big enough for the
# bundle's statistics, small enough to solve in well under a second
SMALL_BLOCK = SimOptions(n_photos=6, n_strips=2, sidelap=0.25, noise_um=3.0, n_check=4, control="edges", seed=17)


@pytest.fixture(scope="session")
def sample_project() -> Path:
    """The bundled sample's project file (a 6-photo film strip, resources/sample)."""
    return SAMPLE


@pytest.fixture(scope="session")
def sample_solution():
    """The sample solved with its own method (the strip method)."""
    return run(SAMPLE)


@pytest.fixture(scope="session")
def small_block(tmp_path_factory):
    """A simulated 2 × 6 block with its truth: the simulator's result (``project_path``,
    ``truth_points_path``, ``truth_photos_path``)."""
    return simulate(SMALL_BLOCK, tmp_path_factory.mktemp("small_block"))
