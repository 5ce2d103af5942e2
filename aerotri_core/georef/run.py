"""``control_from_reference(ControlRequest) -> ControlResult``: ground control from a modern
orthophoto and a DEM, for photos that have no surveyed point.

1. **Read and check**: the project (approximate camera positions in its photos file, tie
   points in its image-point table, scans), the DEM and the reference (a CRS; reprojected into
   the project CRS where it has another; both must cover the block).
2. **The first solution** stands without control (``level``): the approximate centres with
   their sigmas, levelled by the bundle's level prior and scaled on the DEM's heights.
3. **Rounds**, each on the solution of the round before:
   orthophotos of every photo at the reference's pixel on the DEM (``ortho.orthorectify``);
   in the first round, each aligned to the reference coarse to fine (``coarse``: rotation and
   shift by the correlation of gradient directions at 16 and 4 reference pixels, SIFT as a
   second opinion); the candidates (``candidates``: well-textured reference points, one per
   cell) matched in each photo's orthophoto, RANSAC per photo, cast into the scans and refined
   by least-squares matching (``fine``); E, N from the reference, H from the DEM, their sigmas
   from the stated accuracies and the matching's own precision; then the bundle with data
   snooping over the whole block (``[adjustment] reject_blunders``), whose rejections of
   automatic control stay rejected. The search shrinks with the solution: ±3 coarse pixels in
   the first round, then three times the previous round's RMS about the photos' RANSAC
   transformation (at least 4 reference pixels). The rounds stop when the kept observations are
   the same as in the round before (or after ``max_rounds``).
4. **Write** the control rows (``source = auto``, type XYZ, their sigmas, ``use`` and
   ``reason``) and their image-point rows (``source = auto``; switched off where rejected) into
   the tables, keeping every other row as it is (``tables``).

Temporary files (the solutions and orthophotos of the rounds) go into a temporary folder that
is removed at the end; the tables are written atomically, and not at all on an error.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np

from ..errors import Cancelled, InputError, SolutionError
from ..imaging.surface import DemSurface
from ..measure.matching_backend import get_backend
from ..ortho import OrthoRequest, orthorectify
from ..pipeline import solve
from ..project import CameraKind, read_project
from ..raster import GridSpec, open_raster, open_scan
from ..results.output import write_outputs
from ..results.run_folder import read_run_folder
from . import fine
from .candidates import Candidate, candidates
from .coarse import Alignment, align_gradients, align_sift, refine_by_tiles
from .grids import GridImage
from .level import first_solution
from .reference import ReferenceImage
from .request import DEFAULT_DEM_SIGMA_M, AutoControlPoint, AutoObservation, ControlRequest, ControlResult, PhotoSummary
from .tables import ProjectTables, read_tables, solve_files, write_tables
from .transform import Plane

COARSE_A, COARSE_B = 16, 4  # the coarse levels, in reference pixels
COARSE_TILES = 3  # the finer coarse level: the orthophoto in 3 × 3 tiles, a similarity through their matches
COARSE_B_TEMPLATE_PX = 256  # SIFT looks at the middle of the orthophoto only (enough, and fast)
MIN_ROTATION_DEG = 10.0  # the rotation search reaches at least this far …
ROTATION_SIGMAS = 3.0  # … and this many a-priori sigmas of the first solution's kappa (its azimuth is as
#                        uncertain as the flight index's centres make it: tens of degrees on a short strip)
ROTATION_STEP_DEG = 1.5
SEARCH_SIGMAS = 2.5  # the first search reaches this many sigmas of the approximate centres
MIN_SEARCH_M = 100.0
MIN_COARSE_SCORE = 0.15  # a coarse alignment correlating less is not trusted (the neighbours' is taken)
COARSE_RIVAL_MARGIN = 0.05
SLOPE_STEP_M = 10.0  # the DEM's slope at a point: heights this far to each side
FOOTPRINT_LATTICE = 7  # positions a side over each photo's footprint for the coverage checks
MIN_COVERAGE = 0.95
CELL_FILL = 0.85  # cells a little smaller than side / √per_photo: an orthophoto's edges and a block's ends hold fewer


class _Run:
    def __init__(self, req: ControlRequest):
        self.req = req
        self.warnings: list[str] = []

    def progress(self, fraction: float, message: str) -> None:
        if self.req.cancel is not None and self.req.cancel():
            raise Cancelled("control from the reference was cancelled")
        if self.req.progress is not None:
            self.req.progress(max(0.0, min(1.0, fraction)), message)


def _approximate_positions(project) -> dict[str, np.ndarray]:
    missing = [p for p in project.photos if p not in project.photo_info.enh]
    if missing:
        raise InputError(
            f"{project.path.name}: no approximate position for photo(s) {', '.join(missing[:10])}"
            f"{' …' if len(missing) > 10 else ''}; give each photo's E, N, H (and their sigmas sigma_xy_m, "
            "sigma_h_m: a flight index is good to ±100–500 m) in the photos file ([measurements] photos, "
            "docs/format.md §3.5)")
    return {p: project.photo_info.enh[p] for p in project.photos}


def reference_extent(project_path) -> tuple[float, float, float, float]:
    """The box (E min, N min, E max, N max; project CRS) a reference must cover for the block:
    each photo's footprint at its strip's ground height about its approximate centre, grown by
    a fifth and by the first search's reach (``SEARCH_SIGMAS`` × the centres' sigma). For the
    QGIS side, which renders a basemap for this extent."""
    return _approx_extent(read_project(project_path))


def scan_ground_pixel_m(project_path) -> float:
    """The median over the photos of a scan pixel on the ground (m): the pixel a reference needs
    (film: the scan pixel from the interior orientation; digital: the sensor's pixel), at each
    strip's flying height above its ground height."""
    return _scan_ground_pixel(read_project(project_path))


def _scan_ground_pixel(project) -> float:
    from ..imaging.refine import refine

    unit = {io.photo: io.unit_mm() for io in refine(project).interior}
    out = []
    for s in project.strips:
        for p in s.photos:
            cam = project.camera_of(p)
            mm = unit.get(p) if cam.kind == CameraKind.FILM else cam.pixel_size_mm
            if mm is not None and math.isfinite(mm) and mm > 0:
                out.append(mm * (s.flying_height_m - s.ground_height_m) / cam.focal_length_mm)
    if not out:
        raise InputError(f"{project.path.name}: no photo has a scan or sensor pixel (photo-mm cameras)")
    return float(np.median(out))


def _half_footprint_m(project, strip, photo: str) -> float:
    """Half the side of a photo's footprint at its strip's ground height (the format's half over the
    photo scale), from its approximate camera height."""
    cam = project.camera_of(photo)
    if cam.kind == CameraKind.FILM:
        half_mm = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
    elif cam.kind == CameraKind.DIGITAL:
        half_mm = 0.5 * max(cam.image_size_px) * cam.pixel_size_mm
    else:
        half_mm = 115.0
    h = project.photo_info.enh[photo][2] if photo in project.photo_info.enh else strip.flying_height_m
    return half_mm * max(h - strip.ground_height_m, 1.0) / cam.focal_length_mm


def _approx_extent(project) -> tuple[float, float, float, float]:
    approx = _approximate_positions(project)
    boxes = []
    for s in project.strips:
        for p in s.photos:
            e, n, _ = approx[p]
            sig = project.photo_info.sigma_xy_m.get(p, math.nan)
            sig = sig if math.isfinite(sig) else project.weights.gnss_xy_m
            reach = 1.2 * _half_footprint_m(project, s, p) * math.sqrt(2) + max(MIN_SEARCH_M, SEARCH_SIGMAS * sig)
            boxes.append((e - reach, n - reach, e + reach, n + reach))
    b = np.array(boxes)
    return float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())


def _footprints(run, geometries, project, height_m: float) -> dict[str, np.ndarray]:
    """Each photo's format cast on a level plane at ``height_m``: FOOTPRINT_LATTICE² ground E, N."""
    out = {}
    frame = run.frame
    for p, g in geometries.items():
        cam = project.camera_of(p)
        if cam.kind == CameraKind.FILM:
            half = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
            hx = hy = half
        else:
            hx, hy = cam.image_size_px[0] * cam.pixel_size_mm / 2, cam.image_size_px[1] * cam.pixel_size_mm / 2
        t = np.linspace(-0.95, 0.95, FOOTPRINT_LATTICE)
        gx, gy = np.meshgrid(t * hx, t * hy)
        meas = g.model.measured_from_fiducial_mm(np.column_stack([gx.ravel(), gy.ravel()]))
        d = g.rays_from_measured(meas)
        c = np.asarray(g.oriented.centre_local, float)
        h_c = float(frame.crs_from_local(c[None])[0, 2])
        lam = (height_m - h_c) / d[:, 2]
        out[p] = frame.crs_from_local(c + lam[:, None] * d)[:, :2]
    return out


def _uncovered(what: str, fraction_of, footprints: dict[str, np.ndarray], path) -> None:
    short = []
    for p, en in footprints.items():
        ok = fraction_of(en[:, 0], en[:, 1])
        if ok.mean() < MIN_COVERAGE:
            short.append(f"{p} ({1 - ok.mean():.0%} uncovered)")
    if short:
        raise InputError(f"the {what} {path} does not cover the block: photo(s) {', '.join(short[:10])}"
                         f"{' …' if len(short) > 10 else ''}; give a {what} over the whole block (any CRS)")


def _ids(tables: ProjectTables, cands: list[Candidate], prefix: str) -> dict[int, str]:
    used = tables.used_ids()
    out, k = {}, 0
    for c in cands:
        k += 1
        while f"{prefix}{k}" in used:
            k += 1
        out[c.index] = f"{prefix}{k}"
    return out


def _point_sigma(dem, e: float, n: float, ref_sigma: float, match_sigma_m: float, dem_sigma: float) -> np.ndarray:
    s_en = math.hypot(ref_sigma, match_sigma_m if math.isfinite(match_sigma_m) else 0.0)
    d = SLOPE_STEP_M
    h = dem.heights(np.array([e + d, e - d, e, e]), np.array([n, n, n + d, n - d]))
    slope = math.hypot((h[0] - h[1]) / (2 * d), (h[2] - h[3]) / (2 * d)) if np.isfinite(h).all() else 0.0
    return np.array([s_en, s_en, math.hypot(dem_sigma, slope * s_en)])


def _alignment_text(al: Alignment, sift: Alignment | None, centre: np.ndarray, note: str = "") -> str:
    shift = al.plane.apply(centre[None])[0] - centre
    text = (f"{al.method} {al.score:.2f}: rotation {al.plane.rotation_deg():+.2f}°, shift "
            f"({shift[0]:+.1f}, {shift[1]:+.1f}) m")
    if sift is not None and al.method != "SIFT":
        text += f"; SIFT agrees ({sift.inliers} matches)"
    return text + note


def _agree(a: Plane, b: Plane, corners: np.ndarray, tol_m: float) -> bool:
    return float(np.hypot(*(a.apply(corners) - b.apply(corners)).T).max()) < tol_m


def control_from_reference(request: ControlRequest) -> ControlResult:
    """See the module docstring.

    :raises InputError: bad options, a project without approximate positions, tie points or
        scans, a reference without CRS, a reference or DEM that does not cover the block.
    :raises SolutionError: the approximate block cannot be solved, or a photo keeps too few points
        (the message names the photos).
    :raises Cancelled: ``cancel()`` returned True (nothing is written).
    """
    req = request
    req.check()
    run = _Run(req)
    backend = get_backend(req.backend)
    tables = read_tables(req.project, req.out_control, req.out_table)
    project = read_project(req.project)
    approx = _approximate_positions(project)
    if not project.images:
        raise InputError(f"{project.path.name}: [photos] images is not set; the matching needs the scans "
                         '(e.g. images = "scans/{photo}.tif")')
    for p in project.photos:
        if project.camera_of(p).kind == CameraKind.PHOTO_MM:
            raise InputError(f"photo {p!r}: camera {project.camera_of(p).name!r} gives photo mm without an image "
                             "geometry; control from a reference needs scans (film fiducials or a digital camera)")
    dem_sigma = req.dem_sigma_m if req.dem_sigma_m is not None else DEFAULT_DEM_SIGMA_M
    dem = DemSurface(req.dem, project.crs)
    reference = None
    work_dir = tempfile.TemporaryDirectory(prefix="aerotri-georef-")
    work = Path(work_dir.name)
    try:
        reference = ReferenceImage.open(req.reference, project.crs, _approx_extent(project), work,
                                        min_gsd_m=_scan_ground_pixel(project))
        sig_xy = np.array([project.photo_info.sigma_xy_m.get(p, math.nan) for p in project.photos])
        sig_xy = np.where(np.isfinite(sig_xy), sig_xy, project.weights.gnss_xy_m)
        n_photos = len(approx)
        run.progress(0.0, "control from the reference: the first solution")
        n_person = sum(1 for r in tables.control_rows if r.get("type", "").upper() in ("XYZ", "FIXED")
                       and r.get("use", "") != "0")
        if n_person >= 3:
            solution = solve(read_project(solve_files(tables, [], work / "level")), method="bundle",
                             overrides={"datum": "control"})
            levelling = f"the project's own control ({n_person} XYZ points) and approximate centres"
        else:
            t = np.linspace(-0.9, 0.9, 5)
            lattice = np.array([[approx[p][0] + a * _half_footprint_m(project, s, p),
                                 approx[p][1] + b * _half_footprint_m(project, s, p)]
                                for s in project.strips for p in s.photos for a in t for b in t])
            solution, levelling = first_solution(tables, dem, dem_sigma, float(np.median(sig_xy)) /
                                                 math.sqrt(n_photos), lattice, work,
                                                 lambda m: run.progress(0.02, m))
        folder = work / "solution0"
        write_outputs(solution, folder)
        solved = read_run_folder(folder, project)
        geometries = solved.geometries(project)
        h_lo, h_hi = dem.range_m()
        feet = _footprints(solved, geometries, project, 0.5 * (h_lo + h_hi))
        _uncovered("DEM", lambda e, n: np.isfinite(dem.heights(e, n)), feet, req.dem)
        search0 = max(MIN_SEARCH_M, SEARCH_SIGMAS * float(np.median(sig_xy)))
        allf = np.vstack(list(feet.values()))
        _uncovered("reference", reference.covered, feet, req.reference)
        ref_sigma = req.reference_sigma_m if req.reference_sigma_m is not None else reference.gsd_m
        gsd = reference.gsd_m
        # candidates: one per cell, a photo's footprint holding about per_photo of them
        side = float(np.median([math.sqrt(np.ptp(f[:, 0]) * np.ptp(f[:, 1])) for f in feet.values()]))
        cell = CELL_FILL * side / math.sqrt(req.per_photo)
        grow = 0.5 * search0  # the first solution's footprints are off: reach beyond them
        cand_extent = (float(allf[:, 0].min() - grow), float(allf[:, 1].min() - grow),
                       float(allf[:, 0].max() + grow), float(allf[:, 1].max() + grow))
        run.progress(0.05, "control from the reference: candidate points on the reference")
        boxes = [(f[:, 0].min(), f[:, 1].min(), f[:, 0].max(), f[:, 1].max()) for f in feet.values()]

        def on_a_photo(e, n):  # the cell's centre within a photo's footprint, grown by the first search
            e, n = np.asarray(e, float), np.asarray(n, float)
            out = np.zeros(e.shape, bool)
            for b in boxes:
                out |= (e >= b[0] - search0) & (e <= b[2] + search0) & (n >= b[1] - search0) & (n <= b[3] + search0)
            return out

        cands = candidates(reference, cand_extent, cell, req.template_px, on_a_photo)
        if not cands:
            raise SolutionError(f"the reference {req.reference} shows no texture to match over the block")
        ids = _ids(tables, cands, req.id_prefix)
        by_index = {c.index: c for c in cands}
        return _rounds(run, req, project, tables, dem, reference, solution, levelling, cands, by_index, ids,
                       search0, _rotation_range(solution), ref_sigma, dem_sigma, gsd, work, backend)
    finally:
        dem.close()
        if reference is not None:
            reference.close()
        work_dir.cleanup()


def _rotation_range(solution) -> float:
    """How far the first solution's azimuth may be off (degrees): ROTATION_SIGMAS a-priori sigmas
    of its kappa (the a-posteriori ones over sigma0), within MIN_ROTATION_DEG … 180."""
    s0 = solution.report.get("sigma0")
    s0 = float(s0) if isinstance(s0, (int, float)) and math.isfinite(s0) and s0 > 0 else 1.0
    sk = [float(r["sigma_kappa_deg"]) for r in solution.photos if math.isfinite(float(r["sigma_kappa_deg"]))]
    reach = ROTATION_SIGMAS * max(sk) / s0 if sk else 180.0
    return float(np.clip(reach, MIN_ROTATION_DEG, 180.0))


def _coarse_alignments(run, req, project, geometries, reference, orthos4, search0, rotation_deg, gsd, backend):
    """Per photo: the alignment ortho → reference (and a second SIFT hypothesis where it disagrees)."""
    out: dict[str, list[Alignment]] = {}
    text: dict[str, str] = {}
    for i, (p, path) in enumerate(orthos4.items()):
        run.progress(0.1 + 0.05 * i / max(len(orthos4), 1), f"control from the reference: aligning photo {p}")
        r = open_raster(path, f"orthophoto of {p}")
        try:
            g = r.grid()
            assert g is not None
            data, ok = r.read(0, 0, r.width, r.height)
        finally:
            r.close()
        full_b = GridImage(data[0].astype(float) if data.shape[0] == 1 else data.mean(axis=0), ok, g)
        k = COARSE_A // COARSE_B
        img_a = full_b.block_mean(k)
        centre = np.asarray(geometries[p].oriented.centre_enh[:2], float)
        img_b = full_b.crop_about(centre[0], centre[1], COARSE_B_TEMPLATE_PX)
        ga = img_a.grid
        m_a = int(math.ceil(search0 / ga.gsd_m)) + 2
        big_a = GridSpec(ga.x0_m - m_a * ga.gsd_m, ga.y0_m + m_a * ga.gsd_m, ga.gsd_m, ga.width + 2 * m_a,
                         ga.height + 2 * m_a)
        al_a = align_gradients(img_a, reference.on_grid(big_a), centre,
                               np.arange(-rotation_deg, rotation_deg + 1e-9, ROTATION_STEP_DEG), m_a)
        al = None
        if al_a is not None and al_a.score >= MIN_COARSE_SCORE:
            # level B: tiles of the orthophoto about level A's answer: rotation, scale and shift
            al = refine_by_tiles(full_b, reference.on_grid, al_a.plane, COARSE_TILES, 3 * k + 2, MIN_COARSE_SCORE)
            if al is not None:
                al.second = al_a.second
                al.score = min(al.score, al_a.score)
        if al is not None and (al.score < MIN_COARSE_SCORE or al.second > al.score - COARSE_RIVAL_MARGIN):
            al = None
        gb = img_b.grid  # SIFT on the middle of the orthophoto too, in the search area about it
        m_s = int(math.ceil(search0 / gb.gsd_m))
        sift = align_sift(backend, img_b, reference.on_grid(GridSpec(
            gb.x0_m - m_s * gb.gsd_m, gb.y0_m + m_s * gb.gsd_m, gb.gsd_m, gb.width + 2 * m_s, gb.height + 2 * m_s)),
            rotation_deg, 0.1)
        corners = np.array([[gb.x0_m, gb.y0_m], [gb.x0_m + gb.width * gb.gsd_m, gb.y0_m - gb.height * gb.gsd_m]])
        hyps = [a for a in (al, sift) if a is not None]
        if al is not None and sift is not None and _agree(al.plane, sift.plane, corners, 3 * gb.gsd_m):
            hyps = [al]
            text[p] = _alignment_text(al, sift, centre)
        elif hyps:
            text[p] = "; ".join(_alignment_text(a, None, centre) for a in hyps) + (
                " (they disagree: the fine matching decides)" if len(hyps) > 1 else "")
        out[p] = hyps
    failed = [p for p, h in out.items() if not h]
    good = [p for p, h in out.items() if h]
    for p in failed:
        if not good:
            raise SolutionError(f"photo(s) {', '.join(failed)}: their orthophotos cannot be aligned to the reference "
                                "(no correlation of the gradients, no SIFT consensus): does the reference show this "
                                "ground, and do the photos file's positions lie within a few sigmas of the truth?")
        c = geometries[p].oriented.centre_enh[:2]
        near = min(good, key=lambda q: float(np.hypot(*(geometries[q].oriented.centre_enh[:2] - c))))
        out[p] = [out[near][0]]
        text[p] = f"no alignment of its own: photo {near}'s ({text[near]})"
        run.warnings.append(f"photo {p}: its orthophoto could not be aligned to the reference; photo {near}'s "
                            "alignment is used")
    return out, text


def _rounds(run, req, project, tables, dem, reference, solution, levelling, cands, by_index, ids, search0,
            rotation_deg, ref_sigma, dem_sigma, gsd, work, backend) -> ControlResult:
    vetoed_points: dict[int, str] = {}
    vetoed_obs: dict[tuple[str, int], str] = {}
    previous: frozenset | None = None
    summaries: dict[str, PhotoSummary] = {}
    align_text: dict[str, str] = {}
    points: list[AutoControlPoint] = []
    search_m = COARSE_B * gsd * 3.0
    ransac_px = 2.0 * COARSE_B
    rounds = 0
    expected = min(req.max_rounds, 3)
    scans = {p: open_scan(project.image_path(p), f"scan of photo {p}") for p in project.photos}
    try:
        for k in range(1, req.max_rounds + 1):
            rounds = k
            base = 0.08 + 0.9 * (k - 1) / expected
            span = 0.9 / expected
            folder = work / f"round{k}"
            write_outputs(solution, folder / "solution")
            solved = read_run_folder(folder / "solution", project)
            geometries = solved.geometries(project)
            run.progress(base, f"control from the reference: round {k}, orthophotos")
            orthos = orthorectify(OrthoRequest(req.project, folder / "solution", folder / "ortho", dem=req.dem,
                                               gsd_m=gsd), progress=None, cancel=req.cancel)
            if k == 1:
                orthos4 = orthorectify(OrthoRequest(req.project, folder / "solution", folder / "ortho4", dem=req.dem,
                                                    gsd_m=COARSE_B * gsd), cancel=req.cancel)
                hyps, align_text = _coarse_alignments(run, req, project, geometries, reference, orthos4.photo_rasters,
                                                      search0, rotation_deg, gsd, backend)
            else:
                hyps = {p: [Alignment(Plane.identity(), 1.0, -1.0, "the solution")] for p in project.photos}
            matches: dict[str, fine.PhotoMatch] = {}
            rms = []
            for i, p in enumerate(project.photos):
                run.progress(base + span * (0.4 + 0.5 * i / len(project.photos)),
                             f"control from the reference: round {k}, matching photo {p}")
                reader = open_raster(orthos.photo_rasters[p], f"orthophoto of {p}")
                try:
                    ortho = fine.OrthoWindows(reader)
                    chain = fine.ScanChain(geometries[p], solved.frame, dem)
                    best = None
                    for h in hyps[p]:
                        inv = h.plane.inverse()
                        inside = [c for c in cands if _in_grid(ortho.grid, inv.apply(np.array([[c.e_m, c.n_m]]))[0],
                                                               req.template_px * gsd)]
                        m = fine.match_photo(p, reference, ortho, scans[p], chain, h.plane, inside, req.template_px,
                                             search_m, req.min_correlation, seed=k, ransac_px=ransac_px)
                        if best is None or _n_kept(m) > _n_kept(best):
                            best = m
                            if len(hyps[p]) > 1:
                                align_text[p] = f"{_alignment_text(h, None, geometries[p].oriented.centre_enh[:2])}" \
                                                " (chosen by the fine matching)"
                    assert best is not None
                    matches[p] = best
                    if math.isfinite(best.rms_m):
                        rms.append(best.rms_m)
                finally:
                    reader.close()
            points = _assemble(matches, by_index, ids, vetoed_points, vetoed_obs, dem, ref_sigma, dem_sigma)
            run.progress(base + span * 0.92, f"control from the reference: round {k}, the bundle with data snooping")
            try:
                solution = solve(read_project(solve_files(tables, points, folder / "project")), method="bundle",
                                 overrides={"reject_blunders": True, "datum": "control"})
            except SolutionError as exc:
                raise SolutionError(f"round {k}: the block cannot be solved on the automatic control: {exc}") from None
            _snooping(solution, points, ids, vetoed_points, vetoed_obs)
            summaries = _summaries(matches, points, project.photos, align_text)
            kept = frozenset((o.photo, pt.point) for pt in points if pt.use for o in pt.observations.values() if o.use)
            if kept == previous:
                break
            previous = kept
            search_m = max(4.0 * gsd, 3.0 * (float(np.median(rms)) if rms else COARSE_B * gsd))
            ransac_px = fine.RANSAC_PX
        else:
            run.warnings.append(f"the automatic control still changed in round {rounds} (max_rounds); the last "
                                "round's is written")
    finally:
        for s in scans.values():
            s.close()
    few = [f"{p} ({s.kept} kept of {s.found} found)" for p, s in summaries.items() if s.kept < req.min_per_photo]
    if few:
        raise SolutionError(f"too few control points from the reference to georeference photo(s) {', '.join(few)}: "
                            f"at least {req.min_per_photo} are needed; does the reference show their ground (water, "
                            "forest, a changed landscape)? Measure control on them by hand, or give more candidates "
                            "(per_photo)")
    _compact_ids(points, tables.used_ids(), req.id_prefix)
    result = ControlResult(points, summaries, rounds, levelling, solution, backend=backend.name,
                           warnings=run.warnings)
    if req.write:
        result.control_path, result.table_path = write_tables(tables, points)
    run.progress(1.0, "control from the reference: done")
    return result


def _compact_ids(points: list[AutoControlPoint], used: set[str], prefix: str) -> None:
    """The points written get ``{prefix}1``, ``{prefix}2``, … in order (the rounds numbered every
    candidate), skipping ids the tables use."""
    k = 0
    for p in points:
        k += 1
        while f"{prefix}{k}" in used:
            k += 1
        p.point = f"{prefix}{k}"


def _in_grid(grid: GridSpec, en: np.ndarray, margin_m: float) -> bool:
    return (grid.x0_m + margin_m <= en[0] <= grid.x0_m + grid.width * grid.gsd_m - margin_m
            and grid.y0_m - grid.height * grid.gsd_m + margin_m <= en[1] <= grid.y0_m - margin_m)


def _n_kept(m: fine.PhotoMatch) -> int:
    return sum(1 for o in m.observations if o.state == fine.KEPT)


def _assemble(matches, by_index, ids, vetoed_points, vetoed_obs, dem, ref_sigma, dem_sigma) -> list[AutoControlPoint]:
    per: dict[int, dict[str, fine.Observation]] = {}
    for m in matches.values():
        for o in m.observations:
            if o.reason.startswith("outside the photo's orthophoto"):
                continue
            per.setdefault(o.point, {})[o.photo] = o
    out = []
    for idx in sorted(per):
        c = by_index[idx]
        obs: dict[str, AutoObservation] = {}
        reasons = []
        sig_m = []
        for photo, o in per[idx].items():
            use = o.state == fine.KEPT
            reason = o.reason
            if use and (photo, idx) in vetoed_obs:
                use, reason = False, vetoed_obs[(photo, idx)]
            if use:
                sig_m.append(o.sigma_m)
            else:
                reasons.append(f"photo {photo}: {reason}")
            obs[photo] = AutoObservation(photo, o.xy_px, use, reason, o.score, o.correlation, o.sigma_px)
        use = any(o.use for o in obs.values()) and idx not in vetoed_points
        reason = "" if use else (vetoed_points.get(idx) or "; ".join(reasons))
        h = float(dem.heights(np.array([c.e_m]), np.array([c.n_m]))[0])
        if not math.isfinite(h):
            use, reason = False, "the DEM has no height here"
        sigma = _point_sigma(dem, c.e_m, c.n_m, ref_sigma, max(sig_m) if sig_m else math.nan, dem_sigma)
        out.append(AutoControlPoint(ids[idx], np.array([c.e_m, c.n_m, h]), sigma, use, reason, obs))
    return out


def _snooping(solution, points, ids, vetoed_points, vetoed_obs) -> None:
    """The bundle's rejections of automatic control (its E, N, H or its image observations)
    stay rejected in the rounds after, with the w-test in the reason."""
    index_of = {v: k for k, v in ids.items()}
    auto = {p.point: p for p in points}
    crit = (solution.report.get("bundle") or {}).get("critical_w")
    crit_text = f" > {crit:.2f}" if isinstance(crit, (int, float)) else ""
    for r in (solution.report.get("bundle") or {}).get("rejections", []):
        pt = str(r.get("point", ""))
        if pt not in auto:
            continue
        w = r.get("w")
        w_text = f"w = {abs(float(w)):.2f}{crit_text}" if isinstance(w, (int, float)) else "w-test"
        if r.get("kind") == "control":
            reason = f"data snooping: the control's {r.get('component', '')} rejected ({w_text})"
            vetoed_points[index_of[pt]] = reason
            p = auto[pt]
            p.use, p.reason = False, reason
        else:
            photo = str(r.get("photo", ""))
            reason = f"data snooping: image {r.get('component', '')} rejected ({w_text})"
            vetoed_obs[(photo, index_of[pt])] = reason
            p = auto[pt]
            if photo in p.observations:
                p.observations[photo].use, p.observations[photo].reason = False, reason
            if not any(o.use for o in p.observations.values()):
                p.use, p.reason = False, reason


def _summaries(matches, points, photos, align_text) -> dict[str, PhotoSummary]:
    out = {p: PhotoSummary(p, alignment=align_text.get(p, "")) for p in photos}
    for m in matches.values():
        s = out[m.photo]
        for o in m.observations:
            if o.reason.startswith("outside the photo's orthophoto"):
                continue
            s.candidates += 1
            if o.ortho_en is not None:
                s.found += 1
    for p in points:
        for photo, o in p.observations.items():
            if o.use and p.use and photo in out:
                out[photo].kept += 1
    for s in out.values():
        s.rejected = s.found - s.kept
    return out
