"""Reading the CSV tables of docs/format.md §3: header checks, typed columns, errors that name the row.

Accepted: UTF-8 with or without a BOM, LF or CRLF line ends, blank lines, comment lines
starting with ``#`` before the header. Unknown columns are ignored. A cell that should be
a number and is not (or is NaN or infinite) is an error naming the file, the line, the
column and the value.

The file is streamed (decoded in blocks, split into lines exactly as ``str.splitlines``
does, parsed by ``csv``) and stored by column, in chunks of rows: text columns as numpy
string arrays, the columns named ``numeric`` as float arrays with a status per cell — no
Python object per row, so a table takes a few times its file size in memory. ``rows`` (one
dict per row) is still there for small tables, made on first use.
"""

from __future__ import annotations

import codecs
import csv
import math
from collections.abc import Generator, Iterator, Sequence
from dataclasses import dataclass, field
from itertools import chain, islice
from pathlib import Path

import numpy as np

from ..errors import InputError

CHUNK_ROWS = 16384  # rows parsed into Python strings at a time
_BLOCK_BYTES = 1 << 22  # bytes decoded at a time
_OK, _EMPTY, _NOT_NUMBER, _NOT_FINITE = 0, 1, 2, 3


class Where(Sequence[str]):
    """``"file, line n"`` of every row, made on demand (no string per row is kept)."""

    def __init__(self, name: str, lines: np.ndarray):
        self.name, self.lines = name, lines

    def __len__(self) -> int:
        return len(self.lines)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        return f"{self.name}, line {int(self.lines[i])}"


@dataclass
class _Numbers:
    values: np.ndarray  # float64, NaN where the status is not OK
    status: np.ndarray  # int8: _OK, _EMPTY, _NOT_NUMBER, _NOT_FINITE
    bad_text: dict[int, str] = field(default_factory=dict)  # row -> the text of the first bad cell(s)


@dataclass
class Table:
    """The rows of one CSV file, by column: ``cell(i, column)`` is a stripped string (for a
    numeric column the number's text is not kept: ``number``); ``lines[i]`` is the 1-based
    line number of row i in the file. ``rows[i][column]`` as strings for small tables."""

    path: Path
    columns: list[str]
    lines: np.ndarray
    text_columns: dict[str, np.ndarray] = field(default_factory=dict)
    number_columns: dict[str, _Numbers] = field(default_factory=dict)
    _rows: list[dict[str, str]] | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.lines)

    @property
    def rows(self) -> list[dict[str, str]]:
        if self._rows is None:
            cols = {c: self.column_text(c) for c in self.columns}
            self._rows = [{c: str(cols[c][i]) for c in self.columns} for i in range(len(self))]
        return self._rows

    def column_text(self, column: str) -> np.ndarray:
        """A column as strings ('' where empty), numeric columns as their numbers' text."""
        if column in self.text_columns:
            return self.text_columns[column]
        if column in self.number_columns:
            num = self.number_columns[column]
            out = np.array([repr(float(v)) for v in num.values], dtype=str) if len(num.values) else \
                np.zeros(0, dtype=str)
            out = out.astype(object)
            out[num.status == _EMPTY] = ""
            for r, t in num.bad_text.items():
                out[r] = t
            return out.astype(str)
        return np.full(len(self), "", dtype=str)

    def where(self, i: int) -> str:
        return f"{self.path.name}, line {int(self.lines[i])}"

    def where_all(self) -> Where:
        return Where(self.path.name, self.lines)

    # ---------------------------------------------------------------- one cell

    def number(self, i: int, column: str, required: bool = True) -> float:
        """The cell as a finite float; NaN if empty and not required."""
        if column in self.number_columns:
            num = self.number_columns[column]
            st = int(num.status[i])
            if st == _OK:
                return float(num.values[i])
            if st == _EMPTY:
                text = ""
            else:
                text = num.bad_text[i]
        else:
            text = str(self.column_text(column)[i]) if column in self.columns else ""
        return self._parse(i, column, text, required)

    def _parse(self, i: int, column: str, text: str, required: bool) -> float:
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
        value = str(self.column_text(column)[i]) if column in self.columns else ""
        if value == "":
            raise InputError(f"{self.where(i)}: column '{column}' is empty; an id was expected")
        check_id(value, f"{self.where(i)}: column '{column}'")
        return value

    # ---------------------------------------------------------------- whole columns

    def first_bad_number(self, column: str, required: bool = True) -> int | None:
        """The first row whose ``number(row, column, required)`` raises, or None."""
        if column not in self.number_columns:
            for i in range(len(self)):
                try:
                    self.number(i, column, required)
                except InputError:
                    return i
            return None
        st = self.number_columns[column].status
        bad = (st != _OK) & ((st != _EMPTY) | required)
        k = int(np.argmax(bad)) if len(bad) else 0
        return k if len(bad) and bad[k] else None

    def first_empty_text(self, column: str) -> int | None:
        """The first row whose ``text(row, column)`` raises, or None."""
        col = self.column_text(column)
        empty = col == ""
        k = int(np.argmax(empty)) if len(empty) else 0
        return k if len(empty) and empty[k] else None

    def numbers(self, column: str, required: bool = True) -> np.ndarray:
        """The column as floats (NaN where empty and not required); the first bad cell's error."""
        k = self.first_bad_number(column, required)
        if k is not None:
            self.number(k, column, required)
        if column in self.number_columns:
            return self.number_columns[column].values
        return np.array([self.number(i, column, required) for i in range(len(self))], dtype=float)

    def texts(self, column: str) -> np.ndarray:
        """The column as ids (strings); the first empty cell's or control character's error."""
        k = self.first_empty_text(column)
        if k is not None:
            self.text(k, column)
        col = self.column_text(column)
        bad = first_with_control_character(col)
        if bad is not None:
            self.text(bad, column)
        return col


# ------------------------------------------------------------------------------ streaming


class _Source:
    """The file's lines as ``raw.decode('utf-8-sig').splitlines()`` gives them, in blocks of
    lines; the same error as decoding it whole (the byte offset counted after a BOM).
    ``blocks(split=False)`` only decodes: run once before anything else, so that a decoding
    error anywhere comes first, as when the file was decoded whole. ``has_nul``: a NUL
    character was seen (numpy strings would drop trailing ones)."""

    def __init__(self, path: Path, what: str):
        self.path, self.what = path, what
        self.has_nul = False

    def blocks(self, split: bool = True) -> Generator[list[str], None, None]:
        dec = codecs.getincrementaldecoder("utf-8")()
        fed = 0
        carry = ""
        first = True
        with open(self.path, "rb") as fh:
            while True:
                block = fh.read(_BLOCK_BYTES)
                final = not block
                if first:
                    first = False
                    if block.startswith(codecs.BOM_UTF8):
                        block = block[len(codecs.BOM_UTF8):]
                pending = len(dec.getstate()[0])
                try:
                    text = dec.decode(block, final)
                except UnicodeDecodeError as exc:
                    raise InputError(f"{self.path.name}: not UTF-8 text (byte {fed - pending + exc.start}); save "
                                     f"the {self.what} as UTF-8 CSV") from None
                fed += len(block)
                if not split:
                    if final:
                        return
                    continue
                self.has_nul = self.has_nul or "\x00" in text
                text = carry + text
                if final:
                    yield text.splitlines()
                    return
                cut = text.rfind("\n")
                if cut < 0:
                    carry = text
                    continue
                carry = text[cut + 1:]
                yield text[:cut + 1].splitlines()


def _floats(cells: list[str]) -> tuple[np.ndarray, np.ndarray, dict[int, str]]:
    """Values, status and the text of bad cells of one chunk of a numeric column."""
    n = len(cells)
    try:
        values = np.fromiter(map(float, cells), dtype=np.float64, count=n)
        status = np.zeros(n, np.int8)
    except ValueError:
        values = np.full(n, np.nan)
        status = np.zeros(n, np.int8)
        for k, t in enumerate(cells):
            if t == "":
                status[k] = _EMPTY
                continue
            try:
                values[k] = float(t)
            except ValueError:
                status[k] = _NOT_NUMBER
    nonfinite = (status == _OK) & ~np.isfinite(values)
    status[nonfinite] = _NOT_FINITE
    bad = np.flatnonzero((status == _NOT_NUMBER) | (status == _NOT_FINITE))
    values[status != _OK] = np.nan
    return values, status, {int(k): cells[k] for k in bad}


class _Grow:
    """A column filled chunk by chunk in place: no list of chunks to concatenate (whose copy
    would leave the chunks' memory behind in the heap). The first buffer holds the rows
    guessed from the file size and the first chunk (+10 %); it grows by half, and widens
    (longer strings, objects) by one copy when a chunk needs it."""

    def __init__(self, rows_guess: int):
        self.cap = max(int(rows_guess), 16)
        self.buf: np.ndarray | None = None
        self.n = 0

    def add(self, arr: np.ndarray) -> None:
        need = self.n + len(arr)
        if self.buf is None:
            self.buf = np.empty(max(self.cap, need), arr.dtype)
        dt = self.buf.dtype if arr.dtype == self.buf.dtype else np.promote_types(self.buf.dtype, arr.dtype)
        if need > len(self.buf) or dt != self.buf.dtype:
            new = np.empty(max(need, int(len(self.buf) * 1.5)) if need > len(self.buf) else len(self.buf), dt)
            new[:self.n] = self.buf[:self.n]
            self.buf = new
        self.buf[self.n:need] = arr
        self.n = need

    def result(self, empty_dtype) -> np.ndarray:
        if self.buf is None:
            return np.zeros(0, dtype=empty_dtype)
        return self.buf[:self.n]  # the unused tail was never written: address space only


def _strings(cells: list[str], has_nul: bool) -> np.ndarray:
    """One chunk of a text column as a numpy string array; an object array where a cell ends
    in NUL characters (numpy would drop them)."""
    arr = np.array(cells, dtype=str)
    if has_nul and arr.size and int(np.char.str_len(arr).sum()) != sum(map(len, cells)):
        arr = np.array(cells, dtype=object)
    return arr


def read_table(path: Path, required: list[str], what: str, numeric: Sequence[str] = (),
               keep: Sequence[str] | None = None) -> Table:
    """Read a comma-separated table with a header row containing ``required`` columns.

    :param what: what the table is, for messages ("image points", "control", …).
    :param numeric: columns parsed as numbers while reading (``Table.number`` gives the same
        values and errors as for a text column; only far less memory).
    :param keep: if given, only these columns are stored (others are checked for the cell
        count only, as every column is).
    """
    path = Path(path)
    try:
        with open(path, "rb"):
            pass
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except OSError as exc:
        raise InputError(f"{what} file {path} cannot be read: {exc.strerror or exc}") from None
    source = _Source(path, what)
    for _ in source.blocks(split=False):  # the whole file is UTF-8 before anything else is said about it
        pass
    blocks = source.blocks()
    lines = chain.from_iterable(blocks)
    try:
        header_at = None
        for n, line in enumerate(lines):
            stripped = line.strip()
            if stripped and not stripped.startswith("#"):
                header_at = n
                break
        if header_at is None:
            raise InputError(f"{path.name}: the {what} file is empty; a header row {','.join(required)} was expected")
        header_line = line
        if "," not in header_line and any(sep in header_line for sep in (";", "\t")):
            sep = ";" if ";" in header_line else "tab"
            raise InputError(
                f"{path.name}, line {header_at + 1}: columns are separated by {sep}; "
                f"the {what} file must be comma-separated with the header {','.join(required)}"
            )

        raise_field_limit()
        reader = csv.reader(chain((header_line,), lines))
        try:
            header = [h.strip() for h in next(reader)]
        except csv.Error as exc:
            raise csv_error(path, header_at + reader.line_num, exc) from None
        records_in = _one_line_records(reader, path, header_at)
        missing = [c for c in required if c not in header]
        if missing:
            raise InputError(
                f"{path.name}, line {header_at + 1}: the {what} header lacks column(s) {', '.join(missing)}; "
                f"expected {','.join(required)}, got {','.join(header)}"
            )
        if len(set(header)) != len(header):
            dup = sorted({h for h in header if header.count(h) > 1})
            raise InputError(f"{path.name}, line {header_at + 1}: duplicate column(s) {', '.join(dup)}")
        stored = [(k, h) for k, h in enumerate(header) if keep is None or h in keep]
        numeric_set = set(numeric)
        width = len(header)
        size = path.stat().st_size
        texts: dict[str, _Grow] = {}
        nums: dict[str, tuple[_Grow, _Grow, dict[int, str]]] = {}
        line_nos_all = _Grow(0)

        def start_columns(records: list[list[str]]) -> None:
            """The buffers, sized by the rows the file holds if all were like the first chunk's."""
            nonlocal line_nos_all
            chars = sum(len(c) + 1 for r in records for c in r) + 1  # cells, commas and line end
            guess = int(size / max(chars / len(records), 1.0) * 1.1) + CHUNK_ROWS
            for _, h in stored:
                if h in numeric_set:
                    nums[h] = (_Grow(guess), _Grow(guess), {})
                else:
                    texts[h] = _Grow(guess)
            line_nos_all = _Grow(guess)

        def store(columns: list[list[str]], line_nos: np.ndarray) -> None:
            """One chunk of accepted rows, by column (stripped cells, '' where a row is short)."""
            start = line_nos_all.n
            for k, h in stored:
                if h in nums:
                    values, status, bad = _floats(columns[k])
                    nums[h][0].add(values)
                    nums[h][1].add(status)
                    nums[h][2].update({start + r: t for r, t in bad.items()})
                else:
                    texts[h].add(_strings(columns[k], source.has_nul))
            line_nos_all.add(line_nos)

        offset = 0  # records read after the header
        while True:
            records = list(islice(records_in, CHUNK_ROWS))
            if not records:
                break
            if not offset:
                start_columns(records)
            first_line = header_at + 2 + offset
            offset += len(records)
            # the common chunk: every record has the header's cell count, none is blank or a comment
            if set(map(len, records)) == {width}:
                columns = [list(map(str.strip, c)) for c in zip(*records)]
                blank = np.ones(len(records), bool)
                for c in columns:
                    blank &= ~np.fromiter(map(bool, c), bool, len(c))
                comment = "#" in "".join(columns[0]) and any(c.startswith("#") for c in columns[0])
                if not blank.any() and not comment:
                    store(columns, np.arange(first_line, first_line + len(records), dtype=np.int64))
                    continue
            # otherwise row by row, as the rules say
            kept: list[list[str]] = []
            line_nos: list[int] = []
            for j, cells in enumerate(records):
                line_no = first_line + j
                if not cells or all(c.strip() == "" for c in cells):
                    continue
                if cells[0].strip().startswith("#"):
                    continue
                if len(cells) > width and any(c.strip() for c in cells[width:]):
                    raise InputError(
                        f"{path.name}, line {line_no}: {len(cells)} cells but the header has {width} columns"
                    )
                kept.append([c.strip() for c in cells[:width]] + [""] * (width - len(cells)))
                line_nos.append(line_no)
            if kept:
                store([list(c) for c in zip(*kept)], np.array(line_nos, dtype=np.int64))
    finally:
        blocks.close()
    all_lines = line_nos_all.result(np.int64)
    if all_lines.size and all_lines[-1] < 2**31:
        all_lines = all_lines.astype(np.int32)
    table = Table(path=path, columns=header, lines=all_lines)
    for _, h in stored:
        if h in numeric_set:
            values, status, bad = nums.get(h) or (_Grow(0), _Grow(0), {})
            table.number_columns[h] = _Numbers(values.result(np.float64), status.result(np.int8), bad)
        else:
            table.text_columns[h] = (texts.get(h) or _Grow(0)).result(str)
    return table


# ---------------------------------------------------------------------------------------
# validation: ids, cells, the csv module's limits (errors that name the file and line)

FIELD_LIMIT = 64 * 1024 * 1024  # a WKT geometry column of a QGIS export can exceed csv's default 128 kB
SHOWN_CHARS = 40
_CONTROL_TABLE = dict.fromkeys([*range(32), *range(127, 160)])  # str.translate: delete control characters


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


def first_with_control_character(column: np.ndarray) -> int | None:
    """The first cell of a column of ids that holds a control character, or None (a clean
    column costs one ``str.translate`` over its joined text)."""
    cells = [str(v) for v in column.tolist()]
    joined = "".join(cells)
    if joined.translate(_CONTROL_TABLE) == joined:
        return None
    return next(k for k, v in enumerate(cells) if v.translate(_CONTROL_TABLE) != v)


def csv_error(path: Path, line: int, exc: Exception) -> InputError:
    msg = str(exc)
    if "field larger than field limit" in msg:
        msg = (f"a cell longer than {FIELD_LIMIT} characters (an unmatched double quote \" that runs "
               "to the end of the file?)")
    return InputError(f"{Path(path).name}, line {line}: cannot be read as CSV: {msg}")


def _one_line_records(reader, path: Path, header_at: int) -> Iterator[list[str]]:
    """The records after the header, each on one line of the file: a quoted cell that runs over
    several lines (an unmatched quote) is an error naming its first line, as is a csv error."""
    prev = reader.line_num
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise csv_error(path, header_at + prev + 1, exc) from None
        if reader.line_num != prev + 1:
            raise InputError(
                f"{Path(path).name}, line {header_at + prev + 1}: a quoted cell runs over lines "
                f"{header_at + prev + 1}–{header_at + reader.line_num} (an unmatched double quote \"?)")
        prev = reader.line_num
        yield cells
