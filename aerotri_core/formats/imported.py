"""What an import produces (an :class:`ImportedProject`, or :class:`ImportedControl` only) and
writing it as a project folder: project.toml, image_points.csv, control.csv [, photos.csv]
(docs/format.md §2–3), atomically.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import write_text_files
from ..errors import InputError
from ..project.toml_writer import dumps
from .text import NAN

CONTROL_TYPES = ("XYZ", "XY", "Z", "CHECK")
PROTECTED_FILES = ("project.toml", "control.csv")  # replaced only with force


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


def triple(values) -> tuple[float, float, float]:
    """Three numbers (E, N, H; X, Y, Z; their sigmas) as a tuple of floats."""
    a, b, c = values
    return (float(a), float(b), float(c))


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
    """A whole project read from another tool's files."""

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
    notes: list[str] = field(default_factory=list)  # what the import did, for the user

    def files(self) -> dict[str, str]:
        """``{file name: text}`` of the project folder."""
        out = {"project.toml": project_toml(self), "image_points.csv": image_points_csv(self.image_points),
               "control.csv": control_csv(self.control)}
        if self.photos:
            out["photos.csv"] = photos_csv(self.photos)
        return out


@dataclass
class ImportedControl:
    """Control only (a GCP table): written as control.csv, into a new or an existing project."""

    crs: str  # the CRS of the coordinates written, or "as given"
    control: list[ControlPoint]
    notes: list[str] = field(default_factory=list)

    def files(self) -> dict[str, str]:
        return {"control.csv": control_csv(self.control)}


# ---------------------------------------------------------------------------------------
# the tables and project.toml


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
    """The project file of an imported project, written by the one TOML writer."""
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


# ---------------------------------------------------------------------------------------
# writing


def write_files(out_dir, files: dict[str, str], force: bool) -> list[Path]:
    """Write ``{name: text}`` into ``out_dir`` atomically (all into a staging folder, then
    renamed); an existing project.toml or control.csv is replaced only with ``force``."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a folder")
    clash = [n for n in files if (out / n).exists() and n in PROTECTED_FILES]
    if clash and not force:
        raise InputError(f"{out / clash[0]} exists; give --force to replace it")
    return write_text_files(out, files, prefix=".aerotri-import-")


def write_project(p: ImportedProject | ImportedControl, out_dir, force: bool = False) -> list[Path]:
    """Write an import into the folder ``out_dir``; the files written."""
    return write_files(out_dir, p.files(), force)
