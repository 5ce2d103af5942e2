"""Synthetic strips and blocks with their truth, made by the forward models of CONVENTIONS.md.

The scene is built the way it happens: strips flown along geodesics over the ellipsoid of
the project CRS's own geodetic datum (WGS84 for ``crs = "auto"``), cameras levelled to the
local vertical at each camera, ground points in a von Gruber layout, images by collinearity
in ECEF, then refraction → lens distortion → principal point → film affinity / pixel grid
→ noise. ``simulate(SimOptions(), out_dir)`` writes a complete project (project.toml,
image_points.csv, fiducials.csv, control.csv) and its truth (truth_points.csv,
truth_photos.csv); ``aerotri simulate --out DIR`` (``aerotri_core.cli.simulate``) does the same.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from geographiclib.geodesic import Geodesic
from pyproj import CRS, Transformer
from scipy.interpolate import CubicSpline

from ..errors import InputError
from ..geometry import rotation
from ..geometry.crs import is_local, parse_crs, utm_epsg, utm_zone

CAMERAS = ("film", "digital", "mm")
GRUBER_ACROSS = 0.35  # von Gruber rows at ± this fraction of the footprint across track
FORMAT_MARGIN = {"film": 0.02, "mm": 0.02, "digital": 0.005}  # of the format: unused edge of the image
PRINCIPAL_POINT_MM = (0.012, -0.008)
DECENTERING_P = (2.0e-8, -1.5e-8)  # about 2 µm at the film corner
DIGITAL_RADIAL_K = (0.0, 6.0e-8, -1.2e-11, 0.0)  # dr = k0 r + k1 r³ + k2 r⁵ + k3 r⁷ (mm)
RADIAL_RADIUS_MM = np.arange(0.0, 171.0, 10.0)  # beyond the film corner (162.6 mm)
RADIAL_UM = np.round(0.09 * RADIAL_RADIUS_MM * (1.0 - (RADIAL_RADIUS_MM / 135.0) ** 2), 1)  # +4.7 … −9.0
CONTROL_XY_M, CONTROL_H_M = 0.02, 0.04  # the control's sigmas in the project ([weights]); a noise draw uses them
FIDUCIALS_MM = {
    "1": (-113.0, 0.0), "2": (113.0, 0.0), "3": (0.0, 113.0), "4": (0.0, -113.0),
    "5": (-113.0, 113.0), "6": (113.0, 113.0), "7": (113.0, -113.0), "8": (-113.0, -113.0),
}


@dataclass
class SimOptions:
    """What to fly. Lengths in the units of their names; see the module docstring."""

    n_photos: int = 11  # per strip
    n_strips: int = 1
    overlap: float = 0.60  # forward overlap
    sidelap: float = 0.25  # between strips
    focal_length_mm: float = 152.847
    format_mm: float = 230.0  # square film format (film and mm cameras)
    camera: str = "film"  # "film" (fiducials, comparator mm) | "digital" (pixels) | "mm" (photo mm)
    pixel_size_mm: float = 0.006  # digital only; the format is image_size_px * pixel_size_mm
    image_size_px: tuple[int, int] = (8858, 12996)  # (W, H): columns along photo x, rows along y
    scale: float = 10000.0  # photo scale number: flying height above ground = scale * f
    ground_height_m: float = 220.0  # mean terrain height, ellipsoidal
    relief_m: float = 60.0  # terrain heights uniform in ground_height ± relief/2
    tilt_deg: float = 1.5  # omega, phi and the kappa jitter uniform in ± this
    kappa_offset_deg: float = 0.0  # 90: photo y along the flight (kappa about 90°)
    azimuth_deg: float = 90.0  # flight azimuth of the first strip at its start, from north
    lat_deg: float = 40.0  # start of the first strip
    lon_deg: float = -87.0
    noise_um: float = 0.0  # gaussian image noise, std per coordinate in photo microns
    distortion: bool = True
    refraction: bool = True
    film_affinity: bool = True
    principal_point: bool = True
    control: str = "ends_middle"  # "ends_middle" | "every:K" | "edges" | "none"
    n_check: int = 4
    points_per_model: int = 15  # approximate
    crs: str = "auto"  # "auto": the WGS84 UTM zone of the area; or any CRS pyproj reads
    seed: int = 1
    alternate_directions: bool = True  # blocks: every second strip flown the other way
    name: str = ""  # [project] name; empty: a generated one
    # an unknown camera: the images are made with the nominal camera changed by these, the
    # project file gives the nominal one (truth in truth_camera.json)
    focal_error_mm: float = 0.0  # true focal length = nominal + this
    principal_point_error_mm: float = 0.0  # true principal point = nominal + (this, this)
    radial_error_um: float = 0.0  # a radial k1 r³ of this size at the format edge (half the shorter side)
    calibrate: str = ""  # [adjustment] calibrate of the project: comma-separated, e.g. "focal_length,k1"
    noise_seed: int | None = None  # the image noise from its own seed (the same scene, another draw)
    gnss: bool = False  # write GNSS camera positions (photos.csv) with the noise below
    gnss_xy_m: float = 0.05  # their standard deviation (also their sigma in photos.csv)
    gnss_h_m: float = 0.10


SAMPLE = SimOptions(n_photos=11, overlap=0.60, tilt_deg=1.5, relief_m=60.0, noise_um=3.0,
                    control="ends_middle", n_check=4, seed=1963, name="Sample strip (simulated)")


@dataclass
class SimResult:
    """The files written and the truth. Coordinates in the project CRS, angles of
    R_image_from_local relative to east-north-up at the project origin (degrees)."""

    out_dir: Path
    project_path: Path
    image_points_path: Path
    fiducials_path: Path | None
    control_path: Path
    truth_points_path: Path
    truth_photos_path: Path
    crs: str
    point_ids: list[str]
    points_enh_m: np.ndarray  # N×3
    photo_ids: list[str]
    photos_enh_m: np.ndarray  # M×3
    photos_opk_deg: np.ndarray  # M×3
    photo_strips: list[str]
    control_types: dict[str, str]  # point id → XYZ | CHECK
    origin_llh: tuple[float, float, float]  # project origin: lat_deg, lon_deg, h_m
    n_image_points: int


# ---------------------------------------------------------------- forward models (public, tested)


def refraction_k(flying_height_km: float, ground_height_km: float) -> float:
    """K of the ARDC 1959 model atmosphere (Bertram 1969; Wolf & Dewitt), heights in km."""
    H, h = flying_height_km, ground_height_km
    return (2410.0 * H / (H * H - 6.0 * H + 250.0) - 2410.0 * h * h / ((h * h - 6.0 * h + 250.0) * H)) * 1e-6


def add_refraction(xy_mm: np.ndarray, focal_length_mm: float, k: float) -> np.ndarray:
    """Radial outward dr = K (r + r³/f²) at the ideal radius: ideal → refracted (N×2, mm)."""
    r2 = np.sum(xy_mm**2, axis=1, keepdims=True)
    return xy_mm * (1.0 + k * (1.0 + r2 / focal_length_mm**2))


def add_distortion(xy_mm: np.ndarray, radius_mm=None, dr_um=None, k=None, p=(0.0, 0.0)) -> np.ndarray:
    """Radial (table as a natural cubic spline through (0, 0), as refinement reads it, or
    coefficients k0..k3) and Brown–Conrady decentering, both evaluated at the ideal
    position and added to it (N×2, mm)."""
    x, y = xy_mm[:, 0], xy_mm[:, 1]
    r2 = x * x + y * y
    r = np.sqrt(r2)
    if k is not None:
        dr = sum(kj * r ** (2 * j + 1) for j, kj in enumerate(k))
    elif radius_mm is not None:
        r_t, dr_t = np.asarray(radius_mm, float), np.asarray(dr_um, float)
        if r_t[0] > 0:
            r_t, dr_t = np.r_[0.0, r_t], np.r_[0.0, dr_t]
        dr = CubicSpline(r_t, dr_t * 1e-3, bc_type="natural")(r)
    else:
        dr = np.zeros_like(r)
    s = np.divide(dr, r, out=np.zeros_like(r), where=r > 0)
    p1, p2 = p
    dx = p1 * (r2 + 2 * x * x) + 2 * p2 * x * y
    dy = p2 * (r2 + 2 * y * y) + 2 * p1 * x * y
    return np.column_stack([x * (1 + s) + dx, y * (1 + s) + dy])


def ecef_from_geodetic(lat_deg, lon_deg, h_m, a_m: float, f: float) -> np.ndarray:
    """ECEF (N×3, m) of geodetic points on the ellipsoid (a, f)."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    e2 = f * (2 - f)
    n = a_m / np.sqrt(1 - e2 * np.sin(lat) ** 2)
    return np.column_stack([(n + h_m) * np.cos(lat) * np.cos(lon), (n + h_m) * np.cos(lat) * np.sin(lon),
                            (n * (1 - e2) + h_m) * np.sin(lat)])


def enu_from_ecef(lat_deg, lon_deg) -> np.ndarray:
    """R_enu_from_ecef at geodetic positions, shape (N, 3, 3): rows east, north, up."""
    lat, lon = np.radians(np.atleast_1d(lat_deg)), np.radians(np.atleast_1d(lon_deg))
    sl, cl, sp, cp = np.sin(lon), np.cos(lon), np.sin(lat), np.cos(lat)
    east = np.stack([-sl, cl, np.zeros_like(sl)], -1)
    north = np.stack([-sp * cl, -sp * sl, cp], -1)
    up = np.stack([cp * cl, cp * sl, sp], -1)
    return np.stack([east, north, up], axis=-2)


# ---------------------------------------------------------------- the scene


def _check(o: SimOptions) -> int:
    """Validate the options; return K of "every:K" (0 otherwise)."""
    def bad(what: str) -> InputError:
        return InputError(f"simulate: {what}")

    if not (isinstance(o.n_photos, (int, np.integer)) and 2 <= o.n_photos <= 999):
        raise bad(f"n_photos must be an integer 2…999, got {o.n_photos!r}")
    if not (isinstance(o.n_strips, (int, np.integer)) and 1 <= o.n_strips <= 99):
        raise bad(f"n_strips must be an integer 1…99, got {o.n_strips!r}")
    if not 0.5 < o.overlap < 0.95:
        raise bad(f"overlap must be in (0.5, 0.95) so that successive models share points, got {o.overlap}")
    if not 0.0 < o.sidelap < 0.9 and o.n_strips > 1:
        raise bad(f"sidelap must be in (0, 0.9) for a block, got {o.sidelap}")
    for name in ("focal_length_mm", "format_mm", "pixel_size_mm", "scale"):
        if not getattr(o, name) > 0:
            raise bad(f"{name} must be positive, got {getattr(o, name)!r}")
    if len(o.image_size_px) != 2 or min(o.image_size_px) < 2:
        raise bad(f"image_size_px must be (W, H) in pixels, got {o.image_size_px!r}")
    if o.camera not in CAMERAS:
        raise bad(f"camera must be one of {', '.join(CAMERAS)}, got {o.camera!r}")
    if not 0 <= o.tilt_deg <= 10:
        raise bad(f"tilt_deg must be in [0, 10], got {o.tilt_deg}")
    if not 0 <= o.relief_m < 0.5 * o.scale * o.focal_length_mm / 1000:
        raise bad(f"relief_m must be in [0, half the flying height above ground), got {o.relief_m}")
    if not o.noise_um >= 0 or o.n_check < 0 or o.points_per_model < 0:
        raise bad("noise_um, n_check and points_per_model must not be negative")
    if not (-80.0 <= o.lat_deg <= 84.0 or o.crs != "auto"):
        raise bad(f"crs 'auto' (UTM) needs a latitude in [-80, 84], got {o.lat_deg}")
    for name in ("focal_error_mm", "principal_point_error_mm", "radial_error_um"):
        if not math.isfinite(getattr(o, name)):
            raise bad(f"{name} must be a finite number, got {getattr(o, name)!r}")
    if abs(o.focal_error_mm) >= 0.5 * o.focal_length_mm:
        raise bad(f"focal_error_mm must be smaller than half the focal length, got {o.focal_error_mm}")
    if o.calibrate:
        from ..project.selfcal import CALIBRATE_NAMES
        unknown = [c for c in _calibrate_list(o) if c not in CALIBRATE_NAMES]
        if unknown:
            raise bad(f"calibrate: unknown camera parameter {unknown[0]!r}; known: {', '.join(CALIBRATE_NAMES)}")
        if o.camera != "digital" and o.distortion and any(c in ("k1", "k2", "k3") for c in _calibrate_list(o)):
            raise bad("calibrate k1..k3 needs a polynomial radial distortion: use camera digital, or "
                      "no_distortion (the film and mm cameras give their distortion as a table)")
    if o.control.startswith("every:"):
        k = o.control[6:]
        if not (k.isdigit() and int(k) >= 1):
            raise bad(f"control 'every:K' needs an integer K >= 1, got {o.control!r}")
        return int(k)
    if o.control not in ("ends_middle", "edges", "one", "none"):
        raise bad(f"control must be ends_middle, every:K, edges, one or none, got {o.control!r}")
    if o.gnss and not (o.gnss_xy_m > 0 and o.gnss_h_m > 0):
        raise bad("gnss_xy_m and gnss_h_m must be positive")
    return 0


def _calibrate_list(o: SimOptions) -> list[str]:
    return [c.strip() for c in o.calibrate.split(",") if c.strip()]


def radial_error_k1(o: SimOptions) -> float:
    """k1 (mm⁻²) of the radial error: k1 r³ = radial_error_um at the format edge."""
    r_edge = 0.5 * min(_format_mm(o))
    return o.radial_error_um * 1e-3 / r_edge**3


def true_camera(o: SimOptions) -> dict:
    """The camera the images were made with (imaging.forward.CAMERA_PARAMS names; mm)."""
    pp = np.array(PRINCIPAL_POINT_MM if o.principal_point else (0.0, 0.0)) + o.principal_point_error_mm
    k = np.array(DIGITAL_RADIAL_K if (o.distortion and o.camera == "digital") else (0.0, 0.0, 0.0, 0.0))
    k = k + np.array([0.0, radial_error_k1(o), 0.0, 0.0])
    p = DECENTERING_P if o.distortion else (0.0, 0.0)
    return {"focal_length_mm": o.focal_length_mm + o.focal_error_mm, "principal_point_x_mm": float(pp[0]),
            "principal_point_y_mm": float(pp[1]), "k1": float(k[1]), "k2": float(k[2]), "k3": float(k[3]),
            "p1": float(p[0]), "p2": float(p[1]),
            "radial_table": bool(o.distortion and o.camera != "digital")}


def _format_mm(o: SimOptions) -> tuple[float, float]:
    if o.camera == "digital":
        return o.image_size_px[0] * o.pixel_size_mm, o.image_size_px[1] * o.pixel_size_mm
    return o.format_mm, o.format_mm


def _project_crs(o: SimOptions, lat_deg: float, lon_deg: float) -> CRS:
    if o.crs == "auto":  # the plain 6° zone (no Norway/Svalbard exception), as it has always been
        return CRS.from_user_input(utm_epsg(utm_zone(lon_deg, lat_deg, exceptions=False), south=lat_deg < 0))
    if is_local(o.crs):
        raise InputError("simulate: crs 'LOCAL' is not simulated; give 'auto' or a projected CRS")
    crs = parse_crs(o.crs, "simulate: crs")
    if crs.geodetic_crs is None:
        raise InputError(f"simulate: crs {o.crs!r} has no geodetic datum")
    return crs


def _ellipsoid(crs: CRS | None) -> tuple[float, float]:
    if crs is None:
        return Geodesic.WGS84.a, Geodesic.WGS84.f
    e = crs.geodetic_crs.ellipsoid
    return e.semi_major_metre, (1.0 / e.inverse_flattening if e.inverse_flattening else 0.0)


def _flight(o: SimOptions, geod: Geodesic, base_m: float, spacing_m: float):
    """Camera stations in flight order: ids, strip, station index, lat, lon, heading (deg), lines."""
    ids, strip, station, lat, lon, heading, lines = [], [], [], [], [], [], []
    for s in range(o.n_strips):
        lat_s, lon_s, az_s = o.lat_deg, o.lon_deg, o.azimuth_deg
        if s:
            d = geod.Direct(o.lat_deg, o.lon_deg, o.azimuth_deg + 90.0, s * spacing_m)
            lat_s, lon_s, az_s = d["lat2"], d["lon2"], d["azi2"] - 90.0
        lines.append(geod.Line(lat_s, lon_s, az_s))
        reverse = o.alternate_directions and s % 2 == 1
        order = range(o.n_photos - 1, -1, -1) if reverse else range(o.n_photos)
        for j, i in enumerate(order):
            p = lines[s].Position(i * base_m)
            ids.append(f"{s + 1}{j + 1:03d}")
            strip.append(s)
            station.append(i)
            lat.append(p["lat2"])
            lon.append(p["lon2"])
            heading.append(p["azi2"] + (180.0 if reverse else 0.0))
    return ids, np.array(strip), np.array(station), np.array(lat), np.array(lon), np.array(heading), lines


def _layout(o: SimOptions, rng, base_m, spacing_m, across_m, half_along_m, half_across_m, photo_at):
    """von Gruber rows at every station and mid-model, extras per model, side-lap rows.

    Each point gets its across offset (relative to its strip's line) and an along-track
    search window with the photos that must see it; ``_place`` then picks the position
    inside the window as an operator would: where those photos all see it.
    Columns: strip, across_m, kind (0 nadir row, 1 mid-model row, 2 extra, 3 side-lap),
    station, slot (-1, 0, 1), window lo_m, hi_m, required photos (P×3, -1 = none).
    """
    n, slots = o.n_photos, np.array([-1, 0, 1])
    n_extra = max(o.points_per_model - 9, 0)
    out: list[list[np.ndarray]] = []
    for s in range(o.n_strips):
        st, mid, sd = np.repeat(np.arange(n), 3), np.repeat(np.arange(n - 1), 3), np.arange(2 * n - 1)
        m = np.repeat(np.arange(n - 1), n_extra)
        groups = [  # across, kind, station, slot, lo, hi, required photos
            (np.tile(slots, n) * GRUBER_ACROSS * across_m, 0, st, np.tile(slots, n), (st - 0.45) * base_m,
             (st + 0.45) * base_m, [photo_at(s, st - 1), photo_at(s, st), photo_at(s, st + 1)]),
            (np.tile(slots, n - 1) * GRUBER_ACROSS * across_m, 1, mid, np.tile(slots, n - 1),
             (mid + 0.3) * base_m, (mid + 0.7) * base_m, [photo_at(s, mid), photo_at(s, mid + 1), mid * 0 - 1]),
            (rng.uniform(-1, 1, m.size) * half_across_m, 2, m, m * 0, (m + 1) * base_m - half_along_m,
             m * base_m + half_along_m, [photo_at(s, m), photo_at(s, m + 1), m * 0 - 1]),
        ]
        if s < o.n_strips - 1:
            groups.append((np.full(sd.size, 0.5 * spacing_m), 3, sd // 2, sd * 0 + 1, (sd / 2 - 0.2) * base_m,
                           (sd / 2 + 0.2) * base_m, [photo_at(s, sd // 2), photo_at(s + 1, (sd + 1) // 2),
                                                     sd * 0 - 1]))
        for across, kind, station, slot, lo, hi, req in groups:
            k = across.size
            across = across + (kind != 2) * rng.uniform(-1, 1, k) * 0.03 * across_m
            out.append([np.full(k, s), across, np.full(k, kind), station, slot, lo, hi, *req])
    t = np.vstack([np.column_stack(cols) for cols in out])
    i = t[:, [0, 2, 3, 4, 7, 8, 9]].astype(int)
    return i[:, 0], t[:, 1], i[:, 1], i[:, 2], i[:, 3], t[:, 5], t[:, 6], i[:, 4:]


def _place(geod, lines, strip, across, height, lo, hi, wide, required, central, u, project, a_m, flat,
           retry_m: float = 0.0):
    """Along- and across-track position where all ``required`` photos see the point.

    The search window is [lo, hi] along track and, where ``wide``, ± that much
    across. Candidates are interpolated in ECEF between the exact window corners (over
    ~1 km within centimetres of the ground, plenty to choose by); ``project(photo, X)``
    gives the distance to the usable format edge in mm (negative outside). Rows take a
    random candidate among those with at least half the best margin, extras any visible one.
    A row that no candidate shows in all its photos (tilts skew the overlaps) searches
    again across the whole footprint (± ``retry_m``).
    """
    def geodetic(along: np.ndarray, off: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lat, lon = np.empty(along.size), np.empty(along.size)
        for j in range(along.size):
            p = lines[strip[j]].Position(along[j])
            q = geod.Direct(p["lat2"], p["lon2"], p["azi2"] + 90.0, off[j])
            lat[j], lon[j] = q["lat2"], q["lon2"]
        return lat, lon

    c_lo, c_hi = across - wide, across + wide
    corner = {(i, j): ecef_from_geodetic(*geodetic(a, c), height, a_m, flat)[:, None, None, :]
              for i, a in enumerate((lo, hi)) for j, c in enumerate((c_lo, c_hi))}
    fa, fc = np.linspace(0.0, 1.0, 41)[None, :, None, None], np.linspace(0.0, 1.0, 5)[None, None, :, None]
    cand = ((1 - fa) * (1 - fc) * corner[0, 0] + fa * (1 - fc) * corner[1, 0] + (1 - fa) * fc * corner[0, 1]
            + fa * fc * corner[1, 1]).reshape(strip.size, -1, 3)  # P×K×3
    margin = np.full(cand.shape[:2], np.inf)
    for r in range(required.shape[1]):
        has = required[:, r] >= 0
        margin[has] = np.minimum(margin[has], project(required[has, r], cand[has]))
    best = margin.max(axis=1, keepdims=True)
    ok = np.where(central[:, None], margin >= 0.5 * best, margin >= 0) & (best >= 0) | (margin == best)
    count = ok.sum(axis=1)
    pick = np.minimum((u[:, 0] * count).astype(int), count - 1)
    index = np.array([np.flatnonzero(row)[k] for row, k in zip(ok, pick)])
    ia, ic, ok, row = index // 5, index % 5, ok.reshape(-1, 41, 5), np.arange(strip.size)
    da, dc = u[:, 1] - 0.5, u[:, 2] - 0.5  # off the grid, towards a neighbour that is acceptable too
    na, nc = np.clip(ia + np.sign(da).astype(int), 0, 40), np.clip(ic + np.sign(dc).astype(int), 0, 4)
    da = np.where((na != ia) & ok[row, na, ic], da, 0.0)
    dc = np.where((nc != ic) & ok[row, ia, nc], dc, 0.0)
    along = lo + (hi - lo) * (ia + da) / 40.0
    off = c_lo + (c_hi - c_lo) * (ic + dc) / 4.0
    lat, lon = geodetic(along, off)
    again = np.flatnonzero(central & (best[:, 0] < 0))
    if retry_m > 0 and again.size:
        w = np.full(again.size, retry_m)
        sub = _place(geod, lines, strip[again], w * 0, height[again], lo[again], hi[again], w, required[again],
                     central[again], u[again], project, a_m, flat)
        for full, part in zip((along, off, lat, lon), sub):
            full[again] = part
    return along, off, lat, lon


def _control(o, every_k, strip, kind, station, slot, seen, block_along, block_across, base_m, spacing_m,
             across_m):
    """Indices of XYZ control and of CHECK points (among the points seen in two photos or more)."""
    n, last = o.n_photos, o.n_strips - 1
    nadir_outer = seen & (kind == 0) & (slot != 0)
    if o.control == "ends_middle":  # the outer points of the first, the middle and the last models
        xyz = nadir_outer & np.isin(station, [0, 1, n // 2, n - 2, n - 1])
    elif every_k:  # a pair across the strip at photos 0, K, 2K, … and at the last photo
        xyz = nadir_outer & ((station % every_k == 0) | (station == n - 1))
    elif o.control == "edges":  # both ends of every strip, and every second photo along the outer sides
        side = ((strip == 0) & (slot == -1)) | ((strip == last) & (slot == 1))
        xyz = nadir_outer & (np.isin(station, [0, n - 1]) | (side & (station % 2 == 0)))
    elif o.control == "one":  # the nadir point nearest the middle of the block
        xyz = np.zeros_like(seen)
        cand = np.flatnonzero(seen & (kind == 0))
        if cand.size:
            mid_along, mid_across = 0.5 * (n - 1) * base_m, 0.5 * last * spacing_m
            xyz[cand[np.argmin(np.hypot(block_along[cand] - mid_along, block_across[cand] - mid_across))]] = True
    else:
        xyz = np.zeros_like(seen)
    free = list(np.flatnonzero(seen & ~xyz))
    check: list[int] = []
    for k in range(min(o.n_check, len(free))):  # spread along the strip(s), alternating sides
        target_along = (k + 0.5) / o.n_check * (n - 1) * base_m
        target_across = (k % o.n_strips) * spacing_m + (0.2 if k % 2 else -0.2) * across_m
        j = int(np.argmin(np.hypot(block_along[free] - target_along, block_across[free] - target_across)))
        check.append(free.pop(j))
    return np.flatnonzero(xyz), np.array(sorted(check), int)


def _check_layout(o, photo_ids, photo_strip, obs_photo, obs_point, n_points) -> None:
    """Every model ≥ 9 common points, every triple ≥ 3, neighbouring strips share points.

    ``obs_photo`` ascending (the points of photo i are a contiguous run): no photos × points
    matrix, so any block size fits in memory."""
    bounds = np.searchsorted(obs_photo, np.arange(len(photo_ids) + 1))
    sees = [np.unique(obs_point[bounds[i]:bounds[i + 1]]) for i in range(len(photo_ids))]
    for i in range(len(photo_ids) - 1):
        if photo_strip[i] != photo_strip[i + 1]:
            continue
        pair = np.intersect1d(sees[i], sees[i + 1], assume_unique=True)
        common = int(pair.size)
        if common < 9:
            raise InputError(f"simulate: model {photo_ids[i]}-{photo_ids[i + 1]} has only {common} common "
                             "points (need 9): raise overlap or points_per_model, or lower tilt_deg")
        if i + 2 < len(photo_ids) and photo_strip[i + 2] == photo_strip[i]:
            triple = int(np.intersect1d(pair, sees[i + 2], assume_unique=True).size)
            if triple < 3:
                raise InputError(f"simulate: photos {photo_ids[i]}-{photo_ids[i + 2]} share only {triple} "
                                 "points (need 3): raise overlap, lower tilt_deg or try another seed")
    strip_of_obs = np.asarray(photo_strip)[obs_photo]
    for s in range(o.n_strips - 1):
        both = int(np.intersect1d(obs_point[strip_of_obs == s], obs_point[strip_of_obs == s + 1]).size)
        if both < 3:
            raise InputError(f"simulate: strips S{s + 1} and S{s + 2} share only {both} points: raise sidelap")


def simulate(options: SimOptions, out_dir: str | Path) -> SimResult:
    """Fly the strip(s) of ``options`` and write the project and its truth into ``out_dir``."""
    o = options
    every_k = _check(o)
    fx_mm, fy_mm = _format_mm(o)
    kap = math.radians(o.kappa_offset_deg)
    along_mm = abs(math.cos(kap)) * fx_mm + abs(math.sin(kap)) * fy_mm
    across_mm = abs(math.sin(kap)) * fx_mm + abs(math.cos(kap)) * fy_mm
    to_m = o.scale / 1000.0
    above_m = o.scale * o.focal_length_mm / 1000.0
    cam_h_m = o.ground_height_m + above_m
    base_m, spacing_m = (1 - o.overlap) * along_mm * to_m, (1 - o.sidelap) * across_mm * to_m
    margin_mm = FORMAT_MARGIN[o.camera] * min(fx_mm, fy_mm)
    half_x_mm, half_y_mm = 0.5 * fx_mm - margin_mm, 0.5 * fy_mm - margin_mm
    half_along_m, half_across_m = (0.5 * along_mm - margin_mm) * to_m, (0.5 * across_mm - margin_mm) * to_m
    crs = None if o.crs == "auto" else _project_crs(o, o.lat_deg, o.lon_deg)
    a_m, flat = _ellipsoid(crs)
    geod = Geodesic(a_m, flat)
    rng = np.random.default_rng(o.seed)

    # 1. cameras: levelled to the local vertical, kappa from the heading, small random tilts
    photo_ids, photo_strip, station_of, cam_lat, cam_lon, heading, lines = _flight(o, geod, base_m, spacing_m)
    n_cam = len(photo_ids)
    jitter = np.radians(rng.uniform(-1, 1, (n_cam, 3)) * o.tilt_deg)
    kappa = np.radians(90.0 - heading + o.kappa_offset_deg) + jitter[:, 2]
    kappa = (kappa + np.pi) % (2 * np.pi) - np.pi
    r_image_from_ecef = rotation.matrix(jitter[:, 0], jitter[:, 1], kappa) @ enu_from_ecef(cam_lat, cam_lon)
    cam_xyz = ecef_from_geodetic(cam_lat, cam_lon, np.full(n_cam, cam_h_m), a_m, flat)
    if crs is None:
        lam = np.radians(cam_lon)  # a circular mean: the antimeridian is no edge
        crs = _project_crs(o, float(np.mean(cam_lat)), math.degrees(math.atan2(np.sin(lam).sum(), np.cos(lam).sum())))

    def edge_mm(photo: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Distance (mm) of the images of x (P×K×3 ECEF) to the usable format edge of photo (P,)."""
        q = np.einsum("pij,pkj->pki", r_image_from_ecef[photo], x - cam_xyz[photo][:, None, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = -o.focal_length_mm * q[..., :2] / q[..., 2:3]
        e = np.minimum(half_x_mm - np.abs(xy[..., 0]), half_y_mm - np.abs(xy[..., 1]))
        return np.where(q[..., 2] < 0, e, -np.inf)

    # 2. ground points along each strip's geodesic, offset across track by a geodesic at right angles
    flight_index = {(int(s), int(i)): j for j, (s, i) in enumerate(zip(photo_strip, station_of))}

    def photo_at(s: int, i: np.ndarray) -> np.ndarray:
        return np.array([flight_index.get((s, int(k)), -1) for k in i], int)

    strip, across, kind, station, slot, lo, hi, required = _layout(
        o, rng, base_m, spacing_m, across_mm * to_m, half_along_m, half_across_m, photo_at)
    heights = o.ground_height_m + rng.uniform(-0.5, 0.5, strip.size) * o.relief_m
    wide = np.where(kind == 0, 0.12 * across_mm * to_m, 0.0)  # triple-overlap rows may move across too
    along, across, lat, lon = _place(geod, lines, strip, across, heights, lo, hi, wide, required, kind != 2,
                                     rng.random((strip.size, 3)), edge_mm, a_m, flat, half_across_m)
    xyz = ecef_from_geodetic(lat, lon, heights, a_m, flat)

    # 3. collinearity in ECEF: q ∝ A R_enu_from_ecef(camera) (X − C); x = −f qx/qz, y = −f qy/qz
    # in chunks of photos (at most ~4 M photo-point pairs at a time): memory linear in the block
    hit_photo, hit_point, hit_xy = [], [], []
    step = max(1, int(4e6 // max(len(xyz), 1)))
    for a in range(0, n_cam, step):
        b = min(n_cam, a + step)
        q = np.einsum("mij,mpj->mpi", r_image_from_ecef[a:b], xyz[None, :, :] - cam_xyz[a:b, None, :])
        with np.errstate(divide="ignore", invalid="ignore"):
            ideal = -(o.focal_length_mm + o.focal_error_mm) * q[..., :2] / q[..., 2:3]  # the true f
        shifted = ideal + o.principal_point_error_mm  # on the format: the unknown principal point shift too
        inside = (q[..., 2] < 0) & (np.abs(shifted[..., 0]) <= half_x_mm) & (np.abs(shifted[..., 1]) <= half_y_mm)
        pp, jj = np.nonzero(inside)
        hit_photo.append(pp + a)
        hit_point.append(jj)
        hit_xy.append(ideal[pp, jj])
    hit_photo, hit_point = np.concatenate(hit_photo), np.concatenate(hit_point)
    hit_xy = np.concatenate(hit_xy).reshape(-1, 2)
    seen = np.bincount(hit_point, minlength=len(xyz)) >= 2
    xyz_idx, check_idx = _control(o, every_k, strip, kind, station, slot, seen, along, strip * spacing_m + across,
                                  base_m, spacing_m, across_mm * to_m)
    keep = np.flatnonzero(seen)
    keep = keep[np.lexsort((along[keep], strip[keep]))]  # ids increase along each strip
    new_index = np.full(strip.size, -1)
    new_index[keep] = np.arange(keep.size)
    point_ids = [str(j + 1) for j in range(keep.size)]
    sel = np.flatnonzero(seen[hit_point])
    obs_photo, obs_point = hit_photo[sel], new_index[hit_point[sel]]
    by = np.lexsort((obs_point, obs_photo))  # photo by photo, points by their new index
    obs_photo, obs_point, xy = obs_photo[by], obs_point[by], hit_xy[sel][by]
    _check_layout(o, photo_ids, photo_strip, obs_photo, obs_point, keep.size)

    # 4. camera effects in physical order, then the measuring instrument, then noise
    xy, camera_toml, fid_rows = _observe(o, xy, obs_photo, photo_ids, cam_h_m, rng)

    # 5. truth in the project CRS and angles relative to east-north-up at the project origin
    geodetic = crs.geodetic_crs.to_3d()
    fwd = Transformer.from_crs(geodetic, crs, always_xy=True)
    inv = Transformer.from_crs(crs, geodetic, always_xy=True)
    pts_enh = np.column_stack(fwd.transform(lon[keep], lat[keep], heights[keep]))
    cam_enh = np.column_stack(fwd.transform(cam_lon, cam_lat, np.full(n_cam, cam_h_m)))
    control_types = {point_ids[new_index[j]]: "XYZ" for j in xyz_idx}
    control_types.update({point_ids[new_index[j]]: "CHECK" for j in check_idx})
    ctrl = [int(pid) - 1 for pid in control_types]
    mean_enh = pts_enh[ctrl].mean(axis=0) if ctrl else pts_enh.mean(axis=0)  # no control: mean of all points
    lon0, lat0, h0 = inv.transform(*mean_enh)
    r_image_from_local = r_image_from_ecef @ enu_from_ecef(lat0, lon0)[0].T
    opk_deg = np.degrees(rotation.angles(r_image_from_local))

    # 6. files
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"simulate: --out {out} exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    im_dec = (4 if o.camera == "digital" else 6) if o.noise_um > 0 else 15  # noise-free: full precision
    strip_names = [f"S{s + 1}" for s in photo_strip]
    write_csv(out / "image_points.csv", ["photo", "point", "x", "y"],
              [[photo_ids[i], point_ids[p], *v] for i, p, v in zip(obs_photo, obs_point, xy)], im_dec)
    given = pts_enh.copy()
    if o.noise_seed is not None:  # a noise draw: the control measured with its sigmas too ([weights] below)
        crng = np.random.default_rng([o.noise_seed, 89])
        given = given + crng.standard_normal(given.shape) * [CONTROL_XY_M, CONTROL_XY_M, CONTROL_H_M]
        for pid, typ in control_types.items():
            if typ == "CHECK":
                given[int(pid) - 1] = pts_enh[int(pid) - 1]
    write_csv(out / "control.csv", ["point", "E", "N", "H", "type"],
              [[pid, *given[int(pid) - 1], typ] for pid, typ in
               sorted(control_types.items(), key=lambda kv: int(kv[0]))], 9)
    write_csv(out / "truth_points.csv", ["point", "E", "N", "H"],
              [[pid, *pts_enh[j]] for j, pid in enumerate(point_ids)], 9)
    write_csv(out / "truth_photos.csv", ["photo", "E", "N", "H", "omega_deg", "phi_deg", "kappa_deg", "strip"],
              [[photo_ids[i], *cam_enh[i], *opk_deg[i], strip_names[i]] for i in range(n_cam)], 12)
    fid_path = None
    if o.camera == "film":
        fid_path = out / "fiducials.csv"
        write_csv(fid_path, ["photo", "mark", "x", "y"], fid_rows, im_dec)
    crs_text = ":".join(crs.to_authority()) if crs.to_authority() else o.crs
    if o.gnss:  # camera positions as a GNSS/INS would give them: the truth plus noise (own seed)
        grng = np.random.default_rng([o.seed, 97] if o.noise_seed is None else [o.noise_seed, 97])
        g = cam_enh + grng.standard_normal((n_cam, 3)) * [o.gnss_xy_m, o.gnss_xy_m, o.gnss_h_m]
        write_csv(out / "photos.csv", ["photo", "E", "N", "H", "sigma_xy_m", "sigma_h_m"],
                  [[photo_ids[i], *g[i], float(o.gnss_xy_m), float(o.gnss_h_m)] for i in range(n_cam)], 6)
    write_text(out / "project.toml", _project_toml(o, crs_text, camera_toml, photo_ids, photo_strip, cam_h_m))
    write_text(out / "truth_camera.json", json.dumps(true_camera(o), indent=2) + "\n")
    return SimResult(out, out / "project.toml", out / "image_points.csv", fid_path, out / "control.csv",
                     out / "truth_points.csv", out / "truth_photos.csv", crs_text, point_ids, pts_enh,
                     photo_ids, cam_enh, opk_deg, strip_names, control_types, (lat0, lon0, h0), int(obs_photo.size))


def _observe(o: SimOptions, xy: np.ndarray, obs_photo: np.ndarray, photo_ids: list[str], cam_h_m: float, rng):
    """Ideal photo mm (N×2) → what is measured: refraction, distortion, principal point, then
    comparator (film: a random affine per photo, also applied to the fiducials) or pixels,
    then noise. Every random number is drawn whatever the switches, so that scenes differing
    only in their switches are the same scene. Returns (measured, [camera] TOML lines, fiducial rows).
    """
    n_cam = len(photo_ids)
    film_random = rng.uniform(-1, 1, (n_cam, 6))
    fid_random = rng.uniform(-1, 1, (len(FIDUCIALS_MM), 2))
    noise = rng.standard_normal((obs_photo.size, 2)) * o.noise_um * 1e-3
    fid_noise = rng.standard_normal((n_cam, len(FIDUCIALS_MM), 2)) * 0.5 * o.noise_um * 1e-3
    if o.noise_seed is not None:  # the same scene, another draw of the noise
        nrng = np.random.default_rng(o.noise_seed)
        noise = nrng.standard_normal((obs_photo.size, 2)) * o.noise_um * 1e-3
        fid_noise = nrng.standard_normal((n_cam, len(FIDUCIALS_MM), 2)) * 0.5 * o.noise_um * 1e-3
    k_refr = refraction_k(cam_h_m / 1000.0, o.ground_height_m / 1000.0)
    f_true = o.focal_length_mm + o.focal_error_mm
    if o.refraction:
        xy = add_refraction(xy, f_true, k_refr)
    camera_toml = [f"focal_length_mm = {float(o.focal_length_mm)!r}"]
    pp = np.array(PRINCIPAL_POINT_MM if o.principal_point else (0.0, 0.0))
    camera_toml.append(f"principal_point_mm = {pp.tolist()!r}")
    dk1 = radial_error_k1(o)  # an unknown radial term k1 r³ (at the ideal position, as the lens model)
    if dk1 and not (o.distortion and o.camera == "digital"):
        xy = add_distortion(xy, k=(0.0, dk1, 0.0, 0.0))
    pp = pp + o.principal_point_error_mm  # the true principal point
    if o.distortion:
        if o.camera == "digital":
            xy = add_distortion(xy, k=np.add(DIGITAL_RADIAL_K, (0.0, dk1, 0.0, 0.0)), p=DECENTERING_P)
            camera_toml.append(f"radial_distortion_k = {list(DIGITAL_RADIAL_K)!r}")
        else:
            xy = add_distortion(xy, RADIAL_RADIUS_MM, RADIAL_UM, p=DECENTERING_P)
            camera_toml += [f"radial_distortion_radius_mm = {RADIAL_RADIUS_MM.tolist()!r}",
                            f"radial_distortion_um = {RADIAL_UM.tolist()!r}"]
        camera_toml.append(f"decentering_p = {list(DECENTERING_P)!r}")
    xy = xy + pp
    fid_ids = list(FIDUCIALS_MM)
    fid_mm = np.round(np.array(list(FIDUCIALS_MM.values())) + fid_random * 0.005, 3)  # calibrated marks
    fid_rows: list[list] = []
    if o.camera == "film":
        # comparator c = t + R(θ) S x: film shrinkage/affinity, a rotation of about 0.5°, offsets ~100 mm
        fr = film_random
        theta = np.radians(0.5 + 0.3 * fr[:, 0]) * np.where(fr[:, 5] < 0, -1.0, 1.0)
        m = np.zeros((n_cam, 2, 2))
        m[:, 0, 0], m[:, 1, 1] = 1 - 1.5e-4 - 0.5e-4 * fr[:, 1], 1 - 0.5e-4 - 0.5e-4 * fr[:, 2]
        m[:, 0, 1] = 3e-5 * fr[:, 3]  # shear
        c, s = np.cos(theta), np.sin(theta)
        m = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2) @ m
        offset = np.column_stack([100.0 + 5 * fr[:, 4], 100.0 - 5 * fr[:, 5]])
        if not o.film_affinity:
            m, offset = np.broadcast_to(np.eye(2), (n_cam, 2, 2)), np.zeros((n_cam, 2))
        xy = np.einsum("nij,nj->ni", m[obs_photo], xy) + offset[obs_photo]
        marks = np.einsum("mij,fj->mfi", m, fid_mm) + offset[:, None, :] + fid_noise
        fid_rows = [[photo_ids[i], fid_ids[f], *marks[i, f]] for i in range(n_cam) for f in range(len(fid_ids))]
        camera_toml.append('interior_orientation = "affine"')
        camera_toml.append("\n[camera.fiducials_mm]")
        camera_toml += [f'"{k}" = [{v[0]!r}, {v[1]!r}]' for k, v in zip(fid_ids, fid_mm.tolist())]
        unit = 1.0
    elif o.camera == "digital":
        w, h = o.image_size_px
        xy = np.column_stack([xy[:, 0] / o.pixel_size_mm + w / 2, h / 2 - xy[:, 1] / o.pixel_size_mm])
        camera_toml += [f"pixel_size_mm = {float(o.pixel_size_mm)!r}", f"image_size_px = [{int(w)}, {int(h)}]"]
        unit = 1.0 / o.pixel_size_mm
    else:
        unit = 1.0
    return xy + noise * unit, camera_toml, fid_rows


def _project_toml(o: SimOptions, crs_text, camera_toml, photo_ids, photo_strip, cam_h_m) -> str:
    s = json.dumps  # a JSON string is a TOML basic string
    n_strips = o.n_strips
    name = o.name or f"Simulated {'block' if n_strips > 1 else 'strip'} ({len(photo_ids)} photos, 1:{o.scale:.0f})"
    lines = ["# Simulated by aerotri_core.simulate; truth in truth_points.csv and truth_photos.csv",
             "[project]", f"name = {s(name)}", f"crs = {s(crs_text)}", 'method = "strip"', "",
             "[camera]", *camera_toml, "", "[measurements]", 'image_points = "image_points.csv"']
    if o.camera == "film":
        lines.append('fiducial_marks = "fiducials.csv"')
    if o.gnss:
        lines.append('photos = "photos.csv"')
    lines += ["", "[control]", 'file = "control.csv"', ""]
    for k in range(n_strips):
        photos = ", ".join(s(p) for p, st in zip(photo_ids, photo_strip) if st == k)
        lines += ["[strip]"] if n_strips == 1 else ["[[strips]]", f'name = "S{k + 1}"']
        lines += [f"photos = [{photos}]", f"flying_height_m = {round(float(cam_h_m), 6)!r}",
                  f"ground_height_m = {float(o.ground_height_m)!r}", ""]
    lines += ["[corrections]", f"refraction = {str(o.refraction).lower()}", "earth_curvature = true", "",
              "[weights]", f"image_um = {float(max(o.noise_um, 1.0))!r}", f"control_xy_m = {CONTROL_XY_M!r}",
              f"control_h_m = {CONTROL_H_M!r}", ""]
    if o.calibrate:
        lines += ["[adjustment]", f"calibrate = {json.dumps(_calibrate_list(o))}", ""]
    return "\n".join(lines)


def write_text(path: Path, text: str) -> None:
    """Write atomically: a temporary file in the same folder, then a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
        f.write(text)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def write_csv(path: Path, header: list[str], rows: list[list], decimals: int = 6) -> None:
    """A table of the simulation (floats rounded to ``decimals``), written atomically."""
    def cell(v) -> str:
        return repr(round(float(v), decimals)) if isinstance(v, (float, np.floating)) else str(v)

    write_text(path, "\n".join([",".join(header)] + [",".join(cell(v) for v in r) for r in rows]) + "\n")
