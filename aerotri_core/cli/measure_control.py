"""``aerotri measure control PROJECT --reference ORTHO --dem DEM …``: ground control from a modern
orthophoto and a DEM (docs/format.md §10.7).

A thin shell over ``aerotri_core.georef.control_from_reference``, hooked into ``measure``'s
sub-commands (``cli.measure``): parse, build the request, run, print the summary per photo.
Exit 0 written; 2 bad input; 3 a photo keeps too few points or the block cannot be solved.
"""

from __future__ import annotations

import argparse
import sys

WHAT = "control"
HELP = "control points from a modern orthophoto and a DEM (no surveyed point needed)"


def add_parser(sub) -> None:
    """The ``control`` sub-command of ``measure``."""
    c = sub.add_parser(WHAT, help=HELP, description=(
        "Ground control from a reference orthophoto and a DEM: orthophotos of the approximate block (the "
        "photos file's positions, levelled by a prior, scaled on the DEM) matched to the reference, cast back "
        "into the scans and refined there; changed ground rejected by RANSAC and the bundle's data snooping; "
        "repeated until nothing changes. Writes control rows (source = auto) and their image points."))
    c.add_argument("project", help="the project file (project.toml): approximate positions in its photos file, "
                   "tie points in its image-point table")
    c.add_argument("--reference", required=True, help="the reference orthophoto (GeoTIFF or any raster GDAL reads, "
                   "any CRS)")
    c.add_argument("--dem", required=True, help="the DEM (any CRS GDAL and pyproj read): the control's heights")
    c.add_argument("--per-photo", type=int, default=30, help="candidate points sought per photo (default 30)")
    c.add_argument("--reference-sigma-m", type=float,
                   help="the reference's accuracy in E and N (m; default: one of its pixels)")
    c.add_argument("--dem-sigma-m", type=float, help="the DEM's accuracy (m; default 2)")
    c.add_argument("--out-control", help="the control table to write (default: the project's [control] file)")
    c.add_argument("--out-table", help="the image-point table to write (default: the project's "
                   "[measurements] image_points)")
    c.add_argument("--template-px", type=int, default=41, help="side of the matching patch, reference pixels "
                   "(odd; default 41)")
    c.add_argument("--min-correlation", type=float, default=0.6,
                   help="least correlation of the least-squares match in the scan (default 0.6)")
    c.add_argument("--max-rounds", type=int, default=5, help="matching and solving rounds at most (default 5)")
    c.add_argument("--id-prefix", default="R", help="prefix of the new point ids (default R: R1, R2, …)")
    c.add_argument("--backend", default="auto", choices=["auto", "cv2", "numpy"],
                   help="auto: SIFT as a second opinion where OpenCV imports; numpy: without")
    c.add_argument("--quiet", action="store_true", help="no progress and summary")


def execute(args: argparse.Namespace, progress) -> int:
    from ..georef import ControlRequest, control_from_reference

    res = control_from_reference(ControlRequest(
        project=args.project, reference=args.reference, dem=args.dem, per_photo=args.per_photo,
        reference_sigma_m=args.reference_sigma_m, dem_sigma_m=args.dem_sigma_m, out_control=args.out_control,
        out_table=args.out_table, template_px=args.template_px, min_correlation=args.min_correlation,
        max_rounds=args.max_rounds, id_prefix=args.id_prefix, backend=args.backend, progress=progress))
    if not args.quiet:
        print(f"control from the reference: {res.levelling}", file=sys.stderr)
        for s in res.per_photo.values():
            print(f"photo {s.photo}: {s.candidates} candidates, {s.found} found, {s.kept} kept, {s.rejected} rejected"
                  f"{'; aligned by ' + s.alignment if s.alignment else ''}", file=sys.stderr)
        kept = len(res.kept)
        print(f"{kept} control points kept, {len(res.points) - kept} rejected ({res.backend}), {res.rounds} round(s)",
              file=sys.stderr)
        for w in res.warnings:
            print(f"warning: {w}", file=sys.stderr)
        print(f"wrote {res.control_path} and {res.table_path}", file=sys.stderr)
    return 0
