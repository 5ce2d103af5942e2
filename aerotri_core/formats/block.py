"""What the odm and dbat imports share: the camera from the request, check points, strips, the
flying height, and the assembly of the :class:`ImportedProject`."""

from __future__ import annotations

import math
import re
from itertools import combinations
from pathlib import Path

import numpy as np

from ..errors import InputError
from .base import BlockOptions, PixelCamera
from .imported import CameraSpec, ControlPoint, ImagePoint, ImportedProject, PhotoPosition, StripSpec


def natural_key(text: str) -> list:
    """Sort key: ``IMG_2`` before ``IMG_10``."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", text)]


def parse_ids(text: str | None) -> tuple[str, ...]:
    """``"351, 410"`` → ``("351", "410")``."""
    return tuple(t.strip() for t in (text or "").split(",") if t.strip())


def parse_strip(spec: str) -> tuple[str, tuple[str, ...]]:
    """``NAME=PHOTO,PHOTO,…`` (photos in flight order) → (name, photos)."""
    name, sep, ids = spec.partition("=")
    photos = parse_ids(ids)
    if not sep or not name.strip() or not photos:
        raise InputError(f"--strip {spec!r}: expected NAME=PHOTO,PHOTO,… (photos in flight order)")
    return name.strip(), photos


def mark_check_points(control: list[ControlPoint], ids: tuple[str, ...], prefix: str | None) -> None:
    """Make the points ``ids`` and those whose name starts with ``prefix`` CHECK points."""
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


def make_strips(measured: list[str], specs: tuple[tuple[str, tuple[str, ...]], ...], flying_height_m: float,
                ground_height_m: float) -> tuple[list[StripSpec], list[str]]:
    """The strips asked for (else one strip of all photos in natural order) and notes."""
    notes: list[str] = []
    if not specs:
        return [StripSpec("S1", sorted(measured, key=natural_key), flying_height_m, ground_height_m)], notes
    strips: list[StripSpec] = []
    seen: dict[str, str] = {}
    for name, photos in specs:
        for p in photos:
            if p not in measured:
                raise InputError(f"--strip {name}: photo {p!r} has no image measurements")
            if p in seen:
                raise InputError(f"--strip: photo {p!r} is in strips {seen[p]!r} and {name!r}")
            seen[p] = name
        strips.append(StripSpec(name, list(photos), flying_height_m, ground_height_m))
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


def flight_heights(block: BlockOptions, camera: CameraSpec, image_points, control, crs,
                   photos) -> tuple[float, float, str]:
    """(flying_height_m, ground_height_m, how) from the options, the GNSS heights or the image scale."""
    hs = [c.enh[2] for c in control if math.isfinite(c.enh[2])]
    ground = block.ground_height_m if block.ground_height_m is not None else (float(np.mean(hs)) if hs else 0.0)
    if block.flying_height_m is not None:
        return block.flying_height_m, ground, "given"
    cams = [p.enh[2] for p in photos if math.isfinite(p.enh[2])]
    if cams:
        return float(np.mean(cams)), ground, "mean camera height of the photos file"
    above = estimate_height_above_ground_m(camera, image_points, control, crs)
    if above is None:
        raise InputError("the flying height cannot be estimated (no photo shows two control points with E and N); "
                         "give the flying height")
    return ground + above, ground, "estimated from the image scale of the control"


def camera_spec(cam: PixelCamera, what: str) -> CameraSpec:
    """The camera of the request, checked; ``what`` (odm, dbat) names the format in messages."""
    focal_mm, pixel_mm, size_px = cam.focal_mm, cam.pixel_size_mm, cam.image_size_px
    if focal_mm is None or pixel_mm is None or size_px is None:
        missing = [flag for flag, v in (("--focal-mm", focal_mm), ("--pixel-size-mm", pixel_mm),
                                        ("--image-size-px W H", size_px)) if v is None]
        raise InputError(
            f"{what}: the camera is needed and {what} files do not hold it: give {' '.join(missing)} "
            f"(image points are pixels; the focal length and the pixel size in mm, the image size in pixels)"
        )
    w, h = size_px
    for flag, v in (("--focal-mm", focal_mm), ("--pixel-size-mm", pixel_mm), ("--image-size-px", w),
                    ("--image-size-px", h)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{flag} must be positive, got {v}")
    if w != int(w) or h != int(h):
        raise InputError(f"--image-size-px takes whole pixels, got {w} {h}")
    pp = (0.0, 0.0)
    if cam.principal_point_mm is not None and cam.principal_point_corner_mm is not None:
        raise InputError("give --principal-point-mm or --principal-point-corner-mm, not both")
    if cam.principal_point_mm is not None:
        pp = _pair(cam.principal_point_mm)
    elif cam.principal_point_corner_mm is not None:
        cx, cy = cam.principal_point_corner_mm  # from the top-left corner, y down (PhotoModeler, DBAT)
        pp = (round(cx - w * pixel_mm / 2.0, 12), round(h * pixel_mm / 2.0 - cy, 12))
    return CameraSpec(focal_mm, pixel_mm, (int(w), int(h)), pp,
                      tuple(cam.radial_k) if cam.radial_k else None,
                      _pair(cam.decentering_p) if cam.decentering_p else None)


def _pair(values: tuple[float, float]) -> tuple[float, float]:
    """Two numbers (a tuple or a list of two) as a tuple."""
    a, b = values
    return (a, b)


def assemble(fmt: str, block: BlockOptions, sources: list[Path], crs: str, camera: CameraSpec,
             image_points: list[ImagePoint], control: list[ControlPoint], photos: list[PhotoPosition],
             measured: list[str], notes: list[str], refraction: bool, earth_curvature: bool) -> ImportedProject:
    """The project: strips, heights, the project.toml header naming ``sources`` (the main input first)."""
    flying, ground, how = flight_heights(block, camera, image_points, control, crs, photos)
    if flying <= ground:
        raise InputError(f"the flying height {flying:.1f} m must be above the ground height {ground:.1f} m")
    strips, strip_notes = make_strips(measured, block.strips, flying, ground)
    notes = notes + strip_notes + [f"flying height {flying:.1f} m ({how}), ground height {ground:.1f} m"]
    header = [f"Imported by `python -m aerotri_core import {fmt}` from {', '.join(Path(s).name for s in sources)}",
              "(see docs/formats.md). " + "; ".join(notes)]
    name = block.name or f"{Path(sources[0]).stem} ({fmt})"
    return ImportedProject(name, crs, block.method, camera, image_points, control, strips, photos,
                           refraction, earth_curvature, header, notes)


def flag(value: bool | None, default: bool) -> bool:
    return default if value is None else value
