"""The building blocks of control from a reference, each against a truth made for it: RANSAC,
the gradient-direction correlation, the coarse alignment, the tables this step writes, the
control table's ``use`` column and a block placed by GNSS alone."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import read_project, solve
from aerotri_core.errors import InputError
from aerotri_core.georef.gradients import gradient_field, vector_ncc
from aerotri_core.georef.request import AutoControlPoint, AutoObservation
from aerotri_core.georef.tables import read_auto_control, read_tables, write_tables
from aerotri_core.georef.transform import Plane, fit, ransac
from aerotri_core.simulation.simulate import SimOptions, simulate


def test_ransac_finds_the_affine_among_a_third_of_outliers():
    rng = np.random.default_rng(4)
    src = rng.uniform(0, 1000, (60, 2))
    true = Plane(np.array([[1.01, 0.02], [-0.015, 0.99]]), np.array([12.0, -7.0]))
    dst = true.apply(src) + rng.normal(0, 0.3, src.shape)
    bad = rng.choice(60, 20, replace=False)
    dst[bad] += rng.uniform(5, 80, (20, 2)) * rng.choice([-1, 1], (20, 2))
    plane, inl = ransac(src, dst, "affine", 1.5)
    assert plane is not None
    assert not inl[bad].any() and inl.sum() >= 38
    assert np.abs(plane.apply(src) - true.apply(src)).max() < 0.5
    sim = fit(src[:10], Plane.rotation_about(np.array([500.0, 500.0]), math.radians(7.0), np.array([3, 4]))
              .apply(src[:10]), "similarity")
    assert sim.rotation_deg() == pytest.approx(7.0) and sim.scale() == pytest.approx(1.0)


def _texture(shape, seed):
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    return sum(ndimage.gaussian_filter(rng.normal(0, 1, shape), s) * s for s in (1.0, 2.0, 4.0))


def test_vector_ncc_is_the_masked_ncc_and_survives_another_radiometry():
    img = _texture((120, 120), 1)
    tpl = img[40:71, 50:81]
    mask = np.ones(tpl.shape, bool)
    mask[:5, :] = False
    # brute force at a few positions: the masked normalised correlation of the two-component fields
    ga = gradient_field(img)
    gt = gradient_field(tpl)
    surf = vector_ncc((ga[0], ga[1]), (gt[0], gt[1]), mask)
    for r, c in ((40, 50), (10, 20), (60, 70)):
        num = den_t = den_s = 0.0
        for k in range(2):
            t = gt[k][mask] - gt[k][mask].mean()
            s = ga[k][r:r + 31, c:c + 31][mask]
            s = s - s.mean()
            num += float(t @ s)
            den_t += float(t @ t)
            den_s += float(s @ s)
        assert surf[r, c] == pytest.approx(num / math.sqrt(den_t * den_s), abs=1e-9)
    # a gamma, a contrast and a shading on the search image: the peak stays at the truth
    x = (img - img.min()) / np.ptp(img)
    yy, xx = np.mgrid[0:120, 0:120]
    other = 40 + 150 * x**1.8 * (1 + 0.3 * xx / 120)
    go = gradient_field(other)
    s2 = vector_ncc((go[0], go[1]), (gt[0], gt[1]), mask)
    assert np.unravel_index(np.argmax(s2), s2.shape) == (40, 50) and s2.max() > 0.8


def test_the_coarse_alignment_finds_rotation_and_shift():
    from scipy import ndimage

    from aerotri_core.georef.coarse import align_gradients
    from aerotri_core.georef.grids import GridImage
    from aerotri_core.raster import GridSpec

    big = _texture((400, 400), 7)
    grid = GridSpec(1000.0, 5000.0, 4.0, 400, 400)  # the reference, 4 m pixels
    # an "orthophoto": the reference turned by 6° about (1800, 4200) and moved by (40, −24) m
    centre, theta, shift = np.array([1800.0, 4200.0]), math.radians(6.0), np.array([40.0, -24.0])
    og = GridSpec(1560.0, 4440.0, 4.0, 120, 120)
    e, n = og.centres(0, 0, 120, 120)
    truth = Plane.rotation_about(centre, theta, shift)
    ref_en = truth.apply(np.column_stack([e.ravel(), n.ravel()]))
    col, row = grid.pixel_of(ref_en[:, 0], ref_en[:, 1])
    vals = ndimage.map_coordinates(big, [row - 0.5, col - 0.5], order=1).reshape(120, 120)
    ortho = GridImage(vals, np.ones((120, 120), bool), og)
    m = 30
    rg = GridSpec(og.x0_m - m * 4, og.y0_m + m * 4, 4.0, 120 + 2 * m, 120 + 2 * m)
    re, rn = rg.centres(0, 0, rg.width, rg.height)
    c2, r2 = grid.pixel_of(re, rn)
    ref = GridImage(ndimage.map_coordinates(big, [r2 - 0.5, c2 - 0.5], order=1), np.ones(re.shape, bool), rg)
    al = align_gradients(ortho, ref, centre, np.arange(-12, 12.1, 1.5), m)
    assert al is not None and al.score > 0.5
    assert al.plane.rotation_deg() == pytest.approx(6.0, abs=0.3)
    corners = np.array([[1560.0, 4440.0], [2040.0, 3960.0]])
    assert np.abs(al.plane.apply(corners) - truth.apply(corners)).max() < 4.0


# ---------------------------------------------------------------- the tables


def _project(tmp_path: Path) -> Path:
    sim = simulate(SimOptions(n_photos=3, seed=5, noise_um=2.0), tmp_path / "p")
    return sim.project_path


def test_tables_keep_foreign_rows_and_read_back(tmp_path):
    path = _project(tmp_path)
    folder = path.parent
    ctrl_before = (folder / "control.csv").read_text()
    img_before = (folder / "image_points.csv").read_text()
    tables = read_tables(path)
    pts = [AutoControlPoint("R1", np.array([500100.0, 4427700.0, 221.5]), np.array([0.3, 0.3, 1.0]), True, "",
                            {"1001": AutoObservation("1001", (10.0, 20.0), True), "1002": AutoObservation(
                                "1002", (30.0, 40.0), False, "RANSAC")}),
           AutoControlPoint("R2", np.array([500200.0, 4427800.0, 222.5]), np.array([0.3, 0.3, 1.0]), False,
                            "photo 1001: no match", {})]
    write_tables(tables, pts)
    ctrl = (folder / "control.csv").read_text().splitlines()
    old = ctrl_before.splitlines()
    assert ctrl[0] == old[0] + ",sigma_E,sigma_N,sigma_H,source,use,reason"
    assert [ln.split(",")[:5] for ln in ctrl[1:len(old)]] == [ln.split(",") for ln in old[1:]]
    assert ctrl[-2].startswith("R1,500100.0000,4427700.0000,221.5000,XYZ,0.3000,0.3000,1.0000,auto,1,")
    assert ctrl[-1] == "R2,500200.0000,4427800.0000,222.5000,XYZ,0.3000,0.3000,1.0000,auto,0,photo 1001: no match"
    img = (folder / "image_points.csv").read_text().splitlines()
    assert img[:len(img_before.splitlines())][1:] == [ln + ",," for ln in img_before.splitlines()[1:]]
    assert img[-2:] == ["1001,R1,10.0000,20.0000,auto,1", "1002,R1,30.0000,40.0000,auto,0"]
    back = {p.point: p for p in read_auto_control(path)}
    assert back["R1"].use and not back["R2"].use and back["R2"].reason == "photo 1001: no match"
    assert back["R1"].image_positions == {"1001": (10.0, 20.0), "1002": (30.0, 40.0)}
    assert not back["R1"].observations["1002"].use
    np.testing.assert_allclose(back["R1"].sigma_m, [0.3, 0.3, 1.0])
    # the project reads the kept point, not the rejected one; R1 on 1002 is switched off
    project = read_project(path)
    assert "R1" in project.control.point and "R2" not in project.control.point
    assert ("1002", "R1") not in set(zip(project.image_points.photo.tolist(), project.image_points.point.tolist()))
    # a second read drops this step's rows, keeps the rest
    again = read_tables(path)
    assert again.replaced_points == {"R1", "R2"}
    assert [r["point"] for r in again.control_rows] == [ln.split(",")[0] for ln in old[1:]]


def test_control_use_column_is_checked(tmp_path):
    path = _project(tmp_path)
    folder = path.parent
    lines = (folder / "control.csv").read_text().splitlines()
    lines = [lines[0] + ",use"] + [ln + ",1" for ln in lines[1:]]
    lines[1] = lines[1][:-1] + "0"
    (folder / "control.csv").write_text("\n".join(lines) + "\n")
    p = read_project(path)
    assert lines[1].split(",")[0] not in p.control.point.tolist()
    lines[2] = lines[2][:-1] + "yes"
    (folder / "control.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"control.csv, line 3: column 'use' must be 1 \(in use\), 0"):
        read_project(path)


def test_a_block_without_control_is_placed_by_its_gnss_centres(tmp_path):
    """No control at all (an empty control table): the origin comes from the GNSS centres and the
    bundle's datum from them (two strips: the roll is fixed by the second strip)."""
    sim = simulate(SimOptions(n_photos=4, n_strips=2, seed=9, noise_um=2.0, gnss=True, control="none", n_check=4),
                   tmp_path / "g")
    folder = sim.out_dir
    rows_ = list(csv.DictReader(open(folder / "control.csv")))
    assert all(r["type"] == "CHECK" for r in rows_)
    (folder / "control.csv").write_text("point,E,N,H,type\n")
    p = read_project(sim.project_path)
    assert len(p.control.point) == 0
    sol = solve(p, method="bundle")
    truth = {r["photo"]: np.array([float(r["E"]), float(r["N"]), float(r["H"])])
             for r in csv.DictReader(open(sim.truth_photos_path))}
    err = max(np.linalg.norm(np.array([r["E"], r["N"], r["H"]]) - truth[r["photo"]]) for r in sol.photos)
    assert err < 0.5
    origin = sol.report["origin"]
    mean = np.mean(list(p.photo_info.enh.values()), axis=0)
    assert origin["E"] == pytest.approx(mean[0]) and origin["H"] == pytest.approx(220.0)


def test_a_persons_verdict_makes_the_rows_a_persons(tmp_path):
    from aerotri_core.georef import decide_auto_control

    path = _project(tmp_path)
    pts = [AutoControlPoint(f"R{k}", np.array([500100.0 + k, 4427700.0, 221.5]), np.array([0.3, 0.3, 1.0]), True, "",
                            {"1001": AutoObservation("1001", (10.0 + k, 20.0), True)}) for k in (1, 2, 3)]
    write_tables(read_tables(path), pts)
    with pytest.raises(InputError, match="point\\(s\\) 7 are not automatic control"):
        decide_auto_control(path, accept=["R1", "7"])
    decide_auto_control(path, accept=["R1"], reject=["R2"])
    back = {p.point: p for p in read_auto_control(path)}
    assert set(back) == {"R3"}  # R1, R2 are a person's now
    ctrl = {r["point"]: r for r in csv.DictReader(open(path.parent / "control.csv"))}
    assert (ctrl["R1"]["source"], ctrl["R1"]["use"]) == ("manual", "1")
    assert (ctrl["R2"]["source"], ctrl["R2"]["use"], ctrl["R2"]["reason"]) == ("manual", "0", "rejected by a person")
    img = {r["point"]: r for r in csv.DictReader(open(path.parent / "image_points.csv")) if r["point"][0] == "R"}
    assert img["R1"]["source"] == img["R2"]["source"] == "manual" and img["R2"]["use"] == "0"
    # a later run of measure control keeps them: they are not its rows any more
    assert read_tables(path).replaced_points == {"R3"}


def test_the_reference_is_brought_into_the_project_crs_and_to_the_scans_pixel(tmp_path):
    """A reference in another CRS is reprojected (its pixel carried over); one much finer than the
    scans' ground pixel is averaged down to it; the values stay the reference's."""
    pytest.importorskip("osgeo.gdal")
    from osgeo import gdal, osr

    from aerotri_core.georef.reference import ReferenceImage
    from aerotri_core.raster import GeoTiffWriter, GridSpec

    img = (_texture((600, 600), 3) * 20 + 128).clip(0, 255).astype(np.uint8)
    utm = osr.SpatialReference()
    utm.ImportFromEPSG(32616)
    grid = GridSpec(500000.0, 4428000.0, 1.0, 600, 600)
    with GeoTiffWriter(tmp_path / "utm.tif", 600, 600, 1, np.uint8, grid=grid, wkt=utm.ExportToWkt()) as w:
        w.write(0, 0, img)
    extent = (500100.0, 4427500.0, 500500.0, 4427900.0)
    same = ReferenceImage.open(tmp_path / "utm.tif", "EPSG:32616", extent, tmp_path / "w1")
    assert not same.reprojected and same.gsd_m == 1.0
    same.close()
    coarse = ReferenceImage.open(tmp_path / "utm.tif", "EPSG:32616", extent, tmp_path / "w2", min_gsd_m=2.0)
    assert coarse.reprojected and coarse.gsd_m == pytest.approx(2.0)
    g = coarse.grid
    win = coarse.on_grid(GridSpec(500200.0, 4427800.0, 2.0, 50, 50))
    coarse.close()
    expect = img[200:300, 200:300].astype(float).reshape(50, 2, 50, 2).mean(axis=(1, 3))
    assert win.valid.all() and np.abs(win.data - expect).max() < 1.0 and g.gsd_m == 2.0
    # the same raster in geographic coordinates: reprojected into UTM at about its own pixel
    gdal.Warp(str(tmp_path / "geo.tif"), str(tmp_path / "utm.tif"), dstSRS="EPSG:4326")
    geo = ReferenceImage.open(tmp_path / "geo.tif", "EPSG:32616", extent, tmp_path / "w3")
    assert geo.reprojected and 0.8 < geo.gsd_m < 1.3
    back = geo.on_grid(GridSpec(500200.0, 4427800.0, 1.0, 100, 100))
    geo.close()
    assert np.corrcoef(back.data.ravel(), img[200:300, 200:300].ravel().astype(float))[0, 1] > 0.9
    with pytest.raises(InputError, match="the project is LOCAL"):
        ReferenceImage.open(tmp_path / "utm.tif", "LOCAL", extent, tmp_path / "w4")
