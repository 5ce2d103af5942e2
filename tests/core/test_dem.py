"""The DEM from the solved stereo models (issue 25 "Must show"), against the truth it was rendered from.

A 3-photo film strip scanned at 40 µm (1:10 000: a scan pixel is 0.4 m on the ground) over a
terrain of 80 m relief, its scans turned and mirrored on the scanner, solved by the bundle from
its scan-pixel measurements; the DEM at a coarse GSD (2 m) compared with the render's dem.tif:
NMAD of the height error ≤ 1.5 scan ground pixels, median within 0.3 of one, coverage ≥ 90 % of the
stereo area, 68 ± 7 % of the errors within the stated σ; the orthophoto on this DEM within the
orthophoto's tile-shift bound. The pieces on their own: the rectification (rows equal, the
intersection its exact inverse), the lattice's error, least-squares matching and its σ (Monte
Carlo), the fusion's robust median, both matchers giving one record, the errors a user can cause.
The real DMC block of NGI against the agency's DEM, where ../shared holds it.
"""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core import run, write_outputs  # noqa: E402
from aerotri_core.cli import main as cli_main  # noqa: E402
from aerotri_core.dem import FILL_CODES, DemRequest, make_dem  # noqa: E402
from aerotri_core.dem.epipolar import rectify  # noqa: E402
from aerotri_core.dem.fusion import BLOCK, RECORD, fuse_block, window_factor  # noqa: E402
from aerotri_core.dem.masks import FormatMask  # noqa: E402
from aerotri_core.dem.matching import (  # noqa: E402
    Disparities,
    left_right_check,
    match_pair,
    ncc_disparity,
    refine_by_slabs,
    refine_lsm,
)
from aerotri_core.dem.pairs import clip_convex, parse_models, polygon_area  # noqa: E402
from aerotri_core.dem.triangulation import intersect  # noqa: E402
from aerotri_core.errors import Cancelled, InputError  # noqa: E402
from aerotri_core.measure.matching_backend import get_backend  # noqa: E402
from aerotri_core.ortho import OrthoRequest, orthorectify  # noqa: E402
from aerotri_core.project import read_project  # noqa: E402
from aerotri_core.raster import open_raster, open_scan, sample  # noqa: E402
from aerotri_core.results.run_folder import read_run_folder  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

# ../shared beside the repository (or beside the worktrees' folder): orthority's NGI data, read in place
NGI = next((p / "shared" / "data" / "external" / "orthority" / "ngi" for p in Path(__file__).resolve().parents[2:]
            if (p / "shared" / "data" / "external" / "orthority" / "ngi").is_dir()),
           Path(__file__).resolve().parents[3] / "shared" / "data" / "external" / "orthority" / "ngi")
NGI_DIFF_PNG = Path("/tmp/aerotri_dem_ngi_difference.png")
SCAN_GSD_M = 0.4  # 40 µm at 1:10 000
DEM_GSD_M = 2.0


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def nmad(x: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    """The rendered strip, solved. The render's control is exact (the true terrain's heights), so
    the project says so ([weights] 1 mm): the bundle's a-posteriori σ then describe the
    orientation as it is, and the DEM's σ inherits them honestly."""
    out = tmp_path_factory.mktemp("dem") / "strip"
    _, res = simulate_rendered(SimOptions(n_photos=3, noise_um=1.0, seed=25, relief_m=80.0),
                               RenderOptions(scan_resolution_um=40.0, ortho_gsd_m=SCAN_GSD_M,
                                             scan_orientations=("0", "90m", "180")), out)
    toml = res.project_path.read_text(encoding="utf-8")
    toml = toml.replace("control_xy_m = 0.02", "control_xy_m = 0.001").replace("control_h_m = 0.04",
                                                                               "control_h_m = 0.001")
    res.project_path.write_text(toml, encoding="utf-8")
    write_outputs(run(res.project_path, method="bundle"), out / "run")
    return res


@pytest.fixture(scope="module")
def dem(strip):
    calls: list[float] = []
    result = make_dem(DemRequest(strip.project_path, strip.out_dir / "run", strip.out_dir / "dem", gsd_m=DEM_GSD_M,
                                 fill="interpolate"), progress=lambda f, m: calls.append(f))
    assert calls == sorted(calls) and calls[-1] == 1.0
    return result


def stereo_area(strip, e: np.ndarray, n: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Ground points (project CRS) that both photos of a successive pair see inside their format
    (the fiducials' box less 1 mm, more than 4 mm from every mark) — defined here from the solved
    image chains, independently of the DEM's own masks."""
    project = read_project(strip.project_path)
    solved = read_run_folder(strip.out_dir / "run", project)
    geo = solved.geometries(project)
    local = solved.frame.local_from_crs(np.column_stack([e, n, h]))
    fid = np.array(list(project.camera_of("1001").fiducials_mm.values()))
    lo, hi = fid.min(axis=0) + 1.0, fid.max(axis=0) - 1.0
    seen = {}
    for p in project.photos:
        px, ok = geo[p].measured_from_local(local)
        mm = geo[p].model.fiducial_mm_from_measured(np.where(ok[:, None], px, 0.0))
        ok &= (mm >= lo).all(axis=1) & (mm <= hi).all(axis=1)
        for m in fid:
            ok &= np.hypot(*(mm - m).T) > 4.0
        seen[p] = ok
    ph = project.photos
    return np.any([seen[a] & seen[b] for a, b in zip(ph[:-1], ph[1:])], axis=0)


def against_truth(strip, dem, step: int = 3):
    """Every ``step``-th measured cell of the DEM: (error, σ, in the stereo area) and the share of
    the stereo area's cells measured."""
    with open_raster(dem.dem) as d, open_raster(dem.sigma) as s, open_raster(dem.fill) as f, \
            open_raster(strip.dem_path) as truth:
        g, tg = d.grid(), truth.grid()
        z, _ = d.read(0, 0, g.width, g.height)
        sg, _ = s.read(0, 0, g.width, g.height)
        code, _ = f.read(0, 0, g.width, g.height)
        e, n = g.centres(0, 0, g.width, g.height)
        sl = (slice(None, None, step), slice(None, None, step))
        e, n, z, sg, code = e[sl], n[sl], z[0][sl], sg[0][sl], code[0][sl]
        t, tok = sample(truth, *tg.pixel_of(e, n))
    t, tok = t[0], tok
    inside = np.zeros(e.shape, bool)
    inside[tok] = stereo_area(strip, e[tok], n[tok], t[tok])
    measured = code == FILL_CODES["measured"]
    use = measured & tok
    return (z - t)[use], sg[use], inside[use], float((measured & inside).sum() / inside.sum())


def test_the_dem_meets_the_truth(strip, dem):
    """Must show: NMAD ≤ 1.5 scan ground pixels, |median| ≤ 0.3 of one, coverage ≥ 90 % of the
    stereo area, 68 ± 7 % of the errors within the stated σ."""
    err, sigma, inside, coverage = against_truth(strip, dem)
    e = err[inside]
    assert len(e) > 50_000
    assert nmad(e) <= 1.5 * SCAN_GSD_M, nmad(e)
    assert abs(float(np.median(e))) <= 0.3 * SCAN_GSD_M, np.median(e)
    assert coverage >= 0.9, coverage
    within = float(np.mean(np.abs(e) <= sigma[inside]))
    assert 0.61 <= within <= 0.75, within
    # and the σ is not a constant: larger σ, larger errors (the upper third against the lower)
    lo, hi = np.percentile(sigma[inside], [33, 67])
    assert nmad(e[sigma[inside] >= hi]) > 1.2 * nmad(e[sigma[inside] <= lo])
    # what dem.json states
    rep = json.loads(dem.report.read_text())
    assert rep["gsd_m"] == DEM_GSD_M and len(rep["models"]) == 2
    assert [(m["left"], m["right"], m["kind"]) for m in rep["models"]] == [("1001", "1002", "strip"),
                                                                           ("1002", "1003", "strip")]
    assert all(m["match_level"] == 1 and m["base_height"] > 0.5 for m in rep["models"])
    assert rep["coverage"] >= 0.9 and rep["height_range_m"][0] < rep["height_range_m"][1]
    assert rep["accuracy"]["sigma_median_m"] == pytest.approx(float(np.median(sigma)), rel=0.1)
    assert 0 < rep["accuracy"]["orientation_sigma_m"] < rep["accuracy"]["sigma_median_m"]
    assert "EGM" not in rep["vertical_reference"] and "ellipsoidal" in rep["vertical_reference"]


def test_the_orthophoto_on_this_dem_meets_the_orthophotos_bound(strip, dem, tmp_path):
    """Must show: the orthophoto of the middle photo on this DEM meets p90 ≤ 0.5 GSD of the
    tile shifts against the true orthophoto, as it does on the true DEM (tests/core/test_ortho.py's
    statistics); ``ortho --dem dem.tif`` takes the DEM as it is."""
    from test_ortho import strip_interior, tile_statistics

    interior = strip_interior(strip.out_dir, 2300.0)
    p90 = {}
    for name, surface in (("true", strip.dem_path), ("ours", dem.dem)):
        res = orthorectify(OrthoRequest(strip.project_path, strip.out_dir / "run", tmp_path / name, dem=surface,
                                        gsd_m=2 * SCAN_GSD_M, photos=["1002"]))
        shifts, corrs, coverage = tile_statistics(res.photo_rasters["1002"], strip.truth_ortho_path, interior)
        assert len(shifts) > 300 and coverage >= 0.9 and corrs.min() >= 0.8
        p90[name] = float(np.percentile(shifts, 90))
    assert p90["ours"] <= 0.5 and p90["true"] <= 0.5, p90


def test_ortho_takes_the_dem_as_it_is_with_its_nodata(strip, dem, tmp_path):
    """Issue 25 item 4: ``aerotri ortho --dem DIR/dem.tif`` takes the DEM as ``aerotri dem`` writes it:
    filled (``--fill interpolate``), and unfilled — float32, nodata −9999 in every cell without a
    match, written as ``dem.writing`` writes it (here: the filled DEM less its filled cells, by
    ``dem_fill.tif``). Through the command line, every photo and the mosaic: where an orthophoto has
    data the DEM has a height; the unfilled DEM's orthophotos are the filled one's less the pixels
    without height, which ``ortho.json`` counts; both mosaics meet the tile-shift bound on the truth."""
    from test_ortho import strip_interior, tile_statistics

    from aerotri_core.dem.writing import NODATA
    from aerotri_core.raster import GeoTiffWriter

    with open_raster(dem.dem) as d, open_raster(dem.fill) as f:
        dg, wkt = d.grid(), d.wkt
        heights, _ok = d.read(0, 0, dg.width, dg.height)
        code, _ = f.read(0, 0, dg.width, dg.height)
    measured = code[0] == FILL_CODES["measured"]
    assert 0.01 < 1 - measured.mean() < 0.9  # holes (and the area beyond the stereo area)
    unfilled = tmp_path / "dem_unfilled.tif"
    with GeoTiffWriter(unfilled, dg.width, dg.height, 1, np.float32, grid=dg, wkt=wkt, nodata=NODATA) as w:
        w.write(0, 0, np.where(measured, heights[0], NODATA).astype(np.float32))
    reports, rasters = {}, {}
    for name, surface in (("filled", dem.dem), ("unfilled", unfilled)):
        out = tmp_path / name
        assert cli_main(["ortho", str(strip.project_path), "--solution", str(strip.out_dir / "run"), "--out",
                         str(out), "--dem", str(surface), "--gsd", str(4 * SCAN_GSD_M), "--mosaic"]) == 0
        reports[name] = json.loads((out / "ortho.json").read_text())
        with open_raster(surface) as d:
            _h, have = d.read(0, 0, dg.width, dg.height)
        for p in ("1001", "1002", "1003", "mosaic"):
            with open_raster(out / ("mosaic.tif" if p == "mosaic" else f"ortho_{p}.tif")) as o:
                g = o.grid()
                data, alpha = o.read(0, 0, g.width, g.height)
            rasters[name, p] = (g, data[0].astype(float), alpha)
            rows_, cols_ = np.nonzero(alpha)
            e, n = g.x0_m + (cols_[::31] + 0.5) * g.gsd_m, g.y0_m - (rows_[::31] + 0.5) * g.gsd_m
            dc, dr = dg.pixel_of(e, n)
            assert have[dr.astype(int), dc.astype(int)].all(), (name, p)  # data only where the DEM has a height
        shifts, corrs, _cov = tile_statistics(out / "mosaic.tif", strip.truth_ortho_path,
                                              strip_interior(strip.out_dir, 2300.0))
        assert len(shifts) > 100 and corrs.min() >= 0.8 and float(np.percentile(shifts, 90)) <= 0.5, name
    rep, filled = reports["unfilled"], reports["filled"]
    for p in ("1001", "1002", "1003", "mosaic"):
        (ga, va, a), (gb, vb, b) = rasters["unfilled", p], rasters["filled", p]
        dx, dy = int(round((gb.x0_m - ga.x0_m) / ga.gsd_m)), int(round((ga.y0_m - gb.y0_m) / ga.gsd_m))
        c0, r0 = max(0, dx), max(0, dy)  # the grids differ (the footprints on each DEM's height range), one lattice
        c1, r1 = min(a.shape[1], dx + b.shape[1]), min(a.shape[0], dy + b.shape[0])
        inner = (slice(r0, r1), slice(c0, c1))
        other = (slice(r0 - dy, r1 - dy), slice(c0 - dx, c1 - dx))
        assert a.sum() == a[inner].sum(), p  # no data beyond the filled DEM's grid
        aa, bb = a[inner], b[other]
        assert not (aa & ~bb).any(), p  # nothing where the filled DEM gives nothing
        d = np.abs(va[inner] - vb[other])[aa & bb]
        assert d.max() <= 1.0 and (d == 0).mean() >= 0.999, (p, d.max(), (d == 0).mean())  # the same elsewhere
        lost = int((bb & ~aa).sum())
        counted = rep["no_height"]["mosaic_px"] if p == "mosaic" else rep["photos"][p]["no_height_px"]
        counted_filled = filled["no_height"]["mosaic_px"] if p == "mosaic" else filled["photos"][p]["no_height_px"]
        # counted: the pixels lost, and those without height in both (at the format's edge: within a few %)
        assert lost > 1000 and 0.98 * lost <= counted <= 1.02 * (lost + counted_filled), (p, counted, lost)
    assert any("no height" in w for w in rep["warnings"])


def test_the_rasters(strip, dem):
    from osgeo import gdal

    for path, dtype, nodata in ((dem.dem, gdal.GDT_Float32, -9999.0), (dem.sigma, gdal.GDT_Float32, -9999.0),
                                (dem.count, gdal.GDT_Int32, 0.0), (dem.fill, gdal.GDT_Byte, 255.0)):
        ds = gdal.Open(str(path))
        band = ds.GetRasterBand(1)
        assert band.DataType == dtype and band.GetNoDataValue() == nodata
        assert band.GetBlockSize() == [256, 256] and band.GetOverviewCount() >= 2
        assert ds.GetMetadata("IMAGE_STRUCTURE")["COMPRESSION"] == "DEFLATE"
        assert "UTM zone 16N" in ds.GetProjection()
        assert ds.GetGeoTransform()[1] == DEM_GSD_M
    with open_raster(dem.count) as c, open_raster(dem.fill) as f, open_raster(dem.sigma) as s:
        g = c.grid()
        count, _ = c.read(0, 0, g.width, g.height)
        code, _ = f.read(0, 0, g.width, g.height)
        sg, sok = s.read(0, 0, g.width, g.height)
    measured = code[0] == FILL_CODES["measured"]
    assert (count[0][measured] >= 1).all() and (count[0][~measured] == 0).all()
    assert (sok == measured).all()  # filled cells have no σ
    assert {int(v) for v in np.unique(code)} <= set(FILL_CODES.values())
    assert (code[0] == FILL_CODES["extrapolated"]).sum() > 0  # the non-stereo parts of 1001 and 1003
    # matches per cell: about (2 m / 0.8 m)² per model, two models in the middle
    assert 4 <= np.median(count[0][measured]) <= 14


def test_ncc_and_sgm_give_one_record_and_both_meet_the_truth(strip):
    """One tile of the model 1001-1002 matched both ways: the same record, both within the bound,
    and their disparities equal within their σ (they are refined by the same least squares)."""
    project = read_project(strip.project_path)
    solved = read_run_folder(strip.out_dir / "run", project)
    geo = solved.geometries(project)
    scans = {p: open_scan(project.image_path(p)) for p in ("1001", "1002")}
    masks = {p: FormatMask(geo[p], (scans[p].width, scans[p].height), 4.0, 1.0) for p in scans}
    try:
        rect = rectify(geo["1001"], geo["1002"], masks["1001"], masks["1002"], solved.frame, 150.0, 330.0,
                       masks["1001"].pixel_mm()).scaled(4.0)
        lo = int(math.floor(rect.d_lo))
        span = int(math.ceil(rect.d_hi)) - lo
        u0, v0, w, h = 100, 300, 256, 256
        a = u0 - span - 16
        left, vl = rect.tile(scans["1001"], masks["1001"], scans["1001"].level_for(4), a, v0, w + 2 * span + 32, h)
        right, vr = rect.tile(scans["1002"], masks["1002"], scans["1002"].level_for(4), a - lo, v0,
                              w + 2 * span + 32, h, right=True)
    finally:
        for s in scans.values():
            s.close()
    out = {}
    with open_raster(strip.dem_path) as truth:
        tg = truth.grid()
        for method, backend in (("sgm", get_backend("cv2")), ("ncc", get_backend("numpy"))):
            res = match_pair(left, right, vl, vr, span, method, backend)
            assert isinstance(res, Disparities) and res.delta.dtype == np.float32 and res.delta.shape == left.shape
            core = np.zeros(left.shape, bool)
            core[8:-8, span + 16:span + 16 + w] = True
            ok = np.isfinite(res.delta) & core
            assert ok.sum() > 0.9 * core.sum(), (method, ok.sum() / core.sum())
            rr, cc = np.nonzero(ok)
            enh, sh = intersect(rect, solved.frame, a + cc + 0.5, v0 + rr + 0.5, res.delta[ok] + lo, res.sigma[ok])
            t, _ = sample(truth, *tg.pixel_of(enh[:, 0], enh[:, 1]))
            err = enh[:, 2] - t[0]
            assert nmad(err) <= 1.5 * SCAN_GSD_M and abs(np.median(err)) <= 0.3 * SCAN_GSD_M, (method, nmad(err))
            out[method] = res
    both = np.isfinite(out["sgm"].delta) & np.isfinite(out["ncc"].delta)
    diff = (out["sgm"].delta - out["ncc"].delta)[both]
    assert np.median(np.abs(diff)) < 2 * np.median(out["sgm"].sigma[both])


def test_a_sgm_request_without_opencv_says_so_and_correlates(strip, tmp_path):
    res = make_dem(DemRequest(strip.project_path, strip.out_dir / "run", tmp_path / "d", gsd_m=8 * SCAN_GSD_M * 2,
                              models="1001-1002", backend="numpy"))
    assert res.method == "ncc" and any("OpenCV" in w for w in res.warnings)
    assert res.models[0].backend == "numpy correlation" and res.coverage > 0.9


# ---------------------------------------------------------------- the geometry on its own


def test_rectified_rows_agree_and_the_intersection_inverts_them(strip):
    """A ground point seen in both photos has one row in both rectified images; its disparity
    intersects back to it (the normal case is exact); the lattice is within 0.01 px of the exact map."""
    project = read_project(strip.project_path)
    solved = read_run_folder(strip.out_dir / "run", project)
    geo = solved.geometries(project)
    masks = {p: FormatMask(geo[p], (6000, 6000), 4.0, 1.0) for p in ("1001", "1002")}
    rect = rectify(geo["1001"], geo["1002"], masks["1001"], masks["1002"], solved.frame, 150.0, 330.0,
                   masks["1001"].pixel_mm())
    rng = np.random.default_rng(3)
    c = 0.5 * (geo["1001"].oriented.centre_local + geo["1002"].oriented.centre_local)
    local = np.column_stack([c[0] + rng.uniform(-300, 300, 200), c[1] + rng.uniform(-900, 900, 200),
                             rng.uniform(-60, 40, 200)])
    ul, vl = rect.uv_of(local)
    ur, vr = rect.uv_of(local, right=True)
    assert np.abs(vl - vr).max() < 1e-9
    enh, sigma_h = intersect(rect, solved.frame, ul, vl, ul - ur, np.full(len(ul), 0.1))
    assert np.abs(enh - solved.frame.crs_from_local(local)).max() < 1e-6
    # σ_H: the height change of a 0.1 px disparity change
    enh2, _ = intersect(rect, solved.frame, ul, vl, ul - ur + 0.1, np.full(len(ul), 0.1))
    assert np.allclose(sigma_h, np.abs(enh2[:, 2] - enh[:, 2]), rtol=2e-3)
    # the lattice against the exact image chain, mid-cell
    blk = rect.scan_px_block(1000, 2000, 48, 48)
    uu, vv = np.meshgrid(1000 + np.arange(48) + 0.5, 2000 + np.arange(48) + 0.5)
    exact = rect.scan_px(uu.ravel(), vv.ravel()).reshape(48, 48, 2)
    assert np.abs(blk - exact).max() < 0.01
    # and a rectified pixel's scan position is where the ground point projects
    px, _ = geo["1002"].measured_from_local(local[:5])
    back = rect.scan_px(ur[:5], vr[:5], right=True)
    assert np.abs(back - px).max() < 1e-6


def test_the_lattice_is_smooth_and_exact_to_a_thousandth_of_a_pixel(strip):
    """The map rectified pixel → scan pixel between the lattice's knots: cubic convolution over the
    knots stays within 0.001 px of the exact image chain anywhere in a block (bilinear left up to
    0.01 px, of one sign inside each lattice cell: a height ripple at the lattice's period), and
    two blocks that meet agree where they overlap."""
    project = read_project(strip.project_path)
    solved = read_run_folder(strip.out_dir / "run", project)
    geo = solved.geometries(project)
    masks = {p: FormatMask(geo[p], (6000, 6000), 4.0, 1.0) for p in ("1001", "1002")}
    rect = rectify(geo["1001"], geo["1002"], masks["1001"], masks["1002"], solved.frame, 150.0, 330.0,
                   masks["1001"].pixel_mm()).scaled(2.0)
    for right in (False, True):
        blk = rect.scan_px_block(493, 1207, 61, 45, right)
        uu, vv = np.meshgrid(493 + np.arange(61) + 0.5, 1207 + np.arange(45) + 0.5)
        exact = rect.scan_px(uu.ravel(), vv.ravel(), right).reshape(45, 61, 2)
        assert np.abs(blk - exact).max() < 1e-3
        other = rect.scan_px_block(520, 1230, 40, 30, right)
        assert np.abs(other[:22, :34] - blk[23:, 27:]).max() < 1e-9


def test_the_heights_do_not_ripple_with_the_disparitys_fraction(strip, tmp_path, monkeypatch):
    """Pixel-locking: a sub-pixel matcher whose interpolation errs with the sub-pixel phase biases
    the disparity periodically with its fraction, and the heights ripple along the terrain's
    contours (one period per pixel of disparity). The intersected points of model 1001-1002 at a
    4 m DEM (matched at 1.6 m pixels) against the rendered terrain: the first harmonic of their
    error in the disparity's fraction stays below 0.1 scan ground pixel (0.04 m; with the cubic-
    convolution warp of the least-squares matching it was 0.088 m, with Lanczos-3 0.021 m)."""
    import aerotri_core.dem.run as dem_run

    caught: list[tuple[np.ndarray, np.ndarray]] = []
    real = dem_run.intersect

    def spy(rect, frame, u, v, d, s):
        enh, sh = real(rect, frame, u, v, d, s)
        caught.append((np.asarray(d, float) % 1.0, enh))
        return enh, sh

    monkeypatch.setattr(dem_run, "intersect", spy)
    make_dem(DemRequest(strip.project_path, strip.out_dir / "run", tmp_path / "d", gsd_m=2 * DEM_GSD_M,
                        models="1001-1002"))
    frac = np.concatenate([c[0] for c in caught])
    enh = np.vstack([c[1] for c in caught])
    with open_raster(strip.dem_path) as truth:
        t, ok = sample(truth, *truth.grid().pixel_of(enh[:, 0], enh[:, 1]))
    err = enh[:, 2] - t[0]
    ok &= np.isfinite(err)
    ok &= np.abs(err - np.median(err[ok])) < 5 * nmad(err[ok])
    assert ok.sum() > 200_000
    phase = 2 * np.pi * frac[ok]
    a = np.column_stack([np.ones(ok.sum()), np.cos(phase), np.sin(phase)])
    coef = np.linalg.lstsq(a, err[ok], rcond=None)[0]
    amplitude = float(np.hypot(coef[1], coef[2]))
    assert amplitude < 0.1 * SCAN_GSD_M, amplitude


def _texture(shape, seed):
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    return 128 + 60 * ndimage.gaussian_filter(rng.standard_normal(shape), 1.2) / 0.23


def test_least_squares_matching_finds_a_sub_pixel_shift_with_an_honest_sigma():
    """A textured image and a copy shifted by 3.37 px (exactly, in the Fourier domain): from a start
    0.37 px off the refined disparity is within 0.03 px (cubic convolution's own error at this phase,
    about 0.015 px). With grey-value noise (σ 3) added to both, over 60 draws the errors lie within
    the stated σ at least as often as 68 % — and not much more (≤ 95 %: the stated σ also counts the
    interpolation of the two rectifications, which this pair did not go through)."""
    base = _texture((80, 256), 1)
    shift = 3.37
    freq = np.fft.fftfreq(base.shape[1])
    right0 = np.real(np.fft.ifft(np.fft.fft(base, axis=1) * np.exp(2j * np.pi * freq * shift), axis=1))
    valid = np.ones(base.shape, bool)
    start = np.full(base.shape, 3.0, np.float32)
    clean = refine_lsm(base.astype(np.float32), right0.astype(np.float32), valid, valid, start)
    d0 = clean.delta[40, 60:140]
    assert abs(float(np.median(d0)) - shift) < 0.03 and np.abs(clean.delta[20:60, 60:190] - shift).max() < 0.08
    z = []
    for k in range(60):
        rng = np.random.default_rng(100 + k)
        left, right = base + rng.normal(0, 3, base.shape), right0 + rng.normal(0, 3, base.shape)
        res = refine_lsm(left.astype(np.float32), right.astype(np.float32), valid, valid, start)
        z.append((res.delta[40, 60:140:10] - shift) / res.sigma[40, 60:140:10])  # 8 pixels 10 apart per draw
    within = float(np.mean(np.abs(np.array(z)) <= 1.0))
    assert 0.68 <= within <= 0.95, within


def test_the_refinement_by_slabs_is_the_refinement_of_the_block():
    base = _texture((700, 300), 4).astype(np.float32)
    right = np.roll(base, -7, axis=1) + np.random.default_rng(5).normal(0, 3, base.shape).astype(np.float32)
    valid = np.ones(base.shape, bool)
    start = np.full(base.shape, 7.3, np.float32)
    whole = refine_lsm(base, right, valid, valid, start)
    slabs = refine_by_slabs(base, right, valid, valid, start, rows=100)
    assert np.mean(np.isfinite(whole.delta) == np.isfinite(slabs.delta)) > 0.999  # thresholds met by a hair
    ok = np.isfinite(whole.delta) & np.isfinite(slabs.delta)
    assert np.abs(whole.delta[ok] - slabs.delta[ok]).max() < 5e-3  # float32 rounding, another offset
    # σ: the residuals' correlation is estimated per slab (here of 100 rows: up to 10 % apart)
    ratio = whole.sigma[ok] / slabs.sigma[ok]
    assert abs(float(np.median(ratio)) - 1) < 0.01 and np.abs(ratio - 1).max() < 0.15


def test_stereo_sgbm_in_the_adapter():
    """``matching_backend.stereo_sgbm``: float32 px, NaN where none, 1/16 px steps; None without OpenCV."""
    from aerotri_core.measure.matching_backend import stereo_sgbm

    base = _texture((100, 240), 3)
    right = np.roll(base, -9, axis=1)  # left(c) = right(c − 9)
    assert stereo_sgbm(get_backend("numpy"), base, right, 32) is None
    d = stereo_sgbm(get_backend("cv2"), base, right, 32)
    assert d.dtype == np.float32 and d.shape == base.shape
    assert np.isnan(d[:, :20]).all()  # no right pixel there for the whole range
    core = d[10:-10, 60:-20]
    assert np.nanmedian(core) == 9.0 and np.all(np.isfinite(core) <= (np.abs(core - 9) <= 1))
    assert np.allclose(np.nan_to_num(d) * 16, np.rint(np.nan_to_num(d) * 16))
    with pytest.raises(InputError, match="multiple of 16"):
        stereo_sgbm(get_backend("cv2"), base, right, 30)


def test_the_integer_matchers_and_the_left_right_check():
    base = _texture((120, 300), 2)
    d_true = 11
    right = np.roll(base, -d_true, axis=1)  # left(c) = right(c - 11)
    valid = np.ones(base.shape, bool)
    d = ncc_disparity(base.astype(np.float32), right.astype(np.float32), valid, valid, 40)
    core = d[20:-20, 60:-60]
    assert np.nanmedian(np.abs(core - d_true)) < 0.3 and np.isfinite(core).mean() > 0.95
    d_r = np.full(base.shape, float(d_true), np.float32)
    ok = left_right_check(np.full(base.shape, float(d_true), np.float32), d_r)
    assert ok[:, d_true:].all() and not ok[:, :d_true].any()  # no right pixel for the first columns
    assert not left_right_check(np.full(base.shape, 11.0, np.float32), d_r + 1.5)[:, 20:].any()


def test_fusion_is_a_robust_median_with_the_window_correlation():
    rec = np.zeros(12, RECORD)
    rec["cell"] = 5 * BLOCK + 7
    rec["h"] = [100.0, 100.1, 99.9, 100.05, 99.95, 100.0, 100.02, 99.98, 100.01, 99.99, 100.0, 180.0]  # one outlier
    rec["s"] = 0.05
    rec["model"] = [0] * 6 + [1] * 6
    h, s, c = fuse_block(rec, (16, 16), 9, 0.02)
    assert c[5, 7] == 11 and h[5, 7] == pytest.approx(100.0, abs=0.011)
    # two independent models of 6 (5 and 6 kept) correlated points each, the orientation added
    k5, k6 = window_factor(np.sqrt(5.0), 9), window_factor(np.sqrt(6.0), 9)
    expect = math.sqrt(1 / (1 / (0.05 * k6) ** 2 + 1 / (0.05 * k5) ** 2) + 0.02 ** 2)
    assert s[5, 7] == pytest.approx(expect, rel=1e-5)
    assert np.isnan(h[0, 0]) and c[0, 0] == 0
    assert window_factor(np.array([1.0]), 9)[0] == 1.0 and window_factor(np.array([90.0]), 9)[0] == pytest.approx(
        0.0967, abs=1e-3)


def test_overlaps_and_model_names():
    a = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    b = a + [6.0, 3.0]
    assert polygon_area(clip_convex(a, b)) == pytest.approx(28.0)
    assert polygon_area(clip_convex(a, a + [20.0, 0.0])) == 0.0
    photos = ["A-1", "A-2", "B"]
    assert parse_models("A-1-A-2, A-2-B", photos) == [("A-1", "A-2"), ("A-2", "B")]
    with pytest.raises(InputError, match="'A-1-C' names no two solved photos"):
        parse_models("A-1-C", photos)


# ---------------------------------------------------------------- what a user can get wrong


def test_errors_name_what_is_wrong(strip, tmp_path):
    base = dict(project=strip.project_path, solution=strip.out_dir / "run")
    bad = tmp_path / "run"
    shutil.copytree(strip.out_dir / "run", bad)
    text = (bad / "photos.csv").read_text().splitlines()
    # a model whose photos do not overlap: 1003 moved 5 km east
    moved = [line if not line.startswith("1003,") else
             ",".join([p if i != 1 else str(float(p) + 5000.0) for i, p in enumerate(line.split(","))])
             for line in text]
    (bad / "photos.csv").write_text("\n".join(moved) + "\n")
    with pytest.raises(InputError, match="model 1002-1003: the photos 1002 and 1003 do not overlap"):
        make_dem(DemRequest(strip.project_path, bad, tmp_path / "o", models="1002-1003", gsd_m=8.0))
    # a weak model: 1002 moved to 50 m from 1001
    e1 = float(next(line for line in text if line.startswith("1001,")).split(",")[1])
    weak = [line if not line.startswith("1002,") else
            ",".join([p if i != 1 else str(e1 + 50.0) for i, p in enumerate(line.split(","))]) for line in text]
    (bad / "photos.csv").write_text("\n".join(weak) + "\n")
    with pytest.raises(InputError, match=r"model 1001-1002 is too weak: base/height 0\.03\d .* below 0\.1"):
        make_dem(DemRequest(strip.project_path, bad, tmp_path / "o", models="1001-1002", gsd_m=8.0))
    # a solution of another project
    (bad / "photos.csv").write_text("\n".join(text + [text[-1].replace("1003,", "2001,", 1)]) + "\n")
    with pytest.raises(InputError, match="does not match the project .*2001"):
        make_dem(DemRequest(strip.project_path, bad, tmp_path / "o"))
    for kw, msg in ((dict(gsd_m=-1.0), "gsd must be a positive number of metres, got -1.0"),
                    (dict(gsd_m=math.nan), "gsd must be a positive number"),
                    (dict(method="sift"), "method must be one of sgm, ncc, got 'sift'"),
                    (dict(fill="nowhere.tif"), "fill must be 'interpolate' or a DEM file"),
                    (dict(models="1001-1009"), "'1001-1009' names no two solved photos")):
        with pytest.raises(InputError, match=msg):
            make_dem(DemRequest(**base, out_dir=tmp_path / "o", **kw))
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_cancel_leaves_nothing(strip, tmp_path):
    calls: list[float] = []
    with pytest.raises(Cancelled):
        make_dem(DemRequest(strip.project_path, strip.out_dir / "run", tmp_path / "o", gsd_m=8.0,
                            progress=lambda f, m: calls.append(f), cancel=lambda: len(calls) >= 2))
    assert not any((tmp_path / "o").iterdir())


def test_cli(strip, tmp_path, capsys):
    out = tmp_path / "cli"
    assert cli_main(["dem", str(strip.project_path), "--solution", str(strip.out_dir / "run"), "--out", str(out),
                     "--gsd", "8", "--models", "1001-1002"]) == 0
    err = capsys.readouterr().err
    assert "dem: GSD 8 m, 1 model(s) (sgm)" in err and "[" in err
    assert sorted(p.name for p in out.iterdir()) == ["dem.html", "dem.json", "dem.tif", "dem_count.tif",
                                                      "dem_sigma.tif"]
    html = (out / "dem.html").read_text()
    assert "data:image/png;base64," in html and "<svg" in html and 'data-key="coverage"' in html
    assert cli_main(["dem", str(strip.project_path), "--solution", str(strip.out_dir / "run"), "--out", str(out),
                     "--models", "1001-1002", "--fill", str(tmp_path / "none.tif")]) == 2
    assert "fill must be" in capsys.readouterr().err


# ---------------------------------------------------------------- the real DMC block of NGI


def ngi_project(folder: Path) -> Path:
    """An aerotri project and run folder from NGI's aerotriangulated orientation (orthority's test
    data): the photos read where they are, the angles turned from the projected CRS's axes at each
    camera (orthority's convention, docs/formats.md) to the local frame's at the origin."""
    from aerotri_core.formats.grid import grid_rotations
    from aerotri_core.geometry import rotation
    from aerotri_core.geometry.collinearity import collinearity
    from aerotri_core.geometry.frames import LocalFrame

    ext = json.loads((NGI / "ngi_ext_param.geojson").read_text())
    crs = "+proj=tmerc +lat_0=0 +lon_0=25 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs"  # Lo25, as the WKT
    feats = {f["properties"]["filename"]: f["properties"] for f in ext["features"]}
    photos = sorted(feats)
    xyz = np.array([feats[p]["xyz"] for p in photos])
    with open_raster(NGI / "dem.tif") as ref:
        g = ref.grid()
        h, _ = sample(ref, *g.pixel_of(xyz[:, 0], xyz[:, 1]))
    # control only to place the project (the nadir points, the agency's DEM heights); the DEM uses none
    ctrl = np.column_stack([xyz[:, :2], h[0]])
    origin = ctrl.mean(axis=0)
    (folder / "control.csv").write_text("point,E,N,H,type\n" + "".join(
        f"N{i},{e!r},{n!r},{z!r},XYZ\n" for i, (e, n, z) in enumerate(ctrl)))
    frame = LocalFrame(crs, origin)
    local = frame.local_from_crs(xyz)
    u = grid_rotations(frame, local)
    angles = np.array([rotation.angles(rotation.matrix(*feats[p]["opk"]) @ u[k]) for k, p in enumerate(photos)])
    run_dir = folder / "run"
    run_dir.mkdir()
    (run_dir / "photos.csv").write_text("photo,E,N,H,omega_deg,phi_deg,kappa_deg\n" + "".join(
        f"{p},{e!r},{n!r},{z!r},{a!r},{b!r},{c!r}\n" for p, (e, n, z), (a, b, c) in zip(photos, xyz,
                                                                                          np.degrees(angles))))
    (run_dir / "report.json").write_text(json.dumps({"crs": crs, "origin": dict(zip("ENH", origin.tolist())),
                                                     "counts": {"photos": 4}, "method": "NGI"}))
    pix = []
    cl = frame.local_from_crs(ctrl)
    for k, p in enumerate(photos):
        xy, w, _, _ = collinearity(np.array([120.0]), local[k][None], angles[k][None], cl, np.zeros(4, int),
                                   np.arange(4), jacobian=False)
        for i, ((x, y), d) in enumerate(zip(xy, w)):
            col, row = x / 0.144 + 320, 576 - y / 0.144
            if d < 0 and 0 < col < 640 and 0 < row < 1152:
                pix.append(f"{p},N{i},{col!r},{row!r}\n")
    (folder / "image_points.csv").write_text("photo,point,x,y\n" + "".join(pix))
    strips = {s: [p for p in photos if f"_{s}_" in p] for s in ("05", "06")}
    toml = [f'[project]\nname = "NGI 3324C 2015 (DMC)"\ncrs = "{crs}"\nmethod = "bundle"\n',
            "[camera]\nfocal_length_mm = 120.0\nprincipal_point_mm = [0.0, 0.0]\npixel_size_mm = 0.144\n"
            "image_size_px = [640, 1152]\n", '[measurements]\nimage_points = "image_points.csv"\n',
            '[control]\nfile = "control.csv"\n']
    for s, ph in strips.items():
        fh = float(np.mean([feats[p]["xyz"][2] for p in ph]))
        toml.append(f'[[strips]]\nname = "{s}"\nphotos = {json.dumps(ph)}\nflying_height_m = {fh!r}\n'
                    f"ground_height_m = {origin[2]!r}\n")
    toml += ["[corrections]\nrefraction = false\n", f'[photos]\nimages = "{NGI}/{{photo}}.tif"\n']
    (folder / "project.toml").write_text("\n".join(toml))
    return folder / "project.toml"


@pytest.mark.skipif(not (NGI / "dem.tif").is_file(), reason=f"the NGI photos are not there ({NGI}): ../shared "
                    "holds them (orthority's test data, AGPL: read in place, never copied here)")
def test_ngi_dmc_block_against_the_agencys_dem(tmp_path):
    """Two strips flown in opposite directions, four real photos (orthority's 12 × 12-averaged
    copies: 5.9 m ground pixels), NGI's orientation; the DEM of its 4 models against SUDEM (24 m,
    EGM2008 heights — the orientation's heights are in that system too). The difference map is
    written to NGI_DIFF_PNG to be looked at."""
    from aerotri_core.raster import png_bytes

    project = ngi_project(tmp_path)
    res = make_dem(DemRequest(project, tmp_path / "run", tmp_path / "dem"))
    assert res.gsd_m == pytest.approx(11.9)
    assert sorted(m.kind for m in res.models) == ["cross-strip", "cross-strip", "strip", "strip"]
    assert res.coverage > 0.5
    with open_raster(res.dem) as d, open_raster(NGI / "dem.tif") as ref:
        g = d.grid()
        z, ok = d.read(0, 0, g.width, g.height)
        e, n = g.centres(0, 0, g.width, g.height)
        t, tok = sample(ref, *ref.grid().pixel_of(e, n))
    diff = np.where(ok & tok, z[0] - t[0], np.nan)
    dd = diff[np.isfinite(diff)]
    assert dd.size > 50_000
    assert abs(np.median(dd)) < 2.0 and nmad(dd) < 4.0, (np.median(dd), nmad(dd))
    print(f"NGI DEM − SUDEM: median {np.median(dd):+.2f} m, NMAD {nmad(dd):.2f} m over {dd.size} cells, "
          f"coverage {res.coverage:.1%}")
    x = np.clip(np.nan_to_num(diff) / 20.0, -1, 1)
    img = np.dstack([np.where(x > 0, 255, 255 * (1 + x)), 255 * (1 - np.abs(x)), np.where(x < 0, 255, 255 * (1 - x))])
    img[~np.isfinite(diff)] = 200
    NGI_DIFF_PNG.write_bytes(png_bytes(np.clip(img, 0, 255).astype(np.uint8)))
