"""Tie points, step 3: the selection — which tracks become tie points (pure: no reading, no writing).

Each model (two successive photos of a strip) gets a grid of von Gruber areas over its overlap on
its first photo: 3 along the overlap's long side (across the flight: the three von Gruber rows)
× ⌈N/3⌉ along its short side (N = ``per_model``, 6 … 100), the outer ones near the two principal
points so that the points lie in the triple overlaps and join the models. Each neighbouring
pair across strips gets ⌈N/3⌉ areas spread along its overlap (its long side). The grid follows
the overlap's own axes (the principal axes of the tracks on it), so any flight direction and
any κ of the photos is alike.

In each area the track seen on most photos, nearest to the area's centre, is refined
(``refine``, given by the caller: the only step that reads scans); a track that fails is replaced
by the next candidate of its area (at most :data:`TRIES`). A point chosen for an earlier area
that lies in this one serves it too. An area left without a point is a :class:`TieGap` with its
reason: ``no match`` (no track there), ``not refined`` (no candidate survived the refinement).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .tie_refine import TiePoint
from .tie_tracks import Track

MARGIN = 0.08  # the grid keeps 8 % of the overlap's span off its edges: the patches stay on both photos
NEAR = 0.6  # a candidate lies within 0.6 of a cell of its area's centre…
REUSE = 0.5  # …and a point chosen before serves an area within half a cell
TRIES = 6  # candidates refined per area before it is given up (each costs a full-resolution match)


@dataclass
class Target:
    """One von Gruber area of a model or of a pair across strips."""

    pair: tuple[str, str]
    cross: bool  # a pair across strips
    area: tuple[int, int]  # (along the long side, along the short side), from 0
    xy_mm: np.ndarray  # its centre on the pair's first photo (mm)
    cell_mm: float
    candidates: list[int]  # track indices, best first


@dataclass
class TieGap:
    """An area left without a tie point, and why."""

    pair: tuple[str, str]
    area: tuple[int, int]
    xy_mm: tuple[float, float]  # on the pair's first photo
    reason: str  # "no match" | "not refined" | "weak texture" (the driver tells the last from "no match")


def grid_shape(per_model: int, cross: bool) -> tuple[int, int]:
    """(areas along the overlap's long side, along its short side)."""
    n = max(1, math.ceil(per_model / 3))
    return (n, 1) if cross else (3, max(2, n))


def plan(pair: tuple[str, str], cross: bool, tracks: list[Track], per_model: int,
         overlap_mm: np.ndarray | None = None) -> list[Target]:
    """The areas of a pair with their candidate tracks (module docstring).

    :param overlap_mm: where the pair's own matches lie on its first photo (N × 2): the overlap's
        extent; None: where its candidate tracks do (a track chained through other photos may lie
        outside the pair's overlap, the pair's matches do not).
    """
    a, b = pair
    cand = [i for i, t in enumerate(tracks) if a in t.xy_mm and b in t.xy_mm]
    if len(cand) < 3:
        return []
    xy = np.array([tracks[i].xy_mm[a] for i in cand])
    ext = xy if overlap_mm is None or len(overlap_mm) < 3 else np.asarray(overlap_mm, float)
    centre = ext.mean(axis=0)
    # the overlap's own axes: the principal axes of its matches (long side first)
    _, vecs = np.linalg.eigh(np.cov((ext - centre).T) + 1e-12 * np.eye(2))
    axes = vecs[:, ::-1]
    uv = (ext - centre) @ axes
    lo, hi = np.percentile(uv, 2, axis=0), np.percentile(uv, 98, axis=0)
    span = hi - lo
    lo, hi = lo + MARGIN * span, hi - MARGIN * span
    n_long, n_short = grid_shape(per_model, cross)
    us = np.linspace(lo[0], hi[0], n_long) if n_long > 1 else np.array([0.5 * (lo[0] + hi[0])])
    vs = np.linspace(lo[1], hi[1], n_short) if n_short > 1 else np.array([0.5 * (lo[1] + hi[1])])
    cell = float(min(span[0] / n_long, span[1] / n_short)) if n_short > 1 else float(span[0] / n_long)
    out = []
    for i, u in enumerate(us):
        for k, v in enumerate(vs):
            tgt = centre + axes @ np.array([u, v])
            d = np.hypot(*(xy - tgt).T)
            near = [(cand[j], d[j]) for j in np.flatnonzero(d < NEAR * cell)]
            near.sort(key=lambda q: (-len(tracks[q[0]].xy_mm), q[1]))
            out.append(Target(pair, cross, (i, k), tgt, cell, [q[0] for q in near]))
    return out


def select(targets: list[Target], refine: Callable[[int], TiePoint | None],
           mm_of: Callable[[str, np.ndarray], np.ndarray]) -> tuple[list[TiePoint], list[TieGap]]:
    """The tie points of the areas in order (module docstring) and the areas left without one.

    :param refine: a track index → its refined point (or None); called at most once per track.
    :param mm_of: (photo, scan px) → photo mm (the photos' frames).
    """
    chosen: list[TiePoint] = []
    taken: set[int] = set()
    refined: dict[int, TiePoint | None] = {}
    gaps: list[TieGap] = []
    for t in targets:
        a, b = t.pair
        if any(a in p.xy_px and b in p.xy_px and np.hypot(*(mm_of(a, p.xy_px[a]) - t.xy_mm)) < REUSE * t.cell_mm
               for p in chosen):
            continue
        got = False
        tried = 0
        for ti in t.candidates:
            if ti in taken:
                continue
            if tried >= TRIES:
                break
            if ti not in refined:
                refined[ti] = refine(ti)
                tried += 1
            tp = refined[ti]
            if tp is not None and a in tp.xy_px and b in tp.xy_px:
                chosen.append(tp)
                taken.add(ti)
                got = True
                break
        if not got:
            reason = "not refined" if t.candidates else "no match"
            gaps.append(TieGap(t.pair, t.area, (float(t.xy_mm[0]), float(t.xy_mm[1])), reason))
    return chosen, gaps
