"""The image model both ways: measured_from_ideal is the exact inverse of the refinement."""

from pathlib import Path

import numpy as np
import pytest

from aerotri_core.imaging.forward import image_model
from aerotri_core.imaging.refine import refine
from aerotri_core.project import read_project

ROOT = Path(__file__).resolve().parents[2]
PROJECTS = [ROOT / "resources/sample/project.toml", ROOT / "tests/data/sxb/project.toml"]


@pytest.mark.parametrize("path", PROJECTS, ids=lambda p: p.parent.name)
def test_the_forward_chain_reproduces_every_measurement_from_its_refined_coordinates(path):
    project = read_project(path)
    refined = refine(project)
    ios = {io.photo: io for io in refined.interior}
    ip = project.image_points
    worst = 0.0
    for photo in project.photos:
        rows = ip.rows_of(photo)
        model = image_model(project, photo, ios.get(photo))
        predicted = model.measured_from_ideal(refined.xy_mm[rows])
        worst = max(worst, float(np.abs(predicted - ip.xy[rows]).max()))
        back = model.ideal_from_measured(ip.xy[rows])
        np.testing.assert_allclose(back, refined.xy_mm[rows], atol=1e-9)
    assert worst < 1e-6  # measured units (mm, µm or px): far below any measurement precision
