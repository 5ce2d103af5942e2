"""Linear interpolation on a lattice: the nodes along one side and the weights between them.

A smooth field over a block of pixels (the map from ground to scan, a DEM's pixel positions in
another CRS) is computed exactly at the nodes and interpolated between: along each side,
``hat_matrix(x, nodes)`` holds the linear weights, so the bilinear interpolation of a field F
given at the nodes is ``Wr · F · Wcᵀ``. ``Interval`` is the same weights as an index and a
fraction per position, and ``along`` applies them to one axis of an array by two gathers — no
matrix product: OpenBLAS would wake its threads for the larger ones, and they spin (CPU time
taken from the other threads of an orthophoto run) between the many small calls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def lattice_nodes(n: int, step: int) -> np.ndarray:
    """Node positions (indices 0 … n − 1) along a side of ``n`` samples: every ``step`` and the last
    (at least two nodes; a side of one sample gets a second node beyond it)."""
    k = np.arange(0, n, max(1, int(step)), dtype=float)
    if k[-1] < n - 1:
        return np.r_[k, float(n - 1)]
    return k if len(k) > 1 else np.r_[k, k + 1.0]


def hat_matrix(x: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Weights (len(x) × len(nodes)) of linear interpolation between increasing nodes (beyond the
    ends: extrapolated from the end intervals)."""
    x = np.asarray(x, float)
    k = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    t = (x - nodes[k]) / (nodes[k + 1] - nodes[k])
    w = np.zeros((x.size, nodes.size))
    w[np.arange(x.size), k] = 1 - t
    w[np.arange(x.size), k + 1] = t
    return w


@dataclass(frozen=True)
class Interval:
    """Linear interpolation weights as gathers: position i lies between ``lo[i]`` and ``lo[i] + 1``
    (indices into the nodes' values) at the fraction ``t[i]``."""

    lo: np.ndarray
    t: np.ndarray

    @classmethod
    def between(cls, x: np.ndarray, nodes: np.ndarray) -> Interval:
        """Of positions ``x`` between increasing ``nodes`` (beyond the ends: extrapolated)."""
        x = np.asarray(x, float)
        k = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
        return cls(k, (x - nodes[k]) / (nodes[k + 1] - nodes[k]))

    def along(self, values: np.ndarray, axis: int) -> np.ndarray:
        """``values`` interpolated along ``axis`` (its length: the nodes')."""
        a = np.take(values, self.lo, axis=axis)
        b = np.take(values, self.lo + 1, axis=axis)
        shape = [1] * values.ndim
        shape[axis] = self.t.size
        return a + self.t.reshape(shape) * (b - a)
