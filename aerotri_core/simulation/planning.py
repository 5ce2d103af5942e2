"""Flight planning: what accuracy does a layout give? Solve a simulated project with each
method and compare every point and photo with the simulator's truth."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ..errors import AerotriError
from ..atomic import write_text_files


def _truth(path: Path, key: str) -> dict[str, dict]:
    with open(path, newline="", encoding="utf-8") as fh:
        return {r[key]: r for r in csv.DictReader(fh)}


def _rmse(err: np.ndarray) -> dict:
    if len(err) == 0:
        return {"n": 0}
    r = np.sqrt(np.mean(err**2, axis=0))
    return {"n": int(len(err)), "E": float(r[0]), "N": float(r[1]), "H": float(r[2]),
            "horizontal": float(np.sqrt(r[0] ** 2 + r[1] ** 2))}


def evaluate(sim_dir, methods=("strip", "bundle")) -> dict:
    """RMSE against the truth of all points, check points and camera stations, per method."""
    from .. import run

    sim_dir = Path(sim_dir)
    pts = _truth(sim_dir / "truth_points.csv", "point")
    cams = _truth(sim_dir / "truth_photos.csv", "photo")
    out: dict = {"project": str(sim_dir / "project.toml"), "methods": {}}
    for method in methods:
        try:
            sol = run(sim_dir / "project.toml", method=method)
        except AerotriError as exc:
            out["methods"][method] = {"error": str(exc)}
            continue
        err = {kind: np.array([[p[c] - float(pts[p["point"]][c]) for c in "ENH"] for p in sol.points
                               if kind == "all" or p["type"] == "CHECK"]).reshape(-1, 3)
               for kind in ("all", "check")}
        cam = np.array([[p[c] - float(cams[p["photo"]][c]) for c in "ENH"] for p in sol.photos]).reshape(-1, 3)
        out["methods"][method] = {
            "sigma0": sol.report.get("sigma0"), "points": _rmse(err["all"]), "check_points": _rmse(err["check"]),
            "camera_stations": _rmse(cam), "warnings": sol.warnings,
        }
    return out


def summary_lines(result: dict) -> list[str]:
    lines = ["method   points RMSE E / N / H (m)       check points E / N / H (m)      stations E / N / H (m)"]
    for method, r in result["methods"].items():
        if "error" in r:
            lines.append(f"{method:8s} failed: {r['error']}")
            continue
        cells = [f"{r[k]['E']:.3f} / {r[k]['N']:.3f} / {r[k]['H']:.3f}" if r[k]["n"] else "-"
                 for k in ("points", "check_points", "camera_stations")]
        lines.append(f"{method:8s} {cells[0]:32s} {cells[1]:32s} {cells[2]}")
    return lines


def write_evaluation(sim_dir) -> dict:
    result = evaluate(sim_dir)
    write_text_files(sim_dir, {"accuracy.json": json.dumps(result, indent=2, allow_nan=False) + "\n"})
    return result
