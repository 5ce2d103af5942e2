"""aerotri:dem in real QGIS 3.22: processing.run, the layers it adds with their styles, a screenshot
of the DEM's hillshade over the footprints, and qgis_process — judged against the rendered terrain."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from plugin_helpers import REPO, core_env, render_layers
from qgis.core import QgsProcessingException, QgsProject, QgsRasterLayer
from test_processing import run_qgis_process

SCREENSHOT = Path("/tmp/aerotri_dem_hillshade_footprints.png")
SCAN_GSD_M = 2.0  # 200 µm at 1:10 000


@pytest.fixture(scope="module")
def solved(tmp_path_factory) -> Path:
    """A rendered strip of 3 film photos (scans turned and mirrored, 80 m of relief), solved by the
    command line."""
    out = tmp_path_factory.mktemp("dem") / "strip"
    for args in (["simulate", "--out", str(out), "--photos", "3", "--noise-um", "2", "--seed", "25", "--relief-m",
                  "80", "--render", "--scan-resolution-um", "200", "--scan-orientations", "0,90m,180"],
                 ["run", str(out / "project.toml"), "--out", str(out / "run"), "--method", "bundle", "--quiet"]):
        proc = subprocess.run([sys.executable, "-m", "aerotri_core", *args], cwd=REPO, env=core_env(),
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
    return out


def dem_against_truth(dem: Path, scene: Path) -> tuple[float, float, int]:
    """Median and NMAD of the DEM's height errors against the render's dem.tif, and the cells compared."""
    from osgeo import gdal

    d, t = gdal.Open(str(dem)), gdal.Open(str(scene / "dem.tif"))
    gd, gt = d.GetGeoTransform(), t.GetGeoTransform()
    z = d.GetRasterBand(1).ReadAsArray().astype(float)
    tz = t.GetRasterBand(1).ReadAsArray().astype(float)
    rows, cols = np.nonzero(z != d.GetRasterBand(1).GetNoDataValue())
    e, n = gd[0] + (cols + 0.5) * gd[1], gd[3] + (rows + 0.5) * gd[5]
    x, y = (e - gt[0]) / gt[1] - 0.5, (n - gt[3]) / gt[5] - 0.5
    ix, iy = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - ix, y - iy
    ok = (ix >= 0) & (iy >= 0) & (ix < tz.shape[1] - 1) & (iy < tz.shape[0] - 1)
    ix, iy, fx, fy = ix[ok], iy[ok], fx[ok], fy[ok]
    ref = (tz[iy, ix] * (1 - fx) * (1 - fy) + tz[iy, ix + 1] * fx * (1 - fy) + tz[iy + 1, ix] * (1 - fx) * fy
           + tz[iy + 1, ix + 1] * fx * fy)
    err = z[rows[ok], cols[ok]] - ref
    med = float(np.median(err))
    return med, float(1.4826 * np.median(np.abs(err - med))), int(err.size)


def cell_grid_contrast(image, metres_per_px: float, cell_m: float) -> list[float]:
    """The grey image's amplitude at the DEM cell's frequency over the median amplitude of the band
    around it (periods of 0.5 to 2.5 cells), per axis, over the central part of the image: a grid
    of lines at every cell boundary stands out as a peak there."""
    w, h = image.width(), image.height()
    grey = np.array([[image.pixel(x, y) & 0xFF for x in range(int(0.3 * w), int(0.7 * w))]
                     for y in range(h // 3, 2 * h // 3)], float)
    ratios = []
    for seg in (grey, grey.T):
        seg = seg - seg.mean(axis=1, keepdims=True)
        win = np.hanning(seg.shape[1])
        spec = np.abs(np.fft.rfft(seg * win, axis=1)).mean(axis=0)
        f = np.fft.rfftfreq(seg.shape[1], d=metres_per_px)
        i = int(np.argmin(np.abs(f - 1.0 / cell_m)))
        band = spec[(f > 0.4 / cell_m) & (f < 2.0 / cell_m)]
        ratios.append(float(spec[i - 1:i + 2].max() / np.median(band)))
    return ratios


def test_processing_run_dem_against_truth_loaded_styled_and_seen(plugin, solved, tmp_path):
    import processing
    from qgis.core import (
        QgsHillshadeRenderer,
        QgsMapRendererParallelJob,
        QgsSingleBandPseudoColorRenderer,
        QgsVectorLayer,
    )
    from qgis.PyQt.QtGui import QColor

    result = processing.runAndLoadResults("aerotri:dem", {
        "PROJECT": str(solved / "project.toml"), "SOLUTION": str(solved / "run"), "GSD": 8.0,
        "OUTPUT_FOLDER": str(tmp_path / "dem")})
    assert result["GSD_M"] == pytest.approx(8.0) and result["COVERAGE"] > 0.9
    assert Path(result["OUTPUT_DEM"]) == tmp_path / "dem" / "dem.tif" and Path(result["OUTPUT_REPORT"]).is_file()
    med, nmad, n = dem_against_truth(Path(result["OUTPUT_DEM"]), solved)
    assert n > 10_000 and abs(med) <= 0.3 * SCAN_GSD_M and nmad <= 1.5 * SCAN_GSD_M, (med, nmad, n)
    summary = json.loads((tmp_path / "dem" / "dem.json").read_text())
    layers = {lyr.name(): lyr for lyr in QgsProject.instance().mapLayers().values()}
    dem, sigma = layers["DEM"], layers["DEM σ"]
    assert isinstance(dem, QgsRasterLayer) and dem.isValid() and dem.crs().authid() == "EPSG:32616"
    assert isinstance(dem.renderer(), QgsHillshadeRenderer)
    assert dem.renderer().zFactor() == pytest.approx(summary["relief"]["exaggeration"])
    assert dem.renderer().azimuth() == 315.0 and dem.renderer().altitude() == 45.0
    assert isinstance(sigma.renderer(), QgsSingleBandPseudoColorRenderer)
    ramp = sigma.renderer().shader().rasterShaderFunction().colorRampItemList()
    assert [i.color.name() for i in ramp][0] == "#440154"
    assert ramp[-1].value == pytest.approx(summary["accuracy"]["sigma_p98_m"])
    # the hillshade under the photo footprints of the solution, rendered to a PNG and looked at
    foot = QgsVectorLayer(str(solved / "run" / "footprints.geojson"), "footprints", "ogr")
    assert foot.isValid() and foot.featureCount() == 3
    sym = foot.renderer().symbol()
    sym.setColor(QColor(0, 0, 0, 0))
    sym.symbolLayer(0).setStrokeColor(QColor(255, 40, 40))
    sym.symbolLayer(0).setStrokeWidth(0.8)
    image, settings = render_layers([foot, dem], foot, dem.crs(), 1400, 1.08)
    assert image.save(str(SCREENSHOT))
    # not blank: shades of grey from the relief (many levels), and the red outlines
    reds = greys = 0
    levels = set()
    for x in range(0, image.width(), 3):
        for y in range(0, image.height(), 3):
            c = QColor(image.pixel(x, y))
            if c.red() > 200 and c.green() < 90:
                reds += 1
            elif c.red() == c.green() == c.blue() and 20 < c.red() < 250:
                greys += 1
                levels.add(c.red())
    assert reds > 100 and greys > 5000 and len(levels) > 30, (reds, greys, len(levels))
    # zoomed in (a cell over ~2.6 screen pixels), no grid of lines at the cells' edges: the style
    # resamples the DEM bilinearly before the hillshade (on nearest-neighbour cells the hillshade of
    # the exact terrain shows one; its peak at the cell's frequency was 6 times the band's median)
    settings.setLayers([dem])
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    contrast = cell_grid_contrast(job.renderedImage(), settings.mapUnitsPerPixel(), result["GSD_M"])
    assert max(contrast) < 3.0, contrast


def test_processing_errors_are_the_core_message(plugin, solved, tmp_path):
    import processing

    with pytest.raises(QgsProcessingException, match="'1001-1009' names no two solved photos"):
        processing.run("aerotri:dem", {"PROJECT": str(solved / "project.toml"), "SOLUTION": str(solved / "run"),
                                       "MODELS": "1001-1009", "OUTPUT_FOLDER": str(tmp_path / "o")})
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


@pytest.fixture(scope="module")
def qgis_profile(tmp_path_factory) -> Path:
    profile = tmp_path_factory.mktemp("qgis_profile")
    proc = run_qgis_process(["plugins", "enable", "aerotri"], profile)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return profile


def test_qgis_process_dem_with_a_fill(qgis_profile, solved, tmp_path):
    out = tmp_path / "qp"
    proc = run_qgis_process(["--json", "run", "aerotri:dem", "--", f"PROJECT={solved / 'project.toml'}",
                             f"SOLUTION={solved / 'run'}", "GSD=8", "MODELS=1001-1002", "FILL=1",
                             f"OUTPUT_FOLDER={out}"], qgis_profile)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    results = json.loads(proc.stdout)["results"]
    assert Path(results["OUTPUT_DEM"]) == out / "dem.tif" and (out / "dem_fill.tif").is_file()
    summary = json.loads((out / "dem.json").read_text())
    assert [(m["left"], m["right"]) for m in summary["models"]] == [("1001", "1002")]
    assert summary["fill"] == "interpolate" and summary["coverage"] > 0.9
    # the same heights as the command line makes (one core)
    cli = tmp_path / "cli"
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "dem", str(solved / "project.toml"), "--solution",
                           str(solved / "run"), "--out", str(cli), "--gsd", "8", "--models", "1001-1002", "--fill",
                           "interpolate", "--quiet"], cwd=REPO, env=core_env(), capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    from osgeo import gdal

    ds_a, ds_b = gdal.Open(str(out / "dem.tif")), gdal.Open(str(cli / "dem.tif"))  # datasets alive while read
    a, b = ds_a.GetRasterBand(1).ReadAsArray(), ds_b.GetRasterBand(1).ReadAsArray()
    ds_a = ds_b = None
    assert np.mean((a == -9999) == (b == -9999)) > 0.999
    both = (a != -9999) & (b != -9999)
    assert np.abs(a[both] - b[both]).max() < 1e-3
    shutil.rmtree(cli)
