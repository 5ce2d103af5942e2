"""Geocentric and local Cartesian coordinates: GeographicLib's ``Geocentric`` and
``LocalCartesian``, vectorised with numpy.

The Python package ``geographiclib`` carries only the geodesic classes, so the two classes
of the C++ library (C. F. F. Karney, GeographicLib, geographiclib.sourceforge.io) are
ported here: the forward conversion is closed form; the reverse is H. Vermeille's exact
method ("An analytical method to transform geocentric into geodetic coordinates",
J. Geodesy 85, 105–117, 2011) as GeographicLib implements it in ``Geocentric::IntReverse``.
Angles in degrees at this interface (as GeographicLib's), metres everywhere.
"""

from __future__ import annotations

import numpy as np


class Geocentric:
    """Geodetic (lat, lon, h) ↔ earth-centred, earth-fixed X, Y, Z on an ellipsoid (a, f)."""

    def __init__(self, a_m: float, f: float):
        if not (a_m > 0 and 0 <= f < 1):
            raise ValueError(f"ellipsoid a = {a_m}, f = {f}: need a > 0 and 0 ≤ f < 1")
        self.a, self.f = float(a_m), float(f)
        self.e2 = f * (2 - f)
        self.e2m = (1 - f) ** 2
        self.e4a = self.e2**2

    def forward(self, lat_deg, lon_deg, h_m) -> np.ndarray:
        """N×3 ECEF from geodetic coordinates (arrays of equal length)."""
        phi, lam = np.radians(lat_deg), np.radians(lon_deg)
        sphi, cphi = np.sin(phi), np.cos(phi)
        n = self.a / np.sqrt(1 - self.e2 * sphi**2)  # radius of curvature in the prime vertical
        return np.column_stack([(n + h_m) * cphi * np.cos(lam), (n + h_m) * cphi * np.sin(lam),
                                (self.e2m * n + h_m) * sphi])

    def reverse(self, xyz: np.ndarray) -> np.ndarray:
        """N×3 (lat_deg, lon_deg, h_m) from ECEF, exact (Vermeille 2011, GeographicLib's form)."""
        x, y, z = np.asarray(xyz, dtype=float).T
        r = np.hypot(x, y)
        slam = np.where(r != 0, y / np.where(r != 0, r, 1), 0.0)
        clam = np.where(r != 0, x / np.where(r != 0, r, 1), 1.0)
        p = (r / self.a) ** 2
        q = self.e2m * (z / self.a) ** 2
        rr = (p + q - self.e4a) / 6
        if np.any((self.e4a * q == 0) & (rr <= 0)):
            raise ValueError("a point lies near the centre of the earth; its geodetic coordinates are not unique")
        s = self.e4a * p * q / 4
        r2 = rr**2
        r3 = rr * r2
        disc = s * (2 * r3 + s)
        u = rr.copy()
        pos = disc >= 0
        t3 = s + r3
        t3 = t3 + np.where(t3 < 0, -1, 1) * np.sqrt(np.where(pos, disc, 0))
        t = np.cbrt(t3)
        u_pos = rr + t + np.divide(r2, t, out=np.zeros_like(t), where=t != 0)
        ang = np.arctan2(np.sqrt(np.where(pos, 0, -disc)), -(s + r3))
        u_neg = rr + 2 * rr * np.cos(ang / 3)
        u = np.where(pos, u_pos, u_neg)
        v = np.sqrt(u**2 + self.e4a * q)
        uv = np.where(u < 0, self.e4a * q / np.where(u < 0, v - u, 1), u + v)
        w = np.maximum(0.0, self.e2 * (uv - q) / (2 * v))
        k = uv / (np.sqrt(uv + w**2) + w)
        k1, k2 = k, k + self.e2
        d = k1 * r / k2
        hh = np.hypot(z / k1, r / k2)
        sphi, cphi = (z / k1) / hh, (r / k2) / hh
        h = (1 - self.e2m / k1) * np.hypot(d, z)
        return np.column_stack([np.degrees(np.arctan2(sphi, cphi)), np.degrees(np.arctan2(slam, clam)), h])


class LocalCartesian:
    """Geodetic ↔ local east-north-up Cartesian coordinates at an origin (lat0, lon0, h0)."""

    def __init__(self, lat0_deg: float, lon0_deg: float, h0_m: float, earth: Geocentric):
        self.earth = earth
        self.origin = earth.forward(np.array([lat0_deg]), np.array([lon0_deg]), np.array([h0_m]))[0]
        phi, lam = np.radians(lat0_deg), np.radians(lon0_deg)
        sp, cp, sl, cl = np.sin(phi), np.cos(phi), np.sin(lam), np.cos(lam)
        # rows: east, north, up as ECEF unit vectors (R_local_from_ecef)
        self.r_local_from_ecef = np.array([[-sl, cl, 0.0], [-sp * cl, -sp * sl, cp], [cp * cl, cp * sl, sp]])

    def forward(self, lat_deg, lon_deg, h_m) -> np.ndarray:
        """N×3 local (east, north, up) from geodetic coordinates."""
        return (self.earth.forward(lat_deg, lon_deg, h_m) - self.origin) @ self.r_local_from_ecef.T

    def reverse(self, xyz_local: np.ndarray) -> np.ndarray:
        """N×3 (lat_deg, lon_deg, h_m) from local coordinates."""
        return self.earth.reverse(np.asarray(xyz_local, dtype=float) @ self.r_local_from_ecef + self.origin)
