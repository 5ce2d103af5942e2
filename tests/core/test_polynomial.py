"""Polynomial strip and block adjustment (issue 3).

Synthetic point sets with a known polynomial deformation are recovered exactly; on strips
simulated and triangulated by the strip method, the adjustment is bounded against the truth.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

from aerotri_core import pipeline as pl
from aerotri_core.elassal.polynomial import PolyControl, StripPoints, adjust, adjust_ground, control_from, report
from aerotri_core.errors import SolutionError
from aerotri_core.geometry.frames import LocalFrame, project_origin
from aerotri_core.imaging.refine import refine
from aerotri_core.project import read_project
from aerotri_core.simulation.simulate import SimOptions, simulate

SCALE_M = 5000.0  # the synthetic deformations are polynomials in (x + i y) / SCALE_M


# ----------------------------------------------------------------------------- synthetic strips


def deform(xyz: np.ndarray, plan: list[complex], height: list[float]) -> np.ndarray:
    """A known deformation in local coordinates: w' = w + Σ plan_k (w/S)^k, z' = z + Σ height_j φ_j,
    φ = 1, x, y, x², x y, x³, x² y (x, y over S): within the span of the strip polynomials of a
    strip flown along x."""
    w = (xyz[:, 0] + 1j * xyz[:, 1]) / SCALE_M
    x, y = w.real, w.imag
    phi = np.column_stack([np.ones_like(x), x, y, x * x, x * y, x**3, x * x * y])[:, : len(height)]
    dw = sum(c * w**k for k, c in enumerate(plan))
    return np.column_stack([xyz[:, 0] + dw.real, xyz[:, 1] + dw.imag, xyz[:, 2] + phi @ np.asarray(height)])


def undeform(g: np.ndarray, plan: list[complex], height: list[float]) -> np.ndarray:
    """The strip coordinates that ``deform`` maps onto g (complex Newton for planimetry)."""
    target = g[:, 0] + 1j * g[:, 1]
    w = target.copy()
    for _ in range(30):
        f = w + sum(c * (w / SCALE_M) ** k for k, c in enumerate(plan)) - target
        df = 1 + sum(k * c * (w / SCALE_M) ** (k - 1) / SCALE_M for k, c in enumerate(plan) if k)
        w = w - f / df
    xyz = np.column_stack([w.real, w.imag, g[:, 2]])
    return np.column_stack([xyz[:, :2], 2 * g[:, 2] - deform(xyz, plan, height)[:, 2]])


PLAN_A = [0.8 - 0.5j, 2e-4 + 3e-4j, 0.6 + 0.2j, -0.3 + 0.4j]  # shift, scale/rotation, bending, S-curve
HEIGHT_A = [0.5, -0.4, 0.3, 1.2, -0.8, 0.7, 0.9]
PLAN_B = [-0.4 + 0.3j, -1e-4 + 2e-4j, -0.5 + 0.1j, 0.2 - 0.3j]
HEIGHT_B = [-0.3, 0.6, -0.2, -0.9, 0.5, -0.6, 0.4]
BASE_M, WIDTH_M, N_PHOTOS = 900.0, 2000.0, 12


def cameras(y0_m: float) -> np.ndarray:
    return np.column_stack([BASE_M * np.arange(N_PHOTOS), np.full(N_PHOTOS, y0_m), np.full(N_PHOTOS, 1750.0)])


def ground_points(rng, y0_m: float, n: int, half_width_m: float = 0.5 * WIDTH_M) -> np.ndarray:
    return np.column_stack([rng.uniform(-0.5 * BASE_M, (N_PHOTOS - 0.5) * BASE_M, n),
                            y0_m + rng.uniform(-half_width_m, half_width_m, n), rng.uniform(190.0, 250.0, n)])


def control_pairs(stations: list[int], y0_m: float, prefix: str, sides=(-1, 1)) -> tuple[list[str], np.ndarray]:
    """Control points across the strip (±0.35 of its width) at the given camera stations."""
    ids, xyz = [], []
    for k in stations:
        for side in sides:
            ids.append(f"{prefix}{k}{'+' if side > 0 else '-'}")
            xyz.append([BASE_M * k, y0_m + side * 0.35 * WIDTH_M, 220.0])
    return ids, np.array(xyz)


def single_strip(stations: list[int], plan=PLAN_A, height=HEIGHT_A, seed: int = 1):
    """A strip along x: (StripPoints in strip coordinates, PolyControl, truth of its points and cameras)."""
    rng = np.random.default_rng(seed)
    cids, cxyz = control_pairs(stations, 0.0, "C")
    truth = np.vstack([cxyz, ground_points(rng, 0.0, 150)])
    ids = np.array(cids + [f"P{i}" for i in range(150)])
    # the camera centres lie on the strip's x axis in strip coordinates: the strip axis frame is then a
    # shift and scale of x, y, and the deformation lies in the span of the strip polynomials
    sp = StripPoints("A", ids, undeform(truth, plan, height), cameras(0.0))
    cams_truth = deform(cameras(0.0), plan, height)
    ctrl = PolyControl(np.array(cids), cxyz, np.tile([0.02, 0.02, 0.04], (len(cids), 1)))
    return sp, ctrl, truth, cams_truth


def test_known_deformation_of_a_strip_is_recovered_exactly():
    sp, ctrl, truth, cams_truth = single_strip([0, 3, 6, 8, 11])
    res = adjust([sp], ctrl)
    assert res.degrees == {"A": 3} and res.warnings == []
    assert np.abs(res.apply("A", sp.xyz_m) - truth).max() < 1e-6  # every point, not only the control
    assert np.abs(res.apply("A", sp.axis_xyz_m) - cams_truth).max() < 1e-6  # and the camera centres
    # 10 points: 20 E, N and 10 H observations for 8 planimetric and 7 height coefficients
    assert res.redundancy == (20 - 8) + (10 - 7) and res.sigma0 < 1e-6
    coef = res.coefficients["A"]
    assert coef["height_terms"] == ["1", "u", "v", "u^2", "u*v", "u^3", "u^2*v"] and len(coef["planimetric_m"]) == 4
    rep = json.loads(json.dumps(report(res)))
    strip_rep = rep["per_strip"][0]
    assert strip_rep["degree"] == 3 and max(strip_rep["control_rms_after_m"]) < 1e-6
    assert min(strip_rep["control_rms_before_m"]) > 0.01  # the deformation was there before


def test_planimetric_polynomial_is_conformal_even_for_an_affine_deformation():
    rng = np.random.default_rng(3)
    sp, ctrl, _, _ = single_strip([0, 4, 8, 11])
    shear = np.array([[1.0, 2e-4, 0.0], [-1e-4, 1.0, 0.0], [0.0, 0.0, 1.0]])  # not conformal
    ctrl = PolyControl(ctrl.point_ids, ctrl.xyz_m @ shear.T, ctrl.sigma_m)
    res = adjust([sp], ctrl, degree=3)
    p = ground_points(rng, 0.0, 50)
    h = 0.5
    jac = np.stack([(res.apply("A", p + h * e) - res.apply("A", p - h * e))[:, :2] / (2 * h)
                    for e in np.eye(3)[:2]], axis=-1)  # ∂(E', N')/∂(x, y)
    assert np.allclose(jac[:, 0, 0], jac[:, 1, 1], atol=1e-9) and np.allclose(jac[:, 0, 1], -jac[:, 1, 0], atol=1e-9)
    lifted = p + np.array([0.0, 0.0, 400.0])
    assert np.abs(res.apply("A", lifted)[:, :2] - res.apply("A", p)[:, :2]).max() < 1e-9  # planimetry ignores z


def test_too_little_control_is_an_error_for_a_given_degree_and_a_fallback_when_automatic():
    sp, ctrl, _, _ = single_strip([0, 11])  # pairs at the two ends only
    with pytest.raises(SolutionError, match=r"strip 'A': too little control for a degree-2 polynomial: it needs "
                                            r"3 XY and 5 height points at 3 places along the strip"):
        adjust([sp], ctrl, degree=2)
    res = adjust([sp], ctrl)
    assert res.degrees == {"A": 1}
    assert len(res.warnings) == 1 and "strip 'A': polynomial degree lowered to 1" in res.warnings[0]
    assert "degree 2 needs 3 XY and 5 height points at 3 places" in res.warnings[0]
    sp3, ctrl3, _, _ = single_strip([0, 5, 11])
    with pytest.raises(SolutionError, match=r"strip 'A'.*needs 4 XY and 7 height points at 4 places.*it has 6 XY"):
        adjust([sp3], ctrl3, degree=3)
    assert adjust([sp3], ctrl3).degrees == {"A": 2}



def test_height_control_in_one_line_is_named_as_undetermined():
    sp, _, truth, _ = single_strip([0, 3, 6, 8, 11], plan=PLAN_A[:2])  # no bending: a line stays a line
    one_side = np.array([str(p).endswith("+") for p in sp.point_ids])  # the control on one side only
    ctrl = PolyControl(sp.point_ids[one_side], truth[one_side], np.tile([0.02, 0.02, 0.04], (one_side.sum(), 1)))
    with pytest.raises(SolutionError, match=r"strip\(s\) 'A': the control and tie points do not determine the "
                                            r"height polynomial of degree 1 \(points in one line"):
        adjust([sp], ctrl)

def two_strips(seed: int, tie_band: tuple[float, float], tie_stations: list[int] | None = None):
    """Strip A (control) and strip B (none) 1400 m apart, sharing the points in ``tie_band`` (y)."""
    rng = np.random.default_rng(seed)
    cids, cxyz = control_pairs([0, 3, 6, 8, 11], 0.0, "C")
    a_only, b_only = ground_points(rng, 0.0, 120), ground_points(rng, -1400.0, 120)
    a_only = a_only[a_only[:, 1] > tie_band[1]]
    b_only = b_only[b_only[:, 1] < tie_band[0]]
    ties = ground_points(rng, 0.5 * sum(tie_band), 80, 0.5 * (tie_band[1] - tie_band[0]))
    if tie_stations is not None:
        ties = np.vstack([[BASE_M * k + dx, y, 220.0] for k in tie_stations for dx in (-30.0, 30.0)
                          for y in np.linspace(*tie_band, 4)])
    tie_ids = [f"T{i}" for i in range(len(ties))]
    # B's strip coordinates are free; A's are what A's deformation maps onto the same ground
    g_b = np.vstack([ties, b_only])
    s_b = undeform(g_b, PLAN_B, HEIGHT_B)
    g_a = np.vstack([cxyz, a_only, ties])
    s_a = undeform(g_a, PLAN_A, HEIGHT_A)
    a = StripPoints("A", np.array(cids + [f"A{i}" for i in range(len(a_only))] + tie_ids), s_a, cameras(0.0))
    b = StripPoints("B", np.array(tie_ids + [f"B{i}" for i in range(len(b_only))]), s_b, cameras(-1400.0))
    ctrl = PolyControl(np.array(cids), cxyz, np.tile([0.02, 0.02, 0.04], (len(cids), 1)))
    return a, b, ctrl, g_a, g_b


def test_block_strip_without_control_is_recovered_from_its_ties():
    a, b, ctrl, g_a, g_b = two_strips(5, (-1000.0, 0.0))  # a side-lap band 1000 m wide along the whole strip
    res = adjust([a, b], ctrl)
    assert res.degrees == {"A": 3, "B": 3} and res.warnings == []
    assert np.abs(res.apply("A", a.xyz_m) - g_a).max() < 1e-6
    assert np.abs(res.apply("B", b.xyz_m) - g_b).max() < 1e-6  # also the points of B far from the ties


def test_block_strip_tied_at_two_places_only_gets_degree_1_with_a_warning():
    a, b, ctrl, _, _ = two_strips(6, (-1000.0, 0.0), tie_stations=[2, 9])
    res = adjust([a, b], ctrl)
    assert res.degrees == {"A": 3, "B": 1}
    assert len(res.warnings) == 1 and res.warnings[0].startswith("strip 'B': polynomial degree lowered to 1")
    with pytest.raises(SolutionError, match="strip 'B': too little control for a degree-2 polynomial"):
        adjust([a, b], ctrl, degree=2)


def test_block_strip_tied_to_nothing_is_named():
    a, b, ctrl, _, _ = two_strips(7, (-1000.0, 0.0))
    lone = StripPoints("B", np.char.add("X", b.point_ids.astype(str)), b.xyz_m, b.axis_xyz_m)
    with pytest.raises(SolutionError, match=r"strip 'B': too little control for a degree-1 polynomial.*has 0 XY"):
        adjust([a, lone], ctrl)


# ------------------------------------------------------------- strips simulated and triangulated


@dataclass
class Triangulated:
    names: list[str]
    ground_ao: pl.Ground
    ground_poly: pl.Ground
    result: object
    truth: np.ndarray  # local frame, rows of ground.point_ids
    check: np.ndarray  # bool, rows of ground.point_ids
    strips: list
    transforms: dict
    control: pl.ControlLocal


def triangulate(options: SimOptions, out, degree=None) -> Triangulated:
    """The pipeline's stages up to absolute orientation (as ``pipeline.run``), then the adjustment."""
    sim = simulate(options, out)
    project = read_project(sim.project_path)
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    control = pl.local_control(project, frame, None)
    strips = pl.form_strips(project, refined, pl.Progress(None, None))
    ground, _ = pl.orient_strips(project, strips, control)
    control = pl.local_control(project, frame, ground)
    ground, _ = pl.orient_strips(project, strips, control)
    transforms = ground.transforms
    poly_ground, result = adjust_ground(ground, strips, transforms, control, degree)
    with open(sim.truth_points_path, newline="") as f:
        enh = {r["point"]: [float(r[c]) for c in "ENH"] for r in csv.DictReader(f)}
    ids = ground.point_ids.tolist()
    truth = frame.local_from_crs(np.array([enh[p] for p in ids]))
    check = np.array([sim.control_types.get(p) == "CHECK" for p in ids])
    return Triangulated([s.name for s in strips], ground, poly_ground, result, truth, check, strips, transforms,
                        control)


def rmse_hv(err: np.ndarray) -> tuple[float, float]:
    """Horizontal (E, N together) and vertical RMSE."""
    return float(np.sqrt(np.mean(np.sum(err[:, :2] ** 2, axis=1)))), float(np.sqrt(np.mean(err[:, 2] ** 2)))


@pytest.fixture(scope="module")
def strip30(tmp_path_factory):
    opts = SimOptions(n_photos=30, noise_um=3.0, control="every:5", n_check=8, seed=3)
    return triangulate(opts, tmp_path_factory.mktemp("strip30"))


@pytest.fixture(scope="module")
def block3(tmp_path_factory):
    opts = SimOptions(n_photos=10, n_strips=3, sidelap=0.25, noise_um=3.0, control="edges", n_check=8, seed=3)
    return triangulate(opts, tmp_path_factory.mktemp("block3"))


def test_a_30_photo_strip_polynomial_beats_absolute_orientation_against_truth(strip30):
    t = strip30
    assert t.check.sum() == 8
    h_ao, v_ao = rmse_hv(t.ground_ao.points[t.check] - t.truth[t.check])
    h_poly, v_poly = rmse_hv(t.ground_poly.points[t.check] - t.truth[t.check])
    print(f"30-photo strip, check points: AO {h_ao:.3f} / {v_ao:.3f} m, polynomial {h_poly:.3f} / {v_poly:.3f} m")
    assert t.result.degrees == {t.names[0]: 3} and t.result.warnings == []
    # absolute orientation alone: the cantilever errors of 29 models (3 µm at 1:10 000)
    assert h_ao < 1.0 and v_ao < 2.0
    # the polynomial with control every fifth photo: bounded against truth, and better (3D: by 40 % at least)
    assert h_poly < 0.25 and v_poly < 0.50
    assert h_poly < h_ao and v_poly < v_ao and math.hypot(h_poly, v_poly) < 0.6 * math.hypot(h_ao, v_ao)
    every = rmse_hv(t.ground_poly.points - t.truth)  # all triangulated points, not only the 8 checks
    assert every[0] < 0.25 and every[1] < 0.50
    strip_rep = t.result.per_strip[0]
    assert all(a < b for a, b in zip(strip_rep["control_rms_after_m"], strip_rep["control_rms_before_m"]))
    assert t.ground_poly.centres.shape == t.ground_ao.centres.shape


def test_b_block_of_3_strips_one_simultaneous_adjustment(block3):
    t = block3
    res = t.result
    assert sorted(res.degrees) == ["S1", "S2", "S3"] and res.redundancy > 0
    # edge control fixes no growing twist inside the block: degree 2 chosen, with a warning per strip
    assert set(res.degrees.values()) == {2} and len(res.warnings) == 3
    # tie points: each point's positions from its strips, after the adjustment
    after = {st.name: (st.point_ids.tolist(), res.apply(st.name, t.transforms[st.name].apply(st.points)))
             for st in t.strips}
    before = {st.name: t.transforms[st.name].apply(st.points) for st in t.strips}
    d_after, d_before = [], []
    for s1, s2 in (("S1", "S2"), ("S2", "S3")):
        common, i1, i2 = np.intersect1d(after[s1][0], after[s2][0], return_indices=True)
        assert len(common) >= 10
        d_after.append(after[s1][1][i1] - after[s2][1][i2])
        d_before.append(before[s1][i1] - before[s2][i2])
    tie_after, tie_before = rmse_hv(np.vstack(d_after)), rmse_hv(np.vstack(d_before))
    print(f"block ties: before {tie_before[0]:.3f} / {tie_before[1]:.3f} m, after {tie_after[0]:.3f} / "
          f"{tie_after[1]:.3f} m")
    assert tie_after[0] < 0.12 and tie_after[1] < 0.15
    assert tie_after[0] < tie_before[0] and tie_after[1] < tie_before[1]
    h_ao, v_ao = rmse_hv(t.ground_ao.points[t.check] - t.truth[t.check])
    h_poly, v_poly = rmse_hv(t.ground_poly.points[t.check] - t.truth[t.check])
    print(f"block, check points: AO {h_ao:.3f} / {v_ao:.3f} m, polynomial {h_poly:.3f} / {v_poly:.3f} m")
    assert h_poly < 0.10 and v_poly < 0.25
    every = rmse_hv(t.ground_poly.points - t.truth)
    assert every[0] < 0.10 and every[1] < 0.25


def test_c_too_little_control_on_a_simulated_strip(strip30):
    t = strip30
    name = t.names[0]
    pc = control_from(t.control)
    axis = t.transforms[name].apply(t.strips[0].centres)
    along = (pc.xyz_m[:, :2] - axis[0, :2]) @ (axis[-1, :2] - axis[0, :2])
    ends = np.argsort(along)[[0, 1, -2, -1]]  # the control pairs at the first and the last photo
    few = PolyControl(pc.point_ids[ends], pc.xyz_m[ends], pc.sigma_m[ends])
    sp = [StripPoints(name, t.strips[0].point_ids, t.transforms[name].apply(t.strips[0].points), axis)]
    with pytest.raises(SolutionError, match=rf"strip '{name}': too little control for a degree-3 polynomial: "
                                            r"it needs 4 XY and 7 height points at 4 places along the strip"):
        adjust(sp, few, degree=3)
    res = adjust(sp, few)
    assert res.degrees == {name: 1}
    assert f"strip '{name}': polynomial degree lowered to 1 (automatic): degree 2 needs" in res.warnings[0]


def test_c_explicit_degree_3_in_the_edge_controlled_block_names_the_strip(block3):
    t = block3
    with pytest.raises(SolutionError, match=r"strip 'S1': too little control for a degree-3 polynomial.*"
                                            r"height on both sides at 3"):
        adjust_ground(t.ground_ao, t.strips, t.transforms, t.control, degree=3)


@pytest.mark.parametrize("n", [1, 2, 7, 1000])
def test_nearest_station_equals_the_full_argmin(n):
    from aerotri_core.elassal.polynomial import nearest_station

    rng = np.random.default_rng(n)
    stations = np.arange(n) * 920.0 + rng.normal(0, 5, n)
    u = rng.uniform(stations.min() - 500, stations.max() + 500, 3000)
    u[:20] = stations[rng.integers(0, n, 20)]  # exactly at a station
    assert (nearest_station(u, stations) == np.argmin(np.abs(u[:, None] - stations[None, :]), axis=1)).all()
