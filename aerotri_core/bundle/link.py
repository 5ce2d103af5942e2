"""From a project and its strip (or block) solution to the bundle adjustment, and back.

The bundle starts from the strip method's exterior orientation and points where those
exist; photos or points it did not place are started by resection and intersection
(``initial``). It observes the image coordinates as measured, through each photo's forward
image model (``imaging.forward``), weighted by their sigma in the measured units; the
refined coordinates give the start values. GNSS camera positions and IMU attitudes from the
photos file become weighted observations, and with ``[adjustment] level_prior_deg`` the photos
without an IMU attitude get the level prior (ω = φ = 0 with that σ: near-vertical photos).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError, SolutionError
from ..geometry import rotation
from ..imaging.forward import BlockImageModel, image_model
from ..imaging.refine import measurement_unit_mm
from ..records import Adjustment, Ground
from . import initial
from .calibration import camera_report
from .problem import BundleOptions, BundleProblem, BundleStart, CameraUnknowns
from .robust import adjust_robust
from .solver import adjust


def problem_from(project, refined, control, frame) -> tuple[BundleProblem, np.ndarray]:
    ip = project.image_points
    photos = project.photos
    in_block = np.isin(ip.photo, photos)
    pts, counts = np.unique(ip.point[in_block], return_counts=True)
    # points on two photos or more; a control point on one photo also counts (its ray and its
    # given coordinates are 2 + 3 observations for 3 unknowns)
    used_control = set(control.ids[control.used].tolist())
    multi = set(pts[counts >= 2].tolist()) | (set(pts[counts == 1].tolist()) & used_control)
    rows = np.flatnonzero(in_block & np.isin(ip.point, list(multi)))
    point_ids = sorted(multi)
    pidx = {p: i for i, p in enumerate(photos)}
    qidx = {p: i for i, p in enumerate(point_ids)}
    sigma = refined.sigma_mm[rows]
    # observation groups: one per distinct a-priori sigma (e.g. manual marks and matched points)
    levels = np.unique(np.round(sigma * 1e6).astype(np.int64))
    group = np.searchsorted(levels, np.round(sigma * 1e6).astype(np.int64))
    names = [f"image points (sigma {lv / 1000:.3g} um)" for lv in levels]
    cidx = control.index()
    ctrl = [(qidx[p], cidx[p]) for p in point_ids if p in cidx and control.used[cidx[p]]]
    ctrl_point = np.array([a for a, _ in ctrl], dtype=int)
    ctrl_rows = np.array([b for _, b in ctrl], dtype=int)
    prob = BundleProblem(
        photo_ids=list(photos), point_ids=point_ids,
        focal_mm=np.array([project.camera_of(p).focal_length_mm for p in photos]),
        obs_photo=np.array([pidx[p] for p in ip.photo[rows]], dtype=int),
        obs_point=np.array([qidx[p] for p in ip.point[rows]], dtype=int),
        obs_xy_mm=refined.xy_mm[rows], obs_sigma_mm=sigma, obs_group=group, group_names=names,
        ctrl_point=ctrl_point,
        ctrl_xyz_m=control.xyz[ctrl_rows].reshape(-1, 3),
        ctrl_sigma_m=control.sigma[ctrl_rows].reshape(-1, 3),
    )
    _add_gnss_imu(prob, project, frame)
    _add_level_prior(prob, project)
    _add_image_model(prob, project, refined, rows)
    _add_calibration(prob, project)
    return prob, rows


def camera_names(project, prob: BundleProblem) -> list[str]:
    """The project's name (its key in ``project.cameras``) of each camera of the image model."""
    by_id = {id(c): name for name, c in project.cameras.items()}
    assert prob.image_model is not None  # problem_from gives every problem its image model
    return [by_id.get(id(c), c.name) for c in prob.image_model.cameras]


def _add_calibration(prob: BundleProblem, project) -> None:
    """[adjustment] calibrate: the camera parameters the bundle estimates, with their priors."""
    wanted = project.options.calibrate
    if not wanted:
        return
    names = camera_names(project, prob)
    assert prob.image_model is not None  # camera_names: there is one
    cam, params, sigmas, labels = [], [], [], []
    for ci, name in enumerate(names):
        if name not in wanted:
            continue
        camera = prob.image_model.cameras[ci]
        cam.append(ci)
        params.append(tuple(wanted[name]))
        sigmas.append(np.array([camera.calibration_sigma.get(n, np.inf) for n in wanted[name]]))
        labels.append(name)
    if cam:
        prob.calibration = CameraUnknowns(cam, params, sigmas, labels)


def _add_image_model(prob: BundleProblem, project, refined, rows: np.ndarray) -> None:
    """The measurements as measured, their sigma in the measured units, and the image models."""
    ios = {io.photo: io for io in refined.interior}
    models = [image_model(project, p, ios.get(p)) for p in prob.photo_ids]
    unit_mm = np.array([measurement_unit_mm(project, p, ios.get(p)) for p in prob.photo_ids])
    prob.image_model = BlockImageModel(models)
    prob.obs_measured = project.image_points.xy[rows]
    prob.obs_sigma_measured = refined.sigma_mm[rows] / unit_mm[prob.obs_photo]


def _add_gnss_imu(prob: BundleProblem, project, frame) -> None:
    info, w = project.photo_info, project.weights
    gnss = [p for p in prob.photo_ids if p in info.enh]
    if gnss:
        prob.gnss_photo = np.array([prob.photo_ids.index(p) for p in gnss])
        prob.gnss_xyz_m = frame.local_from_crs(np.array([info.enh[p] for p in gnss]))
        sxy = [info.sigma_xy_m.get(p, math.nan) for p in gnss]
        sh = [info.sigma_h_m.get(p, math.nan) for p in gnss]
        prob.gnss_sigma_m = np.column_stack([
            np.where(np.isnan(sxy), w.gnss_xy_m, sxy), np.where(np.isnan(sxy), w.gnss_xy_m, sxy),
            np.where(np.isnan(sh), w.gnss_h_m, sh)])
    imu = [p for p in prob.photo_ids if p in info.angles_deg]
    if imu:
        prob.imu_photo = np.array([prob.photo_ids.index(p) for p in imu])
        prob.imu_angles_rad = np.radians(np.array([info.angles_deg[p] for p in imu]))
        prob.imu_sigma_rad = np.full((len(imu), 3), math.radians(w.imu_deg))


def _add_level_prior(prob: BundleProblem, project) -> None:
    """[adjustment] level_prior_deg: ω = φ = 0 observed, with that σ, for every photo without an
    IMU attitude (issue 24: a strip whose GNSS centres lie almost on a line has its roll about
    the flight line defined by nothing else)."""
    sigma_deg = project.options.level_prior_deg
    if sigma_deg is None:
        return
    with_imu = set(np.asarray(prob.imu_photo if prob.imu_photo is not None else [], dtype=int).tolist())
    level = [i for i in range(len(prob.photo_ids)) if i not in with_imu]
    if level:
        prob.level_photo = np.array(level, dtype=int)
        prob.level_sigma_rad = np.full((len(level), 2), math.radians(sigma_deg))


# report.json bundle.photo_observations: each observed photo parameter's name in the report, and its scale
_COMPONENT_KEYS = {"E": ("res_E", 1.0), "N": ("res_N", 1.0), "H": ("res_H", 1.0),
                   "omega": ("res_omega_deg", math.degrees(1.0)), "phi": ("res_phi_deg", math.degrees(1.0)),
                   "kappa": ("res_kappa_deg", math.degrees(1.0))}


def photo_observation_rows(res, photo_ids: list[str]) -> dict[str, list[dict]]:
    """report.json ``bundle.photo_observations``: per kind (``gnss``, ``imu``, ``level prior``) one
    row per photo: ``photo``, the residuals given − computed (``res_E`` … m, ``res_omega_deg`` …)
    and Baarda's ``w_*`` of each component (null where not given or not estimated)."""
    out = {}
    for kind, obs in res.observations.items():
        rows = []
        res_cols = [(_COMPONENT_KEYS[c][0], _COMPONENT_KEYS[c][1], c) for c in obs.components]
        for g, photo in enumerate(np.asarray(obs.photo).tolist()):
            row: dict = {"photo": photo_ids[photo]}
            for c, (key, scale, name) in enumerate(res_cols):
                given = bool(obs.active[g, c])
                row[key] = float(obs.residual[g, c] * scale) if given else None
            for c, name in enumerate(obs.components):
                row[f"w_{name}"] = float(obs.w[g, c]) if obs.active[g, c] else None
            rows.append(row)
        out[kind] = rows
    return out


def start_from(prob: BundleProblem, ground, project) -> BundleStart:
    """Start values: the strip/block solution where it exists, resection/intersection elsewhere."""
    n_p, n_n = len(prob.photo_ids), len(prob.point_ids)
    c = np.full((n_p, 3), np.nan)
    ang = np.full((n_p, 3), np.nan)
    x = np.full((n_n, 3), np.nan)
    if ground is not None:
        gp = {p: i for i, p in enumerate(ground.photo_ids)}
        for j, p in enumerate(prob.photo_ids):
            if p in gp:
                c[j] = ground.centres[gp[p]]
                ang[j] = rotation.angles(ground.rotations[gp[p]])
        gq = {p: i for i, p in enumerate(ground.point_ids.tolist())}
        for i, p in enumerate(prob.point_ids):
            if p in gq:
                x[i] = ground.points[gq[p]]
    if np.isnan(c).any():
        heights = [s.flying_height_m - s.ground_height_m for s in project.strips]
        fallback = initial.start_values(prob, flying_height_m=float(np.mean(heights)))
        missing = np.isnan(c).any(axis=1)
        c[missing], ang[missing] = fallback.photo_xyz_m[missing], fallback.photo_angles_rad[missing]
        x = np.where(np.isnan(x), fallback.points_m, x)
    if np.isnan(x).any():
        x = np.where(np.isnan(x), initial.intersect(prob, c, ang, np.ones(n_p, bool)), x)
    return BundleStart(c, ang, x)


def free_network(prob: BundleProblem, project) -> BundleProblem:
    """The problem of ``[adjustment] datum = "inner"``: no control and no GNSS positions as
    observations (they gave the start values only), the scale from ``scale_points``."""
    import dataclasses

    scale = None
    if project.options.scale_points is not None:
        a, b = project.options.scale_points
        for pid in (a, b):
            if pid not in prob.point_ids:
                raise InputError(f"[adjustment] scale_points: point {pid!r} is not measured on two photos")
        scale = (prob.point_ids.index(a), prob.point_ids.index(b), project.options.scale_distance_m)
    return dataclasses.replace(
        prob, ctrl_point=np.zeros(0, int), ctrl_xyz_m=np.zeros((0, 3)), ctrl_sigma_m=np.zeros((0, 3)),
        gnss_photo=None, gnss_xyz_m=None, gnss_sigma_m=None, imu_photo=None, imu_angles_rad=None,
        imu_sigma_rad=None, level_photo=None, level_sigma_rad=None, datum="inner", scale_distance=scale)


def datum_statement(res) -> str:
    """The sentence the report gives about an inner datum."""
    info = res.datum_info
    scale = info.get("scale")
    how = (f"the scale from the distance {scale['points'][0]}–{scale['points'][1]} = {scale['distance_m']} m"
           if scale else "the scale that of the start values (arbitrary: give [adjustment] scale_points and "
           "scale_distance_m)")
    return (f"free network (datum = \"inner\"): minimum-trace inner constraints over the {info['n_points']} "
            f"points; coordinates and precisions are relative to their centroid, not to the control "
            f"(control and GNSS positions gave the start values only); {how}")


def _is_correlation(warning: str) -> bool:
    return " ~ " in warning and warning.rsplit(":", 1)[-1].strip().lstrip("-").replace(".", "", 1).isdigit()


def network_geometry(angles_rad: np.ndarray, limit_deg: float = 10.0) -> str:
    """"near-vertical" (every camera axis within ``limit_deg`` of the vertical, looking down),
    "convergent" (none is) or "mixed"."""
    from .solver import near_vertical_photos

    near = near_vertical_photos(angles_rad, limit_deg)
    return "near-vertical" if near.all() else ("convergent" if not near.any() else "mixed")


def summarise_correlations(warnings: list[str], geometry: str = "near-vertical") -> list[str]:
    """One line for the strong correlations (all are listed in report.json bundle.correlations),
    worded by the network's ``geometry`` (``network_geometry``)."""
    corr = [w for w in warnings if _is_correlation(w)]
    rest = [w for w in warnings if not _is_correlation(w)]
    if not corr:
        return rest
    def kind(w: str) -> tuple[str, bool]:
        a, b = w.rsplit(":", 1)[0].split(" ~ ")
        same = a.split()[:-1] == b.split()[:-1]  # the same photo or point
        return f"{a.split()[-1]} ~ {b.split()[-1]}", same

    typical = all(same and pair in ("omega ~ Y", "phi ~ X", "Y ~ omega", "X ~ phi")
                  for pair, same in map(kind, corr))
    if typical and geometry == "near-vertical":
        note = " (omega with Y and phi with X of the same photo: normal for near-vertical photos)"
    elif typical:
        note = (" (the tilts of a photo with its position across its axis: in a convergent network a sign "
                "that the photos see their points in too narrow a field; spread the points over the whole "
                "format or add photos from other directions)")
    else:
        note = ""
    return rest + [f"{len(corr)} strong correlations (|r| > 0.95) between parameters{note}; "
                   "listed in report.json under bundle.correlations"]


def solve_bundle(project, refined, control, ground, frame, prog, statistics: bool = True):
    """The bundle of the project started from ``ground`` (the strip method's, or None):
    (problem, its rows in the image-point table, BundleResult).

    ``statistics`` False: the solution only — plain least squares, no covariance, no tests, no
    robust re-weighting (a first solve whose positions only complete the partial control)."""
    prob, rows = problem_from(project, refined, control, frame)
    start = start_from(prob, ground, project)
    if project.options.datum == "inner":
        prob = free_network(prob, project)
    opts = BundleOptions(max_iterations=project.options.max_iterations,
                         reject_blunders=project.options.reject_blunders and statistics,
                         alpha_block=project.options.alpha, covariance=statistics)
    solve = adjust_robust if project.options.robust and statistics else adjust
    res = solve(prob, start, opts, progress=prog.report, cancel=prog.cancel_cb)
    if not res.point_solved.any():
        raise SolutionError("bundle: no point could be solved")
    return prob, rows, res


def bundle_ground(project, prob: BundleProblem, res) -> Ground:
    """The solved block as a ``Ground`` (photos, their strips, the solved points)."""
    solved = res.point_solved
    point_ids = np.array(prob.point_ids, dtype=str)[solved]
    n_photos = np.bincount(prob.obs_point, minlength=len(prob.point_ids))[solved]
    strip_of = {p: s.name for s in project.strips for p in s.photos}
    return Ground(
        photo_ids=list(prob.photo_ids), photo_strip=[strip_of[p] for p in prob.photo_ids],
        centres=res.photo_xyz_m, rotations=rotation.matrix(*res.photo_angles_rad.T),
        point_ids=point_ids, points=res.points_m[solved], n_photos=n_photos,
        sigma_points=res.sigma_points[solved], sigma_photos=res.sigma_photo,
    )


def run_bundle(project, refined, control, ground, frame, prog):
    """Solve the bundle; return (Ground, statistics, image residual rows)."""
    prob, rows, res = solve_bundle(project, refined, control, ground, frame, prog)
    out = bundle_ground(project, prob, res)
    ip = project.image_points
    residual_rows = []
    units = prob.image_model.units if prob.image_model is not None else ["mm"] * len(prob.photo_ids)
    v_meas = res.residual_measured if res.residual_measured is not None else res.residual_mm
    rows = np.asarray(rows, dtype=np.int64)
    # columns as Python lists once (tolist), not a numpy scalar per cell
    photo_col, point_col = ip.photo[rows].astype(str).tolist(), ip.point[rows].astype(str).tolist()
    v_um = (res.residual_mm * 1000).tolist()
    w_col = np.asarray(res.w).tolist()
    red_col = np.asarray(res.redundancy_number, float).reshape(len(rows), -1).mean(axis=1).tolist()
    xy_col = refined.xy_mm[rows].tolist()
    vm_col = np.asarray(v_meas).tolist()
    unit_col = [units[k] for k in np.asarray(prob.obs_photo).tolist()]
    active, blunder = np.asarray(res.active, bool).tolist(), np.asarray(res.blunder, bool).tolist()
    for k in range(len(rows)):
        residual_rows.append({
            "photo": photo_col[k], "point": point_col[k],
            "vx_um": v_um[k][0], "vy_um": v_um[k][1], "w_x": w_col[k][0], "w_y": w_col[k][1],
            "redundancy": red_col[k], "blunder": "rejected" if not active[k] else ("yes" if blunder[k] else ""),
            "x_mm": xy_col[k][0], "y_mm": xy_col[k][1], "vx_meas": vm_col[k][0], "vy_meas": vm_col[k][1],
            "meas_unit": unit_col[k],
        })
    ctrl_ids = [prob.point_ids[i] for i in prob.ctrl_point]
    bundle = {
        "cost": res.cost, "iterations": res.iterations, "total_iterations": res.total_iterations,
        "observations": res.n_observations, "unknowns": res.n_unknowns,
        "critical_w": res.critical_w,
        "snooping": res.snooping,
        "iteration_seconds": res.timings_s, "covariance_seconds": res.covariance_s,
        "variance_components": res.variance_components,
        "rejections": res.rejections,
        "correlations": [w for w in res.warnings if _is_correlation(w)],
        "cameras": camera_report(project, prob, res, camera_names(project, prob)),

        "blunders": [
            {"kind": "image", "photo": row["photo"], "point": row["point"],
             "w": max(abs(row["w_x"]), abs(row["w_y"]))}
            for row in residual_rows if row["blunder"] in ("yes", "rejected")
        ] + [
            {"kind": "control", "point": ctrl_ids[i], "w": float(np.nanmax(np.abs(res.ctrl_w[i])))}
            for i in np.flatnonzero(np.asarray(res.ctrl_blunder).reshape(len(ctrl_ids), 3).any(axis=1))
        ],
        "photo_observations": photo_observation_rows(res, prob.photo_ids),
        "control_residuals": [
            {"point": ctrl_ids[i], "res_E": float(res.ctrl_residual_m[i, 0]),
             "res_N": float(res.ctrl_residual_m[i, 1]), "res_H": float(res.ctrl_residual_m[i, 2]),
             "w_E": float(res.ctrl_w[i, 0]), "w_N": float(res.ctrl_w[i, 1]), "w_H": float(res.ctrl_w[i, 2])}
            for i in range(len(ctrl_ids))
        ],
    }
    if res.datum == "inner":  # report.json "datum" (with control, the datum is the control's: no entry)
        bundle["datum"] = {"type": "inner", **res.datum_info, "statement": datum_statement(res)}
    stats = Adjustment(
        sigma0=res.sigma0, redundancy=res.redundancy, iterations=res.iterations,
        sigma0_source="bundle adjustment (a posteriori, unit weight)",
        warnings=summarise_correlations(res.warnings, network_geometry(res.photo_angles_rad))
        + ([datum_statement(res)] if res.datum == "inner" else []),
        bundle=bundle,
    )
    return out, stats, residual_rows
