"""DBAT / PhotoModeler tables → a project.

The control table: ``id, label, X, Y, Z, sX, sY, sZ`` (or ``id, label, X, Y, Z``), metres, a
sigma of 0 meaning "fixed". Image point files: ``id, image, x, y`` in pixels (origin at the
top-left corner of the top-left pixel), one sigma per file. ``#`` comments. See docs/formats.md.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..errors import InputError
from ..geometry.crs import LOCAL, is_local, parse_crs
from .base import DbatImport, ImagePointsFile
from .block import assemble, camera_spec, flag, mark_check_points, natural_key
from .imported import ControlPoint, ImagePoint, ImportedProject, triple
from .text import NAN, data_lines, fields, number, sigma, where

FIXED_SIGMA_M = 1e-4  # DBAT's sigma 0 ("fixed") becomes this


def read_dbat_control(path) -> list[ControlPoint]:
    """``id, label, X, Y, Z, sX, sY, sZ`` (or ``id, label, X, Y, Z``), metres; ``#`` comments."""
    path = Path(path)
    out: list[ControlPoint] = []
    seen: dict[str, int] = {}
    for n, text in data_lines(path, "control"):
        f, w = fields(text), where(path, n)
        if len(f) not in (5, 8):
            raise InputError(f"{w}: {len(f)} field(s); expected id, label, X, Y, Z, sX, sY, sZ")
        if f[0] in seen:
            raise InputError(f"{w}: control point {f[0]!r} appears twice (also line {seen[f[0]]})")
        seen[f[0]] = n
        xyz = triple(number(v, w, c) for v, c in zip(f[2:5], "XYZ"))
        given = tuple(sigma(v, w, c) for v, c in zip(f[5:8], ("sX", "sY", "sZ"))) if len(f) == 8 else (NAN,) * 3
        sig = triple(FIXED_SIGMA_M if s == 0 else s for s in given)
        out.append(ControlPoint(f[0], xyz, "XYZ", sig, f[1]))
    if not out:
        raise InputError(f"{path.name}: no control points")
    return out


def read_dbat_image_points(path, sigma_px: float = NAN) -> list[ImagePoint]:
    """``id, image, x, y`` in pixels (origin at the top-left corner of the top-left pixel)."""
    path = Path(path)
    out: list[ImagePoint] = []
    seen: dict[tuple[str, str], int] = {}
    for n, text in data_lines(path, "image points"):
        f, w = fields(text), where(path, n)
        if len(f) != 4:
            raise InputError(f"{w}: {len(f)} field(s); expected id, image, x, y (pixels)")
        key = (f[1], f[0])
        if key in seen:
            raise InputError(f"{w}: point {f[0]!r} on image {f[1]!r} is measured twice (also line {seen[key]})")
        seen[key] = n
        out.append(ImagePoint(f[1], f[0], number(f[2], w, "x"), number(f[3], w, "y"), sigma_px))
    if not out:
        raise InputError(f"{path.name}: no image points")
    return out


def split_file_sigma(spec: str) -> ImagePointsFile:
    """``FILE[:SIGMA_PX]`` (the command line's ``--image-points``): the sigma after the last colon
    when it is a number (Windows paths keep their drive letter)."""
    head, sep, tail = spec.rpartition(":")
    if sep and head:
        try:
            value = float(tail)
        except ValueError:
            if not Path(spec).exists() and Path(head).is_file():  # FILE:SIGMA with a sigma that is no number
                raise InputError(f"--image-points {spec}: the sigma after ':' must be a positive number of "
                                 f"pixels, got {tail!r}") from None
            return ImagePointsFile(Path(spec))
        if not math.isfinite(value) or value <= 0:
            raise InputError(f"--image-points {spec}: the sigma after ':' must be a positive number of pixels")
        return ImagePointsFile(Path(head), value)
    return ImagePointsFile(Path(spec))


class DbatImporter:
    name = "dbat"
    aliases = ("photomodeler",)
    request_type = DbatImport
    summary = "DBAT / PhotoModeler tables → project"

    def read(self, request: DbatImport) -> ImportedProject:
        control = read_dbat_control(request.control)
        if not request.image_points:
            raise InputError("dbat: give the image points with --image-points FILE[:SIGMA_PX] (one or more)")
        camera = camera_spec(request.camera, "dbat")
        block = request.block
        image_points: list[ImagePoint] = []
        seen: dict[tuple[str, str], str] = {}
        for spec in request.image_points:
            sigma_px = spec.sigma_px if spec.sigma_px is not None else block.image_sigma_px
            for ip in read_dbat_image_points(spec.path, NAN if sigma_px is None else sigma_px):
                key = (ip.photo, ip.point)
                if key in seen:
                    raise InputError(f"{spec.path.name}: point {ip.point!r} on image {ip.photo!r} is also in "
                                     f"{seen[key]}")
                seen[key] = spec.path.name
                image_points.append(ip)
        mark_check_points(control, request.check, request.check_prefix)
        crs = request.crs or LOCAL
        if not is_local(crs):
            parse_crs(crs, "--crs:")
        measured = sorted({ip.photo for ip in image_points}, key=natural_key)
        notes = [f"project CRS {crs}", f"{len(control)} control points "
                 f"({sum(c.type == 'CHECK' for c in control)} check), {len(image_points)} image points on "
                 f"{len(measured)} images"]
        sources = [request.control] + [s.path for s in request.image_points]
        return assemble("dbat", block, sources, crs, camera, image_points, control, [], measured, notes,
                        refraction=flag(block.refraction, False),
                        earth_curvature=flag(block.earth_curvature, False))


IMPORTER = DbatImporter()
