"""aerotri's orthophoto of one 15 000² px scan against gdalwarp on the same output grid (issue 26).

    PROJ_DATA=/usr/share/proj .venv/bin/python -m bench.ortho_speed [--source DIR] [--work DIR]
        [--photo 1001] [--repeat 2] [--no-mosaic] [--out FILE]

The source is a rendered 15 µm film block (``aerotri simulate --out DIR --photos 3 --render
--scan-resolution-um 15``: three 16 000² px scans, GSD 0.15 m); with ``--source`` absent it is
rendered into the work folder first (minutes). Its tables, DEM and scans are copied (the source is
never written), the block is solved by the bundle from the rendered measurements, and then, each
in a fresh process, timed (wall, CPU of the process and its threads, peak RSS), ``--repeat`` times
interleaved:

- **aerotri**: ``python -m aerotri_core ortho … --photos PHOTO`` (bilinear; tiled 256², DEFLATE
  with predictor 2 at level 1, an alpha band, BIGTIFF=IF_SAFER, internal AVERAGE overviews; GDAL's cache at
  the command's 256 MB; threads: one per core, GDAL's compression with as many), and the same with
  ``--compress jpeg``.
- **gdalwarp** producing the same grid (``-te``/``-ts`` of aerotri's ``ortho.json``) from the same
  scan: bilinear, ``-et 0.02`` (the same interpolation tolerance in source pixels), ``-dstalpha``,
  the same creation options (``TILED=YES BLOCKXSIZE=256 BLOCKYSIZE=256 COMPRESS=DEFLATE
  PREDICTOR=2 ZLEVEL=1 BIGTIFF=IF_SAFER INTERLEAVE=PIXEL``), then ``gdaladdo -r average`` with the
  same factors and level (``--config ZLEVEL_OVERVIEW 1``). The geometry is given as geolocation
  arrays (GDAL's per-pixel geometry): the ground E, N of every 16th scan pixel from the exact
  chain (``PhotoGeometry.local_on_surface`` on the DEM), in a VRT of the scan with the
  GEOLOCATION metadata domain. Prepared once, not timed in gdalwarp's figure (its time is stated).
  Twice: one thread (as issue 26 measured), and both cores (``-multi -wo NUM_THREADS=2
  -co NUM_THREADS=2``, ``GDAL_NUM_THREADS=2`` for gdaladdo).
- **mosaic**: aerotri's orthophotos of all photos and the mosaic (the issue's 8 min 56 s).

Accuracy: aerotri's orthophoto and gdalwarp's against the rendered truth (tile shifts p90 in GSD,
correlation, on a lattice of tiles), and the interpolation error ``ortho.json`` states. A figure
for docs/benchmark.md; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from aerotri_core.raster.gdal_raster import DEFLATE_LEVEL

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_SOURCE = Path("/tmp/w/b15")
GEOLOC_STEP_PX = 16
CREATION = ["TILED=YES", "BLOCKXSIZE=256", "BLOCKYSIZE=256", "COMPRESS=DEFLATE", "PREDICTOR=2",
            f"ZLEVEL={DEFLATE_LEVEL}", "BIGTIFF=IF_SAFER", "INTERLEAVE=PIXEL"]  # aerotri's defaults
TILE = 48
TILE_STRIDE = 20  # every 20th tile each way: ~500 tiles of a 15 000² orthophoto


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def timed_rusage(cmd: list[str], env: dict) -> dict:
    """Run a command in a fresh process: wall seconds, CPU seconds (user + system, its threads
    included: the child's own ``os.wait4`` usage), peak RSS (MiB), exit code, the tail of stderr."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, ru = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    return {"wall_s": round(wall, 2), "cpu_s": round(ru.ru_utime + ru.ru_stime, 2),
            "peak_rss_mib": round(ru.ru_maxrss / 1024, 1), "exit": proc.returncode,
            "stderr": err.strip().splitlines()[-3:]}


def prepare(source: Path, work: Path, photo: str, env: dict) -> Path:
    """The block in ``work``: tables, DEM, truth and the scans copied; solved (bundle)."""
    b = work / "block"
    if not (b / "run" / "photos.csv").is_file():
        shutil.rmtree(b, ignore_errors=True)
        b.mkdir(parents=True)
        for p in source.iterdir():
            if p.is_file():
                shutil.copy2(p, b / p.name)
        (b / "scans").mkdir()
        for s in (source / "scans").iterdir():
            shutil.copy2(s, b / "scans" / s.name)
        r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(b / "project.toml"), "--out",
                            str(b / "run"), "--method", "bundle"], env=env, cwd=ROOT, capture_output=True, text=True)
        if r.returncode:
            raise SystemExit(f"bench.ortho_speed: solving failed: {r.stderr}")
    return b


def render(work: Path, env: dict) -> Path:
    src = work / "rendered"
    if not (src / "truth_ortho.tif").is_file():
        log("bench.ortho_speed: rendering a 3-photo 15 µm block (minutes)")
        r = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(src), "--photos", "3",
                            "--render", "--scan-resolution-um", "15"], env=env, cwd=ROOT, capture_output=True,
                           text=True)
        if r.returncode:
            raise SystemExit(f"bench.ortho_speed: rendering failed: {r.stderr}")
    return src


def geolocation(block: Path, photo: str, gw: Path) -> tuple[Path, float]:
    """The scan's VRT with geolocation arrays (ground E, N every GEOLOC_STEP_PX scan px, exact chain)."""
    from osgeo import gdal, osr

    from aerotri_core.imaging.surface import DemSurface
    from aerotri_core.project import read_project
    from aerotri_core.results.run_folder import read_run_folder

    t0 = time.perf_counter()
    project = read_project(block / "project.toml")
    solved = read_run_folder(block / "run", project)
    chain = solved.geometries(project, [photo])[photo]
    dem = DemSurface(block / "dem.tif", project.crs)
    scan = project.image_path(photo)
    ds = gdal.Open(str(scan))
    w, h = ds.RasterXSize, ds.RasterYSize
    ds = None
    cs, rs = np.arange(0, w + 1, GEOLOC_STEP_PX, dtype=float), np.arange(0, h + 1, GEOLOC_STEP_PX, dtype=float)
    gc, gr = np.meshgrid(cs, rs)
    lo, hi = dem.range_m()
    local = chain.local_on_surface(np.column_stack([gc.ravel(), gr.ravel()]), solved.frame, dem.heights,
                                   0.5 * (lo + hi))
    enh = solved.frame.crs_from_local(local)
    dem.close()
    gw.mkdir(parents=True, exist_ok=True)
    for k, name in ((0, "x"), (1, "y")):
        d = gdal.GetDriverByName("GTiff").Create(str(gw / f"geo_{name}.tif"), len(cs), len(rs), 1, gdal.GDT_Float64)
        d.GetRasterBand(1).WriteArray(enh[:, k].reshape(gr.shape))
        d.GetRasterBand(1).SetNoDataValue(float("nan"))
        d = None
    vrt = gdal.Translate(str(gw / "scan.vrt"), str(scan), format="VRT")
    srs = osr.SpatialReference()
    srs.SetFromUserInput(project.crs)
    vrt.SetMetadata({"SRS": srs.ExportToWkt(), "X_DATASET": str(gw / "geo_x.tif"), "X_BAND": "1",
                     "Y_DATASET": str(gw / "geo_y.tif"), "Y_BAND": "1", "PIXEL_OFFSET": "0", "LINE_OFFSET": "0",
                     "PIXEL_STEP": str(GEOLOC_STEP_PX), "LINE_STEP": str(GEOLOC_STEP_PX),
                     "GEOREFERENCING_CONVENTION": "TOP_LEFT_CORNER"}, "GEOLOCATION")
    vrt = None
    return gw / "scan.vrt", time.perf_counter() - t0


def gdalwarp_cmds(vrt: Path, grid: dict, gsd: float, crs: str, out: Path, threads: int) -> tuple[list, list]:
    x0, y0, w, h = grid["x0_m"], grid["y0_m"], grid["width"], grid["height"]
    cmd = ["gdalwarp", "-q", "-overwrite", "-geoloc", "-t_srs", crs, "-te", repr(x0), repr(y0 - h * gsd),
           repr(x0 + w * gsd), repr(y0), "-ts", str(w), str(h), "-r", "bilinear", "-et", "0.02", "-dstalpha"]
    for c in CREATION:
        cmd += ["-co", c]
    if threads > 1:
        cmd += ["-multi", "-wo", f"NUM_THREADS={threads}", "-co", f"NUM_THREADS={threads}"]
    cmd += [str(vrt), str(out)]
    from aerotri_core.raster.gdal_raster import overview_factors

    addo = ["gdaladdo", "-q", "-r", "average", "--config", "ZLEVEL_OVERVIEW", str(DEFLATE_LEVEL)]
    if threads > 1:
        addo += ["--config", "GDAL_NUM_THREADS", str(threads)]
    addo += [str(out)] + [str(f) for f in overview_factors(w, h)]
    return cmd, addo


def tile_shifts(raster: Path, truth: Path) -> dict:
    """Tile shifts (GSD) that map ``raster`` onto ``truth`` (the orthophoto tests' judge,
    ``tests/core/test_ortho.tile_statistics``: one Lucas–Kanade step per TILE² tile with data),
    on every TILE_STRIDE-th tile each way; p50 / p90, and the correlations."""
    from aerotri_core.raster import open_raster

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "core"))
    from test_ortho import TILE as JUDGE_TILE
    from test_ortho import tile_statistics

    assert JUDGE_TILE == TILE
    with open_raster(raster) as m:
        g = m.grid()

    def every_stride(e, n):  # the tiles whose first pixel is on the stride, each way
        cols, rows = g.pixel_of(e, n)
        return ((np.floor(cols) // TILE) % TILE_STRIDE == 0) & ((np.floor(rows) // TILE) % TILE_STRIDE == 0)

    s, corrs, _ = tile_statistics(raster, truth, every_stride)
    return {"tiles": len(s), "shift_p50_gsd": round(float(np.median(s)), 4) if s.size else None,
            "shift_p90_gsd": round(float(np.percentile(s, 90)), 4) if s.size else None,
            "corr_min": round(float(np.min(corrs)), 4) if corrs.size else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", type=Path, help=f"a rendered 15 µm block (default {DEFAULT_SOURCE} if there; "
                                                "else rendered into --work)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/aerotri_ortho_speed"))
    ap.add_argument("--photo", default="1001")
    ap.add_argument("--repeat", type=int, default=2, help="interleaved runs of each; the best and all are reported")
    ap.add_argument("--no-mosaic", action="store_true", help="leave out the whole block's orthophotos and mosaic")
    ap.add_argument("--out", type=Path, help="write the figures as JSON here")
    args = ap.parse_args(argv)
    env = dict(os.environ, PYTHONPATH=str(ROOT), PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"),
               GDAL_CACHEMAX="256")
    args.work.mkdir(parents=True, exist_ok=True)
    source = args.source or (DEFAULT_SOURCE if (DEFAULT_SOURCE / "project.toml").is_file() else None)
    if source is None:
        source = render(args.work, env)
    block = prepare(source, args.work, args.photo, env)
    threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)

    def aerotri(out: Path, *extra: str) -> dict:
        shutil.rmtree(out, ignore_errors=True)
        return timed_rusage([sys.executable, "-m", "aerotri_core", "ortho", str(block / "project.toml"),
                             "--solution", str(block / "run"), "--out", str(out), "--dem", str(block / "dem.tif"),
                             "--quiet", *extra], env)

    log("bench.ortho_speed: aerotri, once to know the grid")
    first = aerotri(args.work / "aerotri", "--photos", args.photo)
    if first["exit"]:
        raise SystemExit(f"bench.ortho_speed: aerotri failed: {first['stderr']}")
    report = json.loads((args.work / "aerotri" / "ortho.json").read_text())
    grid, gsd = report["grid"], report["gsd_m"]
    log("bench.ortho_speed: geolocation arrays for gdalwarp")
    vrt, prep_s = geolocation(block, args.photo, args.work / "gdalwarp")
    runs: dict[str, list[dict]] = {"aerotri": [first], "aerotri_jpeg": [], "gdalwarp_1": [], "gdalwarp_2": []}
    crs = report["crs"]
    for i in range(args.repeat):
        log(f"bench.ortho_speed: round {i + 1} of {args.repeat}; load average {os.getloadavg()}")
        if i:
            runs["aerotri"].append(aerotri(args.work / "aerotri", "--photos", args.photo))
        runs["aerotri_jpeg"].append(aerotri(args.work / "aerotri_jpeg", "--photos", args.photo, "--compress", "jpeg"))
        for t in (1, 2):
            out = args.work / "gdalwarp" / f"gw{t}.tif"
            out.unlink(missing_ok=True)
            warp, addo = gdalwarp_cmds(vrt, grid, gsd, crs, out, t)
            a = timed_rusage(warp, env)
            b = timed_rusage(addo, env)
            runs[f"gdalwarp_{t}"].append({"wall_s": round(a["wall_s"] + b["wall_s"], 2),
                                          "cpu_s": round(a["cpu_s"] + b["cpu_s"], 2), "warp": a, "overviews": b,
                                          "peak_rss_mib": max(a["peak_rss_mib"], b["peak_rss_mib"]),
                                          "exit": a["exit"] or b["exit"]})
    mosaic = None
    if not args.no_mosaic:
        log("bench.ortho_speed: every photo and the mosaic")
        mosaic = aerotri(args.work / "mosaic", "--mosaic")
        mreport = json.loads((args.work / "mosaic" / "ortho.json").read_text())
        mosaic.update(grid=mreport["grid"], interpolation=mreport["interpolation"],
                      photos=len(mreport["photos"]))
    log("bench.ortho_speed: accuracy against the truth")
    truth = block / "truth_ortho.tif"
    raster = args.work / "aerotri" / f"ortho_{args.photo}.tif"
    sizes = {"aerotri": raster.stat().st_size,
             "aerotri_jpeg": (args.work / "aerotri_jpeg" / f"ortho_{args.photo}.tif").stat().st_size,
             "gdalwarp": (args.work / "gdalwarp" / "gw1.tif").stat().st_size}
    accuracy = {"aerotri": tile_shifts(raster, truth),
                "gdalwarp": tile_shifts(args.work / "gdalwarp" / "gw1.tif", truth),
                "aerotri_jpeg": tile_shifts(args.work / "aerotri_jpeg" / f"ortho_{args.photo}.tif", truth)}

    def best(key):
        ok = [r for r in runs[key] if not r.get("exit")]
        return min(ok, key=lambda r: r["wall_s"]) if ok else None

    figures = {"machine_load_end": os.getloadavg(), "photo": args.photo, "grid": grid, "gsd_m": gsd,
               "scan_px": report.get("size"), "threads": threads, "interpolation": report["interpolation"],
               "geolocation_prep_s": round(prep_s, 2), "geolocation_step_px": GEOLOC_STEP_PX,
               "runs": runs, "best": {k: best(k) for k in runs}, "mosaic": mosaic, "file_bytes": sizes,
               "accuracy": accuracy}
    a, g1, g2 = figures["best"]["aerotri"], figures["best"]["gdalwarp_1"], figures["best"]["gdalwarp_2"]
    if a and g1:
        figures["ratio_to_gdalwarp_1_thread"] = round(a["wall_s"] / g1["wall_s"], 3)
    if a and g2:
        figures["ratio_to_gdalwarp_2_threads"] = round(a["wall_s"] / g2["wall_s"], 3)
    text = json.dumps(figures, indent=1, default=float)
    if args.out:
        args.out.write_text(text)
    print(summary(figures))
    return 0


def summary(f: dict) -> str:
    def row(name, r):
        if not r:
            return f"  {name:<28} failed"
        return (f"  {name:<28} {r['wall_s']:7.1f} s wall  {r.get('cpu_s', float('nan')):7.1f} s CPU  "
                f"{r.get('peak_rss_mib', float('nan')):6.0f} MiB")

    b = f["best"]
    g = f["grid"]
    i = f["interpolation"]
    lines = [f"orthophoto of photo {f['photo']}: {g['width']} × {g['height']} px at GSD {f['gsd_m']} m "
             f"(best of {len(f['runs']['aerotri'])}; {f['threads']} cores)",
             row("aerotri ortho (deflate)", b["aerotri"]), row("aerotri ortho --compress jpeg", b["aerotri_jpeg"]),
             row("gdalwarp + gdaladdo, 1 thread", b["gdalwarp_1"]),
             row("gdalwarp + gdaladdo, 2 threads", b["gdalwarp_2"]),
             f"  gdalwarp's geolocation arrays (every {f['geolocation_step_px']} px, exact chain): "
             f"{f['geolocation_prep_s']} s to prepare, not counted",
             f"  aerotri / gdalwarp: {f.get('ratio_to_gdalwarp_1_thread')} (1 thread), "
             f"{f.get('ratio_to_gdalwarp_2_threads')} (2 threads)",
             f"  interpolation: largest difference from the exact projection {i['max_error_px']:.4f} px at "
             f"{i['checked_points']} check points (tolerance {i['tolerance_px']} px; table {i['table_error_px']:.4f} "
             f"px; refined blocks {i['refined_blocks']}, exact {i['exact_blocks']})",
             "  files: " + ", ".join(f"{k} {v / 1e6:.0f} MB" for k, v in f["file_bytes"].items())]
    for k, a in f["accuracy"].items():
        lines.append(f"  against the truth, {k}: {a['tiles']} tiles, shift p50 {a['shift_p50_gsd']} p90 "
                     f"{a['shift_p90_gsd']} GSD, correlation ≥ {a['corr_min']}")
    m = f.get("mosaic")
    if m:
        lines.append(f"  every photo ({m['photos']}) and the mosaic ({m['grid']['width']} × {m['grid']['height']}): "
                     f"{m['wall_s']:.1f} s wall, {m['cpu_s']:.1f} s CPU, {m['peak_rss_mib']:.0f} MiB")
    return "\n".join(lines)


if __name__ == "__main__":
    raise SystemExit(main())
