"""The coarse alignment of one photo's orthophoto to the reference: rotation and shift.

The first solution of a block without control stands on approximate camera positions (a
flight index: ±100–500 m) levelled by a prior and scaled by the DEM: its orthophotos are off the
reference by hundreds of metres and turned by degrees (the strip's azimuth is as uncertain as
its centres). ``align_gradients`` searches both, coarse to fine: per rotation angle in a range,
the orthophoto's gradient field turned about the photo's nadir and correlated with the
reference's (``gradients.vector_ncc``, the shift over the whole search area at once by FFT);
the best angle refined by a parabola through its neighbours. ``align_sift`` is the second
opinion where OpenCV imports (SIFT features of both images, Lowe's ratio test, RANSAC on a
similarity): it sees any rotation and scale, but fails more often across seasons and
sensors; the caller keeps the hypothesis that the fine matching confirms best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..raster import GridSpec
from .gradients import best_peak, gradient_field, vector_ncc
from .grids import GridImage
from .transform import Plane, ransac

PEAK_EXCLUSION_PX = 3  # a rival peak lies farther than this from the best one


@dataclass
class Alignment:
    """Ortho (E, N) → reference (E, N) of one photo, and how it was found."""

    plane: Plane
    score: float  # the correlation at the peak (SIFT: the inlier fraction)
    second: float  # the best rival peak (SIFT: −1)
    method: str  # "gradient correlation" or "SIFT"
    inliers: int = 0  # SIFT: matches in the consensus


def _turned(fields, mask, grid, centre, theta_rad):
    """The fields and mask of an image turned by θ (counter-clockwise in E, N) about ``centre``,
    on the same grid: value at X = the image at c + R(−θ)(X − c), gradients turned by R(θ)."""
    gx, gy = fields
    h, w = mask.shape
    e, n = grid.centres(0, 0, w, h)
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    de, dn = e - centre[0], n - centre[1]
    es, ns = centre[0] + c * de + s * dn, centre[1] - s * de + c * dn
    col, row = grid.pixel_of(es, ns)
    coords = [row - 0.5, col - 0.5]
    ge = ndimage.map_coordinates(gx, coords, order=1, mode="constant", cval=0.0)
    gn = -ndimage.map_coordinates(gy, coords, order=1, mode="constant", cval=0.0)
    m = ndimage.map_coordinates(mask.astype(float), coords, order=1, mode="constant", cval=0.0) > 0.999
    re, rn = c * ge - s * gn, s * ge + c * gn
    return (np.where(m, re, 0.0), np.where(m, -rn, 0.0)), m


def align_gradients(ortho: GridImage, reference: GridImage, centre: np.ndarray, angles_deg: np.ndarray,
                    margin_px: int) -> Alignment | None:
    """The rotation (among ``angles_deg``, refined) and shift that best carry the orthophoto onto
    the reference. ``reference`` is on the orthophoto's grid grown by ``margin_px`` on every side."""
    fo = gradient_field(ortho.data, ortho.valid)
    fr = gradient_field(reference.data, reference.valid)
    if fo[2].sum() < 100:
        return None
    search = (fr[0], fr[1])
    g = ortho.grid

    def score_at(theta_deg: float):
        f, m = _turned(fo[:2], fo[2], g, centre, math.radians(theta_deg))
        if m.sum() < 100:
            return None
        surf = vector_ncc(search, f, m)
        return best_peak(surf, PEAK_EXCLUSION_PX)

    scores = []
    for a in angles_deg:
        p = score_at(float(a))
        scores.append(-1.0 if p is None else p[2])
    scores_arr = np.array(scores)
    k = int(np.argmax(scores_arr))
    theta = float(angles_deg[k])
    if 0 < k < len(angles_deg) - 1:
        a, b, c = scores_arr[k - 1], scores_arr[k], scores_arr[k + 1]
        den = a - 2 * b + c
        if den < 0:
            theta += float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) * float(angles_deg[1] - angles_deg[0])
    p = score_at(theta)
    if p is None:
        return None
    col, row, v, second = p
    shift = np.array([(col - margin_px) * g.gsd_m, -(row - margin_px) * g.gsd_m])
    return Alignment(Plane.rotation_about(centre, math.radians(theta), shift), v, second, "gradient correlation")


def refine_by_tiles(ortho: GridImage, reference_on, plane: Plane, tiles: int, margin_px: int,
                    min_score: float) -> Alignment | None:
    """The alignment refined on a finer level, with the scale: the orthophoto cut into
    ``tiles`` × ``tiles`` tiles, each turned by the alignment's angle and found by the correlation
    of gradient directions within ± ``margin_px`` of where ``plane`` puts it; a similarity fitted
    to the tiles' centres by RANSAC (tiles on new ground, or without texture, fall out).

    :param reference_on: GridSpec → GridImage of the reference on that grid.
    """
    h, w = ortho.data.shape
    th, tw = h // tiles, w // tiles
    g = ortho.grid
    theta = [plane.rotation_deg()]
    src, dst, score = [], [], []
    for i in range(tiles):
        for j in range(tiles):
            sub = GridImage(ortho.data[i * th:(i + 1) * th, j * tw:(j + 1) * tw],
                            ortho.valid[i * th:(i + 1) * th, j * tw:(j + 1) * tw], g.window(j * tw, i * th, tw, th))
            if sub.valid.mean() < 0.5:
                continue
            sg = sub.grid
            c = np.array([sg.x0_m + 0.5 * tw * sg.gsd_m, sg.y0_m - 0.5 * th * sg.gsd_m])
            s = plane.apply(c[None])[0] - c
            sx, sy = round(s[0] / sg.gsd_m) * sg.gsd_m, round(s[1] / sg.gsd_m) * sg.gsd_m
            big = GridSpec(sg.x0_m + sx - margin_px * sg.gsd_m, sg.y0_m + sy + margin_px * sg.gsd_m, sg.gsd_m,
                           tw + 2 * margin_px, th + 2 * margin_px)
            al = align_gradients(sub, reference_on(big), c, np.array(theta), margin_px)
            if al is None or al.score < min_score or al.second > al.score - 0.05:
                continue
            src.append(c)
            dst.append(al.plane.apply(c[None])[0] + [sx, sy])
            score.append(al.score)
    if len(src) < 4:
        return None
    fitted, inl = ransac(np.array(src), np.array(dst), "similarity", 2.0 * g.gsd_m)
    if fitted is None or inl.sum() < 3:
        return None
    return Alignment(fitted, float(np.mean(np.array(score)[inl])), -1.0, "gradient correlation", int(inl.sum()))


def _byte(img: GridImage) -> np.ndarray:
    v = img.data[img.valid]
    lo, hi = (np.percentile(v, [1, 99]) if v.size else (0.0, 255.0))
    return np.where(img.valid, np.clip((img.data - lo) / max(hi - lo, 1e-6) * 255.0, 0, 255), 0.0)


def align_sift(backend, ortho: GridImage, reference: GridImage, max_rotation_deg: float,
               max_scale_error: float, threshold_px: float = 2.0) -> Alignment | None:
    """The similarity ortho → reference from SIFT matches (None without OpenCV, or when fewer
    than 10 matches agree, or the similarity turns or scales more than allowed)."""
    if not backend.has_features:
        return None
    fa = backend.features(_byte(ortho), 4000)
    fb = backend.features(_byte(reference), 8000)
    if fa is None or fb is None or len(fa.xy) < 10 or len(fb.xy) < 10:
        return None
    inner = ndimage.binary_erosion(ortho.valid, iterations=8)  # no features on the orthophoto's edge
    h, w = inner.shape
    ok_a = inner[np.clip(fa.xy[:, 1].astype(int), 0, h - 1), np.clip(fa.xy[:, 0].astype(int), 0, w - 1)]
    pairs = backend.match_descriptors(fa.descriptors[ok_a], fb.descriptors, 0.8)
    if len(pairs) < 10:
        return None
    xa, xb = fa.xy[ok_a][pairs[:, 0]], fb.xy[pairs[:, 1]]
    ga, gb = ortho.grid, reference.grid
    ea = np.column_stack([ga.x0_m + xa[:, 0] * ga.gsd_m, ga.y0_m - xa[:, 1] * ga.gsd_m])
    eb = np.column_stack([gb.x0_m + xb[:, 0] * gb.gsd_m, gb.y0_m - xb[:, 1] * gb.gsd_m])
    plane, inl = ransac(ea, eb, "similarity", threshold_px * ga.gsd_m)
    if plane is None or inl.sum() < 10:
        return None
    if abs(plane.rotation_deg()) > max_rotation_deg or abs(plane.scale() - 1.0) > max_scale_error:
        return None
    return Alignment(plane, float(inl.mean()), -1.0, "SIFT", int(inl.sum()))
