"""Geodesy: the GeographicLib port against pyproj's independent geocentric conversion, and round trips."""

import numpy as np
import pyproj
import pytest

from aerotri_core.geometry.frames import LocalFrame
from aerotri_core.geometry.geocentric import Geocentric, LocalCartesian

RNG = np.random.default_rng(11)
WGS84 = Geocentric(6378137.0, 1 / 298.257223563)


def test_geocentric_matches_pyproj_cart_both_ways():
    lat = RNG.uniform(-89.9, 89.9, 500)
    lon = RNG.uniform(-180, 180, 500)
    h = RNG.uniform(-500, 9000, 500)
    cart = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    x, y, z = cart.transform(lon, lat, h)
    ours = WGS84.forward(lat, lon, h)
    assert np.abs(ours - np.column_stack([x, y, z])).max() < 1e-6
    back = WGS84.reverse(ours)
    assert np.abs(back[:, 0] - lat).max() < 1e-11 and np.abs(back[:, 1] - lon).max() < 1e-11
    assert np.abs(back[:, 2] - h).max() < 1e-6


def test_local_cartesian_is_east_north_up_at_the_origin():
    lc = LocalCartesian(40.0, -87.0, 200.0, WGS84)
    assert np.allclose(lc.forward(np.array([40.0]), np.array([-87.0]), np.array([200.0])), 0, atol=1e-8)
    up = lc.forward(np.array([40.0]), np.array([-87.0]), np.array([1200.0]))[0]
    assert np.allclose(up, [0, 0, 1000.0], atol=1e-8)
    north = lc.forward(np.array([40.001]), np.array([-87.0]), np.array([200.0]))[0]
    assert north[1] > 110 and abs(north[0]) < 1e-9 and north[2] < 0  # the earth falls away


TMERC = "+proj=tmerc +lat_0=0 +lon_0=-87 +k=0.9996 +x_0=500000 +y_0=0 +ellps=GRS80"


@pytest.mark.parametrize("crs", ["EPSG:32616", "EPSG:3035", TMERC])
def test_local_frame_round_trip_and_distances(crs):
    if crs == "EPSG:3035":
        origin = np.array([4321000.0, 3210000.0, 250.0])
    elif crs.startswith("+proj"):
        origin = np.array([500000.0, 4430000.0, 220.0])
    else:
        origin = np.array([414000.0, 4428000.0, 220.0])
    frame = LocalFrame(crs, origin)
    enh = origin + RNG.uniform(-5000, 5000, (50, 3)) * [1, 1, 0.02]
    local = frame.local_from_crs(enh)
    # no worse than PROJ's own round trip of the projection (its LAEA inverse is good to 0.3 mm)
    proj_trip = frame.crs_from_geodetic(frame.geodetic_from_crs(enh))
    assert np.abs(frame.crs_from_local(local) - enh).max() < np.abs(proj_trip - enh).max() + 1e-7
    # Cartesian distances in the local frame equal chord distances in ECEF
    geo = frame.geodetic_from_crs(enh)
    ecef = frame._earth.forward(geo[:, 1], geo[:, 0], geo[:, 2])
    d_local = np.linalg.norm(local[1:] - local[0], axis=1)
    d_ecef = np.linalg.norm(ecef[1:] - ecef[0], axis=1)
    assert np.abs(d_local - d_ecef).max() < 1e-7


def test_unknown_crs_is_an_input_error():
    from aerotri_core.errors import InputError

    with pytest.raises(InputError, match=r"\[project\] crs 'EPSG:999999' is not a CRS pyproj can read"):
        LocalFrame("EPSG:999999", np.zeros(3))
