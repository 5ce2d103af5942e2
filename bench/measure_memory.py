"""``python -m bench.measure_memory [--dir DIR] [--resolution-um 16] [--backend auto]``: peak memory
of automatic measurement on 15 000 × 15 000 px scans (issue 19: < 500 MB). Not a test.

Two film photos of a strip are rendered block by block (``simulate --render``; at 16 µm a
(230 + 10) mm scan is 15 000 px square) once into DIR (kept: later runs reuse it). Then each
step runs in a fresh child process — fiducial measurement, tie-point matching — and its peak
resident set (``getrusage(RUSAGE_SELF).ru_maxrss`` in the child, at its end) and wall time are
printed, with the numbers that show it measured something (marks found, ties matched, their
error against the truth). The scans are read by windows and overviews only (``raster``).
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

RENDER = """
from aerotri_core.simulation.render import RenderOptions, simulate_rendered
from aerotri_core.simulation.simulate import SimOptions
simulate_rendered(SimOptions(n_photos=2, noise_um=2.0, seed=15, overlap=0.6),
                  RenderOptions(scan_resolution_um={res}, scan_orientations=("0", "90m"),
                                fiducial_style="cross"), {out!r})
"""

FIDUCIALS = """
import json, sys
from aerotri_core.measure import FiducialRequest, measure_fiducials
r = measure_fiducials(FiducialRequest({project!r}, template="cross", backend={backend!r}))
import resource
print(json.dumps({{"marks": sum(len(p.marks) for p in r.photos), "orientations": [p.orientation for p in r.photos],
                  "rms_um": [round(p.rms_um, 3) for p in r.photos],
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}}))
"""

TIES = """
import json, sys
sys.path.insert(0, {tests!r})
import numpy as np
from aerotri_core.measure import TieRequest, match_tie_points
r = match_tie_points(TieRequest({project!r}, backend={backend!r}))
from test_measure_truth import Truth, tie_errors
import resource
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # before the judge's own reading
e = tie_errors(Truth({out!r}), r.points)
print(json.dumps({{"points": len(r.points), "backend": r.backend, "median_error_px": float(np.median(e)),
                  "per_model": list(r.per_model.values()), "peak_rss_mb": peak}}))
"""


def child(code: str) -> tuple[dict, float]:
    """Run code in a fresh interpreter; (its JSON line, wall s). Each step reports its own peak RSS
    (``getrusage(RUSAGE_SELF).ru_maxrss`` at its end)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"))
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(proc.stderr)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    return (json.loads(lines[-1]) if lines else {}), wall


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.measure_memory", description=__doc__.split("\n")[0])
    ap.add_argument("--dir", default="/tmp/aerotri_measure_bench", help="where the scans are rendered (kept)")
    ap.add_argument("--resolution-um", type=float, default=16.0, help="scan resolution (16 µm: 15 000 px)")
    ap.add_argument("--backend", default="auto", choices=["auto", "cv2", "numpy"])
    args = ap.parse_args(argv)
    out = Path(args.dir)
    project = out / "project.toml"
    if not project.is_file():
        print(f"rendering 2 scans at {args.resolution_um} µm into {out} (block-wise; minutes) …", file=sys.stderr)
        _, wall = child(RENDER.format(res=args.resolution_um, out=str(out)))
        print(f"  rendered in {wall:.0f} s", file=sys.stderr)
    fid, wall_f = child(FIDUCIALS.format(project=str(project), backend=args.backend))
    print(f"fiducials: {fid}; {wall_f:.1f} s", file=sys.stderr)
    ties, wall_t = child(TIES.format(project=str(project), backend=args.backend, out=str(out),
                                     tests=str(ROOT / "tests" / "core")))
    print(f"ties: {ties}; {wall_t:.1f} s", file=sys.stderr)
    from aerotri_core.raster import open_raster

    with open_raster(out / "scans" / "1001.tif") as r:
        size = (r.width, r.height)
    print(json.dumps({"scan_px": size, "fiducials": fid, "ties": ties,
                      "wall_s": [round(wall_f, 1), round(wall_t, 1)]}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
