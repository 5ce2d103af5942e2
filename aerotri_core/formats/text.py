"""Reading other tools' text files line by line: every error names the file and the line."""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import InputError

NAN = float("nan")


def read_text(path: Path, what: str) -> str:
    """The file as text (UTF-8, a BOM allowed); ``what`` names it in the messages."""
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        raise InputError(f"{what} file not found: {path}") from None
    except OSError as exc:
        raise InputError(f"{what} file {path} cannot be read: {exc.strerror or exc}") from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"{Path(path).name}: not UTF-8 text (byte {exc.start}); save the {what} as UTF-8") from None


def data_lines(path: Path, what: str) -> list[tuple[int, str]]:
    """(1-based line number, stripped text) of the lines that are neither blank nor ``#`` comments."""
    out = []
    for n, line in enumerate(read_text(path, what).splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            out.append((n, s))
    return out


def where(path: Path, line: int) -> str:
    """``name, line n``: how every message names a row."""
    return f"{Path(path).name}, line {line}"


def number(text: str, at: str, what: str, allow_nan: bool = False) -> float:
    """A finite number (NaN too with ``allow_nan``); ``at`` and ``what`` name it in the message."""
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{at}: {what} should be a number, got {text!r}") from None
    if math.isnan(v) and allow_nan:
        return v
    if not math.isfinite(v):
        raise InputError(f"{at}: {what} must be a finite number, got {text!r}")
    return v


def sigma(text: str, at: str, what: str) -> float:
    """A standard deviation: empty → NaN (defaults apply); must be ≥ 0."""
    if text == "":
        return NAN
    v = number(text, at, what)
    if v < 0:
        raise InputError(f"{at}: {what} must not be negative, got {text!r}")
    return v


def fields(text: str) -> list[str]:
    """Comma-separated (spaces after commas allowed, a trailing comma ignored), else
    whitespace-separated."""
    if "," in text:
        f = [c.strip() for c in text.split(",")]
        return f[:-1] if f and f[-1] == "" else f
    return text.split()
