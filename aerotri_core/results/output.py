"""Writing a Solution: CSV tables, report.json, GeoJSON (docs/format.md §4), atomically.

Every file is first written into a staging folder beside the outputs and then moved into
place with ``os.replace``; a run that fails before that leaves the previous outputs as
they were. The folder then holds one solution: the files of ``OUTPUT_NAMES`` that this run
does not write (``cameras.csv`` of an earlier bundle run beside a strip run) are removed in the
same step, under the folder's lock (``atomic.commit``), and ``report.json`` lists the run's own
files (``files``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import commit, remove_stale_staging, staged, write_text_files  # noqa: F401  (re-exported)
from ..geometry.crs import is_local, urn
from ..solution import COLUMNS, Solution, cell

CAMERA_COLUMNS = ["camera", "parameter", "value", "sigma"]  # cameras.csv (bundle runs)
CSV_FILES = {"points": "points.csv", "photos": "photos.csv", "models": "models.csv",
             "image_residuals": "image_residuals.csv"}
GEOJSON_FILES = ("points.geojson", "photos.geojson", "footprints.geojson")
# every name a run writes (docs/format.md §4.1): in an output folder, those not written by the last run are removed
OUTPUT_NAMES = frozenset([*CSV_FILES.values(), "cameras.csv", "report.json", "report.html", *GEOJSON_FILES])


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


_NEEDS_QUOTES = re.compile(r'[,"\n]')  # what csv.writer quotes with lineterminator "\n" (not a lone \r)
_CSV_SLICE = 50_000  # rows formatted at a time (memory stays bounded on big tables)


def _json_text(obj) -> str:
    """``obj`` as compact JSON by the C encoder (``json.dump`` to a file always takes the pure
    Python one); through :func:`_clean` only when it holds NaN, infinities or numpy values."""
    try:
        return json.dumps(obj, allow_nan=False)
    except (TypeError, ValueError):
        return json.dumps(_clean(obj), allow_nan=False)


def _float_cells(values: list[float]) -> list[str]:
    """``solution.cell`` of each float, without a call per value in the common case: for
    1e-3 <= |v| < 1e9, ``repr(round(v, 6))`` is ``f"{v:.6f}"`` without trailing zeros (both are
    the correctly rounded 6-decimal string; with at most 15 significant digits it is also the
    shortest that reads back as the same double, which is what repr prints)."""
    a = np.abs(np.asarray(values, dtype=float))
    fast = ((a >= 1e-3) & (a < 1e9)).tolist()
    out = []
    for v, ok in zip(values, fast):
        if ok:
            text = f"{v:.6f}".rstrip("0")
            out.append(text + "0" if text[-1] == "." else text)
        else:
            out.append(cell(v))
    return out


def _column_cells(values: list) -> list[str]:
    """One column's cells, quoted as ``csv.writer`` quotes them (QUOTE_MINIMAL)."""
    kinds = set(map(type, values))
    if kinds <= {float}:
        return _float_cells(values)
    out = [cell(v) for v in values]
    if str in kinds:
        out = ['"' + c.replace('"', '""') + '"' if _NEEDS_QUOTES.search(c) else c for c in out]
    return out


def _write_csv(path: Path, columns: list[str], rows: list[dict]) -> None:
    """A table as CSV, formatted column by column: the bytes ``csv.writer`` writes row by row
    with ``solution.cell`` (tests/core/test_outputs_csv.py), in half the time."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        fh.write(",".join(_column_cells(list(columns))) + "\n")
        for a in range(0, len(rows), _CSV_SLICE):
            part = rows[a:a + _CSV_SLICE]
            cols = [_column_cells([r.get(c) for r in part]) for c in columns]
            fh.write("".join(",".join(row) + "\n" for row in zip(*cols)))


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
    """Every output of docs/format.md §4 into ``out_dir``, atomically; the outputs of an earlier run
    that this one does not write are removed with it (the folder holds one solution)."""
    write_html: Callable[[Solution, Any], None] | None
    try:
        from ..report.html import write_html
    except ImportError:
        write_html = None
    cameras = bool(solution.report.get("cameras"))  # the bundle's cameras, estimated or fixed
    files = sorted([*CSV_FILES.values(), "report.json", *GEOJSON_FILES] + (["cameras.csv"] if cameras else [])
                   + (["report.html"] if write_html is not None else []))
    # report.json (and report.html) name the run's files: the Solution itself is not changed
    solution = dataclasses.replace(solution, report={**solution.report, "files": files})
    with staged(out_dir, own=OUTPUT_NAMES) as (stage, moved):
        for table, name in CSV_FILES.items():
            _write_csv(stage / name, COLUMNS[table], solution.table(table))
        if cameras:
            from ..bundle.calibration import camera_rows
            _write_csv(stage / "cameras.csv", CAMERA_COLUMNS, camera_rows(solution.report["cameras"]))
        with open(stage / "report.json", "w", encoding="utf-8") as fh:
            json.dump(_clean(solution.report), fh, indent=2, allow_nan=False)
        for table in ("points", "photos"):
            (stage / f"{table}.geojson").write_text(_json_text(geojson(solution, table)), encoding="utf-8")
        (stage / "footprints.geojson").write_text(_json_text(footprints_geojson(solution)), encoding="utf-8")
        if write_html is not None:
            write_html(solution, stage / "report.html")
        assert sorted(p.name for p in stage.iterdir()) == files  # what report.json says is what is written
    return moved


def commit_outputs(folder, out_dir) -> list[Path]:
    """Move the outputs written by ``write_outputs`` into ``folder`` (a private folder, e.g. on the
    same disk) into ``out_dir`` as one step: under ``out_dir``'s lock, the other output names
    removed (``atomic.commit``). Returns the paths in ``out_dir``."""
    return commit(folder, out_dir, OUTPUT_NAMES)
