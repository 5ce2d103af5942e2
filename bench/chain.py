"""``python -m bench.chain [--dir DIR] [--stages …] [--keep] [--out FILE]``: the whole chain at real
size (issue 26 item 4): a block of 12 film photos (2 strips of 6, 8 fiducial marks, 60 m relief)
scanned at 15 µm (16 000² px, 256 Mpx a scan), from the scans to the mosaic, as a user runs it.
``--photos N`` (per strip) and ``--strips`` make the block smaller or larger, ``--scan-resolution-um``
coarser for a smoke run; ``--stages ortho --previous FILE`` re-runs one stage on a kept render
(``--keep``) and keeps the other stages' figures; ``--ortho-timeout-s`` stops the orthophotos on a
machine too busy to finish them (the photos finished are extrapolated, stated as a lower bound).
Not a test; ``python -m bench.run --chain`` runs it too and keeps its figures in
``bench/results.json`` (one to two hours on this machine: not part of the default run).

Stages, each the user's command line in a child process of its own (``python -m aerotri_core …``):

* ``render`` — the simulation and its scans (``simulate_rendered``; not a user stage: the
  archive). The simulated image points of the tie points are then dropped: the image table keeps
  only the control and check points (what a user measures by hand or with ``measure control``);
  the fiducial table is the renderer's until ``measure fiducials`` overwrites it.
* ``fiducials`` — ``measure fiducials PROJECT`` (defaults: the template learned from the scans);
* ``ties`` — ``measure ties PROJECT`` (defaults: 6 per model, SIFT where OpenCV imports);
* ``solve`` — ``run PROJECT --out run --method bundle``;
* ``ortho`` — ``ortho PROJECT --solution run --out ortho --dem dem.tif --mosaic`` (one orthophoto
  per photo and the mosaic; the times of the two parts from the progress lines on stderr).

For each stage: wall time, CPU time (user + system of the child and its threads) and peak
resident set, all from ``os.wait4`` on that child alone (its own ``ru_maxrss``: the peaks of two
stages never mix). Then the figures per photo (per model for the ties), the extrapolation to 100
photos (:func:`extrapolate`: the model is stated there and in docs/benchmark.md) against the goals
(≤ 1 hour, peak ≤ 4 GiB), and the accuracy at the end of the chain: fiducials against the truth,
the solve's check points and projection centres against the simulation's truth, and the mosaic's
tile shifts against the rendered truth orthophoto (``tests/core/test_ortho.tile_statistics``, the
judge of the orthophoto tests, on a sparse sample of tiles; in a child of its own, not timed as a
stage).

The truth orthophoto the scans are drawn from is rendered at the scan's ground pixel (0.15 m)
instead of the renderer's default of half of it: a quarter of the pixels (1.3 rather than 5 Gpx
for this block), which is what makes the render take minutes rather than an hour.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("render", "fiducials", "ties", "solve", "ortho")
USER_STAGES = STAGES[1:]
GOALS = {"hour_s": 3600.0, "peak_mib": 4096.0, "photos": 100}
SCAN_UM = 15.0
CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
# the block extrapolated to: 100 photos as 5 strips of 20, flown like the measured block
TARGET_STRIPS, TARGET_PER_STRIP = 5, 20

RENDER = """
from aerotri_core.simulation.render import RenderOptions, simulate_rendered
from aerotri_core.simulation.simulate import SimOptions
simulate_rendered(SimOptions(n_photos={per_strip}, n_strips={strips}, noise_um=2.0, relief_m=60.0, seed=26),
                  RenderOptions(scan_resolution_um={res}, scan_orientations=("0", "90m"),
                                ortho_gsd_m={gsd}), {out!r})
"""


def log(msg: str) -> None:
    print(f"chain: {msg}", file=sys.stderr, flush=True)


def child(cmd: list[str], cwd: Path, env: dict, stamp_lines: bool = False, timeout_s: float | None = None) -> dict:
    """Run ``cmd``; its wall and CPU seconds and peak RSS from ``os.wait4`` (this child alone), its
    stdout, the tail of its stderr and, with ``stamp_lines``, each stderr line with its time. After
    ``timeout_s`` the child is terminated (``timed_out``; its figures are those up to then)."""
    t0 = time.perf_counter()
    err_lines: list[tuple[float, str]] = []
    with open(cwd / ".chain_stdout", "w+", encoding="utf-8") as out_f:
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=out_f, stderr=subprocess.PIPE, text=True)

        def pump() -> None:
            assert proc.stderr is not None
            for line in proc.stderr:
                err_lines.append((time.perf_counter() - t0, line.rstrip("\n")))

        reader = threading.Thread(target=pump, daemon=True)
        reader.start()
        timer = threading.Timer(timeout_s, proc.terminate) if timeout_s else None
        if timer is not None:
            timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        timed_out = timer is not None and timer.finished.is_set()  # set before cancel(): it fired
        if timer is not None:
            timer.cancel()
        wall = time.perf_counter() - t0
        proc.returncode = os.waitstatus_to_exitcode(status)
        timed_out = timed_out or (timeout_s is not None and proc.returncode in (-15, 143))  # by hand too
        reader.join()
        out_f.seek(0)
        stdout = out_f.read()
    (cwd / ".chain_stdout").unlink(missing_ok=True)
    res = {"command": " ".join(cmd[2:] if cmd[:2] == [sys.executable, "-m"] else cmd), "exit_code": proc.returncode,
           "wall_s": round(wall, 2), "cpu_s": round(usage.ru_utime + usage.ru_stime, 2),
           "user_s": round(usage.ru_utime, 2), "system_s": round(usage.ru_stime, 2),
           "peak_mib": round(usage.ru_maxrss / 1024.0, 1), "stdout": stdout.strip().splitlines()[-8:],
           "stderr_tail": [ln for _, ln in err_lines if not ln.startswith("[")][-12:], "timed_out": timed_out}
    if stamp_lines:
        res["stderr_stamped"] = err_lines
    return res


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def keep_control_rows(work: Path) -> dict:
    """Drop the simulated tie points from the image table: only the control and check points stay."""
    control = {r["point"] for r in _rows(work / "control.csv")}
    rows = _rows(work / "image_points.csv")
    kept = [r for r in rows if r["point"] in control]
    with open(work / "image_points.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, ["photo", "point", "x", "y"])
        w.writeheader()
        w.writerows(kept)
    return {"image_rows_simulated": len(rows), "image_rows_kept": len(kept), "control_points": len(control)}


def ortho_split(stamped: list[tuple[float, str]], wall_s: float) -> dict:
    """The ortho stage's time split from its progress lines: start-up (until the first photo), the
    photos' orthophotos (each from its first line to the next photo's), and the mosaic (mosaic,
    seamlines, gains and the rest until the exit). A stage stopped before the mosaic gives the
    photos finished (``photo_s``) and no ``mosaic_s``."""
    starts: list[tuple[float, str]] = []
    for t, ln in stamped:
        if "orthophoto of" in ln:
            photo = ln.rsplit(" ", 1)[-1]
            if not starts or starts[-1][1] != photo:
                starts.append((t, photo))
    first_mosaic = next((t for t, ln in stamped if ln.endswith("] mosaic") or ln.endswith("] gains")
                         or ln.endswith("] seamlines")), None)
    if not starts or (first_mosaic is not None and first_mosaic < starts[0][0]):
        return {}
    ends = [t for t, _ in starts[1:]] + ([first_mosaic] if first_mosaic is not None else [])
    out = {"startup_s": round(starts[0][0], 2), "photo_s": [round(e - t, 2) for (t, _), e in zip(starts, ends)]}
    if first_mosaic is None:
        return out
    out.update(photos_s=round(first_mosaic - starts[0][0], 2), mosaic_s=round(wall_s - first_mosaic, 2),
               photos=len(starts))
    return out


def block_area_m2(strips: int, per_strip: int, footprint_m: float, overlap: float, sidelap: float) -> float:
    """Ground covered by a block of ``strips`` × ``per_strip`` square footprints (the mosaic's extent)."""
    along = footprint_m * (1 + (per_strip - 1) * (1 - overlap))
    across = footprint_m * (1 + (strips - 1) * (1 - sidelap))
    return along * across


def extrapolate(stages: dict, photos: int, models: int, cross_models: int, strips: int, per_strip: int,
                footprint_m: float, overlap: float, sidelap: float, key: str = "wall_s") -> dict:
    """The chain's time at 100 photos (5 strips of 20, flown like the measured block), from the
    measured stages (``key``: wall_s or cpu_s):

    * fiducials — linear in the photos (every scan measured alone);
    * ties — linear in the models: within the strips (photos − strips), and across them in
      proportion to the measured cross-strip pairs per photo of a strip pair;
    * solve — linear in the photos (the measured 12-photo solve scaled; a 100-photo bundle takes
      under a second in the other benchmarks, so this bounds it from above);
    * ortho — the per-photo orthophotos (and the start-up) linear in the photos, the mosaic by
      ground area; without the split of the progress lines the whole stage linear in the photos.
    """
    n100 = TARGET_STRIPS * TARGET_PER_STRIP
    cross_per_photo_pair = cross_models / ((strips - 1) * per_strip) if strips > 1 else 0.0
    models100 = (n100 - TARGET_STRIPS) + cross_per_photo_pair * (TARGET_STRIPS - 1) * TARGET_PER_STRIP
    area_ratio = (block_area_m2(TARGET_STRIPS, TARGET_PER_STRIP, footprint_m, overlap, sidelap)
                  / block_area_m2(strips, per_strip, footprint_m, overlap, sidelap))
    k = n100 / photos
    out: dict = {"photos": n100, "layout": f"{TARGET_STRIPS} strips × {TARGET_PER_STRIP}",
                 "models": round(models100, 1), "area_ratio": round(area_ratio, 3), "stages": {}}
    st = out["stages"]
    st["fiducials"] = stages["fiducials"][key] * k
    st["ties"] = stages["ties"][key] / models * models100
    st["solve"] = stages["solve"][key] * k
    split = stages["ortho"].get("split") or {}
    partial = bool(stages["ortho"].get("timed_out"))
    if "mosaic_s" not in split and not partial:
        split = {}
    if partial:  # stopped before its end: the photos finished, linear in the photos; no mosaic
        per_photo = sum(split.get("photo_s") or [math.nan]) / max(len(split.get("photo_s") or []), 1)
        st["ortho"] = (split.get("startup_s", 0.0) + per_photo * n100) if key == "wall_s" else \
            stages["ortho"][key] / stages["ortho"]["wall_s"] * per_photo * n100
        out["ortho_model"] = (f"stopped after {len(split.get('photo_s') or [])} orthophotos: those linear in the "
                              "photos, the mosaic NOT included (a lower bound)")
        out["lower_bound"] = True
    elif key == "wall_s" and split:
        st["ortho"] = (split["startup_s"] + split["photos_s"]) * k + split["mosaic_s"] * area_ratio
        out["ortho_model"] = "orthophotos linear in the photos, the mosaic by area"
    else:
        share = (split["mosaic_s"] / stages["ortho"]["wall_s"]) if split and stages["ortho"]["wall_s"] else 0.0
        st["ortho"] = stages["ortho"][key] * ((1 - share) * k + share * area_ratio)
        out["ortho_model"] = ("CPU split as the wall time: orthophotos linear in the photos, the mosaic by area"
                              if split else "the whole stage linear in the photos")
    out["stages"] = {s: round(v, 1) for s, v in st.items()}
    out["total_s"] = round(sum(st.values()), 1)
    return out


def accuracy_solve(work: Path) -> dict:
    """Check points (report.json) and projection centres (photos.csv) against the simulation's truth."""
    rep = json.loads((work / "run" / "report.json").read_text(encoding="utf-8"))
    chk = {k: round(v, 4) for k, v in (rep.get("check_points") or {}).items() if isinstance(v, (int, float))}
    truth = {r["photo"]: r for r in _rows(work / "truth_photos.csv")}
    d = []
    for r in _rows(work / "run" / "photos.csv"):
        t = truth.get(r["photo"])
        if t is not None:
            d.append([float(r[c]) - float(t[c]) for c in ("E", "N", "H")])
    rm = lambda i: round(math.sqrt(sum(x[i] ** 2 for x in d) / len(d)), 4) if d else None  # noqa: E731
    return {"check_points": chk, "centres_rmse_m": {"E": rm(0), "N": rm(1), "H": rm(2)}, "centres": len(d)}


def accuracy_fiducials(work: Path) -> dict:
    truth = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in _rows(work / "truth_fiducials_px.csv")}
    errs = []
    for r in _rows(work / "fiducials.csv"):
        t = truth.get((r["photo"], r["mark"]))
        if t is not None and r.get("x") not in (None, ""):
            errs.append(math.hypot(float(r["x"]) - t[0], float(r["y"]) - t[1]))
    errs.sort()
    return {"marks": len(errs), "of": len(truth), "median_px": round(errs[len(errs) // 2], 4) if errs else None,
            "max_px": round(errs[-1], 4) if errs else None}


JUDGE = """
import json, sys
import numpy as np
sys.path.insert(0, {tests!r})
from pathlib import Path
from test_ortho import strip_interior, tile_statistics
work = Path({work!r})
inner = strip_interior(work, {footprint!r})
cell = {cell!r}
def sample(e, n):  # one 48-px tile in every cell × cell m of the interior: a sparse, even sample
    return inner(e, n) & (np.floor(e / cell) % {every} == 0) & (np.floor(n / cell) % {every} == 0)
s, c, cov = tile_statistics(work / "ortho" / "mosaic.tif", work / "truth_ortho.tif", sample)
print(json.dumps({{"tiles": int(len(s)), "shift_p50_gsd": round(float(np.median(s)), 4) if len(s) else None,
                  "shift_p90_gsd": round(float(np.percentile(s, 90)), 4) if len(s) else None,
                  "corr_median": round(float(np.median(c)), 4) if len(c) else None,
                  "corr_min": round(float(c.min()), 4) if len(c) else None, "coverage": round(float(cov), 4)}}))
"""


def accuracy_mosaic(work: Path, env: dict, footprint_m: float, gsd_m: float) -> dict:
    """The judge of tests/core/test_ortho.py on one cell in 4 × 4 of the interior (a cell: 5 × 5 tiles)."""
    code = JUDGE.format(tests=str(ROOT / "tests" / "core"), work=str(work), footprint=footprint_m,
                        cell=5 * 48 * gsd_m, every=4)
    r = child([sys.executable, "-c", code], ROOT, env)
    if r["exit_code"] != 0 or not r["stdout"]:
        return {"error": r["stderr_tail"]}
    out = json.loads(r["stdout"][-1])
    out["judge_wall_s"] = r["wall_s"]
    return out


def block_geometry(work: Path) -> dict:
    """Photos, strips and footprint of the rendered block (from its project and truth)."""
    import tomllib

    proj = tomllib.loads((work / "project.toml").read_text(encoding="utf-8"))
    strips = proj.get("strips") or []
    photos = sum(len(s["photos"]) for s in strips)
    scale = (strips[0]["flying_height_m"] - strips[0]["ground_height_m"]) / (proj["camera"]["focal_length_mm"] / 1e3)
    return {"photos": photos, "strips": len(strips), "per_strip": photos // max(len(strips), 1),
            "footprint_m": round(0.23 * scale, 1), "overlap": 0.60, "sidelap": 0.25}


def run_chain(work: Path, stages: list[str], keep: bool, previous: dict | None = None,
              scan_um: float = SCAN_UM, strips: int = 2, per_strip: int = 6,
              ortho_timeout_s: float | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), PROJ_DATA=os.environ.get("PROJ_DATA", "/usr/share/proj"),
               PYTHONDONTWRITEBYTECODE="1")
    py = [sys.executable, "-m", "aerotri_core"]
    figures: dict = dict(previous or {})
    figures.setdefault("stages", {})
    figures["load_average_start"] = [round(x, 2) for x in os.getloadavg()]
    figures["uptime"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    proj = work / "project.toml"
    for stage in stages:
        log(f"{stage} … (load {os.getloadavg()[0]:.2f})")
        if stage == "render":
            if proj.is_file() and (work / "scans").is_dir() and (work / "render_done").is_file():
                log(f"render: kept from an earlier run in {work}")
                continue
            shutil.rmtree(work, ignore_errors=True)
            work.mkdir(parents=True)
            gsd = scan_um * 1e-3 * 10.0  # the scan's ground pixel at 1:10 000, m
            r = child([sys.executable, "-c", RENDER.format(res=scan_um, gsd=gsd, out=str(work), strips=strips,
                                                              per_strip=per_strip)], ROOT, env)
            if r["exit_code"] == 0:
                r.update(keep_control_rows(work))
                (work / "render_done").write_text("", encoding="utf-8")
        elif stage == "fiducials":
            r = child(py + ["measure", "fiducials", str(proj)], work, env)
        elif stage == "ties":
            r = child(py + ["measure", "ties", str(proj)], work, env)
        elif stage == "solve":
            r = child(py + ["run", str(proj), "--out", str(work / "run"), "--method", "bundle"], work, env)
        else:
            shutil.rmtree(work / "ortho", ignore_errors=True)
            r = child(py + ["ortho", str(proj), "--solution", str(work / "run"), "--out", str(work / "ortho"),
                            "--dem", str(work / "dem.tif"), "--mosaic"], work, env, stamp_lines=True,
                      timeout_s=ortho_timeout_s)
            stamped = r.pop("stderr_stamped")
            r["stderr_tail"] = [ln for _, ln in stamped if not ln.startswith("[")][-6:]
            r["split"] = ortho_split(stamped, r["wall_s"])
            if (work / "ortho" / "ortho.json").is_file():
                oj = json.loads((work / "ortho" / "ortho.json").read_text(encoding="utf-8"))
                r["mosaic_grid"] = oj.get("grid")
                r["gsd_m"] = oj.get("gsd_m")
        r["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
        figures["stages"][stage] = r
        (work / "chain_figures.json").write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
        log(f"{stage}: wall {r['wall_s']} s, cpu {r['cpu_s']} s, peak {r['peak_mib']} MiB, exit {r['exit_code']}")
        if r["exit_code"] != 0 and not r.get("timed_out"):
            log(f"{stage} failed:\n  " + "\n  ".join(r["stderr_tail"]))
            figures["error"] = f"{stage}: exit {r['exit_code']}"
            return figures
    figures["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    try:
        summarise(work, figures, env)
    except Exception as exc:  # the stages' figures are kept; the summary can be re-made (--stages "")
        figures["error"] = f"summary: {exc!r}"
        log(figures["error"])
        keep = True
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    return figures


def summarise(work: Path, figures: dict, env: dict) -> None:
    st = figures["stages"]
    if not all(s in st for s in USER_STAGES):
        return
    geo = block_geometry(work)
    figures["block"] = geo
    from aerotri_core.raster import open_raster

    with open_raster(work / "scans" / "1001.tif") as r:
        figures["scan_px"] = [r.width, r.height]
    ties_out = " ".join(st["ties"]["stdout"] + st["ties"]["stderr_tail"])
    models, cross = tie_models(work, geo, ties_out)
    figures["models"] = {"all": models, "across_strips": cross, "summary": ties_out[-400:]}
    per = {}
    for s in USER_STAGES:
        n = models if s == "ties" else geo["photos"]
        per[s] = {"per": "model" if s == "ties" else "photo", "wall_s": round(st[s]["wall_s"] / n, 2),
                  "cpu_s": round(st[s]["cpu_s"] / n, 2)}
    figures["per_unit"] = per
    args = (geo["photos"], models, cross, geo["strips"], geo["per_strip"], geo["footprint_m"], geo["overlap"],
            geo["sidelap"])
    figures["extrapolation_100"] = {"wall": extrapolate(st, *args, key="wall_s"),
                                    "cpu": extrapolate(st, *args, key="cpu_s")}
    total12 = {k: round(sum(st[s][k] for s in USER_STAGES), 1) for k in ("wall_s", "cpu_s")}
    figures["total_12"] = total12
    peak = max(st[s]["peak_mib"] for s in USER_STAGES)
    w100, c100 = figures["extrapolation_100"]["wall"]["total_s"], figures["extrapolation_100"]["cpu"]["total_s"]
    figures["goals"] = {
        "hour": {"goal": "100 photos from the scans to the mosaic in ≤ 1 hour", "wall_s": w100, "cpu_s": c100,
                 "met": w100 <= GOALS["hour_s"], "met_cpu": c100 <= GOALS["hour_s"],
                 "lower_bound": bool(figures["extrapolation_100"]["wall"].get("lower_bound"))},
        "memory": {"goal": "peak memory ≤ 4 GiB", "peak_mib": peak, "met": peak <= GOALS["peak_mib"],
                   "note": "the stages read by windows and process in blocks: the peak is taken as independent "
                           "of the number of photos"}}
    acc: dict = {"fiducials": accuracy_fiducials(work), "solve": accuracy_solve(work)}
    if st["ortho"].get("timed_out") or not (work / "ortho" / "mosaic.tif").is_file():
        acc["mosaic"] = {"error": "no mosaic: the ortho stage was stopped before its end"}
    else:
        log("judging the mosaic against the truth orthophoto (sparse tiles) …")
        acc["mosaic"] = accuracy_mosaic(work, env, geo["footprint_m"], float(st["ortho"].get("gsd_m") or 0.15))
    figures["accuracy"] = acc


def tie_models(work: Path, geo: dict, summary: str = "") -> tuple[int, int]:
    """The models the ties were measured in (all, across strips): within the strips the photos'
    neighbours (photos − strips), across them the pairs ``measure ties`` names in its summary
    ("across strips: N pairs"); without the summary, the pairs across strips sharing a tie point."""
    within = geo["photos"] - geo["strips"]
    m = re.search(r"across strips: (\d+) pairs", summary)
    if m:
        return within + int(m.group(1)), int(m.group(1))
    import tomllib

    proj = tomllib.loads((work / "project.toml").read_text(encoding="utf-8"))
    strip_of = {p: s["name"] for s in proj["strips"] for p in s["photos"]}
    control = {r["point"] for r in _rows(work / "control.csv")}
    seen: dict[str, set[str]] = {}
    for r in _rows(work / "image_points.csv"):
        if r["point"] not in control:
            seen.setdefault(r["point"], set()).add(r["photo"])
    across = {(a, b) for photos in seen.values() for a in photos for b in photos
              if a < b and strip_of[a] != strip_of[b]}
    return within + len(across), len(across)


def report(f: dict) -> str:
    """The figures as the tables of docs/benchmark.md."""
    st = f.get("stages", {})
    lines = [f"machine load: {f.get('uptime')}", f"commit: {f.get('commit')}", ""]
    if "render" in st:
        r = st["render"]
        lines.append(f"render (not a user stage): wall {r['wall_s']:.0f} s, cpu {r['cpu_s']:.0f} s, peak "
                     f"{r['peak_mib']:.0f} MiB")
    lines += ["| stage | wall s | CPU s | peak MiB | per photo (ties: per model) wall / CPU s | load at end |",
              "|---|---:|---:|---:|---:|---|"]
    per = f.get("per_unit", {})
    for s in USER_STAGES:
        if s not in st:
            continue
        r, p = st[s], per.get(s, {})
        pu = f"{p['wall_s']} / {p['cpu_s']} (per {p['per']})" if p else "—"
        lines.append(f"| {s} | {r['wall_s']:.1f} | {r['cpu_s']:.1f} | {r['peak_mib']:.0f} | {pu} | "
                     f"{' '.join(str(x) for x in r['load_average_end'])} |")
    if "total_12" in f:
        tot = f["total_12"]
        lines.append(f"| **{f['block']['photos']} photos** | {tot['wall_s']:.1f} | {tot['cpu_s']:.1f} | "
                     f"{f['goals']['memory']['peak_mib']:.0f} | | |")
    sp = (st.get("ortho") or {}).get("split")
    if sp and st["ortho"].get("timed_out"):
        lines.append(f"\northo stopped after {st['ortho']['wall_s']:.0f} s: start-up {sp['startup_s']} s, orthophotos "
                     f"finished {', '.join(f'{x:.0f}' for x in sp['photo_s'])} s wall, the mosaic not finished "
                     "(not counted)")
    elif sp:
        lines.append(f"\northo split (progress lines): start-up {sp['startup_s']} s, {sp['photos']} orthophotos "
                     f"{sp['photos_s']} s, mosaic (+ seamlines) {sp['mosaic_s']} s; mosaic grid "
                     f"{st['ortho'].get('mosaic_grid')}, GSD {st['ortho'].get('gsd_m')} m")
    ex = f.get("extrapolation_100")
    if ex:
        w, c = ex["wall"], ex["cpu"]
        lines += ["", f"extrapolation to {w['photos']} photos ({w['layout']}, {w['models']} models, mosaic area × "
                      f"{w['area_ratio']}; ortho: {w['ortho_model']})",
                  "| stage | wall s | CPU s |", "|---|---:|---:|"]
        for s in USER_STAGES:
            lines.append(f"| {s} | {w['stages'][s]:.0f} | {c['stages'][s]:.0f} |")
        lines.append(f"| **100 photos** | {w['total_s']:.0f} ({w['total_s'] / 60:.1f} min) | "
                     f"{c['total_s']:.0f} ({c['total_s'] / 60:.1f} min) |")
    g = f.get("goals")
    if g:
        h, m = g["hour"], g["memory"]
        lines += ["", f"goal ≤ 1 h for 100 photos: {'met' if h['met'] else 'NOT met'} by wall time "
                      f"({h['wall_s'] / 60:.1f} min), {'met' if h['met_cpu'] else 'NOT met'} by CPU time, as on "
                      f"one core ({h['cpu_s'] / 60:.1f} min: {h['cpu_s'] / 60 / CORES:.1f} min of the {CORES} cores)",
                  f"goal peak ≤ 4 GiB: {'met' if m['met'] else 'NOT met'} ({m['peak_mib']:.0f} MiB)"]
    a = f.get("accuracy")
    if a:
        lines += ["", f"accuracy: fiducials {json.dumps(a['fiducials'])}", f"  solve {json.dumps(a['solve'])}",
                  f"  mosaic vs truth {json.dumps(a['mosaic'])}"]
    return "\n".join(lines)


def _commit() -> str | None:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        return None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.chain", description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", default="/tmp/chain/block", help="scratch folder of the block (the render: ~3 GB)")
    ap.add_argument("--stages", default=",".join(STAGES),
                    help=f"comma-separated stages to run, of {', '.join(STAGES)} (the others' figures are taken "
                         "from --previous)")
    ap.add_argument("--previous", help="a figures file of an earlier run whose other stages are kept")
    ap.add_argument("--scan-resolution-um", type=float, default=SCAN_UM,
                    help="scan pixel on the film (default 15: the benchmark; coarser for a smoke run)")
    ap.add_argument("--strips", type=int, default=2, help="strips of the block (default 2)")
    ap.add_argument("--photos", type=int, default=6, help="photos per strip (default 6: 12 photos)")
    ap.add_argument("--ortho-timeout-s", type=float, help="stop the ortho stage after so many seconds (the photos "
                                                            "finished are extrapolated, the mosaic is not)")
    ap.add_argument("--keep", action="store_true", help="keep DIR (the render) for a later run")
    ap.add_argument("--out", help="write the figures (JSON) here too")
    args = ap.parse_args(argv)
    stages = [s for s in args.stages.split(",") if s]
    bad = set(stages) - set(STAGES)
    if bad:
        ap.error(f"--stages: unknown {', '.join(sorted(bad))}")
    previous = json.loads(Path(args.previous).read_text(encoding="utf-8")) if args.previous else None
    figures = run_chain(Path(args.dir), stages, args.keep, previous, args.scan_resolution_um, args.strips,
                        args.photos, args.ortho_timeout_s)
    figures["commit"] = _commit()
    figures["command"] = "python -m bench.chain " + " ".join(argv if argv is not None else sys.argv[1:])
    text = json.dumps(figures, indent=1)
    if args.out:
        Path(args.out).write_text(text + "\n", encoding="utf-8")
    print(report(figures))
    return 1 if "error" in figures else 0


if __name__ == "__main__":
    raise SystemExit(main())
