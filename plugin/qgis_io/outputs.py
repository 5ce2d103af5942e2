"""aerotri's own outputs loaded by Processing (orthophotos, the mosaic, its seamlines; later DEMs):
styled, tagged as aerotri's, and put into a named group of their own.

QGIS adds a Processing output to the group of the layer selected in the Layers panel — the
result group, or a group of the user's. :class:`OutputPlacer`, the layer's post-processor, moves
it into the group "<project name>: orthophotos" (one per aerotri project, below the project's
result group, or at the top of the tree), replacing an earlier output of the same kind there (an
earlier mosaic by the new one); every other layer stays where it is.

Styles, from the one colour scheme (``aerotri_core.report.colours``):

* mosaic and orthophotos: the scan's values as they are — grey (or RGB) with the alpha band for
  transparency and no contrast stretch for 8-bit data (QGIS's default stretches each layer by an
  estimated 2–98 % cut, so two orthophotos of one scan look different and dark or bright areas
  are clipped); wider data: a stretch over the exact minimum and maximum;
* seamlines: outlines only (``seamlines.qml``; the default fill hides the mosaic);
* DEM: a pseudocolour over its exact range (``colours.DEM_RAMP``), or its hillshade.
"""

from __future__ import annotations

from qgis.core import (
    Qgis,
    QgsColorRampShader,
    QgsContrastEnhancement,
    QgsHillshadeRenderer,
    QgsLayerTreeGroup,
    QgsMultiBandColorRenderer,
    QgsProcessingLayerPostProcessorInterface,
    QgsRaster,
    QgsRasterBandStats,
    QgsRasterLayer,
    QgsRasterShader,
    QgsSingleBandGrayRenderer,
    QgsSingleBandPseudoColorRenderer,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtGui import QColor

from ..core import colours
from .layers import MADE_PROPERTY
from .results import PROJECT_PROPERTY, find_group
from .styles import apply_style

OUTPUT_PROPERTY = "aerotri/output"  # which output a layer is ("mosaic", "seamlines", "ortho 1001", …)
GROUP_TITLES = {"ortho": "orthophotos", "dem": "DEM"}


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_outputs", text)


# --- raster styles ------------------------------------------------------------------------------
def _alpha_band(layer: QgsRasterLayer) -> int:
    provider = layer.dataProvider()
    for band in range(1, layer.bandCount() + 1):
        if provider.colorInterpretation(band) == QgsRaster.AlphaBand:
            return band
    return -1


def _enhancement(layer: QgsRasterLayer, band: int) -> QgsContrastEnhancement:
    provider = layer.dataProvider()
    ce = QgsContrastEnhancement(provider.dataType(band))
    if provider.dataType(band) == Qgis.Byte:
        ce.setContrastEnhancementAlgorithm(QgsContrastEnhancement.NoEnhancement)
        ce.setMinimumValue(0)
        ce.setMaximumValue(255)
    else:
        stats = provider.bandStatistics(band, QgsRasterBandStats.Min | QgsRasterBandStats.Max)  # exact: all pixels
        ce.setContrastEnhancementAlgorithm(QgsContrastEnhancement.StretchToMinimumMaximum)
        ce.setMinimumValue(stats.minimumValue)
        ce.setMaximumValue(stats.maximumValue)
    return ce


def style_ortho(layer: QgsRasterLayer) -> bool:
    """An orthophoto or mosaic drawn with its own values (see the module docstring)."""
    alpha = _alpha_band(layer)
    data = [b for b in range(1, layer.bandCount() + 1) if b != alpha]
    provider = layer.dataProvider()
    if len(data) >= 3:
        renderer = QgsMultiBandColorRenderer(provider, data[0], data[1], data[2])
        renderer.setRedContrastEnhancement(_enhancement(layer, data[0]))
        renderer.setGreenContrastEnhancement(_enhancement(layer, data[1]))
        renderer.setBlueContrastEnhancement(_enhancement(layer, data[2]))
    elif data:
        renderer = QgsSingleBandGrayRenderer(provider, data[0])
        renderer.setContrastEnhancement(_enhancement(layer, data[0]))
    else:
        return False
    renderer.setAlphaBand(alpha)
    layer.setRenderer(renderer)
    layer.triggerRepaint()
    return True


def style_dem(layer: QgsRasterLayer) -> bool:
    """A DEM in the scheme's pseudocolour over its exact height range."""
    provider = layer.dataProvider()
    stats = provider.bandStatistics(1, QgsRasterBandStats.Min | QgsRasterBandStats.Max)
    lo, hi = stats.minimumValue, stats.maximumValue
    if not hi > lo:
        return False
    ramp_colours = [QColor(c) for c in colours().DEM_RAMP]
    shader_fn = QgsColorRampShader(lo, hi)
    n = len(ramp_colours) - 1
    heights = [lo + (hi - lo) * i / n for i in range(n + 1)]
    shader_fn.setColorRampItemList([QgsColorRampShader.ColorRampItem(h, c, f"{h:.0f}")
                                    for h, c in zip(heights, ramp_colours)])
    shader_fn.setColorRampType(QgsColorRampShader.Interpolated)
    shader = QgsRasterShader(lo, hi)
    shader.setRasterShaderFunction(shader_fn)
    renderer = QgsSingleBandPseudoColorRenderer(provider, 1, shader)
    renderer.setClassificationMin(lo)
    renderer.setClassificationMax(hi)
    layer.setRenderer(renderer)
    layer.triggerRepaint()
    return True


def style_hillshade(layer: QgsRasterLayer) -> bool:
    """A DEM's hillshade (sun from the north-west, 45° high), to lie under its pseudocolour."""
    renderer = QgsHillshadeRenderer(layer.dataProvider(), 1, 315.0, 45.0)
    renderer.setZFactor(1.0)
    layer.setRenderer(renderer)
    layer.triggerRepaint()
    return True


def style_output(layer, kind: str) -> bool:
    """The style of one of aerotri's outputs: ``mosaic`` / ``ortho``, ``seamlines``, ``dem``, ``hillshade``."""
    if kind in ("mosaic", "ortho") and isinstance(layer, QgsRasterLayer):
        return style_ortho(layer)
    if kind == "seamlines" and isinstance(layer, QgsVectorLayer):
        return apply_style(layer, "seamlines")
    if kind == "dem" and isinstance(layer, QgsRasterLayer):
        return style_dem(layer)
    if kind == "hillshade" and isinstance(layer, QgsRasterLayer):
        return style_hillshade(layer)
    return False


# --- the group of aerotri's outputs -------------------------------------------------------------
def output_group(project, project_path: str, project_name: str, made: str) -> QgsLayerTreeGroup:
    """The group of aerotri's ``made`` outputs of a project ("<name>: orthophotos"), made when
    missing below the project's result group (else at the top of the tree)."""
    root = project.layerTreeRoot()
    for node in root.findGroups(True):
        if node.customProperty(MADE_PROPERTY) == f"{made} group" and \
                node.customProperty(PROJECT_PROPERTY) == str(project_path):
            return node
    # below the project's result group (its points and vectors stay drawn over the mosaic), else at the top
    results = find_group(project, str(project_path), "")
    index = root.children().index(results) + 1 if results is not None and results in root.children() else 0
    group = root.insertGroup(index, tr("{name}: {what}").format(name=project_name, what=tr(GROUP_TITLES[made])))
    group.setCustomProperty(MADE_PROPERTY, f"{made} group")
    group.setCustomProperty(PROJECT_PROPERTY, str(project_path))
    return group


def place_output(project, layer, project_path: str, project_name: str, made: str, key: str) -> QgsLayerTreeGroup:
    """Tag ``layer`` as aerotri's output ``key`` of ``project_path`` and move it into the project's
    ``made`` group, in place of an earlier output of the same key (which is removed); nothing
    else changes."""
    layer.setCustomProperty(MADE_PROPERTY, made)
    layer.setCustomProperty(OUTPUT_PROPERTY, key)
    layer.setCustomProperty(PROJECT_PROPERTY, str(project_path))
    group = output_group(project, project_path, project_name, made)
    root = project.layerTreeRoot()
    node = root.findLayer(layer.id())
    earlier = [n for n in group.findLayers() if n.layer() is not None and n.layer().id() != layer.id()
               and n.layer().customProperty(MADE_PROPERTY) == made and n.layer().customProperty(OUTPUT_PROPERTY) == key]
    index = group.children().index(earlier[0]) if earlier and earlier[0].parent() == group else \
        _position(group, key)
    if node is None:
        group.insertLayer(index, layer)
    elif node.parent() != group or group.children().index(node) != index:
        clone = node.clone()
        group.insertChildNode(index, clone)  # first the copy, so the layer stays in the tree …
        node.parent().removeChildNode(node)  # … when its first node goes
    for old in earlier:
        project.removeMapLayer(old.layer().id())
    return group


def _position(group: QgsLayerTreeGroup, key: str) -> int:
    """Seamlines over the mosaic over the photos' orthophotos."""
    order = {"seamlines": 0, "mosaic": 1}
    rank = order.get(key, 2)
    for i, child in enumerate(group.children()):
        layer = child.layer() if hasattr(child, "layer") else None
        other = order.get(layer.customProperty(OUTPUT_PROPERTY), 2) if layer is not None else 3
        if other > rank:
            return i
    return len(group.children())


class OutputPlacer(QgsProcessingLayerPostProcessorInterface):
    """Styles a loaded Processing output of aerotri and puts it into its group (GUI thread)."""

    _alive: list = []  # Processing keeps only a raw pointer: keep the Python objects alive

    def __init__(self, kind: str, key: str, project_path: str, project_name: str, made: str = "ortho") -> None:
        super().__init__()
        self.kind, self.key, self.made = kind, key, made
        self.project_path, self.project_name = project_path, project_name

    def postProcessLayer(self, layer, context, feedback) -> None:  # noqa: N802 - QGIS API name
        if not style_output(layer, self.kind):
            feedback.pushInfo(tr("aerotri: no style applied to {name}").format(name=layer.name()))
        project = context.project()
        if project is not None:
            place_output(project, layer, self.project_path, self.project_name, self.made, self.key)

    @classmethod
    def create(cls, *args, **kwargs) -> OutputPlacer:
        inst = cls(*args, **kwargs)
        cls._alive.append(inst)
        del cls._alive[:-64]
        return inst
