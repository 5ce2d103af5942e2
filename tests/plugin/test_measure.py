"""aerotri:measure_fiducials and aerotri:match_tie_points in real QGIS: processing.run, qgis_process,
progress and cancel, errors as the core's message. The accuracy is the core's (tests/core/test_measure*.py);
here: the same results as the core's library on a small rendered strip."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from plugin_helpers import read_csv
from qgis.core import QgsProcessingContext, QgsProcessingException, QgsProcessingFeedback
from test_processing import qgis_process_profile, run_qgis_process  # noqa: F401 - the profile fixture

MARK_MM = 4.8  # the renderer's mark at 300 µm: 16 px


read = read_csv


@pytest.fixture(scope="module")
def scans(rendered_strip, tmp_path_factory) -> Path:
    """A copy of the session's rendered strip (the measuring writes its tables into it)."""
    out = tmp_path_factory.mktemp("scans") / "strip"
    shutil.copytree(rendered_strip, out)
    return out


def test_measure_fiducials_then_ties(plugin, scans, tmp_path):
    import processing

    fid = tmp_path / "fiducials.csv"
    messages = []

    class Feedback(QgsProcessingFeedback):
        def pushInfo(self, info):  # noqa: N802 - QGIS API name
            messages.append(info)
            super().pushInfo(info)

    feedback = Feedback()
    progress = []
    feedback.progressChanged.connect(progress.append)
    result = processing.run("aerotri:measure_fiducials", {
        "PROJECT": str(scans / "project.toml"), "TEMPLATE": 0, "MARK_SIZE_MM": MARK_MM, "OUT_TABLE": str(fid)},
        feedback=feedback)
    assert result["N_MARKS"] == 24 and Path(result["TABLE"]) == fid
    truth = {(r["photo"], r["mark"]): (float(r["x"]), float(r["y"])) for r in read(scans / "truth_fiducials_px.csv")}
    errs = [np.hypot(float(r["x"]) - truth[(r["photo"], r["mark"])][0],
                     float(r["y"]) - truth[(r["photo"], r["mark"])][1]) for r in read(fid)]
    assert max(errs) < 0.3
    assert progress and max(progress) == pytest.approx(100.0)
    assert any("scan 90m" in m for m in messages)

    # the project's own table, then the ties (the person's rows kept)
    result = processing.run("aerotri:measure_fiducials", {
        "PROJECT": str(scans / "project.toml"), "MARK_SIZE_MM": MARK_MM})
    before = len(read(scans / "image_points.csv"))
    out = tmp_path / "image_points.csv"
    result = processing.run("aerotri:match_tie_points", {
        "PROJECT": str(scans / "project.toml"), "PER_MODEL": 6, "OUT_TABLE": str(out)})
    table = read(out)
    assert result["N_POINTS"] >= 6 and result["MIN_PER_MODEL"] >= 6
    assert sum(1 for r in table if r["source"] != "auto") == before
    assert sum(1 for r in table if r["source"] == "auto") >= 2 * result["N_POINTS"]


def test_cancel_and_errors(plugin, scans, tmp_path):
    import processing

    feedback = QgsProcessingFeedback()
    feedback.cancel()
    with pytest.raises(QgsProcessingException, match="cancelled"):
        processing.run("aerotri:measure_fiducials", {"PROJECT": str(scans / "project.toml"),
                                                     "OUT_TABLE": str(tmp_path / "f.csv")},
                       feedback=feedback, context=QgsProcessingContext())
    assert not (tmp_path / "f.csv").exists()
    with pytest.raises(QgsProcessingException, match="per_model|PER_MODEL|6"):
        processing.run("aerotri:match_tie_points", {"PROJECT": str(scans / "project.toml"), "PER_MODEL": 3})


def test_qgis_process(qgis_process_profile, scans, tmp_path):  # noqa: F811
    out = tmp_path / "f.csv"
    proc = run_qgis_process(["--json", "run", "aerotri:measure_fiducials", "--",
                             f"PROJECT={scans / 'project.toml'}", f"MARK_SIZE_MM={MARK_MM}", f"OUT_TABLE={out}"],
                            qgis_process_profile)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert json.loads(proc.stdout)["results"]["N_MARKS"] == 24 and len(read(out)) == 24
    proc = run_qgis_process(["run", "aerotri:measure_fiducials", "--", f"PROJECT={scans / 'project.toml'}",
                             f"TEMPLATE_FILE={tmp_path / 'missing.tif'}", f"OUT_TABLE={tmp_path / 'g.csv'}"],
                            qgis_process_profile)
    assert proc.returncode != 0 and "Traceback" not in proc.stdout + proc.stderr
    assert not (tmp_path / "g.csv").exists()
