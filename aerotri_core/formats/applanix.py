"""An Applanix (POSPac / POSEO) style exterior orientation file, and reading one back.

Tab-separated after a units line: ``ID, # EVENT, TIME(s), EASTING, NORTHING, ELLIPSOID HEIGHT,
OMEGA, PHI, KAPPA[, LAT, LONG]``; angles relative to the projected CRS's axes (see
:mod:`.grid`). See docs/formats.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import is_local, require_projected
from ..solution import Solution
from .grid import fixed, grid_angles_deg, solution_frame

APPLANIX_UNITS = "(position in Meters, orientation in Degrees, lat, long in Deg)"
APPLANIX_COLUMNS = ["ID", "# EVENT", "TIME(s)", "EASTING", "NORTHING", "ELLIPSOID HEIGHT", "OMEGA", "PHI", "KAPPA"]


def applanix_text(solution: Solution) -> str:
    """The file's text: the units line, the header, one row per photo (LAT, LONG unless LOCAL)."""
    require_projected(solution.crs, "the Applanix format")
    angles = grid_angles_deg(solution)
    enh = np.array([[p["E"], p["N"], p["H"]] for p in solution.photos], dtype=float).reshape(-1, 3)
    geodetic = None
    if not is_local(solution.crs) and len(enh):
        geodetic = solution_frame(solution).geodetic_from_crs(enh)  # lon, lat, ellipsoidal h
    lines = [APPLANIX_UNITS, "\t".join(APPLANIX_COLUMNS + (["LAT", "LONG"] if geodetic is not None else []))]
    for i, (p, a) in enumerate(zip(solution.photos, angles)):
        h = geodetic[i, 2] if geodetic is not None else p["H"]
        row = [p["photo"], str(i + 1), "0.000", fixed(p["E"], 4), fixed(p["N"], 4), fixed(h, 4),
               *(fixed(v, 8) for v in a)]
        if geodetic is not None:
            row += [fixed(geodetic[i, 1], 10), fixed(geodetic[i, 0], 10)]
        lines.append("\t".join(row))
    return "\n".join(lines) + "\n"


def read_applanix(path) -> list[dict]:
    """The rows of an Applanix-style exterior file (after its header line starting with ``ID``)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8-sig").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"Applanix file {path} cannot be read: {exc}") from None
    head = next((n for n, line in enumerate(lines) if line.strip().upper().startswith("ID")), None)
    if head is None:
        raise InputError(f"{path.name}: no header line starting with 'ID' ({' '.join(APPLANIX_COLUMNS)})")
    names = ["id", "event", "time", "easting", "northing", "height", "omega", "phi", "kappa", "lat", "long"]
    out = []
    for n, line in enumerate(lines[head + 1:], start=head + 2):
        if not line.strip():
            continue
        f = line.split("\t") if "\t" in line else line.split()
        if len(f) < 9:
            raise InputError(f"{path.name}, line {n}: {len(f)} fields; expected {' '.join(APPLANIX_COLUMNS)}")
        row = {"id": f[0].strip()}
        for k, name in enumerate(names[1:len(f)], start=1):
            try:
                row[name] = float(f[k])
            except ValueError:
                raise InputError(f"{path.name}, line {n}: {name.upper()} should be a number, got {f[k]!r}") from None
        out.append(row)
    return out


class ApplanixExporter:
    name = "applanix"
    summary = "Applanix-style exterior orientation (exterior_applanix.txt)"
    uses_project = False

    def files(self, solution: Solution, project=None) -> dict[str, str]:
        return {"exterior_applanix.txt": applanix_text(solution)}


EXPORTER = ApplanixExporter()
