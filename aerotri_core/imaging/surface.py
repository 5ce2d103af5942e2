"""The terrain under the photos: a DEM in any CRS, a constant height, or a TIN of the ground points.

Used wherever a ray meets the ground (``imaging.photo.PhotoGeometry.local_on_surface``): the
orthophoto, the prediction of a clicked point, control from a reference, the DEM's fill.

Every surface answers ``heights(e_m, n_m)`` → H in the project CRS's vertical reference (NaN
where it has none), for a block of output pixels at a time, and ``heights_grid(e_m, n_m)`` the
same on the mesh of a north-up grid's columns E and rows N (len(N) × len(E)). Every method may be
called from several threads at once.

DEM: the output positions go into the DEM's CRS (pyproj, ``always_xy``), the DEM is sampled
bilinearly from the window that covers them, and when either CRS is compound (has a vertical
datum) the heights go through the 3-D transformation into the project's reference. A DEM
whose CRS is 2-D is taken to be in the project's vertical reference (ellipsoidal heights for a
2-D project CRS, docs/CONVENTIONS.md). The values are read as GDAL describes them: the band's
scale and offset applied (an Int16 DEM in decimetres with scale 0.1), its unit (``m``, ``ft``,
US survey feet: the band's unit type, or the vertical axis of a compound CRS) converted to
metres, NaN and the nodata value no height. A DEM in an engineering (LOCAL) CRS belongs to a
LOCAL project: its coordinates are taken as the project's own (metres, or converted from the
CRS's linear unit); with any other project it is refused.

``heights_grid`` of a DEM in the project CRS is exactly ``heights`` on the mesh (bilinear is
separable: two small matrix products); a DEM in another CRS gets its pixel positions (and the
vertical shift of a compound CRS) exactly every ``GRID_STEP_PX`` output pixels and interpolated
between — the orthophoto checks the result against ``heights`` (``ortho.lattice``).
"""

from __future__ import annotations

import math
import threading
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..geometry.lattice import Interval, lattice_nodes
from ..raster import SampleWindow, open_raster, sample, sample_separable

GRID_STEP_PX = 16  # a DEM in another CRS: its pixel positions computed exactly this often, interpolated between

# the band units of heights, to metres (GDAL's unit type is free text: the usual spellings)
METRE_UNITS = {"m", "metre", "metres", "meter", "meters"}
FOOT_UNITS = {"ft", "foot", "feet", "international foot", "foot (international)", "intl foot", "ft (intl)"}
US_FOOT_UNITS = {"us-ft", "ftus", "ft_us", "us ft", "us_ft", "usft", "us survey foot", "us survey feet",
                 "us_survey_foot", "foot_us", "survey foot", "us foot", "foot (us survey)", "us-foot"}
US_FOOT_M = 1200.0 / 3937.0
FOOT_M = 0.3048


def height_unit_m(unit: str, what: str) -> float:
    """Metres per unit of a band's unit type ("" : metres)."""
    u = (unit or "").strip().lower()
    if not u or u in METRE_UNITS:
        return 1.0
    if u in FOOT_UNITS:
        return FOOT_M
    if u in US_FOOT_UNITS:
        return US_FOOT_M
    raise InputError(f"{what}: the band's unit {unit!r} is not one of metres (m), feet (ft) or US survey feet "
                     "(US survey foot); set it with gdal_edit.py -units, or convert the DEM to metres")


def _grid_default(surface, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
    ge, gn = np.meshgrid(np.asarray(e_m, float), np.asarray(n_m, float))
    return np.asarray(surface.heights(ge.ravel(), gn.ravel()), float).reshape(ge.shape)


class ConstantSurface:
    def __init__(self, height_m: float):
        if not np.isfinite(height_m):
            raise InputError(f"the constant terrain height must be a finite number of metres, got {height_m!r}")
        self.height_m = float(height_m)
        self.description = f"a constant height of {self.height_m:g} m"

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        return np.full(np.shape(e_m), self.height_m)

    def heights_grid(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        return np.full((np.size(n_m), np.size(e_m)), self.height_m)

    def range_m(self) -> tuple[float, float]:
        return self.height_m, self.height_m

    def close(self) -> None:
        pass


class TinSurface:
    """Linear interpolation on the Delaunay triangulation of the ground points; outside their
    convex hull the height of the nearest point."""

    def __init__(self, enh: np.ndarray, source: str):
        from scipy.interpolate import LinearNDInterpolator, NearestNDInterpolator

        enh = np.asarray(enh, float)
        enh = enh[np.isfinite(enh).all(axis=1)]
        if len(enh) < 3:
            raise InputError(f"{source}: a surface from the ground points needs at least 3 points with E, N, H; "
                             f"got {len(enh)} (give a DEM or a constant height)")
        self._lin = LinearNDInterpolator(enh[:, :2], enh[:, 2])
        self._near = NearestNDInterpolator(enh[:, :2], enh[:, 2])
        self._range = (float(enh[:, 2].min()), float(enh[:, 2].max()))
        self.description = (f"a TIN through the {len(enh)} triangulated ground points of {source} "
                            "(outside their hull: the nearest point's height)")

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        h = self._lin(e_m, n_m)
        out = np.isnan(h)
        if out.any():
            h[out] = self._near(np.asarray(e_m)[out], np.asarray(n_m)[out])
        return h

    def heights_grid(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        return _grid_default(self, e_m, n_m)

    def range_m(self) -> tuple[float, float]:
        return self._range

    def close(self) -> None:
        pass


class DemSurface:
    """A DEM raster (any CRS pyproj reads; north-up grid), bilinear, in metres of the project's
    vertical reference."""

    def __init__(self, path, project_crs: str):
        self.path = Path(path)
        self.reader = open_raster(self.path, "DEM")
        self._lock = threading.Lock()  # pyproj's transformers are thread-safe; the DEM's reads lock themselves
        try:
            self._set_up(project_crs)
        except BaseException:
            self.reader.close()  # a refused DEM is not left open (a locked file on Windows)
            raise

    def _set_up(self, project_crs: str) -> None:
        import pyproj

        grid = self.reader.grid()
        if grid is None:
            raise InputError(f"DEM {self.path}: a north-up grid with square pixels is needed (no geotransform, "
                             "or a rotated one)")
        self.grid = grid
        local = project_crs.strip().upper() == "LOCAL"
        self._to_dem = self._vertical = None
        self._xy_scale = 1.0  # project metres → DEM units of an engineering CRS
        vertical_unit = None  # metres per unit of a compound CRS's vertical axis (None: not given)
        wkt = self.reader.wkt
        if not wkt:
            if not local:
                raise InputError(f"DEM {self.path} has no CRS; assign one (e.g. gdal_edit.py -a_srs) — the project "
                                 f"is in {project_crs}")
        else:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    dem_crs = pyproj.CRS.from_wkt(wkt)
            except pyproj.exceptions.CRSError as exc:
                raise InputError(f"DEM {self.path}: its CRS is not one pyproj knows: {exc}") from None
            engineering = dem_crs.is_engineering or wkt.lstrip().upper().startswith(("LOCAL_CS", "ENGCRS",
                                                                                      "ENGINEERINGCRS"))
            if local or engineering:
                if not (local and engineering):
                    raise InputError(
                        f"DEM {self.path} is in {'an engineering (local) CRS ' + repr(dem_crs.name) if engineering else dem_crs.name!r}"  # noqa: E501
                        f" but the project is {'LOCAL' if local else 'in ' + project_crs}: the two cannot be related; "
                        + ("give a DEM in a CRS with a datum" if engineering else
                           "give a DEM in the project's own coordinates (no CRS, or an engineering CRS)"))
                unit = _linear_unit_m(dem_crs)
                if unit is None:
                    raise InputError(f"DEM {self.path}: its engineering CRS {dem_crs.name!r} has no linear unit")
                self._xy_scale = 1.0 / unit
            else:
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        prj = pyproj.CRS.from_user_input(project_crs)
                        same = dem_crs.equals(prj, ignore_axis_order=True)
                        if not same:
                            self._to_dem = pyproj.Transformer.from_crs(prj, dem_crs, always_xy=True)
                        if (dem_crs.is_compound or prj.is_compound) and not same:
                            self._vertical = pyproj.Transformer.from_crs(dem_crs, prj, always_xy=True)
                        if dem_crs.is_compound and same:
                            vertical_unit = _vertical_unit_m(dem_crs)
                except (pyproj.exceptions.CRSError, pyproj.exceptions.ProjError) as exc:
                    raise InputError(f"DEM {self.path}: no transformation from the project's CRS {project_crs} to "
                                     f"the DEM's {dem_crs.name!r}: {exc}") from None
        band_unit = height_unit_m(self.reader.units[0], f"DEM {self.path}")
        if self._vertical is not None:
            band_unit = 1.0  # pyproj's 3-D transformation converts the vertical unit of the compound CRS
        elif vertical_unit is not None:
            if self.reader.units[0] and not math.isclose(band_unit, vertical_unit, rel_tol=1e-9):
                raise InputError(f"DEM {self.path}: the band's unit {self.reader.units[0]!r} contradicts the "
                                 "vertical unit of its CRS; correct one of them (gdal_edit.py -units)")
            band_unit = vertical_unit
        scale, offset = self.reader.scales[0], self.reader.offsets[0]
        self.scale = 1.0 if scale in (None, 0) else float(scale)
        self.offset = 0.0 if offset is None else float(offset)
        self.unit_m = band_unit
        if not (math.isfinite(self.scale) and math.isfinite(self.offset)):
            raise InputError(f"DEM {self.path}: its band scale {scale!r} / offset {offset!r} is not a number")
        self.description = f"the DEM {self.path.name}"
        notes = []
        if self.scale != 1.0 or self.offset != 0.0:
            notes.append(f"scale {self.scale:g}, offset {self.offset:g}")
        if self.unit_m != 1.0:
            notes.append("feet" if self.unit_m == FOOT_M else "US survey feet" if self.unit_m == US_FOOT_M
                         else f"{self.unit_m:g} m per unit")
        if notes:
            self.description += f" ({', '.join(notes)})"
        self._range: tuple[float, float] | None = None

    def _metres(self, raw: np.ndarray) -> np.ndarray:
        """Raw band values → metres (GDAL's value = raw · scale + offset, in the band's unit)."""
        return (raw * self.scale + self.offset) * self.unit_m

    def _dem_xy(self, e_m: np.ndarray, n_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._to_dem is not None:
            with np.errstate(invalid="ignore"):
                x, y = self._to_dem.transform(e_m, n_m)
            return np.asarray(x, float), np.asarray(y, float)
        return e_m * self._xy_scale, n_m * self._xy_scale

    def _to_project(self, x: np.ndarray, y: np.ndarray, h: np.ndarray) -> np.ndarray:
        if self._vertical is None:
            return h
        with np.errstate(invalid="ignore"):
            _, _, hv = self._vertical.transform(x, y, h)
        return np.asarray(hv, float)

    def heights(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        e_m, n_m = np.asarray(e_m, float), np.asarray(n_m, float)
        x, y = self._dem_xy(e_m, n_m)
        col, row = self.grid.pixel_of(x, y)
        v, ok = sample(self.reader, col, row)
        h = np.where(ok, self._metres(v[0]), np.nan)
        return self._to_project(x, y, h)

    def heights_grid(self, e_m: np.ndarray, n_m: np.ndarray) -> np.ndarray:
        """Heights on the mesh of columns E and rows N (len(N) × len(E)); see the module docstring."""
        e_m, n_m = np.asarray(e_m, float), np.asarray(n_m, float)
        if self._to_dem is None and self._vertical is None:  # separable: exact
            cols, _ = self.grid.pixel_of(e_m * self._xy_scale, np.zeros(1))
            _, rows = self.grid.pixel_of(np.zeros(1), n_m * self._xy_scale)
            v, ok = sample_separable(self.reader, cols, rows)
            return np.where(ok, self._metres(v), np.nan)
        kc, kr = lattice_nodes(e_m.size, GRID_STEP_PX), lattice_nodes(n_m.size, GRID_STEP_PX)
        ke = np.interp(kc, np.arange(e_m.size), e_m)
        kn = np.interp(kr, np.arange(n_m.size), n_m)
        ge, gn = np.meshgrid(ke, kn)
        x, y = self._dem_xy(ge.ravel(), gn.ravel())
        c, r = self.grid.pixel_of(x, y)
        ic = Interval.between(np.arange(e_m.size, dtype=float), kc)
        ir = Interval.between(np.arange(n_m.size, dtype=float), kr)
        shape = ge.shape

        def mesh(v):
            return ir.along(ic.along(np.asarray(v, float).reshape(shape), 1), 0)

        col, row = mesh(c), mesh(r)
        shift = None
        if self._vertical is not None:  # a geoid (or another vertical datum): a smooth shift, h-independent
            ref = np.zeros(x.size)
            shift = mesh(self._to_project(x, y, ref) - ref)
        window = SampleWindow.covering(self.reader, col.ravel(), row.ravel())
        h = np.full(col.size, np.nan)
        if window is not None:
            v, ok = window.sample(col.ravel(), row.ravel())
            h = np.where(ok, self._metres(v[0]), np.nan)
        h = h.reshape(col.shape)
        return h + shift if shift is not None else h

    def range_m(self) -> tuple[float, float]:
        """The DEM's lowest and highest height, metres (from its coarsest overview: cheap)."""
        if self._range is None:
            level = len(self.reader.overview_sizes)
            w, h = (self.reader.width, self.reader.height) if level == 0 else self.reader.overview_sizes[-1]
            data, ok = self.reader.read(0, 0, w, h, level)
            vals = self._metres(data[0][ok].astype(float))
            if not vals.size:
                raise InputError(f"DEM {self.path} has no valid heights")
            lo, hi = float(vals.min()), float(vals.max())
            if self._vertical is not None:
                c = self.grid
                x = np.array([c.x0_m + c.width * c.gsd_m / 2] * 2)
                y = np.array([c.y0_m - c.height * c.gsd_m / 2] * 2)
                lo, hi = (float(v) for v in self._to_project(x, y, np.array([lo, hi])))
            self._range = (lo, hi)
        return self._range

    def close(self) -> None:
        self.reader.close()


def _linear_unit_m(crs) -> float | None:
    """Metres per unit of a CRS's first axis (None: not given)."""
    try:
        axis = crs.axis_info[0]
        return float(axis.unit_conversion_factor) if axis.unit_conversion_factor else None
    except (IndexError, AttributeError, TypeError, ValueError):
        return None


def _vertical_unit_m(crs) -> float | None:
    """Metres per unit of the vertical axis of a compound CRS (None: not found)."""
    try:
        for sub in crs.sub_crs_list:
            for axis in sub.axis_info:
                if axis.direction.lower() == "up":
                    return float(axis.unit_conversion_factor)
    except (AttributeError, TypeError, ValueError):
        pass
    return None


def surface_for(dem, height_m, project_crs: str, ground_enh: np.ndarray | None, source: str):
    """The surface a request asks for: DEM, constant height, or a TIN of the ground points."""
    if dem is not None and height_m is not None:
        raise InputError("give a DEM or a constant height, not both")
    if dem is not None:
        return DemSurface(dem, project_crs)
    if height_m is not None:
        return ConstantSurface(height_m)
    if ground_enh is None:
        raise InputError(f"{source}: no points.csv for a surface from the ground points; give a DEM or a constant "
                         "height")
    return TinSurface(ground_enh, source)
