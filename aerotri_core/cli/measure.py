"""``aerotri measure fiducials|ties PROJECT …``: automatic measurement on the scans of a project.

Thin shell over ``aerotri_core.measure``: parse, build the request, run, print a summary.
Exit 0 done; 2 bad input (one line on stderr, no traceback); 4 cancelled.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import InputError
from . import measure_control

NAME = "measure"
HELP = "automatic measurement on the scans: fiducial marks, then tie points (see measure --help)"


def _progress(quiet: bool):
    if quiet:
        return None
    last: dict[str, str | None] = {"m": None}

    def show(fraction: float, message: str) -> None:
        if message != last["m"]:
            print(f"[{fraction * 100:5.1f} %] {message}", file=sys.stderr, flush=True)
            last["m"] = message

    return show


def add_arguments(ap: argparse.ArgumentParser) -> None:
    from ..measure.templates import ORIENTATIONS, STYLES

    ap.description = ("Automatic measurement on the scans of a project ([photos] images): fiducial marks, "
                      "then tie points.")
    sub = ap.add_subparsers(dest="what", required=True, metavar="WHAT")
    f = sub.add_parser("fiducials", help="find every fiducial mark on every film scan; write the fiducial table")
    f.add_argument("project", help="the project file (project.toml)")
    f.add_argument("--out-table", help="where to write the fiducial table (default: the project's "
                   "[measurements] fiducial_marks)")
    f.add_argument("--threshold-um", type=float, default=10.0,
                   help="flag marks whose residual of the interior-orientation fit exceeds this (µm, default 10)")
    f.add_argument("--template", default=None,
                   help=f"the mark: {', '.join(STYLES)} (with --mark-size-mm, --line-mm), learn (from the scans), "
                        "or an image file of one mark (centred, orientation 0); default: the camera's "
                        "[camera.fiducial_mark], else learned from the scans")
    f.add_argument("--template-from", metavar="PHOTO:MARK:X,Y",
                   help="cut the template of MARK's kind from photo PHOTO's scan at X,Y (scan px), the mark clicked")
    f.add_argument("--mark-size-mm", type=float, default=2.0, help="size of a built-in mark (mm, default 2)")
    f.add_argument("--line-mm", type=float, default=0.06, help="line width of a built-in mark (mm, default 0.06)")
    f.add_argument("--scan-resolution-um", type=float,
                   help="scan pixel on the film (µm); default: estimated from the scan size")
    f.add_argument("--orientation", default="auto", choices=["auto", *ORIENTATIONS],
                   help="how the scans lie on the scanner: auto (tried: four turns, mirrored or not) or one for all")
    f.add_argument("--first-orientation", default="0", choices=list(ORIENTATIONS),
                   help="with a symmetric mark layout: the orientation of each strip's first scan (default 0)")
    f.add_argument("--search-mm", type=float, default=10.0, help="search radius around each mark's place (mm)")
    f.add_argument("--min-score", type=float, default=0.5, help="least normalised cross-correlation of a mark")
    f.add_argument("--polarity", default="auto", choices=["auto", "bright", "dark"],
                   help="marks brighter or darker than their ground (default: either)")
    f.add_argument("--backend", default="auto", choices=["auto", "cv2", "numpy"],
                   help="OpenCV where it imports (auto), or force one")
    f.add_argument("--quiet", action="store_true", help="no progress and summary")
    t = sub.add_parser("ties", help="match tie points on the scans; add them to the image-point table")
    t.add_argument("project", help="the project file (project.toml); fiducials measured (film)")
    t.add_argument("--per-model", type=int, default=6,
                   help="tie points per model, 6 to 100 (a grid of 3 × ⌈N/3⌉ von Gruber areas; pairs across strips "
                        "get ⌈N/3⌉ along their overlap; default 6)")
    t.add_argument("--out-table", help="where to write the image-point table (default: the project's "
                   "[measurements] image_points)")
    t.add_argument("--template-px", type=int, default=25, help="side of the matching patch (scan px, default 25)")
    t.add_argument("--min-correlation", type=float, default=0.7,
                   help="least correlation of a least-squares match (default 0.7)")
    t.add_argument("--overview-mm", type=float, help="pixel of the overviews that are matched (mm on the photo; "
                   "default: 1/1000 of the format, at least 2 scan pixels)")
    t.add_argument("--id-prefix", default="T", help="prefix of the new point ids (default T: T1, T2, …)")
    t.add_argument("--backend", default="auto", choices=["auto", "cv2", "numpy"],
                   help="auto: SIFT with OpenCV where it imports, else area-based matching in numpy")
    t.add_argument("--quiet", action="store_true", help="no progress and summary")
    measure_control.add_parser(sub)


def _click(text: str | None):
    """``--template-from PHOTO:MARK:X,Y`` → a TemplateClick (None when not given)."""
    if text is None:
        return None
    from ..measure.learn import template_click

    try:
        return template_click(text)
    except InputError as exc:
        raise InputError(f"--template-from: {exc}") from None


def execute(args: argparse.Namespace) -> int:
    if args.what == measure_control.WHAT:
        return measure_control.execute(args, _progress(args.quiet))
    if args.what == "fiducials":
        from ..measure.fiducials import FiducialRequest, measure_fiducials

        for name in ("threshold_um", "mark_size_mm", "line_mm", "search_mm"):
            if not getattr(args, name) > 0:
                raise InputError(f"--{name.replace('_', '-')} must be positive, got {getattr(args, name)}")
        res = measure_fiducials(FiducialRequest(
            project=args.project, template=args.template, template_from=_click(args.template_from),
            orientation=args.orientation,
            first_orientation=args.first_orientation, scan_resolution_um=args.scan_resolution_um,
            mark_size_mm=args.mark_size_mm, line_mm=args.line_mm, search_mm=args.search_mm,
            threshold_um=args.threshold_um, min_score=args.min_score, polarity=args.polarity,
            out_table=args.out_table, backend=args.backend, progress=_progress(args.quiet)))
        if not args.quiet:
            for t in res.templates:
                where = f", from photo {t.photo} at ({t.at_px[0]:.1f}, {t.at_px[1]:.1f})" if t.at_px else ""
                score = f", agreement {t.score:.2f} with its kind" if t.score == t.score else ""
                what = t.shape.shape if t.shape is not None else \
                    (t.template.name if t.template is not None and t.source in ("request", "project") else "")
                note = f"; {t.note}" if t.note else ""
                print(f"marks {', '.join(t.marks)} ({t.kind}): {t.source}{' ' + what if what else ''}{where}{score}"
                      f"{note}", file=sys.stderr)
            for p in res.photos:
                print(f"photo {p.photo}: {len(p.marks)} marks, scan {p.orientation} ({p.orientation_from}), "
                      f"{p.resolution_um:.3f} µm/px, RMS {p.rms_um:.2f} µm", file=sys.stderr)
                if p.orientation_from != "marks":
                    print(f"  orientation {p.orientation}: {p.orientation_note}", file=sys.stderr)
            for photo, mark, r in res.flagged:
                print(f"warning: photo {photo} mark {mark}: residual {r:.1f} µm > {args.threshold_um:g} µm",
                      file=sys.stderr)
            print(f"wrote {res.table_path}", file=sys.stderr)
        return 0
    from ..measure.ties import TieRequest, match_tie_points

    if not 6 <= args.per_model <= 100:
        raise InputError(f"--per-model must be from 6 to 100, got {args.per_model}")
    ties = match_tie_points(TieRequest(
        project=args.project, per_model=args.per_model, backend=args.backend, overview_mm_per_px=args.overview_mm,
        template_px=args.template_px, min_correlation=args.min_correlation, id_prefix=args.id_prefix,
        out_table=args.out_table, progress=_progress(args.quiet)))
    if not args.quiet:
        models = {k: v for k, v in ties.per_model.items() if k not in ties.cross_strip}
        print(f"{len(ties.points)} tie points ({ties.backend}); {ties.kept_rows} rows kept; "
              f"per model: min {min(models.values(), default=0)}; across strips: {len(ties.cross_strip)} pairs, "
              f"min {min(ties.cross_strip.values(), default=0)}", file=sys.stderr)
        for w in ties.warnings:
            print(f"warning: {w}", file=sys.stderr)
        print(f"wrote {ties.table_path}", file=sys.stderr)
    return 0
