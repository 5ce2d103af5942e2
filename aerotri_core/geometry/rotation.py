"""Rotation matrices: the one convention of aerotri (see docs/CONVENTIONS.md).

``matrix(omega, phi, kappa)`` is the paper's eq. 8.1, A = A_kappa · A_phi · A_omega, with
the elementary matrices of eq. 7. It is R_image_from_object: q ∝ A (X − C), and the ray
in object axes is Aᵀ q. Angles in radians. All functions accept scalars or arrays of
shape (N,) and return (3, 3) or (N, 3, 3).
"""

from __future__ import annotations

import numpy as np


def _elementary(angle, axis: int, derivative: bool = False) -> np.ndarray:
    """A_omega (axis 0), A_phi (axis 1), A_kappa (axis 2) of eq. 7, or their derivatives."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]  # the plane the rotation acts in
    if derivative:
        c, s = -s, c
    else:
        out[..., axis, axis] = 1.0
    # eq. 7: A_omega = [[1,0,0],[0,c,s],[0,-s,c]], A_phi = [[c,0,-s],[0,1,0],[s,0,c]],
    # A_kappa = [[c,s,0],[-s,c,0],[0,0,1]]
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = s
    out[..., j, i] = -s
    return out


def a_omega(omega):
    return _elementary(omega, 0)


def a_phi(phi):
    return _elementary(phi, 1)


def a_kappa(kappa):
    return _elementary(kappa, 2)


def matrix(omega, phi, kappa) -> np.ndarray:
    """A = A_kappa · A_phi · A_omega (eq. 8.1): R_image_from_object."""
    return a_kappa(kappa) @ a_phi(phi) @ a_omega(omega)


def derivatives(omega, phi, kappa) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(∂A/∂omega, ∂A/∂phi, ∂A/∂kappa), eqs. 8.4, 8.3, 8.2."""
    ao, ap, ak = a_omega(omega), a_phi(phi), a_kappa(kappa)
    d_omega = ak @ ap @ _elementary(omega, 0, True)  # eq. 8.4
    d_phi = ak @ _elementary(phi, 1, True) @ ao  # eq. 8.3
    d_kappa = _elementary(kappa, 2, True) @ ap @ ao  # eq. 8.2
    return d_omega, d_phi, d_kappa


def angles(a: np.ndarray) -> np.ndarray:
    """omega, phi, kappa (radians) of A = A_kappa A_phi A_omega; shape (..., 3).

    A[2] = (sin phi, -sin omega cos phi, cos omega cos phi)... from eq. 8.1:
    A[2,0] = sin phi, A[2,1] = -sin omega cos phi, A[2,2] = cos omega cos phi,
    A[1,0] = -sin kappa cos phi, A[0,0] = cos kappa cos phi.
    """
    a = np.asarray(a, dtype=float)
    phi = np.arcsin(np.clip(a[..., 2, 0], -1.0, 1.0))
    omega = np.arctan2(-a[..., 2, 1], a[..., 2, 2])
    kappa = np.arctan2(-a[..., 1, 0], a[..., 0, 0])
    return np.stack([omega, phi, kappa], axis=-1)


def small_rotation(d_omega, d_phi, d_kappa) -> np.ndarray:
    """Rotation by a small rotation vector, exact (Rodrigues), for incremental updates."""
    v = np.array([d_omega, d_phi, d_kappa], dtype=float)
    t = float(np.linalg.norm(v))
    if t < 1e-300:
        return np.eye(3)
    k = v / t
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(t) * kx + (1 - np.cos(t)) * kx @ kx
