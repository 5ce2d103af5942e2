"""Precision and reliability of a bundle adjustment.

The cofactor matrix of the unknowns is the inverse of the normal matrix
N = [[U, W], [Wᵀ, V]] (photos, points). With S = U − W V⁻¹ Wᵀ the reduced camera matrix,

    Q_cc = S⁻¹,   Q_cp = −Q_cc W V⁻¹,   Q_pp = V⁻¹ + V⁻¹ Wᵀ Q_cc W V⁻¹.

Only some blocks are needed: the 6×6 blocks of Q_cc for pairs of photos that see a common
point (the sparsity pattern of S), from which the 6×3 blocks Q_cp(i, j) of every observed
photo-point pair and the 3×3 blocks Q_pp(j, j) follow. ``BandedCholesky`` computes the
band of S⁻¹ that covers this pattern (photos ordered for a small bandwidth, LAPACK's
banded Cholesky, the Takahashi recurrence over column blocks), so the full inverse is
never formed. The redundancy number of an observation l with Jacobian row J is
r = 1 − J Q Jᵀ / σ² (whitened: 1 − J Q Jᵀ), and Baarda's w = v / (σ √r).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee
from scipy.special import ndtri


def critical_value(alpha: float) -> float:
    """Two-sided critical value of the standard normal distribution (3.29 for alpha 0.001)."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return float(ndtri(1.0 - alpha / 2.0))


def block_sum(index: np.ndarray, blocks: np.ndarray, n: int) -> np.ndarray:
    """Sum blocks (m, ...) into n rows by ``index``, as one sparse product."""
    m = len(index)
    if m == 0:
        return np.zeros((n,) + blocks.shape[1:])
    g = sp.csr_matrix((np.ones(m), (index, np.arange(m))), shape=(n, m))
    return np.asarray(g @ blocks.reshape(m, -1)).reshape((n,) + blocks.shape[1:])


def photo_order(adjacency: sp.spmatrix, xy: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """An ordering of the photos with a small bandwidth of their adjacency; (order, bandwidth).

    Candidates: reverse Cuthill-McKee, and, given the photo positions ``xy`` (P,2), sweeps
    across the block: photos binned along a principal axis and sorted along the other
    within a bin (strip by strip for a regular block), for a range of bin widths. The one
    with the smallest bandwidth wins. ``order[k]`` is the photo at position k.
    """
    adj = sp.csr_matrix(adjacency)
    n_p = adj.shape[0]
    c = adj.tocoo()
    r, q = c.row, c.col

    def width(order: np.ndarray) -> int:
        pos = np.empty(n_p, np.int64)
        pos[order] = np.arange(n_p)
        return int(np.max(np.abs(pos[r] - pos[q]))) if len(r) else 0

    best = np.asarray(reverse_cuthill_mckee(adj, symmetric_mode=True), dtype=np.int64)
    best_w = width(best)
    if xy is not None and n_p > 2 and np.isfinite(xy).all():
        centred = xy - xy.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        for u, v in ((vt[0], vt[1]), (vt[1], vt[0])):
            pu, pv = centred @ u, centred @ v
            extent = float(np.ptp(pu))
            if not extent > 0:
                continue
            for w in np.geomspace(extent / n_p, extent, 32):
                order = np.lexsort((pv, np.floor((pu - pu.min()) / w)))
                ow = width(order)
                if ow < best_w:
                    best, best_w = order, ow
    return best, best_w


class BandedCholesky:
    """Cholesky factor of the reduced camera matrix S (6P × 6P, SPD) as a band.

    The photos are put in ``order`` (``photo_order``; bandwidth ``bandwidth`` photos, which
    must cover every photo pair of S), S is scaled to a unit diagonal and factored with
    LAPACK's banded Cholesky (cost n b², b = 6·bandwidth + 5). ``solve`` solves S x = r;
    ``photo_blocks`` gives 6×6 blocks of S⁻¹ for any photo pairs within the band, from the
    Takahashi recurrence Z L = L⁻ᵀ run backwards over column blocks (cost ~2 n b²), without
    forming the full inverse. Raises ``numpy.linalg.LinAlgError`` if S is not positive
    definite.
    """

    def __init__(self, s: sp.spmatrix, order: np.ndarray, bandwidth: int):
        sb = sp.csr_matrix(s)
        sb.sum_duplicates()
        n = sb.shape[0]
        n_p = n // 6
        order = np.asarray(order, dtype=np.int64)
        ppos = np.empty(n_p, np.int64)
        ppos[order] = np.arange(n_p)
        self.ipos = (6 * ppos[:, None] + np.arange(6)).ravel()  # old parameter -> new index
        self.perm = np.empty(n, np.int64)  # new index -> old parameter
        self.perm[self.ipos] = np.arange(n)
        b = 6 * int(bandwidth) + 5
        self.n, self.b = n, b
        self.blk = int(np.clip(b // 2, 8, 96))
        self.big_n = n + b + self.blk
        diag = sb.diagonal()
        self.d = 1.0 / np.sqrt(diag)
        c = sb.tocoo()
        rn, cn = self.ipos[c.row], self.ipos[c.col]
        keep = rn >= cn
        off = (rn - cn)[keep]
        if off.size and off.max() > b:
            raise RuntimeError("BandedCholesky: an entry outside the band")
        ab = np.zeros((b + 1, self.big_n))
        ab[off, cn[keep]] = (c.data * self.d[c.row] * self.d[c.col])[keep]
        ab[0, n:] = 1.0  # padding: identity
        self.lb = la.cholesky_banded(ab, lower=True, check_finite=False)
        piv = self.lb[0, :n] ** 2
        k = int(np.argmin(piv))
        self.min_pivot_ratio = float(piv[k] / piv.max())
        self.smallest_pivot_param = int(self.perm[k])
        self._zb: np.ndarray | None = None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x = np.zeros(self.big_n)
        x[: self.n] = (rhs * self.d)[self.perm]
        y = la.cho_solve_banded((self.lb, True), x, check_finite=False)[: self.n]
        out = np.empty(self.n)
        out[self.perm] = y
        return out * self.d

    def _selected_inverse(self) -> np.ndarray:
        """zb[c, k] = Z[c + k, c] of the scaled, permuted matrix for 0 <= k < b + blk."""
        b, s, big = self.b, self.blk, self.big_n
        lb = self.lb
        nb = -(-self.n // s)
        zb = np.zeros((big, b + s))
        zb[nb * s:, 0] = 1.0  # the padded identity beyond the last block
        rr = np.arange(s + b)[:, None]
        cc = np.arange(s)[None, :]
        dl = rr - cc
        valid = (dl >= 0) & (dl <= b)
        dlc = np.clip(dl, 0, b)
        p, q = np.meshgrid(np.arange(b), np.arange(b), indexing="ij")
        mn, ad = np.minimum(p, q), np.abs(p - q)
        low_p, low_q = np.nonzero(np.arange(s + b)[:, None] >= np.arange(s)[None, :])
        eye = np.eye(s)
        for jb in range(nb - 1, -1, -1):
            j0 = jb * s
            j1 = j0 + s
            lblk = np.where(valid, lb[dlc, j0 + cc], 0.0)
            ljj, ltj = lblk[:s], lblk[s:]
            ztt = zb[j1 + mn, ad]
            linv = la.solve_triangular(ljj, eye, lower=True, check_finite=False)
            g = ltj @ linv
            ztj = -ztt @ g
            zjj = linv.T @ linv - ztj.T @ g
            zcol = np.vstack([0.5 * (zjj + zjj.T), ztj])
            zb[j0 + low_q, low_p - low_q] = zcol[low_p, low_q]
        return zb

    def entries(self, r: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Elements (S⁻¹)[r, c] for original parameter indices within the band (unscaled)."""
        if self._zb is None:
            self._zb = self._selected_inverse()
        rn, cn = self.ipos[r], self.ipos[c]
        hi, lo = np.maximum(rn, cn), np.minimum(rn, cn)
        if hi.size and (hi - lo).max() >= self.b + self.blk:
            raise RuntimeError("BandedCholesky: an element outside the band was requested")
        return self._zb[lo, hi - lo] * self.d[r] * self.d[c]

    def photo_blocks(self, i: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The 6×6 blocks (S⁻¹)(photo i, photo k), (n,6,6); each distinct pair is gathered once."""
        i = np.asarray(i, dtype=np.int64)
        k = np.asarray(k, dtype=np.int64)
        n_p = self.n // 6
        key, back = np.unique(i * n_p + k, return_inverse=True)
        ui, uk = key // n_p, key % n_p
        r = 6 * ui[:, None, None] + np.arange(6)[None, :, None]
        c = 6 * uk[:, None, None] + np.arange(6)[None, None, :]
        r, c = np.broadcast_arrays(r, c)
        blocks = self.entries(r.ravel(), c.ravel()).reshape(len(key), 6, 6)
        return blocks[back.ravel()]


def photo_adjacency(n_photos: int, obs_photo: np.ndarray, obs_point: np.ndarray, n_points: int) -> sp.csr_matrix:
    """Photos that share a point (and every photo with itself), P×P."""
    inc = sp.csr_matrix((np.ones(len(obs_photo)), (obs_photo, obs_point)), shape=(n_photos, n_points))
    adj = ((inc @ inc.T) + sp.identity(n_photos, format="csr")).tocsr()
    adj.data[:] = 1.0
    return adj


@dataclass
class Cofactors:
    q_photo: np.ndarray  # (P,6,6) Q_cc(i, i)
    q_point: np.ndarray  # (N,3,3) Q_pp(j, j)
    q_cp: np.ndarray  # (E,6,3) Q_cp(photo, point) of each requested observation
    q_obs: np.ndarray  # (E,2) J Q Jᵀ diagonal of each requested observation (whitened)


def observation_cofactors(inv: BandedCholesky, vinv: np.ndarray, wb: np.ndarray, act_photo: np.ndarray,
                          act_point: np.ndarray, obs_photo: np.ndarray, obs_point: np.ndarray,
                          j_photo: np.ndarray, j_point: np.ndarray, obs_active: np.ndarray,
                          n_photos: int, n_points: int) -> Cofactors:
    """Cofactor blocks and J Q Jᵀ of the observations (obs_photo, obs_point).

    ``wb`` (m,6,3) are the Wᵀ-blocks J_cᵀ J_p of the m active observations
    (``act_photo``, ``act_point``); the requested observations E (with whitened
    Jacobians ``j_photo`` (E,2,6), ``j_point`` (E,2,3)) may include inactive ones;
    ``obs_active`` marks the requested ones that are the active ones, in the same order.
    """
    q_photo = inv.photo_blocks(np.arange(n_photos), np.arange(n_photos))
    # pairs (a, b): a requested, b active, same point
    order_b = np.argsort(act_point, kind="stable")
    cnt = np.bincount(act_point, minlength=n_points)
    start = np.cumsum(cnt) - cnt
    na = cnt[obs_point]
    e = len(obs_point)
    a_rep = np.repeat(np.arange(e), na)
    offs = np.arange(len(a_rep)) - np.repeat(np.cumsum(na) - na, na)
    b = order_b[start[obs_point][a_rep] + offs]
    zpair = inv.photo_blocks(obs_photo[a_rep], act_photo[b])
    tmp = block_sum(a_rep, zpair @ wb[b], e)  # Σ_b Q_cc(i_a, k_b) W_b
    q_cp = -tmp @ vinv[obs_point]
    acc = block_sum(act_point, np.swapaxes(wb, 1, 2) @ tmp[obs_active], n_points)
    q_point = vinv + vinv @ acc @ vinv
    q_point = 0.5 * (q_point + np.swapaxes(q_point, 1, 2))
    j = np.concatenate([j_photo, j_point], axis=2)  # (E,2,9)
    q9 = np.empty((e, 9, 9))
    q9[:, :6, :6] = q_photo[obs_photo]
    q9[:, :6, 6:] = q_cp
    q9[:, 6:, :6] = np.swapaxes(q_cp, 1, 2)
    q9[:, 6:, 6:] = q_point[obs_point]
    q_obs = np.einsum("eij,ejk,eik->ei", j, q9, j)
    return Cofactors(q_photo, q_point, q_cp, q_obs)


def variance_components(res_w: np.ndarray, r_img: np.ndarray, active: np.ndarray, group: np.ndarray,
                        names: list[str], ctrl=None, gnss=None, imu=None) -> dict[str, dict]:
    """Estimate of sigma0² per observation group: Σ (v/σ)² / Σ r over its active observations.

    ``ctrl``, ``gnss``, ``imu``: optional (whitened residuals, redundancy numbers, active).
    Returns name → {"sigma0_sq", "sigma0", "redundancy", "n_observations"}.
    """
    out: dict[str, dict] = {}

    def entry(v: np.ndarray, r: np.ndarray) -> dict:
        rs = float(np.sum(r))
        s2 = float(np.sum(v * v) / rs) if rs > 1e-9 else float("nan")
        return {"sigma0_sq": s2, "sigma0": float(np.sqrt(s2)) if s2 == s2 else s2,
                "redundancy": rs, "n_observations": int(v.size)}

    for g, name in enumerate(names):
        sel = active & (group == g)
        if sel.any():
            out[name] = entry(res_w[sel], r_img[sel])
    for name, part in (("control", ctrl), ("gnss", gnss), ("imu", imu)):
        if part is None:
            continue
        v, r, on = part
        if on.any():
            out[name] = entry(v[on], r[on])
    return out


def correlation_warnings(photo_cov: np.ndarray, point_cov: np.ndarray, photo_ids: list[str],
                         point_ids: list[str], point_on: np.ndarray, limit: float = 0.95,
                         max_points: int = 20) -> list[str]:
    """'photo 3 omega ~ photo 3 Y: -1.00' for every |correlation| > limit within a photo or point."""
    photo_names = ("X", "Y", "Z", "omega", "phi", "kappa")
    point_names = ("X", "Y", "Z")
    out: list[str] = []
    for cov, ids, names, mask, kind in ((photo_cov, photo_ids, photo_names, None, "photo"),
                                        (point_cov, point_ids, point_names, point_on, "point")):
        s = np.sqrt(np.einsum("nii->ni", cov))
        with np.errstate(invalid="ignore", divide="ignore"):
            rho = cov / s[:, :, None] / s[:, None, :]
        n = cov.shape[1]
        iu, ju = np.triu_indices(n, 1)
        vals = rho[:, iu, ju]
        hit = np.abs(np.nan_to_num(vals)) > limit
        if mask is not None:
            hit &= mask[:, None]
        rows, cols = np.nonzero(hit)
        lines = [f"{kind} {ids[a]} {names[ju[c]]} ~ {kind} {ids[a]} {names[iu[c]]}: {vals[a, c]:.2f}"
                 for a, c in zip(rows, cols)]
        if kind == "point" and len(lines) > max_points:
            extra = len(lines) - max_points
            lines = lines[:max_points] + [f"... and {extra} more strongly correlated point coordinates"]
        out += lines
    return out
