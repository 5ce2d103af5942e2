"""The core's importers called from the plugin (no Qt): the form's request → the core's typed
request (``OdmImport``, ``DbatImport``, ``GcpCsvImport``) → the files of
``python -m aerotri_core import odm|dbat|gcpcsv`` (docs/formats.md).

The function is the one behind the command line (``formats.import_project``, which writes
atomically), so the plugin and the command line write the same bytes. Errors are the core's
:class:`AerotriError` with the core's message; nothing is written before the whole import
has succeeded.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core import import_project, module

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


#: what an import gives: the core's ``formats.ImportResult`` itself (``format``, ``out_dir``,
#: ``written``, ``notes``, ``project_path``); the core is loaded through ``plugin.core`` only,
#: so the name is for annotations
ImportResult = Any


def core_request(request: ImportRequest) -> formats.OdmImport | formats.DbatImport | formats.GcpCsvImport:  # noqa: F821
    """The core's typed request for ``request`` (the one the command line builds from the same
    input; tests compare them)."""
    formats = module("formats")
    if request.format not in FORMATS:
        raise ValueError(f"unknown import format {request.format!r}")
    common = dict(out_dir=Path(request.out_dir), crs=request.crs or None,
                  check=tuple(t.strip() for t in request.check.split(",") if t.strip()), force=request.force)
    if request.format == "gcpcsv":
        return formats.GcpCsvImport(Path(request.input_path), input_crs=request.input_crs or None, **common)
    cam = request.camera
    if cam is None:
        raise ValueError(f"{request.format}: the camera fields are needed")
    pp = (float(cam.principal_point_mm[0]), float(cam.principal_point_mm[1]))
    camera = formats.PixelCamera(float(cam.focal_mm), float(cam.pixel_size_mm),
                                 (float(cam.image_size_px[0]), float(cam.image_size_px[1])),
                                 principal_point_mm=None if cam.from_corner else pp,
                                 principal_point_corner_mm=pp if cam.from_corner else None)
    block = formats.BlockOptions(image_sigma_px=request.image_sigma_px)  # the format's other defaults
    if request.format == "odm":
        return formats.OdmImport(Path(request.input_path), geo=Path(request.geo_path) if request.geo_path else None,
                                 camera=camera, block=block, **common)
    return formats.DbatImport(Path(request.input_path),
                              tuple(formats.ImagePointsFile(Path(path), float(sigma))
                                    for path, sigma in request.image_points),
                              camera=camera, block=block, **common)


def run_import(request: ImportRequest) -> ImportResult:
    """Convert and write; the files written and the importer's notes.

    :raises AerotriError: the core's message (bad input, a file that exists without ``force``,
        a folder that cannot be written); nothing is then written.
    """
    return import_project(core_request(request))
