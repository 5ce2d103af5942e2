"""Reading and checking project.toml and its tables (docs/format.md §2–3).

``read_project(path)`` returns a :class:`Project` whose ids are resolved and whose values
are typed and checked; every problem a user can cause is an :class:`InputError` naming
the file, the key or line, and what was expected.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from ..errors import InputError
from .document import load_document
from .fiducial_mark import read_fiducial_mark
from .model import (
    IO_MODELS,
    Camera,
    CameraKind,
    Control,
    ControlType,
    FiducialMarks,
    ImagePoints,
    Options,
    PhotoInfo,
    Project,
    Strip,
    Weights,
    group_rows,
)
from .schema import check_keys
from .selfcal import read_calibrate, read_calibration_sigma, read_datum
from .tables import Table, _Numbers, check_id, read_table

# ---------------------------------------------------------------------------------------
# TOML helpers


class _Section:
    """A TOML table with typed getters whose errors name the file and the key."""

    def __init__(self, data: dict, name: str, file: str):
        if not isinstance(data, dict):
            raise InputError(f"{file}: [{name}] must be a table, got {type(data).__name__}")
        self.data, self.name, self.file = data, name, file

    def _where(self, key: str) -> str:
        return f"{self.file}: [{self.name}] {key}"

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default=None, positive: bool = False) -> float:
        if key not in self.data:
            if default is None:
                raise InputError(f"{self._where(key)} is missing; a number was expected")
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"{self._where(key)} should be a number, got {v!r}")
        if positive and v <= 0:
            raise InputError(f"{self._where(key)} must be positive, got {v!r}")
        return float(v)

    def vector(self, key: str, n: int | None = None, default=None) -> np.ndarray | None:
        if key not in self.data:
            return default
        v = self.data[key]
        if not isinstance(v, list) or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
        ):
            raise InputError(f"{self._where(key)} should be a list of numbers, got {v!r}")
        if n is not None and len(v) != n:
            raise InputError(f"{self._where(key)} should have {n} numbers, got {len(v)}")
        return np.array(v, dtype=float)

    def text(self, key: str, default=None, choices=None) -> str:
        if key not in self.data:
            if default is None:
                raise InputError(f"{self._where(key)} is missing; a string was expected")
            return default
        v = self.data[key]
        if not isinstance(v, str):
            raise InputError(f"{self._where(key)} should be a string, got {v!r}")
        if choices is not None and v not in choices:
            raise InputError(f"{self._where(key)} must be one of {', '.join(choices)}; got {v!r}")
        return v

    def boolean(self, key: str, default: bool) -> bool:
        v = self.data.get(key, default)
        if not isinstance(v, bool):
            raise InputError(f"{self._where(key)} should be true or false, got {v!r}")
        return v

    def ids(self, key: str) -> list[str]:
        v = self.data.get(key)
        if not isinstance(v, list) or not v:
            raise InputError(f"{self._where(key)} should be a non-empty list of photo ids, got {v!r}")
        if not all(isinstance(x, (int, str)) and not isinstance(x, bool) for x in v):
            raise InputError(f"{self._where(key)}: photo ids must be strings, got {v!r}")
        out = [str(x) for x in v]
        for x in out:
            check_id(x, self._where(key))
        return out


def _read_camera(sec: _Section) -> Camera:
    f = sec.number("focal_length_mm", positive=True)
    pp = sec.vector("principal_point_mm", 2, default=np.zeros(2))
    fid = sec.data.get("fiducials_mm")
    fiducials: dict[str, np.ndarray] = {}
    if fid is not None:
        fs = _Section(fid, f"{sec.name}.fiducials_mm", sec.file)
        for k in fs.data:
            fiducials[str(k)] = fs.vector(k, 2)
    pixel = sec.number("pixel_size_mm", default=math.nan)
    if fiducials and math.isfinite(pixel):
        raise InputError(f"{sec.file}: [{sec.name}] has both fiducials_mm and pixel_size_mm; give one")
    if fiducials:
        kind = CameraKind.FILM
        if len(fiducials) < 2:
            raise InputError(f"{sec.file}: [{sec.name}.fiducials_mm] needs at least 2 marks, got {len(fiducials)}")
    elif math.isfinite(pixel):
        kind = CameraKind.DIGITAL
        if pixel <= 0:
            raise InputError(f"{sec.file}: [{sec.name}] pixel_size_mm must be positive, got {pixel}")
    else:
        kind = CameraKind.PHOTO_MM
    size = sec.vector("image_size_px", 2)
    if kind == CameraKind.DIGITAL and size is None:
        raise InputError(f"{sec.file}: [{sec.name}] image_size_px = [columns, rows] is needed with pixel_size_mm")
    io = sec.text("interior_orientation", "affine", choices=list(IO_MODELS))
    r_tab = sec.vector("radial_distortion_radius_mm")
    dr_tab = sec.vector("radial_distortion_um")
    if (r_tab is None) != (dr_tab is None):
        raise InputError(
            f"{sec.file}: [{sec.name}] radial_distortion_radius_mm and radial_distortion_um go together"
        )
    if r_tab is not None:
        assert dr_tab is not None  # checked above: the two go together
        if len(r_tab) != len(dr_tab) or len(r_tab) < 2:
            raise InputError(
                f"{sec.file}: [{sec.name}] the radial distortion table needs ≥ 2 radii with as many values; "
                f"got {len(r_tab)} radii and {len(dr_tab)} values"
            )
        if np.any(np.diff(r_tab) <= 0) or r_tab[0] < 0:
            raise InputError(f"{sec.file}: [{sec.name}] radial_distortion_radius_mm must increase from ≥ 0")
    k = sec.vector("radial_distortion_k")
    if k is not None and r_tab is not None:
        raise InputError(f"{sec.file}: [{sec.name}] give radial distortion as a table or as k, not both")
    if k is not None and not 1 <= len(k) <= 4:
        raise InputError(f"{sec.file}: [{sec.name}] radial_distortion_k takes 1 to 4 coefficients, got {len(k)}")
    return Camera(
        name=sec.name.split(".", 1)[-1],
        focal_length_mm=f,
        principal_point_mm=pp,
        kind=kind,
        interior_orientation=io,
        fiducials_mm=fiducials,
        pixel_size_mm=pixel,
        image_size_px=(int(size[0]), int(size[1])) if size is not None else (0, 0),
        radial_radius_mm=r_tab,
        radial_dr_um=dr_tab,
        radial_k=k,
        decentering_p=sec.vector("decentering_p", 2),
        calibration_sigma=read_calibration_sigma(sec.data.get("calibration_sigma"), sec.name, sec.file),
        fiducial_mark=read_fiducial_mark(sec.data.get("fiducial_mark"), sec.name, sec.file, fiducials),
    )


def _read_strip(sec: _Section, default_name: str) -> Strip:
    name = str(sec.data.get("name", default_name))
    check_id(name, f"{sec.file}: [{sec.name}] name")
    strip = Strip(
        name=name,
        photos=sec.ids("photos"),
        flying_height_m=sec.number("flying_height_m"),
        ground_height_m=sec.number("ground_height_m", default=0.0),
    )
    _check_strip_heights(sec, strip)
    return strip


def read_cameras(doc: dict, file: str) -> dict[str, Camera]:
    """The cameras of a project document: ``[camera]`` (named "default") and ``[cameras.NAME]``."""
    cameras: dict[str, Camera] = {}
    if "camera" in doc:
        cameras["default"] = _read_camera(_Section(doc["camera"], "camera", file))
    for cname, cdata in doc.get("cameras", {}).items():
        cameras[str(cname)] = _read_camera(_Section(cdata, f"cameras.{cname}", file))
    if not cameras:
        raise InputError(f"{file}: no [camera] table; the camera's focal_length_mm at least is needed")
    return cameras


def read_strips(doc: dict, file: str) -> list[Strip]:
    """The strips of a project document (``[strip]`` or ``[[strips]]``), each photo in one strip only."""
    if "strip" in doc and "strips" in doc:
        raise InputError(f"{file}: give either [strip] or [[strips]], not both")
    if "strip" in doc:
        strips = [_read_strip(_Section(doc["strip"], "strip", file), "strip")]
    elif "strips" in doc:
        if not isinstance(doc["strips"], list):
            raise InputError(f"{file}: strips must be an array of tables [[strips]]")
        strips = [_read_strip(_Section(s, f"strips #{i + 1}", file), f"S{i + 1}") for i, s in enumerate(doc["strips"])]
    else:
        raise InputError(f"{file}: no [strip] or [[strips]]: the photos in flight order are needed")
    seen: dict[str, str] = {}
    for s in strips:
        for p in s.photos:
            if p in seen:
                raise InputError(f"{file}: photo {p!r} is listed twice (strips {seen[p]!r} and {s.name!r})")
            seen[p] = s.name
    if len({s.name for s in strips}) != len(strips):
        raise InputError(f"{file}: strip names must be unique")
    return strips


def read_project(path, method: str | None = None) -> Project:
    """Read and check a project file and its tables."""
    path = Path(path)
    doc = load_document(path)
    file = path.name
    check_keys(doc, file)
    base = path.parent
    proj = _Section(doc.get("project", {}), "project", file)
    name = proj.text("name", path.stem)
    crs = proj.text("crs")
    method = method or proj.text("method", "strip", choices=["strip", "bundle"])
    if method not in ("strip", "bundle"):
        raise InputError(f"method must be strip or bundle, got {method!r}")

    cameras = read_cameras(doc, file)
    strips = read_strips(doc, file)
    meas = _Section(doc.get("measurements", {}), "measurements", file)
    ctrl_sec = _Section(doc.get("control", {}), "control", file)
    corr = _Section(doc.get("corrections", {}), "corrections", file)
    wsec = _Section(doc.get("weights", {}), "weights", file)
    adj = _Section(doc.get("adjustment", {}), "adjustment", file)
    defaults = Weights()
    weights = Weights(
        image_um=wsec.number("image_um", defaults.image_um, positive=True),
        control_xy_m=wsec.number("control_xy_m", defaults.control_xy_m, positive=True),
        control_h_m=wsec.number("control_h_m", defaults.control_h_m, positive=True),
        gnss_xy_m=wsec.number("gnss_xy_m", defaults.gnss_xy_m, positive=True),
        gnss_h_m=wsec.number("gnss_h_m", defaults.gnss_h_m, positive=True),
        imu_deg=wsec.number("imu_deg", defaults.imu_deg, positive=True),
    )
    degree = adj.data.get("polynomial_degree")
    if degree is not None and (isinstance(degree, bool) or degree not in (0, 1, 2, 3)):
        raise InputError(
            f"{file}: [adjustment] polynomial_degree must be 1, 2 or 3 (0: absolute orientation only), got {degree!r}"
        )
    options = Options(
        refraction=corr.boolean("refraction", True),
        earth_curvature=corr.boolean("earth_curvature", True),
        polynomial_degree=degree,
        reject_blunders=adj.boolean("reject_blunders", False),
        max_iterations=int(adj.number("max_iterations", 20, positive=True)),
        robust=adj.boolean("robust", False),
        interior_tolerance_um=adj.number("interior_tolerance_um", 30.0, positive=True),
        alpha=_alpha(adj),
        calibrate=read_calibrate(adj.data, cameras, file),
    )
    options.datum, options.scale_points, options.scale_distance_m = read_datum(adj.data, file)
    options.level_prior_deg = _level_prior(adj, options.datum)

    photo_info = _read_photos(base, meas, cameras)
    photos = [p for s in strips for p in s.photos]
    photo_camera = {}
    for p in photos:
        cam = photo_info.camera.get(p)
        if cam is None:
            if len(cameras) > 1:
                raise InputError(f"{file}: photo {p!r} has no camera; with several cameras a photos file is needed")
            cam = next(iter(cameras))
        photo_camera[p] = cam

    image_points = _read_image_points(base / meas.text("image_points"))
    fiducials = None
    if any(c.kind == CameraKind.FILM for c in cameras.values()):
        fiducials = _read_fiducials(base / meas.text("fiducial_marks"))
    control = _read_control(base / ctrl_sec.text("file"), weights)

    project = Project(
        path=path, name=name, crs=crs, method=method, cameras=cameras, photo_camera=photo_camera,
        strips=strips, image_points=image_points, fiducials=fiducials, control=control,
        photo_info=photo_info, weights=weights, options=options,
        images=_Section(doc.get("photos", {}), "photos", file).text("images", ""),
    )
    _check(project)
    return project


def _read_photos(base: Path, meas: _Section, cameras: dict[str, Camera]) -> PhotoInfo:
    info = PhotoInfo()
    if not meas.has("photos"):
        return info
    t = read_table(base / meas.text("photos"), ["photo"], "photos")
    for i, row in enumerate(t.rows):
        p = t.text(i, "photo")
        if p in info.camera or p in info.enh:
            raise InputError(f"{t.where(i)}: photo {p!r} appears twice")
        if row.get("camera"):
            if row["camera"] not in cameras:
                raise InputError(
                    f"{t.where(i)}: camera {row['camera']!r} is not defined; cameras are {', '.join(cameras)}"
                )
            info.camera[p] = row["camera"]
        if all(row.get(c, "") != "" for c in ("E", "N", "H")):
            info.enh[p] = np.array([t.number(i, c) for c in ("E", "N", "H")])
            _check_range(t, i, info.enh[p], f"photo {p!r}")
            info.sigma_xy_m[p] = t.number(i, "sigma_xy_m", required=False)
            info.sigma_h_m[p] = t.number(i, "sigma_h_m", required=False)
        if all(row.get(c, "") != "" for c in ("omega_deg", "phi_deg", "kappa_deg")):
            info.angles_deg[p] = np.array([t.number(i, c) for c in ("omega_deg", "phi_deg", "kappa_deg")])
            big = np.flatnonzero(np.abs(info.angles_deg[p]) > 360.0)
            if big.size:
                c = ("omega_deg", "phi_deg", "kappa_deg")[big[0]]
                raise InputError(f"{t.where(i)}: {c} of photo {p!r} is {t.rows[i][c]}, outside ±360°")
    return info


def _read_image_points(path: Path) -> ImagePoints:
    """The image points by column (no Python object per row); the error is the one the first
    offending row gives, checked in the order photo, point, x, y, sigma, duplicate. Rows whose
    optional ``use`` cell is 0 are switched off: kept in the file, not read."""
    t = read_table(path, ["photo", "point", "x", "y"], "image points", numeric=("x", "y", "sigma"),
                   keep=("photo", "point", "x", "y", "sigma", "use"))
    if "use" in t.columns:
        t = _used_rows(t)
    n = len(t)
    if n == 0:
        raise InputError(f"{path.name}: no image points" + (" in use (every row has use = 0)"
                                                           if "use" in t.columns else ""))
    has_sigma = "sigma" in t.columns
    photo, point = t.column_text("photo"), t.column_text("point")
    sigma = t.number_columns["sigma"].values if has_sigma else np.full(n, np.nan)
    # (row, check): the first failing row of each check; the smallest wins, then the check order
    first: list[tuple[int, int]] = []
    for order, k in enumerate((t.first_empty_text("photo"), t.first_empty_text("point"),
                               t.first_bad_number("x"), t.first_bad_number("y"),
                               t.first_bad_number("sigma", required=False) if has_sigma else None)):
        if k is not None:
            first.append((k, order))
    if has_sigma:
        nonpositive = np.flatnonzero(sigma <= 0)
        if nonpositive.size:
            first.append((int(nonpositive[0]), 5))
    dup = _first_repeat(photo, point)
    if dup is not None:
        first.append((dup[0], 6))
    if first:
        i, check = min(first)
        if check == 0:
            t.text(i, "photo")
        if check == 1:
            t.text(i, "point")
        if check in (2, 3):
            t.number(i, "xy"[check - 2])
        if check == 4:
            t.number(i, "sigma", required=False)
        if check == 5:
            raise InputError(f"{t.where(i)}: sigma must be positive, got {sigma[i]}")
        assert dup is not None  # check 6: the repeat
        raise InputError(
            f"{t.where(i)}: point {str(point[i])!r} on photo {str(photo[i])!r} is measured twice "
            f"(also line {int(t.lines[dup[1]])})"
        )
    xy = np.column_stack([t.number_columns["x"].values, t.number_columns["y"].values])
    # numpy strings as before (which drop trailing NULs; no copy when they are numpy strings already)
    return ImagePoints(photo=np.asarray(photo, dtype=str), point=np.asarray(point, dtype=str), xy=xy, sigma=sigma,
                       where=t.where_all())


def _first_repeat(photo: np.ndarray, point: np.ndarray) -> tuple[int, int] | None:
    """(row, earlier row) of the first row whose (photo, point) pair came before, or None.

    A 64-bit hash of each pair (over the code points of the numpy strings, no Python object
    per row) finds the candidates; the exact comparison is made among those only."""
    h = np.zeros(len(photo), np.uint64)
    with np.errstate(over="ignore"):
        for ids in (photo, point):
            if ids.dtype.kind == "U" and ids.dtype.itemsize:
                codes = ids.view(np.uint32).reshape(len(ids), -1)
                for k in range(codes.shape[1]):
                    h = h * np.uint64(1000003) + codes[:, k]
            else:  # object arrays (ids with NUL characters): Python's hash, still exact below
                h = h * np.uint64(1000003) + np.array([hash(x) & 0xFFFFFFFF for x in ids], np.uint64)
            h = h * np.uint64(0x9E3779B97F4A7C15) + np.uint64(7)  # separates photo from point
    order = np.argsort(h, kind="stable")
    hs = h[order]
    same = hs[1:] == hs[:-1]
    if not same.any():
        return None
    cand = np.zeros(len(h), bool)
    cand[order[1:][same]] = True
    cand[order[:-1][same]] = True
    rows = np.flatnonzero(cand)  # ascending: the row order is kept
    seen: dict[tuple[str, str], int] = {}
    for r in rows.tolist():
        key = (str(photo[r]), str(point[r]))
        if key in seen:
            return r, seen[key]
        seen[key] = r
    return None


def _read_fiducials(path: Path) -> FiducialMarks:
    t = read_table(path, ["photo", "mark", "x", "y"], "fiducial marks")
    n = len(t.rows)
    photo, mark, xy = [], [], np.empty((n, 2))
    seen = set()
    for i in range(n):
        photo.append(t.text(i, "photo"))
        mark.append(t.text(i, "mark"))
        xy[i] = t.number(i, "x"), t.number(i, "y")
        if (photo[-1], mark[-1]) in seen:
            raise InputError(f"{t.where(i)}: mark {mark[-1]!r} on photo {photo[-1]!r} is measured twice")
        seen.add((photo[-1], mark[-1]))
    return FiducialMarks(np.array(photo, dtype=str), np.array(mark, dtype=str), xy, [t.where(i) for i in range(n)])


def _used_rows(t: Table) -> Table:
    """The rows of ``t`` whose ``use`` cell is 1 or empty; 0 drops the row; anything else is an error."""
    flags = np.char.strip(np.asarray(t.column_text("use"), dtype=str))
    bad = np.flatnonzero(~np.isin(flags, ["", "0", "1"]))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"{t.where(i)}: column 'use' must be 1 (in use), 0 (switched off) or empty, "
                         f"got {str(flags[i])!r}")
    keep = np.flatnonzero(flags != "0")
    if len(keep) == len(t):
        return t
    new_row = {int(old): new for new, old in enumerate(keep.tolist())}
    numbers = {c: _Numbers(num.values[keep], num.status[keep],
                           {new_row[r]: txt for r, txt in num.bad_text.items() if r in new_row})
               for c, num in t.number_columns.items()}
    return Table(path=t.path, columns=t.columns, lines=t.lines[keep],
                 text_columns={c: v[keep] for c, v in t.text_columns.items()}, number_columns=numbers)


CONTROL_COLUMNS = ["point", "E", "N", "H", "type"]
UNUSED = "UNUSED"  # control.csv type of a point kept in the table but not used (it becomes a tie point)


def _read_control(path: Path, weights: Weights) -> Control:
    """The control table; rows whose optional ``use`` cell is 0 are switched off (kept in the
    file, not read), as in the image-point table (docs/format.md §3.4)."""
    t = read_table(path, CONTROL_COLUMNS, "control")
    if "use" in t.columns:
        t = _used_rows(t)
    return control_from_table(t, weights)


class _RowTable(Table):
    """Control rows that come from somewhere other than a file (a QGIS layer): where = the
    source and the row's own number (a feature id)."""

    source: str = ""

    def where(self, i: int) -> str:
        return f"{self.source}, feature {self.lines[i]}"


def replace_control(project: Project, rows: list[dict], source: str, numbers: list[int] | None = None) -> Project:
    """A copy of ``project`` whose control is ``rows`` instead of its control table.

    Each row is a mapping with the columns of the control table (docs/format.md §3.4:
    point, E, N, H, type and optionally sigma_E, sigma_N, sigma_H; values as numbers or
    text, empty/None/NaN for "not given"). The same checks as for a control file apply,
    and messages name ``source`` and the row's number (``numbers``, default 1, 2, …).
    The input project is not changed.
    """
    columns = list(CONTROL_COLUMNS) + [c for c in ("sigma_E", "sigma_N", "sigma_H")
                                       if any(c in r for r in rows)]
    text_rows = []
    for r in rows:
        cells = {}
        for c in columns:
            v = r.get(c)
            if v is None or (isinstance(v, float) and not math.isfinite(v)):
                cells[c] = ""
            else:
                cells[c] = (repr(float(v)) if isinstance(v, float) else str(v)).strip()
        text_rows.append(cells)
    lines = np.asarray(list(numbers) if numbers is not None else range(1, len(rows) + 1), dtype=np.int64)
    table = _RowTable(path=Path(source), columns=columns, lines=lines,
                      text_columns={c: np.array([r[c] for r in text_rows], dtype=object) for c in columns})
    table.source = source
    if not rows:
        raise InputError(f"{source}: no control points")
    control = control_from_table(table, project.weights)
    new = replace(project, control=control, warnings=[])
    _check(new)
    new.warnings = list(project.warnings) + [w for w in new.warnings if w not in project.warnings]
    return new


def control_from_table(t: Table, weights: Weights) -> Control:
    """The control of a table with the control columns, checked row by row."""
    n = len(t.rows)
    ids, types, wheres = [], [], []
    enh = np.full((n, 3), np.nan)
    sigma = np.full((n, 3), np.nan)
    seen: dict[str, int] = {}
    valid = [c.value for c in ControlType]
    for i in range(n):
        pid = t.text(i, "point")
        if pid in seen:
            raise InputError(f"{t.where(i)}: control point {pid!r} appears twice (also line {t.lines[seen[pid]]})")
        seen[pid] = i
        typ = t.rows[i]["type"].upper()
        if typ == UNUSED:
            continue
        fixed = typ == "FIXED"  # an XYZ point held fixed: sigma 0
        if fixed:
            typ = ControlType.XYZ.value
        if typ not in valid:
            raise InputError(
                f"{t.where(i)}: type of {pid!r} must be one of {', '.join(valid)}, got {t.rows[i]['type']!r} "
                "(or FIXED: an XYZ point held fixed)"
            )
        need_xy = typ in ("XYZ", "XY", "CHECK")
        need_h = typ in ("XYZ", "Z", "CHECK")
        enh[i, 0] = t.number(i, "E", required=need_xy)
        enh[i, 1] = t.number(i, "N", required=need_xy)
        enh[i, 2] = t.number(i, "H", required=need_h)
        _check_range(t, i, enh[i], f"control point {pid!r}")
        if typ == "XY":
            enh[i, 2] = np.nan
        if typ == "Z":
            enh[i, :2] = np.nan
        if typ == "CHECK" and not np.isfinite(enh[i]).all():
            raise InputError(f"{t.where(i)}: check point {pid!r} needs E, N and H")
        for k, c in enumerate(("sigma_E", "sigma_N", "sigma_H")):
            if c in t.columns:
                sigma[i, k] = t.number(i, c, required=False)
                if sigma[i, k] < 0:
                    raise InputError(f"{t.where(i)}: {c} must be positive (or 0: held fixed), got {sigma[i, k]}")
        if fixed:
            sigma[i] = 0.0
        sigma[i, :2] = np.where(np.isnan(sigma[i, :2]), weights.control_xy_m, sigma[i, :2])
        sigma[i, 2] = weights.control_h_m if np.isnan(sigma[i, 2]) else sigma[i, 2]
        ids.append(pid)
        types.append(typ)
        wheres.append(i)
    kept = np.array(wheres, dtype=int)
    return Control(point=np.array(ids, dtype=str), enh=enh[kept].reshape(-1, 3), type=np.array(types, dtype=str),
                   sigma=sigma[kept].reshape(-1, 3), where=[t.where(i) for i in wheres])


def _check(project: Project) -> None:
    """Cross-table checks: photos with measurements, marks in the camera, points seen twice."""
    ip = project.image_points
    photos = set(project.photos)
    measured = set(ip.photo.tolist())
    for s in project.strips:
        for p in s.photos:
            if p not in measured:
                raise InputError(
                    f"photo {p!r} of strip {s.name!r} has no measurements in {Path(ip.where[0].split(',')[0]).name}"
                )
    stray = sorted(measured - photos)
    if stray:
        project.warnings.append(
            f"image points on photo(s) not in any strip are ignored: {', '.join(stray[:10])}"
        )
    fid = project.fiducials
    fid_rows = group_rows(fid.photo) if fid is not None else {}
    for p in project.photos:
        cam = project.camera_of(p)
        if cam.kind != CameraKind.FILM:
            continue
        rows = fid_rows.get(p, np.zeros(0, dtype=int))
        need = IO_MODELS[cam.interior_orientation]
        for r in rows:  # none without fiducial marks
            if fid is not None and fid.mark[r] not in cam.fiducials_mm:
                raise InputError(
                    f"{fid.where[r]}: mark {str(fid.mark[r])!r} is not a fiducial of camera {cam.name!r} "
                    f"(marks: {', '.join(cam.fiducials_mm)})"
                )
        if len(rows) < need:
            raise InputError(
                f"photo {p!r}: {len(rows)} fiducial mark(s) measured; {cam.interior_orientation} interior "
                f"orientation needs at least {need}"
            )
    _check_units(project)
    _check_flight_order(project)
    in_strip = np.isin(ip.photo, list(photos))
    pts, counts = np.unique(ip.point[in_strip], return_counts=True)
    single = pts[counts < 2]
    if project.method == "bundle":  # the bundle keeps a control point seen on one photo
        used = project.control.point[project.control.type != "CHECK"]
        single = single[~np.isin(single, used)]
    if len(single):
        project.warnings.append(
            f"{len(single)} point(s) measured on one photo only are excluded: {', '.join(single[:10].tolist())}"
            + (" …" if len(single) > 10 else "")
        )
    measured_pts = set(pts[counts >= 2].tolist())
    if project.method == "bundle":
        measured_pts |= set(pts[counts == 1].tolist())
    unmeasured = [c for c in project.control.point.tolist() if c not in measured_pts]
    if unmeasured:
        project.warnings.append(
            f"control point(s) not measured on two photos are not used: {', '.join(unmeasured[:10])}"
        )


def _check_units(project: Project) -> None:
    """Pixels where mm are expected, and the reverse, judged from the magnitudes against the format."""
    ip = project.image_points
    for photo in project.photos:
        cam = project.camera_of(photo)
        rows = ip.rows_of(photo)
        xy = ip.xy[rows]
        if cam.kind == CameraKind.DIGITAL:
            w, h = cam.image_size_px
            fmt_mm = max(w, h) * cam.pixel_size_mm / 2
            outside = (xy[:, 0] < -0.5) | (xy[:, 1] < -0.5) | (xy[:, 0] > w + 0.5) | (xy[:, 1] > h + 0.5)
            if outside.any():
                first = np.flatnonzero(outside)[0]
                r = rows[first]
                hint = (" They look like millimetres from the image centre; give pixels (column, row from the"
                        " top-left corner)" if np.abs(xy).max() <= fmt_mm * 1.05 and (xy < 0).any() else "")
                raise InputError(
                    f"{ip.where[r]}: point {str(ip.point[r])!r} on photo {photo!r} at "
                    f"({xy[first, 0]:g}, {xy[first, 1]:g}) is outside the {w} × {h} pixel image.{hint}"
                )
        elif cam.kind == CameraKind.PHOTO_MM:
            limit = 2.0 * cam.focal_length_mm + 150.0  # no photo coordinate in mm is this large
            big = np.abs(xy).max(axis=1) > limit
            if big.any():
                r = rows[np.flatnonzero(big)[0]]
                raise InputError(
                    f"{ip.where[r]}: point {str(ip.point[r])!r} on photo {photo!r} at "
                    f"({ip.xy[r, 0]:g}, {ip.xy[r, 1]:g}) is far outside any photo format in mm "
                    f"(|x|, |y| ≤ {limit:g}); are these pixels or comparator units? "
                    "Give pixel_size_mm and image_size_px, or fiducials, in [camera]"
                )


def _check_flight_order(project: Project) -> None:
    """Successive photos must overlap; a photo sharing more with a later one than its neighbour is out of order.

    An error for the strip method, which needs the order; a warning for the bundle, which does not.
    """
    try:
        _flight_order(project)
    except InputError as exc:
        if project.method != "bundle":
            raise
        project.warnings.append(f"{exc} (the bundle does not need the order; start values may be poorer)")


def _flight_order(project: Project) -> None:
    """Out of order: swapping two neighbours would increase the overlap of successive photos."""
    ip = project.image_points
    for s in project.strips:
        sets = [set(ip.point[ip.rows_of(p)].tolist()) for p in s.photos]
        n = len(sets)

        def ov(i: int, j: int, sets=sets, n=n) -> int:
            return len(sets[i] & sets[j]) if 0 <= i < n and 0 <= j < n else 0

        for j in range(n - 1):
            listed = ov(j - 1, j) + ov(j, j + 1) + ov(j + 1, j + 2)
            swapped = ov(j - 1, j + 1) + ov(j + 1, j) + ov(j, j + 2)
            if swapped > listed:
                raise InputError(
                    f"strip {s.name!r}: photos appear out of flight order: {s.photos[j]!r} and {s.photos[j + 1]!r} "
                    f"overlap their neighbours better when swapped ({swapped} common points against {listed}); "
                    "list the photos in [strip] photos in the order they were taken"
                )
        for j in range(n - 1):
            if ov(j, j + 1) == 0:
                raise InputError(
                    f"strip {s.name!r}: photos {s.photos[j]!r} and {s.photos[j + 1]!r} share no measured point; "
                    "successive photos of a strip must overlap (out of order, or a gap in the strip?)"
                )


# ---------------------------------------------------------------------------------------
# value checks that name the row, the strip or the key


EN_LIMIT_M = 4.1e7  # no easting or northing of any CRS exceeds the earth's circumference (nor a degree)
H_RANGE_M = (-12_000.0, 100_000.0)  # below the deepest trench / above the Kármán line: not a height


def _check_range(t, i: int, enh: np.ndarray, what: str) -> None:
    """E, N, H of one row within what any CRS can hold; else an error naming the row and the value."""
    for k, c in enumerate(("E", "N")):
        if np.isfinite(enh[k]) and abs(enh[k]) > EN_LIMIT_M:
            raise InputError(f"{t.where(i)}: {c} of {what} is {t.rows[i][c]}, out of range "
                             f"(|{c}| ≤ {EN_LIMIT_M:.3g} m in any CRS)")
    lo, hi = H_RANGE_M
    if np.isfinite(enh[2]) and not lo <= enh[2] <= hi:
        raise InputError(f"{t.where(i)}: H of {what} is {t.rows[i]['H']}, out of range ({lo:g} to {hi:g} m)")


def _check_strip_heights(sec: _Section, strip: Strip) -> None:
    """The strip's flying height must be above its ground, both within the range of a height."""
    lo, hi = H_RANGE_M
    for key, v in (("flying_height_m", strip.flying_height_m), ("ground_height_m", strip.ground_height_m)):
        if not lo <= v <= hi:
            raise InputError(f"{sec.file}: strip {strip.name!r}: {key} = {v:g} is out of range ({lo:g} to {hi:g} m)")
    if strip.flying_height_m <= strip.ground_height_m:
        raise InputError(
            f"{sec.file}: strip {strip.name!r}: flying_height_m = {strip.flying_height_m:g} m is not above "
            f"ground_height_m = {strip.ground_height_m:g} m (both are heights above the datum, not above ground)"
        )


def _level_prior(adj: _Section, datum: str) -> float | None:
    """[adjustment] level_prior_deg: the σ (degrees) of the near-vertical prior ω = φ = 0; absent: off."""
    if not adj.has("level_prior_deg"):
        return None
    sigma = adj.number("level_prior_deg", positive=True)
    if sigma >= 90.0:
        raise InputError(f"{adj.file}: [adjustment] level_prior_deg is the standard deviation of omega and phi, "
                         f"degrees, below 90; got {sigma!r}")
    if datum == "inner":
        raise InputError(f"{adj.file}: [adjustment] level_prior_deg and datum = \"inner\" do not go together: "
                         "a free network is levelled by nothing but its inner constraints")
    return sigma


def _alpha(adj: _Section) -> float:
    """[adjustment] alpha: the block-wise significance level of the blunder tests, 0 < alpha < 1."""
    a = adj.number("alpha", 0.05, positive=True)
    if not a < 1.0:
        raise InputError(f"{adj.file}: [adjustment] alpha must be between 0 and 1 (block-wise level), got {a!r}")
    return a
