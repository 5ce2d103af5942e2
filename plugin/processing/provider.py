"""The ``aerotri`` Processing provider."""

from __future__ import annotations

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtGui import QIcon

from ..paths import icon_path
from .control_from_reference import ControlFromReferenceAlgorithm
from .dem import DemAlgorithm
from .match_tie_points import MatchTiePointsAlgorithm
from .measure_fiducials import MeasureFiducialsAlgorithm
from .orthorectify import OrthorectifyAlgorithm
from .triangulate import TriangulateAlgorithm
from .triangulate_layer_control import TriangulateLayerControlAlgorithm


class AerotriProvider(QgsProcessingProvider):
    """Provider id ``aerotri`` (docs/format.md §5)."""

    def tr(self, string: str) -> str:
        return QCoreApplication.translate("AerotriProvider", string)

    def id(self) -> str:
        return "aerotri"

    def name(self) -> str:
        return "aerotri"

    def longName(self) -> str:  # noqa: N802 - QGIS API name
        return self.tr("aerotri: analytical aerotriangulation")

    def icon(self) -> QIcon:
        return QIcon(icon_path())

    def loadAlgorithms(self) -> None:  # noqa: N802 - QGIS API name
        self.addAlgorithm(TriangulateAlgorithm())
        self.addAlgorithm(TriangulateLayerControlAlgorithm())
        self.addAlgorithm(OrthorectifyAlgorithm())
        self.addAlgorithm(MeasureFiducialsAlgorithm())
        self.addAlgorithm(MatchTiePointsAlgorithm())
        self.addAlgorithm(ControlFromReferenceAlgorithm())
        self.addAlgorithm(DemAlgorithm())
