"""aerotri_core: analytical aerotriangulation, pure Python (numpy, scipy, pyproj, geographiclib).

The method of El-Assal, "Analytical Aerotriangulation at the University of Illinois"
(Photogrammetric Engineering, 1963), followed step by step, and a rigorous bundle
adjustment. The public entry points::

    from aerotri_core import run, solve, read_project, write_outputs, AerotriError
    solution = run("project.toml", method=None, progress=None, cancel=None)
    solution = solve(read_project("project.toml"), overrides={"reject_blunders": True})
    write_outputs(solution, "out")

Importing the package is cheap: the stages load on the first call.
"""

from __future__ import annotations

from . import _proj_env
from ._version import __version__
from .errors import AerotriError, Cancelled, InputError, SolutionError
from .solution import Solution

_proj_env.configure()


def run(project_path, method=None, progress=None, cancel=None, overrides=None) -> Solution:
    """Read, check and solve a project file; return the :class:`Solution` (nothing is written).

    :param project_path: the project TOML file.
    :param method: ``"strip"`` or ``"bundle"``; None takes ``[project] method``.
    :param progress: ``progress(fraction, message)`` with fraction in [0, 1], or None.
    :param cancel: ``cancel() -> bool``; when it returns True the run raises :class:`Cancelled`.
    :param overrides: values for fields of the project's ``Options`` (``[adjustment]``).
    :raises AerotriError: InputError (exit 2) or SolutionError (exit 3), with a message
        naming the file, row, point or photo.
    """
    from .pipeline import run as _run

    return _run(project_path, method=method, progress=progress, cancel=cancel, overrides=overrides)


def solve(project, method=None, progress=None, cancel=None, overrides=None) -> Solution:
    """Solve a :class:`~aerotri_core.project.Project` already in memory (see :func:`run`).
    The project is not changed."""
    from .pipeline import solve as _solve

    return _solve(project, method=method, progress=progress, cancel=cancel, overrides=overrides)


def read_project(path, method=None):
    """Read and check a project file into a :class:`~aerotri_core.project.Project`."""
    from .project import read_project as _read

    return _read(path, method)


def write_outputs(solution: Solution, out_dir) -> list:
    """Write points.csv, photos.csv, models.csv, image_residuals.csv, report.json, GeoJSON
    (and report.html) into ``out_dir`` atomically; return the paths written."""
    from .results.output import write_outputs as _write

    return _write(solution, out_dir)


__all__ = ["__version__", "run", "solve", "read_project", "write_outputs", "Solution", "AerotriError", "InputError",
           "SolutionError", "Cancelled"]
