"""``[camera.fiducial_mark]`` (or ``[cameras.NAME.fiducial_mark]``): how the camera's fiducial marks look.

    [camera.fiducial_mark]          # absent: learned from the scans
    shape = "cross_in_circle"       # cross | cross_in_circle | dot | ring | v_notch | square_notch | image | learn
    arm_mm = 1.4                    # the dimensions of the shape (MARK_DIMENSIONS), from the certificate
    line_mm = 0.07
    ring_diameter_mm = 2.0
    ring_line_mm = 0.1              # cross_in_circle: the ring's own line width (default line_mm)
    polarity = "bright"             # bright | dark | auto (default)

    [camera.fiducial_mark.side]     # a named group of marks with another shape
    marks = ["5", "6", "7", "8"]
    shape = "v_notch"
    depth_mm = 1.5
    width_mm = 1.0

Each shape takes exactly its dimensions (a missing one, or one the shape does not have, is an
error naming the key); ``shape = "image"`` takes ``image = "FILE"`` (one mark as it appears on a
scan in orientation 0, relative to the project file) and optionally ``image_mark`` (the mark the
picture shows, so that the picture is turned for marks that face another way); ``learn`` (the
default without ``shape`` and ``image``) is learned from the scans. A group's ``polarity`` is the
camera table's unless it gives its own. docs/format.md §2.3.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..errors import InputError
from .model import MARK_DIMENSIONS, MARK_SHAPES, POLARITIES, MarkShape, MarkTable
from .schema import nearest

_DIMENSION_KEYS = ("arm_mm", "line_mm", "ring_diameter_mm", "ring_line_mm", "diameter_mm", "depth_mm", "width_mm")
_OPTIONAL = {"ring_line_mm": ("cross_in_circle",)}  # dimensions a shape may give, with a default
_KEYS = ("shape", *_DIMENSION_KEYS, "image", "image_mark", "polarity")


def _shape(table: dict, where: str, marks: dict, polarity: str | None) -> MarkShape:
    for key in table:
        if key not in _KEYS and not isinstance(table[key], dict) and key != "marks":
            guess = nearest(str(key), _KEYS)
            hint = f"; did you mean {guess!r}?" if guess else f"; known: {', '.join(_KEYS)}"
            raise InputError(f"{where}: unknown key {key!r}{hint}")
    shape = table.get("shape", "image" if "image" in table else "learn")
    if shape not in MARK_SHAPES:
        guess = nearest(str(shape), MARK_SHAPES)
        hint = f"; did you mean {guess!r}?" if guess else ""
        raise InputError(f"{where} shape must be one of {', '.join(MARK_SHAPES)}, got {shape!r}{hint}")
    need = MARK_DIMENSIONS[shape]
    dims: dict[str, float] = {}
    for key in _DIMENSION_KEYS:
        if key not in table:
            if key in need:
                raise InputError(f"{where}: shape {shape!r} needs {key} (its dimensions: {', '.join(need)}; "
                                 "from the camera's calibration certificate)")
            continue
        if key not in need and shape not in _OPTIONAL.get(key, ()):
            takes = f"it takes {', '.join(need)}" if need else "it takes no dimensions"
            raise InputError(f"{where}: {key} does not apply to shape {shape!r} ({takes})")
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{where} {key} should be a positive number (mm), got {v!r}")
        dims[key] = float(v)
    if shape == "cross_in_circle" and dims["arm_mm"] <= dims["line_mm"]:
        raise InputError(f"{where}: arm_mm ({dims['arm_mm']:g}) must be longer than line_mm ({dims['line_mm']:g})")
    image = table.get("image")
    if shape == "image":
        if not isinstance(image, str) or not image:
            raise InputError(f'{where}: shape "image" needs image = "FILE" (one mark as on a scan in orientation 0)')
    elif image is not None:
        raise InputError(f'{where}: image is given, but shape is {shape!r}; write shape = "image" or leave image out')
    image_mark = table.get("image_mark")
    if image_mark is not None:
        if shape != "image":
            raise InputError(f'{where}: image_mark goes with shape = "image"')
        image_mark = str(image_mark)
        if image_mark not in marks:
            raise InputError(f"{where} image_mark {image_mark!r} is not a mark of fiducials_mm "
                             f"({', '.join(marks)})")
    pol = table.get("polarity", polarity or "auto")
    if pol not in POLARITIES:
        raise InputError(f"{where} polarity must be one of {', '.join(POLARITIES)}, got {pol!r}")
    return MarkShape(shape=shape, image=image, image_mark=image_mark, polarity=pol, **dims)


def read_fiducial_mark(data, section: str, file: str, marks: dict) -> MarkTable | None:
    """``[SECTION.fiducial_mark]`` → :class:`MarkTable` (None when absent). ``marks``: the camera's
    ``fiducials_mm`` (group members must be among them, each in one group only)."""
    if data is None:
        return None
    where = f"{file}: [{section}.fiducial_mark]"
    if not isinstance(data, dict):
        raise InputError(f"{where} must be a table, got {data!r}")
    if not marks:
        raise InputError(f"{where}: the camera has no fiducials_mm; fiducial_mark describes film marks")
    if "marks" in data:
        raise InputError(f"{where}: marks = [...] belongs in a named group, e.g. [{section}.fiducial_mark.side]")
    default = _shape(data, where, marks, None)
    groups: dict[str, tuple[tuple[str, ...], MarkShape]] = {}
    seen: dict[str, str] = {}
    for name, sub in data.items():
        if not isinstance(sub, dict):
            continue
        gwhere = f"{file}: [{section}.fiducial_mark.{name}]"
        members = sub.get("marks")
        if not isinstance(members, list) or not members:
            raise InputError(f'{gwhere} needs marks = ["…", …], the marks of this group')
        names = tuple(str(m) for m in members)
        for m in names:
            if m not in marks:
                raise InputError(f"{gwhere}: mark {m!r} is not in fiducials_mm ({', '.join(marks)})")
            if m in seen:
                raise InputError(f"{gwhere}: mark {m!r} is already in group {seen[m]!r}")
            seen[m] = str(name)
        shape = _shape(sub, gwhere, marks, default.polarity)
        if "polarity" not in sub:
            shape = replace(shape, polarity=default.polarity)
        groups[str(name)] = (names, shape)
    return MarkTable(default, groups)
