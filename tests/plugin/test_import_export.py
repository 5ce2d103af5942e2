"""Issue 9 in QGIS: importing OpenDroneMap / DBAT files through the dialog's import form, and
saving the result layers to one GeoPackage. The packaged plugin is driven as a user would."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import tomllib
from plugin_helpers import (
    LAYER_NAMES,
    REPO,
    approx_rows,
    click_run,
    core_env,
    group_layers,
    layer_rows,
    open_dialog,
    project_name,
    read_csv,
)
from qgis.core import Qgis, QgsCoordinateReferenceSystem, QgsProject, QgsVectorLayer
from qgis.PyQt.QtCore import Qt
from test_dialog import clear_messages, messages

DBAT = next((p for p in (REPO.parent / "shared" / "data" / "dbat-sxb", Path("/work/shared/data/dbat-sxb"))
             if p.exists()), REPO.parent / "shared" / "data" / "dbat-sxb")
SXB_HAND = REPO / "tests" / "data" / "sxb" / "project.toml"
SXB_CAMERA = dict(focal=123.9392, pixel=0.006, size=(8858, 12996), pp=(26.577, 38.811), corner=True)
SXB_CLI = ["--focal-mm", "123.9392", "--pixel-size-mm", "0.006", "--image-size-px", "8858", "12996",
           "--principal-point-corner-mm", "26.577", "38.811"]
GPKG_LAYERS = {"ground points": "points", "camera stations": "photos", "residual vectors": "residual_vectors",
               "photo footprints": "footprints", "relative orientation (models)": "models",
               "image residuals": "image_residuals"}


# ---------------------------------------------------------------------------------------
# helpers


def plugin_module(name: str):
    """A module of the packaged plugin (``aerotri.<name>``, from build/). Imported through
    ``__import__``, which qgis.utils wraps to track the plugin's modules (so unloading the
    plugin removes it again; ``importlib.import_module`` would bypass that)."""
    package, _, leaf = f"aerotri.{name}".rpartition(".")
    module = getattr(__import__(package, fromlist=[leaf]), leaf)
    assert module.__file__.startswith(str(REPO / "build")), module.__file__
    return module


def cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    """``python -m aerotri_core ARGS`` with the source tree's core."""
    return subprocess.run([sys.executable, "-m", "aerotri_core", *args], cwd=cwd, env=core_env(),
                          capture_output=True, text=True, timeout=600)


def core_import_message(argv: list[str]) -> str:
    """The core's own message for a bad import (source-tree core, in a subprocess)."""
    code = ("import sys\nfrom aerotri_core import AerotriError\n"
            "from aerotri_core.cli.import_ import request_from_argv\nfrom aerotri_core.formats import import_project\n"
            "try:\n    import_project(request_from_argv(sys.argv[1:]))\nexcept AerotriError as e:\n"
            "    print(e, end='')\n")
    proc = subprocess.run([sys.executable, "-c", code, *argv], cwd=REPO, env=core_env(), capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout, proc.stderr
    return proc.stdout


def gpkg_sublayers(path: Path) -> list[str]:
    layer = QgsVectorLayer(str(path), "all", "ogr")
    return [entry.split("!!::!!")[1] for entry in layer.dataProvider().subLayers()]


def files_of(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def open_form(plugin):
    dialog = open_dialog(plugin)
    dialog.import_button.click()
    form = dialog.import_form
    assert form is not None and form.isVisible()
    return dialog, form


def fill_camera(form, focal: float, pixel: float, size: tuple[int, int], pp: tuple[float, float],
                corner: bool) -> None:
    form.focal.setValue(focal)
    form.pixel_size.setValue(pixel)
    form.width_px.setValue(size[0])
    form.height_px.setValue(size[1])
    form.pp_origin.setCurrentIndex(form.pp_origin.findData(corner))
    form.ppx.setValue(pp[0])
    form.ppy.setValue(pp[1])


def fill_sxb(form, out: Path) -> None:
    form.set_format("dbat")
    form.dbat_control.setFilePath(str(DBAT / "sxb-control.txt"))
    form.image_point_files.add_file(str(DBAT / "markpts.txt"), 0.5)
    form.image_point_files.add_file(str(DBAT / "smartpts.txt"), 1.0)
    form.check.setText("351,410")
    fill_camera(form, **SXB_CAMERA)
    form.out_dir.setFilePath(str(out))


@pytest.fixture(scope="module")
def sxb_cli_points(tmp_path_factory) -> dict[str, dict]:
    """points.csv of ``python -m aerotri_core run tests/data/sxb/project.toml --method bundle``."""
    if not SXB_HAND.is_file():
        pytest.skip("tests/data/sxb/project.toml is not there")
    out = tmp_path_factory.mktemp("sxb_cli") / "out"
    proc = cli("run", str(SXB_HAND), "--out", str(out), "--quiet", "--method", "bundle")
    assert proc.returncode == 0, proc.stderr
    return {row["point"]: row for row in read_csv(out / "points.csv")}


@pytest.fixture()
def odm_block(plugin, tmp_path) -> dict:
    """A simulated digital block (2 strips of 4 photos, no noise, refraction in the images, as
    OpenDroneMap projects assume) as OpenDroneMap files: gcp_list.txt (every point a GCP, UTM 16N,
    OpenSfM pixel origin) and geo.txt (camera positions in WGS84)."""
    from aerotri.aerotri_core.simulation.simulate import SimOptions, simulate
    from pyproj import Transformer

    sim = simulate(SimOptions(camera="digital", n_photos=4, n_strips=2, distortion=False, refraction=True,
                              noise_um=0.0, lon_deg=-85.0, seed=3), tmp_path / "sim")
    truth = {r["point"]: r for r in read_csv(sim.truth_points_path)}
    lines = [sim.crs]  # EPSG:32616
    for r in read_csv(sim.image_points_path):
        t = truth[r["point"]]
        lines.append(f"{t['E']} {t['N']} {t['H']} {float(r['x']) - 0.5!r} {float(r['y']) - 0.5!r} "
                     f"IMG_{r['photo']}.JPG P{r['point']}")
    gcp = tmp_path / "gcp_list.txt"
    gcp.write_text("\n".join(lines) + "\n", encoding="utf-8")
    to_wgs84 = Transformer.from_crs(sim.crs, "EPSG:4326", always_xy=True)
    geo_lines = ["EPSG:4326"]
    for r in read_csv(sim.truth_photos_path):
        lon, lat = to_wgs84.transform(float(r["E"]), float(r["N"]))
        geo_lines.append(f"IMG_{r['photo']}.JPG {lon!r} {lat!r} {float(r['H'])!r} 0 0 0 0.05 0.1")
    geo = tmp_path / "geo.txt"
    geo.write_text("\n".join(geo_lines) + "\n", encoding="utf-8")
    with open(sim.project_path, "rb") as fh:
        camera = tomllib.load(fh)["camera"]
    return {"gcp": gcp, "geo": geo, "sim": sim, "truth": truth, "camera": camera,
            "check": "P" + read_csv(sim.image_points_path)[0]["point"]}


# ---------------------------------------------------------------------------------------
# the request the plugin hands the importers is the command line's


def test_import_options_are_the_parsers(plugin, tmp_path):
    importing = plugin_module("gui.importing")
    request_from_argv = plugin_module("aerotri_core.cli.import_").request_from_argv
    camera = importing.CameraFields(123.9392, 0.006, (8858, 12996), (26.577, 38.811), from_corner=True)
    cases = [
        (importing.ImportRequest("dbat", "c.txt", "out", camera, image_points=[("m.txt", 0.5), ("s.txt", 1.0)],
                                 check="351,410"),
         ["dbat", "c.txt", "--image-points", "m.txt:0.5", "--image-points", "s.txt:1.0", "--check", "351,410",
          *SXB_CLI, "--out", "out"]),
        (importing.ImportRequest("odm", "g.txt", "out",
                                 importing.CameraFields(152.847, 0.006, (100, 80), (0.012, -0.008)),
                                 geo_path="geo.txt", crs="EPSG:32617", image_sigma_px=1.0, force=True),
         ["odm", "g.txt", "--geo", "geo.txt", "--focal-mm", "152.847", "--pixel-size-mm", "0.006",
          "--image-size-px", "100", "80", "--principal-point-mm", "0.012", "-0.008", "--crs", "EPSG:32617",
          "--image-sigma-px", "1.0", "--force", "--out", "out"]),
        (importing.ImportRequest("gcpcsv", "gcps.csv", "out", input_crs="EPSG:4326", crs="LOCAL"),
         ["gcpcsv", "gcps.csv", "--input-crs", "EPSG:4326", "--crs", "LOCAL", "--out", "out"]),
    ]
    for request, argv in cases:
        assert importing.core_request(request) == request_from_argv(argv), argv


# ---------------------------------------------------------------------------------------
# DBAT: the Strasbourg block from DBAT's own files


def test_import_sxb_from_dbat_files_then_run_bundle(plugin, iface, qtbot, tmp_path, sxb_cli_points, screenshots):
    if not DBAT.exists():
        pytest.skip(f"{DBAT} (DBAT's Strasbourg files) is not on this machine")
    clear_messages(iface)
    dialog, form = open_form(plugin)
    out = tmp_path / "sxb"
    fill_sxb(form, out)
    form.resize(760, 700)
    qtbot.wait(50)
    assert form.grab().save(str(screenshots / "dialog_import.png"))

    qtbot.mouseClick(form.import_button, Qt.LeftButton)
    assert form.last_error is None, form.last_error
    assert not form.isVisible()  # the form closes on success
    assert not messages(iface, Qgis.Critical)
    success = messages(iface, Qgis.Success)
    assert len(success) == 1 and str(out) in success[0], success
    assert dialog.mode_open.isChecked()
    assert dialog.project_file.filePath() == str(out / "project.toml")

    # the same bytes as the command line's import
    cli_out = tmp_path / "sxb_cli_import"
    proc = cli("import", "dbat", str(DBAT / "sxb-control.txt"), "--image-points", f"{DBAT / 'markpts.txt'}:0.5",
               "--image-points", f"{DBAT / 'smartpts.txt'}:1.0", "--check", "351,410", *SXB_CLI, "--out",
               str(cli_out))
    assert proc.returncode == 0, proc.stderr
    assert files_of(out) == files_of(cli_out)
    assert set(files_of(out)) == {"project.toml", "image_points.csv", "control.csv"}

    # ready to Run: bundle, the same points as the project converted by hand, run by the CLI
    dialog.method.setCurrentIndex(dialog.method.findData("bundle"))
    dialog.output_dir.setFilePath(str(tmp_path / "result"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    layers = group_layers(project_name(out / "project.toml"))
    assert list(layers) == LAYER_NAMES
    points = layers["ground points"]
    # no CRS in QGIS, the engineering CRS in the file (plugin qgis_io.results.unreference)
    assert not points.crs().isValid()
    assert QgsVectorLayer(points.source(), "file", "ogr").crs().description() == "aerotri LOCAL"
    rows = layer_rows(points, "point")
    approx_rows(rows, sxb_cli_points, tol=1e-6)
    assert {pid for pid, r in rows.items() if r["type"] == "CHECK"} == {"351", "410"}


# ---------------------------------------------------------------------------------------
# OpenDroneMap: gcp_list.txt and geo.txt of a simulated block


def test_import_odm_gcp_list_then_run(plugin, iface, qtbot, tmp_path, odm_block):
    clear_messages(iface)
    dialog, form = open_form(plugin)
    cam = odm_block["camera"]
    out = tmp_path / "odm"
    form.set_format("odm")
    assert not form.camera.isHidden()
    form.gcp_list.setFilePath(str(odm_block["gcp"]))
    form.geo_txt.setFilePath(str(odm_block["geo"]))
    form.check.setText(odm_block["check"])
    fill_camera(form, cam["focal_length_mm"], cam["pixel_size_mm"], tuple(cam["image_size_px"]),
                tuple(cam["principal_point_mm"]), corner=False)
    form.out_dir.setFilePath(str(out))
    qtbot.mouseClick(form.import_button, Qt.LeftButton)
    assert form.last_error is None, form.last_error
    assert dialog.project_file.filePath() == str(out / "project.toml")
    assert any(str(out) in m for m in messages(iface, Qgis.Success))

    cli_out = tmp_path / "odm_cli"
    proc = cli("import", "odm", str(odm_block["gcp"]), "--geo", str(odm_block["geo"]), "--check", odm_block["check"],
               "--focal-mm", repr(cam["focal_length_mm"]), "--pixel-size-mm", repr(cam["pixel_size_mm"]),
               "--image-size-px", *map(str, cam["image_size_px"]), "--principal-point-mm",
               *map(repr, cam["principal_point_mm"]), "--out", str(cli_out))
    assert proc.returncode == 0, proc.stderr
    assert files_of(out) == files_of(cli_out)
    with open(out / "project.toml", "rb") as fh:
        assert tomllib.load(fh)["project"]["crs"] == "EPSG:32616"
    control = {r["point"]: r for r in read_csv(out / "control.csv")}
    for pid, r in control.items():
        t = odm_block["truth"][pid[1:]]
        assert [float(r[c]) for c in "ENH"] == [float(t[c]) for c in "ENH"]
        assert r["type"] == ("CHECK" if pid == odm_block["check"] else "XYZ")

    dialog.method.setCurrentIndex(0)  # as in the project: bundle
    dialog.output_dir.setFilePath(str(tmp_path / "result"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    layers = group_layers(project_name(out / "project.toml"))
    photos = layer_rows(layers["camera stations"], "photo")
    truth = {f"IMG_{r['photo']}.JPG": r for r in read_csv(odm_block["sim"].truth_photos_path)}
    assert set(photos) == set(truth)
    for name, row in photos.items():
        assert [row[c] for c in "ENH"] == pytest.approx([float(truth[name][c]) for c in "ENH"], abs=1e-4)
    assert layers["ground points"].crs().authid() == "EPSG:32616"


# ---------------------------------------------------------------------------------------
# bad input: the core's message in QGIS's message bar, nothing written


def _bad_gcp_list(tmp: Path) -> Path:
    path = tmp / "gcp_list.txt"
    path.write_text("EPSG:32616\n544256.7 5320919.9 5 3044 2622 IMG_1.jpg G1\n1 2 x 4 5 IMG_2.jpg G2\n",
                    encoding="utf-8")
    return path


@pytest.mark.parametrize("kind", ["bad_cell", "unknown_check", "missing_file", "exists"])
def test_bad_import_shows_the_core_message_and_writes_nothing(plugin, iface, qtbot, tmp_path, kind):
    clear_messages(iface)
    dialog, form = open_form(plugin)
    before = dialog.project_file.filePath()
    out = tmp_path / "out"
    form.out_dir.setFilePath(str(out))
    camera = ["--focal-mm", "152.0", "--pixel-size-mm", "0.006", "--image-size-px", "8858", "12996",
              "--principal-point-mm", "0.0", "0.0"]
    fill_camera(form, 152.0, 0.006, (8858, 12996), (0.0, 0.0), corner=False)
    form.set_format("odm")
    if kind == "bad_cell":
        gcp = _bad_gcp_list(tmp_path)
        argv = ["odm", str(gcp), *camera, "--image-sigma-px", "1.0", "--out", str(out)]
    elif kind == "missing_file":
        gcp = tmp_path / "nowhere" / "gcp_list.txt"
        argv = ["odm", str(gcp), *camera, "--image-sigma-px", "1.0", "--out", str(out)]
    else:
        if not DBAT.exists():
            pytest.skip(f"{DBAT} is not on this machine")
        fill_sxb(form, out)
        form.check.setText("351,999" if kind == "unknown_check" else "351,410")
        argv = ["dbat", str(DBAT / "sxb-control.txt"), "--image-points", f"{DBAT / 'markpts.txt'}:0.5",
                "--image-points", f"{DBAT / 'smartpts.txt'}:1.0", "--check", form.check.text(), *SXB_CLI,
                "--out", str(out)]
    if kind in ("bad_cell", "missing_file"):
        form.gcp_list.setFilePath(str(gcp))
    if kind == "exists":
        out.mkdir()
        (out / "project.toml").write_text("# mine\n", encoding="utf-8")
    want = core_import_message(argv)
    before_files = files_of(out) if out.exists() else None

    qtbot.mouseClick(form.import_button, Qt.LeftButton)
    assert messages(iface, Qgis.Critical) == [f"aerotri:{want}"]
    assert form.last_error == want
    assert not messages(iface, Qgis.Success)
    if before_files is None:
        assert not out.exists()
    else:
        assert files_of(out) == before_files  # the existing project is untouched
    assert form.isVisible()  # still open, to correct the input
    assert dialog.project_file.filePath() == before


def test_unexpected_error_in_an_import_does_not_escape(plugin, iface, qtbot, tmp_path, monkeypatch):
    clear_messages(iface)
    _dialog, form = open_form(plugin)
    form.set_format("odm")
    form.gcp_list.setFilePath(str(_bad_gcp_list(tmp_path)))
    form.out_dir.setFilePath(str(tmp_path / "out"))

    def broken(_request):
        raise RuntimeError("boom")

    monkeypatch.setattr(sys.modules["aerotri.gui.import_form"], "run_import", broken)
    qtbot.mouseClick(form.import_button, Qt.LeftButton)  # returns: nothing escaped into Qt
    assert messages(iface, Qgis.Critical) == ["aerotri:unexpected error in aerotri: RuntimeError: boom"]
    assert form.isVisible() and not (tmp_path / "out").exists()


def test_incomplete_form_warns_in_the_form(plugin, iface, qtbot):
    clear_messages(iface)
    _dialog, form = open_form(plugin)
    form.set_format("gcpcsv")
    assert form.camera.isHidden()
    form.gcp_csv.setFilePath("")
    assert form.do_import() is None
    assert not messages(iface, Qgis.Critical)
    form.set_format("dbat")
    form.dbat_control.setFilePath("/tmp/control.txt")
    form.out_dir.setFilePath("/tmp/somewhere")
    while form.image_point_files.table.rowCount():
        form.image_point_files.table.removeRow(0)
    with pytest.raises(sys.modules["aerotri.gui.import_form"].FormError, match="image points"):
        form.request()


# ---------------------------------------------------------------------------------------
# the result layers to one GeoPackage


def test_save_layers_to_geopackage(plugin, iface, qtbot, sample_project, tmp_path, monkeypatch):
    clear_messages(iface)
    dialog = open_dialog(plugin)
    dialog.project_file.setFilePath(str(sample_project))
    dialog.output_dir.setFilePath(str(tmp_path / "out"))
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    assert dialog.gpkg_button.isEnabled()
    group = group_layers(project_name(sample_project))
    originals = {name: (layer.featureCount(), layer.isSpatial(),
                        layer_rows(layer, {"points": "point", "photos": "photo"}[table])
                        if table in ("points", "photos") else None)
                 for name, layer in group.items() for table in [GPKG_LAYERS[name]]}

    gpkg = tmp_path / "saved" / "result.gpkg"
    asked = []
    monkeypatch.setattr(sys.modules["aerotri.gui.dialog"].QFileDialog, "getSaveFileName",
                        lambda *args: asked.append(args) or (str(gpkg.with_suffix("")), "GeoPackage (*.gpkg)"))
    clear_messages(iface)
    qtbot.mouseClick(dialog.gpkg_button, Qt.LeftButton)
    assert len(asked) == 1
    assert not messages(iface, Qgis.Critical)
    success = messages(iface, Qgis.Success)
    assert len(success) == 1 and str(gpkg) in success[0]
    assert gpkg.is_file()
    assert sorted(p.name for p in gpkg.parent.iterdir()) == ["result.gpkg"]  # no staging left

    assert sorted(gpkg_sublayers(gpkg)) == sorted(GPKG_LAYERS.values())  # QGIS lists no layer_styles
    import sqlite3

    with sqlite3.connect(gpkg) as con:  # the styles are each layer's default in layer_styles
        styled = {row[0] for row in con.execute("SELECT f_table_name FROM layer_styles WHERE useAsDefault")}
    assert styled == {"points", "photos", "residual_vectors", "footprints"}
    swapped = group_layers(project_name(sample_project))  # the group now reads the saved file
    assert list(swapped) == list(group)
    assert all(layer.source().startswith(str(gpkg)) for layer in swapped.values())
    for name, table in GPKG_LAYERS.items():
        count, spatial, want = originals[name]
        saved = QgsVectorLayer(f"{gpkg}|layername={table}", table, "ogr")
        assert saved.isValid(), table
        assert saved.featureCount() == count > 0, table
        assert saved.isSpatial() == spatial
        key = {"points": "point", "photos": "photo"}.get(table)
        if key is None:
            continue
        assert saved.crs().authid() == "EPSG:32616"
        got = layer_rows(saved, key)
        assert got.keys() == want.keys()
        for pid, row in want.items():
            assert got[pid]["_xyz"] == pytest.approx(row["_xyz"], abs=1e-9), (table, pid)
            for col, value in row.items():
                if col != "_xyz" and isinstance(value, float):
                    assert got[pid][col] == pytest.approx(value, abs=1e-12, nan_ok=True), (table, pid, col)

    # a second save replaces the file (the group's layers read it meanwhile); the layers stay six
    assert dialog.save_layers_to_gpkg(str(gpkg)) is True
    assert len(gpkg_sublayers(gpkg)) == 6


def test_save_to_geopackage_failure_goes_to_the_message_bar(plugin, iface, qtbot, sample_project, tmp_path):
    dialog = open_dialog(plugin)
    assert not dialog.gpkg_button.isEnabled()  # nothing to save before a run
    dialog.project_file.setFilePath(str(sample_project))
    dialog.output_dir.setFilePath("")
    assert click_run(dialog, qtbot) is True, dialog.controller.last_error
    clear_messages(iface)
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder", encoding="utf-8")
    assert dialog.save_layers_to_gpkg(str(blocker / "result.gpkg")) is False
    critical = messages(iface, Qgis.Critical)
    assert len(critical) == 1 and "cannot be written" in critical[0], critical
    assert not messages(iface, Qgis.Success)
    # the group removed by the user: said so, nothing written
    clear_messages(iface)
    root = QgsProject.instance().layerTreeRoot()
    root.removeChildNode(root.findGroup(project_name(sample_project)))
    assert dialog.save_layers_to_gpkg(str(tmp_path / "x.gpkg")) is False
    assert any("no longer in the project" in m for m in messages(iface, Qgis.Critical))
    assert not (tmp_path / "x.gpkg").exists()


def test_local_crs_survives_the_geopackage(plugin, tmp_path):
    """A LOCAL result keeps its engineering CRS in the GeoPackage (not an "undefined" SRS)."""
    gpkg_module, layers_module = plugin_module("qgis_io.gpkg"), plugin_module("qgis_io.layers")
    crs = layers_module.solution_crs("LOCAL")
    layer = layers_module.memory_layer([{"point": "1", "E": 10.0, "N": 20.0, "H": 5.0}], ["point", "E", "N", "H"],
                                       "ground points", True, crs)
    path = tmp_path / "local.gpkg"
    assert gpkg_module.write_gpkg([layer], path, QgsProject.instance().transformContext()) == ["points"]
    saved = QgsVectorLayer(f"{path}|layername=points", "points", "ogr")
    assert saved.isValid() and saved.featureCount() == 1
    assert saved.crs().description() == "aerotri LOCAL"
    assert saved.crs() != QgsCoordinateReferenceSystem("EPSG:4326")
