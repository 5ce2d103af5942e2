"""The project reader: formats accepted, and errors that name the file, line and id."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.errors import InputError
from aerotri_core.project import read_project

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_PROJECT = ROOT / "resources" / "sample" / "project.toml"

TOML = """
[project]
name = "t"
crs = "LOCAL"
[camera]
focal_length_mm = 152.0
[measurements]
image_points = "ip.csv"
[control]
file = "c.csv"
[strip]
photos = ["1", "2"]
flying_height_m = 1700.0
ground_height_m = 200.0
"""

IP = "photo,point,x,y\n" + "".join(f"{p},{q},{0.5 * i},{-0.25 * i}\n" for p in (1, 2) for i, q in enumerate("abcdef"))
CTRL = "point,E,N,H,type\na,1,2,3,XYZ\nb,4,5,,XY\nc,,,7,Z\nd,1,1,1,CHECK\n"


def make(tmp_path, toml=TOML, ip=IP, ctrl=CTRL, ip_bytes=None):
    (tmp_path / "p.toml").write_text(toml)
    if ip_bytes is not None:
        (tmp_path / "ip.csv").write_bytes(ip_bytes)
    else:
        (tmp_path / "ip.csv").write_text(ip)
    (tmp_path / "c.csv").write_text(ctrl)
    return tmp_path / "p.toml"


def test_reads_control_types_and_keeps_ids_as_strings(tmp_path):
    p = read_project(make(tmp_path, ctrl=CTRL + "0012,1,2,3,XYZ\n12,1,2,3,xyz\n"))
    c = p.control
    assert c.type.tolist() == ["XYZ", "XY", "Z", "CHECK", "XYZ", "XYZ"]
    assert c.point.tolist()[-2:] == ["0012", "12"]
    assert np.isnan(c.enh[1, 2]) and np.isnan(c.enh[2, :2]).all()
    assert np.allclose(c.sigma[0], [0.02, 0.02, 0.04])  # [weights] defaults


def test_accepts_a_bom_and_crlf_line_ends(tmp_path):
    data = ("\ufeff" + IP.replace("\n", "\r\n")).encode("utf-8")
    p = read_project(make(tmp_path, ip_bytes=data))
    assert len(p.image_points.photo) == 12 and p.image_points.photo[0] == "1"


@pytest.mark.parametrize("bad, message", [
    ("photo,point,x,y\n1,a,0.1,zz\n", r"ip.csv, line 2: column 'y' should be a number, got 'zz'"),
    ("photo,point,x,y\n1,a,nan,1\n", r"ip.csv, line 2: column 'x' must be a finite number, got 'nan'"),
    ("photo,point,x\n1,a,0.1\n", r"ip.csv, line 1: the image points header lacks column\(s\) y"),
    ("photo;point;x;y\n1;a;0.1;2\n", r"separated by ;"),
    ("photo,point,x,y\n1,a,1,2\n1,a,1,2\n", r"line 3: point 'a' on photo '1' is measured twice \(also line 2\)"),
    ("photo,point,x,y\n1,a,1,\n", r"line 2: column 'y' is empty"),
])
def test_bad_image_tables_name_file_line_and_value(tmp_path, bad, message):
    with pytest.raises(InputError, match=message):
        read_project(make(tmp_path, ip=bad))


def test_bad_control_type_names_the_point(tmp_path):
    with pytest.raises(InputError, match=r"c.csv, line 2: type of 'a' must be one of XYZ, XY, Z, CHECK, got 'GCP'"):
        read_project(make(tmp_path, ctrl="point,E,N,H,type\na,1,2,3,GCP\n"))


def test_photo_without_measurements_is_named(tmp_path):
    toml = TOML.replace('photos = ["1", "2"]', 'photos = ["1", "2", "3"]')
    with pytest.raises(InputError, match=r"photo '3' of strip 'strip' has no measurements"):
        read_project(make(tmp_path, toml=toml))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(InputError, match="project file not found"):
        read_project(tmp_path / "nope.toml")
    (tmp_path / "x.toml").write_text("[project\nname=1")
    with pytest.raises(InputError, match="x.toml: not valid TOML"):
        read_project(tmp_path / "x.toml")


def test_cli_exit_codes_and_one_line_errors(tmp_path):
    env_py = sys.executable
    r = subprocess.run([env_py, "-m", "aerotri_core", "validate", str(make(tmp_path))], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    (tmp_path / "c.csv").write_text("point,E,N,H,type\na,1,2,x,XYZ\n")
    r = subprocess.run([env_py, "-m", "aerotri_core", "run", str(tmp_path / "p.toml"), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines()[-1] == "error: c.csv, line 2: column 'H' should be a number, got 'x'"
    assert "Traceback" not in r.stderr


def test_control_from_rows_replaces_the_table_with_the_same_checks():
    from aerotri_core import InputError as Err
    from aerotri_core import solve
    from aerotri_core.project import replace_control

    project = read_project(SAMPLE_PROJECT)
    rows = [{"point": str(p), "E": float(e[0]), "N": float(e[1]), "H": float(e[2]), "type": str(t)}
            for p, e, t in zip(project.control.point, project.control.enh, project.control.type)]
    rows[0]["type"] = "CHECK"
    derived = replace_control(project, rows, "layer 'gcp'", numbers=list(range(10, 10 + len(rows))))
    assert derived.control.type[0] == "CHECK" and project.control.type[0] != "CHECK"
    first = rows[0]["point"]
    check = next(p for p in solve(derived).points if p["point"] == first)
    assert check["type"] == "CHECK"
    bad = [dict(rows[0], type="XYZQ")]
    with pytest.raises(Err, match=r"layer 'gcp', feature 7: type of .* must be one of"):
        replace_control(project, bad, "layer 'gcp'", numbers=[7])
    with pytest.raises(Err, match=r"layer 'gcp', feature 3: column 'E' is empty"):
        replace_control(project, [dict(rows[0], E=None)], "layer 'gcp'", numbers=[3])
