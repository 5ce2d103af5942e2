"""Writing a project file (docs/format.md §2) from plain data: the one TOML writer of aerotri.

``dumps(data)`` turns what a project holds into TOML text: tables, nested tables, arrays of
tables, strings, booleans, integers, floats (``nan``/``inf`` included) and flat arrays of
those; numpy scalars and arrays are written as the Python numbers they hold. Keys keep the
order given (a table's own values before its subtables, as TOML wants); ``None`` values
are left out. ``tomllib.loads(dumps(data)) == data`` for every such ``data`` (the tests
check it). ``write_project_toml`` writes the text atomically.

Used by the importers (``aerotri import …``) and by the QGIS plugin (assembling a project,
the layer-control algorithm's derived project).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")  # digits first: quoted, so "1" stays a string
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _key(key: Any) -> str:
    key = str(key)
    return key if _BARE_KEY.match(key) else _string(key)


def _string(text: str) -> str:
    out = []
    for ch in str(text):
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _value(value: Any, where: str) -> str:
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):  # numpy scalar or array
        value = value.tolist()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v, where) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{_key(k)} = {_value(v, where)}" for k, v in value.items() if v is not None)
        return "{" + items + "}"
    raise TypeError(f"{where}: cannot write {type(value).__name__} {value!r} to TOML")


def _is_table(value: Any) -> bool:
    return isinstance(value, dict)


def _is_table_array(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and len(value) > 0 and all(isinstance(v, dict) for v in value)


def _emit(table: dict, path: list[str], lines: list[str], header: str) -> None:
    scalars = [(k, v) for k, v in table.items() if v is not None and not _is_table(v) and not _is_table_array(v)]
    nested = [(k, v) for k, v in table.items() if _is_table(v) or _is_table_array(v)]
    # a header is needed for its own keys, for an empty table, and always for [[array]] items
    if header and (scalars or not nested or header.startswith("[[")):
        if lines:
            lines.append("")
        lines.append(header)
    for k, v in scalars:
        lines.append(f"{_key(k)} = {_value(v, '.'.join(path + [str(k)]))}")
    for k, v in nested:  # after the scalars (TOML wants them so), in the order given
        sub = path + [_key(k)]
        if _is_table(v):
            _emit(v, sub, lines, "[" + ".".join(sub) + "]")
        else:
            for item in v:
                _emit(item, sub, lines, "[[" + ".".join(sub) + "]]")


def dumps(data: dict, comments: list[str] | tuple[str, ...] = ()) -> str:
    """``data`` as TOML text, each line of ``comments`` first as a ``# …`` line.

    :raises TypeError: a value TOML cannot hold (the message names its key).
    """
    lines: list[str] = []
    for comment in comments:
        lines += [f"# {line}".rstrip() for line in str(comment).splitlines() or [""]]
    head = len(lines)
    _emit(data, [], lines, "")
    if head and len(lines) > head and lines[head] == "":
        del lines[head]
    return "\n".join(lines) + "\n"


def write_project_toml(data: dict, path, comments: list[str] | tuple[str, ...] = ()) -> Path:
    """Write ``dumps(data, comments)`` to ``path`` atomically (a staged file, then renamed);
    the folder is made when missing. Returns ``path``.

    :raises AerotriError: the folder cannot be written (the message names it).
    """
    from ..atomic import write_text_files

    path = Path(path)
    text = dumps(data, comments)
    write_text_files(path.parent, {path.name: text}, prefix=".aerotri-project-")
    return path
