"""A run's output folder (photos.csv, points.csv, report.json) read back into a Solution."""

from __future__ import annotations

import json
import math
from pathlib import Path

from ..errors import InputError
from ..geometry.crs import wkt
from ..solution import Solution

TEXT_COLUMNS = {"photo", "point", "type", "strip"}


def _float(text: str) -> float:
    try:
        return float(text) if text != "" else math.nan
    except ValueError:
        return math.nan


def _read_rows(path: Path, required: list[str], what: str) -> list[dict]:
    from ..project.tables import read_table

    t = read_table(path, required, what)
    for i in range(len(t.rows)):
        for c in required[1:]:
            t.number(i, c)  # messages name the file and line
    return t.rows


def _typed(row: dict) -> dict:
    return {k: (v if k in TEXT_COLUMNS else _float(v)) for k, v in row.items()}


def solution_from_results(result_dir) -> Solution:
    """Read a run's output folder (photos.csv, points.csv, report.json) back into a Solution."""
    d = Path(result_dir)
    if not (d / "report.json").exists() or not (d / "photos.csv").exists():
        raise InputError(f"{d} is not a result folder: photos.csv and report.json (written by "
                         f"`python -m aerotri_core run … --out {d}`) were expected")
    try:
        report = json.loads((d / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{d / 'report.json'} cannot be read: {exc}") from None
    if not isinstance(report, dict) or not isinstance(report.get("crs"), str) or "origin" not in report:
        raise InputError(f"{d / 'report.json'}: 'crs' and 'origin' are missing; write it with aerotri ≥ 0.1")
    photos = [_typed(r) for r in _read_rows(d / "photos.csv", ["photo", "E", "N", "H", "omega_deg", "phi_deg",
                                                                "kappa_deg"], "photos")]
    points = []
    if (d / "points.csv").exists():
        points = [_typed(r) for r in _read_rows(d / "points.csv", ["point", "E", "N", "H"], "points")]
    _check_counts(d, report, photos, points)
    crs = report["crs"]
    return Solution(name=str(report.get("project", d.name)), method=str(report.get("method", "")), crs=crs,
                    crs_wkt=wkt(crs), points=points, photos=photos, report=report)


def _check_counts(d: Path, report: dict, photos: list, points: list) -> None:
    """photos.csv and points.csv must hold as many rows as report.json says were solved (a table cut
    short, or from another run, would export fewer photos than the result has)."""
    given = report.get("counts")
    counts = given if isinstance(given, dict) else {}
    for name, rows in (("photos", photos), ("points", points)):
        want = counts.get(name)
        if name == "points" and not (d / "points.csv").exists():
            continue
        if isinstance(want, int) and not isinstance(want, bool) and len(rows) != want:
            raise InputError(f"{d / (name + '.csv')}: {len(rows)} {name} but report.json records {want}; "
                             f"the table is incomplete or from another run: run the project again")
