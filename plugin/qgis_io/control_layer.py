"""Control points from a QGIS point layer, written as a control table (docs/format.md §3).

A field mapping names the layer's fields for point id, E, N, H and type. E and N default
to the point geometry (transformed into the project CRS), H to the geometry's Z, type to
``XYZ``. This is data transfer only: no photogrammetry.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterable
from dataclasses import dataclass

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsCoordinateTransformContext,
    QgsCsException,
    QgsFeature,
    QgsPointXY,
)
from qgis.PyQt.QtCore import QCoreApplication

CONTROL_TYPES = ("XYZ", "XY", "Z", "CHECK")
CONTROL_COLUMNS = ["point", "E", "N", "H", "type", "sigma_E", "sigma_N", "sigma_H"]


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_control_layer", text)


class ControlLayerError(ValueError):
    """A feature of the control layer cannot become a control point; the message says which."""


@dataclass
class ControlFields:
    """Field names in the control layer; empty means "not mapped" (see module doc)."""

    point: str
    east: str = ""
    north: str = ""
    height: str = ""
    type: str = ""
    sigma_e: str = ""
    sigma_n: str = ""
    sigma_h: str = ""
    default_type: str = "XYZ"


def _number(value, what: str, where: str) -> float:
    if value is None or (isinstance(value, str) and not value.strip()):
        return math.nan
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ControlLayerError(tr("{where}: {what} must be a number, got {value!r}").format(
            where=where, what=what, value=value)) from None
    return number


def _null(value) -> bool:
    # QGIS NULL is a QVariant that is falsy and not a number or string
    return value is None or (not isinstance(value, (int, float, str)) and not value)


def control_rows(
    features: Iterable[QgsFeature],
    fields: ControlFields,
    source_crs: QgsCoordinateReferenceSystem,
    target_crs: QgsCoordinateReferenceSystem | None,
    transform_context: QgsCoordinateTransformContext,
    layer_name: str = "control layer",
) -> list[dict]:
    """One control row (dict keyed by CONTROL_COLUMNS) per feature.

    :param target_crs: the project CRS; None (or invalid) keeps the layer's coordinates
        untouched, as for a ``LOCAL`` project.
    :raises ControlLayerError: a missing point id, an unknown type, a non-numeric value,
        or a coordinate that cannot be transformed; the message names the feature.
    """
    transform = None
    if target_crs is not None and target_crs.isValid() and source_crs.isValid() and source_crs != target_crs:
        transform = QgsCoordinateTransform(source_crs, target_crs, transform_context)
    rows = []
    for feat in features:
        where = tr("{layer}, feature {id}").format(layer=layer_name, id=feat.id())
        pid = feat[fields.point] if fields.point else None
        if _null(pid) or not str(pid).strip():
            raise ControlLayerError(tr("{where}: no point id in field {field!r}").format(
                where=where, field=fields.point))
        pid = str(pid).strip()
        if isinstance(feat[fields.point], float) and float(pid).is_integer():
            pid = str(int(float(pid)))
        where = tr("{layer}, point {point!r}").format(layer=layer_name, point=pid)
        ctype = feat[fields.type] if fields.type else fields.default_type
        ctype = fields.default_type if _null(ctype) or not str(ctype).strip() else str(ctype).strip().upper()
        if ctype not in CONTROL_TYPES:
            raise ControlLayerError(tr("{where}: type must be one of {types}, got {type!r}").format(
                where=where, types=", ".join(CONTROL_TYPES), type=ctype))
        geom = feat.geometry()
        gx = gy = gz = math.nan
        if geom is not None and not geom.isNull() and not geom.isEmpty():
            vertex = geom.vertexAt(0)  # a QgsPoint, first point of a multipoint
            gx, gy = vertex.x(), vertex.y()
            gz = vertex.z() if vertex.is3D() else math.nan
            if transform is not None:
                try:
                    xy = transform.transform(QgsPointXY(gx, gy))
                except QgsCsException as exc:
                    raise ControlLayerError(tr("{where}: cannot transform into the project CRS: {error}").format(
                        where=where, error=exc)) from exc
                gx, gy = xy.x(), xy.y()
        east = _number(feat[fields.east], "E", where) if fields.east else gx
        north = _number(feat[fields.north], "N", where) if fields.north else gy
        height = _number(feat[fields.height], "H", where) if fields.height else gz
        row = {"point": pid, "E": east, "N": north, "H": height, "type": ctype}
        sigmas = (("sigma_E", fields.sigma_e), ("sigma_N", fields.sigma_n), ("sigma_H", fields.sigma_h))
        for key, name in sigmas:
            row[key] = _number(feat[name], key, where) if name else math.nan
        rows.append(row)
    if not rows:
        raise ControlLayerError(tr("{layer}: no features, so no control points").format(layer=layer_name))
    return rows


def _cell(value) -> str:
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return str(value)


def write_control_csv(rows: list[dict], path) -> str:
    """Write ``rows`` as control.csv (header ``point,E,N,H,type[,sigma_*]``); return the path.

    Sigma columns are written only when some row has one.
    """
    columns = CONTROL_COLUMNS[:5] + [c for c in CONTROL_COLUMNS[5:]
                                     if any(not math.isnan(r.get(c, math.nan)) for r in rows)]
    path = str(path)
    tmp = path + ".part"
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(columns)
        for row in rows:
            writer.writerow([_cell(row.get(c, "")) for c in columns])
    os.replace(tmp, path)
    return path
