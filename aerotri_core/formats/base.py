"""One interface for every external format: typed requests in, files out.

    import_project(OdmImport(...) | DbatImport(...) | GcpCsvImport(...)) -> ImportResult
    export_solution(ExportRequest(format, solution_or_result_dir, out_dir, project)) -> [Path]

An :class:`Importer` reads another tool's files into an
:class:`~aerotri_core.formats.imported.ImportedProject` (or control only); an
:class:`Exporter` turns a :class:`~aerotri_core.solution.Solution` into ``{file name: text}``.
Each format module's importer or exporter is registered by name (``register_importer``,
``register_exporter``, in ``formats/__init__.py``); the command line and the plugin look them
up there. Writing is
atomic: nothing is written unless the whole conversion has succeeded.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, Union

from ..errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from ..project import Project
    from ..solution import Solution
    from .imported import ImportedControl, ImportedProject


def _normalise(request) -> None:
    """Paths as :class:`Path`, sequences as tuples (requests compare equal however they were built)."""
    for f in fields(request):
        v = getattr(request, f.name)
        if f.name in request._paths and v is not None and not isinstance(v, Path):
            object.__setattr__(request, f.name, Path(v))
        elif isinstance(v, list):
            object.__setattr__(request, f.name, tuple(v))


# ---------------------------------------------------------------------------------------
# import requests


@dataclass(frozen=True)
class PixelCamera:
    """The camera that OpenDroneMap and DBAT files do not hold (their image points are pixels).

    Every field may be None here; the importer says which are missing. The principal point is
    given either from the image centre, y up (aerotri's convention), or from the top-left
    corner of the sensor, y down (PhotoModeler's and DBAT's), not both.
    """

    focal_mm: float | None = None
    pixel_size_mm: float | None = None
    image_size_px: tuple[float, float] | None = None  # W, H (whole pixels)
    principal_point_mm: tuple[float, float] | None = None  # from the image centre, x right, y up
    principal_point_corner_mm: tuple[float, float] | None = None  # from the top-left corner, y down
    radial_k: tuple[float, ...] | None = None  # dr = k0 r + k1 r³ + k2 r⁵ + k3 r⁷ (mm)
    decentering_p: tuple[float, float] | None = None
    _paths: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        for name in ("image_size_px", "principal_point_mm", "principal_point_corner_mm", "radial_k",
                     "decentering_p"):
            v = getattr(self, name)
            if v is not None and not isinstance(v, tuple):
                object.__setattr__(self, name, tuple(v))


@dataclass(frozen=True)
class BlockOptions:
    """How odm and dbat imports make the block: strips, heights, method, corrections."""

    image_sigma_px: float | None = None  # odm: default 1 px; dbat: overrides files without a sigma
    strips: tuple[tuple[str, tuple[str, ...]], ...] = ()  # (name, photos in flight order); (): one strip
    flying_height_m: float | None = None  # None: from GNSS heights or the image scale
    ground_height_m: float | None = None  # None: the mean height of the control
    method: str = "bundle"  # strip | bundle
    name: str | None = None  # [project] name; None: "<input stem> (<format>)"
    refraction: bool | None = None  # None: the format's default (odm True, dbat False)
    earth_curvature: bool | None = None  # None: the format's default (odm True, dbat False)
    _paths: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        object.__setattr__(self, "strips", tuple((str(n), tuple(p)) for n, p in self.strips))


@dataclass(frozen=True)
class OdmImport:
    """OpenDroneMap ``gcp_list.txt`` [+ ``geo.txt``] → a project folder."""

    gcp_list: Path
    out_dir: Path
    camera: PixelCamera = PixelCamera()
    geo: Path | None = None  # camera positions and accuracies → photos.csv
    crs: str | None = None  # None: the file's CRS, or its UTM zone for WGS84 lon/lat
    check: tuple[str, ...] = ()  # control points to hold out as check points
    check_prefix: str | None = None  # points whose name starts so are check points
    block: BlockOptions = BlockOptions()
    force: bool = False  # replace an existing project.toml / control.csv
    format: ClassVar[str] = "odm"
    _paths: ClassVar[tuple[str, ...]] = ("gcp_list", "out_dir", "geo")

    def __post_init__(self):
        _normalise(self)


@dataclass(frozen=True)
class ImagePointsFile:
    """A DBAT / PhotoModeler image points file and the sigma of its points (px; None: not given)."""

    path: Path
    sigma_px: float | None = None
    _paths: ClassVar[tuple[str, ...]] = ("path",)

    def __post_init__(self):
        _normalise(self)


@dataclass(frozen=True)
class DbatImport:
    """DBAT / PhotoModeler control table + image point files → a project folder."""

    control: Path
    image_points: tuple[ImagePointsFile, ...]
    out_dir: Path
    camera: PixelCamera = PixelCamera()
    crs: str | None = None  # None: LOCAL
    check: tuple[str, ...] = ()
    check_prefix: str | None = None
    block: BlockOptions = BlockOptions()
    force: bool = False
    format: ClassVar[str] = "dbat"
    _paths: ClassVar[tuple[str, ...]] = ("control", "out_dir")

    def __post_init__(self):
        _normalise(self)


@dataclass(frozen=True)
class GcpCsvImport:
    """A GCP table with per-point accuracies → control.csv (new folder or an existing project)."""

    gcp_csv: Path
    out_dir: Path
    input_crs: str | None = None  # CRS of the file's coordinates; None: as given (lon/lat: EPSG:4326)
    crs: str | None = None  # None: the CRS of the project in out_dir, if any
    check: tuple[str, ...] = ()
    check_prefix: str | None = None
    force: bool = False
    format: ClassVar[str] = "gcpcsv"
    _paths: ClassVar[tuple[str, ...]] = ("gcp_csv", "out_dir")

    def __post_init__(self):
        _normalise(self)


ImportRequest = Union[OdmImport, DbatImport, GcpCsvImport]


@dataclass
class ImportResult:
    format: str
    out_dir: Path
    written: list[Path]
    notes: list[str]  # what the import did (CRS chosen, counts, heights), for the user
    project_path: Path | None  # project.toml in out_dir, when there is one


# ---------------------------------------------------------------------------------------
# export request


@dataclass(frozen=True)
class ExportRequest:
    """A solution in another tool's format: ``format`` is a name in :data:`EXPORTERS`."""

    format: str  # orthority | applanix | odm-geo
    solution: Any  # a Solution, or the --out folder of a run (read back with result_folder)
    out_dir: Path
    project: Any = None  # a Project or its project.toml; used by formats that need the cameras (orthority)

    def __post_init__(self):
        if not isinstance(self.out_dir, Path):
            object.__setattr__(self, "out_dir", Path(self.out_dir))


# ---------------------------------------------------------------------------------------
# the interfaces and the registries


class Importer(Protocol):
    name: str  # the command line's FORMAT
    summary: str  # one line for --help

    @property
    def aliases(self) -> tuple[str, ...]:
        """Other names of the FORMAT."""

    @property
    def request_type(self) -> type:
        """The typed request ``read`` takes (a dataclass)."""

    def read(self, request) -> ImportedProject | ImportedControl:
        """Read and convert; raises InputError naming the file and line. Writes nothing."""


class Exporter(Protocol):
    name: str
    summary: str
    uses_project: bool  # needs the project (its cameras) besides the solution

    def files(self, solution: Solution, project: Project | None) -> dict[str, str]:
        """``{file name: text}`` to write. Raises InputError when the solution cannot be expressed."""


IMPORTERS: dict[str, Importer] = {}
EXPORTERS: dict[str, Exporter] = {}


def register_importer(importer: Importer) -> Importer:
    IMPORTERS[importer.name] = importer
    return importer


def register_exporter(exporter: Exporter) -> Exporter:
    EXPORTERS[exporter.name] = exporter
    return exporter


def importer_for(request) -> Importer:
    for imp in IMPORTERS.values():
        if isinstance(request, imp.request_type):
            return imp
    raise TypeError(f"no importer takes a {type(request).__name__}")


def import_project(request: ImportRequest) -> ImportResult:
    """Convert another tool's files and write them into ``request.out_dir``, atomically.

    :raises InputError: a message naming the file, the line and what was expected; nothing
        is then written.
    """
    from .imported import write_project

    imp = importer_for(request)
    imported = imp.read(request)
    written = write_project(imported, request.out_dir, request.force)
    project_path = Path(request.out_dir) / "project.toml"
    return ImportResult(imp.name, Path(request.out_dir), list(written), list(imported.notes),
                        project_path if project_path.is_file() else None)


def export_solution(request: ExportRequest) -> list[Path]:
    """Write a solution (or a result folder) in the format ``request.format``; the files written.

    :raises InputError: an unknown format, a folder that is not a result folder, a solution
        the format cannot express (e.g. a geographic CRS); nothing is then written.
    """
    from ..atomic import write_text_files
    from ..solution import Solution

    exporter = EXPORTERS.get(request.format)
    if exporter is None:
        raise InputError(f"unknown export format {request.format!r}; one of {', '.join(EXPORTERS)}")
    solution = request.solution
    if not isinstance(solution, Solution):
        from .result_folder import solution_from_results

        solution = solution_from_results(solution)
    project = request.project if exporter.uses_project else None
    if isinstance(project, (str, Path)):
        from ..project import read_project

        project = read_project(project)
    files = exporter.files(solution, project)
    return write_text_files(request.out_dir, files, prefix=".aerotri-export-")


__all__ = ["PixelCamera", "BlockOptions", "OdmImport", "ImagePointsFile", "DbatImport", "GcpCsvImport",
           "ImportRequest", "ImportResult", "ExportRequest", "Importer", "Exporter", "IMPORTERS", "EXPORTERS",
           "register_importer", "register_exporter", "importer_for", "import_project", "export_solution"]
