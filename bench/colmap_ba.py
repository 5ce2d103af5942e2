"""pycolmap's bundle adjustment (COLMAP on Ceres) on problem F: same observations, same start.

The reconstruction: one PINHOLE camera, fx = fy = f / pixel and the principal point at the
image centre, intrinsics held constant; one image per photo with cam_from_world = (D A,
−D A C), D = diag(1, −1, −1) (COLMAP's camera looks down +z, ours down −z: our image vector
A (X − C) = (u, v, w), w < 0, is COLMAP's (u, −v, −w)); observations in pixels
col = x / pixel + cx, row = −y / pixel + cy of our refined photo coordinates; one 3D point
per point with the start coordinates. The control points are constant points (COLMAP's
bundle adjustment has no weighted ground control), which also fix the datum.

COLMAP's residuals are pixels, unweighted; ours are divided by sigma. With one sigma for
every observation (checked) the two costs differ by the factor (pixel / sigma)², and the
cost reported is ours, evaluated on the parameters read back from the reconstruction.
"""

from __future__ import annotations

import time

import numpy as np

from aerotri_core.geometry import rotation

from .problem import Layout

D = np.diag([1.0, -1.0, -1.0])


def available() -> str | None:
    try:
        import pycolmap
    except Exception:
        return None
    return pycolmap.__version__


def build(prob, start, pixel_mm: float, size_px):
    import pycolmap

    sig = np.asarray(prob.obs_sigma_mm)
    if not np.allclose(sig, sig.flat[0]):
        raise ValueError("pycolmap: observations of different sigma cannot be weighted")
    focal = np.asarray(prob.focal_mm)
    if not np.allclose(focal, focal[0]):
        raise ValueError("pycolmap: one camera for all photos is assumed")
    w_px, h_px = (int(size_px[0]), int(size_px[1])) if size_px else (10000, 10000)
    cx, cy = w_px / 2.0, h_px / 2.0
    fpx = float(focal[0]) / pixel_mm
    rec = pycolmap.Reconstruction()
    cam = pycolmap.Camera(model="PINHOLE", width=w_px, height=h_px, params=[fpx, fpx, cx, cy], camera_id=1)
    rec.add_camera_with_trivial_rig(cam)
    ph, pt = np.asarray(prob.obs_photo), np.asarray(prob.obs_point)
    xy = np.asarray(prob.obs_xy_mm)
    uv = np.column_stack([xy[:, 0] / pixel_mm + cx, -xy[:, 1] / pixel_mm + cy])
    a = rotation.matrix(*start.photo_angles_rad.T)
    order = np.argsort(ph, kind="stable")
    bounds = np.searchsorted(ph[order], np.arange(prob.n_photos + 1))
    idx_in_image = np.empty(len(ph), int)
    for i in range(prob.n_photos):
        rows = order[bounds[i]:bounds[i + 1]]
        idx_in_image[rows] = np.arange(rows.size)
        rc = D @ a[i]
        pose = pycolmap.Rigid3d(pycolmap.Rotation3d(rc), -rc @ start.photo_xyz_m[i])
        image = pycolmap.Image(name=str(prob.photo_ids[i]), keypoints=uv[rows], camera_id=1, image_id=i + 1)
        rec.add_image_with_trivial_frame(image, pose)
    x0 = np.array(start.points_m, float)
    x0[np.asarray(prob.ctrl_point)] = prob.ctrl_xyz_m  # problem F: control points on their given XYZ
    order_p = np.argsort(pt, kind="stable")
    bounds_p = np.searchsorted(pt[order_p], np.arange(prob.n_points + 1))
    point_id = np.zeros(prob.n_points, int)
    for j in range(prob.n_points):
        rows = order_p[bounds_p[j]:bounds_p[j + 1]]
        track = pycolmap.Track()
        for r in rows:
            track.add_element(int(ph[r]) + 1, int(idx_in_image[r]))
        point_id[j] = rec.add_point3D(np.asarray(x0[j], float), track)
    return rec, point_id


def read_back(prob, rec, point_id):
    c = np.zeros((prob.n_photos, 3))
    ang = np.zeros((prob.n_photos, 3))
    for i in range(prob.n_photos):
        pose = rec.image(i + 1).cam_from_world()
        pose = pose() if callable(pose) else pose
        rc = np.asarray(pose.rotation.matrix())
        t = np.asarray(pose.translation)
        c[i] = -rc.T @ t
        ang[i] = rotation.angles(D @ rc)
    x = np.array([rec.point3D(int(k)).xyz for k in point_id])
    return c, ang, x


def solve(prob, start, pixel_mm: float, size_px, tolerances: str = "colmap", threads: int = -1,
          linear_solver: str | None = None) -> dict:
    """Build, solve and read back.

    ``tolerances``: "colmap" (COLMAP's own) or "tight" (1e-12 for function, gradient and
    parameter tolerance). ``linear_solver``: None for COLMAP's automatic choice (dense Schur
    up to 50 images, sparse Schur up to 1000, iterative Schur beyond), or a Ceres
    ``LinearSolverType`` name such as "SPARSE_SCHUR".
    """
    import pycolmap

    t0 = time.perf_counter()
    rec, point_id = build(prob, start, pixel_mm, size_px)
    build_s = time.perf_counter() - t0
    config = pycolmap.BundleAdjustmentConfig()
    for i in range(prob.n_photos):
        config.add_image(i + 1)
    config.set_constant_cam_intrinsics(1)
    for j in np.asarray(prob.ctrl_point):
        config.add_constant_point(int(point_id[j]))
    opts = pycolmap.BundleAdjustmentOptions()
    opts.refine_focal_length = False
    opts.refine_principal_point = False
    opts.refine_extra_params = False
    opts.print_summary = False
    so = opts.ceres.solver_options
    so.num_threads = threads
    if tolerances == "tight":  # enough to reach the minimum to ~1e-9 relative; COLMAP's own stop earlier
        so.function_tolerance = 1e-12
        so.gradient_tolerance = 1e-12
        so.parameter_tolerance = 1e-12
    if linear_solver:
        from pycolmap import _core

        opts.ceres.auto_select_solver_type = False
        so.linear_solver_type = getattr(_core.pyceres.LinearSolverType, linear_solver)
    t1 = time.perf_counter()
    adjuster = pycolmap.create_default_bundle_adjuster(opts, config, rec)
    setup_s = time.perf_counter() - t1
    t2 = time.perf_counter()
    summary = adjuster.solve()
    solve_s = time.perf_counter() - t2
    lay = Layout(prob, fixed_control=True)
    c, ang, x = read_back(prob, rec, point_id)
    info = {"seconds": solve_s + setup_s, "solve_seconds": solve_s, "setup_seconds": setup_s,
            "build_seconds": build_s, "cost": lay.cost(c, ang, x), "tolerances": tolerances, "threads": threads,
            "solver_choice": linear_solver or "COLMAP automatic"}
    try:
        cs = summary.ceres_summary if hasattr(summary, "ceres_summary") else summary
        info.update(
            termination=str(getattr(cs, "termination_type", "")), message=str(getattr(cs, "message", "")),
            iterations=int(getattr(cs, "num_successful_steps", 0)) + int(getattr(cs, "num_unsuccessful_steps", 0)),
            linear_solver=str(getattr(cs, "linear_solver_type_used", "")),
            ceres_final_cost_px2=float(getattr(cs, "final_cost", np.nan)),
            ceres_initial_cost_px2=float(getattr(cs, "initial_cost", np.nan)),
            threads_used=int(getattr(cs, "num_threads_used", 0)))
        sig = float(np.asarray(prob.obs_sigma_mm).flat[0])
        info["ceres_final_cost_ours"] = info["ceres_final_cost_px2"] * (pixel_mm / sig) ** 2
        info["brief_report"] = str(cs.BriefReport()) if hasattr(cs, "BriefReport") else ""
    except Exception as exc:  # the summary's shape differs between pycolmap versions
        info["summary_error"] = repr(exc)
    return info
