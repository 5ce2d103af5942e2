"""Rendered scans against their truth, each claim checked along a path the renderer does not take.

The renderer goes scan px → ray → terrain (backward, iterated); the checks go ground → scan px
(collinearity and ``ImageModel.measured_from_ideal``, forward), or look at the pixels.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core import run  # noqa: E402
from aerotri_core.cli import main as cli_main  # noqa: E402
from aerotri_core.errors import InputError  # noqa: E402
from aerotri_core.geometry.collinearity import collinearity  # noqa: E402
from aerotri_core.geometry.frames import LocalFrame, project_origin  # noqa: E402
from aerotri_core.imaging.forward import image_model  # noqa: E402
from aerotri_core.imaging.refine import fit_interior  # noqa: E402
from aerotri_core.project import read_project  # noqa: E402
from aerotri_core.raster import open_raster, sample  # noqa: E402
from aerotri_core.simulation.render import (  # noqa: E402
    MARK_BACKGROUND_DN,
    RenderOptions,
    render,
    simulate_rendered,
)
from aerotri_core.simulation.simulate import SimOptions, simulate  # noqa: E402

ORIENT = ("0", "90", "180m", "270", "0m", "90m")


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def film(tmp_path_factory):
    out = tmp_path_factory.mktemp("render") / "film"
    sim, res = simulate_rendered(SimOptions(n_photos=4, noise_um=2.0, seed=7),
                                 RenderOptions(scan_resolution_um=300.0, scan_orientations=ORIENT,
                                               grey_noise_dn=0.0, fiducial_style="dot"), out)
    return sim, res


def _truth_pixels(res, photo: str, enh: np.ndarray) -> np.ndarray:
    """Scan px of ground points by the forward chain (collinearity, ImageModel) with the true IO."""
    project = read_project(res.project_path)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    tp = {r["photo"]: r for r in rows(res.out_dir / "truth_photos.csv")}[photo]
    c = frame.local_from_crs(np.array([[float(tp[k]) for k in ("E", "N", "H")]]))
    ang = np.radians([[float(tp[k]) for k in ("omega_deg", "phi_deg", "kappa_deg")]])
    cam = project.camera_of(photo)
    at = res.scan_affine.get(photo)
    io = None
    if at is not None:  # the true IO, fitted to the true (noise-free) mark positions
        marks = list(cam.fiducials_mm)
        calib = np.array([cam.fiducials_mm[m] for m in marks])
        io = fit_interior(calib @ at[:, :2].T + at[:, 2], calib, "affine", photo, marks)
    xy, depth, _, _ = collinearity(np.array([cam.focal_length_mm]), c, ang, frame.local_from_crs(enh),
                                   np.zeros(len(enh), int), np.arange(len(enh)), jacobian=False)
    assert (depth < 0).all()
    return image_model(project, photo, io).measured_from_ideal(xy)


def test_scans_and_truth_files_written(film):
    _, res = film
    assert sorted(res.scans) == ["1001", "1002", "1003", "1004"]
    project = read_project(res.project_path)
    assert project.image_path("1002") == res.out_dir / "scans" / "1002.tif"
    for photo, path in res.scans.items():
        r = open_raster(path)
        assert (r.width, r.height) == res.scan_size_px[photo] == (800, 800)  # (230 + 10) mm / 0.3 mm
        assert r.dtype == np.uint8 and r.n_bands == 1 and r.overview_sizes  # 8-bit grey with overviews
        r.close()
    assert not list(res.out_dir.rglob("*.aux.xml"))
    assert {r["photo"] for r in rows(res.truth_image_points_path)} == set(res.scans)


def test_rendered_texture_sits_where_the_forward_model_puts_the_ground(film):
    """Random ground points on the DEM: the scan at their forward-projected pixel shows the true
    orthophoto's grey value there; a shift of the prediction by 0.5 px is visibly worse, and the
    least-squares shift between prediction and scan is below 0.05 px on every photo."""
    _, res = film
    dem, truth = open_raster(res.dem_path), open_raster(res.truth_ortho_path)
    dg, tg = dem.grid(), truth.grid()
    rng = np.random.default_rng(3)
    tp = {r["photo"]: r for r in rows(res.out_dir / "truth_photos.csv")}
    for photo, path in res.scans.items():
        e0, n0 = float(tp[photo]["E"]), float(tp[photo]["N"])
        e, n = e0 + rng.uniform(-700, 700, 4000), n0 + rng.uniform(-700, 700, 4000)
        h, ok = sample(dem, *dg.pixel_of(e, n))
        enh = np.column_stack([e, n, h[0]])
        px = _truth_pixels(res, photo, enh)
        t_val, t_ok = sample(truth, *tg.pixel_of(e, n))
        scan = open_raster(path)
        s_val, s_ok = sample(scan, px[:, 0], px[:, 1])
        (sx, s_okx), (sy, s_oky) = sample(scan, px[:, 0] + 0.5, px[:, 1]), sample(scan, px[:, 0], px[:, 1] + 0.5)
        good = ok & t_ok & s_ok & s_okx & s_oky
        r = s_val[0][good] - t_val[0][good]
        gx = (sx[0][good] - s_val[0][good]) / 0.5
        gy = (sy[0][good] - s_val[0][good]) / 0.5
        g = np.column_stack([gx, gy])
        shift = np.linalg.lstsq(g, -r, rcond=None)[0]  # scan(px + shift) ≈ truth
        assert np.abs(shift).max() < 0.05, (photo, shift)
        rms0 = np.sqrt(np.mean(r**2))
        rms_half = np.sqrt(np.mean((sx[0][good] - t_val[0][good]) ** 2))
        assert good.sum() > 2000 and rms0 < 0.5 * rms_half, (photo, rms0, rms_half)
        scan.close()
    dem.close()
    truth.close()


def test_fiducial_dots_centred_on_their_truth_and_orientations(film):
    """The grey-value centroid of each rendered dot is within 0.05 px of its true position; the
    mark on the film's left (−113, 0) is on the left, bottom, right (180m: mirrored then turned by
    180°) … of the scan as each orientation says."""
    _, res = film
    truth = rows(res.truth_fiducials_path)
    expect_side = {"0": "left", "90": "bottom", "180m": "left", "270": "top"}
    for photo, orient in zip(sorted(res.scans), ORIENT):
        scan = open_raster(res.scans[photo])
        for r in truth:
            if r["photo"] != photo:
                continue
            x, y = float(r["x"]), float(r["y"])
            c0, r0 = int(x) - 8, int(y) - 8
            data, _ = scan.read(c0, r0, 17, 17)
            w = np.clip(data[0].astype(float) - MARK_BACKGROUND_DN - 20, 0, None)
            cc, rr = np.meshgrid(c0 + np.arange(17) + 0.5, r0 + np.arange(17) + 0.5)
            cx, cy = (w * cc).sum() / w.sum(), (w * rr).sum() / w.sum()
            assert abs(cx - x) < 0.05 and abs(cy - y) < 0.05, (photo, r["mark"], cx - x, cy - y)
            if r["mark"] == "1":
                side = {"left": x < 100, "right": x > 700, "top": y < 100, "bottom": y > 700}
                assert side[expect_side[orient]], (photo, orient, x, y)
        scan.close()


def test_rendered_project_solves_to_its_truth(film, tmp_path):
    """Measurements in scan px (with the simulation's noise) through the fitted IO: the bundle's
    check points agree with the truth on the terrain to a few centimetres (2 µm at 1:10 000)."""
    _, res = film
    sol = run(res.project_path, method="bundle")
    truth = {r["point"]: np.array([float(r[k]) for k in "ENH"]) for r in rows(res.out_dir / "truth_points.csv")}
    d = np.array([[p["E"], p["N"], p["H"]] - truth[p["point"]] for p in sol.points])
    assert np.sqrt(np.mean(d**2, axis=0)).max() < 0.15
    assert sol.report["sigma0"] < 1.5


def test_block_size_does_not_change_the_scan(tmp_path):
    """Rendering by blocks of 256 or of 512 pixels gives the same scans, noise included."""
    o = SimOptions(n_photos=3, noise_um=0.0, seed=11)
    imgs = []
    for block in (256, 512):
        _, res = simulate_rendered(o, RenderOptions(scan_resolution_um=400.0, block_px=block,
                                                    scan_orientations=("90m",)), tmp_path / str(block))
        with open_raster(res.scans["1002"]) as r:
            imgs.append(r.read(0, 0, r.width, r.height)[0])
    assert np.array_equal(imgs[0], imgs[1])


def test_digital_camera_rendered(tmp_path):
    o = SimOptions(n_photos=3, camera="digital", image_size_px=(600, 400), pixel_size_mm=0.05,
                   focal_length_mm=35.0, scale=20000.0, seed=5, noise_um=0.0)
    _, res = simulate_rendered(o, RenderOptions(grey_noise_dn=0.0), tmp_path / "dig")
    with open_raster(res.scans["1001"]) as r:
        assert (r.width, r.height) == (600, 400)
    assert res.truth_fiducials_path is None
    pts = rows(res.truth_image_points_path)
    assert all(0 <= float(p["x"]) <= 600 and 0 <= float(p["y"]) <= 400 for p in pts)


def test_bad_render_options(tmp_path):
    o = SimOptions(n_photos=3, seed=11)
    with pytest.raises(InputError, match="fiducial_style"):
        simulate_rendered(o, RenderOptions(fiducial_style="star"), tmp_path / "a")
    with pytest.raises(InputError, match="orientation"):
        simulate_rendered(o, RenderOptions(scan_orientations=("45",)), tmp_path / "b")
    mm = SimOptions(n_photos=3, camera="mm", seed=11)
    sim = simulate(mm, tmp_path / "c")
    with pytest.raises(InputError, match="camera 'mm'"):
        render(sim, mm)


def test_cli_simulate_render(tmp_path):
    out = tmp_path / "cli"
    assert cli_main(["simulate", "--out", str(out), "--photos", "3", "--seed", "11", "--render",
                     "--scan-resolution-um", "500", "--fiducial-style", "notch", "--scan-orientations", "0,90m"]) == 0
    assert (out / "scans" / "1003.tif").is_file() and (out / "dem.tif").is_file()
    assert 'images = "scans/{photo}.tif"' in (out / "project.toml").read_text()
    scans = rows(out / "truth_scans.csv")
    assert [(s["rotation_deg"], s["mirrored"]) for s in scans] == [("0", "false"), ("90", "true"), ("0", "false")]
