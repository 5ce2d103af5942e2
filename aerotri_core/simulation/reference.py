"""A "modern" reference for rendered scans: the same ground photographed again years later, a
coarse DEM and a flight index — what control from a reference (``aerotri_core.georef``) is
matched against — with the truth of what changed.

``make_reference(folder, ReferenceOptions(...)) -> ReferenceResult`` reads what ``render`` wrote
(``truth_ortho.tif``, ``dem.tif``, ``truth_photos.csv``, ``project.toml``) and writes:

* ``reference.tif`` — the orthophoto of today (8-bit grey, project CRS, ``gsd_m``, 1 m by
  default), made from the true texture with
  - **its own registration error**: the reference shows the ground point P at P + d(P), with d a
    constant shift (``shift_e_m``, ``shift_n_m``) plus a smooth field of ± ``warp_m`` (value
    noise with 1.5 km cells) — every real orthophoto is off by something;
  - **another radiometry**: grey values x ∈ [0, 1] → x^``gamma`` → ``contrast`` about mid-grey,
    ``offset_dn`` → × (1 + ``shading`` · a smooth illumination field, 800 m cells) → Gaussian
    noise ``noise_dn``; another season, sensor and sun;
  - **changed ground** over at least ``changed_fraction`` of the block: new fields (striped
    rotated rectangles), forest (blobs of dark, textured canopy), buildings (clusters of roofs
    with shadows on new ground) and roads (straight bands with verges), added in turn until the
    fraction is reached;
* ``reference_changed.tif`` — the truth of the change: 1 where the reference shows new ground,
  0 where it shows the ground of the scans (uint8, the grid of ``reference.tif``);
* ``reference_dem.tif`` — the terrain on a ``dem_spacing_m`` grid (30 m by default, as
  Copernicus GLO-30) with independent Gaussian errors of ``dem_error_m`` per node (float32);
* ``flight_index.csv`` — a photos file (docs/format.md §3.5) with the approximate centres of a
  flight-index map: each true centre moved by ``approx_offset_m`` (a length drawn uniformly in
  the range, a direction uniformly), H the strip's flying height, and the sigmas
  ``approx_sigma_xy_m``, ``approx_sigma_h_m``;
* ``reference.json`` — the options, the changed fraction reached, the registration error's
  statistics, and the objects drawn.

``simulate --render --reference`` (docs/format.md §9) runs it after the render and points the
project's ``[measurements] photos`` at ``flight_index.csv``.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..options import in_range, non_negative, positive
from ..project.document import load_document
from ..raster import GeoTiffWriter, GridSpec, open_raster, sample
from .render import terrain_m, texture_dn, value_noise
from .simulate import write_csv, write_text

REGISTRATION_CELL_M = 1500.0  # the smooth part of the reference's registration error
SHADING_CELL_M = 800.0  # the illumination field
FRACTION_GRID_M = 10.0  # the changed fraction is counted on this grid over the block
BLOCK_PX = 1024
KINDS = ("field", "forest", "buildings", "road")


@dataclass
class ReferenceOptions:
    """How the modern reference differs from the scans' ground. Lengths in the units of their names."""

    gsd_m: float = 1.0
    changed_fraction: float = 0.25  # of the block's ground, at least
    shift_e_m: float = 0.3  # the registration error: constant part
    shift_n_m: float = -0.2
    warp_m: float = 0.15  # … and the amplitude of its smooth part
    gamma: float = 1.5
    contrast: float = 0.8
    offset_dn: float = 10.0
    shading: float = 0.2
    noise_dn: float = 2.0
    dem_spacing_m: float = 30.0
    dem_error_m: float = 1.0
    approx_offset_m: tuple[float, float] = (150.0, 400.0)
    approx_sigma_xy_m: float = 400.0
    approx_sigma_h_m: float = 50.0
    margin_m: float = 600.0  # the reference and the DEM reach this far beyond the rendered ground
    seed: int | None = None  # None: the render's (render.json)

    def check(self) -> None:
        positive("reference_gsd", self.gsd_m, "m")
        in_range("changed_fraction", self.changed_fraction, 0.0, 0.8)
        for name in ("shift_e_m", "shift_n_m"):
            in_range(name.removesuffix("_m"), getattr(self, name), -50.0, 50.0, "m")
        non_negative("warp", self.warp_m, "m")
        in_range("gamma", self.gamma, 0.2, 5.0)
        in_range("contrast", self.contrast, 0.1, 3.0)
        in_range("offset_dn", self.offset_dn, -128.0, 128.0)
        in_range("shading", self.shading, 0.0, 0.9)
        non_negative("noise_dn", self.noise_dn)
        positive("dem_spacing", self.dem_spacing_m, "m")
        non_negative("dem_error", self.dem_error_m, "m")
        lo, hi = self.approx_offset_m
        non_negative("approx_offset (low)", lo, "m")
        if not hi >= lo:
            raise InputError(f"approx_offset must be a range low ≤ high, got {self.approx_offset_m!r}")
        positive("approx_sigma_xy", self.approx_sigma_xy_m, "m")
        positive("approx_sigma_h", self.approx_sigma_h_m, "m")
        non_negative("margin", self.margin_m, "m")


@dataclass
class ReferenceResult:
    reference_path: Path
    changed_path: Path
    dem_path: Path
    flight_index_path: Path
    report_path: Path
    changed_fraction: float  # reached, over the block's ground
    grid: GridSpec
    objects: list[dict] = field(default_factory=list)


# ---------------------------------------------------------------- the change objects


@dataclass
class _Change:
    """One object of new ground. ``kind`` in KINDS; geometry in metres, angles in radians."""

    kind: str
    centre: tuple[float, float]
    half: tuple[float, float] = (0.0, 0.0)  # rectangle half-sizes / road half-length and half-width
    angle_rad: float = 0.0
    radius_m: float = 0.0  # forest: the blob's reach
    dn: float = 128.0  # base grey value of the new ground
    period_m: float = 8.0  # field stripes
    seed: int = 0

    def box(self) -> tuple[float, float, float, float]:
        r = self.radius_m if self.kind == "forest" else math.hypot(*self.half) + 12.0
        return self.centre[0] - r, self.centre[1] - r, self.centre[0] + r, self.centre[1] + r

    def _local(self, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.angle_rad), math.sin(self.angle_rad)
        de, dn = e - self.centre[0], n - self.centre[1]
        return c * de + s * dn, -s * de + c * dn

    def draw(self, e: np.ndarray, n: np.ndarray, value: np.ndarray, changed: np.ndarray) -> None:
        """Paint the object into ``value`` (grey 0…255 before the radiometry) where it lies; mark ``changed``."""
        u, v = self._local(e, n)
        if self.kind == "field":
            inside = (np.abs(u) <= self.half[0]) & (np.abs(v) <= self.half[1])
            if inside.any():
                stripes = 30.0 * np.sin(2 * math.pi * u[inside] / self.period_m)
                value[inside] = self.dn + stripes + 10.0 * _noise_at(e[inside], n[inside], 5.0, self.seed)
        elif self.kind == "road":
            inside = (np.abs(u) <= self.half[0]) & (np.abs(v) <= self.half[1] + 1.5)
            if inside.any():
                core = np.abs(v[inside]) <= self.half[1]
                value[inside] = np.where(core, self.dn, 80.0)
        elif self.kind == "forest":
            near = np.hypot(e - self.centre[0], n - self.centre[1]) <= self.radius_m
            if near.any():
                en, nn = e[near], n[near]
                reach = 1.0 - np.hypot(en - self.centre[0], nn - self.centre[1]) / self.radius_m
                blob = _noise_at(en, nn, 0.6 * self.radius_m, self.seed) + 1.2 * reach - 0.6
                inside = np.zeros_like(near)
                inside[near] = blob > 0
                crowns = _noise_at(e[inside], n[inside], 3.0, self.seed + 1)
                value[inside] = self.dn + 45.0 * np.clip(crowns, -1, 1)
            else:
                inside = near
        else:  # buildings: a cluster of roofs with shadows on new ground
            inside = (np.abs(u) <= self.half[0]) & (np.abs(v) <= self.half[1])
            if inside.any():
                uu, vv = u[inside], v[inside]
                lot = 32.0
                iu, iv = np.floor(uu / lot), np.floor(vv / lot)
                fu, fv = uu - (iu + 0.5) * lot, vv - (iv + 0.5) * lot
                size = 7.0 + 4.0 * (_hash01(iu, iv, self.seed) - 0.5)
                roof = (np.abs(fu) <= size) & (np.abs(fv) <= 0.7 * size)
                shadow = ~roof & (fu > size) & (fu <= size + 4.0) & (np.abs(fv) <= 0.7 * size)
                out = np.full(uu.shape, 115.0)
                out[shadow] = 35.0
                out[roof] = np.where(fv[roof] > 0, 225.0, 185.0)
                value[inside] = out
        changed |= inside


def _noise_at(e: np.ndarray, n: np.ndarray, cell_m: float, seed: int) -> np.ndarray:
    """Value noise at scattered positions (the renderer's noise is on grids): the grid through
    their bounding box at a fraction of a cell, sampled bilinearly."""
    if e.size == 0:
        return np.zeros(0)
    step = cell_m / 4.0
    ge = np.arange(e.min() - step, e.max() + 2 * step, step)
    gn = np.arange(n.min() - step, n.max() + 2 * step, step)
    grid = value_noise(ge, gn, cell_m, seed)
    return ndimage.map_coordinates(grid, [(n - gn[0]) / step, (e - ge[0]) / step], order=1, mode="nearest")


def _hash01(i: np.ndarray, j: np.ndarray, seed: int) -> np.ndarray:
    from .render import _hash_unit

    return 0.5 * (_hash_unit(i.astype(np.int64), j.astype(np.int64), seed) + 1.0)


def _draw_objects(rng: np.random.Generator, area: tuple[float, float, float, float], inside_block,
                  target: float, seed: int) -> tuple[list[_Change], float]:
    """Objects of new ground, the kinds in turn, until ``target`` of the block's ground is covered
    (counted on a FRACTION_GRID_M grid; ``inside_block(e, n)`` marks the block's ground)."""
    e0, n0, e1, n1 = area
    ge = np.arange(e0 + FRACTION_GRID_M / 2, e1, FRACTION_GRID_M)
    gn = np.arange(n0 + FRACTION_GRID_M / 2, n1, FRACTION_GRID_M)
    gee, gnn = np.meshgrid(ge, gn)
    block = inside_block(gee, gnn)
    if not block.any():
        raise InputError("reference: the block has no ground inside the rendered area")
    changed = np.zeros(gee.shape, bool)
    dummy = np.zeros(gee.shape)
    objects: list[_Change] = []
    k = 0
    sel = np.flatnonzero(block.ravel())
    while changed[block].mean() < target and k < 400:
        kind = KINDS[k % len(KINDS)]
        at = sel[int(rng.integers(len(sel)))]
        c = (float(gee.ravel()[at]), float(gnn.ravel()[at]))
        ang = float(rng.uniform(0, math.pi))
        s = seed * 1000 + 700 + k
        if kind == "field":
            obj = _Change(kind, c, (float(rng.uniform(120, 260)), float(rng.uniform(90, 180))), ang,
                          dn=float(rng.uniform(70, 200)), period_m=float(rng.uniform(6, 14)), seed=s)
        elif kind == "forest":
            obj = _Change(kind, c, angle_rad=ang, radius_m=float(rng.uniform(220, 400)), dn=float(rng.uniform(50, 80)),
                          seed=s)
        elif kind == "buildings":
            obj = _Change(kind, c, (float(rng.uniform(90, 170)), float(rng.uniform(90, 170))), ang, seed=s)
        else:
            obj = _Change(kind, c, (float(rng.uniform(600, 1500)), float(rng.uniform(3.0, 5.0))), ang,
                          dn=float(rng.uniform(160, 200)), seed=s)
        obj.draw(gee, gnn, dummy, changed)
        objects.append(obj)
        k += 1
    return objects, float(changed[block].mean())


# ---------------------------------------------------------------- the reference


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _registration(e: np.ndarray, n: np.ndarray, o: ReferenceOptions, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """d(E, N): where the reference shows the ground point at (E, N), relative to it (m)."""
    de = o.shift_e_m + o.warp_m * 3.0 * value_noise(e, n, REGISTRATION_CELL_M, seed * 1000 + 301)
    dn = o.shift_n_m + o.warp_m * 3.0 * value_noise(e, n, REGISTRATION_CELL_M, seed * 1000 + 302)
    return de, dn


def _radiometry(v: np.ndarray, e: np.ndarray, n: np.ndarray, o: ReferenceOptions, seed: int,
                rng: np.random.Generator) -> np.ndarray:
    x = np.clip(v / 255.0, 0.0, 1.0) ** o.gamma
    y = 255.0 * (o.contrast * (x - 0.5) + 0.5) + o.offset_dn
    y *= 1.0 + o.shading * 3.0 * value_noise(e, n, SHADING_CELL_M, seed * 1000 + 303)
    if o.noise_dn > 0:
        y += rng.standard_normal(y.shape) * o.noise_dn
    return np.clip(np.rint(y), 0, 255)


def make_reference(folder, options: ReferenceOptions | None = None) -> ReferenceResult:
    """Write the modern reference, its change mask, the coarse DEM and the flight index into
    ``folder`` (a folder ``simulate --render`` wrote). See the module docstring."""
    o = options or ReferenceOptions()
    o.check()
    out = Path(folder)
    for name in ("truth_ortho.tif", "dem.tif", "truth_photos.csv", "project.toml", "render.json"):
        if not (out / name).is_file():
            raise InputError(f"reference: {out / name} is missing; make the folder with simulate --render")
    made = json.loads((out / "render.json").read_text(encoding="utf-8"))
    seed = int(made["seed"]) if o.seed is None else int(o.seed)
    ground = _Ground(made)
    rng = np.random.default_rng([seed, 2024])
    doc = load_document(out / "project.toml")
    strips = doc.get("strips") or [doc.get("strip", {})]
    flying = {str(p): float(s["flying_height_m"]) for s in strips for p in s.get("photos", [])}
    photos = _rows(out / "truth_photos.csv")
    truth = open_raster(out / "truth_ortho.tif", "truth orthophoto")
    dem = open_raster(out / "dem.tif", "DEM")
    try:
        tg, dg = truth.grid(), dem.grid()
        assert tg is not None and dg is not None  # written by render: north-up grids
        ground.check_against(truth, tg)
        wkt = truth.wkt
        gsd = o.gsd_m
        m = o.margin_m
        grid = GridSpec(math.floor((tg.x0_m - m) / gsd) * gsd, math.ceil((tg.y0_m + m) / gsd) * gsd, gsd,
                        int(math.ceil((tg.width * tg.gsd_m + 2 * m) / gsd)),
                        int(math.ceil((tg.height * tg.gsd_m + 2 * m) / gsd)))
        centres = np.array([[float(r["E"]), float(r["N"])] for r in photos])
        # the block's ground: within the footprint's half-size of a nadir (the photos' scale)
        above = np.mean([flying.get(r["photo"], float(r["H"])) for r in photos]) - float(
            np.mean(sample(dem, *dg.pixel_of(centres[:, 0], centres[:, 1]))[0][0]))
        half = 0.5 * 230.0 / 152.847 * above * 0.95  # the simulator's film format and focal length

        def inside_block(e, n):
            d = np.full(np.shape(e), np.inf)
            for c in centres:
                d = np.minimum(d, np.maximum(np.abs(e - c[0]), np.abs(n - c[1])))
            return d <= half

        area = (grid.x0_m, grid.y0_m - grid.height * gsd, grid.x0_m + grid.width * gsd, grid.y0_m)
        objects, fraction = _draw_objects(rng, area, inside_block, o.changed_fraction, seed)
        boxes = [ob.box() for ob in objects]
        ref_path, mask_path = out / "reference.tif", out / "reference_changed.tif"
        noise_rng = np.random.default_rng([seed, 2025])
        with GeoTiffWriter(ref_path, grid.width, grid.height, 1, np.uint8, grid=grid, wkt=wkt) as w_ref, \
                GeoTiffWriter(mask_path, grid.width, grid.height, 1, np.uint8, grid=grid, wkt=wkt) as w_mask:
            for row0 in range(0, grid.height, BLOCK_PX):
                for col0 in range(0, grid.width, BLOCK_PX):
                    bw, bh = min(BLOCK_PX, grid.width - col0), min(BLOCK_PX, grid.height - row0)
                    e1, n1 = grid.centres(col0, row0, bw, bh)
                    de, dn = _registration(e1[0], n1[:, 0], o, seed)
                    # the reference pixel at X shows the ground at X − d(X): the true texture averaged over
                    # one reference pixel there
                    value = ground.box_sample(truth, tg, e1 - de, n1 - dn, gsd)
                    changed = np.zeros((bh, bw), bool)
                    b = (e1.min(), n1.min(), e1.max(), n1.max())
                    for ob, bx in zip(objects, boxes):
                        if bx[2] < b[0] or bx[0] > b[2] or bx[3] < b[1] or bx[1] > b[3]:
                            continue
                        ob.draw(e1, n1, value, changed)
                    grey = _radiometry(value, e1[0], n1[:, 0], o, seed, noise_rng)
                    w_ref.write(col0, row0, grey.astype(np.uint8)[None])
                    w_mask.write(col0, row0, changed.astype(np.uint8)[None])
        # the coarse DEM with its errors: the rendered terrain (dem.tif) where it is, its formula beyond
        sp = o.dem_spacing_m
        cgrid = GridSpec(math.floor(area[0] / sp) * sp, math.ceil(area[3] / sp) * sp, sp,
                         int(math.ceil((area[2] - math.floor(area[0] / sp) * sp) / sp)),
                         int(math.ceil((math.ceil(area[3] / sp) * sp - area[1]) / sp)))
        ce, cn = cgrid.centres(0, 0, cgrid.width, cgrid.height)
        hv, hok = sample(dem, *dg.pixel_of(ce, cn))
        heights = np.where(hok, hv[0], ground.terrain(ce[0], cn[:, 0]))
        heights = (heights + rng.standard_normal(ce.shape) * o.dem_error_m).astype(np.float32)
        dem_path = out / "reference_dem.tif"
        with GeoTiffWriter(dem_path, cgrid.width, cgrid.height, 1, np.float32, grid=cgrid, wkt=wkt) as w_dem:
            w_dem.write(0, 0, heights[None])
    finally:
        truth.close()
        dem.close()
    # the flight index: approximate centres
    lo, hi = o.approx_offset_m
    rows = []
    for r in photos:
        mm, a = float(rng.uniform(lo, hi)), float(rng.uniform(0, 2 * math.pi))
        rows.append([r["photo"], float(r["E"]) + mm * math.sin(a), float(r["N"]) + mm * math.cos(a),
                     flying.get(r["photo"], float(r["H"])), o.approx_sigma_xy_m, o.approx_sigma_h_m])
    index_path = out / "flight_index.csv"
    write_csv(index_path, ["photo", "E", "N", "H", "sigma_xy_m", "sigma_h_m"], rows, 3)
    # the registration error's statistics over the block
    ge = np.linspace(area[0], area[2], 64)
    gn = np.linspace(area[1], area[3], 64)
    de, dn = _registration(ge, gn, o, seed)
    drawn = [{"kind": ob.kind, "centre": list(ob.centre)} for ob in objects]
    report = {
        "options": asdict(o), "seed": seed, "changed_fraction": fraction,
        "registration_error_m": {"mean_e": float(de.mean()), "mean_n": float(dn.mean()),
                                 "rms": float(np.sqrt(np.mean(de**2 + dn**2))),
                                 "max": float(np.hypot(de, dn).max())},
        "objects": drawn,
        "files": {"reference": ref_path.name, "changed": mask_path.name, "dem": dem_path.name,
                  "flight_index": index_path.name},
    }
    write_text(out / "reference.json", json.dumps(report, indent=2) + "\n")
    return ReferenceResult(ref_path, mask_path, dem_path, index_path, out / "reference.json", fraction, grid, drawn)


class _Ground:
    """The rendered ground as the renderer made it (render.json): its texture and terrain as
    formulas, so that a reference can reach beyond the rendered area."""

    def __init__(self, made: dict):
        self.seed = int(made["seed"])
        self.cell_m, self.octaves = float(made["texture_cell_m"]), int(made["texture_octaves"])
        t = made["terrain"]
        self.h0, self.mid, self.scale = float(t["ground_height_m"]), float(t["mid"]), float(t["scale"])

    def texture(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        """The truth orthophoto's grey values on the grid e_m (W,) × n_m (H,), as render writes them."""
        return np.rint(texture_dn(e_m, n_m, self.cell_m, self.octaves, self.seed))

    def terrain(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        return self.h0 + (terrain_m(e_m, n_m, self.seed) - self.mid) * self.scale

    def check_against(self, truth, tg: GridSpec) -> None:
        """The formula gives truth_ortho.tif's values (else render.json is not this folder's)."""
        c0, r0 = tg.width // 2, tg.height // 2
        data, ok = truth.read(c0, r0, 16, 16)
        e, n = tg.centres(c0, r0, 16, 16)
        v = self.texture(e[0], n[:, 0])
        if not ok.all() or np.abs(v - data[0]).max() > 1:
            raise InputError("reference: render.json does not describe truth_ortho.tif (the texture differs); make "
                             "the folder again with simulate --render")

    def box_sample(self, truth, tg: GridSpec, e: np.ndarray, n: np.ndarray, size_m: float) -> np.ndarray:
        """The mean of the true texture over a square of ``size_m`` centred at each (E, N) (h × w):
        on the rendered ground, truth_ortho.tif's pixels box-filtered (k × k, k = size / its GSD)
        and sampled bilinearly — exactly what the scans saw; beyond it, which no scan sees, the
        texture's formula at the positions themselves."""
        k = max(1, int(round(size_m / tg.gsd_m)))
        col, row = tg.pixel_of(e, n)
        out = np.zeros(e.shape)
        inside = (col >= k + 1) & (row >= k + 1) & (col <= tg.width - k - 1) & (row <= tg.height - k - 1)
        if (~inside).any():
            out[~inside] = self.texture(e[0], n[:, 0])[~inside]
        if inside.any():
            ci, ri = col[inside], row[inside]
            c0, r0 = int(math.floor(ci.min())) - k - 2, int(math.floor(ri.min())) - k - 2
            c1, r1 = int(math.ceil(ci.max())) + k + 2, int(math.ceil(ri.max())) + k + 2
            data, ok = truth.read(c0, r0, c1 - c0, r1 - r0)
            box = ndimage.uniform_filter(np.where(ok, data[0], 0).astype(float), size=k, mode="nearest")
            # uniform_filter's window of size k at index i covers the pixels i − k//2 … i − k//2 + k − 1:
            # its centre lies at the continuous (corner-origin) position i + ½ − off
            off = (k // 2) - (k - 1) / 2.0
            out[inside] = ndimage.map_coordinates(box, [ri - r0 - 0.5 + off, ci - c0 - 0.5 + off], order=1,
                                                  mode="nearest")
        return out


def registration_error(e_m, n_m, options: ReferenceOptions, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The reference's registration error d at scattered positions (E, N): the reference shows
    the ground point P at P + d(P) (to first order; d varies over kilometres). For tests that
    build control at the positions the reference gives."""
    e_m, n_m = np.atleast_1d(np.asarray(e_m, float)), np.atleast_1d(np.asarray(n_m, float))
    de = np.empty(e_m.shape)
    dn = np.empty(e_m.shape)
    for i, (e, n) in enumerate(zip(e_m, n_m)):
        a, b = _registration(np.array([e]), np.array([n]), options, seed)
        de[i], dn[i] = a[0, 0], b[0, 0]
    return de, dn


def use_flight_index(project_path, index_path) -> None:
    """Point the project's ``[measurements] photos`` at the flight index (the project must not
    have a photos file yet)."""
    project_path = Path(project_path)
    text = project_path.read_text(encoding="utf-8")
    doc = load_document(project_path)
    if "photos" in doc.get("measurements", {}):
        raise InputError(f"{project_path.name} has a photos file already; the flight index would replace it")
    rel = Path(index_path).name
    lines = text.splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.strip() == "[measurements]")
    lines.insert(at + 1, f'photos = "{rel}"  # the approximate centres of a flight index (simulation.reference)')
    write_text(project_path, "\n".join(lines) + "\n")
