"""Fiducial templates learned from the scans, or cut from one click on one mark.

**Learned** (the default when neither the request nor the project gives the marks' look): marks
of one kind look alike — the corner marks with each other, the side marks with each other,
across all scans of a camera — while what lies around them (picture, frame, noise) differs. So,
for one kind (``mark_looks.mark_groups``):

1. the places where its marks are expected, on the first :data:`LEARN_SCANS` scans of the camera
   (every orientation, the film centred), each a window of ± ``search_mm`` on a level whose pixel
   is at most :data:`LEARN_PIXEL_MM` on the film, turned by quarter turns so that every mark
   faces the same way (its outward direction on the scan onto a canonical one);
2. candidates in one window: the strongest structures (gradient energy) at each patch size of
   :data:`PATCH_MM`;
3. each candidate patch correlated (NCC) with every other window of its kind: its **kin score**
   is the median of the best correlations; the candidate with the best kin score is the mark;
4. the template is cut there from the scan, at a level where it is at most
   ``mark_looks.FINE_MAX_PX`` across, and re-centred on its point of symmetry (where it has one).

**One click** (:class:`TemplateClick`, ``--template-from PHOTO:MARK:X,Y``, the comparator): the
clicked place is the candidate; the patch size is the one whose kin score is best (step 3); the
template is re-centred on its symmetry (a click a pixel off does not matter) — a mark without a
centre of symmetry (a notch) keeps the click as its point.

The template follows the marks' outward direction (``templates.Template.for_mark``): learned on a
left side mark, it is turned for the others. Marks are assumed mirror-symmetric about their
outward axis (a mirrored scan shows them alike).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..project import Camera
from ..raster import RasterReader
from .correlate import peaks
from .mark_looks import FINE_MAX_PX, geometric_kind, mark_outward_mm
from .matching_backend import Backend
from .templates import (
    MASK_MARGIN_PX,
    ORIENTATIONS,
    SYMMETRY_MIN,
    Template,
    film_to_scan_linear,
    quarter_turn,
    symmetric_point,
    symmetry_centre,
    template_from_image,
)

LEARN_PIXEL_MM = 0.06  # learning level: 60 µm still shows a line of 0.06 mm as a pixel; windows stay small
PATCH_MM = (1.0, 2.0, 4.0)  # patch sizes tried: real marks are 0.5–4 mm across
CANDIDATES_PER_SIZE = 5  # the strongest structures per size: the mark is among them on border or picture
LEARN_SCANS = 3  # scans a kind is learned on: three are enough to outvote a mark damaged on one
KIN_WINDOWS = 8  # other windows a candidate is compared with (the median of their correlations)
QUICK_KIN = 2  # a first look at every candidate on two of them…
PROMISING = 10  # …and the whole kin for the ten best symmetric and five others (of 2 refs × 3 sizes × 5)
LEARN_MIN_SCORE = 0.45  # a learned mark correlates at least this with its kin (median): thin lines on a busy
# picture reach ~0.5, on a plain frame 0.9; the margin over the next-best place (DISTINCT_MIN) keeps clutter out
REFERENCES = 2  # windows candidates are taken from: a mark hidden or damaged in one is found in the other
CONSENSUS_SIGMA = 3.0  # a pixel belongs to the mark where its mean over the instances is 3 σ off the ground
HIGH_PASS_PX = 3.0  # learning compares the windows less their blur over 3 px (180 µm on the film): the shading
SNAP_ROUNDS = 12  # a tapered patch moves about 2/3 of the way per round: 12 rounds leave < 1 %
NEAR_TIE = 0.05  # agreements this close are a tie (the noise of a median of a few NCCs)
DISTINCT_MIN = 0.15  # the kin's best match must beat its next-best place by this: edges slide, marks do not


@dataclass
class TemplateClick:
    """A mark clicked on a scan: the template of its kind is cut there (full-resolution scan px)."""

    photo: str
    mark: str
    x_px: float
    y_px: float


def template_click(text: str) -> TemplateClick:
    """``PHOTO:MARK:X,Y`` (the command line's ``--template-from``) → a :class:`TemplateClick`."""
    parts = text.rsplit(":", 2)
    try:
        photo, mark, xy = parts
        x, y = (float(v) for v in xy.split(","))
    except ValueError:
        raise InputError(f"a clicked mark must be PHOTO:MARK:X,Y (e.g. 1001:3:812.5,433.0), got {text!r}") from None
    return TemplateClick(photo, mark, x, y)


@dataclass
class LearnScan:
    """A scan to learn from: its reader and its resolution (estimated or given)."""

    photo: str
    reader: RasterReader
    resolution_mm: float


@dataclass
class Learned:
    template: Template
    score: float  # kin score: the median NCC with the other marks of its kind
    photo: str  # where it was cut
    mark: str | None  # the mark it was cut at, when known (a click); None: learned (any labelling)
    at_px: tuple[float, float]  # full-resolution scan px of its point there
    size_mm: float
    symmetric: bool = True  # re-centred on its centre of symmetry (else: its point is the candidate's or the click)
    window: _Window | None = field(default=None, repr=False)  # how it was made (``moved`` cuts it again):
    patch_px: tuple[float, float] = (math.nan, math.nan)  # the reference patch's centre, full resolution,
    instances: list = field(default_factory=list, repr=False)  # (kin window, the same centre on its scan),
    level: int | None = None  # the level the consensus was sampled on

    @property
    def learn_pixel_mm(self) -> float:
        """The pixel it was found with among its kin: a search on so coarse a level finds it."""
        return self.window.scan.resolution_mm * self.window.factor if self.window is not None else 0.0


def _canonical(kind: str) -> np.ndarray:
    """The outward direction every window of a kind is turned to (scan px: col right, row down)."""
    return np.array([1.0, 0.0]) if kind == "side" else np.array([1.0, -1.0]) / math.sqrt(2.0)


def _turn_square(img: np.ndarray, m: np.ndarray) -> np.ndarray:
    """A square array turned by the quarter turn m about its centre (offsets d → m·d)."""
    n = img.shape[0]
    yy, xx = np.mgrid[0:n, 0:n]
    d = np.stack([xx + 0.5 - n / 2.0, yy + 0.5 - n / 2.0])
    src = np.tensordot(np.linalg.inv(m), d, axes=1)
    jj = np.clip(np.rint(src[0] + n / 2.0 - 0.5).astype(int), 0, n - 1)
    ii = np.clip(np.rint(src[1] + n / 2.0 - 0.5).astype(int), 0, n - 1)
    return img[ii, jj]


@dataclass
class _Window:
    scan: LearnScan
    level: int
    factor: float
    centre_px: np.ndarray  # full-resolution scan px of the window's centre
    turn: np.ndarray  # scan px directions → canonical
    outward_px: np.ndarray
    data: np.ndarray  # canonical (turned), level px

    def scan_px(self, cr: np.ndarray) -> np.ndarray:
        """A canonical window position (level px, corner origin) → full-resolution scan px."""
        n = self.data.shape[0]
        d = np.linalg.inv(self.turn) @ (np.asarray(cr, float) - n / 2.0)
        return self.centre_px + d * self.factor


def _level_of(scan: LearnScan) -> tuple[int, float]:
    level = scan.reader.level_for(max(1.0, LEARN_PIXEL_MM / scan.resolution_mm))
    return level, scan.reader.level_factor(level)[0]


def _window(scan: LearnScan, centre_px: np.ndarray, outward_px: np.ndarray, kind: str,
            half_mm: float) -> _Window | None:
    level, f = _level_of(scan)
    r = int(math.ceil(half_mm / (scan.resolution_mm * f)))
    c0 = int(math.floor(centre_px[0] / f)) - r
    r0 = int(math.floor(centre_px[1] / f)) - r
    data, valid = scan.reader.read(c0, r0, 2 * r, 2 * r, level)
    if valid.mean() < 0.2:  # a window mostly off the scan: the mark's place is off it too
        return None
    img = data.astype(float).mean(axis=0)
    img = np.where(valid, img, float(img[valid].mean()))
    # high-pass: the marks' sharp lines and edges stay, the picture's smooth shading around them goes
    img = img - ndimage.gaussian_filter(img, HIGH_PASS_PX)
    m = quarter_turn(outward_px, _canonical(kind))
    centre = np.array([c0 + r, r0 + r], float) * f  # the window's centre, full-resolution px
    return _Window(scan, level, f, centre, m, outward_px, _turn_square(img, m))


def _places(scan: LearnScan, camera: Camera, marks: list[str], search_mm: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Where the kind's marks are expected on a scan under any orientation (deduplicated), with
    their outward directions on the scan."""
    out: list[tuple[np.ndarray, np.ndarray]] = []
    centre = np.array([scan.reader.width / 2.0, scan.reader.height / 2.0])
    for o in ORIENTATIONS:
        lin = film_to_scan_linear(o)
        for m in marks:
            xy = camera.fiducials_mm[m]
            place = lin @ xy / scan.resolution_mm + centre
            if all(np.hypot(*(place - p)) * scan.resolution_mm > search_mm / 2 for p, _ in out):
                out.append((place, lin @ mark_outward_mm(xy)))
    return out


def _structure_candidates(img: np.ndarray, size_px: int) -> list[tuple[float, float]]:
    """The strongest 2-D structures of a window at a patch size: maxima of the smaller eigenvalue of
    the structure tensor integrated over a sixth of the patch (Shi & Tomasi 1994) — crosses, dots,
    rings, notches and corners, not the edges (the format's edge runs past every side mark) —
    at least half a patch apart, whole patches inside the window."""
    gy, gx = np.gradient(img)
    sigma = max(1.0, size_px / 6.0)
    sxx = ndimage.gaussian_filter(gx * gx, sigma)
    syy = ndimage.gaussian_filter(gy * gy, sigma)
    sxy = ndimage.gaussian_filter(gx * gy, sigma)
    tr, det = sxx + syy, sxx * syy - sxy * sxy
    lam = tr / 2 - np.sqrt(np.maximum(tr * tr / 4 - det, 0))
    half = size_px // 2 + 1
    lam[:half], lam[-half:], lam[:, :half], lam[:, -half:] = 0, 0, 0, 0
    return [(c + 0.5, r + 0.5) for r, c, _ in peaks(lam, CANDIDATES_PER_SIZE, max(2, size_px // 2), 1e-12)]


def _snapped(img: np.ndarray, cr: tuple[float, float], size_px: int) -> tuple[tuple[float, float], float]:
    """A candidate moved onto the centre of symmetry of the patch twice its size around it, and how
    symmetric it is there (0: not at all): fiducial marks are point-symmetric (notches aside),
    clutter and the frame's corners are not; a point on a line is symmetric in its own patch and
    weakly in the doubled one, which holds the whole mark (a cross's centre: ~0.95, its arm: ~0.5).
    The patch is tapered (a Gaussian of a third of its size) and follows the point until it stops
    moving: the fixed point is the centre about which the tapered patch is symmetric."""
    n = 2 * size_px + 1
    yy, xx = np.mgrid[0:n, 0:n]
    taper = np.exp(-((xx + 0.5 - n / 2.0) ** 2 + (yy + 0.5 - n / 2.0) ** 2) / (2 * (n / 3.0) ** 2))
    start = cr
    how = 0.0
    for _ in range(SNAP_ROUNDS):
        p = _patch(img, (round(cr[0] - 0.5) + 0.5, round(cr[1] - 0.5) + 0.5), n)
        if p is None:
            return start, 0.0
        dx, dy, how = symmetry_centre((p - p.mean()) * taper)
        if how < SYMMETRY_MIN:
            return start, 0.0
        base = (round(cr[0] - 0.5) + 0.5, round(cr[1] - 0.5) + 0.5)  # the centre of the patch cut
        new = (base[0] + dx, base[1] + dy)
        if np.hypot(new[0] - start[0], new[1] - start[1]) > size_px:  # wandered off to another structure
            return start, 0.0
        step = float(np.hypot(new[0] - cr[0], new[1] - cr[1]))
        cr = new
        if step < 0.05:
            break
    return cr, how


def _kin_score(backend: Backend, patch: np.ndarray, kin: list[_Window]) -> tuple[float, float]:
    """(median best NCC of the patch in its kin windows, median margin of that best over the best
    place a patch away): a mark is alike in all its kin and nowhere else near; an edge or a line is
    alike all along itself (no margin)."""
    best, margin = [], []
    sep = max(2, patch.shape[0])
    for w in kin:
        if w.data.shape[0] <= patch.shape[0] + 2:
            continue
        top = peaks(backend.ncc(w.data, patch), 2, sep)
        if not top:
            continue
        best.append(top[0][2])
        margin.append(top[0][2] - max(top[1][2], 0.0) if len(top) > 1 else top[0][2])
    if not best:
        return -1.0, -1.0
    return float(np.median(best)), float(np.median(margin))


def _patch(img: np.ndarray, cr: tuple[float, float], size_px: int) -> np.ndarray | None:
    c0, r0 = int(math.floor(cr[0])) - size_px // 2, int(math.floor(cr[1])) - size_px // 2
    if c0 < 0 or r0 < 0 or c0 + size_px > img.shape[1] or r0 + size_px > img.shape[0]:
        return None
    p = img[r0:r0 + size_px, c0:c0 + size_px]
    return p if float(p.std()) > 0 else None


def _instances(backend: Backend, patch: np.ndarray, kin: list[_Window]) -> list[tuple[_Window, np.ndarray, float]]:
    """Where the patch lies in each kin window that shows it (NCC ≥ LEARN_MIN_SCORE): (window,
    full-resolution scan px of the patch's centre, NCC)."""
    from .correlate import subpixel_peak

    out = []
    n = patch.shape[0]
    for w in kin:
        if w.data.shape[0] <= n + 2:
            continue
        surf = backend.ncc(w.data, patch)
        top = peaks(surf, 1, 1)
        if not top or top[0][2] < LEARN_MIN_SCORE:
            continue
        r, c, v = top[0]
        dc, dr = subpixel_peak(surf, r, c)
        out.append((w, w.scan_px(np.array([c + dc + n / 2.0, r + dr + n / 2.0])), v))
    return out


def _consensus(ref: _Window, at: np.ndarray, instances, size_full: float, level: int
               ) -> tuple[np.ndarray, np.ndarray | None]:
    """The mean of the mark's instances (each normalised, turned to the reference's way) on the
    storage level, and its mask: the pixels that agree across the instances (the mark and a
    margin), None when they all do (a mark on a plain frame)."""
    from ..raster import sample

    f = ref.scan.reader.level_factor(level)[0]
    n = int(max(7, round(size_full / f))) | 1
    d = (np.arange(n) + 0.5 - n / 2.0) * f
    dx, dy = np.meshgrid(d, d)
    stack = []
    for w, point in [(ref, at)] + [(w, p) for w, p, _ in instances]:
        m = quarter_turn(ref.outward_px, w.outward_px)  # the reference's offsets on this kin's scan
        cols = point[0] + m[0, 0] * dx + m[0, 1] * dy
        rows = point[1] + m[1, 0] * dx + m[1, 1] * dy
        val, ok = sample(w.scan.reader, cols, rows, level=w.scan.reader.level_for(f))  # the scans of a camera
        # share one resolution: the reference's offsets serve them all
        if not ok.all():
            continue
        v = val.mean(axis=0)
        sd = float(v.std())
        if sd > 0:
            stack.append((v - v.mean()) / sd)
    a = np.array(stack)
    mean = a.mean(axis=0)
    if len(a) < 3:
        return mean, None
    spread = a.std(axis=0) / math.sqrt(len(a))
    contrast = np.abs(mean - np.median(mean))
    core = (contrast > CONSENSUS_SIGMA * spread) & (contrast > 0.25 * contrast.max())
    mask = ndimage.binary_dilation(core, iterations=int(MASK_MARGIN_PX))
    if not core.any() or mask.mean() > 0.9:
        return mean, None
    return mean, mask


def _cut(backend: Backend, window: _Window, cr: tuple[float, float], size_mm: float, score: float,
         mark: str | None, kin: list[_Window]) -> Learned:
    """The template at canonical window position ``cr``: the consensus of its instances in the kin
    windows, on a level where it is at most FINE_MAX_PX across, re-centred on its symmetry."""
    scan = window.scan
    at = window.scan_px(np.floor(cr) + 0.5)  # the centre of the patch cut at cr (its pixels, _patch)
    size_full = size_mm / scan.resolution_mm
    level = scan.reader.level_for(max(1.0, min(window.factor, size_full / FINE_MAX_PX)))
    n_learn = int(round(size_mm / (scan.resolution_mm * window.factor))) | 1
    c0, r0 = int(math.floor(cr[0])) - n_learn // 2, int(math.floor(cr[1])) - n_learn // 2
    patch = window.data[r0:r0 + n_learn, c0:c0 + n_learn]
    instances = _instances(backend, patch, kin) if patch.shape == (n_learn, n_learn) else []
    inst = [(w, p) for w, p, _ in instances]
    # the mark's centre from the consensus of twice the patch: a piece of a cross's arm is symmetric
    # in its own patch, the doubled patch holds the whole cross (tapered: the frame's edges at its
    # border weigh little)
    big, _ = _consensus(window, at, [(w, p, 1.0) for w, p in inst], 2.0 * size_full, level)
    n = big.shape[0]
    yy, xx = np.mgrid[0:n, 0:n]
    taper = np.exp(-((xx + 0.5 - n / 2.0) ** 2 + (yy + 0.5 - n / 2.0) ** 2) / (2 * (n / 3.0) ** 2))
    dx, dy, how = symmetry_centre((big - big.mean()) * taper)
    f = scan.reader.level_factor(level)[0]
    if how >= SYMMETRY_MIN and np.hypot(dx, dy) * f < 0.5 * size_full:
        shift = np.array([dx, dy]) * f
        inst = [(w, p + quarter_turn(window.outward_px, w.outward_px) @ shift) for w, p in inst]
        at = at + shift
    return _from_instances(window, at, inst, size_mm, level, score, mark, True)


def _from_instances(window: _Window, at: np.ndarray, instances: list[tuple[_Window, np.ndarray]], size_mm: float,
                    level: int, score: float, mark: str | None, recentre: bool) -> Learned:
    """The consensus template of the reference patch centred at ``at`` (full-resolution px) and its
    instances (where the same patch centre lies on their scans), with its point: the centre of
    symmetry (``recentre``, where it has one) or the patch's centre."""
    scan = window.scan
    f = scan.reader.level_factor(level)[0]
    image, mask = _consensus(window, at, [(w, p, 1.0) for w, p in instances], size_mm / scan.resolution_mm, level)
    t = template_from_image(image, f"learned from {scan.photo}" if mark is None else
                            f"clicked on {scan.photo} mark {mark}", "0", symmetric=False,
                            outward_px=(float(window.outward_px[0]), float(window.outward_px[1])))
    n = t.image.shape[0]
    centre, symmetric = symmetric_point(t.image, (n / 2.0, n / 2.0)) if recentre else ((n / 2.0, n / 2.0), False)
    t.centre, t.mask, t.pixel_mm = centre, mask, scan.resolution_mm * f
    point = (at[0] + (centre[0] - n / 2.0) * f, at[1] + (centre[1] - n / 2.0) * f)
    return Learned(t, score, scan.photo, mark, (float(point[0]), float(point[1])), size_mm, symmetric,
                   window, (float(at[0]), float(at[1])), instances, level)


def moved(learned: Learned, shift_px: np.ndarray) -> Learned:
    """The template cut again, centred on its point moved by ``shift_px`` (full-resolution px on the
    scan it was learned on; each instance moves by the shift turned its way): for a mark without a
    centre of symmetry whose point the layout of the other marks gives (``fiducials``)."""
    ref = learned.window
    assert ref is not None and learned.level is not None  # made by _from_instances
    at_old = np.array(learned.patch_px)
    at = np.array(learned.at_px) + np.asarray(shift_px, float)  # the new point: the new patch's centre
    inst = [(w, p + quarter_turn(ref.outward_px, w.outward_px) @ (at - at_old)) for w, p in learned.instances]
    return _from_instances(ref, at, inst, learned.size_mm, learned.level, learned.score, learned.mark, False)


def learn_kind(backend: Backend, scans: list[LearnScan], camera: Camera, kind: str, marks: list[str],
               search_mm: float, click: TemplateClick | None = None, size_mm: float | None = None,
               places: list[tuple[LearnScan, np.ndarray, np.ndarray]] | None = None) -> Learned:
    """The template of one kind of marks (module docstring); with ``click`` from that click.

    :param kind: ``corner``, ``side`` or a group name (its canonical direction: by its first mark).
    :param size_mm: the patch size when the mark's size is known; None: chosen by the kin score.
    :param places: (scan, full-resolution place, outward direction on the scan) of the kind's
        marks where they are known better than by the film centred (the layout fitted to the other
        kinds); ``search_mm`` is then the uncertainty of those places.
    """
    shape_kind = kind if kind in ("corner", "side") else geometric_kind(camera.fiducials_mm[marks[0]])
    sizes = (size_mm,) if size_mm else PATCH_MM
    half_mm = search_mm + max(sizes) / 2.0 + 1.0
    if places is None:
        places = [(scan, place, outward) for scan in scans[:LEARN_SCANS]
                  for place, outward in _places(scan, camera, marks, search_mm)]
    windows = [w for w in (_window(sc, pl, ow, shape_kind, half_mm) for sc, pl, ow in places) if w is not None]
    tried: list[tuple] = []  # (agree, distinct, size mm, window, position, symmetry)
    mark: str | None = None
    if click is not None:
        scan = next((sc for sc in scans if sc.photo == click.photo), None)
        if scan is None:
            raise InputError(f"template from a click: photo {click.photo!r} is not among the scans measured")
        at = np.array([click.x_px, click.y_px])
        centre = np.array([scan.reader.width / 2.0, scan.reader.height / 2.0])
        d = float(np.hypot(*(at - centre)))
        outward = (at - centre) / d if d > 0 else np.array([1.0, 0.0])  # the clicked mark faces away from the centre
        ref = _window(scan, at, outward, shape_kind, max(sizes) / 2.0 + 1.0)
        if ref is None:
            raise InputError(f"template from a click: ({click.x_px:g}, {click.y_px:g}) is not on the scan of "
                             f"photo {click.photo}")
        kin = [w for w in windows if not (w.scan is scan and np.hypot(*(w.centre_px - at)) * scan.resolution_mm
                                          < search_mm)][:KIN_WINDOWS]
        n = ref.data.shape[0]
        for s_mm in sizes:
            size_px = int(round(s_mm / (scan.resolution_mm * ref.factor))) | 1
            p = _patch(ref.data, (n / 2.0, n / 2.0), size_px)
            if p is not None:
                agree, distinct = _kin_score(backend, p, kin) if kin else (1.0, 1.0)
                tried.append((agree, distinct, s_mm, ref, (n / 2.0, n / 2.0), 1.0))
        mark = click.mark
    else:
        if len(windows) < 2:
            raise InputError(f"camera {camera.name!r}: the {kind} marks ({', '.join(marks)}) cannot be learned "
                             "from one place on one scan; give their shape ([camera.fiducial_mark]) or a template")
        first: list[tuple] = []  # (quick agreement, size mm, window, position, symmetry, patch, kin)
        for ref in windows[:REFERENCES]:
            kin = [w for w in windows if w is not ref][:KIN_WINDOWS]
            for s_mm in sizes:
                size_px = int(round(s_mm / (ref.scan.resolution_mm * ref.factor))) | 1
                if size_px < 7:
                    continue
                for cr0 in _structure_candidates(ref.data, size_px):
                    cr, symmetry = _snapped(ref.data, cr0, size_px)
                    p = _patch(ref.data, cr, size_px)
                    if p is not None:  # a first look on a few kin windows…
                        first.append((_kin_score(backend, p, kin[:QUICK_KIN])[0], s_mm, ref, cr, symmetry, p, kin))
        # …and the whole kin for the most promising of each class (a candidate that fails the few fails
        # the many): those with a centre of symmetry, ranked as below, and those without
        symmetric = sorted((c for c in first if c[4] > 0), key=lambda c: -c[0] * c[4])
        other = sorted((c for c in first if c[4] <= 0), key=lambda c: -c[0])
        for _quick, s_mm, ref, cr, symmetry, p, kin in symmetric[:PROMISING] + other[:PROMISING // 2]:
            tried.append((*_kin_score(backend, p, kin), s_mm, ref, cr, symmetry))
    good = [t for t in tried if t[0] >= LEARN_MIN_SCORE and (t[1] >= DISTINCT_MIN or click is not None)]
    if not good:
        got = f"best agreement {max(t[0] for t in tried):.2f}" if tried else "no candidate"
        raise InputError(f"camera {camera.name!r}: the {kind} marks ({', '.join(marks)}) could not be learned from "
                         f"the scans ({got} between marks of that kind, {LEARN_MIN_SCORE:g} needed, distinct from "
                         "their surroundings); give their shape in [camera.fiducial_mark], a template, or a click "
                         "on one mark")
    # a mark with a centre of symmetry before one without (the frame's corner, an edge), then the best
    # agreement (on a busy picture a point on a cross's arm agrees less than its centre), the larger
    # patch on a near tie (on a plain frame a piece of an arm agrees as well as the whole cross: the
    # larger patch holds the whole mark); a click likewise
    if click is None:
        sym = [t for t in good if t[5] > 0] or good

        def worth(t) -> float:  # agreement with the kin, times how symmetric (1 without any symmetric)
            return t[0] * (t[5] if t[5] > 0 else 1.0)

        top = max(worth(t) for t in sym)
        best = max((t for t in sym if worth(t) >= top - NEAR_TIE), key=lambda t: (t[2], worth(t)))
    else:
        top = max(t[0] for t in good)
        best = max((t for t in good if t[0] >= top - NEAR_TIE), key=lambda t: t[2])
    agree, _distinct, s_mm, ref, cr, _symmetry = best
    near = search_mm / ref.scan.resolution_mm  # the reference's own place (a click's window is not one of them)
    kin = [w for w in windows if not (w.scan is ref.scan and np.hypot(*(w.centre_px - ref.centre_px)) < near)]
    return _cut(backend, ref, cr, s_mm, agree, mark, kin[:KIN_WINDOWS])
