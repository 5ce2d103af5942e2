"""Every user-visible string of the plugin goes through ``QCoreApplication.translate``.

A translator installed for the test wraps each translated text in ⟦ ⟧; a text the plugin
shows without ``tr()`` stays bare and is reported. Algorithm ids, parameter names and the
GeoPackage layer names (public interface) must stay untranslated.
"""

from __future__ import annotations

import math
import sys

import pytest
from plugin_helpers import open_dialog
from qgis.core import QgsApplication, QgsProject
from qgis.PyQt.QtCore import QCoreApplication, QTranslator
from qgis.PyQt.QtWidgets import (
    QAbstractButton,
    QComboBox,
    QGroupBox,
    QLabel,
    QLineEdit,
    QTableWidget,
    QTabWidget,
    QWidget,
)

OPEN, CLOSE = "⟦", "⟧"
ALGORITHM_PARAMETERS = {
    "aerotri:triangulate": ["PROJECT", "METHOD", "OUTPUT_POINTS", "OUTPUT_PHOTOS", "OUTPUT_RESIDUALS",
                            "OUTPUT_MODELS", "OUTPUT_FOOTPRINTS", "OUTPUT_RESIDUAL_VECTORS", "OUTPUT_REPORT",
                            "OUTPUT_FOLDER"],
    "aerotri:triangulate_layer_control": ["PROJECT", "CONTROL", "FIELD_POINT", "FIELD_E", "FIELD_N", "FIELD_H",
                                          "FIELD_TYPE", "DEFAULT_TYPE", "METHOD", "OUTPUT_POINTS", "OUTPUT_PHOTOS",
                                          "OUTPUT_RESIDUALS", "OUTPUT_MODELS", "OUTPUT_FOOTPRINTS",
                                          "OUTPUT_RESIDUAL_VECTORS", "OUTPUT_REPORT", "OUTPUT_FOLDER"],
}


class MarkingTranslator(QTranslator):
    """Translates every text of every context into ⟦text⟧."""

    def translate(self, context, source_text, disambiguation=None, n=-1):  # noqa: ARG002 - Qt's signature
        return f"{OPEN}{source_text}{CLOSE}" if source_text else source_text

    def isEmpty(self) -> bool:  # noqa: N802 - Qt API name
        return False


@pytest.fixture()
def marking():
    translator = MarkingTranslator()
    assert QCoreApplication.installTranslator(translator)
    assert QCoreApplication.translate("any", "text") == f"{OPEN}text{CLOSE}"
    yield translator
    QCoreApplication.removeTranslator(translator)


def _inside_qgis_widget(widget: QWidget, top: QWidget) -> bool:
    """True for the parts of QGIS's own widgets (QgsFileWidget's button, …): not ours."""
    node = widget
    while node is not None and node is not top:
        if type(node).__name__.startswith("Qgs"):
            return True
        node = node.parentWidget()
    return False


def visible_texts(top: QWidget) -> list[tuple[str, str]]:
    """(where, text) of every label, button, title, tab, placeholder, item, header and
    tooltip of ``top`` and its children that are the plugin's own."""
    out = [(type(top).__name__ + ".windowTitle", top.windowTitle())]
    for w in [top, *top.findChildren(QWidget)]:
        if _inside_qgis_widget(w, top):
            continue
        name = f"{type(w).__name__}({w.objectName()})"
        texts = [("toolTip", w.toolTip())]
        if isinstance(w, (QLabel, QAbstractButton)):
            texts.append(("text", w.text()))
        if isinstance(w, QGroupBox):
            texts.append(("title", w.title()))
        if isinstance(w, QTabWidget):
            texts += [(f"tab {i}", w.tabText(i)) for i in range(w.count())]
        if isinstance(w, QLineEdit):
            texts.append(("placeholder", w.placeholderText()))
        if isinstance(w, QComboBox):
            texts += [(f"item {i}", w.itemText(i)) for i in range(w.count())]
        if isinstance(w, QTableWidget):
            texts += [(f"header {i}", w.horizontalHeaderItem(i).text()) for i in range(w.columnCount())
                      if w.horizontalHeaderItem(i) is not None]
        out += [(f"{name}.{kind}", text) for kind, text in texts if text]
    return out


def bare(texts: list[tuple[str, str]]) -> list[tuple[str, str]]:
    return [(where, text) for where, text in texts if OPEN not in text]


def test_the_dialog_import_form_and_assembly_tabs_are_translated(marking, plugin, qtbot):
    dialog = open_dialog(plugin)
    dialog.mode_assemble.setChecked(True)
    form = dialog.open_import()
    texts = visible_texts(dialog) + visible_texts(form)
    assert len(texts) > 120  # the scan sees the forms
    assert not bare(texts), bare(texts)
    assert plugin.action.text().startswith(OPEN) and plugin.action.toolTip().startswith(OPEN)
    # the combos' data (written into project files) stays untranslated
    assert [dialog.assemble.method.itemData(i) for i in range(dialog.assemble.method.count())] == ["strip", "bundle"]
    assert dialog.assemble.interior.itemData(0) == "affine"
    form.close()


def test_messages_are_translated(marking, plugin, qtbot, tmp_path):
    dialog = open_dialog(plugin)
    assert dialog.run() is False  # no project file chosen
    assert dialog.bar.currentItem().text().startswith(OPEN), dialog.bar.currentItem().text()
    dialog.mode_assemble.setChecked(True)
    errors = sys.modules["aerotri.gui.assemble_widget"]
    with pytest.raises(errors.AssembleError, match=f"^{OPEN}choose where to save"):
        dialog.assemble.save()
    strips = sys.modules["aerotri.gui.strips_widget"]
    with pytest.raises(strips.StripsError, match=f"^{OPEN}strip 'S1': needs at least two photos"):
        dialog.assemble.strips.strips()


def test_processing_texts_are_translated_and_ids_are_not(marking, plugin):
    registry = QgsApplication.processingRegistry()
    provider = registry.providerById("aerotri")
    assert provider.longName().startswith(OPEN) and provider.id() == "aerotri" and provider.name() == "aerotri"
    for alg_id, names in ALGORITHM_PARAMETERS.items():
        alg = registry.algorithmById(alg_id).create()  # createInstance() + initAlgorithm(): texts made now
        assert alg.id() == alg_id and alg.groupId() == "aerotriangulation"
        for text in (alg.displayName(), alg.shortHelpString(), alg.group()):
            assert text.startswith(OPEN), text
        assert "docs/format.md" in alg.shortHelpString() or alg_id.endswith("layer_control")
        assert [p.name() for p in alg.parameterDefinitions()] == names
        assert all(p.description().startswith(OPEN) for p in alg.parameterDefinitions()), \
            [p.description() for p in alg.parameterDefinitions()]
        assert all(o.description().startswith(OPEN) for o in alg.outputDefinitions()), \
            [o.description() for o in alg.outputDefinitions()]
        assert [o.name() for o in alg.outputDefinitions() if o.name().startswith(("SIGMA0", "CHECK_RMSE"))] == \
            ["SIGMA0", "CHECK_RMSE_E", "CHECK_RMSE_N", "CHECK_RMSE_H"]


def test_translated_layer_names_keep_the_geopackage_table_names(marking, plugin, tmp_path):
    layers = sys.modules["aerotri.qgis_io.layers"]
    gpkg = sys.modules.get("aerotri.qgis_io.gpkg") or __import__("aerotri.qgis_io.gpkg", fromlist=["_"])
    solution = sys.modules["aerotri.core"].Solution(
        name="t", method="strip", crs="LOCAL", crs_wkt="",
        points=[{"point": "1", "E": 1.0, "N": 2.0, "H": 3.0, "type": "TIE", "n_photos": 2, "sigma_E": math.nan}],
        photos=[{"photo": "P1", "E": 0.0, "N": 0.0, "H": 1500.0}], models=[], image_residuals=[])
    made = layers.solution_layers(solution)
    assert all(layer.name().startswith(OPEN) and layer.abstract().startswith(OPEN) for layer in made.all())
    names = gpkg.write_gpkg(made.all(), tmp_path / "t.gpkg", QgsProject.instance().transformContext())
    assert names == ["points", "photos", "models", "image_residuals"]


TS = """<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS>
<TS version="2.1" language="de_DE">
<context><name>AerotriPlugin</name>
<message><source>Aerotriangulation…</source><translation>Aerotriangulation (deutsch)…</translation></message>
</context>
<context><name>TriangulateAlgorithm</name>
<message><source>Triangulate a project</source><translation>Ein Projekt triangulieren</translation></message>
</context>
</TS>
"""


@pytest.fixture()
def german(tmp_path):
    """i18n/aerotri_de.qm in the packaged plugin and QGIS's user locale de_DE, for one test."""
    import shutil
    import subprocess

    from plugin_helpers import PLUGIN_DIR
    from qgis.PyQt.QtCore import QSettings

    lrelease = shutil.which("lrelease")
    if lrelease is None:
        pytest.skip("lrelease (Qt's translation compiler) is not installed")
    i18n = PLUGIN_DIR / "i18n"
    made_folder = not i18n.exists()
    i18n.mkdir(exist_ok=True)
    ts = tmp_path / "aerotri_de.ts"
    ts.write_text(TS, encoding="utf-8")
    qm = i18n / "aerotri_de.qm"
    subprocess.run([lrelease, str(ts), "-qm", str(qm)], check=True, capture_output=True)
    settings = QSettings()
    before = settings.value("locale/userLocale", None)
    settings.setValue("locale/userLocale", "de_DE")
    yield qm
    if before is None:
        settings.remove("locale/userLocale")
    else:
        settings.setValue("locale/userLocale", before)
    qm.unlink()
    if made_folder:
        i18n.rmdir()


def test_a_shipped_translation_is_loaded_for_the_user_locale(german, plugin):
    assert sys.modules["aerotri.plugin"].translation_file() == str(german)  # de_DE → aerotri_de.qm
    assert plugin.action.text() == "Aerotriangulation (deutsch)…"
    alg = QgsApplication.processingRegistry().algorithmById("aerotri:triangulate")
    assert alg.displayName() == "Ein Projekt triangulieren" and alg.name() == "triangulate"
    assert alg.group() == "Aerotriangulation"  # no translation given: the source text
