"""Steps 3–7 of the paper as one stage: strips formed (relative orientation, model
coordinates, cantilever assembly), absolutely oriented, and adjusted by polynomials."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..bundle.initial import refine_resection
from ..elassal import absolute, polynomial
from ..elassal.cantilever import PhotoObs, StripObs, StripSolution, assemble_strips, split_at_gaps
from ..errors import InputError, SolutionError
from ..geometry import rotation
from ..geometry.frames import LocalFrame
from ..imaging.refine import Refined
from ..project import Project
from ..records import AbsoluteSummary, Adjustment, ControlLocal, Ground, StripOrientation
from .control import has_partial_control, local_control
from .progress import Progress

SIGMA0_ALARM = 20.0  # control residuals this many sigmas off: the data are inconsistent, say so loudly
FIXED_SIGMA_M = 1e-4  # the weight of fixed control (sigma 0; only the bundle eliminates it) in the strip method


def strip_method(project: Project, refined: Refined, frame: LocalFrame, control: ControlLocal, prog: Progress
                 ) -> tuple[list[StripSolution], Ground, AbsoluteSummary, ControlLocal, Adjustment]:
    """Steps 3–7 of the paper: strips formed and assembled, absolutely oriented, adjusted.

    Returns (strips, ground, absolute-orientation summary, control, adjustment). Warnings
    go into ``project.warnings`` (the pipeline's own copy of the project).
    """
    prog.stage("relative_orientation")
    strips = form_strips(project, refined, prog)
    prog.stage("absolute_orientation")
    ground, ao = orient_strips(project, strips, _weighted(control))
    if has_partial_control(project):  # XY- and Z-only control placed at its solved position
        control = local_control(project, frame, ground)
        ground, ao = orient_strips(project, strips, _weighted(control))
    project.warnings[:0] = control_alarms(ao)
    stats = Adjustment(sigma0=ao.sigma0, redundancy=ao.redundancy, iterations=ao.iterations)
    if project.method == "strip" and project.options.polynomial_degree != 0:  # step 7
        prog.stage("polynomial_adjustment")
        before = check_rms_per_strip(strips, ground, control)
        ground, poly = polynomial.adjust_ground(ground, strips, ground.transforms, _weighted(control),
                                                project.options.polynomial_degree)
        after = check_rms_per_strip(strips, ground, control)
        for entry in poly.per_strip:
            entry["check_rms_before_m"] = before.get(entry["strip"])
            entry["check_rms_after_m"] = after.get(entry["strip"])
        project.warnings += poly.warnings
        ground = resect_stations(project, refined, ground)
        stats = Adjustment(sigma0=poly.sigma0, redundancy=poly.redundancy, iterations=stats.iterations,
                           sigma0_source="polynomial strip/block adjustment (weighted control and tie residuals)",
                           polynomial=polynomial.report(poly))
    return strips, ground, ao, control, stats


def _weighted(control: ControlLocal) -> ControlLocal:
    """Fixed control (sigma 0) as very precise weighted control: the strip method weights all."""
    if not (control.sigma == 0).any():
        return control
    return dataclasses.replace(control, sigma=np.where(control.sigma == 0, FIXED_SIGMA_M, control.sigma))


def photo_observations(project: Project, refined: Refined, photos: list[str]) -> list[PhotoObs]:
    ip = project.image_points
    out = []
    for p in photos:
        rows = ip.rows_of(p)
        order = np.argsort(ip.point[rows], kind="stable")
        rows = rows[order]
        out.append(PhotoObs(p, project.camera_of(p).focal_length_mm, ip.point[rows], refined.xy_mm[rows]))
    return out


def form_strips(project: Project, refined: Refined, prog: Progress) -> list[StripSolution]:
    """Steps 3–5 for every strip: relative orientation, model coordinates, assembly (all strips together).

    A strip with a model that shares no point with the one before is formed in sections
    (``cantilever.split_at_gaps``, a warning each), oriented absolutely one by one."""
    todo: list[StripObs] = []
    height_error = None
    for s in project.strips:
        height = s.flying_height_m - s.ground_height_m
        if height <= 0:  # raised after the strips before it are formed, as strip by strip
            height_error = InputError(f"strip {s.name!r}: flying_height_m must be above ground_height_m")
            break
        todo.append(StripObs(s.name, photo_observations(project, refined, s.photos), height))
    todo, notes = split_at_gaps(todo)
    project.warnings += notes
    strips = assemble_strips(todo, cancel=prog.cancel_cb, progress=prog.report)
    if height_error is not None:
        raise height_error
    return strips


@dataclass
class PlacedPoints:
    """The points of the strips oriented so far, in the local frame: per point the sum and the
    number of its strips' determinations (their mean is its position, and a tie for the others)."""

    ids: np.ndarray  # (U,) every point of every strip, sorted
    sum_xyz: np.ndarray  # (U, 3) m
    count: np.ndarray  # (U,) strips oriented so far that have the point

    @classmethod
    def of(cls, strips: list[StripSolution]) -> PlacedPoints:
        ids = np.unique(np.concatenate([st.point_ids for st in strips])) if strips else np.zeros(0, dtype=str)
        return cls(ids, np.zeros((len(ids), 3)), np.zeros(len(ids), dtype=int))

    def codes(self, point_ids: np.ndarray) -> np.ndarray:
        return np.searchsorted(self.ids, point_ids)

    def add(self, codes: np.ndarray, xyz: np.ndarray) -> None:
        """One strip's points (each once) placed at ``xyz``."""
        self.sum_xyz[codes] += xyz
        self.count[codes] += 1

    def mean(self, codes: np.ndarray) -> np.ndarray:
        return self.sum_xyz[codes] / self.count[codes][:, None]


def orient_strips(project: Project, strips: list[StripSolution], control: ControlLocal
                  ) -> tuple[Ground, AbsoluteSummary]:
    """Absolute orientation of every strip; strips short of control are tied to oriented neighbours."""
    placed = PlacedPoints.of(strips)
    codes = [placed.codes(st.point_ids) for st in strips]
    cidx = control.index()
    control_of = np.array([cidx.get(p, -1) for p in placed.ids.tolist()], dtype=int)  # (U,) row in control, or −1
    is_control = control_of >= 0
    is_control[is_control] = control.used[control_of[is_control]]
    per_strip: dict[str, StripOrientation] = {}
    transforms: dict[str, absolute.Similarity] = {}
    pending = list(range(len(strips)))
    while pending:
        progress_made = False
        for i in list(pending):
            st, code = strips[i], codes[i]
            ctrl = is_control[code]
            tie = ~ctrl & (placed.count[code] > 0)  # a tie point with a strip already oriented
            sel = np.flatnonzero(ctrl | tie)
            ctrl, tie = ctrl[sel], tie[sel]
            ground_xyz = np.empty((len(sel), 3))
            sigma = np.empty((len(sel), 3))
            k = control_of[code[sel[ctrl]]]
            ground_xyz[ctrl], sigma[ctrl] = control.xyz[k], control.sigma[k]
            ground_xyz[tie], sigma[tie] = placed.mean(code[sel[tie]]), 0.05
            label = f"strip {st.name!r}"
            try:
                if not len(sel):
                    raise SolutionError(f"{label}: no control point is measured in this strip")
                ao = absolute.orient(st.points[sel], ground_xyz, sigma, label=label)
            except SolutionError:
                if len(pending) == 1 and not progress_made:
                    raise
                continue
            transforms[st.name] = ao.transform
            placed.add(code, ao.transform.apply(st.points))
            w = 1.0 / np.where(np.isfinite(ao.residual_m), sigma, np.inf) ** 2
            vpv = float(np.nansum(w * np.nan_to_num(ao.residual_m) ** 2))
            per_strip[st.name] = StripOrientation(
                strip=st.name, n_points=ao.n_points, n_observations=ao.n_observations,
                tie_points_used=int(tie.sum()),
                mse_m=ao.mse_m, scale=ao.transform.scale,
                omega_deg=math.degrees(ao.transform.angles_rad[0]),
                phi_deg=math.degrees(ao.transform.angles_rad[1]),
                kappa_deg=math.degrees(ao.transform.angles_rad[2]),
                shift_m=ao.transform.shift.tolist(), iterations=ao.transform.iterations,
                vpv=vpv, redundancy=ao.n_observations - 7,
            )
            pending.remove(i)
            progress_made = True
        if pending and not progress_made:
            names = ", ".join(strips[i].name for i in pending)
            raise SolutionError(f"strip(s) {names}: too little control and no tie points to oriented strips")
    ground = merge_strips(strips, transforms, placed)
    ground.transforms = transforms
    vpv = sum(s.vpv for s in per_strip.values())
    red = sum(s.redundancy for s in per_strip.values())
    summary = AbsoluteSummary(
        per_strip=list(per_strip.values()),
        mse_m=_combined_mse(per_strip),
        sigma0=math.sqrt(vpv / red) if red > 0 else float("nan"),
        redundancy=red,
        iterations=max(s.iterations for s in per_strip.values()),
    )
    return ground, summary


def control_alarms(ao: AbsoluteSummary) -> list[str]:
    """Warnings for strips whose control residuals are far beyond their standard deviations."""
    out = []
    for s in ao.per_strip:
        ratio = math.sqrt(s.vpv / s.redundancy) if s.redundancy > 0 else 0.0
        if ratio > SIGMA0_ALARM:
            out.append(
                f"strip {s.strip!r}: the control residuals after absolute orientation are {ratio:.0f} times their "
                f"standard deviations (m.s.e. {s.mse_m:.2f} m): a wrong focal length, mixed-up control ids, "
                "a wrong CRS or a blunder in the control"
            )
    return out


def _combined_mse(per_strip: dict[str, StripOrientation]) -> float:
    if len(per_strip) == 1:
        return next(iter(per_strip.values())).mse_m
    num = sum(s.mse_m ** 2 * (s.n_observations - 7) for s in per_strip.values() if s.n_observations > 7)
    den = sum(s.n_observations - 7 for s in per_strip.values())
    return math.sqrt(num / den) if den > 0 else float("nan")


def merge_strips(strips: list[StripSolution], transforms: dict[str, absolute.Similarity],
                 placed: PlacedPoints) -> Ground:
    """The oriented strips as one Ground: cameras strip after strip, each point the mean of its strips'.

    A photo in two sections of a strip (the first photo of a later section) keeps its place and
    orientation from the first; its strip is the strip's name."""
    photo_ids: list[str] = []
    photo_strip: list[str] = []
    centres, rots = [], []
    n_photos = np.zeros(len(placed.ids), dtype=int)
    for st in strips:
        tr = transforms[st.name]
        new = [k for k, p in enumerate(st.photos) if not (st.section_of and k == 0 and p in photo_ids)]
        photo_ids += [st.photos[k] for k in new]
        photo_strip += [st.section_of or st.name] * len(new)
        centres.append(tr.apply(st.centres[new]))
        rots.append(st.rotations[new] @ tr.a)  # R_image_from_local = R_image_from_strip · A (Similarity.rotate)
        np.add.at(n_photos, placed.codes(st.point_ids), st.n_photos)
    codes = np.flatnonzero(placed.count > 0)
    return Ground(photo_ids, photo_strip, np.vstack(centres), np.vstack(rots), placed.ids[codes], placed.mean(codes),
                  n_photos[codes])


def check_rms_per_strip(strips: list[StripSolution], ground: Ground, control: ControlLocal) -> dict[str, dict]:
    """RMS of given − computed (local frame) of the check points of each strip, E, N, H and n."""
    gidx = {p: i for i, p in enumerate(ground.point_ids.tolist())}
    checks = {p: control.xyz[k] for k, p in enumerate(control.ids.tolist()) if not control.used[k]}
    out = {}
    for st in strips:
        ids = [p for p in st.point_ids.tolist() if p in checks and p in gidx]
        if not ids:
            continue
        d = np.array([checks[p] - ground.points[gidx[p]] for p in ids])
        rms = np.sqrt(np.mean(d**2, axis=0))
        out[st.name] = {"n": len(ids), "E": float(rms[0]), "N": float(rms[1]), "H": float(rms[2])}
    return out


def resect_stations(project: Project, refined: Refined, ground: Ground) -> Ground:
    """Exterior orientation of every photo by space resection on the adjusted points.

    The polynomial corrects the points; the cameras' positions and attitudes are then the
    ones that fit those points (weighted least squares on the collinearity equations,
    started from the absolute orientation's stations).
    """
    ip = project.image_points
    pidx = {p: i for i, p in enumerate(ground.photo_ids)}
    qidx = {p: i for i, p in enumerate(ground.point_ids.tolist())}
    rows = np.array([i for i in range(len(ip.photo)) if ip.photo[i] in pidx and ip.point[i] in qidx], dtype=int)
    obs_p = np.array([pidx[p] for p in ip.photo[rows]], dtype=int)
    xyz = ground.points[[qidx[p] for p in ip.point[rows]]]
    f = np.array([project.camera_of(p).focal_length_mm for p in ground.photo_ids])
    angles = rotation.angles(ground.rotations)
    c, ang, ok = refine_resection(obs_p, xyz, refined.xy_mm[rows], refined.sigma_mm[rows], f,
                                  ground.centres.copy(), angles.copy(), 30)
    ok &= np.isfinite(c).all(axis=1) & np.isfinite(ang).all(axis=1)
    ok &= np.bincount(obs_p, minlength=len(f)) >= 3
    centres = np.where(ok[:, None], c, ground.centres)
    rotations = np.where(ok[:, None, None], rotation.matrix(*np.where(ok[:, None], ang, angles).T), ground.rotations)
    for j in np.flatnonzero(~ok):
        project.warnings.append(f"photo {ground.photo_ids[j]!r}: resection on the adjusted points failed; "
                                "its orientation is the absolute orientation's")
    ground.centres, ground.rotations = centres, rotations
    return ground
