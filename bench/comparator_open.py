"""``python -m bench.comparator_open [--dir DIR] [--size 15000] [--views 2]``: the time to open a
project of 15 000 × 15 000 px scans in the comparator dock and the peak memory (issue 19: under
2 s). Not a test.

A scan of ``--size``² px (8-bit grey, tiled 256², DEFLATE, internal overviews — as a scanner
workflow or ``simulate --render`` writes them) is written once into DIR with a smooth texture,
block by block, and reused by later runs; a two-photo project points both photos at it. Then,
in a fresh child process (QGIS offscreen, the packaged plugin from build/ — run ``make
package`` first), the dock opens the project and every view is painted once (``grab()``);
printed: wall time of open + first paint, the tiles read, the resident set before and after
and its peak (``getrusage``). Then the views are zoomed to full resolution at the scan's centre
and panned over 20 view widths (the tile cache keeps memory bounded), with the peak again.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROJECT = """[project]
name = "comparator benchmark"
crs = "EPSG:32616"
method = "strip"

[camera]
focal_length_mm = 152.0
interior_orientation = "affine"

[camera.fiducials_mm]
"1" = [-113.0, 0.0]
"2" = [113.0, 0.0]
"3" = [0.0, 113.0]
"4" = [0.0, -113.0]

[measurements]
image_points = "image_points.csv"
fiducial_marks = "fiducials.csv"

[strip]
photos = ["A", "B"]
flying_height_m = 1500.0
ground_height_m = 0.0

[photos]
images = "scans/{photo}.tif"
"""

CHILD = r"""
import json, os, resource, sys, time
sys.path.insert(0, {build!r})
os.environ["QT_QPA_PLATFORM"] = "offscreen"
from qgis.core import QgsApplication
app = QgsApplication([], True)
app.initQgis()
def rss_mb():
    with open("/proc/self/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024.0
from aerotri.gui.comparator.dock import ComparatorDock
dock = ComparatorDock(None)
dock.n_views.setValue({views})
dock.resize(1400, 820)
dock.show()
app.processEvents()
before = rss_mb()
peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
t0 = time.perf_counter()
ok = dock.open_project({project!r})
for v in dock.views:
    v.grab()
t_open = time.perf_counter() - t0
after = rss_mb()
peak_open = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
tiles = sum(v.tiles_drawn for v in dock.views)
# full resolution, panned across the scan
t1 = time.perf_counter()
for v in dock.views:
    v.set_zoom(1.0, emit=False)
    w = v.viewport().width()
    for k in range(20):
        v.centre_on(1000 + k * w, 7500)
        v.grab()
t_pan = time.perf_counter() - t1
print(json.dumps({{"ok": ok, "open_and_first_paint_s": round(t_open, 3), "tiles_first_paint": tiles,
                  "rss_before_mb": round(before, 1),
                  "peak_rss_before_open_mb": round(peak_before, 1), "rss_after_open_mb": round(after, 1),
                  "peak_rss_open_mb": round(peak_open, 1), "pan_40_paints_full_res_s": round(t_pan, 2),
                  "rss_after_pan_mb": round(rss_mb(), 1),
                  "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)}}))
dock.close_sources()
"""


def make_scan(path: Path, size: int) -> None:
    import numpy as np
    from osgeo import gdal

    gdal.UseExceptions()
    tmp = path.with_suffix(".part.tif")
    options = ["TILED=YES", "BLOCKXSIZE=256", "BLOCKYSIZE=256", "COMPRESS=DEFLATE", "BIGTIFF=IF_SAFER"]
    ds = gdal.GetDriverByName("GTiff").Create(str(tmp), size, size, 1, gdal.GDT_Byte, options)
    band = ds.GetRasterBand(1)
    block = 2048
    rng = np.random.default_rng(1)
    for r0 in range(0, size, block):
        h = min(block, size - r0)
        y = (r0 + np.arange(h))[:, None]
        for c0 in range(0, size, block):
            w = min(block, size - c0)
            x = (c0 + np.arange(w))[None, :]
            img = 128 + 50 * np.sin(x / 97.0) * np.cos(y / 131.0) + 30 * np.sin((x + y) / 23.0)
            img += rng.normal(0, 8, img.shape)
            band.WriteArray(np.clip(img, 0, 255).astype(np.uint8), c0, r0)
    ds.BuildOverviews("AVERAGE", [2, 4, 8, 16, 32, 64])
    ds = None
    os.replace(tmp, path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dir", default="/tmp/aerotri_bench_comparator")
    ap.add_argument("--size", type=int, default=15000)
    ap.add_argument("--views", type=int, default=2)
    args = ap.parse_args(argv)
    folder = Path(args.dir)
    (folder / "scans").mkdir(parents=True, exist_ok=True)
    scan = folder / f"scan_{args.size}.tif"
    if not scan.is_file():
        print(f"writing {scan} ({args.size}² px, once)…", flush=True)
        make_scan(scan, args.size)
    for p in ("A", "B"):
        link = folder / "scans" / f"{p}.tif"
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(scan)
    project = folder / "project.toml"
    project.write_text(PROJECT, encoding="utf-8")
    build = ROOT / "build"
    if not (build / "aerotri" / "gui" / "comparator" / "dock.py").is_file():
        print("build/aerotri is missing or old: run `make package` first", file=sys.stderr)
        return 2
    env = dict(os.environ, PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"))
    code = CHILD.format(build=str(build), views=args.views, project=str(project))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        return 1
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result.update(size_px=args.size, views=args.views)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
