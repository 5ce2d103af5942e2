"""``make_dem(DemRequest) -> DemResult``: the terrain from the solved stereo models.

1. The project and the solution (``results.run_folder``: the solve's own frame, solved cameras),
   each photo's image chain (``imaging.photo.PhotoGeometry``) and scan; the terrain's height
   range from the solved points (or the strips' ground heights).
2. The models (``pairs``): successive photos of each strip, across strips where they overlap;
   refused when they do not overlap or their base/height is below 0.1.
3. Per model: the rectification (``epipolar``) at the matching resolution — the overview whose
   pixel on the ground is at most half the DEM's cell — a seed disparity map on a coarse level of
   the whole overlap, then tile by tile (``tile_px``²): epipolar resampling of both scans, dense
   matching (``matching``: SGM or correlation, left–right check, least-squares sub-pixel and its
   σ), forward intersection (``triangulation``) of every match with its σ_H, the points binned to
   disk by output block (``fusion.Spill``).
4. Fusion and writing block by block (``writing``): median, MAD rejection, count and σ per cell;
   dem.tif, dem_sigma.tif, dem_count.tif (and dem_fill.tif with ``fill``); dem.json; dem.html.

Everything is written into a staging folder and moved into ``out_dir`` at the end
(``atomic.staged``): a failed or cancelled run leaves ``out_dir`` as it was. Memory is bounded by
the tile and the block, not by the size of the scans or of the DEM.
"""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from .. import options
from .._version import __version__
from ..atomic import staged
from ..errors import Cancelled, InputError
from ..geometry.crs import is_local
from ..measure.matching_backend import get_backend
from ..project import CameraKind, read_project
from ..raster import GridSpec, open_scan, png_bytes
from ..report.dem import relief_rgb, write_dem_html
from ..results.run_folder import RunFolder, read_run_folder
from .epipolar import Rectification, rectify
from .fusion import Spill
from .masks import FormatMask
from .matching import LSM_WINDOW_PX, match_pair
from .orientation import orientation_sigma_m
from .pairs import StereoModel, choose_models, footprint_en, inside_polygon
from .request import FILL_INTERPOLATE, METHODS, DemRequest, DemResult, ModelReport
from .triangulation import intersect
from .writing import exaggeration, hillshade, preview, write_rasters

SEED_MAX_PX = 1024  # the seed level's rectified image is at most this long
SEED_MARGIN_PX = 4  # added on both sides of a tile's range from the seed (matching pixels), besides 2 seed pixels
BLOCK_PAD_PX = 16  # rows and columns matched around a tile for the windows and the SGM paths
RANGE_MARGIN = 0.5  # the terrain range from the points grows by this share of itself on both sides …
RANGE_MARGIN_OF_HEIGHT = 0.05  # … and by at least this share of the flying height above it
NO_POINTS_MARGIN_OF_HEIGHT = 0.25  # without solved points: the strips' ground height ± this share of the height


INTERSECT_CHUNK = 262_144  # matches intersected and binned at a time


def release_memory() -> None:
    """Give the heap's free memory back to the system after a tile (glibc's ``malloc_trim``): the
    many large temporaries of a tile fragment the heap, and the resident size would grow with it.
    Nothing where the C library has no such call."""
    global _TRIM
    if _TRIM is None:
        try:
            import ctypes

            _TRIM = ctypes.CDLL("libc.so.6").malloc_trim
        except (OSError, AttributeError):
            _TRIM = False
    if _TRIM:
        _TRIM(0)


_TRIM: Any = None


class _Run:
    def __init__(self, progress, cancel):
        self.progress_cb, self.cancel_cb = progress, cancel
        self.done, self.total = 0, 1

    def tick(self, message: str) -> None:
        if self.cancel_cb is not None and self.cancel_cb():
            raise Cancelled("the DEM run was cancelled")
        self.done += 1
        if self.progress_cb is not None:
            self.progress_cb(min(1.0, self.done / max(self.total, 1)), message)


def _nice(value: float) -> float:
    if value <= 0 or not math.isfinite(value):
        return value
    p = 10 ** (math.floor(math.log10(value)) - 2)
    return round(value / p) * p


def _check(r: DemRequest) -> None:
    if r.gsd_m is not None:
        options.positive("gsd", r.gsd_m, "metres")
    options.one_of("method", r.method, METHODS)
    options.non_negative("fiducial_mask", r.fiducial_mask_mm, "mm")
    options.non_negative("edge_mask", r.edge_mask_mm, "mm")
    options.integer("tile_px", r.tile_px, 128, 8192)
    options.one_of("backend", r.backend, ("auto", "cv2", "numpy"))
    if r.fill is not None and str(r.fill) != FILL_INTERPOLATE and not Path(r.fill).is_file():
        raise InputError(f"fill must be '{FILL_INTERPOLATE}' or a DEM file, got {str(r.fill)!r} (no such file)")


def _terrain(project, run: RunFolder, photos: list[str]) -> tuple[float, float, str]:
    if run.ground_enh is not None and len(run.ground_enh) >= 3:
        h = run.ground_enh[:, 2]
        return float(h.min()), float(h.max()), f"the {len(h)} solved points"
    hs = [s.ground_height_m for s in project.strips if any(p in s.photos for p in photos)]
    h = float(np.mean(hs))
    return h, h, "the strips' ground_height_m"


def _range_for(model: StereoModel, run: RunFolder, lo_all: float, hi_all: float, above_m: float,
               from_points: bool) -> tuple[float, float]:
    """The terrain heights to search in a model: from the solved points inside its overlap (or all)."""
    lo, hi = lo_all, hi_all
    if from_points and run.ground_enh is not None:
        inside = inside_polygon(model.overlap_en, run.ground_enh[:, 0], run.ground_enh[:, 1])
        if inside.sum() >= 3:
            lo, hi = float(run.ground_enh[inside, 2].min()), float(run.ground_enh[inside, 2].max())
        margin = max(RANGE_MARGIN * (hi - lo), RANGE_MARGIN_OF_HEIGHT * above_m)
    else:
        margin = NO_POINTS_MARGIN_OF_HEIGHT * above_m
    return lo - margin, hi + margin


def make_dem(request: DemRequest, progress: Callable[[float, str], None] | None = None,
             cancel: Callable[[], bool] | None = None) -> DemResult:
    """The DEM of a solved project's stereo models; see the module docstring.

    :raises InputError: the project, solution, scans or options do not fit (the message names the
        file, photo, model or parameter).
    :raises Cancelled: ``cancel()`` returned True (nothing is written).
    """
    r = request
    _check(r)
    t0 = time.perf_counter()
    run = _Run(progress or r.progress, cancel or r.cancel)
    project = read_project(r.project)
    solution = read_run_folder(Path(r.solution), project)
    if not project.images:
        raise InputError(f"{Path(r.project).name}: [photos] images is not set; the DEM needs the scans "
                         '(e.g. images = "scans/{photo}.tif")')
    photos = [p for p in project.photos if p in solution.photos]
    if not photos:
        raise InputError(f"solution {r.solution} does not match the project {Path(r.project).name}: none of the "
                         "project's photos is solved")
    for p in photos:
        if project.camera_of(p).kind == CameraKind.PHOTO_MM:
            raise InputError(f"photo {p!r}: camera {project.camera_of(p).name!r} gives photo mm without an image "
                             "geometry; the DEM needs scans with fiducials (film) or pixel_size_mm and image_size_px")
    warnings: list[str] = []
    missing = [p for p in project.photos if p not in solution.photos]
    if missing:
        warnings.append(f"photo(s) without a solved orientation are left out: {', '.join(missing)}")
    geometries = solution.geometries(project, photos)
    backend = get_backend(r.backend)
    method = r.method
    if method == "sgm" and backend.name != "cv2":
        warnings.append("semi-global matching needs OpenCV (cv2), which is not available here; the photos are "
                        "matched by coarse-to-fine correlation in numpy (method ncc) instead")
        method = "ncc"
    scans: dict = {}
    try:
        for p in photos:
            path = project.image_path(p)
            if path is None or not path.is_file():
                raise InputError(f"photo {p!r}: its scan {path} does not exist ([photos] images)")
            scans[p] = open_scan(path, f"scan of photo {p}")
        return _make(run, r, project, solution, photos, geometries, scans, backend, method, warnings, t0)
    finally:
        for s in scans.values():
            s.close()


def _check_scans(project, photos, scans, masks) -> None:
    """The scans must fit the cameras: a digital image of the camera's size, film scans that hold
    the fiducial marks of their interior orientation."""
    for p in photos:
        cam = project.camera_of(p)
        s = scans[p]
        if cam.kind == CameraKind.DIGITAL and (s.width, s.height) != tuple(cam.image_size_px):
            raise InputError(f"scan of photo {p} is {s.width} × {s.height} px but camera {cam.name!r} has "
                             f"image_size_px {list(cam.image_size_px)}: the image does not match the solution's camera")
        if cam.kind == CameraKind.FILM:
            marks = masks[p].model.measured_from_fiducial_mm(masks[p].marks_mm)
            off = (marks[:, 0] < 0) | (marks[:, 1] < 0) | (marks[:, 0] > s.width) | (marks[:, 1] > s.height)
            if off.any():
                raise InputError(f"scan of photo {p} ({s.width} × {s.height} px) does not hold the fiducial marks "
                                 "where its interior orientation puts them: the scan does not match the project's "
                                 "fiducial table")


def _make(run: _Run, r: DemRequest, project, solution: RunFolder, photos, geometries, scans, backend, method,
          warnings, t0) -> DemResult:
    frame = solution.frame
    masks = {p: FormatMask(geometries[p], (scans[p].width, scans[p].height), r.fiducial_mask_mm, r.edge_mask_mm)
             for p in photos}
    _check_scans(project, photos, scans, masks)
    h_lo, h_hi, terrain_source = _terrain(project, solution, photos)
    h_mid = 0.5 * (h_lo + h_hi)
    native = {}
    for p in photos:
        above = geometries[p].oriented.centre_enh[2] - h_mid
        if above <= 0:
            raise InputError(f"photo {p!r}: the camera ({geometries[p].oriented.centre_enh[2]:.1f} m) is not above "
                             f"the terrain ({h_mid:.1f} m, from {terrain_source}); check the solution's heights")
        native[p] = masks[p].pixel_mm() * above / geometries[p].focal_mm
    gsd = float(r.gsd_m) if r.gsd_m is not None else _nice(2.0 * float(np.median(list(native.values()))))
    footprints = {p: footprint_en(geometries[p], masks[p], frame, h_mid) for p in photos}
    strips = [[p for p in s.photos if p in set(photos)] for s in project.strips]
    models, more = choose_models([s for s in strips if s], r.models, geometries, footprints, h_mid)
    warnings += more
    from_points = terrain_source.startswith("the ") and solution.ground_enh is not None and \
        len(solution.ground_enh) >= 3
    # the output grid: the footprints of the models' photos (where a fill may go), snapped to the cell size
    used = sorted({p for m in models for p in (m.left, m.right)}, key=photos.index)
    allp = np.vstack([footprints[p] for p in used])
    pad = 2 * gsd + 0.02 * float(np.ptp(allp, axis=0).max())
    lo, hi = allp.min(axis=0) - pad, allp.max(axis=0) + pad
    x0, y0 = math.floor(lo[0] / gsd) * gsd, math.ceil(hi[1] / gsd) * gsd
    grid = GridSpec(x0, y0, gsd, max(1, int(math.ceil((hi[0] - x0) / gsd))), max(1, int(math.ceil((y0 - lo[1]) / gsd))))
    sigma_orient = orientation_sigma_m(project, solution, geometries)
    if sigma_orient is None:
        warnings.append("the solution gives no σ_H of its points: the DEM's σ holds the matching and the "
                        "intersection only, not the orientation's uncertainty")
    plans = []
    for m in models:
        k = max(0, int(math.floor(math.log2(gsd / (2.0 * 0.5 * (native[m.left] + native[m.right])) + 1e-9))))
        plans.append((m, k))
    out = Path(r.out_dir)
    n_blocks = math.ceil(grid.width / 256) * math.ceil(grid.height / 256)
    reports: list[ModelReport] = []
    with staged(out, ".aerotri-dem-") as (stage, _moved):
        scratch = stage / ".scratch"
        spill = Spill(scratch, grid)
        prepared = []
        for m, k in plans:
            lo_h, hi_h = _range_for(m, solution, h_lo, h_hi, m.height_m, from_points)
            pixel0 = 0.5 * (masks[m.left].pixel_mm() + masks[m.right].pixel_mm())
            rect = rectify(geometries[m.left], geometries[m.right], masks[m.left], masks[m.right], frame, lo_h, hi_h,
                           pixel0).scaled(2.0 ** k)
            tiles = math.ceil(rect.width / r.tile_px) * math.ceil(rect.height / r.tile_px)
            prepared.append((m, k, rect, tiles))
        run.total = sum(t + 1 for *_x, t in prepared) + n_blocks * (2 if r.fill else 1) + 2
        for i, (m, k, rect, _tiles) in enumerate(prepared):
            reports.append(_match_model(run, r, i, m, k, rect, scans, masks, frame, spill, method, backend))
        summary = write_rasters(stage, scratch, grid, frame.wkt, spill, [m.overlap_en for m in models],
                                [footprints[p] for p in used], LSM_WINDOW_PX, sigma_orient or 0.0, r.fill, project.crs,
                                run.tick)
        if summary.measured_total == 0:
            raise InputError("no height could be matched in any model (" + ", ".join(m.name for m in models) +
                             "): check that the scans show the ground and that the solution belongs to them")
        sig = summary.sigma_values()
        report = _report(r, project, solution, grid, frame, models, reports, summary, sig, sigma_orient, method,
                         warnings, gsd, terrain_source, time.perf_counter() - t0)
        z, cell = preview(stage / "dem.tif")
        png = None
        if np.isfinite(z).any():
            zf = exaggeration(z, cell)
            lo_z, hi_z = np.nanpercentile(z, [2, 98])
            report["relief"] = {"exaggeration": zf, "low_m": float(lo_z), "high_m": float(hi_z)}
            png = png_bytes(relief_rgb(z, hillshade(z, cell, z_factor=zf)))
        (stage / "dem.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
        write_dem_html(report, png, sig, stage / "dem.html")
        run.tick("report")
        shutil.rmtree(scratch, ignore_errors=True)
    if run.progress_cb is not None:
        run.progress_cb(1.0, "done")
    fill_path = out / "dem_fill.tif" if r.fill else None
    return DemResult(out / "dem.tif", out / "dem_sigma.tif", out / "dem_count.tif", fill_path, out / "dem.json",
                     out / "dem.html", gsd, grid, reports, summary.coverage, summary.filled, summary.filled_outside,
                     (summary.h_lo, summary.h_hi), float(np.median(sig)) if sig.size else math.nan, method, warnings)


def _vertical_reference(crs: str) -> str:
    if is_local(crs):
        return "the LOCAL project's heights"
    import pyproj

    c = pyproj.CRS.from_user_input(crs)
    if c.is_compound:
        vert = [s for s in c.sub_crs_list if s.is_vertical]
        if vert:
            return f"{vert[0].name} (the vertical CRS of the compound project CRS)"
    datum = c.geodetic_crs.datum.name if c.geodetic_crs else "the datum"
    return f"ellipsoidal heights on {datum} (a 2-D project CRS; or whatever heights the control gave the solution)"



def _report(r, project, solution, grid, frame, models, reports, summary, sig, sigma_orient, method, warnings, gsd,
            terrain_source, seconds) -> dict:
    med = float(np.median(sig)) if sig.size else None
    p90 = float(np.percentile(sig, 90)) if sig.size else None
    p98 = float(np.percentile(sig, 98)) if sig.size else None
    matcher = "OpenCV StereoSGBM (semi-global matching)" if method == "sgm" else "coarse-to-fine correlation (numpy)"
    return {
        "aerotri_version": __version__,
        "project": project.name,
        "solution": str(r.solution),
        "crs": project.crs,
        "vertical_reference": _vertical_reference(project.crs),
        "gsd_m": gsd,
        "grid": {"x0_m": grid.x0_m, "y0_m": grid.y0_m, "width": grid.width, "height": grid.height},
        "method": method,
        "matcher": matcher + ", left–right check, least-squares sub-pixel refinement",
        "terrain_range_from": terrain_source,
        "models": [{**asdict(m), "disparity_px": list(m.disparity_px)} for m in reports],
        "stereo_area_cells": summary.stereo_cells,
        "measured_cells": summary.measured_cells,
        "coverage": summary.coverage,
        "fill": None if r.fill is None else (FILL_INTERPOLATE if str(r.fill) == FILL_INTERPOLATE else
                                             Path(r.fill).name),
        "filled": summary.filled,
        "filled_outside_cells": summary.filled_outside,
        "height_range_m": [summary.h_lo, summary.h_hi],
        "accuracy": {
            "sigma_median_m": med, "sigma_p90_m": p90, "sigma_p98_m": p98, "orientation_sigma_m": sigma_orient,
            "statement": (f"Each cell's σ (dem_sigma.tif) is its height's standard deviation: about 68 % of the "
                          f"heights are expected within ±1σ of the terrain's. Median σ {med:.3g} m"
                          if med is not None else "No σ") +
                         ("; it holds the matching, the intersection geometry and the orientation "
                          f"(σ_H {sigma_orient:.3g} m of the solution's points)." if sigma_orient is not None else
                          "; it holds the matching and the intersection geometry, not the orientation."),
        },
        "files": {"dem": "dem.tif", "sigma": "dem_sigma.tif", "count": "dem_count.tif",
                  "fill": "dem_fill.tif" if r.fill else None, "html": "dem.html"},
        "warnings": warnings,
        "seconds": seconds,
    }


def _seed(r: DemRequest, rect: Rectification, m: StereoModel, scans, masks, method, backend, level_k: int):
    """A coarse disparity map of the whole overlap (None when the model is small enough to match
    in tiles with its full range) and its factor relative to the matching resolution."""
    span = rect.d_hi - rect.d_lo
    if rect.width * rect.height <= r.tile_px ** 2 and span <= 160:
        return None, 1
    j = max(1, int(math.ceil(math.log2(max(rect.width, rect.height) / SEED_MAX_PX))))
    f = 2 ** j
    rs = rect.scaled(f)
    d, _s, _v = _match_block(rs, scans, masks, m, level_k + j, 0, 0, rs.width, rs.height, rs.d_lo, rs.d_hi, method,
                             backend)
    return d, f


def _tile_range(seed, f: int, rect: Rectification, u0: int, v0: int, w: int, h: int) -> tuple[float, float]:
    if seed is None:
        return rect.d_lo, rect.d_hi
    su0, sv0 = max(0, u0 // f - 2), max(0, v0 // f - 2)
    su1, sv1 = min(seed.shape[1], -(-(u0 + w) // f) + 2), min(seed.shape[0], -(-(v0 + h) // f) + 2)
    vals = seed[sv0:sv1, su0:su1]
    vals = vals[np.isfinite(vals)]
    if vals.size < 16:
        return rect.d_lo, rect.d_hi
    margin = 2 * f + SEED_MARGIN_PX
    lo = max(rect.d_lo, float(np.percentile(vals, 0.5)) * f - margin)
    hi = min(rect.d_hi, float(np.percentile(vals, 99.5)) * f + margin)
    return (lo, hi) if hi > lo else (rect.d_lo, rect.d_hi)


def _match_block(rect: Rectification, scans, masks, m: StereoModel, level_k: int, u0: int, v0: int, w: int, h: int,
                 d_lo: float, d_hi: float, method: str, backend):
    """Disparities (h × w, px at ``rect``'s resolution, NaN where none), their σ, and the block's
    pixels valid in both photos at the middle disparity."""
    lo = int(math.floor(d_lo))
    span = int(math.ceil(d_hi)) - lo
    n16 = int(math.ceil((span + 1) / 16.0)) * 16
    pad = BLOCK_PAD_PX
    a, top = u0 - n16 - pad, v0 - pad
    wc, hc = w + 2 * n16 + 2 * pad, h + 2 * pad
    level_l = scans[m.left].level_for(2 ** level_k)
    level_r = scans[m.right].level_for(2 ** level_k)
    left, vl = rect.tile(scans[m.left], masks[m.left], level_l, a, top, wc, hc)
    right, vr = rect.tile(scans[m.right], masks[m.right], level_r, a - lo, top, wc, hc, right=True)
    core = (slice(pad, pad + h), slice(n16 + pad, n16 + pad + w))
    mid = span // 2
    both = vl[core] & np.roll(vr, mid, axis=1)[core]
    if not vl.any() or not vr.any():
        nan = np.full((h, w), np.nan, np.float32)
        return nan, nan, 0
    res = match_pair(left, right, vl, vr, span, method, backend)
    return res.delta[core] + lo, res.sigma[core], int(both.sum())


def _match_model(run: _Run, r: DemRequest, index: int, m: StereoModel, k: int, rect: Rectification, scans, masks,
                 frame, spill: Spill, method: str, backend) -> ModelReport:
    seed, f = _seed(r, rect, m, scans, masks, method, backend, k)
    run.tick(f"model {m.name}: seed disparities")
    pixels = matched = 0
    sig_d: list[np.ndarray] = []
    sig_h: list[np.ndarray] = []
    t = r.tile_px
    for v0 in range(0, rect.height, t):
        for u0 in range(0, rect.width, t):
            w, h = min(t, rect.width - u0), min(t, rect.height - v0)
            lo, hi = _tile_range(seed, f, rect, u0, v0, w, h)
            d, s, n_both = _match_block(rect, scans, masks, m, k, u0, v0, w, h, lo, hi, method, backend)
            pixels += n_both
            ok = np.isfinite(d) & np.isfinite(s)
            rows, cols = np.nonzero(ok)
            dd, ss = d[ok], s[ok]
            del d, s, ok
            for a in range(0, rows.size, INTERSECT_CHUNK):  # the points of a tile in chunks (memory)
                b = a + INTERSECT_CHUNK
                enh, sh = intersect(rect, frame, u0 + cols[a:b] + 0.5, v0 + rows[a:b] + 0.5, dd[a:b], ss[a:b])
                matched += spill.add(enh[:, 0], enh[:, 1], enh[:, 2], sh, index)
                step = max(1, sh.size // 2000)
                sig_d.append(ss[a:b][::step].copy())  # copies: a view would keep the whole tile's array
                sig_h.append(sh[::step].copy())
            release_memory()
            run.tick(f"model {m.name}: matching")
    sd = np.concatenate(sig_d) if sig_d else np.zeros(0)
    shh = np.concatenate(sig_h) if sig_h else np.zeros(0)
    px_m = rect.pixel_mm * m.height_m / rect.focal_mm
    return ModelReport(m.left, m.right, m.kind, m.base_m, m.height_m, m.base_height, m.overlap, k, px_m,
                       (rect.d_lo, rect.d_hi), pixels, matched, float(np.median(sd)) if sd.size else math.nan,
                       float(np.nanmedian(shh)) if shh.size else math.nan,
                       "cv2 StereoSGBM" if method == "sgm" else "numpy correlation")
