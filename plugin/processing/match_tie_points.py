"""``aerotri:match_tie_points``: tie points matched on the scans (``aerotri measure ties``)."""

from __future__ import annotations

from qgis.core import (
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputNumber,
    QgsProcessingParameterEnum,
    QgsProcessingParameterFileDestination,
    QgsProcessingParameterNumber,
)

from ..core import AerotriError, module
from .base import AerotriAlgorithm
from .measure_fiducials import BACKENDS, enum_value, progress_of


class MatchTiePointsAlgorithm(AerotriAlgorithm):
    """Tie points on the scans, added to the image-point table (the rows already there are kept)."""

    PER_MODEL = "PER_MODEL"
    BACKEND = "BACKEND"
    OUT_TABLE = "OUT_TABLE"

    def name(self) -> str:
        return "match_tie_points"

    def displayName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("Match tie points on the scans")

    def shortHelpString(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr(
            "Matches tie points on the scanned photos of a project and adds them to the image-point table, "
            "as <code>aerotri measure ties</code> does: features on overviews (SIFT with OpenCV, else "
            "area-based matching), RANSAC on the epipolar geometry, least-squares matching at full "
            "resolution, and a selection of well-spread points in every model (the triple overlaps "
            "join the models). Film photos need their fiducials measured first.<br><br>"
            "<b>PER_MODEL</b>: points per model, 6 to 100 (a grid of 3 × ⌈N/3⌉ von Gruber areas; each pair "
            "across strips gets ⌈N/3⌉ along its overlap, whichever way the strips were flown).<br>"
            "<b>BACKEND</b>: auto (OpenCV where it is installed), cv2 or numpy.<br>"
            "<b>OUT_TABLE</b>: the image-point table to write; not set = the project's "
            "<code>[measurements] image_points</code>. Rows already there (control measured by a person) "
            "are kept; rows of an earlier automatic run (<code>source = auto</code>) are replaced."
        )

    def initAlgorithm(self, config=None) -> None:  # noqa: N802 - QGIS API name
        self.add_project_parameter()
        self.addParameter(QgsProcessingParameterNumber(self.PER_MODEL, self.tr("Tie points per model (6 to 100)"),
                                                       QgsProcessingParameterNumber.Integer, 6, minValue=6,
                                                       maxValue=100))
        self.addParameter(QgsProcessingParameterEnum(self.BACKEND, self.tr("Matching backend"), options=BACKENDS,
                                                     defaultValue=0))
        self.addParameter(QgsProcessingParameterFileDestination(
            self.OUT_TABLE, self.tr("Image-point table (not set: the project's)"), fileFilter="CSV files (*.csv)",
            optional=True, createByDefault=False))
        self.addOutput(QgsProcessingOutputFile("TABLE", self.tr("The image-point table written")))
        self.addOutput(QgsProcessingOutputNumber("N_POINTS", self.tr("tie points")))
        self.addOutput(QgsProcessingOutputNumber("MIN_PER_MODEL", self.tr("fewest tie points in a model")))
        self.addOutput(QgsProcessingOutputNumber("MIN_ACROSS_STRIPS",
                                                 self.tr("fewest tie points of a pair across strips (-1: none)")))

    def processAlgorithm(self, parameters, context, feedback):  # noqa: N802 - QGIS API name
        request = module("measure").TieRequest(
            project=self.parameterAsFile(parameters, self.PROJECT, context),
            per_model=self.parameterAsInt(parameters, self.PER_MODEL, context),
            backend=enum_value(self, parameters, self.BACKEND, context, BACKENDS),
            out_table=self.parameterAsFileOutput(parameters, self.OUT_TABLE, context) or None,
            progress=progress_of(feedback), cancel=feedback.isCanceled)
        try:
            result = module("measure").match_tie_points(request)
        except AerotriError as exc:
            raise QgsProcessingException(str(exc)) from exc
        feedback.pushInfo(f"{len(result.points)} tie points ({result.backend}); {result.kept_rows} rows kept")
        for w in result.warnings:
            feedback.pushInfo(f"warning: {w}")
        models = [n for pair, n in result.per_model.items() if pair not in result.cross_strip]
        return {"TABLE": str(result.table_path), "N_POINTS": len(result.points),
                "MIN_PER_MODEL": min(models, default=0),
                "MIN_ACROSS_STRIPS": min(result.cross_strip.values(), default=-1),
                self.OUT_TABLE: str(result.table_path)}
