"""Reading the self-calibration and datum keys of a project (issue 17).

``[adjustment] calibrate``: the camera parameters the bundle estimates, either a list for
every camera of the project::

    calibrate = ["focal_length", "principal_point", "k1", "k2", "k3", "p1", "p2"]

or a table by camera name (``default`` is the single ``[camera]``, other names are those of
``[cameras.NAME]``); a camera not listed stays fixed::

    calibrate = { aerial = ["focal_length"], drone = ["focal_length", "k1", "k2"] }

``[camera.calibration_sigma]`` (or ``[cameras.NAME.calibration_sigma]``): a-priori standard
deviations of the nominal values (weighted observations of them), keys ``focal_length_mm``,
``principal_point_mm`` (both coordinates), ``k1`` (mm⁻²), ``k2`` (mm⁻⁴), ``k3`` (mm⁻⁶),
``p1``, ``p2`` (mm⁻¹). Without one a calibrated parameter is free.

``[adjustment] datum``: ``"control"`` (default: control points, GNSS positions) or
``"inner"`` (a free network: minimum-trace inner constraints over the points, the results
relative to their centroid), with an optional scale from one distance:
``scale_points = ["A", "B"]`` and ``scale_distance_m``.
"""

from __future__ import annotations

import math

from ..errors import InputError

# the names of [adjustment] calibrate → the bundle's parameters (imaging.forward.CAMERA_PARAMS)
CALIBRATE_NAMES = {
    "focal_length": ("focal_length_mm",),
    "principal_point": ("principal_point_x_mm", "principal_point_y_mm"),
    "k1": ("k1",), "k2": ("k2",), "k3": ("k3",), "p1": ("p1",), "p2": ("p2",),
}
SIGMA_KEYS = {
    "focal_length_mm": ("focal_length_mm",),
    "principal_point_mm": ("principal_point_x_mm", "principal_point_y_mm"),
    "k1": ("k1",), "k2": ("k2",), "k3": ("k3",), "p1": ("p1",), "p2": ("p2",),
}
ORDER = ("focal_length_mm", "principal_point_x_mm", "principal_point_y_mm", "k1", "k2", "k3", "p1", "p2")


def _names(value, where: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise InputError(f"{where} should be a list of camera parameters "
                         f"({', '.join(CALIBRATE_NAMES)}), got {value!r}")
    out: list[str] = []
    for v in value:
        if v not in CALIBRATE_NAMES:
            from .schema import nearest
            guess = nearest(v, CALIBRATE_NAMES)
            hint = f"; did you mean {guess!r}?" if guess else f"; known: {', '.join(CALIBRATE_NAMES)}"
            raise InputError(f"{where}: unknown camera parameter {v!r}{hint}")
        out += [n for n in CALIBRATE_NAMES[v] if n not in out]
    return tuple(n for n in ORDER if n in out)


def read_calibrate(data: dict, cameras: dict, file: str) -> dict[str, tuple[str, ...]]:
    """``[adjustment] calibrate`` → {camera name: parameters}, checked against the cameras."""
    value = data.get("calibrate")
    where = f"{file}: [adjustment] calibrate"
    if value is None:
        return {}
    if isinstance(value, list):
        names = _names(value, where)
        out = {c: names for c in cameras} if names else {}
    elif isinstance(value, dict):
        out = {}
        for cname, v in value.items():
            if cname not in cameras:
                raise InputError(f"{where}: camera {cname!r} is not defined; cameras are {', '.join(cameras)}")
            names = _names(v, f"{where}.{cname}")
            if names:
                out[str(cname)] = names
    else:
        raise InputError(f"{where} should be a list of camera parameters or a table by camera, got {value!r}")
    for cname, names in out.items():
        cam = cameras[cname]
        if cam.radial_radius_mm is not None and any(n in names for n in ("k1", "k2", "k3")):
            raise InputError(f"{where}: camera {cname!r} gives its radial distortion as a table; k1..k3 can be "
                             "calibrated with radial_distortion_k only")
    return out


def read_calibration_sigma(data, section: str, file: str) -> dict[str, float]:
    """``[camera.calibration_sigma]`` → {parameter: a-priori sigma}."""
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise InputError(f"{file}: [{section}.calibration_sigma] must be a table, got {data!r}")
    out: dict[str, float] = {}
    for key, v in data.items():
        where = f"{file}: [{section}.calibration_sigma] {key}"
        if key not in SIGMA_KEYS:
            from .schema import nearest
            guess = nearest(str(key), SIGMA_KEYS)
            hint = f"; did you mean {guess!r}?" if guess else f"; known: {', '.join(SIGMA_KEYS)}"
            raise InputError(f"{file}: unknown key in [{section}.calibration_sigma]: {key!r}{hint}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise InputError(f"{where} should be a positive number, got {v!r}")
        for n in SIGMA_KEYS[key]:
            out[n] = float(v)
    return out


def read_datum(data: dict, file: str) -> tuple[str, tuple[str, str] | None, float]:
    """``datum``, ``scale_points``, ``scale_distance_m`` of [adjustment]."""
    datum = data.get("datum", "control")
    if datum not in ("control", "inner"):
        raise InputError(f"{file}: [adjustment] datum must be \"control\" or \"inner\", got {datum!r}")
    pts = data.get("scale_points")
    dist = data.get("scale_distance_m")
    if (pts is None) != (dist is None):
        raise InputError(f"{file}: [adjustment] scale_points and scale_distance_m go together")
    if pts is None:
        return datum, None, math.nan
    if not (isinstance(pts, list) and len(pts) == 2 and all(isinstance(p, (str, int)) for p in pts)
            and str(pts[0]) != str(pts[1])):
        raise InputError(f"{file}: [adjustment] scale_points should be two different point ids, got {pts!r}")
    if isinstance(dist, bool) or not isinstance(dist, (int, float)) or not math.isfinite(dist) or dist <= 0:
        raise InputError(f"{file}: [adjustment] scale_distance_m should be a positive number, got {dist!r}")
    if datum != "inner":
        raise InputError(f"{file}: [adjustment] scale_points and scale_distance_m need datum = \"inner\"")
    return datum, (str(pts[0]), str(pts[1])), float(dist)
