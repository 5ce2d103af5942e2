"""A :class:`Solution`'s tables as QGIS fields, features and memory layers.

No photogrammetry here: the tables are copied as they are (docs/format.md §4), NaN becomes
NULL, ids stay strings, and E, N, H become a PointZ geometry in the project CRS. Each result
layer carries its table name in the custom property :data:`TABLE_PROPERTY` (layer names are
translated; the table names are not).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsFeature,
    QgsField,
    QgsFields,
    QgsGeometry,
    QgsLayerTreeGroup,
    QgsLineString,
    QgsPoint,
    QgsProject,
    QgsVectorLayer,
    QgsWkbTypes,
)
from qgis.PyQt.QtCore import QT_TRANSLATE_NOOP, QCoreApplication, QVariant

from ..core import COLUMNS, natural_key
from .styles import apply_style

CONTEXT = "aerotri_layers"


def tr(text: str) -> str:
    return QCoreApplication.translate(CONTEXT, text)


# Columns that are ids or labels: always text, so "0012" stays "0012".
STRING_COLUMNS = frozenset({"point", "photo", "type", "left", "right", "strip", "camera", "mark", "kind",
                            "component"})
#: table -> the id columns its rows are sorted by, naturally ("2" before "10"); models keep the core's order
SORT_KEYS = {"points": ("point",), "photos": ("photo",), "image_residuals": ("photo", "point")}

#: table name -> (layer name, untranslated; has a PointZ geometry from E, N, H; style name or None)
TABLES = {
    "points": (QT_TRANSLATE_NOOP(CONTEXT, "ground points"), True, "points"),
    "photos": (QT_TRANSLATE_NOOP(CONTEXT, "camera stations"), True, "photos"),
    "models": (QT_TRANSLATE_NOOP(CONTEXT, "relative orientation (models)"), False, None),
    "image_residuals": (QT_TRANSLATE_NOOP(CONTEXT, "image residuals"), False, None),
}
VECTORS_NAME = QT_TRANSLATE_NOOP(CONTEXT, "residual vectors")
#: the columns of the residual-vector layer (docs/format.md §5.4; docs/design/qgis.md)
VECTOR_COLUMNS = ["kind", "point", "photo", "type", "component", "size_m", "size_um", "res_E", "res_N", "res_H",
                  "vx_um", "vy_um", "w_x", "w_y", "redundancy", "blunder", "flagged", "exaggeration", "use"]
USE_FIELD = "use"  # image observations: 1 in use; set 0 in the attribute table and "Solve again" to switch off
#: the custom layer property holding the table name ("points", …, "footprints")
TABLE_PROPERTY = "aerotri/table"
#: the custom layer (and group) property saying aerotri made it and what it is ("results", "ortho",
#: "mosaic", "seamlines", "dem"): a re-run replaces only such layers, never one a user added
MADE_PROPERTY = "aerotri/made"

#: What ``crs = "LOCAL"`` becomes: a 2D engineering CRS in metres (heights are the geometry's Z).
#: Valid in QGIS and kept by GeoPackage, unlike an empty CRS (which GDAL writes as an
#: "undefined geographic" SRS, i.e. degrees); QGIS will not reproject it onto georeferenced data.
LOCAL_CRS_WKT = (
    'ENGCRS["aerotri LOCAL",EDATUM["aerotri local engineering datum"],CS[Cartesian,2],'
    'AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],'
    'AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]]]'
)
LOCAL_ABSTRACT = QT_TRANSLATE_NOOP(
    CONTEXT,
    'The project CRS is "LOCAL": E, N, H are Cartesian metres of an engineering (local) system, '
    'not georeferenced. Its file keeps them in the engineering CRS "aerotri LOCAL"; in QGIS the layer '
    'has no CRS ("No CRS"): it is never reprojected and must not be overlaid on georeferenced data.',
)


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value)) or value == ""


def columns_of(rows: Sequence[dict], table: str) -> list[str]:
    """The contract's columns of ``table`` followed by any extra keys found in ``rows``."""
    cols = list(COLUMNS.get(table, []))
    for row in rows:
        for key in row:
            if key not in cols:
                cols.append(key)
    return cols


def _field_type(name: str, values: Iterable) -> QVariant.Type:
    if name in STRING_COLUMNS:
        return QVariant.String
    present = [v for v in values if not _missing(v)]
    if not present:
        return QVariant.Double
    if all(isinstance(v, bool) for v in present):
        return QVariant.Bool
    if all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in present):
        return QVariant.LongLong
    if all(isinstance(v, numbers.Real) for v in present):
        return QVariant.Double
    return QVariant.String


def table_fields(rows: Sequence[dict], columns: Sequence[str]) -> QgsFields:
    """Fields for ``columns``, typed from the values in ``rows`` (text, integer, real, boolean)."""
    fields = QgsFields()
    for name in columns:
        ftype = _field_type(name, (row.get(name) for row in rows))
        fields.append(QgsField(name, ftype))
    return fields


def _qvalue(value, ftype: QVariant.Type):
    if _missing(value):
        return None
    if ftype == QVariant.String:
        return str(value)
    if ftype == QVariant.Bool:
        return bool(value)
    if ftype == QVariant.LongLong:
        return int(value)
    if ftype == QVariant.Double:
        return float(value)
    return value


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def point_geometry(row: dict) -> QgsGeometry | None:
    """A PointZ from the row's E, N, H (metres, project CRS); None without E or N."""
    e, n, h = (_number(row.get(k)) for k in ("E", "N", "H"))
    if math.isnan(e) or math.isnan(n):
        return None
    return QgsGeometry(QgsPoint(e, n, h, wkbType=QgsWkbTypes.PointZ))


def features(rows: Sequence[dict], fields: QgsFields, with_geometry: bool) -> Iterator[QgsFeature]:
    """One feature per row, attributes in field order; a PointZ when ``with_geometry``."""
    types = [fields.at(i).type() for i in range(fields.count())]
    names = fields.names()
    for row in rows:
        feat = QgsFeature(fields)
        feat.setAttributes([_qvalue(row.get(name), t) for name, t in zip(names, types)])
        if with_geometry:
            geom = point_geometry(row)
            if geom is not None:
                feat.setGeometry(geom)
        yield feat


def is_local(crs_text: str) -> bool:
    return crs_text.strip().upper() == "LOCAL"


def solution_crs(crs_text: str, crs_wkt: str = "") -> QgsCoordinateReferenceSystem:
    """The QGIS CRS for a project CRS as the user gave it; the engineering CRS
    :data:`LOCAL_CRS_WKT` for ``LOCAL``; invalid when QGIS cannot read it.

    :param crs_text: ``[project] crs``: an EPSG code, WKT, PROJ string or ``"LOCAL"``.
    :param crs_wkt: the core's WKT of the same CRS, used when QGIS cannot read ``crs_text``.
    """
    if is_local(crs_text):
        return QgsCoordinateReferenceSystem.fromWkt(LOCAL_CRS_WKT)
    crs = QgsCoordinateReferenceSystem()
    if crs_text.strip():
        crs.createFromUserInput(crs_text.strip())
    if not crs.isValid() and crs_wkt:
        crs = QgsCoordinateReferenceSystem.fromWkt(crs_wkt)
    return crs


@dataclass
class SolutionLayers:
    """The memory layers of one solution, in the order they appear in the layer tree."""

    points: QgsVectorLayer
    photos: QgsVectorLayer
    models: QgsVectorLayer
    image_residuals: QgsVectorLayer
    footprints: QgsVectorLayer | None = None
    vectors: QgsVectorLayer | None = None

    def all(self) -> list[QgsVectorLayer]:
        optional = [layer for layer in (self.vectors, self.footprints) if layer is not None]
        return [self.points, self.photos, *optional, self.models, self.image_residuals]


def memory_layer(
    rows: Sequence[dict], columns: Sequence[str], name: str, with_geometry: bool,
    crs: QgsCoordinateReferenceSystem,
) -> QgsVectorLayer:
    """A memory layer (PointZ, or a table without geometry) holding ``rows``."""
    layer = QgsVectorLayer("PointZ" if with_geometry else "None", name, "memory")
    if with_geometry:
        layer.setCrs(crs)
    fields = table_fields(rows, columns)
    provider = layer.dataProvider()
    if not provider.addAttributes(fields.toList()):
        raise RuntimeError(tr("could not create the fields of layer {name!r}").format(name=name))
    layer.updateFields()
    ok, _ = provider.addFeatures(list(features(rows, layer.fields(), with_geometry)))
    if not ok:
        raise RuntimeError(tr("could not add the features of layer {name!r}").format(name=name))
    layer.updateExtents()
    return layer


def _abstract(solution, table: str) -> str:
    text = tr("aerotri {method} solution of project {name!r}: {table} (docs/format.md §4).").format(
        method=solution.method, name=solution.name, table=table)
    if is_local(solution.crs):
        text += " " + tr(LOCAL_ABSTRACT)
    elif not solution_crs(solution.crs, solution.crs_wkt).isValid():
        text += " " + tr("QGIS could not read the project CRS {crs!r}; the layer has no CRS.").format(
            crs=solution.crs)
    return text


def sorted_rows(rows: Sequence[dict], table: str) -> list[dict]:
    """``rows`` in the natural order of the table's ids (:data:`SORT_KEYS`)."""
    keys = SORT_KEYS.get(table)
    if not keys:
        return list(rows)
    return sorted(rows, key=lambda r: [natural_key(str(r.get(k, ""))) for k in keys])


def display_rows(solution, table: str, unused: frozenset = frozenset()) -> list[dict]:
    """The rows of a table as the layers show them: naturally sorted; image observations with
    ``use`` = 1; tie points that are UNUSED rows of the control table typed UNUSED."""
    rows = sorted_rows(solution.table(table), table)
    if table == "points" and unused:
        rows = [dict(r, type="UNUSED") if r.get("type") == "TIE" and r.get("point") in unused else r for r in rows]
    if table == "image_residuals":
        rows = [dict(r, **{USE_FIELD: 1}) for r in rows]
    return rows


def describe(layer: QgsVectorLayer, solution, table: str, abstract_table: str | None = None) -> None:
    """Table and made-by properties, abstract (layer and metadata)."""
    layer.setCustomProperty(TABLE_PROPERTY, table)
    layer.setCustomProperty(MADE_PROPERTY, "results")
    layer.setAbstract(_abstract(solution, abstract_table or table))
    metadata = layer.metadata()
    metadata.setAbstract(layer.abstract())
    layer.setMetadata(metadata)


def solution_layers(solution, vectors=None, unused: frozenset = frozenset(), styled: bool = True,
                    crs: QgsCoordinateReferenceSystem | None = None) -> SolutionLayers:
    """Build (but do not add) the layers of ``solution`` as memory layers.

    :param vectors: (ground vectors, image vectors) of the core, for the residual-vector layer.
    :param unused: tie points that are UNUSED rows of the control table (shown as UNUSED).
    :param styled: apply the styles (False on a worker thread: styles go into the GeoPackage).
    :param crs: the project CRS made on the GUI thread (``qgis_io.crs.project_crs``; a worker
        thread must not be the first to build it); None: built here (GUI thread only).
    :raises RuntimeError: a layer could not be made (nothing is then added anywhere).
    """
    if crs is None:
        crs = solution_crs(solution.crs, solution.crs_wkt)
    made = {}
    for table, (name, with_geometry, style) in TABLES.items():
        rows = display_rows(solution, table, unused)
        layer = memory_layer(rows, columns_of(rows, table), tr(name), with_geometry, crs)
        describe(layer, solution, table)
        if style and styled:
            apply_style(layer, style, present_types(rows) if table == "points" else None)
        made[table] = layer
    made["footprints"] = footprint_layer(solution, crs, styled)
    if vectors is not None:
        made["vectors"] = vector_layer(solution, vectors[0], vectors[1], crs, styled)
    return SolutionLayers(**made)


def present_types(rows: Sequence[dict]) -> set[str]:
    """The point types that occur in ``rows`` (the legend lists only these)."""
    return {str(r.get("type") or "") for r in rows}


def _line(start, end) -> QgsGeometry:
    return QgsGeometry(QgsLineString([QgsPoint(*start), QgsPoint(*end)]))


def vector_rows(ground, image) -> list[dict]:
    """One row per vector record of the core (ground first, then image), for the layer and sinks."""
    rows = []
    for v in ground:
        rows.append({"kind": "ground", "point": v.point, "photo": None, "type": v.type, "component": v.component,
                     "size_m": v.size_m, "size_um": None, "res_E": v.res_e_m, "res_N": v.res_n_m, "res_H": v.res_h_m,
                     "vx_um": None, "vy_um": None, "w_x": None, "w_y": None, "redundancy": None, "blunder": "",
                     "flagged": int(v.flagged), "exaggeration": v.exaggeration, "use": None,
                     "_line": (v.start_en_m, v.end_en_m)})
    for v in image:
        rows.append({"kind": "image", "point": v.point, "photo": v.photo, "type": None, "component": None,
                     "size_m": None, "size_um": v.size_um, "res_E": None, "res_N": None, "res_H": None,
                     "vx_um": v.vx_um, "vy_um": v.vy_um, "w_x": v.w_x, "w_y": v.w_y, "redundancy": v.redundancy,
                     "blunder": v.blunder, "flagged": int(v.blunder == "yes"), "exaggeration": v.exaggeration,
                     "use": 1, "_line": (v.start_en_m, v.end_en_m)})
    rows.sort(key=lambda r: (r["kind"] != "ground", natural_key(str(r["photo"] or "")), natural_key(r["point"])))
    return rows


def vector_fields() -> QgsFields:
    fields = QgsFields()
    for name in VECTOR_COLUMNS:
        ftype = QVariant.String if name in STRING_COLUMNS or name == "blunder" else (
            QVariant.Int if name in ("flagged", "use") else QVariant.Double)
        fields.append(QgsField(name, ftype))
    return fields


def vector_features(rows: Sequence[dict], fields: QgsFields) -> Iterator[QgsFeature]:
    types = [fields.at(i).type() for i in range(fields.count())]
    for row in rows:
        feat = QgsFeature(fields)
        feat.setAttributes([_qvalue(row.get(name), t) for name, t in zip(fields.names(), types)])
        feat.setGeometry(_line(*row["_line"]))
        yield feat


def vector_layer(solution, ground, image, crs: QgsCoordinateReferenceSystem, styled: bool = True) -> QgsVectorLayer:
    """Lines: control/check point errors from each point, image residuals on the footprints (core geometry)."""
    layer = QgsVectorLayer("LineString", tr(VECTORS_NAME), "memory")
    layer.setCrs(crs)
    provider = layer.dataProvider()
    provider.addAttributes(vector_fields().toList())
    layer.updateFields()
    rows = vector_rows(ground, image)
    ok, _ = provider.addFeatures(list(vector_features(rows, layer.fields())))
    if not ok:
        raise RuntimeError(tr("could not add the features of layer {name!r}").format(name=layer.name()))
    layer.updateExtents()
    ground_x = ground[0].exaggeration if ground else None
    image_x = image[0].exaggeration if image else None
    describe(layer, solution, "residual_vectors", tr(
        "residual vectors: control and check point errors ×{ground} from each point; image residuals ×{image} "
        "on the photo footprints").format(ground=f"{ground_x:g}" if ground_x else "–",
                                          image=f"{image_x:g}" if image_x else "–"))
    if styled:
        apply_style(layer, "residual_vectors")
    return layer


FOOTPRINT_NAME = QT_TRANSLATE_NOOP(CONTEXT, "photo footprints")


def footprint_layer(solution, crs: QgsCoordinateReferenceSystem, styled: bool = True) -> QgsVectorLayer | None:
    """PolygonZ of each photo's ground footprint (computed by the core), outlined, not filled."""
    if not getattr(solution, "footprints", None):
        return None
    layer = QgsVectorLayer("PolygonZ?field=photo:string(64)&field=strip:string(64)", tr(FOOTPRINT_NAME), "memory")
    layer.setCrs(crs)
    feats = []
    for fp in sorted(solution.footprints, key=lambda f: natural_key(str(f["photo"]))):
        feat = QgsFeature(layer.fields())
        feat.setAttributes([fp["photo"], fp["strip"]])
        wkt = "PolygonZ ((" + ", ".join(f"{e!r} {n!r} {h!r}" for e, n, h in fp["ring"]) + "))"
        feat.setGeometry(QgsGeometry.fromWkt(wkt))
        feats.append(feat)
    ok, _ = layer.dataProvider().addFeatures(feats)
    if not ok:
        raise RuntimeError(tr("could not add the features of layer {name!r}").format(name=layer.name()))
    layer.updateExtents()
    describe(layer, solution, "footprints", tr("photo footprints (the format's corners on the mean ground height)"))
    if styled:
        apply_style(layer, "footprints")
    return layer


def add_to_project(layers: SolutionLayers, group_name: str, project: QgsProject) -> QgsLayerTreeGroup:
    """Add ``layers`` to ``project`` inside a new top-level group called ``group_name``."""
    group = project.layerTreeRoot().insertGroup(0, group_name)
    for layer in layers.all():
        project.addMapLayer(layer, False)
        group.addLayer(layer)
    return group
