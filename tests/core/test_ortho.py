"""Orthophotos against the rendered truth (issue 12 "Must show"): the texture the scans were
rendered from is the true orthophoto; the mosaic of the solved block must sit on it."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core import run, write_outputs  # noqa: E402
from aerotri_core.cli import main as cli_main  # noqa: E402
from aerotri_core.errors import Cancelled, InputError  # noqa: E402
from aerotri_core.ortho import OrthoRequest, orthorectify  # noqa: E402
from aerotri_core.raster import GeoTiffWriter, GridSpec, open_raster, sample  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

TILE = 48


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def tile_statistics(raster: Path, truth: Path, interior) -> tuple[np.ndarray, np.ndarray, float]:
    """Per TILE² tile of ``raster`` inside ``interior(e, n)``: the shift (px = GSD) that best maps it
    onto the truth (one Lucas–Kanade step: truth(x) ≈ raster(x + d)), the correlation with the
    truth, and the fraction of the interior that has data."""
    m, t = open_raster(raster), open_raster(truth)
    g, tg = m.grid(), t.grid()
    shifts, corrs, have, want = [], [], 0, 0
    for r0 in range(0, g.height - TILE + 1, TILE):
        for c0 in range(0, g.width - TILE + 1, TILE):
            e, n = g.centres(c0, r0, TILE, TILE)
            inside = interior(e, n)
            if not inside.any():
                continue
            data, ok = m.read(c0, r0, TILE, TILE)
            want += int(inside.sum())
            have += int((ok & inside).sum())
            if not (ok & inside).all():
                continue
            tv = sample(t, *tg.pixel_of(e, n))[0][0]
            a = data[0].astype(float)
            gy, gx = np.gradient(a)
            grad = np.column_stack([gx[1:-1, 1:-1].ravel(), gy[1:-1, 1:-1].ravel()])
            d = np.linalg.lstsq(grad, (tv - a)[1:-1, 1:-1].ravel(), rcond=None)[0]
            shifts.append(float(np.hypot(*d)))
            corrs.append(float(np.corrcoef(a.ravel(), tv.ravel())[0, 1]))
    m.close()
    t.close()
    return np.array(shifts), np.array(corrs), have / max(want, 1)


def strip_interior(out_dir: Path, footprint_m: float):
    """Between the first and the last nadir along the strip, ± 0.35 of the footprint across."""
    ph = rows(out_dir / "truth_photos.csv")
    e = np.array([float(p["E"]) for p in ph])
    n = np.array([float(p["N"]) for p in ph])
    return lambda ee, nn: (ee >= e.min()) & (ee <= e.max()) & (np.abs(nn - n.mean()) <= 0.35 * footprint_m)


@pytest.fixture(scope="module")
def block(tmp_path_factory):
    """Six film photos, scans turned and mirrored, solved by the bundle from scan-px measurements."""
    out = tmp_path_factory.mktemp("ortho") / "film"
    _, res = simulate_rendered(
        SimOptions(n_photos=6, noise_um=3.0, seed=1963),
        RenderOptions(scan_resolution_um=300.0, scan_orientations=("0", "90", "180m", "270", "0m", "90m"),
                      fiducial_style="cross_in_circle"), out)
    sol = run(res.project_path, method="bundle")
    write_outputs(sol, out / "run")
    return res


@pytest.fixture(scope="module")
def ortho_dem(block):
    assert block.mark_patch_radius_mm == pytest.approx(4.5)  # 0.75 · 4.8 mm + 3 · 0.3 mm
    return orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", block.out_dir / "ortho",
                                     dem=block.dem_path, mosaic=True, balance=True, fiducial_mask_mm=4.6))


def test_mosaic_sits_on_the_true_orthophoto(block, ortho_dem):
    """Must show: tile-wise shifts p90 ≤ 0.5 GSD, correlation ≥ 0.8 per tile, interior coverage ≥ 90 %."""
    res = ortho_dem
    assert res.gsd_m == pytest.approx(3.0)  # 300 µm scan pixel at 1:10 000
    shifts, corrs, coverage = tile_statistics(res.mosaic, block.truth_ortho_path, strip_interior(block.out_dir, 2300))
    assert len(shifts) > 100
    assert np.percentile(shifts, 90) <= 0.5, np.percentile(shifts, 90)
    assert corrs.min() >= 0.8, corrs.min()
    assert coverage >= 0.9, coverage
    with open_raster(res.mosaic) as m:
        assert m.alpha_band == 2 and m.overview_sizes and "UTM zone 16N" in m.wkt
    assert sorted(res.gains) == sorted(res.photo_rasters) and all(0.9 < g < 1.1 for g in res.gains.values())


def test_each_photo_raster_is_right_and_masks_its_fiducials(block, ortho_dem):
    res = ortho_dem
    assert sorted(res.photo_rasters) == ["1001", "1002", "1003", "1004", "1005", "1006"]
    shifts, corrs, _ = tile_statistics(res.photo_rasters["1003"], block.truth_ortho_path, lambda e, n: e == e)
    assert np.percentile(shifts, 90) <= 0.5 and corrs.min() >= 0.8
    # the ground under mark "1" (film x = −113 mm) of 1003 has no data in ortho_1003 (masked, radius 4 mm)
    with open_raster(res.photo_rasters["1003"]) as r:
        g = r.grid()
        tp = {p["photo"]: p for p in rows(block.out_dir / "truth_photos.csv")}["1003"]
        e, n = float(tp["E"]), float(tp["N"])
        # photo x ≈ east (kappa ≈ 0), 113 mm at 1:10 000 = 1130 m; the mask spans ± 46 m
        for de, has in ((-1130.0, False), (-1100.0, False), (-1060.0, True), (0.0, True)):
            c, rr = g.pixel_of(e + de, n)
            _, ok = r.read(int(c), int(rr), 1, 1)
            assert bool(ok[0, 0]) == has, de
    seams = json.loads(res.seamlines.read_text())
    assert sorted(f["properties"]["photo"] for f in seams["features"]) == sorted(res.photo_rasters)
    report = json.loads(res.report.read_text())
    assert report["surface"] == "the DEM dem.tif" and report["gsd_m"] == res.gsd_m


def test_without_relief_the_same_check_fails(block, tmp_path):
    """The metric can fail: with a constant height instead of the DEM the relief displacement
    (± 30 m of terrain) shifts the tiles by more than half a pixel."""
    res = orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", tmp_path, height_m=220.0,
                                    per_photo=False, mosaic=True))
    shifts, _, _ = tile_statistics(res.mosaic, block.truth_ortho_path, strip_interior(block.out_dir, 2300))
    assert np.percentile(shifts, 90) > 0.5
    assert res.surface == "a constant height of 220 m"


def test_tin_of_the_ground_points(block, tmp_path):
    res = orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", tmp_path, per_photo=False,
                                    mosaic=True, photos=["1002", "1003"], resampling="cubic", fiducial_mask_mm=4.6))
    assert res.surface.startswith("a TIN through the")
    _, corrs, coverage = tile_statistics(res.mosaic, block.truth_ortho_path, lambda e, n: e == e)
    assert np.median(corrs) >= 0.8 and coverage > 0.5


def test_digital_camera(tmp_path):
    _, res = simulate_rendered(SimOptions(n_photos=3, camera="digital", image_size_px=(900, 600),
                                          pixel_size_mm=0.04, focal_length_mm=35.0, scale=25000.0,
                                          noise_um=0.5, seed=5), RenderOptions(), tmp_path / "dig")
    write_outputs(run(res.project_path, method="bundle"), tmp_path / "dig" / "run")
    o = orthorectify(OrthoRequest(res.project_path, tmp_path / "dig" / "run", tmp_path / "o", dem=res.dem_path,
                                  mosaic=True, resampling="cubic"))
    assert o.gsd_m == pytest.approx(1.0)  # 40 µm at 1:25 000
    shifts, corrs, _ = tile_statistics(o.mosaic, res.truth_ortho_path, lambda e, n: e == e)
    assert len(shifts) > 30 and np.percentile(shifts, 90) <= 0.5 and corrs.min() >= 0.8


def test_dem_in_another_crs(block, tmp_path):
    """The DEM warped to WGS84 geographic gives the same heights (bilinear in lon/lat)."""
    from osgeo import gdal

    dem = tmp_path / "dem_4326.tif"
    gdal.Warp(str(dem), str(block.dem_path), dstSRS="EPSG:4326", resampleAlg="bilinear", dstNodata=-9999)
    res = orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", tmp_path / "o", dem=dem,
                                    per_photo=False, mosaic=True, photos=["1003", "1004"], fiducial_mask_mm=4.6))
    shifts, corrs, _ = tile_statistics(res.mosaic, block.truth_ortho_path, lambda e, n: e == e)
    assert np.percentile(shifts, 90) <= 0.5 and corrs.min() >= 0.8


def test_errors_name_what_is_wrong(block, tmp_path):
    base = dict(project=block.project_path, solution=block.out_dir / "run", out_dir=tmp_path / "o")
    # a DEM over a corner only
    with open_raster(block.dem_path) as d:
        g, wkt = d.grid(), d.wkt
    part = tmp_path / "part.tif"
    with GeoTiffWriter(part, 100, 100, 1, np.float32, grid=GridSpec(g.x0_m, g.y0_m, g.gsd_m, 100, 100),
                       wkt=wkt) as w:
        w.write(0, 0, np.full((100, 100), 220.0, np.float32))
    # (1001 lies partly on the corner: taken, its pixels without height no data; the others have none)
    with pytest.raises(InputError, match="does not cover the photos: 1002, 1003, 1004, 1005, 1006 — it gives no"):
        orthorectify(OrthoRequest(**base, dem=part))
    nocrs = tmp_path / "nocrs.tif"
    with GeoTiffWriter(nocrs, 100, 100, 1, np.float32, grid=GridSpec(g.x0_m, g.y0_m, g.gsd_m, 100, 100)) as w:
        w.write(0, 0, np.full((100, 100), 220.0, np.float32))
    with pytest.raises(InputError, match="has no CRS"):
        orthorectify(OrthoRequest(**base, dem=nocrs))
    bad = tmp_path / "bad_run"
    shutil.copytree(block.out_dir / "run", bad)
    text = (bad / "photos.csv").read_text().splitlines()
    (bad / "photos.csv").write_text("\n".join(text + [text[-1].replace("1006,", "2001,", 1)]) + "\n")
    with pytest.raises(InputError, match="does not match the project .*2001"):
        orthorectify(OrthoRequest(block.project_path, bad, tmp_path / "o"))
    with pytest.raises(InputError, match="no photos.csv"):
        orthorectify(OrthoRequest(block.project_path, tmp_path, tmp_path / "o"))
    with pytest.raises(InputError, match="resampling"):
        orthorectify(OrthoRequest(**base, resampling="nearest"))
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_cancel_leaves_nothing(block, tmp_path):
    calls = []
    with pytest.raises(Cancelled):
        orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", tmp_path / "o", dem=block.dem_path,
                                  mosaic=True), progress=lambda f, m: calls.append(f), cancel=lambda: len(calls) > 3)
    assert not any((tmp_path / "o").iterdir())


def test_cli(block, tmp_path, capsys):
    out = tmp_path / "cli"
    assert cli_main(["ortho", str(block.project_path), "--solution", str(block.out_dir / "run"), "--out", str(out),
                     "--dem", str(block.dem_path), "--photos", "1002", "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["ortho.json", "ortho_1002.tif"]
    assert cli_main(["ortho", str(block.project_path), "--solution", str(block.out_dir / "run"), "--out", str(out),
                     "--dem", str(tmp_path / "none.tif")]) == 2
    assert "DEM" in capsys.readouterr().err


# --------------------------------------------------------------------- the lattice projection against the exact one


def _chain_at(block, tmp_path, resolution_um: float | None = None):
    """Photo 1003's chain, frame and DEM; with ``resolution_um`` as if its film had been scanned at that
    resolution (the fiducial table scaled from the 300 µm it was measured at: no scan is drawn)."""
    from aerotri_core.imaging.surface import DemSurface
    from aerotri_core.project import read_project
    from aerotri_core.results.run_folder import read_run_folder

    project_path = block.project_path
    if resolution_um is not None:
        d = tmp_path / "fine"
        shutil.copytree(block.out_dir, d, ignore=shutil.ignore_patterns("scans", "truth_ortho.tif"))
        f = 300.0 / resolution_um
        lines = (d / "fiducials.csv").read_text().splitlines()
        out = [lines[0]] + [",".join(c[:2] + [f"{float(c[2]) * f:.6f}", f"{float(c[3]) * f:.6f}"])
                            for c in (ln.split(",") for ln in lines[1:])]
        (d / "fiducials.csv").write_text("\n".join(out) + "\n")
        project_path = d / "project.toml"
    project = read_project(project_path)
    solved = read_run_folder(block.out_dir / "run", project)
    chain = solved.geometries(project, ["1003"])["1003"]
    return chain, solved.frame, DemSurface(block.dem_path, project.crs)


def _lattice_against_exact(chain, frame, dem, gsd: float, blocks: int, tolerance: float | None = None):
    from aerotri_core.ortho.backward import PhotoProjector
    from aerotri_core.ortho.lattice import TOLERANCE_PX, LatticeProjector

    class _Scan:  # the projector's validity needs only the scan's size
        width = height = 10**6
        n_bands = 1

    pr = PhotoProjector(chain, _Scan(), 0.0, 0.0)
    lat = LatticeProjector(chain, frame, pr.lo_mm, pr.hi_mm, pr.pixel_mm(), 220.0,
                           TOLERANCE_PX if tolerance is None else tolerance)
    c = chain.oriented.centre_enh
    worst, reported, steps = 0.0, 0.0, set()
    rng = np.random.default_rng(26)
    for _ in range(blocks):  # blocks of 512² anywhere under the photo's format
        de, dn = rng.uniform(-0.8, 0.8, 2) * 1100.0
        e = c[0] + de + (np.arange(512) + 0.5) * gsd
        n = c[1] + dn - (np.arange(512) + 0.5) * gsd
        proj = lat.project(e, n, dem.heights_grid(e, n), dem.heights)
        col, row, front = lat.exact(e, n, dem.heights)
        assert np.array_equal(front, proj.front)
        seen = pr._valid_xy(col.ravel(), row.ravel(), front.ravel().copy()).reshape(front.shape)  # on the format
        assert seen.sum() > 1000
        worst = max(worst, float(np.hypot(proj.col - col, proj.row - row)[seen].max()))
        reported = max(reported, proj.error_px)
        steps.add(proj.step_px)
    return worst, reported, steps


def test_the_lattice_projection_is_the_exact_one_within_its_tolerance(block, tmp_path):
    """Must show (issue 26): the fast path within 0.02 scan px of the exact per-pixel projection, over
    every pixel of the blocks — at the rendered 300 µm (GSD 3 m) and as if scanned at 15 µm
    (GSD 0.15 m, a 15 000² px scan: the same chain with 20 × the pixels); the error measured at the
    lattice cells' centres (what ortho.json states) is the largest one within a small factor."""
    for resolution, gsd, n_blocks in ((None, 3.0, 4), (15.0, 0.15, 6)):
        chain, frame, dem = _chain_at(block, tmp_path, resolution)
        worst, reported, steps = _lattice_against_exact(chain, frame, dem, gsd, n_blocks)
        dem.close()
        assert worst <= 0.02, (resolution, worst)
        assert 0 < reported <= worst + 1e-9 and worst <= 4 * reported + 1e-4, (resolution, reported, worst)
        assert steps == {64}, steps


def test_the_lattice_refines_until_it_meets_its_tolerance(block, tmp_path):
    """With a tolerance no interpolation meets, each block is refined down to the exact chain."""
    chain, frame, dem = _chain_at(block, tmp_path, 15.0)
    worst, reported, steps = _lattice_against_exact(chain, frame, dem, 0.15, 2, tolerance=1e-9)
    dem.close()
    assert steps == {0} and worst == 0.0 and reported == 0.0


def test_the_mosaic_of_the_photo_rasters_is_the_mosaic_computed_once(block, ortho_dem, tmp_path):
    """The mosaic composed from the photo rasters (no second resampling) and the mosaic computed
    without them pick the same photo for every pixel and the same values."""
    direct = orthorectify(OrthoRequest(block.project_path, block.out_dir / "run", tmp_path / "m", dem=block.dem_path,
                                       mosaic=True, per_photo=False, balance=True, fiducial_mask_mm=4.6))
    with open_raster(direct.mosaic) as a, open_raster(ortho_dem.mosaic) as b:
        assert a.grid() == b.grid()
        da, va = a.read(0, 0, a.width, a.height)
        db, vb = b.read(0, 0, b.width, b.height)
    assert np.array_equal(va, vb)
    d = np.abs(da[0].astype(int) - db[0].astype(int))[va]
    # the gains applied before or after the rounding (1 DN); a few pixels on the masks' edges, where the
    # lattices of the two grids (0.001 px apart) decide differently whether a photo sees them
    assert (d == 0).mean() > 0.95 and (d > 1).mean() < 1e-3, ((d == 0).mean(), (d > 1).mean())
    report = json.loads(ortho_dem.report.read_text())["interpolation"]
    assert report["tolerance_px"] == 0.02 and 0 < report["max_error_px"] <= 0.02 and report["checked_points"] > 500
