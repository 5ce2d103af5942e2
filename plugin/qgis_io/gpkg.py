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
    QgsCoordinateTransformContext,
    QgsMessageLog,
    QgsProject,
    QgsVectorFileWriter,
    QgsVectorLayer,
)
from qgis.PyQt import sip
from qgis.PyQt.QtCore import QCoreApplication

from .layers import FOOTPRINT_NAME, TABLE_PROPERTY, TABLES
from .layers import tr as layer_tr

TITLE = "aerotri"


def tr(text: str) -> str:
    return QCoreApplication.translate("aerotri_gpkg", text)


class GpkgError(RuntimeError):
    """A layer could not be written; the message names the layer and says why."""


def _table_by_layer_name() -> dict[str, str]:
    """Result layer name (as made, i.e. translated) → table name: for result layers that lost
    their custom property."""
    names = {layer_tr(name): table for table, (name, _geometry, _style) in TABLES.items()}
    names[layer_tr(FOOTPRINT_NAME)] = "footprints"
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


def write_gpkg(layers: Sequence[QgsVectorLayer], path: str | os.PathLike,
               context: QgsCoordinateTransformContext) -> list[str]:
    """Write ``layers`` into the GeoPackage ``path`` (replaced as a whole); return the layer
    names used in it, in order.

    :raises GpkgError: no layers, or a layer could not be written (``path`` is then untouched).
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
    try:
        staged = stage / target.name
        names: list[str] = []
        for layer in layers:
            name = gpkg_layer_name(layer, set(names))
            options = QgsVectorFileWriter.SaveVectorOptions()
            options.driverName = "GPKG"
            options.fileEncoding = "UTF-8"
            options.layerName = name
            options.actionOnExistingFile = (QgsVectorFileWriter.CreateOrOverwriteLayer if names
                                            else QgsVectorFileWriter.CreateOrOverwriteFile)
            error, message, _file, _layer = QgsVectorFileWriter.writeAsVectorFormatV3(
                layer, str(staged), context, options)
            if error != QgsVectorFileWriter.NoError:
                reason = message or tr("error code {code}").format(code=int(error))
                raise GpkgError(tr("layer {name!r} could not be written to {path}: {reason}").format(
                    name=layer.name(), path=target, reason=reason))
            names.append(name)
        os.replace(staged, target)
    except OSError as exc:
        raise GpkgError(tr("{path} cannot be written: {reason}").format(path=target, reason=exc.strerror or exc)) \
            from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return names


def group_vector_layers(group) -> list[QgsVectorLayer]:
    """The vector layers of a layer-tree group, in tree order.

    :raises GpkgError: the group has been removed from the project.
    """
    if group is None or sip.isdeleted(group):
        raise GpkgError(tr("the result group is no longer in the project; run again to save its layers"))
    return [node.layer() for node in group.findLayers() if isinstance(node.layer(), QgsVectorLayer)]


def save_group(group, path: str, bar) -> bool:
    """Save every vector layer of ``group`` into the GeoPackage ``path``; a success line or
    the failure in ``bar`` (QGIS's message bar). Never raises."""
    try:
        names = write_gpkg(group_vector_layers(group), path, QgsProject.instance().transformContext())
    except GpkgError as exc:
        bar.pushMessage(TITLE, str(exc), Qgis.Critical, 0)
        return False
    except Exception as exc:  # noqa: BLE001 - never let an exception escape into QGIS
        QgsMessageLog.logMessage(traceback.format_exc(), TITLE, Qgis.Critical)
        bar.pushMessage(TITLE, tr("unexpected error while saving {path}: {error}").format(
            path=path, error=f"{type(exc).__name__}: {exc}"), Qgis.Critical, 0)
        return False
    bar.pushMessage(TITLE, tr("saved {count} layers ({names}) to {path}").format(
        count=len(names), names=", ".join(names), path=path), Qgis.Success, 10)
    return True
