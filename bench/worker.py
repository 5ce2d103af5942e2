"""One measurement in a fresh process: ``python -m bench.worker TASK SPEC.json OUT.json``.

Each task runs in its own process so that its peak memory is its own: ``peak_mib`` is the
growth of ``resource.getrusage(RUSAGE_SELF).ru_maxrss`` (the resident-set high-water mark)
from just before the measured work (modules imported, inputs loaded) to its end;
``rss_peak_mib`` is the high-water mark itself, interpreter and libraries included.
"""

from __future__ import annotations

import json
import os
import resource
import sys
import time
from pathlib import Path


def traced_peak_mib(fn) -> float:
    """Peak of the memory Python and numpy allocate (tracemalloc) in one more, untimed, call of fn."""
    import gc
    import tracemalloc

    gc.collect()
    tracemalloc.start()
    try:
        fn()
        return round(tracemalloc.get_traced_memory()[1] / 1024**2, 1)
    finally:
        tracemalloc.stop()


def _maxrss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class Peak:
    def __init__(self):
        self.base = _maxrss_mib()

    def result(self) -> dict:
        now = _maxrss_mib()
        return {"peak_mib": round(now - self.base, 1), "rss_peak_mib": round(now, 1),
                "rss_before_mib": round(self.base, 1)}


# ---------------------------------------------------------------------------- tasks


def generate(spec: dict) -> dict:
    from aerotri_core.simulation.simulate import simulate

    from .workloads import Workload, apply_edits, long_strips

    w = Workload(**spec["workload"])
    peak = Peak()
    t0 = time.perf_counter()
    with long_strips():
        res = simulate(w.options(), spec["dir"])
    seconds = time.perf_counter() - t0
    edits = apply_edits(w.edits, Path(spec["dir"]))
    return {"seconds": seconds, "photos": len(res.photo_ids), "points": len(res.point_ids),
            "observations": res.n_image_points, "project": str(res.project_path), "crs": res.crs,
            "control": sum(t == "XYZ" for t in res.control_types.values()), "edits": edits, **peak.result()}


def strip(spec: dict) -> dict:
    """pipeline.run(method="strip"), the relative-orientation stage split into its parts."""
    from aerotri_core import pipeline
    from aerotri_core.elassal import cantilever as strip_mod
    from aerotri_core.elassal import relative

    timers = {"relative_orientation": 0.0, "model_coordinates": 0.0}

    def timed(fn, key):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                timers[key] += time.perf_counter() - t
        return wrapper

    # cantilever.assemble_strips calls relative.orient_models (the k-th models of all strips at once)
    # and intersect_rays (eqs. 11-15, every model's rays at once)
    relative.orient_models = timed(relative.orient_models, "relative_orientation")
    strip_mod.intersect_rays = timed(strip_mod.intersect_rays, "model_coordinates")
    peak = Peak()
    runs = []
    for _ in range(spec.get("repeat", 1)):
        for k in timers:
            timers[k] = 0.0
        t0 = time.perf_counter()
        sol = pipeline.run(spec["project"], method="strip")
        total = time.perf_counter() - t0
        t = dict(sol.report["timings_s"])
        ro_stage = t.pop("relative_orientation", 0.0)
        stages = {"read": t.get("read", 0.0), "refine": t.get("refine", 0.0), "frames": t.get("frames", 0.0),
                  "relative_orientation": timers["relative_orientation"],
                  "model_coordinates": timers["model_coordinates"],
                  "assembly": max(ro_stage - timers["relative_orientation"] - timers["model_coordinates"], 0.0),
                  "absolute_orientation": t.get("absolute_orientation", 0.0),
                  "polynomial_adjustment": t.get("polynomial_adjustment", 0.0), "outputs": t.get("outputs", 0.0)}
        runs.append({"seconds": total, "stage_seconds": {k: round(v, 4) for k, v in stages.items()},
                     "pipeline_timings_s": sol.report["timings_s"]})
    best = min(runs, key=lambda r: r["seconds"])
    mem = peak.result()
    mem["traced_peak_mib"] = traced_peak_mib(lambda: pipeline.run(spec["project"], method="strip"))
    return {**best, "all_seconds": [r["seconds"] for r in runs], **mem}


def bundle_pipeline(spec: dict) -> dict:
    """pipeline.run(method="bundle"): stage timings, each iteration, covariance; then the npz."""
    from aerotri_core import pipeline

    from . import problem

    peak = Peak()
    runs = []
    for _ in range(spec.get("repeat", 1)):
        t0 = time.perf_counter()
        sol = pipeline.run(spec["project"], method="bundle")
        total = time.perf_counter() - t0
        b = sol.report["bundle"]
        runs.append({"seconds": total, "stage_seconds": dict(sol.report["timings_s"]),
                     "iteration_seconds": b["iteration_seconds"], "covariance_seconds": b["covariance_seconds"],
                     "iterations": b["iterations"], "cost": b["cost"], "observations_used": b["observations"],
                     "unknowns": b["unknowns"], "sigma0": sol.report.get("sigma0")})
    mem = peak.result()
    mem["traced_peak_mib"] = traced_peak_mib(lambda: pipeline.run(spec["project"], method="bundle"))
    best = min(runs, key=lambda r: r["seconds"])
    prob, start, meta = problem.prepare(spec["project"])
    problem.save(Path(spec["npz"]), prob, start, meta)
    return {**best, "all_seconds": [r["seconds"] for r in runs], "photos": prob.n_photos,
            "points": prob.n_points, "observations": int(len(prob.obs_photo)),
            "control_points": int(len(prob.ctrl_point)), **mem}


def _adjust(spec: dict, fixed: bool) -> dict:
    from aerotri_core.bundle.solver import BundleOptions, adjust

    from . import problem

    prob, start, _ = problem.load(Path(spec["npz"]))
    if fixed:
        prob, start = problem.fixed_control(prob), problem.fixed_start(prob, start)
    lay = problem.Layout(prob, fixed_control=fixed)
    peak = Peak()
    runs = []
    for _ in range(spec.get("repeat", 1)):
        t0 = time.perf_counter()
        res = adjust(prob, start, BundleOptions(covariance=False))
        seconds = time.perf_counter() - t0
        runs.append({"seconds": seconds, "iteration_seconds": list(res.timings_s), "iterations": res.iterations,
                     "own_cost": res.cost, "cost": lay.cost(res.photo_xyz_m, res.photo_angles_rad, res.points_m),
                     "all_points_solved": bool(res.point_solved.all()), "n_observations": res.n_observations,
                     "n_unknowns": res.n_unknowns})
    best = min(runs, key=lambda r: r["seconds"])
    mem = peak.result()
    mem["traced_peak_mib"] = traced_peak_mib(lambda: adjust(prob, start, BundleOptions(covariance=False)))
    out = {**best, "all_seconds": [r["seconds"] for r in runs], "residuals": lay.m, "parameters": lay.n, **mem}
    if fixed:
        out["control_sigma_m"] = problem.FIXED_CONTROL_SIGMA_M
    return out


def aerotri(spec: dict) -> dict:
    return _adjust(spec, fixed=False)


def aerotri_fixed(spec: dict) -> dict:
    return _adjust(spec, fixed=True)


def scipy(spec: dict) -> dict:
    from . import problem, scipy_ba

    prob, start, _ = problem.load(Path(spec["npz"]))
    peak = Peak()
    out = scipy_ba.solve(prob, start, jac=spec["jac"], preset=spec["preset"], target=spec.get("target"),
                         rel=spec.get("rel", 1e-6), time_limit_s=spec["time_limit_s"])
    return {**out, **peak.result()}


def pycolmap(spec: dict) -> dict:
    from . import colmap_ba, problem

    if colmap_ba.available() is None:
        return {"available": False}
    import pycolmap as _pc  # noqa: F401  (imported before the baseline)

    prob, start, meta = problem.load(Path(spec["npz"]))
    pixel = meta.get("pixel_size_mm") or 0.006
    size = meta.get("image_size_px")
    peak = Peak()
    target, rel = spec.get("target"), spec.get("rel", 1e-6)
    variants = []
    for solver in (None, "SPARSE_SCHUR"):
        for tol in ("colmap", "tight"):  # COLMAP's tolerances first; tighter only if they stop short
            runs = [colmap_ba.solve(prob, start, pixel, size, tolerances=tol, linear_solver=solver)
                    for _ in range(spec.get("repeat", 1))]
            best = min(runs, key=lambda r: r["seconds"])
            best["all_seconds"] = [r["seconds"] for r in runs]
            best["reached_target"] = bool(target is not None and best["cost"] <= target * (1 + rel))
            variants.append(best)
            if best["reached_target"] or target is None:
                break
        if solver is None and "SPARSE_SCHUR" in variants[-1].get("linear_solver", ""):
            break  # the automatic choice was sparse Schur already
    ok = [v for v in variants if v["reached_target"]] or variants
    main = min(ok, key=lambda v: v["seconds"])
    return {**main, "available": True, "version": colmap_ba.available(), "variants": variants, **peak.result()}


_NO_REPORT = ("import sys; sys.modules['aerotri_core.report.html'] = None\n"  # write_outputs' own fallback
              "from aerotri_core.cli import main\nraise SystemExit(main(sys.argv[1:]))")


_WARM = ("import aerotri_core.cli.commands, aerotri_core.pipeline, aerotri_core.results.output, "
         "aerotri_core.report.html, aerotri_core.bundle.solver")


def _bytecode_env() -> dict:
    """The child's environment with a bytecode cache, as an installed package has (pip compiles
    it): this machine sets PYTHONDONTWRITEBYTECODE=1, under which every process compiles the
    core's sources again (~0.1 s, most of the report's share on small blocks). The cache goes to
    a folder outside the tree (PYTHONPYCACHEPREFIX), so the source tree and the plugin package
    stay without __pycache__."""
    import tempfile

    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.setdefault("PYTHONPYCACHEPREFIX", str(Path(tempfile.gettempdir()) / "aerotri-bench-pycache"))
    return env


def cli(spec: dict) -> dict:
    """``python -m aerotri_core run PROJECT --out DIR --method bundle`` end to end in a child process
    (interpreter start, imports, every stage, every output file); ``report: false`` runs the same
    command line without report.html (the core's fallback when the report module cannot be
    imported). Wall seconds (best of ``repeat``) and the child's peak RSS."""
    import subprocess

    cmd = [sys.executable] + (["-m", "aerotri_core"] if spec["report"] else ["-c", _NO_REPORT])
    cmd += ["run", spec["project"], "--out", spec["out"], "--method", spec.get("method", "bundle"), "--quiet"]
    env = _bytecode_env()
    subprocess.run([sys.executable, "-c", _WARM], env=env, capture_output=True)  # untimed: the bytecode cache
    runs, cpu = [], []
    for _ in range(spec.get("repeat", 1)):
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        seconds = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError(f"exit {r.returncode}: {(r.stderr or r.stdout)[-2000:]}")
        runs.append(seconds)
        cpu.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)
    rep = json.loads((Path(spec["out"]) / "report.json").read_text())
    html = Path(spec["out"]) / "report.html"
    return {"seconds": min(runs), "all_seconds": runs, "cpu_seconds": min(cpu), "report": spec["report"],
            "rss_peak_mib": round(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, 1),
            "timings_s": rep.get("timings_s"), "report_html_bytes": html.stat().st_size if spec["report"] else None}


def write_rows(spec: dict) -> dict:
    """An image-point file of ``rows`` rows like the simulator's (30 points a photo), for ``read_rows``."""
    import numpy as np

    path, n = Path(spec["csv"]), int(spec["rows"])
    rng = np.random.default_rng(1)
    with open(path, "w") as fh:
        fh.write("photo,point,x,y\n")
        for a in range(0, n, 200_000):
            k = np.arange(a, min(n, a + 200_000))
            photo, point = 1001 + k // 30, (k // 30) * 7 + k % 30 + 1
            xy = rng.uniform(-110.0, 110.0, (len(k), 2))
            fh.write("".join(f"{p},{q},{x:.6f},{y:.6f}\n" for p, q, x, y in
                             zip(photo.tolist(), point.tolist(), xy[:, 0].tolist(), xy[:, 1].tolist())))
    return {"rows": n, "bytes": path.stat().st_size}


def read_rows(spec: dict) -> dict:
    """Reading the image-point file of ``write_rows`` in a fresh process: seconds, peak RSS growth
    and tracemalloc peak, per 1 M rows and relative to the file size."""
    from aerotri_core.project.reader import _read_image_points

    path, n = Path(spec["csv"]), int(spec["rows"])
    file_mib = path.stat().st_size / 1024**2
    peak = Peak()
    t0 = time.perf_counter()
    ip = _read_image_points(path)
    seconds = time.perf_counter() - t0
    assert len(ip.xy) == n
    del ip
    mem = peak.result()
    traced = traced_peak_mib(lambda: _read_image_points(path))
    path.unlink()
    return {"rows": n, "file_mib": round(file_mib, 1), "seconds": seconds, **mem, "traced_peak_mib": traced,
            "peak_per_file": round(mem["peak_mib"] / file_mib, 2),
            "peak_mib_per_million_rows": round(mem["peak_mib"] / (n / 1e6), 1),
            "traced_per_file": round(traced / file_mib, 2)}


def scipy_truth(spec: dict) -> dict:
    """scipy least_squares (finite differences on the sparsity pattern, scipy's defaults: it stops
    by itself) started from the simulation's truth — the best start any solver can have."""
    from . import problem, scipy_ba

    prob, start, _ = problem.load(Path(spec["npz"]))
    truth = problem.truth_start(spec["project"], prob, start)
    peak = Peak()
    runs, cpu = [], []
    for _ in range(spec.get("repeat", 1)):  # best of the repeats, as the command line's
        c0 = resource.getrusage(resource.RUSAGE_SELF)
        runs.append(scipy_ba.solve(prob, truth, jac="fd", preset="defaults", target=None,
                                   time_limit_s=spec["time_limit_s"]))
        c1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu.append(c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime)  # every thread of the process
    out = min(runs, key=lambda r: r["seconds"])
    out["all_seconds"] = [r["seconds"] for r in runs]
    out["cpu_seconds"] = min(cpu)
    return {**out, **peak.result()}


TASKS = {f.__name__: f for f in (generate, strip, bundle_pipeline, aerotri, aerotri_fixed, scipy, pycolmap, cli,
                                 write_rows, read_rows, scipy_truth)}


def main(argv: list[str]) -> int:
    task, spec_path, out_path = argv
    spec = json.loads(Path(spec_path).read_text())
    result = TASKS[task](spec)
    Path(out_path).write_text(json.dumps(result, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
