"""Frames: the project CRS ↔ the local east-north-up Cartesian frame (docs/CONVENTIONS.md).

Control goes from the project CRS to geodetic coordinates on the CRS's own datum (pyproj),
then into a local Cartesian frame tangent at the project origin (GeographicLib's
``LocalCartesian`` on the same ellipsoid, ported in geocentric.py). The solution is computed there, where earth
curvature is rigorous, and results go back the same way. ``LOCAL`` projects are already
Cartesian: the local frame is the project frame shifted to the origin.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .crs import horizontal_crs, is_local, parse_crs
from .geocentric import Geocentric, LocalCartesian


class LocalFrame:
    """``local_from_crs`` / ``crs_from_local`` for N×3 arrays (E, N, H ↔ x east, y north, z up).

    :param crs_text: the project CRS as the user gave it, or ``"LOCAL"``.
    :param origin_enh: the project origin in the project CRS (E, N, H), metres.
    """

    def __init__(self, crs_text: str, origin_enh: np.ndarray):
        self.crs_text = crs_text
        self.origin_enh = np.asarray(origin_enh, dtype=float)
        self.is_local = is_local(crs_text)
        self.wkt = ""
        if self.is_local:
            return
        import pyproj

        crs = parse_crs(crs_text, "[project] crs")
        self.crs = crs
        self.wkt = crs.to_wkt()
        horizontal = horizontal_crs(crs)
        geodetic = horizontal.geodetic_crs
        if geodetic is None:
            raise InputError(
                f"[project] crs {crs_text!r} has no geodetic datum; use \"LOCAL\" for an engineering system"
            )
        if crs.is_compound:
            target = geodetic.to_3d()
            self._to_geo = pyproj.Transformer.from_crs(crs, target, always_xy=True)
        else:
            self._to_geo = pyproj.Transformer.from_crs(horizontal, geodetic, always_xy=True)
        self._compound = crs.is_compound
        self.area = crs.area_of_use
        ell = geodetic.ellipsoid
        self._earth = Geocentric(ell.semi_major_metre, 1.0 / ell.inverse_flattening if ell.inverse_flattening else 0.0)
        lon0, lat0, h0 = self.geodetic_from_crs(self.origin_enh[None, :])[0]
        self.origin_lat_lon_h = (float(lat0), float(lon0), float(h0))
        self._lc = LocalCartesian(lat0, lon0, h0, self._earth)

    # -- CRS <-> geodetic (lon, lat, ellipsoidal h) -----------------------------------
    def geodetic_from_crs(self, enh: np.ndarray) -> np.ndarray:
        e, n, h = enh[:, 0], enh[:, 1], enh[:, 2]
        with np.errstate(invalid="ignore"):
            if self._compound:
                lon, lat, hh = self._to_geo.transform(e, n, h)
            else:
                lon, lat = self._to_geo.transform(e, n)
                hh = h
        out = np.column_stack([lon, lat, hh])
        bad = ~np.isfinite(out[:, :2]).all(axis=1) & np.isfinite(enh[:, :2]).all(axis=1)
        if bad.any():
            raise InputError(
                f"coordinates {enh[np.flatnonzero(bad)[0]].tolist()} cannot be transformed from {self.crs_text}"
            )
        return out

    def crs_from_geodetic(self, llh: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            if self._compound:
                e, n, h = self._to_geo.transform(llh[:, 0], llh[:, 1], llh[:, 2], direction="INVERSE")
            else:
                e, n = self._to_geo.transform(llh[:, 0], llh[:, 1], direction="INVERSE")
                h = llh[:, 2]
        return np.column_stack([e, n, h])

    # -- CRS <-> local ---------------------------------------------------------------
    def local_from_crs(self, enh: np.ndarray) -> np.ndarray:
        """Project CRS (E, N, H) → local ENU metres, N×3. Needs all three coordinates."""
        enh = np.atleast_2d(np.asarray(enh, dtype=float))
        if self.is_local:
            return enh - self.origin_enh
        llh = self.geodetic_from_crs(enh)
        return self._lc.forward(llh[:, 1], llh[:, 0], llh[:, 2])

    def crs_from_local(self, xyz: np.ndarray) -> np.ndarray:
        """Local ENU metres → project CRS (E, N, H), N×3."""
        xyz = np.atleast_2d(np.asarray(xyz, dtype=float))
        if self.is_local:
            return xyz + self.origin_enh
        llh = self._lc.reverse(xyz)
        return self.crs_from_geodetic(llh[:, [1, 0, 2]])

    def local_from_crs_partial(self, enh: np.ndarray) -> np.ndarray:
        """Like ``local_from_crs`` for control that may lack H (XY) or E, N (Z).

        A missing H is taken as the origin's height and the local z is then NaN; a point with
        only H is placed at the origin's E, N and only its local z is kept (within a tangent
        plane of a block's size, the difference between local z and height is what earth
        curvature makes: it is applied rigorously at the origin's position).
        """
        enh = np.asarray(enh, dtype=float)
        filled = enh.copy()
        no_h = np.isnan(enh[:, 2])
        no_xy = np.isnan(enh[:, :2]).any(axis=1)
        filled[no_h, 2] = self.origin_enh[2]
        filled[no_xy, :2] = self.origin_enh[:2]
        out = self.local_from_crs(filled) if len(filled) else np.zeros((0, 3))
        out[no_h, 2] = np.nan
        out[no_xy, :2] = np.nan
        return out


def project_origin(control_enh: np.ndarray, fallback_enh: np.ndarray | None = None) -> np.ndarray:
    """The project origin: the mean E, N, H of all control (each coordinate over the points that have it).

    :param fallback_enh: (3,) the origin's E, N, H where the control has none (a block
        georeferenced by GNSS camera positions alone: their mean E, N and the ground height);
        None: such a control is an error.
    """
    control_enh = np.asarray(control_enh, float).reshape(-1, 3)
    missing = np.isnan(control_enh).all(axis=0) if len(control_enh) else np.ones(3, bool)
    if missing.any():
        if fallback_enh is None or not np.isfinite(np.asarray(fallback_enh, float)[missing]).all():
            raise InputError("the control file needs at least one point with E, N and one with H to place the project")
        out = np.asarray(fallback_enh, float).copy()
        if len(control_enh):
            with np.errstate(invalid="ignore"):
                given = np.nanmean(np.where(missing[None, :], 0.0, control_enh), axis=0)
            out[~missing] = given[~missing]
        return out
    return np.nanmean(control_enh, axis=0)
