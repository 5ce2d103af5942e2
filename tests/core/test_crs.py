"""geometry/crs.py: every parsing and classifying of a CRS string, against pyproj called here
directly and against the UTM grid's definition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import CRS, Transformer

from aerotri_core.errors import InputError
from aerotri_core.geometry import crs


@pytest.mark.parametrize("text,want", [
    ("WGS84 UTM 16N", "16N"), ("WGS 84 UTM 33 S", "33S"), ("wgs84 utm 1", "1N"), ("WGS84", "EPSG:4326"),
    ("WGS 84", "EPSG:4326"), ("EPSG:32616", "EPSG:32616"),
    ("+proj=utm +zone=32 +datum=WGS84 +units=m +no_defs", "+proj=utm +zone=32 +datum=WGS84 +units=m +no_defs"),
])
def test_odm_crs_lines(text, want):
    got = crs.parse_odm_crs(text, "gcp_list.txt, line 1")
    if text.upper().startswith("WGS") and "UTM" in text.upper():  # pyproj's own reading of the code returned
        c = CRS(got)
        assert c.utm_zone == want and crs.is_wgs84_geographic(c.geodetic_crs)
    else:
        assert got == want


@pytest.mark.parametrize("text,message", [
    ("WGS84 UTM 61N", r"gcp_list.txt, line 1: UTM zone must be 1…60, got 'WGS84 UTM 61N'"),
    ("670000 4429000 200", r"gcp_list.txt, line 1: the first line must name the CRS"),
    ("NOT A CRS", r"gcp_list.txt, line 1: 'NOT A CRS' is not a CRS pyproj can read"),
])
def test_odm_crs_errors(text, message):
    with pytest.raises(InputError, match=message):
        crs.parse_odm_crs(text, "gcp_list.txt, line 1")


def test_local_and_parse():
    assert crs.is_local("LOCAL") and crs.is_local(" local ") and not crs.is_local("EPSG:4326")
    assert crs.parse_crs("EPSG:32616", "x").equals(CRS("EPSG:32616"))
    with pytest.raises(InputError, match=r"^\[project\] crs 'EPSG:999999' is not a CRS pyproj can read: "):
        crs.parse_crs("EPSG:999999", "[project] crs")
    assert crs.wkt("LOCAL") == "" and CRS(crs.wkt("EPSG:32616")).equals(CRS("EPSG:32616"))


def test_classification():
    assert crs.is_wgs84_geographic(CRS("EPSG:4326"))
    assert crs.is_wgs84_geographic(CRS("+proj=longlat +datum=WGS84 +no_defs"))
    assert not crs.is_wgs84_geographic(CRS("EPSG:4258"))  # ETRS89
    assert not crs.is_wgs84_geographic(CRS("EPSG:32616"))
    assert crs.horizontal_crs(CRS("EPSG:32616+5703")).equals(CRS("EPSG:32616"))
    for ok in ("EPSG:32616", "EPSG:32616+5703", "LOCAL", "EPSG:2056"):
        crs.require_projected(ok, "orthority")
    with pytest.raises(InputError, match=r"orthority needs a projected CRS .* 'EPSG:4326' is geographic"):
        crs.require_projected("EPSG:4326", "orthority")
    with pytest.raises(InputError, match=r"is not projected"):
        crs.require_projected("EPSG:4978", "orthority")  # geocentric


def test_prj_epsg_urn():
    prj = crs.prj_text("EPSG:32616")
    assert prj.startswith('PROJCS["WGS 84 / UTM zone 16N"') and CRS(prj).equals(CRS("EPSG:32616"))
    assert crs.prj_text("LOCAL") is None
    assert crs.epsg_or_proj4("EPSG:32616") == "EPSG:32616"
    assert crs.epsg_or_proj4("+proj=utm +zone=16 +datum=WGS84 +units=m +no_defs") == "EPSG:32616"
    custom = "+proj=tmerc +lat_0=0 +lon_0=-86.3 +k=1 +x_0=500000 +y_0=0 +ellps=GRS80 +units=m +no_defs"
    assert CRS(crs.epsg_or_proj4(custom)).equals(CRS(custom))
    with pytest.raises(InputError, match="LOCAL"):
        crs.epsg_or_proj4("LOCAL")
    assert crs.urn("EPSG:32616") == "urn:ogc:def:crs:EPSG::32616" and crs.urn("+proj=utm") == "+proj=utm"


def _central_meridian_deg(code: str) -> float:
    c = CRS(code)
    return next(p.value for p in c.coordinate_operation.params if p.name == "Longitude of natural origin")


def test_utm_zone_is_the_one_whose_central_meridian_is_nearest():
    """Outside the Norway and Svalbard exceptions, the zone's central meridian (read from pyproj's
    definition of the chosen CRS) is within 3° of the position, and the hemisphere is right."""
    rng = np.random.default_rng(5)
    for lon, lat in rng.uniform([-180.0, -80.0], [180.0, 84.0], (120, 2)):
        if (56 <= lat < 64 and 3 <= lon < 12) or lat >= 72:
            continue
        code = crs.utm_crs_for(lon, lat)
        d = (lon - _central_meridian_deg(code) + 180.0) % 360.0 - 180.0
        assert abs(d) <= 3.0 + 1e-9, (lon, lat, code)
        assert CRS(code).utm_zone.endswith("S" if lat < 0 else "N")


@pytest.mark.parametrize("lon,lat,zone", [
    (5.3, 60.4, 32), (2.9, 60.4, 31), (12.1, 60.4, 33),  # Norway: 32V is 3°E…12°E
    (8.0, 78.0, 31), (9.5, 78.0, 33), (20.9, 78.0, 33), (21.0, 78.0, 35), (33.0, 80.0, 37),  # Svalbard
    (179.9, 10.0, 60), (-180.0, 10.0, 1), (180.0, 10.0, 1),
])
def test_utm_zone_exceptions(lon, lat, zone):
    assert crs.utm_zone(lon, lat) == zone
    assert crs.utm_crs_for(lon, lat) == f"EPSG:{32600 + zone}"


def test_utm_zone_without_exceptions_is_the_plain_6_degree_zone():
    assert crs.utm_zone(5.3, 60.4, exceptions=False) == 31
    assert crs.utm_zone(9.5, 78.0, exceptions=False) == 32
    for lon in np.linspace(-179.5, 179.5, 50):
        assert crs.utm_zone(lon, 0.0, exceptions=False) == int(math.floor((lon + 180.0) / 6.0)) % 60 + 1


def test_utm_outside_its_latitudes():
    with pytest.raises(InputError, match=r"latitude 84.5000° is outside UTM"):
        crs.utm_crs_for(10.0, 84.5)


def test_choose_project_crs():
    xy = np.array([[-85.1, 40.2], [-84.9, 40.3], [np.nan, np.nan]])
    assert crs.choose_project_crs("EPSG:4326", xy, None, "f, line 2") == "EPSG:32616"
    assert crs.choose_project_crs("EPSG:4326", xy, "EPSG:32617", "f, line 2") == "EPSG:32617"
    assert crs.choose_project_crs("EPSG:32616", xy, None, "f, line 2") == "EPSG:32616"
    assert crs.choose_project_crs("LOCAL", xy, None, "f, line 2") == "LOCAL"
    with pytest.raises(InputError, match=r"f, line 2: the coordinates are geographic on European Terrestrial"):
        crs.choose_project_crs("EPSG:4258", xy, None, "f, line 2")
    with pytest.raises(InputError, match=r"--crs: 'EPSG:0' is not a CRS"):
        crs.choose_project_crs("EPSG:4326", xy, "EPSG:0", "f, line 2")
    with pytest.raises(InputError, match=r"no point has both coordinates"):
        crs.choose_project_crs("EPSG:4326", xy[2:], None, "f, line 2")


def test_transform_enh_is_pyprojs_with_nan_kept():
    enh = np.array([[-85.0, 40.0, 210.0], [-84.9, 40.1, np.nan], [np.nan, np.nan, 300.0]])
    out = crs.transform_enh("EPSG:4326", "EPSG:32616", enh, ["a", "b", "c"])
    e, n = Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True).transform(enh[:2, 0], enh[:2, 1])
    assert np.allclose(out[:2, :2], np.column_stack([e, n]), atol=1e-9)
    assert out[0, 2] == 210.0 and math.isnan(out[1, 2]) and out[2, 2] == 300.0 and np.isnan(out[2, :2]).all()
    assert np.array_equal(crs.transform_enh("LOCAL", "LOCAL", enh, ["a"] * 3), enh, equal_nan=True)
    with pytest.raises(InputError, match=r"^a: cannot transform between 'EPSG:4326' and 'LOCAL'"):
        crs.transform_enh("EPSG:4326", "LOCAL", enh, ["a", "b", "c"])
    # a compound target: the ellipsoidal height becomes an orthometric one (NAVD88 through pyproj's grids,
    # or unchanged when the geoid grid is not installed: either way what pyproj itself gives)
    tr3 = Transformer.from_crs(CRS("EPSG:4326").to_3d(), CRS("EPSG:32616+5703"), always_xy=True)
    out3 = crs.transform_enh("EPSG:4326", "EPSG:32616+5703", enh[:1], ["a"])
    assert np.allclose(out3[0], tr3.transform(*enh[0]), atol=1e-6)
