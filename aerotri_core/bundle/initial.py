"""Start values for the bundle adjustment where no strip solution is given.

1. Photos that see at least 4 full (XYZ) control points are placed by space resection:
   a plane-to-image homography (control projected onto its mean height) gives the
   attitude and position of a camera of any tilt over flat ground; if that fails, a
   vertical start (omega = phi = 0, kappa and the plan position from a 2-D similarity,
   the height from its scale or from ``flying_height_m``). Either is refined by an
   iterative resection on the collinearity equations.
2. Every point seen by at least 2 placed photos is intersected (least squares ray
   intersection); control points keep their given coordinates.
3. Photos still unplaced that see at least 4 known points are resected on them; 2 and 3
   repeat while photos are placed.
4. If photos remain (no photo sees 4 control points, the usual case of a large block with
   sparse control), a planimetric block adjustment of near-vertical photos (one 2-D
   similarity per photo, tied by the common points, fixed by the XY control: one linear
   sparse solve) places them; their tilts are then refined by resection on intersected
   points. Photos that still cannot be placed are named in a SolutionError.

Everything is vectorised over observations; photos are solved together.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from ..errors import SolutionError
from ..geometry import rotation
from ..geometry.collinearity import collinearity
from .problem import BundleProblem, BundleStart, CheckedProblem
from .statistics import block_sum

MIN_POINTS = 4
REFINE_ROUNDS = 1  # resections of the plan-block photos on intersected points


def start_values(problem: BundleProblem, flying_height_m: float | None = None) -> BundleStart:
    """Positions and attitudes of all photos and coordinates of all points (local frame).

    ``flying_height_m`` is the height of the cameras above the ground (flying height minus
    ground height); it is used for the vertical fallback start only, which otherwise takes
    the height from the image scale. Points that cannot be placed are NaN (the bundle
    excludes them); points seen by one photo only are put on the ray at the mean height.
    """
    prob = problem.checked()
    n_p, n_n = prob.n_photos, prob.n_points
    ph, pt = prob.obs_photo, prob.obs_point
    c = np.full((n_p, 3), np.nan)
    ang = np.full((n_p, 3), np.nan)
    placed = np.zeros(n_p, bool)
    # photos with both GNSS position and IMU attitude are placed directly
    if len(prob.gnss_photo) and len(prob.imu_photo):
        g_ok = np.isfinite(prob.gnss_xyz_m).all(axis=1)
        i_ok = np.isfinite(prob.imu_angles_rad).all(axis=1)
        both = np.intersect1d(prob.gnss_photo[g_ok], prob.imu_photo[i_ok])
        gi = {int(p): k for k, p in enumerate(prob.gnss_photo)}
        ii = {int(p): k for k, p in enumerate(prob.imu_photo)}
        for p in both:
            c[p] = prob.gnss_xyz_m[gi[int(p)]]
            ang[p] = prob.imu_angles_rad[ii[int(p)]]
        placed[both] = True
    known = np.full((n_n, 3), np.nan)
    full = np.isfinite(prob.ctrl_xyz_m).all(axis=1)
    known[prob.ctrl_point[full]] = prob.ctrl_xyz_m[full]
    is_ctrl = np.zeros(n_n, bool)
    is_ctrl[prob.ctrl_point[full]] = True
    z_ref = _ground_height(prob, flying_height_m)
    while True:
        if placed.any():
            pts = intersect(prob, c, ang, placed)
            new = ~is_ctrl & np.isfinite(pts).all(axis=1)
            known[new] = pts[new]
        todo = ~placed
        if not todo.any():
            break
        obs_known = np.isfinite(known[pt]).all(axis=1) & todo[ph]
        pairs = np.unique(ph[obs_known] * n_n + pt[obs_known])
        n_known = np.bincount(pairs // n_n, minlength=n_p)
        cand = np.flatnonzero(todo & (n_known >= MIN_POINTS))
        if cand.size == 0:
            break
        cc, aa, ok = resect(prob, cand, known, z_ref, flying_height_m)
        c[cand[ok]] = cc[ok]
        ang[cand[ok]] = aa[ok]
        placed[cand[ok]] = True
        if not ok.any():
            break
    if not placed.all():
        # no chain of resections reaches every photo: a plan block of near-vertical photos
        # (2-D similarity per photo, tied by common points, fixed by XY control) places the rest
        c_v, a_v, ok_v = plan_block(prob, flying_height_m)
        fill = ~placed & ok_v
        c[fill], ang[fill] = c_v[fill], a_v[fill]
        approx = fill.copy()
        placed |= fill
        for _ in range(REFINE_ROUNDS):  # refine the approximate photos by resection on intersected points
            if not approx.any():
                break
            pts = intersect(prob, c, ang, placed)
            new = ~is_ctrl & np.isfinite(pts).all(axis=1)
            known[new] = pts[new]
            cand = np.flatnonzero(approx)
            cc, aa, ok = resect(prob, cand, known, z_ref, flying_height_m)
            c[cand[ok]], ang[cand[ok]] = cc[ok], aa[ok]
    if not placed.all():
        bad = [prob.photo_ids[i] for i in np.flatnonzero(~placed)]
        desc = ", ".join(bad[:10])
        more = f" and {len(bad) - 10} more" if len(bad) > 10 else ""
        raise SolutionError(f"start values: cannot place photos {desc}{more}: a photo needs at least "
                            f"{MIN_POINTS} control or intersected points for a space resection, or "
                            "2 points shared with a part of the block that holds at least 2 XY control points")
    points = intersect(prob, c, ang, placed)
    points[is_ctrl] = known[is_ctrl]
    points = complete_points(prob, c, ang, points)
    # partial control (XY or Z only): the given components replace the triangulated ones
    given = np.isfinite(prob.ctrl_xyz_m)
    sub = points[prob.ctrl_point]
    points[prob.ctrl_point] = np.where(given & np.isfinite(sub).all(axis=1)[:, None], prob.ctrl_xyz_m, sub)
    return BundleStart(photo_xyz_m=c, photo_angles_rad=ang, points_m=points)


def _ground_height(prob: CheckedProblem, flying_height_m: float | None) -> float:
    """The mean ground height: of the control heights, else the GNSS camera heights less the
    flying height above ground, else 0."""
    zc = prob.ctrl_xyz_m[:, 2]
    if np.isfinite(zc).any():
        return float(np.nanmean(zc))
    if len(prob.gnss_photo) and np.isfinite(prob.gnss_xyz_m[:, 2]).any() and flying_height_m is not None:
        return float(np.nanmean(prob.gnss_xyz_m[:, 2])) - float(flying_height_m)
    return 0.0


def complete_points(prob: BundleProblem, c: np.ndarray, ang: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Fill the NaN rows of ``points`` (N,3): ray intersection, else full control coordinates,
    else a point on its first ray at its control height (or the mean control height)."""
    prob = prob.checked()
    points = np.array(points, dtype=float)
    ph, pt = prob.obs_photo, prob.obs_point
    todo = ~np.isfinite(points).all(axis=1)
    if not todo.any():
        return points
    fill = intersect(prob, c, ang, np.isfinite(c).all(axis=1) & np.isfinite(ang).all(axis=1))
    points[todo] = fill[todo]
    full = np.isfinite(prob.ctrl_xyz_m).all(axis=1)
    ctrl_full = np.full((prob.n_points, 3), np.nan)
    ctrl_full[prob.ctrl_point[full]] = prob.ctrl_xyz_m[full]
    todo = ~np.isfinite(points).all(axis=1)
    points[todo] = ctrl_full[todo]
    single = ~np.isfinite(points).all(axis=1)
    obs1 = np.flatnonzero(single[pt] & np.isfinite(c[ph]).all(axis=1))
    if obs1.size:
        zc = np.isfinite(prob.ctrl_xyz_m[:, 2])
        z_ref = float(np.mean(prob.ctrl_xyz_m[zc, 2])) if zc.any() else 0.0
        z_pt = np.full(prob.n_points, z_ref)
        z_pt[prob.ctrl_point[zc]] = prob.ctrl_xyz_m[zc, 2]
        _, first = np.unique(pt[obs1], return_index=True)
        idx = obs1[first]
        rays = _rays(prob, c, ang, idx)
        cam = c[ph[idx]]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (z_pt[pt[idx]] - cam[:, 2]) / rays[:, 2]
        on_ray = cam + lam[:, None] * rays
        xy_given = np.isfinite(prob.ctrl_xyz_m[:, :2]).all(axis=1)
        xy_of = np.full((prob.n_points, 2), np.nan)
        xy_of[prob.ctrl_point[xy_given]] = prob.ctrl_xyz_m[xy_given, :2]
        has = np.isfinite(xy_of[pt[idx]]).all(axis=1)
        on_ray[has, :2] = xy_of[pt[idx]][has]
        points[pt[idx]] = np.where(lam[:, None] > 0, on_ray, np.nan)
    return points


def plan_block(prob: CheckedProblem, flying_height_m: float | None = None):
    """Near-vertical start for every photo from a planimetric block adjustment.

    Each photo maps its image to the ground plan by a similarity, ground = C + s e^(i kappa)
    image (a vertical camera at height s f above the ground); common points share their
    plan position and XY control fixes it, or the GNSS camera positions (the image centre of a
    near-vertical photo is below its camera: t = C_xy, weighted low for the tilt), which also
    give the camera heights. The problem is linear: one sparse least squares solve. Returns
    (C, angles, ok); ok False for photos in a part of the block without 2 XY control points
    or 2 GNSS positions, or with fewer than 2 points.
    """
    from scipy.sparse.csgraph import connected_components

    n_p, n_n = prob.n_photos, prob.n_points
    ph, pt, xy = prob.obs_photo, prob.obs_point, prob.obs_xy_mm
    xy_c = np.isfinite(prob.ctrl_xyz_m[:, :2]).all(axis=1)
    cp, cxy = prob.ctrl_point[xy_c], prob.ctrl_xyz_m[xy_c, :2]
    # parts of the block: photos and points joined by observations
    graph = sp.csr_matrix((np.ones(len(ph)), (ph, n_p + pt)), shape=(n_p + n_n, n_p + n_n))
    _, label = connected_components(graph, directed=False)
    ctrl_in = np.bincount(label[n_p + cp], minlength=label.max() + 1)
    g_xy = np.isfinite(prob.gnss_xyz_m[:, :2]).all(axis=1) if len(prob.gnss_photo) else np.zeros(0, bool)
    gp, gxy = prob.gnss_photo[g_xy], prob.gnss_xyz_m[g_xy, :2]
    gnss_in = np.bincount(label[gp], minlength=label.max() + 1)
    pairs = np.unique(ph * n_n + pt)
    n_pts = np.bincount(pairs // n_n, minlength=n_p)
    ok = ((ctrl_in[label[:n_p]] >= 2) | (gnss_in[label[:n_p]] >= 2)) & (n_pts >= 2)
    use = ok[ph]
    if not ok.any():
        return np.full((n_p, 3), np.nan), np.full((n_p, 3), np.nan), ok
    # unknowns: per photo (a, b, tx, ty), ground = [[a, -b], [b, a]] (x, y) + t; per point X, Y
    m = int(use.sum())
    i, j, x, y = ph[use], pt[use], xy[use, 0], xy[use, 1]
    r = np.arange(m)
    rows = np.concatenate([2 * r] * 4 + [2 * r + 1] * 4)
    cols = np.concatenate([4 * i, 4 * i + 1, 4 * i + 2, 4 * n_p + 2 * j,
                           4 * i, 4 * i + 1, 4 * i + 3, 4 * n_p + 2 * j + 1])
    vals = np.concatenate([x, -y, np.ones(m), -np.ones(m), y, x, np.ones(m), -np.ones(m)])
    k = len(cp)
    w_c = 100.0
    rows = np.concatenate([rows, 2 * m + np.arange(2 * k)])
    cols = np.concatenate([cols, (4 * n_p + 2 * cp[:, None] + np.arange(2)).ravel()])
    vals = np.concatenate([vals, np.full(2 * k, w_c)])
    rhs = np.concatenate([np.zeros(2 * m), w_c * cxy.ravel()])
    if len(gp):  # t_i = C_xy of the photo's GNSS position
        w_g = 1.0
        n_r = 2 * m + 2 * k
        rows = np.concatenate([rows, n_r + np.arange(2 * len(gp))])
        cols = np.concatenate([cols, (4 * gp[:, None] + 2 + np.arange(2)).ravel()])
        vals = np.concatenate([vals, np.full(2 * len(gp), w_g)])
        rhs = np.concatenate([rhs, w_g * gxy.ravel()])
    n_u = 4 * n_p + 2 * n_n
    a = sp.csr_matrix((vals, (rows, cols)), shape=(len(rhs), n_u))
    nm = (a.T @ a).tocsr()
    g = a.T @ rhs
    # the point block is diagonal (each point coordinate meets only photo parameters): reduce
    # to the photo parameters; unknowns without observations are fixed at 0
    n4 = 4 * n_p
    dx = nm.diagonal()[n4:]
    dinv = np.where(dx > 0, 1.0 / np.where(dx > 0, dx, 1.0), 0.0)
    npp, npx = nm[:n4, :n4], nm[:n4, n4:]
    red = (npp - npx @ sp.diags(dinv) @ npx.T).tocsc()
    free = red.diagonal() > 0
    red = red + sp.diags((~free).astype(float))
    rhs_red = g[:n4] - npx @ (dinv * g[n4:])
    sol = spsolve(red, rhs_red)
    ab = sol[:4 * n_p].reshape(n_p, 4)
    sim = ab[:, 0] + 1j * ab[:, 1]
    scale = np.abs(sim)
    height = scale * prob.focal_mm if flying_height_m is None else np.full(n_p, float(flying_height_m))
    z_ground = np.full(n_p, _ground_height(prob, float(np.mean(height))))
    c = np.column_stack([ab[:, 2], ab[:, 3], z_ground + height])
    if len(prob.gnss_photo):  # the GNSS heights where given
        gz = np.isfinite(prob.gnss_xyz_m[:, 2])
        c[prob.gnss_photo[gz], 2] = prob.gnss_xyz_m[gz, 2]
    ang = np.column_stack([np.zeros(n_p), np.zeros(n_p), np.angle(sim)])
    ok &= np.isfinite(c).all(axis=1) & (scale > 0)
    c[~ok] = np.nan
    ang[~ok] = np.nan
    return c, ang, ok


def _rays(prob: BundleProblem, c: np.ndarray, ang: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Unit rays (object axes) of observations ``idx``: Aᵀ (x, y, -f)."""
    a = rotation.matrix(ang[:, 0], ang[:, 1], ang[:, 2])
    ph = prob.obs_photo[idx]
    q = np.column_stack([prob.obs_xy_mm[idx], -prob.focal_mm[ph]])
    d = np.einsum("mji,mj->mi", a[ph], q)
    return d / np.linalg.norm(d, axis=1)[:, None]


def intersect(prob: BundleProblem, c: np.ndarray, ang: np.ndarray, placed: np.ndarray,
              min_angle_deg: float = 0.5) -> np.ndarray:
    """Least squares intersection of the rays of the placed photos, (N,3); NaN if < 2 rays.

    Minimises the sum of squared distances to the rays: Σ (I − d dᵀ)(X − C) = 0 per point,
    solved for all points at once. Points whose rays meet at less than ``min_angle_deg``
    stay NaN.
    """
    n_n = prob.n_points
    idx = np.flatnonzero(placed[prob.obs_photo])
    out = np.full((n_n, 3), np.nan)
    if idx.size == 0:
        return out
    pt = prob.obs_point[idx]
    d = _rays(prob, c, ang, idx)
    proj = np.eye(3)[None] - d[:, :, None] * d[:, None, :]
    cam = c[prob.obs_photo[idx]]
    a = block_sum(pt, proj, n_n)
    b = block_sum(pt, np.einsum("mij,mj->mi", proj, cam), n_n)
    n_rays = np.bincount(pt, minlength=n_n)
    ok = n_rays >= 2
    ev = np.linalg.eigvalsh(a[ok])
    # the smallest eigenvalue of Σ(I − d dᵀ) is ~ n sin²(angle)/2 for rays meeting at 'angle'
    good = ev[:, 0] > 0.25 * np.sin(np.radians(min_angle_deg)) ** 2
    sel = np.flatnonzero(ok)[good]
    if sel.size:
        out[sel] = np.linalg.solve(a[sel], b[sel][:, :, None])[:, :, 0]
    # points must be in front of every placed photo that sees them
    if sel.size:
        m_idx = idx[np.isin(pt, sel)]
        _, depth, _, _ = collinearity(prob.focal_mm, c, ang, np.nan_to_num(out), prob.obs_photo[m_idx],
                                      prob.obs_point[m_idx], jacobian=False)
        behind = np.unique(prob.obs_point[m_idx][~(depth < 0)])
        out[behind] = np.nan
    return out


def resect(prob: BundleProblem, photos: np.ndarray, known: np.ndarray, z_ref: float,
           flying_height_m: float | None = None, iterations: int = 30):
    """Space resection of ``photos`` on the points with ``known`` coordinates (NaN: unknown).

    Returns (C (n,3), angles (n,3), ok (n,) bool), ok where the resection converged with
    a well-conditioned normal matrix and every point in front of the camera.
    """
    n = len(photos)
    loc = np.full(prob.n_photos, -1)
    loc[photos] = np.arange(n)
    sel = np.flatnonzero((loc[prob.obs_photo] >= 0) & np.isfinite(known[prob.obs_point]).all(axis=1))
    obs_p = loc[prob.obs_photo[sel]]
    xyz = known[prob.obs_point[sel]]
    xy = prob.obs_xy_mm[sel]
    sig = prob.obs_sigma_mm[sel]
    f = prob.focal_mm[photos]
    best_c = np.full((n, 3), np.nan)
    best_a = np.full((n, 3), np.nan)
    ok = np.zeros(n, bool)
    for start in (_homography_start, _vertical_start):
        todo = ~ok
        if not todo.any():
            break
        c0, a0 = start(obs_p, xyz, xy, f, n, flying_height_m)
        c1, a1, ok1 = refine_resection(obs_p, xyz, xy, sig, f, np.nan_to_num(c0), np.nan_to_num(a0),
                                        iterations)
        ok1 &= np.isfinite(c0).all(axis=1) & np.isfinite(a0).all(axis=1)
        take = todo & ok1
        best_c[take], best_a[take] = c1[take], a1[take]
        ok |= take
    return best_c, best_a, ok


def _per_photo_mean(obs_p: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    cnt = np.maximum(np.bincount(obs_p, minlength=n), 1)
    return block_sum(obs_p, v, n) / cnt.reshape((n,) + (1,) * (v.ndim - 1))


def _homography_start(obs_p, xyz, xy, f, n, flying_height_m):
    """Attitude and position from the homography between the ground plane and the image."""
    g_mean = _per_photo_mean(obs_p, xyz, n)
    i_mean = _per_photo_mean(obs_p, xy, n)
    gd = xyz[:, :2] - g_mean[obs_p, :2]
    idd = xy - i_mean[obs_p]
    gs = np.sqrt(2.0 / np.maximum(_per_photo_mean(obs_p, np.sum(gd**2, axis=1), n), 1e-300))
    isc = np.sqrt(2.0 / np.maximum(_per_photo_mean(obs_p, np.sum(idd**2, axis=1), n), 1e-300))
    gx, gy = (gd * gs[obs_p, None]).T
    ix, iy = (idd * isc[obs_p, None]).T
    m = len(obs_p)
    one, zero = np.ones(m), np.zeros(m)
    r1 = np.column_stack([gx, gy, one, zero, zero, zero, -ix * gx, -ix * gy, -ix])
    r2 = np.column_stack([zero, zero, zero, gx, gy, one, -iy * gx, -iy * gy, -iy])
    ata = block_sum(obs_p, r1[:, :, None] * r1[:, None, :] + r2[:, :, None] * r2[:, None, :], n)
    _, vec = np.linalg.eigh(ata)
    hn = vec[:, :, 0].reshape(n, 3, 3)
    # de-normalise: H = Ti⁻¹ Hn Tg
    tg = np.zeros((n, 3, 3))
    tg[:, 0, 0] = tg[:, 1, 1] = gs
    tg[:, 0, 2] = -gs * g_mean[:, 0]
    tg[:, 1, 2] = -gs * g_mean[:, 1]
    tg[:, 2, 2] = 1.0
    ti_inv = np.zeros((n, 3, 3))
    ti_inv[:, 0, 0] = ti_inv[:, 1, 1] = 1.0 / isc
    ti_inv[:, 0, 2] = i_mean[:, 0]
    ti_inv[:, 1, 2] = i_mean[:, 1]
    ti_inv[:, 2, 2] = 1.0
    h = ti_inv @ hn @ tg
    # (x, y, 1) ∝ diag(1, 1, -1/f) [a1 a2 t] (X, Y, 1):  M = diag(1, 1, -f) H = k [a1 a2 t]
    mm = h.copy()
    mm[:, 2, :] *= -f[:, None]
    k = 0.5 * (np.linalg.norm(mm[:, :, 0], axis=1) + np.linalg.norm(mm[:, :, 1], axis=1))
    # sign: points in front of the camera, (A (X - C))_z < 0
    hom = np.column_stack([xyz[:, :2], np.ones(m)])
    w3 = np.einsum("mj,mj->m", mm[obs_p, 2, :], hom)
    k = k * -np.sign(_per_photo_mean(obs_p, np.sign(w3), n) + 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        cols = mm / k[:, None, None]
    a1, a2, t = cols[:, :, 0], cols[:, :, 1], cols[:, :, 2]
    a = np.stack([a1, a2, np.cross(a1, a2)], axis=2)
    bad = ~np.isfinite(a).all(axis=(1, 2))
    a[bad] = np.eye(3)
    u, _, vt = np.linalg.svd(a)
    a = u @ vt
    neg = np.linalg.det(a) < 0
    a[neg] = -a[neg]
    z0 = g_mean[:, 2]
    c = z0[:, None] * np.array([0.0, 0.0, 1.0]) - np.einsum("nji,nj->ni", a, t)
    ang = rotation.angles(a)
    c[bad] = np.nan
    return c, ang


def _vertical_start(obs_p, xyz, xy, f, n, flying_height_m):
    """omega = phi = 0; kappa, plan position and scale from a 2-D similarity image -> ground.

    A vertical camera (A = A_kappa) over level ground sees x + iy = f/(Zc - Z) e^(-i kappa)
    ((X - Xc) + i (Y - Yc)), so ground = C + s e^(i kappa) image with s = (Zc - Z)/f.
    """
    g_mean = _per_photo_mean(obs_p, xyz, n)
    i_mean = _per_photo_mean(obs_p, xy, n)
    zg = (xyz[:, 0] - g_mean[obs_p, 0]) + 1j * (xyz[:, 1] - g_mean[obs_p, 1])
    zi = (xy[:, 0] - i_mean[obs_p, 0]) + 1j * (xy[:, 1] - i_mean[obs_p, 1])
    prod = zg * np.conj(zi)
    num = np.bincount(obs_p, prod.real, n) + 1j * np.bincount(obs_p, prod.imag, n)
    den = np.bincount(obs_p, np.abs(zi) ** 2, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        sim = num / den
    scale = np.abs(sim)  # m per mm
    if flying_height_m is not None:
        zc = g_mean[:, 2] + float(flying_height_m)
    else:
        zc = g_mean[:, 2] + scale * f
    centre = (g_mean[:, 0] + 1j * g_mean[:, 1]) - sim * (i_mean[:, 0] + 1j * i_mean[:, 1])
    c = np.column_stack([centre.real, centre.imag, zc])
    ang = np.column_stack([np.zeros(n), np.zeros(n), np.angle(sim)])
    bad = ~np.isfinite(c).all(axis=1) | ~(scale > 0)
    c[bad] = np.nan
    return c, ang


def refine_resection(obs_p, xyz, xy, sig, f, c, ang, iterations):
    """Gauss-Newton with per-photo Levenberg-Marquardt damping; photos that have converged
    drop out, the others are solved together."""
    n = len(c)
    lam = np.full(n, 1e-3)
    sig2 = np.repeat(sig[:, None], 2, axis=1) if sig.ndim == 1 else sig
    loc = np.arange(len(obs_p))

    def costs(cc, aa, sel):
        xyc, depth, _, _ = collinearity(f, cc, aa, xyz, obs_p[sel], loc[sel], jacobian=False)
        r = (xy[sel] - xyc) / sig2[sel]
        per = np.bincount(obs_p[sel], weights=np.sum(r * r, axis=1), minlength=n)
        behind = np.bincount(obs_p[sel], weights=(~(depth < 0)).astype(float), minlength=n) > 0
        per[behind | ~np.isfinite(per)] = np.inf
        return per

    every = np.arange(len(obs_p))
    cost = costs(c, ang, every)
    converged = np.zeros(n, bool)
    eye6 = np.eye(6)
    nm = np.zeros((n, 6, 6))
    for _ in range(iterations):
        sel = np.flatnonzero(~converged[obs_p])
        if sel.size == 0:
            break
        xyc, _, jc, _ = collinearity(f, c, ang, xyz, obs_p[sel], loc[sel])
        r = (xy[sel] - xyc) / sig2[sel]
        jw = jc / sig2[sel][:, :, None]
        jt = np.swapaxes(jw, 1, 2)
        nm_now = block_sum(obs_p[sel], jt @ jw, n)
        nm = np.where(converged[:, None, None], nm, nm_now)
        g = block_sum(obs_p[sel], np.einsum("mij,mj->mi", jt, r), n)
        dg = np.einsum("nii->ni", nm)
        dg = np.where(dg > 0, dg, 1.0)
        nd = nm + (lam[:, None] * dg)[:, :, None] * eye6
        nd = np.where(np.isfinite(nd), nd, 0.0) + 1e-12 * dg[:, :, None] * eye6
        step = np.linalg.solve(nd, np.nan_to_num(g)[:, :, None])[:, :, 0]
        step[converged] = 0.0
        c_new = c + step[:, :3]
        a_new = ang + step[:, 3:]
        new = np.where(converged, cost, costs(c_new, a_new, sel))
        better = (new <= cost) & ~converged
        c = np.where(better[:, None], c_new, c)
        ang = np.where(better[:, None], a_new, ang)
        with np.errstate(invalid="ignore"):
            rel = np.abs(cost - new) / np.maximum(new, 1e-12)
        cost = np.where(better, new, cost)
        lam = np.where(better, np.maximum(lam / 10, 1e-9), lam * 10)
        converged |= better & ((np.abs(step).max(axis=1) < 1e-6) | (rel < 1e-10))
        converged |= lam > 1e12  # stuck: give up on this photo (judged below)
    # well-conditioned (Jacobi-scaled) normal matrix and points in front
    d = 1.0 / np.sqrt(np.maximum(np.einsum("nii->ni", nm), 1e-300))
    ev = np.linalg.eigvalsh(nm * d[:, :, None] * d[:, None, :])
    well = ev[:, 0] > 1e-12 * ev[:, 5]
    n_obs = np.bincount(obs_p, minlength=n)
    rms = np.sqrt(cost / np.maximum(2 * n_obs, 1))
    ok = np.isfinite(cost) & well & (n_obs >= MIN_POINTS) & (rms < 1e3)
    ang = rotation.angles(rotation.matrix(ang[:, 0], ang[:, 1], ang[:, 2]))
    return c, ang, ok
