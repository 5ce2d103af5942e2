"""Issue 27's defects 1, 3 and 6 and issue 29's "another project opened while a task runs", as an
operator meets them in real QGIS (pytest-qt). Written before the fixes and run on the code of
``main`` first: each test failed there (the output is quoted in the branch's report).

1. Running again (Run or Solve again) must not remove a layer aerotri did not make — a DEM or a
   layer of the user's that QGIS put into the result group because a result layer was selected.
3. The comparator's Measure mode ends after one point is placed (unless locked): a second click
   on another view, to give it focus, must not move the matched position.
6. *Accept and write* of the fiducials keeps a backup of the table it replaces and says where.
(29.4) Opening another project while a task runs must not apply the task's result to the other
   project (on ``main`` this indexed the new project's scans with the old task's photos).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from plugin_helpers import (
    click_run,
    click_solve_again,
    floating_comparator,
    group_layers,
    open_dialog,
    project_name,
    read_csv,
    set_point_type,
)
from qgis.core import QgsProject, QgsRasterLayer, QgsVectorLayer

MARK_MM = 4.8  # the renderer's mark at 300 µm (16 px)
TASK_MS = 300_000


def _set_number(widget, value: float) -> None:
    """A number into a line edit or a spin box (the dock's mark size was a QLineEdit on main)."""
    if hasattr(widget, "setValue"):
        widget.setValue(value)
    else:
        widget.setText(str(value))


def _user_raster(path: Path) -> Path:
    """A small GeoTIFF in the sample's CRS, as a DEM a user would load."""
    from osgeo import gdal, osr

    ds = gdal.GetDriverByName("GTiff").Create(str(path), 8, 8, 1, gdal.GDT_Float32)
    ds.SetGeoTransform((500000.0, 100.0, 0.0, 4_500_000.0, 0.0, -100.0))
    srs = osr.SpatialReference()
    srs.ImportFromEPSG(32616)
    ds.SetProjection(srs.ExportToWkt())
    ds.GetRasterBand(1).Fill(250.0)
    ds = None
    return path


@pytest.fixture()
def sample_copy(sample_project, tmp_path) -> Path:
    shutil.copytree(sample_project.parent, tmp_path / "sample")
    return tmp_path / "sample" / sample_project.name


# --- defect 1 ----------------------------------------------------------------------------------
def test_running_again_keeps_the_layers_the_user_added(plugin, qtbot, sample_copy, tmp_path):
    dialog = open_dialog(plugin)
    dialog.mode_open.setChecked(True)
    dialog.project_file.setFilePath(str(sample_copy))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    project = QgsProject.instance()
    name = project_name(sample_copy)
    group = project.layerTreeRoot().findGroup(name)
    # what QGIS does with a "ground points" selected in the Layers panel: the new layers go into its group
    dem = QgsRasterLayer(str(_user_raster(tmp_path / "dem.tif")), "dem")
    mine = QgsVectorLayer("Point?crs=EPSG:32616&field=id:string", "my survey", "memory")
    outside = QgsVectorLayer("Point?crs=EPSG:32616", "roads", "memory")
    assert dem.isValid() and mine.isValid() and outside.isValid()
    for layer in (dem, mine):
        project.addMapLayer(layer, False)
        group.insertLayer(1, layer)
    project.addMapLayer(outside)
    users = [dem.id(), mine.id(), outside.id()]

    # Solve again (after a type change, as in the defect's report), then Run
    set_point_type(group_layers(name)["ground points"], "12", "XYZ")
    click_solve_again(dialog, qtbot)
    assert [project.mapLayer(i) is not None for i in users] == [True, True, True]
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    assert [project.mapLayer(i) is not None for i in users] == [True, True, True]
    group = project.layerTreeRoot().findGroup(name)
    assert {dem.id(), mine.id()} <= {node.layerId() for node in group.findLayers()}  # where the user put them
    assert project.layerTreeRoot().findLayer(outside.id()).parent() == project.layerTreeRoot()
    # the result layers were replaced, not doubled
    names = [node.layer().name() for node in group.findLayers()]
    assert names.count("ground points") == 1 and names.count("image residuals") == 1


# --- the comparator ----------------------------------------------------------------------------
@pytest.fixture()
def strip(rendered_strip, tmp_path) -> Path:
    copy = tmp_path / "strip"
    shutil.copytree(rendered_strip, copy)
    return copy / "project.toml"


@pytest.fixture()
def dock(plugin, iface, qtbot):
    return floating_comparator(plugin, iface, qtbot, 1200, 800)


def _wait(qtbot, dock) -> None:
    qtbot.waitUntil(lambda: dock.task is None, timeout=TASK_MS)


def _status(dock) -> str:
    return dock.status.text()


def test_measure_mode_ends_after_one_point(dock, strip, qtbot):
    """Defect 3: after a point is measured a click in another view gives it focus and nothing else."""
    assert dock.open_project(str(strip))
    truth = {(r["photo"], r["point"]): (float(r["x"]), float(r["y"]))
             for r in read_csv(strip.parent / "truth_image_points_px.csv")}
    point = next(p for (ph, p) in truth if ph == "1001" and ("1002", p) in truth)
    dock.point_edit.setText(point)
    dock.measure_button.click()  # the person presses Measure …
    assert dock.measure_button.isChecked()
    dock.views[0].clicked.emit("1001", *truth[("1001", point)])  # … clicks the point on 1001
    _wait(qtbot, dock)
    matched = dock.observations[point].get("1002")
    assert matched is not None, _status(dock)
    assert np.hypot(*(np.subtract(matched, truth[("1002", point)]))) < 1.0
    assert not dock.measure_button.isChecked(), "the Measure button stays pressed after the point was placed"
    x, y = truth[("1002", point)]
    dock.views[1].clicked.emit("1002", x + 3.5, y)  # a click to give the other view focus
    assert dock.observations[point]["1002"] == matched, "a focus click moved the matched position"


def test_accepting_fiducials_keeps_a_backup_and_says_where(dock, strip, qtbot):
    """Defect 6: *Accept and write* replaced fiducials.csv with no backup and no word."""
    table = strip.parent / "fiducials.csv"
    old = table.read_text(encoding="utf-8")
    assert dock.open_project(str(strip))
    _set_number(dock.mark_size, MARK_MM)
    dock.detect_button.click()
    _wait(qtbot, dock)
    assert dock.fiducial_result is not None, _status(dock)
    assert dock.accept_fiducials(), _status(dock)
    backups = sorted(table.parent.glob("fiducials.csv.bak*"))
    assert len(backups) == 1, "no backup of the fiducial table it replaced"
    assert backups[0].read_text(encoding="utf-8") == old
    assert str(backups[0]) in _status(dock) or backups[0].name in _status(dock)
    assert len(read_csv(table)) == 24


def test_opening_another_project_while_a_task_runs(dock, strip, tmp_path, qtbot):
    """Issue 29 item 4: *Open project* stayed enabled while a task ran; the other project (here
    the same scans, two photos) then received the task's result for photos it does not have."""
    other = tmp_path / "other"
    shutil.copytree(strip.parent, other)
    text = (other / "project.toml").read_text(encoding="utf-8")
    start = text.index("photos = [", text.index("[strip]"))
    end = text.index("]", start)
    (other / "project.toml").write_text(text[:start] + 'photos = ["1001", "1002"' + text[end:], encoding="utf-8")
    assert dock.open_project(str(strip))
    _set_number(dock.mark_size, MARK_MM)
    dock.detect_button.click()
    assert dock.task is not None
    open_enabled = dock.open_action.isEnabled()
    opened = dock.open_project(str(other / "project.toml"))  # what the enabled action let a person do
    _wait(qtbot, dock)
    qtbot.wait(50)
    if opened:  # then the task's result must not be applied to the other project
        assert dock.fiducial_result is None
    else:
        assert Path(dock.project_path) == strip and dock.fiducial_result is not None, _status(dock)
        assert dock.gallery.count() == 24
    assert not open_enabled, "Open project is enabled while a task runs"
