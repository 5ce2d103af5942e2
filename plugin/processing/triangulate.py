"""``aerotri:triangulate``: solve a project file (docs/format.md §5)."""

from __future__ import annotations

from .base import AerotriAlgorithm


class TriangulateAlgorithm(AerotriAlgorithm):
    """Solve a project file; ground points, camera stations and residuals as sinks."""

    def name(self) -> str:
        return "triangulate"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Triangulate a project")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Solves an aerotri project file (TOML, see docs/format.md §2) with the strip method or the "
            "bundle adjustment, as <code>python -m aerotri_core run</code> does.<br><br>"
            "<b>PROJECT</b>: the project file; its tables are read relative to it.<br>"
            "<b>METHOD</b>: 0 = strip, 1 = bundle; not set = the project's own "
            "<code>[project] method</code>.<br>"
            "<b>OUTPUT_POINTS</b>: every triangulated point (PointZ, columns of points.csv; "
            "<code>type</code> is XYZ, XY, Z, CHECK or TIE; <code>res_* = given − computed</code>).<br>"
            "<b>OUTPUT_PHOTOS</b>: camera stations with omega, phi, kappa (degrees).<br>"
            "<b>OUTPUT_RESIDUALS</b>: image residuals per photo and point (µm), a table.<br>"
            "<b>OUTPUT_MODELS</b>: the relative orientation of each model, a table.<br>"
            "<b>OUTPUT_FOOTPRINTS</b>: each photo's footprint on the mean height of its points (PolygonZ).<br>"
            "<b>OUTPUT_RESIDUAL_VECTORS</b>: lines: each control and check point's error (given − computed) "
            "from the point, and each image residual on its photo's footprint, exaggerated (field "
            "<code>exaggeration</code>); <code>flagged</code> = 1 where the w-test flags it.<br>"
            "<b>OUTPUT_REPORT</b>: report.html; <b>OUTPUT_FOLDER</b>: every file the command line writes.<br>"
            "GeoPackage outputs carry their style (layer_styles). "
            "Coordinates are in the project CRS. A <code>LOCAL</code> project (Cartesian metres, not "
            "georeferenced) writes its layers in the engineering CRS \"aerotri LOCAL\"; loaded into QGIS "
            "(with the aerotri plugin active) they have no CRS (QGIS's \"No CRS\": never reprojected), so "
            "draw them in a project with no CRS, not over georeferenced layers."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.add_method_parameter()
        self.add_output_parameters()

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        project = self.parameterAsFile(parameters, self.PROJECT, context)
        solution = self.solve(project, self.method(parameters), feedback)
        return self.write_results(solution, parameters, context, feedback)
