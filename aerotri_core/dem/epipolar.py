"""Epipolar resampling of a stereo model through the solved orientation and the solver's image chain.

Both photos are looked at through one rotation, the **rectified frame** (the normal case of
stereophotogrammetry; Fusiello, Trucco & Verri 2000, "A compact algorithm for rectification of
stereo pairs", Machine Vision and Applications 12): its x axis along the base C_R − C_L, its y
axis perpendicular to the base and to the mean of the two cameras' z axes, its z axis
completing them (near the vertical for aerial photos). A rectified pixel (u, v) of a photo is
the ray

    d = R_rectᵀ (x(u), y(v), −f),   x(u) = x0 + u·p,  y(v) = y0 − v·p

from that photo's centre (for the right photo x(u) = x0 − Δ + u·p), and its grey value is the
scan's at the measured position of that ray: ``PhotoGeometry.measured_from_local`` —
collinearity with the solved orientation, then the whole ``ImageModel`` (refraction, earth
curvature, lens distortion, principal point, the interior orientation into scan pixels). A
ground point then has the same row v in both rectified images, and its columns differ by the
disparity d = u_L − u_R; with the parallax P = Δ + d·p (mm) it lies at depth f·B/P
(``triangulation``).

The map rectified pixel → scan pixel is smooth (a rotation and the lens); it is computed exactly
on a lattice every ``LATTICE_PX`` rectified pixels and interpolated bilinearly in between (as
``gdalwarp -et``; the largest error at the lattice cells' centres is measured in
tests/core/test_dem.py and stays below 0.01 px). Images are resampled by windows (``tile``):
nothing of a scan is held beyond the window a tile needs, whatever the scan's size.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..geometry.frames import LocalFrame
from ..imaging.photo import PhotoGeometry
from ..raster import RasterReader, sample
from .masks import FormatMask
from .pairs import inside_polygon

LATTICE_PX = 16  # the exact map is computed every so many rectified pixels
REGION_GRID = 48  # format positions per side to find the overlap in the rectified plane
RAY_LENGTH_M = 1000.0  # any point on the ray gives the same image position
TILE_SLAB_ROWS = 256  # a block is resampled this many rows at a time (the memory of the resampling)


@dataclass(frozen=True)
class Rectification:
    """The epipolar geometry of one stereo model at one resolution (pixel ``pixel_mm``)."""

    left: PhotoGeometry
    right: PhotoGeometry
    r_rect: np.ndarray  # 3×3: rows are the rectified x (along the base), y, z axes in the local frame
    base_m: float
    focal_mm: float
    pixel_mm: float
    x0_mm: float  # x of the left edge of column 0 (left photo)
    y0_mm: float  # y of the top edge of row 0
    shift_mm: float  # Δ: the right photo's x(u) is the left's minus Δ
    width: int
    height: int
    d_lo: float  # the disparity range over the overlap (px at this resolution) for the terrain range
    d_hi: float

    def scaled(self, factor: float) -> Rectification:
        """The same geometry with pixels ``factor`` times as large (a pyramid level)."""
        return replace(self, pixel_mm=self.pixel_mm * factor, width=max(1, int(math.ceil(self.width / factor))),
                       height=max(1, int(math.ceil(self.height / factor))), d_lo=self.d_lo / factor,
                       d_hi=self.d_hi / factor)

    # ------------------------------------------------------------------ geometry
    def xy_mm(self, u: np.ndarray, v: np.ndarray, right: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Rectified image coordinates (mm) of continuous pixel positions (centres at i + 0.5)."""
        x = self.x0_mm + np.asarray(u, float) * self.pixel_mm - (self.shift_mm if right else 0.0)
        return x, self.y0_mm - np.asarray(v, float) * self.pixel_mm

    def directions(self, x_mm: np.ndarray, y_mm: np.ndarray) -> np.ndarray:
        """Local-frame directions (N×3) of rectified image points: R_rectᵀ (x, y, −f)."""
        q = np.column_stack([np.ravel(x_mm), np.ravel(y_mm), np.full(np.size(x_mm), -self.focal_mm)])
        return q @ self.r_rect

    def uv_of(self, local_xyz: np.ndarray, right: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Rectified pixel positions (u, v; continuous) of local-frame points (N×3) in the left
        (or right) rectified image: the inverse of ``directions`` from that photo's centre."""
        g = self.right if right else self.left
        q = (np.asarray(local_xyz, float).reshape(-1, 3) - np.asarray(g.oriented.centre_local, float)) @ self.r_rect.T
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = -self.focal_mm * q[:, 0] / q[:, 2], -self.focal_mm * q[:, 1] / q[:, 2]
        u = (x - self.x0_mm + (self.shift_mm if right else 0.0)) / self.pixel_mm
        return u, (self.y0_mm - y) / self.pixel_mm

    def scan_px(self, u: np.ndarray, v: np.ndarray, right: bool = False) -> np.ndarray:
        """Exact scan positions (N×2, measured px) of rectified pixel positions, through the image chain."""
        g = self.right if right else self.left
        x, y = self.xy_mm(u, v, right)
        d = self.directions(x, y)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        px, _ = g.measured_from_local(np.asarray(g.oriented.centre_local, float) + RAY_LENGTH_M * d)
        return px

    def scan_px_block(self, u0: int, v0: int, w: int, h: int, right: bool = False) -> np.ndarray:
        """Scan positions (h × w × 2) of the pixel centres of a block, exact on the lattice and
        bilinear in between."""
        ku, kv = _knots(u0, w), _knots(v0, h)
        gu, gv = np.meshgrid(ku, kv)
        px = self.scan_px(gu.ravel(), gv.ravel(), right).reshape(len(kv), len(ku), 2)
        wu = _hat(u0 + np.arange(w) + 0.5, ku)
        wv = _hat(v0 + np.arange(h) + 0.5, kv)
        out = np.empty((h, w, 2))
        for k in range(2):
            out[:, :, k] = wv @ px[:, :, k] @ wu.T
        return out

    # ------------------------------------------------------------------ images
    def tile(self, reader: RasterReader, mask: FormatMask, level: int, u0: int, v0: int, w: int, h: int,
             right: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """A block of the rectified image of one photo: grey values (h × w float32; several bands
        averaged) and where they are matchable (h × w bool). Read from the scan's overview
        ``level`` by windows, cubic convolution (``raster.sample``), ``TILE_SLAB_ROWS`` rows at a time."""
        grey = np.zeros((h, w), np.float32)
        valid = np.zeros((h, w), bool)
        for r0 in range(0, h, TILE_SLAB_ROWS):
            rh = min(TILE_SLAB_ROWS, h - r0)
            px = self.scan_px_block(u0, v0 + r0, w, rh, right).reshape(-1, 2)
            ok = mask.valid(px)
            g = np.zeros(len(px))
            if ok.any():
                vals, good = sample(reader, px[ok, 0], px[ok, 1], "cubic", level)
                idx = np.flatnonzero(ok)
                g[idx] = vals.mean(axis=0)
                ok[idx[~good]] = False
            grey[r0:r0 + rh] = g.reshape(rh, w)
            valid[r0:r0 + rh] = ok.reshape(rh, w)
        return grey, valid


def _knots(start: int, n: int, step: int = LATTICE_PX) -> np.ndarray:
    """Pixel-centre positions of the model-wide lattice (k·step + 0.5) bracketing [start, start + n):
    the same lattice whatever the block, so that blocks agree where they meet."""
    first = (start // step) * step
    last = -(-(start + n - 1) // step) * step
    k = np.arange(first, last + 1, step, dtype=float) + 0.5
    return k if len(k) > 1 else np.r_[k, k[0] + step]


def _hat(x: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Weights (len(x) × len(knots)) of linear interpolation between increasing knots."""
    k = np.clip(np.searchsorted(knots, x, side="right") - 1, 0, len(knots) - 2)
    t = (x - knots[k]) / (knots[k + 1] - knots[k])
    w = np.zeros((x.size, knots.size))
    w[np.arange(x.size), k] = 1 - t
    w[np.arange(x.size), k + 1] = t
    return w


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def rectified_frame(left: PhotoGeometry, right: PhotoGeometry) -> tuple[np.ndarray, float]:
    """R_rect (rows: x along the base, y, z) and the base length, m."""
    b = np.asarray(right.oriented.centre_local, float) - np.asarray(left.oriented.centre_local, float)
    base = float(np.linalg.norm(b))
    if base <= 0:
        raise InputError(f"model {left.photo}-{right.photo}: the two cameras are at the same place")
    x = b / base
    z_mean = left.r_image_from_local[2] + right.r_image_from_local[2]  # the cameras' z axes (looking along −z)
    y = np.cross(z_mean, x)
    if np.linalg.norm(y) < 1e-6:
        raise InputError(f"model {left.photo}-{right.photo}: the base points along the cameras' axes; "
                         "not a stereo model")
    y = _unit(y)
    z = np.cross(x, y)
    return np.vstack([x, y, z]), base


def _format_grid_px(mask: FormatMask, n: int = REGION_GRID) -> np.ndarray:
    (x0, y0), (x1, y1) = mask.lo_mm, mask.hi_mm
    gx, gy = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    return mask.model.measured_from_fiducial_mm(np.column_stack([gx.ravel(), gy.ravel()]))


def _plane_xy(r_rect: np.ndarray, f_mm: float, d: np.ndarray) -> np.ndarray:
    q = d @ r_rect.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.column_stack([-f_mm * q[:, 0] / q[:, 2], -f_mm * q[:, 1] / q[:, 2]])


def rectify(left: PhotoGeometry, right: PhotoGeometry, mask_left: FormatMask, mask_right: FormatMask,
            frame: LocalFrame, h_lo_m: float, h_hi_m: float, pixel_mm: float) -> Rectification:
    """The rectification of a model at the pixel ``pixel_mm``: the rectified frame, and the box of
    the left rectified image whose pixels can be seen by the right photo for a terrain between
    ``h_lo_m`` and ``h_hi_m`` (project CRS heights), with the disparity range that terrain makes."""
    r_rect, base = rectified_frame(left, right)
    f = 0.5 * (left.focal_mm + right.focal_mm)
    name = f"{left.photo}-{right.photo}"
    # the left format in the left rectified plane, and where its rays meet the lowest and highest terrain
    px_l = _format_grid_px(mask_left)
    d_l = left.rays_from_measured(px_l)
    if not (d_l @ r_rect[2] < 0).all():
        raise InputError(f"model {name}: the left photo looks above the rectified horizon; not a stereo model")
    xy_l = _plane_xy(r_rect, f, d_l)
    c_l = np.asarray(left.oriented.centre_local, float)
    par = []
    for h in (h_lo_m, h_hi_m):
        def level(e: np.ndarray, n: np.ndarray, h: float = h) -> np.ndarray:
            return np.full(np.shape(e), h)

        ground = left.local_on_surface(px_l, frame, level, h)
        z = -((ground - c_l) @ r_rect[2])
        with np.errstate(divide="ignore", invalid="ignore"):
            par.append(f * base / z)  # P = f B / Z
    p_lo, p_hi = np.minimum(par[0], par[1]), np.maximum(par[0], par[1])
    # the right format in its own rectified plane (same rotation: directions only)
    edge_r = _plane_xy(r_rect, f, right.rays_from_measured(mask_right.model.measured_from_fiducial_mm(
        mask_right.edge_mm())))
    if not np.isfinite(edge_r).all():
        raise InputError(f"model {name}: the right photo looks above the rectified horizon; not a stereo model")
    seen = np.zeros(len(xy_l), bool)
    finite = np.isfinite(p_lo) & np.isfinite(p_hi)
    for t in np.linspace(0.0, 1.0, 9):
        p = p_lo + t * (p_hi - p_lo)
        seen |= finite & inside_polygon(edge_r, xy_l[:, 0] - np.where(finite, p, 0.0), xy_l[:, 1])
    if seen.sum() < 4:
        raise InputError(f"model {name}: the photos {left.photo} and {right.photo} do not overlap on the ground "
                         f"between {h_lo_m:.1f} and {h_hi_m:.1f} m; give pairs of overlapping photos (--models)")
    # the overlap's box, one grid step larger (clipped to the left format's box)
    xs, ys = xy_l[seen, 0], xy_l[seen, 1]
    step = 1.5 * max(np.ptp(xy_l[:, 0]), np.ptp(xy_l[:, 1])) / (REGION_GRID - 1)
    x_lo, x_hi = max(xs.min() - step, xy_l[:, 0].min()), min(xs.max() + step, xy_l[:, 0].max())
    y_lo, y_hi = max(ys.min() - step, xy_l[:, 1].min()), min(ys.max() + step, xy_l[:, 1].max())
    mid = 0.5 * (p_lo[seen] + p_hi[seen])
    shift = float(np.median(mid))
    d_lo = float((p_lo[seen].min() - shift) / pixel_mm)
    d_hi = float((p_hi[seen].max() - shift) / pixel_mm)
    width = int(math.ceil((x_hi - x_lo) / pixel_mm))
    height = int(math.ceil((y_hi - y_lo) / pixel_mm))
    return Rectification(left, right, r_rect, base, f, pixel_mm, float(x_lo), float(y_hi), shift, width, height,
                         d_lo, d_hi)
