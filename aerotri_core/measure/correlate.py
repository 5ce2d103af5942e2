"""Image correlation on in-memory windows: NCC peaks, sub-pixel peaks, least-squares matching.

No file access here: callers read windows through ``aerotri_core.raster`` and pass arrays with
their origin (:class:`Window`). Pixel convention (docs/CONVENTIONS.md): x = column, y = row,
origin at the top-left corner of the top-left pixel; the centre of pixel (c, r) is (c + ½, r + ½).

* Normalised cross-correlation (NCC) surfaces come from the backend (``matching_backend``);
  ``peaks`` picks the best local maxima, ``subpixel_peak`` fits a parabola through the peak
  and its neighbours along each axis (the usual three-point estimator, e.g. Förstner 1982).
* ``ncc_search`` finds a template in a window: integer NCC peak + parabola.
* ``lsm`` is least-squares matching after Grün (1985, "Adaptive least squares correlation: a
  powerful image matching technique", South African Journal of Photogrammetry, Remote Sensing
  and Cartography 14(3), 175–187): the template f and the search image g are related by a
  geometric affine transformation and a linear radiometric one,
  ``f(x, y) + e = r0 + r1 · g(a0 + a1 x + a2 y, b0 + b1 x + b2 y)``, solved by Gauss–Newton
  with the gradients of g; the position of the template centre in g, its precision from the
  a-posteriori covariance, and the correlation of the matched patches are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .matching_backend import Backend


@dataclass
class Window:
    """An image window in memory: ``data`` (h × w float) whose pixel (0, 0) is image pixel
    (``col0``, ``row0``); ``valid`` marks real pixels (None: all)."""

    data: np.ndarray
    col0: int
    row0: int
    valid: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.data.shape

    def sample(self, x: np.ndarray, y: np.ndarray, gradients: bool = False):
        """Bilinear values at image positions (x, y) (any shape); NaN outside the window.

        With ``gradients`` also ∂g/∂x, ∂g/∂y (central differences of the window, bilinear)."""
        u = np.asarray(x, float) - self.col0 - 0.5
        v = np.asarray(y, float) - self.row0 - 0.5
        h, w = self.data.shape
        inside = (u >= 0) & (v >= 0) & (u <= w - 1) & (v <= h - 1)
        i0 = np.clip(np.floor(v).astype(int), 0, h - 2)
        j0 = np.clip(np.floor(u).astype(int), 0, w - 2)
        tv, tu = v - i0, u - j0

        def bil(a):
            return ((1 - tv) * ((1 - tu) * a[i0, j0] + tu * a[i0, j0 + 1])
                    + tv * ((1 - tu) * a[i0 + 1, j0] + tu * a[i0 + 1, j0 + 1]))

        val = np.where(inside, bil(self.data), np.nan)
        if self.valid is not None:
            ok = self.valid[i0, j0] & self.valid[i0 + 1, j0 + 1] & self.valid[i0, j0 + 1] & self.valid[i0 + 1, j0]
            val = np.where(ok, val, np.nan)
        if not gradients:
            return val
        gy, gx = np.gradient(self.data)
        return val, np.where(inside, bil(gx), np.nan), np.where(inside, bil(gy), np.nan)


def subpixel_peak(surface: np.ndarray, r: int, c: int) -> tuple[float, float]:
    """Sub-pixel (dc, dr) offset of a peak at (r, c): a parabola through three values per axis."""
    def vertex(a, b, cc):
        den = a - 2 * b + cc
        return 0.0 if den >= 0 else float(np.clip(0.5 * (a - cc) / den, -0.5, 0.5))

    h, w = surface.shape
    dc = vertex(surface[r, c - 1], surface[r, c], surface[r, c + 1]) if 0 < c < w - 1 else 0.0
    dr = vertex(surface[r - 1, c], surface[r, c], surface[r + 1, c]) if 0 < r < h - 1 else 0.0
    return dc, dr


def peaks(surface: np.ndarray, n: int, min_distance: int, min_value: float = -1.0) -> list[tuple[int, int, float]]:
    """The ``n`` best local maxima (row, col, value), at least ``min_distance`` apart (Chebyshev),
    ≥ ``min_value``: greedily the highest, then the highest beyond ``min_distance`` of those taken."""
    s = np.where(np.isfinite(surface), surface, -np.inf).astype(float, copy=True)
    out: list[tuple[int, int, float]] = []
    d = max(int(min_distance), 1)
    while len(out) < n:
        k = int(np.argmax(s))
        v = float(s.flat[k])
        if not v >= min_value or v == -np.inf:
            break
        r, c = divmod(k, s.shape[1])
        out.append((r, c, v))
        s[max(0, r - d + 1):r + d, max(0, c - d + 1):c + d] = -np.inf
    return out


POLARITIES = ("bright", "dark", "auto")


def polarity_score(surface: np.ndarray, polarity: str) -> np.ndarray:
    """An NCC surface as the score of a mark of that polarity: ``bright`` (as the template: mark 1
    on ground 0) the NCC itself, ``dark`` its negative, ``auto`` either (|NCC|). The one place
    polarity is mapped; anything else is an error, never silently "bright"."""
    if polarity == "bright":
        return surface
    if polarity == "dark":
        return -surface
    if polarity == "auto":
        return np.abs(surface)
    raise InputError(f"polarity must be one of {', '.join(POLARITIES)}, got {polarity!r}")


@dataclass
class SearchResult:
    """Where a template was found in a window: the image position of the template's centre."""

    x: float
    y: float
    score: float  # NCC at the peak
    second: float  # NCC of the best other local maximum (−1: none)


def ncc_search(backend: Backend, window: Window, template: np.ndarray, min_distance: int = 3,
               centre: tuple[float, float] | None = None, polarity: str = "bright",
               mask: np.ndarray | None = None) -> SearchResult | None:
    """The template's best position in the window: NCC peak, parabola sub-pixel; None if it does not fit.

    :param centre: the matched point in template pixels (default: its centre w/2, h/2).
    :param polarity: "bright" (as the template), "dark" (its negative) or "auto" (either: |NCC|).
    :param mask: where the template counts (masked NCC), None: all of it.
    """
    th, tw = template.shape
    cx, cy = centre if centre is not None else (tw / 2.0, th / 2.0)
    if window.data.shape[0] < th + 2 or window.data.shape[1] < tw + 2:
        return None
    surf = polarity_score(backend.ncc(window.data, template, mask), polarity)
    best = peaks(surf, 2, max(min_distance, 1))
    if not best:
        return None
    r, c, v = best[0]
    dc, dr = subpixel_peak(surf, r, c)
    second = best[1][2] if len(best) > 1 else -1.0
    return SearchResult(window.col0 + c + dc + cx, window.row0 + r + dr + cy, v, second)


@dataclass
class LsmResult:
    """Least-squares matching: where the template's centre lies in the search image."""

    x: float
    y: float
    affine: np.ndarray  # 2×3: search (x, y) = A · (template offset from its centre) + t
    radiometry: tuple[float, float]  # r0, r1
    sigma_xy_px: tuple[float, float]  # a-posteriori precision of x, y
    correlation: float  # NCC of the template and the resampled search patch
    iterations: int
    converged: bool
    last_shift_px: float = float("nan")  # the size of the last update of the position


def lsm(template: np.ndarray, search: Window, affine0: np.ndarray, max_iterations: int = 40,
        affine: bool = True, tolerance_px: float = 1e-3, max_shift_px: float | None = None,
        mask: np.ndarray | None = None) -> LsmResult | None:
    """Least-squares matching (Grün 1985) of ``template`` into ``search``.

    :param template: h × w grey values; its centre (w/2, h/2 in its own corner-origin pixels) is
        the point matched.
    :param affine0: 2×3 start of the geometric transformation: search position
        = A · (template pixel centre − template centre) + t; t is the start position of the point.
    :param affine: estimate the full affine (6 parameters) or a shift only (2).
    :param max_shift_px: give up when the point moves further than this from its start.
    :param mask: the template pixels that take part (h × w bool; None: all).
    :returns: None when the patch leaves the search window or the normal equations are singular.
    """
    f = np.asarray(template, float)
    h, w = f.shape
    yy, xx = np.mgrid[0:h, 0:w]
    dx = (xx + 0.5 - w / 2.0).ravel()
    dy = (yy + 0.5 - h / 2.0).ravel()
    fv = f.ravel()
    if mask is not None:
        keep = np.asarray(mask, bool).ravel()
        dx, dy, fv = dx[keep], dy[keep], fv[keep]
    p = np.array(affine0, dtype=float).copy()  # [[a1, a2, a0], [b1, b2, b0]]
    start = p[:, 2].copy()
    r0, r1 = 0.0, 1.0
    converged = False
    it = 0
    sigma0, cov = np.nan, None
    last = np.nan
    for it in range(1, max_iterations + 1):
        gx_pos = p[0, 0] * dx + p[0, 1] * dy + p[0, 2]
        gy_pos = p[1, 0] * dx + p[1, 1] * dy + p[1, 2]
        g, gx, gy = search.sample(gx_pos, gy_pos, gradients=True)
        if not np.isfinite(g).all():
            return None
        if it == 1:  # radiometric start: match mean and spread
            sg, sf = g.std(), fv.std()
            r1 = sf / sg if sg > 0 else 1.0
            r0 = fv.mean() - r1 * g.mean()
        resid = fv - (r0 + r1 * g)
        cols = [np.ones_like(g), g, r1 * gx, r1 * gy]
        if affine:
            cols += [r1 * gx * dx, r1 * gx * dy, r1 * gy * dx, r1 * gy * dy]
        a = np.column_stack(cols)
        n = a.T @ a
        try:
            cond = np.linalg.cond(n)
            if not np.isfinite(cond) or cond > 1e14:
                return None
            delta = np.linalg.solve(n, a.T @ resid)
        except np.linalg.LinAlgError:
            return None
        r0 += delta[0]
        r1 += delta[1]
        p[0, 2] += delta[2]
        p[1, 2] += delta[3]
        if affine:
            p[0, 0] += delta[4]
            p[0, 1] += delta[5]
            p[1, 0] += delta[6]
            p[1, 1] += delta[7]
        dof = max(len(fv) - len(delta), 1)
        v = resid - a @ delta
        sigma0 = float(np.sqrt((v @ v) / dof))
        cov = np.linalg.inv(n) * sigma0**2
        if max_shift_px is not None and np.hypot(*(p[:, 2] - start)) > max_shift_px:
            return None
        last = float(np.abs(delta[2:4]).max())
        if last < tolerance_px and (not affine or np.abs(delta[4:]).max() < 1e-4):
            converged = True
            break
    gx_pos = p[0, 0] * dx + p[0, 1] * dy + p[0, 2]
    gy_pos = p[1, 0] * dx + p[1, 1] * dy + p[1, 2]
    g = search.sample(gx_pos, gy_pos)
    if not np.isfinite(g).all():
        return None
    fc, gc = fv - fv.mean(), g - g.mean()
    den = np.sqrt((fc @ fc) * (gc @ gc))
    corr = float(fc @ gc / den) if den > 0 else 0.0
    sx = float(np.sqrt(cov[2, 2])) if cov is not None else np.nan
    sy = float(np.sqrt(cov[3, 3])) if cov is not None else np.nan
    return LsmResult(float(p[0, 2]), float(p[1, 2]), p, (float(r0), float(r1)), (sx, sy), corr, it, converged, last)


def warp_patch(window: Window, centre_xy: np.ndarray, linear: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """A size = (h, w) patch resampled from ``window``: patch pixel offsets d from the patch centre
    map to window positions centre + linear · d (NaN where outside)."""
    h, w = size
    yy, xx = np.mgrid[0:h, 0:w]
    dx = xx + 0.5 - w / 2.0
    dy = yy + 0.5 - h / 2.0
    x = centre_xy[0] + linear[0, 0] * dx + linear[0, 1] * dy
    y = centre_xy[1] + linear[1, 0] * dx + linear[1, 1] * dy
    return window.sample(x, y)
