"""The inner datum of a free network: minimum-trace inner constraints over the points.

A block without control (``BundleProblem.datum = "inner"``) has a datum defect of 7: three
translations, three rotations and the scale. The bundle first solves it with a minimal
datum — seven coordinates of three well-spread points held at their start values
(``fix_minimal``: A's X, Y, Z, B's X, Y, Z and the coordinate of C that the rotation about AB
moves most) — which leaves sigma0, the residuals, their tests and the shape of the network
as they are for any datum. ``to_inner`` then takes it to the inner datum:

* the estimates by the similarity (Helmert, 7 parameters; Horn 1987 / Umeyama 1991) that
  fits the points to their start values best (the inner constraints Gᵀ P (x − x₀) = 0 at
  first order), then, with a given distance, scaled about the centroid to it;
* the covariance by the S-transformation Q_inner = S Q Sᵀ, S = I − G (Gᵀ P G)⁻¹ Gᵀ P, G the
  7 similarity directions of every unknown, P the selector of the point coordinates
  (Baarda 1973; Granshaw 1980, "Bundle adjustment methods in engineering photogrammetry"):
  the minimum-trace precisions, relative to the points' centroid.

The covariance is formed densely: for networks up to ``MAX_UNKNOWNS`` unknowns (close-range
and small aerial networks, which are what free networks are used for).
"""

from __future__ import annotations

import numpy as np

from ..errors import SolutionError
from ..geometry import rotation
from .observations import wrap
from .statistics import correlation_warnings

MAX_UNKNOWNS = 8000


def fix_minimal(model, x0: np.ndarray) -> list[tuple[int, int]]:
    """Hold 7 coordinates of three well-spread points fixed (at ``x0``); returns (point, axis)."""
    n_rays = np.bincount(model.pt[model.ia], minlength=model.n_n)
    cand = np.flatnonzero(model.point_on & (n_rays >= 3) & np.isfinite(x0).all(axis=1))
    if cand.size < 3:
        cand = np.flatnonzero(model.point_on & np.isfinite(x0).all(axis=1))
    if cand.size < 3:
        raise SolutionError("inner datum: a free network needs at least 3 points seen on the photos")
    x = x0[cand]
    a = int(np.argmax(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    b = int(np.argmax(np.linalg.norm(x - x[a], axis=1)))
    ab = x[b] - x[a]
    t = (x - x[a]) @ ab / (ab @ ab)
    perp = (x - x[a]) - t[:, None] * ab
    c = int(np.argmax(np.linalg.norm(perp, axis=1)))
    if not np.linalg.norm(perp[c]) > 1e-6 * np.linalg.norm(ab):
        raise SolutionError("inner datum: the points lie on a line; a free network needs them spread in space")
    motion = np.cross(ab, perp[c])  # how a rotation about AB moves C
    axis = int(np.argmax(np.abs(motion)))
    fixed = [(int(cand[a]), k) for k in range(3)] + [(int(cand[b]), k) for k in range(3)] + [(int(cand[c]), axis)]
    for j, k in fixed:
        model.fixed[j, k] = True
    model.any_fixed = True
    model.refresh()
    return fixed


def similarity(x: np.ndarray, ref: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """s, R, t with s R x + t ≈ ref in least squares (Umeyama 1991)."""
    mx, mr = x.mean(axis=0), ref.mean(axis=0)
    dx, dr = x - mx, ref - mr
    u, sv, vt = np.linalg.svd(dr.T @ dx / len(x))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    r = u @ d @ vt
    s = float(np.trace(np.diag(sv) @ d) / np.mean(np.sum(dx * dx, axis=1)))
    return s, r, mr - s * r @ mx


def _dense_covariance(model, state) -> tuple[np.ndarray, np.ndarray]:
    """Cofactors of (photos 6P, cameras n_k, points 3N) at ``state`` (minimal datum; fixed rows 0)."""
    from .statistics import block_sum  # noqa: F401  (the same assembly as the solver's)

    lin = model.normals(state)
    red = model.reduce(lin, 0.0, 0)
    n_p, n_n, n_k = model.n_p, model.n_n, model.n_k
    nz = 6 * n_p + n_k
    if nz + 3 * n_n > MAX_UNKNOWNS:
        raise SolutionError(f"inner datum: {nz + 3 * n_n} unknowns; the free-network covariance is formed densely "
                            f"for up to {MAX_UNKNOWNS}: use control (datum = \"control\") for a block this size")
    s = np.zeros((nz, nz))
    s[:6 * n_p, :6 * n_p] = red.s.toarray()
    wz = np.zeros((nz, 3 * n_n))
    wz[:6 * n_p] = lin.w.toarray()
    if n_k:
        s[:6 * n_p, 6 * n_p:] = red.s_pk
        s[6 * n_p:, :6 * n_p] = red.s_pk.T
        s[6 * n_p:, 6 * n_p:] = red.s_kk
        wz[6 * n_p:] = np.transpose(lin.wk, (1, 0, 2)).reshape(n_k, 3 * n_n)
    d = 1.0 / np.sqrt(np.diag(s))
    q_zz = np.linalg.inv(s * d[:, None] * d[None, :]) * d[:, None] * d[None, :]
    vinv = np.zeros((3 * n_n, 3 * n_n))
    for j in range(n_n):
        vinv[3 * j:3 * j + 3, 3 * j:3 * j + 3] = red.vinv[j]
    q_zx = -q_zz @ wz @ vinv
    q_xx = vinv + vinv @ wz.T @ q_zz @ wz @ vinv
    q = np.block([[q_zz, q_zx], [q_zx.T, q_xx]])
    off = np.zeros(len(q), bool)
    fixed = np.flatnonzero((model.fixed | ~model.point_on[:, None]).ravel())
    off[nz + fixed] = True
    q[off] = 0.0
    q[:, off] = 0.0
    return 0.5 * (q + q.T), off


def _directions(model, state, centre: np.ndarray) -> np.ndarray:
    """G (n, 7): translation, rotation (about ``centre``) and scale of every unknown."""
    n_p, n_n, n_k = model.n_p, model.n_n, model.n_k
    nz = 6 * n_p + n_k
    g = np.zeros((nz + 3 * n_n, 7))
    eye = np.eye(3)
    for base, xyz in ((np.arange(n_p) * 6, state.c), (nz + np.arange(n_n) * 3, state.x)):
        rel = xyz - centre
        for k in range(3):
            g[base + k, k] = 1.0
            for r in range(3):
                g[base + k, 3 + r] = np.cross(eye[r], rel)[:, k]
            g[base + k, 6] = rel[:, k]
    a = rotation.matrix(*state.ang.T)
    h = 1e-7
    for r in range(3):  # X' = (I + h [e_r]×) X: A' = A (I − h [e_r]×)
        skew = np.cross(eye[r], eye)  # rows: e_r × e_i → [e_r]× transposed
        moved = a @ (eye - h * skew.T)[None]
        d_ang = (rotation.angles(moved) - state.ang + np.pi) % (2 * np.pi) - np.pi
        g[(np.arange(n_p) * 6)[:, None] + 3 + np.arange(3), 3 + r] = d_ang / h
    return g


def to_inner(model, state, x_ref: np.ndarray, scale: tuple[int, int, float] | None):
    """(state in the inner datum, cofactor matrix Q_inner over (photos, cameras, points), info)."""
    on = model.point_on
    s, r, t = similarity(state.x[on], x_ref[on])
    x = state.x.copy()
    x[on] = s * state.x[on] @ r.T + t
    c = s * state.c @ r.T + t
    ang = rotation.angles(rotation.matrix(*state.ang.T) @ r.T)
    centre = x[on].mean(axis=0)
    unit = 1.0
    if scale is not None:
        i, j, dist = scale
        if not (on[i] and on[j]):
            raise SolutionError("inner datum: a point of scale_points is not solved")
        unit = dist / float(np.linalg.norm(x[i] - x[j]))
        x[on] = centre + unit * (x[on] - centre)
        c = centre + unit * (c - centre)
    new = type(state)(c, ang, x, state.k)
    q, off = _dense_covariance(model, state)
    # S-transformation at the solution in the minimal datum, then into the inner frame
    g = _directions(model, state, state.x[on].mean(axis=0))
    n_p, n_k = model.n_p, model.n_k
    nz = 6 * n_p + n_k
    sel = np.zeros(len(q), bool)
    sel[nz + (3 * np.flatnonzero(on)[:, None] + np.arange(3)).ravel()] = True
    gp = g[sel]
    sm = np.eye(len(q))
    sm[:, sel] -= g @ np.linalg.solve(gp.T @ gp, gp.T)
    q_in = sm @ q @ sm.T
    # rotate and scale the position blocks into the inner frame: positions by s·unit·R, angles as they are
    # (the angle changes of a rotation are second order in the cofactors here: R is the small datum rotation)
    rot = np.eye(len(q))
    for base in list(np.arange(n_p) * 6) + list(nz + np.arange(model.n_n) * 3):
        rot[base:base + 3, base:base + 3] = s * unit * r
    q_in = rot @ q_in @ rot.T
    info = {"type": "inner", "centroid": centre.tolist(), "helmert_scale": s,
            "scale": ({"points": [model.p.point_ids[scale[0]], model.p.point_ids[scale[1]]],
                       "distance_m": scale[2], "factor": unit} if scale is not None else None)}
    return new, 0.5 * (q_in + q_in.T), info


def to_inner_result(model, state, x_ref: np.ndarray, result, correlation_limit: float) -> None:
    """The free network's ``BundleResult`` (solved in the minimal datum) in the inner datum
    (``to_inner``), in place: coordinates, covariances, sigmas, correlation warnings."""
    new, q, info = to_inner(model, state, x_ref, model.p.scale_distance)
    n_p, n_n, n_k = model.n_p, model.n_n, model.n_k
    nz = 6 * n_p + n_k
    s2 = result.sigma0**2 if np.isfinite(result.sigma0) else np.nan
    photo_cov = np.stack([q[6 * i:6 * i + 6, 6 * i:6 * i + 6] for i in range(n_p)]) * s2
    point_cov = np.stack([q[nz + 3 * j:nz + 3 * j + 3, nz + 3 * j:nz + 3 * j + 3] for j in range(n_n)]) * s2
    point_cov[~model.point_on] = np.nan
    result.photo_xyz_m, result.photo_angles_rad = new.c, wrap(new.ang)
    result.points_m = np.where(model.point_on[:, None], new.x, np.nan)
    result.photo_cov, result.point_cov = photo_cov, point_cov
    result.sigma_photo = np.sqrt(np.einsum("pii->pi", photo_cov))
    result.sigma_points = np.sqrt(np.einsum("nii->ni", point_cov))
    for est in result.cameras:
        layout = model.layout()
        idx = np.arange(layout.offsets[layout.labels.index(est.label)],
                        layout.offsets[layout.labels.index(est.label) + 1])
        est.photo_cov = np.stack([q[6 * i:6 * i + 6][:, 6 * n_p + idx] for i in range(n_p)]) * s2
    result.warnings = [w for w in result.warnings if " ~ " not in w] + correlation_warnings(
        photo_cov, point_cov, model.p.photo_ids, model.p.point_ids, model.point_on, correlation_limit)
    info["datum_points"] = [f"{model.p.point_ids[j]} {'XYZ'[k]}" for j, k in model.datum_points]
    info["n_points"] = int(model.point_on.sum())
    result.datum = "inner"
    result.datum_info = info
