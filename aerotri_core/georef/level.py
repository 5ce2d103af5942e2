"""The first solution, before there is any control: approximate centres, levelled by the
bundle's level prior and scaled on the DEM.

A block of photos whose only georeference is a flight index (camera centres ±100–500 m, the
strips' flying height) is not determined by them: the centres of a strip lie almost on a line,
so the roll about it is free (on such a block the bundle stops after its iterations, exit 3),
and the scale rests on distances known to a few tenths of the base.

* **Level**: the bundle's level prior (``[adjustment] level_prior_deg``, docs/format.md §2.9):
  ω and φ of every photo without an IMU attitude observed as 0 with ``LEVEL_PRIOR_DEG`` (κ
  free) — vertical photos are within a degree or two of level, so the block is too.
* **Scale and height**: the ground under the tie points is known: the DEM. Each tie point gets a
  weighted height (a ``Z`` control row, in memory only): first the DEM's mean height over the
  block with the DEM's spread there as its sigma (the points' E, N are not known yet), then,
  solved once, the DEM's height at each point's solved E, N, with the DEM's own sigma and the
  spread of heights within the block's horizontal uncertainty around it. The heights also level
  the block where the terrain is not flat; with the prior they need not.

The horizontal position and the azimuth stay the flight index's: what the matching against the
reference then corrects.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SolutionError
from ..pipeline import solve
from ..project import read_project
from .tables import ProjectTables, solve_files

PASSES = 2  # DEM heights at the mean, then at the solved positions
LEVEL_PRIOR_DEG = 3.0  # σ of ω, φ = 0: vertical survey photos are tilted by a degree or two
SPREAD_SAMPLES = 5  # per side of the square over which a point's height spread is taken


def tie_points(tables: ProjectTables) -> list[str]:
    """Points measured on two photos or more that are not in the control table."""
    control = {r["point"] for r in tables.control_rows}
    count: dict[str, int] = {}
    for r in tables.image_rows:
        if r.get("use", "") == "0":
            continue
        count[r["point"]] = count.get(r["point"], 0) + 1
    return sorted(p for p, n in count.items() if n >= 2 and p not in control)


def height_spread(dem, e_m: np.ndarray, n_m: np.ndarray, radius_m: float) -> np.ndarray:
    """The standard deviation of the DEM's heights over a square of ± ``radius_m`` about each point."""
    t = np.linspace(-radius_m, radius_m, SPREAD_SAMPLES)
    de, dn = np.meshgrid(t, t)
    h = dem.heights(e_m[:, None] + de.ravel()[None], n_m[:, None] + dn.ravel()[None])
    ok = np.isfinite(h)
    cnt = ok.sum(axis=1)
    mean = np.where(ok, h, 0.0).sum(axis=1) / np.maximum(cnt, 1)
    var = np.where(ok, (h - mean[:, None]) ** 2, 0.0).sum(axis=1) / np.maximum(cnt, 1)
    return np.where(cnt >= 2, np.sqrt(var), np.nan)


def first_solution(tables: ProjectTables, dem, dem_sigma_m: float, block_sigma_m: float, footprint_en,
                   work, progress=None):
    """Solve the block on its approximate centres, levelled by the prior, scaled on the DEM (see the
    module docstring). ``footprint_en`` (K×2): ground positions under the block, where the DEM's
    mean height and spread are taken first; ``block_sigma_m``: the block's horizontal
    uncertainty (the centres' sigma over √photos).

    :returns: (Solution, the levelling in words)
    :raises SolutionError: the approximate block cannot be solved, with the solver's reason.
    """
    ids = tie_points(tables)
    if len(ids) < 3:
        raise SolutionError(f"{tables.image_path.name}: {len(ids)} tie point(s) measured on two photos or more; the "
                            "block needs its tie points first (aerotri measure ties)")
    h = dem.heights(footprint_en[:, 0], footprint_en[:, 1])
    h = h[np.isfinite(h)]
    mean_h, spread = float(h.mean()), float(h.std())
    heights = {p: (mean_h, math.hypot(dem_sigma_m, spread)) for p in ids}
    solution = None
    prior = LEVEL_PRIOR_DEG
    for k in range(PASSES):
        rows = [{"point": p, "E": "", "N": "", "H": f"{hh:.3f}", "type": "Z", "sigma_E": "", "sigma_N": "",
                 "sigma_H": f"{s:.3f}", "source": "", "use": "1", "reason": "scale on the DEM (in memory)"}
                for p, (hh, s) in heights.items()]
        path = solve_files(tables, [], work / f"level{k}", extra_control=rows)
        if progress is not None:
            progress(f"first solution, levelled and scaled on the DEM ({k + 1}/{PASSES})")
        try:
            project = read_project(path)
            prior = project.options.level_prior_deg or LEVEL_PRIOR_DEG  # the project's own if it has one
            solution = solve(project, method="bundle", overrides={"level_prior_deg": prior, "datum": "control"})
        except SolutionError as exc:
            raise SolutionError(f"the block cannot be solved on its approximate positions, levelled and scaled on "
                                f"the DEM: {exc}") from None
        solved = {r["point"]: (r["E"], r["N"]) for r in solution.points}
        have = [p for p in ids if p in solved and np.isfinite(solved[p]).all()]
        if not have:
            break
        en = np.array([solved[p] for p in have], float)
        hh = dem.heights(en[:, 0], en[:, 1])
        sp = height_spread(dem, en[:, 0], en[:, 1], block_sigma_m)
        heights = {p: (float(a), math.hypot(dem_sigma_m, float(b) if np.isfinite(b) else spread))
                   for p, a, b in zip(have, hh, sp) if np.isfinite(a)}
    assert solution is not None  # PASSES ≥ 1
    text = (f"levelled by the level prior (omega, phi = 0 ± {prior:g}°) and scaled on the DEM: {len(ids)} tie points "
            f"held at its heights (first its mean {mean_h:.1f} m ± {math.hypot(dem_sigma_m, spread):.1f} m, then its "
            "heights at their solved positions); the centres from the photos file with their sigmas")
    return solution, text
