"""The plugin's layer styles (``resources/styles/*.qml``) on layers, in GeoPackages and on
Processing outputs.

The styles follow the one colour scheme of the core (``aerotri_core.report.colours``;
``resources/styles/make_styles.py`` regenerates them from it). A categorized style lists only
the classes present (:func:`style_qml` with ``present``). In a GeoPackage the style goes into
its ``layer_styles`` table as the layer's default, the table QGIS's own
``QgsVectorLayer.saveStyleToDatabase`` writes (same columns), written here with OGR so that it
can be done off the GUI thread; QGIS applies it whenever the layer is loaded from the file.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Mapping

from qgis.core import QgsProcessingLayerPostProcessorInterface, QgsVectorLayer
from qgis.PyQt.QtCore import QCoreApplication

from ..paths import style_path

STYLE_NAME = "aerotri"
LAYER_STYLES_COLUMNS = [  # QGIS's layer_styles table (QgsOgrProvider's saveStyle)
    ("f_table_catalog", "string", 256), ("f_table_schema", "string", 256), ("f_table_name", "string", 256),
    ("f_geometry_column", "string", 256), ("styleName", "string", 30), ("styleQML", "string", 0),
    ("styleSLD", "string", 0), ("useAsDefault", "bool", 0), ("description", "string", 0), ("owner", "string", 30),
    ("ui", "string", 30), ("update_time", "datetime", 0),
]


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_styles", text)


def style_qml(style: str, present: Iterable[str] | None = None) -> str:
    """The text of ``resources/styles/<style>.qml``; with ``present``, a categorized renderer keeps
    only the categories whose value occurs (the legend lists no empty classes)."""
    with open(style_path(style), encoding="utf-8") as fh:
        text = fh.read()
    if present is None:
        return text
    keep = {str(v) for v in present}
    root = ET.fromstring(text)
    for categories in root.iter("categories"):
        for category in list(categories):
            if category.get("value", "") not in keep:
                categories.remove(category)
    return "<!DOCTYPE qgis PUBLIC 'http://mrcc.com/qgis.dtd' 'SYSTEM'>\n" + ET.tostring(root, encoding="unicode")


def apply_style(layer: QgsVectorLayer, style: str, present: Iterable[str] | None = None) -> bool:
    """Load a style into ``layer`` (only the ``present`` classes); False (layer unchanged) on failure."""
    from qgis.PyQt.QtXml import QDomDocument

    doc = QDomDocument()
    if not doc.setContent(style_qml(style, present)):
        return False
    ok, _message = layer.importNamedStyle(doc)
    if ok:
        layer.triggerRepaint()
    return bool(ok)


def write_gpkg_styles(path: str, styles: Mapping[str, tuple[str, str]], description: str = "aerotri") -> None:
    """Write ``{layer name: (geometry column, QML text)}`` into the GeoPackage's ``layer_styles``
    as each layer's default style (replacing an earlier aerotri style of that layer).

    :raises RuntimeError: the file cannot be opened or written.
    """
    from osgeo import ogr

    ds = ogr.Open(str(path), 1)
    if ds is None:
        raise RuntimeError(tr("{path} cannot be opened to write its layer styles").format(path=path))
    try:
        table = ds.GetLayerByName("layer_styles")
        if table is None:
            table = ds.CreateLayer("layer_styles", geom_type=ogr.wkbNone, options=["FID=id"])
            kinds = {"string": ogr.OFTString, "bool": ogr.OFTInteger, "datetime": ogr.OFTDateTime}
            for name, kind, width in LAYER_STYLES_COLUMNS:
                field = ogr.FieldDefn(name, kinds[kind])
                if width:
                    field.SetWidth(width)
                if kind == "bool":
                    field.SetSubType(ogr.OFSTBoolean)
                table.CreateField(field)
        for name, (geometry_column, qml) in styles.items():
            table.SetAttributeFilter(f"f_table_name = '{name}' AND styleName = '{STYLE_NAME}'")
            old = [f.GetFID() for f in table]
            for fid in old:
                table.DeleteFeature(fid)
            table.SetAttributeFilter(None)
            feat = ogr.Feature(table.GetLayerDefn())
            for key, value in (("f_table_catalog", ""), ("f_table_schema", ""), ("f_table_name", name),
                               ("f_geometry_column", geometry_column), ("styleName", STYLE_NAME), ("styleQML", qml),
                               ("useAsDefault", 1), ("description", description), ("owner", ""), ("ui", "")):
                feat.SetField(key, value)
            if table.CreateFeature(feat) != 0:
                raise RuntimeError(tr("the style of layer {name!r} could not be written to {path}").format(
                    name=name, path=path))
    finally:
        ds = None  # noqa: F841 - closes the file


def save_style_of_output(layer: QgsVectorLayer) -> None:
    """A loaded Processing output from a GeoPackage: its style as the file's default style too."""
    if layer.providerType() == "ogr" and layer.source().split("|")[0].lower().endswith(".gpkg"):
        layer.saveStyleToDatabase(STYLE_NAME, "aerotri", True, "")


class StylePostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Applies a ``resources/styles`` .qml to a Processing output layer once QGIS has loaded it
    (and keeps it in the layer's GeoPackage)."""

    _alive: list = []  # Processing keeps only a raw pointer: keep the Python objects alive

    def __init__(self, style: str, present: Iterable[str] | None = None) -> None:
        super().__init__()
        self.style = style
        self.present = set(present) if present is not None else None

    def postProcessLayer(self, layer, context, feedback) -> None:  # noqa: N802 - QGIS API name
        if not isinstance(layer, QgsVectorLayer):
            return
        if not apply_style(layer, self.style, self.present):
            feedback.pushInfo(tr("aerotri: could not apply the {style} style").format(style=self.style))
            return
        save_style_of_output(layer)

    @classmethod
    def create(cls, style: str, present: Iterable[str] | None = None) -> StylePostProcessor:
        inst = cls(style, present)
        cls._alive.append(inst)
        del cls._alive[:-32]
        return inst


def apply_raster_style(layer, style: str, z_factor: float | None = None, ramp_max: float | None = None) -> bool:
    """Load a raster style (``dem``, ``dem_sigma``) into ``layer``: a hillshade gets ``z_factor``
    (the relief's exaggeration of dem.json), a pseudocolour ramp whose items lie on 0 … 1 is
    stretched to 0 … ``ramp_max``. False (layer unchanged) on failure."""
    from qgis.core import QgsColorRampShader, QgsHillshadeRenderer, QgsSingleBandPseudoColorRenderer
    from qgis.PyQt.QtXml import QDomDocument

    doc = QDomDocument()
    if not doc.setContent(style_qml(style)):
        return False
    ok, _message = layer.importNamedStyle(doc)
    if not ok:
        return False
    renderer = layer.renderer()
    if z_factor and isinstance(renderer, QgsHillshadeRenderer):
        renderer.setZFactor(float(z_factor))
    if ramp_max and ramp_max > 0 and isinstance(renderer, QgsSingleBandPseudoColorRenderer):
        function = renderer.shader().rasterShaderFunction()
        items = [QgsColorRampShader.ColorRampItem(i.value * ramp_max, i.color, f"{i.value * ramp_max:.3g}")
                 for i in function.colorRampItemList()]
        function.setColorRampItemList(items)
        function.setMinimumValue(0.0)
        function.setMaximumValue(float(ramp_max))
        renderer.setClassificationMin(0.0)
        renderer.setClassificationMax(float(ramp_max))
    layer.triggerRepaint()
    return True


class RasterStylePostProcessor(QgsProcessingLayerPostProcessorInterface):
    """Applies a raster style (:func:`apply_raster_style`) to a Processing output once QGIS has loaded it."""

    _alive: list = []  # Processing keeps only a raw pointer: keep the Python objects alive

    def __init__(self, style: str, z_factor: float | None = None, ramp_max: float | None = None) -> None:
        super().__init__()
        self.style, self.z_factor, self.ramp_max = style, z_factor, ramp_max

    def postProcessLayer(self, layer, context, feedback) -> None:  # noqa: N802 - QGIS API name
        from qgis.core import QgsRasterLayer

        if not isinstance(layer, QgsRasterLayer):
            return
        if not apply_raster_style(layer, self.style, self.z_factor, self.ramp_max):
            feedback.pushInfo(tr("aerotri: could not apply the {style} style").format(style=self.style))

    @classmethod
    def create(cls, style: str, z_factor: float | None = None, ramp_max: float | None = None
               ) -> RasterStylePostProcessor:
        inst = cls(style, z_factor, ramp_max)
        cls._alive.append(inst)
        del cls._alive[:-32]
        return inst
