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
use. One record (``ImageModel``) holds every parameter of the chain for a photo;
``ImageModel.jacobian`` gives the prediction with its analytic derivative
d measured / d ideal (2×2 per point), the product of each stage's derivative.

``BlockImageModel`` is the same chain for the observations of many photos at once
(vectorised over observations; a loop over the cameras for the lens and over the photos
with a projective interior orientation only): the bundle's observation equations in the
measured space.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..geometry.crs import is_local
from ..project import Camera, CameraKind, Project
from .refine import (
    EARTH_RADIUS_M,
    InteriorOrientation,
    _invert_lens,
    _invert_radial,
    _table_spline,
    decentering_mm,
    film_io,
    io_transform,
    radial_distortion_mm,
    refraction_k,
)

MEASURED_UNITS = {CameraKind.FILM: "comparator", CameraKind.DIGITAL: "px", CameraKind.PHOTO_MM: "mm"}


@dataclass(frozen=True)
class ImageModel:
    """Every parameter between the ideal photo coordinates and the measurements of one photo."""

    photo: str
    camera: Camera
    io: InteriorOrientation | None  # film: comparator → fiducial mm; None for digital and mm cameras
    refraction_k: float  # K of dr = K (r + r³/f²); 0 when refraction is off
    curvature_c: float  # c of dr = −c r³ (1/mm²); 0 unless a LOCAL project with earth_curvature

    # --- the pieces --------------------------------------------------------------------

    def film_io(self) -> InteriorOrientation:
        """The interior orientation of a film photo (``refine.film_io``)."""
        return film_io(self.io, self.photo)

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
            return self.film_io().apply(xy)
        if cam.kind == CameraKind.DIGITAL:
            w, h = cam.image_size_px
            s = cam.pixel_size_mm
            return np.column_stack([(xy[:, 0] - w / 2) * s, (h / 2 - xy[:, 1]) * s])
        return np.array(xy, dtype=float, copy=True)

    def measured_from_fiducial_mm(self, xy_mm: np.ndarray) -> np.ndarray:
        """Fiducial-system (film) or sensor (digital) mm → measured coordinates (inverse IO)."""
        cam = self.camera
        if cam.kind == CameraKind.FILM:
            return _inverse_interior(self.film_io(), xy_mm)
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

    # --- derivatives -------------------------------------------------------------------

    @property
    def unit(self) -> str:
        """The unit of the measurements: "px", "comparator" (film) or "mm"."""
        return MEASURED_UNITS[self.camera.kind]

    def jacobian(self, xy_ideal_mm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The predicted measurement (n, 2) and d measured / d ideal (n, 2, 2), analytic.

        The chain rule over the stages of ``measured_from_ideal``: refraction, earth
        curvature, lens (radial, decentering), principal point (identity), inverse interior
        orientation.
        """
        xy = np.asarray(xy_ideal_mm, dtype=float).reshape(-1, 2)
        n = len(xy)
        f = np.full(n, self.camera.focal_length_mm)
        xy, j = atmosphere_jacobian(xy, np.full(n, self.refraction_k), np.full(n, self.curvature_c), f)
        xy, jl = lens_jacobian(self.camera, xy)
        j = jl @ j
        xy = xy + self.camera.principal_point_mm
        if self.camera.kind == CameraKind.FILM and self.film_io().model == "projective":
            measured = _inverse_interior(self.film_io(), xy)
            jio = _projective_inverse_jacobian(self.film_io(), measured)
        else:
            a, t = linear_interior(self)
            measured = xy @ a.T + t
            jio = np.broadcast_to(a, (n, 2, 2))
        return measured, jio @ j

    def image_mm_from_measured_delta(self, dxy: np.ndarray, xy_measured: np.ndarray) -> np.ndarray:
        """A small difference of measurements (n, 2) at xy_measured → mm in photo axes (x right,
        y up) at image scale: through the interior orientation only (no distortion)."""
        dxy = np.asarray(dxy, dtype=float).reshape(-1, 2)
        if self.camera.kind == CameraKind.FILM and self.film_io().model == "projective":
            jio = _projective_inverse_jacobian(self.film_io(), np.asarray(xy_measured, float).reshape(-1, 2))
            return np.linalg.solve(jio, dxy[:, :, None])[:, :, 0]
        a, _ = linear_interior(self)
        return dxy @ np.linalg.inv(a).T


def atmosphere_jacobian(xy: np.ndarray, k: np.ndarray, c: np.ndarray, f: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Refraction dr = K (r + r³/f²) then earth curvature dr = −c r³, per point (k, c, f (n,)):
    the displaced xy and its derivative (n, 2, 2)."""
    n = len(xy)
    j = np.broadcast_to(np.eye(2), (n, 2, 2)).copy()
    if np.any(k):
        r2 = np.sum(xy * xy, axis=1)
        g = k / (f * f)
        s = 1.0 + k + g * r2  # xy' = xy (1 + K (1 + r²/f²))
        j = s[:, None, None] * j + (2 * g)[:, None, None] * xy[:, :, None] * xy[:, None, :]
        xy = xy * s[:, None]
    if np.any(c):
        r2 = np.sum(xy * xy, axis=1)
        s = 1.0 - c * r2  # xy'' = xy' (1 − c r'²)
        jc = s[:, None, None] * np.eye(2) - (2 * c)[:, None, None] * xy[:, :, None] * xy[:, None, :]
        j = jc @ j
        xy = xy * s[:, None]
    return xy, j


def lens_jacobian(camera: Camera, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lens distortion at ideal positions xy (n, 2): the distorted xy and d distorted / d ideal.

    Radial: xy (1 + ρ(r)) with ρ = dr / r, derivative (1 + ρ) I + (ρ'(r) / r) xy xyᵀ;
    decentering (Brown–Conrady) differentiated term by term.
    """
    n = len(xy)
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    if camera.radial_k is not None:
        k = np.zeros(4)
        k[: len(camera.radial_k)] = camera.radial_k
        rho = k[0] + r2 * (k[1] + r2 * (k[2] + r2 * k[3]))  # dr/r = k0 + k1 r² + k2 r⁴ + k3 r⁶
        g = 2 * k[1] + r2 * (4 * k[2] + r2 * 6 * k[3])  # (dρ/dr) / r
    elif camera.radial_radius_mm is not None:
        spline = _table_spline(camera)
        r = np.sqrt(r2)
        d = spline(r) / 1000.0
        dd = spline(r, 1) / 1000.0
        ok = r > 1e-6
        rs = np.where(ok, r, 1.0)
        rho = np.where(ok, d / rs, dd)
        g = np.where(ok, (dd * rs - d) / rs**3, 0.0)
    else:
        rho = np.zeros(n)
        g = np.zeros(n)
    j = (1.0 + rho)[:, None, None] * np.eye(2) + g[:, None, None] * xy[:, :, None] * xy[:, None, :]
    out = xy * (1.0 + rho)[:, None]
    if camera.decentering_p is not None:
        p1, p2 = camera.decentering_p
        out = out + decentering_mm(camera, xy)
        j[:, 0, 0] += 6 * p1 * x + 2 * p2 * y  # dx = p1 (r² + 2x²) + 2 p2 x y
        j[:, 0, 1] += 2 * p1 * y + 2 * p2 * x
        j[:, 1, 0] += 2 * p2 * x + 2 * p1 * y  # dy = p2 (r² + 2y²) + 2 p1 x y
        j[:, 1, 1] += 6 * p2 * y + 2 * p1 * x
    return out, j


def linear_interior(model: ImageModel) -> tuple[np.ndarray, np.ndarray]:
    """measured = A · fiducial_mm + t for every interior orientation but the projective."""
    cam = model.camera
    if cam.kind == CameraKind.DIGITAL:
        s = cam.pixel_size_mm
        w, h = cam.image_size_px
        return np.array([[1.0 / s, 0.0], [0.0, -1.0 / s]]), np.array([w / 2, h / 2])
    if cam.kind == CameraKind.PHOTO_MM:
        return np.eye(2), np.zeros(2)
    io = model.film_io()
    zero = io_transform(io.params, io.model, np.zeros((1, 2)))[0]
    ex = io_transform(io.params, io.model, np.array([[1.0, 0.0]]))[0] - zero
    ey = io_transform(io.params, io.model, np.array([[0.0, 1.0]]))[0] - zero
    a = np.linalg.inv(np.column_stack([ex, ey])) * io.scale
    return a, io.centre - a @ zero


def _projective_inverse_jacobian(io: InteriorOrientation, measured: np.ndarray) -> np.ndarray:
    """d comparator / d fiducial mm (n, 2, 2) of a projective interior orientation at ``measured``."""
    u = (measured - io.centre) / io.scale
    a1, a2, a3, b1, b2, b3, c1, c2 = io.params
    w = c1 * u[:, 0] + c2 * u[:, 1] + 1.0
    fx = (a1 * u[:, 0] + a2 * u[:, 1] + a3) / w
    fy = (b1 * u[:, 0] + b2 * u[:, 1] + b3) / w
    j = np.empty((len(u), 2, 2))  # d fiducial / d u
    j[:, 0, 0] = (a1 - fx * c1) / w
    j[:, 0, 1] = (a2 - fx * c2) / w
    j[:, 1, 0] = (b1 - fy * c1) / w
    j[:, 1, 1] = (b2 - fy * c2) / w
    return np.linalg.inv(j) * io.scale


class BlockImageModel:
    """The image models of many photos, applied to observations of any of them at once.

    ``models[p]`` is the ``ImageModel`` of photo index p. ``predict(xy, photo)`` maps ideal
    photo mm of observations on photos ``photo`` (indices) to predicted measurements and,
    with ``jacobian``, d measured / d ideal (n, 2, 2). Vectorised over the observations.
    """

    def __init__(self, models: list[ImageModel]):
        self.models = list(models)
        n = len(self.models)
        self.k = np.array([m.refraction_k for m in self.models], dtype=float)
        self.c = np.array([m.curvature_c for m in self.models], dtype=float)
        self.f = np.array([m.camera.focal_length_mm for m in self.models], dtype=float)
        self.pp = np.array([m.camera.principal_point_mm for m in self.models], dtype=float).reshape(n, 2)
        cams: dict[int, int] = {}
        self.cameras: list[Camera] = []
        self.camera_index = np.zeros(n, dtype=np.int64)
        for i, m in enumerate(self.models):
            key = id(m.camera)
            if key not in cams:
                cams[key] = len(self.cameras)
                self.cameras.append(m.camera)
            self.camera_index[i] = cams[key]
        self.lens = [c.radial_k is not None or c.radial_radius_mm is not None or c.decentering_p is not None
                     for c in self.cameras]
        self.projective = np.array([m.camera.kind == CameraKind.FILM and m.film_io().model == "projective"
                                    for m in self.models], dtype=bool)
        self.a = np.tile(np.eye(2), (n, 1, 1))
        self.t = np.zeros((n, 2))
        for i, m in enumerate(self.models):
            if not self.projective[i]:
                self.a[i], self.t[i] = linear_interior(m)
        self.a_inv = np.linalg.inv(self.a)
        # 1-D per-photo arrays: gathering these is cheaper than gathering (n, 2, 2) blocks
        self._a = tuple(np.ascontiguousarray(self.a[:, i, j]) for i in range(2) for j in range(2))
        self._t = (np.ascontiguousarray(self.t[:, 0]), np.ascontiguousarray(self.t[:, 1]))
        self._pp = (np.ascontiguousarray(self.pp[:, 0]), np.ascontiguousarray(self.pp[:, 1]))
        self._uniform_a = bool(np.all(self.a == self.a[:1]) and np.all(self.t == self.t[:1])) if n else True
        self._uniform_pp = bool(np.all(self.pp == self.pp[:1])) if n else True
        self.units = [m.unit for m in self.models]

    def predict(self, xy_ideal_mm: np.ndarray, photo: np.ndarray, jacobian: bool = True):
        """(measured (n, 2), d measured / d ideal (n, 2, 2) or None) of observations on ``photo``.

        Component-wise (x, y and the four entries of the derivative as separate arrays): the
        same chain as ``ImageModel.jacobian``, several times faster than (n, 2, 2) products.
        """
        xy_in = np.asarray(xy_ideal_mm, dtype=float).reshape(-1, 2)
        photo = np.asarray(photo, dtype=np.int64)
        x, y = xy_in[:, 0].copy(), xy_in[:, 1].copy()
        j = None  # (j00, j01, j10, j11); None: the identity so far
        k = self.k[photo] if self.k.any() else None
        if k is not None:  # refraction dr = K (r + r³/f²)
            f = self.f[photo]
            g = k / (f * f)
            r2 = x * x + y * y
            sc = 1.0 + k + g * r2
            if jacobian:
                g2 = 2 * g
                j = (sc + g2 * x * x, g2 * x * y, g2 * x * y, sc + g2 * y * y)
            x, y = x * sc, y * sc
        c = self.c[photo] if self.c.any() else None
        if c is not None:  # earth curvature dr = −c r³
            r2 = x * x + y * y
            sc = 1.0 - c * r2
            if jacobian:
                c2 = -2 * c
                j = _compose((sc + c2 * x * x, c2 * x * y, c2 * x * y, sc + c2 * y * y), j)
            x, y = x * sc, y * sc
        cam = self.camera_index[photo] if len(self.cameras) > 1 else None
        for ci, cam_obj in enumerate(self.cameras):
            if not self.lens[ci]:
                continue
            if cam is None:
                x, y, jl = _lens_components(cam_obj, x, y, jacobian)
                if jacobian:
                    j = _compose(jl, j)
                continue
            sel = np.flatnonzero(cam == ci)
            xs, ys, jl = _lens_components(cam_obj, x[sel], y[sel], jacobian)
            x[sel], y[sel] = xs, ys
            if jacobian:
                if j is None:
                    j = tuple(np.ones_like(x) if i in (0, 3) else np.zeros_like(x) for i in range(4))
                sub = _compose(jl, tuple(a[sel] for a in j))
                for a, b in zip(j, sub):
                    a[sel] = b
        if self._uniform_pp and len(self.models):
            x = x + self._pp[0][0]
            y = y + self._pp[1][0]
        else:
            x = x + self._pp[0][photo]
            y = y + self._pp[1][photo]
        if self._uniform_a and len(self.models):
            a00, a01, a10, a11 = (a[0] for a in self._a)
            t0, t1 = self._t[0][0], self._t[1][0]
        else:
            a00, a01, a10, a11 = (a[photo] for a in self._a)
            t0, t1 = self._t[0][photo], self._t[1][photo]
        measured = np.empty((len(x), 2))
        measured[:, 0] = a00 * x + a01 * y + t0
        measured[:, 1] = a10 * x + a11 * y + t1
        if self.projective.any():
            jio = self.a[photo]
            xy = np.column_stack([x, y])
            for p in np.unique(photo[self.projective[photo]]):
                sel = np.flatnonzero(photo == p)
                m = self.models[p]
                measured[sel] = _inverse_interior(m.io, xy[sel])
                jio[sel] = _projective_inverse_jacobian(m.io, measured[sel])
            a00, a01, a10, a11 = jio[:, 0, 0], jio[:, 0, 1], jio[:, 1, 0], jio[:, 1, 1]
        if not jacobian:
            return measured, None
        if np.ndim(a00) == 0 and a01 == 0 and a10 == 0:  # one pixel grid: rows scaled
            j = (np.full(len(x), a00), 0.0, 0.0, np.full(len(x), a11)) if j is None else \
                (a00 * j[0], a00 * j[1], a11 * j[2], a11 * j[3])
        else:
            if np.ndim(a00) == 0:
                a00, a01, a10, a11 = (np.full(len(x), v) for v in (a00, a01, a10, a11))
            j = _compose((a00, a01, a10, a11), j)
        out = np.empty((len(x), 2, 2))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1] = j
        return measured, out

    def image_mm_from_measured_delta(self, dxy: np.ndarray, xy_measured: np.ndarray, photo: np.ndarray
                                     ) -> np.ndarray:
        """Differences of measurements (n, 2) → mm in photo axes at image scale (interior
        orientation only): residuals "at image scale"."""
        photo = np.asarray(photo, dtype=np.int64)
        out = np.einsum("nij,nj->ni", self.a_inv[photo], np.asarray(dxy, float).reshape(-1, 2))
        for p in np.unique(photo[self.projective[photo]]) if self.projective.any() else []:
            sel = np.flatnonzero(photo == p)
            out[sel] = self.models[p].image_mm_from_measured_delta(dxy[sel], xy_measured[sel])
        return out


    # --- self-calibration: the cameras as unknowns ----------------------------------------

    def with_cameras(self, cameras: list[Camera]) -> BlockImageModel:
        """The same photos with ``cameras[i]`` in place of ``self.cameras[i]`` (the estimated
        cameras of a self-calibrating bundle); earth curvature c ∝ 1/f² follows the focal length."""
        models = []
        for i, m in enumerate(self.models):
            new = cameras[int(self.camera_index[i])]
            f0, f1 = m.camera.focal_length_mm, new.focal_length_mm
            models.append(dataclasses.replace(m, camera=new, curvature_c=m.curvature_c * (f0 / f1) ** 2))
        return BlockImageModel(models)

    def camera_jacobian(self, xy_ideal_mm: np.ndarray, photo: np.ndarray, focal_mm: np.ndarray,
                        names: tuple[str, ...]) -> np.ndarray:
        """d measured / d camera parameter (n, 2, len(names)) of observations at ideal ``xy_ideal_mm``
        on photos ``photo``, for parameters ``names`` of ``CAMERA_PARAMS`` of each photo's camera.

        Analytic, through the chain of ``predict``: the focal length scales the ideal coordinates
        (x = −f u/w: ∂x/∂f = x/f) and enters refraction (r²/f²) and earth curvature (c ∝ 1/f²);
        the principal point is a shift of the fiducial mm; k1..k3 and p1, p2 are the lens model at
        the position after refraction and curvature (``lens_jacobian``); everything then through
        the inverse interior orientation.
        """
        xy = np.asarray(xy_ideal_mm, dtype=float).reshape(-1, 2)
        photo = np.asarray(photo, dtype=np.int64)
        n = len(xy)
        f = np.asarray(focal_mm, dtype=float)
        k, c = self.k[photo], self.c[photo]
        # the atmosphere and its derivative with respect to f at a fixed ideal position
        r2 = np.sum(xy * xy, axis=1)
        x1 = xy * (1.0 + k + k * r2 / (f * f))[:, None]  # dr = K (r + r³/f²)
        dx1_df = xy * (-2.0 * k * r2 / f**3)[:, None]
        r1 = np.sum(x1 * x1, axis=1)
        xa = x1 * (1.0 - c * r1)[:, None]  # dr = −c r³, c ∝ 1/f²
        j2 = (1.0 - c * r1)[:, None, None] * np.eye(2) - (2 * c)[:, None, None] * x1[:, :, None] * x1[:, None, :]
        dxa_df = np.einsum("nij,nj->ni", j2, dx1_df) + x1 * (2.0 * c * r1 / f)[:, None]
        _, ja = atmosphere_jacobian(xy, k, c, f)
        jl = np.empty((n, 2, 2))
        for ci, cam in enumerate(self.cameras):
            sel = np.flatnonzero(self.camera_index[photo] == ci)
            if sel.size:
                _, jl[sel] = lens_jacobian(cam, xa[sel])
        jio = self.a[photo].copy()
        if self.projective.any():
            measured = None
            for p in np.unique(photo[self.projective[photo]]):
                sel = np.flatnonzero(photo == p)
                if measured is None:
                    measured, _ = self.predict(xy, photo, jacobian=False)
                jio[sel] = _projective_inverse_jacobian(self.models[p].io, measured[sel])
        out = np.empty((n, 2, len(names)))
        xs, ys = xa[:, 0], xa[:, 1]
        ra = xs * xs + ys * ys
        for q, name in enumerate(names):
            if name == "focal_length_mm":  # through collinearity, the atmosphere and the lens
                g = np.einsum("nij,nj->ni", jl, np.einsum("nij,nj->ni", ja, xy / f[:, None]) + dxa_df)
            elif name == "principal_point_x_mm":
                g = np.column_stack([np.ones(n), np.zeros(n)])
            elif name == "principal_point_y_mm":
                g = np.column_stack([np.zeros(n), np.ones(n)])
            elif name in ("k1", "k2", "k3"):  # dr/r = k0 + k1 r² + k2 r⁴ + k3 r⁶
                g = xa * (ra ** int(name[1]))[:, None]
            elif name == "p1":  # dx = p1 (r² + 2x²) + 2 p2 x y, dy = p2 (r² + 2y²) + 2 p1 x y
                g = np.column_stack([ra + 2 * xs * xs, 2 * xs * ys])
            elif name == "p2":
                g = np.column_stack([2 * xs * ys, ra + 2 * ys * ys])
            else:
                raise ValueError(f"unknown camera parameter {name!r}")
            out[:, :, q] = np.einsum("nij,nj->ni", jio, g)
        return out


# the camera parameters a self-calibrating bundle can estimate, in their order (units: mm and
# the lens model's own: k_i in mm^-2i, p_i in mm^-1)
CAMERA_PARAMS = ("focal_length_mm", "principal_point_x_mm", "principal_point_y_mm", "k1", "k2", "k3", "p1", "p2")


def camera_values(camera: Camera, names: tuple[str, ...]) -> np.ndarray:
    """The current values of camera parameters ``names`` (0 for a lens term the camera lacks)."""
    k = np.zeros(4)
    if camera.radial_k is not None:
        k[: len(camera.radial_k)] = camera.radial_k
    p = np.zeros(2) if camera.decentering_p is None else np.asarray(camera.decentering_p, float)
    table = {"focal_length_mm": camera.focal_length_mm, "principal_point_x_mm": camera.principal_point_mm[0],
             "principal_point_y_mm": camera.principal_point_mm[1], "k1": k[1], "k2": k[2], "k3": k[3],
             "p1": p[0], "p2": p[1]}
    return np.array([float(table[n]) for n in names])


def camera_with(camera: Camera, names: tuple[str, ...], values: np.ndarray) -> Camera:
    """A copy of ``camera`` with parameters ``names`` set to ``values``."""
    vals = dict(zip(names, (float(v) for v in values)))
    pp = np.array(camera.principal_point_mm, dtype=float)
    pp[0] = vals.get("principal_point_x_mm", pp[0])
    pp[1] = vals.get("principal_point_y_mm", pp[1])
    changes: dict = {"focal_length_mm": vals.get("focal_length_mm", camera.focal_length_mm),
                     "principal_point_mm": pp}
    if any(n in vals for n in ("k1", "k2", "k3")):
        k = np.zeros(4)
        if camera.radial_k is not None:
            k[: len(camera.radial_k)] = camera.radial_k
        for i in (1, 2, 3):
            k[i] = vals.get(f"k{i}", k[i])
        changes["radial_k"] = k
    if "p1" in vals or "p2" in vals:
        p = np.zeros(2) if camera.decentering_p is None else np.array(camera.decentering_p, float)
        changes["decentering_p"] = np.array([vals.get("p1", p[0]), vals.get("p2", p[1])])
    return dataclasses.replace(camera, **changes)


def _compose(outer, inner):
    """The 2×2 product outer · inner of component tuples (j00, j01, j10, j11); inner None: identity."""
    if inner is None:
        return outer
    a00, a01, a10, a11 = outer
    b00, b01, b10, b11 = inner
    return (a00 * b00 + a01 * b10, a00 * b01 + a01 * b11, a10 * b00 + a11 * b10, a10 * b01 + a11 * b11)


def _lens_components(camera: Camera, x: np.ndarray, y: np.ndarray, jacobian: bool):
    """``lens_jacobian`` on components: distorted x, y and (j00, j01, j10, j11) or None."""
    r2 = x * x + y * y
    if camera.radial_k is not None:
        k = np.zeros(4)
        k[: len(camera.radial_k)] = camera.radial_k
        rho = k[0] + r2 * (k[1] + r2 * (k[2] + r2 * k[3]))
        g = (2 * k[1] + r2 * (4 * k[2] + r2 * 6 * k[3])) if jacobian else None
    elif camera.radial_radius_mm is not None:
        xy = np.column_stack([x, y])
        _, jl = lens_jacobian(dataclasses.replace(camera, decentering_p=None), xy)
        r = np.sqrt(r2)
        spline = _table_spline(camera)
        d = spline(r) / 1000.0
        rho = np.divide(d, r, out=np.zeros_like(r), where=r > 1e-6)
        rho = np.where(r > 1e-6, rho, spline(r, 1) / 1000.0)
        g = None
    else:
        rho = np.zeros_like(x)
        g = np.zeros_like(x) if jacobian else None
    one = 1.0 + rho
    xo, yo = x * one, y * one
    j = None
    if jacobian:
        if g is None:  # the table: from lens_jacobian
            j = (jl[:, 0, 0].copy(), jl[:, 0, 1].copy(), jl[:, 1, 0].copy(), jl[:, 1, 1].copy())
        else:
            gxy = g * x * y
            j = (one + g * x * x, gxy, gxy.copy(), one + g * y * y)
    if camera.decentering_p is not None:
        p1, p2 = camera.decentering_p
        xo = xo + p1 * (r2 + 2 * x * x) + 2 * p2 * x * y  # dx = p1 (r² + 2x²) + 2 p2 x y
        yo = yo + p2 * (r2 + 2 * y * y) + 2 * p1 * x * y  # dy = p2 (r² + 2y²) + 2 p1 x y
        if j is not None:  # with the jacobian
            cross = 2 * p1 * y + 2 * p2 * x
            j = (j[0] + 6 * p1 * x + 2 * p2 * y, j[1] + cross, j[2] + cross, j[3] + 6 * p2 * y + 2 * p1 * x)
    return xo, yo, j


def _inverse_interior(io: InteriorOrientation, xy_mm: np.ndarray) -> np.ndarray:
    """Fiducial mm → comparator units: the affine/similarity inverted exactly, a projective
    by Newton iteration from its affine part."""
    xy_mm = np.asarray(xy_mm, dtype=float).reshape(-1, 2)
    p = io.params
    if io.model in ("affine", "similarity"):
        zero = io_transform(p, io.model, np.zeros((1, 2)))[0]
        ex = io_transform(p, io.model, np.array([[1.0, 0.0]]))[0] - zero
        ey = io_transform(p, io.model, np.array([[0.0, 1.0]]))[0] - zero
        det = ex[0] * ey[1] - ey[0] * ex[1]
        inv = np.array([[ey[1], -ey[0]], [-ex[1], ex[0]]]) / det  # the 2 × 2 [ex ey] inverted in closed form
        d = xy_mm - zero  # (no LAPACK call per point set: its many right-hand sides wake BLAS's threads)
        c = np.column_stack([inv[0, 0] * d[:, 0] + inv[0, 1] * d[:, 1], inv[1, 0] * d[:, 0] + inv[1, 1] * d[:, 1]])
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
