"""Flight planning: simulate --evaluate answers 'what accuracy will this layout give?'."""

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from aerotri_core.simulation.planning import evaluate
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]


def test_noise_free_layout_evaluates_to_zero_error(tmp_path):
    simulate(SimOptions(n_photos=6, noise_um=0.0, seed=4), tmp_path)
    result = evaluate(tmp_path)
    for method in ("strip", "bundle"):
        r = result["methods"][method]
        assert r["points"]["n"] > 50 and r["check_points"]["n"] == 4
        assert max(r["points"][k] for k in "ENH") < 0.01
        assert max(r["camera_stations"][k] for k in "ENH") < 0.01


def test_cli_evaluate_writes_accuracy_and_more_noise_gives_worse_accuracy(tmp_path):
    results = {}
    for noise in (2.0, 8.0):
        out = tmp_path / f"n{noise}"
        r = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(out), "--photos", "8",
                            "--noise-um", str(noise), "--seed", "6", "--evaluate", "--draws", "1"],
                           capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
        assert r.returncode == 0, r.stderr
        assert "check points E / N / H" in r.stderr
        results[noise] = json.loads((out / "accuracy.json").read_text())["methods"]["bundle"]["points"]
    assert results[8.0]["H"] > 2 * results[2.0]["H"]  # errors scale with the image noise


def test_cli_evaluate_averages_noise_draws_of_the_same_scene(tmp_path):
    out = tmp_path / "ev"
    r = subprocess.run([sys.executable, "-m", "aerotri_core", "simulate", "--out", str(out), "--photos", "8",
                        "--noise-um", "3", "--seed", "6", "--evaluate", "--draws", "3"],
                       capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr
    assert "3 noise draws of the same scene (seed 6)" in r.stderr
    acc = json.loads((out / "accuracy.json").read_text())
    assert acc["draws"] == 3
    for method in ("strip", "bundle"):
        h = acc["methods"][method]["check_points"]["H"]
        assert h["mean"] > 0 and h["sd"] > 0  # the draws differ
        assert acc["methods"][method]["check_points"]["draws"] == 3
    pred = acc["methods"]["bundle"]["predicted_points"]
    obs = acc["methods"]["bundle"]["points"]
    assert 0.5 < pred["H"] / obs["H"]["rms"] < 2.0  # the covariance's prediction is of the errors' size


def test_a_noise_draw_keeps_the_scene_and_changes_the_noise(tmp_path):
    base = SimOptions(n_photos=6, noise_um=3.0, seed=4)
    simulate(base, tmp_path / "a")
    simulate(replace(base, noise_seed=11), tmp_path / "b")
    simulate(replace(base, noise_seed=12), tmp_path / "c")
    assert (tmp_path / "a" / "truth_points.csv").read_text() == (tmp_path / "b" / "truth_points.csv").read_text()
    ib, ic = ((tmp_path / d / "image_points.csv").read_text() for d in "bc")
    assert ib != ic and len(ib.splitlines()) == len(ic.splitlines())


def _pooled(methods: dict, method: str, key: str = "check_points") -> float:
    return methods[method][key]["H"]["mean"]


@pytest.mark.slow
def test_evaluate_draws_order_the_methods_as_50_scenes_do_and_predict_the_bundle_precision():
    from aerotri_core.simulation.planning import evaluate_draws

    plan = SimOptions(n_photos=20, noise_um=3.0, seed=1)
    draws = evaluate_draws(plan, 20)["methods"]
    # 50 scenes (seeds), one draw each: the mean check-point height RMSE per method
    import tempfile

    scenes = {"strip": [], "bundle": []}
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(1, 51):
            d = f"{tmp}/{seed}"
            simulate(replace(plan, seed=seed), d)
            res = evaluate(d)["methods"]
            for m in scenes:
                scenes[m].append(res[m]["check_points"]["H"])
    mean50 = {m: float(np.mean(v)) for m, v in scenes.items()}
    assert (mean50["bundle"] < mean50["strip"]) == (_pooled(draws, "bundle") < _pooled(draws, "strip"))
    # the bundle's predicted precision (no draws needed) against the RMSE over the draws, all points
    b = draws["bundle"]
    pred = np.sqrt(sum(b["predicted_points"][c] ** 2 for c in "ENH"))
    obs = np.sqrt(sum(b["points"][c]["rms"] ** 2 for c in "ENH"))
    assert abs(pred / obs - 1) < 0.10, (pred, obs)
