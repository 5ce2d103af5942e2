"""report.html: the run's report for a person, one self-contained file (docs/format.md §4).

The sections and tables come from ``sections`` (every value keyed to report.json or its
table: ``data-key`` / ``data-table``, see there), the figures from ``plots`` and ``camera``
(SVG drawn by ``svg``, numpy only), inlined as ``<svg>`` elements with their ids unique in
the document; this module assembles them into one document: inline CSS, no scripts, no
external fonts or links.
"""

from __future__ import annotations

import html
from pathlib import Path

from ..solution import Solution
from . import sections as s
from .camera import camera_section
from .plots import PlotData, nice_down
from .sections import key_path

__all__ = ["key_path", "nice_down", "render", "write_html"]

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif;margin:0;
 background:#f4f5f7;color:#1d2330;font-size:14px;line-height:1.4}
main{max-width:1280px;margin:0 auto;padding:16px 24px 48px;background:#fff}
h1{font-size:24px;margin:8px 0 4px}h2{font-size:19px;margin:28px 0 8px;border-bottom:2px solid #d5dae3;
 padding-bottom:3px}h3{font-size:15px;margin:18px 0 6px}
.sub{color:#5a6272;margin:0 0 12px}
table{border-collapse:collapse;margin:6px 0 12px;font-variant-numeric:tabular-nums}
th,td{border:1px solid #d5dae3;padding:3px 8px;text-align:right;vertical-align:top}
th{background:#eef1f6;font-weight:600}td.l,th.l{text-align:left}
tbody tr:nth-child(even){background:#f8f9fb}
tr.bad td{background:#fde4e4}tr.rej td{background:#fff0d6;color:#6b4b00}
span.bad{color:#b00020;font-weight:600}
table.kv th{text-align:left;width:220px}table.kv td{text-align:left}
.alert{border:2px solid #b00020;background:#fff3f3;border-radius:6px;padding:8px 14px;margin:12px 0}
.alert h2{border:0;color:#b00020;margin:4px 0 6px}
.warn{border:1px solid #c98a00;background:#fff9e8;border-radius:6px;padding:6px 14px;margin:10px 0}
.ok{border:1px solid #2e7d32;background:#eef8ee;border-radius:6px;padding:6px 14px;margin:10px 0}
.note{color:#5a6272;font-style:italic}
.scroll{max-height:360px;overflow:auto;display:inline-block;max-width:100%}
figure{margin:10px 0 18px}figure svg{display:block;max-width:100%;height:auto;border:1px solid #e3e6ec}
figcaption{color:#464e5e;font-size:13px;max-width:1000px}
details{margin:8px 0}summary{cursor:pointer;font-weight:600}
footer{margin-top:32px;color:#6b7383;font-size:12px}
"""



def write_html(solution: Solution, path) -> None:
    """Write ``report.html`` for ``solution`` to ``path`` (UTF-8)."""
    Path(path).write_text(render(solution), encoding="utf-8")


def render(solution: Solution) -> str:
    """The whole report as an HTML document."""
    rep = solution.report
    data = PlotData.of(solution)
    body = [
        s._title(solution), s._alerts(rep), s._summary(solution), s._interior(rep), s._relative(solution),
        s._absolute(solution, data), s._polynomial(rep), s._stations(solution), s._image_section(solution, data),
        s._precision(solution, data), camera_section(solution, s), s._other(rep), s._points_appendix(solution),
        s._footer(rep),
    ]
    name = html.escape(str(rep.get("project", solution.name)))
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>aerotri report: {name}</title><style>{_CSS}</style></head>"
            f"<body><main>{''.join(body)}</main></body></html>\n")
