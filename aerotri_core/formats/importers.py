"""The formats users already have → an aerotri project (CONTRACT §2–3). See docs/formats.md.

    python -m aerotri_core import odm gcp_list.txt [--geo geo.txt] --out DIR
        --focal-mm F --pixel-size-mm S --image-size-px W H [--crs CRS] [...]
    python -m aerotri_core import dbat CONTROL.txt --image-points FILE[:SIGMA_PX] [...] --out DIR
        --focal-mm F --pixel-size-mm S --image-size-px W H [--check ID,ID] [...]
    python -m aerotri_core import gcpcsv GCPS.csv --out DIR [--input-crs CRS] [--crs CRS]

``odm`` and ``dbat`` (alias ``photomodeler``) write a complete project: project.toml,
image_points.csv, control.csv and, with a geo.txt, photos.csv. ``gcpcsv`` writes control.csv
only (into a new folder or over the control of an existing project). Files are written
atomically; an existing project.toml or control.csv is replaced only with ``--force``.
Every error is an :class:`InputError` naming the file, the line and what was expected.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import re
import sys
import warnings
from dataclasses import dataclass, field
from itertools import combinations
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..project.toml_writer import dumps
from ..atomic import write_text_files

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

NAN = float("nan")
CONTROL_TYPES = ("XYZ", "XY", "Z", "CHECK")
DEFAULT_ODM_SIGMA_PX = 1.0  # a GCP clicked in an image: one pixel
FIXED_SIGMA_M = 1e-4  # DBAT's sigma 0 ("fixed") becomes this


# ---------------------------------------------------------------------------------------
# what an import produces


@dataclass
class CameraSpec:
    """A digital camera in aerotri's convention (principal point from the image centre, y up)."""

    focal_length_mm: float
    pixel_size_mm: float
    image_size_px: tuple[int, int]
    principal_point_mm: tuple[float, float] = (0.0, 0.0)
    radial_k: tuple[float, ...] | None = None
    decentering_p: tuple[float, float] | None = None

    def photo_mm(self, col_row_px: np.ndarray) -> np.ndarray:
        """Pixel (column, row; origin at the top-left corner) → photo mm, before distortion."""
        w, h = self.image_size_px
        s = self.pixel_size_mm
        x = (col_row_px[:, 0] - w / 2.0) * s - self.principal_point_mm[0]
        y = (h / 2.0 - col_row_px[:, 1]) * s - self.principal_point_mm[1]
        return np.column_stack([x, y])


@dataclass
class ImagePoint:
    photo: str
    point: str
    x_px: float
    y_px: float
    sigma_px: float = NAN


@dataclass
class ControlPoint:
    point: str
    enh: tuple[float, float, float]  # NaN where not given
    type: str = "XYZ"
    sigma_m: tuple[float, float, float] = (NAN, NAN, NAN)
    label: str = ""


@dataclass
class PhotoPosition:
    photo: str
    enh: tuple[float, float, float]
    sigma_xy_m: float = NAN
    sigma_h_m: float = NAN


@dataclass
class StripSpec:
    name: str
    photos: list[str]
    flying_height_m: float
    ground_height_m: float


@dataclass
class ImportedProject:
    name: str
    crs: str
    method: str
    camera: CameraSpec
    image_points: list[ImagePoint]
    control: list[ControlPoint]
    strips: list[StripSpec]
    photos: list[PhotoPosition] = field(default_factory=list)
    refraction: bool = True
    earth_curvature: bool = True
    header: list[str] = field(default_factory=list)  # comment lines for project.toml


# ---------------------------------------------------------------------------------------
# reading text files with line numbers


def _read_text(path: Path, what: str) -> str:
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
    for n, line in enumerate(_read_text(path, what).splitlines(), start=1):
        s = line.strip()
        if s and not s.startswith("#"):
            out.append((n, s))
    return out


def _where(path: Path, line: int) -> str:
    return f"{Path(path).name}, line {line}"


def _number(text: str, where: str, what: str, allow_nan: bool = False) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: {what} should be a number, got {text!r}") from None
    if math.isnan(v) and allow_nan:
        return v
    if not math.isfinite(v):
        raise InputError(f"{where}: {what} must be a finite number, got {text!r}")
    return v


def _sigma(text: str, where: str, what: str) -> float:
    """A standard deviation: empty → NaN (defaults apply); must be ≥ 0."""
    if text == "":
        return NAN
    v = _number(text, where, what)
    if v < 0:
        raise InputError(f"{where}: {what} must not be negative, got {text!r}")
    return v


# ---------------------------------------------------------------------------------------
# coordinate reference systems


def _pyproj_crs(text: str, where: str):
    import pyproj

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"{where}: {text!r} is not a CRS pyproj can read ({exc})") from None


_ODM_UTM = re.compile(r"^WGS\s*84\s+UTM\s+(\d{1,2})\s*([NS]?)$", re.IGNORECASE)


def parse_odm_crs(text: str, where: str) -> str:
    """An OpenDroneMap CRS line (``EPSG:32616``, a PROJ string, ``WGS84 UTM 16N``, ``WGS84``) as
    a CRS string for pyproj and project.toml."""
    s = text.strip()
    m = _ODM_UTM.match(s)
    if m:
        zone = int(m.group(1))
        if not 1 <= zone <= 60:
            raise InputError(f"{where}: UTM zone must be 1…60, got {s!r}")
        return f"EPSG:{(32700 if m.group(2).upper() == 'S' else 32600) + zone}"
    if s.upper() in ("WGS84", "WGS 84"):
        return "EPSG:4326"
    if re.match(r"^[-+]?\d", s):
        raise InputError(
            f"{where}: the first line must name the CRS (EPSG:32616, a PROJ string or WGS84 UTM 16N), "
            f"got a row of numbers {s[:40]!r}"
        )
    _pyproj_crs(s, where)
    return s


def is_local(crs: str) -> bool:
    return crs.strip().upper() == "LOCAL"


def _is_wgs84_geographic(crs) -> bool:
    return bool(crs.is_geographic and "World Geodetic System 1984" in crs.datum.name)


def utm_crs_for(lon_deg: float, lat_deg: float) -> str:
    """The WGS84 UTM zone (EPSG:326zz north, 327zz south) of a position, with the Norway and
    Svalbard exceptions."""
    if not -80.0 <= lat_deg <= 84.0:
        raise InputError(f"latitude {lat_deg:.4f}° is outside UTM (80°S…84°N): give a projected --crs")
    lon = (lon_deg + 180.0) % 360.0 - 180.0
    zone = int((lon + 180.0) // 6.0) + 1
    if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
        zone = 32
    elif 72.0 <= lat_deg:
        for lo, hi, z in ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37)):
            if lo <= lon < hi:
                zone = z
    return f"EPSG:{(32600 if lat_deg >= 0 else 32700) + min(zone, 60)}"


def choose_project_crs(source_crs: str, xy: np.ndarray, requested: str | None, where: str) -> str:
    """The project CRS: ``requested``, else the source CRS when it is projected (or LOCAL), else the
    UTM zone of the points when the source is geographic WGS84."""
    if requested:
        if not is_local(requested):
            _pyproj_crs(requested, "--crs")
        return requested
    if is_local(source_crs):
        return source_crs
    src = _pyproj_crs(source_crs, where)
    if not src.is_geographic:
        return source_crs
    if not _is_wgs84_geographic(src):
        raise InputError(
            f"{where}: the coordinates are geographic on {src.datum.name}; give the projected project CRS "
            f"with --crs (for WGS84 aerotri picks the UTM zone itself)"
        )
    ok = np.isfinite(xy).all(axis=1)
    if not ok.any():
        raise InputError(f"{where}: no point has both coordinates; the UTM zone cannot be chosen: give --crs")
    lon, lat = xy[ok].mean(axis=0)
    return utm_crs_for(float(lon), float(lat))


def transform_enh(source_crs: str, target_crs: str, enh: np.ndarray, where: list[str]) -> np.ndarray:
    """E, N, H (N×3, NaN allowed) from ``source_crs`` to ``target_crs`` with pyproj.

    Identical CRSs copy the values. Heights go through unchanged unless one of the CRSs is
    compound (then pyproj transforms them, the geographic side taken as ellipsoidal).
    """
    enh = np.asarray(enh, dtype=float).reshape(-1, 3)
    if source_crs.strip() == target_crs.strip():
        return enh.copy()
    if is_local(source_crs) or is_local(target_crs):
        raise InputError(f"{where[0] if where else source_crs}: cannot transform between {source_crs!r} and "
                         f"{target_crs!r} (LOCAL is not a geodetic CRS)")
    import pyproj

    src, dst = _pyproj_crs(source_crs, "source CRS"), _pyproj_crs(target_crs, "--crs")
    if src.equals(dst):
        return enh.copy()
    three_d = src.is_compound or dst.is_compound
    if three_d:
        src = src if src.is_compound else src.to_3d()
        dst = dst if dst.is_compound else dst.to_3d()
    tr = pyproj.Transformer.from_crs(src, dst, always_xy=True)
    out = enh.copy()
    has_xy = np.isfinite(enh[:, :2]).all(axis=1)
    with np.errstate(invalid="ignore"):
        if three_d:
            z = np.where(np.isfinite(enh[:, 2]), enh[:, 2], 0.0)
            e, n, h = tr.transform(enh[has_xy, 0], enh[has_xy, 1], z[has_xy])
            out[has_xy, 2] = np.where(np.isfinite(enh[has_xy, 2]), h, np.nan)
        else:
            e, n = tr.transform(enh[has_xy, 0], enh[has_xy, 1])
    out[has_xy, 0], out[has_xy, 1] = e, n
    bad = has_xy & ~np.isfinite(out[:, :2]).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise InputError(f"{where[k]}: ({enh[k, 0]}, {enh[k, 1]}) cannot be transformed from {source_crs} "
                         f"to {target_crs}")
    return out


# ---------------------------------------------------------------------------------------
# OpenDroneMap: gcp_list.txt and geo.txt


@dataclass
class GcpObservation:
    line: int
    xyz: tuple[float, float, float]  # in the file's CRS; z NaN when not given
    im_xy: tuple[float, float]  # OpenSfM pixels: origin at the centre of the top-left pixel
    image: str
    name: str | None


@dataclass
class GcpList:
    path: Path
    crs: str
    rows: list[GcpObservation]


def read_gcp_list(path) -> GcpList:
    """Read an OpenDroneMap ``gcp_list.txt``: a CRS line, then
    ``geo_x geo_y geo_z im_x im_y image_name [gcp_name] [extras…]`` (spaces or tabs)."""
    path = Path(path)
    lines = data_lines(path, "gcp_list")
    if not lines:
        raise InputError(f"{path.name}: empty; the first line must name the CRS, then one row per GCP observation")
    crs = parse_odm_crs(lines[0][1], _where(path, lines[0][0]))
    rows = []
    for n, text in lines[1:]:
        f = text.split()
        w = _where(path, n)
        if len(f) < 6:
            raise InputError(f"{w}: {len(f)} field(s); expected geo_x geo_y geo_z im_x im_y image_name [gcp_name]")
        x, y = _number(f[0], w, "geo_x"), _number(f[1], w, "geo_y")
        z = _number(f[2], w, "geo_z", allow_nan=True)
        rows.append(GcpObservation(n, (x, y, z), (_number(f[3], w, "im_x"), _number(f[4], w, "im_y")), f[5],
                                   f[6] if len(f) > 6 else None))
    if not rows:
        raise InputError(f"{path.name}: no GCP observations after the CRS line")
    return GcpList(path, crs, rows)


def gcp_point_ids(gcps: GcpList) -> list[str]:
    """A point id per row: the gcp_name, else ``GCP1``, ``GCP2``… per distinct coordinates (as
    OpenSfM groups unnamed rows)."""
    ids, by_xyz, first = [], {}, {}
    for r in gcps.rows:
        if r.name is not None:
            pid = r.name
        else:
            key = tuple("nan" if math.isnan(v) else v for v in r.xyz)
            pid = by_xyz.setdefault(key, f"GCP{len(by_xyz) + 1}")
        prev = first.setdefault(pid, r)
        if not np.array_equal(np.array(prev.xyz), np.array(r.xyz), equal_nan=True):
            raise InputError(
                f"{_where(gcps.path, r.line)}: GCP {pid!r} has coordinates {r.xyz}, but {prev.xyz} on line {prev.line}"
            )
        ids.append(pid)
    return ids


@dataclass
class GeoRow:
    line: int
    image: str
    xyz: tuple[float, float, float]
    horizontal_m: float
    vertical_m: float


def read_geo_txt(path) -> tuple[str, list[GeoRow]]:
    """Read an OpenDroneMap ``geo.txt``: a CRS line, then
    ``image_name geo_x geo_y [geo_z] [yaw pitch roll] [horz_acc vert_acc] [extras…]``.
    The angles are read past and not used (see docs/formats.md)."""
    path = Path(path)
    lines = data_lines(path, "geo")
    if not lines:
        raise InputError(f"{path.name}: empty; the first line must name the CRS, then one row per image")
    crs = parse_odm_crs(lines[0][1], _where(path, lines[0][0]))
    rows, seen = [], {}
    for n, text in lines[1:]:
        f = text.split()
        w = _where(path, n)
        if len(f) < 3:
            raise InputError(f"{w}: {len(f)} field(s); expected image_name geo_x geo_y [geo_z] [yaw pitch roll] "
                             f"[horz_acc vert_acc]")
        if f[0] in seen:
            raise InputError(f"{w}: image {f[0]!r} appears twice (also line {seen[f[0]]})")
        seen[f[0]] = n
        z = _number(f[3], w, "geo_z", allow_nan=True) if len(f) > 3 else NAN
        for k, what in ((4, "yaw"), (5, "pitch"), (6, "roll")):
            if len(f) > k:
                _number(f[k], w, what, allow_nan=True)
        horiz = _sigma(f[7], w, "horz_acc") if len(f) > 7 else NAN
        vert = _sigma(f[8], w, "vert_acc") if len(f) > 8 else NAN
        rows.append(GeoRow(n, f[0], (_number(f[1], w, "geo_x"), _number(f[2], w, "geo_y"), z), horiz, vert))
    return crs, rows


# ---------------------------------------------------------------------------------------
# DBAT / PhotoModeler tables


def _fields(text: str) -> list[str]:
    """Comma-separated (spaces after commas allowed), else whitespace-separated."""
    if "," in text:
        f = [c.strip() for c in text.split(",")]
        return f[:-1] if f and f[-1] == "" else f
    return text.split()


def read_dbat_control(path) -> list[ControlPoint]:
    """``id, label, X, Y, Z, sX, sY, sZ`` (or ``id, label, X, Y, Z``), metres; ``#`` comments."""
    path = Path(path)
    out, seen = [], {}
    for n, text in data_lines(path, "control"):
        f, w = _fields(text), _where(path, n)
        if len(f) not in (5, 8):
            raise InputError(f"{w}: {len(f)} field(s); expected id, label, X, Y, Z, sX, sY, sZ")
        if f[0] in seen:
            raise InputError(f"{w}: control point {f[0]!r} appears twice (also line {seen[f[0]]})")
        seen[f[0]] = n
        xyz = tuple(_number(v, w, c) for v, c in zip(f[2:5], "XYZ"))
        sig = tuple(_sigma(v, w, c) for v, c in zip(f[5:8], ("sX", "sY", "sZ"))) if len(f) == 8 else (NAN,) * 3
        sig = tuple(FIXED_SIGMA_M if s == 0 else s for s in sig)
        out.append(ControlPoint(f[0], xyz, "XYZ", sig, f[1]))
    if not out:
        raise InputError(f"{path.name}: no control points")
    return out


def read_dbat_image_points(path, sigma_px: float = NAN) -> list[ImagePoint]:
    """``id, image, x, y`` in pixels (origin at the top-left corner of the top-left pixel)."""
    path = Path(path)
    out, seen = [], {}
    for n, text in data_lines(path, "image points"):
        f, w = _fields(text), _where(path, n)
        if len(f) != 4:
            raise InputError(f"{w}: {len(f)} field(s); expected id, image, x, y (pixels)")
        key = (f[1], f[0])
        if key in seen:
            raise InputError(f"{w}: point {f[0]!r} on image {f[1]!r} is measured twice (also line {seen[key]})")
        seen[key] = n
        out.append(ImagePoint(f[1], f[0], _number(f[2], w, "x"), _number(f[3], w, "y"), sigma_px))
    if not out:
        raise InputError(f"{path.name}: no image points")
    return out


def split_file_sigma(spec: str) -> tuple[Path, float]:
    """``FILE[:SIGMA_PX]``: the sigma after the last colon when it is a number (Windows paths keep
    their drive letter)."""
    head, sep, tail = spec.rpartition(":")
    if sep and head:
        try:
            sigma = float(tail)
        except ValueError:
            if not Path(spec).exists() and Path(head).is_file():  # FILE:SIGMA with a sigma that is no number
                raise InputError(f"--image-points {spec}: the sigma after ':' must be a positive number of "
                                 f"pixels, got {tail!r}") from None
            return Path(spec), NAN
        if not math.isfinite(sigma) or sigma <= 0:
            raise InputError(f"--image-points {spec}: the sigma after ':' must be a positive number of pixels")
        return Path(head), sigma
    return Path(spec), NAN


# ---------------------------------------------------------------------------------------
# GCP CSV with per-point accuracies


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


def _gcp_header(cells: list[str], where: str) -> dict[str, int]:
    aliases = {a: canon for canon, names in GCP_COLUMNS.items() for a in names}
    cols: dict[str, int] = {}
    for k, c in enumerate(cells):
        canon = aliases.get(_key(c))
        if canon is None:
            continue
        if canon in cols:
            raise InputError(f"{where}: columns {cells[cols[canon]]!r} and {c!r} both mean {canon}")
        cols[canon] = k
    has_en = "E" in cols and "N" in cols
    has_ll = "lon" in cols and "lat" in cols
    if "point" not in cols or not (has_en or has_ll or "H" in cols):
        raise InputError(
            f"{where}: the header needs a point column (name, point, id) and coordinates (x,y,z / E,N,H / "
            f"lon,lat,h); got {','.join(cells)} (see docs/formats.md for the accepted names)"
        )
    if has_en and has_ll:
        raise InputError(f"{where}: give either x/y (E/N) or lon/lat columns, not both")
    if "sigma_xy" in cols and ("sigma_E" in cols or "sigma_N" in cols):
        raise InputError(f"{where}: give either sigma_xy or sigma_E/sigma_N (sx/sy), not both")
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
    cols = _gcp_header(_split_csv_line(head, delimiter), _where(path, head_n))
    geographic = cols.pop("geographic", None) is not None
    out, where, seen = [], [], {}
    for n, text in lines[1:]:
        cells, w = _split_csv_line(text, delimiter), _where(path, n)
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
        enh = tuple(_number(get(c), w, c, allow_nan=True) if get(c) else NAN for c in "ENH")
        sxy = _sigma(get("sigma_xy"), w, "sigma_xy")
        sig = (_sigma(get("sigma_E"), w, "sigma_E") if "sigma_E" in cols else sxy,
               _sigma(get("sigma_N"), w, "sigma_N") if "sigma_N" in cols else sxy,
               _sigma(get("sigma_H"), w, "sigma_H"))
        if any(s == 0 for s in sig):
            raise InputError(f"{w}: a standard deviation of 0 is not allowed; give the accuracy in metres")
        out.append(ControlPoint(pid, enh, _control_type(get("type"), enh, w), sig))
        where.append(w)
    if not out:
        raise InputError(f"{path.name}: no GCPs after the header")
    return out, where, geographic


def _control_type(text: str, enh: tuple[float, float, float], where: str) -> str:
    """The type from the type column, else from the coordinates present; checked against them."""
    has_xy, has_h = math.isfinite(enh[0]) and math.isfinite(enh[1]), math.isfinite(enh[2])
    if text:
        t = TYPE_WORDS.get(text.strip().lower())
        if t is None:
            raise InputError(f"{where}: type must be one of XYZ, XY, Z, CHECK (or gcp, check); got {text!r}")
    else:
        t = "XYZ" if has_xy and has_h else "XY" if has_xy else "Z" if has_h else "XYZ"
    need = {"XYZ": "E, N and H", "CHECK": "E, N and H", "XY": "E and N", "Z": "H"}[t]
    if (t != "Z" and not has_xy) or (t != "XY" and not has_h):
        raise InputError(f"{where}: a {t} point needs {need}")
    return t


# ---------------------------------------------------------------------------------------
# building a project


def mark_check_points(control: list[ControlPoint], ids: list[str], prefix: str | None) -> None:
    known = {c.point for c in control}
    missing = [i for i in ids if i not in known]
    if missing:
        raise InputError(f"--check: no control point {', '.join(repr(m) for m in missing)} "
                         f"(points are {', '.join(sorted(known)[:12])}{' …' if len(known) > 12 else ''})")
    for c in control:
        if c.point in ids or (prefix and c.point.startswith(prefix)):
            if not all(math.isfinite(v) for v in c.enh):
                raise InputError(f"check point {c.point!r} needs E, N and H")
            c.type = "CHECK"


def natural_key(text: str) -> list:
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", text)]


def parse_strip(spec: str) -> tuple[str, list[str]]:
    name, sep, ids = spec.partition("=")
    photos = [p.strip() for p in ids.split(",") if p.strip()]
    if not sep or not name.strip() or not photos:
        raise InputError(f"--strip {spec!r}: expected NAME=PHOTO,PHOTO,… (photos in flight order)")
    return name.strip(), photos


def make_strips(measured: list[str], specs: list[str], flying_height_m: float,
                ground_height_m: float) -> tuple[list[StripSpec], list[str]]:
    """The strips from ``--strip`` (else one strip of all photos in natural order) and notes."""
    notes = []
    if not specs:
        return [StripSpec("S1", sorted(measured, key=natural_key), flying_height_m, ground_height_m)], notes
    strips, seen = [], {}
    for spec in specs:
        name, photos = parse_strip(spec)
        for p in photos:
            if p not in measured:
                raise InputError(f"--strip {name}: photo {p!r} has no image measurements")
            if p in seen:
                raise InputError(f"--strip: photo {p!r} is in strips {seen[p]!r} and {name!r}")
            seen[p] = name
        strips.append(StripSpec(name, photos, flying_height_m, ground_height_m))
    if len({s.name for s in strips}) != len(strips):
        raise InputError("--strip: strip names must be unique")
    left = [p for p in measured if p not in seen]
    if left:
        notes.append(f"photos in no --strip are not used: {', '.join(sorted(left, key=natural_key)[:10])}")
    return strips, notes


def estimate_height_above_ground_m(camera: CameraSpec, image_points: list[ImagePoint],
                                   control: list[ControlPoint], crs: str) -> float | None:
    """The camera height above the ground from the image scale: for every photo and pair of
    control points on it, focal length × ground distance / image distance; the median."""
    from ..geometry.frames import LocalFrame, project_origin

    ctrl = {c.point: c.enh for c in control if math.isfinite(c.enh[0]) and math.isfinite(c.enh[1])}
    if len(ctrl) < 2:
        return None
    ids = list(ctrl)
    enh = np.array([ctrl[i] for i in ids], dtype=float)
    filled = enh.copy()
    filled[np.isnan(filled[:, 2]), 2] = np.nanmean(enh[:, 2]) if np.isfinite(enh[:, 2]).any() else 0.0
    frame = LocalFrame(crs, project_origin(filled))
    local = dict(zip(ids, frame.local_from_crs(filled)))
    by_photo: dict[str, list[ImagePoint]] = {}
    for ip in image_points:
        if ip.point in local:
            by_photo.setdefault(ip.photo, []).append(ip)
    format_mm = min(camera.image_size_px) * camera.pixel_size_mm
    heights = []
    for obs in by_photo.values():
        mm = camera.photo_mm(np.array([[o.x_px, o.y_px] for o in obs]))
        for a, b in combinations(range(len(obs)), 2):
            d_img = float(np.hypot(*(mm[a] - mm[b])))
            if d_img > 0.05 * format_mm:
                d_gnd = float(np.hypot(*(local[obs[a].point][:2] - local[obs[b].point][:2])))
                heights.append(camera.focal_length_mm * d_gnd / d_img)
    return float(np.median(heights)) if heights else None


def flight_heights(args, camera: CameraSpec, image_points, control, crs, photos) -> tuple[float, float, str]:
    """(flying_height_m, ground_height_m, how) from the options, the GNSS heights or the image scale."""
    hs = [c.enh[2] for c in control if math.isfinite(c.enh[2])]
    ground = args.ground_height_m if args.ground_height_m is not None else (float(np.mean(hs)) if hs else 0.0)
    if args.flying_height_m is not None:
        return args.flying_height_m, ground, "given"
    cams = [p.enh[2] for p in photos if math.isfinite(p.enh[2])]
    if cams:
        return float(np.mean(cams)), ground, "mean camera height of the photos file"
    above = estimate_height_above_ground_m(camera, image_points, control, crs)
    if above is None:
        raise InputError("the flying height cannot be estimated (no photo shows two control points with E and N); "
                         "give --flying-height-m")
    return ground + above, ground, "estimated from the image scale of the control"


def camera_from_args(args, what: str) -> CameraSpec:
    missing = [flag for flag, v in (("--focal-mm", args.focal_mm), ("--pixel-size-mm", args.pixel_size_mm),
                                    ("--image-size-px W H", args.image_size_px)) if v is None]
    if missing:
        raise InputError(
            f"{what}: the camera is needed and {what} files do not hold it: give {' '.join(missing)} "
            f"(image points are pixels; the focal length and the pixel size in mm, the image size in pixels)"
        )
    w, h = args.image_size_px
    for flag, v in (("--focal-mm", args.focal_mm), ("--pixel-size-mm", args.pixel_size_mm), ("--image-size-px", w),
                    ("--image-size-px", h)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{flag} must be positive, got {v}")
    if w != int(w) or h != int(h):
        raise InputError(f"--image-size-px takes whole pixels, got {w} {h}")
    pp = (0.0, 0.0)
    if args.principal_point_mm is not None and args.principal_point_corner_mm is not None:
        raise InputError("give --principal-point-mm or --principal-point-corner-mm, not both")
    if args.principal_point_mm is not None:
        pp = tuple(args.principal_point_mm)
    elif args.principal_point_corner_mm is not None:
        cx, cy = args.principal_point_corner_mm  # from the top-left corner, y down (PhotoModeler, DBAT)
        pp = (round(cx - w * args.pixel_size_mm / 2.0, 12), round(h * args.pixel_size_mm / 2.0 - cy, 12))
    return CameraSpec(args.focal_mm, args.pixel_size_mm, (int(w), int(h)), pp,
                      tuple(args.radial_k) if args.radial_k else None,
                      tuple(args.decentering_p) if args.decentering_p else None)


# ---------------------------------------------------------------------------------------
# writing


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def _csv_text(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([_cell(v) for v in r])
    return buf.getvalue()


def image_points_csv(points: list[ImagePoint]) -> str:
    return _csv_text(["photo", "point", "x", "y", "sigma"],
                     [[p.photo, p.point, float(p.x_px), float(p.y_px), float(p.sigma_px)] for p in points])


def control_csv(control: list[ControlPoint]) -> str:
    header = ["point", "E", "N", "H", "type", "sigma_E", "sigma_N", "sigma_H"]
    with_label = any(c.label for c in control)
    rows = [[c.point, *map(float, c.enh), c.type, *map(float, c.sigma_m)] + ([c.label] if with_label else [])
            for c in control]
    return _csv_text(header + (["label"] if with_label else []), rows)


def photos_csv(photos: list[PhotoPosition]) -> str:
    return _csv_text(["photo", "E", "N", "H", "sigma_xy_m", "sigma_h_m"],
                     [[p.photo, *map(float, p.enh), float(p.sigma_xy_m), float(p.sigma_h_m)] for p in photos])


def project_toml(p: ImportedProject) -> str:
    c = p.camera
    camera = {"focal_length_mm": c.focal_length_mm, "principal_point_mm": [float(v) for v in c.principal_point_mm],
              "pixel_size_mm": c.pixel_size_mm, "image_size_px": list(c.image_size_px)}
    if c.radial_k:
        camera["radial_distortion_k"] = [float(v) for v in c.radial_k]
    if c.decentering_p:
        camera["decentering_p"] = [float(v) for v in c.decentering_p]
    measurements = {"image_points": "image_points.csv"}
    if p.photos:
        measurements["photos"] = "photos.csv"
    data = {"project": {"name": p.name, "crs": p.crs, "method": p.method}, "camera": camera,
            "measurements": measurements, "control": {"file": "control.csv"},
            "strips": [{"name": st.name, "photos": list(st.photos), "flying_height_m": round(st.flying_height_m, 3),
                        "ground_height_m": round(st.ground_height_m, 3)} for st in p.strips] or None,
            "corrections": {"refraction": bool(p.refraction), "earth_curvature": bool(p.earth_curvature)}}
    return dumps(data, comments=p.header)


def write_files(out_dir, files: dict[str, str], force: bool) -> list[Path]:
    """Write ``{name: text}`` into ``out_dir`` atomically: all into a staging folder, then renamed."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    clash = [n for n in files if (out / n).exists() and n in ("project.toml", "control.csv")]
    if clash and not force:
        raise InputError(f"{out / clash[0]} exists; give --force to replace it")
    return write_text_files(out, files, prefix=".aerotri-import-")


def write_project(p: ImportedProject, out_dir, force: bool = False) -> list[Path]:
    files = {"project.toml": project_toml(p), "image_points.csv": image_points_csv(p.image_points),
             "control.csv": control_csv(p.control)}
    if p.photos:
        files["photos.csv"] = photos_csv(p.photos)
    return write_files(out_dir, files, force)


# ---------------------------------------------------------------------------------------
# the three imports


def import_odm(args) -> tuple[ImportedProject, list[str]]:
    gcps = read_gcp_list(args.input)
    camera = camera_from_args(args, "odm")
    ids = gcp_point_ids(gcps)
    where = [_where(gcps.path, r.line) for r in gcps.rows]
    xyz = np.array([r.xyz for r in gcps.rows], dtype=float)
    crs = choose_project_crs(gcps.crs, xyz[:, :2], args.crs, where[0])
    enh = transform_enh(gcps.crs, crs, xyz, where)
    control, seen = [], set()
    for pid, e in zip(ids, enh):
        if pid not in seen:  # geo_z NaN: a horizontal-only (XY) point
            seen.add(pid)
            control.append(ControlPoint(pid, tuple(float(v) for v in e), "XYZ" if math.isfinite(e[2]) else "XY"))
    mark_check_points(control, _ids(args.check), args.check_prefix)
    sigma = args.image_sigma_px if args.image_sigma_px is not None else DEFAULT_ODM_SIGMA_PX
    image_points, obs_line = [], {}
    for pid, r, w in zip(ids, gcps.rows, where):
        key = (r.image, pid)
        if key in obs_line:
            raise InputError(f"{w}: GCP {pid!r} is measured twice on {r.image!r} (also line {obs_line[key]})")
        obs_line[key] = r.line
        # OpenSfM pixel coordinates have their origin at the centre of the top-left pixel
        image_points.append(ImagePoint(r.image, pid, r.im_xy[0] + 0.5, r.im_xy[1] + 0.5, sigma))
    measured = sorted({ip.photo for ip in image_points}, key=natural_key)
    notes = [f"project CRS {crs}" + (" (the UTM zone of the GCPs)" if crs != gcps.crs and not args.crs else ""),
             f"{len(control)} GCPs, {len(image_points)} observations on {len(measured)} images"]
    photos = read_odm_photos(args.geo, crs, measured, notes) if args.geo else []
    return _assemble(args, "odm", crs, camera, image_points, control, photos, measured, notes,
                     refraction=_flag(args.refraction, True), earth_curvature=_flag(args.earth_curvature, True))


def read_odm_photos(path, crs: str, measured: list[str], notes: list[str]) -> list[PhotoPosition]:
    geo_crs, rows = read_geo_txt(path)
    enh = transform_enh(geo_crs, crs, np.array([r.xyz for r in rows], dtype=float).reshape(-1, 3),
                        [_where(Path(path), r.line) for r in rows])
    photos = [PhotoPosition(r.image, tuple(float(v) for v in e), r.horizontal_m, r.vertical_m)
              for r, e in zip(rows, enh) if r.image in measured]
    skipped = len(rows) - len(photos)
    notes.append(f"{Path(path).name}: positions of {len(photos)} photos; yaw/pitch/roll are not used")
    if skipped:
        notes.append(f"{Path(path).name}: {skipped} image(s) without GCP observations left out")
    no_h = [p.photo for p in photos if not math.isfinite(p.enh[2])]
    if no_h:
        notes.append(f"{Path(path).name}: no geo_z for {', '.join(no_h[:5])}: their positions are not used")
    return photos


def import_dbat(args) -> tuple[ImportedProject, list[str]]:
    control = read_dbat_control(args.input)
    if not args.image_points:
        raise InputError("dbat: give the image points with --image-points FILE[:SIGMA_PX] (one or more)")
    camera = camera_from_args(args, "dbat")
    image_points, seen = [], {}
    for spec in args.image_points:
        path, sigma = split_file_sigma(spec)
        if math.isnan(sigma) and args.image_sigma_px is not None:
            sigma = args.image_sigma_px
        for ip in read_dbat_image_points(path, sigma):
            key = (ip.photo, ip.point)
            if key in seen:
                raise InputError(f"{path.name}: point {ip.point!r} on image {ip.photo!r} is also in {seen[key]}")
            seen[key] = path.name
            image_points.append(ip)
    mark_check_points(control, _ids(args.check), args.check_prefix)
    crs = args.crs or "LOCAL"
    if not is_local(crs):
        _pyproj_crs(crs, "--crs")
    measured = sorted({ip.photo for ip in image_points}, key=natural_key)
    notes = [f"project CRS {crs}", f"{len(control)} control points "
             f"({sum(c.type == 'CHECK' for c in control)} check), {len(image_points)} image points on "
             f"{len(measured)} images"]
    return _assemble(args, "dbat", crs, camera, image_points, control, [], measured, notes,
                     refraction=_flag(args.refraction, False), earth_curvature=_flag(args.earth_curvature, False))


def _flag(value: bool | None, default: bool) -> bool:
    return default if value is None else value


def _assemble(args, fmt: str, crs, camera, image_points, control, photos, measured, notes, refraction: bool,
              earth_curvature: bool):
    flying, ground, how = flight_heights(args, camera, image_points, control, crs, photos)
    if flying <= ground:
        raise InputError(f"the flying height {flying:.1f} m must be above the ground height {ground:.1f} m")
    strips, strip_notes = make_strips(measured, args.strip or [], flying, ground)
    notes += strip_notes + [f"flying height {flying:.1f} m ({how}), ground height {ground:.1f} m"]
    sources = [str(args.input)] + [str(split_file_sigma(s)[0]) for s in (getattr(args, "image_points", None) or [])]
    if getattr(args, "geo", None):
        sources.append(str(args.geo))
    header = [f"Imported by `python -m aerotri_core import {fmt}` from {', '.join(Path(s).name for s in sources)}",
              "(see docs/formats.md). " + "; ".join(notes)]
    name = args.name or f"{Path(args.input).stem} ({fmt})"
    proj = ImportedProject(name, crs, args.method, camera, image_points, control, strips, photos,
                           refraction, earth_curvature, header)
    return proj, notes


def import_gcpcsv(args) -> tuple[list[ControlPoint], str, list[str]]:
    control, where, geographic = read_gcp_csv(args.input)
    source = args.input_crs or ("EPSG:4326" if geographic else None)
    target = args.crs or _existing_project_crs(Path(args.out))
    notes = []
    if source is None:
        crs = target or "as given"
        notes.append(f"coordinates copied as given ({'no --input-crs' if target else 'no CRS named'})")
    else:
        enh = np.array([c.enh for c in control], dtype=float)
        crs = choose_project_crs(source, enh[:, :2], target, where[0])
        enh = transform_enh(source, crs, enh, where)
        for c, e in zip(control, enh):
            c.enh = tuple(float(v) for v in e)
        notes.append(f"transformed from {source} to {crs}")
    mark_check_points(control, _ids(args.check), args.check_prefix)
    notes.append(f"{len(control)} control points ({sum(c.type == 'CHECK' for c in control)} check)")
    return control, crs, notes


def _existing_project_crs(out: Path) -> str | None:
    path = out / "project.toml"
    if not path.exists():
        return None
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot be read to learn the project CRS: {exc}") from None
    crs = doc.get("project", {}).get("crs")
    return crs if isinstance(crs, str) else None


def _ids(text: str | None) -> list[str]:
    return [t.strip() for t in (text or "").split(",") if t.strip()]


# ---------------------------------------------------------------------------------------
# command line


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m aerotri_core import",
                                 description="Convert other formats into an aerotri project (docs/formats.md).")
    sub = ap.add_subparsers(dest="format", required=True, metavar="FORMAT")
    odm = sub.add_parser("odm", help="OpenDroneMap gcp_list.txt [+ geo.txt] → project")
    odm.add_argument("input", metavar="GCP_LIST", help="gcp_list.txt")
    odm.add_argument("--geo", help="geo.txt: camera positions and accuracies → photos.csv")
    dbat = sub.add_parser("dbat", aliases=["photomodeler"], help="DBAT / PhotoModeler tables → project")
    dbat.add_argument("input", metavar="CONTROL", help="control table id,label,X,Y,Z,sX,sY,sZ")
    dbat.add_argument("--image-points", action="append", metavar="FILE[:SIGMA_PX]",
                      help="image points id,image,x,y in pixels, with their sigma; repeat for several files")
    for p in (odm, dbat):
        _common(p)
        cam = p.add_argument_group("camera (pixels → photo mm)")
        cam.add_argument("--focal-mm", type=float)
        cam.add_argument("--pixel-size-mm", type=float)
        cam.add_argument("--image-size-px", type=float, nargs=2, metavar=("W", "H"))
        cam.add_argument("--principal-point-mm", type=float, nargs=2, metavar=("X", "Y"),
                         help="offset from the image centre, x right, y up (aerotri's convention)")
        cam.add_argument("--principal-point-corner-mm", type=float, nargs=2, metavar=("X", "Y"),
                         help="from the top-left corner of the sensor, y down (PhotoModeler's and DBAT's)")
        cam.add_argument("--radial-k", type=float, nargs="+", metavar="K",
                         help="dr = k0 r + k1 r^3 + k2 r^5 + k3 r^7 (mm)")
        cam.add_argument("--decentering-p", type=float, nargs=2, metavar=("P1", "P2"))
        blk = p.add_argument_group("block")
        blk.add_argument("--image-sigma-px", type=float, help="sigma of the image points (odm default 1 px)")
        blk.add_argument("--strip", action="append", metavar="NAME=ID,ID,…",
                         help="a strip, photos in flight order; repeat (default: one strip of all photos)")
        blk.add_argument("--flying-height-m", type=float, help="default: from GNSS heights or the image scale")
        blk.add_argument("--ground-height-m", type=float, help="default: mean height of the control")
        blk.add_argument("--method", choices=["strip", "bundle"], default="bundle")
        blk.add_argument("--name", help="[project] name")
        rf = blk.add_mutually_exclusive_group()
        rf.add_argument("--refraction", dest="refraction", action="store_const", const=True,
                        help="correct atmospheric refraction (odm default)")
        rf.add_argument("--no-refraction", dest="refraction", action="store_const", const=False,
                        help="do not (dbat default: DBAT applies none)")
        ec = blk.add_mutually_exclusive_group()
        ec.add_argument("--earth-curvature", dest="earth_curvature", action="store_const", const=True,
                        help="correct earth curvature in a LOCAL project (odm default)")
        ec.add_argument("--no-earth-curvature", dest="earth_curvature", action="store_const", const=False,
                        help="do not (dbat default)")
    gcp = sub.add_parser("gcpcsv", help="GCP CSV with per-point accuracies → control.csv")
    gcp.add_argument("input", metavar="GCP_CSV")
    gcp.add_argument("--input-crs", help="CRS of the coordinates in the file (default: as given; lon/lat: EPSG:4326)")
    _common(gcp)
    return ap


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, help="project folder to write")
    p.add_argument("--crs", help="project CRS (odm: default the file's CRS, or its UTM zone for WGS84; dbat: LOCAL)")
    p.add_argument("--check", metavar="ID,ID", help="control points to hold out as check points")
    p.add_argument("--check-prefix", metavar="PREFIX", help="points whose name starts so are check points")
    p.add_argument("--force", action="store_true", help="replace an existing project.toml / control.csv")


def import_project(args) -> tuple[list[Path], list[str]]:
    """Convert and write, with ``args`` as the ``import`` parser gives them; (files written, notes).

    The command line and the plugin's import form both call this.
    """
    if args.format == "gcpcsv":
        control, crs, notes = import_gcpcsv(args)
        written = write_files(args.out, {"control.csv": control_csv(control)}, args.force)
        notes.insert(0, f"CRS {crs}")
    else:
        proj, notes = (import_odm if args.format == "odm" else import_dbat)(args)
        written = write_project(proj, args.out, args.force)
    return written, notes


def run_import(argv: list[str]) -> list[Path]:
    """Parse ``argv`` (without the leading ``import``), convert, write; return the files written."""
    args = _parser().parse_args(argv)
    written, notes = import_project(args)
    for n in notes:
        print(f"import {args.format}: {n}", file=sys.stderr)
    print(f"import {args.format}: wrote {', '.join(p.name for p in written)} to {args.out}", file=sys.stderr)
    return written


def main(argv: list[str] | None = None) -> int:
    """``python -m aerotri_core import FORMAT …``; returns the exit code (errors raise InputError)."""
    run_import(list(sys.argv[2:] if argv is None else argv))
    return 0
