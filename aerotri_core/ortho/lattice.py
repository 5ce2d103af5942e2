"""The backward projection exact on a lattice and interpolated between, with its error measured.

An output pixel's centre (E, N) with its height H (from the surface, per pixel) goes through the
chain of ``imaging.photo.PhotoGeometry`` to scan px. Written out:

    local X = a(E, N) + H · b(E, N)       project CRS → geodetic → geocentric → local frame: for a
                                          given E, N affine in the height (geocentric is linear in
                                          the ellipsoidal height; a geoid only adds to it)
    u = A (X − C) = p(E, N) + H · q(E, N) with p = A (a − C), q = A b     (eq. 8.1's A, C the centre)
    x = −f u_x / u_z,  y = −f u_y / u_z                                    (collinearity)
    scan px = M(x, y)                     ``ImageModel.measured_from_ideal``: refraction, lens,
                                          principal point, the inverse interior orientation

p and q bend only with the map projection and the earth's curvature: they are computed exactly
at the knots of a lattice every ``step`` output pixels of a block and interpolated bilinearly;
the height enters exactly, pixel by pixel, and so does the division. M is a smooth map of the
image plane (a calibrated lens, the film's affinity): tabulated on a grid of ``lookup_mm`` and
interpolated bilinearly. (gdalwarp's approximate transformer, ``-et``, interpolates the whole
chain, DEM included, along output rows; here the DEM's own bilinear surface is never
interpolated again, so the error does not grow with the roughness of the terrain.)

The error is measured, not assumed: M's table is compared with the exact M at the centre of every
table cell when it is built (its step halved until the largest difference is below
``LOOKUP_TOLERANCE_PX``); each block's result is compared with the exact chain (the surface's own
heights, ``measured_from_local``) at the centre of every lattice cell, and the block is computed
again with half the step until the largest difference is below ``TOLERANCE_PX``; below
``MIN_STEP_PX`` the block is projected exactly, pixel by pixel. The largest difference seen is
reported (``ortho.json``: ``interpolation``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry.frames import LocalFrame
from ..geometry.lattice import Interval, lattice_nodes
from ..imaging.photo import PhotoGeometry

TOLERANCE_PX = 0.02  # the largest difference from the exact projection allowed, scan px
LOOKUP_TOLERANCE_PX = 0.002  # the part of it the image-plane table may take
AFFINE_TOLERANCE_PX = 0.005  # … and the image-plane map taken as affine over one block
START_STEP_PX = 64  # the first lattice step of a block (p, q are nearly affine: rarely refined)
MIN_STEP_PX = 4  # below: the block is projected exactly, pixel by pixel
LOOKUP_START_MM = 8.0  # the first step of the image-plane table (halved until it meets its tolerance)
LOOKUP_MARGIN_MM = 3.0  # the table reaches this far beyond the format
HEIGHT_SPAN_M = 1000.0  # b = (X(E, N, h + span) − X(E, N, h)) / span: exact where X is affine in h
CHUNK_PX = 32768  # pixels computed at a time: the temporaries stay in the cache (and below glibc's trim threshold)


class ImageTable:
    """M: ideal photo mm → measured (scan px) on a regular grid, bilinear between its nodes.

    :param geometry: the photo's chain (its ``ImageModel``).
    :param lo_mm, hi_mm: the format's box (fiducial mm; the table reaches ``LOOKUP_MARGIN_MM`` beyond).
    :param pixel_mm: a scan pixel on the photo, mm (the first step is at most 64 of them).
    """

    def __init__(self, geometry: PhotoGeometry, lo_mm: np.ndarray, hi_mm: np.ndarray, pixel_mm: float,
                 tolerance_px: float = LOOKUP_TOLERANCE_PX):
        self.model = geometry.model
        lo = np.asarray(lo_mm, float) - LOOKUP_MARGIN_MM
        hi = np.asarray(hi_mm, float) + LOOKUP_MARGIN_MM
        step = max(min(LOOKUP_START_MM, 512 * pixel_mm), 8 * pixel_mm)
        while True:
            err = self._build(lo, hi, step)
            if err <= tolerance_px or step < 8 * pixel_mm:  # a table finer than 8 scan px is no gain
                break
            step /= 2
        self.error_px = err

    def _build(self, lo: np.ndarray, hi: np.ndarray, step: float) -> float:
        nx = int(np.ceil((hi[0] - lo[0]) / step)) + 1
        ny = int(np.ceil((hi[1] - lo[1]) / step)) + 1
        xs, ys = lo[0] + step * np.arange(nx), lo[1] + step * np.arange(ny)
        gx, gy = np.meshgrid(xs, ys)
        m = self.model.measured_from_ideal(np.column_stack([gx.ravel(), gy.ravel()]))
        self.x0, self.y0, self.step, self.nx, self.ny = float(xs[0]), float(ys[0]), float(step), nx, ny
        self.tx, self.ty = m[:, 0].copy(), m[:, 1].copy()
        cx, cy = np.meshgrid(xs[:-1] + step / 2, ys[:-1] + step / 2)
        exact = self.model.measured_from_ideal(np.column_stack([cx.ravel(), cy.ravel()]))
        mx, my = self(cx.ravel(), cy.ravel())
        return float(np.hypot(mx - exact[:, 0], my - exact[:, 1]).max())

    def __call__(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured (col, row) of ideal photo mm (any shape; off the table: extrapolated linearly)."""
        u = (x - self.x0) / self.step
        v = (y - self.y0) / self.step
        iu = np.minimum(np.maximum(np.floor(u), 0), self.nx - 2)
        iv = np.minimum(np.maximum(np.floor(v), 0), self.ny - 2)
        fu, fv = u - iu, v - iv
        k = (iv * self.nx + iu).astype(np.intp)
        out = []
        for t in (self.tx, self.ty):
            a, b = t.take(k), t.take(k + 1)
            c, d = t.take(k + self.nx), t.take(k + self.nx + 1)
            ab = a + fu * (b - a)
            out.append(ab + fv * (c + fu * (d - c) - ab))
        return out[0], out[1]


@dataclass
class BlockProjection:
    """Scan px of a block's pixels (bh × bw each), whether each is in front of the camera, and how
    the block was computed."""

    col: np.ndarray
    row: np.ndarray
    front: np.ndarray
    step_px: int  # the lattice step used (0: exact, pixel by pixel)
    error_px: float  # the largest difference from the exact chain at the check points (NaN: none checked)
    checked: int  # check points compared
    no_height: np.ndarray | None = None  # pixels without a height that are in front at a height of the terrain
    # (their col, row computed there: the caller tells which of them fall on the photo); None: every pixel has one


class LatticeProjector:
    """Ground (a block of a north-up output grid with a height per pixel) → scan px, exact on a
    lattice and interpolated between; see the module docstring.

    :param geometry: the photo's chain.
    :param frame: the solve's local frame.
    :param lo_mm, hi_mm, pixel_mm: the format box and the scan pixel (``ImageTable``); the check
        compares the positions within the box only (beyond it the orthophoto has no data).
    :param height_m: a height of the terrain (the lattice's b is taken around it).
    """

    def __init__(self, geometry: PhotoGeometry, frame: LocalFrame, lo_mm, hi_mm, pixel_mm: float, height_m: float,
                 tolerance_px: float = TOLERANCE_PX):
        self.geometry, self.frame = geometry, frame
        self.lo_mm, self.hi_mm = np.asarray(lo_mm, float), np.asarray(hi_mm, float)  # the format box, fiducial mm
        self.table = ImageTable(geometry, lo_mm, hi_mm, pixel_mm)
        self.height_m = float(height_m)
        self.tolerance_px = tolerance_px
        self.a = geometry.r_image_from_local  # A, eq. 8.1
        self.c = np.asarray(geometry.oriented.centre_local, float)
        self.f = geometry.focal_mm

    def project(self, e_m: np.ndarray, n_m: np.ndarray, heights: np.ndarray, exact_heights,
                step: int = START_STEP_PX) -> BlockProjection:
        """Scan px of the pixels (E[j], N[i]) (bh × bw; ``heights`` bh × bw, NaN: none), checked at
        the lattice cells' centres against the exact chain with ``exact_heights(E, N)`` and refined
        until within the tolerance."""
        while True:
            col, row, front, unseen = self._interpolated(e_m, n_m, heights, step)
            err, n = self._check(e_m, n_m, heights, exact_heights, col, row, step)
            if err <= self.tolerance_px or n == 0:
                return BlockProjection(col, row, front, step, err if n else float("nan"), n, unseen)
            if step // 2 < MIN_STEP_PX:
                return self._exact(e_m, n_m, exact_heights, err, n)
            step //= 2

    # --- the interpolated chain --------------------------------------------------------

    def _lattice(self, e_m: np.ndarray, n_m: np.ndarray, step: int):
        kc, kr = lattice_nodes(e_m.size, step), lattice_nodes(n_m.size, step)
        ke = np.interp(kc, np.arange(e_m.size), e_m)  # nodes are pixels (every step, and the last)
        kn = np.interp(kr, np.arange(n_m.size), n_m)
        ge, gn = np.meshgrid(ke, kn)
        flat = np.column_stack([ge.ravel(), gn.ravel()])
        h0, h1 = self.height_m, self.height_m + HEIGHT_SPAN_M
        x0 = self.frame.local_from_crs(np.column_stack([flat, np.full(len(flat), h0)]))
        x1 = self.frame.local_from_crs(np.column_stack([flat, np.full(len(flat), h1)]))
        b = (x1 - x0) / HEIGHT_SPAN_M
        a = x0 - h0 * b
        p = (a - self.c) @ self.a.T  # A (a − C)
        q = b @ self.a.T  # A b
        shape = (kr.size, kc.size)
        return kc, kr, [p[:, k].reshape(shape) for k in range(3)], [q[:, k].reshape(shape) for k in range(3)]

    def _local_affine(self, p, q, heights) -> tuple[np.ndarray, float] | None:
        """M over this block as an affine map of the ideal coordinates, (2×3, its largest error in
        px), fitted to the exact M at the lattice's knots on the block's lowest and highest terrain
        (the extremes of the ideal positions the block reaches); None where nothing is in front."""
        if np.isnan(heights).all():
            return None
        xy = []
        for hh in (float(np.nanmin(heights)), float(np.nanmax(heights))):
            uz = p[2] + hh * q[2]
            ok = uz < 0
            x, y = -self.f * (p[0] + hh * q[0]) / uz, -self.f * (p[1] + hh * q[1]) / uz
            xy.append(np.column_stack([x[ok], y[ok]]))
        pts = np.vstack(xy)
        near = (pts >= self.lo_mm - LOOKUP_MARGIN_MM).all(axis=1) & (pts <= self.hi_mm + LOOKUP_MARGIN_MM).all(axis=1)
        pts = pts[near]
        if len(pts) < 3:  # the block sees (almost) nothing of the format: the table, which reaches beyond it
            return None
        exact = self.geometry.model.measured_from_ideal(pts)
        mean = pts.mean(axis=0)
        d = pts - mean  # centred: the normal equations separate into the mean and a 2 × 2
        sxx, sxy, syy = float(d[:, 0] @ d[:, 0]), float(d[:, 0] @ d[:, 1]), float(d[:, 1] @ d[:, 1])
        det = sxx * syy - sxy * sxy
        if not det > 0:
            return None
        bx, by = d[:, 0] @ exact, d[:, 1] @ exact  # (2,) each: col, row
        c1 = (syy * bx - sxy * by) / det  # closed form (numpy.linalg would wake BLAS's threads)
        c2 = (sxx * by - sxy * bx) / det
        coef = np.vstack([exact.mean(axis=0), c1, c2])  # col, row = [1, x − x̄, y − ȳ] · coef (least squares)
        fitted = coef[0] + d[:, :1] * coef[1] + d[:, 1:] * coef[2]
        err = float(np.hypot(*(fitted - exact).T).max())
        a = np.column_stack([coef[0] - mean[0] * coef[1] - mean[1] * coef[2], coef[1], coef[2]])  # (2 × 3)
        return a, err

    def _interpolated(self, e_m, n_m, heights, step):
        """Scan col, row and in front (bh × bw) of the block by the lattice; see the module docstring.

        Where M is affine within ``AFFINE_TOLERANCE_PX`` over the block (a lens of ordinary
        distortion over a few mm of the image), it folds into the collinearity: col = (a0 u_z −
        f (a1 u_x + a2 u_y)) / u_z, a ratio of two fields p + H q — no table; computed in single
        precision about the block's centre (col = col_ref + (N_c − col_ref D) / D with H − h_ref:
        each term a few hundred px·m, so float32 keeps it to 1e-4 px). Else the table, in double."""
        bh, bw = heights.shape
        kc, kr, p, q = self._lattice(e_m, n_m, step)
        none = np.isnan(heights)
        fit = self._local_affine(p, q, heights)
        affine = fit is not None and fit[1] <= AFFINE_TOLERANCE_PX
        sub = heights[::8, ::8]  # a reference height of the block: any will do, a cheap one
        h_ref = float(np.mean(sub[np.isfinite(sub)])) if np.isfinite(sub).any() else self.height_m
        if none.any():  # no height, no ground: computed at a height of the terrain, then not in front
            heights = np.where(none, h_ref, heights)
        across = Interval.between(np.arange(bw, dtype=float), kc)
        if affine:
            m = fit[0]  # type: ignore[index]
            num = [[m[k, 0] * g[2] - self.f * (m[k, 1] * g[0] + m[k, 2] * g[1]) for k in (0, 1)] for g in (p, q)]
            den = [p[2], q[2]]
            ic, ir = (len(kr) - 1) // 2, (len(kc) - 1) // 2
            d0 = den[0][ic, ir] + h_ref * den[1][ic, ir]
            ref = [(num[0][k][ic, ir] + h_ref * num[1][k][ic, ir]) / d0 for k in (0, 1)]  # col, row at the centre
            fields = [num[0][k] + h_ref * num[1][k] - ref[k] * (den[0] + h_ref * den[1]) for k in (0, 1)]
            fields += [den[0] + h_ref * den[1]]
            fields += [num[1][k] - ref[k] * den[1] for k in (0, 1)] + [den[1]]  # the H − h_ref terms
            fields = [across.along(f, 1).astype(np.float32) for f in fields]
        else:
            fields = [across.along(f, 1) for f in (*p, *q)]  # (kr × bw) each: interpolated along the rows first
        col = np.empty((bh, bw))
        row = np.empty((bh, bw))
        front = np.empty((bh, bw), bool)
        rows_per = max(1, CHUNK_PX // max(bw, 1))
        for i in range(len(kr) - 1):  # between two lattice rows: fields linear down the rows
            first, last = int(kr[i]), (int(kr[i + 1]) if i + 2 < len(kr) else bh - 1)
            if i + 2 < len(kr):
                last -= 1
            for r0 in range(first, min(last, bh - 1) + 1, rows_per):
                r1 = min(r0 + rows_per, last + 1, bh)
                if r1 <= r0:
                    continue
                t = ((np.arange(r0, r1, dtype=float) - kr[i]) / (kr[i + 1] - kr[i]))[:, None]
                if affine:
                    t = t.astype(np.float32)
                    h = np.subtract(heights[r0:r1], h_ref, dtype=np.float32)
                else:
                    h = heights[r0:r1]
                v = [f[i] + t * (f[i + 1] - f[i]) for f in fields]
                with np.errstate(invalid="ignore", divide="ignore"):
                    if affine:
                        uz = v[2] + h * v[5]  # the denominator, u_z (m)
                        fr = uz < 0  # in front of the camera
                        w = np.float32(1.0) / uz  # (not in front: any value, masked by ``front``)
                        col[r0:r1] = ref[0] + (v[0] + h * v[3]) * w
                        row[r0:r1] = ref[1] + (v[1] + h * v[4]) * w
                    else:
                        uz = v[2] + h * v[5]  # u = p + H q
                        fr = uz < 0
                        s = np.where(fr, -self.f / uz, 0.0)  # collinearity: (x, y) = −f (u_x, u_y) / u_z
                        col[r0:r1], row[r0:r1] = self.table((v[0] + h * v[3]) * s, (v[1] + h * v[4]) * s)
                front[r0:r1] = fr
        unseen = None
        if none.any():  # no height: not in front; where it would be at h_ref, said so (the pixels without height)
            unseen = front & none
            front &= ~none
        return col, row, front, unseen

    # --- the check and the exact chain -------------------------------------------------

    def _check(self, e_m, n_m, heights, exact_heights, col, row, step) -> tuple[float, int]:
        """The largest difference (px) between the block's result and the exact chain at the
        centres of the lattice cells (the pixel at or just before each centre), and how many."""
        kc, kr = lattice_nodes(e_m.size, step), lattice_nodes(n_m.size, step)
        ic = np.unique(np.floor(0.5 * (kc[:-1] + kc[1:])).astype(int))
        ir = np.unique(np.floor(0.5 * (kr[:-1] + kr[1:])).astype(int))
        ic, ir = ic[(ic >= 0) & (ic < e_m.size)], ir[(ir >= 0) & (ir < n_m.size)]
        ge, gn = np.meshgrid(e_m[ic], n_m[ir])
        h = exact_heights(ge.ravel(), gn.ravel())
        ok = np.isfinite(h) & np.isfinite(heights[np.ix_(ir, ic)].ravel())
        if not ok.any():
            return 0.0, 0
        local = self.frame.local_from_crs(np.column_stack([ge.ravel()[ok], gn.ravel()[ok], h[ok]]))
        exact, front = self.geometry.measured_from_local(local)
        on = front.copy()  # only where the photo can see: within the format (its data are masked beyond)
        if on.any():
            fid = self.geometry.model.fiducial_mm_from_measured(exact[on])
            on[on] = ((fid >= self.lo_mm).all(axis=1) & (fid <= self.hi_mm).all(axis=1))
        got = np.column_stack([col[np.ix_(ir, ic)].ravel()[ok], row[np.ix_(ir, ic)].ravel()[ok]])
        d = np.hypot(*(got[on] - exact[on]).T)
        return (float(d.max()) if d.size else 0.0), int(d.size)

    def exact(self, e_m: np.ndarray, n_m: np.ndarray, exact_heights) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The exact chain, pixel by pixel: scan col, row (bh × bw) and in front."""
        ge, gn = np.meshgrid(e_m, n_m)
        h = exact_heights(ge.ravel(), gn.ravel())
        ok = np.isfinite(h)
        col = np.full(h.size, np.nan)
        row = np.full(h.size, np.nan)
        front = np.zeros(h.size, bool)
        if ok.any():
            local = self.frame.local_from_crs(np.column_stack([ge.ravel()[ok], gn.ravel()[ok], h[ok]]))
            m, fr = self.geometry.measured_from_local(local)
            col[ok], row[ok], front[ok] = m[:, 0], m[:, 1], fr
        shape = ge.shape
        return col.reshape(shape), row.reshape(shape), front.reshape(shape)

    def _exact(self, e_m, n_m, exact_heights, err, n) -> BlockProjection:
        col, row, front = self.exact(e_m, n_m, exact_heights)
        none = np.isnan(col)  # no height (``exact``): projected at a height of the terrain to tell where they fall
        unseen = None
        if none.any():
            ge, gn = np.meshgrid(e_m, n_m)
            local = self.frame.local_from_crs(np.column_stack([ge[none], gn[none], np.full(int(none.sum()),
                                                                                             self.height_m)]))
            m, fr = self.geometry.measured_from_local(local)
            col[none], row[none] = m[:, 0], m[:, 1]
            unseen = np.zeros(col.shape, bool)
            unseen[none] = fr
        return BlockProjection(col, row, front, 0, 0.0, n, unseen)
