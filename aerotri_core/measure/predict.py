"""Predict a point measured on one photo onto the other photos, then refine it there (for the comparator).

A person clicks a control point on one scan; the comparator shows where it lies on the other
photos and measures it there:

* **from the orientation** (a solution: a run folder, or a ``RunFolder`` in memory, read by
  ``results.run_folder`` in the solve's own frame with its solved cameras): the ray of the click
  (``imaging.photo.PhotoGeometry``, the project's corrections) cut with the terrain — a DEM in
  any CRS (``imaging.surface.DemSurface``) or a constant ``height_m`` (default: the strip's
  ``ground_height_m``), by the secant method along the ray — and the ground point projected into
  every other photo by the same chain;
* **from the tie-point geometry** (no solution yet): an affine scan px → scan px fitted to the
  ``k`` common points of the image-point table nearest to the click (at least 3), transferred
  photo by photo: each target from the photo, among the clicked one and those already matched,
  that shares the most points with it (a photo two models away shares only the few triple points
  with the clicked one, often off to one side: an affine through three of them, extrapolated over
  relief, missed by 111 px on a 300 µm scan, where through the neighbour's match it is within a
  pixel — the operator's chain, photo to next photo);
* **refined** by correlation: the patch around the click is matched into each photo — NCC in a
  window of ± ``search_px`` around the prediction on a patch resampled into the clicked photo's
  geometry, then least-squares matching (Grün 1985, ``correlate.lsm``).

``predict_point(PredictRequest) -> PredictResult``; nothing is written. Scans are read by
small windows only (``raster``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..imaging.surface import DemSurface
from ..project import CameraKind
from ..raster import open_raster, open_scan
from ..results.run_folder import RunFolder, read_run_folder
from .correlate import Window, lsm, ncc_search, warp_patch
from .matching_backend import get_backend
from .scans import existing_image_points, read_scan_project


@dataclass
class PredictRequest:
    """A point measured at ``xy_px`` (scan px) on ``photo``; where is it on ``targets``?

    :param solution_dir: a solved project's output folder (``photos.csv``, ``report.json``):
        predict from the orientation; None (and no ``solution``): from the tie points of the
        image-point table.
    :param solution: the same in memory (``results.run_folder.RunFolder``, e.g.
        ``run_folder_from_solution`` of what ``solve`` returned); takes precedence over ``solution_dir``.
    :param dem: a DEM raster in the project CRS for the ray's cut with the ground (orientation).
    :param height_m: the ground height without a DEM (default: the strip's ground_height_m).
    :param refine: refine each prediction by correlation (else predictions only).
    """

    project: str | Path
    photo: str
    xy_px: tuple[float, float]
    targets: list[str] | None = None
    solution_dir: str | Path | None = None
    dem: str | Path | None = None
    height_m: float | None = None
    k_nearest: int = 12
    refine: bool = True
    template_px: int = 31
    search_px: int = 20
    min_correlation: float = 0.7
    backend: str = "auto"
    solution: RunFolder | None = None


@dataclass
class Prediction:
    photo: str
    predicted_px: np.ndarray  # (2,)
    refined_px: np.ndarray | None  # (2,) None when not refined or the match failed
    correlation: float  # of the least-squares match (NaN: none)
    sigma_px: float  # its a-posteriori precision (the larger of x, y)
    method: str  # "orientation" | "ties"
    linear: np.ndarray = field(default_factory=lambda: np.eye(2))  # d px(photo) / d px(source)
    via: str | None = None  # from the tie points: the photo it was transferred from (clicked or matched)


@dataclass
class PredictResult:
    photo: str
    xy_px: np.ndarray
    predictions: list[Prediction]
    ground_enh: np.ndarray | None  # from the orientation: the ground point (project CRS)


# ---------------------------------------------------------------- from the orientation


class _Oriented:
    """The solved block's image chains (``results.run_folder``) and the terrain for a ray's cut."""

    def __init__(self, req: PredictRequest):
        from ..project import read_project

        self.project = read_project(req.project)
        if isinstance(req.solution, RunFolder):
            self.solution = req.solution
        else:
            assert req.solution_dir is not None  # predict() makes an _Oriented only with a solution
            self.solution = read_run_folder(Path(req.solution_dir), self.project)
        self.frame = self.solution.frame
        solved = [p for p in self.project.photos if p in self.solution.photos]
        self.geometry = self.solution.geometries(self.project, solved)
        self.height = req.height_m
        self.surface = DemSurface(req.dem, self.project.crs) if req.dem else None

    def ground(self, photo: str, xy_px: np.ndarray) -> np.ndarray:
        """The ground point (project CRS E, N, H) of a position on a photo: its ray cut with the DEM
        or the constant height (default: the strip's ``ground_height_m``)."""
        if photo not in self.geometry:
            raise InputError(f"photo {photo!r} has no orientation in the solution (photos.csv)")
        strip = next(s for s in self.project.strips if photo in s.photos)
        h0 = self.height if self.height is not None else strip.ground_height_m
        if self.surface is not None:
            height_of = self.surface.heights
        else:
            def height_of(e_m, n_m):
                return np.full(np.shape(e_m), h0)
        local = self.geometry[photo].local_on_surface(np.asarray(xy_px, float).reshape(1, 2), self.frame,
                                                      height_of, h0)
        if not np.isfinite(local).all():
            where = "leaves the DEM" if self.surface is not None else "does not meet the ground height"
            raise InputError(f"the ray of the point on photo {photo!r} {where}")
        return self.frame.crs_from_local(local)[0]

    def project_to(self, photo: str, enh: np.ndarray) -> np.ndarray | None:
        if photo not in self.geometry:
            return None
        px, ok = self.geometry[photo].measured_from_local(self.frame.local_from_crs(np.asarray(enh, float)[None]))
        return px[0] if ok[0] else None

    def close(self) -> None:
        if self.surface is not None:
            self.surface.close()


# ---------------------------------------------------------------- from the tie points


def _ties_affine(rows, source: str, target: str, xy: np.ndarray, k: int) -> np.ndarray | None:
    """3×2 affine source px → target px from the k common points nearest to xy (None: < 3)."""
    on_s = {r["point"]: (float(r["x"]), float(r["y"])) for r in rows if r["photo"] == source}
    on_t = {r["point"]: (float(r["x"]), float(r["y"])) for r in rows if r["photo"] == target}
    common = sorted(set(on_s) & set(on_t))
    if len(common) < 3:
        return None
    s = np.array([on_s[p] for p in common])
    t = np.array([on_t[p] for p in common])
    near = np.argsort(np.hypot(*(s - xy).T))[:max(k, 3)]
    a = np.column_stack([s[near], np.ones(len(near))])
    if np.linalg.matrix_rank(a) < 3:
        return None
    coef, *_ = np.linalg.lstsq(a, t[near], rcond=None)
    return coef


def _common_counts(rows) -> dict[str, dict[str, int]]:
    """photo → {other photo: how many points of the image-point table the two share}, in one pass."""
    on: dict[str, set[str]] = {}
    for r in rows:
        on.setdefault(r["point"], set()).add(r["photo"])
    out: dict[str, dict[str, int]] = {}
    for photos in on.values():
        for p in photos:
            row = out.setdefault(p, {})
            for q in photos:
                if q != p:
                    row[q] = row.get(q, 0) + 1
    return out


def _transfer_order(counts: dict[str, dict[str, int]], clicked: str, targets: list[str]) -> list[str]:
    """The targets in the order they can be reached: breadth first from the clicked photo over the
    photos sharing ≥ 3 points, each step to the best-connected one (then the rest, unreachable)."""
    order: list[str] = []
    reached = {clicked}
    left = [t for t in targets if t != clicked]

    def link(t: str) -> int:
        return max((counts.get(k, {}).get(t, 0) for k in reached), default=0)

    while left:
        best = max(left, key=link)
        if link(best) < 3:
            return order + left
        order.append(best)
        reached.add(best)
        left.remove(best)
    return order


def _best_source(counts: dict[str, dict[str, int]], known: dict[str, tuple[np.ndarray, np.ndarray]],
                 target: str) -> str | None:
    """The photo among ``known`` (clicked or matched) sharing the most points with ``target`` (≥ 3)."""
    shared = counts.get(target, {})
    best = max(known, key=lambda k: shared.get(k, 0))
    return best if shared.get(best, 0) >= 3 else None


# ---------------------------------------------------------------- refinement


def refine_on(source_reader, target_reader, xy_src: np.ndarray, predicted: np.ndarray, linear: np.ndarray,
              template_px: int = 31, search_px: int = 20, min_correlation: float = 0.7, backend=None):
    """Match the patch around ``xy_src`` on the source scan into the target scan near ``predicted``.

    :param linear: d px(target) / d px(source), the local geometry between the scans.
    :returns: (refined (2,) or None, correlation, sigma px).
    """
    backend = backend or get_backend("auto")
    n = int(template_px) | 1
    r = n // 2 + 2
    c0, r0 = int(math.floor(xy_src[0])) - r, int(math.floor(xy_src[1])) - r
    data, valid = source_reader.read(c0, r0, 2 * r + 1, 2 * r + 1)
    if not valid.all():
        return None, math.nan, math.nan
    tpl = warp_patch(Window(data.astype(float).mean(axis=0), c0, r0), np.asarray(xy_src, float), np.eye(2), (n, n))
    if not np.isfinite(tpl).all() or float(tpl.std()) < 1.0:
        return None, math.nan, math.nan
    m = n + 2 * int(search_px)
    reach = int(math.ceil((m / 2.0 + 3) * np.abs(linear).sum(axis=1).max())) + 3
    wc0, wr0 = int(math.floor(predicted[0])) - reach, int(math.floor(predicted[1])) - reach
    wdata, wvalid = target_reader.read(wc0, wr0, 2 * reach + 1, 2 * reach + 1)
    win = Window(wdata.astype(float).mean(axis=0), wc0, wr0, wvalid)
    search = warp_patch(win, np.asarray(predicted, float), linear, (m, m))
    if not np.isfinite(search).all():
        search = np.where(np.isfinite(search), search, np.nanmean(search) if np.isfinite(search).any() else 0.0)
    found = ncc_search(backend, Window(search, 0, 0), tpl)
    if found is None:
        return None, math.nan, math.nan
    start = np.asarray(predicted, float) + linear @ np.array([found.x - m / 2.0, found.y - m / 2.0])
    res = lsm(tpl, Window(win.data, wc0, wr0), np.column_stack([linear, start]), affine=True, max_shift_px=3.0)
    if res is None or not res.converged or res.correlation < min_correlation:
        return None, (res.correlation if res is not None else math.nan), math.nan
    return np.array([res.x, res.y]), res.correlation, max(res.sigma_xy_px)


def predict_point(request: PredictRequest) -> PredictResult:
    """Predict (and refine) the point ``request.xy_px`` of ``request.photo`` on the other photos."""
    req = request
    scans = read_scan_project(req.project)
    if req.photo not in scans.photo_camera:
        raise InputError(f"photo {req.photo!r} is not in the project's strips")
    if scans.camera_of(req.photo).kind == CameraKind.PHOTO_MM:
        raise InputError(f"photo {req.photo!r}: no scans to measure on (camera in mm)")
    targets = req.targets or [p for p in scans.photos if p != req.photo]
    xy = np.asarray(req.xy_px, float)
    backend = get_backend(req.backend)
    oriented = _Oriented(req) if (req.solution_dir is not None or req.solution is not None) else None
    rows = None if oriented is not None else existing_image_points(scans.image_points_path).rows
    preds: list[Prediction] = []
    ground = None
    try:
        if oriented is not None:
            ground = oriented.ground(req.photo, xy)
        src_reader = open_scan(scans.image_path(req.photo), f"scan of photo {req.photo}") if req.refine else None
        # from the tie points: photos matched so far → (position px, d px(photo) / d px(clicked))
        known: dict[str, tuple[np.ndarray, np.ndarray]] = {req.photo: (xy, np.eye(2))}
        counts = _common_counts(rows) if oriented is None else {}
        for t in (targets if oriented is not None else _transfer_order(counts, req.photo, targets)):
            via = None
            if oriented is not None:
                p = oriented.project_to(t, ground)
                if p is None:
                    continue
                # the local geometry: transfer two nearby positions
                jac = []
                for d in ((5.0, 0.0), (0.0, 5.0)):
                    q = oriented.project_to(t, oriented.ground(req.photo, xy + d))
                    jac.append((q - p) / 5.0 if q is not None else np.array(d) / 5.0)
                linear = np.column_stack(jac)
                method = "orientation"
            else:
                via = _best_source(counts, known, t)
                if via is None:
                    continue
                at, lin_via = known[via]
                aff = _ties_affine(rows, via, t, at, req.k_nearest)
                if aff is None:
                    continue
                p = np.array([at[0], at[1], 1.0]) @ aff
                linear = aff[:2].T @ lin_via
                method = "ties"
            with open_raster(scans.image_path(t), f"scan of photo {t}") as tr:
                size = (tr.width, tr.height)
                if not (0 <= p[0] <= size[0] and 0 <= p[1] <= size[1]):
                    continue
                refined, corr, sig = (None, math.nan, math.nan)
                if req.refine:
                    refined, corr, sig = refine_on(src_reader, tr, xy, p, linear, req.template_px, req.search_px,
                                                   req.min_correlation, backend)
            preds.append(Prediction(t, p, refined, float(corr), float(sig), method, linear, via))
            if method == "ties" and refined is not None:
                known[t] = (np.asarray(refined, float), linear)
        if src_reader is not None:
            src_reader.close()
    finally:
        if oriented is not None:
            oriented.close()
    return PredictResult(req.photo, xy, preds, ground)
