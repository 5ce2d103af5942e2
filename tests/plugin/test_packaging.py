"""(a) The packaged plugin is complete and QGIS's own plugin machinery loads and unloads it."""

from __future__ import annotations

import configparser
import sys
import zipfile

from plugin_helpers import BUILD, PLUGIN_DIR, ZIP, register_plugin_path
from qgis.core import QgsApplication

REQUIRED_METADATA = ["name", "qgisMinimumVersion", "description", "about", "version", "author", "email",
                     "repository", "tracker", "homepage", "tags", "category", "icon", "hasProcessingProvider"]
CONTRACT_PARAMETERS = ["PROJECT", "METHOD", "OUTPUT_POINTS", "OUTPUT_PHOTOS", "OUTPUT_RESIDUALS",
                       "OUTPUT_REPORT"]


def test_metadata_is_complete():
    meta = configparser.ConfigParser()
    meta.read(PLUGIN_DIR / "metadata.txt", encoding="utf-8")
    general = meta["general"]
    missing = [key for key in REQUIRED_METADATA if not general.get(key, "").strip()]
    assert not missing, missing
    assert general["name"] == "aerotri"
    assert general["qgisMinimumVersion"] == "3.22"
    assert general["version"] == "0.2.0"
    assert general["hasProcessingProvider"] == "yes"
    assert (PLUGIN_DIR / general["icon"]).is_file()


def test_zip_is_installable():
    """"Install from ZIP" wants one top folder holding metadata.txt and __init__.py."""
    with zipfile.ZipFile(ZIP) as zf:
        names = set(zf.namelist())
    for required in ("aerotri/metadata.txt", "aerotri/__init__.py", "aerotri/plugin.py",
                     "aerotri/aerotri_core/__init__.py", "aerotri/resources/icons/aerotri.svg",
                     "aerotri/resources/styles/points.qml", "aerotri/resources/styles/photos.qml"):
        assert required in names, required
    assert {n.split("/")[0] for n in names} == {"aerotri"}
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


def test_qgis_finds_the_plugin_in_the_build_folder():
    import qgis.utils

    found = dict(qgis.utils.findPlugins(str(BUILD)))
    assert "aerotri" in found
    assert found["aerotri"].get("general", "qgisMinimumVersion") == "3.22"


def test_load_start_and_unload(iface, qgis_processing):
    import qgis.utils

    register_plugin_path()
    registry = QgsApplication.processingRegistry()
    assert registry.providerById("aerotri") is None
    assert qgis.utils.loadPlugin("aerotri")
    assert qgis.utils.startPlugin("aerotri")
    try:
        plugin = qgis.utils.plugins["aerotri"]
        assert sys.modules["aerotri"].__file__.startswith(str(PLUGIN_DIR))
        provider = registry.providerById("aerotri")
        assert provider is not None
        algorithm = registry.algorithmById("aerotri:triangulate")
        assert algorithm is not None
        names = [p.name() for p in algorithm.parameterDefinitions()]
        assert all(name in names for name in CONTRACT_PARAMETERS), names
        assert registry.algorithmById("aerotri:triangulate_layer_control") is not None
        assert plugin.action is not None and not plugin.action.icon().isNull()
        assert "aerotri.aerotri_core" in sys.modules  # the core ships inside the plugin
    finally:
        assert qgis.utils.unloadPlugin("aerotri")
    assert registry.providerById("aerotri") is None
    assert "aerotri" not in sys.modules
    assert not [m for m in sys.modules if m.startswith("aerotri.")]


def test_processing_only_start_without_iface(qgis_processing):
    """What qgis_process does: classFactory(None), then initProcessing(); no iface touched."""
    import qgis.utils

    register_plugin_path()
    registry = QgsApplication.processingRegistry()
    assert qgis.utils.loadPlugin("aerotri")
    plugin = sys.modules["aerotri"].classFactory(None)
    plugin.initProcessing()
    plugin.initProcessing()  # idempotent
    try:
        assert registry.providerById("aerotri") is not None
        assert len(registry.providerById("aerotri").algorithms()) == 7  # + ortho, fiducials, ties, control, dem
    finally:
        plugin.unload()
        qgis.utils._unloadPluginModules("aerotri")
    assert registry.providerById("aerotri") is None
