"""A small SVG figure builder: numpy arrays in, one self-contained ``<svg>`` string out.

No dependency beyond numpy and no knowledge of what is drawn. A ``Figure`` of W × H px holds
``Axes`` placed in pixels, each with a data→pixel transform (linear, optionally with equal
scales in x and y, or with a log y axis). Every layer is as few elements as SVG allows: the
line segments or polylines of a layer are one ``<path d="M…L…M…">``, its markers one path of
repeated marker shapes, its arrows (shaft and head) one path per colour, its ellipses one path
of arcs per colour, bars and stairs one path each. Coordinates are rounded to 0.1 px; data
layers are clipped to their axes (``clipPath``); every id is the figure's prefix and a counter,
so that several figures can be inlined into one HTML document. Text is escaped with
``html.escape``; the font is the generic ``sans-serif``; no scripts, no external references
(``url(#…)`` only to the figure's own ``<defs>``).

Ticks are "nice" 1-2-5 steps (P. S. Heckbert, "Nice numbers for graph labels", Graphics Gems,
1990), labelled without offset; a log axis has its decades. What is used is kept to what QtSvg
(SVG Tiny 1.2) renders as well: paths, rects, text, a linearGradient. QtSvg ignores clip paths,
so callers keep their data within the limits where they can (markers outside are dropped here).

Pixels: x to the right, y down, the origin at the figure's top left.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

SVG_NS = "http://www.w3.org/2000/svg"
CHAR_EM = 0.6  # mean advance of a sans-serif glyph in em (DejaVu Sans digits 0.64, Liberation Sans 0.56)
MINUS = "\u2212"  # tick labels use the minus sign, not the hyphen
TICK_PX = 5.0  # length of a tick mark
PAD_PX = 3.0  # tick mark to its label
MAX_INK = 4000  # pixel positions of drawn data kept per axes to place a legend "best"

#: viridis at 17 evenly spaced values (matplotlib's ``_viridis_data``, S. van der Walt and
#: N. Smith, 2015, CC0), interpolated linearly in between (within 6/255 of the full table)
VIRIDIS = ("#440154", "#48186a", "#472d7b", "#424086", "#3b528b", "#33638d", "#2c728e", "#26828e",
           "#21918c", "#1fa088", "#28ae80", "#3fbc73", "#5ec962", "#84d44b", "#addc30", "#d8e219",
           "#fde725")
_VIRIDIS_RGB = np.array([[int(c[i:i + 2], 16) for i in (1, 3, 5)] for c in VIRIDIS], dtype=float)
_SUPERSCRIPT = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")


# --------------------------------------------------------------------------- small helpers


def esc(text: object) -> str:
    """``text`` escaped for SVG/HTML text and attribute values."""
    return html.escape(str(text), quote=True)


def text_width_px(text: str, size_px: float) -> float:
    """An estimate of the width of ``text`` at ``size_px`` in a sans-serif font."""
    return len(text) * size_px * CHAR_EM


def _attrs(**kw: object) -> str:
    """SVG attributes from keywords (``stroke_width`` → ``stroke-width``, ``cls`` → ``class``);
    None is left out."""
    out = []
    for k, v in kw.items():
        if v is None:
            continue
        name = "class" if k == "cls" else k.replace("_", "-")
        out.append(f' {name}="{_num(v) if isinstance(v, float) else esc(v)}"')
    return "".join(out)


def _num(v: float) -> str:
    """A coordinate rounded to 0.1 px, without a trailing ``.0``."""
    text = f"{v:.1f}"
    return text[:-2] if text.endswith(".0") else text


def _path(d: str, **kw: object) -> str:
    return f'<path d="{d}"{_attrs(**kw)}/>' if d else ""


def nice_step(span: float, n: int) -> float:
    """The smallest step 1, 2 or 5 × 10^k that divides ``span`` (> 0) into at most ``n`` intervals."""
    raw = max(span, 1e-300) / max(n, 1)
    k = math.floor(math.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10.0**k >= raw * (1 - 1e-9):
            return m * 10.0**k
    return 10.0 ** (k + 1)


def nice_ticks(lo: float, hi: float, n: int) -> np.ndarray:
    """The multiples within [lo, hi] of the smallest 1, 2 or 5 × 10^k step that gives at most
    ``n`` + 1 of them (``n`` intervals)."""
    if not hi > lo:
        lo, hi = lo - 0.5 * max(abs(lo), 1.0), hi + 0.5 * max(abs(hi), 1.0)
    step = nice_step(hi - lo, 2 * max(n, 1))
    while True:
        first, last = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
        if last - first <= max(n, 1):
            return np.arange(first, last + 1) * step
        step = nice_step(step * 1.5, 1)  # the next 1-2-5 step


def tick_label(value: float, step: float) -> str:
    """``value`` with as many decimals as the tick ``step`` needs, no offset, a minus sign."""
    decimals = max(0, -math.floor(math.log10(step) + 1e-9))
    text = f"{value:.{decimals}f}"
    if float(text) == 0.0:
        text = text.lstrip("-")
    return text.replace("-", MINUS)


def decade_label(k: int) -> str:
    """10^k as ``10`` with superscript digits."""
    return "10" + str(k).translate(_SUPERSCRIPT)


def viridis(t: np.ndarray) -> list[str]:
    """``#rrggbb`` of viridis at ``t`` (clipped to [0, 1]; NaN → 0)."""
    t = np.clip(np.nan_to_num(np.asarray(t, float)), 0.0, 1.0)
    anchors = np.linspace(0.0, 1.0, len(VIRIDIS))
    rgb = np.column_stack([np.interp(t, anchors, _VIRIDIS_RGB[:, c]) for c in range(3)])
    return [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in np.rint(rgb).astype(int).tolist()]


def _groups(colour: str | Sequence[str], n: int) -> list[tuple[str, np.ndarray]]:
    """(colour, indices) for one colour or a colour per item."""
    if isinstance(colour, str):
        return [(colour, np.arange(n))]
    arr = np.asarray(colour, dtype=object)
    return [(str(c), np.flatnonzero(arr == c)) for c in dict.fromkeys(arr.tolist())]


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class Box:
    """A rectangle in pixels: left, top, width, height."""

    x: float
    y: float
    w: float
    h: float

    @property
    def right(self) -> float:
        return self.x + self.w

    @property
    def bottom(self) -> float:
        return self.y + self.h

    def overlaps(self, other: Box) -> bool:
        return not (self.right <= other.x or other.right <= self.x or self.bottom <= other.y
                    or other.bottom <= self.y)


@dataclass(frozen=True)
class LegendEntry:
    """One line of a legend: a swatch (``marker``, ``line`` or ``box``) and its text."""

    label: str
    kind: str  # "marker" | "line" | "box"
    colour: str
    edge: str | None = None  # marker edge (default: the colour)
    shape: str = "circle"  # marker shape, see MARKERS
    size_px: float = 8.0  # marker size
    width_px: float = 1.5  # line or marker edge width
    dash: str | None = None  # stroke-dasharray of a line
    opacity: float | None = None


#: marker shapes: the path of one marker of half size r after ``M`` at its centre
MARKERS = ("circle", "dot", "square", "triangle", "cross")


def _marker_shape(shape: str, r: float) -> str:
    d = _num(2 * r)
    if shape == "circle":
        return f"m-{_num(r)} 0a{_num(r)} {_num(r)} 0 1 0 {d} 0a{_num(r)} {_num(r)} 0 1 0-{d} 0z"
    if shape == "dot":  # a round-capped stroke of (almost) zero length: the smallest filled circle
        return "h.1"
    if shape == "square":
        return f"m-{_num(r)}-{_num(r)}h{d}v{d}h-{d}z"
    if shape == "triangle":
        return f"m0-{_num(r)}l{_num(r)} {d}h-{d}z"
    if shape == "cross":
        return f"m-{_num(r)}-{_num(r)}l{d} {d}m0-{d}l-{d} {d}"
    raise ValueError(f"unknown marker shape {shape!r} (expected one of {', '.join(MARKERS)})")


def _marker_style(shape: str, size_px: float, fill: str, edge: str | None, width_px: float) -> dict:
    if shape == "dot":
        return dict(fill="none", stroke=fill, stroke_width=float(size_px), stroke_linecap="round")
    if shape == "cross":
        return dict(fill="none", stroke=edge or fill, stroke_width=float(width_px))
    return dict(fill=fill, stroke=edge or "none", stroke_width=float(width_px) if edge else None)


# --------------------------------------------------------------------------- figure


class Figure:
    """A figure of ``width_px`` × ``height_px``; ``id_prefix`` makes its ids unique in a document."""

    def __init__(self, width_px: float, height_px: float, title: str, id_prefix: str):
        self.width_px, self.height_px, self.title, self.prefix = float(width_px), float(height_px), title, id_prefix
        self.defs: list[str] = []
        self.items: list[str | Axes] = []
        self._ids = 0

    def new_id(self, kind: str) -> str:
        self._ids += 1
        return f"{self.prefix}-{kind}{self._ids}"

    def axes(self, box: Box, xlim: tuple[float, float], ylim: tuple[float, float], equal: bool = False,
             log_y: bool = False) -> Axes:
        """New axes in ``box``; with ``equal`` the limits grow to one scale in x and y."""
        ax = Axes(self, box, xlim, ylim, equal=equal, log_y=log_y)
        self.items.append(ax)
        return ax

    def text(self, x: float, y: float, text: str, size_px: float = 11.0, anchor: str = "start",
             colour: str | None = None, rotate: float | None = None, weight: str | None = None,
             cls: str | None = None) -> None:
        """Text with its baseline at (x, y) px; ``rotate`` in degrees, clockwise, about (x, y)."""
        self.items.append(_text(x, y, text, size_px, anchor, colour, rotate, weight, cls))

    def legend_row(self, entries: Sequence[LegendEntry], centre_x: float, top_y: float, size_px: float = 11.0,
                   max_width_px: float | None = None) -> float:
        """A frameless legend of centred rows starting at ``top_y``; its height (px)."""
        if not entries:
            return 0.0
        limit = max_width_px or self.width_px - 20
        widths = [_entry_width(e, size_px) + 18 for e in entries]
        rows: list[list[int]] = [[]]
        used = 0.0
        for i, w in enumerate(widths):
            if rows[-1] and used + w > limit:
                rows.append([])
                used = 0.0
            rows[-1].append(i)
            used += w
        line = size_px * 1.6
        out = [f'<g class="legend" font-size="{_num(size_px)}">']
        for r, row in enumerate(rows):
            x = centre_x - sum(widths[i] for i in row) / 2 + 9
            for i in row:
                out.append(_legend_item(entries[i], x, top_y + r * line + line / 2, size_px))
                x += widths[i]
        out.append("</g>")
        self.items.append("".join(out))
        return len(rows) * line

    def colour_bar(self, box: Box, vmin: float, vmax: float, label: str, size_px: float = 11.0) -> None:
        """A vertical viridis bar (vmin at the bottom) with ticks and a rotated label on its right."""
        gid = self.new_id("viridis")
        stops = "".join(f'<stop offset="{k / (len(VIRIDIS) - 1):.4g}" stop-color="{c}"/>'
                        for k, c in enumerate(VIRIDIS))
        self.defs.append(f'<linearGradient id="{gid}" x1="0" y1="1" x2="0" y2="0">{stops}</linearGradient>')
        out = [f'<g class="colourbar"><rect{_attrs(x=float(box.x), y=float(box.y), width=float(box.w))}'
               f'{_attrs(height=float(box.h), fill=f"url(#{gid})", stroke="#333", stroke_width=0.8)}/>']
        lo, hi = (vmin, vmax) if vmax > vmin else (vmin - 0.5 * max(abs(vmin), 1e-9), vmin + 0.5 * max(abs(vmin), 1e-9))
        ticks = nice_ticks(lo, hi, max(2, int(box.h / 70)))
        step = float(ticks[1] - ticks[0]) if len(ticks) > 1 else nice_step(hi - lo, 2)
        ys = box.bottom - (ticks - lo) / (hi - lo) * box.h
        out.append(_path("".join(f"M{_num(box.right)} {_num(y)}h{_num(TICK_PX)}" for y in ys.tolist()),
                         stroke="#333", stroke_width=0.8))
        texts = [tick_label(float(t), step) for t in ticks]
        tx = box.right + TICK_PX + PAD_PX
        out.append(f'<g font-size="{_num(size_px)}">' + "".join(
            _text(tx, y + 0.35 * size_px, t, size_px=None) for t, y in zip(texts, ys.tolist())) + "</g>")
        lx = tx + max((text_width_px(t, size_px) for t in texts), default=0.0) + 6 + size_px
        out.append(_text(lx, box.y + box.h / 2, label, size_px, "middle", rotate=-90.0) + "</g>")
        self.items.append("".join(out))

    def svg(self) -> str:
        """The figure as one ``<svg>`` element."""
        tid = f"{self.prefix}-title"
        body = "".join(i if isinstance(i, str) else i.svg() for i in self.items)
        defs = f"<defs>{''.join(self.defs)}</defs>" if self.defs else ""
        w, h = _num(self.width_px), _num(self.height_px)
        return (f'<svg xmlns="{SVG_NS}" viewBox="0 0 {w} {h}" width="{w}" height="{h}" role="img" '
                f'aria-labelledby="{tid}" font-family="sans-serif" font-size="11">'
                f'<title id="{tid}">{esc(self.title)}</title>{defs}'
                f'<rect width="{w}" height="{h}" fill="#ffffff"/>{body}</svg>')


def _text(x: float, y: float, text: str, size_px: float | None = 11.0, anchor: str = "start",
          colour: str | None = None, rotate: float | None = None, weight: str | None = None,
          cls: str | None = None) -> str:
    transform = f"rotate({rotate:g} {_num(x)} {_num(y)})" if rotate else None
    return (f"<text{_attrs(x=float(x), y=float(y), font_size=None if size_px is None else float(size_px))}"
            f"{_attrs(text_anchor=None if anchor == 'start' else anchor, fill=colour, font_weight=weight)}"
            f"{_attrs(transform=transform, cls=cls)}>{esc(text)}</text>")


def _entry_width(e: LegendEntry, size_px: float) -> float:
    return 2.2 * size_px + 6 + text_width_px(e.label, size_px)


def _legend_item(e: LegendEntry, x: float, yc: float, size_px: float) -> str:
    """The swatch (2.2 em wide) at x and the text after it, centred on the line yc."""
    sw = 2.2 * size_px
    if e.kind == "line":
        swatch = _path(f"M{_num(x)} {_num(yc)}h{_num(sw)}", stroke=e.colour, stroke_width=float(e.width_px),
                       stroke_dasharray=e.dash, fill="none")
    elif e.kind == "box":
        swatch = (f"<rect{_attrs(x=float(x), y=float(yc - 0.4 * size_px), width=float(sw))}"
                  f"{_attrs(height=0.8 * size_px, fill=e.colour, stroke=e.edge, opacity=e.opacity)}/>")
    else:
        style = _marker_style(e.shape, e.size_px, e.colour, e.edge, e.width_px)
        swatch = _path(f"M{_num(x + sw / 2)} {_num(yc)}{_marker_shape(e.shape, e.size_px / 2)}", **style,
                       opacity=e.opacity)
    return swatch + _text(x + sw + 6, yc + 0.35 * size_px, e.label, size_px=None)


# --------------------------------------------------------------------------- axes


class Axes:
    """Axes in a pixel box with limits in data units; layers are drawn in call order, the data
    layers clipped to the box, then the frame, ticks, labels, legends and scale bars."""

    def __init__(self, fig: Figure, box: Box, xlim: tuple[float, float], ylim: tuple[float, float],
                 equal: bool = False, log_y: bool = False):
        self.fig, self.box, self.log_y = fig, box, log_y
        x0, x1 = _span(*xlim)
        y0, y1 = (math.log10(ylim[0]), math.log10(ylim[1])) if log_y else ylim
        y0, y1 = _span(y0, y1)
        if equal and not log_y:  # one scale: the limits of the direction with room to spare grow
            s = min(box.w / (x1 - x0), box.h / (y1 - y0))
            cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
            x0, x1 = cx - box.w / s / 2, cx + box.w / s / 2
            y0, y1 = cy - box.h / s / 2, cy + box.h / s / 2
        self.xlim, self._ylim = (x0, x1), (y0, y1)
        self.sx, self.sy = box.w / (x1 - x0), box.h / (y1 - y0)  # px per data unit (per decade on a log axis)
        self.under: list[str] = []
        self.data: list[str] = []
        self.texts: list[str] = []
        self.over: list[str] = []
        self._ink: list[np.ndarray] = []
        self._taken: list[Box] = []  # labels placed, for overlap tests
        self._ytick_w = 0.0
        self._xtick_h = 0.0

    @property
    def ylim(self) -> tuple[float, float]:
        """The y limits in data units (not logarithms)."""
        y0, y1 = self._ylim
        return (10.0**y0, 10.0**y1) if self.log_y else (y0, y1)

    # ------------------------------------------------------------------ transform
    def px_x(self, x) -> np.ndarray:
        return self.box.x + (np.asarray(x, float) - self.xlim[0]) * self.sx

    def px_y(self, y) -> np.ndarray:
        y = np.asarray(y, float)
        if self.log_y:  # zero and below to the bottom edge (the baseline of counts)
            with np.errstate(divide="ignore", invalid="ignore"):
                y = np.where(y > 0, np.log10(np.where(y > 0, y, 1.0)), self._ylim[0])
            y = np.maximum(y, self._ylim[0])
        return self.box.bottom - (y - self._ylim[0]) * self.sy

    def _note_ink(self, X: np.ndarray, Y: np.ndarray) -> None:
        if len(X):
            k = max(1, len(X) // MAX_INK)
            self._ink.append(np.column_stack([X[::k], Y[::k]]))

    # ------------------------------------------------------------------ data layers
    def markers(self, x, y, shape: str, size_px: float, fill: str, edge: str | None = None,
                width_px: float = 1.0, opacity: float | None = None, cls: str | None = None) -> int:
        """Markers of ``shape`` (MARKERS) at the finite (x, y) inside the limits, one path; the count."""
        X, Y = self.px_x(x), self.px_y(y)
        b = self.box
        ok = np.isfinite(X) & np.isfinite(Y) & (X >= b.x - 0.05) & (X <= b.right + 0.05) & \
            (Y >= b.y - 0.05) & (Y <= b.bottom + 0.05)
        X, Y = X[ok], Y[ok]
        shape_d = _marker_shape(shape, size_px / 2)
        d = "".join([f"M{a:.1f} {c:.1f}{shape_d}" for a, c in zip(X.tolist(), Y.tolist())])
        self.data.append(_path(d, **_marker_style(shape, size_px, fill, edge, width_px), opacity=opacity, cls=cls))
        self._note_ink(X, Y)
        return int(ok.sum())

    def segments(self, x0, y0, x1, y1, colour: str, width_px: float = 1.0, dash: str | None = None,
                 cls: str | None = None) -> None:
        """Line segments (x0, y0)–(x1, y1), one path."""
        X0, Y0, X1, Y1 = self.px_x(x0), self.px_y(y0), self.px_x(x1), self.px_y(y1)
        ok = np.isfinite(X0) & np.isfinite(Y0) & np.isfinite(X1) & np.isfinite(Y1)
        d = "".join([f"M{a:.1f} {b:.1f}L{c:.1f} {e:.1f}" for a, b, c, e in
                     zip(X0[ok].tolist(), Y0[ok].tolist(), X1[ok].tolist(), Y1[ok].tolist())])
        self.data.append(_path(d, fill="none", stroke=colour, stroke_width=float(width_px), stroke_dasharray=dash,
                               cls=cls))
        self._note_ink(np.concatenate([X0[ok], X1[ok]]), np.concatenate([Y0[ok], Y1[ok]]))

    def polylines(self, lines: Sequence[tuple[np.ndarray, np.ndarray]], colour: str, width_px: float = 1.0,
                  dash: str | None = None, cls: str | None = None) -> None:
        """Polylines (x, y), all in one path; a NaN breaks a line."""
        parts = []
        for x, y in lines:
            X, Y = self.px_x(x), self.px_y(y)
            ok = np.isfinite(X) & np.isfinite(Y)
            start = ok & ~np.concatenate([[False], ok[:-1]])
            parts.append("".join([("M" if s else "L") + f"{a:.1f} {b:.1f}"
                                  for a, b, s in zip(X[ok].tolist(), Y[ok].tolist(), start[ok].tolist())]))
            self._note_ink(X[ok], Y[ok])
        self.data.append(_path("".join(parts), fill="none", stroke=colour, stroke_width=float(width_px),
                               stroke_dasharray=dash, stroke_linejoin="round", cls=cls))

    def arrows(self, x, y, u, v, colour: str | Sequence[str], width_px: float = 1.5, head_px: float = 8.0,
               cls: str | None = None) -> None:
        """Arrows from (x, y) to (x + u, y + v) in data units: a shaft and a filled head (``head_px``
        long, shorter on short arrows), one path per colour."""
        X0, Y0 = self.px_x(x), self.px_y(y)
        X1, Y1 = self.px_x(np.asarray(x, float) + u), self.px_y(np.asarray(y, float) + v)
        dx, dy = X1 - X0, Y1 - Y0
        length = np.hypot(dx, dy)
        ok = np.isfinite(length) & (length > 0.05)
        with np.errstate(invalid="ignore", divide="ignore"):
            ux, uy = dx / length, dy / length
        hl = np.minimum(head_px, 0.5 * length)
        hw = 0.45 * hl
        bx, by = X1 - hl * ux, Y1 - hl * uy
        cols = [X0, Y0, bx, by, X1, Y1, bx - hw * uy, by + hw * ux, bx + hw * uy, by - hw * ux]
        for c, idx in _groups(colour, len(X0)):
            idx = idx[ok[idx]]
            rows = zip(*(a[idx].tolist() for a in cols))
            d = "".join([f"M{a:.1f} {b:.1f}L{c_:.1f} {e:.1f}M{f:.1f} {g:.1f}L{h:.1f} {i:.1f}L{j:.1f} {k:.1f}z"
                         for a, b, c_, e, f, g, h, i, j, k in rows])
            self.data.append(_path(d, fill=c, stroke=c, stroke_width=float(width_px), stroke_linejoin="round",
                                   cls=cls))
        self._note_ink(X1[ok], Y1[ok])

    def ellipses(self, x, y, a, b, colour: str | Sequence[str], width_px: float = 1.0,
                 cls: str | None = None) -> None:
        """Axis-aligned ellipses centred at (x, y) with semi-axes ``a`` (along x) and ``b`` (along y) in
        data units, unfilled; one path of arcs per colour."""
        X, Y = self.px_x(x), self.px_y(y)
        A, B = np.abs(np.asarray(a, float)) * self.sx, np.abs(np.asarray(b, float)) * self.sy
        ok = np.isfinite(X) & np.isfinite(Y) & np.isfinite(A) & np.isfinite(B)
        for c, idx in _groups(colour, len(X)):
            idx = idx[ok[idx]]
            d = "".join([f"M{p:.1f} {q:.1f}m-{r:.1f} 0a{r:.1f} {s:.1f} 0 1 0 {2 * r:.1f} 0"
                         f"a{r:.1f} {s:.1f} 0 1 0-{2 * r:.1f} 0z"
                         for p, q, r, s in zip(X[idx].tolist(), Y[idx].tolist(), A[idx].tolist(), B[idx].tolist())])
            self.data.append(_path(d, fill="none", stroke=c, stroke_width=float(width_px), cls=cls))
        self._note_ink(X[ok], Y[ok])

    def bars(self, x, height, width: float, colour: str, bottom: float = 0.0, cls: str | None = None) -> None:
        """Bars centred at ``x``, ``width`` wide (data units), from ``bottom`` to ``bottom + height``; one path."""
        x = np.asarray(x, float)
        h = np.nan_to_num(np.asarray(height, float))
        X0, X1 = self.px_x(x - width / 2), self.px_x(x + width / 2)
        Yb, Yt = self.px_y(np.full(len(x), bottom)), self.px_y(bottom + h)
        d = "".join([f"M{a:.1f} {b:.1f}H{c:.1f}V{e:.1f}H{a:.1f}z"
                     for a, b, c, e in zip(X0.tolist(), Yb.tolist(), X1.tolist(), Yt.tolist())])
        self.data.append(_path(d, fill=colour, cls=cls))
        self._note_ink((X0 + X1) / 2, Yt)

    def stairs(self, edges, values, colour: str, baseline=0.0, cls: str | None = None) -> None:
        """A filled step outline of ``values`` over the bins ``edges`` (n + 1) down to ``baseline``
        (a number or an array of n); one polygon."""
        e = np.asarray(edges, float)
        top = np.asarray(values, float)
        base = np.broadcast_to(np.asarray(baseline, float), top.shape)
        xs = np.repeat(e, 2)[1:-1]
        self.polygon(np.concatenate([xs, xs[::-1]]), np.concatenate([np.repeat(top, 2), np.repeat(base, 2)[::-1]]),
                     colour, cls=cls)

    def fill_between(self, x, lo, hi, colour: str, opacity: float | None = None, cls: str | None = None) -> None:
        """The band between ``lo`` and ``hi`` over ``x``, one polygon."""
        x = np.asarray(x, float)
        self.polygon(np.concatenate([x, x[::-1]]), np.concatenate([np.asarray(hi, float), np.asarray(lo, float)[::-1]]),
                     colour, opacity=opacity, cls=cls)

    def polygon(self, x, y, colour: str, opacity: float | None = None, cls: str | None = None) -> None:
        X, Y = self.px_x(x), self.px_y(y)
        ok = np.isfinite(X) & np.isfinite(Y)
        pts = "L".join([f"{a:.1f} {b:.1f}" for a, b in zip(X[ok].tolist(), Y[ok].tolist())])
        self.data.append(_path(f"M{pts}z" if pts else "", fill=colour, stroke="none", opacity=opacity, cls=cls))
        self._note_ink(X[ok], Y[ok])

    def hline(self, y: float, colour: str, width_px: float = 1.0, dash: str | None = None,
              cls: str | None = None) -> None:
        """A horizontal line across the axes at data ``y``."""
        Y = float(self.px_y(y))
        self.data.append(_path(f"M{_num(self.box.x)} {_num(Y)}H{_num(self.box.right)}", stroke=colour,
                               stroke_width=float(width_px), stroke_dasharray=dash, cls=cls))

    def vline(self, x: float, colour: str, width_px: float = 1.0, dash: str | None = None,
              cls: str | None = None) -> None:
        """A vertical line across the axes at data ``x``."""
        X = float(self.px_x(x))
        self.data.append(_path(f"M{_num(X)} {_num(self.box.y)}V{_num(self.box.bottom)}", stroke=colour,
                               stroke_width=float(width_px), stroke_dasharray=dash, cls=cls))

    # ------------------------------------------------------------------ text in the axes
    def labels(self, x, y, texts: Sequence[str], dx_px: float, dy_px: float, colour: str,
               size_px: float = 10.0, cls: str | None = None) -> int:
        """Texts at the data points, offset by (dx, dy) px; a label that would overlap one placed before
        in these axes is left out. The number drawn."""
        X, Y = self.px_x(x) + dx_px, self.px_y(y) + dy_px
        out = []
        for t, a, b in zip(texts, X.tolist(), Y.tolist()):
            if not (math.isfinite(a) and math.isfinite(b)):
                continue
            box = Box(a, b - 0.8 * size_px, text_width_px(t, size_px), 0.9 * size_px)
            if any(box.overlaps(o) for o in self._taken):
                continue
            self._taken.append(box)
            out.append(_text(a, b, t, size_px=None))
        self.texts.append(f"<g{_attrs(fill=colour, font_size=float(size_px), cls=cls)}>{''.join(out)}</g>")
        return len(out)

    def text(self, x_px: float, y_px: float, text: str, size_px: float = 11.0, anchor: str = "start",
             colour: str | None = None) -> None:
        """Text at a pixel position, drawn above the data."""
        self.texts.append(_text(x_px, y_px, text, size_px, anchor, colour))

    # ------------------------------------------------------------------ decoration
    def x_axis(self, ticks: np.ndarray | None = None, labels: Sequence[str] | None = None, show_labels: bool = True,
               rotate: bool = False, grid: bool = True, size_px: float = 11.0, max_ticks: int | None = None) -> None:
        """Tick marks below the axes with their labels (rotated 90° with ``rotate``), grid lines."""
        if ticks is None:
            ticks = nice_ticks(*self.xlim, max_ticks or max(2, int(self.box.w / 90)))
        ticks = np.asarray(ticks, float)
        if labels is None:
            span = self.xlim[1] - self.xlim[0]
            ticks = ticks[(ticks >= self.xlim[0] - 1e-9 * span) & (ticks <= self.xlim[1] + 1e-9 * span)]
            step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else nice_step(span, 2)
            labels = [tick_label(float(t), step) for t in ticks]
        X = self.px_x(ticks).tolist()
        b = self.box
        if grid:
            self.under.append(_path("".join(f"M{a:.1f} {b.y:.1f}V{b.bottom:.1f}" for a in X),
                                    stroke="#e6e6e6", stroke_width=0.8))
        self.over.append(_path("".join(f"M{a:.1f} {b.bottom:.1f}v{TICK_PX:g}" for a in X), stroke="#333",
                               stroke_width=0.8, cls="xticks"))
        if not show_labels:
            return
        y = b.bottom + TICK_PX + PAD_PX
        if rotate:
            items = [_text(a + 0.35 * size_px, y, t, None, "end", rotate=-90.0) for a, t in zip(X, labels)]
            self._xtick_h = max((text_width_px(t, size_px) for t in labels), default=0.0) + TICK_PX + PAD_PX
        else:
            items = [_text(a, y + 0.8 * size_px, t, None, "middle") for a, t in zip(X, labels)]
            self._xtick_h = 1.1 * size_px + TICK_PX + PAD_PX
        self.over.append(f'<g font-size="{_num(size_px)}" class="xticklabels">{"".join(items)}</g>')

    def y_axis(self, ticks: np.ndarray | None = None, show_labels: bool = True, grid: bool = True,
               size_px: float = 11.0, max_ticks: int | None = None) -> None:
        """Tick marks left of the axes with their labels (decades on a log axis), grid lines."""
        minor = np.zeros(0)
        if self.log_y:
            k0, k1 = math.ceil(self._ylim[0] - 1e-9), math.floor(self._ylim[1] + 1e-9)
            ticks = 10.0 ** np.arange(k0, k1 + 1)
            labels = [decade_label(k) for k in range(k0, k1 + 1)]
            m = (10.0 ** np.arange(k0 - 1, k1 + 1)[:, None] * np.arange(2, 10)[None, :]).ravel()
            lo, hi = self.ylim
            minor = m[(m > lo) & (m < hi)]
        else:
            if ticks is None:
                ticks = nice_ticks(*self._ylim, max_ticks or max(2, int(self.box.h / 55)))
            ticks = np.asarray(ticks, float)
            step = float(np.min(np.diff(ticks))) if len(ticks) > 1 else nice_step(self._ylim[1] - self._ylim[0], 2)
            labels = [tick_label(float(t), step) for t in ticks]
        Y = self.px_y(ticks).tolist()
        b = self.box
        if grid:
            self.under.append(_path("".join(f"M{b.x:.1f} {a:.1f}H{b.right:.1f}" for a in Y),
                                    stroke="#e6e6e6", stroke_width=0.8))
        marks = "".join(f"M{b.x:.1f} {a:.1f}h-{TICK_PX:g}" for a in Y)
        marks += "".join(f"M{b.x:.1f} {a:.1f}h-{TICK_PX / 2:g}" for a in self.px_y(minor).tolist())
        self.over.append(_path(marks, stroke="#333", stroke_width=0.8, cls="yticks"))
        if not show_labels:
            return
        x = b.x - TICK_PX - PAD_PX
        items = [_text(x, a + 0.35 * size_px, t, None, "end") for a, t in zip(Y, labels)]
        self._ytick_w = max((text_width_px(t, size_px) for t in labels), default=0.0) + TICK_PX + PAD_PX
        self.over.append(f'<g font-size="{_num(size_px)}" class="yticklabels">{"".join(items)}</g>')

    def xlabel(self, text: str, size_px: float = 13.0) -> None:
        self.over.append(_text(self.box.x + self.box.w / 2, self.box.bottom + self._xtick_h + 1.05 * size_px, text,
                               size_px, "middle"))

    def ylabel(self, text: str, size_px: float = 13.0) -> None:
        x = self.box.x - self._ytick_w - 0.45 * size_px
        self.over.append(_text(x, self.box.y + self.box.h / 2, text, size_px, "middle", rotate=-90.0))

    def title(self, text: str, size_px: float = 16.0) -> None:
        """The title centred above the axes; a newline in ``text`` starts a line (the last one lowest)."""
        lines = text.split("\n")
        x, y = self.box.x + self.box.w / 2, self.box.y - 0.5 * size_px
        self.over.append("".join(_text(x, y - (len(lines) - 1 - i) * 1.2 * size_px, t, size_px, "middle", cls="title")
                                 for i, t in enumerate(lines)))

    def legend(self, entries: Sequence[LegendEntry], loc: str = "upper right", size_px: float = 11.0,
               columns: int = 1) -> None:
        """A framed legend in a corner of the axes (``upper right``, ``upper left``, ``lower left``,
        ``lower right``, or ``best``: the corner that covers the fewest drawn data), entries in
        ``columns`` columns (row by row)."""
        if not entries:
            return
        line = 1.5 * size_px
        cols = max(1, min(columns, len(entries)))
        col_w = max(_entry_width(e, size_px) for e in entries) + 12
        rows = math.ceil(len(entries) / cols)
        box = self._corner_box(col_w * cols + 2, line * rows + 8, loc)
        out = [f'<g class="legend" font-size="{_num(size_px)}">'
               f'<rect{_attrs(x=box.x, y=box.y, width=box.w, height=box.h)}'
               f'{_attrs(fill="#ffffff", fill_opacity=0.85, stroke="#cccccc", rx=3.0)}/>']
        for i, e in enumerate(entries):
            r, c = divmod(i, cols)
            out.append(_legend_item(e, box.x + 7 + c * col_w, box.y + 4 + line * (r + 0.5), size_px))
        out.append("</g>")
        self.over.append("".join(out))

    def scale_bar(self, length: float, label: str, loc: str = "lower left", size_px: float = 11.0) -> None:
        """A bar ``length`` data units (along x) long with ``label`` above it, framed, in a corner."""
        bar = float(length) * self.sx
        w = max(bar, text_width_px(label, size_px)) + 14
        h = size_px + 20
        box = self._corner_box(w, h, loc)
        x0, y = box.x + (box.w - bar) / 2, box.bottom - 6
        self.over.append(
            f'<g class="scalebar"><rect{_attrs(x=box.x, y=box.y, width=box.w, height=box.h)}'
            f'{_attrs(fill="#ffffff", fill_opacity=0.85, stroke="#333333", stroke_width=0.8)}/>'
            + _path(f"M{_num(x0)} {_num(y - 3)}v3H{_num(x0 + bar)}v-3", fill="none", stroke="#000000",
                    stroke_width=1.5)
            + _text(box.x + box.w / 2, box.y + 4 + 0.85 * size_px, label, size_px, "middle") + "</g>")

    def _corner_box(self, w: float, h: float, loc: str, pad: float = 6.0) -> Box:
        b = self.box
        corners = {"upper right": Box(b.right - pad - w, b.y + pad, w, h),
                   "upper left": Box(b.x + pad, b.y + pad, w, h),
                   "lower left": Box(b.x + pad, b.bottom - pad - h, w, h),
                   "lower right": Box(b.right - pad - w, b.bottom - pad - h, w, h)}
        if loc != "best":
            if loc not in corners:
                raise ValueError(f"unknown legend location {loc!r} (expected one of {', '.join(corners)} or best)")
            return corners[loc]
        ink = np.vstack(self._ink) if self._ink else np.zeros((0, 2))

        def covered(c: Box) -> int:
            return int(np.sum((ink[:, 0] >= c.x) & (ink[:, 0] <= c.right) & (ink[:, 1] >= c.y) &
                              (ink[:, 1] <= c.bottom)))
        return min(corners.values(), key=covered)  # the first of the least covered, in the order above

    def frame(self) -> None:
        b = self.box
        self.over.insert(0, f"<rect{_attrs(x=b.x, y=b.y, width=b.w, height=b.h)}"
                            f'{_attrs(fill="none", stroke="#333333", stroke_width=0.8)}/>')

    def svg(self) -> str:
        cid = self.fig.new_id("clip")
        b = self.box
        self.fig.defs.append(f'<clipPath id="{cid}"><rect{_attrs(x=b.x, y=b.y, width=b.w, height=b.h)}/></clipPath>')
        return (f'<g class="axes">{"".join(self.under)}<g clip-path="url(#{cid})">{"".join(self.data)}</g>'
                f'{"".join(self.texts)}{"".join(self.over)}</g>')


def _span(lo: float, hi: float) -> tuple[float, float]:
    """Limits in increasing order with a non-zero span (0–1 when not finite)."""
    lo, hi = float(lo), float(hi)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, 1.0
    if lo == hi:
        half = max(abs(lo) * 1e-3, 0.5)
        return lo - half, hi + half
    return min(lo, hi), max(lo, hi)
