"""Fine matching of one photo: reference patches found in its orthophoto, checked against each
other, cast back into the scan and refined there.

For a photo, its orthophoto at the reference's pixel (from the current solution, on the DEM)
and its alignment to the reference (``coarse.Alignment``: ortho E, N → reference E, N; the
identity once the block stands on control):

1. **In the orthophoto.** Each candidate's reference patch (``template_px`` square) is sought in
   the orthophoto resampled into the reference's frame (through the alignment) over
   ± ``search_m``, by the correlation of gradient directions (``gradients.vector_ncc``), the
   peak to a tenth of a pixel by a parabola. Refused: a peak below ``MIN_SCORE``, a rival peak
   within ``RIVAL_MARGIN`` of it (a repeated pattern), or a patch centre that does not agree
   (``MIN_CENTRE``: the correlation of the middle ``CENTRE_PX`` square — a patch whose middle is
   new ground, a road across old fields, matches on its border only).
2. **RANSAC** (``transform.ransac``) on an affine transformation between the photo's matches
   in the reference and in the orthophoto: the matches on changed ground and the false ones
   lie off the one plane transformation that the rest share (the orthophoto differs from the
   reference by the solution's error: smooth over a photo).
3. **Into the scan.** Each match's orthophoto position is cast back into the scan by the
   photo's image chain (``imaging.photo.PhotoGeometry.measured_from_local``: the DEM height,
   collinearity, the image corrections, the interior orientation), and the reference patch is
   matched there by least-squares matching (Grün 1985, ``measure.correlate.lsm``: affine
   geometry, linear radiometry), started from the chain's local affine map from reference
   pixels to scan pixels, on the scan's overview whose pixel is closest to the reference's.
   Refused: no convergence, a correlation below ``min_correlation``, a move of more than
   ``MAX_LSM_MOVE_PX`` reference pixels from where the orthophoto put it.

Every candidate the photo was asked about gives an ``Observation`` with its state and, when
refused, the reason in words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..measure.correlate import Window, lsm, warp_patch
from ..raster import GridSpec, RasterReader
from .candidates import Candidate
from .gradients import best_peak, gradient_field, vector_ncc
from .grids import GridImage
from .transform import Plane, ransac, residuals

MIN_SCORE = 0.35  # gradient-direction correlation of a patch and its match (unchanged ground: 0.5–0.9)
RIVAL_MARGIN = 0.1  # the best rival peak must lie this far below the match
CENTRE_PX = 15  # the middle square whose own correlation must agree
MIN_CENTRE = 0.3
MIN_LSM_CENTRE = 0.5  # … and of its grey values with the scan after least-squares matching
MAX_LSM_MOVE_PX = 2.0  # least-squares matching may move the point this far (reference pixels)
RANSAC_PX = 3.0  # RANSAC threshold, reference pixels: the matches' disagreement with the affine
FOUND, KEPT = "found", "kept"


@dataclass
class Observation:
    """A candidate on one photo: where it was matched and whether it is kept.

    ``xy_px``: scan px (None when it was not found); ``ortho_en``: the match in the orthophoto
    (E, N of the current solution); ``state``: ``kept`` or ``rejected``; ``reason``: why not."""

    photo: str
    point: int
    xy_px: tuple[float, float] | None = None
    ortho_en: tuple[float, float] | None = None
    score: float = math.nan  # gradient-direction correlation in the orthophoto
    centre: float = math.nan  # … of the patch's middle
    correlation: float = math.nan  # least-squares matching in the scan
    sigma_px: float = math.nan  # its a-posteriori precision (scan px, the larger of x and y)
    sigma_m: float = math.nan  # the same on the ground
    state: str = "rejected"
    reason: str = ""


@dataclass
class PhotoMatch:
    photo: str
    observations: list[Observation]
    affine: Plane | None  # reference E, N → orthophoto E, N (RANSAC)
    rms_m: float  # of the kept matches about it


class OrthoWindows:
    """An orthophoto (GeoTIFF with alpha) read by windows onto grids."""

    def __init__(self, reader: RasterReader):
        self.reader = reader
        g = reader.grid()
        assert g is not None  # the orthophotos are north-up grids
        self.grid: GridSpec = g

    def at(self, e_m: np.ndarray, n_m: np.ndarray) -> GridImage:
        """The orthophoto sampled at the positions (a regular array, h × w), as a GridImage
        whose grid is only nominal (the caller knows the positions)."""
        col, row = self.grid.pixel_of(e_m, n_m)
        c0, r0 = int(math.floor(np.nanmin(col))) - 2, int(math.floor(np.nanmin(row))) - 2
        c1, r1 = int(math.ceil(np.nanmax(col))) + 2, int(math.ceil(np.nanmax(row))) + 2
        data, ok = self.reader.read(c0, r0, c1 - c0, r1 - r0)
        win = GridImage(data.mean(axis=0) if data.shape[0] > 1 else data[0].astype(float), ok,
                        self.grid.window(c0, r0, c1 - c0, r1 - r0))
        v, good = win.sample(e_m, n_m)
        return GridImage(np.where(good, v, 0.0), good, self.grid)


def _ref_patch(reference, cand: Candidate, half: int, extra: int) -> GridImage:
    g = reference.grid
    gsd = g.gsd_m
    n = 2 * (half + extra) + 1
    grid = GridSpec(cand.e_m - (half + extra + 0.5) * gsd, cand.n_m + (half + extra + 0.5) * gsd, gsd, n, n)
    return reference.on_grid(grid)


def match_in_ortho(reference, ortho: OrthoWindows, align_inv: Plane, cand: Candidate, template_px: int,
                   search_m: float) -> tuple[tuple[float, float] | None, float, float, str]:
    """Where the reference patch of ``cand`` lies in the orthophoto: (ortho E, N) or None, the
    score, the middle's score, and the reason when refused. ``align_inv`` maps reference E, N →
    ortho E, N."""
    gsd = reference.gsd_m
    half = template_px // 2
    r_px = max(2, int(math.ceil(search_m / gsd)))
    tpl = _ref_patch(reference, cand, half, 3)
    if not tpl.valid.all():
        return None, math.nan, math.nan, "the reference has no data around the point"
    tf = gradient_field(tpl.data, tpl.valid)
    t_fields = (tf[0][3:-3, 3:-3], tf[1][3:-3, 3:-3])
    t_mask = tf[2][3:-3, 3:-3]
    # the orthophoto resampled on the reference's lattice around the point, through the alignment
    m = half + r_px + 3
    k = np.arange(-m, m + 1) * gsd
    ee, nn = np.meshgrid(cand.e_m + k, cand.n_m - k)
    src = align_inv.apply(np.column_stack([ee.ravel(), nn.ravel()]))
    win = ortho.at(src[:, 0].reshape(ee.shape), src[:, 1].reshape(ee.shape))
    if win.valid.mean() < 0.9:
        return None, math.nan, math.nan, "outside the photo's orthophoto"
    sf = gradient_field(win.data, win.valid)
    s_fields = (sf[0][3:-3, 3:-3], sf[1][3:-3, 3:-3])
    surf = vector_ncc(s_fields, t_fields, t_mask)
    col, row, v, second = best_peak(surf, 3)
    if not v >= MIN_SCORE:
        return None, v, math.nan, f"no match in the orthophoto (correlation {v:.2f} < {MIN_SCORE})"
    if second > v - RIVAL_MARGIN:
        return None, v, math.nan, f"ambiguous: a second match correlates {second:.2f} against {v:.2f}"
    # the middle of the patch on its own
    c, s = half - CENTRE_PX // 2, CENTRE_PX
    ci, ri = int(round(col)), int(round(row))
    sub = vector_ncc(tuple(f[ri + c:ri + c + s, ci + c:ci + c + s] for f in s_fields),
                     tuple(f[c:c + s, c:c + s] for f in t_fields), t_mask[c:c + s, c:c + s])
    centre = float(sub.max()) if sub.size else -1.0
    if not centre >= MIN_CENTRE:
        return None, v, centre, f"the patch's middle differs (correlation {centre:.2f} < {MIN_CENTRE}): changed ground?"
    de, dn = (col - r_px) * gsd, -(row - r_px) * gsd
    at = align_inv.apply(np.array([[cand.e_m + de, cand.n_m + dn]]))[0]
    return (float(at[0]), float(at[1])), v, centre, ""


def filter_ransac(cands: dict[int, Candidate], obs: list[Observation], threshold_m: float,
                  seed: int) -> tuple[Plane | None, float]:
    """RANSAC on the affine reference → ortho of the found observations; the others become rejected."""
    found = [o for o in obs if o.state == FOUND]
    if len(found) < 6:
        for o in found:
            o.state, o.reason = "rejected", f"too few matches on the photo for a consensus ({len(found)} < 6)"
        return None, math.nan
    src = np.array([[cands[o.point].e_m, cands[o.point].n_m] for o in found])
    dst = np.array([o.ortho_en for o in found])
    plane, inl = ransac(src, dst, "affine", threshold_m, seed)
    if plane is None:
        for o in found:
            o.state, o.reason = "rejected", "no consensus among the photo's matches (RANSAC)"
        return None, math.nan
    res = residuals(plane, src, dst)
    for o, ok, r in zip(found, inl, res):
        if not ok:
            o.state, o.reason = "rejected", f"off the photo's transformation to the reference by {r:.1f} m (RANSAC)"
    return plane, float(np.sqrt(np.mean(res[inl] ** 2)))


class ScanChain:
    """Ground (E, N on the DEM) → scan px of one photo, and its local linear map."""

    def __init__(self, geometry, frame, dem):
        self.g, self.frame, self.dem = geometry, frame, dem

    def scan_px(self, en: np.ndarray) -> np.ndarray:
        en = np.asarray(en, float).reshape(-1, 2)
        h = self.dem.heights(en[:, 0], en[:, 1])
        local = self.frame.local_from_crs(np.column_stack([en, h]))
        px, ok = self.g.measured_from_local(local)
        px[~ok] = np.nan
        return px


def refine_in_scan(reference, scan: RasterReader, chain: ScanChain, cand: Candidate, ortho_en, linear: np.ndarray,
                   template_px: int, min_correlation: float
                   ) -> tuple[tuple[float, float] | None, float, float, float, str]:
    """Least-squares matching of the reference patch in the scan, started where the orthophoto
    match falls. ``linear``: reference E, N offsets → ortho E, N offsets (2×2).

    Returns (scan px or None, correlation, sigma px, ground size of a scan px (m), reason)."""
    gsd = reference.gsd_m
    half = template_px // 2
    tpl = _ref_patch(reference, cand, half, 0)
    if float(tpl.data.std()) < 1.0:
        return None, math.nan, math.nan, math.nan, "the reference patch is flat"
    x0 = np.asarray(ortho_en, float)
    # template pixel offsets (du right, dv down) → reference E, N offsets → ortho → scan px
    du = linear @ np.array([gsd, 0.0])
    dv = linear @ np.array([0.0, -gsd])
    pts = chain.scan_px(np.array([x0, x0 + du, x0 - du, x0 + dv, x0 - dv]))
    if not np.isfinite(pts).all():
        return None, math.nan, math.nan, math.nan, "the point does not project into the scan"
    p0 = pts[0]
    jac = np.column_stack([(pts[1] - pts[2]) / 2.0, (pts[3] - pts[4]) / 2.0])  # scan px per template px
    scale = math.sqrt(abs(np.linalg.det(jac)))  # scan px per reference pixel
    level = scan.level_for(scale) if scale >= 2 else 0
    fx, fy = scan.level_factor(level)
    f = np.diag([1.0 / fx, 1.0 / fy])
    j_l, p_l = f @ jac, f @ p0
    reach = int(math.ceil((half + MAX_LSM_MOVE_PX + 3) * np.abs(j_l).sum(axis=1).max())) + 4
    c0, r0 = int(math.floor(p_l[0])) - reach, int(math.floor(p_l[1])) - reach
    data, ok = scan.read(c0, r0, 2 * reach + 1, 2 * reach + 1, level)
    if not ok.all():
        return None, math.nan, math.nan, math.nan, "too near the scan's edge"
    win = Window(data.mean(axis=0) if data.shape[0] > 1 else data[0].astype(float), c0, r0)
    move_px = MAX_LSM_MOVE_PX * float(np.abs(j_l).max()) + 0.5
    res = lsm(tpl.data, win, np.column_stack([j_l, p_l]), affine=True, max_shift_px=move_px)
    if res is not None and not res.converged:
        # the affine terms wander on a weak texture: the shift alone, from where they came to
        res = lsm(tpl.data, win, res.affine, affine=False, max_shift_px=move_px)
        if res is not None and math.hypot(res.x - p_l[0], res.y - p_l[1]) > move_px:
            res = None
    if res is None or not res.converged:
        return None, math.nan, math.nan, math.nan, "least-squares matching in the scan did not converge"
    if res.correlation < min_correlation:
        return None, res.correlation, math.nan, math.nan, (
            f"least-squares matching in the scan: correlation {res.correlation:.2f} < {min_correlation:g}")
    centre = _middle_correlation(tpl.data, win, res.affine)
    if not centre >= MIN_LSM_CENTRE:
        return None, res.correlation, math.nan, math.nan, (
            f"the scan and the reference differ at the point (correlation of the middle {centre:.2f} < "
            f"{MIN_LSM_CENTRE}): changed ground?")
    xy = (float(res.x * fx), float(res.y * fy))
    sig = float(max(res.sigma_xy_px)) * max(fx, fy)
    ground_px_m = gsd / scale
    return xy, res.correlation, sig, ground_px_m, ""


def _middle_correlation(template: np.ndarray, win: Window, affine: np.ndarray) -> float:
    """The correlation of the middle ``CENTRE_PX`` square of the template with the scan where
    least-squares matching put it: new ground at the point itself (a road over old fields)
    shows here even when the patch's border carried the match."""
    n = template.shape[0]
    c0 = (n - CENTRE_PX) // 2
    patch = warp_patch(win, affine[:, 2], affine[:, :2], (n, n))
    a = template[c0:c0 + CENTRE_PX, c0:c0 + CENTRE_PX].ravel()
    b = patch[c0:c0 + CENTRE_PX, c0:c0 + CENTRE_PX].ravel()
    if not np.isfinite(b).all():
        return -1.0
    a, b = a - a.mean(), b - b.mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / den if den > 0 else 0.0


def match_photo(photo: str, reference, ortho: OrthoWindows, scan: RasterReader, chain: ScanChain,
                align: Plane, cands: list[Candidate], template_px: int, search_m: float, min_correlation: float,
                seed: int = 0, ransac_px: float = RANSAC_PX) -> PhotoMatch:
    """Steps 1–3 of the module docstring for one photo. ``align``: ortho E, N → reference E, N.
    A match refused after it was found in the orthophoto keeps, as its ``xy_px``, where the
    image chain puts that match in the scan (for a person to look at)."""
    inv = align.inverse()
    obs: list[Observation] = []
    by_index = {c.index: c for c in cands}
    for c in cands:
        o = Observation(photo, c.index)
        at, score, centre, why = match_in_ortho(reference, ortho, inv, c, template_px, search_m)
        o.score, o.centre = score, centre
        if at is None:
            o.reason = why
        else:
            o.ortho_en, o.state = at, FOUND
        obs.append(o)
    plane, rms = filter_ransac(by_index, obs, ransac_px * reference.gsd_m, seed)
    linear = plane.a if plane is not None else inv.a
    for o in obs:
        if o.state != FOUND:
            if o.ortho_en is not None:
                px = chain.scan_px(np.array([o.ortho_en]))[0]
                o.xy_px = (float(px[0]), float(px[1])) if np.isfinite(px).all() else None
            continue
        xy, corr, sig, px_m, why = refine_in_scan(reference, scan, chain, by_index[o.point], o.ortho_en, linear,
                                                  template_px, min_correlation)
        o.correlation = corr
        if xy is None:
            o.state, o.reason = "rejected", why
            px = chain.scan_px(np.array([o.ortho_en]))[0]
            o.xy_px = (float(px[0]), float(px[1])) if np.isfinite(px).all() else None
            continue
        o.xy_px, o.sigma_px, o.sigma_m, o.state = xy, sig, sig * px_m, KEPT
    return PhotoMatch(photo, obs, plane, rms)
