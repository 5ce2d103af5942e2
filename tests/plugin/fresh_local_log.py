"""Run by ``test_results13.test_local_after_projected_logs_nothing_in_a_fresh_qgis`` in a fresh
process (its own QGIS, so no lookup of an earlier test is in QGIS's caches): a projected run,
then a LOCAL run of the sample through the dialog, then the map drawn. Every failed
coordinate-operation lookup is logged by QGIS's core ("Cannot create transform between …"; the
desktop shows the same failures as red "No transform available" errors; its handler for them has
no Python binding). With the plugin as it is (``AEROTRI_FRESH_AS_IS=1``) the message log holds
nothing but the runs' own warnings (those of report.json); with the LOCAL layers left in their
engineering CRS (``0``) it holds the failed lookups — the check can fail. Not collected
by the normal run (no ``test_`` prefix)."""

from __future__ import annotations

import json
import os
import shutil
import sys

from qgis.core import Qgis, QgsApplication, QgsProject
from test_results13 import _render_errors, project_name, run_dialog, sample_copy  # noqa: F401 (fixture)


def test_local_after_projected(plugin, iface, qtbot, sample_copy, tmp_path, monkeypatch):  # noqa: F811
    as_is = os.environ.get("AEROTRI_FRESH_AS_IS", "1") == "1"
    if not as_is:
        # unreference (connected to layersAdded and called by the runner) then leaves every layer as it is
        monkeypatch.setattr(sys.modules["aerotri.qgis_io.results"], "is_local_crs", lambda crs: False)
    logged = []
    QgsApplication.messageLog().messageReceived.connect(
        lambda message, tag, level: logged.append((tag, int(level), message)) if level >= Qgis.Warning else None)
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok, dialog.controller.last_error
    local = tmp_path / "local"
    shutil.copytree(sample_copy.parent, local)
    toml = local / sample_copy.name
    toml.write_text(toml.read_text(encoding="utf-8").replace('crs = "EPSG:32616"', 'crs = "LOCAL"')
                    .replace('name = "', 'name = "LOCAL '), encoding="utf-8")
    dialog, ok = run_dialog(plugin, qtbot, toml, tmp_path / "out_local")
    assert ok, dialog.controller.last_error
    project = QgsProject.instance()
    group = project.layerTreeRoot().findGroup(project_name(toml))
    assert group is not None and group.isVisible()
    for layer in project.mapLayers().values():
        layer.extent()
    _render_errors(project)
    QgsApplication.processEvents()
    warnings = {w for out in ("out", "out_local")
                for w in json.loads((tmp_path / out / "report.json").read_text(encoding="utf-8"))["warnings"]}
    if as_is:  # nothing in the log but the runs' own warnings (report.json): no failed lookup
        assert [m for m in logged if m[1] >= Qgis.Critical or m[0] != "aerotri" or m[2] not in warnings] == [], logged
    else:
        assert any("Cannot create transform" in m for _, _, m in logged), logged
