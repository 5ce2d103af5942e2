"""The ``aerotri`` Processing provider."""

from __future__ import annotations

from qgis.core import QgsProcessingProvider
from qgis.PyQt.QtGui import QIcon

from .alg_layer_control import TriangulateLayerControlAlgorithm
from .alg_match_tie_points import MatchTiePointsAlgorithm
from .alg_measure_fiducials import MeasureFiducialsAlgorithm
from .alg_triangulate import TriangulateAlgorithm
from .paths import icon_path


class AerotriProvider(QgsProcessingProvider):
    """Provider id ``aerotri`` (CONTRACT §5)."""

    def id(self) -> str:
        return "aerotri"

    def name(self) -> str:
        return "aerotri"

    def longName(self) -> str:  # noqa: N802 - QGIS API name
        return "aerotri: analytical aerotriangulation"

    def icon(self) -> QIcon:
        return QIcon(icon_path())

    def loadAlgorithms(self) -> None:  # noqa: N802 - QGIS API name
        self.addAlgorithm(TriangulateAlgorithm())
        self.addAlgorithm(TriangulateLayerControlAlgorithm())
        self.addAlgorithm(MeasureFiducialsAlgorithm())
        self.addAlgorithm(MatchTiePointsAlgorithm())
