"""The tie-point selection on its own (``tie_select``: pure, no scans): the von Gruber grid of a
model and of a pair across strips along its overlap's own axes, N from 6 to 100, the next
candidate when one fails, and the empty areas with their reasons."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aerotri_core.errors import InputError
from aerotri_core.measure.tie_refine import TiePoint
from aerotri_core.measure.tie_select import grid_shape, plan, select
from aerotri_core.measure.tie_tracks import Track
from aerotri_core.measure.ties import TieRequest, match_tie_points


def model_tracks(angle_deg: float = 0.0, n: int = 60, seed: int = 1) -> list[Track]:
    """Tracks over a model's overlap on photo "a": 92 mm along the flight × 230 mm across it, the
    flight at ``angle_deg`` to the photo's x axis; "b" sees them shifted by the base."""
    rng = np.random.default_rng(seed)
    uv = np.column_stack([rng.uniform(-46, 46, n), rng.uniform(-115, 115, n)])
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    rot = np.array([[c, -s], [s, c]])
    xy = uv @ rot.T + rot @ [46.0, 0.0]
    return [Track({"a": p, "b": p - rot @ [92.0, 0.0]}, 1.0) for p in xy]


@pytest.mark.parametrize("angle", [0.0, 90.0, 37.0])
def test_the_grid_follows_the_overlap_whatever_the_flight_direction(angle):
    tracks = model_tracks(angle)
    targets = plan(("a", "b"), False, tracks, 6)
    assert len(targets) == 6 and {t.area for t in targets} == {(i, k) for i in range(3) for k in range(2)}
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    along = np.array([c, s])  # the flight direction on photo a
    centres = np.array([t.xy_mm for t in targets])
    across = centres @ np.array([-s, c])
    # three rows across the flight (the long side, 230 mm), two columns along it (the principal points;
    # the grid's axes are the tracks' principal axes: within a few degrees of the overlap's)
    a = np.sort(centres @ along)
    assert np.ptp(across) > 150 and a[3] - a[2] > 40 and a[2] - a[0] < 30 and a[5] - a[3] < 30
    assert all(t.candidates for t in targets)


@pytest.mark.parametrize("n, shape", [(6, (3, 2)), (7, (3, 3)), (100, (3, 34))])
def test_n_from_6_to_100_is_a_grid_of_3_by_n_over_3(n, shape):
    assert grid_shape(n, False) == shape
    assert grid_shape(n, True) == (math.ceil(n / 3), 1)  # across strips: ⌈N/3⌉ along the overlap
    targets = plan(("a", "b"), False, model_tracks(n=400), n)
    assert len(targets) == shape[0] * shape[1]


def test_a_failing_candidate_is_replaced_and_empty_areas_say_why():
    every = model_tracks(n=80)
    # the pair's matches cover the overlap, but no track is left in its upper part (water): those
    # areas have no match
    tracks = [t for t in every if t.xy_mm["a"][1] < 40]
    targets = plan(("a", "b"), False, tracks, 6, overlap_mm=np.array([t.xy_mm["a"] for t in every]))
    first = {t.candidates[0] for t in targets if t.candidates}
    calls = []

    def refine(ti: int) -> TiePoint | None:
        calls.append(ti)
        if ti in first:  # the best candidate of every area fails: the next one is taken
            return None
        return TiePoint("", dict(tracks[ti].xy_mm), "a", 0.9, 0.05)

    points, gaps = select(targets, refine, lambda photo, xy: np.asarray(xy, float))
    assert len(calls) == len(set(calls))  # each track refined once at most
    taken = [next(i for i, t in enumerate(tracks) if np.allclose(t.xy_mm["a"], p.xy_px["a"])) for p in points]
    assert points and not set(taken) & first  # every point is a replacement of its area's first candidate
    for t in targets:
        if len(t.candidates) >= 2:  # an area with a second candidate is filled (by its own or a neighbour's point)
            assert not any(g.area == t.area for g in gaps), t.area
    assert {g.reason for g in gaps} <= {"no match", "not refined"}
    assert any(g.reason == "no match" and g.xy_mm[1] > 60 for g in gaps)
    assert not any(g.reason == "no match" and g.xy_mm[1] < 0 for g in gaps)


def test_per_model_outside_6_to_100_is_an_error():
    for n in (5, 101):
        with pytest.raises(InputError, match="per_model must be from 6"):
            match_tie_points(TieRequest("nowhere.toml", per_model=n))


def test_the_table_merge_keeps_a_person_and_the_automatic_control(tmp_path):
    """measure ties replaces only its own earlier rows: a person's rows and the image rows of the
    automatic control (measure control: control rows with source = auto) stay exactly."""
    import csv
    import shutil
    from pathlib import Path

    from aerotri_core.measure.scans import read_scan_project
    from aerotri_core.measure.ties import merge_table

    src = Path(__file__).resolve().parents[2] / "resources" / "sample"
    d = tmp_path / "p"
    shutil.copytree(src, d)
    with open(d / "control.csv", newline="") as f:
        control = list(csv.DictReader(f))
    auto_point = control[0]["point"]
    cols = list(control[0].keys()) + ["source"]
    with open(d / "control.csv", "w", newline="") as f:
        w = csv.DictWriter(f, cols)
        w.writeheader()
        for r in control:
            w.writerow({**r, "source": "auto" if r["point"] == auto_point else ""})
    with open(d / "image_points.csv", newline="") as f:
        ip = list(csv.DictReader(f))
    person = ip[-1]["point"]
    rows = [{**r, "source": "auto" if r["point"] == auto_point else ""} for r in ip if r["point"] != person]
    rows += [{**r, "source": "manual"} for r in ip if r["point"] == person]
    old_tie = {"photo": ip[0]["photo"], "point": "T1", "x": "1.0", "y": "2.0", "source": "auto"}
    with open(d / "image_points.csv", "w", newline="") as f:
        w = csv.DictWriter(f, list(ip[0].keys()) + ["source"])
        w.writeheader()
        w.writerows(rows + [old_tie])
    project = read_scan_project(d / "project.toml")
    a, b = sorted({r["photo"] for r in ip})[:2]
    new = TiePoint("", {a: np.array([5.0, 6.0]), b: np.array([7.0, 8.0])}, a, 0.9, 0.05)
    merge_table(project, TieRequest(d / "project.toml"), [new])
    with open(d / "image_points.csv", newline="") as f:
        after = list(csv.DictReader(f))
    kept = [r for r in after if r["point"] != new.point]
    assert [tuple(r.values()) for r in kept] == [tuple(r.values()) for r in rows]  # cell for cell, T1 gone
    assert sum(1 for r in after if r["point"] == auto_point) == sum(1 for r in ip if r["point"] == auto_point)
    assert [r["source"] for r in after if r["point"] == new.point] == ["auto", "auto"]
