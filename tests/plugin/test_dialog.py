"""(b) and (d): pytest-qt drives the dialog of the packaged plugin on the sample project."""

from __future__ import annotations

import sys
import threading

import pytest
from plugin_helpers import (
    LAYER_NAMES,
    approx_rows,
    click_run,
    group_layers,
    layer_rows,
    open_dialog,
    project_name,
    read_csv,
)
from qgis.core import Qgis, QgsGeometry, QgsProject, QgsWkbTypes
from qgis.PyQt.QtCore import Qt


def messages(iface, level) -> list[str]:
    return iface.messageBar().get_messages(level)


def clear_messages(iface) -> None:
    for level in iface.messageBar().messages:
        iface.messageBar().messages[level].clear()


def test_dialog_runs_the_sample(plugin, iface, qtbot, sample_project, cli_outputs, cli_points, cli_photos,
                                tmp_path, monkeypatch):
    clear_messages(iface)
    dialog = open_dialog(plugin)
    assert dialog.isVisible()
    dialog.mode_open.setChecked(True)
    dialog.project_file.setFilePath(str(sample_project))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error

    assert dialog.progress.value() == 100
    assert dialog.status.text().startswith("done")
    layers = group_layers(project_name(sample_project))
    assert list(layers) == LAYER_NAMES
    points, photos = layers["ground points"], layers["camera stations"]
    models, residuals = layers["relative orientation (models)"], layers["image residuals"]

    assert points.featureCount() == len(cli_points)
    assert photos.featureCount() == len(cli_photos)
    footprints = layers["photo footprints"]
    assert footprints.featureCount() == len(cli_photos)
    assert QgsWkbTypes.displayString(footprints.wkbType()) == "PolygonZ"
    assert footprints.crs().authid() == "EPSG:32616"
    for feat in footprints.getFeatures():  # each footprint holds its own camera station
        station = photos.getFeature(next(f.id() for f in photos.getFeatures() if f["photo"] == feat["photo"]))
        assert feat.geometry().contains(QgsGeometry.fromPointXY(station.geometry().asPoint()))
    assert models.featureCount() == len(read_csv(cli_outputs / "models.csv"))
    assert residuals.featureCount() == len(read_csv(cli_outputs / "image_residuals.csv"))
    for layer in (points, photos):
        assert layer.wkbType() == QgsWkbTypes.PointZ
        assert layer.crs().authid() == "EPSG:32616"
    for layer in (models, residuals):
        assert not layer.isSpatial()
    # every column of points.csv is an attribute
    assert set(read_csv(cli_outputs / "points.csv")[0]) <= set(points.fields().names())

    rows = layer_rows(points, "point")
    approx_rows(rows, cli_points)
    for pid, row in rows.items():
        assert row["type"] == cli_points[pid]["type"]
        assert row["_xyz"] == pytest.approx((row["E"], row["N"], row["H"]), abs=1e-9)
    approx_rows(layer_rows(photos, "photo"), cli_photos,
                keys=("E", "N", "H", "omega_deg", "phi_deg", "kappa_deg"))

    assert points.renderer().type() == "categorizedSymbol"
    assert points.renderer().classAttribute() == "type"
    assert "aerotri" in points.abstract()
    assert len(messages(iface, Qgis.Success)) == 1
    assert not messages(iface, Qgis.Critical)

    # the outputs of the run are written into the chosen folder; the report opens if written
    assert (tmp_path / "out" / "points.csv").is_file()
    report = tmp_path / "out" / "report.html"
    opened = []
    monkeypatch.setattr(sys.modules["aerotri.gui.runner"].QDesktopServices, "openUrl",
                        lambda url: opened.append(url.toLocalFile()) or True)
    assert dialog.report_button.isEnabled() == report.is_file()
    if report.is_file():
        qtbot.mouseClick(dialog.report_button, Qt.LeftButton)
        assert opened == [str(report)]


def test_method_override_bundle(plugin, iface, qtbot, sample_project, cli_bundle_points, tmp_path):
    clear_messages(iface)
    dialog = open_dialog(plugin)
    dialog.project_file.setFilePath(str(sample_project))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    dialog.method.setCurrentIndex(dialog.method.findData("bundle"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    points = QgsProject.instance().mapLayersByName("ground points")[0]
    assert "bundle" in points.abstract()
    approx_rows(layer_rows(points, "point"), cli_bundle_points)
    warnings = messages(iface, Qgis.Warning)  # at most one message, however many warnings
    assert len(warnings) <= 1


def test_the_output_folder_holds_one_solution(plugin, iface, qtbot, sample_project, tmp_path):
    """The dialog's outputs are committed by the core (results.output.commit_outputs): a strip run
    after a bundle run into the same folder removes the bundle's cameras.csv, keeps the user's own
    files, and the folder lists what report.json says the run wrote."""
    import json

    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    for method, cameras in (("bundle", True), ("strip", False)):
        clear_messages(iface)
        dialog = open_dialog(plugin)
        dialog.project_file.setFilePath(str(sample_project))
        dialog.output_dir.setFilePath(str(out))
        dialog.method.setCurrentIndex(dialog.method.findData(method))
        assert click_run(dialog, qtbot) is True, dialog.controller.last_error
        report = json.loads((out / "report.json").read_text())
        assert (out / "cameras.csv").is_file() is cameras, method
        names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
        assert names == sorted([*report["files"], "notes.txt"]), (method, names, report["files"])
    assert (out / "notes.txt").read_text() == "mine\n"
    assert not [p for p in out.iterdir() if p.name.startswith(".aerotri-plugin-")]  # the private folder is gone


def test_cancel_adds_nothing(plugin, iface, qtbot, sample_project, monkeypatch):
    """Cancel clicked while the task runs: the core stops at its next check, nothing is added.
    The worker waits at its first progress report until the click has been handled (the
    sample solves in well under a second, faster than a click could otherwise arrive)."""
    clear_messages(iface)
    dialog = open_dialog(plugin)
    dialog.project_file.setFilePath(str(sample_project))
    dialog.output_dir.setFilePath("")
    before = QgsProject.instance().count()
    task_class = sys.modules["aerotri.gui.task"].TriangulationTask
    clicked = threading.Event()
    report = task_class._progress

    def gated(self, fraction, message=None):
        report(self, fraction, message)
        clicked.wait(30)

    def click_cancel(_text):
        dialog.cancel_button.click()
        clicked.set()

    monkeypatch.setattr(task_class, "_progress", gated)
    dialog.controller.stageChanged.connect(click_cancel)
    assert click_run(dialog, qtbot) is False
    assert dialog.status.text() == "cancelled"
    assert QgsProject.instance().count() == before
    assert not QgsProject.instance().layerTreeRoot().children()
    assert any("cancelled" in m for m in messages(iface, Qgis.Info))
    assert not messages(iface, Qgis.Critical)


def core_message(project) -> str:
    """The core's own message for a bad project (source-tree core, in a subprocess)."""
    import subprocess

    from plugin_helpers import REPO, core_env

    code = ("import sys\nfrom aerotri_core import run, AerotriError\n"
            "try:\n    run(sys.argv[1])\nexcept AerotriError as e:\n    print(e, end='')\n")
    proc = subprocess.run([sys.executable, "-c", code, str(project)], cwd=REPO, env=core_env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout, proc.stderr
    return proc.stdout


@pytest.mark.parametrize("kind", ["missing_table", "not_toml", "no_file"])
def test_bad_project_gives_a_message_bar_error(plugin, iface, qtbot, bad_project, tmp_path, kind):
    clear_messages(iface)
    if kind == "not_toml":
        bad_project.write_text("this is [not toml\n", encoding="utf-8")
    elif kind == "no_file":
        bad_project = tmp_path / "nowhere" / "project.toml"
    dialog = open_dialog(plugin)
    dialog.project_file.setFilePath(str(bad_project))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    assert click_run(dialog, qtbot) is False
    critical = messages(iface, Qgis.Critical)
    assert critical == [f"aerotri:{core_message(bad_project)}"]
    assert not messages(iface, Qgis.Success)
    assert QgsProject.instance().count() == 0
    assert not QgsProject.instance().layerTreeRoot().children()
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
    assert dialog.status.text().find("failed") >= 0
    assert dialog.run_button.isEnabled()


def test_run_without_project_warns_in_the_dialog(plugin, iface, qtbot):
    dialog = open_dialog(plugin)
    dialog.mode_open.setChecked(True)
    dialog.project_file.setFilePath("")
    assert dialog.run() is False
    assert not dialog.controller.is_running()


def test_assemble_incomplete_form_says_what_is_missing(plugin, qtbot, tmp_path):
    dialog = open_dialog(plugin)
    dialog.mode_assemble.setChecked(True)
    form = dialog.assemble
    from_module = sys.modules["aerotri.gui.assemble_widget"]
    with pytest.raises(from_module.AssembleError, match="where to save"):
        form.save()
    form.save_path.setFilePath(str(tmp_path / "p.toml"))
    with pytest.raises(from_module.AssembleError, match="CRS"):
        form.save()
    assert dialog.run() is False
    assert not (tmp_path / "p.toml").exists()
