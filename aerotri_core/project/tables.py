"""Reading the CSV tables of docs/format.md §3: header checks, typed columns, errors that name the row.

Accepted: UTF-8 with or without a BOM, LF or CRLF line ends, blank lines, comment lines
starting with ``#`` before the header. Unknown columns are ignored. A cell that should be
a number and is not (or is NaN or infinite) is an error naming the file, the line, the
column and the value.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError


@dataclass
class Table:
    """The rows of one CSV file: ``rows[i][column]`` is a stripped string; ``lines[i]`` is
    the 1-based line number of row i in the file."""

    path: Path
    columns: list[str]
    rows: list[dict[str, str]]
    lines: list[int]

    def where(self, i: int) -> str:
        return f"{self.path.name}, line {self.lines[i]}"

    def number(self, i: int, column: str, required: bool = True) -> float:
        """The cell as a finite float; NaN if empty and not required."""
        text = self.rows[i].get(column, "")
        if text == "":
            if required:
                raise InputError(f"{self.where(i)}: column '{column}' is empty; a number was expected")
            return math.nan
        try:
            value = float(text)
        except ValueError:
            raise InputError(
                f"{self.where(i)}: column '{column}' should be a number, got {shown(text)}"
            ) from None
        if not math.isfinite(value):
            raise InputError(f"{self.where(i)}: column '{column}' must be a finite number, got {shown(text)}")
        return value

    def text(self, i: int, column: str) -> str:
        value = self.rows[i].get(column, "")
        if value == "":
            raise InputError(f"{self.where(i)}: column '{column}' is empty; an id was expected")
        check_id(value, f"{self.where(i)}: column '{column}'")
        return value


def read_table(path: Path, required: list[str], what: str) -> Table:
    """Read a comma-separated table with a header row containing ``required`` columns.

    :param what: what the table is, for messages ("image points", "control", …).
    """
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except OSError as exc:
        raise InputError(f"{what} file {path} cannot be read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path.name}: not UTF-8 text (byte {exc.start}); save the {what} as UTF-8 CSV") from None
    lines = text.splitlines()
    header_at = None
    for n, line in enumerate(lines):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            header_at = n
            break
    if header_at is None:
        raise InputError(f"{path.name}: the {what} file is empty; a header row {','.join(required)} was expected")
    header_line = lines[header_at]
    if "," not in header_line and any(sep in header_line for sep in (";", "\t")):
        sep = ";" if ";" in header_line else "tab"
        raise InputError(
            f"{path.name}, line {header_at + 1}: columns are separated by {sep}; "
            f"the {what} file must be comma-separated with the header {','.join(required)}"
        )
    raise_field_limit()
    reader = csv.reader(lines[header_at:])
    try:
        header = [h.strip() for h in next(reader)]
    except csv.Error as exc:
        raise csv_error(path, header_at + reader.line_num, exc) from None
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(
            f"{path.name}, line {header_at + 1}: the {what} header lacks column(s) {', '.join(missing)}; "
            f"expected {','.join(required)}, got {','.join(header)}"
        )
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise InputError(f"{path.name}, line {header_at + 1}: duplicate column(s) {', '.join(dup)}")
    rows: list[dict[str, str]] = []
    numbers: list[int] = []
    for offset, cells in _rows(reader, path, header_at):
        line_no = header_at + 1 + offset
        if not cells or all(c.strip() == "" for c in cells):
            continue
        if cells[0].strip().startswith("#"):
            continue
        if len(cells) > len(header) and any(c.strip() for c in cells[len(header):]):
            raise InputError(
                f"{path.name}, line {line_no}: {len(cells)} cells but the header has {len(header)} columns"
            )
        row = {h: (cells[k].strip() if k < len(cells) else "") for k, h in enumerate(header)}
        rows.append(row)
        numbers.append(line_no)
    return Table(path=path, columns=header, rows=rows, lines=numbers)


# ---------------------------------------------------------------------------------------
# validation: ids, cells, the csv module's limits (errors that name the file and line)

FIELD_LIMIT = 64 * 1024 * 1024  # a WKT geometry column of a QGIS export can exceed csv's default 128 kB
SHOWN_CHARS = 40


def raise_field_limit() -> None:
    """Let csv read cells up to FIELD_LIMIT characters (its default is 131 072)."""
    if csv.field_size_limit() < FIELD_LIMIT:
        csv.field_size_limit(FIELD_LIMIT)


def shown(text: str) -> str:
    """A cell for a message: repr, cut to SHOWN_CHARS characters."""
    if len(text) <= SHOWN_CHARS:
        return repr(text)
    return repr(text[:SHOWN_CHARS]) + f"… ({len(text)} characters)"


def check_id(value: str, where: str) -> None:
    """An id must be printable: no control character (NUL, tab, line feed, escape, DEL, …)."""
    bad = [c for c in value if ord(c) < 32 or 127 <= ord(c) < 160]
    if bad:
        raise InputError(f"{where}: the id {shown(value)} contains the control character "
                         f"U+{ord(bad[0]):04X}; ids must be printable text")


def csv_error(path: Path, line: int, exc: Exception) -> InputError:
    msg = str(exc)
    if "field larger than field limit" in msg:
        msg = (f"a cell longer than {FIELD_LIMIT} characters (an unmatched double quote \" that runs "
               "to the end of the file?)")
    return InputError(f"{Path(path).name}, line {line}: cannot be read as CSV: {msg}")


def _rows(reader, path: Path, header_at: int):
    """(offset of the row's first line after the header, cells) for every row; a quoted cell
    that runs over several lines (an unmatched quote) is an error naming its first line."""
    prev = reader.line_num
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise csv_error(path, header_at + prev + 1, exc) from None
        first = prev + 1
        if reader.line_num != first:
            raise InputError(
                f"{Path(path).name}, line {header_at + first}: a quoted cell runs over lines "
                f"{header_at + first}–{header_at + reader.line_num} (an unmatched double quote \"?)")
        prev = reader.line_num
        yield first - 1, cells
