"""Coordinate reference systems: every parsing and classifying of a CRS string, in one place.

A project CRS is the text the user gave (``[project] crs``, ``--crs``): ``"LOCAL"`` for an
engineering system, or anything pyproj reads (``EPSG:32616``, a PROJ string, WKT).
OpenDroneMap files name theirs on their first line, also as ``WGS84 UTM 16N`` or ``WGS84``.

    is_local(text)                       "LOCAL" (any case, spaces around)?
    parse_crs(text, what)                a pyproj CRS, or InputError naming ``what``
    parse_odm_crs(text, where)           an OpenDroneMap CRS line → a CRS string
    horizontal_crs(crs)                  the horizontal part of a compound CRS
    is_wgs84_geographic(crs)             geographic on the WGS84 datum (any realisation)?
    require_projected(text, what)        InputError unless projected (or LOCAL)
    utm_zone(lon, lat) / utm_crs_for     the WGS84 UTM zone of a position (Norway, Svalbard)
    wkt(text) / prj_text(text)           WKT2 (Solution.crs_wkt) / a .prj file's WKT1-or-2
    epsg_or_proj4(text)                  an EPSG code, else a PROJ string (geo.txt's first line)
    urn(text)                            the OGC URN GeoJSON's "crs" member names
    choose_project_crs(...)              the project CRS of an import
    transform_enh(...)                   E, N, H between two CRSs (NaN allowed)

pyproj is imported on first use; nothing here needs it for ``LOCAL``.
"""

from __future__ import annotations

import re
import warnings

import numpy as np

from ..errors import InputError

LOCAL = "LOCAL"
WGS84 = "EPSG:4326"
UTM_LAT_RANGE_DEG = (-80.0, 84.0)
_ODM_UTM = re.compile(r"^WGS\s*84\s+UTM\s+(\d{1,2})\s*([NS]?)$", re.IGNORECASE)


def is_local(text: str) -> bool:
    """``"LOCAL"``: an engineering (Cartesian) system, not a geodetic CRS."""
    return text.strip().upper() == LOCAL


def parse_crs(text: str, what: str):
    """The pyproj CRS of ``text``; an :class:`InputError` starting with ``what`` (e.g.
    ``"[project] crs"``, ``"gcp_list.txt, line 1:"``) when pyproj cannot read it."""
    import pyproj

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return pyproj.CRS.from_user_input(text)
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"{what} {text!r} is not a CRS pyproj can read: {exc}") from None


def parse_odm_crs(text: str, where: str) -> str:
    """An OpenDroneMap CRS line (``EPSG:32616``, a PROJ string, ``WGS84 UTM 16N``, ``WGS84``) as
    a CRS string for pyproj and project.toml."""
    s = text.strip()
    m = _ODM_UTM.match(s)
    if m:
        zone = int(m.group(1))
        if not 1 <= zone <= 60:
            raise InputError(f"{where}: UTM zone must be 1…60, got {s!r}")
        return utm_epsg(zone, south=m.group(2).upper() == "S")
    if s.upper() in ("WGS84", "WGS 84"):
        return WGS84
    if re.match(r"^[-+]?\d", s):
        raise InputError(
            f"{where}: the first line must name the CRS (EPSG:32616, a PROJ string or WGS84 UTM 16N), "
            f"got a row of numbers {s[:40]!r}"
        )
    parse_crs(s, f"{where}:")
    return s


def horizontal_crs(crs):
    """The horizontal CRS of a compound CRS (its first member), else the CRS itself."""
    return crs.sub_crs_list[0] if crs.is_compound else crs


def is_wgs84_geographic(crs) -> bool:
    """Geographic (lon/lat) on the World Geodetic System 1984 datum (EPSG:4326, its ensembles)."""
    return bool(crs.is_geographic and "World Geodetic System 1984" in crs.datum.name)


def require_projected(text: str, what: str) -> None:
    """An :class:`InputError` unless the CRS ``text`` is projected (easting, northing in metres)
    or LOCAL; ``what`` names who needs it (e.g. ``"orthority"``)."""
    if is_local(text):
        return
    horizontal = horizontal_crs(parse_crs(text, "the project CRS"))
    if not horizontal.is_projected:
        raise InputError(f"{what} needs a projected CRS (easting, northing in metres); the project CRS "
                         f"{text!r} is {'geographic' if horizontal.is_geographic else 'not projected'}")


def utm_epsg(zone: int, south: bool) -> str:
    """``EPSG:326zz`` (north) or ``EPSG:327zz`` (south): WGS84 / UTM zone ``zone``."""
    return f"EPSG:{(32700 if south else 32600) + zone}"


def utm_zone(lon_deg: float, lat_deg: float, exceptions: bool = True) -> int:
    """The UTM zone number (1…60) of a position: 6° wide from 180°W; with ``exceptions`` the
    Norway (32V) and Svalbard (31X…37X) zones of the UTM grid (NGA.SIG.0012, 2.1.2)."""
    lon = (lon_deg + 180.0) % 360.0 - 180.0
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    if exceptions:
        if 56.0 <= lat_deg < 64.0 and 3.0 <= lon < 12.0:
            zone = 32
        elif 72.0 <= lat_deg:
            for lo, hi, z in ((0.0, 9.0, 31), (9.0, 21.0, 33), (21.0, 33.0, 35), (33.0, 42.0, 37)):
                if lo <= lon < hi:
                    zone = z
    return zone


def utm_crs_for(lon_deg: float, lat_deg: float) -> str:
    """The WGS84 UTM zone (EPSG:326zz north, 327zz south) of a position, with the Norway and
    Svalbard exceptions; an :class:`InputError` outside UTM's latitudes (80°S…84°N)."""
    lo, hi = UTM_LAT_RANGE_DEG
    if not lo <= lat_deg <= hi:
        raise InputError(f"latitude {lat_deg:.4f}° is outside UTM (80°S…84°N): give a projected --crs")
    return utm_epsg(utm_zone(lon_deg, lat_deg), south=lat_deg < 0)


def wkt(text: str) -> str:
    """The CRS as WKT2 (``Solution.crs_wkt``); empty for LOCAL."""
    if is_local(text):
        return ""
    return parse_crs(text, "the project CRS").to_wkt()


def prj_text(text: str) -> str | None:
    """The CRS as WKT for a ``.prj`` file (WKT1 as GDAL writes it where it can express the CRS,
    else WKT2); None for LOCAL."""
    if is_local(text):
        return None
    c = parse_crs(text, "the project CRS")
    try:
        out = c.to_wkt("WKT1_GDAL")
    except Exception:  # pyproj raises CRSError or returns None for CRSs WKT1 cannot hold
        out = None
    return out if out else c.to_wkt("WKT2_2019")


def epsg_or_proj4(text: str) -> str:
    """``EPSG:n`` when the CRS has an EPSG code, else its PROJ string (an OpenDroneMap CRS line)."""
    if is_local(text):
        raise InputError("LOCAL is not a geodetic CRS: it has no EPSG code and no PROJ string")
    c = parse_crs(text, "the project CRS")
    epsg = c.to_epsg()
    if epsg:
        return f"EPSG:{epsg}"
    with warnings.catch_warnings():  # "you will likely lose important projection information": geo.txt wants it
        warnings.simplefilter("ignore")
        return c.to_proj4()


def urn(text: str) -> str:
    """The name GeoJSON's (2008) ``crs`` member gives: ``urn:ogc:def:crs:EPSG::n`` for ``EPSG:n``,
    else the text as given."""
    if text.upper().startswith("EPSG:"):
        return f"urn:ogc:def:crs:EPSG::{text.split(':', 1)[1]}"
    return text


# ---------------------------------------------------------------------------------------
# imports: the project CRS, and coordinates into it


def choose_project_crs(source_crs: str, xy: np.ndarray, requested: str | None, where: str) -> str:
    """The project CRS: ``requested``, else the source CRS when it is projected (or LOCAL), else the
    UTM zone of the points (lon, lat: ``xy``, N×2, NaN allowed) when the source is geographic WGS84."""
    if requested:
        if not is_local(requested):
            parse_crs(requested, "--crs:")
        return requested
    if is_local(source_crs):
        return source_crs
    src = parse_crs(source_crs, f"{where}:")
    if not src.is_geographic:
        return source_crs
    if not is_wgs84_geographic(src):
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
    """E, N, H (N×3, NaN allowed) from ``source_crs`` to ``target_crs`` with pyproj; ``where``
    names each row (``file, line n``) for the messages.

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

    src, dst = parse_crs(source_crs, "source CRS"), parse_crs(target_crs, "--crs:")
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
