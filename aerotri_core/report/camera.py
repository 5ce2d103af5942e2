"""The report's camera section: the cameras the bundle used or estimated (self-calibration).

Reads report.json ``cameras`` (``bundle.calibration.camera_report``): a table of the
parameters (value, sigma, start, prior), the correlations of the estimated parameters among
themselves and their largest correlation with the exterior orientation, and the radial
distortion curve with its 1σ and 2σ uncertainty band (inline SVG, ``svg``); the inner datum's statement when the
network is free. Every number carries its report.json path (``data-key``), as in ``html``.
"""

from __future__ import annotations

import html

import numpy as np

from ..solution import Solution
from . import plots
from .svg import Box, Figure, LegendEntry

# units of the parameters as the tables print them
UNITS = {"focal_length_mm": "mm", "principal_point_x_mm": "mm", "principal_point_y_mm": "mm",
         "k1": "mm⁻²", "k2": "mm⁻⁴", "k3": "mm⁻⁶", "p1": "mm⁻¹", "p2": "mm⁻¹"}


def camera_section(sol: Solution, kit) -> str:
    """The "Camera" section (empty when the report has no cameras). ``kit`` holds the report's
    own cell and block helpers (``_n``, ``_table``, ``_section``, ``_note``, ``_figure`` of
    ``report.html``), so that the sections look alike without importing each other."""
    _figure, _n, _note, _section, _table = kit._figure, kit._n, kit._note, kit._section, kit._table
    rep = sol.report
    cams = rep.get("cameras") or []
    out = []
    datum = rep.get("datum") or {}
    if datum.get("type") == "inner":
        out.append(_note(html.escape(datum.get("statement", "free network (inner constraints)"))))
    if not cams:
        return _section("Datum", "".join(out), "datum") if out else ""
    for ci, cam in enumerate(cams):
        base = ("cameras", ci)
        title = f"<h3>Camera {html.escape(str(cam['camera']))}: " + \
            ("estimated (self-calibration)" if cam.get("calibrated") else "fixed (as given)") + \
            f", {int(cam.get('photos', 0))} photos</h3>"
        rows = []
        for pi, p in enumerate(cam["parameters"]):
            k = base + ("parameters", pi)
            rows.append([html.escape(p["parameter"]), _n(rep, k + ("value",), ".7g"),
                         _n(rep, k + ("sigma",), ".3g") if p.get("estimated") else "fixed",
                         _n(rep, k + ("start",), ".7g") if p.get("estimated") else "",
                         _n(rep, k + ("prior_sigma",), ".3g") if p.get("estimated") else "",
                         UNITS.get(p["parameter"], "")])
        out.append(title + _table(["parameter", "value", "σ", "start", "a-priori σ", "unit"], rows))
        corr = cam.get("correlations")
        if corr:
            names = corr["parameters"]
            crow = [[html.escape(a)] + [_n(rep, base + ("correlations", "matrix", i, j), "+.2f") if j != i else "1"
                                        for j in range(len(names))] for i, a in enumerate(names)]
            out.append("<p>Correlations of the estimated parameters (|r| above 0.95: the block cannot "
                       "separate them):</p>" + _table([""] + [html.escape(n) for n in names], crow))
        eo = cam.get("eo_correlations")
        if eo:
            cols = ("X", "Y", "Z", "omega", "phi", "kappa")
            erow = [[html.escape(r["parameter"])] + [_n(rep, base + ("eo_correlations", i, c), ".2f") for c in cols]
                    for i, r in enumerate(eo)]
            out.append("<p>Largest |correlation| of each camera parameter with the exterior orientation of "
                       "its photos:</p>" + _table(["parameter", *cols], erow))
        dist = cam.get("distortion") or {}
        if cam.get("calibrated") and dist.get("radius_mm"):  # a fixed camera's curve is its calibration's
            out.append(_figure(lambda s, c=cam, k=ci: _plot_distortion(c, f"fig-dist{k}"), sol,
                               f"Radial distortion of camera {cam['camera']}",
                               "dr (µm) against the radius (mm), up to the outermost measured point; the band "
                               "is ±1σ and ±2σ of the estimated k1…k3 (a-posteriori; none when they are fixed)."))
    return _section("Camera", "".join(out), "camera")


def _plot_distortion(cam: dict, id_prefix: str) -> str:
    """The radial distortion curve dr(r) (µm against mm) with its ±1σ and ±2σ band, as SVG."""
    d = cam["distortion"]
    r = np.asarray(d["radius_mm"], float)
    dr = np.asarray(d["dr_um"], float)
    sig = np.asarray([np.nan if s is None else s for s in d["sigma_um"]], float)
    has_band = bool(np.isfinite(sig).any())
    band = np.nan_to_num(sig) if has_band else np.zeros(len(r))
    width, height = 640.0, 340.0
    fig = Figure(width, height, f"Radial distortion of camera {cam['camera']}", id_prefix)
    ax = fig.axes(Box(75.0, 15.0, width - 95.0, height - 65.0), plots._range(r),
                  plots._range(np.concatenate([dr - 2 * band, dr + 2 * band, [0.0]])))
    entries = []
    if has_band:
        ax.fill_between(r, dr - 2 * sig, dr + 2 * sig, plots.BAND_2SIGMA, cls="band-2sigma")
        ax.fill_between(r, dr - sig, dr + sig, plots.BAND_1SIGMA, cls="band-1sigma")
        entries += [LegendEntry("±2σ", "box", plots.BAND_2SIGMA), LegendEntry("±1σ", "box", plots.BAND_1SIGMA)]
    ax.hline(0.0, "#808080", 0.6)
    ax.polylines([(r, dr)], plots.DISTORTION, 1.5, cls="distortion")
    entries.append(LegendEntry("dr", "line", plots.DISTORTION, width_px=1.5))
    ax.x_axis(size_px=plots.TICK_PX, grid=False)
    ax.y_axis(size_px=plots.TICK_PX, grid=False)
    ax.frame()
    ax.xlabel("radius (mm)", plots.LABEL_PX)
    ax.ylabel("radial distortion (µm)", plots.LABEL_PX)
    ax.legend(entries, "best", size_px=plots.TICK_PX)
    return fig.svg()
