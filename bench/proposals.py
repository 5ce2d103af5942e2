"""Faster versions of core functions, each with an equivalence check, to be moved into aerotri_core.

``python -m bench.proposals`` runs every check on simulated data and prints the timings.
Nothing here is used by the benchmark itself.

1. ``bundle._iterate``: a Gauss-Newton step whose cost is higher than the last one only by
   rounding (a sum of 2M squares, ~1e-15 relative) is rejected, and the Levenberg-Marquardt
   loop then re-reduces and re-factors the camera system with λ = 1e-4, 1e-3, … until the
   step falls below ``step_tolerance``: 4 extra factorisations in the last iteration of the
   20 × 20 block (0.30 s instead of 0.08 s). The fix, in ``_iterate``::

       noise = 1e-12 * max(cost, 1.0)  # rounding of the sum of squares: no real increase
       if np.isfinite(new_cost) and (new_cost <= cost + noise or small):

   ``patched_iterate`` builds exactly that function from the installed source (the one
   condition replaced) so the check runs on the code as it is.

2. ``pipeline.photo_observations``, ``project._check_units`` and ``project._flight_order``
   find each photo's rows by ``ip.photo == p`` over all M image points, once per photo:
   O(photos × M), 0.1 s each at 1000 photos and growing quadratically. ``rows_by_photo``
   groups the rows once (a stable argsort), O(M log M), with the rows in the same order as
   ``np.flatnonzero(ip.photo == p)``.

3. ``polynomial.adjust`` finds each point's nearest camera station with
   ``np.argmin(np.abs(u[:, None] - stations[None, :]), axis=1)``: a points × photos array
   (12 M entries at 1000 photos), quadratic. ``nearest_station`` sorts the stations once and
   looks each point up by ``np.searchsorted``: O((N + P) log P), same indices (ties, which
   need two stations at the same u, go to the lower index as argmin's do).
"""

from __future__ import annotations

import inspect
import sys
import textwrap
import time

import numpy as np

# ------------------------------------------------------------------------ 1. bundle._iterate

OLD_CONDITION = "if np.isfinite(new_cost) and (new_cost <= cost or small):"
NEW_CONDITION = ("noise = 1e-12 * max(cost, 1.0)  # rounding of the sum of squares: no real increase\n"
                 "            if np.isfinite(new_cost) and (new_cost <= cost + noise or small):")


def patched_iterate():
    """``bundle._iterate`` with the one condition replaced (built from the installed source)."""
    from aerotri_core.bundle import solver as bundle

    src = textwrap.dedent(inspect.getsource(bundle._iterate))
    if src.count(OLD_CONDITION) != 1:
        raise RuntimeError("bundle._iterate has changed: the condition to replace is not there")
    ns = dict(vars(bundle))
    exec(compile(src.replace(OLD_CONDITION, NEW_CONDITION), bundle.__file__, "exec"), ns)
    return ns["_iterate"]


def check_iterate(npz_or_block=20) -> dict:
    """Same solution, fewer factorisations: original vs patched on a simulated block."""
    from aerotri_core.bundle import solver as bundle

    prob, start = _block_problem(npz_or_block)
    counts = {"n": 0}
    original_reduce = bundle._Model.reduce

    def counting_reduce(self, *a, **k):
        counts["n"] += 1
        return original_reduce(self, *a, **k)

    out = {}
    original = bundle._iterate
    try:
        bundle._Model.reduce = counting_reduce
        for label, fn in (("original", original), ("patched", patched_iterate())):
            bundle._iterate = fn
            best = None
            for _ in range(3):
                counts["n"] = 0
                t0 = time.perf_counter()
                res = bundle.adjust(prob, start, bundle.BundleOptions(covariance=False))
                dt = time.perf_counter() - t0
                if best is None or dt < best[0]:
                    best = (dt, res, counts["n"])
            out[label] = best
    finally:
        bundle._iterate = original
        bundle._Model.reduce = original_reduce
    (t_o, r_o, n_o), (t_p, r_p, n_p) = out["original"], out["patched"]
    dcost = abs(r_p.cost - r_o.cost) / r_o.cost
    dpar = max(np.abs(r_p.photo_xyz_m - r_o.photo_xyz_m).max(), np.abs(r_p.points_m - r_o.points_m).max())
    dang = np.abs(r_p.photo_angles_rad - r_o.photo_angles_rad).max()
    ok = dcost < 1e-9 and dpar < 1e-4 and dang < 1e-8
    return {"equivalent": bool(ok), "relative_cost_difference": dcost, "max_position_difference_m": float(dpar),
            "max_angle_difference_rad": float(dang), "original_seconds": t_o, "patched_seconds": t_p,
            "original_factorisations": n_o, "patched_factorisations": n_p,
            "original_iteration_seconds": r_o.timings_s, "patched_iteration_seconds": r_p.timings_s}


# ------------------------------------------------------------------------ 2. rows per photo


def rows_by_photo(photo_of_row: np.ndarray, photos) -> dict[str, np.ndarray]:
    """{photo: its rows in increasing order} for every photo in ``photos`` (empty if it has none).

    Replaces ``np.flatnonzero(ip.photo == p)`` inside a loop over photos.
    """
    photo_of_row = np.asarray(photo_of_row)
    order = np.argsort(photo_of_row, kind="stable")
    keys = photo_of_row[order]
    uniq, first = np.unique(keys, return_index=True)
    last = np.append(first[1:], keys.size)
    where = {str(u): (a, b) for u, a, b in zip(uniq.tolist(), first.tolist(), last.tolist())}
    empty = np.zeros(0, dtype=np.intp)
    return {p: order[where[p][0]:where[p][1]] if p in where else empty for p in photos}


def check_rows_by_photo(n_photos=1000) -> dict:
    from aerotri_core.project import read_project

    project = read_project(_strip_project(n_photos), "strip")
    ip = project.image_points
    photos = list(project.photos)
    t0 = time.perf_counter()
    old = {p: np.flatnonzero(ip.photo == p) for p in photos}
    t_old = time.perf_counter() - t0
    t0 = time.perf_counter()
    new = rows_by_photo(ip.photo, photos)
    t_new = time.perf_counter() - t0
    same = all(np.array_equal(old[p], new[p]) for p in photos)
    return {"equivalent": bool(same), "photos": len(photos), "image_points": int(len(ip.photo)),
            "loop_seconds": t_old, "grouped_seconds": t_new,
            "note": "the loop runs three times per pipeline run (photo_observations, _check_units, _flight_order)"}


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


# ------------------------------------------------------------------------ 3. nearest station


# merged into the core (aerotri_core.polynomial.nearest_station); the check below still holds it
# to the quadratic argmin it replaced
from aerotri_core.elassal.polynomial import nearest_station  # noqa: E402


def check_nearest_station(n_photos=1000, points=12000, seed=0) -> dict:
    rng = np.random.default_rng(seed)
    base = 920.0
    stations = np.arange(n_photos) * base + rng.normal(0, 5, n_photos) - n_photos * base / 2  # along the axis, m
    u = rng.uniform(stations.min() - 500, stations.max() + 500, points)
    u[:50] = stations[rng.integers(0, n_photos, 50)]  # points exactly at a station
    t0 = time.perf_counter()
    old = np.argmin(np.abs(u[:, None] - stations[None, :]), axis=1)
    t_old = time.perf_counter() - t0
    t0 = time.perf_counter()
    new = nearest_station(u, stations)
    t_new = time.perf_counter() - t0
    return {"equivalent": bool(np.array_equal(old, new)), "argmin_seconds": t_old, "searchsorted_seconds": t_new,
            "photos": n_photos, "points": points}


# ------------------------------------------------------------------------ data


_TMP: list = []


def _tmpdir():
    import tempfile

    d = tempfile.TemporaryDirectory(prefix="aerotri-proposals-")
    _TMP.append(d)
    return d.name


def _block_problem(n):
    from aerotri_core.simulation.simulate import simulate

    from . import problem
    from .workloads import Workload

    if isinstance(n, str):
        p, s, _ = problem.load(n)
        return p, s
    w = Workload(f"block{n}x{n}", "block", n, n)
    res = simulate(w.options(), _tmpdir())
    p, s, _ = problem.prepare(res.project_path)
    return p, s


def _strip_project(n):
    from aerotri_core.simulation.simulate import simulate

    from .workloads import Workload, long_strips

    with long_strips():
        return simulate(Workload(f"strip{n}", "strip", n).options(), _tmpdir()).project_path


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    n_block = int(argv[0]) if argv else 20
    r1 = check_iterate(n_block)
    print(f"1. bundle._iterate, {n_block}x{n_block} block: equivalent={r1['equivalent']} "
          f"(cost {r1['relative_cost_difference']:.1e} rel, positions {r1['max_position_difference_m']:.1e} m, "
          f"angles {r1['max_angle_difference_rad']:.1e} rad); {r1['original_factorisations']} → "
          f"{r1['patched_factorisations']} factorisations, {r1['original_seconds']:.3f} s → "
          f"{r1['patched_seconds']:.3f} s")
    print(f"   iterations (s): original {[round(x, 3) for x in r1['original_iteration_seconds']]}, "
          f"patched {[round(x, 3) for x in r1['patched_iteration_seconds']]}")
    r2 = check_rows_by_photo(1000)
    print(f"2. rows per photo, {r2['photos']} photos, {r2['image_points']} image points: "
          f"equivalent={r2['equivalent']}; "
          f"loop {r2['loop_seconds']:.3f} s → grouped {r2['grouped_seconds']:.4f} s ({r2['note']})")
    r3 = check_nearest_station(1000)
    print(f"3. nearest station, {r3['photos']} photos, {r3['points']} points: equivalent={r3['equivalent']}; "
          f"argmin {r3['argmin_seconds']:.3f} s → searchsorted {r3['searchsorted_seconds']:.4f} s")
    return 0 if r1["equivalent"] and r2["equivalent"] and r3["equivalent"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
