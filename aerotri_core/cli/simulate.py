"""``aerotri simulate --out DIR [options]``: a synthetic strip or block with its truth.

The options are the fields of :class:`~aerotri_core.simulation.simulate.SimOptions`; an option
not given keeps the default (or the preset's value).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace

NAME = "simulate"
HELP = "make a synthetic strip or block with its truth (see simulate --help)"

# flag, SimOptions field, type, help
VALUE_OPTIONS = [
    ("--photos", "n_photos", int, "photos per strip (default 11)"),
    ("--strips", "n_strips", int, "number of strips (default 1)"),
    ("--overlap", "overlap", float, "forward overlap, 0.5…0.95 (default 0.60)"),
    ("--sidelap", "sidelap", float, "overlap between strips (default 0.25)"),
    ("--noise-um", "noise_um", float, "gaussian image noise, std per coordinate in photo µm (default 0)"),
    ("--tilt-deg", "tilt_deg", float, "omega, phi and the kappa jitter uniform in ± this (default 1.5)"),
    ("--relief-m", "relief_m", float, "terrain heights uniform in ground height ± relief/2 (default 60)"),
    ("--kappa-offset-deg", "kappa_offset_deg", float, "90: photo y along the flight (default 0)"),
    ("--azimuth-deg", "azimuth_deg", float, "flight azimuth of the first strip from north (default 90)"),
    ("--lat-deg", "lat_deg", float, "latitude of the start of the first strip (default 40)"),
    ("--lon-deg", "lon_deg", float, "longitude of the start of the first strip (default -87)"),
    ("--scale", "scale", float, "photo scale number: flying height above ground = scale × f (default 10000)"),
    ("--focal-length-mm", "focal_length_mm", float, "focal length (default 152.847)"),
    ("--n-check", "n_check", int, "control points held out as check points (default 4)"),
    ("--points-per-model", "points_per_model", int, "ground points per model, approximate (default 15)"),
    ("--crs", "crs", str, "project CRS: auto (the WGS84 UTM zone of the area) or any CRS pyproj reads"),
    ("--seed", "seed", int, "random seed (default 1)"),
    ("--name", "name", str, "[project] name (default: a generated one)"),
    ("--focal-error-mm", "focal_error_mm", float, "an unknown camera: true focal length = nominal + this"),
    ("--principal-point-error-mm", "principal_point_error_mm", float,
     "an unknown camera: true principal point = nominal + (this, this)"),
    ("--radial-error-um", "radial_error_um", float,
     "an unknown camera: a radial k1 r³ of this size at the format edge"),
    ("--calibrate", "calibrate", str, "[adjustment] calibrate of the project, comma-separated "
     "(focal_length,principal_point,k1,k2,k3,p1,p2)"),
    ("--gnss-xy-m", "gnss_xy_m", float, "GNSS camera positions (photos.csv): plan noise and sigma (default 0.05)"),
    ("--gnss-h-m", "gnss_h_m", float, "GNSS camera positions: height noise and sigma (default 0.10)"),
]
# flag, SimOptions field set to False, help
OFF_OPTIONS = [
    ("--no-distortion", "distortion", "no lens distortion in the images"),
    ("--no-refraction", "refraction", "no atmospheric refraction in the images"),
    ("--no-affinity", "film_affinity", "no film affinity (film camera)"),
    ("--no-principal-point", "principal_point", "principal point at the centre of the format"),
    ("--same-direction", "alternate_directions", "fly every strip the same way (default: alternating)"),
]
# flag, SimOptions field set to True, help
ON_OPTIONS = [
    ("--gnss", "gnss", "write GNSS camera positions (photos.csv) with the noise of --gnss-xy-m / --gnss-h-m"),
]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = "Write a synthetic strip or block with its truth."
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--preset", choices=["sample"], help="the bundled demo strip (resources/sample)")
    for flag, dest, typ, text in VALUE_OPTIONS:
        p.add_argument(flag, dest=dest, type=typ, help=text)
    p.add_argument("--camera", choices=["film", "digital", "mm"],
                   help="film: fiducials, comparator mm; digital: pixels; mm: photo mm (default film)")
    p.add_argument("--control", help="control layout: ends_middle | every:K | edges | one | none (default ends_middle)")
    for flag, dest, text in OFF_OPTIONS:
        p.add_argument(flag, dest=dest, action="store_const", const=False, help=text)
    for flag, dest, text in ON_OPTIONS:
        p.add_argument(flag, dest=dest, action="store_const", const=True, help=text)
    p.add_argument("--evaluate", action="store_true",
                   help="also solve it with the strip method and the bundle and report the accuracy "
                        "against the truth (accuracy.json): what a flight plan will give")
    p.add_argument("--draws", type=int, default=20,
                   help="with --evaluate: the number of noise draws of the same scene to average (default 20; "
                        "1: the written draw only)")
    g = p.add_argument_group("rendered scans (--render)")
    g.add_argument("--render", action="store_true",
                   help="also render the scans (scans/{photo}.tif), dem.tif and truth_ortho.tif, and rewrite the "
                        "measurement tables in scan pixels")
    g.add_argument("--scan-resolution-um", type=float, help="film scans: scan pixel on the film, µm (default 100)")
    g.add_argument("--scan-orientations",
                   help="comma list cycled over the photos: 0, 90, 180, 270 (the film turned counter-clockwise on "
                        "the scanner), with 'm' for mirrored (emulsion down), e.g. 0,90,180m")
    g.add_argument("--fiducial-style", choices=["cross", "dot", "cross_in_circle", "notch"],
                   help="the fiducial marks drawn on film scans (default cross)")
    g.add_argument("--grey-noise-dn", type=float, help="noise of the scans in grey values (default 3)")
    g.add_argument("--dem-spacing-m", type=float, help="grid spacing of dem.tif, m (default 10)")
    r = p.add_argument_group("a modern reference for control from a reference (--reference, with --render)")
    r.add_argument("--reference", action="store_true",
                   help="also write reference.tif (today's orthophoto: another radiometry, changed ground, its own "
                        "registration error), reference_changed.tif, reference_dem.tif and flight_index.csv (the "
                        "approximate centres, made the project's photos file)")
    for flag, dest, text in REFERENCE_OPTIONS:
        r.add_argument(flag, dest=dest, type=float, help=text)
    r.add_argument("--approx-offset-m", help="LOW,HIGH: the flight index's centres are off by a length in this "
                   "range (default 150,400)")


# flag, ReferenceOptions field, help
REFERENCE_OPTIONS = [
    ("--reference-gsd-m", "reference_gsd_m", "the reference's pixel, m (default 1)"),
    ("--changed-fraction", "changed_fraction", "the block's ground changed in the reference, at least (default 0.25)"),
    ("--reference-shift-m", "reference_shift_m", "the reference's registration error: its constant part, m, "
     "east and north alike (default 0.3 east, -0.2 north)"),
    ("--dem-error-m", "dem_error_m", "the reference DEM's error per node, m (default 1)"),
    ("--reference-dem-spacing-m", "reference_dem_spacing_m", "the reference DEM's grid, m (default 30)"),
]
RENDER_ARGS = ("scan_resolution_um", "scan_orientations", "fiducial_style", "grey_noise_dn", "dem_spacing_m")


def render_options_from_args(args: argparse.Namespace):
    """The :class:`RenderOptions` the arguments ask for; None without ``--render``."""
    if not getattr(args, "render", False):
        return None
    from ..simulation.render import RenderOptions

    values = {k: getattr(args, k) for k in RENDER_ARGS}
    if values["scan_orientations"]:
        values["scan_orientations"] = tuple(s.strip() for s in values["scan_orientations"].split(",") if s.strip())
    return replace(RenderOptions(), **{k: v for k, v in values.items() if v is not None})


def options_from_args(args: argparse.Namespace):
    """The :class:`SimOptions` the arguments ask for."""
    from ..simulation.simulate import SAMPLE, SimOptions

    given = {dest: getattr(args, dest) for dest in
             [d for _, d, _, _ in VALUE_OPTIONS] + ["camera", "control"] + [d for _, d, _ in OFF_OPTIONS]
             + [d for _, d, _ in ON_OPTIONS]}
    base = SAMPLE if args.preset == "sample" else SimOptions()
    return replace(base, **{k: v for k, v in given.items() if v is not None})


def reference_options_from_args(args: argparse.Namespace):
    """The :class:`ReferenceOptions` the arguments ask for; None without ``--reference``."""
    if not getattr(args, "reference", False):
        return None
    from ..errors import InputError
    from ..simulation.reference import ReferenceOptions

    o = ReferenceOptions()
    if args.reference_gsd_m is not None:
        o = replace(o, gsd_m=args.reference_gsd_m)
    if args.changed_fraction is not None:
        o = replace(o, changed_fraction=args.changed_fraction)
    if args.reference_shift_m is not None:
        o = replace(o, shift_e_m=args.reference_shift_m, shift_n_m=args.reference_shift_m)
    if args.dem_error_m is not None:
        o = replace(o, dem_error_m=args.dem_error_m)
    if args.reference_dem_spacing_m is not None:
        o = replace(o, dem_spacing_m=args.reference_dem_spacing_m)
    if args.approx_offset_m:
        try:
            lo, hi = (float(v) for v in args.approx_offset_m.split(","))
        except ValueError:
            raise InputError(f"simulate: --approx-offset-m must be LOW,HIGH (metres), got {args.approx_offset_m!r}") \
                from None
        o = replace(o, approx_offset_m=(lo, hi))
    o.check()
    return o


def execute(args: argparse.Namespace) -> int:
    from ..errors import AerotriError
    from ..simulation.simulate import simulate

    if not 1 <= args.draws <= 1000:  # before anything is written
        print(f"simulate: --draws must be between 1 and 1000, got {args.draws}", file=sys.stderr)
        return 2
    options = options_from_args(args)
    render_options = render_options_from_args(args)
    try:
        reference_options = reference_options_from_args(args)
        if reference_options is not None and (render_options is None or options.gnss):
            print("simulate: --reference needs --render and writes the photos file itself (not with --gnss)",
                  file=sys.stderr)
            return 2
        res = simulate(options, args.out)
        if render_options is not None:
            from ..simulation.render import render

            render(res, options, render_options)
        if reference_options is not None:
            from ..simulation.reference import make_reference, use_flight_index

            made = make_reference(args.out, reference_options)
            use_flight_index(res.project_path, made.flight_index_path)
            print(f"simulate: reference.tif ({reference_options.gsd_m:g} m, {made.changed_fraction:.0%} of the block "
                  f"changed), reference_dem.tif, flight_index.csv -> {args.out}", file=sys.stderr)
    except AerotriError as exc:  # the simulator's own message, as it has always been printed
        print(str(exc), file=sys.stderr)
        return exc.exit_code
    types = list(res.control_types.values())
    print(f"simulate: {len(res.photo_ids)} photos in {options.n_strips} strip(s), {len(res.point_ids)} points "
          f"({types.count('XYZ')} XYZ, {types.count('CHECK')} CHECK), {res.n_image_points} image points, "
          f"{res.crs} -> {res.out_dir}", file=sys.stderr)
    if args.evaluate and args.draws > 1:
        from ..simulation.planning import draws_summary_lines, write_draws_evaluation

        for line in draws_summary_lines(write_draws_evaluation(args.out, options, args.draws)):
            print(line, file=sys.stderr)
    elif args.evaluate:
        from ..simulation.planning import summary_lines, write_evaluation

        for line in summary_lines(write_evaluation(args.out)):
            print(line, file=sys.stderr)
    return 0
