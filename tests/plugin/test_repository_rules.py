"""The package obeys the official QGIS plugin repository's upload rules: a LICENSE in the
plugin folder, no compiled Python, no VCS files, under 25 MB, and the metadata it requires;
and the plugin's version is the core's."""

from __future__ import annotations

import configparser
import zipfile

from plugin_helpers import PLUGIN_DIR, ZIP

MAX_ZIP_BYTES = 25 * 1024 * 1024


def test_the_zip_holds_the_gpl_licence_in_the_plugin_folder():
    with zipfile.ZipFile(ZIP) as zf:
        text = zf.read("aerotri/LICENSE").decode("utf-8")
    assert "GNU GENERAL PUBLIC LICENSE" in text and "Version 2, June 1991" in text


def test_no_compiled_python_vcs_files_or_oversize():
    assert ZIP.stat().st_size < MAX_ZIP_BYTES
    with zipfile.ZipFile(ZIP) as zf:
        names = zf.namelist()
    bad = [n for n in names if "__pycache__" in n or n.endswith((".pyc", ".pyo"))
           or any(part.startswith(".git") for part in n.split("/"))]
    assert bad == []


def test_metadata_has_what_the_repository_requires_and_the_core_version():
    meta = configparser.ConfigParser()
    meta.read(PLUGIN_DIR / "metadata.txt", encoding="utf-8")
    general = meta["general"]
    for key in ("about", "tracker", "repository"):
        assert general.get(key, "").strip(), key
    version_file = (PLUGIN_DIR / "aerotri_core" / "_version.py").read_text()
    assert f'__version__ = "{general["version"]}"' in version_file
