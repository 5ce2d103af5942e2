"""report.html: written for every method, self-contained, parses, its numbers are report.json's."""

from __future__ import annotations

import base64
import copy
import html
import io
import json
import math
import re
import shutil
import subprocess
import sys
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import run, write_outputs
from aerotri_core.report.html import key_path, render, write_html
from aerotri_core.results.output import _clean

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


def images(text: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)]


def not_blank(png: bytes | Path) -> tuple[tuple[int, int], float]:
    """Image size and the fraction of pixels that differ from the most common colour."""
    from PIL import Image

    im = Image.open(io.BytesIO(png) if isinstance(png, bytes) else png).convert("RGB")
    a = np.asarray(im).reshape(-1, 3).astype(np.int64)
    packed = (a[:, 0] << 16) | (a[:, 1] << 8) | a[:, 2]
    return im.size, 1.0 - np.bincount(packed).max() / len(packed)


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
    assert "url(" not in text and "@import" not in text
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
    pngs = images(text)
    assert len(pngs) >= 3
    assert text.count("data:image/png;base64") == len(pngs)
    expected = 3 + (2 if "bundle" in report else 0)  # map, control residuals, image residuals, [w, ellipses]
    assert len(pngs) == expected
    for png in pngs:
        size, ink = not_blank(png)
        assert size[0] > 300 and size[1] > 200 and ink > 0.01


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


def test_no_pyplot_and_works_without_matplotlib(tmp_path):
    code = (
        "import sys, json\n"
        "from aerotri_core import run\n"
        "from aerotri_core.report.html import render\n"
        f"sol = run({str(SAMPLE)!r}, method='bundle')\n"
        "text = render(sol)\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert text.count('data:image/png;base64') == 5\n"
        "for m in [k for k in sys.modules if k.startswith(('matplotlib', 'mpl_toolkits'))]:\n"
        "    del sys.modules[m]\n"
        "sys.modules['matplotlib'] = None\n"
        "text = render(sol)\n"
        "assert 'data:image/png' not in text and 'matplotlib is not available' in text\n"
        "assert 'data-key=\"sigma0\"' in text\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]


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
