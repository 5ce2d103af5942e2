"""The core's importers called from the plugin (no Qt): a typed request → the importers'
options → the files of ``python -m aerotri_core import odm|dbat|gcpcsv`` (docs/formats.md).

The function is the one behind the command line (``importers.import_project``: ``import_odm``,
``import_dbat`` or ``import_gcpcsv``, then ``write_project`` / ``write_files``, which write
atomically), so the plugin and the command line write the same bytes. Errors are the core's
:class:`AerotriError` with the core's message; nothing is written before the whole import
has succeeded.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

from ..core import import_project

FORMATS = {"odm": "OpenDroneMap", "dbat": "DBAT / PhotoModeler", "gcpcsv": "GCP CSV"}


@dataclass
class CameraFields:
    """What the odm and dbat importers need of the camera (their files do not hold it)."""

    focal_mm: float
    pixel_size_mm: float
    image_size_px: tuple[int, int]
    principal_point_mm: tuple[float, float] = (0.0, 0.0)
    #: True: ``principal_point_mm`` is measured from the top-left sensor corner, y down
    #: (PhotoModeler, DBAT: ``--principal-point-corner-mm``); False: from the image centre,
    #: y up (aerotri: ``--principal-point-mm``).
    from_corner: bool = False


@dataclass
class ImportRequest:
    """One import, as the form (or a script) asks for it."""

    format: str  # "odm" | "dbat" | "gcpcsv"
    input_path: str  # gcp_list.txt | the control table | the GCP CSV
    out_dir: str
    camera: CameraFields | None = None  # odm and dbat
    geo_path: str | None = None  # odm: geo.txt
    image_points: list[tuple[str, float]] = field(default_factory=list)  # dbat: (file, sigma px)
    crs: str | None = None  # None: the importer's default; "LOCAL" or any CRS pyproj reads
    input_crs: str | None = None  # gcpcsv: the CRS of the file's coordinates
    check: str = ""  # ids separated by commas
    image_sigma_px: float | None = None  # odm: default 1 px
    force: bool = False  # replace an existing project.toml / control.csv


@dataclass
class ImportResult:
    format: str
    out_dir: Path
    written: list[Path]
    notes: list[str]
    project_path: Path | None  # project.toml in out_dir, when there is one


def options(request: ImportRequest) -> argparse.Namespace:
    """The options the command line's parser would make for ``request`` (every attribute the
    importers read; tests compare the names with the parser's)."""
    if request.format not in FORMATS:
        raise ValueError(f"unknown import format {request.format!r}")
    ns = argparse.Namespace(format=request.format, input=request.input_path, out=request.out_dir,
                            crs=request.crs or None, check=request.check.strip() or None, check_prefix=None,
                            force=request.force)
    if request.format == "gcpcsv":
        ns.input_crs = request.input_crs or None
        return ns
    cam = request.camera
    if cam is None:
        raise ValueError(f"{request.format}: the camera fields are needed")
    w, h = cam.image_size_px
    pp = (float(cam.principal_point_mm[0]), float(cam.principal_point_mm[1]))
    ns.focal_mm, ns.pixel_size_mm = float(cam.focal_mm), float(cam.pixel_size_mm)
    ns.image_size_px = [float(w), float(h)]  # as argparse gives them (type=float)
    ns.principal_point_mm = None if cam.from_corner else list(pp)
    ns.principal_point_corner_mm = list(pp) if cam.from_corner else None
    ns.radial_k = ns.decentering_p = None
    ns.image_sigma_px = request.image_sigma_px
    ns.strip = None
    ns.flying_height_m = ns.ground_height_m = None
    ns.method = "bundle"
    ns.name = None
    ns.refraction = ns.earth_curvature = None  # the format's defaults
    if request.format == "odm":
        ns.geo = request.geo_path or None
    else:
        ns.image_points = [f"{path}:{float(sigma)!r}" for path, sigma in request.image_points]
    return ns


def run_import(request: ImportRequest) -> ImportResult:
    """Convert and write; the files written and the importer's notes.

    :raises AerotriError: the core's message (bad input, a file that exists without ``force``,
        a folder that cannot be written); nothing is then written.
    """
    ns = options(request)
    written, notes = import_project(ns)
    out = Path(ns.out)
    project_path = out / "project.toml"
    return ImportResult(ns.format, out, list(written), list(notes), project_path if project_path.is_file() else None)
