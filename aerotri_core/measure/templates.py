"""Fiducial-mark templates: built-in shapes drawn at a level's pixel, or a mark taken from a scan.

**Built-in shapes** (:class:`~aerotri_core.project.MarkShape`, the camera's ``[camera.fiducial_mark]``,
docs/format.md §2.3), with the dimensions of the certificate, on the film:

* ``cross`` — two bars ``arm_mm`` long (tip to tip), ``line_mm`` wide;
* ``cross_in_circle`` — the cross inside a ring of diameter ``ring_diameter_mm`` (its centre
  line), both ``line_mm`` wide (the ring ``ring_line_mm`` where given);
* ``dot`` — a disc of ``diameter_mm``;
* ``ring`` — a ring of ``ring_diameter_mm``, ``line_mm`` wide;
* ``v_notch`` — a V cut into the format edge: its apex (the mark's point) ``depth_mm`` inside the
  edge, ``width_mm`` wide at the edge, opening away from the format centre; the frame beyond the
  edge has the notch's grey;
* ``square_notch`` — a rectangle ``width_mm`` wide cut ``depth_mm`` deep into the format edge; the
  mark's point is the middle of its inner side.

The command line's styles (``--template cross|dot|cross_in_circle|notch`` with ``--mark-size-mm S``
and ``--line-mm L``, :func:`legacy_shape`) keep their proportions: a cross S long, the ring of
``cross_in_circle`` 0.8 S across, a dot S/2 across, ``notch`` a 60° V S/2 deep without the frame
(the shape ``simulate --render`` draws).

Templates are drawn by their signed distance, anti-aliased over 4 × 4 samples per pixel, the
mark 1 on a ground of 0, with a **mask**: the mark and a margin around it (:data:`MASK_MARGIN_PX`
level pixels, at least a line width), so that what lies beyond — picture content, the frame —
does not count in the correlation (masked NCC, ``matching_backend.Backend.ncc``).

**Marks taken from a scan** (``template_from_scan``: a clicked mark; ``learn``: a mark learned
from the scans) are square patches around the mark, re-centred on their point of symmetry when
they have one (the patch correlated with itself turned by 180°: the symmetry centre lies half
the shift away), so that a click a pixel off does not move every mark by that pixel. A template
follows either the scan's **orientation** (``outward_px`` None: the mark looks the same at every
place, e.g. a cross; turned and mirrored with the scan) or the mark's **outward direction** on the
scan (``outward_px``, the direction from the format centre to the mark where it was taken: a notch
taken on the left side is turned by quarter turns for the marks on the other sides).

Orientations: a scan's orientation is "0", "90", "180", "270" (the film turned counter-
clockwise on the scanner), with "m" for mirrored (emulsion down: flipped left–right first),
as in ``simulation.render``. :func:`film_to_scan_linear` is the unit-scale linear part of
fiducial mm → scan px for an orientation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..project.model import MARK_DIMENSIONS, MarkShape

STYLES = ("cross", "dot", "cross_in_circle", "notch")  # the command line's --template styles
ORIENTATIONS = ("0", "90", "180", "270", "0m", "90m", "180m", "270m")
SUPERSAMPLE = 4  # samples per pixel and axis of the anti-aliasing: edges placed to 1/16 px and better
MASK_MARGIN_PX = 2.0  # the mask reaches this far beyond the mark: its edges and a little ground, no more
SYMMETRY_MIN = 0.5  # a patch whose 180° turn correlates less than this with it has no centre of symmetry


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


def quarter_turn(src: tuple[float, float] | np.ndarray, dst: tuple[float, float] | np.ndarray) -> np.ndarray:
    """The quarter turn (2×2 integer matrix on scan px directions) nearest to turning ``src`` onto ``dst``."""
    a = math.atan2(float(dst[1]), float(dst[0])) - math.atan2(float(src[1]), float(src[0]))
    k = int(round(a / (math.pi / 2))) % 4
    c, s = round(math.cos(k * math.pi / 2)), round(math.sin(k * math.pi / 2))
    return np.array([[c, -s], [s, c]], float)


@dataclass
class Template:
    """A template image (h × w float, h = w), its matched point at ``centre`` (template pixels,
    corner origin), and what it is.

    ``mask`` (h × w bool, None: all) is where the template counts in the correlation.
    ``outward_px`` (None: the template follows the scan's orientation) is the mark's outward
    direction on the scan it shows; ``pixel_mm`` the film length of a template pixel where known.
    """

    name: str
    image: np.ndarray
    centre: tuple[float, float]
    orientation: str = "0"  # the orientation of the scan it was taken from (built-in: drawn per scan)
    builtin: bool = False
    mask: np.ndarray | None = None
    outward_px: tuple[float, float] | None = None
    pixel_mm: float = math.nan

    def _mapped(self, m: np.ndarray, orientation: str, outward: tuple[float, float] | None) -> Template:
        """The template with its offsets from the centre of the square mapped by the integer matrix m."""
        h, w = self.image.shape
        yy, xx = np.mgrid[0:h, 0:w]
        d = np.stack([xx + 0.5 - w / 2.0, yy + 0.5 - h / 2.0])
        src = np.tensordot(np.linalg.inv(m), d, axes=1)
        jj = np.clip(np.rint(src[0] + w / 2.0 - 0.5).astype(int), 0, w - 1)
        ii = np.clip(np.rint(src[1] + h / 2.0 - 0.5).astype(int), 0, h - 1)
        c = m @ (np.array(self.centre) - [w / 2.0, h / 2.0]) + [w / 2.0, h / 2.0]
        mask = None if self.mask is None else self.mask[ii, jj]
        return Template(self.name, self.image[ii, jj], (float(c[0]), float(c[1])), orientation, False, mask,
                        outward, self.pixel_mm)

    def oriented(self, target: str) -> Template:
        """The template as it appears on a scan of orientation ``target`` (exact: quarter turns and flips)."""
        if self.builtin or target == self.orientation:
            return self
        m = film_to_scan_linear(target) @ np.linalg.inv(film_to_scan_linear(self.orientation))
        return self._mapped(m, target, None)

    def for_mark(self, orientation: str, outward_px: np.ndarray) -> Template:
        """The template for a mark whose outward direction on a scan of ``orientation`` is ``outward_px``."""
        if self.builtin:
            return self
        if self.outward_px is None:
            return self.oriented(orientation)
        m = quarter_turn(self.outward_px, outward_px)
        if np.allclose(m, np.eye(2)):
            return self
        return self._mapped(m, orientation, (float(outward_px[0]), float(outward_px[1])))

    def reduced(self, factor: int) -> Template:
        """The template on an overview level ``factor`` times coarser (block averages, exact for the
        overviews GDAL averages; the centre scales with the corner-origin pixels)."""
        f = int(factor)
        if f <= 1:
            return self
        h, w = self.image.shape
        n = int(math.ceil(max(h, w) / f)) * f
        img = np.full((n, n), float(self.image.mean()))
        img[:h, :w] = self.image
        small = img.reshape(n // f, f, n // f, f).mean(axis=(1, 3))
        mask = None
        if self.mask is not None:
            m = np.zeros((n, n), bool)
            m[:h, :w] = self.mask
            mask = m.reshape(n // f, f, n // f, f).mean(axis=(1, 3)) > 0.5
        return Template(self.name, small, (self.centre[0] / f, self.centre[1] / f), self.orientation, self.builtin,
                        mask, self.outward_px, self.pixel_mm * f)


# ---------------------------------------------------------------- built-in shapes


def legacy_shape(style: str, size_mm: float, line_mm: float) -> MarkShape:
    """The command line's style with ``--mark-size-mm`` and ``--line-mm`` as a shape (module docstring)."""
    if style not in STYLES:
        raise InputError(f"fiducial template must be one of {', '.join(STYLES)} or an image file, got {style!r}")
    if not (size_mm > 0 and line_mm > 0):
        raise InputError("fiducial template: mark size and line width must be positive")
    if style == "cross":
        return MarkShape("cross", arm_mm=size_mm, line_mm=line_mm)
    if style == "cross_in_circle":
        return MarkShape("cross_in_circle", arm_mm=size_mm, line_mm=line_mm, ring_diameter_mm=0.8 * size_mm)
    if style == "dot":
        return MarkShape("dot", diameter_mm=size_mm / 2.0)
    # a 60° V, S/2 deep, without the frame (``notch`` is not a shape of the project file)
    return MarkShape("notch", depth_mm=size_mm / 2.0, width_mm=size_mm * math.tan(math.radians(30.0)))


def check_shape(shape: MarkShape) -> None:
    """The dimensions a built-in shape needs are positive numbers (the project reader checks its own)."""
    need = MARK_DIMENSIONS.get(shape.shape, ("depth_mm", "width_mm") if shape.shape == "notch" else None)
    if need is None or shape.shape in ("image", "learn"):
        raise InputError(f"fiducial mark: {shape.shape!r} is not a built-in shape")
    for key in need:
        v = getattr(shape, key)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InputError(f"fiducial mark {shape.shape}: {key} must be a positive number (mm), got {v!r}")


def extent_mm(shape: MarkShape) -> float:
    """The radius of the disc around the mark's point that holds the mark (mm)."""
    s = shape.shape
    if s == "cross":
        return 0.5 * math.hypot(shape.arm_mm, shape.line_mm)
    if s == "cross_in_circle":
        ring_line = shape.ring_line_mm if math.isfinite(shape.ring_line_mm) else shape.line_mm
        return max(0.5 * math.hypot(shape.arm_mm, shape.line_mm), 0.5 * (shape.ring_diameter_mm + ring_line))
    if s == "dot":
        return 0.5 * shape.diameter_mm
    if s == "ring":
        return 0.5 * (shape.ring_diameter_mm + shape.line_mm)
    if s in ("v_notch", "notch"):
        return math.hypot(shape.depth_mm, 0.5 * shape.width_mm)
    if s == "square_notch":
        return math.hypot(shape.depth_mm, 0.5 * shape.width_mm)
    raise InputError(f"fiducial mark: {s!r} is not a built-in shape")


def finest_mm(shape: MarkShape) -> float:
    """The mark's thinnest feature (mm): what a coarse level must still show as a pixel."""
    s = shape.shape
    if s in ("cross", "cross_in_circle", "ring"):
        return shape.line_mm
    if s == "dot":
        return shape.diameter_mm
    return 0.5 * min(shape.depth_mm, shape.width_mm)


def signed_distance_mm(shape: MarkShape, dx: np.ndarray, dy: np.ndarray, outward: np.ndarray) -> np.ndarray:
    """Signed distance (mm, negative inside) to the mark, at offsets (dx, dy) from its point in a frame
    whose second axis is the first turned counter-clockwise; ``outward``: the unit direction away
    from the format centre in that frame (the notches open that way)."""
    s = shape.shape
    if s in ("cross", "cross_in_circle"):
        half, hw = shape.arm_mm / 2.0, shape.line_mm / 2.0
        bar_h = np.maximum(np.abs(dx) - half, np.abs(dy) - hw)
        bar_v = np.maximum(np.abs(dy) - half, np.abs(dx) - hw)
        sd = np.minimum(bar_h, bar_v)
        if s == "cross_in_circle":
            ring_hw = (shape.ring_line_mm if math.isfinite(shape.ring_line_mm) else shape.line_mm) / 2.0
            sd = np.minimum(sd, np.abs(np.hypot(dx, dy) - shape.ring_diameter_mm / 2.0) - ring_hw)
        return sd
    if s == "dot":
        return np.hypot(dx, dy) - shape.diameter_mm / 2.0
    if s == "ring":
        return np.abs(np.hypot(dx, dy) - shape.ring_diameter_mm / 2.0) - shape.line_mm / 2.0
    a = dx * outward[0] + dy * outward[1]  # along the outward direction, from the mark's point
    b = -dx * outward[1] + dy * outward[0]  # across
    if s in ("v_notch", "notch"):
        half_angle = math.atan2(0.5 * shape.width_mm, shape.depth_mm)
        sn, cs = math.sin(half_angle), math.cos(half_angle)
        v = np.maximum(np.abs(b) * cs - a * sn, a - shape.depth_mm)  # the V up to the edge
        if s == "notch":
            return v
        return np.minimum(v, shape.depth_mm - a)  # and the frame beyond the edge
    if s == "square_notch":
        box = np.maximum(np.maximum(-a, a - shape.depth_mm), np.abs(b) - 0.5 * shape.width_mm)
        return np.minimum(box, shape.depth_mm - a)
    raise InputError(f"fiducial mark: {s!r} is not a built-in shape")


def draw_shape(shape: MarkShape, pixel_mm: float, outward_px: tuple[float, float] | np.ndarray = (1.0, 0.0),
               margin_px: float = MASK_MARGIN_PX) -> Template:
    """A built-in shape drawn at ``pixel_mm`` per pixel (the level's pixel for an overview), in scan
    px axes (col right, row down), with its mask.

    :param outward_px: the direction (col, row) away from the format centre on the scan (notches).
    """
    check_shape(shape)
    if not pixel_mm > 0:
        raise InputError(f"fiducial template: the pixel must be positive, got {pixel_mm}")
    o = np.asarray(outward_px, float)
    o = o / (np.hypot(*o) or 1.0)
    margin_mm = max(margin_px * pixel_mm, finest_mm(shape) if shape.shape in ("cross", "cross_in_circle", "ring")
                    else 0.0)
    reach_mm = extent_mm(shape) + margin_mm
    if shape.shape in ("v_notch", "square_notch"):
        reach_mm = max(reach_mm, shape.depth_mm + 2 * margin_mm)  # the format edge inside the square
    n = 2 * int(math.ceil(reach_mm / pixel_mm + 1))
    sub = ((np.arange(n * SUPERSAMPLE) + 0.5) / SUPERSAMPLE - n / 2.0) * pixel_mm
    dx, dy = np.meshgrid(sub, sub)  # scan axes: dx along the columns, dy down the rows
    # the shape's frame: x = dx, y = −dy (counter-clockwise second axis), outward likewise
    sd = signed_distance_mm(shape, dx, -dy, np.array([o[0], -o[1]]))
    cov = np.clip(0.5 - sd / (pixel_mm / SUPERSAMPLE), 0.0, 1.0)
    img = cov.reshape(n, SUPERSAMPLE, n, SUPERSAMPLE).mean(axis=(1, 3))
    near = (sd <= margin_mm).reshape(n, SUPERSAMPLE, n, SUPERSAMPLE).any(axis=(1, 3))
    return Template(shape.shape, img, (n / 2.0, n / 2.0), "0", True, near, None, pixel_mm)


def builtin_template(style: str, size_mm: float, line_mm: float, pixel_mm: float,
                     outward_px: tuple[float, float] = (1.0, 0.0), margin_px: int = 3) -> Template:
    """A command-line style (``cross``, ``dot``, ``cross_in_circle``, ``notch``) of size ``size_mm`` and
    line width ``line_mm`` drawn at ``pixel_mm`` per scan pixel.

    :param outward_px: for ``notch``: the direction (col, row) away from the format centre on the scan.
    """
    if not pixel_mm > 0:
        raise InputError("fiducial template: mark size, line width and pixel size must be positive")
    t = draw_shape(legacy_shape(style, size_mm, line_mm), pixel_mm, outward_px, margin_px)
    return replace(t, name=style)


# ---------------------------------------------------------------- marks taken from a scan


def symmetry_centre(img: np.ndarray) -> tuple[float, float, float]:
    """The point of 180° symmetry of a patch as an offset (dx, dy) from its centre (px), and how
    symmetric the patch is (the normalised correlation of the patch with itself turned by 180°
    at that point; 1: perfectly). The cross-correlation peaks at twice the offset."""
    a = img - img.mean()
    b = a[::-1, ::-1]
    shape = (2 * a.shape[0], 2 * a.shape[1])
    fa, fb = np.fft.rfft2(a, s=shape), np.fft.rfft2(b, s=shape)
    cc = np.fft.fftshift(np.fft.irfft2(fa * np.conj(fb), s=shape))
    r, c = np.unravel_index(np.argmax(cc), cc.shape)
    norm = float((a * a).sum()) or 1.0

    def vertex(m, z, p):
        den = m - 2 * z + p
        return 0.0 if den >= 0 else 0.5 * (m - p) / den

    dc = vertex(cc[r, c - 1], cc[r, c], cc[r, c + 1]) if 0 < c < cc.shape[1] - 1 else 0.0
    dr = vertex(cc[r - 1, c], cc[r, c], cc[r + 1, c]) if 0 < r < cc.shape[0] - 1 else 0.0
    sx = (c + dc - cc.shape[1] / 2.0)
    sy = (r + dr - cc.shape[0] / 2.0)
    return sx / 2.0, sy / 2.0, float(cc[r, c]) / norm


def symmetric_point(img: np.ndarray, centre: tuple[float, float]) -> tuple[tuple[float, float], bool]:
    """The symmetry centre of a patch where it has one (near its middle), else ``centre``; and whether it has."""
    return _recentred(img, centre)


def _recentred(img: np.ndarray, centre: tuple[float, float]) -> tuple[tuple[float, float], bool]:
    """The symmetry centre of a patch where it has one (near its middle), else ``centre``."""
    n = img.shape[0]
    dx, dy, how = symmetry_centre(img)
    if how >= SYMMETRY_MIN and abs(dx) < n / 4 and abs(dy) < n / 4:
        return (n / 2.0 + dx, n / 2.0 + dy), True
    return centre, False


def template_from_image(image: np.ndarray, name: str = "image", orientation: str = "0",
                        symmetric: bool = True, outward_px: tuple[float, float] | None = None) -> Template:
    """A template from a small image of one mark (e.g. a file the user cut out), centred on the
    image centre, or on the mark's point of symmetry with ``symmetric`` (where it has one)."""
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
        centre, _ = _recentred(img, centre)
    return Template(name, img, centre, orientation, False, None, outward_px)


def template_from_scan(reader, x_px: float, y_px: float, size_px: int, orientation: str = "0",
                       symmetric: bool = True, outward_px: tuple[float, float] | None = None,
                       level: int = 0) -> Template:
    """The mark a user clicked at (x_px, y_px) on a scan (a ``raster.RasterReader``): a square
    patch of ``size_px`` around it, re-centred on its symmetry point with ``symmetric`` (where it
    has one; a mark without, e.g. a notch, keeps the click as its point).

    :param outward_px: the mark's outward direction on this scan (from the format centre to the
        mark): the template is then turned for marks facing another way; None: it follows the
        scan's ``orientation`` only (alike at every place).
    :param level: the overview level to cut from (x_px, y_px and size_px stay full-resolution).
    """
    f = reader.level_factor(level)[0] if level else 1.0
    n = int(max(7, round(size_px / f))) | 1
    xl, yl = x_px / f, y_px / f
    c0, r0 = int(math.floor(xl)) - n // 2, int(math.floor(yl)) - n // 2
    data, valid = reader.read(c0, r0, n, n, level)
    if not valid.all():
        raise InputError(f"fiducial template: the clicked mark at ({x_px:g}, {y_px:g}) is too close to the "
                         f"edge of {reader.path.name}")
    img = data.astype(float).mean(axis=0)
    t = template_from_image(img, f"{reader.path.name}@{x_px:g},{y_px:g}", orientation, symmetric=False)
    centre = (xl - c0, yl - r0)  # the click, in template pixels
    if symmetric:
        centre, _ = _recentred(img, centre)
    return Template(t.name, t.image, centre, orientation, False, None, outward_px)
