"""The command line (CONTRACT §1): run, validate, simulate, import, export.

Exit 0 solved; 2 bad input; 3 the solution failed. Errors print one line, never a traceback.
"""

from __future__ import annotations

import argparse
import sys

from ..errors import AerotriError


def _progress_printer(quiet: bool):
    if quiet:
        return None
    last = {"msg": None}

    def show(fraction: float, message: str):
        stage = message.split(":")[0]
        if stage != last["msg"]:
            print(f"[{fraction * 100:5.1f} %] {message}", file=sys.stderr, flush=True)
            last["msg"] = stage

    return show


def _run(args) -> int:
    from .. import run
    from .. import write_outputs

    solution = run(args.project, method=args.method, progress=_progress_printer(args.quiet))
    written = write_outputs(solution, args.out)
    if not args.quiet:
        r = solution.report
        chk = r["check_points"]
        line = f"{solution.method}: {r['counts']['points']} points, {r['counts']['photos']} photos"
        if r.get("sigma0") is not None:
            line += f", sigma0 {r['sigma0']:.4f}"
        if chk["n"]:
            line += (f"; check points (n={chk['n']}) RMSE E {chk['rmse_E']:.3f} N {chk['rmse_N']:.3f} "
                     f"H {chk['rmse_H']:.3f} m")
        print(line, file=sys.stderr)
        for w in solution.warnings:
            print(f"warning: {w}", file=sys.stderr)
        print(f"wrote {len(written)} files to {args.out}", file=sys.stderr)
    return 0


def _validate(args) -> int:
    from ..project import read_project
    from ..imaging.refine import refine

    project = read_project(args.project)
    refine(project)
    print(f"{args.project}: valid — {len(project.photos)} photos in {len(project.strips)} strip(s), "
          f"{len(project.image_points.photo)} image points, {len(project.control.point)} control points",
          file=sys.stderr)
    for w in project.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "simulate":
        from ..simulation.simulate import main as simulate_main

        return _guard(lambda: simulate_main(argv[1:]))
    if argv and argv[0] == "measure":
        from .measure import main as measure_main

        return _guard(lambda: measure_main(argv[1:]))
    if argv and argv[0] == "import":
        from ..formats.importers import main as import_main

        return _guard(lambda: import_main(argv[1:]))
    if argv and argv[0] == "export":
        from ..formats.exporters import main as export_main

        return _guard(lambda: export_main(argv[1:]))
    parser = argparse.ArgumentParser(prog="python -m aerotri_core", description="Analytical aerotriangulation")
    sub = parser.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="solve a project and write its outputs")
    r.add_argument("project")
    r.add_argument("--out", required=True, help="output folder")
    r.add_argument("--method", choices=["strip", "bundle"], default=None)
    r.add_argument("--quiet", action="store_true")
    v = sub.add_parser("validate", help="check a project's inputs; runs nothing")
    v.add_argument("project")
    sub.add_parser("simulate", help="make a synthetic strip or block with its truth (see simulate --help)")
    sub.add_parser("measure", help="measure fiducials and tie points on the scans (see measure --help)")
    sub.add_parser("import", help="convert other formats into a project (see import --help)")
    sub.add_parser("export", help="write a result in another tool's format (see export --help)")
    args = parser.parse_args(argv)
    return _guard(lambda: {"run": _run, "validate": _validate}[args.command](args))


def _guard(fn) -> int:
    try:
        return fn()
    except AerotriError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
