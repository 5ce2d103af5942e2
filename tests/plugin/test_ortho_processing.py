"""aerotri:orthorectify in real QGIS 3.22: processing.run, the layers it adds, a screenshot of the
mosaic over the footprints, and qgis_process — judged against the rendered truth."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib
from plugin_helpers import REPO, core_env, render_layers
from qgis.core import QgsProcessingException, QgsProject, QgsRasterLayer
from test_processing import run_qgis_process

SCREENSHOT = Path("/tmp/aerotri_ortho_mosaic_footprints.png")


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """A rendered strip of 4 film photos (scans turned and mirrored), solved by the command line."""
    out = tmp_path_factory.mktemp("ortho") / "strip"
    for args in (["simulate", "--out", str(out), "--photos", "4", "--noise-um", "3", "--seed", "1963", "--render",
                  "--scan-resolution-um", "400", "--scan-orientations", "0,90m,180,270m"],
                 ["run", str(out / "project.toml"), "--out", str(out / "run"), "--method", "bundle", "--quiet"]):
        proc = subprocess.run([sys.executable, "-m", "aerotri_core", *args], cwd=REPO, env=core_env(),
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
    return out


def mosaic_statistics(mosaic: Path, scene: Path, tile: int = 32) -> tuple[float, float, float]:
    """p90 tile shift (GSD), smallest tile correlation, coverage of the strip between the first
    and last nadir (± 0.35 of the footprint across)."""
    from osgeo import gdal

    m, t = gdal.Open(str(mosaic)), gdal.Open(str(scene / "truth_ortho.tif"))
    gt, tt = m.GetGeoTransform(), t.GetGeoTransform()
    data = m.GetRasterBand(1).ReadAsArray().astype(float)
    alpha = m.GetRasterBand(2).ReadAsArray() > 0
    tv = t.GetRasterBand(1).ReadAsArray().astype(float)
    photos = [line.split(",") for line in (scene / "truth_photos.csv").read_text().splitlines()[1:]]
    e_c, n_c = np.array([float(p[1]) for p in photos]), np.array([float(p[2]) for p in photos])
    shifts, corrs, have, want = [], [], 0, 0
    for r0 in range(0, data.shape[0] - tile + 1, tile):
        for c0 in range(0, data.shape[1] - tile + 1, tile):
            cc, rr = np.meshgrid(c0 + np.arange(tile) + 0.5, r0 + np.arange(tile) + 0.5)
            e, n = gt[0] + cc * gt[1], gt[3] + rr * gt[5]
            inside = (e >= e_c.min()) & (e <= e_c.max()) & (np.abs(n - n_c.mean()) <= 0.35 * 2300)
            ok = alpha[r0:r0 + tile, c0:c0 + tile]
            want, have = want + inside.sum(), have + (ok & inside).sum()
            if not inside.any() or not ok.all():
                continue
            # the truth by bilinear interpolation at the mosaic's pixel centres
            x, y = (e - tt[0]) / tt[1] - 0.5, (n - tt[3]) / tt[5] - 0.5
            ix, iy = np.floor(x).astype(int), np.floor(y).astype(int)
            fx, fy = x - ix, y - iy
            ref = (tv[iy, ix] * (1 - fx) * (1 - fy) + tv[iy, ix + 1] * fx * (1 - fy) + tv[iy + 1, ix] * (1 - fx) * fy
                   + tv[iy + 1, ix + 1] * fx * fy)
            a = data[r0:r0 + tile, c0:c0 + tile]
            gy, gx = np.gradient(a)
            g = np.column_stack([gx[1:-1, 1:-1].ravel(), gy[1:-1, 1:-1].ravel()])
            d = np.linalg.lstsq(g, (ref - a)[1:-1, 1:-1].ravel(), rcond=None)[0]
            shifts.append(np.hypot(*d))
            corrs.append(np.corrcoef(a.ravel(), ref.ravel())[0, 1])
    return float(np.percentile(shifts, 90)), float(np.min(corrs)), have / want


def test_processing_run_mosaic_against_truth_loaded_and_seen(plugin, rendered, tmp_path):
    import processing
    from qgis.core import QgsVectorLayer
    from qgis.PyQt.QtGui import QColor

    dem = QgsRasterLayer(str(rendered / "dem.tif"), "dem")
    assert dem.isValid()
    # the project owns the layer (as a layer of the map is): a layer in no project, passed to Processing and
    # left to Python's garbage collection, is destroyed after QGIS has exited — a crash at exit
    QgsProject.instance().addMapLayer(dem)
    result = processing.runAndLoadResults("aerotri:orthorectify", {
        "PROJECT": str(rendered / "project.toml"), "SOLUTION": str(rendered / "run"), "DEM": dem,
        "MOSAIC": True, "PER_PHOTO": True, "BALANCE": True, "FIDUCIAL_MASK_MM": 6.2,
        "OUTPUT_FOLDER": str(tmp_path / "ortho")})
    assert result["GSD_M"] == pytest.approx(4.0)  # 400 µm at 1:10 000
    assert len(result["OUTPUT_PHOTOS"]) == 4
    p90, cmin, coverage = mosaic_statistics(Path(result["OUTPUT_MOSAIC"]), rendered)
    assert p90 <= 0.5 and cmin >= 0.8 and coverage >= 0.9, (p90, cmin, coverage)
    layers = {lyr.name(): lyr for lyr in QgsProject.instance().mapLayers().values()}
    mosaic = layers["orthophoto mosaic"]
    assert isinstance(mosaic, QgsRasterLayer) and mosaic.isValid() and mosaic.crs().authid() == "EPSG:32616"
    assert {"seamlines", "ortho 1001", "ortho 1004"} <= set(layers)
    # the mosaic under the photo footprints of the solution, rendered to a PNG and looked at
    foot = QgsVectorLayer(str(rendered / "run" / "footprints.geojson"), "footprints", "ogr")
    assert foot.isValid() and foot.featureCount() == 4
    sym = foot.renderer().symbol()
    sym.setColor(QColor(0, 0, 0, 0))
    sym.symbolLayer(0).setStrokeColor(QColor(255, 40, 40))
    sym.symbolLayer(0).setStrokeWidth(0.8)
    seams = layers["seamlines"]
    seam_sym = seams.renderer().symbol()
    seam_sym.setColor(QColor(0, 0, 0, 0))
    seam_sym.symbolLayer(0).setStrokeColor(QColor(40, 120, 255))
    seam_sym.symbolLayer(0).setStrokeWidth(0.5)
    image, _ = render_layers([foot, seams, mosaic], mosaic, mosaic.crs(), 1400, 1.08)
    assert image.save(str(SCREENSHOT))
    # not blank: the mosaic's grey texture and the red footprint outlines are both there
    reds = sum(1 for x in range(0, image.width(), 3) for y in range(0, image.height(), 3)
               if QColor(image.pixel(x, y)).red() > 200 and QColor(image.pixel(x, y)).green() < 90)
    greys = sum(1 for x in range(0, image.width(), 7) for y in range(0, image.height(), 7)
                if 40 < QColor(image.pixel(x, y)).red() < 220 and QColor(image.pixel(x, y)).red()
                == QColor(image.pixel(x, y)).green())
    assert reds > 100 and greys > 1000, (reds, greys)


def test_processing_errors_are_the_core_message(plugin, rendered, tmp_path):
    import processing
    from osgeo import gdal, osr

    with pytest.raises(QgsProcessingException, match="not in the solution") as photos:
        processing.run("aerotri:orthorectify", {"PROJECT": str(rendered / "project.toml"),
                                                "SOLUTION": str(rendered / "run"), "PHOTOS": "1001, 9999",
                                                "OUTPUT_FOLDER": str(tmp_path / "o")})
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())
    # a DEM beside the block, not under it: the message offers the constant height, not a command-line flag
    e0, n0 = (float(v) for v in (rendered / "truth_photos.csv").read_text().splitlines()[1].split(",")[1:3])
    dem = tmp_path / "away.tif"
    ds = gdal.GetDriverByName("GTiff").Create(str(dem), 8, 8, 1, gdal.GDT_Float32)
    ds.SetGeoTransform((e0 + 50_000.0, 10.0, 0.0, n0 + 50_000.0, 0.0, -10.0))
    srs = osr.SpatialReference()  # the rendered project's own CRS
    srs.SetFromUserInput(str(tomllib.loads((rendered / "project.toml").read_text())["project"]["crs"]))
    ds.SetProjection(srs.ExportToWkt())
    ds.GetRasterBand(1).Fill(100.0)
    ds = None
    with pytest.raises(QgsProcessingException, match="does not cover the photos") as cover:
        processing.run("aerotri:orthorectify", {"PROJECT": str(rendered / "project.toml"),
                                                "SOLUTION": str(rendered / "run"), "DEM": str(dem),
                                                "OUTPUT_FOLDER": str(tmp_path / "o2")})
    assert "constant height" in str(cover.value)
    for message in (str(photos.value), str(cover.value)):  # flags the user never typed (--photos, --height)
        assert "--" not in message, message


@pytest.fixture(scope="module")
def qgis_profile(tmp_path_factory) -> Path:
    """A fresh QGIS profile with the packaged plugin enabled."""
    profile = tmp_path_factory.mktemp("qgis_profile")
    proc = run_qgis_process(["plugins", "enable", "aerotri"], profile)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return profile


def test_qgis_process_orthorectify(qgis_profile, rendered, tmp_path):
    out = tmp_path / "qp"
    proc = run_qgis_process(["--json", "run", "aerotri:orthorectify", "--", f"PROJECT={rendered / 'project.toml'}",
                             f"SOLUTION={rendered / 'run'}", f"DEM={rendered / 'dem.tif'}", "FIDUCIAL_MASK_MM=6.2",
                             f"OUTPUT_FOLDER={out}"], qgis_profile)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    results = json.loads(proc.stdout)["results"]
    assert Path(results["OUTPUT_MOSAIC"]) == out / "mosaic.tif"
    p90, cmin, coverage = mosaic_statistics(out / "mosaic.tif", rendered)
    assert p90 <= 0.5 and cmin >= 0.8 and coverage >= 0.9, (p90, cmin, coverage)
    assert json.loads((out / "ortho.json").read_text())["surface"] == "the DEM dem.tif"
