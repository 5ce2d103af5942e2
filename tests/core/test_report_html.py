"""report.html: written for every method, self-contained, parses, its numbers are report.json's."""

from __future__ import annotations

import copy
import html
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import run, write_outputs
from aerotri_core.report import plots
from aerotri_core.report.html import key_path, render, write_html
from aerotri_core.results.output import _clean
from aerotri_core.solution import Solution

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "project.toml"
SXB = ROOT / "tests" / "data" / "sxb" / "project.toml"
SHOTS = ROOT / "build" / "screenshots"

CASES = {
    "sample": (SAMPLE, "strip"),
    "sample-bundle": (SAMPLE, "bundle"),
    "sxb": (SXB, "bundle"),
}
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class Doc(HTMLParser):
    """Elements with data-key / data-table (attributes and text), images, links, tag balance."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.errors: list[str] = []
        self.keyed: list[dict] = []  # {"attrs", "text"}
        self.open_keyed: list[tuple[int, dict]] = []
        self.urls: list[str] = []
        self.tags: list[str] = []
        self.headings: list[str] = []
        self._heading: list[str] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        self.tags.append(tag)
        for k in ("src", "href", "action", "data", "poster"):
            if k in a:
                self.urls.append(a[k])
        if tag in ("h1", "h2"):
            self._heading = []
        if tag in VOID:
            return
        self.stack.append(tag)
        if "data-key" in a or "data-table" in a:
            item = {"attrs": a, "text": ""}
            self.keyed.append(item)
            self.open_keyed.append((len(self.stack), item))

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unbalanced </{tag}> (open: {self.stack[-3:]})")
            return
        if self.open_keyed and self.open_keyed[-1][0] == len(self.stack):
            self.open_keyed.pop()
        self.stack.pop()
        if tag in ("h1", "h2") and self._heading is not None:
            self.headings.append("".join(self._heading).strip())
            self._heading = None

    def handle_data(self, data):
        for _, item in self.open_keyed:
            item["text"] += data
        if self._heading is not None:
            self._heading.append(data)


def parse(text: str) -> Doc:
    d = Doc()
    d.feed(text)
    d.close()
    return d


def unkey(key: str) -> list[str]:
    return [p.replace("~1", ".").replace("~0", "~") for p in key.split(".")]


def walk(obj, parts: list[str]):
    for p in parts:
        if isinstance(obj, list):
            obj = obj[int(p)]
        else:
            assert p in obj, f"{p!r} not in report.json ({'.'.join(parts)})"
            obj = obj[p]
    return obj


def assert_text_matches(text: str, value, where: str) -> None:
    """The displayed (rounded) text agrees with the full-precision value."""
    text = text.strip()
    if value is None:
        assert text == "—", where
        return
    if isinstance(value, bool) or isinstance(value, str):
        assert text == (value if isinstance(value, str) else ("yes" if value else "no")), where
        return
    if isinstance(value, int):
        assert text == str(value), where
        return
    m = re.fullmatch(r"-?\d+(?:\.(\d+))?", text)
    if m:
        decimals = len(m.group(1) or "")
        assert abs(float(text) - value) <= 0.5 * 10.0**-decimals * (1 + 1e-9) + 1e-12, (where, text, value)
    else:
        assert math.isclose(float(text), value, rel_tol=1e-3), (where, text, value)


def check_keys(doc: Doc, report: dict) -> int:
    n = 0
    for item in doc.keyed:
        a = item["attrs"]
        if "data-key" not in a:
            continue
        expected = walk(report, unkey(a["data-key"]))
        got = json.loads(a["data-value"])
        assert got == expected, (a["data-key"], got, expected)
        assert_text_matches(item["text"], expected, a["data-key"])
        n += 1
    return n


def check_tables(doc: Doc, solution) -> int:
    n = 0
    for item in doc.keyed:
        a = item["attrs"]
        if "data-table" not in a:
            continue
        value = solution.table(a["data-table"])[int(a["data-row"])][a["data-col"]]
        expected = None if isinstance(value, float) and not math.isfinite(value) else value
        assert json.loads(a["data-value"]) == expected, a
        assert_text_matches(item["text"], expected, str(a))
        n += 1
    return n


SVG = "{http://www.w3.org/2000/svg}"


def svgs(text: str) -> list[str]:
    """The inline ``<svg>`` elements of a document, as text."""
    return re.findall(r"<svg\b.*?</svg>", text, re.S)


def figures(text: str) -> list[ET.Element]:
    """Each inline figure parsed as XML (fails on an ill-formed one)."""
    return [ET.fromstring(s) for s in svgs(text)]


def by_class(root: ET.Element, tag: str, cls: str) -> list[ET.Element]:
    return [e for e in root.iter(SVG + tag) if cls in (e.get("class") or "").split()]


def moves(d: str) -> np.ndarray:
    """The points of the absolute moves (``M x y``) of a path: where each marker is centred."""
    return np.array([(float(x), float(y)) for x, y in re.findall(r"M(-?[\d.]+) (-?[\d.]+)", d)]).reshape(-1, 2)


def tick_value(text: str) -> float:
    return float(text.replace("\u2212", "-"))


def axis_map(axes: ET.Element) -> tuple[np.ndarray, np.ndarray]:
    """(px per unit, offset) for x and y, fitted to the labelled tick marks of the axes (what a
    reader reads off the figure): pixel = a · value + b."""
    fits = []
    for axis in ("x", "y"):
        marks = moves(by_class(axes, "path", f"{axis}ticks")[0].get("d"))[:, 0 if axis == "x" else 1]
        labels = [tick_value(t.text) for t in by_class(axes, "g", f"{axis}ticklabels")[0].iter(SVG + "text")]
        assert len(labels) >= 2 and len(labels) == len(marks), (axis, labels, marks)
        a, b = np.polyfit(np.array(labels), marks, 1)
        assert np.abs(a * np.array(labels) + b - marks).max() < 0.2, "ticks are not evenly spaced"
        fits.append((a, b))
    return np.array([fits[0][0], fits[1][0]]), np.array([fits[0][1], fits[1][1]])


def frame_of(axes: ET.Element) -> tuple[float, float, float, float]:
    r = next(e for e in axes if e.tag == SVG + "rect")
    return float(r.get("x")), float(r.get("y")), float(r.get("x")) + float(r.get("width")), \
        float(r.get("y")) + float(r.get("height"))


def legend_texts(root: ET.Element) -> list[str]:
    return [t.text for g in by_class(root, "g", "legend") for t in g.iter(SVG + "text")]


def drawn(root: ET.Element) -> int:
    """Path commands drawn inside the clipped data layers of all axes of a figure."""
    return sum(len(re.findall(r"[MLHVAZmlhvaz]", p.get("d", ""))) for g in root.iter(SVG + "g")
               if g.get("clip-path") for p in g.iter(SVG + "path"))


def check_figure(root: ET.Element) -> None:
    """An SVG figure as the report needs it: namespace, size, title, nothing external, ink."""
    assert root.tag == SVG + "svg"
    w, h = float(root.get("width")), float(root.get("height"))
    assert root.get("viewBox") == f"0 0 {root.get('width')} {root.get('height')}"
    assert 300 < w <= 1400 and 200 < h < 4000, (w, h)
    assert root.get("role") == "img"
    title = root.find(SVG + "title")
    assert title is not None and title.get("id") == root.get("aria-labelledby") and title.text
    for e in root.iter():
        for k, v in e.attrib.items():
            assert "url(" not in v or re.fullmatch(r"url\(#[\w-]+\)", v), (k, v)
            assert not k.endswith("href"), k
    assert drawn(root) >= 20, "a blank figure"


def not_blank(png: Path) -> tuple[tuple[int, int], float]:
    """Image size and the fraction of pixels that differ from the most common colour."""
    from PIL import Image

    im = Image.open(png).convert("RGB")
    a = np.asarray(im).reshape(-1, 3).astype(np.int64)
    packed = (a[:, 0] << 16) | (a[:, 1] << 8) | a[:, 2]
    return im.size, 1.0 - np.bincount(packed).max() / len(packed)


def big_solution(strips: int, per_strip: int, seed: int = 14) -> Solution:
    """The tables of a solved-looking block of ``strips`` × ``per_strip`` photos (1:10 000, 23 cm
    format, base 920 m, strips 1 610 m apart), 8 points and 32 image residuals per photo, full
    control around the edge and 4 check points: enough for the figures, nothing solved."""
    rng = np.random.default_rng(seed)
    photos = [{"photo": f"{s + 1}{k + 1:03d}", "strip": f"s{s + 1}", "E": 500000.0 + 920.0 * k,
               "N": 4410000.0 + 1610.0 * s, "H": 1530.0, "sigma_E": float(rng.uniform(0.05, 0.2)),
               "sigma_N": float(rng.uniform(0.05, 0.2))} for s in range(strips) for k in range(per_strip)]
    n = 8 * len(photos)
    e = rng.uniform(500000.0, 500000.0 + 920.0 * (per_strip - 1), n)
    north = rng.uniform(4410000.0, 4410000.0 + 1610.0 * max(strips - 1, 1), n)
    edge = np.minimum.reduce([e - e.min(), e.max() - e, north - north.min(), north.max() - north])
    types = np.where(edge < np.quantile(edge, 150 / n), "XYZ", "TIE").astype(object)
    types[rng.choice(np.flatnonzero(types == "TIE"), 4, replace=False)] = "CHECK"
    sig = rng.uniform(0.02, 0.5, (n, 3))
    res = np.where((types != "TIE")[:, None], rng.normal(0.0, 0.02, (n, 3)), np.nan)
    points = [{"point": str(i + 1), "type": str(types[i]), "E": float(e[i]), "N": float(north[i]), "H": 100.0,
               "sigma_E": sig[i, 0], "sigma_N": sig[i, 1], "sigma_H": sig[i, 2], "res_E": res[i, 0],
               "res_N": res[i, 1], "res_H": res[i, 2]} for i in range(n)]
    m = 32 * len(photos)
    xy = rng.uniform(-110.0, 110.0, (m, 2))
    v = rng.normal(0.0, 3.0, (m, 2))
    w = rng.normal(0.0, 1.0, (m, 2))
    residuals = [{"photo": photos[i // 32]["photo"], "point": str(i % n + 1), "x_mm": xy[i, 0], "y_mm": xy[i, 1],
                  "vx_um": v[i, 0], "vy_um": v[i, 1], "w_x": w[i, 0], "w_y": w[i, 1],
                  "blunder": "flagged" if i % 997 == 0 else ""} for i in range(m)]
    control = [{"point": p["point"], "w_E": 0.5, "w_N": -0.5, "w_H": 1.0} for p in points if p["type"] == "XYZ"]
    report = {"project": f"big {strips}x{per_strip}", "method": "bundle", "sigma0": 1.0,
              "bundle": {"critical_w": 4.9, "control_residuals": control}}
    return Solution(name="big", method="bundle", crs="LOCAL", crs_wkt="", points=points, photos=photos,
                    image_residuals=residuals, report=report)


def check_stations(root: ET.Element, solution) -> None:
    """The stations of a map, read back through its tick labels, are the photos to < 0.25 px."""
    axes = next(a for a in by_class(root, "g", "axes") if by_class(a, "path", "stations"))
    scale, offset = axis_map(axes)
    assert scale[0] == pytest.approx(-scale[1], rel=2e-3)  # equal scales (y down)
    px = moves(by_class(axes, "path", "stations")[0].get("d"))
    en = np.array([(p["E"], p["N"]) for p in solution.photos])
    assert len(px) == len(en)
    assert np.abs(en * scale + offset - px).max() < 0.25  # rounding to 0.1 px, ticks fitted
    x0, y0, x1, y1 = frame_of(axes)
    assert ((px[:, 0] > x0) & (px[:, 0] < x1) & (px[:, 1] > y0) & (px[:, 1] < y1)).all()


def check_big_figures(sol: Solution, figs: list[ET.Element]) -> None:
    """Bounded, sampled and aggregated as plots says, and still true where drawn."""
    assert [f.find(SVG + "title").text.split(":")[0].split(" (")[0].split(",")[0] for f in figs] == [
        "Point map", "Residuals of control and check points", "Image residuals", "Normalised residuals",
        "Precision ellipses"]
    for root in figs:
        check_figure(root)
        for g in by_class(root, "g", "labels"):
            assert 0 < len(list(g)) <= plots.MAX_LABELS
    check_stations(figs[0], sol)
    check_stations(figs[4], sol)
    ties = sum(p["type"] == "TIE" for p in sol.points)
    k = -(-ties // plots.MAX_DOTS)
    drawn_ties = len(moves(by_class(figs[0], "path", "ties")[0].get("d")))
    assert drawn_ties == len(range(0, ties, k)) <= plots.MAX_DOTS
    assert (f"tie points ({ties}; {drawn_ties} drawn)" if k > 1 else f"tie points ({ties})") in legend_texts(figs[0])
    ellipses = sum(len(moves(p.get("d"))) for p in by_class(figs[4], "path", "point-ellipses"))
    assert ellipses == len(range(0, len(sol.points), -(-len(sol.points) // plots.MAX_ELLIPSES))) <= plots.MAX_ELLIPSES
    assert f"every {-(-len(sol.points) // plots.MAX_ELLIPSES)}th of {len(sol.points)} points" in \
        figs[4].find(SVG + "title").text
    panels = by_class(figs[2], "g", "axes")
    assert len(panels) == plots.WORST_PANELS + 1  # the grid of mean vectors and the worst photos
    assert f"the mean per cell over all {len(sol.photos)} photos" in figs[2].find(SVG + "title").text
    bars = by_class(figs[1], "path", "res-E")[0].get("d")
    assert bars.count("M") == sum(p["type"] != "TIE" for p in sol.points)  # one line per point beyond MAX_BARS


def test_a_900_photo_block_report_is_bounded():
    sol = big_solution(30, 30)
    text = render(sol)
    parts = svgs(text)
    assert sum(len(s.encode()) for s in parts) < 3_000_000
    check_big_figures(sol, figures(text))


def test_the_points_appendix_of_a_big_block_keeps_every_control_and_check_point():
    sol = big_solution(30, 30)  # 7 200 points: more than the appendix shows
    from aerotri_core.report import sections

    section = sections._points_appendix(sol)
    rows = [int(r) for r in re.findall(r'data-table="points" data-row="(\d+)" data-col="point"', section)]
    known = [i for i, p in enumerate(sol.points) if p["type"] != "TIE"]
    assert len(rows) == sections._MAX_TABLE_ROWS < len(sol.points)
    assert rows == sorted(rows) and set(known) <= set(rows)  # the table's order, every control and check point
    ties = [i for i in rows if sol.points[i]["type"] == "TIE"]
    assert ties == [i for i, p in enumerate(sol.points) if p["type"] == "TIE"][:len(ties)]  # the first tie points
    assert f"{len(rows)} of {len(sol.points)} points" in section and "points.csv" in section
    small = sections._points_appendix(big_solution(3, 30))  # 720 points: all, no note
    assert small.count("data-col=\"point\"") == 720 and "All 720 points" in small and "points.csv" not in small


@pytest.mark.slow
def test_a_10000_photo_block_figures_are_bounded():
    sol = big_solution(100, 100)
    data = plots.PlotData.of(sol)
    parts = [f(data) for f in (plots.plot_map, plots.plot_control_residuals, plots.plot_image_residuals,
                               plots.plot_w_histogram, plots.plot_ellipses)]
    assert sum(len(s.encode()) for s in parts) < 6_000_000
    check_big_figures(sol, [ET.fromstring(s) for s in parts])


@pytest.fixture(scope="module")
def sample():
    """The sample solved by both methods, once; tests that change a solution deep-copy it."""
    return {m: run(SAMPLE, method=m) for m in ("strip", "bundle")}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory, sample):
    path, method = CASES[request.param]
    if not path.exists():
        pytest.skip(f"{path.relative_to(ROOT)} is not there")
    out = tmp_path_factory.mktemp(request.param)
    solution = sample[method] if path == SAMPLE else run(path, method=method)
    write_outputs(solution, out)
    text = (out / "report.html").read_text(encoding="utf-8")
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    return request.param, solution, out, text, report


def test_written_self_contained_and_parses(case):
    name, solution, out, text, report = case
    assert text.startswith("<!DOCTYPE html>")
    doc = parse(text)
    assert not doc.errors, doc.errors[:5]
    assert not doc.stack, f"unclosed: {doc.stack}"
    for url in doc.urls:
        assert url.startswith(("data:", "#")), url
    assert not re.search(r"""(src|href)\s*=\s*["']?\s*(https?:)?//""", text, re.I)
    assert not re.search(r"url\((?!#)", text) and "@import" not in text  # url(#id): a figure's own defs
    assert "script" not in doc.tags and "link" not in doc.tags and "iframe" not in doc.tags
    assert "could not be drawn" not in text and "plot not drawn" not in text
    # sections in order, the summary first
    heads = [h for h in doc.headings if not h.startswith("⚠")]
    assert heads[0].startswith("Aerotriangulation report")
    assert heads[1] == "Summary"
    order = ["Summary", "Interior orientation and image refinement", "Relative orientation",
             "Absolute orientation, control and check points", "Image residuals", "Precision"]
    assert [h for h in heads if h in order] == order
    assert ("No precisions were estimated" in text) == (solution.method == "strip")


def test_every_data_key_is_report_json(case):
    name, solution, out, text, report = case
    doc = parse(text)
    n = check_keys(doc, report)
    keys = {i["attrs"]["data-key"] for i in doc.keyed if "data-key" in i["attrs"]}
    must = {"project", "method", "crs", "sigma0", "sigma0_source", "redundancy", "iterations",
            "absolute_orientation.mse_m", "counts.photos", "counts.points", "counts.observations"}
    must |= {f"{g}.{s}_{c}" for g in ("check_points", "control_points") for s in ("rmse", "max_abs") for c in "ENH"}
    must |= {f"timings_s.{k}" for k in report["timings_s"]}
    must |= {f"warnings.{i}" for i in range(len(report["warnings"]))}
    must |= {f"interior_orientation.{i}.rms_um" for i in range(len(report["interior_orientation"]))}
    must |= {f"check_points.points.{i}.res_{c}" for i in range(len(report["check_points"]["points"])) for c in "ENH"}
    if solution.models:
        must |= {"relative_orientation.max_iterations", "relative_orientation.rms_parallax_um"}
    if "bundle" in report:
        b = report["bundle"]
        must |= {"bundle.critical_w", "bundle.observations", "bundle.unknowns", "bundle.cost"}
        must |= {f"bundle.variance_components.{key_path([g])}.sigma0" for g in b["variance_components"]}
        must |= {f"bundle.control_residuals.{i}.w_{c}" for i in range(len(b["control_residuals"])) for c in "ENH"}
        must |= {f"bundle.blunders.{i}.w" for i in range(len(b["blunders"]))}
    assert must <= keys, sorted(must - keys)
    assert n >= len(must)
    # nothing in report.json is left out: every non-empty section shows at least one of its values
    sections = [(k,) for k in report] + [("bundle", k) for k in report.get("bundle", {})]
    for sec in sections:
        value = walk(report, list(sec))
        if value in ([], {}) or (sec == ("relative_orientation",) and not solution.models):
            continue
        prefix = key_path(sec)
        assert any(k == prefix or k.startswith(prefix + ".") for k in keys), f"{prefix} is not in the HTML"


def test_table_cells_are_the_solution_tables(case):
    name, solution, out, text, report = case
    n = check_tables(parse(text), solution)
    assert n >= len(solution.photos) * 8


def test_plots_exist_and_are_drawn(case):
    name, solution, out, text, report = case
    figs = figures(text)
    expected = 3 + (2 if "bundle" in report else 0)  # map, control residuals, image residuals, [w, ellipses]
    assert len(figs) == expected == text.count("<figure>")
    assert "data:image" not in text
    for root in figs:
        check_figure(root)


def test_figure_ids_are_unique_and_resolve(case):
    name, solution, out, text, report = case
    ids = re.findall(r'\sid="([^"]+)"', text)
    assert len(ids) == len(set(ids)), sorted(i for i in ids if ids.count(i) > 1)
    refs = re.findall(r"url\(#([\w-]+)\)", text)
    assert refs and set(refs) <= set(ids)
    for root in figures(text):  # each figure refers to its own definitions only
        own = {e.get("id") for e in root.iter() if e.get("id")}
        assert set(re.findall(r"url\(#([\w-]+)\)", ET.tostring(root, encoding="unicode"))) <= own


def test_stations_are_drawn_at_the_photos(case):
    """The camera stations of the point map, read back through the figure's own tick labels,
    are the photos' E, N to a quarter of a pixel; the map has one scale in E and N."""
    name, solution, out, text, report = case
    root = figures(text)[0]
    check_stations(root, solution)
    axes = next(a for a in by_class(root, "g", "axes") if by_class(a, "path", "stations"))
    scale, offset = axis_map(axes)
    for typ in ("XYZ", "CHECK"):  # control and check points likewise
        pts = np.array([(p["E"], p["N"]) for p in solution.points if p["type"] == typ])
        got = moves(by_class(axes, "path", f"points-{typ}")[0].get("d"))
        assert len(got) == len(pts) and np.abs(pts * scale + offset - got).max() < 0.25


def test_legends_count_what_the_tables_hold(case):
    name, solution, out, text, report = case
    figs = figures(text)
    types = [p["type"] for p in solution.points]
    want = {f"tie points ({types.count('TIE')})", f"control XYZ ({types.count('XYZ')})",
            f"check points ({types.count('CHECK')})", f"camera stations ({len(solution.photos)})"}
    assert want <= set(legend_texts(figs[0]))
    if "bundle" in report:
        w = [r[c] for r in solution.image_residuals for c in ("w_x", "w_y") if math.isfinite(r[c])]
        hist = next(f for f in figs if f.find(SVG + "title").text.startswith("Normalised residuals"))
        assert f"image x, y ({len(w)})" in legend_texts(hist)
        assert want <= set(legend_texts(figs[-1]))  # the precision ellipses


def test_blunders_flagged_at_the_top(case):
    name, solution, out, text, report = case
    flagged = (report.get("bundle") or {}).get("blunders") or []
    summary = text.index('<section id="summary">')
    if flagged:
        i = text.index('id="flagged"')
        assert i < summary and f"{len(flagged)} observation(s) flagged as blunders" in text[i:summary]
    else:
        assert 'id="flagged"' not in text


def as_json(report: dict) -> dict:
    """What report.json would hold."""
    return json.loads(json.dumps(_clean(report), allow_nan=False))


# the shape of polynomial.report() (aerotri_core/polynomial.py), not yet in the pipeline's report
POLYNOMIAL = {
    "degrees": {"strip": 2}, "sigma0": 1.23456789, "redundancy": 11,
    "per_strip": [{
        "strip": "strip", "degree": 2,
        "coefficients": {"axis": {"origin_m": [1.5, -2.25], "u_direction": [0.999, 0.0447], "L_m": 4602.5},
                         "planimetric_m": [[0.1, -0.02], [1.5e-3, 2.5e-4], [-3.1e-4, 7.0e-5]],
                         "height_terms": ["1", "u", "v", "u^2", "u v"],
                         "height_m": [0.02, -0.013, 0.004, 0.0091, -0.0022]},
        "n_control_xy": 10, "n_control_h": 10, "n_tie_points": 0,
        "control_rms_before_m": [0.09, 0.1, 0.05], "control_rms_after_m": [0.03, 0.04, math.nan],
        "tie_rms_before_m": [math.nan] * 3, "tie_rms_after_m": [math.nan] * 3}],
    "warnings": ["strip 'strip': degree 2 chosen from the control"],
}


def test_rejections_and_generic_content(sample):
    sol = copy.deepcopy(sample["bundle"])
    b = sol.report["bundle"]
    b["rejections"] = [{"kind": "image", "photo": "1003", "point": "12", "component": "x", "w": 5.25,
                        "iteration": 1}]
    b["blunders"] = [{"kind": "control", "point": "62", "w": 4.1}]
    b["new_statistic"] = {"a.b": 1.5, "list": [1.0, 2.0]}
    sol.report["polynomial"] = POLYNOMIAL
    sol.report["future_key"] = [{"name": "x", "value": math.nan}]
    text = render(sol)
    doc = parse(text)
    check_keys(doc, as_json(sol.report))
    summary = text.index('<section id="summary">')
    top = text[:summary]
    assert "1 observation(s) rejected by data snooping" in top and "1 observation(s) flagged as blunders" in top
    keys = {i["attrs"]["data-key"] for i in doc.keyed if "data-key" in i["attrs"]}
    assert {"polynomial.degrees.strip", "polynomial.per_strip.0.coefficients.planimetric_m.1.0",
            "polynomial.per_strip.0.coefficients.height_m.4", "polynomial.per_strip.0.coefficients.axis.L_m",
            "polynomial.per_strip.0.control_rms_after_m.2", "polynomial.warnings.0", "bundle.rejections.0.w",
            "bundle.new_statistic.a~1b", "bundle.new_statistic.list.1", "future_key.0.value"} <= keys
    assert text.index('id="polynomial"') < text.index('id="image-residuals"')


def test_user_strings_are_escaped(tmp_path, sample):
    sol = copy.deepcopy(sample["strip"])
    evil = '<script>alert("x")</script> & <b>'
    sol.report["project"] = evil
    sol.name = evil
    sol.report["warnings"] = [f"point {evil!r} is odd"]
    sol.points[0]["point"] = evil
    sol.report["check_points"]["points"][0]["point"] = evil
    sol.photos[0]["photo"] = evil
    write_html(sol, tmp_path / "report.html")
    text = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "<script" not in text and evil not in text and "<b> " not in text
    assert html.escape(evil) in text
    doc = parse(text)
    assert not doc.errors and "script" not in doc.tags
    check_keys(doc, as_json(sol.report))
    check_tables(doc, sol)


def test_rendering_imports_no_matplotlib(tmp_path):
    code = (
        "import sys\n"
        "before = set(sys.modules)  # a site .pth may load the mpl_toolkits namespace at start-up\n"
        "sys.modules['matplotlib'] = None  # an import of it would fail\n"
        "from aerotri_core import run\n"
        "from aerotri_core.report.html import render\n"
        f"sol = run({str(SAMPLE)!r}, method='bundle')\n"
        "text = render(sol)\n"
        "loaded = [k for k, v in sys.modules.items() if k.startswith(('matplotlib', 'mpl_toolkits')) and v\n"
        "          and k not in before]\n"
        "assert not loaded, loaded\n"
        "assert text.count('<svg') == 5 and 'could not be drawn' not in text\n"
        "assert 'data-key=\"sigma0\"' in text\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]


def test_a_failing_plot_leaves_a_note(sample, monkeypatch):
    def broken(data):
        raise ValueError("no ink")

    monkeypatch.setattr(plots, "plot_w_histogram", broken)
    text = render(sample["bundle"])
    assert "Normalised residuals: plot could not be drawn (ValueError: no ink)." in text
    assert len(svgs(text)) == 4 and 'data-key="sigma0"' in text


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name) or (f"/usr/bin/{name}" if Path(f"/usr/bin/{name}").exists() else None)
        if path:
            return path
    return None


def screenshot(html_path: Path, png: Path, size=(1400, 3000)) -> None:
    chromium = find_chromium()
    if chromium is None:
        pytest.skip("chromium is not installed")
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    profile = tempfile.mkdtemp(prefix="aerotri-chromium-")
    try:
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--hide-scrollbars", f"--user-data-dir={profile}", f"--screenshot={png}",
               f"--window-size={size[0]},{size[1]}", html_path.resolve().as_uri()]
        subprocess.run(cmd, capture_output=True, timeout=180, check=False)
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def test_renders_in_headless_chromium(case):
    name, solution, out, text, report = case
    png = SHOTS / f"report-{name}.png"
    screenshot(out / "report.html", png)
    assert png.exists() and png.stat().st_size > 10_000
    size, ink = not_blank(png)
    assert size == (1400, 3000)
    assert ink > 0.02, f"{png} looks blank ({ink:.3%} non-background)"
