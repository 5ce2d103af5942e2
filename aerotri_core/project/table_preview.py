"""Small reads of a project's tables before there is a project (docs/format.md §2–3).

A form that assembles a project file needs two things from the user's tables: the photo
ids of the image points (to fill the strips) and a camera's calibrated fiducial
coordinates (written into ``[camera.fiducials_mm]``). Both read the tables with
:func:`aerotri_core.project.tables.read_table`, the CSV reader ``read_project`` uses, so the
same files are accepted and the same errors (an :class:`InputError` naming the file, the
line and the column) come back.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import InputError
from .tables import read_table


def natural_key(text: str) -> list:
    """Sort key that puts "998" before "1002" and "S2" before "S10"."""
    return [(0, int(t), t) if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", text) if t]


def photos_in_image_points(path) -> list[str]:
    """The distinct photo ids of an image points table (column ``photo``), naturally sorted.

    :raises InputError: unreadable, or no ``photo`` column.
    """
    table = read_table(Path(path), ["photo"], "image points")
    return sorted({row["photo"] for row in table.rows if row.get("photo")}, key=natural_key)


def read_fiducials_mm(path) -> dict[str, list[float]]:
    """A calibrated fiducial table, columns ``mark,x,y`` or ``mark,x_mm,y_mm`` in millimetres:
    ``{mark: [x_mm, y_mm]}`` in file order.

    :raises InputError: unreadable, a column missing, a cell that is not a finite number, a
        mark given twice, or fewer than two marks.
    """
    path = Path(path)
    table = read_table(path, ["mark"], "calibrated fiducials")
    xcol, ycol = ("x_mm", "y_mm") if "x_mm" in table.columns else ("x", "y")
    missing = [c for c in (xcol, ycol) if c not in table.columns]
    if missing:
        raise InputError(f"{path.name}: the calibrated fiducials lack column(s) {', '.join(missing)}; "
                         f"expected mark,x,y (or mark,x_mm,y_mm) in mm, got {','.join(table.columns)}")
    out: dict[str, list[float]] = {}
    for i in range(len(table.rows)):
        mark = table.text(i, "mark")
        if mark in out:
            raise InputError(f"{table.where(i)}: fiducial mark {mark!r} is given twice")
        out[mark] = [table.number(i, xcol), table.number(i, ycol)]
    if len(out) < 2:
        raise InputError(f"{path.name}: needs at least two calibrated fiducial marks, has {len(out)}")
    return out


def read_distortion_table(path) -> tuple[list[float], list[float]]:
    """A calibration certificate's radial distortion table, columns ``radius_mm,distortion_um``
    (the radius on the film in mm, the distortion there in µm, positive outward), in file order:
    (radii, distortions) for ``[camera] radial_distortion_radius_mm`` / ``radial_distortion_um``.

    :raises InputError: unreadable, a column missing, a cell that is not a finite number, fewer
        than two rows, or radii that do not increase from ≥ 0 (named by file and line).
    """
    path = Path(path)
    table = read_table(path, ["radius_mm", "distortion_um"], "radial distortion")
    radii: list[float] = []
    values: list[float] = []
    for i in range(len(table.rows)):
        r = table.number(i, "radius_mm")
        if r < 0 or (radii and r <= radii[-1]):
            raise InputError(f"{table.where(i)}: the radii must increase from ≥ 0 mm, got {r:g} after "
                             f"{radii[-1] if radii else 'the start'}")
        radii.append(r)
        values.append(table.number(i, "distortion_um"))
    if len(radii) < 2:
        raise InputError(f"{path.name}: the radial distortion table needs at least two rows, has {len(radii)}")
    return radii, values
