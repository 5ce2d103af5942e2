"""Other tools' formats: importers into a project, exporters of a solution (docs/formats.md).

One module per external format, its importer or exporter registered by name below (the
registry is in :mod:`.base`)::

    odm          OpenDroneMap gcp_list.txt [+ geo.txt] → project; solution → geo.txt (odm-geo)
    dbat         DBAT / PhotoModeler control and image point tables → project
    gcpcsv       a GCP table with per-point accuracies → control.csv
    orthority    solution → exterior.csv, exterior.prj [, interior.yaml]
    applanix     solution → exterior_applanix.txt

The public entry points take a typed request::

    from aerotri_core.formats import OdmImport, PixelCamera, import_project
    result = import_project(OdmImport("gcp_list.txt", "proj", PixelCamera(152.847, 0.006, (8858, 12996))))
    from aerotri_core.formats import ExportRequest, export_solution
    export_solution(ExportRequest("orthority", solution_or_result_dir, "ortho", project="project.toml"))
"""

from . import applanix, dbat, gcpcsv, odm, orthority
from .base import (
    EXPORTERS,
    IMPORTERS,
    BlockOptions,
    DbatImport,
    ExportRequest,
    GcpCsvImport,
    ImagePointsFile,
    ImportResult,
    OdmImport,
    PixelCamera,
    export_solution,
    import_project,
    register_exporter,
    register_importer,
)
from .result_folder import solution_from_results

# the registry: one line per format (the command line's `import FORMAT` / `export FORMAT`, in this order)
register_importer(odm.IMPORTER)
register_importer(dbat.IMPORTER)
register_importer(gcpcsv.IMPORTER)
register_exporter(orthority.EXPORTER)
register_exporter(applanix.EXPORTER)
register_exporter(odm.EXPORTER)

__all__ = ["EXPORTERS", "IMPORTERS", "BlockOptions", "DbatImport", "ExportRequest", "GcpCsvImport",
           "ImagePointsFile", "ImportResult", "OdmImport", "PixelCamera", "export_solution", "import_project",
           "solution_from_results"]
