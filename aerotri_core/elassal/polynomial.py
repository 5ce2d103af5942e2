"""Polynomial strip adjustment and simultaneous block adjustment of strips (step 7 of the paper).

After absolute orientation a strip's points are in the local frame but carry the systematic
cantilever errors of the assembly (scale drift, bending, twist), growing along the strip.
Following Schut ("Transformation and adjustment of strip coordinates by electronic
computation", NRC 1961; also Wolf & Dewitt, *Elements of Photogrammetry*, ch. 17), each
strip gets its own polynomial in a strip axis frame: origin at the centroid of the camera
centres, u along their principal direction (towards the last photo), v across, both divided
by L, the largest |u| of the strip's points and cameras, so that t = (u + i v) / L:

    planimetry (conformal: a complex polynomial)   u' + i v' = (u + i v) + Σ_{k=0..n} (a_k + i b_k) t^k
    heights   z' = z + Σ_j h_j φ_j,   φ = 1, ū, v̄ | ū², ū v̄ | ū³, ū² v̄   (ū = Re t, v̄ = Im t)

for degree n = 1, 2, 3, with the 2n + 1 height terms up to the n-th bar: n = 1 is a shift and
tilt, n = 2 adds bending ū² and twist ū v̄, n = 3 adds ū³ and a growing twist ū² v̄ (Schut's
height polynomial, truncated to the planimetric degree in u). a_k, b_k, h_j are metres. All
strips are adjusted in one linear least-squares solution: each given control coordinate is
``given − polynomial_s(p)`` (weight 1/σ²), a point in several strips gives
``polynomial_s1(p) − polynomial_s2(p) = 0`` (weight 1/tie_sigma²) for its coordinates not given.

Degree 1 needs what absolute orientation needs (2 XY and 3 height points, not in one line);
degree n ≥ 2 needs XY and height points at n + 1 places along the strip (a place: the camera
station nearest to a point), 2n + 1 height points, and height control on both sides of the
strip at n places (for the twist terms). Tie points count as points, but for "both sides" only
in a strip without height control of its own: a twist taken from neighbours that are themselves
free across is not determined. sigma0 is of unit weight under the control and tie sigmas: well
above 1 means deformation left that the polynomials do not absorb.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import sparse

from ..errors import InputError, SolutionError

MAX_DEGREE = 3
HEIGHT_TERMS = ("1", "u", "v", "u^2", "u*v", "u^3", "u^2*v")
EIG_TOLERANCE = 1e-8  # relative eigenvalue of the column-scaled normal matrix: below, a direction is undetermined


@dataclass
class StripPoints:
    name: str
    point_ids: np.ndarray  # (N,) str
    xyz_m: np.ndarray  # (N, 3) local frame, after absolute orientation
    axis_xyz_m: np.ndarray  # (P, 3) camera centres of the strip in flight order (the strip axis)


@dataclass
class PolyControl:
    """Control used in the solution (no CHECK), local frame; NaN where a coordinate is not given."""

    point_ids: np.ndarray  # (K,) str
    xyz_m: np.ndarray  # (K, 3)
    sigma_m: np.ndarray  # (K, 3)


def _t(coef: dict, xyz: np.ndarray) -> np.ndarray:
    """t = (w − w₀) · conj(e) / L of N×3 local points (w = x + i y, e the unit u direction)."""
    ax = coef["axis"]
    e, w0 = complex(*ax["u_direction"]), complex(*ax["origin_m"])
    return (xyz[:, 0] + 1j * xyz[:, 1] - w0) * e.conjugate() / ax["half_length_m"]


def _plan_basis(t: np.ndarray, n: int) -> np.ndarray:
    return t[:, None] ** np.arange(n + 1)  # t^k, k = 0..n: Schut's conformal terms


def _height_basis(t: np.ndarray, n: int) -> np.ndarray:
    u, v = t.real, t.imag
    return np.column_stack([np.ones_like(u), u, v, u * u, u * v, u**3, u * u * v][: 2 * n + 1])  # HEIGHT_TERMS


@dataclass
class PolyResult:
    degrees: dict[str, int]
    coefficients: dict[str, dict]  # per strip: axis, planimetric_m [[a_k, b_k]], height_terms, height_m
    warnings: list[str]
    sigma0: float
    redundancy: int
    per_strip: list[dict] = field(default_factory=list)  # report data: residuals before/after

    def apply(self, strip: str, xyz_m: np.ndarray) -> np.ndarray:
        """The strip's polynomials applied to any of its points or camera centres (N×3, local)."""
        if strip not in self.coefficients:
            raise SolutionError(f"strip {strip!r}: no polynomial was adjusted for this strip")
        c, n = self.coefficients[strip], self.degrees[strip]
        xyz = np.atleast_2d(np.asarray(xyz_m, dtype=float))
        t = _t(c, xyz)
        a = np.array([complex(re, im) for re, im in c["planimetric_m"]])
        w = xyz[:, 0] + 1j * xyz[:, 1] + complex(*c["axis"]["u_direction"]) * (_plan_basis(t, n) @ a)
        return np.column_stack([w.real, w.imag, xyz[:, 2] + _height_basis(t, n) @ np.asarray(c["height_m"])])


@dataclass
class _Support:
    """XY and height points of a strip (control and ties), the places along it that have them,
    and the places with height control on both sides of it."""

    xy_n: int
    xy_places: int
    z_n: int
    z_places: int
    cross_places: int
    n_ties: int

    def text(self, block: bool) -> str:
        what = f" (control and {self.n_ties} tie points)" if block else ""
        return (f"{self.xy_n} XY and {self.z_n} height points{what} at {self.xy_places} and {self.z_places} "
                f"places, height on both sides at {self.cross_places}")


def _needs(n: int) -> tuple[int, int, int, int]:
    """(places, XY points, height points, places with height on both sides) for degree n."""
    return (1, 2, 3, 0) if n == 1 else (n + 1, n + 1, 2 * n + 1, n)  # n = 1: as absolute orientation


def _supports(s: _Support, n: int) -> bool:
    places, xy, z, cross = _needs(n)
    return min(s.xy_places, s.z_places) >= places and s.xy_n >= xy and s.z_n >= z and s.cross_places >= cross


def _need_text(n: int) -> str:
    places, xy, z, cross = _needs(n)
    where = f" at {places} places along the strip, with height on both sides at {cross}" if n > 1 else ""
    return f"{xy} XY and {z} height points{where}"


def _axis(sp: StripPoints) -> tuple[dict, np.ndarray]:
    """The strip axis frame (plain data) and the u of the camera stations (metres)."""
    c = np.asarray(sp.axis_xyz_m, dtype=float)[:, :2]
    if len(c) < 2:
        raise SolutionError(f"strip {sp.name!r}: the strip axis needs 2 camera centres or more, got {len(c)}")
    origin = c.mean(axis=0)
    d = np.linalg.svd(c - origin)[2][0]  # principal direction of the camera centres
    d = -d if d @ (c[-1] - c[0]) < 0 else d
    w = np.r_[sp.xyz_m[:, 0] + 1j * sp.xyz_m[:, 1], c[:, 0] + 1j * c[:, 1]] - complex(*origin)
    u = (w * complex(d[0], -d[1])).real
    axis = {"origin_m": origin.tolist(), "u_direction": [float(d[0]), float(d[1])],
            "half_length_m": max(float(np.abs(u).max()), 1.0)}
    return axis, u[len(sp.xyz_m):]


class _System:
    """Sparse observation equations A x = l + v with weights w, in blocks of columns per strip."""

    def __init__(self, n_unknowns: int):
        self.n, self.m = n_unknowns, 0
        self.parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self.l: list[np.ndarray] = []
        self.w: list[np.ndarray] = []

    def add(self, blocks: list[tuple[int, np.ndarray]], l: np.ndarray, w: np.ndarray) -> None:
        for col0, b in blocks:
            rr, cc = np.indices(b.shape)
            self.parts.append((self.m + rr.ravel(), col0 + cc.ravel(), b.ravel()))
        self.l.append(l)
        self.w.append(w)
        self.m += len(l)

    def solve(self) -> tuple[np.ndarray | None, np.ndarray, float]:
        """(x, or None when singular; the undetermined directions; vᵀPv)."""
        r, c, v = (np.concatenate([p[k] for p in self.parts]) if self.parts else np.zeros(0) for k in range(3))
        a = sparse.csr_matrix((v, (r.astype(int), c.astype(int))), shape=(self.m, self.n))
        l, w = (np.concatenate(x) if x else np.zeros(0) for x in (self.l, self.w))
        aw = sparse.diags(w) @ a
        nmat = (a.T @ aw).toarray()
        d = np.sqrt(np.diag(nmat))
        d = np.where(d > 0, d, 1.0)
        ns = nmat / np.outer(d, d)  # columns scaled before the rank test
        vals, vecs = np.linalg.eigh(ns)
        null = vecs[:, vals <= EIG_TOLERANCE * max(vals.max(initial=0.0), 1e-300)]
        if null.shape[1]:
            return None, null, float("nan")
        x = np.linalg.solve(ns, (aw.T @ l) / d) / d  # weighted normal equations
        res = a @ x - l
        return x, null, float(res @ (w * res))


def nearest_station(u: np.ndarray, stations: np.ndarray) -> np.ndarray:
    """Index of the nearest station of each u: ``argmin |u − stations|`` (ties to the lower index),
    by one sort and a binary search instead of an N × P array."""
    stations = np.asarray(stations, dtype=float)
    order = np.argsort(stations, kind="stable")
    srt = stations[order]
    k = np.clip(np.searchsorted(srt, u), 1, len(srt) - 1) if len(srt) > 1 else np.zeros(len(u), int)
    if len(srt) == 1:
        return np.zeros(len(u), dtype=np.intp)
    lo, hi = order[k - 1], order[k]
    d_lo, d_hi = np.abs(u - stations[lo]), np.abs(u - stations[hi])
    pick = np.where((d_hi < d_lo) | ((d_hi == d_lo) & (hi < lo)), hi, lo)
    return pick.astype(np.intp)


def adjust(strips: list[StripPoints], control: PolyControl, degree: int | None = None,
           tie_sigma_m: float = 0.05) -> PolyResult:
    """Adjust every strip's polynomials at once (a single strip: Schut's strip adjustment).

    :param degree: 1, 2 or 3 for every strip (too little control: SolutionError); None chooses per
        strip from its control and tie points, falling back to a lower degree with a warning.
    :param tie_sigma_m: standard deviation of the difference of a point's positions in two strips.
    """
    if degree is not None and degree not in (1, 2, 3):
        raise InputError(f"polynomial degree must be 1, 2 or 3, got {degree!r}")
    if not tie_sigma_m > 0:
        raise InputError(f"tie_sigma_m must be positive, got {tie_sigma_m!r}")
    names = [s.name for s in strips]
    if not strips or len(set(names)) != len(names):
        raise InputError("polynomial adjustment needs at least one strip, and unique strip names")
    block = len(strips) > 1
    cidx = {p: k for k, p in enumerate(np.asarray(control.point_ids).tolist())}
    cxyz = np.vstack([np.asarray(control.xyz_m, dtype=float).reshape(-1, 3), np.full((1, 3), np.nan)])
    csig = np.vstack([np.asarray(control.sigma_m, dtype=float).reshape(-1, 3), np.full((1, 3), np.nan)])
    occurrences: dict[str, list[tuple[int, int]]] = {}
    for si, s in enumerate(strips):
        for r, pid in enumerate(np.asarray(s.point_ids).tolist()):
            occurrences.setdefault(pid, []).append((si, r))
    frames, supports, ctrl = {}, {}, {}
    for s in strips:
        axis, stations = _axis(s)
        frames[s.name] = {"axis": axis}
        ids = np.asarray(s.point_ids).tolist()
        k = np.array([cidx.get(p, -1) for p in ids], dtype=int)  # −1: the NaN row
        given, sig = cxyz[k], csig[k]
        bad = np.isfinite(given) & ~(sig > 0)
        if bad.any():
            pid = ids[np.flatnonzero(bad.any(axis=1))[0]]
            raise SolutionError(f"control point {pid!r} (strip {s.name!r}): its sigma must be positive")
        ctrl[s.name] = (given, sig)
        tie = np.array([len(occurrences[p]) > 1 for p in ids], dtype=bool)
        t = _t(frames[s.name], s.xyz_m)
        st = nearest_station(t.real * axis["half_length_m"], stations)
        xy, zc = np.isfinite(given[:, :2]).all(axis=1) | tie, np.isfinite(given[:, 2])
        z = zc | tie
        zx = zc if zc.any() else z  # both sides: the strip's own height control; ties only if it has none
        spread = float(np.ptp(t.imag)) / 3.0 if len(t) else 0.0  # "both sides": a third of the strip's width
        cross = sum(1 for j in np.unique(st[zx]) if np.ptp(t.imag[zx][st[zx] == j]) >= spread > 0)
        supports[s.name] = _Support(int(xy.sum()), len(np.unique(st[xy])), int(z.sum()), len(np.unique(st[z])),
                                    cross, int(tie.sum()))
    warnings: list[str] = []
    degrees: dict[str, int] = {}
    for s in strips:
        sup = supports[s.name]
        n = degree if degree is not None else max((d for d in range(1, 4) if _supports(sup, d)), default=1)
        if not _supports(sup, n):
            raise SolutionError(f"strip {s.name!r}: too little control for a degree-{n} polynomial: it needs "
                                f"{_need_text(n)}; it has {sup.text(block)}")
        if n < MAX_DEGREE and degree is None:
            warnings.append(f"strip {s.name!r}: polynomial degree lowered to {n} (automatic): degree {n + 1} "
                            f"needs {_need_text(n + 1)}; it has {sup.text(block)}")
        degrees[s.name] = n
    while True:
        plan, height, cols = _build(strips, frames, degrees, ctrl, occurrences, tie_sigma_m)
        (xp, null_p, vpv_p), (xh, null_h, vpv_h) = plan.solve(), height.solve()
        if xp is not None and xh is not None:
            break
        share = {name: max(float(np.max(np.sum(null_p[p0:p1] ** 2, axis=0), initial=0.0)),
                           float(np.max(np.sum(null_h[h0:h1] ** 2, axis=0), initial=0.0)))
                 for name, (p0, p1, h0, h1) in cols.items()}  # the strips in the undetermined directions
        bad = [name for name, v in share.items() if v > 0.05] or [max(share, key=lambda name: share[name])]
        if degree is not None or all(degrees[b] == 1 for b in bad):
            raise SolutionError(
                f"strip(s) {', '.join(repr(b) for b in bad)}: the control and tie points do not determine the "
                f"{'planimetric' if xp is None else 'height'} polynomial of degree {max(degrees[b] for b in bad)}"
                " (points in one line, or a strip tied to nothing fixed); add control")
        for b in bad:
            if degrees[b] > 1:
                degrees[b] -= 1
                warnings.append(f"strip {b!r}: polynomial degree lowered to {degrees[b]}: the control and tie "
                                f"points do not determine degree {degrees[b] + 1}")
    coefficients = {}
    for s in strips:
        p0, p1, h0, h1 = cols[s.name]
        coefficients[s.name] = dict(frames[s.name], planimetric_m=xp[p0:p1].reshape(-1, 2).tolist(),
                                    height_terms=list(HEIGHT_TERMS[: h1 - h0]), height_m=xh[h0:h1].tolist())
    redundancy = plan.m + height.m - plan.n - height.n
    sigma0 = math.sqrt((vpv_p + vpv_h) / redundancy) if redundancy > 0 else float("nan")
    result = PolyResult(degrees, coefficients, warnings, sigma0, int(redundancy))
    result.per_strip = _per_strip(result, strips, ctrl, occurrences, supports)
    return result


def _build(strips, frames, degrees, ctrl, occurrences, tie_sigma_m) -> tuple[_System, _System, dict]:
    """The planimetric and the height observation equations of all strips, and their columns."""
    cols, p, h = {}, 0, 0
    for s in strips:
        n = degrees[s.name]
        cols[s.name] = (p, p + 2 * n + 2, h, h + 2 * n + 1)
        p, h = p + 2 * n + 2, h + 2 * n + 1
    plan, height = _System(p), _System(h)
    rows_p, rows_h = {}, {}
    for s in strips:
        n, coef = degrees[s.name], frames[s.name]
        t = _t(coef, s.xyz_m)
        g = complex(*coef["axis"]["u_direction"]) * _plan_basis(t, n)  # ∂w'/∂a_k = e t^k, ∂w'/∂b_k = i e t^k
        jac = np.empty((len(t), 2, 2 * n + 2))
        jac[:, 0, 0::2], jac[:, 0, 1::2] = g.real, -g.imag  # E
        jac[:, 1, 0::2], jac[:, 1, 1::2] = g.imag, g.real  # N
        rows_p[s.name], rows_h[s.name] = jac, _height_basis(t, n)
        given, sig = ctrl[s.name]
        for c in range(3):
            r = np.flatnonzero(np.isfinite(given[:, c]))
            if len(r):
                l, w = given[r, c] - s.xyz_m[r, c], 1.0 / sig[r, c] ** 2  # given − polynomial(strip coords)
                if c < 2:
                    plan.add([(cols[s.name][0], jac[r, c])], l, w)
                else:
                    height.add([(cols[s.name][2], rows_h[s.name][r])], l, w)
    pairs: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for occ in occurrences.values():
        for si, r in occ[1:]:  # each further strip against the first: m − 1 conditions for m strips
            pairs.setdefault((occ[0][0], si), []).append((occ[0][1], r))
    for (s0, s1), rr in pairs.items():
        a, b = strips[s0].name, strips[s1].name
        r0, r1 = np.array(rr).T
        given = ctrl[a][0][r0]
        for c in range(3):
            keep = ~np.isfinite(given[:, c])  # a given coordinate holds both strips already
            if keep.any():
                k0, k1 = r0[keep], r1[keep]
                l = strips[s1].xyz_m[k1, c] - strips[s0].xyz_m[k0, c]  # polynomial_a(p) − polynomial_b(p) = 0
                w = np.full(len(k0), 1.0 / tie_sigma_m**2)
                if c < 2:
                    plan.add([(cols[a][0], rows_p[a][k0, c]), (cols[b][0], -rows_p[b][k1, c])], l, w)
                else:
                    height.add([(cols[a][2], rows_h[a][k0]), (cols[b][2], -rows_h[b][k1])], l, w)
    return plan, height, cols


def _rms(x: np.ndarray) -> list[float]:
    return [float(np.sqrt(np.nanmean(c**2))) if np.isfinite(c).any() else float("nan") for c in x.T]


def _per_strip(result: PolyResult, strips, ctrl, occurrences, supports) -> list[dict]:
    """Per strip: degree, coefficients, and RMS (E, N, H) of control and tie residuals before/after."""
    after = {s.name: result.apply(s.name, s.xyz_m) for s in strips}
    out = []
    for si, s in enumerate(strips):
        given = ctrl[s.name][0]
        pairs = [(r, sj, rj) for r, pid in enumerate(np.asarray(s.point_ids).tolist())
                 for sj, rj in occurrences[pid] if sj != si]
        before_t = np.array([s.xyz_m[r] - strips[sj].xyz_m[rj] for r, sj, rj in pairs]).reshape(-1, 3)
        after_t = np.array([after[s.name][r] - after[strips[sj].name][rj] for r, sj, rj in pairs]).reshape(-1, 3)
        out.append({
            "strip": s.name, "degree": result.degrees[s.name], "coefficients": result.coefficients[s.name],
            "n_control_xy": int(np.isfinite(given[:, :2]).all(axis=1).sum()),
            "n_control_h": int(np.isfinite(given[:, 2]).sum()), "n_tie_points": supports[s.name].n_ties,
            "control_rms_before_m": _rms(given - s.xyz_m), "control_rms_after_m": _rms(given - after[s.name]),
            "tie_rms_before_m": _rms(before_t), "tie_rms_after_m": _rms(after_t),
        })
    return out


def report(result: PolyResult) -> dict:
    """The ``polynomial`` section of report.json (lists are E, N, H; residuals are given − computed)."""
    return {"degrees": dict(result.degrees), "sigma0": result.sigma0, "redundancy": result.redundancy,
            "per_strip": result.per_strip, "warnings": list(result.warnings)}


# ------------------------------------------------------------------ pipeline glue (plain data in and out)


def control_from(control) -> PolyControl:
    """PolyControl from a ``pipeline.ControlLocal``: the used control only (no CHECK)."""
    used = np.asarray(control.used, dtype=bool)
    return PolyControl(np.asarray(control.ids)[used], np.asarray(control.xyz, float)[used],
                       np.asarray(control.sigma, float)[used])


def strip_points(strips, transforms) -> list[StripPoints]:
    """StripPoints from ``strip.StripSolution``s and their absolute orientations (``absolute.Similarity``)."""
    return [StripPoints(st.name, np.asarray(st.point_ids), transforms[st.name].apply(st.points),
                        transforms[st.name].apply(st.centres)) for st in strips]


def adjust_ground(ground, strips, transforms, control, degree: int | None = None, tie_sigma_m: float = 0.05):
    """(``pipeline.Ground`` after the adjustment, PolyResult): points are the mean over their strips,
    camera centres are transformed by their strip's polynomials, rotations are left as they were."""
    sp = strip_points(strips, transforms)
    result = adjust(sp, control_from(control), degree, tie_sigma_m)
    placed: dict[str, list[np.ndarray]] = {}
    for s in sp:
        for pid, xyz in zip(s.point_ids.tolist(), result.apply(s.name, s.xyz_m)):
            placed.setdefault(pid, []).append(xyz)
    points = np.array([np.mean(placed[p], axis=0) for p in ground.point_ids.tolist()]).reshape(-1, 3)
    centre_of: dict[str, np.ndarray] = {}  # a photo in two sections of a strip: the first's, as in the ground
    for st, s in zip(strips, sp):
        for pid, c in zip(st.photos, result.apply(s.name, s.axis_xyz_m)):
            centre_of.setdefault(pid, c)
    centres = np.array([centre_of[p] for p in ground.photo_ids]).reshape(-1, 3)
    return replace(ground, points=points, centres=centres), result
