"""The comparator's Qt-free session (plugin/gui/comparator/session.py) with plain pytest: no QGIS,
no Qt — the project, the task tickets, re-flagging, the backups of every write, the residual rows."""

from __future__ import annotations

import csv
import math
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from aerotri_core.errors import InputError
from plugin.gui.comparator.session import Busy, ComparatorSession

REPO = Path(__file__).resolve().parents[2]


def test_it_imports_no_qt_and_no_qgis():
    code = ("import sys; import plugin.gui.comparator.session as s; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('qgis', 'PyQt5', 'PyQt6')))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                          env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin", "PROJ_DATA": "/usr/share/proj"})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def strip(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("session") / "strip"
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(out), "--photos", "3",
                           "--seed", "5", "--render", "--scan-resolution-um", "400"], cwd=REPO,
                          capture_output=True, text=True, timeout=600,
                          env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin", "PROJ_DATA": "/usr/share/proj"})
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture()
def project(strip, tmp_path) -> Path:
    shutil.copytree(strip, tmp_path / "p")
    return tmp_path / "p" / "project.toml"


def test_the_choices_are_the_cores():
    from aerotri_core.measure import FiducialRequest, TieRequest
    from aerotri_core.measure.record import POINT_TYPES
    from aerotri_core.measure.templates import STYLES

    s = ComparatorSession()
    assert s.choices["template_styles"] == STYLES
    assert s.choices["templates"] == (FiducialRequest("x").template, "learn", *STYLES) and \
        s.choices["templates"][0] is None  # the core's default first
    assert s.choices["point_types"] == POINT_TYPES[:4] == ("XYZ", "XY", "Z", "CHECK")
    assert s.choices["mark_size_mm"] == FiducialRequest("x").mark_size_mm == 2.0
    assert s.choices["threshold_um"] == FiducialRequest("x").threshold_um
    assert s.choices["per_model"] == TieRequest("x").per_model


def test_open_tables_and_control(project):
    s = ComparatorSession()
    s.open(project)
    assert s.photos == ["1001", "1002", "1003"] and s.project_path == str(project.resolve())
    with open(project.parent / "control.csv", newline="", encoding="utf-8") as f:
        control = {r["point"]: r for r in csv.DictReader(f)}
    assert set(s.control) == set(control)
    on_1001 = {p for p, _t, _xy in s.measured_control("1001")}
    with open(project.parent / "image_points.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert on_1001 == {r["point"] for r in rows if r["photo"] == "1001" and r["point"] in control}
    with pytest.raises(InputError):
        s.open(project.parent / "missing.toml")
    assert s.photos == ["1001", "1002", "1003"]  # still the open project


def test_a_task_belongs_to_the_project_it_was_started_for(project, tmp_path):
    """Issue 29: no other project while a task runs; a stale ticket's result is not applied."""
    s = ComparatorSession()
    s.open(project)
    ticket = s.begin("fiducials")
    assert s.busy
    with pytest.raises(Busy):
        s.open(project)
    with pytest.raises(Busy):
        s.begin("ties")
    request = s.fiducial_request("cross", 6.4)
    assert Path(request.project) == project.resolve() and request.write is False
    assert s.finish(ticket) and not s.busy
    # a ticket of an earlier opening (the same file opened again) is stale
    old = s.begin("ties")
    s.ticket = None  # (as if it had been dropped)
    s.open(project)
    assert not s.finish(old)


def _result(residuals_um):
    """A FiducialResult of photo 1001 with marks of the given residuals (µm)."""
    from aerotri_core.measure import FiducialResult, MarkResult, PhotoFiducials

    marks = [MarkResult(str(i + 1), 10.0 * i, 5.0, 0.9, np.array(r, float), False) for i, r in enumerate(residuals_um)]
    return FiducialResult([PhotoFiducials("1001", "90m", "marks", 400.0, marks, 1.0, None)], None, "numpy")


def _table_result(path, photo):
    """A FiducialResult of ``photo`` with the marks of a fiducial table (they fit the camera)."""
    import csv

    from aerotri_core.measure import FiducialResult, MarkResult, PhotoFiducials

    with open(path, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f) if r["photo"] == photo]
    marks = [MarkResult(r["mark"], float(r["x"]), float(r["y"]), 0.9, np.zeros(2), False) for r in rows]
    return FiducialResult([PhotoFiducials(photo, "0", "marks", 400.0, marks, 1.0, None)], None, "numpy")


def test_reflagging_at_another_threshold_and_the_clicked_template(project):
    s = ComparatorSession()
    s.open(project)
    s.fiducials_found(_result([(3, 4), (8, 8), (30, 0)]))  # |r| = 5, 11.3, 30 µm
    assert [m.flagged for m in s.fiducial_result.photos[0].marks] == [False, True, True]
    assert [f[1] for f in s.fiducial_result.flagged] == ["2", "3"]
    s.set_threshold(12.0)
    assert [m.flagged for m in s.fiducial_result.photos[0].marks] == [False, False, True]
    assert s.fiducial_result.flagged == [("1001", "3", 30.0)]
    # a click on a mark: the marks offered are the camera's; the request carries the click into the detection
    assert s.marks_of("1001") == ["1", "2", "3", "4", "5", "6", "7", "8"] and s.marks_of("nope") == []
    request = s.learn_request("1002", "5", 12.5, 30.25, None, 6.4)
    click = request["fiducials"].template_from
    assert (click.photo, click.mark, click.x_px, click.y_px) == ("1002", "5", 12.5, 30.25) == \
        (request["click"].photo, request["click"].mark, request["click"].x_px, request["click"].y_px)
    assert request["fiducials"].write is False and request["fiducials"].threshold_um == 12.0


def test_every_write_keeps_a_backup_and_failed_writes_leave_none(project):
    s = ComparatorSession()
    s.open(project)
    folder = project.parent
    old_fid = (folder / "fiducials.csv").read_text(encoding="utf-8")
    # marks that do not fit the camera's calibration: Accept applies run's interior gate, writes nothing
    s.fiducials_found(_result([(1, 1), (2, 2), (1, 0)]))
    with pytest.raises(InputError, match="interior_tolerance_um"):
        s.accept_fiducials()
    assert (folder / "fiducials.csv").read_text(encoding="utf-8") == old_fid and not list(folder.glob("*.bak*"))
    s.fiducials_found(_table_result(folder / "fiducials.csv", "1001"))  # the marks as measured: they fit
    written = s.accept_fiducials()  # photo 1001's rows replaced, the others' kept
    assert written.backups and written.backups[0].read_text(encoding="utf-8") == old_fid
    assert written.written == [folder / "fiducials.csv"]
    # a point saved: image points and control, both kept
    s.set_observation("P1", "1001", (100.0, 120.0))
    s.set_observation("P1", "1002", (300.0, 120.0))
    before = {n: (folder / n).read_text(encoding="utf-8") for n in ("image_points.csv", "control.csv")}
    w = s.save_point("P1", (500100.0, 4427500.0, 230.0), "CHECK")
    assert sorted(b.name.split(".bak")[0] for b in w.backups) == ["control.csv", "image_points.csv"]
    for b in w.backups:
        assert b.read_text(encoding="utf-8") == before[b.name.split(".bak")[0]]
    assert s.control["P1"]["type"] == "CHECK" and s.control_on_photos("P1") == ["1001", "1002"]
    # a refused write: the core's message, no new backup
    n = len(list(folder.glob("*.bak*")))
    with pytest.raises(InputError, match="not one of"):
        s.save_point("P1", (1.0, 2.0, 3.0), "TIE")
    assert len(list(folder.glob("*.bak*"))) == n


def test_observations_replace_predictions(project):
    s = ComparatorSession()
    s.open(project)
    result = SimpleNamespace(predictions=[
        SimpleNamespace(photo="1002", predicted_px=np.array([5.0, 6.0]), refined_px=np.array([5.5, 6.5])),
        SimpleNamespace(photo="1003", predicted_px=np.array([7.0, 8.0]), refined_px=None)])
    s.set_observation("X", "1001", (1.0, 2.0))
    matched = s.predicted("X", result)
    assert [p.photo for p in matched] == ["1002"]
    assert s.predictions["X"] == {"1002": (5.0, 6.0), "1003": (7.0, 8.0)}
    s.set_observation("X", "1002", (5.5, 6.5))
    assert s.predictions["X"] == {"1003": (7.0, 8.0)}  # no stale circle where the point is measured
    assert s.set_observation("X", "1002", None) == (5.5, 6.5)


def test_residual_rows_summary_and_a_fixed_exaggeration(project):
    from aerotri_core import run

    s = ComparatorSession()
    s.open(project)
    solution = run(project, method="bundle")
    s.solved(solution)
    assert len(s.residuals) == len(solution.image_residuals) > 0
    r = s.residuals[0]
    row = solution.image_residuals[0]
    assert (r.vx_px, r.vy_px) == (row["vx_meas"], row["vy_meas"])
    assert r.reprojected_px == pytest.approx((r.measured_px[0] - r.vx_px, r.measured_px[1] - r.vy_px))
    assert s.summary.method == "bundle" and s.summary.w_tests and math.isfinite(s.summary.sigma0)
    assert s.summary.check_n == solution.report["check_points"]["n"]
    biggest = max(x.v_px for x in s.residuals)
    k = s.exaggeration
    assert k * biggest <= 40.0 < 10 * k * biggest  # a 1-2-5 number, the largest ≤ 40 px long
    again = run(project, method="strip")
    s.solved(again)
    assert s.exaggeration == k  # chosen once for the project
    assert not s.summary.w_tests and all(math.isnan(x.w_max) for x in s.residuals)


def test_the_review_of_automatic_control(project):
    """Automatic control as measure control writes it (georef.tables.write_tables): read, accepted,
    rejected, moved — the tables say manual with the asked use, the list keeps the verdicts."""
    from aerotri_core.georef import AutoControlPoint, AutoObservation
    from aerotri_core.georef.tables import read_tables, write_tables

    def point(name, use, k):
        return AutoControlPoint(name, np.array([500100.0 + k, 4427700.0, 221.5]), np.array([0.3, 0.3, 1.0]), use,
                                "" if use else "RANSAC", {p: AutoObservation(p, (100.0 + k, 200.0 + k), True)
                                                          for p in ("1001", "1002")})

    write_tables(read_tables(project), [point("R1", True, 1), point("R2", True, 2), point("R3", False, 3),
                                        point("R4", True, 4)])
    s = ComparatorSession()
    s.open(project)
    s.auto_read(s.read_auto(s.project_path))
    assert [(r.point, r.state, r.reason, r.pending) for r in s.auto_rows()] == [
        ("R1", "in use", "", True), ("R2", "in use", "", True), ("R3", "rejected", "RANSAC", True),
        ("R4", "in use", "", True)]
    with pytest.raises(InputError, match="not automatic control"):
        s.decide_request(accept=["X9"])
    for accept, reject in ((["R1", "R3"], []), ([], ["R2"])):
        request = s.decide_request(accept, reject)
        written = s.decided(request, s.decide(request))
        assert written.backups and all(b.is_file() for b in written.backups)
    request = s.move_request("R4", "1002", (110.5, 207.25))
    s.decided(request, s.decide(request))
    with open(project.parent / "control.csv", newline="", encoding="utf-8") as f:
        control = {r["point"]: r for r in csv.DictReader(f)}
    with open(project.parent / "image_points.csv", newline="", encoding="utf-8") as f:
        images = {(r["photo"], r["point"]): r for r in csv.DictReader(f)}
    assert {p: (control[p]["source"], control[p]["use"]) for p in ("R1", "R2", "R3", "R4")} == {
        "R1": ("manual", "1"), "R2": ("manual", "0"), "R3": ("manual", "1"), "R4": ("manual", "1")}
    assert (images[("1002", "R4")]["x"], images[("1002", "R4")]["y"]) == ("110.5000", "207.2500")
    assert float(images[("1001", "R4")]["x"]) == pytest.approx(104.0)  # its other position where the core put it
    assert images[("1001", "R3")]["use"] == "1"  # the point the core had rejected: its rows on again
    assert s.auto_control == []
    assert [(r.point, r.state, r.pending, r.sigma_m) for r in s.auto_rows()] == [
        ("R1", "accepted", False, (0.3, 0.3, 1.0)), ("R3", "accepted", False, (0.3, 0.3, 1.0)),
        ("R2", "rejected by you", False, (0.3, 0.3, 1.0)), ("R4", "moved on 1002, accepted", False, (0.3, 0.3, 1.0))]
