"""The result of a run, as plain tables: what the CLI writes and the plugin turns into layers.

Each table is a list of dicts whose keys are the CSV columns of docs/format.md §4, in order
(``COLUMNS``). Values are ``float`` (NaN where not estimated or not applicable, written
as an empty cell), ``int`` or ``str``. Coordinates are in the project CRS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

POINT_COLUMNS = [
    "point", "E", "N", "H", "type", "n_photos",
    "sigma_E", "sigma_N", "sigma_H", "res_E", "res_N", "res_H",
]
PHOTO_COLUMNS = [
    "photo", "E", "N", "H", "omega_deg", "phi_deg", "kappa_deg",
    "sigma_E", "sigma_N", "sigma_H", "sigma_omega_deg", "sigma_phi_deg", "sigma_kappa_deg",
    "strip",
]
MODEL_COLUMNS = [
    "left", "right", "n_points", "iterations", "by", "bz",
    "omega_deg", "phi_deg", "kappa_deg", "rms_parallax_um", "scale_discrepancy_m", "strip",
]
# vx_um, vy_um: the bundle's residuals of the measurements at image scale (µm, photo axes; the
# strip method's: of the refined coordinates); vx_meas, vy_meas: in the measured units (meas_unit:
# px, comparator, mm)
RESIDUAL_COLUMNS = ["photo", "point", "vx_um", "vy_um", "w_x", "w_y", "redundancy", "blunder", "x_mm", "y_mm",
                    "vx_meas", "vy_meas", "meas_unit"]

COLUMNS = {
    "points": POINT_COLUMNS,
    "photos": PHOTO_COLUMNS,
    "models": MODEL_COLUMNS,
    "image_residuals": RESIDUAL_COLUMNS,
}


@dataclass
class Solution:
    """Everything a run produced.

    ``crs`` is the project CRS as the user gave it (an EPSG code, WKT, PROJ string, or
    ``"LOCAL"``); ``crs_wkt`` is its WKT (empty for LOCAL). ``report`` is the content of
    ``report.json``.
    """

    name: str
    method: str
    crs: str
    crs_wkt: str
    points: list[dict] = field(default_factory=list)
    photos: list[dict] = field(default_factory=list)
    models: list[dict] = field(default_factory=list)
    image_residuals: list[dict] = field(default_factory=list)
    report: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    # per photo: {"photo", "strip", "ring": [[E, N, H] × 5]} — the format's corners projected onto
    # the mean height of the photo's points, closed ring, in the project CRS
    footprints: list[dict] = field(default_factory=list)

    def table(self, name: str) -> list[dict]:
        """One of ``points``, ``photos``, ``models``, ``image_residuals``."""
        return getattr(self, name)


def cell(value) -> str:
    """A value as a CSV cell: NaN and None are empty; floats with enough digits for mm."""
    if value is None:
        return ""
    if isinstance(value, float):
        if math.isnan(value):
            return ""
        return repr(round(value, 6)) if abs(value) >= 1e-3 or value == 0 else f"{value:.6e}"
    return str(value)
