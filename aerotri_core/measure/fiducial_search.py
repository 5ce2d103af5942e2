"""The fiducial marks on one scan: hypotheses → refinement (no labelling: ``labelling``).

1. **Hypotheses** (:func:`hypotheses`). For each allowed orientation the calibrated marks are
   placed on the scan by the orientation and the scan resolution, the film centred. Each mark is
   searched within ± ``search_mm`` of its place on the coarse level of its look
   (``mark_looks.MarkLook.coarse_factor``) by masked normalised cross-correlation; the three best
   peaks are its candidates. Hypotheses that put marks at the same places share the searches.
   Per hypothesis one candidate per mark is chosen by a robust affine fit (:func:`robust_choice`).
2. **Refinement** (:func:`refine`). The marks of the best hypothesis on the fine level of their
   look: NCC in a small window with a parabola peak, then least-squares matching to the template
   (Grün 1985, ``correlate.lsm``: shift, affine shape, radiometry; masked like the search).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..project import Camera
from ..raster import RasterReader
from .correlate import Window, lsm, peaks, polarity_score, subpixel_peak
from .mark_looks import MarkLook, mark_outward_mm
from .matching_backend import Backend
from .templates import film_to_scan_linear

CANDIDATES = 3  # peaks kept per mark and hypothesis: the mark and two look-alikes at most
ROBUST_ROUNDS = 3  # choose, fit, re-choose: three rounds settle (each mark has ≤ CANDIDATES)
HUBER_K = 1.5  # Huber's constant, in medians of the residuals
PLACE_KEY_PX = 4.0  # places closer than this (full-resolution px)…
PLACE_KEY_MM = 0.5  # …or this on the film share one search (its window reaches ± search_mm around either)
LSM_ROOM_PX = 8  # LSM moves at most 2 px (max_shift_px) and shears a little: 8 px around the template


@dataclass
class Candidate:
    x: float  # full-resolution scan px
    y: float
    score: float  # the look's polarity score (NCC) at the coarse level


@dataclass
class Hypothesis:
    orientation: str
    choice: list[Candidate | None]
    n_found: int
    mean_score: float
    positions: np.ndarray  # (n marks, 2), NaN where missing


@dataclass
class Fine:
    x: float
    y: float
    score: float  # NCC of the mark at the fine level (LSM correlation where it converged)


@dataclass
class ScanSearch:
    """One scan with the looks of its camera's marks and its searches (cached by place and template)."""

    reader: RasterReader
    backend: Backend
    camera: Camera
    looks: dict[str, MarkLook]  # mark → look
    resolution_mm: float
    search_mm: float
    min_score: float
    polarity: str | None = None  # the request's: overrides the looks' own when given
    cache: dict = field(default_factory=dict)

    @property
    def marks(self) -> list[str]:
        return list(self.camera.fiducials_mm)

    def calibrated(self) -> np.ndarray:
        return np.array([self.camera.fiducials_mm[m] for m in self.marks])

    def polarity_of(self, look: MarkLook) -> str:
        return self.polarity if self.polarity is not None else look.polarity

    def placement(self, orientation: str) -> np.ndarray:
        """2×3: scan px = (1/res) · L · mm + centre (the film centred on the scan)."""
        lin = film_to_scan_linear(orientation) / self.resolution_mm
        return np.column_stack([lin, [self.reader.width / 2.0, self.reader.height / 2.0]])

    def outward_px(self, orientation: str, mark: str) -> np.ndarray:
        return film_to_scan_linear(orientation) @ mark_outward_mm(self.camera.fiducials_mm[mark])

    def _level(self, factor: float) -> tuple[int, float]:
        level = self.reader.level_for(factor)
        return level, self.reader.level_factor(level)[0]

    def candidates(self, orientation: str, mark: str, place_px: np.ndarray) -> list[Candidate]:
        """The best peaks of the mark's template within ± search_mm of ``place_px``."""
        look = self.looks[mark]
        outward = self.outward_px(orientation, mark)
        step = max(PLACE_KEY_PX, PLACE_KEY_MM / self.resolution_mm)
        key = (round(place_px[0] / step), round(place_px[1] / step), look.key(orientation, outward),
               self.polarity_of(look))
        if key in self.cache:
            return self.cache[key]
        level, f = self._level(look.coarse_factor(self.resolution_mm))
        t = look.template(self.resolution_mm * f, f, orientation, outward)
        radius = self.search_mm / self.resolution_mm / f + t.image.shape[0] / 2.0
        cx, cy = place_px / f
        c0, r0 = int(math.floor(cx - radius)), int(math.floor(cy - radius))
        n = int(math.ceil(2 * radius))
        data, valid = self.reader.read(c0, r0, n, n, level)
        win = data.astype(float).mean(axis=0)
        out: list[Candidate] = []
        if valid.any() and win.shape[0] > t.image.shape[0] + 2:
            win = np.where(valid, win, float(win[valid].mean()))
            surf = polarity_score(self.backend.ncc(win, t.image, t.mask), self.polarity_of(look))
            # peaks a third of the template apart: two candidates are two places, not one peak's flanks
            for r, c, v in peaks(surf, CANDIDATES, max(2, int(t.image.shape[0] // 3)), self.min_score):
                out.append(Candidate((c0 + c + t.centre[0]) * f, (r0 + r + t.centre[1]) * f, v))
        self.cache[key] = out
        return out

    def refine(self, orientation: str, mark: str, x: float, y: float) -> Fine | None:
        """The mark near (x, y) on its fine level: NCC and parabola, then least-squares matching."""
        look = self.looks[mark]
        outward = self.outward_px(orientation, mark)
        level, f = self._level(look.fine_factor(self.resolution_mm))
        _, fc = self._level(look.coarse_factor(self.resolution_mm))
        t = look.template(self.resolution_mm * f, f, orientation, outward)
        n_t = t.image.shape[0]
        # the coarse position is good to a coarse pixel or two: search ± 2 of them and 3 fine px more, with
        # room for the template's half and for LSM to move and shear it (LSM_ROOM_PX)
        radius = int(math.ceil(2 * fc / f + 3)) + n_t // 2 + LSM_ROOM_PX
        xl, yl = x / f, y / f
        c0, r0 = int(math.floor(xl)) - radius, int(math.floor(yl)) - radius
        data, valid = self.reader.read(c0, r0, 2 * radius + 1, 2 * radius + 1, level)
        if not valid.all():  # at the scan's edge: the part of the window on the scan
            rr, cc = np.flatnonzero(valid.any(axis=1)), np.flatnonzero(valid.any(axis=0))
            if len(rr) < n_t + 3 or len(cc) < n_t + 3:
                return None
            data = data[:, rr[0]:rr[-1] + 1, cc[0]:cc[-1] + 1]
            c0, r0 = c0 + int(cc[0]), r0 + int(rr[0])
        win = Window(data.astype(float).mean(axis=0), c0, r0)
        if win.data.shape[0] < n_t + 2 or win.data.shape[1] < n_t + 2:
            return None
        raw = self.backend.ncc(win.data, t.image, t.mask)
        surf = polarity_score(raw, self.polarity_of(look))
        best = peaks(surf, 1, 1)
        if not best:
            return None
        r, c, v = best[0]
        dc, dr = subpixel_peak(surf, r, c)
        fx, fy = c0 + c + dc + t.centre[0], r0 + r + dr + t.centre[1]
        sign = 1.0 if raw[r, c] >= 0 else -1.0  # a dark mark: match the template's negative
        # LSM matches the template centre (w/2, h/2); the mark is at t.centre in the template
        off = np.array(t.centre) - np.array([n_t / 2.0, n_t / 2.0])
        start = np.array([[1.0, 0.0, fx - off[0]], [0.0, 1.0, fy - off[1]]])
        res = lsm(sign * t.image, win, start, affine=True, max_shift_px=2.0, mask=t.mask)
        if res is None or not res.converged or abs(res.correlation) < self.min_score:
            return Fine(fx * f, fy * f, v)
        pos = res.affine[:, :2] @ off + res.affine[:, 2]
        if np.hypot(pos[0] - fx, pos[1] - fy) > 1.5:  # LSM wandered off the NCC peak: keep the peak
            return Fine(fx * f, fy * f, v)
        return Fine(float(pos[0]) * f, float(pos[1]) * f, abs(res.correlation))


def robust_choice(calib: np.ndarray, cands: list[list[Candidate]], gross_mm: float) -> list[Candidate | None]:
    """Per mark one candidate (or None): best scores first, then the one fitting an affine of the
    others best, reweighted (Huber), :data:`ROBUST_ROUNDS` rounds. No combinatorial search."""
    choice: list[Candidate | None] = [c[0] if c else None for c in cands]
    for _ in range(ROBUST_ROUNDS):
        have = [i for i, c in enumerate(choice) if c is not None]
        if len(have) < 3:
            return choice
        px = np.array([[c.x, c.y] for c in choice if c is not None])  # the candidates of `have`, in order
        w = np.ones(len(have))
        coef = None
        for _irls in range(5):  # Huber-weighted affine px -> mm
            a = np.column_stack([px, np.ones(len(px))])
            sw = np.sqrt(w)[:, None]
            coef, *_ = np.linalg.lstsq(a * sw, calib[have] * sw, rcond=None)
            r = np.hypot(*(a @ coef - calib[have]).T)
            k = max(HUBER_K * np.median(r), 1e-3)
            w = np.where(r <= k, 1.0, k / np.maximum(r, 1e-12))
        assert coef is not None
        new: list[Candidate | None] = []
        for i, cs in enumerate(cands):
            if not cs:
                new.append(None)
                continue
            errs = [float(np.hypot(*(np.array([c.x, c.y, 1.0]) @ coef - calib[i]))) for c in cs]
            j = int(np.argmin(errs))
            new.append(cs[j] if errs[j] < gross_mm else None)
        if new == choice:
            break
        choice = new
    return choice


def hypotheses(scan: ScanSearch, allowed: list[str]) -> list[Hypothesis]:
    """One :class:`Hypothesis` per allowed orientation (module docstring, step 1)."""
    calib = scan.calibrated()
    marks = scan.marks
    # a candidate further than this from the affine of the others is not the mark: the film's
    # non-affine deformation stays well below 0.5 mm, and 20 scan pixels cover a coarse scan's cells
    gross_mm = max(0.5, 20 * scan.resolution_mm)
    out = []
    for o in allowed:
        at = scan.placement(o)
        places = calib @ at[:, :2].T + at[:, 2]
        cands = [scan.candidates(o, marks[i], places[i]) for i in range(len(marks))]
        choice = robust_choice(calib, cands, gross_mm)
        found = [c for c in choice if c is not None]
        pos = np.array([[c.x, c.y] if c is not None else [np.nan, np.nan] for c in choice])
        out.append(Hypothesis(o, choice, len(found), float(np.mean([c.score for c in found])) if found else 0.0,
                              pos))
    return out


def best_hypothesis(hyps: list[Hypothesis]) -> Hypothesis:
    """The most marks, then the best correlation."""
    return max(hyps, key=lambda h: (h.n_found, h.mean_score))


def refine(scan: ScanSearch, hyp: Hypothesis) -> dict[tuple[float, float], Fine | None]:
    """The fine position of every place the hypothesis found a mark at (module docstring, step 2),
    keyed by the coarse place (rounded to 1/1000 px): other labellings permute the same places."""
    out: dict[tuple[float, float], Fine | None] = {}
    for mark, c in zip(scan.marks, hyp.choice):
        if c is not None:
            out[(round(c.x, 3), round(c.y, 3))] = scan.refine(hyp.orientation, mark, c.x, c.y)
    return out


def estimate_resolution_mm(camera: Camera, width: int, height: int) -> float:
    """The scan pixel on the film when not given: the marks' extent plus 5 mm on each side (the
    film's edge around the format, as scanners take it) over the scan's shorter side."""
    ext = max(float(np.abs(np.array(list(camera.fiducials_mm.values()))).max()), 1.0)
    return (2 * ext + 10.0) / min(width, height)
