"""A model that shares no point with the one before (issue 26): the strip method forms that
strip in sections instead of giving up on the block; and the bundle that starts without the
strip method and solves twice (partial control) computes statistics only in its second solve."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.bundle import link, solver
from aerotri_core.pipeline import run
from aerotri_core.simulation.simulate import SAMPLE, SimOptions, simulate


def _rows(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]


def _write(path: Path, head: list[str], body: list[list[str]]) -> None:
    with open(path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([head] + body)


def _points_of(body: list[list[str]], photo: str) -> set[str]:
    return {r[1] for r in body if r[0] == photo}


def cut_triple_overlap(project_dir: Path, a: str, b: str, c: str) -> int:
    """Photo ``c`` loses the points it shares with ``a`` and ``b``: model b–c then shares no point
    with model a–b. Returns the number of observations removed."""
    head, body = _rows(project_dir / "image_points.csv")
    drop = _points_of(body, a) & _points_of(body, b)
    keep = [r for r in body if not (r[0] == c and r[1] in drop)]
    _write(project_dir / "image_points.csv", head, keep)
    return len(body) - len(keep)


def starve_model(project_dir: Path, a: str, b: str, keep: int = 4) -> None:
    """Photo ``b`` keeps only ``keep`` of the points it shares with ``a``: the model cannot be
    relatively oriented, and the strip method gives no start values at all."""
    head, body = _rows(project_dir / "image_points.csv")
    drop = set(sorted(_points_of(body, a) & _points_of(body, b))[keep:])
    _write(project_dir / "image_points.csv", head, [r for r in body if not (r[0] == b and r[1] in drop)])


def partial_control(project_dir: Path) -> None:
    """Every third XYZ control point keeps E, N only, every third from the second H only."""
    head, body = _rows(project_dir / "control.csv")
    col = {n: j for j, n in enumerate(head)}
    k = 0
    for r in body:
        if r[col["type"]] == "XYZ":
            if k % 3 == 1:
                r[col["type"]], r[col["H"]] = "XY", ""
            elif k % 3 == 2:
                r[col["type"]], r[col["E"]], r[col["N"]] = "Z", "", ""
            k += 1
    _write(project_dir / "control.csv", head, body)


def rmse_against_truth(sol, project_dir: Path) -> np.ndarray:
    with open(project_dir / "truth_points.csv", newline="") as fh:
        truth = {r["point"]: np.array([float(r[c]) for c in "ENH"]) for r in csv.DictReader(fh)}
    d = np.array([np.array([p[c] for c in "ENH"]) - truth[p["point"]] for p in sol.points])
    return np.sqrt(np.mean(d**2, axis=0))


@pytest.fixture(scope="module")
def block(tmp_path_factory) -> Path:
    """3 strips of 8 digital photos, control along the edges (the bench's block layout)."""
    d = tmp_path_factory.mktemp("sections") / "clean"
    simulate(SimOptions(n_photos=8, n_strips=3, control="edges", points_per_model=9, sidelap=0.25, noise_um=3.0,
                        camera="digital", seed=1), d)
    return d


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_a_block_whose_model_shares_no_point_with_the_previous_solves_by_the_strip_method(block, tmp_path):
    gap = _copy(block, tmp_path / "gap")
    assert cut_triple_overlap(gap, "2003", "2004", "2005") > 0  # strip S2: model 2004-2005 breaks the chain
    clean = run(block / "project.toml", method="strip")
    sol = run(gap / "project.toml", method="strip")
    assert any(w.startswith("strip 'S2', model 2004-2005: no point is common with the previous model (2003-2004)")
               for w in sol.warnings)
    # every photo once, in its strip; the strip absolutely oriented in two sections
    assert sorted(p["photo"] for p in sol.photos) == sorted(p["photo"] for p in clean.photos)
    assert {p["photo"]: p["strip"] for p in sol.photos} == {p["photo"]: p["strip"] for p in clean.photos}
    assert sorted(s["strip"] for s in sol.report["absolute_orientation"]["per_strip"]) == ["S1", "S2", "S2/2", "S3"]
    models = {(m["left"], m["right"]): m for m in sol.models}
    assert len(models) == len(clean.models) == 3 * 7
    assert models[("2004", "2005")]["strip"] == "S2/2" and models[("2003", "2004")]["strip"] == "S2"
    # as good against the truth as the same block with its triple overlap
    got, ref = rmse_against_truth(sol, gap), rmse_against_truth(clean, block)
    assert got[0] < 0.1 and got[1] < 0.1 and got[2] < 1.0, got
    assert np.all(got < 1.5 * ref + 0.01), (got, ref)
    # and the bundle started from it reaches the bundle of the clean block's accuracy
    bundle, bundle_ref = run(gap / "project.toml", method="bundle"), run(block / "project.toml", method="bundle")
    assert not any("gave no start values" in w for w in bundle.warnings)
    assert np.all(rmse_against_truth(bundle, gap) < 1.2 * rmse_against_truth(bundle_ref, block) + 0.005)


def test_a_single_strip_with_a_gap_is_formed_in_two_sections_on_their_own_control(tmp_path):
    d = tmp_path / "sample"
    simulate(SAMPLE, d)  # control in the first, middle and last models
    clean = run(d / "project.toml")
    cut_triple_overlap(d, "1007", "1008", "1009")
    sol = run(d / "project.toml")
    strips = [s["strip"] for s in sol.report["absolute_orientation"]["per_strip"]]
    assert sorted(strips) == ["strip", "strip/2"]
    assert len(sol.photos) == 11 and {p["strip"] for p in sol.photos} == {"strip"}
    got, ref = rmse_against_truth(sol, d), rmse_against_truth(clean, d)
    # the later section has control at its far end only (photos 1010, 1011): weaker, not wrong
    assert got[0] < 0.1 and got[1] < 0.1 and got[2] < 0.3 and np.all(got < 3 * ref), (got, ref)


def test_the_first_of_two_bundle_solves_computes_no_statistics_and_changes_nothing(block, tmp_path, monkeypatch):
    """The strip method fails (a model of 4 points), the control is partial: the bundle solves
    once for the positions that complete the XY- and Z-only control, without statistics, then
    again with them; forcing the statistics in the first solve gives the same solution."""
    d = _copy(block, tmp_path / "starved")
    starve_model(d, "2003", "2004")
    partial_control(d)
    calls = []
    real = solver.adjust

    def spy(problem, start, options=None, **kw):
        calls.append((options.covariance, options.reject_blunders))
        return real(problem, start, options, **kw)

    monkeypatch.setattr(link, "adjust", spy)
    sol = run(d / "project.toml", method="bundle", overrides={"reject_blunders": True})
    assert any("the strip method gave no start values" in w for w in sol.warnings)
    assert calls == [(False, False), (True, True)]
    real_solve = link.solve_bundle

    def with_statistics(*args, statistics=True):
        return real_solve(*args, statistics=True)

    import aerotri_core.pipeline as pipeline

    calls.clear()
    monkeypatch.setattr(pipeline, "solve_bundle", with_statistics)
    old = run(d / "project.toml", method="bundle", overrides={"reject_blunders": True})
    assert calls == [(True, True), (True, True)]  # the behaviour before: statistics (and tests) twice
    assert old.points == sol.points and old.photos == sol.photos
    assert old.report["bundle"]["rejections"] == sol.report["bundle"]["rejections"]
    assert old.report["sigma0"] == sol.report["sigma0"]
    assert sol.report["bundle"]["covariance_seconds"] > 0  # the second solve's statistics are there
    assert np.isfinite([p["sigma_E"] for p in sol.points]).all()
