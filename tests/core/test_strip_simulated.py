"""The strip method end to end on simulated strips, against the simulator's truth."""

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import run, write_outputs
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]


def truth(path: Path, key: str) -> dict:
    with open(path) as fh:
        return {r[key]: r for r in csv.DictReader(fh)}


def point_errors(solution, truth_dir: Path) -> np.ndarray:
    t = truth(truth_dir / "truth_points.csv", "point")
    return np.array([[p[c] - float(t[p["point"]][c]) for c in "ENH"] for p in solution.points])


def photo_errors(solution, truth_dir: Path) -> np.ndarray:
    t = truth(truth_dir / "truth_photos.csv", "photo")
    cols = ["E", "N", "H", "omega_deg", "phi_deg", "kappa_deg"]
    return np.array([[p[c] - float(t[p["photo"]][c]) for c in cols] for p in solution.photos])


@pytest.fixture(scope="module")
def noise_free(tmp_path_factory):
    d = tmp_path_factory.mktemp("noise_free")
    simulate(SimOptions(n_photos=11, overlap=0.60, tilt_deg=1.5, relief_m=60.0, noise_um=0.0, seed=5), d)
    return d, run(d / "project.toml")


def test_noise_free_strip_every_point_within_a_centimetre(noise_free):
    d, sol = noise_free
    err = point_errors(sol, d)
    assert len(err) == len(truth(d / "truth_points.csv", "point"))  # every measured point triangulated
    assert np.abs(err).max() < 0.01, np.abs(err).max(axis=0)


def test_noise_free_strip_photos_match_truth(noise_free):
    d, sol = noise_free
    err = photo_errors(sol, d)
    assert np.abs(err[:, :3]).max() < 0.01
    assert np.abs(err[:, 3:]).max() < 2e-4  # degrees


def test_noise_free_strip_has_no_parallax_and_consistent_scale(noise_free):
    _, sol = noise_free
    assert max(m["rms_parallax_um"] for m in sol.models) < 0.05
    assert all(np.isnan(m["scale_discrepancy_m"]) or m["scale_discrepancy_m"] < 0.005 for m in sol.models)
    assert sol.report["absolute_orientation"]["mse_m"] < 0.005
    # the corrections were really applied, and are of the expected size
    c = sol.report["corrections_max_um"]
    assert 1 < c["refraction"] < 10 and c["lens_distortion"] > 3 and c["interior_orientation"] < 0.01


def test_strip_flown_with_kappa_90_degrees(tmp_path):
    simulate(SimOptions(n_photos=6, noise_um=0.0, kappa_offset_deg=90.0, seed=2), tmp_path)
    sol = run(tmp_path / "project.toml")
    assert np.abs(point_errors(sol, tmp_path)).max() < 0.01
    kappas = [float(r["kappa_deg"]) for r in truth(tmp_path / "truth_photos.csv", "photo").values()]
    assert all(abs(abs(k) - 90) < 15 for k in kappas)  # photo y runs along the flight
    err = photo_errors(sol, tmp_path)
    assert np.abs(err[:, 5]).max() < 2e-4


def test_noisy_sample_is_bounded_against_truth_and_checks_are_not_used(tmp_path):
    sample = ROOT / "resources" / "sample"
    sol = run(sample / "project.toml")
    err = point_errors(sol, sample)
    # 3 µm image noise at 1:10 000 over an 11-photo strip with end and middle control
    assert np.sqrt(np.mean(err[:, :2] ** 2)) < 0.25 and np.sqrt(np.mean(err[:, 2] ** 2)) < 0.6
    checks = [p for p in sol.points if p["type"] == "CHECK"]
    assert len(checks) == sol.report["check_points"]["n"] > 0
    t = truth(sample / "truth_points.csv", "point")
    for p in checks:  # the check point's given coordinates are the truth: res = given − computed
        assert p["res_H"] == pytest.approx(float(t[p["point"]]["H"]) - p["H"], abs=1e-6)
    # moving every check point 100 m away changes nothing in the solution
    moved = tmp_path / "moved"
    shutil.copytree(sample, moved)
    lines = (moved / "control.csv").read_text().splitlines()
    out = [lines[0]]
    for ln in lines[1:]:
        c = ln.split(",")
        if c[4] == "CHECK":
            c[1], c[3] = str(float(c[1]) + 100.0), str(float(c[3]) - 100.0)
        out.append(",".join(c))
    (moved / "control.csv").write_text("\n".join(out) + "\n")
    again = run(moved / "project.toml")
    before = np.array([[p["E"], p["N"], p["H"]] for p in sol.points])
    after = np.array([[p["E"], p["N"], p["H"]] for p in again.points])
    assert np.abs(after - before).max() < 1e-6
    assert again.report["check_points"]["rmse_E"] > 99


def test_strip_exterior_orientation_fits_the_adjusted_points():
    """After the polynomial, each photo's orientation is resected on the adjusted points: its
    reprojection residuals are at the level of the image noise (3 µm), not of the strip's deformation."""
    sol = run(ROOT / "resources" / "sample" / "project.toml")
    assert "polynomial" in sol.report
    v = np.array([[r["vx_um"], r["vy_um"]] for r in sol.image_residuals])
    assert float(np.sqrt(np.mean(v**2))) < 3.5
    per_photo = {}
    for r in sol.image_residuals:
        per_photo.setdefault(r["photo"], []).append(r["vx_um"] ** 2 + r["vy_um"] ** 2)
    assert max(np.sqrt(np.mean(x)) for x in per_photo.values()) < 6.0


def test_cli_run_writes_every_output(tmp_path):
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(ROOT / "resources/sample/project.toml"),
                        "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    for name in ("points.csv", "photos.csv", "models.csv", "image_residuals.csv", "report.json",
                 "points.geojson", "photos.geojson"):
        assert (tmp_path / name).stat().st_size > 0, name
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["method"] == "strip" and report["absolute_orientation"]["mse_m"] > 0
    with open(tmp_path / "points.csv") as fh:
        header = fh.readline().strip().split(",")
    assert header == ["point", "E", "N", "H", "type", "n_photos", "sigma_E", "sigma_N", "sigma_H",
                      "res_E", "res_N", "res_H"]
    gj = json.loads((tmp_path / "points.geojson").read_text())
    assert gj["crs"]["properties"]["name"] == "urn:ogc:def:crs:EPSG::32616"
    assert len(gj["features"]) == report["counts"]["points"]


def test_failed_run_keeps_previous_outputs(tmp_path):
    sol = run(ROOT / "resources/sample/project.toml")
    write_outputs(sol, tmp_path)
    before = (tmp_path / "points.csv").read_bytes()
    bad = tmp_path / "bad"
    bad.mkdir()
    for f in (ROOT / "resources/sample").iterdir():
        (bad / f.name).write_bytes(f.read_bytes())
    (bad / "control.csv").write_text("point,E,N,H,type\n1,abc,2,3,XYZ\n")
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(bad / "project.toml"), "--out", str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2
    assert (tmp_path / "points.csv").read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".aerotri-staging")]


def test_report_gives_check_statistics_before_and_after_the_polynomial(tmp_path):
    simulate(SimOptions(n_photos=24, noise_um=3.0, control="every:5", n_check=6, seed=3), tmp_path)
    sol = run(tmp_path / "project.toml")
    (entry,) = sol.report["polynomial"]["per_strip"]
    before, after = entry["check_rms_before_m"], entry["check_rms_after_m"]
    assert entry["degree"] in (2, 3) and before["n"] == after["n"] == 6
    total = {k: np.sqrt(v["E"] ** 2 + v["N"] ** 2 + v["H"] ** 2) for k, v in (("before", before), ("after", after))}
    assert total["after"] < total["before"]
    # the report's "after" is what the truth says of the output
    err = point_errors(sol, tmp_path)[[p["type"] == "CHECK" for p in sol.points]]
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) == pytest.approx(total["after"], rel=0.02)


@pytest.mark.parametrize("method", ["strip", "bundle"])
def test_horizontal_only_and_vertical_only_control_stay_exact(tmp_path, method):
    """Z-only control far from the origin needs its true position (earth curvature: d²/2R is
    about 2 m at 5 km) and XY-only control its height; both are completed from the solution."""
    simulate(SimOptions(n_photos=11, noise_um=0.0, seed=5), tmp_path)
    lines = (tmp_path / "control.csv").read_text().splitlines()
    out, n_xyz = [lines[0]], 0
    for ln in lines[1:]:
        c = ln.split(",")
        if c[4] == "XYZ":
            n_xyz += 1
            if n_xyz in (1, 10):
                c[3], c[4] = "", "XY"
            elif n_xyz in (2, 5, 9):
                c[1], c[2], c[4] = "", "", "Z"
        out.append(",".join(c))
    (tmp_path / "control.csv").write_text("\n".join(out) + "\n")
    sol = run(tmp_path / "project.toml", method=method)
    types = [p["type"] for p in sol.points]
    assert types.count("XY") == 2 and types.count("Z") == 3
    assert np.abs(point_errors(sol, tmp_path)).max() < 0.01


def test_classical_earth_curvature_correction_in_a_local_project(tmp_path):
    """A strip on the real ellipsoid treated as flat (crs = "LOCAL"): without the image-side
    correction dr = −r³(H − h)/(2Rf²) its heights bend by metres; with it they agree to cm."""
    import re

    simulate(SimOptions(n_photos=11, noise_um=0.0, seed=5, scale=20000), tmp_path)
    toml = (tmp_path / "project.toml").read_text().replace('crs = "EPSG:32616"', 'crs = "LOCAL"')
    rms = {}
    for flag in ("true", "false"):
        (tmp_path / "local.toml").write_text(re.sub(r"earth_curvature = \w+", f"earth_curvature = {flag}", toml))
        sol = run(tmp_path / "local.toml", overrides={"polynomial_degree": 0})
        rms[flag] = np.sqrt(np.mean(point_errors(sol, tmp_path) ** 2, axis=0))
        assert (sol.report["corrections_max_um"]["earth_curvature"] > 20) == (flag == "true")
    assert rms["false"][2] > 1.0  # about 2.8 m over this 20 km strip
    assert rms["true"][2] < 0.05 and rms["true"][:2].max() < 0.05


def _area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * abs(np.dot(x[:-1], y[1:]) - np.dot(x[1:], y[:-1]))


def _inside(pt, ring: np.ndarray) -> bool:
    x, y, inside = pt[0], pt[1], False
    for (x1, y1), (x2, y2) in zip(ring[:-1, :2], ring[1:, :2]):
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def test_footprints_cover_what_each_photo_sees(noise_free, tmp_path):
    d, sol = noise_free
    assert len(sol.footprints) == len(sol.photos)
    fmt_m = 0.226 * 10000  # the fiducial frame (±113 mm) at 1:10 000, in m
    points = {p["point"]: p for p in sol.points}
    with open(d / "image_points.csv") as fh:
        seen = {}
        for r in csv.DictReader(fh):
            seen.setdefault(r["photo"], []).append(r["point"])
    rings = {f["photo"]: np.array(f["ring"]) for f in sol.footprints}
    for photo, ring in rings.items():
        assert _area(ring) == pytest.approx(fmt_m**2, rel=0.08)
        ids = [p for p in seen[photo] if p in points]
        inside = [_inside((points[p]["E"], points[p]["N"]), ring) for p in ids]
        assert np.mean(inside) > 0.95
    # successive photos overlap by about 60 %: the centre of each footprint lies in its neighbour's
    names = [p["photo"] for p in sol.photos]
    for a, b in zip(names[:-1], names[1:]):
        assert _inside(rings[b][:4].mean(axis=0), rings[a])
    write_outputs(sol, tmp_path)
    gj = json.loads((tmp_path / "footprints.geojson").read_text())
    assert [f["geometry"]["type"] for f in gj["features"]] == ["Polygon"] * len(sol.photos)
