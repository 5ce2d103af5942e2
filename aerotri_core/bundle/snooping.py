"""Data snooping that knows its limits: the critical value from the number of tests, and the
separability of the largest normalised residual before it is rejected.

**Level.** Baarda's w-test of one observation at a test-wise level α₀ flags, in a clean
block of n tests, about n·α₀ observations by chance alone (60 000 tests at α₀ = 0.001:
60 false alarms). The block-wise level α (the probability that a clean block flags
anything) gives the test-wise level by Šidák's correction, α₀ = 1 − (1 − α)^(1/n)
(Šidák 1967; the same idea as Pope's τ test, Pope 1976, with the normal distribution for a
known a-priori variance), and the critical value k = Φ⁻¹(1 − α₀/2). n counts every w-test
that can be computed (active image coordinates, control, GNSS and IMU components).

**Separability.** Rejecting the largest |w| is right only if no other observation's w-test
is highly correlated with it: with the correlation ρ of two w-tests near ±1 a blunder in one
shows as an (almost) equally large w in the other, and which one is largest is chance
(Förstner 1983, "Reliability and discernability of extended Gauss-Markov models"; the
three rays of a tie point have one redundant x-parallax, so their x residuals are fully
correlated). The correlation of the w-tests of observations i, j is that of their residuals,
ρᵢⱼ = Q_vv,ij / √(Q_vv,ii Q_vv,jj), with Q_vv = Q_ll − J Q_xx Jᵀ (whitened: I − J Q Jᵀ). Only
the observations of the same point are considered (observations of different points are
correlated only through the photo parameters, weakly). When |ρ| > ``SEPARABILITY_LIMIT`` for
some other observation, the largest residual cannot be located: the correlated group is
rejected together (or, if that would leave the block unsolvable, nothing is), and a
warning says so by name.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.special import ndtri

from ..errors import SolutionError
from .statistics import Statistics

SEPARABILITY_LIMIT = 0.9  # |ρ| of two w-tests above this: the larger of the two cannot be located


@dataclass
class Level:
    """The level of the w-tests of one adjustment."""

    n_tests: int
    alpha_block: float | None  # None: the test-wise alpha was given directly
    alpha_test: float
    critical_w: float
    expected_false_alarms: float  # n_tests · alpha_test: flags that chance alone gives in a clean block

    def as_dict(self) -> dict:
        return asdict(self)


def test_wise_alpha(alpha_block: float, n_tests: int) -> float:
    """Šidák: α₀ = 1 − (1 − α)^(1/n), computed without cancellation."""
    if not 0.0 < alpha_block < 1.0:
        raise ValueError(f"alpha must be in (0, 1), got {alpha_block}")
    return -math.expm1(math.log1p(-alpha_block) / max(int(n_tests), 1))


def level(n_tests: int, alpha_test: float, alpha_block: float | None = None) -> Level:
    """The test-wise level (from the block-wise one when given) and its two-sided critical value."""
    a0 = test_wise_alpha(alpha_block, n_tests) if alpha_block is not None else alpha_test
    crit = float(ndtri(1.0 - a0 / 2.0))
    return Level(int(n_tests), alpha_block, a0, crit, int(n_tests) * a0)


def count_tests(st: Statistics) -> int:
    """The number of w-tests of the active observations (each coordinate component one test) of
    the kinds that are tested (image, control, GNSS, IMU; not the priors)."""
    return sum(int(np.sum(ks.active & np.isfinite(ks.w))) for ks in st.kinds.values() if ks.tested)


def worst(model, st: Statistics, crit: float) -> tuple[str, int, str, float] | None:
    """The active image or control observation with the largest |w| above ``crit``:
    (kind, index, component, w), or None."""
    best = None
    w = st.image.w
    act = model.obs_on & model.point_on[model.pt]
    aw = np.where(act[:, None] & np.isfinite(w), np.abs(w), 0.0)
    if aw.size:
        q = int(np.argmax(aw.max(axis=1)))
        val = aw[q].max()
        if val > crit:
            comp = "xy"[int(np.argmax(aw[q]))]
            best = ("image", q, comp, float(w[q, "xy".index(comp)]))
    cw = st.control.w
    ac = np.where(model.ka & np.isfinite(cw), np.abs(cw), 0.0)
    if ac.size:
        k, c = np.unravel_index(int(np.argmax(ac)), ac.shape)
        if ac[k, c] > crit and (best is None or ac[k, c] > abs(best[3])):
            best = ("control", int(k), "XYZ"[c], float(cw[k, c]))
    return best


# --------------------------------------------------------------------------------------
# correlations of the w-tests of one point's observations


@dataclass
class PointTests:
    """The w-tests of one point's active observations and their correlation matrix."""

    labels: list[tuple[str, int, int]]  # ("image", observation, 0|1) or ("control", row, 0..2)
    w: np.ndarray  # (n,)
    rho: np.ndarray  # (n, n)


def point_tests(model, st: Statistics, j: int) -> PointTests:
    """Correlations of the w-tests of the active observations of point ``j`` (image and control)."""
    obs = model.ia[model.pt[model.ia] == j]
    pos = np.searchsorted(st.every, obs)
    jc, jp = st.jc[pos], st.jp[pos]  # (a,2,6), (a,2,3) whitened
    # without the camera parameters' part, added below (self-calibration: Q = Q₀ + M Mᵀ)
    qcp = st.q_cp0[pos]  # (a,6,3): Q_cp(photo of a, point j)
    qpp = st.q_point0[j]  # (3,3)
    ph = model.ph[obs]
    a = len(obs)
    ii, kk = np.meshgrid(np.arange(a), np.arange(a), indexing="ij")
    qcc = st.inv.photo_blocks(ph[ii.ravel()], ph[kk.ravel()]).reshape(a, a, 6, 6)
    # J_a Q J_bᵀ = jc_a Qcc jc_bᵀ + jc_a Qcp_a jp_bᵀ + jp_a Qcp_bᵀ jc_bᵀ + jp_a Qpp jp_bᵀ
    cross = (np.einsum("aij,abjk,blk->aibl", jc, qcc, jc)
             + np.einsum("aij,ajk,blk->aibl", jc, qcp, jp)
             + np.einsum("aij,bkj,blk->aibl", jp, qcp, jc)
             + np.einsum("aij,jk,blk->aibl", jp, qpp, jp)).reshape(2 * a, 2 * a)
    labels = [("image", int(o), c) for o in obs for c in (0, 1)]
    # control components of the point: whitened rows e_c / σ on the point's coordinates
    rows, comps = np.nonzero(model.ka & (model.cp == j)[:, None])
    sig = model.p.ctrl_sigma_m[rows, comps]
    n_c = len(rows)
    # image–control: J_a Q[:, point j c] / σ = (jc_a Qcp_a + jp_a Qpp)[:, c] / σ
    ic = (np.einsum("aij,ajk->aik", jc, qcp) + np.einsum("aij,jk->aik", jp, qpp))  # (a,2,3)
    ic = ic[:, :, comps].reshape(2 * a, n_c) / sig[None, :]
    cc = qpp[np.ix_(comps, comps)] / np.outer(sig, sig)
    if st.camera is not None:  # the camera parameters' low-rank part (J M)(J M)ᵀ
        jm = st.camera.jm[pos].reshape(2 * a, -1)
        mc = st.camera.m_point[j][comps] / sig[:, None]
        cross = cross + jm @ jm.T
        ic = ic + jm @ mc.T
        cc = cc + mc @ mc.T
    q = np.block([[cross, ic], [ic.T, cc]])  # J Q Jᵀ of the point's observations
    qvv = np.eye(2 * a + n_c) - q
    labels += [("control", int(r), int(c)) for r, c in zip(rows, comps)]
    w = np.concatenate([st.image.w[obs].ravel(), st.control.w[rows, comps]])
    d = np.sqrt(np.clip(np.diag(qvv), 1e-300, None))
    rho = qvv / d[:, None] / d[None, :]
    return PointTests(labels, w, rho)


@dataclass
class Decision:
    """What to reject: one observation (separable) or a group of one point's observations."""

    separable: bool
    image: list[int]  # observation indices (both coordinates)
    control: list[tuple[int, int]]  # (control row, component)
    rho: float  # the largest |ρ| of the worst w-test with another observation's
    partners: list[str]  # the other observations of the group, for messages


def decide(model, st: Statistics, cand: tuple) -> Decision:
    """Whether the worst observation ``cand`` = (kind, index, comp, w) of ``worst`` is separable."""
    kind, index, comp, _ = cand
    j = int(model.pt[index]) if kind == "image" else int(model.cp[index])
    pt = point_tests(model, st, j)
    me = ("image", index, "xy".index(comp)) if kind == "image" else ("control", index, "XYZ".index(comp))
    i = pt.labels.index(me)
    same = np.array([(lab[0] == "image" and kind == "image" and lab[1] == index) or lab == me
                     for lab in pt.labels])
    r = np.where(same, 0.0, np.abs(np.nan_to_num(pt.rho[i])))
    rho = float(r.max(initial=0.0))
    if rho <= SEPARABILITY_LIMIT:
        return Decision(True, [index] if kind == "image" else [], [] if kind == "image" else
                        [(index, "XYZ".index(comp))], rho, [])
    group = np.flatnonzero((r > SEPARABILITY_LIMIT) | same)
    image = sorted({pt.labels[g][1] for g in group if pt.labels[g][0] == "image"})
    control = sorted({(pt.labels[g][1], pt.labels[g][2]) for g in group if pt.labels[g][0] == "control"})
    if kind == "image" and index not in image:
        image.append(index)
    partners = [_name(model, lab) for g in np.flatnonzero(r > SEPARABILITY_LIMIT) for lab in [pt.labels[g]]]
    return Decision(False, image, control, rho, list(dict.fromkeys(partners)))


def _name(model, label) -> str:
    kind, k, c = label
    if kind == "image":
        return f"photo {model.p.photo_ids[model.ph[k]]} {'xy'[c]}"
    return f"control {'XYZ'[c]}"


def reject(model, st: Statistics, decision: Decision, cand: tuple, crit: float, rnd: int) -> list[dict] | None:
    """Switch the decided observations off (all or none); their rejection entries, or None when
    that would leave the block unsolvable (a warning then says so)."""
    kind, index, comp, wval = cand
    p = model.p
    j = int(model.pt[index]) if kind == "image" else int(model.cp[index])
    pid = p.point_ids[j]
    saved = (model.obs_on.copy(), model.ctrl_on.copy(), model.point_excluded.copy(), list(model.warnings))
    for o in decision.image:
        model.obs_on[o] = False
    for k, c in decision.control:
        model.ctrl_on[k, c] = False
    model.refresh()
    worst = (f"photo {p.photo_ids[model.ph[index]]}, point {pid}, {comp}" if kind == "image"
             else f"control {comp} of point {pid}")
    try:
        model.check_geometry()
    except SolutionError as exc:
        model.obs_on, model.ctrl_on, model.point_excluded, model.warnings = saved
        model.refresh()
        what = "its observations together" if not decision.separable else "it"
        model.warnings.append(f"blunder rejection stopped at {worst} (w = {wval:.2f} > {crit:.2f}): "
                              f"rejecting {what} would leave the block unsolvable ({exc}); nothing rejected")
        return None
    entries = []
    w = st.image.w
    for o in decision.image:
        wo = w[o]
        c = int(np.nanargmax(np.abs(wo))) if np.isfinite(wo).any() else 0
        entries.append({"kind": "image", "photo": p.photo_ids[model.ph[o]], "point": pid, "component": "xy"[c],
                        "w": float(wo[c]), "iteration": rnd, "separable": decision.separable,
                        "largest": bool(kind == "image" and o == index)})
    for k, c in decision.control:
        entries.append({"kind": "control", "photo": "", "point": pid, "component": "XYZ"[c],
                        "w": float(st.control.w[k, c]), "iteration": rnd, "separable": decision.separable,
                        "largest": bool(kind == "control" and k == index and "XYZ"[c] == comp)})
    if decision.separable:
        model.warnings.append(f"rejected as a blunder: {worst} (w = {wval:.2f} > {crit:.2f})")
    else:
        model.warnings.append(
            f"point {pid}: the largest normalised residual ({worst}, w = {wval:.2f} > {crit:.2f}) is not "
            f"separable from {', '.join(decision.partners)} (correlation of the w-tests {decision.rho:.2f} > "
            f"{SEPARABILITY_LIMIT}): which observation is wrong cannot be told, so its "
            f"{len(decision.image)} image observation(s)"
            + (f" and {len(decision.control)} control component(s)" if decision.control else "")
            + " were rejected together"
            + ("; the point is left unsolved" if not model.point_on[j] else ""))
    return entries
