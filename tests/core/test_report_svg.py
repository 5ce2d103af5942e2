"""report.svg: the dependency-free SVG figure builder of the report (ticks, transforms, layers, ids)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from aerotri_core.report.svg import (
    MARKERS,
    Box,
    Figure,
    LegendEntry,
    decade_label,
    esc,
    nice_step,
    nice_ticks,
    tick_label,
    viridis,
)

NS = "{http://www.w3.org/2000/svg}"


@pytest.mark.parametrize("lo, hi, n, ticks", [
    (-120.0, 120.0, 4, [-100, -50, 0, 50, 100]),
    (-43.0, 43.0, 4, [-40, -20, 0, 20, 40]),
    (0.03, 0.105, 6, [0.04, 0.06, 0.08, 0.10]),
    (4426000.0, 4429700.0, 8, [4426000, 4426500, 4427000, 4427500, 4428000, 4428500, 4429000, 4429500]),
    (-0.6, 0.06, 5, [-0.6, -0.4, -0.2, 0.0]),
])
def test_ticks_are_1_2_5_steps_within_the_limits(lo, hi, n, ticks):
    got = nice_ticks(lo, hi, n)
    assert got == pytest.approx(ticks, abs=1e-9)
    assert len(got) - 1 <= n and got.min() >= lo - 1e-12 and got.max() <= hi + 1e-12


def test_tick_labels_have_no_offset_and_the_minus_sign():
    assert nice_step(0.07, 5) == pytest.approx(0.02)
    assert tick_label(4429500.0, 500.0) == "4429500"
    assert tick_label(-0.02, 0.01) == "\u22120.02"
    assert tick_label(-1e-17, 0.01) == "0.00"  # no "-0"
    assert tick_label(0.5, 0.5) == "0.5"
    assert decade_label(4) == "10⁴" and decade_label(-2) == "10⁻²"


def test_viridis_is_matplotlibs_at_its_ends_and_middle():
    # matplotlib's viridis: #440154 at 0, #21918c at 0.5, #fde725 at 1 (its documented listed colours)
    assert viridis(np.array([0.0, 0.5, 1.0, -3.0, np.nan])) == ["#440154", "#21918c", "#fde725", "#440154", "#440154"]


def test_equal_axes_map_data_to_pixels_with_one_scale():
    fig = Figure(500, 300, "t", "f")
    ax = fig.axes(Box(50, 20, 400, 200), (0.0, 100.0), (0.0, 100.0), equal=True)
    assert ax.sx == pytest.approx(2.0) and ax.sy == pytest.approx(2.0)  # 200 px for 100 m; x grows to 200 m
    assert ax.xlim == pytest.approx((-50.0, 150.0))
    assert float(ax.px_x(0.0)) == pytest.approx(150.0) and float(ax.px_y(0.0)) == pytest.approx(220.0)
    assert float(ax.px_y(100.0)) == pytest.approx(20.0)  # y up in data, down in pixels


def test_log_axis_puts_decades_evenly_and_zero_on_the_bottom_edge():
    fig = Figure(500, 300, "t", "f")
    ax = fig.axes(Box(0, 0, 100, 300), (0.0, 1.0), (1.0, 1000.0), log_y=True)
    assert ax.px_y(np.array([1.0, 10.0, 100.0, 1000.0, 0.0])) == pytest.approx([300, 200, 100, 0, 300])


def test_a_layer_is_one_path_and_markers_start_at_their_centres():
    fig = Figure(400, 300, "Two <layers> & more", "fx")
    ax = fig.axes(Box(40, 20, 300, 200), (0.0, 10.0), (0.0, 10.0))
    x, y = np.arange(10.0), np.arange(10.0)[::-1]
    for shape in MARKERS:
        ax.markers(x, y, shape, 8.0, "#123456", "#000000", cls=f"m-{shape}")
    ax.markers(np.array([20.0]), np.array([5.0]), "circle", 8.0, "#000000", cls="outside")  # beyond the limits
    ax.arrows(x, y, np.ones(10), np.zeros(10), ["#ff0000", "#00ff00"] * 5, cls="arrows")
    ax.ellipses(x, y, np.full(10, 0.5), np.full(10, 0.25), "#000000", cls="ellipses")
    ax.x_axis()
    ax.y_axis()
    ax.legend([LegendEntry("a & b", "marker", "#000000", shape="triangle"), LegendEntry("c", "line", "#000000")])
    text = fig.svg()
    root = ET.fromstring(text)
    assert root.tag == NS + "svg" and root.find(NS + "title").text == "Two <layers> & more"
    paths = {p.get("class"): p for p in root.iter(NS + "path") if p.get("class")}
    for shape in MARKERS:
        centres = np.array(re.findall(r"M(-?[\d.]+) (-?[\d.]+)", paths[f"m-{shape}"].get("d")), float)
        assert centres == pytest.approx(np.column_stack([40 + 30 * x, 220 - 20 * y]), abs=0.05)
    assert "outside" not in paths  # an empty layer writes nothing
    assert sum(p.get("class") == "arrows" for p in root.iter(NS + "path")) == 2  # one path per colour
    ellipse = paths["ellipses"].get("d")
    assert ellipse.count("M") == 10  # semi-axes 0.5 × 30 px and 0.25 × 20 px:
    assert "m-15.0 0a15.0 5.0 0 1 0 30.0 0a15.0 5.0 0 1 0-30.0 0z" in ellipse
    ids = [e.get("id") for e in root.iter() if e.get("id")]
    assert ids and all(i.startswith("fx-") for i in ids) and len(ids) == len(set(ids))
    assert "a &amp; b" in text


def test_text_is_escaped():
    assert esc('<script>"x" & \'y\'') == "&lt;script&gt;&quot;x&quot; &amp; &#x27;y&#x27;"
    fig = Figure(100, 100, "<b>", "e")
    fig.text(1, 1, "</svg><script>")
    root = ET.fromstring(fig.svg())
    assert [t.text for t in root.iter(NS + "text")] == ["</svg><script>"]
