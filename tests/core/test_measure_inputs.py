"""A catalogue of bad inputs to ``measure fiducials`` and ``measure ties`` (issue 28), on one
rendered strip (4 photos, 200 µm scans, crosses): each case either gives the right answer
(judged against the render's truth) or exits 2 with one line naming the file, photo or option,
no traceback and nothing written.

Classes: options (finite, in range, both shells' names), sizes before work, plausibility gates
(the interior fit, the scan pixel, the scan's size, the images pattern, the pair order),
messages (permission denied, a folder as the table).
"""

from __future__ import annotations

import csv
import os
import shutil

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from test_measure_truth import Truth, rows, tie_errors  # noqa: E402

from aerotri_core.cli.commands import main  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

RES_UM = 200.0
MARK = ["--template", "cross", "--mark-size-mm", "3.2"]
ORIENT = ("0", "90m", "180", "270m")


def refused(capsys, argv, *words) -> str:
    """exit 2, one line ``error: …`` naming every word, no traceback."""
    capsys.readouterr()
    rc = main(argv if "--quiet" in argv else [*argv, "--quiet"])  # no progress lines
    err = capsys.readouterr().err.strip()
    assert rc == 2, (rc, err)
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    out = tmp_path_factory.mktemp("inputs") / "r"
    simulate_rendered(SimOptions(n_photos=4, noise_um=2.0, seed=21),
                      RenderOptions(scan_resolution_um=RES_UM, scan_orientations=ORIENT, fiducial_style="cross"), out)
    return out


@pytest.fixture(scope="module")
def measured(strip, tmp_path_factory):
    """The strip with its fiducials measured by the CLI at the right scan resolution (the right
    answer: every mark within 0.3 px of its truth) and the image points cut to the control."""
    d = tmp_path_factory.mktemp("measured") / "p"
    shutil.copytree(strip, d)
    assert main(["measure", "fiducials", str(d / "project.toml"), *MARK, "--scan-resolution-um", "200",
                 "--quiet"]) == 0
    truth = {(r["photo"], r["mark"]): np.array([float(r["x"]), float(r["y"])])
             for r in rows(strip / "truth_fiducials_px.csv")}
    got = rows(d / "fiducials.csv")
    errs = [np.hypot(*(np.array([float(r["x"]), float(r["y"])]) - truth[(r["photo"], r["mark"])])) for r in got]
    assert len(got) == 32 and max(errs) < 0.3, max(errs)
    control = {r["point"] for r in rows(d / "control.csv")}
    pts = [r for r in rows(d / "image_points.csv") if r["point"] in control]
    with open(d / "image_points.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["photo", "point", "x", "y"])
        w.writeheader()
        w.writerows(pts)
    return d


def project_copy(src, dst):
    shutil.copytree(src, dst)
    return dst / "project.toml"


# ---------------------------------------------------------------- options (fail before any scan is read)

FIDUCIAL_OPTIONS = [
    (["--line-mm", "inf"], "line_mm", "--line-mm"),
    (["--line-mm", "2"], "line_mm", "half the mark size"),
    (["--mark-size-mm", "0"], "mark_size_mm", "MARK_SIZE_MM"),
    (["--threshold-um", "nan"], "threshold_um", "THRESHOLD_UM"),
    (["--search-mm", "-1"], "search_mm", "--search-mm"),
    (["--min-score", "1.5"], "min_score", "--min-score"),
    (["--scan-resolution-um", "0"], "scan_resolution_um", "SCAN_RESOLUTION_UM"),
    (["--max-array-mb", "0"], "max_array_mb", "--max-array-mb"),
]


@pytest.mark.parametrize("argv,field,shell", FIDUCIAL_OPTIONS, ids=[" ".join(a) for a, _, _ in FIDUCIAL_OPTIONS])
def test_fiducial_options(strip, capsys, argv, field, shell):
    refused(capsys, ["measure", "fiducials", str(strip / "project.toml"), *MARK, *argv], field, shell)


TIE_OPTIONS = [
    (["--min-correlation", "1.5"], "min_correlation", "--min-correlation"),
    (["--min-correlation", "nan"], "min_correlation", "got nan"),
    (["--min-correlation", "0"], "min_correlation", "(0, 1)"),
    (["--overview-mm", "0"], "overview_mm_per_px", "--overview-mm"),
    (["--overview-mm", "0.00001"], "overview_mm_per_px", "the scans' pixel"),
    (["--overview-mm", "inf"], "overview_mm_per_px", "--overview-mm"),
    (["--overview-mm", "50"], "overview_mm_per_px", "1/100 of the format"),
    (["--per-model", "5"], "per_model", "PER_MODEL"),
    (["--template-px", "3"], "template_px", "--template-px"),
    (["--max-array-mb", "-1"], "max_array_mb", "--max-array-mb"),
    (["--id-prefix", "a,b"], "id_prefix", "--id-prefix"),
]


@pytest.mark.parametrize("argv,field,shell", TIE_OPTIONS, ids=[" ".join(a) for a, _, _ in TIE_OPTIONS])
def test_tie_options(measured, capsys, argv, field, shell):
    before = (measured / "image_points.csv").read_text()
    refused(capsys, ["measure", "ties", str(measured / "project.toml"), "--quiet", *argv], field, shell)
    assert (measured / "image_points.csv").read_text() == before


# ---------------------------------------------------------------- sizes before work


def test_tie_overviews_above_the_limit_are_refused_before_work(measured, capsys):
    """The default overview (565² px) needs ~15 MiB: refused under a 1 MB limit, saying how much."""
    refused(capsys, ["measure", "ties", str(measured / "project.toml"), "--max-array-mb", "1"],
            "565 × 565 px", "MiB", "--max-array-mb")


def test_fiducial_search_above_the_limit_is_refused_before_work(strip, capsys):
    refused(capsys, ["measure", "fiducials", str(strip / "project.toml"), "--template", "cross",
                     "--mark-size-mm", "0.2", "--line-mm", "0.05", "--search-mm", "30", "--max-array-mb", "1"],
            "photo '1001'", "search windows", "--max-array-mb")


# ---------------------------------------------------------------- plausibility gates


def test_a_calibrated_fiducial_coordinate_off_stops_the_measuring(strip, tmp_path, capsys):
    """Mark 5 0.5 mm off in [camera.fiducials_mm]: the interior gate of run (30 µm) names the photos
    and mark 5 as the worst; nothing written. 6 mm off: the mark is not where the layout puts it."""
    proj = project_copy(strip, tmp_path / "p")
    before = (tmp_path / "p" / "fiducials.csv").read_text()
    text = proj.read_text()
    proj.write_text(text.replace('"5" = [-112.996, 113.001]', '"5" = [-112.496, 113.001]'))
    err = refused(capsys, ["measure", "fiducials", str(proj), *MARK, "--quiet"], "photo '1001'",
                  "'5' (2", "interior_tolerance_um = 30", "no fiducial table was written")
    assert err.index("'5'") < err.index("'3'")  # the largest residual first
    assert (tmp_path / "p" / "fiducials.csv").read_text() == before
    proj.write_text(text.replace('"5" = [-112.996, 113.001]', '"5" = [-106.996, 113.001]'))
    refused(capsys, ["measure", "fiducials", str(proj), *MARK, "--quiet"], "photo '1001'", "'5'",
            "calibrated coordinates")
    assert (tmp_path / "p" / "fiducials.csv").read_text() == before


def test_the_comparator_sees_the_marks_and_its_accept_applies_the_gate(strip, tmp_path):
    """With ``check_interior=False`` (the comparator's detection) the marks of a photo that fails the
    gate come back, the bad mark flagged, for a person to re-click; ``check_fiducial_fits`` (its
    Accept) refuses them naming the photo; a table is never written past the gate."""
    from aerotri_core.errors import InputError
    from aerotri_core.measure import FiducialRequest, check_fiducial_fits, measure_fiducials

    proj = project_copy(strip, tmp_path / "p")
    before = (tmp_path / "p" / "fiducials.csv").read_text()
    proj.write_text(proj.read_text().replace('"5" = [-112.996, 113.001]', '"5" = [-112.496, 113.001]'))
    size = float(MARK[MARK.index("--mark-size-mm") + 1]) if "--mark-size-mm" in MARK else 2.0
    res = measure_fiducials(FiducialRequest(proj, mark_size_mm=size, write=False, check_interior=False))
    assert len(res.photos) == 4 and all(len(pf.marks) == 8 for pf in res.photos)
    assert ("1001", "5") in {(p, m) for p, m, _ in res.flagged}
    with pytest.raises(InputError, match=r"photo '1001'.*interior_tolerance_um = 30"):
        check_fiducial_fits(res, proj)
    with pytest.raises(InputError, match="no fiducial table was written"):
        measure_fiducials(FiducialRequest(proj, mark_size_mm=size, check_interior=False))  # write=True: gated
    assert (tmp_path / "p" / "fiducials.csv").read_text() == before


def test_a_wrong_scan_resolution_stops_the_measuring(strip, capsys):
    """190 µm given for a 200 µm scan: the marks' spread gives 200 µm, +5.3 %, above 3 %."""
    refused(capsys, ["measure", "fiducials", str(strip / "project.toml"), *MARK, "--scan-resolution-um", "190"],
            "photo '1001'", "+5.3 %", "SCAN_RESOLUTION_UM", "3 %")


@pytest.mark.parametrize("what", ["fiducials", "ties"])
def test_images_without_photo_naming_one_file(strip, tmp_path, capsys, what):
    proj = project_copy(strip, tmp_path / "p")
    proj.write_text(proj.read_text().replace('images = "scans/{photo}.tif"', 'images = "scans/1001.tif"'))
    refused(capsys, ["measure", what, str(proj)], "project.toml", "scans/1001.tif", "{photo}", "4 photos")


def test_swapped_scans_give_no_ties_under_the_wrong_photos(measured, tmp_path, capsys):
    """Scans 1002 and 1003 swapped (their fiducial rows with them, as measuring them again gives):
    the model 1002–1003 overlaps on the wrong side; refused naming both; the table unchanged."""
    proj = project_copy(measured, tmp_path / "p")
    sc = tmp_path / "p" / "scans"
    os.replace(sc / "1002.tif", sc / "x.tif")
    os.replace(sc / "1003.tif", sc / "1002.tif")
    os.replace(sc / "x.tif", sc / "1003.tif")
    fid = rows(tmp_path / "p" / "fiducials.csv")
    for r in fid:
        r["photo"] = {"1002": "1003", "1003": "1002"}.get(r["photo"], r["photo"])
    with open(tmp_path / "p" / "fiducials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(fid[0]))
        w.writeheader()
        w.writerows(fid)
    before = (tmp_path / "p" / "image_points.csv").read_text()
    refused(capsys, ["measure", "ties", str(proj), "--quiet", "--backend", "numpy"],
            "photos '1002' and '1003'", "wrong side", "swapped")
    assert (tmp_path / "p" / "image_points.csv").read_text() == before


def test_a_scan_at_half_the_resolution_of_its_fiducials(measured, tmp_path, capsys):
    from osgeo import gdal

    proj = project_copy(measured, tmp_path / "p")
    sc = tmp_path / "p" / "scans"
    os.replace(sc / "1002.tif", sc / "full.tif")
    gdal.Translate(str(sc / "1002.tif"), str(sc / "full.tif"), widthPct=50, heightPct=50,
                   creationOptions=["TILED=YES"])
    refused(capsys, ["measure", "ties", str(proj), "--quiet"], "photo '1002'", "1002.tif", "beyond the scan")


def test_a_scan_twice_the_size_of_its_fiducials(measured, tmp_path, capsys):
    """A scan of twice the pixels (the marks fall on it, but it spans 2 × the film): refused."""
    from osgeo import gdal

    proj = project_copy(measured, tmp_path / "p")
    sc = tmp_path / "p" / "scans"
    os.replace(sc / "1003.tif", sc / "full.tif")
    gdal.Translate(str(sc / "1003.tif"), str(sc / "full.tif"), widthPct=200, heightPct=200,
                   creationOptions=["TILED=YES"])
    refused(capsys, ["measure", "ties", str(proj), "--quiet"], "photo '1003'", "spans", "mm of film")


DIGITAL = """[project]
name = "digital"
crs = "EPSG:32616"

[camera]
focal_length_mm = 50.0
pixel_size_mm = 0.01
image_size_px = [1000, 800]

[measurements]
image_points = "image_points.csv"

[strip]
photos = ["1", "2"]
flying_height_m = 1000.0
ground_height_m = 0.0

[photos]
images = "img/{photo}.tif"
"""


@pytest.mark.parametrize("size,ok", [((1000, 800), True), ((100, 80), False), ((1000, 795), True),
                                     ((1000, 760), False)])
def test_digital_images_against_the_sensor(tmp_path, capsys, size, ok):
    """Images of the camera's image_size_px (or cut by ≤ 1 %: 795 rows) pass the size gate and are matched;
    10 × smaller (or 5 % short) ones are refused naming the photo, the size and image_size_px."""
    from osgeo import gdal

    (tmp_path / "img").mkdir()
    (tmp_path / "project.toml").write_text(DIGITAL)
    (tmp_path / "image_points.csv").write_text("photo,point,x,y\n")
    rng = np.random.default_rng(1)
    for p in ("1", "2"):
        ds = gdal.GetDriverByName("GTiff").Create(str(tmp_path / "img" / f"{p}.tif"), size[0], size[1], 1,
                                                  gdal.GDT_Byte)
        ds.GetRasterBand(1).WriteArray(rng.integers(0, 255, (size[1], size[0]), dtype=np.uint8))
        ds = None
    if ok:
        from aerotri_core.measure.gates import scan_size_gate
        from aerotri_core.measure.scans import photo_frame, read_scan_project

        sp = read_scan_project(tmp_path / "project.toml")
        scan_size_gate(sp, "1", photo_frame(sp, "1", None), size[0], size[1], "1.tif")  # no error
    else:
        refused(capsys, ["measure", "ties", str(tmp_path / "project.toml")], "photo '1'", "1.tif",
                f"{size[0]} × {size[1]} px", "image_size_px [1000, 800]")


# ---------------------------------------------------------------- the right answer, and not replacing it by nothing


def test_ties_on_the_truth_and_not_replaced_by_none(measured, tmp_path, capsys):
    """The right answer: tie points within 0.3 px (median) of the truth. Then a min_correlation no
    match reaches would write the table without them: refused, the table as it was."""
    proj = project_copy(measured, tmp_path / "p")
    assert main(["measure", "ties", str(proj), "--quiet"]) == 0
    table = rows(tmp_path / "p" / "image_points.csv")
    truth = Truth(tmp_path / "p")
    from aerotri_core.measure.tie_refine import TiePoint

    pts: dict[str, dict] = {}
    for r in table:
        if r.get("source") == "auto":
            pts.setdefault(r["point"], {})[r["photo"]] = np.array([float(r["x"]), float(r["y"])])
    errs = tie_errors(truth, [TiePoint(k, v, min(v), 1.0, 0.0) for k, v in pts.items()])
    truth.close()
    assert len(errs) >= 15 and np.median(errs) <= 0.3, np.median(errs)
    before = (tmp_path / "p" / "image_points.csv").read_text()
    refused(capsys, ["measure", "ties", str(proj), "--quiet", "--min-correlation", "0.99999999"],
            "no tie point passed", "--min-correlation", "nothing written")
    assert (tmp_path / "p" / "image_points.csv").read_text() == before


# ---------------------------------------------------------------- messages


@pytest.mark.parametrize("what", ["fiducials", "ties"])
def test_out_table_naming_a_folder(measured, tmp_path, capsys, what):
    (tmp_path / "here").mkdir()
    refused(capsys, ["measure", what, str(measured / "project.toml"), "--out-table", str(tmp_path / "here")],
            f"{tmp_path / 'here'} is a folder", "--out-table")


@pytest.mark.parametrize("what", ["fiducials", "ties"])
def test_an_unreadable_scan_is_permission_denied(measured, tmp_path, capsys, monkeypatch, what):
    """A scan without read permission (as root, which reads everything, the permission test is
    made to fail for that file): "permission denied" naming the scan, not "unknown format"."""
    proj = project_copy(measured, tmp_path / "p")
    scan = tmp_path / "p" / "scans" / "1002.tif"
    scan.chmod(0)
    if os.geteuid() == 0:
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, m, *a, **k: False if str(p) == str(scan) else real(p, m))
    try:
        refused(capsys, ["measure", what, str(proj), *(MARK if what == "fiducials" else []), "--quiet"],
                str(scan), "permission denied")
    finally:
        scan.chmod(0o644)
