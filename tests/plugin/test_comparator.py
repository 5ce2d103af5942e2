"""The comparator dock in real QGIS, driven with pytest-qt through a person's session on a small
rendered strip (3 film photos at 300 µm; scans 0°, 90° mirrored, 180°): open, zoom, magnifier,
detect fiducials, accept, match tie points, measure one control point on two photos (clicked on
one, predicted and refined on the other), its ground coordinates from a point layer and its
height from the DEM, written into the project — every position against the renderer's truth.
Screenshots go to /tmp/aerotri_comparator/."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
from plugin_helpers import floating_comparator, read_csv
from qgis.core import QgsFeature, QgsGeometry, QgsPointXY, QgsProject, QgsRasterLayer, QgsVectorLayer

SHOTS = Path("/tmp/aerotri_comparator")
MARK_MM = 4.8  # the renderer's mark at 300 µm: 16 px
TASK_MS = 300_000


def mark_errors(rows, truth) -> list[float]:
    return [float(np.hypot(float(r["x"]) - truth[(r["photo"], r["mark"])][0],
                           float(r["y"]) - truth[(r["photo"], r["mark"])][1])) for r in rows]


read = read_csv


@pytest.fixture(scope="module")
def rendered(rendered_strip) -> Path:
    return rendered_strip  # copied by ``project`` before anything writes into it


@pytest.fixture()
def project(rendered, tmp_path) -> tuple[Path, str]:
    """A copy of the strip whose first XYZ point seen on 1001 and 1002 is unmeasured (no image
    rows, no control row): the person measures it."""
    copy = tmp_path / "strip"
    shutil.copytree(rendered, copy)
    truth = read(copy / "truth_image_points_px.csv")
    seen = {(r["photo"], r["point"]) for r in truth}
    point = next(r["point"] for r in read(copy / "control.csv")
                 if r["type"] == "XYZ" and ("1001", r["point"]) in seen and ("1002", r["point"]) in seen)
    rows = read(copy / "image_points.csv")
    with open(copy / "image_points.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(r for r in rows if r["point"] != point)
    rows = read(copy / "control.csv")
    with open(copy / "control.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(r for r in rows if r["point"] != point)
    return copy / "project.toml", point


@pytest.fixture()
def dock(plugin, iface, qtbot):
    d = floating_comparator(plugin, iface, qtbot, 1400, 820)
    SHOTS.mkdir(exist_ok=True)
    return d


def wait_task(qtbot, dock):
    qtbot.waitUntil(lambda: dock.task is None, timeout=TASK_MS)


def test_open_zoom_magnifier(dock, project, qtbot):
    path, _point = project
    assert dock.open_project(str(path))
    assert [v.photo for v in dock.views] == ["1001", "1002"]
    v0, v1 = dock.views
    assert (v0.source.width, v0.source.height) == (v1.source.width, v1.source.height) == (800, 800)
    qtbot.wait(100)
    v0.set_zoom(3.0)  # linked: the other view follows
    assert v0.zoom() == pytest.approx(3.0) and v1.zoom() == pytest.approx(3.0)
    # at 3 screen px per scan px the tiles come from full resolution; zoomed out, from an overview
    v0.viewport().repaint()
    assert v0.source.level_for(1 / v0.zoom()) == 0 and v0.tiles_drawn > 0
    v0.set_zoom(0.01)  # clamped to half the fitting zoom
    assert v0.zoom() < 0.5 and v0.source.level_for(1 / v0.zoom()) > 0
    dock.fit_all()
    dock.n_views.setValue(3)
    assert [v.photo for v in dock.views] == ["1001", "1002", "1003"]
    # the magnifier shows the full-resolution pixels around the cursor
    truth = read(path.parent / "truth_fiducials_px.csv")[0]
    dock._hovered(truth["photo"], float(truth["x"]), float(truth["y"]))
    assert dock.magnifier.image.width() == 33
    dock.grab().save(str(SHOTS / "comparator_open.png"))


def test_a_persons_session(dock, project, qtbot):
    path, point = project
    folder = path.parent
    assert dock.open_project(str(path))

    # fiducials: detect (a task), the crops in the gallery, accept → the table
    dock.mark_size.setValue(MARK_MM)
    dock.detect_button.click()
    assert dock.task is not None and dock.cancel_button.isEnabled()
    wait_task(qtbot, dock)
    assert dock.fiducial_result is not None, dock.status.text()
    assert dock.gallery.count() == 24
    truth = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in read(folder / "truth_fiducials_px.csv")}
    dock.grab().save(str(SHOTS / "comparator_fiducials.png"))
    (folder / "fiducials.csv").unlink()
    assert dock.accept_fiducials()
    written = read(folder / "fiducials.csv")
    assert len(written) == 24
    assert max(mark_errors(written, truth)) < 0.3

    # a re-click: the person clicks a mark (1 px off its centre); its template finds the marks again
    dock.gallery.setCurrentRow(0)
    photo, mark = dock.gallery.currentItem().text().split("/")
    dock.reclick_button.click()
    assert dock.reclick_mark == (photo, mark)
    tx, ty = truth[(photo, mark)]
    dock.views[0].clicked.emit(photo, tx + 0.7, ty - 0.6)
    wait_task(qtbot, dock)
    assert dock.gallery.count() == 24, dock.status.text()
    again = [{"photo": pf.photo, "mark": m.mark, "x": m.x_px, "y": m.y_px}
             for pf in dock.fiducial_result.photos for m in pf.marks]
    assert max(mark_errors(again, truth)) < 0.3

    # Cancel: the tie matching stopped at once, the image-point table untouched (and no backup left)
    before = (folder / "image_points.csv").read_bytes()
    dock.match_button.click()
    dock.cancel_button.click()
    wait_task(qtbot, dock)
    assert "cancelled" in dock.status.text()
    assert (folder / "image_points.csv").read_bytes() == before
    assert not list(folder.glob("image_points.csv.bak*"))

    # tie points: matched (a task), added to the image-point table with source = auto
    dock.match_button.click()
    wait_task(qtbot, dock)
    rows = read(folder / "image_points.csv")
    auto = [r for r in rows if r.get("source") == "auto"]
    assert len({r["point"] for r in auto}) >= 6, dock.status.text()
    assert not any(r["point"] == point for r in rows)
    backups = list(folder.glob("image_points.csv.bak*"))  # the table it replaced, named in the status
    assert len(backups) == 1 and backups[0].read_bytes() == before and str(backups[0]) in dock.status.text()

    # the control point: clicked on 1001 at its true position, predicted and refined on 1002
    tpx = {(r["photo"], r["point"]): np.array([float(r["x"]), float(r["y"])])
           for r in read(folder / "truth_image_points_px.csv")}
    dock.point_edit.setText(point)
    dock.measure_button.setChecked(True)
    click = tpx[("1001", point)]
    dock.views[0].clicked.emit("1001", float(click[0]), float(click[1]))
    assert dock.task is not None  # the prediction is a task (it ran on the GUI thread before)
    wait_task(qtbot, dock)
    obs = dock.observations[point]
    assert set(obs) >= {"1001", "1002"}, dock.status.text()
    assert np.hypot(*(np.array(obs["1002"]) - tpx[("1002", point)])) < 0.5
    dock.go_to_point(point, zoom=4.0)
    qtbot.wait(50)
    dock.grab().save(str(SHOTS / "comparator_control.png"))
    # undo removes the whole measurement (click and match), redo brings it back
    dock.undo_stack.undo()
    assert not dock.observations[point]
    dock.undo_stack.redo()
    assert np.hypot(*(np.array(dock.observations[point]["1002"]) - tpx[("1002", point)])) < 0.5

    # ground coordinates from a point layer, the height from the DEM, then typed at full precision
    ctrl = next(r for r in read(folder / "truth_points.csv") if r["point"] == point)
    e, n, h = float(ctrl["E"]), float(ctrl["N"]), float(ctrl["H"])
    layer = QgsVectorLayer("Point?crs=EPSG:32616&field=name:string(20)", "control points", "memory")
    f = QgsFeature(layer.fields())
    f.setAttribute("name", point)
    f.setGeometry(QgsGeometry.fromPointXY(QgsPointXY(e, n)))
    layer.dataProvider().addFeatures([f])
    dem = QgsRasterLayer(str(folder / "dem.tif"), "dem")
    assert dem.isValid()
    QgsProject.instance().addMapLayers([layer, dem])
    dock.layer_combo.setLayer(layer)
    dock.field_combo.setField("name")
    assert dock.ground_from_layer(), dock.status.text()
    assert float(dock.e_edit.text()) == e and float(dock.n_edit.text()) == n
    dock.dem_combo.setLayer(dem)
    assert dock.height_from_dem(), dock.status.text()
    assert abs(float(dock.h_edit.text()) - h) < 1.0  # QGIS samples the DEM cell, the renderer bilinearly
    dock.h_edit.setText(repr(h))
    assert dock.save_point(), dock.status.text()
    rows = read(folder / "image_points.csv")
    mine = {r["photo"]: r for r in rows if r["point"] == point}
    assert set(mine) >= {"1001", "1002"} and all(r["source"] == "manual" for r in mine.values())
    assert len([r for r in rows if r.get("source") == "auto"]) == len(auto)  # the ties kept
    crow = next(r for r in read(folder / "control.csv") if r["point"] == point)
    assert (float(crow["E"]), float(crow["N"]), float(crow["H"]), crow["type"]) == (e, n, h, "XYZ")

    # solve (the core's run, as a task); every observation drawn with its residual vector
    dock.solve_button.click()
    wait_task(qtbot, dock)
    assert dock.solution is not None, dock.status.text()
    res = dock.solution.image_residuals
    assert dock.points_table.rowCount() == len(res) > 0
    mine = [r for r in res if str(r["point"]) == point]
    assert {str(r["photo"]) for r in mine} >= {"1001", "1002"}
    for photo in ("1001", "1002"):
        drawn = [m for m in dock.residual_markers[photo] if m.label == point]
        assert len(drawn) == 1 and drawn[0].vector is not None
        assert np.hypot(*drawn[0].vector) < 0.5  # the click and the match were at the truth
    n_vectors = sum(1 for ms in dock.residual_markers.values() for m in ms if m.vector is not None)
    assert n_vectors == len(res)
    # after the solve a click is predicted from the orientation (ray cut with the DEM)
    assert dock.solved_block is not None  # the solve in memory (the core's RunFolder): no temporary folder
    dock.undo_stack.undo()
    assert not dock.observations[point]
    assert dock.status.text().startswith("Undone: measure")  # the status follows an undo
    dock.measure_button.click()
    dock.views[0].clicked.emit("1001", float(click[0]), float(click[1]))
    wait_task(qtbot, dock)
    assert "orientation" in dock.status.text(), dock.status.text()
    assert np.hypot(*(np.array(dock.observations[point]["1002"]) - tpx[("1002", point)])) < 0.5
    predicted = next(p.predicted_px for p in dock.session.last_prediction.predictions if p.photo == "1002")
    assert np.hypot(*(np.array(predicted) - tpx[("1002", point)])) < 3.0  # the orientation's prediction itself
    assert "1002" not in dock.predictions.get(point, {})  # matched there: no stale yellow circle left
    dock.fit_all()
    dock._hovered("1002", *map(float, tpx[("1002", point)]))  # the magnifier on the control point
    qtbot.wait(50)
    dock.grab().save(str(SHOTS / "comparator_residuals.png"))
    v = dock.view_of("1002")
    v.set_zoom(6.0, emit=False)
    v.centre_on(*map(float, tpx[("1002", point)]))
    qtbot.wait(50)
    v.grab().save(str(SHOTS / "comparator_residuals_zoom.png"))


def test_flagged_observations_drawn_red(dock, project):
    """A solution whose one observation the bundle flagged: that one is drawn as "flagged" (red)
    with its vector from the measured position to the reprojected one, the others not."""
    from types import SimpleNamespace

    path, _point = project
    assert dock.open_project(str(path))
    rows = [r for r in read(path.parent / "image_points.csv") if r["photo"] == "1001"][:3]

    def res(r, vx, blunder):
        return {"photo": r["photo"], "point": r["point"], "vx_meas": vx, "vy_meas": -vx / 2, "w_x": vx * 10,
                "w_y": 0.5, "blunder": blunder}

    solution = SimpleNamespace(image_residuals=[res(rows[0], 0.1, False), res(rows[1], 4.0, True),
                                                res(rows[2], -0.2, False)], method="bundle", report={})
    dock.show_solution(solution)
    drawn = {m.label: m for m in dock.residual_markers["1001"] if m.vector is not None}
    assert [drawn[r["point"]].kind for r in rows] == ["measured", "flagged", "measured"]
    m = drawn[rows[1]["point"]]
    reproj = next(x for x in dock.residual_markers["1001"] if x.kind == "reprojected" and
                  (x.x, x.y) == (float(rows[1]["x"]) - 4.0, float(rows[1]["y"]) + 2.0))
    assert (m.x + m.vector[0], m.y + m.vector[1]) == pytest.approx((reproj.x, reproj.y))
    flagged_rows = [i for i in range(dock.points_table.rowCount()) if dock.points_table.item(i, 6).text()]
    assert [dock.points_table.item(i, 1).text() for i in flagged_rows] == [rows[1]["point"]]
