"""Image refinement: each correction against its forward model and a hand-computed value."""

import numpy as np
import pytest

from aerotri_core.errors import InputError
from aerotri_core.imaging import refine
from aerotri_core.project import Camera, CameraKind

RNG = np.random.default_rng(7)


def camera(**kw):
    base = dict(name="c", focal_length_mm=152.0, principal_point_mm=np.zeros(2), kind=CameraKind.PHOTO_MM)
    base.update(kw)
    return Camera(**base)


def test_refraction_k_is_the_ardc_formula_by_hand():
    # H = 1.72 km, h = 0.22 km: 2410·1.72/(1.72² − 6·1.72 + 250) − 2410·0.22²/((0.22² − 6·0.22 + 250)·1.72)
    k_by_hand = (4145.2 / 242.6384 - 116.644 / (248.7284 * 1.72)) * 1e-6
    assert refine.refraction_k(1720.0, 220.0) == pytest.approx(k_by_hand, rel=1e-6)
    assert 16e-6 < k_by_hand < 17.5e-6  # about 2.4 µm at r = 100 mm for f = 152 mm


def test_refraction_needs_flying_height_above_ground():
    with pytest.raises(InputError, match="flying height 200.0 m must be above the ground height 300.0 m"):
        refine.refraction_k(200.0, 300.0)


@pytest.mark.parametrize("model", ["table", "k"])
def test_lens_distortion_inversion_is_exact(model):
    if model == "table":
        cam = camera(radial_radius_mm=np.array([20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0]),
                     radial_dr_um=np.array([1.0, 2.5, 3.0, 1.5, -1.0, -3.0, -2.0]),
                     decentering_p=np.array([3e-7, -2e-7]))
    else:
        cam = camera(radial_k=np.array([1e-5, -4e-9, 1.5e-13]), decentering_p=np.array([-1e-6, 5e-7]))
    ideal = RNG.uniform(-110, 110, (200, 2))
    r = np.hypot(*ideal.T)
    dr = refine.radial_distortion_mm(cam, r)
    observed = ideal * (1 + dr / r)[:, None] + refine.decentering_mm(cam, ideal)
    assert np.abs(observed - ideal).max() > 1e-3  # the effect is not negligible
    assert np.abs(refine._invert_lens(cam, observed) - ideal).max() < 1e-9


def test_distortion_table_passes_through_its_values_and_zero():
    cam = camera(radial_radius_mm=np.array([10.0, 20.0, 30.0]), radial_dr_um=np.array([0.0, 0.03, 0.10]))
    assert np.allclose(refine.radial_distortion_mm(cam, np.array([0.0, 10.0, 20.0, 30.0])) * 1000,
                       [0.0, 0.0, 0.03, 0.10], atol=1e-12)


def test_radial_inversion_is_exact_for_refraction():
    k, f = refine.refraction_k(1720.0, 220.0), 152.0
    ideal = RNG.uniform(-110, 110, (100, 2))
    r = np.hypot(*ideal.T)
    observed = ideal * (1 + k * (1 + r**2 / f**2))[:, None]  # outward: dr = K (r + r³/f²)
    back = refine._invert_radial(observed, lambda rr: k * (rr + rr**3 / f**2))
    assert np.abs(back - ideal).max() < 1e-10


@pytest.mark.parametrize("model", ["affine", "similarity", "projective"])
def test_interior_orientation_recovers_the_fiducial_system(model):
    calibrated = np.array([[-113.0, -113], [113, -113], [113, 113], [-113, 113],
                           [0, -113], [113, 0], [0, 113], [-113, 0]])
    ang = np.radians(0.6)
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    if model == "similarity":
        lin = 1.0002 * rot
    else:
        lin = rot @ np.array([[1.0003, 0.0002], [0.0, 0.9998]])
    comparator = calibrated @ lin.T + [120.0, 95.0]
    if model == "projective":
        w = 1 + 1e-6 * calibrated[:, 0] - 5e-7 * calibrated[:, 1]
        comparator = comparator / w[:, None]
    io = refine.fit_interior(comparator, calibrated, model, "1001", [str(i) for i in range(8)])
    assert io.rms_um < 1e-6
    pts = RNG.uniform(-110, 110, (20, 2))
    comp_pts = pts @ lin.T + [120.0, 95.0]
    if model == "projective":
        comp_pts = comp_pts / (1 + 1e-6 * pts[:, 0] - 5e-7 * pts[:, 1])[:, None]
    assert np.abs(io.apply(comp_pts) - pts).max() < 1e-7


def test_interior_orientation_residuals_show_a_bad_mark():
    calibrated = np.array([[-113.0, -113], [113, -113], [113, 113], [-113, 113], [0, -113], [113, 0]])
    comparator = calibrated.copy()
    comparator[2] += [0.02, 0.0]  # one mark 20 µm off
    io = refine.fit_interior(comparator, calibrated, "affine", "7", [str(i) for i in range(6)])
    assert np.argmax(np.hypot(*io.residual_um.T)) == 2
