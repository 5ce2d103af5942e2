"""The dialog assembles the sample project from its parts (control from a point layer), saves it
as TOML and solves it: the result equals the command line's on the original project."""

from __future__ import annotations

import csv
import sys

import tomllib
from plugin_helpers import approx_rows, click_run, control_layer, group_layers, layer_rows, read_csv
from qgis.core import QgsCoordinateReferenceSystem, QgsProject
from qgis.PyQt.QtCore import Qt


def test_assemble_sample_with_layer_control(plugin, qtbot, sample_project, cli_points, tmp_path, screenshots):
    with open(sample_project, "rb") as fh:
        original = tomllib.load(fh)
    camera = original["camera"]
    sample_dir = sample_project.parent
    calibration = tmp_path / "fiducials_calibrated.csv"
    with open(calibration, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(["mark", "x_mm", "y_mm"])
        for mark, (x, y) in camera["fiducials_mm"].items():
            writer.writerow([mark, repr(x), repr(y)])
    layer = control_layer(sample_project, "EPSG:32616")
    QgsProject.instance().addMapLayer(layer)

    plugin.show_dialog()
    dialog = plugin.dialog
    dialog.mode_assemble.setChecked(True)
    dialog.method.setCurrentIndex(0)  # as in the project
    form = dialog.assemble
    form.name.setText(original["project"]["name"])
    form.crs.setCrs(QgsCoordinateReferenceSystem(original["project"]["crs"]))
    project_path = tmp_path / "assembled" / "project.toml"
    form.save_path.setFilePath(str(project_path))
    form.focal.setValue(camera["focal_length_mm"])
    form.ppx.setValue(camera["principal_point_mm"][0])
    form.ppy.setValue(camera["principal_point_mm"][1])
    form.kind.setCurrentIndex(form.kind.findData("film"))
    form.fiducials_mm.setFilePath(str(calibration))
    form.interior.setCurrentText(camera.get("interior_orientation", "affine"))
    form.radial_radius.setText(", ".join(repr(v) for v in camera["radial_distortion_radius_mm"]))
    form.radial_dr.setText(", ".join(repr(v) for v in camera["radial_distortion_um"]))
    form.decentering.setText(", ".join(repr(v) for v in camera["decentering_p"]))
    form.image_points.setFilePath(str(sample_dir / original["measurements"]["image_points"]))
    form.fiducial_marks.setFilePath(str(sample_dir / original["measurements"]["fiducial_marks"]))

    form.control_from_layer.setChecked(True)
    form.control_layer.setLayer(layer)
    assert form.field_combos["point"].currentField() == "id"  # guessed from the field names
    assert form.field_combos["height"].currentField() == "height"
    assert form.field_combos["type"].currentField() == "kind"
    assert form.field_combos["east"].currentField() == ""  # geometry X

    strips = form.strips
    qtbot.mouseClick(strips.buttons["Fill from image points"], Qt.LeftButton)
    assert [strips.photo_list.item(i).text() for i in range(strips.photo_list.count())] \
        == original["strip"]["photos"]
    strips.table.item(0, 1).setText(repr(original["strip"]["flying_height_m"]))
    strips.table.item(0, 2).setText(repr(original["strip"]["ground_height_m"]))
    qtbot.mouseClick(strips.buttons["Reverse"], Qt.LeftButton)
    qtbot.mouseClick(strips.buttons["Reverse"], Qt.LeftButton)
    form.sigma_image.setValue(original["weights"]["image_um"])
    form.sigma_xy.setValue(original["weights"]["control_xy_m"])
    form.sigma_h.setValue(original["weights"]["control_h_m"])

    for index, name in ((1, "camera"), (3, "control"), (4, "strips")):
        form.setCurrentIndex(index)
        qtbot.wait(50)
        dialog.grab().save(str(screenshots / f"dialog_assemble_{name}.png"))

    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    with open(project_path, "rb") as fh:
        written = tomllib.load(fh)
    assert written["control"]["file"] == "control.csv"
    assert (project_path.parent / "control.csv").is_file()
    assert len(read_csv(project_path.parent / "control.csv")) == len(read_csv(sample_dir / "control.csv"))
    for section in ("strip", "weights", "corrections"):
        for key, value in original[section].items():
            assert written[section][key] == value, (section, key)
    assert written["camera"]["fiducials_mm"] == camera["fiducials_mm"]
    assert dialog.project_file.filePath() == str(project_path)

    rows = layer_rows(group_layers(original["project"]["name"])["ground points"], "point")
    approx_rows(rows, cli_points)


def test_strips_editor(plugin, qtbot):
    plugin.show_dialog()
    plugin.dialog.mode_assemble.setChecked(True)
    plugin.dialog.assemble.setCurrentWidget(plugin.dialog.assemble.strips)
    strips = plugin.dialog.assemble.strips
    errors = sys.modules["aerotri.gui.strips_widget"]
    strips.set_photos(["3", "1", "2"])
    strips.photo_list.setCurrentRow(0)
    qtbot.mouseClick(strips.buttons["Down"], Qt.LeftButton)
    assert strips.strips()[0]["photos"] == ["1", "3", "2"]
    strips.add_strip("S2", 1600.0, 100.0, ["7", "8"])
    assert [s["name"] for s in strips.strips()] == ["S1", "S2"]
    strips.add_strip("S3", 1600.0, 100.0, ["8", "9"])
    try:
        strips.strips()
    except errors.StripsError as exc:
        assert "'8'" in str(exc) and "S2" in str(exc) and "S3" in str(exc)
    else:
        raise AssertionError("a photo in two strips must be refused")
