"""The catalogue of bad and unusual inputs of ``ortho`` (issue 28), judged against the rendered truth.

Each case either gives the right orthophoto — the same as the plain input gives, and on the true
orthophoto — or exit 2 with one line naming the file, photo or option, no traceback, and nothing
left in ``--out`` (no staging folder, earlier results untouched). Classes: DEM values as GDAL
describes them (units, scale/offset, NaN, nodata, engineering CRSs); options (finite, in range,
documented 0); size before work; solution tables; faults of the file system (file-size limit,
disk full, permission denied); one result per output folder; the scan against its geometry.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

gdal = pytest.importorskip("osgeo.gdal")

from aerotri_core import run, write_outputs  # noqa: E402
from aerotri_core.errors import AerotriError, InputError  # noqa: E402
from aerotri_core.ortho import OrthoRequest, orthorectify  # noqa: E402
from aerotri_core.raster import open_raster  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MASK_MM = 6.1  # the rendered marks' round patches reach 6 mm (400 µm scans)
@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    """Three film photos rendered at 400 µm (scans turned 0, 90 mirrored, 180), solved by the bundle."""
    out = tmp_path_factory.mktemp("ortho_inputs") / "strip"
    _, res = simulate_rendered(SimOptions(n_photos=3, noise_um=2.0, seed=28),
                               RenderOptions(scan_resolution_um=400.0, scan_orientations=("0", "90m", "180")), out)
    write_outputs(run(res.project_path, method="bundle"), out / "run")
    return res


@pytest.fixture(scope="module")
def reference(strip, tmp_path_factory):
    """The orthophotos on the DEM as rendered (float32 metres, no scale, no unit)."""
    out = tmp_path_factory.mktemp("reference")
    return orthorectify(OrthoRequest(strip.project_path, strip.out_dir / "run", out, dem=strip.dem_path, mosaic=True,
                                     fiducial_mask_mm=MASK_MM))


def request(strip, out, **kw) -> OrthoRequest:
    kw.setdefault("fiducial_mask_mm", MASK_MM)
    return OrthoRequest(strip.project_path, strip.out_dir / "run", out, **kw)


def read(path: Path) -> tuple[np.ndarray, np.ndarray]:
    ds = gdal.Open(str(path))
    a = ds.ReadAsArray()
    ds = None
    return a[0].astype(float), a[-1] > 0


def same_raster(a: Path, b: Path, max_dn: float = 1.0, share: float = 0.999, alpha_px: int = 0) -> None:
    """Equal alpha (but for ``alpha_px`` pixels on the masks' edges), and the values within ``max_dn``
    everywhere and identical for ``share`` of the pixels."""
    va, ma = read(a)
    vb, mb = read(b)
    assert va.shape == vb.shape
    assert int((ma != mb).sum()) <= alpha_px, int((ma != mb).sum())
    ma &= mb
    d = np.abs(va - vb)[ma]
    assert d.max() <= max_dn and (d == 0).mean() >= share, (d.max(), (d == 0).mean())


def write_dem(path: Path, like: Path, values: np.ndarray, gdal_type=None, nodata=None, scale=None, offset=None,
              unit=None, wkt=None, geotransform=None) -> Path:
    src = gdal.Open(str(like))
    gdal_type = gdal_type or gdal.GDT_Float32
    ds = gdal.GetDriverByName("GTiff").Create(str(path), src.RasterXSize, src.RasterYSize, 1, gdal_type)
    ds.SetGeoTransform(geotransform or src.GetGeoTransform())
    ds.SetProjection(src.GetProjection() if wkt is None else wkt)
    band = ds.GetRasterBand(1)
    band.WriteArray(values)
    if nodata is not None:
        band.SetNoDataValue(nodata)
    if scale is not None:
        band.SetScale(scale)
    if offset is not None:
        band.SetOffset(offset)
    if unit is not None:
        band.SetUnitType(unit)
    ds = None
    src = None
    return path


def dem_values(strip) -> np.ndarray:
    ds = gdal.Open(str(strip.dem_path))
    v = ds.ReadAsArray().astype(np.float64)
    ds = None
    return v


def tile_p90(raster: Path, truth: Path) -> float:
    sys.path.insert(0, str(Path(__file__).parent))
    from test_ortho import tile_statistics

    shifts, corrs, _ = tile_statistics(raster, truth, lambda e, n: e == e)
    assert len(shifts) > 20 and corrs.min() >= 0.8
    return float(np.percentile(shifts, 90))


def cli(*args, preexec=None, env=None):
    return subprocess.run([sys.executable, "-m", "aerotri_core", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, stdin=subprocess.DEVNULL, preexec_fn=preexec, env=env)


def one_line_error(r, *words):
    """Exit 2, one line ``error: …`` on stderr (progress lines aside) naming each word, no traceback."""
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("[")]
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert "Traceback" not in r.stderr, r.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def nothing_left(out: Path, before: dict[str, bytes] | None = None) -> None:
    """No staging folder in ``out``; the files that were there are there unchanged."""
    if not out.exists():
        assert not before
        return
    assert not [p for p in out.iterdir() if p.name.startswith(".aerotri")], list(out.iterdir())
    if before is not None:
        now = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
        assert now == before


# --------------------------------------------------------------------- DEM values as GDAL describes them


@pytest.mark.parametrize("unit,factor", [("ft", 0.3048), ("foot", 0.3048), ("US survey foot", 1200 / 3937)])
def test_a_dem_in_feet_gives_the_orthophoto_of_the_dem_in_metres(strip, reference, tmp_path, unit, factor):
    dem = write_dem(tmp_path / "feet.tif", strip.dem_path, dem_values(strip) / factor, unit=unit)
    res = orthorectify(request(strip, tmp_path / "o", dem=dem, mosaic=True))
    for p in res.photo_rasters:
        same_raster(res.photo_rasters[p], reference.photo_rasters[p])
    same_raster(res.mosaic, reference.mosaic)
    assert "feet" in res.surface
    assert tile_p90(res.mosaic, strip.truth_ortho_path) <= 0.5


def test_a_scaled_int16_dem_gives_the_orthophoto_of_the_float_dem(strip, reference, tmp_path):
    h = dem_values(strip)
    dem = write_dem(tmp_path / "dm.tif", strip.dem_path, np.rint(h * 10).astype(np.int16), gdal.GDT_Int16, scale=0.1)
    res = orthorectify(request(strip, tmp_path / "o", dem=dem))
    for p in res.photo_rasters:  # heights within 5 cm: 0.01 px of relief displacement (a few pixels of the masks)
        same_raster(res.photo_rasters[p], reference.photo_rasters[p], share=0.97, alpha_px=20)
    assert tile_p90(res.photo_rasters["1002"], strip.truth_ortho_path) <= 0.5
    dem = write_dem(tmp_path / "off.tif", strip.dem_path, ((h - 200.0) / 0.5).astype(np.float32), scale=0.5,
                    offset=200.0, unit="m")
    res = orthorectify(request(strip, tmp_path / "o2", dem=dem, photos=["1002"]))
    same_raster(res.photo_rasters["1002"], reference.photo_rasters["1002"])


def test_a_nan_hole_without_nodata_is_no_height(strip, reference, tmp_path):
    """NaN is never a height: the hole's ground has no data, the rest is the reference."""
    h = dem_values(strip)
    ds = gdal.Open(str(strip.dem_path))
    gt = ds.GetGeoTransform()
    ds = None
    tp = {r.split(",")[0]: r.split(",") for r in (strip.out_dir / "truth_photos.csv").read_text().splitlines()[1:]}
    e, n = float(tp["1002"][1]), float(tp["1002"][2])  # under the middle photo's nadir
    c, r = int((e - gt[0]) / gt[1]), int((n - gt[3]) / gt[5])
    h[r - 3:r + 3, c - 3:c + 3] = np.nan  # 60 m × 60 m: well under 1 % of a footprint
    dem = write_dem(tmp_path / "nan.tif", strip.dem_path, h.astype(np.float32))
    res = orthorectify(request(strip, tmp_path / "o", dem=dem, photos=["1002"]))
    va, ma = read(res.photo_rasters["1002"])
    vb, mb = read(reference.photo_rasters["1002"])
    assert (mb & ~ma).sum() > 100 and not (ma & ~mb).any()  # a hole, nothing new
    with open_raster(res.photo_rasters["1002"]) as o:
        g = o.grid()
    cc, rr = g.pixel_of(np.array([e]), np.array([n]))
    assert not ma[int(rr[0]), int(cc[0])]  # the hole is where the NaN are
    assert np.abs(va - vb)[ma].max() <= 1.0
    h2 = np.where(np.isnan(h), -9999.0, h).astype(np.float32)
    res2 = orthorectify(request(strip, tmp_path / "o2", dem=write_dem(tmp_path / "nd.tif", strip.dem_path, h2,
                                                                       nodata=-9999.0), photos=["1002"]))
    same_raster(res2.photo_rasters["1002"], res.photo_rasters["1002"], max_dn=0.0, share=1.0)


def test_a_dem_with_a_hole_is_taken_as_it_is(strip, reference, tmp_path):
    """Issue 25: ``ortho --dem`` takes a DEM with holes (declared nodata, as ``aerotri dem`` writes
    them) as it is, through the command line: outside the hole every raster is the complete DEM's,
    where the ground has no height there is no data, and ``ortho.json`` counts those pixels. The hole
    (400 m × 400 m under the middle photo's nadir, ~3 % of a footprint) was refused before (> 1 %)."""
    h = dem_values(strip)
    ds = gdal.Open(str(strip.dem_path))
    gt = ds.GetGeoTransform()
    ds = None
    tp = {r.split(",")[0]: r.split(",") for r in (strip.out_dir / "truth_photos.csv").read_text().splitlines()[1:]}
    e, n = float(tp["1002"][1]), float(tp["1002"][2])
    c, r = int((e - gt[0]) / gt[1]), int((n - gt[3]) / gt[5])
    half = int(round(200.0 / gt[1]))
    c0, c1, r0, r1 = c - half, c + half, r - half, r + half  # the hole's DEM pixels [c0, c1) × [r0, r1)
    h[r0:r1, c0:c1] = -9999.0
    dem = write_dem(tmp_path / "hole.tif", strip.dem_path, h.astype(np.float32), nodata=-9999.0)
    out = tmp_path / "o"
    res = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", out, "--dem", dem,
              "--mosaic", "--fiducial-mask-mm", MASK_MM)
    assert res.returncode == 0, res.stderr[-2000:]
    report = json.loads((out / "ortho.json").read_text())
    pairs = [(out / f"ortho_{p}.tif", reference.photo_rasters[p], report["photos"][p]["no_height_px"])
             for p in reference.photo_rasters]
    pairs.append((out / "mosaic.tif", reference.mosaic, report["no_height"]["mosaic_px"]))
    for got, ref, counted in pairs:
        va, ma = read(got)
        vb, mb = read(ref)
        assert not (ma & ~mb).any()  # nothing new
        d = np.abs(va - vb)[ma]
        assert d.max() <= 1.0 and (d == 0).mean() >= 0.995, (got.name, d.max(), (d == 0).mean())
        lost = mb & ~ma
        with open_raster(got) as o:
            g = o.grid()
        rows, cols = np.nonzero(lost)
        le, ln = g.x0_m + (cols + 0.5) * g.gsd_m, g.y0_m - (rows + 0.5) * g.gsd_m
        dc, dr = (le - gt[0]) / gt[1] - 0.5, (ln - gt[3]) / gt[5] - 0.5  # DEM pixel-centre coordinates
        # every pixel lost lies on the hole or on its bilinear rim (one DEM pixel)
        assert ((dc > c0 - 1) & (dc < c1) & (dr > r0 - 1) & (dr < r1)).all(), got.name
        ic, ir = g.pixel_of(np.array([e]), np.array([n]))
        assert lost[int(ir[0]), int(ic[0])], got.name  # the nadir of 1002 is in the hole: no data there
        area_px = ((c1 - c0 - 1) * gt[1] / g.gsd_m) * ((r1 - r0 - 1) * -gt[5] / g.gsd_m)
        if got.name in ("ortho_1002.tif", "mosaic.tif"):  # 1002 and the mosaic see the whole hole
            assert lost.sum() >= 0.95 * area_px, (got.name, int(lost.sum()), area_px)
        assert abs(counted - int(lost.sum())) <= 0.01 * lost.sum() + 50, (got.name, counted, int(lost.sum()))
    assert report["no_height"]["photo_px"] == sum(report["photos"][p]["no_height_px"] for p in report["photos"])
    assert any("no height" in w for w in report["warnings"])


def test_a_dem_without_height_under_a_photo_is_refused(strip, tmp_path):
    """Only a DEM that gives no height at all under a photo is refused, naming the DEM and the photo."""
    h = dem_values(strip)
    ds = gdal.Open(str(strip.dem_path))
    gt = ds.GetGeoTransform()
    ds = None
    tp = {r.split(",")[0]: r.split(",") for r in (strip.out_dir / "truth_photos.csv").read_text().splitlines()[1:]}
    c = int((0.5 * (float(tp["1001"][1]) + float(tp["1002"][1])) - gt[0]) / gt[1])  # between the first two nadirs
    h[:, :c] = -9999.0  # nothing under most of photo 1001 …
    dem = write_dem(tmp_path / "half.tif", strip.dem_path, h.astype(np.float32), nodata=-9999.0)
    res = orthorectify(request(strip, tmp_path / "ok", dem=dem, photos=["1002"]))  # … 1002 is fine
    assert res.photo_rasters["1002"].exists()
    h[:, :] = -9999.0
    h[:3, :3] = dem_values(strip)[:3, :3]  # one corner of true heights, under no photo
    dem = write_dem(tmp_path / "none.tif", strip.dem_path, h.astype(np.float32), nodata=-9999.0)
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", "--dem", dem,
            "--photos", "1001")
    one_line_error(r, "none.tif", "1001", "no height")
    nothing_left(tmp_path / "o")


def test_a_dem_of_an_unknown_unit_is_refused(strip, tmp_path):
    dem = write_dem(tmp_path / "f.tif", strip.dem_path, dem_values(strip), unit="furlong")
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", "--dem", dem)
    one_line_error(r, "f.tif", "'furlong'")
    nothing_left(tmp_path / "o")


LOCAL_CS = 'LOCAL_CS["site grid",UNIT["metre",1],AXIS["Easting",EAST],AXIS["Northing",NORTH]]'


def test_an_engineering_dem_is_refused_for_a_projected_project(strip, tmp_path):
    dem = write_dem(tmp_path / "lcs.tif", strip.dem_path, dem_values(strip), wkt=LOCAL_CS)
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", "--dem", dem)
    one_line_error(r, "lcs.tif", "engineering", "site grid")
    nothing_left(tmp_path / "o")


def test_an_engineering_dem_in_a_local_project_is_the_dem_without_crs(strip, tmp_path):
    """A LOCAL project: its coordinates as they are. A LOCAL_CS DEM (metres, or feet converted) gives
    the orthophoto of the same DEM without CRS (the only DEM a LOCAL project took so far)."""
    local = tmp_path / "local"
    shutil.copytree(strip.out_dir, local, ignore=shutil.ignore_patterns("run", "truth_ortho.tif"))
    text = (local / "project.toml").read_text().replace('crs = "EPSG:32616"', 'crs = "LOCAL"')
    (local / "project.toml").write_text(text)
    write_outputs(run(local / "project.toml", method="bundle"), local / "run")
    h = dem_values(strip)
    plain = write_dem(tmp_path / "plain.tif", strip.dem_path, h.astype(np.float32), wkt="")
    a = orthorectify(OrthoRequest(local / "project.toml", local / "run", tmp_path / "a", dem=plain, photos=["1002"],
                                  fiducial_mask_mm=MASK_MM))
    b = orthorectify(OrthoRequest(local / "project.toml", local / "run", tmp_path / "b",
                                  dem=write_dem(tmp_path / "lcs.tif", strip.dem_path, h, wkt=LOCAL_CS),
                                  photos=["1002"], fiducial_mask_mm=MASK_MM))
    same_raster(a.photo_rasters["1002"], b.photo_rasters["1002"], max_dn=0.0, share=1.0)
    ds = gdal.Open(str(strip.dem_path))
    gt = list(ds.GetGeoTransform())
    ds = None
    ft = 0.3048
    feet_cs = LOCAL_CS.replace('UNIT["metre",1]', f'UNIT["foot",{ft}]')
    dem_ft = write_dem(tmp_path / "lcs_ft.tif", strip.dem_path, (h / ft).astype(np.float32), wkt=feet_cs, unit="ft",
                       geotransform=[gt[0] / ft, gt[1] / ft, 0.0, gt[3] / ft, 0.0, gt[5] / ft])
    c = orthorectify(OrthoRequest(local / "project.toml", local / "run", tmp_path / "c", dem=dem_ft, photos=["1002"],
                                  fiducial_mask_mm=MASK_MM))
    same_raster(a.photo_rasters["1002"], c.photo_rasters["1002"], share=0.99, alpha_px=20)


# --------------------------------------------------------------------- options: finite, in range, once


@pytest.mark.parametrize("args,words", [
    (["--gsd", "nan"], ["gsd", "nan"]), (["--gsd", "inf"], ["gsd", "inf"]), (["--gsd=-1"], ["gsd"]),
    (["--gsd", "0"], ["gsd"]),
    (["--height", "nan"], ["height"]), (["--height", "inf"], ["height"]),
    (["--fiducial-mask-mm=-4"], ["fiducial_mask_mm", "-4"]), (["--fiducial-mask-mm", "inf"], ["fiducial_mask_mm"]),
    (["--edge-mask-mm", "nan"], ["edge_mask_mm", "nan"]), (["--edge-mask-mm=-1"], ["edge_mask_mm"]),
    (["--edge-mask-mm", "200"], ["edge_mask_mm", "photo 1001"]),
    (["--compress", "jpeg", "--jpeg-quality", "0"], ["jpeg_quality"]),
    (["--deflate-level", "0"], ["deflate_level", "0"]), (["--deflate-level", "13"], ["deflate_level", "13"]),
    (["--threads=-1"], ["threads"]), (["--max-pixels", "0"], ["max_pixels"]),
    (["--max-pixels", "nan"], ["max_pixels"]),
])
def test_options_are_refused_in_one_line(strip, tmp_path, args, words):
    surface = [] if "--height" in args else ["--dem", strip.dem_path]
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", *surface, *args)
    one_line_error(r, *words)
    nothing_left(tmp_path / "o")


def test_a_zero_fiducial_mask_masks_nothing_and_a_zero_edge_mask_is_the_marks_box(strip, reference, tmp_path):
    """0 is no mask around the marks, and the fiducial marks' own box: more ground has data, and the
    ground 2 mm from photo 1002's mark 3 (film (0, 113) mm) has it, which the reference masks."""
    from aerotri_core.imaging.surface import DemSurface
    from aerotri_core.project import read_project
    from aerotri_core.results.run_folder import read_run_folder

    res = orthorectify(request(strip, tmp_path / "o", dem=strip.dem_path, photos=["1002"], fiducial_mask_mm=0.0,
                               edge_mask_mm=0.0))
    _, m0 = read(res.photo_rasters["1002"])
    _, mr = read(reference.photo_rasters["1002"])
    assert m0.sum() > mr.sum() * 1.01
    project = read_project(strip.project_path)
    solved = read_run_folder(strip.out_dir / "run", project)
    chain = solved.geometries(project, ["1002"])["1002"]
    dem = DemSurface(strip.dem_path, project.crs)
    near_mark = chain.model.measured_from_fiducial_mm(np.array([[0.0, 111.0]]))
    e, n = solved.frame.crs_from_local(chain.local_on_surface(near_mark, solved.frame, dem.heights, 220.0))[0, :2]
    dem.close()
    for raster, has in ((res.photo_rasters["1002"], True), (reference.photo_rasters["1002"], False)):
        with open_raster(raster) as r:
            c, rr = r.grid().pixel_of(np.array([e]), np.array([n]))
            _, ok = r.read(int(c[0]), int(rr[0]), 1, 1)
            assert bool(ok[0, 0]) == has, raster


# --------------------------------------------------------------------- size before work


@pytest.mark.parametrize("args", [["--gsd", "0.01"], ["--gsd", "0.0001"], ["--height=-1e6", "--gsd", "4"]])
def test_a_grid_too_large_is_refused_before_any_work(strip, tmp_path, args):
    """GSD 4 m natively: 0.01 m is 1.6e5 × the pixels; a terrain 10⁶ m below the cameras casts
    footprints of 10⁹ m² (with the size check taken alone). Refused at once, naming the options."""
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", *args)
    if "--height=-1e6" in args:  # refused before the size: the terrain is far from the solved ground
        one_line_error(r, "height", "ground points")
    else:
        line = one_line_error(r, "the output would be", "max_pixels", "gsd")
        assert "GB before compression" in line
    nothing_left(tmp_path / "o")


def test_a_surface_far_from_the_solved_ground_is_refused(strip, tmp_path):
    """``--height -1e6``: the cameras would be 10⁶ m above the ground their points were solved at;
    with the automatic GSD this was a 'valid' orthophoto of 2.6 km pixels."""
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", tmp_path / "o", "--height=-1e6")
    one_line_error(r, "height", "-1e+06", "ground points")
    nothing_left(tmp_path / "o")


def test_max_pixels_sets_the_limit(strip, reference, tmp_path):
    need = reference.pixels
    with pytest.raises(InputError, match=r"The limit is .*max_pixels = "):
        orthorectify(request(strip, tmp_path / "o", dem=strip.dem_path, mosaic=True, max_pixels=need - 1))
    res = orthorectify(request(strip, tmp_path / "o", dem=strip.dem_path, mosaic=True, max_pixels=need))
    assert res.pixels == need
    assert json.loads(res.report.read_text())["size"] == {"pixels": need, "limit_pixels": need}


# --------------------------------------------------------------------- the solution's tables


def test_a_solution_table_with_nan_or_cut_is_named(strip, tmp_path):
    for name, edit in (("omega_nan", lambda rows: rows[:2] + [_set(rows, 2, "omega_deg", "nan")] + rows[3:]),
                       ("cut_mid_row", lambda rows: rows[:3] + [rows[3][:len(rows[3]) // 3]])):
        bad = tmp_path / name
        shutil.copytree(strip.out_dir / "run", bad)
        lines = (bad / "photos.csv").read_text().splitlines()
        (bad / "photos.csv").write_text("\n".join(edit(lines)) + "\n")
        r = cli("ortho", strip.project_path, "--solution", bad, "--out", tmp_path / "o", "--dem", strip.dem_path)
        one_line_error(r, "photos.csv", "line")
    nothing_left(tmp_path / "o")


def _set(rows: list[str], i: int, column: str, value: str) -> str:
    head = rows[0].split(",")
    cells = rows[i].split(",")
    cells[head.index(column)] = value
    return ",".join(cells)


# --------------------------------------------------------------------- the scan against its geometry


def test_a_scan_at_another_resolution_than_its_fiducials_is_refused(strip, tmp_path):
    """A scan at half the resolution the fiducial table was measured at: the marks fall off it."""
    proj = tmp_path / "p"
    shutil.copytree(strip.out_dir, proj, ignore=shutil.ignore_patterns("truth_ortho.tif"))
    gdal.Translate(str(proj / "scans" / "1002.tif"), str(strip.out_dir / "scans" / "1002.tif"),
                   width=300, height=300, resampleAlg="average")
    r = cli("ortho", proj / "project.toml", "--solution", proj / "run", "--out", tmp_path / "o", "--dem",
            strip.dem_path)
    one_line_error(r, "photo 1002", "fiducial mark", "1002.tif", "300 × 300")


def test_a_digital_image_smaller_than_the_sensor_is_refused(tmp_path):
    _, res = simulate_rendered(SimOptions(n_photos=2, camera="digital", image_size_px=(900, 600), pixel_size_mm=0.04,
                                          focal_length_mm=35.0, scale=25000.0, noise_um=0.5, seed=5),
                               RenderOptions(), tmp_path / "dig")
    write_outputs(run(res.project_path, method="bundle"), tmp_path / "dig" / "run")
    scan = tmp_path / "dig" / "scans" / "1001.tif"
    gdal.Translate(str(tmp_path / "small.tif"), str(scan), width=90, height=60)
    shutil.move(tmp_path / "small.tif", scan)
    r = cli("ortho", res.project_path, "--solution", tmp_path / "dig" / "run", "--out", tmp_path / "o",
            "--dem", res.dem_path)
    one_line_error(r, "photo 1001", "90 × 60 px", "image_size_px = [900, 600]")


# --------------------------------------------------------------------- faults of the file system


def _previous_result(strip, out: Path) -> dict[str, bytes]:
    orthorectify(request(strip, out, dem=strip.dem_path, photos=["1001"]))
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}


def test_a_file_size_limit_is_named_and_leaves_the_folder_as_it_was(strip, tmp_path):
    """``ulimit -f 300``: the write fails with EFBIG (SIGXFSZ ignored), said as such; the staging is
    removed and the earlier result stays as it was."""
    import resource

    out = tmp_path / "o"
    before = _previous_result(strip, out)

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (300 * 1024, resource.RLIM_INFINITY))

    # a 10 × finer GSD: photo rasters of ~2.6 MB, each beyond the limit
    r = cli("ortho", strip.project_path, "--solution", strip.out_dir / "run", "--out", out, "--dem", strip.dem_path,
            "--gsd", "0.4", "--fiducial-mask-mm", MASK_MM, preexec=limit)
    one_line_error(r, "file size limit", "ortho_1001.tif")
    nothing_left(out, before)


def _fail_writes_with(monkeypatch, message: str) -> None:
    """GDAL's writing fails as libtiff reports a failed write(2): an error through GDAL's own
    error mechanism (the handler the writer installs collects it), then a non-zero return."""
    from osgeo import gdal as g

    calls = {"n": 0}
    real = g.Dataset.WriteArray

    def failing(self, *a, **k):
        calls["n"] += 1
        if calls["n"] > 3:
            g.Error(g.CE_Failure, g.CPLE_FileIO, message)
            return g.CE_Failure
        return real(self, *a, **k)

    monkeypatch.setattr(g.Dataset, "WriteArray", failing)


def test_a_full_disk_is_named_and_leaves_the_folder_as_it_was(strip, tmp_path, monkeypatch):
    out = tmp_path / "o"
    before = _previous_result(strip, out)
    _fail_writes_with(monkeypatch, "_tiffWriteProc:No space left on device")
    with pytest.raises(AerotriError, match=r"ortho_1001.tif: writing failed: the disk is full \(No space left"):
        orthorectify(request(strip, out, dem=strip.dem_path, mosaic=True))
    nothing_left(out, before)


def test_a_full_disk_at_the_report_and_a_refused_move_are_named(strip, tmp_path, monkeypatch):
    import errno

    out = tmp_path / "o"
    before = _previous_result(strip, out)
    real_write = Path.write_text

    def full(self, *a, **k):
        if self.name == "ortho.json":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real_write(self, *a, **k)

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(AerotriError, match=r"cannot be written to .*: the disk is full \(No space left on device\)"):
        orthorectify(request(strip, out, dem=strip.dem_path, photos=["1002"]))
    nothing_left(out, before)
    monkeypatch.setattr(Path, "write_text", real_write)

    def denied(src, dst):
        raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(dst))

    monkeypatch.setattr(os, "replace", denied)
    with pytest.raises(AerotriError, match=r"permission denied \(Permission denied\)"):
        orthorectify(request(strip, out, dem=strip.dem_path, photos=["1002"]))
    monkeypatch.undo()
    nothing_left(out, before)


# --------------------------------------------------------------------- one result per output folder


def test_an_output_folder_holds_one_result(strip, tmp_path):
    """A second run removes the first one's orthophoto files it does not write (and their sidecars),
    never other files; ortho.json lists the files of the result."""
    out = tmp_path / "o"
    first = orthorectify(request(strip, out, dem=strip.dem_path, mosaic=True))
    assert sorted(first.files) == sorted(p.name for p in out.iterdir())
    (out / "mosaic.tif.aux.xml").write_text("<PAMDataset/>")  # QGIS's statistics of the old mosaic
    (out / "ortho_1002.tif.aux.xml").write_text("<PAMDataset/>")
    (out / "notes.txt").write_text("mine")
    (out / "ortho_notes.txt").write_text("mine too")
    second = orthorectify(request(strip, out, dem=strip.dem_path, photos=["1002"]))
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "ortho.json", "ortho_1002.tif", "ortho_notes.txt"]
    assert json.loads((out / "ortho.json").read_text())["files"] == ["ortho_1002.tif", "ortho.json"] == second.files


# --------------------------------------------------------------------- compression, both ways


def test_jpeg_compression_beside_deflate(strip, reference, tmp_path):
    res = orthorectify(request(strip, tmp_path / "o", dem=strip.dem_path, mosaic=True, compress="jpeg",
                               jpeg_quality=90))
    ds = gdal.Open(str(res.mosaic))
    assert ds.GetMetadata("IMAGE_STRUCTURE")["COMPRESSION"] == "JPEG" and ds.RasterCount == 1
    assert ds.GetRasterBand(1).GetMaskFlags() == gdal.GMF_PER_DATASET  # the alpha as an internal mask
    assert ds.GetRasterBand(1).GetOverviewCount() > 0
    mask = ds.GetRasterBand(1).GetMaskBand().ReadAsArray() > 0
    values = ds.ReadAsArray().astype(float)
    ds = None
    ref, ref_mask = read(reference.mosaic)
    assert np.array_equal(mask, ref_mask)
    inner = ref_mask & np.roll(ref_mask, 8, 0) & np.roll(ref_mask, -8, 0) & np.roll(ref_mask, 8, 1) \
        & np.roll(ref_mask, -8, 1)  # away from the edges of the data
    assert np.abs(values - ref)[inner].mean() < 3.0
    assert json.loads(res.report.read_text())["compression"] == {"method": "jpeg", "jpeg_quality": 90,
                                                                 "deflate_level": None}
    with open_raster(res.mosaic) as r:  # aerotri reads it back with its mask
        _, ok = r.read(0, 0, r.width, r.height)
        assert np.array_equal(ok, ref_mask)



def test_the_deflate_level_changes_the_size_never_the_pixels(strip, reference, tmp_path):
    """Level 1 (the default) and level 9: the same values and alpha in every raster, the level stated
    in ortho.json, and level 9 the smaller file (DEFLATE is lossless; the level only trades time for
    size)."""
    res = orthorectify(request(strip, tmp_path / "o", dem=strip.dem_path, mosaic=True, deflate_level=9))
    assert json.loads(reference.report.read_text())["compression"] == {"method": "deflate", "jpeg_quality": None,
                                                                       "deflate_level": 1}
    assert json.loads(res.report.read_text())["compression"]["deflate_level"] == 9
    for name in ["mosaic.tif"] + [f"ortho_{p}.tif" for p in reference.photo_rasters]:
        a, b = gdal.Open(str(reference.report.parent / name)), gdal.Open(str(res.report.parent / name))
        assert np.array_equal(a.ReadAsArray(), b.ReadAsArray()), name
        ov_a, ov_b = a.GetRasterBand(1).GetOverview(0), b.GetRasterBand(1).GetOverview(0)
        assert np.array_equal(ov_a.ReadAsArray(), ov_b.ReadAsArray()), name
        a = b = None
        assert (res.report.parent / name).stat().st_size < (reference.report.parent / name).stat().st_size, name
