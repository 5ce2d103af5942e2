"""``aerotri new PROJECT.toml --scans "scans/*.tif" …``: a project from a folder of scans (docs/format.md §1.8).

A thin shell over ``aerotri_core.project.new.new_project``: the options become a
``NewProjectRequest`` (the certificate's tables read by ``project.table_preview``).
"""

from __future__ import annotations

import argparse
import sys

NAME = "new"
HELP = "a new project from a folder of scans, the camera certificate and a flight index (see new --help)"


def _pair(text: str) -> tuple[float, float]:
    try:
        x, y = (float(t) for t in text.replace(";", ",").split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers X,Y, got {text!r}") from None
    return x, y


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("Write a project file for a folder of film scans: photo ids from the file names, strips "
                     "from the file order or a flight index, the camera from its calibration certificate. The "
                     "fiducial, image-point and control tables are made later by measuring (aerotri measure, "
                     "the comparator dock).")
    p.add_argument("project", help="the project file to write (project.toml)")
    p.add_argument("--scans", required=True,
                   help='the scans: a glob pattern in quotes ("scans/*.tif") or a folder; one per photo, the id '
                        "is the file name without its extension")
    p.add_argument("--crs", required=True, help="CRS of the control and the outputs (EPSG:…, WKT, PROJ) or LOCAL")
    p.add_argument("--name", help="[project] name (default: the project folder's name)")
    p.add_argument("--method", choices=["strip", "bundle"], default="strip", help="[project] method")
    cam = p.add_argument_group("camera (the calibration certificate)")
    cam.add_argument("--focal-length-mm", type=float, required=True, help="calibrated focal length (mm)")
    cam.add_argument("--principal-point-mm", type=_pair, default=(0.0, 0.0), metavar="X,Y",
                     help="principal point from the fiducial centre (mm, photo axes)")
    cam.add_argument("--fiducials-mm", required=True, metavar="CSV",
                     help="calibrated fiducial coordinates: mark,x,y (or mark,x_mm,y_mm) in mm")
    cam.add_argument("--distortion", metavar="CSV", help="radial distortion table: radius_mm,distortion_um")
    cam.add_argument("--interior-orientation", choices=["affine", "similarity", "projective"], default="affine",
                     help="scan px → fiducial mm model (default affine)")
    fl = p.add_argument_group("flight")
    fl.add_argument("--flight-index", metavar="CSV",
                    help="approximate photo centres photo,E,N[,H][,strip] in flight order (the index map): the "
                         "strips, and photos.csv with their sigma")
    fl.add_argument("--index-sigma-xy-m", type=float, default=50.0, help="the index centres' sigma E, N (m)")
    fl.add_argument("--index-sigma-h-m", type=float, default=30.0, help="the index centres' sigma H (m)")
    fl.add_argument("--flying-height-m", type=float, help="above the vertical datum (default: mean H of the index)")
    fl.add_argument("--ground-height-m", type=float, default=0.0, help="mean terrain height (m)")
    fl.add_argument("--strip-break-deg", type=float, default=60.0,
                    help="a turn of the flight line by more than this starts a new strip (index without strip)")
    p.add_argument("--force", action="store_true", help="replace an existing project.toml / photos.csv")


def execute(args: argparse.Namespace) -> int:
    from ..project.new import Certificate, NewProjectRequest, new_project
    from ..project.table_preview import read_distortion_table, read_fiducials_mm

    radii, values = read_distortion_table(args.distortion) if args.distortion else (None, None)
    certificate = Certificate(
        focal_length_mm=args.focal_length_mm, fiducials_mm=read_fiducials_mm(args.fiducials_mm),
        principal_point_mm=args.principal_point_mm, radial_distortion_radius_mm=radii,
        radial_distortion_um=values, interior_orientation=args.interior_orientation)
    result = new_project(NewProjectRequest(
        project=args.project, scans=args.scans, crs=args.crs, camera=certificate, name=args.name,
        method=args.method, flight_index=args.flight_index, index_sigma_xy_m=args.index_sigma_xy_m,
        index_sigma_h_m=args.index_sigma_h_m, flying_height_m=args.flying_height_m,
        ground_height_m=args.ground_height_m, strip_break_deg=args.strip_break_deg, force=args.force))
    print(f"new: {result.project_path} — {len(result.photos)} photos in {len(result.strips)} strip(s); wrote "
          f"{', '.join(p.name for p in result.written)}", file=sys.stderr)
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    return 0
