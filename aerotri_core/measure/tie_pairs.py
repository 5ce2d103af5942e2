"""Tie points, step 1: the photos and their pairs, matched on photo-aligned overviews.

* :class:`Photos` — readers, frames and overviews of the photos (an LRU of open scans and
  overviews: bounded memory); every scan resampled into its own fiducial (film) or sensor
  (digital) mm (``overview.aligned_overview``), so turned and mirrored scans look alike; the
  fiducial marks masked.
* :func:`pairs` — within a strip each photo with the next and the one after (the triple
  overlap); across strips each photo with the photos of the next strip (near ones only when the
  photos file gives positions).
* :func:`match_pair` — with OpenCV: SIFT features (Lowe 2004), mutual nearest neighbours with
  the ratio test. Without: area-based matching (NCC) of interest points (Shi & Tomasi 1994, "Good
  features to track": the smaller eigenvalue of the structure tensor, the best per grid cell) at
  positions predicted from the overlap — the shift (and the half turn of a strip flown the other
  way) by masked correlation of the whole overviews, then an affine fitted to a first round. Both:
  RANSAC on the epipolar geometry (fundamental matrix, ``matching_backend.fundamental_ransac``).
* :class:`PairMatches` — a pair's matches in photo mm, and its **matched transformation**: the
  local affine of the matches around a point (:meth:`PairMatches.linear_mm`), the start of the
  least-squares matching at full resolution whatever the photos' relative rotation (strips flown
  in opposite directions are turned 180° against each other; ``tie_refine``).
* :class:`Transfer` — a pair's plane-projective transfer and its tolerance: a gross false match
  that the epipolar test cannot see (along the base of a straight strip) lies far from it.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..raster import RasterReader
from .correlate import Window, ncc_search
from .matching_backend import Backend
from .overview import AlignedOverview, aligned_overview, overlap_shift
from .scans import PhotoFrame, ScanProject, ScanSource, format_half_extent_mm

MARK_MASK_MM = 4.0  # the overview is masked this far around each fiducial mark (its patch and the frame's corner)
FEATURES_PER_PHOTO = 5000  # SIFT features per overview: ~1 per 10 × 10 overview px of a 1000² overview
RATIO = 0.8  # Lowe's ratio test (2004, §7.1): the nearest descriptor 20 % nearer than the second
RANSAC_PX = 1.0  # Sampson distance of an inlier on the overview (px): matches are good to a pixel there
MIN_INLIERS = 8  # the 8-point algorithm's minimum: fewer inliers are no evidence of an overlap
LOCAL_MATCHES = 12  # the matched transformation at a point: an affine of its 12 nearest matches…
LOCAL_MIN = 6  # …at least 6 of them (3 determine an affine; 6 average the relief parallax a little)


class Photos:
    """Readers, frames and overviews of the photos (an LRU of open scans and overviews: bounded memory)."""

    def __init__(self, source: ScanSource, frames: dict[str, PhotoFrame], half_mm: dict[str, tuple[float, float]],
                 mm_per_px: float, masks_mm: dict[str, list[np.ndarray]], keep: int = 8):
        self.source, self.frames, self.half, self.s = source, frames, half_mm, mm_per_px
        self.masks = masks_mm
        self._readers: OrderedDict[str, RasterReader] = OrderedDict()
        self._ovs: OrderedDict[str, AlignedOverview] = OrderedDict()
        self.keep = keep

    def reader(self, photo: str) -> RasterReader:
        if photo in self._readers:
            self._readers.move_to_end(photo)
            return self._readers[photo]
        r = self.source.open(photo)
        self._readers[photo] = r
        if len(self._readers) > self.keep:
            _, old = self._readers.popitem(last=False)
            old.close()
        return r

    def overview(self, photo: str) -> AlignedOverview:
        if photo in self._ovs:
            self._ovs.move_to_end(photo)
            return self._ovs[photo]
        ov = aligned_overview(self.reader(photo), self.frames[photo], self.half[photo], self.s)
        # mask the fiducial marks (film) so that they are neither features nor patches
        h, w = ov.data.shape
        xs = ov.x0_mm + (np.arange(w) + 0.5) * ov.mm_per_px
        ys = ov.y0_mm - (np.arange(h) + 0.5) * ov.mm_per_px
        gx, gy = np.meshgrid(xs, ys)
        for m in self.masks.get(photo, []):
            ov.data[(np.abs(gx - m[0]) < MARK_MASK_MM) & (np.abs(gy - m[1]) < MARK_MASK_MM)] = np.nan
        ov.data = ov.data.astype(np.float32)
        self._ovs[photo] = ov
        if len(self._ovs) > self.keep:
            self._ovs.popitem(last=False)
        return ov

    def close(self) -> None:
        for r in self._readers.values():
            r.close()
        self._readers.clear()
        self._ovs.clear()



# ---------------------------------------------------------------- the pairs


def pairs(project: ScanProject) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """(pairs within strips: next and next-but-one; pairs across neighbouring strips)."""
    within = []
    for s in project.strips:
        for i, p in enumerate(s.photos):
            for d in (1, 2):
                if i + d < len(s.photos):
                    within.append((p, s.photos[i + d]))
    across = []
    for s, t in zip(project.strips, project.strips[1:]):
        for p in s.photos:
            for q in t.photos:
                if p in project.photo_enh and q in project.photo_enh:
                    d = np.hypot(*(project.photo_enh[p][:2] - project.photo_enh[q][:2]))
                    cam = project.camera_of(p)
                    hx, hy = format_half_extent_mm(cam)
                    height = max(project.photo_enh[p][2] - next(x for x in project.strips if p in x.photos)
                                 .ground_height_m, 1.0)
                    if d > 2 * max(hx, hy) / cam.focal_length_mm * height * 1.2:
                        continue
                across.append((p, q))
    return within, across



# ---------------------------------------------------------------- matching on overviews


@dataclass
class PairMatches:
    """The matches of photos a and b on their overviews: node ids (for the tracks), photo mm, scores."""

    a: str
    b: str
    node_a: list  # node ids (photo, key)
    node_b: list
    xy_a_mm: np.ndarray
    xy_b_mm: np.ndarray
    score: np.ndarray
    affine_px: np.ndarray | None = None  # numpy path: overview px of A → of B (3×2), no turn
    _tree: cKDTree | None = field(default=None, repr=False)

    def linear_mm(self, xy_a_mm: np.ndarray) -> np.ndarray | None:
        """The pair's matched transformation at a point of photo a: the 2×2 linear part (d mm_b / d mm_a)
        of the affine fitted to its :data:`LOCAL_MATCHES` nearest matches; None with fewer than
        :data:`LOCAL_MIN` or a degenerate fit. Any relative rotation (a strip flown the other way),
        scale or mirroring of the photos' mm frames is in it."""
        n = len(self.xy_a_mm)
        if n < LOCAL_MIN:
            return None
        if self._tree is None:
            self._tree = cKDTree(self.xy_a_mm)
        _, idx = self._tree.query(np.asarray(xy_a_mm, float), k=min(LOCAL_MATCHES, n))
        src, dst = self.xy_a_mm[idx], self.xy_b_mm[idx]
        a = np.column_stack([src - src.mean(0), np.ones(len(src))])
        if np.linalg.matrix_rank(a[:, :2]) < 2:
            return None
        coef, *_ = np.linalg.lstsq(a, dst, rcond=None)
        lin = coef[:2].T  # dst ≈ lin · (src − mean) + c
        return lin if np.isfinite(lin).all() and abs(np.linalg.det(lin)) > 1e-3 else None


@dataclass
class Transfer:
    """A pair's plane-projective transfer of photo mm (DLT on its RANSAC inliers) and how far its
    matches lie from it: beyond ``tol_mm`` an observation is a gross blunder (a false match that
    the epipolar test cannot see, e.g. along the base of a straight strip, where the epipolar
    lines of three photos coincide)."""

    h: np.ndarray  # 3×3
    tol_mm: float

    def apply(self, xy_mm: np.ndarray) -> np.ndarray:
        q = np.column_stack([xy_mm, np.ones(len(xy_mm))]) @ self.h.T
        return q[:, :2] / q[:, 2:3]


TRANSFER_TOL_FLOOR_MM = 2.0  # the relief parallax of a plane transfer stays within a few mm of the photo


def fit_transfer(a_mm: np.ndarray, b_mm: np.ndarray) -> Transfer | None:
    """The homography a → b (normalised DLT, Hartley & Zisserman 2003, alg. 4.2) and its tolerance:
    4 × the 95th percentile of the matches' own residuals (their relief parallax), at least
    TRANSFER_TOL_FLOOR_MM."""
    if len(a_mm) < 8:
        return None

    def norm(x):
        c = x.mean(0)
        d = float(np.mean(np.hypot(*(x - c).T))) or 1.0
        t = np.array([[np.sqrt(2) / d, 0, -np.sqrt(2) / d * c[0]], [0, np.sqrt(2) / d, -np.sqrt(2) / d * c[1]],
                      [0, 0, 1]])
        return t, (np.column_stack([x, np.ones(len(x))]) @ t.T)[:, :2]

    ta, na = norm(a_mm)
    tb, nb = norm(b_mm)
    rows = []
    for (x, y), (u, v) in zip(na, nb):
        rows.append([-x, -y, -1, 0, 0, 0, u * x, u * y, u])
        rows.append([0, 0, 0, -x, -y, -1, v * x, v * y, v])
    _, _, vt = np.linalg.svd(np.asarray(rows, float))
    h = np.linalg.inv(tb) @ vt[-1].reshape(3, 3) @ ta
    if not np.isfinite(h).all() or abs(h[2, 2]) < 1e-12:
        return None
    tr = Transfer(h / h[2, 2], 0.0)
    resid = np.hypot(*(tr.apply(a_mm) - b_mm).T)
    tr.tol_mm = max(4.0 * float(np.percentile(resid, 95)), TRANSFER_TOL_FLOOR_MM)
    return tr


def transfer_consistent(xy_px: dict[str, np.ndarray], frames: dict, transfers: dict[tuple[str, str], Transfer]) -> bool:
    """Every pair of a point's observations (scan px per photo) with a pair transfer agrees with it
    within its tolerance."""
    mm = {p: frames[p].mm_from_px(np.asarray(xy, float)[None])[0] for p, xy in xy_px.items()}
    for (a, b), tr in transfers.items():
        if a in mm and b in mm and float(np.hypot(*(tr.apply(mm[a][None])[0] - mm[b]))) > tr.tol_mm:
            return False
    return True


def _valid_near(ov: AlignedOverview, cr: np.ndarray, radius: int) -> np.ndarray:
    """True where the overview has data within ``radius`` px of each position."""
    bad = ~np.isfinite(ov.data)
    if radius > 0:
        bad = ndimage.binary_dilation(bad, iterations=radius)
    c = np.clip(cr[:, 0].astype(int), 0, ov.data.shape[1] - 1)
    r = np.clip(cr[:, 1].astype(int), 0, ov.data.shape[0] - 1)
    return ~bad[r, c]


class FeatureCache:
    def __init__(self, backend: Backend, photos: Photos, keep: int = 12):
        self.backend, self.photos = backend, photos
        self._f: OrderedDict = OrderedDict()
        self.keep = keep

    def get(self, photo: str):
        if photo in self._f:
            self._f.move_to_end(photo)
            return self._f[photo]
        ov = self.photos.overview(photo)
        img = ov.filled()
        lo, hi = np.nanpercentile(ov.data, [0.5, 99.5]) if np.isfinite(ov.data).any() else (0, 255)
        img = np.clip((img - lo) / max(hi - lo, 1e-6) * 255.0, 0, 255)
        f = self.backend.features(img, FEATURES_PER_PHOTO)
        assert f is not None  # a FeatureCache is made only for a backend with has_features
        ok = _valid_near(ov, f.xy, 8)
        feats = (f.xy[ok], f.descriptors[ok])
        self._f[photo] = feats
        if len(self._f) > self.keep:
            self._f.popitem(last=False)
        return feats


def _match_sift(cache: FeatureCache, photos: Photos, a: str, b: str, ratio: float = RATIO) -> PairMatches | None:
    xa, da = cache.get(a)
    xb, db = cache.get(b)
    pairs = cache.backend.match_descriptors(da, db, ratio)
    if len(pairs) < MIN_INLIERS:
        return None
    p1, p2 = xa[pairs[:, 0]], xb[pairs[:, 1]]
    f, inl = cache.backend.fundamental_ransac(p1, p2, RANSAC_PX)
    if f is None or inl.sum() < MIN_INLIERS:
        return None
    pairs, p1, p2 = pairs[inl], p1[inl], p2[inl]
    ova, ovb = photos.overview(a), photos.overview(b)
    return PairMatches(a, b, [(a, int(i)) for i in pairs[:, 0]], [(b, int(j)) for j in pairs[:, 1]],
                        ova.mm_from_pix(p1), ovb.mm_from_pix(p2), np.ones(len(pairs)))


def _interest_points(ov: AlignedOverview, cell_px: int, half: int) -> np.ndarray:
    """The best Shi–Tomasi point (smaller structure-tensor eigenvalue) per cell: (n, 2) pixel centres."""
    img = ov.filled().astype(float)
    gy, gx = np.gradient(ndimage.gaussian_filter(img, 0.7))
    sxx = ndimage.gaussian_filter(gx * gx, 1.5)
    syy = ndimage.gaussian_filter(gy * gy, 1.5)
    sxy = ndimage.gaussian_filter(gx * gy, 1.5)
    tr, det = sxx + syy, sxx * syy - sxy * sxy
    lam = tr / 2 - np.sqrt(np.maximum(tr * tr / 4 - det, 0))
    bad = ndimage.binary_dilation(~np.isfinite(ov.data), iterations=half + 2)
    lam[bad] = 0.0
    h, w = img.shape
    out = []
    for r0 in range(half + 2, h - half - 2, cell_px):
        for c0 in range(half + 2, w - half - 2, cell_px):
            blk = lam[r0:r0 + cell_px, c0:c0 + cell_px]
            if blk.size == 0:
                continue
            k = int(np.argmax(blk))
            if blk.flat[k] <= 0:
                continue
            rr, cc = divmod(k, blk.shape[1])
            out.append((c0 + cc + 0.5, r0 + rr + 0.5))
    return np.array(out, float).reshape(-1, 2)


def _area_match(backend: Backend, ova: AlignedOverview, ovb: AlignedOverview, pts_a: np.ndarray,
                predict: Callable[[np.ndarray], np.ndarray], half: int, radius: int, rot_k: int,
                min_score: float = 0.6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # 0.6: a match, not texture
    """NCC of each point's patch on A in a window around its prediction on B (B turned by rot_k·90°
    to look like A). Returns (indices into pts_a, positions on B in px, scores)."""
    a_img = ova.filled()
    b_img = ovb.filled()
    b_nan = ~np.isfinite(ovb.data)
    idx, pos, sc = [], [], []
    pred = predict(pts_a)
    n = 2 * half + 1
    for i, (p, q) in enumerate(zip(pts_a, pred)):
        c, r = int(p[0]), int(p[1])
        tpl = a_img[r - half:r + half + 1, c - half:c + half + 1]
        if tpl.shape != (n, n) or float(tpl.std()) < 1.0:
            continue
        tpl = np.rot90(tpl, -rot_k) if rot_k else tpl  # A's patch as it looks on B
        qc, qr = int(math.floor(q[0])), int(math.floor(q[1]))
        c0, r0 = qc - half - radius, qr - half - radius
        c1, r1 = qc + half + radius + 1, qr + half + radius + 1
        if c0 < 0 or r0 < 0 or c1 > b_img.shape[1] or r1 > b_img.shape[0]:
            continue
        if b_nan[r0:r1, c0:c1].any():
            continue
        res = ncc_search(backend, Window(b_img[r0:r1, c0:c1], c0, r0), tpl, min_distance=3)
        if res is None or res.score < min_score or res.second > res.score - 0.1:
            continue
        idx.append(i)
        # the patch's centre pixel (c + ½, r + ½) on A corresponds to res (a template centre at n/2 = half + ½)
        pos.append((res.x, res.y))
        sc.append(res.score)
    return np.array(idx, int), np.array(pos, float).reshape(-1, 2), np.array(sc, float)


def _ransac_affine(src: np.ndarray, dst: np.ndarray, threshold: float, trials: int = 400,
                   seed: int = 0) -> np.ndarray | None:
    """A 3×2 affine dst ≈ [src 1] @ A by RANSAC over 3-point samples, refitted on the inliers."""
    n = len(src)
    if n < 6:
        return None
    rng = np.random.default_rng(seed)
    a = np.column_stack([src, np.ones(n)])
    best = None
    for _ in range(trials):
        idx = rng.choice(n, 3, replace=False)
        try:
            coef = np.linalg.solve(a[idx], dst[idx])
        except np.linalg.LinAlgError:
            continue
        inl = np.hypot(*(a @ coef - dst).T) < threshold
        if best is None or inl.sum() > best.sum():
            best = inl
    if best is None or best.sum() < 6:
        return None
    return _fit_affine(src[best], dst[best])


def _fit_affine(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    a = np.column_stack([src, np.ones(len(src))])
    coef, *_ = np.linalg.lstsq(a, dst, rcond=None)
    return coef  # dst = [x y 1] @ coef


def _match_area(backend: Backend, photos: Photos, a: str, b: str, turns=(0, 1, 2, 3),
                prior: np.ndarray | None = None) -> PairMatches | None:
    """Numpy path: interest points of A matched by NCC into B at positions predicted from the overlap.

    :param turns: quarter turns of B against A to try (a strip: 0; across strips: 0 and 2).
    :param prior: a 3×2 affine A px → B px predicted by chaining other pairs (no turn), or None.
    """
    ova, ovb = photos.overview(a), photos.overview(b)
    fa, fb = ova.filled(), ovb.filled()
    h = min(fa.shape[0], fb.shape[0])
    w = min(fa.shape[1], fb.shape[1])
    fa, fb = fa[:h, :w], fb[:h, :w]
    best = None
    for k in turns:  # B turned by k quarter turns to look like A (square overviews)
        if fa.shape[0] != fa.shape[1] and k % 2:
            continue
        dx, dy, peak = overlap_shift(ova.data[:h, :w], np.rot90(ovb.data[:h, :w], k))
        if best is None or peak > best[3]:
            best = (k, dx, dy, peak)
    assert best is not None  # turn 0 is always among the turns tried (a strip: 0; across: 0 and 2)
    k, dx, dy, peak = best
    if prior is not None:
        k = 0

    h_b, w_b = ovb.data.shape

    def turned_to_b(cr_turned: np.ndarray) -> np.ndarray:
        """Position in np.rot90(B, k) → position in B: one counter-clockwise quarter turn of an image
        W wide maps its (c, r) to (r, W − c), so undoing it gives (c', r') → (W − r', c'), W the width
        of the image before that turn (B's width or height, as the turns swap them)."""
        p = cr_turned.copy()
        for j in range(k, 0, -1):
            width = w_b if (j - 1) % 2 == 0 else h_b  # the width of B turned j − 1 times
            p = np.column_stack([width - p[:, 1], p[:, 0]])
        return p

    half = 7  # 15 × 15 overview px patches: distinctive on a 1000² overview, small enough to stay rigid
    pts = _interest_points(ova, 24, half)  # one point per 24² cell: ~1700 on a 1000² overview
    if len(pts) < 12:
        return None
    # round 1: the shift only, a wide search (8 % of the overview: the tilt and the relief's parallax
    # around the overlap's shift); round 2: an affine of round 1, a narrow search
    radius1 = int(max(16, 0.08 * w))
    turned = AlignedOverview(b, np.rot90(ovb.data, k).copy(), 0.0, 0.0, ovb.mm_per_px)
    if prior is not None:
        turned = AlignedOverview(b, ovb.data, 0.0, 0.0, ovb.mm_per_px)
        idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: np.column_stack([p, np.ones(len(p))]) @ prior,
                                   half, 24, 0)  # a chained prediction: good to some 24 px
    else:
        idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: p + [dx, dy], half, radius1, 0)
    if len(idx) < MIN_INLIERS:
        return None
    aff = _ransac_affine(pts[idx], pos, 3.0)  # inliers within 3 px: the relief's parallax around an affine
    if aff is None:
        return None
    idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: np.column_stack([p, np.ones(len(p))]) @ aff,
                               half, 6, 0)  # around the affine: ± 6 px
    if len(idx) < MIN_INLIERS:
        return None
    pos_b = turned_to_b(pos)
    f, inl = backend.fundamental_ransac(pts[idx], pos_b, RANSAC_PX)
    if f is None or inl.sum() < MIN_INLIERS:
        return None
    idx, pos_b, sc = idx[inl], pos_b[inl], sc[inl]
    out = PairMatches(a, b, [(a, int(i)) for i in idx], [(b, f"{a}:{int(i)}") for i in idx],
                       ova.mm_from_pix(pts[idx]), ovb.mm_from_pix(pos_b), sc)
    out.affine_px = _fit_affine(pts[idx], pos_b) if k == 0 else None
    return out


def match_pair(backend: Backend, photos: Photos, cache: FeatureCache | None, a: str, b: str, within: bool,
               affines: dict[tuple[str, str], np.ndarray]) -> PairMatches | None:
    """The matches of a pair on the overviews (module docstring). ``affines``: the numpy path's
    overview affines of the pairs matched so far (a next-but-one pair of a strip is predicted by
    chaining two of them); the pair's own is added."""
    if cache is not None:
        return _match_sift(cache, photos, a, b)
    prior = None
    if within:  # chain a → c → b where both are known (the next-but-one)
        for c in (q for (x, q) in affines if x == a):
            if (c, b) in affines:
                prior = np.vstack([affines[(a, c)][:2] @ affines[(c, b)][:2],
                                   affines[(a, c)][2] @ affines[(c, b)][:2] + affines[(c, b)][2]])
                break
    # a strip's photos are not turned against each other; across strips, the other strip may have
    # been flown the other way: half a turn
    m = _match_area(backend, photos, a, b, (0,) if within else (0, 2), prior)
    if m is not None and m.affine_px is not None:
        affines[(a, b)] = m.affine_px
    return m
