"""The simulated workloads: strips for the strip pipeline, square blocks for the bundle.

All are made by ``aerotri_core.simulate`` itself (no separate generator): a digital camera
(8858 × 12996 px of 6 µm, f = 152.847 mm, radial and decentering distortion, refraction),
60 % forward overlap, ±1.5° tilts, 60 m relief, 3 µm image noise, UTM (the WGS84 zone of the
area), photo scale 1:10 000.

- strips: ``points_per_model`` 15 (≈ 30 image points per photo), a pair of control points
  across the strip every 10 photos (``control="every:10"``), 4 check points.
- blocks: n × n photos, 25 % side lap, strips flown alternately; ``points_per_model`` 9
  (the von Gruber points: ≈ 30 image points per photo), control along the block's edges
  (``control="edges"``).
- edited blocks (``apply_edits``): ``block30x30gap`` — in strip S19 the model 19017–19018
  shares no point with the one before (the strip method forms S19 in two sections), and the
  control is partial (a third XY only, a third Z only); ``block30x30starved`` — model
  19017–19018 keeps 4 points (the strip method fails, the bundle starts from resection and,
  with the partial control, solves twice).

The simulator accepts at most 999 photos a strip and 99 strips (``SimOptions`` validation); for
the 1000-photo strip and the 100 × 100 block the bench validates a copy within those limits and
simulates the options unchanged.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field, replace
from pathlib import Path


@dataclass(frozen=True)
class Workload:
    name: str
    kind: str  # "strip" | "block"
    n_photos: int  # per strip
    n_strips: int = 1
    sim: dict = field(default_factory=dict)
    edits: str = ""  # ``apply_edits`` after the simulation

    @property
    def photos(self) -> int:
        return self.n_photos * self.n_strips

    def options(self):
        from aerotri_core.simulation.simulate import SimOptions

        common = dict(camera="digital", noise_um=3.0, seed=1, n_photos=self.n_photos, n_strips=self.n_strips)
        if self.kind == "strip":
            common.update(control="every:10", points_per_model=15)
        else:
            common.update(control="edges", points_per_model=9, sidelap=0.25)
        common.update(self.sim)
        return SimOptions(**common)


def apply_edits(edits: str, out_dir: Path) -> list[str]:
    """Change a simulated project the way real ones go wrong (comma-separated ``edits``):

    - ``gap:PHOTO``: PHOTO loses its observations of the points it shares with both photos
      before it in its strip, so that the model ending at PHOTO shares no point with the model
      before (the strip method forms that strip in two sections);
    - ``starve:PHOTO``: PHOTO keeps only 4 of the points it shares with the photo before, so that
      model cannot be relatively oriented and the strip method gives no start values at all;
    - ``partial``: of the XYZ control points, every third keeps E, N only (``XY``) and every
      third from the second on H only (``Z``): partial control, solved twice by a bundle that
      starts without the strip method.

    Returns what was done, one line each."""
    import csv

    import tomllib

    done = []
    if not edits:
        return done
    project = tomllib.loads((out_dir / "project.toml").read_text())
    strip_of = {p: s["photos"] for s in project.get("strips", [project.get("strip")]) if s for p in s["photos"]}
    ip_path = out_dir / "image_points.csv"
    with open(ip_path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, body = rows[0], rows[1:]

    def points_of(photo: str) -> set[str]:
        return {r[1] for r in body if r[0] == photo}

    for edit in edits.split(","):
        kind, _, photo = edit.partition(":")
        if kind in ("gap", "starve"):
            photos = strip_of[photo]
            i = photos.index(photo)
            if kind == "gap":
                drop = points_of(photos[i - 2]) & points_of(photos[i - 1])
            else:
                shared = sorted(points_of(photos[i - 1]) & points_of(photo))
                drop = set(shared[4:])
            before = len(body)
            body = [r for r in body if not (r[0] == photo and r[1] in drop)]
            done.append(f"{edit}: {before - len(body)} observations of photo {photo} removed")
        elif kind == "partial":
            c_path = out_dir / "control.csv"
            with open(c_path, newline="") as fh:
                crows = list(csv.reader(fh))
            ch, cb = crows[0], crows[1:]
            col = {n: j for j, n in enumerate(ch)}
            k = 0
            for r in cb:
                if r[col["type"]] != "XYZ":
                    continue
                if k % 3 == 1:
                    r[col["type"]], r[col["H"]] = "XY", ""
                elif k % 3 == 2:
                    r[col["type"]], r[col["E"]], r[col["N"]] = "Z", "", ""
                k += 1
            with open(c_path, "w", newline="") as fh:
                csv.writer(fh, lineterminator="\n").writerows([ch] + cb)
            done.append(f"partial: {k} XYZ control points, {(k + 1) // 3} made XY, {k // 3} made Z")
        else:
            raise SystemExit(f"bench: unknown edit {edit!r}")
    with open(ip_path, "w", newline="") as fh:
        csv.writer(fh, lineterminator="\n").writerows([head] + body)
    return done


def _strip(n: int) -> Workload:
    return Workload(f"strip{n}", "strip", n)


def _block(n: int) -> Workload:
    return Workload(f"block{n}x{n}", "block", n, n)


EDITED = [Workload("block30x30gap", "block", 30, 30, edits="gap:19018,partial"),
          Workload("block30x30starved", "block", 30, 30, edits="starve:19018,partial")]
FULL = [_strip(250), _strip(500), _strip(1000), _block(10), _block(20), _block(30), *EDITED, _block(40)]
QUICK = [_strip(30), _strip(60), _strip(120), _block(4), _block(6),
         Workload("block6x6gap", "block", 6, 6, edits="gap:3004,partial")]
BIG = [_block(100)]  # 10 000 photos: ``--big`` (many minutes; scipy and pycolmap are left out)


def select(quick: bool, only: list[str] | None, big: bool = False) -> list[Workload]:
    pool = QUICK if quick else FULL + (BIG if big else [])
    if not only:
        return list(pool)
    every = {w.name: w for w in FULL + QUICK + BIG}
    out: list[Workload] = []
    for name in only:
        if name in every:
            out.append(every[name])
        elif name in ("strip", "block"):
            out += [w for w in pool if w.kind == name]
        elif name.startswith("strip") and name[5:].isdigit():
            out.append(_strip(int(name[5:])))
        elif name.startswith("block") and "x" in name[5:]:
            a, b = name[5:].split("x", 1)
            if not (a.isdigit() and b.isdigit()):
                raise SystemExit(f"bench: unknown workload {name!r}")
            out.append(Workload(name, "block", int(a), int(b)))
        else:
            known = ", ".join(w.name for w in FULL + QUICK)
            raise SystemExit(f"bench: unknown workload {name!r} (known: {known}; or strip, block, stripN, blockAxB)")
    seen, uniq = set(), []
    for w in out:
        if w.name not in seen:
            seen.add(w.name)
            uniq.append(w)
    return uniq


@contextlib.contextmanager
def long_strips():
    """Let the simulator fly strips of more than 999 photos and blocks of more than 99 strips (its
    validation only; same physics)."""
    from aerotri_core.simulation import simulate as sim

    original = sim._check

    def check(o):
        return original(replace(o, n_photos=min(o.n_photos, 999), n_strips=min(o.n_strips, 99)))

    sim._check = check
    try:
        yield
    finally:
        sim._check = original
