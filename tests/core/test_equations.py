"""Each block of the paper's equations on its own, against derivatives, truth and invariants."""

import numpy as np
import pytest

from aerotri_core.elassal import absolute, relative
from aerotri_core.elassal.intersect import midpoints
from aerotri_core.errors import SolutionError
from aerotri_core.geometry import rotation

RNG = np.random.default_rng(20261213)


def numeric_derivative(fun, x, i, h=1e-6):
    e = np.zeros(len(x))
    e[i] = h
    return (fun(*(x + e)) - fun(*(x - e))) / (2 * h)


@pytest.mark.parametrize("angles", [(0.0, 0.0, 0.0), (0.1, -0.2, 1.3), (-0.03, 0.05, np.pi / 2), (0.4, 0.3, -2.9)])
def test_rotation_derivatives_match_numerical_ones(angles):
    """Eqs. 7–8: ∂A/∂ω, ∂A/∂φ, ∂A/∂κ against central differences of A = Aκ Aφ Aω."""
    x = np.array(angles)
    analytic = rotation.derivatives(*x)
    for i in range(3):
        assert np.allclose(analytic[i], numeric_derivative(rotation.matrix, x, i), atol=1e-9)


def test_rotation_is_orthonormal_and_matches_eq_7_and_8_1():
    o, p, k = 0.2, -0.1, 0.7
    a = rotation.matrix(o, p, k)
    assert np.allclose(a @ a.T, np.eye(3)) and np.isclose(np.linalg.det(a), 1.0)
    c, s = np.cos, np.sin
    a_k = np.array([[c(k), s(k), 0], [-s(k), c(k), 0], [0, 0, 1]])
    a_p = np.array([[c(p), 0, -s(p)], [0, 1, 0], [s(p), 0, c(p)]])
    a_o = np.array([[1, 0, 0], [0, c(o), s(o)], [0, -s(o), c(o)]])
    assert np.allclose(a, a_k @ a_p @ a_o)
    assert np.allclose(rotation.angles(a), [o, p, k])


def _pair(n=12, angles_right=(0.02, -0.015, 0.03), by=0.04, bz=-0.02, a_left=None, f=152.0):
    """Points seen by a left camera at O' and a right camera at O' + b, in model units (b_x = 1)."""
    pts = np.column_stack([RNG.uniform(-0.4, 1.4, n), RNG.uniform(-0.9, 0.9, n), -1.6 + RNG.uniform(-0.05, 0.05, n)])
    b = np.array([1.0, by, bz])
    a_left = np.eye(3) if a_left is None else a_left
    a_right = rotation.matrix(*angles_right)
    dl = pts @ a_left.T
    dr = (pts - b) @ a_right.T
    ql = -f * dl / dl[:, 2:3]
    qr = -f * dr / dr[:, 2:3]
    ql[:, 2] = -f
    qr[:, 2] = -f
    return pts, b, ql, qr


def test_coplanarity_coefficients_match_finite_differences_of_F():
    """Eq. 10's coefficients against finite differences of F (eq. 3) in κ'', φ'', ω'', b_y, b_z."""
    _, _, ql, qr = _pair()
    a_left = rotation.matrix(0.01, 0.02, -0.01)
    p_left = ql @ a_left
    x0 = np.array([0.03, -0.02, 0.05, 0.1, -0.05])  # κ'', φ'', ω'', b_y, b_z

    def f_of(x):
        b = np.array([1.0, x[3], x[4]])
        return relative.coplanarity(b, p_left, qr @ rotation.matrix(x[2], x[1], x[0]))

    bmat, lvec = relative.design(np.array([1.0, x0[3], x0[4]]), p_left, qr, np.array([x0[2], x0[1], x0[0]]))
    assert np.allclose(lvec, -f_of(x0))  # eq. 10.6
    for j in range(5):
        e = np.zeros(5)
        e[j] = 1e-6
        fd = (f_of(x0 + e) - f_of(x0 - e)) / 2e-6
        assert np.allclose(bmat[:, j], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())


@pytest.mark.parametrize("n", [5, 6, 9, 21, 60])
def test_relative_orientation_recovers_known_elements_from_zero_in_five_iterations(n):
    true_angles = (0.021, -0.034, 0.047)  # ω'', φ'', κ'' (about 1.2°, 2°, 2.7°)
    _, b, ql, qr = _pair(n=n, angles_right=true_angles, by=0.05, bz=-0.03)
    ro = relative.orient(ql, qr, np.eye(3), 1.0)
    assert ro.iterations <= 5
    assert np.allclose(ro.angles_rad, true_angles, atol=1e-10)
    assert np.allclose(ro.b, b, atol=1e-10)


def test_relative_orientation_needs_five_points_and_says_so():
    _, _, ql, qr = _pair(n=4)
    with pytest.raises(SolutionError, match="4 common points; relative orientation needs at least 5"):
        relative.orient(ql, qr, np.eye(3), label="model 7-8")


def test_midpoint_of_intersecting_rays_is_the_point_itself():
    pts = RNG.uniform(-500, 500, (50, 3)) + [0, 0, -1500]
    b = np.array([600.0, 20.0, -10.0])
    p_left = (pts - 0) * RNG.uniform(0.001, 0.01, (50, 1))  # any length along the ray
    p_right = (pts - b) * RNG.uniform(0.001, 0.01, (50, 1))
    res = midpoints(b, p_left, p_right)
    assert np.allclose(res.xyz, pts, atol=1e-8)
    assert np.abs(res.gap).max() < 1e-8


def test_midpoint_of_skew_rays_is_halfway_along_the_common_perpendicular():
    b = np.array([1.0, 0.0, 0.0])
    p_left = np.array([[0.0, 0.0, -1.0]])  # the line x = 0, y = 0
    p_right = np.array([[0.0, 1.0, 0.0]])  # the line x = 1, z = 0 through O''
    res = midpoints(b, p_left, p_right)
    assert np.allclose(res.xyz, [[0.5, 0.0, 0.0]])
    assert np.allclose(np.abs(res.gap), [[1.0, 0.0, 0.0]])


def _similarity_case(n=8):
    strip = RNG.uniform(-1000, 1000, (n, 3)) * [1, 0.3, 0.05]
    truth = absolute.Similarity(1.37, np.array([0.02, -0.03, 2.2]), np.array([5000.0, 8000.0, 300.0]))
    return strip, truth, truth.apply(strip)


def test_absolute_orientation_recovers_a_known_transformation():
    strip, truth, ground = _similarity_case()
    ao = absolute.orient(strip, ground)
    assert np.isclose(ao.transform.scale, truth.scale, rtol=1e-12)
    assert np.allclose(ao.transform.angles_rad, truth.angles_rad, atol=1e-11)
    assert np.allclose(ao.transform.shift, truth.shift, atol=1e-7)
    assert ao.mse_m < 1e-7


def test_absolute_orientation_with_horizontal_only_and_vertical_only_control():
    strip, truth, ground = _similarity_case(n=6)
    ground = ground.copy()
    ground[0:2, 2] = np.nan  # two XY points
    ground[2:5, :2] = np.nan  # three Z points
    ao = absolute.orient(strip, ground)
    assert ao.n_observations == 2 * 2 + 3 * 1 + 1 * 3
    assert np.allclose(ao.transform.apply(strip), truth.apply(strip), atol=1e-6)


def test_absolute_orientation_mse_is_eq_23():
    strip, truth, ground = _similarity_case(n=10)
    noisy = ground + RNG.normal(0, 0.05, ground.shape)
    ao = absolute.orient(strip, noisy)
    d = noisy - ao.transform.apply(strip)
    assert np.isclose(ao.mse_m, np.sqrt((d**2).sum() / (3 * 10 - 7)))


def test_absolute_orientation_with_too_little_control_names_the_strip():
    strip, _, ground = _similarity_case(n=2)
    with pytest.raises(SolutionError, match="strip 'S2': too little control.*2 point.*E, N and 2 with H"):
        absolute.orient(strip, ground, label="strip 'S2'")


def test_absolute_orientation_rejects_collinear_height_control():
    strip = np.column_stack([np.linspace(0, 1000, 5), np.zeros(5), RNG.uniform(-10, 10, 5)])
    truth = absolute.Similarity(1.0, np.zeros(3), np.zeros(3))
    with pytest.raises(SolutionError, match="collinear"):
        absolute.orient(strip, truth.apply(strip))


def test_relative_orientation_refuses_nearly_collinear_points():
    _, _, ql, qr = _pair(n=12)
    t = np.linspace(-1, 1, 12)
    line = np.column_stack([60 * t, 5 * t + RNG.normal(0, 0.5, 12)])  # a band 1 mm wide
    ql[:, :2], qr[:, :2] = line, line + [-90.0, 0.3]
    with pytest.raises(SolutionError, match="model 3-4: the 12 common points lie nearly on one line"):
        relative.orient(ql, qr, np.eye(3), label="model 3-4")
