"""orthority: exterior.csv (+ exterior.prj) and interior.yaml, to orthorectify the photos.

``filename,x,y,z,omega,phi,kappa[,camera]`` with angles relative to the projected CRS's axes
(see :mod:`.grid`), the CRS as WKT beside it, and the cameras as orthority's ``pinhole`` or
``brown`` models (digital cameras only). See docs/formats.md.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.crs import prj_text, require_projected
from ..solution import Solution
from .grid import fixed, grid_angles_deg

ORTHORITY_COLUMNS = ["filename", "x", "y", "z", "omega", "phi", "kappa"]


def orthority_exterior_csv(solution: Solution, photo_camera: dict[str, str] | None = None) -> str:
    """orthority's CSV exterior parameters: ``filename,x,y,z,omega,phi,kappa[,camera]``, degrees."""
    require_projected(solution.crs, "orthority")
    angles = grid_angles_deg(solution)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(ORTHORITY_COLUMNS + (["camera"] if photo_camera else []))
    for p, a in zip(solution.photos, angles):
        row = [p["photo"], fixed(p["E"], 6), fixed(p["N"], 6), fixed(p["H"], 6), *(fixed(v, 10) for v in a)]
        w.writerow(row + ([photo_camera.get(p["photo"], "")] if photo_camera else []))
    return buf.getvalue()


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


class OrthorityExporter:
    name = "orthority"
    summary = "orthority exterior.csv + exterior.prj [+ interior.yaml with the project]"
    uses_project = True

    def files(self, solution: Solution, project=None) -> dict[str, str]:
        """exterior.csv and exterior.prj (the CRS as WKT; none for LOCAL) and, with the project
        (a :class:`~aerotri_core.project.Project`), interior.yaml and the camera column."""
        photo_camera = dict(project.photo_camera) if project is not None else None
        out = {"exterior.csv": orthority_exterior_csv(solution, photo_camera)}
        prj = prj_text(solution.crs)
        if prj is not None:
            out["exterior.prj"] = prj + "\n"
        if project is not None and photo_camera is not None:  # photo_camera: the project's
            used = {c: project.cameras[c] for c in dict.fromkeys(photo_camera.values())}
            out["interior.yaml"] = orthority_interior_yaml(used, Path(project.path).name)
        return out


EXPORTER = OrthorityExporter()
