"""``aerotri new`` / ``project.new.new_project``: a project from a folder of scans (issue 27, 5)."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib

from aerotri_core.errors import InputError
from aerotri_core.measure.scans import read_scan_project
from aerotri_core.project.new import Certificate, NewProjectRequest, new_project, split_strips
from aerotri_core.project.table_preview import read_distortion_table, read_fiducials_mm

REPO = Path(__file__).resolve().parents[2]
FIDUCIALS = {"1": (-113.0, 0.0), "2": (113.0, 0.0), "3": (0.0, 113.0), "4": (0.0, -113.0)}


def _scans(folder: Path, names) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for n in names:
        (folder / n).write_bytes(b"")  # the files only: new reads no pixels
    return folder


def _csv(path: Path, header, rows) -> Path:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


def _req(tmp_path, **kw) -> NewProjectRequest:
    args = {"project": tmp_path / "project.toml", "scans": str(tmp_path / "scans" / "*.tif"), "crs": "EPSG:32616",
            "camera": Certificate(152.0, FIDUCIALS), "flying_height_m": 1800.0, "ground_height_m": 200.0}
    args.update(kw)
    return NewProjectRequest(**args)


def test_photo_ids_from_file_names_one_strip_in_natural_order(tmp_path):
    _scans(tmp_path / "scans", ["1002.tif", "998.tif", "1010.tif", "notes.txt"])
    res = new_project(_req(tmp_path, camera=Certificate(152.5, FIDUCIALS, (0.01, -0.02), [0.0, 50.0, 100.0],
                                                        [0.0, 2.5, -1.0])))
    assert res.photos == ["998", "1002", "1010"]
    doc = tomllib.loads((tmp_path / "project.toml").read_text(encoding="utf-8"))
    assert doc["strip"]["photos"] == ["998", "1002", "1010"]
    assert (doc["strip"]["flying_height_m"], doc["strip"]["ground_height_m"]) == (1800.0, 200.0)
    assert doc["photos"]["images"] == "scans/{photo}.tif"
    cam = doc["camera"]
    assert cam["focal_length_mm"] == 152.5 and cam["principal_point_mm"] == [0.01, -0.02]
    assert cam["radial_distortion_radius_mm"] == [0.0, 50.0, 100.0] and cam["radial_distortion_um"] == [0.0, 2.5, -1.0]
    assert cam["fiducials_mm"] == {k: list(v) for k, v in FIDUCIALS.items()}
    assert doc["measurements"] == {"image_points": "image_points.csv", "fiducial_marks": "fiducials.csv"}
    assert doc["control"] == {"file": "control.csv"}
    assert [p.name for p in res.written] == ["project.toml"]
    # the measuring reads it as it is: no table exists yet
    scans = read_scan_project(tmp_path / "project.toml")
    assert scans.photos == res.photos and scans.image_path("1002") == tmp_path / "scans" / "1002.tif"
    assert not scans.image_points_path.exists() and not scans.fiducials_path.exists()


def test_a_folder_of_scans_works_as_well_as_a_pattern(tmp_path):
    _scans(tmp_path / "film" / "roll7", ["a2.tiff", "a1.tiff"])
    res = new_project(_req(tmp_path, project=tmp_path / "p" / "project.toml", scans=tmp_path / "film" / "roll7"))
    assert res.photos == ["a1", "a2"]
    doc = tomllib.loads(res.project_path.read_text(encoding="utf-8"))
    assert doc["photos"]["images"] == "../film/roll7/{photo}.tiff"


def test_two_flight_lines_from_the_index_and_its_photos_file(tmp_path):
    """A block flown back and forth: the index in flight order gives two strips, and photos.csv
    carries each centre with the index's sigma."""
    names = [f"{100 + i}" for i in range(8)]
    _scans(tmp_path / "scans", [n + ".tif" for n in names])
    centres = [(1000.0 * i, 0.0) for i in range(4)] + [(3000.0 - 1000.0 * i, 1500.0) for i in range(4)]
    index = _csv(tmp_path / "index.csv", ["photo", "E", "N", "H"],
                 [[n, 500000 + e, 4400000 + nn, 1850.0 + k] for k, (n, (e, nn)) in enumerate(zip(names, centres))])
    res = new_project(_req(tmp_path, flying_height_m=None, flight_index=index, index_sigma_xy_m=40.0,
                           index_sigma_h_m=25.0, method="bundle"))
    assert res.strips == [("S1", names[:4]), ("S2", names[4:])]
    doc = tomllib.loads((tmp_path / "project.toml").read_text(encoding="utf-8"))
    assert [s["photos"] for s in doc["strips"]] == [names[:4], names[4:]]
    assert doc["strips"][0]["flying_height_m"] == pytest.approx(1853.5)  # the mean H of the index
    assert doc["measurements"]["photos"] == "photos.csv" and doc["project"]["method"] == "bundle"
    with open(tmp_path / "photos.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert [r["photo"] for r in rows] == names
    assert float(rows[5]["E"]) == 502000.0 and float(rows[5]["H"]) == 1855.0
    assert {(r["sigma_xy_m"], r["sigma_h_m"]) for r in rows} == {("40.0", "25.0")}
    scans = read_scan_project(tmp_path / "project.toml")  # the photos file read as GNSS positions
    assert scans.photo_enh["105"] == pytest.approx([502000.0, 4401500.0, 1855.0])


def test_strips_by_the_index_strip_column_and_by_turns():
    assert split_strips(list("abcdef"), [(0, 0), (1, 0), (2, 0), (2.5, 1), (3, 2), (3.5, 3)], 45.0) == \
        [["a", "b", "c"], ["d", "e", "f"]]  # a turn of 63°, steps of equal length
    assert split_strips(list("abc"), [(0, 0), (1, 0), (2, 0)], 45.0) == [["a", "b", "c"]]


def test_the_index_strip_column_decides(tmp_path):
    names = ["1", "2", "3", "4"]
    _scans(tmp_path / "scans", [n + ".tif" for n in names])
    index = _csv(tmp_path / "index.csv", ["photo", "E", "N", "strip"],
                 [["1", 0, 0, "north"], ["2", 10, 0, "north"], ["3", 20, 0, "south"], ["4", 30, 0, "south"]])
    res = new_project(_req(tmp_path, flight_index=index))
    assert res.strips == [("north", ["1", "2"]), ("south", ["3", "4"])]


@pytest.mark.parametrize("case, match", [
    ("nothing", "matches no scan"),
    ("two_folders", "one folder"),
    ("two_extensions", "one extension"),
    ("index_misses", "no centre for scan"),
    ("no_height", "flying height is needed"),
    ("exists", "exists"),
    ("one_mark", "at least 2 marks"),
    ("bad_crs", "not a CRS"),
])
def test_errors_name_what_is_wrong_and_write_nothing(tmp_path, case, match):
    _scans(tmp_path / "scans", ["1.tif", "2.tif"])
    kw: dict = {}
    if case == "nothing":
        kw["scans"] = str(tmp_path / "scans" / "*.jpg")
    elif case == "two_folders":
        _scans(tmp_path / "other", ["3.tif"])
        kw["scans"] = [tmp_path / "scans" / "1.tif", tmp_path / "other" / "3.tif"]
    elif case == "two_extensions":
        _scans(tmp_path / "scans", ["3.png"])
        kw["scans"] = tmp_path / "scans"
    elif case == "index_misses":
        kw["flight_index"] = _csv(tmp_path / "index.csv", ["photo", "E", "N"], [["1", 0, 0]])
    elif case == "no_height":
        kw["flying_height_m"] = None
    elif case == "exists":
        (tmp_path / "project.toml").write_text("keep", encoding="utf-8")
    elif case == "one_mark":
        kw["camera"] = Certificate(152.0, {"1": (0.0, 0.0)})
    elif case == "bad_crs":
        kw["crs"] = "EPSG:999999"
    before = sorted(p.name for p in tmp_path.iterdir())
    with pytest.raises(InputError, match=match):
        new_project(_req(tmp_path, **kw))
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    if case == "exists":
        assert (tmp_path / "project.toml").read_text(encoding="utf-8") == "keep"


def test_the_certificate_tables(tmp_path):
    fid = _csv(tmp_path / "fid.csv", ["mark", "x_mm", "y_mm"], [["1", -113.0, 0.0], ["2", 113.0, 0.0]])
    assert read_fiducials_mm(fid) == {"1": [-113.0, 0.0], "2": [113.0, 0.0]}
    dist = _csv(tmp_path / "d.csv", ["radius_mm", "distortion_um"], [[0, 0], [20, 1.5], [40, 2.0]])
    assert read_distortion_table(dist) == ([0.0, 20.0, 40.0], [0.0, 1.5, 2.0])
    bad = _csv(tmp_path / "bad.csv", ["radius_mm", "distortion_um"], [[0, 0], [20, 1.5], [10, 2.0]])
    with pytest.raises(InputError, match=r"bad.csv, line 4: the radii must increase"):
        read_distortion_table(bad)


def _run(*args, cwd):
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin", "PROJ_DATA": "/usr/share/proj"}
    return subprocess.run([sys.executable, "-m", "aerotri_core", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_cli_new_from_rendered_scans_then_measure_fiducials(tmp_path):
    """The whole start of an archive's project on the command line: scans only (no table), the
    certificate's fields, a flight index of centres read to ±30 m → new → measure fiducials finds
    every mark within 0.3 px of the rendered truth."""
    pytest.importorskip("osgeo.gdal", reason="rendering and measuring scans need GDAL (osgeo)")
    sim = tmp_path / "sim"
    proc = _run("simulate", "--out", str(sim), "--photos", "3", "--seed", "5", "--render",
                "--scan-resolution-um", "400", "--scan-orientations", "0,90m,180", cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    work = tmp_path / "archive"
    shutil.copytree(sim / "scans", work / "scans")
    doc = tomllib.loads((sim / "project.toml").read_text(encoding="utf-8"))
    cam = doc["camera"]
    _csv(work / "fiducials_mm.csv", ["mark", "x_mm", "y_mm"], [[k, *v] for k, v in cam["fiducials_mm"].items()])
    _csv(work / "distortion.csv", ["radius_mm", "distortion_um"],
         zip(cam["radial_distortion_radius_mm"], cam["radial_distortion_um"]))
    rng = np.random.default_rng(1)
    with open(sim / "truth_photos.csv", newline="", encoding="utf-8") as f:
        truth = list(csv.DictReader(f))
    _csv(work / "index.csv", ["photo", "E", "N", "H"],
         [[r["photo"], float(r["E"]) + rng.normal(0, 30), float(r["N"]) + rng.normal(0, 30), round(float(r["H"]))]
          for r in truth])
    proc = _run("new", "project.toml", "--scans", "scans/*.tif", "--crs", doc["project"]["crs"],
                "--focal-length-mm", str(cam["focal_length_mm"]), "--principal-point-mm",
                ",".join(map(str, cam["principal_point_mm"])), "--fiducials-mm", "fiducials_mm.csv",
                "--distortion", "distortion.csv", "--flight-index", "index.csv", "--ground-height-m", "220",
                cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert "3 photos in 1 strip(s)" in proc.stderr
    again = _run("new", "project.toml", "--scans", "scans/*.tif", "--crs", "EPSG:32616", "--focal-length-mm", "152",
                 "--fiducials-mm", "fiducials_mm.csv", "--flying-height-m", "1800", cwd=work)
    assert again.returncode == 2 and "exists" in again.stderr and "Traceback" not in again.stderr
    made = tomllib.loads((work / "project.toml").read_text(encoding="utf-8"))
    assert made["camera"]["radial_distortion_um"] == cam["radial_distortion_um"]
    assert made["strip"]["photos"] == doc["strip"]["photos"]
    proc = _run("measure", "fiducials", "project.toml", "--mark-size-mm", "6.4", "--quiet", cwd=work)
    assert proc.returncode == 0, proc.stderr
    with open(work / "fiducials.csv", newline="", encoding="utf-8") as f:
        got = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(f)}
    with open(sim / "truth_fiducials_px.csv", newline="", encoding="utf-8") as f:
        want = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(f)}
    assert set(got) == set(want)
    assert max(math.dist(got[k], want[k]) for k in want) < 0.3


SAMPLE_SCANS = REPO / "resources" / "sample_scans"


@pytest.mark.slow
def test_the_scans_first_sample_measured_solved_and_orthorectified(tmp_path):
    """resources/sample_scans from its scans alone: new → measure fiducials → measure ties → five
    control points (at the render's truth, as a person clicks them) → bundle → ortho. The check
    point against the survey, the marks against the render's truth."""
    pytest.importorskip("osgeo.gdal", reason="measuring and orthorectifying scans need GDAL (osgeo)")
    from aerotri_core.measure.record import RecordRequest, record_point

    work = tmp_path / "roll"
    shutil.copytree(SAMPLE_SCANS, work)
    assert not list(work.glob("*.toml")) and not (work / "image_points.csv").exists()
    cert = (work / "calibration" / "certificate.txt").read_text(encoding="utf-8")
    focal = cert.split("focal length: ")[1].split(" mm")[0]
    pp = f"{cert.split('x = ')[1].split(' mm')[0]},{cert.split('y = ')[1].split(' mm')[0]}"
    for args in (["new", "project.toml", "--scans", "scans/*.tif", "--crs", "EPSG:32616", "--focal-length-mm", focal,
                  "--principal-point-mm", pp, "--fiducials-mm", "calibration/fiducials_mm.csv", "--distortion",
                  "calibration/distortion.csv", "--flight-index", "flight_index.csv", "--ground-height-m", "220",
                  "--method", "bundle"],
                 ["measure", "fiducials", "project.toml", "--mark-size-mm", "4.8", "--quiet"],
                 ["measure", "ties", "project.toml", "--quiet"]):
        proc = _run(*args, cwd=work)
        assert proc.returncode == 0, proc.stderr
    with open(work / "fiducials.csv", newline="", encoding="utf-8") as f:
        got = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(f)}
    with open(work / "truth" / "truth_fiducials_px.csv", newline="", encoding="utf-8") as f:
        want = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in csv.DictReader(f)}
    assert set(got) == set(want) and max(math.dist(got[k], want[k]) for k in want) < 0.3
    with open(work / "truth" / "truth_image_points_px.csv", newline="", encoding="utf-8") as f:
        truth = list(csv.DictReader(f))
    with open(work / "ground_control.csv", newline="", encoding="utf-8") as f:
        survey = {r["point"]: r for r in csv.DictReader(f)}
    for point in ("1", "15", "27", "37", "13"):  # four XYZ along the strip, one check point
        r = survey[point]
        obs = {t["photo"]: (float(t["x"]), float(t["y"])) for t in truth if t["point"] == point}
        record_point(RecordRequest(work / "project.toml", point, obs, (float(r["E"]), float(r["N"]), float(r["H"])),
                                   r["type"]))
    proc = _run("run", "project.toml", "--out", "run", "--quiet", cwd=work)
    assert proc.returncode == 0, proc.stderr
    report = __import__("json").loads((work / "run" / "report.json").read_text(encoding="utf-8"))
    checks = report["check_points"]
    assert checks["n"] == 1 and max(abs(checks[f"rmse_{a}"]) for a in "ENH") < 0.5  # m, at 1:10 000
    proc = _run("ortho", "project.toml", "--solution", "run", "--out", "ortho", "--dem", "dem.tif", "--mosaic",
                "--gsd", "4", "--no-photos", "--quiet", cwd=work)
    assert proc.returncode == 0, proc.stderr
    assert (work / "ortho" / "mosaic.tif").is_file() and (work / "ortho" / "seamlines.geojson").is_file()


def test_the_scans_first_sample_is_small_and_complete():
    names = sorted(p.relative_to(SAMPLE_SCANS).as_posix() for p in SAMPLE_SCANS.rglob("*") if p.is_file())
    assert names == ["calibration/certificate.txt", "calibration/distortion.csv", "calibration/fiducials_mm.csv",
                     "dem.tif", "flight_index.csv", "ground_control.csv", "ground_control.geojson",
                     "scans/1001.tif", "scans/1002.tif", "scans/1003.tif", "scans/1004.tif", "truth/flight.txt",
                     "truth/truth_fiducials_px.csv", "truth/truth_image_points_px.csv", "truth/truth_photos.csv",
                     "truth/truth_points.csv", "truth/truth_scans.csv"]
    assert sum(p.stat().st_size for p in SAMPLE_SCANS.rglob("*") if p.is_file()) < 4_000_000
