"""``python -m bench.scaling [--sizes 10,20,30,40,100]``: how each stage grows with the block.

For the bundled sample (11 photos, the strip method as its project says) and each n × n block
(the bench's block workloads, the bundle): the command line end to end with the report
(``bench.worker.cli``, a fresh process), its ``report.json`` stage timings, the bundle's
iterations and covariance, and the child's peak RSS; the same command line without the report
(the core's fallback when report.html cannot be imported), so the report's share of the run in
wall and CPU seconds (best of ``--repeat``); then the exponent k of t ∝ photos^k fitted (least
squares in log-log) per stage over the sizes. Results to
``bench/scaling.json`` and printed. The 100 × 100 block takes minutes (docs/benchmark.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .run import ROOT, Runner, log, table
from .workloads import _block


def fit_exponent(xs: list[float], ys: list[float]) -> float | None:
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y and y > 0]
    if len(pts) < 2:
        return None
    mx = sum(p for p, _ in pts) / len(pts)
    my = sum(q for _, q in pts) / len(pts)
    sxx = sum((p - mx) ** 2 for p, _ in pts)
    return sum((p - mx) * (q - my) for p, q in pts) / sxx if sxx else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.scaling", description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="10,20,30,40", help="n of the n × n blocks (comma-separated)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "scaling.json"))
    ap.add_argument("--keep", metavar="DIR", help="keep (and reuse) the simulated projects in DIR")
    ap.add_argument("--repeat", type=int, default=2, help="runs with and without the report, best taken "
                    "(default 2; the 100 × 100 block always once)")
    ap.add_argument("--no-sample", action="store_true", help="leave out the 11-photo sample")
    args = ap.parse_args(argv)
    env = dict(os.environ)
    env.setdefault("PROJ_DATA", "/usr/share/proj")
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    work = Path(tempfile.mkdtemp(prefix="aerotri-scaling-"))
    data = Path(args.keep) if args.keep else work / "data"
    data.mkdir(parents=True, exist_ok=True)
    run = Runner(work, env)
    rows = []

    def both(name: str, photos: int, project: Path, method: str, repeat: int) -> dict:
        log(f"scaling: {name} end to end, with and without the report")
        out = run("cli", {"project": str(project), "out": str(work / f"{name}-out"), "report": True,
                          "repeat": repeat, "method": method})
        bare = run("cli", {"project": str(project), "out": str(work / f"{name}-bare"), "report": False,
                           "repeat": repeat, "method": method})
        shutil.rmtree(work / f"{name}-out", ignore_errors=True)
        shutil.rmtree(work / f"{name}-bare", ignore_errors=True)
        row = {"name": name, "photos": photos, **out}
        if "seconds" in out and "seconds" in bare:
            row["without_report_seconds"], row["without_report_cpu_seconds"] = bare["seconds"], bare["cpu_seconds"]
            row["report_share"] = (out["seconds"] - bare["seconds"]) / out["seconds"]
            row["report_share_cpu"] = (out["cpu_seconds"] - bare["cpu_seconds"]) / out["cpu_seconds"]
        return row

    try:
        if not args.no_sample:
            rows.append(both("sample", 11, ROOT / "resources" / "sample" / "project.toml", "strip", args.repeat))
        for n in [int(x) for x in args.sizes.split(",") if x]:
            w = _block(n)
            project = data / w.name / "project.toml"
            if not project.exists():
                log(f"scaling: simulating {w.name}")
                gen = run("generate", {"workload": dataclasses.asdict(w), "dir": str(data / w.name)})
                if "error" in gen:
                    rows.append({"name": w.name, "error": gen["error"]})
                    continue
            rows.append(both(w.name, w.photos, project, "bundle", 1 if w.photos > 2000 else args.repeat))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    ok = [r for r in rows if "timings_s" in r and r["name"] != "sample"]
    shown = [r for r in rows if "timings_s" in r]
    stages = list(ok[0]["timings_s"]) if ok else []
    xs = [r["photos"] for r in ok]
    fits = {k: fit_exponent(xs, [r["timings_s"].get(k) for r in ok]) for k in stages}
    fits["total"] = fit_exponent(xs, [r["seconds"] for r in ok])
    fits["rss"] = fit_exponent(xs, [r["rss_peak_mib"] for r in ok])
    head = ["workload", "photos"] + stages + ["total s", "cpu s", "rss MiB", "w/o report s", "report", "report cpu"]

    def pct(r: dict, key: str) -> str:
        return f"{100 * r[key]:.1f} %" if key in r else "—"

    body = [[r["name"], r["photos"]] + [f"{r['timings_s'].get(k, 0):.2f}" for k in stages]
            + [f"{r['seconds']:.2f}", f"{r['cpu_seconds']:.2f}", f"{r['rss_peak_mib']:.0f}",
               f"{r['without_report_seconds']:.2f}" if "without_report_seconds" in r else "—",
               pct(r, "report_share"), pct(r, "report_share_cpu")] for r in shown]
    body.append(["exponent (blocks)", ""] + [f"{fits[k]:.2f}" if fits[k] is not None else "—" for k in stages]
                + [f"{fits['total']:.2f}" if fits["total"] is not None else "—", "",
                   f"{fits['rss']:.2f}" if fits["rss"] is not None else "—", "", "", ""])
    text = table(body, head)
    Path(args.out).write_text(json.dumps({"rows": rows, "exponents": fits, "printout": text}, indent=1) + "\n")
    print(text)
    return 0 if len(shown) == len(rows) else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
