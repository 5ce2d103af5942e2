"""The stages before the bundle run over all models and photos at once: each result is the one
of the model (photo, strip) computed alone, to rounding, and so is each error."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from aerotri_core import pipeline as pl
from aerotri_core.elassal import cantilever, relative
from aerotri_core.elassal.cantilever import PhotoObs, StripObs
from aerotri_core.errors import SolutionError
from aerotri_core.geometry import rotation
from aerotri_core.imaging import refine as rf
from aerotri_core.project import read_project
from aerotri_core.simulation.simulate import SimOptions, simulate

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "resources" / "sample" / "project.toml"
RNG = np.random.default_rng(20270114)


def _strips_of(path: Path) -> list[tuple[StripObs, cantilever.StripSolution]]:
    """Every strip of a project formed by the pipeline, with the observations it was formed from."""
    project = read_project(path)
    refined = rf.refine(project)
    solved = pl.form_strips(project, refined, pl.Progress(None, None))
    return [(StripObs(s.name, pl.photo_observations(project, refined, s.photos), s.flying_height_m - s.ground_height_m),
             st) for s, st in zip(project.strips, solved)]


@pytest.fixture(scope="module")
def block_3x8(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("block_3x8")
    return simulate(SimOptions(n_photos=8, n_strips=3, noise_um=3.0, seed=11), d).project_path


def _check_every_model_against_orient(strips) -> int:
    """Each model of each assembled strip oriented again alone by ``relative.orient``, from the same
    left rotation and start values: the same elements, iterations and residuals. Returns the count."""
    n = 0
    for so, st in strips:
        obs = so.obs
        kappa0 = cantilever.strip_kappa(cantilever.flight_kappa(obs[0], obs[1]))
        for k, m in enumerate(st.models):
            left, right = obs[k], obs[k + 1]
            q_l = relative.image_vectors(left.xy_mm[np.searchsorted(left.points, m.points)], left.focal_length_mm)
            q_r = relative.image_vectors(right.xy_mm[np.searchsorted(right.points, m.points)], right.focal_length_mm)
            start = (0.0, 0.0, kappa0) if k == 0 else st.models[k - 1].ro.angles_rad
            ref = relative.orient(q_l, q_r, st.rotations[k], 1.0, start_angles_rad=start, label=f"model {k}")
            assert np.abs(m.ro.angles_rad - ref.angles_rad).max() <= 1e-10, (st.name, m.left)
            assert np.abs(m.ro.b - ref.b).max() <= 1e-10, (st.name, m.left)  # b_x = 1: relative
            assert m.ro.iterations == ref.iterations and len(m.ro.corrections) == len(ref.corrections)
            assert m.ro.rms_f == pytest.approx(ref.rms_f, rel=1e-9, abs=1e-9)
            # chained: the right camera of this model is the left camera of the next
            np.testing.assert_allclose(st.rotations[k + 1], rotation.matrix(*m.ro.angles_rad), rtol=0, atol=1e-15)
            n += 1
    return n


def test_batched_relative_orientation_equals_orient_on_every_model_of_the_sample():
    strips = _strips_of(SAMPLE)
    assert _check_every_model_against_orient(strips) == sum(len(st.models) for _, st in strips) > 0


def test_batched_relative_orientation_equals_orient_on_every_model_of_a_simulated_block(block_3x8):
    assert _check_every_model_against_orient(_strips_of(block_3x8)) == 3 * 7


@pytest.mark.slow
def test_batched_relative_orientation_equals_orient_on_every_model_of_a_30_by_30_block(tmp_path):
    """The size of issue 14's block: 900 digital photos, 870 models oriented 30 at a time."""
    path = simulate(SimOptions(n_photos=30, n_strips=30, camera="digital", noise_um=2.0, seed=3), tmp_path).project_path
    assert _check_every_model_against_orient(_strips_of(path)) == 870


def _pair(n: int, angles_right=(0.02, -0.015, 0.03), by=0.04, bz=-0.02, f=152.0):
    """Image vectors of n points seen from O' (axes of the model) and O'' = O' + (1, by, bz)."""
    pts = np.column_stack([RNG.uniform(-0.4, 1.4, n), RNG.uniform(-0.9, 0.9, n), -1.6 + RNG.uniform(-0.05, 0.05, n)])
    dr = (pts - [1.0, by, bz]) @ rotation.matrix(*angles_right).T
    ql, qr = -f * pts / pts[:, 2:3], -f * dr / dr[:, 2:3]
    ql[:, 2] = qr[:, 2] = -f
    return ql + RNG.normal(0, 0.003, ql.shape) * [1, 1, 0], qr


def test_orient_models_gives_each_model_what_orient_gives_it_alone_result_or_error():
    pairs = [_pair(n) for n in (5, 9, 21, 60)]
    pairs.append(_pair(4))  # too few points
    ql, qr = _pair(12)
    t = np.linspace(-1, 1, 12)
    ql[:, :2] = np.column_stack([60 * t, 5 * t + RNG.normal(0, 0.5, 12)])  # a band 1 mm wide: collinear
    qr[:, :2] = ql[:, :2] + [-90.0, 0.3]
    pairs.append((ql, qr))
    ql, qr = _pair(8)
    ql[3, 0] = np.nan  # not finite
    pairs.append((ql, qr))
    pairs.append(_pair(7, angles_right=(0.3, -0.2, 1.2)))  # far from the start: more iterations
    labels = [f"model {i}-{i + 1}" for i in range(len(pairs))]
    n_max = max(len(q) for q, _ in pairs)
    q_left, q_right = np.full((len(pairs), n_max, 3), 7.0), np.full((len(pairs), n_max, 3), -3.0)  # padding: ignored
    for i, (a, b) in enumerate(pairs):
        q_left[i, :len(a)], q_right[i, :len(b)] = a, b
    a_left = rotation.matrix(*RNG.uniform(-0.02, 0.02, (3, len(pairs))))
    batch = relative.orient_models(q_left, q_right, [len(q) for q, _ in pairs], a_left, labels)
    failed = 0
    for i, (a, b) in enumerate(pairs):
        try:
            ref = relative.orient(a, b, a_left[i], 1.0, label=labels[i])
        except SolutionError as exc:
            failed += 1
            assert str(batch.errors[i]) == str(exc)
            with pytest.raises(SolutionError, match=labels[i]):
                batch.get(i)
            continue
        got = batch.get(i)
        assert batch.errors[i] is None
        assert np.abs(got.angles_rad - ref.angles_rad).max() <= 1e-10
        assert np.abs(got.b - ref.b).max() <= 1e-10
        assert got.iterations == ref.iterations and len(got.corrections) == len(ref.corrections)
        assert got.rms_f == pytest.approx(ref.rms_f, rel=1e-9, abs=1e-9)  # F in mm²: 5 points fit exactly
    assert failed == 3
    assert batch.iterations[-1] > batch.iterations[0]  # each model stopped on its own test


def test_strips_assembled_together_equal_each_strip_assembled_alone(block_3x8):
    together = cantilever.assemble_strips([so for so, _ in _strips_of(block_3x8)])
    for (so, _), st in zip(_strips_of(block_3x8), together):
        alone = cantilever.assemble(so.name, so.obs, so.flying_above_ground_m)
        np.testing.assert_array_equal(st.point_ids, alone.point_ids)
        np.testing.assert_allclose(st.points, alone.points, rtol=1e-12)
        np.testing.assert_allclose(st.centres, alone.centres, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(st.rotations, alone.rotations, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(st.n_photos, alone.n_photos)
        for m, a in zip(st.models, alone.models):
            assert (m.left, m.right, m.n_common, m.ro.iterations) == (a.left, a.right, a.n_common, a.ro.iterations)
            assert m.scale == pytest.approx(a.scale, rel=1e-12)
            np.testing.assert_allclose(m.parallax_um, a.parallax_um, rtol=1e-9, atol=1e-12)


def _starved(obs: list[PhotoObs], k: int, keep: int = 4) -> list[PhotoObs]:
    """Photo k + 1 keeps only ``keep`` of the points it shares with photo k: model k has too few."""
    left, right = obs[k], obs[k + 1]
    shared = np.flatnonzero(np.isin(right.points, left.points))
    sel = np.setdiff1d(np.arange(len(right.points)), shared[keep:])
    kept = PhotoObs(right.photo, right.focal_length_mm, right.points[sel], right.xy_mm[sel])
    return obs[:k + 1] + [kept] + obs[k + 2:]


def _no_triple_overlap(obs: list[PhotoObs], k: int) -> list[PhotoObs]:
    """Photo k + 2 loses the points seen on photos k and k + 1: model k + 1 shares none with model k."""
    a, b, c = obs[k], obs[k + 1], obs[k + 2]
    sel = np.flatnonzero(~np.isin(c.points, np.intersect1d(a.points, b.points)))
    return obs[:k + 2] + [PhotoObs(c.photo, c.focal_length_mm, c.points[sel], c.xy_mm[sel])] + obs[k + 3:]


def test_the_first_strip_that_fails_raises_what_it_raises_alone(block_3x8):
    """Strips are formed together, but the error is the one strip after strip gives: strip 'B'
    fails after its model 2's relative orientation (no triple overlap with model 1) and at model 4
    (too few points), strip 'C' already at its model 1; 'B' comes first, and its model 2 first."""
    a, b0, c = (so for so, _ in _strips_of(block_3x8))
    b = StripObs("B", _starved(_no_triple_overlap(b0.obs, 0), 3), b0.flying_above_ground_m)
    c = StripObs("C", _starved(c.obs, 0), c.flying_above_ground_m)
    model_1, model_3 = f"{b.obs[1].photo}-{b.obs[2].photo}", f"{b.obs[3].photo}-{b.obs[4].photo}"
    with pytest.raises(SolutionError) as alone:
        cantilever.assemble(b.name, b.obs, b.flying_above_ground_m)
    assert str(alone.value).startswith(f"strip 'B', model {model_1}: no point is common with the previous model")
    with pytest.raises(SolutionError) as together:
        cantilever.assemble_strips([a, b, c])
    assert str(together.value) == str(alone.value)
    # without model 2's failure, model 4's: too few points, named
    b_late = StripObs("B", _starved(b0.obs, 3), b0.flying_above_ground_m)
    with pytest.raises(SolutionError, match=rf"strip 'B', model {model_3}: 4 common points; relative orientation"):
        cantilever.assemble_strips([a, b_late, c])
    with pytest.raises(SolutionError, match=r"strip 'C', model .*: 4 common points"):
        cantilever.assemble_strips([a, c])


def _photo_rows(radii_mm: list[float], n: int = 30):
    """Points of several photos (rows photo after photo), photo j's within radius radii_mm[j]."""
    xy, photo = [], []
    for j, r in enumerate(radii_mm):
        ang = RNG.uniform(0, 2 * np.pi, n)
        rad = r * np.sqrt(RNG.uniform(0, 1, n))
        xy.append(np.column_stack([rad * np.cos(ang), rad * np.sin(ang)]))
        photo.append(np.full(n, j))
    return np.concatenate(xy), np.concatenate(photo)


def test_lens_and_radial_inversions_of_many_photos_at_once_are_each_photo_alone():
    """Photos near the centre converge in fewer iterations than photos out to the corners: each
    stops on its own test, so the rows come out bitwise as refined photo by photo."""
    cam = read_project(SAMPLE).cameras[next(iter(read_project(SAMPLE).cameras))]
    cam = type(cam)(**{**vars(cam), "radial_radius_mm": None, "radial_dr_um": None,
                       "radial_k": np.array([1e-4, 4e-8, -2e-12]), "decentering_p": np.array([3e-6, -2e-6])})
    xy, photo = _photo_rows([5.0, 160.0, 40.0, 110.0])
    together = rf._invert_lens(cam, xy, photo)
    for j in range(4):
        np.testing.assert_array_equal(together[photo == j], rf._invert_lens(cam, xy[photo == j]))
    k = np.array([2e-5, 9e-5, 5e-5, 1e-4])
    together = rf._invert_radial_per_photo(xy, lambda r, at: k[photo[at]] * (r + r**3 / 152.0**2), photo)
    for j in range(4):
        alone = rf._invert_radial(xy[photo == j], lambda r, kj=k[j]: kj * (r + r**3 / 152.0**2))
        np.testing.assert_array_equal(together[photo == j], alone)
