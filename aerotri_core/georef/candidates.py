"""Where to look for control: well-textured points of the reference, spread over the block.

The block's ground is cut into square cells (``cell_m``: so that a photo's footprint holds
about ``per_photo`` of them); in each cell the reference pixel with the strongest texture of
the matching patch's size — the smaller eigenvalue of the gradients' structure tensor (Shi &
Tomasi 1994, "Good features to track", CVPR), which is large only where the patch has edges
in two directions, so that a match is fixed in both — away from the cell's border and from
data gaps. A cell whose best point is flat (no texture: water, a field, a shadow) gives none.
The candidates are the same for every photo and every round: a point keeps its id.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..raster import GridSpec
from .reference import ReferenceImage

MIN_STRUCTURE = 0.05  # a candidate's structure, relative to the median over the cells' best


@dataclass(frozen=True)
class Candidate:
    """A reference pixel centre (E, N) and its index (the point id's number)."""

    index: int
    e_m: float
    n_m: float
    structure: float


def candidates(reference: ReferenceImage, extent: tuple[float, float, float, float], cell_m: float,
               patch_px: int, inside) -> list[Candidate]:
    """One candidate per cell of ``cell_m`` over ``extent`` whose centre satisfies ``inside(e, n)``
    (the block's ground)."""
    g = reference.grid
    gsd = g.gsd_m
    e0, n0, e1, n1 = extent
    nx, ny = max(1, int(math.ceil((e1 - e0) / cell_m))), max(1, int(math.ceil((n1 - n0) / cell_m)))
    half = patch_px // 2
    out: list[tuple[float, float, float]] = []
    for j in range(ny):
        for i in range(nx):
            ce, cn = e0 + (i + 0.5) * cell_m, n1 - (j + 0.5) * cell_m
            if not inside(np.array([ce]), np.array([cn]))[0]:
                continue
            # the cell on the reference's own lattice, less a patch's half at each side
            c0 = int(math.floor((e0 + i * cell_m - g.x0_m) / gsd))
            r0 = int(math.floor((g.y0_m - (n1 - j * cell_m)) / gsd))
            w = int(round(cell_m / gsd))
            cell = GridSpec(g.x0_m + c0 * gsd, g.y0_m - r0 * gsd, gsd, w, w)
            img = reference.on_grid(cell)
            if img.valid.mean() < 0.5:
                continue
            lam = _structure(img.data, img.valid, patch_px)
            lam[:half + 2, :] = 0
            lam[-half - 2:, :] = 0
            lam[:, :half + 2] = 0
            lam[:, -half - 2:] = 0
            k = int(np.argmax(lam))
            if lam.flat[k] <= 0:
                continue
            rr, cc = divmod(k, lam.shape[1])
            out.append((cell.x0_m + (cc + 0.5) * gsd, cell.y0_m - (rr + 0.5) * gsd, float(lam.flat[k])))
    if not out:
        return []
    med = float(np.median([s for _, _, s in out]))
    return [Candidate(k, e, n, s) for k, (e, n, s) in enumerate(out) if s >= MIN_STRUCTURE * med]


def _structure(img: np.ndarray, valid: np.ndarray, patch_px: int) -> np.ndarray:
    """The smaller eigenvalue of the structure tensor summed over a patch, at every pixel (0 near gaps)."""
    fill = np.where(valid, img, float(img[valid].mean()) if valid.any() else 0.0)
    gy, gx = np.gradient(ndimage.gaussian_filter(fill, 1.0))
    size = patch_px
    sxx = ndimage.uniform_filter(gx * gx, size)
    syy = ndimage.uniform_filter(gy * gy, size)
    sxy = ndimage.uniform_filter(gx * gy, size)
    tr, det = sxx + syy, sxx * syy - sxy * sxy
    lam = tr / 2 - np.sqrt(np.maximum(tr * tr / 4 - det, 0.0))
    bad = ndimage.binary_dilation(~valid, iterations=patch_px // 2 + 2)
    lam[bad] = 0.0
    return lam
