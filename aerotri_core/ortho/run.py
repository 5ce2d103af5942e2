"""``orthorectify(OrthoRequest) -> OrthoResult``: orthophotos and a mosaic from a solved block.

1. The project (cameras, fiducials, ``[photos] images``) and the solution folder
   (``results.run_folder``: photos.csv in the frame of report.json's origin, points.csv for a
   TIN, cameras.csv for self-calibrated cameras) are read and matched by photo id.
2. Each photo's interior orientation is fitted as the solver fits it (``imaging.refine``), its
   image chain built (``imaging.photo.PhotoGeometry``): the same chain as the bundle.
3. The output grid: GSD from the scan pixel and the photo scale unless given; every photo's
   grid is the box of its format edge cast on the lowest and highest terrain, snapped to
   multiples of the GSD so that all rasters and the mosaic share one lattice.
4. Block by block (``block_px`` square, aligned to the GeoTIFF tiles): output pixel centres →
   heights from the surface → local frame → each photo's scan px (``backward.PhotoProjector``)
   → resampled values; alpha 0 where no photo sees the ground.
5. Mosaic: each pixel from the photo whose nadir (camera centre E, N) is nearest among those
   that see it — Voronoi seamlines, with fall-back to the next photo over fiducial marks and
   format edges; optional gains (log-mean differences over the overlaps, least squares with the
   gains' geometric mean 1); seamlines as polygons (seamlines.geojson) from a coarse label grid.

Everything is written into a staging folder and moved into ``out_dir`` at the end: a failed or
cancelled run leaves no half-written file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import Cancelled, InputError
from ..geometry import rotation
from ..geometry.frames import LocalFrame
from ..imaging.surface import surface_for
from ..project import CameraKind, read_project
from ..raster import GeoTiffWriter, GridSpec, open_scan, polygonize_labels
from ..raster.gdal_raster import TILE_PX
from ..results.output import staged
from ..results.run_folder import read_run_folder
from .backward import OrientedPhoto, PhotoProjector
from .request import RESAMPLING, OrthoRequest, OrthoResult

MAX_LABEL_PX = 1024  # the seamline label grid has at most this many pixels a side
BALANCE_SAMPLES = 256  # a side of the lattice the gains are estimated on
COVERAGE_LATTICE = 24  # DEM coverage is checked on this many positions a side per photo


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


def _blocks(grid: GridSpec, block: int):
    for row0 in range(0, grid.height, block):
        for col0 in range(0, grid.width, block):
            yield col0, row0, min(block, grid.width - col0), min(block, grid.height - row0)


class _Run:
    def __init__(self, request: OrthoRequest, progress, cancel):
        self.r = request
        self.progress_cb, self.cancel_cb = progress, cancel
        self.done = 0
        self.total = 1
        self.warnings: list[str] = []

    def tick(self, message: str) -> None:
        if self.cancel_cb is not None and self.cancel_cb():
            raise Cancelled("the orthophoto run was cancelled")
        self.done += 1
        if self.progress_cb is not None:
            self.progress_cb(min(1.0, self.done / self.total), message)


LATTICE_PX = 16  # the smooth map (E, N) → local frame is computed exactly every so many pixels


def _ground_local(frame: LocalFrame, grid: GridSpec, col0, row0, bw, bh, surface):
    """Output pixel centres of a block: E, N (bh × bw) and their local-frame points (N×3, NaN off the surface).

    For a 2-D (non-compound) CRS the local point is exactly affine in the height for a given
    E, N (geodetic → geocentric is linear in h, geocentric → local is affine), so
    local = A(E, N) + H·B(E, N) with A and B computed exactly on a lattice every LATTICE_PX
    pixels and interpolated linearly (error below 0.1 mm over a lattice cell); compound CRSs and
    LOCAL projects go point by point.
    """
    e, n = grid.centres(col0, row0, bw, bh)
    h = surface.heights(e.ravel(), n.ravel())
    local = np.full((h.size, 3), np.nan)
    ok = np.isfinite(h)
    if not ok.any():
        return e, n, local
    if frame.is_local or getattr(frame, "_compound", False) or bw * bh < 4 * LATTICE_PX**2:
        local[ok] = frame.local_from_crs(np.column_stack([e.ravel()[ok], n.ravel()[ok], h[ok]]))
        return e, n, local
    kc = _knots(bw, LATTICE_PX)
    kr = _knots(bh, LATTICE_PX)
    le, ln = grid.x0_m + (col0 + kc) * grid.gsd_m, grid.y0_m - (row0 + kr) * grid.gsd_m
    ge, gn = np.meshgrid(le, ln)
    flat = np.column_stack([ge.ravel(), gn.ravel()])
    a = frame.local_from_crs(np.column_stack([flat, np.zeros(len(flat))]))
    b = frame.local_from_crs(np.column_stack([flat, np.full(len(flat), 1000.0)])) - a
    wc = _hat(np.arange(bw) + 0.5, kc)
    wr = _hat(np.arange(bh) + 0.5, kr)
    shape = ge.shape
    for k in range(3):
        ak = (wr @ a[:, k].reshape(shape) @ wc.T).ravel()
        bk = (wr @ b[:, k].reshape(shape) @ wc.T).ravel()
        local[:, k] = ak + h * (bk / 1000.0)
    local[~ok] = np.nan
    return e, n, local


def _knots(n: int, step: int) -> np.ndarray:
    k = np.arange(0, n, step, dtype=float) + 0.5
    return np.r_[k, n - 0.5] if k[-1] < n - 0.5 else (k if len(k) > 1 else np.r_[k, k + 1.0])


def _hat(x: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Weights (len(x) × len(knots)) of linear interpolation between increasing knots."""
    k = np.clip(np.searchsorted(knots, x, side="right") - 1, 0, len(knots) - 2)
    t = (x - knots[k]) / (knots[k + 1] - knots[k])
    w = np.zeros((x.size, knots.size))
    w[np.arange(x.size), k] = 1 - t
    w[np.arange(x.size), k + 1] = t
    return w


def _cast(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.clip(np.rint(values), info.min, info.max).astype(dtype)
    return values.astype(dtype)


def orthorectify(request: OrthoRequest, progress: Callable[[float, str], None] | None = None,
                 cancel: Callable[[], bool] | None = None) -> OrthoResult:
    """Orthophotos (one per photo) and/or a mosaic; see the module docstring.

    :raises InputError: the project, solution, DEM or scans do not fit together (the message
        names the file, photo or parameter).
    :raises Cancelled: ``cancel()`` returned True (nothing is written).
    """
    r = request
    if r.resampling not in RESAMPLING:
        raise InputError(f"resampling must be one of {', '.join(RESAMPLING)}, got {r.resampling!r}")
    if r.block_px <= 0 or r.block_px % TILE_PX:
        raise InputError(f"block_px must be a positive multiple of {TILE_PX}, got {r.block_px}")
    if r.gsd_m is not None and not (r.gsd_m > 0 and math.isfinite(r.gsd_m)):
        raise InputError(f"gsd must be a positive number of metres, got {r.gsd_m!r}")
    if not (r.per_photo or r.mosaic):
        raise InputError("nothing to write: ask for the photos' orthophotos, the mosaic, or both")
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
    scans = {}
    try:
        for p in photos:
            scans[p] = open_scan(project.image_path(p), f"scan of photo {p}")
        return _orthorectify(run, project, photos, oriented, frame, surface, scans, geometries)
    finally:
        for s in scans.values():
            s.close()
        surface.close()


def _orthorectify(run: _Run, project, photos, oriented, frame, surface, scans, geometries) -> OrthoResult:
    r = run.r
    projectors = {p: PhotoProjector(geometries[p], scans[p], r.fiducial_mask_mm, r.edge_mask_mm) for p in photos}
    bands = {scans[p].n_bands for p in photos}
    dtypes = {scans[p].dtype for p in photos}
    if r.mosaic and (len(bands) > 1 or len(dtypes) > 1):
        raise InputError("the mosaic needs scans of one kind: " + ", ".join(
            f"{p}: {scans[p].n_bands} band(s) {scans[p].dtype}" for p in photos))
    h_lo, h_hi = surface.range_m()
    h_mid = 0.5 * (h_lo + h_hi)
    origin_h = frame.origin_enh[2]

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
        pad = 2 * gsd + 0.002 * (oriented[p].centre_enh[2] - h_lo)  # earth curvature and rounding
        grids[p] = _snap(allp[:, 0].min() - pad, allp[:, 1].min() - pad, allp[:, 0].max() + pad,
                         allp[:, 1].max() + pad, gsd)
        rings[p] = pts[2][:, :2]
        pr.level = scans[p].level_for(gsd / native[p]) if gsd / native[p] >= 2 else 0
    mosaic_grid = _union([grids[p] for p in photos])
    _check_coverage(surface, rings, r.dem)

    photo_blocks = sum(len(list(_blocks(grids[p], r.block_px))) for p in photos) if r.per_photo else 0
    mosaic_blocks = len(list(_blocks(mosaic_grid, r.block_px))) if r.mosaic else 0
    run.total = photo_blocks + mosaic_blocks + (2 if r.mosaic else 0)
    out = Path(r.out_dir)
    wkt = frame.wkt
    coverage: dict[str, float] = {}
    written: dict[str, Path] = {}
    gains = {p: 1.0 for p in photos}
    mosaic_path = seam_path = None
    with staged(out, ".aerotri-ortho-") as (stage, _moved):
        if r.per_photo:
            for p in photos:
                name = f"ortho_{p}.tif"
                coverage[p] = _write_photo(run, stage / name, grids[p], projectors[p], frame, surface, wkt)
                written[p] = out / name
        if r.mosaic:
            if r.balance:
                gains = _gains(run, mosaic_grid, projectors, oriented, frame, surface)
            _write_mosaic(run, stage / "mosaic.tif", mosaic_grid, projectors, oriented, frame, surface, wkt, gains,
                          grids)
            n_poly = _seamlines(run, stage / "seamlines.geojson", mosaic_grid, projectors, oriented, frame, surface,
                                wkt, photos)
            if n_poly == 0:
                run.warnings.append("no photo sees the ground of the mosaic: the seamlines are empty")
            mosaic_path, seam_path = out / "mosaic.tif", out / "seamlines.geojson"
        report = {
            "gsd_m": gsd, "surface": surface.description, "crs": project.crs,
            "grid": {"x0_m": mosaic_grid.x0_m, "y0_m": mosaic_grid.y0_m, "width": mosaic_grid.width,
                     "height": mosaic_grid.height},
            "resampling": r.resampling,
            "photos": {p: {"raster": f"ortho_{p}.tif" if r.per_photo else None, "coverage": coverage.get(p),
                           "native_gsd_m": native[p], "overview_level": projectors[p].level, "gain": gains[p]}
                       for p in photos},
            "mosaic": "mosaic.tif" if r.mosaic else None,
            "seamlines": "seamlines.geojson" if r.mosaic else None,
            "warnings": run.warnings,
        }
        (stage / "ortho.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    if run.progress_cb is not None:
        run.progress_cb(1.0, "done")
    return OrthoResult(written, mosaic_path, seam_path, out / "ortho.json", gsd, mosaic_grid, surface.description,
                       coverage, gains, run.warnings)


def _check_coverage(surface, rings: dict[str, np.ndarray], dem) -> None:
    """Every photo's footprint must lie on the surface (a DEM may not cover it)."""
    short = []
    for p, ring in rings.items():
        poly = ring
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        t = np.linspace(0.02, 0.98, COVERAGE_LATTICE)
        gx, gy = np.meshgrid(lo[0] + (hi[0] - lo[0]) * t, lo[1] + (hi[1] - lo[1]) * t)
        inside = _inside(poly, gx.ravel(), gy.ravel())
        h = surface.heights(gx.ravel()[inside], gy.ravel()[inside])
        frac = float(np.mean(~np.isfinite(h))) if h.size else 1.0
        if frac > 0.01:
            short.append(f"{p} ({frac:.0%} uncovered)")
    if short:
        raise InputError(f"the DEM {dem} does not cover the photos: {', '.join(short)}; give a DEM over the whole "
                         "block (in any CRS), or a constant height")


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


def _write_photo(run: _Run, path: Path, grid: GridSpec, pr: PhotoProjector, frame, surface, wkt) -> float:
    dtype = pr.scan.dtype
    seen = 0
    with GeoTiffWriter(path, grid.width, grid.height, pr.scan.n_bands, dtype, grid=grid, wkt=wkt, alpha=True) as w:
        for col0, row0, bw, bh in _blocks(grid, run.r.block_px):
            _e, _n, local = _ground_local(frame, grid, col0, row0, bw, bh, surface)
            px, ok = pr.pixels(local)
            vals, valid = pr.values(px, ok, run.r.resampling)
            seen += int(valid.sum())
            w.write(col0, row0, _cast(vals, dtype).reshape(-1, bh, bw),
                    alpha=np.where(valid, 255, 0).astype(np.uint8).reshape(bh, bw))
            run.tick(f"orthophoto of {pr.oriented.photo}")
    return seen / float(grid.width * grid.height)


def _intersects(a: GridSpec, col0, row0, bw, bh, b: GridSpec) -> bool:
    x0, y0 = a.x0_m + col0 * a.gsd_m, a.y0_m - row0 * a.gsd_m
    x1, y1 = x0 + bw * a.gsd_m, y0 - bh * a.gsd_m
    return not (x1 <= b.x0_m or x0 >= b.x0_m + b.width * b.gsd_m or y1 >= b.y0_m or y0 <= b.y0_m - b.height * b.gsd_m)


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


def _write_mosaic(run, path, grid, projectors, oriented, frame, surface, wkt, gains, grids) -> None:
    photos = list(projectors)
    first = projectors[photos[0]].scan
    dtype, nb = first.dtype, first.n_bands
    with GeoTiffWriter(path, grid.width, grid.height, nb, dtype, grid=grid, wkt=wkt, alpha=True) as w:
        for col0, row0, bw, bh in _blocks(grid, run.r.block_px):
            cands = [p for p in photos if _intersects(grid, col0, row0, bw, bh, grids[p])]
            out = np.zeros((nb, bw * bh))
            valid = np.zeros(bw * bh, bool)
            if cands:
                e, n, local = _ground_local(frame, grid, col0, row0, bw, bh, surface)
                label, pxs = _choose(e, n, local, projectors, oriented, cands)
                for k, p in enumerate(cands):
                    sel = label == k
                    if not sel.any():
                        continue
                    vals, good = projectors[p].values(pxs[p], sel, run.r.resampling)
                    use = sel & good
                    out[:, use] = vals[:, use] * gains[p]
                    valid |= use
            w.write(col0, row0, _cast(out, dtype).reshape(nb, bh, bw),
                    alpha=np.where(valid, 255, 0).astype(np.uint8).reshape(bh, bw))
            run.tick("mosaic")


def _coarse(grid: GridSpec, side: int) -> GridSpec:
    f = max(1, int(math.ceil(max(grid.width, grid.height) / side)))
    return GridSpec(grid.x0_m, grid.y0_m, grid.gsd_m * f, int(math.ceil(grid.width / f)),
                    int(math.ceil(grid.height / f)))


def _seamlines(run, path, grid, projectors, oriented, frame, surface, wkt, photos) -> int:
    """The regions each photo gives the mosaic, from the selection rule on a coarse grid."""
    cg = _coarse(grid, MAX_LABEL_PX)
    labels = np.full((cg.height, cg.width), -1, np.int32)
    for col0, row0, bw, bh in _blocks(cg, 512):
        e, n, local = _ground_local(frame, cg, col0, row0, bw, bh, surface)
        label, _ = _choose(e, n, local, projectors, oriented, photos)
        labels[row0:row0 + bh, col0:col0 + bw] = label.reshape(bh, bw)
    run.tick("seamlines")
    return polygonize_labels(labels, cg, wkt, photos, path)


def _gains(run, grid, projectors, oriented, frame, surface) -> dict[str, float]:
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
