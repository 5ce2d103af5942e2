"""Saving the layers of a result group into one GeoPackage, each as its own layer.

The GeoPackage is written into a staging folder beside the target and moved into place
only when every layer has been written: a failure leaves an existing file as it was.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
import traceback
from collections.abc import Sequence
from pathlib import Path

from qgis.core import (
    Qgis,
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsCoordinateTransformContext,
    QgsMessageLog,
    QgsProject,
    QgsVectorFileWriter,
    QgsVectorLayer,
)
from qgis.PyQt import sip
from qgis.PyQt.QtCore import QCoreApplication

from .crs import crs_problems, expected_wkt
from .layers import FOOTPRINT_NAME, TABLE_PROPERTY, TABLES, VECTORS_NAME
from .layers import tr as layer_tr
from .styles import style_qml, write_gpkg_styles

TITLE = "aerotri"


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_gpkg", text)


class GpkgError(RuntimeError):
    """A layer could not be written; the message names the layer and says why."""


class GpkgCancelled(GpkgError):
    """The writing was cancelled (its feedback was cancelled); nothing was moved into place."""


#: table -> style file of the result layers (the layer property aerotri/table)
TABLE_STYLES = {"points": "points", "photos": "photos", "footprints": "footprints",
                "residual_vectors": "residual_vectors"}


def _table_by_layer_name() -> dict[str, str]:
    """Result layer name (as made, i.e. translated) → table name: for result layers that lost
    their custom property."""
    names = {layer_tr(name): table for table, (name, _geometry, _style) in TABLES.items()}
    names[layer_tr(FOOTPRINT_NAME)] = "footprints"
    names[layer_tr(VECTORS_NAME)] = "residual_vectors"
    return names


def gpkg_layer_name(layer: QgsVectorLayer, taken: set[str]) -> str:
    """The core's table name for a result layer (``points``, ``photos``, ``footprints``,
    ``models``, ``image_residuals``: its :data:`~.layers.TABLE_PROPERTY`, else its name); for
    another layer its name made safe (letters, digits, ``_``); unique among ``taken``."""
    table = layer.customProperty(TABLE_PROPERTY) or _table_by_layer_name().get(layer.name())
    base = (str(table) if table else "") or re.sub(r"\W+", "_", layer.name()).strip("_").lower() or "layer"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}_{k}", k + 1
    return name


def stage_gpkg(layers: Sequence[QgsVectorLayer], path: str | os.PathLike, context: QgsCoordinateTransformContext,
               feedback=None, styles: dict[str, str] | None = None,
               crs: QgsCoordinateReferenceSystem | None = None) -> tuple[Path, list[str]]:
    """Write ``layers`` into a new GeoPackage in a staging folder beside ``path`` (with their
    styles in ``layer_styles``); return (the staged file, the layer names used in it).
    Safe on a worker thread (no layer is styled or added to a project here).

    :param feedback: a QgsFeedback whose cancellation stops the writing (:class:`GpkgCancelled`).
    :param styles: GeoPackage layer name → QML text; default: each result layer's style file.
    :param crs: the project CRS (made on the GUI thread, ``qgis_io.crs.project_crs``): spatial
        layers without a CRS (LOCAL results in QGIS) are written in it, and the staged file is
        refused unless every spatial table carries it (``qgis_io.crs.crs_problems``).
    :raises GpkgError: no layers, a layer could not be written, or a table would not carry the
        project CRS (nothing is left behind).
    """
    if not layers:
        raise GpkgError(tr("there are no layers to save"))
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        stage = Path(tempfile.mkdtemp(prefix=".aerotri-gpkg-", dir=target.parent))
    except OSError as exc:
        raise GpkgError(tr("{folder} cannot be written: {reason}").format(
            folder=target.parent, reason=exc.strerror or exc)) from None
    staged = stage / target.name
    names: list[str] = []
    qml: dict[str, tuple[str, str]] = {}
    try:
        for layer in layers:
            if feedback is not None and feedback.isCanceled():
                raise GpkgCancelled(tr("cancelled"))
            name = gpkg_layer_name(layer, set(names))
            options = QgsVectorFileWriter.SaveVectorOptions()
            options.driverName = "GPKG"
            options.fileEncoding = "UTF-8"
            options.layerName = name
            if feedback is not None:
                options.feedback = feedback
            options.actionOnExistingFile = (QgsVectorFileWriter.CreateOrOverwriteLayer if names
                                            else QgsVectorFileWriter.CreateOrOverwriteFile)
            if crs is not None and crs.isValid() and layer.isSpatial() and not layer.crs().isValid():
                options.ct = QgsCoordinateTransform(crs, crs, context)  # identity: the file gets the CRS
            error, message, _file, _layer = QgsVectorFileWriter.writeAsVectorFormatV3(
                layer, str(staged), context, options)
            if feedback is not None and feedback.isCanceled():
                raise GpkgCancelled(tr("cancelled"))
            if error != QgsVectorFileWriter.NoError:
                reason = message or tr("error code {code}").format(code=int(error))
                raise GpkgError(tr("layer {name!r} could not be written to {path}: {reason}").format(
                    name=layer.name(), path=target, reason=reason))
            names.append(name)
            text = (styles or {}).get(name)
            table = layer.customProperty(TABLE_PROPERTY)
            if text is None and table in TABLE_STYLES:
                present = {str(v) for v in layer.uniqueValues(layer.fields().indexOf("type"))} \
                    if table == "points" and layer.fields().indexOf("type") >= 0 else None
                text = style_qml(TABLE_STYLES[table], present)
            if text is not None:
                qml[name] = ("geom" if layer.isSpatial() else "", text)
        if qml:
            write_gpkg_styles(str(staged), qml)
        if crs is not None:
            problems = crs_problems(str(staged), expected_wkt(crs))
            if problems:
                raise GpkgError(tr("{path} was not written: its tables would not carry the project CRS {crs} "
                                   "({problems}); the earlier file is kept. Run again; if it happens again, "
                                   "restart QGIS").format(path=target, crs=crs.authid() or crs.description(),
                                                          problems="; ".join(problems)))
    except OSError as exc:
        discard_staged(staged)
        raise GpkgError(tr("{path} cannot be written: {reason}").format(path=target, reason=exc.strerror or exc)) \
            from None
    except RuntimeError:
        discard_staged(staged)
        raise
    return staged, names


def commit_staged(staged: Path, path: str | os.PathLike) -> None:
    """Move a staged GeoPackage into place (atomic) and remove its staging folder.

    :raises GpkgError: it cannot be moved (the staging folder is removed, ``path`` untouched)."""
    try:
        os.replace(staged, path)
    except OSError as exc:
        raise GpkgError(tr("{path} cannot be written: {reason}").format(path=path, reason=exc.strerror or exc)) \
            from None
    finally:
        shutil.rmtree(Path(staged).parent, ignore_errors=True)


def discard_staged(staged) -> None:
    """Remove a staged GeoPackage and its staging folder."""
    if staged:
        shutil.rmtree(Path(staged).parent, ignore_errors=True)


def write_gpkg(layers: Sequence[QgsVectorLayer], path: str | os.PathLike,
               context: QgsCoordinateTransformContext, crs: QgsCoordinateReferenceSystem | None = None) -> list[str]:
    """Write ``layers`` into the GeoPackage ``path`` (replaced as a whole), each result layer
    with its style in ``layer_styles``; return the layer names used in it, in order.

    :param crs: the project CRS the file must carry (see :func:`stage_gpkg`).
    :raises GpkgError: no layers, or a layer could not be written (``path`` is then untouched).
    """
    staged, names = stage_gpkg(layers, path, context, crs=crs)
    commit_staged(staged, path)
    return names


def load_gpkg_layers(path: str | os.PathLike, names: Sequence[str], like: Sequence[QgsVectorLayer]) \
        -> list[QgsVectorLayer]:
    """The layers ``names`` of the GeoPackage ``path``, named, described and tagged as ``like``
    (the layers they were written from, same order); their styles come from the file.

    :raises GpkgError: a layer cannot be read back.
    """
    out = []
    for name, model in zip(names, like):
        layer = QgsVectorLayer(f"{path}|layername={name}", model.name(), "ogr")
        if not layer.isValid():
            raise GpkgError(tr("layer {name!r} of {path} cannot be read").format(name=name, path=path))
        for key in model.customPropertyKeys():
            layer.setCustomProperty(key, model.customProperty(key))
        layer.setAbstract(model.abstract())
        metadata = layer.metadata()
        metadata.setAbstract(model.abstract())
        layer.setMetadata(metadata)
        out.append(layer)
    return out


def group_vector_layers(group) -> list[QgsVectorLayer]:
    """The vector layers of a layer-tree group, in tree order.

    :raises GpkgError: the group has been removed from the project.
    """
    if group is None or sip.isdeleted(group):
        raise GpkgError(tr("the result group is no longer in the project; run again to save its layers"))
    return [node.layer() for node in group.findLayers() if isinstance(node.layer(), QgsVectorLayer)]


def save_group(group, path: str, bar, iface=None, crs: QgsCoordinateReferenceSystem | None = None) -> bool:
    """Save every vector layer of ``group`` into the GeoPackage ``path`` with their styles and
    swap the group's layers to the file's (so that the project keeps them); a success line or
    the failure in ``bar`` (QGIS's message bar). Never raises.

    :param crs: the project CRS the file must carry (LOCAL layers have none in QGIS)."""
    try:
        layers = group_vector_layers(group)
        names = write_gpkg(layers, path, QgsProject.instance().transformContext(), crs)
        swap_to_file(group, layers, path, names)
    except GpkgError as exc:
        bar.pushMessage(TITLE, str(exc), Qgis.Critical, 0)
        return False
    except Exception as exc:  # noqa: BLE001 - never let an exception escape into QGIS
        QgsMessageLog.logMessage(traceback.format_exc(), TITLE, Qgis.Critical)
        bar.pushMessage(TITLE, tr("unexpected error while saving {path}: {error}").format(
            path=path, error=f"{type(exc).__name__}: {exc}"), Qgis.Critical, 0)
        return False
    bar.pushMessage(TITLE, tr("saved {count} layers ({names}) to {path}; the group's layers now read it").format(
        count=len(names), names=", ".join(names), path=path), Qgis.Success, 10)
    return True


def swap_to_file(group, layers: Sequence[QgsVectorLayer], path: str, names: Sequence[str]) -> list[QgsVectorLayer]:
    """Replace ``layers`` of ``group`` by the same layers read from the GeoPackage ``path``
    (same place in the group, same names and properties); return the new layers."""
    from .results import relate

    project = QgsProject.instance()
    loaded = load_gpkg_layers(path, names, layers)
    for old, new in zip(layers, loaded):
        node = group.findLayer(old.id())
        index = group.children().index(node) if node is not None else len(group.children())
        project.addMapLayer(new, False)
        group.insertLayer(index, new)
        if node is not None:
            new_node = group.findLayer(new.id())
            new_node.setItemVisibilityChecked(node.itemVisibilityChecked())
        project.removeMapLayer(old.id())
    group.setCustomProperty("aerotri/gpkg", str(path))
    relate(project, loaded)
    return loaded
