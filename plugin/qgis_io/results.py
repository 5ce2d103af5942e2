"""A result group in the QGIS project: relations between its layers, replacing it, the edits
a user made in its attribute tables, a LOCAL result's CRS, and the summary of a solution.

No photogrammetry here: relations join layers on their id columns, edits are read from the
attribute tables and compared with the project's tables as the core reads them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsEditorWidgetSetup,
    QgsLayerTreeGroup,
    QgsLayerTreeLayer,
    QgsMapLayer,
    QgsProject,
    QgsRelation,
    QgsVectorLayer,
)
from qgis.PyQt import sip
from qgis.PyQt.QtCore import QCoreApplication

from .layers import MADE_PROPERTY, TABLE_PROPERTY, USE_FIELD

PROJECT_PROPERTY = "aerotri/project"  # the aerotri project file of a result group
GPKG_PROPERTY = "aerotri/gpkg"  # the GeoPackage its layers read
METHOD_PROPERTY = "aerotri/method"  # the method override it was solved with ("" = the project's)

#: (relation id suffix, name, referenced table, referencing table, field)
RELATIONS = [
    ("point_observations", "observations of the point", "points", "image_residuals", "point"),
    ("point_vectors", "residual vectors of the point", "points", "residual_vectors", "point"),
    ("photo_observations", "observations on the photo", "photos", "image_residuals", "photo"),
    ("photo_vectors", "image residual vectors on the photo", "photos", "residual_vectors", "photo"),
]


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_results", text)


def by_table(layers: Sequence[QgsVectorLayer]) -> dict[str, QgsVectorLayer]:
    return {str(layer.customProperty(TABLE_PROPERTY)): layer for layer in layers
            if layer.customProperty(TABLE_PROPERTY)}


def relate(project: QgsProject, layers: Sequence[QgsVectorLayer]) -> list[QgsRelation]:
    """QGIS relations between the result layers: a point's (photo's) observations and vectors;
    the attribute form of a point then lists them with their w-tests."""
    tables = by_table(layers)
    made = []
    manager = project.relationManager()
    for suffix, name, parent, child, column in RELATIONS:
        if parent not in tables or child not in tables:
            continue
        relation = QgsRelation()
        relation.setId(f"aerotri_{tables[parent].id()}_{suffix}")
        relation.setName(tr(name))
        relation.setReferencedLayer(tables[parent].id())
        relation.setReferencingLayer(tables[child].id())
        relation.addFieldPair(column, column)
        if relation.isValid():
            manager.addRelation(relation)
            made.append(relation)
            # the id field of the child: a reference to its parent that says so, NULL as NULL (the
            # default widget has no relation configured: "Missing Relation in configuration" in the
            # log for every form, and a ground vector's NULL photo shown as the first photo)
            referencing = tables[child]
            referencing.setEditorWidgetSetup(referencing.fields().indexOf(column), QgsEditorWidgetSetup(
                "RelationReference", {"Relation": relation.id(), "AllowNULL": True, "ReadOnly": True,
                                      "ShowForm": False, "MapIdentification": False, "OrderByValue": True}))
    return made


def find_group(project: QgsProject, project_path: str, name: str) -> QgsLayerTreeGroup | None:
    """The result group of ``project_path`` (its property), else an aerotri group called ``name``."""
    root = project.layerTreeRoot()
    # a result group: made for results (or before the tag); not the group of the project's orthophotos
    groups = [g for g in root.children() if isinstance(g, QgsLayerTreeGroup)
              and g.customProperty(MADE_PROPERTY) in (None, "", "results")]
    for group in groups:
        if group.customProperty(PROJECT_PROPERTY) == str(project_path):
            return group
    for group in groups:
        if group.name() == name and group.customProperty(PROJECT_PROPERTY):
            return group
    return None


def group_layers(group) -> list[QgsVectorLayer]:
    if group is None or sip.isdeleted(group):
        return []
    return [node.layer() for node in group.findLayers() if isinstance(node.layer(), QgsVectorLayer)]


def is_result_layer(layer, project_path: str | None = None) -> bool:
    """A layer aerotri made for a solution (of ``project_path``, when given): tagged
    ``aerotri/made = results`` (projects saved before the tag: an ``aerotri/table`` alone)."""
    if layer is None or not layer.customProperty(TABLE_PROPERTY):
        return False
    made = layer.customProperty(MADE_PROPERTY)
    if made not in (None, "", "results"):
        return False
    owner = layer.customProperty(PROJECT_PROPERTY)
    return project_path is None or not owner or str(owner) == str(project_path)


def result_nodes(project: QgsProject, group, project_path: str) -> list[QgsLayerTreeLayer]:
    """The layer-tree nodes of an earlier solution of ``project_path``: anywhere in the tree when
    tagged with the project, else (projects saved before the tag) in its group."""
    found = []
    for node in project.layerTreeRoot().findLayers():
        layer = node.layer()
        if layer is None or not is_result_layer(layer, project_path):
            continue
        if layer.customProperty(PROJECT_PROPERTY) or (group is not None and _inside(node, group)):
            found.append(node)
    return found


def _inside(node, group) -> bool:
    parent = node.parent()
    while parent is not None:
        if parent == group:
            return True
        parent = parent.parent()
    return False


def replace_results(project: QgsProject, group: QgsLayerTreeGroup, layers: Sequence[QgsMapLayer],
                    project_path: str) -> list[str]:
    """Put a new solution's ``layers`` where the earlier solution's layers of ``project_path`` are
    (each in place of the layer of its table, visible as that one was; new tables after them, or
    at the end of ``group``), then remove the earlier ones (their edit buffers dropped). Nothing
    else is touched: a layer a user added, in the group or anywhere, stays where it is.
    Returns the ids of the layers removed."""
    old = result_nodes(project, group, project_path)
    by_table = {str(n.layer().customProperty(TABLE_PROPERTY)): n for n in old}
    after = None  # (parent, node) the next new layer without an old place goes after
    for layer in layers:
        layer.setCustomProperty(MADE_PROPERTY, "results")
        layer.setCustomProperty(PROJECT_PROPERTY, str(project_path))
        project.addMapLayer(layer, False)
        previous = by_table.get(str(layer.customProperty(TABLE_PROPERTY)))
        if previous is not None:
            parent = previous.parent()
            node = parent.insertLayer(parent.children().index(previous), layer)
            node.setItemVisibilityChecked(previous.itemVisibilityChecked())
        elif after is not None:
            parent = after[0]
            node = parent.insertLayer(parent.children().index(after[1]) + 1, layer)
        else:
            last = [n for n in group.children() if n in old]
            node = group.insertLayer(group.children().index(last[-1]) + 1 if last else len(group.children()),
                                     layer)
            parent = group
        after = (parent, node)
    removed = []
    for node in old:
        layer = node.layer()
        if layer.isEditable():
            layer.rollBack()
        removed.append(layer.id())
        project.removeMapLayer(layer.id())
    return removed


@dataclass
class Edits:
    """What the user changed in a result group's attribute tables, against the project's tables."""

    point_types: dict[str, str] = field(default_factory=dict)  # point -> new type
    switched_off: dict[tuple[str, str], int] = field(default_factory=dict)  # (photo, point) -> 0
    uncommitted: list[str] = field(default_factory=list)  # layers with unsaved edits

    @property
    def any(self) -> bool:
        return bool(self.point_types or self.switched_off or self.uncommitted)


def _value(feature, name):
    value = feature[name]
    return None if value is None or (hasattr(value, "isNull") and value.isNull()) else value


def read_edits(group, control_types: dict[str, str]) -> Edits:
    """The types and ``use`` flags in the group's layers that differ from the project's tables
    (``control_types``: point → type of the control table, UNUSED included). A tie point set to
    UNUSED or TIE is no change; a control point set to TIE becomes UNUSED."""
    edits = Edits()
    for layer in group_layers(group):
        if not is_result_layer(layer):  # a layer of the user's in the group: none of aerotri's business
            continue
        if layer.isEditable() and layer.isModified():
            edits.uncommitted.append(layer.name())
        table = layer.customProperty(TABLE_PROPERTY)
        names = layer.fields().names()
        if table == "points" and "type" in names:
            for feat in layer.getFeatures():
                point, typ = str(_value(feat, "point")), str(_value(feat, "type") or "").strip().upper()
                given = control_types.get(point)
                want = "UNUSED" if typ == "TIE" and given is not None else typ
                if given is None and typ in ("TIE", "UNUSED"):
                    continue
                if want != (given or "TIE"):
                    edits.point_types[point] = want
        elif table in ("image_residuals", "residual_vectors") and USE_FIELD in names:
            for feat in layer.getFeatures():
                if table == "residual_vectors" and _value(feat, "kind") != "image":
                    continue
                use = _value(feat, USE_FIELD)
                if use is not None and str(use).strip() in ("0", "0.0", "False", "false"):
                    edits.switched_off[(str(_value(feat, "photo")), str(_value(feat, "point")))] = 0
    return edits


# --- LOCAL results --------------------------------------------------------------------------
LOCAL_CRS_NAME = "aerotri LOCAL"  # the engineering CRS of layers.LOCAL_CRS_WKT, as files carry it


def is_engineering(crs: QgsCoordinateReferenceSystem) -> bool:
    """An engineering (local, not georeferenced) CRS."""
    return crs.isValid() and crs.toWkt().upper().startswith(("ENGCRS", "ENGINEERING", "LOCAL_CS"))


def is_local_crs(crs: QgsCoordinateReferenceSystem) -> bool:
    """The engineering CRS "aerotri LOCAL" a LOCAL result is written in (the GeoPackage gives it
    back as WKT1 ``LOCAL_CS``, not equal to the WKT2 it was written from, but with its name)."""
    return is_engineering(crs) and crs.description() == LOCAL_CRS_NAME


def unreference(layers: Sequence[QgsMapLayer]) -> None:
    """Layers in "aerotri LOCAL" get no CRS in QGIS (QGIS's own "No CRS": drawn in their metres,
    never reprojected). Their files keep the engineering CRS; in QGIS 3.22 a layer or map in an
    engineering CRS makes the desktop look for transformations that cannot exist (to WGS 84 for
    the layer's extent, to the ellipsoid for measurements, from the previous project CRS) and show
    each failure as a red "No transform available" error. Connected to ``QgsProject.layersAdded``
    too (it comes before QGIS asks for a layer's extent), for Processing outputs and projects
    saved before; a saved project keeps "No CRS" for these layers."""
    for layer in layers:
        if is_local_crs(layer.crs()):
            layer.setCrs(QgsCoordinateReferenceSystem())


def other_layers(project: QgsProject, crs: QgsCoordinateReferenceSystem, exclude: Sequence[QgsVectorLayer] = ()):
    """Spatial layers of ``project`` (other than ``exclude``) that cannot be drawn with layers in
    ``crs``: georeferenced ones for a LOCAL result (no CRS), and those without a CRS for a
    georeferenced one (QGIS reprojects between georeferenced CRSs)."""
    ids = {layer.id() for layer in exclude}
    return [layer for layer in project.mapLayers().values() if layer.id() not in ids and layer.isSpatial()
            and layer.crs().isValid() != crs.isValid()]


def set_project_crs(project: QgsProject, crs: QgsCoordinateReferenceSystem) -> None:
    """The project CRS; "No CRS" (``crs`` invalid: a LOCAL result) also gets planimetric
    measurements (ellipsoid NONE)."""
    project.setCrs(crs)
    if not crs.isValid():
        project.setEllipsoid("NONE")


def place_local(project: QgsProject, group, layers: Sequence[QgsVectorLayer], crs: QgsCoordinateReferenceSystem,
                only_results: bool) -> str | None:
    """Keep LOCAL (no CRS) and georeferenced results from being drawn over each other.

    ``crs`` is the new result's: invalid for LOCAL. When the project's other spatial layers are
    of the other kind and the project holds nothing but aerotri result groups (``only_results``),
    the project CRS becomes the result's and those layers are hidden; with other layers of the
    user's, the new group is added hidden. The returned message says what was done; None when
    nothing needed doing.
    """
    others = other_layers(project, crs, layers)
    if not others:
        if project.crs() != crs:
            set_project_crs(project, crs)
        return None
    if only_results:
        set_project_crs(project, crs)
        for layer in others:
            node = project.layerTreeRoot().findLayer(layer.id())
            if node is not None:
                node.setItemVisibilityChecked(False)
        if not crs.isValid():
            return tr("the results are LOCAL (not georeferenced): the project now has no CRS and the georeferenced "
                      "result groups are hidden (tick them again after setting a project CRS)")
        return tr("the project CRS is now {crs} and the LOCAL (not georeferenced) result groups are hidden: "
                  "they cannot be drawn with georeferenced layers").format(crs=crs.authid() or crs.description())
    group.setItemVisibilityChecked(False)
    if not crs.isValid():
        return tr("the results are LOCAL (not georeferenced) and cannot be drawn with this project's georeferenced "
                  "layers, so the group {group!r} was added hidden. To see them, open a new QGIS project and run "
                  "again (it then has no CRS), or set this project to No CRS (Project ▸ Properties ▸ CRS ▸ "
                  "No CRS) and hide the georeferenced layers").format(group=group.name())
    return tr("the results are georeferenced and cannot be drawn with this project's layers without a CRS, so the "
              "group {group!r} was added hidden. To see them, set a project CRS (Project ▸ Properties ▸ CRS) and "
              "hide the layers without a CRS").format(group=group.name())


# --- the summary of a solution ------------------------------------------------------------------
def _num(value) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        return math.nan
    return value


def summary(solution) -> dict:
    """σ0, redundancy, check-point RMSE (m), flagged count and counts from report.json's content."""
    report = solution.report if isinstance(solution.report, dict) else {}
    checks = report.get("check_points") if isinstance(report.get("check_points"), dict) else {}
    bundle = report.get("bundle") if isinstance(report.get("bundle"), dict) else {}
    flagged = [b for b in bundle.get("blunders", []) if isinstance(b, dict)]
    return {
        "name": solution.name, "method": solution.method,
        "sigma0": _num(report.get("sigma0")), "redundancy": report.get("redundancy"),
        "check_n": checks.get("n", 0) or 0,
        "check_rmse_m": tuple(_num(checks.get(f"rmse_{a}")) for a in "ENH"),
        "flagged": len(flagged),
        "flagged_image": sum(1 for b in flagged if b.get("kind") == "image"),
        "flagged_control": sum(1 for b in flagged if b.get("kind") == "control"),
        "points": len(solution.points), "photos": len(solution.photos),
        "observations": len(solution.image_residuals),
    }


def summary_html(values: dict) -> str:
    """The dialog's summary panel."""
    def fmt(v, digits="3g"):
        return "–" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, digits)

    rmse = values["check_rmse_m"]
    rows = [
        (tr("σ0 (a posteriori)"), fmt(values["sigma0"])),
        (tr("redundancy"), fmt(values["redundancy"], "")),
        (tr("check points"), str(values["check_n"])),
        (tr("check RMSE E, N, H (m)"), ", ".join(fmt(v, ".3f") for v in rmse)),
        (tr("flagged by the w-test"), tr("{n} ({image} image observations, {control} control points)").format(
            n=values["flagged"], image=values["flagged_image"], control=values["flagged_control"])),
        (tr("points, photos, observations"), f"{values['points']}, {values['photos']}, {values['observations']}"),
    ]
    flagged_style = " style='color:#d50000;font-weight:600'" if values["flagged"] else ""
    body = "".join(
        f"<tr><td>{k}</td><td{flagged_style if k == tr('flagged by the w-test') else ''}>{v}</td></tr>"
        for k, v in rows)
    return (f"<b>{values['name']}</b> ({values['method']})<table cellspacing='0' cellpadding='2'>{body}</table>")
