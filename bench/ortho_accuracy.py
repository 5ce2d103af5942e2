"""The figures of docs/design/orthophotos.md: a rendered film strip orthorectified on three surfaces.

    PROJ_DATA=/usr/share/proj .venv/bin/python -m bench.ortho_accuracy [--work DIR]

The scene of tests/core/test_ortho.py (6 photos, 1:10 000, 300 µm scans turned and mirrored,
bundle from scan-px measurements with 3 µm noise); the mosaic on the true DEM, on a TIN of the
solved points and on a constant height, judged with the test's tile statistics.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="/tmp/aerotri_ortho_accuracy")
    args = ap.parse_args(argv)
    from test_ortho import strip_interior, tile_statistics

    from aerotri_core import run, write_outputs
    from aerotri_core.ortho import OrthoRequest, orthorectify
    from aerotri_core.simulation.render import RenderOptions, simulate_rendered
    from aerotri_core.simulation.simulate import SimOptions

    out = Path(args.work)
    shutil.rmtree(out, ignore_errors=True)
    _, res = simulate_rendered(SimOptions(n_photos=6, noise_um=3.0, seed=1963),
                               RenderOptions(scan_resolution_um=300.0, fiducial_style="cross_in_circle",
                                             scan_orientations=("0", "90", "180m", "270", "0m", "90m")), out)
    sol = run(res.project_path, method="bundle")
    write_outputs(sol, out / "run")
    print("check RMSE (m)", {k: round(v, 3) for k, v in sol.report["check_points"].items() if k.startswith("rmse")})
    for name, kw in (("DEM", {"dem": res.dem_path}), ("TIN", {}), ("constant 220 m", {"height_m": 220.0})):
        o = orthorectify(OrthoRequest(res.project_path, out / "run", out / f"o_{name[:3]}", per_photo=False,
                                      mosaic=True, fiducial_mask_mm=4.6, **kw))
        s, c, cov = tile_statistics(o.mosaic, res.truth_ortho_path, strip_interior(out, 2300))
        print(f"{name}: {len(s)} tiles, shift p50 {np.median(s):.3f} p90 {np.percentile(s, 90):.3f} GSD, "
              f"corr min {c.min():.3f} median {np.median(c):.3f}, coverage {cov:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
