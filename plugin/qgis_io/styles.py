"""The plugin's layer styles (``resources/styles/*.qml``) on layers and on Processing outputs."""

from __future__ import annotations

from qgis.core import QgsProcessingLayerPostProcessorInterface, QgsVectorLayer
from qgis.PyQt.QtCore import QCoreApplication

from ..paths import style_path


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_styles", text)


def apply_style(layer: QgsVectorLayer, style: str) -> bool:
    """Load ``resources/styles/<style>.qml`` into ``layer``; False (layer unchanged) on failure."""
    _message, ok = layer.loadNamedStyle(style_path(style))
    if ok:
        layer.triggerRepaint()
    return bool(ok)


class StylePostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Applies a ``resources/styles`` .qml to a Processing output layer once QGIS has loaded it."""

    _alive: list = []  # Processing keeps only a raw pointer: keep the Python objects alive

    def __init__(self, style: str) -> None:
        super().__init__()
        self.style = style

    def postProcessLayer(self, layer, context, feedback) -> None:  # noqa: N802 - QGIS API name
        if isinstance(layer, QgsVectorLayer) and not apply_style(layer, self.style):
            feedback.pushInfo(tr("aerotri: could not apply the {style} style").format(style=self.style))

    @classmethod
    def create(cls, style: str) -> StylePostProcessor:
        inst = cls(style)
        cls._alive.append(inst)
        del cls._alive[:-32]
        return inst
