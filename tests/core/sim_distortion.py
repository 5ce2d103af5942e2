"""A simulated close-range network with strong lens distortion, observed in pixels.

Shared by the tests of the measured-space bundle (test_bundle_measured.py): a 1 m × 1 m
target field (9 × 9 points, a few cm of relief), 12 convergent photos of a small-format
digital camera (2272 × 1704 px of 3.2 µm, f = 7.5 mm) with radial distortion of ``radial_um``
at the format corner and Brown–Conrady decentering, the four corner targets as control.
The truth is projected through the forward image model (``imaging.forward``) and
measured with gaussian noise of ``noise_px`` in pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aerotri_core.bundle.problem import BundleProblem
from aerotri_core.geometry import rotation
from aerotri_core.geometry.collinearity import collinearity
from aerotri_core.imaging.forward import BlockImageModel, ImageModel
from aerotri_core.project import Camera, CameraKind

PIXEL_MM = 0.0032
IMAGE_PX = (2272, 1704)
FOCAL_MM = 7.5
CORNER_MM = PIXEL_MM * float(np.hypot(*IMAGE_PX)) / 2


def camera(radial_um: float = 100.0, decentering: tuple[float, float] = (3e-4, -2e-4)) -> Camera:
    k1 = radial_um / 1000.0 / CORNER_MM**3  # dr = k1 r³: radial_um at the corner
    return Camera(name="sim", focal_length_mm=FOCAL_MM, principal_point_mm=np.array([0.02, -0.03]),
                  kind=CameraKind.DIGITAL, pixel_size_mm=PIXEL_MM, image_size_px=IMAGE_PX,
                  radial_k=np.array([0.0, k1]), decentering_p=np.array(decentering))


@dataclass
class Network:
    measured: BundleProblem  # observes pixels through the image model
    corrected: BundleProblem  # the same measurements refined to ideal mm, weighted in mm
    photo_xyz_m: np.ndarray
    photo_angles_rad: np.ndarray
    points_m: np.ndarray
    control: np.ndarray  # point indices of the control


def network(seed: int, radial_um: float = 100.0, noise_px: float = 0.3, control_sigma_m: float = 0.0,
            decentering: tuple[float, float] = (3e-4, -2e-4)) -> Network:
    rng = np.random.default_rng(seed)
    g = np.linspace(0.0, 1.0, 9)
    gx, gy = np.meshgrid(g, g)
    pts = np.column_stack([gx.ravel(), gy.ravel(), rng.uniform(-0.03, 0.03, gx.size)])
    corners = np.array([0, 8, 72, 80])
    pts[corners, 2] = 0.0
    centre = np.array([0.5, 0.5, 0.0])
    az = np.radians(np.r_[np.arange(8) * 45.0, np.arange(4) * 90.0 + 22.5])
    dist = np.r_[np.full(8, 1.0), np.full(4, 0.35)]
    height = np.r_[np.full(8, 1.25), np.full(4, 1.55)]
    kappa = np.radians(np.r_[np.tile([0.0, 90.0], 4), [180.0, 270.0, 0.0, 90.0]])
    c = np.column_stack([centre[0] + dist * np.cos(az), centre[1] + dist * np.sin(az), height])
    c += rng.normal(0, 0.02, c.shape)
    ang = np.empty_like(c)
    for i in range(len(c)):
        z = (c[i] - centre) / np.linalg.norm(c[i] - centre)  # the camera looks down its −z
        x = np.cross([0.0, 0.0, 1.0], z)
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        ck, sk = np.cos(kappa[i]), np.sin(kappa[i])
        a = np.array([[ck, sk, 0], [-sk, ck, 0], [0, 0, 1]]) @ np.vstack([x, y, z])
        ang[i] = rotation.angles(a)
    n_p, n_n = len(c), len(pts)
    ph, pt = (a.ravel() for a in np.meshgrid(np.arange(n_p), np.arange(n_n), indexing="ij"))
    cam = camera(radial_um, decentering)
    models = [ImageModel(photo=str(i), camera=cam, io=None, refraction_k=0.0, curvature_c=0.0) for i in range(n_p)]
    block = BlockImageModel(models)
    ideal, depth, _, _ = collinearity(np.full(n_p, FOCAL_MM), c, ang, pts, ph, pt, jacobian=False)
    truth_px, _ = block.predict(ideal, ph, jacobian=False)
    w, h = IMAGE_PX
    inside = (depth < 0) & (truth_px[:, 0] > 0) & (truth_px[:, 0] < w) & (truth_px[:, 1] > 0) & (truth_px[:, 1] < h)
    ph, pt, truth_px = ph[inside], pt[inside], truth_px[inside]
    measured_px = truth_px + rng.normal(0.0, noise_px, truth_px.shape)
    refined = np.empty_like(measured_px)
    for i, m in enumerate(models):
        k = ph == i
        refined[k] = m.ideal_from_measured(measured_px[k])
    common = dict(photo_ids=[m.photo for m in models], point_ids=[f"p{j}" for j in range(n_n)],
                  focal_mm=np.full(n_p, FOCAL_MM), obs_photo=ph, obs_point=pt, obs_xy_mm=refined,
                  obs_sigma_mm=np.full(len(ph), noise_px * PIXEL_MM), obs_group=np.zeros(len(ph), int),
                  group_names=["image"], ctrl_point=corners, ctrl_xyz_m=pts[corners],
                  ctrl_sigma_m=np.full((4, 3), control_sigma_m))
    measured = BundleProblem(**common, image_model=block, obs_measured=measured_px,
                             obs_sigma_measured=np.full(len(ph), noise_px))
    return Network(measured, BundleProblem(**common), c, ang, pts, corners)
