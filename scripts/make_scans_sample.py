#!/usr/bin/env python3
"""Regenerate ``resources/sample_scans/``: a scans-first project as an archive's operator receives
it — four film scans, the camera's calibration certificate, the flight index, a surveyor's ground
control and a DEM; no project file, no image-point, fiducial or control table (``aerotri new``
and the comparator make them). ``make sample-scans`` runs it.

The scans are rendered by ``aerotri simulate --render`` at 300 µm (800 × 800 px each, a few
hundred kB), turned and mirrored on the scanner as a real roll may be; the truth of the render
goes to ``truth/`` (small tables: the marks and points in scan pixels, the photos' poses), for
the tests and the desktop session's driver, never read by aerotri itself.
"""

from __future__ import annotations

import csv
import random
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import tomllib

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "resources" / "sample_scans"
SEED = 27
RESOLUTION_UM = 300.0
ORIENTATIONS = "0,90m,180,270"
INDEX_SIGMA_M = 30.0  # how far the index map's centres are off (m, per coordinate)
MARK_MM = 4.8  # the render's mark at 300 µm (16 px): the certificate's "crosses of 4.8 mm"


def _read(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _write(path: Path, header: list[str], rows) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)


def _geojson(path: Path, rows: list[dict], crs: str) -> None:
    """The survey as a point layer a QGIS user adds as it is (GeoJSON with its CRS named)."""
    import json

    code = crs.split(":")[-1]
    features = [{"type": "Feature", "properties": {"point": r["point"], "H": float(r["H"]), "type": r["type"]},
                 "geometry": {"type": "Point", "coordinates": [float(r["E"]), float(r["N"])]}} for r in rows]
    path.write_text(json.dumps({"type": "FeatureCollection", "name": "ground_control",
                                "crs": {"type": "name", "properties": {"name": f"urn:ogc:def:crs:EPSG::{code}"}},
                                "features": features}, indent=1) + "\n", encoding="utf-8")


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        sim = Path(tmp) / "sim"
        proc = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(sim), "--photos", "4",
                               "--seed", str(SEED), "--noise-um", "3", "--render", "--scan-resolution-um",
                               str(RESOLUTION_UM), "--scan-orientations", ORIENTATIONS, "--name",
                               "Archive roll 7 (simulated)"], cwd=REPO, capture_output=True, text=True)
        if proc.returncode != 0:
            print(proc.stderr, file=sys.stderr)
            return proc.returncode
        if OUT.exists():
            shutil.rmtree(OUT)
        (OUT / "calibration").mkdir(parents=True)
        (OUT / "truth").mkdir()
        shutil.copytree(sim / "scans", OUT / "scans")
        shutil.copy2(sim / "dem.tif", OUT / "dem.tif")
        doc = tomllib.loads((sim / "project.toml").read_text(encoding="utf-8"))
        cam = doc["camera"]
        _write(OUT / "calibration" / "fiducials_mm.csv", ["mark", "x_mm", "y_mm"],
               [[k, *v] for k, v in cam["fiducials_mm"].items()])
        _write(OUT / "calibration" / "distortion.csv", ["radius_mm", "distortion_um"],
               zip(cam["radial_distortion_radius_mm"], cam["radial_distortion_um"]))
        pp = cam["principal_point_mm"]
        (OUT / "calibration" / "certificate.txt").write_text(
            "Camera calibration certificate (simulated)\n"
            f"calibrated focal length: {cam['focal_length_mm']} mm\n"
            f"principal point of best symmetry: x = {pp[0]} mm, y = {pp[1]} mm (from the fiducial centre)\n"
            f"fiducial marks: crosses, {MARK_MM} mm; calibrated coordinates in fiducials_mm.csv\n"
            "radial distortion: distortion.csv (radius on the film, mm; distortion, µm, positive outward)\n",
            encoding="utf-8")
        rng = random.Random(SEED)
        truth_photos = _read(sim / "truth_photos.csv")
        _write(OUT / "flight_index.csv", ["photo", "E", "N", "H"],
               [[r["photo"], round(float(r["E"]) + rng.gauss(0, INDEX_SIGMA_M)),
                 round(float(r["N"]) + rng.gauss(0, INDEX_SIGMA_M)), round(float(r["H"]), -1)]
                for r in truth_photos])
        control = _read(sim / "control.csv")
        _write(OUT / "ground_control.csv", ["point", "E", "N", "H", "type"],
               [[r["point"], r["E"], r["N"], r["H"], r["type"]] for r in control])
        _geojson(OUT / "ground_control.geojson", control, doc["project"]["crs"])
        for name in ("truth_image_points_px.csv", "truth_fiducials_px.csv", "truth_photos.csv", "truth_points.csv",
                     "truth_scans.csv"):
            shutil.copy2(sim / name, OUT / "truth" / name)
        strip = doc["strip"]
        (OUT / "truth" / "flight.txt").write_text(
            f"flying height {strip['flying_height_m']} m, mean ground height {strip['ground_height_m']} m, "
            f"CRS {doc['project']['crs']}\n", encoding="utf-8")
    size = sum(p.stat().st_size for p in OUT.rglob("*") if p.is_file())
    print(f"{OUT}: {size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
