"""Which mark is which on a scan: the labelling (orientation) of the marks found.

Marks at the corners and side midpoints of a square look the same in all eight orientations: the
places alone cannot say which one is mark "1". The labellings that put marks at the same places
(a symmetric layout) are decided, in this order, by

1. **given** — the orientation the request gives for the photo;
2. **fit** — the calibrated coordinates: every real layout departs a little from perfect
   symmetry, so the right labelling fits the interior orientation better than its permutations.
   It is taken when its RMS is :data:`FIT_RATIO` times smaller than the next labelling's (at 15 µm
   per pixel e.g. 0.6 µm against 5.7 µm) with at least :data:`FIT_MIN_MARKS` marks;
3. **feature** — an asymmetric feature of the scan: the frame around the format (the data strip,
   a side notch, the frame's own marks) resampled into the photo's mm frame is compared with the
   camera's first decided scan; taken when the best labelling correlates clearly better
   (:data:`FEATURE_MIN_NCC`, :data:`FEATURE_MARGIN`);
4. **content** — the picture: each photo after the first of a strip in the labelling whose
   photo-aligned overview agrees best with its predecessor's (successive photos of a strip overlap
   and are not turned or mirrored against each other);
5. **first** — the operator's choice (``first_orientation``): the first photo of a strip, and any
   photo whose picture does not decide (:data:`CONTENT_MARGIN`).

``marks`` means the layout decided by itself (no other labelling puts marks at the same places).
Every decision comes with a note saying why (``PhotoFiducials.orientation_note``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..imaging.refine import InteriorOrientation, fit_interior
from ..project import Camera
from .fiducial_search import Fine, Hypothesis

FIT_RATIO = 3.0  # the next labelling's RMS must be ≥ 3× the best's: a 3-σ departure from symmetry, not noise
FIT_MIN_MARKS = 5  # an affine (6 parameters) needs a few redundant marks before its RMS tells anything
FIT_FLOOR_PX = 0.01  # the best RMS counts as no less than 1/100 px: below, an exact fit of few marks, not a measure
FEATURE_MIN_NCC = 0.5  # the frame of the right labelling looks like the reference's…
FEATURE_MARGIN = 0.2  # …clearly better than of any other
SAME_SCORE = 0.1  # labellings within this mean correlation of the best are equally good (a turned template)
CONTENT_MARGIN = 0.05  # the picture decides when its best labelling beats the next by this much NCC


@dataclass
class Labelling:
    hypothesis: Hypothesis
    how: str  # marks | given | fit | feature | content | first
    note: str


def same_places(a: Hypothesis, b: Hypothesis, tol_px: float) -> bool:
    """Both hypotheses found the same number of marks, at the same places (any labelling)."""
    pa = a.positions[np.isfinite(a.positions[:, 0])]
    pb = b.positions[np.isfinite(b.positions[:, 0])]
    if len(pa) != len(pb) or not len(pa):
        return False
    d = np.hypot(pa[:, None, 0] - pb[None, :, 0], pa[:, None, 1] - pb[None, :, 1])
    return bool((d.min(axis=1) < tol_px).all())


def symmetric_group(hyps: list[Hypothesis], best: Hypothesis, resolution_mm: float) -> list[Hypothesis]:
    """The labellings that put the marks where ``best`` does and correlate about as well."""
    # places agree within 1 mm on the film or 3 px (the marks of a layout lie tens of mm apart)
    tol = max(3.0, 1.0 / resolution_mm)
    return [h for h in hyps if h.n_found == best.n_found and same_places(h, best, tol)
            and h.mean_score >= best.mean_score - SAME_SCORE]


def fine_in(h: Hypothesis, fine: dict[tuple[float, float], Fine | None]) -> list[Fine | None]:
    """The fine positions in the labelling of hypothesis h (the same places, permuted)."""
    out: list[Fine | None] = []
    for c in h.choice:
        if c is None:
            out.append(None)
            continue
        key = min(fine, key=lambda q: (q[0] - c.x) ** 2 + (q[1] - c.y) ** 2)
        out.append(fine[key])
    return out


def fit_labelling(photo: str, camera: Camera, pts: list[Fine | None]) -> InteriorOrientation:
    """The camera's interior orientation fitted to the marks found, in a labelling."""
    marks = list(camera.fiducials_mm)
    have = [i for i, p in enumerate(pts) if p is not None]
    px = np.array([[pts[i].x, pts[i].y] for i in have])  # type: ignore[union-attr]
    calib = np.array([camera.fiducials_mm[marks[i]] for i in have])
    return fit_interior(px, calib, camera.interior_orientation, photo, [marks[i] for i in have])


def _by_fit(photo: str, camera: Camera, group: list[Hypothesis], fine, resolution_um: float
            ) -> tuple[Hypothesis | None, str]:
    rms = []
    for h in group:
        pts = fine_in(h, fine)
        if sum(p is not None for p in pts) < FIT_MIN_MARKS:
            return None, f"fewer than {FIT_MIN_MARKS} marks to compare the labellings' fits"
        try:
            rms.append(fit_labelling(photo, camera, pts).rms_um)
        except InputError:
            rms.append(np.inf)
    order = np.argsort(rms)
    best, second = float(rms[order[0]]), float(rms[order[1]])
    floor = max(best, FIT_FLOOR_PX * resolution_um)
    ratio = second / floor if floor > 0 else np.inf
    if ratio >= FIT_RATIO:
        return group[int(order[0])], (f"fit: RMS {best:.2f} µm against {second:.2f} µm for the next labelling "
                                      f"(ratio {ratio:.1f} ≥ {FIT_RATIO:g})")
    return None, f"the fits do not separate the labellings (RMS {best:.2f} µm, next {second:.2f} µm)"


def _ncc_valid(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 50:
        return -1.0
    x, y = a[ok] - a[ok].mean(), b[ok] - b[ok].mean()
    den = float(np.sqrt((x @ x) * (y @ y)))
    return float(x @ y / den) if den > 0 else -1.0


def _by_feature(group: list[Hypothesis], band_of: Callable[[Hypothesis], np.ndarray], reference: np.ndarray | None
                ) -> tuple[Hypothesis | None, str]:
    if reference is None:
        return None, "no earlier scan of the camera to compare its frame with"
    scores = [_ncc_valid(band_of(h), reference) for h in group]
    order = np.argsort(scores)[::-1]
    best, second = float(scores[order[0]]), float(scores[order[1]])
    if best >= FEATURE_MIN_NCC and best - second >= FEATURE_MARGIN:
        return group[int(order[0])], (f"feature: the frame around the format agrees with the camera's first scan "
                                      f"(NCC {best:.2f} against {second:.2f})")
    return None, f"no asymmetric feature on the frame (its NCC with the first scan {best:.2f}, next {second:.2f})"


def decide(photo: str, camera: Camera, group: list[Hypothesis], fine, resolution_um: float, hint: str,
           first_orientation: str, first_of_strip: bool, band_of: Callable[[Hypothesis], np.ndarray],
           band_reference: np.ndarray | None, content_score: Callable[[Hypothesis], float] | None) -> Labelling:
    """The labelling of a photo's marks (module docstring)."""
    if len(group) == 1:
        return Labelling(group[0], "marks", "marks: no other labelling puts marks at these places")
    if hint != "auto":
        chosen = next((h for h in group if h.orientation == hint), None)
        if chosen is not None:
            return Labelling(chosen, "given", f"given: orientation {hint}")
    h, why_fit = _by_fit(photo, camera, group, fine, resolution_um)
    if h is not None:
        return Labelling(h, "fit", why_fit)
    h, why_feature = _by_feature(group, band_of, band_reference)
    if h is not None:
        return Labelling(h, "feature", f"{why_fit}; {why_feature}")
    why_content = "the first photo of its strip"
    if not first_of_strip and content_score is not None:
        scores = np.array([content_score(h) for h in group])
        order = np.argsort(scores)[::-1]
        if scores[order[0]] - scores[order[1]] >= CONTENT_MARGIN:
            return Labelling(group[int(order[0])], "content",
                             f"content: {why_fit}; {why_feature}; the picture agrees best with the strip's "
                             f"previous photo (NCC {scores[order[0]]:.2f}, next {scores[order[1]]:.2f})")
        why_content = (f"the picture does not decide (NCC with the previous photo {scores[order[0]]:.2f}, next "
                       f"{scores[order[1]]:.2f})")
    orients = [h.orientation for h in group]
    want = first_orientation if first_orientation in orients else \
        sorted(orients, key=lambda o: (o.endswith("m"), float(o.rstrip("m"))))[0]
    chosen = next(h for h in group if h.orientation == want)
    return Labelling(chosen, "first", f"first: {why_fit}; {why_feature}; {why_content}: taken in orientation "
                                      f"{want} (first_orientation)")
