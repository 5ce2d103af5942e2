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


CAMCAL = ROOT / "tests" / "data" / "camcal"


def _camcal(tmp_path: Path, control: str, adjustment: str = "") -> Path:
    d = tmp_path / f"c{len(list(tmp_path.iterdir()))}"
    d.mkdir()
    (d / "image_points.csv").write_bytes((CAMCAL / "image_points.csv").read_bytes())
    (d / "control.csv").write_text(control)
    (d / "project.toml").write_text((CAMCAL / "project.toml").read_text() + adjustment)
    return d / "project.toml"


def _xyz(sol) -> tuple[list[str], np.ndarray, np.ndarray]:
    pts = sorted(sol.points, key=lambda p: p["point"])
    return ([p["point"] for p in pts], np.array([[p[c] for c in "ENH"] for p in pts]),
            np.array([[p[f"sigma_{c}"] for c in "ENH"] for p in pts]))


def _distances(x: np.ndarray) -> np.ndarray:
    return np.linalg.norm(x[:, None] - x[None], axis=2)


def test_a_free_network_of_camcal_has_the_shape_of_the_controlled_runs(tmp_path):
    from aerotri_core.pipeline import solve
    from aerotri_core.project import read_project

    inner = '\n[adjustment]\ndatum = "inner"\nscale_points = ["1001", "1002"]\nscale_distance_m = 1.0\n'
    free = solve(read_project(_camcal(tmp_path, (CAMCAL / "control.csv").read_text(), inner)))
    # a minimal control: 7 coordinates fixed (1001 and 1002 XYZ, the height of 1003), distance 1001–1002 = 1 m;
    # 1004 at ± 1 km only for the start values (3 observations of no weight)
    minimal = solve(read_project(_camcal(tmp_path, "point,E,N,H,type,sigma_E,sigma_N,sigma_H\n"
                                                   "1001,0,1,0,FIXED,,,\n1002,1,1,0,FIXED,,,\n"
                                                   "1003,0,0,0,XYZ,1000,1000,0\n1004,1,0,0,XYZ,1000,1000,1000\n")))
    full = solve(read_project(CAMCAL / "project.toml"))  # the four corners fixed: 5 constraints more
    ids, xf, sf = _xyz(free)
    assert _xyz(minimal)[0] == ids
    # the same shape and scale as any minimal datum: identical distances and sigma0, redundancy 5 more than
    # with the four fixed corners
    np.testing.assert_allclose(_distances(xf), _distances(_xyz(minimal)[1]), rtol=0, atol=1e-8)
    vtpv = [s.report["sigma0"] ** 2 * s.report["redundancy"] for s in (free, minimal)]
    assert vtpv[0] == pytest.approx(vtpv[1], rel=1e-7)
    assert free.report["redundancy"] == minimal.report["redundancy"] - 5 == full.report["redundancy"] - 5
    # the over-determined control (4 fixed corners) bends the sheet a little: distances within 1 mm of 1 m
    assert np.abs(_distances(xf) - _distances(_xyz(full)[1])).max() < 1e-3
    # the inner datum: centred on the points and of minimum trace among the datums
    assert np.sum(sf**2) < np.sum(_xyz(minimal)[2] ** 2)
    assert free.report["datum"]["type"] == "inner"
    assert any("free network" in w and "centroid" in w for w in free.warnings)


def test_the_inner_datum_keys_are_checked(tmp_path):
    from aerotri_core.errors import InputError
    from aerotri_core.project import read_project

    with pytest.raises(InputError, match="scale_points and scale_distance_m go together"):
        read_project(_camcal(tmp_path, (CAMCAL / "control.csv").read_text(),
                             '\n[adjustment]\ndatum = "inner"\nscale_points = ["1001", "1002"]\n'))
    with pytest.raises(InputError, match='datum must be "control" or "inner"'):
        read_project(_camcal(tmp_path, (CAMCAL / "control.csv").read_text(), '\n[adjustment]\ndatum = "free"\n'))
