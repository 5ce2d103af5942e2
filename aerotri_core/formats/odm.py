"""OpenDroneMap: ``gcp_list.txt`` [+ ``geo.txt``] → a project, and a solution → ``geo.txt``.

``gcp_list.txt``: a CRS line, then ``geo_x geo_y geo_z im_x im_y image_name [gcp_name]
[extras…]`` (OpenSfM pixels: origin at the centre of the top-left pixel). ``geo.txt``: a CRS
line, then ``image_name geo_x geo_y [geo_z] [yaw pitch roll] [horz_acc vert_acc]``. See
docs/formats.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import choose_project_crs, epsg_or_proj4, is_local, parse_odm_crs, transform_enh
from .base import OdmImport
from .block import assemble, camera_spec, flag, mark_check_points, natural_key
from .imported import ControlPoint, ImagePoint, ImportedProject, PhotoPosition, triple
from .text import NAN, data_lines, number, sigma, where

DEFAULT_ODM_SIGMA_PX = 1.0  # a GCP clicked in an image: one pixel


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
    crs = parse_odm_crs(lines[0][1], where(path, lines[0][0]))
    rows = []
    for n, text in lines[1:]:
        f = text.split()
        w = where(path, n)
        if len(f) < 6:
            raise InputError(f"{w}: {len(f)} field(s); expected geo_x geo_y geo_z im_x im_y image_name [gcp_name]")
        x, y = number(f[0], w, "geo_x"), number(f[1], w, "geo_y")
        z = number(f[2], w, "geo_z", allow_nan=True)
        rows.append(GcpObservation(n, (x, y, z), (number(f[3], w, "im_x"), number(f[4], w, "im_y")), f[5],
                                   f[6] if len(f) > 6 else None))
    if not rows:
        raise InputError(f"{path.name}: no GCP observations after the CRS line")
    return GcpList(path, crs, rows)


def gcp_point_ids(gcps: GcpList) -> list[str]:
    """A point id per row: the gcp_name, else ``GCP1``, ``GCP2``… per distinct coordinates (as
    OpenSfM groups unnamed rows)."""
    ids: list[str] = []
    by_xyz: dict[tuple, str] = {}
    first: dict[str, GcpObservation] = {}
    for r in gcps.rows:
        if r.name is not None:
            pid = r.name
        else:
            key = tuple("nan" if math.isnan(v) else v for v in r.xyz)
            pid = by_xyz.setdefault(key, f"GCP{len(by_xyz) + 1}")
        prev = first.setdefault(pid, r)
        if not np.array_equal(np.array(prev.xyz), np.array(r.xyz), equal_nan=True):
            raise InputError(
                f"{where(gcps.path, r.line)}: GCP {pid!r} has coordinates {r.xyz}, but {prev.xyz} on line {prev.line}"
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
    crs = parse_odm_crs(lines[0][1], where(path, lines[0][0]))
    rows: list[GeoRow] = []
    seen: dict[str, int] = {}
    for n, text in lines[1:]:
        f = text.split()
        w = where(path, n)
        if len(f) < 3:
            raise InputError(f"{w}: {len(f)} field(s); expected image_name geo_x geo_y [geo_z] [yaw pitch roll] "
                             f"[horz_acc vert_acc]")
        if f[0] in seen:
            raise InputError(f"{w}: image {f[0]!r} appears twice (also line {seen[f[0]]})")
        seen[f[0]] = n
        z = number(f[3], w, "geo_z", allow_nan=True) if len(f) > 3 else NAN
        for k, what in ((4, "yaw"), (5, "pitch"), (6, "roll")):
            if len(f) > k:
                number(f[k], w, what, allow_nan=True)
        horiz = sigma(f[7], w, "horz_acc") if len(f) > 7 else NAN
        vert = sigma(f[8], w, "vert_acc") if len(f) > 8 else NAN
        rows.append(GeoRow(n, f[0], (number(f[1], w, "geo_x"), number(f[2], w, "geo_y"), z), horiz, vert))
    return crs, rows


def read_odm_photos(path, crs: str, measured: list[str], notes: list[str]) -> list[PhotoPosition]:
    """The camera positions of ``geo.txt`` in the project CRS, for the photos with measurements."""
    geo_crs, rows = read_geo_txt(path)
    enh = transform_enh(geo_crs, crs, np.array([r.xyz for r in rows], dtype=float).reshape(-1, 3),
                        [where(Path(path), r.line) for r in rows])
    photos = [PhotoPosition(r.image, triple(e), r.horizontal_m, r.vertical_m)
              for r, e in zip(rows, enh) if r.image in measured]
    skipped = len(rows) - len(photos)
    notes.append(f"{Path(path).name}: positions of {len(photos)} photos; yaw/pitch/roll are not used")
    if skipped:
        notes.append(f"{Path(path).name}: {skipped} image(s) without GCP observations left out")
    no_h = [p.photo for p in photos if not math.isfinite(p.enh[2])]
    if no_h:
        notes.append(f"{Path(path).name}: no geo_z for {', '.join(no_h[:5])}: their positions are not used")
    return photos


class OdmImporter:
    name = "odm"
    aliases: tuple[str, ...] = ()
    request_type = OdmImport
    summary = "OpenDroneMap gcp_list.txt [+ geo.txt] → project"

    def read(self, request: OdmImport) -> ImportedProject:
        gcps = read_gcp_list(request.gcp_list)
        camera = camera_spec(request.camera, "odm")
        ids = gcp_point_ids(gcps)
        rows_at = [where(gcps.path, r.line) for r in gcps.rows]
        xyz = np.array([r.xyz for r in gcps.rows], dtype=float)
        crs = choose_project_crs(gcps.crs, xyz[:, :2], request.crs, rows_at[0])
        enh = transform_enh(gcps.crs, crs, xyz, rows_at)
        control, seen = [], set()
        for pid, e in zip(ids, enh):
            if pid not in seen:  # geo_z NaN: a horizontal-only (XY) point
                seen.add(pid)
                control.append(ControlPoint(pid, triple(e), "XYZ" if math.isfinite(e[2]) else "XY"))
        mark_check_points(control, request.check, request.check_prefix)
        block = request.block
        sigma_px = block.image_sigma_px if block.image_sigma_px is not None else DEFAULT_ODM_SIGMA_PX
        image_points: list[ImagePoint] = []
        obs_line: dict[tuple[str, str], int] = {}
        for pid, r, w in zip(ids, gcps.rows, rows_at):
            key = (r.image, pid)
            if key in obs_line:
                raise InputError(f"{w}: GCP {pid!r} is measured twice on {r.image!r} (also line {obs_line[key]})")
            obs_line[key] = r.line
            # OpenSfM pixel coordinates have their origin at the centre of the top-left pixel
            image_points.append(ImagePoint(r.image, pid, r.im_xy[0] + 0.5, r.im_xy[1] + 0.5, sigma_px))
        measured = sorted({ip.photo for ip in image_points}, key=natural_key)
        notes = [f"project CRS {crs}" + (" (the UTM zone of the GCPs)" if crs != gcps.crs and not request.crs else ""),
                 f"{len(control)} GCPs, {len(image_points)} observations on {len(measured)} images"]
        photos = read_odm_photos(request.geo, crs, measured, notes) if request.geo else []
        sources = [request.gcp_list] + ([request.geo] if request.geo else [])
        return assemble("odm", block, sources, crs, camera, image_points, control, photos, measured, notes,
                        refraction=flag(block.refraction, True), earth_curvature=flag(block.earth_curvature, True))


# ---------------------------------------------------------------------------------------
# export: geo.txt


def _num(v: float, decimals: int) -> str:
    return "" if not math.isfinite(v) else f"{v:.{decimals}f}"


def odm_geo_text(solution) -> str:
    """OpenDroneMap's geo.txt: the CRS line, then ``image x y z 0 0 0 horz_acc vert_acc``
    (angles 0: "not available" to ODM; accuracies from the adjusted sigmas, when estimated)."""
    if is_local(solution.crs):
        raise InputError("geo.txt needs a geodetic CRS; this project's CRS is LOCAL")
    lines = [epsg_or_proj4(solution.crs)]
    for p in solution.photos:
        row = [p["photo"], _num(p["E"], 6), _num(p["N"], 6), _num(p["H"], 6)]
        se, sn, sh = (p.get(k, math.nan) for k in ("sigma_E", "sigma_N", "sigma_H"))
        if all(math.isfinite(v) for v in (se, sn, sh)):
            row += ["0", "0", "0", _num(math.sqrt((se * se + sn * sn) / 2.0), 6), _num(sh, 6)]
        lines.append(" ".join(row))
    return "\n".join(lines) + "\n"


class OdmGeoExporter:
    name = "odm-geo"
    summary = "OpenDroneMap geo.txt (camera positions and accuracies)"
    uses_project = False

    def files(self, solution, project=None) -> dict[str, str]:
        return {"geo.txt": odm_geo_text(solution)}


IMPORTER = OdmImporter()
EXPORTER = OdmGeoExporter()
