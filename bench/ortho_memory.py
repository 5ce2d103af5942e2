"""Peak memory of rendering and orthorectifying a 10 000 × 10 000 px film scan (issue 12).

    PROJ_DATA=/usr/share/proj .venv/bin/python -m bench.ortho_memory [--work DIR] [--mosaic]

Renders a 2-photo strip of film scans at 24 µm ((230 + 2·5) mm / 0.024 mm = 10 000 px a side),
solves it with the bundle from the true measurements, and orthorectifies photo 1001 (and with
``--mosaic`` also both photos into a mosaic) at the native GSD (0.24 m). Each phase runs in a
child process; its peak resident memory (``ru_maxrss``) and wall time are printed and written to
``DIR/ortho_memory.json``. GDAL's block cache is bounded by GDAL_CACHEMAX=256 (MB) as the
command line does. Not a test: no assertion, a figure for docs/benchmark.md.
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

PHASES = ("render", "solve", "ortho")


def _child(phase: str, work: Path, mosaic: bool) -> None:
    from aerotri_core import run, write_outputs
    from aerotri_core.simulation.render import RenderOptions, render
    from aerotri_core.simulation.simulate import SimOptions, simulate

    sim_options = SimOptions(n_photos=2, overlap=0.6, noise_um=2.0, seed=10000, points_per_model=15)
    if phase == "render":
        sim = simulate(sim_options, work)
        res = render(sim, sim_options, RenderOptions(scan_resolution_um=24.0, ortho_gsd_m=0.48, texture_cell_m=1.5,
                                                     dem_spacing_m=10.0, scan_orientations=("90", "0m")))
        print(json.dumps({p: list(s) for p, s in res.scan_size_px.items()}))
    elif phase == "solve":
        write_outputs(run(work / "project.toml", method="bundle"), work / "run")
    else:
        from aerotri_core.ortho import OrthoRequest, orthorectify

        res = orthorectify(OrthoRequest(work / "project.toml", work / "run", work / "ortho", dem=work / "dem.tif",
                                        photos=None if mosaic else ["1001"], per_photo=not mosaic, mosaic=mosaic,
                                        fiducial_mask_mm=5.0))
        print(json.dumps({"gsd_m": res.gsd_m, "grid": [res.grid.width, res.grid.height],
                          "coverage": res.coverage}))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="/tmp/aerotri_ortho_bench")
    ap.add_argument("--mosaic", action="store_true", help="orthorectify both photos into a mosaic")
    ap.add_argument("--phase", choices=PHASES, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    work = Path(args.work)
    if args.phase:
        _child(args.phase, work, args.mosaic)
        print(json.dumps({"peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}))
        return 0
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, GDAL_CACHEMAX="256", PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"))
    figures = {}
    for phase in PHASES:
        t0 = time.perf_counter()
        cmd = [sys.executable, "-m", "bench.ortho_memory", "--work", str(work), "--phase", phase]
        if args.mosaic:
            cmd.append("--mosaic")
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        lines = proc.stdout.strip().splitlines()
        figures[phase] = {"peak_rss_mib": json.loads(lines[-1])["peak_rss_mib"],
                          "wall_s": round(time.perf_counter() - t0, 1), "out": lines[:-1]}
        print(f"{phase}: peak RSS {figures[phase]['peak_rss_mib']} MiB, {figures[phase]['wall_s']} s  "
              f"{' '.join(lines[:-1])}", flush=True)
    (work / "ortho_memory.json").write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
