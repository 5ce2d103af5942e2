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


def _variants():
    """(project, camera changes): film affine and projective with the table, k and decentering;
    digital with k and decentering (refraction and curvature where the project has them)."""
    sample, sxb = PROJECTS
    return [
        (sample, {}),
        (sample, {"interior_orientation": "projective"}),
        (sample, {"radial_k": np.array([1e-4, -2e-9, 3e-14]), "radial_radius_mm": None, "radial_dr_um": None}),
        (sxb, {"radial_k": np.array([0.0, 1e-7, -1e-12, 1e-17]), "decentering_p": np.array([1e-6, -2e-6])}),
    ]


@pytest.mark.parametrize("path,changes", _variants(), ids=["film-table", "film-projective", "film-k", "digital-k"])
def test_the_derivative_of_the_chain_is_its_numerical_derivative(path, changes):
    import dataclasses

    from aerotri_core.imaging.forward import BlockImageModel

    project = read_project(path)
    for name, cam in project.cameras.items():
        project.cameras[name] = dataclasses.replace(cam, **changes)
    refined = refine(project)
    ios = {io.photo: io for io in refined.interior}
    ip = project.image_points
    models = [image_model(project, p, ios.get(p)) for p in project.photos]
    xy_all, photo_all, jac_all = [], [], []
    for i, model in enumerate(models):
        xy = refined.xy_mm[ip.rows_of(model.photo)]
        measured, jac = model.jacobian(xy)
        np.testing.assert_allclose(measured, model.measured_from_ideal(xy), rtol=1e-14, atol=1e-12)
        h = 1e-5  # mm; central differences, error ~ h² · third derivative
        for c in range(2):
            e = np.zeros(2)
            e[c] = h
            numeric = (model.measured_from_ideal(xy + e) - model.measured_from_ideal(xy - e)) / (2 * h)
            np.testing.assert_allclose(jac[:, :, c], numeric, rtol=0, atol=1e-7 * np.abs(jac).max())
        xy_all.append(xy)
        photo_all.append(np.full(len(xy), i))
        jac_all.append(jac)
    # the block model (all photos' observations at once) is the same chain
    measured, jac = BlockImageModel(models).predict(np.vstack(xy_all), np.concatenate(photo_all))
    rows = np.concatenate([ip.rows_of(m.photo) for m in models])
    assert np.abs(measured - ip.xy[rows]).max() < 1e-6
    np.testing.assert_allclose(jac, np.concatenate(jac_all), rtol=1e-12, atol=1e-12 * np.abs(jac).max())
    # residuals at image scale: the interior orientation's inverse derivative
    block = BlockImageModel(models)
    d = np.full((len(rows), 2), 1e-3)
    mm = block.image_mm_from_measured_delta(d, ip.xy[rows], np.concatenate(photo_all))
    back = block.predict(np.vstack(xy_all), np.concatenate(photo_all))[0]
    assert mm.shape == d.shape and np.isfinite(mm).all() and np.abs(back - measured).max() == 0
    # and back: the derivative of the interior orientation alone maps those mm to the differences
    for i, model in enumerate(models):
        k = np.concatenate(photo_all) == i
        fid = model.fiducial_mm_from_measured(ip.xy[rows][k])
        step = model.measured_from_fiducial_mm(fid + mm[k]) - ip.xy[rows][k]
        np.testing.assert_allclose(step, d[k], rtol=1e-6)
