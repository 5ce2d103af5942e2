"""A project file as a plain TOML document (docs/format.md §2): read it, rewrite its paths.

``read_project`` (``reader``) turns a project file into checked, typed records; this module
is for callers that derive a new project file from an existing one without interpreting it
(the QGIS plugin's layer-control algorithm swaps ``[control] file`` and writes the result
elsewhere with :func:`aerotri_core.project.toml_writer.write_project_toml`). Table paths in a
project file are relative to its folder, so a copy written elsewhere needs them absolute:
:func:`with_absolute_paths`; a file written beside its tables wants them relative:
:func:`relative_path`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from ..errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python < 3.11 (older QGIS builds)
    import tomli as tomllib


def load_document(path) -> dict:
    """The project file ``path`` as the dict ``tomllib`` reads (UTF-8, with or without a BOM).

    :raises InputError: missing, unreadable or not TOML; the message names the file.
    """
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8-sig")
    except FileNotFoundError:
        raise InputError(f"project file not found: {path}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"project file {path} cannot be read: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path.name}: not valid TOML: {exc}") from None


def relative_path(path, base_dir) -> str:
    """``path`` relative to ``base_dir`` when possible (forward slashes), else absolute."""
    path = os.path.abspath(str(path))
    try:
        rel = os.path.relpath(path, os.path.abspath(str(base_dir)))
    except ValueError:  # another drive on Windows
        return Path(path).as_posix()
    return Path(rel).as_posix()


def set_strips(document: dict, strips: list[dict]) -> None:
    """Put the strips (each a dict with ``name``, ``photos``, heights) into a project document as the
    reader takes them: one strip as ``[strip]`` (its name dropped), several as ``[[strips]]``."""
    if len(strips) == 1:
        strip = dict(strips[0])
        strip.pop("name", None)
        document["strip"] = strip
    else:
        document["strips"] = strips


def is_path_key(section: str, key: str) -> bool:
    """Whether ``key`` of table ``section`` names a file: every key of ``[measurements]``,
    ``file``, and any key ending in ``_file`` or ``_path``."""
    return section == "measurements" or key == "file" or key.endswith(("_file", "_path"))


def _is_table_array(value) -> bool:
    return isinstance(value, list) and len(value) > 0 and all(isinstance(v, dict) for v in value)


def with_absolute_paths(document: dict, base_dir) -> dict:
    """A copy of ``document`` whose file names (:func:`is_path_key`) are absolute, resolved
    against ``base_dir`` (the folder of the file it was read from); ``document`` is not changed."""
    base = Path(base_dir)

    def fix(section: str, table: dict) -> dict:
        out: dict[str, Any] = {}
        for key, value in table.items():
            if isinstance(value, dict):
                out[key] = fix(section or key, value)
            elif _is_table_array(value):
                out[key] = [fix(key, item) for item in value]
            elif isinstance(value, str) and value and is_path_key(section, key) and not os.path.isabs(value):
                out[key] = str((base / value).resolve())
            else:
                out[key] = value
        return out

    return {key: fix(key, value) if isinstance(value, dict) else value for key, value in document.items()}
