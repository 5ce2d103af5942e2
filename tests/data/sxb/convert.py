"""Convert DBAT's Strasbourg (sxb) block into an aerotri project (docs/format.md §2, §3).

    python tests/data/sxb/convert.py [SOURCE_DIR] [OUT_DIR]

SOURCE_DIR holds the files copied unchanged from DBAT (github.com/niclasborlin/dbat,
data/script/sxb/, BSD licence): markpts.txt, smartpts.txt (``id, image, x, y`` in pixels,
origin at the top-left corner, rows down), sxb-control.txt
(``id, label, X, Y, Z, sX, sY, sZ``). Default: /work/shared/data/dbat-sxb, and this
script's folder as OUT_DIR.

Written: image_points.csv (``photo,point,x,y,sigma`` in pixels; sigma 0.5 px for the
manually marked points, 1.0 px for the matched ones, as in DBAT's sxb.xml),
control.csv (``point,E,N,H,type,sigma_E,sigma_N,sigma_H``; 351 and 410 are CHECK, as
DBAT holds them out), project.toml, and LICENSE.txt copied from the source.

Camera (from sxb.xml): c = 123.9392 mm, principal point (26.577, 38.811) mm from the
top-left corner of the 53.148 x 77.976 mm sensor, y down, i.e. (+0.003, +0.177) mm from
the image centre in aerotri's photo axes (x right, y up); 8858 x 12996 pixels of 6 um;
no distortion.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

CHECK_POINTS = {"351", "410"}
SIGMA_PX = {"markpts.txt": "0.5", "smartpts.txt": "1.0"}

PROJECT_TOML = """\
# Strasbourg (SXB): 5 digital aerial photos, 14 control and 2 check points.
# Converted by convert.py from DBAT's data/script/sxb (github.com/niclasborlin/dbat,
# BSD licence, see LICENSE.txt). DBAT 0.9.2.0 reference: sigma0 1.1786, redundancy 1261.
[project]
name = "Strasbourg (DBAT sxb)"
crs = "LOCAL"
method = "bundle"

[camera]
focal_length_mm = 123.9392
principal_point_mm = [0.003, 0.177]
pixel_size_mm = 0.006
image_size_px = [8858, 12996]

[measurements]
image_points = "image_points.csv"

[control]
file = "control.csv"

# three flight lines: photo 1 west, 2-3-4 in the middle (flown north to south), 5 east
[[strips]]
name = "W"
photos = ["1"]
flying_height_m = 1916.0
ground_height_m = 139.3

[[strips]]
name = "M"
photos = ["2", "3", "4"]
flying_height_m = 1911.0
ground_height_m = 139.3

[[strips]]
name = "E"
photos = ["5"]
flying_height_m = 1937.0
ground_height_m = 139.3

[corrections]
refraction = false
earth_curvature = false
"""


def _rows(path: Path) -> list[list[str]]:
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        out.append([f.strip() for f in line.split(",")])
    return out


def convert(src: Path, out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    lines = ["photo,point,x,y,sigma"]
    for name, sigma in SIGMA_PX.items():
        for pid, image, col, row in _rows(src / name):
            lines.append(f"{image},{pid},{col},{row},{sigma}")
    (out / "image_points.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    lines = ["point,E,N,H,type,sigma_E,sigma_N,sigma_H"]
    for pid, _label, x, y, z, sx, sy, sz in _rows(src / "sxb-control.txt"):
        kind = "CHECK" if pid in CHECK_POINTS else "XYZ"
        lines.append(f"{pid},{x},{y},{z},{kind},{sx},{sy},{sz}")
    (out / "control.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (out / "project.toml").write_text(PROJECT_TOML, encoding="utf-8")
    shutil.copyfile(src / "LICENSE.txt", out / "LICENSE.txt")


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    source = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[4] / "shared/data/dbat-sxb"
    target = Path(sys.argv[2]) if len(sys.argv) > 2 else here
    convert(source, target)
    print(f"wrote {target}/project.toml, image_points.csv, control.csv", file=sys.stderr)
