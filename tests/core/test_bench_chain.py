"""The arithmetic of the whole-chain benchmark (bench.chain): the extrapolation to 100 photos, the
split of the orthophoto stage from its progress lines, the models the ties were measured in.
Hand-computed values; no timing is asserted (the figures are docs/benchmark.md's)."""

from __future__ import annotations

import pytest

from bench.chain import block_area_m2, extrapolate, ortho_split, tie_models

GEO = {"photos": 12, "strips": 2, "per_strip": 6, "footprint_m": 2300.0, "overlap": 0.6, "sidelap": 0.25}


def stages(split=True):
    ortho = {"wall_s": 18.0, "cpu_s": 36.0}
    if split:
        ortho["split"] = {"startup_s": 1.0, "photos_s": 11.0, "mosaic_s": 6.0, "photos": 12}
    return {"fiducials": {"wall_s": 12.0, "cpu_s": 24.0}, "ties": {"wall_s": 16.0, "cpu_s": 32.0},
            "solve": {"wall_s": 1.2, "cpu_s": 1.8}, "ortho": ortho}


def test_block_area_is_the_extent_of_the_footprints():
    # 6 photos at 60 % overlap: 2300 (1 + 5 · 0.4) = 6900 m along; 2 strips at 25 % sidelap: 2300 · 1.75 across
    assert block_area_m2(2, 6, 2300.0, 0.6, 0.25) == pytest.approx(6900.0 * 4025.0)
    assert block_area_m2(5, 20, 2300.0, 0.6, 0.25) == pytest.approx(19780.0 * 9200.0)


def test_extrapolation_scales_each_stage_by_its_own_model():
    ex = extrapolate(stages(), 12, 16, 6, 2, 6, 2300.0, 0.6, 0.25, key="wall_s")
    ratio = 19780.0 * 9200.0 / (6900.0 * 4025.0)
    assert ex["area_ratio"] == pytest.approx(ratio, abs=1e-3)
    # 95 models within 5 strips of 20, and 6 / (1 strip pair · 6 photos) = 1 pair per photo across 4 strip pairs
    assert ex["models"] == pytest.approx(95 + 80)
    assert ex["stages"]["fiducials"] == pytest.approx(100.0)  # 1 s a photo
    assert ex["stages"]["ties"] == pytest.approx(175.0)  # 1 s a model
    assert ex["stages"]["solve"] == pytest.approx(10.0)
    assert ex["stages"]["ortho"] == pytest.approx(round(12.0 * 100 / 12 + 6.0 * ratio, 1))
    assert ex["total_s"] == pytest.approx(sum(ex["stages"].values()), abs=0.2)


def test_cpu_extrapolation_splits_the_ortho_stage_as_its_wall_time():
    ex = extrapolate(stages(), 12, 16, 6, 2, 6, 2300.0, 0.6, 0.25, key="cpu_s")
    ratio = 19780.0 * 9200.0 / (6900.0 * 4025.0)
    share = 6.0 / 18.0
    assert ex["stages"]["ortho"] == pytest.approx(round(36.0 * ((1 - share) * 100 / 12 + share * ratio), 1))
    without = extrapolate(stages(split=False), 12, 16, 6, 2, 6, 2300.0, 0.6, 0.25, key="wall_s")
    assert without["stages"]["ortho"] == pytest.approx(18.0 * 100 / 12)  # no split: linear in the photos


def test_ortho_split_from_the_progress_lines():
    stamped = [(0.5, "reading"), (2.0, "[  1.0 %] orthophoto of 1001"), (5.0, "[ 50.0 %] orthophoto of 1002"),
               (9.0, "[ 80.0 %] mosaic"), (11.0, "[ 99.0 %] seamlines"), (11.5, "ortho: GSD 0.15 m")]
    assert ortho_split(stamped, 12.0) == {"startup_s": 2.0, "photo_s": [3.0, 4.0], "photos_s": 7.0,
                                          "mosaic_s": 3.0, "photos": 2}
    # stopped before the mosaic: the photos finished only (the last one, unfinished, is not counted)
    assert ortho_split(stamped[:3], 6.0) == {"startup_s": 2.0, "photo_s": [3.0]}


def test_a_stopped_ortho_stage_extrapolates_its_finished_photos_and_says_it_is_a_lower_bound():
    st = stages(split=False)
    st["ortho"].update(timed_out=True, split={"startup_s": 2.0, "photo_s": [3.0, 5.0]})
    ex = extrapolate(st, 12, 16, 6, 2, 6, 2300.0, 0.6, 0.25, key="wall_s")
    assert ex["lower_bound"] and ex["stages"]["ortho"] == pytest.approx(2.0 + 4.0 * 100)
    cpu = extrapolate(st, 12, 16, 6, 2, 6, 2300.0, 0.6, 0.25, key="cpu_s")
    assert cpu["stages"]["ortho"] == pytest.approx(36.0 / 18.0 * 4.0 * 100)  # the stage's CPU per wall second


def test_tie_models_from_the_summary_line(tmp_path):
    summary = "96 tie points (cv2); 40 rows kept; per model: min 6; across strips: 9 pairs, min 2"
    assert tie_models(tmp_path, GEO, summary) == (10 + 9, 9)
