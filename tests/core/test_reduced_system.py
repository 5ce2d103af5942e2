"""The reduced camera system formed block by block from pairs of observations.

``statistics.PhotoPairs`` sums Y_a W_bᵀ over the pairs of observations of a common point into
the 6×6 photo blocks of S = U − W V⁻¹ Wᵀ and puts them straight into the band of
``BandedCholesky``. Checked here against the sparse product it replaced (scipy.sparse, the
whole matrices), on a simulated block with fixed control coordinates, rejected observations,
an excluded point and Marquardt damping, on the bundled sample (film, image model) and on the
camcal network with its camera parameters as unknowns (the border S_pk, S_kk); and the
cofactors of every observation, rejected ones too, against the inverse of the full normal
matrix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from test_bundle import make_block, perturbed

from aerotri_core.bundle import solver
from aerotri_core.bundle import statistics as stats
from aerotri_core.bundle.link import problem_from, start_from
from aerotri_core.bundle.problem import BundleProblem, BundleStart
from aerotri_core.geometry.frames import LocalFrame, project_origin
from aerotri_core.imaging.forward import CAMERA_PARAMS
from aerotri_core.imaging.refine import refine
from aerotri_core.pipeline import Progress, local_control, strip_method
from aerotri_core.project import read_project

ROOT = Path(__file__).resolve().parents[2]


def _model(prob: BundleProblem, start: BundleStart) -> tuple[solver._Model, solver._State]:
    """The solver's model of ``prob`` with the photo order ``adjust`` gives it, and the start state."""
    checked = prob.checked()
    model = solver._Model(checked, start.points_m)
    adj = stats.photo_adjacency(checked.n_photos, checked.obs_photo, checked.obs_point, checked.n_points)
    model.order, model.bandwidth = stats.photo_order(adj, start.photo_xyz_m[:, :2])
    k0 = model.calib.k0.copy() if model.calib is not None else np.zeros(0)
    x0 = np.where(np.isfinite(start.points_m), start.points_m, 0.0)
    if model.any_fixed:
        kk, cc = np.nonzero(model.cfixed)
        x0[checked.ctrl_point[kk], cc] = checked.ctrl_xyz_m[kk, cc]
    return model, solver._State(start.photo_xyz_m.copy(), start.photo_angles_rad.copy(), x0, k0)


def _sparse_reduced(model: solver._Model, lin, lam: float) -> dict:
    """S, its right-hand side and the camera border by whole sparse matrices (the former ``reduce``)."""
    u, v = lin.u.copy(), lin.v.copy()
    if lam > 0:
        u[:, np.arange(6), np.arange(6)] *= 1 + lam
        v[:, np.arange(3), np.arange(3)] *= 1 + lam
    vinv = sp.block_diag(list(model.invert_points(v, 0)), format="csr")
    y = (lin.w @ vinv).tocsr()
    s = (sp.block_diag(list(u), format="csr") - y @ lin.w.T).toarray()
    out = {"s": 0.5 * (s + s.T), "rhs": lin.bc.ravel() - y @ lin.bp.ravel()}
    if lin.kk is not None:
        n_k = lin.kk.shape[0]
        wk = np.transpose(lin.wk, (1, 0, 2)).reshape(n_k, -1)  # (n_k, 3N)
        kk = lin.kk + (np.diag(np.diag(lin.kk)) * lam if lam > 0 else 0.0)
        out["s_pk"] = lin.hk.reshape(6 * model.n_p, n_k) - y @ wk.T
        s_kk = kk - wk @ (vinv @ wk.T)
        out["s_kk"] = 0.5 * (s_kk + s_kk.T)
        out["rhs_k"] = lin.bk - wk @ (vinv @ lin.bp.ravel())
    return out


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _block_case():
    """A 3 × 5 block: two control coordinates held fixed, observations rejected, a point left
    with one ray (excluded), from perturbed start values."""
    prob, truth = make_block(noise_um=3.0, seed=5)
    prob.ctrl_sigma_m[0, :] = 0.0  # a fixed XYZ point
    prob.ctrl_sigma_m[3, 2] = 0.0  # a fixed height
    model, state = _model(prob, perturbed(truth, pos_m=2.0, ang_rad=0.002, pt_m=0.5))
    counts = np.bincount(model.pt, minlength=model.n_n)
    two_rays = np.flatnonzero((counts == 2) & ~np.isin(np.arange(model.n_n), prob.ctrl_point))[0]
    model.obs_on[np.flatnonzero(model.pt == two_rays)[0]] = False  # its point is excluded
    rng = np.random.default_rng(3)
    many = np.flatnonzero(counts[model.pt] >= 4)
    model.obs_on[rng.choice(many, 12, replace=False)] = False
    model.refresh()
    assert model.point_excluded[two_rays] and model.fixed_on.sum() == 4
    return model, state


def _sample_case():
    """The bundled sample (a film strip through its image model) from the strip method's start."""
    project = read_project(ROOT / "resources" / "sample" / "project.toml", "bundle")
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    control = local_control(project, frame, None)
    _, ground, _, control, _ = strip_method(project, refined, frame, control, Progress(None, None))
    prob, _ = problem_from(project, refined, control, frame)
    return _model(prob, start_from(prob, ground, project))


def _camcal_case():
    """DBAT's camcal network with its 8 camera parameters as unknowns (the camera border)."""
    project = read_project(ROOT / "tests" / "data" / "camcal" / "project.toml")
    project.options.calibrate = {"default": CAMERA_PARAMS}
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    prob, _ = problem_from(project, refined, local_control(project, frame, None), frame)
    model, state = _model(prob, start_from(prob, None, project))
    assert model.n_k == 8 and model.any_fixed
    return model, state


CASES = {"block": _block_case, "sample": _sample_case, "camcal": _camcal_case}


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    return CASES[request.param]()


@pytest.mark.parametrize("lam", [0.0, 1e-3])
def test_s_from_pairs_is_the_sparse_product(case, lam):
    model, state = case
    lin = model.normals(state)
    red = model.reduce(lin, lam, 1)
    ref = _sparse_reduced(model, lin, lam)
    s = red.s.toarray()
    assert np.array_equal(s, s.T)  # one triangle formed, mirrored
    assert _rel(s, ref["s"]) < 1e-12
    assert np.array_equal(red.blocks.diagonal(), np.diag(s))
    assert _rel(red.rhs, ref["rhs"]) < 1e-12
    if model.n_k:
        for name in ("s_pk", "s_kk", "rhs_k"):
            assert _rel(getattr(red, name), ref[name]) < 1e-12, name
    # every photo pair sharing an active point has its block, and no other
    on = model.ia
    inc = sp.csr_matrix((np.ones(len(on)), (model.ph[on], model.pt[on])), shape=(model.n_p, model.n_n))
    pattern = (inc @ inc.T).toarray() > 0
    blocks = np.abs(s).reshape(model.n_p, 6, model.n_p, 6).max(axis=(1, 3)) > 0
    assert np.array_equal(blocks, pattern | np.eye(model.n_p, dtype=bool))


def test_the_band_from_blocks_is_the_band_from_the_sparse_matrix(case):
    model, state = case
    lin = model.normals(state)
    red = model.reduce(lin, 0.0, 1)
    from_blocks = stats.BandedCholesky(red.blocks, model.order, model.bandwidth)
    from_sparse = stats.BandedCholesky(sp.csr_matrix(_sparse_reduced(model, lin, 0.0)["s"]), model.order,
                                       model.bandwidth)
    assert from_blocks.lb.shape == from_sparse.lb.shape
    assert _rel(from_blocks.lb, from_sparse.lb) < 1e-11  # the same matrix to rounding, factored
    x = from_blocks.solve(red.rhs)
    assert _rel(red.s @ x, red.rhs) < 1e-9
    # the solver's step (band, back substitution blockwise) solves the full normal equations
    d_photo, d_point, d_cam = solver._solve_reduced(model, red, lin, 1e12, True, 1)
    n = 6 * model.n_p + 3 * model.n_n
    full = np.zeros((n, n))
    full[:6 * model.n_p, :6 * model.n_p] = sp.block_diag(list(lin.u)).toarray()
    full[6 * model.n_p:, 6 * model.n_p:] = sp.block_diag(list(lin.v)).toarray()
    w = lin.w.toarray()
    full[:6 * model.n_p, 6 * model.n_p:] = w
    full[6 * model.n_p:, :6 * model.n_p] = w.T
    rhs = np.concatenate([lin.bc.ravel(), lin.bp.ravel()])
    step = np.concatenate([d_photo.ravel(), d_point.ravel()])
    if model.n_k:  # bordered by the camera parameters
        wk = np.transpose(lin.wk, (1, 0, 2)).reshape(model.n_k, -1)
        border = np.vstack([lin.hk.reshape(6 * model.n_p, -1), wk.T])
        full = np.block([[full, border], [border.T, lin.kk]])
        rhs = np.concatenate([rhs, lin.bk])
        step = np.concatenate([step, d_cam])
    assert _rel(full @ step, rhs) < 1e-8


def test_cofactors_of_every_observation_against_the_inverse_normal_matrix():
    model, state = _block_case()
    lin = model.normals(state)
    red = model.reduce(lin, 0.0, 0)
    inv = stats.BandedCholesky(red.blocks, model.order, model.bandwidth)
    every = np.flatnonzero(model.point_on[model.pt])  # rejected observations of solved points too
    active = np.isin(every, model.ia)
    assert (~active).sum() == 12
    _, jc, jp, _, _ = model.linearise_all(state, every)
    cof = stats.observation_cofactors(inv, red.vinv, lin.wb, model.pairs, model.ph[model.ia],
                                      model.pt[model.ia], model.ph[every], model.pt[every], jc, jp, active,
                                      model.n_p, model.n_n)
    n_p, n_n = model.n_p, model.n_n
    n = 6 * n_p + 3 * n_n
    full = np.zeros((n, n))
    full[:6 * n_p, :6 * n_p] = sp.block_diag(list(lin.u)).toarray()
    full[6 * n_p:, 6 * n_p:] = sp.block_diag(list(lin.v)).toarray()
    full[:6 * n_p, 6 * n_p:] = lin.w.toarray()
    full[6 * n_p:, :6 * n_p] = lin.w.toarray().T
    q = np.linalg.inv(full)
    ph, pt = model.ph[every], model.pt[every]
    rows = 6 * ph[:, None] + np.arange(6)
    cols = 6 * n_p + 3 * pt[:, None] + np.arange(3)
    want_cp = q[rows[:, :, None], cols[:, None, :]]
    q_photo = np.stack([q[6 * i:6 * i + 6, 6 * i:6 * i + 6] for i in range(n_p)])
    on = np.flatnonzero(model.point_on)
    q_point = np.stack([q[6 * n_p + 3 * j:6 * n_p + 3 * j + 3, 6 * n_p + 3 * j:6 * n_p + 3 * j + 3] for j in on])
    j9 = np.concatenate([jc, jp], axis=2)
    idx = np.concatenate([rows, cols], axis=1)
    want_obs = np.einsum("eij,ejk,eik->ei", j9, q[idx[:, :, None], idx[:, None, :]], j9)
    assert _rel(cof.q_photo, q_photo) < 1e-9
    assert _rel(cof.q_point[on], q_point) < 1e-9
    assert _rel(cof.q_cp, want_cp) < 1e-9
    assert _rel(cof.q_cp[~active], want_cp[~active]) < 1e-9  # the rejected ones, by the general path
    assert _rel(cof.q_obs, want_obs) < 1e-9


def test_photo_pairs_cover_every_pair_once():
    """Each pair of observations of a point with photo(a) ≥ photo(b) once (both orders on one photo),
    sorted by block; the cofactor plan holds every ordered pair and its block's transpose."""
    rng = np.random.default_rng(0)
    n_photos, n_points, m = 7, 30, 140
    photo = rng.integers(0, n_photos, m)
    point = rng.integers(0, n_points, m)
    pairs = stats.photo_pairs(photo, point, n_photos, n_points)
    want = sorted((a, b) for a in range(m) for b in range(m) if point[a] == point[b] and photo[a] >= photo[b])
    assert sorted(zip(pairs.a.tolist(), pairs.b.tolist())) == want
    keys = np.concatenate([pairs.diag_photos, n_photos + pairs.off_i * n_photos + pairs.off_k])
    assert np.array_equal(keys, pairs.block_key) and np.all(np.diff(keys) > 0)
    assert np.all(pairs.off_i > pairs.off_k)
    y, w_t = rng.normal(size=(m, 6, 3)), rng.normal(size=(m, 3, 6))
    sums = pairs.block_sums(y, w_t)
    for g, key in enumerate(keys):
        i, k = (key, key) if key < n_photos else divmod(key - n_photos, n_photos)
        sel = [(a, b) for a, b in want if photo[a] == i and photo[b] == k]
        np.testing.assert_allclose(sums[g], sum(y[a] @ w_t[b] for a, b in sel), rtol=1e-13, atol=1e-13)
    # Σ_b Q(photo a, photo b) W_b with Q a random symmetric matrix on the pattern
    q_full = rng.normal(size=(6 * n_photos, 6 * n_photos))
    q_full = q_full + q_full.T
    q_diag = np.stack([q_full[6 * i:6 * i + 6, 6 * i:6 * i + 6] for i in range(n_photos)])
    q_off = np.stack([q_full[6 * i:6 * i + 6, 6 * k:6 * k + 6] for i, k in zip(pairs.off_i, pairs.off_k)])
    w = rng.normal(size=(m, 6, 3))
    got = pairs.cofactor_sums(q_diag, q_off, w)
    for a in range(m):
        want_a = sum(q_full[6 * photo[a]:6 * photo[a] + 6, 6 * photo[b]:6 * photo[b] + 6] @ w[b]
                     for b in np.flatnonzero(point == point[a]))
        np.testing.assert_allclose(got[a], want_a, rtol=1e-12, atol=1e-12)
