"""The part of a project that measuring needs — before there are any measurements.

``read_project`` checks a project whose tables are complete; a project of fresh scans has no
fiducial table and no image points yet. ``read_scan_project`` reads the same project file
(with the same section readers, so the same rules and messages) but only cameras, strips, the
photos file's cameras, ``[photos] images`` and the table paths; the tables are read when they
exist (``existing_fiducials``, ``existing_image_points``).

``PhotoFrame`` is the scan px ⇄ fiducial mm mapping of one photo: the interior orientation
fitted to the fiducial table (film) or the pixel grid (digital), through
``imaging.forward.ImageModel`` (the one place that knows it).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from ..errors import InputError
from ..imaging.forward import ImageModel
from ..imaging.refine import fit_interior
from ..project import Camera, CameraKind, Strip
from ..project.document import load_document
from ..project.reader import _Section, read_cameras, read_images, read_strips  # the project file's own section readers
from ..project.tables import read_table
from ..raster import RasterReader, open_scan
from ..raster.levels import OverviewLevels


@dataclass
class ScanProject:
    """Cameras, strips and scans of a project file; table paths (they may not exist yet)."""

    path: Path
    cameras: dict[str, Camera]
    photo_camera: dict[str, str]
    strips: list[Strip]
    images: str
    image_points_path: Path
    fiducials_path: Path | None
    control_path: Path | None
    photo_enh: dict[str, np.ndarray] = field(default_factory=dict)  # GNSS positions from the photos file
    interior_tolerance_um: float = 30.0  # [adjustment] interior_tolerance_um: the fiducial gate (as run's)

    @property
    def photos(self) -> list[str]:
        return [p for s in self.strips for p in s.photos]

    def camera_of(self, photo: str) -> Camera:
        return self.cameras[self.photo_camera[photo]]

    def image_path(self, photo: str) -> Path:
        if not self.images:
            raise InputError(f"{self.path.name}: [photos] images is not given; the scans of the photos are needed "
                             '(e.g. images = "scans/{photo}.tif")')
        return self.path.parent / self.images.replace("{photo}", photo)


def read_scan_project(path) -> ScanProject:
    """Read the project file for measuring (see the module docstring)."""
    path = Path(path)
    doc = load_document(path)
    file, base = path.name, path.parent
    cameras = read_cameras(doc, file)
    strips = read_strips(doc, file)
    meas = _Section(doc.get("measurements", {}), "measurements", file)
    photo_camera: dict[str, str] = {}
    photo_enh: dict[str, np.ndarray] = {}
    if meas.has("photos") and (base / meas.text("photos")).is_file():
        t = read_table(base / meas.text("photos"), ["photo"], "photos")
        for i, row in enumerate(t.rows):
            p = t.text(i, "photo")
            if row.get("camera"):
                if row["camera"] not in cameras:
                    raise InputError(f"{t.where(i)}: camera {row['camera']!r} is not defined")
                photo_camera[p] = row["camera"]
            if all(row.get(c, "") != "" for c in ("E", "N", "H")):
                photo_enh[p] = np.array([t.number(i, c) for c in ("E", "N", "H")])
    for p in (p for s in strips for p in s.photos):
        if p not in photo_camera:
            if len(cameras) > 1:
                raise InputError(f"{file}: photo {p!r} has no camera; with several cameras a photos file is needed")
            photo_camera[p] = next(iter(cameras))
    film = any(c.kind == CameraKind.FILM for c in cameras.values())
    fid = base / meas.text("fiducial_marks") if film else None
    ctrl = _Section(doc.get("control", {}), "control", file)
    return ScanProject(
        path=path, cameras=cameras, photo_camera=photo_camera, strips=strips,
        images=read_images(doc, file, [p for s in strips for p in s.photos]),
        image_points_path=base / meas.text("image_points"), fiducials_path=fid,
        control_path=base / ctrl.text("file") if ctrl.has("file") else None, photo_enh=photo_enh,
        interior_tolerance_um=_Section(doc.get("adjustment", {}), "adjustment", file).number(
            "interior_tolerance_um", 30.0, positive=True))


def existing_fiducials(project: ScanProject) -> dict[str, dict[str, np.ndarray]]:
    """The fiducial table as {photo: {mark: (x, y)}}; empty when the file does not exist."""
    path = project.fiducials_path
    if path is None or not path.is_file():
        return {}
    t = read_table(path, ["photo", "mark", "x", "y"], "fiducial marks")
    out: dict[str, dict[str, np.ndarray]] = {}
    for i in range(len(t.rows)):
        out.setdefault(t.text(i, "photo"), {})[t.text(i, "mark")] = np.array([t.number(i, "x"), t.number(i, "y")])
    return out


@dataclass
class ImagePointRows:
    """The image-point table as rows (kept as the user wrote them, extra columns included)."""

    columns: list[str]
    rows: list[dict[str, str]]


def existing_image_points(path: Path) -> ImagePointRows:
    """The image-point table (empty when the file does not exist)."""
    if not Path(path).is_file():
        return ImagePointRows(["photo", "point", "x", "y"], [])
    t = read_table(path, ["photo", "point", "x", "y"], "image points")
    for i in range(len(t.rows)):
        t.number(i, "x")
        t.number(i, "y")
    return ImagePointRows(t.columns, t.rows)


@dataclass
class PhotoFrame:
    """Scan px ⇄ fiducial (film) or sensor (digital) mm of one photo."""

    photo: str
    model: ImageModel

    def mm_from_px(self, xy_px: np.ndarray) -> np.ndarray:
        return self.model.fiducial_mm_from_measured(np.asarray(xy_px, float).reshape(-1, 2))

    def px_from_mm(self, xy_mm: np.ndarray) -> np.ndarray:
        return self.model.measured_from_fiducial_mm(np.asarray(xy_mm, float).reshape(-1, 2))

    def linear_mm_per_px(self, at_px: np.ndarray | None = None) -> np.ndarray:
        """The 2×2 Jacobian d mm / d px (at ``at_px``, default the scan's centre)."""
        p = np.zeros(2) if at_px is None else np.asarray(at_px, float)
        if at_px is None:
            p = self.px_from_mm(np.zeros((1, 2)))[0]
        h = 1.0
        base = self.mm_from_px(p[None])[0]
        jx = self.mm_from_px((p + [h, 0.0])[None])[0] - base
        jy = self.mm_from_px((p + [0.0, h])[None])[0] - base
        return np.column_stack([jx, jy]) / h


def photo_frame(project: ScanProject, photo: str, fiducials: dict[str, dict[str, np.ndarray]] | None) -> PhotoFrame:
    """The scan ⇄ mm mapping of a photo (film: the IO fitted to its marks in ``fiducials``)."""
    cam = project.camera_of(photo)
    io = None
    if cam.kind == CameraKind.FILM:
        marks = (fiducials or {}).get(photo, {})
        names = [m for m in cam.fiducials_mm if m in marks]
        if len(names) < 3:
            where = project.fiducials_path.name if project.fiducials_path else "the fiducial table"
            raise InputError(f"photo {photo!r}: {len(names)} fiducial mark(s) in {where}; measure the fiducials "
                             "first (aerotri measure fiducials)")
        io = fit_interior(np.array([marks[m] for m in names]), np.array([cam.fiducials_mm[m] for m in names]),
                          cam.interior_orientation, photo, names)
    elif cam.kind == CameraKind.PHOTO_MM:
        raise InputError(f"photo {photo!r}: camera {cam.name!r} has photo coordinates in mm, not scans to measure")
    return PhotoFrame(photo, ImageModel(photo=photo, camera=cam, io=io, refraction_k=0.0, curvature_c=0.0))


def format_half_extent_mm(cam: Camera) -> tuple[float, float]:
    """Half the photo's extent in its own mm, x and y: film, the largest calibrated fiducial
    coordinate (the marks bound the picture); digital, half the sensor. The one place it is written."""
    if cam.kind == CameraKind.FILM:
        e = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
        return e, e
    w, h = cam.image_size_px
    return w * cam.pixel_size_mm / 2.0, h * cam.pixel_size_mm / 2.0


class ScanSource(Protocol):
    """Where the scans come from: ``open(photo)`` gives a reader with ``raster.RasterReader``'s
    interface (size, overview levels, ``read`` by windows, ``close``; a context manager)."""

    def open(self, photo: str) -> RasterReader: ...


class ProjectScans:
    """The project's scans, ``[photos] images`` (``raster.open_scan``: overviews built once when missing)."""

    def __init__(self, project: ScanProject):
        self.project = project

    def open(self, photo: str) -> RasterReader:
        path = self.project.image_path(photo)
        check_readable(path, f"scan of photo {photo}")
        return open_scan(path, f"scan of photo {photo}")


def check_readable(path: Path, what: str) -> None:
    """A file that exists but cannot be read is named for what it is (permission denied), before
    GDAL would call it a file of unknown format."""
    import os

    if path.is_dir():
        raise InputError(f"{what}: {path} is a folder, not an image file")
    if path.exists() and not os.access(path, os.R_OK):
        raise InputError(f"{what}: {path}: permission denied (the file cannot be read)")
    if path.is_file():
        try:
            with open(path, "rb") as f:
                f.read(1)
        except PermissionError:
            raise InputError(f"{what}: {path}: permission denied (the file cannot be read)") from None


class MemoryScan(OverviewLevels):
    """A scan held in memory (bands × H × W or H × W array) with averaged overviews (2 × 2 blocks,
    as GDAL's AVERAGE), behind ``RasterReader``'s interface: for tests and benchmarks."""

    def __init__(self, data: np.ndarray, name: str = "memory"):
        a = np.asarray(data)
        self.levels = [a[None] if a.ndim == 2 else a]
        self.path = Path(name)
        self.what = f"scan {name}"
        self.dtype = self.levels[0].dtype
        self.height, self.width = self.levels[0].shape[1:]
        self.bands = list(range(1, self.levels[0].shape[0] + 1))
        self.nodata = [None] * len(self.bands)
        self.geotransform, self.wkt, self.alpha_band = None, "", None
        cur = self.levels[0].astype(np.float64)
        while max(cur.shape[1:]) // 2 >= 256:
            h, w = (cur.shape[1] // 2) * 2, (cur.shape[2] // 2) * 2
            cur = cur[:, :h, :w].reshape(cur.shape[0], h // 2, 2, w // 2, 2).mean(axis=(2, 4))
            self.levels.append(cur)
        self.overview_sizes = [(lv.shape[2], lv.shape[1]) for lv in self.levels[1:]]


    def read(self, col0: int, row0: int, w: int, h: int, level: int = 0) -> tuple[np.ndarray, np.ndarray]:
        src = self.levels[level]
        out = np.zeros((src.shape[0], h, w), dtype=src.dtype)
        valid = np.zeros((h, w), dtype=bool)
        c0, r0 = max(col0, 0), max(row0, 0)
        c1, r1 = min(col0 + w, src.shape[2]), min(row0 + h, src.shape[1])
        if c1 > c0 and r1 > r0:
            out[:, r0 - row0:r1 - row0, c0 - col0:c1 - col0] = src[:, r0:r1, c0:c1]
            valid[r0 - row0:r1 - row0, c0 - col0:c1 - col0] = True
        return out, valid

    def close(self) -> None:
        pass

    def __enter__(self) -> MemoryScan:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class MemoryScans:
    """A scan source of in-memory scans: {photo: MemoryScan or array}."""

    def __init__(self, scans: dict):
        self.scans = {p: s if hasattr(s, "read") else MemoryScan(s, p) for p, s in scans.items()}

    def open(self, photo: str):
        if photo not in self.scans:
            raise InputError(f"no scan of photo {photo!r} in the scan source")
        return self.scans[photo]


def write_csv_text(columns: list[str], rows: list[list]) -> str:
    """CSV text (LF line ends) of a header and rows; floats with 4 decimals (1/10 000 px)."""
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([f"{v:.4f}" if isinstance(v, (float, np.floating)) else v for v in r])
    return buf.getvalue()
