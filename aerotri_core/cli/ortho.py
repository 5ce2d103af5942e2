"""``aerotri ortho PROJECT --solution RUN_DIR --out DIR …``: orthophotos and a mosaic.

A thin shell over ``aerotri_core.ortho.orthorectify``; exit 0 written, 2 bad input or an output
that cannot be written (the fault named: disk full, quota, file size limit, permission).
"""

from __future__ import annotations

import argparse
import signal
import sys

GDAL_CACHE_BYTES = 256 << 20  # the command owns its process: bound GDAL's block cache


NAME = "ortho"
HELP = "orthophotos and a mosaic from a solved project's scans (see ortho --help)"


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.description = "Orthorectify the scans of a solved project (per photo and/or a mosaic)."
    ap.add_argument("project", help="project file (TOML) with [photos] images")
    ap.add_argument("--solution", required=True, help="a run folder (photos.csv, report.json, points.csv)")
    ap.add_argument("--out", required=True, help="output folder")
    surf = ap.add_mutually_exclusive_group()
    surf.add_argument("--dem", help="DEM raster (any CRS GDAL and pyproj know)")
    surf.add_argument("--height", type=float, help="a constant terrain height (m, the project's vertical reference)")
    ap.add_argument("--gsd", type=float, help="output pixel size (m); default: a scan pixel on the ground")
    ap.add_argument("--mosaic", action="store_true", help="also write mosaic.tif and seamlines.geojson")
    ap.add_argument("--no-photos", action="store_true", help="do not write one orthophoto per photo")
    ap.add_argument("--balance", action="store_true", help="gain balancing between the photos of the mosaic")
    ap.add_argument("--photos", nargs="+", metavar="ID", help="only these photos")
    ap.add_argument("--resampling", choices=["bilinear", "cubic"], default="bilinear",
                    help="resampling of the scans (default bilinear)")
    ap.add_argument("--fiducial-mask-mm", type=float, default=4.0,
                    help="radius masked around each fiducial mark (mm; 0: none)")
    ap.add_argument("--edge-mask-mm", type=float, default=1.0,
                    help="width masked inside the format edge (mm; 0: the marks' box or the sensor itself)")
    ap.add_argument("--compress", choices=["deflate", "jpeg"], default="deflate",
                    help="deflate (lossless, default) or jpeg (8-bit scans; YCbCr for RGB; an internal mask)")
    ap.add_argument("--jpeg-quality", type=int, default=90, help="JPEG quality 1-100 (default 90)")
    ap.add_argument("--deflate-level", type=int, default=1,
                    help="DEFLATE level 1-12 (default 1, the fastest; GDAL's default is 6: a few per cent "
                         "smaller files, ten times slower to write)")
    ap.add_argument("--threads", type=int, default=0,
                    help="threads computing and compressing (default 0: one per core)")
    ap.add_argument("--max-pixels", type=float,
                    help="the most pixels the rasters may hold together (default: 16 × the scans', at least 1e9)")
    ap.add_argument("--quiet", action="store_true", help="no progress lines on stderr")


def execute(args: argparse.Namespace) -> int:

    from osgeo import gdal

    from ..ortho import OrthoRequest, orthorectify

    if gdal.GetCacheMax() > GDAL_CACHE_BYTES:
        gdal.SetCacheMax(GDAL_CACHE_BYTES)
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit (ulimit -f) makes the write fail (EFBIG), named, not a kill
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    last: dict[str, str | None] = {"msg": None}

    def show(fraction: float, message: str) -> None:
        if not args.quiet and message != last["msg"]:
            print(f"[{fraction * 100:5.1f} %] {message}", file=sys.stderr, flush=True)
            last["msg"] = message

    res = orthorectify(OrthoRequest(project=args.project, solution=args.solution, out_dir=args.out, dem=args.dem,
                                    height_m=args.height, gsd_m=args.gsd, photos=args.photos,
                                    per_photo=not args.no_photos, mosaic=args.mosaic, balance=args.balance,
                                    resampling=args.resampling, fiducial_mask_mm=args.fiducial_mask_mm,
                                    edge_mask_mm=args.edge_mask_mm, threads=args.threads, compress=args.compress,
                                    jpeg_quality=args.jpeg_quality, deflate_level=args.deflate_level,
                                    max_pixels=args.max_pixels), progress=show)
    if not args.quiet:
        print(f"ortho: GSD {res.gsd_m:g} m, surface: {res.surface}; {len(res.photo_rasters)} photo raster(s)"
              f"{', mosaic.tif, seamlines.geojson' if res.mosaic else ''}, ortho.json -> {args.out} "
              f"(interpolation within {res.interpolation_error_px:.2g} px of the exact projection)", file=sys.stderr)
        for w in res.warnings:
            print(f"warning: {w}", file=sys.stderr)
    return 0
