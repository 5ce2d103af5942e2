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

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
from numpy.lib.stride_tricks import as_strided
from scipy.sparse.csgraph import reverse_cuthill_mckee
from scipy.special import ndtri


def critical_value(alpha: float) -> float:
    """Two-sided critical value of the standard normal distribution (3.29 for alpha 0.001)."""
    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha}")
    return float(ndtri(1.0 - alpha / 2.0))


def block_sum(index: np.ndarray, blocks: np.ndarray, n: int) -> np.ndarray:
    """Sum blocks (m, ...) into n rows by ``index``, as one sparse product."""
    return sum_by(summing_matrix(index, n), blocks)


def summing_matrix(index: np.ndarray, n: int) -> sp.csr_matrix:
    """The (n, m) matrix of ones with ``g @ blocks`` the blocks summed into n rows by ``index``,
    each row in the order of the blocks (``sum_by``; ``block_sum`` builds it every time)."""
    m = len(index)
    return sp.csr_matrix((np.ones(m), (index, np.arange(m))), shape=(n, m))


def sum_by(g: sp.csr_matrix, blocks: np.ndarray) -> np.ndarray:
    """Blocks (m, ...) summed into the rows of ``g`` (``summing_matrix``), (n, ...)."""
    n, m = g.shape
    if m == 0:
        return np.zeros((n,) + blocks.shape[1:])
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


_TRIL_R, _TRIL_C = np.tril_indices(6)  # the lower triangle of a 6×6 block, row by row
PAIR_CHUNK = 8192  # observation pairs per product in ``PhotoPairs.block_sums`` (~2.4 MB)


def band_shape(n: int, bandwidth: int) -> tuple[int, int, int]:
    """(b, blk, big_n) of ``BandedCholesky``: half bandwidth b = 6·bandwidth + 5 of the
    parameters, the column block of the selected inverse, and the padded order."""
    b = 6 * int(bandwidth) + 5
    blk = int(np.clip(b // 2, 8, 96))
    return b, blk, n + b + blk


@dataclass
class PhotoPairs:
    """Which pairs of observations sum into which 6×6 photo block of the reduced camera matrix.

    S = U − Σ_j W_j V_j⁻¹ W_jᵀ (Triggs et al. 2000, "Bundle adjustment — a modern synthesis",
    §6.1) has a block for every photo and for every pair of photos that see a common point;
    S is symmetric, so only the blocks (i, k) with i > k below the diagonal are formed. Each
    is a sum over the pairs (a, b) of active observations of one point with photo(a) = i,
    photo(b) = k of Y_a W_bᵀ, Y_a = W_a V⁻¹ (W_a = J_cᵀ J_p of observation a). ``a``, ``b``
    index the active observations, sorted by their block: the diagonal blocks first (photo by
    photo, ``diag_photos``), then ``off_i``, ``off_k``; ``block_sums`` sums the pair products
    into the blocks, each in the order of its pairs; ``cofactor_sums`` the other way, blocks
    times W over every ordered pair (a, b) into the observations a.
    """

    n_photos: int
    a: np.ndarray
    b: np.ndarray
    diag_photos: np.ndarray  # photos with an observation, increasing: the first blocks
    off_i: np.ndarray  # (n_off,) the photo pairs i > k below the diagonal
    off_k: np.ndarray
    block_key: np.ndarray  # (n_blocks,) increasing: photo i for (i, i), P + i P + k for (i, k)
    # (first pair, end, first block, end, summing matrix) of runs of whole blocks, ~PAIR_CHUNK pairs each
    chunks: list[tuple[int, int, int, int, sp.csr_matrix]]
    photo: np.ndarray  # (m,) of the active observations
    point: np.ndarray
    n_points: int
    _band: dict = field(default_factory=dict, repr=False)  # (ipos, b, big_n) → flat band indices
    _csr: tuple | None = field(default=None, repr=False)
    _cof: tuple | None = field(default=None, repr=False)

    @property
    def n_blocks(self) -> int:
        return len(self.diag_photos) + len(self.off_i)

    def block_sums(self, y: np.ndarray, w_t: np.ndarray) -> np.ndarray:
        """Σ Y_a W_bᵀ over each block's pairs, (n_blocks, 6, 6), from Y (m,6,3) and Wᵀ (m,3,6)
        of the active observations (a chunk at a time: the products stay in cache, 2x faster)."""
        out = np.empty((self.n_blocks, 36))
        for p0, p1, g0, g1, g in self.chunks:
            out[g0:g1] = g @ (y[self.a[p0:p1]] @ w_t[self.b[p0:p1]]).reshape(-1, 36)
        return out.reshape(-1, 6, 6)

    def cofactor_sums(self, q_diag: np.ndarray, q_off: np.ndarray, w: np.ndarray) -> np.ndarray:
        """Σ_b Q(photo a, photo b) W_b over the observations b of a's point, for every active
        observation a, (m,6,3), from the blocks of a symmetric Q on this pattern (q_diag (P,6,6),
        q_off (n_off,6,6) as ``PhotoBlocks``) and W (m,6,3), a chunk of observations at a time."""
        src, block, chunks = self._cofactor_plan()
        q = np.concatenate([q_diag[self.diag_photos], q_off])
        q = np.concatenate([q, np.swapaxes(q, 1, 2)])  # then the transposes (the pairs photo(a) < photo(b))
        out = np.empty((len(w), 18))
        for f0, f1, a0, a1, g in chunks:
            out[a0:a1] = g @ (q[block[f0:f1]] @ w[src[f0:f1]]).reshape(-1, 18)
        return out.reshape(-1, 6, 3)

    def _cofactor_plan(self) -> tuple[np.ndarray, np.ndarray, list]:
        """Every ordered pair (a, b) of observations of a common point, a-major: b, the pair's
        block (that of (b, a) + n_blocks, transposed, where photo(a) < photo(b)), and
        (first pair, end, first a, end, summing matrix) of runs of whole a, ~PAIR_CHUNK pairs
        each; computed on first use (the covariance)."""
        if self._cof is None:
            photo, n_p = self.photo, self.n_photos
            a, b, row0 = _ordered_pairs(self.point, self.n_points)
            hi, lo = np.maximum(photo[a], photo[b]), np.minimum(photo[a], photo[b])
            block = np.searchsorted(self.block_key, np.where(hi == lo, hi, n_p + hi * n_p + lo))
            block[photo[a] < photo[b]] += len(self.block_key)
            chunks = []
            o0, m = 0, len(photo)
            while o0 < m:
                o1 = max(int(np.searchsorted(row0, row0[o0] + PAIR_CHUNK)), o0 + 1)
                f0, f1 = int(row0[o0]), int(row0[o1]) if o1 < m else len(a)
                chunks.append((f0, f1, o0, o1, summing_matrix(a[f0:f1] - o0, o1 - o0)))
                o0 = o1
            self._cof = (b, block, chunks)
        return self._cof

    def band_index(self, ipos: np.ndarray, b: int, big_n: int) -> tuple[np.ndarray, np.ndarray]:
        """Flat indices into the band ``ab.T`` (big_n, b + 1) of a ``BandedCholesky``: every
        diagonal block's lower triangle (P, 21) and every block below the diagonal (n_off, 36)
        at its place in the photo order (``ipos``: parameter → position); computed once per order."""
        key = (ipos.tobytes(), b, big_n)
        if key not in self._band:
            n_p = self.n_photos
            base = 6 * np.arange(n_p)
            rn = ipos[base[:, None] + _TRIL_R]
            cn = ipos[base[:, None] + _TRIL_C]
            diag = cn * (b + 1) + (rn - cn)
            r = ipos[6 * self.off_i[:, None, None] + np.arange(6)[None, :, None]]
            c = ipos[6 * self.off_k[:, None, None] + np.arange(6)[None, None, :]]
            lo, off = np.minimum(r, c), np.abs(r - c)
            if off.size and off.max() > b:
                raise RuntimeError("BandedCholesky: an entry outside the band")
            self._band = {key: (diag, (lo * (b + 1) + off).reshape(len(self.off_i), 36))}
        return self._band[key]

    def csr_pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(take, indices, indptr) of S as CSR from [diagonal blocks, blocks below, their
        transposes above], each raveled: ``data = values[take]``; computed once."""
        if self._csr is None:
            n_p, n = self.n_photos, 6 * self.n_photos
            i6 = np.arange(6)
            rows = [np.broadcast_to(6 * np.arange(n_p)[:, None, None] + i6[:, None], (n_p, 6, 6)),
                    np.broadcast_to(6 * self.off_i[:, None, None] + i6[:, None], (len(self.off_i), 6, 6)),
                    np.broadcast_to(6 * self.off_k[:, None, None] + i6[:, None], (len(self.off_i), 6, 6))]
            cols = [np.swapaxes(rows[0], 1, 2), np.swapaxes(rows[2], 1, 2), np.swapaxes(rows[1], 1, 2)]
            row = np.concatenate([x.ravel() for x in rows])
            col = np.concatenate([x.ravel() for x in cols])
            take = np.lexsort((col, row))
            indptr = np.zeros(n + 1, np.int64)
            np.cumsum(np.bincount(row, minlength=n), out=indptr[1:])
            self._csr = (take, col[take], indptr)
        return self._csr


def _ordered_pairs(point: np.ndarray, n_points: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every ordered pair (a, b) of observations of a common point (a = b too), a-major: a, b
    and the first pair of each observation."""
    m = len(point)
    order = np.argsort(point, kind="stable")
    cnt = np.bincount(point, minlength=n_points)
    start = np.cumsum(cnt) - cnt
    na = cnt[point]
    row0 = np.cumsum(na) - na
    a = np.repeat(np.arange(m), na)
    b = order[start[point][a] + np.arange(len(a)) - row0[a]]
    return a, b, row0


def photo_pairs(photo: np.ndarray, point: np.ndarray, n_photos: int, n_points: int) -> PhotoPairs:
    """The ``PhotoPairs`` of the observations (``photo``, ``point``): every pair (a, b) of
    observations of one point with photo(a) ≥ photo(b) (both orders, and a = b, on one photo)."""
    a, b, _ = _ordered_pairs(point, n_points)
    keep = photo[a] >= photo[b]
    a, b = a[keep], b[keep]
    pa, pb = photo[a], photo[b]
    key = np.where(pa == pb, pa, n_photos + pa * n_photos + pb)  # the diagonal blocks first
    by_key = np.argsort(key, kind="stable")
    a, b, key = a[by_key], b[by_key], key[by_key]
    first = np.flatnonzero(np.r_[True, key[1:] != key[:-1]]) if len(key) else np.zeros(0, np.int64)
    ukey = key[first]
    n_diag = int(np.searchsorted(ukey, n_photos))
    off = ukey[n_diag:] - n_photos
    block = np.repeat(np.arange(len(first)), np.diff(np.r_[first, len(key)]))
    chunks = []
    g0 = 0
    while g0 < len(first):  # cut at the first block starting PAIR_CHUNK pairs on
        g1 = max(int(np.searchsorted(first, first[g0] + PAIR_CHUNK)), g0 + 1)
        p0, p1 = int(first[g0]), int(first[g1]) if g1 < len(first) else len(key)
        chunks.append((p0, p1, g0, g1, summing_matrix(block[p0:p1] - g0, g1 - g0)))
        g0 = g1
    return PhotoPairs(n_photos, a, b, ukey[:n_diag], off // n_photos, off % n_photos, ukey, chunks,
                      photo, point, n_points)


@dataclass
class PhotoBlocks:
    """A symmetric 6P × 6P matrix by its 6×6 photo blocks: ``diag`` (P,6,6) on the diagonal,
    ``off`` (n_off,6,6) at (pairs.off_i, pairs.off_k) below it, their transposes above."""

    pairs: PhotoPairs
    diag: np.ndarray
    off: np.ndarray
    _csr: sp.csr_matrix | None = field(default=None, repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        n = 6 * self.pairs.n_photos
        return n, n

    def diagonal(self) -> np.ndarray:
        return np.einsum("pii->pi", self.diag).ravel()

    def tocsr(self) -> sp.csr_matrix:
        """The matrix as CSR (sorted indices; built on first use)."""
        if self._csr is None:
            take, indices, indptr = self.pairs.csr_pattern()
            values = np.concatenate([self.diag.ravel(), self.off.ravel(), np.swapaxes(self.off, 1, 2).ravel()])
            self._csr = sp.csr_matrix((values[take], indices, indptr), shape=self.shape)
            self._csr.has_sorted_indices = True
        return self._csr


class BandedCholesky:
    """Cholesky factor of the reduced camera matrix S (6P × 6P, SPD) as a band.

    S is a sparse matrix or its ``PhotoBlocks`` (placed in the band at indices computed once
    per photo order). The photos are put in ``order`` (``photo_order``; bandwidth ``bandwidth``
    photos, which must cover every photo pair of S), S is scaled to a unit diagonal and factored with
    LAPACK's banded Cholesky (cost n b², b = 6·bandwidth + 5). ``solve`` solves S x = r;
    ``photo_blocks`` gives 6×6 blocks of S⁻¹ for any photo pairs within the band, from the
    Takahashi recurrence Z L = L⁻ᵀ run backwards over column blocks (cost ~2 n b²), without
    forming the full inverse. Raises ``numpy.linalg.LinAlgError`` if S is not positive
    definite.
    """

    def __init__(self, s: sp.spmatrix | PhotoBlocks, order: np.ndarray, bandwidth: int):
        n = s.shape[0]
        n_p = n // 6
        order = np.asarray(order, dtype=np.int64)
        ppos = np.empty(n_p, np.int64)
        ppos[order] = np.arange(n_p)
        self.ipos = (6 * ppos[:, None] + np.arange(6)).ravel()  # old parameter -> new index
        self.perm = np.empty(n, np.int64)  # new index -> old parameter
        self.perm[self.ipos] = np.arange(n)
        self.b, self.blk, self.big_n = band_shape(n, bandwidth)
        self.n = n
        # the band, transposed: abt[c, r - c] = S[r, c] scaled, so that ab = abt.T is Fortran-ordered
        abt = np.zeros((self.big_n, self.b + 1))
        if isinstance(s, PhotoBlocks):
            self._fill_from_blocks(abt, s)
        else:
            self._fill_from_sparse(abt, s)
        abt[n:, 0] = 1.0  # padding: identity
        self.lb = la.cholesky_banded(abt.T, lower=True, overwrite_ab=True, check_finite=False)
        piv = self.lb[0, :n] ** 2
        k = int(np.argmin(piv))
        self.min_pivot_ratio = float(piv[k] / piv.max())
        self.smallest_pivot_param = int(self.perm[k])
        self._zb: np.ndarray | None = None

    def _fill_from_sparse(self, abt: np.ndarray, s: sp.spmatrix) -> None:
        sb = sp.csr_matrix(s)
        sb.sum_duplicates()
        self.d = 1.0 / np.sqrt(sb.diagonal())
        c = sb.tocoo()
        rn, cn = self.ipos[c.row], self.ipos[c.col]
        keep = rn >= cn
        off = (rn - cn)[keep]
        if off.size and off.max() > self.b:
            raise RuntimeError("BandedCholesky: an entry outside the band")
        abt[cn[keep], off] = (c.data * self.d[c.row] * self.d[c.col])[keep]

    def _fill_from_blocks(self, abt: np.ndarray, s: PhotoBlocks) -> None:
        """The blocks straight into the band at precomputed places (``PhotoPairs.band_index``)."""
        pairs = s.pairs
        d6 = 1.0 / np.sqrt(np.einsum("pii->pi", s.diag))
        self.d = d6.ravel()
        diag_at, off_at = pairs.band_index(self.ipos, self.b, self.big_n)
        flat = abt.reshape(-1)
        scaled = s.diag * d6[:, :, None] * d6[:, None, :]
        flat[diag_at] = scaled[:, _TRIL_R, _TRIL_C]
        flat[off_at] = (s.off * d6[pairs.off_i][:, :, None] * d6[pairs.off_k][:, None, :]).reshape(-1, 36)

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
        w = b + s
        nb = -(-self.n // s)
        zb = np.zeros((big, w))
        zb[nb * s:, 0] = 1.0  # the padded identity beyond the last block
        z_flat = zb.reshape(-1)
        lb_flat = np.asfortranarray(self.lb).reshape(-1, order="F")  # lb[k, c] at c (b + 1) + k
        step = z_flat.itemsize
        # strided views of the bands (no gathers): L[j0 + r, j0 + c] = lb[r - c, j0 + c] at
        # lb_flat[j0 (b + 1) + r + c b]; Z[j + p, j + q] = zb[j + q, p - q] at z_flat[j w + p + q (w - 1)],
        # both valid for p >= q (r - c <= b): the rest of each view is other entries, masked
        dl = np.arange(s + b)[:, None] - np.arange(s)[None, :]
        l_valid = (dl >= 0) & (dl <= b)
        z_lower = np.tril(np.ones((s, s), bool))
        eye = np.eye(s)
        for jb in range(nb - 1, -1, -1):
            j0 = jb * s
            j1 = j0 + s
            lblk = np.where(l_valid, as_strided(lb_flat[j0 * (b + 1):], (s + b, s), (step, b * step)), 0.0)
            ljj, ltj = lblk[:s], lblk[s:]
            z_low = np.tril(as_strided(z_flat[j1 * w:], (b, b), (step, (w - 1) * step)))
            ztt = z_low + np.tril(z_low, -1).T
            linv = la.solve_triangular(ljj, eye, lower=True, check_finite=False)
            g = ltj @ linv
            ztj = -ztt @ g
            zjj = linv.T @ linv - ztj.T @ g
            col = as_strided(z_flat[j0 * w:], (s + b, s), (step, (w - 1) * step), writeable=True)
            np.copyto(col[:s], 0.5 * (zjj + zjj.T), where=z_lower)
            col[s:] = ztj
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

    def pattern_blocks(self, pairs: PhotoPairs) -> tuple[np.ndarray, np.ndarray]:
        """The blocks of S⁻¹ on the pattern of S: (P,6,6) diagonal, (n_off,6,6) at (off_i, off_k)."""
        n_p = self.n // 6
        i6 = np.arange(6)
        shape = (len(pairs.off_i), 6, 6)
        r = np.broadcast_to(6 * pairs.off_i[:, None, None] + i6[:, None], shape)
        c = np.broadcast_to(6 * pairs.off_k[:, None, None] + i6[None, :], shape)
        q_off = self.entries(r.ravel(), c.ravel()).reshape(shape)
        return self.photo_blocks(np.arange(n_p), np.arange(n_p)), q_off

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


@dataclass
class KindStatistics:
    """The tests of one kind's observations at the solution (``observations``), each array of the
    shape of its observations: ``redundancy`` r (NaN where not in the adjustment), ``w`` Baarda's w
    (NaN where it cannot be computed), ``residual_w`` v / σ (the variance components), ``active``
    (in the adjustment), ``tested`` (its w-tests count in the block-wise level of the tests)."""

    redundancy: np.ndarray
    w: np.ndarray
    residual_w: np.ndarray
    active: np.ndarray
    tested: bool = True


@dataclass
class CameraTerms:
    """The camera parameters' part of the inverse of a self-calibrating bundle, Q = Q₀ + M Mᵀ
    (``calibration.low_rank``): ``jm`` (E,2,n_k) J M of the image observations ``every``,
    ``m_point`` (N,3,n_k) M's point rows, ``q_kk`` (n_k,n_k) the camera parameters' cofactors and
    ``q_pk`` (P,6,n_k) those of the photos with them."""

    jm: np.ndarray
    m_point: np.ndarray
    q_kk: np.ndarray
    q_pk: np.ndarray


@dataclass
class Statistics:
    """The precision of a solved block and the tests of its observations (``solver.statistics``).

    Cofactor blocks, unscaled by σ0²: ``q_photo`` (P,6,6), ``q_point`` (N,3,3) and ``q_cp``
    (E,6,3) of the photo and point of each image observation of ``every`` (those of solved
    points, rejected ones too), the camera parameters' part of a self-calibration included;
    ``q_point0``, ``q_cp0`` without that part (what ``inv``, the band of S⁻¹, gives; data
    snooping adds ``camera``'s low-rank part to the products it forms). ``jc`` (E,2,6), ``jp``
    (E,2,3) are the whitened Jacobians of ``every``, ``residual_w`` (E,2) their whitened
    residuals, ``q_obs`` (E,2) the diagonal of their J Q Jᵀ. ``kinds``: the tests of each
    observation kind by its name (``observations.Kind.name``)."""

    inv: BandedCholesky
    every: np.ndarray
    jc: np.ndarray
    jp: np.ndarray
    residual_w: np.ndarray
    q_obs: np.ndarray
    q_photo: np.ndarray
    q_point: np.ndarray
    q_cp: np.ndarray
    q_point0: np.ndarray
    q_cp0: np.ndarray
    camera: CameraTerms | None = None
    kinds: dict[str, KindStatistics] = field(default_factory=dict)

    @property
    def image(self) -> KindStatistics:
        return self.kinds["image"]

    @property
    def control(self) -> KindStatistics:
        return self.kinds["control"]


def observation_cofactors(inv: BandedCholesky, vinv: np.ndarray, wb: np.ndarray, pairs: PhotoPairs,
                          act_photo: np.ndarray, act_point: np.ndarray, obs_photo: np.ndarray,
                          obs_point: np.ndarray, j_photo: np.ndarray, j_point: np.ndarray,
                          obs_active: np.ndarray, n_photos: int, n_points: int) -> Cofactors:
    """Cofactor blocks and J Q Jᵀ of the observations (obs_photo, obs_point).

    ``wb`` (m,6,3) are the Wᵀ-blocks J_cᵀ J_p of the m active observations
    (``act_photo``, ``act_point``; ``pairs`` their ``PhotoPairs``); the requested observations
    E (with whitened Jacobians ``j_photo`` (E,2,6), ``j_point`` (E,2,3)) may include inactive
    ones; ``obs_active`` marks the requested ones that are the active ones, in the same order.
    """
    q_photo, q_off = inv.pattern_blocks(pairs)
    e = len(obs_point)
    tmp = np.empty((e, 6, 3))  # Σ_b Q_cc(i_a, k_b) W_b over the active b of a's point
    tmp[obs_active] = pairs.cofactor_sums(q_photo, q_off, wb)
    if not obs_active.all():  # rejected observations: their photo pairs need not be in S's pattern
        tmp[~obs_active] = _cofactor_sums(inv, wb, act_photo, act_point, obs_photo[~obs_active],
                                          obs_point[~obs_active], n_points)
    q_cp = -tmp @ vinv[obs_point]
    acc = block_sum(act_point, np.swapaxes(wb, 1, 2) @ tmp[obs_active], n_points)
    q_point = vinv + vinv @ acc @ vinv
    q_point = 0.5 * (q_point + np.swapaxes(q_point, 1, 2))
    # J Q Jᵀ = J_c Q_cc J_cᵀ + 2 J_c Q_cp J_pᵀ + J_p Q_pp J_pᵀ, the diagonal
    q_obs = (np.einsum("eij,eij->ei", j_photo @ q_photo[obs_photo], j_photo)
             + 2.0 * np.einsum("eij,eij->ei", j_photo @ q_cp, j_point)
             + np.einsum("eij,eij->ei", j_point @ q_point[obs_point], j_point))
    return Cofactors(q_photo, q_point, q_cp, q_obs)


def _cofactor_sums(inv: BandedCholesky, wb: np.ndarray, act_photo: np.ndarray, act_point: np.ndarray,
                   obs_photo: np.ndarray, obs_point: np.ndarray, n_points: int) -> np.ndarray:
    """Σ_b Q_cc(i_a, k_b) W_b over the active observations b of the point of each requested a
    (any observations, their blocks gathered pair by pair), (E,6,3)."""
    order_b = np.argsort(act_point, kind="stable")
    cnt = np.bincount(act_point, minlength=n_points)
    start = np.cumsum(cnt) - cnt
    na = cnt[obs_point]
    e = len(obs_point)
    a_rep = np.repeat(np.arange(e), na)
    offs = np.arange(len(a_rep)) - np.repeat(np.cumsum(na) - na, na)
    b = order_b[start[obs_point][a_rep] + offs]
    zpair = inv.photo_blocks(obs_photo[a_rep], act_photo[b])
    return block_sum(a_rep, zpair @ wb[b], e)


def variance_components(image: KindStatistics, group: np.ndarray, names: list[str],
                        others: dict[str, KindStatistics]) -> dict[str, dict]:
    """Estimate of sigma0² per observation group: Σ (v/σ)² / Σ r over its active observations.

    The image observations by their ``group`` (one per image sigma, ``names``), then every other
    kind of ``others`` with observations in the adjustment, under its name.
    Returns name → {"sigma0_sq", "sigma0", "redundancy", "n_observations"}.
    """
    out: dict[str, dict] = {}

    def entry(v: np.ndarray, r: np.ndarray) -> dict:
        rs = float(np.sum(r))
        s2 = float(np.sum(v * v) / rs) if rs > 1e-9 else float("nan")
        return {"sigma0_sq": s2, "sigma0": float(np.sqrt(s2)) if s2 == s2 else s2,
                "redundancy": rs, "n_observations": int(v.size)}

    active = image.active[:, 0]
    for g, name in enumerate(names):
        sel = active & (group == g)
        if sel.any():
            out[name] = entry(image.residual_w[sel], image.redundancy[sel])
    for name, ks in others.items():
        if ks.active.any():
            out[name] = entry(ks.residual_w[ks.active], ks.redundancy[ks.active])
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
