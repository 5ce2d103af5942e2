"""The one colour scheme of aerotri: control, check and tie points, residuals and flags.

The HTML report (``report.html``) and the plugin's layer styles both read these constants,
so a check point is the same orange square in the report's maps and on the QGIS map.
Colours are ``#rrggbb``; markers are names both sides can map (the report's SVG markers
``report.svg.MARKERS``, QGIS ``triangle square circle cross``).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PointStyle:
    """How points of one type are drawn."""

    fill: str
    edge: str
    marker: str  # "triangle", "square", "circle", "cross"
    label: str  # the legend text


#: point type (points.csv ``type``; UNUSED: a control row switched off) → style
POINT_STYLES: dict[str, PointStyle] = {
    "XYZ": PointStyle("#1565c0", "#0d3c78", "triangle", "XYZ control (full)"),
    "XY": PointStyle("#ffffff", "#1565c0", "triangle", "XY control (horizontal)"),
    "Z": PointStyle("#b0b7c3", "#4a5160", "triangle", "Z control (vertical)"),
    "CHECK": PointStyle("#ef6c00", "#8a3b00", "square", "check point"),
    "TIE": PointStyle("#8c8c8c", "#8c8c8c", "circle", "tie / pass point"),
    "UNUSED": PointStyle("#ffffff", "#8c8c8c", "cross", "control not used (UNUSED)"),
}
#: the order types are listed in legends
POINT_ORDER = ["XYZ", "XY", "Z", "CHECK", "TIE", "UNUSED"]

CAMERA_STATION = "#222222"
FOOTPRINT = "#1f78b4"
#: residual vectors and observations: accepted, flagged by the w-test, rejected (removed)
RESIDUAL_OK = "#1f4e9c"
FLAGGED = "#d50000"
REJECTED = "#ef6c00"
#: the components of control and check point residuals (the report's residual bars)
RESIDUAL_COMPONENTS = {"E": "#1f77b4", "N": "#2ca02c", "H": "#d62728"}


def rgb(colour: str) -> tuple[int, int, int]:
    """``#rrggbb`` → (r, g, b), 0–255."""
    text = colour.lstrip("#")
    return int(text[0:2], 16), int(text[2:4], 16), int(text[4:6], 16)

#: the DEM's rasters (dem.html and the plugin's layer styles): the shaded relief lit from the
#: north-west at 45°, the σ raster in viridis (low σ dark; the stops of ``svg.VIRIDIS`` at 0,
#: ¼, ½, ¾, 1), scaled from 0 to the σ raster's 98th percentile when the layer is loaded
RELIEF_AZIMUTH_DEG = 315.0
RELIEF_ALTITUDE_DEG = 45.0
DEM_SIGMA_RAMP = ("#440154", "#3b528b", "#21918c", "#5ec962", "#fde725")
