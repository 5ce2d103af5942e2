"""(a) The packaged plugin is complete and QGIS's own plugin machinery loads and unloads it."""

from __future__ import annotations

import configparser
import re
import sys
import zipfile

from plugin_helpers import BUILD, PLUGIN_DIR, REPO, ZIP, register_plugin_path
from qgis.core import QgsApplication

REQUIRED_METADATA = ["name", "qgisMinimumVersion", "description", "about", "version", "author", "email",
                     "repository", "tracker", "homepage", "tags", "category", "icon", "hasProcessingProvider"]
FORMAT_MD = REPO / "docs" / "format.md"


def contract_parameters() -> dict[str, list[str]]:
    """The parameters of every Processing algorithm as docs/format.md (the contract) lists them.

    Each ``| parameter | … |`` table belongs to the algorithm id named last before it in a heading
    or at the start of a paragraph (``### 8.4 Processing: `aerotri:orthorectify` …``,
    ``**Processing**: `aerotri:control_from_reference` …``, `` `aerotri:dem` (…): ``); its rows'
    first cells name the parameters (``| `FIELD_E`, `FIELD_N` | …`` names two).
    """
    tables: dict[str, list[str]] = {}
    current: str | None = None
    in_table = False
    for line in FORMAT_MD.read_text(encoding="utf-8").splitlines():
        if line.startswith(("#", "`aerotri:", "**Processing**")):
            ids = re.findall(r"`(aerotri:[a-z_]+)`", line)
            if ids:
                current = ids[-1]
        if line.startswith("| parameter |"):
            in_table = current is not None and current not in tables
            if in_table:
                tables[current] = []
            continue
        if not line.startswith("|"):
            in_table = False
            continue
        if in_table and current is not None and not line.startswith("|---"):
            first_cell = line.split("|")[1]
            tables[current].extend(re.findall(r"`([A-Z][A-Z0-9_]*)`", first_cell))
    # 5.3: "Parameters, in order: PROJECT, then <its table>, then METHOD and the outputs of 5.2"
    if "aerotri:triangulate_layer_control" in tables and "aerotri:triangulate" in tables:
        tables["aerotri:triangulate_layer_control"] = sorted(
            set(tables["aerotri:triangulate_layer_control"]) | set(tables["aerotri:triangulate"]))
    return tables


def test_format_md_lists_the_parameters_of_seven_algorithms():
    """The parser above reads the contract: a table for each algorithm, the ones named in 5.2."""
    tables = contract_parameters()
    assert len(tables) == 7, sorted(tables)
    assert {"PROJECT", "METHOD", "OUTPUT_POINTS", "OUTPUT_PHOTOS", "OUTPUT_RESIDUALS", "OUTPUT_MODELS",
            "OUTPUT_FOOTPRINTS", "OUTPUT_RESIDUAL_VECTORS", "OUTPUT_REPORT",
            "OUTPUT_FOLDER"} == set(tables["aerotri:triangulate"])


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
        contract = contract_parameters()
        assert sorted(contract) == sorted(a.id() for a in provider.algorithms())
        for algorithm_id, documented in contract.items():
            algorithm = registry.algorithmById(algorithm_id)
            assert algorithm is not None, algorithm_id
            names = {p.name() for p in algorithm.parameterDefinitions()}
            assert names == set(documented), (algorithm_id, sorted(names ^ set(documented)))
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
