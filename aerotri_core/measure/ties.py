"""Automatic tie points: ``match_tie_points(TieRequest) -> TieResult``.

The driver reads as its steps (each a module of its own):

1. **pairs** (``tie_pairs``): the photos' overviews in their own mm, the pairs within and across
   strips, matched on the overviews (SIFT with OpenCV, else area-based NCC), RANSAC on the
   epipolar geometry; each pair's plane transfer (a gross-error check) and its matched
   transformation (the start of the full-resolution matching, whatever the flight directions);
2. **tracks** (``tie_tracks``): the matches joined into one point per ground point;
3. **selection** (``tie_select``, pure): per model a grid of 3 × ⌈N/3⌉ von Gruber areas over its
   overlap, per neighbouring pair across strips ⌈N/3⌉ areas along its overlap; in each area the
   best track, **refined** at full resolution (``tie_refine``) and checked against the pairs'
   transfers;
4. **the table merge** (:func:`merge_table`): ids, and the image-point table rewritten atomically
   with the rows already there (control a person measured) and the new rows (``source`` =
   ``auto``); rows of an earlier run (``source`` = ``auto``) are replaced, except the image rows
   of automatic control (``measure control``: points with ``source = auto`` in the control table).

Every model below N points and every pair across strips below ⌈N/3⌉ is named in
``TieResult.warnings``, with the areas left empty and why (``TieResult.gaps``: no match, weak
texture — water, snow, forest —, or not refined).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import Cancelled, InputError
from ..project import CameraKind
from ..results.output import write_text_files
from .matching_backend import Backend, get_backend
from .scans import (
    ProjectScans,
    ScanProject,
    ScanSource,
    existing_fiducials,
    existing_image_points,
    format_half_extent_mm,
    photo_frame,
    read_scan_project,
    write_csv_text,
)
from .tie_pairs import FeatureCache, PairMatches, Photos, Transfer, fit_transfer, match_pair, pairs, transfer_consistent
from .tie_refine import PairGeometry, TiePoint, refine_track
from .tie_select import Target, TieGap, grid_shape, plan, select
from .tie_tracks import Track, tracks

AUTO = "auto"
MAX_PER_MODEL = 100  # the von Gruber grid is 3 × 34 at most: more points per model add little to a bundle
MIN_CROSS_MATCHES = 12  # a pair across strips with fewer overview matches does not overlap usefully
WEAK_TEXTURE = 0.25  # an empty area whose overview contrast is below 1/4 of the pair's median: weak texture
TEXTURE_FLOOR_DN = 2.0  # …or below 2 grey values (the quantisation and noise of a flat area)

__all__ = ["TieGap", "TiePoint", "TieRequest", "TieResult", "match_tie_points", "merge_table"]


@dataclass
class TieRequest:
    """What to match. ``per_model`` 6 … 100; ``overview_mm_per_px`` None: 1/1000 of the format, at
    least two scan pixels; ``template_px``: the side of the matching patch at full resolution;
    ``backend``: "auto", "cv2", "numpy" or a :class:`Backend`; ``scans``: where the scans come
    from (None: the project's ``[photos] images``)."""

    project: str | Path
    per_model: int = 6
    backend: str | Backend = "auto"
    overview_mm_per_px: float | None = None
    template_px: int = 25
    min_correlation: float = 0.7
    id_prefix: str = "T"
    out_table: str | Path | None = None
    write: bool = True
    scans: ScanSource | None = None
    progress: Callable[[float, str], None] | None = None
    cancel: Callable[[], bool] | None = None


@dataclass
class TieResult:
    points: list[TiePoint]
    per_model: dict[tuple[str, str], int]  # points on both photos of each model (and cross-strip pair)
    table_path: Path | None
    backend: str
    kept_rows: int  # rows of the table kept (measured by a person)
    pairs_matched: dict[tuple[str, str], int] = field(default_factory=dict)  # overview matches per pair
    cross_strip: dict[tuple[str, str], int] = field(default_factory=dict)  # points of each pair across strips
    gaps: list[TieGap] = field(default_factory=list)  # areas left without a point, and why
    warnings: list[str] = field(default_factory=list)  # models below N, pairs across strips below ⌈N/3⌉

    def rows(self) -> list[list]:
        return [[p, t.point, float(xy[0]), float(xy[1])] for t in self.points for p, xy in t.xy_px.items()]


# ---------------------------------------------------------------- checks and the photos


def _check(req: TieRequest) -> None:
    if not 6 <= req.per_model <= MAX_PER_MODEL:
        raise InputError(f"per_model must be from 6 (the six von Gruber areas) to {MAX_PER_MODEL}, "
                         f"got {req.per_model}")
    if req.template_px < 9:
        raise InputError(f"template_px must be at least 9, got {req.template_px}")
    if not 0 < req.min_correlation < 1:
        raise InputError(f"min_correlation must be between 0 and 1, got {req.min_correlation}")


def _photos(req: TieRequest, project: ScanProject) -> Photos:
    """The photos' frames (film: the IO of the fiducial table), overview pixel and marks to mask."""
    fids = existing_fiducials(project)
    frames = {p: photo_frame(project, p, fids) for p in project.photos}
    half = {p: format_half_extent_mm(project.camera_of(p)) for p in project.photos}
    px_mm = min(math.sqrt(abs(np.linalg.det(frames[p].linear_mm_per_px()))) for p in project.photos)
    # 1/1000 of the format: a 1000² overview (SIFT's sweet spot), never finer than 2 scan pixels
    s = req.overview_mm_per_px or max(2.0 * px_mm, 2.0 * max(max(h) for h in half.values()) / 1000.0)
    masks = {p: [np.asarray(v) for v in project.camera_of(p).fiducials_mm.values()]
             if project.camera_of(p).kind == CameraKind.FILM else [] for p in project.photos}
    return Photos(req.scans or ProjectScans(project), frames, half, s, masks)


def _transfer_consistent(tp: TiePoint, frames: dict, transfers: dict[tuple[str, str], Transfer]) -> bool:
    """Every pair of the point's observations with a pair transfer agrees with it within its tolerance."""
    return transfer_consistent(tp.xy_px, frames, transfers)


_fit_transfer = fit_transfer  # the tests' name for it


# ---------------------------------------------------------------- the steps


def _match_pairs(project: ScanProject, photos: Photos, backend: Backend, check: Callable[[], None],
                 progress: Callable[[float, str], None]) -> tuple[list[PairMatches], dict, list[tuple[str, str]]]:
    """Step 1: every pair matched on the overviews; (the matches kept, the counts, the pairs across
    strips that overlap)."""
    within, across = pairs(project)
    index = {p: i for s in project.strips for i, p in enumerate(s.photos)}
    cache = FeatureCache(backend, photos) if backend.has_features else None
    todo = sorted(within + across, key=lambda ab: (ab not in within, abs(index[ab[0]] - index[ab[1]])))
    matches: list[PairMatches] = []
    counts: dict[tuple[str, str], int] = {}
    affines: dict[tuple[str, str], np.ndarray] = {}
    for k, (a, b) in enumerate(todo):
        check()
        progress(0.5 * k / max(len(todo), 1), f"ties: matching {a}–{b} on overviews")
        m = match_pair(backend, photos, cache, a, b, (a, b) in within, affines)
        counts[(a, b)] = 0 if m is None else len(m.xy_a_mm)
        if m is not None and (len(m.xy_a_mm) >= MIN_CROSS_MATCHES or (a, b) in within):
            matches.append(m)
    cross = [(a, b) for a, b in across if counts.get((a, b), 0) >= MIN_CROSS_MATCHES]
    return matches, counts, cross


def _targets(project: ScanProject, all_tracks: list[Track], matches: list[PairMatches], cross: list[tuple[str, str]],
             per_model: int) -> tuple[list[Target], list[tuple[str, str]]]:
    """The von Gruber areas of every model, then of every pair across strips; and the models."""
    models = [(st.photos[i], st.photos[i + 1]) for st in project.strips for i in range(len(st.photos) - 1)]
    overlap = {(m.a, m.b): m.xy_a_mm for m in matches}
    out: list[Target] = []
    for pair in models:
        out += plan(pair, False, all_tracks, per_model, overlap.get(pair))
    for pair in cross:
        out += plan(pair, True, all_tracks, per_model, overlap.get(pair))
    return out, models


def _weak_texture(photos: Photos, gaps: list[TieGap]) -> None:
    """Tell the empty areas of weak texture (water, snow, forest) from the others: the overview's
    contrast (std) in the area against the median over its pair's areas."""
    by_pair: dict[tuple[str, str], list[tuple[TieGap, float]]] = {}
    for g in gaps:
        if g.reason != "no match":
            continue
        ov = photos.overview(g.pair[0])
        c, r = ov.pix_from_mm(np.array([g.xy_mm]))[0]
        half = max(4, int(round(0.05 * ov.data.shape[0])))  # an area: 1/10 of the overview across
        patch = ov.data[max(0, int(r) - half):int(r) + half, max(0, int(c) - half):int(c) + half]
        std = float(np.nanstd(patch)) if np.isfinite(patch).any() else 0.0
        by_pair.setdefault(g.pair, []).append((g, std))
    for pair, items in by_pair.items():
        ov = photos.overview(pair[0])
        typical = float(np.nanstd(ov.data)) if np.isfinite(ov.data).any() else 0.0
        for g, std in items:
            if std < max(TEXTURE_FLOOR_DN, WEAK_TEXTURE * typical):
                g.reason = "weak texture"


def _warnings(points: list[TiePoint], models, cross, per_model: int, gaps: list[TieGap]
              ) -> tuple[dict, dict, list[str]]:
    """The points of each model and pair across strips, and the warnings for those below N (⌈N/3⌉)."""
    counts = {(a, b): sum(1 for t in points if a in t.xy_px and b in t.xy_px) for a, b in models + cross}
    need_cross = grid_shape(per_model, True)[0]
    warnings = []
    for pair, n in counts.items():
        want = need_cross if pair in cross else per_model
        if n < want:
            empty = [g for g in gaps if g.pair == pair]
            where = "; ".join(f"area {g.area[0] + 1}.{g.area[1] + 1} at ({g.xy_mm[0]:.0f}, {g.xy_mm[1]:.0f}) mm: "
                              f"{g.reason}" for g in empty)
            what = "pair across strips" if pair in cross else "model"
            warnings.append(f"{what} {pair[0]}–{pair[1]}: {n} tie points, fewer than {want}"
                            + (f" ({where})" if where else ""))
    return counts, {p: counts[p] for p in cross}, warnings


def _automatic_control(project: ScanProject) -> set[str]:
    """Points of the control table that another automatic step made (``measure control``: control
    rows with ``source = auto``): their image rows are that step's, not this one's."""
    path = project.control_path
    if path is None or not path.is_file():
        return set()
    from ..project.tables import read_table

    t = read_table(path, ["point"], "control")
    return {r["point"] for r in t.rows if r.get("source", "") == AUTO}


def merge_table(project: ScanProject, req: TieRequest, points: list[TiePoint]) -> tuple[Path | None, int]:
    """Step 4: ids for the new points (``id_prefix`` + n, skipping ids in use) and the table written
    with every row kept that is not an earlier tie point of this step (``source = auto`` and not
    automatic control); (the table written or None, rows kept)."""
    out = Path(req.out_table) if req.out_table else None
    old = existing_image_points(out if out is not None and out.is_file() else project.image_points_path)
    other_step = _automatic_control(project)
    keep_rows = [r for r in old.rows if r.get("source", "") != AUTO or r["point"] in other_step]
    used = {r["point"] for r in keep_rows}
    n = 0
    for t in points:
        n += 1
        while f"{req.id_prefix}{n}" in used:
            n += 1
        t.point = f"{req.id_prefix}{n}"
    if not req.write:
        return None, len(keep_rows)
    target = out or project.image_points_path
    columns = list(old.columns) + (["source"] if "source" not in old.columns else [])
    rows: list[list] = [[r.get(c, "") for c in columns] for r in keep_rows]
    for t in points:
        for p, xy in t.xy_px.items():
            row = {"photo": p, "point": t.point, "x": float(xy[0]), "y": float(xy[1]), "source": AUTO}
            rows.append([row.get(c, "") for c in columns])
    write_text_files(target.parent, {target.name: write_csv_text(columns, rows)})
    return target, len(keep_rows)


# ---------------------------------------------------------------- the request


def match_tie_points(request: TieRequest) -> TieResult:
    """Find, refine and select tie points on the scans; add them to the image-point table.

    :raises InputError: no scans, no fiducial table (film), bad options; :raises Cancelled.
    """
    req = request
    _check(req)
    project = read_scan_project(req.project)
    backend = req.backend if isinstance(req.backend, Backend) else get_backend(req.backend)
    photos = _photos(req, project)
    progress = req.progress or (lambda f, m: None)

    def check() -> None:
        if req.cancel is not None and req.cancel():
            raise Cancelled("tie-point matching was cancelled")

    try:
        matches, counts, cross = _match_pairs(project, photos, backend, check, progress)
        transfers = {(m.a, m.b): tr for m in matches if (tr := fit_transfer(m.xy_a_mm, m.xy_b_mm)) is not None}
        all_tracks = tracks(matches, 1.0 * photos.s)  # one overview pixel: the same feature seen twice
        targets, models = _targets(project, all_tracks, matches, cross, req.per_model)
        geometry = PairGeometry(matches)
        done = {"n": 0}

        def refine(ti: int) -> TiePoint | None:
            check()
            done["n"] += 1
            progress(min(0.99, 0.5 + 0.5 * done["n"] / max(len(targets), 1)), "ties: refining at full resolution")
            tp = refine_track(photos, backend, geometry, all_tracks[ti], req.template_px, req.min_correlation)
            return tp if tp is not None and _transfer_consistent(tp, photos.frames, transfers) else None

        def mm_of(photo: str, xy_px: np.ndarray) -> np.ndarray:
            return photos.frames[photo].mm_from_px(np.asarray(xy_px, float)[None])[0]

        points, gaps = select(targets, refine, mm_of)
        _weak_texture(photos, gaps)
    finally:
        photos.close()
    per_model, cross_counts, warnings = _warnings(points, models, cross, req.per_model, gaps)
    table, kept = merge_table(project, req, points)
    result = TieResult(points, per_model, table, backend.name, kept, counts, cross_counts, gaps, warnings)
    progress(1.0, "ties: done")
    return result
