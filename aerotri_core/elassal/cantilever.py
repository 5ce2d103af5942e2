"""Strip formation: relative orientation of each successive pair, model coordinates, and the
cantilever assembly of section 3 of the paper.

The first photo's ω, φ are zero; its κ is the multiple of 90° nearest the flight direction
(the paper takes κ = 0 for a strip flown along photo x; taking the flight direction from
the image motion lets any flight direction work, κ ≈ 90° included): the strip's x axis is
the first photo's x, y or −x, −y axis, whichever is nearest the flight, and ``models.csv``
shows a textbook dependent relative orientation. b_x of the first
model is set from the flying height so that strip units are close to metres. Each later
model holds the left camera's rotation from the model before (rotations chained), and its
scale (b_x) is chosen so that the elevations of the points common to both models agree.

All the strips of a block are formed together (``assemble_strips``): the chaining makes the
models of one strip sequential, so the k-th models of all strips are relatively oriented as
one batch (``relative.orient_models``), and the model coordinates, scale transfer and point
means are computed for all models at once, as grouped array operations over the rows of
their common points.

A model that shares no point with the model before it cannot take over its scale (the
cantilever breaks there). ``split_at_gaps`` cuts such a strip into sections, each formed as a
strip of its own from its first model on (its scale again from the flying height), to be
oriented absolutely on its own control and tie points; ``assemble`` itself raises there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import Cancelled, SolutionError
from ..geometry import rotation
from . import relative
from .intersect import intersect_rays, parallel_error


@dataclass
class PhotoObs:
    """Refined observations of one photo: point id → row in ``xy_mm``."""

    photo: str
    focal_length_mm: float
    points: np.ndarray  # (n,) str, sorted
    xy_mm: np.ndarray  # (n, 2)


@dataclass
class Model:
    left: str
    right: str
    points: np.ndarray  # (n,) ids
    ro: relative.RelativeOrientation
    scale: float  # the b_x of this model in strip units
    xyz_strip: np.ndarray  # (n, 3) model points in strip coordinates
    parallax_um: np.ndarray  # (n,) the shortest distance between the rays, at photo scale
    scale_discrepancy_m: float  # RMS elevation difference of the common points after scaling
    n_common: int  # points shared with the model before (scale transfer)
    xy_discrepancy_m: float  # RMS planimetric difference of those points


@dataclass
class StripSolution:
    """An assembled strip in strip coordinates: cameras, rotations and points."""

    name: str
    photos: list[str]
    centres: np.ndarray  # (P, 3) projection centres
    rotations: np.ndarray  # (P, 3, 3) R_image_from_strip
    models: list[Model]
    point_ids: np.ndarray  # (N,)
    points: np.ndarray  # (N, 3) mean of the models' determinations
    n_photos: np.ndarray  # (N,) photos in which each point was measured
    warnings: list[str] = field(default_factory=list)
    section_of: str = ""  # a section of this strip (``split_at_gaps``); "": the whole strip ``name``


def _common(a: PhotoObs, b: PhotoObs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ids, ia, ib = np.intersect1d(a.points, b.points, assume_unique=True, return_indices=True)
    return ids, ia, ib


def flight_kappa(left: PhotoObs, right: PhotoObs) -> float:
    """κ of the first photo that puts the strip x axis along the flight.

    Images move against the flight: the flight direction in photo axes is −mean(x'' − x').
    With A' = A_κ, the model x axis is A'ᵀ(1, 0, 0) = (cos κ, −sin κ, 0) in photo axes.
    """
    ids, ia, ib = _common(left, right)
    if len(ids) == 0:
        raise SolutionError(f"photos {left.photo!r} and {right.photo!r} share no points")
    d = -(right.xy_mm[ib] - left.xy_mm[ia]).mean(axis=0)
    return float(np.arctan2(-d[1], d[0]))


def strip_kappa(flight_kappa_rad: float) -> float:
    """κ of the first photo: the multiple of 90° nearest the flight direction (0 for a strip flown
    along photo x, as in the paper's examples), so that the first model is a textbook dependent
    relative orientation (left photo ω = φ = 0, κ = 0 when flown along x)."""
    return float(np.round(flight_kappa_rad / (np.pi / 2)) * (np.pi / 2))


@dataclass
class StripObs:
    """A strip to form: the refined observations of its photos in flight order, its height above ground."""

    name: str
    obs: list[PhotoObs]
    flying_above_ground_m: float
    section_of: str = ""  # the strip this is a section of (``split_at_gaps``); "": a whole strip


def split_at_gaps(strips: list[StripObs]) -> tuple[list[StripObs], list[str]]:
    """The strips cut at every model that shares no point with the model before (no point in the
    triple overlap of its three photos): the scale cannot be carried across, so the strip is
    formed in sections, the next one starting with that model (its left photo is the last photo
    of the section before, in both). A strip's first section keeps its name, the next ones are
    ``"{name}/2"``, ``"{name}/3"``, … with ``section_of`` the strip's name. Returns the sections
    and one message per cut."""
    t = _model_table(strips)
    cur, _ = _triple_overlap(t, np.ones(len(t.left), bool))
    n_common = np.bincount(t.model[cur], minlength=len(t.left))
    gaps = np.flatnonzero((t.k > 0) & (n_common == 0))
    if not gaps.size:
        return list(strips), []
    used = {st.name for st in strips}
    out: list[StripObs] = []
    notes: list[str] = []
    for s, st in enumerate(strips):
        cuts = [int(t.k[m]) for m in gaps if t.strip[m] == s]  # model k: photos k, k + 1
        if not cuts:
            out.append(st)
            continue
        starts = [0] + cuts
        ends = cuts + [len(st.obs) - 1]
        names = [st.name]
        for k in range(2, len(starts) + 1):
            name = f"{st.name}/{k}"
            while name in used:
                name += "'"
            used.add(name)
            names.append(name)
        for name, a, b in zip(names, starts, ends):
            out.append(StripObs(name, st.obs[a:b + 1], st.flying_above_ground_m, st.name))
        for c, name in zip(cuts, names[1:]):
            notes.append(f"strip {st.name!r}, model {st.obs[c].photo}-{st.obs[c + 1].photo}: no point is common "
                         f"with the previous model ({st.obs[c - 1].photo}-{st.obs[c].photo}); the strip is formed "
                         f"in sections from there on ({name!r} from photo {st.obs[c].photo}), each oriented on its "
                         "own control and tie points")
    return out, notes


def assemble(name: str, obs: list[PhotoObs], flying_above_ground_m: float,
             cancel=None, progress=None) -> StripSolution:
    """Form and assemble a strip from the refined observations of its photos in flight order."""
    return assemble_strips([StripObs(name, obs, flying_above_ground_m)], cancel, progress)[0]


def assemble_strips(strips: list[StripObs], cancel=None, progress=None) -> list[StripSolution]:
    """Form and assemble every strip (``assemble`` for each), the strips' models solved together.

    The errors are ``assemble``'s, strip after strip: the first strip that cannot be formed
    raises the SolutionError it raises alone, naming the strip and the model.

    :param cancel: called before each batch of models; True raises Cancelled.
    :param progress: ``progress(fraction, message)`` after each batch.
    """
    table = _model_table(strips)
    failed: list[SolutionError | None] = [_strip_error(st) for st in strips]
    kappa0 = np.zeros(len(strips))
    for s, st in enumerate(strips):
        if failed[s] is None:
            try:
                kappa0[s] = strip_kappa(flight_kappa(st.obs[0], st.obs[1]))
            except SolutionError as exc:
                failed[s] = exc
    a_first = rotation.matrix(np.zeros(len(strips)), np.zeros(len(strips)), kappa0).reshape(-1, 3, 3)
    chain = _orient_chains(strips, table, a_first, kappa0, failed, cancel, progress)
    geo = _model_geometry(strips, table, chain, a_first)
    for s in range(len(strips)):
        error = failed[s] or geo.first_error(s, table) or chain.errors[s]
        if error is not None:
            raise error
    row_ids = table.ids[table.code]
    return [_strip_solution(st, s, table, row_ids, chain, geo, a_first[s]) for s, st in enumerate(strips)]


def _strip_error(st: StripObs) -> SolutionError | None:
    if len(st.obs) < 2:
        return SolutionError(f"strip {st.name!r}: {len(st.obs)} photo(s); a strip needs at least 2")
    return None


@dataclass
class _Models:
    """The models of a block as the rows of their common points: model m has rows
    ``start[m]:start[m + 1]``, in point-id order; models strip after strip, in flight order."""

    strip: np.ndarray  # (M,) index of the model's strip
    k: np.ndarray  # (M,) place in its strip (0: the first model)
    first: np.ndarray  # (S,) index of each strip's first model
    n_models: np.ndarray  # (S,) models of each strip
    left: list[str]  # (M,) left photo
    right: list[str]  # (M,) right photo
    labels: list[str]  # (M,) "strip 'S1', model 1001-1002": the name in the model's errors
    start: np.ndarray  # (M + 1,) row offsets
    model: np.ndarray  # (R,) model of each row
    code: np.ndarray  # (R,) point of each row: index into ``ids``
    ids: np.ndarray  # (U,) the point ids of the block, sorted
    q_left: np.ndarray  # (R, 3) image vectors (x, y, −f) on the left photo, mm
    q_right: np.ndarray  # (R, 3) on the right photo
    f_left_mm: np.ndarray  # (M,) focal length of the left photo
    photo_start: np.ndarray  # (S + 1,) offsets of each strip's photos in the block's photos (G of them)
    photo_rows: np.ndarray  # (G + 1,) offsets of each photo's observations in ``photo_code``
    photo_code: np.ndarray  # (Σ observations,) point of each observation of each photo

    def rows(self, m: int) -> slice:
        return slice(int(self.start[m]), int(self.start[m + 1]))


def _model_table(strips: list[StripObs]) -> _Models:
    """The common points of every pair of successive photos of every strip (``_common`` of each)."""
    photos = [o for st in strips for o in st.obs]
    n_obs = np.array([len(o.points) for o in photos], dtype=int)
    photo_of_row = np.repeat(np.arange(len(photos)), n_obs)
    all_ids = np.concatenate([np.asarray(o.points) for o in photos]) if photos else np.zeros(0, dtype=str)
    xy = np.concatenate([np.asarray(o.xy_mm, dtype=float).reshape(-1, 2) for o in photos]) if photos \
        else np.zeros((0, 2))
    f_photo = np.array([o.focal_length_mm for o in photos], dtype=float)
    ids, code = np.unique(all_ids, return_inverse=True)
    code = code.reshape(-1).astype(np.int64)
    n_photos = np.array([len(st.obs) for st in strips], dtype=int)
    photo_start = np.r_[0, np.cumsum(n_photos)].astype(int)
    is_first, is_last = np.zeros(len(photos), bool), np.zeros(len(photos), bool)
    is_first[photo_start[:-1][n_photos > 0]] = True
    is_last[photo_start[1:][n_photos > 0] - 1] = True
    # the observations of photo g and of photo g + 1 (same strip), matched on (g, point)
    n_codes = np.int64(max(len(ids), 1))
    rows_l = np.flatnonzero(~is_last[photo_of_row])
    rows_r = np.flatnonzero(~is_first[photo_of_row])
    _, il, ir = np.intersect1d(photo_of_row[rows_l] * n_codes + code[rows_l],
                               (photo_of_row[rows_r] - 1) * n_codes + code[rows_r],
                               assume_unique=True, return_indices=True)
    rows_l, rows_r = rows_l[il], rows_r[ir]
    model_of_photo = np.cumsum(~is_last) - 1  # the model a photo is the left photo of
    model = model_of_photo[photo_of_row[rows_l]]
    n_models = np.maximum(n_photos - 1, 0)
    n_total = int(n_models.sum())
    left_photo = np.flatnonzero(~is_last)  # (M,) in model order
    strip_of_model = np.repeat(np.arange(len(strips)), n_models)
    first = np.r_[0, np.cumsum(n_models)[:-1]].astype(int) if len(strips) else np.zeros(0, int)
    left = [photos[g].photo for g in left_photo.tolist()]
    right = [photos[g + 1].photo for g in left_photo.tolist()]
    counts = np.bincount(model, minlength=n_total)
    return _Models(
        strip=strip_of_model, k=np.arange(n_total) - first[strip_of_model], first=first, n_models=n_models,
        left=left, right=right,
        labels=[f"strip {strips[s].name!r}, model {a}-{b}" for s, a, b in zip(strip_of_model.tolist(), left, right)],
        start=np.r_[0, np.cumsum(counts)].astype(int), model=model, code=code[rows_l], ids=ids,
        q_left=np.column_stack([xy[rows_l], -f_photo[photo_of_row[rows_l]]]),  # relative.image_vectors
        q_right=np.column_stack([xy[rows_r], -f_photo[photo_of_row[rows_r]]]),
        f_left_mm=f_photo[left_photo], photo_start=photo_start, photo_rows=np.r_[0, np.cumsum(n_obs)].astype(int),
        photo_code=code,
    )


@dataclass
class _Chains:
    """The relative orientations of the models, strip after strip (rotations chained)."""

    angles_rad: np.ndarray  # (M, 3)
    b: np.ndarray  # (M, 3)
    a_right: np.ndarray  # (M, 3, 3) R_image_from_strip of the right camera
    iterations: np.ndarray  # (M,)
    rms_f: np.ndarray  # (M,)
    corrections: list[list[float]]  # (M,)
    n_oriented: np.ndarray  # (S,) models oriented before the strip's first failure
    errors: list[SolutionError | None]  # (S,) the strip's first relative-orientation error


def _orient_chains(strips: list[StripObs], t: _Models, a_first: np.ndarray, kappa0: np.ndarray,
                   failed: list[SolutionError | None], cancel, progress) -> _Chains:
    """Model k of every strip, k = 0, 1, …: one batch each, started from and holding model k − 1's
    right camera (the first model: A' = A_κ of ``strip_kappa``, started there)."""
    n_total, n_strips = len(t.left), len(strips)
    out = _Chains(np.full((n_total, 3), np.nan), np.full((n_total, 3), np.nan), np.full((n_total, 3, 3), np.nan),
                  np.zeros(n_total, dtype=int), np.full(n_total, np.nan), [[] for _ in range(n_total)],
                  np.zeros(n_strips, dtype=int), [None] * n_strips)
    alive = np.array([e is None for e in failed], dtype=bool)
    a_left = a_first.copy()
    start = np.column_stack([np.zeros(n_strips), np.zeros(n_strips), kappa0])
    steps = int(t.n_models.max(initial=0))
    counts = np.diff(t.start)
    for k in range(steps):
        if cancel is not None and cancel():
            raise Cancelled("cancelled during relative orientation")
        sel = np.flatnonzero(alive & (t.n_models > k))
        if not sel.size:
            break
        mids = t.first[sel] + k
        n = counts[mids]
        rows = t.start[mids][:, None] + np.arange(int(n.max(initial=0)))[None, :]
        rows = np.where(rows < t.start[mids + 1][:, None], rows, 0)  # padding rows: orient_models zeroes them
        q_l = t.q_left[rows] if len(t.q_left) else np.zeros(rows.shape + (3,))
        q_r = t.q_right[rows] if len(t.q_right) else np.zeros(rows.shape + (3,))
        ro = relative.orient_models(q_l, q_r, n, a_left[sel], [t.labels[m] for m in mids], 1.0, start[sel])
        ok = np.array([e is None for e in ro.errors], dtype=bool)
        for j in np.flatnonzero(~ok):
            out.errors[sel[j]] = ro.errors[j]
            alive[sel[j]] = False
        good, done = mids[ok], sel[ok]
        out.angles_rad[good], out.b[good] = ro.angles_rad[ok], ro.b[ok]
        out.iterations[good], out.rms_f[good] = ro.iterations[ok], ro.rms_f[ok]
        for m, j in zip(good.tolist(), np.flatnonzero(ok).tolist()):
            out.corrections[m] = ro.corrections[j]
        out.a_right[good] = rotation.matrix(*ro.angles_rad[ok].T)
        a_left[done] = out.a_right[good]  # rotations chained: O' of the next model is O'' of this one
        start[done] = ro.angles_rad[ok]
        out.n_oriented[done] = k + 1
        if progress is not None:
            progress((k + 1) / steps, f"{len(sel)} strip(s): model {k + 1} of {steps}")
    return out


@dataclass
class _Geometry:
    """Model coordinates (eqs. 11–15), scale transfer and the checks of every oriented model."""

    oriented: np.ndarray  # (M,) bool
    xyz_strip: np.ndarray  # (R, 3) model points in strip coordinates
    parallax_um: np.ndarray  # (R,)
    scale: np.ndarray  # (M,) b_x of each model in strip units
    centres: np.ndarray  # (M + S, 3): each strip's n_models + 1 projection centres, strip after strip
    n_common: np.ndarray  # (M,)
    disc_m: np.ndarray  # (M,)
    xy_disc_m: np.ndarray  # (M,)
    n_parallel: np.ndarray  # (M,)
    behind: np.ndarray  # (R,) bool
    median_miss: np.ndarray  # (M,)
    failing: np.ndarray  # (M,) bool: an oriented model that fails one of the checks (``_error``)

    def first_error(self, s: int, t: _Models) -> SolutionError | None:
        """The error ``assemble`` raises at strip s's first model that fails a check after its
        relative orientation, in ``assemble``'s order of the checks; None if none fails."""
        bad = np.flatnonzero(self.failing[int(t.first[s]):int(t.first[s] + t.n_models[s])])
        return self._error(int(t.first[s] + bad[0]), t) if bad.size else None

    def _error(self, m: int, t: _Models) -> SolutionError | None:
        label, rows = t.labels[m], t.rows(m)
        if self.n_parallel[m]:
            return parallel_error(label, int(self.n_parallel[m]))
        behind = self.behind[rows]
        if behind.any():
            ids = t.ids[t.code[rows]][behind]
            return SolutionError(
                f"{label}: the rays of point(s) {', '.join(ids[:5].tolist())} meet behind the cameras; "
                "check the focal length, the photo order and the image coordinate units"
            )
        if self.median_miss[m] > 0.01:  # rays miss by more than 1 % of their length: not a stereo model
            return SolutionError(
                f"{label}: the rays miss each other by {self.median_miss[m] * 100:.1f} % of their length after "
                "relative orientation; the focal length, the tilts or the point ids are wrong"
            )
        if t.k[m] > 0 and self.n_common[m] == 0:
            return SolutionError(
                f"{label}: no point is common with the previous model ({t.left[m - 1]}-{t.right[m - 1]}); "
                "the scale cannot be carried (points in the triple overlap are needed)"
            )
        scale = float(self.scale[m])
        if not np.isfinite(scale) or scale <= 0:
            return SolutionError(f"{label}: the model scale cannot be determined (got {scale})")
        return None


def _model_geometry(strips: list[StripObs], t: _Models, chain: _Chains, a_first: np.ndarray) -> _Geometry:
    n_total, n_rows = len(t.left), len(t.model)
    oriented = t.k < chain.n_oriented[t.strip]
    a_left = np.where((t.k == 0)[:, None, None], a_first[t.strip], np.roll(chain.a_right, 1, axis=0))
    rows = np.flatnonzero(oriented[t.model])
    m_row = t.model[rows]
    nan3 = np.full((n_rows, 3), np.nan)
    xyz, gap, lam, mu = nan3.copy(), nan3.copy(), np.full(n_rows, np.nan), np.full(n_rows, np.nan)
    p_l = np.einsum("ri,rij->rj", t.q_left[rows], a_left[m_row])  # eq. 9.1, rows of A'ᵀ q'
    p_r = np.einsum("ri,rij->rj", t.q_right[rows], chain.a_right[m_row])  # eq. 9.2
    inter, parallel = intersect_rays(chain.b[m_row], p_l, p_r)  # eqs. 11–15, with b_x = 1
    xyz[rows], gap[rows], lam[rows], mu[rows] = inter.xyz, inter.gap, inter.lam, inter.mu
    n_parallel = np.bincount(m_row[parallel], minlength=n_total)
    depth = np.full(n_rows, np.nan)
    depth[rows] = 0.5 * (inter.lam * np.linalg.norm(p_l, axis=1) + inter.mu * np.linalg.norm(p_r, axis=1))
    behind = (lam <= 0) | (mu <= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        miss = np.linalg.norm(gap, axis=1) / depth  # the shortest segment over the ray length
        parallax_um = miss * t.f_left_mm[t.model] * 1000.0
    median_miss = np.full(n_total, np.nan)
    median_miss[oriented] = _group_median(miss, t.start, np.flatnonzero(oriented))
    # scale: the first model's from the flying height, each later one's from the elevations of the
    # points it shares with the model before (least squares), as a factor on that model's scale
    cur, prev = _triple_overlap(t, oriented)
    n_common = np.bincount(t.model[cur], minlength=n_total)
    z_model = xyz[cur, 2]
    z_prev = xyz[prev, 2] - chain.b[t.model[prev], 2]  # from O'' of the model before, in its units
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = (np.bincount(t.model[cur], weights=z_prev * z_model, minlength=n_total)
                  / np.bincount(t.model[cur], weights=z_model * z_model, minlength=n_total))
    first = np.flatnonzero(oriented & (t.k == 0))  # b_x from the flying height: the median depth is the height
    heights = np.array([st.flying_above_ground_m for st in strips], dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        factor[first] = heights[t.strip[first]] / _group_median(-xyz[:, 2], t.start, first)
    scale = np.full(n_total, np.nan)
    centres = []
    for s in range(len(strips)):
        ms = slice(int(t.first[s]), int(t.first[s] + chain.n_oriented[s]))
        scale[ms] = np.cumprod(factor[ms])
        steps = scale[ms, None] * chain.b[ms]
        c = np.zeros((int(t.n_models[s]) + 1, 3))  # O' of the first model at the strip origin
        c[1:1 + len(steps)] = np.cumsum(steps, axis=0)  # each next O' = O' + scale · b
        centres.append(c)
    origin = np.concatenate([c[:-1] for c in centres]) if n_total else np.zeros((0, 3))  # O' of each model
    xyz_strip = origin[t.model] + scale[t.model, None] * xyz
    # the elevations of the common points after scaling: RMS differences
    resid_z = (xyz_strip[prev, 2] - origin[t.model[cur], 2]) - scale[t.model[cur]] * z_model
    resid_xy = (xyz_strip[prev, :2] - origin[t.model[cur], :2]) - scale[t.model[cur], None] * xyz[cur, :2]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = np.sqrt(np.bincount(t.model[cur], weights=resid_z**2, minlength=n_total) / n_common)
        xy_disc = np.sqrt(np.bincount(t.model[cur], weights=np.sum(resid_xy**2, axis=1), minlength=n_total) / n_common)
    disc[t.k == 0], xy_disc[t.k == 0] = np.nan, np.nan
    n_behind = np.bincount(t.model[behind], minlength=n_total)
    failing = oriented & ((n_parallel > 0) | (n_behind > 0) | (median_miss > 0.01) | ((t.k > 0) & (n_common == 0))
                          | ~(np.isfinite(scale) & (scale > 0)))
    return _Geometry(oriented, xyz_strip, parallax_um, scale, np.concatenate(centres) if centres else np.zeros((0, 3)),
                     n_common, disc, xy_disc, n_parallel, behind, median_miss, failing)


def _triple_overlap(t: _Models, oriented: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows (cur, prev) of the points each model shares with the model before in its strip, in id order."""
    n_codes = np.int64(max(len(t.ids), 1))
    has_prev = oriented & (t.k > 0)
    has_next = oriented & np.r_[has_prev[1:], False]
    rows_c = np.flatnonzero(has_prev[t.model])
    rows_p = np.flatnonzero(has_next[t.model])
    _, ic, ip = np.intersect1d(t.model[rows_c].astype(np.int64) * n_codes + t.code[rows_c],
                               (t.model[rows_p].astype(np.int64) + 1) * n_codes + t.code[rows_p],
                               assume_unique=True, return_indices=True)
    return rows_c[ic], rows_p[ip]


def _group_median(values: np.ndarray, start: np.ndarray, models: np.ndarray) -> np.ndarray:
    """np.median of ``values[start[m]:start[m + 1]]`` for each model m of ``models`` (NaN if any is NaN).

    The values of all the models sorted at once (by model, then value): the median is the middle
    value, or the mean of the two middle values, as ``np.median`` takes it.
    """
    n = start[models + 1] - start[models]
    offset = np.r_[0, np.cumsum(n)[:-1]].astype(int)
    group = np.repeat(np.arange(len(models)), n)
    v = values[np.arange(int(n.sum())) - np.repeat(offset - start[models], n)]
    ordered = v[np.lexsort((v, group))]
    lo, hi = offset + np.maximum(n - 1, 0) // 2, offset + n // 2
    ok = (n > 0) & (np.bincount(group, weights=np.isnan(v), minlength=len(models)) == 0)
    out = np.full(len(models), np.nan)
    out[ok] = 0.5 * (ordered[lo[ok]] + ordered[hi[ok]])
    return out


def _strip_solution(st: StripObs, s: int, t: _Models, row_ids: np.ndarray, chain: _Chains, geo: _Geometry,
                    a_first: np.ndarray) -> StripSolution:
    first, n = int(t.first[s]), int(t.n_models[s])
    models = []
    for m in range(first, first + n):
        r = t.rows(m)
        ro = relative.RelativeOrientation(chain.angles_rad[m].copy(), chain.b[m].copy(), int(chain.iterations[m]),
                                          float(chain.rms_f[m]), chain.corrections[m])
        models.append(Model(t.left[m], t.right[m], row_ids[r], ro, float(geo.scale[m]), geo.xyz_strip[r],
                            geo.parallax_um[r], float(geo.disc_m[m]), int(geo.n_common[m]), float(geo.xy_disc_m[m])))
    rows = slice(int(t.start[first]), int(t.start[first + n]))
    codes, points = _mean_points(t.code[rows], geo.xyz_strip[rows])
    photos = slice(int(t.photo_rows[t.photo_start[s]]), int(t.photo_rows[t.photo_start[s + 1]]))
    seen = np.bincount(t.photo_code[photos], minlength=len(t.ids))  # photos in which each point was measured
    centres = geo.centres[first + s:first + s + n + 1]
    rotations = np.concatenate([a_first[None], chain.a_right[first:first + n]])
    return StripSolution(st.name, [o.photo for o in st.obs], centres, rotations, models, t.ids[codes], points,
                         seen[codes], section_of=st.section_of)


def _mean_points(code: np.ndarray, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean of the models' determinations of each point: (point codes, sorted; (N, 3) means)."""
    codes, inv = np.unique(code, return_inverse=True)
    counts = np.bincount(inv, minlength=len(codes))
    sums = np.column_stack([np.bincount(inv, weights=xyz[:, j], minlength=len(codes)) for j in range(3)])
    return codes, sums / counts[:, None]
