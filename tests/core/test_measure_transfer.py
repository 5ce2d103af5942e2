"""Tie points: a gross false match that lies on the epipolar line (a wrong x-parallax, invisible
to the fundamental matrix of a straight strip) is caught by the pair's plane transfer."""

from __future__ import annotations

import numpy as np

from aerotri_core.measure.ties import TiePoint, _fit_transfer, _transfer_consistent


class _MmFrame:
    """A scan whose pixels are photo mm (the frames' mm_from_px is the identity)."""

    def mm_from_px(self, xy_px: np.ndarray) -> np.ndarray:
        return np.asarray(xy_px, float).reshape(-1, 2)


def _pair(rng, n=60):
    """Matches of a pair 60 % overlap apart: a shift along x by the base, a slight projective
    tilt, and ±1.5 mm of relief parallax along x (the photo's height differences)."""
    a = np.column_stack([rng.uniform(-20, 110, n), rng.uniform(-110, 110, n)])
    h = np.array([[1.0, 0.002, -92.0], [-0.001, 1.0, 0.5], [1e-6, -2e-6, 1.0]])
    q = np.column_stack([a, np.ones(n)]) @ h.T
    b = q[:, :2] / q[:, 2:3]
    b[:, 0] += rng.uniform(-1.5, 1.5, n)
    return a, b, h


def test_a_false_match_along_the_base_is_rejected_and_a_true_one_kept():
    rng = np.random.default_rng(5)
    a, b, h = _pair(rng)
    tr = _fit_transfer(a, b)
    assert tr is not None
    assert tr.tol_mm >= 2.0  # the relief parallax of the matches sets it, with a floor
    frames = {"1004": _MmFrame(), "1005": _MmFrame()}
    true_a = np.array([50.0, 30.0])
    q = h @ np.r_[true_a, 1.0]
    true_b = q[:2] / q[2] + [0.8, 0.0]  # within the relief parallax
    good = TiePoint("T1", {"1004": true_a, "1005": true_b}, "1004", 0.9, 0.05)
    assert _transfer_consistent(good, frames, {("1004", "1005"): tr})
    wrong = TiePoint("T2", {"1004": true_a, "1005": true_b + [25.0, 0.0]}, "1004", 0.9, 0.05)  # 25 mm along x
    assert not _transfer_consistent(wrong, frames, {("1004", "1005"): tr})
    # a pair the point is not on says nothing about it
    assert _transfer_consistent(wrong, frames, {("1001", "1002"): tr})


def test_too_few_matches_give_no_transfer():
    a, b, _ = _pair(np.random.default_rng(1), n=7)
    assert _fit_transfer(a, b) is None
