"""The plugin's small pieces: table → layer conversion, a LOCAL project (no CRS), the
message with an "Open report" button. Modules come from the packaged plugin. (The TOML
writer and the path rewriting are the core's now: tests/core/test_project_files.py.)"""

from __future__ import annotations

import math
import shutil
import sys

import pytest
import tomllib
from plugin_helpers import approx_rows, click_run, group_layers, layer_rows, open_dialog, read_csv
from qgis.core import QgsProject, QgsVectorLayer, QgsWkbTypes


def module(name: str):
    return sys.modules[f"aerotri.{name}"] if f"aerotri.{name}" in sys.modules else \
        __import__(f"aerotri.{name}", fromlist=["_"])


def test_solution_tables_become_layers(plugin):
    layers = module("qgis_io.layers")
    Solution = module("core").Solution  # noqa: N806
    nan = math.nan
    solution = Solution(
        name="unit", method="strip", crs="LOCAL", crs_wkt="",
        points=[{"point": "0012", "E": 1.0, "N": 2.0, "H": 3.0, "type": "TIE", "n_photos": 2,
                 "sigma_E": nan, "res_E": nan, "extra": "kept"},
                {"point": "12", "E": 4.0, "N": 5.0, "H": 6.0, "type": "XYZ", "n_photos": 3,
                 "sigma_E": 0.01, "res_E": -0.02}],
        photos=[{"photo": "1001", "E": 0.0, "N": 0.0, "H": 1500.0, "omega_deg": 0.1, "phi_deg": -0.2,
                 "kappa_deg": 90.0}],
        models=[{"left": "1001", "right": "1002", "n_points": 6, "iterations": 4}],
        image_residuals=[{"photo": "1001", "point": "0012", "vx_um": 1.5, "vy_um": -2.0, "blunder": False},
                         {"photo": "1001", "point": "12", "vx_um": nan, "vy_um": 0.5, "blunder": True}],
    )
    made = layers.solution_layers(solution)
    points = made.points
    assert points.wkbType() == QgsWkbTypes.PointZ
    assert points.crs().isValid() and points.crs().description() == "aerotri LOCAL"
    assert not points.crs().isGeographic()
    assert "LOCAL" in points.abstract() and "LOCAL" in made.photos.abstract()
    names = points.fields().names()
    assert names[:12] == module("core").COLUMNS["points"] and names[-1] == "extra"
    rows = layer_rows(points, "point")
    assert set(rows) == {"0012", "12"}
    assert rows["0012"]["sigma_E"] is None and rows["12"]["sigma_E"] == 0.01
    assert rows["0012"]["n_photos"] == 2 and rows["0012"]["extra"] == "kept"
    assert rows["12"]["_xyz"] == (4.0, 5.0, 6.0)
    assert not made.models.isSpatial() and made.models.featureCount() == 1
    residuals = layer_rows(made.image_residuals, "point")
    assert residuals["12"]["vx_um"] is None and residuals["12"]["blunder"] is True


@pytest.fixture()
def local_project(sample_project, tmp_path):
    """The sample with ``crs = "LOCAL"``: its UTM numbers taken as an engineering system."""
    folder = tmp_path / "local"
    shutil.copytree(sample_project.parent, folder)
    text = (folder / "project.toml").read_text(encoding="utf-8")
    text = text.replace('crs = "EPSG:32616"', 'crs = "LOCAL"').replace(
        'name = "', 'name = "LOCAL ', 1)
    (folder / "project.toml").write_text(text, encoding="utf-8")
    return folder / "project.toml"


def test_local_project_in_the_dialog(plugin, qtbot, local_project, tmp_path):
    dialog = open_dialog(plugin)
    dialog.project_file.setFilePath(str(local_project))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    name = tomllib.loads(local_project.read_text())["project"]["name"]
    layers = group_layers(name)
    for layer in layers.values():
        assert "LOCAL" in layer.abstract()
    for layer in (layers["ground points"], layers["camera stations"]):  # no CRS in QGIS; in the file:
        assert not layer.crs().isValid()
        kept = QgsVectorLayer(layer.source(), "file", "ogr").crs()
        assert kept.description() == "aerotri LOCAL" and not kept.isGeographic()
    cli = {r["point"]: r for r in read_csv(tmp_path / "out" / "points.csv")}
    approx_rows(layer_rows(layers["ground points"], "point"), cli)


def test_local_project_in_processing(plugin, local_project, tmp_path):
    import processing

    result = processing.run("aerotri:triangulate", {"PROJECT": str(local_project),
                                                    "OUTPUT_POINTS": str(tmp_path / "p.gpkg")})
    layer = QgsVectorLayer(result["OUTPUT_POINTS"], "p", "ogr")
    assert layer.isValid() and layer.featureCount() > 0
    assert layer.crs().description() == "aerotri LOCAL"  # not "Undefined geographic SRS"
    assert not layer.crs().isGeographic()
    assert QgsProject.instance().count() == 0


def test_message_with_open_report_button(plugin, qtbot, tmp_path, monkeypatch):
    from qgis.core import Qgis
    from qgis.gui import QgsMessageBar
    from qgis.PyQt.QtCore import Qt
    from qgis.PyQt.QtWidgets import QPushButton

    runner = module("gui.runner")
    report = tmp_path / "report.html"
    report.write_text("<html></html>", encoding="utf-8")
    opened = []
    monkeypatch.setattr(runner.QDesktopServices, "openUrl", lambda url: opened.append(url.toLocalFile()) or True)
    bar = QgsMessageBar()
    qtbot.addWidget(bar)
    runner.push_message(bar, "solved", Qgis.Success, 0, str(report))
    buttons = [b for b in bar.currentItem().findChildren(QPushButton) if b.text() == "Open report"]
    assert len(buttons) == 1
    qtbot.mouseClick(buttons[0], Qt.LeftButton)
    assert opened == [str(report)]
    assert runner.open_report(str(tmp_path / "none.html")) is False
