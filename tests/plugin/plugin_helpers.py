"""Helpers shared by the plugin tests: paths, reading tables, driving the dialog, reading layers.

(A module of its own, not conftest, so that ``from plugin_helpers import …`` is unambiguous.)
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest
import tomllib
from qgis.core import (
    QgsCoordinateReferenceSystem,
    QgsCoordinateTransform,
    QgsFeature,
    QgsField,
    QgsGeometry,
    QgsPointXY,
    QgsProject,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import Qt, QVariant

REPO = Path(__file__).resolve().parents[2]
BUILD = REPO / "build"
PLUGIN_DIR = BUILD / "aerotri"
ZIP = BUILD / "aerotri.zip"
SAMPLE = REPO / "resources" / "sample" / "project.toml"
SCREENSHOTS = BUILD / "screenshots"
QGIS_PLUGINS = "/usr/share/qgis/python/plugins"  # Processing itself
RUN_TIMEOUT_MS = 180_000
LAYER_NAMES = ["ground points", "camera stations", "residual vectors", "photo footprints",
               "relative orientation (models)", "image residuals"]


def open_dialog(plugin):
    plugin.show_dialog()
    return plugin.dialog


def click_run(dialog, qtbot) -> bool:
    """Click Run; wait until the task has finished; return runFinished's argument."""
    with qtbot.waitSignal(dialog.controller.runFinished, timeout=RUN_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(dialog.run_button, Qt.LeftButton)
        # the click returns at once: the work goes on in a QgsTask, the GUI stays live
        assert dialog.controller.is_running()
        assert not dialog.run_button.isEnabled() and dialog.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: not dialog.controller.is_running(), timeout=RUN_TIMEOUT_MS)
    return blocker.args[0]


def click_solve_again(dialog, qtbot) -> None:
    """Click Solve again; wait until the task has finished; it must have succeeded."""
    with qtbot.waitSignal(dialog.controller.runFinished, timeout=RUN_TIMEOUT_MS) as blocker:
        qtbot.mouseClick(dialog.solve_again_button, Qt.LeftButton)
    assert blocker.args[0] is True, dialog.controller.last_error
    qtbot.waitUntil(lambda: not dialog.controller.is_running(), timeout=RUN_TIMEOUT_MS)


def set_point_type(points: QgsVectorLayer, point: str, kind: str, commit: bool = True) -> None:
    """Edit the type of ``point`` in the ground points layer, as in its attribute table (committed
    to the layer unless ``commit`` is False: left in its edit buffer)."""
    assert points.startEditing()
    fid = next(f.id() for f in points.getFeatures() if f["point"] == point)
    assert points.changeAttributeValue(fid, points.fields().indexOf("type"), kind)
    if commit:
        assert points.commitChanges()


def open_comparator(plugin, iface):
    """The plugin's comparator dock, opened (the test iface has no removeDockWidget: a no-op)."""
    if not hasattr(iface, "removeDockWidget"):
        iface.removeDockWidget = lambda *args: None
    plugin.show_comparator()
    return plugin.comparator


def floating_comparator(plugin, iface, qtbot, width: int, height: int):
    """The comparator dock floated at ``width`` × ``height`` and shown."""
    d = open_comparator(plugin, iface)
    d.setFloating(True)
    d.resize(width, height)
    d.show()
    qtbot.waitExposed(d)
    return d


def group_layers(name: str) -> dict[str, QgsVectorLayer]:
    group = QgsProject.instance().layerTreeRoot().findGroup(name)
    assert group is not None, f"no layer-tree group {name!r}"
    return {node.layer().name(): node.layer() for node in group.findLayers()}


def layer_rows(layer: QgsVectorLayer, key: str) -> dict[str, dict]:
    names = layer.fields().names()
    out = {}
    for feat in layer.getFeatures():
        row = {n: (None if v is None or (hasattr(v, "isNull") and v.isNull()) else v)
               for n, v in zip(names, feat.attributes())}
        if layer.isSpatial():
            p = feat.geometry().constGet()
            row["_xyz"] = (p.x(), p.y(), p.z())
        out[str(row[key])] = row
    return out


def project_name(path) -> str:
    with open(path, "rb") as fh:
        return tomllib.load(fh)["project"]["name"]


def control_layer(sample_project: Path, crs: str) -> QgsVectorLayer:
    """The sample's control.csv as a memory point layer in ``crs`` (H as a field)."""
    layer = QgsVectorLayer(f"Point?crs={crs}", "control points", "memory")
    layer.dataProvider().addAttributes([QgsField("id", QVariant.String), QgsField("height", QVariant.Double),
                                        QgsField("kind", QVariant.String)])
    layer.updateFields()
    to_layer = QgsCoordinateTransform(QgsCoordinateReferenceSystem("EPSG:32616"), layer.crs(),
                                      QgsProject.instance())
    feats = []
    for row in read_csv(sample_project.parent / "control.csv"):
        feat = QgsFeature(layer.fields())
        feat.setAttributes([row["point"], float(row["H"]) if row["H"] else None, row["type"]])
        if row["E"] and row["N"]:
            feat.setGeometry(QgsGeometry.fromPointXY(to_layer.transform(QgsPointXY(float(row["E"]),
                                                                                     float(row["N"])))))
        feats.append(feat)
    layer.dataProvider().addFeatures(feats)
    return layer


def read_csv(path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def core_env() -> dict:
    """Environment for subprocesses: the source tree's core, PROJ data, offscreen Qt."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    return env


def register_plugin_path() -> None:
    """What QGIS does at start-up with QGIS_PLUGINPATH: scan it for plugins."""
    import qgis.utils

    if str(BUILD) not in qgis.utils.plugin_paths:
        qgis.utils.plugin_paths.insert(0, str(BUILD))
    qgis.utils.updateAvailablePlugins()
    assert "aerotri" in qgis.utils.available_plugins, qgis.utils.available_plugins


def approx_rows(layer_rows: dict[str, dict], cli_rows: dict[str, dict], keys=("E", "N", "H"),
                tol: float = 1e-5) -> None:
    """Assert two tables (keyed by id) hold the same ids and coordinates (metres)."""
    assert set(layer_rows) == set(cli_rows)
    for pid, row in cli_rows.items():
        for key in keys:
            want, got = row[key], layer_rows[pid][key]
            if want == "":
                assert got is None or got != got, (pid, key, got)
            else:
                assert got == pytest.approx(float(want), abs=tol), (pid, key)


def render_layers(layers: list, extent_layer, crs, width_px: int, margin: float):
    """The layers (first on top) drawn over ``extent_layer``'s extent grown by ``margin``, in ``crs``,
    ``width_px`` wide on white: the QImage a person sees in the map (QgsMapRendererParallelJob), and
    the map settings it was drawn with (``setLayers`` and draw again for another picture of the same map)."""
    from qgis.core import QgsMapRendererParallelJob, QgsMapSettings
    from qgis.PyQt.QtCore import QSize
    from qgis.PyQt.QtGui import QColor

    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(crs)
    ext = extent_layer.extent()
    ext.scale(margin)
    settings.setExtent(ext)
    settings.setOutputSize(QSize(width_px, int(width_px * ext.height() / ext.width())))
    settings.setBackgroundColor(QColor(255, 255, 255))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    return job.renderedImage(), settings
