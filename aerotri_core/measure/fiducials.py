"""Automatic fiducial measurement: ``measure_fiducials(FiducialRequest) -> FiducialResult``.

Per scan (each read by windows of its overviews, never whole):

1. **Hypotheses.** For each of the eight scan orientations (four turns, mirrored or not) the
   calibrated marks ``[camera.fiducials_mm]`` are placed on the scan by the orientation and the
   scan resolution (given, or estimated from the scan size and the extent of the marks), the
   film centred. Each mark gets a search window of ± ``search_mm`` around its place.
2. **Coarse search.** On the overview level where the mark is about 16 px across, normalised
   cross-correlation of the template (``templates``; drawn at that level's pixel, or the
   user's mark turned to the hypothesis) over the window; the three best peaks above
   ``min_score`` are the candidates. Hypotheses that put marks at the same places share the
   searches.
3. **Robust choice** (no combinatorial search): per hypothesis the best candidate of every
   mark, an affine fit scan px → calibrated mm, then per mark the candidate that fits it best
   (iteratively reweighted, Huber), three rounds. The hypothesis with the most marks that fit
   and the best correlation wins.
4. **Fine.** At full resolution: NCC in a small window, parabola sub-pixel, least-squares
   matching (Grün 1985, ``correlate.lsm``: shift, affine shape and radiometry) to the template.
5. **Residuals.** The interior orientation of the camera (affine by default) fitted to the
   marks (``imaging.refine.fit_interior``); each mark's residual on the film (µm); residuals
   above ``threshold_um`` (10 µm) are flagged. A mark not found is an error naming the photo
   and the mark.

**Symmetric layouts.** Marks at the corners and side midpoints of a square look the same in
all eight orientations: the marks alone cannot say which one is mark "1". Then the first photo
of each strip is taken in the orientation given (``orientation``, default "0": as scanned), and
each next photo in the orientation in which its picture agrees with its predecessor's (phase
correlation of the photo-aligned overviews, ``overview``): successive photos of a strip
overlap and are not mirrored against each other. ``orientation_from`` in the result says
which rule decided.

The fiducial table is written atomically (``results.output.write_text_files``): photo, mark,
x, y (scan px), score (NCC), res_x_um, res_y_um, flagged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..errors import Cancelled, InputError
from ..imaging.refine import InteriorOrientation, fit_interior
from ..project import Camera, CameraKind
from ..raster import RasterReader, open_raster, open_scan
from ..results.output import write_text_files
from .correlate import Window, lsm, ncc_search, peaks
from .matching_backend import Backend, get_backend
from .overview import AlignedOverview, aligned_overview, overlap_shift
from .scans import PhotoFrame, read_scan_project, write_csv_text
from .templates import ORIENTATIONS, STYLES, Template, builtin_template, film_to_scan_linear, template_from_image

COARSE_MARK_PX = 16.0  # the mark's size on the coarse level
FIDUCIAL_COLUMNS = ["photo", "mark", "x", "y", "score", "res_x_um", "res_y_um", "flagged"]


@dataclass
class FiducialRequest:
    """What to measure. Lengths in the units of their names.

    :param project: the project file (``[camera] fiducials_mm``, ``[photos] images``).
    :param template: a built-in style ("cross", "dot", "cross_in_circle", "notch"), a
        :class:`Template` (e.g. ``templates.template_from_scan`` of a clicked mark), or the path
        of a small image of one mark (centred).
    :param orientation: "auto" (see the module docstring), one of the eight orientations for
        every scan, or {photo: orientation} (photos not listed: "auto").
    :param scan_resolution_um: the scan pixel on the film; None: estimated from the scan size.
    :param out_table: where to write the fiducial table; None: the project's
        ``[measurements] fiducial_marks``; ``write=False`` writes nothing.
    """

    project: str | Path
    template: str | Path | Template = "cross"
    photos: list[str] | None = None
    orientation: str | dict[str, str] = "auto"
    first_orientation: str = "0"
    scan_resolution_um: float | None = None
    mark_size_mm: float = 2.0
    line_mm: float = 0.06
    search_mm: float = 10.0
    threshold_um: float = 10.0
    min_score: float = 0.5
    polarity: str = "auto"  # "bright", "dark" or "auto"
    out_table: str | Path | None = None
    write: bool = True
    backend: str = "auto"
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None


@dataclass
class MarkResult:
    mark: str
    x_px: float
    y_px: float
    score: float  # NCC of the template at the mark (full resolution)
    residual_um: np.ndarray  # (2,) calibrated − fitted, on the film
    flagged: bool


@dataclass
class PhotoFiducials:
    photo: str
    orientation: str  # the scan's orientation as found ("90m": turned 90°, mirrored)
    orientation_from: str  # "marks" | "content" | "given" | "first"
    resolution_um: float  # the scan pixel on the film, from the fit
    marks: list[MarkResult]
    rms_um: float
    interior: InteriorOrientation


@dataclass
class FiducialResult:
    photos: list[PhotoFiducials]
    table_path: Path | None
    backend: str
    flagged: list[tuple[str, str, float]] = field(default_factory=list)  # photo, mark, |residual| µm

    def table_rows(self) -> list[list]:
        rows = []
        for p in self.photos:
            for m in p.marks:
                rows.append([p.photo, m.mark, m.x_px, m.y_px, round(m.score, 4), float(m.residual_um[0]),
                             float(m.residual_um[1]), "true" if m.flagged else "false"])
        return rows


# ---------------------------------------------------------------- templates per level


def _template_at(req: FiducialRequest, base: Template | None, style: str | None, orientation: str,
                 pixel_mm: float, factor: float, outward_px: np.ndarray) -> Template:
    """The template as it appears at a level (pixel ``pixel_mm``, ``factor`` scan px per level px)."""
    if base is None:
        assert style is not None  # _load_template gives a style exactly when it gives no template
        return builtin_template(style, req.mark_size_mm, req.line_mm, pixel_mm, tuple(outward_px))
    t = base.oriented(orientation)
    if factor <= 1.0001:
        return t
    img = ndimage.uniform_filter(t.image, size=max(1, int(round(factor))))
    n = max(7, int(round(img.shape[0] / factor)))
    zoomed = ndimage.zoom(img, n / img.shape[0], order=1)
    s = zoomed.shape[0] / img.shape[0]
    return Template(t.name, zoomed, (t.centre[0] * s, t.centre[1] * s), orientation, False)


def _load_template(req: FiducialRequest) -> tuple[Template | None, str | None]:
    t = req.template
    if isinstance(t, Template):
        return t, None
    if isinstance(t, str) and t in STYLES:
        return None, t
    path = Path(t)
    if not path.is_file():
        raise InputError(f"fiducial template must be one of {', '.join(STYLES)} or an image file; "
                         f"{str(t)!r} is neither")
    with open_raster(path, "fiducial template") as r:
        data, _ = r.read(0, 0, r.width, r.height)
    return template_from_image(data.astype(float), path.name), None


# ---------------------------------------------------------------- search


@dataclass
class _Candidate:
    x: float  # full-resolution scan px
    y: float
    score: float


class _Scan:
    """One scan with its searches (cached by place and template)."""

    def __init__(self, reader: RasterReader, backend: Backend, req: FiducialRequest, cam: Camera,
                 base: Template | None, style: str | None, resolution_mm: float):
        self.reader, self.backend, self.req, self.cam = reader, backend, req, cam
        self.base, self.style, self.res = base, style, resolution_mm
        mark_px = req.mark_size_mm / resolution_mm
        self.level = reader.level_for(max(1.0, mark_px / COARSE_MARK_PX))
        self.factor = reader.level_factor(self.level)[0]
        self.cache: dict[tuple, list[_Candidate]] = {}

    def hypothesis_affine(self, orientation: str) -> np.ndarray:
        """2×3: scan px = (1/res) · L · mm + centre (the film centred on the scan)."""
        lin = film_to_scan_linear(orientation) / self.res
        return np.column_stack([lin, [self.reader.width / 2.0, self.reader.height / 2.0]])

    def candidates(self, orientation: str, mark_mm: np.ndarray, place_px: np.ndarray) -> list[_Candidate]:
        outward = film_to_scan_linear(orientation) @ (mark_mm / (np.hypot(*mark_mm) or 1.0))
        key_t: tuple[object, ...] = (self.style, tuple(np.round(outward, 3))) if self.base is None else (orientation,)
        if self.base is None and self.style != "notch":
            key_t = (self.style,)
        key = (round(place_px[0] / 4), round(place_px[1] / 4), key_t)
        if key in self.cache:
            return self.cache[key]
        f = self.factor
        t = _template_at(self.req, self.base, self.style, orientation, self.res * f, f, outward)
        radius = self.req.search_mm / self.res / f + t.image.shape[0] / 2.0
        cx, cy = place_px / f
        c0, r0 = int(math.floor(cx - radius)), int(math.floor(cy - radius))
        n = int(math.ceil(2 * radius))
        data, valid = self.reader.read(c0, r0, n, n, self.level)
        win = data.astype(float).mean(axis=0)
        out: list[_Candidate] = []
        if valid.any() and win.shape[0] > t.image.shape[0] + 2:
            win = np.where(valid, win, float(win[valid].mean()))
            surf = self.backend.ncc(win, t.image)
            if self.req.polarity == "auto":
                surf = np.abs(surf)
            elif self.req.polarity == "dark":
                surf = -surf
            for r, c, v in peaks(surf, 3, max(2, int(t.image.shape[0] // 3)), self.req.min_score):
                out.append(_Candidate((c0 + c + t.centre[0]) * f, (r0 + r + t.centre[1]) * f, v))
        self.cache[key] = out
        return out

    def refine(self, orientation: str, mark_mm: np.ndarray, x: float, y: float) -> tuple[float, float, float] | None:
        """Full resolution: NCC in a small window, then least-squares matching to the template."""
        outward = film_to_scan_linear(orientation) @ (mark_mm / (np.hypot(*mark_mm) or 1.0))
        t = _template_at(self.req, self.base, self.style, orientation, self.res, 1.0, outward)
        n_t = t.image.shape[0]
        radius = int(math.ceil(2 * self.factor + 3)) + n_t // 2 + 2
        c0, r0 = int(math.floor(x)) - radius, int(math.floor(y)) - radius
        data, valid = self.reader.read(c0, r0, 2 * radius + 1, 2 * radius + 1)
        if not valid.all():  # at the scan's edge: the part of the window on the scan
            rr, cc = np.flatnonzero(valid.any(axis=1)), np.flatnonzero(valid.any(axis=0))
            if len(rr) < n_t + 3 or len(cc) < n_t + 3:
                return None
            data = data[:, rr[0]:rr[-1] + 1, cc[0]:cc[-1] + 1]
            c0, r0 = c0 + int(cc[0]), r0 + int(rr[0])
        win = Window(data.astype(float).mean(axis=0), c0, r0)
        found = ncc_search(self.backend, win, t.image, centre=t.centre, polarity=self.req.polarity)
        if found is None:
            return None
        tpl = t.image if (self.req.polarity != "dark") else -t.image
        # LSM matches the template centre (w/2, h/2); the mark is at t.centre in the template
        off = np.array(t.centre) - np.array([n_t / 2.0, n_t / 2.0])
        start = np.array([[1.0, 0.0, found.x - off[0]], [0.0, 1.0, found.y - off[1]]])
        res = lsm(tpl, win, start, affine=True, max_shift_px=2.0)
        if res is None or not res.converged or abs(res.correlation) < self.req.min_score:
            return found.x, found.y, found.score
        pos = res.affine[:, :2] @ off + res.affine[:, 2]
        if np.hypot(pos[0] - found.x, pos[1] - found.y) > 1.5:
            return found.x, found.y, found.score
        return float(pos[0]), float(pos[1]), abs(res.correlation)


def _robust_choice(marks: list[str], calib: np.ndarray, cands: list[list[_Candidate]], model: str, photo: str,
                   gross_mm: float) -> list[_Candidate | None]:
    """Per mark one candidate (or None): best scores first, then the one fitting an affine of the
    others best, reweighted (Huber), three rounds. No combinatorial search."""
    choice: list[_Candidate | None] = [c[0] if c else None for c in cands]
    for _ in range(3):
        have = [i for i, c in enumerate(choice) if c is not None]
        if len(have) < 3:
            return choice
        px = np.array([[c.x, c.y] for c in choice if c is not None])  # the candidates of `have`, in order
        w = np.ones(len(have))
        for _irls in range(5):  # Huber-weighted affine px -> mm
            a = np.column_stack([px, np.ones(len(px))])
            sw = np.sqrt(w)[:, None]
            coef, *_ = np.linalg.lstsq(a * sw, calib[have] * sw, rcond=None)
            r = np.hypot(*(a @ coef - calib[have]).T)
            k = max(1.5 * np.median(r), 1e-3)
            w = np.where(r <= k, 1.0, k / np.maximum(r, 1e-12))
        new: list[_Candidate | None] = []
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


@dataclass
class _Hypothesis:
    orientation: str
    choice: list[_Candidate | None]
    n_found: int
    mean_score: float
    positions: np.ndarray  # (n marks, 2) NaN for missing


def _hypotheses(scan: _Scan, cam: Camera, allowed: list[str], photo: str) -> list[_Hypothesis]:
    marks = list(cam.fiducials_mm)
    calib = np.array([cam.fiducials_mm[m] for m in marks])
    out = []
    for o in allowed:
        at = scan.hypothesis_affine(o)
        places = calib @ at[:, :2].T + at[:, 2]
        cands = [scan.candidates(o, calib[i], places[i]) for i in range(len(marks))]
        gross = max(0.5, 20 * scan.res)
        choice = _robust_choice(marks, calib, cands, cam.interior_orientation, photo, gross)
        found = [c for c in choice if c is not None]
        pos = np.array([[c.x, c.y] if c is not None else [np.nan, np.nan] for c in choice])
        out.append(_Hypothesis(o, choice, len(found), float(np.mean([c.score for c in found])) if found else 0.0, pos))
    return out


def _same_places(a: _Hypothesis, b: _Hypothesis, tol_px: float) -> bool:
    pa = a.positions[np.isfinite(a.positions[:, 0])]
    pb = b.positions[np.isfinite(b.positions[:, 0])]
    if len(pa) != len(pb) or not len(pa):
        return False
    d = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1])
    return bool((d.min(axis=1) < tol_px).all())


def _nearest(places: dict[tuple[float, float], tuple[float, float, float]], x: float, y: float) -> tuple[float, float]:
    """The key of ``places`` nearest (x, y) (the first of equals)."""
    return min(places, key=lambda q: (q[0] - x) ** 2 + (q[1] - y) ** 2)


def _prefer_first(orients: list[str], wanted: str) -> str:
    if wanted in orients:
        return wanted
    return sorted(orients, key=lambda o: (o.endswith("m"), float(o.rstrip("m"))))[0]


# ---------------------------------------------------------------- the request


def _estimate_resolution_mm(cam: Camera, reader: RasterReader) -> float:
    ext = max(float(np.abs(np.array(list(cam.fiducials_mm.values()))).max()), 1.0)
    return (2 * ext + 10.0) / min(reader.width, reader.height)


def _fit(photo: str, cam: Camera, marks: list[str], px: np.ndarray) -> InteriorOrientation:
    calib = np.array([cam.fiducials_mm[m] for m in marks])
    return fit_interior(px, calib, cam.interior_orientation, photo, marks)


def _frame_of(photo: str, cam: Camera, io: InteriorOrientation) -> PhotoFrame:
    from ..imaging.forward import ImageModel

    return PhotoFrame(photo, ImageModel(photo=photo, camera=cam, io=io, refraction_k=0.0, curvature_c=0.0))


def measure_fiducials(request: FiducialRequest) -> FiducialResult:
    """Find every fiducial mark on every film scan of the project; write the fiducial table.

    :raises InputError: a scan missing or unreadable, a mark not found (naming photo and mark),
        bad options. :raises Cancelled: when ``request.cancel()`` returns True.
    """
    req = request
    if req.polarity not in ("bright", "dark", "auto"):
        raise InputError(f"polarity must be bright, dark or auto, got {req.polarity!r}")
    if not req.threshold_um > 0:
        raise InputError(f"threshold_um must be positive, got {req.threshold_um}")
    if req.scan_resolution_um is not None and not req.scan_resolution_um > 0:
        raise InputError(f"scan_resolution_um must be positive, got {req.scan_resolution_um}")
    project = read_scan_project(req.project)
    backend = get_backend(req.backend)
    base, style = _load_template(req)
    photos = req.photos or [p for p in project.photos if project.camera_of(p).kind == CameraKind.FILM]
    unknown = [p for p in photos if p not in project.photo_camera]
    if unknown:
        raise InputError(f"photo(s) {', '.join(unknown)} are not in the project's strips")
    for p in photos:
        if project.camera_of(p).kind != CameraKind.FILM:
            raise InputError(f"photo {p!r}: camera {project.camera_of(p).name!r} has no fiducial marks")
    hints = req.orientation if isinstance(req.orientation, dict) else {p: req.orientation for p in photos}
    for p, o in hints.items():
        if o != "auto" and o not in ORIENTATIONS:
            raise InputError(f"photo {p!r}: orientation must be auto or one of {', '.join(ORIENTATIONS)}, got {o!r}")
    if req.first_orientation not in ORIENTATIONS:
        raise InputError(f"first_orientation must be one of {', '.join(ORIENTATIONS)}, got {req.first_orientation!r}")
    strip_of = {p: s for s in project.strips for p in s.photos}
    results: list[PhotoFiducials] = []
    previous: dict[str, AlignedOverview] = {}  # strip name -> overview of the last photo done
    order = [p for p in project.photos if p in photos]
    for k, photo in enumerate(order):
        if req.cancel is not None and req.cancel():
            raise Cancelled("fiducial measurement was cancelled")
        if req.progress is not None:
            req.progress(k / max(len(order), 1), f"fiducials: photo {photo}")
        cam = project.camera_of(photo)
        path = project.image_path(photo)
        with open_scan(path, f"scan of photo {photo}") as reader:
            res_mm = (req.scan_resolution_um / 1000.0) if req.scan_resolution_um else \
                _estimate_resolution_mm(cam, reader)
            scan = _Scan(reader, backend, req, cam, base, style, res_mm)
            hint = hints.get(photo, "auto")
            allowed = list(ORIENTATIONS) if hint == "auto" else [hint]
            hyps = _hypotheses(scan, cam, allowed, photo)
            best = max(hyps, key=lambda h: (h.n_found, h.mean_score))
            marks = list(cam.fiducials_mm)
            if best.n_found < 3:
                raise InputError(
                    f"photo {photo!r}: {best.n_found} of {len(marks)} fiducial marks found on {path.name} "
                    f"(template {style or (base.name if base else '?')}, NCC ≥ {req.min_score}, search ± "
                    f"{req.search_mm:g} mm); check the template, the scan resolution or the orientation")
            tol = max(3.0, 1.0 / res_mm)
            # labellings that put the marks at the same places (a symmetric layout) and correlate about
            # as well (a clicked template turned with each labelling correlates a little differently)
            group = [h for h in hyps if h.n_found == best.n_found and _same_places(h, best, tol)
                     and h.mean_score >= best.mean_score - 0.1]
            # the fine positions of the best hypothesis' places; other labellings permute them
            fine: dict[tuple[float, float], tuple[float, float, float]] = {}
            for i, c in enumerate(best.choice):
                if c is None:
                    continue
                r = scan.refine(best.orientation, cam.fiducials_mm[marks[i]], c.x, c.y)
                if r is None:
                    raise InputError(f"photo {photo!r}: fiducial mark {marks[i]!r} at ({c.x:.1f}, {c.y:.1f}) "
                                     f"cannot be refined at full resolution (too close to the scan's edge?)")
                fine[(round(c.x, 3), round(c.y, 3))] = r

            def fine_of(h: _Hypothesis, fine=fine) -> list[tuple[float, float, float] | None]:
                """The fine positions in the labelling of hypothesis h (the same places, permuted)."""
                out: list[tuple[float, float, float] | None] = []
                for c in h.choice:
                    if c is None:
                        out.append(None)
                        continue
                    out.append(fine[_nearest(fine, c.x, c.y)])
                return out

            def io_of(pts, photo=photo, cam=cam, marks=marks) -> InteriorOrientation:
                have = [i for i, p in enumerate(pts) if p is not None]
                return _fit(photo, cam, [marks[i] for i in have], np.array([pts[i][:2] for i in have]))

            chosen, how = best, "marks"
            if len(group) > 1:
                orients = [h.orientation for h in group]
                strip = strip_of[photo].name
                if hint != "auto":
                    chosen, how = next(h for h in group if h.orientation == hint), "given"
                elif strip not in previous:
                    want = _prefer_first(orients, req.first_orientation)
                    chosen, how = next(h for h in group if h.orientation == want), "first"
                else:
                    prev_ov = previous[strip]
                    scores = []
                    for h in group:
                        ov = aligned_overview(reader, _frame_of(photo, cam, io_of(fine_of(h))), _half_extent(cam),
                                              prev_ov.mm_per_px)
                        scores.append(overlap_shift(prev_ov.data, ov.data)[2])
                    chosen, how = group[int(np.argmax(scores))], "content"
            pts = fine_of(chosen)
            missing = [m for m, p in zip(marks, pts) if p is None]
            if missing:
                raise InputError(
                    f"photo {photo!r}: fiducial mark(s) {', '.join(repr(m) for m in missing)} not found on "
                    f"{path.name} (scan {chosen.orientation}, template {style or (base.name if base else '?')}, "
                    f"NCC ≥ {req.min_score}, search ± {req.search_mm:g} mm); check the template, the scan "
                    "resolution or the orientation")
            found_pts = [p for p in pts if p is not None]  # all of pts: none is missing
            px = np.array([[p[0], p[1]] for p in found_pts])
            io = _fit(photo, cam, marks, px)
            flagged = np.hypot(*io.residual_um.T) > req.threshold_um
            mres = [MarkResult(m, float(px[i, 0]), float(px[i, 1]), float(found_pts[i][2]), io.residual_um[i],
                               bool(flagged[i])) for i, m in enumerate(marks)]
            res_um = 1000.0 * io.unit_mm()
            results.append(PhotoFiducials(photo, chosen.orientation, how, res_um, mres, io.rms_um, io))
            ov_px = _overview_mm_per_px(cam)
            previous[strip_of[photo].name] = aligned_overview(reader, _frame_of(photo, cam, io), _half_extent(cam),
                                                              ov_px)
    result = FiducialResult(results, None, backend.name)
    for pf in results:
        for m in pf.marks:
            if m.flagged:
                result.flagged.append((pf.photo, m.mark, float(np.hypot(*m.residual_um))))
    if req.write:
        target = Path(req.out_table) if req.out_table else project.fiducials_path
        if target is None:
            raise InputError("no fiducial table to write: give out_table or [measurements] fiducial_marks")
        result.table_path = write_fiducial_table(result, target, keep_other_photos=True)
    if req.progress is not None:
        req.progress(1.0, "fiducials: done")
    return result


def _half_extent(cam: Camera) -> tuple[float, float]:
    ext = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
    return ext, ext


def _overview_mm_per_px(cam: Camera) -> float:
    return 2 * _half_extent(cam)[0] / 256.0


def write_fiducial_table(result: FiducialResult, path, keep_other_photos: bool = True) -> Path:
    """Write the fiducial table atomically; rows of photos not measured now are kept from the old table."""
    path = Path(path)
    rows = result.table_rows()
    done = {p.photo for p in result.photos}
    if keep_other_photos and path.is_file():
        from ..project.tables import read_table

        t = read_table(path, ["photo", "mark", "x", "y"], "fiducial marks")
        kept = [[r.get(c, "") for c in FIDUCIAL_COLUMNS] for r in t.rows if r["photo"] not in done]
        rows = kept + rows
    write_text_files(path.parent, {path.name: write_csv_text(FIDUCIAL_COLUMNS, rows)})
    return path
