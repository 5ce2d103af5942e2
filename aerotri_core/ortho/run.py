"""``orthorectify(OrthoRequest) -> OrthoResult``: orthophotos and a mosaic from a solved block.

1. The request's options are checked, once (``aerotri_core.options``: finite, in range, choices).
2. The project (cameras, fiducials, ``[photos] images``) and the solution folder
   (``results.run_folder``: photos.csv in the frame of report.json's origin, points.csv for a
   TIN, cameras.csv for self-calibrated cameras) are read and matched by photo id; each photo's
   interior orientation is fitted as the solver fits it (``imaging.refine``), its image chain
   built (``imaging.photo.PhotoGeometry``): the same chain as the bundle.
3. The output grid: GSD from the scan pixel and the photo scale unless given; every photo's
   grid is the box of its format edge cast on the lowest and highest terrain, snapped to
   multiples of the GSD so that all rasters and the mosaic share one lattice. Its size (pixels,
   bytes) is computed and refused above the limit (``size_limit_px``) before anything is written.
4. Block by block (``block_px`` square, aligned to the GeoTIFF tiles), in ``threads`` worker
   threads: the output pixels' heights from the surface (per pixel) → each photo's scan px by the
   lattice projection (``lattice``: the exact chain every few pixels and interpolated between,
   checked against the exact chain at every lattice cell's centre, within ``lattice.TOLERANCE_PX``)
   → resampled once; alpha 0 where no photo sees the ground. This thread writes the blocks in
   order; GDAL compresses the tiles with as many threads; overviews are built once per file.
5. Mosaic: each pixel from the photo whose nadir (camera centre E, N) is nearest among those that
   see it — Voronoi seamlines, with fall-back to the next photo over fiducial marks, format edges
   and scan nodata. With the photo rasters it is composed from them (the same values, not
   resampled again); without, each pixel is resampled once, from the photo chosen. Optional gains
   (log-mean differences over the overlaps, least squares with the gains' geometric mean 1);
   seamlines as polygons (seamlines.geojson) from a coarse label grid.

Everything is written into a staging folder and moved into ``out_dir`` at the end (a failed or
cancelled run leaves no half-written file); the files of an earlier orthophoto run in ``out_dir``
that this run does not write (``ortho_*.tif``, ``mosaic.tif``, ``seamlines.geojson``) are removed
in the same step, so the folder holds one result, listed in ``ortho.json`` (``files``).
"""

from __future__ import annotations

import json
import math
import os
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import options
from ..atomic import describe_os_error, staged
from ..errors import AerotriError, Cancelled, InputError
from ..geometry import rotation
from ..geometry.frames import LocalFrame
from ..imaging.surface import surface_for
from ..project import CameraKind, read_project
from ..raster import GeoTiffWriter, GridSpec, RasterReader, open_raster, open_scan, polygonize_labels
from ..raster.gdal_raster import DEFLATE_LEVELS, TILE_PX
from ..results.run_folder import read_run_folder
from . import lattice
from .backward import OrientedPhoto, PhotoProjector
from .request import COMPRESSION, RESAMPLING, OrthoRequest, OrthoResult

MAX_LABEL_PX = 1024  # the seamline label grid has at most this many pixels a side
BALANCE_SAMPLES = 256  # a side of the lattice the gains are estimated on
COVERAGE_LATTICE = 24  # DEM coverage is checked on this many positions a side per photo
OVERSAMPLING_LIMIT = 16  # default limit of the output: 16 × the scans' pixels (a GSD of ¼ the native in area)
MIN_LIMIT_PX = 1e9  # … and never below a gigapixel
LOW_COVERAGE = 0.25  # a photo raster with less data than this is warned about (the box of a footprint has ≥ 50 %)
OWN_NAMES = ("mosaic.tif", "seamlines.geojson", "ortho.json")


def owned(name: str) -> bool:
    """The names of an orthophoto run's outputs (``ortho_{photo}.tif``, ``mosaic.tif``,
    ``seamlines.geojson``, ``ortho.json``): what a run removes when it does not write them."""
    return name in OWN_NAMES or (name.startswith("ortho_") and name.endswith(".tif"))


def read_solution(folder: Path, project) -> tuple[dict[str, OrientedPhoto], LocalFrame, np.ndarray | None]:
    """The solved photos of a run folder, in the solve's own local frame; and its ground points
    (E, N, H). A thin view of ``results.run_folder.read_run_folder``."""
    run = read_run_folder(folder, project)
    return run.photos, run.frame, run.ground_enh


def _nice(value: float) -> float:
    """Three significant digits."""
    if value <= 0 or not math.isfinite(value):
        return value
    p = 10 ** (math.floor(math.log10(value)) - 2)
    return round(value / p) * p


def _snap(e_lo, n_lo, e_hi, n_hi, gsd) -> GridSpec:
    x0, y0 = math.floor(e_lo / gsd) * gsd, math.ceil(n_hi / gsd) * gsd
    return GridSpec(x0, y0, gsd, max(1, int(math.ceil((e_hi - x0) / gsd))),
                    max(1, int(math.ceil((y0 - n_lo) / gsd))))


def _union(grids: list[GridSpec]) -> GridSpec:
    g = grids[0]
    x0 = min(q.x0_m for q in grids)
    y0 = max(q.y0_m for q in grids)
    x1 = max(q.x0_m + q.width * q.gsd_m for q in grids)
    y1 = min(q.y0_m - q.height * q.gsd_m for q in grids)
    return GridSpec(x0, y0, g.gsd_m, int(round((x1 - x0) / g.gsd_m)), int(round((y0 - y1) / g.gsd_m)))


def _blocks(grid: GridSpec, block: int) -> Iterator[tuple[int, int, int, int]]:
    for row0 in range(0, grid.height, block):
        for col0 in range(0, grid.width, block):
            yield col0, row0, min(block, grid.width - col0), min(block, grid.height - row0)


def _n_blocks(grid: GridSpec, block: int) -> int:
    return math.ceil(grid.width / block) * math.ceil(grid.height / block)


def _axes(grid: GridSpec, col0: int, row0: int, bw: int, bh: int) -> tuple[np.ndarray, np.ndarray]:
    """E (bw,) and N (bh,) of the pixel centres of a window."""
    return (grid.x0_m + (col0 + np.arange(bw) + 0.5) * grid.gsd_m,
            grid.y0_m - (row0 + np.arange(bh) + 0.5) * grid.gsd_m)


def worker_count(threads: int) -> int:
    """``threads``, or one per core available to this process (0)."""
    if threads:
        return threads
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@dataclass
class _Stats:
    """How the lattice projection went over a run: the largest difference from the exact chain at
    the check points, how many were checked, the blocks refined and the blocks computed exactly."""

    error_px: float = 0.0
    checked: int = 0
    blocks: int = 0
    refined: int = 0
    exact: int = 0
    steps: set = field(default_factory=set)

    def add(self, proj: lattice.BlockProjection) -> None:
        self.blocks += 1
        if proj.checked:
            self.checked += proj.checked
            self.error_px = max(self.error_px, proj.error_px)
        if proj.step_px == 0:
            self.exact += 1
        elif proj.step_px < lattice.START_STEP_PX:
            self.refined += 1
        self.steps.add(proj.step_px)

    def merge(self, other: _Stats) -> None:
        self.error_px = max(self.error_px, other.error_px)
        self.checked += other.checked
        self.blocks += other.blocks
        self.refined += other.refined
        self.exact += other.exact
        self.steps |= other.steps

    def report(self) -> dict:
        return {"max_error_px": self.error_px if self.checked else None, "checked_points": self.checked,
                "blocks": self.blocks, "refined_blocks": self.refined, "exact_blocks": self.exact,
                "lattice_steps_px": sorted(self.steps)}


class _Run:
    def __init__(self, request: OrthoRequest, progress, cancel):
        self.r = request
        self.progress_cb, self.cancel_cb = progress, cancel
        self.done = 0
        self.total = 1
        self.warnings: list[str] = []
        self.threads = worker_count(request.threads)

    def check_cancel(self) -> None:
        if self.cancel_cb is not None and self.cancel_cb():
            raise Cancelled("the orthophoto run was cancelled")

    def tick(self, message: str) -> None:
        self.check_cancel()
        self.done += 1
        if self.progress_cb is not None:
            self.progress_cb(min(1.0, self.done / self.total), message)

    def in_order(self, jobs, compute: Callable, consume: Callable) -> None:
        """``compute(*job)`` in the worker threads, ``consume(job, result)`` here, in the jobs'
        order, with at most two jobs per thread in flight; an error (or a cancel) here or in a
        worker stops the rest (queued jobs are dropped, running ones finished) and is raised."""
        pending: deque[tuple[tuple, Future]] = deque()
        pool = ThreadPoolExecutor(self.threads, thread_name_prefix="aerotri-ortho")
        try:
            for job in jobs:
                self.check_cancel()
                pending.append((job, pool.submit(compute, *job)))
                while len(pending) > 2 * self.threads:
                    j, f = pending.popleft()
                    consume(j, f.result())
            while pending:
                j, f = pending.popleft()
                consume(j, f.result())
        finally:
            for _, f in pending:
                f.cancel()
            pool.shutdown(wait=True)


def _cast(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Resampled values in the scans' type: integers rounded and clipped (in place: ``values`` is
    the block's own scratch)."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        np.rint(values, out=values)
        np.clip(values, info.min, info.max, out=values)
    return values.astype(dtype)


def _alpha(valid: np.ndarray, shape) -> np.ndarray:
    """255 where valid, 0 elsewhere, uint8 (no wider temporary)."""
    a = valid.reshape(shape).astype(np.uint8)
    a *= 255
    return a


def check_request(r: OrthoRequest) -> None:
    """The request's options, each checked once (``aerotri_core.options``); the messages name the
    parameter as the command line (``--gsd``) and Processing (``GSD``) know it."""
    options.one_of("resampling", r.resampling, RESAMPLING)
    options.one_of("compress", r.compress, COMPRESSION)
    if r.compress == "jpeg":
        options.integer("jpeg_quality", r.jpeg_quality, 1, 100)
    else:
        options.integer("deflate_level", r.deflate_level, *DEFLATE_LEVELS)
    block = options.integer("block_px", r.block_px, TILE_PX)
    if block % TILE_PX:
        raise InputError(f"block_px must be a positive multiple of {TILE_PX}, got {r.block_px!r}")
    options.integer("threads", r.threads, 0, 256)
    if r.gsd_m is not None:
        options.positive("gsd", r.gsd_m, "metres")
    if r.height_m is not None:
        options.finite("height", r.height_m, "metres")
    options.non_negative("fiducial_mask_mm", r.fiducial_mask_mm, "mm")
    options.non_negative("edge_mask_mm", r.edge_mask_mm, "mm")
    if r.max_pixels is not None:
        options.positive("max_pixels", r.max_pixels)
    if not (r.per_photo or r.mosaic):
        raise InputError("nothing to write: ask for the photos' orthophotos, the mosaic, or both")


def orthorectify(request: OrthoRequest, progress: Callable[[float, str], None] | None = None,
                 cancel: Callable[[], bool] | None = None) -> OrthoResult:
    """Orthophotos (one per photo) and/or a mosaic; see the module docstring.

    :raises InputError: the options, project, solution, DEM or scans do not fit together, or the
        output would be larger than the limit (the message names the file, photo or parameter).
    :raises AerotriError: the output cannot be written (the fault named: disk full, quota, file size
        limit, permission denied); nothing is left in ``out_dir``.
    :raises Cancelled: ``cancel()`` returned True (nothing is written).
    """
    r = request
    check_request(r)
    run = _Run(r, progress, cancel)
    project = read_project(r.project)
    solution = read_run_folder(Path(r.solution), project)
    oriented, frame, ground = solution.photos, solution.frame, solution.ground_enh
    if r.photos:
        unknown = [p for p in r.photos if p not in oriented]
        if unknown:
            raise InputError(f"photos: {', '.join(unknown)} not in the solution {r.solution} "
                             f"(solved photos: {', '.join(list(oriented)[:10])})")
        photos = [p for p in project.photos if p in set(r.photos)]
    else:
        photos = [p for p in project.photos if p in oriented]
        missing = [p for p in project.photos if p not in oriented]
        if missing:
            run.warnings.append(f"photo(s) without a solved orientation are left out: {', '.join(missing)}")
    if not photos:
        raise InputError(f"solution {r.solution}: none of the project's photos is solved")
    if not project.images:
        raise InputError(f"{Path(r.project).name}: [photos] images is not set; the orthophoto needs the scans "
                         '(e.g. images = "scans/{photo}.tif")')
    for p in photos:
        cam = project.camera_of(p)
        if cam.kind == CameraKind.PHOTO_MM:
            raise InputError(f"photo {p!r}: camera {cam.name!r} gives photo mm without an image geometry; "
                             "the orthophoto needs fiducials (film) or pixel_size_mm and image_size_px (digital)")
    geometries = solution.geometries(project, photos)
    surface = surface_for(r.dem, r.height_m, project.crs, ground, f"solution {r.solution}")
    scans: dict[str, RasterReader] = {}
    try:
        for p in photos:
            scans[p] = open_scan(project.image_path(p), f"scan of photo {p}")
            if r.compress == "jpeg" and scans[p].dtype != np.uint8:
                raise InputError(f"compress = jpeg needs 8-bit scans; the scan of photo {p} is {scans[p].dtype} "
                                 "(use compress = deflate)")
            _check_scan_size(p, scans[p], geometries[p])
        return _orthorectify(run, project, photos, oriented, frame, surface, scans, geometries, ground)
    finally:
        for s in scans.values():
            s.close()
        surface.close()


SCAN_SIZE_TOLERANCE = 0.02  # a digital image may differ this much (relative) from the camera's image_size_px
MARK_MARGIN = 0.02  # a film's fiducial marks may lie this far (of the scan's size) beyond its edge


def _check_scan_size(photo: str, scan: RasterReader, geometry) -> None:
    """The scan is the image the geometry describes: a digital image of the camera's
    ``image_size_px``; a film scan on which the fitted interior orientation puts the calibrated
    fiducial marks (another resolution or another photo's scan would put them elsewhere)."""
    cam = geometry.model.camera
    if cam.kind == CameraKind.DIGITAL:
        w, h = cam.image_size_px
        if abs(scan.width / w - 1) > SCAN_SIZE_TOLERANCE or abs(scan.height / h - 1) > SCAN_SIZE_TOLERANCE:
            raise InputError(f"photo {photo}: its image {scan.path} is {scan.width} × {scan.height} px but the camera "
                             f"{cam.name!r} has image_size_px = [{w}, {h}]; give the full-size image, or correct "
                             "the camera")
        return
    if cam.kind != CameraKind.FILM:
        return
    names = list(cam.fiducials_mm)
    px = geometry.model.measured_from_fiducial_mm(np.array([cam.fiducials_mm[m] for m in names]))
    mx, my = MARK_MARGIN * scan.width, MARK_MARGIN * scan.height
    off = (px[:, 0] < -mx) | (px[:, 0] > scan.width + mx) | (px[:, 1] < -my) | (px[:, 1] > scan.height + my)
    if off.any():
        k = int(np.flatnonzero(off)[0])
        raise InputError(f"photo {photo}: the fitted interior orientation puts fiducial mark {names[k]!r} at scan px "
                         f"({px[k, 0]:.0f}, {px[k, 1]:.0f}), off its scan {scan.path} ({scan.width} × {scan.height} "
                         "px): the scan is not the one the fiducial table was measured on (another resolution, or "
                         "another photo's scan)")


def size_limit_px(scan_pixels: int, max_pixels: float | None) -> float:
    """The most pixels a run may write: ``max_pixels``, or 16 × the scans' pixels, at least 10⁹."""
    if max_pixels is not None:
        return float(max_pixels)
    return max(MIN_LIMIT_PX, OVERSAMPLING_LIMIT * float(scan_pixels))


def _orthorectify(run: _Run, project, photos, oriented, frame, surface, scans, geometries, ground) -> OrthoResult:
    r = run.r
    h_lo, h_hi = surface.range_m()
    h_mid = 0.5 * (h_lo + h_hi)
    projectors = {p: PhotoProjector(geometries[p], scans[p], r.fiducial_mask_mm, r.edge_mask_mm, frame, h_mid)
                  for p in photos}
    for p, pr in projectors.items():
        if not (pr.lo_mm < pr.hi_mm).all():
            raise InputError(f"edge_mask_mm = {r.edge_mask_mm:g} leaves nothing of the format of photo {p} "
                             f"(its box is {pr.hi_mm[0] - pr.lo_mm[0] + 2 * r.edge_mask_mm:g} × "
                             f"{pr.hi_mm[1] - pr.lo_mm[1] + 2 * r.edge_mask_mm:g} mm)")
    bands = {scans[p].n_bands for p in photos}
    dtypes = {scans[p].dtype for p in photos}
    if r.mosaic and (len(bands) > 1 or len(dtypes) > 1):
        raise InputError("the mosaic needs scans of one kind: " + ", ".join(
            f"{p}: {scans[p].n_bands} band(s) {scans[p].dtype}" for p in photos))
    origin_h = frame.origin_enh[2]

    _check_surface_height(surface, ground, oriented, photos, h_lo, h_hi)

    # scale and GSD
    native = {}
    for p, pr in projectors.items():
        above = oriented[p].centre_enh[2] - h_mid
        if above <= 0:
            raise InputError(f"photo {p!r}: the camera ({oriented[p].centre_enh[2]:.1f} m) is not above the "
                             f"terrain ({h_mid:.1f} m); check the surface's heights and vertical reference")
        native[p] = pr.pixel_mm() * above / pr.model.camera.focal_length_mm
    gsd = r.gsd_m or _nice(float(np.median(list(native.values()))))

    # footprints: the format edge cast on the lowest and highest terrain
    grids, rings = {}, {}
    for p, pr in projectors.items():
        edge_fid = pr.format_corners_mm()
        ideal = pr.model.ideal_from_measured(pr.model.measured_from_fiducial_mm(edge_fid))
        q = np.column_stack([ideal, np.full(len(ideal), -pr.model.camera.focal_length_mm)])
        d = q @ rotation.matrix(*oriented[p].angles_rad)
        c = oriented[p].centre_local
        if not (d[:, 2] < 0).all():
            raise InputError(f"photo {p!r}: its format reaches above the horizon; no orthophoto")
        pts = []
        for h in (h_lo - 1.0, h_hi + 1.0, h_mid):
            lam = (h - origin_h - c[2]) / d[:, 2]
            pts.append(frame.crs_from_local(c + lam[:, None] * d))
        allp = np.vstack(pts[:2])
        if not np.isfinite(allp).all():
            raise InputError(f"photo {p!r}: its footprint on the terrain cannot be computed (check the surface's "
                             "heights and the solution's orientation)")
        pad = 2 * gsd + 0.002 * (oriented[p].centre_enh[2] - h_lo)  # earth curvature and rounding
        grids[p] = _snap(allp[:, 0].min() - pad, allp[:, 1].min() - pad, allp[:, 0].max() + pad,
                         allp[:, 1].max() + pad, gsd)
        rings[p] = pts[2][:, :2]
        pr.level = scans[p].level_for(gsd / native[p]) if gsd / native[p] >= 2 else 0
    mosaic_grid = _union([grids[p] for p in photos])
    pixels = _check_size(r, photos, grids, mosaic_grid, scans, gsd)
    _check_coverage(surface, rings, r.dem, run.warnings)

    photo_blocks = sum(_n_blocks(grids[p], r.block_px) for p in photos) if r.per_photo else 0
    mosaic_blocks = _n_blocks(mosaic_grid, r.block_px) if r.mosaic else 0
    run.total = photo_blocks + mosaic_blocks + (2 if r.mosaic else 0) + (1 if r.balance else 0)
    out = Path(r.out_dir)
    wkt = frame.wkt
    coverage: dict[str, float] = {}
    no_height: dict[str, int] = {}
    mosaic_no_height = None
    written: dict[str, Path] = {}
    gains = {p: 1.0 for p in photos}
    mosaic_path = seam_path = None
    stats = {p: _Stats() for p in photos}
    files: list[str] = []
    ctx = _Context(run, surface, projectors, oriented, gsd)
    with _faults_named(out), staged(out, ".aerotri-ortho-", owned=owned) as (stage, _moved):
        if r.per_photo:
            with _Closer() as closer:
                for p in photos:
                    name = f"ortho_{p}.tif"
                    coverage[p], no_height[p], writer = ctx.write_photo(stage / name, out / name, grids[p], p, wkt,
                                                                        stats[p])
                    closer.close(writer)
                    written[p] = out / name
                    files.append(name)
        if r.mosaic:
            if r.balance:
                gains = _gains(run, mosaic_grid, projectors, frame, surface)
            if r.per_photo:
                mosaic_no_height = ctx.compose_mosaic(stage / "mosaic.tif", out / "mosaic.tif", mosaic_grid, grids,
                                                      {p: stage / f"ortho_{p}.tif" for p in photos}, wkt, gains,
                                                      no_height)
            else:
                mosaic_no_height = ctx.write_mosaic(stage / "mosaic.tif", out / "mosaic.tif", mosaic_grid, grids, wkt,
                                                    gains, stats)
            n_poly = _seamlines(run, stage / "seamlines.geojson", mosaic_grid, projectors, oriented, frame, surface,
                                wkt, photos)
            if n_poly == 0:
                run.warnings.append("no photo sees the ground of the mosaic: the seamlines are empty")
            mosaic_path, seam_path = out / "mosaic.tif", out / "seamlines.geojson"
            files += ["mosaic.tif", "seamlines.geojson"]
        for p in photos:
            if r.per_photo and coverage.get(p, 1.0) < LOW_COVERAGE:
                run.warnings.append(f"photo {p}: only {coverage[p]:.0%} of its orthophoto has data (check the scan, "
                                    "its interior orientation and the masks)")
        n_none = mosaic_no_height if mosaic_no_height is not None else sum(no_height.values())
        if n_none:
            where = "of the mosaic" if mosaic_no_height is not None else "of the photo rasters"
            run.warnings.append(f"{n_none} pixels {where} have no height in the surface ({surface.description}: "
                                "its nodata, NaN or beyond its edge): no data there")
        total = _Stats()
        for s in stats.values():
            total.merge(s)
        files.append("ortho.json")
        report = {
            "gsd_m": gsd, "surface": surface.description, "crs": project.crs,
            "grid": {"x0_m": mosaic_grid.x0_m, "y0_m": mosaic_grid.y0_m, "width": mosaic_grid.width,
                     "height": mosaic_grid.height},
            "resampling": r.resampling,
            "compression": {"method": r.compress, "jpeg_quality": r.jpeg_quality if r.compress == "jpeg" else None,
                            "deflate_level": r.deflate_level if r.compress == "deflate" else None},
            "threads": run.threads,
            "size": {"pixels": pixels, "limit_pixels": size_limit_px(_scan_pixels(scans, photos), r.max_pixels)},
            "interpolation": {"tolerance_px": lattice.TOLERANCE_PX,
                              "table_error_px": max(_table_error(pr) for pr in projectors.values()),
                              **total.report()},
            "no_height": {"mosaic_px": mosaic_no_height, "photo_px": sum(no_height.values()) if r.per_photo else None},
            "photos": {p: {"raster": f"ortho_{p}.tif" if r.per_photo else None, "coverage": coverage.get(p),
                           "no_height_px": no_height.get(p),
                           "native_gsd_m": native[p], "overview_level": projectors[p].level, "gain": gains[p],
                           "interpolation_error_px": stats[p].error_px if stats[p].checked else None,
                           "interpolation_table_error_px": _table_error(projectors[p])}
                       for p in photos},
            "mosaic": "mosaic.tif" if r.mosaic else None,
            "seamlines": "seamlines.geojson" if r.mosaic else None,
            "files": files,
            "warnings": run.warnings,
        }
        (stage / "ortho.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    if run.progress_cb is not None:
        run.progress_cb(1.0, "done")
    return OrthoResult(written, mosaic_path, seam_path, out / "ortho.json", gsd, mosaic_grid, surface.description,
                       coverage, gains, run.warnings, total.error_px if total.checked else float("nan"), pixels,
                       files, n_none)


@contextmanager
def _faults_named(out: Path):
    """A file-system failure while the result is staged (``ortho.json``, the seamlines), named as
    the moves' are (``atomic.FAULTS``: disk full, quota, file size limit, permission); the staging
    folder is already gone (``staged``)."""
    try:
        yield
    except OSError as exc:
        raise AerotriError(f"files cannot be written to {out}: {describe_os_error(exc)}") from None


def _table_error(pr: PhotoProjector) -> float:
    """The largest error of a photo's image-plane table (``lattice.ImageTable``), px."""
    assert pr.lattice is not None
    return pr.lattice.table.error_px


def _scan_pixels(scans: dict[str, RasterReader], photos: list[str]) -> int:
    return sum(scans[p].width * scans[p].height for p in photos)


def _check_size(r: OrthoRequest, photos, grids, mosaic_grid, scans, gsd: float) -> int:
    """The pixels the run would write; refused (InputError) above ``size_limit_px``."""
    per = sum(grids[p].width * grids[p].height for p in photos) if r.per_photo else 0
    mos = mosaic_grid.width * mosaic_grid.height if r.mosaic else 0
    pixels = per + mos
    first = scans[photos[0]]
    bytes_per_px = (first.n_bands + 1) * first.dtype.itemsize
    scan_px = _scan_pixels(scans, photos)
    limit = size_limit_px(scan_px, r.max_pixels)
    if pixels > limit:
        what = " and ".join(x for x in (f"{len(photos)} photo raster(s)" if r.per_photo else "",
                                        f"a mosaic of {mosaic_grid.width} × {mosaic_grid.height}" if r.mosaic else "")
                            if x)
        rule = (f"max_pixels = {limit:.3g}" if r.max_pixels is not None else
                f"{OVERSAMPLING_LIMIT} × the scans' pixels, at least {MIN_LIMIT_PX:.0e}")
        raise InputError(f"the output would be {pixels:.3g} pixels ({what}; {pixels * bytes_per_px / 1e9:.3g} GB "
                         f"before compression) at gsd = {gsd:g} m: {pixels / max(scan_px, 1):.3g} × the "
                         f"{scan_px:.3g} pixels of the scans. The limit is {limit:.3g} pixels ({rule}); check gsd "
                         "and the surface (height, the DEM's heights), or raise max_pixels")
    return pixels


class _Closer:
    """Closes the photo rasters one after the other in a thread of its own: the overviews of one photo
    (GDAL reads the raster back, averages and compresses: a few seconds on one core) are built while
    the blocks of the next are computed. At most one close runs: the next photo's raster waits for
    the one before (``close``), and leaving the ``with`` block waits for the last; a failed close is
    raised there (the writer has deleted its file), and on an error every writer handed over is
    still closed or aborted before the staging folder goes."""

    def __init__(self):
        self._pool = ThreadPoolExecutor(1, thread_name_prefix="aerotri-ortho-close")
        self._pending: Future | None = None

    def close(self, writer: GeoTiffWriter) -> None:
        try:
            self.wait()
        except BaseException:
            writer.abort()  # the one before failed: this one is not finished either
            raise
        self._pending = self._pool.submit(writer.close)

    def wait(self) -> None:
        if self._pending is not None:
            pending, self._pending = self._pending, None
            pending.result()

    def __enter__(self) -> _Closer:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            if exc_type is None:
                self.wait()
        finally:
            self._pool.shutdown(wait=True)  # an error elsewhere: the close in flight finishes (or fails) first


class _Context:
    """What the blocks of a run share: the request, the surface, the photos' projectors."""

    def __init__(self, run: _Run, surface, projectors: dict[str, PhotoProjector], oriented, gsd: float):
        self.run, self.surface, self.projectors, self.oriented, self.gsd = run, surface, projectors, oriented, gsd
        first = next(iter(projectors.values())).scan
        self.dtype, self.n_bands = first.dtype, first.n_bands

    def _writer(self, path: Path, display: Path, grid: GridSpec, wkt: str, n_bands: int, dtype) -> GeoTiffWriter:
        r = self.run.r
        return GeoTiffWriter(path, grid.width, grid.height, n_bands, dtype, grid=grid, wkt=wkt, alpha=True,
                             compress=r.compress, jpeg_quality=r.jpeg_quality, num_threads=self.run.threads,
                             display=display, deflate_level=r.deflate_level)

    # --- one photo -------------------------------------------------------------------------

    def _photo_block(self, p: str, grid: GridSpec, col0: int, row0: int, bw: int, bh: int):
        """(data bands × bh × bw, alpha, pixels with data, projection, pixels without height) of one block
        of a photo's raster."""
        pr = self.projectors[p]
        e, n = _axes(grid, col0, row0, bw, bh)
        heights = self.surface.heights_grid(e, n)
        b = pr.block(e, n, heights, self.surface.heights)
        vals, good = pr.block_values(b, self.run.r.resampling)
        data = _cast(vals, pr.scan.dtype).reshape(-1, bh, bw)
        return data, _alpha(good, (bh, bw)), int(good.sum()), b.projection, b.no_height_px

    def write_photo(self, path: Path, display: Path, grid: GridSpec, p: str, wkt: str,
                    stats: _Stats) -> tuple[float, int, GeoTiffWriter]:
        """Write the blocks of one photo's raster: (the fraction of its grid with data, its pixels
        without height, the writer). The caller closes the writer (its overviews and the last
        tiles: ``_Closer``); on an error or a cancel here the file is deleted."""
        pr = self.projectors[p]
        seen = [0, 0]
        w = self._writer(path, display, grid, wkt, pr.scan.n_bands, pr.scan.dtype)
        try:
            def consume(job, result):
                data, alpha, n_good, proj, n_none = result
                w.write(job[2], job[3], data, alpha=alpha)
                seen[0] += n_good
                seen[1] += n_none
                stats.add(proj)
                self.run.tick(f"orthophoto of {p}")

            self.run.in_order(((p, grid, *b) for b in _blocks(grid, self.run.r.block_px)), self._photo_block,
                              consume)
            self.run.check_cancel()
        except BaseException:
            w.abort()
            raise
        return seen[0] / float(grid.width * grid.height), seen[1], w

    # --- the mosaic from the photo rasters (no second resampling) ---------------------------

    def compose_mosaic(self, path: Path, display: Path, grid: GridSpec, grids, rasters: dict[str, Path], wkt,
                       gains, photo_no_height: dict[str, int]) -> int:
        """The mosaic from the photo rasters; returns its pixels without height (on a photo's format,
        no height: projected again only in the blocks of a photo whose raster has such pixels,
        ``photo_no_height``: a photo without them adds none to the mosaic's)."""
        none_px: dict[tuple[int, int], int] = {}
        readers = {p: open_raster(rasters[p], f"orthophoto of photo {p}") for p in rasters}
        try:
            offset = {p: (int(round((grid.x0_m - grids[p].x0_m) / grid.gsd_m)),
                          int(round((grids[p].y0_m - grid.y0_m) / grid.gsd_m))) for p in rasters}
            order = {p: k for k, p in enumerate(rasters)}
            gained = any(gains[p] != 1.0 for p in rasters)

            def block(col0, row0, bw, bh):
                cands = [p for p in rasters if _intersects(grid, col0, row0, bw, bh, grids[p])]
                e, n = _axes(grid, col0, row0, bw, bh)
                best = np.full((bh, bw), np.inf)
                out = np.zeros((self.n_bands, bh, bw), np.float64 if gained else self.dtype)
                best_k = None
                # The nearest nadir wins; of equal distances the first photo in the photos' order, as in _choose.
                # The photos are read nearest first: once every pixel has a photo, one whose nadir is farther
                # from the whole block than the farthest chosen cannot win a pixel, and is not read.
                lower = {p: _lower_d2(e, n, self.oriented[p].centre_enh) for p in cands}
                farthest = np.inf  # the largest chosen distance (inf while a pixel has no photo)
                for p in sorted(cands, key=lambda q: (lower[q], order[q])):
                    if lower[p] > farthest:
                        break
                    data, ok = readers[p].read(col0 + offset[p][0], row0 + offset[p][1], bw, bh)
                    c = self.oriented[p].centre_enh
                    d2 = (n - c[1])[:, None] ** 2 + (e - c[0])[None, :] ** 2  # separable: E by column, N by row
                    values = data * gains[p] if gained else data
                    if best_k is None:  # the first photo read takes every pixel it sees
                        all_ok = bool(ok.all())
                        if not all_ok:
                            np.copyto(d2, np.inf, where=~ok)
                            np.copyto(values, 0, where=~ok[None])
                        best, out = d2, values
                        best_k = np.full((bh, bw), order[p], np.int32)
                    else:
                        take = ok & (d2 < best)
                        tie = ok & (d2 == best)
                        if tie.any():
                            take |= tie & (order[p] < best_k)
                        np.copyto(best, d2, where=take)
                        np.copyto(best_k, order[p], where=take)
                        np.copyto(out, values, where=take[None])
                    farthest = float(best.max())
                if any(photo_no_height.get(p, 0) for p in cands):
                    none_px[(col0, row0)] = self._no_height(e, n, [p for p in cands if photo_no_height.get(p, 0)])
                return (_cast(out, self.dtype) if gained else out), _alpha(np.isfinite(best), (bh, bw))

            self._write_blocks(path, display, grid, wkt, block)
        finally:
            for rd in readers.values():
                rd.close()
        return sum(none_px.values())

    def _no_height(self, e: np.ndarray, n: np.ndarray, cands: list[str]) -> int:
        """Pixels of a mosaic block (E[j], N[i]) whose ground has no height and that a photo of
        ``cands`` would show (on its format at a height of the terrain)."""
        if not cands:
            return 0
        heights = self.surface.heights_grid(e, n)
        if not np.isnan(heights).any():
            return 0
        unseen = np.zeros(heights.size, bool)
        for p in cands:
            b = self.projectors[p].block(e, n, heights, self.surface.heights)
            if b.no_height is not None:
                unseen |= b.no_height
        return int(unseen.sum())

    # --- the mosaic computed directly (each pixel resampled once, from the photo chosen) ----

    def write_mosaic(self, path: Path, display: Path, grid: GridSpec, grids, wkt, gains,
                     stats: dict[str, _Stats]) -> int:
        """The mosaic computed directly; returns its pixels without height (on a photo's format)."""
        photos = list(self.projectors)
        results: dict[tuple[int, int], list] = {}
        none_px = [0]

        def block(col0, row0, bw, bh):
            cands = [p for p in photos if _intersects(grid, col0, row0, bw, bh, grids[p])]
            out = np.zeros((self.n_bands, bw * bh))
            valid = np.zeros(bw * bh, bool)
            projs = []
            unseen = None
            if cands:
                e, n = _axes(grid, col0, row0, bw, bh)
                heights = self.surface.heights_grid(e, n)
                ge, gn = np.meshgrid(e, n)
                d2 = np.full((len(cands), bw * bh), np.inf)
                pix = []
                for k, p in enumerate(cands):
                    b = self.projectors[p].block(e, n, heights, self.surface.heights)
                    c = self.oriented[p].centre_enh
                    d2[k] = np.where(b.valid, ((ge - c[0]) ** 2 + (gn - c[1]) ** 2).ravel(), np.inf)
                    pix.append(b)
                    projs.append((p, b.projection))
                    if b.no_height is not None:
                        unseen = b.no_height if unseen is None else unseen | b.no_height
                open_ = np.isfinite(d2).any(axis=0)
                while open_.any():  # the nearest nadir first; a photo whose scan has no value here: the next
                    k_best = np.argmin(d2, axis=0)
                    for k, p in enumerate(cands):
                        sel = open_ & (k_best == k)
                        if not sel.any():
                            continue
                        vals, good = self.projectors[p].block_values(pix[k], self.run.r.resampling, sel)
                        use = sel & good
                        out[:, use] = vals[:, use] * gains[p]
                        valid |= use
                        open_ &= ~use
                        d2[k, sel & ~good] = np.inf
                    open_ &= np.isfinite(d2).any(axis=0)
            results[(col0, row0)] = [projs, int(unseen.sum()) if unseen is not None else 0]
            return _cast(out, self.dtype).reshape(self.n_bands, bh, bw), _alpha(valid, (bh, bw))

        def after(job):
            projs, n_none = results.pop((job[0], job[1]), [[], 0])
            for p, proj in projs:
                stats[p].add(proj)
            none_px[0] += n_none

        self._write_blocks(path, display, grid, wkt, block, after)
        return none_px[0]

    def _write_blocks(self, path, display, grid, wkt, block, after=None) -> None:
        with self._writer(path, display, grid, wkt, self.n_bands, self.dtype) as w:
            def consume(job, result):
                data, alpha = result
                w.write(job[0], job[1], data, alpha=alpha)
                if after is not None:
                    after(job)
                self.run.tick("mosaic")

            self.run.in_order(_blocks(grid, self.run.r.block_px), block, consume)
            self.run.check_cancel()


SURFACE_DISTANCE = 0.5  # the surface may lie this fraction of the cameras' height above the ground points away


def _check_surface_height(surface, ground, oriented, photos, h_lo: float, h_hi: float) -> None:
    """The surface lies near the ground the solution's points were triangulated at: farther from
    their heights than half the cameras' height above them (a height in feet taken as metres, a
    sign lost, a DEM of another place) is refused; without ground points it is not checked."""
    if ground is None or not len(ground):
        return
    med = float(np.median(ground[:, 2]))
    above = float(np.median([oriented[p].centre_enh[2] for p in photos])) - med
    if above <= 0:
        return
    dist = max(h_lo - med, med - h_hi, 0.0)
    if dist > SURFACE_DISTANCE * above:
        raise InputError(f"the surface ({surface.description}; heights {h_lo:.6g} … {h_hi:.6g} m) is {dist:.6g} m from "
                         f"the solution's ground points (median height {med:.6g} m, the cameras {above:.6g} m above "
                         "them); check height, or the DEM's heights and vertical reference")


def _check_coverage(surface, rings: dict[str, np.ndarray], dem, warnings: list[str]) -> None:
    """A DEM is taken as it is, holes and all (a stereo DEM's nodata): its pixels without height get no
    data. Only a photo under whose footprint the surface gives no height at all is refused (a DEM of
    another place, or one that misses the photo); one with a part uncovered is warned about."""
    short, part = [], []
    for p, ring in rings.items():
        poly = ring
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        t = np.linspace(0.02, 0.98, COVERAGE_LATTICE)
        gx, gy = np.meshgrid(lo[0] + (hi[0] - lo[0]) * t, lo[1] + (hi[1] - lo[1]) * t)
        inside = _inside(poly, gx.ravel(), gy.ravel())
        h = surface.heights(gx.ravel()[inside], gy.ravel()[inside])
        frac = float(np.mean(~np.isfinite(h))) if h.size else 1.0
        if frac >= 1.0:
            short.append(p)
        elif frac > 0.01:
            part.append(f"{p} ({frac:.0%})")
    if short:
        raise InputError(f"the DEM {dem} does not cover the photos: {', '.join(short)} — it gives no height under "
                         "them (its nodata, NaN, or beyond its edge everywhere under them); give a DEM over these "
                         "photos (in any CRS), or a constant height")
    if part:
        warnings.append(f"the DEM {dem} has no height under part of photo(s) {', '.join(part)}: no data there")


def _inside(ring: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points inside a closed polygon ring (even-odd rule)."""
    inside = np.zeros(x.shape, bool)
    xs, ys = ring[:, 0], ring[:, 1]
    for i in range(len(ring)):
        x1, y1, x2, y2 = xs[i - 1], ys[i - 1], xs[i], ys[i]
        cross = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cross & (x < xi)
    return inside


def _lower_d2(e: np.ndarray, n: np.ndarray, centre_enh) -> float:
    """The least squared horizontal distance from a nadir (E, N) to the pixel centres of a block
    (E[j], N[i]): the nearest point of their box."""
    de = max(float(e.min()) - centre_enh[0], 0.0, centre_enh[0] - float(e.max()))
    dn = max(float(n.min()) - centre_enh[1], 0.0, centre_enh[1] - float(n.max()))
    return de * de + dn * dn


def _intersects(a: GridSpec, col0, row0, bw, bh, b: GridSpec) -> bool:
    x0, y0 = a.x0_m + col0 * a.gsd_m, a.y0_m - row0 * a.gsd_m
    x1, y1 = x0 + bw * a.gsd_m, y0 - bh * a.gsd_m
    return not (x1 <= b.x0_m or x0 >= b.x0_m + b.width * b.gsd_m or y1 >= b.y0_m or y0 <= b.y0_m - b.height * b.gsd_m)


def _ground_local(frame: LocalFrame, grid: GridSpec, col0, row0, bw, bh, surface):
    """Output pixel centres of a window: E, N (bh × bw) and their local-frame points (N×3, NaN off
    the surface), exactly (the coarse grids of the gains and the seamlines)."""
    e1, n1 = _axes(grid, col0, row0, bw, bh)
    e, n = np.meshgrid(e1, n1)
    h = surface.heights_grid(e1, n1).ravel()
    local = np.full((h.size, 3), np.nan)
    ok = np.isfinite(h)
    if ok.any():
        local[ok] = frame.local_from_crs(np.column_stack([e.ravel()[ok], n.ravel()[ok], h[ok]]))
    return e, n, local


def _choose(e, n, local, projectors, oriented, candidates):
    """Per pixel: index into ``candidates`` of the nearest nadir among the photos that see it
    (−1: none), and each candidate's scan px where it was evaluated.

    The photos are tried in the order of their nadir distance, each only on the pixels still
    without a photo: the Voronoi rule with fall-back, at little more than one projection per pixel.
    """
    m = e.size
    k_n = len(candidates)
    d2 = np.empty((k_n, m))
    for k, p in enumerate(candidates):
        c = oriented[p].centre_enh
        d2[k] = (e.ravel() - c[0]) ** 2 + (n.ravel() - c[1]) ** 2
    order = np.argsort(d2, axis=0)
    label = np.full(m, -1)
    pxs = {p: np.zeros((m, 2)) for p in candidates}
    open_ = np.isfinite(local).all(axis=1)
    for rank in range(k_n):
        if not open_.any():
            break
        for k, p in enumerate(candidates):
            idx = np.flatnonzero(open_ & (order[rank] == k))
            if not idx.size:
                continue
            px, ok = projectors[p].pixels(local[idx])
            pxs[p][idx] = px
            hit = idx[ok]
            label[hit] = k
            open_[hit] = False
    return label, pxs


def _coarse(grid: GridSpec, side: int) -> GridSpec:
    f = max(1, int(math.ceil(max(grid.width, grid.height) / side)))
    return GridSpec(grid.x0_m, grid.y0_m, grid.gsd_m * f, int(math.ceil(grid.width / f)),
                    int(math.ceil(grid.height / f)))


def _seamlines(run, path, grid, projectors, oriented, frame, surface, wkt, photos) -> int:
    """The regions each photo gives the mosaic, from the selection rule on a coarse grid."""
    cg = _coarse(grid, MAX_LABEL_PX)
    labels = np.full((cg.height, cg.width), -1, np.int32)
    for col0, row0, bw, bh in _blocks(cg, 512):
        run.check_cancel()
        e, n, local = _ground_local(frame, cg, col0, row0, bw, bh, surface)
        label, _ = _choose(e, n, local, projectors, oriented, photos)
        labels[row0:row0 + bh, col0:col0 + bw] = label.reshape(bh, bw)
    run.tick("seamlines")
    return polygonize_labels(labels, cg, wkt, photos, path)


def _gains(run, grid, projectors, frame, surface) -> dict[str, float]:
    """Gains g_i with Σ log g_i = 0 that best equalise the mean grey value of every pair of
    overlapping photos over their common ground (least squares on log-means)."""
    photos = list(projectors)
    cg = _coarse(grid, BALANCE_SAMPLES)
    e, n, local = _ground_local(frame, cg, 0, 0, cg.width, cg.height, surface)
    vals = np.full((len(photos), e.size), np.nan)
    for k, p in enumerate(photos):
        px, ok = projectors[p].pixels(local)
        v, good = projectors[p].values(px, ok, "bilinear")
        vals[k, good] = v.mean(axis=0)[good]
    rows, rhs = [], []
    for i in range(len(photos)):
        for j in range(i + 1, len(photos)):
            both = np.isfinite(vals[i]) & np.isfinite(vals[j]) & (vals[i] > 0) & (vals[j] > 0)
            if both.sum() < 50:
                continue
            a = np.zeros(len(photos))
            a[i], a[j] = 1.0, -1.0
            rows.append(a)
            rhs.append(math.log(vals[j][both].mean()) - math.log(vals[i][both].mean()))
    run.tick("gains")
    if not rows:
        run.warnings.append("gain balancing: no overlaps to balance on; gains are 1")
        return {p: 1.0 for p in photos}
    a = np.vstack(rows + [np.ones(len(photos))])
    b = np.array(rhs + [0.0])
    x = np.linalg.lstsq(a, b, rcond=None)[0]
    return {p: float(math.exp(v)) for p, v in zip(photos, x)}
