"""Regenerate resources/styles/{points,footprints,residual_vectors,control_auto}.qml from aerotri_core.report.colours
(the one colour scheme of the report and the layers). Run from the repository root:

    QT_QPA_PLATFORM=offscreen .venv/bin/python resources/styles/make_styles.py

points.qml keeps its labelling (it is loaded first) and gets its categories from the scheme.
"""
# ruff: noqa: F403, F405
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))
from qgis.core import *  # noqa: E402
from qgis.PyQt.QtGui import QColor  # noqa: E402

from aerotri_core.report import colours as C  # noqa: E402
app = QgsApplication([], False); app.initQgis()
S = str(REPO / "resources" / "styles") + "/"
SHAPES = {"triangle": QgsSimpleMarkerSymbolLayerBase.Triangle, "square": QgsSimpleMarkerSymbolLayerBase.Square,
          "circle": QgsSimpleMarkerSymbolLayerBase.Circle, "cross": QgsSimpleMarkerSymbolLayerBase.Cross2}
SIZES = {"XYZ": 4.2, "XY": 4.2, "Z": 4.2, "CHECK": 3.6, "TIE": 1.6, "UNUSED": 3.0}
# points
pl = QgsVectorLayer("PointZ?crs=EPSG:32616&field=point:string&field=type:string", "p", "memory")
msg, ok = pl.loadNamedStyle(S + "points.qml"); assert ok, msg
cats = []
for t in C.POINT_ORDER:
    st = C.POINT_STYLES[t]
    sym = QgsMarkerSymbol()
    layer = QgsSimpleMarkerSymbolLayer(SHAPES[st.marker], SIZES[t])
    layer.setColor(QColor(st.fill)); layer.setStrokeColor(QColor(st.edge)); layer.setStrokeWidth(0.3 if t != "TIE" else 0.0)
    if t == "UNUSED":
        layer.setStrokeWidth(0.5)
    sym.changeSymbolLayer(0, layer)
    cats.append(QgsRendererCategory(t, sym, st.label, True))
other = QgsMarkerSymbol.createSimple({"name": "circle", "color": "158,158,158,255", "size": "2"})
cats.append(QgsRendererCategory("", other, "other", True))
pl.setRenderer(QgsCategorizedSymbolRenderer("type", cats))
print(pl.saveNamedStyle(S + "points.qml"))
# footprints
fl = QgsVectorLayer("PolygonZ?crs=EPSG:32616&field=photo:string&field=strip:string", "f", "memory")
fl.setRenderer(QgsSingleSymbolRenderer(QgsFillSymbol.createSimple(
    {"color": "0,0,0,0", "outline_color": ",".join(map(str, C.rgb(C.FOOTPRINT))) + ",200", "outline_width": "0.3"})))
print(fl.saveNamedStyle(S + "footprints.qml"))
# residual vectors
vl = QgsVectorLayer("LineString?crs=EPSG:32616&field=kind:string&field=type:string&field=blunder:string&field=flagged:integer&field=size_m:double&field=size_um:double", "v", "memory")
width = ('scale_linear(coalesce("size_um", "size_m" * 1000), 0, '
         'maximum(coalesce("size_um", "size_m" * 1000), group_by:="kind"), 0.25, 1.3)')
def line(colour):
    sym = QgsLineSymbol.createSimple({"line_color": ",".join(map(str, C.rgb(colour))) + ",255", "line_width": "0.4",
                                      "capstyle": "round"})
    sym.symbolLayer(0).setDataDefinedProperty(QgsSymbolLayer.PropertyStrokeWidth, QgsProperty.fromExpression(width))
    head = QgsMarkerLineSymbolLayer(True)
    head.setPlacement(QgsTemplatedLineSymbolLayerBase.LastVertex)
    marker = QgsMarkerSymbol.createSimple({"name": "arrowhead", "color": ",".join(map(str, C.rgb(colour))) + ",255",
                                           "outline_color": ",".join(map(str, C.rgb(colour))) + ",255",
                                           "size": "1.8", "outline_width": "0.4"})
    head.setSubSymbol(marker)
    sym.appendSymbolLayer(head)
    return sym
root = QgsRuleBasedRenderer.Rule(None)
rules = [
    ("flagged by the w-test", '"flagged" = 1', C.FLAGGED),
    ("rejected observation", '"flagged" = 0 AND "blunder" = \'rejected\'', C.REJECTED),
    ("check point error", '"flagged" = 0 AND "kind" = \'ground\' AND "type" = \'CHECK\'', C.POINT_STYLES["CHECK"].edge),
    ("control point error", '"flagged" = 0 AND "kind" = \'ground\' AND "type" <> \'CHECK\'', C.POINT_STYLES["XYZ"].fill),
    ("image residual", '"flagged" = 0 AND "kind" = \'image\' AND coalesce("blunder", \'\') <> \'rejected\'', C.RESIDUAL_OK),
]
for label, expr, colour in rules:
    r = QgsRuleBasedRenderer.Rule(line(colour), 0, 0, expr, label)
    root.appendChild(r)
renderer = QgsRuleBasedRenderer(root)
# first matching rule only: flagged before the rest
vl.setRenderer(renderer)
print(vl.saveNamedStyle(S + "residual_vectors.qml"))
# automatic control from a reference (aerotri:control_from_reference): kept as full control, rejected apart
al = QgsVectorLayer("PointZ?crs=EPSG:32616&field=point:string&field=use:integer&field=reason:string", "a", "memory")
cats = []
for value, label, fill, edge, marker, size in (
        ("1", "automatic control, kept", C.POINT_STYLES["XYZ"].fill, C.POINT_STYLES["XYZ"].edge, "triangle", 4.2),
        ("0", "automatic control, rejected (see reason)", C.REJECTED, C.REJECTED, "cross", 3.4)):
    sym = QgsMarkerSymbol()
    layer = QgsSimpleMarkerSymbolLayer(SHAPES[marker], size)
    layer.setColor(QColor(fill)); layer.setStrokeColor(QColor(edge)); layer.setStrokeWidth(0.3 if value == "1" else 0.6)
    sym.changeSymbolLayer(0, layer)
    cats.append(QgsRendererCategory(int(value), sym, label, True))
al.setRenderer(QgsCategorizedSymbolRenderer("use", cats))
print(al.saveNamedStyle(S + "control_auto.qml"))
# the DEM (aerotri:dem): a hillshade of dem.tif (the z factor is set from dem.json when the layer
# is loaded), dem_sigma.tif in viridis with its ramp on 0 … 1 (scaled to the layer's σ on loading)
import tempfile  # noqa: E402

from osgeo import gdal  # noqa: E402

tmp = tempfile.mkdtemp()
ds = gdal.GetDriverByName("GTiff").Create(tmp + "/r.tif", 4, 4, 1, gdal.GDT_Float32)
ds.SetGeoTransform((0, 1, 0, 4, 0, -1))
ds.GetRasterBand(1).WriteArray(__import__("numpy").arange(16, dtype="float32").reshape(4, 4))
ds.GetRasterBand(1).SetNoDataValue(-9999)
ds = None
dl = QgsRasterLayer(tmp + "/r.tif", "dem")
hs = QgsHillshadeRenderer(dl.dataProvider(), 1, C.RELIEF_AZIMUTH_DEG, C.RELIEF_ALTITUDE_DEG)
hs.setZFactor(1.0)
hs.setMultiDirectional(False)
dl.setRenderer(hs)
print(dl.saveNamedStyle(S + "dem.qml"))
sl = QgsRasterLayer(tmp + "/r.tif", "dem_sigma")
ramp = QgsColorRampShader(0.0, 1.0)
ramp.setColorRampType(QgsColorRampShader.Interpolated)
n = len(C.DEM_SIGMA_RAMP)
ramp.setColorRampItemList([QgsColorRampShader.ColorRampItem(k / (n - 1), QColor(c), f"{k / (n - 1):g}")
                           for k, c in enumerate(C.DEM_SIGMA_RAMP)])
shader = QgsRasterShader()
shader.setRasterShaderFunction(ramp)
pc = QgsSingleBandPseudoColorRenderer(sl.dataProvider(), 1, shader)
pc.setClassificationMin(0.0)
pc.setClassificationMax(1.0)
sl.setRenderer(pc)
print(sl.saveNamedStyle(S + "dem_sigma.qml"))
