"""The one reader of a solved block: ``read_run_folder(folder, project) -> RunFolder``.

A run's output folder (docs/format.md §4: ``report.json``, ``photos.csv``, ``points.csv``,
``cameras.csv``) — or the same content in memory (``run_folder_from_solution``) — read back into
what every stage after the solve needs: the local frame the solve used (its origin from
``report.json``: the stored angles are relative to that frame, so no other origin will do), the
oriented photos, the ground points, and the cameras as solved (self-calibrated parameters from
``cameras.csv``). ``geometries`` turns it into one ``imaging.photo.PhotoGeometry`` per photo —
the image chain of the orthophoto, the point prediction, the DEM and the control from a
reference.

Nothing is guessed: a missing or unreadable ``report.json``, a cut table, a CRS other than the
project's, photos the project does not have, are errors naming the file and line.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import is_local
from ..geometry.frames import LocalFrame
from ..imaging.forward import CAMERA_PARAMS, camera_with, image_model
from ..imaging.photo import OrientedPhoto, PhotoGeometry
from ..project import Project
from ..solution import Solution

PHOTO_COLUMNS_NEEDED = ["photo", "E", "N", "H", "omega_deg", "phi_deg", "kappa_deg"]
POINT_COLUMNS_NEEDED = ["point", "E", "N", "H"]
TEXT_COLUMNS = ("photo", "point", "camera", "parameter", "type", "strip")
DEFAULT_CAMERA = "default"  # cameras.csv's name of the project's [camera]


@dataclass
class RunFolder:
    """A solved block. Coordinates of ``ground`` in the project CRS; ``photos`` in ``frame``."""

    path: Path | None  # None: from a solution in memory
    crs: str
    frame: LocalFrame
    photos: dict[str, OrientedPhoto]
    point_ids: list[str] = field(default_factory=list)
    ground_enh: np.ndarray | None = None  # (N, 3) the solved points, E, N, H (rows with all three)
    cameras: dict[str, dict[str, float]] = field(default_factory=dict)  # camera → {parameter: value}
    report: dict = field(default_factory=dict)

    @property
    def where(self) -> str:
        return f"solution {self.path}" if self.path is not None else "the solution in memory"

    def project_with_cameras(self, project: Project) -> Project:
        """The project with its cameras as solved (``cameras.csv`` of a self-calibrating bundle run)."""
        if not self.cameras:
            return project
        cams = dict(project.cameras)
        for name, values in self.cameras.items():
            key = name if name in cams else (next(iter(cams)) if name == DEFAULT_CAMERA and len(cams) == 1 else None)
            if key is None:
                raise InputError(f"{self.where}: cameras.csv names camera {name!r}, which the project "
                                 f"{project.path.name} does not have (cameras: {', '.join(cams)})")
            names = tuple(n for n in CAMERA_PARAMS if n in values)
            cams[key] = camera_with(cams[key], names, np.array([values[n] for n in names]))
        return replace(project, cameras=cams)

    def geometries(self, project: Project, photos: list[str] | None = None,
                   interior: dict | None = None) -> dict[str, PhotoGeometry]:
        """One image chain per solved photo of ``photos`` (None: all of the solution's).

        :param interior: photo → ``InteriorOrientation`` (film); None: fitted from the project's
            fiducial table as the solver fits it (``imaging.refine``).
        """
        solved = self.project_with_cameras(project)
        if interior is None:
            from ..imaging.refine import refine

            interior = {io.photo: io for io in refine(solved).interior}
        wanted = list(self.photos) if photos is None else photos
        out = {}
        for p in wanted:
            if p not in self.photos:
                raise InputError(f"{self.where}: photo {p!r} has no solved orientation")
            out[p] = PhotoGeometry(self.photos[p], image_model(solved, p, interior.get(p)))
        return out


# ---------------------------------------------------------------- reading


def read_result_rows(path: Path, required: list[str], what: str, text: tuple[str, ...] = TEXT_COLUMNS) -> list[dict]:
    """The rows of a result table, every required cell not in ``text`` a finite number (messages
    name the file and line)."""
    from ..project.tables import read_table

    t = read_table(path, required, what)
    for i, row in enumerate(t.rows):
        for c in required:
            if c in text:
                continue
            try:
                v = float(row[c])
            except (TypeError, ValueError):
                v = math.nan
            if not math.isfinite(v):
                raise InputError(f"{path}, line {int(t.lines[i])}: {c} of {row[required[0]]!r} is {row[c]!r}, not a "
                                 "number; the table is cut or edited — run the project again")
    return t.rows


def read_report(folder: Path) -> dict:
    path = folder / "report.json"
    if not path.is_file():
        raise InputError(f"solution {folder}: no report.json; give the folder a run wrote "
                         "(aerotri run --out, or aerotri:triangulate's OUTPUT_FOLDER)")
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{path} cannot be read: {exc}") from None
    if not isinstance(report, dict):
        raise InputError(f"{path}: not a report of aerotri run (a JSON object was expected)")
    return report


def _origin(report: dict, where: str) -> np.ndarray:
    o = report.get("origin")
    try:
        origin = np.array([float(o["E"]), float(o["N"]), float(o["H"])])  # type: ignore[index]
    except (TypeError, KeyError, ValueError):
        raise InputError(f"{where}: report.json has no origin (E, N, H); write it with aerotri ≥ 0.1") from None
    if not np.isfinite(origin).all():
        raise InputError(f"{where}: report.json's origin is not finite: {o}")
    return origin


def _same_crs(a: str, b: str) -> bool:
    if a.strip() == b.strip():
        return True
    if is_local(a) or is_local(b):
        return is_local(a) and is_local(b)
    import pyproj

    try:
        return bool(pyproj.CRS.from_user_input(a).equals(pyproj.CRS.from_user_input(b), ignore_axis_order=True))
    except pyproj.exceptions.CRSError:
        return False


def _build(path: Path | None, where: str, report: dict, photo_rows: list[dict], point_rows: list[dict],
           camera_rows: list[dict], project: Project) -> RunFolder:
    crs = report.get("crs")
    if not isinstance(crs, str):
        raise InputError(f"{where}: report.json has no 'crs'; write it with aerotri ≥ 0.1")
    if not _same_crs(crs, project.crs):
        raise InputError(f"{where} was solved in {crs!r} but the project {project.path.name} is in "
                         f"{project.crs!r}; solve the project again")
    frame = LocalFrame(project.crs, _origin(report, where))
    photos: dict[str, OrientedPhoto] = {}
    for r in photo_rows:
        enh = np.array([float(r["E"]), float(r["N"]), float(r["H"])])
        ang = np.radians([float(r["omega_deg"]), float(r["phi_deg"]), float(r["kappa_deg"])])
        photos[str(r["photo"])] = OrientedPhoto(str(r["photo"]), frame.local_from_crs(enh[None])[0], ang, enh)
    stray = sorted(set(photos) - set(project.photos))
    if stray:
        raise InputError(f"{where} does not match the project {project.path.name}: photo(s) "
                         f"{', '.join(stray[:10])} are not in the project (photos: {', '.join(project.photos[:10])}"
                         f"{' …' if len(project.photos) > 10 else ''})")
    ids, enh_rows = [], []
    for r in point_rows:
        v = [float(r[c]) if r.get(c) not in (None, "") else math.nan for c in ("E", "N", "H")]
        if all(math.isfinite(x) for x in v):
            ids.append(str(r["point"]))
            enh_rows.append(v)
    cameras: dict[str, dict[str, float]] = {}
    for r in camera_rows:
        try:
            cameras.setdefault(str(r["camera"]), {})[str(r["parameter"])] = float(r["value"])
        except (KeyError, TypeError, ValueError):
            raise InputError(f"{where}: cameras.csv has a row without a number: {r}") from None
    return RunFolder(path, crs, frame, photos, ids, np.array(enh_rows) if enh_rows else None, cameras, report)


def check_counts(folder: Path, report: dict, photo_rows: list, point_rows: list) -> None:
    """photos.csv and points.csv hold as many rows as report.json says were solved (a table cut
    short, or from another run, would give fewer photos than the result has)."""
    given = report.get("counts")
    counts: dict = given if isinstance(given, dict) else {}
    for name, rows in (("photos", photo_rows), ("points", point_rows)):
        want = counts.get(name)
        if name == "points" and not (folder / "points.csv").is_file():
            continue
        if isinstance(want, int) and not isinstance(want, bool) and len(rows) != want:
            raise InputError(f"{folder / (name + '.csv')}: {len(rows)} {name} but report.json records {want}; "
                             "the table is incomplete or from another run: run the project again")


def read_run_folder(folder, project: Project) -> RunFolder:
    """Read a run's output folder for ``project`` (photos.csv and report.json needed; points.csv
    and cameras.csv when present).

    :raises InputError: naming the file and line of what is missing or wrong.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(f"solution {folder}: no such folder")
    if not (folder / "photos.csv").is_file():
        raise InputError(f"solution {folder}: no photos.csv; give the folder a run wrote "
                         "(aerotri run --out, or aerotri:triangulate's OUTPUT_FOLDER)")
    report = read_report(folder)
    photo_rows = read_result_rows(folder / "photos.csv", PHOTO_COLUMNS_NEEDED, "solved photos")
    point_rows = []
    if (folder / "points.csv").is_file():
        point_rows = read_result_rows(folder / "points.csv", POINT_COLUMNS_NEEDED, "solved points")
    camera_rows = []
    if (folder / "cameras.csv").is_file():
        camera_rows = read_result_rows(folder / "cameras.csv", ["camera", "parameter", "value"], "solved cameras")
    run = _build(folder, f"solution {folder}", report, photo_rows, point_rows, camera_rows, project)
    check_counts(folder, report, photo_rows, point_rows)  # after: a photo of another project is named first
    return run


def run_folder_from_solution(solution: Solution, project: Project) -> RunFolder:
    """The same record from a ``Solution`` in memory (what ``solve`` returned), without files."""
    rows = [r for r in solution.photos if all(np.isfinite(float(r[c])) for c in PHOTO_COLUMNS_NEEDED[1:])]
    camera_rows = []
    for c in solution.report.get("cameras") or []:
        for p in c.get("parameters", []):
            camera_rows.append({"camera": c["camera"], "parameter": p["parameter"], "value": p["value"]})
    return _build(None, "the solution in memory", solution.report, rows, solution.points, camera_rows, project)
