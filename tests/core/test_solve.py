"""``solve(project)`` beside ``run(path)``: the same answer, and the input project untouched."""

from __future__ import annotations

import copy
import csv

import numpy as np

from aerotri_core import read_project, run, solve


def _points(solution) -> dict[str, np.ndarray]:
    return {p["point"]: np.array([p["E"], p["N"], p["H"]]) for p in solution.points}


def test_solve_of_a_read_project_equals_run_of_its_file(sample_project, sample_solution):
    mine = solve(read_project(sample_project))
    a, b = _points(mine), _points(sample_solution)
    assert a.keys() == b.keys()
    assert max(float(np.abs(a[k] - b[k]).max()) for k in a) == 0.0
    assert mine.report["sigma0"] == sample_solution.report["sigma0"]


def test_solve_leaves_its_input_project_as_it_was(small_block):
    project = read_project(small_block.project_path)
    before_options = copy.deepcopy(project.options)
    before_warnings = list(project.warnings)
    before_method = project.method
    solution = solve(project, method="bundle", overrides={"reject_blunders": True, "max_iterations": 7})
    assert solution.method == "bundle"
    assert project.options == before_options
    assert project.warnings == before_warnings
    assert project.method == before_method


def test_overrides_reach_the_adjustment(small_block):
    import pytest

    from aerotri_core import SolutionError

    project = read_project(small_block.project_path)
    assert solve(project, method="bundle").report["iterations"] > 1
    with pytest.raises(SolutionError, match="did not converge in 1 iterations"):
        solve(project, method="bundle", overrides={"max_iterations": 1})


def test_the_bundle_on_the_small_block_meets_the_truth_within_its_precision(small_block):
    solution = run(small_block.project_path, method="bundle")
    with open(small_block.truth_points_path, newline="") as f:
        truth = {r["point"]: np.array([float(r[c]) for c in "ENH"]) for r in csv.DictReader(f)}
    z = []
    for p in solution.points:
        err = np.array([p["E"], p["N"], p["H"]]) - truth[p["point"]]
        sig = np.array([p["sigma_E"], p["sigma_N"], p["sigma_H"]])
        z.append(err / sig)
    z = np.concatenate(z)
    assert np.isfinite(z).all()
    # normalised errors of a correct adjustment: unit variance (loosely, a few hundred values)
    assert 0.6 < float(np.sqrt(np.mean(z**2))) < 1.5
    assert float(np.abs(z).max()) < 5.0
