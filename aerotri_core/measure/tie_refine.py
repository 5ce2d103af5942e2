"""Tie points, step 4: a chosen track refined at full resolution.

The patch around the point on the photo where it lies nearest the centre (the master) is matched
into each other photo of the track: NCC on a patch of that photo resampled into the master's
geometry, then least-squares matching (Grün 1985, ``correlate.lsm``: affine + radiometric) to
sub-pixel. Both start from the **pair's matched transformation** — the affine of the overview
matches around the point (``tie_pairs.PairMatches.linear_mm``), carried into scan pixels by the
two photos' frames — so a photo of a strip flown the other way (turned 180° against the master),
or of a cross strip (90°), is resampled the right way round. Where the two photos were not
matched directly, the transformation is chained through a third photo of the track; only a track
with no such chain starts from the photos' mm frames taken as alike. Observations that do not
converge, move too far or correlate below ``min_correlation`` are dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .correlate import Window, lsm, ncc_search, warp_patch
from .matching_backend import Backend
from .tie_pairs import PairMatches, Photos
from .tie_tracks import Track

NCC_SLACK = 0.1  # the NCC start may correlate this much less than min_correlation: LSM improves on it
SETTLED_PX = 0.01  # an LSM whose last step moved the point less than this has settled
LSM_MAX_SHIFT_PX = 2.5  # LSM starts within a pixel or two of the NCC peak; further is a different place


@dataclass
class TiePoint:
    """One ground point: its scan px on each photo; the master photo whose patch was matched."""

    point: str
    xy_px: dict[str, np.ndarray]
    master: str
    correlation: float  # the smallest LSM correlation of its observations
    sigma_px: float  # the largest a-posteriori std of its LSM positions


class PairGeometry:
    """The matched transformations of the pairs: mm of one photo → mm of another, locally."""

    def __init__(self, matches: list[PairMatches]):
        self.by_pair = {(m.a, m.b): m for m in matches}

    def linear_mm(self, a: str, b: str, xy_a_mm: np.ndarray, xy_b_mm: np.ndarray) -> np.ndarray | None:
        """d mm_b / d mm_a at a point (xy_a on a, xy_b on b) from the matches of (a, b) or (b, a)."""
        m = self.by_pair.get((a, b))
        if m is not None:
            return m.linear_mm(xy_a_mm)
        m = self.by_pair.get((b, a))
        if m is not None:
            lin = m.linear_mm(xy_b_mm)
            return np.linalg.inv(lin) if lin is not None else None
        return None

    def along(self, track: Track, a: str, b: str) -> np.ndarray | None:
        """d mm_b / d mm_a at the track's point: directly, or chained through one of its other photos."""
        xy = track.xy_mm
        lin = self.linear_mm(a, b, xy[a], xy[b])
        if lin is not None:
            return lin
        for c in xy:
            if c in (a, b):
                continue
            first, second = self.linear_mm(a, c, xy[a], xy[c]), self.linear_mm(c, b, xy[c], xy[b])
            if first is not None and second is not None:
                return second @ first
        return None


def refine_track(photos: Photos, backend: Backend, geometry: PairGeometry, track: Track, template_px: int,
                 min_correlation: float) -> TiePoint | None:
    """The track's point on each of its photos at full resolution (module docstring); None when it
    is left on fewer than two photos."""
    # master: the photo where the point lies nearest the centre
    master = min(track.xy_mm, key=lambda p: float(np.hypot(*track.xy_mm[p])))
    fm = photos.frames[master]
    n = int(template_px) | 1
    pm = fm.px_from_mm(track.xy_mm[master][None])[0]
    c0, r0 = int(round(pm[0] - n / 2.0)), int(round(pm[1] - n / 2.0))
    data, valid = photos.reader(master).read(c0, r0, n, n)
    if not valid.all():
        return None
    tpl = data.astype(float).mean(axis=0)
    if float(tpl.std()) < 1.0:  # a flat patch (one grey value ± quantisation) cannot be matched
        return None
    centre_m = np.array([c0 + n / 2.0, r0 + n / 2.0])
    centre_mm = fm.mm_from_px(centre_m[None])[0]
    lm = fm.linear_mm_per_px(centre_m)
    obs = {master: centre_m}
    corr, sig = [], []
    s_px = photos.s / math.sqrt(abs(np.linalg.det(lm)))  # an overview px in master scan px
    for p, xy_mm in track.xy_mm.items():
        if p == master:
            continue
        fp = photos.frames[p]
        rel = geometry.along(track, master, p)  # d mm_p / d mm_master: the pair's matched transformation
        if rel is None:
            rel = np.eye(2)  # no chain to it: the mm frames taken as alike
        # predicted: the track's overview position moved by the master's rounding, the pair's way
        pred_mm = xy_mm + rel @ (centre_mm - track.xy_mm[master])
        pp = fp.px_from_mm(pred_mm[None])[0]
        lp = fp.linear_mm_per_px(pp)
        j = np.linalg.solve(lp, rel @ lm)  # master px → p px
        # the overview position is good to an overview px or two: search ± 2 of them and 3 px more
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
        if found is None or found.score < min_correlation - NCC_SLACK:
            continue
        d = np.array([found.x - m / 2.0, found.y - m / 2.0])
        start = pp + j @ d
        res = lsm(tpl, win, np.column_stack([j, start]), affine=True, max_shift_px=LSM_MAX_SHIFT_PX)
        # converged, or settled: on real photos the shape parameters may keep trembling at 1e-4 while
        # the position no longer moves (SETTLED_PX)
        if res is None or not (res.converged or res.last_shift_px < SETTLED_PX) or res.correlation < min_correlation:
            continue
        obs[p] = np.array([res.x, res.y])
        corr.append(res.correlation)
        sig.append(max(res.sigma_xy_px))
    if len(obs) < 2:
        return None
    return TiePoint("", obs, master, float(min(corr)), float(max(sig)))
