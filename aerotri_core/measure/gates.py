"""Plausibility gates of the measuring, with numbers: each an ``InputError`` naming the photo and
what is off, raised before anything is written.

* :func:`check_fiducial_request`, :func:`check_tie_request` — the options, once, through
  ``aerotri_core.options`` (finite, in range), named as both shells know them.
* :func:`interior_gate` — the interior orientation of every measured photo against the project's
  ``[adjustment] interior_tolerance_um`` (the gate of ``run``, ``imaging.refine.interior_misfit``):
  a calibrated fiducial coordinate off, mislabelled marks, a scan of another camera stop the
  measuring; the whole table is refused.
* :func:`resolution_gate` — the scan pixel given (``scan_resolution_um``) against the one the
  fiducials' spread gives (the fit), within ``RESOLUTION_TOLERANCE``.
* :func:`scan_size_gate` — before tie matching: a digital image's size against the camera's
  ``image_size_px`` (``DIGITAL_SIZE_TOLERANCE``); a film scan against its fiducial table (the
  marks on the scan, the scan's extent on the film not beyond ``FILM_EXTENT_MAX`` × the marks').
* :func:`pair_order_gate` — the pairs of successive photos of a strip: the overlap shifts the
  same way in every model of the strip (the photo frame flies with the aircraft); a model whose
  shift points against the strip's is two photos' scans swapped (or the strip's order wrong).
* :func:`array_bytes` / :func:`size_gate` — the size of the measuring's arrays before they are
  made, refused above ``max_array_mb``.
* :func:`check_out_table` — an output table that names a folder.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import options
from ..errors import InputError

# A scan pixel given and the one the fiducials' spread gives differ by film shrinkage and the
# scanner's scale — a few tenths of a percent (the reason an affine interior orientation is fitted),
# never 3 %: beyond that the number given is wrong (a 12.5 µm scan called 12 µm is 4 % off).
RESOLUTION_TOLERANCE = 0.03
# A digital image is the sensor's pixel grid: its size in px must be the camera's image_size_px
# (a converter that cuts a few rows is tolerated up to 1 %); 1 % of scale is already 0.5 mm at the
# edge of a 100 mm sensor, far beyond any measuring tolerance, so that is the most allowed.
DIGITAL_SIZE_TOLERANCE = 0.01
# A film scan holds the format and the frame around it: its shorter side on the film lies between
# the marks' span (less 3 %: marks at the very edge) and 1.5 × it (a generous frame); beyond
# either, the scan is at another resolution than the fiducial table was measured on.
FILM_EXTENT_MIN = 0.97
FILM_EXTENT_MAX = 1.5
MAX_ARRAY_MB = 2048.0  # default limit of one run's measuring arrays (max_array_mb; --max-array-mb)


def check_out_table(path, flag: str = "out_table (--out-table, Processing OUT_TABLE)") -> Path | None:
    """The table to write: a file name, not a folder (its folder must exist)."""
    if path is None:
        return None
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{flag}: {p} is a folder; give the name of the table file to write")
    if not p.parent.is_dir():
        raise InputError(f"{flag}: the folder {p.parent} of {p.name} does not exist")
    return p


def _check(field: str, check, value, *args, processing: str | None = None, flag: str | None = None, **kw):
    with options.known_as(field, processing, flag):
        return check(field, value, *args, **kw)


def check_fiducial_request(req) -> None:
    """The options of a ``FiducialRequest``."""
    _check("threshold_um", options.positive, req.threshold_um, "µm", processing="THRESHOLD_UM")
    mark = _check("mark_size_mm", options.in_range, req.mark_size_mm, 0.2, 20.0, "mm", processing="MARK_SIZE_MM")
    _check("line_mm", options.in_range, req.line_mm, 0.0, mark / 2, "mm (half the mark size at most)",
           open_low=True)
    _check("search_mm", options.in_range, req.search_mm, 0.0, 30.0, "mm", open_low=True)
    if req.scan_resolution_um is not None:
        _check("scan_resolution_um", options.in_range, req.scan_resolution_um, 1.0, 2000.0, "µm",
               processing="SCAN_RESOLUTION_UM")
    _check("min_score", options.in_range, req.min_score, 0.0, 1.0, open_low=True, open_high=True)
    _check("max_array_mb", options.positive, req.max_array_mb, "MB")
    check_out_table(req.out_table)


def check_tie_request(req, max_per_model: int) -> None:
    """The options of a ``TieRequest`` (``overview_mm_per_px`` against the scans: :func:`overview_gate`)."""
    n = _check("per_model", options.integer, req.per_model, processing="PER_MODEL")
    if not 6 <= n <= max_per_model:
        raise InputError(f"per_model must be from 6 (the six von Gruber areas) to {max_per_model}, got "
                         f"{req.per_model} ({options.shells('per_model', 'PER_MODEL')})")
    _check("template_px", options.integer, req.template_px, 9, 201)
    # 1 would accept no match (a correlation is never above 1), 0 or below any noise
    _check("min_correlation", options.in_range, req.min_correlation, 0.0, 1.0, open_low=True, open_high=True)
    if req.overview_mm_per_px is not None:
        _check("overview_mm_per_px", options.positive, req.overview_mm_per_px, "mm", flag="--overview-mm")
    _check("max_array_mb", options.positive, req.max_array_mb, "MB")
    if not isinstance(req.id_prefix, str) or not req.id_prefix or any(c in req.id_prefix for c in ',"\n\r'):
        raise InputError(f"id_prefix must be a non-empty text without commas, quotes or line ends, got "
                         f"{req.id_prefix!r} ({options.shells('id_prefix')})")
    check_out_table(req.out_table)


def size_gate(what: str, n_bytes: float, max_array_mb: float, how: str) -> None:
    """Refuse arrays above ``max_array_mb`` (MiB) before they are made."""
    mb = n_bytes / 2**20
    if mb > max_array_mb:
        raise InputError(f"{what} would need {_size(n_bytes)} of arrays, above the limit {max_array_mb:g} MB "
                         f"({options.parameter('max_array_mb')}); {how}")


def _size(n_bytes: float) -> str:
    for unit, k in (("PiB", 50), ("TiB", 40), ("GiB", 30), ("MiB", 20)):
        if n_bytes >= 2**k:
            return f"{n_bytes / 2**k:.1f} {unit}"
    return f"{n_bytes / 1024:.1f} KiB"


# the overviews of the tie matching: float32 kept (an LRU of ``keep``), while one is made its
# float64 data, the two coordinate grids and the mask test (≈ 4 × 8 bytes a pixel)
OVERVIEW_KEPT_BYTES = 4
OVERVIEW_MAKING_BYTES = 32


def overview_gate(half_mm: dict[str, tuple[float, float]], mm_per_px: float, scan_px_mm: float, keep: int,
                  max_array_mb: float, given: bool) -> None:
    """The overviews' pixel: not finer than the scans' pixel when given (nothing to gain, only
    memory), and the overviews' arrays within the limit."""
    flag = options.parameter("overview_mm_per_px", flag="--overview-mm")
    if given and mm_per_px < scan_px_mm * (1 - 1e-9):
        raise InputError(f"{flag} must be at least the scans' pixel on the photo ({scan_px_mm:.4g} mm): "
                         f"got {mm_per_px!r}; a finer overview only resamples the scan")
    if given and mm_per_px > max(max(h) for h in half_mm.values()) / 50.0:
        big = max(max(h) for h in half_mm.values())
        raise InputError(f"{flag} must be at most 1/100 of the format ({big / 50.0:.4g} mm): got {mm_per_px!r}; "
                         "a coarser overview has fewer than 100 pixels across to match on")
    px = [math.ceil(2 * h[0] / mm_per_px) * math.ceil(2 * h[1] / mm_per_px) for h in half_mm.values()]
    biggest = max(px)
    n_bytes = OVERVIEW_KEPT_BYTES * sum(sorted(px)[-keep:]) + OVERVIEW_MAKING_BYTES * biggest
    side = math.isqrt(biggest)
    size_gate(f"tie matching on overviews of {side} × {side} px ({flag} {mm_per_px:g})", n_bytes, max_array_mb,
              f"give a coarser {flag} or raise the limit")


def interior_gate(fits, tolerance_um: float) -> None:
    """Every photo's fiducial fit within ``[adjustment] interior_tolerance_um`` (the gate of ``run``);
    else one error naming the photos that do not fit (nothing is written). ``fits``: per photo
    (its ``InteriorOrientation``, the marks' scan px (n, 2), their calibrated mm (n, 2), the scan's name)."""
    from ..imaging.refine import interior_gate_message, interior_misfit, scan_gate_um

    misfits = []
    for io, comparator, calibrated, scan_name in fits:
        where = [f"measured on {scan_name}, mark {m}" for m in io.marks]
        msg = interior_misfit(io, comparator, calibrated, scan_gate_um(io, tolerance_um), where)
        if msg is not None:
            misfits.append(msg)
    if misfits:
        raise InputError(interior_gate_message(misfits, tolerance_um) + "; no fiducial table was written")


def resolution_gate(photo: str, scan_name: str, given_um: float | None, fitted_um: float) -> None:
    """The scan pixel given against the one the fiducials' spread gives."""
    if given_um is None:
        return
    off = fitted_um / given_um - 1.0
    if abs(off) > RESOLUTION_TOLERANCE:
        raise InputError(
            f"photo {photo!r}: the fiducial marks on {scan_name} give a scan pixel of {fitted_um:.3f} µm, "
            f"{100 * off:+.1f} % from {options.parameter('scan_resolution_um', 'SCAN_RESOLUTION_UM')} = "
            f"{given_um:g} µm (more than {100 * RESOLUTION_TOLERANCE:g} % is not film shrinkage); "
            "give the right resolution or leave it out (estimated from the scan)")


def scan_size_gate(project, photo: str, frame, width: int, height: int, scan_name: str) -> None:
    """A scan against its camera (digital) or its fiducial table (film), before tie matching."""
    from ..project import CameraKind
    from .scans import format_half_extent_mm

    cam = project.camera_of(photo)
    if cam.kind == CameraKind.DIGITAL:
        w, h = cam.image_size_px
        off = max(abs(width / w - 1.0), abs(height / h - 1.0))
        if off > DIGITAL_SIZE_TOLERANCE:
            raise InputError(
                f"photo {photo!r}: the image {scan_name} is {width} × {height} px but camera {cam.name!r} has "
                f"image_size_px [{w}, {h}] ({100 * off:.0f} % off, more than {100 * DIGITAL_SIZE_TOLERANCE:g} %): "
                "a reduced or another camera's image")
        return
    if cam.kind != CameraKind.FILM:
        return
    marks_mm = np.array(list(cam.fiducials_mm.values()), float)
    px = frame.px_from_mm(marks_mm)
    slack = 0.01 * max(width, height)
    if (px[:, 0] < -slack).any() or (px[:, 1] < -slack).any() or (px[:, 0] > width + slack).any() or \
            (px[:, 1] > height + slack).any():
        raise InputError(
            f"photo {photo!r}: the fiducial table puts the marks up to ({px[:, 0].max():.0f}, {px[:, 1].max():.0f}) "
            f"px, beyond the scan {scan_name} ({width} × {height} px): the scan is not the one the fiducials "
            "were measured on (another resolution?); measure the fiducials again")
    pixel_mm = math.sqrt(abs(np.linalg.det(frame.linear_mm_per_px())))
    span = 2 * format_half_extent_mm(cam)[0]
    extent = min(width, height) * pixel_mm
    if not FILM_EXTENT_MIN * span <= extent <= FILM_EXTENT_MAX * span:
        raise InputError(
            f"photo {photo!r}: the scan {scan_name} ({width} × {height} px) spans {extent:.0f} mm of film at the "
            f"fiducial table's pixel ({1000 * pixel_mm:.2f} µm), but the marks span {span:.0f} mm (a scan holds "
            f"{FILM_EXTENT_MIN:g}–{FILM_EXTENT_MAX:g} × that): the scan is not the one the fiducials were measured "
            "on (another resolution?); measure the fiducials again")


def pair_order_gate(strips, shifts: dict[tuple[str, str], np.ndarray]) -> None:
    """``shifts``: the median shift (mm, b − a) of the matches of each pair within a strip. The
    successive photos of a strip overlap on the same side: the shift of every model points the
    way of the strip's (the median direction over its pairs, next and next-but-one); a model whose
    shift points against it (cosine < 0) has two photos' scans swapped, or the strip's order wrong."""
    for s in strips:
        mine = [(ab, v) for ab, v in shifts.items() if ab[0] in s.photos and ab[1] in s.photos
                and np.all(np.isfinite(v)) and np.hypot(*v) > 0]
        if len(mine) < 2:
            continue
        units = np.array([v / np.hypot(*v) for _, v in mine])
        d = units.sum(axis=0)
        if not np.hypot(*d) > 0:
            continue
        d = d / np.hypot(*d)
        index = {p: i for i, p in enumerate(s.photos)}
        bad = [(ab, v) for ab, v in mine if index[ab[1]] - index[ab[0]] == 1 and float(np.dot(v, d)) < 0]
        if bad:
            (a, b), v = bad[0]
            raise InputError(
                f"photos {a!r} and {b!r} of strip {s.name!r}: their overlap lies on the wrong side (the pair's "
                f"matches shift by ({v[0]:.1f}, {v[1]:.1f}) mm, against the strip's direction ({d[0]:.2f}, "
                f"{d[1]:.2f})): are their scans swapped, or the strip's photo order wrong? No tie points written")
