"""The bundle problem every solver of the comparison gets, and the one cost they are judged by.

``prepare`` runs the pipeline's own stages up to the bundle's start values (read, refine,
frames, ``pipeline.strip_method``, ``bundle_link.problem_from`` / ``start_from``) as
``pipeline.run(method="bundle")`` does, so the problem and the start are the ones the
pipeline hands to ``bundle.adjust`` (the benchmark checks: the pipeline's bundle cost and
aerotri's cost on the prepared problem agree).

Two problems are solved on the same observations and start values:

- **weighted** (W): our bundle as the pipeline runs it: whitened image residuals
  (observed − computed) / sigma and weighted control (given − X) / sigma_control.
  aerotri, scipy least_squares (finite differences; and with our analytic Jacobian).
- **fixed control** (F): the image residuals only, the control points held at their given
  coordinates (COLMAP's bundle adjustment has no weighted ground control; constant points
  fix the datum). pycolmap holds them constant; aerotri gets them with sigma 1e-6 m, which
  changes the image cost by far less than 1e-6 relative (checked: the cost is evaluated with
  the control points put back exactly on their given coordinates).

Both costs are half the sum of squared whitened residuals, evaluated here by one function
(``cost``) on each solver's final parameters, with ``bundle.collinearity``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from aerotri_core.bundle.solver import BundleProblem, BundleStart, collinearity

FIXED_CONTROL_SIGMA_M = 1e-6


def prepare(project_path) -> tuple[BundleProblem, BundleStart, dict]:
    """The problem and start values ``pipeline.run(method="bundle")`` gives ``bundle.adjust``."""
    from aerotri_core import pipeline
    from aerotri_core.bundle.link import problem_from, start_from
    from aerotri_core.geometry.frames import LocalFrame, project_origin
    from aerotri_core.imaging.refine import refine
    from aerotri_core.project import read_project

    project = read_project(project_path, "bundle")
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    control = pipeline.local_control(project, frame, None)
    prog = pipeline.Progress(None, None)
    from aerotri_core.errors import SolutionError

    try:
        if hasattr(pipeline, "strip_method"):  # the pipeline's own steps 3-7 (method bundle: no polynomial)
            _, ground, _, control, _ = pipeline.strip_method(project, refined, frame, control, prog)
        else:  # older core: the same steps inline
            strips = pipeline.form_strips(project, refined, prog)
            ground, _ = pipeline.orient_strips(project, strips, control)
            control = pipeline.local_control(project, frame, ground)
            ground, _ = pipeline.orient_strips(project, strips, control)
    except SolutionError:  # the pipeline's fall-back: the bundle from resection and intersection
        ground = None
        if pipeline.has_partial_control(project):  # its first solve completes the partial control; the second counts
            from aerotri_core.bundle import link

            if hasattr(link, "solve_bundle"):
                first_prob, _, first = link.solve_bundle(project, refined, control, None, frame, prog, statistics=False)
                ground = link.bundle_ground(project, first_prob, first)
            else:  # an older core: the first solve with its statistics
                ground, _, _ = link.run_bundle(project, refined, control, None, frame, prog)
            control = pipeline.local_control(project, frame, ground)
    prob, _rows = problem_from(project, refined, control, frame)
    start = start_from(prob, ground, project)
    cam = project.camera_of(prob.photo_ids[0])
    meta = {"pixel_size_mm": getattr(cam, "pixel_size_mm", None), "image_size_px": getattr(cam, "image_size_px", None)}
    for k, v in list(meta.items()):
        if v is not None and not isinstance(v, (int, float)):
            meta[k] = [float(x) for x in v]
    return prob, start, meta


def truth_start(project_path, prob: BundleProblem, fallback: BundleStart) -> BundleStart:
    """The simulation's truth (truth_photos.csv, truth_points.csv beside the project) in the
    bundle's local frame, as start values; ``fallback``'s where the truth lacks a photo or point."""
    import csv

    from aerotri_core.geometry.frames import LocalFrame, project_origin
    from aerotri_core.project import read_project

    project = read_project(project_path, "bundle")
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    base = Path(project_path).parent

    def rows(name):
        with open(base / name, newline="") as fh:
            return {r["photo" if "photo" in r else "point"]: r for r in csv.DictReader(fh)}

    photos, points = rows("truth_photos.csv"), rows("truth_points.csv")
    c, ang, x = fallback.photo_xyz_m.copy(), fallback.photo_angles_rad.copy(), fallback.points_m.copy()
    ip = [i for i, p in enumerate(prob.photo_ids) if p in photos]
    if ip:
        enh = np.array([[float(photos[prob.photo_ids[i]][k]) for k in ("E", "N", "H")] for i in ip])
        c[ip] = frame.local_from_crs(enh)
        ang[ip] = np.radians([[float(photos[prob.photo_ids[i]][k]) for k in ("omega_deg", "phi_deg", "kappa_deg")]
                              for i in ip])
    jp = [j for j, q in enumerate(prob.point_ids) if q in points]
    if jp:
        x[jp] = frame.local_from_crs(np.array([[float(points[prob.point_ids[j]][k]) for k in ("E", "N", "H")]
                                               for j in jp]))
    return BundleStart(c, ang, x)


_ARRAYS = ("focal_mm", "obs_photo", "obs_point", "obs_xy_mm", "obs_sigma_mm", "obs_group", "ctrl_point",
           "ctrl_xyz_m", "ctrl_sigma_m")


def save(path: Path, prob: BundleProblem, start: BundleStart, meta: dict) -> None:
    if prob.gnss_photo is not None and len(prob.gnss_photo) or prob.imu_photo is not None and len(prob.imu_photo):
        raise ValueError("bench: GNSS/IMU observations are not part of the comparison")
    arrays = {k: np.asarray(getattr(prob, k)) for k in _ARRAYS}
    np.savez(path, photo_ids=np.array(prob.photo_ids), point_ids=np.array(prob.point_ids),
             group_names=np.array(prob.group_names), start_c=start.photo_xyz_m, start_ang=start.photo_angles_rad,
             start_x=start.points_m, meta=np.array(repr(meta)), **arrays)


def load(path: Path) -> tuple[BundleProblem, BundleStart, dict]:
    z = np.load(path, allow_pickle=False)
    prob = BundleProblem(photo_ids=z["photo_ids"].tolist(), point_ids=z["point_ids"].tolist(),
                         group_names=z["group_names"].tolist(), **{k: z[k] for k in _ARRAYS})
    start = BundleStart(z["start_c"].copy(), z["start_ang"].copy(), z["start_x"].copy())
    import ast

    return prob.checked(), start, ast.literal_eval(str(z["meta"]))


def fixed_control(prob: BundleProblem, sigma_m: float = FIXED_CONTROL_SIGMA_M) -> BundleProblem:
    """Problem F for aerotri: the control points held (nearly) fixed by a tiny sigma."""
    return dataclasses.replace(prob, ctrl_sigma_m=np.full_like(np.asarray(prob.ctrl_sigma_m, float), sigma_m))


# ------------------------------------------------------------------ residuals, cost, Jacobian


class Layout:
    """Parameters as one vector: per photo (X, Y, Z, omega, phi, kappa), then the free points' X, Y, Z.

    ``fixed_control=True`` (problem F): the control points are not parameters; they sit at
    their given coordinates and only the image residuals count.
    """

    def __init__(self, prob: BundleProblem, fixed_control: bool = False):
        self.prob, self.fixed = prob, fixed_control
        self.n_p, self.n_n = prob.n_photos, prob.n_points
        cp = np.asarray(prob.ctrl_point, int)
        self.given = np.isfinite(prob.ctrl_xyz_m)
        if fixed_control and not self.given.all():
            raise ValueError("bench: problem F needs full (XYZ) control")
        free = np.ones(self.n_n, bool)
        if fixed_control:
            free[cp] = False
        self.free = np.flatnonzero(free)
        self.col_of_point = np.full(self.n_n, -1)
        self.col_of_point[self.free] = 6 * self.n_p + 3 * np.arange(self.free.size)
        self.n = 6 * self.n_p + 3 * self.free.size
        self.ph, self.pt = np.asarray(prob.obs_photo, int), np.asarray(prob.obs_point, int)
        self.sig = np.asarray(prob.obs_sigma_mm, float)
        self.cp = cp
        kk, cc = np.nonzero(self.given) if not fixed_control else (np.zeros(0, int), np.zeros(0, int))
        self.ctrl_k, self.ctrl_c = kk, cc
        self.m = 2 * len(self.ph) + len(kk)

    def pack(self, c: np.ndarray, ang: np.ndarray, x: np.ndarray) -> np.ndarray:
        return np.concatenate([np.hstack([c, ang]).ravel(), x[self.free].ravel()])

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ph = z[: 6 * self.n_p].reshape(self.n_p, 6)
        x = np.zeros((self.n_n, 3))
        if self.fixed:
            x[self.cp] = self.prob.ctrl_xyz_m
        x[self.free] = z[6 * self.n_p:].reshape(-1, 3)
        return ph[:, :3].copy(), ph[:, 3:].copy(), x

    def residuals(self, z: np.ndarray) -> np.ndarray:
        c, ang, x = self.unpack(z)
        return self.residuals_of(c, ang, x)

    def residuals_of(self, c, ang, x) -> np.ndarray:
        p = self.prob
        xy, _, _, _ = collinearity(p.focal_mm, c, ang, x, self.ph, self.pt, jacobian=False)
        r_img = ((p.obs_xy_mm - xy) / self.sig).ravel()
        k, cc = self.ctrl_k, self.ctrl_c
        r_ctrl = (p.ctrl_xyz_m[k, cc] - x[self.cp[k], cc]) / p.ctrl_sigma_m[k, cc]
        return np.concatenate([r_img, r_ctrl])

    def cost(self, c, ang, x) -> float:
        """Half the sum of squared whitened residuals; problem F: control points put on their given XYZ."""
        if self.fixed:
            x = x.copy()
            x[self.cp] = self.prob.ctrl_xyz_m
        r = self.residuals_of(c, ang, x)
        return 0.5 * float(r @ r)

    def _pattern(self):
        mo = len(self.ph)
        rows_i = np.repeat(np.arange(2 * mo).reshape(mo, 2), 6, axis=1).reshape(mo, 2, 6)
        cols_c = (6 * self.ph)[:, None, None] + np.arange(6)[None, None, :] + 0 * rows_i
        pcol = self.col_of_point[self.pt]
        rows_p = np.repeat(np.arange(2 * mo).reshape(mo, 2), 3, axis=1).reshape(mo, 2, 3)
        cols_p = pcol[:, None, None] + np.arange(3)[None, None, :] + 0 * rows_p
        keep_p = np.broadcast_to((pcol >= 0)[:, None, None], rows_p.shape)
        k, cc = self.ctrl_k, self.ctrl_c
        rows_k = 2 * mo + np.arange(len(k))
        cols_k = self.col_of_point[self.cp[k]] + cc
        return rows_i, cols_c, rows_p, cols_p, keep_p, rows_k, cols_k

    def sparsity(self) -> sp.csr_matrix:
        rows_i, cols_c, rows_p, cols_p, keep_p, rows_k, cols_k = self._pattern()
        r = np.concatenate([rows_i.ravel(), rows_p[keep_p], rows_k])
        cix = np.concatenate([cols_c.ravel(), cols_p[keep_p], cols_k])
        return sp.csr_matrix((np.ones(r.size, np.int8), (r, cix)), shape=(self.m, self.n))

    def jacobian(self, z: np.ndarray) -> sp.csr_matrix:
        """The analytic Jacobian of ``residuals`` (from ``bundle.collinearity``), sparse."""
        p = self.prob
        c, ang, x = self.unpack(z)
        _, _, jc, jp = collinearity(p.focal_mm, c, ang, x, self.ph, self.pt)
        jc = -jc / self.sig[:, :, None]
        jp = -jp / self.sig[:, :, None]
        rows_i, cols_c, rows_p, cols_p, keep_p, rows_k, cols_k = self._pattern()
        k, cc = self.ctrl_k, self.ctrl_c
        vals_k = -1.0 / p.ctrl_sigma_m[k, cc]
        r = np.concatenate([rows_i.ravel(), rows_p[keep_p], rows_k])
        cix = np.concatenate([cols_c.ravel(), cols_p[keep_p], cols_k])
        v = np.concatenate([jc.ravel(), jp[keep_p], vals_k])
        return sp.csr_matrix((v, (r, cix)), shape=(self.m, self.n))


def fixed_start(prob: BundleProblem, start: BundleStart) -> BundleStart:
    """Problem F's start: the same start values, the control points on their given coordinates."""
    x = np.array(start.points_m, float)
    x[np.asarray(prob.ctrl_point, int)] = prob.ctrl_xyz_m
    return BundleStart(np.array(start.photo_xyz_m, float), np.array(start.photo_angles_rad, float), x)
