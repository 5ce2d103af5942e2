"""The orientation's share of a DEM height's σ: how well the solved photos fix a ground height.

A tie point's a-posteriori covariance from the bundle is the sum of two parts (the Schur
complement of the normal equations, e.g. Förstner & Wrobel 2016, *Photogrammetric Computer
Vision*, §15.3.5):

    Σ_XX = σ0² N_pp⁻¹  +  σ0² N_pp⁻¹ N_po Q_oo N_op N_pp⁻¹

the first from the point's own image measurements (its forward intersection with the photos
held fixed), the second from the uncertainty of the orientation. A DEM height is intersected
from the same photos, so it carries the second part too. For every tie and check point of the
solution, N_pp = Σ Jᵀ J / σ² over its observations (J the collinearity derivatives by the point,
``geometry.collinearity``; σ the image points' σ at photo scale), and the orientation's part of
its σ_H² is σ_H² − σ0² (N_pp⁻¹)_zz; the median over the points is taken for the block.
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry.collinearity import collinearity
from ..imaging.photo import PhotoGeometry
from ..project import Project
from ..results.run_folder import RunFolder, read_result_rows


def _unit_mm(geometry: PhotoGeometry) -> float:
    model = geometry.model
    if model.unit == "comparator":
        return float(model.film_io().unit_mm())
    if model.unit == "px":
        return float(model.camera.pixel_size_mm)
    return 1.0


def orientation_sigma_m(project: Project, run: RunFolder, geometries: dict[str, PhotoGeometry]) -> float | None:
    """The median orientation part of the solved tie and check points' σ_H, m; None where the
    solution gives no σ (e.g. the strip method, or an orientation made elsewhere)."""
    if run.path is None or not (run.path / "points.csv").is_file():
        return None
    rows = read_result_rows(run.path / "points.csv", ["point", "E", "N", "H"], "solved points")
    sigma0 = run.report.get("sigma0")
    s0 = float(sigma0) if isinstance(sigma0, (int, float)) and math.isfinite(sigma0) and sigma0 > 0 else 1.0
    ip = project.image_points
    by_point: dict[str, list[int]] = {}
    for k, pt in enumerate(ip.point):
        if ip.photo[k] in geometries:
            by_point.setdefault(str(pt), []).append(k)
    photos = list(geometries)
    index = {p: i for i, p in enumerate(photos)}
    focal = np.array([geometries[p].focal_mm for p in photos])
    centres = np.array([geometries[p].oriented.centre_local for p in photos], float)
    angles = np.array([geometries[p].oriented.angles_rad for p in photos], float)
    default_mm = project.weights.image_um / 1000.0
    parts = []
    for r in rows:
        if str(r.get("type", "TIE")) not in ("TIE", "CHECK", ""):
            continue
        try:
            sigma_h = float(r.get("sigma_H") or "nan")
        except ValueError:
            continue
        obs = by_point.get(str(r["point"]), [])
        if not (math.isfinite(sigma_h) and sigma_h > 0) or len(obs) < 2:
            continue
        enh = np.array([[float(r["E"]), float(r["N"]), float(r["H"])]])
        local = run.frame.local_from_crs(enh)
        ph = np.array([index[str(ip.photo[k])] for k in obs])
        _, _, _, j = collinearity(focal, centres, angles, local, ph, np.zeros(len(obs), int))
        sig = np.array([ip.sigma[k] * _unit_mm(geometries[str(ip.photo[k])]) if math.isfinite(ip.sigma[k])
                        else default_mm for k in obs])
        n = np.einsum("mia,mib,m->ab", j, j, 1.0 / sig ** 2)
        try:
            own = s0 ** 2 * np.linalg.inv(n)[2, 2]
        except np.linalg.LinAlgError:
            continue
        parts.append(max(sigma_h ** 2 - own, 0.0))
    return float(math.sqrt(np.median(parts))) if parts else None
