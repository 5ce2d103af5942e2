"""Angles relative to the projected CRS's axes at each camera (orthority, Applanix).

aerotri's photos.csv gives omega, phi, kappa of R_image_from_local (A = Aκ·Aφ·Aω,
image ∝ A (X − C)) relative to east-north-up at the project origin. orthority and Applanix
give omega, phi, kappa of R_camera_to_world = Rx(ω)·Ry(φ)·Rz(κ) (PATB camera axes: x right,
y up, z back — ours) relative to the axes of the *projected CRS* at the camera. Since
Aω = Rx(ω)ᵀ, Aφ = Ry(φ)ᵀ, Aκ = Rz(κ)ᵀ, the same three numbers mean the same matrix in both
conventions; only the reference axes differ. With J = ∂(E, N, H)/∂(local x, y, z) at the camera
and U its rotation part (polar decomposition J = U·P), the exported angles are those of
A_grid = A_local · Uᵀ. U is exactly the grid convergence times the change of the vertical
between the origin and the camera; P holds the projection's scale factor, which no
omega-phi-kappa can carry (orthority treats the projected CRS as Cartesian).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..geometry import rotation
from ..solution import Solution

JACOBIAN_STEP_M = 5.0


def solution_frame(solution: Solution):
    """The :class:`~aerotri_core.geometry.frames.LocalFrame` of a solution (its CRS and origin)."""
    from ..geometry.frames import LocalFrame

    origin = solution.report.get("origin") or {}
    try:
        enh = np.array([float(origin["E"]), float(origin["N"]), float(origin["H"])])
    except (KeyError, TypeError, ValueError):
        raise InputError("the solution's report has no project origin (report['origin'] E, N, H)") from None
    return LocalFrame(solution.crs, enh)


def polar_rotation(j: np.ndarray) -> np.ndarray:
    """The rotation U of J = U·P (P symmetric positive definite), for (..., 3, 3)."""
    w, _, vt = np.linalg.svd(j)
    d = np.sign(np.linalg.det(w @ vt))
    w = w.copy()
    w[..., :, -1] *= d[..., None]
    return w @ vt


def grid_rotations(frame, local_xyz: np.ndarray, step_m: float = JACOBIAN_STEP_M) -> np.ndarray:
    """U (N×3×3): the rotation from the local east-north-up axes at the project origin to the
    axes of the project CRS (easting, northing, height) at each position, from the central
    difference Jacobian of ``frame.crs_from_local`` and its polar decomposition."""
    xyz = np.atleast_2d(np.asarray(local_xyz, dtype=float))
    if frame.is_local:
        return np.broadcast_to(np.eye(3), (len(xyz), 3, 3)).copy()
    j = np.empty((len(xyz), 3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step_m
        j[:, :, k] = (frame.crs_from_local(xyz + e) - frame.crs_from_local(xyz - e)) / (2 * step_m)
    return polar_rotation(j)


def grid_angles_deg(solution: Solution) -> np.ndarray:
    """omega, phi, kappa (degrees, N×3) of every photo relative to the projected CRS's axes at
    the camera, in the convention R_camera_to_world = Rx(ω)·Ry(φ)·Rz(κ) (orthority, Applanix)."""
    if not solution.photos:
        return np.zeros((0, 3))
    frame = solution_frame(solution)
    enh = np.array([[p["E"], p["N"], p["H"]] for p in solution.photos], dtype=float)
    opk = np.radians(np.array([[p["omega_deg"], p["phi_deg"], p["kappa_deg"]] for p in solution.photos]))
    a_local = rotation.matrix(opk[:, 0], opk[:, 1], opk[:, 2])
    u = grid_rotations(frame, frame.local_from_crs(enh))
    a_grid = a_local @ np.swapaxes(u, 1, 2)
    return np.degrees(rotation.angles(a_grid))


def fixed(v: float, decimals: int) -> str:
    """``v`` with ``decimals`` decimals; empty for NaN."""
    return "" if not math.isfinite(v) else f"{v:.{decimals}f}"
