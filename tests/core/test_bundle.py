"""The bundle adjustment: the Strasbourg block against DBAT, and synthetic blocks with truth."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from aerotri_core.bundle import initial, statistics
from aerotri_core.bundle import solver as bundle
from aerotri_core.bundle.solver import BundleOptions, BundleProblem, BundleStart, adjust
from aerotri_core.errors import Cancelled, SolutionError
from aerotri_core.geometry import rotation

SXB = Path(__file__).resolve().parents[1] / "data" / "sxb"

# ---------------------------------------------------------------------------------------
# Strasbourg (DBAT 0.9.2.0, tests/data/sxb, converted by convert.py)
# ---------------------------------------------------------------------------------------

# transcribed from dbat-report.txt ("Photograph Standard Deviations": Xc, Yc, Zc, Omega,
# Phi, Kappa values) and its check-point "Diff" table (posterior - prior, m)
DBAT_PHOTOS = {
    "1": (999660.940086, 112368.368648, 1916.563176, 0.829772, -0.417236, -89.914549),
    "2": (1000062.186284, 112625.534228, 1916.417372, -0.124396, 0.007180, 92.621856),
    "3": (1000077.371177, 112417.544493, 1910.362078, -0.159645, 0.006196, 94.400652),
    "4": (1000094.134327, 112202.936957, 1906.983111, -0.202540, 0.134993, 96.145997),
    "5": (1000482.579395, 112370.473450, 1937.066185, 0.521419, -0.220515, -92.540800),
}
DBAT_PHOTO_SIGMA = {  # Xc, Yc, Zc (m) deviations, for a looser check of the covariance
    "1": (0.465, 0.657, 0.097), "2": (0.397, 0.743, 0.0935), "3": (0.343, 0.565, 0.0567),
    "4": (0.376, 0.869, 0.103), "5": (0.797, 0.655, 0.161),
}
DBAT_CHECK_DIFF = {"351": (0.167, 0.008, -0.459), "410": (0.096, -0.296, 0.136)}
DBAT_SIGMA0 = 1.1786
DBAT_REDUNDANCY = 1261


def _csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def load_sxb():
    """The project as a BundleProblem (a stand-in for the pipeline's reader)."""
    width, height, pix = 8858, 12996, 0.006
    x0, y0 = 0.003, 0.177  # principal point, photo axes (project.toml)
    rows = _csv(SXB / "image_points.csv")
    ctrl = _csv(SXB / "control.csv")
    photos = sorted({r["photo"] for r in rows}, key=int)
    points = sorted({r["point"] for r in rows} | {c["point"] for c in ctrl})
    pi = {p: i for i, p in enumerate(photos)}
    qi = {p: i for i, p in enumerate(points)}
    col = np.array([float(r["x"]) for r in rows])
    row = np.array([float(r["y"]) for r in rows])
    xy = np.column_stack([(col - width / 2) * pix - x0, (height / 2 - row) * pix - y0])
    sig_px = np.array([float(r["sigma"]) for r in rows])
    enh = np.array([[float(c[k]) for k in ("E", "N", "H")] for c in ctrl])
    origin = enh.mean(axis=0)  # LOCAL: the project frame shifted to the mean of all control
    full = [i for i, c in enumerate(ctrl) if c["type"] == "XYZ"]
    prob = BundleProblem(
        photo_ids=photos, point_ids=points, focal_mm=np.full(len(photos), 123.9392),
        obs_photo=np.array([pi[r["photo"]] for r in rows]), obs_point=np.array([qi[r["point"]] for r in rows]),
        obs_xy_mm=xy, obs_sigma_mm=sig_px * pix, obs_group=(sig_px > 0.75).astype(int),
        group_names=["markpts", "smartpts"],
        ctrl_point=np.array([qi[ctrl[i]["point"]] for i in full]), ctrl_xyz_m=enh[full] - origin,
        ctrl_sigma_m=np.array([[float(ctrl[i][k]) for k in ("sigma_E", "sigma_N", "sigma_H")] for i in full]))
    checks = {c["point"]: (qi[c["point"]], enh[i]) for i, c in enumerate(ctrl) if c["type"] == "CHECK"}
    return prob, origin, checks


@pytest.fixture(scope="module")
def sxb():
    prob, origin, checks = load_sxb()
    start = initial.start_values(prob)
    return prob, origin, checks, adjust(prob, start)


def test_sxb_sigma0_and_redundancy(sxb):
    prob, _, _, res = sxb
    assert res.redundancy == DBAT_REDUNDANCY
    assert res.sigma0 == pytest.approx(DBAT_SIGMA0, abs=5e-4)
    assert res.point_solved.all()  # point 403: one ray, kept by its control
    assert not res.warnings or all("~" in w for w in res.warnings)


def test_sxb_exterior_orientation(sxb):
    prob, origin, _, res = sxb
    for i, pid in enumerate(prob.photo_ids):
        ref = np.array(DBAT_PHOTOS[pid])
        np.testing.assert_allclose(res.photo_xyz_m[i] + origin, ref[:3], rtol=0, atol=0.005, err_msg=pid)
        np.testing.assert_allclose(np.degrees(res.photo_angles_rad[i]), ref[3:], rtol=0, atol=0.0005,
                                   err_msg=pid)
        np.testing.assert_allclose(res.sigma_photo[i, :3], DBAT_PHOTO_SIGMA[pid], rtol=0.01, err_msg=pid)


def test_sxb_check_points(sxb):
    _, origin, checks, res = sxb
    assert set(checks) == set(DBAT_CHECK_DIFF)
    for pid, (j, given) in checks.items():
        diff = res.points_m[j] + origin - given  # computed - given, as DBAT's "Diff"
        np.testing.assert_allclose(diff, DBAT_CHECK_DIFF[pid], rtol=0, atol=0.005, err_msg=pid)


def test_sxb_statistics(sxb):
    prob, _, _, res = sxb
    total = np.nansum(res.redundancy_number) + np.nansum(res.ctrl_redundancy_number)
    assert total == pytest.approx(res.redundancy, abs=1e-6)
    assert set(res.variance_components) == {"markpts", "smartpts", "control"}
    assert sum(v["redundancy"] for v in res.variance_components.values()) == pytest.approx(res.redundancy)
    # DBAT: "high correlation" omega ~ Yc and phi ~ Xc on every photo
    for pid in prob.photo_ids:
        assert any(w.startswith(f"photo {pid} omega ~ photo {pid} Y: -1.00") for w in res.warnings)
        assert any(w.startswith(f"photo {pid} phi ~ photo {pid} X: 1.00") for w in res.warnings)
    # DBAT: the largest mark residual is OP 563 on photo 5 (2.729 px)
    px = np.hypot(*res.residual_mm.T) / 0.006
    k = int(np.nanargmax(px))
    assert (prob.point_ids[prob.obs_point[k]], prob.photo_ids[prob.obs_photo[k]]) == ("563", "5")
    assert px[k] == pytest.approx(2.729, abs=0.002)


# ---------------------------------------------------------------------------------------
# Synthetic blocks
# ---------------------------------------------------------------------------------------

FOCAL_MM = 153.0
HALF_FORMAT_MM = 100.0


def make_block(n_strips=3, n_per_strip=5, n_points=400, seed=1, noise_um=0.0, n_ctrl=8,
               ctrl_noise=False, height_m=1500.0):
    """A vertical block (60 % overlap, 30 % sidelap) with truth; returns problem, truth, start."""
    rng = np.random.default_rng(seed)
    foot = 2 * HALF_FORMAT_MM / FOCAL_MM * height_m
    base, spacing = 0.4 * foot, 0.7 * foot
    cams, angs = [], []
    for s in range(n_strips):
        for k in range(n_per_strip):
            cams.append([k * base, s * spacing, height_m + rng.normal(0, 10)])
            angs.append([rng.normal(0, 0.02), rng.normal(0, 0.02), (np.pi if s % 2 else 0.0) + rng.normal(0, 0.03)])
    cams, angs = np.array(cams), np.array(angs)
    lo = cams[:, :2].min(axis=0) - 0.3 * foot
    hi = cams[:, :2].max(axis=0) + 0.3 * foot
    pts = np.column_stack([rng.uniform(lo[0], hi[0], n_points), rng.uniform(lo[1], hi[1], n_points),
                           rng.normal(0, 30, n_points)])
    n_p = len(cams)
    ph, pt = np.meshgrid(np.arange(n_p), np.arange(n_points), indexing="ij")
    ph, pt = ph.ravel(), pt.ravel()
    xy, depth, _, _ = bundle.collinearity(np.full(n_p, FOCAL_MM), cams, angs, pts, ph, pt, jacobian=False)
    inside = (depth < 0) & (np.abs(xy) < HALF_FORMAT_MM).all(axis=1)
    ph, pt, xy = ph[inside], pt[inside], xy[inside]
    sigma_mm = 0.005
    xy = xy + rng.normal(0, noise_um * 1e-3, xy.shape)
    # control: the points nearest to the corners and edge midpoints of the block
    targets = [[a, b] for a in (lo[0], (lo[0] + hi[0]) / 2, hi[0]) for b in (lo[1], (lo[1] + hi[1]) / 2, hi[1])]
    seen = np.bincount(pt, minlength=n_points) >= 2
    cand = np.flatnonzero(seen)
    ctrl = []
    for t in targets[:n_ctrl] if n_ctrl <= 9 else targets:
        d = np.hypot(*(pts[cand, :2] - t).T)
        for j in cand[np.argsort(d)]:
            if j not in ctrl:
                ctrl.append(int(j))
                break
    ctrl = np.array(ctrl[:n_ctrl], dtype=int)
    csig = np.tile([0.02, 0.02, 0.04], (len(ctrl), 1))
    cxyz = pts[ctrl] + (rng.normal(0, 1, csig.shape) * csig if ctrl_noise else 0.0)
    prob = BundleProblem(
        photo_ids=[f"{100 + i}" for i in range(n_p)], point_ids=[f"P{j}" for j in range(n_points)],
        focal_mm=np.full(n_p, FOCAL_MM), obs_photo=ph, obs_point=pt, obs_xy_mm=xy,
        obs_sigma_mm=np.full(len(ph), sigma_mm), obs_group=np.zeros(len(ph), int), group_names=["image"],
        ctrl_point=ctrl, ctrl_xyz_m=cxyz, ctrl_sigma_m=csig)
    truth = BundleStart(cams, angs, pts)
    return prob, truth


def perturbed(truth: BundleStart, seed=2, pos_m=20.0, ang_rad=0.01, pt_m=5.0) -> BundleStart:
    rng = np.random.default_rng(seed)
    return BundleStart(truth.photo_xyz_m + rng.normal(0, pos_m, truth.photo_xyz_m.shape),
                       truth.photo_angles_rad + rng.normal(0, ang_rad, truth.photo_angles_rad.shape),
                       truth.points_m + rng.normal(0, pt_m, truth.points_m.shape))


def angle_error(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a - b + np.pi) % (2 * np.pi) - np.pi


def solved_mask(prob: BundleProblem) -> np.ndarray:
    return np.bincount(prob.obs_point, minlength=prob.n_points) >= 2


def test_noise_free_recovers_truth():
    prob, truth = make_block()
    start = initial.start_values(prob)
    res = adjust(prob, start)
    np.testing.assert_allclose(res.photo_xyz_m, truth.photo_xyz_m, atol=1e-6, rtol=0)
    np.testing.assert_allclose(angle_error(res.photo_angles_rad, truth.photo_angles_rad), 0, atol=1e-6, rtol=0)
    assert (np.abs(res.photo_angles_rad) <= np.pi).all()
    ok = res.point_solved
    assert ok.sum() == solved_mask(prob).sum()
    np.testing.assert_allclose(res.points_m[ok], truth.points_m[ok], atol=1e-6, rtol=0)
    assert np.isnan(res.points_m[~ok]).all()
    assert res.sigma0 < 1e-6
    assert res.iterations <= 10
    assert np.nanmax(np.abs(res.residual_mm)) < 1e-9


def test_noise_gives_sigma0_one():
    prob, truth = make_block(n_points=600, noise_um=5.0, ctrl_noise=True, seed=5)
    res = adjust(prob, perturbed(truth))
    assert res.redundancy > 1000
    assert abs(res.sigma0 - 1.0) < 0.1
    # errors of the result are consistent with its a-posteriori sigmas
    z = (res.photo_xyz_m - truth.photo_xyz_m) / res.sigma_photo[:, :3]
    assert np.sqrt(np.mean(z**2)) < 2.0


def test_jacobian_matches_finite_differences():
    prob, truth = make_block(n_strips=2, n_per_strip=3, n_points=60, seed=3)
    f = prob.focal_mm
    ph, pt = prob.obs_photo, prob.obs_point
    c, a, x = truth.photo_xyz_m, truth.photo_angles_rad, truth.points_m
    _, _, jc, jp = bundle.collinearity(f, c, a, x, ph, pt)
    h = {"pos": 1e-3, "ang": 1e-7, "pt": 1e-3}
    for k in range(6):
        step = h["pos"] if k < 3 else h["ang"]
        cp, cm, ap, am = c.copy(), c.copy(), a.copy(), a.copy()
        if k < 3:
            cp[:, k] += step
            cm[:, k] -= step
        else:
            ap[:, k - 3] += step
            am[:, k - 3] -= step
        xp, *_ = bundle.collinearity(f, cp, ap, x, ph, pt, jacobian=False)
        xm, *_ = bundle.collinearity(f, cm, am, x, ph, pt, jacobian=False)
        np.testing.assert_allclose(jc[:, :, k], (xp - xm) / (2 * step), rtol=1e-5, atol=1e-9)
    for k in range(3):
        xp_, xm_ = x.copy(), x.copy()
        xp_[:, k] += h["pt"]
        xm_[:, k] -= h["pt"]
        xp, *_ = bundle.collinearity(f, c, a, xp_, ph, pt, jacobian=False)
        xm, *_ = bundle.collinearity(f, c, a, xm_, ph, pt, jacobian=False)
        np.testing.assert_allclose(jp[:, :, k], (xp - xm) / (2 * h["pt"]), rtol=1e-5, atol=1e-9)


def _with_gnss_imu(prob: BundleProblem, truth: BundleStart, seed=7) -> BundleProblem:
    rng = np.random.default_rng(seed)
    g = np.arange(0, prob.n_photos, 2)
    prob.gnss_photo = g
    prob.gnss_sigma_m = np.full((len(g), 3), 0.1)
    prob.gnss_xyz_m = truth.photo_xyz_m[g] + rng.normal(0, 0.1, (len(g), 3))
    i = np.arange(1, prob.n_photos, 3)
    prob.imu_photo = i
    prob.imu_sigma_rad = np.full((len(i), 3), 1e-4)
    prob.imu_angles_rad = truth.photo_angles_rad[i] + rng.normal(0, 1e-4, (len(i), 3))
    return prob


def dense_reference(prob: BundleProblem, res) -> dict:
    """Full normal matrix, its inverse and the redundancy numbers, formed densely."""
    ok = res.point_solved
    act = np.flatnonzero(res.active)
    n_p = prob.n_photos
    col = -np.ones(prob.n_points, int)
    col[ok] = 6 * n_p + 3 * np.arange(ok.sum())
    n_u = 6 * n_p + 3 * ok.sum()
    _, _, jc, jp = bundle.collinearity(prob.focal_mm, res.photo_xyz_m, res.photo_angles_rad,
                                       np.nan_to_num(res.points_m), prob.obs_photo[act], prob.obs_point[act])
    sig = np.asarray(prob.obs_sigma_mm, dtype=float)[act]
    sig = sig[:, None] if sig.ndim == 1 else sig
    m = len(act)
    img = np.zeros((m, 2, n_u))
    rows = np.arange(m)[:, None]
    img[rows, :, 6 * prob.obs_photo[act][:, None] + np.arange(6)] = np.swapaxes(jc / sig[:, :, None], 1, 2)
    img[rows, :, col[prob.obs_point[act]][:, None] + np.arange(3)] = np.swapaxes(jp / sig[:, :, None], 1, 2)
    blocks = [img.reshape(2 * m, n_u)]
    k, c = np.nonzero(res.ctrl_active)
    a = np.zeros((len(k), n_u))
    a[np.arange(len(k)), col[prob.ctrl_point[k]] + c] = 1 / prob.ctrl_sigma_m[k, c]
    blocks.append(a)
    for photos, sg, off in ((prob.gnss_photo, prob.gnss_sigma_m, 0), (prob.imu_photo, prob.imu_sigma_rad, 3)):
        if photos is None:
            continue
        g, c = np.nonzero(np.ones_like(sg, bool))
        a = np.zeros((len(g), n_u))
        a[np.arange(len(g)), 6 * photos[g] + off + c] = 1 / sg[g, c]
        blocks.append(a)
    a = np.vstack(blocks)
    q = np.linalg.inv(a.T @ a)
    rr = 1 - np.sum((a @ q) * a, axis=1)
    return {"q": q, "r_img": rr[:2 * m].reshape(-1, 2), "r_all": rr, "col": col}


def test_redundancy_numbers_against_dense():
    prob, truth = make_block(n_points=200, noise_um=5.0, seed=11)
    prob = _with_gnss_imu(prob, truth)
    res = adjust(prob, perturbed(truth))
    ref = dense_reference(prob, res)
    assert ref["r_all"].sum() == pytest.approx(res.redundancy, abs=1e-6)
    total = (np.nansum(res.redundancy_number) + np.nansum(res.ctrl_redundancy_number))
    n_gnss_imu = res.redundancy - total
    assert total + n_gnss_imu == pytest.approx(res.redundancy)
    np.testing.assert_allclose(res.redundancy_number[res.active], ref["r_img"], atol=1e-8)
    # photo and point sigmas = sigma0 * sqrt(diag Q)
    s0 = res.sigma0
    qd = np.sqrt(np.diag(ref["q"])) * s0
    np.testing.assert_allclose(res.sigma_photo.ravel(), qd[:6 * prob.n_photos], rtol=1e-7)
    ok = np.flatnonzero(res.point_solved)
    idx = (ref["col"][ok][:, None] + np.arange(3)).ravel()
    np.testing.assert_allclose(res.sigma_points[ok].ravel(), qd[idx], rtol=1e-7)
    # every group's redundancy, GNSS and IMU included, adds up
    groups = res.variance_components
    assert set(groups) == {"image", "control", "gnss", "imu"}
    assert sum(g["redundancy"] for g in groups.values()) == pytest.approx(res.redundancy, abs=1e-6)


def test_banded_inverse_matches_dense():
    prob, truth = make_block(n_strips=4, n_per_strip=9, n_points=900, seed=4)
    # a random SPD matrix with the photo pattern of the block
    n_p = prob.n_photos
    inc = sp.csr_matrix((np.ones(len(prob.obs_photo)), (prob.obs_photo, prob.obs_point)))
    pattern = (inc @ inc.T).toarray() > 0
    rng = np.random.default_rng(0)
    b = rng.normal(size=(6 * n_p, 6 * n_p)) * np.kron(pattern, np.ones((6, 6)))
    s = (b + b.T) / 2
    s = s + np.eye(6 * n_p) * (np.abs(s).sum(axis=1).max() * 0.6)
    adjacency = statistics.photo_adjacency(n_p, prob.obs_photo, prob.obs_point, prob.n_points)
    inv = statistics.BandedCholesky(sp.csr_matrix(s), *statistics.photo_order(adjacency))
    assert inv.n > 3 * inv.blk  # several column blocks: the Takahashi recurrence is exercised
    z = np.linalg.inv(s)
    i, k = np.nonzero(pattern)
    got = inv.photo_blocks(i, k)
    want = np.stack([z[6 * a:6 * a + 6, 6 * c:6 * c + 6] for a, c in zip(i, k)])
    np.testing.assert_allclose(got, want, atol=1e-12 * np.abs(z).max())


def _blundered():
    prob, truth = make_block(n_points=400, noise_um=5.0, ctrl_noise=True, seed=21)
    counts = np.bincount(prob.obs_point, minlength=prob.n_points)
    # three image observations of well-observed tie points on different photos, and a control height
    cand = np.flatnonzero((counts[prob.obs_point] >= 4) & ~np.isin(prob.obs_point, prob.ctrl_point))
    rng = np.random.default_rng(3)
    picks = []
    for m in rng.permutation(cand):
        if all(prob.obs_photo[m] != prob.obs_photo[p] and prob.obs_point[m] != prob.obs_point[p] for p in picks):
            picks.append(int(m))
        if len(picks) == 3:
            break
    bad = prob.obs_xy_mm.copy()
    bad[picks, 0] += 0.040  # 40 um
    blundered = BundleProblem(**{**prob.__dict__, "obs_xy_mm": bad,
                                 "ctrl_xyz_m": prob.ctrl_xyz_m.copy()})
    blundered.ctrl_xyz_m[2, 2] += 1.0
    return prob, blundered, truth, picks


def test_blunders_flagged_and_rejected():
    clean, dirty, truth, picks = _blundered()
    start = perturbed(truth)
    ref = adjust(clean, start)
    flagged = adjust(dirty, start)
    assert flagged.blunder[picks].all()
    assert flagged.ctrl_blunder[2, 2]
    assert flagged.sigma0 > ref.sigma0
    res = adjust(dirty, start, BundleOptions(reject_blunders=True))
    image = {(r["photo"], r["point"]) for r in res.rejections if r["kind"] == "image"}
    for m in picks:
        assert (dirty.photo_ids[dirty.obs_photo[m]], dirty.point_ids[dirty.obs_point[m]]) in image
    ctrl = [r for r in res.rejections if r["kind"] == "control"]
    assert any(r["point"] == dirty.point_ids[dirty.ctrl_point[2]] and r["component"] == "Z" for r in ctrl)
    assert len(res.rejections) <= 8  # the 4 blunders and at most a few false alarms (alpha 0.001)
    assert not res.active[picks].any()
    assert not res.ctrl_active[2, 2]
    assert res.rejections[0]["iteration"] == 1 and abs(res.rejections[0]["w"]) > res.critical_w
    # the cleaned solution is the clean one without the blundered observations (the false
    # alarms of the clean block are rejected in both)
    keep = np.setdiff1d(np.arange(len(clean.obs_point)), picks)
    without = BundleProblem(**{**clean.__dict__, **{k: getattr(clean, k)[keep] for k in (
        "obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group")}})
    without.ctrl_xyz_m = clean.ctrl_xyz_m.copy()
    without.ctrl_xyz_m[2, 2] = np.nan
    ref2 = adjust(without, start, BundleOptions(reject_blunders=True))
    assert len(ref2.rejections) == len(res.rejections) - 4
    np.testing.assert_allclose(res.photo_xyz_m, ref2.photo_xyz_m, atol=1e-5)
    np.testing.assert_allclose(res.points_m, ref2.points_m, atol=1e-5)
    assert res.sigma0 == pytest.approx(ref2.sigma0, rel=1e-6)
    # and within about its precision of the clean run with all observations
    d = np.abs(res.photo_xyz_m - ref.photo_xyz_m) / ref.sigma_photo[:, :3]
    assert d.max() < 2.0
    # an observation left out is still tested against the solution: its w stays large
    assert (np.nanmax(np.abs(res.w[picks]), axis=1) > res.critical_w).all()


def test_datum_defect_one_control_point():
    prob, truth = make_block(n_ctrl=1)
    with pytest.raises(SolutionError, match="datum defect.*1 full \\(XYZ\\) control point"):
        adjust(prob, perturbed(truth))


def test_collinear_control_is_a_datum_defect():
    prob, truth = make_block(n_ctrl=8)
    keep = np.argsort(truth.points_m[prob.ctrl_point, 1])[:3]
    prob.ctrl_point = prob.ctrl_point[keep]
    prob.ctrl_xyz_m = prob.ctrl_xyz_m[keep]
    prob.ctrl_sigma_m = prob.ctrl_sigma_m[keep]
    prob.ctrl_xyz_m[:, 1] = prob.ctrl_xyz_m[0, 1]  # on one east-west line (a rank defect, however slight)
    prob.ctrl_xyz_m[:, 2] = 0.0
    prob.ctrl_xyz_m[1, :2] = (prob.ctrl_xyz_m[0, :2] + prob.ctrl_xyz_m[2, :2]) / 2
    with pytest.raises(SolutionError, match="datum defect"):
        adjust(prob, perturbed(truth))


def test_gnss_only_datum():
    prob, truth = make_block(n_ctrl=0)
    prob.gnss_photo = np.arange(prob.n_photos)
    prob.gnss_xyz_m = truth.photo_xyz_m.copy()
    prob.gnss_sigma_m = np.full((prob.n_photos, 3), 0.05)
    res = adjust(prob, perturbed(truth))
    np.testing.assert_allclose(res.photo_xyz_m, truth.photo_xyz_m, atol=1e-6)


def test_single_ray_point_excluded_with_warning():
    prob, truth = make_block(n_points=200)
    counts = np.bincount(prob.obs_point, minlength=prob.n_points)
    m = int(np.flatnonzero(counts[prob.obs_point] == 2)[0])
    j = prob.obs_point[m]
    other = np.flatnonzero((prob.obs_point == j) & (np.arange(len(prob.obs_point)) != m))
    keep = np.setdiff1d(np.arange(len(prob.obs_point)), other)
    for name in ("obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group"):
        setattr(prob, name, getattr(prob, name)[keep])
    res = adjust(prob, perturbed(truth))
    assert np.isnan(res.points_m[j]).all()
    assert any(f"point {prob.point_ids[j]} is measured on only 1 photo" in w for w in res.warnings)


def test_photo_with_too_few_points():
    prob, truth = make_block()
    p = 7
    mine = np.flatnonzero(prob.obs_photo == p)
    drop = mine[3:]
    keep = np.setdiff1d(np.arange(len(prob.obs_point)), drop)
    for name in ("obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group"):
        setattr(prob, name, getattr(prob, name)[keep])
    # its remaining 3 points are fine; drop one more and it cannot be oriented
    keep = np.setdiff1d(np.arange(len(prob.obs_point)), [np.flatnonzero(prob.obs_photo == p)[0]])
    for name in ("obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group"):
        setattr(prob, name, getattr(prob, name)[keep])
    with pytest.raises(SolutionError, match=f"fewer than 3 measured points.*{prob.photo_ids[p]} \\(2\\)"):
        adjust(prob, perturbed(truth))


def test_not_converging_names_the_correction():
    prob, truth = make_block()
    with pytest.raises(SolutionError, match="did not converge in 1 iterations.*at (photo|point) "):
        adjust(prob, perturbed(truth), BundleOptions(max_iterations=1))


def test_progress_and_cancel():
    prob, truth = make_block()
    seen = []
    adjust(prob, perturbed(truth), progress=lambda f, m: seen.append((f, m)))
    assert seen and all(0 <= f <= 1 for f, _ in seen) and "iteration 1" in seen[0][1]
    with pytest.raises(Cancelled):
        adjust(prob, perturbed(truth), cancel=lambda: True)


def test_without_covariance():
    prob, truth = make_block(noise_um=3.0)
    res = adjust(prob, perturbed(truth), BundleOptions(covariance=False))
    assert np.isnan(res.sigma_photo).all() and np.isnan(res.w).all()
    assert res.sigma0 > 0


def test_start_values_of_a_tilted_block():
    prob, truth = make_block(seed=8)
    # tilt every camera by a few degrees: the homography start copes with any tilt
    rng = np.random.default_rng(1)
    truth.photo_angles_rad[:, :2] += rng.uniform(-0.15, 0.15, (prob.n_photos, 2))
    xy, *_ = bundle.collinearity(prob.focal_mm, truth.photo_xyz_m, truth.photo_angles_rad, truth.points_m,
                                 prob.obs_photo, prob.obs_point, jacobian=False)
    prob.obs_xy_mm = xy
    start = initial.start_values(prob)
    assert np.isfinite(start.photo_xyz_m).all()
    res = adjust(prob, start)
    np.testing.assert_allclose(res.photo_xyz_m, truth.photo_xyz_m, atol=1e-6)


def test_start_values_name_photos_that_cannot_be_placed():
    prob, truth = make_block(n_ctrl=3)
    # a photo whose points are seen by no other photo cannot be placed
    p = 0
    mine = prob.obs_photo == p
    prob.obs_point = np.where(mine, prob.n_points + np.arange(len(mine)) % 50, prob.obs_point)
    prob.point_ids = prob.point_ids + [f"Q{j}" for j in range(50)]
    with pytest.raises(SolutionError, match=f"cannot place photos {prob.photo_ids[p]}:"):
        initial.start_values(prob)


def test_rotation_convention():
    # the collinearity here is q ∝ A (X - C) with A = rotation.matrix: a point straight below a
    # vertical camera images at the principal point, and x grows with east for kappa = 0
    c = np.array([[0.0, 0.0, 1000.0]])
    a = np.zeros((1, 3))
    pts = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]])
    xy, depth, _, _ = bundle.collinearity(np.array([100.0]), c, a, pts, np.zeros(2, int), np.arange(2),
                                          jacobian=False)
    np.testing.assert_allclose(xy, [[0, 0], [10, 0]], atol=1e-12)
    assert (depth < 0).all()
    assert rotation.matrix(0.0, 0.0, 0.0) == pytest.approx(np.eye(3))
    assert math.isclose(statistics.critical_value(0.001), 3.2905, abs_tol=1e-4)


def test_closed_form_angle_derivatives_match_rotation_module():
    # collinearity() writes dA/d(omega, phi, kappa)·(X - C) in closed form; rotation.derivatives
    # (eqs. 8.2-8.4) is the reference
    rng = np.random.default_rng(9)
    n = 50
    ang = rng.uniform(-3, 3, (n, 3))
    ang[:, 1] = rng.uniform(-1.5, 1.5, n)
    c = rng.normal(0, 100, (n, 3))
    x = c + rng.normal(0, 100, (n, 3))
    x[:, 2] = c[:, 2] - 1000.0
    f = np.full(n, 100.0)
    _, depth, jc, _ = bundle.collinearity(f, c, ang, x, np.arange(n), np.arange(n))
    a = rotation.matrix(*ang.T)
    d = x - c
    uvw = np.einsum("nij,nj->ni", a, d)
    for k, da in enumerate(rotation.derivatives(*ang.T)):
        g = np.einsum("nij,nj->ni", da, d)
        w = uvw[:, 2]
        want_x = f / w * (-g[:, 0] + uvw[:, 0] / w * g[:, 2])
        want_y = f / w * (-g[:, 1] + uvw[:, 1] / w * g[:, 2])
        np.testing.assert_allclose(jc[:, 0, 3 + k], want_x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(jc[:, 1, 3 + k], want_y, rtol=1e-10, atol=1e-12)


def test_sparse_solver_paths_agree(monkeypatch):
    prob, truth = make_block(noise_um=4.0, seed=13)
    start = perturbed(truth)
    band = adjust(prob, start)
    monkeypatch.setattr(bundle, "BAND_FLOPS", 0.0)  # SuperLU: no band, no CHOLMOD
    monkeypatch.setattr(bundle, "BAND_FLOPS_NO_CHOLMOD", 0.0)
    monkeypatch.setattr(bundle, "_cholmod_cholesky", None)
    assert bundle.factorisation_kind(6 * prob.n_photos, 3) == "superlu"
    lu = adjust(prob, start)
    np.testing.assert_allclose(lu.photo_xyz_m, band.photo_xyz_m, atol=1e-7)
    np.testing.assert_allclose(lu.sigma_photo, band.sigma_photo, rtol=1e-9)

    class FakeCholmod:  # the interface of sksparse.cholmod.cholesky's Factor
        def __init__(self, a):
            self.lu = splu_module.splu(a.tocsc())

        def __call__(self, b):
            return self.lu.solve(b)

    import scipy.sparse.linalg as splu_module
    monkeypatch.setattr(bundle, "_cholmod_cholesky", FakeCholmod)
    ch = adjust(prob, start)
    np.testing.assert_allclose(ch.photo_xyz_m, band.photo_xyz_m, atol=1e-7)


def test_factorisation_chosen_by_size():
    """The rule docs/benchmark.md states: the band while n·b² is small; above, CHOLMOD when
    installed, else the band while bounded in cost and storage, then SuperLU."""
    assert bundle.factorisation_kind(5400, 32, cholmod=False) == "band"  # 30 x 30 photos
    assert bundle.factorisation_kind(5400, 32, cholmod=True) == "band"
    assert bundle.factorisation_kind(60000, 158, cholmod=True) == "cholmod"  # 100 x 100 photos
    assert bundle.factorisation_kind(60000, 158, cholmod=False) == "band"
    assert bundle.factorisation_kind(600000, 500, cholmod=False) == "superlu"


def test_collinear_points_on_a_photo_are_named():
    prob, truth = make_block(seed=17)
    p = 7
    mine = np.flatnonzero(prob.obs_photo == p)
    counts = np.bincount(prob.obs_point, minlength=prob.n_points)
    shared = mine[counts[prob.obs_point[mine]] >= 2][:3]
    keep = np.setdiff1d(np.arange(len(prob.obs_point)), np.setdiff1d(mine, shared))
    for name in ("obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group"):
        setattr(prob, name, getattr(prob, name)[keep])
    j = prob.obs_point[prob.obs_photo == p]
    truth.points_m[j[2]] = 0.5 * (truth.points_m[j[0]] + truth.points_m[j[1]])  # the 3 on a line
    prob.obs_xy_mm, *_ = bundle.collinearity(prob.focal_mm, truth.photo_xyz_m, truth.photo_angles_rad,
                                             truth.points_m, prob.obs_photo, prob.obs_point, jacobian=False)
    with pytest.raises(SolutionError, match=f"singular.*photo {prob.photo_ids[p]} "):
        adjust(prob, perturbed(truth, pos_m=1.0, ang_rad=1e-3, pt_m=0.5))


def test_imu_angles_wrap_around():
    prob, truth = make_block(noise_um=2.0, seed=19)
    prob.imu_photo = np.arange(prob.n_photos)
    prob.imu_angles_rad = truth.photo_angles_rad + 2 * np.pi  # the same attitudes, one turn on
    prob.imu_sigma_rad = np.full((prob.n_photos, 3), 1e-3)
    res = adjust(prob, perturbed(truth))
    assert np.abs(res.imu_residual_rad).max() < 1e-2
    np.testing.assert_allclose(angle_error(res.photo_angles_rad, truth.photo_angles_rad), 0, atol=1e-3)


def test_partial_control_and_start_values():
    prob, truth = make_block(n_ctrl=9, noise_um=3.0, ctrl_noise=True, seed=23)
    prob.ctrl_xyz_m[[0, 1], 2] = np.nan  # two XY-only points
    prob.ctrl_xyz_m[[2, 3], :2] = np.nan  # two height-only points
    start = initial.start_values(prob)
    res = adjust(prob, start)
    assert np.isnan(res.ctrl_residual_m[[0, 1], 2]).all() and np.isnan(res.ctrl_w[[2, 3], :2]).all()
    assert np.isfinite(res.ctrl_residual_m[4:]).all()
    assert res.n_observations == 2 * int(res.active.sum()) + int(np.isfinite(prob.ctrl_xyz_m).sum())
    ok = res.point_solved
    assert np.abs(res.points_m[ok] - truth.points_m[ok]).max() < 10 * np.nanmax(res.sigma_points[ok])


def test_missing_start_points_are_intersected():
    prob, truth = make_block(noise_um=2.0, seed=29)
    start = perturbed(truth, pos_m=2.0, ang_rad=1e-3, pt_m=1.0)
    start.points_m[::3] = np.nan
    res = adjust(prob, start)
    ok = res.point_solved
    assert np.abs(res.points_m[ok] - truth.points_m[ok]).max() < 1.0
