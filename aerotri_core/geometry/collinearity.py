"""The collinearity equations: object point → ideal photo coordinates, with analytic derivatives.

    x = -f (A (X - C))_x / (A (X - C))_z,      y = -f (A (X - C))_y / (A (X - C))_z

with A = R_image_from_object of ``rotation.matrix`` (docs/CONVENTIONS.md). Vectorised over
observations; serves the bundle, its start values and every prediction of an image point.
"""

from __future__ import annotations

import numpy as np

from . import rotation


def collinearity(focal_mm: np.ndarray, photo_xyz_m: np.ndarray, photo_angles_rad: np.ndarray,
                 points_m: np.ndarray, obs_photo: np.ndarray, obs_point: np.ndarray,
                 jacobian: bool = True):
    """Computed photo coordinates of each observation and their derivatives.

    Returns ``xy`` (M,2) mm, ``depth`` (M,) = (A (X - C))_z (negative in front of the
    camera), and, with ``jacobian``, ``j_photo`` (M,2,6) with respect to
    (X, Y, Z, omega, phi, kappa) of the photo and ``j_point`` (M,2,3) w.r.t. the point.
    """
    ang = photo_angles_rad
    a = rotation.matrix(ang[:, 0], ang[:, 1], ang[:, 2])  # (P,3,3)
    a_obs = a[obs_photo]
    d = points_m[obs_point] - photo_xyz_m[obs_photo]  # (M,3)
    uvw = np.einsum("mij,mj->mi", a_obs, d)
    w = uvw[:, 2]
    f = focal_mm[obs_photo]
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = -f[:, None] * uvw[:, :2] / w[:, None]
    if not jacobian:
        return xy, w, None, None
    m = len(w)
    u, v = uvw[:, 0], uvw[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        fw = (f / w)[:, None]
        xu = (u / w)[:, None]
        yv = (v / w)[:, None]
    # d(x, y)/d(u, v, w) applied to a derivative g of (u, v, w): (f/w) (-g_u + (u/w) g_w), ...
    j_point = np.empty((m, 2, 3))
    j_point[:, 0, :] = fw * (-a_obs[:, 0, :] + xu * a_obs[:, 2, :])
    j_point[:, 1, :] = fw * (-a_obs[:, 1, :] + yv * a_obs[:, 2, :])
    # d(u, v, w)/d(omega, phi, kappa) from eqs. 8.2-8.4 (rotation.derivatives), in closed form:
    # dA/domega = A [e_x]x': A (0, dz, -dy); dA/dphi = A_k [[0,0,-1],[0,0,0],[1,0,0]] A_kᵀ A:
    # (-cos k w, sin k w, cos k u - sin k v); dA/dkappa = [[0,1,0],[-1,0,0],[0,0,0]] A: (v, -u, 0)
    kap = ang[obs_photo, 2]
    ck, sk = np.cos(kap), np.sin(kap)
    g = np.empty((m, 3, 3))  # g[:, component, angle]
    g[:, :, 0] = a_obs[:, :, 1] * d[:, 2:3] - a_obs[:, :, 2] * d[:, 1:2]
    g[:, 0, 1] = -ck * w
    g[:, 1, 1] = sk * w
    g[:, 2, 1] = ck * u - sk * v
    g[:, 0, 2] = v
    g[:, 1, 2] = -u
    g[:, 2, 2] = 0.0
    j_photo = np.empty((m, 2, 6))
    j_photo[:, :, :3] = -j_point
    j_photo[:, 0, 3:] = fw * (-g[:, 0, :] + xu * g[:, 2, :])
    j_photo[:, 1, 3:] = fw * (-g[:, 1, :] + yv * g[:, 2, :])
    return xy, w, j_photo, j_point
