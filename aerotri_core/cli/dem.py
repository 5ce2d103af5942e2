"""``aerotri dem PROJECT --solution RUN_DIR --out DIR …``: the terrain from the solved stereo models.

A thin shell over ``aerotri_core.dem.make_dem``; exit 0 written, 2 bad input, 4 cancelled.
"""

from __future__ import annotations

import argparse
import sys

GDAL_CACHE_BYTES = 256 << 20  # the command owns its process: bound GDAL's block cache

NAME = "dem"
HELP = "a DEM from the solved stereo models of a project's scans (see dem --help)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.description = ("Dense matching of the solved stereo models (successive photos of a strip, across strips "
                      "where they overlap): dem.tif, dem_sigma.tif, dem_count.tif, dem.json, dem.html.")
    ap.add_argument("project", help="project file (TOML) with [photos] images")
    ap.add_argument("--solution", required=True, help="a run folder (photos.csv, report.json)")
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--gsd", type=float, help="DEM cell size (m); default: twice a scan pixel on the ground")
    ap.add_argument("--models", default="auto",
                    help="auto (default), or the pairs to match: LEFT-RIGHT photo ids, comma-separated")
    ap.add_argument("--method", choices=["sgm", "ncc"], default="sgm",
                    help="sgm: OpenCV's semi-global matching (default; ncc where OpenCV is missing); "
                         "ncc: coarse-to-fine correlation in numpy")
    ap.add_argument("--fill", metavar="interpolate|DEM_FILE",
                    help="fill the holes in the stereo area: interpolate, or from a DEM file (dem_fill.tif says how)")
    ap.add_argument("--fiducial-mask-mm", type=float, default=4.0, help="radius left out around each fiducial mark")
    ap.add_argument("--edge-mask-mm", type=float, default=1.0, help="width left out inside the format edge")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def execute(args: argparse.Namespace) -> int:
    from osgeo import gdal

    from ..dem import DemRequest, make_dem

    if gdal.GetCacheMax() > GDAL_CACHE_BYTES:
        gdal.SetCacheMax(GDAL_CACHE_BYTES)
    last: dict[str, str | None] = {"msg": None}

    def show(fraction: float, message: str) -> None:
        if not args.quiet and message != last["msg"]:
            print(f"[{fraction * 100:5.1f} %] {message}", file=sys.stderr, flush=True)
            last["msg"] = message

    res = make_dem(DemRequest(project=args.project, solution=args.solution, out_dir=args.out, gsd_m=args.gsd,
                              models=args.models, method=args.method, fill=args.fill,
                              fiducial_mask_mm=args.fiducial_mask_mm, edge_mask_mm=args.edge_mask_mm),
                   progress=show)
    if not args.quiet:
        lo, hi = res.height_range_m
        print(f"dem: GSD {res.gsd_m:g} m, {len(res.models)} model(s) ({res.method}), coverage {res.coverage:.1%} "
              f"of the stereo area{f', filled {res.filled:.1%}' if res.fill else ''}, heights {lo:.1f} … {hi:.1f} m, "
              f"median σ {res.sigma_median_m:.3g} m -> {args.out}", file=sys.stderr)
        for w in res.warnings:
            print(f"warning: {w}", file=sys.stderr)
    return 0
