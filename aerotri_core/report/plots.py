"""The report's figures: matplotlib on a bare ``Figure`` with the Agg canvas (never ``pyplot``,
so no GUI backend is touched and the host's global backend is left alone), as PNG.

Drawn to stay fast at any block size: the tables are turned into numpy columns once
(``PlotData``); every layer is one collection (``scatter``, ``quiver``, ``LineCollection``,
``EllipseCollection``), never an artist per point, photo or arrow; fixed margins instead of a
layout engine; what nobody can read on a big block is aggregated or sampled, and the figure
says so: at most ``MAX_LABELS`` labels per kind (every k-th), at most ``MAX_DOTS`` tie points and
``MAX_ELLIPSES`` point ellipses drawn (every k-th, the counts in the legend), and beyond
``PANELS_PER_PHOTO_MAX`` photos the image residuals as a grid of mean vectors over the format
of all photos plus the photos with the largest RMS. Small projects get the same figures as
before. Dense layers are rasterised (only matters for vector output).
"""

from __future__ import annotations

import base64
import io
import math
from dataclasses import dataclass

import numpy as np

from ..solution import Solution
from . import colours

MAX_LABELS = 60  # labels of stations / control points drawn per figure
MAX_DOTS = 20000  # tie points drawn on a map
MAX_ELLIPSES = 1500  # point ellipses drawn
PANELS_PER_PHOTO_MAX = 24  # up to this many photos: one residual panel per photo
WORST_PANELS = 7  # beyond it: the grid of mean vectors and the photos with the largest RMS
GRID_CELLS = 16  # cells across the format of the grid of mean residual vectors
MAX_BARS = 40  # control residuals as bars up to this many points, as lines (one collection) beyond
DPI = 100

_CONTROL_STYLE = {t: dict(marker=colours.MPL_MARKERS[colours.POINT_STYLES[t].marker],
                         facecolor=colours.POINT_STYLES[t].fill, edgecolor=colours.POINT_STYLES[t].edge)
                  for t in ("XYZ", "XY", "Z", "CHECK")}  # the one scheme of report and layer styles


# --------------------------------------------------------------------------- the data, once


def _col(rows: list[dict], key: str) -> np.ndarray:
    """A numeric column of a table (NaN where missing or not a number)."""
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


def png(fig) -> str:
    """The figure as base64 PNG (Agg canvas)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return base64.b64encode(buf.getvalue()).decode("ascii")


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


def _size_bar(ax, length: float, label: str, loc: str = "lower left") -> None:
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    bar = AnchoredSizeBar(ax.transData, length, label, loc, pad=0.4, borderpad=0.6, sep=4,
                          frameon=True, size_vertical=0, label_top=True)
    bar.patch.set_alpha(0.85)
    ax.add_artist(bar)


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


def _labels(ax, ids: np.ndarray, xy: np.ndarray, offset: tuple[int, int], color: str) -> int:
    """Labels of at most MAX_LABELS of the items (every k-th); the step k."""
    k = _every(len(ids), MAX_LABELS)
    for i in range(0, len(ids), k):
        x, y = xy[i]
        if math.isfinite(x) and math.isfinite(y):
            ax.annotate(str(ids[i]), (x, y), xytext=offset, textcoords="offset points", fontsize=7, color=color)
    return k


def _map_axes(d: PlotData, title: str, colorbar: bool = False):
    """A figure with one E-N map axes, sized to the shape of the block (equal scales), fixed
    margins (inches) with room for the legend below and, optionally, a colour bar on the right."""
    from matplotlib.figure import Figure

    a = _finite_rows(d.pt_en, d.ph_en)
    ratio = float(np.ptp(a[:, 1]) / max(np.ptp(a[:, 0]), 1e-9)) if len(a) > 1 else 1.0
    ratio = min(max(ratio, 0.28), 1.25)
    width = 10.5
    height = width * ratio + 2.0
    left, right, top, bottom = 1.0, 1.25 if colorbar else 0.3, 0.45, 0.9
    aw, ah = width - left - right, height - top - bottom
    fig = Figure(figsize=(width, height))
    ax = fig.add_axes((left / width, bottom / height, aw / width, ah / height))
    ax.set_aspect("equal", adjustable="datalim")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.set_xlabel("E (m)")
    ax.set_ylabel("N (m)")
    ax.set_title(title, fontsize=12)
    ax.grid(True, color="0.9", linewidth=0.6)
    ax.tick_params(labelsize=8)
    cax = None
    if colorbar:
        cax = fig.add_axes(((width - right + 0.25) / width, (bottom + 0.15 * ah) / height, 0.22 / width,
                            0.7 * ah / height))
    return fig, ax, cax


def _legend_below(ax) -> None:
    """The legend in the figure's bottom margin (below the axis label)."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig = ax.get_figure()
        ax.legend(handles, labels, loc="lower center", bbox_to_anchor=(0.5, 0.04 / fig.get_figheight()),
                  bbox_transform=fig.transFigure, ncol=min(len(handles), 6), fontsize=8, frameon=False)


def _plot_stations(ax, d: PlotData, label: bool = True) -> None:
    from matplotlib.collections import LineCollection

    xy = d.ph_en
    if not len(xy):
        return
    strips: dict[str, list[int]] = {}
    for i, s in enumerate(d.ph_strip):
        strips.setdefault(s, []).append(i)
    ax.add_collection(LineCollection([xy[idx] for idx in strips.values() if len(idx) > 1], colors="0.25",
                                     linestyles=":", linewidths=0.8, zorder=2))
    ax.scatter(xy[:, 0], xy[:, 1], marker="X", s=60 if len(xy) <= 400 else 18, color="#222", zorder=4,
               label=f"camera stations ({len(xy)})", rasterized=len(xy) > 400)
    if label:
        _labels(ax, d.ph_id, xy, (4, 5), "#222")


def _plot_points(ax, d: PlotData, label_ids: bool = True, tie_size: float = 7, size: float = 55,
                 alpha: float = 1.0) -> None:
    tie = np.flatnonzero(d.pt_type == "TIE")
    if len(tie):
        k = _every(len(tie), MAX_DOTS)
        shown = tie[::k]
        drawn = f"; {len(shown)} drawn" if k > 1 else ""
        ax.scatter(d.pt_en[shown, 0], d.pt_en[shown, 1], s=tie_size, color=colours.POINT_STYLES["TIE"].fill,
                   linewidths=0, zorder=3,
                   label=f"tie points ({len(tie)}{drawn})", rasterized=len(shown) > 2000)
    for typ, style in _CONTROL_STYLE.items():
        idx = np.flatnonzero(d.pt_type == typ)
        if not len(idx):
            continue
        xy = d.pt_en[idx]
        name = "check points" if typ == "CHECK" else f"control {typ}"
        ax.scatter(xy[:, 0], xy[:, 1], s=size, linewidths=1.2, zorder=5, alpha=alpha,
                   label=f"{name} ({len(idx)})", **style)
        if label_ids:
            _labels(ax, d.pt_id[idx], xy, (5, -9), style["edgecolor"])


# --------------------------------------------------------------------------- the figures


def plot_map(d: PlotData):
    if not len(d.pt_en) and not len(d.ph_en):
        return None
    fig, ax, _ = _map_axes(d, f"Point map: {d.name}")
    _plot_points(ax, d)
    _plot_stations(ax, d)
    known = np.flatnonzero(d.pt_type != "TIE")
    xy, res = d.pt_en[known], d.pt_res[known, :2]
    ok = np.isfinite(res).all(axis=1) & np.isfinite(xy).all(axis=1)
    if ok.any():
        extent = _extent(d.pt_en, d.ph_en)
        exag, bar = _scale(extent, np.hypot(res[ok, 0], res[ok, 1]), 0.08)
        colors = np.where(d.pt_type[known][ok] == "CHECK", colours.POINT_STYLES["CHECK"].edge,
                          colours.POINT_STYLES["XYZ"].edge).tolist()
        ax.quiver(xy[ok, 0], xy[ok, 1], res[ok, 0], res[ok, 1], angles="xy", scale_units="xy", scale=1 / exag,
                  color=colors, width=0.003, zorder=6)
        _size_bar(ax, bar * exag, f"vectors ×{_num_label(exag)}: bar = {_num_label(bar)} m")
    _legend_below(ax)
    return fig


def plot_control_residuals(d: PlotData):
    from matplotlib.figure import Figure

    ctl = np.flatnonzero(np.isin(d.pt_type, ["XYZ", "XY", "Z"]))
    chk = np.flatnonzero(d.pt_type == "CHECK")
    idx = np.concatenate([ctl, chk])
    res = d.pt_res[idx]
    if not np.isfinite(res).any():
        return None
    n = len(idx)
    width, height = min(10.5, 4.0 + 0.32 * n), 4.2
    fig = Figure(figsize=(width, height))
    ax = fig.add_axes((0.8 / width, 1.0 / height, (width - 1.0) / width, (height - 1.4) / height))
    x = np.arange(n)
    vals = np.nan_to_num(res)
    for k, (axis, color) in enumerate(zip("ENH", ("#1f77b4", "#2ca02c", "#d62728"))):
        if n <= MAX_BARS:
            ax.bar(x + (k - 1) * 0.27, vals[:, k], width=0.27, color=color, label=f"res {axis}")
        else:  # one collection of lines per component
            ax.vlines(x + (k - 1) * 0.27, 0.0, vals[:, k], colors=color, linewidths=1.0, label=f"res {axis}")
    if len(ctl) and len(chk):
        ax.axvline(len(ctl) - 0.5, color="0.3", linestyle="--", linewidth=1)
        ax.text(len(ctl) - 0.4, 0.97, "check →", transform=ax.get_xaxis_transform(), fontsize=8, va="top")
    ax.axhline(0, color="0.2", linewidth=0.8)
    step = _every(n, MAX_LABELS)
    ax.set_xticks(x[::step])
    ax.set_xticklabels([str(s) for s in d.pt_id[idx][::step]], rotation=90 if n > 12 else 0, fontsize=7)
    ax.set_xlim(-0.6, n - 0.4)
    ax.set_ylabel("residual (m)")
    every = f" (labels: every {step}th point)" if step > 1 else ""
    ax.set_title("Residuals of control and check points" + every, fontsize=12)
    ax.legend(fontsize=8, ncol=3)
    ax.grid(True, axis="y", color="0.9")
    ax.tick_params(axis="y", labelsize=8)
    return fig


def _panel_grid(nrows: int, ncols: int, aspect: float, width_in: float = 12.8):
    """A figure of nrows × ncols equal panels (height/width = ``aspect``) with fixed margins (inches);
    the axes in reading order."""
    from matplotlib.figure import Figure

    left, right, top, bottom, wgap, hgap = 0.75, 0.15, 0.75, 0.55, 0.18, 0.42
    pw = (width_in - left - right - (ncols - 1) * wgap) / ncols
    ph = pw * aspect
    height = top + bottom + nrows * ph + (nrows - 1) * hgap
    fig = Figure(figsize=(width_in, height))
    axes = []
    for k in range(nrows * ncols):
        r, c = divmod(k, ncols)
        x0 = left + c * (pw + wgap)
        y0 = height - top - (r + 1) * ph - r * hgap
        axes.append(fig.add_axes((x0 / width_in, y0 / height, pw / width_in, ph / height)))
    fig.text(0.5, 0.12 / height, "x (mm)", ha="center", fontsize=9)
    fig.text(0.1 / width_in, 0.5, "y (mm)", va="center", rotation=90, fontsize=9)
    return fig, axes


def _panel_axes(ax, title: str, lim: np.ndarray) -> None:
    from matplotlib.ticker import MaxNLocator

    ax.set_title(title, fontsize=8, y=1.0, pad=4)  # a fixed position: no tick bounding boxes for it
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.yaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlim(-lim[0], lim[0])
    ax.set_ylim(-lim[1], lim[1])
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.axhline(0, color="0.88", linewidth=0.6, zorder=0)
    ax.axvline(0, color="0.88", linewidth=0.6, zorder=0)


def _image_panel(ax, name: str, xy: np.ndarray, v_um: np.ndarray, flag: np.ndarray, lim: np.ndarray,
                 exag: float) -> None:
    v = v_um / 1000.0
    ok = np.isfinite(xy).all(axis=1) & np.isfinite(v).all(axis=1)
    colors = np.where(flag == "rejected", colours.REJECTED, np.where(flag != "", colours.FLAGGED,
                                                                     colours.RESIDUAL_OK))
    ax.scatter(xy[ok, 0], xy[ok, 1], s=3, color="0.45", linewidths=0)
    ax.quiver(xy[ok, 0], xy[ok, 1], v[ok, 0], v[ok, 1], angles="xy", scale_units="xy", scale=1 / exag,
              color=colors[ok].tolist(), width=0.006, headwidth=3.5, headlength=4)
    bad = ok & (flag != "")
    if bad.any():
        ax.scatter(xy[bad, 0], xy[bad, 1], s=70, facecolors="none", edgecolors=colors[bad].tolist(),
                   linewidths=1.2, zorder=5)
    vv = v_um[ok & (flag != "rejected")]
    rms = float(np.sqrt(np.mean(np.sum(vv**2, axis=1)))) if len(vv) else math.nan
    _panel_axes(ax, f"{name}: n = {len(xy)}, RMS |v| {rms:.2f} µm", lim)


def _grid_panel(ax, d: PlotData, lim: np.ndarray) -> None:
    """All photos' residuals as the mean vector per cell of a GRID_CELLS grid over the format,
    with their own exaggeration (means are much shorter than single residuals) and scale bar."""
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
    exag, bar = _scale(2 * float(max(lim)), np.hypot(mv[has, 0], mv[has, 1]), 0.7 / GRID_CELLS, q=98)
    ax.scatter(mxy[has, 0], mxy[has, 1], s=4, color="0.45", linewidths=0)
    ax.quiver(mxy[has, 0], mxy[has, 1], mv[has, 0], mv[has, 1], angles="xy", scale_units="xy", scale=1 / exag,
              color=colours.RESIDUAL_OK, width=0.006, headwidth=3.5, headlength=4)
    _size_bar(ax, bar * exag, f"{_num_label(bar * 1000)} µm (×{_num_label(exag)})")
    _panel_axes(ax, f"all {len(d.groups)} photos: mean per cell", lim)


def plot_image_residuals(d: PlotData):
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
        shown = list(np.argsort(-rms, kind="stable")[:WORST_PANELS])
        n_panels = len(shown) + 1
    else:
        shown = list(range(g))
        n_panels = g
    ncols = min(n_panels, 4 if n_panels <= 8 else 5 if n_panels <= 15 else 6)
    nrows = math.ceil(n_panels / ncols)
    fig, axes = _panel_grid(nrows, ncols, float(lim[1] / lim[0]))
    panels = (["grid"] if aggregated else []) + shown
    for k, ax in enumerate(axes):
        if k >= n_panels:
            ax.set_visible(False)
            continue
        if panels[k] == "grid":
            _grid_panel(ax, d, lim)
        else:
            sel = order[bounds[panels[k]]:bounds[panels[k] + 1]]
            _image_panel(ax, d.groups[panels[k]], d.rs_xy[sel], d.rs_v[sel], d.rs_flag[sel], lim, exag)
        ax.tick_params(labelbottom=k + ncols >= n_panels, labelleft=k % ncols == 0)
        if k == (1 if aggregated else 0):
            _size_bar(ax, bar * exag, f"{_num_label(bar * 1000)} µm")
    more = (f" (the mean per cell over all {g} photos, then the {len(shown)} photos with the largest RMS)"
            if aggregated else "")
    fig.suptitle(f"Image residuals, arrows ×{_num_label(exag)}: bar = {_num_label(bar * 1000)} µm{more}",
                 fontsize=12, y=1 - 0.2 / fig.get_figheight())
    return fig


def plot_w_histogram(d: PlotData):
    from matplotlib.figure import Figure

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
    width, height = 10.0, 4.4
    fig = Figure(figsize=(width, height))
    ax = fig.add_axes((0.8 / width, 0.6 / height, (width - 1.0) / width, (height - 1.0) / height))
    # the stacked histogram from the counts: one filled step patch per group
    bw = bins[1] - bins[0]
    ax.stairs(h_img, bins, fill=True, color="#1f4e9c", label=f"image x, y ({len(w_img)})")
    ax.stairs(h_img + h_ctl, bins, baseline=h_img, fill=True, color="#2e9d5b",
              label=f"control E, N, H ({len(w_ctl)})")
    xs = np.linspace(-lim, lim, 400)
    ax.plot(xs, len(allw) * bw * np.exp(-xs**2 / 2) / math.sqrt(2 * math.pi), color="k",
            linewidth=1, label="N(0, 1) expected")
    if crit is not None:
        n_out = int(np.sum(np.abs(allw) > crit))
        for s in (-1, 1):
            ax.axvline(s * crit, color="#d50000", linestyle="--", linewidth=1.3,
                       label=f"critical |w| = {crit:.2f} ({n_out} components beyond)" if s > 0 else None)
    ax.set_yscale("log")
    top = max(h_img.max() + h_ctl.max(), 1)
    ax.set_ylim(0.7, top * 6)
    ax.set_xlabel("normalised residual w")
    ax.set_ylabel("count (log scale)")
    ax.set_title("Normalised residuals (w-test)", fontsize=12)
    ax.legend(fontsize=8, loc="upper right")
    ax.tick_params(labelsize=8)
    return fig


def _ellipses(ax, xy: np.ndarray, sig: np.ndarray, exag: float, colors, width: float, zorder: int,
              rasterized: bool = False) -> None:
    from matplotlib.collections import EllipseCollection

    ax.add_collection(EllipseCollection(2 * sig[:, 0] * exag, 2 * sig[:, 1] * exag, np.zeros(len(xy)), units="xy",
                                        offsets=xy, offset_transform=ax.transData, facecolors="none",
                                        edgecolors=colors, linewidths=width, zorder=zorder, rasterized=rasterized))


def plot_ellipses(d: PlotData):
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    pts = np.flatnonzero(np.isfinite(d.pt_sig[:, :2]).all(axis=1))
    phs = np.flatnonzero(np.isfinite(d.ph_sig).all(axis=1))
    if not len(pts) and not len(phs):
        return None
    k = _every(len(pts), MAX_ELLIPSES)
    title = "Precision ellipses (1σ, horizontal)" + (f"; every {k}th of {len(pts)} points" if k > 1 else "")
    fig, ax, cax = _map_axes(d, title, colorbar=len(pts) > 0)
    _plot_points(ax, d, label_ids=False, tie_size=3, size=30, alpha=0.45)
    _plot_stations(ax, d, label=False)
    extent = _extent(d.pt_en, d.ph_en)
    if len(pts):
        exag, bar = _scale(extent, np.max(d.pt_sig[pts, :2], axis=1), 0.025, q=95)
        sh = d.pt_sig[pts, 2]
        good = sh[np.isfinite(sh)]
        norm = Normalize(vmin=float(good.min()) if len(good) else 0.0, vmax=float(good.max()) if len(good) else 1.0)
        mappable = ScalarMappable(norm=norm, cmap="viridis")
        drawn = pts[::k]
        shd = d.pt_sig[drawn, 2]
        colors = mappable.to_rgba(np.nan_to_num(shd))
        colors[~np.isfinite(shd)] = (0.5, 0.5, 0.5, 1.0)
        _ellipses(ax, d.pt_en[drawn], d.pt_sig[drawn, :2], exag, colors, 1.1, 6, rasterized=len(drawn) > 2000)
        fig.colorbar(mappable, cax=cax, label="σH of points (m)")
        _size_bar(ax, bar * exag, f"point ellipses ×{_num_label(exag)}: bar = {_num_label(bar)} m (σ, semi-axis)")
    if len(phs):
        exag2, bar2 = _scale(extent, np.max(d.ph_sig[phs], axis=1), 0.04)
        _ellipses(ax, d.ph_en[phs], d.ph_sig[phs], exag2, "black", 1.8, 7, rasterized=len(phs) > 2000)
        _size_bar(ax, bar2 * exag2, f"station ellipses ×{_num_label(exag2)}: bar = {_num_label(bar2)} m (σ)",
                  loc="lower right")
    _legend_below(ax)
    ax.autoscale_view()
    return fig
