"""The DEM's files: dem.tif, dem_sigma.tif, dem_count.tif (and dem_fill.tif), block by block.

Each 256 × 256-cell block of the grid is fused (``fusion.fuse_block``) and written at once into
the three GeoTIFFs (``raster.GeoTiffWriter``: tiled, DEFLATE, float32 with nodata −9999 — the
count is int32 with nodata 0 —, internal overviews, the project CRS). With ``fill`` the holes
inside the stereo area are filled afterwards: ``interpolate`` by GDAL's FillNodata on a scratch
copy, or from a DEM file sampled bilinearly (``imaging.surface.DemSurface``: any CRS, the vertical
datum transformed where the CRSs are compound) — the holes inside the stereo area and every cell
beyond it inside the footprints of the models' photos (so that the orthophoto of every photo of
the models finds a height); ``dem_fill.tif`` (uint8) says for each cell how it got its height
(``request.FILL_CODES``: measured, interpolated in the stereo area, from the DEM file,
extrapolated beyond the stereo area). Filled cells have no σ and a count of 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..imaging.surface import DemSurface
from ..raster import GeoTiffWriter, GridSpec, fill_nodata, open_raster
from ..report import colours
from .fusion import BLOCK, Spill, fuse_block
from .pairs import inside_polygon
from .request import FILL_CODES, FILL_INTERPOLATE

NODATA = -9999.0
SIGMA_SAMPLE_PER_BLOCK = 4000  # σ values kept per block for the report's histogram and percentiles


@dataclass
class RasterSummary:
    """What the rasters hold, for dem.json and the report."""

    stereo_cells: int = 0
    measured_cells: int = 0  # inside the stereo area
    measured_total: int = 0  # anywhere on the grid
    filled_cells: int = 0  # inside the stereo area
    filled_outside: int = 0  # beyond it, inside the photos' footprints
    h_lo: float = math.inf
    h_hi: float = -math.inf
    sigmas: list[np.ndarray] = field(default_factory=list)

    @property
    def coverage(self) -> float:
        return self.measured_cells / self.stereo_cells if self.stereo_cells else 0.0

    @property
    def filled(self) -> float:
        return self.filled_cells / self.stereo_cells if self.stereo_cells else 0.0

    def sigma_values(self) -> np.ndarray:
        return np.concatenate(self.sigmas) if self.sigmas else np.zeros(0)


def block_windows(grid: GridSpec):
    for br in range(math.ceil(grid.height / BLOCK)):
        for bc in range(math.ceil(grid.width / BLOCK)):
            c0, r0 = bc * BLOCK, br * BLOCK
            yield bc, br, c0, r0, min(BLOCK, grid.width - c0), min(BLOCK, grid.height - r0)


def stereo_mask(grid: GridSpec, c0: int, r0: int, w: int, h: int, polygons: list[np.ndarray]) -> np.ndarray:
    """The cells of a block whose centre lies in the overlap of some model (h × w bool)."""
    e, n = grid.centres(c0, r0, w, h)
    inside = np.zeros(e.shape, bool)
    for poly in polygons:
        if len(poly) >= 3:
            lo, hi = poly.min(axis=0), poly.max(axis=0)
            near = (e >= lo[0]) & (e <= hi[0]) & (n >= lo[1]) & (n <= hi[1])
            if near.any():
                inside[near] |= inside_polygon(poly, e[near], n[near])
    return inside


def write_rasters(stage: Path, scratch: Path, grid: GridSpec, wkt: str, spill: Spill, polygons: list[np.ndarray],
                  footprints: list[np.ndarray], window_px: int, orientation_sigma_m: float, fill, project_crs: str,
                  tick: Callable[[str], None]) -> RasterSummary:
    """Fuse every block and write the rasters into ``stage``; the summary of what they hold."""
    out = RasterSummary()
    rng = np.random.default_rng(0)
    final_dem = stage / "dem.tif"
    dem_path = scratch / "dem_unfilled.tif" if fill else final_dem
    with GeoTiffWriter(dem_path, grid.width, grid.height, 1, np.float32, grid=grid, wkt=wkt, nodata=NODATA) as wd, \
            GeoTiffWriter(stage / "dem_sigma.tif", grid.width, grid.height, 1, np.float32, grid=grid, wkt=wkt,
                          nodata=NODATA) as ws, \
            GeoTiffWriter(stage / "dem_count.tif", grid.width, grid.height, 1, np.int32, grid=grid, wkt=wkt,
                          nodata=0) as wc:
        for bc, br, c0, r0, w, h in block_windows(grid):
            height, sigma, count = fuse_block(spill.read(bc, br), (h, w), window_px, orientation_sigma_m)
            inside = stereo_mask(grid, c0, r0, w, h, polygons)
            have = np.isfinite(height)
            out.stereo_cells += int(inside.sum())
            out.measured_cells += int((have & inside).sum())
            out.measured_total += int(have.sum())
            if have.any():
                out.h_lo = min(out.h_lo, float(height[have].min()))
                out.h_hi = max(out.h_hi, float(height[have].max()))
                s = sigma[have]
                if s.size > SIGMA_SAMPLE_PER_BLOCK:
                    s = rng.choice(s, SIGMA_SAMPLE_PER_BLOCK, replace=False)
                out.sigmas.append(s.astype(np.float64))
            wd.write(c0, r0, np.where(have, height, NODATA).astype(np.float32))
            ws.write(c0, r0, np.where(have, sigma, NODATA).astype(np.float32))
            wc.write(c0, r0, count)
            tick("fusion")
        # without a fill the DEM's overviews are built as it closes (compute them only once)
    if fill:
        out.filled_cells, out.filled_outside = _fill(stage, scratch, grid, wkt, dem_path, polygons, footprints, fill,
                                                     project_crs, tick)
    return out


def _fill(stage: Path, scratch: Path, grid: GridSpec, wkt: str, unfilled: Path, polygons: list[np.ndarray],
          footprints: list[np.ndarray], fill, project_crs: str, tick: Callable[[str], None]) -> tuple[int, int]:
    """dem.tif with its cells without a height filled inside the photos' footprints, and
    dem_fill.tif; the cells filled inside the stereo area and beyond it."""
    interpolated = None
    surface = None
    if fill == FILL_INTERPOLATE:
        interpolated = scratch / "dem_interpolated.tif"
        with open_raster(unfilled, "DEM") as src, GeoTiffWriter(interpolated, grid.width, grid.height, 1,
                                                               np.float32, grid=grid, wkt=wkt, nodata=NODATA) as w:
            for _bc, _br, c0, r0, bw, bh in block_windows(grid):
                data, _ok = src.read(c0, r0, bw, bh)
                w.write(c0, r0, data[0])
            w.close(overviews=False)
        fill_nodata(interpolated, max(grid.width, grid.height))
    else:
        surface = DemSurface(fill, project_crs)
    n_filled = n_outside = 0
    code_nodata = FILL_CODES["none"]
    try:
        src = open_raster(unfilled, "DEM")
        filled_reader = open_raster(interpolated, "DEM") if interpolated is not None else None
        with GeoTiffWriter(stage / "dem.tif", grid.width, grid.height, 1, np.float32, grid=grid, wkt=wkt,
                           nodata=NODATA) as wd, \
                GeoTiffWriter(stage / "dem_fill.tif", grid.width, grid.height, 1, np.uint8, grid=grid, wkt=wkt,
                              nodata=code_nodata, overview_resampling="NEAREST") as wf:
            for _bc, _br, c0, r0, bw, bh in block_windows(grid):
                data, ok = src.read(c0, r0, bw, bh)
                height = np.where(ok, data[0], np.nan)
                inside = stereo_mask(grid, c0, r0, bw, bh, polygons)
                hole = ~np.isfinite(height) & (inside | stereo_mask(grid, c0, r0, bw, bh, footprints))
                code = np.full((bh, bw), code_nodata, np.uint8)
                code[np.isfinite(height)] = FILL_CODES["measured"]
                if hole.any():
                    if filled_reader is not None:
                        f, fok = filled_reader.read(c0, r0, bw, bh)
                        value = np.where(fok, f[0], np.nan)
                        how = FILL_CODES["interpolated"]
                    else:
                        assert surface is not None
                        e, n = grid.centres(c0, r0, bw, bh)
                        value = surface.heights(e[hole], n[hole])
                        full = np.full((bh, bw), np.nan)
                        full[hole] = value
                        value = full
                        how = FILL_CODES["from_dem"]
                    got = hole & np.isfinite(value)
                    height[got] = value[got]
                    code[got] = how
                    if how == FILL_CODES["interpolated"]:
                        code[got & ~inside] = FILL_CODES["extrapolated"]
                    n_filled += int((got & inside).sum())
                    n_outside += int((got & ~inside).sum())
                wd.write(c0, r0, np.where(np.isfinite(height), height, NODATA).astype(np.float32))
                wf.write(c0, r0, code)
                tick("filling the holes")
        src.close()
        if filled_reader is not None:
            filled_reader.close()
    finally:
        if surface is not None:
            surface.close()
    return n_filled, n_outside


def exaggeration(z: np.ndarray, cell_m: float) -> float:
    """A vertical exaggeration that makes the relief readable: the 90th percentile of the slopes
    shown at 25° (1 … 100)."""
    gy, gx = np.gradient(np.asarray(z, float), cell_m)
    s = np.hypot(gx, gy)
    s = s[np.isfinite(s)]
    p90 = float(np.percentile(s, 90)) if s.size else 0.0
    return float(np.clip(math.tan(math.radians(25.0)) / p90, 1.0, 100.0)) if p90 > 0 else 1.0


def hillshade(z: np.ndarray, cell_m: float, azimuth_deg: float = colours.RELIEF_AZIMUTH_DEG,
              altitude_deg: float = colours.RELIEF_ALTITUDE_DEG, z_factor: float = 1.0) -> np.ndarray:
    """Shaded relief (0…1, NaN where a neighbour has no height) of heights on a north-up grid:
    Horn's (1981, "Hill shading and the reflectance map", Proc. IEEE 69(1)) 3 × 3 gradients,
    light from ``azimuth_deg`` (clockwise from north) at ``altitude_deg`` above the horizon,
    heights exaggerated by ``z_factor``."""
    zp = np.pad(np.asarray(z, float) * z_factor, 1, mode="edge")
    a, b, c = zp[:-2, :-2], zp[:-2, 1:-1], zp[:-2, 2:]
    d, f = zp[1:-1, :-2], zp[1:-1, 2:]
    g, h, i = zp[2:, :-2], zp[2:, 1:-1], zp[2:, 2:]
    dzdx = ((c + 2 * f + i) - (a + 2 * d + g)) / (8 * cell_m)  # east
    dzdy = ((a + 2 * b + c) - (g + 2 * h + i)) / (8 * cell_m)  # north (rows go south)
    az, alt = math.radians(azimuth_deg), math.radians(altitude_deg)
    slope = np.arctan(np.hypot(dzdx, dzdy))
    aspect = np.arctan2(-dzdx, -dzdy)  # the direction the slope faces, clockwise from north
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def preview(dem_path: Path, max_px: int = 900) -> tuple[np.ndarray, float]:
    """The DEM read from the overview whose longer side is at most ``max_px`` (NaN where none),
    and its cell size."""
    with open_raster(dem_path, "DEM") as r:
        g = r.grid()
        assert g is not None
        level = 0
        if max(r.width, r.height) > max_px:
            for i, (w, h) in enumerate(r.overview_sizes):
                level = i + 1
                if max(w, h) <= max_px:
                    break
        w, h = (r.width, r.height) if level == 0 else r.overview_sizes[level - 1]
        data, ok = r.read(0, 0, w, h, level)
        fx, _ = r.level_factor(level)
        return np.where(ok, data[0].astype(float), np.nan), g.gsd_m * fx
