"""The plugin's layout: one façade (``plugin/core.py``) between the plugin and the core,
whether the core is packaged inside the plugin folder or installed in site-packages.

The source scan needs no QGIS; the two "where is the core" tests load the plugin modules
(qgis.core, qgis.gui; no QgsApplication for the installed case, which runs in a subprocess).
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PLUGIN_SRC = REPO / "plugin"
FACADE = PLUGIN_SRC / "core.py"
CORE = "aerotri_core"


def core_imports(source: str, filename: str = "<source>") -> list[tuple[int, str]]:
    """(line, statement) of every import of the core in ``source``: ``import aerotri_core…``,
    ``from aerotri_core… import``, ``from .aerotri_core… import``, ``from . import aerotri_core``
    (any depth), and ``importlib.import_module`` / ``__import__`` of a literal naming it."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, f"import {a.name}") for a in node.names if a.name.split(".")[0] == CORE]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if module.split(".")[0] == CORE or (not module and any(a.name == CORE for a in node.names)):
                found.append((node.lineno, f"from {'.' * node.level}{module} import …"))
        elif isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant) \
                    and CORE in str(node.args[0].value):
                found.append((node.lineno, f"{name}({node.args[0].value!r})"))
    return found


def plugin_sources() -> list[Path]:
    return sorted(p for p in PLUGIN_SRC.rglob("*.py") if "__pycache__" not in p.parts)


def test_no_plugin_module_but_the_facade_imports_the_core():
    offenders = []
    for path in plugin_sources():
        if path == FACADE:
            continue
        for line, statement in core_imports(path.read_text(encoding="utf-8"), str(path)):
            offenders.append(f"{path.relative_to(REPO)}:{line}: {statement}")
    assert not offenders, "import the core through plugin/core.py (from ..core import …):\n" + "\n".join(offenders)


@pytest.mark.parametrize("source", [
    "import aerotri_core\n",
    "import aerotri_core.solution as s\n",
    "from aerotri_core import run\n",
    "from .aerotri_core import run\n",
    "from ..aerotri_core.formats import importers\n",
    "from . import aerotri_core\n",
    "from .. import paths, aerotri_core\n",
    "import importlib\nm = importlib.import_module('aerotri.aerotri_core.solution')\n",
    "m = __import__('aerotri_core')\n",
])
def test_the_scan_finds_each_way_of_importing_the_core(source):
    assert core_imports(source)


@pytest.mark.parametrize("source", [
    "from ..core import run, AerotriError\n",
    "from . import core\n",
    "import aerotri_corex\n",
    "x = 'aerotri_core'\n",
])
def test_the_scan_leaves_the_facade_route_alone(source):
    assert not core_imports(source)


def test_the_layout_has_its_subfolders():
    top = {p.name for p in PLUGIN_SRC.iterdir() if p.suffix == ".py"}
    assert top == {"__init__.py", "plugin.py", "core.py", "paths.py"}, top
    for folder in ("processing", "gui", "qgis_io"):
        assert (PLUGIN_SRC / folder / "__init__.py").is_file(), folder


def test_packaged_plugin_uses_the_packaged_core(plugin):
    facade = sys.modules["aerotri.core"]
    assert facade.CORE_SOURCE == "packaged" and facade.CORE_MODULE == "aerotri.aerotri_core"
    assert Path(facade.run.__code__.co_filename).is_relative_to(REPO / "build" / "aerotri" / "aerotri_core")
    assert "aerotri_core" not in sys.modules or not getattr(sys.modules["aerotri_core"], "__file__", "").startswith(
        str(REPO / "build"))


INSTALLED_CHECK = textwrap.dedent("""
    import importlib, json, sys
    from pathlib import Path
    import aerotri.core as core
    modules = [m for m in sys.argv[2:]]
    for name in modules:
        importlib.import_module(name)
    result = {
        "source": core.CORE_SOURCE, "module": core.CORE_MODULE,
        "core_file": sys.modules["aerotri_core"].__file__,
        "packaged_loaded": [m for m in sys.modules if m.startswith("aerotri.aerotri_core")],
        "photos": core.photos_in_image_points(Path(sys.argv[1]) / "image_points.csv"),
        "name": core.read_project(Path(sys.argv[1]) / "project.toml").name,
        "toml": core.dumps_toml({"project": {"name": "x"}}),
    }
    print(json.dumps(result))
""")


def test_plugin_modules_work_with_an_installed_core(tmp_path):
    """The plugin folder without its aerotri_core/ copy, the core importable from sys.path (as
    after ``pip install .``): every plugin module imports, and the façade's calls reach that core."""
    folder = tmp_path / "plugins" / "aerotri"
    shutil.copytree(PLUGIN_SRC, folder, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "resources", folder / "resources")
    assert not (folder / "aerotri_core").exists()
    site = tmp_path / "site"
    site.mkdir()
    (site / "aerotri_core").symlink_to(REPO / "aerotri_core", target_is_directory=True)
    modules = ["aerotri." + ".".join(p.relative_to(PLUGIN_SRC).with_suffix("").parts)
               for p in plugin_sources() if p.name != "__init__.py"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path / "plugins"), str(site)]),
               QT_QPA_PLATFORM="offscreen", PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-c", INSTALLED_CHECK, str(REPO / "resources" / "sample"), *modules],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["source"] == "installed" and result["module"] == "aerotri_core"
    assert Path(result["core_file"]).parent == site / "aerotri_core"
    assert result["packaged_loaded"] == []
    assert result["photos"] == [str(n) for n in range(1001, 1012)]
    assert result["name"] == "Sample strip (simulated)"
    assert result["toml"] == '[project]\nname = "x"\n'
