"""DBAT's camcal network through the front door: the bundle observes what was measured.

21 convergent photos of a calibration sheet with about 8 % lens distortion at the format
corners, the four corner targets held fixed, the camera fixed at DBAT 0.9.2.0's forward-model
self-calibration (tests/data/camcal/SOURCE.md). With the camera parameters known, DBAT's
solution leaves the same residuals: sigma0 = 1.62168 · √(3726 / 3734) with redundancy 3734,
and DBAT's exterior orientations (camcal-dbatreport-model-1.txt).
"""

import csv
import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
PROJECT = ROOT / "tests" / "data" / "camcal" / "project.toml"
DBAT_SIGMA0 = 1.62168 * math.sqrt(3726 / 3734)
DBAT_REDUNDANCY = 3734
# DBAT camcal-dbatreport-model-1.txt: Xc, Yc, Zc (m), omega, phi, kappa (deg) of some photos
DBAT_PHOTOS = {
    "P8250021": (0.454874, 1.793834, 1.469413, -39.431707, -1.177949, -179.839631),
    "P8250022": (0.470458, 2.027342, 1.638917, -39.764616, -1.852456, -90.121388),
    "P8250023": (-0.644547, 1.466460, 1.581619, -27.247082, -28.567481, -141.850707),
    "P8250024": (-0.643735, 1.491089, 1.637197, -28.555789, -30.338923, -49.783365),
}
FIXED = {"1001": (0, 1, 0), "1002": (1, 1, 0), "1003": (0, 0, 0), "1004": (1, 0, 0)}


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    out = tmp_path_factory.mktemp("camcal")
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(PROJECT), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    return out


def rows(path: Path) -> list[dict]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


def test_sigma0_and_redundancy_are_dbats_with_the_camera_known(outputs):
    report = json.loads((outputs / "report.json").read_text())
    assert report["redundancy"] == DBAT_REDUNDANCY
    assert report["sigma0"] == pytest.approx(DBAT_SIGMA0, abs=5e-5)  # four digits: 1.620


def test_exterior_orientation_equals_dbat(outputs):
    photos = {r["photo"]: r for r in rows(outputs / "photos.csv")}
    for pid, ref in DBAT_PHOTOS.items():
        got = [float(photos[pid][c]) for c in ("E", "N", "H", "omega_deg", "phi_deg", "kappa_deg")]
        np.testing.assert_allclose(got[:3], ref[:3], rtol=0, atol=5e-6, err_msg=pid)  # printed to 1 µm
        np.testing.assert_allclose(got[3:], ref[3:], rtol=0, atol=5e-5, err_msg=pid)


def test_fixed_corner_targets_stay_exactly_at_their_values(outputs):
    points = {r["point"]: r for r in rows(outputs / "points.csv")}
    for pid, xyz in FIXED.items():
        got = [float(points[pid][c]) for c in ("E", "N", "H")]
        np.testing.assert_allclose(got, xyz, rtol=0, atol=1e-9, err_msg=pid)
        assert all(float(points[pid][c] or 0) == 0 for c in ("sigma_E", "sigma_N", "sigma_H"))


def test_residuals_are_in_pixels_and_at_image_scale(outputs):
    res = rows(outputs / "image_residuals.csv")
    assert len(res) == 2074
    assert {r["meas_unit"] for r in res} == {"px"}
    v_px = np.array([[float(r["vx_meas"]), float(r["vy_meas"])] for r in res])
    v_um = np.array([[float(r["vx_um"]), float(r["vy_um"])] for r in res])
    pixel_um = 5.43764 / 1704 * 1000
    np.testing.assert_allclose(v_um, v_px * [pixel_um, -pixel_um], rtol=0, atol=1e-5)  # rows down, y up (CSV digits)
    # sigma0 from the residuals themselves: sum (v / 0.1 px)² over the redundancy
    assert math.sqrt(np.sum((v_px / 0.1) ** 2) / DBAT_REDUNDANCY) == pytest.approx(DBAT_SIGMA0, abs=5e-5)
    red = np.array([float(r["redundancy"]) for r in res])
    # the column is the mean of x and y; with the control fixed, the image redundancy numbers are all of it
    assert 2 * red.sum() == pytest.approx(DBAT_REDUNDANCY, rel=1e-6)


def test_the_corrected_space_adjustment_is_not_the_rigorous_one():
    """The refined-coordinate bundle of the same data misses DBAT's sigma0 by about 4 %."""
    from aerotri_core.bundle import solver
    from aerotri_core.bundle.link import problem_from, start_from
    from aerotri_core.geometry.frames import LocalFrame, project_origin
    from aerotri_core.imaging.refine import refine
    from aerotri_core.pipeline.control import local_control
    from aerotri_core.project import read_project

    project = read_project(PROJECT)
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    prob, _ = problem_from(project, refined, local_control(project, frame, None), frame)
    start = start_from(prob, None, project)
    measured = solver.adjust(prob, start)
    corrected = solver.adjust(dataclasses.replace(prob, image_model=None), start)
    assert measured.sigma0 == pytest.approx(DBAT_SIGMA0, abs=5e-5)
    assert corrected.redundancy == measured.redundancy
    assert corrected.sigma0 / measured.sigma0 - 1 > 0.03
