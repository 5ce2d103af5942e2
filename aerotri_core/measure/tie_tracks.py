"""Tie points, step 2: tracks — the matches of all pairs joined into one point per ground point.

Union–find on the features, and on positions closer than ``tol_mm`` on the same photo: one id
along the strip and across strips. Tracks that put one point at two places on a photo (more than
2 ``tol_mm`` apart) are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .tie_pairs import PairMatches


class _UnionFind:
    def __init__(self):
        self.parent: dict = {}

    def find(self, x):
        self.parent.setdefault(x, x)
        while self.parent[x] != x:
            self.parent[x] = self.parent[self.parent[x]]
            x = self.parent[x]
        return x

    def union(self, a, b) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


@dataclass
class Track:
    xy_mm: dict[str, np.ndarray]  # overview estimate per photo
    score: float


def tracks(matches: list[PairMatches], tol_mm: float) -> list[Track]:
    uf = _UnionFind()
    pos: dict = {}
    score: dict = {}
    for m in matches:
        for na, nb, pa, pb, s in zip(m.node_a, m.node_b, m.xy_a_mm, m.xy_b_mm, m.score):
            uf.union(na, nb)
            pos[na], pos[nb] = pa, pb
            score[na] = max(score.get(na, 0.0), s)
    # nodes on the same photo closer than tol are the same point
    by_photo: dict[str, list] = {}
    for n in pos:
        by_photo.setdefault(n[0], []).append(n)
    for _photo, nodes in by_photo.items():
        xy = np.array([pos[n] for n in nodes])
        tree = cKDTree(xy)
        for i, j in tree.query_pairs(tol_mm):
            uf.union(nodes[i], nodes[j])
    groups: dict = {}
    for n in pos:
        groups.setdefault(uf.find(n), []).append(n)
    out = []
    for nodes in groups.values():
        per: dict[str, list] = {}
        for n in nodes:
            per.setdefault(n[0], []).append(pos[n])
        if len(per) < 2:
            continue
        ok = True
        xy = {}
        for p, lst in per.items():
            arr = np.array(lst)
            if len(arr) > 1 and np.hypot(*(arr - arr.mean(0)).T).max() > 2 * tol_mm:
                ok = False
                break
            xy[p] = arr.mean(0)
        if ok:
            out.append(Track(xy, float(np.mean([score.get(n, 1.0) for n in nodes]))))
    return out
