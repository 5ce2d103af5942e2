"""Automatic fiducial measurement: ``measure_fiducials(FiducialRequest) -> FiducialResult``.

The driver reads as its steps:

* **looks** (:func:`_looks`): how each mark looks — the request's template (a command-line style,
  an image, a :class:`~.templates.Template`), else the camera's ``[camera.fiducial_mark]`` (a
  built-in shape with the certificate's dimensions, or an image), else **learned from the scans**
  (``learn``; a :class:`~.learn.TemplateClick` gives the template of its kind from one click).
  Marks of one kind share a look (``mark_looks``: corner and side marks apart, or the project's
  groups); every look used is in ``FiducialResult.templates``.
* per scan (each read by windows of its overviews, never whole; ``fiducial_search``):
  **hypotheses** (each orientation places the calibrated marks, the film centred; a masked
  NCC search per mark on its coarse level; a robust affine choice) → **refinement** (the best
  hypothesis' marks on their fine level: NCC, parabola, least-squares matching) →
  **labelling** (``labelling``: which mark is which when the layout is symmetric — given, the
  fit, a frame feature, the picture, the first photo's orientation) → the interior orientation
  (``imaging.refine.fit_interior``) and each mark's residual on the film; residuals above
  ``threshold_um`` are flagged. A mark not found is an error naming the photo and the mark.

The fiducial table is written atomically (``results.output.write_text_files``): photo, mark,
x, y (scan px), score (NCC), res_x_um, res_y_um, flagged.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import Cancelled, InputError
from ..imaging.refine import InteriorOrientation, fit_interior
from ..project import Camera, CameraKind
from ..project.model import MarkShape
from ..raster import RasterReader, open_raster
from ..results.output import write_text_files
from .correlate import POLARITIES
from .fiducial_search import (
    Hypothesis,
    ScanSearch,
    best_hypothesis,
    estimate_resolution_mm,
    hypotheses,
    refine,
)
from .gates import MAX_ARRAY_MB, check_fiducial_request, interior_gate, resolution_gate, size_gate
from .labelling import Labelling, decide, fine_in, fit_labelling, symmetric_group
from .learn import Learned, LearnScan, TemplateClick, learn_kind, moved
from .mark_looks import MarkLook, mark_groups, mark_outward_mm
from .matching_backend import Backend, get_backend
from .overview import AlignedOverview, aligned_overview, overlap_shift
from .scans import (
    PhotoFrame,
    ProjectScans,
    ScanProject,
    ScanSource,
    format_half_extent_mm,
    read_scan_project,
    write_csv_text,
)
from .templates import (
    ORIENTATIONS,
    STYLES,
    Template,
    draw_shape,
    film_to_scan_linear,
    legacy_shape,
    quarter_turn,
    template_from_image,
)

FIDUCIAL_COLUMNS = ["photo", "mark", "x", "y", "score", "res_x_um", "res_y_um", "flagged"]
TEMPLATE_CHOICES = (*STYLES, "learn")  # the request's template by name (None: the project's, else learned)
OVERVIEW_PX = 256  # the photo-aligned overview the content rule compares: the format in 256 px
FRAME_BAND_MM = (4.0, 12.0)  # the frame band the feature rule compares: clear of the format edge (~2 mm past the marks)


@dataclass
class FiducialRequest:
    """What to measure. Lengths in the units of their names.

    :param project: the project file (``[camera] fiducials_mm``, ``[photos] images``).
    :param template: None (default): the camera's ``[camera.fiducial_mark]``, else learned from the
        scans; a command-line style ("cross", "dot", "cross_in_circle", "notch": with
        ``mark_size_mm`` and ``line_mm``), "learn" (learned even where the project gives a shape),
        a :class:`Template`, or the path of a small image of one mark (centred, orientation 0).
    :param template_from: a click on one mark: the template of that mark's kind is cut there.
    :param orientation: "auto" (see ``labelling``), one of the eight orientations for every scan,
        or {photo: orientation} (photos not listed: "auto").
    :param scan_resolution_um: the scan pixel on the film; None: estimated from the scan size.
    :param polarity: None or "auto": each look's own (the project's ``polarity``, auto by default);
        "bright" or "dark" for every mark.
    :param backend: "auto", "cv2", "numpy" or a :class:`Backend`.
    :param scans: where the scans come from (None: the project's ``[photos] images``).
    :param out_table: where to write the fiducial table; None: the project's
        ``[measurements] fiducial_marks``; ``write=False`` writes nothing.
    :param check_interior: the interior orientation's gate (``[adjustment] interior_tolerance_um``,
        as ``run``'s): a photo whose marks do not fit is an error and nothing is written. False
        (the comparator): the marks are returned whatever their fit, flagged, for a person to
        re-click; ``check_fiducial_fits`` applies the gate before the table is written.
    """

    project: str | Path
    template: str | Path | Template | None = None
    photos: list[str] | None = None
    orientation: str | dict[str, str] = "auto"
    first_orientation: str = "0"
    scan_resolution_um: float | None = None
    mark_size_mm: float = 2.0
    line_mm: float = 0.06
    search_mm: float = 10.0
    threshold_um: float = 10.0
    min_score: float = 0.5
    polarity: str | None = "auto"
    template_from: TemplateClick | None = None
    out_table: str | Path | None = None
    write: bool = True
    backend: str | Backend = "auto"
    scans: ScanSource | None = None
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None
    max_array_mb: float = MAX_ARRAY_MB
    check_interior: bool = True


@dataclass
class MarkResult:
    mark: str
    x_px: float
    y_px: float
    score: float  # NCC of the template at the mark (fine level)
    residual_um: np.ndarray  # (2,) calibrated − fitted, on the film
    flagged: bool


@dataclass
class PhotoFiducials:
    photo: str
    orientation: str  # the scan's orientation as found ("90m": turned 90°, mirrored)
    orientation_from: str  # "marks" | "given" | "fit" | "feature" | "content" | "first"
    resolution_um: float  # the scan pixel on the film, from the fit
    marks: list[MarkResult]
    rms_um: float
    interior: InteriorOrientation
    orientation_note: str = ""  # why that orientation (labelling.decide)


@dataclass
class MarkTemplate:
    """The template one kind of marks was measured with (the comparator shows it)."""

    camera: str
    kind: str  # "all" (the request's one template), "corner", "side" or a [camera.fiducial_mark] group
    marks: list[str]
    source: str  # "request" | "project" | "click" | "learned"
    template: Template | None  # an image (learned, clicked, a file); None: a built-in shape
    shape: MarkShape | None
    score: float = math.nan  # learned or clicked: the median NCC with the other marks of its kind
    photo: str | None = None  # learned or clicked: the scan it was cut from…
    at_px: tuple[float, float] | None = None  # …and where
    note: str = ""  # how its point was placed where that is not its centre of symmetry

    def image(self, pixel_mm: float | None = None) -> np.ndarray:
        """What the template looks like (a built-in shape drawn at ``pixel_mm``, default 1/20 of its size)."""
        if self.template is not None:
            return self.template.image
        assert self.shape is not None
        from .templates import extent_mm

        return draw_shape(self.shape, pixel_mm or extent_mm(self.shape) / 10.0).image


@dataclass
class FiducialResult:
    photos: list[PhotoFiducials]
    table_path: Path | None
    backend: str
    flagged: list[tuple[str, str, float]] = field(default_factory=list)  # photo, mark, |residual| µm
    templates: list[MarkTemplate] = field(default_factory=list)

    def table_rows(self) -> list[list]:
        rows = []
        for p in self.photos:
            for m in p.marks:
                rows.append([p.photo, m.mark, m.x_px, m.y_px, round(m.score, 4), float(m.residual_um[0]),
                             float(m.residual_um[1]), "true" if m.flagged else "false"])
        return rows


# ---------------------------------------------------------------- checks and choices


@dataclass
class _Settings:
    """The request, checked: photos in order, hints, the backend, the scans, the request's polarity."""

    project: ScanProject
    photos: list[str]
    hints: dict[str, str]
    backend: Backend
    source: ScanSource
    polarity: str | None  # None: each look's own
    look: MarkLook | None  # the request's template for every mark (None: the project's, else learned)


def _settings(req: FiducialRequest) -> _Settings:
    if req.polarity not in (None, *POLARITIES):
        raise InputError(f"polarity must be one of {', '.join(POLARITIES)}, got {req.polarity!r}")
    check_fiducial_request(req)
    if req.first_orientation not in ORIENTATIONS:
        raise InputError(f"first_orientation must be one of {', '.join(ORIENTATIONS)}, got {req.first_orientation!r}")
    project = read_scan_project(req.project)
    wanted = req.photos or [p for p in project.photos if project.camera_of(p).kind == CameraKind.FILM]
    unknown = [p for p in wanted if p not in project.photo_camera]
    if unknown:
        raise InputError(f"photo(s) {', '.join(unknown)} are not in the project's strips")
    for p in wanted:
        if project.camera_of(p).kind != CameraKind.FILM:
            raise InputError(f"photo {p!r}: camera {project.camera_of(p).name!r} has no fiducial marks")
    photos = [p for p in project.photos if p in wanted]
    hints = req.orientation if isinstance(req.orientation, dict) else {p: req.orientation for p in photos}
    for p, o in hints.items():
        if o != "auto" and o not in ORIENTATIONS:
            raise InputError(f"photo {p!r}: orientation must be auto or one of {', '.join(ORIENTATIONS)}, got {o!r}")
    click = req.template_from
    if click is not None:
        if click.photo not in photos:
            raise InputError(f"template from a click: photo {click.photo!r} is not among the photos measured")
        if click.mark not in project.camera_of(click.photo).fiducials_mm:
            raise InputError(f"template from a click: mark {click.mark!r} is not a mark of photo {click.photo}'s "
                             "camera")
    backend = req.backend if isinstance(req.backend, Backend) else get_backend(req.backend)
    polarity = None if req.polarity in (None, "auto") else req.polarity
    return _Settings(project, photos, hints, backend, req.scans or ProjectScans(project), polarity, _request_look(req))


def _request_look(req: FiducialRequest) -> MarkLook | None:
    """The request's own template for every mark (None: the project's, else learned)."""
    t = req.template
    if t is None or (isinstance(t, str) and t == "learn"):
        return None
    if isinstance(t, Template):
        return MarkLook("request", image=t, polarity=req.polarity or "auto")
    if isinstance(t, str) and t in STYLES:
        return MarkLook(t, shape=legacy_shape(t, req.mark_size_mm, req.line_mm), polarity=req.polarity or "auto")
    path = Path(t)
    if not path.is_file():
        raise InputError(f"fiducial template must be one of {', '.join(TEMPLATE_CHOICES)} or an image file; "
                         f"{str(t)!r} is neither")
    return MarkLook(path.name, image=_image_template(path), polarity=req.polarity or "auto")


def _image_template(path: Path, outward_px: tuple[float, float] | None = None) -> Template:
    with open_raster(path, "fiducial template") as r:
        data, _ = r.read(0, 0, r.width, r.height)
    return template_from_image(data.astype(float), path.name, outward_px=outward_px)


def _looks(req: FiducialRequest, st: _Settings) -> tuple[dict[str, dict[str, MarkLook]], list[MarkTemplate]]:
    """{camera: {mark: look}} for the cameras of the photos measured, and the templates used."""
    chosen = st.look
    cams: dict[str, Camera] = {}
    for p in st.photos:
        cams.setdefault(st.project.photo_camera[p], st.project.camera_of(p))
    looks: dict[str, dict[str, MarkLook]] = {}
    used: list[MarkTemplate] = []
    for cname, cam in cams.items():
        looks[cname] = {}
        if chosen is not None:
            for m in cam.fiducials_mm:
                looks[cname][m] = chosen
            used.append(MarkTemplate(cname, "all", list(cam.fiducials_mm), "request", chosen.image, chosen.shape))
            continue
        learn_all = isinstance(req.template, str) and req.template == "learn"
        learning: list[tuple[str, list[str]]] = []
        for kind, marks in mark_groups(cam).items():
            shape = cam.fiducial_mark.group_of(marks[0])[1] if cam.fiducial_mark is not None else MarkShape()
            click = req.template_from
            if click is not None and st.project.photo_camera[click.photo] == cname and click.mark in marks:
                learning.append((kind, marks))
            elif learn_all or shape.shape == "learn":
                learning.append((kind, marks))
            elif shape.shape == "image":
                assert shape.image is not None  # the project reader checks it
                outward = None
                if shape.image_mark is not None:  # the picture shows that mark: turn it for the others
                    o = film_to_scan_linear("0") @ mark_outward_mm(cam.fiducials_mm[shape.image_mark])
                    outward = (float(o[0]), float(o[1]))
                path = st.project.path.parent / shape.image
                if not path.is_file():
                    raise InputError(f"{st.project.path.name}: camera {cname!r}: the fiducial mark image "
                                     f"{shape.image!r} does not exist")
                look = MarkLook(f"{kind}: {path.name}", image=_image_template(path, outward),
                                polarity=shape.polarity, source="project")
                for m in marks:
                    looks[cname][m] = look
                used.append(MarkTemplate(cname, kind, marks, "project", look.image, None))
            else:
                look = MarkLook(f"{kind}: {shape.shape}", shape=shape, polarity=shape.polarity, source="project")
                for m in marks:
                    looks[cname][m] = look
                used.append(MarkTemplate(cname, kind, marks, "project", None, shape))
        if learning:
            used += _learn(req, st, cname, cam, learning, looks[cname])
    return looks, used


def _learn(req: FiducialRequest, st: _Settings, cname: str, cam: Camera, kinds: list[tuple[str, list[str]]],
           looks: dict[str, MarkLook]) -> list[MarkTemplate]:
    """Learn (or cut from the click) the looks of the kinds given; on the camera's first scans."""
    photos = [p for p in st.photos if st.project.photo_camera[p] == cname]
    click = req.template_from
    if click is not None and click.photo in photos:  # the clicked scan first: it is learned on
        photos = [click.photo] + [p for p in photos if p != click.photo]
    readers = []
    used = []
    try:
        scans = []
        for p in photos[:3]:
            r = st.source.open(p)
            readers.append(r)
            res = (req.scan_resolution_um / 1000.0) if req.scan_resolution_um else \
                estimate_resolution_mm(cam, r.width, r.height)
            scans.append(LearnScan(p, r, res))
        learned: dict[str, tuple[MarkTemplate, Learned]] = {}
        for kind, marks in kinds:
            learned[kind] = _learn_one(req, st, cname, cam, scans, kind, marks, looks, None)
        complete = all(m in looks for m in cam.fiducials_mm)  # every mark has a look: the layout can be checked
        # the kinds learned as something else (the frame's corner beside a corner mark): learned again
        # where the marks of the other kinds put them (the layout fitted to those)
        for kind, marks, places in (_misplaced(req, st, cam, scans[0], looks, kinds) if complete else []):
            learned[kind] = _learn_one(req, st, cname, cam, scans, kind, marks, looks, places)
        # a kind without a centre of symmetry (a notch) takes its point from the layout of the others
        for kind, marks in kinds:
            mt, lt = learned[kind]
            if not lt.symmetric:
                mt.note = _centre_by_layout(req, st, cam, scans, looks, marks, mt, lt) if complete else \
                    "no centre of symmetry: its point is the click"
        used = [mt for mt, _ in learned.values()]
    finally:
        for r in readers:
            r.close()
    return used


LAYOUT_SEARCH_MM = 1.0  # a kind learned again at the places the layout predicts: they are good to this


def _learn_one(req: FiducialRequest, st: _Settings, cname: str, cam: Camera, scans: list[LearnScan], kind: str,
               marks: list[str], looks: dict[str, MarkLook], places) -> tuple[MarkTemplate, Learned]:
    click = req.template_from
    here = click if click is not None and click.mark in marks and places is None and \
        any(s.photo == click.photo for s in scans) else None
    shape = cam.fiducial_mark.group_of(marks[0])[1] if cam.fiducial_mark is not None else None
    learned = learn_kind(st.backend, scans, cam, kind, marks, LAYOUT_SEARCH_MM if places else req.search_mm, here,
                         places=places)
    source = "click" if here is not None else "learned"
    # a template cut from the scans has the marks' own polarity
    look = MarkLook(f"{kind}: {source}", image=learned.template, source=source,
                    polarity=shape.polarity if shape is not None and shape.polarity != "auto" else "bright",
                    coarse_pixel_mm=learned.learn_pixel_mm)
    for m in marks:
        looks[m] = look
    return MarkTemplate(cname, kind, marks, source, learned.template, None, learned.score, learned.photo,
                        learned.at_px), learned


def _centre_by_layout(req: FiducialRequest, st: _Settings, cam: Camera, scans: list[LearnScan],
                      looks: dict[str, MarkLook], marks: list[str], used: MarkTemplate, learned: Learned) -> str:
    """Cut a learned template without a centre of symmetry again around the point where the layout
    of the other kinds puts its marks (on each scan learned on, an affine of their refined
    positions, scan px = A · mm + t): its point moves by the mean offset, turned into the
    template's own frame. Returns what was done."""
    outward = learned.template.outward_px
    assert outward is not None  # learned templates follow the marks' outward direction
    names = list(cam.fiducials_mm)
    shifts = []
    for scan in scans:
        search = ScanSearch(scan.reader, st.backend, cam, looks, scan.resolution_mm, req.search_mm, req.min_score,
                            st.polarity)
        best = best_hypothesis(hypotheses(search, list(ORIENTATIONS)))
        pts = fine_in(best, refine(search, best))
        others = [i for i, m in enumerate(names) if m not in marks and pts[i] is not None]
        if len(others) < 3:
            continue
        mm = np.array([cam.fiducials_mm[names[i]] for i in others])
        px = np.array([[pts[i].x, pts[i].y] for i in others])  # type: ignore[union-attr]
        coef, *_ = np.linalg.lstsq(np.column_stack([mm, np.ones(len(mm))]), px, rcond=None)
        for m in marks:
            p = pts[names.index(m)]
            if p is not None:
                d = np.r_[cam.fiducials_mm[m], 1.0] @ coef - np.array([p.x, p.y])
                shifts.append(np.linalg.inv(quarter_turn(outward, search.outward_px(best.orientation, m))) @ d)
    if not shifts:
        return ("no centre of symmetry: its point is where it was cut (the marks of the other kinds are too few to "
                "place it; give the shape or click the mark's point)")
    s = np.mean(shifts, axis=0)  # full-resolution px, in the frame of the scan it was learned on
    again = moved(learned, s)
    look = looks[marks[0]]
    look.image = again.template
    look.clear()
    used.template, used.at_px = again.template, again.at_px
    return (f"no centre of symmetry: its point moved by ({s[0]:.2f}, {s[1]:.2f}) px to where the other kinds' "
            "layout puts the marks")


def _misplaced(req: FiducialRequest, st: _Settings, cam: Camera, scan: LearnScan, looks: dict[str, MarkLook],
               kinds: list[tuple[str, list[str]]]) -> list[tuple[str, list[str], list]]:
    """The learned kinds whose marks the first scan does not show where the others put them, with
    the places the others predict (an affine of the marks found, scan px = A · mm + t)."""
    search = ScanSearch(scan.reader, st.backend, cam, looks, scan.resolution_mm, req.search_mm, req.min_score,
                        st.polarity)
    best = best_hypothesis(hypotheses(search, list(ORIENTATIONS)))
    marks = list(cam.fiducials_mm)
    found = [i for i, c in enumerate(best.choice) if c is not None]
    if len(found) < 3:
        return []
    mm = np.array([cam.fiducials_mm[marks[i]] for i in found])
    px = np.array([[best.choice[i].x, best.choice[i].y] for i in found])  # type: ignore[union-attr]
    coef, *_ = np.linalg.lstsq(np.column_stack([mm, np.ones(len(mm))]), px, rcond=None)
    out = []
    for kind, members in kinds:
        idx = [marks.index(m) for m in members]
        if all(best.choice[i] is not None for i in idx):
            continue
        places = []
        for m in members:
            place = np.r_[cam.fiducials_mm[m], 1.0] @ coef
            places.append((scan, place, search.outward_px(best.orientation, m)))
        out.append((kind, members, places))
    return out


def learn_from_click(project: str | Path, click: TemplateClick, scans: ScanSource | None = None,
                     backend: str | Backend = "auto", scan_resolution_um: float | None = None,
                     search_mm: float = 10.0) -> MarkTemplate:
    """The template of the clicked mark's kind, cut from one click on one mark (its size chosen by how
    well it agrees with the other marks of its kind on the camera's first scans; re-centred on its
    centre of symmetry where it has one): what the comparator shows before measuring with
    ``FiducialRequest(template_from=click)``. Nothing is written.

    :raises InputError: the photo or the mark unknown, the click off the scan.
    """
    req = FiducialRequest(project, template_from=click, write=False, backend=backend, scans=scans,
                          scan_resolution_um=scan_resolution_um, search_mm=search_mm)
    st = _settings(req)
    cname = st.project.photo_camera[click.photo]
    cam = st.project.camera_of(click.photo)
    kind, marks = next((k, ms) for k, ms in mark_groups(cam).items() if click.mark in ms)
    return _learn(req, st, cname, cam, [(kind, marks)], {})[0]


# ---------------------------------------------------------------- per photo


@dataclass
class _Camera:
    """What the photos of one camera share while they are measured."""

    band_reference: np.ndarray | None = None  # the frame band of its first decided scan (labelling: feature)


def _frame_of(photo: str, cam: Camera, io: InteriorOrientation) -> PhotoFrame:
    from ..imaging.forward import ImageModel

    return PhotoFrame(photo, ImageModel(photo=photo, camera=cam, io=io, refraction_k=0.0, curvature_c=0.0))


def _overview(reader: RasterReader, photo: str, cam: Camera, io: InteriorOrientation) -> AlignedOverview:
    half = format_half_extent_mm(cam)
    return aligned_overview(reader, _frame_of(photo, cam, io), half, 2 * half[0] / OVERVIEW_PX)


def _frame_band(reader: RasterReader, photo: str, cam: Camera, io: InteriorOrientation) -> np.ndarray:
    """The frame around the format in the photo's mm frame (NaN inside the marks' extent and off the scan)."""
    e = format_half_extent_mm(cam)[0]
    lo, hi = e + FRAME_BAND_MM[0], e + FRAME_BAND_MM[1]
    ov = aligned_overview(reader, _frame_of(photo, cam, io), (hi, hi), 2 * hi / OVERVIEW_PX)
    h, w = ov.data.shape
    xs = ov.x0_mm + (np.arange(w) + 0.5) * ov.mm_per_px
    ys = ov.y0_mm - (np.arange(h) + 0.5) * ov.mm_per_px
    gx, gy = np.meshgrid(xs, ys)
    inner = np.maximum(np.abs(gx), np.abs(gy)) < lo
    return np.where(inner, np.nan, ov.data)


def _measure_photo(photo: str, req: FiducialRequest, st: _Settings, looks: dict[str, MarkLook], shared: _Camera,
                   previous: dict[str, AlignedOverview]) -> PhotoFiducials:
    """One photo: hypotheses → refinement → labelling → the interior orientation and residuals."""
    cam = st.project.camera_of(photo)
    marks = list(cam.fiducials_mm)
    strip = next(s for s in st.project.strips if photo in s.photos)
    hint = st.hints.get(photo, "auto")
    with st.source.open(photo) as reader:
        res_mm = (req.scan_resolution_um / 1000.0) if req.scan_resolution_um else \
            estimate_resolution_mm(cam, reader.width, reader.height)
        scan = ScanSearch(reader, st.backend, cam, looks, res_mm, req.search_mm, req.min_score, st.polarity)
        _search_size_gate(photo, reader, looks, res_mm, req)
        hyps = hypotheses(scan, list(ORIENTATIONS) if hint == "auto" else [hint])
        best = best_hypothesis(hyps)
        name = _look_names(looks)
        if best.n_found < 3:
            raise InputError(
                f"photo {photo!r}: {best.n_found} of {len(marks)} fiducial marks found on {reader.path.name} "
                f"(template {name}, NCC ≥ {req.min_score}, search ± {req.search_mm:g} mm); check the template, "
                "the scan resolution or the orientation")
        fine = refine(scan, best)
        for (x, y), fp in fine.items():
            if fp is None:
                mark = marks[next(i for i, c in enumerate(best.choice) if c is not None and
                                  (round(c.x, 3), round(c.y, 3)) == (x, y))]
                raise InputError(f"photo {photo!r}: fiducial mark {mark!r} at ({x:.1f}, {y:.1f}) cannot be refined "
                                 "at full resolution (too close to the scan's edge?)")
        group = symmetric_group(hyps, best, res_mm)

        def band_of(h: Hypothesis) -> np.ndarray:
            return _frame_band(reader, photo, cam, fit_labelling(photo, cam, fine_in(h, fine)))

        content = None
        if strip.name in previous:
            prev = previous[strip.name]

            def content(h: Hypothesis) -> float:
                return overlap_shift(prev.data, _overview(reader, photo, cam,
                                                          fit_labelling(photo, cam, fine_in(h, fine))).data)[2]

        if hint != "auto":
            lab = Labelling(best, "given", f"given: orientation {hint}")
        else:
            lab = decide(photo, cam, group, fine, 1000.0 * res_mm, hint, req.first_orientation,
                         strip.name not in previous, band_of, shared.band_reference, content)
        pts = fine_in(lab.hypothesis, fine)
        missing = [m for m, p in zip(marks, pts) if p is None]
        if missing:
            raise InputError(
                f"photo {photo!r}: fiducial mark(s) {', '.join(repr(m) for m in missing)} not found on "
                f"{reader.path.name} (scan {lab.hypothesis.orientation}, template {name}, NCC ≥ {req.min_score}, "
                f"search ± {req.search_mm:g} mm); check the template, the scan resolution, the orientation or the "
                "marks' calibrated coordinates")
        io = fit_labelling(photo, cam, pts)
        resolution_gate(photo, reader.path.name, req.scan_resolution_um, 1000.0 * io.unit_mm())
        flagged = np.hypot(*io.residual_um.T) > req.threshold_um
        found = [p for p in pts if p is not None]
        mres = [MarkResult(m, float(p.x), float(p.y), float(p.score), io.residual_um[i], bool(flagged[i]))
                for i, (m, p) in enumerate(zip(marks, found))]
        if shared.band_reference is None and len(group) > 1:
            shared.band_reference = band_of(lab.hypothesis)
        previous[strip.name] = _overview(reader, photo, cam, io)
    return PhotoFiducials(photo, lab.hypothesis.orientation, lab.how, 1000.0 * io.unit_mm(), mres, io.rms_um, io,
                          lab.note)


SEARCH_BYTES_PER_PX = 48  # a search window: the data, its mask and the NCC's sums (float64)


def _search_size_gate(photo: str, reader, looks: dict[str, MarkLook], res_mm: float, req: FiducialRequest) -> None:
    """The largest search window (± search_mm at the coarse level of its look) within the limit."""
    worst = 0.0
    for look in {id(lk): lk for lk in looks.values()}.values():
        f = look.coarse_factor(res_mm)
        factor = reader.level_factor(reader.level_for(f))[0]
        side = 2 * (req.search_mm / res_mm / factor + look.size_px(res_mm) / factor) + 1
        worst = max(worst, side)
    size_gate(f"photo {photo!r}: the search windows of the marks ({worst:.0f} px across)",
              SEARCH_BYTES_PER_PX * worst * worst, req.max_array_mb,
              "check --scan-resolution-um, --search-mm and --mark-size-mm, or raise the limit")


def _look_names(looks: dict[str, MarkLook]) -> str:
    names = list(dict.fromkeys(lk.name for lk in looks.values()))
    return ", ".join(names)


# ---------------------------------------------------------------- the request


def measure_fiducials(request: FiducialRequest) -> FiducialResult:
    """Find every fiducial mark on every film scan of the project; write the fiducial table.

    :raises InputError: a scan missing or unreadable, a mark not found (naming photo and mark),
        bad options. :raises Cancelled: when ``request.cancel()`` returns True.
    """
    req = request
    st = _settings(req)
    if req.progress is not None:
        req.progress(0.0, "fiducials: the marks' templates")
    looks, templates = _looks(req, st)
    cameras: dict[str, _Camera] = {}
    previous: dict[str, AlignedOverview] = {}  # strip name -> overview of the last photo done
    results: list[PhotoFiducials] = []
    for k, photo in enumerate(st.photos):
        if req.cancel is not None and req.cancel():
            raise Cancelled("fiducial measurement was cancelled")
        if req.progress is not None:
            req.progress(k / max(len(st.photos), 1), f"fiducials: photo {photo}")
        cname = st.project.photo_camera[photo]
        results.append(_measure_photo(photo, req, st, looks[cname], cameras.setdefault(cname, _Camera()), previous))
    if req.check_interior or req.write:  # never a table written past the gate
        interior_gate(_fits(st, results), st.project.interior_tolerance_um)
    result = FiducialResult(results, None, st.backend.name, templates=templates)
    for pf in results:
        for m in pf.marks:
            if m.flagged:
                result.flagged.append((pf.photo, m.mark, float(np.hypot(*m.residual_um))))
    if req.write:
        target = Path(req.out_table) if req.out_table else st.project.fiducials_path
        if target is None:
            raise InputError("no fiducial table to write: give out_table or [measurements] fiducial_marks")
        result.table_path = write_fiducial_table(result, target, keep_other_photos=True)
    if req.progress is not None:
        req.progress(1.0, "fiducials: done")
    return result


def _fits(st: _Settings, results: list[PhotoFiducials]):
    """Per photo what the interior gate judges: its fit, the marks' scan px and calibrated mm, the scan."""
    return _fits_of(st.project, results, isinstance(st.source, ProjectScans))


def _fits_of(project: ScanProject, results: list[PhotoFiducials], named_scans: bool = True):
    for pf in results:
        cam = project.camera_of(pf.photo)
        name = project.image_path(pf.photo).name if named_scans else f"scan {pf.photo}"
        yield (pf.interior, np.array([[m.x_px, m.y_px] for m in pf.marks]),
               np.array([cam.fiducials_mm[m.mark] for m in pf.marks]), name)


def check_fiducial_fits(result: FiducialResult, project: str | Path | ScanProject) -> None:
    """The interior orientation's gate on marks measured with ``check_interior=False`` (the
    comparator's *Accept*): every photo's fit — made again from its marks as they are now, a
    person's re-clicks included — within ``[adjustment] interior_tolerance_um``, else one
    ``InputError`` naming the photos and marks (write nothing then)."""
    scans = project if isinstance(project, ScanProject) else read_scan_project(project)
    photos = []
    for pf in result.photos:
        cam = scans.camera_of(pf.photo)
        names = [m.mark for m in pf.marks if m.mark in cam.fiducials_mm]
        if not names:
            continue
        xy = np.array([[m.x_px, m.y_px] for m in pf.marks if m.mark in cam.fiducials_mm])
        io = fit_interior(xy, np.array([cam.fiducials_mm[n] for n in names]), cam.interior_orientation, pf.photo,
                          names)
        photos.append(replace(pf, marks=[m for m in pf.marks if m.mark in cam.fiducials_mm], interior=io))
    interior_gate(_fits_of(scans, photos), scans.interior_tolerance_um)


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
