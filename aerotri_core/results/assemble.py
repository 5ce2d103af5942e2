"""From the solution in the local frame to the tables and the report (docs/format.md §4)."""

from __future__ import annotations

import math

import numpy as np

from .._version import __version__
from ..geometry import rotation
from ..imaging.forward import image_model
from ..imaging.refine import Refined
from ..project import CameraKind, Project
from ..records import AbsoluteSummary, Adjustment, ControlLocal, Ground
from ..solution import Solution

NAN = float("nan")


def _f(x) -> float:
    return float(x) if x is not None and np.isfinite(x) else NAN


def _rmse(values: np.ndarray) -> float:
    v = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(v**2))) if len(v) else NAN


def point_statistics(rows: list[dict]) -> dict:
    res = np.array([[r["res_E"], r["res_N"], r["res_H"]] for r in rows], dtype=float).reshape(-1, 3)
    return {
        "n": len(rows),
        "rmse_E": _rmse(res[:, 0]), "rmse_N": _rmse(res[:, 1]), "rmse_H": _rmse(res[:, 2]),
        "max_abs_E": float(np.nanmax(np.abs(res[:, 0]), initial=0.0)) if len(rows) else NAN,
        "max_abs_N": float(np.nanmax(np.abs(res[:, 1]), initial=0.0)) if len(rows) else NAN,
        "max_abs_H": float(np.nanmax(np.abs(res[:, 2]), initial=0.0)) if len(rows) else NAN,
        "points": [{"point": r["point"], "type": r["type"], "res_E": r["res_E"], "res_N": r["res_N"],
                    "res_H": r["res_H"]} for r in rows],
    }


def solution_from(project: Project, refined: Refined, frame, control: ControlLocal, strips: list, ground: Ground,
                  ao: AbsoluteSummary, stats: Adjustment, residuals: list[dict] | None) -> Solution:
    """The Solution of a run: its tables in the project CRS and report.json's content."""
    enh = frame.crs_from_local(ground.points)
    cidx = control.index()
    points = []
    for i, pid in enumerate(ground.point_ids.tolist()):
        k = cidx.get(pid)
        typ = str(control.types[k]) if k is not None else "TIE"
        given = control.enh[k] if k is not None else np.full(3, np.nan)
        res = given - enh[i]
        sig = ground.sigma_points[i] if ground.sigma_points is not None else np.full(3, np.nan)
        points.append({
            "point": pid, "E": float(enh[i, 0]), "N": float(enh[i, 1]), "H": float(enh[i, 2]), "type": typ,
            "n_photos": int(ground.n_photos[i]),
            "sigma_E": _f(sig[0]), "sigma_N": _f(sig[1]), "sigma_H": _f(sig[2]),
            "res_E": _f(res[0]), "res_N": _f(res[1]), "res_H": _f(res[2]),
        })
    centres = frame.crs_from_local(ground.centres)
    angles = np.degrees(rotation.angles(ground.rotations))
    photos = []
    for j, pid in enumerate(ground.photo_ids):
        s = ground.sigma_photos[j] if ground.sigma_photos is not None else np.full(6, np.nan)
        photos.append({
            "photo": pid, "E": float(centres[j, 0]), "N": float(centres[j, 1]), "H": float(centres[j, 2]),
            "omega_deg": float(angles[j, 0]), "phi_deg": float(angles[j, 1]), "kappa_deg": float(angles[j, 2]),
            "sigma_E": _f(s[0]), "sigma_N": _f(s[1]), "sigma_H": _f(s[2]),
            "sigma_omega_deg": _f(math.degrees(s[3])) if np.isfinite(s[3]) else NAN,
            "sigma_phi_deg": _f(math.degrees(s[4])) if np.isfinite(s[4]) else NAN,
            "sigma_kappa_deg": _f(math.degrees(s[5])) if np.isfinite(s[5]) else NAN,
            "strip": ground.photo_strip[j],
        })
    ao_scale = ao.scale_of()
    models = []
    for st in strips:
        for m in st.models:
            ang = np.degrees(m.ro.angles_rad)
            models.append({
                "left": m.left, "right": m.right, "n_points": len(m.points), "iterations": m.ro.iterations,
                "by": float(m.ro.b[1]), "bz": float(m.ro.b[2]),
                "omega_deg": float(ang[0]), "phi_deg": float(ang[1]), "kappa_deg": float(ang[2]),
                "rms_parallax_um": float(np.sqrt(np.mean(m.parallax_um**2))),
                "scale_discrepancy_m": _f(m.scale_discrepancy_m * ao_scale.get(st.name, NAN)),
                "strip": st.name,
            })
    image_residuals = _image_residuals(project, refined, ground, residuals)
    control_rows = [p for p in points if p["type"] in ("XYZ", "XY", "Z")]
    check_rows = [p for p in points if p["type"] == "CHECK"]
    warnings = list(project.warnings) + [w for st in strips for w in st.warnings] + list(stats.warnings)
    measured = set(ground.point_ids.tolist())
    ip = project.image_points
    in_block = np.isin(ip.photo, project.photos)
    ids, n = np.unique(ip.point[in_block], return_counts=True)
    lost = sorted(set(ids[n >= 2].tolist()) - measured - set(control.ids.tolist()))
    if lost:
        warnings.append(
            f"{len(lost)} point(s) measured on two or more photos are in no model (no two successive photos see them) "
            f"and were not triangulated: {', '.join(lost[:10])}" + (" …" if len(lost) > 10 else "")
        )
    for pid, typ in zip(control.ids.tolist(), control.types.tolist()):
        if pid not in measured:
            msg = f"{'check' if typ == 'CHECK' else 'control'} point {pid!r} was not triangulated (not in any model)"
            if msg not in warnings:
                warnings.append(msg)
    report = {
        "aerotri_version": __version__,
        "project": project.name,
        "method": project.method,
        "crs": project.crs,
        "origin": _origin(frame),
        "sigma0": _f(stats.sigma0),
        "sigma0_source": stats.sigma0_source,
        "redundancy": stats.redundancy,
        "iterations": stats.iterations,
        "counts": {"photos": len(photos), "points": len(points), "observations": int(len(project.image_points.photo)),
                   "models": len(models), "strips": len(strips)},
        "absolute_orientation": {"mse_m": _f(ao.mse_m), "per_strip": [st.as_report() for st in ao.per_strip]},
        "control_points": point_statistics(control_rows),
        "check_points": point_statistics(check_rows),
        "relative_orientation": {
            "max_iterations": max((m["iterations"] for m in models), default=0),
            "rms_parallax_um": _rmse(np.array([m["rms_parallax_um"] for m in models])),
        },
        "interior_orientation": [
            {"photo": io.photo, "model": io.model, "rms_um": io.rms_um,
             "marks": [{"mark": mk, "vx_um": float(r[0]), "vy_um": float(r[1])}
                       for mk, r in zip(io.marks, io.residual_um)]}
            for io in refined.interior
        ],
        "corrections_max_um": refined.corrections_um,
        "warnings": warnings,
    }
    if stats.bundle is not None:
        report["bundle"] = {k: v for k, v in stats.bundle.items() if k not in ("cameras", "datum")}
        if "cameras" in stats.bundle:  # the cameras as the bundle used or estimated them
            report["cameras"] = stats.bundle["cameras"]
        if "datum" in stats.bundle:
            report["datum"] = stats.bundle["datum"]
    if stats.polynomial is not None:
        report["polynomial"] = stats.polynomial
    return Solution(name=project.name, method=project.method, crs=project.crs, crs_wkt=frame.wkt,
                    points=points, photos=photos, models=models, image_residuals=image_residuals,
                    report=report, warnings=warnings, footprints=footprints(project, refined, frame, ground))


def format_corners_mm(project, photo: str, refined) -> np.ndarray:
    """The corners (4×2, photo mm about the principal point) of a photo's format: the fiducial
    frame (film), the sensor (digital), or the extent of its measurements (photo mm)."""
    cam = project.camera_of(photo)
    if cam.kind == CameraKind.FILM:
        fid = np.array(list(cam.fiducials_mm.values()))
        lo, hi = fid.min(axis=0), fid.max(axis=0)
    elif cam.kind == CameraKind.DIGITAL:
        half = np.array(cam.image_size_px, dtype=float) * cam.pixel_size_mm / 2
        lo, hi = -half, half
    else:
        xy = refined.xy_mm[project.image_points.rows_of(photo)]
        lo, hi = xy.min(axis=0), xy.max(axis=0)
    lo, hi = lo - cam.principal_point_mm, hi - cam.principal_point_mm
    return np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])


def footprints(project, refined, frame, ground) -> list[dict]:
    """Each photo's ground footprint: rays X = C + λ·Aᵀ·(x, y, −f) through the format's corners,
    cut with the level plane at the mean local height of the points the photo sees (one
    transformation to the project CRS for all corners)."""
    ip = project.image_points
    qidx = {p: i for i, p in enumerate(ground.point_ids.tolist())}
    kept, rings = [], []
    for j, photo in enumerate(ground.photo_ids):
        seen = [qidx[p] for p in ip.point[ip.rows_of(photo)].tolist() if p in qidx]
        if not seen:
            continue
        z0 = float(np.mean(ground.points[seen, 2]))
        corners = format_corners_mm(project, photo, refined)
        q = np.column_stack([corners, np.full(4, -project.camera_of(photo).focal_length_mm)])
        rays = q @ ground.rotations[j]  # rows of Aᵀ q
        if not (rays[:, 2] < 0).all():  # a corner looks above the horizon: no footprint
            continue
        lam = (z0 - ground.centres[j, 2]) / rays[:, 2]
        kept.append(j)
        rings.append(ground.centres[j] + lam[:, None] * rays)
    if not kept:
        return []
    enh = frame.crs_from_local(np.vstack(rings)).reshape(len(kept), 4, 3)
    closed = np.concatenate([enh, enh[:, :1]], axis=1).tolist()
    return [{"photo": ground.photo_ids[j], "strip": ground.photo_strip[j], "ring": ring}
            for j, ring in zip(kept, closed)]


def _origin(frame) -> dict:
    out = {"E": float(frame.origin_enh[0]), "N": float(frame.origin_enh[1]), "H": float(frame.origin_enh[2])}
    if not frame.is_local:
        lat, lon, h = frame.origin_lat_lon_h
        out.update({"lat_deg": float(lat), "lon_deg": float(lon), "h_m": float(h)})
    return out


def _image_residuals(project, refined, ground, residuals) -> list[dict]:
    ip = project.image_points
    if residuals is None:
        rows, v = reprojection_residuals_mm(project, refined, ground)
        v_meas, units = _measured_residuals(project, refined, rows, v)
        return [{"photo": str(ip.photo[r]), "point": str(ip.point[r]),
                 "vx_um": float(v[k, 0] * 1000), "vy_um": float(v[k, 1] * 1000),
                 "w_x": NAN, "w_y": NAN, "redundancy": NAN, "blunder": "",
                 "x_mm": float(refined.xy_mm[r, 0]), "y_mm": float(refined.xy_mm[r, 1]),
                 "vx_meas": float(v_meas[k, 0]), "vy_meas": float(v_meas[k, 1]), "meas_unit": units[k]}
                for k, r in enumerate(rows)]
    return residuals


def _measured_residuals(project: Project, refined: Refined, rows: np.ndarray, v_mm: np.ndarray):
    """Reprojection residuals of the measurements (measured units): measured − the forward image
    model of the computed ideal coordinates (refined − v)."""
    ip = project.image_points
    ios = {io.photo: io for io in refined.interior}
    out = np.full((len(rows), 2), NAN)
    units = [""] * len(rows)
    photos = ip.photo[rows]
    for photo in np.unique(photos):
        k = np.flatnonzero(photos == photo)
        model = image_model(project, str(photo), ios.get(str(photo)))
        computed = refined.xy_mm[rows[k]] - v_mm[k]
        out[k] = ip.xy[rows[k]] - model.measured_from_ideal(computed)
        for i in k:
            units[i] = model.unit
    return out, units


def reprojection_residuals_mm(project: Project, refined: Refined, ground: Ground) -> tuple[np.ndarray, np.ndarray]:
    """observed − computed image coordinates (mm) of every observation of a solved point."""
    ip = project.image_points
    pidx = {p: i for i, p in enumerate(ground.photo_ids)}
    qidx = {p: i for i, p in enumerate(ground.point_ids.tolist())}
    rows = np.array([i for i in range(len(ip.photo)) if ip.photo[i] in pidx and ip.point[i] in qidx], dtype=int)
    if len(rows) == 0:
        return rows, np.zeros((0, 2))
    ph = np.array([pidx[p] for p in ip.photo[rows]])
    pt = np.array([qidx[p] for p in ip.point[rows]])
    f = np.array([project.camera_of(p).focal_length_mm for p in ip.photo[rows]])
    d = np.einsum("nij,nj->ni", ground.rotations[ph], ground.points[pt] - ground.centres[ph])
    computed = -f[:, None] * d[:, :2] / d[:, 2:3]
    return rows, refined.xy_mm[rows] - computed
