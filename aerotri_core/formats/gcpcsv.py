"""A GCP table with per-point accuracies → control.csv.

A header row (comma, semicolon, tab or space separated) whose column names are matched
loosely (``name``/``point``/``id``, ``x``/``E``/``easting``, ``lon``/``lat``, ``sx``/``sigma_E``,
``horz_acc``…: see :data:`GCP_COLUMNS` and docs/formats.md); semicolon files may use decimal
commas. Written into a new folder or over the control of an existing project.
"""

from __future__ import annotations

import csv
import math
import re
import sys
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import WGS84, choose_project_crs, transform_enh
from .base import GcpCsvImport
from .block import mark_check_points
from .imported import ControlPoint, ImportedControl, triple
from .text import NAN, data_lines, number, sigma, where

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def _key(name: str) -> str:
    return re.sub(r"[^a-z0-9]", "", name.lower())


GCP_COLUMNS: dict[str, tuple[str, ...]] = {
    "point": ("point", "name", "id", "label", "gcp", "gcpname", "pointid", "pt"),
    "E": ("e", "x", "east", "easting"),
    "N": ("n", "y", "north", "northing"),
    "H": ("h", "z", "height", "elevation", "elev", "alt", "altitude", "ellipsoidalheight"),
    "lon": ("lon", "long", "longitude"),
    "lat": ("lat", "latitude"),
    "sigma_E": ("sigmae", "sx", "sigmax", "se", "stde", "stdx", "accx", "accuracyx", "xacc", "eacc"),
    "sigma_N": ("sigman", "sy", "sigmay", "sn", "stdn", "stdy", "accy", "accuracyy", "yacc", "nacc"),
    "sigma_H": ("sigmah", "sz", "sigmaz", "sh", "stdh", "stdz", "accz", "accuracyz", "zacc", "vertacc",
                "vacc", "verticalaccuracy", "sigmav"),
    "sigma_xy": ("sigmaxy", "sxy", "stdxy", "accxy", "accuracyxy", "horzacc", "hacc", "horizontalaccuracy",
                 "sigmahz"),
    "type": ("type", "kind", "use"),
}
TYPE_WORDS = {"xyz": "XYZ", "gcp": "XYZ", "control": "XYZ", "full": "XYZ", "xy": "XY", "z": "Z", "h": "Z",
              "check": "CHECK", "chk": "CHECK", "cp": "CHECK", "checkpoint": "CHECK"}


def _gcp_header(cells: list[str], at: str) -> dict[str, int]:
    aliases = {a: canon for canon, names in GCP_COLUMNS.items() for a in names}
    cols: dict[str, int] = {}
    for k, c in enumerate(cells):
        canon = aliases.get(_key(c))
        if canon is None:
            continue
        if canon in cols:
            raise InputError(f"{at}: columns {cells[cols[canon]]!r} and {c!r} both mean {canon}")
        cols[canon] = k
    has_en = "E" in cols and "N" in cols
    has_ll = "lon" in cols and "lat" in cols
    if "point" not in cols or not (has_en or has_ll or "H" in cols):
        raise InputError(
            f"{at}: the header needs a point column (name, point, id) and coordinates (x,y,z / E,N,H / "
            f"lon,lat,h); got {','.join(cells)} (see docs/formats.md for the accepted names)"
        )
    if has_en and has_ll:
        raise InputError(f"{at}: give either x/y (E/N) or lon/lat columns, not both")
    if "sigma_xy" in cols and ("sigma_E" in cols or "sigma_N" in cols):
        raise InputError(f"{at}: give either sigma_xy or sigma_E/sigma_N (sx/sy), not both")
    if has_ll:
        cols["E"], cols["N"] = cols.pop("lon"), cols.pop("lat")
        cols["geographic"] = -1
    return cols


def _split_csv_line(text: str, delimiter: str | None) -> list[str]:
    if delimiter is None:
        return text.split()
    return [c.strip() for c in next(csv.reader([text], delimiter=delimiter))]


def read_gcp_csv(path) -> tuple[list[ControlPoint], list[str], bool]:
    """A GCP table with a header (comma, semicolon, tab or space separated): the control points,
    the ``file, line n`` of each, and whether the coordinates are lon/lat columns."""
    path = Path(path)
    lines = data_lines(path, "GCP")
    if not lines:
        raise InputError(f"{path.name}: empty; a header row such as name,x,y,z,sx,sy,sz was expected")
    head_n, head = lines[0]
    delimiter = next((d for d in (",", ";", "\t") if d in head), None)
    cols = _gcp_header(_split_csv_line(head, delimiter), where(path, head_n))
    geographic = cols.pop("geographic", None) is not None
    out: list[ControlPoint] = []
    rows_at: list[str] = []
    seen: dict[str, int] = {}
    for n, text in lines[1:]:
        cells, w = _split_csv_line(text, delimiter), where(path, n)
        if delimiter == ";":
            cells = [c.replace(",", ".") if re.fullmatch(r"[-+]?\d+,\d*", c) else c for c in cells]

        def get(name: str, cells=cells) -> str:
            k = cols.get(name)
            return cells[k].strip() if k is not None and k < len(cells) else ""

        pid = get("point")
        if not pid:
            raise InputError(f"{w}: the point name is empty")
        if pid in seen:
            raise InputError(f"{w}: point {pid!r} appears twice (also line {seen[pid]})")
        seen[pid] = n
        enh = triple(number(get(c), w, c, allow_nan=True) if get(c) else NAN for c in "ENH")
        sxy = sigma(get("sigma_xy"), w, "sigma_xy")
        sig = (sigma(get("sigma_E"), w, "sigma_E") if "sigma_E" in cols else sxy,
               sigma(get("sigma_N"), w, "sigma_N") if "sigma_N" in cols else sxy,
               sigma(get("sigma_H"), w, "sigma_H"))
        if any(s == 0 for s in sig):
            raise InputError(f"{w}: a standard deviation of 0 is not allowed; give the accuracy in metres")
        out.append(ControlPoint(pid, enh, _control_type(get("type"), enh, w), sig))
        rows_at.append(w)
    if not out:
        raise InputError(f"{path.name}: no GCPs after the header")
    return out, rows_at, geographic


def _control_type(text: str, enh: tuple[float, float, float], at: str) -> str:
    """The type from the type column, else from the coordinates present; checked against them."""
    has_xy, has_h = math.isfinite(enh[0]) and math.isfinite(enh[1]), math.isfinite(enh[2])
    if text:
        t = TYPE_WORDS.get(text.strip().lower())
        if t is None:
            raise InputError(f"{at}: type must be one of XYZ, XY, Z, CHECK (or gcp, check); got {text!r}")
    else:
        t = "XYZ" if has_xy and has_h else "XY" if has_xy else "Z" if has_h else "XYZ"
    need = {"XYZ": "E, N and H", "CHECK": "E, N and H", "XY": "E and N", "Z": "H"}[t]
    if (t != "Z" and not has_xy) or (t != "XY" and not has_h):
        raise InputError(f"{at}: a {t} point needs {need}")
    return t


def existing_project_crs(out: Path) -> str | None:
    """``[project] crs`` of the project.toml in ``out``, if there is one."""
    path = Path(out) / "project.toml"
    if not path.exists():
        return None
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot be read to learn the project CRS: {exc}") from None
    crs = doc.get("project", {}).get("crs")
    return crs if isinstance(crs, str) else None


class GcpCsvImporter:
    name = "gcpcsv"
    aliases: tuple[str, ...] = ()
    request_type = GcpCsvImport
    summary = "GCP CSV with per-point accuracies → control.csv"

    def read(self, request: GcpCsvImport) -> ImportedControl:
        control, rows_at, geographic = read_gcp_csv(request.gcp_csv)
        source = request.input_crs or (WGS84 if geographic else None)
        target = request.crs or existing_project_crs(request.out_dir)
        notes = []
        if source is None:
            crs = target or "as given"
            notes.append(f"coordinates copied as given ({'no --input-crs' if target else 'no CRS named'})")
        else:
            enh = np.array([c.enh for c in control], dtype=float)
            crs = choose_project_crs(source, enh[:, :2], target, rows_at[0])
            enh = transform_enh(source, crs, enh, rows_at)
            for c, e in zip(control, enh):
                c.enh = triple(e)
            notes.append(f"transformed from {source} to {crs}")
        mark_check_points(control, request.check, request.check_prefix)
        notes.append(f"{len(control)} control points ({sum(c.type == 'CHECK' for c in control)} check)")
        return ImportedControl(crs, control, [f"CRS {crs}"] + notes)


IMPORTER = GcpCsvImporter()
