"""``aerotri validate PROJECT``: read and check a project's inputs; solves nothing (docs/format.md §1)."""

from __future__ import annotations

import argparse
import sys

NAME = "validate"
HELP = "check a project's inputs; runs nothing"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("project", help="the project file (project.toml)")


def execute(args: argparse.Namespace) -> int:
    from ..imaging.refine import refine
    from ..project import read_project

    project = read_project(args.project)
    refine(project)
    print(f"{args.project}: valid — {len(project.photos)} photos in {len(project.strips)} strip(s), "
          f"{len(project.image_points.photo)} image points, {len(project.control.point)} control points",
          file=sys.stderr)
    for w in project.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0
