"""Issue 13 in the core: control points switched to UNUSED and image observations switched off
(the reader), writing those edits back (project.edit), residual vectors on the map
(results.residual_vectors) and the one colour scheme (report.colours)."""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import run
from aerotri_core.errors import InputError
from aerotri_core.geometry import rotation
from aerotri_core.project import read_project
from aerotri_core.project.edit import apply_edits, control_types, observation_use
from aerotri_core.report import colours
from aerotri_core.results.residual_vectors import (
    apply_homography,
    ground_vectors,
    homography,
    image_vectors,
    nice_factor,
    residual_vectors,
)
from aerotri_core.solution import Solution

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_DIR = ROOT / "resources" / "sample"


@pytest.fixture()
def sample_copy(tmp_path) -> Path:
    shutil.copytree(SAMPLE_DIR, tmp_path / "s")
    return tmp_path / "s" / "project.toml"


def _replace_line(path: Path, start: str, new: str) -> None:
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    k = next(i for i, line in enumerate(lines) if line.startswith(start))
    lines[k] = new
    path.write_text("".join(lines), encoding="utf-8")


# --- the reader: UNUSED control, use = 0 observations -------------------------------------
def test_unused_control_is_read_as_no_control(sample_copy):
    before = read_project(sample_copy)
    assert "12" in before.control.point.tolist()
    _replace_line(sample_copy.parent / "control.csv", "12,", "12,500812.729035416,4428091.826557553,247.63,unused\n")
    after = read_project(sample_copy)
    assert "12" not in after.control.point.tolist()
    assert len(after.control.point) == len(before.control.point) - 1
    keep = before.control.point != "12"
    assert np.array_equal(after.control.enh, before.control.enh[keep])
    assert np.array_equal(after.control.sigma, before.control.sigma[keep])
    assert after.control.where == [w for w, k in zip(before.control.where, keep) if k]
    solved = run(sample_copy)
    assert {p["point"]: p["type"] for p in solved.points}["12"] == "TIE"


def test_unknown_control_type_is_still_an_error(sample_copy):
    _replace_line(sample_copy.parent / "control.csv", "12,", "12,1,2,3,unsed\n")
    with pytest.raises(InputError, match=r"control.csv, line \d+: type of '12' must be one of XYZ, XY, Z, "
                                         r"CHECK, got 'unsed'"):
        read_project(sample_copy)


def test_use_column_switches_observations_off(sample_copy):
    path = sample_copy.parent / "image_points.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    lines[0] += ",use"
    lines[1:] = [ln + ",1" for ln in lines[1:]]
    lines[1] = lines[1][:-1] + "0"
    lines[2] = lines[2][:-2] + ","  # empty: in use
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    project = read_project(sample_copy)
    full = read_project(SAMPLE_DIR / "project.toml")
    assert len(project.image_points.photo) == len(full.image_points.photo) - 1
    off_photo, off_point = lines[1].split(",")[:2]
    pairs = set(zip(project.image_points.photo.tolist(), project.image_points.point.tolist()))
    assert (off_photo, off_point) not in pairs
    assert project.image_points.where[0] == "image_points.csv, line 3"  # line numbers stay the file's


def test_use_column_rejects_other_values(sample_copy):
    path = sample_copy.parent / "image_points.csv"
    lines = path.read_text(encoding="utf-8").splitlines()
    lines[0] += ",use"
    lines[5] += ",no"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"image_points.csv, line 6: column 'use' must be 1 \(in use\), 0 "
                                         r"\(switched off\) or empty, got 'no'"):
        read_project(sample_copy)


# --- writing edits back ----------------------------------------------------------------
def test_apply_edits_changes_only_the_cells_and_keeps_a_backup(sample_copy):
    control = sample_copy.parent / "control.csv"
    original = "# surveyed 2024\r\n" + control.read_text(encoding="utf-8").replace("\n", "\r\n")
    control.write_bytes(original.encode("utf-8"))
    assert control_types(sample_copy)["12"] == "CHECK"
    result = apply_edits(sample_copy, point_types={"12": "XYZ", "1": "XYZ", "5": "unused"})
    assert result.control_changes == {"12": ("CHECK", "XYZ"), "5": ("XYZ", "UNUSED")}
    assert result.written == [control.resolve()]
    assert len(result.backups) == 1 and result.backups[0].read_bytes() == original.encode("utf-8")
    assert re.fullmatch(r"control\.csv\.bak-\d{8}T\d{6}", result.backups[0].name)
    new = control.read_bytes().decode("utf-8")
    old_lines, new_lines = original.splitlines(keepends=True), new.splitlines(keepends=True)
    assert len(old_lines) == len(new_lines)
    changed = [(a, b) for a, b in zip(old_lines, new_lines) if a != b]
    assert changed == [(a, a.replace(",CHECK\r\n", ",XYZ\r\n")) for a in old_lines if a.startswith("12,")] + \
                      [(a, a.replace(",XYZ\r\n", ",UNUSED\r\n")) for a in old_lines if a.startswith("5,")] \
        or sorted(changed) == sorted(
            [(a, a.replace(",CHECK\r\n", ",XYZ\r\n")) for a in old_lines if a.startswith("12,")]
            + [(a, a.replace(",XYZ\r\n", ",UNUSED\r\n")) for a in old_lines if a.startswith("5,")])
    types = control_types(sample_copy)
    assert types["12"] == "XYZ" and types["5"] == "UNUSED"
    solved = {p["point"]: p for p in run(sample_copy).points}
    assert solved["12"]["type"] == "XYZ" and solved["5"]["type"] == "TIE"


def test_apply_edits_switches_an_observation_off_adding_the_use_column(sample_copy):
    table = sample_copy.parent / "image_points.csv"
    before = table.read_text(encoding="utf-8").splitlines()
    photo, point = before[7].split(",")[:2]
    result = apply_edits(sample_copy, observation_use={(photo, point): 0, ("1001", before[1].split(",")[1]): 1})
    assert result.use_changes == {(photo, point): (1, 0)}
    after = table.read_text(encoding="utf-8").splitlines()
    assert after[0] == before[0] + ",use"
    assert after[7] == before[7] + ",0"
    assert all(a == b + ",1" for a, b in zip(after[1:], before[1:]) if a != after[7])
    assert observation_use(sample_copy)[(photo, point)] == 0
    assert len(read_project(sample_copy).image_points.photo) == len(before) - 2
    again = apply_edits(sample_copy, observation_use={(photo, point): 1})
    assert again.use_changes == {(photo, point): (0, 1)}
    assert table.read_text(encoding="utf-8").splitlines()[7] == before[7] + ",1"


def test_apply_edits_without_change_writes_nothing(sample_copy):
    result = apply_edits(sample_copy, point_types={"12": "CHECK", "2": "TIE"}, observation_use={})
    assert not result.changed and result.written == [] and result.backups == []
    assert not list(sample_copy.parent.glob("*.bak-*"))


def test_apply_edits_errors_name_the_point_and_write_nothing(sample_copy):
    control = sample_copy.parent / "control.csv"
    before = control.read_bytes()
    with pytest.raises(InputError, match=r"control.csv: point '2' is not in the control table, so it has no "
                                         r"coordinates to be a XYZ point"):
        apply_edits(sample_copy, point_types={"12": "XYZ", "2": "XYZ"})
    with pytest.raises(InputError, match=r"point '12': type must be one of XYZ, XY, Z, CHECK, UNUSED, got 'XZ'"):
        apply_edits(sample_copy, point_types={"12": "XZ"})
    with pytest.raises(InputError, match=r"image_points.csv: point 'nope' is not measured on photo '1001'"):
        apply_edits(sample_copy, observation_use={("1001", "nope"): 0})
    assert control.read_bytes() == before
    assert not list(sample_copy.parent.glob("*.bak-*"))


def test_apply_edits_unwritable_folder_names_the_table(sample_copy, monkeypatch):
    import aerotri_core.project.edit as edit

    def failing(*_args, **_kwargs):
        raise OSError(13, "Permission denied")

    monkeypatch.setattr(edit.shutil, "copy2", failing)
    before = (sample_copy.parent / "control.csv").read_bytes()
    with pytest.raises(InputError, match=r"control.csv cannot be written: Permission denied"):
        apply_edits(sample_copy, point_types={"12": "XYZ"})
    assert (sample_copy.parent / "control.csv").read_bytes() == before


# --- residual vectors ------------------------------------------------------------------
def test_nice_factor():
    assert [nice_factor(v) for v in (7.0, 1.5, 0.3, 2000.0, 1999.0, 10.0)] == [5.0, 1.0, 0.2, 2000.0, 1000.0, 10.0]
    assert nice_factor(math.nan) == 1.0 and nice_factor(-1.0) == 1.0


def test_ground_vectors_point_along_the_error():
    sol = Solution(name="t", method="strip", crs="LOCAL", crs_wkt="", points=[
        {"point": "1", "type": "XYZ", "E": 100.0, "N": 200.0, "H": 10.0, "res_E": 0.03, "res_N": -0.04, "res_H": 0.01},
        {"point": "2", "type": "Z", "E": 1100.0, "N": 200.0, "H": 12.0, "res_E": math.nan, "res_N": math.nan,
         "res_H": -0.05},
        {"point": "3", "type": "CHECK", "E": 600.0, "N": 900.0, "H": 11.0, "res_E": 0.1, "res_N": 0.0, "res_H": 0.2},
        {"point": "4", "type": "TIE", "E": 500.0, "N": 500.0, "H": 11.0, "res_E": math.nan, "res_N": math.nan,
         "res_H": math.nan},
    ], report={"bundle": {"blunders": [{"kind": "control", "point": "3", "w": 5.0}]}})
    vectors = {v.point: v for v in ground_vectors(sol, exaggeration=1000.0)}
    assert set(vectors) == {"1", "2", "3"}
    v1, v2, v3 = vectors["1"], vectors["2"], vectors["3"]
    assert v1.end_en_m == pytest.approx((130.0, 160.0)) and v1.size_m == pytest.approx(0.05)
    assert v1.component == "EN" and not v1.flagged
    assert v2.component == "H" and v2.end_en_m == pytest.approx((1100.0, 150.0)) and v2.size_m == pytest.approx(0.05)
    assert v3.flagged and v3.end_en_m == pytest.approx((700.0, 900.0))
    auto = ground_vectors(sol)  # 90th percentile of sizes drawn at ~4 % of the extent (1000 m × √(1 + 0.49))
    p90 = float(np.percentile([0.05, 0.05, 0.1], 90))
    extent = math.hypot(1000.0, 700.0)
    assert auto[0].exaggeration == nice_factor(0.04 * extent / p90)


def _vertical_footprint(centre, height_m, f_mm, kappa_rad, corners):
    """Ring of a photo at ``centre`` (E, N, H), omega = phi = 0, over the plane H = 0."""
    out = []
    for x, y in corners:
        ray = np.array([x, y, -f_mm]) @ rotation.matrix(0.0, 0.0, kappa_rad)
        lam = (0.0 - height_m) / ray[2]
        out.append([centre[0] + lam * ray[0], centre[1] + lam * ray[1], 0.0])
    return out + out[:1]


def test_image_vectors_on_a_vertical_photo_scale_by_the_photo_scale():
    corners = np.array([[-115.0, -115.0], [115.0, -115.0], [115.0, 115.0], [-115.0, 115.0]])
    ring = _vertical_footprint((1000.0, 2000.0), 1500.0, 150.0, 0.0, corners)  # scale 1:10000
    sol = Solution(name="t", method="bundle", crs="LOCAL", crs_wkt="", footprints=[
        {"photo": "p1", "strip": "S1", "ring": ring}], image_residuals=[
        {"photo": "p1", "point": "a", "vx_um": 5.0, "vy_um": 0.0, "w_x": 0.5, "w_y": -0.1, "redundancy": 0.6,
         "blunder": "", "x_mm": 10.0, "y_mm": 20.0},
        {"photo": "p1", "point": "b", "vx_um": 0.0, "vy_um": -8.0, "w_x": 4.5, "w_y": -4.0, "redundancy": 0.6,
         "blunder": "yes", "x_mm": -50.0, "y_mm": 0.0}])
    vectors = {v.point: v for v in image_vectors(sol, {"p1": corners}, exaggeration=1000.0)}
    a, b = vectors["a"], vectors["b"]
    assert a.start_en_m == pytest.approx((1100.0, 2200.0), abs=1e-6)  # 10 mm × 10000 = 100 m
    assert a.end_en_m == pytest.approx((1150.0, 2200.0), abs=1e-6)  # 5 µm × 1000 × 10000 = 50 m
    assert b.blunder == "yes" and b.size_um == pytest.approx(8.0)
    assert b.end_en_m == pytest.approx((500.0, 1920.0), abs=1e-6)


def test_homography_equals_the_ray_intersection_of_a_tilted_photo():
    """Truth: a tilted photo's rays cut with the level plane; the 4-corner homography must
    give the same ground point for any image point."""
    r = rotation.matrix(0.04, -0.03, 0.7)
    centre, f = np.array([300.0, -200.0, 1800.0]), 153.0
    corners = np.array([[-110.0, -112.0], [114.0, -112.0], [114.0, 113.0], [-110.0, 113.0]])

    def ground(xy):
        ray = np.array([xy[0], xy[1], -f]) @ r
        return (centre + (20.0 - centre[2]) / ray[2] * ray)[:2]

    h = homography(corners, np.array([ground(c) for c in corners]))
    rng = np.random.default_rng(3)
    xy = rng.uniform(-100.0, 100.0, size=(50, 2))
    assert apply_homography(h, xy) == pytest.approx(np.array([ground(p) for p in xy]), abs=1e-6)


def test_residual_vectors_of_the_sample_lie_on_their_footprints(sample_solution, sample_project):
    ground, image = residual_vectors(read_project(sample_project), sample_solution)
    controls = [p for p in sample_solution.points if p["type"] != "TIE"]
    assert {v.point for v in ground} == {p["point"] for p in controls}
    assert len(image) == len(sample_solution.image_residuals)
    rings = {fp["photo"]: np.array(fp["ring"])[:, :2] for fp in sample_solution.footprints}
    points = {p["point"]: (p["E"], p["N"]) for p in sample_solution.points}
    for v in image:
        ring = rings[v.photo]
        lo, hi = ring.min(axis=0), ring.max(axis=0)
        assert (lo <= np.array(v.start_en_m)).all() and (np.array(v.start_en_m) <= hi).all()
        # the image point on the footprint plane lies near its ground point (relief ± 30 m → tens of m)
        assert math.dist(v.start_en_m, points[v.point]) < 60.0
        assert math.dist(v.start_en_m, v.end_en_m) == pytest.approx(
            v.exaggeration * v.size_um * 1e-6 * 10000.0, rel=0.1)  # µm → m at the photo scale ≈ 1:10 000


# --- the colour scheme -----------------------------------------------------------------
def test_report_reads_the_one_colour_scheme():
    from aerotri_core.report import plots as html
    from aerotri_core.report.svg import MARKERS

    for typ in ("XYZ", "XY", "Z", "CHECK"):
        style = colours.POINT_STYLES[typ]
        assert html._CONTROL_STYLE[typ]["facecolor"] == style.fill
        assert html._CONTROL_STYLE[typ]["edgecolor"] == style.edge
        assert html._CONTROL_STYLE[typ]["marker"] == style.marker
        assert style.marker in MARKERS
    assert set(colours.POINT_ORDER) == set(colours.POINT_STYLES)
    assert colours.rgb("#1565c0") == (21, 101, 192)
