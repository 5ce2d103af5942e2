"""The image model of one photo, both ways: ideal photo mm ⇄ measured coordinates.

Physical (forward) order, ideal → measured (docs/CONVENTIONS.md):

    ideal photo mm (collinearity, principal point origin)
      → + atmospheric refraction  dr = K (r + r³/f²)                (Bertram 1969, ARDC 1959)
      → + earth curvature (LOCAL projects, classical correction)  dr = −r³ (H − h) / (2 R f²)
      → + lens distortion (radial table or k0..k3, Brown–Conrady decentering p1, p2)
      → + principal point                  (fiducial-centre / sensor-centre mm)
      → inverse interior orientation       (film: comparator or scan units; digital: pixels,
                                            x = column, y = row, origin at the top-left corner)

``ideal_from_measured`` is the refinement of the paper's step 2 (each correction inverted
by fixed-point iteration); ``measured_from_ideal`` is the prediction of a measurement that
the bundle's observation equations, the comparator's point prediction and the orthophoto
use. One record (``ImageModel``) holds every parameter of the chain for a photo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.crs import is_local
from ..project import Camera, CameraKind, Project
from .refine import (
    EARTH_RADIUS_M,
    InteriorOrientation,
    _invert_lens,
    _invert_radial,
    decentering_mm,
    io_transform,
    radial_distortion_mm,
    refraction_k,
)


@dataclass(frozen=True)
class ImageModel:
    """Every parameter between the ideal photo coordinates and the measurements of one photo."""

    photo: str
    camera: Camera
    io: InteriorOrientation | None  # film: comparator → fiducial mm; None for digital and mm cameras
    refraction_k: float  # K of dr = K (r + r³/f²); 0 when refraction is off
    curvature_c: float  # c of dr = −c r³ (1/mm²); 0 unless a LOCAL project with earth_curvature

    # --- the pieces --------------------------------------------------------------------

    def _radial_atmosphere(self, xy: np.ndarray) -> np.ndarray:
        """Refraction, then earth curvature: the exact reverse of ``ideal_from_measured``."""
        f = self.camera.focal_length_mm
        if self.refraction_k:
            r2 = np.sum(xy * xy, axis=1)
            xy = xy * (1.0 + self.refraction_k * (1.0 + r2 / (f * f)))[:, None]  # dr = K (r + r³/f²)
        if self.curvature_c:
            r2 = np.sum(xy * xy, axis=1)
            xy = xy * (1.0 - self.curvature_c * r2)[:, None]  # dr = −c r³
        return xy

    def _lens(self, xy: np.ndarray) -> np.ndarray:
        r = np.hypot(xy[:, 0], xy[:, 1])
        radial = np.divide(radial_distortion_mm(self.camera, r), r, out=np.zeros_like(r), where=r > 0)
        return xy + xy * radial[:, None] + decentering_mm(self.camera, xy)

    def fiducial_mm_from_measured(self, xy: np.ndarray) -> np.ndarray:
        """Measured coordinates → fiducial-system (film) or sensor (digital) mm."""
        cam = self.camera
        if cam.kind == CameraKind.FILM:
            return self.io.apply(xy)
        if cam.kind == CameraKind.DIGITAL:
            w, h = cam.image_size_px
            s = cam.pixel_size_mm
            return np.column_stack([(xy[:, 0] - w / 2) * s, (h / 2 - xy[:, 1]) * s])
        return np.array(xy, dtype=float, copy=True)

    def measured_from_fiducial_mm(self, xy_mm: np.ndarray) -> np.ndarray:
        """Fiducial-system (film) or sensor (digital) mm → measured coordinates (inverse IO)."""
        cam = self.camera
        if cam.kind == CameraKind.FILM:
            return _inverse_interior(self.io, xy_mm)
        if cam.kind == CameraKind.DIGITAL:
            w, h = cam.image_size_px
            s = cam.pixel_size_mm
            return np.column_stack([xy_mm[:, 0] / s + w / 2, h / 2 - xy_mm[:, 1] / s])
        return np.array(xy_mm, dtype=float, copy=True)

    # --- the chain ---------------------------------------------------------------------

    def measured_from_ideal(self, xy_ideal_mm: np.ndarray) -> np.ndarray:
        """Ideal photo mm (n, 2) → the predicted measurement (n, 2), in the measured units."""
        xy = np.asarray(xy_ideal_mm, dtype=float).reshape(-1, 2)
        xy = self._radial_atmosphere(xy)
        xy = self._lens(xy)
        xy = xy + self.camera.principal_point_mm
        return self.measured_from_fiducial_mm(xy)

    def ideal_from_measured(self, xy_measured: np.ndarray) -> np.ndarray:
        """Measured coordinates (n, 2) → ideal photo mm (n, 2): the refinement of step 2."""
        xy = self.fiducial_mm_from_measured(np.asarray(xy_measured, dtype=float).reshape(-1, 2))
        xy = xy - self.camera.principal_point_mm
        xy = _invert_lens(self.camera, xy)
        f = self.camera.focal_length_mm
        if self.curvature_c:
            xy = _invert_radial(xy, lambda r, c=self.curvature_c: -c * r**3)
        if self.refraction_k:
            xy = _invert_radial(xy, lambda r, k=self.refraction_k: k * (r + r**3 / (f * f)))
        return xy


def _inverse_interior(io: InteriorOrientation, xy_mm: np.ndarray) -> np.ndarray:
    """Fiducial mm → comparator units: the affine/similarity inverted exactly, a projective
    by Newton iteration from its affine part."""
    xy_mm = np.asarray(xy_mm, dtype=float).reshape(-1, 2)
    p = io.params
    if io.model in ("affine", "similarity"):
        zero = io_transform(p, io.model, np.zeros((1, 2)))[0]
        ex = io_transform(p, io.model, np.array([[1.0, 0.0]]))[0] - zero
        ey = io_transform(p, io.model, np.array([[0.0, 1.0]]))[0] - zero
        m = np.column_stack([ex, ey])
        c = np.linalg.solve(m, (xy_mm - zero).T).T
        return c * io.scale + io.centre
    c = np.zeros_like(xy_mm)
    for _ in range(50):
        f0 = io_transform(p, io.model, c) - xy_mm
        h = 1e-6
        jx = (io_transform(p, io.model, c + [h, 0.0]) - io_transform(p, io.model, c)) / h
        jy = (io_transform(p, io.model, c + [0.0, h]) - io_transform(p, io.model, c)) / h
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        dc = np.column_stack([(jy[:, 1] * f0[:, 0] - jy[:, 0] * f0[:, 1]) / det,
                              (-jx[:, 1] * f0[:, 0] + jx[:, 0] * f0[:, 1]) / det])
        c = c - dc
        if np.abs(dc).max(initial=0.0) < 1e-13:
            break
    return c * io.scale + io.centre


def image_model(project: Project, photo: str, io: InteriorOrientation | None) -> ImageModel:
    """The image model of ``photo`` with the project's corrections (refraction, curvature)."""
    cam = project.camera_of(photo)
    strip = next(s for s in project.strips if photo in s.photos)
    k = refraction_k(strip.flying_height_m, strip.ground_height_m) if project.options.refraction else 0.0
    local = is_local(project.crs)
    c = 0.0
    if local and project.options.earth_curvature:
        f = cam.focal_length_mm
        c = (strip.flying_height_m - strip.ground_height_m) / (2 * EARTH_RADIUS_M * f * f)
    return ImageModel(photo=photo, camera=cam, io=io, refraction_k=k, curvature_c=c)
