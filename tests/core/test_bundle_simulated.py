"""The bundle through the pipeline on simulated strips and blocks, against truth and the strip method."""

import csv
import shutil
from pathlib import Path

import numpy as np
import pytest

from aerotri_core import run
from aerotri_core.simulation.simulate import SimOptions, simulate


def truth_errors(solution, d: Path, kind: str = "CHECK") -> np.ndarray:
    with open(d / "truth_points.csv") as fh:
        t = {r["point"]: r for r in csv.DictReader(fh)}
    return np.array([[p[c] - float(t[p["point"]][c]) for c in "ENH"] for p in solution.points
                     if kind == "ALL" or p["type"] == kind])


def rmse(err: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    d = tmp_path_factory.mktemp("strip")
    simulate(SimOptions(n_photos=16, noise_um=3.0, n_check=6, seed=21), d)
    return d


@pytest.fixture(scope="module")
def block(tmp_path_factory):
    d = tmp_path_factory.mktemp("block")
    simulate(SimOptions(n_photos=8, n_strips=3, sidelap=0.25, camera="digital", noise_um=3.0, control="edges",
                        n_check=6, seed=8), d)
    return d


@pytest.mark.parametrize("case", ["strip", "block"])
def test_bundle_is_no_worse_than_the_classical_method(case, request):
    d = request.getfixturevalue(case)
    classical = run(d / "project.toml", method="strip")
    bundle = run(d / "project.toml", method="bundle")
    e_c, e_b = truth_errors(classical, d), truth_errors(bundle, d)
    assert len(e_b) == len(e_c) >= 4
    assert rmse(e_b) <= rmse(e_c) * 1.05, (rmse(e_b), rmse(e_c))
    # and over every point, where the bundle's rigour matters most
    assert rmse(truth_errors(bundle, d, "ALL")) <= rmse(truth_errors(classical, d, "ALL"))
    # a-priori image sigma = simulated noise (3 µm): sigma0 ≈ 1
    assert bundle.report["sigma0"] == pytest.approx(1.0, abs=0.1)
    # height precision ≈ (H/B)·(H/f)·σ: film strip B/H ≈ 0.6 → 0.05 m; digital block B/H ≈ 0.14 → 0.22 m
    assert rmse(e_b) < {"strip": 0.15, "block": 0.5}[case]


def test_bundle_precisions_are_honest(block):
    sol = run(block / "project.toml", method="bundle")
    err = truth_errors(sol, block, "ALL")
    sig = np.array([[p["sigma_E"], p["sigma_N"], p["sigma_H"]] for p in sol.points])
    z = err / sig  # normalised true errors: about unit variance if the sigmas are right
    assert 0.6 < float(np.sqrt(np.mean(z**2))) < 1.6


def _inject(d: Path) -> tuple[Path, list[tuple[str, str]], str]:
    """Three image observations moved by 40 µm, one control height by 1 m; returns what was changed."""
    bad = d.parent / (d.name + "-blunders")
    if bad.exists():
        shutil.rmtree(bad)
    shutil.copytree(d, bad)
    with open(bad / "image_points.csv") as fh:
        rows = list(csv.DictReader(fh))
    counts: dict[str, int] = {}
    for r in rows:
        counts[r["point"]] = counts.get(r["point"], 0) + 1
    with open(bad / "control.csv") as fh:
        control = list(csv.DictReader(fh))
    known = {c["point"] for c in control}
    # points on three or more photos, spread through the block, not control
    candidates = [i for i, r in enumerate(rows) if counts[r["point"]] >= 3 and r["point"] not in known]
    picks = [candidates[len(candidates) // 5], candidates[len(candidates) // 2], candidates[4 * len(candidates) // 5]]
    pixel_mm = 0.006
    moved = []
    for k, i in enumerate(picks):
        shift_px = 0.040 / pixel_mm
        rows[i]["x" if k % 2 else "y"] = str(float(rows[i]["x" if k % 2 else "y"]) + shift_px)
        moved.append((rows[i]["photo"], rows[i]["point"]))
    with open(bad / "image_points.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    xyz = [c for c in control if c["type"] == "XYZ"]
    target = xyz[len(xyz) // 2]
    target["H"] = str(float(target["H"]) + 1.0)
    with open(bad / "control.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(control[0]))
        w.writeheader()
        w.writerows(control)
    return bad, moved, target["point"]


def test_injected_blunders_are_flagged_by_name_and_rejected(block):
    bad, moved, control_point = _inject(block)
    flagged = run(bad / "project.toml", method="bundle")
    by_obs = {(r["photo"], r["point"]): r for r in flagged.image_residuals}
    for obs in moved:
        assert by_obs[obs]["blunder"] == "yes", (obs, by_obs[obs])
    blunders = flagged.report["bundle"]["blunders"]
    assert any(b["kind"] == "control" and b["point"] == control_point for b in blunders)
    assert all(b["w"] > flagged.report["bundle"]["critical_w"] for b in blunders)

    clean = run(block / "project.toml", method="bundle")
    rejected = run(bad / "project.toml", method="bundle", overrides={"reject_blunders": True})
    log = rejected.report["bundle"]["rejections"]
    removed = {(e.get("photo"), e.get("point")) for e in log if e["kind"] == "image"}
    assert set(moved) <= removed
    assert any(e["kind"] == "control" and e["point"] == control_point for e in log)
    assert rmse(truth_errors(rejected, block)) <= 1.10 * rmse(truth_errors(clean, block))
