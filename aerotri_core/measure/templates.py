"""Fiducial-mark templates: built-in shapes drawn at the scan's resolution, or a mark taken from a scan.

Built-in styles (the shapes of ``simulation.render``, drawn independently here):

* ``cross`` — two bars ``size_mm`` long, ``line_mm`` wide;
* ``dot`` — a disc of diameter ``size_mm / 2``;
* ``cross_in_circle`` — the cross in a ring of diameter ``0.8 · size_mm``;
* ``notch`` — a 60° V of depth ``size_mm / 2`` with its apex at the mark, opening away from the
  format centre (so each mark's template depends on where it lies on the scan).

Templates are drawn anti-aliased (8 × 8 samples per pixel), bright on a dark ground; the
correlation is by NCC, so only the shape matters, and ``polarity`` ("auto") lets the search
accept the negative too. A mark taken from a scan (``template_from_scan``) is a square patch
around the clicked position, re-centred on its point of symmetry (the patch correlated with
itself turned by 180°: the symmetry centre lies half the shift away), so a click a pixel off
does not move every mark of every photo by that pixel.

Orientations: a scan's orientation is "0", "90", "180", "270" (the film turned counter-
clockwise on the scanner), with "m" for mirrored (emulsion down: flipped left–right first),
as in ``simulation.render``. :func:`film_to_scan_linear` is the unit-scale linear part of
fiducial mm → scan px for an orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

STYLES = ("cross", "dot", "cross_in_circle", "notch")
ORIENTATIONS = ("0", "90", "180", "270", "0m", "90m", "180m", "270m")
SUPERSAMPLE = 8


def film_to_scan_linear(orientation: str) -> np.ndarray:
    """The 2×2 linear map fiducial mm (x right, y up) → scan px directions (col right, row down)
    at unit scale for an orientation: row flip · turn · mirror."""
    if orientation not in ORIENTATIONS:
        raise InputError(f"scan orientation must be one of {', '.join(ORIENTATIONS)}, got {orientation!r}")
    theta = math.radians(float(orientation.rstrip("m")))
    c, s = round(math.cos(theta)), round(math.sin(theta))
    turn = np.array([[c, -s], [s, c]], float)
    flip = np.diag([-1.0, 1.0]) if orientation.endswith("m") else np.eye(2)
    return np.diag([1.0, -1.0]) @ turn @ flip


@dataclass
class Template:
    """A template image (h × w float, h = w), its matched point at ``centre`` (template pixels,
    corner origin; w/2, h/2 for the built-in ones), and what it is."""

    name: str
    image: np.ndarray
    centre: tuple[float, float]
    orientation: str = "0"  # the orientation of the scan it was taken from (built-in: drawn per scan)
    builtin: bool = False

    def oriented(self, target: str) -> Template:
        """The template as it appears on a scan of orientation ``target`` (exact: quarter turns and flips)."""
        if self.builtin or target == self.orientation:
            return self
        m = film_to_scan_linear(target) @ np.linalg.inv(film_to_scan_linear(self.orientation))
        h, w = self.image.shape
        yy, xx = np.mgrid[0:h, 0:w]
        d = np.stack([xx + 0.5 - w / 2.0, yy + 0.5 - h / 2.0])
        src = np.tensordot(np.linalg.inv(m), d, axes=1)
        jj = np.rint(src[0] + w / 2.0 - 0.5).astype(int)
        ii = np.rint(src[1] + h / 2.0 - 0.5).astype(int)
        img = self.image[np.clip(ii, 0, h - 1), np.clip(jj, 0, w - 1)]
        c = m @ (np.array(self.centre) - [w / 2.0, h / 2.0]) + [w / 2.0, h / 2.0]
        return Template(self.name, img, (float(c[0]), float(c[1])), target, False)


def _coverage(dx: np.ndarray, dy: np.ndarray, style: str, size_px: float, line_px: float,
              outward: np.ndarray) -> np.ndarray:
    """1 inside the mark, 0 outside, at offsets (dx, dy) in scan px from the mark position."""
    half, hw = size_px / 2.0, line_px / 2.0
    if style in ("cross", "cross_in_circle"):
        inside = ((np.abs(dx) <= half) & (np.abs(dy) <= hw)) | ((np.abs(dy) <= half) & (np.abs(dx) <= hw))
        if style == "cross_in_circle":
            inside |= np.abs(np.hypot(dx, dy) - 0.4 * size_px) <= hw
        return inside.astype(float)
    if style == "dot":
        return (np.hypot(dx, dy) <= size_px / 4.0).astype(float)
    if style == "notch":
        a = dx * outward[0] + dy * outward[1]  # along the opening
        b = -dx * outward[1] + dy * outward[0]
        s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
        return ((np.abs(b) * c - a * s <= 0) & (a <= half)).astype(float)
    raise InputError(f"fiducial template must be one of {', '.join(STYLES)} or an image file, got {style!r}")


def builtin_template(style: str, size_mm: float, line_mm: float, pixel_mm: float,
                     outward_px: tuple[float, float] = (1.0, 0.0), margin_px: int = 3) -> Template:
    """A built-in mark drawn at ``pixel_mm`` per scan pixel (the level's pixel for an overview).

    :param outward_px: for ``notch``: the direction (col, row) away from the format centre on the scan.
    """
    if style not in STYLES:
        raise InputError(f"fiducial template must be one of {', '.join(STYLES)} or an image file, got {style!r}")
    if not (size_mm > 0 and line_mm > 0 and pixel_mm > 0):
        raise InputError("fiducial template: mark size, line width and pixel size must be positive")
    size_px = size_mm / pixel_mm
    line_px = line_mm / pixel_mm  # the true width: the drawing is area-averaged per pixel
    extent = size_px * (0.5 if style != "notch" else 0.5) + line_px
    n = 2 * int(math.ceil(extent + margin_px))
    o = np.asarray(outward_px, float)
    o = o / (np.hypot(*o) or 1.0)
    sub = (np.arange(n * SUPERSAMPLE) + 0.5) / SUPERSAMPLE - n / 2.0
    dx, dy = np.meshgrid(sub, sub)
    cov = _coverage(dx, dy, style, size_px, line_px, o)
    img = cov.reshape(n, SUPERSAMPLE, n, SUPERSAMPLE).mean(axis=(1, 3))
    return Template(style, img, (n / 2.0, n / 2.0), "0", True)


def _symmetry_centre(img: np.ndarray) -> tuple[float, float]:
    """The point of 180° symmetry of a patch, as an offset (dx, dy) from its centre (px): the
    cross-correlation of the patch with itself turned by 180° peaks at twice the offset."""
    a = img - img.mean()
    b = a[::-1, ::-1]
    fa, fb = np.fft.rfft2(a, s=(2 * a.shape[0], 2 * a.shape[1])), np.fft.rfft2(b, s=(2 * a.shape[0], 2 * a.shape[1]))
    cc = np.fft.irfft2(fa * np.conj(fb), s=(2 * a.shape[0], 2 * a.shape[1]))
    cc = np.fft.fftshift(cc)
    r, c = np.unravel_index(np.argmax(cc), cc.shape)
    # parabolic sub-pixel
    def vertex(m, z, p):
        den = m - 2 * z + p
        return 0.0 if den >= 0 else 0.5 * (m - p) / den

    dc = vertex(cc[r, c - 1], cc[r, c], cc[r, c + 1]) if 0 < c < cc.shape[1] - 1 else 0.0
    dr = vertex(cc[r - 1, c], cc[r, c], cc[r + 1, c]) if 0 < r < cc.shape[0] - 1 else 0.0
    sx = (c + dc - cc.shape[1] / 2.0)
    sy = (r + dr - cc.shape[0] / 2.0)
    return sx / 2.0, sy / 2.0


def template_from_image(image: np.ndarray, name: str = "image", orientation: str = "0",
                        symmetric: bool = True) -> Template:
    """A template from a small image of one mark (e.g. a file the user cut out), centred on the
    image centre, or on the mark's point of symmetry with ``symmetric``."""
    img = np.asarray(image, float)
    if img.ndim == 3:
        img = img.mean(axis=0)
    n = min(img.shape)
    if n < 7:
        raise InputError(f"fiducial template {name}: the image is {img.shape[1]} × {img.shape[0]} px; 7 × 7 at least")
    r0, c0 = (img.shape[0] - n) // 2, (img.shape[1] - n) // 2
    img = img[r0:r0 + n, c0:c0 + n]
    if float(img.std()) == 0.0:
        raise InputError(f"fiducial template {name}: the image is uniform; it shows no mark")
    centre = (n / 2.0, n / 2.0)
    if symmetric:
        dx, dy = _symmetry_centre(img)
        if abs(dx) < n / 4 and abs(dy) < n / 4:
            centre = (n / 2.0 + dx, n / 2.0 + dy)
    return Template(name, img, centre, orientation, False)


def template_from_scan(reader, x_px: float, y_px: float, size_px: int, orientation: str = "0",
                       symmetric: bool = True) -> Template:
    """The mark a user clicked at (x_px, y_px) on a scan (a ``raster.RasterReader``): a square
    patch of ``size_px`` around it, re-centred on its symmetry point with ``symmetric``."""
    n = int(size_px) | 1
    c0, r0 = int(math.floor(x_px)) - n // 2, int(math.floor(y_px)) - n // 2
    data, valid = reader.read(c0, r0, n, n)
    if not valid.all():
        raise InputError(f"fiducial template: the clicked mark at ({x_px:g}, {y_px:g}) is too close to the "
                         f"edge of {reader.path.name}")
    img = data.astype(float).mean(axis=0)
    t = template_from_image(img, f"{reader.path.name}@{x_px:g},{y_px:g}", orientation, symmetric=False)
    # the click, in template pixels
    centre = (x_px - c0, y_px - r0)
    if symmetric:
        dx, dy = _symmetry_centre(img)
        if abs(dx) < n / 4 and abs(dy) < n / 4:
            centre = (n / 2.0 + dx, n / 2.0 + dy)
    return Template(t.name, t.image, centre, orientation, False)
