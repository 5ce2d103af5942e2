"""The architecture check of ``make lint`` (scripts/check_layers.py) passes on the core and
fails on a deliberately added cycle or upward import."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _checker():
    spec = importlib.util.spec_from_file_location("check_layers", ROOT / "scripts" / "check_layers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_core_has_no_import_cycle_and_keeps_its_layers():
    assert _checker().check(ROOT / "aerotri_core") == []


def test_a_deliberate_cycle_is_found(tmp_path):
    pkg = tmp_path / "aerotri_core"
    shutil.copytree(ROOT / "aerotri_core", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    # geometry.rotation -> bundle.solver -> geometry.rotation, and an upward import
    path = pkg / "geometry" / "rotation.py"
    path.write_text(path.read_text() + "\n\ndef _cycle():\n    from ..bundle import solver  # noqa: F401\n")
    problems = _checker().check(pkg)
    assert any(p.startswith("import cycle:") and "aerotri_core.geometry.rotation" in p
               and "aerotri_core.bundle.solver" in p for p in problems), problems
    assert "aerotri_core.geometry.rotation imports aerotri_core.bundle.solver: 'bundle' is above 'geometry' " \
           "in the layers" in problems


def test_a_sibling_import_between_the_strip_method_and_the_bundle_is_refused(tmp_path):
    pkg = tmp_path / "aerotri_core"
    shutil.copytree(ROOT / "aerotri_core", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    path = pkg / "elassal" / "absolute.py"
    path.write_text(path.read_text() + "\nfrom ..bundle.problem import BundleProblem  # noqa: E402,F401\n")
    problems = _checker().check(pkg)
    assert problems == ["aerotri_core.elassal.absolute imports aerotri_core.bundle.problem: 'bundle' is beside "
                        "'elassal' in the layers"]
