"""dem.html: the report of a DEM run (``aerotri dem``), in the house style of report.html.

One self-contained file: the CSS of ``html``, a summary and a table of the stereo models whose
numbers carry ``data-key`` (their dotted path in ``dem.json``) and ``data-value`` as in
report.html, the shaded relief of the DEM (a PNG inlined as a data URI, drawn by the caller
from the DEM's overview) and the histogram of the cells' σ (inline SVG drawn by ``svg``).
No scripts, no external links.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np

from . import colours
from .html import _CSS
from .sections import _kv, _n, _note, _section, _table
from .svg import VIRIDIS, Box, Figure, LegendEntry

TICK_PX, LABEL_PX, TITLE_PX = 11.0, 13.0, 16.0


def sigma_histogram(sigma_m: np.ndarray, title: str = "σ of the DEM's cells") -> str | None:
    """The histogram of the cells' σ (m) as an SVG figure, with the median marked; None when empty."""
    s = np.asarray(sigma_m, float)
    s = s[np.isfinite(s) & (s > 0)]
    if not s.size:
        return None
    hi = float(np.percentile(s, 99.5)) * 1.15
    bins = np.linspace(0.0, hi if hi > 0 else 1.0, 51)
    counts = np.histogram(np.clip(s, 0, bins[-1]), bins)[0]
    width, height = 900.0, 380.0
    fig = Figure(width, height, title, "fig-dem-sigma")
    ax = fig.axes(Box(80.0, 40.0, width - 110.0, height - 100.0), (0.0, float(bins[-1])),
                  (0.0, float(counts.max()) * 1.12 or 1.0))
    ax.stairs(bins, counts, colours.FOOTPRINT, cls="sigma")
    med = float(np.median(s))
    ax.vline(med, colours.FLAGGED, 1.3, dash="5 3", cls="median")
    ax.x_axis(size_px=TICK_PX, grid=False)
    ax.y_axis(size_px=TICK_PX, grid=True)
    ax.frame()
    ax.xlabel("σ of a cell's height (m)", LABEL_PX)
    ax.ylabel("cells", LABEL_PX)
    ax.title(title, TITLE_PX)
    ax.legend([LegendEntry(f"cells ({s.size} sampled)", "box", colours.FOOTPRINT),
               LegendEntry(f"median {med:.3g} m", "line", colours.FLAGGED, width_px=1.3, dash="5 3")],
              "upper right", size_px=TICK_PX)
    return fig.svg()


def _img(png: bytes, alt: str) -> str:
    data = base64.b64encode(png).decode("ascii")
    return f'<img src="data:image/png;base64,{data}" alt="{html.escape(alt)}" style="max-width:100%;border:1px ' \
           'solid #e3e6ec">'


def render(summary: dict, hillshade_png: bytes | None, sigma_m: np.ndarray) -> str:
    """The whole dem.html from dem.json's content (``summary``), the shaded relief and σ samples."""
    rep = summary
    name = html.escape(str(rep.get("project", "")))
    head = (f"<h1>Digital elevation model: {name}</h1><p class=\"sub\">{html.escape(str(rep.get('solution', '')))} — "
            f"made by dense matching of {len(rep.get('models', []))} stereo model(s)</p>")
    rows = [
        ("cell size (GSD)", _n(rep, ("gsd_m",), ".4g") + " m"),
        ("grid", _n(rep, ("grid", "width"), "d") + " × " + _n(rep, ("grid", "height"), "d") + " cells"),
        ("CRS", _n(rep, ("crs",), "s")),
        ("heights", _n(rep, ("vertical_reference",), "s")),
        ("matching", _n(rep, ("matcher",), "s")),
        ("coverage of the stereo area", _n(rep, ("coverage",), ".1%")),
        ("filled", (_n(rep, ("filled",), ".1%") + f" ({html.escape(str(rep.get('fill')))})") if rep.get("fill")
         else "no fill: cells without a match are nodata"),
        ("height range", _n(rep, ("height_range_m", 0), ".2f") + " … " + _n(rep, ("height_range_m", 1), ".2f")
         + " m"),
        ("σ of a cell: median, 90 %", _n(rep, ("accuracy", "sigma_median_m"), ".3g") + " m, "
         + _n(rep, ("accuracy", "sigma_p90_m"), ".3g") + " m"),
        ("of which the orientation", _n(rep, ("accuracy", "orientation_sigma_m"), ".3g") + " m"),
    ]
    summary_html = _kv(rows) + _note(html.escape(str((rep.get("accuracy") or {}).get("statement", ""))))
    mrows = []
    for i, m in enumerate(rep.get("models", [])):
        def k(key: str, spec: str, i: int = i) -> str:
            return _n(rep, ("models", i, key), spec)
        mrows.append([k("left", "s") + "–" + k("right", "s"), k("kind", "s"), k("base_height", ".3f"),
                      k("overlap", ".0%"), k("match_gsd_m", ".3g"), k("pixels", "d"), k("matched", "d"),
                      k("sigma_disparity_px", ".3f"), k("sigma_h_m", ".3g")])
    models_html = _table(["model", "kind", "B/H", "overlap", "matching pixel (m)", "pixels", "matched",
                          "σ disparity (px)", "σ height of a match (m)"], mrows, left=2)
    parts = [head, _section("Summary", summary_html, "summary"), _section("Stereo models", models_html, "models")]
    if hillshade_png is not None:
        caption = ("<b>Shaded relief.</b> dem.tif from its overview: heights in colour (viridis, "
                   f"{_n(rep, ('relief', 'low_m'), '.1f')} … {_n(rep, ('relief', 'high_m'), '.1f')} m), lit from the "
                   f"north-west at 45° with the relief exaggerated {_n(rep, ('relief', 'exaggeration'), '.3g')} ×; "
                   "white: no height.")
        figure = f"<figure>{_img(hillshade_png, 'shaded relief of the DEM')}<figcaption>{caption}</figcaption></figure>"
        parts.append(_section("Shaded relief", figure, "relief"))
    svg = sigma_histogram(sigma_m)
    if svg is not None:
        parts.append(_section("Precision", f"<figure>{svg}<figcaption><b>σ of the cells.</b> dem_sigma.tif: the "
                              "precision of each cell's height from the intersection geometry and the matching "
                              "precision, with the orientation's part.</figcaption></figure>", "precision"))
    warnings = rep.get("warnings") or []
    if warnings:
        parts.append(_section("Warnings", "<ul>" + "".join(f"<li>{_n(rep, ('warnings', i), 's')}</li>"
                                                           for i in range(len(warnings))) + "</ul>", "warnings"))
    parts.append("<footer>Written by aerotri " + html.escape(str(rep.get("aerotri_version", ""))) +
                 ". Every number from dem.json carries its path (data-key) and full-precision value "
                 "(data-value).</footer>")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>aerotri DEM: {name}</title><style>{_CSS}</style></head>"
            f"<body><main>{''.join(parts)}</main></body></html>\n")


def write_dem_html(summary: dict, hillshade_png: bytes | None, sigma_m: np.ndarray, path) -> None:
    Path(path).write_text(render(summary, hillshade_png, sigma_m), encoding="utf-8")


def relief_rgb(z: np.ndarray, shade: np.ndarray) -> np.ndarray:
    """A shaded relief as RGB (h × w × 3 uint8): the heights in viridis (2nd to 98th percentile)
    darkened by the shade, white where there is no height."""
    ok = np.isfinite(z) & np.isfinite(shade)
    out = np.full(z.shape + (3,), 255, np.uint8)
    if not ok.any():
        return out
    lo, hi = np.percentile(z[ok], [2, 98])
    t = np.clip((z[ok] - lo) / (hi - lo), 0, 1) if hi > lo else np.full(int(ok.sum()), 0.5)
    ramp = np.array([[int(c[i:i + 2], 16) for i in (1, 3, 5)] for c in VIRIDIS], float)
    x = t * (len(ramp) - 1)
    k = np.clip(np.floor(x).astype(int), 0, len(ramp) - 2)
    f = (x - k)[:, None]
    rgb = ramp[k] * (1 - f) + ramp[k + 1] * f
    light = (0.35 + 0.65 * shade[ok])[:, None]
    out[ok] = np.clip(np.rint(rgb * light), 0, 255).astype(np.uint8)
    return out

