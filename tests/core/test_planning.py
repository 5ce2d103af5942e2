"""Flight planning: simulate --evaluate answers 'what accuracy will this layout give?'."""

import json
import subprocess
import sys
from pathlib import Path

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
                            "--noise-um", str(noise), "--seed", "6", "--evaluate"],
                           capture_output=True, text=True, cwd=ROOT, stdin=subprocess.DEVNULL)
        assert r.returncode == 0, r.stderr
        assert "check points E / N / H" in r.stderr
        results[noise] = json.loads((out / "accuracy.json").read_text())["methods"]["bundle"]["points"]
    assert results[8.0]["H"] > 2 * results[2.0]["H"]  # errors scale with the image noise
