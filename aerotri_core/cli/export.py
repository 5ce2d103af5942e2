"""``aerotri export FORMAT RESULT_DIR --out DIR [--project PROJECT.toml]`` (docs/formats.md).

``RESULT_DIR`` is the ``--out`` folder of a run; the arguments become an
:class:`~aerotri_core.formats.ExportRequest` for :func:`~aerotri_core.formats.export_solution`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

NAME = "export"
HELP = "write a result in another tool's format (see export --help)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..formats import EXPORTERS

    p.description = "Write a solution in another tool's format (docs/formats.md)."
    p.add_argument("format", choices=list(EXPORTERS), metavar="FORMAT",
                   help="; ".join(f"{name}: {e.summary}" for name, e in EXPORTERS.items()))
    p.add_argument("result", metavar="RESULT_DIR", help="the --out folder of a run")
    p.add_argument("--out", required=True, help="folder to write into")
    p.add_argument("--project", help="the project file (orthority: interior.yaml and the camera column)")


def request_from_args(args: argparse.Namespace):
    from ..formats import ExportRequest

    return ExportRequest(args.format, Path(args.result), Path(args.out),
                         project=Path(args.project) if args.project else None)


def execute(args: argparse.Namespace) -> int:
    from ..formats import export_solution

    written = export_solution(request_from_args(args))
    print(f"export {args.format}: wrote {', '.join(p.name for p in written)} to {args.out}", file=sys.stderr)
    return 0
