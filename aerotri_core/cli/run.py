"""``aerotri run PROJECT --out DIR``: solve a project and write its outputs (docs/format.md §1)."""

from __future__ import annotations

import argparse
import sys

NAME = "run"
HELP = "solve a project and write its outputs"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("project", help="the project file (project.toml)")
    p.add_argument("--out", required=True, help="output folder (written atomically)")
    p.add_argument("--method", choices=["strip", "bundle"], default=None,
                   help="strip: El-Assal's strip method; bundle: the bundle adjustment (default: [project] method)")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _progress_printer(quiet: bool):
    if quiet:
        return None
    last: dict[str, str | None] = {"msg": None}

    def show(fraction: float, message: str):
        stage = message.split(":")[0]
        if stage != last["msg"]:
            print(f"[{fraction * 100:5.1f} %] {message}", file=sys.stderr, flush=True)
            last["msg"] = stage

    return show


def execute(args: argparse.Namespace) -> int:
    from .. import run, write_outputs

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
