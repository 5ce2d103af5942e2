"""aerotri's orthophoto beside orthority's on the same rendered digital-camera photo (issue 12).

    PROJ_DATA=/usr/share/proj .venv/bin/python -m bench.ortho_orthority --oty /tmp/orthvenv/bin/oty

orthority needs rasterio, whose PyPI wheel brings its own GDAL (it must not go into QGIS's
Python): install it into a separate venv (``python3 -m venv /tmp/orthvenv && /tmp/orthvenv/bin/pip
install orthority``) and give its ``oty`` here. The scene: 3 photos of a digital camera (1500 ×
1000 px, 40 µm, f = 35 mm, 1:25 000, radial and decentering distortion, refraction), rendered
with its truth, solved by the bundle, exported with ``aerotri export orthority``; both tools
orthorectify photo 1002 on the true DEM at 1 m; both results are judged against the true
orthophoto on 48-px tiles (shift by one Lucas–Kanade step, correlation) and shown side by side
in ``DIR/aerotri_vs_orthority.png``. Figures into ``DIR/ortho_orthority.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np


def tiles(path: Path, truth: Path) -> dict:
    """Every 48² tile with data against the truth: the orthophoto tests' judge
    (``tests/core/test_ortho.tile_statistics``, one Lucas–Kanade step per tile)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))
    from test_ortho import tile_statistics

    s, c, _ = tile_statistics(path, truth, lambda e, n: np.ones(np.shape(e), bool))
    return {"tiles": int(s.size), "shift_p50_gsd": float(np.median(s)), "shift_p90_gsd": float(np.percentile(s, 90)),
            "corr_min": float(c.min()), "corr_median": float(np.median(c))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--oty", default="/tmp/orthvenv/bin/oty", help="orthority's command line (in its own venv)")
    ap.add_argument("--work", default="/tmp/aerotri_orthority")
    args = ap.parse_args(argv)
    from aerotri_core import run, write_outputs
    from aerotri_core.formats.exporters import main as export_main
    from aerotri_core.ortho import OrthoRequest, orthorectify
    from aerotri_core.simulation.render import RenderOptions, simulate_rendered
    from aerotri_core.simulation.simulate import SimOptions

    work = Path(args.work)
    _, res = simulate_rendered(SimOptions(n_photos=3, camera="digital", image_size_px=(1500, 1000),
                                          pixel_size_mm=0.04, focal_length_mm=35.0, scale=25000.0, noise_um=0.5,
                                          seed=5), RenderOptions(grey_noise_dn=2.0), work / "scene")
    write_outputs(run(res.project_path, method="bundle"), work / "run")
    a = orthorectify(OrthoRequest(res.project_path, work / "run", work / "aerotri", dem=res.dem_path, gsd_m=1.0,
                                  photos=["1002"], edge_mask_mm=0.0))
    assert export_main(["orthority", str(work / "run"), "--out", str(work / "oty_params"), "--project",
                        str(res.project_path)]) == 0
    oty_out = work / "orthority"
    oty_out.mkdir(exist_ok=True)
    cmd = [args.oty, "frame", "--dem", str(res.dem_path), "--int-param", str(work / "oty_params" / "interior.yaml"),
           "--ext-param", str(work / "oty_params" / "exterior.csv"), "--res", "1", "--aligned-pixels",
           "--interp", "bilinear", "--dem-interp", "bilinear", "--out-dir", str(oty_out), "--overwrite",
           str(res.scans["1002"])]
    # rasterio's wheel has its own PROJ and GDAL data: keep ours (PROJ_DATA) out of its way
    env = {k: v for k, v in os.environ.items() if k not in ("PROJ_DATA", "PROJ_LIB", "GDAL_DATA")}
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    print(" ".join(cmd))
    if proc.returncode != 0:
        print(proc.stdout + proc.stderr, file=sys.stderr)
        return proc.returncode
    oty_tif = next(oty_out.glob("*.tif"))
    figures = {"aerotri": tiles(a.photo_rasters["1002"], res.truth_ortho_path),
               "orthority": tiles(oty_tif, res.truth_ortho_path)}
    print(json.dumps(figures, indent=2))
    (work / "ortho_orthority.json").write_text(json.dumps(figures, indent=2))
    _figure(a.photo_rasters["1002"], oty_tif, res.truth_ortho_path, work / "aerotri_vs_orthority.png", figures)
    return 0


def _figure(ours: Path, theirs: Path, truth: Path, png: Path, figures: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from aerotri_core.raster import open_raster, sample

    with open_raster(ours) as m:
        g = m.grid()
        c0, r0, w = g.width // 2 - 150, g.height // 2 - 150, 300  # a 300 m crop in the middle
        a, ok = m.read(c0, r0, w, w)
        e, n = g.centres(c0, r0, w, w)
    with open_raster(theirs) as o:
        og = o.grid()
        b = sample(o, *og.pixel_of(e, n))[0][0]
    with open_raster(truth) as t:
        tv = sample(t, *t.grid().pixel_of(e, n))[0][0]
    fig, ax = plt.subplots(1, 3, figsize=(15, 5.4))
    for axis, img, title in zip(ax, (tv, a[0], b), ("truth (truth_ortho.tif)", "aerotri ortho", "orthority frame")):
        axis.imshow(img, cmap="gray", vmin=0, vmax=255)
        axis.set_title(title)
        axis.set_axis_off()
    fa, fo = figures["aerotri"], figures["orthority"]
    fig.suptitle(f"photo 1002, 1 m: shift p90 aerotri {fa['shift_p90_gsd']:.3f} / orthority "
                 f"{fo['shift_p90_gsd']:.3f} GSD; correlation min {fa['corr_min']:.3f} / {fo['corr_min']:.3f}")
    fig.tight_layout()
    fig.savefig(png, dpi=80)


if __name__ == "__main__":
    raise SystemExit(main())
