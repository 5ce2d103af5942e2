"""``aerotri:triangulate_layer_control``: solve a project with control from a point layer."""

from __future__ import annotations

from qgis.core import (
    QgsProcessing,
    QgsProcessingException,
    QgsProcessingParameterFeatureSource,
    QgsProcessingParameterField,
    QgsProcessingParameterString,
)

from ..core import AerotriError, load_document, read_project, replace_control
from ..qgis_io.control_layer import ControlFields, ControlLayerError, control_rows
from ..qgis_io.layers import is_local, solution_crs
from .base import AerotriAlgorithm


class TriangulateLayerControlAlgorithm(AerotriAlgorithm):
    """Like ``aerotri:triangulate``, but the control points come from a vector layer."""

    CONTROL = "CONTROL"
    FIELD_POINT = "FIELD_POINT"
    FIELD_E = "FIELD_E"
    FIELD_N = "FIELD_N"
    FIELD_H = "FIELD_H"
    FIELD_TYPE = "FIELD_TYPE"
    DEFAULT_TYPE = "DEFAULT_TYPE"

    def name(self) -> str:
        return "triangulate_layer_control"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Triangulate a project with control from a layer")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Solves an aerotri project file, replacing its <code>[control] file</code> with the "
            "points of a vector layer. The project file is not changed and nothing is written "
            "beside it: the project is read, its control replaced in memory, and solved.<br><br>"
            "<b>FIELD_POINT</b>: the point id (must match the ids of the image points).<br>"
            "<b>FIELD_E</b>, <b>FIELD_N</b>: easting and northing in the project CRS; not set = "
            "the point geometry, transformed from the layer CRS into the project CRS "
            "(untouched for a LOCAL project).<br>"
            "<b>FIELD_H</b>: height (m); not set = the geometry's Z.<br>"
            "<b>FIELD_TYPE</b>: XYZ, XY, Z or CHECK; not set = <b>DEFAULT_TYPE</b>.<br>"
            "Outputs as in <i>Triangulate a project</i>."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.addParameter(QgsProcessingParameterFeatureSource(
            self.CONTROL, self.tr("Control points"), [QgsProcessing.TypeVectorPoint]))
        self.addParameter(QgsProcessingParameterField(
            self.FIELD_POINT, self.tr("Point id field"), parentLayerParameterName=self.CONTROL))
        for name, label in ((self.FIELD_E, self.tr("Easting field (not set: geometry X)")),
                            (self.FIELD_N, self.tr("Northing field (not set: geometry Y)")),
                            (self.FIELD_H, self.tr("Height field (not set: geometry Z)")),
                            (self.FIELD_TYPE, self.tr("Type field: XYZ, XY, Z, CHECK (not set: the default type)"))):
            self.addParameter(QgsProcessingParameterField(
                name, label, parentLayerParameterName=self.CONTROL, optional=True))
        self.addParameter(QgsProcessingParameterString(
            self.DEFAULT_TYPE, self.tr("Default type"), defaultValue="XYZ", optional=True))
        self.add_method_parameter()
        self.add_output_parameters()

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        project = self.parameterAsFile(parameters, self.PROJECT, context)
        source = self.parameterAsSource(parameters, self.CONTROL, context)
        if source is None:
            raise QgsProcessingException(self.invalidSourceError(parameters, self.CONTROL))
        try:
            data = load_document(project)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        crs_text = str(data.get("project", {}).get("crs", ""))
        target = None if is_local(crs_text) else solution_crs(crs_text)
        if target is not None and not target.isValid():
            raise QgsProcessingException(self.tr("{project}: QGIS cannot read the project CRS {crs!r}").format(
                project=project, crs=crs_text))
        fields = ControlFields(
            point=self.parameterAsString(parameters, self.FIELD_POINT, context),
            east=self.parameterAsString(parameters, self.FIELD_E, context),
            north=self.parameterAsString(parameters, self.FIELD_N, context),
            height=self.parameterAsString(parameters, self.FIELD_H, context),
            type=self.parameterAsString(parameters, self.FIELD_TYPE, context),
            default_type=(self.parameterAsString(parameters, self.DEFAULT_TYPE, context) or "XYZ").upper(),
        )
        layer_name = parameters.get(self.CONTROL) if isinstance(parameters.get(self.CONTROL), str) \
            else self.tr("control layer")
        try:
            rows = control_rows(source.getFeatures(), fields, source.sourceCrs(), target,
                                context.transformContext(), layer_name=str(layer_name))
        except ControlLayerError as exc:
            raise QgsProcessingException(str(exc)) from exc
        feedback.pushInfo(self.tr("{count} control points from the layer").format(count=len(rows)))
        try:
            solved = replace_control(read_project(project, self.method(parameters)), rows,
                                     self.tr("layer {name!r}").format(name=str(layer_name)))
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        solution = self.solve(solved, None, feedback)
        return self.write_results(solution, parameters, context, feedback)
