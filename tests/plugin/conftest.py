"""Fixtures for the plugin tests: the PACKAGED plugin (``make package`` → build/aerotri),
loaded the way QGIS loads plugins, under pytest-qgis 2.1.0 (QGIS 3.22, headless)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from plugin_helpers import (
    BUILD,
    PLUGIN_DIR,
    QGIS_PLUGINS,
    REPO,
    SAMPLE,
    SCREENSHOTS,
    core_env,
    read_csv,
    register_plugin_path,
)

if not (PLUGIN_DIR / "metadata.txt").is_file():
    pytest.exit("build/aerotri is missing: run `make package` (or `make test-plugin`) first", returncode=4)

os.environ.setdefault("PROJ_DATA", "/usr/share/proj")
os.environ["QGIS_PLUGINPATH"] = str(BUILD)
if str(BUILD) not in sys.path:
    sys.path.insert(0, str(BUILD))
if QGIS_PLUGINS not in sys.path:
    sys.path.append(QGIS_PLUGINS)


@pytest.fixture(scope="session")
def iface(qgis_iface):
    """pytest-qgis's iface, completed with the methods the real QgisInterface has and the
    plugin calls on unload (the stub lacks them)."""
    for name in ("removePluginMenu", "addPluginToVectorMenu", "removePluginVectorMenu"):
        if not hasattr(qgis_iface, name):
            setattr(qgis_iface, name, lambda *args: None)
    return qgis_iface


@pytest.fixture()
def plugin(iface, qgis_processing, qgis_new_project):
    """The packaged plugin, loaded and started by qgis.utils as QGIS does; unloaded after."""
    import qgis.utils
    from qgis.core import QgsProject

    # what QGIS's "New project" does and pytest-qgis's stub does not: no aerotri project of an earlier test
    for key in ("/project", "/run_folder", "/comparator/exaggeration"):
        QgsProject.instance().removeEntry("aerotri", key)
    register_plugin_path()
    assert qgis.utils.loadPlugin("aerotri"), "qgis.utils.loadPlugin('aerotri') failed"
    assert qgis.utils.startPlugin("aerotri"), "qgis.utils.startPlugin('aerotri') failed"
    instance = qgis.utils.plugins["aerotri"]
    yield instance
    if "aerotri" in qgis.utils.active_plugins:
        assert qgis.utils.unloadPlugin("aerotri")


@pytest.fixture(scope="session")
def sample_project(tmp_path_factory) -> Path:
    """A session copy of resources/sample/: the CLI reference and every plugin run read the
    same files even if the sample is regenerated meanwhile."""
    if not SAMPLE.is_file():
        pytest.skip("resources/sample/project.toml is not there yet (`make sample`)")
    copy = tmp_path_factory.mktemp("sample") / "sample"
    shutil.copytree(SAMPLE.parent, copy)
    return copy / SAMPLE.name


@pytest.fixture(scope="session")
def cli_outputs(sample_project, tmp_path_factory) -> Path:
    """What the command line writes for the sample: ``python -m aerotri_core run``."""
    out = tmp_path_factory.mktemp("cli") / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "aerotri_core", "run", str(sample_project), "--out", str(out), "--quiet"],
        cwd=REPO, env=core_env(), capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="session")
def cli_bundle_points(sample_project, tmp_path_factory) -> dict[str, dict]:
    """points.csv of ``python -m aerotri_core run --method bundle`` on the sample."""
    out = tmp_path_factory.mktemp("cli_bundle") / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "aerotri_core", "run", str(sample_project), "--out", str(out), "--quiet",
         "--method", "bundle"], cwd=REPO, env=core_env(), capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    return {row["point"]: row for row in read_csv(out / "points.csv")}


@pytest.fixture(scope="session")
def cli_points(cli_outputs) -> dict[str, dict]:
    return {row["point"]: row for row in read_csv(cli_outputs / "points.csv")}


@pytest.fixture(scope="session")
def cli_photos(cli_outputs) -> dict[str, dict]:
    return {row["photo"]: row for row in read_csv(cli_outputs / "photos.csv")}


@pytest.fixture(scope="session")
def screenshots() -> Path:
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    return SCREENSHOTS


@pytest.fixture()
def bad_project(tmp_path) -> Path:
    """A project whose image points file does not exist."""
    path = tmp_path / "bad.toml"
    path.write_text(
        '[project]\nname = "bad"\ncrs = "EPSG:32616"\n\n[camera]\nfocal_length_mm = 152.0\n'
        'principal_point_mm = [0.0, 0.0]\n\n[measurements]\nimage_points = "missing.csv"\n\n'
        '[control]\nfile = "missing_control.csv"\n\n[strip]\nphotos = ["1", "2"]\n'
        "flying_height_m = 1500.0\nground_height_m = 0.0\n",
        encoding="utf-8",
    )
    return path


@pytest.fixture(scope="session")
def rendered_strip(tmp_path_factory) -> Path:
    """A strip of three rendered film scans (300 µm; 0°, 90° mirrored, 180°; cross fiducials)
    made once by the CLI; tests that write into it take a copy."""
    out = tmp_path_factory.mktemp("rendered") / "strip"
    proc = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(out), "--photos", "3",
                           "--seed", "5", "--render", "--scan-resolution-um", "300", "--scan-orientations",
                           "0,90m,180", "--fiducial-style", "cross"], cwd=REPO, env=core_env(),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out

