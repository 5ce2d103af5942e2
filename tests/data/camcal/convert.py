"""Convert DBAT's camera calibration network "camcal" into an aerotri project.

    python tests/data/camcal/convert.py [SOURCE_DIR] [OUT_DIR]

SOURCE_DIR holds the files copied unchanged from DBAT (github.com/niclasborlin/dbat @ b8d1b15,
data/dbat/, BSD licence; see SOURCE.md): camcal-pmexport.txt (PhotoModeler export: 21 photos
of the PhotoModeler calibration sheet, 100 points, 2074 marked points ``image, id, x, y, sx,
sy`` in pixels at 0.1 px), camcal-fixed.txt (``id, label, X, Y, Z``: the four corner targets
CP1..CP4, no sigmas: fixed) and camcal-dbatreport-model-1.txt (DBAT 0.9.2.0's
self-calibration with its lens model -1, "Forward (Computer Vision) model 1"). Default:
/work/shared/data/external/dbat_camcal, and this script's folder as OUT_DIR.

Written: image_points.csv (``photo,point,x,y,sigma`` in pixels as PhotoModeler exported
them; the photos named by their JPEG), control.csv (CP1..CP4 as type FIXED: held fixed, as
DBAT does), project.toml with the camera fixed at DBAT's final calibrated values, and
SOURCE.md, LICENSE.txt.

The camera, from DBAT's conventions (code/misc/prob2dbatstruct.m, setcamvals.m,
code/bundle/cameramodel/brown_euler_cam4.m case -1, code/bundle/cammodel/browndist.m,
bundle_result_file.m). DBAT's image frame: mm from the top-left corner of the sensor, x
right, y up (m = diag(1, -1) · pixels / resolution); one pixel size for both axes, the
sensor height over the image height (5.43764 mm / 1704 px); its report prints py, K1..K3,
P1, P2 with their signs flipped. Model -1 predicts a measurement as

    m = pp + u + u (K1 r² + K2 r⁴ + K3 r⁶) + [P1 (r² + 2x²) + 2 P2 x y;  2 P1 x y + P2 (r² + 2y²)]

with u = (x, y) the pinhole projection from the principal point: exactly aerotri's forward
lens model (radial ``radial_distortion_k = [0, K1, K2, K3]``: dr/r = k0 + k1 r² + ..., and
``decentering_p = [P1, P2]``, both at the ideal position, x right, y up), and its pixel grid
(x_mm = (col − W/2) s, y_mm = (H/2 − row) s) is DBAT's shifted by the sensor centre: the
principal point from the sensor centre is (px − W s / 2, H s / 2 − py).
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

# DBAT 0.9.2.0, camcal, lens model -1, as printed in camcal-dbatreport-model-1.txt
DBAT_CC_MM = 7.45748
DBAT_PX_MM, DBAT_PY_MM = 3.61634, 2.60757
DBAT_K = (0.00453336, -9.80889e-05, 1.82929e-07)  # printed: the negatives of DBAT's internal K
DBAT_P = (-5.69267e-05, -2.75179e-05)  # printed: the negatives of DBAT's internal P
IMAGE_PX = (2272, 1704)
SENSOR_HEIGHT_MM = 5.43764
CONTROL_IDS = {"1001", "1002", "1003", "1004"}

PROJECT_TOML = """\
# DBAT camcal: 21 convergent photos of the PhotoModeler calibration sheet (100 targets, the
# four corner targets CP1..CP4 held fixed), 2074 image points at 0.1 px.
# Converted by convert.py from DBAT's data/dbat (github.com/niclasborlin/dbat, BSD licence,
# see LICENSE.txt and SOURCE.md). The camera is fixed at DBAT 0.9.2.0's self-calibration
# with its lens model -1 (forward): DBAT's sigma0 1.62168 with redundancy 3726 (8 camera
# parameters estimated) becomes 1.62168 * sqrt(3726 / 3734) = 1.61994 with redundancy 3734.
[project]
name = "DBAT camcal (PhotoModeler calibration sheet)"
crs = "LOCAL"
method = "bundle"

[camera]
focal_length_mm = {cc}
principal_point_mm = [{ppx!r}, {ppy!r}]
pixel_size_mm = {pixel!r}
image_size_px = [{w}, {h}]
radial_distortion_k = [0.0, {k1!r}, {k2!r}, {k3!r}]
decentering_p = [{p1!r}, {p2!r}]

[measurements]
image_points = "image_points.csv"

[control]
file = "control.csv"

# a convergent close-range network: one "strip" of all photos, about 1.5 m above the sheet
[[strips]]
name = "camcal"
photos = [{photos}]
flying_height_m = 1.5
ground_height_m = 0.0

[corrections]
refraction = false
earth_curvature = false
"""


def _sections(path: Path) -> list[list[list[str]]]:
    """The export's blank-line-separated blocks, each a list of split lines."""
    blocks: list[list[list[str]]] = [[]]
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            blocks[-1].append(line.split())
        elif blocks[-1]:
            blocks.append([])
    return [b for b in blocks if b]


def read_export(path: Path) -> tuple[list[str], list[tuple[str, str, str, str, str]]]:
    """(photo names by image index, marked points (image index, point, x, y, sigma))."""
    names: dict[int, str] = {}
    marks = None
    for block in _sections(path):
        for f in block:
            if len(f) == 2 and f[1].upper().endswith(".JPG"):
                names[int(f[0])] = Path(f[1]).stem
        if all(len(f) == 6 for f in block) and len(block) > 100:
            marks = block
    if marks is None or not names:
        raise SystemExit(f"{path}: no photos or no marked points found")
    out = []
    for image, pid, x, y, sx, sy in marks:
        if sx != sy:
            raise SystemExit(f"{path}: point {pid} on image {image}: unequal sigmas {sx}, {sy}")
        out.append((names[int(image)], pid, x, y, sx))
    return [names[i] for i in sorted(names)], out


def convert(src: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    photos, marks = read_export(src / "camcal-pmexport.txt")
    lines = ["photo,point,x,y,sigma"] + [",".join(m) for m in marks]
    (out / "image_points.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    lines = ["point,E,N,H,type"]
    for line in (src / "camcal-fixed.txt").read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            pid, _label, x, y, z = (f.strip() for f in line.split(","))
            if pid not in CONTROL_IDS:
                raise SystemExit(f"unexpected control point {pid}")
            lines.append(f"{pid},{x},{y},{z},FIXED")
    (out / "control.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    w, h = IMAGE_PX
    pixel = SENSOR_HEIGHT_MM / h
    text = PROJECT_TOML.format(
        cc=DBAT_CC_MM, ppx=DBAT_PX_MM - w * pixel / 2, ppy=h * pixel / 2 - DBAT_PY_MM, pixel=pixel, w=w, h=h,
        k1=-DBAT_K[0], k2=-DBAT_K[1], k3=-DBAT_K[2], p1=-DBAT_P[0], p2=-DBAT_P[1],
        photos=", ".join(f'"{p}"' for p in photos))
    (out / "project.toml").write_text(text, encoding="utf-8")
    here = Path(__file__).resolve().parent
    for name in ("SOURCE.md",):
        if (src / name).exists() and (src / name).resolve() != (out / name).resolve():
            shutil.copyfile(src / name, out / name)
    licence = here.parent / "sxb" / "LICENSE.txt"  # DBAT's licence, the same repository
    if licence.resolve() != (out / "LICENSE.txt").resolve():
        shutil.copyfile(licence, out / "LICENSE.txt")


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("/work/shared/data/external/dbat_camcal")
    target = Path(sys.argv[2]) if len(sys.argv) > 2 else here
    convert(source, target)
    print(f"wrote {target}/project.toml, image_points.csv, control.csv", file=sys.stderr)
