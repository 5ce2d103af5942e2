"""Peak memory and time of a DEM from one 15 000 × 15 000 px stereo model (issue 25).

    PROJ_DATA=/usr/share/proj .venv/bin/python -m bench.dem_memory [--work DIR] [--out FILE]

Renders a 2-photo film strip scanned at 16 µm ((230 + 2·5) mm / 0.016 mm = 15 000 px a side;
1:10 000, a scan pixel 0.16 m on the ground; 60 % overlap, 60 m relief), solves it with the
bundle, and makes the DEM of its one model at twice the scan's ground pixel (0.32 m: matching at
full resolution). Each phase runs in a child process; its peak resident memory (``ru_maxrss``)
and wall time are printed and written to ``DIR/dem_memory.json`` (``--out``: also there). GDAL's
block cache is bounded by GDAL_CACHEMAX=256 (MB) as the command line does. The DEM is compared
with the rendered terrain on every 7th cell (NMAD and median of the error, the share within σ).
Not a test: no assertion; the figures go into docs/benchmark.md. ``python -m bench.run --only dem``
runs it as part of the benchmark.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

PHASES = ("render", "solve", "dem")
SCAN_UM = 16.0
DEM_GSD_M = 0.32  # twice the scan's 0.16 m ground pixel


def _child(phase: str, work: Path) -> dict:
    from aerotri_core import run, write_outputs
    from aerotri_core.simulation.render import RenderOptions, render
    from aerotri_core.simulation.simulate import SimOptions, simulate

    sim_options = SimOptions(n_photos=2, overlap=0.6, noise_um=1.0, seed=15000, relief_m=60.0)
    if phase == "render":
        sim = simulate(sim_options, work)
        res = render(sim, sim_options, RenderOptions(scan_resolution_um=SCAN_UM, ortho_gsd_m=0.4, texture_cell_m=1.0,
                                                     dem_spacing_m=10.0, scan_orientations=("0", "180")))
        toml = res.project_path.read_text(encoding="utf-8")  # the rendered control is exact
        res.project_path.write_text(toml.replace("control_xy_m = 0.02", "control_xy_m = 0.001")
                                    .replace("control_h_m = 0.04", "control_h_m = 0.001"), encoding="utf-8")
        return {"scan_size_px": {p: list(s) for p, s in res.scan_size_px.items()}, "scan_gsd_m": res.scan_gsd_m}
    if phase == "solve":
        write_outputs(run(work / "project.toml", method="bundle"), work / "run")
        return {}
    import numpy as np

    from aerotri_core.dem import DemRequest, make_dem
    from aerotri_core.raster import open_raster, sample

    t0 = time.perf_counter()
    res = make_dem(DemRequest(work / "project.toml", work / "run", work / "dem", gsd_m=DEM_GSD_M))
    seconds = time.perf_counter() - t0
    m = res.models[0]
    with open_raster(res.dem) as d, open_raster(res.sigma) as s, open_raster(work / "dem.tif") as truth:
        g, tg = d.grid(), truth.grid()
        errs, sig = [], []
        for r0 in range(0, g.height, 1024):
            h = min(1024, g.height - r0)
            z, ok = d.read(0, r0, g.width, h)
            sg, _ = s.read(0, r0, g.width, h)
            e, n = g.centres(0, r0, g.width, h)
            sl = (slice(None, None, 7), slice(None, None, 7))
            t, tok = sample(truth, *tg.pixel_of(e[sl], n[sl]))
            use = ok[sl] & tok
            errs.append((z[0][sl] - t[0])[use])
            sig.append(sg[0][sl][use])
    err, sig_all = np.concatenate(errs), np.concatenate(sig)
    med = float(np.median(err))
    return {"seconds": round(seconds, 1), "gsd_m": res.gsd_m, "grid": [res.grid.width, res.grid.height],
            "rectified_px": m.pixels, "matched_px": m.matched, "match_level": m.match_level,
            "disparity_px": [round(v, 1) for v in m.disparity_px], "coverage": round(res.coverage, 4),
            "median_error_m": round(med, 4), "nmad_m": round(float(1.4826 * np.median(np.abs(err - med))), 4),
            "within_sigma": round(float(np.mean(np.abs(err) <= sig_all)), 3),
            "sigma_median_m": round(res.sigma_median_m, 4), "backend": m.backend}


def measure(work: Path) -> dict:
    """Every phase in a child process: {phase: {peak_rss_mib, wall_s, …}}."""
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, GDAL_CACHEMAX="256", PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"))
    root = Path(__file__).resolve().parents[1]
    env["PYTHONPATH"] = str(root) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    figures: dict[str, dict] = {}
    for phase in PHASES:
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "bench.dem_memory", "--work", str(work), "--phase", phase],
                              env=env, capture_output=True, text=True, cwd=root)
        if proc.returncode != 0:
            figures[phase] = {"error": (proc.stderr or proc.stdout).strip().splitlines()[-5:]}
            break
        out = json.loads(proc.stdout.strip().splitlines()[-1])
        figures[phase] = {**out, "wall_s": round(time.perf_counter() - t0, 1)}
        print(f"dem bench {phase}: peak RSS {out['peak_rss_mib']} MiB, {figures[phase]['wall_s']} s", file=sys.stderr,
              flush=True)
    (work / "dem_memory.json").write_text(json.dumps(figures, indent=2))
    return figures


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="/tmp/aerotri_dem_bench")
    ap.add_argument("--out", help="also write the figures to this JSON file")
    ap.add_argument("--phase", choices=PHASES, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    work = Path(args.work)
    if args.phase:
        out = _child(args.phase, work)
        out["peak_rss_mib"] = round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)
        print(json.dumps(out))
        return 0
    figures = measure(work)
    if args.out:
        Path(args.out).write_text(json.dumps(figures, indent=2))
    print(json.dumps(figures, indent=2))
    return 0 if all("error" not in f for f in figures.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
