"""How each fiducial mark of a camera looks on a scan: its kind (group), its template at a level.

A :class:`MarkLook` is one kind of mark: a built-in shape (``templates.draw_shape``, drawn at each
level's pixel for the mark's outward direction) or an image (a file, a clicked or a learned mark;
reduced to a level by exact block averages and turned for the mark). Marks of one kind share a
look: by default the **corner** marks (those near a diagonal of the layout) and the **side**
marks (near an axis) are two kinds — real cameras often have different marks there (Wild RC-8:
crosses in the corners, crosshairs at the sides) — and the groups of ``[camera.fiducial_mark]``
name their own.

The levels a look is searched on (the "coarse" and the "fine" level) follow from its size and its
thinnest feature on the scan (:meth:`MarkLook.coarse_factor`, :meth:`MarkLook.fine_factor`):
coarse enough that the search is cheap, fine enough that a line still shows as a pixel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..project import Camera
from ..project.model import MarkShape
from .templates import Template, draw_shape, extent_mm, finest_mm

COARSE_MARK_PX = 16.0  # the mark's least size across on the coarse level: enough to tell it from clutter
MIN_FEATURE_PX = 1.0  # a line thinner than a level pixel fades into its neighbours: keep it ≥ 1 px
FINE_MAX_PX = 160.0  # refinement works on a level where the mark is at most this across (LSM cost ∝ px²)…
FINE_MIN_FEATURE_PX = 2.0  # …and its lines are at least 2 px wide (LSM needs their gradients)
IMAGE_MAX_COARSE = 4.0  # an image template's lines are unknown: no coarser than 4 of its pixels
CORNER_TOLERANCE_DEG = 22.5  # a mark within this of a diagonal is a corner mark, else a side mark


def mark_outward_mm(mark_mm: np.ndarray) -> np.ndarray:
    """The unit direction from the format centre to a mark (fiducial mm, x right, y up)."""
    d = float(np.hypot(*mark_mm))
    return np.asarray(mark_mm, float) / d if d > 0 else np.array([1.0, 0.0])


def geometric_kind(mark_mm: np.ndarray) -> str:
    """``corner`` for a mark near a diagonal of the layout, ``side`` for one near an axis."""
    a = math.degrees(math.atan2(float(mark_mm[1]), float(mark_mm[0]))) % 90.0
    return "corner" if abs(a - 45.0) <= CORNER_TOLERANCE_DEG else "side"


def mark_groups(camera: Camera) -> dict[str, list[str]]:
    """The kinds of marks of a camera: the groups of its ``[camera.fiducial_mark]``, the other
    marks split into ``corner`` and ``side`` (see the module docstring); in ``fiducials_mm`` order."""
    out: dict[str, list[str]] = {}
    table = camera.fiducial_mark
    for mark, xy in camera.fiducials_mm.items():
        group = table.group_of(mark)[0] if table is not None else None
        out.setdefault(group if group is not None else geometric_kind(xy), []).append(mark)
    return out


@dataclass
class MarkLook:
    """One kind of mark: a built-in ``shape`` or an ``image`` template, with its polarity."""

    name: str
    shape: MarkShape | None = None
    image: Template | None = None
    polarity: str = "auto"
    source: str = "request"  # request | project | click | learned
    coarse_pixel_mm: float = 0.0  # an image known to match on so coarse a pixel (learned: its learning level)
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if (self.shape is None) == (self.image is None):
            raise InputError("a mark look is a shape or an image, not both")

    # -- sizes -------------------------------------------------------------------------------
    def _image_pixel_mm(self, res_mm: float) -> float:
        assert self.image is not None
        return self.image.pixel_mm if math.isfinite(self.image.pixel_mm) else res_mm

    def size_px(self, res_mm: float) -> float:
        """The mark's size across on the full-resolution scan (px)."""
        if self.shape is not None:
            return 2.0 * extent_mm(self.shape) / res_mm
        assert self.image is not None
        return self.image.image.shape[0] * self._image_pixel_mm(res_mm) / res_mm

    def coarse_factor(self, res_mm: float) -> float:
        """The largest level factor of the coarse search (see the module docstring)."""
        size = self.size_px(res_mm)
        if self.shape is not None:
            f = min(size / COARSE_MARK_PX, finest_mm(self.shape) / res_mm / MIN_FEATURE_PX)
        else:
            f = min(size / COARSE_MARK_PX, max(IMAGE_MAX_COARSE * self._image_pixel_mm(res_mm), self.coarse_pixel_mm)
                    / res_mm)
        return max(1.0, f)

    def fine_factor(self, res_mm: float) -> float:
        """The largest level factor of the refinement (see the module docstring)."""
        f = self.size_px(res_mm) / FINE_MAX_PX
        if self.shape is not None:
            f = min(f, finest_mm(self.shape) / res_mm / FINE_MIN_FEATURE_PX)
        else:
            f = min(f, self._image_pixel_mm(res_mm) / res_mm)
        return max(1.0, f)

    def clear(self) -> None:
        """Forget the templates drawn or reduced so far (after the image's point moved)."""
        self._cache.clear()

    # -- templates ---------------------------------------------------------------------------
    def key(self, orientation: str, outward_px: np.ndarray) -> tuple:
        """What the template at a place depends on (the searches are shared by equal keys)."""
        turn = int(round(math.degrees(math.atan2(outward_px[1], outward_px[0])) / 90.0)) % 4
        if self.shape is not None:
            return (self.name,) if self.shape.shape in ("cross", "cross_in_circle", "dot", "ring") else \
                (self.name, round(float(outward_px[0]), 2), round(float(outward_px[1]), 2))
        assert self.image is not None
        return (self.name, turn) if self.image.outward_px is not None else (self.name, orientation)

    def template(self, pixel_mm: float, factor: float, orientation: str, outward_px: np.ndarray) -> Template:
        """The template on a level of ``factor`` full-resolution pixels per pixel (``pixel_mm`` its film
        pixel) for a mark facing ``outward_px`` on a scan of ``orientation``."""
        k = (round(pixel_mm, 9), round(factor, 6), self.key(orientation, outward_px))
        t = self._cache.get(k)
        if t is None:
            if self.shape is not None:
                t = draw_shape(self.shape, pixel_mm, tuple(outward_px))
            else:
                assert self.image is not None
                f_img = pixel_mm / self._image_pixel_mm(pixel_mm / factor)
                t = self.image.for_mark(orientation, outward_px).reduced(int(round(max(1.0, f_img))))
            self._cache[k] = t
        return t
