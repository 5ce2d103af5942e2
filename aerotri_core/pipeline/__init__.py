"""``solve``: Project → Solution, and ``run``: project file → Solution. The one entry point
of the CLI and the plugin.

Stages (each a function of plain data): read → refine → frames → strips (relative
orientation, model coordinates, cantilever assembly) → absolute orientation → [bundle]
→ tables and report. Timings per stage go into the report. The input ``Project`` is never
changed: overrides make a copy (``dataclasses.replace``), and warnings go to that copy.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from os import PathLike

from ..bundle.link import bundle_ground, run_bundle, solve_bundle
from ..errors import SolutionError
from ..geometry.frames import LocalFrame, project_origin
from ..imaging.refine import refine
from ..project import Project, read_project
from ..records import AbsoluteSummary, Adjustment, ControlLocal, Ground
from ..results.assemble import solution_from
from ..solution import Solution
from .control import check_area, gnss_origin, has_partial_control, local_control
from .progress import Progress
from .strip_method import form_strips, merge_strips, orient_strips, photo_observations, strip_method

ProgressCallback = Callable[[float, str], None]
CancelCallback = Callable[[], bool]


def run(project_path: str | PathLike, method: str | None = None, progress: ProgressCallback | None = None,
        cancel: CancelCallback | None = None, overrides: dict | None = None) -> Solution:
    """Read, check and solve the project file ``project_path`` (see :func:`solve`)."""
    prog = Progress(progress, cancel)
    prog.stage("read")
    project = read_project(project_path, method)
    return _solve(project, prog, overrides)


def solve(project: Project, method: str | None = None, progress: ProgressCallback | None = None,
          cancel: CancelCallback | None = None, overrides: dict | None = None) -> Solution:
    """Solve a project already read (or built in memory); nothing is written.

    :param method: ``"strip"`` or ``"bundle"``; None keeps ``project.method``.
    :param overrides: values for fields of ``project.options`` (e.g. ``{"reject_blunders": True}``).
    :raises AerotriError: InputError (exit 2) or SolutionError (exit 3), naming the file,
        row, point or photo; Cancelled when ``cancel()`` returned True.
    """
    prog = Progress(progress, cancel)
    prog.stage("read")
    if method is not None:
        project = dataclasses.replace(project, method=method)
    return _solve(project, prog, overrides)


def with_options(project: Project, overrides: dict | None) -> Project:
    """A copy of ``project`` with its own warning list and ``overrides`` applied to its options."""
    options = project.options
    if overrides:
        unknown = sorted(set(overrides) - {f.name for f in dataclasses.fields(options)})
        if unknown:
            raise ValueError(f"unknown option(s): {', '.join(unknown)}")
        options = dataclasses.replace(options, **overrides)
    return dataclasses.replace(project, options=options, warnings=list(project.warnings))


def _solve(project: Project, prog: Progress, overrides: dict | None) -> Solution:
    project = with_options(project, overrides)
    prog.stage("refine")
    refined = refine(project)
    prog.stage("frames")
    frame = LocalFrame(project.crs, project_origin(project.control.enh, gnss_origin(project)))
    if not frame.is_local and frame.area is not None:
        check_area(project, frame)
    control = local_control(project, frame, None)
    try:
        strips, ground, ao, control, stats = strip_method(project, refined, frame, control, prog)
    except SolutionError as exc:
        if project.method != "bundle":
            raise
        project.warnings.append(
            f"the strip method gave no start values ({exc}); the bundle starts from resection and intersection"
        )
        strips, ground = [], None
        ao, stats = AbsoluteSummary(), Adjustment(sigma0=float("nan"), redundancy=0, iterations=0)
    residuals = None
    if project.method == "bundle":
        prog.stage("bundle")
        if ground is None and has_partial_control(project):
            # without the strip method's positions, XY- and Z-only control is completed at the
            # bundle's own: a first solve for the positions only (no statistics), then the one that counts
            prob, _, first = solve_bundle(project, refined, control, None, frame, prog, statistics=False)
            ground = bundle_ground(project, prob, first)
            control = local_control(project, frame, ground)
        ground, stats, residuals = run_bundle(project, refined, control, ground, frame, prog)
    prog.stage("outputs")
    assert ground is not None  # the strip method's, else (method "bundle") the bundle's
    solution = solution_from(project, refined, frame, control, strips, ground, ao, stats, residuals)
    prog.finish()
    solution.report["timings_s"] = {k: round(v, 4) for k, v in prog.timings.items()}
    return solution


__all__ = ["run", "solve", "with_options", "Progress", "ControlLocal", "Ground", "local_control", "strip_method",
           "form_strips", "orient_strips", "merge_strips", "photo_observations"]
