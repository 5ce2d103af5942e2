"""THE one adapter between the measuring code and OpenCV: ``cv2`` where it imports, numpy otherwise.

Everything in ``aerotri_core.measure`` that could use OpenCV goes through a :class:`Backend`;
both implementations return the same records (numpy arrays of the same shapes and meanings),
so the callers never ask which one they got.

* ``ncc(image, template, mask=None)`` — the normalised cross-correlation surface
  (``TM_CCOEFF_NORMED`` in OpenCV; numpy: FFT correlation of the zero-mean template and box sums
  of the image by summed-area tables, Lewis 1995, "Fast normalized cross-correlation", Vision
  Interface); with a mask, over the masked pixels only (both backends: numpy, Padfield 2012).
* ``features(image, max_n)`` — keypoints and descriptors: SIFT (Lowe 2004, "Distinctive image
  features from scale-invariant keypoints", IJCV 60(2)) with OpenCV; None with numpy (the
  tie-point matcher then matches by area at predicted positions, see ``ties``).
* ``match_descriptors(d1, d2, ratio)`` — nearest neighbours with Lowe's ratio test (2004, §7.1);
  mutual best matches only.
* ``fundamental_ransac(x1, x2, threshold)`` — the fundamental matrix by RANSAC (Fischler &
  Bolles 1981) on the normalised 8-point algorithm (Hartley 1997, "In defense of the
  eight-point algorithm", IEEE PAMI 19(6)), inliers by the Sampson distance (Hartley &
  Zisserman 2003, eq. 11.9). OpenCV's ``findFundamentalMat(FM_RANSAC)`` or the numpy version.

* ``stereo_sgbm(backend, left, right, num_disparities)`` — dense disparities of a rectified pair
  by OpenCV's semi-global block matching (``cv2.StereoSGBM``; Hirschmüller 2008, "Stereo
  processing by semiglobal matching and mutual information", IEEE PAMI 30(2)); None with the
  numpy backend, whose callers match by their own correlation (``aerotri_core.dem.matching``).

``get_backend("auto")`` gives the cv2 backend where ``cv2`` imports (Debian's python3-opencv
4.6 has SIFT) unless the environment variable ``AEROTRI_NO_CV2`` is set to a non-empty value;
``get_backend("numpy")`` forces the fallback (the tests run both).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from scipy.signal import fftconvolve

from ..errors import InputError

BACKENDS = ("auto", "cv2", "numpy")


@dataclass
class Features:
    """Keypoints of one image: positions (n, 2) in pixels (x = column, y = row, corner origin),
    strengths (n,) and descriptors (n, d) float32."""

    xy: np.ndarray
    strength: np.ndarray
    descriptors: np.ndarray


def _import_cv2():
    if os.environ.get("AEROTRI_NO_CV2"):
        return None
    try:
        import cv2
    except ImportError:
        return None
    return cv2 if hasattr(cv2, "SIFT_create") else None


class Backend:
    """The numpy implementation (always available); :class:`Cv2Backend` overrides where OpenCV helps."""

    name = "numpy"
    has_features = False

    # -- correlation ---------------------------------------------------------------------
    def ncc(self, image: np.ndarray, template: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Normalised cross-correlation of ``template`` (h × w) at every position where it lies
        inside ``image`` (H × W): an (H − h + 1) × (W − w + 1) array in [−1, 1]; element (r, c)
        is the template's top-left corner at image pixel (c, r). Flat image parts give 0.

        With ``mask`` (h × w, True where the template counts) only those pixels enter the means,
        the variances and the product (masked NCC: the sums over the mask by correlations with
        the mask, Padfield 2012, "Masked object registration in the Fourier domain", IEEE TIP 21(5))."""
        img = np.asarray(image, dtype=np.float64)
        t = np.asarray(template, dtype=np.float64)
        h, w = t.shape
        if img.shape[0] < h or img.shape[1] < w:
            raise InputError(f"correlation: the window {img.shape} is smaller than the template {t.shape}")
        if mask is not None and not np.asarray(mask, bool).all():
            return _masked_ncc(img, t, np.asarray(mask, bool))
        t = t - t.mean()
        t_norm = float(np.sqrt((t * t).sum()))
        num = fftconvolve(img, t[::-1, ::-1], mode="valid")
        s1 = _box_sums(img, h, w)
        s2 = _box_sums(img * img, h, w)
        var = s2 - s1 * s1 / (h * w)
        den = np.sqrt(np.maximum(var, 0.0)) * t_norm
        with np.errstate(divide="ignore", invalid="ignore"):
            out = np.where(den > 1e-9 * max(1.0, t_norm), num / den, 0.0)
        return np.clip(out, -1.0, 1.0)

    # -- features ------------------------------------------------------------------------
    def features(self, image: np.ndarray, max_n: int = 4000) -> Features | None:
        return None

    def match_descriptors(self, d1: np.ndarray, d2: np.ndarray, ratio: float = 0.8) -> np.ndarray:
        """Index pairs (k, 2) of mutual nearest neighbours passing the ratio test."""
        if len(d1) < 2 or len(d2) < 2:
            return np.zeros((0, 2), dtype=int)
        a = d1.astype(np.float32)
        b = d2.astype(np.float32)
        out = []
        for start in range(0, len(a), 2048):  # bounded memory: 2048 × len(b) distances at a time
            part = a[start:start + 2048]
            d2m = (part * part).sum(1)[:, None] + (b * b).sum(1)[None] - 2.0 * part @ b.T
            nn = np.argpartition(d2m, 1, axis=1)[:, :2]
            first = np.take_along_axis(d2m, nn, 1)
            order = np.argsort(first, axis=1)
            nn = np.take_along_axis(nn, order, 1)
            first = np.take_along_axis(first, order, 1)
            ok = np.sqrt(np.maximum(first[:, 0], 0)) < ratio * np.sqrt(np.maximum(first[:, 1], 0))
            out.append(np.column_stack([np.arange(start, start + len(part))[ok], nn[ok, 0]]))
        pairs = np.vstack(out) if out else np.zeros((0, 2), dtype=int)
        # mutual: the best match of b[j] in a must be i
        back = {}
        for start in range(0, len(b), 2048):
            part = b[start:start + 2048]
            d2m = (part * part).sum(1)[:, None] + (a * a).sum(1)[None] - 2.0 * part @ a.T
            for j, i in enumerate(np.argmin(d2m, axis=1)):
                back[start + j] = int(i)
        keep = np.array([back.get(int(j)) == int(i) for i, j in pairs], dtype=bool) if len(pairs) else \
            np.zeros(0, dtype=bool)
        return pairs[keep].astype(int)

    # -- epipolar geometry -----------------------------------------------------------------
    def fundamental_ransac(self, x1: np.ndarray, x2: np.ndarray, threshold: float, confidence: float = 0.999,
                           seed: int = 0) -> tuple[np.ndarray | None, np.ndarray]:
        """(F 3×3 with x2ᵀ F x1 = 0, inlier mask) or (None, all False) with fewer than 8 points."""
        return fundamental_ransac_numpy(x1, x2, threshold, confidence, seed)


class Cv2Backend(Backend):
    name = "cv2"
    has_features = True

    def __init__(self, cv2):
        self.cv2 = cv2

    def ncc(self, image: np.ndarray, template: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        if mask is not None and not np.asarray(mask, bool).all():
            return super().ncc(image, template, mask)  # the same masked NCC as numpy's
        img = np.ascontiguousarray(image, dtype=np.float32)
        t = np.ascontiguousarray(template, dtype=np.float32)
        if img.shape[0] < t.shape[0] or img.shape[1] < t.shape[1]:
            raise InputError(f"correlation: the window {img.shape} is smaller than the template {t.shape}")
        if float(t.std()) == 0.0:
            return np.zeros((img.shape[0] - t.shape[0] + 1, img.shape[1] - t.shape[1] + 1))
        out = self.cv2.matchTemplate(img, t, self.cv2.TM_CCOEFF_NORMED).astype(np.float64)
        # OpenCV gives large values where the image window is flat; the numpy definition gives 0
        # (the window sums from OpenCV's integral images: the same sums as _box_sums, in C)
        si, sq = self.cv2.integral2(np.ascontiguousarray(image, dtype=np.float64))
        h, w = t.shape
        s = si[h:, w:] - si[:-h, w:] - si[h:, :-w] + si[:-h, :-w]
        s2 = sq[h:, w:] - sq[:-h, w:] - sq[h:, :-w] + sq[:-h, :-w]
        flat = (s2 - s * s / t.size) <= 1e-6 * t.size
        out[flat | ~np.isfinite(out)] = 0.0
        return np.clip(out, -1.0, 1.0)

    def features(self, image: np.ndarray, max_n: int = 4000) -> Features | None:
        img = np.clip(np.asarray(image, dtype=np.float64), 0, 255).astype(np.uint8)
        sift = self.cv2.SIFT_create(nfeatures=int(max_n))
        kps, desc = sift.detectAndCompute(img, None)
        if desc is None or not kps:
            return Features(np.zeros((0, 2)), np.zeros(0), np.zeros((0, 128), np.float32))
        # OpenCV's keypoints are in pixel-centre coordinates (centre of pixel 0 at 0): +0.5
        xy = np.array([k.pt for k in kps], dtype=float) + 0.5
        return Features(xy, np.array([k.response for k in kps]), desc.astype(np.float32))

    def match_descriptors(self, d1: np.ndarray, d2: np.ndarray, ratio: float = 0.8) -> np.ndarray:
        if len(d1) < 2 or len(d2) < 2:
            return np.zeros((0, 2), dtype=int)
        # FLANN's randomised k-d trees (Muja & Lowe 2009); seeded, so runs repeat
        self.cv2.setRNGSeed(0)
        flann = self.cv2.FlannBasedMatcher({"algorithm": 1, "trees": 4}, {"checks": 64})
        fwd = flann.knnMatch(np.ascontiguousarray(d1, np.float32), np.ascontiguousarray(d2, np.float32), k=2)
        back = {m[0].queryIdx: m[0].trainIdx
                for m in flann.knnMatch(np.ascontiguousarray(d2, np.float32), np.ascontiguousarray(d1, np.float32), k=1)
                if m}
        pairs = [(m[0].queryIdx, m[0].trainIdx) for m in fwd
                 if len(m) == 2 and m[0].distance < ratio * m[1].distance and back.get(m[0].trainIdx) == m[0].queryIdx]
        return np.array(pairs, dtype=int).reshape(-1, 2)

    def fundamental_ransac(self, x1, x2, threshold, confidence=0.999, seed=0):
        x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
        if len(x1) < 8:
            return None, np.zeros(len(x1), dtype=bool)
        self.cv2.setRNGSeed(int(seed))
        f, mask = self.cv2.findFundamentalMat(x1, x2, self.cv2.FM_RANSAC, float(threshold), float(confidence),
                                              10000)
        if f is None or f.shape != (3, 3):
            return None, np.zeros(len(x1), dtype=bool)
        inl = mask.ravel().astype(bool)
        # the same inlier rule as numpy: Sampson distance below the threshold
        inl &= sampson_distance(f, x1, x2) < threshold
        return f, inl


SGBM_INVALID = np.float32(np.nan)


def stereo_sgbm(backend: Backend, left: np.ndarray, right: np.ndarray, num_disparities: int, block_size: int = 5,
                uniqueness_ratio: int = 10, speckle_window_px: int = 100, speckle_range_px: int = 2
                ) -> np.ndarray | None:
    """Disparities (h × w float32, px; NaN where none) of the left image of a rectified pair:
    left pixel (r, c) is right pixel (r, c − d), d in [0, ``num_disparities``) (a multiple of 16),
    to 1/16 px. OpenCV's own left–right check is off (callers make theirs); P1 = 8·b², P2 = 32·b²
    (OpenCV's recommended smoothness for one channel, block b). None with the numpy backend.

    :param left, right: the rectified images, grey values 0…255 (h × w, same shape).
    """
    if not isinstance(backend, Cv2Backend):
        return None
    cv2 = backend.cv2
    if num_disparities <= 0 or num_disparities % 16:
        raise InputError(f"stereo_sgbm: num_disparities must be a positive multiple of 16, got {num_disparities}")
    b = int(block_size)
    matcher = cv2.StereoSGBM_create(minDisparity=0, numDisparities=int(num_disparities), blockSize=b,
                                    P1=8 * b * b, P2=32 * b * b, disp12MaxDiff=-1, preFilterCap=63,
                                    uniquenessRatio=int(uniqueness_ratio), speckleWindowSize=int(speckle_window_px),
                                    speckleRange=int(speckle_range_px), mode=cv2.STEREO_SGBM_MODE_SGBM)
    lu8 = np.ascontiguousarray(np.clip(np.rint(left), 0, 255), dtype=np.uint8)
    ru8 = np.ascontiguousarray(np.clip(np.rint(right), 0, 255), dtype=np.uint8)
    raw = matcher.compute(lu8, ru8)  # int16, 16 × d; (minDisparity − 1) · 16 where none
    d = raw.astype(np.float32) / 16.0
    d[raw < 0] = SGBM_INVALID
    return d


def _masked_ncc(img: np.ndarray, t: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """NCC over the mask only (see ``Backend.ncc``): three correlations with the mask's shape."""
    m = mask.astype(np.float64)
    n = float(m.sum())
    if n < 3:
        raise InputError("correlation: the template's mask holds fewer than 3 pixels")
    tm = t[mask].mean()
    tc = np.where(mask, t - tm, 0.0)
    t_norm = float(np.sqrt((tc * tc).sum()))
    num = fftconvolve(img, tc[::-1, ::-1], mode="valid")
    s1 = fftconvolve(img, m[::-1, ::-1], mode="valid")
    s2 = fftconvolve(img * img, m[::-1, ::-1], mode="valid")
    var = s2 - s1 * s1 / n
    den = np.sqrt(np.maximum(var, 0.0)) * t_norm
    scale = max(1.0, float(np.abs(img).max()) ** 2 * n)  # FFT round-off of the sums, relative to their size
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where((den > 1e-9 * max(1.0, t_norm)) & (var > 1e-10 * scale), num / den, 0.0)
    return np.clip(out, -1.0, 1.0)


def _box_sums(a: np.ndarray, h: int, w: int) -> np.ndarray:
    """Sums over every h × w window (valid positions) by a summed-area table."""
    s = np.zeros((a.shape[0] + 1, a.shape[1] + 1))
    s[1:, 1:] = a.cumsum(0).cumsum(1)
    return s[h:, w:] - s[:-h, w:] - s[h:, :-w] + s[:-h, :-w]


# ---------------------------------------------------------------- fundamental matrix (numpy)


def _normalise(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hartley's normalisation: centroid to 0, mean distance √2. Returns (homogeneous points, T)."""
    c = x.mean(axis=0)
    d = np.sqrt(((x - c) ** 2).sum(1)).mean() or 1.0
    s = np.sqrt(2.0) / d
    t = np.array([[s, 0, -s * c[0]], [0, s, -s * c[1]], [0, 0, 1.0]])
    return np.column_stack([x, np.ones(len(x))]) @ t.T, t


def eight_point(x1: np.ndarray, x2: np.ndarray) -> np.ndarray | None:
    """The normalised 8-point fundamental matrix (Hartley 1997), rank 2 enforced; x2ᵀ F x1 = 0."""
    if len(x1) < 8:
        return None
    p1, t1 = _normalise(x1)
    p2, t2 = _normalise(x2)
    a = np.column_stack([p2[:, [0]] * p1, p2[:, [1]] * p1, p1])
    _, _, vt = np.linalg.svd(a)
    f = vt[-1].reshape(3, 3)
    u, s, vt = np.linalg.svd(f)
    f = u @ np.diag([s[0], s[1], 0.0]) @ vt
    f = t2.T @ f @ t1
    n = np.linalg.norm(f)
    return f / n if n > 0 else None


def sampson_distance(f: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """First-order geometric distance of correspondences to F (Hartley & Zisserman 2003, eq. 11.9), px."""
    h1 = np.column_stack([x1, np.ones(len(x1))])
    h2 = np.column_stack([x2, np.ones(len(x2))])
    fx1 = h1 @ f.T
    ftx2 = h2 @ f
    num = (h2 * fx1).sum(1)
    den = fx1[:, 0] ** 2 + fx1[:, 1] ** 2 + ftx2[:, 0] ** 2 + ftx2[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.sqrt(num * num / den)


def fundamental_ransac_numpy(x1, x2, threshold: float, confidence: float = 0.999, seed: int = 0,
                             max_trials: int = 5000) -> tuple[np.ndarray | None, np.ndarray]:
    """RANSAC (Fischler & Bolles 1981) over 8-point samples, refitted on all inliers."""
    x1, x2 = np.asarray(x1, float), np.asarray(x2, float)
    n = len(x1)
    if n < 8:
        return None, np.zeros(n, dtype=bool)
    rng = np.random.default_rng(seed)
    best, best_n = None, 0
    trials, t = max_trials, 0
    while t < trials:
        t += 1
        idx = rng.choice(n, 8, replace=False)
        f = eight_point(x1[idx], x2[idx])
        if f is None:
            continue
        inl = sampson_distance(f, x1, x2) < threshold
        k = int(inl.sum())
        if k > best_n:
            best, best_n = inl, k
            w = k / n
            denom = np.log(max(1e-12, 1.0 - w**8))
            trials = min(max_trials, int(np.ceil(np.log(1 - confidence) / denom)) if denom < 0 else 1)
    if best is None or best_n < 8:
        return None, np.zeros(n, dtype=bool)
    for _ in range(3):  # refit on the inliers, re-select
        f = eight_point(x1[best], x2[best])
        if f is None:
            break
        new = sampson_distance(f, x1, x2) < threshold
        if new.sum() < 8 or np.array_equal(new, best):
            best = new if new.sum() >= 8 else best
            break
        best = new
    return eight_point(x1[best], x2[best]), best


def get_backend(name: str = "auto") -> Backend:
    """``"auto"``: OpenCV where it imports (and ``AEROTRI_NO_CV2`` is not set), else numpy;
    ``"cv2"``: OpenCV or an InputError; ``"numpy"``: the fallback."""
    if name not in BACKENDS:
        raise InputError(f"matching backend must be one of {', '.join(BACKENDS)}, got {name!r}")
    if name == "numpy":
        return Backend()
    cv2 = _import_cv2()
    if cv2 is None:
        if name == "cv2":
            raise InputError("the cv2 matching backend needs OpenCV with SIFT (Debian: python3-opencv)")
        return Backend()
    return Cv2Backend(cv2)
