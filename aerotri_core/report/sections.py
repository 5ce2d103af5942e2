"""report.html's sections and tables: HTML text from a Solution (the figures come from
``plots``; ``html`` assembles the document).

Every number or string taken from the report carries ``data-key``, the dotted path of
the value in ``report.json`` (list items by index; a ``~`` in a key is written ``~0`` and
a ``.`` is written ``~1``), and ``data-value``, the JSON text of the full-precision value
(``null`` where report.json has null). Values from the tables (points, photos, models,
image residuals) carry ``data-table``, ``data-row`` (index in the table), ``data-col``
and ``data-value`` likewise. The displayed text is rounded.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Callable, Sequence
from typing import TypeGuard

import numpy as np

from ..solution import Solution
from . import plots
from .plots import PlotData

_MISSING = object()
_MAX_TABLE_ROWS = 2000  # rows of the points appendix (docs/format.md §4)

# keys of report.json rendered by a dedicated section; anything else is rendered generically
_KNOWN_KEYS = {
    "aerotri_version", "project", "method", "crs", "origin", "sigma0", "sigma0_source", "redundancy",
    "iterations", "counts", "absolute_orientation", "control_points", "check_points",
    "relative_orientation", "interior_orientation", "corrections_max_um", "warnings", "bundle",
    "timings_s", "polynomial", "cameras", "datum", "files",
}
_KNOWN_BUNDLE_KEYS = {
    "cost", "iterations", "total_iterations", "observations", "unknowns", "critical_w",
    "iteration_seconds", "covariance_seconds", "variance_components", "rejections", "blunders",
    "control_residuals", "photo_observations",
}
_METHODS = {
    "strip": "strip method: relative orientation, cantilever assembly, absolute orientation (El-Assal 1963)",
    "bundle": "weighted bundle adjustment (collinearity equations) of all photos, points and control",
    "polynomial": "strip method followed by polynomial strip/block adjustment",
}


# --------------------------------------------------------------------------- values and cells


def key_path(parts: Sequence) -> str:
    """The ``data-key`` of a value: its path in report.json, dotted, ``~`` and ``.`` escaped."""
    return ".".join(str(p).replace("~", "~0").replace(".", "~1") for p in parts)


def _walk(obj, parts: Sequence):
    for p in parts:
        if isinstance(obj, dict) and p in obj:
            obj = obj[p]
        elif isinstance(obj, (list, tuple)) and isinstance(p, int) and 0 <= p < len(obj):
            obj = obj[p]
        else:
            return _MISSING
    return obj


def _jsonable(v):
    """``v`` as report.json holds it (NaN and infinities are null; numpy scalars are numbers)."""
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _finite(v: object) -> TypeGuard[float]:
    return isinstance(v, (int, float, np.number)) and not isinstance(v, bool) and math.isfinite(float(v))


def _fmt(v, spec: str = ".4g") -> str:
    if v is None or v is _MISSING:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return format(float(v), spec) if math.isfinite(v) else "—"
    return html.escape(str(v))


def _json_attr(value) -> str:
    """``json.dumps(_jsonable(value))`` escaped for an attribute; numbers without the detour."""
    if type(value) is float or isinstance(value, np.floating):
        v = float(value)
        return float.__repr__(v) if math.isfinite(v) else "null"
    if type(value) is int:
        return str(value)
    return html.escape(json.dumps(_jsonable(value), allow_nan=False), quote=True)


def _span(attrs: dict, value, spec: str) -> str:
    a = "".join(f' {k}="{html.escape(str(x), quote=True)}"' for k, x in attrs.items())
    return f'<span{a} data-value="{_json_attr(value)}">{_fmt(value, spec)}</span>'


def _n(rep: dict, parts: Sequence, spec: str = ".4g") -> str:
    """A report value with its ``data-key``; a dash (and no key) where the report lacks it."""
    v = _walk(rep, parts)
    if v is _MISSING:
        return "—"
    return _span({"data-key": key_path(parts)}, v, spec)


def _t(table: str, row: int, col: str, value, spec: str = ".4g") -> str:
    """A table value (points, photos, models, image_residuals) with its origin (``table`` and
    ``col`` are the code's own names: no escaping needed)."""
    if type(value) is float and math.isfinite(value):  # the bulk of the tables: _json_attr and _fmt inlined
        return (f'<span data-table="{table}" data-row="{row}" data-col="{col}" data-value="{value!r}">'
                f"{value:{spec}}</span>")
    return (f'<span data-table="{table}" data-row="{row}" data-col="{col}" data-value="{_json_attr(value)}">'
            f"{_fmt(value, spec)}</span>")


def _table(headers: Sequence[str], rows: Sequence[Sequence[str]], left: int = 1,
           classes: Sequence[str] | None = None) -> str:
    """An HTML table; cells are HTML already; the first ``left`` columns align left."""
    def cls(i: int) -> str:
        return ' class="l"' if i < left else ""
    head = "".join(f"<th{cls(i)}>{h}</th>" for i, h in enumerate(headers))
    body = []
    for k, r in enumerate(rows):
        rc = classes[k] if classes else ""
        tr = f'<tr class="{rc}">' if rc else "<tr>"
        body.append(tr + "".join(f"<td{cls(i)}>{c}</td>" for i, c in enumerate(r)) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _kv(rows: Sequence[tuple[str, str]]) -> str:
    return '<table class="kv"><tbody>' + "".join(f"<tr><th>{k}</th><td>{v}</td></tr>" for k, v in rows) + \
        "</tbody></table>"


def _section(title: str, content: str, anchor: str) -> str:
    return f'<section id="{anchor}"><h2>{title}</h2>{content}</section>'


def _note(text: str) -> str:
    return f'<p class="note">{text}</p>'


def _scroll(content: str, n_rows: int, limit: int = 14) -> str:
    return f'<div class="scroll">{content}</div>' if n_rows > limit else content


# --------------------------------------------------------------------------- sections


def _title(sol: Solution) -> str:
    rep = sol.report
    return (f"<h1>Aerotriangulation report: {_n(rep, ('project',))}</h1>"
            f'<p class="sub">aerotri {_n(rep, ("aerotri_version",))} · method {_n(rep, ("method",))}'
            f" · CRS {_n(rep, ('crs',))}</p>")


def _alerts(rep: dict) -> str:
    b = rep.get("bundle") or {}
    blunders, rejections = b.get("blunders") or [], b.get("rejections") or []
    if not blunders and not rejections:
        if "critical_w" in b:
            return (f'<div class="ok">No observation is flagged: every |w| is below the critical value '
                    f"{_n(rep, ('bundle', 'critical_w'), '.3f')}.{_chance(rep)}</div>")
        return ""
    out = ['<div class="alert" id="flagged">', f"<p>{_chance(rep)}</p>" if _chance(rep) else ""]
    if blunders:
        out.append(f"<h2>⚠ {len(blunders)} observation(s) flagged as blunders "
                   f"(|w| &gt; {_n(rep, ('bundle', 'critical_w'), '.3f')})</h2>")
        order = sorted(range(len(blunders)), key=lambda i: -abs(_w_of(blunders[i])))
        rows = [[_n(rep, ("bundle", "blunders", i, "kind")), _n(rep, ("bundle", "blunders", i, "photo")),
                 _n(rep, ("bundle", "blunders", i, "point")), _n(rep, ("bundle", "blunders", i, "w"), ".2f")]
                for i in order]
        out.append(_scroll(_table(["kind", "photo", "point", "|w|"], rows, left=3), len(rows), 10) +
                   _note("Largest |w| first."))
    if rejections:
        out.append(f"<h2>⚠ {len(rejections)} observation(s) rejected by data snooping</h2>")
        cols = ["iteration", "kind", "photo", "point", "component", "w"]
        rows = [[_n(rep, ("bundle", "rejections", i, c), ".2f" if c == "w" else ".4g") for c in cols]
                for i in range(len(rejections))]
        out.append(_scroll(_table(cols, rows, left=5), len(rows), 10))
    out.append("<p>Their image residuals are drawn in red in the image residual plots; see "
               '<a href="#image-residuals">image residuals</a> and <a href="#control">control</a>.</p></div>')
    return "".join(out)


def _chance(rep: dict) -> str:
    """What chance alone gives at the level of the tests (report.json bundle.snooping)."""
    s = (rep.get("bundle") or {}).get("snooping") or {}
    if not s.get("n_tests"):
        return ""
    level = (f"block-wise level {_n(rep, ('bundle', 'snooping', 'alpha_block'))}, "
             if s.get("alpha_block") is not None else "")
    return (f" {_n(rep, ('bundle', 'snooping', 'n_tests'), 'd')} w-tests at the test-wise level "
            f"{_n(rep, ('bundle', 'snooping', 'alpha_test'))} ({level}Šidák): chance alone flags "
            f"{_n(rep, ('bundle', 'snooping', 'expected_false_alarms'))} of them in a clean block.")


def _w_of(entry: dict) -> float:
    w = entry.get("w")
    return float(w) if _finite(w) else 0.0


def _summary(sol: Solution) -> str:
    rep = sol.report
    method = str(rep.get("method", sol.method))
    origin = rep.get("origin") or {}
    org = ", ".join(f"{c} {_n(rep, ('origin', c), '.3f')}" for c in ("E", "N", "H") if c in origin)
    if "lat_deg" in origin:
        org += (f" (lat {_n(rep, ('origin', 'lat_deg'), '.7f')}°, lon {_n(rep, ('origin', 'lon_deg'), '.7f')}°,"
                f" h {_n(rep, ('origin', 'h_m'), '.3f')} m)")
    counts = rep.get("counts") or {}
    rows = [
        ("Project", _n(rep, ("project",))),
        ("Method", f"{_n(rep, ('method',))}: {html.escape(_METHODS.get(method, ''))}"
                   + (", then polynomial strip/block adjustment" if "polynomial" in rep else "")),
        ("CRS", _n(rep, ("crs",))),
        ("Local frame origin", org or "—"),
        ("σ₀ (sigma0)", f"{_n(rep, ('sigma0',), '.4f')} — {_n(rep, ('sigma0_source',))}"),
        ("Redundancy", _n(rep, ("redundancy",), ".6g")),
        ("Iterations", _n(rep, ("iterations",))),
        ("Counts", ", ".join(f"{html.escape(k)} {_n(rep, ('counts', k))}" for k in counts) or "—"),
        ("Check points RMSE (m)", _rmse_line(rep, "check_points")),
        ("Control points RMSE (m)", _rmse_line(rep, "control_points")),
        ("Absolute orientation m.s.e. (eq. 23)", _mse_text(rep)),
    ]
    out = [_kv(rows), _timings(rep), _warnings(rep)]
    return _section("Summary", "".join(out), "summary")


def _mse_text(rep: dict) -> str:
    v = _walk(rep, ("absolute_orientation", "mse_m"))
    text = _n(rep, ("absolute_orientation", "mse_m"), ".4f")
    return f"{text} m" if _finite(v) else f"{text} (no absolute orientation of strips in this run)"


def _rmse_line(rep: dict, group: str) -> str:
    g = rep.get(group) or {}
    if not g.get("n"):
        return "none"
    axes = " ".join(f"{c} {_n(rep, (group, f'rmse_{c}'), '.3f')}" for c in "ENH")
    return f"{axes} (n = {_n(rep, (group, 'n'))})"


def _timings(rep: dict) -> str:
    t = rep.get("timings_s") or {}
    if not t:
        return ""
    rows = [[html.escape(k.replace("_", " ")), _n(rep, ("timings_s", k), ".4f")] for k in t]
    total = sum(v for v in t.values() if _finite(v))
    rows.append(["<b>total</b>", f"<b>{total:.4f}</b>"])
    return "<h3>Timings per stage (s)</h3>" + _table(["stage", "seconds"], rows)


def _warnings(rep: dict) -> str:
    w = rep.get("warnings") or []
    if not w:
        return '<div class="ok">No warnings.</div>'
    items = "".join(f"<li>{_n(rep, ('warnings', i))}</li>" for i in range(len(w)))
    box = f'<div class="scroll"><ul>{items}</ul></div>' if len(w) > 16 else f"<ul>{items}</ul>"
    return f'<div class="warn"><h3>{len(w)} warning(s)</h3>{box}</div>'


def _interior(rep: dict) -> str:
    io_rows = rep.get("interior_orientation") or []
    out = []
    if not io_rows:
        out.append(_note("No interior orientation from fiducial marks (digital camera: pixels → mm); "
                         "no residuals."))
    else:
        marks: list[str] = []
        for r in io_rows:
            for m in r.get("marks") or []:
                if str(m.get("mark")) not in marks:
                    marks.append(str(m.get("mark")))
        head = ["photo", "model", "RMS (µm)"] + [f"mark {html.escape(m)}<br>vx, vy (µm)" for m in marks]
        rows = [_io_row(rep, i, r, marks) for i, r in enumerate(io_rows)]
        out.append(_scroll(_table(head, rows, left=2), len(rows)))
    corr = rep.get("corrections_max_um") or {}
    if corr:
        rows = [[html.escape(k.replace("_", " ")), _n(rep, ("corrections_max_um", k), ".3f")] for k in corr]
        out.append("<h3>Image refinement: largest correction applied (µm)</h3>" +
                   _table(["correction", "max (µm)"], rows))
    return _section("Interior orientation and image refinement", "".join(out), "interior")


def _io_row(rep: dict, i: int, r: dict, marks: list[str]) -> list[str]:
    base = ("interior_orientation", i)
    cells = [_n(rep, base + ("photo",)), _n(rep, base + ("model",)), _n(rep, base + ("rms_um",), ".2f")]
    where = {str(m.get("mark")): k for k, m in enumerate(r.get("marks") or [])}
    for m in marks:
        k = where.get(m)
        cells.append("" if k is None else
                     f"{_n(rep, base + ('marks', k, 'vx_um'), '.2f')}, {_n(rep, base + ('marks', k, 'vy_um'), '.2f')}")
    return cells


def _relative(sol: Solution) -> str:
    rep = sol.report
    if not sol.models:
        return _section("Relative orientation", _note("No model was formed (no relative orientation)."),
                        "relative")
    head = ["left", "right", "strip", "points", "iterations", "by", "bz", "ω (°)", "φ (°)", "κ (°)",
            "parallax RMS (µm)", "scale discrepancy (m)"]
    specs = {"by": ".5f", "bz": ".5f", "omega_deg": ".4f", "phi_deg": ".4f", "kappa_deg": ".4f",
             "rms_parallax_um": ".2f", "scale_discrepancy_m": ".3f"}
    cols = ["left", "right", "strip", "n_points", "iterations", "by", "bz", "omega_deg", "phi_deg",
            "kappa_deg", "rms_parallax_um", "scale_discrepancy_m"]
    rows = [[_t("models", i, c, m.get(c), specs.get(c, ".4g")) for c in cols] for i, m in enumerate(sol.models)]
    top = (f"<p>{len(sol.models)} model(s); largest number of iterations "
           f"{_n(rep, ('relative_orientation', 'max_iterations'))}; RMS y-parallax over all models "
           f"{_n(rep, ('relative_orientation', 'rms_parallax_um'), '.2f')} µm (eq. 11, at photo scale). "
           "by, bz are fractions of bx = 1; angles are the right photo's in the strip frame.</p>")
    return _section("Relative orientation", top + _scroll(_table(head, rows, left=3), len(rows)), "relative")


def _absolute(sol: Solution, data: PlotData) -> str:
    rep = sol.report
    out = [f"<p>m.s.e. of the absolute orientation (eq. 23): <b>{_mse_text(rep)}</b>. Residuals are "
           "given − computed, in metres.</p>"]
    per = (rep.get("absolute_orientation") or {}).get("per_strip") or []
    if per:
        out.append("<h3>Absolute orientation per strip</h3>" +
                   _dict_table(rep, ("absolute_orientation", "per_strip"), per,
                               {"mse_m": ".4f", "scale": ".7f", "omega_deg": ".4f", "phi_deg": ".4f",
                                "kappa_deg": ".4f", "shift_m": ".3f", "vpv": ".2f"}))
    out.append("<h3>Statistics (m)</h3>" + _stat_table(rep))
    out.append(_control_table(sol, "control_points", "Control points"))
    out.append(_control_table(sol, "check_points", "Check points (never used in the solution)"))
    out.append(_figure(plots.plot_map, data, "Point map",
                       "Tie points (dots), control (triangles: filled XYZ, open XY, grey Z), check points "
                       "(squares) and camera stations (crosses, joined per strip). Arrows: horizontal "
                       "residuals (given − computed) of control and check points, exaggerated as the "
                       "scale bar says."))
    out.append(_figure(plots.plot_control_residuals, data, "Control and check point residuals",
                       "Residuals E, N, H (given − computed) of each control point (left) and check point "
                       "(right of the dashed line), in metres."))
    return _section("Absolute orientation, control and check points", "".join(out), "control")


def _stat_table(rep: dict) -> str:
    cols = ["n", "rmse_E", "rmse_N", "rmse_H", "max_abs_E", "max_abs_N", "max_abs_H"]
    head = ["", "n", "RMSE E", "RMSE N", "RMSE H", "max |E|", "max |N|", "max |H|"]
    rows = [[label] + [_n(rep, (g, c), ".4g" if c == "n" else ".4f") for c in cols]
            for g, label in (("control_points", "control"), ("check_points", "check"))]
    return _table(head, rows)


def _control_table(sol: Solution, group: str, title: str) -> str:
    rep = sol.report
    pts = (rep.get(group) or {}).get("points") or []
    if not pts:
        return f"<h3>{title}</h3>" + _note("none")
    b = rep.get("bundle") or {}
    crit = b.get("critical_w")
    wrow = {str(c.get("point")): j for j, c in enumerate(b.get("control_residuals") or [])}
    with_w = group == "control_points" and bool(wrow)
    head = ["point", "type", "res E", "res N", "res H"] + (["w E", "w N", "w H"] if with_w else [])
    rows, classes = [], []
    for i, p in enumerate(pts):
        cells = [_n(rep, (group, "points", i, c), ".4f" if c.startswith("res") else ".4g")
                 for c in ("point", "type", "res_E", "res_N", "res_H")]
        bad = False
        j = wrow.get(str(p.get("point")))
        if with_w:
            for c in ("w_E", "w_N", "w_H"):
                if j is None:
                    cells.append("—")
                    continue
                w = b["control_residuals"][j].get(c)
                big = _finite(w) and _finite(crit) and abs(w) > crit
                bad = bad or big
                cell = _n(rep, ("bundle", "control_residuals", j, c), ".2f")
                cells.append(f'<span class="bad">{cell}</span>' if big else cell)
        rows.append(cells)
        classes.append("bad" if bad else "")
    note = ""
    if with_w:
        note = _note(f"w: normalised residuals of the bundle's control observations; red where |w| exceeds "
                     f"the critical value {_n(rep, ('bundle', 'critical_w'), '.3f')}.")
    return f"<h3>{title}</h3>" + _scroll(_table(head, rows, left=2, classes=classes), len(rows)) + note


def _polynomial(rep: dict) -> str:
    """The ``polynomial`` section: summary, per strip table, coefficients; unknown shapes generically."""
    poly = rep.get("polynomial")
    if poly is None:
        return ""
    if not isinstance(poly, dict):
        return _section("Polynomial adjustment", _generic(rep, ("polynomial",), poly), "polynomial")
    base = ("polynomial",)
    out = []
    scalars = [(html.escape(str(k)), _cell_generic(rep, base + (k,), v, ".6g")) for k, v in poly.items()
               if k not in ("per_strip", "warnings")]
    if scalars:
        out.append(_kv(scalars))
    per = poly.get("per_strip")
    if isinstance(per, list) and per and all(isinstance(r, dict) for r in per):
        summary = [{k: v for k, v in r.items() if k != "coefficients"} for r in per]
        specs = {k: ".4f" for r in summary for k in r if str(k).endswith("_m")}
        out.append("<h3>Per strip</h3>" + _dict_table(rep, base + ("per_strip",), summary, specs) +
                   _note("Lists of three are E, N, H; residuals are given − computed (m)."))
        for i, r in enumerate(per):
            if "coefficients" in r:
                out.append(f"<h3>Coefficients (strip {_n(rep, base + ('per_strip', i, 'strip'))})</h3>" +
                           _coefficients(rep, base + ("per_strip", i, "coefficients"), r["coefficients"]))
    elif per is not None:
        out.append(_generic(rep, base + ("per_strip",), per))
    for i in range(len(poly.get("warnings") or [])):
        out.append(f'<div class="warn">{_n(rep, base + ("warnings", i))}</div>')
    return _section("Polynomial adjustment", "".join(out), "polynomial")


def _coefficients(rep: dict, parts: tuple, c) -> str:
    """Planimetric a_k, b_k and height terms h_j as tables when they have that shape."""
    if not isinstance(c, dict):
        return _generic(rep, parts, c)
    out, done = [], set()
    plan = c.get("planimetric_m")
    if isinstance(plan, list) and all(isinstance(x, (list, tuple)) and len(x) == 2 for x in plan):
        rows = [[str(k), _n(rep, parts + ("planimetric_m", k, 0), ".6g"), _n(rep, parts + ("planimetric_m", k, 1),
                                                                          ".6g")] for k in range(len(plan))]
        out.append(_table(["k", "a_k (m)", "b_k (m)"], rows))
        done.add("planimetric_m")
    terms, hm = c.get("height_terms"), c.get("height_m")
    if isinstance(hm, list) and isinstance(terms, list) and len(terms) == len(hm):
        rows = [[_n(rep, parts + ("height_terms", j)), _n(rep, parts + ("height_m", j), ".6g")]
                for j in range(len(hm))]
        out.append(_table(["height term", "h_j (m)"], rows))
        done |= {"height_terms", "height_m"}
    rest = {k: v for k, v in c.items() if k not in done}
    if rest:
        out.append(_kv([(html.escape(str(k)), _cell_generic(rep, parts + (k,), v, ".6g")) for k, v in rest.items()]))
    return '<div style="display:flex;gap:24px;flex-wrap:wrap;align-items:flex-start">' + "".join(out) + "</div>"


def _stations(sol: Solution) -> str:
    if not sol.photos:
        return ""
    cols = ["photo", "strip", "E", "N", "H", "omega_deg", "phi_deg", "kappa_deg"]
    head = ["photo", "strip", "E", "N", "H", "ω (°)", "φ (°)", "κ (°)"]
    specs = {"E": ".3f", "N": ".3f", "H": ".3f", "omega_deg": ".5f", "phi_deg": ".5f", "kappa_deg": ".5f"}
    rows = [[_t("photos", i, c, p.get(c), specs.get(c, ".4g")) for c in cols] for i, p in enumerate(sol.photos)]
    text = _note("Angles: R = Rκ·Rφ·Rω relative to the east-north-up axes at the project origin; "
                 "precisions are in the precision section.")
    return _section("Exterior orientation (camera stations)", text + _scroll(_table(head, rows, left=2),
                                                                             len(rows)), "stations")


def _image_section(sol: Solution, data: PlotData) -> str:
    rows = sol.image_residuals
    if not rows:
        return _section("Image residuals", _note("No image residuals."), "image-residuals")
    strip_like = all(not _finite(r.get("w_x")) for r in rows)
    text = ("<p>Image residuals (measured − computed, µm) in each photo's frame: "
            + ("reprojection residuals of the final points with the final exterior orientation."
               if strip_like else
               "the bundle's residuals; red circled arrows are flagged blunders, orange ones rejected.")
            + "</p>")
    out = [text, _scroll(_photo_rms_table(data), len(sol.photos)),
           _figure(plots.plot_image_residuals, data, "Image residuals per photo",
                   "One panel per photo, image coordinates in mm; arrows are the residuals, exaggerated as "
                   "the scale bar in the first panel says.")]
    if not strip_like:
        out.append(_figure(plots.plot_w_histogram, data, "Normalised residuals",
                           "Histogram of the normalised residuals w (image x and y, and control E, N, H) "
                           "with the standard normal density and the critical value of the test (red)."))
    return _section("Image residuals", "".join(out), "image-residuals")


def _photo_rms_table(data: PlotData) -> str:
    head = ["photo", "observations", "RMS vx (µm)", "RMS vy (µm)", "max |v| (µm)", "flagged"]
    n, rx, ry, mx, flagged = data.photo_rms()
    rows = [[html.escape(pid), str(int(n[k])), _fmt(float(rx[k]), ".2f"), _fmt(float(ry[k]), ".2f"),
             _fmt(float(mx[k]), ".2f"), f'<span class="bad">{int(flagged[k])}</span>' if flagged[k] else "0"]
            for k, pid in enumerate(data.groups)]
    return "<h3>Per photo (computed from image_residuals)</h3>" + _table(head, rows)


def _precision(sol: Solution, data: PlotData) -> str:
    rep = sol.report
    out = []
    b = rep.get("bundle")
    if b:
        out.append(_bundle_stats(rep))
    has_pt = any(_finite(p.get("sigma_E")) for p in sol.points)
    has_ph = any(_finite(p.get("sigma_E")) for p in sol.photos)
    if not (has_pt or has_ph):
        out.append(_note("No precisions were estimated by this method (the bundle adjustment estimates "
                         "them: --method bundle)."))
        return _section("Precision", "".join(out), "precision")
    if has_ph:
        out.append(_photo_sigma_table(sol))
    if has_pt:
        out.append(_point_sigma_summary(sol))
    out.append(_figure(plots.plot_ellipses, data, "Precision ellipses",
                       "1σ horizontal standard ellipses (σE, σN; their correlation is not in the outputs) "
                       "of points, coloured by σH, and of camera stations (black); points and stations "
                       "have their own exaggeration, each given by its scale bar."))
    return _section("Precision", "".join(out), "precision")


def _bundle_stats(rep: dict) -> str:
    b = rep["bundle"]
    base = ("bundle",)
    rows = [
        ("Observations / unknowns", f"{_n(rep, base + ('observations',))} / {_n(rep, base + ('unknowns',))}"),
        ("Redundancy", _n(rep, ("redundancy",), ".6g")),
        ("σ₀ (a posteriori)", _n(rep, ("sigma0",), ".4f")),
        ("Cost ½·vᵀPv", _n(rep, base + ("cost",), ".6g")),
        ("Iterations (last solve / total)",
         f"{_n(rep, base + ('iterations',))} / {_n(rep, base + ('total_iterations',))}"),
        ("Critical |w|", _n(rep, base + ("critical_w",), ".4f")),
        ("Seconds per iteration", ", ".join(_n(rep, base + ("iteration_seconds", i), ".4f")
                                            for i in range(len(b.get("iteration_seconds") or []))) or "—"),
        ("Covariance (s)", _n(rep, base + ("covariance_seconds",), ".4f")),
    ]
    out = ["<h3>Bundle adjustment</h3>", _kv(rows)]
    vc = b.get("variance_components") or {}
    if vc:
        head = ["group", "observations", "redundancy", "σ₀", "σ₀²"]
        cols = [("n_observations", ".6g"), ("redundancy", ".2f"), ("sigma0", ".4f"), ("sigma0_sq", ".4f")]
        rows2 = [[_fmt(g)] + [_n(rep, base + ("variance_components", g, c), s) for c, s in cols] for g in vc]
        out.append("<h3>Variance components</h3>" + _table(head, rows2))
    out.append(_photo_observations(rep))
    extra = {k: v for k, v in b.items() if k not in _KNOWN_BUNDLE_KEYS}
    for k, v in extra.items():
        out.append(f"<h3>{html.escape(k)}</h3>" + _generic(rep, ("bundle", k), v))
    return "".join(out)


_PHOTO_OBSERVATIONS = {"gnss": "GNSS camera positions (m)", "imu": "IMU attitudes (°)",
                       "level prior": "Level prior ω = φ = 0 (°; a prior: its w is shown, not tested)"}


def _photo_observations(rep: dict) -> str:
    """``bundle.photo_observations``: per kind a table of each photo's residuals and w-tests."""
    kinds = rep["bundle"].get("photo_observations") or {}
    crit = rep["bundle"].get("critical_w")
    out = []
    for kind, rows in kinds.items():
        if not rows:
            continue
        cols = [c for c in rows[0] if c != "photo"]
        head = ["photo"] + [c.replace("res_", "res ").replace("_deg", "").replace("w_", "w ") for c in cols]
        body = []
        for i, r in enumerate(rows):
            cells = [_n(rep, ("bundle", "photo_observations", kind, i, "photo"))]
            for c in cols:
                cell = _n(rep, ("bundle", "photo_observations", kind, i, c), ".2f" if c.startswith("w_") else ".4g")
                w = r.get(c)
                big = kind != "level prior" and c.startswith("w_") and _finite(w) and _finite(crit) and abs(w) > crit
                cells.append(f'<span class="bad">{cell}</span>' if big else cell)
            body.append(cells)
        title = _PHOTO_OBSERVATIONS.get(kind, kind)
        out.append(f"<h3>{html.escape(title)}</h3>" + _scroll(_table(head, body), len(body)))
    return "".join(out)


def _photo_sigma_table(sol: Solution) -> str:
    cols = ["sigma_E", "sigma_N", "sigma_H", "sigma_omega_deg", "sigma_phi_deg", "sigma_kappa_deg"]
    head = ["photo", "σE (m)", "σN (m)", "σH (m)", "σω (°)", "σφ (°)", "σκ (°)"]
    rows = [[_t("photos", i, "photo", p.get("photo"))] +
            [_t("photos", i, c, p.get(c), ".4f" if c in ("sigma_E", "sigma_N", "sigma_H") else ".5f")
             for c in cols] for i, p in enumerate(sol.photos)]
    return "<h3>Camera stations</h3>" + _scroll(_table(head, rows), len(rows))


def _point_sigma_summary(sol: Solution) -> str:
    head = ["type", "points", "RMS σE", "RMS σN", "RMS σH", "max σE", "max σN", "max σH"]
    rows = []
    types = sorted({str(p["type"]) for p in sol.points}, key=lambda t: (t == "TIE", t))
    for typ in types:
        s = np.array([[p["sigma_E"], p["sigma_N"], p["sigma_H"]] for p in sol.points if str(p["type"]) == typ],
                     dtype=float).reshape(-1, 3)
        s = s[np.isfinite(s).all(axis=1)]
        if not len(s):
            continue
        rms, mx = np.sqrt(np.mean(s**2, axis=0)), np.max(s, axis=0)
        rows.append([html.escape(typ), str(len(s))] + [f"{x:.4f}" for x in (*rms, *mx)])
    return ("<h3>Points (m; computed from the points table, per type)</h3>" + _table(head, rows) +
            _note("Every point's σ is in the points table at the end of the report and in points.csv."))


def _points_appendix(sol: Solution) -> str:
    """Every point up to ``_MAX_TABLE_ROWS``; beyond, every control and check point and the first
    tie points (a table nobody reads in full; points.csv has them all), in the table's order."""
    if not sol.points:
        return ""
    cols = ["point", "type", "n_photos", "E", "N", "H", "sigma_E", "sigma_N", "sigma_H", "res_E", "res_N", "res_H"]
    head = ["point", "type", "photos", "E", "N", "H", "σE", "σN", "σH", "res E", "res N", "res H"]
    n = len(sol.points)
    if n <= _MAX_TABLE_ROWS:
        index = list(range(n))
        more, summary = "", f"All {n} points (m)"
    else:
        known = [i for i, p in enumerate(sol.points) if p.get("type") != "TIE"]
        ties = [i for i, p in enumerate(sol.points) if p.get("type") == "TIE"]
        index = sorted(known + ties[:max(0, _MAX_TABLE_ROWS - len(known))])
        more = _note(f"{len(index)} of {n} points: every control and check point ({len(known)}) and the first "
                     f"{len(index) - len(known)} tie points; all are in points.csv.")
        summary = f"{len(index)} of {n} points (m)"
    rows = [[_t("points", i, c, sol.points[i].get(c), ".3f" if c in ("E", "N", "H") else ".4f"
                if c != "n_photos" else ".4g") for c in cols] for i in index]
    return (f'<section id="points"><h2>Points</h2><details><summary>{summary}</summary>'
            f"{_table(head, rows, left=2)}{more}</details></section>")


def _other(rep: dict) -> str:
    extra = [k for k in rep if k not in _KNOWN_KEYS]
    if not extra:
        return ""
    out = "".join(f"<h3>{html.escape(str(k))}</h3>{_generic(rep, (k,), rep[k])}" for k in extra)
    return _section("Other report content", out, "other")


def _footer(rep: dict) -> str:
    files = rep.get("files") or []
    listed = (" The files of this run: " + ", ".join(_n(rep, ("files", i)) for i in range(len(files))) + "."
              if files else "")
    return ("<footer>Written by aerotri " + _fmt(rep.get("aerotri_version", "")) +
            ". Every number from report.json carries its path (data-key) and full-precision value "
            "(data-value); the text shows it rounded. Tables in full: points.csv, photos.csv, models.csv, "
            "image_residuals.csv." + listed + "</footer>")


def _dict_table(rep: dict, parts: tuple, rows: list, specs: dict[str, str]) -> str:
    """A list of dicts from the report as a table, every cell with its data-key."""
    cols: list[str] = []
    for r in rows:
        for k in r:
            if k not in cols:
                cols.append(k)
    body = [[_cell_generic(rep, parts + (i, c), r.get(c, _MISSING), specs.get(c, ".6g")) for c in cols]
            for i, r in enumerate(rows)]
    lead = sum(1 for c in cols[:2] if all(isinstance(r.get(c), str) for r in rows))
    return _scroll(_table([html.escape(str(c).replace("_", " ")) for c in cols], body, left=max(lead, 1)), len(body))


def _cell_generic(rep: dict, parts: tuple, v, spec: str) -> str:
    if v is _MISSING:
        return ""
    if isinstance(v, dict) or (isinstance(v, list) and v and all(isinstance(x, dict) for x in v)):
        return _generic(rep, parts, v)
    if isinstance(v, (list, tuple)):
        items = [_cell_generic(rep, parts + (i,), x, spec) for i, x in enumerate(v)]
        items = [f"[{x}]" if isinstance(v[i], (list, tuple)) else x for i, x in enumerate(items)]
        return ", ".join(items)
    return _n(rep, parts, spec)


def _generic(rep: dict, parts: tuple, v) -> str:
    """Any report value: dicts as key/value tables, lists of dicts as tables, numbers keyed."""
    if isinstance(v, dict):
        return _kv([(html.escape(str(k)), _cell_generic(rep, parts + (k,), x, ".6g")) for k, x in v.items()])
    if isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
        return _dict_table(rep, parts, v, {})
    if isinstance(v, list) and v and all(isinstance(x, str) for x in v):
        items = "".join(f"<li>{_n(rep, parts + (i,))}</li>" for i in range(len(v)))
        return f'<div class="scroll"><ul>{items}</ul></div>' if len(v) > 12 else f"<ul>{items}</ul>"
    if isinstance(v, list):
        return "<p>" + (_cell_generic(rep, parts, v, ".6g") or "—") + "</p>"
    return f"<p>{_n(rep, parts, '.6g')}</p>"



# --------------------------------------------------------------------------- figures


def _figure(plot: Callable, data: PlotData, title: str, caption: str) -> str:
    """A plot as inline SVG with caption; a note instead when it cannot be drawn."""
    try:
        svg = plot(data)
    except Exception as exc:  # a plot must never cost the run its outputs
        return _note(f"{html.escape(title)}: plot could not be drawn ({html.escape(type(exc).__name__)}: "
                     f"{html.escape(str(exc))}).")
    if svg is None:
        return ""
    return f"<figure>{svg}<figcaption><b>{html.escape(title)}.</b> {caption}</figcaption></figure>"
