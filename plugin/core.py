"""The plugin's one door to ``aerotri_core``: every plugin module imports the core from here.

Two places the core can be, tried in this order:

* **packaged**: the copy inside the plugin folder (``<plugin>/aerotri_core``, what
  ``make package`` puts there and what QGIS loads from a zip);
* **installed**: ``aerotri_core`` on ``sys.path`` (``pip install .`` into QGIS's Python).

:data:`CORE_SOURCE` says which one was found, :data:`CORE_MODULE` its module name. No other
plugin module imports ``aerotri_core`` (``tests/plugin/test_layout.py`` checks it).

Importing this module is cheap (no numpy): the names below that need the numerical stack
import their core module on first use, so the plugin loads in a QGIS whose Python lacks
numpy, scipy or pyproj and says so (:func:`missing_dependency`) when the user runs. It needs no
Qt either (only :func:`missing_dependency` translates, through Qt, when called): the comparator's
Qt-free session (``gui/comparator/session.py``) imports it under plain pytest.
"""

from __future__ import annotations

import importlib
import importlib.util

_PACKAGED = f"{__package__}.aerotri_core" if __package__ else None


def _locate() -> tuple[str, str]:
    if _PACKAGED and importlib.util.find_spec(_PACKAGED) is not None:
        return _PACKAGED, "packaged"
    if importlib.util.find_spec("aerotri_core") is not None:
        return "aerotri_core", "installed"
    raise ImportError("the aerotri core is neither inside the plugin folder (aerotri_core/, as `make package` puts "
                      "it) nor installed in QGIS's Python (pip install aerotri)", name="aerotri_core")


CORE_MODULE, CORE_SOURCE = _locate()
_core = importlib.import_module(CORE_MODULE)

__version__: str = _core.__version__
AerotriError = _core.AerotriError
InputError = _core.InputError
Cancelled = _core.Cancelled
Solution = _core.Solution
run = _core.run
solve = _core.solve
read_project = _core.read_project


def replace_control(project, rows, source: str, numbers=None):
    """A copy of ``project`` with ``rows`` as its control (aerotri_core.project.replace_control)."""
    return module("project").replace_control(project, rows, source, numbers)


write_outputs = _core.write_outputs


def commit_outputs(folder, out_dir):
    """Move the files ``write_outputs`` wrote into ``folder`` into ``out_dir`` as one step, under
    the folder's lock, the other output names of an earlier run removed (one solution per folder:
    aerotri_core.results.output.commit_outputs). :raises AerotriError: names the folder."""
    return module("results.output").commit_outputs(folder, out_dir)


#: table name -> the columns of its CSV file, in order (docs/format.md §4)
COLUMNS: dict[str, list[str]] = importlib.import_module(f"{CORE_MODULE}.solution").COLUMNS


def module(name: str):
    """The core module ``name`` (e.g. ``"formats.importers"``), from wherever the core is."""
    return importlib.import_module(f"{CORE_MODULE}.{name}")


def missing_dependency(exc: ImportError) -> str:
    """A message for a Python package the core needs but this QGIS lacks."""
    from qgis.PyQt.QtCore import QCoreApplication

    name = exc.name or str(exc)
    return QCoreApplication.translate(
        "aerotri_core", "aerotri needs the Python package '{name}', which this QGIS's Python does not have; "
        "install it into QGIS's Python (e.g. python3 -m pip install {name}) and restart QGIS").format(name=name)


# --- project files as documents (aerotri_core.project.document / .toml_writer) -------------
def load_document(path) -> dict:
    """The project file as a TOML document. :raises InputError: names the file."""
    return module("project.document").load_document(path)


def with_absolute_paths(document: dict, base_dir) -> dict:
    """A copy of ``document`` whose table paths are absolute, resolved against ``base_dir``."""
    return module("project.document").with_absolute_paths(document, base_dir)


def relative_path(path, base_dir) -> str:
    """``path`` relative to ``base_dir`` when possible (forward slashes), else absolute."""
    return module("project.document").relative_path(path, base_dir)


def set_strips(document: dict, strips: list[dict]) -> None:
    """The strips into a project document: one as ``[strip]``, several as ``[[strips]]``."""
    module("project.document").set_strips(document, strips)


def write_project_toml(data: dict, path, comments=()):
    """Write a project document as TOML, atomically. :raises AerotriError: names the folder."""
    return module("project.toml_writer").write_project_toml(data, path, comments)


def dumps_toml(data: dict, comments=()) -> str:
    """A project document as TOML text (the core's one writer)."""
    return module("project.toml_writer").dumps(data, comments)


# --- reading the user's tables before there is a project (aerotri_core.project.table_preview)
def photos_in_image_points(path) -> list[str]:
    """The photo ids of an image points table, naturally sorted. :raises InputError."""
    return module("project.table_preview").photos_in_image_points(path)


def read_fiducials_mm(path) -> dict[str, list[float]]:
    """A calibrated fiducial table ``mark,x,y`` in mm. :raises InputError: names file and line."""
    return module("project.table_preview").read_fiducials_mm(path)


# --- results to draw and edit (issue 13) ----------------------------------------------------
def residual_vectors(project, solution):
    """(ground vectors, image vectors) to draw (aerotri_core.results.residual_vectors)."""
    return module("results.residual_vectors").residual_vectors(project, solution)


def apply_edits(project_path, point_types=None, observation_use=None):
    """Write changed control types / observation flags into the project's tables, atomically,
    with a backup (aerotri_core.project.edit). :raises InputError: names the point or table."""
    return module("project.edit").apply_edits(project_path, point_types, observation_use)


def control_types(project_path) -> dict:
    """point → type as the project's control table gives it (UNUSED rows included)."""
    return module("project.edit").control_types(project_path)


def observation_use(project_path) -> dict:
    """(photo, point) → 1 or 0 as the project's image points table gives it."""
    return module("project.edit").observation_use(project_path)


def natural_key(text: str) -> list:
    """Sort key that puts "998" before "1002"."""
    return module("project.table_preview").natural_key(str(text))


def colours():
    """The one colour scheme of the report and the layer styles (aerotri_core.report.colours)."""
    return module("report.colours")


# --- importers (aerotri_core.formats) -------------------------------------------------------
def import_project(request):
    """``aerotri import``'s work for a typed request (``formats.OdmImport``, ``DbatImport``,
    ``GcpCsvImport``): an ``ImportResult`` (files written, notes, project path)."""
    return module("formats").import_project(request)


# --- the comparator dock (issue 19: aerotri_core.measure, aerotri_core.raster) -------------
def open_scan(path, what: str = "scan"):
    """A scan opened read-only (``raster.RasterReader``: windows of any overview level)."""
    return module("raster").open_scan(path, what)


def read_scan_project(path):
    """The project's cameras, strips and scan paths before any measurement (measure.scans)."""
    return module("measure.scans").read_scan_project(path)


def measure_api():
    """``aerotri_core.measure``: FiducialRequest/measure_fiducials, TemplateClick/learn_from_click,
    TieRequest/match_tie_points, PredictRequest/predict_point."""
    return module("measure")


def image_point_rows(path):
    """The image-point table's rows as written (measure.scans.existing_image_points)."""
    return module("measure.scans").existing_image_points(path)


def write_fiducial_table(result, path):
    """Write a ``FiducialResult`` as the fiducial table, atomically (measure.fiducials)."""
    return module("measure.fiducials").write_fiducial_table(result, path)


def record_point(request):
    """Write one measured point into the project's tables, atomically (measure.record)."""
    return module("measure.record").record_point(request)


def record_request(**kwargs):
    """A ``measure.record.RecordRequest``."""
    return module("measure.record").RecordRequest(**kwargs)


def run_folder_from_solution(solution, project):
    """A solve's result in memory as the one reader of a solved block gives it
    (``results.run_folder.RunFolder``: the solve's own frame): what ``PredictRequest(solution=…)`` takes."""
    return module("results.run_folder").run_folder_from_solution(solution, project)


def read_auto_control(project_path) -> list:
    """The automatic control of a project (``source = auto`` rows) with its image positions, states
    and reasons (georef.read_auto_control): what the comparator's review shows."""
    return module("georef").read_auto_control(project_path)


def decide_auto_control(project_path, accept=(), reject=()):
    """A person's verdict on automatic control points: accepted ``use = 1``, rejected ``use = 0``,
    both become a person's rows (georef.decide_auto_control). :raises InputError."""
    return module("georef").decide_auto_control(project_path, accept, reject)


def measure_choices() -> dict:
    """The choices the comparator offers, as the core defines them: ``template_styles``,
    ``point_types`` (control types a measured point can get), ``mark_size_mm``, ``threshold_um``
    (defaults of ``FiducialRequest``), ``per_model`` (of ``TieRequest``), ``orientations``, and
    ``templates`` (FiducialRequest's default ``None`` first, ``"learn"``, the styles)."""
    import dataclasses

    measure = measure_api()
    fid = {f.name: f.default for f in dataclasses.fields(measure.FiducialRequest)}
    tie = {f.name: f.default for f in dataclasses.fields(measure.TieRequest)}
    templates = module("measure.templates")
    # the templates a detection can use: None (the request's default: the camera's
    # [camera.fiducial_mark], else learned from the scans), "learn", then the command line's styles
    return {"templates": (fid["template"], "learn", *templates.STYLES),
            "template_styles": tuple(templates.STYLES), "orientations": tuple(templates.ORIENTATIONS),
            "point_types": tuple(module("measure.record").POINT_TYPES[:4]), "mark_size_mm": float(fid["mark_size_mm"]),
            "threshold_um": float(fid["threshold_um"]), "per_model": int(tie["per_model"])}


def nice_factor(value: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``value`` (results.residual_vectors.nice_factor)."""
    return module("results.residual_vectors").nice_factor(value)


# --- a new project from scans (issue 27: aerotri_core.project.new) --------------------------
def new_project(request):
    """``aerotri new``'s work: a ``NewProjectRequest`` → the written project (``NewProjectResult``)."""
    return module("project.new").new_project(request)


def new_project_request(**kwargs):
    """A ``project.new.NewProjectRequest``."""
    return module("project.new").NewProjectRequest(**kwargs)


def certificate(**kwargs):
    """A ``project.new.Certificate`` (the camera's calibration certificate)."""
    return module("project.new").Certificate(**kwargs)


def read_distortion_table(path):
    """A certificate's radial distortion table ``radius_mm,distortion_um``: (radii, values). :raises InputError."""
    return module("project.table_preview").read_distortion_table(path)


def scan_files(scans):
    """The scans a pattern, folder or list names, naturally sorted (project.new.scan_files). :raises InputError."""
    return module("project.new").scan_files(scans)


# --- the project's tables as they are (project.edit) ----------------------------------------
def control_rows(project_path) -> dict:
    """point → its control-table row (type upper case; UNUSED included); empty without a table."""
    return module("project.edit").control_rows(project_path)


def backup_table(path):
    """Copy a table about to be replaced to ``<table>.bak-<time>``; its path (None: no table)."""
    return module("project.edit").backup_table(path)


def crs_wkt(text: str) -> str:
    """The WKT of a project CRS as pyproj reads it ("" for LOCAL). :raises InputError."""
    return "" if text.strip().upper() == "LOCAL" else module("geometry.crs").wkt(text)


__all__ = [
    "CORE_MODULE", "CORE_SOURCE", "COLUMNS", "AerotriError", "Cancelled", "InputError", "Solution", "__version__",
    "apply_edits", "colours", "control_types", "dumps_toml", "natural_key", "observation_use", "residual_vectors",
    "import_project", "load_document", "missing_dependency", "module", "photos_in_image_points", "read_fiducials_mm",
    "read_project", "relative_path", "replace_control", "run", "solve", "with_absolute_paths", "write_outputs",
    "commit_outputs",
    "write_project_toml", "set_strips", "open_scan", "read_scan_project", "measure_api", "record_point",
    "write_fiducial_table", "image_point_rows", "record_request", "measure_choices",
    "nice_factor", "new_project", "new_project_request", "certificate", "read_distortion_table", "scan_files",
    "control_rows", "backup_table", "crs_wkt", "run_folder_from_solution", "read_auto_control",
    "decide_auto_control",
]
