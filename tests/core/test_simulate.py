"""The simulator against independent re-computations of its own truth.

Each test re-derives what the simulator claims along a different path (pyproj instead of
geographiclib, LocalCartesian instead of ECEF, the CONVENTIONS.md formulas written out here
again) so that an error in the simulator shows up as a mismatch.
"""

from __future__ import annotations

import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from pyproj import CRS, Geod, Transformer
from scipy.interpolate import CubicSpline

from aerotri_core.cli import main as aerotri
from aerotri_core.errors import InputError
from aerotri_core.geometry import rotation
from aerotri_core.simulation.simulate import SAMPLE, SimOptions, refraction_k, simulate

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str]) -> int:
    """``aerotri simulate ARGV…`` in this process."""
    return aerotri(["simulate", *argv])


PLAIN = dict(camera="mm", distortion=False, refraction=False, film_affinity=False, principal_point=False)


def rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def toml(path: Path) -> dict:
    with open(path, "rb") as f:
        return tomllib.load(f)


def image_points(path: Path) -> dict[tuple[str, str], np.ndarray]:
    return {(r["photo"], r["point"]): np.array([float(r["x"]), float(r["y"])]) for r in rows(path)}


def seen_by(out: Path) -> dict[str, set[str]]:
    photos = defaultdict(set)
    for r in rows(out / "image_points.csv"):
        photos[r["photo"]].add(r["point"])
    return photos


def strips_of(project: dict) -> list[list[str]]:
    return [project["strip"]["photos"]] if "strip" in project else [s["photos"] for s in project["strips"]]


def enu_rows(lat_deg: float, lon_deg: float) -> np.ndarray:
    """R_enu_from_ecef, written out again here."""
    la, lo = math.radians(lat_deg), math.radians(lon_deg)
    return np.array([[-math.sin(lo), math.cos(lo), 0.0],
                     [-math.sin(la) * math.cos(lo), -math.sin(la) * math.sin(lo), math.cos(la)],
                     [math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)]])


def origin_of(out: Path) -> tuple[CRS, float, float, float]:
    """Project origin: mean E, N, H of control.csv, to geodetic on the CRS's own datum (pyproj)."""
    crs = CRS.from_user_input(toml(out / "project.toml")["project"]["crs"])
    enh = np.array([[float(r[k]) for k in "ENH"] for r in rows(out / "control.csv")]).mean(axis=0)
    lon, lat, h = Transformer.from_crs(crs, crs.geodetic_crs.to_3d(), always_xy=True).transform(*enh)
    return crs, lat, lon, h


def truth(out: Path):
    pts = {r["point"]: np.array([float(r[k]) for k in "ENH"]) for r in rows(out / "truth_points.csv")}
    cams = {r["photo"]: (np.array([float(r[k]) for k in "ENH"]),
                         np.radians([float(r[k]) for k in ("omega_deg", "phi_deg", "kappa_deg")]))
            for r in rows(out / "truth_photos.csv")}
    return pts, cams


def reproject_local(out: Path) -> dict[tuple[str, str], np.ndarray]:
    """Ideal photo mm of every measured (photo, point), in the local frame at the origin.

    The local frame is GeographicLib's LocalCartesian; the Python geographiclib has only
    geodesics, so PROJ's ``topocentric`` conversion (the same east-north-up frame) stands in.
    """
    crs, lat0, lon0, h0 = origin_of(out)
    e = crs.geodetic_crs.ellipsoid
    ell = f"+a={e.semi_major_metre!r} +rf={e.inverse_flattening!r}"
    to_geo = Transformer.from_crs(crs, crs.geodetic_crs.to_3d(), always_xy=True)
    to_local = Transformer.from_pipeline(
        f"+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step +proj=cart {ell} "
        f"+step +proj=topocentric +lat_0={lat0!r} +lon_0={lon0!r} +h_0={h0!r} {ell}")
    f_mm = toml(out / "project.toml")["camera"]["focal_length_mm"]
    pts, cams = truth(out)

    def local(enh):
        return np.array(to_local.transform(*to_geo.transform(*enh)))

    pts_local = {k: local(v) for k, v in pts.items()}
    result = {}
    for photo, point in image_points(out / "image_points.csv"):
        c, opk = cams[photo]
        q = rotation.matrix(*opk) @ (pts_local[point] - local(c))
        result[photo, point] = -f_mm * q[:2] / q[2]
    return result


@pytest.fixture(scope="module")
def plain(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plain")
    simulate(SimOptions(seed=7, **PLAIN), out)
    return out


# (a) collinearity through an independent path: pyproj to ECEF, ENU rows written out here


def test_images_equal_collinearity_in_ecef(plain):
    pts, cams = truth(plain)
    crs, lat0, lon0, _ = origin_of(plain)
    ecef = Transformer.from_crs(crs, "EPSG:4978", always_xy=True)
    f_mm = toml(plain / "project.toml")["camera"]["focal_length_mm"]
    r_local_from_ecef = enu_rows(lat0, lon0)
    measured = image_points(plain / "image_points.csv")
    assert len(measured) > 200
    worst = 0.0
    for (photo, point), xy in measured.items():
        c, opk = cams[photo]
        q = rotation.matrix(*opk) @ r_local_from_ecef @ (np.array(ecef.transform(*pts[point]))
                                                         - np.array(ecef.transform(*c)))
        assert q[2] < 0
        worst = max(worst, float(np.abs(-f_mm * q[:2] / q[2] - xy).max()))
    assert worst < 1e-9


def test_cameras_fly_geodesics_levelled_at_their_own_vertical(plain):
    o = SimOptions(seed=7, **PLAIN)
    _, cams = truth(plain)
    crs, lat0, lon0, _ = origin_of(plain)
    to_geo = Transformer.from_crs(crs, "EPSG:4979", always_xy=True)
    photos = toml(plain / "project.toml")["strip"]["photos"]
    geo = np.array([to_geo.transform(*cams[p][0]) for p in photos])  # lon, lat, h
    np.testing.assert_allclose(geo[:, 2], o.ground_height_m + o.scale * o.focal_length_mm / 1000, atol=1e-6)
    az, back, dist = Geod(ellps="WGS84").inv(geo[:-1, 0], geo[:-1, 1], geo[1:, 0], geo[1:, 1])
    np.testing.assert_allclose(dist, (1 - o.overlap) * o.format_mm * o.scale / 1000, atol=1e-6)
    assert abs(az[0] - o.azimuth_deg) < 1e-6  # the start azimuth of the geodesic
    for (lon, lat, _), p, heading in zip(geo, photos, list(az) + [back[-1] + 180]):
        a = rotation.matrix(*cams[p][1]) @ enu_rows(lat0, lon0) @ enu_rows(lat, lon).T  # image from camera ENU
        omega, phi, kappa = np.degrees(rotation.angles(a))
        assert abs(omega) <= o.tilt_deg + 1e-9 and abs(phi) <= o.tilt_deg + 1e-9
        assert abs((kappa - (90 - heading) + 180) % 360 - 180) <= o.tilt_deg + 0.01


# (b) each forward effect with its documented size and sign


def test_refraction_k_ardc():
    H, h = 1.72, 0.22
    k = (2410 * H / (H**2 - 6 * H + 250) - 2410 * h**2 / ((h**2 - 6 * h + 250) * H)) * 1e-6
    assert refraction_k(H, h) == pytest.approx(k, rel=1e-14)
    assert k == pytest.approx(16.81e-6, rel=1e-3)
    assert k * (100 + 100**3 / 152.847**2) * 1e3 == pytest.approx(2.40, abs=0.01)  # µm at r = 100 mm


def effect_difference(tmp_path, **on):
    """(ideal, observed) mm for the same scene without and with the effects in ``on``."""
    opts = dict(PLAIN, seed=3, scale=1500 / 0.152847)  # H = 1.72 km, h = 0.22 km above the datum
    simulate(SimOptions(**opts), tmp_path / "off")
    simulate(SimOptions(**{**opts, **on}), tmp_path / "on")
    off, obs = image_points(tmp_path / "off" / "image_points.csv"), image_points(tmp_path / "on" / "image_points.csv")
    assert off.keys() == obs.keys()
    keys = sorted(off)
    return np.array([off[k] for k in keys]), np.array([obs[k] for k in keys]), toml(tmp_path / "on" / "project.toml")


def test_refraction_outward_with_the_documented_size(tmp_path):
    ideal, obs, project = effect_difference(tmp_path, refraction=True)
    assert project["corrections"]["refraction"] is True
    assert project["strip"]["flying_height_m"] == pytest.approx(1720.0)
    r = np.hypot(*ideal.T)
    k = refraction_k(1.72, 0.22)
    dr = np.hypot(*obs.T) - r
    np.testing.assert_allclose(dr, k * (r + r**3 / 152.847**2), atol=1e-12)
    assert np.all(dr[r > 1] > 0)
    np.testing.assert_allclose(ideal[:, 0] * obs[:, 1] - ideal[:, 1] * obs[:, 0], 0, atol=1e-10)  # radial
    assert dr.max() > 2e-3  # micrometres, not nanometres


def test_distortion_is_the_table_plus_decentering(tmp_path):
    ideal, obs, project = effect_difference(tmp_path, distortion=True)
    cam = project["camera"]
    table_r, table_um = np.array(cam["radial_distortion_radius_mm"]), np.array(cam["radial_distortion_um"])
    assert table_r.max() > 115 * math.sqrt(2) and 3 < np.abs(table_um).max() <= 10
    p1, p2 = cam["decentering_p"]
    x, y = ideal.T
    r = np.hypot(x, y)
    assert table_r[0] == 0 and table_um[0] == 0
    s = CubicSpline(table_r, table_um * 1e-3, bc_type="natural")(r) / r  # as refinement reads the table
    expected = np.column_stack([x * (1 + s) + p1 * (r**2 + 2 * x**2) + 2 * p2 * x * y,
                                y * (1 + s) + p2 * (r**2 + 2 * y**2) + 2 * p1 * x * y])
    np.testing.assert_allclose(obs, expected, atol=1e-12)
    assert 1e-3 < np.abs(obs - ideal).max() < 15e-3


def test_principal_point_is_added(tmp_path):
    ideal, obs, project = effect_difference(tmp_path, principal_point=True)
    pp = np.array(project["camera"]["principal_point_mm"])
    assert np.abs(pp).max() > 0.005
    np.testing.assert_allclose(obs - ideal, np.broadcast_to(pp, obs.shape), atol=1e-12)


def test_film_comparator_is_an_affine_of_the_fiducial_system(tmp_path):
    ideal, _, _ = effect_difference(tmp_path, principal_point=True)
    simulate(SimOptions(**dict(PLAIN, seed=3, scale=1500 / 0.152847, principal_point=True, camera="film",
                               film_affinity=True)), tmp_path / "film")
    project = toml(tmp_path / "film" / "project.toml")
    assert project["camera"]["interior_orientation"] == "affine"
    calibrated = {k: np.array(v) for k, v in project["camera"]["fiducials_mm"].items()}
    assert len(calibrated) == 8
    marks = defaultdict(dict)
    for r in rows(tmp_path / "film" / "fiducials.csv"):
        marks[r["photo"]][r["mark"]] = np.array([float(r["x"]), float(r["y"])])
    comparator = image_points(tmp_path / "film" / "image_points.csv")
    on = image_points(tmp_path / "on" / "image_points.csv")
    for photo, m in marks.items():
        ids = sorted(m)
        c = np.array([[*m[i], 1.0] for i in ids])
        t, *_ = np.linalg.lstsq(c, np.array([calibrated[i] for i in ids]), rcond=None)  # x = T(c)
        np.testing.assert_allclose(c @ t, [calibrated[i] for i in ids], atol=1e-9)  # exactly affine
        lin = np.linalg.inv(t[:2].T)  # comparator from fiducial system
        sx, sy = np.linalg.norm(lin, axis=0)
        assert 0.2 < abs(math.degrees(math.atan2(lin[1, 0], lin[0, 0]))) < 0.8
        assert 5e-5 < 1 - sx < 3e-4 and 0 < 1 - sy < 2e-4 and sx != sy
        offset = -t[2] @ np.linalg.inv(t[:2])  # comparator coordinates of the fiducial centre
        assert np.all((90 < offset) & (offset < 110))
        for (p, point), xy in comparator.items():
            if p == photo:
                np.testing.assert_allclose(np.append(xy, 1.0) @ t, on[p, point], atol=1e-9)
    assert len(comparator) == len(ideal)


def test_digital_pixels_follow_the_grid(tmp_path):
    o = SimOptions(**dict(PLAIN, camera="digital", seed=4, kappa_offset_deg=90.0))
    simulate(o, tmp_path)
    project = toml(tmp_path / "project.toml")
    w, h = project["camera"]["image_size_px"]
    s = project["camera"]["pixel_size_mm"]
    assert (w, h) == o.image_size_px and "fiducials_mm" not in project["camera"]
    ideal = reproject_local(tmp_path)
    for key, (col, row) in image_points(tmp_path / "image_points.csv").items():
        assert 0 < col < w and 0 < row < h
        np.testing.assert_allclose([(col - w / 2) * s, (h / 2 - row) * s], ideal[key], atol=1e-8)


def test_noise_has_the_requested_size(tmp_path):
    simulate(SimOptions(seed=9, **PLAIN), tmp_path / "a")
    simulate(SimOptions(seed=9, noise_um=5.0, **PLAIN), tmp_path / "b")
    a, b = image_points(tmp_path / "a" / "image_points.csv"), image_points(tmp_path / "b" / "image_points.csv")
    d = np.array([b[k] - a[k] for k in a]) * 1e3
    assert d.std() == pytest.approx(5.0, rel=0.12) and abs(d.mean()) < 1.0
    assert toml(tmp_path / "b" / "project.toml")["weights"]["image_um"] == 5.0


# (c) layout invariants


def test_models_triples_and_ids(plain):
    project = toml(plain / "project.toml")
    photos = seen_by(plain)
    (strip,) = strips_of(project)
    assert strip == sorted(strip) and len(strip) == 11
    for a, b in zip(strip, strip[1:]):
        assert len(photos[a] & photos[b]) >= 9, (a, b)
    for a, b, c in zip(strip, strip[1:], strip[2:]):
        assert len(photos[a] & photos[b] & photos[c]) >= 3, (a, b, c)
    ids = [r["point"] for r in rows(plain / "truth_points.csv")]
    assert len(ids) == len(set(ids))
    pairs = [(r["photo"], r["point"]) for r in rows(plain / "image_points.csv")]
    assert len(pairs) == len(set(pairs)) and {p for _, p in pairs} == set(ids)
    assert all(sum(p in s for s in photos.values()) >= 2 for p in ids)


@pytest.mark.parametrize("control, n_xyz", [("ends_middle", 10), ("every:2", 12), ("every:5", 6),
                                            ("edges", 12), ("none", 0)])
def test_control_layout(tmp_path, control, n_xyz):
    res = simulate(SimOptions(control=control, seed=2), tmp_path)
    ctrl = rows(tmp_path / "control.csv")
    types = [r["type"] for r in ctrl]
    assert types.count("XYZ") == n_xyz and types.count("CHECK") == 4
    assert len({r["point"] for r in ctrl}) == len(ctrl)
    pts, _ = truth(tmp_path)
    for r in ctrl:
        np.testing.assert_array_equal([float(r[k]) for k in "ENH"], pts[r["point"]])
    photos = seen_by(tmp_path)
    strip = res.photo_ids
    xyz = {r["point"] for r in ctrl if r["type"] == "XYZ"}
    if control == "ends_middle":
        assert len(xyz & photos[strip[0]] & photos[strip[1]]) >= 4
        assert len(xyz & photos[strip[-2]] & photos[strip[-1]]) >= 4
        assert len(xyz & photos[strip[5]] - photos[strip[1]] - photos[strip[-2]]) == 2
    check_e = sorted(pts[r["point"]][0] for r in ctrl if r["type"] == "CHECK")
    assert np.ptp(check_e) > 0.5 * (len(strip) - 1) * 0.4 * 2300  # spread along the strip


# (d) truth_photos angles in the local frame at the stated origin


@pytest.mark.parametrize("crs, lat, lon", [("auto", 40.0, -87.0), ("auto", -33.9, 18.4),
                                           ("EPSG:2056", 46.9, 7.4)])
def test_truth_reprojects_in_the_local_frame(tmp_path, crs, lat, lon):
    res = simulate(SimOptions(seed=11, crs=crs, lat_deg=lat, lon_deg=lon, azimuth_deg=30.0, **PLAIN), tmp_path)
    project_crs = toml(tmp_path / "project.toml")["project"]["crs"]
    if crs == "auto":
        zone = int((lon + 180) // 6) + 1
        assert project_crs == f"EPSG:{(32600 if lat > 0 else 32700) + zone}"
    _, lat0, lon0, h0 = origin_of(tmp_path)
    np.testing.assert_allclose(res.origin_llh, (lat0, lon0, h0), atol=1e-9)
    ideal = reproject_local(tmp_path)
    measured = image_points(tmp_path / "image_points.csv")
    assert max(float(np.abs(ideal[k] - v).max()) for k, v in measured.items()) < 1e-8


# (e) reproducible


def test_same_seed_same_files(tmp_path):
    o = SimOptions(noise_um=3.0, seed=42)
    simulate(o, tmp_path / "a")
    simulate(o, tmp_path / "b")
    simulate(SimOptions(noise_um=3.0, seed=43), tmp_path / "c")
    for name in ("project.toml", "image_points.csv", "fiducials.csv", "control.csv", "truth_points.csv",
                 "truth_photos.csv"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes(), name
    assert (tmp_path / "a" / "image_points.csv").read_bytes() != (tmp_path / "c" / "image_points.csv").read_bytes()


# (f) blocks


def test_block_has_ties_between_strips(tmp_path):
    res = simulate(SimOptions(n_strips=3, n_photos=10, sidelap=0.25, seed=5), tmp_path)
    project = toml(tmp_path / "project.toml")
    assert "strip" not in project and [s["name"] for s in project["strips"]] == ["S1", "S2", "S3"]
    strips = strips_of(project)
    photos = seen_by(tmp_path)
    assert [len(s) for s in strips] == [10, 10, 10] and all(s == sorted(s) for s in strips)
    for strip in strips:
        for a, b in zip(strip, strip[1:]):
            assert len(photos[a] & photos[b]) >= 9
        for a, b, c in zip(strip, strip[1:], strip[2:]):
            assert len(photos[a] & photos[b] & photos[c]) >= 3
    in_strip = [set().union(*(photos[p] for p in s)) for s in strips]
    assert len(in_strip[0] & in_strip[1]) >= 10 and len(in_strip[1] & in_strip[2]) >= 10
    assert not in_strip[0] & in_strip[2]  # 25 % side-lap: no point in three strips
    _, cams = truth(tmp_path)
    e = [[cams[p][0][0] for p in s] for s in strips]
    assert e[0][1] > e[0][0] and e[1][1] < e[1][0] and e[2][1] > e[2][0]  # alternate directions
    n = [np.mean([cams[p][0][1] for p in s]) for s in strips]
    np.testing.assert_allclose(np.diff(n), -0.75 * 2300, rtol=1e-3)  # flown east, strips to the right
    assert [r["strip"] for r in rows(tmp_path / "truth_photos.csv")] == ["S1"] * 10 + ["S2"] * 10 + ["S3"] * 10
    assert sum(t == "XYZ" for t in res.control_types.values()) == 30
    assert len(reproject_local(tmp_path)) == res.n_image_points


# errors, CLI, the bundled sample


@pytest.mark.parametrize("bad, words", [(dict(overlap=0.45), "overlap"), (dict(camera="video"), "camera"),
                                        (dict(control="every:0"), "every:K"), (dict(crs="LOCAL"), "LOCAL"),
                                        (dict(crs="EPSG:999999"), "EPSG:999999"), (dict(n_photos=1), "n_photos"),
                                        (dict(n_strips=2, sidelap=0.0), "sidelap")])
def test_bad_options_raise_input_error(tmp_path, bad, words):
    with pytest.raises(InputError, match=words):
        simulate(SimOptions(**bad), tmp_path)


def test_cli(tmp_path, capsys):
    assert main(["--out", str(tmp_path / "s"), "--photos", "6", "--camera", "digital", "--no-refraction",
                 "--control", "every:2", "--seed", "3"]) == 0
    err = capsys.readouterr().err
    assert "6 photos" in err and err.count("\n") == 1
    project = toml(tmp_path / "s" / "project.toml")
    assert project["corrections"]["refraction"] is False and "pixel_size_mm" in project["camera"]
    assert main(["--out", str(tmp_path / "t"), "--overlap", "0.3"]) == 2
    assert "overlap" in capsys.readouterr().err


def test_bundled_sample_is_the_preset(tmp_path):
    sample = ROOT / "resources" / "sample"
    assert main(["--out", str(tmp_path), "--preset", "sample"]) == 0
    project = toml(sample / "project.toml")
    assert project == toml(tmp_path / "project.toml")
    assert project["weights"]["image_um"] == SAMPLE.noise_um == 3.0
    for name, cols in [("image_points.csv", "xy"), ("fiducials.csv", "xy"), ("control.csv", "ENH"),
                       ("truth_points.csv", "ENH"), ("truth_photos.csv", ["E", "N", "H", "kappa_deg"])]:
        a, b = rows(sample / name), rows(tmp_path / name)
        assert len(a) == len(b) > 10 and len(a) < 1000
        for ra, rb in zip(a, b):
            assert all(ra[k] == rb[k] for k in ra if k not in cols)
            np.testing.assert_allclose([float(ra[k]) for k in cols], [float(rb[k]) for k in cols], atol=1e-5)
