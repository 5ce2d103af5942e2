"""Flight planning: what accuracy does a layout give? Solve a simulated project with each
method and compare every point and photo with the simulator's truth."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from ..atomic import write_text_files
from ..errors import AerotriError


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


def _stats(values: list[dict], key: str) -> dict:
    """Mean and standard deviation over draws of one RMSE entry (E, N, H, horizontal)."""
    rows = [v[key] for v in values if v.get(key, {}).get("n")]
    if not rows:
        return {"n": 0}
    out: dict = {"n": rows[0]["n"], "draws": len(rows)}
    for c in ("E", "N", "H", "horizontal"):
        a = np.array([r[c] for r in rows])
        out[c] = {"mean": float(a.mean()), "sd": float(a.std(ddof=1)) if len(a) > 1 else 0.0,
                  "rms": float(np.sqrt(np.mean(a**2)))}
    return out


def _predicted(sol, kind: str = "check") -> dict:
    """The bundle's predicted precision of the check points (``kind`` "check") or of all points:
    the RMS of their a-priori sigmas (the a-posteriori ones over sigma0), E, N, H and
    horizontal, from its covariance."""
    s0 = sol.report.get("sigma0") or float("nan")
    sig = np.array([[p[f"sigma_{c}"] for c in "ENH"] for p in sol.points if kind == "all" or p["type"] == "CHECK"],
                   dtype=float).reshape(-1, 3) / s0
    if not len(sig) or not np.isfinite(sig).all():
        return {"n": 0}
    r = np.sqrt(np.mean(sig**2, axis=0))
    return {"n": int(len(sig)), "E": float(r[0]), "N": float(r[1]), "H": float(r[2]),
            "horizontal": float(np.hypot(r[0], r[1]))}


def evaluate_draws(options, draws: int = 20, methods=("strip", "bundle"), work_dir=None) -> dict:
    """The expected accuracy of a flight plan: the same scene (``options.seed``) with ``draws``
    independent draws of the image (and control, GNSS) noise, each solved by every method;
    per method the mean and spread over the draws of the RMSE against the truth, and for the
    bundle its predicted precision from the covariance (which needs no draws)."""
    import dataclasses
    import tempfile

    from .. import run
    from .simulate import simulate

    if draws < 1:
        raise ValueError("draws must be at least 1")
    per: dict[str, list[dict]] = {m: [] for m in methods}
    predicted: list[tuple[dict, dict]] = []  # per draw: (check points, all points) of _predicted
    errors: dict[str, str] = {}
    with tempfile.TemporaryDirectory(dir=work_dir) as tmp:
        for d in range(draws):
            sim_dir = Path(tmp) / f"draw{d}"
            simulate(dataclasses.replace(options, noise_seed=int(options.seed) * 1000 + d + 1), sim_dir)
            pts = _truth(sim_dir / "truth_points.csv", "point")
            cams = _truth(sim_dir / "truth_photos.csv", "photo")
            for method in methods:
                try:
                    sol = run(sim_dir / "project.toml", method=method)
                except AerotriError as exc:
                    errors[method] = str(exc)
                    continue
                err = {kind: np.array([[p[c] - float(pts[p["point"]][c]) for c in "ENH"] for p in sol.points
                                       if kind == "all" or p["type"] == "CHECK"]).reshape(-1, 3)
                       for kind in ("all", "check")}
                cam = np.array([[p[c] - float(cams[p["photo"]][c]) for c in "ENH"]
                                for p in sol.photos]).reshape(-1, 3)
                per[method].append({"points": _rmse(err["all"]), "check_points": _rmse(err["check"]),
                                    "camera_stations": _rmse(cam), "sigma0": sol.report.get("sigma0")})
                if method == "bundle":
                    predicted.append((_predicted(sol), _predicted(sol, "all")))
    out: dict = {"seed": int(options.seed), "draws": draws, "methods": {}}
    for method in methods:
        if not per[method]:
            out["methods"][method] = {"error": errors.get(method, "no draw solved")}
            continue
        entry: dict[str, Any] = {k: _stats(per[method], k) for k in ("points", "check_points", "camera_stations")}
        s0 = np.array([v["sigma0"] for v in per[method] if v["sigma0"] is not None], dtype=float)
        entry["sigma0"] = {"mean": float(np.mean(s0)), "sd": float(np.std(s0, ddof=1)) if len(s0) > 1 else 0.0}
        for key, i in (("predicted_check_points", 0), ("predicted_points", 1)):
            if method == "bundle" and predicted and all(p[i].get("n") for p in predicted):
                entry[key] = {c: float(np.sqrt(np.mean([p[i][c] ** 2 for p in predicted])))
                              for c in ("E", "N", "H", "horizontal")}
        if method in errors:
            entry["failed_draws"] = draws - len(per[method])
        out["methods"][method] = entry
    return out


def draws_summary_lines(result: dict) -> list[str]:
    lines = [f"{result['draws']} noise draws of the same scene (seed {result['seed']}): check-point RMSE, "
             "mean ± sd over the draws (m)",
             "method   E                 N                 H                 predicted E / N / H (bundle)"]
    for method, r in result["methods"].items():
        if "error" in r:
            lines.append(f"{method:8s} failed: {r['error']}")
            continue
        c = r["check_points"]
        if not c.get("n"):
            lines.append(f"{method:8s} no check points")
            continue
        cells = [f"{c[k]['mean']:.3f} ± {c[k]['sd']:.3f}" for k in "ENH"]
        pred = r.get("predicted_check_points")
        tail = f"{pred['E']:.3f} / {pred['N']:.3f} / {pred['H']:.3f}" if pred else ""
        lines.append(f"{method:8s} {cells[0]:17s} {cells[1]:17s} {cells[2]:17s} {tail}")
    return lines


def write_draws_evaluation(sim_dir, options, draws: int) -> dict:
    result = evaluate_draws(options, draws)
    write_text_files(sim_dir, {"accuracy.json": json.dumps(result, indent=2, allow_nan=False) + "\n"})
    return result
