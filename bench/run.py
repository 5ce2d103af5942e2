"""``python -m bench.run [--quick] [--only NAME ...]``: the benchmark (``make bench``).

Every measurement runs in a fresh worker process (``bench.worker``): the simulation, the
pipeline, and each solver of the comparison, so that each has its own peak memory. The
table is printed and written, with the machine's description, to ``bench/results.json``.
What is measured and how: docs/benchmark.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from . import machine
from .workloads import Workload, select

ROOT = Path(__file__).resolve().parents[1]
REL = 1e-6  # "the same final cost": within this, relative
SOLVERS = ("pycolmap", "scipy", "scipy_analytic", "scipy_defaults", "scipy_truth")
COMPARE_MAX_PHOTOS = 2000  # above: no scipy / pycolmap (scipy needs ~2 GiB at 1600 photos, growing faster)
READ_ROWS = {"full": 2_000_000, "quick": 200_000}


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def ensure_requirements(install: bool) -> str | None:
    """pycolmap from requirements-bench.txt into this venv when missing; its version or None."""
    try:
        import pycolmap

        return pycolmap.__version__
    except Exception:
        pass
    if install:
        req = ROOT / "requirements-bench.txt"
        log(f"bench: installing {req.name} into {sys.prefix}")
        r = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r",
                            str(req)], cwd=ROOT)
        if r.returncode == 0:
            try:
                import importlib

                importlib.invalidate_caches()
                import pycolmap

                return pycolmap.__version__
            except Exception:
                pass
        log("bench: pycolmap could not be installed; its columns will be null")
    return None


class Runner:
    def __init__(self, work: Path, env: dict):
        self.work, self.env = work, env
        self.n = 0

    def __call__(self, task: str, spec: dict, timeout: float | None = None) -> dict:
        self.n += 1
        spec_path = self.work / f"spec{self.n}.json"
        out_path = self.work / f"out{self.n}.json"
        spec_path.write_text(json.dumps(spec, default=float))
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "bench.worker", task, str(spec_path), str(out_path)],
                           cwd=ROOT, env=self.env, capture_output=True, text=True, timeout=timeout)
        wall = time.perf_counter() - t0
        if r.returncode != 0 or not out_path.exists():
            tail = (r.stderr or r.stdout).strip().splitlines()[-6:]
            log(f"bench: {task} failed (exit {r.returncode}):\n  " + "\n  ".join(tail))
            return {"error": "\n".join(tail), "exit_code": r.returncode}
        out = json.loads(out_path.read_text())
        out["wall_seconds"] = round(wall, 3)
        return out


# ------------------------------------------------------------------------------ workloads


def run_strip(w: Workload, run: Runner, args, data: Path) -> dict:
    gen = run("generate", {"workload": dataclasses.asdict(w), "dir": str(data / w.name)})
    if "error" in gen:
        return {"name": w.name, "kind": w.kind, "error": gen["error"]}
    log(f"  {w.name}: simulated {gen['photos']} photos in {gen['seconds']:.1f} s; strip pipeline")
    st = run("strip", {"project": gen["project"], "repeat": args.repeat})
    entry = {"name": w.name, "kind": "strip", "photos": gen["photos"], "points": gen["points"],
             "observations": gen["observations"], "control_points": gen["control"], "generate": gen,
             "load_average": [round(x, 2) for x in os.getloadavg()]}
    if "error" in st:
        entry["error"] = st["error"]
        return entry
    entry.update(stage_seconds=st["stage_seconds"], seconds=st["seconds"], all_seconds=st["all_seconds"],
                 seconds_per_photo=st["seconds"] / gen["photos"], pipeline_timings_s=st["pipeline_timings_s"],
                 peak_mib=st["peak_mib"], rss_peak_mib=st["rss_peak_mib"], traced_peak_mib=st.get("traced_peak_mib"))
    return entry


def run_block(w: Workload, run: Runner, args, data: Path, colmap: str | None) -> dict:
    gen = run("generate", {"workload": dataclasses.asdict(w), "dir": str(data / w.name)})
    if "error" in gen:
        return {"name": w.name, "kind": w.kind, "error": gen["error"]}
    log(f"  {w.name}: simulated {gen['photos']} photos, {gen['observations']} image points in "
        f"{gen['seconds']:.1f} s; pipeline with the bundle")
    npz = str(data / f"{w.name}.npz")
    bp = run("bundle_pipeline", {"project": gen["project"], "npz": npz,
                                 "repeat": 1 if gen["photos"] > COMPARE_MAX_PHOTOS else args.repeat})
    entry = {"name": w.name, "kind": "block", "photos": gen["photos"], "generate": gen,
             "load_average": [round(x, 2) for x in os.getloadavg()]}
    if "error" in bp:
        entry["error"] = bp["error"]
        return entry
    entry.update(points=bp["points"], observations=bp["observations"], control_points=bp["control_points"],
                 stage_seconds=bp["stage_seconds"], seconds=bp["seconds"], all_seconds=bp["all_seconds"],
                 iteration_seconds=bp["iteration_seconds"], covariance_seconds=bp["covariance_seconds"],
                 iterations=bp["iterations"], pipeline_cost=bp["cost"], peak_mib=bp["peak_mib"],
                 rss_peak_mib=bp["rss_peak_mib"], traced_peak_mib=bp.get("traced_peak_mib"))
    big = gen["photos"] > COMPARE_MAX_PHOTOS
    reps = 1 if big else args.repeat
    log(f"  {w.name}: the command line end to end, with and without the report")
    out_dir = str(data / f"{w.name}-out")
    cli = {"with_report": run("cli", {"project": gen["project"], "out": out_dir, "report": True, "repeat": reps}),
           "without_report": run("cli", {"project": gen["project"], "out": out_dir + "-noreport", "report": False,
                                         "repeat": reps})}
    shutil.rmtree(out_dir, ignore_errors=True)
    shutil.rmtree(out_dir + "-noreport", ignore_errors=True)
    a_s, b_s = cli["with_report"].get("seconds"), cli["without_report"].get("seconds")
    cli["report_share"] = (a_s - b_s) / a_s if a_s and b_s else None
    a_c, b_c = cli["with_report"].get("cpu_seconds"), cli["without_report"].get("cpu_seconds")
    cli["report_share_cpu"] = (a_c - b_c) / a_c if a_c and b_c else None
    entry["cli"] = cli
    if "scipy_truth" not in args.skip and not big:
        log(f"  {w.name}: scipy least_squares from the truth (defaults, limit {args.scipy_limit_s:g} s, "
            f"best of {reps})")
        entry["scipy_truth"] = run("scipy_truth", {"npz": npz, "project": gen["project"],
                                                   "time_limit_s": args.scipy_limit_s, "repeat": reps},
                                   timeout=args.scipy_limit_s * 3 * reps + 600)
    if big:
        log(f"  {w.name}: more than {COMPARE_MAX_PHOTOS} photos: aerotri alone, no scipy / pycolmap")
        entry["compared"] = False
        return entry
    log(f"  {w.name}: aerotri on problems W and F")
    a = run("aerotri", {"npz": npz, "repeat": args.repeat})
    partial = "partial" in w.edits  # problem F holds XYZ control points fixed: not with XY- and Z-only control
    af = {"available": False, "why": "partial control"} if partial else \
        run("aerotri_fixed", {"npz": npz, "repeat": args.repeat})
    solvers = {"aerotri": a, "aerotri_fixed": af}
    target = a.get("cost")
    target_f = af.get("cost")
    if "pycolmap" not in args.skip and not partial:
        if colmap is None:
            solvers["pycolmap"] = {"available": False}
        else:
            log(f"  {w.name}: pycolmap on problem F")
            solvers["pycolmap"] = run("pycolmap", {"npz": npz, "repeat": args.repeat, "target": target_f,
                                                   "rel": REL})
    limit = args.scipy_limit_s
    for key, jac, preset, tgt in (("scipy", "fd", "scaled", target), ("scipy_analytic", "analytic", "scaled", target),
                                  ("scipy_defaults", "fd", "defaults", None)):
        if key in args.skip:
            continue
        log(f"  {w.name}: {key} (jac={jac}, preset={preset}, limit {limit:g} s)")
        solvers[key] = run("scipy", {"npz": npz, "jac": jac, "preset": preset, "target": tgt, "rel": REL,
                                     "time_limit_s": limit}, timeout=limit * 3 + 600)
    entry["solvers"] = solvers
    # the fields of the comparison, flat
    def sec(k):
        s = solvers.get(k) or {}
        return s.get("seconds") if "error" not in s and s.get("available", True) else None

    def cost(k):
        s = solvers.get(k) or {}
        return s.get("cost") if "error" not in s and s.get("available", True) else None

    entry.update(aerotri_seconds=sec("aerotri"), aerotri_cost=cost("aerotri"),
                 scipy_seconds=sec("scipy"), scipy_cost=cost("scipy"),
                 scipy_capped=((solvers.get("scipy") or {}).get("stopped_by") == "time limit"
                               if "scipy" in solvers else None),
                 scipy_analytic_seconds=sec("scipy_analytic"), scipy_analytic_cost=cost("scipy_analytic"),
                 scipy_defaults_seconds=sec("scipy_defaults"), scipy_defaults_cost=cost("scipy_defaults"),
                 aerotri_fixed_seconds=sec("aerotri_fixed"), aerotri_fixed_cost=cost("aerotri_fixed"),
                 pycolmap_seconds=sec("pycolmap"), pycolmap_cost=cost("pycolmap"),
                 aerotri_peak_mib=a.get("peak_mib"), aerotri_traced_peak_mib=a.get("traced_peak_mib"))
    # the prepared problem is the pipeline's: aerotri's cost on it equals the pipeline's bundle cost
    entry["prepared_vs_pipeline_cost_rel"] = _rel(a.get("cost"), bp.get("cost"))
    return entry


def run_ortho(args, work: Path, env: dict) -> dict:
    """bench.ortho_speed in a child process: aerotri's orthophoto of one 15 µm scan against gdalwarp."""
    log("bench: orthophoto of a 15 µm scan against gdalwarp (bench.ortho_speed; many minutes)")
    out = work / "ortho_speed.json"
    cmd = [sys.executable, "-m", "bench.ortho_speed", "--out", str(out), "--work", str(work / "ortho"),
           "--repeat", str(max(2, min(args.repeat, 3)))]
    if args.ortho_source:
        cmd += ["--source", args.ortho_source]
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if r.returncode or not out.exists():
        tail = (r.stderr or r.stdout).strip().splitlines()[-6:]
        log("bench: ortho_speed failed:\n  " + "\n  ".join(tail))
        return {"name": "ortho15", "kind": "ortho", "error": "\n".join(tail)}
    return {"name": "ortho15", "kind": "ortho", **json.loads(out.read_text())}


def run_read(run: Runner, rows: int, data: Path) -> dict:
    log(f"bench: reading an image-point file of {rows} rows")
    spec = {"csv": str(data / "read_rows.csv"), "rows": rows}
    made = run("write_rows", spec)
    out = run("read_rows", spec) if "error" not in made else made
    return {"name": f"read{rows}", "kind": "read", **out}


def run_dem(work: Path) -> dict:
    """The DEM of one 15 000² px stereo model (``bench.dem_memory``: each phase in its own process)."""
    from . import dem_memory

    log("bench: the DEM of a 15 000 × 15 000 px model (render, solve, dem)")
    figures = dem_memory.measure(work)
    entry: dict = {"name": "dem15000", "kind": "dem", "phases": figures}
    if any("error" in f for f in figures.values()):
        entry["error"] = "; ".join(str(f["error"]) for f in figures.values() if "error" in f)
    return entry
def run_measure(env: dict, data: Path) -> dict:
    """The measuring on 15 000² px scans (``bench.measure_speed``, in its own processes)."""
    out = data / "measure_speed.json"
    log("bench: measuring at real size (bench.measure_speed; the render is kept in "
        f"{data / 'aerotri_measure_speed'})")
    r = subprocess.run([sys.executable, "-m", "bench.measure_speed", "--dir", str(data / "aerotri_measure_speed"),
                        "--out", str(out)], cwd=ROOT, env=env, capture_output=True, text=True)
    if not out.exists():
        return {"error": (r.stderr or r.stdout).strip().splitlines()[-6:]}
    return json.loads(out.read_text())


def run_chain(env: dict, data: Path, keep: bool) -> dict:
    """The whole chain on a 12-photo block of 15 µm scans (``bench.chain``, each stage in its own process)."""
    out = data / "chain.json"
    work = data / "aerotri_chain"
    log(f"bench: the whole chain, 12 photos at 15 µm (bench.chain in {work}; one to two hours, ~4 GB of disk)")
    cmd = [sys.executable, "-m", "bench.chain", "--dir", str(work), "--out", str(out)] + (["--keep"] if keep else [])
    r = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    if not out.exists():
        return {"error": (r.stderr or r.stdout).strip().splitlines()[-6:]}
    return json.loads(out.read_text())


# ------------------------------------------------------------------------------ printout


def _f(v, fmt="{:.3f}", none="—"):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return none
    return fmt.format(v)


def _rel(c, ref):
    if c is None or ref is None:
        return None
    return (c - ref) / ref


def table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).rjust(w) if i else str(c).ljust(w) for i, (c, w) in enumerate(zip(r, widths)))  # noqa: E731
    return "\n".join([line(header), "  ".join("-" * w for w in widths)] + [line(r) for r in rows])


STRIP_STAGES = ["read", "refine", "frames", "relative_orientation", "model_coordinates", "assembly",
                "absolute_orientation", "polynomial_adjustment", "outputs"]
SHORT = {"relative_orientation": "rel.or", "model_coordinates": "model", "assembly": "assem",
         "absolute_orientation": "abs.or", "polynomial_adjustment": "poly", "outputs": "output",
         "refine": "refine", "frames": "frames", "read": "read"}


def linear_fit(strips: list[dict]) -> dict | None:
    pts = [(e["photos"], e["seconds"]) for e in strips if "seconds" in e]
    if len(pts) < 2:
        return None
    n = len(pts)
    mx = sum(p for p, _ in pts) / n
    my = sum(t for _, t in pts) / n
    sxx = sum((p - mx) ** 2 for p, _ in pts)
    b = sum((p - mx) * (t - my) for p, t in pts) / sxx
    a = my - b * mx
    per = [t / p for p, t in pts]
    ratio = per[-1] / per[0]
    big, small = max(pts), min(pts)
    return {"intercept_s": a, "slope_s_per_photo": b, "seconds_per_photo": per,
            "per_photo_ratio_largest_to_smallest": ratio,
            "photos_ratio": big[0] / small[0], "time_ratio": big[1] / small[1],
            "linear": bool(ratio < 1.25)}


def report(results: dict) -> str:
    out = [f"machine: {machine.one_line(results['machine'])}; aerotri at {results.get('commit')}",
           f"load average at start {results['load_average_start']}, at end {results['load_average_end']}", ""]
    strips = [e for e in results["workloads"] if e["kind"] == "strip"]
    blocks = [e for e in results["workloads"] if e["kind"] == "block"]
    if strips:
        out.append("Strip pipeline (pipeline.run, method strip; seconds; best of "
                   f"{results['settings']['repeat']}; rss = ru_maxrss growth of a fresh process over its imports, "
                   "traced = tracemalloc peak of one more run)")
        rows = []
        for e in strips:
            if "error" in e:
                rows.append([e["name"], e.get("photos", "")] + ["error"] * (len(STRIP_STAGES) + 4))
                continue
            s = e["stage_seconds"]
            rows.append([e["name"], e["photos"], e["points"], e["observations"]]
                        + [_f(s.get(k)) for k in STRIP_STAGES]
                        + [_f(e["seconds"]), _f(e["seconds_per_photo"] * 1000, "{:.2f}"), _f(e["peak_mib"], "{:.0f}"),
                           _f(e.get("traced_peak_mib"), "{:.0f}"), _f(e["generate"]["seconds"], "{:.1f}")])
        out.append(table(rows, ["workload", "photos", "points", "obs"] + [SHORT[k] for k in STRIP_STAGES]
                         + ["total", "ms/photo", "rss MiB", "traced MiB", "sim s"]))
        fit = results.get("strip_linearity")
        if fit:
            out.append(f"linearity: t ≈ {fit['intercept_s']:.3f} s + {fit['slope_s_per_photo'] * 1000:.2f} ms "
                       "× photos; "
                       f"{fit['photos_ratio']:.0f}× the photos take {fit['time_ratio']:.2f}× the time; "
                       f"time per photo, largest / smallest strip = {fit['per_photo_ratio_largest_to_smallest']:.2f} "
                       f"→ {'linear' if fit['linear'] else 'NOT linear'}")
        out.append("")
    if blocks:
        out.append("Bundle in the pipeline (pipeline.run, method bundle; seconds; covariance = cofactors, "
                   "redundancy numbers, w-tests)")
        rows = []
        for e in blocks:
            if "error" in e and "stage_seconds" not in e:
                rows.append([e["name"], e.get("photos", ""), "error", "", "", "", "", "", "", "", ""])
                continue
            s = e["stage_seconds"]
            its = " ".join(f"{t:.2f}" for t in e["iteration_seconds"])
            rows.append([e["name"], e["photos"], e["points"], e["observations"], _f(e["generate"]["seconds"], "{:.1f}"),
                         _f(s.get("read", 0) + s.get("refine", 0) + s.get("frames", 0)),
                         _f(s.get("relative_orientation")), _f(s.get("absolute_orientation")), its,
                         _f(e["covariance_seconds"]), _f(s.get("bundle")), _f(e["seconds"]),
                         _f(e["peak_mib"], "{:.0f}"), _f(e.get("traced_peak_mib"), "{:.0f}"),
                         _f(e.get("aerotri_peak_mib"), "{:.0f}") + "/"
                         + _f(e.get("aerotri_traced_peak_mib"), "{:.0f}")])
        checks = ", ".join(f"{e['name']} {_f(e.get('prepared_vs_pipeline_cost_rel'), '{:+.0e}')}" for e in blocks
                           if "solvers" in e)
        foot = ("  the comparison's problem is the pipeline's: aerotri's cost on it minus the pipeline's bundle cost, "
                f"relative: {checks}")
        out.append(table(rows, ["workload", "photos", "points", "obs", "sim s", "read+ref", "strips", "abs.or",
                                "bundle iterations (s each)", "covar", "bundle", "total", "rss MiB", "traced MiB",
                                "adjust rss/traced"]))
        out.append(foot)
        out.append("")
        out.append(f"Bundle comparison: same observations, same start values; seconds to the final cost "
                   f"(cost = ½ Σ whitened residual², evaluated by bench.problem on each solver's result); "
                   f"'same' = within {REL:g} relative of aerotri's")
        out.append("problem W (weighted control, as the pipeline solves it): aerotri vs scipy least_squares trf")
        rows = []
        for e in blocks:
            if "solvers" not in e:
                continue
            a = e["solvers"]["aerotri"]
            row = [e["name"], _f(a.get("seconds")), _f(a.get("cost"), "{:.6f}"), a.get("iterations", "")]
            for k in ("scipy", "scipy_analytic", "scipy_defaults"):
                s = e["solvers"].get(k)
                if not s or "error" in s:
                    row += ["—", "—", "—"]
                    continue
                rel = _rel(s.get("cost"), a.get("cost"))
                mark = {"target": "", "time limit": " capped", "own": " own stop"}.get(s.get("stopped_by"), "")
                ratio = s["seconds"] / a["seconds"] if a.get("seconds") else None
                row += [f"{s['seconds']:.2f}{mark}", f"{_f(rel, '{:+.1e}')}", _f(ratio, "{:.0f}×")]
            rows.append(row)
        out.append(table(rows, ["workload", "aerotri s", "aerotri cost", "its",
                                "scipy-fd s", "Δcost", "ratio", "scipy-jac s", "Δcost", "ratio",
                                "scipy-dflt s", "Δcost", "ratio"]))
        out.append("  scipy-fd: jac_sparsity + finite differences, x_scale='jac', tolerances 1e-15, stopped on "
                   "reaching aerotri's cost (+1e-6); scipy-jac: the same with our analytic sparse Jacobian as jac=;")
        out.append("  scipy-dflt: jac_sparsity + finite differences with scipy's defaults, stopping by itself. "
                   "Δcost = (cost − aerotri's) / aerotri's; capped = stopped by the time limit "
                   f"({results['settings']['scipy_limit_s']:g} s), cost = best reached by then")
        out.append("problem F (control points held fixed, images only): aerotri (control sigma 1e-6 m) vs pycolmap")
        rows = []
        for e in blocks:
            if "solvers" not in e:
                continue
            a = e["solvers"]["aerotri_fixed"]
            c = e["solvers"].get("pycolmap") or {}
            if c.get("available") and "error" not in c:
                for v in c.get("variants") or [c]:
                    rel = _rel(v.get("cost"), a.get("cost"))
                    ratio = a["seconds"] / v["seconds"] if v.get("seconds") else None
                    chosen = "*" if v["seconds"] == c["seconds"] and v.get("linear_solver") == c.get("linear_solver") \
                        and v.get("tolerances") == c.get("tolerances") else ""
                    solver = v.get("linear_solver", "").replace("LinearSolverType.", "")
                    solver += " (auto)" if v.get("solver_choice") == "COLMAP automatic" else " (set)"
                    rows.append([e["name"], _f(a.get("seconds")), _f(a.get("cost"), "{:.6f}"), a.get("iterations", ""),
                                 _f(v.get("seconds")) + chosen, _f(v.get("cost"), "{:.6f}"), _f(rel, "{:+.1e}"),
                                 v.get("iterations", ""), solver, v.get("tolerances", ""), _f(ratio, "{:.2f}"),
                                 _f(v.get("build_seconds"))])
            else:
                rows.append([e["name"], _f(a.get("seconds")), _f(a.get("cost"), "{:.6f}"), a.get("iterations", ""),
                             "n/a", "n/a", "", "", "", "", "", ""])
        out.append(table(rows, ["workload", "aerotri s", "aerotri cost", "its", "pycolmap s", "pycolmap cost",
                                "Δcost", "its", "Ceres solver", "tol", "aerotri/pycolmap", "build s"]))
        out.append("  pycolmap s = create_default_bundle_adjuster + solve (Ceres, its threads); build s = making the "
                   "Reconstruction in Python (not counted); * = the run compared in the goals (fastest at the "
                   "same cost); "
                   "tol colmap = COLMAP's own tolerances, tight = 1e-12")
        out.append("")
    with_cli = [e for e in blocks if e.get("cli")]
    if with_cli:
        out.append("End to end: `python -m aerotri_core run PROJECT --out DIR --method bundle` in a fresh process "
                   "(seconds, best of the repeats; report share = (with − without) / with; rss = the child's peak); "
                   "scipy least_squares started from the truth, scipy's defaults (jac_sparsity + finite "
                   "differences), stopping by itself, best of the same repeats")
        rows = []
        for e in with_cli:
            c = e["cli"]
            w, wo = c.get("with_report") or {}, c.get("without_report") or {}
            st = e.get("scipy_truth") or {}
            ratio = st["seconds"] / w["seconds"] if st.get("seconds") and w.get("seconds") else None
            ratio_cpu = st["cpu_seconds"] / w["cpu_seconds"] if st.get("cpu_seconds") and w.get("cpu_seconds") \
                else None
            rel = _rel(st.get("cost"), e.get("pipeline_cost"))
            pct = lambda v: _f(v * 100 if v is not None else None, "{:.1f} %")  # noqa: E731
            rows.append([e["name"], e["photos"], _f(w.get("seconds")), _f(wo.get("seconds")),
                         pct(c.get("report_share")), _f(w.get("cpu_seconds")), _f(wo.get("cpu_seconds")),
                         pct(c.get("report_share_cpu")),
                         _f(w.get("rss_peak_mib"), "{:.0f}"), _f(wo.get("rss_peak_mib"), "{:.0f}"),
                         _f(st.get("seconds")), _f(st.get("cpu_seconds")), _f(rel, "{:+.1e}"),
                         _f(ratio, "{:.2f}×"), _f(ratio_cpu, "{:.2f}×")])
        out.append(table(rows, ["workload", "photos", "with report s", "without s", "report", "cpu s", "cpu w/o s",
                                "report (cpu)", "rss MiB",
                                "rss w/o MiB", "scipy-truth s", "scipy cpu s", "Δcost", "scipy/aerotri",
                                "(cpu)"]))
        out.append("  Δcost = (scipy's final cost − the pipeline bundle's) / the pipeline bundle's; "
                   "scipy/aerotri = scipy's seconds over aerotri's whole command line with the report (wall; "
                   "cpu: user + system of every thread)")
        out.append("")
    orthos = [e for e in results["workloads"] if e["kind"] == "ortho" and "error" not in e]
    for e in orthos:
        from .ortho_speed import summary

        out.append("Orthophoto of one 15 µm scan against gdalwarp (bench.ortho_speed; wall s, CPU s of the "
                   "process and its threads, peak RSS)")
        out.append(summary(e))
        out.append("")
    reads = [e for e in results["workloads"] if e["kind"] == "read" and "error" not in e]
    for e in reads:
        out.append(f"Reading image points: {e['rows']} rows, {e['file_mib']:.1f} MiB file: {e['seconds']:.2f} s, "
                   f"peak RSS growth {e['peak_mib']:.0f} MiB ({e['peak_per_file']:.2f}× the file, "
                   f"{e['peak_mib_per_million_rows']:.0f} MiB per 1 M rows), tracemalloc peak "
                   f"{e['traced_peak_mib']:.0f} MiB ({e['traced_per_file']:.2f}×)")
        out.append("")
    for e in (e for e in results["workloads"] if e["kind"] == "dem" and "error" not in e):
        d = e["phases"]["dem"]
        rd = e["phases"]["render"]
        out.append(f"DEM of a 15 000 × 15 000 px model (16 µm scans, GSD {d['gsd_m']} m, {d['backend']}): "
                   f"{d['seconds']:.0f} s, peak RSS {d['peak_rss_mib']:.0f} MiB (render {rd['peak_rss_mib']:.0f} MiB, "
                   f"{rd['wall_s']:.0f} s); {d['matched_px']} of {d['rectified_px']} px matched, coverage "
                   f"{d['coverage']:.1%}, against the truth NMAD {d['nmad_m']} m, median {d['median_error_m']} m, "
                   f"{d['within_sigma']:.0%} within σ")
    m = results.get("measure")
    if m and "steps" in m:
        out.append(f"Measuring at real size: {m['scan_px'][0]} × {m['scan_px'][1]} px scans ({m['resolution_um']} µm), "
                   "one thread")
        rows = [[k, _f(v.get("wall_s"), "{:.1f}"), _f(v.get("cpu_s"), "{:.1f}"), _f(v.get("peak_mib"), "{:.0f}"),
                 str(v.get("marks", v.get("points", "")))] for k, v in m["steps"].items()]
        out.append(table(rows, ["step", "wall s", "cpu s", "peak MiB", "marks / points"]))
        out.append("")
    ch = results.get("chain")
    if ch and "stages" in ch:
        from . import chain

        out.append("The whole chain: 12 film photos at 15 µm, from the scans to the mosaic (bench.chain)")
        out.append(chain.report(ch))
        out.append("")
    goals = results.get("goals") or {}
    if goals:
        out.append("Goals")
        for g in goals.values():
            status = "met" if g["met"] else "NOT met" if g["met"] is False else "n/a"
            out.append(f"  [{status}] {g['goal']}: {g['detail']}")
    return "\n".join(out)


def goals(results: dict) -> dict:
    g = {}
    blocks_cli = [e for e in results["workloads"] if e["kind"] == "block" and (e.get("cli") or {}).get("with_report")]
    for e in blocks_cli:
        st, w = e.get("scipy_truth") or {}, e["cli"]["with_report"]
        if e["photos"] == 900 and st.get("seconds") and w.get("seconds"):
            ratio = st["seconds"] / w["seconds"]
            key = "cli_vs_scipy_truth" + ("" if e["name"] == "block30x30" else f"_{e['name']}")
            cpu = (f"; cpu {w['cpu_seconds']:.2f} s against {st['cpu_seconds']:.2f} s: "
                   f"{st['cpu_seconds'] / w['cpu_seconds']:.2f}×") if st.get("cpu_seconds") and w.get("cpu_seconds") \
                else ""
            g[key] = {"goal": f"{e['name']}: the command line end to end, report included, faster than scipy "
                              "least_squares started from the truth (aim ≥ 3×)",
                      "met": bool(ratio > 1.0),
                      "detail": f"aerotri {w['seconds']:.2f} s, scipy {st['seconds']:.2f} s: "
                                f"{ratio:.2f}×{' (≥ 3×)' if ratio >= 3 else ''}{cpu}"}
    shares = [(e["name"], e["cli"].get("report_share"), e["cli"].get("report_share_cpu")) for e in blocks_cli
              if e["cli"].get("report_share") is not None]
    if shares:
        worst = max(shares, key=lambda x: x[1])
        g["report_share"] = {"goal": "the report under 15 % of the command line's time", "met": worst[1] < 0.15,
                             "detail": ", ".join(f"{n} {v * 100:.1f} % (cpu "
                                                 f"{_f(None if c is None else c * 100, '{:.1f}')} %)"
                                                 for n, v, c in shares)}
    for e in blocks_cli:
        if e["photos"] >= 10000:
            pk = max(e["cli"]["with_report"].get("rss_peak_mib") or 0, e.get("rss_peak_mib") or 0)
            g["memory_10000"] = {"goal": f"{e['name']}: solved end to end with peak memory < 8 GiB",
                                 "met": pk < 8192, "detail": f"peak RSS {pk:.0f} MiB (command line with the report)"}
    for e in results["workloads"]:
        if e["kind"] == "read" and "error" not in e:
            g["read_memory"] = {"goal": f"{e['rows']} image rows read within 4× the file size",
                                "met": e["peak_per_file"] <= 4.0,
                                "detail": f"{e['peak_mib']:.0f} MiB for a {e['file_mib']:.0f} MiB file "
                                          f"({e['peak_per_file']:.2f}×; tracemalloc {e['traced_per_file']:.2f}×)"}
    for e in results["workloads"]:
        if e["kind"] == "ortho" and "error" not in e and e["best"].get("aerotri") and e["best"].get("gdalwarp_1"):
            a, gw = e["best"]["aerotri"], e["best"]["gdalwarp_1"]
            ratio = a["wall_s"] / gw["wall_s"]
            err = e["interpolation"]["max_error_px"]
            p90 = e["accuracy"]["aerotri"]["shift_p90_gsd"]
            g["ortho_vs_gdalwarp"] = {
                "goal": "orthophoto of one 15 000² px scan within 1.5 × gdalwarp's time (same grid, bilinear, the same "
                        "creation options, overviews), interpolation ≤ 0.02 px, tile shifts p90 ≤ 0.5 GSD",
                "met": bool(ratio <= 1.5 and err is not None and err <= 0.02 and p90 is not None and p90 <= 0.5),
                "detail": f"aerotri {a['wall_s']:.1f} s, gdalwarp (1 thread) {gw['wall_s']:.1f} s: {ratio:.2f} ×; "
                          f"interpolation {err:.4f} px; p90 {p90} GSD"}
        if e["kind"] == "dem" and "error" not in e:
            d = e["phases"]["dem"]
            g["dem_memory"] = {"goal": "the DEM of a 15 000 × 15 000 px model at twice the scan's ground pixel with "
                                       "peak memory ≤ 2 GiB", "met": d["peak_rss_mib"] <= 2048,
                               "detail": f"peak RSS {d['peak_rss_mib']:.0f} MiB, {d['seconds']:.0f} s"}
    for name, goal in ((results.get("measure") or {}).get("goals") or {}).items():
        per = goal.get("cpu_s_per_scan", goal.get("cpu_s_per_model", goal.get("peak_mib")))
        g[f"measure_{name}"] = {"goal": f"measuring, {name}: {goal['goal']}", "met": goal["met"],
                                "detail": f"{per}"}
    for name, goal in ((results.get("chain") or {}).get("goals") or {}).items():
        detail = (f"100 photos extrapolated: wall {goal['wall_s'] / 60:.1f} min, cpu {goal['cpu_s'] / 60:.1f} min"
                  if name == "hour" else f"peak {goal['peak_mib']:.0f} MiB")
        g[f"chain_{name}"] = {"goal": f"the whole chain: {goal['goal']}", "met": goal["met"], "detail": detail}
    fit = results.get("strip_linearity")
    if fit:
        g["strip_linear"] = {"goal": "strip pipeline time linear in the number of photos", "met": fit["linear"],
                             "detail": "time per photo "
                                       f"{', '.join(f'{x * 1000:.2f}' for x in fit['seconds_per_photo'])}"
                                       f" ms; largest/smallest {fit['per_photo_ratio_largest_to_smallest']:.2f}"}
    blocks = [e for e in results["workloads"] if e["kind"] == "block" and "solvers" in e]
    if blocks:
        e = max(blocks, key=lambda x: x["photos"])
        g.update(_solver_goals(e))
    return g


def _solver_goals(e: dict) -> dict:
    """The goals of the solver comparison on the largest compared block."""
    g = {}
    a, s = e["solvers"]["aerotri"], e["solvers"].get("scipy")
    if s and "error" not in s and a.get("seconds"):
        ratio = s["seconds"] / a["seconds"]
        reached = s.get("stopped_by") == "target"
        met = True if ratio >= 10 else (False if reached else None)  # capped: the true ratio is larger
        why = ("scipy reached the same cost" if reached else
               f"scipy capped at {s['seconds']:.0f} s with cost {_f(_rel(s['cost'], a['cost']), '{:+.1e}')} "
               "relative "
               "above aerotri's: the true ratio is larger")
        g["scipy_10x"] = {"goal": f"{e['name']}: the same final cost ≥ 10× faster than scipy least_squares",
                          "met": met, "detail": f"{ratio:.0f}× ({why})"}
    af, c = e["solvers"]["aerotri_fixed"], e["solvers"].get("pycolmap") or {}
    if c.get("available") and "error" not in c and c.get("seconds"):
        r = af["seconds"] / c["seconds"]
        same = abs(_rel(c["cost"], af["cost"])) <= REL
        g["pycolmap_2x"] = {"goal": f"{e['name']}: within 2× of pycolmap", "met": bool(r <= 2.0 and same),
                            "detail": f"aerotri {af['seconds']:.2f} s, pycolmap {c['seconds']:.2f} s: "
                                      f"aerotri takes {r:.2f}× pycolmap's time; costs "
                                      f"{'agree' if same else 'DIFFER'} "
                                      f"({_f(_rel(c['cost'], af['cost']), '{:+.1e}')})"}
    else:
        g["pycolmap_2x"] = {"goal": f"{e['name']}: within 2× of pycolmap", "met": None,
                            "detail": "pycolmap not available"}
    pk = max(e.get("peak_mib") or 0, a.get("peak_mib") or 0, e.get("traced_peak_mib") or 0)
    g["memory"] = {"goal": f"{e['name']}: peak memory < 2 GiB", "met": pk < 2048,
                   "detail": f"pipeline with the bundle: ru_maxrss growth {e.get('peak_mib')} MiB, "
                             "tracemalloc peak "
                             f"{e.get('traced_peak_mib')} MiB, whole process {e.get('rss_peak_mib')} MiB; "
                             f"adjust alone {a.get('peak_mib')} / {a.get('traced_peak_mib')} MiB"}
    return g


def _commit() -> str | None:
    """The repository's HEAD (and whether aerotri_core has uncommitted changes) the numbers belong to."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "aerotri_core"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return (head + (" (aerotri_core modified)" if dirty else "")) or None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.run", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    ap.add_argument("--big", action="store_true", help="also the 100 × 100 block (10 000 photos; many minutes)")
    ap.add_argument("--no-read", action="store_true", help="leave out the reading benchmark (2 M image rows)")
    ap.add_argument("--no-ortho", action="store_true",
                    help="leave out the orthophoto of a 15 µm scan against gdalwarp (bench.ortho_speed)")
    ap.add_argument("--ortho-source", metavar="DIR",
                    help="a rendered 15 µm block for bench.ortho_speed (default: /tmp/w/b15, else rendered)")
    ap.add_argument("--only", action="append", default=[], metavar="NAME",
                    help="workload(s) to run: strip250 … block40x40, or strip / block, or stripN / blockAxB, "
                         "or read, or ortho, or dem, or measure (the measuring on 15 000² px scans), or chain (the "
                         "whole chain at 15 µm; repeatable, comma-separated)")
    ap.add_argument("--dem", action="store_true", help="also the DEM of a 15 000 × 15 000 px model (bench.dem_memory; "
                                                       "about half an hour, 3 GB of scratch disk)")
    ap.add_argument("--chain", action=argparse.BooleanOptionalAction, default=False,
                    help="also the whole chain on 12 film photos at 15 µm: render, fiducials, ties, solve, "
                         "orthophotos and mosaic (bench.chain; one to two hours, ~4 GB of scratch disk; "
                         "default: not run)")
    ap.add_argument("--skip", default="", help=f"comma-separated solvers to leave out: {', '.join(SOLVERS)}")
    ap.add_argument("--repeat", type=int, default=None, help="runs of the fast solvers and the pipeline; the best "
                                                                  "is reported (default 3, quick 1)")
    ap.add_argument("--scipy-limit-s", type=float, default=None, help="time limit of each scipy run "
                                                                          "(default 300 s, quick 20 s)")
    ap.add_argument("--out", default=str(ROOT / "bench" / "results.json"), help="results file")
    ap.add_argument("--keep", metavar="DIR", help="keep the simulated projects in DIR")
    ap.add_argument("--no-install", action="store_true", help="do not pip-install requirements-bench.txt")
    ap.add_argument("--openblas-coretype", metavar="NAME",
                    help="set OPENBLAS_CORETYPE for the workers (e.g. SkylakeX; see docs/benchmark.md)")
    args = ap.parse_args(argv)
    args.skip = {s.strip() for s in args.skip.split(",") if s.strip()}
    bad = args.skip - set(SOLVERS)
    if bad:
        ap.error(f"--skip: unknown {', '.join(sorted(bad))}")
    args.repeat = args.repeat or (1 if args.quick else 3)
    args.scipy_limit_s = args.scipy_limit_s or (20.0 if args.quick else 300.0)
    only = [n for item in args.only for n in item.split(",") if n]
    want_dem = args.dem or "dem" in only
    want_measure = "measure" in only  # the measuring at real size (bench.measure_speed): only when asked
    want_chain = args.chain or "chain" in only  # the whole chain at 15 µm (bench.chain): only when asked
    want_read = not args.no_read and (not only or "read" in only)
    want_ortho = not args.no_ortho and ("ortho" in only or (not only and not args.quick))
    named = [n for n in only if n not in ("dem", "measure", "read", "ortho", "chain")]
    todo = select(args.quick, named, big=args.big) if (named or not only) else []
    if args.openblas_coretype:  # before anything loads numpy (pycolmap does), for the description too
        os.environ["OPENBLAS_CORETYPE"] = args.openblas_coretype
    colmap = None if "pycolmap" in args.skip else ensure_requirements(not args.no_install)
    env = dict(os.environ)
    env.setdefault("PROJ_DATA", "/usr/share/proj")
    env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    desc = machine.describe()
    results = {"machine": desc, "load_average_start": desc["load_average"], "command": " ".join(sys.argv),
               "commit": _commit(),
               "settings": {"quick": args.quick, "repeat": args.repeat, "scipy_limit_s": args.scipy_limit_s,
                            "same_cost_rel": REL, "skip": sorted(args.skip),
                            "openblas_coretype": args.openblas_coretype,
                            "peak_method": "resource.getrusage(RUSAGE_SELF).ru_maxrss growth in a fresh worker "
                                           "process, from after imports and input loading to the end of the work"},
               "workloads": []}
    work = Path(tempfile.mkdtemp(prefix="aerotri-bench-"))
    data = Path(args.keep) if args.keep else work / "data"
    data.mkdir(parents=True, exist_ok=True)
    run = Runner(work, env)
    log(f"bench: {len(todo)} workload(s): {', '.join(w.name for w in todo)}; load average {desc['load_average']}")
    t_all = time.perf_counter()
    try:
        for w in todo:
            log(f"bench: {w.name}")
            entry = run_strip(w, run, args, data) if w.kind == "strip" else run_block(w, run, args, data, colmap)
            results["workloads"].append(entry)
        if want_read:
            results["workloads"].append(run_read(run, READ_ROWS["quick" if args.quick else "full"], data))
        if want_ortho:
            results["workloads"].append(run_ortho(args, work, env))
        if want_dem:
            results["workloads"].append(run_dem(work / "dem"))
        if want_measure:
            results["measure"] = run_measure(env, data if args.keep else Path(tempfile.gettempdir()))
        if want_chain:
            results["chain"] = run_chain(env, data, bool(args.keep))
    finally:
        shutil.rmtree(work / "data" if not args.keep else work / "_none", ignore_errors=True)
        shutil.rmtree(work, ignore_errors=True)
    results["total_seconds"] = time.perf_counter() - t_all
    results["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    strips = sorted((e for e in results["workloads"] if e["kind"] == "strip" and "seconds" in e),
                    key=lambda e: e["photos"])
    results["strip_linearity"] = linear_fit(strips)
    results["goals"] = goals(results)
    text = report(results)
    results["printout"] = text
    Path(args.out).write_text(json.dumps(results, indent=1, default=float) + "\n")
    print(text)
    log(f"bench: results in {args.out} ({results['total_seconds']:.0f} s)")
    return 0 if all("error" not in e for e in results["workloads"]) else 1


if __name__ == "__main__":
    raise SystemExit(main())
