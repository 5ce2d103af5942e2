"""``aerotri import odm|dbat|gcpcsv …``: other tools' files → a project (docs/formats.md).

    aerotri import odm gcp_list.txt [--geo geo.txt] --out DIR
        --focal-mm F --pixel-size-mm S --image-size-px W H [--crs CRS] [...]
    aerotri import dbat CONTROL.txt --image-points FILE[:SIGMA_PX] [...] --out DIR
        --focal-mm F --pixel-size-mm S --image-size-px W H [--check ID,ID] [...]
    aerotri import gcpcsv GCPS.csv --out DIR [--input-crs CRS] [--crs CRS]

The arguments become an :class:`~aerotri_core.formats.OdmImport`, ``DbatImport`` or
``GcpCsvImport`` for :func:`~aerotri_core.formats.import_project`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "import"
HELP = "convert other formats into a project (see import --help)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = "Convert other formats into an aerotri project (docs/formats.md)."
    sub = p.add_subparsers(dest="format", required=True, metavar="FORMAT")
    odm = sub.add_parser("odm", help="OpenDroneMap gcp_list.txt [+ geo.txt] → project")
    odm.add_argument("input", metavar="GCP_LIST", help="gcp_list.txt")
    odm.add_argument("--geo", help="geo.txt: camera positions and accuracies → photos.csv")
    dbat = sub.add_parser("dbat", aliases=["photomodeler"], help="DBAT / PhotoModeler tables → project")
    dbat.add_argument("input", metavar="CONTROL", help="control table id,label,X,Y,Z,sX,sY,sZ")
    dbat.add_argument("--image-points", action="append", metavar="FILE[:SIGMA_PX]",
                      help="image points id,image,x,y in pixels, with their sigma; repeat for several files")
    for q in (odm, dbat):
        _common(q)
        cam = q.add_argument_group("camera (pixels → photo mm)")
        cam.add_argument("--focal-mm", type=float, help="focal length (mm)")
        cam.add_argument("--pixel-size-mm", type=float, help="pixel size (mm)")
        cam.add_argument("--image-size-px", type=float, nargs=2, metavar=("W", "H"),
                         help="image width and height (pixels)")
        cam.add_argument("--principal-point-mm", type=float, nargs=2, metavar=("X", "Y"),
                         help="offset from the image centre, x right, y up (aerotri's convention)")
        cam.add_argument("--principal-point-corner-mm", type=float, nargs=2, metavar=("X", "Y"),
                         help="from the top-left corner of the sensor, y down (PhotoModeler's and DBAT's)")
        cam.add_argument("--radial-k", type=float, nargs="+", metavar="K",
                         help="dr = k0 r + k1 r^3 + k2 r^5 + k3 r^7 (mm)")
        cam.add_argument("--decentering-p", type=float, nargs=2, metavar=("P1", "P2"),
                         help="decentering distortion P1 P2 (as [camera] decentering_p)")
        blk = q.add_argument_group("block")
        blk.add_argument("--image-sigma-px", type=float, help="sigma of the image points (odm default 1 px)")
        blk.add_argument("--strip", action="append", metavar="NAME=ID,ID,…",
                         help="a strip, photos in flight order; repeat (default: one strip of all photos)")
        blk.add_argument("--flying-height-m", type=float, help="default: from GNSS heights or the image scale")
        blk.add_argument("--ground-height-m", type=float, help="default: mean height of the control")
        blk.add_argument("--method", choices=["strip", "bundle"], default="bundle",
                         help="[project] method of the project written (default bundle)")
        blk.add_argument("--name", help="[project] name")
        rf = blk.add_mutually_exclusive_group()
        rf.add_argument("--refraction", dest="refraction", action="store_const", const=True,
                        help="correct atmospheric refraction (odm default)")
        rf.add_argument("--no-refraction", dest="refraction", action="store_const", const=False,
                        help="do not (dbat default: DBAT applies none)")
        ec = blk.add_mutually_exclusive_group()
        ec.add_argument("--earth-curvature", dest="earth_curvature", action="store_const", const=True,
                        help="correct earth curvature in a LOCAL project (odm default)")
        ec.add_argument("--no-earth-curvature", dest="earth_curvature", action="store_const", const=False,
                        help="do not (dbat default)")
    gcp = sub.add_parser("gcpcsv", help="GCP CSV with per-point accuracies → control.csv")
    gcp.add_argument("input", metavar="GCP_CSV", help="the GCP table, with a header row")
    gcp.add_argument("--input-crs", help="CRS of the coordinates in the file (default: as given; lon/lat: EPSG:4326)")
    _common(gcp)


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="project folder to write")
    p.add_argument("--crs", help="project CRS (odm: default the file's CRS, or its UTM zone for WGS84; dbat: LOCAL)")
    p.add_argument("--check", metavar="ID,ID", help="control points to hold out as check points")
    p.add_argument("--check-prefix", metavar="PREFIX", help="points whose name starts so are check points")
    p.add_argument("--force", action="store_true", help="replace an existing project.toml / control.csv")


def _tuple(v):
    return None if v is None else tuple(v)


def request_from_args(args: argparse.Namespace):
    """The typed request for :func:`~aerotri_core.formats.import_project`."""
    from ..formats import BlockOptions, DbatImport, GcpCsvImport, OdmImport, PixelCamera
    from ..formats.block import parse_ids, parse_strip
    from ..formats.dbat import split_file_sigma

    common = dict(out_dir=Path(args.out), crs=args.crs or None, check=parse_ids(args.check),
                  check_prefix=args.check_prefix, force=args.force)
    if args.format == "gcpcsv":
        return GcpCsvImport(Path(args.input), input_crs=args.input_crs or None, **common)
    camera = PixelCamera(args.focal_mm, args.pixel_size_mm, _tuple(args.image_size_px),
                         _tuple(args.principal_point_mm), _tuple(args.principal_point_corner_mm),
                         _tuple(args.radial_k), _tuple(args.decentering_p))
    block = BlockOptions(image_sigma_px=args.image_sigma_px, strips=tuple(parse_strip(s) for s in args.strip or ()),
                         flying_height_m=args.flying_height_m, ground_height_m=args.ground_height_m,
                         method=args.method, name=args.name, refraction=args.refraction,
                         earth_curvature=args.earth_curvature)
    if args.format == "odm":
        return OdmImport(Path(args.input), geo=Path(args.geo) if args.geo else None, camera=camera, block=block,
                         **common)
    return DbatImport(Path(args.input), tuple(split_file_sigma(s) for s in args.image_points or ()),
                      camera=camera, block=block, **common)


def request_from_argv(argv: list[str]):
    """The request ``aerotri import ARGV…`` makes (the plugin's tests compare theirs with it)."""
    parser = argparse.ArgumentParser(prog="aerotri import")
    add_arguments(parser)
    return request_from_args(parser.parse_args(list(argv)))


def execute(args: argparse.Namespace) -> int:
    from ..formats import import_project

    result = import_project(request_from_args(args))
    for n in result.notes:
        print(f"import {args.format}: {n}", file=sys.stderr)
    print(f"import {args.format}: wrote {', '.join(p.name for p in result.written)} to {args.out}", file=sys.stderr)
    return 0
