"""Image-coordinate refinement (the paper's step 2): measured coordinates → photo mm.

In reverse physical order (docs/CONVENTIONS.md): interior orientation from the fiducial
marks (film) or the pixel grid (digital) → principal point → lens distortion (radial,
decentering) → earth curvature (LOCAL projects only) → atmospheric refraction. Each
correction is the exact inverse of its forward model (fixed-point iteration to
``TOLERANCE_MM``), so refined coordinates of noise-free data are the ideal ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.crs import is_local
from ..project import IO_MODELS, Camera, CameraKind, Project, Strip

TOLERANCE_MM = 1e-10
MAX_FIXED_POINT = 50
EARTH_RADIUS_M = 6_371_000.0


@dataclass
class InteriorOrientation:
    """Per photo: the fitted comparator → fiducial transformation and each mark's residual (µm).

    The parameters act on centred, scaled comparator coordinates (c − centre) / scale.
    """

    photo: str
    model: str
    params: np.ndarray
    centre: np.ndarray
    scale: float
    marks: list[str]
    residual_um: np.ndarray  # (n, 2) calibrated − transformed
    rms_um: float

    def apply(self, comparator: np.ndarray) -> np.ndarray:
        """Comparator coordinates (n, 2) → fiducial-system mm."""
        return io_transform(self.params, self.model, (comparator - self.centre) / self.scale)

    def unit_mm(self) -> float:
        """Size of one comparator unit in mm (the square root of the Jacobian's determinant)."""
        p = self.params
        det = p[0] * p[4] - p[1] * p[3] if self.model != "similarity" else p[0] ** 2 + p[1] ** 2
        return float(np.sqrt(abs(det))) / self.scale


@dataclass
class Refined:
    """Refined photo coordinates (mm) of the image points, row for row with the input."""

    xy_mm: np.ndarray  # (M, 2)
    sigma_mm: np.ndarray  # (M,) a-priori std of each coordinate, mm
    interior: list[InteriorOrientation]
    corrections_um: dict[str, float]  # the largest size of each correction applied, µm


# ---------------------------------------------------------------------------------------
# interior orientation


def _design(c: np.ndarray, model: str) -> tuple[np.ndarray, int]:
    """Rows of the linear(ised) design for mapping comparator c (n,2) to fiducial mm."""
    n = len(c)
    if model == "similarity":  # x = a u − b v + e, y = b u + a v + f
        a = np.zeros((2 * n, 4))
        a[0::2] = np.column_stack([c[:, 0], -c[:, 1], np.ones(n), np.zeros(n)])
        a[1::2] = np.column_stack([c[:, 1], c[:, 0], np.zeros(n), np.ones(n)])
        return a, 4
    a = np.zeros((2 * n, 6))  # affine: x = a1 u + a2 v + a3, y = b1 u + b2 v + b3
    a[0::2, 0:3] = np.column_stack([c, np.ones(n)])
    a[1::2, 3:6] = np.column_stack([c, np.ones(n)])
    return a, 6


def io_transform(params: np.ndarray, model: str, c: np.ndarray) -> np.ndarray:
    """Apply an interior-orientation transformation to comparator coordinates (n, 2)."""
    u, v = c[:, 0], c[:, 1]
    if model == "similarity":
        a, b, e, f = params
        return np.column_stack([a * u - b * v + e, b * u + a * v + f])
    if model == "affine":
        return np.column_stack([params[0] * u + params[1] * v + params[2], params[3] * u + params[4] * v + params[5]])
    a1, a2, a3, b1, b2, b3, c1, c2 = params  # projective (8 parameters)
    w = c1 * u + c2 * v + 1.0
    return np.column_stack([(a1 * u + a2 * v + a3) / w, (b1 * u + b2 * v + b3) / w])


def fit_interior(comparator: np.ndarray, calibrated_mm: np.ndarray, model: str, photo: str,
                 marks: list[str]) -> InteriorOrientation:
    """Least-squares fit of comparator → calibrated fiducial coordinates (affine, similarity, projective)."""
    need = IO_MODELS[model]
    if len(comparator) < need:
        raise InputError(
            f"photo {photo!r}: {model} interior orientation needs {need} fiducial marks, got {len(comparator)}"
        )
    # condition: work with centred, scaled comparator coordinates
    centre = comparator.mean(axis=0)
    scale = float(np.abs(comparator - centre).max()) or 1.0
    c = (comparator - centre) / scale
    if model == "projective":
        params = _fit_projective(c, calibrated_mm, photo)
    else:
        a, _ = _design(c, model)
        params, *_ = np.linalg.lstsq(a, calibrated_mm.reshape(-1), rcond=None)
    fitted = io_transform(params, model, c)
    if not np.all(np.isfinite(fitted)):
        raise InputError(f"photo {photo!r}: the fiducial marks do not determine a {model} transformation")
    res = (calibrated_mm - fitted) * 1000.0
    return InteriorOrientation(photo, model, params, centre, scale, marks, res, float(np.sqrt(np.mean(res**2))))


def _fit_projective(c: np.ndarray, x: np.ndarray, photo: str) -> np.ndarray:
    """8-parameter projective by linear DLT then Gauss–Newton."""
    n = len(c)
    u, v = c[:, 0], c[:, 1]
    a = np.zeros((2 * n, 8))
    a[0::2] = np.column_stack([u, v, np.ones(n), np.zeros((n, 3)), -x[:, 0] * u, -x[:, 0] * v])
    a[1::2] = np.column_stack([np.zeros((n, 3)), u, v, np.ones(n), -x[:, 1] * u, -x[:, 1] * v])
    p, *_ = np.linalg.lstsq(a, x.reshape(-1), rcond=None)
    for _ in range(10):
        w = p[6] * u + p[7] * v + 1.0
        fx = (p[0] * u + p[1] * v + p[2]) / w
        fy = (p[3] * u + p[4] * v + p[5]) / w
        j = np.zeros((2 * n, 8))
        j[0::2] = np.column_stack([u / w, v / w, 1 / w, np.zeros((n, 3)), -fx * u / w, -fx * v / w])
        j[1::2] = np.column_stack([np.zeros((n, 3)), u / w, v / w, 1 / w, -fy * u / w, -fy * v / w])
        r = (x - np.column_stack([fx, fy])).reshape(-1)
        if not (np.isfinite(j).all() and np.isfinite(r).all()):
            raise InputError(f"photo {photo!r}: the fiducial marks do not determine a projective transformation")
        dp, *_ = np.linalg.lstsq(j, r, rcond=None)
        p = p + dp
        if np.abs(dp).max() < 1e-14:
            break
    return p


# ---------------------------------------------------------------------------------------
# radial models: forward dr(r) at the ideal radius, and their exact inversion


def radial_distortion_mm(camera: Camera, r_mm: np.ndarray) -> np.ndarray:
    """Radial lens distortion dr (mm, positive outward) at the ideal radius r."""
    if camera.radial_radius_mm is not None:
        return _table_spline(camera)(r_mm) / 1000.0
    if camera.radial_k is not None:
        k = np.zeros(4)
        k[: len(camera.radial_k)] = camera.radial_k
        return k[0] * r_mm + k[1] * r_mm**3 + k[2] * r_mm**5 + k[3] * r_mm**7
    return np.zeros_like(r_mm)


_SPLINES: dict[bytes, object] = {}  # calibration table (its bytes) → its spline: built once, not per call
_SPLINES_MAX = 64


def _table_spline(camera: Camera):
    """The calibration table interpolated smoothly: a natural cubic spline through (0, 0); built
    once per table (a call of the image chain on a few points costs no spline construction)."""
    r, dr = camera.radial_radius_mm, camera.radial_dr_um
    assert r is not None and dr is not None  # only called for a camera with its table (read_project: both)
    key = np.asarray(r, float).tobytes() + b"|" + np.asarray(dr, float).tobytes()
    spline = _SPLINES.get(key)
    if spline is None:
        from scipy.interpolate import CubicSpline  # only for calibration tables (~80 ms to import)

        if r[0] > 0:
            r, dr = np.r_[0.0, r], np.r_[0.0, dr]
        spline = CubicSpline(r, dr, bc_type="natural", extrapolate=True)
        if len(_SPLINES) >= _SPLINES_MAX:
            _SPLINES.clear()
        _SPLINES[key] = spline
    return spline


def decentering_mm(camera: Camera, xy: np.ndarray) -> np.ndarray:
    """Brown–Conrady decentering displacement (mm) at ideal positions xy (n, 2)."""
    if camera.decentering_p is None:
        return np.zeros_like(xy)
    p1, p2 = camera.decentering_p
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    return np.column_stack([p1 * (r2 + 2 * x * x) + 2 * p2 * x * y, p2 * (r2 + 2 * y * y) + 2 * p1 * x * y])


def refraction_k(flying_height_m: float, ground_height_m: float) -> float:
    """ARDC 1959 model atmosphere (Bertram 1969): K of dr = K (r + r³/f²); heights above sea level."""
    h_fly, h_gnd = flying_height_m / 1000.0, ground_height_m / 1000.0
    if h_fly <= h_gnd or h_fly <= 0:
        raise InputError(f"flying height {flying_height_m} m must be above the ground height {ground_height_m} m")
    return (2410 * h_fly / (h_fly**2 - 6 * h_fly + 250)
            - 2410 * h_gnd**2 / ((h_gnd**2 - 6 * h_gnd + 250) * h_fly)) * 1e-6


def _invert_radial(xy_obs: np.ndarray, dr_of_r) -> np.ndarray:
    """Ideal xy from observed xy where r_obs = r + dr(r), by fixed-point iteration."""
    return _invert_radial_per_photo(xy_obs, lambda r, rows: dr_of_r(r), np.zeros(len(xy_obs), dtype=int))


def _invert_radial_per_photo(xy_obs: np.ndarray, dr_of_r_rows, photo: np.ndarray) -> np.ndarray:
    """``_invert_radial`` of the rows of many photos at once, each photo iterated until its own rows
    converge; ``dr_of_r_rows(r, rows)`` is dr at the radii r of ``rows``; ``photo`` (n,) sorted."""
    r_obs = np.hypot(xy_obs[:, 0], xy_obs[:, 1])
    r = _fixed_point_per_photo(r_obs, lambda r_now, rows: r_obs[rows] - dr_of_r_rows(r_now, rows), photo)
    scale = np.divide(r, r_obs, out=np.ones_like(r), where=r_obs > 0)
    return xy_obs * scale[:, None]


def _invert_lens(camera: Camera, xy_obs: np.ndarray, photo: np.ndarray | None = None) -> np.ndarray:
    """Remove radial distortion and decentering: solve xy + d(xy) = xy_obs.

    :param photo: (n,) sorted photo index of each row: each photo is iterated until its own
        rows converge (as if refined alone); None: the rows of one photo.
    """
    def update(xy: np.ndarray, rows: np.ndarray) -> np.ndarray:
        r = np.hypot(xy[:, 0], xy[:, 1])
        radial = np.divide(radial_distortion_mm(camera, r), r, out=np.zeros_like(r), where=r > 0)
        return xy_obs[rows] - xy * radial[:, None] - decentering_mm(camera, xy)

    return _fixed_point_per_photo(xy_obs, update, np.zeros(len(xy_obs), dtype=int) if photo is None else photo)


def _fixed_point_per_photo(x0: np.ndarray, update, photo: np.ndarray) -> np.ndarray:
    """x ← update(x[rows], rows) until no value of a photo's rows changes by ``TOLERANCE_MM`` or more,
    photo by photo (at most ``MAX_FIXED_POINT`` times): the photos' own iterations, run together."""
    x = x0.copy()
    rows = np.arange(len(x))
    for _ in range(MAX_FIXED_POINT):
        if not rows.size:
            break
        new = update(x[rows], rows)
        change = np.abs(new - x[rows]).reshape(len(rows), -1).max(axis=1)
        x[rows] = new
        p = photo[rows]
        starts = np.flatnonzero(np.r_[True, p[1:] != p[:-1]])
        done = np.maximum.reduceat(change, starts) < TOLERANCE_MM  # NaN: not done
        if done.all():
            break
        if done.any():
            rows = rows[~np.repeat(done, np.diff(np.r_[starts, len(rows)]))]
    return x


# ---------------------------------------------------------------------------------------


def film_io(io: InteriorOrientation | None, photo: str) -> InteriorOrientation:
    """The interior orientation of a film photo, which every film photo has (``refine``)."""
    assert io is not None, f"photo {photo!r}: a film photo without its interior orientation"
    return io


def photo_mm_from_measured(project: Project, photo: str, xy: np.ndarray,
                           io: InteriorOrientation | None) -> np.ndarray:
    """Measured coordinates → fiducial-system (film) or sensor (digital) mm, before the principal point."""
    cam = project.camera_of(photo)
    if cam.kind == CameraKind.FILM:
        return film_io(io, photo).apply(xy)
    if cam.kind == CameraKind.DIGITAL:
        w, h = cam.image_size_px
        s = cam.pixel_size_mm
        return np.column_stack([(xy[:, 0] - w / 2) * s, (h / 2 - xy[:, 1]) * s])
    return xy.copy()


def measurement_unit_mm(project: Project, photo: str, io: InteriorOrientation | None) -> float:
    """Size of one measurement unit in photo mm (for sigmas given in that unit)."""
    return _unit_mm(project.camera_of(photo), photo, io)


def _unit_mm(cam: Camera, photo: str, io: InteriorOrientation | None) -> float:
    if cam.kind == CameraKind.FILM:
        return film_io(io, photo).unit_mm()
    if cam.kind == CameraKind.DIGITAL:
        return cam.pixel_size_mm
    return 1.0


def refine(project: Project) -> Refined:
    """Refine every image measurement of the project's photos (step 2 of the paper).

    InputError when the fiducial marks do not fit (``interior_misfit``) or a result is not
    finite (``check_finite``).
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # checked by check_finite
        return _refine(project)


@dataclass
class _PhotoRows:
    """One photo to refine: its rows of the image points, camera, strip and interior orientation."""

    photo: str
    rows: np.ndarray
    camera: Camera
    strip: Strip
    io: InteriorOrientation | None


def _refine(project: Project) -> Refined:
    ip = project.image_points
    xy_out = np.full_like(ip.xy, np.nan)
    sigma_out = np.full(len(ip.photo), np.nan)
    interior: list[InteriorOrientation] = []
    sizes = {"interior_orientation": 0.0, "principal_point": 0.0, "lens_distortion": 0.0,
             "earth_curvature": 0.0, "refraction": 0.0}
    photos, misfits = _photos_to_refine(project, interior)
    if photos:
        # every photo's rows, photo after photo (photo ids sorted); each correction over all rows at once
        rows = np.concatenate([p.rows for p in photos])
        photo = np.repeat(np.arange(len(photos)), np.array([len(p.rows) for p in photos]))
        xy = _photo_mm(project, photos, rows, photo)
        _check_format_and_strips(project, photos, rows, photo, xy)
        sizes["interior_orientation"] = max([p.io.rms_um for p in photos if p.io is not None], default=0.0)  # film
        sizes["principal_point"] = max(float(np.hypot(*cam.principal_point_mm)) * 1000
                                       for cam in {p.camera.name: p.camera for p in photos}.values())
        xy = xy - np.array([p.camera.principal_point_mm for p in photos])[photo]  # principal point
        ideal = np.empty_like(xy)
        for cam, sel in _rows_by_camera(photos, photo):  # lens distortion (radial table/coefficients, decentering)
            ideal[sel] = _invert_lens(cam, xy[sel], photo[sel])
        sizes["lens_distortion"] = max(sizes["lens_distortion"], _max_shift_um(xy, ideal))
        f = np.array([p.camera.focal_length_mm for p in photos])[photo]
        fly = np.array([p.strip.flying_height_m for p in photos])[photo]
        gnd = np.array([p.strip.ground_height_m for p in photos])[photo]
        if is_local(project.crs) and project.options.earth_curvature:
            # earth curvature, classical image correction: dr = −r³ (H − h) / (2 R f²)
            c = (fly - gnd) / (2 * EARTH_RADIUS_M * f * f)
            new = _invert_radial_per_photo(ideal, lambda r, at: -c[at] * r**3, photo)
            sizes["earth_curvature"] = max(sizes["earth_curvature"], _max_shift_um(ideal, new))
            ideal = new
        if project.options.refraction:
            k = np.array([refraction_k(p.strip.flying_height_m, p.strip.ground_height_m) for p in photos])[photo]
            new = _invert_radial_per_photo(ideal, lambda r, at: k[at] * (r + r**3 / (f[at] * f[at])),
                                           photo)  # dr = K (r + r³/f²)
            sizes["refraction"] = max(sizes["refraction"], _max_shift_um(ideal, new))
            ideal = new
        xy_out[rows] = ideal
        unit = np.array([_unit_mm(p.camera, p.photo, p.io) for p in photos])[photo]
        given = ip.sigma[rows]
        sigma_out[rows] = np.where(np.isnan(given), project.weights.image_um / 1000.0, given * unit)
    if misfits:
        raise InputError(interior_gate_message(misfits, project.options.interior_tolerance_um))
    refined = Refined(xy_mm=xy_out, sigma_mm=sigma_out, interior=interior, corrections_um=sizes)
    check_finite(project, refined)
    return refined


def _photos_to_refine(project: Project, interior: list[InteriorOrientation]) -> tuple[list[_PhotoRows], list[str]]:
    """The photos of the strips in photo-id order, each film photo with its interior orientation
    (appended to ``interior``); film photos whose fiducial marks do not fit are left out, and
    their messages returned."""
    ip = project.image_points
    strip_of = {p: s for s in project.strips for p in s.photos}
    photos: list[_PhotoRows] = []
    misfits: list[str] = []
    order = np.argsort(ip.photo, kind="stable")
    bounds = np.flatnonzero(np.r_[True, ip.photo[order][1:] != ip.photo[order][:-1], True])
    for a, b in zip(bounds[:-1], bounds[1:]):
        rows = order[a:b]
        photo = str(ip.photo[rows[0]])
        if photo not in strip_of:
            continue
        cam = project.camera_of(photo)
        io = None
        if cam.kind == CameraKind.FILM:
            fm = project.fiducials
            assert fm is not None  # read_project: a film photo comes with its fiducial marks
            sel = np.flatnonzero(fm.photo == photo)
            marks = fm.mark[sel].tolist()
            calibrated = np.array([cam.fiducials_mm[m] for m in marks])
            io = fit_interior(fm.xy[sel], calibrated, cam.interior_orientation, photo, marks)
            interior.append(io)
            tolerance = project.options.interior_tolerance_um
            if project.image_path(photo) is not None:  # the comparator units are the scan's pixels
                tolerance = scan_gate_um(io, tolerance)
            misfit = interior_misfit(io, fm.xy[sel], calibrated, tolerance, [fm.where[k] for k in sel])
            if misfit is not None:
                misfits.append(misfit)
                continue
        photos.append(_PhotoRows(photo, rows, cam, strip_of[photo], io))
    return photos, misfits


def _rows_by_camera(photos: list[_PhotoRows], photo: np.ndarray):
    """(camera, row mask) for each camera of ``photos`` (rows as indexed by ``photo``)."""
    names = np.array([p.camera.name for p in photos])
    for name in dict.fromkeys(names.tolist()):
        cam = next(p.camera for p in photos if p.camera.name == name)
        yield cam, (names == name)[photo]


def _photo_mm(project: Project, photos: list[_PhotoRows], rows: np.ndarray, photo: np.ndarray) -> np.ndarray:
    """``photo_mm_from_measured`` of every row: per film photo its interior orientation, per digital
    camera its pixel grid over all its rows."""
    ip = project.image_points
    xy = ip.xy[rows].astype(float, copy=True)
    for cam, sel in _rows_by_camera(photos, photo):
        if cam.kind == CameraKind.DIGITAL:
            w, h = cam.image_size_px
            s = cam.pixel_size_mm
            xy[sel] = np.column_stack([(xy[sel, 0] - w / 2) * s, (h / 2 - xy[sel, 1]) * s])
        elif cam.kind == CameraKind.FILM:
            for j in np.unique(photo[sel]).tolist():
                at = photo == j
                xy[at] = film_io(photos[j].io, photos[j].photo).apply(xy[at])
    return xy


def _check_format_and_strips(project: Project, photos: list[_PhotoRows], rows: np.ndarray, photo: np.ndarray,
                             xy_mm: np.ndarray) -> None:
    """The error a photo-by-photo refinement raises first: at the first photo with a point outside
    it (``_check_inside_format``) or, with refraction, in a strip flown below its ground height."""
    half = np.array([_format_half_mm(p.camera) for p in photos])[photo]
    outside = ~(np.abs(xy_mm) <= half[:, None]).all(axis=1)
    first_outside = int(photo[np.argmax(outside)]) if outside.any() else len(photos)
    first_low, low_error = len(photos), None
    if project.options.refraction:
        for j, p in enumerate(photos):
            try:
                refraction_k(p.strip.flying_height_m, p.strip.ground_height_m)
            except InputError as exc:
                first_low, low_error = j, exc
                break
    if first_outside < len(photos) and first_outside <= first_low:
        at = photo == first_outside
        _check_inside_format(project, photos[first_outside].photo, rows[at], xy_mm[at], photos[first_outside].camera)
    if low_error is not None:
        raise InputError(f"strip {photos[first_low].strip.name!r}: {low_error}") from None


def _format_half_mm(cam: Camera) -> float:
    """Half the size (mm) of the square within which a camera's refined points must lie."""
    if cam.kind == CameraKind.FILM:
        return max(np.abs(np.array(list(cam.fiducials_mm.values()))).max() * 1.25, 10.0)
    return 2.0 * cam.focal_length_mm + 150.0


def _check_inside_format(project: Project, photo: str, rows: np.ndarray, xy_mm: np.ndarray, cam: Camera) -> None:
    """After interior orientation every point must lie on the photo (or near it)."""
    half = _format_half_mm(cam)
    bad = ~(np.abs(xy_mm) <= half).all(axis=1)
    if bad.any():
        k = np.flatnonzero(bad)[0]
        r = rows[k]
        ip = project.image_points
        raise InputError(
            f"{ip.where[r]}: point {str(ip.point[r])!r} on photo {photo!r} maps to ({xy_mm[k, 0]:.1f}, "
            f"{xy_mm[k, 1]:.1f}) mm, outside the photo (|x|, |y| ≤ {half:.0f} mm); check its coordinates and units"
        )


def _max_shift_um(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.hypot(*(a - b).T).max(initial=0.0)) * 1000.0


# ---------------------------------------------------------------------------------------
# interior orientation as a gate; every refined number finite


SCAN_GATE_PX = 0.3  # on a scan the gate is never tighter than this many pixels: the marks' own precision


def scan_gate_um(io: InteriorOrientation, tolerance_um: float) -> float:
    """The gate for marks measured on a scan (comparator units = scan pixels): ``tolerance_um``, or
    ``SCAN_GATE_PX`` of the scan's pixel where that is larger — a mark is measured to a fraction of a
    pixel (the measuring's bound is 0.3 px), so on a coarse scan (a 300 µm sample: 30 µm is 0.1 px)
    a well-measured mark is no misfit; at 7–100 µm, where archives are scanned, ``tolerance_um``
    governs. A gross error (a calibrated coordinate off by 0.5 mm, mislabelled marks) stays far above."""
    return max(float(tolerance_um), SCAN_GATE_PX * io.unit_mm() * 1000.0)


def interior_misfit(io: InteriorOrientation, comparator: np.ndarray, calibrated_mm: np.ndarray,
                    tolerance_um: float, where: list[str]) -> str | None:
    """None if every mark's residual is within ``tolerance_um``; else a message naming the photo and
    the marks that do not fit, with a mark-id mix-up named when swapping two marks' calibrated
    values makes every residual fit. (Marks measured on a scan: pass ``scan_gate_um(io, tolerance)``.)"""
    size = np.hypot(io.residual_um[:, 0], io.residual_um[:, 1])
    if size.max(initial=0.0) <= tolerance_um:
        return None
    bad = np.flatnonzero(size > tolerance_um)
    listed = ", ".join(f"{io.marks[k]!r} ({size[k]:.0f} µm)" for k in bad[np.argsort(-size[bad])])
    msg = (f"photo {io.photo!r}: the fiducial marks do not fit the camera's calibrated fiducials_mm "
           f"({io.model} interior orientation, RMS {io.rms_um:.0f} µm); residuals above "
           f"{tolerance_um:g} µm at mark(s) {listed} ({where[0].split(',')[0]})")
    swap = _swap_that_fits(comparator, calibrated_mm, io, tolerance_um)
    if swap is not None:
        a, b = swap
        msg += (f". Swapping marks {io.marks[a]!r} and {io.marks[b]!r} fits: are their ids mixed up "
                f"(in the fiducial measurements, {where[a]} and {where[b]}, or in [camera.fiducials_mm])?")
    return msg


def _swap_that_fits(comparator: np.ndarray, calibrated_mm: np.ndarray, io: InteriorOrientation,
                    tolerance_um: float) -> tuple[int, int] | None:
    n = len(calibrated_mm)
    if n <= IO_MODELS[io.model]:  # no redundancy: any assignment fits exactly
        return None
    best = None
    for a in range(n):
        for b in range(a + 1, n):
            perm = calibrated_mm.copy()
            perm[[a, b]] = perm[[b, a]]
            try:
                trial = fit_interior(comparator, perm, io.model, io.photo, io.marks)
            except InputError:
                continue
            worst = float(np.hypot(*trial.residual_um.T).max())
            if worst <= tolerance_um and (best is None or worst < best[0]):
                best = (worst, a, b)
    return None if best is None else (best[1], best[2])


def interior_gate_message(misfits: list[str], tolerance_um: float) -> str:
    head = misfits[0]
    if len(misfits) > 1:
        others = [m.split(":", 1)[0].removeprefix("photo ") for m in misfits[1:]]
        head += (f" — and {len(others)} more photo(s) do not fit either: {', '.join(others[:10])}"
                 + (" …" if len(others) > 10 else ""))
    return head + (f". The tolerance is [adjustment] interior_tolerance_um = {tolerance_um:g}; "
                   "check the calibrated fiducial coordinates and the mark ids")


CAMERA_PARAMETERS = ("focal_length_mm", "principal_point_mm", "radial_distortion_um", "radial_distortion_k",
                     "decentering_p", "pixel_size_mm", "fiducials_mm")


def check_finite(project: Project, refined: Refined) -> None:
    """Every refined coordinate must be a finite number; a correction that makes one infinite or NaN
    (a focal length in metres, an absurd distortion coefficient) is an error naming the camera and
    the parameter to look at."""
    ip = project.image_points
    in_strip = np.isin(ip.photo, project.photos)
    bad = np.flatnonzero(in_strip & ~np.isfinite(refined.xy_mm).all(axis=1))
    if not bad.size:
        return
    r = bad[0]
    photo = str(ip.photo[r])
    cam = project.camera_of(photo)
    raise InputError(
        f"{ip.where[r]}: point {str(ip.point[r])!r} on photo {photo!r}: the refinement gives no finite "
        f"photo coordinate ({len(bad)} such measurement(s)); {suspect_parameter(project, cam)}"
    )


def suspect_parameter(project: Project, cam: Camera) -> str:
    """Which parameter of the camera most likely makes the refinement blow up, as a phrase.

    The lens correction is inverted by fixed-point iteration, which diverges where the slope
    of dr(r) reaches 1 on the photo; a slope above 0.5 (or any non-finite dr) names the
    distortion parameter, else the focal length is checked against the format.
    """
    where = f"camera {cam.name!r}"
    fmt_mm = 0.0
    if cam.fiducials_mm:
        fmt_mm = float(np.abs(np.array(list(cam.fiducials_mm.values()))).max())
    elif cam.kind == CameraKind.DIGITAL:
        fmt_mm = max(cam.image_size_px) * cam.pixel_size_mm / 2
    r_max = max(fmt_mm, 1.0) * 1.5
    r = np.linspace(0.0, r_max, 301)
    with np.errstate(all="ignore"):
        dr = radial_distortion_mm(cam, r)
        slope = np.abs(np.gradient(dr, r))
    if not (np.isfinite(slope).all() and slope.max() < 0.5):
        k = int(np.argmax(np.nan_to_num(slope, nan=np.inf)))
        param = ("radial_distortion_k = " + str(cam.radial_k.tolist()) if cam.radial_k is not None
                 else "radial_distortion_um")
        return (f"{where} {param} gives a distortion of {dr[k]:.3g} mm at r = {r[k]:.0f} mm, which cannot be "
                "inverted (dr = k0 r + k1 r³ + k2 r⁵ + k3 r⁷ with r and dr in mm; are the coefficients for "
                "another unit or normalisation?)")
    if cam.decentering_p is not None and not np.abs(cam.decentering_p).max() * 3 * r_max < 0.5:
        return f"{where} decentering_p = {cam.decentering_p.tolist()} is far too large (mm⁻¹)"
    f = cam.focal_length_mm
    if f < 1.0 or (fmt_mm and f < fmt_mm / 50):
        return (f"{where} focal_length_mm = {f:g} is too small for a photo of {2 * fmt_mm:.0f} mm "
                "(given in metres or cm instead of mm?)")
    return (f"check {where}'s focal_length_mm, principal_point_mm and distortion "
            f"({', '.join(CAMERA_PARAMETERS)})")
