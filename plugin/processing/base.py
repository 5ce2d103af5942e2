"""What the aerotri Processing algorithms share: parameters, running the core, sinks.

Like QGIS's own ``QgisAlgorithm``: :meth:`AerotriAlgorithm.tr` translates in the context of
the algorithm's class and :meth:`AerotriAlgorithm.createInstance` makes a new one of the same
class. Algorithm ids and parameter names are public interface (docs/format.md §5): they are
never translated; display names, descriptions and help texts are.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from typing import Any

from qgis.core import (
    QgsFeatureSink,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFeatureSink,
    QgsProcessingParameterFile,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterFolderDestination,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtGui import QIcon

from ..core import AerotriError, load_document, missing_dependency, read_project, residual_vectors, solve, write_outputs
from ..paths import icon_path
from ..qgis_io.crs import healthy, on_gui_thread, project_crs
from ..qgis_io.layers import (
    columns_of,
    display_rows,
    features,
    present_types,
    solution_crs,
    table_fields,
    vector_features,
    vector_fields,
    vector_rows,
)
from ..qgis_io.project_link import current_project_here, remember_here
from ..qgis_io.styles import StylePostProcessor, style_qml, write_gpkg_styles

METHODS = ["strip", "bundle"]  # the METHOD enum's options: values of [project] method, not translated


class AerotriAlgorithm(QgsProcessingAlgorithm):
    """Base of ``aerotri:triangulate`` and ``aerotri:triangulate_layer_control``."""

    PROJECT = "PROJECT"
    METHOD = "METHOD"
    OUTPUT_POINTS = "OUTPUT_POINTS"
    OUTPUT_PHOTOS = "OUTPUT_PHOTOS"
    OUTPUT_RESIDUALS = "OUTPUT_RESIDUALS"
    OUTPUT_MODELS = "OUTPUT_MODELS"
    OUTPUT_FOOTPRINTS = "OUTPUT_FOOTPRINTS"
    OUTPUT_RESIDUAL_VECTORS = "OUTPUT_RESIDUAL_VECTORS"
    OUTPUT_REPORT = "OUTPUT_REPORT"
    OUTPUT_FOLDER = "OUTPUT_FOLDER"

    #: sink parameter -> (Solution table, has geometry, style)
    SINKS = {
        OUTPUT_POINTS: ("points", True, "points"),
        OUTPUT_PHOTOS: ("photos", True, "photos"),
        OUTPUT_RESIDUALS: ("image_residuals", False, None),
        OUTPUT_MODELS: ("models", False, None),
    }

    def tr(self, string: str, context: str = "") -> str:
        """``QCoreApplication.translate`` in the context of this algorithm's class (as QgisAlgorithm)."""
        return QCoreApplication.translate(context or self.__class__.__name__, string)

    def createInstance(self):  # noqa: N802 - QGIS API name
        return type(self)()

    def group(self) -> str:
        return self.tr("Aerotriangulation", "AerotriAlgorithm")

    def groupId(self) -> str:  # noqa: N802 - QGIS API name
        return "aerotriangulation"

    def icon(self) -> QIcon:
        return QIcon(icon_path())

    # --- parameters -------------------------------------------------------------------
    def add_project_parameter(self) -> None:
        """``PROJECT``, offered prefilled with the QGIS project's aerotri project (``qgis_io.project_link``)."""
        self.addParameter(QgsProcessingParameterFile(
            self.PROJECT, self.tr("Project file (TOML)", "AerotriAlgorithm"), behavior=QgsProcessingParameterFile.File,
            fileFilter=self.tr("aerotri project (*.toml);;All files (*.*)", "AerotriAlgorithm"),
            defaultValue=current_project_here(),
        ))

    # --- the GUI thread, before and after the worker ------------------------------------
    def prepareAlgorithm(self, parameters, context, feedback) -> bool:  # noqa: N802 - QGIS API name
        """On the GUI thread: the project CRS made here, never first on the worker (qgis_io/crs.py)."""
        self.crs = None
        self.linked = None
        if on_gui_thread() and self.PROJECT in [p.name() for p in self.parameterDefinitions()]:
            path = self.parameterAsFile(parameters, self.PROJECT, context)
            try:
                text = str(load_document(path).get("project", {}).get("crs", "")).strip() if path else ""
            except AerotriError:
                text = ""
            if text:
                self.crs = project_crs(text)
        return True

    def postProcessAlgorithm(self, context, feedback):  # noqa: N802 - QGIS API name
        """The run's project becomes the QGIS project's aerotri project (GUI thread only)."""
        linked = getattr(self, "linked", None)
        if linked:
            remember_here(context.project(), *linked)
        return {}

    def add_method_parameter(self) -> None:
        self.addParameter(QgsProcessingParameterEnum(
            self.METHOD, self.tr("Method (not set: the project's [project] method)", "AerotriAlgorithm"),
            options=METHODS,
            allowMultiple=False, defaultValue=None, optional=True,
        ))

    def add_output_parameters(self) -> None:
        tr = self.tr
        base = "AerotriAlgorithm"
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_POINTS, tr("Ground points", base), QgsProcessing.TypeVectorPoint))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_PHOTOS, tr("Camera stations", base), QgsProcessing.TypeVectorPoint, optional=True,
            createByDefault=True))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_RESIDUALS, tr("Image residuals", base), QgsProcessing.TypeVector, optional=True,
            createByDefault=True))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_MODELS, tr("Relative orientation (models)", base), QgsProcessing.TypeVector, optional=True,
            createByDefault=False))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_FOOTPRINTS, tr("Photo footprints", base), QgsProcessing.TypeVectorPolygon, optional=True,
            createByDefault=False))
        self.addParameter(QgsProcessingParameterFeatureSink(
            self.OUTPUT_RESIDUAL_VECTORS, tr("Residual vectors (control/check errors, image residuals on the "
                                             "footprints)", base), QgsProcessing.TypeVectorLine, optional=True,
            createByDefault=False))
        # The report is a plain file output, not an HTML output: QGIS 3.22's batch dialog calls
        # ProcessingResults.addResult() without its timestamp for HTML outputs, raises a TypeError
        # and hangs (processing/gui/BatchAlgorithmDialog.py, loadHTMLResults).
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUTPUT_REPORT, tr("Report", base), fileFilter=tr("HTML files (*.html)", base), optional=True,
            createByDefault=False), createOutput=False)
        self.addOutput(QgsProcessingOutputFile(self.OUTPUT_REPORT, tr("Report", base)))
        self.addParameter(QgsProcessingParameterFolderDestination(
            self.OUTPUT_FOLDER, tr("Folder for all outputs of the command line (CSV, JSON, GeoJSON, HTML)", base),
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputNumber("SIGMA0", tr("sigma0 (a posteriori, unitless)", base)))
        for axis in "ENH":
            self.addOutput(QgsProcessingOutputNumber(
                f"CHECK_RMSE_{axis}", tr("check point RMSE {axis} (m)", base).format(axis=axis)))

    # --- running ----------------------------------------------------------------------
    def method(self, parameters: dict) -> str | None:
        """``strip``, ``bundle``, or None (the project's own) when METHOD is not set."""
        value = parameters.get(self.METHOD)
        if value is None or value == "" or (hasattr(value, "isNull") and value.isNull()):
            return None
        if isinstance(value, str) and value.strip().lower() in METHODS:
            return value.strip().lower()
        try:
            return METHODS[int(value)]
        except (TypeError, ValueError, IndexError):
            raise QgsProcessingException(self.tr(
                "METHOD must be 0 (strip) or 1 (bundle), got {value!r}", "AerotriAlgorithm").format(value=value)) \
                from None

    def solve(self, project, method: str | None, feedback):
        """Solve ``project`` (a project file's path, or a project already read) with Processing's
        progress and cancellation; core errors become :class:`QgsProcessingException` with the
        core's message."""
        last = {"message": None}

        def progress(fraction: float, message: str | None = None) -> None:
            feedback.setProgress(max(0.0, min(100.0, 100.0 * float(fraction))))
            if message and message != last["message"]:
                last["message"] = message
                feedback.pushInfo(str(message))

        try:
            if isinstance(project, (str, os.PathLike)):
                project = read_project(project, method)
                method = None
            self.project = project
            solution = solve(project, method=method, progress=progress, cancel=feedback.isCanceled)
            return solution
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        except ImportError as exc:
            raise QgsProcessingException(missing_dependency(exc)) from exc

    def write_results(self, solution, parameters: dict, context, feedback) -> dict[str, Any]:
        """Fill the requested sinks (their styles into GeoPackage outputs), report and folder;
        return the algorithm's results.

        :raises QgsProcessingException: the project CRS has lost its definition (a QGIS 3.22 CRS
            whose PROJ object died with a worker thread, qgis_io/crs.py): no file without its CRS."""
        crs = getattr(self, "crs", None)
        if crs is None or not crs.isValid():
            crs = solution_crs(solution.crs, solution.crs_wkt)
        if crs.isValid() and not healthy(crs):
            raise QgsProcessingException(self.tr(
                "the project CRS {crs} has no definition in this thread (QGIS lost it with a finished "
                "background task); nothing was written. Run the algorithm again.", "AerotriAlgorithm").format(
                crs=solution.crs))
        results: dict[str, Any] = {}
        styled: list[tuple[str, str, str]] = []  # (destination, style, QML)
        sinks = []
        for name, (table, with_geometry, style) in self.SINKS.items():
            rows = display_rows(solution, table)
            fields = table_fields(rows, columns_of(rows, table))
            wkb = QgsWkbTypes.PointZ if with_geometry else QgsWkbTypes.NoGeometry
            sink, dest_id = self.parameterAsSink(parameters, name, context, fields, wkb, crs)
            if sink is None:
                if name == self.OUTPUT_POINTS:
                    raise QgsProcessingException(self.invalidSinkError(parameters, name))
                continue
            for feat in features(rows, fields, with_geometry):
                if feedback.isCanceled():
                    raise QgsProcessingException(self.tr("cancelled", "AerotriAlgorithm"))
                if not sink.addFeature(feat, QgsFeatureSink.FastInsert):
                    raise QgsProcessingException(self.writeFeatureError(sink, parameters, name))
            sinks.append(sink)
            results[name] = dest_id
            present = present_types(rows) if table == "points" else None
            if style:
                styled.append((dest_id, style, style_qml(style, present)))
                if context.willLoadLayerOnCompletion(dest_id):
                    context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(
                        StylePostProcessor.create(style, present))
        results.update(self._write_footprints(solution, parameters, context, crs, sinks, styled))
        results.update(self._write_vectors(solution, parameters, context, feedback, crs, sinks, styled))
        del sinks[:]  # closes the sinks' files before their styles are written into them
        self._store_styles(styled, feedback)
        results.update(self._write_files(solution, parameters, context, feedback))
        results.update(self._numbers(solution.report))
        project_file = self.parameterAsFile(parameters, self.PROJECT, context)
        if project_file:
            self.linked = (os.path.abspath(project_file), results.get(self.OUTPUT_FOLDER))
        for warning in solution.warnings:
            feedback.pushInfo(self.tr("warning: {warning}", "AerotriAlgorithm").format(warning=warning))
        return results

    def _write_footprints(self, solution, parameters, context, crs, sinks, styled) -> dict[str, Any]:
        from qgis.core import QgsFeature, QgsField, QgsFields, QgsGeometry
        from qgis.PyQt.QtCore import QVariant

        fields = QgsFields()
        fields.append(QgsField("photo", QVariant.String))
        fields.append(QgsField("strip", QVariant.String))
        sink, dest_id = self.parameterAsSink(parameters, self.OUTPUT_FOOTPRINTS, context, fields,
                                             QgsWkbTypes.PolygonZ, crs)
        if sink is None:
            return {}
        for fp in solution.footprints:
            feat = QgsFeature(fields)
            feat.setAttributes([str(fp["photo"]), str(fp["strip"])])
            feat.setGeometry(QgsGeometry.fromWkt(
                "PolygonZ ((" + ", ".join(f"{e!r} {n!r} {h!r}" for e, n, h in fp["ring"]) + "))"))
            if not sink.addFeature(feat, QgsFeatureSink.FastInsert):
                raise QgsProcessingException(self.writeFeatureError(sink, parameters, self.OUTPUT_FOOTPRINTS))
        sinks.append(sink)
        styled.append((dest_id, "footprints", style_qml("footprints")))
        if context.willLoadLayerOnCompletion(dest_id):
            context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(StylePostProcessor.create("footprints"))
        return {self.OUTPUT_FOOTPRINTS: dest_id}

    def _write_vectors(self, solution, parameters, context, feedback, crs, sinks, styled) -> dict[str, Any]:
        fields = vector_fields()
        sink, dest_id = self.parameterAsSink(parameters, self.OUTPUT_RESIDUAL_VECTORS, context, fields,
                                             QgsWkbTypes.LineString, crs)
        if sink is None:
            return {}
        project = getattr(self, "project", None)
        if project is None:
            raise QgsProcessingException(self.tr("residual vectors need the project", "AerotriAlgorithm"))
        ground, image = residual_vectors(project, solution)
        for feat in vector_features(vector_rows(ground, image), fields):
            if feedback.isCanceled():
                raise QgsProcessingException(self.tr("cancelled", "AerotriAlgorithm"))
            if not sink.addFeature(feat, QgsFeatureSink.FastInsert):
                raise QgsProcessingException(self.writeFeatureError(sink, parameters, self.OUTPUT_RESIDUAL_VECTORS))
        sinks.append(sink)
        styled.append((dest_id, "residual_vectors", style_qml("residual_vectors")))
        if context.willLoadLayerOnCompletion(dest_id):
            context.layerToLoadOnCompletionDetails(dest_id).setPostProcessor(
                StylePostProcessor.create("residual_vectors"))
        return {self.OUTPUT_RESIDUAL_VECTORS: dest_id}

    def _store_styles(self, styled, feedback) -> None:
        """Each GeoPackage output with its style as the layer's default (``layer_styles``)."""
        for dest_id, style, qml in styled:
            path, _, rest = str(dest_id).partition("|")
            if not path.lower().endswith(".gpkg") or not os.path.isfile(path):
                continue
            layer = rest.split("layername=", 1)[1].split("|")[0] if "layername=" in rest else \
                os.path.splitext(os.path.basename(path))[0]
            try:
                write_gpkg_styles(path, {layer: ("geom", qml)})
            except RuntimeError as exc:
                feedback.pushInfo(self.tr("aerotri: the {style} style could not be stored in {path}: {error}",
                                          "AerotriAlgorithm").format(style=style, path=path, error=exc))

    def _write_files(self, solution, parameters: dict, context, feedback) -> dict[str, Any]:
        report = self.parameterAsFileOutput(parameters, self.OUTPUT_REPORT, context)
        folder = self.parameterAsFileOutput(parameters, self.OUTPUT_FOLDER, context)
        if not report and not folder:
            return {}
        out = folder or tempfile.mkdtemp(prefix="aerotri_")
        try:
            write_outputs(solution, out)
        except (AerotriError, OSError) as exc:
            raise QgsProcessingException(self.tr("could not write the outputs to {folder}: {error}",
                                                 "AerotriAlgorithm").format(folder=out, error=exc)) from exc
        results: dict[str, Any] = {}
        if folder:
            results[self.OUTPUT_FOLDER] = folder
        if report:
            html = os.path.join(out, "report.html")
            if os.path.isfile(html):
                os.makedirs(os.path.dirname(os.path.abspath(report)), exist_ok=True)
                shutil.copyfile(html, report)
                results[self.OUTPUT_REPORT] = report
            else:
                feedback.reportError(self.tr("aerotri: this version of the core writes no report.html",
                                             "AerotriAlgorithm"), False)
        return results

    @staticmethod
    def _numbers(report: dict) -> dict[str, float | None]:
        def num(value) -> float | None:
            return float(value) if isinstance(value, (int, float)) and not math.isnan(value) else None

        report = report if isinstance(report, dict) else {}
        checks = report.get("check_points") if isinstance(report.get("check_points"), dict) else {}
        out = {"SIGMA0": num(report.get("sigma0"))}
        for axis in "ENH":
            out[f"CHECK_RMSE_{axis}"] = num(checks.get(f"rmse_{axis}"))
        return out
