"""Issue 19, "must show", on a rendered strip of 6 film photos at 40 µm with turned and mirrored
scans (slow: the rendering takes minutes), with both matching backends:

* every fiducial found within 0.3 px of its truth;
* tie points with a median error ≤ 0.3 px (each measurement's ray cast on the true terrain,
  dem.tif, and projected into the other photos), at least 6 per model spread over the overlap;
* end to end — fiducials → ties → the bundle with blunder rejection, from the scans and the
  control points a person measured — within 1.5 × the check-point RMSE of the solution from the
  true measurements with the same noise (the renderer's image_points.csv and fiducials.csv:
  every simulated point, its true position plus 2 µm of noise).
"""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from test_measure import BACKENDS  # noqa: E402
from test_measure_truth import Truth, rows, tie_errors  # noqa: E402

from aerotri_core import run  # noqa: E402
from aerotri_core.measure import FiducialRequest, TieRequest, match_tie_points, measure_fiducials  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

ORIENT = ("0", "90", "180m", "270", "0m", "90m")
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    out = tmp_path_factory.mktemp("strip40") / "r"
    simulate_rendered(SimOptions(n_photos=6, noise_um=2.0, seed=19),
                      RenderOptions(scan_resolution_um=40.0, scan_orientations=ORIENT,
                                    fiducial_style="cross_in_circle"), out)
    return out


def check_rmse(sol) -> float:
    c = sol.report["check_points"]
    assert c["n"] >= 2
    return float(np.sqrt((c["rmse_E"] ** 2 + c["rmse_N"] ** 2 + c["rmse_H"] ** 2) / 3))


@pytest.mark.parametrize("backend", BACKENDS)
def test_from_scans_to_the_bundle(rendered, tmp_path, backend):
    d = tmp_path / "p"
    shutil.copytree(rendered, d)
    proj = d / "project.toml"
    reference = check_rmse(run(proj, method="bundle", overrides={"reject_blunders": True}))
    # the person's part: the control and check points; everything else is measured automatically
    control = {r["point"] for r in rows(d / "control.csv")}
    person = [r for r in rows(d / "image_points.csv") if r["point"] in control]
    with open(d / "image_points.csv", "w", newline="") as f:
        w = csv.DictWriter(f, ["photo", "point", "x", "y"])
        w.writeheader()
        w.writerows(person)
    fid = measure_fiducials(FiducialRequest(proj, template="cross_in_circle", backend=backend))
    truth_fid = {(r["photo"], r["mark"]): np.array([float(r["x"]), float(r["y"])])
                 for r in rows(d / "truth_fiducials_px.csv")}
    errs = [np.hypot(*(np.array([m.x_px, m.y_px]) - truth_fid[(p.photo, m.mark)])) for p in fid.photos
            for m in p.marks]
    assert len(errs) == 6 * 8 and max(errs) < 0.3, max(errs)
    assert [p.orientation for p in fid.photos] == list(ORIENT)

    ties = match_tie_points(TieRequest(proj, backend=backend))
    truth = Truth(d)
    e = tie_errors(truth, ties.points)
    truth.close()
    assert np.median(e) <= 0.3, np.median(e)
    for (a, b), n in ties.per_model.items():
        assert n >= 6, (a, b, n)
        xy = np.array([t.xy_px[a] for t in ties.points if a in t.xy_px and b in t.xy_px])
        span = xy.max(0) - xy.min(0)
        assert min(span) > 0.3 * 5750, (a, b, span)  # the overlap is ≥ 40 % × 100 % of the 230 mm format

    auto = check_rmse(run(proj, method="bundle", overrides={"reject_blunders": True}))
    print(f"{backend}: fiducials max {max(errs):.3f} px; ties median {np.median(e):.3f} px, n {len(ties.points)}; "
          f"check RMSE auto {auto:.3f} m, reference {reference:.3f} m")
    assert auto <= 1.5 * reference, (auto, reference)
