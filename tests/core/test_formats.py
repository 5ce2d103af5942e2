"""Importers and exporters (docs/formats.md) against independent re-computations, through the
typed requests of ``aerotri_core.formats`` (``import_project``, ``export_solution``).

Control in the project CRS is checked against pyproj called here directly; orthority's
camera model is written out again here from its documentation and code (R = Rx·Ry·Rz camera
to world in PATB axes, the intrinsic matrix with (W − 1)/2, OpenCV's Brown distortion) and
must reproduce our collinearity; the Strasbourg block imported from DBAT's own files must
give the same solution as the project converted by hand.
"""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pyproj import CRS, Transformer

from aerotri_core import run, write_outputs
from aerotri_core.cli import main as aerotri
from aerotri_core.cli.import_ import request_from_argv
from aerotri_core.errors import InputError
from aerotri_core.formats import (
    BlockOptions,
    DbatImport,
    ExportRequest,
    GcpCsvImport,
    ImagePointsFile,
    OdmImport,
    PixelCamera,
    export_solution,
    import_project,
    solution_from_results,
)
from aerotri_core.formats.applanix import applanix_text, read_applanix
from aerotri_core.formats.grid import grid_angles_deg
from aerotri_core.formats.odm import odm_geo_text, read_geo_txt
from aerotri_core.formats.orthority import orthority_exterior_csv, orthority_interior_yaml, read_orthority_exterior
from aerotri_core.geometry import rotation
from aerotri_core.geometry.crs import utm_crs_for
from aerotri_core.geometry.frames import project_origin
from aerotri_core.imaging.refine import decentering_mm, radial_distortion_mm
from aerotri_core.project import Camera, CameraKind, read_project
from aerotri_core.simulation.simulate import SimOptions, simulate
from aerotri_core.solution import Solution

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
# shared/ sits beside the checkout (CI: a copy beside the clone)
DBAT = next((p for p in (ROOT.parent / "shared" / "data" / "dbat-sxb", Path("/work/shared/data/dbat-sxb"))
             if p.exists()), ROOT.parent / "shared" / "data" / "dbat-sxb")
SXB_HAND = ROOT / "tests" / "data" / "sxb"
CAMERA_ARGS = ["--focal-mm", "152.847", "--pixel-size-mm", "0.006", "--image-size-px", "8858", "12996",
               "--principal-point-mm", "0.012", "-0.008"]
CAMERA = PixelCamera(152.847, 0.006, (8858, 12996), principal_point_mm=(0.012, -0.008))
SXB_CAMERA = PixelCamera(123.9392, 0.006, (8858, 12996), principal_point_corner_mm=(26.577, 38.811))
SXB_CAMERA_ARGS = ["--focal-mm", "123.9392", "--pixel-size-mm", "0.006", "--image-size-px", "8858", "12996",
                   "--principal-point-corner-mm", "26.577", "38.811"]


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def by(table: list[dict], key: str) -> dict[str, dict]:
    return {r[key]: r for r in table}


def fnum(text: str) -> float:
    return float(text) if text != "" else math.nan


def toml(path: Path) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)


# ---------------------------------------------------------------------------------------
# orthority's frame camera, written out again (docs/background/coordinates.rst, camera.py)


def rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def orthority_pixels(interior: dict, ext: dict, world_xyz: np.ndarray) -> np.ndarray:
    """(j, i) pixel coordinates (origin at the centre of the top-left pixel) of world points."""
    o, p, k = (math.radians(ext[c]) for c in ("omega", "phi", "kappa"))
    r = rx(o) @ ry(p) @ rz(k) @ np.diag([1.0, -1.0, -1.0])  # PATB → OpenCV camera axes
    xc = (world_xyz - np.array([ext["x"], ext["y"], ext["z"]])) @ r  # R.T (X − T), row-wise
    xn, yn = xc[:, 0] / xc[:, 2], xc[:, 1] / xc[:, 2]
    if interior["type"] == "brown":
        k1, k2, k3 = interior["k1"], interior["k2"], interior["k3"]
        p1, p2 = interior["p1"], interior["p2"]
        r2 = xn**2 + yn**2
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        xn, yn = (xn * radial + 2 * p1 * xn * yn + p2 * (r2 + 2 * xn**2),
                  yn * radial + p1 * (r2 + 2 * yn**2) + 2 * p2 * xn * yn)
    im = np.array(interior["im_size"], dtype=float)
    f = interior["focal_len"] * im / np.array(interior["sensor_size"])
    c = (im - 1) / 2 + im.max() * np.array([interior["cx"], interior["cy"]])
    return np.column_stack([f[0] * xn + c[0], f[1] * yn + c[1]])


def load_yaml(path: Path) -> dict:
    """orthority reads its YAML with PyYAML; without it, the two-level subset aerotri writes."""
    text = path.read_text(encoding="utf-8")
    try:
        import yaml
    except ImportError:
        return _simple_yaml(text)
    return yaml.safe_load(text)


def _simple_yaml(text: str) -> dict:
    def value(v: str):
        v = v.strip()
        if v.startswith("["):
            return [value(x) for x in v[1:-1].split(",")]
        try:
            return int(v)
        except ValueError:
            pass
        try:
            return float(v)
        except ValueError:
            return v

    out: dict = {}
    for line in text.splitlines():
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        key, _, rest = line.strip().partition(":")
        if not line.startswith(" "):
            current = out.setdefault(key.strip('"'), {})
        else:
            current[key] = value(rest)
    return out


def test_our_angles_are_orthoritys_matrix_transposed():
    for o, p, k in [(0.1, -0.2, 0.3), (-1.0, 0.5, 2.9), (0.0, 0.0, -1.2)]:
        assert np.allclose(rotation.matrix(o, p, k).T, rx(o) @ ry(p) @ rz(k), atol=1e-15)


# ---------------------------------------------------------------------------------------
# Strasbourg: DBAT's own files vs the project converted by hand


@pytest.fixture(scope="module")
def sxb_import(tmp_path_factory):
    if not DBAT.exists():
        pytest.skip(f"{DBAT} (DBAT's Strasbourg files) is not on this machine")
    out = tmp_path_factory.mktemp("sxb_import")
    result = import_project(DbatImport(DBAT / "sxb-control.txt", (ImagePointsFile(DBAT / "markpts.txt", 0.5),
                                                                  ImagePointsFile(DBAT / "smartpts.txt", 1.0)),
                                       out, SXB_CAMERA, check=("351", "410")))
    assert [p.name for p in result.written] == ["project.toml", "image_points.csv", "control.csv"]
    assert result.project_path == out / "project.toml" and result.format == "dbat"
    return out


def test_sxb_import_tables_equal_the_hand_conversion(sxb_import):
    if not (SXB_HAND / "project.toml").exists():
        pytest.skip("tests/data/sxb (the hand-converted Strasbourg project) does not exist yet")
    mine, hand = toml(sxb_import / "project.toml"), toml(SXB_HAND / "project.toml")
    assert mine["project"]["crs"] == hand["project"]["crs"] == "LOCAL"
    for key in ("focal_length_mm", "pixel_size_mm", "image_size_px"):
        assert mine["camera"][key] == hand["camera"][key]
    assert mine["camera"]["principal_point_mm"] == pytest.approx(hand["camera"]["principal_point_mm"], abs=1e-12)
    assert mine["corrections"] == {"refraction": False, "earth_curvature": False} == hand["corrections"]
    a, b = by(rows(sxb_import / "control.csv"), "point"), by(rows(SXB_HAND / "control.csv"), "point")
    assert a.keys() == b.keys()
    for pid, r in b.items():
        assert a[pid]["type"] == r["type"]
        assert [fnum(a[pid][c]) for c in ("E", "N", "H", "sigma_E", "sigma_N", "sigma_H")] == \
               [fnum(r[c]) for c in ("E", "N", "H", "sigma_E", "sigma_N", "sigma_H")]
    key = lambda r: (r["photo"], r["point"])  # noqa: E731
    a, b = {key(r): r for r in rows(sxb_import / "image_points.csv")}, \
        {key(r): r for r in rows(SXB_HAND / "image_points.csv")}
    assert a.keys() == b.keys() and len(a) == 1196
    assert all([fnum(a[k][c]) for c in ("x", "y", "sigma")] == [fnum(b[k][c]) for c in ("x", "y", "sigma")]
               for k in b)


@pytest.fixture(scope="module")
def sxb_solutions(sxb_import):
    if not (SXB_HAND / "project.toml").exists():
        pytest.skip("tests/data/sxb (the hand-converted Strasbourg project) does not exist yet")
    return run(sxb_import / "project.toml", method="bundle"), run(SXB_HAND / "project.toml", method="bundle")


@pytest.mark.parametrize("table,key", [("points", "point"), ("photos", "photo")])
def test_sxb_import_gives_the_same_solution(sxb_solutions, table, key):
    mine, hand = (by(s.table(table), key) for s in sxb_solutions)
    assert mine.keys() == hand.keys() and len(mine) >= 5
    for k, h in hand.items():
        for col, v in h.items():
            if isinstance(v, float) and math.isfinite(v):
                assert mine[k][col] == pytest.approx(v, abs=1e-6), (table, k, col)
    assert sxb_solutions[0].report["sigma0"] == pytest.approx(sxb_solutions[1].report["sigma0"], abs=1e-9)


def test_sxb_import_from_the_command_line_writes_the_same_bytes(sxb_import, tmp_path, capsys):
    out = tmp_path / "cli"
    assert aerotri(["import", "photomodeler", str(DBAT / "sxb-control.txt"),
                    "--image-points", f"{DBAT / 'markpts.txt'}:0.5", "--image-points", f"{DBAT / 'smartpts.txt'}:1.0",
                    "--check", "351,410", *SXB_CAMERA_ARGS, "--out", str(out)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "import photomodeler: project CRS LOCAL"
    assert err[-1] == f"import photomodeler: wrote project.toml, image_points.csv, control.csv to {out}"
    for name in ("project.toml", "image_points.csv", "control.csv"):
        assert (out / name).read_bytes() == (sxb_import / name).read_bytes(), name


def test_command_line_builds_the_typed_request():
    assert request_from_argv(["dbat", "c.txt", "--image-points", "m.txt:0.5", "--image-points", "s.txt",
                              "--check", "351, 410", *SXB_CAMERA_ARGS, "--out", "o", "--strip", "A=1,2",
                              "--strip", "B=3", "--no-refraction", "--method", "strip"]) == DbatImport(
        "c.txt", [ImagePointsFile("m.txt", 0.5), ImagePointsFile("s.txt")], "o", SXB_CAMERA, check=("351", "410"),
        block=BlockOptions(strips=[("A", ["1", "2"]), ("B", ["3"])], refraction=False, method="strip"))
    assert request_from_argv(["photomodeler", "c.txt", "--out", "o"]) == DbatImport("c.txt", (), "o")
    assert request_from_argv(["odm", "g.txt", "--geo", "geo.txt", *CAMERA_ARGS, "--crs", "EPSG:32617",
                              "--image-sigma-px", "2", "--check-prefix", "CP", "--force", "--radial-k", "0", "1e-8",
                              "--flying-height-m", "1700", "--name", "n", "--out", "o"]) == OdmImport(
        Path("g.txt"), Path("o"), PixelCamera(152.847, 0.006, (8858, 12996), (0.012, -0.008), radial_k=(0.0, 1e-8)),
        geo=Path("geo.txt"), crs="EPSG:32617", check_prefix="CP", force=True,
        block=BlockOptions(image_sigma_px=2.0, flying_height_m=1700.0, name="n"))
    assert request_from_argv(["gcpcsv", "g.csv", "--input-crs", "EPSG:4326", "--out", "o"]) == GcpCsvImport(
        "g.csv", "o", input_crs="EPSG:4326")
    with pytest.raises(InputError, match=r"--strip 'A': expected NAME=PHOTO,PHOTO"):
        request_from_argv(["odm", "g.txt", "--strip", "A", "--out", "o"])
    with pytest.raises(InputError, match=r"--image-points m.txt:-1: the sigma after ':' must be a positive"):
        request_from_argv(["dbat", "c.txt", "--image-points", "m.txt:-1", "--out", "o"])


def test_principal_point_from_the_sensor_corner(sxb_import):
    assert toml(sxb_import / "project.toml")["camera"]["principal_point_mm"] == pytest.approx([0.003, 0.177],
                                                                                             abs=1e-12)


# ---------------------------------------------------------------------------------------
# OpenDroneMap gcp_list.txt and geo.txt on a simulated digital block


@pytest.fixture(scope="module")
def block(tmp_path_factory):
    d = tmp_path_factory.mktemp("digital_block")
    res = simulate(SimOptions(camera="digital", n_photos=4, n_strips=2, distortion=False, refraction=False,
                              noise_um=0.0, lon_deg=-85.0, seed=3), d)
    assert res.crs == "EPSG:32616"
    return res


def write_gcp_list(path: Path, block, header: str, to_crs: str | None, named: bool = True) -> None:
    """Every image point of the block as a GCP observation (OpenSfM pixels: centre of the top-left pixel)."""
    truth = {r["point"]: [float(r[c]) for c in "ENH"] for r in rows(block.truth_points_path)}
    tr = Transformer.from_crs(block.crs, to_crs, always_xy=True) if to_crs else None
    lines = [header]
    for r in rows(block.image_points_path):
        e, n, h = truth[r["point"]]
        x, y = tr.transform(e, n) if tr else (e, n)
        name = f" P{r['point']} extra" if named else ""  # after the gcp_name: extras, ignored
        lines.append(f"{x!r}\t{y!r} {h!r} {float(r['x']) - 0.5!r} {float(r['y']) - 0.5!r} "
                     f"IMG_{r['photo']}.JPG{name}")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def write_geo_txt(path: Path, block) -> None:
    tr = Transformer.from_crs(block.crs, "EPSG:4326", always_xy=True)
    lines = ["# camera positions", "EPSG:4326"]
    for r in rows(block.truth_photos_path):
        lon, lat = tr.transform(float(r["E"]), float(r["N"]))
        lines.append(f"IMG_{r['photo']}.JPG {lon!r} {lat!r} {float(r['H'])!r} 12.0 0.0 0.0 0.05 0.1")
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


NO_REFRACTION = BlockOptions(refraction=False)


def import_odm(tmp: Path, gcp: Path, block: BlockOptions = NO_REFRACTION, **request) -> Path:
    out = tmp / f"project_{gcp.stem}"
    result = import_project(OdmImport(gcp, out, CAMERA, block=block, **request))
    assert result.project_path == out / "project.toml"
    return out


def test_odm_wgs84_control_is_in_the_utm_zone_of_the_points(tmp_path, block):
    gcp = tmp_path / "gcp_wgs84.txt"
    write_gcp_list(gcp, block, "EPSG:4326", "EPSG:4326")
    check = "P" + rows(block.image_points_path)[0]["point"]
    out = import_odm(tmp_path, gcp, check=(check,))
    assert toml(out / "project.toml")["project"]["crs"] == "EPSG:32616"
    lonlat = {}
    for line in gcp.read_text().splitlines()[1:]:
        f = line.split()
        lonlat[f[6]] = (float(f[0]), float(f[1]), float(f[2]))
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True)
    truth = by(rows(block.truth_points_path), "point")
    control = by(rows(out / "control.csv"), "point")
    assert control.keys() == lonlat.keys()
    for pid, (lon, lat, h) in lonlat.items():
        e, n = to_utm.transform(lon, lat)
        c = control[pid]
        assert (fnum(c["E"]), fnum(c["N"]), fnum(c["H"])) == pytest.approx((e, n, h), abs=1e-9)
        assert fnum(c["E"]) == pytest.approx(float(truth[pid[1:]]["E"]), abs=1e-6)
        assert fnum(c["N"]) == pytest.approx(float(truth[pid[1:]]["N"]), abs=1e-6)
        assert c["type"] == ("CHECK" if pid == check else "XYZ")


def test_odm_utm_control_as_given_or_transformed_by_pyproj(tmp_path, block):
    gcp = tmp_path / "gcp_utm.txt"
    write_gcp_list(gcp, block, "WGS84 UTM 16N", None, named=False)
    truth = {(r["E"], r["N"]): r for r in rows(block.truth_points_path)}
    out = import_odm(tmp_path, gcp)
    assert toml(out / "project.toml")["project"]["crs"] == "EPSG:32616"
    control = rows(out / "control.csv")
    assert len(control) == len(truth) and all(r["point"].startswith("GCP") for r in control)
    for c in control:
        t = min(truth.values(), key=lambda r: abs(float(r["E"]) - fnum(c["E"])) + abs(float(r["N"]) - fnum(c["N"])))
        assert [fnum(c[k]) for k in "ENH"] == [float(t[k]) for k in "ENH"]  # copied, not transformed
    out17 = import_odm(tmp_path / "z17", gcp, crs="EPSG:32617")
    tr = Transformer.from_crs("EPSG:32616", "EPSG:32617", always_xy=True)
    for c16, c17 in zip(control, rows(out17 / "control.csv")):
        e, n = tr.transform(fnum(c16["E"]), fnum(c16["N"]))
        assert (fnum(c17["E"]), fnum(c17["N"]), fnum(c17["H"])) == pytest.approx((e, n, fnum(c16["H"])), abs=1e-9)


def test_odm_image_points_and_geo_txt(tmp_path, block):
    gcp, geo = tmp_path / "gcp_list.txt", tmp_path / "geo.txt"
    write_gcp_list(gcp, block, "+proj=longlat +datum=WGS84 +no_defs", "EPSG:4326")
    write_geo_txt(geo, block)
    out = import_odm(tmp_path, gcp, geo=geo)
    measured = {(f"IMG_{r['photo']}.JPG", f"P{r['point']}"): r for r in rows(block.image_points_path)}
    imported = {(r["photo"], r["point"]): r for r in rows(out / "image_points.csv")}
    assert imported.keys() == measured.keys()
    for k, r in measured.items():
        assert fnum(imported[k]["x"]) == pytest.approx(float(r["x"]), abs=1e-9)
        assert fnum(imported[k]["y"]) == pytest.approx(float(r["y"]), abs=1e-9)
        assert fnum(imported[k]["sigma"]) == 1.0
    truth = by(rows(block.truth_photos_path), "photo")
    photos = by(rows(out / "photos.csv"), "photo")
    assert photos.keys() == {f"IMG_{p}.JPG" for p in truth}
    for name, r in photos.items():
        t = truth[name[4:-4]]
        assert [fnum(r[c]) for c in "ENH"] == pytest.approx([float(t[c]) for c in "ENH"], abs=1e-6)
        assert (fnum(r["sigma_xy_m"]), fnum(r["sigma_h_m"])) == (0.05, 0.1)
    proj = toml(out / "project.toml")
    assert proj["measurements"]["photos"] == "photos.csv"
    mean_h = np.mean([float(t["H"]) for t in truth.values()])
    assert proj["strips"][0]["flying_height_m"] == pytest.approx(mean_h, abs=1e-3)  # the GNSS heights
    # the imported project solves, and gives the truth back
    solution = run(out / "project.toml")
    for p in solution.photos:
        t = truth[p["photo"][4:-4]]
        assert [p[c] for c in "ENH"] == pytest.approx([float(t[c]) for c in "ENH"], abs=1e-4)


def test_flying_height_from_the_image_scale(tmp_path, block):
    gcp = tmp_path / "gcp_list.txt"
    write_gcp_list(gcp, block, "EPSG:32616", None)
    strip = tuple(f"IMG_{p}.JPG" for p in ("1001", "1002", "1003", "1004"))
    out = import_odm(tmp_path, gcp, BlockOptions(refraction=False, strips=(("A", strip),), method="strip"))
    proj = toml(out / "project.toml")
    assert proj["project"]["method"] == "strip"
    assert [s["name"] for s in proj["strips"]] == ["A"]
    mean_h = np.mean([float(r["H"]) for r in rows(block.truth_photos_path)])
    assert proj["strips"][0]["flying_height_m"] == pytest.approx(mean_h, rel=0.05)


def test_utm_zone_choice():
    assert utm_crs_for(-85.0, 40.0) == "EPSG:32616"
    assert utm_crs_for(7.75, 48.58) == "EPSG:32632"
    assert utm_crs_for(5.3, 60.4) == "EPSG:32632"  # Norway
    assert utm_crs_for(-70.6, -33.4) == "EPSG:32719"
    assert utm_crs_for(179.9, 10.0) == "EPSG:32660"


# ---------------------------------------------------------------------------------------
# GCP CSV


GCP_VARIANTS = {
    "name_xyz.csv": ("name,x,y,z,sx,sy,sz", ",", lambda r: [r["point"], r["E"], r["N"], r["H"], "0.01", "0.02",
                                                              "0.03"]),
    "point_enh.csv": ("point;E;N;H;sigma_xy;sigma_h", ";",
                      lambda r: [r["point"], r["E"].replace(".", ","), r["N"], r["H"], "0,015", "0.03"]),
    "tabs.txt": ("Point ID\tEasting\tNorthing\tElevation\tType", "\t",
                 lambda r: [r["point"], r["E"], r["N"], r["H"], r["type"]]),
}


@pytest.mark.parametrize("name", list(GCP_VARIANTS))
def test_gcpcsv_round_trip(tmp_path, block, name):
    header, sep, make = GCP_VARIANTS[name]
    original = rows(block.control_path)
    (tmp_path / name).write_text("\n".join([f"# GCPs {name}", header] + [sep.join(make(r)) for r in original]) + "\n",
                                 encoding="utf-8")
    result = import_project(GcpCsvImport(tmp_path / name, tmp_path / "p"))
    assert [p.name for p in result.written] == ["control.csv"] and result.project_path is None
    got = by(rows(tmp_path / "p" / "control.csv"), "point")
    assert list(got) == [r["point"] for r in original]
    for r in original:
        g = got[r["point"]]
        assert [fnum(g[c]) for c in "ENH"] == [float(r[c]) for c in "ENH"]
        sig = [fnum(g[c]) for c in ("sigma_E", "sigma_N", "sigma_H")]
        expected = {"name_xyz.csv": [0.01, 0.02, 0.03], "point_enh.csv": [0.015, 0.015, 0.03]}.get(name)
        if expected:
            assert sig == expected
            assert g["type"] == "XYZ"
        else:
            assert all(math.isnan(s) for s in sig) and g["type"] == r["type"]


def test_gcpcsv_lonlat_into_an_existing_project(tmp_path, block):
    tr = Transformer.from_crs(block.crs, "EPSG:4326", always_xy=True)
    lines = ["label,longitude,latitude,altitude,horz_acc,vert_acc"]
    for r in rows(block.control_path):
        lon, lat = tr.transform(float(r["E"]), float(r["N"]))
        lines.append(f"{r['point']},{lon!r},{lat!r},{r['H']},0.02,0.05")
    (tmp_path / "gcps.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "project.toml").write_text('[project]\ncrs = "EPSG:32617"\n', encoding="utf-8")
    (proj / "control.csv").write_text("point,E,N,H,type\n", encoding="utf-8")
    with pytest.raises(InputError, match="--force"):
        import_project(GcpCsvImport(tmp_path / "gcps.csv", proj))
    check = rows(block.control_path)[0]["point"]
    result = import_project(GcpCsvImport(tmp_path / "gcps.csv", proj, force=True, check=(check,)))
    assert result.notes[0] == "CRS EPSG:32617" and result.project_path == proj / "project.toml"
    to17 = Transformer.from_crs("EPSG:4326", "EPSG:32617", always_xy=True)
    got = by(rows(proj / "control.csv"), "point")
    for line in lines[1:]:
        pid, lon, lat, h, _, _ = line.split(",")
        e, n = to17.transform(float(lon), float(lat))
        assert (fnum(got[pid]["E"]), fnum(got[pid]["N"]), fnum(got[pid]["H"])) == pytest.approx(
            (e, n, float(h)), abs=1e-9)
        assert (fnum(got[pid]["sigma_E"]), fnum(got[pid]["sigma_H"])) == (0.02, 0.05)
    assert got[check]["type"] == "CHECK"


# ---------------------------------------------------------------------------------------
# exporters


ORTHO = ("x", "y", "z", "omega", "phi", "kappa")


def read_orthority_exterior_text(tmp: Path, text: str) -> list[dict]:
    (tmp / "direct.csv").write_text(text, encoding="utf-8")
    return read_orthority_exterior(tmp / "direct.csv")


def truth_solution(block) -> Solution:
    """The block's truth as a Solution (angles relative to ENU at the project origin)."""
    control = np.array([[float(r[c]) for c in "ENH"] for r in rows(block.control_path)])
    o = project_origin(control)
    photos = [{"photo": r["photo"], **{c: float(r[c]) for c in ("E", "N", "H", "omega_deg", "phi_deg", "kappa_deg")},
               "sigma_E": 0.01, "sigma_N": 0.03, "sigma_H": 0.02} for r in rows(block.truth_photos_path)]
    return Solution(name="truth", method="bundle", crs=block.crs, crs_wkt=CRS(block.crs).to_wkt(), photos=photos,
                    report={"crs": block.crs, "origin": {"E": o[0], "N": o[1], "H": o[2]}})


def test_orthority_in_utm_reproduces_the_images(tmp_path, block):
    """orthority's model on UTM coordinates gives the simulated pixels back; without the grid
    convergence (about 1.3° here) the error would be hundreds of pixels."""
    solution = truth_solution(block)
    project = read_project(block.project_path)
    written = export_solution(ExportRequest("orthority", solution, tmp_path, project))
    assert [p.name for p in written] == ["exterior.csv", "exterior.prj", "interior.yaml"]
    interior = load_yaml(tmp_path / "interior.yaml")["default"]
    assert interior["type"] == "pinhole"
    ext = by(read_orthority_exterior(tmp_path / "exterior.csv"), "filename")
    assert CRS((tmp_path / "exterior.prj").read_text()).equals(CRS(block.crs))
    truth = {r["point"]: [float(r[c]) for c in "ENH"] for r in rows(block.truth_points_path)}
    errors, naive = [], []
    for r in rows(block.image_points_path):
        e = ext[r["photo"]]
        assert e["camera"] == "default"
        ji = orthority_pixels(interior, e, np.array([truth[r["point"]]]))[0]
        measured = np.array([float(r["x"]) - 0.5, float(r["y"]) - 0.5])
        errors.append(np.abs(ji - measured).max())
        t = by(solution.photos, "photo")[r["photo"]]
        unconverted = dict(e, omega=t["omega_deg"], phi=t["phi_deg"], kappa=t["kappa_deg"])
        naive.append(np.abs(orthority_pixels(interior, unconverted, np.array([truth[r["point"]]]))[0] - measured).max())
    # what remains is orthority's flat-earth reading of a projected CRS (earth curvature, scale factor)
    assert max(errors) < 1.0  # 0.48 px here
    assert max(naive) > 100.0


def test_orthority_local_is_exactly_our_collinearity(tmp_path, sxb_solutions):
    """In a LOCAL project (Strasbourg) orthority's model and ours are the same, to the 1e-5 px that
    the file's micrometre positions allow."""
    solution = sxb_solutions[0]
    project = read_project(SXB_HAND / "project.toml")
    export_solution(ExportRequest("orthority", solution, tmp_path, project))
    assert not (tmp_path / "exterior.prj").exists()
    interior = load_yaml(tmp_path / "interior.yaml")["default"]
    ext = by(read_orthority_exterior(tmp_path / "exterior.csv"), "filename")
    cam = project.cameras["default"]
    w, h = cam.image_size_px
    points = by(solution.points, "point")
    measured = {(r["photo"], r["point"]): r for r in rows(SXB_HAND / "image_points.csv")}
    worst, worst_measured = 0.0, 0.0
    for p in solution.photos:
        e = ext[p["photo"]]
        assert [e[c] for c in ("omega", "phi", "kappa")] == pytest.approx(
            [p["omega_deg"], p["phi_deg"], p["kappa_deg"]], abs=1e-9)  # LOCAL: no change of axes
        ids = [q for (ph, q) in measured if ph == p["photo"] and q in points]
        xyz = np.array([[points[q][c] for c in "ENH"] for q in ids])
        a = rotation.matrix(*np.radians([p["omega_deg"], p["phi_deg"], p["kappa_deg"]]))
        d = (xyz - np.array([p["E"], p["N"], p["H"]])) @ a.T
        x_mm = -cam.focal_length_mm * d[:, 0] / d[:, 2] + cam.principal_point_mm[0]
        y_mm = -cam.focal_length_mm * d[:, 1] / d[:, 2] + cam.principal_point_mm[1]
        ours = np.column_stack([x_mm / cam.pixel_size_mm + w / 2 - 0.5, h / 2 - y_mm / cam.pixel_size_mm - 0.5])
        theirs = orthority_pixels(interior, e, xyz)
        worst = max(worst, float(np.abs(theirs - ours).max()))
        obs = np.array([[float(measured[(p["photo"], q)][c]) - 0.5 for c in "xy"] for q in ids])
        worst_measured = max(worst_measured, float(np.abs(theirs - obs).max()))
    assert worst < 1e-5
    assert worst_measured < 10.0  # the residuals of the adjustment (sigma 0.5–1 px)


def test_orthority_brown_is_our_distortion_exactly():
    cam = Camera(name="c", focal_length_mm=35.0, principal_point_mm=np.array([0.05, -0.03]),
                 kind=CameraKind.DIGITAL, pixel_size_mm=0.004, image_size_px=(6000, 4000),
                 radial_k=np.array([1.5e-4, -8e-5, 4e-8, -1e-11]), decentering_p=np.array([3e-6, -2e-6]))
    path = Path(__file__).parent / "_brown.yaml"
    try:
        path.write_text(orthority_interior_yaml({"c": cam}), encoding="utf-8")
        interior = load_yaml(path)["c"]
    finally:
        path.unlink(missing_ok=True)
    assert interior["type"] == "brown" and isinstance(interior["k3"], float)
    rng = np.random.default_rng(1)
    ideal = rng.uniform([-11.0, -7.5], [11.0, 7.5], (50, 2))  # photo mm from the principal point
    r = np.hypot(ideal[:, 0], ideal[:, 1])
    observed = ideal + ideal * (radial_distortion_mm(cam, r) / r)[:, None] + decentering_mm(cam, ideal)
    col = (observed[:, 0] + cam.principal_point_mm[0]) / cam.pixel_size_mm + 3000.0
    row = 2000.0 - (observed[:, 1] + cam.principal_point_mm[1]) / cam.pixel_size_mm
    rays = np.column_stack([ideal, np.full(50, -cam.focal_length_mm)])  # camera at 0 looking down −z
    ext = {"x": 0.0, "y": 0.0, "z": 0.0, "omega": 0.0, "phi": 0.0, "kappa": 0.0}
    ji = orthority_pixels(interior, ext, rays)
    assert np.abs(ji - np.column_stack([col - 0.5, row - 0.5])).max() < 1e-8


def test_orthority_radial_table_is_fitted():
    cam = Camera(name="t", focal_length_mm=100.0, principal_point_mm=np.zeros(2), kind=CameraKind.DIGITAL,
                 pixel_size_mm=0.005, image_size_px=(10000, 8000),
                 radial_radius_mm=np.array([5.0, 10.0, 15.0, 20.0, 25.0, 32.0]),
                 radial_dr_um=np.array([0.5, 1.5, 2.0, 1.0, -1.0, -4.0]))
    text = orthority_interior_yaml({"t": cam})
    assert "type: brown" in text and "largest difference" in text
    film = Camera(name="f", focal_length_mm=152.0, principal_point_mm=np.zeros(2), kind=CameraKind.FILM)
    with pytest.raises(InputError, match="not a digital camera"):
        orthority_interior_yaml({"f": film})


def test_orthority_csv_write_read(tmp_path, block):
    solution = truth_solution(block)
    text = orthority_exterior_csv(solution)
    assert text.splitlines()[0] == "filename,x,y,z,omega,phi,kappa"
    (tmp_path / "e.csv").write_text(text, encoding="utf-8")
    back = read_orthority_exterior(tmp_path / "e.csv")
    angles = grid_angles_deg(solution)
    for r, p, a in zip(back, solution.photos, angles):
        assert r["filename"] == p["photo"]
        assert [r[c] for c in "xyz"] == pytest.approx([p[c] for c in "ENH"], abs=1e-6)
        assert [r[c] for c in ("omega", "phi", "kappa")] == pytest.approx(list(a), abs=1e-9)


def test_grid_kappa_is_the_meridian_convergence(block):
    """A level camera at the origin, x east: in grid axes it is turned by the convergence (east
    of the central meridian, true east points left of grid east: kappa = +gamma)."""
    from pyproj import Proj

    s = truth_solution(block)
    o = s.report["origin"]
    s.photos = [{"photo": "p", "E": o["E"], "N": o["N"], "H": o["H"] + 1500.0, "omega_deg": 0.0, "phi_deg": 0.0,
                 "kappa_deg": 0.0}]
    lon, lat = Transformer.from_crs(block.crs, "EPSG:4326", always_xy=True).transform(o["E"], o["N"])
    gamma = Proj(block.crs).get_factors(lon, lat).meridian_convergence  # grid north from true north
    omega, phi, kappa = grid_angles_deg(s)[0]
    assert abs(omega) < 1e-4 and abs(phi) < 1e-4  # 1500 m up: the vertical changes by nothing here
    assert abs(gamma) > 1.0
    assert kappa == pytest.approx(gamma, abs=1e-6)
    # independently: the camera's x axis (true east) has this grid bearing
    e2, n2 = Transformer.from_crs("EPSG:4326", block.crs, always_xy=True).transform(lon + 1e-5, lat)
    east_grid = math.degrees(math.atan2(n2 - o["N"], e2 - o["E"]))
    r = rx(math.radians(omega)) @ ry(math.radians(phi)) @ rz(math.radians(kappa))  # camera → grid
    assert math.degrees(math.atan2(r[1, 0], r[0, 0])) == pytest.approx(east_grid, abs=1e-4)


def test_applanix_write_read(tmp_path, block):
    solution = truth_solution(block)
    export_solution(ExportRequest("applanix", solution, tmp_path))
    text = (tmp_path / "exterior_applanix.txt").read_text()
    assert text.splitlines()[0] == "(position in Meters, orientation in Degrees, lat, long in Deg)"
    assert text.splitlines()[1].split("\t")[:3] == ["ID", "# EVENT", "TIME(s)"]
    back = read_applanix(tmp_path / "exterior_applanix.txt")
    angles = grid_angles_deg(solution)
    to_ll = Transformer.from_crs(block.crs, "EPSG:4326", always_xy=True)
    for k, (r, p, a) in enumerate(zip(back, solution.photos, angles)):
        assert (r["id"], r["event"], r["time"]) == (p["photo"], k + 1, 0.0)
        assert [r["easting"], r["northing"], r["height"]] == pytest.approx([p[c] for c in "ENH"], abs=1e-4)
        assert [r["omega"], r["phi"], r["kappa"]] == pytest.approx(list(a), abs=1e-8)
        lon, lat = to_ll.transform(p["E"], p["N"])
        assert (r["lat"], r["long"]) == pytest.approx((lat, lon), abs=1e-9)
    assert "EASTING" in applanix_text(solution)


def test_odm_geo_export_imports_back(tmp_path, block):
    solution = truth_solution(block)
    export_solution(ExportRequest("odm-geo", solution, tmp_path))
    crs, back = read_geo_txt(tmp_path / "geo.txt")
    assert crs == "EPSG:32616"
    for r, p in zip(back, solution.photos):
        assert r.image == p["photo"]
        assert list(r.xyz) == pytest.approx([p[c] for c in "ENH"], abs=1e-6)
        assert (r.horizontal_m, r.vertical_m) == pytest.approx((math.sqrt((0.01**2 + 0.03**2) / 2), 0.02), abs=1e-6)
    local = truth_solution(block)
    local.crs = "LOCAL"
    with pytest.raises(InputError, match="LOCAL"):
        odm_geo_text(local)


def test_export_command_reads_a_result_folder(tmp_path, sxb_solutions):
    solution = sxb_solutions[1]
    write_outputs(solution, tmp_path / "result")
    back = solution_from_results(tmp_path / "result")
    assert [p["photo"] for p in back.photos] == [p["photo"] for p in solution.photos]
    export_solution(ExportRequest("orthority", tmp_path / "result", tmp_path / "o", SXB_HAND / "project.toml"))
    direct = by(read_orthority_exterior_text(tmp_path, orthority_exterior_csv(solution)), "filename")
    for r in read_orthority_exterior(tmp_path / "o" / "exterior.csv"):  # photos.csv has 6 decimals
        assert r["camera"] == "default"
        d = direct[r["filename"]]
        assert [r[c] for c in ORTHO] == pytest.approx([d[c] for c in ORTHO], abs=2e-6)
    assert (tmp_path / "o" / "interior.yaml").exists()
    assert aerotri(["export", "applanix", str(tmp_path / "result"), "--out", str(tmp_path / "o")]) == 0
    assert len(read_applanix(tmp_path / "o" / "exterior_applanix.txt")) == 5
    with pytest.raises(InputError, match="not a result folder"):
        export_solution(ExportRequest("applanix", tmp_path, tmp_path / "o"))
    with pytest.raises(InputError, match="unknown export format 'pix4d'; one of orthority, applanix, odm-geo"):
        export_solution(ExportRequest("pix4d", solution, tmp_path / "o"))


# ---------------------------------------------------------------------------------------
# errors name the file and the line


def _odm(tmp: Path, text: str, name: str = "gcp_list.txt", **request):
    (tmp / name).write_text(text, encoding="utf-8")
    return import_project(OdmImport(tmp / name, tmp / "out", CAMERA, **request))


@pytest.mark.parametrize("text,message", [
    ("EPSG:32616\n# comment\n1 2 3 4 5\n", r"gcp_list.txt, line 3: 5 field\(s\); expected geo_x"),
    ("EPSG:32616\n1 2 x 4 5 a.jpg\n", r"gcp_list.txt, line 2: geo_z should be a number, got 'x'"),
    ("EPSG:32616\n1 2 3 4 inf a.jpg\n", r"gcp_list.txt, line 2: im_y must be a finite number"),
    ("670000 4429000 200 10 20 a.jpg\n", r"gcp_list.txt, line 1: the first line must name the CRS"),
    ("NOT A CRS\n1 2 3 4 5 a.jpg\n", r"gcp_list.txt, line 1: 'NOT A CRS' is not a CRS"),
    ("EPSG:32616\n1 2 3 4 5 a.jpg G1\n1 2 4 4 5 b.jpg G1\n", r"gcp_list.txt, line 3: GCP 'G1' has coordinates"),
    ("EPSG:32616\n1 2 3 4 5 a.jpg G1\n1 2 3 6 7 a.jpg G1\n", r"gcp_list.txt, line 3: GCP 'G1' is measured twice"),
    ("EPSG:4258\n7.7 48.6 150 4 5 a.jpg\n", r"geographic on European Terrestrial .*--crs"),
])
def test_gcp_list_errors(tmp_path, text, message):
    with pytest.raises(InputError, match=message):
        _odm(tmp_path, text)


def test_geo_txt_errors(tmp_path):
    (tmp_path / "geo.txt").write_text("EPSG:4326\nIMG_1.JPG -85.0 40.0 1700 0 0 0 0.05 x\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"geo.txt, line 2: vert_acc should be a number"):
        _odm(tmp_path, "EPSG:32616\n670000 4429000 200 10 20 IMG_1.JPG\n", geo=tmp_path / "geo.txt")
    (tmp_path / "geo.txt").write_text("EPSG:4326\nIMG_1.JPG -85.0\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"geo.txt, line 2: 2 field\(s\); expected image_name geo_x geo_y"):
        _odm(tmp_path, "EPSG:32616\n670000 4429000 200 10 20 IMG_1.JPG\n", geo=tmp_path / "geo.txt")


def test_odm_without_a_camera_says_which_options(tmp_path):
    (tmp_path / "gcp_list.txt").write_text("EPSG:32616\n670000 4429000 200 10 20 a.jpg\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"--focal-mm --pixel-size-mm --image-size-px"):
        import_project(OdmImport(tmp_path / "gcp_list.txt", tmp_path / "out"))


@pytest.mark.parametrize("control,points,message", [
    ("# id, label, X, Y, Z, sX, sY, sZ\n1, a, 1, 2, 3, 0.1, 0.1\n", "1, 1, 10, 20\n",
     r"control.txt, line 2: 7 field\(s\); expected id, label, X, Y, Z, sX, sY, sZ"),
    ("1, a, 1, 2, 3, 0.1, 0.1, -1\n", "1, 1, 10, 20\n", r"control.txt, line 1: sZ must not be negative"),
    ("1, a, 1, 2, 3\n1, b, 1, 2, 3\n", "1, 1, 10, 20\n", r"control.txt, line 2: control point '1' appears twice"),
    ("1, a, 1, 2, 3\n", "# id, image, x, y\n\n1, 1, 10\n", r"pts.txt, line 3: 3 field\(s\); expected id, image, x, y"),
    ("1, a, 1, 2, 3\n", "1, 1, 10, twenty\n", r"pts.txt, line 1: y should be a number, got 'twenty'"),
    ("1, a, 1, 2, 3\n", "1, 1, 10, 20\n1, 1, 11, 21\n", r"pts.txt, line 2: point '1' on image '1' is measured twice"),
])
def test_dbat_errors(tmp_path, control, points, message):
    (tmp_path / "control.txt").write_text(control, encoding="utf-8")
    (tmp_path / "pts.txt").write_text(points, encoding="utf-8")
    with pytest.raises(InputError, match=message):
        import_project(DbatImport(tmp_path / "control.txt", (ImagePointsFile(tmp_path / "pts.txt", 0.5),),
                                  tmp_path / "out", CAMERA))


def test_dbat_check_ids_must_exist(tmp_path):
    (tmp_path / "control.txt").write_text("1, a, 1, 2, 3\n", encoding="utf-8")
    (tmp_path / "pts.txt").write_text("1, 1, 10, 20\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"--check: no control point '9'"):
        import_project(DbatImport(tmp_path / "control.txt", [ImagePointsFile(tmp_path / "pts.txt")],
                                  tmp_path / "out", CAMERA, check=["9"]))


@pytest.mark.parametrize("text,message", [
    ("name,foo,bar\nA,1,2\n", r"gcps.csv, line 1: the header needs a point column"),
    ("name,x,y,z\nA,1,2,x3\n", r"gcps.csv, line 2: H should be a number, got 'x3'"),
    ("name,x,y,z,sx\nA,1,2,3,-0.1\n", r"gcps.csv, line 2: sigma_E must not be negative"),
    ("name,x,y,z,type\nA,1,2,,CHECK\n", r"gcps.csv, line 2: a CHECK point needs E, N and H"),
    ("name,x,y,z,type\nA,1,2,3,maybe\n", r"gcps.csv, line 2: type must be one of"),
    ("name,x,y,z\nA,1,2,3\nA,1,2,3\n", r"gcps.csv, line 3: point 'A' appears twice"),
])
def test_gcpcsv_errors(tmp_path, text, message):
    (tmp_path / "gcps.csv").write_text(text, encoding="utf-8")
    with pytest.raises(InputError, match=message):
        import_project(GcpCsvImport(tmp_path / "gcps.csv", tmp_path / "out"))


def test_cli_import_error_is_one_line_exit_2(tmp_path):
    (tmp_path / "gcp_list.txt").write_text("EPSG:32616\n1 2 3 4 5\n", encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "import", "odm", str(tmp_path / "gcp_list.txt"),
                           *CAMERA_ARGS, "--out", str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert "gcp_list.txt, line 2" in proc.stderr
    assert not (tmp_path / "out" / "project.toml").exists()


# ---------------------------------------------------------------------------------------
# the interface: typed requests, the registry


def test_requests_compare_equal_however_they_are_built():
    a = DbatImport("c.txt", [ImagePointsFile("m.txt", 0.5)], "out", PixelCamera(1.0, 0.01, [10, 20]),
                   check=["1"], block=BlockOptions(strips=[("A", ["1", "2"])]))
    b = DbatImport(Path("c.txt"), (ImagePointsFile(Path("m.txt"), 0.5),), Path("out"),
                   PixelCamera(1.0, 0.01, (10, 20)), check=("1",), block=BlockOptions(strips=(("A", ("1", "2")),)))
    assert a == b and hash(a) == hash(b)
    assert isinstance(a.control, Path) and isinstance(a.image_points[0].path, Path)
    assert a != DbatImport("c.txt", [ImagePointsFile("m.txt", 1.0)], "out", PixelCamera(1.0, 0.01, [10, 20]),
                           check=["1"], block=BlockOptions(strips=[("A", ["1", "2"])]))


def test_the_registry_names_the_formats_of_the_command_line():
    from aerotri_core.formats import EXPORTERS, IMPORTERS
    from aerotri_core.formats.base import importer_for

    assert list(IMPORTERS) == ["odm", "dbat", "gcpcsv"] and list(EXPORTERS) == ["orthority", "applanix", "odm-geo"]
    assert importer_for(OdmImport("g", "o")).name == "odm" and importer_for(GcpCsvImport("g", "o")).name == "gcpcsv"
    assert IMPORTERS["dbat"].aliases == ("photomodeler",)
    with pytest.raises(TypeError, match="no importer takes a dict"):
        import_project({"format": "odm"})
    assert [e.uses_project for e in EXPORTERS.values()] == [True, False, False]
