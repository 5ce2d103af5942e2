"""Where the plugin's resources are, inside the installed plugin folder."""

from __future__ import annotations

from pathlib import Path

PLUGIN_DIR = Path(__file__).resolve().parent
RESOURCES_DIR = PLUGIN_DIR / "resources"
ICON_PATH = RESOURCES_DIR / "icons" / "aerotri.svg"
STYLES_DIR = RESOURCES_DIR / "styles"
SAMPLE_PROJECT = RESOURCES_DIR / "sample" / "project.toml"
I18N_DIR = PLUGIN_DIR / "i18n"  # aerotri_<locale>.qm translations, when there are some


def style_path(name: str) -> str:
    """The ``.qml`` style called ``name`` (e.g. ``"points"``), as a string path."""
    return str(STYLES_DIR / f"{name}.qml")


def icon_path() -> str:
    """The plugin icon (SVG)."""
    return str(ICON_PATH)
