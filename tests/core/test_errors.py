"""The catalogue of failure modes: each gives one clear message and the right exit code."""

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aerotri_core import run
from aerotri_core.errors import AerotriError, InputError
from aerotri_core.project import read_project
from aerotri_core.project.tables import read_table

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample"


@pytest.fixture
def sample(tmp_path):
    d = tmp_path / "p"
    shutil.copytree(SAMPLE, d)
    return d


def edit(path: Path, old: str, new: str, count: int = 1):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, count))


def rows(path: Path) -> list[str]:
    return path.read_text().splitlines()


def cli(*args):
    return subprocess.run([sys.executable, "-m", "aerotri_core", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, stdin=subprocess.DEVNULL)


def test_missing_table_file_is_named(sample):
    (sample / "control.csv").unlink()
    r = cli("run", sample / "project.toml", "--out", sample / "out")
    assert r.returncode == 2 and "control file not found" in r.stderr and "Traceback" not in r.stderr


def test_photo_listed_out_of_flight_order_is_detected(sample):
    edit(sample / "project.toml", '"1003", "1004"', '"1004", "1003"')
    with pytest.raises(InputError, match=r"photos appear out of flight order: '1004' and '1003' overlap their "
                                         r"neighbours better when swapped \(\d+ common points against \d+\)"):
        read_project(sample / "project.toml")


def test_a_gap_in_the_strip_is_detected(sample):
    text = (sample / "project.toml").read_text()
    start = text.index('photos = [')
    end = text.index("]", start)
    (sample / "project.toml").write_text(text[:start] + 'photos = ["1001", "1002", "1005", "1006"]' + text[end + 1:])
    with pytest.raises(InputError, match="photos '1002' and '1005' share no measured point"):
        read_project(sample / "project.toml")


def test_fiducial_mark_not_in_the_camera(sample):
    lines = rows(sample / "fiducials.csv")
    lines[1] = lines[1].split(",")[0] + ",9," + ",".join(lines[1].split(",")[2:])
    (sample / "fiducials.csv").write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"fiducials.csv, line 2: mark '9' is not a fiducial of camera"):
        read_project(sample / "project.toml")


def test_too_few_fiducial_marks_for_the_interior_orientation(sample):
    lines = rows(sample / "fiducials.csv")
    keep = [lines[0]] + [ln for ln in lines[1:] if not ln.startswith("1001,")] + \
        [ln for ln in lines[1:] if ln.startswith("1001,")][:2]
    (sample / "fiducials.csv").write_text("\n".join(keep) + "\n")
    with pytest.raises(InputError, match=r"photo '1001': 2 fiducial mark\(s\) measured; affine interior "
                                         "orientation needs at least 3"):
        read_project(sample / "project.toml")


def test_unknown_crs(sample):
    edit(sample / "project.toml", 'crs = "EPSG:32616"', 'crs = "EPSG:32616x"')
    r = cli("run", sample / "project.toml", "--out", sample / "out")
    assert r.returncode == 2 and "is not a CRS pyproj can read" in r.stderr


def test_control_with_east_and_north_swapped_is_outside_the_crs_area(sample):
    lines = rows(sample / "control.csv")
    swapped = [lines[0]] + [",".join([c[0], c[2], c[1], *c[3:]]) for c in (ln.split(",") for ln in lines[1:])]
    (sample / "control.csv").write_text("\n".join(swapped) + "\n")
    with pytest.raises(InputError, match=r"outside the area of use of EPSG:32616 \(Between 90°W and 84°W.*lat 0..84, "
                                         r"lon -90..-84\); its mean is at lat 3.8\d+, lon -53.6\d+. Check the CRS"):
        run(sample / "project.toml")


def test_too_little_control_for_absolute_orientation(sample):
    lines = rows(sample / "control.csv")
    xyz = [ln for ln in lines[1:] if ln.endswith(",XYZ")]
    others = [ln for ln in lines[1:] if not ln.endswith(",XYZ")]
    (sample / "control.csv").write_text("\n".join([lines[0]] + xyz[:2] + others) + "\n")
    r = cli("run", sample / "project.toml", "--out", sample / "out")
    assert r.returncode == 3
    assert "too little control for absolute orientation: 2 point(s) with E, N and 2 with H" in r.stderr


def test_pixels_given_where_mm_are_expected(sample):
    text = (sample / "project.toml").read_text()
    start = text.index("[camera.fiducials_mm]")
    end = text.index("[measurements]")
    text = text[:start] + text[end:]
    text = text.replace('fiducial_marks = "fiducials.csv"\n', "")
    (sample / "project.toml").write_text(text)
    lines = rows(sample / "image_points.csv")
    out = [lines[0]]
    for ln in lines[1:]:
        p, q, x, y = ln.split(",")[:4]
        out.append(f"{p},{q},{float(x) / 0.006:.1f},{float(y) / 0.006:.1f}")
    (sample / "image_points.csv").write_text("\n".join(out) + "\n")
    with pytest.raises(InputError, match=r"far outside any photo format in mm .* are these pixels"):
        read_project(sample / "project.toml")


def test_mm_given_where_pixels_are_expected(tmp_path):
    d = tmp_path / "d"
    d.mkdir()
    (d / "p.toml").write_text(
        '[project]\ncrs = "LOCAL"\n[camera]\nfocal_length_mm = 100.0\npixel_size_mm = 0.006\n'
        'image_size_px = [8000, 6000]\n[measurements]\nimage_points = "ip.csv"\n[control]\nfile = "c.csv"\n'
        '[strip]\nphotos = ["1", "2"]\nflying_height_m = 1000.0\n')
    (d / "ip.csv").write_text("photo,point,x,y\n" + "".join(f"{p},{i},{-10 + i},{5 - i}\n" for p in (1, 2)
                                                           for i in range(6)))
    (d / "c.csv").write_text("point,E,N,H,type\n1,0,0,0,XYZ\n")
    with pytest.raises(InputError, match=r"outside the 8000 × 6000 pixel image\. They look like millimetres"):
        read_project(d / "p.toml")


def test_wrong_focal_length_is_reported_first_among_the_warnings(sample):
    edit(sample / "project.toml", "focal_length_mm = 152.847", "focal_length_mm = 15.2847")
    sol = run(sample / "project.toml")
    assert sol.warnings[0].startswith("strip 'strip': the control residuals after absolute orientation are ")
    assert "a wrong focal length" in sol.warnings[0]
    assert not any("control residuals after" in w for w in run(SAMPLE / "project.toml").warnings)


def test_mixed_up_point_ids_make_rays_miss(sample):
    # the measurements of photo 1006 shuffled among its points: no stereo model can be formed
    lines = rows(sample / "image_points.csv")
    idx = [i for i, ln in enumerate(lines) if ln.startswith("1006,")]
    coords = [lines[i].split(",")[2:4] for i in idx]
    perm = np.random.default_rng(1).permutation(len(idx))
    for k, i in enumerate(idx):
        f = lines[i].split(",")
        f[2:4] = coords[perm[k]]
        lines[i] = ",".join(f)
    (sample / "image_points.csv").write_text("\n".join(lines) + "\n")
    r = cli("run", sample / "project.toml", "--out", sample / "out")
    assert r.returncode == 3, r.stderr
    assert "model 1005-1006" in r.stderr
    assert "rays miss each other" in r.stderr or "did not converge" in r.stderr or "behind the cameras" in r.stderr


def test_too_few_points_in_a_model(sample):
    lines = rows(sample / "image_points.csv")
    p1 = {ln.split(",")[1] for ln in lines[1:] if ln.startswith("1005,")}
    p2 = [ln.split(",")[1] for ln in lines[1:] if ln.startswith("1006,") and ln.split(",")[1] in p1]
    drop = set(p2[4:])
    keep = [lines[0]] + [ln for ln in lines[1:] if not (ln.startswith("1006,") and ln.split(",")[1] in drop)]
    (sample / "image_points.csv").write_text("\n".join(keep) + "\n")
    r = cli("run", sample / "project.toml", "--out", sample / "out")
    assert r.returncode == 3
    assert "model 1005-1006: 4 common points; relative orientation needs at least 5" in r.stderr


def test_point_on_one_photo_only_is_a_warning_and_excluded(sample):
    with open(sample / "image_points.csv", "a") as fh:
        fh.write("1003,lonely,10.0,20.0\n")
    sol = run(sample / "project.toml")
    assert any("measured on one photo only are excluded: lonely" in w for w in sol.warnings)
    assert "lonely" not in [p["point"] for p in sol.points]


# -- property-based: random and mutated tables never escape as anything but our error --------

HEADERS = ["photo,point,x,y", "photo,point,x,y,sigma", "point,E,N,H,type", "photo,mark,x,y", "a;b;c", ""]
cell = st.one_of(st.text(max_size=6), st.floats(allow_nan=True, allow_infinity=True).map(repr),
                 st.integers().map(str), st.sampled_from(["", "nan", "inf", "-", "1e999", "XYZ", "CHECK", "\ufeff"]))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(header=st.sampled_from(HEADERS), body=st.lists(st.lists(cell, max_size=7), max_size=6),
       crlf=st.booleans(), bom=st.booleans())
def test_readers_raise_only_input_errors_on_random_tables(tmp_path, header, body, crlf, bom):
    sep = "\r\n" if crlf else "\n"
    text = ("\ufeff" if bom else "") + sep.join([header] + [",".join(r) for r in body]) + sep
    p = tmp_path / "t.csv"
    p.write_bytes(text.encode("utf-8", "surrogatepass"))
    tables = ((["photo", "point", "x", "y"], "image points"), (["point", "E", "N", "H", "type"], "control"))
    for required, what in tables:
        try:
            t = read_table(p, required, what)
            for i in range(len(t.rows)):
                for c in required:
                    if c in ("x", "y", "E", "N", "H"):
                        t.number(i, c, required=False)
        except InputError as exc:
            assert str(exc)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_mutated_sample_projects_fail_only_with_project_errors(tmp_path_factory, data):
    d = tmp_path_factory.mktemp("mut")
    for f in SAMPLE.iterdir():
        shutil.copy(f, d / f.name)
    name = data.draw(st.sampled_from(["image_points.csv", "control.csv", "fiducials.csv", "project.toml"]))
    raw = bytearray((d / name).read_bytes())
    for _ in range(data.draw(st.integers(1, 4))):
        pos = data.draw(st.integers(0, len(raw) - 1))
        op = data.draw(st.sampled_from(["flip", "delete", "insert"]))
        byte = data.draw(st.sampled_from(list(b",.;\n\r-e0x \"[]=#")))
        if op == "flip":
            raw[pos] = byte
        elif op == "delete":
            del raw[pos]
        else:
            raw.insert(pos, byte)
    (d / name).write_bytes(bytes(raw))
    try:
        sol = run(d / "project.toml")
    except AerotriError as exc:
        assert str(exc)
    else:
        assert np.isfinite([p["E"] for p in sol.points]).all()
