"""``python -m bench.factorisations PROJECT [--superlu]``: the reduced camera system of a block,
factored every way ``bundle.solver`` can (docs/benchmark.md, *Which factorisation is used when*).

S is the pipeline's first reduced camera system (``bench.problem.prepare``: the pipeline's own
start values); each factorisation solves S x = r once; wall and CPU seconds, and the largest
difference of x from the band's, relative.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu


def main(argv: list[str] | None = None) -> int:
    from aerotri_core.bundle import solver
    from aerotri_core.bundle import statistics as stats

    from . import problem

    ap = argparse.ArgumentParser(prog="python -m bench.factorisations", description=__doc__.split("\n\n")[0])
    ap.add_argument("project")
    ap.add_argument("--superlu", action="store_true", help="also SuperLU (slow on big blocks)")
    args = ap.parse_args(argv)
    prob, start, _ = problem.prepare(args.project)
    prob = prob.checked()
    model = solver._Model(prob, start.points_m)
    adj = stats.photo_adjacency(prob.n_photos, prob.obs_photo, prob.obs_point, prob.n_points)
    model.order, model.bandwidth = stats.photo_order(adj, start.photo_xyz_m[:, :2])
    state = solver._State(start.photo_xyz_m.copy(), start.photo_angles_rad.copy(),
                          np.where(np.isfinite(start.points_m), start.points_m, 0.0))
    red = model.reduce(model.normals(state), 0.0, 0)
    s, rhs = red.s, red.rhs
    n, b = s.shape[0], 6 * model.bandwidth + 5
    print(f"n = {n}, bandwidth {model.bandwidth} photos, b = {b}, n·b² = {n * b * b:.2e}, nnz {s.nnz}; "
          f"factorisation_kind: {solver.factorisation_kind(n, model.bandwidth)}")
    d = 1.0 / np.sqrt(s.diagonal())
    ss = (sp.diags(d) @ s @ sp.diags(d)).tocsc()
    runs = {"band": lambda: stats.BandedCholesky(s, model.order, model.bandwidth).solve(rhs)}
    try:
        from sksparse.cholmod import cholesky

        for mode in ("supernodal", "simplicial"):
            runs[f"cholmod {mode}"] = lambda mode=mode: d * cholesky(ss, mode=mode)(d * rhs)
    except ImportError:
        print("scikit-sparse is not installed: no CHOLMOD")
    if args.superlu:
        runs["superlu"] = lambda: d * splu(ss, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                           options={"SymmetricMode": True}).solve(d * rhs)
    ref = None
    for name, fn in runs.items():
        t0, c0 = time.perf_counter(), time.process_time()
        x = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        ref = x if ref is None else ref
        diff = float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))
        print(f"{name:20s} wall {wall:7.2f} s  cpu {cpu:7.2f} s  max |x − x_band| / max |x_band| {diff:.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
