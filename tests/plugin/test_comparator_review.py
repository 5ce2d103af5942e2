"""The comparator's panels for the core's newer steps, in real QGIS on the rendered strip
(3 film photos at 300 µm; scans 0°, 90° mirrored, 180°): the fiducial template learned from one
click on one mark (the marks it finds against the renderer's truth), and the review of automatic
control (accept, reject, move: the project's tables against what was asked)."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest
from plugin_helpers import floating_comparator, read_csv
from qgis.PyQt.QtCore import QItemSelectionModel
from test_comparator import SHOTS, wait_task

read = read_csv


@pytest.fixture()
def strip(rendered_strip, tmp_path) -> Path:
    copy = tmp_path / "strip"
    shutil.copytree(rendered_strip, copy)
    return copy


@pytest.fixture()
def dock(plugin, iface, qtbot):
    d = floating_comparator(plugin, iface, qtbot, 1400, 820)
    SHOTS.mkdir(exist_ok=True)
    return d


def test_the_fiducial_template_learned_from_one_click(dock, strip, qtbot):
    """No detection first: the person picks mark 5, clicks it a pixel off its centre on 1001; the
    core learns the corner marks' template there and finds all 24 marks within 0.3 px of the truth."""
    (strip / "fiducials.csv").unlink()  # nothing measured yet
    assert dock.open_project(str(strip / "project.toml"))
    dock.show_panel("fiducials")
    panel = dock.panel("fiducials")
    assert [panel.mark_combo.itemData(i) for i in range(panel.mark_combo.count())] == [str(i) for i in range(1, 9)]
    assert panel.template_combo.currentData() is None  # the core's default: the camera's marks, else learned
    panel.mark_combo.setCurrentIndex(panel.mark_combo.findData("5"))
    assert panel.reclick_button.isEnabled()
    panel.reclick_button.click()
    assert panel.reclick_mark == ("", "5")
    truth = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in read(strip / "truth_fiducials_px.csv")}
    tx, ty = truth[("1001", "5")]
    dock.views[0].clicked.emit("1001", tx + 0.8, ty - 0.7)
    assert dock.task is not None  # the learning and the detection are a task
    wait_task(qtbot, dock)
    learned = dock.session.clicked_template
    assert learned is not None, dock.status.text()
    assert learned.source == "click" and learned.photo == "1001" and "5" in learned.marks
    assert learned.score > 0.5  # it agrees with the other corner marks
    assert not panel.template_image.pixmap().isNull() and "learned from your click" in panel.template_text.text()
    result = dock.fiducial_result
    assert "click" in [t.source for t in result.templates]
    found = [(pf.photo, m.mark, m.x_px, m.y_px) for pf in result.photos for m in pf.marks]
    assert len(found) == 24 and dock.gallery.count() == 24
    errors = [float(np.hypot(x - truth[(p, k)][0], y - truth[(p, k)][1])) for p, k, x, y in found]
    assert max(errors) < 0.3, errors
    dock.grab().save(str(SHOTS / "comparator_learned_template.png"))
    # accept: the table written from the learned marks
    assert dock.accept_fiducials()
    rows = read(strip / "fiducials.csv")
    assert len(rows) == 24
    # a click on another photo than the selected crop's is refused, saying which one is wanted
    dock.gallery.setCurrentRow(0)
    photo, mark = dock.gallery.currentItem().text().split("/")
    panel.reclick_button.click()
    other = next(p for p in dock.photos if p != photo)
    dock.views[0].clicked.emit(other, 10.0, 10.0)
    assert dock.task is None and f"on photo {photo}" in dock.status.text(), dock.status.text()


def _make_automatic(folder: Path) -> dict[str, str]:
    """Four XYZ points of the strip as ``measure control`` writes them: source = auto (control and
    image rows), σ and use; the third rejected by the core with its reason. point → its role."""
    control = read(folder / "control.csv")
    images = read(folder / "image_points.csv")
    seen: dict[str, set] = {}
    for r in images:
        seen.setdefault(r["point"], set()).add(r["photo"])
    chosen = [r["point"] for r in control if r["type"] == "XYZ" and len(seen.get(r["point"], ())) >= 2][:4]
    assert len(chosen) == 4
    roles = dict(zip(chosen, ("accept", "reject", "overrule", "move")))
    columns = ["point", "E", "N", "H", "type", "sigma_E", "sigma_N", "sigma_H", "source", "use", "reason"]
    with open(folder / "control.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in control:
            if r["point"] in roles:
                core_rejected = roles[r["point"]] == "overrule"
                r.update(sigma_E="0.50", sigma_N="0.50", sigma_H="1.20", source="auto",
                         use="0" if core_rejected else "1",
                         reason="RANSAC: 4.2 m from the photo's similarity" if core_rejected else "")
            w.writerow(r)
    with open(folder / "image_points.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=["photo", "point", "x", "y", "source", "use"])
        w.writeheader()
        for r in images:
            if r["point"] in roles:
                r.update(source="auto", use="0" if roles[r["point"]] == "overrule" else "1")
            w.writerow(r)
    return roles


def _select(dock, point: str) -> None:
    table = dock.auto_table
    table.clearSelection()
    row = next(i for i in range(table.rowCount()) if table.item(i, 0).text() == point)
    table.selectionModel().select(table.model().index(row, 0),
                                  QItemSelectionModel.Select | QItemSelectionModel.Rows)


def test_the_review_of_automatic_control(dock, strip, qtbot):
    roles = _make_automatic(strip)
    by_role = {v: k for k, v in roles.items()}
    assert dock.open_project(str(strip / "project.toml"))
    dock.show_panel("auto_control")
    dock.auto_read_button.click()
    assert dock.task is not None
    wait_task(qtbot, dock)
    table = dock.auto_table
    assert sorted(table.item(i, 0).text() for i in range(table.rowCount())) == sorted(roles)
    states = {table.item(i, 0).text(): (table.item(i, 1).text(), table.item(i, 4).text())
              for i in range(table.rowCount())}
    assert states[by_role["overrule"]] == ("rejected", "RANSAC: 4.2 m from the photo's similarity")
    assert states[by_role["accept"]][0] == "in use"
    assert not dock.auto_accept_button.isEnabled()  # nothing selected
    before = {n: (strip / n).read_text(encoding="utf-8") for n in ("control.csv", "image_points.csv")}

    # accept one, reject another, accept the one the core had rejected: each a task, each written
    for role, button in (("accept", dock.auto_accept_button), ("reject", dock.auto_reject_button),
                         ("overrule", dock.auto_accept_button)):
        _select(dock, by_role[role])
        assert button.isEnabled()
        button.click()
        assert dock.task is not None
        wait_task(qtbot, dock)
        assert "Automatic control decided" in dock.status.text(), dock.status.text()
    control = {r["point"]: r for r in read(strip / "control.csv")}
    images = read(strip / "image_points.csv")
    for role, use in (("accept", "1"), ("reject", "0"), ("overrule", "1")):
        row = control[by_role[role]]
        assert (row["source"], row["use"]) == ("manual", use), (role, row)
        mine = [r for r in images if r["point"] == by_role[role]]
        assert mine and all(r["source"] == "manual" for r in mine)
        assert {r["use"] for r in mine} == {use}, (role, mine)  # the overruled point's rows are on again
    assert control[by_role["overrule"]]["reason"] == "" and control[by_role["reject"]]["reason"]
    # the first write kept both tables as they were
    backups = sorted(strip.glob("*.bak-*"))
    assert {b.name.split(".bak")[0] for b in backups} == {"control.csv", "image_points.csv"}
    assert any(b.read_text(encoding="utf-8") == before["control.csv"] for b in backups)

    # move: the person clicks the point 2.5 px away from where the core put it on its first photo
    point = by_role["move"]
    auto = next(p for p in dock.session.auto_control if p.point == point)
    photo = sorted(auto.observations)[0]
    x, y = auto.observations[photo].xy_px
    _select(dock, point)
    assert dock.auto_move_button.isEnabled()
    dock.auto_move_button.setChecked(True)
    dock.view_of(photo).clicked.emit(photo, x + 2.5, y)
    assert dock.task is not None
    wait_task(qtbot, dock)
    rows = {r["photo"]: r for r in read(strip / "image_points.csv") if r["point"] == point}
    assert float(rows[photo]["x"]) == pytest.approx(x + 2.5, abs=1e-3) and float(rows[photo]["y"]) == pytest.approx(y)
    assert all(r["source"] == "manual" for r in rows.values())
    others = [p for p in rows if p != photo]
    for p in others:  # its other positions stay where the core put them
        assert float(rows[p]["x"]) == pytest.approx(auto.observations[p].xy_px[0], abs=1e-3)
    crow = next(r for r in read(strip / "control.csv") if r["point"] == point)
    assert (crow["source"], crow["use"], crow["sigma_E"]) == ("manual", "1", "0.50")

    # nothing is automatic any more; the list keeps the four with this session's verdicts
    assert dock.session.auto_control == []
    states = {table.item(i, 0).text(): table.item(i, 1).text() for i in range(table.rowCount())}
    assert states == {by_role["accept"]: "accepted", by_role["reject"]: "rejected by you",
                      by_role["overrule"]: "accepted", point: f"moved on {photo}, accepted"}
    assert "4 decided by you" in dock.menu.labels["auto_control"].text()
    dock.grab().save(str(SHOTS / "comparator_auto_control.png"))
