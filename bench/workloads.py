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

The simulator accepts at most 999 photos a strip and 99 strips (``SimOptions`` validation); for
the 1000-photo strip and the 100 × 100 block the bench validates a copy within those limits and
simulates the options unchanged.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class Workload:
    name: str
    kind: str  # "strip" | "block"
    n_photos: int  # per strip
    n_strips: int = 1
    sim: dict = field(default_factory=dict)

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


def _strip(n: int) -> Workload:
    return Workload(f"strip{n}", "strip", n)


def _block(n: int) -> Workload:
    return Workload(f"block{n}x{n}", "block", n, n)


FULL = [_strip(250), _strip(500), _strip(1000), _block(10), _block(20), _block(30), _block(40)]
QUICK = [_strip(30), _strip(60), _strip(120), _block(4), _block(6)]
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
