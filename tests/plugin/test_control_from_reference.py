"""aerotri:control_from_reference in real QGIS 3.22 (issue 24): the rendered block of the core's
test (five film scans at 1:5000, no control, a flight index 150–400 m off, a modern reference
with a quarter of its ground changed, a 30 m DEM), the reference and the DEM as raster layers;
the automatic control layer over the reference, kept and rejected styled apart, rendered to a
PNG; a basemap that is no file rendered through QGIS for the block."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from plugin_helpers import REPO, core_env, render_layers
from qgis.core import QgsProcessingException, QgsProject, QgsRasterLayer, QgsVectorLayer

SCREENSHOT = Path("/tmp/aerotri_control_from_reference.png")
PHOTOS = ["1001", "1002", "1003", "1004", "1005"]


def cli(*args: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", *args], cwd=REPO, env=core_env(),
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return proc


@pytest.fixture(scope="module")
def scene(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("georef") / "block"
    cli("simulate", "--out", str(out), "--photos", "5", "--scale", "5000", "--noise-um", "3", "--seed", "11",
        "--control", "none", "--n-check", "6", "--render", "--scan-resolution-um", "200", "--reference")
    return out


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def changed(scene: Path, e: float, n: float) -> bool:
    from osgeo import gdal

    ds = gdal.Open(str(scene / "reference_changed.tif"))
    gt = ds.GetGeoTransform()
    c, r = int((e - gt[0]) / gt[1]), int((gt[3] - n) / -gt[5])
    return bool(ds.GetRasterBand(1).ReadAsArray(c, r, 1, 1)[0, 0])


def test_control_from_reference_layers_over_the_reference(plugin, scene, tmp_path):
    import processing
    from qgis.PyQt.QtGui import QColor

    reference = QgsRasterLayer(str(scene / "reference.tif"), "reference")
    dem = QgsRasterLayer(str(scene / "reference_dem.tif"), "dem")
    assert reference.isValid() and dem.isValid()
    # layers given to Processing belong to the project (a layer object of nobody's makes QGIS 3.22
    # free it twice at exit)
    QgsProject.instance().addMapLayers([reference, dem])
    result = processing.runAndLoadResults("aerotri:control_from_reference", {
        "PROJECT": str(scene / "project.toml"), "REFERENCE": reference, "DEM": dem, "REFERENCE_SIGMA_M": 0.3,
        "DEM_SIGMA_M": 1.0, "OUTPUT": str(tmp_path / "control.gpkg")})
    assert result["MIN_KEPT_PER_PHOTO"] >= 10
    assert Path(result["CONTROL_TABLE"]) == scene / "control.csv"
    auto = [r for r in rows(scene / "control.csv") if r["source"] == "auto"]
    kept = [r for r in auto if r["use"] == "1"]
    assert len(kept) == result["N_KEPT"] and len(auto) - len(kept) == result["N_REJECTED"] > 0
    on_changed = sum(changed(scene, float(r["E"]), float(r["N"])) for r in kept)
    assert on_changed <= 0.02 * len(kept), (on_changed, len(kept))
    # the layer: every automatic point, kept and rejected in their own classes
    layers = {lyr.name(): lyr for lyr in QgsProject.instance().mapLayers().values()}
    out = next(lyr for name, lyr in layers.items() if isinstance(lyr, QgsVectorLayer) and "control" in name.lower())
    assert out.featureCount() == len(auto) and out.crs().authid() == "EPSG:32616"
    cats = {str(c.value()): c.label() for c in out.renderer().categories()}
    assert set(cats) == {"0", "1"} and "rejected" in cats["0"] and "kept" in cats["1"]
    reasons = {f["point"]: f["reason"] for f in out.getFeatures() if f["use"] == 0}
    assert reasons and all(reasons.values())
    # the block solves on it: the check points within a reference pixel, the centres within 3 m
    cli("run", str(scene / "project.toml"), "--method", "bundle", "--out", str(tmp_path / "run"), "--quiet")
    check = json.loads((tmp_path / "run" / "report.json").read_text())["check_points"]
    assert check["n"] == 6 and math.hypot(check["rmse_E"], check["rmse_N"]) <= 1.0
    truth = {r["photo"]: r for r in rows(scene / "truth_photos.csv")}
    for r in rows(tmp_path / "run" / "photos.csv"):
        t = truth[r["photo"]]
        assert math.dist([float(r[c]) for c in "ENH"], [float(t[c]) for c in "ENH"]) <= 3.0
    # kept and rejected over the reference, rendered to a PNG (looked at)
    image, _ = render_layers([out, reference], out, reference.crs(), 1600, 1.1)
    assert image.save(str(SCREENSHOT))
    blue = orange = 0
    for x in range(0, image.width(), 2):
        for y in range(0, image.height(), 2):
            c = QColor(image.pixel(x, y))
            blue += c.blue() > 150 and c.red() < 60
            orange += c.red() > 200 and 60 < c.green() < 140 and c.blue() < 60
    assert blue > 50 and orange > 20, (blue, orange)


def test_a_basemap_that_is_no_file_is_rendered_for_the_block(plugin, scene, tmp_path):
    """A layer QGIS draws but GDAL cannot open as a file (here a GeoTIFF inside a zip, read through
    /vsizip/, as a WMS or XYZ layer is read through its provider) is rendered over the block's
    extent at the pixel asked for, in the project CRS, with the reference's content."""
    from aerotri.processing.control_from_reference import ControlFromReferenceAlgorithm
    from osgeo import gdal
    from qgis.core import QgsProcessingContext, QgsProcessingFeedback

    with zipfile.ZipFile(tmp_path / "ref.zip", "w") as z:
        z.write(scene / "reference.tif", "reference.tif")
    layer = QgsRasterLayer(f"/vsizip/{tmp_path / 'ref.zip'}/reference.tif", "zipped")
    assert layer.isValid()
    QgsProject.instance().addMapLayer(layer)
    alg = ControlFromReferenceAlgorithm()
    context = QgsProcessingContext()
    context.setProject(QgsProject.instance())
    from aerotri.qgis_io.layers import solution_crs

    path = alg.reference_file(layer, str(scene / "project.toml"), 2.0, solution_crs("EPSG:32616"), context,
                              QgsProcessingFeedback())
    ds, src = gdal.Open(path), gdal.Open(str(scene / "reference.tif"))
    gt = ds.GetGeoTransform()
    assert gt[1] == pytest.approx(2.0) and gt[5] == pytest.approx(-2.0)
    flight = rows(scene / "flight_index.csv")
    e_c = [float(r["E"]) for r in flight]
    n_c = [float(r["N"]) for r in flight]
    # the block's extent: beyond every approximate centre by more than a footprint
    assert gt[0] < min(e_c) - 575 and gt[0] + ds.RasterXSize * gt[1] > max(e_c) + 575
    assert gt[3] > max(n_c) + 575 and gt[3] + ds.RasterYSize * gt[5] < min(n_c) - 575
    # its content is the reference's: against the reference's own pixels at the same places (nearest, or
    # their mean over the rendered pixel, whichever way the provider resampled)
    import numpy as np
    from scipy import ndimage

    sgt = src.GetGeoTransform()
    c0 = int((min(e_c) - gt[0]) / 2.0)
    r0 = int((gt[3] - max(n_c)) / 2.0)
    a = ds.GetRasterBand(1).ReadAsArray(c0, r0, 200, 200).astype(float)
    e = gt[0] + (c0 + np.arange(200) + 0.5) * 2.0
    n = gt[3] - (r0 + np.arange(200) + 0.5) * 2.0
    cols, rws = (e - sgt[0]) / sgt[1], (sgt[3] - n) / -sgt[5]
    w0, h0 = int(cols.min()) - 4, int(rws.min()) - 4
    b = src.GetRasterBand(1).ReadAsArray(w0, h0, int(cols.max()) - w0 + 8, int(rws.max()) - h0 + 8).astype(float)
    cc, rr = np.meshgrid(cols - w0 - 0.5, rws - h0 - 0.5)
    near = ndimage.map_coordinates(b, [np.round(rr), np.round(cc)], order=0)
    mean = ndimage.map_coordinates(ndimage.uniform_filter(b, 2), [rr + 0.5, cc + 0.5], order=1)
    best = max(np.corrcoef(a.ravel(), near.ravel())[0, 1], np.corrcoef(a.ravel(), mean.ravel())[0, 1])
    assert best > 0.8, best


def test_errors_are_the_core_message(plugin, scene, tmp_path):
    import processing

    reference = QgsRasterLayer(str(scene / "reference.tif"), "reference")
    dem = QgsRasterLayer(str(scene / "reference_dem.tif"), "dem")
    QgsProject.instance().addMapLayers([reference, dem])
    text = (scene / "project.toml").read_text()
    bare = tmp_path / "project.toml"
    for name in ("image_points.csv", "fiducials.csv", "control.csv"):
        (tmp_path / name).write_text((scene / name).read_text())
    bare.write_text("\n".join(ln for ln in text.splitlines() if "flight_index" not in ln and "images" not in ln)
                    + f'\nimages = "{scene}/scans/{{photo}}.tif"\n')
    with pytest.raises(QgsProcessingException, match="no approximate position for photo"):
        processing.run("aerotri:control_from_reference", {"PROJECT": str(bare), "REFERENCE": reference, "DEM": dem,
                                                          "OUTPUT": "memory:"})
