"""An output folder holds one solution (issue 28): a run removes the outputs of an earlier run
that it does not write itself (and nothing else), and two runs at once into one folder commit
one after the other, each whole, under the folder's lock."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from aerotri_core import run, write_outputs
from aerotri_core.atomic import folder_lock
from aerotri_core.results.output import OUTPUT_NAMES, commit_outputs

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "project.toml"


@pytest.fixture(scope="module")
def solutions():
    return {m: run(SAMPLE, method=m) for m in ("bundle", "strip")}


def _listing(out: Path) -> set[str]:
    return {p.name for p in out.iterdir()}


def _is_whole(out: Path, method: str) -> None:
    """The folder is one run's: report.json's files are exactly the output names present, and
    every table is that run's."""
    rep = json.loads((out / "report.json").read_text())
    assert rep["method"] == method
    assert set(rep["files"]) == _listing(out) & OUTPUT_NAMES
    assert ("cameras.csv" in rep["files"]) == (method == "bundle")
    with open(out / "photos.csv", newline="") as fh:
        sigmas = [r["sigma_E"] for r in csv.DictReader(fh)]
    assert all(sigmas) if method == "bundle" else not any(sigmas)  # the bundle's precisions, or none
    html = (out / "report.html").read_text()
    assert f'data-key="method" data-value="&quot;{method}&quot;"' in html
    assert all(f'data-value="&quot;{name}&quot;"' in html for name in rep["files"])


def test_a_strip_run_after_a_bundle_run_leaves_no_bundle_file_and_no_other_file_is_touched(solutions, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine\n")
    (out / "cameras.csv.bak").write_text("mine too\n")
    (out / "scans").mkdir()
    write_outputs(solutions["bundle"], out)
    assert "cameras.csv" in _listing(out)
    _is_whole(out, "bundle")
    written = write_outputs(solutions["strip"], out)
    assert "cameras.csv" not in _listing(out)
    _is_whole(out, "strip")
    assert sorted(p.name for p in written) == json.loads((out / "report.json").read_text())["files"]
    assert (out / "notes.txt").read_text() == "mine\n" and (out / "cameras.csv.bak").exists()
    assert (out / "scans").is_dir()
    assert _listing(out) - OUTPUT_NAMES == {"notes.txt", "cameras.csv.bak", "scans"}  # no lock file, no staging
    write_outputs(solutions["bundle"], out)  # and back
    _is_whole(out, "bundle")


def test_the_command_line_the_same(tmp_path):
    out = tmp_path / "out"
    for method in ("bundle", "strip"):
        r = subprocess.run([sys.executable, "-m", "aerotri_core", "run", str(SAMPLE), "--out", str(out), "--method",
                            method, "--quiet"], capture_output=True, text=True, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        _is_whole(out, method)


def test_a_run_waits_for_the_folder_while_another_writes_it_then_commits_whole(solutions, tmp_path):
    """While the folder is locked (another run moving its files in), a second run stages its
    files and waits; the folder stays the first run's until the lock is released, then is the
    second's, whole."""
    out = tmp_path / "out"
    write_outputs(solutions["bundle"], out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    box: dict = {}

    def second() -> None:
        try:
            box["written"] = write_outputs(solutions["strip"], out)
        except BaseException as exc:  # noqa: BLE001 - re-raised below
            box["error"] = exc

    with folder_lock(out):
        writer = threading.Thread(target=second)
        writer.start()
        staged = []
        while writer.is_alive() and len(staged) < 9:  # until the second run has staged all its files
            stages = [p for p in out.iterdir() if p.name.startswith(".aerotri-staging-")]
            staged = [q for s in stages for q in s.iterdir()] if stages else []
            time.sleep(0.01)
        writer.join(2.0)
        assert writer.is_alive(), box  # waiting for the lock, not committed
        assert {p.name: p.read_bytes() for p in out.iterdir() if not p.name.startswith(".")} == before
    writer.join()
    assert "error" not in box, box.get("error")
    _is_whole(out, "strip")


def test_two_runs_at_once_leave_one_of_them_whole(solutions, tmp_path):
    out = tmp_path / "out"
    for _ in range(4):
        threads = [threading.Thread(target=write_outputs, args=(solutions[m], out)) for m in ("bundle", "strip")]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        method = json.loads((out / "report.json").read_text())["method"]
        _is_whole(out, method)


def test_a_private_folder_is_committed_as_one_step(solutions, tmp_path):
    """``commit_outputs``: outputs written elsewhere (a shell's private folder) moved in with the same rules."""
    out, private = tmp_path / "out", tmp_path / "private"
    write_outputs(solutions["bundle"], out)
    write_outputs(solutions["strip"], private)
    moved = commit_outputs(private, out)
    assert sorted(p.name for p in moved) == json.loads((out / "report.json").read_text())["files"]
    assert not list(private.iterdir())
    _is_whole(out, "strip")
