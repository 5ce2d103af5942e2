"""The report's figures, drawn as inline SVG by ``svg`` (numpy only; no matplotlib).

Each ``plot_*`` function takes the ``PlotData`` of a report and returns one ``<svg>`` string
(None when there is nothing to draw): the point map, the control and check residuals, the
image residuals, the histogram of normalised residuals, the precision ellipses. Drawn to stay
small and fast at any block size: the tables are turned into numpy columns once
(``PlotData``); every layer is one SVG element (a path of markers, of arrows per colour, of
ellipse arcs per colour), never an element per point, photo or arrow; fixed pixel margins
instead of a layout engine; what nobody can read on a big block is aggregated or sampled, and
the figure says so: at most ``MAX_LABELS`` labels per kind (every k-th; one that would overlap
a label already placed is left out), at most ``MAX_DOTS`` tie points and ``MAX_ELLIPSES`` point
ellipses drawn (every k-th, the counts in the legend), and beyond ``PANELS_PER_PHOTO_MAX``
photos the image residuals as a grid of mean vectors over the format of all photos plus the
photos with the largest RMS. The colours are those of ``colours``. Every figure has its own id
prefix, so that the ids of all figures are unique in the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..solution import Solution
from . import colours
from .svg import Axes, Box, Figure, LegendEntry, text_width_px, viridis

MAX_LABELS = 60  # labels of stations / control points drawn per figure
MAX_DOTS = 20000  # tie points drawn on a map
MAX_ELLIPSES = 1500  # point ellipses drawn
PANELS_PER_PHOTO_MAX = 24  # up to this many photos: one residual panel per photo
WORST_PANELS = 7  # beyond it: the grid of mean vectors and the photos with the largest RMS
GRID_CELLS = 16  # cells across the format of the grid of mean residual vectors
MAX_BARS = 40  # control residuals as bars up to this many points, as lines (one path per component) beyond
ELLIPSE_LEVELS = 32  # point ellipses are coloured by σH in this many viridis levels (one path each)

MAP_WIDTH_PX = 1050.0
PANELS_WIDTH_PX = 1280.0
TICK_PX, LABEL_PX, TITLE_PX, NOTE_PX = 11.0, 13.0, 16.0, 10.0  # font sizes
GREY_DOT = "#737373"  # residual dots in the image panels
GRID_GREY = "#e0e0e0"  # the zero lines of the image panels
STRIP_LINE = "#404040"  # camera stations joined per strip
W_CONTROL = "#2e9d5b"  # control components in the w histogram (image ones: colours.RESIDUAL_OK)
BAND_2SIGMA, BAND_1SIGMA, DISTORTION = "#c6dbef", "#6baed6", "#08306b"
NO_VALUE = "#808080"  # an ellipse without σH

_CONTROL_STYLE = {t: dict(marker=colours.POINT_STYLES[t].marker, facecolor=colours.POINT_STYLES[t].fill,
                          edgecolor=colours.POINT_STYLES[t].edge)
                  for t in ("XYZ", "XY", "Z", "CHECK")}  # the one scheme of report and layer styles


# --------------------------------------------------------------------------- the data, once


def _col(rows: list[dict], key: str) -> np.ndarray:
    """A numeric column of a table (NaN where missing or not a number)."""
    values = [r.get(key) for r in rows]
    if set(map(type, values)) <= {float, int}:  # the usual case: one conversion
        return np.array(values, dtype=float).reshape(len(rows))
    out = np.full(len(rows), np.nan)
    for i, r in enumerate(rows):
        v = r.get(key)
        if isinstance(v, (int, float, np.number)) and not isinstance(v, bool):
            out[i] = v
    return out


def _scol(rows: list[dict], key: str) -> np.ndarray:
    return np.array([str(r.get(key) if r.get(key) is not None else "") for r in rows], dtype=object)


@dataclass
class PlotData:
    """The tables of a Solution as numpy columns, made once per report."""

    name: str
    report: dict
    pt_id: np.ndarray
    pt_type: np.ndarray
    pt_en: np.ndarray  # (N,2)
    pt_res: np.ndarray  # (N,3) res E, N, H
    pt_sig: np.ndarray  # (N,3) sigma E, N, H
    ph_id: np.ndarray
    ph_strip: np.ndarray
    ph_en: np.ndarray  # (P,2)
    ph_sig: np.ndarray  # (P,2)
    rs_photo: np.ndarray  # (M,) index into groups (order: photos table, then first appearance)
    groups: list[str]  # photo ids that have residuals, in that order
    rs_xy: np.ndarray  # (M,2) mm
    rs_v: np.ndarray  # (M,2) µm
    rs_w: np.ndarray  # (M,2)
    rs_flag: np.ndarray  # (M,) "" | "rejected" | other flag

    @classmethod
    def of(cls, sol: Solution) -> PlotData:
        pts, phs, res = sol.points, sol.photos, sol.image_residuals
        pt_type = np.array([str(p.get("type", "")) for p in pts], dtype=object)
        order = [str(p["photo"]) for p in phs]
        index = {p: k for k, p in enumerate(order)}
        rs_pid = [str(r["photo"]) for r in res]
        for p in rs_pid:
            if p not in index:
                index[p] = len(order)
                order.append(p)
        code = np.fromiter((index[p] for p in rs_pid), dtype=np.int64, count=len(rs_pid))
        present = np.zeros(len(order), bool)
        present[code] = True
        keep = np.flatnonzero(present)
        remap = np.full(len(order), -1, np.int64)
        remap[keep] = np.arange(len(keep))
        return cls(
            name=str(sol.report.get("project", sol.name)), report=sol.report,
            pt_id=_scol(pts, "point"), pt_type=pt_type,
            pt_en=np.column_stack([_col(pts, "E"), _col(pts, "N")]).reshape(-1, 2),
            pt_res=np.column_stack([_col(pts, c) for c in ("res_E", "res_N", "res_H")]).reshape(-1, 3),
            pt_sig=np.column_stack([_col(pts, c) for c in ("sigma_E", "sigma_N", "sigma_H")]).reshape(-1, 3),
            ph_id=_scol(phs, "photo"), ph_strip=_scol(phs, "strip"),
            ph_en=np.column_stack([_col(phs, "E"), _col(phs, "N")]).reshape(-1, 2),
            ph_sig=np.column_stack([_col(phs, "sigma_E"), _col(phs, "sigma_N")]).reshape(-1, 2),
            rs_photo=remap[code], groups=[order[k] for k in keep],
            rs_xy=np.column_stack([_col(res, "x_mm"), _col(res, "y_mm")]).reshape(-1, 2),
            rs_v=np.column_stack([_col(res, "vx_um"), _col(res, "vy_um")]).reshape(-1, 2),
            rs_w=np.column_stack([_col(res, "w_x"), _col(res, "w_y")]).reshape(-1, 2),
            rs_flag=np.array([str(r.get("blunder") or "") for r in res], dtype=object),
        )

    def photo_rms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per residual group: observations, RMS vx, RMS vy, max |v| (finite ones), flagged count."""
        g = len(self.groups)
        n = np.bincount(self.rs_photo, minlength=g)
        ok = np.isfinite(self.rs_v).all(axis=1)
        k = np.bincount(self.rs_photo[ok], minlength=g)
        v = self.rs_v[ok]
        with np.errstate(invalid="ignore", divide="ignore"):
            rx = np.sqrt(np.bincount(self.rs_photo[ok], v[:, 0] ** 2, g) / k)
            ry = np.sqrt(np.bincount(self.rs_photo[ok], v[:, 1] ** 2, g) / k)
        mx = np.full(g, -np.inf)
        np.maximum.at(mx, self.rs_photo[ok], np.hypot(v[:, 0], v[:, 1]))
        mx[k == 0] = np.nan
        flagged = np.bincount(self.rs_photo, (self.rs_flag != "").astype(float), g).astype(np.int64)
        return n, rx, ry, mx, flagged


# --------------------------------------------------------------------------- helpers


def nice_down(x: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``x`` (``x`` > 0)."""
    k = math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * 10.0**k <= x * (1 + 1e-12):
            return m * 10.0**k
    return 10.0**k


def _num_label(x: float) -> str:
    if x >= 1:
        return f"{x:.0f}"
    return f"{x:.{max(0, -math.floor(math.log10(x)))}f}"


def _scale(extent: float, lengths: np.ndarray, fraction: float, q: float = 100.0) -> tuple[float, float]:
    """Exaggeration and bar length so that the ``q``-th percentile of the vector lengths is
    ~``fraction`` of ``extent``; the bar is a round length not above that percentile."""
    lengths = lengths[np.isfinite(lengths) & (lengths > 0)]
    ref = float(np.percentile(lengths, q)) if len(lengths) else 1.0
    exag = nice_down(max(extent, 1e-9) * fraction / ref)
    return exag, nice_down(ref)


def _every(n: int, limit: int) -> int:
    """The step k so that every k-th of n items is at most ``limit`` items."""
    return max(1, math.ceil(n / limit))


def _finite_rows(*arrays: np.ndarray) -> np.ndarray:
    a = np.vstack([x for x in arrays if len(x)]) if any(len(x) for x in arrays) else np.zeros((0, 2))
    return a[np.isfinite(a).all(axis=1)]


def _extent(*arrays: np.ndarray) -> float:
    a = _finite_rows(*arrays)
    if not len(a):
        return 1.0
    return float(max(np.ptp(a[:, 0]), np.ptp(a[:, 1]), 1e-6))


def _limits(a: np.ndarray, margin: float = 0.05) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and y limits of the rows of ``a`` (N×2, finite) with ``margin`` of the span on each side."""
    if not len(a):
        return (0.0, 1.0), (0.0, 1.0)
    lo, hi = a.min(axis=0), a.max(axis=0)
    pad = np.maximum((hi - lo) * margin, 1e-6 * np.maximum(np.abs(hi), 1.0))
    return (float(lo[0] - pad[0]), float(hi[0] + pad[0])), (float(lo[1] - pad[1]), float(hi[1] + pad[1]))


def _range(values: np.ndarray, margin: float = 0.05) -> tuple[float, float]:
    """The limits of the finite ``values`` with ``margin`` of their span on each side."""
    v = values[np.isfinite(values)]
    if not len(v):
        return 0.0, 1.0
    lo, hi = float(v.min()), float(v.max())
    if hi > lo:
        pad = (hi - lo) * margin
    else:  # one value: ± margin of it, or ± 0.05 around zero (as matplotlib's nonsingular limits)
        pad = abs(hi) * margin if hi != 0 else 0.05
    return lo - pad, hi + pad


def _labels(ax: Axes, ids: np.ndarray, xy: np.ndarray, offset_px: tuple[float, float], colour: str) -> int:
    """Labels of at most MAX_LABELS of the items (every k-th; none over a label already there); the step k."""
    k = _every(len(ids), MAX_LABELS)
    ax.labels(xy[::k, 0], xy[::k, 1], [str(i) for i in ids[::k]], offset_px[0], offset_px[1], colour,
              size_px=NOTE_PX, cls="labels")
    return k


# --------------------------------------------------------------------------- the maps


def _map_figure(d: PlotData, title: str, prefix: str, drawn: np.ndarray, colorbar: bool = False
                ) -> tuple[Figure, Axes]:
    """A figure with one E-N map axes sized to the shape of the block (equal scales), the limits
    around ``drawn`` (N×2: everything the map draws), fixed margins with room for the legend
    below and, optionally, a colour bar on the right."""
    a = _finite_rows(d.pt_en, d.ph_en)
    ratio = float(np.ptp(a[:, 1]) / max(np.ptp(a[:, 0]), 1e-9)) if len(a) > 1 else 1.0
    ratio = min(max(ratio, 0.28), 1.25)
    width = MAP_WIDTH_PX
    height = width * ratio + 200.0
    left, right, top, bottom = 100.0, 125.0 if colorbar else 30.0, 45.0, 95.0
    fig = Figure(width, height, title, prefix)
    xlim, ylim = _limits(_finite_rows(drawn))
    ax = fig.axes(Box(left, top, width - left - right, height - top - bottom), xlim, ylim, equal=True)
    ax.x_axis(size_px=TICK_PX)
    ax.y_axis(size_px=TICK_PX)
    ax.frame()
    ax.xlabel("E (m)", LABEL_PX)
    ax.ylabel("N (m)", LABEL_PX)
    ax.title(title, TITLE_PX)
    return fig, ax


def _legend_below(fig: Figure, ax: Axes, entries: list[LegendEntry]) -> None:
    """The legend in the figure's bottom margin (below the axis label)."""
    fig.legend_row(entries, fig.width_px / 2, ax.box.bottom + 50.0, size_px=TICK_PX)


def _plot_stations(ax: Axes, d: PlotData, entries: list[LegendEntry], label: bool = True) -> None:
    xy = d.ph_en
    if not len(xy):
        return
    strips: dict[str, list[int]] = {}
    for i, s in enumerate(d.ph_strip):
        strips.setdefault(s, []).append(i)
    ax.polylines([(xy[idx, 0], xy[idx, 1]) for idx in strips.values() if len(idx) > 1], STRIP_LINE, 0.8,
                 dash="1.5 2", cls="strips")
    size = 10.0 if len(xy) <= 400 else 5.5
    ax.markers(xy[:, 0], xy[:, 1], "cross", size, colours.CAMERA_STATION, width_px=2.2 if len(xy) <= 400 else 1.4,
               cls="stations")
    entries.append(LegendEntry(f"camera stations ({len(xy)})", "marker", colours.CAMERA_STATION, shape="cross",
                               size_px=size, width_px=2.2 if len(xy) <= 400 else 1.4))
    if label:
        _labels(ax, d.ph_id, xy, (5.0, -6.0), colours.CAMERA_STATION)


def _plot_points(ax: Axes, d: PlotData, entries: list[LegendEntry], label_ids: bool = True,
                 tie_px: float = 3.7, size_px: float = 10.0, opacity: float | None = None) -> None:
    tie = np.flatnonzero(d.pt_type == "TIE")
    if len(tie):
        k = _every(len(tie), MAX_DOTS)
        shown = tie[::k]
        drawn = f"; {len(shown)} drawn" if k > 1 else ""
        fill = colours.POINT_STYLES["TIE"].fill
        ax.markers(d.pt_en[shown, 0], d.pt_en[shown, 1], "dot", tie_px, fill, cls="ties")
        entries.append(LegendEntry(f"tie points ({len(tie)}{drawn})", "marker", fill, shape="dot",
                                   size_px=max(tie_px, 3.7)))
    for typ, style in _CONTROL_STYLE.items():
        idx = np.flatnonzero(d.pt_type == typ)
        if not len(idx):
            continue
        xy = d.pt_en[idx]
        name = "check points" if typ == "CHECK" else f"control {typ}"
        ax.markers(xy[:, 0], xy[:, 1], style["marker"], size_px, style["facecolor"], style["edgecolor"], 1.2,
                   opacity=opacity, cls=f"points-{typ}")
        entries.append(LegendEntry(f"{name} ({len(idx)})", "marker", style["facecolor"], style["edgecolor"],
                                   style["marker"], size_px, 1.2, opacity=opacity))
        if label_ids:
            _labels(ax, d.pt_id[idx], xy, (7.0, 12.0), style["edgecolor"])


# --------------------------------------------------------------------------- the figures


def plot_map(d: PlotData) -> str | None:
    if not len(d.pt_en) and not len(d.ph_en):
        return None
    known = np.flatnonzero(d.pt_type != "TIE")
    xy, res = d.pt_en[known], d.pt_res[known, :2]
    ok = np.isfinite(res).all(axis=1) & np.isfinite(xy).all(axis=1)
    exag = bar = 0.0
    tips = np.zeros((0, 2))
    if ok.any():
        exag, bar = _scale(_extent(d.pt_en, d.ph_en), np.hypot(res[ok, 0], res[ok, 1]), 0.08)
        tips = xy[ok] + res[ok] * exag
    fig, ax = _map_figure(d, f"Point map: {d.name}", "fig-map", np.vstack([_finite_rows(d.pt_en, d.ph_en), tips]))
    entries: list[LegendEntry] = []
    _plot_points(ax, d, entries)
    _plot_stations(ax, d, entries)
    if ok.any():
        colors = np.where(d.pt_type[known][ok] == "CHECK", colours.POINT_STYLES["CHECK"].edge,
                          colours.POINT_STYLES["XYZ"].edge).tolist()
        ax.arrows(xy[ok, 0], xy[ok, 1], res[ok, 0] * exag, res[ok, 1] * exag, colors, width_px=2.0, head_px=10.0,
                  cls="residuals")
        ax.scale_bar(bar * exag, f"vectors ×{_num_label(exag)}: bar = {_num_label(bar)} m", size_px=TICK_PX)
    _legend_below(fig, ax, entries)
    return fig.svg()


def plot_control_residuals(d: PlotData) -> str | None:
    ctl = np.flatnonzero(np.isin(d.pt_type, ["XYZ", "XY", "Z"]))
    chk = np.flatnonzero(d.pt_type == "CHECK")
    idx = np.concatenate([ctl, chk])
    res = d.pt_res[idx]
    if not np.isfinite(res).any():
        return None
    n = len(idx)
    step = _every(n, MAX_LABELS)
    every = f" (labels: every {step}th point)" if step > 1 else ""
    title = "Residuals of control and check points" + every
    width, height = min(MAP_WIDTH_PX, 400.0 + 32.0 * n), 420.0
    fig = Figure(width, height, title, "fig-ctl")
    vals = np.nan_to_num(res)
    ax = fig.axes(Box(80.0, 40.0, width - 100.0, height - 140.0), (-0.6, n - 0.4),
                  _range(np.append(vals.ravel(), 0.0)))
    x = np.arange(n)
    entries = []
    for k, axis in enumerate("ENH"):
        colour = colours.RESIDUAL_COMPONENTS[axis]
        if n <= MAX_BARS:
            ax.bars(x + (k - 1) * 0.27, vals[:, k], 0.27, colour, cls=f"res-{axis}")
            entries.append(LegendEntry(f"res {axis}", "box", colour))
        else:  # one path of lines per component
            ax.segments(x + (k - 1) * 0.27, np.zeros(n), x + (k - 1) * 0.27, vals[:, k], colour, 1.0,
                        cls=f"res-{axis}")
            entries.append(LegendEntry(f"res {axis}", "line", colour))
    if len(ctl) and len(chk):
        ax.vline(len(ctl) - 0.5, "#4d4d4d", 1.0, dash="4 3")
        ax.text(float(ax.px_x(len(ctl) - 0.4)), ax.box.y + 14.0, "check →", TICK_PX)
    ax.hline(0.0, "#333333", 0.8)
    ax.x_axis(x[::step].astype(float), [str(s) for s in d.pt_id[idx][::step]], rotate=n > 12, grid=False,
              size_px=NOTE_PX)
    ax.y_axis(size_px=TICK_PX)
    ax.frame()
    ax.ylabel("residual (m)", LABEL_PX)
    ax.title(title, TITLE_PX)
    ax.legend(entries, "best", size_px=TICK_PX, columns=3)
    return fig.svg()


def _panel_grid(fig_title: str, nrows: int, ncols: int, aspect: float, width_px: float = PANELS_WIDTH_PX
                ) -> tuple[Figure, list[Box]]:
    """A figure of nrows × ncols equal panels (height/width = ``aspect``) with fixed margins (px);
    the panel boxes in reading order."""
    left, right, top, bottom, wgap, hgap = 75.0, 15.0, 75.0, 55.0, 18.0, 42.0
    pw = (width_px - left - right - (ncols - 1) * wgap) / ncols
    ph = pw * aspect
    height = top + bottom + nrows * ph + (nrows - 1) * hgap
    fig = Figure(width_px, height, fig_title, "fig-img")
    boxes = [Box(left + c * (pw + wgap), top + r * (ph + hgap), pw, ph)
             for r, c in (divmod(k, ncols) for k in range(nrows * ncols))]
    fig.text(width_px / 2, height - 14.0, "x (mm)", LABEL_PX, "middle")
    fig.text(18.0, height / 2, "y (mm)", LABEL_PX, "middle", rotate=-90.0)
    return fig, boxes


def _panel_axes(fig: Figure, box: Box, title: str, lim: np.ndarray, xlabels: bool, ylabels: bool) -> Axes:
    ax = fig.axes(box, (-lim[0], lim[0]), (-lim[1], lim[1]), equal=True)
    ax.hline(0.0, GRID_GREY, 0.6)
    ax.vline(0.0, GRID_GREY, 0.6)
    ax.x_axis(show_labels=xlabels, grid=False, size_px=NOTE_PX, max_ticks=4)
    ax.y_axis(show_labels=ylabels, grid=False, size_px=NOTE_PX, max_ticks=4)
    ax.frame()
    if text_width_px(title, TICK_PX) > box.w:  # "photo: n = …, RMS …" on two lines where one is too narrow
        title = title.replace(": ", "\n", 1)
    ax.title(title, TICK_PX)
    return ax


def _flag_colours(flag: np.ndarray) -> np.ndarray:
    return np.where(flag == "rejected", colours.REJECTED, np.where(flag != "", colours.FLAGGED, colours.RESIDUAL_OK))


def _image_panel(ax: Axes, xy: np.ndarray, v_um: np.ndarray, flag: np.ndarray, exag: float) -> None:
    v = v_um / 1000.0
    ok = np.isfinite(xy).all(axis=1) & np.isfinite(v).all(axis=1)
    colors = _flag_colours(flag)
    ax.markers(xy[ok, 0], xy[ok, 1], "dot", 2.4, GREY_DOT)
    ax.arrows(xy[ok, 0], xy[ok, 1], v[ok, 0] * exag, v[ok, 1] * exag, colors[ok].tolist(), width_px=1.2,
              head_px=5.0, cls="residuals")
    bad = ok & (flag != "")
    for c in dict.fromkeys(colors[bad].tolist()):
        sel = bad & (colors == c)
        ax.markers(xy[sel, 0], xy[sel, 1], "circle", 11.6, "none", c, 1.2, cls="flagged")


def _panel_title(name: str, xy: np.ndarray, v_um: np.ndarray, flag: np.ndarray) -> str:
    ok = np.isfinite(xy).all(axis=1) & np.isfinite(v_um).all(axis=1)
    vv = v_um[ok & (flag != "rejected")]
    rms = float(np.sqrt(np.mean(np.sum(vv**2, axis=1)))) if len(vv) else math.nan
    return f"{name}: n = {len(xy)}, RMS |v| {rms:.2f} µm"


def _grid_means(d: PlotData, lim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean position (mm) and the mean residual (mm) per cell of a GRID_CELLS grid over the
    format, of the cells that have residuals."""
    ok = np.isfinite(d.rs_xy).all(axis=1) & np.isfinite(d.rs_v).all(axis=1) & (d.rs_flag != "rejected")
    xy, v = d.rs_xy[ok], d.rs_v[ok] / 1000.0
    nx = GRID_CELLS
    ny = max(1, round(GRID_CELLS * lim[1] / lim[0]))
    ix = np.clip(((xy[:, 0] + lim[0]) / (2 * lim[0]) * nx).astype(np.int64), 0, nx - 1)
    iy = np.clip(((xy[:, 1] + lim[1]) / (2 * lim[1]) * ny).astype(np.int64), 0, ny - 1)
    cell = iy * nx + ix
    cnt = np.bincount(cell, minlength=nx * ny)
    has = cnt > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        mv = np.column_stack([np.bincount(cell, v[:, c], nx * ny) for c in range(2)]) / cnt[:, None]
        mxy = np.column_stack([np.bincount(cell, xy[:, c], nx * ny) for c in range(2)]) / cnt[:, None]
    return mxy[has], mv[has]


def _grid_panel(ax: Axes, d: PlotData, lim: np.ndarray) -> None:
    """All photos' residuals as the mean vector per cell of a GRID_CELLS grid over the format,
    with their own exaggeration (means are much shorter than single residuals) and scale bar."""
    mxy, mv = _grid_means(d, lim)
    exag, bar = _scale(2 * float(max(lim)), np.hypot(mv[:, 0], mv[:, 1]), 0.7 / GRID_CELLS, q=98)
    ax.markers(mxy[:, 0], mxy[:, 1], "dot", 2.8, GREY_DOT)
    ax.arrows(mxy[:, 0], mxy[:, 1], mv[:, 0] * exag, mv[:, 1] * exag, colours.RESIDUAL_OK, width_px=1.2,
              head_px=5.0, cls="residuals")
    ax.scale_bar(bar * exag, f"{_num_label(bar * 1000)} µm (×{_num_label(exag)})", size_px=TICK_PX)


def plot_image_residuals(d: PlotData) -> str | None:
    g = len(d.groups)
    if not g:
        return None
    allxy = _finite_rows(d.rs_xy)
    allv = d.rs_v[d.rs_flag != "rejected"]
    lim = np.max(np.abs(allxy), axis=0) * 1.08 if len(allxy) else np.ones(2)
    lim = np.maximum(lim, 1e-3)
    exag, bar = _scale(2 * float(max(lim)), np.hypot(allv[:, 0], allv[:, 1]) / 1000.0, 0.08, q=98)
    order = np.argsort(d.rs_photo, kind="stable")
    bounds = np.searchsorted(d.rs_photo[order], np.arange(g + 1))
    aggregated = g > PANELS_PER_PHOTO_MAX
    if aggregated:
        _, rx, ry, _, _ = d.photo_rms()
        rms = np.sqrt(np.nan_to_num(rx**2 + ry**2, nan=-1.0))
        shown = [int(i) for i in np.argsort(-rms, kind="stable")[:WORST_PANELS]]
        n_panels = len(shown) + 1
    else:
        shown = list(range(g))
        n_panels = g
    ncols = min(n_panels, 4 if n_panels <= 8 else 5 if n_panels <= 15 else 6)
    nrows = math.ceil(n_panels / ncols)
    more = (f" (the mean per cell over all {g} photos, then the {len(shown)} photos with the largest RMS)"
            if aggregated else "")
    title = f"Image residuals, arrows ×{_num_label(exag)}: bar = {_num_label(bar * 1000)} µm{more}"
    fig, boxes = _panel_grid(title, nrows, ncols, float(lim[1] / lim[0]))
    fig.text(fig.width_px / 2, 34.0, title, TITLE_PX, "middle", cls="title")
    panels: list[int | None] = ([None] if aggregated else []) + shown  # None: the grid of means
    for k, p in enumerate(panels):
        xlabels, ylabels = k + ncols >= n_panels, k % ncols == 0
        if p is None:
            ax = _panel_axes(fig, boxes[k], f"all {g} photos: mean per cell", lim, xlabels, ylabels)
            _grid_panel(ax, d, lim)
            continue
        sel = order[bounds[p]:bounds[p + 1]]
        xy, v, flag = d.rs_xy[sel], d.rs_v[sel], d.rs_flag[sel]
        ax = _panel_axes(fig, boxes[k], _panel_title(d.groups[p], xy, v, flag), lim, xlabels, ylabels)
        _image_panel(ax, xy, v, flag, exag)
        if k == (1 if aggregated else 0):
            ax.scale_bar(bar * exag, f"{_num_label(bar * 1000)} µm", size_px=TICK_PX)
    return fig.svg()


def plot_w_histogram(d: PlotData) -> str | None:
    w_img = d.rs_w.ravel()
    b = d.report.get("bundle") or {}
    w_ctl = np.array([c.get(k) for c in b.get("control_residuals") or [] for k in ("w_E", "w_N", "w_H")],
                     dtype=float)
    w_img, w_ctl = w_img[np.isfinite(w_img)], w_ctl[np.isfinite(w_ctl)]
    if not len(w_img) and not len(w_ctl):
        return None
    given = b.get("critical_w")
    crit = (float(given) if isinstance(given, (int, float)) and not isinstance(given, bool)
            and math.isfinite(given) else None)
    allw = np.concatenate([w_img, w_ctl])
    lim = max(float(np.max(np.abs(allw))), crit if crit is not None else 0.0) * 1.1
    bins = np.linspace(-lim, lim, 61)
    h_img, h_ctl = np.histogram(w_img, bins)[0], np.histogram(w_ctl, bins)[0]
    title = "Normalised residuals (w-test)"
    width, height = 1000.0, 440.0
    fig = Figure(width, height, title, "fig-w")
    top = max(h_img.max() + h_ctl.max(), 1)
    bottom = 0.7
    ax = fig.axes(Box(80.0, 40.0, width - 100.0, height - 100.0), (-lim, lim), (bottom, top * 6.0), log_y=True)
    # the stacked histogram from the counts: one filled step outline per group
    ax.stairs(bins, h_img, colours.RESIDUAL_OK, cls="w-image")
    ax.stairs(bins, h_img + h_ctl, W_CONTROL, baseline=h_img, cls="w-control")
    entries = [LegendEntry(f"image x, y ({len(w_img)})", "box", colours.RESIDUAL_OK),
               LegendEntry(f"control E, N, H ({len(w_ctl)})", "box", W_CONTROL)]
    peak = len(allw) * (bins[1] - bins[0]) / math.sqrt(2 * math.pi)
    if peak > bottom:  # the N(0, 1) density where it is above the axes' bottom (no clipping needed)
        reach = min(math.sqrt(2 * math.log(peak / bottom)), lim)
        xs = np.linspace(-reach, reach, 400)
        ax.polylines([(xs, peak * np.exp(-xs**2 / 2))], "#000000", 1.0, cls="normal")
    entries.append(LegendEntry("N(0, 1) expected", "line", "#000000", width_px=1.0))
    if crit is not None:
        n_out = int(np.sum(np.abs(allw) > crit))
        for s in (-1, 1):
            ax.vline(s * crit, colours.FLAGGED, 1.3, dash="5 3", cls="critical")
        entries.append(LegendEntry(f"critical |w| = {crit:.2f} ({n_out} components beyond)", "line",
                                   colours.FLAGGED, width_px=1.3, dash="5 3"))
    ax.x_axis(size_px=TICK_PX, grid=False)
    ax.y_axis(size_px=TICK_PX, grid=False)
    ax.frame()
    ax.xlabel("normalised residual w", LABEL_PX)
    ax.ylabel("count (log scale)", LABEL_PX)
    ax.title(title, TITLE_PX)
    ax.legend(entries, "upper right", size_px=TICK_PX)
    return fig.svg()


def _sigma_colours(sh: np.ndarray, vmin: float, vmax: float) -> np.ndarray:
    """Viridis colours of σH in ELLIPSE_LEVELS levels over [vmin, vmax]; grey where σH is missing."""
    t = (sh - vmin) / (vmax - vmin) if vmax > vmin else np.zeros(len(sh))
    level = np.rint(np.clip(np.nan_to_num(t), 0.0, 1.0) * (ELLIPSE_LEVELS - 1)) / (ELLIPSE_LEVELS - 1)
    out = np.array(viridis(level), dtype=object)
    out[~np.isfinite(sh)] = NO_VALUE
    return out


def plot_ellipses(d: PlotData) -> str | None:
    pts = np.flatnonzero(np.isfinite(d.pt_sig[:, :2]).all(axis=1))
    phs = np.flatnonzero(np.isfinite(d.ph_sig).all(axis=1))
    if not len(pts) and not len(phs):
        return None
    k = _every(len(pts), MAX_ELLIPSES)
    title = "Precision ellipses (1σ, horizontal)" + (f"; every {k}th of {len(pts)} points" if k > 1 else "")
    extent = _extent(d.pt_en, d.ph_en)
    drawn = pts[::k]
    reach = [_finite_rows(d.pt_en, d.ph_en)]
    exag = bar = exag2 = bar2 = 0.0
    if len(pts):
        exag, bar = _scale(extent, np.max(d.pt_sig[pts, :2], axis=1), 0.025, q=95)
        reach += [d.pt_en[drawn] + s * d.pt_sig[drawn, :2] * exag for s in (-1, 1)]
    if len(phs):
        exag2, bar2 = _scale(extent, np.max(d.ph_sig[phs], axis=1), 0.04)
        reach += [d.ph_en[phs] + s * d.ph_sig[phs] * exag2 for s in (-1, 1)]
    fig, ax = _map_figure(d, title, "fig-ell", np.vstack([_finite_rows(r) for r in reach]), colorbar=len(pts) > 0)
    entries: list[LegendEntry] = []
    _plot_points(ax, d, entries, label_ids=False, tie_px=2.4, size_px=7.6, opacity=0.45)
    _plot_stations(ax, d, entries, label=False)
    if len(pts):
        sh = d.pt_sig[pts, 2]
        good = sh[np.isfinite(sh)]
        vmin, vmax = (float(good.min()), float(good.max())) if len(good) else (0.0, 1.0)
        ax.ellipses(d.pt_en[drawn, 0], d.pt_en[drawn, 1], d.pt_sig[drawn, 0] * exag, d.pt_sig[drawn, 1] * exag,
                    _sigma_colours(d.pt_sig[drawn, 2], vmin, vmax).tolist(), 1.1, cls="point-ellipses")
        b = ax.box
        fig.colour_bar(Box(b.right + 25.0, b.y + 0.15 * b.h, 22.0, 0.7 * b.h), vmin, vmax, "σH of points (m)",
                       size_px=TICK_PX)
        ax.scale_bar(bar * exag, f"point ellipses ×{_num_label(exag)}: bar = {_num_label(bar)} m (σ, semi-axis)",
                     size_px=TICK_PX)
    if len(phs):
        ax.ellipses(d.ph_en[phs, 0], d.ph_en[phs, 1], d.ph_sig[phs, 0] * exag2, d.ph_sig[phs, 1] * exag2,
                    "#000000", 1.8, cls="station-ellipses")
        ax.scale_bar(bar2 * exag2, f"station ellipses ×{_num_label(exag2)}: bar = {_num_label(bar2)} m (σ)",
                     loc="lower right", size_px=TICK_PX)
    _legend_below(fig, ax, entries)
    return fig.svg()
