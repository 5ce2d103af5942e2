"""Issue 27 in real QGIS (pytest-qt): the operator's desktop beyond defects 1, 3 and 6
(test_operator_defects.py) — the result file's CRS after *Solve again* (defect 2), styles of the
outputs and their own groups (4), the residual table (5), the forms (7), the minor defects (8),
one aerotri project per QGIS project, the comparator docked at 400 px, and a project assembled
from a folder of scans in the dialog."""

from __future__ import annotations

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import tomllib
from plugin_helpers import (
    REPO,
    click_run,
    click_solve_again,
    core_env,
    group_layers,
    open_comparator,
    open_dialog,
    project_name,
    read_csv,
)
from qgis.core import (
    Qgis,
    QgsApplication,
    QgsContrastEnhancement,
    QgsCoordinateReferenceSystem,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProject,
    QgsRasterLayer,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QSize, Qt, QThreadPool
from qgis.PyQt.QtWidgets import QMainWindow

SHOTS = Path("/tmp/aerotri_desktop_tests")
LOCAL_NAME = "aerotri LOCAL"
TASK_MS = 300_000


@pytest.fixture()
def sample_copy(sample_project, tmp_path) -> Path:
    shutil.copytree(sample_project.parent, tmp_path / "sample")
    return tmp_path / "sample" / sample_project.name


def _run_dialog(plugin, qtbot, project: Path, out: Path):
    dialog = open_dialog(plugin)
    dialog.mode_open.setChecked(True)
    dialog.project_file.setFilePath(str(project))
    dialog.output_dir.setFilePath(str(out))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    return dialog


def gpkg_srs(path: Path) -> dict[str, tuple[int, str]]:
    """table → (srs_id, name of its SRS) of every spatial table of a GeoPackage (GDAL only)."""
    from osgeo import ogr

    ds = ogr.Open(str(path))
    sql = ds.ExecuteSQL("SELECT table_name, srs_id FROM gpkg_geometry_columns")
    ids = {f.GetField(0): f.GetField(1) for f in sql}
    ds.ReleaseResultSet(sql)
    out = {}
    for table, srs_id in ids.items():
        srs = ds.GetLayerByName(table).GetSpatialRef()
        out[table] = (srs_id, srs.GetName() if srs is not None else "")
    return out


def _use_on_gui_thread(crs_text: str) -> None:
    """The project CRS used on the GUI thread as the desktop uses it (the status bar's CRS button,
    the projection widgets): built from its definition, its PROJ object taken on this thread."""
    from aerotri.qgis_io.layers import LOCAL_CRS_WKT

    crs = QgsCoordinateReferenceSystem.fromWkt(LOCAL_CRS_WKT) if crs_text == "LOCAL" else \
        QgsCoordinateReferenceSystem(crs_text)
    assert crs.toProj() or crs_text == "LOCAL"
    assert crs.toWkt(QgsCoordinateReferenceSystem.WKT2_2019)


def _draw(layers, crs: QgsCoordinateReferenceSystem) -> None:
    """What the map canvas does with the result layers (on the GUI thread and its render threads)."""
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(crs)
    extent = layers[0].extent()
    extent.scale(1.2)
    settings.setExtent(extent)
    settings.setOutputSize(QSize(300, 300))
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()


# --- defect 2: the result file's CRS -------------------------------------------------------------
@pytest.mark.parametrize("local", [False, True], ids=["projected", "LOCAL"])
def test_results_geopackage_carries_the_project_crs(plugin, qtbot, sample_copy, tmp_path, local):
    """Run, draw, the CRS used on the GUI thread, the run's worker thread retired, Solve again: every
    spatial table of the written GeoPackage carries the project's CRS (EPSG:32616; LOCAL: the
    engineering CRS "aerotri LOCAL"). The pool's threads are retired here at once, as the desktop's
    retire after 30 s idle. The cause of the srs_id 0 file: a CRS first built on a task's thread and
    taken on the GUI thread too; QGIS 3.22 destroys its PROJ object with the task's thread while its
    cache still hands the CRS out, with an empty WKT (plugin/qgis_io/crs.py). On main's code (the
    CRS built in the task) both cases wrote srs_id 0 in all four tables."""
    if local:
        sample_copy.write_text(sample_copy.read_text(encoding="utf-8").replace('crs = "EPSG:32616"', 'crs = "LOCAL"'),
                               encoding="utf-8")
    pool = QThreadPool.globalInstance()
    pool.waitForDone(30_000)  # no thread of an earlier test: the run's task gets a new one
    QgsCoordinateReferenceSystem.invalidateCache()  # as in a QGIS that has not built this CRS yet
    dialog = _run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    gpkg = sample_copy.with_suffix(".gpkg")
    first = gpkg_srs(gpkg)
    layers = [layer for layer in group_layers(project_name(sample_copy)).values() if layer.isSpatial()]
    crs = QgsCoordinateReferenceSystem("EPSG:32616") if not local else QgsCoordinateReferenceSystem()
    _draw(layers, crs)
    _use_on_gui_thread("LOCAL" if local else "EPSG:32616")
    assert pool.waitForDone(30_000)  # the run's worker thread retires (in the desktop: after 30 s idle)
    click_solve_again(dialog, qtbot)
    again = gpkg_srs(gpkg)
    assert set(again) == {"points", "photos", "footprints", "residual_vectors"}
    for srs in (first, again):
        for table, (srs_id, name) in srs.items():
            if local:
                assert srs_id not in (0, -1) and name == LOCAL_NAME, (table, srs_id, name)
            else:
                assert srs_id == 32616, (table, srs_id, name)
    # and QGIS reads them back in it: after reopening, every result layer is where it was drawn
    for layer in group_layers(project_name(sample_copy)).values():
        if layer.isSpatial():
            got = QgsVectorLayer(layer.source(), "x", "ogr").crs()
            assert got.description() == LOCAL_NAME if local else got.authid() == "EPSG:32616"


def test_a_result_file_without_the_project_crs_is_refused(plugin, tmp_path):
    """The gate itself: a GeoPackage whose table carries another CRS (or none) is not committed."""
    import aerotri.qgis_io.crs as crs_module
    from osgeo import ogr, osr

    path = tmp_path / "r.gpkg"
    ds = ogr.GetDriverByName("GPKG").CreateDataSource(str(path))
    ds.CreateLayer("points", None, ogr.wkbPoint)  # no SRS: GDAL writes srs_id 0
    utm = osr.SpatialReference()
    utm.ImportFromEPSG(32616)
    ds.CreateLayer("photos", utm, ogr.wkbPoint)
    ds = None
    expected = crs_module.expected_wkt(QgsCoordinateReferenceSystem("EPSG:32616"))
    problems = crs_module.crs_problems(str(path), expected)
    assert len(problems) == 1 and "points" in problems[0] and "srs_id 0" in problems[0]
    from aerotri.qgis_io.gpkg import GpkgError, stage_gpkg

    layer = QgsVectorLayer("Point", "p", "memory")  # a layer that lost its CRS
    with pytest.raises(GpkgError, match="would not carry the project CRS"):
        stage_gpkg([layer], tmp_path / "out" / "x.gpkg", QgsProject.instance().transformContext(),
                   crs=QgsCoordinateReferenceSystem("EPSG:4326").__class__())  # an invalid CRS expected: none
    assert not (tmp_path / "out" / "x.gpkg").exists()


# --- one aerotri project per QGIS project ----------------------------------------------------
def test_one_aerotri_project_per_qgis_project(plugin, iface, qtbot, rendered_strip, tmp_path):
    """Opened once in the dock: offered in the dialog and the Processing dialogs; saved with the
    QGIS project and back after reopening it."""
    strip = tmp_path / "strip"
    shutil.copytree(rendered_strip, strip)
    path = str((strip / "project.toml").resolve())
    assert open_comparator(plugin, iface).open_project(path)
    dialog = open_dialog(plugin)
    assert dialog.project_file.filePath() == path
    alg = QgsApplication.processingRegistry().createAlgorithmById("aerotri:orthorectify")
    assert alg.parameterDefinition("PROJECT").defaultValue() == path
    alg = QgsApplication.processingRegistry().createAlgorithmById("aerotri:measure_fiducials")
    assert alg.parameterDefinition("PROJECT").defaultValue() == path
    qgz = tmp_path / "session.qgz"
    assert QgsProject.instance().write(str(qgz))
    QgsProject.instance().clear()
    assert dialog.project_file.filePath() == ""  # the cleared QGIS project has none
    assert QgsProject.instance().read(str(qgz))
    assert dialog.project_file.filePath() == path
    assert plugin.comparator.project_path == path
    # a Processing run makes its project the QGIS project's: the sample solved by aerotri:triangulate
    import processing

    other = tmp_path / "sample"
    shutil.copytree(REPO / "resources" / "sample", other)
    out = tmp_path / "run"
    processing.run("aerotri:triangulate", {"PROJECT": str(other / "project.toml"),
                                           "OUTPUT_POINTS": "TEMPORARY_OUTPUT", "OUTPUT_FOLDER": str(out)})
    assert dialog.project_file.filePath() == str((other / "project.toml").resolve())
    alg = QgsApplication.processingRegistry().createAlgorithmById("aerotri:orthorectify")
    assert alg.parameterDefinition("SOLUTION").defaultValue() == str(out.resolve())


# --- the comparator docked at 400 px, and its solve panel (defects 5, 8) --------------------------
@pytest.fixture()
def docked(plugin, iface, qtbot):
    """The dock in a main window 1600 × 1000, docked at the right and 400 px wide, as beside a map."""
    dock = open_comparator(plugin, iface)
    window = QMainWindow()
    window.setCentralWidget(QVBoxLayoutWidget())
    window.addDockWidget(Qt.RightDockWidgetArea, dock)
    dock.setFloating(False)
    window.resize(1600, 1000)
    window.show()
    window.resizeDocks([dock], [400], Qt.Horizontal)
    qtbot.waitExposed(window)
    qtbot.wait(50)
    yield dock
    window.removeDockWidget(dock)
    dock.setParent(None)  # the plugin's, not the window's: the plugin's unload removes it
    window.close()


def QVBoxLayoutWidget():  # noqa: N802 - a stand-in for the map canvas
    from qgis.PyQt.QtWidgets import QLabel

    return QLabel("map")


def test_comparator_docked_at_400_px(docked, rendered_strip, tmp_path, qtbot):
    strip = tmp_path / "strip"
    shutil.copytree(rendered_strip, strip)
    dock = docked
    assert 380 <= dock.width() <= 420
    assert dock.open_project(str(strip / "project.toml"))
    qtbot.wait(50)
    v0, v1 = dock.views
    # stacked in one column, each as wide as the dock (not two ~70 px views side by side)
    assert v0.mapTo(dock, v0.rect().topLeft()).x() == v1.mapTo(dock, v1.rect().topLeft()).x()
    assert v1.mapTo(dock, v1.rect().topLeft()).y() > v0.mapTo(dock, v0.rect().bottomLeft()).y() - 5
    assert min(v0.width(), v1.width()) > 340 and min(v0.height(), v1.height()) > 150
    assert dock.magnifier.width() == 132
    # the task menu: every task's button whole (no "So…" tabs)
    for button in dock.menu.buttons.values():
        assert button.width() >= button.sizeHint().width() - 2, button.text()
    # a fitted view is fitted again after a resize and when the number of views changes
    zoom = v0.zoom()
    dock.n_views.setValue(3)
    qtbot.wait(50)
    assert len(dock.views) == 3 and all(v.fitted for v in dock.views)
    for v in dock.views:
        shown = v.mapToScene(v.viewport().rect()).boundingRect()
        assert shown.contains(v.scan_rect().adjusted(2, 2, -2, -2)), (shown, v.scan_rect())
    assert dock.views[0].zoom() < zoom  # three views share the height: each shows its scan smaller
    SHOTS.mkdir(exist_ok=True)
    dock.window().grab().save(str(SHOTS / "docked_400.png"))
    dock.n_views.setValue(2)


def _solve(dock, qtbot, method) -> None:
    panel = dock.panel("solution")
    panel.method_combo.setCurrentIndex(panel.method_combo.findData(method))
    dock.solve_button.click()
    qtbot.waitUntil(lambda: dock.task is None, timeout=TASK_MS)
    assert dock.solution is not None, dock.status.text()


def test_the_solve_panel_sorts_by_number_and_says_why_w_is_missing(docked, rendered_strip, tmp_path, qtbot):
    strip = tmp_path / "strip"
    shutil.copytree(rendered_strip, strip)
    dock = docked
    assert dock.open_project(str(strip / "project.toml"))
    _solve(dock, qtbot, "strip")
    panel = dock.panel("solution")
    table = panel.points_table
    # sorted by the residual, as numbers, largest on top
    values = [table.item(i, 2).value for i in range(table.rowCount())]
    assert values == sorted(values, reverse=True) and values[0] > values[-1]
    assert float(table.item(0, 2).text()) == pytest.approx(values[0], abs=5e-4)  # shown as it sorts
    table.sortItems(3, Qt.AscendingOrder)  # vx, negative numbers included
    vx = [table.item(i, 3).value for i in range(table.rowCount())]
    assert vx == sorted(vx) and vx[0] < 0 < vx[-1]
    assert {table.item(i, 5).text() for i in range(table.rowCount())} == {"–"}  # no w-tests: said, not "nan"
    assert "strip method computes no w-tests" in panel.summary_label.text()
    assert "σ0" in panel.summary_label.text() and "RMSE" in panel.summary_label.text()
    first = dock.session.exaggeration
    assert first is not None and panel.exaggeration.value() == first
    # the bundle, chosen in the dock: w-tests, σ0, check RMSE; the exaggeration stays
    _solve(dock, qtbot, "bundle")
    summary = dock.session.summary
    assert summary.method == "bundle" and summary.w_tests and summary.check_n > 0
    assert all(np.isfinite(summary.check_rmse_m))
    ws = [table.item(i, 5).text() for i in range(table.rowCount())]
    assert all(w != "–" for w in ws)
    assert dock.session.exaggeration == first and dock.views[0].vector_scale == first
    panel.exaggeration.setValue(500)
    assert dock.views[0].vector_scale == 500
    # every column of the table is on screen in the 400 px dock
    dock.show_panel("solution")
    qtbot.wait(50)
    header = table.horizontalHeader()
    assert header.sectionViewportPosition(6) + header.sectionSize(6) <= table.viewport().width() + 2
    for c in range(6):  # and wide enough for its numbers (not elided)
        assert table.sizeHintForColumn(c) <= header.sectionSize(c) + 2, (c, table.sizeHintForColumn(c))
    SHOTS.mkdir(exist_ok=True)
    dock.window().grab().save(str(SHOTS / "docked_400_solved.png"))


def test_flagged_marks_explained_and_threshold_editable(docked, rendered_strip, tmp_path, qtbot):
    strip = tmp_path / "strip"
    shutil.copytree(rendered_strip, strip)
    dock = docked
    assert dock.open_project(str(strip / "project.toml"))
    panel = dock.panel("fiducials")
    assert "warnings only" in panel.explain.text()
    assert panel.mark_size.value() == dock.session.choices["mark_size_mm"] == 2.0  # the core's default
    panel.mark_size.setValue(4.8)
    dock.detect_button.click()
    qtbot.waitUntil(lambda: dock.task is None, timeout=TASK_MS)
    result = dock.session.fiducial_result
    assert result is not None, dock.status.text()
    sizes = [float(np.hypot(*m.residual_um)) for p in result.photos for m in p.marks]
    flagged = sum(s > 10.0 for s in sizes)
    assert len(result.flagged) == flagged > 0
    red = [dock.gallery.item(i) for i in range(dock.gallery.count())
           if dock.gallery.item(i).foreground().color() == Qt.red]
    assert len(red) == flagged
    panel.threshold.setValue(max(sizes) + 1)  # every mark within the threshold: none red
    assert not dock.session.fiducial_result.flagged
    assert all(dock.gallery.item(i).foreground().color() != Qt.red for i in range(dock.gallery.count()))
    assert dock.accept_fiducials()
    rows = read_csv(strip / "fiducials.csv")
    assert {r["flagged"] for r in rows} == {"false"}  # the table carries the flags shown


def test_open_report_says_so_when_no_browser_starts(plugin, iface, qtbot, sample_copy, tmp_path, monkeypatch):
    dialog = _run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    runner = sys.modules["aerotri.gui.runner"]
    monkeypatch.setattr(runner.QDesktopServices, "openUrl", lambda url: False)
    for level in iface.messageBar().messages:
        iface.messageBar().messages[level].clear()
    assert dialog.report_button.isEnabled()
    qtbot.mouseClick(dialog.report_button, Qt.LeftButton)
    warnings = iface.messageBar().get_messages(Qgis.Warning)
    assert any("no browser" in m and str(tmp_path / "out" / "report.html") in m for m in warnings), warnings


# --- defect 7: the forms ----------------------------------------------------------------------------
def test_feature_forms_log_nothing_and_show_null_as_null(plugin, qtbot, sample_copy, tmp_path):
    from qgis.gui import QgsAttributeEditorContext, QgsAttributeForm
    from qgis.PyQt.QtWidgets import QComboBox, QWidget

    _run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    logged = []
    QgsApplication.messageLog().messageReceived.connect(lambda m, t, lv: logged.append(m))
    layers = group_layers(project_name(sample_copy))
    for name in ("ground points", "camera stations", "residual vectors", "image residuals"):
        layer = layers[name]
        form = QgsAttributeForm(layer, next(layer.getFeatures()), QgsAttributeEditorContext())
        form.show()
        qtbot.wait(50)
        form.close()
    assert not [m for m in logged if "Missing Relation" in m], logged[:3]
    vectors = layers["residual vectors"]
    ground = next(f for f in vectors.getFeatures() if f["kind"] == "ground")
    form = QgsAttributeForm(vectors, ground, QgsAttributeEditorContext())
    form.show()
    qtbot.wait(50)
    shown = [c.currentText() for w in form.findChildren(QWidget) if w.objectName() == "photo"
             for c in w.findChildren(QComboBox)]
    assert shown and "1001" not in shown, shown  # NULL is not shown as the first photo
    form.close()


# --- defects 4 and 8: the orthophotos' layers ----------------------------------------------------------
def test_orthophoto_outputs_styled_in_their_own_group(plugin, qtbot, rendered_strip, tmp_path):

    strip = tmp_path / "strip"
    shutil.copytree(rendered_strip, strip)
    run = strip / "run"
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(strip / "project.toml"), "--out",
                           str(run), "--quiet"], cwd=REPO, env=core_env(), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    project = QgsProject.instance()
    mine = QgsVectorLayer("Point?crs=EPSG:32616", "my survey", "memory")
    project.addMapLayer(mine)
    logged = []
    QgsApplication.messageLog().messageReceived.connect(lambda m, t, lv: logged.append(m))
    from processing.gui.Postprocessing import handleAlgorithmResults
    from qgis.core import QgsProcessingContext, QgsProcessingFeedback

    for attempt in range(2):  # running again replaces aerotri's outputs, nothing else
        context = QgsProcessingContext()
        context.setProject(project)
        feedback = QgsProcessingFeedback()
        alg = QgsApplication.processingRegistry().createAlgorithmById("aerotri:orthorectify")
        params = {"PROJECT": str(strip / "project.toml"), "SOLUTION": str(run), "GSD": 4.0, "PER_PHOTO": True,
                  "OUTPUT_FOLDER": str(tmp_path / f"ortho{attempt}")}
        result, ok = alg.run(params, context, feedback)
        assert ok, feedback.textLog()
        assert handleAlgorithmResults(alg, context, feedback, False, params)
    name = project_name(strip / "project.toml")
    groups = [g for g in project.layerTreeRoot().findGroups() if g.name() == f"{name}: orthophotos"]
    assert len(groups) == 1
    layers = {n.layer().name(): n.layer() for n in groups[0].findLayers()}
    assert sorted(layers) == ["ortho 1001", "ortho 1002", "ortho 1003", "orthophoto mosaic", "seamlines"]
    assert [n.layer().name() for n in groups[0].findLayers()][:2] == ["seamlines", "orthophoto mosaic"]
    assert project.mapLayer(mine.id()) is not None
    assert all(str(tmp_path / "ortho1") in layer.source() for layer in layers.values())
    seams = layers["seamlines"]
    symbol = seams.renderer().symbol()
    assert symbol.symbolLayer(0).brushStyle() == Qt.NoBrush  # outlines: the mosaic shows through
    mosaic = layers["orthophoto mosaic"]
    renderer = mosaic.renderer()
    assert renderer.type() == "singlebandgray" and renderer.alphaBand() == 2
    assert renderer.contrastEnhancement().contrastEnhancementAlgorithm() == QgsContrastEnhancement.NoEnhancement
    assert not [m for m in logged if "Cannot open" in m and "mosaic.tif" in m], logged


def test_dem_styles_from_the_scheme(plugin, rendered_strip):
    from aerotri.qgis_io.outputs import style_dem, style_hillshade

    dem = QgsRasterLayer(str(rendered_strip / "dem.tif"), "dem")
    assert style_dem(dem) and dem.renderer().type() == "singlebandpseudocolor"
    items = dem.renderer().shader().rasterShaderFunction().colorRampItemList()
    from aerotri.core import colours

    assert [i.color.name() for i in items] == [c.lower() for c in colours().DEM_RAMP]
    stats = dem.dataProvider().bandStatistics(1)
    assert items[0].value == pytest.approx(stats.minimumValue) and items[-1].value == pytest.approx(stats.maximumValue)
    shade = QgsRasterLayer(str(rendered_strip / "dem.tif"), "shade")
    assert style_hillshade(shade) and shade.renderer().type() == "hillshade"


# --- a project from a folder of scans, in the dialog ------------------------------------------------------
def test_assemble_a_project_from_a_folder_of_scans(plugin, qtbot, rendered_strip, tmp_path):
    """Scans only (no table), the certificate's fields and the flight index, typed into the
    dialog: the same project file as ``aerotri new``; then Measure opens it in the comparator."""
    work = tmp_path / "archive"
    shutil.copytree(rendered_strip / "scans", work / "scans")
    doc = tomllib.loads((rendered_strip / "project.toml").read_text(encoding="utf-8"))
    cam = doc["camera"]
    with open(work / "fiducials_mm.csv", "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows([["mark", "x_mm", "y_mm"], *[[k, *v] for k, v in cam["fiducials_mm"].items()]])
    with open(work / "distortion.csv", "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows([["radius_mm", "distortion_um"],
                                 *zip(cam["radial_distortion_radius_mm"], cam["radial_distortion_um"])])
    truth = read_csv(rendered_strip / "truth_photos.csv")
    with open(work / "index.csv", "w", newline="", encoding="utf-8") as f:
        csv.writer(f).writerows([["photo", "E", "N", "H"],
                                 *[[r["photo"], round(float(r["E"]), -1), round(float(r["N"]), -1), 1750]
                                   for r in truth]])
    dialog = open_dialog(plugin)
    dialog.mode_scans.setChecked(True)
    form = dialog.scans_form
    assert form.isVisible() and not dialog.assemble.isVisible()
    form.folder.setFilePath(str(work / "scans"))
    assert "3 scans: 1001, 1002, 1003" in form.found.text()
    form.focal.setValue(cam["focal_length_mm"])
    form.ppx.setValue(cam["principal_point_mm"][0])
    form.ppy.setValue(cam["principal_point_mm"][1])
    form.fiducials.setFilePath(str(work / "fiducials_mm.csv"))
    form.distortion.setFilePath(str(work / "distortion.csv"))
    form.index.setFilePath(str(work / "index.csv"))
    form.ground.setValue(220.0)
    form.crs.setCrs(QgsCoordinateReferenceSystem("EPSG:32616"))
    assert not dialog.run()  # a project of scans is measured first: Run says so
    path = dialog._save()
    assert path == str((work / "project.toml").resolve())
    made = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "new", str(tmp_path / "cli" / "project.toml"),
                           "--scans", str(work / "scans" / "*.tif"), "--crs", "EPSG:32616", "--focal-length-mm",
                           repr(cam["focal_length_mm"]), "--principal-point-mm",
                           ",".join(map(repr, cam["principal_point_mm"])), "--fiducials-mm",
                           str(work / "fiducials_mm.csv"), "--distortion", str(work / "distortion.csv"),
                           "--flight-index", str(work / "index.csv"), "--ground-height-m", "220", "--name", "archive"],
                          cwd=REPO, env=core_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    cli = tomllib.loads((tmp_path / "cli" / "project.toml").read_text(encoding="utf-8"))
    for section in ("camera", "strip", "measurements", "control"):
        assert made[section] == cli[section], section
    assert made["photos"]["images"] == "scans/{photo}.tif"
    assert (work / "photos.csv").read_text(encoding="utf-8") == (tmp_path / "cli" / "photos.csv").read_text(
        encoding="utf-8")
    opened = []
    dialog.measureRequested.connect(opened.append)
    dialog.mode_open.setChecked(True)
    assert dialog.project_file.filePath() == path and dialog.measure()
    assert opened == [path]
    assert plugin.comparator is not None and plugin.comparator.project_path == path
    assert plugin.comparator.photos == ["1001", "1002", "1003"]
