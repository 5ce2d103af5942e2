"""The bundle in the measured space: honest statistics under strong distortion, fixed control.

On a simulated convergent network (sim_distortion.py) whose pixels are measured with known
noise through a lens with strong distortion, the bundle that observes the pixels through the
forward image model gives sigma0 = 1 on average and sigmas that cover the truth; the
bundle of the refined (corrected) coordinates weighted in mm does not: its sigma0 drifts with
the distortion (below 1 for pincushion, above for barrel). Control with sigma 0 is held
exactly (eliminated from the unknowns).
"""

import numpy as np
import pytest
from sim_distortion import network

from aerotri_core.bundle import initial, solver

SEEDS = range(1, 21)


def _study(radial_um: float):
    """sigma0 per seed and the |error| < 2 sigma flags of every free point and camera centre coordinate."""
    s0 = {"measured": [], "corrected": []}
    inside = {"measured": [], "corrected": []}
    for seed in SEEDS:
        net = network(seed, radial_um=radial_um)
        start = initial.start_values(net.measured)
        free = np.setdiff1d(np.arange(len(net.points_m)), net.control)
        for label in s0:
            r = solver.adjust(getattr(net, label), start)
            z = np.r_[((r.points_m[free] - net.points_m[free]) / r.sigma_points[free]).ravel(),
                      ((r.photo_xyz_m - net.photo_xyz_m) / r.sigma_photo[:, :3]).ravel()]
            s0[label].append(r.sigma0)
            inside[label].append(np.abs(z) < 2)
    return ({k: np.array(v) for k, v in s0.items()}, {k: np.concatenate(v).mean() for k, v in inside.items()})


def test_strong_distortion_sigma0_is_one_and_the_sigmas_cover_the_truth():
    s0, cover = _study(100.0)  # 100 µm radial at the format corner (2.2 % of the half-diagonal), decentering
    assert abs(s0["measured"].mean() - 1.0) < 0.02
    assert 0.93 < cover["measured"] < 0.975  # 95.4 % expected for 2 sigma
    # the corrected-space solution is off in the direction of the distortion (pincushion: low)
    assert s0["corrected"].mean() < s0["measured"].mean() - 0.005


@pytest.mark.slow
def test_camcal_like_distortion_breaks_the_corrected_space_sigma0_only():
    s0, cover = _study(-350.0)  # barrel, 7.7 % of the half-diagonal, as DBAT's camcal camera
    assert abs(s0["measured"].mean() - 1.0) < 0.02
    assert 0.93 < cover["measured"] < 0.975
    assert s0["corrected"].mean() > 1.02


def test_fixed_control_stays_exactly_at_its_value_and_is_not_an_unknown():
    net = network(3, control_sigma_m=0.0)
    res = solver.adjust(net.measured, initial.start_values(net.measured))
    np.testing.assert_array_equal(res.points_m[net.control], net.points_m[net.control])
    np.testing.assert_array_equal(res.sigma_points[net.control], 0.0)
    m, n_p, n_n = len(net.measured.obs_photo), len(net.photo_xyz_m), len(net.points_m)
    assert res.n_observations == 2 * m
    assert res.n_unknowns == 6 * n_p + 3 * (n_n - len(net.control))
    assert res.redundancy == 2 * m - res.n_unknowns
    # the image redundancy numbers are all of the redundancy
    assert np.nansum(res.redundancy_number) == pytest.approx(res.redundancy, rel=1e-9)
    assert res.ctrl_fixed.all() and not res.ctrl_blunder.any()


def test_partly_fixed_control_holds_the_fixed_coordinate_and_weights_the_others():
    net = network(4)
    prob = net.measured
    sigma = np.tile([0.002, 0.002, 0.0], (len(net.control), 1))  # heights fixed, plan weighted (2 mm)
    prob = type(prob)(**{**prob.__dict__, "ctrl_sigma_m": sigma})
    res = solver.adjust(prob, initial.start_values(prob))
    np.testing.assert_array_equal(res.points_m[net.control, 2], net.points_m[net.control, 2])
    assert np.abs(res.points_m[net.control, :2] - net.points_m[net.control, :2]).max() > 0  # XY adjusted
    assert res.n_observations == 2 * len(prob.obs_photo) + 2 * len(net.control)
    assert res.n_unknowns == 6 * len(net.photo_xyz_m) + 3 * len(net.points_m) - len(net.control)
    assert np.isnan(res.ctrl_w[:, 2]).all() and np.isfinite(res.ctrl_w[:, :2]).all()


def test_a_tiny_sigma_approaches_the_fixed_solution():
    fixed = network(5, control_sigma_m=0.0)
    tiny = network(5, control_sigma_m=1e-7)
    a = solver.adjust(fixed.measured, initial.start_values(fixed.measured))
    b = solver.adjust(tiny.measured, initial.start_values(tiny.measured))
    assert a.redundancy == b.redundancy  # 12 weighted observations and 12 unknowns more
    assert b.sigma0 == pytest.approx(a.sigma0, rel=1e-4)
    np.testing.assert_allclose(b.photo_xyz_m, a.photo_xyz_m, rtol=0, atol=1e-6)


def test_without_distortion_the_measured_and_corrected_bundles_agree():
    net = network(6, radial_um=0.0, decentering=(0.0, 0.0))
    start = initial.start_values(net.measured)
    a = solver.adjust(net.measured, start)
    b = solver.adjust(net.corrected, start)
    assert a.sigma0 == pytest.approx(b.sigma0, rel=1e-9)
    np.testing.assert_allclose(a.points_m, b.points_m, rtol=0, atol=1e-9)
    # w-tests of the pixels: those of the refined coordinates, y counted down the rows
    np.testing.assert_allclose(np.nan_to_num(a.w) * [1, -1], np.nan_to_num(b.w), rtol=0, atol=1e-6)
    # residuals at image scale are the pixel residuals times the pixel size, y flipped (rows down)
    np.testing.assert_allclose(a.residual_mm, a.residual_measured * [0.0032, -0.0032], rtol=1e-12, atol=1e-15)
