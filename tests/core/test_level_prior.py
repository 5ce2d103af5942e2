"""The level prior (``[adjustment] level_prior_deg``, issue 24): ω = φ = 0 observed for photos
without an IMU attitude, so that a strip without control whose GNSS centres lie almost on a
line — flight-index centres with σ 200 m — has a defined roll about its flight line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.errors import InputError, SolutionError
from aerotri_core.pipeline import run
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
GNSS_SIGMA_M = 200.0


@pytest.fixture(scope="module")
def strip(tmp_path_factory) -> Path:
    """12 photos in one strip, no control (4 check points), GNSS centres with noise and σ 200 m."""
    out = tmp_path_factory.mktemp("level")
    simulate(SimOptions(n_photos=12, noise_um=3.0, gnss=True, gnss_xy_m=GNSS_SIGMA_M, gnss_h_m=GNSS_SIGMA_M,
                        control="none", seed=5), out)
    return out / "project.toml"


def _with(project: Path, tmp: Path, lines: str) -> Path:
    d = tmp / "p"
    d.mkdir(exist_ok=True)
    for f in project.parent.iterdir():
        if f.is_file():
            (d / f.name).write_bytes(f.read_bytes())
    (d / "project.toml").write_text(project.read_text() + lines)
    return d / "project.toml"


def _truth(project: Path) -> dict[str, np.ndarray]:
    with open(project.parent / "truth_photos.csv", newline="") as fh:
        return {r["photo"]: np.array([float(r[k]) for k in ("E", "N", "H", "omega_deg", "phi_deg", "kappa_deg")])
                for r in csv.DictReader(fh)}


def test_without_the_prior_the_roll_is_free_and_the_bundle_does_not_converge(strip):
    with pytest.raises(SolutionError, match="did not converge in 20 iterations"):
        run(strip, method="bundle")


def test_with_the_prior_the_strip_converges_level_and_near_the_truth(strip, tmp_path):
    project = _with(strip, tmp_path, "\n[adjustment]\nlevel_prior_deg = 3\n")
    sol = run(project, method="bundle")
    truth = _truth(project)
    got = {p["photo"]: np.array([p[k] for k in ("E", "N", "H", "omega_deg", "phi_deg", "kappa_deg")])
           for p in sol.photos}
    err = np.array([got[p] - truth[p] for p in truth])
    err[:, 3:] = (err[:, 3:] + 180.0) % 360.0 - 180.0
    assert np.abs(err[:, 3:5]).max() < 1.0  # ω, φ: the true tilts are ±1.5°, their mean is what is lost
    assert np.abs(err[:, 5]).max() < 3.0  # κ from the GNSS line: 200 m over the 10 km strip
    assert np.abs(err[:, :3]).max() < 3 * GNSS_SIGMA_M  # the block where its GNSS centres put it
    b = sol.report["bundle"]
    assert b["iterations"] < 20
    level = b["variance_components"]["level prior"]
    assert level["n_observations"] == 2 * 12 and 0 < level["redundancy"] < 24
    assert sum(v["redundancy"] for v in b["variance_components"].values()) == pytest.approx(sol.report["redundancy"])
    rows = b["photo_observations"]["level prior"]
    assert [r["photo"] for r in rows] == sorted(truth)
    omega = np.array([got[r["photo"]][3] for r in rows])
    np.testing.assert_allclose([r["res_omega_deg"] for r in rows], -omega, atol=1e-9)  # 0 − ω
    assert all(np.isfinite(r["w_phi"]) for r in rows)
    # a prior is not tested: the w-tests are those of the image coordinates and the GNSS positions
    n_image = sum(int(np.isfinite(r["w_x"])) + int(np.isfinite(r["w_y"])) for r in sol.image_residuals
                  if r["blunder"] != "rejected")
    n_gnss = sum(int(np.isfinite(r[f"w_{c}"])) for r in b["photo_observations"]["gnss"] for c in "ENH")
    assert n_gnss == 3 * 12 and n_image > 600
    assert b["snooping"]["n_tests"] == n_image + n_gnss


def test_the_prior_is_in_report_json_and_report_html(strip, tmp_path):
    project = _with(strip, tmp_path, "\n[adjustment]\nlevel_prior_deg = 3\n")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(project), "--out", str(out), "--method",
                        "bundle", "--quiet"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    rep = json.loads((out / "report.json").read_text())
    html = (out / "report.html").read_text()
    assert "Level prior ω = φ = 0" in html and "GNSS camera positions (m)" in html
    first = rep["bundle"]["photo_observations"]["level prior"][0]
    assert 'data-key="bundle.photo_observations.level prior.0.res_omega_deg"' in html
    assert f'data-value="{first["res_omega_deg"]!r}"' in html
    assert 'data-key="bundle.variance_components.level prior.redundancy"' in html


@pytest.mark.parametrize("lines, words", [
    ("level_prior_deg = 0", "level_prior_deg must be positive"),
    ("level_prior_deg = 95", "level_prior_deg is the standard deviation of omega and phi"),
    ('level_prior_deg = "3"', "level_prior_deg should be a number"),
    ('level_prior_deg = 3\ndatum = "inner"', "level_prior_deg and datum = \"inner\" do not go together"),
])
def test_bad_level_priors_are_input_errors_naming_the_key(strip, tmp_path, lines, words):
    project = _with(strip, tmp_path, f"\n[adjustment]\n{lines}\n")
    with pytest.raises(InputError, match=words.replace("(", r"\(")):
        run(project, method="bundle")
