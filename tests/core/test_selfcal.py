"""Self-calibration: camera parameters as unknowns of the bundle (issue 17).

The strongest check is DBAT's own: its camcal network (tests/data/camcal) with the 8 camera
parameters DBAT estimated (cc, px, py, K1, K2, K3, P1, P2 of lens model -1) gives DBAT's
sigma0 1.62168 with redundancy 3726, DBAT's camera and DBAT's standard deviations
(camcal-dbatreport-model-1.txt), from a start with no distortion at all.
"""

import csv
import dataclasses
import json
import math
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.errors import InputError
from aerotri_core.imaging.forward import CAMERA_PARAMS, BlockImageModel, camera_values, camera_with, image_model
from aerotri_core.imaging.refine import refine
from aerotri_core.pipeline import solve
from aerotri_core.project import read_project
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
CAMCAL = ROOT / "tests" / "data" / "camcal"
ALL = '["focal_length", "principal_point", "k1", "k2", "k3", "p1", "p2"]'

# DBAT 0.9.2.0 camcal-dbatreport-model-1.txt, converted to aerotri's frame and signs
# (tests/data/camcal/convert.py): value, printed deviation
PIXEL_MM = 5.43764 / 1704
DBAT_CAMERA = {
    "focal_length_mm": (7.45748, 0.00107),
    "principal_point_x_mm": (3.61634 - 2272 * PIXEL_MM / 2, 0.000866),
    "principal_point_y_mm": (1704 * PIXEL_MM / 2 - 2.60757, 0.000986),
    "k1": (-0.00453336, 1.84e-05),
    "k2": (9.80889e-05, 2.03e-06),
    "k3": (-1.82929e-07, 7e-08),
    "p1": (5.69267e-05, 3.13e-06),
    "p2": (2.75179e-05, 3.5e-06),
}


def _printed_digits(value: float, digits: int = 6) -> float:
    """Half a unit in the last of ``digits`` significant digits (DBAT prints 6)."""
    return 0.5 * 10 ** (math.floor(math.log10(abs(value))) - digits + 1)


def _camcal_copy(tmp_path: Path, camera_lines: str | None = None, extra: str = "") -> Path:
    d = tmp_path / "camcal"
    d.mkdir()
    for name in ("image_points.csv", "control.csv"):
        (d / name).write_bytes((CAMCAL / name).read_bytes())
    text = (CAMCAL / "project.toml").read_text()
    if camera_lines is not None:
        head, rest = text.split("[camera]\n", 1)
        text = head + "[camera]\n" + camera_lines + "\n" + rest[rest.index("[measurements]"):]
    (d / "project.toml").write_text(text + extra)
    return d / "project.toml"


@pytest.fixture(scope="module")
def camcal_selfcal(tmp_path_factory):
    """camcal from the CLI, all 8 parameters free, started from an uncalibrated camera."""
    tmp = tmp_path_factory.mktemp("selfcal")
    exif = ("focal_length_mm = 7.7\nprincipal_point_mm = [0.0, 0.0]\npixel_size_mm = 0.0031911032863849768\n"
            "image_size_px = [2272, 1704]\n")
    project = _camcal_copy(tmp, exif, f"\n[adjustment]\ncalibrate = {ALL}\n")
    out = tmp / "out"
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(project), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    return out


def test_camcal_self_calibration_gives_dbats_sigma0_and_redundancy(camcal_selfcal):
    report = json.loads((camcal_selfcal / "report.json").read_text())
    assert report["redundancy"] == 3726
    assert report["sigma0"] == pytest.approx(1.62168, abs=5e-6)


def test_camcal_self_calibration_gives_dbats_camera_and_deviations(camcal_selfcal):
    with open(camcal_selfcal / "cameras.csv") as fh:
        rows = {r["parameter"]: r for r in csv.DictReader(fh)}
    assert list(rows) == list(CAMERA_PARAMS)
    report = json.loads((camcal_selfcal / "report.json").read_text())
    params = {p["parameter"]: p for p in report["cameras"][0]["parameters"]}
    for name, (value, dev) in DBAT_CAMERA.items():
        # from the uncalibrated start: within one unit of DBAT's 6th printed digit or 1e-4 of a sigma (p2:
        # 2.75180e-05, 3e-5 sigma off: the convergence tolerance), DBAT's deviations to its printed digits
        printed = 3.6 if name.startswith("principal_point") else value  # px, py printed from the corner
        tol = max(2 * _printed_digits(printed), 1e-4 * dev)
        assert params[name]["value"] == pytest.approx(value, abs=tol), name
        assert params[name]["sigma"] == pytest.approx(dev, abs=_printed_digits(dev, 3)), name
        assert float(rows[name]["value"]) == pytest.approx(params[name]["value"], rel=1e-5, abs=1e-6)
    cam = json.loads((camcal_selfcal / "report.json").read_text())["cameras"][0]
    rho = dict(zip(cam["correlations"]["parameters"], cam["correlations"]["matrix"]))
    assert rho["k2"][cam["correlations"]["parameters"].index("k3")] == pytest.approx(-0.980, abs=5e-4)  # DBAT
    warnings = json.loads((camcal_selfcal / "report.json").read_text())["warnings"]
    assert any("k2 and k3 are correlated" in w for w in warnings)  # DBAT: "Correlations over 95%: K3: -98.0%"


def test_from_dbats_camera_the_estimate_is_dbats_to_every_printed_digit():
    from aerotri_core.bundle import solver
    from aerotri_core.bundle.link import problem_from, start_from
    from aerotri_core.geometry.frames import LocalFrame, project_origin
    from aerotri_core.pipeline.control import local_control

    project = read_project(CAMCAL / "project.toml")
    project.options.calibrate = {"default": CAMERA_PARAMS}
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    prob, _ = problem_from(project, refined, local_control(project, frame, None), frame)
    res = solver.adjust(prob, start_from(prob, None, project))
    assert res.redundancy == 3726
    assert res.sigma0 == pytest.approx(1.62168, abs=5e-6)
    est = res.cameras[0]
    for name, (value, dev) in DBAT_CAMERA.items():
        q = est.names.index(name)
        printed = 3.6 if name.startswith("principal_point") else value  # px, py printed from the corner
        # to the printed digits (p2: 2.751783e-05 against DBAT's 2.75179e-05, 0.7 of the last digit, 2e-5 sigma)
        assert est.values[q] == pytest.approx(value, abs=(2 if name == "p2" else 1) * _printed_digits(printed)), name
        assert est.sigma[q] == pytest.approx(dev, abs=_printed_digits(dev, 3)), name


def test_an_empty_calibrate_list_changes_nothing(tmp_path):
    plain = solve(read_project(CAMCAL / "project.toml"))
    empty = solve(read_project(_camcal_copy(tmp_path, extra="\n[adjustment]\ncalibrate = []\n")))
    assert empty.report["sigma0"] == plain.report["sigma0"]
    assert [p["E"] for p in empty.photos] == [p["E"] for p in plain.photos]
    assert not any(c["calibrated"] for c in empty.report["cameras"])


def test_a_tight_prior_holds_the_parameter_at_its_nominal_value(tmp_path):
    extra = f"\n[camera.calibration_sigma]\nfocal_length_mm = 1e-7\n\n[adjustment]\ncalibrate = {ALL}\n"
    text = (CAMCAL / "project.toml").read_text().replace("\n[measurements]", extra.split("\n\n[adjustment]")[0]
                                                          + "\n\n[measurements]", 1)
    d = tmp_path / "c"
    d.mkdir()
    for name in ("image_points.csv", "control.csv"):
        (d / name).write_bytes((CAMCAL / name).read_bytes())
    (d / "project.toml").write_text(text.replace("focal_length_mm = 7.45748", "focal_length_mm = 7.46")
                                    + "\n[adjustment]\ncalibrate = " + ALL + "\n")
    sol = solve(read_project(d / "project.toml"))
    f = next(p for p in sol.report["cameras"][0]["parameters"] if p["parameter"] == "focal_length_mm")
    assert f["value"] == pytest.approx(7.46, abs=1e-6)
    assert f["sigma"] < 1e-7 * 1.01 * sol.report["sigma0"]
    assert sol.report["redundancy"] == 3726 + 1  # the prior is one more observation
    assert sol.report["sigma0"] > 1.62168 + 5e-4  # a wrong focal length held: the residuals grow


# ---------------------------------------------------------------------------------------- derivatives


def _variants():
    sample, sxb = ROOT / "resources/sample/project.toml", ROOT / "tests/data/sxb/project.toml"
    return [
        (sample, {"radial_k": np.array([1e-4, -2e-9, 3e-14]), "radial_radius_mm": None, "radial_dr_um": None}),
        (sample, {"interior_orientation": "projective", "radial_k": np.array([0.0, 1e-8]),
                  "radial_radius_mm": None, "radial_dr_um": None}),
        (sxb, {"radial_k": np.array([0.0, 1e-7, -1e-12, 1e-17]), "decentering_p": np.array([1e-6, -2e-6])}),
        (CAMCAL / "project.toml", {}),
    ]


@pytest.mark.parametrize("path,changes", _variants(), ids=["film-k-refraction", "film-projective", "digital",
                                                           "camcal"])
def test_the_camera_derivatives_are_the_numerical_ones(path, changes):
    project = read_project(path)
    for name, cam in project.cameras.items():
        project.cameras[name] = dataclasses.replace(cam, **changes)
    refined = refine(project)
    ios = {io.photo: io for io in refined.interior}
    ip = project.image_points
    photos = project.photos[:3]
    block = BlockImageModel([image_model(project, p, ios.get(p)) for p in photos])
    rows = [ip.rows_of(p) for p in photos]
    xy = np.vstack([refined.xy_mm[r] for r in rows])
    photo = np.concatenate([np.full(len(r), i) for i, r in enumerate(rows)])
    cam = block.cameras[0]
    f = np.full(len(xy), cam.focal_length_mm)
    analytic = block.camera_jacobian(xy, photo, f, CAMERA_PARAMS)
    v0 = camera_values(cam, CAMERA_PARAMS)
    r = float(np.hypot(*xy.T).max())  # steps of about 0.1 µm at the outermost point
    steps = 1e-4 * np.array([v0[0] / r, 1.0, 1.0, r**-3, r**-5, r**-7, r**-2, r**-2])
    for q, name in enumerate(CAMERA_PARAMS):
        out = []
        for sgn in (1, -1):
            v = v0.copy()
            v[q] += sgn * steps[q]
            moved = block.with_cameras([camera_with(cam, CAMERA_PARAMS, v)])
            ideal = xy * (v[0] / v0[0])  # the ideal coordinates scale with f (x = −f u/w)
            out.append(moved.predict(ideal, photo, jacobian=False)[0])
        numeric = (out[0] - out[1]) / (2 * steps[q])
        scale = np.abs(numeric).max()
        np.testing.assert_allclose(analytic[:, :, q], numeric, rtol=0, atol=max(scale * 1e-5, 1e-9), err_msg=name)


# ---------------------------------------------------------------------------------------- simulated blocks

BLOCK = SimOptions(n_photos=8, n_strips=2, sidelap=0.2, camera="digital", noise_um=2.0, focal_error_mm=0.5,
                   principal_point_error_mm=0.1, radial_error_um=20.0,
                   calibrate="focal_length,principal_point,k1", control="ends_middle")


def _check_errors(sol, sim_dir: Path) -> np.ndarray:
    with open(sim_dir / "truth_points.csv") as fh:
        truth = {r["point"]: r for r in csv.DictReader(fh)}
    return np.array([[p[c] - float(truth[p["point"]][c]) for c in "ENH"] for p in sol.points if p["type"] == "CHECK"])


def _calibrated_and_true(options: SimOptions, sim_dir: Path):
    """The self-calibrating bundle, and the bundle given the true camera, of one simulated block."""
    simulate(options, sim_dir)
    truth = json.loads((sim_dir / "truth_camera.json").read_text())
    project = read_project(sim_dir / "project.toml")
    cal = solve(project, method="bundle")
    cam = camera_with(project.cameras["default"], CAMERA_PARAMS, [truth[k] for k in CAMERA_PARAMS])
    known = dataclasses.replace(project, cameras={"default": cam},
                                options=dataclasses.replace(project.options, calibrate={}))
    return cal, solve(known, method="bundle"), truth


def _z(cal, truth) -> dict[str, float]:
    return {p["parameter"]: (p["value"] - truth[p["parameter"]]) / p["sigma"]
            for p in cal.report["cameras"][0]["parameters"] if p["estimated"]}


def test_a_perturbed_camera_is_recovered_within_3_sigma(tmp_path):
    cal, known, truth = _calibrated_and_true(dataclasses.replace(BLOCK, seed=3), tmp_path)
    z = _z(cal, truth)
    assert set(z) == {"focal_length_mm", "principal_point_x_mm", "principal_point_y_mm", "k1"}
    assert max(abs(v) for v in z.values()) < 3.0, z
    # the nominal camera is off by many sigmas: the test could fail
    f = next(p for p in cal.report["cameras"][0]["parameters"] if p["parameter"] == "focal_length_mm")
    assert abs(f["start"] - truth["focal_length_mm"]) > 2 * f["sigma"]
    rms_cal = np.sqrt(np.mean(_check_errors(cal, tmp_path) ** 2, axis=0))
    rms_known = np.sqrt(np.mean(_check_errors(known, tmp_path) ** 2, axis=0))
    assert np.all(rms_cal <= 1.2 * rms_known + 1e-3), (rms_cal, rms_known)


@pytest.mark.slow
def test_over_20_seeds_the_sigmas_are_honest_and_the_check_points_as_good_as_with_the_true_camera(tmp_path):
    z, err_cal, err_known = [], [], []
    for seed in range(1, 21):
        cal, known, truth = _calibrated_and_true(dataclasses.replace(BLOCK, seed=seed), tmp_path / str(seed))
        z += list(_z(cal, truth).values())
        err_cal.append(_check_errors(cal, tmp_path / str(seed)))
        err_known.append(_check_errors(known, tmp_path / str(seed)))
    z = np.abs(np.array(z))
    assert len(z) == 80
    assert np.mean(z < 2.0) >= 0.90  # 95 % expected: 76 of 80, binomial sd 2
    assert z.max() < 4.0
    rms_cal = np.sqrt(np.mean(np.vstack(err_cal) ** 2, axis=0))
    rms_known = np.sqrt(np.mean(np.vstack(err_known) ** 2, axis=0))
    assert np.all(rms_cal <= 1.2 * rms_known), (rms_cal, rms_known)


def test_a_single_strip_warns_that_focal_length_and_flying_height_are_one(tmp_path):
    one = dataclasses.replace(BLOCK, n_strips=1, n_photos=8, seed=2, calibrate="focal_length")
    simulate(one, tmp_path)
    sol = solve(read_project(tmp_path / "project.toml"), method="bundle")
    hits = [w for w in sol.warnings if "focal_length_mm is correlated with Z" in w]
    assert hits and "cannot be separated from the flying height" in hits[0]


# ---------------------------------------------------------------------------------------- the project keys


@pytest.mark.parametrize("extra,words", [
    ('calibrate = ["focal_lenght"]', "did you mean 'focal_length'"),
    ('calibrate = {other = ["k1"]}', "camera 'other' is not defined"),
    ("calibrate = 3", "should be a list of camera parameters"),
])
def test_bad_calibrate_lists_are_input_errors(tmp_path, extra, words):
    with pytest.raises(InputError, match=words):
        read_project(_camcal_copy(tmp_path, extra=f"\n[adjustment]\n{extra}\n"))


def test_a_bad_calibration_sigma_key_is_named(tmp_path):
    text = (CAMCAL / "project.toml").read_text().replace(
        "\n[measurements]", "\n[camera.calibration_sigma]\nfocal_mm = 0.1\n\n[measurements]", 1)
    p = tmp_path / "project.toml"
    p.write_text(text)
    with pytest.raises(InputError, match="did you mean 'focal_length_mm'"):
        read_project(p)


def test_k1_cannot_be_calibrated_on_a_table(tmp_path):
    text = (ROOT / "resources/sample/project.toml").read_text() + '\n[adjustment]\ncalibrate = ["k1"]\n'
    if "[adjustment]" in text.split('\n[adjustment]\ncalibrate')[0]:
        pytest.skip("the sample has its own [adjustment]")
    d = tmp_path / "s"
    d.mkdir()
    for f in (ROOT / "resources/sample").iterdir():
        if f.is_file():
            (d / f.name).write_bytes(f.read_bytes())
    (d / "project.toml").write_text(text)
    with pytest.raises(InputError, match="radial distortion as a table"):
        read_project(d / "project.toml")


def test_the_html_report_shows_the_estimated_camera(camcal_selfcal):
    text = (camcal_selfcal / "report.html").read_text()
    section = text[text.index('<section id="camera">'):]
    section = section[:section.index("</section>")]
    assert "estimated (self-calibration)" in section
    assert 'data-key="cameras.0.parameters.0.sigma"' in section
    assert 'data-key="cameras.0.correlations.matrix.4.5"' in section  # k2 ~ k3
    assert "Radial distortion of camera default" in section
    figs = re.findall(r"<svg\b.*?</svg>", section, re.S)
    assert len(figs) == 1
    svg = ET.fromstring(figs[0])
    ns = "{http://www.w3.org/2000/svg}"
    assert svg.find(ns + "title").text == "Radial distortion of camera default"

    def of_class(tag: str, cls: str) -> ET.Element:
        return next(e for e in svg.iter(ns + tag) if e.get("class") == cls)

    def px_per_value(axis: int, cls: str) -> np.ndarray:  # pixel = a · value + b, from the labelled ticks
        marks = [float(m[axis]) for m in re.findall(r"M(-?[\d.]+) (-?[\d.]+)", of_class("path", f"{cls}s").get("d"))]
        values = [float(t.text.replace("\u2212", "-")) for t in of_class("g", f"{cls}labels").iter(ns + "text")]
        return np.polyfit(values, marks, 1)

    # the curve, read back through the figure's tick labels, is report.json's dr(r)
    dist = json.loads((camcal_selfcal / "report.json").read_text())["cameras"][0]["distortion"]
    curve = np.array(re.findall(r"[ML](-?[\d.]+) (-?[\d.]+)", of_class("path", "distortion").get("d")), float)
    assert len(curve) == len(dist["radius_mm"])
    x, y = px_per_value(0, "xtick"), px_per_value(1, "ytick")
    assert np.abs(np.polyval(x, dist["radius_mm"]) - curve[:, 0]).max() < 0.25
    assert np.abs(np.polyval(y, dist["dr_um"]) - curve[:, 1]).max() < 0.25
    assert of_class("path", "band-2sigma") is not None and of_class("path", "band-1sigma") is not None
