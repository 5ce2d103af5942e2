"""``python -m bench.measure_speed [--dir DIR] [--resolution-um 16] [--profile]``: the measuring at
real size (issue 23: on a 15 000 × 15 000 px scan, fiducials ≤ 10 s per scan, ties ≤ 30 s per
model on one core, peak memory ≤ 1 GiB). Not a test; ``python -m bench.run --only measure`` runs it
too and keeps its figures in ``bench/results.json``.

Two film photos of one model are rendered once into DIR (``simulate --render``: picture, terrain,
cross fiducial marks; at 16 µm a (230 + 10) mm scan is 15 000 px square; kept for later runs).
Then each step runs in a fresh child process with one thread for BLAS, OpenMP, OpenCV and GDAL:

* ``fiducials_shape`` — the marks drawn from ``[camera.fiducial_mark]`` (the renderer's cross, its
  dimensions written into the project);
* ``fiducials_learned`` — no template at all: learned from the two scans first;
* ``ties_cv2``, ``ties_numpy`` — the model's tie points with each backend.

Each reports its wall time, its CPU time (``time.process_time``: the one core's share on a shared
machine), its peak resident set (``getrusage(RUSAGE_SELF).ru_maxrss`` at its end) and what shows
that it measured something (marks against the truth, ties against the truth). ``--profile``
prints each step's ten most expensive functions (cProfile, cumulative).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOALS = {"fiducials_s_per_scan": 10.0, "ties_s_per_model": 30.0, "peak_mib": 1024.0}

RENDER = """
from aerotri_core.simulation.render import RenderOptions, simulate_rendered
from aerotri_core.simulation.simulate import SimOptions
simulate_rendered(SimOptions(n_photos=2, noise_um=2.0, seed=15, overlap=0.6),
                  RenderOptions(scan_resolution_um={res}, scan_orientations=("0", "90m"),
                                fiducial_style="cross"), {out!r})
"""

PRELUDE = """
import json, resource, sys, time, cProfile, pstats, io
sys.path.insert(0, {tests!r})
import numpy as np
try:
    import cv2
    cv2.setNumThreads(1)
except ImportError:
    pass
prof = cProfile.Profile() if {profile!r} else None
t0, c0 = time.perf_counter(), time.process_time()
if prof: prof.enable()
"""

EPILOGUE = """
if prof: prof.disable()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
top = ""
if prof:
    s = io.StringIO(); pstats.Stats(prof, stream=s).sort_stats("cumulative").print_stats(12); top = s.getvalue()
out.update(wall_s=round(wall, 2), cpu_s=round(cpu, 2), peak_mib=round(peak, 1))
print(top, file=sys.stderr)
print(json.dumps(out))
"""

FIDUCIALS = """
from aerotri_core.measure import FiducialRequest, measure_fiducials
r = measure_fiducials(FiducialRequest({project!r}, write=False, backend="auto"))
import csv
truth = {{(t["photo"], t["mark"]): np.array([float(t["x"]), float(t["y"])])
         for t in csv.DictReader(open({truth!r}))}}
errs = [float(np.hypot(*(np.array([m.x_px, m.y_px]) - truth[(p.photo, m.mark)]))) for p in r.photos for m in p.marks]
out = {{"scans": len(r.photos), "marks": len(errs), "max_error_px": round(max(errs), 4),
       "orientations": [p.orientation for p in r.photos], "templates": [t.source for t in r.templates]}}
"""

TIES = """
from aerotri_core.measure import TieRequest, match_tie_points
r = match_tie_points(TieRequest({project!r}, backend={backend!r}, write=False))
from test_measure_truth import Truth, tie_errors
peak_before_judge = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
e = tie_errors(Truth({out_dir!r}), r.points)
out = {{"points": len(r.points), "backend": r.backend, "models": len(r.per_model),
       "median_error_px": round(float(np.median(e)), 4), "max_error_px": round(float(np.max(e)), 4),
       "per_model": list(r.per_model.values()), "peak_mib_before_judge": round(peak_before_judge, 1)}}
"""


def child(code: str) -> tuple[dict, float]:
    """Run code in a fresh interpreter with one thread everywhere; (its JSON line, wall s)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"),
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", GDAL_NUM_THREADS="1")
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    if proc.stderr.strip():
        print(proc.stderr, file=sys.stderr)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return (json.loads(lines[-1]) if lines else {}), wall


def _with_marks(project: Path, size_mm: float, line_mm: float) -> Path:
    """A copy of the project file with the renderer's cross written as [camera.fiducial_mark]."""
    text = project.read_text(encoding="utf-8")
    table = f'\n[camera.fiducial_mark]\nshape = "cross"\narm_mm = {size_mm!r}\nline_mm = {line_mm!r}\n'
    out = project.with_name("project_marks.toml")
    head, sep, rest = text.partition("[measurements]")
    out.write_text(head + table + "\n" + sep + rest, encoding="utf-8")
    return out


def run(work: Path, resolution_um: float, profile: bool) -> dict:
    project = work / "project.toml"
    render_s = None
    if not project.is_file():
        print(f"measure_speed: rendering 2 scans at {resolution_um} µm into {work} (minutes) …", file=sys.stderr)
        _, render_s = child(RENDER.format(res=resolution_um, out=str(work)))
    from aerotri_core.raster import open_raster

    with open_raster(work / "scans" / "1001.tif") as r:
        size = (r.width, r.height)
    res_mm = resolution_um / 1000.0
    marks = _with_marks(project, max(2.0, 16 * res_mm), max(0.06, 1.5 * res_mm))  # the renderer's mark
    pre = PRELUDE.format(tests=str(ROOT / "tests" / "core"), profile=profile)
    truth = str(work / "truth_fiducials_px.csv")
    steps = {}
    for name, proj in (("fiducials_shape", marks), ("fiducials_learned", project)):
        steps[name], _ = child(pre + FIDUCIALS.format(project=str(proj), truth=truth) + EPILOGUE)
        print(f"measure_speed: {name}: {steps[name]}", file=sys.stderr)
    for backend in ("cv2", "numpy"):
        steps[f"ties_{backend}"], _ = child(pre + TIES.format(project=str(marks), backend=backend,
                                                              out_dir=str(work)) + EPILOGUE)
        print(f"measure_speed: ties_{backend}: {steps[f'ties_{backend}']}", file=sys.stderr)
    goals = {}
    for name in ("fiducials_shape", "fiducials_learned"):
        s = steps[name]
        per = s["cpu_s"] / max(s["scans"], 1)
        goals[name] = {"goal": f"≤ {GOALS['fiducials_s_per_scan']:g} s per scan (one core)", "cpu_s_per_scan":
                       round(per, 2), "wall_s_per_scan": round(s["wall_s"] / max(s["scans"], 1), 2),
                       "met": per <= GOALS["fiducials_s_per_scan"]}
    for name in ("ties_cv2", "ties_numpy"):
        s = steps[name]
        per = s["cpu_s"] / max(s["models"], 1)
        goals[name] = {"goal": f"≤ {GOALS['ties_s_per_model']:g} s per model (one core)", "cpu_s_per_model":
                       round(per, 2), "wall_s_per_model": round(s["wall_s"] / max(s["models"], 1), 2),
                       "met": per <= GOALS["ties_s_per_model"]}
    peak = max(s["peak_mib"] for s in steps.values())
    goals["memory"] = {"goal": f"peak ≤ {GOALS['peak_mib']:g} MiB", "peak_mib": peak, "met": peak <= GOALS["peak_mib"]}
    return {"scan_px": size, "resolution_um": resolution_um, "render_wall_s": render_s, "steps": steps,
            "goals": goals, "load_average": [round(x, 2) for x in os.getloadavg()]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.measure_speed", description=__doc__.split("\n")[0])
    ap.add_argument("--dir", default="/tmp/aerotri_measure_speed", help="where the scans are rendered (kept)")
    ap.add_argument("--resolution-um", type=float, default=16.0, help="scan resolution (16 µm: 15 000 px)")
    ap.add_argument("--profile", action="store_true", help="print each step's most expensive functions")
    ap.add_argument("--out", help="write the figures (JSON) here too")
    args = ap.parse_args(argv)
    figures = run(Path(args.dir), args.resolution_um, args.profile)
    text = json.dumps(figures, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0 if all(g["met"] for g in figures["goals"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
