"""Issue 18: the bad inputs that answered with confidence now stop with a message that names
the file and line, the photo and marks, the camera parameter or the strip; blunder detection
knows when it cannot locate a blunder."""

import contextlib
import csv
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import atomic, run
from aerotri_core.bundle import snooping
from aerotri_core.cli import main
from aerotri_core.elassal import cantilever
from aerotri_core.errors import InputError
from aerotri_core.geometry import rotation
from aerotri_core.project import read_project

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample"


@pytest.fixture
def sample(tmp_path):
    d = tmp_path / "p"
    shutil.copytree(SAMPLE, d)
    return d


def edit(path: Path, old: str, new: str):
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def cli(*args) -> tuple[int, str]:
    """The CLI in-process: (exit code, stderr); an exception escaping main() is a traceback."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return code, err.getvalue()


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def write_rows(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


# -- 1. interior orientation as a gate ------------------------------------------------------


def test_swapped_calibrated_marks_stop_the_run_naming_photo_and_marks(sample):
    toml = sample / "project.toml"
    edit(toml, '"1" = [-112.998, 0.002]\n"2" = [112.998, 0.001]', '"1" = [112.998, 0.001]\n"2" = [-112.998, 0.002]')
    code, err = cli("run", toml, "--out", sample / "out")
    assert code == 2 and "Traceback" not in err
    assert "photo '1001': the fiducial marks do not fit" in err
    assert "mark(s) '1'" in err and "'2'" in err
    assert "Swapping marks '1' and '2' fits: are their ids mixed up" in err
    assert "and 10 more photo(s) do not fit" in err and "interior_tolerance_um = 30" in err
    assert not (sample / "out" / "report.json").exists()
    code, err = cli("validate", toml)
    assert code == 2 and "Swapping marks '1' and '2'" in err


def test_one_bad_mark_is_named_and_the_tolerance_is_configurable(sample):
    rows = read_rows(sample / "fiducials.csv")
    k = next(i for i, r in enumerate(rows) if r["photo"] == "1004" and r["mark"] == "6")
    rows[k]["x"] = str(float(rows[k]["x"]) + 0.2)  # 0.2 comparator units ≈ 200 µm
    write_rows(sample / "fiducials.csv", rows)
    with pytest.raises(InputError, match=r"photo '1004': .*residuals above 30 µm at mark\(s\) '6'") as exc:
        run(sample / "project.toml")
    assert "Swapping" not in str(exc.value)  # no swap of two marks fits one bad measurement
    edit(sample / "project.toml", "[weights]", "[adjustment]\ninterior_tolerance_um = 500\n\n[weights]")
    project = read_project(sample / "project.toml")
    assert project.options.interior_tolerance_um == 500.0
    sol = run(sample / "project.toml")  # within the (loose) tolerance: solved
    assert np.isfinite([p["E"] for p in sol.points]).all()


# -- 2. blunder detection that knows its limits ------------------------------------------------


def _blunder(sample: Path, n_rays: int, comp: str, shift: float, which: float = 0.5) -> tuple[str, str]:
    rows = read_rows(sample / "image_points.csv")
    counts = Counter(r["point"] for r in rows)
    control = {r["point"] for r in read_rows(sample / "control.csv")}
    cand = [i for i, r in enumerate(rows) if counts[r["point"]] == n_rays and r["point"] not in control]
    i = cand[int(len(cand) * which)]
    rows[i][comp] = str(float(rows[i][comp]) + shift)
    write_rows(sample / "image_points.csv", rows)
    return rows[i]["photo"], rows[i]["point"]


def _bundle(sample: Path, **overrides):
    return run(sample / "project.toml", method="bundle", overrides={"reject_blunders": True, **overrides})


def test_an_x_blunder_on_a_three_ray_point_is_reported_not_separable(sample):
    """x of three rays has one redundant parallax: the blunder cannot be located, so the point's
    observations are rejected together (none of them silently), and that is said by name."""
    photo, point = _blunder(sample, 3, "x", 1.0)  # 1 mm on the film
    sol = _bundle(sample)
    rej = sol.report["bundle"]["rejections"]
    mine = [e for e in rej if e["point"] == point]
    assert len(mine) == 3 and all(e["separable"] is False for e in mine)
    assert any(e["photo"] == photo and e["largest"] for e in mine)
    assert all(e["point"] == point for e in rej)  # nothing else was touched
    note = [w for w in sol.warnings if f"point {point}: the largest normalised residual" in w]
    assert note and "is not separable from" in note[0] and "rejected together" in note[0]
    assert point not in {p["point"] for p in sol.points if math.isfinite(p["E"])}  # not left 6–8 m off
    # and on stderr, by the CLI
    code, err = cli("run", sample / "project.toml", "--method", "bundle", "--out", sample / "out")
    assert code == 0  # the project does not ask for rejection: the blunder is flagged, not removed
    edit(sample / "project.toml", "[weights]", "[adjustment]\nreject_blunders = true\n\n[weights]")
    code, err = cli("run", sample / "project.toml", "--method", "bundle", "--out", sample / "out")
    assert code == 0 and f"point {point}: the largest normalised residual (photo {photo}, point {point}, x" in err
    report = json.loads((sample / "out" / "report.json").read_text())
    assert {e["photo"] for e in report["bundle"]["rejections"]} >= {photo}


def test_a_y_blunder_on_a_three_ray_point_is_located_and_rejected_alone(sample):
    photo, point = _blunder(sample, 3, "y", 1.0)
    sol = _bundle(sample)
    rej = sol.report["bundle"]["rejections"]
    assert [(e["photo"], e["point"], e["component"], e["separable"]) for e in rej] == [(photo, point, "y", True)]
    assert any(f"rejected as a blunder: photo {photo}, point {point}, y (w = " in w for w in sol.warnings)
    truth = {r["point"]: np.array([float(r[c]) for c in "ENH"]) for r in read_rows(SAMPLE / "truth_points.csv")}
    p = next(p for p in sol.points if p["point"] == point)
    assert np.linalg.norm(np.array([p["E"], p["N"], p["H"]]) - truth[point]) < 0.3


def test_correlations_of_the_w_tests_are_those_of_the_residuals(sample):
    """Q_vv's diagonal from snooping.point_tests is the redundancy number of the solver, and the
    correlation matrix is symmetric with unit diagonal (checked on every point it was computed for)."""
    seen = []
    real = snooping.point_tests

    def spy(model, tests, j):
        pt = real(model, tests, j)
        seen.append((pt, model, tests))
        return pt

    _blunder(sample, 3, "y", 1.0)
    snooping.point_tests = spy
    try:
        _bundle(sample)
    finally:
        snooping.point_tests = real
    assert seen
    for pt, model, tests in seen:
        np.testing.assert_allclose(pt.rho, pt.rho.T, atol=1e-9)
        np.testing.assert_allclose(np.diag(pt.rho), 1.0, atol=1e-12)
        assert (np.abs(pt.rho) <= 1 + 1e-9).all()
        w = np.array([tests.image.w[k, c] if kind == "image" else tests.control.w[k, c] for kind, k, c in pt.labels])
        np.testing.assert_array_equal(w, pt.w)


def test_robust_reweighting_finds_what_data_snooping_finds(sample):
    """Two separable blunders: Huber re-weighting and data snooping reject the same observations and
    give the same points."""
    moved = {_blunder(sample, 3, "y", 0.5, 0.3), _blunder(sample, 3, "y", -0.8, 0.7)}
    snoop = _bundle(sample)
    robust = _bundle(sample, reject_blunders=False, robust=True)
    got_s = {(e["photo"], e["point"]) for e in snoop.report["bundle"]["rejections"]}
    got_r = {(e["photo"], e["point"]) for e in robust.report["bundle"]["rejections"]}
    assert got_s == moved and got_r == moved
    assert all(e.get("method") == "robust" for e in robust.report["bundle"]["rejections"])
    assert robust.report["bundle"]["snooping"]["robust"]["rejected"] == 2
    a = {p["point"]: (p["E"], p["N"], p["H"]) for p in snoop.points}
    b = {p["point"]: (p["E"], p["N"], p["H"]) for p in robust.points}
    np.testing.assert_allclose([b[k] for k in a], [a[k] for k in a], atol=1e-6)


def test_the_critical_value_follows_the_number_of_tests():
    for n in (1, 600, 60_000):
        lev = snooping.level(n, 0.001, 0.05)
        assert (1 - lev.alpha_test) ** n == pytest.approx(0.95, rel=1e-9)  # Šidák
        assert lev.expected_false_alarms == pytest.approx(-n * math.expm1(math.log(0.95) / n), rel=1e-9)
    assert snooping.level(1, 0.001, 0.05).critical_w == pytest.approx(1.95996, abs=1e-4)
    assert snooping.level(60_000, 0.001, 0.05).critical_w == pytest.approx(4.92, abs=0.01)
    assert snooping.level(60_000, 0.001).critical_w == pytest.approx(3.2905, abs=1e-4)  # test-wise as given


def test_a_clean_block_reads_clean(sample):
    sol = run(sample / "project.toml", method="bundle")
    b = sol.report["bundle"]
    s = b["snooping"]
    assert s["alpha_block"] == 0.05 and s["n_tests"] > 500
    assert s["critical_w"] == b["critical_w"] == pytest.approx(snooping.level(s["n_tests"], 0.001, 0.05).critical_w)
    w = np.array([max(abs(r["w_x"]), abs(r["w_y"])) for r in sol.image_residuals])
    assert b["blunders"] == [] and np.nanmax(w) < b["critical_w"]
    # at the old test-wise 0.001 chance alone would flag n·0.001 of them; the report says what it expects
    assert s["expected_false_alarms"] == pytest.approx(0.0513, abs=1e-3)


# -- 3. no traceback from any table or any camera ------------------------------------------------


def test_a_stray_quote_in_a_large_table_names_file_and_line(sample):
    lines = (sample / "image_points.csv").read_text().splitlines()
    lines[9] = lines[9].replace(",", ',"', 1)
    pad = [f"{lines[-1].split(',')[0]},pad{k},1.0,2.0" for k in range(12000)]  # > 200 kB
    (sample / "image_points.csv").write_text("\n".join(lines + pad) + "\n")
    assert (sample / "image_points.csv").stat().st_size > 200_000
    code, err = cli("run", sample / "project.toml", "--out", sample / "out")
    assert code == 2 and "Traceback" not in err
    assert "image_points.csv, line 10: a quoted cell runs over lines 10–" in err


def test_a_cell_over_the_field_limit_names_file_and_line(sample, monkeypatch):
    import csv as csvmod

    from aerotri_core.project import tables

    old = csvmod.field_size_limit()
    monkeypatch.setattr(tables, "FIELD_LIMIT", 1000)
    csvmod.field_size_limit(1000)
    try:
        lines = (sample / "control.csv").read_text().splitlines()
        lines[3] = lines[3].split(",")[0] + "," + "1" * 2000 + ",1,1,XYZ"
        (sample / "control.csv").write_text("\n".join(lines) + "\n")
        with pytest.raises(InputError, match=r"control.csv, line 4: cannot be read as CSV: a cell longer than 1000"):
            read_project(sample / "project.toml")
    finally:
        csvmod.field_size_limit(old)


@pytest.mark.parametrize("change, parameter", [
    (("focal_length_mm = 152.847", "focal_length_mm = 0.152847"), "focal_length_mm = 0.152847 is too small"),
    (("radial_distortion_radius_mm", "radial_distortion_k = [0.0, 1e-3]\nx_radial_distortion_radius_mm"),
     "radial_distortion_k = [0.0, 0.001] gives a distortion of"),
])
def test_a_camera_that_makes_the_refinement_blow_up_is_named(sample, change, parameter):
    toml = sample / "project.toml"
    edit(toml, *change)
    if "x_radial" in toml.read_text():  # drop the table the coefficients replace
        toml.write_text("\n".join(ln for ln in toml.read_text().splitlines()
                                  if not ln.startswith(("x_radial", "radial_distortion_um"))) + "\n")
    for command in (("run", toml, "--out", sample / "out"), ("validate", toml)):
        code, err = cli(*command)
        assert code == 2 and "Traceback" not in err and "Warning" not in err, err
        assert "image_points.csv, line" in err and "the refinement gives no finite photo coordinate" in err
        assert f"camera 'camera' {parameter}" in err


# -- 4. typos in the project file ------------------------------------------------------------------


@pytest.mark.parametrize("old, new, message", [
    ("image_um = 3.0", "imge_um = 3.0", "unknown key in [weights]: 'imge_um'; did you mean 'image_um'?"),
    ("[weights]", "[adjustmnet]\nreject_blunders = true\n\n[weights]",
     "unknown section '[adjustmnet]'; did you mean '[adjustment]'?"),
    ("[weights]", "[adjustment]\nreject_blunder = true\n\n[weights]", "did you mean 'reject_blunders'?"),
    ("focal_length_mm", "focal_lenght_mm = 1\nfocal_length_mm", "in [camera]: 'focal_lenght_mm'; did you mean "
                                                               "'focal_length_mm'?"),
    ("flying_height_m", "flight_height_m = 1\nflying_height_m", "did you mean 'flying_height_m'?"),
])
def test_unknown_keys_and_sections_name_the_nearest_known_one(sample, old, new, message):
    edit(sample / "project.toml", old, new)
    code, err = cli("validate", sample / "project.toml")
    assert code == 2 and message in err, err


# -- 5. signals ---------------------------------------------------------------------------------


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_a_signal_during_writing_removes_the_staging_folder(sample, monkeypatch, sig, code):
    from aerotri_core.report import html

    def killed(*args, **kwargs):
        os.kill(os.getpid(), sig)

    monkeypatch.setattr(html, "write_html", killed)
    out = sample / "out"
    before = signal.getsignal(sig)
    got, err = cli("run", sample / "project.toml", "--out", out)
    assert got == code and f"terminated by {signal.Signals(sig).name}" in err
    assert list(out.iterdir()) == []  # no staging folder, no half-written outputs
    assert signal.getsignal(sig) == before  # the caller's handler is back


def test_sigterm_to_a_real_run_exits_143(sample):
    """The command as a process: SIGTERM while it solves gives exit 143 and leaves --out clean."""
    out = sample / "out"
    code = ("import os, signal, sys\n"
            "import aerotri_core.imaging.refine as r\n"
            "orig = r.refine\n"
            "def slow(p):\n"
            "    out = orig(p)\n"
            "    os.kill(os.getpid(), signal.SIGTERM)\n"
            "    return out\n"
            "import aerotri_core.pipeline as pl\n"
            "pl.refine = slow\n"
            "from aerotri_core.cli import main\n"
            f"sys.exit(main(['run', {str(sample / 'project.toml')!r}, '--out', {str(out)!r}]))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert r.returncode == 143 and "terminated by SIGTERM" in r.stderr and "Traceback" not in r.stderr
    assert not out.exists() or list(out.iterdir()) == []


def test_stale_staging_folders_are_removed_on_the_next_run(sample):
    out = sample / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    host = atomic._owner().rsplit("-", 1)[0]
    stale = out / f".aerotri-staging-{host}-{dead.pid}-abc123"
    live = out / f".aerotri-staging-{host}-{os.getppid()}-def456"
    other = out / f".aerotri-staging-otherhost-{dead.pid}-ghi789"
    for d in (stale, live, other):
        d.mkdir()
        (d / "points.csv").write_text("half\n")
    code, _ = cli("run", sample / "project.toml", "--out", out, "--quiet")
    assert code == 0
    assert not stale.exists() and live.exists() and other.exists()
    assert (out / "report.json").exists()


# -- 6. ids, rows, strips, exports, imports ------------------------------------------------------


def test_a_nul_byte_in_an_id_names_file_and_line(sample):
    text = (sample / "control.csv").read_text().splitlines()
    text[2] = text[2].replace(",", "\x00,", 1)
    (sample / "control.csv").write_text("\n".join(text) + "\n")
    code, err = cli("validate", sample / "project.toml")
    assert code == 2 and "control.csv, line 3: column 'point': the id '5\\x00' contains the control character " \
                          "U+0000" in err


def test_a_coordinate_of_1e30_names_its_row(sample):
    rows = read_rows(sample / "control.csv")
    rows[2]["N"] = "1e30"
    write_rows(sample / "control.csv", rows)
    code, err = cli("run", sample / "project.toml", "--out", sample / "out")
    assert code == 2 and f"control.csv, line 4: N of control point '{rows[2]['point']}' is 1e30, out of range" in err


def test_a_flying_height_below_the_ground_names_its_strip(sample):
    edit(sample / "project.toml", "ground_height_m = 220.0", "ground_height_m = 2200.0")
    code, err = cli("validate", sample / "project.toml")
    assert code == 2 and "strip 'strip': flying_height_m = 1748.47 m is not above ground_height_m = 2200 m" in err


def test_an_export_from_a_cut_photos_table_is_refused(sample, tmp_path):
    out = sample / "out"
    assert cli("run", sample / "project.toml", "--out", out, "--quiet")[0] == 0
    lines = (out / "photos.csv").read_text().splitlines()
    (out / "photos.csv").write_text("\n".join(lines[:7]) + "\n")  # cut at a row boundary
    code, err = cli("export", "odm-geo", out, "--out", tmp_path / "exp")
    assert code == 2 and "photos.csv: 6 photos but report.json records 11" in err
    assert not (tmp_path / "exp").exists() or not any((tmp_path / "exp").iterdir())


def test_a_bad_sigma_suffix_is_not_reported_as_a_missing_file(tmp_path):
    from aerotri_core.formats.base import ImagePointsFile
    from aerotri_core.formats.dbat import split_file_sigma

    f = tmp_path / "points.txt"
    f.write_text("1 1 1 1\n")
    with pytest.raises(InputError, match=r"the sigma after ':' must be a positive number of pixels, got 'abc'"):
        split_file_sigma(f"{f}:abc")
    assert split_file_sigma(f"{f}:0.5") == ImagePointsFile(f, 0.5)
    assert split_file_sigma(str(f)).path == f


# -- 7. the first model is a textbook dependent relative orientation ---------------------------


def test_first_model_of_a_pair_flown_along_x_is_a_dependent_relative_orientation():
    rng = np.random.default_rng(7)
    f = 152.0
    # two photos 900 m apart along ground x (photo x), 1500 m above a rolling ground; small tilts
    c = np.array([[0.0, 0.0, 1500.0], [900.0, 12.0, 1508.0]])
    ang = np.radians([[1.2, -0.8, 3.0], [-0.9, 1.1, 1.5]])
    a = rotation.matrix(*ang.T)
    ground = np.column_stack([rng.uniform(100, 800, 40), rng.uniform(-600, 600, 40), rng.uniform(0, 80, 40)])
    obs = []
    for k, name in enumerate(("L", "R")):
        q = (ground - c[k]) @ a[k].T
        xy = -f * q[:, :2] / q[:, 2:3]
        obs.append(cantilever.PhotoObs(name, f, np.array([f"p{i:02d}" for i in range(40)]), xy))
    strip = cantilever.assemble("S", obs, 1500.0)
    np.testing.assert_allclose(rotation.angles(strip.rotations[0]), 0.0, atol=1e-15)  # ω = φ = κ = 0
    # the dependent relative orientation, independently: the right camera in the left camera's axes
    a_rel = a[1] @ a[0].T
    base = a[0] @ (c[1] - c[0])
    model = strip.models[0]
    np.testing.assert_allclose(model.ro.angles_rad, rotation.angles(a_rel), atol=1e-9)
    np.testing.assert_allclose(model.ro.b, base / base[0], atol=1e-9)


def test_the_strip_kappa_is_the_multiple_of_90_degrees_nearest_the_flight():
    for flight_deg, want in ((3.0, 0.0), (-44.0, 0.0), (46.0, 90.0), (-91.0, -90.0), (179.0, 180.0)):
        assert math.degrees(cantilever.strip_kappa(math.radians(flight_deg))) == pytest.approx(want)

