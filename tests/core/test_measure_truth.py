"""The judge of automatic measurements on rendered scans, and a check of the judge itself.

``Truth(render_dir)`` knows the true orientation of every photo (truth_photos.csv), the true
scan affine (truth_scans.csv) and the true terrain (dem.tif). ``transfer(photo, xy_px)`` casts
the ray of a scan position on ``photo`` onto the terrain and projects the ground point into
every photo (forward: collinearity and ``ImageModel.measured_from_ideal``): where a correct
measurement of the same ground point would be.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from aerotri_core.geometry import rotation  # noqa: E402
from aerotri_core.geometry.collinearity import collinearity  # noqa: E402
from aerotri_core.geometry.frames import LocalFrame, project_origin  # noqa: E402
from aerotri_core.imaging.forward import image_model  # noqa: E402
from aerotri_core.project import read_project  # noqa: E402
from aerotri_core.simulation.render import (  # noqa: E402
    RenderOptions,
    _ground_of_rays,
    _io_from_affine,
    _Pose,
    _Terrain,
    simulate_rendered,
)
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

ORIENT = ("0", "90", "180m", "270", "0m", "90m")


def rows(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


class Truth:
    def __init__(self, out: Path):
        self.out = Path(out)
        self.project = read_project(self.out / "project.toml")
        self.frame = LocalFrame(self.project.crs, project_origin(self.project.control.enh))
        self.terrain = _Terrain(self.out / "dem.tif")
        self.poses, self.models, self.size = {}, {}, {}
        scans = {r["photo"]: r for r in rows(self.out / "truth_scans.csv")}
        for r in rows(self.out / "truth_photos.csv"):
            p = r["photo"]
            c = self.frame.local_from_crs(np.array([[float(r[k]) for k in ("E", "N", "H")]]))[0]
            ang = np.radians([float(r[k]) for k in ("omega_deg", "phi_deg", "kappa_deg")])
            self.poses[p] = _Pose(c, rotation.matrix(*ang))
            s = scans[p]
            io = None
            if s["a11"] not in ("nan", ""):
                at = np.array([[float(s[k]) for k in ("a11", "a12", "tx")],
                               [float(s[k]) for k in ("a21", "a22", "ty")]])
                io = _io_from_affine(p, at)
            self.models[p] = image_model(self.project, p, io)
            self.size[p] = (int(s["width_px"]), int(s["height_px"]))
        self.f_mm = self.project.camera_of(self.project.photos[0]).focal_length_mm
        self.h0 = self.project.strips[0].ground_height_m

    def ground(self, photo: str, xy_px: np.ndarray) -> np.ndarray:
        ideal = self.models[photo].ideal_from_measured(np.asarray(xy_px, float).reshape(-1, 2))
        return _ground_of_rays(self.frame, self.poses[photo], ideal, self.f_mm, self.terrain, self.h0)

    def project_to(self, photo: str, enh: np.ndarray) -> np.ndarray:
        pose = self.poses[photo]
        local = self.frame.local_from_crs(enh)
        xy, depth, _, _ = collinearity(np.array([self.f_mm]), pose.centre_local[None],
                                       np.array(rotation.angles(pose.r_image_from_local))[None], local,
                                       np.zeros(len(enh), int), np.arange(len(enh)), jacobian=False)
        return self.models[photo].measured_from_ideal(xy)

    def transfer(self, photo: str, xy_px: np.ndarray, to: str) -> np.ndarray:
        return self.project_to(to, self.ground(photo, xy_px))

    def close(self) -> None:
        self.terrain.reader.close()


def tie_errors(truth: Truth, points) -> np.ndarray:
    """Per observation of every tie point other than its master: |measured − true transfer| px."""
    out = []
    for t in points:
        for p, xy in t.xy_px.items():
            if p == t.master:
                continue
            expect = truth.transfer(t.master, t.xy_px[t.master], p)[0]
            out.append(float(np.hypot(*(xy - expect))))
    return np.array(out)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("truth") / "r"
    simulate_rendered(SimOptions(n_photos=3, noise_um=0.0, seed=3),
                      RenderOptions(scan_resolution_um=400.0, scan_orientations=("0", "90m", "270")), out)
    return out


def test_the_judge_transfers_true_points_onto_their_truth(small):
    """Casting the ray of a true image point onto dem.tif and projecting the ground point into the
    other photos gives their true image points (truth_image_points_px.csv) to 0.02 px."""
    truth = Truth(small)
    pts: dict[str, dict[str, np.ndarray]] = {}
    for r in rows(small / "truth_image_points_px.csv"):
        pts.setdefault(r["point"], {})[r["photo"]] = np.array([float(r["x"]), float(r["y"])])
    errs = []
    for obs in pts.values():
        photos = sorted(obs)
        for q in photos[1:]:
            errs.append(np.hypot(*(truth.transfer(photos[0], obs[photos[0]], q)[0] - obs[q])))
    truth.close()
    assert len(errs) > 20 and max(errs) < 0.02, max(errs)
