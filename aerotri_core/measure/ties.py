"""Automatic tie points: ``match_tie_points(TieRequest) -> TieResult``.

1. **Overviews.** Every scan resampled into its own fiducial (film) or sensor (digital) mm
   (``overview.aligned_overview``), so turned and mirrored scans look alike; the fiducial marks
   and the frame are masked.
2. **Pairs.** Within a strip each photo with the next and the one after (the triple overlap);
   across strips each photo with the photos of the next strip (near ones only when the photos
   file gives positions), kept when they match.
3. **Matching on the overviews.** With OpenCV: SIFT features (Lowe 2004), mutual nearest
   neighbours with the ratio test. Without: area-based matching (NCC) of interest points
   (Shi & Tomasi 1994, "Good features to track": the smaller eigenvalue of the structure
   tensor, the best per grid cell) at positions predicted from the overlap — the shift (and
   the quarter turn) by phase correlation of the whole overviews, then an affine fitted to a
   first round. Both: RANSAC on the epipolar geometry (fundamental matrix,
   ``matching_backend.fundamental_ransac``).
4. **Tracks.** Matches joined into one point per ground point (union–find on the features,
   and on positions closer than an overview pixel on the same photo): one id along the strip
   and across strips. Tracks that put one point at two places on a photo are dropped.
5. **Selection.** In each model (two successive photos of a strip) targets on a grid over the
   overlap: 3 rows × ⌈N/3⌉ columns (N = ``per_model``, at least 6: the six von Gruber areas),
   the outer columns near the two principal points so that the points lie in the triple
   overlaps and join the models; a point already chosen for the model before is reused. At
   each target the track seen on most photos, nearest to it. Across strips,
   ⌈N/2⌉ targets per pair.
6. **Refinement at full resolution** of each chosen track: the patch around the point on the
   photo where it lies nearest the centre (the master) is matched into each other photo —
   NCC on a patch resampled into the master's geometry, then least-squares matching (Grün
   1985, ``correlate.lsm``: affine + radiometric) to sub-pixel. Observations that do not
   converge or correlate below ``min_correlation`` are dropped, a track left on one photo is
   replaced by the next candidate at its target.

The image-point table is rewritten atomically with the rows already there (control a person
measured) and the new rows (``source`` = ``auto``); rows of an earlier automatic run
(``source`` = ``auto``) are replaced.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..errors import Cancelled, InputError
from ..project import CameraKind
from ..raster import RasterReader, open_scan
from ..results.output import write_text_files
from .correlate import Window, lsm, ncc_search, warp_patch
from .matching_backend import Backend, get_backend
from .overview import AlignedOverview, aligned_overview, overlap_shift
from .scans import (
    PhotoFrame,
    ScanProject,
    existing_fiducials,
    existing_image_points,
    photo_frame,
    read_scan_project,
    write_csv_text,
)

AUTO = "auto"


@dataclass
class TieRequest:
    """What to match. ``per_model`` ≥ 6; ``overview_mm_per_px`` None: 1/1000 of the format, at
    least two scan pixels; ``template_px``: the side of the matching patch at full resolution."""

    project: str | Path
    per_model: int = 6
    backend: str = "auto"
    overview_mm_per_px: float | None = None
    template_px: int = 25
    min_correlation: float = 0.7
    id_prefix: str = "T"
    out_table: str | Path | None = None
    write: bool = True
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None


@dataclass
class TiePoint:
    """One ground point: its scan px on each photo; the master photo whose patch was matched."""

    point: str
    xy_px: dict[str, np.ndarray]
    master: str
    correlation: float  # the smallest LSM correlation of its observations
    sigma_px: float  # the largest a-posteriori std of its LSM positions


@dataclass
class TieResult:
    points: list[TiePoint]
    per_model: dict[tuple[str, str], int]  # points on both photos of each model (and cross-strip pair)
    table_path: Path | None
    backend: str
    kept_rows: int  # rows of the table kept (measured by a person)
    pairs_matched: dict[tuple[str, str], int] = field(default_factory=dict)  # overview matches per pair

    def rows(self) -> list[list]:
        return [[p, t.point, float(xy[0]), float(xy[1])] for t in self.points for p, xy in t.xy_px.items()]


# ---------------------------------------------------------------- the photos


class _Photos:
    """Readers, frames and overviews of the photos (an LRU of open scans and overviews: bounded memory)."""

    def __init__(self, project: ScanProject, frames: dict[str, PhotoFrame], half_mm: dict[str, tuple[float, float]],
                 mm_per_px: float, masks_mm: dict[str, list[np.ndarray]], keep: int = 8):
        self.project, self.frames, self.half, self.s = project, frames, half_mm, mm_per_px
        self.masks = masks_mm
        self._readers: OrderedDict[str, RasterReader] = OrderedDict()
        self._ovs: OrderedDict[str, AlignedOverview] = OrderedDict()
        self.keep = keep

    def reader(self, photo: str) -> RasterReader:
        if photo in self._readers:
            self._readers.move_to_end(photo)
            return self._readers[photo]
        r = open_scan(self.project.image_path(photo), f"scan of photo {photo}")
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
            ov.data[(np.abs(gx - m[0]) < 4.0) & (np.abs(gy - m[1]) < 4.0)] = np.nan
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


# ---------------------------------------------------------------- matching on overviews


@dataclass
class _PairMatches:
    a: str
    b: str
    node_a: list  # node ids (photo, key)
    node_b: list
    xy_a_mm: np.ndarray
    xy_b_mm: np.ndarray
    score: np.ndarray
    affine_px: np.ndarray | None = None  # numpy path: overview px of A → of B (3×2), no turn


@dataclass
class _Transfer:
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


def _fit_transfer(a_mm: np.ndarray, b_mm: np.ndarray) -> _Transfer | None:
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
    tr = _Transfer(h / h[2, 2], 0.0)
    resid = np.hypot(*(tr.apply(a_mm) - b_mm).T)
    tr.tol_mm = max(4.0 * float(np.percentile(resid, 95)), TRANSFER_TOL_FLOOR_MM)
    return tr


def _transfer_consistent(tp: TiePoint, frames: dict, transfers: dict[tuple[str, str], _Transfer]) -> bool:
    """Every pair of the point's observations with a pair transfer agrees with it within its tolerance."""
    mm = {p: frames[p].mm_from_px(np.asarray(xy, float)[None])[0] for p, xy in tp.xy_px.items()}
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


class _FeatureCache:
    def __init__(self, backend: Backend, photos: _Photos, keep: int = 12):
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
        f = self.backend.features(img, 5000)
        assert f is not None  # a _FeatureCache is made only for a backend with has_features
        ok = _valid_near(ov, f.xy, 8)
        feats = (f.xy[ok], f.descriptors[ok])
        self._f[photo] = feats
        if len(self._f) > self.keep:
            self._f.popitem(last=False)
        return feats


def _match_sift(cache: _FeatureCache, photos: _Photos, a: str, b: str, ratio: float = 0.8) -> _PairMatches | None:
    xa, da = cache.get(a)
    xb, db = cache.get(b)
    pairs = cache.backend.match_descriptors(da, db, ratio)
    if len(pairs) < 8:
        return None
    p1, p2 = xa[pairs[:, 0]], xb[pairs[:, 1]]
    f, inl = cache.backend.fundamental_ransac(p1, p2, 1.0)
    if f is None or inl.sum() < 8:
        return None
    pairs, p1, p2 = pairs[inl], p1[inl], p2[inl]
    ova, ovb = photos.overview(a), photos.overview(b)
    return _PairMatches(a, b, [(a, int(i)) for i in pairs[:, 0]], [(b, int(j)) for j in pairs[:, 1]],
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
                min_score: float = 0.6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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


def _match_area(backend: Backend, photos: _Photos, a: str, b: str, turns=(0, 1, 2, 3),
                prior: np.ndarray | None = None) -> _PairMatches | None:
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

    width_b = ovb.data.shape[1]

    def turned_to_b(cr_turned: np.ndarray) -> np.ndarray:
        """Position in np.rot90(B, k) → position in B: one counter-clockwise quarter turn maps
        B's (c, r) to (r, W − c), so its inverse is (c', r') → (W − r', c') (square when k is odd)."""
        p = cr_turned.copy()
        for _ in range(k):
            p = np.column_stack([width_b - p[:, 1], p[:, 0]])
        return p

    half = 7
    pts = _interest_points(ova, 24, half)
    if len(pts) < 12:
        return None
    # round 1: the shift only, a wide search; round 2: an affine of round 1, a narrow search
    radius1 = int(max(16, 0.08 * w))
    turned = AlignedOverview(b, np.rot90(ovb.data, k).copy(), 0.0, 0.0, ovb.mm_per_px)
    if prior is not None:
        turned = AlignedOverview(b, ovb.data, 0.0, 0.0, ovb.mm_per_px)
        idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: np.column_stack([p, np.ones(len(p))]) @ prior,
                                   half, 24, 0)
    else:
        idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: p + [dx, dy], half, radius1, 0)
    if len(idx) < 8:
        return None
    aff = _ransac_affine(pts[idx], pos, 3.0)
    if aff is None:
        return None
    idx, pos, sc = _area_match(backend, ova, turned, pts, lambda p: np.column_stack([p, np.ones(len(p))]) @ aff,
                               half, 6, 0)
    if len(idx) < 8:
        return None
    pos_b = turned_to_b(pos)
    f, inl = backend.fundamental_ransac(pts[idx], pos_b, 1.0)
    if f is None or inl.sum() < 8:
        return None
    idx, pos_b, sc = idx[inl], pos_b[inl], sc[inl]
    out = _PairMatches(a, b, [(a, int(i)) for i in idx], [(b, f"{a}:{int(i)}") for i in idx],
                       ova.mm_from_pix(pts[idx]), ovb.mm_from_pix(pos_b), sc)
    out.affine_px = _fit_affine(pts[idx], pos_b) if k == 0 else None
    return out


# ---------------------------------------------------------------- tracks


class _UnionFind:
    def __init__(self):
        self.parent: dict = {}

    def find(self, x):
        self.parent.setdefault(x, x)
        while self.parent[x] != x:
            self.parent[x] = self.parent[self.parent[x]]
            x = self.parent[x]
        return x

    def union(self, a, b) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


@dataclass
class _Track:
    xy_mm: dict[str, np.ndarray]  # overview estimate per photo
    score: float


def _tracks(matches: list[_PairMatches], tol_mm: float) -> list[_Track]:
    uf = _UnionFind()
    pos: dict = {}
    score: dict = {}
    for m in matches:
        for na, nb, pa, pb, s in zip(m.node_a, m.node_b, m.xy_a_mm, m.xy_b_mm, m.score):
            uf.union(na, nb)
            pos[na], pos[nb] = pa, pb
            score[na] = max(score.get(na, 0.0), s)
    # nodes on the same photo closer than tol are the same point
    by_photo: dict[str, list] = {}
    for n in pos:
        by_photo.setdefault(n[0], []).append(n)
    for _photo, nodes in by_photo.items():
        xy = np.array([pos[n] for n in nodes])
        tree = cKDTree(xy)
        for i, j in tree.query_pairs(tol_mm):
            uf.union(nodes[i], nodes[j])
    groups: dict = {}
    for n in pos:
        groups.setdefault(uf.find(n), []).append(n)
    out = []
    for nodes in groups.values():
        per: dict[str, list] = {}
        for n in nodes:
            per.setdefault(n[0], []).append(pos[n])
        if len(per) < 2:
            continue
        ok = True
        xy = {}
        for p, lst in per.items():
            arr = np.array(lst)
            if len(arr) > 1 and np.hypot(*(arr - arr.mean(0)).T).max() > 2 * tol_mm:
                ok = False
                break
            xy[p] = arr.mean(0)
        if ok:
            out.append(_Track(xy, float(np.mean([score.get(n, 1.0) for n in nodes]))))
    return out


# ---------------------------------------------------------------- selection


def _targets(track_xy: np.ndarray, n_cols: int, n_rows: int = 3, margin: float = 0.08) -> tuple[np.ndarray, float]:
    lo = np.percentile(track_xy, 2, axis=0)
    hi = np.percentile(track_xy, 98, axis=0)
    span = hi - lo
    lo, hi = lo + margin * span, hi - margin * span
    xs = np.linspace(lo[0], hi[0], n_cols)
    ys = np.linspace(lo[1], hi[1], n_rows)
    gx, gy = np.meshgrid(xs, ys)
    cell = float(min(span[0] / max(n_cols, 1), span[1] / max(n_rows, 1)))
    return np.column_stack([gx.ravel(), gy.ravel()]), cell


# ---------------------------------------------------------------- refinement at full resolution


def _refine_track(photos: _Photos, backend: Backend, track: _Track, strip_order: dict[str, int],
                  req: TieRequest) -> TiePoint | None:
    # master: the photo where the point lies nearest the centre
    master = min(track.xy_mm, key=lambda p: float(np.hypot(*track.xy_mm[p])))
    fm = photos.frames[master]
    n = int(req.template_px) | 1
    pm = fm.px_from_mm(track.xy_mm[master][None])[0]
    c0, r0 = int(round(pm[0] - n / 2.0)), int(round(pm[1] - n / 2.0))
    data, valid = photos.reader(master).read(c0, r0, n, n)
    if not valid.all():
        return None
    tpl = data.astype(float).mean(axis=0)
    if float(tpl.std()) < 1.0:
        return None
    centre_m = np.array([c0 + n / 2.0, r0 + n / 2.0])
    centre_mm = fm.mm_from_px(centre_m[None])[0]
    lm = fm.linear_mm_per_px(centre_m)
    obs = {master: centre_m}
    corr, sig = [], []
    s_px = photos.s / math.sqrt(abs(np.linalg.det(lm)))  # overview px in master scan px
    for p, xy_mm in track.xy_mm.items():
        if p == master:
            continue
        fp = photos.frames[p]
        # predicted: the track's overview position moved by the master's rounding
        pred_mm = xy_mm + (centre_mm - track.xy_mm[master])
        pp = fp.px_from_mm(pred_mm[None])[0]
        lp = fp.linear_mm_per_px(pp)
        j = np.linalg.solve(lp, lm)  # master px → p px (the photos' mm frames taken as locally alike)
        radius = int(math.ceil(2.0 * s_px + 3))
        reach = int(math.ceil((n / 2.0 + radius + 3) * np.abs(j).sum(axis=1).max())) + 3
        wc0, wr0 = int(math.floor(pp[0])) - reach, int(math.floor(pp[1])) - reach
        wdata, wvalid = photos.reader(p).read(wc0, wr0, 2 * reach + 1, 2 * reach + 1)
        if not wvalid.all():
            continue
        win = Window(wdata.astype(float).mean(axis=0), wc0, wr0)
        m = n + 2 * radius
        search = warp_patch(win, pp, j, (m, m))
        if not np.isfinite(search).all():
            continue
        found = ncc_search(backend, Window(search, 0, 0), tpl)
        if found is None or found.score < req.min_correlation - 0.1:
            continue
        d = np.array([found.x - m / 2.0, found.y - m / 2.0])
        start = pp + j @ d
        res = lsm(tpl, win, np.column_stack([j, start]), affine=True, max_shift_px=2.5)
        if res is None or not res.converged or res.correlation < req.min_correlation:
            continue
        obs[p] = np.array([res.x, res.y])
        corr.append(res.correlation)
        sig.append(max(res.sigma_xy_px))
    if len(obs) < 2:
        return None
    return TiePoint("", obs, master, float(min(corr)), float(max(sig)))


# ---------------------------------------------------------------- the request


def _half_extent_mm(cam) -> tuple[float, float]:
    if cam.kind == CameraKind.FILM:
        e = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
        return e, e
    w, h = cam.image_size_px
    return w * cam.pixel_size_mm / 2.0, h * cam.pixel_size_mm / 2.0


def _pairs(project: ScanProject) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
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
                    hx, hy = _half_extent_mm(cam)
                    height = max(project.photo_enh[p][2] - next(x for x in project.strips if p in x.photos)
                                 .ground_height_m, 1.0)
                    if d > 2 * max(hx, hy) / cam.focal_length_mm * height * 1.2:
                        continue
                across.append((p, q))
    return within, across


def match_tie_points(request: TieRequest) -> TieResult:
    """Find, refine and select tie points on the scans; add them to the image-point table.

    :raises InputError: no scans, no fiducial table (film), bad options; :raises Cancelled.
    """
    req = request
    if req.per_model < 6:
        raise InputError(f"per_model must be at least 6 (the six von Gruber areas), got {req.per_model}")
    if req.template_px < 9:
        raise InputError(f"template_px must be at least 9, got {req.template_px}")
    project = read_scan_project(req.project)
    backend = get_backend(req.backend)
    fids = existing_fiducials(project)
    frames = {p: photo_frame(project, p, fids) for p in project.photos}
    half = {p: _half_extent_mm(project.camera_of(p)) for p in project.photos}
    px_mm = min(math.sqrt(abs(np.linalg.det(frames[p].linear_mm_per_px()))) for p in project.photos)
    s = req.overview_mm_per_px or max(2.0 * px_mm, 2.0 * max(max(h) for h in half.values()) / 1000.0)
    masks = {p: [np.asarray(v) for v in project.camera_of(p).fiducials_mm.values()]
             if project.camera_of(p).kind == CameraKind.FILM else [] for p in project.photos}
    photos = _Photos(project, frames, half, s, masks)
    progress = req.progress or (lambda f, m: None)

    def check():
        if req.cancel is not None and req.cancel():
            raise Cancelled("tie-point matching was cancelled")

    try:
        within, across = _pairs(project)
        index = {p: i for s_ in project.strips for i, p in enumerate(s_.photos)}

        def strip_pos(p: str) -> int:
            return index[p]
        cache = _FeatureCache(backend, photos) if backend.has_features else None
        matches: list[_PairMatches] = []
        counts: dict[tuple[str, str], int] = {}
        all_pairs = within + across
        all_pairs.sort(key=lambda ab: (ab not in within, abs(strip_pos(ab[0]) - strip_pos(ab[1]))))
        affines: dict[tuple[str, str], np.ndarray] = {}
        for k, (a, b) in enumerate(all_pairs):
            check()
            progress(0.5 * k / max(len(all_pairs), 1), f"ties: matching {a}–{b} on overviews")
            if cache is not None:
                m = _match_sift(cache, photos, a, b)
            else:
                prior = None
                if (a, b) in within:  # chain a → c → b where both are known (the next-but-one)
                    for c in (q for (x, q) in affines if x == a):
                        if (c, b) in affines:
                            prior = np.vstack([affines[(a, c)][:2] @ affines[(c, b)][:2],
                                               affines[(a, c)][2] @ affines[(c, b)][:2] + affines[(c, b)][2]])
                            break
                m = _match_area(backend, photos, a, b, (0,) if (a, b) in within else (0, 2), prior)
                if m is not None and m.affine_px is not None:
                    affines[(a, b)] = m.affine_px
            counts[(a, b)] = 0 if m is None else len(m.xy_a_mm)
            if m is not None and (len(m.xy_a_mm) >= 12 or (a, b) in within):
                matches.append(m)
        transfers = {}
        for m in matches:
            tr = _fit_transfer(m.xy_a_mm, m.xy_b_mm)
            if tr is not None:
                transfers[(m.a, m.b)] = tr
        tracks = _tracks(matches, 1.0 * s)
        strip_order = {p: i for s_ in project.strips for i, p in enumerate(s_.photos)}
        models = [(st.photos[i], st.photos[i + 1]) for st in project.strips for i in range(len(st.photos) - 1)]
        cross = [(a, b) for a, b in across if counts.get((a, b), 0) >= 12]
        chosen: list[TiePoint] = []
        chosen_tracks: list[int] = []
        refined: dict[int, TiePoint | None] = {}
        per_model: dict[tuple[str, str], int] = {}
        jobs = [(m, max(2, math.ceil(req.per_model / 3))) for m in models] + \
               [(c, max(1, math.ceil(req.per_model / 6))) for c in cross]
        for k, ((a, b), n_cols) in enumerate(jobs):
            check()
            progress(0.5 + 0.5 * k / max(len(jobs), 1), f"ties: selecting and refining {a}–{b}")
            cand = [i for i, t in enumerate(tracks) if a in t.xy_mm and b in t.xy_mm]
            if len(cand) < 3:
                continue
            xy = np.array([tracks[i].xy_mm[a] for i in cand])
            targets, cell = _targets(xy, n_cols)
            for tgt in targets:
                # an earlier choice near the target serves this model too
                reuse = [t for t in chosen if a in t.xy_px and b in t.xy_px and
                         np.hypot(*(frames[a].mm_from_px(t.xy_px[a][None])[0] - tgt)) < 0.5 * cell]
                if reuse:
                    continue
                d = np.hypot(*(xy - tgt).T)
                near = [(cand[i], d[i]) for i in np.flatnonzero(d < 0.6 * cell)]
                near.sort(key=lambda q: (-len(tracks[q[0]].xy_mm), q[1]))
                for ti, _dist in near[:6]:
                    if ti in chosen_tracks:
                        continue
                    if ti not in refined:
                        tp = _refine_track(photos, backend, tracks[ti], strip_order, req)
                        if tp is not None and not _transfer_consistent(tp, frames, transfers):
                            tp = None  # a gross false match in the track
                        refined[ti] = tp
                    tp = refined[ti]
                    if tp is not None and a in tp.xy_px and b in tp.xy_px:
                        chosen.append(tp)
                        chosen_tracks.append(ti)
                        break
        for a, b in models + cross:
            per_model[(a, b)] = sum(1 for t in chosen if a in t.xy_px and b in t.xy_px)
    finally:
        photos.close()
    # ids and the table
    old = existing_image_points(project.image_points_path if req.out_table is None else Path(req.out_table)
                                if Path(req.out_table).is_file() else project.image_points_path)
    keep_rows = [r for r in old.rows if r.get("source", "") != AUTO]
    used = {r["point"] for r in keep_rows}
    n = 0
    for t in chosen:
        n += 1
        while f"{req.id_prefix}{n}" in used:
            n += 1
        t.point = f"{req.id_prefix}{n}"
    result = TieResult(chosen, per_model, None, backend.name, len(keep_rows), counts)
    if req.write:
        target = Path(req.out_table) if req.out_table else project.image_points_path
        columns = list(old.columns) + (["source"] if "source" not in old.columns else [])
        rows = [[r.get(c, "") for c in columns] for r in keep_rows]
        for p, pt, x, y in result.rows():
            row = {"photo": p, "point": pt, "x": x, "y": y, "source": AUTO}
            rows.append([row.get(c, "") for c in columns])
        write_text_files(target.parent, {target.name: write_csv_text(columns, rows)})
        result.table_path = target
    progress(1.0, "ties: done")
    return result
