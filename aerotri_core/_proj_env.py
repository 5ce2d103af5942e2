"""Point Debian's pyproj at Debian's PROJ data before pyproj is first imported.

In a venv made with ``--system-site-packages`` (the QGIS set-up of the README), Debian's
pyproj looks for its data inside the venv and warns "Valid PROJ data directory not found"
at import. When the pyproj that will be imported is the system's and neither ``PROJ_DATA``
nor ``PROJ_LIB`` is set, use the system's PROJ data directory. A pyproj wheel from PyPI
carries its own data and is left alone, as is any directory the user set.
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

SYSTEM_PROJ_DIRS = ("/usr/share/proj", "/usr/local/share/proj")


def configure() -> None:
    if "pyproj" in sys.modules or os.environ.get("PROJ_DATA") or os.environ.get("PROJ_LIB"):
        return
    try:
        spec = importlib.util.find_spec("pyproj")
    except (ImportError, ValueError):
        return
    origin = getattr(spec, "origin", None) if spec is not None else None
    if not origin or (Path(origin).parent / "proj_dir").is_dir():  # a wheel with its own data
        return
    for d in SYSTEM_PROJ_DIRS:
        if (Path(d) / "proj.db").is_file():
            os.environ["PROJ_DATA"] = d
            return
