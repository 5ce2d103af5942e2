"""Writing a user's edits back into the project's tables: a control point's type, an image
observation switched on or off (docs/format.md §7.2).

Only the cells that change are rewritten; every other byte of the table (comments, the other
columns, their order, quoting of untouched lines, line ends, a BOM) stays as it was. Each
changed table is first copied to a backup beside it (``control.csv.bak-YYYYmmddTHHMMSS``),
then replaced atomically (``aerotri_core.atomic``): a failure leaves the old table in place.

- control.csv: ``type`` becomes XYZ, XY, Z, CHECK or UNUSED (kept in the table, not used:
  the point is solved as a tie point). A point that is not in the control table cannot get
  a control type (its coordinates are unknown): an :class:`InputError` naming it.
- image_points.csv: the optional column ``use`` (1 or empty: in use; 0: switched off); it is
  added, filled with 1, when an observation is first switched off.
"""

from __future__ import annotations

import csv
import io
import shutil
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import staged
from ..errors import AerotriError, InputError
from .document import load_document
from .reader import CONTROL_COLUMNS, UNUSED
from .tables import read_table

CONTROL_TYPES = ("XYZ", "XY", "Z", "CHECK", UNUSED)


@dataclass
class EditResult:
    """What :func:`apply_edits` changed: tables written, their backups, and the changes."""

    written: list[Path] = field(default_factory=list)
    backups: list[Path] = field(default_factory=list)
    control_changes: dict[str, tuple[str, str]] = field(default_factory=dict)  # point -> (old, new)
    use_changes: dict[tuple[str, str], tuple[int, int]] = field(default_factory=dict)  # (photo, point) -> (old, new)

    @property
    def changed(self) -> bool:
        return bool(self.control_changes or self.use_changes)


def project_tables(project_path) -> tuple[Path, Path]:
    """(control table, image points table) of a project file, as absolute paths."""
    path = Path(project_path)
    doc = load_document(path)
    try:
        control = doc["control"]["file"]
        points = doc["measurements"]["image_points"]
    except (KeyError, TypeError):
        raise InputError(f"{path.name}: [control] file and [measurements] image_points are needed") from None
    return (path.parent / str(control)).resolve(), (path.parent / str(points)).resolve()


def control_types(project_path) -> dict[str, str]:
    """point → type (upper case) as the control table gives it, UNUSED rows included."""
    table = read_table(project_tables(project_path)[0], CONTROL_COLUMNS, "control")
    return {row["point"]: row["type"].upper() for row in table.rows}


def control_rows(project_path) -> dict[str, dict[str, str]]:
    """point → its row of the control table as written (``type``, ``E``, ``N``, ``H``, …; UNUSED
    rows included); empty when the project names no control table or it does not exist yet."""
    try:
        path = project_tables(project_path)[0]
    except InputError:
        return {}
    if not path.is_file():
        return {}
    table = read_table(path, CONTROL_COLUMNS, "control")
    return {row["point"]: dict(row, type=row["type"].upper()) for row in table.rows}


def observation_use(project_path) -> dict[tuple[str, str], int]:
    """(photo, point) → 1 (in use) or 0 (switched off), as the image points table gives it."""
    table = read_table(project_tables(project_path)[1], ["photo", "point", "x", "y"], "image points")
    return {(row["photo"], row["point"]): 0 if row.get("use", "") == "0" else 1 for row in table.rows}


def _split_lines(text: str) -> list[str]:
    """Lines with their own line ends (\\n, \\r\\n), so untouched lines are written back as they were."""
    return text.splitlines(keepends=True)


def _ending(line: str) -> str:
    return line[len(line.rstrip("\r\n")):]


def _cells(line: str) -> list[str]:
    return next(csv.reader([line.rstrip("\r\n")]))


def _line(cells: list[str], ending: str) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(cells)
    return buf.getvalue() + (ending or "\n")


def _read_text(path: Path) -> tuple[str, str]:
    raw = path.read_bytes()
    bom = "\ufeff" if raw.startswith(b"\xef\xbb\xbf") else ""
    return bom, raw.decode("utf-8-sig")


def _set_control_types(path: Path, wanted: Mapping[str, str]) -> tuple[str, dict[str, tuple[str, str]]]:
    table = read_table(path, CONTROL_COLUMNS, "control")
    index = {row["point"]: i for i, row in enumerate(table.rows)}
    changes: dict[str, tuple[str, str]] = {}
    for point, new in wanted.items():
        new = str(new).strip().upper()
        if new == "TIE":
            new = UNUSED
        if new not in CONTROL_TYPES:
            raise InputError(f"point {point!r}: type must be one of {', '.join(CONTROL_TYPES)}, got {new!r}")
        i = index.get(str(point))
        if i is None:
            if new == UNUSED:
                continue  # a tie point stays a tie point
            raise InputError(f"{path.name}: point {point!r} is not in the control table, so it has no coordinates "
                             f"to be a {new} point; add it to {path.name} first")
        old = table.rows[i]["type"].upper()
        if old != new:
            changes[str(point)] = (old, new)
    if not changes:
        return "", {}
    bom, text = _read_text(path)
    lines = _split_lines(text)
    header = [h.strip() for h in _cells(lines[_header_index(lines)])]
    col = header.index("type")
    for point, (_old, new) in changes.items():
        k = table.lines[index[point]] - 1
        cells = _cells(lines[k])
        cells[col] = new
        lines[k] = _line(cells, _ending(lines[k]))
    return bom + "".join(lines), changes


def _header_index(lines: list[str]) -> int:
    for n, line in enumerate(lines):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            return n
    raise InputError("the table has no header row")


def _set_use(path: Path, wanted: Mapping[tuple[str, str], int]) -> tuple[str, dict]:
    table = read_table(path, ["photo", "point", "x", "y"], "image points")
    index = {(row["photo"], row["point"]): i for i, row in enumerate(table.rows)}
    changes: dict[tuple[str, str], tuple[int, int]] = {}
    for key, given in wanted.items():
        key = (str(key[0]), str(key[1]))
        new = 1 if given in (1, True, "1") else 0 if given in (0, False, "0") else None
        if new is None:
            raise InputError(f"photo {key[0]!r}, point {key[1]!r}: use must be 1 or 0, got {wanted[key]!r}")
        i = index.get(key)
        if i is None:
            raise InputError(f"{path.name}: point {key[1]!r} is not measured on photo {key[0]!r}")
        old = 0 if table.rows[i].get("use", "") == "0" else 1
        if old != new:
            changes[key] = (old, new)
    if not changes:
        return "", {}
    bom, text = _read_text(path)
    lines = _split_lines(text)
    h = _header_index(lines)
    header = [c.strip() for c in _cells(lines[h])]
    add = "use" not in header
    if add:
        lines[h] = _line(_cells(lines[h]) + ["use"], _ending(lines[h]))
        header.append("use")
    col = header.index("use")
    data_lines = {table.lines[i] - 1: i for i in range(len(table.rows))}
    for k in range(h + 1, len(lines)):
        i = data_lines.get(k)
        if i is None:
            continue
        key = (table.rows[i]["photo"], table.rows[i]["point"])
        if key not in changes and not add:
            continue
        cells = _cells(lines[k])
        cells += [""] * (len(header) - len(cells))
        value = changes[key][1] if key in changes else (0 if cells[col] == "0" else 1)
        cells[col] = str(value)
        lines[k] = _line(cells, _ending(lines[k]))
    return bom + "".join(lines), changes


def backup_name(path: Path, stamp: str | None = None) -> Path:
    """``<table>.bak-<YYYYmmddTHHMMSS>`` beside the table (a number appended when taken)."""
    stamp = stamp or time.strftime("%Y%m%dT%H%M%S")
    candidate = path.with_name(f"{path.name}.bak-{stamp}")
    n = 2
    while candidate.exists():
        candidate = path.with_name(f"{path.name}.bak-{stamp}-{n}")
        n += 1
    return candidate


def backup_table(path) -> Path | None:
    """Copy a table that is about to be replaced to :func:`backup_name` beside it (contents and
    times kept); the backup's path, None when there is no table yet.

    :raises InputError: the copy cannot be written (names the file)."""
    path = Path(path)
    if not path.is_file():
        return None
    backup = backup_name(path)
    try:
        shutil.copy2(path, backup)
    except OSError as exc:
        raise InputError(f"{backup} cannot be written (a backup of {path.name}): {exc.strerror or exc}") from None
    return backup


def apply_edits(project_path, point_types: Mapping[str, str] | None = None,
                observation_use: Mapping[tuple[str, str], int] | None = None) -> EditResult:
    """Write changed control types and observation flags into the project's tables.

    :param point_types: point → XYZ, XY, Z, CHECK, UNUSED (TIE: UNUSED for a control point,
        nothing for a tie point); unchanged entries are ignored.
    :param observation_use: (photo, point) → 1 or 0; unchanged entries are ignored.
    :returns: what was written; nothing is written when nothing changes.
    :raises InputError: an unknown type, a point not in the control table given a control
        type, an observation not in the table, or a table that cannot be written (named).
    """
    control_path, points_path = project_tables(project_path)
    result = EditResult()
    planned: list[tuple[Path, str]] = []
    if point_types:
        text, result.control_changes = _set_control_types(control_path, point_types)
        if result.control_changes:
            planned.append((control_path, text))
    if observation_use:
        text, result.use_changes = _set_use(points_path, observation_use)
        if result.use_changes:
            planned.append((points_path, text))
    for path, text in planned:
        backup = backup_name(path)
        try:
            shutil.copy2(path, backup)
            with staged(path.parent) as (stage, _moved):  # bytes: line ends exactly as built
                (stage / path.name).write_bytes(text.encode("utf-8"))
        except OSError as exc:
            raise InputError(f"{path} cannot be written: {exc.strerror or exc}") from None
        except AerotriError as exc:  # the atomic writer's message names the folder
            raise InputError(str(exc)) from None
        result.backups.append(backup)
        result.written.append(path)
    return result

