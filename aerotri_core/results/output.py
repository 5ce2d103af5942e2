"""Writing a Solution: CSV tables, report.json, GeoJSON (docs/format.md §4), atomically.

Every file is first written into a staging folder beside the outputs and then moved into
place with ``os.replace``; a run that fails before that leaves the previous outputs as
they were.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..atomic import remove_stale_staging, staged, write_text_files  # noqa: F401  (re-exported)
from ..geometry.crs import is_local, urn
from ..solution import COLUMNS, Solution, cell

CAMERA_COLUMNS = ["camera", "parameter", "value", "sigma"]  # cameras.csv (bundle runs)
CSV_FILES = {"points": "points.csv", "photos": "photos.csv", "models": "models.csv",
             "image_residuals": "image_residuals.csv"}


def _clean(obj):
    """JSON-safe: NaN and infinities become null; numpy scalars become Python numbers."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if hasattr(obj, "tolist"):
        return _clean(obj.tolist())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([cell(r.get(c)) for c in columns])


def geojson(solution: Solution, table: str) -> dict:
    """Points or photos as a GeoJSON FeatureCollection in the project CRS (named in ``crs``)."""
    feats = []
    for r in solution.table(table):
        props = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in r.items()}
        feats.append({"type": "Feature", "geometry": {"type": "Point", "coordinates": [r["E"], r["N"], r["H"]]},
                      "properties": props})
    out: dict[str, Any] = {"type": "FeatureCollection", "name": f"{solution.name} {table}", "features": feats}
    if not is_local(solution.crs):
        out["crs"] = {"type": "name", "properties": {"name": urn(solution.crs)}}
    return out


def footprints_geojson(solution: Solution) -> dict:
    """Photo footprints as GeoJSON polygons in the project CRS."""
    feats = [{"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [f["ring"]]},
              "properties": {"photo": f["photo"], "strip": f["strip"]}} for f in solution.footprints]
    out: dict[str, Any] = {"type": "FeatureCollection", "name": f"{solution.name} footprints", "features": feats}
    if not is_local(solution.crs):
        out["crs"] = {"type": "name", "properties": {"name": urn(solution.crs)}}
    return out




def write_outputs(solution: Solution, out_dir) -> list[Path]:
    """Every output of docs/format.md §4 into ``out_dir``, atomically."""
    with staged(out_dir) as (stage, moved):
        for table, name in CSV_FILES.items():
            _write_csv(stage / name, COLUMNS[table], solution.table(table))
        if solution.report.get("cameras"):  # the bundle's cameras, estimated or fixed
            from ..bundle.calibration import camera_rows
            _write_csv(stage / "cameras.csv", CAMERA_COLUMNS, camera_rows(solution.report["cameras"]))
        with open(stage / "report.json", "w", encoding="utf-8") as fh:
            json.dump(_clean(solution.report), fh, indent=2, allow_nan=False)
        for table in ("points", "photos"):  # json.dumps: the C encoder (json.dump is pure Python)
            (stage / f"{table}.geojson").write_text(json.dumps(_clean(geojson(solution, table)), allow_nan=False),
                                                    encoding="utf-8")
        (stage / "footprints.geojson").write_text(json.dumps(_clean(footprints_geojson(solution)), allow_nan=False),
                                                  encoding="utf-8")
        write_html: Callable[[Solution, Any], None] | None
        try:
            from ..report.html import write_html
        except ImportError:
            write_html = None
        if write_html is not None:
            write_html(solution, stage / "report.html")
    return moved
