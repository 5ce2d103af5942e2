"""A solution in the formats other tools read. See docs/formats.md.

    python -m aerotri_core export orthority RESULT_DIR --out DIR [--project PROJECT.toml]
    python -m aerotri_core export applanix  RESULT_DIR --out DIR
    python -m aerotri_core export odm-geo   RESULT_DIR --out DIR

``RESULT_DIR`` is the ``--out`` folder of a run (photos.csv, report.json). Python::

    write_orthority(solution, out_dir, project=None)   # exterior.csv + exterior.prj [+ interior.yaml]
    write_applanix(solution, out_dir)                  # exterior_applanix.txt
    write_odm_geo(solution, out_dir)                   # geo.txt

Angles. aerotri's photos.csv gives omega, phi, kappa of R_image_from_local (A = Aκ·Aφ·Aω,
image ∝ A (X − C)) relative to east-north-up at the project origin. orthority and Applanix
give omega, phi, kappa of R_camera_to_world = Rx(ω)·Ry(φ)·Rz(κ) (PATB camera axes: x right,
y up, z back — ours) relative to the axes of the *projected CRS* at the camera. Since
Aω = Rx(ω)ᵀ, Aφ = Ry(φ)ᵀ, Aκ = Rz(κ)ᵀ, the same three numbers mean the same matrix in both
conventions; only the reference axes differ. With J = ∂(E, N, H)/∂(local x, y, z) at the camera
and U its rotation part (polar decomposition J = U·P), the exported angles are those of
A_grid = A_local · Uᵀ. U is exactly the grid convergence times the change of the vertical
between the origin and the camera; P holds the projection's scale factor, which no
omega-phi-kappa can carry (orthority treats the projected CRS as Cartesian).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
import warnings
from pathlib import Path

import numpy as np

from ..geometry import rotation
from ..errors import InputError
from ..atomic import write_text_files
from ..solution import Solution

JACOBIAN_STEP_M = 5.0
APPLANIX_UNITS = "(position in Meters, orientation in Degrees, lat, long in Deg)"
APPLANIX_COLUMNS = ["ID", "# EVENT", "TIME(s)", "EASTING", "NORTHING", "ELLIPSOID HEIGHT", "OMEGA", "PHI", "KAPPA"]
ORTHORITY_COLUMNS = ["filename", "x", "y", "z", "omega", "phi", "kappa"]


# ---------------------------------------------------------------------------------------
# a result folder as a Solution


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
                    crs_wkt=_wkt(crs), points=points, photos=photos, report=report)


def _check_counts(d: Path, report: dict, photos: list, points: list) -> None:
    """photos.csv and points.csv must hold as many rows as report.json says were solved (a table cut
    short, or from another run, would export fewer photos than the result has)."""
    counts = report.get("counts") if isinstance(report.get("counts"), dict) else {}
    for name, rows in (("photos", photos), ("points", points)):
        want = counts.get(name)
        if name == "points" and not (d / "points.csv").exists():
            continue
        if isinstance(want, int) and not isinstance(want, bool) and len(rows) != want:
            raise InputError(f"{d / (name + '.csv')}: {len(rows)} {name} but report.json records {want}; "
                             f"the table is incomplete or from another run: run the project again")


def _typed(row: dict) -> dict:
    text_cols = {"photo", "point", "type", "strip"}
    return {k: (v if k in text_cols else _float(v)) for k, v in row.items()}


def _wkt(crs: str) -> str:
    if crs.strip().upper() == "LOCAL":
        return ""
    return _crs(crs).to_wkt()


def _crs(crs: str):
    import pyproj

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise InputError(f"the project CRS {crs!r} is not one pyproj reads: {exc}") from None


# ---------------------------------------------------------------------------------------
# angles relative to the projected CRS's axes


def _frame(solution: Solution):
    from ..geometry.frames import LocalFrame

    origin = solution.report.get("origin") or {}
    try:
        enh = np.array([float(origin["E"]), float(origin["N"]), float(origin["H"])])
    except (KeyError, TypeError, ValueError):
        raise InputError("the solution's report has no project origin (report['origin'] E, N, H)") from None
    return LocalFrame(solution.crs, enh)


def _check_projected(solution: Solution, fmt: str) -> None:
    if solution.crs.strip().upper() == "LOCAL":
        return
    c = _crs(solution.crs)
    horizontal = c.sub_crs_list[0] if c.is_compound else c
    if not horizontal.is_projected:
        raise InputError(f"{fmt} needs a projected CRS (easting, northing in metres); the project CRS "
                         f"{solution.crs!r} is {'geographic' if horizontal.is_geographic else 'not projected'}")


def polar_rotation(j: np.ndarray) -> np.ndarray:
    """The rotation U of J = U·P (P symmetric positive definite), for (..., 3, 3)."""
    w, _, vt = np.linalg.svd(j)
    d = np.sign(np.linalg.det(w @ vt))
    w = w.copy()
    w[..., :, -1] *= d[..., None]
    return w @ vt


def grid_rotations(frame, local_xyz: np.ndarray, step_m: float = JACOBIAN_STEP_M) -> np.ndarray:
    """U (N×3×3): the rotation from the local east-north-up axes at the project origin to the
    axes of the project CRS (easting, northing, height) at each position, from the central
    difference Jacobian of ``frame.crs_from_local`` and its polar decomposition."""
    xyz = np.atleast_2d(np.asarray(local_xyz, dtype=float))
    if frame.is_local:
        return np.broadcast_to(np.eye(3), (len(xyz), 3, 3)).copy()
    j = np.empty((len(xyz), 3, 3))
    for k in range(3):
        e = np.zeros(3)
        e[k] = step_m
        j[:, :, k] = (frame.crs_from_local(xyz + e) - frame.crs_from_local(xyz - e)) / (2 * step_m)
    return polar_rotation(j)


def grid_angles_deg(solution: Solution) -> np.ndarray:
    """omega, phi, kappa (degrees, N×3) of every photo relative to the projected CRS's axes at
    the camera, in the convention R_camera_to_world = Rx(ω)·Ry(φ)·Rz(κ) (orthority, Applanix)."""
    if not solution.photos:
        return np.zeros((0, 3))
    frame = _frame(solution)
    enh = np.array([[p["E"], p["N"], p["H"]] for p in solution.photos], dtype=float)
    opk = np.radians(np.array([[p["omega_deg"], p["phi_deg"], p["kappa_deg"]] for p in solution.photos]))
    a_local = rotation.matrix(opk[:, 0], opk[:, 1], opk[:, 2])
    u = grid_rotations(frame, frame.local_from_crs(enh))
    a_grid = a_local @ np.swapaxes(u, 1, 2)
    return np.degrees(rotation.angles(a_grid))


# ---------------------------------------------------------------------------------------
# writers


def _num(v: float, decimals: int) -> str:
    return "" if not math.isfinite(v) else f"{v:.{decimals}f}"


def orthority_exterior_csv(solution: Solution, photo_camera: dict[str, str] | None = None) -> str:
    """orthority's CSV exterior parameters: ``filename,x,y,z,omega,phi,kappa[,camera]``, degrees."""
    _check_projected(solution, "orthority")
    angles = grid_angles_deg(solution)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ORTHORITY_COLUMNS + (["camera"] if photo_camera else []))
    for p, a in zip(solution.photos, angles):
        row = [p["photo"], _num(p["E"], 6), _num(p["N"], 6), _num(p["H"], 6), *(_num(v, 10) for v in a)]
        w.writerow(row + ([photo_camera.get(p["photo"], "")] if photo_camera else []))
    return buf.getvalue()


def prj_text(solution: Solution) -> str | None:
    """The CRS as WKT for a ``.prj`` file (WKT1 as GDAL writes it where it can express the CRS,
    else WKT2); None for LOCAL."""
    if solution.crs.strip().upper() == "LOCAL":
        return None
    c = _crs(solution.crs)
    try:
        return c.to_wkt("WKT1_GDAL")
    except Exception:  # pyproj raises CRSError or returns None for CRSs WKT1 cannot hold
        pass
    return c.to_wkt("WKT2_2019")


def _yaml_float(v: float) -> str:
    """A float PyYAML (YAML 1.1) reads back as a float: a dot before any exponent."""
    s = repr(float(v))
    if "e" in s and "." not in s.split("e")[0]:
        s = s.replace("e", ".0e")
    return s


def orthority_interior_yaml(cameras: dict, source: str = "") -> str:
    """orthority's YAML interior parameters for aerotri cameras (digital cameras only).

    ``pinhole`` without distortion, else ``brown`` with coefficients converted exactly from
    ``dr = k0 r + k1 r³ + k2 r⁵ + k3 r⁷`` and decentering p1, p2 (see docs/formats.md); a
    radial calibration table is fitted by those coefficients first (the fit's largest error
    is written beside it).
    """
    from ..project import CameraKind

    lines = [f"# orthority interior parameters written by aerotri{' from ' + source if source else ''}"]
    for name, cam in cameras.items():
        if cam.kind != CameraKind.DIGITAL:
            raise InputError(f"camera {name!r} is not a digital camera (pixel_size_mm and image_size_px); orthority "
                             f"needs pixel images: export the interior parameters of scanned film by hand")
        lines += [f"{json.dumps(str(name))}:"] + [f"  {line}" for line in _interior_lines(cam)]
    return "\n".join(lines) + "\n"


def _interior_lines(cam) -> list[str]:
    w, h = cam.image_size_px
    s = cam.pixel_size_mm
    f = cam.focal_length_mm
    k, fit_um = _radial_k(cam, math.hypot(w * s, h * s) / 2.0)
    p = cam.decentering_p if cam.decentering_p is not None else np.zeros(2)
    scale = 1.0 + k[0]
    size_mm = max(w, h) * s
    out = [f"type: {'brown' if np.any(k) or np.any(p) else 'pinhole'}", f"im_size: [{w}, {h}]",
           f"focal_len: {_yaml_float(f * scale)}",
           f"sensor_size: [{_yaml_float(w * s)}, {_yaml_float(h * s)}]",
           f"cx: {_yaml_float(cam.principal_point_mm[0] / size_mm)}",
           f"cy: {_yaml_float(-cam.principal_point_mm[1] / size_mm)}"]
    if np.any(k) or np.any(p):
        out += [f"k1: {_yaml_float(k[1] * f**2 / scale)}", f"k2: {_yaml_float(k[2] * f**4 / scale)}",
                f"p1: {_yaml_float(-p[1] * f / scale)}", f"p2: {_yaml_float(p[0] * f / scale)}",
                f"k3: {_yaml_float(k[3] * f**6 / scale)}"]
    if fit_um is not None:
        out.append(f"# radial table fitted by k0..k3: largest difference {fit_um:.3f} um up to the image corner")
    return out


def _radial_k(cam, r_max_mm: float) -> tuple[np.ndarray, float | None]:
    """(k0, k1, k2, k3) of dr = k0 r + k1 r³ + k2 r⁵ + k3 r⁷, and the fit error (µm) for a table."""
    k = np.zeros(4)
    if cam.radial_k is not None:
        k[: len(cam.radial_k)] = cam.radial_k
        return k, None
    if cam.radial_radius_mm is None:
        return k, None
    from ..imaging.refine import radial_distortion_mm

    r = np.linspace(0.0, r_max_mm, 400)
    dr = radial_distortion_mm(cam, r)
    a = np.column_stack([r, r**3, r**5, r**7])
    scale = np.array([r_max_mm, r_max_mm**3, r_max_mm**5, r_max_mm**7])
    sol, *_ = np.linalg.lstsq(a / scale, dr, rcond=None)
    k = sol / scale
    return k, float(np.abs(a @ k - dr).max() * 1000.0)


def applanix_text(solution: Solution) -> str:
    """An Applanix (POSPac / POSEO) style exterior orientation file, tab-separated:
    ``ID, # EVENT, TIME(s), EASTING, NORTHING, ELLIPSOID HEIGHT, OMEGA, PHI, KAPPA[, LAT, LONG]``."""
    _check_projected(solution, "the Applanix format")
    angles = grid_angles_deg(solution)
    enh = np.array([[p["E"], p["N"], p["H"]] for p in solution.photos], dtype=float).reshape(-1, 3)
    geodetic = None
    if solution.crs.strip().upper() != "LOCAL" and len(enh):
        geodetic = _frame(solution).geodetic_from_crs(enh)  # lon, lat, ellipsoidal h
    lines = [APPLANIX_UNITS, "\t".join(APPLANIX_COLUMNS + (["LAT", "LONG"] if geodetic is not None else []))]
    for i, (p, a) in enumerate(zip(solution.photos, angles)):
        h = geodetic[i, 2] if geodetic is not None else p["H"]
        row = [p["photo"], str(i + 1), "0.000", _num(p["E"], 4), _num(p["N"], 4), _num(h, 4),
               *(_num(v, 8) for v in a)]
        if geodetic is not None:
            row += [_num(geodetic[i, 1], 10), _num(geodetic[i, 0], 10)]
        lines.append("\t".join(row))
    return "\n".join(lines) + "\n"


def odm_geo_text(solution: Solution) -> str:
    """OpenDroneMap's geo.txt: the CRS line, then ``image x y z 0 0 0 horz_acc vert_acc``
    (angles 0: "not available" to ODM; accuracies from the adjusted sigmas, when estimated)."""
    if solution.crs.strip().upper() == "LOCAL":
        raise InputError("geo.txt needs a geodetic CRS; this project's CRS is LOCAL")
    c = _crs(solution.crs)
    epsg = c.to_epsg()
    lines = [f"EPSG:{epsg}" if epsg else c.to_proj4()]
    for p in solution.photos:
        row = [p["photo"], _num(p["E"], 6), _num(p["N"], 6), _num(p["H"], 6)]
        se, sn, sh = (p.get(k, math.nan) for k in ("sigma_E", "sigma_N", "sigma_H"))
        if all(math.isfinite(v) for v in (se, sn, sh)):
            row += ["0", "0", "0", _num(math.sqrt((se * se + sn * sn) / 2.0), 6), _num(sh, 6)]
        lines.append(" ".join(row))
    return "\n".join(lines) + "\n"


def _write(out_dir, files: dict[str, str]) -> list[Path]:
    """Write ``{name: text}`` atomically: into a staging folder first, then renamed."""
    return write_text_files(out_dir, files, prefix=".aerotri-export-")


def write_orthority(solution: Solution, out_dir, project=None) -> list[Path]:
    """exterior.csv and exterior.prj (the CRS as WKT; none for LOCAL) and, with the project
    (a :class:`~aerotri_core.project.Project`), interior.yaml and the camera column."""
    photo_camera = dict(project.photo_camera) if project is not None else None
    files = {"exterior.csv": orthority_exterior_csv(solution, photo_camera)}
    prj = prj_text(solution)
    if prj is not None:
        files["exterior.prj"] = prj + "\n"
    if project is not None:
        used = {c: project.cameras[c] for c in dict.fromkeys(photo_camera.values())}
        files["interior.yaml"] = orthority_interior_yaml(used, Path(project.path).name)
    return _write(out_dir, files)


def write_applanix(solution: Solution, out_dir) -> list[Path]:
    return _write(out_dir, {"exterior_applanix.txt": applanix_text(solution)})


def write_odm_geo(solution: Solution, out_dir) -> list[Path]:
    return _write(out_dir, {"geo.txt": odm_geo_text(solution)})


# ---------------------------------------------------------------------------------------
# readers (round trips, and for users who have such files)


def read_orthority_exterior(path) -> list[dict]:
    """The rows of an orthority CSV exterior file with a header: filename, x, y, z, omega, phi,
    kappa as floats (degrees), camera if present."""
    from ..project.tables import read_table

    t = read_table(Path(path), ORTHORITY_COLUMNS, "orthority exterior")
    out = []
    for i, row in enumerate(t.rows):
        r = {"filename": t.text(i, "filename"), **{c: t.number(i, c) for c in ORTHORITY_COLUMNS[1:]}}
        if "camera" in row:
            r["camera"] = row["camera"]
        out.append(r)
    return out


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


# ---------------------------------------------------------------------------------------
# command line


FORMATS = {"orthority": write_orthority, "applanix": write_applanix, "odm-geo": write_odm_geo}


def main(argv: list[str] | None = None) -> int:
    """``python -m aerotri_core export FORMAT RESULT_DIR --out DIR [--project PROJECT.toml]``."""
    ap = argparse.ArgumentParser(prog="python -m aerotri_core export",
                                 description="Write a solution in another tool's format (docs/formats.md).")
    ap.add_argument("format", choices=list(FORMATS), metavar="FORMAT", help=", ".join(FORMATS))
    ap.add_argument("result", metavar="RESULT_DIR", help="the --out folder of a run")
    ap.add_argument("--out", required=True, help="folder to write into")
    ap.add_argument("--project", help="the project file (orthority: interior.yaml and the camera column)")
    args = ap.parse_args(list(sys.argv[2:] if argv is None else argv))
    solution = solution_from_results(args.result)
    if args.format == "orthority":
        project = None
        if args.project:
            from ..project import read_project

            project = read_project(args.project)
        written = write_orthority(solution, args.out, project)
    else:
        written = FORMATS[args.format](solution, args.out)
    print(f"export {args.format}: wrote {', '.join(p.name for p in written)} to {args.out}", file=sys.stderr)
    return 0


__all__ = ["write_orthority", "write_applanix", "write_odm_geo", "solution_from_results", "grid_angles_deg",
           "orthority_exterior_csv", "orthority_interior_yaml", "applanix_text", "odm_geo_text",
           "read_orthority_exterior", "read_applanix"]
