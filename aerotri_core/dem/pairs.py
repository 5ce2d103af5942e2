"""Which photos make stereo models, and whether they can: footprints, overlaps, base/height.

``auto``: successive photos of every strip (the strips and their order of the project), and
across strips each photo with the photo of the next strip whose footprint it overlaps most.
Or a list of pairs given by the user (``"1001-1002,1002-1003"``).

A footprint is the matchable format (``masks.FormatMask``) cast on the terrain's mean height;
the overlap of two photos is the area of the intersection of their footprints (convex
polygons: Sutherland & Hodgman 1974, "Reentrant polygon clipping", CACM 17(1)), as a share of
the left photo's footprint. A model is refused when its photos do not overlap, or when its
base/height ratio is below ``MIN_BASE_HEIGHT`` (a height error is the disparity error times
H/B: below 0.1 one matching pixel is more than ten ground pixels in height).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.frames import LocalFrame
from ..imaging.photo import PhotoGeometry
from .masks import FormatMask

MIN_BASE_HEIGHT = 0.1
AUTO_MIN_OVERLAP = 0.05  # ``auto`` leaves out pairs overlapping less than this share of a footprint


@dataclass(frozen=True)
class StereoModel:
    """Two photos to match, with the geometry that decides whether they can be."""

    left: str
    right: str
    kind: str  # "strip" | "cross-strip" | "given"
    base_m: float
    height_m: float  # mean camera height above the terrain
    overlap: float  # intersection area / area of the left footprint
    overlap_en: np.ndarray  # (K, 2) the overlap polygon on the terrain, E, N

    @property
    def base_height(self) -> float:
        return self.base_m / self.height_m if self.height_m > 0 else 0.0

    @property
    def name(self) -> str:
        return f"{self.left}-{self.right}"


def footprint_en(geometry: PhotoGeometry, mask: FormatMask, frame: LocalFrame, height_m: float) -> np.ndarray:
    """The matchable format cast on the level ``height_m`` (project CRS): E, N (K×2), in order."""
    px = mask.model.measured_from_fiducial_mm(mask.edge_mm())
    d = geometry.rays_from_measured(px)
    c = np.asarray(geometry.oriented.centre_local, float)
    z = height_m - frame.origin_enh[2]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (z - c[2]) / d[:, 2]
    if not (lam > 0).all():
        raise InputError(f"photo {geometry.photo!r}: its format reaches above the horizon; no stereo model")
    return frame.crs_from_local(c + lam[:, None] * d)[:, :2]


def polygon_area(p: np.ndarray) -> float:
    """The area of a simple polygon (K×2), shoelace formula."""
    if len(p) < 3:
        return 0.0
    x, y = p[:, 0], p[:, 1]
    return float(abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))) / 2.0)


def _ccw(p: np.ndarray) -> np.ndarray:
    x, y = p[:, 0], p[:, 1]
    signed = np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))
    return p if signed >= 0 else p[::-1]


def clip_convex(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """The part of ``subject`` inside the convex polygon ``clip`` (Sutherland–Hodgman); (K×2)."""
    out = [tuple(v) for v in _ccw(np.asarray(subject, float))]
    c = _ccw(np.asarray(clip, float))
    for i in range(len(c)):
        a, b = c[i - 1], c[i]
        edge = b - a
        inp, out = out, []
        if not inp:
            break

        def inside(v, a=a, edge=edge):
            return edge[0] * (v[1] - a[1]) - edge[1] * (v[0] - a[0]) >= 0

        def cut(p, q, a=a, edge=edge):
            p, q = np.asarray(p), np.asarray(q)
            den = edge[0] * (q[1] - p[1]) - edge[1] * (q[0] - p[0])
            t = (edge[1] * (p[0] - a[0]) - edge[0] * (p[1] - a[1])) / den if den else 0.0
            return tuple(p + t * (q - p))

        for k in range(len(inp)):
            p, q = inp[k - 1], inp[k]
            if inside(q):
                if not inside(p):
                    out.append(cut(p, q))
                out.append(q)
            elif inside(p):
                out.append(cut(p, q))
    return np.array(out, float).reshape(-1, 2)


def inside_polygon(ring: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Points inside a closed polygon ring (even–odd rule)."""
    inside = np.zeros(np.shape(x), bool)
    xs, ys = ring[:, 0], ring[:, 1]
    for i in range(len(ring)):
        x1, y1, x2, y2 = xs[i - 1], ys[i - 1], xs[i], ys[i]
        cross = (y1 > y) != (y2 > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= cross & (x < xi)
    return inside


def make_model(left: str, right: str, kind: str, geometries: dict[str, PhotoGeometry],
               footprints: dict[str, np.ndarray], terrain_m: float) -> StereoModel:
    gl, gr = geometries[left], geometries[right]
    base = float(np.linalg.norm(np.asarray(gr.oriented.centre_local) - np.asarray(gl.oriented.centre_local)))
    height = float(0.5 * (gl.oriented.centre_enh[2] + gr.oriented.centre_enh[2]) - terrain_m)
    inter = clip_convex(footprints[left], footprints[right])
    a_left = polygon_area(footprints[left])
    overlap = polygon_area(inter) / a_left if a_left > 0 else 0.0
    return StereoModel(left, right, kind, base, height, overlap, inter)


def check_model(m: StereoModel) -> None:
    """Refuse a model that cannot give heights: no overlap, or base/height below MIN_BASE_HEIGHT."""
    if m.height_m <= 0:
        raise InputError(f"model {m.name}: the cameras are not above the terrain ({m.height_m:.1f} m); check the "
                         "solution's heights and vertical reference")
    if m.overlap <= 0:
        raise InputError(f"model {m.name}: the photos {m.left} and {m.right} do not overlap on the ground; "
                         "give pairs of overlapping photos (--models)")
    if m.base_height < MIN_BASE_HEIGHT:
        raise InputError(f"model {m.name} is too weak: base/height {m.base_height:.3f} (base {m.base_m:.1f} m, "
                         f"height {m.height_m:.1f} m) is below {MIN_BASE_HEIGHT}; a matching error of one pixel "
                         f"would be {1 / max(m.base_height, 1e-9):.0f} pixels in height")


def parse_models(text: str, photos: list[str]) -> list[tuple[str, str]]:
    """``"ID-ID,ID-ID"`` → pairs; an id may itself contain ``-`` (the split that names two known
    photos is taken)."""
    known = set(photos)
    pairs = []
    for token in (t.strip() for t in text.split(",")):
        if not token:
            continue
        splits = [(token[:i], token[i + 1:]) for i, ch in enumerate(token) if ch == "-"]
        good = [(a.strip(), b.strip()) for a, b in splits if a.strip() in known and b.strip() in known]
        if len(good) != 1:
            why = "names no two solved photos" if not good else "can be split in more than one way"
            raise InputError(f"models: {token!r} {why}; write LEFT-RIGHT with the photo ids of the solution "
                             f"(solved photos: {', '.join(photos[:10])}{' …' if len(photos) > 10 else ''})")
        if good[0][0] == good[0][1]:
            raise InputError(f"models: {token!r} pairs a photo with itself")
        pairs.append(good[0])
    if not pairs:
        raise InputError("models: no pair given; write 'auto' or LEFT-RIGHT pairs separated by commas")
    return pairs


def choose_models(strips: list[list[str]], spec, geometries: dict[str, PhotoGeometry],
                  footprints: dict[str, np.ndarray], terrain_m: float) -> tuple[list[StereoModel], list[str]]:
    """The models to match and the warnings (pairs ``auto`` left out). Given pairs are checked
    strictly (``check_model``: an error); ``auto`` leaves out what fails, with a warning."""
    photos = [p for s in strips for p in s]
    warnings: list[str] = []
    if isinstance(spec, str) and spec.strip().lower() != "auto":
        spec = parse_models(spec, photos)
    if not isinstance(spec, str):
        models = []
        for left, right in spec:
            for p in (left, right):
                if p not in geometries:
                    raise InputError(f"models: photo {p!r} has no solved orientation or no scan")
            m = make_model(left, right, "given", geometries, footprints, terrain_m)
            check_model(m)
            models.append(m)
        return models, warnings
    candidates: list[tuple[str, str, str]] = []
    for s in strips:
        candidates += [(a, b, "strip") for a, b in zip(s[:-1], s[1:])]
    for s, t in zip(strips[:-1], strips[1:]):
        for p in s:
            best, best_q = 0.0, None
            for q in t:
                inter = clip_convex(footprints[p], footprints[q])
                share = polygon_area(inter) / max(polygon_area(footprints[p]), 1e-9)
                if share > best:
                    best, best_q = share, q
            if best_q is not None:
                candidates.append((p, best_q, "cross-strip"))
    models = []
    for left, right, kind in candidates:
        m = make_model(left, right, kind, geometries, footprints, terrain_m)
        if m.overlap < AUTO_MIN_OVERLAP:
            if kind == "strip":
                warnings.append(f"model {m.name} left out: its photos overlap by {m.overlap:.0%} of a footprint")
            continue
        try:
            check_model(m)
        except InputError as exc:
            warnings.append(f"{exc} — left out")
            continue
        models.append(m)
    if not models:
        raise InputError("no stereo model: no two solved photos with scans overlap with a base/height of at least "
                         f"{MIN_BASE_HEIGHT}" + (f" ({'; '.join(warnings)})" if warnings else ""))
    return models, warnings
