"""A new project from a folder of scans: ``new_project(NewProjectRequest) -> NewProjectResult``.

The way an archive's operator starts: the scans of a film roll, the camera's calibration
certificate and perhaps the flight index (the approximate photo centres drawn on the index
map). No image-point or fiducial table is needed yet — measuring makes them (``aerotri
measure``, the comparator dock); ``new`` writes the project file that says where they will be.

- **Photos**: one per scan; the id is the file name without its extension (``1001.tif`` →
  ``1001``). All scans lie in one folder with one extension, so that ``[photos] images``
  (``"scans/{photo}.tif"``) names each of them.
- **Strips**: without a flight index, one strip of all photos in the natural order of their
  file names (``998`` before ``1002``). With a flight index (a table ``photo,E,N[,H][,strip]``
  in the project CRS, in flight order), its rows give the order and the strips: by its
  ``strip`` column when it has one, else a new strip begins where the flight line turns by more
  than ``strip_break_deg`` or a step is longer than ``STRIP_JUMP`` × the median step (the
  jump between two flight lines).
- **Photos file**: the flight index also becomes ``photos.csv``: each centre as a GNSS
  observation of the bundle with the index's large σ (``index_sigma_xy_m``, ``index_sigma_h_m``;
  an index map is read to tens of metres), H from the index or the flying height.
- **Camera**: the certificate's fields (:class:`Certificate`): focal length, principal point,
  calibrated fiducial coordinates, the radial distortion table; checked by the project
  reader's own camera reader, so the messages are those of ``aerotri validate``.

Written atomically beside each other: ``project.toml`` and (with an index) ``photos.csv``;
an existing file is an error unless ``force``. The tables named but not written yet:
``image_points.csv``, ``fiducials.csv`` (film), ``control.csv``.
"""

from __future__ import annotations

import glob
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..atomic import write_text_files
from ..errors import InputError
from .document import relative_path, set_strips
from .reader import read_cameras, read_strips
from .table_preview import natural_key
from .tables import read_table
from .toml_writer import dumps

SCAN_SUFFIXES = (".tif", ".tiff", ".jpg", ".jpeg", ".png", ".jp2")
STRIP_JUMP = 1.8  # a step this many times the median step is the jump to the next flight line (60 % forward
# overlap: steps of 0.4 format; neighbouring lines lie ≥ 0.7 format apart, so 1.8 separates them with margin)
METHODS = ("strip", "bundle")


@dataclass
class Certificate:
    """A film camera as its calibration certificate gives it (lengths in the units of the names).

    :param fiducials_mm: mark → (x, y) calibrated fiducial coordinates, mm, photo axes.
    :param radial_distortion_radius_mm: the certificate's radii (mm)…
    :param radial_distortion_um: …and the distortion there (µm, positive outward); both or neither.
    """

    focal_length_mm: float
    fiducials_mm: Mapping[str, Sequence[float]]
    principal_point_mm: Sequence[float] = (0.0, 0.0)
    radial_distortion_radius_mm: list[float] | None = None
    radial_distortion_um: list[float] | None = None
    interior_orientation: str = "affine"

    def camera_table(self) -> dict:
        """The ``[camera]`` table of the project file."""
        camera: dict = {"focal_length_mm": float(self.focal_length_mm),
                        "principal_point_mm": [float(v) for v in self.principal_point_mm],
                        "interior_orientation": self.interior_orientation}
        if self.radial_distortion_radius_mm is not None or self.radial_distortion_um is not None:
            camera["radial_distortion_radius_mm"] = [float(v) for v in self.radial_distortion_radius_mm or []]
            camera["radial_distortion_um"] = [float(v) for v in self.radial_distortion_um or []]
        camera["fiducials_mm"] = {str(k): [float(v[0]), float(v[1])] for k, v in self.fiducials_mm.items()}
        return camera


@dataclass
class NewProjectRequest:
    """What the new project is made of.

    :param project: the project file to write (``project.toml``); its folder is the project's.
    :param scans: a glob pattern (``"scans/*.tif"``), a folder (its scans), or the scan files.
    :param crs: ``[project] crs``: an EPSG code, WKT, a PROJ string, or ``"LOCAL"``.
    :param flight_index: a table ``photo,E,N[,H][,strip]`` of approximate centres, in flight order.
    :param flying_height_m: above the vertical datum; None: the mean H of the flight index.
    :param ground_height_m: the mean terrain height.
    """

    project: str | Path
    scans: str | Path | Sequence[str | Path]
    crs: str
    camera: Certificate
    name: str | None = None
    method: str = "strip"
    flight_index: str | Path | None = None
    index_sigma_xy_m: float = 50.0
    index_sigma_h_m: float = 30.0
    flying_height_m: float | None = None
    ground_height_m: float = 0.0
    strip_break_deg: float = 60.0
    force: bool = False


@dataclass
class NewProjectResult:
    project_path: Path
    photos: list[str]
    strips: list[tuple[str, list[str]]]  # (name, photos in flight order)
    written: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


# ------------------------------------------------------------------ the scans


def scan_files(scans) -> list[Path]:
    """The scans a request names, in the natural order of their file names.

    :raises InputError: nothing matches, or the scans are not one folder with one extension.
    """
    if isinstance(scans, (str, os.PathLike)):
        text = os.fspath(scans)
        if Path(text).is_dir():
            files = [p for p in Path(text).iterdir() if p.is_file() and p.suffix.lower() in SCAN_SUFFIXES]
            what = f"folder {text}"
        else:
            files = [Path(p) for p in glob.glob(text) if Path(p).is_file()]
            what = f"pattern {text!r}"
    else:
        files = [Path(p) for p in scans]
        missing = [p for p in files if not p.is_file()]
        if missing:
            raise InputError(f"scan {missing[0]} does not exist")
        what = "the list of scans"
    if not files:
        raise InputError(f"scans: {what} matches no scan ({', '.join(SCAN_SUFFIXES)})")
    folders = {p.resolve().parent for p in files}
    if len(folders) > 1:
        raise InputError(f"scans: all scans must lie in one folder, got {', '.join(sorted(map(str, folders)))}")
    suffixes = {p.suffix for p in files}
    if len(suffixes) > 1:
        raise InputError(f"scans: all scans must have one extension (for [photos] images), got "
                         f"{', '.join(sorted(suffixes))}")
    return sorted(files, key=lambda p: natural_key(p.stem))


# ------------------------------------------------------------------ the flight index


@dataclass
class _IndexRow:
    photo: str
    e_m: float
    n_m: float
    h_m: float | None
    strip: str | None


def _read_index(path: Path) -> list[_IndexRow]:
    table = read_table(path, ["photo", "E", "N"], "flight index")
    rows, seen = [], set()
    for i in range(len(table.rows)):
        photo = table.text(i, "photo")
        if photo in seen:
            raise InputError(f"{table.where(i)}: photo {photo!r} is listed twice in the flight index")
        seen.add(photo)
        h = table.number(i, "H", required=False) if "H" in table.columns else math.nan
        strip = table.text(i, "strip") if "strip" in table.columns and table.rows[i].get("strip") else None
        rows.append(_IndexRow(photo, table.number(i, "E"), table.number(i, "N"),
                              None if math.isnan(h) else h, strip))
    return rows


def split_strips(photos: list[str], centres_en_m: list[tuple[float, float]], break_deg: float) \
        -> list[list[str]]:
    """Photos in flight order split into strips where the line turns by more than ``break_deg``
    or a step is longer than :data:`STRIP_JUMP` × the median step."""
    if len(photos) < 3:
        return [list(photos)]
    steps = [(b[0] - a[0], b[1] - a[1]) for a, b in zip(centres_en_m[:-1], centres_en_m[1:])]
    lengths = sorted(math.hypot(*d) for d in steps)
    median = lengths[len(lengths) // 2]
    strips, ref = [[photos[0]]], None
    for photo, d in zip(photos[1:], steps):
        length = math.hypot(*d)
        turn = False
        if ref is not None and length > 0:
            cos = (d[0] * ref[0] + d[1] * ref[1]) / (length * math.hypot(*ref))
            turn = math.degrees(math.acos(max(-1.0, min(1.0, cos)))) > break_deg
        if length > STRIP_JUMP * median or turn:
            strips.append([photo])
            ref = None
        else:
            strips[-1].append(photo)
            ref = d
    return strips


# ------------------------------------------------------------------ the project


def _csv(columns: list[str], rows: list[list]) -> str:
    import csv
    import io

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    w.writerows(rows)
    return buf.getvalue()


def new_project(request: NewProjectRequest) -> NewProjectResult:
    """Write a project file for a folder of scans (see the module docstring).

    :raises InputError: no scans, scans in several folders, a bad certificate field, a flight
        index that misses a scan, no flying height, or a file that exists without ``force``.
    """
    req = request
    path = Path(req.project)
    if path.suffix.lower() != ".toml":
        raise InputError(f"the project file must end in .toml, got {path.name}")
    base = path.resolve().parent
    if req.method not in METHODS:
        raise InputError(f"method must be strip or bundle, got {req.method!r}")
    if not str(req.crs).strip():
        raise InputError("the project needs its CRS (crs): an EPSG code, WKT, a PROJ string, or LOCAL")
    if not str(req.crs).strip().upper() == "LOCAL":
        from ..geometry.crs import parse_crs

        parse_crs(str(req.crs), "crs")
    files = scan_files(req.scans)
    photos = [p.stem for p in files]
    images = relative_path(files[0].resolve().parent / ("{photo}" + files[0].suffix), base)
    notes: list[str] = []

    index_rows: list[_IndexRow] = []
    if req.flight_index is not None:
        index_rows = _read_index(Path(req.flight_index))
        listed = {r.photo for r in index_rows}
        missing = [p for p in photos if p not in listed]
        if missing:
            raise InputError(f"{Path(req.flight_index).name}: the flight index has no centre for scan(s) "
                             f"{', '.join(missing)}")
        extra = [r.photo for r in index_rows if r.photo not in set(photos)]
        if extra:
            notes.append(f"flight index: {len(extra)} photo(s) without a scan left out ({', '.join(extra[:5])}"
                         f"{', …' if len(extra) > 5 else ''})")
        index_rows = [r for r in index_rows if r.photo in set(photos)]
        if not (req.index_sigma_xy_m > 0 and req.index_sigma_h_m > 0):
            raise InputError("the flight index's sigma (index_sigma_xy_m, index_sigma_h_m) must be positive")

    flying = req.flying_height_m
    if flying is None:
        heights = [r.h_m for r in index_rows if r.h_m is not None]
        if not heights:
            raise InputError("the flying height is needed (flying_height_m), or a flight index with H")
        flying = sum(heights) / len(heights)
        notes.append(f"flying height {flying:.1f} m: the mean H of the flight index")

    if index_rows:
        if any(r.strip for r in index_rows):
            groups: dict[str, list[str]] = {}
            for r in index_rows:
                groups.setdefault(r.strip or "", []).append(r.photo)
            strip_photos = list(groups.values())
            names = [n or f"S{i + 1}" for i, n in enumerate(groups)]
        else:
            strip_photos = split_strips([r.photo for r in index_rows], [(r.e_m, r.n_m) for r in index_rows],
                                        req.strip_break_deg)
            names = [f"S{i + 1}" for i in range(len(strip_photos))]
        notes.append(f"{len(strip_photos)} strip(s) from the flight index: "
                     + "; ".join(f"{n}: {len(s)} photos" for n, s in zip(names, strip_photos)))
    else:
        strip_photos, names = [photos], ["strip"]
        notes.append(f"one strip of {len(photos)} photos in the order of their file names")

    strips = [{"name": n, "photos": s, "flying_height_m": float(flying), "ground_height_m": float(req.ground_height_m)}
              for n, s in zip(names, strip_photos)]
    data: dict = {"project": {"name": req.name or base.name, "crs": str(req.crs).strip(), "method": req.method},
                  "camera": req.camera.camera_table(),
                  "measurements": {"image_points": "image_points.csv", "fiducial_marks": "fiducials.csv"},
                  "control": {"file": "control.csv"}}
    if index_rows:
        data["measurements"]["photos"] = "photos.csv"
    set_strips(data, strips)
    data["photos"] = {"images": images}
    read_cameras(data, path.name)  # the reader's checks and messages for the certificate's fields
    read_strips(data, path.name)

    files_out = {path.name: dumps(data, [f"Made by aerotri new from {len(photos)} scans ({images}); measure the "
                                         "fiducials and tie points, then the control (docs/format.md §10)"])}
    if index_rows:
        files_out["photos.csv"] = _csv(
            ["photo", "E", "N", "H", "sigma_xy_m", "sigma_h_m"],
            [[r.photo, repr(r.e_m), repr(r.n_m), repr(r.h_m if r.h_m is not None else float(flying)),
              repr(float(req.index_sigma_xy_m)), repr(float(req.index_sigma_h_m))] for r in index_rows])
    if not req.force:
        taken = [name for name in files_out if (base / name).exists()]
        if taken:
            raise InputError(f"{base / taken[0]} exists; choose another file or replace it (force)")
    written = write_text_files(base, files_out)
    return NewProjectResult(project_path=base / path.name, photos=photos,
                            strips=list(zip(names, strip_photos)), written=written, notes=notes)
