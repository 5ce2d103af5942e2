"""Issue 13 in real QGIS 3.22: results a QGIS user keeps (a GeoPackage with styles, a saved
project reopened in a fresh QGIS), edits and solves again, reads on the map (residual vectors,
relations, summary), LOCAL results, and the defects of the issue, each with a test."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest
from plugin_helpers import (
    LAYER_NAMES,
    REPO,
    RUN_TIMEOUT_MS,
    click_run,
    click_solve_again,
    core_env,
    group_layers,
    open_dialog,
    project_name,
    read_csv,
    set_point_type,
)
from qgis.core import (
    Qgis,
    QgsApplication,
    QgsCoordinateTransform,
    QgsLayerTreeGroup,
    QgsMapRendererParallelJob,
    QgsMapSettings,
    QgsProject,
    QgsRectangle,
    QgsVectorLayer,
)
from qgis.PyQt.QtCore import QSize
from qgis.PyQt.QtGui import QColor
from test_dialog import clear_messages, messages

SHOTS = Path("/tmp/r13_shots")


def natural(text: str) -> list:
    import re

    return [(0, int(t), t) if t.isdigit() else (1, 0, t) for t in re.split(r"(\d+)", text) if t]


def layer_summary(layers) -> dict:
    out = {}
    for layer in layers:
        renderer = layer.renderer()
        cats = [(c.value(), c.symbol().color().name()) for c in renderer.categories()] \
            if renderer is not None and renderer.type() == "categorizedSymbol" else []
        out[layer.name()] = {"count": layer.featureCount(), "renderer": renderer.type() if renderer else None,
                             "categories": cats, "provider": layer.providerType(),
                             "table": layer.customProperty("aerotri/table")}
    return out


@pytest.fixture()
def sample_copy(sample_project, tmp_path) -> Path:
    shutil.copytree(sample_project.parent, tmp_path / "sample")
    return tmp_path / "sample" / sample_project.name


def run_dialog(plugin, qtbot, project: Path, out: Path, method=None, gpkg=None):
    dialog = open_dialog(plugin)
    dialog.mode_open.setChecked(True)
    dialog.project_file.setFilePath(str(project))
    dialog.output_dir.setFilePath(str(out))
    dialog.gpkg_file.setFilePath(str(gpkg) if gpkg else "")
    dialog.method.setCurrentIndex(dialog.method.findData(method))
    return dialog, click_run(dialog, qtbot)


# --- 1. persistent results ---------------------------------------------------------------------
REOPEN = textwrap.dedent("""
    import json, sys
    from qgis.core import QgsApplication, QgsProject
    app = QgsApplication([], False)
    app.initQgis()
    project = QgsProject.instance()
    assert project.read(sys.argv[1]), "cannot read the project"
    layers = [node.layer() for node in project.layerTreeRoot().findLayers()]
    out = {}
    for layer in layers:
        r = layer.renderer()
        cats = [(c.value(), c.symbol().color().name()) for c in r.categories()] \\
            if r is not None and r.type() == "categorizedSymbol" else []
        out[layer.name()] = {"count": layer.featureCount(), "renderer": r.type() if r else None, "categories": cats,
                             "provider": layer.providerType(), "table": layer.customProperty("aerotri/table"),
                             "valid": layer.isValid()}
    print(json.dumps({"layers": out, "relations": sorted(r.name() for r in
                                                        project.relationManager().relations().values())}))
""")


def test_results_persist_in_a_geopackage_and_a_reopened_project(plugin, iface, qtbot, sample_copy, tmp_path):
    clear_messages(iface)
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok, dialog.controller.last_error
    gpkg = sample_copy.with_suffix(".gpkg")  # beside the project, named after it
    assert gpkg.is_file() and dialog.controller.last_gpkg == str(gpkg)
    layers = group_layers(project_name(sample_copy))
    assert list(layers) == LAYER_NAMES
    for layer in layers.values():
        assert layer.providerType() == "ogr" and layer.source().startswith(str(gpkg)), layer.source()
    # every style is the layer's default in layer_styles
    styles = QgsVectorLayer(f"{gpkg}|layername=layer_styles", "s", "ogr")
    styled = {f["f_table_name"] for f in styles.getFeatures() if f["useAsDefault"]}
    assert styled == {"points", "photos", "footprints", "residual_vectors"}
    here = layer_summary(layers.values())
    assert here["ground points"]["renderer"] == "categorizedSymbol"
    assert here["residual vectors"]["renderer"] == "RuleRenderer"

    qgz = tmp_path / "saved.qgz"
    assert QgsProject.instance().write(str(qgz))
    proc = subprocess.run([sys.executable, "-c", REOPEN, str(qgz)], env=core_env(), capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    there = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, values in here.items():
        got = there["layers"][name]
        assert got["valid"] and got["count"] == values["count"] > 0, name
        assert got["renderer"] == values["renderer"] and got["categories"] == [list(c) for c in values["categories"]]
        assert got["table"] == values["table"]
    assert there["relations"] == sorted(r.name() for r in QgsProject.instance().relationManager().relations().values())
    assert len(there["relations"]) == 4


def test_running_again_replaces_the_group_and_asks_when_edited(plugin, iface, qtbot, sample_copy, tmp_path,
                                                                monkeypatch):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    name = project_name(sample_copy)
    first = {layer.id() for layer in group_layers(name).values()}
    assert click_run(dialog, qtbot) is True  # not edited: replaced without a question
    groups = [g for g in QgsProject.instance().layerTreeRoot().children() if g.name() == name]
    assert len(groups) == 1
    second = group_layers(name)
    assert not first & {layer.id() for layer in second.values()}
    assert QgsProject.instance().count() == len(LAYER_NAMES)

    points = second["ground points"]
    points_id = points.id()
    set_point_type(points, "12", "XYZ", commit=False)  # left uncommitted
    asked = []
    runner = sys.modules["aerotri.gui.runner"]
    monkeypatch.setattr(runner, "ask_replace", lambda parent, group, what: asked.append(what) or False)
    clear_messages(iface)
    assert click_run(dialog, qtbot) is False  # kept
    assert asked and "ground points" in asked[0]
    assert group_layers(name)["ground points"].id() == points.id()
    assert any("kept" in m for m in messages(iface, Qgis.Info))
    monkeypatch.setattr(runner, "ask_replace", lambda parent, group, what: True)
    assert click_run(dialog, qtbot) is True
    assert group_layers(name)["ground points"].id() != points_id


# --- 2. solve again in place -------------------------------------------------------------------
def test_check_point_to_xyz_and_solve_again(plugin, iface, qtbot, sample_copy, tmp_path):
    out = tmp_path / "out"
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, out)
    assert ok
    before = json.loads((out / "report.json").read_text())
    assert "12" in [p["point"] for p in before["check_points"]["points"]]
    control = sample_copy.parent / "control.csv"
    old_text = control.read_text(encoding="utf-8")
    name = project_name(sample_copy)
    points = group_layers(name)["ground points"]
    old_ids = {layer.id() for layer in group_layers(name).values()}
    set_point_type(points, "12", "XYZ")

    click_solve_again(dialog, qtbot)
    new = group_layers(name)
    assert not old_ids & {layer.id() for layer in new.values()}  # the group's layers were replaced
    assert len([g for g in QgsProject.instance().layerTreeRoot().children() if g.name() == name]) == 1
    row = next(f for f in new["ground points"].getFeatures() if f["point"] == "12")
    assert row["type"] == "XYZ"
    after = json.loads((out / "report.json").read_text())
    assert "12" in [p["point"] for p in after["control_points"]["points"]]  # now a control residual
    assert "12" not in [p["point"] for p in after["check_points"]["points"]]
    rows = {r["point"]: r for r in read_csv(control)}
    assert rows["12"]["type"] == "XYZ"
    backups = list(control.parent.glob("control.csv.bak-*"))
    assert len(backups) == 1 and backups[0].read_text(encoding="utf-8") == old_text
    vectors = [f for f in new["residual vectors"].getFeatures() if f["point"] == "12" and f["kind"] == "ground"]
    assert len(vectors) == 1 and vectors[0]["type"] == "XYZ"


def test_switching_an_observation_off_and_solving_again(plugin, iface, qtbot, sample_copy, tmp_path):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    name = project_name(sample_copy)
    residuals = group_layers(name)["image residuals"]
    count = residuals.featureCount()
    feat = next(residuals.getFeatures())
    assert feat["use"] == 1
    assert residuals.startEditing()
    residuals.changeAttributeValue(feat.id(), residuals.fields().indexOf("use"), 0)
    assert residuals.commitChanges()
    assert dialog.solve_again()
    qtbot.waitUntil(lambda: not dialog.controller.is_running(), timeout=RUN_TIMEOUT_MS)
    assert dialog.controller.last_group is not None, dialog.controller.last_error
    again = group_layers(name)["image residuals"]
    assert again.featureCount() == len(read_csv(tmp_path / "out" / "image_residuals.csv")) < count
    assert (feat["photo"], feat["point"]) not in {(f["photo"], f["point"]) for f in again.getFeatures()}
    table = read_csv(sample_copy.parent / "image_points.csv")
    off = [r for r in table if r["use"] == "0"]
    assert [(r["photo"], r["point"]) for r in off] == [(feat["photo"], feat["point"])]


# --- 3. reading the residuals: vectors, relations, summary --------------------------------------
def test_residual_vectors_relations_and_summary(plugin, iface, qtbot, sample_copy, tmp_path):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out", method="bundle")
    assert ok, dialog.controller.last_error
    layers = group_layers(project_name(sample_copy))
    vectors, points = layers["residual vectors"], layers["ground points"]
    residuals = read_csv(tmp_path / "out" / "image_residuals.csv")
    known = [r for r in read_csv(tmp_path / "out" / "points.csv") if r["type"] != "TIE"]
    kinds = [f["kind"] for f in vectors.getFeatures()]
    assert kinds.count("ground") == len(known) and kinds.count("image") == len(residuals)
    flagged = {(r["photo"], r["point"]) for r in residuals if r["blunder"] == "yes"}
    assert {(f["photo"], f["point"]) for f in vectors.getFeatures() if f["flagged"] == 1 and f["kind"] == "image"} \
        == flagged
    relations = QgsProject.instance().relationManager().referencedRelations(points)
    assert {r.name() for r in relations} == {"observations of the point", "residual vectors of the point"}
    obs = next(r for r in relations if r.name() == "observations of the point")
    feature = next(f for f in points.getFeatures() if f["point"] == "12")
    related = list(obs.getRelatedFeatures(feature))
    assert sorted(f["photo"] for f in related) == sorted(r["photo"] for r in residuals if r["point"] == "12")
    assert all(f["w_x"] is not None for f in related)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    text = dialog.summary.text()
    assert f"{report['sigma0']:.3g}" in text and str(report["redundancy"]) in text
    assert "flagged by the w-test" in text


# --- 4. LOCAL after a projected result ----------------------------------------------------------
def _render_errors(project) -> list[str]:
    """Every "no transform" a rendering of the visible layers in the project CRS meets (the
    errors QGIS's desktop shows in red), and the renderer's own errors."""
    errors: list[str] = []
    visible = [node.layer() for node in project.layerTreeRoot().findLayers() if node.isVisible()
               and node.layer().isSpatial()]
    for layer in visible:
        # a layer without a CRS (LOCAL) drawn with georeferenced ones, or the reverse, lands at a wrong place
        # without any message; an engineering CRS has no transform to or from any other CRS
        if layer.crs().isValid() != project.crs().isValid() or any(
                c.isValid() and c.toWkt().startswith(("ENGCRS", "LOCAL_CS")) for c in (layer.crs(), project.crs())):
            errors.append(f"{layer.name()}: {layer.crs().description() or 'no CRS'} in a project with "
                          f"{project.crs().description() or 'no CRS'}")
        elif layer.crs() != project.crs() and not QgsCoordinateTransform(layer.crs(), project.crs(), project).isValid():
            errors.append(f"No transform available between {layer.crs().description()} and "
                          f"{project.crs().description()} ({layer.name()})")
    settings = QgsMapSettings()
    settings.setLayers(visible)
    settings.setDestinationCrs(project.crs())
    settings.setEllipsoid(project.ellipsoid())  # as the map canvas does
    settings.setTransformContext(project.transformContext())
    settings.setOutputSize(QSize(300, 200))
    extent = QgsRectangle()
    for layer in visible:
        extent.combineExtentWith(layer.extent())
    settings.setExtent(extent)
    if extent.isEmpty():
        return errors
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    errors += [f"{e.layerID}: {e.message}" for e in job.errors()]
    return errors


def test_local_project_after_a_projected_one_has_no_transform_errors(plugin, iface, qtbot, sample_copy, tmp_path):
    logged = []
    QgsApplication.messageLog().messageReceived.connect(
        lambda message, tag, level: logged.append((tag, message)) if level >= Qgis.Warning else None)
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    project = QgsProject.instance()
    assert not _render_errors(project)
    local = tmp_path / "local"
    shutil.copytree(sample_copy.parent, local)
    toml = local / sample_copy.name
    toml.write_text(toml.read_text(encoding="utf-8").replace('crs = "EPSG:32616"', 'crs = "LOCAL"')
                    .replace('name = "', 'name = "LOCAL '), encoding="utf-8")
    clear_messages(iface)
    dialog, ok = run_dialog(plugin, qtbot, toml, tmp_path / "out_local")
    assert ok, dialog.controller.last_error
    group = project.layerTreeRoot().findGroup(project_name(toml))
    assert group is not None and group.isVisible()
    assert not project.crs().isValid() and project.ellipsoid() == "NONE"  # QGIS's "No CRS"
    assert all(not layer.crs().isValid() for layer in group_layers(project_name(toml)).values())
    assert not _render_errors(project)
    # no "No transform available" (what QGIS's desktop shows in red when it draws a layer it cannot
    # transform) and nothing from aerotri; that the log holds nothing at all is checked in a fresh QGIS
    # (test_local_after_projected_logs_nothing_in_a_fresh_qgis: here earlier tests' lookups are cached)
    assert not [m for m in logged if "no transform available" in m[1].lower() or m[0] == "aerotri"
                and "transform" in m[1].lower()]
    assert not messages(iface, Qgis.Critical)
    infos = messages(iface, Qgis.Info)
    assert len([m for m in infos if "LOCAL (not georeferenced)" in m]) == 1  # one message what happened
    # the check can fail: the projected group made visible again meets the transform error
    other = next(g for g in project.layerTreeRoot().children()
                 if isinstance(g, QgsLayerTreeGroup) and g.name() == project_name(sample_copy))
    other.setItemVisibilityCheckedRecursive(True)
    assert _render_errors(project)
    other.setItemVisibilityCheckedRecursive(False)
    # and back: a projected run takes the project CRS again and hides the LOCAL group
    clear_messages(iface)
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok, dialog.controller.last_error
    assert project.crs().authid() == "EPSG:32616"
    assert not any(node.isVisible() for node in group.findLayers() if node.layer().isSpatial())
    assert not _render_errors(project)
    assert len([m for m in messages(iface, Qgis.Info) if "EPSG:32616" in m and "hidden" in m]) == 1


FRESH = Path(__file__).with_name("fresh_local_log.py")


@pytest.mark.parametrize("as_is", [True, False], ids=["as-is", "engineering-crs"])
def test_local_after_projected_logs_nothing_in_a_fresh_qgis(as_is, tmp_path):
    """A fresh QGIS (fresh_local_log.py): after a LOCAL run that follows a projected one no
    coordinate-operation lookup fails (the desktop's red errors) and the message log holds no error;
    with the LOCAL layers in their engineering CRS both happen."""
    env = {**core_env(), "AEROTRI_FRESH_AS_IS": "1" if as_is else "0"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(FRESH),
                           "--basetemp", str(tmp_path / "t")], cwd=REPO, env=env, capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert "1 passed" in proc.stdout


def test_local_result_in_a_project_with_other_layers_is_added_hidden(plugin, iface, qtbot, sample_copy, tmp_path):
    project = QgsProject.instance()
    mine = QgsVectorLayer("Point?crs=EPSG:4326", "my layer", "memory")
    project.addMapLayer(mine)
    project.setCrs(mine.crs())
    local = sample_copy.parent
    toml = sample_copy
    toml.write_text(toml.read_text(encoding="utf-8").replace('crs = "EPSG:32616"', 'crs = "LOCAL"'), "utf-8")
    clear_messages(iface)
    dialog, ok = run_dialog(plugin, qtbot, toml, tmp_path / "out")
    assert ok
    group = project.layerTreeRoot().findGroup(project_name(toml))
    assert not group.isVisible() and project.crs().authid() == "EPSG:4326"
    assert not _render_errors(project)
    infos = [m for m in messages(iface, Qgis.Info) if "LOCAL (not georeferenced)" in m]
    assert len(infos) == 1 and "Project ▸ Properties ▸ CRS" in infos[0]
    assert local.is_dir()


# --- 5. the defects --------------------------------------------------------------------------
def test_ids_sorted_naturally_and_only_present_classes_in_the_legend(plugin, qtbot, sample_copy, tmp_path):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    layers = group_layers(project_name(sample_copy))
    points = [f["point"] for f in layers["ground points"].getFeatures()]
    assert points == sorted(points, key=natural) and points != sorted(points)
    photos = [f["photo"] for f in layers["camera stations"].getFeatures()]
    assert photos == sorted(photos, key=natural)
    pairs = [(f["photo"], f["point"]) for f in layers["image residuals"].getFeatures()]
    assert pairs == sorted(pairs, key=lambda p: (natural(p[0]), natural(p[1])))
    renderer = layers["ground points"].renderer()
    present = {f["type"] for f in layers["ground points"].getFeatures()}
    assert {c.value() for c in renderer.categories()} == present
    assert {"XY", "Z", "UNUSED", ""} - present <= {"XY", "Z", "UNUSED", ""}  # absent ones are not listed
    assert not [c for c in renderer.categories() if c.value() not in present]


def test_one_colour_scheme_in_report_and_styles(plugin, qtbot, sample_copy, tmp_path):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    colours = sys.modules["aerotri.core"].colours()
    html = sys.modules["aerotri.core"].module("report.plots")
    renderer = group_layers(project_name(sample_copy))["ground points"].renderer()
    for category in renderer.categories():
        style = colours.POINT_STYLES[category.value()]
        assert category.symbol().color().name() == style.fill, category.value()
        if category.value() in html._CONTROL_STYLE:
            assert html._CONTROL_STYLE[category.value()]["facecolor"] == style.fill
    # the style files themselves follow the scheme for every type, present or not
    qml = (REPO / "resources" / "styles" / "points.qml").read_text(encoding="utf-8")
    for typ, style in colours.POINT_STYLES.items():
        rgb = ",".join(str(c) for c in colours.rgb(style.fill))
        assert f'value="{rgb},255"' in qml, typ


def test_buttons_status_and_summary_reset_after_a_failed_run(plugin, iface, qtbot, sample_copy, bad_project,
                                                             tmp_path):
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok and dialog.report_button.isEnabled() and dialog.gpkg_button.isEnabled() and dialog.summary.text()
    dialog, ok = run_dialog(plugin, qtbot, bad_project, tmp_path / "out2")
    assert not ok
    assert not dialog.report_button.isEnabled() and not dialog.gpkg_button.isEnabled()
    assert dialog.controller.report_path is None and dialog.summary.text() == ""
    assert "failed" in dialog.status.text() and dialog.run_button.isEnabled()
    assert dialog.solve_again_button.isEnabled() and not dialog.cancel_button.isEnabled()


def test_long_messages_are_wrapped_in_full(plugin, qtbot):
    from qgis.PyQt.QtWidgets import QTextBrowser

    dialog = open_dialog(plugin)
    text = "control.csv, line 7: " + " ".join(f"word{k}" for k in range(120)) + " END"
    runner = sys.modules["aerotri.gui.runner"]
    dialog.bar.clearWidgets()
    runner.push_message(dialog.bar, text, Qgis.Critical, 0)
    item = dialog.bar.currentItem()
    browser = item.findChildren(QTextBrowser)[0]
    assert browser.toPlainText().endswith("END") and text.split(":")[1].strip() in browser.toPlainText()
    assert browser.lineWrapMode() == QTextBrowser.WidgetWidth
    line = browser.fontMetrics().lineSpacing()
    assert browser.minimumHeight() > 3 * line  # several lines tall, not one cut-off line
    assert dialog.status.wordWrap()


def test_progress_is_honest(plugin, qtbot, sample_copy, tmp_path):
    dialog = open_dialog(plugin)
    seen: list[tuple[str, float]] = []
    stage = {"text": ""}
    dialog.controller.stageChanged.connect(lambda t: stage.update(text=t))
    dialog.controller.progressChanged.connect(lambda p: seen.append((stage["text"], p)))
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out")
    assert ok
    values = [p for _s, p in seen]
    assert values and max(values[:-1]) < 100.0  # 100 % only when the task ends (QgsTask's own last report)
    writing = [p for s, p in seen if s.startswith("writing the output files")]
    assert writing and max(writing) <= 85.0
    assert values == sorted(values)
    assert dialog.progress.value() == 100


# --- Processing --------------------------------------------------------------------------------
def test_processing_footprints_and_residual_vectors_with_styles(plugin, sample_project, tmp_path):
    import processing

    result = processing.run("aerotri:triangulate", {
        "PROJECT": str(sample_project), "METHOD": 1,
        "OUTPUT_POINTS": str(tmp_path / "points.gpkg"), "OUTPUT_PHOTOS": str(tmp_path / "photos.gpkg"),
        "OUTPUT_FOOTPRINTS": str(tmp_path / "footprints.gpkg"),
        "OUTPUT_RESIDUAL_VECTORS": str(tmp_path / "vectors.gpkg"),
    })
    foot = QgsVectorLayer(result["OUTPUT_FOOTPRINTS"], "f", "ogr")
    vectors = QgsVectorLayer(result["OUTPUT_RESIDUAL_VECTORS"], "v", "ogr")
    points = QgsVectorLayer(result["OUTPUT_POINTS"], "p", "ogr")
    assert foot.isValid() and vectors.isValid()
    photos = QgsVectorLayer(result["OUTPUT_PHOTOS"], "c", "ogr")
    assert foot.featureCount() == photos.featureCount() == len({f["photo"] for f in foot.getFeatures()}) > 1
    known = [f for f in points.getFeatures() if f["type"] != "TIE"]
    kinds = [f["kind"] for f in vectors.getFeatures()]
    assert kinds.count("ground") == len(known) and kinds.count("image") > 100
    assert points.renderer().type() == "categorizedSymbol"  # from the file's layer_styles
    assert vectors.renderer().type() == "RuleRenderer" and foot.renderer().type() == "singleSymbol"
    assert {c.value() for c in points.renderer().categories()} == {f["type"] for f in points.getFeatures()}


def test_batch_of_two_projects_with_the_report_completes(plugin, iface, sample_project, tmp_path, monkeypatch):
    from processing.core.ProcessingResults import resultsList
    from processing.gui.BatchAlgorithmDialog import BatchAlgorithmDialog
    from qgis.core import QgsProcessingOutputHtml, QgsProcessingParameterFileDestination

    # the QGIS 3.22 bug the plugin avoids: an HTML file destination becomes an HTML output,
    # which the batch dialog hands to addResult() without its timestamp
    html = QgsProcessingParameterFileDestination("R", "r", fileFilter="HTML files (*.html)")
    assert isinstance(html.toOutputDefinition(), QgsProcessingOutputHtml)

    second = tmp_path / "second"
    shutil.copytree(sample_project.parent, second)
    alg = QgsApplication.processingRegistry().createAlgorithmById("aerotri:triangulate")
    assert not any(isinstance(o, QgsProcessingOutputHtml) for o in alg.outputDefinitions())
    rows = [{"PROJECT": str(p), "OUTPUT_POINTS": str(tmp_path / f"points{k}.gpkg"),
             "OUTPUT_REPORT": str(tmp_path / f"report{k}.html")}
            for k, p in enumerate([sample_project, second / sample_project.name])]
    dialog = BatchAlgorithmDialog(alg, iface.mainWindow())
    panel = dialog.mainWidget()
    monkeypatch.setattr(panel, "batchRowCount", lambda: len(rows))
    monkeypatch.setattr(panel, "parametersForRow", lambda row, destinationProject=None, warnOnInvalid=True:
                        (dict(rows[row]), True))
    panel.checkLoadLayersOnCompletion.setChecked(False)
    before = len(resultsList.getResults())
    dialog.runAlgorithm()  # raised TypeError in loadHTMLResults (and hung the dialog) with an HTML output
    for k in range(2):
        assert (tmp_path / f"report{k}.html").stat().st_size > 1000
        assert (tmp_path / f"points{k}.gpkg").is_file()
    assert len(resultsList.getResults()) == before + 1  # the batch summary
    assert dialog.cancelButton().isEnabled() is False
    dialog.close()


# --- Cancel during the output stage of a 240-photo bundle ---------------------------------------
@pytest.fixture(scope="session")
def block240(tmp_path_factory) -> Path:
    code = ("import sys\nfrom aerotri_core.simulation.simulate import SimOptions, simulate\n"
            "simulate(SimOptions(n_photos=24, n_strips=10, camera='digital', noise_um=3.0, seed=1, "
            "points_per_model=9, control='edges', name='block240'), sys.argv[1])\n")
    out = tmp_path_factory.mktemp("b240") / "block"
    proc = subprocess.run([sys.executable, "-c", code, str(out)], cwd=REPO, env=core_env(), capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return out / "project.toml"


@pytest.mark.slow
def test_cancel_in_the_output_stage_of_a_240_photo_bundle_adds_nothing(plugin, iface, qtbot, block240, tmp_path):
    clear_messages(iface)
    dialog = open_dialog(plugin)
    out, gpkg = tmp_path / "out", tmp_path / "block.gpkg"
    dialog.project_file.setFilePath(str(block240))
    dialog.output_dir.setFilePath(str(out))
    dialog.gpkg_file.setFilePath(str(gpkg))
    dialog.method.setCurrentIndex(dialog.method.findData("bundle"))
    stages = []

    def on_stage(text: str) -> None:
        stages.append(text)
        if text.startswith("writing the output files"):
            dialog.cancel_button.click()

    dialog.controller.stageChanged.connect(on_stage)
    before = QgsProject.instance().count()
    assert click_run(dialog, qtbot) is False
    assert any(s.startswith("writing the output files") for s in stages)
    assert dialog.status.text() == "cancelled"
    assert QgsProject.instance().count() == before and not QgsProject.instance().layerTreeRoot().children()
    assert not gpkg.exists()
    assert not [p for p in out.iterdir() if not p.name.startswith(".aerotri-plugin-")]
    for thread in threading.enumerate():  # the abandoned writer cleans up after itself
        if thread.name == "aerotri-write-outputs":
            thread.join(120)
    assert list(out.iterdir()) == []
    assert any("cancelled" in m for m in messages(iface, Qgis.Info))
    dialog.controller.stageChanged.disconnect(on_stage)


# --- screenshots ------------------------------------------------------------------------------
def _render(layers, path: Path, extent: QgsRectangle, size=(1400, 1000)) -> None:
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(layers[0].crs())
    settings.setOutputSize(QSize(*size))
    settings.setBackgroundColor(QColor("#ffffff"))
    settings.setSelectionColor(QColor(255, 200, 0, 220))
    settings.setExtent(extent)
    settings.setFlag(QgsMapSettings.DrawLabeling, True)
    settings.setFlag(QgsMapSettings.Antialiasing, True)
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    assert job.renderedImage().save(str(path)), path


def test_screenshots_of_the_residual_vectors_and_a_selected_point(plugin, qtbot, sample_copy, tmp_path,
                                                                   screenshots):
    from qgis.gui import QgsAttributeEditorContext, QgsAttributeForm
    from test_screenshots import not_blank

    SHOTS.mkdir(parents=True, exist_ok=True)
    dialog, ok = run_dialog(plugin, qtbot, sample_copy, tmp_path / "out", method="bundle")
    assert ok
    layers = group_layers(project_name(sample_copy))
    vectors, points, photos = layers["residual vectors"], layers["ground points"], layers["camera stations"]
    foot = layers["photo footprints"]
    extent = QgsRectangle(foot.extent())
    extent.scale(1.05)
    shot = SHOTS / "residual_vectors.png"
    _render([points, vectors, photos, foot], shot, extent)
    assert not_blank(shot)
    shutil.copy(shot, screenshots / "residual_vectors.png")

    relation = next(r for r in QgsProject.instance().relationManager().referencedRelations(points)
                    if r.name() == "residual vectors of the point")
    feature = next(f for f in points.getFeatures() if f["point"] == "12")
    points.selectByIds([feature.id()])
    vectors.selectByIds([f.id() for f in relation.getRelatedFeatures(feature)])
    assert vectors.selectedFeatureCount() >= 3
    close = QgsRectangle(feature.geometry().boundingBox())
    close.grow(900.0)
    selected = SHOTS / "selected_point_map.png"
    _render([points, vectors, foot], selected, close, size=(1000, 800))
    assert not_blank(selected)
    form = QgsAttributeForm(points, feature, QgsAttributeEditorContext())
    form.resize(900, 900)
    form.show()
    qtbot.waitExposed(form)
    qtbot.wait(300)
    form_shot = SHOTS / "selected_point_form.png"
    assert form.grab().save(str(form_shot))
    assert not_blank(form_shot)
    for path in (selected, form_shot):
        shutil.copy(path, screenshots / path.name)
    form.close()
