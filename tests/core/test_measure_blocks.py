"""Tie points across strips whatever the flight directions.

* Two 2 × 4 blocks rendered by ``simulate --render`` (100 µm, turned and mirrored scans, textured
  ground): one flown in opposite directions (the standard pattern: the second strip's photos turned
  180° against the first's), one in the same direction. Every pair of photos across the strips
  that sees common ground (by the truth) gets at least ⌈N/3⌉ tie points (the numpy fallback: the
  pairs of half the largest overlap or more), and every observation of every tie point lies
  within 0.5 px of the truth (the master's ray cast on the true terrain and projected into the
  other photo, ``test_measure_truth.Truth``).
* Real photos: the NGI DMC block in ``../shared/data/external/orthority/ngi`` (two strips flown in
  opposite directions, with the national mapping agency's aerotriangulated orientation). The tie
  points join the two strips, and each agrees with the agency's orientation within 1 px: each point
  is triangulated from its observations with that orientation (orthority's pinhole camera, as
  orthority itself uses it) and projected back into every photo. Read from ``../shared`` (AGPL-3.0
  test data of another project, not copied here); skipped where it is absent.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from test_measure import BACKENDS  # noqa: E402
from test_measure_truth import Truth, rows  # noqa: E402

from aerotri_core.measure import TieRequest, match_tie_points  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402

PER_MODEL = 6
ROOT = Path(__file__).resolve().parents[2]
NGI = next((p for p in (ROOT.parent / "shared" / "data" / "external" / "orthority" / "ngi",
                        Path("/work/shared/data/external/orthority/ngi")) if p.exists()),
           ROOT.parent / "shared" / "data" / "external" / "orthority" / "ngi")


@pytest.fixture(scope="module", params=["opposite", "same"])
def block(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"block_{request.param}") / "r"
    simulate_rendered(SimOptions(n_photos=4, n_strips=2, noise_um=2.0, seed=7,
                                 alternate_directions=request.param == "opposite"),
                      RenderOptions(scan_resolution_um=100.0, scan_orientations=("0", "90", "180m")), out)
    return request.param, out


def overlapping_pairs(out: Path) -> dict[tuple[str, str], int]:
    """The pairs across the strips that see common ground: {pair: true image points in common (≥ 3)}."""
    truth = rows(out / "truth_image_points_px.csv")
    seen: dict[str, set[str]] = {}
    for r in truth:
        seen.setdefault(r["photo"], set()).add(r["point"])
    s1 = [p for p in seen if p.startswith("1")]
    s2 = [p for p in seen if p.startswith("2")]
    common = {(a, b): len(seen[a] & seen[b]) for a in s1 for b in s2}
    return {k: v for k, v in common.items() if v >= 3}


# with OpenCV, the numpy fallback's run of the blocks is the slow test (the same blocks, another matcher)
BLOCK_BACKENDS = [pytest.param(b, marks=pytest.mark.slow if b == "numpy" and len(BACKENDS) > 1 else ())
                  for b in BACKENDS]


@pytest.mark.parametrize("backend", BLOCK_BACKENDS)
def test_ties_across_strips_flown_both_ways(block, backend, tmp_path):
    direction, out = block
    d = tmp_path / "p"
    shutil.copytree(out, d)
    res = match_tie_points(TieRequest(d / "project.toml", per_model=PER_MODEL, backend=backend, write=False))
    truth = Truth(d)
    strip_of = {p: s.name for s in truth.project.strips for p in s.photos}
    errs_cross, errs_within = [], []
    for t in res.points:
        for p, xy in t.xy_px.items():
            if p == t.master:
                continue
            e = float(np.hypot(*(xy - truth.transfer(t.master, t.xy_px[t.master], p)[0])))
            (errs_cross if strip_of[p] != strip_of[t.master] else errs_within).append(e)
    truth.close()
    need = math.ceil(PER_MODEL / 3)
    pairs = overlapping_pairs(d)
    for (a, b), common in pairs.items():
        n = sum(1 for t in res.points if a in t.xy_px and b in t.xy_px)
        # SIFT matches every pair that sees common ground; the numpy fallback's whole-overview
        # correlation misses the diagonal pairs of small overlap (a corner of each photo): it must
        # join the pairs of half the largest overlap or more, and name any other it matched but
        # could not fill
        if backend == "cv2" or common >= 0.5 * max(pairs.values()):
            assert n >= need, (direction, backend, a, b, n, res.warnings)
        elif (a, b) in res.cross_strip and n < need:
            assert any(f"{a}–{b}" in w for w in res.warnings), (a, b, res.warnings)
    assert errs_cross and max(errs_cross) < 0.5, (direction, backend, np.round(sorted(errs_cross)[-5:], 3))
    assert max(errs_within) < 0.5, (direction, backend, np.round(sorted(errs_within)[-5:], 3))
    for (a, b), n in res.per_model.items():
        if (a, b) not in res.cross_strip:
            assert n >= PER_MODEL, (direction, backend, a, b, n)


# ---------------------------------------------------------------- real photos: the NGI DMC block


def _rot(o, p, k):
    rx = np.array([[1, 0, 0], [0, math.cos(o), -math.sin(o)], [0, math.sin(o), math.cos(o)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(k), -math.sin(k), 0], [math.sin(k), math.cos(k), 0], [0, 0, 1]])
    return rx @ ry @ rz @ np.diag([1.0, -1.0, -1.0])  # orthority: PATB angles, OpenCV camera axes


class AgencyCamera:
    """The agency's orientation of one photo with orthority's pinhole camera (its camera.py and
    docs/background/coordinates.rst): pixel (j, i) with the origin at the centre of the top-left
    pixel, camera axes x right, y down, z forward."""

    def __init__(self, xyz, opk_deg, im_size=(640, 1152), focal_mm=120.0, sensor_mm=(92.16, 165.888)):
        self.t = np.asarray(xyz, float)
        self.r = _rot(*np.radians(opk_deg))
        im = np.asarray(im_size, float)
        self.f = focal_mm * im / np.asarray(sensor_mm)
        self.c = (im - 1) / 2

    def ray(self, xy_px: np.ndarray) -> np.ndarray:
        """The world direction of the ray through a scan position (aerotri's corner-origin px)."""
        ji = np.asarray(xy_px, float) - 0.5
        return self.r @ np.array([(ji[0] - self.c[0]) / self.f[0], (ji[1] - self.c[1]) / self.f[1], 1.0])

    def project(self, x: np.ndarray) -> np.ndarray:
        xc = (x - self.t) @ self.r
        return np.array([self.f[0] * xc[0] / xc[2] + self.c[0], self.f[1] * xc[1] / xc[2] + self.c[1]]) + 0.5


def triangulate(cams: list[AgencyCamera], xys: list[np.ndarray]) -> np.ndarray:
    """The point nearest all rays (least squares)."""
    a, b = np.zeros((3, 3)), np.zeros(3)
    for cam, xy in zip(cams, xys):
        d = cam.ray(xy)
        d = d / np.linalg.norm(d)
        m = np.eye(3) - np.outer(d, d)
        a += m
        b += m @ cam.t
    return np.linalg.solve(a, b)


@pytest.fixture(scope="module")
def ngi(tmp_path_factory):
    if not (NGI / "camera_pos_ori.txt").is_file():
        pytest.skip(f"{NGI} (orthority's NGI test photos, AGPL-3.0, read from ../shared) is not on this machine")
    cams = {}
    for line in (NGI / "camera_pos_ori.txt").read_text().splitlines():
        f = line.split()
        if len(f) == 7:
            cams[f[0]] = AgencyCamera([float(v) for v in f[1:4]], [float(v) for v in f[4:7]])
    strips = {}
    for p in cams:
        strips.setdefault(p.split("_")[3], []).append(p)
    d = tmp_path_factory.mktemp("ngi")
    lines = ['[project]', 'name = "NGI DMC, orthority test data"', 'crs = "LOCAL"', '',
             '[camera]', 'focal_length_mm = 120.0', 'pixel_size_mm = 0.144', 'image_size_px = [640, 1152]', '',
             '[measurements]', 'image_points = "image_points.csv"', '',
             '[photos]', f'images = "{NGI}/{{photo}}.tif"', '']
    for name, photos in sorted(strips.items()):
        quoted = ", ".join(f'"{p}"' for p in sorted(photos))
        lines += ['[[strips]]', f'name = "{name}"', f'photos = [{quoted}]', 'flying_height_m = 5250.0',
                  'ground_height_m = 500.0', '']
    (d / "project.toml").write_text("\n".join(lines), encoding="utf-8")
    (d / "image_points.csv").write_text("photo,point,x,y\n", encoding="utf-8")
    return d, cams, strips


@pytest.mark.parametrize("backend", BACKENDS)
def test_real_photos_of_two_strips_flown_both_ways_are_joined(ngi, backend):
    d, cams, strips = ngi
    res = match_tie_points(TieRequest(d / "project.toml", per_model=PER_MODEL, backend=backend, write=False))
    strip_of = {p: s for s, ps in strips.items() for p in ps}
    cross = [t for t in res.points if len({strip_of[p] for p in t.xy_px}) > 1]
    assert len(cross) >= math.ceil(PER_MODEL / 3), (backend, res.cross_strip, res.warnings)
    worst = 0.0
    for t in res.points:
        photos = list(t.xy_px)
        x = triangulate([cams[p] for p in photos], [t.xy_px[p] for p in photos])
        for p in photos:
            worst = max(worst, float(np.hypot(*(cams[p].project(x) - t.xy_px[p]))))
    assert worst < 1.0, (backend, worst)
    print(f"{backend}: {len(res.points)} tie points, {len(cross)} across the strips; worst reprojection "
          f"{worst:.2f} px with the agency's orientation")
