"""Recording a point measured by a person (the comparator dock): its image positions into the
image-point table and, for control, its ground coordinates into the control table — atomically.

``record_point(RecordRequest) -> RecordResult``. The image-point rows of the point on the photos
given are replaced (other rows are kept as they are, extra columns included); rows written here
carry ``source = manual`` (``measure ties`` keeps every row whose source is not ``auto``). With
``ground_enh`` the control row of the point is replaced or added, the coordinates written with
``repr`` (full precision, as typed). Both tables are written in one staged step per folder
(``atomic.write_text_files``): a failure leaves both as they were.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import write_text_files
from ..errors import InputError
from ..project.tables import read_table
from .scans import existing_image_points, read_scan_project

MANUAL = "manual"
POINT_TYPES = ("XYZ", "XY", "Z", "CHECK", "TIE")


@dataclass
class RecordRequest:
    """:param observations: photo → (x, y) scan px (x = column, y = row, origin top-left corner).
    :param ground_enh: (E, N, H) in the project CRS; None: a tie point (no control row).
    :param point_type: the control type (XYZ, XY, Z, CHECK)."""

    project: str | Path
    point: str
    observations: dict[str, tuple[float, float]]
    ground_enh: tuple[float, float, float] | None = None
    point_type: str = "XYZ"


@dataclass
class RecordResult:
    image_points_path: Path
    control_path: Path | None
    replaced_rows: int = 0
    written: list[Path] = field(default_factory=list)


def _csv(columns: list[str], rows: list[dict[str, str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([r.get(c, "") for c in columns])
    return buf.getvalue()


def record_point(request: RecordRequest) -> RecordResult:
    """Write one measured point into the project's tables (see the module docstring)."""
    req = request
    point = str(req.point).strip()
    if not point:
        raise InputError("record point: the point id is empty")
    if not req.observations:
        raise InputError(f"point {point}: no image positions to record")
    scans = read_scan_project(req.project)
    for photo, (x, y) in req.observations.items():
        if photo not in scans.photo_camera:
            raise InputError(f"point {point}: photo {photo!r} is not in the project's strips")
        if not (math.isfinite(x) and math.isfinite(y)):
            raise InputError(f"point {point}, photo {photo}: the position is not a number")
    if req.ground_enh is not None:
        if req.point_type not in POINT_TYPES[:4]:
            raise InputError(f"point {point}: type {req.point_type!r} is not one of XYZ, XY, Z, CHECK")
        if not all(math.isfinite(v) for v in req.ground_enh):
            raise InputError(f"point {point}: the ground coordinates are not numbers")
        if scans.control_path is None:
            raise InputError(f"{scans.path.name}: no [control] file to write point {point} into")

    old = existing_image_points(scans.image_points_path)
    columns = list(old.columns) + (["source"] if "source" not in old.columns else [])
    keep = [r for r in old.rows if not (r["point"] == point and r["photo"] in req.observations)]
    replaced = len(old.rows) - len(keep)
    for photo, (x, y) in req.observations.items():
        keep.append({"photo": photo, "point": point, "x": f"{float(x):.4f}", "y": f"{float(y):.4f}",
                     "source": MANUAL})
    files: dict[Path, dict[str, str]] = {}
    files.setdefault(scans.image_points_path.parent, {})[scans.image_points_path.name] = _csv(columns, keep)

    control_path = None
    if req.ground_enh is not None:
        control_path = scans.control_path
        if control_path is None:
            raise InputError(f"{scans.path}: [control] file is not given; a control point needs the control table")
        if control_path.is_file():
            t = read_table(control_path, ["point", "E", "N", "H"], "control")
            ccols, crows = list(t.columns), [r for r in t.rows if r["point"] != point]
        else:
            ccols, crows = ["point", "E", "N", "H", "type"], []
        if "type" not in ccols:
            ccols.append("type")
        e, n, h = (float(v) for v in req.ground_enh)
        crows.append({"point": point, "E": repr(e), "N": repr(n), "H": repr(h), "type": req.point_type})
        files.setdefault(control_path.parent, {})[control_path.name] = _csv(ccols, crows)
    written: list[Path] = []
    for folder, named in files.items():
        written += write_text_files(folder, named)
    return RecordResult(scans.image_points_path, control_path, replaced, written)
