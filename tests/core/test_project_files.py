"""Project files as plain documents: the one TOML writer, reading and path rewriting, and the
small table reads a form needs before there is a project (project.toml_writer, .document,
.table_preview)."""

from __future__ import annotations

import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.errors import AerotriError, InputError
from aerotri_core.formats import imported as importers
from aerotri_core.project import read_project
from aerotri_core.project.document import load_document, relative_path, with_absolute_paths
from aerotri_core.project.table_preview import natural_key, photos_in_image_points, read_fiducials_mm
from aerotri_core.project.toml_writer import dumps, write_project_toml

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "project.toml"

TRICKY = {
    "project": {"name": 'Strip "A" \\ ünïcode\nline 2\t\x01\x7f', "crs": "LOCAL", "method": "bundle"},
    "camera": {"focal_length_mm": 152.0, "principal_point_mm": [0.0, -1e-05],
               "fiducials_mm": {"1": [-113.0, 0.0], "a b": [1.5, 2.5], "": [0.0, 1.0]}},
    "cameras": {"wide": {"focal_length_mm": 88.5, "image_size_px": [100, 200]}},
    "strips": [{"name": "S1", "photos": ["0012", "13"], "flying_height_m": 1720.0},
               {"name": "S2", "photos": ["14", "15"], "flying_height_m": 1e4}],
    "corrections": {"refraction": False, "earth_curvature": True},
    "weights": {"image_um": 5, "big": 2**62, "tiny": 5e-324, "negative": -0.0},
    "empty": {},
}


def test_dumps_round_trips_the_sample_and_tricky_values():
    with open(SAMPLE, "rb") as fh:
        sample = tomllib.load(fh)
    assert tomllib.loads(dumps(sample)) == sample
    assert tomllib.loads(dumps(TRICKY)) == TRICKY
    text = dumps(TRICKY)
    assert '"1" = [-113.0, 0.0]' in text  # a key of digits stays a string key
    assert "\n[empty]\n" in text


def test_dumps_keeps_the_order_given_and_leaves_out_none():
    data = {"project": {"name": "n", "skip": None}, "strips": [{"name": "S1"}], "corrections": {"refraction": True}}
    back = tomllib.loads(dumps(data))
    assert list(back) == ["project", "strips", "corrections"]
    assert back["project"] == {"name": "n"}


def test_dumps_writes_nan_inf_and_numpy_values_as_numbers():
    data = {"a": {"nan": math.nan, "inf": math.inf, "ninf": -math.inf, "np64": np.float64(0.1),
                  "np32i": np.int32(7), "vec": np.array([1.5, -2.0]), "flag": np.bool_(True)}}
    back = tomllib.loads(dumps(data))["a"]
    assert math.isnan(back["nan"]) and back["inf"] == math.inf and back["ninf"] == -math.inf
    assert back["np64"] == 0.1 and back["np32i"] == 7 and back["vec"] == [1.5, -2.0] and back["flag"] is True
    assert type(back["np32i"]) is int


def test_an_array_item_with_only_subtables_keeps_its_header():
    data = {"cams": [{"io": {"model": "affine"}}, {"io": {"model": "projective"}}]}
    assert tomllib.loads(dumps(data)) == data


def test_comments_come_first_and_values_toml_cannot_hold_are_named():
    text = dumps({"project": {"name": "x"}}, comments=["made by a test", "two\nlines"])
    assert text.splitlines()[:4] == ["# made by a test", "# two", "# lines", "[project]"]
    assert tomllib.loads(text) == {"project": {"name": "x"}}
    with pytest.raises(TypeError, match=r"camera\.when"):
        dumps({"camera": {"when": object()}})


def test_write_project_toml_is_atomic_and_makes_the_folder(tmp_path):
    target = tmp_path / "new" / "project.toml"
    assert write_project_toml(TRICKY, target, comments=["c"]) == target
    assert tomllib.loads(target.read_text(encoding="utf-8")) == TRICKY
    write_project_toml({"project": {"name": "second"}}, target)  # replaces
    assert load_document(target) == {"project": {"name": "second"}}
    assert sorted(p.name for p in target.parent.iterdir()) == ["project.toml"]  # no staging left
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(AerotriError, match="cannot be written"):
        write_project_toml(TRICKY, blocker / "project.toml")


def test_load_document_errors_name_the_file(tmp_path):
    with pytest.raises(InputError, match="not found: .*missing.toml"):
        load_document(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[project\nname = 1\n", encoding="utf-8")
    with pytest.raises(InputError, match="bad.toml: not valid TOML"):
        load_document(bad)
    bom = tmp_path / "bom.toml"
    bom.write_bytes("\ufeff[project]\nname = \"b\"\n".encode())
    assert load_document(bom) == {"project": {"name": "b"}}


def test_paths_made_absolute_and_relative(tmp_path):
    data = {"project": {"name": "x", "crs": "LOCAL"},
            "measurements": {"image_points": "tables/ip.csv", "fiducial_marks": "/abs/f.csv"},
            "control": {"file": "control.csv"}, "strip": {"photos": ["1", "2"]},
            "cameras": {"wide": {"calibration_file": "cal/w.csv", "focal_length_mm": 88.0}}}
    out = with_absolute_paths(data, tmp_path)
    assert out["measurements"]["image_points"] == str((tmp_path / "tables" / "ip.csv").resolve())
    assert out["measurements"]["fiducial_marks"] == "/abs/f.csv"
    assert out["control"]["file"] == str((tmp_path / "control.csv").resolve())
    assert out["cameras"]["wide"]["calibration_file"] == str((tmp_path / "cal" / "w.csv").resolve())
    assert out["strip"] == data["strip"] and out["project"] == data["project"]
    assert data["control"]["file"] == "control.csv"  # the input is not changed
    assert relative_path(tmp_path / "a" / "b.csv", tmp_path) == "a/b.csv"
    assert relative_path(tmp_path / "b.csv", tmp_path / "sub") == "../b.csv"


def test_a_copy_written_elsewhere_reads_as_the_same_project(tmp_path):
    """The layer-control algorithm's recipe: absolute paths, written in another folder."""
    original = read_project(SAMPLE)
    copy = write_project_toml(with_absolute_paths(load_document(SAMPLE), SAMPLE.parent), tmp_path / "p.toml")
    derived = read_project(copy)
    assert derived.name == original.name and derived.crs == original.crs and derived.photos == original.photos
    assert np.array_equal(derived.image_points.xy, original.image_points.xy)
    assert np.array_equal(derived.control.point, original.control.point)
    assert np.array_equal(derived.control.enh, original.control.enh, equal_nan=True)
    assert derived.cameras["default"].fiducials_mm.keys() == original.cameras["default"].fiducials_mm.keys()


def test_photos_in_image_points_sorted_naturally(tmp_path):
    path = tmp_path / "ip.csv"
    path.write_bytes("\ufeff# a comment line\nphoto,point,x,y\r\nS10,a,1,2\r\nS2,a,1,2\r\n\r\nS2,b,1,2\r\n"
                     "998,a,1,2\r\n1002,a,1,2\r\n".encode())
    assert photos_in_image_points(path) == ["998", "1002", "S2", "S10"]
    assert photos_in_image_points(SAMPLE.parent / "image_points.csv") == [str(n) for n in range(1001, 1012)]
    assert sorted(["b", "a10", "a9", "10", "9"], key=natural_key) == ["9", "10", "a9", "a10", "b"]
    (tmp_path / "np.csv").write_text("image,point,x,y\n1,a,1,2\n", encoding="utf-8")
    with pytest.raises(InputError, match="np.csv, line 1: .*lacks column.*photo"):
        photos_in_image_points(tmp_path / "np.csv")
    with pytest.raises(InputError, match="not found"):
        photos_in_image_points(tmp_path / "none.csv")


def test_read_fiducials_mm(tmp_path):
    mm = tmp_path / "fid.csv"
    mm.write_text("mark,x_mm,y_mm,note\n1,-113.0,0.002,a\n2,112.998,0.001,\n", encoding="utf-8")
    assert read_fiducials_mm(mm) == {"1": [-113.0, 0.002], "2": [112.998, 0.001]}
    plain = tmp_path / "plain.csv"
    plain.write_text("mark,x,y\nA,1,2\nB,3,4\nC,5,6\n", encoding="utf-8")
    assert list(read_fiducials_mm(plain)) == ["A", "B", "C"]
    cases = {
        "mark,x\n1,2\n2,3\n": "lack column.*y",
        "mark,x,y\n1,2,abc\n2,3,4\n": r"line 2: column 'y' should be a number, got 'abc'",
        "mark,x,y\n1,2,nan\n2,3,4\n": "line 2: column 'y' must be a finite number",
        "mark,x,y\n1,2,3\n1,3,4\n": "line 3: fiducial mark '1' is given twice",
        "mark,x,y\n1,2,3\n": "at least two",
        "mark;x;y\n1;2;3\n": "separated by ;",
    }
    for text, message in cases.items():
        plain.write_text(text, encoding="utf-8")
        with pytest.raises(InputError, match=message):
            read_fiducials_mm(plain)


def test_the_importers_write_their_project_with_the_one_writer(tmp_path):
    """An imported project.toml is the writer's text for the importer's data, and reads back."""
    camera = importers.CameraSpec(focal_length_mm=35.0, principal_point_mm=(0.01, -0.02), pixel_size_mm=0.005,
                                  image_size_px=(6000, 4000), radial_k=(0.0, 1e-5, 0.0, 0.0), decentering_p=None)
    project = importers.ImportedProject(
        name='Block "Ä"', crs="EPSG:32632", method="bundle", camera=camera, image_points=[], control=[],
        strips=[importers.StripSpec("S1", ["IMG_1", "IMG_2"], 320.12345, 12.5)], refraction=False,
        header=["imported by a test"])
    text = importers.project_toml(project)
    assert text.startswith("# imported by a test\n[project]\n")
    doc = tomllib.loads(text)
    assert doc["project"] == {"name": 'Block "Ä"', "crs": "EPSG:32632", "method": "bundle"}
    assert doc["camera"] == {"focal_length_mm": 35.0, "principal_point_mm": [0.01, -0.02], "pixel_size_mm": 0.005,
                             "image_size_px": [6000, 4000], "radial_distortion_k": [0.0, 1e-5, 0.0, 0.0]}
    assert doc["strips"] == [{"name": "S1", "photos": ["IMG_1", "IMG_2"], "flying_height_m": 320.123,
                              "ground_height_m": 12.5}]
    assert doc["corrections"] == {"refraction": False, "earth_curvature": True}
    assert doc["measurements"] == {"image_points": "image_points.csv"} and doc["control"] == {"file": "control.csv"}
    assert text == dumps(doc, comments=["imported by a test"])


def test_sample_copy_with_derived_fiducials_runs(tmp_path):
    """The calibrated fiducials read by table_preview, written by the writer, read by the reader."""
    folder = tmp_path / "s"
    shutil.copytree(SAMPLE.parent, folder)
    doc = load_document(folder / "project.toml")
    fid = folder / "cal.csv"
    fid.write_text("mark,x,y\n" + "".join(f"{k},{v[0]!r},{v[1]!r}\n" for k, v in doc["camera"]["fiducials_mm"].items()),
                   encoding="utf-8")
    doc["camera"]["fiducials_mm"] = read_fiducials_mm(fid)
    write_project_toml(doc, folder / "project.toml")
    again = read_project(folder / "project.toml").cameras["default"].fiducials_mm
    original = read_project(SAMPLE).cameras["default"].fiducials_mm
    assert again.keys() == original.keys()
    assert all(np.array_equal(again[k], original[k]) for k in original)
