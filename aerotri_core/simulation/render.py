"""Rendered test scans with their truth: the scene of ``simulate`` as images.

``simulate_rendered(SimOptions(...), RenderOptions(...), out_dir)`` flies the strip with
``simulate`` and then renders it (``render``):

* **terrain**: a smooth random surface (value noise, three octaves from 1600 m down) scaled
  to ``ground_height_m ± relief_m/2``, written as ``dem.tif`` (float32, project CRS); the
  ground points are moved onto it (``truth_points.csv`` and ``control.csv`` rewritten);
* **ground texture**: multi-scale value noise (octaves from ``texture_cell_m`` up by
  factors of two, deterministic from the seed), written as ``truth_ortho.tif`` (uint8,
  project CRS). It is the true orthophoto: every scan is rendered by sampling it;
* **scans** ``scans/{photo}.tif`` (8-bit grey, tiled GeoTIFF without georeferencing): each
  scan pixel is taken back through the exact image model (``imaging.forward.ImageModel``:
  scan px → film mm by the inverse of the true interior orientation → principal point →
  lens distortion → refraction → ray) and cut with the terrain (secant iteration on the
  ray parameter), then the texture is sampled there. Film scans show the film format,
  the fiducial marks in a chosen style at the calibrated positions, film affinity
  (shrinkage, shear, a small rotation), the scan's orientation (0/90/180/270°, mirrored
  or not) and grey-value noise; digital images are the sensor itself. Rendering goes by
  blocks of ``block_px`` (the ray geometry on a coarse grid every ``grid_step_px`` pixels,
  interpolated: the map is smooth), so memory is bounded for any scan size.

The project is rewritten to measure on the scans: ``[photos] images = "scans/{photo}.tif"``,
``image_points.csv`` and ``fiducials.csv`` in scan pixels (x = column, y = row, origin at the
top-left corner, docs/CONVENTIONS.md) with the simulation's noise. Beside them the truth for
judging measurement code: ``truth_image_points_px.csv`` and ``truth_fiducials_px.csv``
(noise-free scan px) and ``truth_scans.csv`` (each scan's orientation and the affine
``scan px = A · fiducial mm + t``).
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry import rotation
from ..geometry.collinearity import collinearity
from ..geometry.frames import LocalFrame, project_origin
from ..imaging.forward import ImageModel, image_model
from ..imaging.refine import InteriorOrientation
from ..project import CameraKind, read_project
from ..raster import GeoTiffWriter, GridSpec, open_raster, sample
from .simulate import SimOptions, SimResult, simulate, write_csv, write_text

FIDUCIAL_STYLES = ("cross", "dot", "cross_in_circle", "notch")
SCAN_ORIENTATIONS = ("0", "90", "180", "270", "0m", "90m", "180m", "270m")
FRAME_DN = 12.0  # unexposed film around the format
MARK_BACKGROUND_DN = 35.0
MARK_DN = 235.0
TERRAIN_CELLS_M = (1600.0, 800.0, 400.0)
TERRAIN_WEIGHTS = (1.0, 0.45, 0.2)
NOISE_TILE_PX = 256  # the grey noise is drawn per tile of the scan: the same whatever the block size


@dataclass
class RenderOptions:
    """How to render. Lengths in the units of their names.

    ``scan_orientations`` is cycled over the photos in flight order: "0", "90", "180", "270"
    (the film turned counter-clockwise on the scanner by that angle), with "m" appended for
    a mirrored scan (emulsion down: the film flipped left–right before turning).
    """

    scan_resolution_um: float = 100.0  # film: scan pixel on the film
    scan_margin_mm: float = 5.0  # film: scanned around the format
    scan_offset_mm: float = 1.5  # film: the film is placed on the scanner within ± this
    scan_orientations: tuple[str, ...] = ("0",)
    fiducial_style: str = "cross"
    fiducial_size_mm: float = 0.0  # 0: max(2 mm, 16 scan px); the mark's round patch has a radius of
    # 0.75 of this + 3 scan px (``RenderResult.mark_patch_radius_mm``)
    grey_noise_dn: float = 3.0  # gaussian noise of the scans, std in grey values
    texture_cell_m: float = 0.0  # finest texture octave; 0: 3 scan pixels on the ground
    texture_octaves: int = 8
    ortho_gsd_m: float = 0.0  # truth_ortho.tif; 0: half a scan pixel on the ground
    dem_spacing_m: float = 10.0
    block_px: int = 512  # render blocks (a multiple of 256)
    grid_step_px: int = 16  # the ray geometry is computed exactly every so many pixels
    seed: int | None = None  # None: the simulation's seed


@dataclass
class RenderResult:
    """What ``render`` wrote (paths) and the truth it used."""

    out_dir: Path
    project_path: Path
    scans: dict[str, Path]
    dem_path: Path
    truth_ortho_path: Path
    truth_image_points_path: Path
    truth_fiducials_path: Path | None
    truth_scans_path: Path
    scan_gsd_m: float  # a scan pixel on the ground at the mean terrain height (nadir)
    ortho_gsd_m: float
    scan_size_px: dict[str, tuple[int, int]] = field(default_factory=dict)
    scan_affine: dict[str, np.ndarray] = field(default_factory=dict)  # film: 2×3 [A | t], scan px = A·mm + t
    mark_patch_radius_mm: float = 0.0  # film: the uniform round patch around each mark


# ---------------------------------------------------------------- value noise (separable)


def _hash_unit(i: np.ndarray, j: np.ndarray, seed: int) -> np.ndarray:
    """Deterministic values in [−1, 1) at integer lattice points (a splitmix64-style mix)."""
    with np.errstate(over="ignore"):
        h = i.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        h ^= j.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
        h ^= np.uint64((seed * 0x165667B19E3779F9) % (1 << 64))
        h ^= h >> np.uint64(30)
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(27)
        h *= np.uint64(0x94D049BB133111EB)
        h ^= h >> np.uint64(31)
    return (h >> np.uint64(11)).astype(np.float64) * (2.0 / 2.0**53) - 1.0


def _bspline_weights(x: np.ndarray) -> tuple[np.ndarray, int]:
    """Weights (len(x) × lattice) of the uniform cubic B-spline through lattice values: C2, and
    without the plateaus at the lattice points that faded linear value noise has."""
    i0 = np.floor(x).astype(np.int64)
    t = x - i0
    b = np.stack([(1 - t) ** 3, 3 * t**3 - 6 * t**2 + 4, -3 * t**3 + 3 * t**2 + 3 * t + 1, t**3]) / 6.0
    lo = int(i0.min()) - 1
    w = np.zeros((x.size, int(i0.max()) - lo + 3))
    rows = np.arange(x.size)
    for k in range(4):
        w[rows, i0 - lo - 1 + k] = b[k]
    return w, lo


def value_noise(e_m: np.ndarray, n_m: np.ndarray, cell_m: float, seed: int) -> np.ndarray:
    """Value noise on the rectilinear grid e_m (W,) × n_m (H,): an H × W array in [−1, 1].

    Separable: V = W_n · L · W_eᵀ with L the lattice values around the grid and W the cubic
    B-spline weights (std about 0.33).
    """
    off_e, off_n = (_hash_unit(np.array([seed]), np.array([7]), 99)[0] + 1) * 0.5, \
                   (_hash_unit(np.array([seed]), np.array([11]), 99)[0] + 1) * 0.5
    we, e0 = _bspline_weights(np.asarray(e_m) / cell_m + off_e)
    wn, n0 = _bspline_weights(np.asarray(n_m) / cell_m + off_n)
    jj, ii = np.meshgrid(np.arange(n0, n0 + wn.shape[1]), np.arange(e0, e0 + we.shape[1]), indexing="ij")
    lattice = _hash_unit(ii, jj, seed)
    return wn @ lattice @ we.T


def texture_dn(e_m: np.ndarray, n_m: np.ndarray, cell_m: float, octaves: int, seed: int) -> np.ndarray:
    """The ground texture (grey values 1…254) on the grid e_m × n_m: octaves of value noise from
    ``cell_m`` up by factors of two, amplitudes growing slowly (as cell^0.15: fine detail for
    matching at full resolution, coarse detail for overviews), plus soft-edged bright and dark
    spots about two cells across (blobs and corners for feature detectors)."""
    total = np.zeros((len(n_m), len(e_m)))
    norm = 0.0
    for k in range(octaves):
        a = 2.0 ** (0.15 * k)
        total += a * value_noise(e_m, n_m, cell_m * 2.0**k, seed * 1000 + k + 1)
        norm += a * a
    s = value_noise(e_m, n_m, 2.0 * cell_m, seed * 1000 + 97)
    spots = np.sign(s) * np.clip((np.abs(s) - 0.4) / 0.2, 0.0, 1.0)
    return np.clip(128.0 + 180.0 * total / math.sqrt(norm) + 70.0 * spots, 1.0, 254.0)


def terrain_m(e_m: np.ndarray, n_m: np.ndarray, seed: int) -> np.ndarray:
    """Unscaled smooth terrain on the grid (H × W), roughly in [−1, 1]."""
    return sum(w * value_noise(e_m, n_m, c, seed * 1000 + 500 + k)
               for k, (c, w) in enumerate(zip(TERRAIN_CELLS_M, TERRAIN_WEIGHTS)))


# ---------------------------------------------------------------- fiducial marks


def mark_coverage(dx_mm: np.ndarray, dy_mm: np.ndarray, style: str, size_mm: float, line_mm: float,
                  pixel_mm: float, outward: np.ndarray) -> np.ndarray:
    """Coverage (0…1, anti-aliased over one scan pixel) of a mark centred at (0, 0) in fiducial mm.

    cross: two bars ``size_mm`` long; dot: a disc of diameter ``size_mm/2``; cross_in_circle: a
    cross ``size_mm`` long in a ring of diameter ``0.8·size_mm``; notch: a 60° V of depth
    ``size_mm/2`` opening towards ``outward`` (unit vector, away from the format centre) with
    its apex at the mark position.
    """
    half, hw = size_mm / 2, line_mm / 2
    if style in ("cross", "cross_in_circle"):
        bar_h = np.maximum(np.abs(dx_mm) - half, np.abs(dy_mm) - hw)
        bar_v = np.maximum(np.abs(dy_mm) - half, np.abs(dx_mm) - hw)
        sd = np.minimum(bar_h, bar_v)
        if style == "cross_in_circle":
            sd = np.minimum(sd, np.abs(np.hypot(dx_mm, dy_mm) - 0.4 * size_mm) - hw)
    elif style == "dot":
        sd = np.hypot(dx_mm, dy_mm) - size_mm / 4
    elif style == "notch":
        a = dx_mm * outward[0] + dy_mm * outward[1]
        b = -dx_mm * outward[1] + dy_mm * outward[0]
        s, c = math.sin(math.radians(30)), math.cos(math.radians(30))
        sd = np.maximum(np.abs(b) * c - a * s, a - half)
    else:
        raise InputError(f"render: fiducial_style must be one of {', '.join(FIDUCIAL_STYLES)}, got {style!r}")
    return np.clip(0.5 - sd / pixel_mm, 0.0, 1.0)


# ---------------------------------------------------------------- scan geometry


def scan_affine(orientation: str, resolution_mm: float, size_px: int, film_m: np.ndarray,
                offset_mm: np.ndarray) -> np.ndarray:
    """The 2×3 affine [A | t] with scan px = A · fiducial mm + t.

    fiducial mm (x right, y up) → film deformation ``film_m`` (2×2) → mirror (x → −x) → the
    counter-clockwise turn → scan px (col = centre + u/res, row = centre − v/res).
    """
    if orientation not in SCAN_ORIENTATIONS:
        raise InputError(f"render: scan orientation must be one of {', '.join(SCAN_ORIENTATIONS)}, "
                         f"got {orientation!r}")
    mirror = orientation.endswith("m")
    theta = math.radians(float(orientation.rstrip("m")))
    c, s = round(math.cos(theta)), round(math.sin(theta))
    turn = np.array([[c, -s], [s, c]], float)
    flip = np.diag([-1.0, 1.0]) if mirror else np.eye(2)
    to_px = np.diag([1.0, -1.0]) / resolution_mm
    a = to_px @ turn @ flip @ film_m
    t = np.full(2, size_px / 2.0) + to_px @ offset_mm
    return np.column_stack([a, t])


def _io_from_affine(photo: str, at: np.ndarray) -> InteriorOrientation:
    """The interior orientation (scan px → fiducial mm) that inverts scan px = A·mm + t exactly."""
    ai = np.linalg.inv(at[:, :2])
    b = -ai @ at[:, 2]
    params = np.array([ai[0, 0], ai[0, 1], b[0], ai[1, 0], ai[1, 1], b[1]])
    return InteriorOrientation(photo, "affine", params, np.zeros(2), 1.0, [], np.zeros((0, 2)), 0.0)


@dataclass
class _Pose:
    centre_local: np.ndarray  # (3,)
    r_image_from_local: np.ndarray  # (3, 3)


class _Terrain:
    """The DEM as the renderer and the orthophoto see it: dem.tif, bilinear."""

    def __init__(self, path: Path, what: str = "DEM"):
        self.reader = open_raster(path, what)
        grid = self.reader.grid()
        assert grid is not None  # the DEM the renderer wrote itself: north-up (_write_grid)
        self.grid: GridSpec = grid

    def height(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        col, row = self.grid.pixel_of(e_m, n_m)
        v, ok = sample(self.reader, col, row)
        return np.where(ok, v[0], np.nan)


def _ground_of_rays(frame: LocalFrame, pose: _Pose, ideal_mm: np.ndarray, f_mm: float, terrain: _Terrain,
                    h0_m: float) -> np.ndarray:
    """Where rays through ideal photo mm (N×2) meet the terrain: project CRS E, N, H (N×3, NaN if not).

    Ray X = C + λ·Aᵀ(x, y, −f) in the local frame; the secant method on g(λ) = H(X) − T(E, N).
    """
    q = np.column_stack([ideal_mm, np.full(len(ideal_mm), -f_mm)])
    d = q @ pose.r_image_from_local  # rows of Aᵀ q
    c = pose.centre_local
    h_c = frame.crs_from_local(c[None])[0, 2]

    def g(lam):
        enh = frame.crs_from_local(c + lam[:, None] * d)
        return enh, enh[:, 2] - terrain.height(enh[:, 0], enh[:, 1])

    with np.errstate(divide="ignore", invalid="ignore"):
        lam0 = (h0_m - h_c) / d[:, 2]
    lam0 = np.where(lam0 > 0, lam0, np.nan)
    lam1 = lam0 * 1.02
    _, g0 = g(lam0)
    enh, g1 = g(lam1)
    for _ in range(60):
        with np.errstate(divide="ignore", invalid="ignore"):
            step = g1 * (lam1 - lam0) / (g1 - g0)
        step = np.where(np.abs(g1) < 1e-6, 0.0, step)
        lam0, g0 = lam1, g1
        lam1 = lam1 - step
        enh, g1 = g(lam1)
        if np.nanmax(np.abs(g1), initial=0.0) < 1e-5:
            break
    enh[~(np.abs(g1) < 1e-3)] = np.nan
    return enh


def _linear_weights(x: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Weights (len(x) × len(knots)) of piecewise-linear interpolation between increasing knots."""
    k = np.clip(np.searchsorted(knots, x, side="right") - 1, 0, len(knots) - 2)
    t = (x - knots[k]) / (knots[k + 1] - knots[k])
    w = np.zeros((x.size, knots.size))
    rows = np.arange(x.size)
    w[rows, k] = 1 - t
    w[rows, k + 1] = t
    return w


def _grid_knots(start: int, n: int, step: int) -> np.ndarray:
    """Pixel-centre positions of the scan-wide lattice every ``step`` pixels (k·step + 0.5) that
    bracket [start, start + n): the same lattice whatever the block, so blocks agree."""
    first = (start // step) * step
    last = -(-(start + n - 1) // step) * step
    k = np.arange(first, last + 1, step, dtype=float) + 0.5
    if len(k) == 1:
        k = np.r_[k, k[0] + step]
    return k


@dataclass
class _PhotoScene:
    photo: str
    model: ImageModel
    pose: _Pose
    size_px: tuple[int, int]  # W, H
    at: np.ndarray | None  # film: scan px = A·mm + t
    marks_mm: dict[str, np.ndarray]
    index: int


def _render_scan(path: Path, sc: _PhotoScene, frame: LocalFrame, terrain: _Terrain, truth, truth_grid: GridSpec,
                 o: RenderOptions, half_format_mm: tuple[float, float], h0_m: float, seed: int,
                 mark_size_mm: float, line_mm: float, pixel_mm: float) -> None:
    w_px, h_px = sc.size_px
    film = sc.model.camera.kind == CameraKind.FILM
    f_mm = sc.model.camera.focal_length_mm
    window_mm = 0.75 * mark_size_mm + 3 * pixel_mm
    marks = list(sc.marks_mm.items())
    with GeoTiffWriter(path, w_px, h_px, 1, np.uint8) as out:
        for row0 in range(0, h_px, o.block_px):
            for col0 in range(0, w_px, o.block_px):
                bw, bh = min(o.block_px, w_px - col0), min(o.block_px, h_px - row0)
                kc, kr = _grid_knots(col0, bw, o.grid_step_px), _grid_knots(row0, bh, o.grid_step_px)
                gc, gr = np.meshgrid(kc, kr)
                px = np.column_stack([gc.ravel(), gr.ravel()])
                ideal = sc.model.ideal_from_measured(px)
                enh = _ground_of_rays(frame, sc.pose, ideal, f_mm, terrain, h0_m)
                fid = sc.model.fiducial_mm_from_measured(px)
                wc = _linear_weights(col0 + np.arange(bw) + 0.5, kc)
                wr = _linear_weights(row0 + np.arange(bh) + 0.5, kr)

                def up(v, wr=wr, wc=wc, shape=gc.shape):
                    return wr @ v.reshape(shape) @ wc.T

                e, n = up(enh[:, 0]), up(enh[:, 1])
                tc, tr = truth_grid.pixel_of(e, n)
                val, ok = sample(truth, tc, tr)
                dn = np.where(ok, val[0], FRAME_DN)
                if film:
                    fx, fy = up(fid[:, 0]), up(fid[:, 1])
                    outside = (np.abs(fx) > half_format_mm[0]) | (np.abs(fy) > half_format_mm[1])
                    dn[outside] = FRAME_DN
                    for _mark, m_mm in marks:
                        dx, dy = fx - m_mm[0], fy - m_mm[1]
                        near = np.hypot(dx, dy) <= window_mm  # a round uniform patch around the mark
                        if not near.any():
                            continue
                        outward = m_mm / max(float(np.hypot(*m_mm)), 1e-9)
                        cov = mark_coverage(dx[near], dy[near], o.fiducial_style, mark_size_mm, line_mm,
                                            pixel_mm, outward)
                        dn[near] = MARK_BACKGROUND_DN + (MARK_DN - MARK_BACKGROUND_DN) * cov
                dn = dn + _grey_noise(seed, sc.index, col0, row0, bw, bh, o.grey_noise_dn)
                out.write(col0, row0, np.clip(np.rint(dn), 0, 255).astype(np.uint8))


def _grey_noise(seed: int, photo_index: int, col0: int, row0: int, w: int, h: int, sigma: float) -> np.ndarray:
    """Gaussian noise of a block, drawn per NOISE_TILE_PX tile so that it does not depend on the block size."""
    if sigma <= 0:
        return np.zeros((h, w))
    out = np.empty((h, w))
    t = NOISE_TILE_PX
    for tr in range(row0 // t, (row0 + h - 1) // t + 1):
        for tc in range(col0 // t, (col0 + w - 1) // t + 1):
            tile = np.random.default_rng([seed, 77, photo_index, tr, tc]).standard_normal((t, t)) * sigma
            r0, c0 = max(tr * t, row0), max(tc * t, col0)
            r1, c1 = min((tr + 1) * t, row0 + h), min((tc + 1) * t, col0 + w)
            out[r0 - row0:r1 - row0, c0 - col0:c1 - col0] = tile[r0 - tr * t:r1 - tr * t, c0 - tc * t:c1 - tc * t]
    return out


# ---------------------------------------------------------------- the whole scene


def _read_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _grid_over(e_lo: float, n_lo: float, e_hi: float, n_hi: float, gsd: float) -> GridSpec:
    x0, y1 = math.floor(e_lo / gsd) * gsd, math.ceil(n_hi / gsd) * gsd
    w = int(math.ceil((e_hi - x0) / gsd))
    h = int(math.ceil((y1 - n_lo) / gsd))
    return GridSpec(x0, y1, gsd, w, h)


def _write_grid(path: Path, grid: GridSpec, wkt: str, dtype, fill, block: int = 1024) -> None:
    """Write a georeferenced single-band raster block by block; ``fill(e (w,), n (h,))`` → h × w."""
    with GeoTiffWriter(path, grid.width, grid.height, 1, dtype, grid=grid, wkt=wkt) as out:
        for row0 in range(0, grid.height, block):
            for col0 in range(0, grid.width, block):
                bw, bh = min(block, grid.width - col0), min(block, grid.height - row0)
                e = grid.x0_m + (col0 + np.arange(bw) + 0.5) * grid.gsd_m
                n = grid.y0_m - (row0 + np.arange(bh) + 0.5) * grid.gsd_m
                out.write(col0, row0, fill(e, n).astype(dtype))


def render(sim: SimResult, sim_options: SimOptions, options: RenderOptions | None = None) -> RenderResult:
    """Render the scans of a simulated project (written by ``simulate`` into ``sim.out_dir``) and
    rewrite the project to measure on them. See the module docstring."""
    o = options or RenderOptions()
    so = sim_options
    if o.fiducial_style not in FIDUCIAL_STYLES:
        raise InputError(f"render: fiducial_style must be one of {', '.join(FIDUCIAL_STYLES)}, "
                         f"got {o.fiducial_style!r}")
    for s in o.scan_orientations:
        if s not in SCAN_ORIENTATIONS:
            raise InputError(f"render: scan orientation must be one of {', '.join(SCAN_ORIENTATIONS)}, got {s!r}")
    if o.block_px <= 0 or o.block_px % 256:
        raise InputError(f"render: block_px must be a positive multiple of 256, got {o.block_px}")
    if not o.scan_resolution_um > 0 or o.grid_step_px < 1:
        raise InputError("render: scan_resolution_um must be positive and grid_step_px at least 1")
    seed = so.seed if o.seed is None else o.seed
    out = Path(sim.out_dir)
    project = read_project(sim.project_path)
    cam = project.camera_of(project.photos[0])
    film = cam.kind == CameraKind.FILM
    if cam.kind == CameraKind.PHOTO_MM:
        raise InputError("render: camera 'mm' has no image to render; use camera 'film' or 'digital'")
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    rng = np.random.default_rng([seed, 4242])

    # scan geometry per photo
    res_mm = o.scan_resolution_um / 1000.0
    if film:
        half_fmt = (so.format_mm / 2, so.format_mm / 2)
        size = int(math.ceil((so.format_mm + 2 * o.scan_margin_mm) / res_mm / 2) * 2)
        pixel_mm = res_mm
    else:
        w_px, h_px = cam.image_size_px
        half_fmt = (w_px * cam.pixel_size_mm / 2, h_px * cam.pixel_size_mm / 2)
        pixel_mm = cam.pixel_size_mm
    above_m = so.scale * so.focal_length_mm / 1000.0
    scan_gsd = pixel_mm * so.scale / 1000.0
    truth_gsd = o.ortho_gsd_m or scan_gsd / 2
    cell_m = o.texture_cell_m or 3.0 * scan_gsd
    mark_size = o.fiducial_size_mm or max(2.0, 16 * pixel_mm)
    line_mm = max(0.06, 1.5 * pixel_mm)

    truth_photos = {r["photo"]: r for r in _read_csv(sim.truth_photos_path)}
    scenes: list[_PhotoScene] = []
    for i, photo in enumerate(project.photos):
        tp = truth_photos[photo]
        enh = np.array([[float(tp["E"]), float(tp["N"]), float(tp["H"])]])
        ang = np.radians([float(tp["omega_deg"]), float(tp["phi_deg"]), float(tp["kappa_deg"])])
        pose = _Pose(frame.local_from_crs(enh)[0], rotation.matrix(*ang))
        u = rng.uniform(-1, 1, 6)
        if film:
            theta = math.radians(0.4 * u[0])
            deform = np.array([[math.cos(theta), -math.sin(theta)], [math.sin(theta), math.cos(theta)]]) @ \
                np.array([[1 - 1.5e-4 - 0.5e-4 * u[1], 3e-5 * u[3]], [0.0, 1 - 0.5e-4 - 0.5e-4 * u[2]]])
            if not so.film_affinity:
                deform = np.eye(2)
            at = scan_affine(o.scan_orientations[i % len(o.scan_orientations)], res_mm, size, deform,
                             o.scan_offset_mm * u[4:6])
            io = _io_from_affine(photo, at)
            model = image_model(project, photo, io)
            scenes.append(_PhotoScene(photo, model, pose, (size, size), at, dict(cam.fiducials_mm), i))
        else:
            scenes.append(_PhotoScene(photo, image_model(project, photo, None), pose, cam.image_size_px, None, {}, i))

    # extent: the format corners on the lowest terrain, with a margin
    corners = np.array([[sx * half_fmt[0], sy * half_fmt[1]] for sx in (-1, 1) for sy in (-1, 1)])
    low = so.ground_height_m - so.relief_m / 2 - 10.0
    pts = []
    for sc in scenes:
        q = np.column_stack([corners, np.full(4, -cam.focal_length_mm)]) @ sc.pose.r_image_from_local
        c = sc.pose.centre_local
        lam = (low - frame.origin_enh[2] - c[2]) / q[:, 2]
        pts.append(frame.crs_from_local(c + lam[:, None] * q))
    pts = np.vstack(pts)
    margin = 0.1 * above_m
    e_lo, n_lo = pts[:, :2].min(axis=0) - margin
    e_hi, n_hi = pts[:, :2].max(axis=0) + margin
    wkt = frame.wkt

    # terrain → dem.tif; texture → truth_ortho.tif
    dem_grid = _grid_over(e_lo, n_lo, e_hi, n_hi, o.dem_spacing_m)
    e_all = dem_grid.x0_m + (np.arange(dem_grid.width) + 0.5) * dem_grid.gsd_m
    n_all = dem_grid.y0_m - (np.arange(dem_grid.height) + 0.5) * dem_grid.gsd_m
    raw = terrain_m(e_all, n_all, seed)  # the DEM grid is small (tens of metres spacing)
    lo_r, hi_r = float(raw.min()), float(raw.max())
    scale = so.relief_m / (hi_r - lo_r) if hi_r > lo_r else 0.0
    mid = 0.5 * (lo_r + hi_r)
    dem_path, truth_path = out / "dem.tif", out / "truth_ortho.tif"
    _write_grid(dem_path, dem_grid, wkt, np.float32,
                lambda e, n: so.ground_height_m + (terrain_m(e, n, seed) - mid) * scale)
    truth_grid = _grid_over(e_lo, n_lo, e_hi, n_hi, truth_gsd)
    _write_grid(truth_path, truth_grid, wkt, np.uint8,
                lambda e, n: np.rint(texture_dn(e, n, cell_m, o.texture_octaves, seed)))
    terrain = _Terrain(dem_path)

    # ground points onto the terrain; truth image points and fiducials in scan px
    truth_pts = _read_csv(sim.truth_points_path)
    ids = [r["point"] for r in truth_pts]
    enh = np.array([[float(r["E"]), float(r["N"]), float(r["H"])] for r in truth_pts])
    enh[:, 2] = terrain.height(enh[:, 0], enh[:, 1])
    if np.isnan(enh[:, 2]).any():
        raise InputError("render: a ground point lies outside the rendered terrain")
    local = frame.local_from_crs(enh)
    img_rows, fid_rows, scan_rows = [], [], []
    noise_px = (so.noise_um / 1000.0) / pixel_mm
    meas_rng = np.random.default_rng([seed, 31337])
    for sc in scenes:
        xy, depth, _, _ = collinearity(np.array([cam.focal_length_mm]), sc.pose.centre_local[None],
                                       np.array(rotation.angles(sc.pose.r_image_from_local))[None], local,
                                       np.zeros(len(ids), int), np.arange(len(ids)), jacobian=False)
        px = sc.model.measured_from_ideal(xy)
        fid = sc.model.fiducial_mm_from_measured(px)
        keep = (depth < 0) & (np.abs(fid[:, 0]) <= half_fmt[0] - 2 * pixel_mm - 1.0) & \
               (np.abs(fid[:, 1]) <= half_fmt[1] - 2 * pixel_mm - 1.0)
        window_mm = 0.75 * mark_size + 3 * pixel_mm + 0.5
        for m_mm in sc.marks_mm.values():
            keep &= np.hypot(fid[:, 0] - m_mm[0], fid[:, 1] - m_mm[1]) > window_mm
        for j in np.flatnonzero(keep):
            img_rows.append([sc.photo, ids[j], float(px[j, 0]), float(px[j, 1])])
        if sc.at is not None:
            for mark, m_mm in sc.marks_mm.items():
                c = sc.at[:, :2] @ m_mm + sc.at[:, 2]
                fid_rows.append([sc.photo, mark, float(c[0]), float(c[1])])
            orient = o.scan_orientations[sc.index % len(o.scan_orientations)]
            scan_rows.append([sc.photo, orient.rstrip("m"), str(orient.endswith("m")).lower(), sc.size_px[0],
                              sc.size_px[1], *[float(v) for v in sc.at.ravel()]])
        else:
            scan_rows.append([sc.photo, "0", "false", sc.size_px[0], sc.size_px[1], *[math.nan] * 6])
    seen: dict[str, int] = {}
    for r in img_rows:
        seen[str(r[1])] = seen.get(str(r[1]), 0) + 1

    # the scans
    scans_dir = out / "scans"
    scans_dir.mkdir(exist_ok=True)
    truth = open_raster(truth_path, "truth orthophoto")
    scans = {}
    try:
        for sc in scenes:
            path = scans_dir / f"{sc.photo}.tif"
            _render_scan(path, sc, frame, terrain, truth, truth_grid, o, half_fmt, so.ground_height_m, seed,
                         mark_size, line_mm, pixel_mm)
            scans[sc.photo] = path
    finally:
        truth.close()
        terrain.reader.close()

    # the truth and the measurements (with the simulation's noise) in scan px
    dec = 6
    write_csv(out / "truth_image_points_px.csv", ["photo", "point", "x", "y"], img_rows, dec)
    meas = [[p, q, x + meas_rng.standard_normal() * noise_px, y + meas_rng.standard_normal() * noise_px]
            for p, q, x, y in img_rows]
    write_csv(out / "image_points.csv", ["photo", "point", "x", "y"], meas, dec)
    fid_truth_path = None
    if film:
        fid_truth_path = out / "truth_fiducials_px.csv"
        write_csv(fid_truth_path, ["photo", "mark", "x", "y"], fid_rows, dec)
        write_csv(out / "fiducials.csv", ["photo", "mark", "x", "y"],
                  [[p, m, x + meas_rng.standard_normal() * noise_px / 2, y + meas_rng.standard_normal() * noise_px / 2]
                   for p, m, x, y in fid_rows], dec)
    write_csv(out / "truth_scans.csv", ["photo", "rotation_deg", "mirrored", "width_px", "height_px",
                                        "a11", "a12", "tx", "a21", "a22", "ty"], scan_rows, 12)
    write_csv(out / "truth_points.csv", ["point", "E", "N", "H"], [[i, *v] for i, v in zip(ids, enh)], 9)
    ctrl = _read_csv(out / "control.csv")
    by_id = dict(zip(ids, enh))
    write_csv(out / "control.csv", ["point", "E", "N", "H", "type"],
              [[r["point"], *by_id[r["point"]], r["type"]] for r in ctrl], 9)
    toml = (out / "project.toml").read_text(encoding="utf-8").rstrip("\n")
    if "[photos]" not in toml:
        toml += ('\n\n# rendered by aerotri_core.simulation.render: scans, dem.tif, truth_ortho.tif\n'
                 '[photos]\nimages = "scans/{photo}.tif"\n')
    write_text(out / "project.toml", toml)
    # how the ground was made, for generators of more views of the same ground (simulation.reference)
    write_text(out / "render.json", json.dumps({
        "seed": seed, "texture_cell_m": cell_m, "texture_octaves": o.texture_octaves, "ortho_gsd_m": truth_gsd,
        "scan_gsd_m": scan_gsd,
        "terrain": {"ground_height_m": so.ground_height_m, "mid": mid, "scale": scale,
                    "dem_spacing_m": o.dem_spacing_m},
    }, indent=2) + "\n")
    return RenderResult(out, out / "project.toml", scans, dem_path, truth_path, out / "truth_image_points_px.csv",
                        fid_truth_path, out / "truth_scans.csv", scan_gsd, truth_gsd,
                        {sc.photo: sc.size_px for sc in scenes},
                        {sc.photo: sc.at for sc in scenes if sc.at is not None},
                        (0.75 * mark_size + 3 * pixel_mm) if film else 0.0)


def simulate_rendered(sim_options: SimOptions, options: RenderOptions | None, out_dir) -> tuple[SimResult,
                                                                                               RenderResult]:
    """``simulate`` then ``render`` into ``out_dir``."""
    sim = simulate(sim_options, out_dir)
    return sim, render(sim, sim_options, options)
