"""Automatic measurement on rendered scans (small, fast): the building blocks, both backends,
fiducials and tie points against the truth, the tables, the CLI, the point prediction.

The big case (6 photos at 40 µm, end to end through the bundle) is test_measure_strip.py.
"""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from test_measure_truth import Truth, rows, tie_errors  # noqa: E402

from aerotri_core.errors import InputError  # noqa: E402
from aerotri_core.measure import (  # noqa: E402
    FiducialRequest,
    PredictRequest,
    TieRequest,
    builtin_template,
    match_tie_points,
    measure_fiducials,
    predict_point,
    template_from_scan,
)
from aerotri_core.measure.correlate import Window, lsm, ncc_search  # noqa: E402
from aerotri_core.measure.matching_backend import (  # noqa: E402
    Backend,
    fundamental_ransac_numpy,
    get_backend,
    sampson_distance,
)
from aerotri_core.measure.overview import overlap_shift  # noqa: E402
from aerotri_core.measure.templates import film_to_scan_linear  # noqa: E402
from aerotri_core.raster import open_raster  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

ORIENT = ("0", "90m", "180", "270m")
BACKENDS = ["numpy"] + (["cv2"] if get_backend("auto").name == "cv2" else [])
RES_UM = 200.0
MARK_MM = 3.2  # the renderer's mark: max(2 mm, 16 px)


def texture(n: int, seed: int = 0) -> np.ndarray:
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    return ndimage.gaussian_filter(rng.standard_normal((n, n)), 1.2) * 60 + 128


# ---------------------------------------------------------------- building blocks


def test_ncc_numpy_equals_opencv_and_finds_the_template():
    img = texture(120, 1)
    tpl = img[40:61, 50:71].copy()
    ref = Backend().ncc(img, tpl)
    r, c = np.unravel_index(np.argmax(ref), ref.shape)
    assert (r, c) == (40, 50) and ref[r, c] == pytest.approx(1.0)
    if "cv2" in BACKENDS:
        assert np.abs(get_backend("cv2").ncc(img, tpl) - ref).max() < 1e-4


@pytest.mark.parametrize("shift", [(0.3, -0.45), (-0.2, 0.15)])
def test_lsm_recovers_a_subpixel_shift_and_radiometry(shift):
    """A texture shifted by a sub-pixel amount and scaled in grey values: LSM (Grün 1985) finds the
    shift to 0.02 px from an NCC start, whose own error (parabola) is larger."""
    from scipy import ndimage

    base = texture(200, 2)
    moved = ndimage.shift(base, (shift[1], shift[0]), order=3, mode="nearest") * 0.8 + 20
    tpl = base[80:111, 90:121]  # centre at (90 + 15.5, 80 + 15.5)
    centre = np.array([105.5, 95.5])
    win = Window(moved, 0, 0)
    found = ncc_search(Backend(), Window(moved[60:131, 70:141], 70, 60), tpl)
    res = lsm(tpl, win, np.array([[1.0, 0, found.x], [0, 1.0, found.y]]))
    assert res is not None and res.converged
    assert np.hypot(res.x - centre[0] - shift[0], res.y - centre[1] - shift[1]) < 0.02
    # r1 ≈ 1/0.8, somewhat more: bilinear resampling damps the contrast of the shifted texture
    assert 1.2 < res.radiometry[1] < 1.25 * 1.12
    assert res.correlation > 0.99


def test_fundamental_ransac_numpy_rejects_outliers():
    rng = np.random.default_rng(4)
    x = rng.uniform(-50, 50, (200, 3)) + [0, 0, 300]
    k = np.array([[800, 0, 400], [0, 800, 400], [0, 0, 1.0]])
    p1 = (x @ k.T)
    p1 = p1[:, :2] / p1[:, 2:]
    x2 = x - [40, 5, 0]
    p2 = x2 @ k.T
    p2 = p2[:, :2] / p2[:, 2:]
    p2[:30] += rng.uniform(-40, 40, (30, 2))  # 15 % outliers
    for backend in BACKENDS:
        f, inl = get_backend(backend).fundamental_ransac(p1, p2, 1.0)
        assert f is not None
        assert inl[30:].mean() > 0.95 and inl[:30].mean() < 0.2, backend
        assert np.median(sampson_distance(f, p1[30:], p2[30:])) < 0.1
    f2, inl2 = fundamental_ransac_numpy(p1[:7], p2[:7], 1.0)
    assert f2 is None and not inl2.any()


def test_overlap_shift_of_partly_overlapping_images():
    img = texture(300, 5)
    a, b = img[:, :200].copy(), img[:, 110:].copy()  # 90 px in common, b is a moved left by 110
    a[:10] = np.nan
    dx, dy, peak = overlap_shift(a, b, side_px=300)
    assert (dx, dy) == (-110.0, 0.0) and peak > 0.95
    _, _, other = overlap_shift(a, texture(190, 9)[:, :190], side_px=300)
    assert other < 0.6


def test_orientations_and_template_turns():
    """Orientation "90" turns fiducial mm (x right, y up) counter-clockwise onto the scan; a
    template taken on a "0" scan looks on a "90m" scan as the mark does there."""
    assert np.allclose(film_to_scan_linear("0"), [[1, 0], [0, -1]])
    assert np.allclose(film_to_scan_linear("90") @ [1, 0], [0, -1])  # film +x points up the scan
    t = builtin_template("notch", 2.0, 0.06, 0.1, outward_px=(1, 0))
    assert t.image[:, t.image.shape[1] // 2 + 3:].sum() > 5 * t.image[:, :t.image.shape[1] // 2 - 3].sum()
    with pytest.raises(InputError, match="star"):
        builtin_template("star", 2.0, 0.06, 0.1)


# ---------------------------------------------------------------- rendered strip (fast)


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    out = tmp_path_factory.mktemp("measure") / "r"
    simulate_rendered(SimOptions(n_photos=4, noise_um=2.0, seed=21),
                      RenderOptions(scan_resolution_um=RES_UM, scan_orientations=ORIENT, fiducial_style="cross"), out)
    return out


def copy_project(src, dst):
    shutil.copytree(src, dst)
    return dst / "project.toml"


def truth_fiducials(out):
    return {(r["photo"], r["mark"]): np.array([float(r["x"]), float(r["y"])])
            for r in rows(out / "truth_fiducials_px.csv")}


@pytest.mark.parametrize("backend", BACKENDS)
def test_fiducials_found_on_turned_and_mirrored_scans(strip, tmp_path, backend):
    """Every mark of every scan (0°, 90° mirrored, 180°, 270° mirrored) within 0.3 px of its truth,
    the scans' orientations found (the first as given, the others from the picture), the fitted
    resolution 200 µm, and the table written with the residuals."""
    out = tmp_path / "fid.csv"
    res = measure_fiducials(FiducialRequest(strip / "project.toml", template="cross", mark_size_mm=MARK_MM,
                                            out_table=out, backend=backend))
    truth = truth_fiducials(strip)
    assert [p.orientation for p in res.photos] == list(ORIENT)
    assert [p.orientation_from for p in res.photos] == ["first", "content", "content", "content"]
    errs = [np.hypot(*(np.array([m.x_px, m.y_px]) - truth[(p.photo, m.mark)])) for p in res.photos for m in p.marks]
    assert len(errs) == 4 * 8 and max(errs) < 0.3, max(errs)
    assert all(abs(p.resolution_um - RES_UM) < 0.05 for p in res.photos)
    table = rows(out)
    assert len(table) == 32 and set(table[0]) >= {"photo", "mark", "x", "y", "res_x_um", "res_y_um", "flagged"}
    # at 200 µm per pixel the residuals (µm) are the measuring error: under 0.15 px RMS; flagged = above 10 µm
    assert all(p.rms_um < 0.15 * RES_UM for p in res.photos)
    for p in res.photos:
        for m in p.marks:
            assert m.flagged == (np.hypot(*m.residual_um) > 10.0)
    assert {(a, b) for a, b, _ in res.flagged} == {(p.photo, m.mark) for p in res.photos for m in p.marks if m.flagged}


def test_fiducial_from_a_clicked_mark_and_a_threshold(strip, tmp_path):
    """A template cut from scan 1001 around mark 2, clicked 1.3 px off: re-centred on its symmetry,
    it finds all marks within 0.3 px; a threshold of 0.01 µm flags marks, naming them."""
    truth = truth_fiducials(strip)
    x, y = truth[("1001", "2")]
    with open_raster(strip / "scans" / "1001.tif") as r:
        tpl = template_from_scan(r, x + 1.3, y - 0.9, 21, orientation="0")  # the mark and its ground
    res = measure_fiducials(FiducialRequest(strip / "project.toml", template=tpl, out_table=tmp_path / "f.csv",
                                            threshold_um=0.01, backend="numpy"))
    errs = [np.hypot(*(np.array([m.x_px, m.y_px]) - truth[(p.photo, m.mark)])) for p in res.photos for m in p.marks]
    assert max(errs) < 0.3, max(errs)
    assert res.flagged and all(r > 0.01 for _, _, r in res.flagged)


def test_missing_mark_names_photo_and_mark(strip, tmp_path):
    """Mark 6 painted over on scan 1003: an error naming photo 1003 and mark '6'; no table written."""
    proj = copy_project(strip, tmp_path / "p")
    truth = truth_fiducials(strip)
    from osgeo import gdal

    x, y = truth[("1003", "6")]
    path = str(tmp_path / "p" / "scans" / "1003.tif")
    ds = gdal.Open(path, gdal.GA_Update)
    band = ds.GetRasterBand(1)
    c0, r0 = int(x) - 15, int(y) - 15
    band.WriteArray(np.full((31, 31), 35, np.uint8), c0, r0)
    ds.BuildOverviews("AVERAGE", [2, 4])
    ds = None
    before = (tmp_path / "p" / "fiducials.csv").read_text()
    with pytest.raises(InputError, match=r"photo '1003'.*'6'"):
        measure_fiducials(FiducialRequest(proj, template="cross", mark_size_mm=MARK_MM, backend="numpy"))
    assert (tmp_path / "p" / "fiducials.csv").read_text() == before


@pytest.fixture(scope="module")
def measured(strip, tmp_path_factory):
    """The strip with its fiducials measured automatically and the image points cut down to the
    control points (what a person measured)."""
    d = tmp_path_factory.mktemp("measured") / "p"
    proj = copy_project(strip, d)
    measure_fiducials(FiducialRequest(proj, template="cross", mark_size_mm=MARK_MM))
    control = {r["point"] for r in rows(d / "control.csv")}
    pts = [r for r in rows(d / "image_points.csv") if r["point"] in control]
    with open(d / "image_points.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["photo", "point", "x", "y"])
        w.writeheader()
        w.writerows(pts)
    return proj, len(pts)


@pytest.mark.parametrize("backend", BACKENDS)
def test_tie_points_on_the_truth_and_well_spread(measured, tmp_path, backend):
    """Tie points: median error ≤ 0.3 px (the master's ray cast on dem.tif and projected into the
    others), every model with ≥ 6 points in all six von Gruber areas (2 × 3 cells of its overlap),
    triple points joining the models; the person's rows kept."""
    proj, n_control = measured
    out = tmp_path / "ip.csv"
    res = match_tie_points(TieRequest(proj, backend=backend, out_table=out))
    truth = Truth(proj.parent)
    errs = tie_errors(truth, res.points)
    assert len(errs) >= 15 and np.median(errs) <= 0.3 and np.percentile(errs, 90) < 1.0, np.percentile(errs, [50, 90])
    models = [("1001", "1002"), ("1002", "1003"), ("1003", "1004")]
    for a, b in models:
        on_both = [t for t in res.points if a in t.xy_px and b in t.xy_px]
        assert len(on_both) >= 6, (a, b)
        xy = np.array([t.xy_px[a] for t in on_both])
        mm = truth.models[a].fiducial_mm_from_measured(xy)
        # the overlap on photo a, from its footprint's truth: the true transfer of b's format corners
        others = np.array([t.xy_px[b] for t in on_both])
        assert len(others) == len(xy)
        lo, hi = mm.min(0), mm.max(0)
        span = hi - lo
        assert span[0] > 60 and span[1] > 150, (a, b, span)  # over the overlap (≈ 92 × 230 mm)
        cells = {(int(2 * (p[0] - lo[0]) / (span[0] + 1e-9)), int(3 * (p[1] - lo[1]) / (span[1] + 1e-9))) for p in mm}
        assert len({(min(c, 1), min(r, 2)) for c, r in cells}) == 6, (a, b)
    assert sum(1 for t in res.points if len(t.xy_px) == 3) >= 2 * (len(models) - 1)
    table = rows(out)
    assert sum(1 for r in table if r["source"] != "auto") == n_control
    assert sum(1 for r in table if r["source"] == "auto") == sum(len(t.xy_px) for t in res.points)
    ids = [t.point for t in res.points]
    assert len(set(ids)) == len(ids) and not set(ids) & {r["point"] for r in rows(proj.parent / "control.csv")}
    truth.close()


def test_a_second_run_replaces_the_automatic_rows(measured, tmp_path):
    proj, n_control = measured
    d = tmp_path / "p"
    shutil.copytree(proj.parent, d)
    first = match_tie_points(TieRequest(d / "project.toml", backend="numpy", per_model=9))
    n1 = len(rows(d / "image_points.csv"))
    second = match_tie_points(TieRequest(d / "project.toml", backend="numpy", per_model=9))
    assert len(rows(d / "image_points.csv")) == n1 == n_control + sum(len(t.xy_px) for t in second.points)
    assert min(first.per_model.values()) >= 9
    with pytest.raises(InputError, match="per_model"):
        match_tie_points(TieRequest(d / "project.toml", per_model=4))


def test_predict_from_ties_and_from_the_orientation(measured, tmp_path):
    """A control point clicked on 1002 is predicted on 1001 and 1003 from the tie points, and
    from a solution's orientation with the DEM; refined by LSM, both land within 0.3 px of the
    point's true transfer."""
    proj, _ = measured
    d = tmp_path / "p"
    shutil.copytree(proj.parent, d)
    match_tie_points(TieRequest(d / "project.toml", backend="numpy"))
    truth = Truth(d)
    tp = [r for r in rows(d / "truth_image_points_px.csv") if r["photo"] == "1002"]
    click = np.array([float(tp[0]["x"]) + 0.2, float(tp[0]["y"]) - 0.3])
    res = predict_point(PredictRequest(d / "project.toml", "1002", tuple(click), targets=["1001", "1003"]))
    assert res.predictions
    for p in res.predictions:
        expect = truth.transfer("1002", click, p.photo)[0]
        assert p.method == "ties" and p.refined_px is not None
        assert np.hypot(*(p.refined_px - expect)) < 0.3, (p.photo, p.refined_px - expect)
    from aerotri_core import run, write_outputs

    sol = run(d / "project.toml", method="bundle")
    write_outputs(sol, d / "out")
    res2 = predict_point(PredictRequest(d / "project.toml", "1002", tuple(click), targets=["1001", "1003"],
                                        solution_dir=d / "out", dem=d / "dem.tif"))
    for p in res2.predictions:
        expect = truth.transfer("1002", click, p.photo)[0]
        assert p.method == "orientation" and np.hypot(*(p.predicted_px - expect)) < 3.0
        assert np.hypot(*(p.refined_px - expect)) < 0.3
    truth.close()


def test_predict_two_models_away_goes_through_the_neighbours_match(measured, tmp_path):
    """Clicked on 1001, predicted on 1003 where the two share only three tie points on one side:
    the prediction goes through the match on 1002 (which shares the model's many points with both),
    not through an affine of three points extrapolated over relief; refined, within 0.3 px of the
    truth (a desktop session had 111 px through the three points, then a false match accepted)."""
    proj, _ = measured
    d = tmp_path / "p"
    shutil.copytree(proj.parent, d)
    match_tie_points(TieRequest(d / "project.toml", backend="numpy"))
    truth = Truth(d)
    tp = rows(d / "truth_image_points_px.csv")
    seen: dict[str, dict[str, np.ndarray]] = {}
    for r in tp:
        seen.setdefault(r["point"], {})[r["photo"]] = np.array([float(r["x"]), float(r["y"])])
    table = rows(d / "image_points.csv")
    on = {ph: {r["point"] for r in table if r["photo"] == ph} for ph in ("1001", "1002", "1003")}
    # the click: a control point on the three photos, its rows out of the table
    point = next(p for p, v in seen.items() if {"1001", "1002", "1003"} <= set(v) and p in on["1001"])
    click = seen[point]["1001"]
    triple = sorted((on["1001"] & on["1003"]) - {point},
                    key=lambda q: -float(np.hypot(*(truth_xy(table, q, "1001") - click))))
    assert len(triple) >= 3
    drop = set(triple[3:]) | {point}  # 1001 and 1003 keep three common points, the ones farthest from the click
    keep = [r for r in table if not (r["point"] in drop and r["photo"] == "1003") and r["point"] != point]
    with open(d / "image_points.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(table[0].keys()))
        w.writeheader()
        w.writerows(keep)
    assert sum(1 for r in keep if r["photo"] == "1003" and r["point"] in on["1002"]) >= 6
    direct = predict_point(PredictRequest(d / "project.toml", "1001", tuple(click), targets=["1003"])).predictions[0]
    # the case is the hard one: straight from the clicked photo through the three points, far off
    assert direct.via == "1001" and np.hypot(*(direct.predicted_px - truth.transfer("1001", click, "1003")[0])) > 5
    res = predict_point(PredictRequest(d / "project.toml", "1001", tuple(click), targets=["1003", "1002"]))
    by = {p.photo: p for p in res.predictions}
    assert by["1002"].via == "1001" and by["1003"].via == "1002"
    for ph in ("1002", "1003"):
        expect = truth.transfer("1001", click, ph)[0]
        assert by[ph].refined_px is not None, ph
        assert np.hypot(*(by[ph].refined_px - expect)) < 0.3, (ph, by[ph].refined_px - expect)
    truth.close()


def truth_xy(table, point, photo):
    r = next(r for r in table if r["point"] == point and r["photo"] == photo)
    return np.array([float(r["x"]), float(r["y"])])


def test_cli_measure(strip, tmp_path):
    d = tmp_path / "p"
    shutil.copytree(strip, d)
    env_cmd = [sys.executable, "-m", "aerotri_core", "measure"]
    r = subprocess.run(env_cmd + ["fiducials", str(d / "project.toml"), "--mark-size-mm", str(MARK_MM),
                                  "--template", "cross", "--threshold-um", "10"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stderr and len(rows(d / "fiducials.csv")) == 32
    r = subprocess.run(env_cmd + ["ties", str(d / "project.toml"), "--per-model", "6", "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert any(row.get("source") == "auto" for row in rows(d / "image_points.csv"))
    r = subprocess.run(env_cmd + ["fiducials", str(d / "project.toml"), "--template", "star"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().count("\n") == 0 and "star" in r.stderr
    assert "Traceback" not in r.stderr
    r = subprocess.run(env_cmd + ["ties", str(d / "missing.toml")], capture_output=True, text=True)
    assert r.returncode == 2 and "not found" in r.stderr
    r = subprocess.run(env_cmd + ["fiducials", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--threshold-um" in r.stdout and "--template" in r.stdout
