"""``python -m bench.observation_space [N]``: the cost of observing in the measured space.

Simulates the N × N block of the benchmark (default 30: 900 photos, bench's block settings),
solves it once, and times, interleaved and as the minimum of repeated runs at the solution,
one Gauss-Newton iteration's parts (normals, cost, reduction and solve) of the bundle that
observes the refined coordinates (no image model) and of the one that observes the
measurements through the forward image model (the pipeline's). Prints both and the ratio.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main(n: int = 30, reps: int = 40) -> None:
    from aerotri_core.bundle import solver
    from aerotri_core.bundle import statistics as stats
    from aerotri_core.bundle.link import problem_from, start_from
    from aerotri_core.geometry.frames import LocalFrame, project_origin
    from aerotri_core.imaging.refine import refine
    from aerotri_core.pipeline.control import local_control
    from aerotri_core.pipeline.progress import Progress
    from aerotri_core.pipeline.strip_method import strip_method
    from aerotri_core.project import read_project
    from aerotri_core.simulation.simulate import simulate

    from .workloads import Workload

    out = Path(tempfile.mkdtemp(prefix="aerotri-obs-space-"))
    w = Workload(f"block{n}x{n}", "block", n, n)
    simulate(dataclasses.replace(w.options()), out)
    project = read_project(out / "project.toml")
    refined = refine(project)
    frame = LocalFrame(project.crs, project_origin(project.control.enh))
    control = local_control(project, frame, None)
    _, ground, _, _, _ = strip_method(project, refined, frame, control, Progress(None, None))
    prob, _ = problem_from(project, refined, control, frame)
    res = solver.adjust(prob, start_from(prob, ground, project))
    state = solver._State(res.photo_xyz_m, res.photo_angles_rad, np.nan_to_num(res.points_m))
    models = {}
    for label, p in (("refined", dataclasses.replace(prob, image_model=None)), ("measured", prob)):
        m = solver._Model(p.checked(), state.x)
        adj = stats.photo_adjacency(p.n_photos, p.obs_photo, p.obs_point, p.n_points)
        m.order, m.bandwidth = stats.photo_order(adj, state.c[:, :2])
        models[label] = m
    times = {lab: {"normals": [], "cost": [], "reduce+solve": []} for lab in models}
    for _ in range(reps):
        for label, m in models.items():
            t0 = time.perf_counter()
            lin = m.normals(state)
            t1 = time.perf_counter()
            m.cost(state)
            t2 = time.perf_counter()
            red = m.reduce(lin, 0.0, 1)
            solver._solve_reduced(m, red, lin, 1e12, False, 1)
            t3 = time.perf_counter()
            for k, v in zip(("normals", "cost", "reduce+solve"), (t1 - t0, t2 - t1, t3 - t2)):
                times[label][k].append(v)
    print(f"{prob.n_photos} photos, {len(prob.obs_photo)} image observations; min of {reps} interleaved runs")
    best = {lab: {k: min(v) for k, v in d.items()} for lab, d in times.items()}
    for lab, d in best.items():
        print(f"  {lab:8s} " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in d.items()))
    a, b = (sum(best[k].values()) for k in ("refined", "measured"))
    print(f"  one iteration: refined {a * 1e3:.1f} ms, measured {b * 1e3:.1f} ms ({100 * (b / a - 1):+.1f} %)")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
