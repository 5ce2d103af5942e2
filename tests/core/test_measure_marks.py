"""Fiducial marks on scans this test draws itself (``mark_scans``: not ``simulate --render``), at
7, 15, 25, 40 and 100 µm per pixel, with crosses, crosses in circles (of other proportions than any
built-in default), dots, V-notches and mixed corner/side marks, bright and dark, 8/16 bit, grey and
RGB, on an unexposed border or on the picture: every mark within 0.3 px of the scan's true affine
— by the built-in shape with the certificate's dimensions ([camera.fiducial_mark]), by a template
from one click, and with no template option at all (learned from the scans) — and the orientation
found without a first orientation where the layout's fit separates it. The 7–25 µm scans are
drawn window by window as they are read (an injected scan source); 40 and 100 µm go through real
GeoTIFF files. The fast set (CI) has each resolution once and the mixed 15 µm and the 100 µm
notches with every template source; the rest, the busy picture at 7 µm, the command line and the
full-size 15 µm file are marked slow.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("osgeo.gdal")

from mark_scans import Scene, SceneScans, corner_side_layout, project_toml, scans_of, write_geotiff  # noqa: E402

from aerotri_core.errors import InputError  # noqa: E402
from aerotri_core.measure import FiducialRequest, measure_fiducials  # noqa: E402
from aerotri_core.measure.correlate import polarity_score  # noqa: E402
from aerotri_core.measure.learn import TemplateClick  # noqa: E402
from aerotri_core.measure.matching_backend import Backend  # noqa: E402
from aerotri_core.measure.templates import draw_shape, template_from_scan  # noqa: E402
from aerotri_core.project.model import MarkShape  # noqa: E402

PHOTOS = ["1001", "1002", "1003"]
ORIENT = ["0", "90", "180m"]
JITTER_UM = 15.0  # the layout's departure from symmetry, as on a certificate (a few to tens of µm)

CROSS = MarkShape("cross", arm_mm=1.4, line_mm=0.07)
CIC = MarkShape("cross_in_circle", arm_mm=1.4, line_mm=0.07, ring_diameter_mm=2.0, ring_line_mm=0.1)
DOT = MarkShape("dot", diameter_mm=0.9)
BIG_CROSS = MarkShape("cross", arm_mm=2.0, line_mm=0.1)
NOTCH = MarkShape("v_notch", depth_mm=2.0, width_mm=1.5)


def _table(shape: MarkShape, group: str = "") -> str:
    keys = ["arm_mm", "line_mm", "ring_diameter_mm", "ring_line_mm", "diameter_mm", "depth_mm", "width_mm"]
    lines = [f'shape = "{shape.shape}"'] + [f"{k} = {getattr(shape, k)!r}" for k in keys
                                            if math.isfinite(getattr(shape, k))]
    return "\n".join(lines)


def fiducial_table(corner: MarkShape, side: MarkShape) -> str:
    """[camera.fiducial_mark] with the corner marks' shape and, where they differ, a side group."""
    out = "[camera.fiducial_mark]\n" + _table(corner)
    if side != corner:
        out += '\n\n[camera.fiducial_mark.side]\nmarks = ["1", "2", "3", "4"]\n' + _table(side)
    return out


# name: resolution µm, corner shape, side shape, scene options, file (a real GeoTIFF), orientation given
SCENES = {
    "cross_7": (7.0, CROSS, CROSS, dict(ground="border"), False, False),
    "mixed_15": (15.0, CIC, DOT, dict(ground="border"), False, False),
    "dot_25": (25.0, DOT, DOT, dict(ground="border", dark=True, bits=16, bands=3), False, False),
    "cic_40": (40.0, CIC, CIC, dict(ground="border"), True, False),
    # at 100 µm the layout's 15 µm asymmetry is below the noise of the fit: the orientation is given
    "notch_100": (100.0, BIG_CROSS, NOTCH, dict(ground="border"), True, True),
}


@pytest.fixture(scope="module")
def drawn(tmp_path_factory):
    """The scans of each scene, drawn once (files written once) for all the template sources."""
    cache: dict = {}

    def get(name: str):
        if name not in cache:
            res, corner, side, opts, to_file, _given = SCENES[name]
            layout = corner_side_layout(jitter_um=JITTER_UM, seed=3)
            scene = Scene(layout, {m: side if int(m) <= 4 else corner for m in layout}, **opts)
            scans = scans_of(scene, PHOTOS, ORIENT, res)
            folder = None
            if to_file:
                folder = tmp_path_factory.mktemp(name) / "scans"
                folder.mkdir()
                for p, sc in scans.items():
                    write_geotiff(sc, folder / f"{p}.tif")
            cache[name] = (layout, scans, folder)
        return cache[name]

    return get


def make(name: str, tmp_path, source: str, drawn):
    """The project, its scans (a scan source, or files), the truth, and the request's options."""
    _res, corner, side, _opts, _to_file, given = SCENES[name]
    layout, scans, files = drawn(name)
    images = str(files / "{photo}.tif") if files is not None else "scans/{photo}.tif"
    proj = project_toml(tmp_path / name, layout, PHOTOS, images,
                        fiducial_table(corner, side) if source == "shape" else "")
    kw: dict = {}
    if files is None:
        kw["scans"] = SceneScans(scans)
    if given:
        kw["orientation"] = dict(zip(PHOTOS, ORIENT))
    if source == "click":  # mark 5 (a corner), clicked 1.2 px right and 0.8 px up of its point
        kw["template_from"] = TemplateClick("1001", "5", *(scans["1001"].truth_px("5") + [1.2, -0.8]))
    return proj, scans, kw


def errors_px(result, scans) -> list[float]:
    return [float(np.hypot(*(np.array([m.x_px, m.y_px]) - scans[p.photo].truth_px(m.mark))))
            for p in result.photos for m in p.marks]


FAST = {("cross_7", "shape"), ("cic_40", "shape"), ("mixed_15", "shape"), ("mixed_15", "click"), ("mixed_15", "none"),
        ("dot_25", "shape"), ("notch_100", "shape"), ("notch_100", "click"), ("notch_100", "none")}
CASES = [pytest.param(n, s, marks=() if (n, s) in FAST else pytest.mark.slow, id=f"{n}-{s}")
         for n in SCENES for s in ("shape", "click", "none")]


@pytest.mark.parametrize("name, source", CASES)
def test_every_mark_within_a_third_of_a_pixel(name, source, tmp_path, drawn):
    proj, scans, kw = make(name, tmp_path, source, drawn)
    res = measure_fiducials(FiducialRequest(proj, out_table=tmp_path / "f.csv", **kw))
    errs = errors_px(res, scans)
    assert len(errs) == 3 * 8 and max(errs) < 0.3, (name, source, np.round(errs, 3))
    assert [p.orientation for p in res.photos] == ORIENT
    given = SCENES[name][5]
    # the first photo too: the fit of the calibrated (asymmetric) layout decides, no first orientation
    assert [p.orientation_from for p in res.photos] == (["given"] * 3 if given else ["fit"] * 3), \
        [p.orientation_note for p in res.photos]
    sources = {t.kind: t.source for t in res.templates}
    if source == "shape":
        assert set(sources.values()) == {"project"}
    elif source == "click":
        assert sources["corner"] == "click" and sources["side"] in ("learned", "click")
    else:
        assert set(sources.values()) == {"learned"}
        assert all(t.template is not None and t.score >= 0.45 for t in res.templates)


@pytest.mark.slow
def test_busy_picture_with_the_certificates_cross_at_7um(tmp_path):
    """Thin crosses (1.4 mm, 0.07 mm lines) straight on a busy picture at 7 µm: the masked search
    and the masked least-squares matching see the mark, not the picture around it."""
    layout = corner_side_layout(jitter_um=JITTER_UM, seed=3)
    scene = Scene(layout, {m: CROSS for m in layout}, ground="picture", texture=True)
    scans = scans_of(scene, PHOTOS, ORIENT, 7.0)
    proj = project_toml(tmp_path / "p", layout, PHOTOS, "scans/{photo}.tif", fiducial_table(CROSS, CROSS))
    res = measure_fiducials(FiducialRequest(proj, write=False, scans=SceneScans(scans)))
    assert max(errors_px(res, scans)) < 0.3
    assert [p.orientation for p in res.photos] == ORIENT


def test_the_fit_decides_only_what_it_separates(tmp_path):
    """A perfectly symmetric layout: no labelling fits better, so the first photo is the operator's
    (first_orientation) and the note says why; the following photos come from the picture or the
    operator, never from a fit that cannot tell."""
    layout = corner_side_layout(jitter_um=0.0)
    scene = Scene(layout, {m: CROSS for m in layout}, ground="border")
    scans = scans_of(scene, PHOTOS, ["0", "0", "0"], 15.0)
    proj = project_toml(tmp_path / "p", layout, PHOTOS, "scans/{photo}.tif", fiducial_table(CROSS, CROSS))
    res = measure_fiducials(FiducialRequest(proj, write=False, scans=SceneScans(scans)))
    assert res.photos[0].orientation_from == "first" and res.photos[0].orientation == "0"
    assert "do not separate" in res.photos[0].orientation_note
    assert all(p.orientation_from != "fit" for p in res.photos)


def test_an_asymmetric_feature_decides_where_the_fit_cannot(tmp_path):
    """A perfectly symmetric layout with a data strip beside the format: the first photo is the
    operator's, the others are found from the strip (its look in the photo's own frame agrees with
    the first scan's in one labelling only), not from the picture."""
    layout = corner_side_layout(jitter_um=0.0)
    scene = Scene(layout, {m: CROSS for m in layout}, ground="border", data_strip=True, margin_mm=10.0)
    scans = scans_of(scene, PHOTOS, ORIENT, 40.0)
    proj = project_toml(tmp_path / "p", layout, PHOTOS, "scans/{photo}.tif", fiducial_table(CROSS, CROSS))
    res = measure_fiducials(FiducialRequest(proj, write=False, scans=SceneScans(scans)))
    assert [p.orientation for p in res.photos] == ORIENT
    assert [p.orientation_from for p in res.photos] == ["first", "feature", "feature"], \
        [p.orientation_note for p in res.photos]


def test_a_fake_backend_and_an_in_memory_source_are_used(tmp_path):
    """Backends and scan sources are injected: every correlation goes through the backend given."""
    calls = []

    class Counting(Backend):
        name = "counting"

        def ncc(self, image, template, mask=None):
            calls.append(image.shape)
            return super().ncc(image, template, mask)

    layout = corner_side_layout(jitter_um=JITTER_UM, seed=3)
    scene = Scene(layout, {m: DOT for m in layout}, ground="border")
    scans = scans_of(scene, PHOTOS[:1], ["90"], 40.0)
    proj = project_toml(tmp_path / "p", layout, PHOTOS[:1], "nowhere/{photo}.tif", fiducial_table(DOT, DOT))
    res = measure_fiducials(FiducialRequest(proj, write=False, backend=Counting(), scans=SceneScans(scans)))
    assert res.backend == "counting" and calls and res.photos[0].orientation == "90"
    assert max(errors_px(res, scans)) < 0.3


def test_polarity_has_one_mapping_and_no_silent_default():
    s = np.array([[0.5, -0.7]])
    assert np.allclose(polarity_score(s, "bright"), s) and np.allclose(polarity_score(s, "dark"), -s)
    assert np.allclose(polarity_score(s, "auto"), [[0.5, 0.7]])
    with pytest.raises(InputError, match="polarity"):
        polarity_score(s, "Bright")


def test_a_click_on_a_notch_keeps_the_click_and_one_on_a_cross_finds_its_centre(tmp_path):
    """One click: a symmetric mark is re-centred on its centre (a click a pixel off does not
    matter); a notch has no centre of symmetry, so its point stays where it was clicked."""
    layout = corner_side_layout(jitter_um=0.0)
    scene = Scene(layout, {m: NOTCH if int(m) <= 4 else BIG_CROSS for m in layout}, ground="border")
    scan = scans_of(scene, PHOTOS[:1], ["0"], 25.0)["1001"]
    x, y = scan.truth_px("6")
    t = template_from_scan(scan, x + 1.1, y - 0.7, 101)
    c0, r0 = math.floor(x + 1.1) - 50, math.floor(y - 0.7) - 50
    assert np.hypot(c0 + t.centre[0] - x, r0 + t.centre[1] - y) < 0.15
    x, y = scan.truth_px("2")
    t = template_from_scan(scan, x + 1.1, y - 0.7, 101)
    c0, r0 = math.floor(x + 1.1) - 50, math.floor(y - 0.7) - 50
    assert np.hypot(c0 + t.centre[0] - (x + 1.1), r0 + t.centre[1] - (y - 0.7)) < 1e-9


def test_built_in_shapes_are_drawn_with_their_dimensions():
    """The drawn shapes have the area of their dimensions (anti-aliased coverage sums to it) and a
    mask that holds the mark and its margin, not the whole square."""
    px = 0.01
    for shape, area in [(DOT, math.pi * 0.45**2), (MarkShape("ring", ring_diameter_mm=2.0, line_mm=0.1),
                                                    math.pi * 2.0 * 0.1),
                        (CROSS, 2 * 1.4 * 0.07 - 0.07**2)]:
        t = draw_shape(shape, px)
        assert abs(t.image.sum() * px * px - area) < 0.02 * area, shape.shape
        assert t.mask is not None and t.mask.mean() < 0.9
    v = draw_shape(NOTCH, px, outward_px=(1.0, 0.0))  # opening to the right, the frame beyond the edge
    n = v.image.shape[0]
    assert v.image[n // 2, n // 2 + int(2.0 / px) + 5] > 0.99 and v.image[n // 2, n // 2 - 20] < 0.01


@pytest.mark.parametrize("text, match", [
    ('shape = "cross"\narm_mm = 1.4', "needs line_mm"),
    ('shape = "dot"\ndiameter_mm = 0.6\nline_mm = 0.1', "line_mm does not apply"),
    ('shape = "crosss"', "did you mean 'cross'"),
    ('shape = "dot"\ndiametre_mm = 0.6', "unknown key 'diametre_mm'"),
    ('shape = "dot"\ndiameter_mm = 0.6\npolarity = "white"', "polarity must be"),
    ('shape = "dot"\ndiameter_mm = 0.6\n\n[camera.fiducial_mark.side]\nmarks = ["1", "9"]', "mark '9'"),
    ('shape = "image"', 'needs image = "FILE"'),
])
def test_the_mark_table_is_checked(tmp_path, text, match):
    from aerotri_core.measure.scans import read_scan_project  # the project file's own camera reader

    layout = corner_side_layout()
    proj = project_toml(tmp_path / "p", layout, PHOTOS, "scans/{photo}.tif", "[camera.fiducial_mark]\n" + text)
    with pytest.raises(InputError, match=match):
        read_scan_project(proj)


@pytest.mark.slow
def test_cli_template_from_a_click_and_the_summary(tmp_path, drawn):
    """``--template-from PHOTO:MARK:X,Y`` on real files; the summary names how each kind of mark was
    measured and why each orientation."""
    proj, scans, _ = make("cic_40", tmp_path, "none", drawn)
    x, y = scans["1001"].truth_px("6")
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "measure", "fiducials", str(proj), "--template-from",
                        f"1001:6:{x + 0.7:.2f},{y - 0.4:.2f}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "(corner): click" in r.stderr and "(side): learned" in r.stderr
    assert "orientation 90: fit: RMS" in r.stderr
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "measure", "fiducials", str(proj), "--template-from",
                        "1001:6"], capture_output=True, text=True)
    assert r.returncode == 2 and "PHOTO:MARK:X,Y" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.slow
def test_a_full_size_15um_file_with_mixed_marks_and_no_template(tmp_path):
    """A real 16 000² px GeoTIFF at 15 µm (sparse: only the tiles around the marks are written, the
    rest is the film's 0), corner crosses in circles and side dots, nothing said about them."""
    from osgeo import gdal

    layout = corner_side_layout(jitter_um=JITTER_UM, seed=3)
    scene = Scene(layout, {m: DOT if int(m) <= 4 else CIC for m in layout}, ground="picture", noise_dn=2.0)
    scene_frame = 0.0  # the unexposed film of a sparse file: its unwritten tiles
    import mark_scans

    old = (mark_scans.FRAME_DN, mark_scans.PICTURE_DN)
    mark_scans.FRAME_DN, mark_scans.PICTURE_DN = scene_frame, scene_frame
    try:
        scans = scans_of(scene, PHOTOS, ORIENT, 15.0)
        folder = tmp_path / "full"
        proj = project_toml(folder, layout, PHOTOS, "scans/{photo}.tif")
        (folder / "scans").mkdir()
        for p, s in scans.items():
            path = folder / "scans" / f"{p}.tif"
            ds = gdal.GetDriverByName("GTiff").Create(str(path), s.width, s.height, 1, gdal.GDT_Byte,
                                                      ["TILED=YES", "SPARSE_OK=TRUE", "COMPRESS=DEFLATE"])
            band = ds.GetRasterBand(1)
            for m in layout:
                cx, cy = s.truth_px(m)
                c0, r0 = max(0, int(cx // 256 - 2) * 256), max(0, int(cy // 256 - 2) * 256)
                w, h = min(5 * 256, s.width - c0), min(5 * 256, s.height - r0)
                data, _ = s.read(c0, r0, w, h)
                band.WriteArray(data[0], c0, r0)
            ds.BuildOverviews("AVERAGE", [2, 4, 8, 16, 32, 64])
            ds = None
        res = measure_fiducials(FiducialRequest(proj, write=False))
    finally:
        mark_scans.FRAME_DN, mark_scans.PICTURE_DN = old
    assert max(errors_px(res, scans)) < 0.3
    assert [p.orientation for p in res.photos] == ORIENT and {p.orientation_from for p in res.photos} == {"fit"}
    shutil.rmtree(folder)
