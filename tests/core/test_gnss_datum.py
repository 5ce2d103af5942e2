"""Datum choices of the bundle (issue 17): GNSS-assisted blocks with one control point or none
start from the GNSS centres; the warnings are worded by the network's geometry."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.bundle.link import network_geometry, summarise_correlations
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("control", ["one", "none"])
def test_a_gnss_assisted_block_with_one_control_point_or_none_solves_from_the_cli(tmp_path, control):
    o = SimOptions(n_photos=8, n_strips=2, sidelap=0.25, noise_um=3.0, gnss=True, gnss_xy_m=0.05, gnss_h_m=0.10,
                   control=control, n_check=6, seed=5)
    simulate(o, tmp_path / "sim")
    with open(tmp_path / "sim" / "control.csv") as fh:
        types = [r["type"] for r in csv.DictReader(fh)]
    assert types.count("XYZ") == (1 if control == "one" else 0)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(tmp_path / "sim" / "project.toml"),
                        "--method", "bundle", "--out", str(out), "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "sim" / "truth_points.csv") as fh:
        truth = {p["point"]: p for p in csv.DictReader(fh)}
    with open(out / "points.csv") as fh:
        pts = list(csv.DictReader(fh))
    assert len(pts) == len(truth)
    err = np.array([[float(p[c]) - float(truth[p["point"]][c]) for c in "ENH"] for p in pts])
    sig = np.array([[float(p[f"sigma_{c}"]) for c in "ENH"] for p in pts])
    z = np.abs(err / sig)
    # honest precisions: about 95 % of the errors inside 2 sigma (correlated within one block: loose bounds)
    assert 0.85 < np.mean(z < 2.0) <= 1.0
    assert np.sqrt(np.mean(err**2)) < 0.15  # metres: the GNSS centres (5 / 10 cm) hold the block
    report = json.loads((out / "report.json").read_text())
    assert report["sigma0"] == pytest.approx(1.0, abs=0.1)


def test_the_correlation_summary_is_worded_by_the_geometry():
    lines = ["photo 1 omega ~ photo 1 Y: -0.97", "photo 1 phi ~ photo 1 X: 0.96"]
    vertical = summarise_correlations(lines, "near-vertical")[-1]
    convergent = summarise_correlations(lines, "convergent")[-1]
    assert "normal for near-vertical photos" in vertical
    assert "normal for near-vertical" not in convergent and "convergent network" in convergent


def test_network_geometry_tells_vertical_from_convergent():
    vertical = np.radians([[1.0, -2.0, 30.0], [0.5, 1.0, 90.0]])
    convergent = np.radians([[-39.4, -1.2, -179.8], [-27.2, -28.6, -141.9]])  # camcal photos (DBAT)
    assert network_geometry(vertical) == "near-vertical"
    assert network_geometry(convergent) == "convergent"
    assert network_geometry(np.vstack([vertical, convergent])) == "mixed"
