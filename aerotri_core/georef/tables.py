"""The project's control and image-point tables as this step reads and writes them.

Rows are kept as text, exactly as they were written, except the rows of an earlier run of this
step: the control rows whose ``source`` is ``auto`` and the image-point rows of those points
whose ``source`` is ``auto``. Those are replaced; every other row — a person's, an import's,
the tie points of ``measure ties`` (``source = auto`` but not a control point) — stays as it is,
its cells, quoting aside, unchanged. Columns are added where the new rows need them
(``sigma_E``, ``sigma_N``, ``sigma_H``, ``source``, ``use``, ``reason`` in the control table;
``source``, ``use`` in the image-point table), empty for the old rows (empty ``use``: in use;
empty ``source``: a person's).

``solve_files`` writes a copy of the project (a project file with absolute paths and the two
tables) into a work folder, so that each round solves exactly what ``aerotri run`` will read.
``read_auto_control(project)`` reads the automatic control back with its image positions and
states: what the comparator dock shows a person.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import write_text_files
from ..errors import InputError
from ..project.document import load_document, with_absolute_paths
from ..project.tables import read_table
from ..project.toml_writer import dumps
from .request import AUTO, AutoControlPoint, AutoObservation

CONTROL_NEEDED = ["point", "E", "N", "H", "type"]
CONTROL_ADDED = ["sigma_E", "sigma_N", "sigma_H", "source", "use", "reason"]
IMAGE_NEEDED = ["photo", "point", "x", "y"]
IMAGE_ADDED = ["source", "use"]


@dataclass
class ProjectTables:
    """The two tables with the rows this step keeps, and where they are written."""

    project_path: Path
    document: dict
    control_path: Path  # where the control table is written
    control_columns: list[str]
    control_rows: list[dict[str, str]]  # kept as they are
    image_path: Path
    image_columns: list[str]
    image_rows: list[dict[str, str]]
    replaced_points: set[str]  # the points of an earlier run of this step (their rows are replaced)

    def used_ids(self) -> set[str]:
        return {r["point"] for r in self.control_rows} | {r["point"] for r in self.image_rows}


def _rows_of(path: Path, needed: list[str], what: str) -> tuple[list[str], list[dict[str, str]]]:
    t = read_table(path, needed, what)
    return list(t.columns), [dict(r) for r in t.rows]


def read_tables(project_path, out_control=None, out_table=None) -> ProjectTables:
    """The project's tables (or ``out_control`` / ``out_table`` where those files exist)."""
    project_path = Path(project_path)
    doc = load_document(project_path)
    base = project_path.parent
    ctrl = doc.get("control", {}).get("file")
    meas = doc.get("measurements", {}).get("image_points")
    if not isinstance(ctrl, str) and out_control is None:
        raise InputError(f"{project_path.name}: [control] file is not given; the automatic control needs a control "
                         "table (an empty one with the header point,E,N,H,type will do)")
    if not isinstance(meas, str):
        raise InputError(f"{project_path.name}: [measurements] image_points is not given")
    control_path = Path(out_control) if out_control is not None else base / ctrl
    image_path = Path(out_table) if out_table is not None else base / meas
    read_control = control_path if control_path.is_file() else (base / ctrl if isinstance(ctrl, str) else None)
    if read_control is not None and read_control.is_file():
        c_cols, c_rows = _rows_of(read_control, CONTROL_NEEDED, "control")
    else:
        c_cols, c_rows = list(CONTROL_NEEDED), []
    i_cols, i_rows = _rows_of(image_path if image_path.is_file() else base / meas, IMAGE_NEEDED, "image points")
    replaced = {r["point"] for r in c_rows if r.get("source", "") == AUTO}
    c_rows = [r for r in c_rows if r.get("source", "") != AUTO]
    i_rows = [r for r in i_rows if not (r.get("source", "") == AUTO and r["point"] in replaced)]
    return ProjectTables(project_path, doc, control_path, c_cols, c_rows, image_path, i_cols, i_rows, replaced)


def _csv(columns: list[str], rows: list[dict]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([r.get(c, "") for c in columns])
    return buf.getvalue()


def _num(v: float, decimals: int) -> str:
    return "" if v is None or not math.isfinite(v) else f"{v:.{decimals}f}"


def control_rows(points: list[AutoControlPoint]) -> list[dict[str, str]]:
    out = []
    for p in points:
        out.append({"point": p.point, "E": _num(p.enh[0], 4), "N": _num(p.enh[1], 4), "H": _num(p.enh[2], 4),
                    "type": "XYZ", "sigma_E": _num(p.sigma_m[0], 4), "sigma_N": _num(p.sigma_m[1], 4),
                    "sigma_H": _num(p.sigma_m[2], 4), "source": AUTO, "use": "1" if p.use else "0",
                    "reason": p.reason})
    return out


def image_rows(points: list[AutoControlPoint]) -> list[dict[str, str]]:
    out = []
    for p in points:
        for photo, o in p.observations.items():
            if o.xy_px is None:
                continue
            out.append({"photo": photo, "point": p.point, "x": f"{o.xy_px[0]:.4f}", "y": f"{o.xy_px[1]:.4f}",
                        "source": AUTO, "use": "1" if (o.use and p.use) else "0"})
    return out


def _with(columns: list[str], added: list[str]) -> list[str]:
    return list(columns) + [c for c in added if c not in columns]


def table_texts(tables: ProjectTables, points: list[AutoControlPoint],
                extra_control: list[dict] | None = None) -> tuple[str, str]:
    """(control table, image-point table) as CSV text: the kept rows, then the new ones."""
    c_cols = _with(tables.control_columns, CONTROL_ADDED)
    i_cols = _with(tables.image_columns, IMAGE_ADDED)
    control = _csv(c_cols, tables.control_rows + (extra_control or []) + control_rows(points))
    image = _csv(i_cols, tables.image_rows + image_rows(points))
    return control, image


def solve_files(tables: ProjectTables, points: list[AutoControlPoint], folder: Path,
                extra_control: list[dict] | None = None) -> Path:
    """A copy of the project in ``folder`` (absolute paths; the tables with ``points``) to solve."""
    folder.mkdir(parents=True, exist_ok=True)
    control, image = table_texts(tables, points, extra_control)
    (folder / "control.csv").write_text(control, encoding="utf-8")
    (folder / "image_points.csv").write_text(image, encoding="utf-8")
    doc = with_absolute_paths(tables.document, tables.project_path.parent)
    doc.setdefault("control", {})["file"] = str(folder / "control.csv")
    doc.setdefault("measurements", {})["image_points"] = str(folder / "image_points.csv")
    photos = doc.get("photos")
    if isinstance(photos, dict) and isinstance(photos.get("images"), str):
        photos["images"] = str(tables.project_path.parent / photos["images"])
    path = folder / "project.toml"
    path.write_text(dumps(doc), encoding="utf-8")
    return path


def write_tables(tables: ProjectTables, points: list[AutoControlPoint]) -> tuple[Path, Path]:
    """Both tables, each atomically (one staged step per folder)."""
    control, image = table_texts(tables, points)
    files: dict[Path, dict[str, str]] = {}
    files.setdefault(tables.control_path.parent, {})[tables.control_path.name] = control
    files.setdefault(tables.image_path.parent, {})[tables.image_path.name] = image
    for folder, named in files.items():
        write_text_files(folder, named)
    return tables.control_path, tables.image_path


# ---------------------------------------------------------------- reading it back


def read_auto_control(project_path) -> list[AutoControlPoint]:
    """The automatic control of a project (control rows with ``source = auto``) with every image
    position of each point (image-point rows with ``source = auto``, used or switched off),
    its state (``use``) and reason: what the comparator dock shows for a person to accept, move
    or reject. Sigmas and heights as written; observations without a row are absent."""
    project_path = Path(project_path)
    doc = load_document(project_path)
    base = project_path.parent
    ctrl = doc.get("control", {}).get("file")
    meas = doc.get("measurements", {}).get("image_points")
    if not isinstance(ctrl, str) or not (base / ctrl).is_file():
        return []
    _, c_rows = _rows_of(base / ctrl, CONTROL_NEEDED, "control")
    autos = [r for r in c_rows if r.get("source", "") == AUTO]
    obs: dict[str, dict[str, AutoObservation]] = {}
    if isinstance(meas, str) and (base / meas).is_file():
        ids = {r["point"] for r in autos}
        _, i_rows = _rows_of(base / meas, IMAGE_NEEDED, "image points")
        for r in i_rows:
            if r["point"] in ids and r.get("source", "") == AUTO:
                obs.setdefault(r["point"], {})[r["photo"]] = AutoObservation(
                    r["photo"], (float(r["x"]), float(r["y"])), r.get("use", "") != "0")

    def num(r, c):
        try:
            return float(r.get(c, "") or "nan")
        except ValueError:
            return math.nan

    return [AutoControlPoint(r["point"], np.array([num(r, "E"), num(r, "N"), num(r, "H")]),
                             np.array([num(r, "sigma_E"), num(r, "sigma_N"), num(r, "sigma_H")]),
                             r.get("use", "") != "0", r.get("reason", ""), obs.get(r["point"], {}))
            for r in autos]


@dataclass
class Decisions:
    """What ``decide_auto_control`` changed: the points accepted and rejected, the files written."""

    accepted: list[str]
    rejected: list[str]
    written: list[Path]


def decide_auto_control(project_path, accept=(), reject=(), reason: str = "rejected by a person") -> Decisions:
    """A person's verdict on automatic control points (the comparator dock's accept and reject):
    each point's control row and image-point rows become a person's (``source = manual``), so that
    a later ``measure control`` keeps them as they are and ``measure ties`` leaves them alone;
    accepted: ``use = 1``, the reason cleared; rejected: ``use = 0`` (control and image rows) with
    ``reason``. Moving a point is ``measure.record.record_point`` (its rows become ``manual`` too).
    Both tables are written atomically, nothing when nothing changes.

    :raises InputError: a point that is not automatic control of the project, or one in both lists.
    """
    from .request import AUTO as _AUTO

    project_path = Path(project_path)
    accept, reject = [str(p) for p in accept], [str(p) for p in reject]
    both = sorted(set(accept) & set(reject))
    if both:
        raise InputError(f"point(s) {', '.join(both)} are both accepted and rejected")
    doc = load_document(project_path)
    base = project_path.parent
    ctrl, meas = doc.get("control", {}).get("file"), doc.get("measurements", {}).get("image_points")
    if not isinstance(ctrl, str) or not isinstance(meas, str):
        raise InputError(f"{project_path.name}: [control] file and [measurements] image_points are needed")
    c_cols, c_rows = _rows_of(base / ctrl, CONTROL_NEEDED, "control")
    i_cols, i_rows = _rows_of(base / meas, IMAGE_NEEDED, "image points")
    auto = {r["point"] for r in c_rows if r.get("source", "") == _AUTO}
    unknown = sorted(set(accept + reject) - auto)
    if unknown:
        raise InputError(f"{ctrl}: point(s) {', '.join(unknown[:10])} are not automatic control (source = auto)")
    if not accept and not reject:
        return Decisions([], [], [])
    verdict = {p: True for p in accept} | {p: False for p in reject}
    for r in c_rows:
        if r["point"] in verdict and r.get("source", "") == _AUTO:
            ok = verdict[r["point"]]
            r.update(source="manual", use="1" if ok else "0", reason="" if ok else reason)
    for r in i_rows:
        if r["point"] in verdict and r.get("source", "") == _AUTO:
            r["source"] = "manual"
            if not verdict[r["point"]]:
                r["use"] = "0"
    files: dict[Path, dict[str, str]] = {}
    files.setdefault((base / ctrl).parent, {})[(base / ctrl).name] = _csv(_with(c_cols, CONTROL_ADDED), c_rows)
    files.setdefault((base / meas).parent, {})[(base / meas).name] = _csv(_with(i_cols, IMAGE_ADDED), i_rows)
    written: list[Path] = []
    for folder, named in files.items():
        written += write_text_files(folder, named)
    return Decisions(accept, reject, written)
