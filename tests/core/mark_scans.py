"""Film scans drawn for the fiducial tests, independently of ``aerotri_core.simulation``.

A :class:`Scene` is one camera's layout of marks (any shape and proportions, corner and side marks
apart), drawn on plain film: the picture area (a constant grey, or a texture) inside the format,
the unexposed frame around it, and each mark on a round patch of frame (``ground="border"``) or
straight on the picture (``ground="picture"``), bright on dark or (``dark=True``) dark on bright,
8 or 16 bit, grey or RGB, with grey-value noise. A :class:`SceneScan` is one scan of it — a known
affine film mm → scan px (the scan's orientation, the film's affinity, a small rotation, an
offset) — that draws each window when it is read, at the pixel of the level asked for (area
averaged by 4 × 4 samples near the marks, as an averaged overview is): a 7 µm scan of 240 mm film
(34 000² px) costs only the windows the measuring reads. :func:`write_geotiff` streams a scan into
a real tiled GeoTIFF with overviews (the full path through GDAL) where that is affordable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aerotri_core.measure.templates import extent_mm, signed_distance_mm
from aerotri_core.project.model import MarkShape
from aerotri_core.raster.levels import OverviewLevels

FRAME_DN = 18.0  # the unexposed frame
PICTURE_DN = 120.0
MARK_DN = 225.0
ORIENTATIONS = ("0", "90", "180", "270", "0m", "90m", "180m", "270m")


def _sd(shape: MarkShape, dx, dy, outward) -> np.ndarray:
    """The test's own signed distances of the shapes (mm, negative inside), written again here
    for the cross, the dot, the ring and the notches so that the test does not draw with the code
    it judges; other shapes through the core's."""
    s = shape.shape
    if s == "cross":
        half, hw = shape.arm_mm / 2, shape.line_mm / 2
        return np.minimum(np.maximum(np.abs(dx) - half, np.abs(dy) - hw),
                          np.maximum(np.abs(dy) - half, np.abs(dx) - hw))
    if s == "cross_in_circle":
        half, hw = shape.arm_mm / 2, shape.line_mm / 2
        rhw = (shape.ring_line_mm if math.isfinite(shape.ring_line_mm) else shape.line_mm) / 2
        cross = np.minimum(np.maximum(np.abs(dx) - half, np.abs(dy) - hw),
                           np.maximum(np.abs(dy) - half, np.abs(dx) - hw))
        return np.minimum(cross, np.abs(np.hypot(dx, dy) - shape.ring_diameter_mm / 2) - rhw)
    if s == "dot":
        return np.hypot(dx, dy) - shape.diameter_mm / 2
    if s == "ring":
        return np.abs(np.hypot(dx, dy) - shape.ring_diameter_mm / 2) - shape.line_mm / 2
    if s == "v_notch":
        a = dx * outward[0] + dy * outward[1]
        b = -dx * outward[1] + dy * outward[0]
        # inside the V: |b| ≤ a · (width/2)/depth for 0 ≤ a ≤ depth; beyond the edge (a ≥ depth): frame
        t = 0.5 * shape.width_mm / shape.depth_mm
        v = np.maximum((np.abs(b) - a * t) / math.sqrt(1 + t * t), a - shape.depth_mm)
        return np.minimum(v, shape.depth_mm - a)
    if s == "square_notch":
        a = dx * outward[0] + dy * outward[1]
        b = -dx * outward[1] + dy * outward[0]
        box = np.maximum(np.maximum(-a, a - shape.depth_mm), np.abs(b) - shape.width_mm / 2)
        return np.minimum(box, shape.depth_mm - a)
    return signed_distance_mm(shape, dx, dy, outward)


def corner_side_layout(side_mm: float = 113.0, corner_mm: float = 113.0, jitter_um: float = 0.0,
                       seed: int = 0) -> dict[str, np.ndarray]:
    """Marks "1".."4" at the side midpoints, "5".."8" at the corners (as ``simulate`` numbers them),
    each moved by up to ± ``jitter_um`` (the departures from symmetry of a real certificate)."""
    rng = np.random.default_rng(seed)
    base = {"1": (-side_mm, 0.0), "2": (side_mm, 0.0), "3": (0.0, side_mm), "4": (0.0, -side_mm),
            "5": (-corner_mm, corner_mm), "6": (corner_mm, corner_mm), "7": (corner_mm, -corner_mm),
            "8": (-corner_mm, -corner_mm)}
    return {k: np.array(v) + rng.uniform(-1, 1, 2) * jitter_um / 1000.0 for k, v in base.items()}


@dataclass
class Scene:
    """A camera's marks on plain film (lengths in mm on the film)."""

    marks_mm: dict[str, np.ndarray]
    look: dict[str, MarkShape]  # mark → its shape
    format_half_mm: float = 115.0
    margin_mm: float = 5.0  # film scanned around the format
    ground: str = "border"  # "border": each mark on a round patch of frame; "picture": on the picture
    texture: bool = False  # the picture: a texture (else a constant grey)
    dark: bool = False  # dark marks on a bright frame (the film's negative)
    noise_dn: float = 2.0
    bits: int = 8
    bands: int = 1
    data_strip: bool = False  # a data strip beside the format's left edge (clock, counter: asymmetric)

    def dn(self, x_mm: np.ndarray, y_mm: np.ndarray, sample_mm: float) -> np.ndarray:
        """Grey values (8-bit scale) at film positions, edges anti-aliased over ``sample_mm``."""
        inside = (np.abs(x_mm) <= self.format_half_mm) & (np.abs(y_mm) <= self.format_half_mm)
        pic = np.full(x_mm.shape, PICTURE_DN)
        if self.texture:
            pic = pic + 45 * np.sin(x_mm * 2.1 + 0.3) * np.cos(y_mm * 1.7) + 30 * np.sin(x_mm * 7.3 - y_mm * 5.9) \
                + 20 * np.cos(x_mm * 19.1 + y_mm * 13.7)
        out = np.where(inside, pic, FRAME_DN)
        if self.data_strip:  # blocks of "digits" growing along the strip: no symmetry at all
            f = self.format_half_mm
            band = (x_mm < -f - 2.0) & (x_mm > -f - 8.0) & (np.abs(y_mm) < 70)  # 2 to 8 mm beyond the edge
            cells = ((np.floor((y_mm + 70) / 3.0) % 3) + 1) * (np.sin(x_mm * 4.1) > 0) * ((y_mm + 70) / 140)
            out = np.where(band, FRAME_DN + 170 * np.clip(cells, 0, 1), out)
        for m, xy in self.marks_mm.items():
            shape = self.look[m]
            dx, dy = x_mm - xy[0], y_mm - xy[1]
            reach = extent_mm(shape) + 0.6
            near = (np.abs(dx) < reach) & (np.abs(dy) < reach)
            if not near.any():
                continue
            outward = xy / (np.hypot(*xy) or 1.0)
            if self.ground == "border" and shape.shape not in ("v_notch", "square_notch"):
                patch = np.hypot(dx, dy) <= extent_mm(shape) + 0.4
                out = np.where(patch, FRAME_DN, out)
            sd = _sd(shape, dx[near], dy[near], outward)
            cov = np.clip(0.5 - sd / sample_mm, 0.0, 1.0)
            value = FRAME_DN if shape.shape in ("v_notch", "square_notch") else MARK_DN
            sub = out[near]
            out[near] = sub + (value - sub) * cov
        return 255.0 - out if self.dark else out


def film_affine(orientation: str, resolution_um: float, size_px: int, deform=None, offset_mm=(0.0, 0.0),
                rotation_deg: float = 0.0) -> np.ndarray:
    """2×3 [A | t]: scan px = A · film mm + t (the scan's orientation after the film's deformation
    and a small rotation; the film centred on the scan, then moved by ``offset_mm``)."""
    theta = math.radians(float(orientation.rstrip("m")))
    c, s = round(math.cos(theta)), round(math.sin(theta))
    turn = np.array([[c, -s], [s, c]], float)
    flip = np.diag([-1.0, 1.0]) if orientation.endswith("m") else np.eye(2)
    r = math.radians(rotation_deg)
    small = np.array([[math.cos(r), -math.sin(r)], [math.sin(r), math.cos(r)]])
    d = np.eye(2) if deform is None else np.asarray(deform, float)
    to_px = np.diag([1.0, -1.0]) / (resolution_um / 1000.0)
    a = to_px @ turn @ flip @ small @ d
    t = np.full(2, size_px / 2.0) + to_px @ np.asarray(offset_mm, float)
    return np.column_stack([a, t])


@dataclass
class SceneScan(OverviewLevels):
    """One scan of a scene (``RasterReader``'s interface; windows drawn when read)."""

    scene: Scene
    affine: np.ndarray  # 2×3, scan px = A · mm + t
    size_px: int
    name: str = "scan"
    seed: int = 0
    reads: list = field(default_factory=list)  # (level, w, h) of every read: what the measuring cost

    def __post_init__(self):
        self.path = Path(f"{self.name}.tif")
        self.width = self.height = int(self.size_px)
        self.overview_sizes = []
        f = 2
        while self.width / f >= 128:
            self.overview_sizes.append((int(math.ceil(self.width / f)), int(math.ceil(self.height / f))))
            f *= 2
        self.bands = list(range(1, self.scene.bands + 1))
        self.dtype = np.dtype(np.uint16 if self.scene.bits == 16 else np.uint8)
        self._inv = np.linalg.inv(self.affine[:, :2])
        self.pixel_mm = 1.0 / math.sqrt(abs(np.linalg.det(self.affine[:, :2])))

    # RasterReader's interface: levels from OverviewLevels, windows drawn by read
    def truth_px(self, mark: str) -> np.ndarray:
        return self.affine[:, :2] @ self.scene.marks_mm[mark] + self.affine[:, 2]

    def mm_of(self, cols: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = np.stack([cols - self.affine[0, 2], rows - self.affine[1, 2]])
        mm = np.tensordot(self._inv, d, axes=1)
        return mm[0], mm[1]

    def read(self, col0: int, row0: int, w: int, h: int, level: int = 0) -> tuple[np.ndarray, np.ndarray]:
        self.reads.append((level, w, h))
        fx, _ = self.level_factor(level)
        lw = self.width if level == 0 else self.overview_sizes[level - 1][0]
        lh = self.height if level == 0 else self.overview_sizes[level - 1][1]
        cc, rr = np.meshgrid(col0 + np.arange(w), row0 + np.arange(h))
        valid = (cc >= 0) & (rr >= 0) & (cc < lw) & (rr < lh)
        # one sample per pixel, then 4 × 4 where a mark is near (the edges that are measured)
        x, y = self.mm_of((cc + 0.5) * fx, (rr + 0.5) * fx)
        px_mm = self.pixel_mm * fx
        img = self.scene.dn(x, y, px_mm)
        near = np.zeros(img.shape, bool)
        for m, xy in self.scene.marks_mm.items():  # the mark, its patch and two pixels more
            near |= np.hypot(x - xy[0], y - xy[1]) < extent_mm(self.scene.look[m]) + 0.6 + 2 * px_mm
        if near.any():
            k = 4
            acc = np.zeros(int(near.sum()))
            cn, rn = cc[near], rr[near]
            for i in range(k):
                for j in range(k):
                    xs, ys = self.mm_of((cn + (i + 0.5) / k) * fx, (rn + (j + 0.5) / k) * fx)
                    acc += self.scene.dn(xs, ys, px_mm / k)
            img[near] = acc / (k * k)
        rng = np.random.default_rng([self.seed, level, col0 + 2**20, row0 + 2**20, w, h])
        img = img + rng.standard_normal(img.shape) * self.scene.noise_dn / fx
        scale = 257.0 if self.scene.bits == 16 else 1.0
        top = 65535 if self.scene.bits == 16 else 255
        gains = (1.0, 0.92, 0.8)[: self.scene.bands]
        data = np.stack([np.clip(np.rint(img * g * scale), 0, top) for g in gains]).astype(self.dtype)
        data[:, ~valid] = 0
        return data, valid

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class SceneScans:
    """A scan source of scene scans: {photo: SceneScan}."""

    def __init__(self, scans: dict[str, SceneScan]):
        self.scans = scans

    def open(self, photo: str) -> SceneScan:
        return self.scans[photo]


def scans_of(scene: Scene, photos: list[str], orientations: list[str], resolution_um: float, seed: int = 1,
             affinity: bool = True) -> dict[str, SceneScan]:
    """One scan per photo in the orientations given (cycled), each with its own film affinity,
    small rotation and offset on the scanner (seeded)."""
    rng = np.random.default_rng(seed)
    size = int(math.ceil(2 * (scene.format_half_mm + scene.margin_mm) / (resolution_um / 1000.0) / 16) * 16)
    out = {}
    for i, p in enumerate(photos):
        u = rng.uniform(-1, 1, 6)
        deform = np.array([[1 - 1.5e-4 + 0.5e-4 * u[0], 3e-5 * u[1]], [0.0, 1 - 0.5e-4 + 0.5e-4 * u[2]]]) \
            if affinity else None
        at = film_affine(orientations[i % len(orientations)], resolution_um, size, deform,
                         offset_mm=1.5 * u[3:5], rotation_deg=0.3 * u[5])
        out[p] = SceneScan(scene, at, size, p, seed=seed * 100 + i)
    return out


def write_geotiff(scan: SceneScan, path: Path, block: int = 1024) -> Path:
    """The scan as a tiled DEFLATE GeoTIFF (no georeferencing) with averaged overviews."""
    from aerotri_core.raster import GeoTiffWriter

    with GeoTiffWriter(path, scan.width, scan.height, scan.n_bands, scan.dtype) as out:
        for r0 in range(0, scan.height, block):
            for c0 in range(0, scan.width, block):
                w, h = min(block, scan.width - c0), min(block, scan.height - r0)
                data, _ = scan.read(c0, r0, w, h)
                out.write(c0, r0, data)
    return path


def project_toml(folder: Path, marks_mm: dict[str, np.ndarray], photos: list[str], images: str,
                 fiducial_mark: str = "") -> Path:
    """A project for measuring on the scans: the film camera, one strip, the tables' names."""
    lines = ["[project]", 'name = "marks"', 'crs = "LOCAL"', "", "[camera]", "focal_length_mm = 152.0", "",
             "[camera.fiducials_mm]"]
    lines += [f'"{m}" = [{xy[0]!r}, {xy[1]!r}]' for m, xy in marks_mm.items()]
    lines += ["", fiducial_mark.strip(), "", "[measurements]", 'image_points = "image_points.csv"',
              'fiducial_marks = "fiducials.csv"', "", "[strip]", f"photos = [{', '.join(repr(p) for p in photos)}]",
              "flying_height_m = 1500.0", "", "[photos]", f'images = "{images}"', ""]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "project.toml").write_text("\n".join(lines).replace("'", '"'), encoding="utf-8")
    (folder / "image_points.csv").write_text("photo,point,x,y\n", encoding="utf-8")
    return folder / "project.toml"
