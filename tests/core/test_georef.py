"""Control from a modern orthophoto and a DEM (issue 24): photos without a surveyed point.

The block: five rendered film scans (200 µm at 1:5000: a ground pixel of 1 m, the reference's),
no control at all, six check points; its "modern" reference made by ``simulation.reference``
(another radiometry, a quarter of the block's ground changed, 1 m, a registration error of a
few decimetres), a DEM on a 30 m grid with 1 m errors, and a flight index whose centres are off
by 150–400 m. Judged against the truth of the render and of the reference (its change mask, its
registration error), and against the same block georeferenced with control at true positions on
unchanged ground that carries the reference's and the DEM's errors.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core import read_project, run  # noqa: E402
from aerotri_core.cli import main as cli_main  # noqa: E402
from aerotri_core.errors import InputError, SolutionError  # noqa: E402
from aerotri_core.geometry.frames import LocalFrame, project_origin  # noqa: E402
from aerotri_core.georef import ControlRequest, control_from_reference, read_auto_control  # noqa: E402
from aerotri_core.imaging.forward import image_model  # noqa: E402
from aerotri_core.imaging.photo import OrientedPhoto, PhotoGeometry  # noqa: E402
from aerotri_core.imaging.refine import InteriorOrientation  # noqa: E402
from aerotri_core.imaging.surface import DemSurface  # noqa: E402
from aerotri_core.raster import open_raster  # noqa: E402
from aerotri_core.simulation.reference import (  # noqa: E402
    ReferenceOptions,
    make_reference,
    registration_error,
    use_flight_index,
)
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

SIM = SimOptions(n_photos=5, noise_um=3.0, seed=11, control="none", n_check=6, scale=5000.0)
RENDER = RenderOptions(scan_resolution_um=200.0)
REFERENCE = ReferenceOptions()  # 1 m, 25 % changed, shift (0.3, −0.2) + 0.15 m, DEM 30 m ± 1 m, 150–400 m
REF_SIGMA_M, DEM_SIGMA_M = 0.3, 1.0  # what the user states about them


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """The rendered block, its reference, DEM and flight index (nothing measured yet)."""
    out = tmp_path_factory.mktemp("georef") / "block"
    sim, res = simulate_rendered(SIM, RENDER, out)
    made = make_reference(out, REFERENCE)
    use_flight_index(res.project_path, made.flight_index_path)
    return out, made


def copy_scene(scene, tmp_path: Path) -> Path:
    src, _ = scene
    dst = tmp_path / "block"
    shutil.copytree(src, dst)
    return dst


@pytest.fixture(scope="module")
def measured(scene, tmp_path_factory):
    """``aerotri measure control`` on a copy of the block, then ``aerotri run --method bundle``."""
    src, _ = scene
    out = tmp_path_factory.mktemp("measured") / "block"
    shutil.copytree(src, out)
    before = {name: (out / name).read_text(encoding="utf-8") for name in ("control.csv", "image_points.csv")}
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = cli_main(["measure", "control", str(out / "project.toml"), "--reference", str(out / "reference.tif"),
                         "--dem", str(out / "reference_dem.tif"), "--reference-sigma-m", str(REF_SIGMA_M),
                         "--dem-sigma-m", str(DEM_SIGMA_M)])
    assert code == 0, err.getvalue()
    with contextlib.redirect_stderr(io.StringIO()):
        assert cli_main(["run", str(out / "project.toml"), "--method", "bundle", "--out", str(out / "run")]) == 0
    return out, before, err.getvalue()


def truth_geometries(folder: Path) -> tuple[dict[str, PhotoGeometry], LocalFrame]:
    """The true image chain of every photo: its true orientation and its scan's exact interior
    orientation (truth_scans.csv), in the frame the truth's angles refer to."""
    project = read_project(folder / "project.toml")
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    scans = {r["photo"]: r for r in rows(folder / "truth_scans.csv")}
    out = {}
    for r in rows(folder / "truth_photos.csv"):
        s = scans[r["photo"]]
        a = np.array([[float(s["a11"]), float(s["a12"])], [float(s["a21"]), float(s["a22"])]])
        t = np.array([float(s["tx"]), float(s["ty"])])
        ai = np.linalg.inv(a)
        b = -ai @ t
        io_ = InteriorOrientation(r["photo"], "affine", np.array([ai[0, 0], ai[0, 1], b[0], ai[1, 0], ai[1, 1], b[1]]),
                                  np.zeros(2), 1.0, [], np.zeros((0, 2)), 0.0)
        enh = np.array([float(r["E"]), float(r["N"]), float(r["H"])])
        ang = np.radians([float(r["omega_deg"]), float(r["phi_deg"]), float(r["kappa_deg"])])
        out[r["photo"]] = PhotoGeometry(OrientedPhoto(r["photo"], frame.local_from_crs(enh[None])[0], ang, enh),
                                        image_model(project, r["photo"], io_))
    return out, frame


def changed_at(folder: Path, enh: np.ndarray) -> np.ndarray:
    with open_raster(folder / "reference_changed.tif") as m:
        g = m.grid()
        out = []
        for e, n in enh[:, :2]:
            c, r = g.pixel_of(e, n)
            out.append(bool(m.read(int(c), int(r), 1, 1)[0][0, 0, 0]))
    return np.array(out)


# ---------------------------------------------------------------- the scene is what the issue asks for


def test_the_reference_is_another_picture_of_changed_ground(scene):
    """A fifth or more of the block changed, 1 m pixels, a registration error of a few decimetres, a
    30 m DEM with about 1 m of error, centres 150–400 m off: the generator's own truth checked."""
    out, made = scene
    assert made.changed_fraction >= 0.2
    with open_raster(made.reference_path) as ref:
        assert ref.grid().gsd_m == 1.0 and "UTM zone 16N" in ref.wkt
    report = json.loads(made.report_path.read_text())
    assert 0.2 <= report["registration_error_m"]["rms"] <= 0.6
    with open_raster(made.dem_path) as d:
        assert d.grid().gsd_m == 30.0
    truth = DemSurface(out / "dem.tif", "EPSG:32616")
    coarse = DemSurface(made.dem_path, "EPSG:32616")
    e, n = np.meshgrid(np.linspace(499700, 501500, 40), np.linspace(4427500, 4428000, 20))
    d = coarse.heights(e.ravel(), n.ravel()) - truth.heights(e.ravel(), n.ravel())
    assert 0.6 <= float(np.sqrt(np.nanmean(d**2))) <= 1.3
    tp = {r["photo"]: r for r in rows(out / "truth_photos.csv")}
    off = [math.hypot(float(r["E"]) - float(tp[r["photo"]]["E"]), float(r["N"]) - float(tp[r["photo"]]["N"]))
           for r in rows(made.flight_index_path)]
    assert min(off) >= 150 and max(off) <= 400
    # another radiometry: on unchanged ground the reference is not the truth's grey values
    with open_raster(out / "truth_ortho.tif") as t, open_raster(made.reference_path) as ref:
        g, tg = ref.grid(), t.grid()
        c, r = g.pixel_of(500500.0, 4427750.0)
        a = ref.read(int(c), int(r), 200, 200)[0][0].astype(float)
        tc, tr = tg.pixel_of(500500.0, 4427750.0)
        b = t.read(int(tc), int(tr), 400, 400)[0][0].astype(float).reshape(200, 2, 200, 2).mean(axis=(1, 3))
    assert abs(a.mean() - b.mean()) > 10 or abs(a.std() / b.std() - 1) > 0.1


# ---------------------------------------------------------------- the Must show


def test_without_control_the_block_is_georeferenced_from_the_reference(measured, scene):
    """Must show: check-point RMSE per axis within 1.5× of the block on ideal control (true positions
    on unchanged ground, with the reference's and the DEM's errors), planimetric RMSE ≤ 1 reference
    pixel, ≥ 10 kept per photo, ≤ 2 % of the kept on changed ground, every centre within 3 m."""
    out, _, stderr = measured
    report = json.loads((out / "run" / "report.json").read_text())
    check = report["check_points"]
    assert check["n"] == 6
    auto = read_auto_control(out / "project.toml")
    kept = [p for p in auto if p.use]
    # ≥ 10 kept per photo
    per_photo = {p: 0 for p in SIM_PHOTOS}
    for p in kept:
        for photo, o in p.observations.items():
            per_photo[photo] += int(o.use)
    assert min(per_photo.values()) >= 10, per_photo
    # ≤ 2 % on changed ground
    on_changed = changed_at(out, np.array([p.enh for p in kept]))
    assert on_changed.mean() <= 0.02, (on_changed.sum(), len(kept))
    # the centres within 3 m of the truth
    truth = {r["photo"]: np.array([float(r["E"]), float(r["N"]), float(r["H"])])
             for r in rows(out / "truth_photos.csv")}
    for r in rows(out / "run" / "photos.csv"):
        err = np.linalg.norm(np.array([float(r["E"]), float(r["N"]), float(r["H"])]) - truth[r["photo"]])
        assert err <= 3.0, (r["photo"], err)
    # planimetric RMSE ≤ 1 reference pixel (1 m)
    assert math.hypot(check["rmse_E"], check["rmse_N"]) <= 1.0
    # within 1.5× per axis of the same block on ideal control
    ideal = ideal_control_run(out, [p for p, c in zip(kept, on_changed) if not c])
    for axis in ("rmse_E", "rmse_N", "rmse_H"):
        assert check[axis] <= 1.5 * ideal[axis], (axis, check[axis], ideal[axis])
    # the summary per photo on stderr: found, kept, rejected
    for photo in SIM_PHOTOS:
        assert f"photo {photo}: " in stderr and " kept, " in stderr
    print(f"auto: E {check['rmse_E']:.3f} N {check['rmse_N']:.3f} H {check['rmse_H']:.3f}; ideal: "
          f"E {ideal['rmse_E']:.3f} N {ideal['rmse_N']:.3f} H {ideal['rmse_H']:.3f}; kept {len(kept)}, on changed "
          f"{int(on_changed.sum())}; per photo {per_photo}")


SIM_PHOTOS = ["1001", "1002", "1003", "1004", "1005"]
TIE_COPIED = "12"  # a tie point of the simulation (on three photos)


def ideal_control_run(out: Path, points) -> dict:
    """The same block, its control at the same places but taken at the true ground points under the
    reference's pixels (the reference's registration error and the DEM's error kept; exact image
    positions), solved by the bundle: its check-point statistics."""
    dst = out.parent / "ideal"
    if dst.exists():
        shutil.rmtree(dst)
    shutil.copytree(out, dst, ignore=shutil.ignore_patterns("run", "scans", "*.tif"))
    geoms, frame = truth_geometries(dst)
    true_dem = DemSurface(out / "dem.tif", "EPSG:32616")
    ref_dem = DemSurface(out / "reference_dem.tif", "EPSG:32616")
    seed = json.loads((out / "render.json").read_text())["seed"]
    ctrl = [r for r in rows(out / "control.csv") if r.get("source") != "auto"]
    image = [r for r in rows(out / "image_points.csv") if r.get("source") != "auto"]
    for p in points:
        de, dn = registration_error(p.enh[0], p.enh[1], REFERENCE, seed)
        e_t, n_t = p.enh[0] - de[0], p.enh[1] - dn[0]
        h_t = float(true_dem.heights(np.array([e_t]), np.array([n_t]))[0])
        h_ref = float(ref_dem.heights(np.array([p.enh[0]]), np.array([p.enh[1]]))[0])
        ctrl.append({"point": p.point, "E": repr(p.enh[0]), "N": repr(p.enh[1]), "H": repr(h_ref), "type": "XYZ",
                     "sigma_E": repr(p.sigma_m[0]), "sigma_N": repr(p.sigma_m[1]), "sigma_H": repr(p.sigma_m[2])})
        local = frame.local_from_crs(np.array([[e_t, n_t, h_t]]))
        for photo, o in p.observations.items():
            if o.use:
                xy, _ = geoms[photo].measured_from_local(local)
                image.append({"photo": photo, "point": p.point, "x": repr(float(xy[0, 0])), "y": repr(float(xy[0, 1]))})
    for name, table in (("control.csv", ctrl), ("image_points.csv", image)):
        cols = list(dict.fromkeys(k for r in table for k in r))
        with open(dst / name, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, cols)
            w.writeheader()
            w.writerows(table)
    return run(dst / "project.toml", method="bundle").report["check_points"]


def test_the_tables_keep_every_other_row_and_say_why_points_were_rejected(measured):
    out, before, _ = measured
    after_ctrl = (out / "control.csv").read_text(encoding="utf-8").splitlines()
    after_img = (out / "image_points.csv").read_text(encoding="utf-8").splitlines()
    header = after_ctrl[0].split(",")
    assert header[:5] == ["point", "E", "N", "H", "type"]
    assert {"sigma_E", "sigma_N", "sigma_H", "source", "use", "reason"} <= set(header)
    # the rows that were there (the check points; the ties and their measurements) are there, cell for cell
    for name, lines in (("control.csv", after_ctrl), ("image_points.csv", after_img)):
        old = before[name].splitlines()
        n_old = len(old[0].split(","))
        for a, b in zip(old[1:], lines[1:len(old)]):
            assert b.split(",")[:n_old] == a.split(",")
            assert all(c == "" for c in b.split(",")[n_old:])
    auto = [r for r in rows(out / "control.csv") if r["source"] == "auto"]
    assert auto and all(r["type"] == "XYZ" and float(r["sigma_E"]) >= REF_SIGMA_M and float(r["sigma_H"]) >= 1.0
                        for r in auto)
    rejected = [r for r in auto if r["use"] == "0"]
    assert rejected and all(r["reason"] for r in rejected)
    assert all(r["reason"] == "" for r in auto if r["use"] == "1")
    ids = {r["point"] for r in auto}
    img = [r for r in rows(out / "image_points.csv") if r["point"] in ids]
    assert img and all(r["source"] == "auto" for r in img)
    used = {r["point"] for r in auto if r["use"] == "1"}
    assert {r["point"] for r in img if r["use"] == "1"} == used
    # a person's rows are read as they were; the automatic rows switched off are not read
    project = read_project(out / "project.toml")
    assert set(project.control.point.tolist()) == used | {r["point"] for r in rows(out / "control.csv")
                                                           if r["type"] == "CHECK"}


def test_a_second_run_replaces_its_own_rows_only(measured, tmp_path):
    """Run again on its own output: the automatic rows are replaced (no duplicates), the others kept."""
    out, _, _ = measured
    dst = tmp_path / "again"
    shutil.copytree(out, dst, ignore=shutil.ignore_patterns("run"))
    # a person's control row and a tie point of `measure ties` (source = auto, not control) must survive
    with open(dst / "control.csv", "a", encoding="utf-8") as f:
        f.write("P1,500400.0,4427700.0,221.0,CHECK,,,,manual,,\n")
    tie = [r for r in rows(dst / "image_points.csv") if r["point"] == "T900" or r["point"] == TIE_COPIED]
    with open(dst / "image_points.csv", "a", encoding="utf-8") as f:
        for r in tie:  # a second id for a tie point of the simulation, as measure ties would write it
            f.write(f"{r['photo']},T900,{r['x']},{r['y']},auto,\n")
    first = {r["point"] for r in rows(out / "control.csv") if r["source"] == "auto"}
    res = control_from_reference(ControlRequest(dst / "project.toml", dst / "reference.tif",
                                                dst / "reference_dem.tif", reference_sigma_m=REF_SIGMA_M,
                                                dem_sigma_m=DEM_SIGMA_M, max_rounds=1))
    ctrl = rows(dst / "control.csv")
    assert [r["point"] for r in ctrl].count("P1") == 1
    auto = [r["point"] for r in ctrl if r["source"] == "auto"]
    assert len(auto) == len(set(auto)) == len(res.points) and first
    img = rows(dst / "image_points.csv")
    assert sum(1 for r in img if r["point"] == "T900") == len(tie) >= 2
    pairs = [(r["photo"], r["point"]) for r in img]
    assert len(pairs) == len(set(pairs))


# ---------------------------------------------------------------- clear errors


def _request(folder: Path, **kw) -> ControlRequest:
    base = dict(reference=folder / "reference.tif", dem=folder / "reference_dem.tif", reference_sigma_m=REF_SIGMA_M,
                dem_sigma_m=DEM_SIGMA_M)
    base.update(kw)
    return ControlRequest(folder / "project.toml", **base)


def _copy_raster(src: Path, dst: Path, crop=None, wkt: str | None = None, fill=None) -> None:
    from osgeo import gdal

    ds = gdal.Open(str(src))
    opts = gdal.TranslateOptions(format="GTiff", srcWin=crop) if crop else gdal.TranslateOptions(format="GTiff")
    gdal.Translate(str(dst), ds, options=opts)
    ds = None
    out = gdal.Open(str(dst), gdal.GA_Update)
    if wkt is not None:
        out.SetProjection(wkt)
    if fill is not None:
        fill(out)
    out = None


def test_a_reference_without_crs_is_refused(scene, tmp_path):
    folder = copy_scene(scene, tmp_path)
    _copy_raster(folder / "reference.tif", folder / "nocrs.tif", wkt="")
    with pytest.raises(InputError, match="nocrs.tif has no CRS"):
        control_from_reference(_request(folder, reference=folder / "nocrs.tif"))


def test_a_reference_or_dem_that_does_not_cover_the_block_is_refused(scene, tmp_path):
    folder = copy_scene(scene, tmp_path)
    with open_raster(folder / "reference.tif") as r:
        w, h = r.width, r.height
    _copy_raster(folder / "reference.tif", folder / "half.tif", crop=(0, 0, w // 2, h))
    with pytest.raises(InputError, match=r"the reference .*half.tif does not cover the block: photo\(s\) .*1005"):
        control_from_reference(_request(folder, reference=folder / "half.tif"))
    with open_raster(folder / "reference_dem.tif") as r:
        w, h = r.width, r.height
    _copy_raster(folder / "reference_dem.tif", folder / "dem_half.tif", crop=(w // 2, 0, w - w // 2, h))
    with pytest.raises(InputError, match=r"the DEM .*dem_half.tif does not cover the block: photo\(s\) 1001"):
        control_from_reference(_request(folder, dem=folder / "dem_half.tif"))
    # nothing was written
    assert "auto" not in (folder / "control.csv").read_text()


def test_a_project_without_approximate_positions_is_refused(scene, tmp_path):
    folder = copy_scene(scene, tmp_path)
    text = (folder / "project.toml").read_text()
    (folder / "project.toml").write_text("\n".join(ln for ln in text.splitlines() if "flight_index" not in ln))
    with pytest.raises(InputError, match=r"no approximate position for photo\(s\) 1001, 1002, 1003, 1004, 1005"):
        control_from_reference(_request(folder))


def test_bad_options_are_named(scene, tmp_path):
    folder = copy_scene(scene, tmp_path)
    for kw, text in ((dict(per_photo=2), "per_photo must be a whole number ≥ 4"),
                     (dict(reference_sigma_m=-1.0), "reference_sigma must be a positive number"),
                     (dict(dem_sigma_m=float("nan")), "dem_sigma must be a positive number"),
                     (dict(template_px=40), "template_px must be odd")):
        with pytest.raises(InputError, match=text):
            control_from_reference(_request(folder, **kw))


def test_a_photo_over_new_ground_is_named(scene, tmp_path):
    """The reference shows other ground all over photo 1005's footprint: too few matches there."""
    folder = copy_scene(scene, tmp_path)
    tp = {r["photo"]: r for r in rows(folder / "truth_photos.csv")}
    e5 = float(tp["1005"]["E"])
    n5 = float(tp["1005"]["N"])

    def noise(ds):
        gt = ds.GetGeoTransform()
        c0 = int((e5 - 700 - gt[0]) / gt[1])
        r0 = int((gt[3] - (n5 + 700)) / -gt[5])
        band = ds.GetRasterBand(1)
        w = min(1400, ds.RasterXSize - c0)
        h = min(1400, ds.RasterYSize - r0)
        band.WriteArray(np.random.default_rng(3).integers(60, 200, (h, w)).astype(np.uint8), c0, r0)

    _copy_raster(folder / "reference.tif", folder / "over.tif", fill=noise)
    # the strip's last three photos only (a shorter run; the other photos' rows are ignored)
    text = (folder / "project.toml").read_text()
    (folder / "project.toml").write_text(text.replace('photos = ["1001", "1002", "1003", "1004", "1005"]',
                                                      'photos = ["1003", "1004", "1005"]'))
    with pytest.raises(SolutionError, match=r"too few control points from the reference to georeference photo\(s\) "
                                            r".*1005 \(\d+ kept of \d+ found\)"):
        control_from_reference(_request(folder, reference=folder / "over.tif", max_rounds=1, backend="numpy"))
    assert "auto" not in (folder / "control.csv").read_text()


def test_cancel_writes_nothing(scene, tmp_path):
    from aerotri_core.errors import Cancelled

    folder = copy_scene(scene, tmp_path)
    calls = []

    def cancel() -> bool:
        calls.append(1)
        return len(calls) > 3

    with pytest.raises(Cancelled):
        control_from_reference(_request(folder, cancel=cancel))
    assert "auto" not in (folder / "control.csv").read_text()


@pytest.mark.slow
def test_the_same_at_1_10000_with_100_um_scans(tmp_path):
    """A bigger block of the same kind: 100 µm scans at 1:10 000 (the same 1 m ground pixel, four
    times the pixels), another seed."""
    out = tmp_path / "big"
    sim, res = simulate_rendered(SimOptions(n_photos=5, noise_um=3.0, seed=7, control="none", n_check=6),
                                 RenderOptions(scan_resolution_um=100.0), out)
    made = make_reference(out, REFERENCE)
    use_flight_index(res.project_path, made.flight_index_path)
    result = control_from_reference(_request(out))
    assert min(s.kept for s in result.per_photo.values()) >= 10, result.per_photo
    kept = result.kept
    assert changed_at(out, np.array([p.enh for p in kept])).mean() <= 0.02
    sol = run(out / "project.toml", method="bundle")
    check = sol.report["check_points"]
    assert math.hypot(check["rmse_E"], check["rmse_N"]) <= 1.0
    truth = {r["photo"]: np.array([float(r["E"]), float(r["N"]), float(r["H"])])
             for r in rows(out / "truth_photos.csv")}
    worst = max(np.linalg.norm(np.array([r["E"], r["N"], r["H"]]) - truth[r["photo"]]) for r in sol.photos)
    assert worst <= 3.0
    print(f"1:10 000: E {check['rmse_E']:.3f} N {check['rmse_N']:.3f} H {check['rmse_H']:.3f}; kept {len(kept)}; per "
          f"photo {[s.kept for s in result.per_photo.values()]}; centres within {worst:.2f} m")
