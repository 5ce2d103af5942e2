"""Bad inputs to ``aerotri dem`` (issue 28): options, a solution table cut mid-row, the images
pattern; each exits 2 with one line naming the option (both shells' names) or the file and line,
no traceback and no output folder. (The DEM's accuracy against the rendered terrain: test_dem.py.)"""

from __future__ import annotations

import pytest

pytest.importorskip("osgeo.gdal")

from test_measure_inputs import refused  # noqa: E402

from aerotri_core import run, write_outputs  # noqa: E402
from aerotri_core.simulation.render import RenderOptions, simulate_rendered  # noqa: E402
from aerotri_core.simulation.simulate import SimOptions  # noqa: E402


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("dem_inputs") / "strip"
    _, res = simulate_rendered(SimOptions(n_photos=3, noise_um=1.0, seed=25),
                               RenderOptions(scan_resolution_um=200.0), out)
    write_outputs(run(res.project_path, method="bundle"), out / "run")
    return out


OPTIONS = [
    (["--fiducial-mask-mm", "-4"], "fiducial_mask_mm", "--fiducial-mask-mm"),
    (["--fiducial-mask-mm", "inf"], "fiducial_mask_mm", "[0, 30] mm"),
    (["--edge-mask-mm", "nan"], "edge_mask_mm", "--edge-mask-mm"),
    (["--edge-mask-mm", "40"], "edge_mask_mm", "[0, 30] mm"),
    (["--gsd", "0"], "gsd", "Processing GSD"),
    (["--gsd", "inf"], "gsd", "--gsd"),
    (["--gsd", "nan"], "gsd", "--gsd"),
    (["--max-output-mb", "0"], "max_output_mb", "--max-output-mb"),
]


@pytest.mark.parametrize("argv,field,shell", OPTIONS, ids=[" ".join(a) for a, _, _ in OPTIONS])
def test_dem_options(solved, tmp_path, capsys, argv, field, shell):
    refused(capsys, ["dem", str(solved / "project.toml"), "--solution", str(solved / "run"), "--out",
                     str(tmp_path / "o"), *argv], field, shell)
    assert not (tmp_path / "o").exists()


def test_a_solution_table_cut_mid_row(solved, tmp_path, capsys):
    import shutil

    shutil.copytree(solved / "run", tmp_path / "run")
    text = (tmp_path / "run" / "photos.csv").read_text()
    lines = text.splitlines()
    cut = "\n".join(lines[:-1] + [",".join(lines[-1].split(",")[:3])]) + "\n"
    (tmp_path / "run" / "photos.csv").write_text(cut)
    refused(capsys, ["dem", str(solved / "project.toml"), "--solution", str(tmp_path / "run"), "--out",
                     str(tmp_path / "o")], str(tmp_path / "run" / "photos.csv"), f"line {len(lines)}")
    assert not (tmp_path / "o").exists()


def test_images_without_photo(solved, tmp_path, capsys):
    import shutil

    shutil.copytree(solved, tmp_path / "p")
    proj = tmp_path / "p" / "project.toml"
    proj.write_text(proj.read_text().replace('images = "scans/{photo}.tif"', 'images = "scans/1001.tif"'))
    refused(capsys, ["dem", str(proj), "--solution", str(tmp_path / "p" / "run"), "--out", str(tmp_path / "o")],
            "scans/1001.tif", "{photo}", "3 photos")


def test_a_grid_too_big_is_refused_before_work(solved, tmp_path, capsys):
    """--gsd 0.0001 (10¹¹ cells over a ~3 km strip): the output's size computed first and refused,
    naming it, the option and the limit; no output folder. Under a limit of 0.001 MB the default GSD
    is refused too (the gate counts the grid whatever the GSD)."""
    base = ["dem", str(solved / "project.toml"), "--solution", str(solved / "run"), "--out", str(tmp_path / "o")]
    refused(capsys, [*base, "--gsd", "0.0001"], "cells", "--gsd", "--max-output-mb", "8192 MB")
    refused(capsys, [*base, "--max-output-mb", "0.001"], "cells", "above the limit 0.001 MB")
    assert not (tmp_path / "o").exists()


def test_an_unreadable_scan_is_permission_denied(solved, tmp_path, capsys, monkeypatch):
    """As in test_measure_inputs: "permission denied" naming the scan (as root the permission test
    is made to fail for that file, root reading everything)."""
    import os

    scan = solved / "scans" / "1002.tif"
    if os.geteuid() == 0:
        real = os.access
        monkeypatch.setattr(os, "access", lambda p, m, *a, **k: False if str(p) == str(scan) else real(p, m))
    scan.chmod(0)
    try:
        refused(capsys, ["dem", str(solved / "project.toml"), "--solution", str(solved / "run"), "--out",
                         str(tmp_path / "o")], str(scan), "permission denied")
    finally:
        scan.chmod(0o644)
    assert not (tmp_path / "o").exists()
